"""The 3-DoF point-mass model of the lossless-convexification planner (:mod:`gnc.guidance.lcvx`).

The on-board 6-DoF model of Eq. 1 reduced to its centre of mass (Acikmese & Ploen 2007):

    r' = v,    v' = T / m + g(h) + D / m,    m' = -(|T| + A_e P_amb(h)) / (I_sp g0)

with Eq. 3's gravity ``g = [-g(h), 0, 0]``, Eq. 15's spherical drag ``D = -1/2 rho(h) |v| S_ref c_ax v`` and
Eq. 1's nozzle back-pressure term, from the same packed parameter array as the 6-DoF guidance
(:func:`gnc.models.dynamics.pack_params`) so the two planners fly the same physics.

* :class:`LcvxProblem` -- boundary conditions, limits and physical constants of one planning problem.
* :class:`Reference` -- the terms evaluated on a reference trajectory (the previous iterate): gravity plus
  drag acceleration ``w_k`` and the drag's Jacobians in velocity and altitude, ambient pressure ``P_k``, log
  mass ``z_ref,k``, thrust floor ``rho_min,k`` and the angle-of-attack cone directions.  Drag is
  *linearised about the previous iterate* in v and h (its mass held at the reference's): evaluated only,
  the minimum-fuel plan exploits drag it will not get and the fixed point oscillates by hundreds of kg; the
  planner iterates the linearisation to a fixed point (:mod:`gnc.guidance.lcvx`), and
  :func:`point_mass_defects` measures what is left (test_lcvx_dynamics).
* :func:`point_mass_defects` -- re-integration of a plan through the exact point-mass dynamics (RK4 on every
  interval from its starting node, the thrust per unit mass first-order hold as in the SOCP).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from gnc.models.atmosphere import atmosphere_state
from gnc.models.dynamics import (I_M, I_R, I_V, P_AE, P_ATM, P_HSCALE, P_ISP_G0, P_P0, P_RHO0, P_SREF,
                                 gravity)

__all__ = ["LcvxProblem", "Reference", "straight_line_reference", "evaluate_reference", "point_mass_rhs",
           "point_mass_defects", "drag_acceleration"]


@dataclass(frozen=True)
class LcvxProblem:
    """One 3-DoF landing problem (SI units, frames of :mod:`gnc.frames`: x up, pad at the origin).

    ``params`` is the packed on-board model (:func:`gnc.models.dynamics.pack_params`): Isp g0, A_e (0 without
    back pressure), S_ref, gravity and atmosphere models.  ``c_ax`` is Eq. 15's coefficient.
    """
    r0_m: tuple
    v0_m_s: tuple
    m0_kg: float
    rf_m: tuple
    vf_m_s: tuple
    m_dry_kg: float
    m_wet_kg: float
    thrust_max_n: float
    thrust_min_n: float            # the paper's T_min (Eq. 12)
    thrust_vac_min_n: float        # deep-throttle floor (vacuum); the net floor is T_vac_min - A_e P(h); 0 = none
    tilt_max_rad: float            # thrust pointing cone (Eq. 7 with x_B along the thrust)
    final_tilt_max_rad: float      # ... at the last node (upright body within the gimbal, Eq. 11)
    glide_slope_rad: float         # Eq. 6, apex at the landing point
    c_ax: float
    params: np.ndarray
    K: int = 30
    tf_guess_s: float = 60.0
    tf_min_s: float = 5.0
    tf_max_s: float = 300.0
    q_max_pa: float = 0.0          # angle-of-attack cone (Eq. 10 analogue) where Q_ref > q_max; 0 = off
    alpha_max_rad: float = math.pi

    @property
    def exhaust_speed(self) -> float:
        return float(self.params[P_ISP_G0])

    @property
    def aoa_enabled(self) -> bool:
        return self.q_max_pa > 0.0 and self.alpha_max_rad < math.pi

    def with_(self, **kw) -> "LcvxProblem":
        return replace(self, **kw)

    def check(self) -> str:
        """Reason the problem cannot be planned ('' if it can): finite inputs, mass within [m_dry, m_wet],
        altitude >= 0, K >= 3, consistent limits."""
        vec = np.concatenate([self.r0_m, self.v0_m_s, self.rf_m, self.vf_m_s])
        scal = np.array([self.m0_kg, self.m_dry_kg, self.m_wet_kg, self.thrust_max_n, self.thrust_min_n,
                         self.tf_guess_s, self.tf_min_s, self.tf_max_s])
        if vec.shape != (12,):
            return "positions and velocities must have 3 components each"
        if not (np.all(np.isfinite(vec)) and np.all(np.isfinite(scal)) and np.all(np.isfinite(self.params))):
            return "non-finite (NaN or infinite) initial state, target or parameter"
        if not self.m_dry_kg < self.m0_kg <= self.m_wet_kg * (1 + 1e-9):
            return (f"initial mass {self.m0_kg:.6g} kg outside (m_dry, m_wet] = ({self.m_dry_kg:.6g}, "
                    f"{self.m_wet_kg:.6g}] kg")
        if self.r0_m[0] < 0.0:
            return f"initial altitude {self.r0_m[0]:.6g} m is below the ground (x < 0)"
        if self.K < 3:
            return f"K must be >= 3 (got {self.K})"
        if not (0 <= self.thrust_min_n < self.thrust_max_n):
            return "thrust bounds: need 0 <= T_min < T_max"
        if not (0 < self.tf_min_s < self.tf_max_s):
            return "time-of-flight bounds: need 0 < t_min < t_max"
        return ""


@dataclass
class Reference:
    """Exogenous terms of the SOCP on the K nodes of the normalised time (see the module docstring)."""
    w: np.ndarray          # (K, 3) gravity + drag acceleration at the reference, m/s^2
    jac_v: np.ndarray      # (K, 3, 3) d(drag/m)/dv at the reference, 1/s
    jac_h: np.ndarray      # (K, 3) d(drag/m)/dh at the reference, 1/s^2
    v: np.ndarray          # (K, 3) reference velocity
    h: np.ndarray          # (K,) reference altitude
    pressure: np.ndarray   # (K,) ambient pressure, Pa
    z: np.ndarray          # (K,) log mass of the reference
    rho_min: np.ndarray    # (K,) net thrust lower bound, N
    aoa_dir: np.ndarray    # (K, 3) unit -v_ref where the AoA cone is active, else anything
    aoa_cos: np.ndarray    # (K,) cos(alpha_max) where active, -1 (inactive: implied by |u| <= sigma) else


def straight_line_reference(prob: LcvxProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r (K,3), v (K,3), m (K)): straight lines between the boundary conditions, mass down to the middle of
    the propellant (the 6-DoF cold guess of :func:`gnc.guidance.reference.cold_guess`)."""
    tau = np.linspace(0.0, 1.0, prob.K)[:, None]
    r = (1 - tau) * np.asarray(prob.r0_m) + tau * np.asarray(prob.rf_m)
    v = (1 - tau) * np.asarray(prob.v0_m_s) + tau * np.asarray(prob.vf_m_s)
    m = (1 - tau[:, 0]) * prob.m0_kg + tau[:, 0] * 0.5 * (prob.m0_kg + prob.m_dry_kg)
    return r, v, m


