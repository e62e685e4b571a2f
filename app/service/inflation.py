"""Inflation planning (physics-model.md 7; the purpose paper sec. 3.4 states):
what a crew fills each balloon to, for

- a float altitude: the balance (zero-pressure) balloon on the payload's body;
- a launch ascent rate of the whole stack, a free lift, or a time to float:
  the tow balloon of a dual-balloon plan;
- a launch ascent rate or a burst altitude: a plain latex balloon (what the
  CUSF burst calculator answers, here with our atmosphere and drag model).

Every target but the time to float is solved on the equilibrium solvers of
:mod:`app.physics.equilibrium` (force balances at rest or at a steady calm-air
ascent rate, gas at air temperature, the integrator's own right-hand side),
so no flight is flown and an answer takes milliseconds. A time to float is
not a force balance: its tow gas comes from a root-finder over full flights
with the plan's own options (``options.thermal``), the flights ``simulate``
runs on the written plan.

The answer is a dict of SI values (null where a quantity does not apply);
:func:`plan_with_fills` turns it into a plan whose balloons carry the
planned gas masses.
"""

from __future__ import annotations

import json

import numpy as np
from pydantic import ValidationError
from scipy.optimize import brentq

from app.errors import PlanError, plan_error_from
from app.export.tables import json_safe
from app.physics import equilibrium as eq
from app.physics import kernel as K
from app.physics.atmosphere import Environment
from app.physics.constants import MOLAR_MASS_AIR
from app.physics.system import BALLOON_TYPES, LatexBalloon, Stack, ZeroPressureBalloon
from app.schemas import plan as S
from app.schemas.inflation import LATEX_TARGETS, TOW_TARGETS, InflationTargets
from app.service.plans import build_environment, build_stack, build_system, run_plan, station_stack

TIME_TO_BURST_LEVELS = 200
SLOW_ASCENT_M_S = 2.0  # below this a sounding climbs slowly and cold; crews aim for 4-6 m/s
SLOWEST_TOW_LAUNCH_M_S = 0.3  # slowest whole-stack launch a time-to-float search tries
SLOW_END_LAUNCH_M_S = (SLOWEST_TOW_LAUNCH_M_S, 0.6, 1.0, 1.5, 2.0, 3.0)  # tried in turn until one floats
FASTEST_TOW_LAUNCH_M_S = 10.0  # fastest, when the release altitude does not bound it
RATE_SCAN_STEP_M_S = 0.02  # scan for the lowest force balance from rest
TRAP_FRACTION = 0.02  # a launch with less than this share of its free lift left to accelerate is held (drag crisis)
RATE_RTOL = 0.01  # an ascent-rate fill is taken when the launch from rest reaches it to 1 %
LEAK_WARN_FRACTION = 0.25  # warn when permeation on the climb costs this share of the free lift
TIME_TO_FLOAT_RTOL = 0.0025  # stop the root-finder within 0.25 % of the target
MAX_FLIGHTS = 40


def targets_from(**values) -> InflationTargets:
    """:class:`InflationTargets` from keyword values (None: not given), with a
    validation error turned into a :class:`PlanError` naming the field (for
    the CLI; the API validates the request body itself)."""
    try:
        return InflationTargets(**{k: v for k, v in values.items() if v is not None})
    except ValidationError as exc:
        raise plan_error_from(exc, "targets") from exc


