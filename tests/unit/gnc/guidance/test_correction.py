"""The second-order correction of a PTR step (gnc.guidance.correction): the linearisation error it adds to the
offsets is that of the discrete model (zero at the reference, quadratic in the step), and the corrected
candidate is closer to the nonlinear dynamics than the step it corrects."""
import dataclasses

import numpy as np
import pytest

from gnc.guidance.correction import linearisation_error
from gnc.guidance.discretize import Workspace, discretize
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.start import starting_reference
from gnc.models.dynamics import NX


def _reference(K=10):
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=K)
    x0, q0 = pr.initial_state()
    X, U, sigma, _ = starting_reference(pr, x0, pr.final_state(), q0, None, start="guess")
    ws = Workspace(K)
    discretize(ws, X, U, sigma, np.full(K, pr.vehicle.aero.c_ax), pr.params, pr.settings.integration_substeps)
    return pr, X, U, sigma, ws


def _error(pr, ws_ref, X, U, sigma):
    K = X.shape[0]
    ws = Workspace(K)
    discretize(ws, X, U, sigma, np.full(K, pr.vehicle.aero.c_ax), pr.params, pr.settings.integration_substeps)
    e = np.empty((K - 1, NX))
    linearisation_error(ws_ref.A, ws_ref.Bm, ws_ref.Bp, ws_ref.S, ws_ref.z, ws.x_prop, X, U, sigma, e)
    return e


def test_linearisation_error_is_zero_at_the_reference_and_quadratic_in_the_step():
    pr, X, U, sigma, ws = _reference()
    assert np.max(np.abs(_error(pr, ws, X, U, sigma) / pr.scaling.x)) < 1e-9
    rng = np.random.default_rng(7)
    dX = rng.normal(size=X.shape) * pr.scaling.x * 1e-3
    dX[:, 7:11] = 0.0                                     # keep the quaternions unit
    dU = rng.normal(size=U.shape) * pr.scaling.u * 1e-3
    e1 = np.max(np.abs(_error(pr, ws, X + dX, U + dU, sigma + 0.05) / pr.scaling.x))
    e2 = np.max(np.abs(_error(pr, ws, X + 2 * dX, U + 2 * dU, sigma + 0.1) / pr.scaling.x))
    assert e1 > 0 and e2 / e1 == pytest.approx(4.0, rel=0.15)     # O(step^2): the model is the exact linearisation


def test_corrected_steps_converge_in_fewer_iterations_on_the_nondimensional_problem():
    """Same loop, same problem (K = 50 non-dimensional minimum time): with the correction the iterates keep to
    the dynamics and the loop converges in fewer iterations to the same t_f (measured 30 -> 20)."""
    from gnc import config
    from gnc.guidance.scvx import SCvxGuidance
    nd = config.data_path("problems/szmuk2018")
    base = GuidanceProblem.from_files("SCVxTime1", nodes=50, vehicle=nd / "vehicle.toml",
                                      environment=nd / "environment.toml", scenario=nd / "scenario.toml")
    out = []
    for soc in (False, True):
        s = dataclasses.replace(base.settings, algorithm="ptr", ptr_second_order=soc, time_budget_s=120.0)
        pr = GuidanceProblem(base.vehicle, base.env, base.scenario, s, base.case, 50)
        x0, q0 = pr.initial_state()
        out.append(SCvxGuidance(pr).solve(x0, q0))
    plain, corrected = out
    assert plain.converged and corrected.converged
    assert corrected.iterations < plain.iterations
    assert corrected.tof_s == pytest.approx(plain.tof_s, rel=1e-3)
