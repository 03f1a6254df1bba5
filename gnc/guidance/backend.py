"""The Clarabel side of one problem structure: settings, cones, the value arrays and the re-used solver.

:class:`SolverInstance` owns the layout of one :class:`gnc.guidance.socp.Structure`, the preallocated
``A.data``, ``b``, ``c`` the loop writes into, the quadratic cost ``P`` and one ``clarabel.DefaultSolver``
created once and ``update``-d every iteration (presolve, chordal decomposition and zero-dropping off, so the
pattern never changes).

``P`` is the quadratic trust-region term of the PTR algorithm (:mod:`gnc.guidance.scvx`): ``w_tr (|X - X_bar|^2 +
|U - U_bar|^2 + (sigma - sigma_bar)^2)`` on the scaled variables, i.e. ``P = 2 w_tr I`` on the X, U and sigma
columns (its linear part sits in ``c``).  Clarabel minimises ``x'Px / 2 + c'x`` over the same cones, so the
subproblem stays a second-order cone program without an epigraph cone per node.  The paper's loop has no ``P``.
"""
from __future__ import annotations

import clarabel
import numpy as np
import scipy.sparse as sp

from gnc.guidance.socp import NONNEG, ZERO, Layout, build_layout, csc_matrix, new_values
from gnc.models.dynamics import NU, NX


def refinement_tolerances(tol: float, algorithm: str = "ptr") -> tuple[float, float]:
    """Iterative-refinement stop ``(reltol, abstol)`` of Clarabel's KKT solves for an interior-point tolerance
    ``tol``.  PTR: each solve refined to 1e-4 of ``tol`` (1e-8 at the loop's coarse 1e-4, 1e-10 at its final
    1e-6), never finer than Clarabel's own 1e-13 / 1e-12 -- instead of always those.  Measured on the
    subproblems of a SCVxTime1 cold solve (bench/subproblem.py): 1.47 -> 1.02 ms per interior-point iteration
    under PTR's quadratic term (paper form: 1.77 -> 1.38 ms) with the same iterations, objectives and cone
    residuals; a 1e-9 solve still reaches Solved (tests/integration/test_socp_parity.py).  The paper loop
    keeps Clarabel's values: it reproduces Table 1 as before, and its set-2 paths move with any perturbation of
    a subproblem (:func:`refinement_enabled`).

    Measured and not adopted for the paper loop either: a 1e-10 / 1e-11 stop at its coarse solves (1e-12 at the
    final one).  Per subproblem (the 8 of a SCVxTime1 cold solve) 0.79x the CPU, the same interior-point
    iterations, x within 1e-6 (scaled) of the 1e-13 solve's; over the 16 cases of Table 1 0.87x cold / 0.93x
    warm CPU, 16/16 converged, the set-2 plans moved by up to 120 / 394 kg (rounding alone: 100 / 250 kg,
    bench/cases_study.py).  The nominal closed loop then holds the engine at its floor for 3.3 s (limit 2 s,
    tests/integration/test_closed_loop.py::test_the_engine_flies_the_plans)."""
    if algorithm != "ptr":
        return 1e-13, 1e-12
    rel = min(max(1e-4 * tol, 1e-13), 1e-8)
    return rel, max(0.1 * rel, 1e-12)


def refinement_enabled(algorithm: str, tol: float) -> bool:
    """Whether Clarabel refines its KKT solves at interior-point tolerance ``tol``: always (PTR with the stop of
    :func:`refinement_tolerances`, the paper loop with Clarabel's 1e-13 / 1e-12).

    Measured and not adopted for the paper loop (``python -m bench.cases_study``, the 16 cases of Table 1, cold
    solve + warm re-plan on a fresh instance each, same run): unrefined, 1.9 -> 1.2 ms CPU per interior-point
    iteration, 9.1 -> 4.2 s for the 16 cold solves, 4.2 -> 1.8 s for the re-plans, fewer subproblems not
    ``Solved`` (21 -> 11 cold, 14 -> 1 warm), 16/16 converged, set-1 plans within 2 kg, set-2 plans moved
    within the band that rounding alone moves them (up to 100 kg cold, 250 kg warm); the loop's 1e-4 / 1e-6
    subproblems solve unrefined (tests/unit/gnc/guidance/test_backend.py), the 1e-9 parity solves do not
    (AlmostSolved).  The closed loop decides against it: with the engine-aware plans of b5a77ed the set-2
    flights (nominal LosslessTime2, SCVxTime2) then miss the 3 % mass goal (6.7 %, 4.3 %) and hold the engine
    at its floor for 10 s (tests/integration/test_closed_loop.py)."""
    return True


def refinement_settings(tol: float, algorithm: str) -> dict:
    """The iterative-refinement fields of Clarabel's settings for one solve at tolerance ``tol``."""
    rel, ab = refinement_tolerances(tol, algorithm)
    return dict(iterative_refinement_enable=refinement_enabled(algorithm, tol), iterative_refinement_reltol=rel,
                iterative_refinement_abstol=ab)


def clarabel_settings(settings) -> "clarabel.DefaultSettings":
    """Clarabel settings of the guidance (``gnc.config.Guidance``): updates allowed, tolerances from it."""
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.presolve_enable = False
    s.chordal_decomposition_enable = False
    s.input_sparse_dropzeros = False
    tol = settings.solver_tol
    s.tol_gap_abs = tol
    s.tol_gap_rel = tol
    s.tol_feas = tol
    s.max_iter = settings.solver_max_iter
    s.direct_solve_method = settings.solver_method
    for k, v in refinement_settings(tol, settings.algorithm).items():
        setattr(s, k, v)
    return s


