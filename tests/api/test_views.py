"""The representations' details that hold whatever the machine's settings."""

import time
from datetime import UTC, datetime, timedelta, timezone

from app.api.views import timestamp


def test_a_stored_time_is_utc_whatever_the_local_time_zone(monkeypatch):
    # SQLite gives naive datetimes back; astimezone read them as local time,
    # so a server on New York time answered a job's created_at 5 h late.
    monkeypatch.setenv("TZ", "America/New_York")
    time.tzset()
    try:
        assert timestamp(datetime(2026, 1, 15, 12, 0, 0, 250000)) == "2026-01-15T12:00:00.250000Z"
        assert timestamp(datetime(2026, 1, 15, 12, 0, tzinfo=UTC)) == "2026-01-15T12:00:00Z"
        assert timestamp(datetime(2026, 1, 15, 13, 0, tzinfo=timezone(timedelta(hours=1)))) == "2026-01-15T12:00:00Z"
        assert timestamp(None) is None
    finally:
        monkeypatch.undo()
        time.tzset()
