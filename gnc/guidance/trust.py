"""Trust-region rules of the SCP loop (:mod:`gnc.guidance.scvx`), one function per decision, and the cost
vector of the subproblem (Eqs. 19-26) for either algorithm.

* Paper (Eqs. 19-21): the hard radius ``Delta[k] <= R`` after the ratio test (:func:`next_radius`), the
  linear penalties ``w_Delta |Delta| + w_sigma Delta_sigma`` in the cost.
* PTR: the weight ``w`` of the quadratic term ``w |z - z_bar|^2_M`` over the scaled X, U and sigma
  (:func:`next_weight`), judged on the step's *fidelity* -- its candidate's re-integrated defect that the
  subproblem did not plan for, per unit of step -- and on the alignment of consecutive steps.  The metric
  ``M`` (:func:`trust_metric`, :class:`TrustRegionInstance`) is 1 but on the axial thrust; the virtual control
  and the AoA buffer have PTR's own prices (:func:`virtual_control_weight`, :func:`stc_weight`).
* :func:`stationary`, :func:`stationary_cost` -- the step and the cost halves of PTR's stationarity test.
"""
from __future__ import annotations

import numpy as np

from gnc.guidance.backend import SolverInstance, trust_columns
from gnc.guidance.problem import trapezoid_weights, usage, usage_weight
from gnc.models.dynamics import I_M, I_Q, NU, NX


# hard radius of the Eq. 19 rows under PTR when a layout keeps them (socp.Structure.trust_rows): inactive, the
# quadratic term rules (tests/unit/gnc/test_socp.py)
PTR_RADIUS = 1.0e3


def trust_metric(s, K: int) -> np.ndarray:
    """Per-column factors of the PTR quadratic trust region, in :func:`gnc.guidance.backend.trust_columns` order
    (X row-major, U row-major, sigma): 1 everywhere but the axial thrust ``T_x`` (``ptr_trust_thrust_axial``).

    Why the axial thrust is cheaper: the time of flight moves with the *timing* of the burn, a change of
    O(T_max) at a few nodes, while its gradient per node is small (about 0.015 per scaled T_max on Table 2): a
    unit metric turns the march into ~1000 iterations of 0.007 s (measured).  ``T_x`` enters the translational
    dynamics linearly (through ``C_IB(q) T / m``, whose attitude part keeps its own trust term) and the mass flow
    through |T|; the lateral components drive the unstable attitude dynamics and keep the full weight.
    Guarded by ``tests/unit/gnc/guidance/test_trust.py``.
    """
    xs = np.ones((K, NX))
    xs[:, :I_Q] = s.ptr_trust_translation
    us = np.ones((K, NU))
    us[:, 0] = s.ptr_trust_thrust_axial
    return np.concatenate([xs.ravel(), us.ravel(), [s.ptr_trust_translation]])


