"""The LCvx planner: lossless tightness, point-mass dynamics, the t_f search, minimum landing error, bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gnc.guidance.lcvx import solve_at_tf, solve_lcvx
from gnc.guidance.lcvx_model import point_mass_rhs

from lcvx_helpers import table2


@pytest.fixture(scope="module")
def nominal():
    prob = table2(K=20)
    return prob, solve_lcvx(prob, "fuel")


def test_nominal_plan_lands_on_the_pad(nominal):
    prob, sol = nominal
    assert sol.status == "converged", sol.message
    assert np.linalg.norm(sol.r_I[-1]) < 1e-3 and np.allclose(sol.v_I[-1], prob.vf_m_s, atol=1e-4)
    assert prob.m_dry_kg <= sol.final_mass_kg < prob.m0_kg
    assert sol.n_solves >= 3 and sol.solve_time_s > 0


def test_lossless_relaxation_is_tight(nominal):
    prob, sol = nominal
    T = np.linalg.norm(sol.T_I, axis=1)
    assert np.max(sol.Gamma - T) <= 1e-3 * prob.thrust_max_n
    assert np.max(T) <= prob.thrust_max_n * (1 + 1e-6)


def test_lossless_with_the_throttle_floor():
    """With a thrust floor the relaxed lower bound is the non-convex one: |T| must still sit above it."""
    from gnc.models.atmosphere import atmosphere_state
    from gnc.models.dynamics import P_AE, P_ATM, P_HSCALE, P_P0, P_RHO0
    prob = table2(K=20).with_(thrust_vac_min_n=65066.25)
    sol = solve_lcvx(prob, "fuel")
    assert sol.converged, sol.message
    p = prob.params
    P = [atmosphere_state(int(p[P_ATM]), h, p[P_RHO0], p[P_P0], p[P_HSCALE])[2] for h in sol.r_I[:, 0]]
    floor = prob.thrust_vac_min_n - p[P_AE] * np.array(P)
    T = np.linalg.norm(sol.T_I, axis=1)
    assert np.all(T >= floor - 1e-3 * prob.thrust_max_n)
    assert np.max(sol.Gamma - T) <= 1e-3 * prob.thrust_max_n


def test_plan_satisfies_the_point_mass_dynamics(nominal):
    """scipy solve_ivp of the exact point mass (Eq. 1 reduced, Eq. 3 gravity, Eq. 15 drag, back pressure)
    under the plan's thrust per unit mass, first-order hold, from the first node to the last."""
    prob, sol = nominal
    u = sol.T_I / sol.m[:, None]

    def rhs(t, y):
        ui = np.array([np.interp(t, sol.t, u[:, i]) for i in range(3)])
        return point_mass_rhs(prob, y[None, :], ui[None, :])[0]

    y0 = np.concatenate([sol.r_I[0], sol.v_I[0], [sol.m[0]]])
    out = solve_ivp(rhs, (0.0, sol.t_f), y0, t_eval=sol.t, rtol=1e-9, atol=1e-6, max_step=0.5)
    err_r = np.max(np.linalg.norm(out.y[0:3].T - sol.r_I, axis=1))
    err_v = np.max(np.linalg.norm(out.y[3:6].T - sol.v_I, axis=1))
    err_m = np.max(np.abs(out.y[6] - sol.m))
    L = np.linalg.norm(prob.r0_m)
    assert err_r < 1e-3 * L and err_v < 2.0 and err_m < 2.0      # 29 km flown, 1.3 km/s braked
    # the planner's own interval-wise check agrees in magnitude
    assert sol.defects["position_m"] < 10.0 and sol.defects["velocity_m_s"] < 2.0


def test_defects_shrink_with_more_nodes():
    d = [solve_lcvx(table2(K=K), "fuel").defects["velocity_m_s"] for K in (12, 24)]
    assert d[1] < 0.5 * d[0]


