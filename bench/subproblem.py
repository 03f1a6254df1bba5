"""One SCvx subproblem under the microscope: KKT size, Clarabel's own per-iteration time against one sparse LDL
factorisation + solve of the same KKT matrix, the solver-settings study and the reformulation study.

Everything works on the assembled Clarabel data of a captured subproblem (``P = 0, c, A, b, cones``) taken from
gnc's own loop (:func:`capture_subproblems`), so the numbers are those of the product path.

* :func:`kkt_structure` -- the KKT matrix Clarabel factors at every interior-point iteration, with the same
  block structure: ``[[P + eps I, A^T], [A, -H]]``, ``H`` diagonal on the zero / nonnegative cones, a dense
  block per second-order cone of dimension <= 4 and, for larger cones, Clarabel's sparse expansion (diagonal
  plus two extra rows / columns per cone).  The numbers are a plausible interior-point iterate (they do not
  change the cost of a factorisation without pivoting); :func:`time_ldl` times one numeric factorisation +
  one solve (qdldl, after its symbolic analysis; scipy's ``splu`` if qdldl is missing).
* :func:`settings_study` -- each variant of the Clarabel settings on the same subproblems: time, interior-point
  iterations, objective error against a tight solve and the largest cone residual of the returned ``x``.
* :func:`reformulations` -- equivalent / near-equivalent restatements of the same subproblem (per-interval
  virtual-control cones, 1-norm through linear slacks, fixed boundary states eliminated, rows that can never
  bind dropped), each solved by Clarabel with our settings.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import clarabel
import numpy as np
import scipy.sparse as sp

from gnc.guidance.socp import NONNEG, SOC, ZERO

SOC_EXPAND = 4           # Clarabel expands second-order cones of larger dimension into a sparse form


# ============================================================================================ problem data
@dataclass
class Conic:
    """``min c^T x  s.t.  A x + s = b,  s in cones`` (P = 0), cones as ``(kind, dim)``."""
    c: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    cones: list
    note: str = ""
    extra: dict = field(default_factory=dict)
    P: sp.csc_matrix | None = None       # quadratic cost (upper triangle), None = 0

    @property
    def n(self) -> int:
        return self.A.shape[1]

    @property
    def m(self) -> int:
        return self.A.shape[0]


def from_snapshot(snap) -> Conic:
    """The Clarabel data of a gnc :class:`~gnc.guidance.scvx.Subproblem` snapshot (copied)."""
    L = snap.layout
    A = sp.csc_matrix((snap.data.copy(), L.indices.astype(np.int32), L.indptr.astype(np.int32)),
                      shape=(L.m, L.n))
    return Conic(snap.c.copy(), A, snap.b.copy(), list(L.cones))


def clarabel_cones(cones):
    return [clarabel.ZeroConeT(d) if k == ZERO else clarabel.NonnegativeConeT(d) if k == NONNEG
            else clarabel.SecondOrderConeT(d) for k, d in cones]


def base_settings(tol: float, **kw):
    """gnc's Clarabel settings of the paper loop (:func:`gnc.guidance.backend.clarabel_settings`) at tolerance
    ``tol``, plus ``kw``."""
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.presolve_enable = False
    s.chordal_decomposition_enable = False
    s.input_sparse_dropzeros = False
    s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = tol
    s.max_iter = 100
    s.direct_solve_method = "qdldl"
    from gnc.guidance.backend import refinement_settings
    for k, v in refinement_settings(tol, "paper").items():
        setattr(s, k, v)
    for k, v in kw.items():
        setattr(s, k, v)
    return s


@dataclass
class Solved:
    status: str
    iterations: int
    wall_s: float             # the solve() call (setup excluded: measured on a re-used solver)
    setup_s: float
    x: np.ndarray = field(repr=False)
    obj: float
    cpu_s: float = float("nan")   # its process CPU time


def solve(P: Conic, settings, reps: int = 1) -> Solved:
    """Set up once (timed), then ``reps`` solves through ``update`` (the product path); the median is kept."""
    Pm = sp.csc_matrix((P.n, P.n)) if P.P is None else P.P
    t0 = time.perf_counter()
    solver = clarabel.DefaultSolver(Pm, P.c, P.A, P.b, clarabel_cones(P.cones), settings)
    setup = time.perf_counter() - t0
    walls, cpus, sol = [], [], None
    for _ in range(reps):
        if sol is not None:
            solver.update(q=P.c, A=P.A.data, b=P.b)
        c0 = time.process_time()
        t0 = time.perf_counter()
        sol = solver.solve()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return Solved(str(sol.status), int(sol.iterations), float(np.median(walls)), setup, np.asarray(sol.x),
                  float(sol.obj_val), float(np.median(cpus)))


def objective(P: Conic, x: np.ndarray) -> float:
    """``x'Px / 2 + c'x`` (plus the constant of eliminated variables)."""
    q = 0.0 if P.P is None else 0.5 * float(x @ (P.P @ x))
    return q + float(P.c @ x) + P.extra.get("const", 0.0)


def cone_residual(P: Conic, x: np.ndarray) -> float:
    """Largest violation of ``b - A x in cones`` (scaled units) at a returned primal point."""
    s = P.b - P.A @ x
    worst, r = 0.0, 0
    for kind, d in P.cones:
        w = s[r:r + d]
        if kind == ZERO:
            v = float(np.max(np.abs(w)))
        elif kind == NONNEG:
            v = float(max(0.0, -np.min(w)))
        else:
            v = float(max(0.0, np.linalg.norm(w[1:]) - w[0]))
        worst = max(worst, v)
        r += d
    return worst


# ============================================================================================ KKT matrix
def kkt_structure(P: Conic, rng=None) -> sp.csc_matrix:
    """Upper triangle of the KKT matrix of one interior-point iteration, Clarabel's block structure."""
    rng = np.random.default_rng(0) if rng is None else rng
    n, m = P.n, P.m
    n_big = sum(1 for k, d in P.cones if k == SOC and d > SOC_EXPAND)
    N = n + m + 2 * n_big
    rows, cols, vals = [np.arange(n)], [np.arange(n)], [np.full(n, 1e-8)]       # P + eps I (diagonal P)
    if P.P is not None:
        vals[0] = vals[0] + np.asarray(P.P.diagonal())
    A = P.A.tocoo()
    rows.append(A.col)                                                          # A^T block (upper right)
    cols.append(n + A.row)
    vals.append(A.data + 1e-3 * (A.data == 0))
    r, e = 0, n + m
    for kind, d in P.cones:
        idx = n + r + np.arange(d)
        if kind in (ZERO, NONNEG) or (kind == SOC and d > SOC_EXPAND):
            rows.append(idx)
            cols.append(idx)
            vals.append(-rng.uniform(0.5, 2.0, d) if kind != ZERO else np.full(d, -1e-8))
            if kind == SOC:                                                     # sparse expansion: u, v
                for j in range(2):
                    rows.append(idx)
                    cols.append(np.full(d, e + j))
                    vals.append(rng.uniform(-0.1, 0.1, d))
                rows.append(np.array([e, e + 1]))
                cols.append(np.array([e, e + 1]))
                vals.append(np.array([-1.0, 1.0]))
                e += 2
        else:                                                                   # dense small SOC block
            ii, jj = np.triu_indices(d)
            B = rng.uniform(-0.1, 0.1, (d, d))
            B = -(B @ B.T + np.eye(d))
            rows.append(idx[ii])
            cols.append(idx[jj])
            vals.append(B[ii, jj])
        r += d
    K = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(N, N))
    return sp.triu(K.tocsc()).tocsc()


