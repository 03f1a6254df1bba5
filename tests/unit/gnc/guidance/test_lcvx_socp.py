"""The LCvx SOCP at a fixed final time against an independent CVXPY formulation of the same problem."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gnc.guidance.lcvx_model import evaluate_reference, straight_line_reference
from gnc.guidance.lcvx_socp import LcvxSocp
from gnc.models.dynamics import P_AE

from lcvx_helpers import table2

cp = pytest.importorskip("cvxpy")


def cvxpy_oracle(prob, ref, t_f, objective="fuel"):
    """The SOCP of gnc.guidance.lcvx_socp written from its docstring, in km / hm/s units, solved by ECOS."""
    K = prob.K
    dt = t_f / (K - 1)
    c = prob.exhaust_speed
    R, V, z = cp.Variable((K, 3)), cp.Variable((K, 3)), cp.Variable(K)
    U, S = cp.Variable((K, 3)), cp.Variable(K)
    r, v = 1e3 * R, 1e2 * V
    c_aff = ref.w - np.einsum("kij,kj->ki", ref.jac_v, ref.v) - ref.jac_h * ref.h[:, None]
    a = [U[k] + c_aff[k] + ref.jac_v[k] @ v[k] + ref.jac_h[k] * r[k, 0] for k in range(K)]
    bp = prob.params[P_AE] * ref.pressure * np.exp(-ref.z) / c
    beta = [bp[k] * (1 - (z[k] - ref.z[k])) for k in range(K)]
    cons = [r[0] == np.array(prob.r0_m), v[0] == np.array(prob.v0_m_s), z[0] == math.log(prob.m0_kg),
            v[K - 1] == np.array(prob.vf_m_s), r[K - 1, 0] == prob.rf_m[0], z[K - 1] >= math.log(prob.m_dry_kg)]
    if objective == "fuel":
        cons.append(r[K - 1, 1:] == np.array(prob.rf_m[1:]))
    for k in range(K - 1):
        cons += [r[k + 1] == r[k] + dt * v[k] + dt ** 2 * (a[k] / 3 + a[k + 1] / 6),
                 v[k + 1] == v[k] + dt / 2 * (a[k] + a[k + 1]),
                 z[k + 1] == z[k] - dt / 2 * (S[k] / c + beta[k] + S[k + 1] / c + beta[k + 1]),
                 math.tan(prob.glide_slope_rad) * cp.norm(r[k, 1:] - r[K - 1, 1:]) <= r[k, 0] - r[K - 1, 0]]
    for k in range(K):
        d = z[k] - ref.z[k]
        cos_t = math.cos(prob.final_tilt_max_rad if k == K - 1 else prob.tilt_max_rad)
        cons += [cp.norm(U[k]) <= S[k], S[k] <= prob.thrust_max_n * math.exp(-ref.z[k]) * (1 - d),
                 S[k] >= ref.rho_min[k] * math.exp(-ref.z[k]) * (1 - d + cp.square(d) / 2), U[k, 0] >= cos_t * S[k]]
    if objective == "fuel":
        obj = cp.Maximize(z[K - 1])
    else:
        obj = cp.Minimize(cp.norm(r[K - 1, 1:] - np.array(prob.rf_m[1:])))
    pr = cp.Problem(obj, cons)
    pr.solve(solver=cp.ECOS if "ECOS" in cp.installed_solvers() else cp.CLARABEL)
    return pr, np.exp(z.value), r.value


@pytest.mark.parametrize("t_f", [45.0])
def test_fuel_socp_matches_cvxpy_oracle(t_f):
    prob = table2(K=15)
    ref = evaluate_reference(prob, *straight_line_reference(prob))
    socp = LcvxSocp(prob, free_landing=False)
    socp.set_objective("fuel")
    res = socp.solve(t_f, ref)
    assert res.feasible, res.status
    r, v, m, u, s = socp.unpack(res.x)
    pr, m_o, r_o = cvxpy_oracle(prob, ref, t_f)
    assert pr.status == "optimal"
    # the same optimum (the optimal plan itself is not unique: the coast can shift a little at equal fuel)
    assert m[-1] == pytest.approx(m_o[-1], rel=1e-7)
    assert np.linalg.norm(r[-1] - r_o[-1]) < 1e-3 and m[0] == pytest.approx(m_o[0])


def test_landing_error_socp_matches_cvxpy_oracle():
    """A final time too short to reach the pad: both find the same least distance (> 0)."""
    prob = table2(K=15)
    ref = evaluate_reference(prob, *straight_line_reference(prob))
    socp = LcvxSocp(prob, free_landing=True)
    socp.set_objective("landing-error")
    res = socp.solve(38.0, ref, d_max=1e7, target_yz=prob.rf_m[1:])
    assert res.feasible, res.status
    r = socp.unpack(res.x)[0]
    pr, _m, r_o = cvxpy_oracle(prob, ref, 38.0, "landing-error")
    d = np.linalg.norm(r[-1, 1:])
    assert pr.value > 100.0                                   # the pad is out of reach in this case
    assert d == pytest.approx(pr.value, rel=1e-5)


def test_sparsity_pattern_is_fixed_across_final_times():
    prob = table2(K=10)
    ref = evaluate_reference(prob, *straight_line_reference(prob))
    socp = LcvxSocp(prob, free_landing=False)
    A1, _ = socp.assemble(40.0, ref)
    ind, ptr = A1.indices.copy(), A1.indptr.copy()
    d1 = A1.data.copy()
    A2, _ = socp.assemble(70.0, ref)
    assert np.array_equal(ind, A2.indices) and np.array_equal(ptr, A2.indptr)
    assert not np.allclose(d1, A2.data)                       # the numbers moved with dt
