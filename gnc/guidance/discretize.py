"""First-order-hold discretisation of the time-dilated dynamics (Eqs. 13-14), in numba.

On the normalised time ``tau in [0, 1]`` with ``K`` uniform nodes (Eq. 4) the dynamics are
``dx/dtau = sigma f(x, u)`` (Eq. 14) and the control is linear between nodes (first-order hold):
``u(tau) = lam_m(tau) u_k + lam_p(tau) u_{k+1}``.  Linearising about the previous iterate
``(x_bar, u_bar, sigma_bar)`` gives, on each interval, the discrete linear time-varying model

    x_{k+1} = A_k x_k + Bm_k u_k + Bp_k u_{k+1} + S_k sigma + z_k

where ``A_k = Phi(tau_{k+1}, tau_k)`` and the variational equations, integrated together with the state from
``x_bar_k`` (RK4, fixed sub-steps), are

    dPhi/dtau = sigma A Phi,                 Phi(tau_k) = I
    dBm/dtau  = sigma A Bm + sigma B lam_m,  Bm(tau_k)  = 0
    dBp/dtau  = sigma A Bp + sigma B lam_p,  Bp(tau_k)  = 0
    dS/dtau   = sigma A S + f,               S(tau_k)   = 0

with ``A = df/dx``, ``B = df/du`` at the propagated state (:func:`gnc.models.dynamics.dynamics_jac`), and
``z_k = x_prop_{k+1} - A_k x_bar_k - Bm_k u_bar_k - Bp_k u_bar_{k+1} - S_k sigma_bar``.  The defect
``x_bar_{k+1} - x_prop_{k+1}`` measures how far the iterate is from satisfying the nonlinear dynamics.

All ``K - 1`` intervals are integrated in one kernel call, writing into preallocated arrays (a ``Workspace``).
``states_only`` integrates the state alone (``x_prop``, the defects): the same RK4 sums on the same numbers as
the full kernel, hence the same bits, at about a tenth of its cost -- for a candidate whose linearisation may
never be needed (tests/unit/gnc/test_discretize.py).
"""
from __future__ import annotations

import time

import numpy as np
from numba import njit

from gnc.models.dynamics import N_SCRATCH, NU, NX, dynamics_jac_into

# the flat augmented state: x (14), then the sensitivities as one row-major NX x NC matrix
# M = [Phi | Bm | Bp | S] (NC = 14 + 3 + 3 + 1 columns), so that ``sigma A M`` is one contiguous row operation
_OX = 0
_OM = NX
NC = NX + 2 * NU + 1
_CBM = NX
_CBP = NX + NU
_CS = NX + 2 * NU
NAUG = _OM + NX * NC


class Workspace:
    """Preallocated buffers of one discretisation problem size ``K``."""

    def __init__(self, K: int):
        self.K = K
        n = K - 1
        self.A = np.zeros((n, NX, NX))
        self.Bm = np.zeros((n, NX, NU))
        self.Bp = np.zeros((n, NX, NU))
        self.S = np.zeros((n, NX))
        self.z = np.zeros((n, NX))
        self.x_prop = np.zeros((n, NX))
        self.scratch = np.zeros((6, NAUG))          # RK4 stages
        self.jac_A = np.zeros((NX, NX))
        self.jac_B = np.zeros((NX, NU))
        self.f = np.zeros(NX)
        self.u = np.zeros(NU)
        self.wk = np.zeros(N_SCRATCH)
        # whether A, Bm, Bp, S, z belong to the iterate x_prop was last integrated for (False after states_only)
        self.sensitivities = False


