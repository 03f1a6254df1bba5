"""Actuator dynamics: TVC gimbal (2nd order), fins (1st order), throttle (1st-order lag), with limits.

Commands reach the actuators already clipped to their position range (``Plant.step`` clips and counts every
out-of-range demand; nothing out of range is passed through).  The actuators advance once per fine step ``dt``
*before* the RK4 step, and the RK4 stages see their positions interpolated linearly across the step.

* TVC, each axis: ``b'' = wn^2 (u - b) - 2 zeta wn b'`` discretised exactly (``[b, b']+ = PHI [b, b'] +
  GAM u``, ZOH on ``u``), then the rate limit -- the step may move ``b`` by at most ``rate_max dt`` and the
  rate state is clipped to ``+-rate_max`` -- then the position stop ``+-limit`` (the rate state is zeroed on the
  stop).
* Fins, each: ``d' = (u - d) / tau`` discretised exactly (``d+ = u + (d - u) exp(-dt/tau)``), the step is
  rate-limited to ``rate_max dt`` and the position clipped to ``+-limit``.
* Throttle: delivered vacuum thrust ``T+ = u + (T - u) exp(-dt/tau)``; the demand ``u`` is 0 (engine off) or in
  ``[T_vac_min, T_vac_max]``.  Engine transients (``plant.engine``): after an ignition
  (:mod:`ground_sim.plant.ignition` sets the phase ``ENG_STARTING``) the rise uses ``startup_tau_s`` until the
  thrust first reaches 95 % of the demand, then the throttle lag; after an off demand the thrust decays with
  ``shutdown_tau_s`` and is cut to 0 below ``shutdown_cutoff_n``.  The mass flow follows the delivered thrust
  (:mod:`ground_sim.plant.engine`), so both transients burn propellant consistently.

Hence ``|position| <= limit`` and ``|position step| <= rate_max dt`` hold after every fine step, exactly.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from scipy.linalg import expm

from ground_sim.plant import layout as L

__all__ = ["second_order_discretisation", "actuator_step", "simulate_actuators"]


def second_order_discretisation(wn: float, zeta: float, dt: float):
    """``(PHI (2x2), GAM (2,))`` of ``b'' = wn^2 (u - b) - 2 zeta wn b'`` for a ZOH input over ``dt``."""
    a = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    b = np.array([[0.0], [wn * wn]])
    m = np.zeros((3, 3))
    m[:2, :2], m[:2, 2:] = a, b
    e = expm(m * dt)
    return e[:2, :2].copy(), e[:2, 2].copy()


@njit(cache=True)
def _tvc_axis(b, bd, u, p, dt):
    """One step of one gimbal axis: ``(b+, b'+, rate_limited, on_stop)``."""
    bc = p[L.P_TVC_PHI00] * b + p[L.P_TVC_PHI01] * bd + p[L.P_TVC_GAM0] * u
    bdc = p[L.P_TVC_PHI10] * b + p[L.P_TVC_PHI11] * bd + p[L.P_TVC_GAM1] * u
    rmax = p[L.P_TVC_RATE]
    lim = p[L.P_TVC_LIM]
    limited = False
    step_max = rmax * dt
    if bc - b > step_max:
        bc = b + step_max
        bdc = rmax
        limited = True
    elif bc - b < -step_max:
        bc = b - step_max
        bdc = -rmax
        limited = True
    elif bdc > rmax:
        bdc = rmax
    elif bdc < -rmax:
        bdc = -rmax
    stop = False
    if bc > lim:
        bc = lim
        bdc = 0.0
        stop = True
    elif bc < -lim:
        bc = -lim
        bdc = 0.0
        stop = True
    return bc, bdc, limited, stop


@njit(cache=True)
def _fin(d, u, p, dt):
    """One step of one fin: ``(d+, rate_limited, on_stop)``."""
    dl = u + (d - u) * p[L.P_FIN_DECAY]
    step_max = p[L.P_FIN_RATE] * dt
    limited = False
    if dl - d > step_max:
        dl = d + step_max
        limited = True
    elif dl - d < -step_max:
        dl = d - step_max
        limited = True
    lim = p[L.P_FIN_LIM]
    stop = False
    if dl > lim:
        dl = lim
        stop = True
    elif dl < -lim:
        dl = -lim
        stop = True
    return dl, limited, stop


@njit(cache=True)
def actuator_step(act, cmd, p, dt, act_new, metrics):
    """Advance all actuators one fine step from ``act`` to ``act_new`` under the (clipped) demand ``cmd``."""
    n_rate_tvc = False
    n_stop_tvc = False
    b, bd, lim_r, stop = _tvc_axis(act[L.A_BY], act[L.A_BY_DOT], cmd[L.C_BY], p, dt)
    act_new[L.A_BY], act_new[L.A_BY_DOT] = b, bd
    n_rate_tvc |= lim_r
    n_stop_tvc |= stop
    b, bd, lim_r, stop = _tvc_axis(act[L.A_BZ], act[L.A_BZ_DOT], cmd[L.C_BZ], p, dt)
    act_new[L.A_BZ], act_new[L.A_BZ_DOT] = b, bd
    n_rate_tvc |= lim_r
    n_stop_tvc |= stop
    n_rate_fin = False
    n_stop_fin = False
    for k in range(4):
        d, lim_r, stop = _fin(act[L.A_FIN + k], cmd[L.C_FIN + k], p, dt)
        act_new[L.A_FIN + k] = d
        n_rate_fin |= lim_r
        n_stop_fin |= stop
    u = cmd[L.C_TVAC]
    phase = act[L.A_ENG]
    if u > 0.0:
        starting = phase == L.ENG_STARTING
        t_new = u + (act[L.A_TVAC] - u) * (p[L.P_ENG_START_DECAY] if starting else p[L.P_THR_DECAY])
        if starting and t_new >= 0.95 * u:
            phase = L.ENG_RUNNING
    else:
        t_new = act[L.A_TVAC] * p[L.P_ENG_SHUT_DECAY]
        if t_new < p[L.P_THR_CUTOFF]:
            t_new = 0.0
        phase = L.ENG_RUNNING
    act_new[L.A_TVAC] = t_new
    act_new[L.A_ENG] = phase
    if n_rate_tvc:
        metrics[L.M_N_RATE_TVC] += 1.0
    if n_stop_tvc:
        metrics[L.M_N_STOP_TVC] += 1.0
    if n_rate_fin:
        metrics[L.M_N_RATE_FIN] += 1.0
    if n_stop_fin:
        metrics[L.M_N_STOP_FIN] += 1.0


@njit(cache=True)
def simulate_actuators(act0, cmds, steps_per_cmd, p, dt):
    """Actuator states after every fine step for a sequence of (clipped) demands (test/analysis helper).

    ``cmds``: ``(n, NC)``, each held for ``steps_per_cmd`` fine steps.  Returns ``(n * steps_per_cmd + 1, NA)``
    (row 0 = ``act0``) and the counters array.
    """
    n = cmds.shape[0]
    out = np.empty((n * steps_per_cmd + 1, L.NA))
    metrics = np.zeros(L.NM)
    out[0, :] = act0
    k = 0
    for i in range(n):
        for _ in range(steps_per_cmd):
            actuator_step(out[k], cmds[i], p, dt, out[k + 1], metrics)
            k += 1
    return out, metrics
