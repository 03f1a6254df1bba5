"""The successive-convexification loop (the algorithm), on top of the problem definition and the SOCP layout.

One iteration ``i``: discretise about the reference ``(X, U, sigma)^{i-1}`` (FOH, :mod:`.discretize`), write
the iteration-dependent numbers into the fixed CSC arrays (:mod:`.socp`), update and solve the Clarabel
solver, then judge the candidate with a ratio test on the nonlinear merit

    J(z) = cost(z) + w_nu |defects(z)|_2 + w_beta sum max(h_alpha(z), 0)

against the subproblem's prediction ``L(z) = cost(z) + w_nu |nu|_2 + w_beta sum beta`` (Mao et al.'s SCvx).
The paper's penalised trust region (Eqs. 19-21, weights of Table 1) sits inside the subproblem; on top of it a
hard radius ``Delta[k] <= R`` grows or shrinks with the ratio ``rho = (J_ref - J_new) / (J_ref - L_new)`` and
rejected candidates are discarded.  Termination: defects under ``tol_virtual`` and step under ``tol_step`` /
``tol_sigma`` (converged; also when the steps stop moving while the defects stall under
``tol_virtual_stall``), the iteration cap (max-iterations), or the wall-clock budget (budget-exceeded;
Clarabel's ``time_limit`` is set from what is left).

Aero-aware guidance (Eq. 31): ``c_ax`` per node is evaluated on the reference and held fixed while SCvx
converges; it is then re-evaluated on the converged trajectory, and the loop goes on until it moves by less
than ``tol_cax`` (a fixed point of Eq. 31).  Updating it at every iteration instead makes the linear model
drift under the ratio test (each update moves the subproblem's optimum) and the set-2 cases wander.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import clarabel
import numpy as np

from gnc.guidance.discretize import Workspace, discretize
from gnc.guidance.problem import (GuidanceProblem, objective, objective_model, stc_linearisation,
                                  thrust_lower_bounds, trapezoid_weights, usage, usage_weight)
from gnc.guidance.reference import cold_guess
from gnc.guidance.socp import (NONNEG, ZERO, Layout, build_layout, csc_matrix, new_values, virtual_control,
                               write_dynamics, write_linearisations)
from gnc.guidance.validation import guarded_solve
from gnc.models.dynamics import I_M, I_Q, NU, NX, P_ATM, P_HSCALE, P_P0, P_RHO0

# Clarabel outcomes whose iterate is still judged by the ratio test (a poor candidate is simply rejected)
_INACCURATE = ("InsufficientProgress", "MaxIterations")

STATUSES = ("converged", "max-iterations", "budget-exceeded", "solver-failed", "invalid-input")


@dataclass
class IterationRecord:
    iteration: int
    cost: float              # case cost of the candidate (scaled)
    merit: float             # nonlinear merit J of the candidate
    predicted: float         # L of the candidate
    rho: float
    accepted: bool
    nu_norm: float           # |nu|_2 of the subproblem (scaled)
    defect_max: float        # max |defect| of the candidate (scaled)
    step: float              # max_k |dx_k| + |du_k| (scaled)
    trust_radius: float
    sigma_s: float
    solver_status: str
    solver_iterations: int
    t_discretize_s: float
    t_assemble_s: float
    t_solve_s: float
    t_clarabel_s: float      # Clarabel's own reported solve time


class _Trajectory:
    """Preallocated ``(X, U, Gamma)`` of one trajectory of the loop (the reference or the candidate)."""

    def __init__(self, K: int, lossless: bool):
        self.X = np.empty((K, NX))
        self.U = np.empty((K, NU))
        self.G = np.empty(K) if lossless else None

    def load(self, X, U, sigma, Gamma):
        """Copy a starting trajectory in; returns ``(X, U, sigma, Gamma)`` on this buffer's arrays."""
        self.X[:] = X
        self.U[:] = U
        if Gamma is not None:
            self.G[:] = Gamma
        return self.X, self.U, sigma, (self.G if Gamma is not None else None)


