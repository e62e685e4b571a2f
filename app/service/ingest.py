"""The sounding drop folder (``STRATOPLAN_SOUNDING_DIR``): the workers read
new files from it and store them as soundings.

A file is known by its name, size and modification time (the
``ingested_files`` table): a new file, or one rewritten in place, is read
once; the folder is never written to (it may be a read-only mount or a
synced directory). Recording the file is the claim: its unique key lets one
of several workers scanning together store it, in the transaction that
stores the sounding. A file that cannot be read is recorded with the reason
and logged, and not tried again until it changes. Hidden files (``.name``),
files modified in the last few seconds (still being written) and
subfolders are passed over.

With ``STRATOPLAN_SOUNDING_URL_TEMPLATE`` set, a schedule that flies the
latest sounding of a station has it fetched from that URL just before each
run fires (:func:`fetch_station`; the workers' :class:`StationFetcher`
downloads in threads of its own, each URL once per cool-down).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from concurrent import futures
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from urllib.parse import quote, urlsplit

from sqlalchemy import select, tuple_
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.errors import SoundingError
from app.logs import get_logger
from app.service import outbound
from app.service import predictions as svc
from app.soundings import Sounding, read_sounding
from app.soundings.model import same_station
from app.store.db import write_lock
from app.store.models import IngestedFileRow, SoundingRow

log = get_logger(__name__)

#: Larger files are recorded as refused, not read [bytes].
MAX_FILE_BYTES = 20_000_000
#: A file modified more recently than this may still be being written [s].
SETTLE_S = 2.0


@dataclass(frozen=True)
class Ingested:
    """What one scan did with one file: the sounding stored, or why not."""

    name: str
    sounding_id: int | None
    error: str | None


def scan(session: Session, folder: str | Path, owner: str = "", settle_s: float = SETTLE_S) -> list[Ingested]:
    """Store the new files of ``folder`` as ``owner``'s soundings."""
    root = Path(folder)
    try:
        entries = [(p, p.stat()) for p in sorted(root.iterdir()) if not p.name.startswith(".") and p.is_file()]
    except OSError as exc:
        log.warning("sounding folder %s cannot be read: %s", root, exc)
        return []
    cutoff = time.time_ns() - int(settle_s * 1e9)
    candidates = {(file_name(p), st.st_size, st.st_mtime_ns): p for p, st in entries if st.st_mtime_ns <= cutoff}
    if not candidates:
        return []
    key = tuple_(IngestedFileRow.name, IngestedFileRow.size, IngestedFileRow.mtime_ns)
    known = set()
    names = list(candidates)
    for i in range(0, len(names), 200):
        known |= {
            tuple(r)
            for r in session.execute(
                select(IngestedFileRow.name, IngestedFileRow.size, IngestedFileRow.mtime_ns).where(
                    key.in_(names[i : i + 200])
                )
            ).all()
        }
    session.rollback()
    out = []
    for k, path in candidates.items():
        if k not in known:
            done = ingest_file(session, path, k[1], k[2], owner)
            if done is not None:
                out.append(done)
    return out


def file_name(path: Path) -> str:
    """The file's name as text the database takes: a name that is not UTF-8
    (its bytes decoded with surrogates) shows those bytes as ``\\xff``."""
    return path.name.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def ingest_file(session: Session, path: Path, size: int, mtime_ns: int, owner: str) -> Ingested | None:
    """Record and store one file; None when another worker has it."""
    data: bytes | None = None
    error: str | None = None
    name = file_name(path)
    if size > MAX_FILE_BYTES:
        error = f"{name}: {size} bytes, over the {MAX_FILE_BYTES}-byte limit"
    else:
        try:
            data = path.read_bytes()
        except OSError as exc:
            error = f"{name}: cannot be read: {exc.strerror or exc}"
    record = IngestedFileRow(name=name, size=size, mtime_ns=mtime_ns)
    try:
        with write_lock(session):
            session.add(record)
            session.flush()  # the claim: a second worker's insert of the same file fails here, or at its commit
            if data is not None:
                try:
                    record.sounding_id = svc.store_sounding(session, data, None, name, owner, commit=False).id
                except SoundingError as exc:
                    error = str(exc)
                except Exception as exc:  # a reader's bug: record it, never stop the worker
                    log.exception("sounding folder: reading %s failed", name)
                    error = f"{name}: internal error ({type(exc).__name__}) reading it; see the worker log"
            record.error = error
            session.commit()
    except IntegrityError:
        session.rollback()
        return None
    if error:
        log.warning("sounding folder: %s not stored: %s", name, error)
    else:
        log.info("sounding folder: %s stored as sounding %d", name, record.sounding_id)
    return Ingested(name, record.sounding_id, error)


