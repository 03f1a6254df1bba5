"""The paper loop's warm re-plan rules (``Guidance.warm_radius_from_step``, gnc.guidance.trust.next_radius):
the radius shrinks from the step a rejected candidate took, by the quadratic model-error estimate, grows only
when it bound the step; cold solves never use them."""
import dataclasses

import numpy as np
import pytest

from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.reference import resample_plan, warm_start
from gnc.guidance.scvx import SCvxGuidance
from gnc.guidance.trust import next_radius

WARM = dict(warm_radius_from_step=True, trust_radius_min_warm=2e-3, rho_reject_warm=0.1)
OFF = dict(warm_radius_from_step=False, trust_radius_min_warm=0.0, rho_reject_warm=0.0)


def _settings(**kw):
    return dataclasses.replace(GuidanceProblem.from_files("SCVxTime1", nodes=5).settings, **kw)


def test_without_a_step_the_radius_is_halved_and_doubled_as_in_the_paper():
    s = _settings()
    assert next_radius(s, 0.4, -3.0, False) == 0.2
    assert next_radius(s, 0.4, 0.1, True) == 0.2            # accepted, poor agreement
    assert next_radius(s, 0.4, 0.5, True) == 0.4
    assert next_radius(s, 0.4, 0.9, True) == 0.8
    assert next_radius(s, s.trust_radius_min, -1.0, False) == s.trust_radius_min


def test_a_rejected_step_shrinks_from_its_own_length_by_the_quadratic_error_estimate():
    s = _settings()
    # a mild rejection: half the step, not half the (unbinding) radius
    assert next_radius(s, 1.0, -0.2, False, step=0.1) == pytest.approx(0.05)
    # J - L grows as step^2: the step at which rho would have been rho_shrink
    rho = -74.0
    f = np.sqrt((1 - s.rho_shrink) / (1 - rho))
    assert next_radius(s, 1.0, rho, False, step=0.1) == pytest.approx(0.1 * f)
    # and it predicts that ratio: rho(step') = 1 - (1 - rho) (step' / step)^2 = rho_shrink
    assert 1 - (1 - rho) * f ** 2 == pytest.approx(s.rho_shrink)
    # never under the floor given
    assert next_radius(s, 1.0, -1e6, False, step=0.1, r_min=2e-3) == 2e-3


def test_the_radius_grows_only_when_it_bound_the_step():
    s = _settings()
    assert next_radius(s, 1.0, 0.95, True, step=0.2) == 1.0
    assert next_radius(s, 1.0, 0.95, True, step=0.9) == 2.0
    assert next_radius(s, 4.0, 0.95, True, step=4.0) == s.trust_radius_max


def test_settings_are_validated():
    from gnc.config import ConfigError
    with pytest.raises(ConfigError, match="rho_reject_warm"):
        _settings(rho_reject_warm=0.5).validate()
    with pytest.raises(ConfigError, match="trust_radius_min_warm"):
        _settings(trust_radius_min_warm=2.0).validate()


def _problem(case, nodes=None, **kw):
    pr = GuidanceProblem.from_files(case, nodes=nodes)
    return GuidanceProblem(pr.vehicle, pr.env, pr.scenario, dataclasses.replace(pr.settings, **kw), pr.case, pr.K)


def test_cold_solves_ignore_the_warm_rules():
    """The rules act on warm re-plans only: a cold solve is the same to the bit (Table 1 unchanged)."""
    x0, q0 = _problem("SCVxTime1", 15).initial_state()
    a = SCvxGuidance(_problem("SCVxTime1", 15, **OFF)).solve(x0, q0)
    b = SCvxGuidance(_problem("SCVxTime1", 15, **WARM)).solve(x0, q0)
    assert a.status == "converged" and b.iterations == a.iterations
    assert np.array_equal(a.X, b.X) and np.array_equal(a.U, b.U) and a.sigma_s == b.sigma_s


def test_a_weight_set_2_warm_replan_converges_in_few_iterations_near_its_plan():
    """LosslessTime2 (weight set 2, the flight software's case) re-planned 10 s into its own plan: with the rules
    it converges in fewer iterations than the halving radius takes on the same re-plan (47 vs 20, measured with
    numpy 2.4.6 / scipy 1.17.1 / clarabel 0.11.1; 30 vs 16 on an earlier stack), and the plan is the one it was
    shifted from within what the paper loop's set-2 non-uniqueness moves (a 1e-6 kg perturbation of the state
    moves set-2 plans by 2 s and 70 kg; a change of library versions 3.2 s and 165 kg, measured) -- feasible to
    the stall tolerance."""
    t_e = 10.0
    runs = {}
    for name, kw in (("off", OFF), ("warm", WARM)):
        pr = _problem("LosslessTime2", **kw)
        g = SCvxGuidance(pr)
        x0, q0 = pr.initial_state()
        plan = g.solve(x0, q0)
        assert plan.status == "converged"
        x_now = resample_plan(plan.t_s, plan.X, plan.U, np.array([t_e]))[0][0]
        runs[name] = g.solve(x_now, True, reference=warm_start(plan.t_s, plan.X, plan.U, t_e, x_now, pr.K))
    res = runs["warm"]
    assert res.status == "converged" and runs["off"].status == "converged", res.message
    assert res.iterations < runs["off"].iterations
    assert res.reintegration_defect < pr.settings.tol_virtual_stall
    assert abs(res.sigma_s + t_e - plan.sigma_s) < 5.0
    assert abs(res.final_mass_kg - plan.final_mass_kg) < 300.0
    np.testing.assert_allclose(res.X[0], x_now, rtol=1e-7, atol=1e-4)
