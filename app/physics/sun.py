"""Sun position and irradiance (physics-model.md 6.2).

Solar position is NREL's SPA as implemented by pvlib (``spa_python``'s
numbers, from pvlib's ``spa`` module), a maintained implementation, rather
than hand-written astronomy. The flight needs the elevation at every step,
so it is tabulated once per flight on a time grid and interpolated in the
kernel.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from datetime import UTC
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike

from .constants import EARTH_RADIUS
from .vectorize import FloatOrArray

SOLAR_CONSTANT = 1361.0
"""Total solar irradiance at 1 AU [W/m2] (Kopp & Lean 2011)."""


def solar_elevation(latitude_deg: ArrayLike, longitude_deg: ArrayLike, unix_time_s: ArrayLike) -> FloatOrArray:
    """True (unrefracted) solar elevation [deg] by NREL SPA (pvlib).

    The same numbers as ``pvlib.solarposition.spa_python(times, lat, lon)
    ["elevation"]`` (its defaults: sea level, 1013.25 hPa, 12 C, delta T
    67 s), computed by pvlib's own SPA module without importing pandas or
    the rest of pvlib (see :func:`_spa`).

    Parameters
    ----------
    latitude_deg, longitude_deg : float or ndarray
        WGS-84 position [deg]: one place, or one per time (a track).
    unix_time_s : float or ndarray
        UTC seconds since 1970-01-01.
    """
    t = np.atleast_1d(np.asarray(unix_time_s, dtype=float))
    track = np.ndim(latitude_deg) > 0 or np.ndim(longitude_deg) > 0
    lat, lon = np.asarray(latitude_deg, dtype=float), np.asarray(longitude_deg, dtype=float)
    if track:
        lat, lon, t = (np.ravel(x) for x in np.broadcast_arrays(lat, lon, t))
    spa = _spa()
    if spa is not None:  # elementwise in the place as in the time
        position = spa.solar_position(_as_whole_nanoseconds(t), lat, lon, 0.0, 101325.0 / 100, 12.0, 67.0, 0.5667, 4)
        elevation = position[3]
    elif track:  # spa_python takes one place per call
        elevation = np.array(
            [_spa_python_elevation(float(lat[i]), float(lon[i]), t[i : i + 1])[0] for i in range(t.size)]
        )
    else:
        elevation = _spa_python_elevation(float(lat), float(lon), t)
    return float(elevation[0]) if not track and np.ndim(unix_time_s) == 0 else elevation


def _as_whole_nanoseconds(unix_time_s: np.ndarray) -> np.ndarray:
    """The times as ``spa_python`` passes them on: ``pd.to_datetime(t,
    unit="s")`` keeps whole nanoseconds (whole seconds, then the fraction
    rounded to 9 digits), and pvlib divides them back into seconds."""
    whole = unix_time_s.astype(np.int64)
    fraction = np.round(unix_time_s - whole, 9)
    return (whole * 1_000_000_000 + (fraction * 1e9).astype(np.int64)) / 1e9


@functools.cache
def _spa() -> ModuleType | None:
    """pvlib's SPA module (``pvlib/spa.py``, numpy only), loaded from its file
    without running ``pvlib/__init__``, which imports every pvlib module,
    pandas and much of scipy (~0.5 s of a CLI flight). None when it cannot be
    loaded that way or would be numba-compiled (``PVLIB_USE_NUMBA``):
    ``spa_python`` is then called as before."""
    import importlib.util
    from pathlib import Path

    try:
        package = importlib.util.find_spec("pvlib")
        if package is None or package.origin is None:
            return None
        spec = importlib.util.spec_from_file_location(
            "app.physics._pvlib_spa", Path(package.origin).with_name("spa.py")
        )
        if spec is None or spec.loader is None:
            return None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except (ImportError, OSError):
        return None
    return None if module.USE_NUMBA else module


def _spa_python_elevation(latitude_deg: float, longitude_deg: float, t: np.ndarray) -> np.ndarray:
    """The elevation by pvlib's ``spa_python`` itself (pandas times)."""
    import pandas as pd
    from pvlib.solarposition import spa_python

    times = pd.DatetimeIndex(pd.to_datetime(t, unit="s", utc=True))
    elevation: np.ndarray = spa_python(times, latitude_deg, longitude_deg)["elevation"].to_numpy()
    return elevation


