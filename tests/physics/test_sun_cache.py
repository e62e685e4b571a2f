"""The sun table is tabulated once per site and flight window in a process:
single predictions share it as ensemble members do (its solar positions are
the costliest part of a thermal flight's set-up)."""

from __future__ import annotations

from app import library
from app.physics import sun


def test_predictions_of_one_site_and_window_share_one_sun_table(monkeypatch):
    calls = []
    solar_elevation = sun.solar_elevation

    def counted(*args):
        calls.append(args)
        return solar_elevation(*args)

    monkeypatch.setattr(sun, "solar_elevation", counted)
    sun.SunTable.for_flight.cache_clear()
    when = "2026-03-02T09:00:00Z"  # a window no other test flies
    a = library.predict("weather-balloon-totex-1200", launch_time_utc=when)
    b = library.predict("weather-balloon-totex-1200", launch_time_utc=when, stack__payload__mass_kg=1.6)
    assert len(calls) == 1
    assert a.metrics != b.metrics  # two flights, one table
    library.predict("weather-balloon-totex-1200", launch_time_utc="2026-03-02T10:00:00Z")
    assert len(calls) == 2  # another window, another table
