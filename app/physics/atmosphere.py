"""Atmosphere models: US Standard Atmosphere 1976, the paper's piecewise model,
and measured (radiosonde) profiles; plus the tabulated environment the
integrator reads.

All functions take *geometric* altitude above mean sea level [m] and return
SI values. Scalars in give floats out, arrays in give arrays out.

References
----------
- U.S. Standard Atmosphere, 1976, NOAA-S/T 76-1562, Tables 1-4 and Eqs. 18,
  23, 33a/b, 42 (geopotential layers to 86 km).
- Li et al. 2025, Aerospace 12(8) 727, Eqs. 1-5 (0-32 km), with the 20-32 km
  temperature typo fixed as in physics-model.md 2.1.
- physics-model.md 2.2 for the measured-profile rules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import overload

import numpy as np
from numpy.typing import ArrayLike

from .constants import (
    EARTH_RADIUS,
    MIN_DEWPOINT_K,
    MOLAR_MASS_AIR,
    MOLAR_MASS_WATER,
    SEA_LEVEL_DENSITY,
    SEA_LEVEL_PRESSURE,
    SEA_LEVEL_TEMPERATURE,
    STANDARD_GRAVITY,
    UNIVERSAL_GAS_CONSTANT,
    USSA_EARTH_RADIUS,
    USSA_GAS_CONSTANT,
)
from .jit import inlined
from .vectorize import FloatArray, FloatOrArray, elementwise

# US-1976 geopotential layer bases [m'] and lapse rates [K/m'] (Table 4).
_USSA_BASE_H = np.array([0.0, 11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0, 84_852.0])
_USSA_LAPSE = np.array([-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3])
_USSA_GMR = STANDARD_GRAVITY * MOLAR_MASS_AIR / USSA_GAS_CONSTANT  # g0 M / R* [K/m']

#: Highest geometric altitude of the US-1976 lower atmosphere [m] (86 km).
USSA_TOP_GEOMETRIC_M = 86_000.0


def _layer_base_values() -> tuple[FloatArray, FloatArray]:
    """Base temperatures [K] and pressures [Pa] of the US-1976 layers."""
    temperatures = [SEA_LEVEL_TEMPERATURE]
    pressures: list[FloatOrArray] = [SEA_LEVEL_PRESSURE]
    for i, lapse in enumerate(_USSA_LAPSE[:-1]):
        dh = _USSA_BASE_H[i + 1] - _USSA_BASE_H[i]
        t_b, p_b = temperatures[-1], pressures[-1]
        temperatures.append(t_b + lapse * dh)
        pressures.append(_pressure_in_layer(p_b, t_b, lapse, dh))
    return np.array(temperatures), np.array(pressures)


@overload
def _pressure_in_layer(
    base_pressure: FloatOrArray, base_temperature: FloatOrArray, lapse: FloatOrArray, dh: FloatArray
) -> FloatArray: ...
@overload
def _pressure_in_layer(base_pressure: float, base_temperature: float, lapse: float, dh: float) -> FloatOrArray: ...
def _pressure_in_layer(
    base_pressure: FloatOrArray, base_temperature: FloatOrArray, lapse: FloatOrArray, dh: FloatOrArray
) -> FloatOrArray:
    """Hydrostatic pressure [Pa] at dh [m'] above a layer base (US-1976 Eqs. 33a/b)."""
    dh = np.asarray(dh, dtype=float)
    if np.ndim(lapse) == 0 and lapse == 0.0:
        return base_pressure * np.exp(-_USSA_GMR * dh / base_temperature)
    lapse = np.asarray(lapse, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        gradient = base_pressure * (base_temperature / (base_temperature + lapse * dh)) ** (
            _USSA_GMR / np.where(lapse == 0.0, 1.0, lapse)
        )
    isothermal = base_pressure * np.exp(-_USSA_GMR * dh / base_temperature)
    return np.where(lapse == 0.0, isothermal, gradient)


_USSA_BASE_T, _USSA_BASE_P = _layer_base_values()


@dataclass(frozen=True)
class AtmosphereState:
    """Air state at one or more altitudes.

    Attributes
    ----------
    temperature : float or ndarray
        Air temperature [K].
    pressure : float or ndarray
        Air pressure [Pa].
    density : float or ndarray
        Air density [kg/m3].
    """

    temperature: float | np.ndarray
    pressure: float | np.ndarray
    density: float | np.ndarray


@overload
def geopotential_altitude(altitude: float, earth_radius: float = ...) -> float: ...
@overload
def geopotential_altitude(altitude: FloatArray, earth_radius: float = ...) -> FloatArray: ...
@overload
def geopotential_altitude(altitude: ArrayLike, earth_radius: float = ...) -> FloatOrArray: ...
def geopotential_altitude(altitude: ArrayLike, earth_radius: float = USSA_EARTH_RADIUS) -> FloatOrArray:
    """Geopotential altitude H = r0 Z / (r0 + Z) [m'] of a geometric altitude Z [m]."""
    z = np.asarray(altitude, dtype=float)
    return earth_radius * z / (earth_radius + z)


@overload
def geometric_altitude(geopotential: float, earth_radius: float = ...) -> float: ...
@overload
def geometric_altitude(geopotential: FloatArray, earth_radius: float = ...) -> FloatArray: ...
@overload
def geometric_altitude(geopotential: ArrayLike, earth_radius: float = ...) -> FloatOrArray: ...
def geometric_altitude(geopotential: ArrayLike, earth_radius: float = USSA_EARTH_RADIUS) -> FloatOrArray:
    """Geometric altitude Z = r0 H / (r0 - H) [m] of a geopotential altitude H [m']."""
    h = np.asarray(geopotential, dtype=float)
    return earth_radius * h / (earth_radius - h)


@inlined
def gravity_at(altitude: float) -> float:
    """Gravitational acceleration g(Z) = g0 (R_E / (R_E + Z))^2 [m/s2] at a
    geometric altitude Z [m] above mean sea level."""
    r = EARTH_RADIUS / (EARTH_RADIUS + altitude)
    return STANDARD_GRAVITY * r * r


_gravity = elementwise(gravity_at)


def gravity(altitude: ArrayLike) -> FloatOrArray:
    """Gravitational acceleration g(Z) = g0 (R_E / (R_E + Z))^2 [m/s2] (:func:`gravity_at`).

    Parameters
    ----------
    altitude : float or ndarray
        Geometric altitude above mean sea level [m].
    """
    return _gravity(altitude)


def _as_output(x: FloatOrArray, scalar: bool) -> FloatOrArray:
    return float(x) if scalar else x


def standard_atmosphere(altitude: ArrayLike) -> AtmosphereState:
    """US Standard Atmosphere 1976, geometric altitude -5 km to 86 km.

    Parameters
    ----------
    altitude : float or ndarray
        Geometric altitude above mean sea level [m]. Values above 86 km are
        computed with the 71-84.852 km' layer extended (outside the standard).

    Returns
    -------
    AtmosphereState
        ``temperature`` [K], ``pressure`` [Pa], ``density`` [kg/m3], with the
        shape of ``altitude``.
    """
    z = np.asarray(altitude, dtype=float)
    scalar = z.ndim == 0
    h = geopotential_altitude(np.atleast_1d(z))
    layer = np.clip(np.searchsorted(_USSA_BASE_H, h, side="right") - 1, 0, len(_USSA_LAPSE) - 1)
    lapse = _USSA_LAPSE[layer]
    dh = h - _USSA_BASE_H[layer]
    t_base = _USSA_BASE_T[layer]
    temperature = t_base + lapse * dh
    pressure = _pressure_in_layer(_USSA_BASE_P[layer], t_base, lapse, dh)
    density = pressure * MOLAR_MASS_AIR / (USSA_GAS_CONSTANT * temperature)
    if scalar:
        return AtmosphereState(float(temperature[0]), float(pressure[0]), float(density[0]))
    return AtmosphereState(temperature.reshape(z.shape), pressure.reshape(z.shape), density.reshape(z.shape))


def li2025_atmosphere(altitude: ArrayLike) -> AtmosphereState:
    """The paper's piecewise atmosphere (Li et al. 2025 Eqs. 1-5), 0-32 km.

    The 20-32 km temperature is 221.552 W (the extracted paper text prints
    216.65 W, a typo: physics-model.md 2.1). Above 32 km it is continued with
    the US-1976 layers from its own 32 km values, so a flight that climbs past
    the paper's range does not fall off a cliff.

    Parameters
    ----------
    altitude : float or ndarray
        Geometric altitude above mean sea level [m].
    """
    z = np.asarray(altitude, dtype=float)
    scalar = z.ndim == 0
    z1 = np.atleast_1d(z)
    h_km = geopotential_altitude(z1) / 1000.0  # H = Z / (1 + Z/R0)
    low = h_km <= 11.0
    mid = (h_km > 11.0) & (h_km <= 20.0)
    high = h_km > 20.0
    w = np.empty_like(h_km)
    w[low] = 1.0 - h_km[low] / 44.3308
    w[mid] = np.exp((14.9647 - h_km[mid]) / 6.3416)
    w[high] = 1.0 + (h_km[high] - 24.9021) / 221.552
    t = np.where(low, SEA_LEVEL_TEMPERATURE * w, np.where(mid, 216.65, 221.552 * w))
    p = np.where(
        low,
        SEA_LEVEL_PRESSURE * w**5.2559,
        np.where(mid, 0.11953 * SEA_LEVEL_PRESSURE * w, 0.025158 * SEA_LEVEL_PRESSURE * w**-34.1629),
    )
    rho = np.where(
        low,
        SEA_LEVEL_DENSITY * w**4.2559,
        np.where(mid, 0.15898 * SEA_LEVEL_DENSITY * w, 0.032722 * SEA_LEVEL_DENSITY * w**-35.1629),
    )
    above = h_km > 32.0
    if np.any(above):
        w32 = 1.0 + (32.0 - 24.9021) / 221.552
        t32, p32 = 221.552 * w32, 0.025158 * SEA_LEVEL_PRESSURE * w32**-34.1629
        t_a, p_a = continue_standard_lapse(32_000.0, t32, p32, geopotential_altitude(z1[above]))
        t[above], p[above] = t_a, p_a
        rho[above] = p_a * MOLAR_MASS_AIR / (UNIVERSAL_GAS_CONSTANT * t_a)
    if scalar:
        return AtmosphereState(float(t[0]), float(p[0]), float(rho[0]))
    return AtmosphereState(t.reshape(z.shape), p.reshape(z.shape), rho.reshape(z.shape))


def continue_standard_lapse(
    start_geopotential: float, start_temperature: float, start_pressure: float, geopotential: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Continue an atmosphere upward (or downward) with the US-1976 lapse rates.

    Starts from a known state (e.g. the top level of a sounding) and
    integrates the hydrostatic equation through the US-1976 layer lapse rates
    (physics-model.md 2.2: continuous, hydrostatic).

    Parameters
    ----------
    start_geopotential : float
        Geopotential altitude of the known state [m'].
    start_temperature, start_pressure : float
        Temperature [K] and pressure [Pa] there.
    geopotential : ndarray
        Geopotential altitudes to evaluate [m'].

    Returns
    -------
    (temperature, pressure) : tuple of ndarray
        [K], [Pa].
    """
    h = np.atleast_1d(np.asarray(geopotential, dtype=float))
    h0 = float(start_geopotential)
    # Breakpoints from the start outward through every US-1976 base, with the
    # temperature and pressure carried continuously across each.
    up = _USSA_BASE_H[_USSA_BASE_H > h0]
    down = _USSA_BASE_H[_USSA_BASE_H < h0][::-1]
    t_out = np.empty_like(h)
    p_out = np.empty_like(h)
    for bases, mask in ((up, h >= h0), (down, h < h0)):
        if not np.any(mask):
            continue
        sign = 1.0 if bases is up else -1.0
        edges = np.concatenate([[h0], bases])
        temps = [float(start_temperature)]
        press = [float(start_pressure)]
        lapses = []
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            lapse = _USSA_LAPSE[_layer_index(min(a, b))]
            lapses.append(lapse)
            press.append(float(_pressure_in_layer(press[-1], temps[-1], lapse, b - a)))
            temps.append(temps[-1] + lapse * (b - a))
        lapses.append(_USSA_LAPSE[_layer_index(edges[-1] if sign > 0 else edges[-1] - 1.0)])
        target = h[mask]
        seg = np.searchsorted(sign * edges, sign * target, side="right") - 1
        seg = np.clip(seg, 0, len(edges) - 1)
        lapse = np.asarray(lapses)[seg]
        dh = target - edges[seg]
        t_b = np.asarray(temps)[seg]
        t_out[mask] = t_b + lapse * dh
        p_out[mask] = _pressure_in_layer(np.asarray(press)[seg], t_b, lapse, dh)
    return t_out, p_out


def _layer_index(geopotential: float) -> int:
    return int(np.clip(np.searchsorted(_USSA_BASE_H, geopotential, side="right") - 1, 0, len(_USSA_LAPSE) - 1))


def heights_from_pressure(pressure: ArrayLike, temperature: ArrayLike, surface_height: float) -> FloatArray:
    """Hypsometric heights of sounding levels that have pressure but no height.

    Integrates dZ = (R T_mean / g) d ln P from the surface up, in geopotential
    metres, then converts to geometric altitude (physics-model.md 2.2).

    Parameters
    ----------
    pressure : ndarray
        Level pressures, surface first, decreasing [Pa].
    temperature : ndarray
        Level (virtual) temperatures [K].
    surface_height : float
        Geometric height of the first level [m].

    Returns
    -------
    ndarray
        Geometric heights of the levels [m].
    """
    p = np.asarray(pressure, dtype=float)
    t = np.asarray(temperature, dtype=float)
    r_air = UNIVERSAL_GAS_CONSTANT / MOLAR_MASS_AIR
    t_mean = 0.5 * (t[1:] + t[:-1])
    dh = r_air * t_mean / STANDARD_GRAVITY * np.log(p[:-1] / p[1:])
    h = geopotential_altitude(surface_height) + np.concatenate([[0.0], np.cumsum(dh)])
    return geometric_altitude(h)


def vapour_pressure_Pa(dewpoint_K: ArrayLike) -> FloatOrArray:
    """Water vapour pressure of air with this dewpoint [Pa]: the saturation
    pressure over water at the dewpoint, e = 611.2 exp(17.67 Td / (Td + 243.5))
    with Td in deg C (Bolton 1980, Mon. Wea. Rev. 108, 1046, eq. 10: within
    0.3 % from -35 to 35 C)."""
    td = np.asarray(dewpoint_K, dtype=float) - 273.15
    e = 611.2 * np.exp(17.67 * td / (td + 243.5))
    return float(e) if e.ndim == 0 else e


def virtual_temperature_K(temperature_K: ArrayLike, pressure_Pa: ArrayLike, vapour_pressure: ArrayLike) -> FloatOrArray:
    """Virtual temperature [K]: the temperature at which dry air has the density
    of this moist air, Tv = T / (1 - (e / P) (1 - M_w / M_air)) (Dalton's law
    over the dry air and vapour; vapour pressure ``e`` [Pa], clipped to [0, P])."""
    t = np.asarray(temperature_K, dtype=float)
    p = np.asarray(pressure_Pa, dtype=float)
    e = np.clip(np.asarray(vapour_pressure, dtype=float), 0.0, p)
    tv = t / (1.0 - (e / p) * (1.0 - MOLAR_MASS_WATER / MOLAR_MASS_AIR))
    return float(tv) if tv.ndim == 0 else tv


def level_virtual_temperatures(
    temperature_K: ArrayLike, pressure_Pa: ArrayLike, dewpoint_K: ArrayLike | None
) -> FloatArray:
    """Each level's virtual temperature [K]: its temperature where it has no
    dewpoint (or no dewpoint is given), else with the dewpoint's vapour
    pressure, capped at saturation at the level's temperature (a dewpoint a
    sensor puts above the temperature is saturated air)."""
    t = np.asarray(temperature_K, dtype=float)
    if dewpoint_K is None:
        return t.copy()
    td = np.asarray(dewpoint_K, dtype=float)
    humid = np.isfinite(td)
    e = np.where(humid, vapour_pressure_Pa(np.where(humid, np.minimum(td, t), t)), 0.0)
    return np.asarray(virtual_temperature_K(t, pressure_Pa, e), dtype=float)


def mean_layer_temperature(
    pressure_bottom_Pa: float, pressure_top_Pa: float, height_bottom_m: float, height_top_m: float
) -> float:
    """Mean (virtual) temperature [K] of the air between two levels, from their
    pressures and geometric heights: the hypsometric equation read backwards,
    T = g0 (H_top - H_bottom) / (R ln(P_bottom / P_top)) in geopotential metres
    (the inverse of :func:`heights_from_pressure` over one layer)."""
    r_air = UNIVERSAL_GAS_CONSTANT / MOLAR_MASS_AIR
    dh = geopotential_altitude(height_top_m) - geopotential_altitude(height_bottom_m)
    return float(STANDARD_GRAVITY * dh / (r_air * math.log(pressure_bottom_Pa / pressure_top_Pa)))


# ---------------------------------------------------------------------------
# The tabulated environment the integrator reads.
# ---------------------------------------------------------------------------

#: Grid spacing of the tabulated environment [m]. Linear interpolation of
#: pressure between nodes 10 m apart errs by (dz/H)^2/8 ~ 3e-7 relative.
TABLE_SPACING_M = 10.0
TABLE_BOTTOM_M = -2_000.0
TABLE_TOP_M = USSA_TOP_GEOMETRIC_M

ATMOSPHERE_MODELS = ("ussa1976", "li2025")


@dataclass(frozen=True)
class WindProfile:
    """Horizontal wind by geometric altitude, interpolated linearly in u and v.

    Attributes
    ----------
    altitude_m : ndarray
        Geometric altitudes of the levels, increasing [m].
    u_m_s, v_m_s : ndarray
        Wind toward the east and toward the north [m/s].
    above_top : str
        ``"hold"`` keeps the top wind above the last level, ``"zero"`` sets it to 0.
    """

    altitude_m: np.ndarray
    u_m_s: np.ndarray
    v_m_s: np.ndarray
    above_top: str = "hold"

    @staticmethod
    def calm() -> WindProfile:
        """No wind anywhere."""
        return WindProfile(np.array([0.0]), np.array([0.0]), np.array([0.0]))

    @staticmethod
    def constant(u_m_s: float, v_m_s: float) -> WindProfile:
        """The same wind at every altitude."""
        return WindProfile(np.array([0.0]), np.array([float(u_m_s)]), np.array([float(v_m_s)]))

    def at(self, altitude: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(u, v) [m/s] at geometric altitude(s) [m]."""
        z = np.asarray(altitude, dtype=float)
        u = np.interp(z, self.altitude_m, self.u_m_s)
        v = np.interp(z, self.altitude_m, self.v_m_s)
        if self.above_top == "zero" and len(self.altitude_m) > 1:
            top = self.altitude_m[-1]
            u = np.where(z > top, 0.0, u)
            v = np.where(z > top, 0.0, v)
        return u, v


def wind_components(speed_m_s: ArrayLike, direction_from_deg: ArrayLike) -> tuple[FloatOrArray, FloatOrArray]:
    """u (east), v (north) [m/s] of a wind blowing FROM ``direction_from_deg``.

    Meteorological convention, degrees clockwise from north:
    u = -speed sin(dir), v = -speed cos(dir) (physics-model.md 2.2).
    """
    d = np.radians(np.asarray(direction_from_deg, dtype=float))
    s = np.asarray(speed_m_s, dtype=float)
    return -s * np.sin(d), -s * np.cos(d)


@dataclass(frozen=True)
class ProfileSource:
    """Where a measured profile came from: a radiosonde's station, position and
    time, and the heights it measured between (what a launch is checked against).

    Attributes
    ----------
    station : str or None
    latitude_deg, longitude_deg : float or None
        Station position (WGS-84); None when the file does not say.
    observed_unix_s : float or None
        Observation time [s since 1970-01-01 UTC]; None when the file does not say.
    bottom_m, top_m : float
        Lowest and highest measured levels [m MSL].
    wind_top_m : float
        Highest level with a measured wind [m MSL]; ``-inf`` when the profile
        has none, ``inf`` when not recorded.
    wind_bottom_m : float
        Lowest level with a measured wind [m MSL]; ``inf`` when the profile
        has none, ``-inf`` when not recorded.
    """

    station: str | None
    latitude_deg: float | None
    longitude_deg: float | None
    observed_unix_s: float | None
    bottom_m: float
    top_m: float
    wind_top_m: float = float("inf")
    wind_bottom_m: float = float("-inf")


@dataclass(frozen=True)
class Environment:
    """Air and wind tabulated on a uniform altitude grid for the integrator.

    Build one with :meth:`standard` or :meth:`from_levels`; it is immutable
    and can be reused across many simulations (the table is built once).

    Attributes
    ----------
    name : str
        Which model made it (``ussa1976``, ``li2025``, ``measured``).
    altitude_m : ndarray
        Grid of geometric altitudes [m], uniform spacing.
    temperature_K, pressure_Pa, density_kg_m3, wind_u_m_s, wind_v_m_s : ndarray
        Air state and wind at the grid nodes.
    measured_top_m : float
        Top of measured air [m]; ``inf`` for a model atmosphere.
    ground_temperature_K : float
        Air temperature at the lowest measured level or the model's sea level.
    source : ProfileSource or None
        The radiosonde a measured profile came from (None: a model, or levels without provenance).
    wind_levels_m : tuple of float or None
        Heights [m MSL] of the levels the wind was given at, increasing (empty:
        no wind was given, the air is calm); None when not recorded.
    """

    name: str
    altitude_m: np.ndarray
    temperature_K: np.ndarray
    pressure_Pa: np.ndarray
    density_kg_m3: np.ndarray
    wind_u_m_s: np.ndarray
    wind_v_m_s: np.ndarray
    measured_top_m: float = float("inf")
    source: ProfileSource | None = None
    wind_levels_m: tuple[float, ...] | None = None

    def with_winds(
        self, altitude_m: ArrayLike, wind_u_m_s: ArrayLike, wind_v_m_s: ArrayLike, wind_above_top: str = "hold"
    ) -> Environment:
        """This air with the wind of the levels given (u, v linear in height
        between them, held or zeroed above the top, held below the lowest),
        and their heights recorded; levels without a wind are left out by the
        caller, so they are interpolated over, not flown as calm."""
        z = np.asarray(altitude_m, dtype=float)
        if len(z) == 0:
            return replace(self, wind_levels_m=())
        wind = WindProfile(z, np.asarray(wind_u_m_s, dtype=float), np.asarray(wind_v_m_s, dtype=float), wind_above_top)
        u, v = wind.at(self.altitude_m)
        if wind_above_top == "zero" and len(z) == 1:
            u = np.where(self.altitude_m > z[0], 0.0, u)
            v = np.where(self.altitude_m > z[0], 0.0, v)
        return replace(self, wind_u_m_s=u, wind_v_m_s=v, wind_levels_m=tuple(np.unique(z).tolist()))

    @property
    def packed(self) -> np.ndarray:
        """The kernel's table: rows T, P, rho, u, v over ``altitude_m``; built on
        first use (a sounding's environment passes through intermediate ones)."""
        packed = self.__dict__.get("_packed")
        if packed is None:
            packed = np.ascontiguousarray(
                np.vstack([self.temperature_K, self.pressure_Pa, self.density_kg_m3, self.wind_u_m_s, self.wind_v_m_s])
            )
            object.__setattr__(self, "_packed", packed)
        return packed

    @property
    def spacing_m(self) -> float:
        return float(self.altitude_m[1] - self.altitude_m[0])

    @staticmethod
    def standard(model: str = "ussa1976", wind: WindProfile | None = None) -> Environment:
        """A model atmosphere (``ussa1976`` or ``li2025``) with an optional wind profile."""
        z = _grid()
        if model == "ussa1976":
            air = standard_atmosphere(z)
        elif model == "li2025":
            air = li2025_atmosphere(z)
        else:
            raise ValueError(f"unknown atmosphere model {model!r}; choose one of {ATMOSPHERE_MODELS}")
        u, v = (wind or WindProfile.calm()).at(z)
        return Environment(
            model, z, np.asarray(air.temperature), np.asarray(air.pressure), np.asarray(air.density), u, v
        )

    @staticmethod
    def from_levels(
        altitude_m: ArrayLike,
        temperature_K: ArrayLike,
        pressure_Pa: ArrayLike,
        wind_u_m_s: ArrayLike | None = None,
        wind_v_m_s: ArrayLike | None = None,
        wind_above_top: str = "hold",
        dewpoint_K: ArrayLike | None = None,
    ) -> Environment:
        """A measured profile from sounding levels (physics-model.md 2.2).

        T is interpolated linearly in altitude, ln P linearly, u and v
        linearly. Above the top level the US-1976 lapse rates continue from
        the top's T and P; below the lowest level the US-1976 lapse rates
        continue downward. The top wind is held (``wind_above_top="hold"``)
        or zeroed (``"zero"``). Levels with a dewpoint make the air's density
        that of moist air (:func:`virtual_temperature_K`; the temperature
        stays the air's): each level's virtual-temperature excess, 0 at a
        level without a dewpoint (a sonde's missing dewpoint is air too dry
        to measure), is interpolated linearly in altitude like T, held below
        the lowest level and 0 above the top.

        Parameters
        ----------
        altitude_m : array_like
            Geometric level heights [m], strictly increasing.
        temperature_K, pressure_Pa : array_like
            Level temperature [K] and pressure [Pa].
        wind_u_m_s, wind_v_m_s : array_like, optional
            Wind toward east / north [m/s]; calm if omitted.
        dewpoint_K : array_like, optional
            Level dewpoint [K], NaN where a level has none; dry air if omitted.

        Raises
        ------
        ValueError
            Naming the level at fault when the levels are not usable.
        """
        z_l = np.asarray(altitude_m, dtype=float)
        t_l = np.asarray(temperature_K, dtype=float)
        p_l = np.asarray(pressure_Pa, dtype=float)
        n = len(z_l)
        if n < 2:
            raise ValueError("a measured profile needs at least 2 levels")
        if not (len(t_l) == len(p_l) == n):
            raise ValueError("altitude, temperature and pressure must have the same number of levels")
        u_l = np.zeros(n) if wind_u_m_s is None else np.asarray(wind_u_m_s, dtype=float)
        v_l = np.zeros(n) if wind_v_m_s is None else np.asarray(wind_v_m_s, dtype=float)
        # Checked with whole-array tests, each level named by the first that fails (in level order).
        finite = np.isfinite(z_l) & np.isfinite(t_l) & np.isfinite(p_l)
        positive = ~finite | ((t_l > 0) & (p_l > 0))
        rising = np.r_[True, ~(finite[1:] & finite[:-1]) | (z_l[1:] > z_l[:-1])]
        falling = np.r_[True, ~(finite[1:] & finite[:-1]) | (p_l[1:] < p_l[:-1])]
        ok = finite & positive & rising & falling
        if not ok.all():
            i = int(np.argmin(ok))
            if not finite[i]:
                raise ValueError(f"level {i}: altitude, temperature and pressure must be finite numbers")
            if not positive[i]:
                raise ValueError(f"level {i}: temperature and pressure must be positive (got {t_l[i]} K, {p_l[i]} Pa)")
            if not rising[i]:
                raise ValueError(f"level {i}: altitude {z_l[i]} m is not above the previous level ({z_l[i - 1]} m)")
            raise ValueError(f"level {i}: pressure {p_l[i]} Pa does not decrease with altitude")
        if wind_above_top not in ("hold", "zero"):
            raise ValueError("wind_above_top must be 'hold' or 'zero'")
        z = _grid()
        t = np.interp(z, z_l, t_l)
        p = np.exp(np.interp(z, z_l, np.log(p_l)))
        above = z > z_l[-1]
        if np.any(above):
            t[above], p[above] = continue_standard_lapse(
                geopotential_altitude(z_l[-1]), t_l[-1], p_l[-1], geopotential_altitude(z[above])
            )
        below = z < z_l[0]
        if np.any(below):
            t[below], p[below] = continue_standard_lapse(
                geopotential_altitude(z_l[0]), t_l[0], p_l[0], geopotential_altitude(z[below])
            )
        tv = t
        if dewpoint_K is not None:
            td_l = np.asarray(dewpoint_K, dtype=float)
            if len(td_l) != n:
                raise ValueError("dewpoint must have one value (NaN for none) per level")
            bad = np.isfinite(td_l) & (td_l < MIN_DEWPOINT_K)
            if bad.any():
                i = int(np.argmax(bad))
                raise ValueError(f"level {i}: dewpoint {td_l[i]} K is below {MIN_DEWPOINT_K:g} K (given in deg C?)")
            if np.isfinite(td_l).any():
                # Each level's excess, 0 at a level without a dewpoint (as it is placed hypsometrically).
                excess = level_virtual_temperatures(t_l, p_l, td_l) - t_l
                tv = t + np.interp(z, z_l, excess, right=0.0)
        rho = p * MOLAR_MASS_AIR / (UNIVERSAL_GAS_CONSTANT * tv)
        u, v = WindProfile(z_l, u_l, v_l, wind_above_top).at(z)
        return Environment("measured", z, t, p, rho, u, v, measured_top_m=float(z_l[-1]))

    def without_wind(self) -> Environment:
        """The same air with no wind (for calm-air fill rules)."""
        zero = np.zeros_like(self.wind_u_m_s)
        return Environment(
            self.name,
            self.altitude_m,
            self.temperature_K,
            self.pressure_Pa,
            self.density_kg_m3,
            zero,
            zero,
            self.measured_top_m,
        )

    def at(self, altitude: ArrayLike) -> AtmosphereState:
        """Interpolated :class:`AtmosphereState` at geometric altitude(s) [m]."""
        z = np.asarray(altitude, dtype=float)
        t = np.interp(z, self.altitude_m, self.temperature_K)
        p = np.interp(z, self.altitude_m, self.pressure_Pa)
        rho = np.interp(z, self.altitude_m, self.density_kg_m3)
        if z.ndim == 0:
            return AtmosphereState(float(t), float(p), float(rho))
        return AtmosphereState(t, p, rho)

    def wind_at(self, altitude: ArrayLike) -> tuple[FloatOrArray, FloatOrArray]:
        """(u, v) wind toward east and north [m/s] at geometric altitude(s) [m]."""
        z = np.asarray(altitude, dtype=float)
        return np.interp(z, self.altitude_m, self.wind_u_m_s), np.interp(z, self.altitude_m, self.wind_v_m_s)


def _grid() -> np.ndarray:
    n = int(round((TABLE_TOP_M - TABLE_BOTTOM_M) / TABLE_SPACING_M)) + 1
    return TABLE_BOTTOM_M + TABLE_SPACING_M * np.arange(n)