def drag_acceleration(prob: LcvxProblem, r: np.ndarray, v: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Eq. 15 drag per unit mass ``-1/2 rho |v| S c_ax v / m`` at each row (m/s^2)."""
    p = prob.params
    out = np.empty_like(v)
    k = 0.5 * p[P_SREF] * prob.c_ax
    for i in range(v.shape[0]):
        rho = atmosphere_state(int(p[P_ATM]), float(r[i, 0]), p[P_RHO0], p[P_P0], p[P_HSCALE])[0]
        out[i] = -k * rho * np.linalg.norm(v[i]) * v[i] / m[i]
    return out


def evaluate_reference(prob: LcvxProblem, r: np.ndarray, v: np.ndarray, m: np.ndarray) -> Reference:
    """The exogenous terms of the SOCP on the reference ``(r, v, m)`` (rows = nodes)."""
    p = prob.params
    K = r.shape[0]
    w = drag_acceleration(prob, r, v, m)
    jv, jh = np.zeros((K, 3, 3)), np.zeros((K, 3))
    kd = 0.5 * p[P_SREF] * prob.c_ax
    P = np.empty(K)
    rho_min = np.full(K, prob.thrust_min_n)
    aoa_dir = np.tile([1.0, 0.0, 0.0], (K, 1))
    aoa_cos = np.full(K, -1.0)
    for k in range(K):
        h = float(r[k, 0])
        rho, drho, P[k], _dp, _a = atmosphere_state(int(p[P_ATM]), h, p[P_RHO0], p[P_P0], p[P_HSCALE])
        s = float(np.linalg.norm(v[k]))
        if s > 1e-9:     # Eq. 15 linearised: d(-k rho |v| v / m)/dv and /dh
            jv[k] = -kd * rho / m[k] * (s * np.eye(3) + np.outer(v[k], v[k]) / s)
            jh[k] = -kd * drho * s * v[k] / m[k]
        w[k, 0] -= gravity(h, p)[0]
        if prob.thrust_vac_min_n > 0.0:
            rho_min[k] = max(rho_min[k], prob.thrust_vac_min_n - p[P_AE] * P[k])
        if prob.aoa_enabled and s > 1e-6 and 0.5 * rho * s * s > prob.q_max_pa:
            aoa_dir[k] = -v[k] / s
            aoa_cos[k] = math.cos(prob.alpha_max_rad)
    return Reference(w, jv, jh, np.array(v, dtype=float), np.array(r[:, 0], dtype=float), P, np.log(m), rho_min,
                     aoa_dir, aoa_cos)


def point_mass_rhs(prob: LcvxProblem, y: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Exact point-mass dynamics ``dy/dt`` of ``y = [r, v, m]`` (rows) under thrust per unit mass ``u``."""
    p = prob.params
    out = np.empty_like(y)
    r, v, m = y[:, 0:3], y[:, 3:6], y[:, 6]
    out[:, 0:3] = v
    out[:, 3:6] = u + drag_acceleration(prob, r, v, m)
    for i in range(y.shape[0]):
        h = float(r[i, 0])
        out[i, 3] -= gravity(h, p)[0]
        P = atmosphere_state(int(p[P_ATM]), h, p[P_RHO0], p[P_P0], p[P_HSCALE])[2]
        out[i, 6] = -(m[i] * np.linalg.norm(u[i]) + p[P_AE] * P) / p[P_ISP_G0]
    return out


def point_mass_defects(prob: LcvxProblem, t: np.ndarray, r: np.ndarray, v: np.ndarray, m: np.ndarray,
                       u: np.ndarray, substeps: int = 20) -> dict:
    """Largest defects of a plan re-integrated through :func:`point_mass_rhs`, interval by interval.

    Each interval starts from its plan node and is integrated (RK4, ``substeps`` steps; ``u`` first-order
    hold) to the next node; returns the largest position (m), velocity (m/s) and mass (kg) differences.
    """
    y = np.column_stack([r[:-1], v[:-1], m[:-1]])
    dt = np.diff(t)[:, None]
    h = dt / substeps
    for j in range(substeps):
        s0 = j / substeps
        s1 = (j + 0.5) / substeps
        s2 = (j + 1.0) / substeps
        ua = (1 - s0) * u[:-1] + s0 * u[1:]
        ub = (1 - s1) * u[:-1] + s1 * u[1:]
        uc = (1 - s2) * u[:-1] + s2 * u[1:]
        k1 = point_mass_rhs(prob, y, ua)
        k2 = point_mass_rhs(prob, y + 0.5 * h * k1, ub)
        k3 = point_mass_rhs(prob, y + 0.5 * h * k2, ub)
        k4 = point_mass_rhs(prob, y + h * k3, uc)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    d = y - np.column_stack([r[1:], v[1:], m[1:]])
    return {"position_m": float(np.max(np.linalg.norm(d[:, 0:3], axis=1))),
            "velocity_m_s": float(np.max(np.linalg.norm(d[:, 3:6], axis=1))),
            "mass_kg": float(np.max(np.abs(d[:, 6])))}


def initial_state_vector(x0) -> tuple[np.ndarray, np.ndarray, float]:
    """(r, v, m) of a 6-DoF state vector (layout of :mod:`gnc.models.dynamics`)."""
    x0 = np.asarray(x0, dtype=float)
    return x0[I_R:I_R + 3].copy(), x0[I_V:I_V + 3].copy(), float(x0[I_M])
