"""The stages of the control law (stage B of the control tick, :func:`gnc.control.controller.control_law`),
each an allocation-free numba kernel: mass properties, thrust magnitude, authority, reference direction (tilt
cone, prefilter), attitude error, gain schedule, aero feedforward, anti-windup integrators.
"""
from __future__ import annotations

import math

from numba import njit

from gnc.control import allocation as al
from gnc.control.layout import (CP_AERO_FF, CP_CAX, CP_EREF, CP_SMIN, CP_TMAX, CP_TMIN, CP_TVMIN,
                                DM_LIT, DM_MODE, DM_TBFF, DM_TI, MEM_D, MEM_INIT, MEM_IY, MEM_IZ, MODE_THRUST)
from gnc.models.dynamics import P_DJA_DM, P_DJN_DM, P_DXCG_DM, P_JA_DRY, P_JN_DRY, P_MDRY, P_SREF, P_XCG_DRY, P_XCP

__all__ = ["gain_lookup", "mass_properties", "thrust_magnitude", "pitch_yaw_authority", "tilt_cone",
           "prefilter_direction", "attitude_error", "scheduled_gains", "aero_moment_feedforward",
           "update_integrators", "clipped_rate_error"]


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
def mass_properties(m, p):
    """``(x_cg, J_A, J_N)`` of the on-board model at mass ``m`` (linear between dry and wet, Eq. 1)."""
    dmass = max(m, p[P_MDRY]) - p[P_MDRY]
    return (p[P_XCG_DRY] + dmass * p[P_DXCG_DM], p[P_JA_DRY] + dmass * p[P_DJA_DM],
            p[P_JN_DRY] + dmass * p[P_DJN_DM])


@njit(cache=True)
def thrust_magnitude(dm, cp, P_amb, A_e):
    """``(|T_I| demanded, T_net flown, engine_off)``: off (``dm[DM_LIT] = 0``, the engine switch's decision,
    :mod:`gnc.control.engine_switch`) flies 0; lit flies the demand clipped to the engine's range and raised to
    the deep-throttle floor's net thrust ``T_vac,min - A_e P`` (what the lit engine delivers anyway: the
    allocation then knows the TVC authority it has)."""
    tx, ty, tz = dm[DM_TI], dm[DM_TI + 1], dm[DM_TI + 2]
    Tn = math.sqrt(tx * tx + ty * ty + tz * tz)
    engine_off = dm[DM_LIT] < 0.5
    if engine_off:
        return Tn, 0.0, True
    T_net = min(max(Tn, cp[CP_TMIN], cp[CP_TVMIN] - A_e * P_amb), cp[CP_TMAX])
    return Tn, T_net, False


@njit(cache=True)
def pitch_yaw_authority(x_cg, T_net, JN, E, lim):
    """Pitch/yaw angular-acceleration authority (rad/s^2): TVC at this thrust + the fins at this Q."""
    fin_room = lim[al.AL_FLIM] - lim[al.AL_ROLL_SHARE] if lim[al.AL_FINS_ON] > 0.5 else 0.0
    tvc_auth = x_cg * T_net * math.sin(lim[al.AL_GLIM]) if lim[al.AL_TVC_ON] > 0.5 else 0.0
    return (tvc_auth + abs(E) * fin_room) / JN


@njit(cache=True)
def tilt_cone(dx, dy, dz, cos_tilt):
    """The direction ``d`` kept inside the tilt cone of Eq. 7 (``d_x >= cos(theta_max)``)."""
    if dx >= cos_tilt:
        return dx, dy, dz
    nh = math.sqrt(dy * dy + dz * dz)
    if nh < 1e-12:
        return 1.0, 0.0, 0.0
    st = math.sqrt(max(0.0, 1.0 - cos_tilt * cos_tilt))
    return cos_tilt, st * dy / nh, st * dz / nh


