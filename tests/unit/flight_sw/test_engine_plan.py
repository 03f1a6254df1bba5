"""Plans the engine can fly (flight_sw.engine_plan): the schedule each re-plan gets from the engine's state, the
coast windows a relaxed plan yields, and the rule that no plan asks for an ignition that is not left."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from flight_sw.engine_plan import COAST_LENGTH_MARGIN, EngineAwareGuidance, choose_windows, held_nodes
from gnc.control.engine_switch import EngineLimits, EngineState, IgnitionManager
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.reference import cold_guess
from gnc.guidance.thrust_schedule import ThrustSchedule

K = 30
FLOOR = 40e3


def _state(lit=True, coasts=2, hold=3.0, coast_min=4.0, min_burn=2.2):
    return EngineState(lit=lit, hold_s=hold, coasts_max=coasts, coast_min_s=coast_min, min_burn_s=min_burn)


def _profile(low):
    """Thrust 300 kN except ``low`` = {node: thrust} (N)."""
    T = np.full(K, 300e3)
    for k, v in low.items():
        T[k] = v
    return T


def test_held_nodes_cover_the_hold_time():
    assert held_nodes(0.0, 58.0, K) == 1                   # node 0 only
    assert held_nodes(3.0, 58.0, K) == 2                   # nodes at 0 and 2 s
    assert held_nodes(4.0, 58.0, K) == 3
    assert held_nodes(1e3, 58.0, K) == K


def test_below_floor_runs_become_coast_windows_the_engine_can_fly():
    # sigma 58 s: 2 s per node.  Runs below the floor: 5-8 (8 s), 12 (2 s: shorter than a coast), 20-23 (8 s)
    T = _profile({**{k: 1e3 for k in range(5, 9)}, 12: 5e3, **{k: 10e3 for k in range(20, 24)}})
    floor = np.full(K, FLOOR)
    got = choose_windows(T, floor, 58.0, _state(coasts=2), k_held=2)
    assert got == [(5, 9), (20, 24)]
    # one relight left: the larger saving (the deeper coast 5-8) is kept
    assert choose_windows(T, floor, 58.0, _state(coasts=1), k_held=2) == [(5, 9)]
    # no relight left: no window at all
    assert choose_windows(T, floor, 58.0, _state(coasts=0), k_held=2) == []
    # a window may not start inside the held nodes (latency, minimum burn left)
    assert choose_windows(T, floor, 58.0, _state(coasts=2), k_held=7) == [(20, 24)]      # 7-8: 4 s < 4.4 s


def test_windows_respect_the_minimum_coast_and_the_burn_between_them():
    floor = np.full(K, FLOOR)
    dt = 58.0 / (K - 1)
    n_min = int(np.ceil(COAST_LENGTH_MARGIN * 4.0 / dt))
    T = _profile({k: 0.0 for k in range(10, 10 + n_min - 1)})         # one node short of a coast
    assert choose_windows(T, floor, 58.0, _state(), k_held=1) == []
    T = _profile({k: 0.0 for k in range(10, 10 + n_min)})
    assert choose_windows(T, floor, 58.0, _state(), k_held=1) == [(10, 10 + n_min)]
    # two windows one node apart: the burn between them is shorter than min_burn + a node -- only one kept
    T = _profile({**{k: 0.0 for k in range(5, 9)}, **{k: 0.0 for k in range(10, 14)}})
    assert len(choose_windows(T, floor, 58.0, _state(coasts=2), k_held=1)) == 1
    # the landing burn: a window never reaches the last two nodes
    T = _profile({k: 0.0 for k in range(22, K)})
    assert choose_windows(T, floor, 58.0, _state(), k_held=1) == [(22, K - 2)]


def test_an_engine_off_now_keeps_its_coast_until_it_may_relight():
    floor = np.full(K, FLOOR)
    T = _profile({0: 0.0, 1: 0.0, 2: 0.0})
    assert choose_windows(T, floor, 58.0, _state(lit=False, coasts=1), k_held=2) == [(0, 3)]
    # held longer than the relaxed plan's coast (minimum coast left): the window covers the held nodes
    assert choose_windows(T, floor, 58.0, _state(lit=False, coasts=1), k_held=5) == [(0, 5)]


def test_engine_state_counts_the_coasts_the_ignitions_allow():
    lim = EngineLimits(ignitions_max=3, min_burn_s=2.2, min_coast_s=2.2)
    m = IgnitionManager(lim)
    s = m.state(0.0, 0.0)                                   # before the first command: the lit start
    assert s.lit and s.coasts_max == 2 and s.hold_s == 0.0
    m.start(0.0, lit=True)
    s = m.state(1.0, 3.0)
    assert s.coasts_max == 2 and s.hold_s == pytest.approx(3.0)
    assert m.state(1.0, 0.5).hold_s == pytest.approx(1.2)   # the minimum burn left
    assert not m.decide(10.0, 0.0, FLOOR, coast_ahead_s=10.0, allow_shutdown=True)
    s = m.state(11.0, 0.5)
    assert not s.lit and s.coasts_max == 2 and s.hold_s == pytest.approx(1.2)     # minimum coast left
    assert m.decide(20.0, 2 * FLOOR, FLOOR, coast_ahead_s=0.0, allow_shutdown=True)
    assert m.decide(30.0, 0.0, FLOOR, 10.0, True) is False and m.decide(40.0, 2 * FLOOR, FLOOR, 0.0, True)
    s = m.state(50.0, 3.0)                                  # all three ignitions used: no coast left
    assert s.lit and s.coasts_max == 0 and not s.coast_allowed
    reserve = IgnitionManager(EngineLimits(ignitions_max=3, ignitions_reserve=1))
    reserve.start(0.0, lit=True)
    assert reserve.state(5.0, 3.0).coasts_max == 1


class _RecordingSolver:
    """A solver double: records the schedule of each solve, returns a plan with a coast in the middle."""

    def __init__(self, converged=True):
        self.problem = GuidanceProblem.from_files("LosslessTime2", nodes=K)
        self.seen = []
        self.converged = converged

    def solve(self, x0, q0_fixed=False, reference=None, budget_s=None, thrust_schedule="problem"):
        pr = self.problem
        assert pr.thrust_schedule is None             # the schedule comes with the solve, the problem stays as is
        sch = thrust_schedule
        self.seen.append(None if sch is None else (sch.lit.copy(), sch.coast.copy(), sch.band_lo.copy(),
                                                   sch.band_hi.copy()))
        X, U, sigma = cold_guess(np.asarray(x0, float), pr.final_state(), K, 58.0, pr.env.g0_m_s2,
                                 pr.vehicle.mass.dry_mass_kg, q0_fixed, pr.vehicle.engine.thrust_max_n)
        U[8:14] *= 0.0 if sch is None or sch.lit[10] == 0 else 1.0     # the relaxed plan coasts at 8-13
        X[-1, 0] = 8000.0 - 10.0 * len(self.seen)
        return SimpleNamespace(status="converged" if self.converged else "max-iterations", X=X, U=U,
                               sigma_s=sigma, Gamma=np.linalg.norm(U, axis=1), t_s=np.linspace(0, sigma, K),
                               final_mass_kg=float(X[-1, 0]), message="", iterations=1)


def test_lit_with_no_relight_left_is_planned_lit_at_the_floor_on_every_node():
    """The rule of issue 13: a plan never asks for a relight that is not left -- with none, one solve with the
    floor on every node (and the engine flies it lit: IgnitionManager never shuts down without one)."""
    inner = _RecordingSolver()
    g = EngineAwareGuidance(inner)
    x0, _ = inner.problem.initial_state()
    g.engine = _state(lit=True, coasts=0)
    r = g.solve(x0, True)
    assert len(inner.seen) == 1
    lit, coast, band_lo, band_hi = inner.seen[0]
    assert np.all(lit == 1.0) and np.all(coast == 0.0)
    assert np.all(band_lo == 0.0) and np.all(np.isinf(band_hi))          # a cold plan: nothing to hold
    assert np.all(r.thrust_schedule.lit == 1.0) and r.engine_plan["chosen"] == "lit throughout"
    assert inner.problem.thrust_schedule is None
    m = IgnitionManager(EngineLimits(ignitions_max=1))
    m.start(0.0, lit=True)
    assert all(m.decide(t, 0.0, FLOOR, coast_ahead_s=30.0, allow_shutdown=True) for t in np.arange(3.0, 30.0, 0.5))
    assert m.ignitions == 1 and m.shutdowns == 0


def test_a_coast_allowed_solves_relaxed_then_the_explicit_candidates_and_keeps_the_schedule():
    inner = _RecordingSolver()
    g = EngineAwareGuidance(inner)
    x0, _ = inner.problem.initial_state()
    g.engine = _state(lit=True, coasts=1, hold=3.0)
    r = g.solve(x0, True, budget_s=None)
    relaxed, explicit, single = inner.seen
    assert np.all(relaxed[0][:2] == 1.0) and np.all(relaxed[0][2:] == 0.0) and not relaxed[1].any()
    assert np.flatnonzero(explicit[1]).tolist() == list(range(8, 14))
    assert np.all(single[0] == 1.0)
    # measured: same cost (ToF) -> the heavier plan, the first candidate (the double's masses fall per call)
    assert r.engine_plan["chosen"] == "coasts at nodes 8-13"
    assert r.thrust_schedule.windows == [(8, 14)] and inner.problem.thrust_schedule is None
    assert [c["status"] for c in r.engine_plan["candidates"]] == ["converged", "converged"]


def test_a_replan_keeps_the_previous_plan_s_thrust_on_the_nodes_flown_before_its_release():
    inner = _RecordingSolver()
    g = EngineAwareGuidance(inner)
    x0, _ = inner.problem.initial_state()
    U = np.zeros((K, 3))
    U[:, 0] = np.linspace(300e3, 100e3, K)
    g.engine = _state(lit=True, coasts=0, hold=3.0)
    g.solve(x0, True, reference=(np.repeat(x0[None], K, axis=0), U, 58.0))
    _lit, _coast, band_lo, band_hi = inner.seen[0]
    k = held_nodes(3.0, 58.0, K)
    assert k == 2
    assert np.allclose(band_lo[:k], 0.95 * U[:k, 0]) and np.allclose(band_hi[:k], 1.05 * U[:k, 0])
    assert np.all(band_lo[k:] == 0.0) and np.all(np.isinf(band_hi[k:]))
    r = g.solve(x0, True, reference=(np.repeat(x0[None], K, axis=0), U, 58.0))
    assert r.thrust_schedule.band_hi[0] == pytest.approx(1.05 * 300e3)   # the acceptance sees it


def test_no_engine_state_and_failed_relaxed_solves_keep_the_plain_plan():
    inner = _RecordingSolver(converged=False)
    g = EngineAwareGuidance(inner)
    x0, _ = inner.problem.initial_state()
    g.solve(x0, True)
    assert inner.seen == [None] and inner.problem.thrust_schedule is None
    g.engine = _state(lit=True, coasts=2)
    r = g.solve(x0, True)
    assert len(inner.seen) == 2 and r.status == "max-iterations"      # the relaxed one only: returned as is


def test_the_asynchronous_worker_hands_the_engine_state_to_its_solver():
    """The solve off the control thread (flight_sw.guidance_async) gets the engine state with the request and
    sends the schedule back with the plan."""
    import multiprocessing as mp
    import threading

    from flight_sw.guidance_async import guidance_server
    inner = _RecordingSolver()
    ours, theirs = mp.Pipe()
    th = threading.Thread(target=guidance_server, args=(theirs, EngineAwareGuidance(inner), K), daemon=True)
    th.start()
    x0, _ = inner.problem.initial_state()
    ours.send((x0, True, None, None, None, _state(lit=True, coasts=0)))
    assert ours.poll(30.0)
    kind, res, _ = ours.recv()
    ours.send(None)
    th.join(5.0)
    assert kind == "ok" and res.engine_plan["chosen"] == "lit throughout" and np.all(res.thrust_schedule.lit == 1)


def test_a_replan_much_worse_than_the_active_plan_is_a_regression_the_worker_rejects():
    """The active plan is a candidate too: a re-plan costing more than REGRESS_TOL above its remainder (the warm
    start) is flagged, and the guidance worker rejects it (the active plan stays in force)."""
    from flight_sw.engine_plan import REGRESS_TOL
    from flight_sw.guidance_task import GuidanceJob, GuidanceWorker
    from flight_sw.plan_store import PlanInfo, PlanStore
    from flight_sw.params import load_fsw
    inner = _RecordingSolver()                    # its plans last 58 s (minimum-time cost: the time of flight)
    g = EngineAwareGuidance(inner)
    x0, _ = inner.problem.initial_state()
    g.engine = _state(lit=True, coasts=0)
    X = np.repeat(x0[None], K, axis=0)
    U = np.tile([300e3, 0.0, 0.0], (K, 1))
    ok = g.solve(x0, True, reference=(X, U, 58.0 / (1.0 + 0.5 * REGRESS_TOL)))
    assert "regress" not in ok.engine_plan
    bad = g.solve(x0, True, reference=(X, U, 58.0 / (1.0 + 2.0 * REGRESS_TOL)))
    assert "regress" in bad.engine_plan
    p = load_fsw()
    store = PlanStore(inner.problem, p.acceptance)
    w = GuidanceWorker(g, p.guidance, 3.0, store)
    job = GuidanceJob(PlanInfo(request_t_s=10.0), x0, True, None, None, None, 3.0, 3.0)
    info = w.finish(job, bad, 0.1)
    assert not info.accepted and info.reason.startswith("regress") and store.rejections["regress"] == 1


def test_an_unchanged_engine_re_plans_in_one_solve_with_the_active_plan_s_windows(monkeypatch):
    """After a search, the next request with the same engine state (lit, the same coasts left) is one solve,
    warm from the active plan, on the coasts that plan flies (a run merely at the floor is not one); a change
    of the engine's state (here: a coast more allowed) searches again."""
    import flight_sw.engine_plan as ep
    from gnc.guidance.thrust_schedule import ThrustSchedule
    monkeypatch.setattr(ep, "REUSE_WINDOWS", True)
    inner = _RecordingSolver()
    g = EngineAwareGuidance(inner)
    x0, _ = inner.problem.initial_state()
    g.engine = _state(lit=True, coasts=1, hold=0.0)
    g.solve(x0, True)
    assert len(inner.seen) == 3                                    # the search: relaxed + two candidates
    X = np.repeat(x0[None], K, axis=0)
    fl = ThrustSchedule.lit_throughout(K).floor_n(inner.problem, X)
    U = np.zeros((K, 3))
    U[:, 0] = 3.0 * fl
    U[8:14, 0] = 0.997 * fl[8:14]                                  # at the floor (lossless gap): lit
    U[20:25, 0] = 1e-3 * fl[20:25]                                 # a coast of the active plan
    for n_seen in (4, 5):                                          # every request while the engine is unchanged
        r = g.solve(x0, True, reference=(X, U, 58.0))
        assert len(inner.seen) == n_seen and inner.problem.thrust_schedule is None
        assert r.engine_plan["rule"].startswith("engine unchanged")
        assert r.thrust_schedule.windows == [(20, 25)]
        assert np.flatnonzero(inner.seen[-1][1]).tolist() == list(range(20, 25))
    g.engine = _state(lit=True, coasts=2, hold=0.0)
    g.solve(x0, True, reference=(X, U, 58.0))
    assert len(inner.seen) == 8                                    # another engine state: searched again


