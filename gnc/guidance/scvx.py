"""The successive-convexification loop (the algorithm), on top of the problem definition and the SOCP layout.

One iteration ``i``: discretise about the reference ``(X, U, sigma)^{i-1}`` (FOH, :mod:`.discretize`), write
the iteration-dependent numbers into the fixed CSC arrays (:mod:`.socp`), update and solve the Clarabel
solver (:mod:`.backend`), then judge the candidate on the nonlinear merit

    J(z) = cost(z) + w_nu |defects(z)|_2 + w_beta sum max(h_alpha(z), 0)

against the subproblem's prediction ``L(z) = cost(z) + w_nu |nu|_2 + w_beta sum beta``.  Two algorithms
(``Guidance.algorithm``, trust-region rules in :mod:`.trust`):

* ``"ptr"`` -- the penalised trust region of Reynolds, Malyuta et al. (2022, SCPToolbox.jl's PTR): the trust
  region is the quadratic penalty ``w (|X - X_bar|^2 + |U - U_bar|^2 + (sigma - sigma_bar)^2)`` (scaled) in the
  subproblem's cost; its weight adapts on the fidelity of each step and the alignment of consecutive steps.
  Scales, sigma bounds and tolerances come from the problem (:mod:`.scaling`); the AoA constraint (Eq. 10) is
  continuous (``stc_form = "band"``, :mod:`.aoa`) or the bound on a latched trigger set
  (:func:`.problem.aoa_linearisation`); ``ptr_second_order`` re-solves each step whose re-integrated defect is
  over ``tol_virtual`` with its linearisation error in the offsets (:mod:`.correction`).
* ``"paper"`` (shipped default) -- the paper's Eqs. 19-21: the linear penalty ``w_Delta |Delta| + w_sigma
  Delta_sigma`` with a hard radius grown or shrunk by the ratio ``rho = (J_ref - J_new) / (J_ref - L_new)``
  (rejected candidates discarded), its own fixed scaling and stall rule: it reproduces the Table 1 runs of
  earlier versions bit for bit.

PTR's convergence means stationarity *and* feasibility: the last accepted step under ``tol_step`` (scaled, at
the nominal weight) and ``tol_sigma`` (relative) -- or, between two plans feasible to ``tol_virtual``, a change of
the case's cost, predicted and actual, under ``ptr_tol_cost`` of it (:func:`.trust.stationary_cost`) -- *and*
the worst re-integrated defect (relative to the problem's scales) under ``tol_virtual``, no node above the Q
trigger left unbounded.  A stall is never "converged" (``tests/integration/test_guidance_ptr.py``).  Other
endings: ``max-iterations``, ``budget-exceeded``, ``solver-failed``, ``invalid-input``; a failed cold solve from
above Q_max is retried by the AoA continuation (:mod:`.continuation`).  Aero-aware guidance (Eq. 31): ``c_ax``
per node is held while the loop converges, then re-evaluated on the plan until it moves by under ``tol_cax``.
"""
from __future__ import annotations

import time

import numpy as np

from gnc.guidance.aoa import aoa_band_linearisation
from gnc.guidance.correction import SecondOrderCorrection
from gnc.guidance.discretize import Workspace, discretize, timed_discretize
from gnc.guidance.exposed import ExposedSubproblem
from gnc.guidance.continuation import aoa_stages, solve_continued
from gnc.guidance.problem import (GuidanceProblem, aoa_linearisation, objective, objective_model, stc_linearisation,
                                  usage)
from gnc.guidance.records import (STATUSES, GuidanceResult, IterationRecord, Subproblem, SubSolution,  # noqa: F401
                                  TrajectoryBuffer, clarabel_subsolution, make_result)
from gnc.guidance.start import check_inputs, model_penalties, reintegration_defects, starting_reference
from gnc.guidance.socp import write_dynamics, write_linearisations
from gnc.guidance.thrust_schedule import PROBLEM_SCHEDULE, write_thrust_bounds
from gnc.guidance.trust import (PTR_RADIUS, PaperRadius, TrustRegionInstance, accept_ptr, alignment, next_weight,
                                rejection_ending, stationary, stationary_cost, stc_weight, trust_metric,
                                unit_quaternions_on_infeasible, virtual_control_weight, write_cost)
