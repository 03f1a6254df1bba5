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
from numba import njit

from gnc.models.atmosphere import atmosphere_state
from gnc.models.dynamics import (I_M, I_R, I_V, N_PARAMS, P_AE, P_ATM, P_G0, P_HSCALE, P_ISP_G0, P_P0, P_RE,
                                 P_RHO0, P_SREF, gravity)

__all__ = ["LcvxProblem", "Reference", "straight_line_reference", "evaluate_reference", "point_mass_rhs",
           "point_mass_defects", "propagate_intervals", "defect_correction", "drag_acceleration",
           "atmosphere_arrays", "compile_kernels", "initial_state_vector"]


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
    aoa_penalty: float = 0.0       # > 0: the cone soft, this exact-penalty weight on its slack (lcvx_socp); 0 = hard
    stop_thrust_fraction: float = 0.0   # stopping gate (lcvx_socp): the fall stoppable with this share of T_max ...
    stop_gate_altitude_m: float = 0.0   # ... at the nodes under this reference altitude; 0 = off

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
    # (K-1, 7) defect correction [r (m), v (m/s), z]: exact point-mass propagation of each reference interval
    # minus the SOCP's discrete model evaluated on the reference (zero without reference controls)
    correction: np.ndarray | None = None

    def evaluated_only(self) -> "Reference":
        """The same terms with the drag Jacobians zeroed: drag evaluated on the reference, not linearised (the
        first solve, from a guess that is no trajectory: a linearisation about it is exploited far from it --
        rho linear in h goes negative a scale height above -- and its fixed point goes infeasible)."""
        return replace(self, jac_v=np.zeros_like(self.jac_v), jac_h=np.zeros_like(self.jac_h))


def straight_line_reference(prob: LcvxProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r (K,3), v (K,3), m (K)): straight lines between the boundary conditions, mass down to the middle of
    the propellant (the 6-DoF cold guess of :func:`gnc.guidance.reference.cold_guess`)."""
    tau = np.linspace(0.0, 1.0, prob.K)[:, None]
    r = (1 - tau) * np.asarray(prob.r0_m) + tau * np.asarray(prob.rf_m)
    v = (1 - tau) * np.asarray(prob.v0_m_s) + tau * np.asarray(prob.vf_m_s)
    m = (1 - tau[:, 0]) * prob.m0_kg + tau[:, 0] * 0.5 * (prob.m0_kg + prob.m_dry_kg)
    return r, v, m


@njit(cache=True)
def atmosphere_arrays(params, h, rho, drho, P, g):
    """rho, d rho / dh, P_amb (US76 / exponential / none) and g(h) (Eq. 3) at every altitude of ``h``."""
    for i in range(h.size):
        rho[i], drho[i], P[i], _dp, _a = atmosphere_state(int(params[P_ATM]), h[i], params[P_RHO0], params[P_P0],
                                                          params[P_HSCALE])
        g[i] = gravity(h[i], params)[0]


def _atmosphere(prob: LcvxProblem, h: np.ndarray):
    h = np.ascontiguousarray(h, dtype=float)
    rho, drho, P, g = (np.empty(h.size) for _ in range(4))
    atmosphere_arrays(prob.params, h, rho, drho, P, g)
    return rho, drho, P, g


def drag_acceleration(prob: LcvxProblem, r: np.ndarray, v: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Eq. 15 drag per unit mass ``-1/2 rho |v| S c_ax v / m`` at each row (m/s^2)."""
    rho = _atmosphere(prob, r[:, 0])[0]
    k = 0.5 * prob.params[P_SREF] * prob.c_ax
    return (-k * rho * np.linalg.norm(v, axis=1) / m)[:, None] * v


