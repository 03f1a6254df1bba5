"""Second-order correction of a PTR step (Fletcher's SOC, as in SQP methods), for :mod:`gnc.guidance.scvx`.

A step of the convex subproblem satisfies the dynamics linearised about the reference, ``x_{k+1} = A_k x_k +
Bm_k u_k + Bp_k u_{k+1} + S_k sigma + z_k (+ nu_k)``; the nonlinear flow from the candidate differs from that
by the linearisation error ``e_k``, quadratic in the step (about ``4 |step|^2`` on Table 2, dominated by the
rotation kinematics).  The correction solves the *same* subproblem once more with the offsets shifted to
``z_k + e_k``: its solution satisfies the nonlinear dynamics to third order in the step, so the iterate stays
on the dynamics manifold and a large step is not undone by the next iteration's restoration (the Maratos
effect that made the PTR iterates crawl: commit bodies 4a149fc, 3ecde39).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from gnc.guidance.discretize import Workspace, discretize
from gnc.guidance.records import SubSolution, TrajectoryBuffer, clarabel_subsolution
from gnc.guidance.start import model_penalties
from gnc.models.dynamics import NX


class SecondOrderCorrection:
    """Buffers and the solve of the correction: its candidate's trajectory and discretisation (swapped with the
    loop's candidate buffers when the corrected candidate is kept), STC values and the linearisation error."""

    def __init__(self, K: int, lossless: bool):
        self.traj, self.ws = TrajectoryBuffer(K, lossless), Workspace(K)
        self.h = np.zeros(K)
        self.e = np.empty((K - 1, NX))

    def solve(self, inst, ws_ref, ws_cand, X, U, sigma, dx, tol: float, left: float) -> SubSolution:
        """Re-solve the subproblem in ``inst`` (assembled about ``ws_ref``) with the offsets shifted by the
        linearisation error at the candidate ``(X, U, sigma)`` (physical; discretised in ``ws_cand``)."""
        linearisation_error(ws_ref.A, ws_ref.Bm, ws_ref.Bp, ws_ref.S, ws_ref.z, ws_cand.x_prop, X, U, sigma, self.e)
        write_corrected_offsets(inst.b, inst.layout.r_dyn, ws_ref.z, self.e, dx)
        return clarabel_subsolution(inst.layout, inst.solve(left, tol))

    def corrected(self, g, inst, ws_ref, ws_cand, cand, dmax, tol, left):
        """The candidate ``cand`` of the loop ``g`` (:class:`gnc.guidance.scvx.SCvxGuidance`) after its
        correction, with its merit, or None when the correction does not lower the worst defect ``dmax``."""
        sub = self.solve(inst, ws_ref, ws_cand, cand[0], cand[1], cand[2], g.dx, tol, left)
        if not sub.usable:
            return None
        X, U, sigma, G = g._physical(sub, self.traj)[:4]
        discretize(self.ws, X, U, sigma, g.cax, g.problem.params, g.problem.settings.integration_substeps)
        g._stc(X, self.h, candidate=True)
        merit = g._merit(X, U, sigma, G, self.ws, self.h)
        if not merit[2] < dmax:
            g._stc(cand[0], g._stc_h_cand, candidate=True)     # the candidate's own trigger flags back
            return None
        g._stc_h_cand[:] = self.h
        return (X, U, sigma, G) + model_penalties(inst, sub.z), merit

    def swap(self, ws_cand, traj_cand):
        """Trade buffers with the loop's candidate: returns the corrected candidate's ``(ws, traj)``."""
        ws, traj = self.ws, self.traj
        self.ws, self.traj = ws_cand, traj_cand
        return ws, traj


@njit(cache=True)
def linearisation_error(A, Bm, Bp, S, z, x_prop, X, U, sigma, out):
    """``out[k] = x_prop[k] - (A_k X_k + Bm_k U_k + Bp_k U_{k+1} + S_k sigma + z_k)``: the nonlinear flow from
    the candidate's node k (``x_prop``, its own discretisation) less the reference's linear model at the
    candidate (physical units)."""
    n, nx = z.shape
    nu = U.shape[1]
    for k in range(n):
        for i in range(nx):
            acc = z[k, i] + S[k, i] * sigma
            for j in range(nx):
                acc += A[k, i, j] * X[k, j]
            for j in range(nu):
                acc += Bm[k, i, j] * U[k, j] + Bp[k, i, j] * U[k + 1, j]
            out[k, i] = x_prop[k, i] - acc


@njit(cache=True)
def write_corrected_offsets(b, r_dyn, z, e, dx):
    """The dynamics rows' right-hand side with the offsets ``z + e`` (scaled as in
    :func:`gnc.guidance.socp.write_dynamics`, which writes ``-z / dx``)."""
    n, nx = z.shape
    for k in range(n):
        for i in range(nx):
            b[r_dyn[k] + i] = -(z[k, i] + e[k, i]) / dx[i]