def test_a_relaxed_plan_lit_above_the_floor_everywhere_is_the_single_burn_in_one_solve():
    """The relaxation's optimum is feasible for the single burn, hence its optimum: no second solve."""
    inner = _RecordingSolver()

    def lit_plan(x0, q0_fixed=False, reference=None, budget_s=None, thrust_schedule="problem"):
        r = _RecordingSolver.solve(inner, x0, q0_fixed, reference, budget_s, thrust_schedule)
        r.U[8:14] = r.U[7]                                          # no coast in the relaxed plan
        r.Gamma = np.linalg.norm(r.U, axis=1)
        return r
    inner.solve = lit_plan
    g = EngineAwareGuidance(inner)
    x0, _ = inner.problem.initial_state()
    g.engine = _state(lit=True, coasts=1)
    r = g.solve(x0, True)
    assert len(inner.seen) == 1 and r.engine_plan["chosen"].startswith("lit throughout")
    assert np.all(r.thrust_schedule.lit == 1.0)


def _manager_switches_in_hold(T, sigma, st, lim=EngineLimits()):
    """Whether IgnitionManager, flying the profile ``T`` (N per node over ``sigma``) from the state ``st`` (lit
    or off long enough to switch), switches the engine within ``st.hold_s``."""
    t_n, t = np.linspace(0.0, sigma, K), np.arange(0.0, sigma, 0.01)
    Tt = np.interp(t, t_n, T)
    m = IgnitionManager(lim)
    m.start(-100.0, lit=True)
    if not st.lit:
        m.decide(-50.0, 0.0, FLOOR, coast_ahead_s=100.0, allow_shutdown=True)
    for i in np.flatnonzero(t < st.hold_s):
        back = np.flatnonzero(Tt[i:] >= lim.on_fraction * FLOOR)      # the controller's planned_coast_s
        coast_ahead = t[i + back[0]] - t[i] if back.size else sigma - t[i]
        if m.decide(t[i], Tt[i], FLOOR, coast_ahead, allow_shutdown=True) != st.lit:
            return True
    return False