from gnc.guidance.validation import guarded_solve
from gnc.models.dynamics import NU, NX, P_ATM, P_HSCALE, P_P0, P_RHO0


class SCvxGuidance(ExposedSubproblem):
    """Re-usable SCP guidance for one :class:`GuidanceProblem` (one case and K).

    ``solve(x0, q0_fixed, reference=None, budget_s=None)`` runs the loop from the cold guess or from the
    given reference ``(X, U, sigma)`` (a warm start from :func:`gnc.guidance.reference.warm_start`).
    """

    def __init__(self, problem: GuidanceProblem):
        self.problem = problem
        K = problem.K
        self._instances: dict[bool, TrustRegionInstance] = {}
        self._ws = [Workspace(K), Workspace(K)]
        sc = problem.scaling
        self.dx = np.array(sc.x)
        self.cax = np.full(K, problem.vehicle.aero.c_ax)
        self._stc_coef = np.zeros((K, 8))
        self._stc_b = np.zeros(K)
        self._stc_h = np.zeros(K)
        self._stc_h_cand = np.zeros(K)
        self._latched = np.zeros(K)                        # PTR: nodes whose AoA bound stays imposed
        self._trig, self._trig_cand = np.zeros(K), np.zeros(K)   # Q > Q_trigger at the reference / candidate
        self._active = np.zeros(K)                          # the AoA rows of the current subproblem
        p = problem.params
        self._atm = np.array([p[P_ATM], p[P_RHO0], p[P_P0], p[P_HSCALE]])
        # loop buffers (the iteration allocates no arrays of its own): scaled reference, defects, step, and
        # two trajectory buffers -- the reference and the candidate, swapped when a candidate is accepted
        self._Xh, self._Uh = np.empty((K, NX)), np.empty((K, NU))
        self._d, self._d_abs = np.empty((K - 1, NX)), np.empty((K - 1, NX))
        self._dX, self._dU = np.empty((K, NX)), np.empty((K, NU))
        # PTR: the last step and the accepted one before it (scaled X, U, sigma), for their alignment
        self._dz, self._dz_prev = np.zeros(K * (NX + NU) + 1), np.zeros(K * (NX + NU) + 1)
        self._nx, self._nu, self._h_pos = np.empty(K), np.empty(K), np.empty(K)
        # PTR: steps measured in the trust region's metric (trust.trust_metric)
        self._sqrt_mu = np.sqrt(trust_metric(problem.settings, K)[K * NX:-1].reshape(K, NU))
        # Eq. 10's trigger and the paper loop's second-order correction (both moved by .continuation's stages)
        self.q_max_pa, self.paper_second_order = problem.scenario.q_max_pa, False
        self._t_lo = np.empty(K)       # per-node thrust lower bound (scaled), Eq. 12 / 18
        self._sig_bounds, self._schedule = (0.0, np.inf), None   # ... and this solve's ThrustSchedule
        self._traj = [TrajectoryBuffer(K, problem.case.lossless), TrajectoryBuffer(K, problem.case.lossless)]
        self._soc = SecondOrderCorrection(K, problem.case.lossless)     # PTR: its buffers
        self.cax_function = None   # aero-aware guidance (Eq. 31): callable(X) -> c_ax per node
        # solver backend: None = our assembled Clarabel problem; else callable(Subproblem, tol, time_left_s)
        # -> SubSolution (the CVXPY baselines of bench/ plug in here and run the very same loop)
        self.subsolver = None
        self.on_subproblem = None   # observer: callable(iteration, make_snapshot, tol, SubSolution), e.g. replays
        self._compile_kernels()

    @property
    def algorithm(self) -> str:
        return self.problem.settings.algorithm

    def _compile_kernels(self) -> None:
        """Run every numba kernel once: JIT compilation (or cache loading) never inside a budgeted solve."""
        pr = self.problem
        x0, q0_fixed = pr.initial_state()
        xf = pr.final_state()
        X, U, sigma, Gamma = starting_reference(pr, x0, xf, q0_fixed, None, start="guess")
        discretize(self._ws[1], X, U, sigma, self.cax, pr.params, 1)
        discretize(self._ws[0], X, U, sigma, self.cax, pr.params, 1, states_only=True)
        self._stc(X, self._stc_h_cand, candidate=True)
        self._assemble(self.instance(q0_fixed), self._ws[1], X, U, sigma, Gamma, x0, xf, 1.0)

    # ------------------------------------------------------------------ helpers
    def instance(self, q0_fixed: bool) -> TrustRegionInstance:
        if q0_fixed not in self._instances:
            self._instances[q0_fixed] = TrustRegionInstance(self.problem, q0_fixed)
        return self._instances[q0_fixed]

    def _defects(self, ws: Workspace, X: np.ndarray) -> np.ndarray:
        """Re-integrated defects ``(x_{k+1} - x_prop_k) / D_x`` (relative to the problem's scales) into the
        loop buffer (valid until the next call)."""
        d = self._d
        np.subtract(X[1:], ws.x_prop, out=d)
        d /= self.dx
        return d

    def _stc(self, X, hout, candidate: bool = False):
        """Eq. 17 rows about ``X`` into the loop buffers and ``h / h_scale`` into ``hout``: the paper's product
        form, or (``ptr``) the latched AoA bound of :func:`gnc.guidance.problem.aoa_linearisation` --
        about a reference its rows are the latched nodes and its own triggered ones (recorded as the active
        set), a ``candidate`` is judged on the active set of its subproblem."""
        pr = self.problem
        sc = pr.scenario
        cos_a = np.cos(np.radians(sc.alpha_max_deg))
        if self.algorithm != "paper" and pr.settings.stc_form == "band":
            aoa_band_linearisation(X, self._atm, self.q_max_pa, pr.settings.stc_trigger_margin, cos_a, pr.stc_scale,
                                   self.dx, self._stc_coef, self._stc_b, hout)
        elif self.algorithm != "paper":
            q_trig = self.q_max_pa * (1.0 - pr.settings.stc_trigger_margin)
            aoa_linearisation(X, self._atm, self.q_max_pa, q_trig, cos_a, pr.stc_scale, self.dx,
                              self._active if candidate else self._latched, not candidate, self._stc_coef,
                              self._stc_b, hout, self._trig_cand if candidate else self._trig)
            if not candidate:
                np.maximum(self._latched, self._trig, out=self._active)
        else:
            stc_linearisation(X, self._atm, self.q_max_pa, cos_a, pr.stc_scale, self.dx, self._stc_coef,
                              self._stc_b, hout)

    def _merit(self, X, U, sigma, Gamma, ws, h_stc) -> tuple[float, float, float]:
        """``(J, cost, worst relative defect)`` of a trajectory discretised in ``ws``."""
        pr = self.problem
        cost = objective(pr, X, U, sigma, Gamma)
        d = self._defects(ws, X)
        stc_pen = 0.0
        if pr.settings.stc_enable:
            stc_pen = stc_weight(pr) * float(np.sum(np.maximum(h_stc, 0.0, out=self._h_pos)))
        d_max = float(np.max(np.abs(d, out=self._d_abs)))
        return cost + virtual_control_weight(pr) * float(np.linalg.norm(d)) + stc_pen, cost, d_max

    def _relinearise(self, X, U, sigma, Gamma, ws, moved: bool):
        """``(t_disc, J, cost, worst defect)`` about a changed reference (``moved``: its states, so Eq. 17 too)."""
        t_disc = timed_discretize(ws, X, U, sigma, self.cax, self.problem.params,
                                  self.problem.settings.integration_substeps)
        if moved:
            self._stc(X, self._stc_h)
        return (t_disc, *self._merit(X, U, sigma, Gamma, ws, self._stc_h))

    def _stc_violation(self, h_stc) -> float:
        return float(np.max(h_stc)) if self.problem.settings.stc_enable else 0.0

    def _physical(self, sub: SubSolution, out: TrajectoryBuffer):
        """Physical candidate ``(X, U, sigma, Gamma)`` of a sub-solution, written into ``out``'s arrays, with
        ``|nu|_2`` and ``sum beta``."""
        sc = self.problem.scaling
        np.multiply(sub.X_hat, self.dx, out=out.X)
        np.multiply(sub.U_hat, sc.u, out=out.U)
        Gc = np.multiply(sub.Gamma_hat, sc.u, out=out.G) if sub.Gamma_hat is not None else None
        return out.X, out.U, sub.sigma_hat * sc.sigma, Gc, sub.nu_norm, sub.beta_sum

    def _step(self, Xc, Uc, X, U) -> float:
        """``max_k |dx_k| + |du_k|`` (scaled; PTR: ``du`` in the trust-region metric) between a candidate and
        the reference."""
        dX, dU, nx, nu = self._dX, self._dU, self._nx, self._nu
        np.subtract(Xc, X, out=dX)
        dX /= self.dx
        np.subtract(Uc, U, out=dU)
        dU /= self.problem.scaling.u
        if self.algorithm == "ptr":
            dU *= self._sqrt_mu
        nxk = dX.size
        self._dz[:nxk] = dX.ravel()
        self._dz[nxk:-1] = dU.ravel()
        np.sqrt(np.add.reduce(np.multiply(dX, dX, out=dX), axis=1, out=nx), out=nx)
        np.sqrt(np.add.reduce(np.multiply(dU, dU, out=dU), axis=1, out=nu), out=nu)
        return float(np.max(np.add(nx, nu, out=nx)))

    def _update_cax(self, X) -> bool:
        """Re-evaluate Eq. 31 on ``X``; True if any node's c_ax moved by more than ``tol_cax``."""
        new = self.cax_function(X)
        moved = float(np.max(np.abs(new - self.cax))) > self.problem.settings.tol_cax
        self.cax[:] = new
        return moved

    # ------------------------------------------------------------------ assembly
    def _assemble(self, inst: TrustRegionInstance, ws: Workspace, X, U, sigma, Gamma, x0, xf, radius):
        """Write the subproblem about ``(X, U, sigma)`` into ``inst``; ``radius`` is the hard radius (paper) or
        the weight of the quadratic trust-region term (ptr)."""
        pr = self.problem
        L = inst.layout
        sc = pr.scaling
        ptr = self.algorithm == "ptr"
        dx, du, ds = self.dx, sc.u, sc.sigma
        data, b = inst.data, inst.b
        Xh = np.divide(X, dx, out=self._Xh)
        Uh = np.divide(U, du, out=self._Uh)
        write_dynamics(data, b, L.pA, L.pBm, L.pBp, L.pS, L.r_dyn, ws.A, ws.Bm, ws.Bp, ws.S, ws.z, dx, du, ds)
        write_thrust_bounds(pr, X, self._t_lo, b, L, self._schedule)   # Eq. 12 / 18 per node (floor, coasts)
        write_linearisations(data, b, Xh, Uh, L.qn_nodes, L.pQN, L.r_qn, L.pTay, L.r_tay, L.r_gam, self._t_lo)
        # boundary conditions
        init_states = L.init_states
        b[L.r_init:L.r_init + init_states.size] = x0[init_states] / dx[init_states]
        b[L.r_final:L.r_final + NX - 1] = xf[1:] / dx[1:]
        # state-triggered constraint, Eq. 17
        if L.st.stc:
            self._stc(X, self._stc_h)
            data[L.pSTC] = self._stc_coef
            b[L.r_stc] = self._stc_b
        # trust regions, Eq. 19 (rows absent under PTR: socp.Structure.trust_rows), and the sigma bounds
        if L.st.trust_rows:
            b[L.r_radius] = PTR_RADIUS if ptr else radius
            b[L.r_sig_tr] = sigma / ds
            b[L.r_sig_tr + 1] = -sigma / ds
            np.negative(Xh, out=inst.b_trx)
            np.negative(Uh, out=inst.b_tru)
        b[L.r_sig_b] = self._sig_bounds[1] / ds
        b[L.r_sig_b + 1] = -self._sig_bounds[0] / ds
        if L.st.slew:
            lim = pr.vehicle.engine.thrust_slew_max_n_s * sigma / (pr.K - 1) / du
            if L.st.lossless:
                b[L.r_slew] = lim
                b[L.r_slew + 1] = lim
            else:
                b[L.r_slew] = lim
        write_cost(pr, inst, Xh, Uh, U, sigma, Gamma, radius, ptr)

    # ------------------------------------------------------------------ main loop
    @guarded_solve      # every input validated first; never raises on input (gnc/guidance/validation.py)
    def solve(self, x0: np.ndarray, q0_fixed: bool = False, reference=None, budget_s: float | None = None,
              xf: np.ndarray | None = None, thrust_schedule=PROBLEM_SCHEDULE) -> GuidanceResult:
        """Run the loop from ``x0`` (physical, 14) to ``xf`` (default the scenario's); a cold solve from above
        Q_max that fails is rescued by the AoA continuation of :mod:`.continuation`.

        Parameters
        ----------
        x0, q0_fixed : current state, and whether its attitude and roll rate are imposed (re-plans)
        reference : ``(X (K,14), U (K,3), sigma)`` warm start (:func:`gnc.guidance.reference.warm_start`), optional
        budget_s, xf : wall-clock budget (default ``time_budget_s``) and target state, optional
        thrust_schedule : ThrustSchedule or None (Eq. 12's bounds) of this solve only; default the problem's

        Returns
        -------
        GuidanceResult
        """
        if reference is None and (stages := aoa_stages(self.problem, x0)):
            return solve_continued(self, stages, x0, q0_fixed, budget_s, xf, thrust_schedule)
        return self.solve_once(x0, q0_fixed, reference, budget_s, xf, thrust_schedule)

    def solve_once(self, x0, q0_fixed=False, reference=None, budget_s=None, xf=None, thrust_schedule=PROBLEM_SCHEDULE):
        """One run of the loop at the trigger ``q_max_pa`` (:meth:`solve`'s arguments)."""
        t_start = time.perf_counter()
        pr = self.problem
        s = pr.settings
        budget = s.time_budget_s if budget_s is None else budget_s
        x0 = np.asarray(x0, dtype=float)
        xf = pr.final_state() if xf is None else np.asarray(xf, dtype=float)
        problem_msg = check_inputs(pr, x0, xf, budget)
        if problem_msg:
            return self._result("invalid-input", problem_msg, None, [], t_start, None)
        self._sig_bounds = pr.sigma_bounds(x0, xf)
        self._schedule = pr.thrust_schedule if thrust_schedule is PROBLEM_SCHEDULE else thrust_schedule
        start = starting_reference(pr, x0, xf, q0_fixed, reference)
        if isinstance(start, str):
            return self._result("invalid-input", start, None, [], t_start, None)
        ref, spare = self._traj
        X, U, sigma, Gamma = ref.load(*start)
        inst = self.instance(q0_fixed)
        if reference is None:    # a cold solve depends on its inputs alone, never on Clarabel's state (test_backend)
            inst.solver = None
        L = inst.layout
        ptr = self.algorithm == "ptr"
        paper = self.algorithm == "paper"
        hard = PaperRadius(s, warm=paper and reference is not None)   # the paper loop's radius (its warm rules)
        ws_ref, ws_cand = self._ws
        if self.cax_function is not None:
            self.cax[:] = self.cax_function(X)
        t_disc = timed_discretize(ws_ref, X, U, sigma, self.cax, pr.params, s.integration_substeps)
        self._latched[:] = 0.0
        self._active[:] = 0.0
        self._dz_prev[:] = 0.0
        self._trig_cand[:] = 0.0
        self._stc(X, self._stc_h)
        J_ref, cost_ref, d_ref = self._merit(X, U, sigma, Gamma, ws_ref, self._stc_h)
        if ptr:
            radius = s.ptr_weight if reference is None else s.ptr_weight_warm
        else:
            radius = s.trust_radius_init if reference is None else s.trust_radius_warm
        history: list[IterationRecord] = []
        status, msg = "max-iterations", f"no convergence in {s.max_iterations} iterations"
        for it in range(1, s.max_iterations + 1):
            left = budget - (time.perf_counter() - t_start)
            if left <= 0:
                status, msg = "budget-exceeded", f"wall-clock budget of {budget:.3g} s used up"
                break
            if not paper and (reference is not None or it > s.stc_latch_after):
                # the reference's and the last candidate's triggered nodes (see problem.aoa_linearisation)
                np.maximum(self._latched, self._trig, out=self._latched)
                if history:
                    np.maximum(self._latched, self._trig_cand, out=self._latched)
            if not ws_ref.sensitivities:   # an accepted candidate integrated states_only (below): its model now
                t_disc += timed_discretize(ws_ref, X, U, sigma, self.cax, pr.params, s.integration_substeps)
            t0 = time.perf_counter()
            self._assemble(inst, ws_ref, X, U, sigma, Gamma, x0, xf, radius)
            if not paper and L.st.stc:    # the AoA rows may have grown: the reference's merit on the same rows
                J_ref = self._merit(X, U, sigma, Gamma, ws_ref, self._stc_h)[0]
            t_asm = time.perf_counter() - t0
            t0 = time.perf_counter()
            # loose subproblems far from convergence; tight near it and from a PTR warm start (a 1e-4 gap there
            # allows steps of ~1e-2 under a unit weight and the restart walks; test_guidance_ptr.py warm restart)
            far = bool(history) and history[-1].step > s.coarse_step_factor * s.tol_step
            first_coarse = not history and not (ptr and reference is not None)
            tol = s.solver_tol_coarse if far or first_coarse else s.solver_tol
            if self.subsolver is None:
                sub = clarabel_subsolution(L, inst.solve(left, tol))
            else:
                sub = self.subsolver(self._snapshot(inst, ws_ref, X, U, sigma, Gamma, x0, xf, radius, q0_fixed),
                                     tol, left)
            t_sol = time.perf_counter() - t0
            if self.on_subproblem is not None:
                self.on_subproblem(it, lambda: self._snapshot(inst, ws_ref, X, U, sigma, Gamma, x0, xf, radius,
                                                              q0_fixed), tol, sub)
            sstat = sub.status
            if not sub.usable:
                nan = float("nan")
                history.append(IterationRecord(it, nan, nan, nan, nan, False, nan, nan, nan, radius, sigma, sstat,
                                               sub.iterations, t_disc, t_asm, t_sol, sub.solve_time_s))
                retry = None if ptr else hard.retry_infeasible(radius, sstat)
                if retry is not None:
                    radius = retry
                    continue
                if unit_quaternions_on_infeasible(X, sstat):       # the same radius about the repaired reference
                    t_disc, J_ref, cost_ref, d_ref = self._relinearise(X, U, sigma, Gamma, ws_ref, True)
                    continue
                if "MaxTime" in sstat:
                    status, msg = "budget-exceeded", "wall-clock budget used up inside the solver"
                else:
                    status, msg = "solver-failed", f"the subproblem solver returned {sstat} at iteration {it}"
                break
            Xc, Uc, sig_c, Gc, nu_norm, beta_sum = self._physical(sub, spare)
            if not paper and sub.z is not None:
                nu_norm, beta_sum = model_penalties(inst, sub.z)
            # candidate evaluation: discretise there (re-used as the next linearisation if accepted).  The
            # aero-aware c_ax (Eq. 31) stays lagged at the reference during the ratio test, as in the paper.
            step, dsig = self._step(Xc, Uc, X, U), abs(sig_c - sigma) / max(sigma, 1e-9)
            # a step that may end the loop (stationary): the candidate's states alone, its model only if it goes on
            may_end = stationary(s, ptr, step, dsig, radius)
            t_disc_c = timed_discretize(ws_cand, Xc, Uc, sig_c, self.cax, pr.params, s.integration_substeps, may_end)
            self._stc(Xc, self._stc_h_cand, candidate=True)
            J_c, cost_c, dmax = self._merit(Xc, Uc, sig_c, Gc, ws_cand, self._stc_h_cand)
            if (ptr or self.paper_second_order) and s.ptr_second_order and dmax >= s.tol_virtual and not self.subsolver:
                t0 = time.perf_counter()
                soc = self._soc.corrected(self, inst, ws_ref, ws_cand, (Xc, Uc, sig_c), dmax, tol,
                                         budget - (time.perf_counter() - t_start))
                t_sol += time.perf_counter() - t0
                if soc is not None:       # the corrected candidate replaces it (buffers swapped)
                    (Xc, Uc, sig_c, Gc, nu_norm, beta_sum), (J_c, cost_c, dmax) = soc
                    ws_cand, spare = self._soc.swap(ws_cand, spare)
                    step, dsig = self._step(Xc, Uc, X, U), abs(sig_c - sigma) / max(sigma, 1e-9)
            model_c = objective_model(pr, Xc, Uc, sig_c, Gc, sigma, usage(pr, U, Gamma))
            L_c = model_c + virtual_control_weight(pr) * nu_norm + stc_weight(pr) * beta_sum * L.st.stc
            pred = J_ref - L_c
            actual = J_ref - J_c
            rho = actual / pred if abs(pred) > 1e-12 else (1.0 if actual >= -1e-12 else -1.0)
            if ptr:
                accepted, fidelity = accept_ptr(s, dmax, nu_norm, step, d_ref)
            else:
                fidelity, accepted = rho, bool(rho >= hard.rho_reject)
            history.append(IterationRecord(it, cost_c, J_c, L_c, rho, accepted, nu_norm, dmax, step, radius,
                                           sig_c, sstat, sub.iterations, t_disc + t_disc_c, t_asm, t_sol,
                                           sub.solve_time_s, self._stc_violation(self._stc_h_cand)))
            t_disc = 0.0
            w_used = radius
            if ptr:
                self._dz[-1] = (sig_c - sigma) / pr.scaling.sigma
                radius = next_weight(s, radius, fidelity, accepted,
                                     alignment(self._dz, self._dz_prev) if accepted else 0.0, step, tol)
                if accepted:
                    self._dz_prev[:] = self._dz
            else:
                radius = hard.after(radius, rho, accepted, step)
            # PTR: the cost half of stationarity, judged on a step between two plans feasible to tol_virtual
            cost_still = ptr and accepted and d_ref < s.tol_virtual and stationary_cost(
                s, cost_ref, model_c, cost_c, w_used)
            if accepted:
                X, U, sigma, Gamma, J_ref, d_ref, cost_ref = Xc, Uc, sig_c, Gc, J_c, dmax, cost_c
                ws_ref, ws_cand = ws_cand, ws_ref
                ref, spare = spare, ref
                self._stc_h, self._stc_h_cand = self._stc_h_cand, self._stc_h
            # (a candidate that triggers nodes its subproblem did not bound is not a solution of Eq. 10 yet)
            still = accepted and (stationary(s, ptr, step, dsig, w_used) or cost_still) and (
                paper or not L.st.stc or bool(np.all(self._trig_cand <= self._active)))
            # paper loop only: accepted steps that no longer move while the defects stall under
            # tol_virtual_stall (its Table 1 behaviour); PTR never calls a stall converged
            stalled = (paper and still and dmax < s.tol_virtual_stall and len(history) > 1
                       and dmax > 0.9 * history[-2].defect_max)
            if still and (dmax < s.tol_virtual or stalled):
                if self.cax_function is not None and self._update_cax(X):
                    # Eq. 31: c_ax moved with the converged trajectory -- re-linearise and go on
                    t_disc, J_ref, cost_ref, d_ref = self._relinearise(X, U, sigma, Gamma, ws_ref, False)
                    continue
                status, msg = "converged", (f"converged in {it} iterations" if dmax < s.tol_virtual else
                                            f"converged in {it} iterations (defects stalled at {dmax:.1e})")
                break
            ending = None if accepted else rejection_ending(s, ptr, it, w_used, hard.r_min, d_ref)
            if ending is not None:
                status, msg = ending
                break
        self._ws = [ws_ref, ws_cand]
        self._traj = [ref, spare]
        # the result owns its arrays (the loop buffers are re-used by the next solve)
        return self._result(status, msg, (X.copy(), U.copy(), None if Gamma is None else Gamma.copy(), sigma),
                            history, t_start, ws_ref)

    def _result(self, status, msg, traj, history, t_start, ws=None) -> GuidanceResult:
        d, per = (float("nan"), {}) if traj is None else reintegration_defects(ws, traj[0], self.dx)
        return make_result(self.problem, status, msg, traj, history, t_start, d, per, self.algorithm)
