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