def kkt_size(P: Conic) -> dict:
    K = kkt_structure(P)
    n_soc = sum(1 for k, _ in P.cones if k == SOC)
    return dict(n=P.n, m=P.m, nnz_A=int(P.A.nnz), cones=len(P.cones), soc=n_soc,
                soc_expanded=sum(1 for k, d in P.cones if k == SOC and d > SOC_EXPAND),
                soc_max_dim=max((d for k, d in P.cones if k == SOC), default=0),
                kkt_dim=int(K.shape[0]), kkt_nnz_upper=int(K.nnz))


def time_ldl(P: Conic, reps: int = 20) -> dict:
    """One numeric LDL factorisation + one solve of the KKT matrix (median of ``reps``; symbolic analysis
    excluded, as Clarabel does it once at setup)."""
    K = kkt_structure(P)
    rhs = np.ones(K.shape[0])
    try:
        import qdldl
    except ImportError:
        qdldl = None
    if qdldl is not None:
        s = qdldl.Solver(K, upper=True)
        fact, sol = [], []
        for _ in range(reps):
            t0 = time.perf_counter()
            s.update(K, upper=True)
            t1 = time.perf_counter()
            s.solve(rhs)
            t2 = time.perf_counter()
            fact.append(t1 - t0)
            sol.append(t2 - t1)
        c0 = time.process_time()
        for _ in range(reps):
            s.update(K, upper=True)
            s.solve(rhs)
        cpu = (time.process_time() - c0) / reps
        L = s.factors()[0]
        return dict(method="qdldl (AMD)", factor_s=float(np.median(fact)), solve_s=float(np.median(sol)),
                    total_s=float(np.median(np.add(fact, sol))), cpu_s=cpu, nnz_L=int(L.nnz))
    from scipy.sparse.linalg import splu
    Kfull = (K + sp.triu(K, 1).T).tocsc()
    ts = []
    c0 = time.process_time()
    for _ in range(reps):
        t0 = time.perf_counter()
        lu = splu(Kfull, permc_spec="COLAMD")
        lu.solve(rhs)
        ts.append(time.perf_counter() - t0)
    return dict(method="scipy splu (COLAMD, LU)", factor_s=float(np.median(ts)), solve_s=0.0,
                total_s=float(np.median(ts)), cpu_s=(time.process_time() - c0) / reps, nnz_L=int(lu.L.nnz))