def evaluate_reference(prob: LcvxProblem, r: np.ndarray, v: np.ndarray, m: np.ndarray,
                       aoa_on: np.ndarray | None = None) -> Reference:
    """The exogenous terms of the SOCP on the reference ``(r, v, m)`` (rows = nodes); ``aoa_on`` (bool, K):
    nodes where the angle-of-attack cone stays imposed whatever the reference's Q (a sticky trigger)."""
    p = prob.params
    K = r.shape[0]
    rho, drho, P, g = _atmosphere(prob, r[:, 0])
    kd = 0.5 * p[P_SREF] * prob.c_ax
    s = np.maximum(np.linalg.norm(v, axis=1), 1e-9)
    # Eq. 15 and its linearisation: d(-k rho |v| v / m)/dv, d(.)/dh
    w = (-kd * rho * s / m)[:, None] * v
    jv = (-kd * rho / m)[:, None, None] * (s[:, None, None] * np.eye(3) + v[:, :, None] * v[:, None, :] / s[:, None, None])
    jh = (-kd * drho * s / m)[:, None] * v
    w[:, 0] -= g
    rho_min = np.full(K, prob.thrust_min_n)
    if prob.thrust_vac_min_n > 0.0:
        rho_min = np.maximum(rho_min, prob.thrust_vac_min_n - p[P_AE] * P)
    aoa_dir = np.tile([1.0, 0.0, 0.0], (K, 1))
    aoa_cos = np.full(K, -1.0)
    if prob.aoa_enabled:
        on = (s > 1e-6) & (0.5 * rho * s * s > prob.q_max_pa)
        if aoa_on is not None:
            on |= aoa_on & (s > 1e-6)
        aoa_dir[on] = -v[on] / s[on, None]
        aoa_cos[on] = math.cos(prob.alpha_max_rad)
    return Reference(w, jv, jh, np.array(v, dtype=float), np.array(r[:, 0], dtype=float), P, np.log(m), rho_min,
                     aoa_dir, aoa_cos)


