"""What a simulation returns (physics-model.md 8): per-body time series,
events, warnings, and the models that made them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class BalloonSeries:
    """Time series of one balloon on a body, aligned with the body's ``time_s``.

    Attributes
    ----------
    name : str
    kind : str
        ``"zero_pressure"`` or ``"latex"``.
    volume_m3, gas_mass_kg, gas_temperature_K, film_temperature_K,
    gas_vented_kg, buoyancy_N, drag_up_N, diameter_m, air_temperature_K : ndarray
        NaN where the balloon is not on this body at that time.
    superheat_K : ndarray
        Gas minus air temperature.
    q_*_W : ndarray
        The film's heat terms, each INTO the film except ``q_ir_emitted_W``
        (emitted, > 0) and ``q_gas_W`` (into the gas); zero in the isothermal mode.
    sun_elevation_deg : ndarray
        Sun elevation at the balloon [deg]: the thermal model's while it
        tracks the sun; NaN elsewhere (isothermal; after a burst), where
        :func:`app.export.tables.trajectory_tables` puts NREL SPA's.
    """

    name: str
    kind: str
    volume_m3: np.ndarray
    gas_mass_kg: np.ndarray
    gas_temperature_K: np.ndarray
    film_temperature_K: np.ndarray
    gas_vented_kg: np.ndarray
    buoyancy_N: np.ndarray
    drag_up_N: np.ndarray
    diameter_m: np.ndarray
    air_temperature_K: np.ndarray
    superheat_K: np.ndarray
    q_direct_W: np.ndarray
    q_diffuse_W: np.ndarray
    q_albedo_W: np.ndarray
    q_ir_earth_W: np.ndarray
    q_ir_sky_W: np.ndarray
    q_ir_emitted_W: np.ndarray
    q_convection_external_W: np.ndarray
    q_convection_internal_W: np.ndarray
    q_gas_W: np.ndarray
    sun_elevation_deg: np.ndarray

    COLUMNS = (
        "volume_m3",
        "gas_mass_kg",
        "gas_temperature_K",
        "film_temperature_K",
        "superheat_K",
        "gas_vented_kg",
        "buoyancy_N",
        "drag_up_N",
        "diameter_m",
        "air_temperature_K",
        "q_direct_W",
        "q_diffuse_W",
        "q_albedo_W",
        "q_ir_earth_W",
        "q_ir_sky_W",
        "q_ir_emitted_W",
        "q_convection_external_W",
        "q_convection_internal_W",
        "q_gas_W",
        "sun_elevation_deg",
    )


@dataclass(frozen=True)
class BodyTrajectory:
    """One rigid body's flight, sampled at the output interval plus every event.

    Attributes
    ----------
    name : str
        ``"payload"`` for the body carrying the payload, ``"tow"`` for the
        released tow part.
    time_s : ndarray
        Seconds since launch.
    latitude_deg, longitude_deg : ndarray
        WGS-84 position of the body's reference (its lowest component).
    altitude_m : ndarray
        Geometric altitude of that reference [m MSL].
    east_m, north_m : ndarray
        Offset from the launch point in the local tangent plane [m].
    velocity_east_m_s, velocity_north_m_s, velocity_up_m_s : ndarray
    balloons : tuple of BalloonSeries
        The body's balloons; the first is its main balloon.
    end_reason : str
        ``"landed"``, ``"end"`` (the float hold is over), ``"time_limit"``
        (``max_duration_s`` ran out first), ``"above_table"``, ``"failed"``.
    ballast_remaining_kg : ndarray or None
        Ballast left on the body [kg]; None when it carries none.
    ballast_names : tuple of str
        The ballast components that end the flight on this body.
    """

    name: str
    time_s: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    altitude_m: np.ndarray
    east_m: np.ndarray
    north_m: np.ndarray
    velocity_east_m_s: np.ndarray
    velocity_north_m_s: np.ndarray
    velocity_up_m_s: np.ndarray
    balloons: tuple[BalloonSeries, ...]
    end_reason: str
    ballast_remaining_kg: np.ndarray | None = None
    ballast_names: tuple[str, ...] = ()

    @property
    def horizontal_distance_m(self) -> np.ndarray:
        """Geodesic distance from the launch site [m]."""
        distance: np.ndarray = np.hypot(self.east_m, self.north_m)
        return distance


@dataclass(frozen=True)
class FlightEvent:
    """Something that happened: launch, release, burst, parachute, apex,
    ballast drop, landing. ``mass_kg`` is what a ballast drop let go [kg]."""

    kind: str
    time_s: float
    body: str
    component: str | None
    altitude_m: float
    latitude_deg: float
    longitude_deg: float
    vertical_speed_m_s: float
    mass_kg: float | None = None


@dataclass(frozen=True)
class SimulationResult:
    """Trajectories, events and warnings of one flight."""

    bodies: tuple[BodyTrajectory, ...]
    events: tuple[FlightEvent, ...]
    warnings: tuple[str, ...]
    models: dict[str, Any] = field(default_factory=dict)
    lifted_off: bool = True
    launch_time_unix_s: float = 0.0
    """When t = 0 is [s since 1970-01-01 UTC]."""
    launch_lift_kg: tuple[float, float] | None = None
    """(gross, free) lift of the whole stack on the pad [kg-force]: the
    balloons' buoyancy and the kernel's net vertical force, over g0 (as
    :func:`app.physics.equilibrium.stack_lift` weighs them); None when not
    recorded."""

    def body(self, name: str) -> BodyTrajectory | None:
        for b in self.bodies:
            if b.name == name:
                return b
        return None

    def first_event(self, kind: str, body: str | None = None) -> FlightEvent | None:
        for e in self.events:
            if e.kind == kind and (body is None or e.body == body):
                return e
        return None
