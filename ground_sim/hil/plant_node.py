"""The real-time plant node of the HIL bench (``rlv hil plant``).

The truth plant (:class:`ground_sim.plant.plant.Plant`) runs paced by the wall clock and talks to the flight
software only through packets (:mod:`flight_sw.hil.packets` over :class:`flight_sw.hil.link.UdpEndpoint`).

Protocol (the same causality as the in-process loop ``ground_sim.sil``)::

    handshake:  send SENSOR(t = 0) (the initial truth state), re-sent as the *same packet* (same sequence
                count, so the receiver drops the copies as duplicates) every ``handshake_period_s`` until the
                first ACTUATOR packet answers it; the plant is then built with its actuators settled at that
                first command (as in SIL: the burn is lit when the run starts)
    tick k:     at wall deadline ``base + k * period`` (period = 1 / (rate * speed)): take the latest valid
                command, integrate [t_k, t_k+1] with it, send SENSOR(t_k+1)

so a command computed from SENSOR(t_k) that arrives within one period drives exactly the interval the SIL loop
gives it.  Command selection at every tick (counted):

* ``fresh``: the latest command answers the current sample (``cmd.t_s == t_k``);
* ``held``: it is older, but by at most ``stale_timeout_s`` of simulated time: it is applied (held);
* ``safe``: older than ``stale_timeout_s``: the **safe command** is applied instead -- gimbals and fins centred,
  thrust held at the last valid demand (the engine is not shut down: a relight is not possible, and at this
  point of a landing burn cutting the engine is the worse failure); every entry into safe is reported;
* commands stamped in the plant's future (``future``) or older than the one in use (``older``) are ignored.

**Lockstep** (``lockstep = True``, a verification mode, not real time): each tick waits -- up to
``lockstep_wait_s`` of wall time (the flight software may itself be waiting for a plan due for release: a
solve's wall time) -- for the command answering the last sample and then steps at once;
with a fault-free link the flight is then the in-process loop's, bit for bit (while the guidance outcomes,
which are wall-clock budgeted, are the same).

Pacing: the lateness of every tick start against its deadline is recorded (``pacing`` p50/p99/max); a tick
more than one period late is an ``overrun`` and re-anchors the schedule (no burst of catch-up ticks; the
simulated clock then lags the wall clock by the missed time).  The round trip from sending SENSOR(t_k) to
receiving the ACTUATOR answering it is recorded too (``rtt``; the handshake is reported apart as
``first_command_after_s``: the flight software's start-up).  The node ends on the plant's first event
(touchdown, ...), on SIGINT/SIGTERM, or after ``timeout_s`` of wall time; the socket is closed in every case.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from flight_sw.hil.link import UdpEndpoint
from flight_sw.hil.packets import APID
from flight_sw.hil.runtime import (DEFAULT_PORTS, LOOPBACK, StopFlag, format_addr, jitter_summary, set_realtime,
                                   write_ready)
from gnc.interfaces import ActuatorCommand, SensorData

__all__ = ["PlantNodeConfig", "run_plant_node", "safe_command"]

_EPS_T = 1e-9


@dataclass
class PlantNodeConfig:
    rate_hz: float = 100.0                 # control (sensor packet) rate = the plant's tick rate
    speed: float = 1.0                     # wall pacing factor (1 = real time, 2 = twice as fast)
    bind: tuple = (LOOPBACK, DEFAULT_PORTS["plant"])
    fsw: tuple = (LOOPBACK, DEFAULT_PORTS["fsw"])       # where SENSOR packets go (the FSW or the proxy)
    stale_timeout_s: float = 0.1           # simulated s without a fresh command before the safe command
    wait_first_s: float = 30.0             # wall s to wait for the first command
    handshake_period_s: float = 0.1        # wall s between re-sends of SENSOR(t = 0)
    timeout_s: float = 600.0               # wall s, whole run
    log_rate_hz: float = 10.0              # truth telemetry rate (rows in truth.csv)
    lockstep: bool = False                 # verification mode: step when the answer arrives (not paced)
    lockstep_wait_s: float = 30.0          # lockstep: wall s to wait for that answer (the FSW may be waiting for
                                           # a plan due for release) before stepping on the held command
    flights: int = 1                       # back-to-back flights in this process (0: until soak_s / a stop)
    soak_s: float | None = None            # wall s after which no new flight starts
    between_flights_s: float = 0.5         # wall s between the end of a flight and the next handshake
    rt_priority: int = 0                   # > 0: the loop under SCHED_FIFO at this priority

    def validate(self):
        for name in ("rate_hz", "speed", "stale_timeout_s", "wait_first_s", "handshake_period_s", "timeout_s",
                     "log_rate_hz", "lockstep_wait_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"plant node: {name} must be a positive number, got {v!r}")
        if not 0 <= self.rt_priority <= 99:
            raise ValueError(f"plant node: rt_priority must be in [0, 99], got {self.rt_priority!r}")
        if isinstance(self.flights, bool) or not isinstance(self.flights, int) or self.flights < 0:
            raise ValueError(f"plant node: flights must be an integer >= 0, got {self.flights!r}")
        if self.soak_s is not None and not (math.isfinite(self.soak_s) and self.soak_s > 0):
            raise ValueError(f"plant node: soak_s must be a positive number, got {self.soak_s!r}")
        if not (math.isfinite(self.between_flights_s) and self.between_flights_s >= 0):
            raise ValueError(f"plant node: between_flights_s must be >= 0, got {self.between_flights_s!r}")


def safe_command(t_s: float, last: ActuatorCommand | None) -> ActuatorCommand:
    """Gimbals and fins centred, thrust held at the last valid demand (engine off if there never was one)."""
    return ActuatorCommand(t_s, last.thrust_n if last is not None else 0.0, 0.0, 0.0, (0.0, 0.0, 0.0, 0.0))


@dataclass
class _Counters:
    fresh: int = 0
    held: int = 0
    safe: int = 0
    safe_episodes: int = 0
    first_safe_t_s: float | None = None
    safe_log: list = field(default_factory=list)     # [t_start, t_end] per episode (capped)
    held_t_s: list = field(default_factory=list)     # times of the first held ticks (capped)
    future: int = 0
    older: int = 0
    received: int = 0

    def as_dict(self):
        return {"fresh": self.fresh, "held": self.held, "safe": self.safe, "safe_episodes": self.safe_episodes,
                "first_safe_t_s": self.first_safe_t_s, "safe_windows_s": self.safe_log[:50],
                "held_at_t_s": self.held_t_s[:50], "future_ignored": self.future, "older_ignored": self.older, "accepted_packets": self.received}


def run_plant_node(initial_sensor: SensorData, plant_factory: Callable[[ActuatorCommand], object],
                   cfg: PlantNodeConfig | None = None, *, out_dir=None, ready_file=None,
                   truth_columns=None, clock=time.monotonic) -> dict:
    """Run the node; returns the summary (``rlv hil plant --json``).  ``plant_factory(first_command)`` builds
    the plant with its actuators settled at the first command; its tick must be ``1 / cfg.rate_hz``.

    Back-to-back flights (``cfg.flights != 1``, a soak): after a flight's end the node waits
    ``between_flights_s`` and flies the same scenario again, from its handshake, in the same process and on the
    same socket, until ``flights`` are flown (0: no limit) or no new flight may start after ``soak_s`` of wall
    time.  The top-level summary is the last flight's; ``flights`` lists every flight's compact record."""
    cfg = cfg or PlantNodeConfig()
    cfg.validate()
    ep = UdpEndpoint(cfg.bind, peer=cfg.fsw, accept_apids=[APID.ACTUATOR])
    realtime = set_realtime(cfg.rt_priority) if cfg.rt_priority else "off"
    wall0 = clock()
    ready = {"node": "plant", "address": format_addr(ep.address), "pid": _pid(), "flight": 0,
             "flight_started_monotonic": None}
    flights: list[dict] = []
    last = None
    try:
        write_ready(ready_file, ready)
        with StopFlag() as stop:
            while True:
                def started(t_wall, n=len(flights) + 1):
                    write_ready(ready_file, {**ready, "flight": n, "flight_started_monotonic": t_wall})
                last = _fly(ep, plant_factory, initial_sensor, cfg, stop, clock, wall0, truth_columns, started)
                flights.append(_flight_record(len(flights) + 1, last))
                if last["stop_reason"] in ("no-command", "timeout") or last["stop_reason"].startswith("signal"):
                    break
                if cfg.flights and len(flights) >= cfg.flights:
                    break
                if cfg.soak_s is not None and clock() - wall0 >= cfg.soak_s:
                    break
                t_next = clock() + cfg.between_flights_s       # the last answers drain; then the next flight
                while clock() < t_next and not stop.stopped:
                    ep.receive(max(0.0, t_next - clock()))
                if stop.stopped:
                    break
    finally:
        link = ep.stats()
        ep.close()
    wall = clock() - wall0
    truth_rows = last.pop("truth_rows") if last is not None else []
    summary = {
        "node": "plant", "rate_hz": cfg.rate_hz, "speed": cfg.speed, "lockstep": cfg.lockstep,
        "stale_timeout_s": cfg.stale_timeout_s,
        "safe_command": "gimbals and fins centred, thrust held at the last valid demand",
        **(last or {"stop_reason": None}),
        "wall_time_s": wall, "cpu_time_s": time.process_time(), "realtime": realtime,
        "link": link,
        "flights_flown": len(flights),
        "flights": flights if cfg.flights != 1 else [],
    }
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "plant_summary.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
        if truth_columns is not None and truth_rows:
            np.savetxt(out / "truth.csv", np.array(truth_rows), delimiter=",", header=",".join(truth_columns),
                       comments="", fmt="%.10g")
    return summary


def _flight_record(n: int, f: dict) -> dict:
    """The compact record of one flight of a soak (no per-tick data)."""
    ps = f.get("plant") or {}
    c = f["commands"]
    return {"flight": n, "stop_reason": f["stop_reason"], "ticks": f["ticks"], "sim_time_s": f["sim_time_s"],
            "flight_wall_s": f["flight_wall_s"], "pacing": f["pacing"], "rtt": f["rtt"],
            "commands": {k: c[k] for k in ("fresh", "held", "safe", "safe_episodes")},
            "final_mass_kg": ps.get("final_mass_kg"), "lateral_error_m": ps.get("lateral_error_m"),
            "final_speed_m_s": ps.get("final_speed_m_s"), "event": ps.get("event")}


def _fly(ep, plant_factory, initial_sensor, cfg, stop, clock, wall0, truth_columns, on_start) -> dict:
    """One flight: handshake, the real-time loop to the plant's end (or a stop); its summary fields."""
    c = _Counters()
    lateness, rtts = [], []
    sent_at: dict[float, float] = {}          # sensor t_s -> wall send time (recent ones)
    state = {"latest": None, "t_plant": 0.0}
    plant = None
    stop_reason = None
    handshake_sends = 0
    t_first_send = None
    first_command_s = None
    overruns = 0
    truth_rows = []
    t_flight0 = clock()

    def take(packets):
        for pkt, _addr in packets:
            cmd = pkt.payload
            c.received += 1
            latest = state["latest"]
            if cmd.t_s > state["t_plant"] + _EPS_T:
                c.future += 1
                continue
            if latest is not None and cmd.t_s < latest.t_s - _EPS_T:
                c.older += 1
                continue
            state["latest"] = cmd
            ts = sent_at.pop(cmd.t_s, None)
            if ts is not None:
                rtts.append(clock() - ts)

    # ---------------------------------------------------------------- handshake
    pkt0 = ep.encoder.encode(initial_sensor, initial_sensor.t_s)
    t_first_deadline = clock() + cfg.wait_first_s
    next_send = clock()
    while state["latest"] is None:
        now = clock()
        if stop.stopped:
            stop_reason = f"signal {stop.signal_name}"
            break
        if now > t_first_deadline:
            stop_reason = "no-command"
            break
        if now - wall0 > cfg.timeout_s:
            stop_reason = "timeout"
            break
        if now >= next_send:
            ep.send_raw(pkt0)
            if t_first_send is None:
                t_first_send = now
            handshake_sends += 1
            next_send = now + cfg.handshake_period_s
        take(ep.receive(min(0.02, max(0.0, next_send - clock()))))
    if stop_reason is None:
        first = state["latest"]
        first_command_s = clock() - t_first_send
        plant = plant_factory(first)
        if abs(plant.tick_s * cfg.rate_hz - 1.0) > 1e-9:
            raise ValueError(f"plant node: the plant's tick {plant.tick_s} s does not match the rate "
                             f"{cfg.rate_hz} Hz")
        log_every = max(1, int(round(cfg.rate_hz / cfg.log_rate_hz)))
        if truth_columns is not None:
            truth_rows.append(plant.telemetry_row())
        period = 1.0 / (cfg.rate_hz * cfg.speed)
        base = clock()
        on_start(base)
        k = 0
        in_safe = False
        t_end = wall0 + cfg.timeout_s
        # ------------------------------------------------------------ real-time loop
        while not plant.done:
            deadline = base + k * period
            if cfg.lockstep:       # verification mode: wait for the answer to the last sample
                t_wait = clock() + cfg.lockstep_wait_s
                while state["latest"].t_s < plant.t_s - _EPS_T and clock() < t_wait and not stop.stopped:
                    take(ep.receive(max(0.0, t_wait - clock())))
                deadline = clock()
            while True:
                left = deadline - clock()
                if left <= 0:
                    break
                take(ep.receive(left))
                if stop.stopped:
                    break
            if stop.stopped:
                stop_reason = f"signal {stop.signal_name}"
                break
            now = clock()
            if now > t_end:
                stop_reason = "timeout"
                break
            late = now - deadline
            if not cfg.lockstep:
                lateness.append(late)
            if late > period and not cfg.lockstep:
                overruns += 1
                base = now - k * period
            take(ep.poll())
            t = plant.t_s
            state["t_plant"] = t
            latest = state["latest"]
            age = t - latest.t_s
            if age <= _EPS_T:
                c.fresh += 1
                cmd = latest
                in_safe = _leave_safe(c, in_safe, t)
            elif age <= cfg.stale_timeout_s + _EPS_T:
                c.held += 1
                if len(c.held_t_s) < 50:
                    c.held_t_s.append(t)
                cmd = latest
                in_safe = _leave_safe(c, in_safe, t)
            else:
                c.safe += 1
                if not in_safe:
                    in_safe = True
                    c.safe_episodes += 1
                    if c.first_safe_t_s is None:
                        c.first_safe_t_s = t
                    if len(c.safe_log) < 50:
                        c.safe_log.append([t, None])
                cmd = safe_command(t, latest)
            sens = plant.step(cmd)
            state["t_plant"] = sens.t_s
            now = clock()
            ep.send(sens, sens.t_s)
            sent_at[sens.t_s] = now
            if len(sent_at) > 256:
                for key in sorted(sent_at)[:128]:
                    del sent_at[key]
            k += 1
            if truth_columns is not None and (k % log_every == 0 or plant.done):
                truth_rows.append(plant.telemetry_row())
        if in_safe and c.safe_log and c.safe_log[-1][1] is None:
            c.safe_log[-1][1] = plant.t_s
        if stop_reason is None:
            stop_reason = plant.event.label
    return {
        "stop_reason": stop_reason,
        "ticks": 0 if plant is None else plant.ticks, "sim_time_s": 0.0 if plant is None else plant.t_s,
        "flight_wall_s": clock() - t_flight0, "handshake_sends": handshake_sends,
        "first_command_after_s": first_command_s,
        "pacing": {**jitter_summary(lateness), "overruns": overruns},
        "rtt": jitter_summary(rtts),
        "commands": c.as_dict(),
        "plant": None if plant is None else plant.summary(),
        "truth_rows": truth_rows,
    }


def _leave_safe(c: _Counters, in_safe: bool, t: float) -> bool:
    if in_safe and c.safe_log and c.safe_log[-1][1] is None:
        c.safe_log[-1][1] = t
    return False


def _pid() -> int:
    import os
    return os.getpid()