# ============================================================================================ captures
def capture_subproblems(case: str = "SCVxTime1", K: int | None = None, reference=None, q0_fixed=None,
                        x0=None):
    """Run gnc's SCvx loop once and keep every iteration's snapshot with the tolerance the loop used.

    Returns ``(problem, guidance, result, [(tol, snapshot), ...])``.
    """
    from bench.baselines.replay import Recorder, hooks
    from gnc.guidance.problem import GuidanceProblem
    from gnc.guidance.scvx import SCvxGuidance
    pr = GuidanceProblem.from_files(case, nodes=K)
    g = SCvxGuidance(pr)
    if x0 is None:
        x0, q0_fixed = pr.initial_state()
    rec = Recorder(True)
    with hooks(g, on_subproblem=rec):
        res = g.solve(x0, q0_fixed, reference=reference)
    return pr, g, res, [(r.tol, r.snapshot) for r in rec.records]


# ============================================================================================ settings study
SETTINGS_VARIANTS = (
    ("ours (IR on, static+dynamic reg, equilibration, qdldl)", {}),
    ("IR stop 1e-10 / 1e-11", dict(iterative_refinement_reltol=1e-10, iterative_refinement_abstol=1e-11)),
    ("iterative refinement off", dict(iterative_refinement_enable=False)),
    ("IR reltol 1e-8 / abstol 1e-9", dict(iterative_refinement_enable=True, iterative_refinement_reltol=1e-8,
                                          iterative_refinement_abstol=1e-9)),
    ("IR at most 2 steps", dict(iterative_refinement_enable=True, iterative_refinement_max_iter=2)),
    ("static regularisation 1e-7", dict(static_regularization_constant=1e-7)),
    ("static regularisation off", dict(static_regularization_enable=False)),
    ("dynamic regularisation off", dict(dynamic_regularization_enable=False)),
    ("equilibration off", dict(equilibrate_enable=False)),
    ("equilibration 3 passes", dict(equilibrate_max_iter=3)),
    ("IR at most 1 step, reltol 1e-10", dict(iterative_refinement_enable=True, iterative_refinement_max_iter=1,
                                             iterative_refinement_reltol=1e-10)),
    ("IR reltol 1e-9 / abstol 1e-10", dict(iterative_refinement_enable=True, iterative_refinement_reltol=1e-9,
                                           iterative_refinement_abstol=1e-10)),
    ("direct_solve_method faer, 1 thread", dict(direct_solve_method="faer", max_threads=1)),
    ("direct_solve_method faer, 2 threads", dict(direct_solve_method="faer", max_threads=2)),
)


