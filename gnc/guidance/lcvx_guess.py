"""The LCvx plan as the 6-DoF guidance's cold start (:func:`initial_guess_6dof`, :func:`lcvx_reference`).

States ``[m, r_I, v_I, q_BI, omega_B]`` and body-frame thrust on the same K nodes (uniform in normalised time,
Eq. 4): x_B along the thrust -- turned back towards -v where the plan flies above Q_max so the body keeps
the angle of attack within alpha_max (Eq. 10) and the thrust the rest within the gimbal (Eq. 11) --, engine
first while coasting, the final attitude at the last node; omega_B from the attitude change (omega_x = 0:
Eq. 1 has no roll dynamics), clipped to omega_max; sigma = t_f.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["initial_guess_6dof", "lcvx_reference", "body_x_axes"]


def body_x_axes(T_I, v_I, q_dyn, q_max: float, alpha_max: float, T_on: float) -> np.ndarray:
    """Unit x_B per node: along the thrust; where ``q_dyn > q_max`` and the thrust is more than ``alpha_max``
    off -v, turned from the thrust towards -v until the angle of attack is alpha_max; coasting (``|T| <=
    T_on``): engine first, never below the horizon."""
    K = T_I.shape[0]
    d = np.empty((K, 3))
    for k in range(K):
        T = float(np.linalg.norm(T_I[k]))
        s = float(np.linalg.norm(v_I[k]))
        back = -v_I[k] / s if s > 1e-6 else np.array([1.0, 0.0, 0.0])
        if T <= T_on:
            d[k] = back if (s > 1e-6 and v_I[k, 0] < 0) else (1.0, 0.0, 0.0)
            continue
        t = T_I[k] / T
        ang = math.acos(min(1.0, max(-1.0, float(t @ back))))
        if q_dyn[k] > q_max and ang > alpha_max:
            # rotate -v towards the thrust by alpha_max, in their common plane
            perp = t - (t @ back) * back
            perp /= max(np.linalg.norm(perp), 1e-12)
            d[k] = math.cos(alpha_max) * back + math.sin(alpha_max) * perp
        else:
            d[k] = t
    return d


def _attitudes(d: np.ndarray, q_final: np.ndarray) -> np.ndarray:
    """Quaternions with x_B along the unit rows of ``d``; roll carried node to node backwards from
    ``q_final`` (y_B projected onto each new normal plane), hemisphere kept continuous."""
    from gnc.frames import dcm_IB, quat_from_dcm_IB
    K = d.shape[0]
    Q = np.empty((K, 4))
    y = dcm_IB(q_final)[:, 1]
    for k in range(K - 1, -1, -1):
        x = d[k]
        yk = y - (y @ x) * x
        if np.linalg.norm(yk) < 1e-6:
            yk = np.cross([0.0, 0.0, 1.0], x) if abs(x[2]) < 0.9 else np.cross([0.0, 1.0, 0.0], x)
        y = yk / np.linalg.norm(yk)
        Q[k] = quat_from_dcm_IB(np.column_stack([x, y, np.cross(x, y)]))
        if k < K - 1 and Q[k] @ Q[k + 1] < 0:
            Q[k] = -Q[k]
    return Q


def lcvx_reference(problem, x0=None, q0_fixed: bool | None = None, solution=None,
                   objective: str = "fuel", aoa: bool | None = None):
    """:func:`initial_guess_6dof` plus the LCvx solution it came from: ``(X, U, sigma, solution)``, or
    ``(None, None, None, solution)`` when the planner found no plan (``solution.status`` says why); a
    ``solution`` passed in is laid out whatever its status (when it has the problem's K nodes).

    ``aoa`` (default: the problem's ``stc_enable``): plan with the scenario's angle-of-attack cone, falling back
    to the plan without it when that does not converge."""
    from gnc.frames import dcm_IB
    from gnc.guidance.lcvx import problem_from_guidance, solve_lcvx
    from gnc.guidance.problem import dynamic_pressure
    from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NU, NX
    if x0 is None:
        x0, fixed = problem.initial_state()
        q0_fixed = fixed if q0_fixed is None else q0_fixed
    x0 = np.asarray(x0, dtype=float)
    sol = solution
    if sol is None:
        use_aoa = problem.settings.stc_enable if aoa is None else bool(aoa)
        sol = solve_lcvx(problem_from_guidance(problem, x0, K=problem.K, aoa=use_aoa), objective)
        if use_aoa and not sol.converged:
            sol = solve_lcvx(problem_from_guidance(problem, x0, K=problem.K, aoa=False), objective)
    # a given solution is the caller's to judge (the flight software also flies unsettled plans whose
    # re-integration defects are small: flight_sw.fallback.LcvxPlanner.flyable)
    if (solution is None and not sol.converged) or sol.t.size != problem.K:
        return None, None, None, sol
    K = problem.K
    xf = problem.final_state()
    X_rv = np.zeros((K, NX))
    X_rv[:, I_R:I_R + 3], X_rv[:, I_V:I_V + 3] = sol.r_I, sol.v_I
    q_dyn = dynamic_pressure(problem, X_rv)
    sc = problem.scenario
    alpha = math.radians(sc.alpha_max_deg) if problem.settings.stc_enable else math.pi
    d = body_x_axes(sol.T_I, sol.v_I, q_dyn, sc.q_max_pa, alpha, 1e-3 * problem.vehicle.engine.thrust_max_n)
    Q = _attitudes(d, xf[I_Q:I_Q + 4])
    Q[-1] = xf[I_Q:I_Q + 4]
    if q0_fixed:
        Q[0] = x0[I_Q:I_Q + 4]
    X = np.zeros((K, NX))
    X[:, I_M], X[:, I_R:I_R + 3], X[:, I_V:I_V + 3], X[:, I_Q:I_Q + 4] = sol.m, sol.r_I, sol.v_I, Q
    X[0, I_M], X[0, I_R:I_R + 3], X[0, I_V:I_V + 3] = x0[I_M], x0[I_R:I_R + 3], x0[I_V:I_V + 3]
    dt = sol.t_f / (K - 1)
    w_int = np.zeros((K - 1, 3))
    for k in range(K - 1):       # body rate of each interval from the attitude change, q' = q (x) [w, 0] / 2
        dq = _quat_conj_mul(Q[k], Q[k + 1])
        n = np.linalg.norm(dq[:3])
        w_int[k] = (2.0 * math.atan2(n, dq[3]) / dt) * (dq[:3] / n) if n > 1e-12 else 0.0
    W = np.zeros((K, 3))
    W[0], W[-1] = w_int[0], w_int[-1]
    W[1:-1] = 0.5 * (w_int[:-1] + w_int[1:])
    W[:, 0] = 0.0                 # no roll dynamics in Eq. 1 (omega_x stays at its initial value)
    W[0] = x0[I_W:I_W + 3]
    W[-1] = xf[I_W:I_W + 3]
    w_max = math.radians(problem.vehicle.limits.omega_max_deg_s)
    nrm = np.linalg.norm(W, axis=1, keepdims=True)
    X[:, I_W:I_W + 3] = np.where(nrm > w_max, W * (w_max / np.maximum(nrm, 1e-12)), W)
    U = np.zeros((K, NU))
    for k in range(K):
        U[k] = dcm_IB(X[k, I_Q:I_Q + 4]).T @ sol.T_I[k]
    return X, U, float(sol.t_f), sol


def initial_guess_6dof(problem, x0=None, q0_fixed: bool | None = None, aoa: bool | None = None):
    """Cold start of the 6-DoF guidance from the minimum-fuel LCvx plan of the same problem.

    Parameters
    ----------
    problem : gnc.guidance.problem.GuidanceProblem
        Its K, vehicle, environment, scenario and settings define the 3-DoF problem (:func:`problem_from_guidance`).
    x0 : ndarray (14,), optional
        Initial state (default the scenario's).  q0_fixed : keep x0's attitude at node 0 (default: scenario's).
    aoa : bool, optional
        Plan with the angle-of-attack cone (default: the problem's ``stc_enable``; see :func:`lcvx_reference`).

    Returns
    -------
    (X (K, 14), U (K, 3), sigma) or (None, None, None)
        States ``[m, r_I, v_I, q_BI, omega_B]`` with x_B along the thrust (engine first while coasting, the
        final attitude at the last node), omega_B from the attitude change (omega_x = 0), thrust in the body
        frame, sigma = t_f.  None when the LCvx found no plan (:func:`lcvx_reference` returns the reason).
    """
    X, U, sigma, _sol = lcvx_reference(problem, x0, q0_fixed, aoa=aoa)
    return X, U, sigma


def _quat_conj_mul(p, q):
    """``conj(p) (x) q`` (scalar-last Hamilton product): the rotation from p to q in p's body frame."""
    from gnc.frames import quat_mul
    pc = np.array([-p[0], -p[1], -p[2], p[3]])
    return quat_mul(pc, np.asarray(q, float))
