"""AoA continuation of cold solves (gnc.guidance.continuation): its stages, and that a failed cold solve from
above Q_max is rescued to a plan that satisfies Eq. 10 at Q_max while a converged one is left bit for bit."""
import dataclasses
import math

import numpy as np
import pytest

from gnc.guidance.continuation import MERGE_FACTOR, RESCUE_NU_OVER_STC, aoa_stages
from gnc.guidance.problem import GuidanceProblem, constraint_violations, dynamic_pressure
from gnc.guidance.scvx import SCvxGuidance
from gnc.guidance.trust import virtual_control_weight

Q_FSW = 3000.0     # the flight software's Eq. 10 trigger (flight_sw/data/fsw.toml)


def _problem(case="SCVxTime1", nodes=30, q_max=Q_FSW, initial=None, **settings):
    base = GuidanceProblem.from_files(case, nodes=nodes)
    sc = dataclasses.replace(base.scenario, q_max_pa=q_max)
    if initial is not None:
        sc = dataclasses.replace(sc, initial=dataclasses.replace(sc.initial, **initial))
    s = dataclasses.replace(base.settings, **settings)
    return GuidanceProblem(base.vehicle, base.env, sc, s, base.case, nodes)


def test_no_stage_where_the_start_is_under_q_max_or_continuation_is_off():
    table2 = GuidanceProblem.from_files("SCVxTime1", nodes=5)
    x0 = table2.initial_state()[0]
    assert dynamic_pressure(table2, x0[None, :])[0] < table2.scenario.q_max_pa     # the paper's start
    assert aoa_stages(table2, x0) == ()
    assert aoa_stages(_problem(nodes=5, stc_continuation_ratio=0.0), x0) == ()
    assert aoa_stages(_problem(nodes=5, stc_enable=False, stc_continuation_ratio=0.25), x0) == ()
    assert aoa_stages(_problem(nodes=5, stc_continuation_ratio=0.25), np.full(3, np.nan)) == ()


@pytest.mark.parametrize("ratio", [0.25, 0.5])
def test_stages_fall_geometrically_from_the_start_dynamic_pressure_to_q_max(ratio):
    pr = _problem(nodes=5, stc_continuation_ratio=ratio)
    x0 = pr.initial_state()[0]
    q0 = float(dynamic_pressure(pr, x0[None, :])[0])
    stages = aoa_stages(pr, x0)
    assert stages[0] == pytest.approx(q0)
    assert np.allclose(np.diff(np.log(stages)), math.log(ratio))
    assert min(stages) > MERGE_FACTOR * Q_FSW >= min(stages) * ratio       # the next one would be merged


# envelope point 1 of the default grid (2.45 km higher, 1.4 km further, 161 m cross-range, 15 % faster, 8.9 deg
# steeper, 13.35 t): the cold SCVxTime1 solve under the flight software's AoA settings ends at the iteration cap
POINT_1 = dict(mass_kg=13350.5, r_I_m=(27450.8, 161.1, -16404.0), v_I_m_s=(-798.0, -0.1, 1231.1))


def test_a_failed_cold_solve_is_rescued_to_a_plan_that_satisfies_eq_10_at_q_max():
    pr = _problem(nodes=12, initial=POINT_1, stc_continuation_ratio=0.25, max_iterations=40)
    g = SCvxGuidance(pr)
    x0 = pr.initial_state()[0]
    direct = g.solve_once(x0, budget_s=1e3)            # the iteration cap bounds every solve here, not time
    assert not direct.converged
    res = g.solve(x0, budget_s=1e3)
    assert res.converged, res.message
    assert g.q_max_pa == Q_FSW and not g.paper_second_order            # the stage settings are put back
    assert pr.nu_weight_floor == 0.0 and virtual_control_weight(pr) == pr.weights.w_nu
    assert "AoA continuation" in res.message
    assert res.iterations == len(res.history) > direct.iterations       # the direct attempt is counted
    viol = constraint_violations(pr, res.X, res.U, res.Gamma)
    assert viol["aoa"] <= math.radians(0.1)
    assert res.reintegration_defect < pr.settings.tol_virtual * 10


def test_the_rescue_prices_the_virtual_control_above_the_aoa_buffer():
    pr = _problem(nodes=5)
    assert pr.weights.w_nu <= pr.settings.stc_buffer_weight              # weight set 1: the two priced alike
    pr.nu_weight_floor = RESCUE_NU_OVER_STC * pr.settings.stc_buffer_weight
    assert virtual_control_weight(pr) == pytest.approx(RESCUE_NU_OVER_STC * pr.settings.stc_buffer_weight)
    pr2 = _problem("LosslessTime2", nodes=5)
    pr2.nu_weight_floor = 1.0
    assert virtual_control_weight(pr2) == pr2.weights.w_nu                # a floor never lowers the weight


def test_a_converged_cold_solve_is_not_continued_and_warm_solves_never_are():
    pr = _problem(nodes=12, stc_continuation_ratio=0.25)
    g = SCvxGuidance(pr)
    x0 = pr.initial_state()[0]
    assert aoa_stages(pr, x0)                                         # above Q_max: eligible
    res = g.solve(x0, budget_s=1e3)
    once = g.solve_once(x0, budget_s=1e3)
    assert res.converged and "continuation" not in res.message
    np.testing.assert_array_equal(res.X, once.X)
    warm = g.solve(x0, reference=(once.X, once.U, once.sigma_s), budget_s=1e3)
    assert "continuation" not in warm.message