@njit(cache=True)
def prefilter_direction(dx, dy, dz, mem, smax):
    """Reference prefilter: the ``x_B`` reference turns from the previous one (``mem[MEM_D]``) towards ``d`` by
    at most ``smax`` rad this tick (no steps into the PID, no slews the actuators cannot follow); the result is
    remembered."""
    if mem[MEM_INIT] > 0.5:
        px, py, pz = mem[MEM_D], mem[MEM_D + 1], mem[MEM_D + 2]
        cdot = min(1.0, max(-1.0, px * dx + py * dy + pz * dz))
        if math.acos(cdot) > smax:
            # rotate p towards d by smax in their common plane
            ox, oy, oz = dx - cdot * px, dy - cdot * py, dz - cdot * pz
            no = math.sqrt(ox * ox + oy * oy + oz * oz)
            if no < 1e-12:          # opposite: any perpendicular (towards vertical) will do
                ox, oy, oz = 1.0 - px * px, -px * py, -px * pz
                no = math.sqrt(ox * ox + oy * oy + oz * oz)
                if no < 1e-12:
                    ox, oy, oz, no = 0.0, 1.0, 0.0, 1.0
            cs, sn = math.cos(smax), math.sin(smax)
            dx, dy, dz = cs * px + sn * ox / no, cs * py + sn * oy / no, cs * pz + sn * oz / no
    mem[MEM_D], mem[MEM_D + 1], mem[MEM_D + 2] = dx, dy, dz
    return dx, dy, dz


@njit(cache=True)
def attitude_error(c, dx, dy, dz):
    """``(e_pitch, e_yaw)``: the ``y_B``, ``z_B`` components of ``e_B = C_BI (x_B x d) angle / |x_B x d|``
    (``c``: the DCM elements of :func:`gnc.frames.dcm_IB_elements`; valid at any roll angle)."""
    bx, by, bz = c[0], c[3], c[6]                      # x_B in I
    ex, ey, ez = by * dz - bz * dy, bz * dx - bx * dz, bx * dy - by * dx
    s = math.sqrt(ex * ex + ey * ey + ez * ez)
    if s > 1e-12:
        k = math.atan2(s, bx * dx + by * dy + bz * dz) / s
        ex, ey, ez = ex * k, ey * k, ez * k
    else:
        ex = ey = ez = 0.0
    # e_B = C^T e_I (columns of C are body axes in I)
    return c[1] * ex + c[4] * ey + c[7] * ez, c[2] * ex + c[5] * ey + c[8] * ez


@njit(cache=True)
def clipped_rate_error(w_ref, w, limit):
    """The D term's rate error ``w_ref - w`` (rad/s) clipped at ``+-max(limit, |w|)``: the clip bounds the kick
    of a reference rate, never the damping of the body's own rate.  Clipped at ``limit`` alone, the damping of
    a body turning faster than it stops growing while the P term of a large error does not: the saturated loop
    swings past its reference further each time (envelope point 37 lost control so, at 60 deg/s;
    tests/unit/gnc/control/test_control_pid.py)."""
    lim = max(limit, abs(w))
    return min(lim, max(-lim, w_ref - w))


@njit(cache=True)
def scheduled_gains(h, h_pts, G, a_max, cp, g):
    """PID gains at altitude ``h`` into ``g`` (pitch kp, ki, kd, yaw kp, ki, kd), scaled in frequency
    (``Kp s^2, Ki s^3, Kd s``) when the authority ``a_max`` is short of ``Kp * authority_error_rad``."""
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


@njit(cache=True)
def aero_moment_feedforward(Mc, dm, cp, p, x_cg, rho, speed, vby, vbz):
    """Subtract the on-board spherical aero moment (Eq. 15) from ``Mc`` in ``"thrust"`` mode; in ``"plan"``
    mode add the plan's own gimbal (its thrust in the reference body axes) as a moment feedforward."""
    if dm[DM_MODE] == MODE_THRUST:
        if cp[CP_AERO_FF] > 0.5:
            kq = -0.5 * rho * speed * p[P_SREF] * cp[CP_CAX]
            arm = p[P_XCP] - x_cg
            Mc[1] -= -arm * kq * vbz
            Mc[2] -= arm * kq * vby
    else:
        Mc[1] += x_cg * dm[DM_TBFF + 2]
        Mc[2] -= x_cg * dm[DM_TBFF + 1]


@njit(cache=True)
def update_integrators(mem, flags, e_pitch, e_yaw, a_y, a_z, dt, ilim):
    """Anti-windup integrators: an axis stops integrating while the allocator reports it unmet and the error
    pushes further; both are clamped to ``+-ilim``."""
    if not ((flags & al.SAT_UNMET_PITCH) and e_pitch * a_y > 0.0):
        mem[MEM_IY] += e_pitch * dt
    if not ((flags & al.SAT_UNMET_YAW) and e_yaw * a_z > 0.0):
        mem[MEM_IZ] += e_yaw * dt
    mem[MEM_IY] = min(ilim, max(-ilim, mem[MEM_IY]))
    mem[MEM_IZ] = min(ilim, max(-ilim, mem[MEM_IZ]))