@pytest.mark.parametrize("lit, low, expect", [
    (True, range(1, 10), True),         # the active plan (2 s per node) coasts from 2 s: shut down at 1.8 s
    (True, range(2, 10), False),        # ... from 4 s: the shutdown (3.8 s) comes after the release (3 s)
    (True, range(1, 2), False),         # a 2 s dip is flown lit at the floor: no shutdown
    (False, range(0, 2), True),         # off, burning from 4 s: relit at 2.2 s, within the hold
    (False, range(0, 3), False),        # off, burning from 6 s: relit at 4.2 s (lead 1 s), after the release
])
def test_a_replan_is_not_solved_for_a_state_the_engine_leaves_before_its_release(lit, low, expect):
    """The engine flies the active plan until a re-plan's release: when that plan shuts it down (or relights it)
    within the hold, a schedule from the state at the request would plan the hold's nodes in the wrong state and
    spend a coast or an ignition twice (SCVxTime2: the last ignition spent at the release, then the plan's 17 s
    coast flown lit at the floor).  The prediction agrees with the IgnitionManager's own decisions; such a
    request is not solved and the worker rejects it (the active plan stays)."""
    from flight_sw.engine_plan import switch_in_hold
    from flight_sw.guidance_task import GuidanceJob, GuidanceWorker
    from flight_sw.params import load_fsw
    from flight_sw.plan_store import PlanInfo, PlanStore
    sigma = 58.0
    T = _profile({k: 0.0 for k in low})
    st = _state(lit=lit, coasts=1, hold=3.0)
    assert _manager_switches_in_hold(T, sigma, st) is expect
    assert bool(switch_in_hold(T, np.full(K, FLOOR), sigma, st)) is expect
    # no coast left while lit: the engine cannot shut down
    assert switch_in_hold(T, np.full(K, FLOOR), sigma, _state(lit=True, coasts=0)) == ""
    inner = _RecordingSolver()
    g = EngineAwareGuidance(inner)
    x0, _ = inner.problem.initial_state()
    X = np.repeat(x0[None], K, axis=0)
    floor = ThrustSchedule.lit_throughout(K).floor_n(inner.problem, X)
    U = np.zeros((K, 3))
    U[:, 0] = T / FLOOR * floor                                   # the same profile against the problem's floor
    g.engine = st
    r = g.solve(x0, True, reference=(X, U, sigma))
    assert (len(inner.seen) == 0) is expect
    if expect:
        p = load_fsw()
        store = PlanStore(inner.problem, p.acceptance)
        w = GuidanceWorker(g, p.guidance, 3.0, store)
        info = w.finish(GuidanceJob(PlanInfo(request_t_s=10.0), x0, True, None, None, None, 3.0, 3.0), r, 0.0)
        assert not info.accepted and info.reason.startswith("engine-switch")
        assert store.rejections["engine-switch"] == 1 and not store.has_pending


def test_the_switch_prediction_flies_the_flight_software_s_own_thresholds():
    """``[control.engine]``'s thresholds reach :func:`switch_in_hold` through the engine state: the same dip of the
    active plan to 0.7 of the floor is a shutdown under the default off_fraction 0.8 and none under 0.6."""
    from flight_sw.engine_plan import switch_in_hold
    T = _profile({k: 0.7 * FLOOR for k in range(1, 10)})       # 2 s per node: under the floor from 2 s to 18 s
    for off, expect in ((EngineLimits().off_fraction, True), (0.6, False)):
        m = IgnitionManager(EngineLimits(off_fraction=off, on_fraction=max(0.9, off + 0.1)))
        m.start(-100.0, lit=True)
        st = m.state(0.0, 3.0)
        assert st.off_fraction == off and st.lit and st.coast_allowed
        assert bool(switch_in_hold(T, np.full(K, FLOOR), 58.0, st)) is expect
