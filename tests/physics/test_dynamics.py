"""No-thermal limits of the dynamics (issue 2's checks).

Sources:
- buoyancy of a free balloon, isothermal gas: lift = m_gas (M_air/M_gas - 1),
  independent of altitude (Archimedes + ideal gas);
- Tawhiri's descent law (CUSF predictor): v(z) = v0 sqrt(rho0 / rho(z));
- a constant wind carries a neutrally buoyant body along it at the wind's
  speed (Galilean invariance of the drag law);
- Dormand-Prince 5(4) with tight tolerances as the reference for ROS2.
"""

import dataclasses

import numpy as np
import pytest

from app.physics import kernel as K
from app.physics import packing as L
from app.physics.atmosphere import Environment, WindProfile, gravity
from app.physics.equilibrium import minimum_gas_mass
from app.physics.packing import initial_state, pack_stack
from app.physics.simulate import simulate
from app.physics.system import (
    FlightSystem,
    LatexBalloon,
    Parachute,
    Payload,
    SimulationOptions,
    Stack,
    ZeroPressureBalloon,
)

ENV = Environment.standard()
ISO = SimulationOptions(thermal=False)  # the no-thermal limits of issue 2
NASA = Stack(
    (ZeroPressureBalloon("balloon", 184.2, 66375.0, 69.2), Payload("payload", 196.8, 2.0, 1.0, rope_above_m=20.0))
)


def _diagnostics(stack, z, env=ENV):
    y = initial_state(stack, env, 0.0)
    y[2] = z
    opts = np.zeros(L.NOPT)
    opts[L.O_W1] = 0.517
    flags = np.zeros((len(stack.components), 2), np.int64)
    return K.diagnostics(y, pack_stack(stack), flags, env.packed, float(env.altitude_m[0]), 1.0 / env.spacing_m, opts)


def test_free_latex_balloon_net_lift_is_constant_with_altitude():
    stack = Stack((LatexBalloon("b", 1.0, 50.0, 0.6),))
    lifts = []
    for z in (0.0, 5_000.0, 15_000.0, 30_000.0):
        aux = _diagnostics(stack, z)
        lifts.append(aux[0, L.A_BUOY] / gravity(aux[0, L.A_ALT]))
    # Constant along the climb to the table's interpolation error (~1e-7 here).
    assert np.ptp(lifts) / np.mean(lifts) < 1e-6
    # Archimedes: V (rho_air - rho_gas) = m_gas (M_air / M_gas - 1) for isothermal gas. US-1976
    # densities use its own R* = 8.31432 against CODATA's 8.314462618 for the gas: 1.7e-5.
    expected = 0.6 * (0.0289644 / 4.002602e-3 - 1.0)
    np.testing.assert_allclose(lifts, expected, rtol=3e-5)


def test_ideal_zero_pressure_balloon_stops_venting_once_at_equilibrium():
    r = simulate(FlightSystem(NASA), ENV, SimulationOptions(float_hold_s=3600, thermal=False))
    body = r.body("payload")
    vented = body.balloons[0].gas_vented_kg
    apex = r.first_event("float_apex")
    after = body.time_s >= apex.time_s + 10.0
    assert vented[-1] > 5.0  # it vented on the way up...
    assert np.ptp(vented[after]) == 0.0  # ...and not a gram after it stopped climbing


def test_parachute_descent_speed_scales_as_inverse_root_density():
    # A latex balloon bursts near 30 km; the parachute carries the payload down.
    stack = Stack(
        (
            LatexBalloon("b", 1.0, 7.0, 0.45, debris_drag_area_m2=0.0),
            Parachute("chute", 0.2, 1.0, 1.5, rope_above_m=3.0),
            Payload("p", 1.0, 0.0, rope_above_m=5.0),
        )
    )
    r = simulate(FlightSystem(stack), ENV, ISO)
    body = r.body("payload")
    burst = r.first_event("burst")
    down = body.time_s > burst.time_s + 60.0
    z, v = body.altitude_m[down], -body.velocity_up_m_s[down]
    band = (z > 500.0) & (z < 20_000.0)
    # Tawhiri: v sqrt(rho) is constant; g(z) varies by 0.6 % over 20 km (in the law as sqrt(g)).
    rho = ENV.at(z[band]).density
    invariant = v[band] * np.sqrt(rho / gravity(z[band]))
    assert np.ptp(invariant) / np.mean(invariant) < 0.02
    assert r.body("payload").end_reason == "landed"