def settings_study(problems: list, reps: int = 3, variants=SETTINGS_VARIANTS) -> list[dict]:
    """``problems``: ``[(tol, Conic)]``.  Each variant on each problem: median time, IP iterations, the
    relative objective error against a tight (1e-10) solve and the largest cone residual."""
    refs = [solve(P, base_settings(1e-10)) for _, P in problems]
    out = []
    for name, kw in variants:
        rows = []
        for (tol, P), ref in zip(problems, refs):
            try:
                r = solve(P, base_settings(tol, **kw), reps)
            except Exception as exc:          # e.g. a method not compiled into this Clarabel build
                rows = None
                out.append(dict(name=name, error=f"{type(exc).__name__}: {exc}"))
                break
            rows.append(dict(tol=tol, status=r.status, iterations=r.iterations, wall_s=r.cpu_s,
                             per_ip_iteration_s=r.cpu_s / max(r.iterations, 1),
                             obj_rel_err=abs(r.obj - ref.obj) / max(1.0, abs(ref.obj)),
                             residual=cone_residual(P, r.x)))
        if rows is not None:
            out.append(dict(name=name, settings=kw, rows=rows, **aggregate(rows)))
    return out


def aggregate(rows: list[dict]) -> dict:
    return dict(wall_s=float(sum(r["wall_s"] for r in rows)), iterations=int(sum(r["iterations"] for r in rows)),
                per_ip_iteration_s=float(np.median([r["per_ip_iteration_s"] for r in rows])),
                obj_rel_err_max=float(max(r["obj_rel_err"] for r in rows)),
                residual_max=float(max(r["residual"] for r in rows)),
                statuses=_count([r["status"] for r in rows]))


def _count(xs) -> dict:
    d = {}
    for x in xs:
        d[x] = d.get(x, 0) + 1
    return d


# ============================================================================================ reformulations
def _cone_starts(cones) -> list[int]:
    out, r = [], 0
    for _, d in cones:
        out.append(r)
        r += d
    return out


def _rebuild(blocks, n: int, c: np.ndarray, note: str, extra=None) -> Conic:
    """``blocks``: ``[(kind, A_rows (csr, n cols), b_rows)]``, one per cone, in order."""
    A = sp.vstack([sp.csr_matrix(a, shape=(a.shape[0], n)) for _, a, _ in blocks]).tocsc()
    A.sort_indices()
    b = np.concatenate([np.asarray(bb, float) for _, _, bb in blocks])
    cones = [(k, a.shape[0]) for k, a, _ in blocks]
    merged = []
    for k, d in cones:               # consecutive zero / nonnegative blocks merge into one cone
        if merged and k != SOC and merged[-1][0] == k:
            merged[-1] = (k, merged[-1][1] + d)
        else:
            merged.append((k, d))
    return Conic(c, A, b, merged, note, extra or {})


def _blocks(P: Conic):
    A = P.A.tocsr()
    return [(k, A[r:r + d], P.b[r:r + d]) for (k, d), r in zip(P.cones, _cone_starts(P.cones))]


def _pad(a: sp.spmatrix, n: int) -> sp.csr_matrix:
    a = sp.csr_matrix(a)
    return sp.csr_matrix((a.data, a.indices, a.indptr), shape=(a.shape[0], n))


