"""Scaling and time-of-flight bounds derived from the problem itself (gnc.guidance.scaling)."""
import dataclasses

import numpy as np
import pytest

from gnc import config
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.scaling import Scaling, sigma_bounds
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W

ND = config.data_path("problems/szmuk2018")


def _ptr(case="SCVxTime1", **files):
    pr = GuidanceProblem.from_files(case, **files)
    s = dataclasses.replace(pr.settings, algorithm="ptr")
    return GuidanceProblem(pr.vehicle, pr.env, pr.scenario, s, pr.case, pr.K)


def _nondim(case="SCVxTime1"):
    return _ptr(case, vehicle=ND / "vehicle.toml", environment=ND / "environment.toml",
                scenario=ND / "scenario.toml")


def test_scales_come_from_the_boundary_conditions_and_limits():
    for pr in (_ptr(), _nondim()):
        sc, v = pr.scenario, pr.vehicle
        L = np.linalg.norm(np.subtract(sc.initial.r_I_m, sc.final.r_I_m))
        V = max(np.linalg.norm(sc.initial.v_I_m_s), np.linalg.norm(sc.final.v_I_m_s), L / sc.tof_guess_s)
        d = pr.scaling.x
        assert d[I_M] == v.mass.wet_mass_kg and np.all(d[I_R:I_R + 3] == L) and np.all(d[I_V:I_V + 3] == V)
        assert np.all(d[I_Q:I_Q + 4] == 1.0) and np.allclose(d[I_W:I_W + 3], np.radians(v.limits.omega_max_deg_s))
        assert pr.scaling.u == v.engine.thrust_max_n and pr.scaling.sigma == sc.tof_guess_s
    # the two problems are 4 orders of magnitude apart in length: nothing is a constant for one of them
    assert _ptr().scaling.x[I_R] / _nondim().scaling.x[I_R] > 5e3


def test_paper_algorithm_keeps_its_own_scaling():
    pr = GuidanceProblem.from_files("SCVxTime1")
    assert pr.settings.algorithm == "paper" and pr.scaling.x[I_R] == pr.settings.scale_length_m
    assert pr.sigma_bounds(*[pr.initial_state()[0]] * 2) == (pr.settings.sigma_min_s, pr.settings.sigma_max_s)


@pytest.mark.parametrize("make, t_opt", [(_ptr, 54.9), (_nondim, 3.7711)])
def test_sigma_bounds_bracket_the_known_optima_widely(make, t_opt):
    pr = make()
    x0, _ = pr.initial_state()
    lo, hi = pr.sigma_bounds(x0, pr.final_state())
    assert 0 < lo < 0.5 * t_opt and hi > 10 * t_opt


def test_sigma_lower_bound_is_kinematically_unbeatable():
    """No trajectory under |a| <= T_max/m_dry + g0 covers the distance or the speed change faster."""
    pr = _ptr()
    x0, _ = pr.initial_state()
    xf = pr.final_state()
    lo, _hi = sigma_bounds(x0, xf, pr.vehicle, pr.env.g0_m_s2)
    a = pr.vehicle.engine.thrust_max_n / pr.vehicle.mass.dry_mass_kg + pr.env.g0_m_s2
    t = 2.0 * lo                     # the bound is half the kinematic limit
    reach = np.linalg.norm(x0[I_V:I_V + 3]) * t + 0.5 * a * t * t
    assert reach <= np.linalg.norm(xf[I_R:I_R + 3] - x0[I_R:I_R + 3]) * (1 + 1e-9) or \
        a * t <= np.linalg.norm(xf[I_V:I_V + 3] - x0[I_V:I_V + 3]) * (1 + 1e-9)
    # a re-plan close to the pad gets a bound of its own, far below the first plan's
    near = x0.copy()
    near[I_R:I_R + 3], near[I_V:I_V + 3] = [300.0, 10.0, 0.0], [-40.0, 0.0, 0.0]
    assert sigma_bounds(near, xf, pr.vehicle, pr.env.g0_m_s2)[0] < 0.2 * lo


def test_scaling_of_a_problem_with_nothing_to_cover_is_an_error():
    v = config.load_vehicle()
    sc = dataclasses.replace(config.load_scenario(),
                             initial=dataclasses.replace(config.load_scenario().initial, r_I_m=(0.0, 0.0, 0.0),
                                                         v_I_m_s=(0.0, 0.0, 0.0)),
                             final=dataclasses.replace(config.load_scenario().final, v_I_m_s=(0.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="scaling"):
        Scaling.for_problem(v, sc)