def point_mass_rhs(prob: LcvxProblem, y: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Exact point-mass dynamics ``dy/dt`` of ``y = [r, v, m]`` (rows) under thrust per unit mass ``u``."""
    p = prob.params
    r, v, m = y[:, 0:3], y[:, 3:6], y[:, 6]
    rho, _drho, P, g = _atmosphere(prob, r[:, 0])
    k = 0.5 * p[P_SREF] * prob.c_ax
    out = np.empty_like(y)
    out[:, 0:3] = v
    out[:, 3:6] = u + (-k * rho * np.linalg.norm(v, axis=1) / m)[:, None] * v
    out[:, 3] -= g
    out[:, 6] = -(m * np.linalg.norm(u, axis=1) + p[P_AE] * P) / p[P_ISP_G0]
    return out


@njit(cache=True)
def _rhs_into(params, c_ax, y, u, out):
    """:func:`point_mass_rhs` of one state ``y = [r, v, m]`` into ``out`` (numba)."""
    rho, _d, P, _dp, _a = atmosphere_state(int(params[P_ATM]), y[0], params[P_RHO0], params[P_P0], params[P_HSCALE])
    g = gravity(y[0], params)[0]
    s = math.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5])
    k = 0.5 * params[P_SREF] * c_ax * rho * s / y[6]
    un = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    for i in range(3):
        out[i] = y[3 + i]
        out[3 + i] = u[i] - k * y[3 + i]
    out[3] -= g
    out[6] = -(y[6] * un + params[P_AE] * P) / params[P_ISP_G0]


@njit(cache=True)
def _propagate(params, c_ax, h_int, Y0, U, substeps, out):
    n = Y0.shape[0]
    k1, k2, k3, k4 = np.empty(7), np.empty(7), np.empty(7), np.empty(7)
    y, tmp, ua, ub, uc = np.empty(7), np.empty(7), np.empty(3), np.empty(3), np.empty(3)
    for i in range(n):
        h = h_int[i] / substeps
        y[:] = Y0[i]
        for j in range(substeps):
            s0, s1, s2 = j / substeps, (j + 0.5) / substeps, (j + 1.0) / substeps
            for c in range(3):
                ua[c] = (1 - s0) * U[i, c] + s0 * U[i + 1, c]
                ub[c] = (1 - s1) * U[i, c] + s1 * U[i + 1, c]
                uc[c] = (1 - s2) * U[i, c] + s2 * U[i + 1, c]
            _rhs_into(params, c_ax, y, ua, k1)
            tmp[:] = y + 0.5 * h * k1
            _rhs_into(params, c_ax, tmp, ub, k2)
            tmp[:] = y + 0.5 * h * k2
            _rhs_into(params, c_ax, tmp, ub, k3)
            tmp[:] = y + h * k3
            _rhs_into(params, c_ax, tmp, uc, k4)
            y[:] = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[i] = y


def propagate_intervals(prob: LcvxProblem, dt, r, v, m, u, substeps: int = 20) -> np.ndarray:
    """``(K-1, 7)`` end states ``[r, v, m]`` of every interval integrated from its starting node through
    :func:`point_mass_rhs` (RK4, ``substeps`` steps, ``u`` first-order hold); ``dt`` scalar or per interval."""
    Y0 = np.ascontiguousarray(np.column_stack([r[:-1], v[:-1], m[:-1]]), dtype=float)
    h = np.ascontiguousarray(np.broadcast_to(np.asarray(dt, dtype=float), (Y0.shape[0],)))
    out = np.empty_like(Y0)
    _propagate(prob.params, float(prob.c_ax), h, Y0, np.ascontiguousarray(u, dtype=float), int(substeps), out)
    return out


def point_mass_defects(prob: LcvxProblem, t: np.ndarray, r: np.ndarray, v: np.ndarray, m: np.ndarray,
                       u: np.ndarray, substeps: int = 20) -> dict:
    """Largest defects of a plan re-integrated through :func:`point_mass_rhs`, interval by interval.

    Each interval starts from its plan node and is integrated (RK4, ``substeps`` steps; ``u`` first-order
    hold) to the next node; returns the largest position (m), velocity (m/s) and mass (kg) differences.
    """
    d = propagate_intervals(prob, np.diff(t), r, v, m, u, substeps) - np.column_stack([r[1:], v[1:], m[1:]])
    return {"position_m": float(np.max(np.linalg.norm(d[:, 0:3], axis=1))),
            "velocity_m_s": float(np.max(np.linalg.norm(d[:, 3:6], axis=1))),
            "mass_kg": float(np.max(np.abs(d[:, 6])))}


def defect_correction(prob: LcvxProblem, ref: Reference, t_f: float, r, v, m, u, sigma,
                      substeps: int = 8) -> np.ndarray:
    """``(K-1, 7)``: exact propagation of each reference interval minus the SOCP's discrete model on it.

    Added to the dynamics rows, it makes the model exact at the reference (the role of ``z_k`` in the 6-DoF
    first-order hold, Eq. 14): at the fixed point the plan's re-integration defects vanish instead of
    carrying the trapezoid error of drag over dt (test_lcvx_dynamics)."""
    K = r.shape[0]
    dt = t_f / (K - 1)
    exact = propagate_intervals(prob, dt, r, v, m, u, substeps)
    a = u + ref.w
    c = prob.exhaust_speed
    bp = prob.params[P_AE] * ref.pressure / (c * m)
    model = np.empty((K - 1, 7))
    model[:, 0:3] = r[:-1] + dt * v[:-1] + dt * dt * (a[:-1] / 3 + a[1:] / 6)
    model[:, 3:6] = v[:-1] + 0.5 * dt * (a[:-1] + a[1:])
    z = np.log(m)
    model[:, 6] = z[:-1] - 0.5 * dt * (sigma[:-1] / c + bp[:-1] + sigma[1:] / c + bp[1:])
    out = exact.copy()
    out[:, 6] = np.log(exact[:, 6])
    return out - model


def initial_state_vector(x0) -> tuple[np.ndarray, np.ndarray, float]:
    """(r, v, m) of a 6-DoF state vector (layout of :mod:`gnc.models.dynamics`)."""
    x0 = np.asarray(x0, dtype=float)
    return x0[I_R:I_R + 3].copy(), x0[I_V:I_V + 3].copy(), float(x0[I_M])


def compile_kernels() -> None:
    """Run the numba kernels of the model once (JIT compilation or cache loading happens here, not inside the
    first plan of a flight: call it at start-up, as :class:`gnc.guidance.scvx.SCvxGuidance` does for its own)."""
    h = np.array([1000.0, 0.0])
    rho, drho, P, g = (np.empty(2) for _ in range(4))
    params = np.zeros(N_PARAMS)
    params[P_ISP_G0], params[P_ATM], params[P_G0], params[P_RE] = 3000.0, 1.0, 9.80665, 6.371e6
    atmosphere_arrays(params, h, rho, drho, P, g)
    Y0 = np.array([[1000.0, 0.0, 0.0, -10.0, 0.0, 0.0, 1000.0]])
    _propagate(params, 0.5, np.array([1.0]), Y0, np.zeros((2, 3)), 1, np.empty_like(Y0))
