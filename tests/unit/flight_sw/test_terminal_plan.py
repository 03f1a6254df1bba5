"""The terminal phase's own LCvx plan (flight_sw.terminal_plan): from a hand-over state the closed-form law cannot
land from, a plan within the terminal phase's limits to a gate above the pad; from a landable one, the law; from
one whose plan exists only beyond the margin share (not followable), the law; a flown plan that diverges (body
tilt, refused re-plan) hands back to the law."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from flight_sw.terminal_plan import TerminalLcvx, TerminalPlans
from gnc import config
from gnc.control.params import load_control
from gnc.guidance.cases import get_case
from gnc.guidance.problem import GuidanceProblem
from gnc.models.dynamics import I_M, I_Q, I_R, I_V

CONTROL = load_control()
TERM = CONTROL.terminal
# envelope point 3 at its forced hand-over (500 m): -200 m/s, 92 m short of the pad sliding 48 m/s towards it
HANDOVER = (8801.0, (499.0, -7.3, -92.0), (-200.4, 3.9, 47.7))
# the Fig. 9 (tables aero) forced hand-over: 300 m off, -207 m/s; the plan flown from it lost control at 83.7 s
FIG9_HANDOVER = (9140.8, (498.4, 141.8, 270.9), (-206.8, -4.2, 17.6))


@pytest.fixture(scope="module")
def problem():
    return GuidanceProblem(config.load_vehicle(), config.load_environment(), config.load_scenario(),
                           config.load_guidance(), get_case("LosslessTime2"), 30)


def _x(m, r, v):
    x = np.zeros(14)
    x[I_M], x[I_R:I_R + 3], x[I_V:I_V + 3], x[I_Q + 3] = m, r, v, 1.0
    return x


def test_plan_from_an_unlandable_handover_reaches_the_gate_within_the_terminal_limits(problem):
    lc = TerminalLcvx(problem, 64, TERM)
    x = _x(*HANDOVER)
    assert lc.plan(45.6, x, "landing-error") and lc.reachable, lc.last_message
    tb, n = lc.table, lc.table.n
    assert n == TerminalLcvx.NODES and tb.t_s[0] == 45.6
    assert tb.X[n - 1, I_R] == pytest.approx(TerminalLcvx.GATE_ALTITUDE_M, abs=0.5)
    assert np.hypot(*tb.X[n - 1, I_R + 1:I_R + 3]) < 1.0                 # above the pad
    assert tb.X[n - 1, I_V] == pytest.approx(-TerminalLcvx.GATE_SPEED_M_S, abs=0.5)
    T = np.linalg.norm(tb.U[:n], axis=1)
    t_max = problem.vehicle.engine.thrust_max_n
    assert np.all(T <= TERM.thrust_fraction * t_max * (1 + 1e-3))         # the law's share: the rest is margin
    # never coasting: the vacuum floor at FLOOR_SHARE of T_max, net of the back pressure (at most sea level's)
    back_pressure_n = problem.vehicle.engine.nozzle_exit_area_m2 * 101325.0
    assert np.all(T >= TerminalLcvx.FLOOR_SHARE * t_max - back_pressure_n - 1.0)
    tilt = np.degrees(np.arccos(np.clip(tb.U[:n, 0] / T, -1.0, 1.0)))
    assert np.all(tilt <= TerminalLcvx.TILT_MAX_DEG + 0.5)
    assert np.all(np.diff(tb.X[:n, I_M]) < 0.0) and np.max(tb.X[:n, I_V]) <= 1.0     # burns, never climbs


class _Ctl:
    """TEST DOUBLE of the controller's terminal interface: records which law flew the tick."""

    def __init__(self, landable):
        self.landable, self.calls, self.off_pad, self.fins = landable, [], False, False
        self.site_yz_m = np.zeros(2)
        self.terminal_ignited = False
        self.control = SimpleNamespace(terminal=TERM, allocation=CONTROL.allocation)

    def terminal_landable(self, s):
        return self.landable

    def tick_terminal(self, s):
        self.calls.append("law")
        return np.zeros(3)

    def tick_plan(self, s, table):
        self.calls.append("plan")
        return np.zeros(3)

    def seed_prefilter(self, s):
        pass


