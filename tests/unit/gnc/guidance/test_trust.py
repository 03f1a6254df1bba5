"""The PTR trust region (gnc.guidance.trust): per-column metric, and a quadratic term centred on the reference."""
import dataclasses

import numpy as np
import pytest

from gnc.guidance.backend import trust_columns
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.scvx import SCvxGuidance
from gnc.models.dynamics import NU, NX


def _ptr(nodes=8, **settings):
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=nodes)
    s = dataclasses.replace(pr.settings, algorithm="ptr", **settings)
    return GuidanceProblem(pr.vehicle, pr.env, pr.scenario, s, pr.case, pr.K)


@pytest.mark.parametrize("axial", [1.0, 1e-3])
def test_quadratic_trust_term_is_centred_on_the_reference_in_its_metric(axial):
    """``w |z - z_bar|^2_M`` has its minimum at the reference whatever the metric M: the gradient of the trust
    part of the cost, ``P z + c_tr``, vanishes at ``z_bar`` (a metric on P alone would move the centre)."""
    pr = _ptr(ptr_trust_thrust_axial=axial)
    g = SCvxGuidance(pr)
    x0, q0 = pr.initial_state()
    w = 0.7
    sub = g.first_subproblem(x0, q0, radius=w)
    inst, L = sub.instance, sub.layout
    cols = trust_columns(L)
    z_bar = np.concatenate([sub.X_bar.ravel(), sub.U_bar.ravel(), [sub.sigma_bar]])
    c_trust = sub.c.copy()
    P = inst.P.toarray()[np.ix_(cols, cols)]
    sub0 = g.first_subproblem(x0, q0, radius=0.0)        # the case cost and penalties alone
    c_trust[cols] -= sub0.c[cols]
    assert np.allclose(P @ z_bar + c_trust[cols], 0.0, atol=1e-12)
    # the metric: the axial thrust columns carry the factor, everything else the full weight
    d = np.diag(P) / (2 * w)
    du = d[pr.K * NX:-1].reshape(pr.K, NU)
    assert np.allclose(du[:, 0], axial) and np.allclose(du[:, 1:], 1.0)
    assert np.allclose(d[:pr.K * NX], 1.0) and d[-1] == 1.0


def test_metric_is_validated():
    with pytest.raises(Exception, match="ptr_trust_thrust_axial"):
        _ptr(ptr_trust_thrust_axial=0.0).settings.validate()


def test_virtual_control_weight_is_ptr_own_and_the_weight_set_for_the_paper_loop():
    from gnc.guidance.trust import stc_weight, virtual_control_weight
    for case, w_set in (("SCVxTime1", 1), ("SCVxTime2", 2)):
        paper = GuidanceProblem.from_files(case, nodes=5)
        assert paper.settings.algorithm == "paper"
        assert virtual_control_weight(paper) == paper.settings.weights(w_set).w_nu
        assert stc_weight(paper) == paper.settings.stc_buffer_weight
        s = dataclasses.replace(paper.settings, algorithm="ptr")
        ptr = GuidanceProblem(paper.vehicle, paper.env, paper.scenario, s, paper.case, paper.K)
        assert virtual_control_weight(ptr) == s.ptr_w_nu > 0
        # the AoA buffer is never cheaper than the virtual control it competes with (both exact penalties)
        assert stc_weight(ptr) >= virtual_control_weight(ptr)
        s0 = dataclasses.replace(s, ptr_w_nu=0.0)                  # 0: the weight set's
        ptr0 = GuidanceProblem(paper.vehicle, paper.env, paper.scenario, s0, paper.case, paper.K)
        assert virtual_control_weight(ptr0) == s.weights(w_set).w_nu


def _peak_bytes(fn, calls=3):
    import tracemalloc
    fn()
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    for _ in range(calls):
        fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak - base


def test_ptr_cost_writers_allocate_no_arrays():
    """House rule: the SCvx iteration allocates nothing.  The PTR cost (trust term and lossless gap penalty)
    is written through views and buffers of TrustRegionInstance: the peak traced memory of a call does not
    grow with K (what is left is Python objects; the fancy-indexed version grew by a (K, 14) array, 10 kB at
    K = 30)."""
    from gnc.guidance.trust import TrustRegionInstance, write_cost, write_gap_penalty
    peaks = []
    for K in (10, 100):
        pr = _ptr(nodes=K)
        x0, q0 = pr.initial_state()
        inst = TrustRegionInstance(pr, q0)
        U = np.tile([0.5 * pr.vehicle.engine.thrust_max_n, 1.0, 0.0], (K, 1))
        X = np.tile(x0, (K, 1))
        Xh, Uh = X / pr.scaling.x, U / pr.scaling.u
        c_g, c_u = np.zeros(K), np.zeros((K, NU))
        n, d = np.empty(K), np.empty((K, NU))
        peaks.append((_peak_bytes(lambda: write_cost(pr, inst, Xh, Uh, U, 60.0, None, 2.0, True)),
                      _peak_bytes(lambda: write_gap_penalty(c_g, c_u, U, 0.1, 1e3, n, d))))
    (cost10, gap10), (cost100, gap100) = peaks
    assert cost100 - cost10 < 8 * 90 and gap100 - gap10 < 8 * 90     # less than one float per added node