@njit(cache=True)
def _aug_rhs(y, lam_m, lam_p, u_k, u_k1, cax_k, cax_k1, sigma, p, u, f, Aj, Bj, wk, dy, nc):
    """Right-hand side of the augmented (state + variational) system at one instant; ``nc`` = :data:`NC`."""
    for i in range(NU):
        u[i] = lam_m * u_k[i] + lam_p * u_k1[i]
    cax = lam_m * cax_k + lam_p * cax_k1
    dynamics_jac_into(y[_OX:_OX + NX], u, cax, p, f, Aj, Bj, True, wk)
    for i in range(NX):
        dy[_OX + i] = sigma * f[i]
    # sigma * A @ M + forcing terms.  Row i of the product is accumulated as the rows l of M scaled by A[i, l],
    # skipping the structural zeros of A (about half of it: r_y, r_z and omega_x enter no right-hand side):
    # one contiguous inner loop over the nc columns, the same sums in the same order as the dense l-loop, hence
    # the same bits (tests/unit/gnc/test_discretize.py).  nc arrives as a run-time value on purpose: with the
    # constant 22 LLVM unrolls the loop into scalar code instead of vectorising it (0.69 vs 1.14 us per product)
    for i in range(NX):
        r = _OM + i * nc
        for j in range(nc):
            dy[r + j] = 0.0
        for l in range(NX):
            a = Aj[i, l]
            if a == 0.0:
                continue
            s = _OM + l * nc
            for j in range(nc):
                dy[r + j] += a * y[s + j]
        for j in range(NX):
            dy[r + j] *= sigma
        for j in range(NU):
            dy[r + _CBM + j] = sigma * (dy[r + _CBM + j] + Bj[i, j] * lam_m)
            dy[r + _CBP + j] = sigma * (dy[r + _CBP + j] + Bj[i, j] * lam_p)
        dy[r + _CS] = sigma * dy[r + _CS] + f[i]


@njit(cache=True)
def discretize_foh(X, U, sigma, cax, p, n_sub, A_out, Bm_out, Bp_out, S_out, z_out, xprop_out,
                   scratch, Aj, Bj, f, u, wk, nc=NC):
    """FOH discretisation of all K-1 intervals about ``(X, U, sigma)`` (physical units).

    ``X`` (K, 14), ``U`` (K, 3), ``cax`` (K,) per-node aerodynamic coefficient (Eq. 15 / Eq. 31).
    Writes ``A_out`` (K-1,14,14), ``Bm_out``/``Bp_out`` (K-1,14,3), ``S_out``/``z_out``/``xprop_out`` (K-1,14).
    """
    K = X.shape[0]
    dtau = 1.0 / (K - 1)
    h = dtau / n_sub
    y = scratch[0]
    k1 = scratch[1]
    k2 = scratch[2]
    k3 = scratch[3]
    k4 = scratch[4]
    tmp = scratch[5]
    naug = scratch.shape[1]         # NAUG, read at run time: the RK4 stage loops vectorise (see _aug_rhs)
    for k in range(K - 1):
        y[:] = 0.0
        for i in range(NX):
            y[_OX + i] = X[k, i]
            y[_OM + i * NC + i] = 1.0
        for s in range(n_sub):
            lm0 = 1.0 - s / n_sub
            lmh = 1.0 - (s + 0.5) / n_sub
            lm1 = 1.0 - (s + 1.0) / n_sub
            _aug_rhs(y, lm0, 1.0 - lm0, U[k], U[k + 1], cax[k], cax[k + 1], sigma, p, u, f, Aj, Bj, wk, k1, nc)
            for i in range(naug):
                tmp[i] = y[i] + 0.5 * h * k1[i]
            _aug_rhs(tmp, lmh, 1.0 - lmh, U[k], U[k + 1], cax[k], cax[k + 1], sigma, p, u, f, Aj, Bj, wk, k2, nc)
            for i in range(naug):
                tmp[i] = y[i] + 0.5 * h * k2[i]
            _aug_rhs(tmp, lmh, 1.0 - lmh, U[k], U[k + 1], cax[k], cax[k + 1], sigma, p, u, f, Aj, Bj, wk, k3, nc)
            for i in range(naug):
                tmp[i] = y[i] + h * k3[i]
            _aug_rhs(tmp, lm1, 1.0 - lm1, U[k], U[k + 1], cax[k], cax[k + 1], sigma, p, u, f, Aj, Bj, wk, k4, nc)
            for i in range(naug):
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        for i in range(NX):
            r = _OM + i * NC
            xprop_out[k, i] = y[_OX + i]
            S_out[k, i] = y[r + _CS]
            for j in range(NX):
                A_out[k, i, j] = y[r + j]
            for j in range(NU):
                Bm_out[k, i, j] = y[r + _CBM + j]
                Bp_out[k, i, j] = y[r + _CBP + j]
        for i in range(NX):
            acc = xprop_out[k, i] - S_out[k, i] * sigma
            for j in range(NX):
                acc -= A_out[k, i, j] * X[k, j]
            for j in range(NU):
                acc -= Bm_out[k, i, j] * U[k, j] + Bp_out[k, i, j] * U[k + 1, j]
            z_out[k, i] = acc


