"""The fixed-step RK4 fine-step loop: one numba kernel over preallocated arrays.

:func:`propagate` advances the truth state ``n_steps`` fine steps of ``dt``:

1. the actuators advance from ``act`` to ``act_new`` (:func:`ground_sim.plant.actuators.actuator_step`),
2. the Dryden filters advance one step (held turbulence velocity, :mod:`ground_sim.plant.wind`),
3. one classical RK4 step of Eq. 1; every stage evaluates the environment at its own state and time
   (atmosphere, steady wind, gusts) and sees the actuator positions interpolated linearly between ``act`` and
   ``act_new``; the quaternion is renormalised after the step,
4. event checks on the new state, in this order: non-finite state (the step is rejected and the last finite
   state kept), touchdown (``r_x <= 0``) and propellant exhausted (``m <= m_dry`` with the engine demanded),
   both located inside the step (a partial RK4 step to the crossing, its length found by Newton iteration
   from the linearly interpolated guess), then
   loss of control (tilt or ``|omega|`` beyond the limits, if enabled).

Metrics (max ``Q``, max ``Q alpha``, ...) are updated from the first RK4 stage of every step, i.e. at the
state at the start of the step.  Nothing is allocated inside the loop.
"""
from __future__ import annotations

import math

from numba import njit

from ground_sim.plant import layout as L
from ground_sim.plant.actuators import actuator_step
from ground_sim.plant.atmosphere import ambient
from ground_sim.plant.body_aero import body_aero_B
from ground_sim.plant.engine import engine_forces_B
from ground_sim.plant.fins import fin_forces_B
from ground_sim.plant.rigid_body import (gravity_x, mass_props, omega_deriv, quat_deriv, rot_b2i, rot_i2b,
                                         tilt_cos)
from ground_sim.plant.wind import dryden_update, gust_wind_I, steady_wind_I

__all__ = ["rhs", "propagate", "EV_NONE", "EV_TOUCHDOWN", "EV_PROPELLANT", "EV_TILT", "EV_RATE", "EV_TIME",
           "EV_NONFINITE"]

EV_NONE, EV_TOUCHDOWN, EV_PROPELLANT, EV_TILT, EV_RATE, EV_TIME, EV_NONFINITE = 0, 1, 2, 3, 4, 5, 6