def test_weight_relaxes_on_steps_at_the_noise_floor_of_the_solve():
    """A step within sqrt(tol / w) of zero is the interior-point solve's noise: its alignment says nothing, and
    a stiffer weight would make the step test (step * w) unreachable -- the weight relaxes instead."""
    from gnc.guidance.trust import next_weight, step_noise
    s = _ptr().settings
    w, tol = 256.0, 1e-6
    assert step_noise(w, tol) == pytest.approx(3.0 * np.sqrt(tol / w))
    noise = 0.2 * step_noise(w, tol)
    assert next_weight(s, w, 0.0, True, -1.0, noise, tol) == w / s.ptr_weight_factor       # noise: relax
    assert next_weight(s, w, 0.0, True, -1.0, 1e-2, tol) == min(w * s.ptr_weight_factor, s.ptr_weight_max)
    assert next_weight(s, w, 0.0, False, 1.0, noise, tol) > w                               # rejected: stiffer
    w0 = s.ptr_weight                                     # never below the nominal weight on noise
    assert next_weight(s, w0, 0.0, True, 0.0, 0.2 * step_noise(w0, tol), tol) == w0
    # the test it protects: at the stiff weight the noise alone fails the step test, relaxed it passes
    from gnc.guidance.trust import stationary
    assert not stationary(s, True, step_noise(w, tol), 0.0, w)
    assert stationary(s, True, step_noise(s.ptr_weight, tol) / 10, 0.0, s.ptr_weight)


# --------------------------------------------------------------------- infeasible subproblem: quaternion repair
def test_unit_quaternions_repair_only_an_infeasible_subproblem_about_a_non_unit_reference():
    from gnc.guidance.trust import QUATERNION_NORM_REPAIR, unit_quaternions_on_infeasible
    from gnc.models.dynamics import I_Q
    X = np.zeros((5, NX))
    X[:, I_Q + 3] = 1.0
    X[2, I_Q:I_Q + 4] = [0.5, 0.0, 0.0, 1.25]                      # |q| = 1.346 after a long accepted step
    before = X.copy()
    assert not unit_quaternions_on_infeasible(X, "Solved") and np.array_equal(X, before)
    assert unit_quaternions_on_infeasible(X, "PrimalInfeasible")
    assert np.allclose(np.linalg.norm(X[:, I_Q:I_Q + 4], axis=1), 1.0)
    assert np.allclose(X[2, I_Q:I_Q + 4], before[2, I_Q:I_Q + 4] / np.linalg.norm(before[2, I_Q:I_Q + 4]))
    assert np.array_equal(np.delete(X, np.s_[I_Q:I_Q + 4], axis=1), np.delete(before, np.s_[I_Q:I_Q + 4], axis=1))
    assert not unit_quaternions_on_infeasible(X, "PrimalInfeasible")   # unit already: the loop then ends
    X[1, I_Q + 3] = 1.0 + 0.5 * QUATERNION_NORM_REPAIR
    assert not unit_quaternions_on_infeasible(X, "AlmostPrimalInfeasible")


def test_paper_loop_repairs_a_reference_whose_quaternion_norm_makes_the_subproblem_infeasible():
    """A reference with |q_k| = 1.09 at every free node (inside the input check's 0.1) and a hard radius of 0.05
    (scaled): Eq. 16 about it (``q_hat . q = 1``) lies 0.09 away, beyond the radius, and the first subproblem is
    infeasible.  The loop normalises the reference and goes on from it (the old loop ended "solver-failed")."""
    from gnc.models.dynamics import I_Q
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=10)
    pr = GuidanceProblem(pr.vehicle, pr.env, pr.scenario, dataclasses.replace(pr.settings, trust_radius_warm=0.05),
                         pr.case, pr.K)
    g = SCvxGuidance(pr)
    x0, q0 = pr.initial_state()
    cold = g.solve(x0, q0)
    assert cold.converged
    X = cold.X.copy()
    X[1:, I_Q:I_Q + 4] *= 1.09
    res = g.solve(x0, q0, reference=(X, cold.U, cold.sigma_s))
    assert "Infeasible" in res.history[0].solver_status
    assert res.status != "solver-failed" and res.history[1].solver_status == "Solved"
    assert res.converged
    assert np.allclose(np.linalg.norm(res.X[:, I_Q:I_Q + 4], axis=1), 1.0, atol=1e-3)
