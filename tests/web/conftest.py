"""A real service (API and worker processes on a temporary SQLite database)
and a real headless Chromium, for the tests of what a person sees.

Chromium and ChromeDriver are Debian's (packages chromium, chromium-driver);
where they are missing and this runs as root with apt-get, they are
installed once; elsewhere these tests skip, saying why."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
KEY = "browser-test-key"


def _install_chromium() -> str | None:
    """None when Chromium is there (installed now if it can be); why not otherwise."""
    if Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists():
        return None
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        return "no Chromium: install Debian's chromium and chromium-driver (needs root and apt-get)"
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for args in (["apt-get", "update", "-q"], ["apt-get", "install", "-y", "-q", "chromium", "chromium-driver"]):
        done = subprocess.run(args, env=env, capture_output=True, text=True, timeout=900)
        if done.returncode != 0:
            return f"could not install Chromium ({' '.join(args)}): {done.stderr.strip()[-300:]}"
    return None


@pytest.fixture(scope="session")
def chromium_driver_factory(tmp_path_factory):
    why = _install_chromium()
    if why:
        pytest.skip(why)
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed (make install puts it in .venv)")

    drivers = []

    def make(width: int = 1400, height: int = 1100):
        options = webdriver.ChromeOptions()
        options.binary_location = CHROMIUM
        for arg in (
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            # The network is off: every host but the loopback fails to resolve.
            "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
            f"--window-size={width},{height}",
            f"--user-data-dir={tmp_path_factory.mktemp('chromium')}",
        ):
            options.add_argument(arg)
        driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
        driver.set_page_load_timeout(60)
        drivers.append(driver)
        return driver

    yield make
    for d in drivers:
        d.quit()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def service(tmp_path_factory):
    """A running service with keys (``KEY``): its base URL and the database URL."""
    from app.store.migrate import upgrade

    folder = tmp_path_factory.mktemp("service")
    url = f"sqlite:///{folder}/web.db"
    upgrade(url)
    port = _free_port()
    env = {**os.environ, "STRATOPLAN_DATABASE_URL": url, "STRATOPLAN_API_KEYS": f"crew:{KEY}"}
    api = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "--factory", "app.api.main:create_app", "--port", str(port)],
        env=env,
        stdout=open(folder / "api.log", "w"),
        stderr=subprocess.STDOUT,
    )
    worker = subprocess.Popen(
        [sys.executable, "-m", "app.worker", "--poll-s", "0.1"],
        env=env,
        stdout=open(folder / "worker.log", "w"),
        stderr=subprocess.STDOUT,
    )
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while True:
        try:
            urllib.request.urlopen(base + "/health", timeout=2)
            break
        except OSError:
            if time.monotonic() > deadline or api.poll() is not None:
                api.kill()
                worker.kill()
                raise RuntimeError("the API did not start: " + (folder / "api.log").read_text()[-2000:]) from None
            time.sleep(0.2)
    yield base, url
    for p in (api, worker):
        p.terminate()
    for p in (api, worker):
        try:
            p.wait(20)
        except subprocess.TimeoutExpired:
            p.kill()


def call(base: str, path: str, body: dict | None = None) -> dict:
    """A /v1 call with the service's key."""
    import json

    request = urllib.request.Request(
        base + path,
        data=None if body is None else json.dumps(body).encode(),
        headers={"X-API-Key": KEY, "Content-Type": "application/json"},
        method="GET" if body is None else "POST",
    )
    with urllib.request.urlopen(request, timeout=30) as r:
        return json.loads(r.read())


def finished(base: str, body: dict, timeout_s: float = 120) -> dict:
    """Submit and wait for the worker: the finished simulation."""
    job = call(base, "/v1/simulations", body)
    deadline = time.monotonic() + timeout_s
    while True:
        sim = call(base, f"/v1/simulations/{job['id']}?points=false")
        if sim["status"] not in ("queued", "running"):
            return sim
        if time.monotonic() > deadline:
            raise TimeoutError(f"simulation {job['id']} still {sim['status']}")
        time.sleep(0.2)
