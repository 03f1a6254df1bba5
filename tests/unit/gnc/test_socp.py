"""SOCP layout and assembly: one fixed CSC pattern, cones consistent with rows, the STC linearisation (Eq. 17)
against finite differences of Eq. 10."""
import numpy as np
import pytest

from gnc.guidance.cases import CASES, get_case
from gnc.guidance.problem import GuidanceProblem, stc_linearisation
from gnc.guidance.scvx import SCvxGuidance
from gnc.guidance.socp import NONNEG, SOC, ZERO, build_layout
from gnc.models.atmosphere import us76


def test_case_names_are_table1():
    assert len(CASES) == 16
    assert get_case("SCVxTime 1").name == "SCVxTime1"
    assert get_case("losslesshybrid2").lossless and get_case("LosslessHybrid2").cost == "Hybrid"
    with pytest.raises(ValueError, match="unknown case"):
        get_case("SCVxFuel1")


@pytest.mark.parametrize("name", ["SCVxTime1", "LosslessThrust2", "SCVxHybrid1"])
@pytest.mark.parametrize("q0_fixed", [False, True])
def test_layout_is_consistent(name, q0_fixed):
    pr = GuidanceProblem.from_files(name, nodes=8)
    L = build_layout(pr.structure(q0_fixed), pr.consts)
    assert sum(d for _k, d in L.cones) == L.m
    assert L.indptr[-1] == L.indices.size == L.data0.size
    # every variable appears in some row (no free, unbounded columns)
    assert np.all(np.diff(L.indptr) > 0)
    # dynamics blocks of every interval point into distinct data slots
    slots = np.concatenate([L.pA.ravel(), L.pBm.ravel(), L.pBp.ravel(), L.pS.ravel()])
    assert np.unique(slots).size == slots.size
    assert L.n_init_rows == (14 if q0_fixed else 9)      # m, r, v, omega_y, omega_z (+ q, omega_x on re-plans)


def test_pattern_never_changes_across_iterations():
    """Assembly writes values only: indices/indptr are those of the layout after a whole solve."""
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=10)
    g = SCvxGuidance(pr)
    x0, q0_fixed = pr.initial_state()
    inst = g.instance(q0_fixed)
    indices, indptr = inst.A.indices.copy(), inst.A.indptr.copy()
    res = g.solve(x0, q0_fixed)
    assert res.iterations >= 2
    assert inst.setups == 1                     # one Clarabel setup, then updates only
    np.testing.assert_array_equal(inst.A.indices, indices)
    np.testing.assert_array_equal(inst.A.indptr, indptr)


def _h_alpha(x, q_max, cos_a):
    """Eq. 10 directly."""
    _T, _p, rho, _a = us76(x[1])
    v, q = x[4:7], x[7:11]
    q1, q2, q3, q4 = q
    xb = np.array([1 - 2 * (q2**2 + q3**2), 2 * (q1*q2 + q3*q4), 2 * (q1*q3 - q2*q4)])
    g = q_max - 0.5 * rho * v @ v
    c = xb @ v + cos_a * np.linalg.norm(v)
    return -min(g, 0.0) * c