@njit(cache=True)
def rhs(x, act0, act1, c, t, turb, p, t_alpha, t_mach, t_cd, t_cl, t_xcp, fin_mach, fin_cna,
        w_alt, w_y, w_z, gusts, dx):
    """Eq. 1 right-hand side into ``dx``; returns ``(Q, alpha, mach, T_net, mdot, a_sensed, w_I x, y, z)``.

    Actuator positions are ``act0 + c (act1 - act0)``; ``t`` is the time of this stage.
    """
    m = x[L.X_M]
    h = x[L.X_R]
    vx, vy, vz = x[L.X_V], x[L.X_V + 1], x[L.X_V + 2]
    q1, q2, q3, q4 = x[L.X_Q], x[L.X_Q + 1], x[L.X_Q + 2], x[L.X_Q + 3]
    wx, wy, wz = x[L.X_W], x[L.X_W + 1], x[L.X_W + 2]

    b_y = act0[L.A_BY] + c * (act1[L.A_BY] - act0[L.A_BY])
    b_z = act0[L.A_BZ] + c * (act1[L.A_BZ] - act0[L.A_BZ])
    f0 = act0[L.A_FIN] + c * (act1[L.A_FIN] - act0[L.A_FIN])
    f1 = act0[L.A_FIN + 1] + c * (act1[L.A_FIN + 1] - act0[L.A_FIN + 1])
    f2 = act0[L.A_FIN + 2] + c * (act1[L.A_FIN + 2] - act0[L.A_FIN + 2])
    f3 = act0[L.A_FIN + 3] + c * (act1[L.A_FIN + 3] - act0[L.A_FIN + 3])
    t_vac = act0[L.A_TVAC] + c * (act1[L.A_TVAC] - act0[L.A_TVAC])

    x_cg, ja, jn = mass_props(m, p)
    rho, p_amb, a_snd = ambient(h, p)

    # wind in I (where the air moves to)
    w_ix = w_iy = w_iz = 0.0
    if p[L.P_W_STEADY] != 0.0:
        sx, sy, sz = steady_wind_I(h, w_alt, w_y, w_z)
        w_ix += sx
        w_iy += sy
        w_iz += sz
    if p[L.P_W_GUSTS] != 0.0:
        gx, gy, gz = gust_wind_I(t, gusts)
        w_ix += gx
        w_iy += gy
        w_iz += gz
    if p[L.P_W_DRYDEN] != 0.0:
        w_ix += turb[L.D_OUT_I]
        w_iy += turb[L.D_OUT_I + 1]
        w_iz += turb[L.D_OUT_I + 2]

    # air-relative velocity of the CG, Eq. 2
    va_bx, va_by, va_bz = rot_i2b(q1, q2, q3, q4, vx - w_ix, vy - w_iy, vz - w_iz)
    v2 = va_bx * va_bx + va_by * va_by + va_bz * va_bz
    v_air = math.sqrt(v2)
    q_dyn = 0.5 * rho * v2
    mach = v_air / a_snd if a_snd > 0.0 else 0.0
    alpha = math.atan2(math.sqrt(va_by * va_by + va_bz * va_bz), va_bx)

    fax, fay, faz, max_, may, maz = body_aero_B(va_bx, va_by, va_bz, rho, mach, x_cg, p,
                                                t_alpha, t_mach, t_cd, t_cl, t_xcp)
    ffx, ffy, ffz, mfx, mfy, mfz = fin_forces_B(va_bx, va_by, va_bz, wx, wy, wz, rho, mach, x_cg,
                                                f0, f1, f2, f3, p, fin_mach, fin_cna)
    fex, fey, fez, mex, mey, mez, mdot, t_net = engine_forces_B(t_vac, b_y, b_z, p_amb, x_cg, p)

    f_bx, f_by, f_bz = fax + ffx + fex, fay + ffy + fey, faz + ffz + fez
    m_bx, m_by, m_bz = max_ + mfx + mex, may + mfy + mey, maz + mfz + mez
    f_ix, f_iy, f_iz = rot_b2i(q1, q2, q3, q4, f_bx, f_by, f_bz)

    dx[L.X_M] = mdot
    dx[L.X_R] = vx
    dx[L.X_R + 1] = vy
    dx[L.X_R + 2] = vz
    dx[L.X_V] = f_ix / m + gravity_x(h, p)
    dx[L.X_V + 1] = f_iy / m
    dx[L.X_V + 2] = f_iz / m
    d1, d2, d3, d4 = quat_deriv(q1, q2, q3, q4, wx, wy, wz)
    dx[L.X_Q] = d1
    dx[L.X_Q + 1] = d2
    dx[L.X_Q + 2] = d3
    dx[L.X_Q + 3] = d4
    o1, o2, o3 = omega_deriv(ja, jn, wx, wy, wz, m_bx, m_by, m_bz)
    dx[L.X_W] = o1
    dx[L.X_W + 1] = o2
    dx[L.X_W + 2] = o3
    a_sensed = math.sqrt(f_bx * f_bx + f_by * f_by + f_bz * f_bz) / m
    return q_dyn, alpha, mach, t_net, mdot, a_sensed, w_ix, w_iy, w_iz


@njit(cache=True)
def _all_finite(v):
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    return True


