"""Guidance with the engine's deep-throttle floor (``Guidance.throttle_floor``): Eq. 12 / Eq. 18 lower bound
raised node by node to ``T_vac_min - A_e P_amb(h_k)``, checked against an independent US76 evaluation."""
import dataclasses

import numpy as np
import pytest

from gnc import config
from gnc.guidance.cases import get_case
from gnc.guidance.problem import GuidanceProblem, constraint_violations, thrust_floor_n
from gnc.guidance.scvx import SCvxGuidance
from gnc.models.atmosphere import us76
from gnc.models.dynamics import I_R


def _problem(case, floor):
    s = dataclasses.replace(config.load_guidance(), throttle_floor=floor)
    return GuidanceProblem(config.load_vehicle(), config.load_environment(), config.load_scenario(), s,
                           get_case(case), 30)


def _floor_independent(pr, X):
    eng = pr.vehicle.engine
    P = np.array([us76(h)[1] for h in X[:, I_R]])
    return np.maximum(eng.thrust_min_n, eng.thrust_vac_min_n - eng.nozzle_exit_area_m2 * P)


def test_floor_values_match_us76_and_off_is_the_papers_t_min():
    pr_on, pr_off = _problem("SCVxTime1", True), _problem("SCVxTime1", False)
    X = np.zeros((5, 14))
    X[:, I_R] = [0.0, 2000.0, 8000.0, 25000.0, 60000.0]
    np.testing.assert_allclose(thrust_floor_n(pr_on, X), _floor_independent(pr_on, X), rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(thrust_floor_n(pr_off, X), pr_off.vehicle.engine.thrust_min_n)
    # sea level: 65.07 kN vacuum minus 0.5 m^2 * 101325 Pa
    assert thrust_floor_n(pr_on, X)[0] == pytest.approx(65066.25 - 0.5 * 101325.0, rel=1e-6)


@pytest.mark.parametrize("case", ["SCVxTime1", "LosslessTime1"])
def test_plan_respects_the_floor_where_the_papers_plan_does_not(case):
    plans = {}
    for floor in (False, True):
        pr = _problem(case, floor)
        g = SCvxGuidance(pr)
        x0, q0_fixed = pr.initial_state()
        res = g.solve(x0, q0_fixed)
        assert res.converged, res.message
        plans[floor] = (pr, res)
    pr0, r0 = plans[False]
    pr1, r1 = plans[True]
    lo0 = _floor_independent(pr1, r0.X)
    assert np.min(np.linalg.norm(r0.U, axis=1) - lo0) < -2e3       # the paper's plan coasts under the floor
    lo1 = _floor_independent(pr1, r1.X)
    bound = r1.Gamma if r1.Gamma is not None else np.linalg.norm(r1.U, axis=1)
    assert np.all(bound >= lo1 - 50.0)                               # N, at every node
    assert constraint_violations(pr1, r1.X, r1.U, r1.Gamma)["thrust_min"] <= 50.0
    assert r1.final_mass_kg < r0.final_mass_kg                       # burning at the floor costs propellant


def test_flight_software_passes_the_switch_to_its_guidance():
    from flight_sw.assembly import build_guidance
    from flight_sw.params import load_fsw
    assert load_fsw().guidance.throttle_floor is False          # shipped: the paper's T_min (docs/guidance.md)
    pr, _g = build_guidance("SCVxTime1", 10, False, throttle_floor=True)
    assert pr.settings.throttle_floor and pr.consts.t_vac_min_hat > 0
    pr, _g = build_guidance("SCVxTime1", 10, False)
    assert not pr.settings.throttle_floor and pr.consts.t_vac_min_hat == 0