def plan_inflation(plan: S.LaunchPlan, targets: InflationTargets) -> dict:
    """The inflation plan for ``targets``.

    Order: the float target sets the balance balloon (it depends on the
    station only), then a tow or latex target sets its balloon with the
    others' gas known; every balloon without a target keeps its plan fill
    rule, re-resolved around the new gas (a tow filled for a stack ascent
    rate follows a new balance fill).

    Returns
    -------
    dict
        ``balloons`` (name, gas_mass_kg, launch_volume_m3, gross_lift_kg,
        neck_lift_kg, free_lift_kg), ``predicted_float_altitude_m``,
        ``predicted_burst_altitude_m``, ``predicted_ascent_rate_m_s``,
        ``predicted_time_to_burst_s``, ``predicted_time_to_float_s``,
        ``time_to_float_model``, ``target_float_altitude_m``,
        ``required_max_volume_m3``, ``gas_mass_at_float_kg``, ``target``,
        ``warnings``; SI, None where a value does not apply.

    Raises
    ------
    PlanError
        Naming the target (or ``balloon``) when the plan has no balloon the
        target can set, or a target no fill reaches. A float altitude the
        plan's envelope cannot reach is answered, with a warning giving the
        design volume the target needs (the float is set by the envelope).
    """
    ground = plan.launch_site.elevation_m
    env = build_environment(plan)
    system = build_system(plan, env)
    given = targets.given()
    fixed: dict[str, float] = {}
    picked: list[str] = []
    warnings: list[str] = []
    out = {
        "target_float_altitude_m": None,
        "required_max_volume_m3": None,
        "gas_mass_at_float_kg": None,
        "predicted_time_to_float_s": None,
        "time_to_float_model": None,
    }

    balance = None
    if targets.float_altitude_m is not None:
        z = targets.float_altitude_m
        if not ground < z:
            raise PlanError("float_altitude_m", f"must be above the launch site ({ground:g} m)")
        balance = balloon = _pick(targets, "float_altitude_m", _float_candidates(system.stack),
                        "a float altitude needs a zero-pressure balloon on the payload's body (a latex balloon bursts; it has no float)")
        m, vmax, at_float = _gas_for_float(system, balloon, env, z, ground)
        fixed[balloon.name] = m
        picked.append(balloon.name)
        out.update(target_float_altitude_m=z, required_max_volume_m3=vmax, gas_mass_at_float_kg=at_float)

    tow_key = next((k for k in TOW_TARGETS if k in given), None)
    if tow_key is not None:
        stack = build_stack(_with_gas(plan, fixed), env) if fixed else system.stack
        tow = _pick(targets, tow_key, _tow_candidates(stack),
                    "a tow target needs a tow balloon above a release unit (a dual-balloon plan)")
        if tow_key == "time_to_float_s":
            m, ttf, model = _gas_for_time_to_float(plan, fixed, stack, tow, env, targets.time_to_float_s)
            out.update(predicted_time_to_float_s=ttf, time_to_float_model=model)
        else:
            try:
                if tow_key == "tow_ascent_rate_m_s":
                    m = _gas_for_launch_rate(stack, tow.name, env, targets.tow_ascent_rate_m_s, ground, warnings)
                else:
                    m = eq.gas_for_free_lift(stack, tow.name, env, targets.tow_free_lift_kg, ground)
            except eq.EquilibriumError as exc:
                raise PlanError(tow_key, str(exc)) from exc
        fixed[tow.name] = m
        picked.append(tow.name)

    latex_key = next((k for k in LATEX_TARGETS if k in given), None)
    if latex_key is not None:
        balloon = _pick(targets, latex_key, _plain_latex_candidates(system.stack, latex_key), "")
        try:
            if latex_key == "ascent_rate_m_s":
                m = _gas_for_launch_rate(system.stack, balloon.name, env, targets.ascent_rate_m_s, ground, warnings)
            else:
                m = _gas_for_burst(system.stack, balloon.name, env, targets.burst_altitude_m, ground)
        except eq.EquilibriumError as exc:
            raise PlanError(latex_key, str(exc)) from exc
        fixed[balloon.name] = m
        picked.append(balloon.name)
    if targets.balloon is not None and targets.balloon not in picked:
        raise PlanError("balloon", f"{targets.balloon!r} is not a balloon these targets set (they set {', '.join(picked)})")

    final = build_system(_with_gas(plan, fixed), env)
    report = _predict(final, env, ground, warnings)
    report.update(out)
    predicted = report["predicted_float_altitude_m"]
    if balance is not None and predicted is not None and abs(predicted - targets.float_altitude_m) > 1.0:
        warnings.insert(0,
            f"{balance.name}: a design volume of {balance.max_volume_m3:.1f} m3 floats at {predicted:.0f} m; "
            f"floating at {targets.float_altitude_m:.0f} m needs {out['required_max_volume_m3']:.1f} m3"
        )
    if plan.options.thermal and report["predicted_burst_altitude_m"] is not None:
        warnings.append(
            "the predictions are isothermal (calm air, gas at air temperature); the plan flies with the thermal "
            "model, in which a sunlit latex balloon runs warm and bursts lower: fly the filled plan to check "
            + ("that the tow is released before it bursts" if system.stack.release_index is not None else "its burst")
        )
    report["target"] = given
    report["warnings"] = warnings
    return json_safe(report)