def test_constant_wind_carries_a_neutral_body_exactly_along_it():
    wind = WindProfile.constant(7.0, -3.0)
    env = Environment.standard(wind=wind)
    stack = Stack(
        (LatexBalloon("b", 0.5, 50.0, 0.1, drag_model="constant"), Payload("p", 0.2, 0.05, rope_above_m=10.0))
    )
    z0 = 5_000.0
    m = minimum_gas_mass(stack, "b", env, z0)
    stack = stack.with_gas_mass("b", m)
    cfg = pack_stack(stack)
    cfg[:, L.C_DIFFUSIVITY] = 0.0  # no gas through the film: it would sink the neutral body over the half hour
    flags = np.zeros((2, 2), np.int64)
    y0 = initial_state(stack, env, z0)
    opts = np.zeros(L.NOPT)
    opts[L.O_W1] = 0.517
    opts[L.O_ADDED_MASS] = 0.5
    opts[L.O_RTOL] = 1e-8
    opts[L.O_MAX_STEP] = 20.0
    opts[L.O_T_END] = 1800.0
    opts[L.O_FLOAT_HOLD] = 1e9
    n = 2000
    t_h, y_h, a_h = np.empty(n), np.empty((n, y0.size)), np.empty((n, 2, L.NAUX))
    ev = (np.empty(16, np.int64), np.empty(16), np.empty(16, np.int64), np.empty(16, np.int64))
    atol = np.full(y0.size, 1e-6)
    samples = (0.0, 5.0)  # the history is stored every 5 s from t = 0 (and at the ends)
    status, rows, _, _, _, t_h, y_h, a_h = K.integrate(
        0.0, y0, cfg, flags, env.packed, float(env.altitude_m[0]), 0.1, opts, atol, *samples, t_h, y_h, a_h, *ev
    )
    y = y_h[:rows]
    cross = y[:, 0] * -3.0 - y[:, 1] * 7.0  # zero when the track is along (7, -3)
    assert np.max(np.abs(cross)) < 1e-6 * (1.0 + np.max(np.hypot(y[:, 0], y[:, 1])))
    speed = np.hypot(y[:, 3], y[:, 4])
    assert np.all(np.diff(speed) >= -1e-9) and speed[-1] < np.hypot(7.0, 3.0)  # approaches the wind, never passes it
    assert speed[-1] > 0.5 * np.hypot(7.0, 3.0)
    assert np.max(np.abs(y[:, 2] - z0)) < 0.05  # neutral: it neither climbs nor sinks
    # Moving with the wind from the start, it drifts exactly with it: x = u t, y = v t.
    y1 = y0.copy()
    y1[3], y1[4] = 7.0, -3.0
    status, rows, _, _, _, t_h, y_h, a_h = K.integrate(
        0.0, y1, cfg, flags, env.packed, float(env.altitude_m[0]), 0.1, opts, atol, *samples, t_h, y_h, a_h, *ev
    )
    np.testing.assert_allclose(y_h[:rows, 0], 7.0 * t_h[:rows], atol=1e-6)
    np.testing.assert_allclose(y_h[:rows, 1], -3.0 * t_h[:rows], atol=1e-6)


def test_components_sit_at_their_own_altitudes():
    stack = Stack(
        (
            LatexBalloon("tow", 0.7, 6.5, 0.3),
            Payload("ru", 0.3, rope_above_m=45.0),
            ZeroPressureBalloon("bb", 1.5, 80.0, 0.37),
            Payload("p", 0.65, rope_above_m=12.0),
        )
    )
    aux = _diagnostics(stack, 1000.0)
    v_bb = aux[2, L.A_VOL]
    h_bb = 0.748 * 1.383 * np.cbrt(v_bb)
    assert aux[3, L.A_ALT] == 1000.0
    assert aux[2, L.A_ALT] == pytest.approx(1000.0 + 12.0 + h_bb / 2, abs=0.01)
    assert aux[1, L.A_ALT] == pytest.approx(1000.0 + 12.0 + h_bb, abs=0.02)
    d_tow = aux[0, L.A_DIAM]
    assert aux[0, L.A_ALT] == pytest.approx(1000.0 + 12.0 + h_bb + 45.0 + d_tow / 2, abs=0.02)


def test_isothermal_gas_is_at_air_temperature():
    r = simulate(FlightSystem(NASA), ENV, SimulationOptions(float_hold_s=600, thermal=False))
    b = r.body("payload").balloons[0]
    np.testing.assert_allclose(b.gas_temperature_K, b.air_temperature_K, atol=0.05)


@pytest.mark.parametrize("name", ["paper-exp1-dual", "weather-balloon-totex-1200"])
def test_ros2_agrees_with_tight_dormand_prince(name):
    from app import scenarios
    from app.physics.metrics import compute_metrics
    from app.service import plans

    plan = scenarios.load_plan(name)
    env = plans.build_environment(plan)
    system = plans.build_system(plan, env)
    opts = plans.build_options(plan)
    ros = compute_metrics(simulate(system, env, opts), system).to_dict()
    ref = compute_metrics(
        simulate(system, env, dataclasses.replace(opts, integrator="dopri5", rtol=1e-9, atol_scale=0.01)), system
    ).to_dict()
    # The default tolerances (0.01 m/s, rtol 1e-6) trade accuracy for speed: times and
    # distances within 0.1 % of the converged answer (measured: 2.4 s of 4430 s and 46 m
    # of 94 km for paper-exp1-dual), burst altitude (set by the gas alone) within 2 m.
    assert ros["burst_altitude_m"] == pytest.approx(ref["burst_altitude_m"], abs=2.0)
    for key in (
        "burst_time_s",
        "release_time_s",
        "time_to_float_s",
        "tow_landing_distance_m",
        "payload_landing_distance_m",
        "tow_landing_time_s",
        "payload_landing_time_s",
    ):
        if ref[key] is not None:
            assert ros[key] == pytest.approx(ref[key], rel=1e-3), key


def test_stack_that_cannot_lift_off_returns_a_warning_not_a_hang():
    stack = Stack((LatexBalloon("b", 1.0, 8.0, 0.05), Payload("p", 2.0)))
    r = simulate(FlightSystem(stack), ENV, ISO)
    assert not r.lifted_off
    assert "does not lift off" in r.warnings[0]
    assert r.body("payload").altitude_m.tolist() == [0.0]
