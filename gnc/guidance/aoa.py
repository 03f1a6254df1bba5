"""The angle-of-attack constraint of Eq. 10 in a continuous state-triggered form (the PTR loop's ``"band"``).

Eq. 10 asks ``alpha <= alpha_max`` (off engine-first flight) where ``Q > Q_max``.  With ``c(x) = x_B . v +
cos(alpha_max) |v|`` (``c <= 0``: within alpha_max of -v) the band form is the one continuous constraint

    h(x) = c(x) - |v| phi(Q(x)) <= 0,     phi = 2 S(t),  t = clip((Q_max - Q) / (m Q_max), 0, 1)

with the smoothstep ``S(t) = 3 t^2 - 2 t^3``: ``phi = 0`` where ``Q >= Q_max`` (Eq. 10 itself), ``phi = 2``
where ``Q <= (1 - m) Q_max`` (then ``h <= (cos alpha_max - 1) |v| < 0`` whatever the attitude: no constraint),
and in between the allowed cone opens continuously over the band ``m Q_max`` below Q_max.  It implies Eq. 10
and is C1 in the state: a node near Q_max is neither switched on and off between iterates (the chattering of
Eq. 17's product ``-min(g, 0) c``, SCVX-NOTES) nor bound for good once it crossed (the latched set of
:func:`gnc.guidance.problem.aoa_linearisation`, which on Table 2 held the AoA bound at 27 of 30 nodes, down to
Q = 13 kPa for Q_max = 40 kPa).  A piecewise-linear ``phi`` (C0) made nodes on its kinks cycle between two
linearisations (FSW AoA settings, Table 2: a 2-cycle of t_f 64.11 / 64.15 s to the iteration cap).  Guarded by
``tests/unit/gnc/guidance/test_aoa.py``.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from gnc.models.atmosphere import atmosphere_state


@njit(cache=True)
def aoa_band_linearisation(X, atm, q_max, band, cos_alpha_max, h_scale, dx, coef, bvec, hval):
    """Rows ``Q_max h(x_k) / h_scale <= beta_k`` of the band form, linearised about ``X`` (physical) at every node.

    Parameters
    ----------
    X : (K, 14) states; atm : packed atmosphere ``[code, rho0, p0, H]``; q_max : Q_max (Pa)
    band : m, the width of the band below Q_max as a fraction of it (> 0)
    cos_alpha_max, h_scale, dx : cos(alpha_max), the scale of h (Pa m/s) and of the states
    coef, bvec, hval : (K, 8), (K,), (K,) outputs -- the row over ``[r_x, v, q]`` (scaled), its right-hand side
        (``coef . x_hat - b = h / h_scale * Q_max`` at ``X``) and its value at ``X`` (> 0: violated)
    """
    K = X.shape[0]
    f = q_max / h_scale
    inv = 1.0 / (band * q_max)
    for k in range(K):
        v = X[k, 4:7]
        q = X[k, 7:11]
        rho, drho, _p, _dp, _a = atmosphere_state(int(atm[0]), X[k, 1], atm[1], atm[2], atm[3])
        v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
        speed = np.sqrt(v2 + 1e-12)
        Q = 0.5 * rho * v2
        t = min(max((q_max - Q) * inv, 0.0), 1.0)
        phi = 2.0 * t * t * (3.0 - 2.0 * t)          # smoothstep: C1 at both ends of the band
        dphi = -12.0 * t * (1.0 - t) * inv
        q1, q2, q3, q4 = q[0], q[1], q[2], q[3]
        c0 = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
        c1 = 2.0 * (q1 * q2 + q3 * q4)
        c2 = 2.0 * (q1 * q3 - q2 * q4)
        c = c0 * v[0] + c1 * v[1] + c2 * v[2] + cos_alpha_max * speed
        hval[k] = f * (c - speed * phi)
        coef[k, 0] = f * (-speed * dphi * 0.5 * drho * v2) * dx[1]
        for i in range(3):
            col = c0 if i == 0 else (c1 if i == 1 else c2)
            dc = col + cos_alpha_max * v[i] / speed
            coef[k, 1 + i] = f * (dc - v[i] / speed * phi - speed * dphi * rho * v[i]) * dx[4 + i]
        coef[k, 4] = f * (2.0 * q2 * v[1] + 2.0 * q3 * v[2]) * dx[7]
        coef[k, 5] = f * (-4.0 * q2 * v[0] + 2.0 * q1 * v[1] - 2.0 * q4 * v[2]) * dx[8]
        coef[k, 6] = f * (-4.0 * q3 * v[0] + 2.0 * q4 * v[1] + 2.0 * q1 * v[2]) * dx[9]
        coef[k, 7] = f * (2.0 * q3 * v[1] - 2.0 * q2 * v[2]) * dx[10]
        acc = coef[k, 0] * X[k, 1] / dx[1]
        for j in range(1, 8):
            acc += coef[k, j] * X[k, 3 + j] / dx[3 + j]
        bvec[k] = acc - hval[k]
