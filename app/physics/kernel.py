"""The hot loop: right-hand side, Dormand-Prince 5(4) integrator and events.

Compiled with numba (``cache=True``: compiled once per machine, then loaded
from ``__pycache__``). Everything here works on plain float arrays whose
layout is fixed by the index constants below; :mod:`app.physics.simulate`
builds them from the frozen dataclasses of :mod:`app.physics.system` and
turns the histories back into named results.

State vector of one rigid body (physics-model.md 5, 6)::

    y[0:3]  x east, y north [m] from the launch point, z altitude of the
            body's reference point (its lowest component) [m]
    y[3:6]  velocity east, north, up [m/s]
    y[6 + 4 i + S_*]  per component i: gas mass [kg], gas temperature [K],
            film temperature [K], gas vented so far [kg] (zero for
            components without gas)

In the isothermal mode the gas and film temperature slots are set to the air
temperature at the balloon after every step (the right-hand side reads the
air's); the thermal model gives them derivatives and nothing else changes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .thermal import SIGMA, film_fluxes, h_external, h_internal

# Component kinds.
POINT = 0
ZERO_PRESSURE = 1
LATEX = 2
PARACHUTE = 3

# Columns of the component configuration matrix cfg[n, NCFG].
C_KIND = 0
C_MASS = 1  # structural mass [kg]
C_ROPE = 2  # rope from this component's top to the component above [m]
C_CDA = 3  # Cd*A [m2]: payload/release unit always, parachute when open, balloon debris after burst
C_MOLAR = 4  # lift gas molar mass [kg/mol]
C_VMAX = 5  # zero-pressure design volume [m3]
C_BURST_D = 6  # latex burst diameter [m]
C_CD_MODEL = 7  # 0 li2025, 1 constant
C_CD_VALUE = 8  # constant Cd
C_OPEN_SPEED = 9  # parachute: opens when descending faster than this after a burst [m/s]; 0 = at burst
C_VALVE_DP = 10  # zero-pressure: differential pressure at which the vent opens [Pa] (0: open duct)
C_VALVE_AREA = 11  # zero-pressure: vent area [m2]; 0 = ideal (instant) venting
C_VALVE_CD = 12  # zero-pressure: discharge coefficient of a finite vent [-]
C_A_SOL = 13  # film: effective solar absorptivity alpha (1 + tau / (1 - r))
C_A_IR = 14  # film: effective IR absorptivity
C_EMIT = 15  # film: emission factor eps (1 + tau_IR / (1 - r_IR))
C_FILM_HEATCAP = 16  # film: m_film c_film [J/K]
C_CP = 17  # gas c_p [J/(kg K)]
C_GAMMA = 18  # gas c_p / c_v
C_MU_REF = 19  # gas viscosity at 300 K [Pa s]
C_MU_EXP = 20
C_K_REF = 21  # gas conductivity at 300 K [W/(m K)]
C_K_EXP = 22
C_PR = 23  # gas Prandtl number
C_DIFFUSIVITY = 24  # film: D_eff of the gas through it [m2/s]
C_FILM_RHO = 25  # film density [kg/m3]
C_AREAL = 26  # film areal density [kg/m2]; 0 = envelope mass / surface
C_CMD_T1 = 27  # commanded vent opens [s]
C_CMD_T2 = 28  # commanded vent closes [s]
C_CMD_AREA = 29  # commanded vent area [m2] (0: none)
C_CD_SCALE = 30  # factor on the balloon's Cd (either model)
NCFG = 31

# Per-component state slots.
BASE = 6
NSLOT = 4
S_GAS = 0
S_TGAS = 1
S_TFILM = 2
S_VENT = 3

# Per-component discrete flags (int64 flags[n, 2]).
F_BURST = 0
F_OPEN = 1

# Options vector.
O_THERMAL = 0  # 0 isothermal
O_DRAG_FORM = 1  # 0 vector, 1 per-axis (paper Eqs. 22-26)
O_ADDED_MASS = 2  # C_v
O_GROUND = 3  # ground elevation [m]
O_W1 = 4  # zero-pressure overpressure coefficient
O_RTOL = 5
O_MAX_STEP = 6  # [s]
O_RELEASE_KIND = 7  # 0 none, 1 altitude, 2 time, 3 float
O_RELEASE_VALUE = 8  # altitude [m] / time [s] / float target altitude [m]
O_RELEASE_SPEED = 9  # float trigger: vertical speed below this [m/s]
O_RELEASE_BAND = 10  # float trigger: within this of the target [m]
O_FLOAT_HOLD = 11  # simulate this long after the first apex of a floating body [s]
O_T_END = 12  # hard end time [s]
O_APEX_ARMED = 13  # 1: detect the first apex (body floats on a zero-pressure balloon)
O_METHOD = 14  # 0 ROS2 (Rosenbrock-W, default), 1 Dormand-Prince 5(4) (reference)
O_ALBEDO = 15  # ground albedo eps_G
O_EPS_GROUND = 16  # ground IR emissivity eps_E
O_T_GROUND = 17  # ground temperature [K]
O_T_SKY = 18  # effective sky temperature [K]
O_KAPPA = 19  # diffuse sky coefficient kappa_s
O_COS_LAT0 = 20  # cos(launch latitude), to turn east offsets into hour angle
NOPT = 21
# opts[NOPT:] = sun table: [t0 [s], step [s], top-of-atmosphere irradiance [W/m2], elevations [rad]...]

# Per-component diagnostics stored with every step.
A_ALT = 0  # altitude of the component's centre [m]
A_VOL = 1  # gas volume [m3]
A_BUOY = 2  # buoyancy [N]
A_DRAG = 3  # vertical drag [N]
A_DIAM = 4  # top diameter [m]
A_TAIR = 5  # air temperature there [K]
A_FULL = 6  # 1 when a zero-pressure balloon is at its design volume
A_Q_DIRECT = 7  # film heat terms [W], into the film (physics-model.md 6.2)
A_Q_DIFFUSE = 8
A_Q_ALBEDO = 9
A_Q_IR_EARTH = 10
A_Q_IR_SKY = 11
A_Q_IR_EMIT = 12  # emitted (a loss, > 0)
A_Q_CONV_EXT = 13
A_Q_CONV_INT = 14
A_Q_GAS = 15  # into the gas [W]
A_SUN_ELEV = 16  # sun elevation at the balloon [rad]
A_J_FF = 17  # thermal Jacobian block d(dT_film, dT_gas)/d(T_film, T_gas) [1/s]
A_J_FG = 18
A_J_GF = 19
A_J_GG = 20
NAUX = 21

# Event kinds.
EV_LAUNCH = 0
EV_RELEASE = 1
EV_BURST = 2
EV_PARACHUTE = 3
EV_APEX = 4
EV_LANDING = 5
EV_END = 6
EV_ABOVE_TABLE = 7

# Status codes.
ST_END = 0
ST_LANDED = 1
ST_RELEASED = 2
ST_BUFFER_FULL = 3
ST_FAILED = 4
ST_ABOVE_TABLE = 5

R_U = 8.314462618
G0 = 9.80665
R_E = 6371000.0
PI = math.pi
LN_RE_CRIT = math.log(4.5e5)
LI2025_STEP_WIDTH = 0.05  # in ln Re


@njit(cache=True, inline="always")
def _cell(s, n):
    """Cell index and fraction of a position s (in grid steps) on an n-node
    uniform grid, clamped to the grid's ends."""
    if s < 0.0:
        s = 0.0
    i = int(s)
    if i > n - 2:
        i = n - 2
    f = s - i
    if f > 1.0:
        f = 1.0
    return i, f


