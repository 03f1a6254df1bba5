"""The 3-DoF plans of the flight software (flight_sw.fallback): a plan the lit engine can fly (never under its
deep-throttle floor), starting at the state it was planned from; the safe landing's site; failures keep the
previous table."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flight_sw.fallback import LcvxPlanner
from gnc import config
from gnc.guidance.cases import get_case
from gnc.guidance.problem import GuidanceProblem
from gnc.models.atmosphere import atmosphere_state
from gnc.models.dynamics import I_M, I_R, I_V, P_AE, P_ATM, P_HSCALE, P_P0, P_RHO0


@pytest.fixture(scope="module")
def problem():
    return GuidanceProblem(config.load_vehicle(), config.load_environment(), config.load_scenario(),
                           config.load_guidance(), get_case("LosslessTime2"), 30)


def _x0(problem):
    return problem.initial_state()[0].copy()


def test_fuel_plan_starts_at_the_state_and_never_asks_less_than_the_floor(problem):
    lc = LcvxPlanner(problem, 64)
    x0 = _x0(problem)
    assert lc.plan(12.5, x0, "fuel") and lc.has_plan and lc.objective == "fuel"
    tb = lc.table
    n = tb.n
    assert n == problem.K and tb.t_s[0] == 12.5 and tb.t_end_s > 12.5 + 10.0
    assert np.allclose(tb.X[0, I_R:I_R + 3], x0[I_R:I_R + 3]) and np.allclose(tb.X[0, I_V:I_V + 3], x0[I_V:I_V + 3])
    assert tb.X[0, I_M] == pytest.approx(x0[I_M])
    # the landing: the last node at the pad, slow, lighter than at the start
    assert np.linalg.norm(tb.X[n - 1, I_R:I_R + 3]) < 1.0 and np.linalg.norm(tb.X[n - 1, I_V:I_V + 3]) < 10.0
    assert tb.X[n - 1, I_M] < x0[I_M]
    # every node's net thrust at least the lit engine's floor there (the plan has no coast to relight after)
    p, eng = problem.params, problem.vehicle.engine
    for k in range(n):
        P = atmosphere_state(int(p[P_ATM]), tb.X[k, I_R], p[P_RHO0], p[P_P0], p[P_HSCALE])[2]
        assert np.linalg.norm(tb.U[k]) >= eng.thrust_vac_min_n - p[P_AE] * P - 1e-3 * eng.thrust_max_n


def test_safe_landing_plan_targets_the_pad_when_reachable_and_never_climbs(problem):
    lc = LcvxPlanner(problem, 64)
    assert lc.plan(0.0, _x0(problem), "landing-error")
    assert lc.reachable is True and np.hypot(*lc.site_yz_m) < 1.0
    assert np.max(lc.table.X[:lc.table.n, I_V]) <= LcvxPlanner.CLIMB_MAX_M_S


def test_a_failed_solve_keeps_the_previous_table_and_counts_why(problem):
    lc = LcvxPlanner(problem, 64)
    x0 = _x0(problem)
    assert lc.plan(0.0, x0, "fuel")
    before = lc.table.X[:lc.table.n].copy()
    bad = x0.copy()
    bad[I_M] = 100.0                                   # below the dry mass: no plan from this state
    assert not lc.plan(10.0, bad, "fuel")
    assert lc.failures and lc.requests == 2 and lc.accepted == 1
    assert np.array_equal(lc.table.X[:lc.table.n], before) and lc.table.t_s[0] == 0.0
    nan = x0.copy()
    nan[I_R] = np.nan
    assert not lc.plan(10.0, nan, "landing-error") and lc.requests == 3
