"""Terminal phase below 1 km, TVC only (paper, "Simulation results": *design a proper guidance algorithm for
the end of the flight until pinpoint landing (starting for example at an altitude lower than 2 km), as in
(Reference 5) where a powered-descent guidance algorithm is used considering only the TVC system*).

A closed-form feedback powered-descent law, evaluated every control tick (allocation-free numba kernel), with
three sub-phases:

* **coast** until ignition: body engine-first into the flow (zero AoA, which the fins hold without effort),
  ``coast_thrust_n`` along it.  The burn ignites (and stays lit, but see :func:`terminal_demand` for the one
  way back to the coast) when either channel needs it: vertically when the
  constant thrust acceleration that stops the fall exactly at the target,
  ``a_req = (V^2 - v_td^2) / (2 h') + g`` (``V = -v_x``, ``h' = h - h_f``, :func:`required_deceleration`),
  reaches ``thrust_fraction * T_max / m`` (the rest is control margin: the plan's "suicide burn", in
  feedback); horizontally when the correction the burn would have to make reaches
  ``lateral_ignition_fraction`` of ``lateral_accel_max_m_s2``.
* **burn**: zero-effort-miss / zero-effort-velocity guidance (E-guidance)

      a_T = 6 ZEM / t_go^2 - 2 ZEV / t_go,   ZEM = r_f - (r + v t_go + g t_go^2 / 2),   ZEV = v_f - (v + g t_go)

  with ``t_go = 2 h' / (V + v_td)``: the vertical channel is then exactly ``a_req`` (a constant deceleration,
  recomputed every tick: feedback), the horizontal channels null the position and velocity errors at the pad
  ``lateral_lead_s`` before touchdown (their horizon ``t_go - lead`` held at ``t_go_min`` at the end, the
  horizontal acceleration capped at ``lateral_accel_max_m_s2``), so the body can come upright.
* **final descent** below ``h_f + final_phase_altitude_m`` (or once the fall is stopped): vertical speed
  ``-clip(h' / t_go_min, v_td, v_final_max)`` tracked with gravity feedforward -- or a hover (vertical speed 0)
  while the horizontal speed would still exceed ``hover_lateral_speed_m_s`` at the ground after the descent's
  damping, ``max(|v_h| exp(-k h / v_td), |v_h| - g tan(4 deg) h / v_td)`` -- and a horizontal law that damps
  the speed first (``-k_v v_h - k_p r_h``): a soft touchdown before a precise one.

**Off-pad landing** (the defined response to a pad out of reach, :func:`divert_time`, used by
:meth:`gnc.control.controller.Controller.tick_terminal`): the caller runs this kernel on the state relative to
a landing site -- the pad, or once the pad is declared out of reach the reachable point ahead,
:func:`off_pad_site`.

The thrust direction stays within ``tilt_max_deg`` of the vertical, narrowing linearly below
``upright_altitude_m`` (of altitude, down to 4 deg) so that the body comes upright for touchdown; the magnitude stays within
the engine's range; the attitude reference is ``x_B`` along the thrust (``MODE_THRUST``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from gnc.control.demand import vector_demand
from gnc.control.layout import S_M, S_R, S_V

__all__ = ["terminal_demand", "required_deceleration", "terminal_params", "divert_time", "rest_to_rest_time",
           "off_pad_site", "NTP", "PHASE_COAST", "PHASE_BURN", "PHASE_FINAL", "TILT_AT_PAD_RAD"]

# parameter vector
(TP_HF, TP_VTD, TP_TGO_MIN, TP_G0, TP_RE, TP_TILT, TP_TMIN, TP_TMAX, TP_KV, TP_HFINAL, TP_HUP,
 TP_FRACTION, TP_COAST_T, TP_VFINAL, TP_ALAT, TP_LATFRAC, TP_LEAD, TP_VHMAX, TP_KVH, TP_KP_F, NTP) = range(21)
PHASE_COAST, PHASE_BURN, PHASE_FINAL = 0, 1, 2
TILT_AT_PAD_RAD = 0.07   # the tilt cone narrows to this (4 deg) at the pad


def terminal_params(terminal, vehicle, env) -> np.ndarray:
    """Pack :class:`gnc.control.params.Terminal` + vehicle + environment into the kernel's vector."""
    tp = np.zeros(NTP)
    tp[TP_HF] = terminal.final_altitude_m
    tp[TP_VTD] = terminal.touchdown_speed_m_s
    tp[TP_TGO_MIN] = terminal.t_go_min_s
    tp[TP_G0] = env.g0_m_s2
    tp[TP_RE] = env.earth_radius_m if env.gravity == "inverse_square" else math.inf
    tp[TP_TILT] = math.radians(terminal.tilt_max_deg)
    tp[TP_TMIN] = vehicle.engine.thrust_min_n
    tp[TP_TMAX] = vehicle.engine.thrust_max_n
    tp[TP_KV] = terminal.k_v_per_s
    tp[TP_HFINAL] = terminal.final_phase_altitude_m
    tp[TP_HUP] = terminal.upright_altitude_m
    tp[TP_FRACTION] = terminal.thrust_fraction
    tp[TP_COAST_T] = terminal.coast_thrust_n
    tp[TP_VFINAL] = terminal.final_descent_speed_max_m_s
    tp[TP_ALAT] = terminal.lateral_accel_max_m_s2
    tp[TP_LATFRAC] = terminal.lateral_ignition_fraction
    tp[TP_LEAD] = terminal.lateral_lead_s
    tp[TP_VHMAX] = terminal.hover_lateral_speed_m_s
    tp[TP_KVH] = terminal.final_lateral_damping_per_s
    tp[TP_KP_F] = terminal.final_lateral_kp_per_s2
    return tp