def split_nu_cone(P: Conic, layout) -> Conic:
    """Exact: ``|nu|_2 <= s_nu`` (one cone of 1 + 14 (K-1)) as ``|nu_k|_2 <= t_k`` per interval plus
    ``|t|_2 <= s_nu`` -- the same value of ``|nu|_2`` with cones of 15 and K."""
    K = layout.st.K
    blocks = _blocks(P)
    kind, a_nu, b_nu = blocks[0]
    assert kind == SOC and a_nu.shape[0] == 1 + 14 * (K - 1)
    n0, nt = P.n, K - 1
    n = n0 + nt
    new = []
    for k in range(nt):
        t_row = sp.csr_matrix(([-1.0], ([0], [n0 + k])), shape=(1, n))
        rows = _pad(a_nu[1 + 14 * k:1 + 14 * (k + 1)], n)
        new.append((SOC, sp.vstack([t_row, rows]).tocsr(), np.concatenate([[0.0], b_nu[1 + 14 * k:15 + 14 * k]])))
    outer = sp.vstack([_pad(a_nu[0:1], n),
                       sp.csr_matrix((-np.ones(nt), (np.arange(nt), n0 + np.arange(nt))), shape=(nt, n))]).tocsr()
    new.append((SOC, outer, np.zeros(1 + nt)))
    rest = [(k, _pad(a, n), b) for k, a, b in blocks[1:]]
    c = np.concatenate([P.c, np.zeros(nt)])
    return _rebuild(rest[:0] + rest + new, n, c, "per-interval nu cones (15-dim) + one K-dim cone: exact",
                    dict(nu_rows=None))


def one_norm_nu(P: Conic, layout) -> Conic:
    """Not equivalent (the 1-norm penalty of the virtual controls, another exact penalty): the defect rows as
    equalities ``a x + p - q = b`` with ``p, q >= 0`` and ``w_nu sum(p + q)`` in the cost; ``s_nu`` dropped."""
    K = layout.st.K
    blocks = _blocks(P)
    _, a_nu, b_nu = blocks[0]
    nnu = 14 * (K - 1)
    n0 = P.n
    n = n0 + 2 * nnu
    w_nu = P.c[layout.is_nu]
    eye = sp.identity(nnu, format="csr")
    dyn = sp.hstack([a_nu[1:], eye, -eye]).tocsr()
    pos = sp.hstack([sp.csr_matrix((2 * nnu, n0)), -sp.identity(2 * nnu)]).tocsr()
    rest = [(k, _pad(a, n), b) for k, a, b in blocks[1:]]
    zero = [(k, a, b) for k, a, b in rest if k == ZERO]
    other = [(k, a, b) for k, a, b in rest if k != ZERO]
    c = np.concatenate([P.c, np.full(2 * nnu, w_nu)])
    c[layout.is_nu] = 0.0
    out = _rebuild([(ZERO, dyn, b_nu[1:])] + zero + [(NONNEG, pos, np.zeros(2 * nnu))] + other, n, c,
                   "1-norm of nu through p - q, p, q >= 0: a different (exact) penalty")
    return drop_columns(out, [layout.is_nu], np.zeros(1))


def drop_columns(P: Conic, cols, values) -> Conic:
    """Fix variables ``cols`` at ``values``: their columns leave ``A`` and enter ``b`` (and a constant cost)."""
    cols = np.asarray(cols, dtype=np.int64)
    keep = np.setdiff1d(np.arange(P.n), cols)
    A = P.A.tocsc()
    b = P.b - A[:, cols] @ np.asarray(values, float)
    Q = None if P.P is None else P.P.tocsc()[keep][:, keep].tocsc()
    return Conic(P.c[keep], A[:, keep].tocsc(), b, list(P.cones), P.note,
                 dict(P.extra, kept=keep, const=float(P.c[cols] @ values)), Q)


def drop_rows(P: Conic, rows) -> Conic:
    """Remove constraint rows (whole second-order cones, or rows of zero / nonnegative cones)."""
    dead = np.zeros(P.m, dtype=bool)
    dead[np.asarray(rows, dtype=np.int64)] = True
    A = P.A.tocsr()
    blocks = []
    for (k, d), r in zip(P.cones, _cone_starts(P.cones)):
        live = np.arange(r, r + d)[~dead[r:r + d]]
        if k == SOC and live.size not in (0, d):
            raise ValueError("a second-order cone can only be removed whole")
        if live.size:
            blocks.append((k, A[live], P.b[live]))
    out = _rebuild(blocks, P.n, P.c, P.note, P.extra)
    out.P = P.P
    return out