@njit(cache=True, inline="always")
def _air(z, env, z0, inv_dz):
    """Linear interpolation in the environment table at altitude z [m]."""
    i, f = _cell((z - z0) * inv_dz, env.shape[1])
    t = env[0, i] + f * (env[0, i + 1] - env[0, i])
    p = env[1, i] + f * (env[1, i + 1] - env[1, i])
    rho = env[2, i] + f * (env[2, i + 1] - env[2, i])
    u = env[3, i] + f * (env[3, i + 1] - env[3, i])
    v = env[4, i] + f * (env[4, i + 1] - env[4, i])
    dtdz = (env[0, i + 1] - env[0, i]) * inv_dz
    dpdz = (env[1, i + 1] - env[1, i]) * inv_dz
    return t, p, rho, u, v, dtdz, dpdz


@njit(cache=True, inline="always")
def _gravity(z):
    r = R_E / (R_E + z)
    return G0 * r * r


@njit(cache=True, inline="always")
def _sutherland(t):
    return 1.458e-6 * t * math.sqrt(t) / (t + 110.4)


@njit(cache=True, inline="always")
def _cd(model, value, re):
    """Drag coefficient: 1 constant; 0 Li 2025 Eq. 15 with its step at
    Re = 4.5e5 smoothed over +-5 % in Re (see drag.drag_coefficient_li2025)."""
    if model == 1:
        return value
    if re < 1e-9:
        re = 1e-9
    s = 0.5 * (1.0 + math.tanh((math.log(re) - LN_RE_CRIT) / LI2025_STEP_WIDTH))
    return (0.5 + 24.0 / re) * (1.0 - s) + 0.3 * s


@njit(cache=True, inline="always")
def _free_volume(kind, m_gas, t_gas, p_air, rho_air, g, molar, w1):
    """Gas volume [m3] of an unconstrained balloon; zero-pressure shapes carry
    the average overpressure dP = w1 b V^(1/3) (paper Eq. 8). One fixed-point
    pass from dP = 0: dP/P ~ 1e-3 and the pass contracts by ~5e-4, so the
    volume is exact to ~5e-7."""
    v = m_gas * R_U * t_gas / (molar * p_air)
    if kind == ZERO_PRESSURE and v > 0.0:
        dp = w1 * (rho_air - m_gas / v) * g * np.cbrt(v)
        v = m_gas * R_U * t_gas / (molar * (p_air + dp))
    return v


@njit(cache=True, inline="always")
def _height(kind, v):
    if kind == ZERO_PRESSURE:
        return 0.748 * 1.383 * np.cbrt(v)
    return np.cbrt(6.0 * v / PI)


@njit(cache=True, inline="always")
def _diameter(kind, v):
    if kind == ZERO_PRESSURE:
        return 1.383 * np.cbrt(v)
    return np.cbrt(6.0 * v / PI)


@njit(cache=True, inline="always")
def _place_balloon(kind, m_gas, z_bottom, vmax, molar, env, z0, inv_dz):
    """Height [m] of a balloon whose bottom is at z_bottom, from its gas at the
    bottom's air (no overpressure: the height only places the centre)."""
    t_a, p_a, rho_a, u_a, v_a, dtdz, dpdz = _air(z_bottom, env, z0, inv_dz)
    v = m_gas * R_U * t_a / (molar * p_a)
    if kind == ZERO_PRESSURE and v > vmax:
        v = vmax
    return _height(kind, v)


@njit(cache=True)
def _drag(cda, rho, vx, vy, vz, u, v, form):
    """Drag force (3-vector) [N] of a body part with Cd*A [m2] in air moving at (u, v, 0)."""
    rx = vx - u
    ry = vy - v
    rz = vz
    if form == 1:
        k = -0.5 * rho * cda
        return k * abs(rx) * rx, k * abs(ry) * ry, k * abs(rz) * rz
    speed = math.sqrt(rx * rx + ry * ry + rz * rz)
    k = -0.5 * rho * cda * speed
    return k * rx, k * ry, k * rz


@njit(cache=True, inline="always")
def _drag_jacobian(cda, rho, vx, vy, vz, u, v, form, jac):
    """Add d(drag)/d(velocity) [N s/m] of one part to jac (3x3), Cd held fixed."""
    r0 = vx - u
    r1 = vy - v
    r2 = vz
    if form == 1:
        jac[0, 0] -= rho * cda * abs(r0)
        jac[1, 1] -= rho * cda * abs(r1)
        jac[2, 2] -= rho * cda * abs(r2)
        return
    speed = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    if speed < 1e-12:
        return
    k = -0.5 * rho * cda
    r = (r0, r1, r2)
    for a in range(3):
        for b in range(3):
            jac[a, b] += k * (r[a] * r[b] / speed + (speed if a == b else 0.0))