def plan_with_fills(plan: S.LaunchPlan, report: dict) -> S.LaunchPlan:
    """The plan with every balloon's fill rule replaced by the report's gas mass
    (validated: it loads with ``simulate FILE`` as it is)."""
    filled = _with_gas(plan, {b["name"]: b["gas_mass_kg"] for b in report["balloons"]})
    targets = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in report["target"].items())
    data = filled.model_dump(mode="json")
    data["notes"] = list(data["notes"]) + [f"Gas masses from the inflation planner (app.service.inflation) for: {targets}."]
    return S.LaunchPlan.model_validate(data)


def plan_json(plan: S.LaunchPlan) -> str:
    """Indented plan JSON for a file (``--write-plan``), without unset optional fields."""
    return json.dumps(plan.model_dump(mode="json", exclude_none=True), indent=2) + "\n"


def inflation_response(plan: LaunchPlan, targets: InflationTargets) -> dict:
    """The API's answer: the report and the filled plan (``plan``)."""
    report = plan_inflation(plan, targets)
    report["plan"] = json.loads(plan_with_fills(plan, report).model_dump_json())
    return report


# --------------------------------------------------------------------------
# Which balloon a target sets
# --------------------------------------------------------------------------


def _float_candidates(stack: Stack):
    ri = stack.release_index
    below = stack.components if ri is None else stack.components[ri + 1:]
    return [c for c in below if isinstance(c, ZeroPressureBalloon)]


def _tow_candidates(stack: Stack):
    ri = stack.release_index
    return [] if ri is None else [c for c in stack.components[:ri] if isinstance(c, BALLOON_TYPES)]


def _plain_latex_candidates(stack: Stack, key: str):
    if stack.release_index is not None:
        raise PlanError(key, "this is a dual-balloon plan: set its tow balloon with tow_ascent_rate_m_s, "
                             "tow_free_lift_kg or time_to_float_s, and its balance balloon with float_altitude_m")
    if any(isinstance(c, ZeroPressureBalloon) for c in stack.components):
        raise PlanError(key, "the plan flies a zero-pressure balloon, which floats and does not burst: "
                             "use float_altitude_m (a plain latex balloon target needs a latex-only plan)")
    return [c for c in stack.components if isinstance(c, LatexBalloon)]


def _pick(targets: InflationTargets, key: str, candidates, none_message: str):
    if not candidates:
        raise PlanError(key, none_message)
    if targets.balloon is not None:
        for c in candidates:
            if c.name == targets.balloon:
                return c
        if len(candidates) > 1:
            raise PlanError("balloon", f"{targets.balloon!r} is not a balloon {key} can set "
                                       f"(candidates: {', '.join(c.name for c in candidates)})")
    if len(candidates) > 1:
        raise PlanError("balloon", f"{key} could set any of {', '.join(c.name for c in candidates)}: name one")
    return candidates[0]


def _with_gas(plan: S.LaunchPlan, gas: dict[str, float]) -> S.LaunchPlan:
    """The plan with the named balloons' fill rules replaced by gas masses [kg]."""
    if not gas:
        return plan
    stack = [
        c.model_copy(update={**dict.fromkeys(S.FILL_RULES), "gas_mass_kg": float(gas[c.name]), "ascent_rate_scope": "balloon"})
        if c.name in gas else c
        for c in plan.stack
    ]
    return plan.model_copy(update={"stack": stack})


# --------------------------------------------------------------------------
# Solvers (no flights)
# --------------------------------------------------------------------------