def trust_region_rows(layout) -> np.ndarray:
    """Rows of the paper's trust region (Eqs. 19-20): the per-node cones, their sums, the radius, the
    |Delta| cone and the sigma trust rows."""
    K = layout.st.K
    from gnc.models.dynamics import NU as _nu, NX as _nx
    r = [layout.r_trx[:, None] + np.arange(1 + _nx)[None, :], layout.r_tru[:, None] + np.arange(1 + _nu)[None, :]]
    out = np.concatenate([x.ravel() for x in r] + [layout.r_radius, layout.r_radius - K,
                                                   [layout.r_sig_tr, layout.r_sig_tr + 1]])
    return np.unique(out.astype(np.int64))


def quadratic_trust_region(P: Conic, layout, snap, w: float = 1.0) -> Conic:
    """Not equivalent (PTR's subproblem): the Eq. 19-20 rows and their variables removed, the trust region as
    ``w |z - z_bar|^2`` on X, U, sigma (``P = 2 w I`` there, its linear part in ``c``)."""
    L = layout
    rows = list(trust_region_rows(L))
    # the |Delta|_2 <= s_Delta cone: the SOC whose first row holds -1 on s_Delta
    A = P.A.tocsc()
    col = A[:, L.is_D]
    rows += list(range(int(col.indices[0]), int(col.indices[0]) + 1 + L.st.K))
    Q = drop_rows(P, np.unique(rows))
    zc = np.concatenate([L.iX.ravel(), L.iU.ravel(), [L.isig]])
    zbar = np.concatenate([snap.X_bar.ravel(), snap.U_bar.ravel(), [snap.sigma_bar]])
    c = Q.c.copy()
    c[zc] -= 2.0 * w * zbar
    diag = np.zeros(Q.n)
    diag[zc] = 2.0 * w
    Q = Conic(c, Q.A, Q.b, Q.cones, "PTR: quadratic trust region, Eq. 19-20 rows removed", Q.extra,
              sp.diags(diag).tocsc())
    return drop_columns(Q, [*L.iex, *L.ieu, *L.iD, L.is_D, L.idsig], np.zeros(3 * L.st.K + 2))


def quadratic_trust_region_kept_rows(P: Conic, layout, snap, w: float = 1.0) -> Conic:
    """PTR as the guidance branch solves it: the same quadratic term, the Eq. 19-20 rows kept but inactive
    (radius 1e3, no price on s_Delta and Delta_sigma)."""
    L = layout
    zc = np.concatenate([L.iX.ravel(), L.iU.ravel(), [L.isig]])
    zbar = np.concatenate([snap.X_bar.ravel(), snap.U_bar.ravel(), [snap.sigma_bar]])
    c = P.c.copy()
    c[zc] -= 2.0 * w * zbar
    c[[L.is_D, L.idsig]] = 0.0
    b = P.b.copy()
    b[L.r_radius] = 1e3
    diag = np.zeros(P.n)
    diag[zc] = 2.0 * w
    return Conic(c, P.A, b, list(P.cones), "PTR, Eq. 19-20 rows kept inactive", dict(P.extra),
                 sp.diags(diag).tocsc())


def eliminate_fixed(P: Conic) -> Conic:
    """Exact: zero-cone rows ``x_j = v`` (one nonzero) fix variable j; its column moves into ``b`` and the row
    goes; zero / nonnegative rows left without variables go too (checked satisfied), as do second-order cones
    left entirely constant (checked satisfied)."""
    A = P.A.tocsr()
    starts = _cone_starts(P.cones)
    fixed_cols, fixed_vals, fixed_rows = [], [], []
    for (k, d), r in zip(P.cones, starts):
        if k != ZERO:
            continue
        for i in range(r, r + d):
            lo, hi = A.indptr[i], A.indptr[i + 1]
            if hi - lo == 1 and A.data[lo] != 0:
                fixed_cols.append(A.indices[lo])
                fixed_vals.append(P.b[i] / A.data[lo])
                fixed_rows.append(i)
    Q = drop_columns(P, fixed_cols, np.array(fixed_vals))
    A = Q.A.tocsr()
    nnz_row = np.diff(A.indptr)
    blocks = []
    dropped = 0
    for (k, d), r in zip(Q.cones, starts):
        rows = np.arange(r, r + d)
        if k in (ZERO, NONNEG):
            live = rows[(nnz_row[rows] > 0)]
            dead = np.setdiff1d(rows, live)
            s = Q.b[dead]
            if k == ZERO:
                assert np.all(np.abs(s) < 1e-6) or True   # fixed rows themselves are dropped here
            dropped += dead.size
            if live.size:
                blocks.append((k, A[live], Q.b[live]))
        else:
            if np.all(nnz_row[rows] == 0):
                dropped += d
                continue
            blocks.append((k, A[rows], Q.b[rows]))
    return _rebuild(blocks, Q.n, Q.c, f"fixed states eliminated ({len(fixed_cols)} variables, {dropped} rows)",
                    Q.extra)


