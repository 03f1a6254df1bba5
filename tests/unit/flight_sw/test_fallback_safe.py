"""Safe mode's landing plan (flight_sw.fallback.FallbackPlans / LcvxPlanner): asked for wherever safe mode was
entered, re-tried at altitude instead of handing over to the terminal phase, flown when dynamically consistent,
with a propellant reserve and the soft angle-of-attack cone."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from flight_sw.fallback import FallbackPlans, LcvxPlanner
from gnc.control.layout import S_R, S_T
from gnc.guidance.lcvx import LcvxSolution
from gnc.guidance.problem import GuidanceProblem
from gnc.interfaces import SensorData
from gnc.models.dynamics import I_M


@pytest.fixture(scope="module")
def problem():
    return GuidanceProblem.from_files("LosslessTime2", nodes=20)


class RecordingController:
    """The controller's safe-mode surface, recording which law each tick used."""

    def __init__(self, terminal_altitude_m=1000.0):
        self.control = SimpleNamespace(terminal=SimpleNamespace(altitude_m=terminal_altitude_m))
        self.site_yz_m = np.zeros(2)
        self.fins = False
        self.laws = []

    def tick_terminal(self, s):
        self.laws.append("terminal")
        return np.zeros(1)

    def tick_plan(self, s, table):
        self.laws.append("plan")
        return np.zeros(1)


def _sample(t, h):
    s = np.zeros(SensorData.SIZE)
    s[S_T], s[S_R] = t, h
    return s


def test_safe_mode_entered_anywhere_asks_for_its_landing_plan_and_never_hands_over_at_altitude(problem):
    fb = FallbackPlans(problem, 64)
    ctl = RecordingController()
    fb.safe_tick(0.0, _sample(0.0, 6000.0), ctl)          # safe mode set before any control tick
    assert fb.due == "landing-error" and fb.safe_requested
    fb.due = ""                                             # ... and that plan failed: no plan in the table
    for k in range(1, 4):
        fb.safe_tick(0.01 * k, _sample(0.01 * k, 6000.0), ctl)
    assert not fb.handed_over and fb.due == ""              # re-tried at the guidance rate, not handed over
    fb.safe_tick(1.0, _sample(1.0, 900.0), ctl)             # below the terminal altitude: the terminal phase
    assert fb.handed_over and "no LCvx landing plan" in fb.handover_note
    assert set(ctl.laws) == {"terminal"}


def _solution(status, defects):
    e = np.zeros((3, 3))
    return LcvxSolution(status, "", "fuel", np.zeros(3), e, e, np.ones(3), e, np.zeros(3), defects=defects)


def test_unsettled_plans_are_flown_only_when_their_dynamics_hold():
    ok = {"position_m": 0.3, "velocity_m_s": 0.5, "mass_kg": 3.6}     # the soft-cone safe plan of test_safe_landing
    assert LcvxPlanner.flyable(_solution("converged", {}))
    assert LcvxPlanner.flyable(_solution("unsettled", ok))
    assert not LcvxPlanner.flyable(_solution("unsettled", {**ok, "position_m": 38.8}))
    assert not LcvxPlanner.flyable(_solution("unsettled", {**ok, "velocity_m_s": 17.7}))
    assert not LcvxPlanner.flyable(_solution("infeasible", ok))


def test_plans_keep_a_propellant_reserve_and_the_soft_cone(problem):
    lc = LcvxPlanner(problem, 64)
    x0 = problem.initial_state()[0]
    prob = lc.lcvx_problem(x0)
    dry = problem.vehicle.mass.dry_mass_kg
    assert prob.m_dry_kg == pytest.approx(dry + LcvxPlanner.RESERVE_FRACTION * (x0[I_M] - dry))
    assert prob.thrust_vac_min_n == problem.vehicle.engine.thrust_vac_min_n
    assert prob.aoa_enabled and prob.aoa_penalty == LcvxPlanner.AOA_PENALTY
    assert prob.q_max_pa == problem.scenario.q_max_pa
    assert prob.alpha_max_rad == pytest.approx(math.radians(problem.scenario.alpha_max_deg
                                                            + problem.vehicle.engine.gimbal_max_deg))
    assert not LcvxPlanner(problem, 64, aoa=False).lcvx_problem(x0).aoa_enabled


def test_fallback_plan_keeps_the_fall_stoppable_by_the_terminal_phase(problem):
    """The stopping gate: below the gate altitude every node of the plan could still stop the fall with the
    terminal phase's thrust share -- its own landability test; without the gate the floor-constrained plan
    falls at the floor and brakes inside its last intervals."""
    from gnc.control.params import load_control
    from gnc.guidance.lcvx import solve_lcvx
    term = load_control().terminal
    lc = LcvxPlanner(problem, 64, terminal=term)
    assert lc.stop_gate == (term.thrust_fraction, LcvxPlanner.GATE_ALTITUDES * term.altitude_m)
    x0, h_gate = problem.initial_state()[0], lc.stop_gate[1]
    g0, tmax, vf = problem.env.g0_m_s2, problem.vehicle.engine.thrust_max_n, -problem.scenario.final.v_I_m_s[0]

    def worst_excess(sol):
        h, V = sol.r_I[1:, 0], -sol.v_I[1:, 0]
        a = term.thrust_fraction * tmax / sol.m[1:] - g0
        under = h < h_gate
        return float(np.max((V ** 2 - vf ** 2 - 2 * a * h)[under] / (2 * a[under])))   # metres of stopping height

    gated = solve_lcvx(lc.lcvx_problem(x0))
    lc.stop_gate = (0.0, 0.0)
    free = solve_lcvx(lc.lcvx_problem(x0))
    assert gated.converged and free.converged, (gated.message, free.message)
    assert worst_excess(gated) <= 5.0              # m: the reference mass of the last iterate vs the plan's own
    assert worst_excess(free) > 200.0