def _gas_for_float(system, balloon, env: Environment, float_altitude_m: float, ground: float):
    """Launch gas [kg] of the balance balloon for a float at ``float_altitude_m``,
    with the design volume that floats there and the gas it holds there.

    In the isothermal model a zero-pressure balloon's float is set by its
    design volume: any fill that lifts off arrives full and vents the rest
    (paper Fig. 23, conclusion 4). So the balloon gets the launch free lift of
    its plan fill rule, and at least what the (right-sized) envelope holds at
    the target, or it arrives slack; when the plan's volume floats elsewhere
    the report says so with the volume the target needs.
    """
    station = station_stack(system)
    try:
        # Sized full (the envelope arrives full whatever the plan's own fill):
        # a plan filled too lightly to lift off must not make the target look unreachable.
        full = station.with_gas_mass(balloon.name, 1e5)
        vmax_needed = eq.max_volume_for_float(full, balloon.name, env, float_altitude_m, ground)
        sized = station.replaced(balloon.name, max_volume_m3=vmax_needed)
        gas_at_float = _gas_held_at(sized, balloon.name, env, float_altitude_m)
    except eq.EquilibriumError as exc:
        raise PlanError("float_altitude_m", str(exc)) from exc
    if abs(vmax_needed - balloon.max_volume_m3) > 1e-3 * balloon.max_volume_m3:
        # The plan's envelope floats elsewhere (the report warns, with the
        # volume the target needs): filling it for the other envelope would
        # only be vented. It keeps at least what it holds at its own float.
        own = eq.float_altitude(full, env, ground).float_altitude_m
        return max(balloon.gas_mass_kg, _gas_held_at(station, balloon.name, env, own)), vmax_needed, gas_at_float
    return max(balloon.gas_mass_kg, gas_at_float), vmax_needed, gas_at_float


def _gas_held_at(stack: Stack, balloon: str, environment: Environment, altitude_m: float) -> float:
    """Gas [kg] a full envelope holds with its reference at ``altitude_m``
    (what its vent leaves in it: up to the valve's opening overpressure)."""
    big = stack.with_gas_mass(balloon, 1e5)
    _, y = eq._net_lift(*eq._prepare(big, environment), environment, altitude_m)
    i = stack.index(balloon)
    return float(y[K.BASE + K.NSLOT * i + K.S_GAS])


class _Body:
    """One stack's kernel inputs, prepared once, for many force balances."""

    def __init__(self, stack: Stack, environment: Environment, ground: float = 0.0):
        self.stack = stack
        self.env = environment
        self.cfg, self.flags, self.opts, self.y = eq._prepare(stack, environment, ground)

    def net_lift_kg(self, altitude_m: float, ascent_rate_m_s: float = 0.0) -> float:
        return eq._net_lift(self.cfg, self.flags, self.opts, self.y, self.env, altitude_m, ascent_rate_m_s, False)[0]

    def diameter_m(self, i: int, altitude_m: float, gas_mass_kg: float) -> float:
        """Top diameter [m] of balloon ``i`` holding ``gas_mass_kg`` with the
        reference at ``altitude_m`` (gas at the air temperature there)."""
        y = self.y.copy()
        y[2] = altitude_m
        y[K.BASE + K.NSLOT * i + K.S_GAS] = gas_mass_kg
        aux = K.diagnostics(y, self.cfg, self.flags, self.env.packed, float(self.env.altitude_m[0]),
                            1.0 / self.env.spacing_m, self.opts)
        return float(aux[i, K.A_DIAM])

    def gas_rate_kg_s(self, altitude_m: float, ascent_rate_m_s: float) -> float:
        """dm_gas/dt [kg/s] summed over the balloons (permeation; vents of a full
        zero-pressure balloon) climbing at ``ascent_rate_m_s``."""
        y = self.y.copy()
        y[2] = altitude_m
        y[5] = ascent_rate_m_s
        dy = np.empty_like(y)
        aux = np.zeros((self.cfg.shape[0], K.NAUX))
        K.rhs(0.0, y, self.cfg, self.flags, self.env.packed, float(self.env.altitude_m[0]), 1.0 / self.env.spacing_m,
              self.opts, dy, aux, np.zeros((3, 3)))
        return float(sum(dy[s] for s in eq._gas_slots(self.stack)))

    def launch_rate(self, altitude_m: float, max_rate_m_s: float = 60.0) -> float | None:
        """The calm-air ascent rate [m/s] a body released from rest at
        ``altitude_m`` settles at (None when it does not climb).

        Not simply a rate where drag balances the net lift: with the li2025
        correlation a balloon's Cd drops from 0.5 + 24/Re to 0.3 around
        Re = 4.5e5 (the drag crisis, smoothed over +-5 % in Re), so the net
        force can fall to nearly zero below the crisis, rise again past it
        and only then cross zero. A balloon accelerating from rest through
        such a bottleneck (less than ``TRAP_FRACTION`` of its launch free lift
        left) takes minutes to cross it while the air thins and the crisis
        moves to higher speeds: the flights stay there. So: scan up from rest
        in ``RATE_SCAN_STEP_M_S`` steps; the first balance is the answer,
        unless the force first dips below the bottleneck threshold and rises
        again, when the rate at the dip is.
        """
        f0 = self.net_lift_kg(altitude_m, 0.0)
        if f0 <= 0.0:
            return None
        trap = TRAP_FRACTION * f0
        v, dip = 0.0, None
        while v < max_rate_m_s:
            v_next = v + RATE_SCAN_STEP_M_S
            f = self.net_lift_kg(altitude_m, v_next)
            if f <= 0.0:
                return self._root(altitude_m, v, v_next)
            if dip is None and f <= trap:
                dip = v_next
            elif dip is not None and f > trap:
                return dip
            v = v_next
        return None

    def tracked_rate(self, altitude_m: float, previous_m_s: float) -> float | None:
        """:meth:`launch_rate` at ``altitude_m`` for a body that climbed through
        the level below at ``previous_m_s``: the nearest balance, searched in 1 %
        steps up (still accelerating) or down (slowing; None if it stalls)."""
        v = previous_m_s
        if self.net_lift_kg(altitude_m, v) > 0.0:
            for _ in range(1000):
                v_next = v * 1.01
                if self.net_lift_kg(altitude_m, v_next) <= 0.0:
                    return self._root(altitude_m, v, v_next)
                v = v_next
            return None
        while v > 1e-3:
            v_next = v / 1.01
            if self.net_lift_kg(altitude_m, v_next) > 0.0:
                return self._root(altitude_m, v_next, v)
            v = v_next
        return None

    def _root(self, altitude_m, lo, hi):
        return float(brentq(lambda v: self.net_lift_kg(altitude_m, v), lo, hi, xtol=1e-6, rtol=1e-9))