def test_stc_linearisation_matches_finite_differences_of_eq10():
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=3)
    q = np.array([0.05, 0.3, -0.1, 0.94])
    q /= np.linalg.norm(q)
    x = np.concatenate([[9000.0, 8000.0, 10.0, -20.0, -700.0, 30.0, 400.0], q, [0.0, 0.0, 0.0]])
    X = np.vstack([x, x, x])
    X[2, 4:7] = [-50.0, 0.0, 0.0]                         # below Q_max: not triggered
    q_max, cos_a = pr.scenario.q_max_pa, np.cos(np.radians(5.0))
    atm = np.array([1.0, 0.0, 0.0, 1.0])
    dx = np.array(pr.scaling.x)
    coef, b, h = np.zeros((3, 8)), np.zeros(3), np.zeros(3)
    hs = pr.stc_scale
    stc_linearisation(X, atm, q_max, cos_a, hs, dx, coef, b, h)
    assert h[0] == pytest.approx(_h_alpha(x, q_max, cos_a) / hs, rel=1e-9) and h[0] > 0
    cols = [1, 4, 5, 6, 7, 8, 9, 10]
    for j, col in enumerate(cols):
        e = np.zeros(14)
        e[col] = 1e-6 * max(1.0, abs(x[col]))
        fd = (_h_alpha(x + e, q_max, cos_a) - _h_alpha(x - e, q_max, cos_a)) / (2 * e[col])
        assert coef[0, j] == pytest.approx(fd * dx[col] / hs, rel=1e-5, abs=1e-12), col
    # the row reproduces h at the reference: coef . x_hat - b = h
    assert coef[0] @ (x[cols] / dx[cols]) - b[0] == pytest.approx(h[0], rel=1e-9)
    assert np.all(coef[2] == 0.0) and b[2] == 0.0 and h[2] == 0.0


def test_ptr_layout_drops_the_trust_rows_without_moving_the_optimum():
    """Under PTR the trust region is the quadratic cost: the paper's Eq. 19-20 rows (kept, radius 1e3 and
    unpriced) never bind, so the layout without them has the same optimum -- with 37 % fewer rows."""
    import dataclasses
    from gnc.guidance.socp import Structure

    def first(trust_rows):
        pr = GuidanceProblem.from_files("SCVxTime1", nodes=8)
        pr.settings = dataclasses.replace(pr.settings, algorithm="ptr")
        st = pr.structure
        pr.structure = lambda q0: dataclasses.replace(st(q0), trust_rows=trust_rows)
        g = SCvxGuidance(pr)
        x0, q0 = pr.initial_state()
        sp = g.first_subproblem(x0, q0)
        return sp.layout, sp.solve_clarabel(1e-7)

    (Lk, kept), (Ld, dropped) = first(True), first(False)
    assert GuidanceProblem.from_files("SCVxTime1", nodes=8).structure(False).trust_rows    # paper: kept
    assert "Solved" in str(kept.status) and "Solved" in str(dropped.status)
    assert Ld.m < 0.7 * Lk.m and Ld.n == Lk.n - 3 * 8 - 2 and Ld.is_D == Ld.idsig == -1
    assert float(dropped.obj_val) == pytest.approx(float(kept.obj_val), rel=1e-6, abs=1e-7)
    xk, xd = np.asarray(kept.x), np.asarray(dropped.x)
    # (the 1 % trust metric on T_x, gnc.guidance.trust.trust_metric, flattens the subproblem: one omega entry
    # and two T_x entries differ by up to 1.4e-4 scaled at a 1e-7 solve, with the objective equal to 1e-6)
    np.testing.assert_allclose(xd[Ld.iX], xk[Lk.iX], atol=3e-4)
    np.testing.assert_allclose(xd[Ld.iU], xk[Lk.iU], atol=3e-4)


def test_final_axial_thrust_rows_pin_the_lateral_thrust_of_the_last_node():
    import dataclasses
    from gnc.guidance.socp import ZERO, build_layout
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=5)
    base = pr.structure(False)
    L0 = build_layout(base, pr.consts)
    L1 = build_layout(dataclasses.replace(base, final_axial=True), pr.consts)
    assert L1.m == L0.m + 2 and L1.n == L0.n
    zero_rows = sum(d for kind, d in L1.cones if kind == ZERO)
    assert zero_rows == sum(d for kind, d in L0.cones if kind == ZERO) + 2
    A = np.zeros((L1.m, L1.n))
    for j in range(L1.n):
        for p in range(L1.indptr[j], L1.indptr[j + 1]):
            A[L1.indices[p], j] = L1.data0[p]
    for col in (L1.iU[-1, 1], L1.iU[-1, 2]):
        rows = np.nonzero(A[:, col])[0]
        assert any(np.count_nonzero(A[r]) == 1 and A[r, col] == 1.0 for r in rows)