def test_search_finds_the_minimum_over_a_grid_of_final_times(nominal):
    prob, sol = nominal
    grid = sol.t_f + np.array([-6.0, -3.0, -1.0, 1.0, 3.0, 6.0])
    masses = [solve_at_tf(prob, t).final_mass_kg for t in grid]
    finite = [m for m in masses if math.isfinite(m)]
    assert finite
    assert sol.final_mass_kg >= max(finite) - 2.0      # kg: within the fixed point's and the bracket's slack


def test_landing_error_lands_at_the_target_when_reachable(nominal):
    prob, fuel = nominal
    sol = solve_lcvx(prob, "landing-error")
    assert sol.converged and sol.reachable
    assert sol.landing_error_m < 0.1
    assert sol.final_mass_kg == pytest.approx(fuel.final_mass_kg, abs=2.0)


@pytest.mark.parametrize("cross_range_m", [0.0, 1500.0, 3000.0])
@pytest.mark.parametrize("speed_factor", [0.8, 1.2])
def test_envelope_of_initial_conditions(cross_range_m, speed_factor):
    prob = table2(K=15, cross_range_m=cross_range_m, speed_factor=speed_factor)
    sol = solve_lcvx(prob, "fuel")
    assert sol.converged, sol.message
    assert np.linalg.norm(sol.r_I[-1]) < 1e-3
    assert np.max(sol.Gamma - np.linalg.norm(sol.T_I, axis=1)) <= 1e-3 * prob.thrust_max_n
    tg = math.tan(prob.glide_slope_rad)
    assert np.all(tg * np.linalg.norm(sol.r_I[:, 1:], axis=1) <= sol.r_I[:, 0] + 1e-3)
    assert sol.defects["velocity_m_s"] < 5.0


@pytest.mark.parametrize("change, reason", [
    (dict(m0_kg=float("nan")), "non-finite"),
    (dict(m0_kg=15000.0), "outside"),
    (dict(m0_kg=2000.0), "outside"),
    (dict(r0_m=(-10.0, 0.0, 0.0)), "below the ground"),
    (dict(v0_m_s=(math.inf, 0.0, 0.0)), "non-finite"),
])
def test_bad_input_is_a_status_not_an_exception(change, reason):
    sol = solve_lcvx(table2(K=10).with_(**change), "fuel")
    assert sol.status == "invalid-input" and reason in sol.message
    assert sol.r_I.size == 0


def test_unknown_objective_is_invalid_input():
    assert solve_lcvx(table2(K=10), "fastest").status == "invalid-input"


def test_landing_error_lands_at_the_nearest_reachable_point_when_the_pad_is_not():
    """2 km up, 15 km short of the pad: the 10-degree glide slope about any landing point within reach of
    the start's altitude excludes the pad; the nearest admissible point is 15 km - 2 km / tan(10 deg) =
    3657.4 m short of it (the start sits on that cone), and the dynamics reach it."""
    prob = table2(K=20).with_(r0_m=(2000.0, 0.0, -15000.0), v0_m_s=(-50.0, 0.0, 100.0), tf_guess_s=40.0)
    assert solve_lcvx(prob, "fuel").status == "infeasible"
    sol = solve_lcvx(prob, "landing-error")
    assert sol.status in ("converged", "unsettled") and sol.reachable is False
    bound = 15000.0 - 2000.0 / math.tan(prob.glide_slope_rad)
    assert sol.landing_error_m == pytest.approx(bound, abs=2.0)
    assert abs(sol.landing_point_m[1]) < 1.0 and sol.landing_point_m[2] < 0      # short of the pad, on the line
    assert "out of reach" in sol.message
    assert sol.defects["position_m"] < 10.0 and sol.defects["velocity_m_s"] < 3.0
    # a target 1 % closer to the pad than the reported point is out of reach; the point itself is not
    lp = sol.landing_point_m
    closer = prob.with_(rf_m=(0.0, 0.0, lp[2] * 0.99))
    assert solve_lcvx(closer, "fuel").status == "infeasible"
