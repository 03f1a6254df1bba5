"""The lossless relaxation (Eqs. 27-29) is tight under PTR: Gamma - |T| <= 0.1 % of T_max at every node (issue 12).

Without a price on Gamma the cone ``|T| <= Gamma`` has only the case cost's small price as its dual and the
interior-point solve leaves ``Gamma - |T| ~ mu / price``: 7.2e-3 T_max at all 50 nodes of the non-dimensional
LosslessMass1 (and |T| is not held above T_min where Gamma sits at it).  PTR adds the exact gap penalty of
:func:`gnc.guidance.trust.write_gap_penalty`; the paper loop keeps its Table 1 cost."""
import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from gnc import config
from gnc.guidance.backend import SolverInstance
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.scvx import SCvxGuidance
from gnc.guidance.trust import block_view, write_cost, write_gap_penalty

ND = config.data_path("problems/szmuk2018")


def _problem(case, K, algorithm, files=True, **settings):
    kw = dict(vehicle=ND / "vehicle.toml", environment=ND / "environment.toml",
              scenario=ND / "scenario.toml") if files else {}
    pr = GuidanceProblem.from_files(case, nodes=K, **kw)
    s = dataclasses.replace(pr.settings, algorithm=algorithm, time_budget_s=120.0, **settings)
    return GuidanceProblem(pr.vehicle, pr.env, pr.scenario, s, pr.case, K)


def test_min_fuel_relaxation_is_tight_to_a_thousandth_of_t_max():
    pr = _problem("LosslessMass1", 50, "ptr")
    x0, q0_fixed = pr.initial_state()
    r = SCvxGuidance(pr).solve(x0, q0_fixed)
    assert r.converged, r.message
    eng = pr.vehicle.engine
    T = np.linalg.norm(r.U, axis=1)
    gap = r.Gamma - T
    assert np.max(gap) <= 1e-3 * eng.thrust_max_n
    assert np.min(gap) >= -1e-6 * eng.thrust_max_n                     # Eq. 27
    assert np.min(T) >= eng.thrust_min_n - 1e-3 * eng.thrust_max_n     # so Eq. 29 bounds |T| itself


def test_gap_penalty_is_nonnegative_and_zero_only_when_tight():
    K = 6
    L = SimpleNamespace(iG=np.arange(K), iU=np.arange(K, 4 * K).reshape(K, 3))
    rng = np.random.default_rng(3)
    U_bar = rng.normal(size=(K, 3))
    n, d = np.empty(K), np.empty((K, 3))

    def penalty(U_ref, eps):
        c = np.zeros(4 * K)
        write_gap_penalty(block_view(c, L.iG), block_view(c, L.iU), U_ref, 0.1, eps, n, d)
        return c

    c = penalty(U_bar, 0.0)
    c_soft = penalty(1e-4 * U_bar, 1e-2)                  # the direction faded under |T_bar| ~ eps
    U_off = U_bar.copy()
    U_off[2] = 0.0                                        # no thrust at a node: no direction term there
    assert np.all(penalty(U_off, 0.0)[L.iU[2]] == 0.0) and np.all(np.isfinite(penalty(U_off, 0.0)))
    assert np.all(np.linalg.norm(c_soft[L.iU], axis=1) < 0.1 * 0.2)
    for _ in range(50):                                  # feasible points of Eq. 27: Gamma >= |T|
        U = rng.normal(size=(K, 3))
        G = np.linalg.norm(U, axis=1) + rng.uniform(0.0, 1.0, K)
        assert c[L.iG] @ G + np.sum(c[L.iU] * U) >= 0.0
        assert c_soft[L.iG] @ G + np.sum(c_soft[L.iU] * U) >= 0.0
    tight = 2.0 * U_bar                                   # Gamma = |T| along the reference direction
    assert c[L.iG] @ np.linalg.norm(tight, axis=1) + np.sum(c[L.iU] * tight) == pytest.approx(0.0, abs=1e-12)
    G = np.linalg.norm(tight, axis=1) + 1e-2                # a gap of 1e-2 at every node costs weight * K * 1e-2
    assert c[L.iG] @ G + np.sum(c[L.iU] * tight) == pytest.approx(0.1 * K * 1e-2)


def test_paper_loop_cost_is_unchanged_by_the_gap_penalty():
    costs = []
    for w in (0.0, 1.0):
        pr = _problem("LosslessTime1", 10, "paper", files=False, lossless_gap_weight=w)
        x0, q0_fixed = pr.initial_state()
        inst = SolverInstance(pr, q0_fixed)
        K = pr.K
        U = np.tile([0.5 * pr.vehicle.engine.thrust_max_n, 1.0, 0.0], (K, 1))
        X = np.tile(x0, (K, 1))
        write_cost(pr, inst, X / pr.scaling.x, U / pr.scaling.u, U, 60.0, np.linalg.norm(U, axis=1), 1.0, False)
        costs.append(inst.c.copy())
    np.testing.assert_array_equal(costs[0], costs[1])