@njit(cache=True, inline="always")
def _gas_cap(volume, t_gas, p_air, rho_air, m_gas, g, molar, w1, dp_open):
    """Gas a full envelope holds before its vent opens [kg]:
    V_max (P_air + dP + dP_open) M / (R_u T_gas), dP = w1 b V^(1/3) (paper Eq. 8)."""
    dp = w1 * (rho_air - m_gas / volume) * g * np.cbrt(volume)
    return volume * (p_air + dp + dp_open) * molar / (R_U * t_gas)


@njit(cache=True, inline="always")
def _vent_rate(m_gas, volume, t_gas, p_air, rho_air, g, molar, w1, dp_open, area, cdis):
    """dm_gas/dt [kg/s] of a full zero-pressure balloon through a finite vent,
    paper Eq. 28: -A c sqrt(2 dP_valve rho_gas), dP_valve = P_gas - P_air - dP - dP_open.

    An ideal vent (area 0) is not a rate: after every accepted step
    :func:`project_gas` removes what the envelope cannot hold. (As a rate in
    the right-hand side it switches on and off between the stages of one
    step and forces ~0.3 s steps while a balloon vents.)
    """
    if area <= 0.0:
        return 0.0
    p_gas = m_gas * R_U * t_gas / (molar * volume)
    dp = w1 * (rho_air - m_gas / volume) * g * np.cbrt(volume)
    excess = p_gas - p_air - dp - dp_open
    if excess <= 0.0:
        return 0.0
    return -area * cdis * math.sqrt(2.0 * excess * m_gas / volume)


@njit(cache=True, inline="always")
def _sun_elevation(t, x_east, opts):
    """Sun elevation [rad] at flight time t for a body x_east [m] east of the
    launch point: the launch site's table, shifted by the hour angle of the
    longitude offset (240 s per degree)."""
    n = opts.shape[0] - NOPT - 3
    if n < 2:
        return -1.0
    t0 = opts[NOPT]
    step = opts[NOPT + 1]
    dlon_deg = x_east / (R_E * opts[O_COS_LAT0]) * 180.0 / PI
    dlon_deg = (dlon_deg + 180.0) % 360.0 - 180.0
    i, f = _cell((t + 240.0 * dlon_deg - t0) / step, n)
    e0 = opts[NOPT + 3 + i]
    return e0 + f * (opts[NOPT + 4 + i] - e0)


@njit(cache=True)
def _leak_and_command(i, t, cfg, kind, m_gas, t_gas, volume, area_surf, height, rho_a, rho_g, g, p_super):
    """Gas lost [kg/s] by permeation (paper Eq. 28's second term, C_out ~ 0)
    and through a commanded vent open between C_CMD_T1 and C_CMD_T2.

    Returns (permeation, commanded vent), both <= 0."""
    dm = 0.0
    vent = 0.0
    d_eff = cfg[i, C_DIFFUSIVITY]
    if d_eff > 0.0 and area_surf > 0.0:
        areal = cfg[i, C_AREAL]
        if areal <= 0.0:
            areal = cfg[i, C_MASS] / area_surf
        thickness = areal / cfg[i, C_FILM_RHO]
        c_in = m_gas / (cfg[i, C_MOLAR] * volume)  # mol/m3, = P_gas / (R_u T_gas)
        dm -= cfg[i, C_MOLAR] * d_eff * c_in / thickness * area_surf
    if cfg[i, C_CMD_AREA] > 0.0 and cfg[i, C_CMD_T1] <= t <= cfg[i, C_CMD_T2]:
        # A top valve sees the buoyancy head of the whole bubble plus any
        # superpressure beyond the mean head (p_super is above P_air + dP).
        dp_valve = (rho_a - rho_g) * g * height + p_super
        if dp_valve > 0.0:
            vent = -cfg[i, C_CMD_AREA] * cfg[i, C_VALVE_CD] * math.sqrt(2.0 * dp_valve * rho_g)
            vent *= m_gas / (m_gas + 1e-4)  # an emptying balloon: the flow dies out instead of overshooting 0
    return dm, vent


