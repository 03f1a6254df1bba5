"""The flight-software node's ground side (:mod:`flight_sw.hil.fsw_node`): the ground link (TELEMETRY packets,
ground commands and their acknowledgements) and the node's reports (per-flight record, summary).  Mixins of the
node: they use its state (``fsw``, ``worker``, ``ep``, ``cfg``, counters ``n``)."""
from __future__ import annotations

import dataclasses

import numpy as np

from flight_sw.hil.packets import AckStatus, CommandAck, CommandCode, Telemetry, TelemetryFlag
from flight_sw.hil.runtime import jitter_summary
from flight_sw.modes import Mode
from gnc.control.layout import S_M, S_Q, S_R, S_V, S_W

__all__ = ["GroundLink", "NodeReport", "json_default"]


class GroundLink:
    """TELEMETRY at the telemetry rate and the ground commands: PING, ARM, ABORT, SET_SCENARIO."""

    def telemetry_flags(self, stale: bool) -> int:
        fsw = self.fsw
        flags = 0
        for on, bit in ((self.armed, TelemetryFlag.ARMED), (self.aborted, TelemetryFlag.ABORTED),
                        (fsw.store.has_plan, TelemetryFlag.PLAN_VALID), (stale, TelemetryFlag.SENSOR_STALE),
                        (self.worker.busy, TelemetryFlag.GUIDANCE_BUSY),
                        (fsw.mode == Mode.TOUCHDOWN, TelemetryFlag.TOUCHDOWN)):
            if on:
                flags |= bit
        return flags

    def send_telemetry(self, cmd, stale: bool = False):
        """One TELEMETRY record of this tick (``cmd`` its command; ``stale``: it ran on a stale sample)."""
        fsw = self.fsw
        s = self.last_arr
        if s is None:
            return
        li = self.worker.last_info
        gstat = 0 if li is None else (1 if li.accepted else 2)
        t = fsw.t_s
        plan_age = t - fsw.store.active.t0_s if fsw.store.has_plan else -1.0
        rx = self.ep.receiver
        q = s[S_Q:S_Q + 4] / np.linalg.norm(s[S_Q:S_Q + 4])
        try:
            rec = Telemetry(t, int(fsw.mode), int(self.telemetry_flags(stale)), self.scenario_id, gstat,
                            fsw.store.activated & 0xFFFFFFFF, fsw.scheduler.cycle_slips & 0xFFFFFFFF,
                            rx.accepted["SENSOR"] & 0xFFFFFFFF, rx.total_rejected & 0xFFFFFFFF, s[S_M],
                            s[S_R:S_R + 3], s[S_V:S_V + 3], q, s[S_W:S_W + 3], cmd.thrust_n, cmd.gimbal_y_rad,
                            cmd.gimbal_z_rad, cmd.fin_rad, plan_age,
                            self.worker.last_latency_s if li is not None else -1.0)
        except ValueError:
            self.n["telemetry_errors"] += 1
            return
        self.ep.send(rec, t, addr=self.cfg.ground)
        self.n["telemetry_sent"] += 1

    def on_ground(self, pkt, addr):
        """One ground command: handled and acknowledged (ACCEPTED, REJECTED or INVALID)."""
        c = pkt.payload
        if self.cfg.ground is None or (addr[0], addr[1]) != tuple(self.cfg.ground):
            self.n["ground_from_plant"] += 1       # a ground command from the plant's address: ignored
            return
        status = AckStatus.ACCEPTED
        if c.code == CommandCode.ARM:
            if self.armed:
                status = AckStatus.REJECTED
            self.armed = True
        elif c.code == CommandCode.ABORT:
            self.aborted = True
            self.fsw.modes.to(self.fsw.t_s, Mode.SAFE, "ground abort")
        elif c.code == CommandCode.SET_SCENARIO:
            status = self.set_scenario(c.scenario_id)
        self.n[f"ground_{c.code.name.lower()}"] += 1
        self.ep.send(CommandAck(c.code, status, c.token, pkt.time_s), self.fsw.t_s, addr=self.cfg.ground)

    def set_scenario(self, scenario_id: int) -> AckStatus:
        """Guidance case ``CASES[scenario_id]``, only before the flight started (the flight software is rebuilt)."""
        from gnc.guidance.cases import CASES
        names = list(CASES)
        if self.started:
            return AckStatus.REJECTED
        if not 0 <= scenario_id < len(names):
            return AckStatus.INVALID
        self.cfg = dataclasses.replace(self.cfg, case=names[scenario_id])
        self.choices = dataclasses.replace(self.choices, case=names[scenario_id])
        self.scenario_id = scenario_id
        self.build()
        return AckStatus.ACCEPTED


class NodeReport:
    """The node's per-flight record and summary."""

    def period_jitter(self) -> dict:
        """|interval of consecutive real ticks - period| (mission s)."""
        per = np.asarray(self.periods) * self.cfg.speed
        return jitter_summary(np.abs(per - 1.0 / self.rate) if per.size else per)

    def flight_record(self) -> dict:
        fs = self.fsw
        return {"flight": len(self.flights) + 1, "ticks": self.k, "mission_time_s": fs.t_s, "mode": fs.mode.label,
                "control_period_jitter": self.period_jitter(), "step_time": jitter_summary(self.step_times),
                "sensor_to_command": jitter_summary(self.response), "missed_ticks": self.n.get("missed_ticks", 0),
                "late_samples": self.n.get("late_samples", 0), "slow_ticks": len(self.slow_ticks),
                "cycle_slips": fs.scheduler.cycle_slips, "control_overruns": fs.scheduler.tasks[0].overruns,
                "guidance_updates": fs.store.activated, "guidance_rejected": fs.store.rejected,
                "guidance_latency": jitter_summary(self.worker.latencies_s)}

    def summary(self, stop_reason, wall_s) -> dict:
        fsw = self.fsw
        flights = self.flights + [self.flight_record()] if self.cfg.multi_flight else []
        return {
            "node": "fsw", "stop_reason": stop_reason, "case": fsw.params.guidance.case,
            "rate_hz": self.rate, "speed": self.cfg.speed, "guidance_mode": self.cfg.guidance,
            "ticks": self.k, "mission_time_s": fsw.t_s, "wall_time_s": wall_s,
            "counters": dict(self.n),
            "sensor_gaps": {**jitter_summary(self.gaps_s), "count": len(self.gaps_s)},
            "control_period_jitter": self.period_jitter(),
            "cold_start_at_t_s": None if self.cold_start_tick is None else self.cold_start_tick / self.rate,
            "flights_flown": len(self.flights) + 1, "flights": flights,
            "sensor_to_command": jitter_summary(self.response),   # wall: sample received -> command sent
            "step_time": jitter_summary(self.step_times),         # wall: FlightSoftware.step
            "guidance_intake_time": jitter_summary(self.intake_times),   # wall: plan-store checks of a result
            "slow_ticks": self.slow_ticks, "late_samples": self.late_log,
            "guidance_latency": jitter_summary(self.worker.latencies_s),
            "guidance_solve_time": jitter_summary(self.worker.solve_times_s),
            "guidance_worker": self.worker.stats(),
            "link": self.ep.stats(),
            "fsw": fsw.summary(),
            "events": fsw.events[-200:],
        }


def json_default(o):
    """``json.dumps`` default for numpy scalars and arrays (anything else: its ``str``)."""
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)
