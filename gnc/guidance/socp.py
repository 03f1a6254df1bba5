"""The convex subproblem of one SCvx iteration, laid out once and assembled directly in CSC form.

Clarabel's standard form is ``min c^T x  s.t.  A x + s = b,  s in K`` with ``K`` a product of the zero cone,
the nonnegative orthant and second-order cones ``{(t, w): |w|_2 <= t}``.  :class:`Layout` fixes, for one
problem structure (case, K, initial attitude fixed or free, slew constraint on or off), the variable vector,
every constraint row, the cone list and the CSC sparsity pattern of ``A``; it also records where each
iteration-dependent coefficient sits in ``A.data``, ``b`` and ``c``.  Each SCvx iteration then only writes
numbers into those preallocated arrays (:func:`write_dynamics`, :func:`write_linearisations`, numba) -- no sparse matrix is rebuilt.

Variables (all scaled, see :mod:`gnc.guidance.scaling`)::

    X (K x 14)  U (K x 3)  [Gamma (K), lossless]  sigma  s_nu
    e_x (K)  e_u (K)  Delta (K)  s_Delta  Delta_sigma  [s_T (K), SCVx thrust costs]  [beta (K), STC buffer]

Constraint rows, with the paper's equation numbers:

* zero cone: initial and final boundary conditions (Table 2; optionally no lateral thrust at the last node),
  linearised quaternion norm (Eq. 16);
* nonnegative: dry mass (Eq. 5), thrust lower bound by Taylor (Eq. 18) or ``T_min <= Gamma <= T_max`` and
  ``cos(delta) Gamma <= T_x`` (Eqs. 28-29), linearised state-triggered AoA constraint with a buffer
  ``beta >= 0`` (Eq. 17), trust-region sums and radius (Eq. 19), sigma trust region and bounds (Eq. 19),
  thrust slew rate on Gamma (Eq. 30);
* second-order cones: glide slope (Eq. 6), tilt (Eq. 7, as ``|(q2, q3)| <= sqrt((1 - cos theta_max)/2)``),
  angular rate (Eq. 8), gimbal (Eq. 11) and ``|T| <= T_max`` (Eq. 12) or ``|T| <= Gamma`` (Eq. 27), thrust
  epigraph for Eq. 25, trust-region norms (Eqs. 19-20), slew (Eq. 30, SCVx), and the virtual-control norm
  (Eq. 20) whose body *is* the discrete dynamics with virtual control (Eq. 14, FOH): the defect
  ``nu_k = x_{k+1} - A_k x_k - Bm_k u_k - Bp_k u_{k+1} - S_k sigma - z_k`` is the cone's slack, so the virtual
  controls need no variables and no equality rows (Clarabel returns them in ``s``; see :func:`virtual_control`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numba import njit

from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NU, NX

ZERO, NONNEG, SOC = 0, 1, 2


@dataclass(frozen=True)
class Structure:
    """What fixes the sparsity pattern (one Clarabel solver per distinct value)."""
    K: int
    lossless: bool
    cost: str
    q0_fixed: bool
    slew: bool
    stc: bool
    # the paper's linear trust region (Eqs. 19-20: per-node cones, their sums, the hard radius, |Delta| and the
    # sigma trust rows, with e_x, e_u, Delta, s_Delta, Delta_sigma).  Under PTR the trust region is the quadratic
    # cost P and these rows never bind: False leaves them out, the same optimum (tests/unit/gnc/test_socp.py) with
    # 37 % fewer rows -- 1.8x faster on the non-dimensional problem.  Not yet the PTR default: the loop's step
    # test at the coarse 1e-4 tolerance is noise-limited (a 1e-4 gap allows steps of ~1e-2 under a unit
    # quadratic weight), and without the rows the warm restart of test_guidance_ptr.py walks on to the better
    # stationary point in 10 iterations instead of stopping in 3.
    trust_rows: bool = True
    final_axial: bool = False     # thrust along x_B at the last node (scenario.final_thrust_axial)


class _Rows:
    """Accumulates constraint rows as COO entries plus the cone list."""

    def __init__(self):
        self.n = 0
        self.cones: list[tuple[int, int]] = []
        self.r: list[np.ndarray] = []
        self.c: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.nnz = 0

    def block(self, kind: int, dim: int, count: int = 1) -> np.ndarray:
        """Reserve ``count`` consecutive cones of ``dim`` rows; return their first rows (count,)."""
        start = self.n + dim * np.arange(count)
        if kind == SOC:
            self.cones.extend([(SOC, dim)] * count)
        else:
            if self.cones and self.cones[-1][0] == kind:
                self.cones[-1] = (kind, self.cones[-1][1] + dim * count)
            else:
                self.cones.append((kind, dim * count))
        self.n += dim * count
        return start

    def add(self, rows, cols, vals=0.0) -> np.ndarray:
        """Add entries (broadcast together); return their COO indices with the broadcast shape."""
        rows, cols, vals = np.broadcast_arrays(np.asarray(rows), np.asarray(cols), np.asarray(vals, float))
        idx = self.nnz + np.arange(rows.size).reshape(rows.shape)
        self.r.append(rows.ravel().astype(np.int64))
        self.c.append(cols.ravel().astype(np.int64))
        self.v.append(vals.ravel().astype(float))
        self.nnz += rows.size
        return idx


@dataclass
class Layout:
    """Variable indices, constraint rows, CSC pattern and value slots of one :class:`Structure`."""
    st: Structure
    n: int
    m: int
    cones: list
    # variable indices
    iX: np.ndarray
    iU: np.ndarray
    iG: np.ndarray
    isig: int
    is_nu: int
    iex: np.ndarray
    ieu: np.ndarray
    iD: np.ndarray
    is_D: int
    idsig: int
    isT: np.ndarray
    ibeta: np.ndarray
    # CSC pattern and static values
    indptr: np.ndarray
    indices: np.ndarray
    data0: np.ndarray
    b0: np.ndarray
    # positions of the iteration-dependent coefficients in A.data
    pA: np.ndarray        # (K-1, 14, 14)  A_hat  (rows of the virtual-control cone)
    pBm: np.ndarray       # (K-1, 14, 3)   Bm_hat
    pBp: np.ndarray       # (K-1, 14, 3)   Bp_hat
    pS: np.ndarray        # (K-1, 14)      S_hat
    qn_nodes: np.ndarray  # nodes carrying Eq. 16
    pQN: np.ndarray       # (len(qn_nodes), 4)
    pTay: np.ndarray      # (K, 3) Eq. 18 (SCVx only; empty otherwise)
    pSTC: np.ndarray      # (K, 8) Eq. 17 coefficients on r_x, v, q
    # rows of iteration-dependent b entries
    r_dyn: np.ndarray     # (K-1,) first row of each interval's defect nu_k (inside the nu cone)
    r_init: int
    r_final: int
    r_qn: np.ndarray
    r_tay: np.ndarray
    r_gam: np.ndarray     # (K,) lossless: rows -Gamma <= -T_min (Eq. 12 lower bound; empty otherwise)
    r_stc: np.ndarray
    r_radius: np.ndarray
    r_sig_tr: int         # sigma - dsig <= sigma_bar ; -sigma - dsig <= -sigma_bar
    r_sig_b: int          # sigma <= sigma_max ; -sigma <= -sigma_min (per solve, see scaling.sigma_bounds)
    r_trx: np.ndarray     # (K,) first row of the state trust-region cone
    r_tru: np.ndarray
    r_slew: np.ndarray    # lossless: (K-1) pairs; SCVx: first row of each slew cone
    c_thrust_cols: np.ndarray  # columns carrying the Eq. 25 trapezoid (s_T or Gamma)
    # (K,) rows whose b is the thrust upper bound (Gamma <= T_max, or the t of |T| <= T_max): per-node values
    # written by gnc.guidance.thrust_schedule.write_thrust_bounds (coasts)
    r_thi: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def init_states(self) -> np.ndarray:
        return initial_condition_states(self.st.q0_fixed)

    @property
    def n_init_rows(self) -> int:
        return self.init_states.size


def initial_condition_states(q0_fixed: bool) -> np.ndarray:
    """State indices pinned to the current state at the first node (Table 2 / re-plans).

    Mass, position, velocity and the pitch and yaw rates always.  On re-plans (``q0_fixed``) the attitude and
    the roll rate as well, to continue the flown solution.  On the first call the attitude is free (paper) and
    so is the roll rate: the on-board model has no roll moment (Eq. 1 with J = diag(J_A, J_N, J_N) and axial
    thrust/aero), so omega_x is constant along a plan and a measured initial roll rate would make
    ``omega_B[K] = 0`` unreachable -- every plan would stall on that defect.
    """
    idx = list(range(I_M, I_V + 3)) + [I_W + 1, I_W + 2]
    if q0_fixed:
        idx += list(range(I_Q, I_Q + 4)) + [I_W]
    return np.array(sorted(idx), dtype=np.int64)


def build_layout(st: Structure, consts: "ProblemConstants") -> Layout:
    """Fix the variable vector, rows, cones and CSC pattern of one problem structure (done once)."""
    K = st.K
    thrust_epi = (not st.lossless) and st.cost in ("Thrust", "Hybrid")
    # ---------------------------------------------------------------- variables
    nxt = 0

    def var(*shape):
        nonlocal nxt
        size = int(np.prod(shape)) if shape else 1
        idx = nxt + np.arange(size)
        nxt += size
        return idx.reshape(shape) if shape else int(idx[0])

    iX = var(K, NX)
    iU = var(K, NU)
    iG = var(K) if st.lossless else np.zeros(0, dtype=np.int64)
    isig = var()
    is_nu = var()
    tr = st.trust_rows
    none = np.zeros(0, dtype=np.int64)
    iex = var(K) if tr else none
    ieu = var(K) if tr else none
    iD = var(K) if tr else none
    is_D = var() if tr else -1              # -1: no such variable (trust_rows off)
    idsig = var() if tr else -1
    isT = var(K) if thrust_epi else np.zeros(0, dtype=np.int64)
    ibeta = var(K) if st.stc else np.zeros(0, dtype=np.int64)
    n = nxt

    R = _Rows()
    kk = np.arange(K)
    # ---------------------------------------------------------------- zero cone
    # Eq. 14 with virtual control, Eq. 20: the defect nu_k = X_{k+1} - (A X_k + Bm U_k + Bp U_{k+1} + S sigma + z)
    # is the slack of the cone |nu|_2 <= s_nu itself, so nu needs neither variables nor equality rows:
    # rows [s_nu; nu] = b - A x with A = -[1; I X_{k+1} - A_hat X_k - ...] and b = [0; -z_hat].
    r_snu = int(R.block(SOC, 1 + NX * (K - 1))[0])
    R.add(r_snu, is_nu, -1.0)
    r_dyn = r_snu + 1 + NX * np.arange(K - 1)
    rr = r_dyn[:, None] + np.arange(NX)[None, :]                        # (K-1, 14)
    R.add(rr, iX[1:, :], -1.0)
    cA = R.add(rr[:, :, None], iX[:-1, None, :])                        # (K-1, 14, 14)
    cBm = R.add(rr[:, :, None], iU[:-1, None, :])
    cBp = R.add(rr[:, :, None], iU[1:, None, :])
    cS = R.add(rr, isig)
    init_states = initial_condition_states(st.q0_fixed)
    r_init = int(R.block(ZERO, len(init_states))[0])
    R.add(r_init + np.arange(len(init_states)), iX[0, init_states], 1.0)
    final_states = list(range(I_R, NX))
    r_final = int(R.block(ZERO, len(final_states))[0])
    R.add(r_final + np.arange(len(final_states)), iX[K - 1, final_states], 1.0)
    qn_nodes = np.arange(0 if not st.q0_fixed else 1, K - 1)
    if st.final_axial:                                                # no lateral thrust at touchdown
        r_fax = int(R.block(ZERO, 2)[0])
        R.add([r_fax, r_fax + 1], [iU[K - 1, 1], iU[K - 1, 2]], 1.0)
    r_qn = R.block(ZERO, 1, len(qn_nodes))
    cQN = R.add(r_qn[:, None], iX[qn_nodes][:, I_Q:I_Q + 4])
    # ---------------------------------------------------------------- nonnegative orthant (A x <= b)
    r_mass = R.block(NONNEG, 1, K)
    R.add(r_mass, iX[:, I_M], -1.0)
    if st.lossless:
        r_g = R.block(NONNEG, 3, K)
        R.add(r_g, iG, -1.0)                                          # -Gamma <= -T_min
        R.add(r_g + 1, iG, 1.0)                                       #  Gamma <= T_max
        R.add(r_g + 2, iG, consts.cos_gimbal)                         #  cos(d) Gamma - T_x <= 0
        R.add(r_g + 2, iU[:, 0], -1.0)
        r_tay = np.zeros(0, dtype=np.int64)
        cTay = np.zeros((0, 3), dtype=np.int64)
    else:
        r_g = np.zeros(0, dtype=np.int64)
        r_tay = R.block(NONNEG, 1, K)
        cTay = R.add(r_tay[:, None], iU)
    if st.stc:
        r_stc = R.block(NONNEG, 1, K)
        stc_cols = np.concatenate([iX[:, [I_R]], iX[:, I_V:I_V + 3], iX[:, I_Q:I_Q + 4]], axis=1)
        cSTC = R.add(r_stc[:, None], stc_cols)
        R.add(r_stc, ibeta, -1.0)
        r_b = R.block(NONNEG, 1, K)
        R.add(r_b, ibeta, -1.0)
    else:
        r_stc = np.zeros(0, dtype=np.int64)
        cSTC = np.zeros((0, 8), dtype=np.int64)
    r_radius, r_sig_tr = none, -1
    if tr:
        r_sum = R.block(NONNEG, 1, K)                                 # e_x + e_u - Delta <= 0
        R.add(r_sum, iex, 1.0)
        R.add(r_sum, ieu, 1.0)
        R.add(r_sum, iD, -1.0)
        r_radius = R.block(NONNEG, 1, K)                              # Delta <= radius
        R.add(r_radius, iD, 1.0)
        r_sig_tr = int(R.block(NONNEG, 2)[0])
        R.add([r_sig_tr, r_sig_tr], [isig, idsig], [1.0, -1.0])
        R.add([r_sig_tr + 1, r_sig_tr + 1], [isig, idsig], [-1.0, -1.0])
    r_sig_b = int(R.block(NONNEG, 2)[0])
    R.add([r_sig_b, r_sig_b + 1], [isig, isig], [1.0, -1.0])
    if st.slew and st.lossless:
        r_slew = R.block(NONNEG, 2, K - 1)
        R.add(r_slew, iG[1:], 1.0)
        R.add(r_slew, iG[:-1], -1.0)
        R.add(r_slew + 1, iG[1:], -1.0)
        R.add(r_slew + 1, iG[:-1], 1.0)
    # ---------------------------------------------------------------- second-order cones
    r_gs = R.block(SOC, 3, K)                                         # Eq. 6
    R.add(r_gs, iX[:, I_R], -1.0)
    R.add(r_gs + 1, iX[:, I_R + 1], -consts.tan_glide)
    R.add(r_gs + 2, iX[:, I_R + 2], -consts.tan_glide)
    r_tilt = R.block(SOC, 3, K)                                       # Eq. 7
    R.add(r_tilt + 1, iX[:, I_Q + 1], -1.0)
    R.add(r_tilt + 2, iX[:, I_Q + 2], -1.0)
    r_om = R.block(SOC, 4, K)                                         # Eq. 8
    for j in range(3):
        R.add(r_om + 1 + j, iX[:, I_W + j], -1.0)
    if st.lossless:
        r_tg = R.block(SOC, 4, K)                                     # Eq. 27
        R.add(r_tg, iG, -1.0)
        for j in range(3):
            R.add(r_tg + 1 + j, iU[:, j], -1.0)
    else:
        r_gim = R.block(SOC, 4, K)                                    # Eq. 11
        R.add(r_gim, iU[:, 0], -1.0)
        for j in range(3):
            R.add(r_gim + 1 + j, iU[:, j], -consts.cos_gimbal)
        r_tmax = R.block(SOC, 4, K)                                   # Eq. 12 upper bound
        for j in range(3):
            R.add(r_tmax + 1 + j, iU[:, j], -1.0)
    if thrust_epi:
        r_te = R.block(SOC, 4, K)
        R.add(r_te, isT, -1.0)
        for j in range(3):
            R.add(r_te + 1 + j, iU[:, j], -1.0)
    r_trx, r_tru = none, none
    if tr:
        r_trx = R.block(SOC, 1 + NX, K)                               # Eq. 19: |dx_k| <= e_x
        R.add(r_trx, iex, -1.0)
        R.add(r_trx[:, None] + 1 + np.arange(NX)[None, :], iX, -1.0)
        r_tru = R.block(SOC, 1 + NU, K)                               # |du_k| <= e_u (Gamma is a slack,
        R.add(r_tru, ieu, -1.0)                                       # nothing is linearised in it)
        R.add(r_tru[:, None] + 1 + np.arange(NU)[None, :], iU, -1.0)
        r_sD = int(R.block(SOC, 1 + K)[0])                            # Eq. 20: |Delta| <= s_Delta
        R.add(r_sD, is_D, -1.0)
        R.add(r_sD + 1 + kk, iD, -1.0)
    if st.slew and not st.lossless:
        r_slew = R.block(SOC, 4, K - 1)                               # Eq. 30 on |T_{k+1} - T_k|
        for j in range(3):
            R.add(r_slew + 1 + j, iU[1:, j], -1.0)
            R.add(r_slew + 1 + j, iU[:-1, j], 1.0)
    elif not st.slew:
        r_slew = np.zeros(0, dtype=np.int64)
    m = R.n

    # ---------------------------------------------------------------- CSC pattern
    rows = np.concatenate(R.r)
    cols = np.concatenate(R.c)
    vals = np.concatenate(R.v)
    order = np.lexsort((rows, cols))
    if np.any((np.diff(cols[order]) == 0) & (np.diff(rows[order]) == 0)):
        raise RuntimeError("duplicate entry in the SOCP pattern")
    pos = np.empty_like(order)
    pos[order] = np.arange(order.size)
    indptr = np.searchsorted(cols[order], np.arange(n + 1)).astype(np.int64)

    b0 = np.zeros(m)
    b0[r_mass] = -consts.m_dry_hat
    if st.lossless:
        b0[r_g] = -consts.t_min_hat
        b0[r_g + 1] = consts.t_max_hat
    b0[r_qn] = 1.0
    b0[r_tilt] = consts.tilt_cone
    b0[r_om] = consts.omega_max_hat
    if not st.lossless:
        b0[r_tmax] = consts.t_max_hat
    c_thrust_cols = iG if st.lossless else isT

    return Layout(
        st=st, n=n, m=m, cones=R.cones,
        iX=iX, iU=iU, iG=iG, isig=isig, is_nu=is_nu, iex=iex, ieu=ieu, iD=iD, is_D=is_D,
        idsig=idsig, isT=isT, ibeta=ibeta,
        indptr=indptr, indices=rows[order].astype(np.int64), data0=vals[order], b0=b0,
        pA=pos[cA], pBm=pos[cBm], pBp=pos[cBp], pS=pos[cS], qn_nodes=qn_nodes, pQN=pos[cQN],
        pTay=pos[cTay] if cTay.size else cTay, pSTC=pos[cSTC] if cSTC.size else cSTC,
        r_dyn=r_dyn, r_init=r_init, r_final=r_final, r_qn=r_qn, r_tay=r_tay, r_gam=r_g, r_stc=r_stc,
        r_radius=r_radius, r_sig_tr=r_sig_tr, r_sig_b=r_sig_b, r_trx=r_trx, r_tru=r_tru, r_slew=r_slew,
        c_thrust_cols=c_thrust_cols, r_thi=r_g + 1 if st.lossless else r_tmax,
    )


@dataclass(frozen=True)
class ProblemConstants:
    """Scaled constants entering the static part of the SOCP."""
    m_dry_hat: float
    t_min_hat: float
    t_vac_min_hat: float   # deep-throttle floor (vacuum) of gnc.guidance.problem.thrust_lower_bounds; 0 = off
    t_max_hat: float
    cos_gimbal: float
    tan_glide: float
    tilt_cone: float       # sqrt((1 - cos theta_max) / 2)
    omega_max_hat: float


# -------------------------------------------------------------------------------------------- assembly
@njit(cache=True)
def write_dynamics(data, b, pA, pBm, pBp, pS, r_dyn, A, Bm, Bp, S, z, dx, du, dsig):
    """Scaled FOH blocks into A.data (``A_hat``, ``Bm_hat``, ``Bp_hat``, ``S_hat``) and b (``-z_hat``)."""
    n = A.shape[0]
    nx = A.shape[1]
    nu = Bm.shape[2]
    for k in range(n):
        for i in range(nx):
            inv = 1.0 / dx[i]
            for j in range(nx):
                data[pA[k, i, j]] = A[k, i, j] * dx[j] * inv
            for j in range(nu):
                data[pBm[k, i, j]] = Bm[k, i, j] * du * inv
                data[pBp[k, i, j]] = Bp[k, i, j] * du * inv
            data[pS[k, i]] = S[k, i] * dsig * inv
            b[r_dyn[k] + i] = -z[k, i] * inv


@njit(cache=True)
def write_linearisations(data, b, Xh, Uh, qn_nodes, pQN, r_qn, pTay, r_tay, r_gam, t_min_hat):
    """Eq. 16 (quaternion norm) and Eq. 18 (thrust lower bound) about the previous iterate (scaled), and the
    per-node lower bounds ``t_min_hat`` (K,) of Eq. 18 or of Eq. 12 (rows ``r_gam``, lossless)."""
    for j in range(qn_nodes.shape[0]):
        k = qn_nodes[j]
        nq = 0.0
        for i in range(4):
            nq += Xh[k, 7 + i] * Xh[k, 7 + i]
        nq = np.sqrt(nq)
        for i in range(4):
            data[pQN[j, i]] = Xh[k, 7 + i] / nq
        b[r_qn[j]] = 1.0
    for k in range(pTay.shape[0]):
        nu = np.sqrt(Uh[k, 0] ** 2 + Uh[k, 1] ** 2 + Uh[k, 2] ** 2) + 1e-12
        for i in range(3):
            data[pTay[k, i]] = -Uh[k, i] / nu
        b[r_tay[k]] = -t_min_hat[k]
    for k in range(r_gam.shape[0]):
        b[r_gam[k]] = -t_min_hat[k]


def new_values(layout: Layout):
    """Fresh value arrays (A.data, b, c) initialised with the static numbers of the layout."""
    return layout.data0.copy(), layout.b0.copy(), np.zeros(layout.n)


def csc_matrix(layout: Layout, data: np.ndarray) -> sp.csc_matrix:
    """The constraint matrix as a scipy CSC matrix sharing ``data`` (pattern fixed, explicit zeros kept)."""
    A = sp.csc_matrix((layout.m, layout.n))
    A.data, A.indices, A.indptr = data, layout.indices.astype(np.int32), layout.indptr.astype(np.int32)
    return A


def virtual_control(layout: Layout, s_vec: np.ndarray) -> np.ndarray:
    """The virtual controls nu ((K-1) x 14, scaled) from Clarabel's slack vector ``s`` of a solution (an array
    or the list Clarabel hands over: its slice is converted alone, 0.4k of the 1.8k entries at K=30)."""
    K = layout.st.K
    r0 = int(layout.r_dyn[0])
    return np.asarray(s_vec[r0:r0 + NX * (K - 1)], dtype=np.float64).reshape(K - 1, NX)
