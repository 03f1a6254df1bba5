"""The control tick (paper Figure 2): demand -> attitude error -> gain-scheduled PID -> control moment ->
allocation -> actuator demands.  Allocation-free per tick (preallocated arrays, numba kernels).

One tick has two stages.

**Stage A -- the demand** (a vector of layout ``DM_*``): the inertial net-thrust vector ``T_I`` wanted now,
the fallback body-axis direction, the reference angular rate and the attitude mode.  Three producers:

* :func:`plan_demand` -- the stored plan sampled at ``t`` (:mod:`gnc.control.reference`) plus, optionally, the
  trajectory-tracking correction ``T_I += m sat(k_r (r_ref - r) + k_v (v_ref - v))`` (the plan is only
  refreshed every 10 s; this closes the translational loop in between);
* :func:`gnc.control.terminal.terminal_demand` -- the terminal phase below 1 km (TVC only);
* :func:`hold_demand` -- body vertical, a given thrust (entry and safe modes).

**Stage B -- :func:`control_law`**: the reference direction ``d_I`` (along ``T_I`` in ``"thrust"`` mode --
the paper's *thrust vector -> theta_ref, psi_ref, T_ref* -- or the plan's ``x_B``), kept inside the tilt cone of
Eq. 7; the attitude error as the small rotation ``e_B = C_BI (x_B x d_I) angle / |x_B x d_I|`` whose ``y`` and
``z`` components drive the decoupled pitch and yaw PIDs (valid at any roll angle: the paper's low-roll-rate
decoupling); the PID in angular-acceleration form with gains interpolated in altitude,

    alpha_cmd = Kp(h) e + Ki(h) int e dt + Kd(h) (omega_ref - omega),    M_cmd = J_N(m) alpha_cmd - M_aero,model

(anti-windup: the integrator stops while the allocator reports the axis unmet and the error pushes further,
and is clamped; when the current authority ``(l T sin(delta_max) + |E_fin| delta_fin) / J_N`` is short of
``Kp * authority_error_rad`` -- the design tool's own bandwidth rule -- the gains are scaled in frequency,
``Kp s^2, Ki s^3, Kd s``, as a low-thrust, low-Q flight needs); a roll damper ``M_x = -k J_A omega_x`` on the fins; the aero moment of the on-board spherical
model (Eq. 15) cancelled as a feedforward; then :func:`gnc.control.allocation.allocate`.  The engine demand is
the vacuum thrust ``T_net + A_e P_amb(h)`` (Eq. 1's back-pressure term, :mod:`gnc.interfaces`), or 0 (engine
off, no TVC authority: the fins alone) for a net demand under ``allocation.engine_off_below_floor`` of the deep-throttle
floor's net thrust ``T_vac_min - A_e P_amb(h)`` -- the plans' ``T ~ 0`` coasts, which the lit engine cannot fly.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from gnc.config import Environment, Vehicle
from gnc.control import allocation as al
from gnc.control.params import Control, GainTable
from gnc.control.terminal import (PHASE_BURN, PHASE_COAST, divert_time, off_pad_site, terminal_demand,
                                  terminal_params)
from gnc.interfaces import SensorData
from gnc.control.reference import (MODE_PLAN, MODE_THRUST, NRF, RF_Q, RF_R, RF_T, RF_TI, RF_V, RF_W, PlanTable,
                                   blended_direction, direction_angles, ref_sample)
from gnc.models.atmosphere import atmosphere_state
from gnc.models.dynamics import (P_AE, P_ATM, P_DJA_DM, P_DJN_DM, P_DXCG_DM, P_HSCALE, P_JA_DRY, P_JN_DRY,
                                 P_MDRY, P_P0, P_RHO0, P_SREF, P_XCG_DRY, P_XCP, pack_params)

__all__ = ["Controller", "control_law", "plan_demand", "hold_demand", "gain_lookup",
           "NDM", "DM_TI", "DM_DFB", "DM_WREF", "DM_MODE", "DM_BLEND",
           "NTL", "TEL_NAMES", "NCMD", "S_T", "S_M", "S_R", "S_V", "S_Q", "S_W", "S_VALID"]

# SensorData flat layout (gnc.interfaces.SensorData.LAYOUT)
S_T, S_M, S_R, S_V, S_Q, S_W, S_VALID = 0, 1, 2, 5, 8, 12, 15

# demand vector
DM_TI = 0        # wanted net thrust in I (N), 3
DM_DFB = 3       # fallback / plan x_B direction in I, 3
DM_WREF = 6      # reference angular velocity in I (rad/s), 3
DM_MODE = 9      # MODE_THRUST (0) | MODE_PLAN (1)
DM_BLEND = 10    # |T| below which the direction fades into DM_DFB (N)
DM_TBFF = 11     # wanted thrust in the reference body frame (N), 3: gimbal feedforward of the "plan" mode
NDM = 14

# control parameter vector
(CP_KR, CP_KV, CP_AMAX, CP_TRACK, CP_ILIM, CP_AERO_FF, CP_KROLL, CP_WERR, CP_COS_TILT, CP_TMIN, CP_TMAX,
 CP_FIN_X, CP_FIN_R, CP_FIN_S, CP_CAX, CP_TAN_TRACK, CP_DIR_RATE, CP_EREF, CP_SMIN, CP_TVMIN, CP_OFF_FRAC,
 NCP) = range(22)

# actuator-demand vector: [thrust_vac, gimbal_y, gimbal_z, fin1..fin4]
NCMD = 7

# telemetry vector of one tick
TEL_NAMES = ("theta", "psi", "theta_ref", "psi_ref", "err_pitch", "err_yaw", "T_ref_net", "T_cmd_net",
             "T_cmd_vac", "Mx_cmd", "My_cmd", "Mz_cmd", "Mx_ach", "My_ach", "Mz_ach", "sat_flags",
             "tvc_primary", "Q", "mach", "kp", "ki", "kd", "int_pitch", "int_yaw", "dx", "dy", "dz",
             "gy", "gz", "f1", "f2", "f3", "f4", "E_fin", "tilt")
NTL = len(TEL_NAMES)
(T_TH, T_PS, T_THR, T_PSR, T_EY, T_EZ, T_TREF, T_TCMD, T_TVAC, T_MC, _a1, _a2, T_MA, _b1, _b2, T_FLAGS,
 T_PRIM, T_Q, T_MACH, T_KP, T_KI, T_KD, T_IY, T_IZ, T_D, _c1, _c2, T_ALLOC, _d1, _d2, _d3, _d4, _d5,
 T_EFIN, T_TILT) = range(NTL)

# controller memory
MEM_IY, MEM_IZ, MEM_PREV, MEM_INIT, MEM_G, MEM_D = 0, 1, 2, 8, 9, 15
NMEM = 18


@njit(cache=True)
def _dcm(q):
    q1, q2, q3, q4 = q[0], q[1], q[2], q[3]
    return (1.0 - 2.0 * (q2 * q2 + q3 * q3), 2.0 * (q1 * q2 - q3 * q4), 2.0 * (q1 * q3 + q2 * q4),
            2.0 * (q1 * q2 + q3 * q4), 1.0 - 2.0 * (q1 * q1 + q3 * q3), 2.0 * (q2 * q3 - q1 * q4),
            2.0 * (q1 * q3 - q2 * q4), 2.0 * (q2 * q3 + q1 * q4), 1.0 - 2.0 * (q1 * q1 + q2 * q2))


@njit(cache=True)
def gain_lookup(h, h_pts, G, row):
    """PID gains at altitude ``h``: linear interpolation of the table rows, held beyond the ends."""
    n = h_pts.shape[0]
    if n == 1 or h <= h_pts[0]:
        for j in range(6):
            row[j] = G[0, j]
        return
    if h >= h_pts[n - 1]:
        for j in range(6):
            row[j] = G[n - 1, j]
        return
    i = 0
    while h_pts[i + 1] < h:
        i += 1
    w = (h - h_pts[i]) / (h_pts[i + 1] - h_pts[i])
    for j in range(6):
        row[j] = (1.0 - w) * G[i, j] + w * G[i + 1, j]


@njit(cache=True)
def plan_demand(sens, ref, cp, mode, blend, dm):
    """Stage A from a sampled plan ``ref`` (layout ``RF_*``): planned thrust + tracking correction."""
    m = sens[S_M]
    ax = 0.0
    ay = 0.0
    az = 0.0
    if cp[CP_TRACK] > 0.5:
        ax = cp[CP_KR] * (ref[RF_R] - sens[S_R]) + cp[CP_KV] * (ref[RF_V] - sens[S_V])
        ay = cp[CP_KR] * (ref[RF_R + 1] - sens[S_R + 1]) + cp[CP_KV] * (ref[RF_V + 1] - sens[S_V + 1])
        az = cp[CP_KR] * (ref[RF_R + 2] - sens[S_R + 2]) + cp[CP_KV] * (ref[RF_V + 2] - sens[S_V + 2])
        na = math.sqrt(ax * ax + ay * ay + az * az)
        if na > cp[CP_AMAX] and na > 0.0:
            s = cp[CP_AMAX] / na
            ax *= s
            ay *= s
            az *= s
    c = _dcm(ref[RF_Q:RF_Q + 4])
    tx = ref[RF_TI] + m * ax
    ty = ref[RF_TI + 1] + m * ay
    tz = ref[RF_TI + 2] + m * az
    if cp[CP_TRACK] > 0.5:
        # keep the corrected thrust within the tracking cone around the reference direction (the planned
        # thrust, faded into the plan's x_B at low thrust): the correction must not ask for a large AoA
        T0 = ref[RF_T]
        f = 1.0 if (blend <= 0.0 or T0 >= blend) else T0 / blend
        if mode != MODE_THRUST or T0 <= 0.0:
            f = 0.0
        rx = f * (ref[RF_TI] / T0 if T0 > 0.0 else 0.0) + (1.0 - f) * c[0]
        ry = f * (ref[RF_TI + 1] / T0 if T0 > 0.0 else 0.0) + (1.0 - f) * c[3]
        rz = f * (ref[RF_TI + 2] / T0 if T0 > 0.0 else 0.0) + (1.0 - f) * c[6]
        nr = math.sqrt(rx * rx + ry * ry + rz * rz)
        rx /= nr
        ry /= nr
        rz /= nr
        par = tx * rx + ty * ry + tz * rz
        if par < 1e-3 * cp[CP_TMAX]:
            par = 1e-3 * cp[CP_TMAX]
        wx = tx - (tx * rx + ty * ry + tz * rz) * rx
        wy = ty - (tx * rx + ty * ry + tz * rz) * ry
        wz = tz - (tx * rx + ty * ry + tz * rz) * rz
        nw = math.sqrt(wx * wx + wy * wy + wz * wz)
        lim = par * cp[CP_TAN_TRACK]
        if nw > lim:
            k = lim / nw
            wx *= k
            wy *= k
            wz *= k
        tx = par * rx + wx
        ty = par * ry + wy
        tz = par * rz + wz
    dm[DM_TI] = tx
    dm[DM_TI + 1] = ty
    dm[DM_TI + 2] = tz
    dm[DM_DFB] = c[0]
    dm[DM_DFB + 1] = c[3]
    dm[DM_DFB + 2] = c[6]
    w = ref[RF_W:RF_W + 3]
    for i in range(3):
        dm[DM_WREF + i] = c[3 * i] * w[0] + c[3 * i + 1] * w[1] + c[3 * i + 2] * w[2]
    for i in range(3):      # C_ref^T T_I: the thrust in the plan's body axes
        dm[DM_TBFF + i] = c[i] * dm[DM_TI] + c[3 + i] * dm[DM_TI + 1] + c[6 + i] * dm[DM_TI + 2]
    dm[DM_MODE] = mode
    dm[DM_BLEND] = blend


@njit(cache=True)
def hold_demand(T_net, dm):
    """Stage A of the entry / safe modes: body vertical (x_B = x_I), net thrust ``T_net`` along it."""
    dm[DM_TI] = T_net
    dm[DM_TI + 1] = 0.0
    dm[DM_TI + 2] = 0.0
    dm[DM_DFB] = 1.0
    dm[DM_DFB + 1] = 0.0
    dm[DM_DFB + 2] = 0.0
    for i in range(3):
        dm[DM_WREF + i] = 0.0
    dm[DM_TBFF] = T_net
    dm[DM_TBFF + 1] = 0.0
    dm[DM_TBFF + 2] = 0.0
    dm[DM_MODE] = MODE_PLAN
    dm[DM_BLEND] = 0.0


@njit(cache=True)
def control_law(sens, dm, p, cp, h_pts, G, mach_tab, cn_tab, lim, mem, dt, out, tel):
    """Stage B (module docstring).  ``out`` = ``[T_vac, gy, gz, d1..d4]``; ``tel`` = telemetry (``TEL_NAMES``)."""
    m = sens[S_M]
    h = sens[S_R]
    q = sens[S_Q:S_Q + 4]
    w = sens[S_W:S_W + 3]
    c00, c01, c02, c10, c11, c12, c20, c21, c22 = _dcm(q)
    # ---- mass properties (on-board model, linear in mass)
    mm = max(m, p[P_MDRY])
    dmass = mm - p[P_MDRY]
    x_cg = p[P_XCG_DRY] + dmass * p[P_DXCG_DM]
    JA = p[P_JA_DRY] + dmass * p[P_DJA_DM]
    JN = p[P_JN_DRY] + dmass * p[P_DJN_DM]
    # ---- atmosphere, body velocity, fin effectiveness
    rho, _drho, P, _dP, a_snd = atmosphere_state(int(p[P_ATM]), h, p[P_RHO0], p[P_P0], p[P_HSCALE])
    v0, v1, v2 = sens[S_V], sens[S_V + 1], sens[S_V + 2]
    speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    Q = 0.5 * rho * speed * speed
    vbx = c00 * v0 + c10 * v1 + c20 * v2
    vby = c01 * v0 + c11 * v1 + c21 * v2
    vbz = c02 * v0 + c12 * v1 + c22 * v2
    flow = -vbx / speed if speed > 1.0 else 0.0
    mach = speed / a_snd
    E, Er = al.fin_effectiveness(Q, mach, flow, cp[CP_FIN_X] - x_cg, cp[CP_FIN_R], cp[CP_FIN_S], mach_tab, cn_tab)
    # ---- reference direction of x_B and thrust magnitude
    tx, ty, tz = dm[DM_TI], dm[DM_TI + 1], dm[DM_TI + 2]
    Tn = math.sqrt(tx * tx + ty * ty + tz * tz)
    T_net = Tn
    if T_net < cp[CP_TMIN]:
        T_net = cp[CP_TMIN]
    if T_net > cp[CP_TMAX]:
        T_net = cp[CP_TMAX]
    # engine off for demands well under the lit engine's deep-throttle floor (net of back pressure): the
    # plant would raise them to the floor and brake the vehicle off its plan
    engine_off = cp[CP_OFF_FRAC] > 0.0 and Tn < cp[CP_OFF_FRAC] * (cp[CP_TVMIN] - p[P_AE] * P)
    if engine_off:
        T_net = 0.0
    # current pitch/yaw angular-acceleration authority (rad/s^2): TVC at this thrust + fins at this Q
    fin_room = lim[al.AL_FLIM] - lim[al.AL_ROLL_SHARE] if lim[al.AL_FINS_ON] > 0.5 else 0.0
    tvc_auth = x_cg * T_net * math.sin(lim[al.AL_GLIM]) if lim[al.AL_TVC_ON] > 0.5 else 0.0
    a_max = (tvc_auth + abs(E) * fin_room) / JN

    fx, fy, fz = dm[DM_DFB], dm[DM_DFB + 1], dm[DM_DFB + 2]
    dx, dy, dz = blended_direction(dm[DM_MODE] == MODE_THRUST, tx, ty, tz, Tn, dm[DM_BLEND], fx, fy, fz,
                                   1.0, 0.0, 0.0)
    ct = cp[CP_COS_TILT]
    if dx < ct:                      # Eq. 7: keep the reference inside the tilt cone
        nh = math.sqrt(dy * dy + dz * dz)
        st = math.sqrt(max(0.0, 1.0 - ct * ct))
        if nh < 1e-12:
            dx, dy, dz = 1.0, 0.0, 0.0
        else:
            dx, dy, dz = ct, st * dy / nh, st * dz / nh
    # reference prefilter: the x_B reference turns at most min(dir_rate, a_max / 2) * dt per tick (no steps
    # into the PID, no slews the actuators cannot follow)
    if mem[MEM_INIT] > 0.5:
        px, py, pz = mem[MEM_D], mem[MEM_D + 1], mem[MEM_D + 2]
        cdot = px * dx + py * dy + pz * dz
        if cdot > 1.0:
            cdot = 1.0
        elif cdot < -1.0:
            cdot = -1.0
        step = math.acos(cdot)
        # at most dir_rate, and no faster than half the current authority can start and stop in ~1 s
        smax = min(cp[CP_DIR_RATE], 0.5 * a_max) * dt
        if step > smax:
            # rotate p towards d by smax in their common plane
            ox = dx - cdot * px
            oy = dy - cdot * py
            oz = dz - cdot * pz
            no = math.sqrt(ox * ox + oy * oy + oz * oz)
            if no < 1e-12:          # opposite: any perpendicular (towards vertical) will do
                ox, oy, oz = 1.0 - px * px, -px * py, -px * pz
                no = math.sqrt(ox * ox + oy * oy + oz * oz)
                if no < 1e-12:
                    ox, oy, oz, no = 0.0, 1.0, 0.0, 1.0
            cs = math.cos(smax)
            sn = math.sin(smax)
            dx = cs * px + sn * ox / no
            dy = cs * py + sn * oy / no
            dz = cs * pz + sn * oz / no
    mem[MEM_D] = dx
    mem[MEM_D + 1] = dy
    mem[MEM_D + 2] = dz
    # ---- attitude error (body axes)
    bx, by, bz = c00, c10, c20                      # x_B in I
    ex = by * dz - bz * dy
    ey = bz * dx - bx * dz
    ez = bx * dy - by * dx
    s = math.sqrt(ex * ex + ey * ey + ez * ez)
    cth = bx * dx + by * dy + bz * dz
    ang = math.atan2(s, cth)
    if s > 1e-12:
        k = ang / s
        ex *= k
        ey *= k
        ez *= k
    else:
        ex = ey = ez = 0.0
    # e_B = C^T e_I (columns of C are body axes in I)
    e_pitch = c01 * ex + c11 * ey + c21 * ez
    e_yaw = c02 * ex + c12 * ey + c22 * ez
    # ---- reference rate in body axes, clipped rate errors
    wr = dm[DM_WREF:DM_WREF + 3]
    wry = c01 * wr[0] + c11 * wr[1] + c21 * wr[2]
    wrz = c02 * wr[0] + c12 * wr[1] + c22 * wr[2]
    wl = cp[CP_WERR]
    rey = min(wl, max(-wl, wry - w[1]))
    rez = min(wl, max(-wl, wrz - w[2]))
    # ---- gains (altitude schedule), scaled in bandwidth when the current authority is short of the design's
    gains = tel[T_KP:T_KP + 3]
    g = mem[MEM_G:MEM_G + 6]
    gain_lookup(h, h_pts, G, g)
    kp_max = max(g[0], g[3])
    sc = 1.0
    if kp_max * cp[CP_EREF] > a_max:
        sc = math.sqrt(a_max / (kp_max * cp[CP_EREF])) if a_max > 0.0 else 0.0
        if sc < cp[CP_SMIN]:
            sc = cp[CP_SMIN]
    for j in (0, 3):
        g[j] *= sc * sc
        g[j + 1] *= sc * sc * sc
        g[j + 2] *= sc
    # ---- PID (angular-acceleration form)
    a_y = g[0] * e_pitch + g[1] * mem[MEM_IY] + g[2] * rey
    a_z = g[3] * e_yaw + g[4] * mem[MEM_IZ] + g[5] * rez
    Mc = tel[T_MC:T_MC + 3]
    Mc[0] = -cp[CP_KROLL] * JA * w[0]
    Mc[1] = JN * a_y
    Mc[2] = JN * a_z
    # ---- aero feedforward (Eq. 15 spherical model)
    kq = -0.5 * rho * speed * p[P_SREF] * cp[CP_CAX]
    arm = p[P_XCP] - x_cg
    if dm[DM_MODE] == MODE_THRUST:
        if cp[CP_AERO_FF] > 0.5:
            Mc[1] -= -arm * kq * vbz
            Mc[2] -= arm * kq * vby
    else:
        # plan attitude: the plan's own gimbal (thrust in the reference body axes) as a moment feedforward
        Mc[1] += x_cg * dm[DM_TBFF + 2]
        Mc[2] -= x_cg * dm[DM_TBFF + 1]
    # ---- allocation
    alloc = tel[T_ALLOC:T_ALLOC + 6]
    Ma = tel[T_MA:T_MA + 3]
    ip = vbz / speed if flow > 0.5 else 0.0       # flow incidence of the pitch / yaw fin pairs (engine-first)
    iy = -vby / speed if flow > 0.5 else 0.0
    flags, prim = al.allocate(Mc, T_net, x_cg, E, Er, ip, iy, mem[MEM_PREV:MEM_PREV + 6], dt, lim, alloc, Ma)
    # ---- anti-windup integrators
    if not ((flags & al.SAT_UNMET_PITCH) and e_pitch * a_y > 0.0):
        mem[MEM_IY] += e_pitch * dt
    if not ((flags & al.SAT_UNMET_YAW) and e_yaw * a_z > 0.0):
        mem[MEM_IZ] += e_yaw * dt
    il = cp[CP_ILIM]
    mem[MEM_IY] = min(il, max(-il, mem[MEM_IY]))
    mem[MEM_IZ] = min(il, max(-il, mem[MEM_IZ]))
    for i in range(6):
        mem[MEM_PREV + i] = alloc[i]
    mem[MEM_INIT] = 1.0
    # ---- outputs
    out[0] = 0.0 if engine_off else T_net + p[P_AE] * P
    for i in range(6):
        out[1 + i] = alloc[i]
    tel[T_TH] = math.atan2(-bz, bx)
    tel[T_PS] = math.asin(min(1.0, max(-1.0, by)))
    tel[T_THR] = math.atan2(-dz, dx)
    tel[T_PSR] = math.asin(min(1.0, max(-1.0, dy)))
    tel[T_EY] = e_pitch
    tel[T_EZ] = e_yaw
    tel[T_TREF] = Tn
    tel[T_TCMD] = T_net
    tel[T_TVAC] = out[0]
    tel[T_FLAGS] = flags
    tel[T_PRIM] = prim
    tel[T_Q] = Q
    tel[T_MACH] = mach
    gains[0] = g[0]
    gains[1] = g[1]
    gains[2] = g[2]
    tel[T_IY] = mem[MEM_IY]
    tel[T_IZ] = mem[MEM_IZ]
    tel[T_D] = dx
    tel[T_D + 1] = dy
    tel[T_D + 2] = dz
    tel[T_EFIN] = E
    tel[T_TILT] = math.acos(min(1.0, max(-1.0, bx)))


class Controller:
    """The on-board controller of one vehicle: parameters packed once, preallocated work arrays.

    ``tick_plan(sens, table)`` / ``tick_demand(sens)`` (after filling :attr:`demand`) run one control tick and
    return the preallocated actuator-demand vector ``[T_vac, gimbal_y, gimbal_z, fin1..fin4]``; :attr:`tel`
    holds the tick's telemetry (``TEL_NAMES``) and :attr:`ref` the sampled plan (``RF_*``).  ``sens`` is the
    flat :class:`gnc.interfaces.SensorData` array.  ``fins`` / ``tvc`` switch an actuator group on or off (the
    terminal phase flies TVC only).
    """

    def __init__(self, vehicle: Vehicle, env: Environment, control: Control, gains: GainTable, dt_s: float):
        if not (dt_s > 0 and math.isfinite(dt_s)):
            raise ValueError(f"control period must be a positive number of seconds, got {dt_s!r}")
        self.vehicle, self.env, self.control, self.gains = vehicle, env, control, gains
        self.dt_s = float(dt_s)
        self.p = pack_params(vehicle, env)
        c = control
        cp = np.zeros(NCP)
        cp[CP_KR], cp[CP_KV], cp[CP_AMAX] = c.tracking.k_r_per_s2, c.tracking.k_v_per_s, c.tracking.accel_max_m_s2
        cp[CP_TRACK] = 1.0 if c.tracking.enabled else 0.0
        cp[CP_ILIM] = c.pid.integrator_limit_rad_s
        cp[CP_AERO_FF] = 1.0 if c.pid.aero_feedforward else 0.0
        cp[CP_KROLL] = c.pid.roll_damper_per_s
        cp[CP_WERR] = c.pid.rate_error_limit_rad_s
        cp[CP_COS_TILT] = math.cos(math.radians(c.pid.tilt_max_deg))
        cp[CP_TMIN] = vehicle.engine.thrust_min_n
        cp[CP_TMAX] = vehicle.engine.thrust_max_n
        cp[CP_TVMIN] = vehicle.engine.thrust_vac_min_n
        cp[CP_OFF_FRAC] = c.allocation.engine_off_below_floor
        cp[CP_FIN_X], cp[CP_FIN_R], cp[CP_FIN_S] = c.fins.station_m, c.fins.radial_arm_m, c.fins.area_m2
        cp[CP_CAX] = vehicle.aero.c_ax
        cp[CP_TAN_TRACK] = math.tan(math.radians(c.tracking.max_angle_deg))
        cp[CP_DIR_RATE] = math.radians(c.pid.reference_rate_max_deg_s)
        cp[CP_EREF] = c.design.authority_error_rad
        cp[CP_SMIN] = c.pid.bandwidth_scale_min
        self.cp = cp
        self.h_pts, self.G = gains.as_arrays()
        self.mach_tab = np.asarray(c.fins.mach, dtype=float)
        self.cn_tab = np.asarray(c.fins.cn_alpha_per_rad, dtype=float)
        a = c.allocation
        lim = np.zeros(al.NAL)
        lim[al.AL_GLIM] = math.radians(a.gimbal_limit_deg)
        lim[al.AL_GRATE] = math.radians(a.gimbal_rate_limit_deg_s)
        lim[al.AL_FLIM] = math.radians(a.fin_limit_deg)
        lim[al.AL_FRATE] = math.radians(a.fin_rate_limit_deg_s)
        lim[al.AL_ROLL_SHARE] = math.radians(a.roll_fin_share_deg)
        lim[al.AL_THRESHOLD] = a.tvc_thrust_threshold_n
        lim[al.AL_TOL] = a.moment_tolerance
        lim[al.AL_TVC_ON] = 1.0
        lim[al.AL_FINS_ON] = 1.0
        lim[al.AL_STALL] = c.fins.stall_incidence_rad
        self.lim = lim
        self.mode = MODE_THRUST if c.reference.attitude == "thrust" else MODE_PLAN
        self.blend_n = c.reference.thrust_blend_n
        self.mem = np.zeros(NMEM)
        self.ref = np.zeros(NRF)
        self.demand = np.zeros(NDM)
        self.out = np.zeros(NCMD)
        self.tel = np.zeros(NTL)
        self.tp = terminal_params(c.terminal, vehicle, env)
        self.terminal_phase, self.t_go_s, self.terminal_ignited, self.hover_s = -1, 0.0, False, 0.0
        # the terminal phase flies the state relative to its landing site (the pad, or an off-pad site)
        self._site_sens = np.zeros(SensorData.SIZE)
        self.site_yz_m = np.zeros(2)
        self.off_pad, self.off_pad_reason, self._unreach_s = False, "", 0.0

    # actuator groups
    @property
    def fins(self) -> bool:
        return self.lim[al.AL_FINS_ON] > 0.5

    @fins.setter
    def fins(self, on: bool) -> None:
        self.lim[al.AL_FINS_ON] = 1.0 if on else 0.0

    @property
    def tvc(self) -> bool:
        return self.lim[al.AL_TVC_ON] > 0.5

    @tvc.setter
    def tvc(self, on: bool) -> None:
        self.lim[al.AL_TVC_ON] = 1.0 if on else 0.0

    def reset(self) -> None:
        """Zero the integrators, the remembered actuator positions and the terminal-phase state."""
        self.mem[:] = 0.0
        self.terminal_phase, self.t_go_s, self.terminal_ignited, self.hover_s = -1, 0.0, False, 0.0
        self.site_yz_m[:] = 0.0
        self.off_pad, self.off_pad_reason, self._unreach_s = False, "", 0.0
        self.fins = True
        self.tvc = True

    def warm_up(self) -> None:
        """Run every kernel once on a dummy state (JIT load / compile off the flight loop), then reset."""
        s = np.zeros(SensorData.SIZE)
        s[S_M] = self.vehicle.mass.wet_mass_kg
        s[S_R] = 1000.0
        s[S_V] = -100.0
        s[S_Q + 3] = 1.0
        s[S_VALID] = 1.0
        self.tick_plan(s, PlanTable(2))
        self.tick_terminal(s)
        self.tick_hold(s, 1.0e5)
        self.tick_vector(s, np.array([1.0e5, 0.0, 0.0]))
        self.terminal_entry(s)
        self.reset()

    def reset_integrators(self) -> None:
        self.mem[MEM_IY] = 0.0
        self.mem[MEM_IZ] = 0.0

    def set_actuator_state(self, gimbal_y: float, gimbal_z: float, fins) -> None:
        """Seed the rate-limit windows with the actuators' current positions."""
        self.mem[MEM_PREV] = gimbal_y
        self.mem[MEM_PREV + 1] = gimbal_z
        self.mem[MEM_PREV + 2:MEM_PREV + 6] = fins

    def tick_plan(self, sens: np.ndarray, table: PlanTable) -> np.ndarray:
        """One tick following the stored plan at the sensor time ``sens[0]``."""
        ref_sample(sens[S_T], table.t_s, table.X, table.U, table.n, self.blend_n, self.mode, self.ref)
        plan_demand(sens, self.ref, self.cp, self.mode, self.blend_n, self.demand)
        return self.tick_demand(sens)

    def tick_terminal(self, sens: np.ndarray) -> np.ndarray:
        """One tick of the terminal phase (:mod:`gnc.control.terminal`): coast (fins on), then the burn and
        the final descent with the fins per ``terminal.fins_enabled`` (paper: TVC only)."""
        hover_ok = self.hover_s < self.control.terminal.hover_max_s
        rel = self._site_sens
        rel[:] = sens
        rel[S_R + 1] -= self.site_yz_m[0]
        rel[S_R + 2] -= self.site_yz_m[1]
        phase, self.t_go_s, self.terminal_ignited, hovering = terminal_demand(rel, self.tp, self.terminal_ignited,
                                                                              hover_ok, self.demand)
        if hovering:
            self.hover_s += self.dt_s
        if phase == PHASE_BURN and not self.off_pad:
            self._check_pad_reach(rel)
        self.terminal_phase = phase
        self.fins = True if phase == PHASE_COAST else self.control.terminal.fins_enabled
        return self.tick_demand(sens)

    def tick_vector(self, sens: np.ndarray, T_I) -> np.ndarray:
        """One tick pointing ``x_B`` along the net-thrust vector ``T_I`` (N, inertial): the safe-mode law."""
        d = self.demand
        d[DM_TI:DM_TI + 3] = T_I
        d[DM_DFB:DM_DFB + 3] = (1.0, 0.0, 0.0)
        d[DM_WREF:DM_WREF + 3] = 0.0
        d[DM_TBFF:DM_TBFF + 3] = 0.0
        d[DM_MODE] = MODE_THRUST
        d[DM_BLEND] = 0.0
        return self.tick_demand(sens)

    def _check_pad_reach(self, rel: np.ndarray) -> None:
        """Off-pad landing (:mod:`gnc.control.terminal`): while the burn has at least ``t_go_min_s`` to go, if
        the fastest divert (:func:`divert_time`) cannot stop within ``off_pad_miss_m`` of the pad before
        touchdown for ``off_pad_confirm_s``, retarget the reachable point ahead and record why."""
        t = self.control.terminal
        if t.off_pad_miss_m <= 0.0 or self.t_go_s < t.t_go_min_s:
            self._unreach_s = 0.0
            return
        a = t.lateral_accel_max_m_s2
        ry, rz, vy, vz = rel[S_R + 1], rel[S_R + 2], rel[S_V + 1], rel[S_V + 2]
        need = divert_time(ry, rz, vy, vz, a, t.off_pad_miss_m)
        self._unreach_s = self._unreach_s + self.dt_s if need > self.t_go_s else 0.0
        if self._unreach_s + 1e-9 < t.off_pad_confirm_s:
            return
        sy, sz = off_pad_site(ry, rz, vy, vz, a)
        self.site_yz_m[0] += sy
        self.site_yz_m[1] += sz
        self.off_pad = True
        self.off_pad_reason = (
            f"pad out of reach: {math.hypot(ry, rz):.0f} m off at {rel[S_R]:.0f} m altitude, the divert needs "
            f"{need:.1f} s of the {self.t_go_s:.1f} s left; off-pad landing "
            f"{math.hypot(self.site_yz_m[0], self.site_yz_m[1]):.0f} m from the pad")

    def terminal_entry(self, sens: np.ndarray) -> bool:
        """Whether the terminal phase should start now (below ``altitude_m`` once within ``lateral_max_m`` of
        the pad, at the latest at ``altitude_min_m``)."""
        t = self.control.terminal
        h = sens[S_R]
        if not t.enabled or h > t.altitude_m:
            return False
        return h <= t.altitude_min_m or math.hypot(sens[S_R + 1], sens[S_R + 2]) <= t.lateral_max_m

    def tick_hold(self, sens: np.ndarray, T_net: float) -> np.ndarray:
        """One tick holding the body vertical with net thrust ``T_net`` (entry / safe modes)."""
        hold_demand(T_net, self.demand)
        return self.tick_demand(sens)

    def tick_demand(self, sens: np.ndarray) -> np.ndarray:
        """One tick for the demand already written into :attr:`demand` (stage B)."""
        control_law(sens, self.demand, self.p, self.cp, self.h_pts, self.G, self.mach_tab, self.cn_tab, self.lim,
                    self.mem, self.dt_s, self.out, self.tel)
        return self.out

    def telemetry(self) -> dict:
        return {n: float(v) for n, v in zip(TEL_NAMES, self.tel)}