def top_of_atmosphere_irradiance(day_of_year: ArrayLike) -> FloatOrArray:
    """I_sun = 1361 (1 + 0.033 cos(2 pi doy / 365)) [W/m2] (physics-model.md 6.2)."""
    return SOLAR_CONSTANT * (1.0 + 0.033 * np.cos(2.0 * np.pi * np.asarray(day_of_year) / 365.0))


def horizon_depression(altitude_m: ArrayLike) -> FloatOrArray:
    """How far below the horizon the sun stays visible at altitude Z [rad]:
    acos(R_E / (R_E + Z))."""
    return np.arccos(EARTH_RADIUS / (EARTH_RADIUS + np.asarray(altitude_m, dtype=float)))


@dataclass(frozen=True)
class SunTable:
    """The sun's subsolar point tabulated for one flight, so the kernel has the
    sun's elevation wherever a body drifts: sin e = sin(phi) sin(delta) +
    cos(phi) cos(delta) cos(lambda - lambda_s) (spherical astronomy; delta the
    declination, lambda_s the subsolar longitude). Both are read off SPA's
    elevations at the north pole (e = delta) and at (0, 0) and (0, 90 E)
    (cos(delta) cos(lambda_s) and cos(delta) sin(lambda_s)), so the kernel
    gives SPA's elevation to within its parallax (0.006 deg) at any position.

    Attributes
    ----------
    t0_s : float
        Flight time of the first entry [s since launch].
    step_s : float
    declination_rad : ndarray
        delta [rad].
    subsolar_longitude_rad : ndarray
        lambda_s [rad], unwrapped (continuous, so it interpolates linearly).
    irradiance_W_m2 : float
        Top-of-atmosphere irradiance on the launch day.
    """

    t0_s: float
    step_s: float
    declination_rad: np.ndarray
    subsolar_longitude_rad: np.ndarray
    irradiance_W_m2: float

    @staticmethod
    @functools.lru_cache(maxsize=16)
    def for_flight(
        latitude_deg: float, longitude_deg: float, launch_unix_s: float, duration_s: float, step_s: float = 300.0
    ) -> SunTable:
        """Tabulate from 12 h before launch to 12 h after ``duration_s`` (an
        ensemble member may launch up to 12 h either side). The subsolar point
        is the same for every site; the site is the cache's key as before. Kept
        per process for the last few flight windows: the solar position is the
        costliest part of a thermal flight's set-up, and launch-day runs repeat
        the same window."""
        from datetime import datetime

        t = np.arange(-43_200.0, duration_s + 43_200.0 + step_s, step_s)
        when = launch_unix_s + t
        pole = np.radians(solar_elevation(90.0, 0.0, when))
        a = np.sin(np.radians(solar_elevation(0.0, 0.0, when)))
        b = np.sin(np.radians(solar_elevation(0.0, 90.0, when)))
        doy = datetime.fromtimestamp(launch_unix_s, UTC).timetuple().tm_yday
        return SunTable(
            float(t[0]), float(step_s), pole, np.unwrap(np.arctan2(b, a)), float(top_of_atmosphere_irradiance(doy))
        )

    def packed(self) -> np.ndarray:
        """[t0, step, irradiance, declinations..., subsolar longitudes...] for the kernel."""
        return np.concatenate(
            [[self.t0_s, self.step_s, self.irradiance_W_m2], self.declination_rad, self.subsolar_longitude_rad]
        )