@njit(cache=True)
def propagate_foh(X, U, sigma, cax, p, n_sub, xprop_out, scratch, Aj, Bj, f, u, wk):
    """The state rows of :func:`discretize_foh` alone: ``xprop_out`` (K-1, 14), the same expressions in the same
    order on the state entries (the state's right-hand side never reads the sensitivities), hence the same bits."""
    K = X.shape[0]
    dtau = 1.0 / (K - 1)
    h = dtau / n_sub
    y = scratch[0]
    k1 = scratch[1]
    k2 = scratch[2]
    k3 = scratch[3]
    k4 = scratch[4]
    tmp = scratch[5]
    for k in range(K - 1):
        for i in range(NX):
            y[i] = X[k, i]
        for s in range(n_sub):
            lm0 = 1.0 - s / n_sub
            lmh = 1.0 - (s + 0.5) / n_sub
            lm1 = 1.0 - (s + 1.0) / n_sub
            _state_rhs(y, lm0, 1.0 - lm0, U[k], U[k + 1], cax[k], cax[k + 1], sigma, p, u, f, Aj, Bj, wk, k1)
            for i in range(NX):
                tmp[i] = y[i] + 0.5 * h * k1[i]
            _state_rhs(tmp, lmh, 1.0 - lmh, U[k], U[k + 1], cax[k], cax[k + 1], sigma, p, u, f, Aj, Bj, wk, k2)
            for i in range(NX):
                tmp[i] = y[i] + 0.5 * h * k2[i]
            _state_rhs(tmp, lmh, 1.0 - lmh, U[k], U[k + 1], cax[k], cax[k + 1], sigma, p, u, f, Aj, Bj, wk, k3)
            for i in range(NX):
                tmp[i] = y[i] + h * k3[i]
            _state_rhs(tmp, lm1, 1.0 - lm1, U[k], U[k + 1], cax[k], cax[k + 1], sigma, p, u, f, Aj, Bj, wk, k4)
            for i in range(NX):
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        for i in range(NX):
            xprop_out[k, i] = y[i]


@njit(cache=True)
def _state_rhs(y, lam_m, lam_p, u_k, u_k1, cax_k, cax_k1, sigma, p, u, f, Aj, Bj, wk, dy):
    """The state rows of :func:`_aug_rhs`: ``dy[:14] = sigma f(y[:14], u(tau))``."""
    for i in range(NU):
        u[i] = lam_m * u_k[i] + lam_p * u_k1[i]
    cax = lam_m * cax_k + lam_p * cax_k1
    dynamics_jac_into(y[_OX:_OX + NX], u, cax, p, f, Aj, Bj, False, wk)
    for i in range(NX):
        dy[_OX + i] = sigma * f[i]


def discretize(ws: Workspace, X, U, sigma, cax, p, n_sub, states_only: bool = False):
    """Fill ``ws`` (A, Bm, Bp, S, z, x_prop) for the iterate ``(X, U, sigma)``; ``states_only``: ``x_prop``
    alone (the same bits), ``ws.sensitivities`` then False until a full call.

    Inputs are made C-contiguous float64 first: a Fortran-ordered array would make numba compile (seconds)
    a new specialisation in the middle of a flight.
    """
    X = np.ascontiguousarray(X, dtype=np.float64)
    U = np.ascontiguousarray(U, dtype=np.float64)
    cax = np.ascontiguousarray(cax, dtype=np.float64)
    if states_only:
        propagate_foh(X, U, float(sigma), cax, p, int(n_sub), ws.x_prop, ws.scratch, ws.jac_A, ws.jac_B, ws.f,
                      ws.u, ws.wk)
    else:
        discretize_foh(X, U, float(sigma), cax, p, int(n_sub), ws.A, ws.Bm, ws.Bp, ws.S, ws.z, ws.x_prop,
                       ws.scratch, ws.jac_A, ws.jac_B, ws.f, ws.u, ws.wk, NC)
    ws.sensitivities = not states_only
    return ws


def timed_discretize(ws: Workspace, X, U, sigma, cax, p, n_sub, states_only: bool = False) -> float:
    """:func:`discretize`, returning its wall time (s)."""
    t0 = time.perf_counter()
    discretize(ws, X, U, sigma, cax, p, n_sub, states_only)
    return time.perf_counter() - t0