@njit(cache=True)
def _thermal(i, t, y, cfg, opts, kind, m_gas, t_gas, volume, sealed, diam, zc, t_a, p_a, rho_a, mu_a, speed,
             dpdz, vz, x_east, dm_mass, aux):
    """Film and gas temperature derivatives (physics-model.md 6.1-6.2).

    Gas: free expansion (slack, or full and venting at the cap):
    dT/dt = Q/(m c_p) + ((gamma - 1)/gamma) (T/P) dP/dt; sealed at V_max:
    dT/dt = Q/(m c_v) + (gamma - 1) T (dm/dt)/m. Never an implicit iteration
    of V on T. Writes the heat terms and the 2x2 Jacobian block into aux.
    """
    base = BASE + NSLOT * i
    t_film = y[base + S_TFILM]
    if kind == ZERO_PRESSURE:
        area_surf = 4.94 * np.cbrt(volume) ** 2
    else:
        area_surf = PI * diam * diam
    elev = _sun_elevation(t, x_east, opts)
    sin_e = math.sin(elev)
    dip = math.acos(R_E / (R_E + max(zc, 0.0)))
    # The disc sets over ~0.5 deg: ramp the sunlight across +-0.25 deg of the
    # geometric horizon (a hard switch stalls the step control at sunset).
    lit = (elev + dip) / 0.00873 + 0.5
    lit = 0.0 if lit < 0.0 else (1.0 if lit > 1.0 else lit)
    visible = lit > 0.0
    area_proj = 0.25 * PI * diam * diam
    if kind == ZERO_PRESSURE:
        area_proj *= 0.9125 + 0.0875 * sin_e  # paper Eq. 12, cos(pi/2 - e) = sin e
    rho_g = m_gas / volume
    mu_g = cfg[i, C_MU_REF] * (t_gas / 300.0) ** cfg[i, C_MU_EXP]
    k_g = cfg[i, C_K_REF] * (t_gas / 300.0) ** cfg[i, C_K_EXP]
    h_in = h_internal(t_film, t_gas, rho_g, mu_g, k_g, cfg[i, C_PR])
    h_ex = h_external(t_film, t_a, rho_a, mu_a, speed, diam)
    q = film_fluxes(
        cfg[i, C_A_SOL], cfg[i, C_A_IR], cfg[i, C_EMIT], area_surf, area_proj, opts[NOPT + 2] * lit, sin_e, visible,
        p_a, zc, opts[O_ALBEDO], opts[O_EPS_GROUND], opts[O_T_GROUND], opts[O_T_SKY], opts[O_KAPPA],
        t_film, t_a, t_gas, h_ex, h_in,
    )
    heat_film = q[0] + q[1] + q[2] + q[3] + q[4] - q[5] + q[6] + q[7]
    c_film = cfg[i, C_FILM_HEATCAP]
    d_tfilm = heat_film / c_film
    q_gas = -q[7]
    gamma = cfg[i, C_GAMMA]
    cp = cfg[i, C_CP]
    if sealed:
        c_gas = cp / gamma
        d_tgas = q_gas / (m_gas * c_gas) + (gamma - 1.0) * t_gas * dm_mass / m_gas
    else:
        c_gas = cp
        d_tgas = q_gas / (m_gas * cp) + (gamma - 1.0) / gamma * t_gas * dpdz * vz / p_a
    for k in range(8):
        aux[i, A_Q_DIRECT + k] = q[k]
    aux[i, A_Q_GAS] = q_gas
    aux[i, A_SUN_ELEV] = elev
    ha = h_in * area_surf
    aux[i, A_J_FF] = -(4.0 * cfg[i, C_EMIT] * SIGMA * area_surf * t_film**3 + (h_ex * area_surf) + ha) / c_film
    aux[i, A_J_FG] = ha / c_film
    aux[i, A_J_GF] = ha / (m_gas * c_gas)
    aux[i, A_J_GG] = -ha / (m_gas * c_gas)
    return d_tgas, d_tfilm


@njit(cache=True)
def rhs(t, y, cfg, flags, env, z0, inv_dz, opts, dy, aux, jac):
    """dy/dt of one rigid body; fills aux[i, A_*] with per-component
    diagnostics and jac with d(acceleration)/d(velocity) (drag only)."""
    n = cfg.shape[0]
    z = y[2]
    vx = y[3]
    vy = y[4]
    vz = y[5]
    form = int(opts[O_DRAG_FORM])
    cv = opts[O_ADDED_MASS]
    w1 = opts[O_W1]
    fx = 0.0
    fy = 0.0
    fz = 0.0
    inertia = 0.0
    for k in range(y.shape[0]):
        dy[k] = 0.0
    for a in range(3):
        for b in range(3):
            jac[a, b] = 0.0
    bottom = 0.0
    for i in range(n - 1, -1, -1):
        kind = int(cfg[i, C_KIND])
        mass = cfg[i, C_MASS]
        base = BASE + NSLOT * i
        buoy = 0.0
        volume = 0.0
        diam = 0.0
        full = 0.0
        if (kind == ZERO_PRESSURE or kind == LATEX) and flags[i, F_BURST] == 0:
            m_gas = y[base + S_GAS]
            molar = cfg[i, C_MOLAR]
            # Place the balloon: its centre sits half its height above its bottom.
            h = _place_balloon(kind, m_gas, z + bottom, cfg[i, C_VMAX], molar, env, z0, inv_dz)
            zc = z + bottom + 0.5 * h
            t_a, p_a, rho_a, u_a, v_a, dtdz, dpdz = _air(zc, env, z0, inv_dz)
            g = _gravity(zc)
            thermal = opts[O_THERMAL] != 0.0
            t_gas = y[base + S_TGAS] if thermal else t_a
            volume = _free_volume(kind, m_gas, t_gas, p_a, rho_a, g, molar, w1)
            dm = 0.0
            sealed = False
            p_super = 0.0
            if kind == ZERO_PRESSURE and volume >= cfg[i, C_VMAX]:
                # Full: the envelope holds V_max and the gas pressure rises above
                # P_air + dP until the vent opens (physics-model.md 4).
                volume = cfg[i, C_VMAX]
                full = 1.0
                dm = _vent_rate(m_gas, volume, t_gas, p_a, rho_a, g, molar, w1, cfg[i, C_VALVE_DP], cfg[i, C_VALVE_AREA], cfg[i, C_VALVE_CD])
                m_cap = _gas_cap(volume, t_gas, p_a, rho_a, m_gas, g, molar, w1, cfg[i, C_VALVE_DP])
                # Sealed (holding superpressure) unless an ideal vent is spilling at the cap.
                sealed = cfg[i, C_VALVE_AREA] > 0.0 or m_gas < m_cap * (1.0 - 1e-6)
                dp_mean = w1 * (rho_a - m_gas / volume) * g * np.cbrt(volume)
                p_super = max(m_gas * R_U * t_gas / (molar * volume) - p_a - dp_mean, 0.0)
            rho_g = m_gas / volume
            buoy = volume * (rho_a - rho_g) * g
            fz += buoy - mass * g
            inertia += mass + m_gas + cv * rho_a * volume
            diam = _diameter(kind, volume)
            area = 0.25 * PI * diam * diam
            rx = vx - u_a
            ry = vy - v_a
            speed = math.sqrt(rx * rx + ry * ry + vz * vz)
            re = rho_a * speed * diam / _sutherland(t_a)
            cd = _cd(int(cfg[i, C_CD_MODEL]), cfg[i, C_CD_VALUE], re) * cfg[i, C_CD_SCALE]
            dx_, dy_, dz_ = _drag(cd * area, rho_a, vx, vy, vz, u_a, v_a, form)
            _drag_jacobian(cd * area, rho_a, vx, vy, vz, u_a, v_a, form, jac)
            fx += dx_
            fy += dy_
            fz += dz_
            area_surf = 4.94 * np.cbrt(volume) ** 2 if kind == ZERO_PRESSURE else PI * diam * diam
            leak, commanded = _leak_and_command(i, t, cfg, kind, m_gas, t_gas, volume, area_surf, h, rho_a, rho_g, g, p_super)
            dy[base + S_VENT] = -(dm + commanded)  # vented: valve, duct and command; not permeation
            dm += leak + commanded
            dy[base + S_GAS] = dm
            if thermal:
                dy[base + S_TGAS], dy[base + S_TFILM] = _thermal(
                    i, t, y, cfg, opts, kind, m_gas, t_gas, volume, sealed, diam, zc, t_a, p_a, rho_a,
                    _sutherland(t_a), speed, dpdz, vz, y[0], dm, aux,
                )
            else:
                # Isothermal: the temperature slots are set to the air's after each
                # step (see integrate).
                dy[base + S_TGAS] = 0.0
                dy[base + S_TFILM] = 0.0
            aux[i, A_DRAG] = dz_
            bottom += h + cfg[i, C_ROPE]
        else:
            zc = z + bottom
            t_a, p_a, rho_a, u_a, v_a, dtdz, dpdz = _air(zc, env, z0, inv_dz)
            g = _gravity(zc)
            fz -= mass * g
            inertia += mass
            cda = cfg[i, C_CDA]
            if kind == PARACHUTE and flags[i, F_OPEN] == 0:
                cda = 0.0
            dx_, dy_, dz_ = _drag(cda, rho_a, vx, vy, vz, u_a, v_a, form)
            _drag_jacobian(cda, rho_a, vx, vy, vz, u_a, v_a, form, jac)
            fx += dx_
            fy += dy_
            fz += dz_
            aux[i, A_DRAG] = dz_
            for k in range(A_Q_DIRECT, NAUX):
                aux[i, k] = 0.0
            bottom += cfg[i, C_ROPE]
        aux[i, A_ALT] = zc
        aux[i, A_VOL] = volume
        aux[i, A_BUOY] = buoy
        aux[i, A_DIAM] = diam
        aux[i, A_TAIR] = t_a
        aux[i, A_FULL] = full
    dy[0] = vx
    dy[1] = vy
    dy[2] = vz
    dy[3] = fx / inertia
    dy[4] = fy / inertia
    dy[5] = fz / inertia
    for a in range(3):
        for b in range(3):
            jac[a, b] /= inertia
    return fz


