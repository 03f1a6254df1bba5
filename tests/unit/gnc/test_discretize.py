"""FOH discretisation (Eqs. 13-14): propagation against solve_ivp, sensitivities against finite differences."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gnc.guidance.discretize import Workspace, discretize
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.reference import cold_guess
from gnc.models.dynamics import NU, NX, dynamics


@pytest.fixture(scope="module")
def setup():
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=11)
    x0, q0_fixed = pr.initial_state()
    X, U, sigma = cold_guess(x0, pr.final_state(), pr.K, 60.0, 9.80665, 2750.0, q0_fixed, 6e5)
    U[:, 1] = 2e4          # some lateral thrust so every block of B is exercised
    U[:, 2] = -1e4
    X[:, 11:14] = 0.02
    cax = np.linspace(0.8, 0.9, pr.K)
    ws = discretize(Workspace(pr.K), X, U, sigma, cax, pr.params, 200)
    return pr, X, U, sigma, cax, ws


def _propagate(pr, x, u_k, u_k1, sigma, cax_k, cax_k1, dtau, n_sub=200):
    """x at the end of one interval, by the same kernel on a 2-node problem (for finite differences)."""
    X = np.vstack([x, x])
    U = np.vstack([u_k, u_k1])
    ws = discretize(Workspace(2), X, U, sigma * dtau, np.array([cax_k, cax_k1]), pr.params, n_sub)
    return ws.x_prop[0].copy()


def test_propagation_matches_solve_ivp(setup):
    pr, X, U, sigma, cax, ws = setup
    K = pr.K
    f = np.zeros(NX)
    for k in range(K - 1):
        def rhs(tau, x):
            lam = (tau - k / (K - 1)) * (K - 1)
            dynamics(x, (1 - lam) * U[k] + lam * U[k + 1], (1 - lam) * cax[k] + lam * cax[k + 1], pr.params, f)
            return sigma * f
        sol = solve_ivp(rhs, (k / (K - 1), (k + 1) / (K - 1)), X[k], rtol=1e-11, atol=1e-9, method="DOP853")
        np.testing.assert_allclose(ws.x_prop[k], sol.y[:, -1], rtol=1e-7, atol=1e-6)


def test_sensitivities_match_finite_differences(setup):
    pr, X, U, sigma, cax, ws = setup
    K = pr.K
    dtau = 1.0 / (K - 1)
    k = 1
    base = _propagate(pr, X[k], U[k], U[k + 1], sigma, cax[k], cax[k + 1], dtau)
    np.testing.assert_allclose(base, ws.x_prop[k], rtol=1e-12, atol=1e-9)
    scale = np.abs(ws.A[k]).max()
    for j in range(NX):
        h = 1e-6 * max(1.0, abs(X[k, j]))
        e = np.zeros(NX)
        e[j] = h
        fd = (_propagate(pr, X[k] + e, U[k], U[k + 1], sigma, cax[k], cax[k + 1], dtau)
              - _propagate(pr, X[k] - e, U[k], U[k + 1], sigma, cax[k], cax[k + 1], dtau)) / (2 * h)
        np.testing.assert_allclose(ws.A[k][:, j], fd, rtol=1e-4, atol=1e-6 * scale, err_msg=f"A col {j}")
    for j in range(NU):
        e = np.zeros(NU)
        e[j] = 10.0
        fdm = (_propagate(pr, X[k], U[k] + e, U[k + 1], sigma, cax[k], cax[k + 1], dtau)
               - _propagate(pr, X[k], U[k] - e, U[k + 1], sigma, cax[k], cax[k + 1], dtau)) / 20.0
        fdp = (_propagate(pr, X[k], U[k], U[k + 1] + e, sigma, cax[k], cax[k + 1], dtau)
               - _propagate(pr, X[k], U[k], U[k + 1] - e, sigma, cax[k], cax[k + 1], dtau)) / 20.0
        np.testing.assert_allclose(ws.Bm[k][:, j], fdm, rtol=1e-4, atol=1e-9)
        np.testing.assert_allclose(ws.Bp[k][:, j], fdp, rtol=1e-4, atol=1e-9)
    hs = 1e-4
    fds = (_propagate(pr, X[k], U[k], U[k + 1], sigma + hs, cax[k], cax[k + 1], dtau)
           - _propagate(pr, X[k], U[k], U[k + 1], sigma - hs, cax[k], cax[k + 1], dtau)) / (2 * hs)
    np.testing.assert_allclose(ws.S[k], fds, rtol=1e-4, atol=1e-6)


def test_affine_term_reproduces_the_propagated_state(setup):
    pr, X, U, sigma, cax, ws = setup
    for k in range(pr.K - 1):
        pred = ws.A[k] @ X[k] + ws.Bm[k] @ U[k] + ws.Bp[k] @ U[k + 1] + ws.S[k] * sigma + ws.z[k]
        np.testing.assert_allclose(pred, ws.x_prop[k], rtol=1e-10, atol=1e-6)


def _dense_rk4(pr, X, U, sigma, cax, n_sub):
    """The augmented FOH system integrated with dense numpy products (no zero-skipping), same RK4 steps."""
    from gnc.models.dynamics import dynamics_jac
    K = X.shape[0]
    h = 1.0 / (K - 1) / n_sub
    f, A, B = np.zeros(NX), np.zeros((NX, NX)), np.zeros((NX, NU))

    def rhs(x, M, lm, k):
        u = lm * U[k] + (1 - lm) * U[k + 1]
        dynamics_jac(x, u, lm * cax[k] + (1 - lm) * cax[k + 1], pr.params, f, A, B, True)
        dM = sigma * A @ M
        dM[:, NX:NX + NU] += sigma * B * lm
        dM[:, NX + NU:NX + 2 * NU] += sigma * B * (1 - lm)
        dM[:, -1] += f
        return sigma * f.copy(), dM

    out = []
    for k in range(K - 1):
        x, M = X[k].copy(), np.hstack([np.eye(NX), np.zeros((NX, 2 * NU + 1))])
        for s in range(n_sub):
            l0, lh, l1 = 1 - s / n_sub, 1 - (s + 0.5) / n_sub, 1 - (s + 1) / n_sub
            k1 = rhs(x, M, l0, k)
            k2 = rhs(x + 0.5 * h * k1[0], M + 0.5 * h * k1[1], lh, k)
            k3 = rhs(x + 0.5 * h * k2[0], M + 0.5 * h * k2[1], lh, k)
            k4 = rhs(x + h * k3[0], M + h * k3[1], l1, k)
            x = x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            M = M + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        out.append((x, M))
    return out


def test_kernel_equals_the_dense_variational_products(setup):
    """The kernel skips the zeros of df/dx in sigma A [Phi | Bm | Bp | S]: no nonzero may be skipped -- every
    block equals the dense-product integration to rounding."""
    pr, X, U, sigma, cax, _ = setup
    ws = discretize(Workspace(pr.K), X, U, sigma, cax, pr.params, 4)
    for k, (x, M) in enumerate(_dense_rk4(pr, X, U, sigma, cax, 4)):
        np.testing.assert_allclose(ws.x_prop[k], x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ws.A[k], M[:, :NX], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(ws.Bm[k], M[:, NX:NX + NU], rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(ws.Bp[k], M[:, NX + NU:NX + 2 * NU], rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(ws.S[k], M[:, -1], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("case", ["SCVxTime1", "LosslessTime2"])
def test_states_only_gives_the_full_kernels_x_prop_to_the_bit(case):
    # the candidate's states_only integration (gnc.guidance.scvx) must give the very defects of the full kernel
    pr = GuidanceProblem.from_files(case, nodes=12)
    x0, q0_fixed = pr.initial_state()
    X0, U0, sigma0 = cold_guess(x0, pr.final_state(), pr.K, 60.0, 9.80665, 2750.0, q0_fixed, 6e5)
    rng = np.random.default_rng(3)
    full, states = Workspace(pr.K), Workspace(pr.K)
    for t in range(8):
        X = X0 * (1.0 + 0.01 * t * rng.standard_normal(X0.shape))
        U = U0 * (1.0 + 0.05 * t * rng.standard_normal(U0.shape)) + 1e4 * rng.standard_normal(U0.shape)
        X[:, 11:14] = 0.02 * rng.standard_normal((pr.K, 3))
        cax = 0.8 + 0.1 * rng.random(pr.K)
        sigma = sigma0 * (1.0 + 0.1 * t)
        discretize(full, X, U, sigma, cax, pr.params, 10)
        discretize(states, X, U, sigma, cax, pr.params, 10, states_only=True)
        assert full.sensitivities and not states.sensitivities
        assert np.all(np.isfinite(full.x_prop))
        np.testing.assert_array_equal(states.x_prop, full.x_prop)
    discretize(states, X, U, sigma, cax, pr.params, 10)
    assert states.sensitivities
    np.testing.assert_array_equal(states.A, full.A)