def _launch_rate(stack: Stack, env: Environment, ground: float) -> float | None:
    """Calm-air launch ascent rate [m/s] of a stack from rest (:meth:`_Body.launch_rate`)."""
    return _Body(stack, env.without_wind(), ground).launch_rate(ground)


def _gas_for_launch_rate(stack: Stack, balloon: str, env: Environment, rate_m_s: float, ground: float,
                         warnings: list[str]) -> float:
    """Gas [kg] in ``balloon`` at which the whole stack, released from rest in
    calm air, climbs at ``rate_m_s``.

    The equilibrium solver's fill (the force balance at ``rate_m_s``) is the
    answer unless a drag crisis traps the launch below it (see
    :meth:`_Body.launch_rate`): then no fill climbs at that rate, and the
    smallest fill that climbs at least that fast is returned, with a warning.
    """
    m0 = eq.gas_for_stack_ascent_rate(stack, balloon, env, rate_m_s, ground)

    def reached(m):
        return _launch_rate(stack.with_gas_mass(balloon, m), env, ground) or 0.0

    r0 = reached(m0)
    if r0 >= (1.0 - RATE_RTOL) * rate_m_s:
        return m0
    lo, hi = m0, m0 * 1.05
    while reached(hi) < rate_m_s:
        lo, hi = hi, hi * 1.05
        if hi > 10.0 * m0:
            raise eq.EquilibriumError(f"{balloon}: no fill up to {hi:.3f} kg climbs at {rate_m_s:g} m/s from rest")
    while hi - lo > 1e-5 * hi:
        mid = 0.5 * (lo + hi)
        if reached(mid) >= rate_m_s:
            hi = mid
        else:
            lo = mid
    warnings.append(
        f"{balloon}: no fill climbs at {rate_m_s:g} m/s from rest: a drag crisis (li2025 Cd 0.5 + 24/Re falls to 0.3 "
        f"near Re 4.5e5) holds smaller fills at {reached(lo):.2f} m/s or less; the smallest fill past it, "
        f"{hi:.4f} kg, is used and climbs at {reached(hi):.2f} m/s"
    )
    return hi


