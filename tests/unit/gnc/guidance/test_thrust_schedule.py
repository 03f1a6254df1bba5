"""Per-node thrust bounds (gnc.guidance.thrust_schedule): the floor on lit nodes, T ~ 0 on coasts, the SOCP's
pattern untouched, and the paper's numbers exactly when no schedule is set."""
from __future__ import annotations

import numpy as np
import pytest

from gnc.guidance.problem import GuidanceProblem, constraint_violations, thrust_floor_n
from gnc.guidance.scvx import SCvxGuidance
from gnc.guidance.socp import new_values
from gnc.guidance.thrust_schedule import (COAST_THRUST_FRACTION, ThrustSchedule, coast_windows,
                                          write_thrust_bounds)
from gnc.models.dynamics import I_R

K = 12


@pytest.fixture(scope="module", params=["LosslessTime2", "SCVxTime2"])
def problem(request):
    return GuidanceProblem.from_files(request.param, nodes=K)


def _ref(problem):
    x0, _ = problem.initial_state()
    X = np.repeat(x0[None, :], K, axis=0)
    X[:, I_R] = np.linspace(25e3, 0.0, K)        # the floor's back pressure changes along the descent
    return X


def _layout(problem):
    from gnc.guidance.socp import build_layout
    return build_layout(problem.structure(False), problem.consts)


def test_windows_are_the_runs_of_coast_nodes():
    assert coast_windows(np.array([0, 1, 1, 0, 0, 1, 1])) == [(1, 3), (5, 7)]
    s = ThrustSchedule.burns_and_coasts(K, [(3, 5), (8, 10)])
    assert s.windows == [(3, 5), (8, 10)] and np.all(s.lit + s.coast == 1.0)
    with pytest.raises(ValueError):
        ThrustSchedule.burns_and_coasts(K, [(5, 3)])
    with pytest.raises(ValueError):
        ThrustSchedule(np.ones(K), np.ones(K))


def test_no_schedule_writes_the_paper_bounds_exactly(problem):
    """Without a schedule the bounds are Eq. 12 / 18's (T_min, T_max): bit for bit what the layout starts with."""
    L = _layout(problem)
    _, b, _ = new_values(L)
    b0 = b.copy()
    lo = np.empty(K)
    problem.thrust_schedule = None
    write_thrust_bounds(problem, _ref(problem), lo, b, L)
    assert np.array_equal(b, b0)
    assert np.all(lo == problem.consts.t_min_hat)


def test_lit_nodes_get_the_floor_and_coasts_the_off_bound(problem):
    L = _layout(problem)
    _, b, _ = new_values(L)
    X = _ref(problem)
    s = ThrustSchedule.burns_and_coasts(K, [(4, 7)])
    problem.thrust_schedule = s
    try:
        lo = np.empty(K)
        write_thrust_bounds(problem, X, lo, b, L)
        du, eng = problem.scaling.u, problem.vehicle.engine
        floor = thrust_floor_n(problem, X)
        # the net floor T_vac,min - A_e P(h): larger higher up, where the back pressure is lower
        assert np.all(np.diff(floor[:4]) < 0) and floor[0] < eng.thrust_vac_min_n
        assert np.allclose(lo * du, floor)
        assert np.all(floor[4:7] == 0.0) and np.all(floor[[0, 1, 2, 3, 7, 8]] > 10e3)
        hi = b[L.r_thi] * du
        assert np.allclose(hi[4:7], COAST_THRUST_FRACTION * eng.thrust_max_n)
        assert np.allclose(np.delete(hi, [4, 5, 6]), eng.thrust_max_n)
        # switching back to no schedule restores the paper's upper bounds (b persists between solves)
        problem.thrust_schedule = None
        write_thrust_bounds(problem, X, lo, b, L)
        assert np.allclose(b[L.r_thi] * du, eng.thrust_max_n)
        # the schedule passed to the call (SCvxGuidance.solve(thrust_schedule=)) writes the same bounds
        lo2, b2 = np.empty(K), b.copy()
        write_thrust_bounds(problem, X, lo2, b2, L, s)
        assert np.allclose(lo2 * du, floor) and np.allclose(b2[L.r_thi] * du, hi)
    finally:
        problem.thrust_schedule = None


def test_a_scheduled_solve_coasts_where_told_and_burns_at_or_above_the_floor_elsewhere():
    """The fixed-pattern SOCP with a burn-coast-burn schedule: the plan is T ~ 0 on the window and at least
    the floor on every other node, and the acceptance checks measure it against the same schedule."""
    pr = GuidanceProblem.from_files("LosslessTime2", nodes=20)
    sol = SCvxGuidance(pr)
    x0, q0f = pr.initial_state()
    pattern = None
    for sched in (ThrustSchedule.burns_and_coasts(20, [(7, 10)]), ThrustSchedule.lit_throughout(20)):
        r = sol.solve(x0, q0f, thrust_schedule=sched)      # this solve's schedule; the problem is not modified
        assert pr.thrust_schedule is None
        inst = sol._instances[q0f]
        pattern = pattern if pattern is not None else (inst.layout.indptr.copy(), inst.layout.indices.copy())
        assert np.array_equal(inst.layout.indptr, pattern[0]) and np.array_equal(inst.layout.indices, pattern[1])
        assert r.converged, r.message
        T = np.linalg.norm(r.U, axis=1)
        floor = thrust_floor_n(pr, r.X, sched)
        lit = sched.lit > 0
        assert np.all(r.Gamma[lit] >= floor[lit] - 200.0)     # the floor at the last reference altitude
        assert np.all(T[~lit] <= COAST_THRUST_FRACTION * pr.vehicle.engine.thrust_max_n + 1.0)
        v = constraint_violations(pr, r.X, r.U, r.Gamma, sched)
        assert v["thrust_min"] <= 200.0 and v["thrust_max"] <= 1.0
        if not lit.all():       # the coast's T ~ 0 measured against the problem's own bounds: below no floor
            assert constraint_violations(pr, r.X, r.U, r.Gamma)["thrust_max"] <= 1.0


def test_a_hold_band_keeps_the_first_nodes_magnitude_and_never_crosses_the_floor():
    pr = GuidanceProblem.from_files("SCVxTime2", nodes=K)
    L = _layout(pr)
    _, b, _ = new_values(L)
    X = _ref(pr)
    prev = np.full(K, 200e3)
    prev[1] = 5e3                                        # below the floor: the band cannot take the plan under it
    s = ThrustSchedule.lit_throughout(K).hold(3, prev, 0.05)
    assert np.all(s.band_lo[3:] == 0.0) and np.all(np.isinf(s.band_hi[3:]))
    pr.thrust_schedule = s
    try:
        lo = np.empty(K)
        write_thrust_bounds(pr, X, lo, b, L)
        du = pr.scaling.u
        hi = b[L.r_thi] * du
        floor = ThrustSchedule.lit_throughout(K).floor_n(pr, X)
        assert lo[0] * du == pytest.approx(190e3) and hi[0] == pytest.approx(210e3)
        assert lo[1] * du == pytest.approx(floor[1]) and hi[1] == pytest.approx(floor[1])     # pinned at the floor
        assert np.allclose(lo[3:] * du, floor[3:]) and np.allclose(hi[3:], pr.vehicle.engine.thrust_max_n)
        assert np.allclose(s.ceiling_n(pr, X), hi) and np.allclose(s.floor_n(pr, X), lo * du)
    finally:
        pr.thrust_schedule = None
