"""What the SCP loop checks and prepares before it iterates, and what it measures on the plan it returns.

* :func:`check_inputs` -- the state, target and budget of a solve (``invalid-input`` reasons).
* :func:`starting_reference` -- the reference the loop starts from: a cold start (:func:`cold_reference`: the
  straight-line :func:`gnc.guidance.reference.cold_guess` or the LCvx plan, ``Guidance.start``) or a given warm
  start, pinned to the current state.
* :func:`model_penalties` -- the virtual-control norm and the STC buffer of a sub-solution, from the rows of
  the linear model itself.
* :func:`reintegration_defects` -- the worst re-integrated defect of a plan (relative and per quantity).
"""
from __future__ import annotations

import numpy as np

from gnc.guidance.reference import cold_guess
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NU, NX

# re-integrated defects reported per quantity: (name, first state index, size)
DEFECT_GROUPS = (("mass_kg", I_M, 1), ("position_m", I_R, 3), ("velocity_m_s", I_V, 3),
                 ("quaternion", I_Q, 4), ("omega_rad_s", I_W, 3))


def check_inputs(problem, x0: np.ndarray, xf: np.ndarray, budget: float) -> str:
    """Why a solve from ``x0`` to ``xf`` within ``budget`` seconds cannot start ("" if it can)."""
    if x0.shape != (NX,) or xf.shape != (NX,):
        return f"state must have {NX} entries (m, r_I, v_I, q_BI, omega_B)"
    if not np.all(np.isfinite(x0)):
        return "initial state has NaN or infinite entries"
    if not np.all(np.isfinite(xf)):
        return "target state has NaN or infinite entries"
    m_dry = problem.vehicle.mass.dry_mass_kg
    if x0[I_M] <= m_dry:
        return f"initial mass {x0[I_M]:.6g} kg is not above the dry mass {m_dry:.6g} kg"
    if not np.isfinite(budget) or budget <= 0:
        return f"time budget must be a positive number of seconds (got {budget!r})"
    if abs(np.linalg.norm(x0[I_Q:I_Q + 4]) - 1.0) > 1e-3:
        return "initial quaternion is not unit norm"
    return ""


def cold_reference(problem, x0, xf, q0_fixed: bool, start: str | None = None):
    """``(X, U, sigma)`` of a cold start: the LCvx plan (``start == "lcvx"``, the settings' ``start`` by
    default) when it exists and aims at ``xf``, else the straight-line guess (engine first in an atmosphere,
    along the needed thrust in vacuum)."""
    pr = problem
    start = pr.settings.start if start is None else start
    if start == "lcvx" and np.array_equal(xf, pr.final_state()):
        from gnc.guidance.lcvx_guess import initial_guess_6dof
        X, U, sigma = initial_guess_6dof(pr, x0, q0_fixed)
        if X is not None:
            return X, U, sigma
    return cold_guess(x0, xf, pr.K, pr.scenario.tof_guess_s, pr.env.g0_m_s2, pr.vehicle.mass.dry_mass_kg,
                      q0_fixed, pr.vehicle.engine.thrust_max_n, pr.env.atmosphere != "none")


def starting_reference(problem, x0, xf, q0_fixed: bool, reference, start: str | None = None):
    """``(X, U, sigma, Gamma)`` to start from, or the reason the given reference is unusable.

    Parameters
    ----------
    problem : gnc.guidance.problem.GuidanceProblem
    x0, xf : (14,) current and target states
    q0_fixed : bool
        Pin the attitude of the first node to ``x0``'s too.
    reference : tuple or None
        ``(X, U, sigma)`` warm start; None: a cold start (:func:`cold_reference`).
    start : str, optional
        The cold start, ``"guess"`` or ``"lcvx"`` (default: the settings' ``start``).

    Returns
    -------
    tuple or str
    """
    pr = problem
    K = pr.K
    if reference is None:
        X, U, sigma = cold_reference(pr, x0, xf, q0_fixed, start)
    else:
        X, U, sigma = (np.array(reference[0], dtype=float), np.array(reference[1], dtype=float),
                       float(reference[2]))
        if X.shape != (K, NX) or U.shape != (K, NU):
            return f"reference trajectory must be ({K}, {NX}) states and ({K}, {NU}) controls"
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(U)) and np.isfinite(sigma)):
            return "reference trajectory has non-finite values"
    pinned = np.ones(NX, dtype=bool)
    pinned[I_Q:I_Q + 4] = q0_fixed
    X[0, pinned] = x0[pinned]
    lo, hi = pr.sigma_bounds(x0, xf)
    sigma = float(np.clip(sigma, lo, hi))
    Gamma = np.linalg.norm(U, axis=1) if pr.case.lossless else None
    return X, U, sigma, Gamma


def model_penalties(inst, z: np.ndarray) -> tuple[float, float]:
    """``(|nu|_2, sum max(h_lin, 0))`` of the linear model at the sub-solution ``z`` of ``inst``.

    Taken from the constraint rows themselves, not from the solver's slacks: an interior-point slack carries
    the solver's tolerance, which the large weights of the exact penalties turn into a predicted merit off by
    more than a step's gain (``tests/unit/gnc/guidance/test_start.py``).
    """
    L = inst.layout
    r = inst.b - inst.A @ z
    nu = r[L.r_dyn[0]:L.r_dyn[0] + NX * (L.st.K - 1)]
    beta = 0.0
    if L.st.stc:
        beta = float(np.sum(np.maximum(z[L.ibeta] - r[L.r_stc], 0.0)))
    return float(np.linalg.norm(nu)), beta


def reintegration_defects(ws, X: np.ndarray, dx: np.ndarray) -> tuple[float, dict]:
    """Worst re-integrated defect of the plan ``X`` discretised in ``ws``.

    Each interval's flow under the FOH control from its first node (``ws.x_prop``, the discretisation kernel's
    own RK4 propagation) against the next node: the largest ``|d| / D_x`` over the nodes and states (relative to
    the problem's scales ``dx``), and the largest norm per quantity in physical units (:data:`DEFECT_GROUPS`).
    """
    d = X[1:] - ws.x_prop
    per = {name: float(np.max(np.linalg.norm(d[:, i:i + n], axis=1))) for name, i, n in DEFECT_GROUPS}
    return float(np.max(np.abs(d) / dx)), per
