"""Diagonal scaling of the SOCP variables and the time-of-flight bounds, derived from the problem itself.

The subproblem is solved in scaled variables ``x = D_x x_hat``, ``u = D_u u_hat``, ``sigma = d_sigma sigma_hat``
so that every scaled quantity on a typical trajectory is O(1).  No scale is a constant written for one vehicle:
each comes from the boundary conditions and the vehicle's limits (:meth:`Scaling.for_problem`):

=========  ==========================================  ==========================  ===================
quantity   scale                                       Table 2 booster             Szmuk 2018 (nondim)
=========  ==========================================  ==========================  ===================
m          wet mass                                    14,000 kg                   2
r_I        L = |r_0 - r_f|                             29,155 m                    5.66
v_I        V = max(|v_0|, |v_f|, L / t_guess)           1,279 m/s                   2.24
q_BI       1                                           (unit quaternion)           1
omega_B    omega_max                                   0.50 rad/s                  1.05 rad/s
T_B, Gamma T_max                                       600 kN                      5
sigma      t_guess (scenario ``tof_guess_s``)          60 s                        3
=========  ==========================================  ==========================  ===================

The discrete model transforms as ``A_hat = D_x^-1 A D_x``, ``Bm_hat = D_x^-1 Bm D_u``, ``S_hat = D_x^-1 S
d_sigma``, ``z_hat = D_x^-1 z``; virtual controls, trust-region steps, the defects of the convergence test and
the tolerances of the guidance settings are all relative to these scales.  The penalisation weights of Table 1
act on the scaled quantities.

:func:`sigma_bounds` gives the time-of-flight interval of one solve from its own initial state (Eq. 19's sigma
bounds): a kinematic lower bound no trajectory can beat and an endurance upper bound no trajectory can
exceed, so the bounds never clamp a real optimum (guarded by ``tests/unit/gnc/guidance/test_scaling.py``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NU, NX


@dataclass(frozen=True)
class Scaling:
    x: np.ndarray       # (14,) D_x
    u: float            # D_u (thrust)
    sigma: float        # d_sigma

    @classmethod
    def from_values(cls, mass, length, speed, omega, thrust, time) -> "Scaling":
        """A scaling from its six magnitudes (kg, m, m/s, rad/s, N, s)."""
        d = np.ones(NX)
        d[I_M] = mass
        d[I_R:I_R + 3] = length
        d[I_V:I_V + 3] = speed
        d[I_Q:I_Q + 4] = 1.0
        d[I_W:I_W + 3] = omega
        d.setflags(write=False)
        return cls(d, float(thrust), float(time))

    @classmethod
    def for_problem(cls, vehicle, scenario) -> "Scaling":
        """Scales of the problem ``(vehicle, scenario)``: see the module table.

        Parameters
        ----------
        vehicle : gnc.config.Vehicle
        scenario : gnc.config.Scenario

        Returns
        -------
        Scaling
        """
        r0, rf = np.asarray(scenario.initial.r_I_m, float), np.asarray(scenario.final.r_I_m, float)
        v0, vf = np.asarray(scenario.initial.v_I_m_s, float), np.asarray(scenario.final.v_I_m_s, float)
        t = float(scenario.tof_guess_s)
        length = float(np.linalg.norm(r0 - rf))
        speed = max(float(np.linalg.norm(v0)), float(np.linalg.norm(vf)), length / t)
        if length <= 0.0:          # a hover-in-place problem: the distance covered at the speed scale
            length = speed * t
        if speed <= 0.0:
            raise ValueError("scaling: the scenario has neither a distance nor a speed to cover")
        return cls.from_values(vehicle.mass.wet_mass_kg, length, speed,
                               np.radians(vehicle.limits.omega_max_deg_s), vehicle.engine.thrust_max_n, t)

    @property
    def u_vec(self) -> np.ndarray:
        return np.full(NU, self.u)


def sigma_bounds(x0: np.ndarray, xf: np.ndarray, vehicle, g0: float) -> tuple[float, float]:
    """Time-of-flight bounds ``(sigma_min, sigma_max)`` (s) of a plan from ``x0`` to ``xf``.

    Lower: with the acceleration bounded by ``a = T_max / m_dry + g0`` (thrust plus gravity, aero neglected as
    it only slows the descent), ``|r_f - r_0| <= |v_0| t + a t^2 / 2`` and ``|v_f - v_0| <= a t``; half the
    smaller time that satisfies both, so the bound is inactive at any real optimum.  Upper: the fall from
    ``x0`` to the ground under gravity alone plus the longest burn that can hold the vehicle up (the whole
    propellant at the dry weight's thrust, ``m_prop Isp g0 / (m_dry g0)``), ten times over.

    Parameters
    ----------
    x0, xf : (14,) states
    vehicle : gnc.config.Vehicle
    g0 : float
        Surface gravity (m/s^2).

    Returns
    -------
    (float, float)
    """
    m_dry = vehicle.mass.dry_mass_kg
    a = vehicle.engine.thrust_max_n / m_dry + g0
    dist = float(np.linalg.norm(xf[I_R:I_R + 3] - x0[I_R:I_R + 3]))
    v0 = float(np.linalg.norm(x0[I_V:I_V + 3]))
    dv = float(np.linalg.norm(xf[I_V:I_V + 3] - x0[I_V:I_V + 3]))
    t_reach = (-v0 + np.sqrt(v0 * v0 + 2.0 * a * dist)) / a
    t_min = 0.5 * max(t_reach, dv / a)
    h, vx = max(float(x0[I_R]), 0.0), float(x0[I_V])
    t_fall = (vx + np.sqrt(vx * vx + 2.0 * g0 * h)) / g0
    m_prop = max(float(x0[I_M]) - m_dry, 0.0)
    t_hold = m_prop * vehicle.engine.isp_s / m_dry
    t_max = 10.0 * (t_fall + t_hold)
    return max(t_min, 1e-6 * t_max), t_max