# --------------------------------------------------------------------------
# Fetching a station's sounding (STRATOPLAN_SOUNDING_URL_TEMPLATE)
# --------------------------------------------------------------------------

#: Radiosondes go up at these hours (UTC); ``{time}`` is the latest of them at or before the slot.
SYNOPTIC_HOURS = (0, 12)


def synoptic_time(t: datetime) -> datetime:
    """The latest 00 or 12 UTC at or before ``t``."""
    t = t.astimezone(UTC)
    hour = max(h for h in SYNOPTIC_HOURS if h <= t.hour)
    return t.replace(hour=hour, minute=0, second=0, microsecond=0)


def sounding_url(template: str, station: str, slot: datetime) -> str:
    """The template with ``{station}`` (URL-quoted) and ``{time}`` (a UTC
    datetime: ``{time:%Y%m%d%H}`` formats it) filled in."""
    return template.format(station=quote(station, safe=""), time=synoptic_time(slot))


@dataclass(frozen=True)
class Fetched:
    """What fetching a station's sounding gave a schedule's run: the sounding
    to fly (None: none came, and the run flies the newest stored, or fails
    saying there is none), why none came, and what the run should warn of."""

    url: str
    sounding_id: int | None = None
    error: str | None = None
    warnings: tuple[str, ...] = ()
    #: When the download this comes from was asked for (UTC); None: at once, as the run fires.
    asked_at: datetime | None = None


@dataclass(frozen=True)
class Download:
    """One download of a station's sounding file: the sounding read from it,
    or why there is none."""

    url: str
    sounding: Sounding | None
    error: str | None


def download(url: str, station: str, timeout_s: float = 10.0) -> Download:
    """Fetch and read the sounding file at ``url`` (``station``'s, for the log)."""
    if urlsplit(url).scheme not in ("http", "https"):
        log.warning("sounding URL %s is not http(s); not fetched", url)
        return Download(url, None, "not an http(s) URL")
    answer = outbound.request("GET", url, timeout_s=timeout_s, max_bytes=MAX_FILE_BYTES)
    if answer.error is not None:
        log.warning("sounding of %s: fetching %s failed: %s", station, url, answer.error)
        return Download(url, None, answer.error)
    data = answer.body
    if len(data) > MAX_FILE_BYTES:
        log.warning("sounding of %s: %s is over %d bytes; not stored", station, url, MAX_FILE_BYTES)
        return Download(url, None, f"over {MAX_FILE_BYTES} bytes")
    try:
        parsed = read_sounding(data, None, url)
        parsed.require_flight_levels(url)
    except SoundingError as exc:
        log.warning("sounding of %s: %s", station, exc)
        return Download(url, None, str(exc))
    return Download(url, parsed, None)


def store_download(session: Session, station: str, owner: str, got: Download) -> Fetched:
    """Store a download's sounding as ``owner``'s, unless one of the same
    station and observation time is stored already; what the run gets."""
    if got.sounding is None:
        return Fetched(got.url, None, got.error)
    parsed = got.sounding
    warnings: tuple[str, ...] = ()
    if not same_station(parsed.station, station):
        warnings = (
            f"the sounding fetched for station {station!r} ({got.url}) names station {parsed.station!r}; "
            "flown as fetched",
        )
        log.warning("sounding of %s: %s names station %r", station, got.url, parsed.station)
    existing = session.execute(
        select(SoundingRow.id).where(
            SoundingRow.owner == owner,
            SoundingRow.station == parsed.station,
            SoundingRow.observed_at == parsed.observed_at,
        )
    ).scalar_one_or_none()
    session.rollback()
    if existing is not None:
        return Fetched(got.url, int(existing), None, warnings)
    with write_lock(session):
        row = svc.save_sounding(session, parsed, owner)
    log.info("sounding of %s: %s stored as sounding %d", station, got.url, row.id)
    return Fetched(got.url, int(row.id), None, warnings)