def _sample(t, m, r, v):
    s = np.zeros(16)
    s[0], s[1], s[2:5], s[5:8], s[11], s[15] = t, m, r, v, 1.0, 1.0
    return s


def test_a_landable_handover_is_flown_by_the_law_and_never_planned(problem):
    tp, ctl = TerminalPlans(problem, 64, TERM), _Ctl(landable=True)
    s = _sample(70.0, 8474.0, (1004.7, 6.6, -48.1), (-179.9, 0.4, 13.8))   # the nominal flight's hand-over
    for k in range(5):
        s[0] = 70.0 + 0.5 * k
        tp.tick(s[0], s, ctl)
        assert tp.run_due(s) is None
    assert ctl.calls == ["law"] * 5 and not tp.planner.has_plan
    assert not ctl.terminal_ignited            # from 1 km the law keeps its coast before its own burn


# envelope point 5 at its forced hand-over: 189 m off, sliding 34.6 m/s towards the pad, -73.7 m/s, in the
# plan's landing burn; the law judges it landable
POINT5_HANDOVER = (8436.0, (496.7, -189.0, -13.0), (-73.7, 34.6, 0.0))


def test_a_landable_forced_handover_is_flown_by_the_law_with_its_burn_lit_from_the_first_tick(problem):
    tp, ctl = TerminalPlans(problem, 64, TERM), _Ctl(landable=True)
    s = _sample(66.16, *POINT5_HANDOVER)
    assert s[2] <= TERM.altitude_min_m + TerminalPlans.FORCED_MARGIN_M
    tp.tick(66.16, s, ctl)
    assert ctl.calls == ["law"] and ctl.terminal_ignited and tp.forced and tp.use_plan is False
    assert tp.run_due(s) is None and not tp.planner.has_plan
    ctl.terminal_ignited = False               # the law's own choice from then on (it may still go back to coast)
    tp.tick(66.17, s, ctl)
    assert ctl.calls == ["law"] * 2 and not ctl.terminal_ignited


def test_a_handover_refused_its_plan_is_flown_by_the_law_with_its_burn_lit(problem):
    tp, ctl = TerminalPlans(problem, 64, TERM), _Ctl(landable=False)
    m, r, v = FIG9_HANDOVER
    s = _sample(72.04, m, r, v)
    tp.tick(72.04, s, ctl)
    assert ctl.calls == ["law"] and not ctl.terminal_ignited       # the plan is due: not yet the law's flight
    assert tp.run_due(s)["event"] == "terminal-plan-refused"
    tp.tick(72.05, s, ctl)
    assert ctl.calls == ["law"] * 2 and ctl.terminal_ignited


def test_an_unlandable_handover_from_higher_up_than_the_floor_stays_with_the_law(problem):
    tp, ctl = TerminalPlans(problem, 64, TERM), _Ctl(landable=False)
    m, r, v = HANDOVER
    s = _sample(40.0, m, (TERM.altitude_min_m + 2.0 * TerminalPlans.FORCED_MARGIN_M, r[1], r[2]), v)
    tp.tick(40.0, s, ctl)
    assert ctl.calls == ["law"] and not tp.due and tp.use_plan is False


def test_an_unlandable_handover_flies_the_plan_then_the_law_with_its_burn_lit(problem):
    tp, ctl = TerminalPlans(problem, 64, TERM), _Ctl(landable=False)
    m, r, v = HANDOVER
    s = _sample(45.6, m, r, v)
    tp.tick(45.6, s, ctl)                      # no plan yet: the law; the plan is due
    assert ctl.calls == ["law"] and tp.due
    assert tp.run_due(s)["event"] == "terminal-plan"
    tp.tick(45.61, s, ctl)
    assert ctl.calls[-1] == "plan" and not ctl.terminal_ignited
    low = _sample(46.0, m, (0.5 * TerminalLcvx.GATE_ALTITUDE_M, 0.0, 0.0), (-3.0, 0.0, 0.0))
    tp.tick(46.0, low, ctl)                    # under the gate: the law takes over, burn lit, no more plans
    assert ctl.calls[-1] == "law" and ctl.terminal_ignited and not tp.due
    tp.tick(48.0, low, ctl)                    # ... for good: no re-plan asked for once handed to the law
    assert ctl.calls[-1] == "law" and not tp.due