@njit(cache=True)
def project_gas(y, cfg, flags, env, z0, inv_dz, opts):
    """Clip each full zero-pressure balloon's gas to what V_max holds at the
    current state (removes integration drift of the ideal duct); the clipped
    gas is counted as vented."""
    n = cfg.shape[0]
    z = y[2]
    bottom = 0.0
    w1 = opts[O_W1]
    changed = False
    for i in range(n - 1, -1, -1):
        kind = int(cfg[i, C_KIND])
        base = BASE + NSLOT * i
        if (kind == ZERO_PRESSURE or kind == LATEX) and flags[i, F_BURST] == 0:
            m_gas = y[base + S_GAS]
            molar = cfg[i, C_MOLAR]
            h = _place_balloon(kind, m_gas, z + bottom, cfg[i, C_VMAX], molar, env, z0, inv_dz)
            if kind == ZERO_PRESSURE and cfg[i, C_VALVE_AREA] <= 0.0:
                zc = z + bottom + 0.5 * h
                t_a, p_a, rho_a, u_a, v_a, dtdz, dpdz = _air(zc, env, z0, inv_dz)
                g = _gravity(zc)
                t_gas = t_a if opts[O_THERMAL] == 0.0 else y[base + S_TGAS]
                vmax = cfg[i, C_VMAX]
                # The cap depends weakly on the gas density (through dP): two passes
                # from a physical bound make it exact for any starting excess.
                m_cap = _gas_cap(vmax, t_gas, p_a, rho_a, min(m_gas, vmax * rho_a), g, molar, w1, cfg[i, C_VALVE_DP])
                m_cap = _gas_cap(vmax, t_gas, p_a, rho_a, min(m_gas, m_cap), g, molar, w1, cfg[i, C_VALVE_DP])
                if m_gas > m_cap:
                    y[base + S_VENT] += m_gas - m_cap
                    y[base + S_GAS] = m_cap
                    changed = True
            bottom += h + cfg[i, C_ROPE]
        else:
            bottom += cfg[i, C_ROPE]
    return changed


ROS_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)


@njit(cache=True, inline="always")
def _solve_w(r, h, minv, aux0, out):
    """Solve (I - gamma h J) out = r, with J holding d(position)/dt = v, the
    drag block d(acceleration)/d(velocity) and each balloon's 2x2 block of
    film and gas temperatures (a W-method needs no other terms)."""
    gh = ROS_GAMMA * h
    for i in range(aux0.shape[0]):
        jff = aux0[i, A_J_FF]
        jgg = aux0[i, A_J_GG]
        if jff != 0.0 or jgg != 0.0:
            bf = BASE + NSLOT * i + S_TFILM
            bg = BASE + NSLOT * i + S_TGAS
            a = 1.0 - gh * jff
            b = -gh * aux0[i, A_J_FG]
            c = -gh * aux0[i, A_J_GF]
            d = 1.0 - gh * jgg
            det = a * d - b * c
            kf = (d * r[bf] - b * r[bg]) / det
            kg = (a * r[bg] - c * r[bf]) / det
            r[bf] = kf
            r[bg] = kg
    r3 = r[3]
    r4 = r[4]
    r5 = r[5]
    for j in range(out.shape[0]):
        out[j] = r[j]
    out[3] = minv[0, 0] * r3 + minv[0, 1] * r4 + minv[0, 2] * r5
    out[4] = minv[1, 0] * r3 + minv[1, 1] * r4 + minv[1, 2] * r5
    out[5] = minv[2, 0] * r3 + minv[2, 1] * r4 + minv[2, 2] * r5
    out[0] = r[0] + gh * out[3]
    out[1] = r[1] + gh * out[4]
    out[2] = r[2] + gh * out[5]


