"""Stage A of the control tick (:mod:`gnc.control.controller`): the demand vector (layout ``DM_*`` of
:mod:`gnc.control.layout`) -- the inertial net-thrust vector ``T_I`` wanted now, the fallback body-axis direction,
the reference angular rate and the attitude mode.  Allocation-free numba kernels.

* :func:`plan_demand` -- the stored plan sampled at ``t`` (:mod:`gnc.control.reference`) plus, optionally, the
  trajectory-tracking correction ``T_I += m sat(k_r (r_ref - r) + k_v (v_ref - v))``, kept inside the tracking
  cone around the reference direction;
* :func:`hold_demand` -- body vertical, a given thrust (entry and safe modes);
* :func:`vector_demand` -- ``x_B`` along a given net-thrust vector (the safe-mode law, the terminal phase).
"""
from __future__ import annotations

import math

from numba import njit

from gnc.control.layout import (CP_AMAX, CP_KR, CP_KV, CP_TAN_TRACK, CP_TMAX, CP_TRACK, DM_BLEND, DM_DFB,
                                DM_MODE, DM_TBFF, DM_TI, DM_WREF, MODE_PLAN, MODE_THRUST, RF_Q, RF_R, RF_T, RF_TI,
                                RF_V, RF_W, S_M, S_R, S_V)
from gnc.frames import dcm_IB_elements

__all__ = ["plan_demand", "hold_demand", "vector_demand"]


@njit(cache=True)
def plan_demand(sens, ref, cp, mode, blend, dm):
    """Stage A from a sampled plan ``ref`` (layout ``RF_*``): planned thrust + tracking correction."""
    m = sens[S_M]
    ax = 0.0
    ay = 0.0
    az = 0.0
    if cp[CP_TRACK] > 0.5:
        ax = cp[CP_KR] * (ref[RF_R] - sens[S_R]) + cp[CP_KV] * (ref[RF_V] - sens[S_V])
        ay = cp[CP_KR] * (ref[RF_R + 1] - sens[S_R + 1]) + cp[CP_KV] * (ref[RF_V + 1] - sens[S_V + 1])
        az = cp[CP_KR] * (ref[RF_R + 2] - sens[S_R + 2]) + cp[CP_KV] * (ref[RF_V + 2] - sens[S_V + 2])
        na = math.sqrt(ax * ax + ay * ay + az * az)
        if na > cp[CP_AMAX] and na > 0.0:
            s = cp[CP_AMAX] / na
            ax *= s
            ay *= s
            az *= s
    c = dcm_IB_elements(ref[RF_Q:RF_Q + 4])
    tx = ref[RF_TI] + m * ax
    ty = ref[RF_TI + 1] + m * ay
    tz = ref[RF_TI + 2] + m * az
    if cp[CP_TRACK] > 0.5:
        # keep the corrected thrust within the tracking cone around the reference direction (the planned
        # thrust, faded into the plan's x_B at low thrust): the correction must not ask for a large AoA
        T0 = ref[RF_T]
        f = 1.0 if (blend <= 0.0 or T0 >= blend) else T0 / blend
        if mode != MODE_THRUST or T0 <= 0.0:
            f = 0.0
        rx = f * (ref[RF_TI] / T0 if T0 > 0.0 else 0.0) + (1.0 - f) * c[0]
        ry = f * (ref[RF_TI + 1] / T0 if T0 > 0.0 else 0.0) + (1.0 - f) * c[3]
        rz = f * (ref[RF_TI + 2] / T0 if T0 > 0.0 else 0.0) + (1.0 - f) * c[6]
        nr = math.sqrt(rx * rx + ry * ry + rz * rz)
        rx /= nr
        ry /= nr
        rz /= nr
        par = tx * rx + ty * ry + tz * rz
        if par < 1e-3 * cp[CP_TMAX]:
            par = 1e-3 * cp[CP_TMAX]
        wx = tx - (tx * rx + ty * ry + tz * rz) * rx
        wy = ty - (tx * rx + ty * ry + tz * rz) * ry
        wz = tz - (tx * rx + ty * ry + tz * rz) * rz
        nw = math.sqrt(wx * wx + wy * wy + wz * wz)
        lim = par * cp[CP_TAN_TRACK]
        if nw > lim:
            k = lim / nw
            wx *= k
            wy *= k
            wz *= k
        tx = par * rx + wx
        ty = par * ry + wy
        tz = par * rz + wz
    dm[DM_TI] = tx
    dm[DM_TI + 1] = ty
    dm[DM_TI + 2] = tz
    dm[DM_DFB] = c[0]
    dm[DM_DFB + 1] = c[3]
    dm[DM_DFB + 2] = c[6]
    w = ref[RF_W:RF_W + 3]
    for i in range(3):
        dm[DM_WREF + i] = c[3 * i] * w[0] + c[3 * i + 1] * w[1] + c[3 * i + 2] * w[2]
    for i in range(3):      # C_ref^T T_I: the thrust in the plan's body axes
        dm[DM_TBFF + i] = c[i] * dm[DM_TI] + c[3 + i] * dm[DM_TI + 1] + c[6 + i] * dm[DM_TI + 2]
    dm[DM_MODE] = mode
    dm[DM_BLEND] = blend


@njit(cache=True)
def hold_demand(T_net, dm):
    """Stage A of the entry / safe modes: body vertical (x_B = x_I), net thrust ``T_net`` along it."""
    dm[DM_TI] = T_net
    dm[DM_TI + 1] = 0.0
    dm[DM_TI + 2] = 0.0
    dm[DM_DFB] = 1.0
    dm[DM_DFB + 1] = 0.0
    dm[DM_DFB + 2] = 0.0
    for i in range(3):
        dm[DM_WREF + i] = 0.0
    dm[DM_TBFF] = T_net
    dm[DM_TBFF + 1] = 0.0
    dm[DM_TBFF + 2] = 0.0
    dm[DM_MODE] = MODE_PLAN
    dm[DM_BLEND] = 0.0


@njit(cache=True)
def vector_demand(tx, ty, tz, dm):
    """Stage A pointing ``x_B`` along the net-thrust vector ``(tx, ty, tz)`` (N, inertial), ``"thrust"`` mode
    with the vertical as the fallback direction and no reference rate."""
    dm[DM_TI] = tx
    dm[DM_TI + 1] = ty
    dm[DM_TI + 2] = tz
    dm[DM_DFB] = 1.0
    dm[DM_DFB + 1] = 0.0
    dm[DM_DFB + 2] = 0.0
    for i in range(3):
        dm[DM_WREF + i] = 0.0
        dm[DM_TBFF + i] = 0.0
    dm[DM_MODE] = MODE_THRUST
    dm[DM_BLEND] = 0.0
