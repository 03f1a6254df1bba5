"""gnc.guidance.backend: the buffer update of a re-used solver, and the measured option of refinement_enabled:
the paper loop's subproblems solved without iterative refinement are still solved to the interior-point
tolerance: Solved, feasible to it, and the objective of the refined solve up to what the feasibility tolerance
is worth under the virtual-control penalty (a defect residual r costs w_nu r)."""
import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from gnc.guidance.backend import refinement_enabled
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.scvx import SCvxGuidance
from gnc.guidance.socp import NONNEG, ZERO


def cone_violation(snap, x) -> float:
    """Largest violation of ``b - A x`` in the layout's cones (scaled units)."""
    L = snap.layout
    A = sp.csc_matrix((snap.data, L.indices, L.indptr), shape=(L.m, L.n))
    s, worst, r = snap.b - A @ x, 0.0, 0
    for kind, d in L.cones:
        w = s[r:r + d]
        worst = max(worst, float(np.max(np.abs(w))) if kind == ZERO else float(max(0.0, -np.min(w)))
                    if kind == NONNEG else float(max(0.0, np.linalg.norm(w[1:]) - w[0])))
        r += d
    return worst


def captured(case: str):
    """The first and the last subproblems of a cold solve (K = 10), with the tolerance the loop used."""
    pr = GuidanceProblem.from_files(case, nodes=10)
    g = SCvxGuidance(pr)
    seen = []
    g.on_subproblem = lambda it, snap, tol, sub: seen.append((tol, snap()))
    x0, q0 = pr.initial_state()
    g.solve(x0, q0)
    return pr, [seen[0], seen[-1]]


@pytest.mark.parametrize("case", ["SCVxTime1", "LosslessMass2"])
def test_unrefined_paper_subproblem_matches_the_refined_one(case):
    pr, subs = captured(case)
    assert pr.settings.algorithm == "paper"
    for tol, snap in subs:
        assert refinement_enabled("paper", tol) and refinement_enabled("ptr", tol)
        inst = snap.instance
        inst.refinement = dict(iterative_refinement_enable=False)
        inst.solver = None
        plain = snap.solve_clarabel(tol)
        x_plain, obj_plain, st_plain = np.array(plain.x), plain.obj_val, str(plain.status)
        inst.refinement = {}
        inst.solver = None
        refined = snap.solve_clarabel(tol)
        assert st_plain == "Solved", (tol, st_plain)          # the refined one may stall (InsufficientProgress)
        v_plain, v_ref = cone_violation(snap, x_plain), cone_violation(snap, np.array(refined.x))
        assert v_plain <= 10 * tol * max(1.0, float(np.max(np.abs(snap.b))))
        w_nu = float(snap.c[snap.layout.is_nu])
        assert abs(obj_plain - refined.obj_val) <= 10 * tol * max(1.0, abs(refined.obj_val)) + 2 * w_nu * max(
            v_plain, v_ref)


def test_buffer_update_hands_clarabel_the_same_numbers():
    """SolverInstance.solve passes A.data, b, c as buffers (memoryview): after a corrupting update the re-used
    solver gets exactly the assembled numbers back -- the same solution to the bit as the numpy-array update."""
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=10)
    g = SCvxGuidance(pr)
    x0, q0 = pr.initial_state()
    snap = g.first_subproblem(x0, q0)
    inst = snap.instance
    inst.solve(60.0, 1e-6)                                      # set up; the next solves are updates
    inst.solver.update(A=inst.data * 1.01, b=inst.b * 0.5)
    via_buffers = inst.solve(60.0, 1e-6)
    inst.solver.update(A=inst.data * 1.01, b=inst.b * 0.5)
    inst.solver.update(q=inst.c, A=inst.data, b=inst.b, settings=inst.settings)
    via_arrays = inst.solver.solve()
    assert inst.setups == 1 and str(via_buffers.status) == "Solved"
    assert np.array_equal(np.array(via_buffers.x), np.array(via_arrays.x))


def test_a_cold_solve_is_the_same_after_other_solves_on_the_same_instance():
    # Clarabel carries state from one solve to the next through its data updates (without the reset here:
    # 29 then 28 iterations and plans 51 m apart); a cold solve must not depend on what was solved before
    base = GuidanceProblem.from_files("LosslessTime2", nodes=15)
    sc = dataclasses.replace(base.scenario, q_max_pa=3000.0)                 # the flight software's Eq. 10
    s = dataclasses.replace(base.settings, stc_continuation_ratio=0.0, max_iterations=40)
    pr = GuidanceProblem(base.vehicle, base.env, sc, s, base.case, 15)
    g = SCvxGuidance(pr)
    x0, q0 = pr.initial_state()
    first = g.solve(x0, q0, budget_s=1e3)
    other = x0.copy()
    other[1:4] += (1500.0, 800.0, -600.0)                  # another start, solved in between
    g.solve(other, q0, budget_s=1e3)
    again = g.solve(x0, q0, budget_s=1e3)
    assert again.iterations == first.iterations
    np.testing.assert_array_equal(again.X, first.X)
    np.testing.assert_array_equal(again.U, first.U)


@pytest.mark.parametrize("algorithm", ["paper", "ptr"])
def test_the_solver_set_up_from_lists_is_the_one_set_up_from_scipy(algorithm):
    # SolverInstance hands Clarabel's constructor lists (CscLists): the same problem to the bit as the scipy
    # matrices -- the same solution, iterations and objective
    import clarabel

    from gnc.guidance.backend import CscLists

    base = GuidanceProblem.from_files("SCVxTime1", nodes=10)
    pr = GuidanceProblem(base.vehicle, base.env, base.scenario,
                         dataclasses.replace(base.settings, algorithm=algorithm), base.case, 10)
    g = SCvxGuidance(pr)
    x0, q0 = pr.initial_state()
    inst = g.first_subproblem(x0, q0).instance
    inst.set_ptr_weight(0.7)
    ref = clarabel.DefaultSolver(inst.P, inst.c, inst.A, inst.b, inst.cones, inst.settings).solve()
    lists = clarabel.DefaultSolver(CscLists(inst.P).with_data(inst.P.data), inst.c.tolist(),
                                   CscLists(inst.A).with_data(inst.data), inst.b.tolist(), inst.cones,
                                   inst.settings).solve()
    inst.solver = None
    for sol in (lists, inst.solve(60.0)):
        assert str(sol.status) == str(ref.status) == "Solved"
        assert sol.iterations == ref.iterations and sol.obj_val == ref.obj_val
        for k in ("x", "s", "z"):
            assert np.array_equal(np.array(getattr(sol, k)), np.array(getattr(ref, k))), k