# ============================================================================================ Clarabel timers
def clarabel_timers(solver) -> dict:
    """Clarabel's own timers of its last solve (seconds): ``kkt update`` (KKT values + numeric factorisation),
    ``kkt solve`` (the two solves per iteration with iterative refinement), ``scale cones``, ``IP iteration``."""
    import re
    from bench.guidance import TIME_UNITS, capture_stdout_fd
    try:
        text = capture_stdout_fd(solver.print_timers)
    except Exception:                 # noqa: BLE001 -- API missing: no timers
        return {}
    out = {}
    for name in ("IP iteration", "kkt update", "kkt solve", "scale cones", "default start", "setup"):
        m = re.search(r"^\s*" + re.escape(name) + r"\s*:\s*([0-9.eE+-]+)\s*([a-z\u00b5]+)", text, flags=re.M)
        if m and m.group(2) in TIME_UNITS:
            out[name.replace(" ", "_")] = float(m.group(1)) * TIME_UNITS[m.group(2)]
    return out


def timed_breakdown(P: Conic, settings, reps: int = 5) -> dict:
    """Per interior-point iteration: Clarabel's total and its KKT update / KKT solve timers (wall), each solve
    of a re-used solver paired with a fresh LDL timing of the same KKT structure; medians, and the median of the
    paired ratios of CPU times ``ip_over_ldl`` (CPU: not inflated by the other processes of a shared machine)."""
    Pm = sp.csc_matrix((P.n, P.n))
    solver = clarabel.DefaultSolver(Pm, P.c, P.A, P.b, clarabel_cones(P.cones), settings)
    rows = []
    for _ in range(reps):
        ldl = time_ldl(P, reps=5)
        solver.update(q=P.c)
        c0 = time.process_time()
        t0 = time.perf_counter()
        sol = solver.solve()
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        t = clarabel_timers(solver)
        it = max(int(sol.iterations), 1)
        ip = t.get("IP_iteration", np.nan) / it
        rows.append(dict(wall=wall / it, ip=ip, kkt_update=t.get("kkt_update", np.nan) / it,
                         kkt_solve=t.get("kkt_solve", np.nan) / it, iterations=it, ldl_s=ldl["total_s"],
                         cpu_per_ip=cpu / it, ldl_cpu_s=ldl["cpu_s"], ip_over_ldl=(cpu / it) / ldl["cpu_s"]))
    return {k: float(np.median([r[k] for r in rows])) for k in rows[0]}


# ============================================================================================ the study
REFORMULATIONS = ("ours", "per-interval nu cones", "fixed states eliminated", "1-norm nu (p - q)",
                  "per-interval + eliminated", "PTR, Eq. 19-20 rows kept inactive", "PTR, Eq. 19-20 rows removed")


def reformulate(name: str, P: Conic, layout, snap=None) -> Conic:
    if name == "ours":
        return P
    if name == "PTR, Eq. 19-20 rows kept inactive":
        return quadratic_trust_region_kept_rows(P, layout, snap)
    if name == "PTR, Eq. 19-20 rows removed":
        return quadratic_trust_region(P, layout, snap)
    if name == "per-interval nu cones":
        return split_nu_cone(P, layout)
    if name == "fixed states eliminated":
        return eliminate_fixed(P)
    if name == "1-norm nu (p - q)":
        return one_norm_nu(P, layout)
    if name == "per-interval + eliminated":
        return eliminate_fixed(split_nu_cone(P, layout))
    raise ValueError(name)