@dataclass
class SubSolution:
    """What the SCvx loop needs from a solved subproblem (scaled variables), whatever solved it."""
    status: str
    usable: bool
    X_hat: np.ndarray = field(repr=False)
    U_hat: np.ndarray = field(repr=False)
    Gamma_hat: np.ndarray | None = field(repr=False)
    sigma_hat: float
    nu_norm: float
    beta_sum: float
    iterations: int
    solve_time_s: float
    objective: float = float("nan")


def clarabel_subsolution(L: Layout, sol) -> SubSolution:
    """Adapter from a Clarabel solution of our layout; an inaccurate but finite iterate stays usable (the
    ratio test judges it)."""
    status = str(sol.status)
    z = np.asarray(sol.x)            # Clarabel hands its solution over as a new list: the one copy per solve
    usable = "Solved" in status or (status in _INACCURATE and bool(np.all(np.isfinite(z))))
    return SubSolution(
        status, usable, _block(z, L.iX), _block(z, L.iU), _block(z, L.iG) if L.st.lossless else None,
        float(z[L.isig]), float(np.linalg.norm(virtual_control(L, sol.s))),
        float(np.sum(z[L.ibeta])) if L.st.stc else 0.0, int(sol.iterations), float(sol.solve_time),
        float(sol.obj_val))