def _gas_for_burst(stack: Stack, balloon: str, env: Environment, burst_altitude_m: float, ground: float) -> float:
    """Gas [kg] at which latex ``balloon`` reaches its burst diameter with the
    stack's reference at ``burst_altitude_m`` (isothermal gas, P_gas = P_air,
    so one force-free geometry evaluation per trial mass).

    Raises
    ------
    EquilibriumError
        When that gas does not lift the stack off (the target is above the
        highest burst this balloon and load reach), or the target is not
        above the launch site.
    """
    if not burst_altitude_m > ground:
        raise eq.EquilibriumError(f"must be above the launch site ({ground:g} m)")
    i = stack.index(balloon)
    c = stack.components[i]
    body = _Body(stack, env)

    def f(m):
        return body.diameter_m(i, burst_altitude_m, m) - c.burst_diameter_m

    lo, hi = 1e-6, 1e-3
    if f(lo) >= 0.0:
        raise eq.EquilibriumError(f"{balloon}: its burst diameter ({c.burst_diameter_m:g} m) is reached at "
                                  f"{burst_altitude_m:.0f} m with almost no gas: no fill lifts it there")
    while f(hi) < 0.0:
        lo, hi = hi, 2.0 * hi
        if hi > 1e6:
            raise eq.EquilibriumError(f"{balloon}: no gas mass up to 1e6 kg reaches the burst diameter there")
    m = float(brentq(f, lo, hi, xtol=1e-10, rtol=1e-10))
    m_min = eq.minimum_gas_mass(stack, balloon, env, ground)
    if m <= m_min:
        highest = eq.burst_altitude(stack.with_gas_mass(balloon, m_min), balloon, env)
        raise eq.EquilibriumError(
            f"{balloon}: a burst at {burst_altitude_m:.0f} m needs {m:.4f} kg of gas, which does not lift the load "
            f"off (it takes {m_min:.4f} kg); the highest burst this balloon and load reach is {highest:.0f} m, at zero free lift"
        )
    return m


def _climb_to_burst(stack: Stack, env: Environment, ground: float, burst_altitude_m: float):
    """Launch to burst in calm air at the steady ascent rate v(z) of each of
    ``TIME_TO_BURST_LEVELS`` levels (trapezoid rule; the launch transient, a
    few seconds, is left out).

    Returns
    -------
    time_s : float or None
        The integral of dz / v [s]; None when the stack stalls on the way.
    gas_lost_kg : float
        Gas the film lets through on the way (permeation, physics-model.md 4),
        the integral of -dm/dt dz / v [kg]. The force balances leave it out.
    """
    calm = env.without_wind()
    body = _Body(stack, calm, ground)
    z = np.linspace(ground, burst_altitude_m, TIME_TO_BURST_LEVELS + 1)
    inv_v = np.empty_like(z)
    leak = np.empty_like(z)
    v = None
    for k, zk in enumerate(z):
        v = body.launch_rate(float(zk)) if v is None else body.tracked_rate(float(zk), v)
        if v is None:
            return None, 0.0
        inv_v[k] = 1.0 / v
        leak[k] = -body.gas_rate_kg_s(float(zk), v)
    return float(np.trapezoid(inv_v, z)), float(np.trapezoid(leak * inv_v, z))


# --------------------------------------------------------------------------
# Time to float: full flights
# --------------------------------------------------------------------------


class _Found(Exception):
    def __init__(self, m):
        self.m = m