def clarabel_cones(layout: Layout) -> list:
    """The cone list of ``layout`` as Clarabel cone objects."""
    out = []
    for kind, dim in layout.cones:
        out.append(clarabel.ZeroConeT(dim) if kind == ZERO else
                   clarabel.NonnegativeConeT(dim) if kind == NONNEG else clarabel.SecondOrderConeT(dim))
    return out


def trust_columns(layout: Layout) -> np.ndarray:
    """Variables under the quadratic trust region: X, U and sigma (Gamma is a slack, nothing is linearised
    in it)."""
    return np.concatenate([layout.iX.ravel(), layout.iU.ravel(), [layout.isig]]).astype(np.int64)


class CscLists:
    """A CSC matrix as Clarabel's constructor reads it (``data``, ``indices``, ``indptr``, ``shape``), its arrays
    as Python lists: the bindings convert a numpy array element by element through numpy scalars, a list
    directly (one set-up of SCVxTime1 K=30, 10.7k entries of A: 3.13 -> 2.63 ms, the same solver to the bit,
    tests/unit/gnc/guidance/test_backend.py).  The pattern lists are made once, ``data`` at each set-up."""

    has_canonical_format = True      # sorted, no duplicates (checked by Clarabel's bindings)

    def __init__(self, M: sp.csc_matrix):
        assert M.has_canonical_format
        self.shape = M.shape
        self.indices, self.indptr = M.indices.tolist(), M.indptr.tolist()
        self.data: list = []

    def with_data(self, data: np.ndarray) -> "CscLists":
        self.data = data.tolist()
        return self


class SolverInstance:
    """Layout + value arrays + the Clarabel solver of one problem structure."""

    def __init__(self, problem, q0_fixed: bool):
        self.layout = build_layout(problem.structure(q0_fixed), problem.consts)
        self.data, self.b, self.c = new_values(self.layout)
        self.A = csc_matrix(self.layout, self.data)
        L = self.layout
        self.quadratic = problem.settings.algorithm == "ptr"
        self.tr_cols = trust_columns(L)
        if self.quadratic:
            n = L.n
            self.P = sp.csc_matrix((np.zeros(self.tr_cols.size), (self.tr_cols, self.tr_cols)), shape=(n, n))
            self.P.sort_indices()
        else:
            self.P = sp.csc_matrix((L.n, L.n))
        self.ptr_weight = 0.0
        self._A_lists, self._P_lists = CscLists(self.A), CscLists(self.P)
        self.cones = clarabel_cones(L)
        self.settings = clarabel_settings(problem.settings)
        # views of b: the centre rows of the trust-region cones (Eq. 19), one block of 1 + n rows per node
        # (None when the layout has no Eq. 19-20 rows: gnc.guidance.socp.Structure.trust_rows off)
        self.b_trx = self.b_tru = None
        if L.st.trust_rows:
            self.b_trx = self.b[L.r_trx[0]:L.r_trx[0] + L.st.K * (1 + NX)].reshape(L.st.K, 1 + NX)[:, 1:]
            self.b_tru = self.b[L.r_tru[0]:L.r_tru[0] + L.st.K * (1 + NU)].reshape(L.st.K, 1 + NU)[:, 1:]
            assert np.all(np.diff(L.r_trx) == 1 + NX) and np.all(np.diff(L.r_tru) == 1 + NU)
        self.solver = None
        self.setups = 0
        self._p_dirty = True
        # iterative-refinement fields that override refinement_settings() at every solve (keys of it; empty:
        # the rule).  bench/solver_study.py sets them to study a setting on the whole loop
        self.refinement: dict = {}

    def set_ptr_weight(self, w: float) -> None:
        """Weight of the quadratic trust-region term (``P = 2 w I`` on :func:`trust_columns`)."""
        if self.quadratic and w != self.ptr_weight:
            self.P.data[:] = 2.0 * w
            self.ptr_weight = float(w)
            self._p_dirty = True

    def solve(self, time_limit: float, tol: float | None = None):
        self.settings.time_limit = max(time_limit, 1e-3)
        if tol is not None:
            self.settings.tol_gap_abs = self.settings.tol_gap_rel = self.settings.tol_feas = tol
            ir = refinement_settings(tol, "ptr" if self.quadratic else "paper")
            ir.update(self.refinement)
            for k, v in ir.items():
                setattr(self.settings, k, v)
        if self.solver is None or not self.solver.is_data_update_allowed():
            self.solver = clarabel.DefaultSolver(self._P_lists.with_data(self.P.data), self.c.tolist(),
                                                 self._A_lists.with_data(self.data), self.b.tolist(), self.cones,
                                                 self.settings)
            self.setups += 1
        elif self.quadratic and self._p_dirty:
            self.solver.update(P=memoryview(self.P.data), q=memoryview(self.c), A=memoryview(self.data),
                               b=memoryview(self.b), settings=self.settings)
        else:
            # the value arrays go over as buffers: Clarabel's bindings read a numpy array element by element
            # (1.56 -> 0.55 ms CPU per update of the 10.7k entries of A, SCVxTime1 K=30; the same solution to
            # the bit, tests/unit/gnc/guidance/test_backend.py)
            self.solver.update(q=memoryview(self.c), A=memoryview(self.data), b=memoryview(self.b),
                               settings=self.settings)
        self._p_dirty = False
        return self.solver.solve()
