"""On-board reference: the stored guidance plan as a lookup table over time, sampled at the control rate.

Paper, "Guidance problem": *at each simulation instance the reference thrust profile T_B,ref(t) and the
reference attitude angles {theta_ref(t), psi_ref(t)} are computed from the most recent guidance solution via
linear interpolation; that solution is stored as an online lookup table*.  The plan's nodes are the K uniform
times of Eq. 4 (shifted to mission time); between nodes every state and control component is interpolated
linearly (the quaternion is re-normalised).

Thrust vector -> angles (Figure 1/2): the planned net thrust ``T_I = C_IB(q_ref) T_B,ref`` gives

* ``T_ref = |T_I|`` (net, N; the flight software adds the back-pressure term for the vacuum demand),
* the reference body-axis direction ``d_I = T_I / |T_I|`` (``attitude = "thrust"``) -- faded into the plan's own
  ``x_B`` below ``thrust_blend_n`` where the thrust direction means little -- or the plan's ``x_B``
  (``attitude = "plan"``),
* ``theta_ref = atan2(-d_z, d_x)`` (rotation about ``y``) and ``psi_ref = asin(d_y)`` (then about the new
  ``z``): ``d = Ry(theta) Rz(psi) e1 = [cos(theta) cos(psi), sin(psi), -sin(theta) cos(psi)]``, so a positive
  pitch (about ``+y_B``) tilts the nose towards ``-z_I`` and a positive yaw (about ``+z_B``) towards ``+y_I``.

Everything here is allocation-free per call: :class:`PlanTable` owns preallocated arrays (a new plan is
*copied* in), :func:`ref_sample` is a numba kernel writing into an ``out`` vector of layout ``RF_*``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from gnc.control.layout import (MODE_THRUST, NRF, RF_DIR, RF_M, RF_PSI, RF_Q, RF_R, RF_STATUS, RF_T, RF_TB,
                                RF_THETA, RF_TI, RF_V, RF_W)
from gnc.frames import dcm_IB_elements
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NU, NX

__all__ = ["PlanTable", "ref_sample", "direction_angles", "NRF", "RF_M", "RF_R", "RF_V", "RF_Q", "RF_W",
           "RF_TB", "RF_TI", "RF_T", "RF_DIR", "RF_THETA", "RF_PSI", "RF_STATUS",
           "STATUS_EMPTY", "STATUS_INSIDE", "STATUS_BEFORE", "STATUS_AFTER"]

STATUS_EMPTY, STATUS_INSIDE, STATUS_BEFORE, STATUS_AFTER = 0.0, 1.0, 2.0, 3.0


@njit(cache=True)
def direction_angles(d):
    """``(theta, psi)`` of a unit direction ``d`` in I (module docstring): ``d = Ry(theta) Rz(psi) e1``."""
    s = d[1]
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    return math.atan2(-d[2], d[0]), math.asin(s)


@njit(cache=True)
def blended_direction(use_thrust, tx, ty, tz, Tn, blend_n, fx, fy, fz, gx, gy, gz):
    """Unit reference direction of x_B: the thrust direction ``T/|T|`` (if ``use_thrust``), faded into the
    fallback ``f`` below ``blend_n`` of thrust (``f`` alone when not using thrust); ``g`` if that vanishes."""
    if use_thrust and Tn > 0.0:
        w = 1.0 if (blend_n <= 0.0 or Tn >= blend_n) else Tn / blend_n
        dx = w * tx / Tn + (1.0 - w) * fx
        dy = w * ty / Tn + (1.0 - w) * fy
        dz = w * tz / Tn + (1.0 - w) * fz
    else:
        dx, dy, dz = fx, fy, fz
    nd = math.sqrt(dx * dx + dy * dy + dz * dz)
    if nd < 1e-12:
        dx, dy, dz, nd = gx, gy, gz, 1.0
    return dx / nd, dy / nd, dz / nd


@njit(cache=True)
def _find(tn, n, t):
    """Index ``i`` with ``tn[i] <= t < tn[i+1]`` (binary search, clamped to ``[0, n-2]``)."""
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tn[mid] <= t:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def ref_sample(t, tn, X, U, n, blend_n, mode, out):
    """Sample the plan ``(tn[:n], X[:n], U[:n])`` at mission time ``t`` into ``out`` (layout ``RF_*``).

    Linear interpolation between nodes, clamped to the first / last node outside the plan (the status slot
    says so).  ``mode`` 0: x_B reference along the planned thrust (faded into the plan's x_B below
    ``blend_n`` N); 1: the plan's x_B.
    """
    if n < 1:
        for i in range(NRF):
            out[i] = 0.0
        out[RF_Q + 3] = 1.0
        out[RF_DIR] = 1.0
        out[RF_STATUS] = STATUS_EMPTY
        return
    if n == 1 or t <= tn[0]:
        i, w = 0, 0.0
        out[RF_STATUS] = STATUS_BEFORE if t < tn[0] else STATUS_INSIDE
    elif t >= tn[n - 1]:
        i, w = n - 2, 1.0
        out[RF_STATUS] = STATUS_AFTER if t > tn[n - 1] else STATUS_INSIDE
    else:
        i = _find(tn, n, t)
        w = (t - tn[i]) / (tn[i + 1] - tn[i])
        out[RF_STATUS] = STATUS_INSIDE
    j = i + 1 if n > 1 else 0
    a = 1.0 - w
    out[RF_M] = a * X[i, I_M] + w * X[j, I_M]
    for k in range(3):
        out[RF_R + k] = a * X[i, I_R + k] + w * X[j, I_R + k]
        out[RF_V + k] = a * X[i, I_V + k] + w * X[j, I_V + k]
        out[RF_W + k] = a * X[i, I_W + k] + w * X[j, I_W + k]
        out[RF_TB + k] = a * U[i, k] + w * U[j, k]
    # quaternion: linear blend on the short arc, re-normalised
    dot = 0.0
    for k in range(4):
        dot += X[i, I_Q + k] * X[j, I_Q + k]
    sgn = 1.0 if dot >= 0.0 else -1.0
    nq = 0.0
    for k in range(4):
        v = a * X[i, I_Q + k] + w * sgn * X[j, I_Q + k]
        out[RF_Q + k] = v
        nq += v * v
    nq = math.sqrt(nq)
    if nq < 1e-12:
        for k in range(4):
            out[RF_Q + k] = 0.0
        out[RF_Q + 3] = 1.0
    else:
        for k in range(4):
            out[RF_Q + k] /= nq
    c00, c01, c02, c10, c11, c12, c20, c21, c22 = dcm_IB_elements(out[RF_Q:RF_Q + 4])
    tb0, tb1, tb2 = out[RF_TB], out[RF_TB + 1], out[RF_TB + 2]
    ti0 = c00 * tb0 + c01 * tb1 + c02 * tb2
    ti1 = c10 * tb0 + c11 * tb1 + c12 * tb2
    ti2 = c20 * tb0 + c21 * tb1 + c22 * tb2
    out[RF_TI], out[RF_TI + 1], out[RF_TI + 2] = ti0, ti1, ti2
    T = math.sqrt(ti0 * ti0 + ti1 * ti1 + ti2 * ti2)
    out[RF_T] = T
    # reference direction of x_B
    out[RF_DIR], out[RF_DIR + 1], out[RF_DIR + 2] = blended_direction(
        mode == MODE_THRUST, ti0, ti1, ti2, T, blend_n, c00, c10, c20, c00, c10, c20)
    th, ps = direction_angles(out[RF_DIR:RF_DIR + 3])
    out[RF_THETA] = th
    out[RF_PSI] = ps


class PlanTable:
    """The on-board lookup table of one plan: preallocated node arrays in mission time.

    ``load(t0_s, t_plan_s, X, U)`` copies a plan whose node times ``t_plan_s`` start at 0 (a
    :class:`gnc.guidance.scvx.GuidanceResult`) and are to be flown from mission time ``t0_s``.  Plans with more
    nodes than the capacity, non-finite values or non-increasing times raise ``ValueError`` and leave the table
    unchanged.  :meth:`sample` is allocation-free.
    """

    def __init__(self, capacity: int = 64):
        if capacity < 2:
            raise ValueError("PlanTable capacity must be >= 2")
        self.capacity = int(capacity)
        self.t_s = np.zeros(self.capacity)
        self.X = np.zeros((self.capacity, NX))
        self.U = np.zeros((self.capacity, NU))
        self.n = 0
        self.t0_s = 0.0

    def load(self, t0_s: float, t_plan_s, X, U) -> None:
        t_plan_s = np.asarray(t_plan_s, dtype=float)
        X = np.asarray(X, dtype=float)
        U = np.asarray(U, dtype=float)
        n = t_plan_s.shape[0]
        if n < 2 or n > self.capacity:
            raise ValueError(f"plan has {n} nodes; the table holds 2..{self.capacity}")
        if X.shape != (n, NX) or U.shape != (n, NU):
            raise ValueError(f"plan arrays have shapes {X.shape}, {U.shape}; expected ({n}, {NX}), ({n}, {NU})")
        if not (np.isfinite(t0_s) and np.all(np.isfinite(t_plan_s)) and np.all(np.isfinite(X))
                and np.all(np.isfinite(U))):
            raise ValueError("plan has non-finite values")
        if np.any(np.diff(t_plan_s) <= 0.0):
            raise ValueError("plan node times must be strictly increasing")
        self.t_s[:n] = t0_s + t_plan_s
        self.X[:n] = X
        self.U[:n] = U
        self.n = n
        self.t0_s = float(t0_s)

    def copy_from(self, other: "PlanTable") -> None:
        n = other.n
        self.t_s[:n] = other.t_s[:n]
        self.X[:n] = other.X[:n]
        self.U[:n] = other.U[:n]
        self.n = n
        self.t0_s = other.t0_s

    def clear(self) -> None:
        self.n = 0

    @property
    def empty(self) -> bool:
        return self.n == 0

    @property
    def t_end_s(self) -> float:
        return float(self.t_s[self.n - 1]) if self.n else float("nan")

    @property
    def final_mass_kg(self) -> float:
        return float(self.X[self.n - 1, I_M]) if self.n else float("nan")

    def sample(self, t_s: float, out: np.ndarray, blend_n: float = 0.0, mode: int = MODE_THRUST) -> np.ndarray:
        ref_sample(t_s, self.t_s, self.X, self.U, self.n, blend_n, mode, out)
        return out

    def plan_arrays(self):
        """``(t relative to t0, X, U)`` copies of the stored plan (for warm starts; allocates)."""
        n = self.n
        return self.t_s[:n] - self.t0_s, self.X[:n].copy(), self.U[:n].copy()