@njit(cache=True)
def _g(h, tp):
    re = tp[TP_RE]
    if not math.isfinite(re):
        return tp[TP_G0]
    s = re / (re + h)
    return tp[TP_G0] * s * s


@njit(cache=True)
def required_deceleration(h, v_x, tp):
    """Constant thrust acceleration (m/s^2, up) that stops the fall at the target height (module doc)."""
    hp = h - tp[TP_HF]
    V = -v_x
    g = _g(h, tp)
    if hp <= 0.0:
        return g + max(V, 0.0) * 10.0
    if V <= tp[TP_VTD]:
        return g
    return (V * V - tp[TP_VTD] * tp[TP_VTD]) / (2.0 * hp) + g


@njit(cache=True)
def rest_to_rest_time(D, u, a):
    """Shortest time (s) for a double integrator with ``|accel| <= a`` to move by ``D`` (m, along the axis) and
    stop, from speed ``u`` (m/s, same axis): bang-bang with one switch.  Past the stopping point
    ``u |u| / (2 a)`` it accelerates first, ``(-u + 2 sqrt(u^2/2 + a D)) / a``; short of it it brakes first and
    comes back, ``(u + 2 sqrt(u^2/2 - a D)) / a``."""
    if D >= u * abs(u) / (2.0 * a):
        return (-u + 2.0 * math.sqrt(max(0.5 * u * u + a * D, 0.0))) / a
    return (u + 2.0 * math.sqrt(max(0.5 * u * u - a * D, 0.0))) / a


@njit(cache=True)
def divert_time(ry, rz, vy, vz, a, miss):
    """Shortest time (s) to come to rest horizontally within ``miss`` (m) of the pad, with horizontal
    acceleration at most ``a`` on each axis: along the line to the pad, :func:`rest_to_rest_time` to the
    nearest point of ``[d - miss, d + miss]`` (just stopping if the stopping point is already inside); across
    it, stopping the cross speed.  Both axes get the whole ``a`` -- an optimistic bound, so a pad declared out
    of reach by it is out of reach."""
    d = math.sqrt(ry * ry + rz * rz)
    if d > 1e-9:
        ey, ez = -ry / d, -rz / d                      # towards the pad
    else:
        sp = math.sqrt(vy * vy + vz * vz)
        ey, ez = (vy / sp, vz / sp) if sp > 1e-9 else (1.0, 0.0)
    u = vy * ey + vz * ez
    w = abs(-vy * ez + vz * ey)
    stop = u * abs(u) / (2.0 * a)
    if d - miss <= stop <= d + miss:
        t_along = abs(u) / a
    elif stop < d - miss:
        t_along = rest_to_rest_time(d - miss, u, a)
    else:
        t_along = rest_to_rest_time(d + miss, u, a)
    return max(t_along, w / a)


@njit(cache=True)
def off_pad_site(ry, rz, vy, vz, a):
    """The off-pad landing site: where the horizontal motion stops braking at half the authority ``a``,
    ``r_h + v_h |v_h| / a`` (m, horizontal components of r_I)."""
    sp = math.sqrt(vy * vy + vz * vz)
    return ry + vy * sp / a, rz + vz * sp / a


@njit(cache=True)
def _lateral(ry, rz, vy, vz, t, amax):
    """E-guidance horizontal channels (ZEM / ZEV to r_h = 0, v_h = 0 in ``t``), capped at ``amax``, with an
    approach-speed limit: saturated E-guidance is myopic (it accelerates towards a far pad at the cap and then
    cannot stop: 100-200 m overshoots), so farther than 15 m out the speed towards the pad is held under what
    half the authority can stop in the distance left, ``sqrt(amax d)``, by a proportional (1/s) brake."""
    ay = -6.0 * (ry + vy * t) / (t * t) + 2.0 * vy / t
    az = -6.0 * (rz + vz * t) / (t * t) + 2.0 * vz / t
    ah = math.sqrt(ay * ay + az * az)
    d = math.sqrt(ry * ry + rz * rz)
    if d > 15.0:
        uy, uz = -ry / d, -rz / d                       # unit vector towards the pad
        excess = vy * uy + vz * uz - math.sqrt(amax * d)
        a_to = ay * uy + az * uz
        if excess > 0.0 and a_to > -excess:
            ay += (-excess - a_to) * uy                  # along-track: brake in proportion to the excess speed
            az += (-excess - a_to) * uz
    an = math.sqrt(ay * ay + az * az)
    if an > amax:
        ay *= amax / an
        az *= amax / an
    return ay, az, ah


