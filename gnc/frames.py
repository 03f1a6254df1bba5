"""Frame and attitude conventions of the whole project (written once, here; tested in tests/unit/gnc/test_frames.py).

Frames
------
* ``I`` -- landing-site-centred inertial frame.  Origin at the landing pad.  ``x_I`` points **up** (altitude,
  opposite to gravity, Eq. 3), ``y_I`` and ``z_I`` span the local horizontal plane (right-handed).
* ``B`` -- vehicle body frame, origin at the centre of gravity.  ``x_B`` is the longitudinal axis pointing from
  the engine towards the nose; the engine thrust acts along ``+x_B`` when the gimbal is centred.  ``y_B``,
  ``z_B`` complete a right-handed triad (the pitch and yaw planes of the controller).  Positions of points
  along the body (gimbal, CG, CP, fins) are given as *stations* ``x`` in metres measured from the engine gimbal
  plane towards the nose.

Quaternion
----------
``q_BI = [q1, q2, q3, q4]`` is **scalar-last** (``q4`` is the scalar part), unit norm, Hamilton product, and it
rotates body vectors into the inertial frame::

    v_I = q_BI (x) [v_B, 0] (x) conj(q_BI)       <=>      v_I = C_IB(q_BI) @ v_B

so ``C_IB`` is the paper's ``R_I^B`` (body -> inertial) and ``C_IB.T`` its ``R_B^I`` (inertial -> body).  With
this convention the kinematics of Eq. 1 are ``q_dot = 1/2 * Omega(omega_B) q = 1/2 q (x) [omega_B, 0]``.  The
identity ``[0, 0, 0, 1]`` means the body axes coincide with the inertial axes: the vehicle stands upright.

Angles
------
* tilt ``theta``: angle between ``x_B`` and ``x_I``; ``cos(theta) = 1 - 2 (q2^2 + q3^2)`` (Eq. 7).
* angle of attack ``alpha``: angle between ``x_B`` and the air-relative velocity ``v_air``; engine-first
  flight (falling base first) is ``alpha = pi`` (Eq. 10, Eq. 31).
* gimbal angle ``delta``: angle between the thrust vector and ``x_B`` (Eq. 11).
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["dcm_IB", "dcm_IB_into", "dcm_IB_elements", "engine_first_attitude", "quat_mul", "quat_from_axis_angle",
           "quat_from_dcm_IB", "tilt_angle", "skew"]


@njit(cache=True)
def dcm_IB(q):
    """Direction-cosine matrix C_IB (body -> inertial) of the scalar-last unit quaternion ``q``."""
    C = np.empty((3, 3))
    dcm_IB_into(q, C)
    return C


@njit(cache=True)
def dcm_IB_elements(q):
    """The nine elements ``(C00, C01, C02, C10, ..., C22)`` of :func:`dcm_IB`, row-major, as a tuple (the
    allocation-free form the control kernels use).

    Parameters
    ----------
    q : (4,) scalar-last unit quaternion ``q_BI``

    Returns
    -------
    tuple of 9 floats: ``C_IB`` row by row (its columns are the body axes in I)
    """
    q1, q2, q3, q4 = q[0], q[1], q[2], q[3]
    return (1.0 - 2.0 * (q2 * q2 + q3 * q3), 2.0 * (q1 * q2 - q3 * q4), 2.0 * (q1 * q3 + q2 * q4),
            2.0 * (q1 * q2 + q3 * q4), 1.0 - 2.0 * (q1 * q1 + q3 * q3), 2.0 * (q2 * q3 - q1 * q4),
            2.0 * (q1 * q3 - q2 * q4), 2.0 * (q2 * q3 + q1 * q4), 1.0 - 2.0 * (q1 * q1 + q2 * q2))


@njit(cache=True)
def dcm_IB_into(q, C):
    """:func:`dcm_IB` written into the preallocated 3x3 ``C`` (hot paths)."""
    e = dcm_IB_elements(q)
    for i in range(3):
        for j in range(3):
            C[i, j] = e[3 * i + j]


@njit(cache=True)
def quat_mul(p, q):
    """Hamilton product ``p (x) q`` of scalar-last quaternions."""
    out = np.empty(4)
    out[0] = p[3] * q[0] + q[3] * p[0] + p[1] * q[2] - p[2] * q[1]
    out[1] = p[3] * q[1] + q[3] * p[1] + p[2] * q[0] - p[0] * q[2]
    out[2] = p[3] * q[2] + q[3] * p[2] + p[0] * q[1] - p[1] * q[0]
    out[3] = p[3] * q[3] - p[0] * q[0] - p[1] * q[1] - p[2] * q[2]
    return out


def quat_from_axis_angle(axis, angle_rad: float) -> np.ndarray:
    """Scalar-last quaternion of a rotation by ``angle_rad`` about the unit ``axis`` (body -> inertial)."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([np.sin(0.5 * angle_rad) * axis, [np.cos(0.5 * angle_rad)]])


