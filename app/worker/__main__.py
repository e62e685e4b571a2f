"""``python -m app.worker``: claim jobs with a lease and run them until SIGTERM.

SIGTERM or Ctrl-C lets the current job finish, then the worker exits.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import sys
import time

from app.service.jobs import work_one
from app.settings import Settings
from app.store import queue
from app.store.db import make_engine, make_sessionmaker
from app.store.migrate import NotMigrated, require_current


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m app.worker")
    ap.add_argument("--once", action="store_true", help="run the queue until it is empty, then exit")
    ap.add_argument("--poll-s", type=float, default=0.5, help="sleep between polls of an empty queue [s]")
    args = ap.parse_args(argv)
    settings = Settings()
    engine = make_engine(settings.database_url)
    try:
        require_current(engine)
    except NotMigrated as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    factory = make_sessionmaker(engine)
    worker_id = f"{socket.gethostname()}:{os.getpid()}"
    stopping = {"now": False}

    def stop(*_):
        stopping["now"] = True

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    print(f"worker {worker_id} on {settings.database_url}", flush=True)
    while not stopping["now"]:
        with factory() as s:
            queue.heartbeat(s, -1, worker_id, settings.lease_s)  # "seen" for /health
        job = work_one(factory, worker_id, settings.lease_s, settings.max_attempts)
        if job is None:
            if args.once:
                break
            time.sleep(args.poll_s)
        else:
            print(f"job {job} done", flush=True)
    engine.dispose()
    return 0


if __name__ == "__main__":
    sys.exit(main())