@njit(cache=True)
def terminal_demand(sens, tp, ignited, hover_ok, dm):
    """Stage A of the terminal phase: the wanted net-thrust vector into the demand ``dm``.

    ``ignited``: the burn has started (kept by the caller); ``hover_ok``: the final descent may still hover
    (the caller bounds the hover time).  Returns ``(phase, t_go, ignited, hovering)`` with ``ignited`` the
    burn's state after this tick: set when it ignites, released again (back to the coast) when a lit burn
    finds itself slower than ``final_descent_speed_max_m_s`` far above the pad with less than half of either
    ignition threshold needed -- a burn started too early (or a vehicle thrown upwards) would otherwise hover
    down at that speed for minutes.
    """
    m = sens[S_M]
    h = sens[S_R]
    ry, rz = sens[S_R + 1], sens[S_R + 2]
    vx, vy, vz = sens[S_V], sens[S_V + 1], sens[S_V + 2]
    g = _g(h, tp)
    hp = h - tp[TP_HF]
    V = -vx
    vtd = tp[TP_VTD]
    a_req = required_deceleration(h, vx, tp)
    t_go = 2.0 * hp / (V + vtd) if (hp > 0.0 and V + vtd > 1e-6) else 0.0
    # the horizontal motion is to be finished lead_s before touchdown (the tilt cone narrows at the end)
    t = max(t_go - tp[TP_LEAD], tp[TP_TGO_MIN])
    ay, az, ah_need = _lateral(ry, rz, vy, vz, t, tp[TP_ALAT])
    hovering = False
    # vertical: the constant deceleration reaches its share of T_max; horizontal: what the burn must correct
    # reaches its share of the lateral authority
    v_need = m * a_req / (tp[TP_FRACTION] * tp[TP_TMAX])
    h_need = ah_need / (tp[TP_LATFRAC] * tp[TP_ALAT])
    if not ignited:
        ignited = v_need >= 1.0 or h_need >= 1.0
    elif V < tp[TP_VFINAL] and hp > tp[TP_VFINAL] * tp[TP_TGO_MIN] and v_need < 0.5 and h_need < 0.5:
        ignited = False
    if hp > tp[TP_HFINAL] and V > vtd:
        phase = PHASE_BURN if ignited else PHASE_COAST
        ax = a_req                                    # = E-guidance's vertical channel with this t_go
    else:
        phase = PHASE_FINAL
        v_cmd = -min(max(vtd, max(hp, 0.0) / tp[TP_TGO_MIN]), tp[TP_VFINAL])
        vh = math.sqrt(vy * vy + vz * vz)
        # hover only while the descent would reach the ground sliding faster than the threshold: over the
        # time left at touchdown speed, t = h / v_td, the damping below slows the slide to vh exp(-k t), but
        # never faster than the cone at the pad allows, vh - g tan(TILT_AT_PAD_RAD) t
        t_left = max(h, 0.0) / max(vtd, 0.1)
        vh_td = max(vh * math.exp(-tp[TP_KVH] * t_left), vh - g * math.tan(TILT_AT_PAD_RAD) * t_left)
        if hover_ok and vh_td > tp[TP_VHMAX] and h > 0.5 * tp[TP_HF]:
            v_cmd = 0.0                        # hover until the horizontal speed is damped
            hovering = True
        ax = g + tp[TP_KV] * (v_cmd - vx)
        # horizontal: damp the speed first (the position error is what it is by now)
        ay = -tp[TP_KVH] * vy - tp[TP_KP_F] * ry
        az = -tp[TP_KVH] * vz - tp[TP_KP_F] * rz
    if phase == PHASE_COAST:
        # engine first into the flow (zero AoA: the fins hold it without effort), low thrust
        sp = math.sqrt(vx * vx + vy * vy + vz * vz)
        if sp > 1.0:
            ax, ay, az = -vx / sp, -vy / sp, -vz / sp
        else:
            ax, ay, az = 1.0, 0.0, 0.0
        if ax < 0.26:                 # never more than ~75 deg from the vertical
            ax = 0.26
    # keep the thrust direction within the tilt cone (narrowing to 4 deg at the pad: upright touchdown)
    if ax < 1e-3:
        ax = 1e-3
    ah = math.sqrt(ay * ay + az * az)
    if phase != PHASE_COAST:
        tilt = tp[TP_TILT] * min(1.0, max(h, 0.0) / tp[TP_HUP])
        if tilt < TILT_AT_PAD_RAD:
            tilt = TILT_AT_PAD_RAD
        tan_t = math.tan(tilt)
        if ah > ax * tan_t:
            s = ax * tan_t / ah
            ay *= s
            az *= s
    na = math.sqrt(ax * ax + ay * ay + az * az)
    T = m * na if phase != PHASE_COAST else tp[TP_COAST_T]
    if T > tp[TP_TMAX]:
        T = tp[TP_TMAX]
    elif T < tp[TP_TMIN]:
        T = tp[TP_TMIN]
    vector_demand(T * ax / na, T * ay / na, T * az / na, dm)
    return phase, t_go, ignited, hovering