def test_a_handover_whose_plan_needs_more_than_the_margin_share_is_refused_and_flown_by_the_law(problem):
    tp, ctl = TerminalPlans(problem, 64, TERM), _Ctl(landable=False)
    m, r, v = FIG9_HANDOVER
    s = _sample(72.04, m, r, v)
    tp.tick(72.04, s, ctl)
    assert tp.use_plan and tp.due
    ev = tp.run_due(s)
    # a plan exists, but only beyond the law's share of T_max: no tracking margin left to follow it
    assert tp.planner.thrust_fraction > TERM.thrust_fraction
    assert ev["event"] == "terminal-plan-refused" and "margin share" in ev["message"], ev
    assert tp.use_plan is False and not tp.planner.has_plan
    for k in range(3):
        tp.tick(72.05 + k, s, ctl)
        assert not tp.due
    assert ctl.calls == ["law"] * 4 and not tp.flown


def test_a_handover_whose_plan_fits_the_margin_share_is_accepted(problem):
    tp, ctl = TerminalPlans(problem, 64, TERM), _Ctl(landable=False)
    s = _sample(45.6, *HANDOVER)
    tp.tick(45.6, s, ctl)
    assert tp.run_due(s)["event"] == "terminal-plan"
    assert tp.planner.thrust_fraction == TERM.thrust_fraction and not tp.refused
    tp.tick(45.61, s, ctl)
    assert ctl.calls[-1] == "plan" and tp.use_plan


def _flying(problem):
    tp, ctl = TerminalPlans(problem, 64, TERM), _Ctl(landable=False)
    s = _sample(45.6, *HANDOVER)
    tp.tick(45.6, s, ctl)
    tp.run_due(s)
    tp.tick(45.61, s, ctl)
    assert ctl.calls[-1] == "plan"
    return tp, ctl


def test_a_flown_plan_whose_body_tilts_beyond_its_cone_hands_back_to_the_law_with_its_burn_lit(problem):
    tp, ctl = _flying(problem)
    m, r, v = HANDOVER
    limit = TerminalLcvx.TILT_MAX_DEG + CONTROL.allocation.gimbal_limit_deg + TerminalPlans.TILT_SLACK_DEG
    s = _sample(45.7, m, r, v)
    for tilt_deg, flown_by in ((limit - 2.0, "plan"), (limit + 2.0, "law")):
        half = np.radians(tilt_deg) / 2.0
        s[8:12] = (0.0, 0.0, np.sin(half), np.cos(half))        # x_B tilted about z_I by tilt_deg
        tp.tick(45.7, s, ctl)
        assert ctl.calls[-1] == flown_by, tilt_deg
    assert ctl.terminal_ignited and tp.abandoned.startswith("body tilt")
    assert [e["event"] for e in tp.events] == ["terminal-plan-abandoned"]
    s[8:12] = (0.0, 0.0, 0.0, 1.0)                            # upright again: still the law, no re-plan
    tp.tick(47.0, s, ctl)
    assert ctl.calls[-1] == "law" and not tp.due


def test_a_re_plan_refused_because_it_climbs_hands_back_to_the_law(problem):
    tp, ctl = _flying(problem)
    m, r, v = HANDOVER
    climbing = _sample(46.6, m, (75.0, 200.0, 0.0), (3.0, -40.0, 0.0))   # stopped high beside its plan
    tp.tick(46.6, climbing, ctl)
    assert tp.due
    assert tp.run_due(climbing)["event"] == "terminal-plan-failed" and "climbs" in tp.abandoned
    tp.tick(46.61, climbing, ctl)
    assert ctl.calls[-1] == "law" and ctl.terminal_ignited and not tp.due


def test_a_re_plan_refused_because_no_landing_exists_keeps_the_plan_in_force(problem):
    tp, ctl = _flying(problem)
    m, r, v = HANDOVER
    falling = _sample(46.6, m, (60.0, 5.0, 0.0), (-120.0, 0.0, 0.0))   # too fast to stop even at T_max
    tp.tick(46.6, falling, ctl)
    assert tp.run_due(falling)["event"] == "terminal-plan-failed" and "no landing" in tp.planner.last_message
    tp.tick(46.61, falling, ctl)
    assert ctl.calls[-1] == "plan" and not tp.abandoned and not tp.events
