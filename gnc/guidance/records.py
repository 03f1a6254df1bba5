"""What the SCP loop hands back and what it keeps per iteration (plain data, no algorithm).

* :class:`IterationRecord` -- one iteration of the loop (plain Python numbers: the history is written to JSON
  as it is, ``tests/integration/test_cli_guidance.py``).
* :class:`SubSolution` -- what the loop needs from a solved subproblem, whatever solved it, and
  :func:`clarabel_subsolution`, the adapter from a Clarabel solution of our layout.
* :class:`GuidanceResult` -- the plan and its figures of merit, among them the worst re-integrated defect
  (``reintegration_defect``): the flow of each interval under the FOH control from its first node against the
  next node, relative to the problem's scales (:mod:`gnc.guidance.scaling`).
* :class:`Subproblem` -- a snapshot of one assembled subproblem and of the scaled discrete model it came from.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from gnc.guidance.socp import Layout, virtual_control
from gnc.models.dynamics import I_M, NU, NX

# Clarabel outcomes whose iterate is still judged by the loop (a poor candidate is simply rejected)
INACCURATE = ("InsufficientProgress", "MaxIterations")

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
    defect_max: float        # worst re-integrated defect of the candidate (relative to the problem's scales)
    step: float              # max_k |dx_k| + |du_k| (scaled)
    trust_radius: float      # paper: hard radius; ptr: the weight of the quadratic trust-region term
    sigma_s: float
    solver_status: str
    solver_iterations: int
    t_discretize_s: float
    t_assemble_s: float
    t_solve_s: float
    t_clarabel_s: float      # Clarabel's own reported solve time
    stc_violation: float = 0.0   # worst h_alpha (Eq. 10) of the candidate, relative to Q_max V

    def __post_init__(self):
        # plain Python types only (a numpy bool in the history broke `rlv solve --out`)
        for name in ("cost", "merit", "predicted", "rho", "nu_norm", "defect_max", "step", "trust_radius",
                     "sigma_s", "t_discretize_s", "t_assemble_s", "t_solve_s", "t_clarabel_s", "stc_violation"):
            setattr(self, name, float(getattr(self, name)))
        self.iteration, self.solver_iterations = int(self.iteration), int(self.solver_iterations)
        self.accepted, self.solver_status = bool(self.accepted), str(self.solver_status)


class TrajectoryBuffer:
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
    """What the SCP loop needs from a solved subproblem (scaled variables), whatever solved it."""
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
    z: np.ndarray | None = field(default=None, repr=False)   # the whole primal vector, when the solver gives it


def block(z: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The variables ``idx`` of ``z`` as a view (blocks of the layout are consecutive, see ``build_layout``)."""
    return z[int(idx.flat[0]):int(idx.flat[-1]) + 1].reshape(idx.shape)


def clarabel_subsolution(L: Layout, sol) -> SubSolution:
    """Adapter from a Clarabel solution of our layout; an inaccurate but finite iterate stays usable (the
    loop judges it)."""
    status = str(sol.status)
    z = np.fromiter(sol.x, np.float64, L.n)   # Clarabel hands its solution over as a new list: one copy per solve
    usable = "Solved" in status or (status in INACCURATE and bool(np.all(np.isfinite(z))))
    return SubSolution(
        status, usable, block(z, L.iX), block(z, L.iU), block(z, L.iG) if L.st.lossless else None,
        float(z[L.isig]), float(np.linalg.norm(virtual_control(L, sol.s))),
        float(np.sum(z[L.ibeta])) if L.st.stc else 0.0, int(sol.iterations), float(sol.solve_time),
        float(sol.obj_val), z)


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
    # worst re-integrated defect of the plan (each interval's nonlinear flow under the FOH control against the
    # next node), relative to the problem's scales; nan when there is no plan
    reintegration_defect: float = float("nan")
    # the same per quantity, physical: mass_kg, position_m, velocity_m_s, quaternion, omega_rad_s
    reintegration_defects: dict = field(default_factory=dict)
    algorithm: str = ""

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
        """The worst re-integrated defect of the returned plan (relative; the name of earlier versions)."""
        return self.reintegration_defect


@dataclass
class Subproblem:
    """Snapshot of one assembled subproblem (scaled units, see :mod:`gnc.guidance.scaling`)."""
    instance: object = field(repr=False)       # gnc.guidance.backend.SolverInstance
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
    problem: object = field(default=None, repr=False)       # gnc.guidance.problem.GuidanceProblem
    sigma_min_hat: float = 0.0                               # Eq. 19 sigma bounds of this solve (scaled)
    sigma_max_hat: float = float("inf")
    ptr_weight: float = 0.0        # weight of the quadratic trust-region term (0: the paper's loop)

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
        inst.set_ptr_weight(self.ptr_weight)
        return inst.solve(60.0, self.problem.settings.solver_tol if tol is None else tol)


def make_result(problem, status, msg, traj, history, t_start, defect, per, algorithm) -> GuidanceResult:
    """The :class:`GuidanceResult` of a solve: ``traj = (X, U, Gamma, sigma)`` (None: no plan), the history,
    the timings summed over it and the plan's re-integrated defects."""
    K = problem.K
    if traj is None:
        X, U, G, sigma = np.zeros((0, NX)), np.zeros((0, NU)), None, float("nan")
        t = np.zeros(0)
    else:
        X, U, G, sigma = traj
        t = np.linspace(0.0, sigma, K)
    return GuidanceResult(status, msg, problem.case.name, K, t, X, U, G, float(sigma), len(history), history,
                          history_timing(history, t_start), defect, per, algorithm)


def history_timing(history, t_start: float) -> dict:
    """``GuidanceResult.timing_s`` of a history: the phases summed over its iterations, and the wall time since
    ``t_start`` (``time.perf_counter``)."""
    return {"discretize": sum(h.t_discretize_s for h in history), "assemble": sum(h.t_assemble_s for h in history),
            "solve": sum(h.t_solve_s for h in history), "clarabel": sum(h.t_clarabel_s for h in history),
            "total": time.perf_counter() - t_start}


def snapshot(problem, inst, ws, dx, X, U, sigma, Gamma, x0, xf, q0_fixed, radius, ptr_weight, sig_bounds,
             stc_coef, stc_b) -> Subproblem:
    """A :class:`Subproblem` of the assembled ``inst`` and the discrete model in ``ws`` (scaled by ``dx``)."""
    sc = problem.scaling
    return Subproblem(
        instance=inst, data=inst.data.copy(), b=inst.b.copy(), c=inst.c.copy(),
        A_hat=ws.A * dx[None, None, :] / dx[None, :, None],
        Bm_hat=ws.Bm * sc.u / dx[None, :, None], Bp_hat=ws.Bp * sc.u / dx[None, :, None],
        S_hat=ws.S * sc.sigma / dx[None, :], z_hat=ws.z / dx[None, :],
        X_bar=X / dx[None, :], U_bar=U / sc.u, Gamma_bar=None if Gamma is None else Gamma / sc.u,
        sigma_bar=sigma / sc.sigma, x0=x0 / dx, xf=xf / dx, q0_fixed=q0_fixed, radius=radius,
        stc_coef=stc_coef if stc_coef is not None else np.zeros((problem.K, 8)),
        stc_b=stc_b if stc_b is not None else np.zeros(problem.K),
        problem=problem, sigma_min_hat=sig_bounds[0] / sc.sigma, sigma_max_hat=sig_bounds[1] / sc.sigma,
        ptr_weight=ptr_weight)