def _gas_for_time_to_float(plan, fixed, stack, tow, env, target_s):
    """Tow gas [kg] whose flight (the plan's options: thermal as options.thermal
    says) reaches float ``target_s`` after launch.

    The time to float falls as the tow gas rises, until the tow bursts before
    it is released; past that the dual-balloon climb is lost. The search
    brackets the target between a slow launch (the first of
    ``SLOW_END_LAUNCH_M_S`` whose flight floats)
    and the fastest tow that is still released before it bursts (first guess:
    the isothermal burst at the release altitude; halved toward the slow end
    while the flight bursts first), then runs Brent's method on the flights'
    time to float, stopping within ``TIME_TO_FLOAT_RTOL`` of the target.
    """
    key = "time_to_float_s"
    ground = plan.launch_site.elevation_m
    model = "thermal" if plan.options.thermal else "isothermal"
    flights: dict[float, tuple[bool, float | None]] = {}

    def fly(m):
        if m not in flights:
            if len(flights) >= MAX_FLIGHTS:
                raise PlanError(key, f"no tow gas found in {MAX_FLIGHTS} flights")
            met = run_plan(_with_gas(plan, {**fixed, tow.name: m}), environment=env).metrics
            ttf, rel, burst = met["time_to_float_s"], met["release_time_s"], met["burst_time_s"]
            ok = ttf is not None and rel is not None and (burst is None or burst > rel)
            flights[m] = (ok, ttf)
        return flights[m]

    hi = _fastest_tow(plan, stack, tow, env, ground)
    # The slow end: the slowest of these launch rates whose flight floats (a
    # very slow climb may stall, or run out of flight time, before it floats).
    ok_lo, t_lo, rate = False, None, SLOW_END_LAUNCH_M_S[0]
    for rate in SLOW_END_LAUNCH_M_S:
        try:
            lo = eq.gas_for_stack_ascent_rate(stack, tow.name, env, rate, ground)
        except eq.EquilibriumError:
            lo = 1e-6  # the station alone climbs faster than that: an empty tow is the slowest launch
        if lo >= hi:
            break
        ok_lo, t_lo = fly(lo)
        if ok_lo:
            break
    if not ok_lo:
        raise PlanError(key, f"no launch between {SLOW_END_LAUNCH_M_S[0]} and {rate} m/s reaches float with its tow "
                             "released first")
    if t_lo < target_s:
        raise PlanError(key, f"{target_s:.0f} s is longer than the slowest floating launch takes to float "
                             f"({t_lo:.0f} s at {rate} m/s, {model} flights)")
    ok, t_hi = fly(hi)
    bad = None
    for _ in range(12):
        if ok:
            break
        bad, hi = hi, 0.5 * (lo + hi)  # the tow burst first: back off toward the slow end
        ok, t_hi = fly(hi)
    else:
        raise PlanError(key, f"no tow gas between {lo:.4f} and {bad:.4f} kg is released before it bursts ({model})")
    for _ in range(8):  # too slow still: close in on the fastest tow that is released first
        if t_hi <= target_s or bad is None:
            break
        mid = 0.5 * (hi + bad)
        ok, t_mid = fly(mid)
        if ok:
            hi, t_hi = mid, t_mid
        else:
            bad = mid
    if t_hi > target_s:
        raise PlanError(key, f"{target_s:.0f} s is shorter than the fastest climb whose tow is released before "
                             f"it bursts ({t_hi:.0f} s to float, {model})")

    def f(m):
        ok, t = fly(m)
        if not ok:
            raise PlanError(key, f"the flight with {m:.4f} kg of tow gas does not reach float with its tow released first")
        if abs(t - target_s) <= TIME_TO_FLOAT_RTOL * target_s:
            raise _Found(m)
        return t - target_s

    try:
        m = float(brentq(f, lo, hi, xtol=1e-7, rtol=1e-6))
    except _Found as done:
        m = done.m
    return m, flights[m][1], model


def _fastest_tow(plan, stack, tow, env, ground):
    """Tow gas [kg] at which, in the isothermal model, the tow bursts just as
    the stack reaches the release altitude (altitude and float triggers), or
    the gas of a ``FASTEST_TOW_LAUNCH_M_S`` launch (time trigger)."""
    try:
        rate_limited = eq.gas_for_stack_ascent_rate(stack, tow.name, env, FASTEST_TOW_LAUNCH_M_S, ground)
    except eq.EquilibriumError as exc:
        raise PlanError("time_to_float_s", str(exc)) from exc
    r = plan.release
    if r is None or r.trigger == "time" or not isinstance(tow, LatexBalloon):
        return rate_limited
    try:
        m = _gas_for_burst(stack, tow.name, env, r.altitude_m, ground)
    except eq.EquilibriumError:
        return rate_limited
    return min(0.999 * m, rate_limited)


# --------------------------------------------------------------------------
# What the planned fills do
# --------------------------------------------------------------------------