def _block(z: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The variables ``idx`` of ``z`` as a view (blocks of the layout are consecutive, see ``build_layout``)."""
    return z[int(idx.flat[0]):int(idx.flat[-1]) + 1].reshape(idx.shape)


@dataclass
class GuidanceResult:
    status: str
    message: str
    case: str
    K: int
    t_s: np.ndarray = field(repr=False)          # (K,) node times from the start of this plan
    X: np.ndarray = field(repr=False)            # (K, 14) physical
    U: np.ndarray = field(repr=False)            # (K, 3) net thrust, body frame (N)
    Gamma: np.ndarray | None = field(repr=False)  # (K,) lossless slack (N)
    sigma_s: float = 0.0
    iterations: int = 0
    history: list = field(default_factory=list, repr=False)
    timing_s: dict = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def tof_s(self) -> float:
        return self.sigma_s

    @property
    def final_mass_kg(self) -> float:
        return float(self.X[-1, I_M]) if self.X.size else float("nan")

    @property
    def max_virtual_control(self) -> float:
        return float(self.history[-1].defect_max) if self.history else float("nan")


def _clarabel_settings(problem: GuidanceProblem):
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.presolve_enable = False
    s.chordal_decomposition_enable = False
    s.input_sparse_dropzeros = False
    tol = problem.settings.solver_tol
    s.tol_gap_abs = tol
    s.tol_gap_rel = tol
    s.tol_feas = tol
    s.max_iter = problem.settings.solver_max_iter
    s.direct_solve_method = problem.settings.solver_method
    return s


def _cones(layout: Layout):
    out = []
    for kind, dim in layout.cones:
        out.append(clarabel.ZeroConeT(dim) if kind == ZERO else
                   clarabel.NonnegativeConeT(dim) if kind == NONNEG else clarabel.SecondOrderConeT(dim))
    return out


class _Instance:
    """Layout + value arrays + the Clarabel solver of one problem structure."""

    def __init__(self, problem: GuidanceProblem, q0_fixed: bool):
        self.layout = build_layout(problem.structure(q0_fixed), problem.consts)
        self.data, self.b, self.c = new_values(self.layout)
        self.A = csc_matrix(self.layout, self.data)
        import scipy.sparse as sp
        self.P = sp.csc_matrix((self.layout.n, self.layout.n))
        self.cones = _cones(self.layout)
        self.settings = _clarabel_settings(problem)
        # views of b: the centre rows of the trust-region cones (Eq. 19), one block of 1 + n rows per node
        L = self.layout
        self.b_trx = self.b[L.r_trx[0]:L.r_trx[0] + L.st.K * (1 + NX)].reshape(L.st.K, 1 + NX)[:, 1:]
        self.b_tru = self.b[L.r_tru[0]:L.r_tru[0] + L.st.K * (1 + NU)].reshape(L.st.K, 1 + NU)[:, 1:]
        assert np.all(np.diff(L.r_trx) == 1 + NX) and np.all(np.diff(L.r_tru) == 1 + NU)
        self.solver = None
        self.setups = 0

    def solve(self, time_limit: float, tol: float | None = None):
        self.settings.time_limit = max(time_limit, 1e-3)
        if tol is not None:
            self.settings.tol_gap_abs = self.settings.tol_gap_rel = self.settings.tol_feas = tol
        if self.solver is None or not self.solver.is_data_update_allowed():
            self.solver = clarabel.DefaultSolver(self.P, self.c, self.A, self.b, self.cones, self.settings)
            self.setups += 1
        else:
            self.solver.update(q=self.c, A=self.data, b=self.b, settings=self.settings)
        return self.solver.solve()


class SCvxGuidance:
    """Re-usable SCvx guidance for one :class:`GuidanceProblem` (one case and K).

    ``solve(x0, q0_fixed, reference=None, budget_s=None)`` runs the loop from the cold guess or from the
    given reference ``(X, U, sigma)`` (a warm start from :func:`gnc.guidance.reference.warm_start`).
    """

    def __init__(self, problem: GuidanceProblem):
        self.problem = problem
        K = problem.K
        self._instances: dict[bool, _Instance] = {}
        self._ws = [Workspace(K), Workspace(K)]
        sc = problem.scaling
        self.dx = np.array(sc.x)
        self.cax = np.full(K, problem.vehicle.aero.c_ax)
        self._stc_coef = np.zeros((K, 8))
        self._stc_b = np.zeros(K)
        self._stc_h = np.zeros(K)
        self._stc_h_cand = np.zeros(K)
        p = problem.params
        self._atm = np.array([p[P_ATM], p[P_RHO0], p[P_P0], p[P_HSCALE]])
        # loop buffers (the iteration allocates no arrays of its own): scaled reference, defects, step, and
        # two trajectory buffers -- the reference and the candidate, swapped when a candidate is accepted
        self._Xh, self._Uh = np.empty((K, NX)), np.empty((K, NU))
        self._d, self._d_abs = np.empty((K - 1, NX)), np.empty((K - 1, NX))
        self._dX, self._dU = np.empty((K, NX)), np.empty((K, NU))
        self._nx, self._nu = np.empty(K), np.empty(K)
        self._h_pos = np.empty(K)
        self._t_lo = np.empty(K)       # per-node thrust lower bound (scaled), Eq. 12 / 18
        self._traj = [_Trajectory(K, problem.case.lossless), _Trajectory(K, problem.case.lossless)]
        self.cax_function = None   # aero-aware guidance (Eq. 31): callable(X) -> c_ax per node
        # solver backend: None = our assembled Clarabel problem; else callable(Subproblem, tol, time_left_s)
        # -> SubSolution (the CVXPY baselines of bench/ plug in here and run the very same loop)
        self.subsolver = None
        # observer: callable(iteration, make_snapshot, tol, SubSolution), e.g. to replay subproblems
        self.on_subproblem = None
        self._compile_kernels()

    def _compile_kernels(self) -> None:
        """Run every numba kernel once so JIT compilation (or cache loading) happens here, before any
        wall-clock budget starts -- never inside a flight-time guidance call."""
        pr = self.problem
        x0, q0_fixed = pr.initial_state()
        X, U, sigma = cold_guess(x0, pr.final_state(), pr.K, pr.scenario.tof_guess_s, pr.env.g0_m_s2,
                                 pr.vehicle.mass.dry_mass_kg, q0_fixed, pr.vehicle.engine.thrust_max_n)
        discretize(self._ws[1], X, U, sigma, self.cax, pr.params, 1)
        self._stc(X, self._stc_h_cand)
        inst = self.instance(q0_fixed)
        L = inst.layout
        write_dynamics(inst.data, inst.b, L.pA, L.pBm, L.pBp, L.pS, L.r_dyn, self._ws[1].A, self._ws[1].Bm,
                       self._ws[1].Bp, self._ws[1].S, self._ws[1].z, self.dx, pr.scaling.u, pr.scaling.sigma)
        pc = pr.consts
        thrust_lower_bounds(X, pr.params, pc.t_min_hat, pc.t_vac_min_hat, pr.scaling.u, self._t_lo)
        write_linearisations(inst.data, inst.b, X / self.dx, U / pr.scaling.u, L.qn_nodes, L.pQN, L.r_qn,
                             L.pTay, L.r_tay, L.r_gam, self._t_lo)

    # ------------------------------------------------------------------ helpers
    def instance(self, q0_fixed: bool) -> _Instance:
        if q0_fixed not in self._instances:
            self._instances[q0_fixed] = _Instance(self.problem, q0_fixed)
        return self._instances[q0_fixed]

    def _defects(self, ws: Workspace, X: np.ndarray) -> np.ndarray:
        """Scaled defects ``(x_{k+1} - x_prop_k) / dx`` into the loop buffer (valid until the next call)."""
        d = self._d
        np.subtract(X[1:], ws.x_prop, out=d)
        d /= self.dx
        return d

    def _stc(self, X, hout):
        pr = self.problem
        sc = pr.scenario
        stc_linearisation(X, self._atm, sc.q_max_pa, np.cos(np.radians(sc.alpha_max_deg)), pr.stc_scale,
                          self.dx, self._stc_coef, self._stc_b, hout)

    def _merit(self, X, U, sigma, Gamma, ws, h_stc) -> tuple[float, float, float]:
        pr = self.problem
        w = pr.weights
        cost = objective(pr, X, U, sigma, Gamma)
        d = self._defects(ws, X)
        stc_pen = 0.0
        if pr.settings.stc_enable:
            stc_pen = pr.settings.stc_buffer_weight * float(np.sum(np.maximum(h_stc, 0.0, out=self._h_pos)))
        d_max = float(np.max(np.abs(d, out=self._d_abs)))
        return cost + w.w_nu * float(np.linalg.norm(d)) + stc_pen, cost, d_max

    def _starting_reference(self, x0, xf, q0_fixed, reference):
        """``(X, U, sigma, Gamma)`` to start from: the cold guess or the given reference, pinned to ``x0``
        (attitude only if ``q0_fixed``); an error message if the reference is unusable."""
        pr = self.problem
        s = pr.settings
        K = pr.K
        if reference is None:
            X, U, sigma = cold_guess(x0, xf, K, pr.scenario.tof_guess_s, pr.env.g0_m_s2,
                                     pr.vehicle.mass.dry_mass_kg, q0_fixed, pr.vehicle.engine.thrust_max_n)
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
        sigma = float(np.clip(sigma, s.sigma_min_s, s.sigma_max_s))
        Gamma = np.linalg.norm(U, axis=1) if pr.case.lossless else None
        return X, U, sigma, Gamma

    def _physical(self, sub: "SubSolution", out: "_Trajectory"):
        """Physical candidate ``(X, U, sigma, Gamma)`` of a sub-solution, written into ``out``'s arrays, with
        ``|nu|_2`` and ``sum beta``."""
        sc = self.problem.scaling
        np.multiply(sub.X_hat, self.dx, out=out.X)
        np.multiply(sub.U_hat, sc.u, out=out.U)
        Gc = np.multiply(sub.Gamma_hat, sc.u, out=out.G) if sub.Gamma_hat is not None else None
        return out.X, out.U, sub.sigma_hat * sc.sigma, Gc, sub.nu_norm, sub.beta_sum

    def _step(self, Xc, Uc, X, U) -> float:
        """``max_k |dx_k| + |du_k|`` (scaled) between a candidate and the reference."""
        dX, dU, nx, nu = self._dX, self._dU, self._nx, self._nu
        np.subtract(Xc, X, out=dX)
        dX /= self.dx
        np.subtract(Uc, U, out=dU)
        dU /= self.problem.scaling.u
        np.sqrt(np.add.reduce(np.multiply(dX, dX, out=dX), axis=1, out=nx), out=nx)
        np.sqrt(np.add.reduce(np.multiply(dU, dU, out=dU), axis=1, out=nu), out=nu)
        return float(np.max(np.add(nx, nu, out=nx)))

    def _next_radius(self, radius: float, rho: float, accepted: bool) -> float:
        """Hard trust radius after the ratio test: halve on rejection or poor agreement, double on good."""
        s = self.problem.settings
        if not accepted or rho < s.rho_shrink:
            return max(radius / 2.0, s.trust_radius_min)
        if rho > s.rho_grow:
            return min(radius * 2.0, s.trust_radius_max)
        return radius

    def _update_cax(self, X) -> bool:
        """Re-evaluate Eq. 31 on ``X``; True if any node's c_ax moved by more than ``tol_cax``."""
        new = self.cax_function(X)
        moved = float(np.max(np.abs(new - self.cax))) > self.problem.settings.tol_cax
        self.cax[:] = new
        return moved

    # ------------------------------------------------------------------ assembly
    def _assemble(self, inst: _Instance, ws: Workspace, X, U, sigma, Gamma, x0, xf, radius):
        pr = self.problem
        L = inst.layout
        sc = pr.scaling
        dx, du, ds = self.dx, sc.u, sc.sigma
        data, b, c = inst.data, inst.b, inst.c
        Xh = np.divide(X, dx, out=self._Xh)
        Uh = np.divide(U, du, out=self._Uh)
        write_dynamics(data, b, L.pA, L.pBm, L.pBp, L.pS, L.r_dyn, ws.A, ws.Bm, ws.Bp, ws.S, ws.z, dx, du, ds)
        pc = pr.consts
        thrust_lower_bounds(X, pr.params, pc.t_min_hat, pc.t_vac_min_hat, du, self._t_lo)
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
        # trust regions, Eq. 19
        b[L.r_radius] = radius
        b[L.r_sig_tr] = sigma / ds
        b[L.r_sig_tr + 1] = -sigma / ds
        np.negative(Xh, out=inst.b_trx)
        np.negative(Uh, out=inst.b_tru)
        if L.st.slew:
            lim = pr.vehicle.engine.thrust_slew_max_n_s * sigma / (pr.K - 1) / du
            if L.st.lossless:
                b[L.r_slew] = lim
                b[L.r_slew + 1] = lim
            else:
                b[L.r_slew] = lim
        # cost vector: Eqs. 21-26 + J_w
        w = pr.weights
        c[:] = 0.0
        cost = pr.case.cost
        if cost == "Time":
            c[L.isig] = 1.0
        if cost in ("Mass", "Hybrid"):
            c[L.iX[-1, I_M]] -= pr.settings.w_m if cost == "Hybrid" else 1.0
        w_u = usage_weight(pr)
        if w_u:     # sigma * usage to first order about the reference (see problem.objective_model)
            c[L.c_thrust_cols] += w_u * (sigma / ds) * trapezoid_weights(pr.K)
            c[L.isig] += w_u * usage(pr, U, Gamma)
        c[L.is_nu] = w.w_nu
        c[L.is_D] = w.w_delta
        c[L.idsig] = w.w_delta_sigma
        if L.st.stc:
            c[L.ibeta] = pr.settings.stc_buffer_weight

    # ------------------------------------------------------------------ main loop
    @guarded_solve      # every input validated first; never raises on input (gnc/guidance/validation.py)
    def solve(self, x0: np.ndarray, q0_fixed: bool = False, reference=None, budget_s: float | None = None,
              xf: np.ndarray | None = None) -> GuidanceResult:
        """Run the SCvx loop (Eqs. 19-21) from ``x0`` to ``xf``.

        Parameters
        ----------
        x0 : numpy.ndarray
            Initial state (NX,) in the :mod:`gnc.models.dynamics` layout; ``GuidanceProblem.initial_state()``
            gives the scenario's.
        q0_fixed : bool
            Whether the initial attitude is imposed (else free, Table 2's choice).
        reference : tuple, optional
            ``(X, U, sigma)`` to start from (:func:`gnc.guidance.reference.warm_start`); default: the cold guess.
        budget_s : float, optional
            Wall-clock budget in seconds; default: ``settings.time_budget_s``.
        xf : numpy.ndarray, optional
            Target state; default: ``problem.final_state()``.

        Returns
        -------
        GuidanceResult
            ``status`` (``converged``, ``max-iterations``, ``budget-exceeded``, ``solver-failed``,
            ``invalid-input``), the nodes ``t_s``, ``X``, ``U`` (thrust in the body frame), ``tof_s``,
            ``final_mass_kg``, timings and the per-iteration history.
        """
        t_start = time.perf_counter()
        pr = self.problem
        s = pr.settings
        K = pr.K
        budget = s.time_budget_s if budget_s is None else budget_s
        x0 = np.asarray(x0, dtype=float)
        xf = pr.final_state() if xf is None else np.asarray(xf, dtype=float)
        problem_msg = self._check_inputs(x0, xf, budget)
        if problem_msg:
            return self._result("invalid-input", problem_msg, None, [], t_start)

        start = self._starting_reference(x0, xf, q0_fixed, reference)
        if isinstance(start, str):
            return self._result("invalid-input", start, None, [], t_start)
        ref, spare = self._traj
        X, U, sigma, Gamma = ref.load(*start)

        inst = self.instance(q0_fixed)
        L = inst.layout
        ws_ref, ws_cand = self._ws
        if self.cax_function is not None:
            self.cax[:] = self.cax_function(X)
        t0 = time.perf_counter()
        discretize(ws_ref, X, U, sigma, self.cax, pr.params, s.integration_substeps)
        t_disc = time.perf_counter() - t0
        self._stc(X, self._stc_h)
        J_ref, _, d_ref = self._merit(X, U, sigma, Gamma, ws_ref, self._stc_h)
        radius = s.trust_radius_init if reference is None else s.trust_radius_warm
        history: list[IterationRecord] = []
        status, msg = "max-iterations", f"no convergence in {s.max_iterations} iterations"
        for it in range(1, s.max_iterations + 1):
            left = budget - (time.perf_counter() - t_start)
            if left <= 0:
                status, msg = "budget-exceeded", f"wall-clock budget of {budget:.3g} s used up"
                break
            t0 = time.perf_counter()
            self._assemble(inst, ws_ref, X, U, sigma, Gamma, x0, xf, radius)
            t_asm = time.perf_counter() - t0
            t0 = time.perf_counter()
            # far from convergence a loose subproblem is enough; the last iterations are solved tightly
            far = bool(history) and history[-1].step > s.coarse_step_factor * s.tol_step
            tol = s.solver_tol_coarse if far or not history else s.solver_tol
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
                rec = IterationRecord(it, np.nan, np.nan, np.nan, np.nan, False, np.nan, np.nan, np.nan, radius,
                                      sigma, sstat, sub.iterations, t_disc, t_asm, t_sol, sub.solve_time_s)
                history.append(rec)
                if "MaxTime" in sstat:
                    status, msg = "budget-exceeded", "wall-clock budget used up inside the solver"
                else:
                    status, msg = "solver-failed", f"the subproblem solver returned {sstat} at iteration {it}"
                break
            Xc, Uc, sig_c, Gc, nu_norm, beta_sum = self._physical(sub, spare)
            # candidate evaluation: discretise there (re-used as the next linearisation if accepted).  The
            # aero-aware c_ax (Eq. 31) stays lagged at the reference during the ratio test, as in the paper.
            t0 = time.perf_counter()
            discretize(ws_cand, Xc, Uc, sig_c, self.cax, pr.params, s.integration_substeps)
            t_disc_c = time.perf_counter() - t0
            self._stc(Xc, self._stc_h_cand)
            J_c, cost_c, dmax = self._merit(Xc, Uc, sig_c, Gc, ws_cand, self._stc_h_cand)
            model_c = objective_model(pr, Xc, Uc, sig_c, Gc, sigma, usage(pr, U, Gamma))
            L_c = model_c + pr.weights.w_nu * nu_norm + pr.settings.stc_buffer_weight * beta_sum * L.st.stc
            pred = J_ref - L_c
            actual = J_ref - J_c
            rho = actual / pred if abs(pred) > 1e-12 else (1.0 if actual >= -1e-12 else -1.0)
            step = self._step(Xc, Uc, X, U)
            dsig = abs(sig_c - sigma) / max(sigma, 1e-9)
            accepted = rho >= s.rho_reject
            history.append(IterationRecord(it, cost_c, J_c, L_c, rho, accepted, nu_norm, dmax, step, radius,
                                           sig_c, sstat, sub.iterations, t_disc + t_disc_c, t_asm, t_sol,
                                           sub.solve_time_s))
            t_disc = 0.0
            radius = self._next_radius(radius, rho, accepted)
            if accepted:
                X, U, sigma, Gamma, J_ref, d_ref = Xc, Uc, sig_c, Gc, J_c, dmax
                ws_ref, ws_cand = ws_cand, ws_ref
                ref, spare = spare, ref
                self._stc_h, self._stc_h_cand = self._stc_h_cand, self._stc_h
            # a small step only means convergence while the trust region is not what keeps it small
            still = accepted and step < s.tol_step and dsig < s.tol_sigma and step < 0.5 * history[-1].trust_radius
            stalled = (still and dmax < s.tol_virtual_stall and len(history) > 1
                       and dmax > 0.9 * history[-2].defect_max)
            if still and (dmax < s.tol_virtual or stalled):
                if self.cax_function is not None and self._update_cax(X):
                    # Eq. 31: c_ax moved with the converged trajectory -- re-linearise and go on
                    t0 = time.perf_counter()
                    discretize(ws_ref, X, U, sigma, self.cax, pr.params, s.integration_substeps)
                    t_disc = time.perf_counter() - t0
                    J_ref, _, d_ref = self._merit(X, U, sigma, Gamma, ws_ref, self._stc_h)
                    continue
                status, msg = "converged", (f"converged in {it} iterations" if dmax < s.tol_virtual else
                                            f"converged in {it} iterations (defects stalled at {dmax:.1e})")
                break
            if not accepted and history[-1].trust_radius <= s.trust_radius_min:
                # rejected at the smallest radius: the same subproblem would come back -- stop here
                if d_ref < s.tol_virtual_stall:
                    status, msg = "converged", (f"converged in {it} iterations (stalled at the minimum trust "
                                                f"radius, defects {d_ref:.1e})")
                else:
                    status, msg = "max-iterations", (f"stalled at the minimum trust radius after {it} "
                                                     f"iterations with defects {d_ref:.1e}")
                break
        self._ws = [ws_ref, ws_cand]
        self._traj = [ref, spare]
        # the result owns its arrays (the loop buffers are re-used by the next solve)
        return self._result(status, msg, (X.copy(), U.copy(), None if Gamma is None else Gamma.copy(), sigma),
                            history, t_start)

    # ------------------------------------------------------------------ one subproblem, exposed
    def first_subproblem(self, x0, q0_fixed: bool = False, reference=None, radius: float | None = None,
                         xf=None) -> "Subproblem":
        """Linearise about the cold guess (or ``reference``), assemble, and return a snapshot of the SOCP.

        The snapshot carries both the assembled Clarabel data and the scaled discrete model it came from, so
        an independent formulation (tests, the CVXPY baselines in ``bench/``) can be built from the same
        matrices and compared with :meth:`Subproblem.solve_clarabel`.
        """
        pr = self.problem
        s = pr.settings
        x0 = np.asarray(x0, dtype=float)
        xf = pr.final_state() if xf is None else np.asarray(xf, dtype=float)
        start = self._starting_reference(x0, xf, q0_fixed, reference)
        if isinstance(start, str):
            raise ValueError(start)
        X, U, sigma, Gamma = start
        radius = s.trust_radius_init if radius is None else radius
        inst = self.instance(q0_fixed)
        ws = self._ws[0]
        if self.cax_function is not None:
            self.cax[:] = self.cax_function(X)
        discretize(ws, X, U, sigma, self.cax, pr.params, s.integration_substeps)
        self._assemble(inst, ws, X, U, sigma, Gamma, x0, xf, radius)
        return self._snapshot(inst, ws, X, U, sigma, Gamma, x0, xf, radius, q0_fixed)

    def _snapshot(self, inst, ws, X, U, sigma, Gamma, x0, xf, radius, q0_fixed) -> "Subproblem":
        """Copy of the assembled subproblem and of the scaled discrete model it was built from."""
        pr = self.problem
        sc = pr.scaling
        return Subproblem(
            instance=inst, data=inst.data.copy(), b=inst.b.copy(), c=inst.c.copy(),
            A_hat=ws.A * self.dx[None, None, :] / self.dx[None, :, None],
            Bm_hat=ws.Bm * sc.u / self.dx[None, :, None], Bp_hat=ws.Bp * sc.u / self.dx[None, :, None],
            S_hat=ws.S * sc.sigma / self.dx[None, :], z_hat=ws.z / self.dx[None, :],
            X_bar=X / self.dx[None, :], U_bar=U / sc.u, Gamma_bar=None if Gamma is None else Gamma / sc.u,
            sigma_bar=sigma / sc.sigma, x0=x0 / self.dx, xf=xf / self.dx, q0_fixed=q0_fixed, radius=radius,
            stc_coef=self._stc_coef.copy() if inst.layout.st.stc else np.zeros((pr.K, 8)),
            stc_b=self._stc_b.copy() if inst.layout.st.stc else np.zeros(pr.K),
            problem=pr)

    # ------------------------------------------------------------------ checks and packaging
    def _check_inputs(self, x0, xf, budget) -> str:
        pr = self.problem
        if x0.shape != (NX,) or xf.shape != (NX,):
            return f"state must have {NX} entries (m, r_I, v_I, q_BI, omega_B)"
        if not np.all(np.isfinite(x0)):
            return "initial state has NaN or infinite entries"
        if not np.all(np.isfinite(xf)):
            return "target state has NaN or infinite entries"
        if x0[I_M] <= pr.vehicle.mass.dry_mass_kg:
            return f"initial mass {x0[I_M]:.6g} kg is not above the dry mass {pr.vehicle.mass.dry_mass_kg:.6g} kg"
        if not np.isfinite(budget) or budget <= 0:
            return f"time budget must be a positive number of seconds (got {budget!r})"
        if abs(np.linalg.norm(x0[I_Q:I_Q + 4]) - 1.0) > 1e-3:
            return "initial quaternion is not unit norm"
        return ""

    def _result(self, status, msg, traj, history, t_start) -> GuidanceResult:
        pr = self.problem
        K = pr.K
        if traj is None:
            X, U, G, sigma = np.zeros((0, NX)), np.zeros((0, NU)), None, float("nan")
            t = np.zeros(0)
        else:
            X, U, G, sigma = traj
            t = np.linspace(0.0, sigma, K)
        timing = {
            "discretize": sum(h.t_discretize_s for h in history),
            "assemble": sum(h.t_assemble_s for h in history),
            "solve": sum(h.t_solve_s for h in history),
            "clarabel": sum(h.t_clarabel_s for h in history),
            "total": time.perf_counter() - t_start,
        }
        return GuidanceResult(status, msg, pr.case.name, K, t, X, U, G, float(sigma), len(history), history, timing)


@dataclass
class Subproblem:
    """Snapshot of one assembled SCvx subproblem (scaled units, see :mod:`gnc.guidance.scaling`)."""
    instance: _Instance = field(repr=False)
    data: np.ndarray = field(repr=False)
    b: np.ndarray = field(repr=False)
    c: np.ndarray = field(repr=False)
    A_hat: np.ndarray = field(repr=False)      # (K-1, 14, 14)
    Bm_hat: np.ndarray = field(repr=False)     # (K-1, 14, 3)
    Bp_hat: np.ndarray = field(repr=False)
    S_hat: np.ndarray = field(repr=False)      # (K-1, 14)
    z_hat: np.ndarray = field(repr=False)
    X_bar: np.ndarray = field(repr=False)      # reference (K, 14)
    U_bar: np.ndarray = field(repr=False)      # (K, 3)
    Gamma_bar: np.ndarray | None = field(repr=False)
    sigma_bar: float = 0.0
    x0: np.ndarray = field(default=None, repr=False)
    xf: np.ndarray = field(default=None, repr=False)
    q0_fixed: bool = False
    radius: float = 1.0
    stc_coef: np.ndarray = field(default=None, repr=False)   # (K, 8) Eq. 17 rows over (r_x, v, q)
    stc_b: np.ndarray = field(default=None, repr=False)      # (K,)
    problem: GuidanceProblem = field(default=None, repr=False)

    @property
    def layout(self) -> Layout:
        return self.instance.layout

    def solve_clarabel(self, tol: float | None = None):
        """Solve this snapshot with our own assembled Clarabel problem at gap/feasibility tolerance ``tol``
        (default: the settings' ``solver_tol``); returns the Clarabel solution."""
        inst = self.instance
        inst.data[:] = self.data
        inst.b[:] = self.b
        inst.c[:] = self.c
        return inst.solve(60.0, self.problem.settings.solver_tol if tol is None else tol)