@njit(cache=True, inline="always")
def _inverse_w(jac, h, minv):
    """minv = (I - gamma h A)^-1 for the 3x3 drag block A."""
    gh = ROS_GAMMA * h
    a = 1.0 - gh * jac[0, 0]
    b = -gh * jac[0, 1]
    c = -gh * jac[0, 2]
    d = -gh * jac[1, 0]
    e = 1.0 - gh * jac[1, 1]
    f = -gh * jac[1, 2]
    g = -gh * jac[2, 0]
    hh = -gh * jac[2, 1]
    i = 1.0 - gh * jac[2, 2]
    det = a * (e * i - f * hh) - b * (d * i - f * g) + c * (d * hh - e * g)
    minv[0, 0] = (e * i - f * hh) / det
    minv[0, 1] = (c * hh - b * i) / det
    minv[0, 2] = (b * f - c * e) / det
    minv[1, 0] = (f * g - d * i) / det
    minv[1, 1] = (a * i - c * g) / det
    minv[1, 2] = (c * d - a * f) / det
    minv[2, 0] = (d * hh - e * g) / det
    minv[2, 1] = (b * g - a * hh) / det
    minv[2, 2] = (a * e - b * d) / det


@njit(cache=True)
def _ros_step(t, y, h, f0, jac, aux0, cfg, flags, env, z0, inv_dz, opts, k, tmp, y_new, err, aux, jac_tmp, minv):
    """One step of ROS2 (Verwer et al. 1999, SIAM J. Sci. Comput. 20(4)):
    an L-stable, second-order Rosenbrock-W method with a first-order embedded
    solution for step control. The drag makes the motion mildly stiff
    (relaxation times of 0.2-1 s under a parachute or a light stack); an
    explicit method is held to steps below ~1-4 s by stability, ROS2 is not.

        (I - g h J) k1 = f(y)
        (I - g h J) k2 = f(y + h k1) - 2 k1
        y1 = y + 3/2 h k1 + 1/2 h k2,    err = 1/2 h (k1 + k2)
    """
    n = y.shape[0]
    _inverse_w(jac, h, minv)
    for j in range(n):
        tmp[j] = f0[j]
    _solve_w(tmp, h, minv, aux0, k[0])
    for j in range(n):
        tmp[j] = y[j] + h * k[0, j]
    rhs(t + h, tmp, cfg, flags, env, z0, inv_dz, opts, k[2], aux, jac_tmp)
    for j in range(n):
        k[2, j] -= 2.0 * k[0, j]
    _solve_w(k[2], h, minv, aux0, k[1])
    for j in range(n):
        y_new[j] = y[j] + h * (1.5 * k[0, j] + 0.5 * k[1, j])
        err[j] = 0.5 * h * (k[0, j] + k[1, j])


# Dormand-Prince 5(4) tableau.
_C2, _C3, _C4, _C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
_A21 = 1.0 / 5.0
_A31, _A32 = 3.0 / 40.0, 9.0 / 40.0
_A41, _A42, _A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
_A51, _A52, _A53, _A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
_A61, _A62, _A63, _A64, _A65 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0
_B1, _B3, _B4, _B5, _B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
_E1 = 71.0 / 57600.0
_E3 = -71.0 / 16695.0
_E4 = 71.0 / 1920.0
_E5 = -17253.0 / 339200.0
_E6 = 22.0 / 525.0
_E7 = -1.0 / 40.0


@njit(cache=True)
def _dp_step(t, y, h, k1, cfg, flags, env, z0, inv_dz, opts, k, tmp, y_new, err, aux, jac_tmp):
    """One Dormand-Prince step from (t, y) with k1 = f(t, y); fills y_new, err
    and k[6] = f(t + h, y_new) (first-same-as-last)."""
    n = y.shape[0]
    for j in range(n):
        tmp[j] = y[j] + h * _A21 * k1[j]
    rhs(t + _C2 * h, tmp, cfg, flags, env, z0, inv_dz, opts, k[1], aux, jac_tmp)
    for j in range(n):
        tmp[j] = y[j] + h * (_A31 * k1[j] + _A32 * k[1, j])
    rhs(t + _C3 * h, tmp, cfg, flags, env, z0, inv_dz, opts, k[2], aux, jac_tmp)
    for j in range(n):
        tmp[j] = y[j] + h * (_A41 * k1[j] + _A42 * k[1, j] + _A43 * k[2, j])
    rhs(t + _C4 * h, tmp, cfg, flags, env, z0, inv_dz, opts, k[3], aux, jac_tmp)
    for j in range(n):
        tmp[j] = y[j] + h * (_A51 * k1[j] + _A52 * k[1, j] + _A53 * k[2, j] + _A54 * k[3, j])
    rhs(t + _C5 * h, tmp, cfg, flags, env, z0, inv_dz, opts, k[4], aux, jac_tmp)
    for j in range(n):
        tmp[j] = y[j] + h * (_A61 * k1[j] + _A62 * k[1, j] + _A63 * k[2, j] + _A64 * k[3, j] + _A65 * k[4, j])
    rhs(t + h, tmp, cfg, flags, env, z0, inv_dz, opts, k[5], aux, jac_tmp)
    for j in range(n):
        y_new[j] = y[j] + h * (_B1 * k1[j] + _B3 * k[2, j] + _B4 * k[3, j] + _B5 * k[4, j] + _B6 * k[5, j])
    rhs(t + h, y_new, cfg, flags, env, z0, inv_dz, opts, k[6], aux, jac_tmp)
    for j in range(n):
        err[j] = h * (_E1 * k1[j] + _E3 * k[2, j] + _E4 * k[3, j] + _E5 * k[4, j] + _E6 * k[5, j] + _E7 * k[6, j])


@njit(cache=True)
def _step(t, y, h, k1, jac, aux0, cfg, flags, env, z0, inv_dz, opts, k, tmp, y_new, err, aux_new, jac_new, minv):
    """One step of the chosen method; leaves f(t + h, y_new) in k[6], its
    drag Jacobian in jac_new and the diagnostics at y_new in aux_new."""
    if opts[O_METHOD] == 1.0:
        _dp_step(t, y, h, k1, cfg, flags, env, z0, inv_dz, opts, k, tmp, y_new, err, aux_new, jac_new)
    else:
        _ros_step(t, y, h, k1, jac, aux0, cfg, flags, env, z0, inv_dz, opts, k, tmp, y_new, err, aux_new, jac_new, minv)
        rhs(t + h, y_new, cfg, flags, env, z0, inv_dz, opts, k[6], aux_new, jac_new)