def _predict(system, env: Environment, ground: float, warnings: list[str]) -> dict:
    stack = system.stack
    lifts = eq.lift_report(stack, env, ground)
    calm = env.without_wind()
    rate = _launch_rate(stack, env, ground)
    if rate is None:
        warnings.append("the stack does not lift off: its net lift at the launch site is not positive")
    elif rate < SLOW_ASCENT_M_S and all(isinstance(c, LatexBalloon) for c in stack.balloons):
        warnings.append(f"launch ascent rate {rate:.2f} m/s: a slow climb (sounding balloons are filled for 4-6 m/s)")

    float_m = None
    station = station_stack(system)
    if any(isinstance(c, ZeroPressureBalloon) for c in station.components):
        try:
            float_m = eq.float_altitude(station, env, ground).float_altitude_m
        except eq.EquilibriumError as exc:
            warnings.append(f"no float: {exc}")
    r = system.release
    if float_m is not None and r is not None and r.kind in ("altitude", "float"):
        if r.kind == "altitude" and float_m < 0.99 * r.altitude_m:
            warnings.append(
                f"release at {r.altitude_m:.0f} m is above the float at {float_m:.0f} m: the tow pulls the station past "
                "its float, where it vents, and after the release it sinks; release at the float altitude"
            )
        elif r.kind == "float" and float_m < r.altitude_m - r.band_m:
            warnings.append(
                f"the float at {float_m:.0f} m is below the release trigger's band ({r.altitude_m - r.band_m:.0f} to "
                f"{r.altitude_m:.0f} m): the release would not fire there"
            )

    burst_m = time_to_burst = None
    ri = stack.release_index
    latex = [c for c in stack.components if isinstance(c, LatexBalloon)]
    if latex and ri is None and not any(isinstance(c, ZeroPressureBalloon) for c in stack.components):
        bursts = []
        for c in latex:
            try:
                bursts.append(eq.burst_altitude(stack, c.name, env))
            except eq.EquilibriumError as exc:
                warnings.append(str(exc))
        if bursts:
            burst_m = min(bursts)
            if rate is not None:
                time_to_burst, lost = _climb_to_burst(stack, env, ground, burst_m)
                _warn_leak(stack, lifts, lost, time_to_burst, warnings)
    elif ri is not None:
        burst_m = _tow_burst(system, env, warnings)
    if burst_m is not None and burst_m <= ground + 1.0:
        raise PlanError("targets", "the planned fill is past the latex balloon's burst diameter at the launch site "
                                   "(it would burst on the pad): ask for a slower ascent or less lift")
    return {
        "balloons": [
            {
                "name": b.name,
                "gas_mass_kg": b.gas_mass_kg,
                "launch_volume_m3": b.launch_volume_m3,
                "gross_lift_kg": b.gross_lift_kg,
                "neck_lift_kg": b.neck_lift_kg,
                "free_lift_kg": b.free_lift_kg,
            }
            for b in lifts
        ],
        "predicted_float_altitude_m": float_m,
        "predicted_burst_altitude_m": burst_m,
        "predicted_ascent_rate_m_s": rate,
        "predicted_time_to_burst_s": time_to_burst,
    }


def _warn_leak(stack: Stack, lifts, gas_lost_kg: float, time_s: float | None, warnings: list[str]) -> None:
    """Warn when the film leaks a good part of the free lift on the climb: the
    planner's burst leaves the leak out, and a slow flight may stall short of it."""
    free = sum(b.free_lift_kg for b in lifts)
    gas = stack.balloons[0].gas
    lift_lost = gas_lost_kg * (MOLAR_MASS_AIR / gas.molar_mass - 1.0)
    if time_s is not None and free > 0.0 and lift_lost > LEAK_WARN_FRACTION * free:
        warnings.append(
            f"the film leaks {gas_lost_kg * 1000:.1f} g of gas on the {time_s / 3600:.1f} h climb, {lift_lost / free:.0%} of the "
            f"free lift ({free:.3f} kg): the predicted burst leaves the leak out, and a climb this slow may stall below it "
            "(simulate the plan to see)"
        )


def _tow_burst(system, env: Environment, warnings: list[str]) -> float | None:
    """Where the tow balloon bursts (isothermal), as the simulation reports it:
    the reference of the body it is on then. Still attached (below the
    release altitude): the payload; released: the tow body's release unit."""
    stack = system.stack
    ri = stack.release_index
    tows = [c for c in stack.components[:ri] if isinstance(c, LatexBalloon)]
    if not tows:
        return None
    tow = tows[0]
    try:
        attached = eq.burst_altitude(stack, tow.name, env)
    except eq.EquilibriumError as exc:
        warnings.append(str(exc))
        return None
    r = system.release
    if r is not None and r.kind in ("altitude", "float") and attached < r.altitude_m:
        warnings.append(
            f"{tow.name}: bursts with the payload at {attached:.0f} m, before the release at {r.altitude_m:.0f} m "
            "(isothermal; in sunlight the thermal model bursts it lower still)"
        )
        return attached
    try:
        return eq.burst_altitude(Stack(stack.components[: ri + 1]), tow.name, env)
    except eq.EquilibriumError as exc:
        warnings.append(str(exc))
        return None
