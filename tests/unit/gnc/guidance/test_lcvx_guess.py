"""initial_guess_6dof: the LCvx plan in the 6-DoF guidance's state / control layout."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gnc.frames import dcm_IB, tilt_angle
from gnc.guidance.lcvx import initial_guess_6dof, lcvx_reference
from gnc.guidance.problem import angle_of_attack, dynamic_pressure
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NU, NX

from lcvx_helpers import guidance_problem


@pytest.fixture(scope="module")
def guess():
    gp = guidance_problem(20)
    X, U, sigma, sol = lcvx_reference(gp, aoa=False)
    return gp, X, U, sigma, sol


def test_layout_and_boundary_values(guess):
    gp, X, U, sigma, sol = guess
    assert X.shape == (gp.K, NX) and U.shape == (gp.K, NU)
    x0 = gp.initial_state()[0]
    assert np.allclose(X[0, [I_M, I_R, I_R + 1, I_R + 2, I_V, I_V + 1, I_V + 2]],
                       x0[[I_M, I_R, I_R + 1, I_R + 2, I_V, I_V + 1, I_V + 2]])
    assert np.allclose(X[-1, I_Q:I_Q + 4], gp.final_state()[I_Q:I_Q + 4])
    assert sigma == pytest.approx(sol.t_f)
    assert np.allclose(np.linalg.norm(X[:, I_Q:I_Q + 4], axis=1), 1.0)


def test_body_x_along_the_thrust_and_within_the_limits(guess):
    gp, X, U, sigma, sol = guess
    T = np.linalg.norm(U, axis=1)
    lit = T > 1e-3 * gp.vehicle.engine.thrust_max_n
    # the thrust is the plan's, rotated into the body frame
    for k in range(gp.K):
        assert np.allclose(dcm_IB(X[k, I_Q:I_Q + 4]) @ U[k], sol.T_I[k], atol=1e-6 * gp.vehicle.engine.thrust_max_n)
    inner = lit.copy()
    inner[-1] = False
    # x_B along the thrust, except above Q_max where the thrust is farther than alpha_max from -v: there the
    # body sits at alpha_max from -v, towards the thrust (the gimbal takes the rest)
    v = X[:, I_V:I_V + 3]
    off = np.degrees(np.arccos(np.clip(np.sum(-v * sol.T_I, axis=1) / np.maximum(
        np.linalg.norm(v, axis=1) * np.linalg.norm(sol.T_I, axis=1), 1e-9), -1, 1)))
    turned = inner & (dynamic_pressure(gp, X) > gp.scenario.q_max_pa) & (off > gp.scenario.alpha_max_deg)
    along = inner & ~turned
    assert np.all(np.linalg.norm(U[along, 1:], axis=1) <= 1e-6 * T[along])
    aoa = np.degrees(np.pi - angle_of_attack(X))
    assert np.allclose(aoa[turned], gp.scenario.alpha_max_deg, atol=1e-6)
    gimbal = math.radians(gp.vehicle.engine.gimbal_max_deg)
    assert np.arccos(U[-1, 0] / T[-1]) <= gimbal + 1e-6                          # upright, within the gimbal
    tilt = np.array([tilt_angle(q) for q in X[:, I_Q:I_Q + 4]])
    assert np.all(tilt <= math.radians(gp.vehicle.limits.tilt_max_deg) + 1e-6)
    w = np.linalg.norm(X[:, I_W:I_W + 3], axis=1)
    assert np.all(w <= math.radians(gp.vehicle.limits.omega_max_deg_s) + 1e-9)
    assert np.all(X[:, I_W] == 0.0)


def test_public_wrapper_matches():
    gp = guidance_problem(20)
    X, U, sigma = initial_guess_6dof(gp, aoa=False)
    assert X.shape == (gp.K, NX) and np.isfinite(sigma)


def test_no_plan_gives_none_and_the_reason():
    gp = guidance_problem(20)
    x0 = gp.initial_state()[0].copy()
    x0[I_M] = np.nan
    X, U, sigma, sol = lcvx_reference(gp, x0, q0_fixed=False)
    assert X is None and sol.status == "invalid-input"


def test_lcvx_cold_start_setting_starts_the_loop_from_the_lcvx_plan():
    """``Guidance.start = "lcvx"``: the loop's first reference is the LCvx plan (pinned to x0); "guess" keeps
    the straight line; an unknown start is refused naming the field; another target falls back to the guess."""
    import dataclasses

    from gnc.config import ConfigError
    from gnc.guidance.problem import GuidanceProblem
    from gnc.guidance.reference import cold_guess
    from gnc.guidance.start import cold_reference
    gp = guidance_problem(20)
    lc = GuidanceProblem(gp.vehicle, gp.env, gp.scenario, dataclasses.replace(gp.settings, start="lcvx"),
                         gp.case, gp.K)
    x0, q0_fixed = lc.initial_state()
    xf = lc.final_state()
    X, U, sigma = cold_reference(lc, x0, xf, q0_fixed)
    Xl, Ul, sl = initial_guess_6dof(lc, x0, q0_fixed)
    np.testing.assert_array_equal(X, Xl)
    assert sigma == sl != lc.scenario.tof_guess_s
    Xg = cold_reference(gp, x0, xf, q0_fixed)[0]
    Xc = cold_guess(x0, xf, gp.K, gp.scenario.tof_guess_s, gp.env.g0_m_s2, gp.vehicle.mass.dry_mass_kg, q0_fixed,
                    gp.vehicle.engine.thrust_max_n, True)[0]
    np.testing.assert_array_equal(Xg, Xc)
    xf2 = xf.copy()
    xf2[I_R + 1] += 50.0
    np.testing.assert_array_equal(cold_reference(lc, x0, xf2, q0_fixed)[0][:, I_R + 1],
                                  cold_guess(x0, xf2, gp.K, gp.scenario.tof_guess_s, gp.env.g0_m_s2,
                                             gp.vehicle.mass.dry_mass_kg, q0_fixed, gp.vehicle.engine.thrust_max_n,
                                             True)[0][:, I_R + 1])
    with pytest.raises(ConfigError, match="start"):
        dataclasses.replace(gp.settings, start="lcvx3").validate()
