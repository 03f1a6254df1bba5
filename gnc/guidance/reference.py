"""Reference trajectories that start the SCvx loop: the cold straight-line guess and the warm start.

* :func:`cold_guess` -- straight lines in position and velocity between the boundary conditions, mass linear
  from m0 towards the middle of the propellant, attitude with ``-x_B`` along the guessed velocity (engine
  first, alpha = pi) blended into the final attitude, thrust along ``+x_B`` balancing gravity.  Aligning the
  body with the flow matters: a body-vertical guess at 48 deg incidence makes the first subproblems fight the
  aerodynamic torque.
* :func:`warm_start` -- the previous plan time-shifted by the flown time and resampled on the K new nodes,
  with the difference between the current state and the old plan at that time faded out linearly over the new
  horizon.  Clarabel has no primal-dual warm start; this is what "warm start" means here.
"""
from __future__ import annotations

import numpy as np

from gnc.frames import quat_from_dcm_IB
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NU, NX


def _quat_engine_first(v_I: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Attitude with x_B along -v (engine first): :func:`gnc.frames.engine_first_attitude`."""
    from gnc.frames import engine_first_attitude
    return engine_first_attitude(v_I, fallback)


def _slerp(q0, q1, s):
    d = float(q0 @ q1)
    if d < 0.0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    th = np.arccos(d)
    return (np.sin((1 - s) * th) * q0 + np.sin(s * th) * q1) / np.sin(th)


def cold_guess(x0: np.ndarray, xf: np.ndarray, K: int, tof_s: float, g0: float, m_dry: float,
               q0_fixed: bool, thrust_max: float, engine_first: bool = True):
    """Straight-line initial reference ``(X (K,14), U (K,3), sigma)``.

    ``engine_first``: the body's ``-x_B`` along the guessed velocity (an atmosphere: fly with the flow);
    otherwise (vacuum) ``x_B`` along the thrust the straight line needs, ``m (dv/dt - g)``, so the engine
    points where it has to push.  Thrust magnitude: the weight (engine first) or that thrust, clipped to
    ``[0, T_max]``; the attitude starts at ``x0``'s when ``q0_fixed`` and ends at ``xf``'s.
    """
    tau = np.linspace(0.0, 1.0, K)
    X = np.zeros((K, NX))
    X[:, I_R:I_R + 3] = (1 - tau)[:, None] * x0[I_R:I_R + 3] + tau[:, None] * xf[I_R:I_R + 3]
    X[:, I_V:I_V + 3] = (1 - tau)[:, None] * x0[I_V:I_V + 3] + tau[:, None] * xf[I_V:I_V + 3]
    m_end = 0.5 * (x0[I_M] + m_dry)
    X[:, I_M] = (1 - tau) * x0[I_M] + tau * m_end
    qf = xf[I_Q:I_Q + 4]
    accel = (xf[I_V:I_V + 3] - x0[I_V:I_V + 3]) / tof_s - np.array([-g0, 0.0, 0.0])   # dv/dt - g
    if engine_first:
        q_start = x0[I_Q:I_Q + 4] if q0_fixed else _quat_engine_first(x0[I_V:I_V + 3], qf)
        for k in range(K):
            q_flow = _quat_engine_first(X[k, I_V:I_V + 3], qf)
            q_k = _slerp(q_start, q_flow, min(1.0, 4.0 * tau[k])) if k > 0 else q_start
            X[k, I_Q:I_Q + 4] = _slerp(q_k, qf, tau[k] ** 2)
    else:
        q_push = _quat_engine_first(-accel, qf)
        q_start = x0[I_Q:I_Q + 4] if q0_fixed else q_push
        for k in range(K):
            X[k, I_Q:I_Q + 4] = _slerp(_slerp(q_start, q_push, min(1.0, 4.0 * tau[k])), qf, tau[k] ** 2)
    X[:, I_W:I_W + 3] = (1 - tau)[:, None] * x0[I_W:I_W + 3]
    U = np.zeros((K, NU))
    if engine_first:
        U[:, 0] = np.clip(X[:, I_M] * g0, 0.0, thrust_max)
    else:
        U[:, 0] = np.clip(X[:, I_M] * np.linalg.norm(accel), 0.0, thrust_max)
    return X, U, float(tof_s)


def resample_plan(t_plan: np.ndarray, X_plan: np.ndarray, U_plan: np.ndarray, t_query: np.ndarray):
    """Linear interpolation of a plan (clamped at its ends) at times ``t_query``."""
    X = np.empty((t_query.size, X_plan.shape[1]))
    U = np.empty((t_query.size, U_plan.shape[1]))
    for j in range(X_plan.shape[1]):
        X[:, j] = np.interp(t_query, t_plan, X_plan[:, j])
    for j in range(U_plan.shape[1]):
        U[:, j] = np.interp(t_query, t_plan, U_plan[:, j])
    X[:, I_Q:I_Q + 4] /= np.linalg.norm(X[:, I_Q:I_Q + 4], axis=1, keepdims=True)
    return X, U


def warm_start(t_plan: np.ndarray, X_plan: np.ndarray, U_plan: np.ndarray, elapsed_s: float,
               x_now: np.ndarray, K: int, min_tof_s: float = 1.0):
    """Shift a plan by ``elapsed_s`` and resample it on K nodes starting at the current state ``x_now``.

    The mismatch ``x_now - X_plan(elapsed)`` is added with a weight falling linearly from 1 at the first node
    to 0 at the last, so the reference starts exactly at the current state and still ends on the target.

    Parameters
    ----------
    t_plan, X_plan, U_plan : numpy.ndarray
        The plan's node times (from its start), states and controls.
    elapsed_s : float
        Time flown since the plan's start, s.
    x_now : numpy.ndarray
        Current state (NX,).
    K : int
        Nodes of the new reference.
    min_tof_s : float
        Lower bound of the remaining time of flight.

    Returns
    -------
    X, U : numpy.ndarray
        (K, NX) states and (K, NU) controls.
    sigma : float
        Remaining time of flight ``t_f - elapsed`` (at least ``min_tof_s``).
    """
    tof = max(float(t_plan[-1]) - elapsed_s, min_tof_s)
    t_new = elapsed_s + np.linspace(0.0, tof, K)
    X, U = resample_plan(t_plan, X_plan, U_plan, t_new)
    mismatch = x_now - X[0]
    fade = np.linspace(1.0, 0.0, K)[:, None]
    X += fade * mismatch[None, :]
    X[:, I_Q:I_Q + 4] /= np.linalg.norm(X[:, I_Q:I_Q + 4], axis=1, keepdims=True)
    return X, U, tof