def quat_from_dcm_IB(C: np.ndarray) -> np.ndarray:
    """Scalar-last quaternion (q4 >= 0) whose ``dcm_IB`` is ``C`` (Shepperd's method)."""
    C = np.asarray(C, dtype=float)
    tr = np.trace(C)
    cands = np.array([C[0, 0], C[1, 1], C[2, 2], tr])
    i = int(np.argmax(cands))
    q = np.empty(4)
    if i == 3:
        q[3] = 0.5 * np.sqrt(1.0 + tr)
        f = 0.25 / q[3]
        q[0] = (C[2, 1] - C[1, 2]) * f
        q[1] = (C[0, 2] - C[2, 0]) * f
        q[2] = (C[1, 0] - C[0, 1]) * f
    else:
        j, k = (i + 1) % 3, (i + 2) % 3
        q[i] = 0.5 * np.sqrt(1.0 + 2.0 * C[i, i] - tr)
        f = 0.25 / q[i]
        q[3] = (C[k, j] - C[j, k]) * f
        q[j] = (C[j, i] + C[i, j]) * f
        q[k] = (C[k, i] + C[i, k]) * f
    if q[3] < 0.0:
        q = -q
    return q / np.linalg.norm(q)


def engine_first_attitude(v_I, fallback=None) -> np.ndarray:
    """``q_BI`` of engine-first flight along ``v_I``: ``x_B = -v / |v|`` (``alpha = pi`` in calm air), never
    below the horizon (a rising vehicle gets ``x_B = x_I``), ``y_B = z_I x x_B`` normalised (``y_I x x_B``
    when ``x_B`` is within 26 deg of ``z_I``), ``z_B = x_B x y_B``.

    The one definition used by the closed loop's initial state, the replay's and the guidance's cold guess
    (tests/unit/gnc/test_frames.py::test_engine_first_attitude*).

    Parameters
    ----------
    v_I : (3,) velocity in I (m/s)
    fallback : (4,) quaternion returned (copied) when ``|v| < 1e-6`` m/s; default the identity (upright)

    Returns
    -------
    (4,) scalar-last unit quaternion ``q_BI``
    """
    v = np.asarray(v_I, dtype=float)
    s = float(np.linalg.norm(v))
    if not s >= 1e-6:
        return np.array([0.0, 0.0, 0.0, 1.0]) if fallback is None else np.array(fallback, dtype=float)
    xb = -v / s
    if xb[0] < 0.0:          # never an upside-down body
        xb = np.array([1.0, 0.0, 0.0])
    ref = np.array([0.0, 0.0, 1.0]) if abs(xb[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    yb = np.cross(ref, xb)
    yb /= np.linalg.norm(yb)
    zb = np.cross(xb, yb)
    return quat_from_dcm_IB(np.column_stack([xb, yb, zb]))


@njit(cache=True)
def tilt_angle(q):
    """Tilt of ``x_B`` from the vertical ``x_I`` (rad), Eq. 7."""
    c = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])
    return np.arccos(min(1.0, max(-1.0, c)))


@njit(cache=True)
def skew(w):
    """Cross-product matrix: ``skew(a) @ b == a x b``."""
    S = np.zeros((3, 3))
    S[0, 1] = -w[2]
    S[0, 2] = w[1]
    S[1, 0] = w[2]
    S[1, 2] = -w[0]
    S[2, 0] = -w[1]
    S[2, 1] = w[0]
    return S