def fetch_station(
    session: Session, station: str, slot: datetime, owner: str, *, template: str, timeout_s: float = 10.0
) -> Fetched:
    """Fetch the station's sounding for ``slot`` and store it as ``owner``'s
    (:func:`store_download`): the sounding the run flies, or why none came
    (logged)."""
    url = sounding_url(template, station, slot)
    return store_download(session, station, owner, download(url, station, timeout_s))


#: How long a URL's last download is used before it is fetched again [s]: a URL
#: that failed is not tried again sooner, and a file fetched is not downloaded
#: again for every slot of every schedule of its station.
REFETCH_AFTER_S = 300.0
#: Downloads under way at once, per worker.
FETCH_THREADS = 4
#: A URL not asked for in this long is forgotten [s].
FORGET_AFTER_S = 86_400.0


@dataclass
class _Url:
    """A URL's downloads: the last one's outcome (and when it was asked for
    and finished), and the one under way."""

    last: Download | None = None
    last_asked_at: datetime | None = None
    done_at: float = 0.0
    running: Future | None = None
    running_asked_at: datetime | None = None
    used_at: float = 0.0


class StationFetcher:
    """``fetch`` for the housekeeping thread's schedule rounds
    (:func:`app.service.schedules.fire_due`) that never holds a round on the
    network. Downloads run in threads of their own (``threads`` at once) and
    their outcome is kept by URL, so every schedule (and slot, and owner) that
    needs a URL shares one download:

    - the first time a URL is needed, its download starts and the call
      answers None: the schedule fires in a later round, once the file (or
      the failure) is in, at most ``timeout_s`` on; no other schedule waits;
    - after that the URL's last outcome is used at once, a failure included,
      and a new download starts in the background once it is
      ``refetch_after_s`` old: a server that is down costs one timeout per URL
      per cool-down, in a thread, and no round waits for it again.

    ``clock`` (monotonic seconds), ``utc_now`` and ``download`` are for tests."""

    def __init__(
        self,
        template: str,
        timeout_s: float = 10.0,
        refetch_after_s: float = REFETCH_AFTER_S,
        threads: int = FETCH_THREADS,
        clock=time.monotonic,
        utc_now=lambda: datetime.now(UTC),
        download=download,
    ):
        self.template, self.timeout_s, self.refetch_after_s = template, timeout_s, refetch_after_s
        self.clock, self.utc_now, self._download = clock, utc_now, download
        self._pool = ThreadPoolExecutor(threads, thread_name_prefix="sounding-fetch")
        self._lock = threading.Lock()
        self._urls: dict[str, _Url] = {}

    def __call__(self, session: Session, station: str, slot: datetime, owner: str) -> Fetched | None:
        """What a run of ``owner``'s gets of ``station``'s sounding for ``slot``;
        None while the URL's first download is under way."""
        url = sounding_url(self.template, station, slot)
        got, asked_at = self._outcome(url, station)
        if got is None:
            return None
        return dataclasses.replace(store_download(session, station, owner, got), asked_at=asked_at)

    def _outcome(self, url: str, station: str) -> tuple[Download | None, datetime | None]:
        now = self.clock()
        with self._lock:
            entry = self._urls.setdefault(url, _Url())
            entry.used_at = now
            if entry.running is not None and entry.running.done():
                entry.last, entry.done_at = entry.running.result()
                entry.last_asked_at, entry.running, entry.running_asked_at = entry.running_asked_at, None, None
            stale = entry.last is None or now - entry.done_at >= self.refetch_after_s
            if entry.running is None and stale:
                entry.running_asked_at = self.utc_now()
                entry.running = self._pool.submit(self._get, url, station)
            for old in [u for u, e in self._urls.items() if e.running is None and now - e.used_at > FORGET_AFTER_S]:
                del self._urls[old]
            return entry.last, entry.last_asked_at

    def _get(self, url: str, station: str) -> tuple[Download, float]:
        try:
            got = self._download(url, station, self.timeout_s)
        except Exception as exc:  # a bug: the URL's outcome says so, the thread goes on
            log.exception("sounding of %s: fetching %s failed", station, url)
            got = Download(url, None, f"internal error ({type(exc).__name__}); see the worker log")
        return got, self.clock()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Wait for the downloads under way (at most ``timeout_s``); whether there were any."""
        with self._lock:
            running = [e.running for e in self._urls.values() if e.running is not None]
        futures.wait(running, timeout_s)
        return bool(running)

    def close(self) -> None:
        """Stop: downloads under way finish in their threads (within their timeout), none start."""
        self._pool.shutdown(wait=False, cancel_futures=True)
