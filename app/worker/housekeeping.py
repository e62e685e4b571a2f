"""A worker's housekeeping threads beside the job loop, so a long job delays
none of them: one fires due schedules, sweeps for notices and reads the
sounding drop folder; the other sends webhook notices, so a slow receiver
(each attempt may take its whole timeout) delays no schedule's slot. Every
worker runs both, and the claims (app.store.schedules and the
ingested_files key) keep them from doing anything twice.

A database error is logged and the thread tries again after a pause that
doubles up to 30 s, jittered, as the job loop does; any other error is
logged and the next round goes on.
"""

from __future__ import annotations

import random
import threading
import time
from datetime import UTC, datetime

from sqlalchemy.exc import SQLAlchemyError

from app.logs import get_logger
from app.service import ingest, schedules, webhooks
from app.settings import Settings

log = get_logger("worker.housekeeping")

#: Between two rounds [s].
ROUND_S = 1.0
#: Between two sweeps for finished runs without their notice [s].
SWEEP_S = 30.0
#: Webhook attempts per round, at most.
DELIVERIES_PER_ROUND = 10
# Pause after a database error (jittered down to half), doubled on each one in a row up to the cap [s].
_RETRY_S, _RETRY_MAX_S = 1.0, 30.0


class Housekeeper:
    """Runs :meth:`schedule_round` and :meth:`delivery_round` every ``ROUND_S``,
    each in a daemon thread of its own, until :meth:`stop`."""

    def __init__(self, factory, settings: Settings, round_s: float = ROUND_S):
        self.factory = factory
        self.settings = settings
        self.round_s = round_s
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=self._loop, args=(self.schedule_round,), name="housekeeping", daemon=True),
            threading.Thread(target=self._loop, args=(self.delivery_round,), name="webhooks", daemon=True),
        ]
        self._next_sweep = time.monotonic()
        self._next_scan = time.monotonic()
        template = settings.sounding_url_template
        # Downloads in threads of its own: a sounding server that never answers holds up no round.
        self.fetch = ingest.StationFetcher(template) if template else None

    def start(self) -> None:
        for thread in self._threads:
            thread.start()

    def stop(self, timeout_s: float = 30.0) -> None:
        self._stop.set()
        if self.fetch is not None:
            self.fetch.close()
        deadline = time.monotonic() + timeout_s
        for thread in self._threads:
            if thread.ident is not None:  # started
                thread.join(max(0.0, deadline - time.monotonic()))

    def _loop(self, work) -> None:
        pause, wait = _RETRY_S, 0.0
        while not self._stop.wait(wait):
            try:
                work()
            except SQLAlchemyError:
                wait = pause * random.uniform(0.5, 1.0)
                log.exception("database error; trying again in %.1f s", wait)
                pause = min(2 * pause, _RETRY_MAX_S)
                continue
            except Exception:  # a bug: log it, keep the worker and its next round
                log.exception("housekeeping round failed")
            pause, wait = _RETRY_S, self.round_s

    def round(self) -> None:
        """One round of both, in turn (``python -m app.worker --once``): the
        schedules waiting for a station's sounding fire once it is in."""
        self.schedule_round()
        if self.fetch is not None and self.fetch.wait(self.fetch.timeout_s + 5.0):
            self.schedule_round()
        self.delivery_round()

    def schedule_round(self) -> None:
        """Due schedules, and (when due) the sweep and the drop folder."""
        s = self.settings
        with self.factory() as session:
            schedules.fire_due(session, datetime.now(UTC), fetch=self.fetch)
            now = time.monotonic()
            if now >= self._next_sweep:
                webhooks.sweep(session)
                self._next_sweep = now + SWEEP_S
            if s.sounding_dir and time.monotonic() >= self._next_scan:
                ingest.scan(session, s.sounding_dir, s.sounding_dir_owner)
                self._next_scan = time.monotonic() + s.sounding_dir_scan_s

    def delivery_round(self) -> None:
        """Up to ``DELIVERIES_PER_ROUND`` due webhook attempts."""
        s = self.settings
        with self.factory() as session:
            for _ in range(DELIVERIES_PER_ROUND):
                if (
                    self._stop.is_set()
                    or webhooks.deliver_one(session, s.webhook_secret, s.webhook_timeout_s, s.webhook_max_attempts)
                    is None
                ):
                    break