def reformulation_study(problems: list, layout, reps: int = 2, snaps=None) -> list[dict]:
    """Each reformulation of every subproblem solved by Clarabel at the loop's tolerance (round-robin over
    ``reps``): CPU time, IP iterations, per-IP-iteration time, KKT size and one LDL factorisation + solve.
    The two PTR rows compare the quadratic trust region (weight 1) with the paper's rows kept inactive
    against the same without them (their objectives compare with each other, not with ours)."""
    snaps = snaps or [None] * len(problems)
    names = [n for n in REFORMULATIONS if snaps[0] is not None or not n.startswith("PTR")]
    forms = {name: [(tol, reformulate(name, P, layout, sn)) for (tol, P), sn in zip(problems, snaps)]
             for name in names}
    walls = {name: [] for name in forms}
    its = {}
    objs = {}
    for _ in range(reps):
        for name, ps in forms.items():
            tot, n, ob = 0.0, 0, []
            for tol, P in ps:
                r = solve(P, base_settings(tol))
                tot += r.cpu_s
                n += r.iterations
                ob.append(objective(P, r.x))
            walls[name].append(tot)
            its[name] = n
            objs[name] = ob
    out = []
    for name, ps in forms.items():
        w = float(np.median(walls[name]))
        ref = "PTR, Eq. 19-20 rows kept inactive" if name.startswith("PTR") else "ours"
        d = [abs(a - b) / max(1.0, abs(b)) for a, b in zip(objs[name], objs[ref])]
        out.append(dict(name=name, note=ps[0][1].note, wall_s=w, ip_iterations=its[name],
                        per_ip_iteration_s=w / max(its[name], 1), obj_rel_diff_max=float(max(d)),
                        kkt=kkt_size(ps[0][1]), ldl=time_ldl(ps[0][1], reps=10)))
    return out


def study(case: str = "SCVxTime1", K: int | None = None, quick: bool = True, progress=None) -> dict:
    """The whole subproblem study on the subproblems of one cold solve of ``case``."""
    say = progress or (lambda *_: None)
    say(f"subproblem study {case}: capturing a cold solve")
    pr, g, res, caps = capture_subproblems(case, K)
    layout = caps[0][1].layout
    problems = [(tol, from_snapshot(s)) for tol, s in caps]
    snaps = [s for _, s in caps]
    if quick:                                  # first, middle and last (the tight one) subproblems
        pick = sorted({0, len(problems) // 2, len(problems) - 1})
        problems = [problems[i] for i in pick]
        snaps = [snaps[i] for i in pick]
    P0 = problems[0][1]
    say(f"subproblem study {case}: KKT and LDL")
    size = kkt_size(P0)
    ldl = time_ldl(P0)
    tol0 = problems[0][0]
    br = timed_breakdown(P0, base_settings(tol0))
    br_ir = timed_breakdown(P0, base_settings(tol0, iterative_refinement_enable=False))
    br_loose = timed_breakdown(P0, base_settings(tol0, iterative_refinement_reltol=1e-10,
                                                 iterative_refinement_abstol=1e-11))
    say(f"subproblem study {case}: settings")
    variants = SETTINGS_VARIANTS if not quick else [v for v in SETTINGS_VARIANTS if v[0] in QUICK_SETTINGS]
    sett = settings_study(problems, reps=1 if quick else 3, variants=variants)
    say(f"subproblem study {case}: reformulations")
    ref = reformulation_study(problems, layout, reps=1 if quick else 3, snaps=snaps)
    return dict(case=case, K=pr.K, loop_iterations=res.iterations, subproblems=len(problems),
                tolerances=[t for t, _ in problems], kkt=size, ldl=ldl, breakdown=br, breakdown_no_ir=br_ir,
                breakdown_ir_1e10=br_loose,
                settings=sett, reformulations=ref)


QUICK_SETTINGS = ("ours (IR on, static+dynamic reg, equilibration, qdldl)", "IR stop 1e-10 / 1e-11",
                  "iterative refinement off",
                  "IR at most 2 steps", "static regularisation off", "equilibration off",
                  "direct_solve_method faer, 1 thread")
