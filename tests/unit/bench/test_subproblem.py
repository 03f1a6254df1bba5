"""The subproblem study's restatements are what they claim: the exact ones have the same optimum as gnc's
own SOCP, the KKT structure has Clarabel's dimensions, and the per-IP-iteration figures are parsed."""
from __future__ import annotations

import numpy as np
import pytest

from bench.subproblem import (Conic, base_settings, clarabel_timers, cone_residual, eliminate_fixed, from_snapshot,
                              kkt_size, kkt_structure, one_norm_nu, solve, split_nu_cone, time_ldl)
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.scvx import SCvxGuidance
from gnc.guidance.socp import SOC


@pytest.fixture(scope="module")
def snap():
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=6)
    g = SCvxGuidance(pr)
    x0, q0 = pr.initial_state()
    return g.first_subproblem(x0, q0)


@pytest.fixture(scope="module")
def ours(snap):
    P = from_snapshot(snap)
    return P, solve(P, base_settings(1e-9))


def test_snapshot_data_is_what_gnc_solves(snap, ours):
    P, r = ours
    sol = snap.solve_clarabel(1e-9)
    assert r.status == "Solved" and str(sol.status) == "Solved"
    assert r.obj == pytest.approx(float(sol.obj_val), rel=1e-6, abs=1e-8)
    assert cone_residual(P, r.x) < 1e-7


@pytest.mark.parametrize("form", ["split", "eliminate", "split+eliminate"])
def test_exact_restatements_have_the_same_optimum(snap, ours, form):
    P, r = ours
    L = snap.layout
    Q = {"split": lambda: split_nu_cone(P, L), "eliminate": lambda: eliminate_fixed(P),
         "split+eliminate": lambda: eliminate_fixed(split_nu_cone(P, L))}[form]()
    rq = solve(Q, base_settings(1e-9))
    assert rq.status == "Solved"
    assert rq.obj + Q.extra.get("const", 0.0) == pytest.approx(r.obj, rel=1e-6, abs=1e-7)
    assert cone_residual(Q, rq.x) < 1e-7
    if form == "split":      # one 1 + 14 (K-1) cone became K-1 cones of 15 and one of K
        K = L.st.K
        dims = sorted(d for k, d in Q.cones if k == SOC)
        assert 1 + 14 * (K - 1) not in dims and dims.count(15) >= K - 1


def test_fixed_states_really_leave_the_problem(snap, ours):
    P, _ = ours
    Q = eliminate_fixed(P)
    n_fixed = len(snap.layout.init_states) + 13           # initial states + every final state but the mass
    assert P.n - Q.n == n_fixed
    assert Q.m < P.m


def test_one_norm_penalty_bounds_the_two_norm_one(snap, ours):
    """|nu|_1 >= |nu|_2: with the same weight the 1-norm problem's optimum cannot be below ours."""
    P, r = ours
    Q = one_norm_nu(P, snap.layout)
    rq = solve(Q, base_settings(1e-9))
    assert rq.status == "Solved"
    assert rq.obj + Q.extra.get("const", 0.0) >= r.obj - 1e-7


def test_kkt_structure_has_clarabels_dimensions(ours):
    P, _ = ours
    K = kkt_structure(P)
    big = sum(1 for k, d in P.cones if k == SOC and d > 4)
    assert K.shape == (P.n + P.m + 2 * big,) * 2
    assert np.all(K.tocoo().row <= K.tocoo().col)         # upper triangle only
    s = kkt_size(P)
    assert s["kkt_dim"] == K.shape[0] and s["nnz_A"] == P.A.nnz
    t = time_ldl(P, reps=2)
    assert t["total_s"] > 0 and t["nnz_L"] >= P.n + P.m


def test_timers_parse_a_solver():
    import clarabel
    import scipy.sparse as sp
    P = Conic(np.array([1.0]), sp.csc_matrix(np.array([[-1.0]])), np.array([-2.0]), [(1, 1)])
    s = clarabel.DefaultSolver(sp.csc_matrix((1, 1)), P.c, P.A, P.b, [clarabel.NonnegativeConeT(1)],
                               base_settings(1e-8))
    s.solve()
    t = clarabel_timers(s)
    assert t.get("IP_iteration", 0.0) > 0.0 and "kkt_update" in t


def test_inactive_trust_rows_can_go_under_a_quadratic_trust_region(snap, ours):
    """With the trust region as a quadratic cost, the paper's Eq. 19-20 rows (radius 1e3, unpriced) never bind:
    removing them and their variables leaves the optimum where it was."""
    from bench.subproblem import objective, quadratic_trust_region, quadratic_trust_region_kept_rows
    P, _ = ours
    L = snap.layout
    kept = quadratic_trust_region_kept_rows(P, L, snap, 1.0)
    gone = quadratic_trust_region(P, L, snap, 1.0)
    rk, rg = solve(kept, base_settings(1e-9)), solve(gone, base_settings(1e-9))
    assert rk.status == "Solved" and rg.status == "Solved"
    assert objective(gone, rg.x) == pytest.approx(objective(kept, rk.x), rel=1e-6, abs=1e-7)
    assert gone.m < kept.m - 14 * L.st.K and gone.n == kept.n - 3 * L.st.K - 2
