"""The control tick (paper Figure 2): demand -> attitude error -> gain-scheduled PID -> control moment ->
allocation -> actuator demands.  Allocation-free per tick (preallocated arrays, numba kernels).

One tick has two stages.

**Stage A -- the demand** (a vector of layout ``DM_*``, :mod:`gnc.control.layout`): the inertial net-thrust
vector ``T_I`` wanted now, the fallback body-axis direction, the reference angular rate and the attitude mode.
Three producers:

* :func:`gnc.control.demand.plan_demand` -- the stored plan sampled at ``t`` (:mod:`gnc.control.reference`)
  plus, optionally, the trajectory-tracking correction ``T_I += m sat(k_r (r_ref - r) + k_v (v_ref - v))``
  (the plan is only refreshed every 10 s; this closes the translational loop in between);
* :func:`gnc.control.terminal.terminal_demand` -- the terminal phase (TVC only);
* :func:`gnc.control.demand.hold_demand` -- body vertical, a given thrust (entry and safe modes).

**Stage B -- :func:`control_law`** (its stages in :mod:`gnc.control.law_stages`): the reference direction
``d_I`` (along ``T_I`` in ``"thrust"`` mode -- the paper's *thrust vector -> theta_ref, psi_ref, T_ref* -- or
the plan's ``x_B``), kept inside the tilt cone of Eq. 7; the attitude error as the small rotation
``e_B = C_BI (x_B x d_I) angle / |x_B x d_I|`` whose ``y`` and ``z`` components drive the decoupled pitch and
yaw PIDs (valid at any roll angle: the paper's low-roll-rate decoupling); the PID in angular-acceleration form
with gains interpolated in altitude,

    alpha_cmd = Kp(h) e + Ki(h) int e dt + Kd(h) (omega_ref - omega),    M_cmd = J_N(m) alpha_cmd - M_aero,model

(the rate error clipped at ``+-max(rate_error_limit_rad_s, |omega|)``,
:func:`gnc.control.law_stages.clipped_rate_error`: a reference rate's kick is bounded, the body's own rate is
always damped in full -- clipped, a large error drove the body past the rate its saturated gimbal could stop)

(anti-windup: the integrator stops while the allocator reports the axis unmet and the error pushes further,
and is clamped; when the current authority ``(l T sin(delta_max) + |E_fin| delta_fin) / J_N`` is short of
``Kp * authority_error_rad`` -- the design tool's own bandwidth rule -- the gains are scaled in frequency,
``Kp s^2, Ki s^3, Kd s``, as a low-thrust, low-Q flight needs); a roll damper ``M_x = -k J_A omega_x`` on the
fins; the aero moment of the on-board spherical model (Eq. 15) cancelled as a feedforward; then
:func:`gnc.control.allocation.allocate`.  The engine demand is the vacuum thrust ``T_net + A_e P_amb(h)``
(Eq. 1's back-pressure term, :mod:`gnc.interfaces`), at least the deep-throttle floor while lit, or 0 (engine
off, no TVC authority: the fins alone) -- lit or off as :class:`gnc.control.engine_switch.IgnitionManager`
decides each tick (hysteresis, minimum burn and coast, the ignition budget, the plan's coasts ahead).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from gnc.config import Environment, Vehicle
from gnc.control import allocation as al
from gnc.control.demand import hold_demand, plan_demand, vector_demand
from gnc.control.engine_switch import IgnitionManager, floor_net_n, planned_coast_s
from gnc.control.law_stages import (aero_moment_feedforward, attitude_error, clipped_rate_error, gain_lookup,
                                    mass_properties, pitch_yaw_authority, prefilter_direction, scheduled_gains,
                                    thrust_magnitude, tilt_cone, update_integrators)
from gnc.control.layout import (CMD_TVAC, CP_AERO_FF, CP_AMAX, CP_CAX, CP_COS_TILT, CP_DIR_RATE, CP_EREF,
                                CP_FIN_R, CP_FIN_S, CP_FIN_X, CP_ILIM, CP_KR, CP_KROLL, CP_KV,
                                CP_SMIN, CP_TAN_TRACK, CP_TMAX, CP_TMIN, CP_TRACK, CP_TVMIN, CP_WERR, DM_BLEND,
                                DM_DFB, DM_LIT, DM_MODE, DM_TI, DM_WREF, MEM_D, MEM_G, MEM_INIT, MEM_IY, MEM_IZ, MEM_PREV,
                                MODE_PLAN, MODE_THRUST, NCMD, NCP, NDM, NMEM, NRF, NTL, S_M, S_Q, S_R, S_T, S_V,
                                S_VALID, S_W, T_ALLOC, T_D, T_EFIN, T_EY, T_EZ, T_FLAGS, T_IY, T_IZ, T_KP, T_MA,
                                T_MACH, T_MC, T_PRIM, T_PS, T_PSR, T_Q, T_TCMD, T_TH, T_THR, T_TILT, T_TREF,
                                T_TVAC, TEL_NAMES)
from gnc.control.params import Control, GainTable
from gnc.control.reference import PlanTable, blended_direction, ref_sample
from gnc.control.terminal import (PHASE_BURN, PHASE_COAST, divert_time, off_pad_site, required_deceleration,
                                  terminal_demand, terminal_params)
from gnc.frames import dcm_IB_elements
from gnc.interfaces import SensorData
from gnc.models.atmosphere import atmosphere_state
from gnc.models.dynamics import P_AE, P_ATM, P_HSCALE, P_P0, P_RHO0, pack_params

__all__ = ["Controller", "control_law", "plan_demand", "hold_demand", "gain_lookup",
           "NDM", "DM_TI", "DM_DFB", "DM_WREF", "DM_MODE", "DM_BLEND",
           "NTL", "TEL_NAMES", "NCMD", "S_T", "S_M", "S_R", "S_V", "S_Q", "S_W", "S_VALID"]


@njit(cache=True)
def control_law(sens, dm, p, cp, h_pts, G, mach_tab, cn_tab, lim, mem, dt, out, tel):
    """Stage B (module docstring).  ``out`` = ``[T_vac, gy, gz, d1..d4]`` (``CMD_*``); ``tel`` = telemetry
    (``TEL_NAMES``)."""
    h = sens[S_R]
    w = sens[S_W:S_W + 3]
    c = dcm_IB_elements(sens[S_Q:S_Q + 4])
    x_cg, JA, JN = mass_properties(sens[S_M], p)
    # ---- atmosphere, body velocity, fin effectiveness
    rho, _drho, P, _dP, a_snd = atmosphere_state(int(p[P_ATM]), h, p[P_RHO0], p[P_P0], p[P_HSCALE])
    v0, v1, v2 = sens[S_V], sens[S_V + 1], sens[S_V + 2]
    speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    Q = 0.5 * rho * speed * speed
    vbx = c[0] * v0 + c[3] * v1 + c[6] * v2
    vby = c[1] * v0 + c[4] * v1 + c[7] * v2
    vbz = c[2] * v0 + c[5] * v1 + c[8] * v2
    flow = -vbx / speed if speed > 1.0 else 0.0
    mach = speed / a_snd
    E, Er = al.fin_effectiveness(Q, mach, flow, cp[CP_FIN_X] - x_cg, cp[CP_FIN_R], cp[CP_FIN_S], mach_tab, cn_tab)
    # ---- thrust, authority, reference direction (tilt cone, prefilter at min(dir_rate, a_max / 2))
    Tn, T_net, engine_off = thrust_magnitude(dm, cp, P, p[P_AE])
    a_max = pitch_yaw_authority(x_cg, T_net, JN, E, lim)
    dx, dy, dz = blended_direction(dm[DM_MODE] == MODE_THRUST, dm[DM_TI], dm[DM_TI + 1], dm[DM_TI + 2], Tn,
                                   dm[DM_BLEND], dm[DM_DFB], dm[DM_DFB + 1], dm[DM_DFB + 2], 1.0, 0.0, 0.0)
    dx, dy, dz = tilt_cone(dx, dy, dz, cp[CP_COS_TILT])
    dx, dy, dz = prefilter_direction(dx, dy, dz, mem, min(cp[CP_DIR_RATE], 0.5 * a_max) * dt)
    e_pitch, e_yaw = attitude_error(c, dx, dy, dz)
    # ---- reference rate in body axes, rate errors (a reference rate's kick clipped, the body's rate damped in full)
    wr = dm[DM_WREF:DM_WREF + 3]
    rey = clipped_rate_error(c[1] * wr[0] + c[4] * wr[1] + c[7] * wr[2], w[1], cp[CP_WERR])
    rez = clipped_rate_error(c[2] * wr[0] + c[5] * wr[1] + c[8] * wr[2], w[2], cp[CP_WERR])
    # ---- PID (angular-acceleration form), roll damper, aero feedforward, allocation
    g = mem[MEM_G:MEM_G + 6]
    scheduled_gains(h, h_pts, G, a_max, cp, g)
    a_y = g[0] * e_pitch + g[1] * mem[MEM_IY] + g[2] * rey
    a_z = g[3] * e_yaw + g[4] * mem[MEM_IZ] + g[5] * rez
    Mc = tel[T_MC:T_MC + 3]
    Mc[0] = -cp[CP_KROLL] * JA * w[0]
    Mc[1] = JN * a_y
    Mc[2] = JN * a_z
    aero_moment_feedforward(Mc, dm, cp, p, x_cg, rho, speed, vby, vbz)
    alloc = tel[T_ALLOC:T_ALLOC + 6]
    ip = vbz / speed if flow > 0.5 else 0.0       # flow incidence of the pitch / yaw fin pairs (engine-first)
    iy = -vby / speed if flow > 0.5 else 0.0
    flags, prim = al.allocate(Mc, T_net, x_cg, E, Er, ip, iy, mem[MEM_PREV:MEM_PREV + 6], dt, lim, alloc,
                              tel[T_MA:T_MA + 3])
    update_integrators(mem, flags, e_pitch, e_yaw, a_y, a_z, dt, cp[CP_ILIM])
    for i in range(6):
        mem[MEM_PREV + i] = alloc[i]
    mem[MEM_INIT] = 1.0
    # ---- outputs
    out[CMD_TVAC] = 0.0 if engine_off else T_net + p[P_AE] * P
    for i in range(6):
        out[CMD_TVAC + 1 + i] = alloc[i]
    tel[T_TH] = math.atan2(-c[6], c[0])
    tel[T_PS] = math.asin(min(1.0, max(-1.0, c[3])))
    tel[T_THR] = math.atan2(-dz, dx)
    tel[T_PSR] = math.asin(min(1.0, max(-1.0, dy)))
    tel[T_EY] = e_pitch
    tel[T_EZ] = e_yaw
    tel[T_TREF] = Tn
    tel[T_TCMD] = T_net
    tel[T_TVAC] = out[CMD_TVAC]
    tel[T_FLAGS] = flags
    tel[T_PRIM] = prim
    tel[T_Q] = Q
    tel[T_MACH] = mach
    for j in range(3):
        tel[T_KP + j] = g[j]
    tel[T_IY] = mem[MEM_IY]
    tel[T_IZ] = mem[MEM_IZ]
    tel[T_D] = dx
    tel[T_D + 1] = dy
    tel[T_D + 2] = dz
    tel[T_EFIN] = E
    tel[T_TILT] = math.acos(min(1.0, max(-1.0, c[0])))


class Controller:
    """The on-board controller of one vehicle: parameters packed once, preallocated work arrays.

    ``tick_plan(sens, table)`` / ``tick_demand(sens)`` (after filling :attr:`demand`) run one control tick and
    return the preallocated actuator-demand vector ``[T_vac, gimbal_y, gimbal_z, fin1..fin4]``; :attr:`tel`
    holds the tick's telemetry (``TEL_NAMES``) and :attr:`ref` the sampled plan (``RF_*``).  ``sens`` is the
    flat :class:`gnc.interfaces.SensorData` array.  ``fins`` / ``tvc`` switch an actuator group on or off (the
    terminal phase flies TVC only).
    """

    def __init__(self, vehicle: Vehicle, env: Environment, control: Control, gains: GainTable, dt_s: float):
        if not (dt_s > 0 and math.isfinite(dt_s)):
            raise ValueError(f"control period must be a positive number of seconds, got {dt_s!r}")
        self.vehicle, self.env, self.control, self.gains = vehicle, env, control, gains
        self.dt_s = float(dt_s)
        self.p = pack_params(vehicle, env)
        c = control
        cp = np.zeros(NCP)
        cp[CP_KR], cp[CP_KV], cp[CP_AMAX] = c.tracking.k_r_per_s2, c.tracking.k_v_per_s, c.tracking.accel_max_m_s2
        cp[CP_TRACK] = 1.0 if c.tracking.enabled else 0.0
        cp[CP_ILIM] = c.pid.integrator_limit_rad_s
        cp[CP_AERO_FF] = 1.0 if c.pid.aero_feedforward else 0.0
        cp[CP_KROLL] = c.pid.roll_damper_per_s
        cp[CP_WERR] = c.pid.rate_error_limit_rad_s
        cp[CP_COS_TILT] = math.cos(math.radians(c.pid.tilt_max_deg))
        cp[CP_TMIN] = vehicle.engine.thrust_min_n
        cp[CP_TMAX] = vehicle.engine.thrust_max_n
        cp[CP_TVMIN] = vehicle.engine.thrust_vac_min_n
        cp[CP_FIN_X], cp[CP_FIN_R], cp[CP_FIN_S] = c.fins.station_m, c.fins.radial_arm_m, c.fins.area_m2
        cp[CP_CAX] = vehicle.aero.c_ax
        cp[CP_TAN_TRACK] = math.tan(math.radians(c.tracking.max_angle_deg))
        cp[CP_DIR_RATE] = math.radians(c.pid.reference_rate_max_deg_s)
        cp[CP_EREF] = c.design.authority_error_rad
        cp[CP_SMIN] = c.pid.bandwidth_scale_min
        self.cp = cp
        self.h_pts, self.G = gains.as_arrays()
        self.mach_tab = np.asarray(c.fins.mach, dtype=float)
        self.cn_tab = np.asarray(c.fins.cn_alpha_per_rad, dtype=float)
        a = c.allocation
        lim = np.zeros(al.NAL)
        lim[al.AL_GLIM] = math.radians(a.gimbal_limit_deg)
        lim[al.AL_GRATE] = math.radians(a.gimbal_rate_limit_deg_s)
        lim[al.AL_FLIM] = math.radians(a.fin_limit_deg)
        lim[al.AL_FRATE] = math.radians(a.fin_rate_limit_deg_s)
        lim[al.AL_ROLL_SHARE] = math.radians(a.roll_fin_share_deg)
        lim[al.AL_THRESHOLD] = a.tvc_thrust_threshold_n
        lim[al.AL_TOL] = a.moment_tolerance
        lim[al.AL_TVC_ON] = 1.0
        lim[al.AL_FINS_ON] = 1.0
        lim[al.AL_STALL] = c.fins.stall_incidence_rad
        self.lim = lim
        self.mode = MODE_THRUST if c.reference.attitude == "thrust" else MODE_PLAN
        self.blend_n = c.reference.thrust_blend_n
        self.mem = np.zeros(NMEM)
        self.ref = np.zeros(NRF)
        self.demand = np.zeros(NDM)
        self.out = np.zeros(NCMD)
        self.tel = np.zeros(NTL)
        self.tp = terminal_params(c.terminal, vehicle, env)
        self.terminal_phase, self.t_go_s, self.terminal_ignited, self.hover_s = -1, 0.0, False, 0.0
        # the terminal phase flies the state relative to its landing site (the pad, or an off-pad site)
        self._site_sens = np.zeros(SensorData.SIZE)
        self.site_yz_m = np.zeros(2)
        self.off_pad, self.off_pad_reason, self._unreach_s = False, "", 0.0
        # the engine: lit or off each tick (the flight software's own count of ignitions)
        eng = vehicle.engine
        self.ignition = IgnitionManager(c.engine, floor_flow_kg_s=eng.thrust_vac_min_n / (eng.isp_s * env.g0_m_s2))
        self._atm = (int(self.p[P_ATM]), float(self.p[P_RHO0]), float(self.p[P_P0]), float(self.p[P_HSCALE]))
        self._coast_ahead_s, self._may_shut_down = 0.0, False

    # actuator groups
    @property
    def fins(self) -> bool:
        return self.lim[al.AL_FINS_ON] > 0.5

    @fins.setter
    def fins(self, on: bool) -> None:
        self.lim[al.AL_FINS_ON] = 1.0 if on else 0.0

    @property
    def tvc(self) -> bool:
        return self.lim[al.AL_TVC_ON] > 0.5

    @tvc.setter
    def tvc(self, on: bool) -> None:
        self.lim[al.AL_TVC_ON] = 1.0 if on else 0.0

    def reset(self) -> None:
        """Zero the integrators, the remembered actuator positions and the terminal-phase state."""
        self.mem[:] = 0.0
        self.terminal_phase, self.t_go_s, self.terminal_ignited, self.hover_s = -1, 0.0, False, 0.0
        self.site_yz_m[:] = 0.0
        self.off_pad, self.off_pad_reason, self._unreach_s = False, "", 0.0
        self.fins = True
        self.tvc = True

    def warm_up(self) -> None:
        """Run every kernel once on a dummy state (JIT load / compile off the flight loop), then reset."""
        s = np.zeros(SensorData.SIZE)
        s[S_M] = self.vehicle.mass.wet_mass_kg
        s[S_R] = 1000.0
        s[S_V] = -100.0
        s[S_Q + 3] = 1.0
        s[S_VALID] = 1.0
        self.tick_plan(s, PlanTable(2))
        self.tick_terminal(s)
        self.tick_hold(s, 1.0e5)
        self.tick_vector(s, np.array([1.0e5, 0.0, 0.0]))
        self.terminal_entry(s)
        self.reset()
        self.ignition.reset()

    def seed_prefilter(self, sens: np.ndarray) -> None:
        """Start the reference prefilter at the body axis of ``sens``'s attitude: a plan whose thrust direction
        is far from the attitude (a 3-DoF fallback plan at the start: 30-50 deg off) is then turned into at the
        prefilter's rate, not stepped into (the step lost control within 0.6 s in 6 of 12 envelope runs)."""
        c = dcm_IB_elements(sens[S_Q:S_Q + 4])
        self.mem[MEM_D], self.mem[MEM_D + 1], self.mem[MEM_D + 2] = c[0], c[3], c[6]
        self.mem[MEM_INIT] = 1.0

    def reset_integrators(self) -> None:
        self.mem[MEM_IY] = 0.0
        self.mem[MEM_IZ] = 0.0

    def set_actuator_state(self, gimbal_y: float, gimbal_z: float, fins) -> None:
        """Seed the rate-limit windows with the actuators' current positions."""
        self.mem[MEM_PREV] = gimbal_y
        self.mem[MEM_PREV + 1] = gimbal_z
        self.mem[MEM_PREV + 2:MEM_PREV + 6] = fins

    def tick_plan(self, sens: np.ndarray, table: PlanTable) -> np.ndarray:
        """One tick following the stored plan at the sensor time ``sens[0]``."""
        ref_sample(sens[S_T], table.t_s, table.X, table.U, table.n, self.blend_n, self.mode, self.ref)
        plan_demand(sens, self.ref, self.cp, self.mode, self.blend_n, self.demand)
        # the plan's coast ahead: a shutdown only for a coast the engine can fly (gnc.control.engine_switch)
        self._coast_ahead_s = planned_coast_s(sens[S_T], table.t_s, table.X, table.U, table.n,
                                              self.control.engine.on_fraction, self.cp[CP_TVMIN], self.p[P_AE],
                                              *self._atm)
        self._may_shut_down = True
        out = self.tick_demand(sens)
        self._coast_ahead_s, self._may_shut_down = 0.0, False
        return out

    def tick_terminal(self, sens: np.ndarray) -> np.ndarray:
        """One tick of the terminal phase (:mod:`gnc.control.terminal`): coast (fins on), then the burn and
        the final descent with the fins per ``terminal.fins_enabled`` (paper: TVC only)."""
        hover_ok = self.hover_s < self.control.terminal.hover_max_s
        rel = self._site_sens
        rel[:] = sens
        rel[S_R + 1] -= self.site_yz_m[0]
        rel[S_R + 2] -= self.site_yz_m[1]
        phase, self.t_go_s, self.terminal_ignited, hovering = terminal_demand(rel, self.tp, self.terminal_ignited,
                                                                              hover_ok, self.demand)
        if hovering:
            self.hover_s += self.dt_s
        if phase == PHASE_BURN and not self.off_pad:
            self._check_pad_reach(rel)
        self.terminal_phase = phase
        self.fins = True if phase == PHASE_COAST else self.control.terminal.fins_enabled
        return self.tick_demand(sens)

    def tick_vector(self, sens: np.ndarray, T_I) -> np.ndarray:
        """One tick pointing ``x_B`` along the net-thrust vector ``T_I`` (N, inertial): the safe-mode law."""
        vector_demand(T_I[0], T_I[1], T_I[2], self.demand)
        return self.tick_demand(sens)

    def _check_pad_reach(self, rel: np.ndarray) -> None:
        """Off-pad landing (:mod:`gnc.control.terminal`): while the burn has at least ``t_go_min_s`` to go, if
        the fastest divert (:func:`divert_time`) cannot stop within ``off_pad_miss_m`` of the pad before
        touchdown for ``off_pad_confirm_s``, retarget the reachable point ahead and record why."""
        t = self.control.terminal
        if t.off_pad_miss_m <= 0.0 or self.t_go_s < t.t_go_min_s:
            self._unreach_s = 0.0
            return
        a = t.lateral_accel_max_m_s2
        ry, rz, vy, vz = rel[S_R + 1], rel[S_R + 2], rel[S_V + 1], rel[S_V + 2]
        need = divert_time(ry, rz, vy, vz, a, t.off_pad_miss_m)
        self._unreach_s = self._unreach_s + self.dt_s if need > self.t_go_s else 0.0
        if self._unreach_s + 1e-9 < t.off_pad_confirm_s:
            return
        sy, sz = off_pad_site(ry, rz, vy, vz, a)
        self.site_yz_m[0] += sy
        self.site_yz_m[1] += sz
        self.off_pad = True
        self.off_pad_reason = (
            f"pad out of reach: {math.hypot(ry, rz):.0f} m off at {rel[S_R]:.0f} m altitude, the divert needs "
            f"{need:.1f} s of the {self.t_go_s:.1f} s left; off-pad landing "
            f"{math.hypot(self.site_yz_m[0], self.site_yz_m[1]):.0f} m from the pad")

    def terminal_entry(self, sens: np.ndarray) -> bool:
        """Whether the terminal phase should start now: below ``altitude_m`` once within ``lateral_max_m`` of
        the pad *and* from a state it can land from (:meth:`terminal_landable`) -- else the plan flies lower --,
        at the latest at ``altitude_min_m``."""
        t = self.control.terminal
        h = sens[S_R]
        if not t.enabled or h > t.altitude_m:
            return False
        if h <= t.altitude_min_m:
            return True
        return math.hypot(sens[S_R + 1], sens[S_R + 2]) <= t.lateral_max_m and self.terminal_landable(sens)

    def terminal_landable(self, sens: np.ndarray) -> bool:
        """Whether the terminal phase can land from this state: its burn stops the fall within its share of the
        thrust (``m a_req <= thrust_fraction T_max``, :func:`required_deceleration`: speed and altitude) and the
        fastest divert (:func:`divert_time`: lateral offset and speed) comes to rest within ``off_pad_miss_m``
        of the pad in the burn's time to go (tests/unit/gnc/control/test_control_terminal.py)."""
        t = self.control.terminal
        h, vx = sens[S_R], sens[S_V]
        if sens[S_M] * required_deceleration(h, vx, self.tp) > t.thrust_fraction * self.vehicle.engine.thrust_max_n:
            return False
        hp, V = h - t.final_altitude_m, -vx
        t_go = 2.0 * hp / (V + t.touchdown_speed_m_s) if hp > 0.0 and V + t.touchdown_speed_m_s > 1e-6 else 0.0
        need = divert_time(sens[S_R + 1], sens[S_R + 2], sens[S_V + 1], sens[S_V + 2], t.lateral_accel_max_m_s2,
                           t.off_pad_miss_m)
        return need <= t_go

    def tick_hold(self, sens: np.ndarray, T_net: float) -> np.ndarray:
        """One tick holding the body vertical with net thrust ``T_net`` (entry / safe modes)."""
        hold_demand(T_net, self.demand)
        return self.tick_demand(sens)

    def tick_demand(self, sens: np.ndarray) -> np.ndarray:
        """One tick for the demand already written into :attr:`demand`: the engine switch's decision
        (``DM_LIT``), then stage B."""
        d = self.demand
        Tn = math.sqrt(d[DM_TI] * d[DM_TI] + d[DM_TI + 1] * d[DM_TI + 1] + d[DM_TI + 2] * d[DM_TI + 2])
        floor = floor_net_n(sens[S_R], self.cp[CP_TVMIN], self.p[P_AE], *self._atm)
        d[DM_LIT] = 1.0 if self.ignition.decide(sens[S_T], Tn, floor, self._coast_ahead_s, self._may_shut_down) \
            else 0.0
        control_law(sens, self.demand, self.p, self.cp, self.h_pts, self.G, self.mach_tab, self.cn_tab, self.lim,
                    self.mem, self.dt_s, self.out, self.tel)
        return self.out

    def telemetry(self) -> dict:
        return {n: float(v) for n, v in zip(TEL_NAMES, self.tel)}
