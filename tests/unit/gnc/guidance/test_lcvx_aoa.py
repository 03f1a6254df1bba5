"""The LCvx angle-of-attack cone (Eq. 10 on the thrust direction) under the flight software's settings."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gnc.guidance.lcvx import lcvx_reference, problem_from_guidance, solve_lcvx
from gnc.guidance.problem import angle_of_attack, dynamic_pressure
from gnc.models.atmosphere import atmosphere_state
from gnc.models.dynamics import P_ATM, P_HSCALE, P_P0, P_RHO0

from lcvx_helpers import guidance_problem

Q_MAX, ALPHA = 3000.0, 5.0          # flight_sw/data/fsw.toml: stc_q_max_pa, stc_alpha_max_deg


@pytest.fixture(scope="module")
def fsw_problem():
    gp = guidance_problem(20)
    return problem_from_guidance(gp, aoa=True).with_(q_max_pa=Q_MAX, alpha_max_rad=math.radians(ALPHA))


def test_thrust_within_the_cone_wherever_q_exceeds_the_limit(fsw_problem):
    sol = solve_lcvx(fsw_problem)
    assert sol.converged, sol.message
    p = fsw_problem.params
    rho = np.array([atmosphere_state(int(p[P_ATM]), h, p[P_RHO0], p[P_P0], p[P_HSCALE])[0] for h in sol.r_I[:, 0]])
    Q = 0.5 * rho * np.sum(sol.v_I ** 2, axis=1)
    T = np.linalg.norm(sol.T_I, axis=1)
    lit = (T > 1e-3 * fsw_problem.thrust_max_n) & (Q > Q_MAX)
    assert lit.sum() >= 3
    cosang = np.sum(-sol.v_I[lit] * sol.T_I[lit], axis=1) / (T[lit] * np.linalg.norm(sol.v_I[lit], axis=1))
    assert np.degrees(np.arccos(np.clip(cosang, -1, 1))).max() <= ALPHA + 0.1
    # the cone costs propellant: the plan without it is lighter on fuel
    free = solve_lcvx(fsw_problem.with_(q_max_pa=0.0))
    assert free.final_mass_kg > sol.final_mass_kg


def test_6dof_guess_respects_the_limit_where_lit():
    gp = guidance_problem(20)
    import dataclasses
    gp = dataclasses.replace(gp, scenario=dataclasses.replace(gp.scenario, q_max_pa=Q_MAX, alpha_max_deg=ALPHA))
    X, U, sigma, sol = lcvx_reference(gp)
    assert X is not None and sol.converged
    Q = dynamic_pressure(gp, X)
    lit = (np.linalg.norm(U, axis=1) > 1e-3 * gp.vehicle.engine.thrust_max_n) & (Q > Q_MAX)
    aoa = np.degrees(np.pi - angle_of_attack(X))
    assert np.all(aoa[lit][1:] <= ALPHA + 0.5)          # node 0 keeps the free initial attitude of the plan


def _angle_off_flow_deg(sol, prob):
    """Per node: Q (Pa), |T| (N) and the angle between the thrust and -v (deg)."""
    p = prob.params
    rho = np.array([atmosphere_state(int(p[P_ATM]), h, p[P_RHO0], p[P_P0], p[P_HSCALE])[0] for h in sol.r_I[:, 0]])
    Q = 0.5 * rho * np.sum(sol.v_I ** 2, axis=1)
    T = np.linalg.norm(sol.T_I, axis=1)
    cosang = np.sum(-sol.v_I * sol.T_I, axis=1) / np.maximum(T * np.linalg.norm(sol.v_I, axis=1), 1e-9)
    return Q, T, np.degrees(np.arccos(np.clip(cosang, -1, 1)))


def test_soft_cone_is_the_hard_cone_where_that_is_feasible(fsw_problem):
    """The exact penalty: without the throttle floor the hard cone has a plan, and the soft cone uses no slack,
    keeps the cone wherever its own Q exceeds the limit, and costs no more propellant (its trigger is the
    plan's own Q; the hard cone's sticky trigger also holds nodes whose Q fell below the limit)."""
    hard = solve_lcvx(fsw_problem)
    soft = solve_lcvx(fsw_problem.with_(aoa_penalty=1.0))
    assert hard.converged and soft.converged, (hard.message, soft.message)
    assert soft.aoa_slack_m_s2.shape == (fsw_problem.K,)
    assert soft.aoa_slack_m_s2.max() < 1e-3
    Q, T, ang = _angle_off_flow_deg(soft, fsw_problem)
    lit = (T > 1e-3 * fsw_problem.thrust_max_n) & (Q > Q_MAX)
    assert lit.sum() >= 3 and ang[lit].max() <= ALPHA + 0.1
    assert soft.final_mass_kg >= hard.final_mass_kg - 2.0


def test_soft_cone_plans_with_the_throttle_floor_where_the_hard_one_cannot():
    """The flight software's problem (cone alpha_max + gimbal above 3 kPa, the lit engine's floor): from
    Table 2 the hard cone has no settled plan; the soft one converges, within a degree of the cone wherever
    Q exceeds the trigger, and pays for the cone in propellant."""
    gp = guidance_problem(20)
    floor = gp.vehicle.engine.thrust_vac_min_n
    prob = problem_from_guidance(gp, aoa=True).with_(q_max_pa=Q_MAX, thrust_vac_min_n=floor)
    cone = math.degrees(prob.alpha_max_rad)
    hard = solve_lcvx(prob)
    soft = solve_lcvx(prob.with_(aoa_penalty=1.0))
    assert not hard.converged
    assert soft.converged, soft.message
    Q, T, ang = _angle_off_flow_deg(soft, prob)
    assert np.all(T >= floor - prob.params[1] * 101325.0 - 1.0)     # lit throughout: never under the net floor
    hi = Q > Q_MAX
    assert hi.sum() >= 5 and ang[hi].max() <= cone + 1.0
    free = solve_lcvx(prob.with_(q_max_pa=0.0))
    assert free.converged and free.final_mass_kg > soft.final_mass_kg + 100.0
    assert ang[hi].max() + 10.0 < _angle_off_flow_deg(free, prob)[2][hi].max()
