"""The flight software: one scheduler, the control / guidance / telemetry tasks, the plan store, the modes.

``FlightSoftware.step(sensor) -> ActuatorCommand`` is called once per base tick by whoever owns the transport
(the SIL loop in ``ground_sim.sil``, later the HIL node).  Inside one tick, in this order:

1. **control** (every tick, foreground): sensor intake and checks (shape, NaN, quaternion, mass, ``valid``
   flag, age), plan-store poll (a pending plan whose latency has passed becomes active), mode update, then the
   mode's command law (:mod:`gnc.control`), always producing a finite :class:`gnc.interfaces.ActuatorCommand`;
2. **guidance** (0.1 Hz, background): a re-plan request from the state of this tick (:mod:`.guidance_task`) --
   or, if this tick's sample was lost, from the last good one (the plan then starts at its time tag), unless
   that is older than the stale limit (the cycle is skipped);
3. **telemetry** (10 Hz, foreground): one record (:mod:`.telemetry`);
4. after the tasks, a due 3-DoF LCvx plan (:mod:`.fallback`), off the control task like a guidance solve.

Defined responses to bad input (each counted in :attr:`faults`): invalid / NaN / stale sensor sample -> the last
command is held (integrators frozen); more than ``stale_limit_ticks`` in a row -> SAFE.  Guidance failure,
exception or rejected plan -> previous plan kept (plan store) while it is flown, else the 3-DoF LCvx fallback
plan from the state of the rejected request, re-planned at the guidance rate until a 6-DoF plan is accepted
(:class:`flight_sw.fallback.FallbackPlans`).  No 6-DoF plan at all -> the fallback plan from the start.  SAFE
-> the minimum-landing-error LCvx plan, then the terminal phase at its landing point.  The engine's ignitions
and the start confirmation: :class:`gnc.control.engine_switch.IgnitionManager` (in the controller).  A
non-finite control output (cannot happen by construction, but checked) -> last command held.  Control overrun
(wall-clock budget) -> counted fault.  No exception escapes :meth:`step`.
"""
from __future__ import annotations

import math
import time
from collections import Counter
from typing import Callable

import numpy as np

from flight_sw import telemetry as tm
from flight_sw.engine_plan import EngineAwareGuidance
from flight_sw.fallback import FallbackPlans
from flight_sw.terminal_plan import TerminalPlans
from flight_sw.guidance_task import GuidanceWorker
from flight_sw.modes import Mode, ModeManager
from flight_sw.params import FswParams, load_fsw
from flight_sw.plan_store import PlanStore
from flight_sw.scheduler import Scheduler
from gnc.config import load_environment, load_vehicle
from gnc.control.controller import Controller
from gnc.control.layout import (CMD_ACT, CMD_FIN, CMD_GY, CMD_GZ, CMD_TVAC, NCMD, RF_R, RF_V, S_M, S_Q, S_R, S_T,
                                S_V, S_VALID, S_X, S_X_END, T_ANG, T_FLAGS, T_MACH, T_PRIM, T_Q, T_TCMD, T_TREF)
from gnc.control.params import load_control, load_gains
from gnc.interfaces import ActuatorCommand, SensorData

__all__ = ["FlightSoftware"]