@njit(cache=True)
def _error_norm(err, y0, y1, atol, rtol):
    s = 0.0
    n = err.shape[0]
    for j in range(n):
        sc = atol[j] + rtol * max(abs(y0[j]), abs(y1[j]))
        e = err[j] / sc
        s += e * e
    return math.sqrt(s / n)


@njit(cache=True)
def _event_values(t, y, aux, cfg, flags, opts, airborne, apex_armed, t_end, out):
    """Event functions, each crossing from negative to >= 0 when it fires.

    out[0] landing, out[1] release, out[2] apex, out[3] end time,
    out[4 + i] burst of component i.
    """
    ground = opts[O_GROUND]
    out[0] = (ground - y[2]) if (airborne and y[5] < 0.0) else -1.0
    kind = int(opts[O_RELEASE_KIND])
    if kind == 1:
        out[1] = y[2] - opts[O_RELEASE_VALUE]
    elif kind == 2:
        out[1] = t - opts[O_RELEASE_VALUE]
    elif kind == 3:
        near = abs(y[2] - opts[O_RELEASE_VALUE]) <= opts[O_RELEASE_BAND]
        out[1] = 1.0 if (near and airborne and y[5] <= opts[O_RELEASE_SPEED]) else -1.0
    else:
        out[1] = -1.0
    out[2] = -y[5] if (apex_armed and y[2] > ground + 100.0) else -1.0
    out[3] = t - t_end
    for i in range(cfg.shape[0]):
        if int(cfg[i, C_KIND]) == LATEX and flags[i, F_BURST] == 0:
            out[4 + i] = aux[i, A_DIAM] - cfg[i, C_BURST_D]
        else:
            out[4 + i] = -1.0