@njit(cache=True)
def _rk4(x, k1, act, act_new, frac, t, dt, turb, p, t_alpha, t_mach, t_cd, t_cl, t_xcp, fin_mach, fin_cna,
         w_alt, w_y, w_z, gusts, k2, k3, k4, xs, out):
    """RK4 step of length ``frac * dt`` from ``x`` (``k1`` = f(x) given) into ``out``; q renormalised.

    The actuators move along the same straight line as in a full step (``c = frac * stage fraction``).
    """
    h = frac * dt
    for j in range(L.NX):
        xs[j] = x[j] + 0.5 * h * k1[j]
    rhs(xs, act, act_new, 0.5 * frac, t + 0.5 * h, turb, p, t_alpha, t_mach, t_cd, t_cl, t_xcp, fin_mach,
        fin_cna, w_alt, w_y, w_z, gusts, k2)
    for j in range(L.NX):
        xs[j] = x[j] + 0.5 * h * k2[j]
    rhs(xs, act, act_new, 0.5 * frac, t + 0.5 * h, turb, p, t_alpha, t_mach, t_cd, t_cl, t_xcp, fin_mach,
        fin_cna, w_alt, w_y, w_z, gusts, k3)
    for j in range(L.NX):
        xs[j] = x[j] + h * k3[j]
    rhs(xs, act, act_new, frac, t + h, turb, p, t_alpha, t_mach, t_cd, t_cl, t_xcp, fin_mach, fin_cna,
        w_alt, w_y, w_z, gusts, k4)
    for j in range(L.NX):
        out[j] = x[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    qn = math.sqrt(out[L.X_Q] ** 2 + out[L.X_Q + 1] ** 2 + out[L.X_Q + 2] ** 2 + out[L.X_Q + 3] ** 2)
    if qn > 0.0:
        for j in range(4):
            out[L.X_Q + j] /= qn
    return qn


@njit(cache=True)
def propagate(x, act, cmd, turb, p, t_alpha, t_mach, t_cd, t_cl, t_xcp, fin_mach, fin_cna,
              w_alt, w_y, w_z, sig_alt, sig_tab, gusts, noise, k0, n_steps, work, act_new, metrics, status):
    """Advance ``x``, ``act``, ``turb`` in place by up to ``n_steps`` fine steps; returns the event code.

    ``k0``: index of the first fine step (time ``k0 * dt``); ``noise``: ``(n_steps, N_NOISE)`` standard
    normals (used only with Dryden turbulence); ``work``: ``(6, NX)`` scratch; ``act_new``: ``(NA,)`` scratch.
    ``status[S_STEPS]`` receives the number of steps taken, ``status[S_EVENT]``/``[S_T_EVENT]`` the event.
    """
    dt = p[L.P_DT]
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    xs = work[4]
    xn = work[5]
    m_dry = p[L.P_M_DRY]
    event = EV_NONE
    steps = 0
    for i in range(n_steps):
        t = (k0 + i) * dt
        actuator_step(act, cmd, p, dt, act_new, metrics)
        if p[L.P_W_DRYDEN] != 0.0:
            sx, sy, sz = 0.0, 0.0, 0.0
            if p[L.P_W_STEADY] != 0.0:
                sx, sy, sz = steady_wind_I(x[L.X_R], w_alt, w_y, w_z)
            dryden_update(turb, x[L.X_R], x[L.X_V] - sx, x[L.X_V + 1] - sy, x[L.X_V + 2] - sz, dt,
                          noise[i], p, sig_alt, sig_tab)

        q_dyn, alpha, mach, t_net, mdot, a_sens, _wx, _wy, _wz = rhs(
            x, act, act_new, 0.0, t, turb, p, t_alpha, t_mach, t_cd, t_cl, t_xcp, fin_mach, fin_cna,
            w_alt, w_y, w_z, gusts, k1)
        # metrics at the start of the step
        if q_dyn > metrics[L.M_MAX_Q]:
            metrics[L.M_MAX_Q] = q_dyn
            metrics[L.M_T_MAX_Q] = t
        a_load = min(alpha, math.pi - alpha)
        if q_dyn * a_load > metrics[L.M_MAX_QALPHA]:
            metrics[L.M_MAX_QALPHA] = q_dyn * a_load
            metrics[L.M_T_MAX_QALPHA] = t
        if mach > metrics[L.M_MAX_MACH]:
            metrics[L.M_MAX_MACH] = mach
        if a_sens > metrics[L.M_MAX_ACCEL]:
            metrics[L.M_MAX_ACCEL] = a_sens
        if mdot < 0.0:
            metrics[L.M_BURN_S] += dt

        qn = _rk4(x, k1, act, act_new, 1.0, t, dt, turb, p, t_alpha, t_mach, t_cd, t_cl, t_xcp, fin_mach,
                  fin_cna, w_alt, w_y, w_z, gusts, k2, k3, k4, xs, xn)

        # ---------------------------------------------------------------- events
        if not (_all_finite(xn) and qn > 0.0):
            event = EV_NONFINITE
            status[L.S_T_EVENT] = t
            break
        frac = 2.0
        ev = EV_NONE
        if xn[L.X_R] <= 0.0:
            frac = x[L.X_R] / (x[L.X_R] - xn[L.X_R]) if x[L.X_R] > 0.0 else 0.0
            ev = EV_TOUCHDOWN
        if xn[L.X_M] <= m_dry and act_new[L.A_TVAC] > 0.0:
            fm = (x[L.X_M] - m_dry) / (x[L.X_M] - xn[L.X_M]) if x[L.X_M] > m_dry else 0.0
            if fm < frac:
                frac = fm
                ev = EV_PROPELLANT
        if ev != EV_NONE:
            # locate the crossing inside the step: Newton on the step fraction, each iterate a partial RK4 step
            for _it in range(3):
                _rk4(x, k1, act, act_new, frac, t, dt, turb, p, t_alpha, t_mach, t_cd, t_cl, t_xcp, fin_mach,
                     fin_cna, w_alt, w_y, w_z, gusts, k2, k3, k4, xs, xn)
                if ev == EV_TOUCHDOWN:
                    res, der = xn[L.X_R], xn[L.X_V] * dt
                else:
                    res, der = xn[L.X_M] - m_dry, k1[L.X_M] * dt
                if der == 0.0 or not math.isfinite(res):
                    break
                frac = min(1.0, max(0.0, frac - res / der))
            _rk4(x, k1, act, act_new, frac, t, dt, turb, p, t_alpha, t_mach, t_cd, t_cl, t_xcp, fin_mach, fin_cna,
                 w_alt, w_y, w_z, gusts, k2, k3, k4, xs, xn)
            if _all_finite(xn):
                for j in range(L.NX):
                    x[j] = xn[j]
            for j in range(L.NA):
                act[j] = act[j] + frac * (act_new[j] - act[j])
            act[L.A_ENG] = act_new[L.A_ENG]          # a phase flag, not interpolated
            event = ev
            status[L.S_T_EVENT] = t + frac * dt
            steps += 1
            break
        for j in range(L.NX):
            x[j] = xn[j]
        for j in range(L.NA):
            act[j] = act_new[j]
        steps += 1
        ct = tilt_cos(x[L.X_Q], x[L.X_Q + 1], x[L.X_Q + 2], x[L.X_Q + 3])
        tilt = math.acos(min(1.0, max(-1.0, ct)))
        w_norm = math.sqrt(x[L.X_W] ** 2 + x[L.X_W + 1] ** 2 + x[L.X_W + 2] ** 2)
        if tilt > metrics[L.M_MAX_TILT]:
            metrics[L.M_MAX_TILT] = tilt
        if w_norm > metrics[L.M_MAX_OMEGA]:
            metrics[L.M_MAX_OMEGA] = w_norm
        if p[L.P_LOC_ON] != 0.0:
            if ct < p[L.P_LOC_COS_TILT]:
                event = EV_TILT
                status[L.S_T_EVENT] = t + dt
                break
            if w_norm > p[L.P_LOC_OMEGA]:
                event = EV_RATE
                status[L.S_T_EVENT] = t + dt
                break
    status[L.S_EVENT] = event
    status[L.S_STEPS] = steps
    return event