class FlightSoftware:
    """All flight-software objects of one vehicle (module docstring)."""

    def __init__(self, params: FswParams | None = None, control=None, gains=None, vehicle=None, env=None,
                 solver=None, clock: Callable[[], float] = time.perf_counter, fallback_solver=None,
                 guidance_factory: Callable | None = None):
        self.params = params or load_fsw()
        self.control = control or load_control()
        self.gains = gains or load_gains(control=self.control)
        self.vehicle = vehicle or load_vehicle()
        self.env = env or load_environment()
        p = self.params
        g = p.guidance
        self._guidance_factory = guidance_factory or self._same_problem_guidance
        if solver is None:
            solver = self._guidance_factory(g.case, g.nodes)
        self.solver = solver = self._engine_aware(solver)
        self.problem = solver.problem
        sp = p.scheduler
        self.tick_s = sp.tick_s
        self.clock = clock
        self.controller = Controller(self.vehicle, self.env, self.control, self.gains, self.tick_s)
        self.controller.warm_up()
        self.store = PlanStore(self.problem, p.acceptance, capacity=max(64, self.problem.K))
        self.worker = GuidanceWorker(solver, g, sp.guidance_budget_s, self.store, clock)
        self.fallback = FallbackPlans(self.problem, max(64, self.problem.K), clock, p.modes.plan_grace_s,
                                      terminal=self.control.terminal)
        self.events: list[dict] = []
        self.terminal_plans = TerminalPlans(self.problem, max(64, self.problem.K), self.control.terminal, clock,
                                            events=self.events)
        self._fallback_solver = fallback_solver     # built on first need (initial plan rejected) if None
        self.fallback_requests = 0
        self.guidance_from_last_good = 0              # requests made from the last good sample (this one lost)
        self.modes = ModeManager(self.control.terminal)
        self.telemetry = tm.Telemetry(p.telemetry.capacity)
        self.scheduler = Scheduler(sp.base_rate_hz, clock)
        gdiv = sp.divisor("guidance")
        self.scheduler.add("control", sp.divisor("control"), self._control_task, sp.control_budget_s)
        self.scheduler.add("guidance", gdiv, self._guidance_task, sp.guidance_budget_s, offset=gdiv, background=True)
        self.scheduler.add("telemetry", sp.divisor("telemetry"), self._telemetry_task, sp.telemetry_budget_s)
        # sensor intake
        self._sens = np.zeros(SensorData.SIZE)
        self._good = np.zeros(SensorData.SIZE)
        self._sens_finite = np.zeros(SensorData.SIZE, dtype=bool)    # np.isfinite outputs: no allocation per tick
        self._cmd_finite = np.zeros(NCMD, dtype=bool)
        self._have_good = False
        self._bad_run = 0
        self._at_rest_s = 0.0
        self.faults: Counter = Counter()
        # command state
        self._cmd = np.zeros(NCMD)
        self._cmd_obj = ActuatorCommand(0.0, 0.0)
        self._sat_accum = 0
        self._safe_a = np.zeros(3)
        self._input = None
        self.started = False

    # ------------------------------------------------------------------ public
    @property
    def t_s(self) -> float:
        return self.scheduler.t_s

    @property
    def mode(self) -> Mode:
        return self.modes.mode

    def start(self, sensor) -> None:
        """Initial (cold) plan from the first measurement, released after ``initial_latency_s`` (paper: the
        first guidance solution is there when the burn starts)."""
        self.started = True
        if not self._intake(sensor, self.t_s):
            self.faults["start-without-valid-sensor"] += 1
            return
        g = self.params.guidance
        info = self._plan_request(self.worker, self.t_s, self._good[S_X:S_X_END], g.initial_latency_s,
                                  g.initial_budget_s)
        self.note_guidance(info)
        if info is not None and not info.accepted and g.fallback_case:
            fb = self._fallback_request(self._good[S_X:S_X_END])
            if fb is not None:
                if not fb.accepted:
                    fb.reason = f"{info.reason}; fallback {g.fallback_case}: {fb.reason}"
                info = fb
        self.store.poll(self.t_s)
        if info is not None and not info.accepted:
            # no 6-DoF plan before the burn: the 3-DoF fallback plan, or without one the safe landing
            lc = self.fallback.planner
            if lc.plan(self.t_s, self._good[S_X:S_X_END], "fuel"):
                self.controller.seed_prefilter(self._good)      # turn into the 3-DoF plan's thrust direction
                self.events.append({"t_s": self.t_s, "event": "fallback-lcvx", "message": info.reason})
            else:
                self.modes.to(self.t_s, Mode.SAFE, f"initial plan rejected ({info.reason}); no fallback plan "
                                                   f"({lc.last_message})")

    def _fallback_request(self, x_now):
        """The initial request solved again by the backup case (``guidance.fallback_case``), off the flight
        loop like the first one; its plan goes through the same acceptance checks."""
        g = self.params.guidance
        self.fallback_requests += 1
        try:
            if self._fallback_solver is None:
                self._fallback_solver = self._engine_aware(self._guidance_factory(g.fallback_case, self.problem.K))
            worker = GuidanceWorker(self._fallback_solver, g, self.params.scheduler.guidance_budget_s, self.store,
                                    self.clock)
            info = self._plan_request(worker, self.t_s, x_now, g.initial_latency_s, g.initial_budget_s)
        except Exception as exc:              # noqa: BLE001 -- no exception escapes the flight software
            self.faults[f"fallback-error: {type(exc).__name__}"] += 1
            return None
        if info is not None:
            self.events.append({"t_s": info.request_t_s, "event": "fallback-guidance", "case": g.fallback_case})
            self.note_guidance(info)
        return info

    def _engine_aware(self, solver):
        """``solver`` inside the engine's mode sequence (:mod:`flight_sw.engine_plan`), if configured."""
        if self.params.guidance.engine_aware and not isinstance(solver, EngineAwareGuidance):
            return EngineAwareGuidance(solver)
        return solver

    def _plan_request(self, worker, t_s: float, x_now, latency_s: float | None = None, budget_s=None):
        """``worker.request`` with the engine's state at ``t_s`` for an engine-aware solver (released
        ``latency_s`` later: default the worst case, or the budget with measured latencies), its choice logged."""
        solver, g = worker.solver, self.params.guidance
        aware = isinstance(solver, EngineAwareGuidance)
        if aware:
            lat = latency_s if latency_s is not None else (
                g.worst_case_latency_s if g.latency == "worst_case" else self.params.scheduler.guidance_budget_s)
            solver.engine = self.controller.ignition.state(t_s, lat)
        info = worker.request(t_s, x_now, latency_s=latency_s, budget_s=budget_s)
        if aware and solver.last_choice:
            self.events.append({"t_s": t_s, "event": "engine-plan", **solver.last_choice})
            solver.last_choice = {}
        return info

    def _same_problem_guidance(self, case: str, nodes: int):
        """A solver for ``case`` on this flight's vehicle, environment and scenario (when no factory is given;
        without a solver yet: the shipped files)."""
        from flight_sw.assembly import build_guidance
        g = self.params.guidance
        pr = getattr(self, "problem", None)
        if pr is None:
            return build_guidance(case, nodes, g.aero_aware, throttle_floor=g.throttle_floor,
                                  aoa_continuation=g.aoa_continuation)[1]
        return build_guidance(case, nodes, g.aero_aware, pr.scenario, pr.vehicle, pr.env, pr.settings.throttle_floor,
                              g.aoa_continuation)[1]

    def step(self, sensor) -> ActuatorCommand:
        """One base tick: run the due tasks on ``sensor``; return the actuator command of this tick.

        Parameters
        ----------
        sensor : gnc.interfaces.SensorData or numpy.ndarray
            The sample of this tick (an array in the ``SensorData`` layout is accepted; invalid, NaN or stale
            samples get the defined responses of the module docstring).

        Returns
        -------
        gnc.interfaces.ActuatorCommand
            Always finite; no exception escapes.
        """
        if not self.started:
            try:
                self.start(sensor)
            except Exception as exc:          # noqa: BLE001
                self.faults[f"start-error: {type(exc).__name__}"] += 1
        self._input = sensor
        self.scheduler.tick()
        task = self.scheduler.tasks[0]
        if task.last_s > task.budget_s:
            self.faults["control-overrun"] += 1
        if self.terminal_plans.due and self._have_good and self._bad_run == 0:
            self.events.extend(filter(None, [self.terminal_plans.run_due(self._good)]))   # off the control task
        if self.fallback.due and self._have_good and self._bad_run == 0:
            try:                              # off the control task, like a guidance solve
                ev = self.fallback.run_due(self._good, self.controller.ref)
            except Exception as exc:          # noqa: BLE001 -- no exception escapes the flight software
                self.faults[f"fallback-error: {type(exc).__name__}"] += 1
                ev = None
            if ev is not None:
                self.events.append(ev)
        return self._cmd_obj

    # ------------------------------------------------------------------ sensor intake
    def _intake(self, sensor, t_now: float) -> bool:
        """Copy and check one sample; True if it is usable (then also kept as the last good one)."""
        buf = self._sens
        try:
            if isinstance(sensor, SensorData):
                sensor.to_array(buf)
            else:
                a = np.asarray(sensor, dtype=float).reshape(-1)
                if a.size != SensorData.SIZE:
                    self.faults["sensor-shape"] += 1
                    return False
                buf[:] = a
        except Exception:                     # noqa: BLE001
            self.faults["sensor-unreadable"] += 1
            return False
        if not np.isfinite(buf, out=self._sens_finite).all():
            self.faults["sensor-nan"] += 1
            return False
        if buf[S_VALID] < 0.5:
            self.faults["sensor-stale-flag"] += 1
            return False
        if abs(math.sqrt(buf[S_Q] ** 2 + buf[S_Q + 1] ** 2 + buf[S_Q + 2] ** 2 + buf[S_Q + 3] ** 2) - 1.0) > 1e-3:
            self.faults["sensor-quaternion"] += 1
            return False
        if buf[S_M] <= 0.0:
            self.faults["sensor-mass"] += 1
            return False
        if t_now - buf[S_T] > self.params.sensors.max_age_s or (self._have_good and buf[S_T] < self._good[S_T]):
            self.faults["sensor-old"] += 1
            return False
        self._good[:] = buf
        self._have_good = True
        return True

    # ------------------------------------------------------------------ tasks
    def _control_task(self, tick: int) -> None:
        t = self.scheduler.time_of(tick)
        ok = self._intake(self._input, t)
        self._bad_run = 0 if ok else self._bad_run + 1
        fb = self.fallback
        if self.store.poll(t):
            fb.note_activated()
            self.events.append({"t_s": t, "event": "plan-activated", "request_t_s": self.store.active_info.request_t_s})
        ctl = self.controller
        s = self._good
        sensors_ok = self._bad_run <= self.params.sensors.stale_limit_ticks and self._have_good
        h = s[S_R]
        table = fb.in_force(t, self.store)
        had_plan = self.store.has_plan or fb.planner.has_plan
        before = self.modes.mode
        mode = self.modes.update(
            t, altitude_m=h, sensors_ok=sensors_ok, has_plan=had_plan, plan_lost=had_plan and table is None,
            ignite=ok and ctl.terminal_entry(s),
            touchdown=self._landed(ok, s),
            entry_timed_out=t >= self.params.guidance.entry_timeout_s)
        if mode == Mode.SAFE and before != Mode.SAFE and not ctl.off_pad:
            fb.request_safe()                # safe mode's defined landing, planned just after this tick
        if ok:
            ctl.ignition.confirm(t, s[S_M])  # a failed start is seen in the measured mass
        cmd = self._cmd
        if not ok:
            if mode == Mode.SAFE or not self._have_good:
                cmd[CMD_ACT:] = 0.0         # no usable data: centre the actuators, keep the thrust
            # else: hold the last command (integrators frozen)
        else:
            if mode == Mode.POWERED_DESCENT:
                ctl.fins = True
                out = ctl.tick_plan(s, table)
            elif mode == Mode.TERMINAL or (mode == Mode.SAFE and ctl.off_pad):
                out = self.terminal_plans.tick(t, s, ctl)
                if mode == Mode.TERMINAL and ctl.off_pad:      # the defined response to a pad out of reach
                    self.modes.to(t, Mode.SAFE, ctl.off_pad_reason)
            elif mode == Mode.TOUCHDOWN:
                out = None
                cmd[:] = 0.0
                ctl.ignition.note_off(t)
            elif mode == Mode.SAFE:          # the LCvx landing plan, then the terminal phase
                out = fb.safe_tick(t, s, ctl)
            else:                            # ENTRY (waiting for a plan): slow down towards a safe descent
                ctl.fins = True
                out = ctl.tick_vector(s, self._safe_thrust(s))
            if out is not None:
                if (np.isfinite(out, out=self._cmd_finite).all() if out.shape == self._cmd_finite.shape
                        else np.all(np.isfinite(out))):
                    cmd[:] = out
                    self._sat_accum |= int(ctl.tel[T_FLAGS])
                else:
                    self.faults["control-nonfinite"] += 1
        self._cmd_obj = ActuatorCommand(t, max(0.0, cmd[CMD_TVAC]), cmd[CMD_GY], cmd[CMD_GZ],
                                        (cmd[CMD_FIN], cmd[CMD_FIN + 1], cmd[CMD_FIN + 2], cmd[CMD_FIN + 3]))

    def _landed(self, ok: bool, s) -> bool:
        """Landed: at rest (``|v| <= landed_speed_m_s``) with the navigated altitude at most
        ``touchdown_altitude_m``, for ``landed_confirm_s`` in a row.  Descending onto the pad is never "at
        rest", so a biased altitude cannot cut the engine in the air."""
        mp = self.params.modes
        if ok and s[S_R] <= mp.touchdown_altitude_m and (
                s[S_V] * s[S_V] + s[S_V + 1] * s[S_V + 1] + s[S_V + 2] * s[S_V + 2]) <= mp.landed_speed_m_s ** 2:
            self._at_rest_s += self.tick_s
        else:
            self._at_rest_s = 0.0
        return self._at_rest_s >= mp.landed_confirm_s - 1e-9

    def _safe_thrust(self, s) -> np.ndarray:
        """Safe-mode law: ``T_I = m (g e1 + k (v_safe - v))`` with ``v_safe = [-v_descent, 0, 0]``, capped at
        ``T_max``: retro-thrust that aligns the body with the flow and slows to a vertical safe descent."""
        mp = self.params.modes
        a = self._safe_a
        a[:] = -mp.safe_speed_gain_per_s * s[S_V:S_V + 3]
        a[0] += self.env.g0_m_s2 - mp.safe_speed_gain_per_s * mp.safe_descent_speed_m_s
        if a[0] < 0.0:
            a[0] = 0.0
        n = float(np.linalg.norm(a)) * s[S_M]
        tmax = self.vehicle.engine.thrust_max_n
        a *= s[S_M] * (min(1.0, tmax / n) if n > 0 else 1.0)
        return a

    def _guidance_task(self, tick: int) -> None:
        if self.modes.mode == Mode.SAFE and self._have_good and not (self.controller.off_pad or
                                                                    self.fallback.handed_over):
            self.fallback.request_safe()     # the safe landing re-planned at the guidance rate
            return
        if self.modes.mode not in (Mode.ENTRY, Mode.POWERED_DESCENT) or not self._have_good:
            return
        t = self.scheduler.time_of(tick)
        if self._bad_run > 0:
            # this tick's sample is unusable: plan from the last good one (the plan starts at its time tag) if
            # it is still within the stale limit, else skip this cycle
            if self._bad_run > self.params.sensors.stale_limit_ticks:
                self.worker.skipped["sensor"] += 1
                return
            t = float(self._good[S_T])
            self.guidance_from_last_good += 1
        info = self._plan_request(self.worker, t, self._good[S_X:S_X_END])
        self.note_guidance(info)

    def note_guidance(self, info) -> None:
        """Record a guidance result (:class:`flight_sw.guidance_task.PlanInfo`, or None) in :attr:`events`:
        the hook an asynchronous worker calls when its result comes back."""
        if info is None:
            return
        self.events.append({"t_s": info.request_t_s, "event": "plan-accepted" if info.accepted else "plan-rejected",
                            "reason": info.reason, "status": info.status, "latency_s": info.latency_s})
        if not info.accepted and self.modes.mode in (Mode.ENTRY, Mode.POWERED_DESCENT):
            self.fallback.note_rejected()    # the 3-DoF plan from this state, if the kept plan is not flown

    def _telemetry_task(self, tick: int) -> None:
        t = self.scheduler.time_of(tick)
        row = self.telemetry.row
        I = tm.INDEX
        s = self._good
        ctl = self.controller
        tel = ctl.tel
        row[I["t_s"]] = t
        row[I["mode"]] = float(self.modes.mode)
        row[I["m_kg"]:I["omega_z_rad_s"] + 1] = s[S_X:S_X_END]
        if self.modes.mode == Mode.POWERED_DESCENT:
            row[I["ref_r_x_m"]:I["ref_r_x_m"] + 3] = ctl.ref[RF_R:RF_R + 3]
            row[I["ref_v_x_m_s"]:I["ref_v_x_m_s"] + 3] = ctl.ref[RF_V:RF_V + 3]
        else:
            row[I["ref_r_x_m"]:I["ref_v_z_m_s"] + 1] = np.nan
        row[I["theta_rad"]:I["err_yaw_rad"] + 1] = tel[T_ANG:T_ANG + 6]
        row[I["thrust_ref_net_n"]] = tel[T_TREF]
        row[I["thrust_cmd_net_n"]] = tel[T_TCMD]
        row[I["thrust_cmd_vac_n"]] = self._cmd[CMD_TVAC]
        row[I["gimbal_y_rad"]:I["fin4_rad"] + 1] = self._cmd[CMD_ACT:NCMD]
        row[I["sat_flags"]] = self._sat_accum
        self._sat_accum = 0
        row[I["tvc_primary"]] = tel[T_PRIM]
        row[I["q_pa"]] = tel[T_Q]
        row[I["mach"]] = tel[T_MACH]
        row[I["t_go_s"]] = ctl.t_go_s if self.modes.mode == Mode.TERMINAL else np.nan
        li = self.worker.last_info
        row[I["guidance_status"]] = tm.GUID_NONE if li is None else (tm.GUID_ACCEPTED if li.accepted else tm.GUID_REJECTED)
        row[I["guidance_latency_s"]] = self.worker.last_latency_s
        row[I["guidance_updates"]] = self.store.activated
        row[I["guidance_rejected"]] = self.store.rejected
        if self.store.has_plan:
            row[I["plan_t0_s"]] = self.store.active.t0_s
            row[I["plan_tof_s"]] = self.store.active.t_end_s - self.store.active.t0_s
            row[I["plan_final_mass_kg"]] = self.store.active.final_mass_kg
        row[I["cycle_slips"]] = self.scheduler.cycle_slips
        row[I["max_cycle_s"]] = self.scheduler.max_cycle_s
        row[I["control_overruns"]] = self.scheduler.tasks[0].overruns
        row[I["sensor_faults"]] = sum(v for k, v in self.faults.items() if k.startswith("sensor"))
        self.telemetry.record()

    # ------------------------------------------------------------------ summary
    def summary(self) -> dict:
        sch = self.scheduler
        return {
            "mode": self.modes.mode.label,
            "safe_reason": self.modes.safe_reason,        # "" unless safe mode was entered
            "transitions": self.modes.log(),
            "guidance_requests": self.worker.requests,
            "guidance_fallback_requests": self.fallback_requests,
            "lcvx": self.fallback.summary(),
            "engine": self.controller.ignition.summary(),
            "guidance_from_last_good_sample": self.guidance_from_last_good,
            "guidance_updates": self.store.activated,
            "guidance_accepted": self.store.accepted,
            "guidance_rejected": self.store.rejected,
            "rejections": dict(self.store.rejections),
            "guidance_skipped": dict(self.worker.skipped),
            "guidance_max_latency_s": self.worker.max_latency_s,
            "cycle_slips": sch.cycle_slips,
            "max_cycle_s": sch.max_cycle_s,
            "control_overruns": sch.tasks[0].overruns,
            "task_errors": {t.name: t.errors for t in sch.tasks if t.errors},
            "faults": dict(self.faults),
            "predicted_final_mass_kg": self.store.predicted_final_mass_kg(),
            "telemetry_records": self.telemetry.n,
            "telemetry_dropped": self.telemetry.dropped,
            "scheduler": sch.stats(),
        }