def block_view(c: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The entries ``c[idx]`` of a contiguous block of columns (``gnc.guidance.socp.build_layout`` allocates
    ``iX``, ``iU``, ``iG`` in one run each) as a writable view of ``idx``'s shape, so the loop writes the cost
    without fancy indexing (which copies)."""
    flat = np.asarray(idx).ravel()
    if flat.size == 0:
        return c[0:0].reshape(np.shape(idx))
    start = int(flat[0])
    if not np.array_equal(flat, start + np.arange(flat.size)):
        raise ValueError("block_view: the columns are not one contiguous run")
    return c[start:start + flat.size].reshape(np.shape(idx))


class TrustRegionInstance(SolverInstance):
    """A :class:`gnc.guidance.backend.SolverInstance` whose quadratic trust region carries the per-column
    factors of :func:`trust_metric` (``P = 2 w diag(metric)``), with views of its cost vector on the X, U and
    Gamma columns and the work buffers of :func:`write_cost` (the iteration allocates nothing:
    ``tests/unit/gnc/guidance/test_trust.py``)."""

    def __init__(self, problem, q0_fixed: bool):
        super().__init__(problem, q0_fixed)
        L = self.layout
        K = L.st.K
        self.metric = trust_metric(problem.settings, K)
        self.metric_x = self.metric[:K * NX].reshape(K, NX)
        self.metric_u = self.metric[K * NX:-1].reshape(K, NU)
        if self.quadratic:       # P's diagonal is stored in column order, which is trust_columns' order
            assert np.array_equal(self.P.indices, trust_columns(L))
        self.c_x, self.c_u, self.c_g = block_view(self.c, L.iX), block_view(self.c, L.iU), block_view(self.c, L.iG)
        self.work_x, self.work_u = np.empty((K, NX)), np.empty((K, NU))
        self.work_n = np.empty(K)

    def set_ptr_weight(self, w: float) -> None:
        """Weight ``w`` of the quadratic trust-region term: ``P = 2 w diag(metric)``."""
        if self.quadratic and w != self.ptr_weight:
            np.multiply(self.metric, 2.0 * w, out=self.P.data)
            self.ptr_weight = float(w)
            self._p_dirty = True


def virtual_control_weight(pr) -> float:
    """Price ``w_nu`` of the virtual control (Eq. 20) in the subproblem and the merit. Paper: the case's weight
    set (Table 1), raised to ``pr.nu_weight_floor`` in a continuation rescue. PTR: its own ``ptr_w_nu`` -- the
    weight sets are parameters of the paper's algorithm (PTR ignores their w_Delta, w_sigma), and set 2's w_nu =
    1e5 left the quadratic trust region 8/8 unconverged where 1e3 converges them (measured on Table 2; 0 keeps the
    set's)."""
    s = pr.settings
    if s.algorithm == "ptr" and s.ptr_w_nu > 0.0:
        return s.ptr_w_nu
    return max(pr.weights.w_nu, pr.nu_weight_floor)


def stc_weight(pr) -> float:
    """Price of the AoA buffer beta (Eq. 17) in the subproblem and the merit.  PTR: never below the
    virtual-control weight -- both are exact penalties, and with weight set 2 (w_nu = 1e5) a 1e3 buffer made
    violating Eq. 10 by 80 m/s of ``c_alpha`` cheaper than a 1e-3 defect (set 2: 0/8 converged, measured)."""
    s = pr.settings
    return max(s.stc_buffer_weight, virtual_control_weight(pr)) if s.algorithm == "ptr" else s.stc_buffer_weight


def next_radius(s, radius: float, rho: float, accepted: bool, step: float | None = None,
                r_min: float | None = None) -> float:
    """Paper loop: the hard radius after the ratio test -- halved on rejection or poor agreement
    (``rho < rho_shrink``), doubled on good agreement (``rho > rho_grow``); never under ``r_min`` (default
    ``trust_radius_min``).

    ``step`` (warm re-plans under ``Guidance.warm_radius_from_step``): the size of the candidate's step in the
    radius' own norm (``max_k |dx_k| + |du_k|``).  A shrink then starts from ``min(radius, step)`` -- a radius
    above the subproblem's own step does not bind, and halving it hands back the same subproblem and the same
    rejected candidate (a warm re-plan of the nominal closed loop solved one subproblem four times so) -- and
    shrinks by ``min(1/2, sqrt((1 - rho_shrink) / (1 - rho)))``: the model error ``J - L`` of a linearisation
    grows with the square of the step, so that is the step at which the ratio would have reached ``rho_shrink``
    (a lured step at ``rho = -1600`` goes to ~2 % of its length in one rejection instead of six halvings).
    Growth needs a step the radius bound (over half of it).  Guarded by
    ``tests/unit/gnc/guidance/test_warm_replan.py``."""
    r_min = s.trust_radius_min if r_min is None else r_min
    if step is None:
        if not accepted or rho < s.rho_shrink:
            return max(radius / 2.0, r_min)
        if rho > s.rho_grow:
            return min(radius * 2.0, s.trust_radius_max)
        return radius
    if not accepted or rho < s.rho_shrink:
        f = min(0.5, float(np.sqrt((1.0 - s.rho_shrink) / (1.0 - rho)))) if np.isfinite(rho) else 0.5
        return max(min(radius, step) * f, r_min)
    if rho > s.rho_grow and step > 0.5 * radius:
        return min(radius * 2.0, s.trust_radius_max)
    return radius


class PaperRadius:
    """The paper loop's hard radius over one solve: :func:`next_radius` after each candidate, and on a warm
    re-plan under ``Guidance.warm_radius_from_step`` its warm rules -- the shrink from the step, the ratio test's
    ``rho_reject_warm``, the minimum ``trust_radius_min_warm`` and the retry of a subproblem infeasible at a
    shrunk radius (the hard rows -- thrust schedule, hold band -- lie farther from the reference than it
    reaches: geometric bisection towards the last radius that solved, never back under a radius known
    infeasible about the reference).  Guarded by ``tests/unit/gnc/guidance/test_warm_replan.py``."""

    def __init__(self, s, warm: bool):
        self.s = s
        self.warm = bool(warm and s.warm_radius_from_step)
        self.r_min = s.trust_radius_min_warm if self.warm and s.trust_radius_min_warm > 0 else s.trust_radius_min
        self.rho_reject = s.rho_reject_warm if self.warm else s.rho_reject
        self.r_solved = np.inf         # the radius of the last subproblem that solved
        self.r_infeasible = 0.0        # the largest one found infeasible about the current reference (0: none)

    def retry_infeasible(self, radius: float, status: str) -> float | None:
        """The radius to re-solve a subproblem that ended ``status`` at ``radius``, or None (the loop ends)."""
        if not (self.warm and "Infeasible" in status and radius < 0.5 * self.r_solved < np.inf):
            return None
        self.r_infeasible = max(self.r_infeasible, radius)
        return float(np.sqrt(radius * self.r_solved))

    def after(self, radius: float, rho: float, accepted: bool, step: float) -> float:
        """The radius after a candidate solved at ``radius`` (ratio ``rho``, step ``step``)."""
        self.r_solved = radius
        radius = next_radius(self.s, radius, rho, accepted, step if self.warm else None, self.r_min)
        if accepted:
            self.r_infeasible = 0.0
        elif radius <= self.r_infeasible:
            radius = float(np.sqrt(self.r_infeasible * min(self.r_solved, step)))
        return radius


# a reference whose quaternions are this far from unit norm is repaired when its subproblem is infeasible
QUATERNION_NORM_REPAIR = 1.0e-6


def unit_quaternions_on_infeasible(X: np.ndarray, status: str) -> bool:
    """Normalise the reference's quaternions in place when its subproblem came back infeasible and some
    ``| |q_k| - 1 |`` exceeds :data:`QUATERNION_NORM_REPAIR`; True if it did (re-linearise and solve again).

    Eq. 16 holds ``|q| = 1`` only to first order: a candidate accepted after a long step has ``|q_k|^2 =
    1 + |dq_k|^2`` (1.36 after a step of 0.93, measured on envelope points).  About that reference the
    linearised norm ``q_hat_ref . q = 1`` lies ``|q_ref| - 1`` away from it, farther than a shrunk radius
    reaches, and the subproblem is infeasible.  Converging solves never come here, so they are unchanged.
    Guarded by ``tests/unit/gnc/guidance/test_trust.py``."""
    if "Infeasible" not in status:
        return False
    q = X[:, I_Q:I_Q + 4]
    n = np.sqrt(np.sum(q * q, axis=1))
    if not (np.all(np.isfinite(n)) and np.all(n > 0.0)) or np.max(np.abs(n - 1.0)) <= QUATERNION_NORM_REPAIR:
        return False
    q /= n[:, None]
    return True


def rejection_ending(s, ptr: bool, it: int, radius_used: float, r_min: float, d_ref: float):
    """``(status, message)`` when a rejected candidate ends the loop, else None: PTR at its stiffest weight; the
    paper loop at its minimum radius (the same subproblem would come back), "converged" there only under its
    documented stall rule (defects of the reference under ``tol_virtual_stall``, Table 1's behaviour)."""
    if ptr:
        if radius_used < s.ptr_weight_max:
            return None
        return "max-iterations", (f"rejected at the stiffest trust-region weight after {it} iterations with "
                                  f"defects {d_ref:.1e}")
    if radius_used > r_min:
        return None
    if d_ref < s.tol_virtual_stall:
        return "converged", f"converged in {it} iterations (stalled at the minimum trust radius, defects {d_ref:.1e})"
    return "max-iterations", f"stalled at the minimum trust radius after {it} iterations with defects {d_ref:.1e}"


def alignment(dz: np.ndarray, dz_prev: np.ndarray) -> float:
    """Cosine between a step and the last accepted one (0 when there is none)."""
    n = float(np.linalg.norm(dz) * np.linalg.norm(dz_prev))
    return float(dz @ dz_prev) / n if n > 0.0 else 0.0


def accept_ptr(s, dmax: float, nu_norm: float, step: float, d_ref: float = 0.0) -> tuple[bool, float]:
    """PTR acceptance: ``(accepted, fidelity)``.  The trust region is there to keep the linear model valid, so
    a step is judged by its own linearisation error -- the candidate's worst re-integrated defect less what the
    subproblem planned (its virtual control), per unit of step -- not by the merit, whose defect term turns
    over with every step.  A candidate already feasible to ``tol_virtual`` is accepted whatever its step."""
    unplanned = max(dmax - nu_norm, 0.0)
    fidelity = unplanned / max(step, 1e-12)
    ok = bool(np.isfinite(dmax) and (fidelity <= s.ptr_fidelity_max or unplanned < s.tol_virtual
                                      or dmax < s.ptr_defect_progress * d_ref))
    return ok, fidelity


def step_noise(w: float, tol: float) -> float:
    """Size of a PTR step that the subproblem's solve alone can produce: an interior-point solution within a
    gap ``tol`` (objective ~1, scaled) of the optimum of ``... + w |z - z_bar|^2`` is within ``sqrt(tol / w)``
    of it, so steps under :data:`STEP_NOISE_FACTOR` times that carry no direction."""
    return STEP_NOISE_FACTOR * float(np.sqrt(tol / w))


# steps under this many times sqrt(tol / w) are the solve's noise (next_weight, step_noise)
STEP_NOISE_FACTOR = 3.0


def next_weight(s, w: float, fidelity: float, accepted: bool, align: float, step: float = np.inf,
                tol: float = 0.0) -> float:
    """PTR: the weight of the quadratic term after a step (the inverse of a radius).

    Looser, down to the nominal ``ptr_weight``, after an accepted step at the noise floor of its solve
    (:func:`step_noise`, ``tol`` its tolerance): there the alignment of consecutive steps is noise, and a weight
    above the nominal one makes the step test unreachable
    (``stationary`` measures ``step * w``) -- on Table 2 under the flight software's AoA settings the weight
    cycled 16 ... 1024 with steps of 5e-5 to the iteration cap.  Stiffer after a rejected candidate (the
    linearisation did not hold) or a step that turns back on the previous one (``align < 0``: the iterates
    jitter between near-equivalent subproblem optima); looser after a step whose linearisation held well and
    that goes on in the previous step's direction (a march towards an optimum far away, e.g. an ignition time
    sliding node by node); unchanged otherwise.
    """
    if accepted and tol > 0.0 and w > s.ptr_weight and step < step_noise(w, tol):
        return max(w / s.ptr_weight_factor, s.ptr_weight)
    if not accepted or align < 0.0:
        return min(w * s.ptr_weight_factor, s.ptr_weight_max)
    if fidelity < s.ptr_fidelity_relax and align > 0.5:
        return max(w / s.ptr_weight_factor, s.ptr_weight_min)
    return w


def stationary(s, ptr: bool, step: float, dsig: float, weight: float) -> bool:
    """The step test of convergence.  Paper: a small step only counts while the hard radius is not what keeps
    it small.  PTR: the step of a quadratic trust region shrinks as its weight grows, so it is measured at the
    nominal weight (``step * w / ptr_weight``): a stiff weight cannot fake stationarity."""
    if ptr:
        f = max(1.0, weight / s.ptr_weight)
        return step * f < s.tol_step and dsig * f < s.tol_sigma
    return step < s.tol_step and dsig < s.tol_sigma and step < 0.5 * weight


def stationary_cost(s, cost_ref: float, cost_model: float, cost_new: float, weight: float) -> bool:
    """PTR: the cost half of stationarity (the step half is :func:`stationary`).  An accepted step whose change
    of the case's cost -- predicted by the subproblem (``cost_ref - cost_model``) and actual (``cost_ref -
    cost_new``) -- is under ``ptr_tol_cost`` of the cost (scaled, floor 1e-3), measured at the nominal weight:
    the change a linear cost gets under ``w |dz|^2`` is ``|g|^2 / 2w``, so it is scaled by ``max(1, w /
    ptr_weight)`` (a stiff weight cannot fake it; a looser one only over-states it).  This is the first-order
    stationarity of SCvx (Mao et al. 2018: the predicted change under a tolerance) in the cost's own units; the
    step test alone also waits for iterates that slide along directions the cost does not see (the
    non-dimensional minimum time: 10 iterations of steps 4e-2 -> 2e-3 at t_f 3.7082 -> 3.7081).  The caller
    requires both plans feasible to ``tol_virtual``.  0 disables it.  Guarded by
    ``tests/unit/gnc/guidance/test_ptr_stationarity.py``."""
    if s.ptr_tol_cost <= 0.0:
        return False
    change = max(abs(cost_ref - cost_model), abs(cost_ref - cost_new)) * max(1.0, weight / s.ptr_weight)
    return change < s.ptr_tol_cost * max(abs(cost_ref), COST_FLOOR)


# scaled cost under which ptr_tol_cost is absolute (stationary_cost): a cost that is ~0 at its optimum
COST_FLOOR = 1e-3


def write_cost(pr, inst, Xh, Uh, U, sigma, Gamma, radius, ptr: bool) -> None:
    """The cost vector ``c`` of the subproblem (Eqs. 21-26 + the penalties), and ``P`` for PTR.

    The case cost, the sigma * usage term to first order about the reference (see
    :func:`gnc.guidance.problem.objective_model`), ``w_nu s_nu`` and the STC buffer price; then the paper's
    ``w_Delta s_Delta + w_sigma Delta_sigma`` or PTR's ``w |z - z_bar|^2 = w z'z - 2 w z_bar'z + const``
    (``P = 2 w diag(metric)`` in :class:`TrustRegionInstance`, ``radius`` = w).
    """
    L = inst.layout
    c = inst.c
    ds = pr.scaling.sigma
    w = pr.weights
    c[:] = 0.0
    cost = pr.case.cost
    if cost == "Time":
        c[L.isig] = 1.0
    if cost in ("Mass", "Hybrid"):
        c[L.iX[-1, I_M]] -= pr.settings.w_m if cost == "Hybrid" else 1.0
    w_u = usage_weight(pr)
    if w_u:
        c[L.c_thrust_cols] += w_u * (sigma / ds) * trapezoid_weights(pr.K)
        c[L.isig] += w_u * usage(pr, U, Gamma)
    c[L.is_nu] = virtual_control_weight(pr)
    if L.st.stc:
        c[L.ibeta] = stc_weight(pr)
    if ptr:
        inst.set_ptr_weight(radius)
        two_w = 2.0 * radius
        inst.c_x -= np.multiply(np.multiply(inst.metric_x, two_w, out=inst.work_x), Xh, out=inst.work_x)
        inst.c_u -= np.multiply(np.multiply(inst.metric_u, two_w, out=inst.work_u), Uh, out=inst.work_u)
        c[L.isig] -= two_w * sigma / ds
        if L.iG.size and pr.settings.lossless_gap_weight:     # scaled with w: Clarabel's gap is relative
            write_gap_penalty(inst.c_g, inst.c_u, U,
                              pr.settings.lossless_gap_weight * max(1.0, radius / pr.settings.ptr_weight),
                              GAP_DIRECTION_SMOOTHING * pr.vehicle.engine.thrust_max_n, inst.work_n, inst.work_u)
    else:
        c[L.is_D] = w.w_delta
        c[L.idsig] = w.w_delta_sigma


# |T_bar| (fraction of T_max) under which the gap penalty's direction fades (write_gap_penalty): without it the
# direction of a near-zero reference thrust flips between iterations and PTR jitters at the stiff weight
# (Table 2 LosslessMass1, T_min = 0: 100 iterations, not converged; test_lossless_gap.py)
GAP_DIRECTION_SMOOTHING = 1e-2


def write_gap_penalty(c_g: np.ndarray, c_u: np.ndarray, U: np.ndarray, weight: float, eps: float,
                      n: np.ndarray, d: np.ndarray) -> None:
    """PTR, lossless cases: add the exact penalty of the Eq. 27 relaxation gap to the cost vector ``c``.

    ``weight * sum_k (Gamma_k - d_k . T_k)`` (scaled), ``d_k = T_bar_k / sqrt(|T_bar_k|^2 + eps^2)`` the gradient
    of the (smoothed) |T| at the reference: >= 0 since ``d_k . T_k <= |T_k| <= Gamma_k``, zero iff ``Gamma_k =
    |T_k|`` along ``d_k`` (for ``|T_bar| >> eps``); its first-order change along a tight step is
    ``(T_hat - d) . dT = 0`` at convergence, so it does not move the optimum.  Without it the
    cone ``|T| <= Gamma`` has only the case cost's small price as its dual, and an interior-point solve stopped at
    complementarity ``mu`` leaves ``Gamma - |T| ~ mu / price`` (7e-3 T_max on the non-dimensional LosslessMass1);
    with it the gap is ``<= mu / weight``.  Clarabel's tolerances are relative to the objective, which the
    quadratic trust term inflates as ``w`` grows, so :func:`write_cost` passes ``lossless_gap_weight *
    max(1, w / ptr_weight)`` (Table 2 LosslessTime2 at w = 4096: gap 4.0e-3 -> 6.6e-5 T_max;
    tests/unit/gnc/guidance/test_lossless_gap.py).

    Parameters
    ----------
    c_g, c_u : (K,) and (K, 3) views of the subproblem's cost vector on the Gamma and thrust columns (written
        in place; :class:`TrustRegionInstance` holds them).
    U : (K, 3) physical reference thrust ``T_bar``.
    weight : the penalty weight per node (``lossless_gap_weight``).
    eps : thrust (N) under which the direction fades (``GAP_DIRECTION_SMOOTHING * T_max``; 0: none, a zero
        reference thrust then gets no direction term).
    n, d : (K,) and (K, 3) work buffers (overwritten).
    """
    c_g += weight
    # column by column: einsum and the (K, 1) x (K, 3) broadcast allocate a copy of U (test_trust.py)
    np.add.reduce(np.multiply(U, U, out=d), axis=1, out=n)
    n += eps * eps
    np.sqrt(n, out=n)
    np.maximum(n, 1e-300, out=n)          # a zero row of U stays zero: no direction where there is no thrust
    np.divide(weight, n, out=n)
    for j in range(U.shape[1]):
        np.multiply(U[:, j], n, out=d[:, j])
    c_u -= d
