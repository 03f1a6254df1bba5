"""The PTR algorithm (quadratic trust region) on the non-dimensional problem of Szmuk & Acikmese 2018, shipped
as data (gnc/data/problems/szmuk2018), and what "converged" means: a stationary step *and* a plan whose
re-integrated defects are under tol_virtual (checked here against an independent numpy re-integration)."""
import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gnc import config
from gnc.guidance.problem import GuidanceProblem, constraint_violations
from gnc.guidance.scvx import SCvxGuidance

ND = config.data_path("problems/szmuk2018")
T_MIN_TIME_EMBERSARC = 3.7711     # EmbersArc SuccessiveConvexificationFreeFinalTime, K = 50
M_F_MIN_FUEL_EMBERSARC = 1.8643


def nondim(case="SCVxTime1", K=50, **settings):
    pr = GuidanceProblem.from_files(case, nodes=K, vehicle=ND / "vehicle.toml", environment=ND / "environment.toml",
                                    scenario=ND / "scenario.toml")
    s = dataclasses.replace(pr.settings, algorithm="ptr", time_budget_s=120.0, **settings)
    return GuidanceProblem(pr.vehicle, pr.env, pr.scenario, s, pr.case, K)


def rhs(pr):
    """Eq. 1 in vacuum with constant gravity and a constant J, written again in numpy (x up, scalar-last q)."""
    v = pr.vehicle
    c = v.engine.isp_s * pr.env.g0_m_s2
    r_T = np.array([-v.mass.x_cg_wet_m, 0.0, 0.0])
    J = np.diag([v.mass.j_axial_wet_kg_m2, v.mass.j_normal_wet_kg_m2, v.mass.j_normal_wet_kg_m2])

    def f(x, T):
        m, vel, q, w = x[0], x[4:7], x[7:11], x[11:14]
        q1, q2, q3, q4 = q
        C = np.array([[1 - 2 * (q2**2 + q3**2), 2 * (q1*q2 - q3*q4), 2 * (q1*q3 + q2*q4)],
                      [2 * (q1*q2 + q3*q4), 1 - 2 * (q1**2 + q3**2), 2 * (q2*q3 - q1*q4)],
                      [2 * (q1*q3 - q2*q4), 2 * (q2*q3 + q1*q4), 1 - 2 * (q1**2 + q2**2)]])
        Xi = np.array([[q4, -q3, q2], [q3, q4, -q1], [-q2, q1, q4], [-q1, -q2, -q3]])
        Tn = np.sqrt(T @ T + (1e-6 * v.engine.thrust_max_n) ** 2)
        return np.concatenate([[-Tn / c], vel, C @ T / m + np.array([-pr.env.g0_m_s2, 0, 0]), 0.5 * Xi @ w,
                               np.linalg.solve(J, np.cross(r_T, T) - np.cross(w, J @ w))])
    return f


@pytest.fixture(scope="module")
def min_time():
    pr = nondim()
    x0, q0_fixed = pr.initial_state()
    return pr, SCvxGuidance(pr).solve(x0, q0_fixed)


def test_min_time_converges_from_a_cold_start(min_time):
    pr, r = min_time
    assert r.converged, r.message
    assert r.algorithm == "ptr" and r.iterations <= 60
    assert r.reintegration_defect < pr.settings.tol_virtual
    # EmbersArc stops where its trust-region weight, raised 1.5x per iteration, freezes the step; the converged
    # plan here (stationary, defects 2e-9) is 1.7 % faster: measured 3.7081
    assert 0.97 < r.tof_s / T_MIN_TIME_EMBERSARC <= 1.0
    assert np.all(np.abs(r.U[-1, 1:]) < 1e-6 * pr.vehicle.engine.thrust_max_n)   # scenario.final_thrust_axial
    viol = constraint_violations(pr, r.X, r.U)
    assert max(viol["thrust_max"], viol["thrust_min"]) < 1e-6 and viol["gimbal"] < 1e-6 and viol["tilt"] < 1e-6
    assert viol["glide_slope"] < 1e-6 and viol["omega"] < 1e-6


def test_every_interval_re_integrates_onto_the_next_node(min_time):
    pr, r = min_time
    f = rhs(pr)
    worst = 0.0
    for k in range(pr.K - 1):
        t0, t1 = r.t_s[k], r.t_s[k + 1]

        def u(t, k=k, t0=t0, t1=t1):
            lam = (t - t0) / (t1 - t0)
            return (1 - lam) * r.U[k] + lam * r.U[k + 1]
        sol = solve_ivp(lambda t, x: f(x, u(t)), (t0, t1), r.X[k], rtol=1e-10, atol=1e-12)
        worst = max(worst, float(np.max(np.abs(sol.y[:, -1] - r.X[k + 1]) / pr.scaling.x)))
    assert worst < 10 * pr.settings.tol_virtual
    assert r.reintegration_defects["position_m"] < pr.scaling.x[1] * pr.settings.tol_virtual


def test_a_plan_that_is_not_feasible_to_tolerance_is_never_converged():
    pr = nondim(K=20, tol_virtual=1e-14, max_iterations=25)
    x0, q0_fixed = pr.initial_state()
    r = SCvxGuidance(pr).solve(x0, q0_fixed)
    assert r.status == "max-iterations" and not r.converged
    assert r.reintegration_defect > 1e-14 and np.isfinite(r.reintegration_defect)


def test_warm_restart_from_the_converged_plan_does_not_move(min_time):
    pr, r = min_time
    x0, q0_fixed = pr.initial_state()
    assert not pr.structure(q0_fixed).trust_rows          # PTR: no Eq. 19-20 rows (its trust region is the cost)
    again = SCvxGuidance(pr).solve(x0, q0_fixed, reference=(r.X, r.U, r.sigma_s))
    # its first subproblem is solved tightly (a coarse 1e-4 one walked on for 8 iterations without the rows)
    assert again.converged and again.iterations <= 2
    assert abs(again.tof_s - r.tof_s) < 1e-3 * r.tof_s


def test_cost_stationarity_stops_where_the_step_test_would_at_the_same_plan(min_time):
    """With the cost half of stationarity (ptr_tol_cost) the loop stops once an accepted step between feasible
    plans no longer moves t_f; the step test alone waits for the iterates to stop sliding along directions t_f
    does not see -- same plan to 1e-4 of t_f, both feasible (measured: 13 against 22 iterations)."""
    pr, r = min_time
    assert pr.settings.ptr_tol_cost > 0
    x0, q0_fixed = pr.initial_state()
    step_only = SCvxGuidance(nondim(ptr_tol_cost=0.0)).solve(x0, q0_fixed)
    assert step_only.converged and r.converged
    assert r.iterations < step_only.iterations
    assert abs(r.tof_s - step_only.tof_s) < 1e-4 * step_only.tof_s
    assert max(r.reintegration_defect, step_only.reintegration_defect) < pr.settings.tol_virtual


def test_min_fuel_reaches_the_published_final_mass():
    pr = nondim("LosslessMass1")
    x0, q0_fixed = pr.initial_state()
    r = SCvxGuidance(pr).solve(x0, q0_fixed)
    assert r.converged, r.message
    assert abs(r.final_mass_kg / M_F_MIN_FUEL_EMBERSARC - 1.0) < 0.005
    assert r.reintegration_defect < pr.settings.tol_virtual