@njit(cache=True)
def integrate(
    t0, y0, cfg, flags, env, z0, inv_dz, opts, atol, t_hist, y_hist, a_hist, ev_kind, ev_time, ev_comp, ev_row
):
    """Integrate one body from (t0, y0) until it lands, is released, or reaches
    the end time. Events are located to within 1e-3 s or 1e-3 in their value.

    Returns (status, rows_written, events_written, steps_taken, final_time).
    """
    n = y0.shape[0]
    nc = cfg.shape[0]
    max_rows = t_hist.shape[0]
    max_events = ev_kind.shape[0]
    rtol = opts[O_RTOL]
    h_max = opts[O_MAX_STEP]
    k = np.empty((7, n))
    k1 = np.empty(n)
    tmp = np.empty(n)
    y = y0.copy()
    y_new = np.empty(n)
    y_try = np.empty(n)
    err = np.empty(n)
    aux = np.zeros((nc, NAUX))
    aux_new = np.zeros((nc, NAUX))
    jac = np.zeros((3, 3))
    jac_new = np.zeros((3, 3))
    minv = np.zeros((3, 3))
    order_exp = -0.2 if opts[O_METHOD] == 1.0 else -0.5
    g0 = np.empty(4 + nc)
    g1 = np.empty(4 + nc)
    t = t0
    rhs(t, y, cfg, flags, env, z0, inv_dz, opts, k1, aux, jac)
    rows = 0
    events = 0
    steps = 0
    t_hist[0] = t
    y_hist[0, :] = y
    a_hist[0, :, :] = aux
    rows = 1
    airborne = y[2] > opts[O_GROUND] + 1.0
    apex_armed = opts[O_APEX_ARMED] != 0.0
    t_end = opts[O_T_END]
    z_top = z0 + (env.shape[1] - 1) / inv_dz
    h = 1.0
    while True:
        if rows >= max_rows - 2 or events >= max_events - 2:
            return ST_BUFFER_FULL, rows, events, steps, t
        if h > h_max:
            h = h_max
        last = False
        if t + h >= t_end:
            h = t_end - t
            last = True
        # Land on the opening and closing of a commanded vent.
        for i in range(nc):
            if cfg[i, C_CMD_AREA] > 0.0:
                for bp in (cfg[i, C_CMD_T1], cfg[i, C_CMD_T2]):
                    if t < bp - 1e-9 and t + h > bp:
                        h = bp - t
                        last = False
        if h < 1e-9:
            return ST_END, rows, events, steps, t
        _step(t, y, h, k1, jac, aux, cfg, flags, env, z0, inv_dz, opts, k, tmp, y_new, err, aux_new, jac_new, minv)
        e = _error_norm(err, y, y_new, atol, rtol)
        if not math.isfinite(e):
            h *= 0.25
            if h < 1e-6:
                return ST_FAILED, rows, events, steps, t
            continue
        if e > 1.0:
            h *= max(0.2, 0.9 * e ** order_exp)
            if h < 1e-6:
                return ST_FAILED, rows, events, steps, t
            continue
        steps += 1
        # Accepted: look for events crossing inside (t, t + h].
        _event_values(t, y, aux, cfg, flags, opts, airborne, apex_armed, t_end, g0)
        _event_values(t + h, y_new, aux_new, cfg, flags, opts, airborne or y_new[2] > opts[O_GROUND] + 1.0, apex_armed, t_end, g1)
        first = -1
        first_frac = 2.0
        for j in range(4 + nc):
            if g0[j] < 0.0 and g1[j] >= 0.0:
                frac = g0[j] / (g0[j] - g1[j])
                if frac < first_frac:
                    first_frac = frac
                    first = j
        h_done = h
        if first >= 0 and first != 3:
            # Secant refinement of the crossing time, restepping from (t, y).
            lo = 0.0
            hi = h
            g_lo = g0[first]
            g_hi = g1[first]
            h_ev = h * first_frac
            converged = False
            for _ in range(30):
                _step(t, y, h_ev, k1, jac, aux, cfg, flags, env, z0, inv_dz, opts, k, tmp, y_try, err, aux_new, jac_new, minv)
                _event_values(t + h_ev, y_try, aux_new, cfg, flags, opts, True if first == 0 else airborne, apex_armed, t_end, g1)
                g = g1[first]
                if g >= 0.0:
                    hi = h_ev
                    g_hi = g
                else:
                    lo = h_ev
                    g_lo = g
                if (hi - lo) < 1e-3 or abs(g) < 1e-4:
                    converged = abs(g) < 1e-4 or g >= 0.0
                    break
                h_ev = lo + (hi - lo) * (-g_lo) / (g_hi - g_lo) if g_hi != g_lo else 0.5 * (lo + hi)
                if h_ev <= lo or h_ev >= hi:
                    h_ev = 0.5 * (lo + hi)
            if not converged:
                # Land on the far side of the crossing.
                h_ev = hi
                _step(t, y, h_ev, k1, jac, aux, cfg, flags, env, z0, inv_dz, opts, k, tmp, y_try, err, aux_new, jac_new, minv)
            for j in range(n):
                y_new[j] = y_try[j]
            h_done = h_ev
        t = t + h_done
        for j in range(n):
            y[j] = y_new[j]
        changed = project_gas(y, cfg, flags, env, z0, inv_dz, opts)
        if not airborne and y[2] > opts[O_GROUND] + 1.0:
            airborne = True
        status = -1
        if y[2] > z_top:
            status = ST_ABOVE_TABLE
        if first >= 4:
            # Keep the state just before the burst too, so output sampled
            # between steps does not smear the jump (the row after it has no gas).
            t_hist[rows] = t
            y_hist[rows, :] = y
            a_hist[rows, :, :] = aux_new
            rows += 1
        if first == 0:
            y[2] = opts[O_GROUND]
            ev_kind[events] = EV_LANDING
            ev_comp[events] = nc - 1
            status = ST_LANDED
        elif first == 1:
            ev_kind[events] = EV_RELEASE
            ev_comp[events] = -1
            status = ST_RELEASED
        elif first == 2:
            ev_kind[events] = EV_APEX
            ev_comp[events] = -1
            apex_armed = False
            if t + opts[O_FLOAT_HOLD] < t_end:
                t_end = t + opts[O_FLOAT_HOLD]
        elif first >= 4:
            comp = first - 4
            flags[comp, F_BURST] = 1
            ev_kind[events] = EV_BURST
            ev_comp[events] = comp
            # The gas is gone; the envelope's mass stays on the line as debris.
            y[BASE + NSLOT * comp + S_GAS] = 0.0
            apex_armed = False
        if first >= 0 and first != 3:
            ev_time[events] = t
            ev_row[events] = rows
            events += 1
        # Parachutes open at a burst of their body, or (with an opening speed) once
        # after a burst the body falls faster than that (checked at step ends).
        any_burst = False
        for i in range(nc):
            if flags[i, F_BURST] == 1:
                any_burst = True
        if any_burst:
            for i in range(nc):
                if int(cfg[i, C_KIND]) == PARACHUTE and flags[i, F_OPEN] == 0 and events < max_events:
                    if cfg[i, C_OPEN_SPEED] <= 0.0 or -y[5] >= cfg[i, C_OPEN_SPEED]:
                        flags[i, F_OPEN] = 1
                        ev_kind[events] = EV_PARACHUTE
                        ev_comp[events] = i
                        ev_time[events] = t
                        ev_row[events] = rows
                        events += 1
                        changed = True
        if changed or first >= 0:
            rhs(t, y, cfg, flags, env, z0, inv_dz, opts, k1, aux, jac)
        else:
            for j in range(n):
                k1[j] = k[6, j]
            aux[:, :] = aux_new
            jac[:, :] = jac_new
        if opts[O_THERMAL] == 0.0:
            for i in range(nc):
                kind = int(cfg[i, C_KIND])
                if (kind == ZERO_PRESSURE or kind == LATEX) and flags[i, F_BURST] == 0:
                    y[BASE + NSLOT * i + S_TGAS] = aux[i, A_TAIR]
                    y[BASE + NSLOT * i + S_TFILM] = aux[i, A_TAIR]
        t_hist[rows] = t
        y_hist[rows, :] = y
        a_hist[rows, :, :] = aux
        rows += 1
        if status >= 0:
            return status, rows, events, steps, t
        if last and first < 0:
            return ST_END, rows, events, steps, t
        if first == 3:
            return ST_END, rows, events, steps, t
        if first < 0:
            h = h * min(5.0, 0.9 * max(e, 1e-10) ** order_exp)
        # After an event keep the step that the controller last chose.


@njit(cache=True)
def net_vertical_force(y, cfg, flags, env, z0, inv_dz, opts):
    """Net vertical force [N] on a body at state y (e.g. at rest on the pad)."""
    n = y.shape[0]
    dy = np.empty(n)
    aux = np.zeros((cfg.shape[0], NAUX))
    jac = np.zeros((3, 3))
    return rhs(0.0, y, cfg, flags, env, z0, inv_dz, opts, dy, aux, jac)


@njit(cache=True)
def diagnostics(y, cfg, flags, env, z0, inv_dz, opts):
    """Per-component diagnostics aux[n, NAUX] at state y."""
    aux = np.zeros((cfg.shape[0], NAUX))
    dy = np.empty(y.shape[0])
    jac = np.zeros((3, 3))
    rhs(0.0, y, cfg, flags, env, z0, inv_dz, opts, dy, aux, jac)
    return aux


@njit(cache=True)
def component_offsets(y, cfg, flags, env, z0, inv_dz, opts):
    """Altitude of each component's bottom above the body reference [m]."""
    n = cfg.shape[0]
    out = np.zeros(n)
    dy = np.empty(y.shape[0])
    aux = np.zeros((n, NAUX))
    jac = np.zeros((3, 3))
    rhs(0.0, y, cfg, flags, env, z0, inv_dz, opts, dy, aux, jac)
    bottom = 0.0
    for i in range(n - 1, -1, -1):
        out[i] = bottom
        kind = int(cfg[i, C_KIND])
        if (kind == ZERO_PRESSURE or kind == LATEX) and flags[i, F_BURST] == 0:
            h = _height(kind, aux[i, A_VOL])
            bottom += h + cfg[i, C_ROPE]
        else:
            bottom += cfg[i, C_ROPE]
    return out
