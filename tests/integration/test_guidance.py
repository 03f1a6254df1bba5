"""End-to-end guidance: converged SCVxTime1 checked against an independent nonlinear re-integration
(scipy solve_ivp on a numpy right-hand side written from Eq. 1, 3, 15 with scipy's Rotation), constraints,
warm starts, all 16 cases, and bad input."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from gnc.guidance.cases import CASES
from gnc.guidance.problem import GuidanceProblem, constraint_violations
from gnc.guidance.reference import warm_start
from gnc.guidance.scvx import SCvxGuidance
from gnc.models.atmosphere import us76


@pytest.fixture(scope="module")
def solved():
    pr = GuidanceProblem.from_files("SCVxTime1")
    g = SCvxGuidance(pr)
    x0, q0_fixed = pr.initial_state()
    return pr, g, g.solve(x0, q0_fixed)


def rhs_numpy(pr):
    """Eq. 1 written again, independently of gnc.models.dynamics (numpy + scipy Rotation)."""
    v, e = pr.vehicle, pr.env
    mp = v.mass
    isp_g0 = v.engine.isp_s * e.g0_m_s2
    S, cax, Ae = v.geometry.reference_area_m2, v.aero.c_ax, v.engine.nozzle_exit_area_m2

    def frac(m):
        return (m - mp.dry_mass_kg) / (mp.wet_mass_kg - mp.dry_mass_kg)

    def f(x, T_B):
        m, r, vel, q, w = x[0], x[1:4], x[4:7], x[7:11], x[11:14]
        _T, P, rho, _a = us76(r[0])
        g = e.g0_m_s2 * (e.earth_radius_m / (e.earth_radius_m + r[0])) ** 2
        C_IB = Rotation.from_quat(q / np.linalg.norm(q)).as_matrix() * 1.0
        # C_IB from the (possibly non-unit) quaternion exactly as the polynomial form of gnc.frames
        q1, q2, q3, q4 = q
        C_IB = np.array([[1 - 2 * (q2**2 + q3**2), 2 * (q1*q2 - q3*q4), 2 * (q1*q3 + q2*q4)],
                         [2 * (q1*q2 + q3*q4), 1 - 2 * (q1**2 + q3**2), 2 * (q2*q3 - q1*q4)],
                         [2 * (q1*q3 - q2*q4), 2 * (q2*q3 + q1*q4), 1 - 2 * (q1**2 + q2**2)]])
        F_aero_I = -0.5 * rho * np.linalg.norm(vel) * S * cax * vel
        x_cg = mp.x_cg_dry_m + frac(m) * (mp.x_cg_wet_m - mp.x_cg_dry_m)
        J = np.diag([mp.j_axial_dry_kg_m2 + frac(m) * (mp.j_axial_wet_kg_m2 - mp.j_axial_dry_kg_m2),
                     mp.j_normal_dry_kg_m2 + frac(m) * (mp.j_normal_wet_kg_m2 - mp.j_normal_dry_kg_m2),
                     mp.j_normal_dry_kg_m2 + frac(m) * (mp.j_normal_wet_kg_m2 - mp.j_normal_dry_kg_m2)])
        M_B = np.cross([-x_cg, 0, 0], T_B) + np.cross([v.aero.x_cp_m - x_cg, 0, 0], C_IB.T @ F_aero_I)
        Xi = np.array([[q4, -q3, q2], [q3, q4, -q1], [-q2, q1, q4], [-q1, -q2, -q3]])
        Tn = np.sqrt(T_B @ T_B + (1e-6 * v.engine.thrust_max_n) ** 2)
        return np.concatenate([[-(Tn + Ae * P) / isp_g0], vel,
                               (C_IB @ T_B + F_aero_I) / m + np.array([-g, 0, 0]),
                               0.5 * Xi @ w, np.linalg.solve(J, M_B - np.cross(w, J @ w))])
    return f


def foh(res, t):
    k = min(int(t / res.t_s[-1] * (res.K - 1)), res.K - 2)
    lam = (t - res.t_s[k]) / (res.t_s[k + 1] - res.t_s[k])
    return (1 - lam) * res.U[k] + lam * res.U[k + 1]


def test_converges_to_a_physical_plan(solved):
    pr, _g, res = solved
    assert res.status == "converged"
    assert 30.0 < res.tof_s < 200.0
    assert pr.vehicle.mass.dry_mass_kg < res.final_mass_kg < pr.vehicle.mass.wet_mass_kg
    np.testing.assert_allclose(res.X[-1, 1:], pr.final_state()[1:], atol=1e-4)   # solver accuracy


def test_every_interval_lands_on_the_next_node(solved):
    pr, _g, res = solved
    f = rhs_numpy(pr)
    worst_r, worst_v = 0.0, 0.0
    for k in range(res.K - 1):
        sol = solve_ivp(lambda t, x: f(x, foh(res, t)), (res.t_s[k], res.t_s[k + 1]), res.X[k],
                        rtol=1e-11, atol=1e-9, method="DOP853")
        xe = sol.y[:, -1]
        worst_r = max(worst_r, np.linalg.norm(xe[1:4] - res.X[k + 1, 1:4]))
        worst_v = max(worst_v, np.linalg.norm(xe[4:7] - res.X[k + 1, 4:7]))
    assert worst_r < 1e-2, worst_r
    assert worst_v < 1e-3, worst_v


def test_open_loop_from_the_initial_state_reaches_the_target(solved):
    pr, _g, res = solved
    f = rhs_numpy(pr)
    sol = solve_ivp(lambda t, x: f(x, foh(res, t)), (0.0, res.t_s[-1]), res.X[0], rtol=1e-11, atol=1e-9,
                    method="DOP853")
    xe = sol.y[:, -1]
    # the body weathervanes (CP above CG, statically stable), so attitude errors do not grow: tight bounds hold
    assert np.linalg.norm(xe[1:4]) < 1.0
    assert np.linalg.norm(xe[4:7] - pr.final_state()[4:7]) < 0.1


def test_constraints_hold_at_every_node(solved):
    pr, _g, res = solved
    viol = constraint_violations(pr, res.X, res.U)
    tol = {"mass": 1e-3, "glide_slope": 1e-2, "tilt": 1e-6, "omega": 1e-6, "quat_norm": 1e-5, "aoa": 1e-3,
           "gimbal": 1e-4, "thrust_max": 1.0, "thrust_min": 1.0}
    for k, v in viol.items():
        assert v <= tol[k], (k, v)


def test_converged_plan_is_a_fixed_point(solved):
    """A restart from the converged plan does not move: it is a local optimum, not a stall."""
    pr, g, res = solved
    x0, q0_fixed = pr.initial_state()
    again = g.solve(x0, q0_fixed, reference=(res.X, res.U, res.sigma_s))
    assert again.status == "converged"
    assert again.iterations <= 2
    assert abs(again.tof_s - res.tof_s) < 1e-2 * res.tof_s


def test_warm_start_needs_fewer_iterations_than_cold(solved):
    pr, g, res = solved
    t_e = 10.0
    x_now = np.array([np.interp(t_e, res.t_s, res.X[:, j]) for j in range(14)])
    x_now[7:11] /= np.linalg.norm(x_now[7:11])
    Xw, Uw, sw = warm_start(res.t_s, res.X, res.U, t_e, x_now, pr.K)
    np.testing.assert_allclose(Xw[0], x_now)
    assert sw == pytest.approx(res.tof_s - t_e)
    warm = g.solve(x_now, True, reference=(Xw, Uw, sw))
    cold = g.solve(x_now, True)
    assert warm.status == "converged" and cold.status == "converged"
    assert warm.iterations < cold.iterations
    np.testing.assert_allclose(warm.X[0], x_now, rtol=1e-7, atol=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_all_16_cases_converge_from_table2(name):
    pr = GuidanceProblem.from_files(name)
    g = SCvxGuidance(pr)
    x0, q0_fixed = pr.initial_state()
    res = g.solve(x0, q0_fixed)
    assert res.status == "converged", res.message
    assert pr.vehicle.mass.dry_mass_kg < res.final_mass_kg
    if res.Gamma is not None:     # the lossless relaxation is tight (Eq. 27) to 1 % of T_max
        assert np.max(res.Gamma - np.linalg.norm(res.U, axis=1)) < 0.01 * pr.vehicle.engine.thrust_max_n


@pytest.mark.parametrize("mutate,expect", [
    (lambda x: x.__setitem__(2, np.nan), "NaN"),
    (lambda x: x.__setitem__(5, np.inf), "NaN or infinite"),
    (lambda x: x.__setitem__(0, 2000.0), "dry mass"),
])
def test_bad_initial_state_is_invalid_input(solved, mutate, expect):
    pr, g, _ = solved
    x0, q0_fixed = pr.initial_state()
    mutate(x0)
    res = g.solve(x0, q0_fixed)
    assert res.status == "invalid-input" and expect in res.message and not res.converged


def test_negative_budget_and_bad_reference(solved):
    pr, g, res = solved
    x0, q0_fixed = pr.initial_state()
    assert g.solve(x0, q0_fixed, budget_s=-1.0).status == "invalid-input"
    bad = res.X.copy()
    bad[3, 2] = np.nan
    assert g.solve(x0, q0_fixed, reference=(bad, res.U, res.sigma_s)).status == "invalid-input"


def test_tiny_budget_stops_with_budget_exceeded(solved):
    pr, g, _ = solved
    x0, q0_fixed = pr.initial_state()
    res = g.solve(x0, q0_fixed, budget_s=1e-4)
    assert res.status == "budget-exceeded" and res.timing_s["total"] < 1.0


def test_unknown_case_and_too_few_nodes():
    with pytest.raises(ValueError, match="unknown case"):
        GuidanceProblem.from_files("SCVxSpeed1")
    with pytest.raises(ValueError, match="K must be >= 3"):
        GuidanceProblem.from_files("SCVxTime1", nodes=2)


def test_unreachable_target_ends_without_convergence():
    pr = GuidanceProblem.from_files("SCVxTime1")
    g = SCvxGuidance(pr)
    x0, q0_fixed = pr.initial_state()
    x0[0] = 2800.0          # 50 kg of propellant cannot stop 1.3 km/s
    res = g.solve(x0, q0_fixed, budget_s=20.0)
    assert res.status in ("max-iterations", "solver-failed", "budget-exceeded")
    assert not res.converged


def test_pluggable_subsolver_runs_the_same_loop():
    """A backend that solves each snapshot separately (as the CVXPY baselines do) reproduces the loop."""
    from gnc.guidance.scvx import clarabel_subsolution
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=15)
    g = SCvxGuidance(pr)
    x0, q0_fixed = pr.initial_state()
    ref = g.solve(x0, q0_fixed)
    seen = []
    g.subsolver = lambda sp, tol, left: clarabel_subsolution(sp.layout, sp.solve_clarabel(tol))
    g.on_subproblem = lambda it, make, tol, sub: seen.append((it, make().sigma_bar, sub.status))
    again = g.solve(x0, q0_fixed)
    assert again.status == "converged" and again.iterations == ref.iterations
    assert [h.accepted for h in again.history] == [h.accepted for h in ref.history]
    assert abs(again.tof_s - ref.tof_s) < 1e-6 * ref.tof_s
    assert [s[0] for s in seen] == list(range(1, again.iterations + 1))


def _stalled_replan(**settings):
    """The SCVxTime1 re-plan of the nominal closed loop at t = 60 s (state and warm start recorded from the
    flight, tests/data/replan_stall_scvxtime1.npz): its best linearisation keeps defects of ~9e-5 in the
    first interval, however many iterations run."""
    import dataclasses
    from pathlib import Path

    from gnc import config
    from gnc.guidance.cases import get_case
    d = np.load(Path(__file__).resolve().parents[1] / "data" / "replan_stall_scvxtime1.npz")
    sc = dataclasses.replace(config.load_scenario(), q_max_pa=3000.0, alpha_max_deg=5.0)   # the FSW's STC
    g = dataclasses.replace(config.load_guidance(), **settings)
    pr = GuidanceProblem(config.load_vehicle(), config.load_environment(), sc, g, get_case("SCVxTime1"), 30)
    return pr, SCvxGuidance(pr).solve(d["x0"], True, reference=(d["X"], d["U"], float(d["sigma"])))


def test_a_stationary_plan_with_stalled_small_defects_is_converged():
    pr, r = _stalled_replan()
    assert r.converged and "stalled" in r.message and r.iterations < 10
    d = r.history[-1].defect_max
    assert pr.settings.tol_virtual < d < pr.settings.tol_virtual_stall
    assert r.X[-1, 0] > pr.vehicle.mass.dry_mass_kg and r.sigma_s > 0
    # the same stall above the stall tolerance is not converged: the loop runs to its cap
    _pr, r2 = _stalled_replan(tol_virtual_stall=0.5 * d, max_iterations=15)
    assert r2.status == "max-iterations" and r2.iterations == 15
