"""The convex SOCP of the lossless-convexification planner at a fixed final time, assembled in sparse form.

Acikmese & Ploen 2007 (log-mass change of variables, lossless thrust bounds), Blackmore, Acikmese & Scharf
2010 (minimum landing error, glide slope about the landing point).  Variables on K nodes of ``t in [0, t_f]``
(scaled: ``r = L r_hat``, ``v = V v_hat``, ``u = A u_hat``, ``sigma = A sigma_hat``; ``z = ln m`` as is):

    node k:  [r_hat (3), v_hat (3), z, u_hat (3), sigma_hat]     (NV = 11 per node, node-major)
    free landing structure only: d_hat (distance of the landing point to the target, epigraph)
    soft angle-of-attack cone only (``aoa_penalty > 0``): xi_hat (K,), the cone's slack per node

Constraints (one row block each; ``w_k`` = gravity + drag of the reference, :mod:`.lcvx_model`):

* dynamics, exact for a first-order hold of ``u + w`` over ``dt = t_f / (K - 1)``::

      r_{k+1} = r_k + dt v_k + dt^2 (a_k / 3 + a_{k+1} / 6),   v_{k+1} = v_k + dt (a_k + a_{k+1}) / 2
      z_{k+1} = z_k - dt/2 [sigma_k / c + beta_k(z_k) + sigma_{k+1} / c + beta_{k+1}(z_{k+1})]

  with Eq. 1's back-pressure flow ``A_e P / (c m)`` linearised in z about the reference,
  ``beta_k(z) = (A_e P_k / c) e^{-z_ref,k} (1 - (z - z_ref,k))``;
* boundary conditions (initial r, v, z; final v, altitude; final horizontal position = target when fixed);
* lossless thrust bounds (Eqs. 27-29 in log mass): ``|u| <= sigma`` (SOC),
  ``sigma <= rho_max e^{-z0} (1 - (z - z0))`` (linear, conservative) and
  ``sigma >= rho_min e^{-z0} (1 - (z - z0) + (z - z0)^2 / 2)`` (SOC), ``z0`` = the reference's log mass;
* thrust pointing ``u_x >= cos(theta_k) sigma`` (Eq. 7 with x_B along the thrust; at the last node the gimbal);
* angle of attack: ``-v_ref . u >= cos(alpha_max) sigma`` where the reference's Q exceeds Q_max (Eq. 10);
  soft (``aoa_penalty = w > 0``): ``-v_ref . u + xi >= cos(alpha_max) sigma``, ``xi >= 0``, and ``w sum xi``
  added to the cost -- an exact penalty (Eq. 20's virtual-buffer idea): the hard cone's plan whenever one
  exists and ``w`` exceeds its multiplier, the least violation where the throttle floor leaves none
  (test_lcvx_aoa); under ``landing-error`` the weight is :data:`LANDING_ERROR_PENALTY` times larger;
* stopping gate (``stop_thrust_fraction`` f > 0): at every node after the first whose reference altitude is
  under ``stop_gate_altitude_m``, the fall can still be stopped by the landing with f T_max,
  ``V_k^2 <= v_f^2 + 2 (f T_max / m_ref,k - g0) h_k`` (``V = -v_x``; convex: the hypograph of a concave
  function, a rotated SOC) -- the terminal phase's own landability test (``terminal_landable``): with the
  throttle floor the minimum-fuel plan otherwise falls at the floor and brakes inside its last interval
  (350 m/s at 1.3 km; the terminal phase then touched down at 55 m/s, test_lcvx_aoa);
* glide slope about the landing point ``tan(gamma) |r_yz,k - r_yz,N| <= r_x,k - r_x,N`` (Eq. 6; SOC);
* ``z_N >= ln m_dry`` (Eq. 5); free landing: ``|r_yz,N - target| <= d`` (SOC) and ``d <= d_max`` (linear).

Costs: ``fuel`` = ``-z_N`` (maximum final mass), ``landing-error`` = ``d``; plus ``w sum xi`` when soft.  The sparsity pattern is fixed per
structure (``free_landing``); every solve writes numbers into the same CSC ``data`` through a permutation
recorded once, and one Clarabel solver per structure is ``update``d (test_lcvx_socp checks the pattern).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from gnc.guidance.lcvx_model import LcvxProblem, Reference
from gnc.models.dynamics import P_G0

__all__ = ["LANDING_ERROR_PENALTY", "NV", "IR", "IV", "IZ", "IU", "IS", "Scales", "LcvxSocp", "SocpResult"]

NV = 11
#: the soft AoA cone's weight under the landing-error objective, relative to fuel's: the cone's violation
#: first, then the distance (with fuel's weight a pad "reached" by violating the cone, 1 m/s^2 at one node
#: costing ~190 m of landing error on Table 2, was preferred to the nearest point that respects it)
LANDING_ERROR_PENALTY = 100.0
IR, IV, IZ, IU, IS = 0, 3, 6, 7, 10


@dataclass(frozen=True)
class Scales:
    L: float   # m
    V: float   # m/s
    A: float   # m/s^2

    @classmethod
    def for_problem(cls, prob: LcvxProblem) -> "Scales":
        L = max(float(np.linalg.norm(np.subtract(prob.r0_m, prob.rf_m))), 1e-6)
        V = max(float(np.linalg.norm(prob.v0_m_s)), L / prob.tf_guess_s, 1e-6)
        return cls(L, V, prob.thrust_max_n / prob.m_wet_kg)


@dataclass
class SocpResult:
    status: str            # Clarabel status
    feasible: bool         # Solved / AlmostSolved
    infeasible: bool       # (Almost)PrimalInfeasible
    t_f: float
    x: np.ndarray          # raw solution vector (scaled)
    iterations: int
    solve_time_s: float    # wall time of update + solve


class _Rows:
    """Collects triplets and the right-hand side block by block (row order = cone order).  With
    ``values_only`` (every assembly after the first: the pattern is fixed) only the values are kept."""

    def __init__(self, values_only: bool = False):
        self.r, self.c, self.v, self.b = [], [], [], []
        self.values_only = values_only
        self.m = 0
        self.cones = []

    def block(self, n_rows: int, entries, b, cone):
        """``entries``: list of (row offsets, columns (n,), values (n,) or scalar) within this block."""
        for ro, co, va in entries:
            n = np.size(co)
            self.v.append(np.full(n, va, dtype=float) if np.ndim(va) == 0 else np.asarray(va, dtype=float))
            if not self.values_only:
                self.r.append(self.m + np.broadcast_to(np.asarray(ro, dtype=np.int64), (n,)))
                self.c.append(np.asarray(co, dtype=np.int64).reshape(n))
        self.b.append(np.full(n_rows, b, dtype=float) if np.ndim(b) == 0 else np.asarray(b, dtype=float))
        self.m += n_rows
        if not self.values_only:
            self.cones.extend(cone)

    def arrays(self):
        rc = (np.concatenate(self.r), np.concatenate(self.c)) if not self.values_only else (None, None)
        return rc[0], rc[1], np.concatenate(self.v), np.concatenate(self.b)


class LcvxSocp:
    """The SOCP of one structure (``free_landing``) of one problem: assemble at ``(t_f, reference)``, solve."""

    def __init__(self, prob: LcvxProblem, free_landing: bool, scales: Scales | None = None):
        self.prob = prob
        self.free = bool(free_landing)
        self.sc = scales or Scales.for_problem(prob)
        K = prob.K
        self.i_d = K * NV
        self.soft_aoa = bool(prob.aoa_enabled and prob.aoa_penalty > 0.0)
        self.i_xi = K * NV + (1 if self.free else 0)      # first cone slack (soft AoA only)
        self.n = self.i_xi + (K if self.soft_aoa else 0)
        self.stop_gate = bool(prob.stop_thrust_fraction > 0.0 and prob.stop_gate_altitude_m > 0.0)
        self._perm = None
        self.A = None
        self.cones = None
        self.solver = None
        self.setups = 0
        self.settings = clarabel.DefaultSettings()
        self.settings.verbose = False
        self.settings.presolve_enable = False
        self.settings.chordal_decomposition_enable = False
        self.settings.input_sparse_dropzeros = False
        self.settings.max_iter = 200
        self.P = sp.csc_matrix((self.n, self.n))
        self.c = np.zeros(self.n)

    def col(self, k, off):
        return np.asarray(k) * NV + off

    # ------------------------------------------------------------------ assembly
    def _accel_entries(self, ro, k, i, ref: Reference, fa: float, fb: float):
        """Entries of component i of the linearised drag at nodes k (factor fa) and k+1 (fb) on (v, h)."""
        V, L, col = self.sc.V, self.sc.L, self.col
        out = []
        for j in range(3):
            out += [(ro, col(k, IV + j), fa * V * ref.jac_v[:-1, i, j]),
                    (ro, col(k + 1, IV + j), fb * V * ref.jac_v[1:, i, j])]
        out += [(ro, col(k, IR), fa * L * ref.jac_h[:-1, i]), (ro, col(k + 1, IR), fb * L * ref.jac_h[1:, i])]
        return out

    def _rows(self, t_f: float, ref: Reference, d_max: float, target_yz) -> _Rows:
        p, sc, K = self.prob, self.sc, self.prob.K
        L, V, A = sc.L, sc.V, sc.A
        c_ex = p.exhaust_speed
        dt = t_f / (K - 1)
        R = _Rows(values_only=self._perm is not None)
        k = np.arange(K - 1)
        col = self.col
        ae = float(p.params[1])        # P_AE: 0 without back pressure
        bp = ae * ref.pressure * np.exp(-ref.z) / c_ex        # (K,) back-pressure flow coefficient, 1/s
        # --- dynamics (ZERO): 7 rows per interval; a_k = A u_k + w_k + Jv_k (v_k - v_ref) + Jh_k (h_k - h_ref)
        c_aff = ref.w - np.einsum("kij,kj->ki", ref.jac_v, ref.v) - ref.jac_h * ref.h[:, None]
        ent = []
        b = np.zeros((K - 1, 7))
        for i in range(3):
            ro = 7 * k + i
            ent += [(ro, col(k + 1, IR + i), 1.0), (ro, col(k, IR + i), -1.0), (ro, col(k, IV + i), -dt * V / L),
                    (ro, col(k, IU + i), -dt * dt * A / (3 * L)), (ro, col(k + 1, IU + i), -dt * dt * A / (6 * L))]
            ent += self._accel_entries(ro, k, i, ref, -dt * dt / (3 * L), -dt * dt / (6 * L))
            b[:, i] = dt * dt / L * (c_aff[:-1, i] / 3 + c_aff[1:, i] / 6)
            ro = 7 * k + 3 + i
            ent += [(ro, col(k + 1, IV + i), 1.0), (ro, col(k, IV + i), -1.0),
                    (ro, col(k, IU + i), -dt * A / (2 * V)), (ro, col(k + 1, IU + i), -dt * A / (2 * V))]
            ent += self._accel_entries(ro, k, i, ref, -dt / (2 * V), -dt / (2 * V))
            b[:, 3 + i] = dt / (2 * V) * (c_aff[:-1, i] + c_aff[1:, i])
        ro = 7 * k + 6
        ent += [(ro, col(k + 1, IZ), 1.0 - 0.5 * dt * bp[1:]), (ro, col(k, IZ), -1.0 - 0.5 * dt * bp[:-1]),
                (ro, col(k, IS), dt * A / (2 * c_ex)), (ro, col(k + 1, IS), dt * A / (2 * c_ex))]
        b[:, 6] = -0.5 * dt * (bp[:-1] * (1 + ref.z[:-1]) + bp[1:] * (1 + ref.z[1:]))
        if ref.correction is not None:      # defect correction: the model exact at the reference
            b[:, 0:3] += ref.correction[:, 0:3] / L
            b[:, 3:6] += ref.correction[:, 3:6] / V
            b[:, 6] += ref.correction[:, 6]
        R.block(7 * (K - 1), ent, b.ravel(), [])
        # --- boundary conditions (ZERO)
        N = K - 1
        r0, v0 = np.asarray(p.r0_m) / L, np.asarray(p.v0_m_s) / V
        rf, vf = np.asarray(p.rf_m) / L, np.asarray(p.vf_m_s) / V
        idx = np.arange(3)
        R.block(7, [(idx, col(0, IR + idx), 1.0), (3 + idx, col(0, IV + idx), 1.0), (6, [col(0, IZ)], 1.0)],
                np.concatenate([r0, v0, [math.log(p.m0_kg)]]), [])
        if self.free:
            R.block(4, [(idx, col(N, IV + idx), 1.0), (3, [col(N, IR)], 1.0)], np.concatenate([vf, rf[:1]]), [])
        else:
            R.block(6, [(idx, col(N, IV + idx), 1.0), (3 + idx, col(N, IR + idx), 1.0)],
                    np.concatenate([vf, rf]), [])
        n_zero = R.m
        if not R.values_only:
            R.cones.append(clarabel.ZeroConeT(n_zero))
        # --- NONNEG
        kk = np.arange(K)
        mu_max = p.thrust_max_n / A * np.exp(-ref.z)
        R.block(K, [(kk, col(kk, IS), 1.0), (kk, col(kk, IZ), mu_max)], mu_max * (1 + ref.z), [])
        cos_tilt = np.full(K, math.cos(p.tilt_max_rad))
        cos_tilt[-1] = math.cos(p.final_tilt_max_rad)
        R.block(K, [(kk, col(kk, IU), -1.0), (kk, col(kk, IS), cos_tilt)], 0.0, [])
        aoa = [(kk, col(kk, IU + i), -ref.aoa_dir[:, i]) for i in range(3)] + [(kk, col(kk, IS), ref.aoa_cos)]
        if self.soft_aoa:
            aoa.append((kk, self.i_xi + kk, -1.0))
        R.block(K, aoa, 0.0, [])
        R.block(1, [(0, [col(N, IZ)], -1.0)], -math.log(p.m_dry_kg), [])
        n_nonneg = 3 * K + 1
        if self.soft_aoa:
            R.block(K, [(kk, self.i_xi + kk, -1.0)], 0.0, [])
            n_nonneg += K
        if self.free:
            R.block(1, [(0, [self.i_d], 1.0)], d_max / L, [])
            n_nonneg += 1
        if not R.values_only:
            R.cones.append(clarabel.NonnegativeConeT(n_nonneg))
        # --- SOC: thrust |u| <= sigma
        ent = [(4 * kk, col(kk, IS), -1.0)] + [(4 * kk + 1 + i, col(kk, IU + i), -1.0) for i in range(3)]
        R.block(4 * K, ent, 0.0, [clarabel.SecondOrderConeT(4)] * K)
        # --- SOC: lower thrust bound (second-order in z about z0)
        mu = ref.rho_min / A * np.exp(-ref.z)
        s2 = np.sqrt(2 * mu)
        ent = [(3 * kk, col(kk, IS), -1.0), (3 * kk, col(kk, IZ), -mu), (3 * kk + 1, col(kk, IZ), -s2),
               (3 * kk + 2, col(kk, IS), -1.0), (3 * kk + 2, col(kk, IZ), -mu)]
        b = np.column_stack([1 - mu * (1 + ref.z), -s2 * ref.z, -1 - mu * (1 + ref.z)]).ravel()
        R.block(3 * K, ent, b, [clarabel.SecondOrderConeT(3)] * K)
        # --- SOC: stopping gate (nodes 1..N whose reference altitude is under the gate; else a void row)
        if self.stop_gate:
            self._stop_gate_rows(R, ref)
        # --- SOC: glide slope about the landing point
        tg = math.tan(p.glide_slope_rad)
        ent = [(3 * k, col(k, IR), -1.0), (3 * k, np.full(K - 1, col(N, IR)), 1.0)]
        for i in (1, 2):
            ent += [(3 * k + i, col(k, IR + i), -tg), (3 * k + i, np.full(K - 1, col(N, IR + i)), tg)]
        R.block(3 * (K - 1), ent, 0.0, [clarabel.SecondOrderConeT(3)] * (K - 1))
        if self.free:
            ty, tz = np.asarray(target_yz, dtype=float) / L
            R.block(3, [(0, [self.i_d], -1.0), (1, [col(N, IR + 1)], -1.0), (2, [col(N, IR + 2)], -1.0)],
                    [0.0, -ty, -tz], [clarabel.SecondOrderConeT(3)])
        return R

    def _stop_gate_rows(self, R: _Rows, ref: Reference) -> None:
        """``V_k^2 <= v_f^2 + 2 a_k h_k`` (``V = -v_x``, ``a_k = f T_max / m_ref,k - g0``) as the rotated cone
        ``||(2 V, y - z)|| <= y + z``, ``y = 2 a_k``, ``z = h_k + v_f^2 / (2 a_k)``, scaled by 1 / L."""
        p, sc, K = self.prob, self.sc, self.prob.K
        L, V = sc.L, sc.V
        k = np.arange(1, K)
        a = p.stop_thrust_fraction * p.thrust_max_n * np.exp(-ref.z[1:]) - float(p.params[P_G0])
        on = (ref.h[1:] < p.stop_gate_altitude_m) & (a > 0.0)
        a = np.where(on, a, 1.0)
        c = p.vf_m_s[0] ** 2 / (2.0 * a)
        one = on.astype(float)
        col = self.col
        ent = [(3 * (k - 1), col(k, IR), -one), (3 * (k - 1) + 1, col(k, IV), 2.0 * V / L * one),
               (3 * (k - 1) + 2, col(k, IR), one)]
        b = np.column_stack([np.where(on, (2 * a + c) / L, 1.0), np.zeros(K - 1),
                             np.where(on, (2 * a - c) / L, 0.0)]).ravel()
        R.block(3 * (K - 1), ent, b, [clarabel.SecondOrderConeT(3)] * (K - 1))

    def assemble(self, t_f: float, ref: Reference, d_max: float = 0.0, target_yz=(0.0, 0.0)):
        """Write the numbers of ``(t_f, ref)`` into the fixed CSC pattern; returns ``(A, b)``."""
        R = self._rows(t_f, ref, d_max, target_yz)
        rows, cols, vals, b = R.arrays()
        if self._perm is None:
            # CSC position of every triplet (duplicates summed): CSC order is (column, row) order
            keys, self._perm = np.unique(cols * R.m + rows, return_inverse=True)
            indptr = np.searchsorted(keys // R.m, np.arange(self.n + 1))
            self.A = sp.csc_matrix((np.bincount(self._perm, vals, keys.size), keys % R.m, indptr),
                                   shape=(R.m, self.n))
            self.cones = R.cones
        else:
            self.A.data[:] = np.bincount(self._perm, vals, self.A.data.size)
        self.b = b
        return self.A, b

    def set_objective(self, objective: str) -> None:
        self.c[:] = 0.0
        if objective == "fuel":
            self.c[self.col(self.prob.K - 1, IZ)] = -1.0
        elif objective == "landing-error":
            if not self.free:
                raise ValueError("the landing-error objective needs the free-landing structure")
            self.c[self.i_d] = 1.0
        else:
            raise ValueError(f"objective: expected 'fuel' or 'landing-error', got {objective!r}")
        if self.soft_aoa:
            self.c[self.i_xi:] = self.prob.aoa_penalty * (LANDING_ERROR_PENALTY if objective == "landing-error" else 1.0)

    def aoa_slack(self, x: np.ndarray) -> np.ndarray:
        """(K,) the angle-of-attack cone's slack of a solution, m/s^2 (zeros when the cone is hard)."""
        if not self.soft_aoa:
            return np.zeros(self.prob.K)
        return self.sc.A * np.maximum(x[self.i_xi:self.i_xi + self.prob.K], 0.0)

    def solve(self, t_f: float, ref: Reference, d_max: float = 0.0, target_yz=(0.0, 0.0)) -> SocpResult:
        t0 = time.perf_counter()
        A, b = self.assemble(t_f, ref, d_max, target_yz)
        if self.solver is None or not self.solver.is_data_update_allowed():
            self.solver = clarabel.DefaultSolver(self.P, self.c, A, b, self.cones, self.settings)
            self.setups += 1
        else:
            self.solver.update(q=self.c, A=A.data, b=b)
        sol = self.solver.solve()
        status = str(sol.status)
        x = np.asarray(sol.x)
        feasible = status in ("Solved", "AlmostSolved") and bool(np.all(np.isfinite(x)))
        infeasible = "PrimalInfeasible" in status
        return SocpResult(status, feasible, infeasible, float(t_f), x, int(sol.iterations),
                          time.perf_counter() - t0)

    # ------------------------------------------------------------------ solution in physical units
    def unpack(self, x: np.ndarray):
        """``(r (K,3), v (K,3), m (K), u (K,3), sigma (K))`` of a solution vector, SI."""
        sc, K = self.sc, self.prob.K
        z = x[:K * NV].reshape(K, NV)
        return (sc.L * z[:, IR:IR + 3], sc.V * z[:, IV:IV + 3], np.exp(z[:, IZ]), sc.A * z[:, IU:IU + 3],
                sc.A * z[:, IS])
