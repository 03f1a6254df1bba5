"""Minimum time of the shipped Szmuk & Acikmese 2018 problem (gnc/data/problems/szmuk2018) against the public
EmbersArc reference, judged in the reference's own statement (szmuk_oracle.py, independent of gnc).

EmbersArc's t_f 3.7711 is where its loop stops, not an optimum: its trust-region weight grows 1.5x per iteration,
so the steps shrink geometrically and it halts while t_f still falls (scenario.toml has the evidence).  So the
issue's "within 1 % of 3.7711" is one-sided: t_f <= 1.01 * 3.7711, and the plan must be feasible in EmbersArc's
problem -- re-integrated by scipy under its dynamics and meeting its every constraint at the nodes -- which is
what keeps a t_f below the reference honest.  One K = 50 PTR solve."""
import dataclasses

import numpy as np
import pytest

from gnc import config
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.scvx import SCvxGuidance

import szmuk_oracle as ea

ND = config.data_path("problems/szmuk2018")


@pytest.fixture(scope="module")
def min_time():
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=ea.K, vehicle=ND / "vehicle.toml",
                                    environment=ND / "environment.toml", scenario=ND / "scenario.toml")
    s = dataclasses.replace(pr.settings, algorithm="ptr", time_budget_s=120.0)
    pr = GuidanceProblem(pr.vehicle, pr.env, pr.scenario, s, pr.case, ea.K)
    x0, q0_fixed = pr.initial_state()
    return SCvxGuidance(pr).solve(x0, q0_fixed)


def test_min_time_is_no_worse_than_the_reference(min_time):
    r = min_time
    assert r.converged, r.message
    assert r.tof_s <= 1.01 * ea.T_F_EMBERSARC
    assert r.t_s[-1] == pytest.approx(r.tof_s)


def test_min_time_plan_is_feasible_in_the_reference_problem(min_time):
    r = min_time
    X, U = ea.from_gnc(r.X), np.asarray(r.U)
    # every interval, flown under FOH thrust with EmbersArc's dynamics, lands on the next node -- to the
    # guidance's own feasibility, tol_virtual = 1e-5 of the scales (O(1) here).  A plan stopped on the cost half
    # of stationarity (ptr_tol_cost) is not polished further: measured 3.1e-6 (the step test alone: 1.1e-8);
    # the same plan flown with t_f 0.1 % off: 1.9e-4
    assert np.max(ea.interval_defects(X, U, r.tof_s)) < 1e-5
    v = ea.violations(X, U)
    assert max(v.values()) < 1e-6, v
    # a minimum-time plan flies at full thrust somewhere: within 1e-5 (2e-6 of T_max = 5; measured 4.3e-6 under)
    assert -v["thrust_max"] < 1e-5
