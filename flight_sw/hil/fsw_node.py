"""The flight-software node of the HIL bench (``rlv hil fsw``): the flight software of the in-process loop
(``rlv sim``, both built by :func:`flight_sw.assembly.build_flight_software`), driven by arriving sensor packets
and by the node's own clock.

Per control tick (the flight software's base tick, mission time ``k / rate``)::

    SENSOR(t_k) arrives -> guidance results polled -> FlightSoftware.step(sample) -> ACTUATOR(t_k) sent

* **Time tags.**  The plant is the time master: a SENSOR packet's time tag is its tick ``j``.  A tag outside the
  mission (``[0, mission_max_s]``), off the tick grid, beyond what the node's own clock allows since the last
  real sample (``max_catch_up_ticks`` + twice the ticks the clock counted: ``far_future``), or more than
  ``max_catch_up_ticks`` behind (``far_past``; less: ``late``) is rejected and counted by reason
  (tests/unit/flight_sw/hil/test_hil_fsw_node.py, tests/unit/flight_sw/hil/test_datagram_fuzz.py).
* **Missing samples.**  For an accepted ``j > k`` (samples lost on the link) the ticks ``k .. j-1`` run first on
  a stale sample (the last one with ``valid = 0``: the flight software holds its command and counts it; more
  than ``fsw.sensors.stale_limit_ticks`` in a row is its own SAFE transition), at most ``max_catch_up_ticks`` of
  them (the rest of the gap is skipped: ``clock_jumps``), then tick ``j`` on the new sample.  The node never
  runs a tick ahead of the plant's samples; its own clock detects overdue samples (``sensor_gaps``: no sample
  ``(1 + grace)`` periods after the expected time) and silence (``idle_timeout_s``).
* **Guidance off the control thread**: :class:`flight_sw.guidance_async.AsyncGuidanceWorker` (a process by
  default, ``thread`` possible); the initial plan is computed before the first command is sent (the plant waits
  in its handshake), as in SIL.
* **Verification mode** (``sync_guidance``): a tick that reaches a pending plan's release time blocks until
  its result is in, as in the in-process loop (where the solve takes no mission time).  With the plant in
  lockstep this makes the HIL flight the in-process flight, bit for bit, as long as no solve hits its
  wall-clock budget in one run and not in the other.  Not real time.
* **Ground link** (optional ``ground`` address): TELEMETRY packets at the telemetry rate, COMMAND_ACK for every
  ground command: ``PING`` (echo), ``ARM`` (with ``wait_arm`` the node answers no sensor sample before it),
  ``ABORT`` (the mode manager goes to SAFE: latched), ``SET_SCENARIO id`` (guidance case ``CASES[id]``; only
  before the flight has started: the flight software is rebuilt).
* **Start-up.**  The answer to the plant's handshake sample is re-sent every ``HANDSHAKE_RESEND_S`` while no
  next sample comes (the plant re-sends its handshake as copies of one packet, which the receiver drops as
  duplicates).  A node whose first sample is mid-flight (its process was restarted) takes the plant's mission
  clock from it -- no replay of the ticks it never saw -- and runs the flight software's initial-plan path there.
* **Back-to-back flights** (``multi_flight``, a soak): SENSOR(t = 0) after a flight starts the next one: the
  finished flight's record is kept, a cold flight software is built around the same solver and guidance worker.
* **Real time** (``rt_priority``): the control loop under ``SCHED_FIFO``; the guidance worker is always
  time-shared.
* **Resources** are opened in order (socket, flight software, guidance worker) and closed in reverse on every
  exit path, a failed start included (``rlv hil fsw`` with its port taken: one :class:`LinkError` line, no
  worker left).  **End**: SIGINT/SIGTERM, ``timeout_s`` of wall time, or ``idle_timeout_s`` without a sensor
  packet after the flight started; the summary is returned.
"""
from __future__ import annotations

import gc
import json
import math
import os
import time
from collections import Counter
from pathlib import Path

import numpy as np

from flight_sw.assembly import build_flight_software
from flight_sw.guidance_async import AsyncGuidanceWorker
from flight_sw.hil.link import UdpEndpoint
from flight_sw.hil.node_config import FswNodeConfig, case_names, node_choices
from flight_sw.hil.node_ground import GroundLink, NodeReport, json_default
from flight_sw.hil.packets import APID
from flight_sw.hil.runtime import StopFlag, format_addr, set_realtime, write_ready
from flight_sw.modes import Mode
from gnc.control.layout import S_VALID
from gnc.interfaces import SensorData

__all__ = ["FswNodeConfig", "FswNode", "AsyncGuidanceWorker", "run_fsw_node", "case_names", "node_choices",
           "stale_sample", "HANDSHAKE_RESEND_S"]


# wall s (at speed 1) after which the answer to the handshake sample is re-sent while no next sample came
HANDSHAKE_RESEND_S = 0.2


def stale_sample(sample_arr: np.ndarray) -> np.ndarray:
    """A copy of the flat sample marked stale (``valid = 0``): what a tick without its sample runs on."""
    a = sample_arr.copy()
    a[S_VALID] = 0.0
    return a


class FswNode(GroundLink, NodeReport):
    """The node's state and its steps; :func:`run_fsw_node` drives it."""

    def __init__(self, cfg: FswNodeConfig):
        self.cfg = cfg
        self.fsw = self.worker = None
        allowed = [cfg.plant] + ([cfg.ground] if cfg.ground is not None else [])
        # resources in order: the socket (a port in use fails here, before any worker exists), then the
        # flight software and its guidance worker; a failure closes what was opened
        self.ep = UdpEndpoint(cfg.bind, peer=cfg.plant, accept_apids=[APID.SENSOR, APID.GROUND_COMMAND],
                              allowed_sources=allowed, accept_late=False)
        try:
            self.choices = node_choices(cfg)
            self.build()
        except BaseException:
            self.close()
            raise
        self.started = False
        self.armed = not cfg.wait_arm
        self.aborted = False
        self.t_last_tick_end = 0.0
        self.t_last_sensor_wall = None
        self.flights: list[dict] = []      # records of the finished flights (a soak: back-to-back flights)
        self.cold_start_tick = None        # the tick the node started at when its first sample was mid-flight
        self.reset_flight()
        self.scenario_id = 0

    # ---------------------------------------------------------------------------------------- set-up
    def build(self, reuse: bool = False):
        """A new flight software (cold).  ``reuse``: the next flight of a soak in this process -- the same
        guidance solver and worker (process) serve it; otherwise a new worker is started."""
        if reuse and self.worker is not None:
            solver = self.fsw.solver
            # release the previous flight software before building the next: it is held by reference cycles
            # (scheduler tasks -> bound methods -> the flight software) that only a full collection frees
            # (tests/unit/ground_sim/hil/test_hil_soak.py)
            self.fsw = self.worker.on_result = None
            self.worker.store = None
            gc.collect()
            self.fsw = fsw = build_flight_software(self.choices, solver=solver)
            self.worker.attach(fsw.worker, lambda: fsw.t_s)
        else:
            if self.worker is not None:
                self.worker.close()
                self.worker = None
            self.fsw = fsw = build_flight_software(self.choices)
            self.worker = AsyncGuidanceWorker(fsw.worker, lambda: fsw.t_s, self.cfg.guidance, self.cfg.speed,
                                              self.cfg.guidance_nice)
        self.rate = fsw.scheduler.base_rate_hz
        self.period_wall = 1.0 / (self.rate * self.cfg.speed)
        self.worker.on_result = fsw.note_guidance
        fsw.worker = self.worker
        self.tel_div = fsw.scheduler.task("telemetry").divisor

    def reset_flight(self):
        """Per-flight state of the node (counters, timing samples, the tick clock)."""
        self.k = 0
        self.pending_sample = None
        self.last_arr = None
        self.n = Counter()
        self.t_last_tick_wall = None
        self.anchor = (time.perf_counter(), 0)  # (wall time the last real sample's command was sent, its tick)
        self.gap_open = False
        self.slow_ticks = []                    # [mission t, wall s] of steps longer than a period (capped)
        self.late_log = []                      # [sample t, tick expected] of late samples (capped)
        self.gaps_s = []                        # wall durations of the sensor gaps seen by the own clock
        self.periods, self.response, self.step_times, self.intake_times = [], [], [], []
        self.last_real = (-2, 0.0)              # (tick, wall time) of the last tick on a real sample
        self.last_cmd = None
        self.t_resend = math.inf

    def new_flight(self):
        """SENSOR(t = 0) after a flight (a soak's next flight from the same plant): the finished flight's record
        is kept, the flight software is rebuilt cold (same solver and worker), the node's per-flight state reset."""
        self.flights.append(self.flight_record())
        self.build(reuse=True)
        self.reset_flight()

    # ---------------------------------------------------------------------------------------- ticks
    def tick(self, sample, t_rx_wall=None):
        """One flight-software tick on ``sample`` (SensorData, or a stale array); sends its command."""
        fsw = self.fsw
        real = not isinstance(sample, np.ndarray)
        t0 = time.perf_counter()
        if self.cfg.sync_guidance and self.worker.wait_due(fsw.t_s):
            self.n["guidance_waits"] += 1
        if self.worker.poll() is not None:        # a guidance result: plan-store checks on this thread
            self.intake_times.append(time.perf_counter() - t0)
        now = time.perf_counter()
        if real:                                  # tick-to-tick interval of consecutive real samples
            if self.last_real[0] == self.k - 1 and self.k > 1:   # (tick 0 -> 1 spans the plant's start-up)
                self.periods.append(now - self.last_real[1])
            self.last_real = (self.k, now)
        self.t_last_tick_wall = now
        cmd = fsw.step(sample)
        t1 = time.perf_counter()
        self.t_last_tick_end = t1
        self.step_times.append(t1 - now)
        if t1 - now > self.period_wall and len(self.slow_ticks) < 50:
            self.slow_ticks.append([fsw.t_s - 1.0 / self.rate, t1 - now])
        self.ep.send(cmd, cmd.t_s)
        self.last_cmd = cmd
        if real:
            self.anchor = (time.perf_counter(), self.k)
            if self.k == 0:                  # the handshake's answer: re-sent while no next sample comes
                self.t_resend = self.anchor[0] + HANDSHAKE_RESEND_S / self.cfg.speed
        if t_rx_wall is not None:
            self.response.append(time.perf_counter() - t_rx_wall)
        if self.cfg.ground is not None and self.k % self.tel_div == 0:
            self.send_telemetry(cmd, stale=not real)
        self.k += 1

    def time_tag_verdict(self, t_s: float) -> tuple[int, str | None]:
        """The tick of a SENSOR time tag and whether the node takes it (module docstring).

        Parameters
        ----------
        t_s : the sample's time tag (mission s)

        Returns
        -------
        (j, reason): the tick ``j`` and None, or the counter name of the reason it is refused
        """
        if not 0.0 <= t_s <= self.cfg.mission_max_s:
            return -1, "out_of_mission_samples"
        j = int(round(t_s * self.rate))
        if abs(j / self.rate - t_s) > 1e-6:
            return j, "off_grid_samples"
        cap = self.cfg.max_catch_up_ticks
        if j < self.k and not (j == 0 and self.cfg.multi_flight):
            return j, ("far_past_samples" if self.k - j > cap else "late_samples")
        if self.fsw.started and j > self.k:
            counted = (time.perf_counter() - self.anchor[0]) / self.period_wall
            if j - self.anchor[1] > cap + 2.0 * counted:
                return j, "far_future_samples"
        return j, None

    def on_sample(self, s: SensorData, t_rx):
        j, reason = self.time_tag_verdict(s.t_s)
        if reason is not None:
            self.n[reason] += 1
            if reason == "late_samples" and len(self.late_log) < 20:
                self.late_log.append([s.t_s, self.k])
            return
        if self.gap_open:
            self.gap_open = False
            self.gaps_s.append((t_rx if t_rx is not None else time.perf_counter()) - self.anchor[0])
        if j == 0 and self.k > 0 and self.cfg.multi_flight:
            self.new_flight()                 # the plant's next flight (its handshake sample)
        if self.k == 0 and j > 0 and not self.fsw.started:
            # a cold start mid-flight (this process was restarted): the mission clock is the plant's, the
            # flight software's initial-plan path runs on this sample (FlightSoftware.start)
            self.jump_clock(j)
            self.cold_start_tick = j
            self.anchor = (time.perf_counter(), j)
        self.catch_up(j, s)
        self.last_arr = s.to_array()
        self.tick(s, t_rx)

    def catch_up(self, j: int, s: SensorData):
        """Samples lost on the link: stale ticks up to tick ``j`` keep the clock aligned, at most
        ``max_catch_up_ticks`` of them; the rest of a longer gap is skipped (``clock_jumps``).

        Parameters
        ----------
        j : the tick of the sample that arrived
        s : that sample (its array, marked stale, stands in when no earlier sample exists)
        """
        stale = stale_sample(self.last_arr if self.last_arr is not None else s.to_array())
        for _ in range(min(j - self.k, self.cfg.max_catch_up_ticks)):
            self.n["missed_ticks"] += 1
            self.tick(stale)
        if self.k < j:
            self.n["clock_jumps"] += 1
            self.n["skipped_ticks"] += j - self.k
            self.jump_clock(j)

    def jump_clock(self, j: int):
        self.fsw.scheduler.tick_count = self.k = j

    def own_deadline(self) -> float:
        """Wall time after which the sample of tick ``k`` is overdue: the last real sample's answer +
        (k - its tick + grace) periods."""
        w, j = self.anchor
        return w + (self.k - j + self.cfg.grace) * self.period_wall

    def landed(self) -> bool:
        return self.fsw.mode == Mode.TOUCHDOWN

    def close(self):
        """The guidance worker stopped, then the socket closed (reverse order of opening); idempotent."""
        try:
            if self.worker is not None:
                self.worker.close()
        finally:
            self.ep.close()

    # ---------------------------------------------------------------------------------------- event loop steps
    def stop_reason(self, now: float, stop, t_end: float, t_first: float) -> str | None:
        """Why the loop ends now, or None: a signal, the wall timeout, no first sample, the plant gone quiet."""
        if stop.stopped:
            return f"signal {stop.signal_name}"
        if now > t_end:
            return "timeout"
        if not self.started and now > t_first:
            return "no-sensor-data"
        if self.started and now - max(self.t_last_sensor_wall, self.t_last_tick_end) > self.cfg.idle_timeout_s:
            return "plant-quiet"
        return None

    def wait_s(self, now: float) -> float:
        """How long to wait for traffic: until the own-clock deadline of the next tick; once it has passed (the
        gap is counted) just until the next packet -- never a spin on a zero timeout through a gap."""
        if not (self.started and self.armed):
            return 0.05
        left = self.own_deadline() - now
        if left > 0:
            return min(left, 0.05)
        return 0.0 if not self.gap_open and not self.landed() else 0.05

    def dispatch(self, got, t_rx: float):
        """Ground commands handled; SENSOR samples run in time order (held until ARM with ``wait_arm``)."""
        samples = []
        for pkt, addr in got:
            if pkt.apid == APID.GROUND_COMMAND:
                self.on_ground(pkt, addr)
            else:
                samples.append(pkt.payload)
                self.t_last_sensor_wall = t_rx
        if samples:
            samples.sort(key=lambda s: s.t_s)
            if not self.armed:
                self.pending_sample = samples[-1]
                return
            self.started = True
            if self.pending_sample is not None:
                samples.insert(0, self.pending_sample)
                self.pending_sample = None
            for s in samples:
                self.on_sample(s, t_rx)
        elif self.armed and self.pending_sample is not None:
            s, self.pending_sample = self.pending_sample, None
            self.started = True
            self.t_last_sensor_wall = time.perf_counter()
            self.on_sample(s, None)
        elif self.started and self.armed and not self.landed() and self.gap_open is False and \
                time.perf_counter() > self.own_deadline():
            self.gap_open = True                     # own clock: the next sample is overdue
            self.n["sensor_gaps"] += 1

    def resend_handshake_answer(self):
        """Only the handshake sample was answered and no next sample comes: ACTUATOR(t = 0) may be lost, and the
        plant's re-sent handshake copies are duplicates the receiver drops -- send the answer again."""
        if self.k == 1 and time.perf_counter() >= self.t_resend:
            self.ep.send(self.last_cmd, self.last_cmd.t_s)
            self.n["handshake_answers_resent"] += 1
            self.t_resend = time.perf_counter() + HANDSHAKE_RESEND_S / self.cfg.speed

    def serve(self) -> str:
        """The event loop: steps until a stop reason; returns it."""
        wall0 = time.perf_counter()
        t_end, t_first = wall0 + self.cfg.timeout_s, wall0 + self.cfg.wait_first_s
        # samples that queued on the socket while the flight software was being built are stale by now: a
        # restarted node starts from a fresh one (the plant re-sends its handshake until it is answered)
        backlog = self.ep.discard_pending()
        if backlog:
            self.n["start_backlog_discarded"] = backlog
        with StopFlag() as stop:
            while True:
                now = time.perf_counter()
                reason = self.stop_reason(now, stop, t_end, t_first)
                if reason is not None:
                    return reason
                got = self.ep.receive(self.wait_s(now))
                self.dispatch(got, time.perf_counter())
                self.resend_handshake_answer()
                self.worker.poll()


def run_fsw_node(cfg: FswNodeConfig | None = None, *, out_dir=None, ready_file=None) -> dict:
    """Run the node until the plant goes quiet, a signal, or the timeout; returns the summary.

    Raises
    ------
    ValueError : a bad configuration; :class:`flight_sw.hil.link.LinkError`: the bind address refused or in use
    (nothing is left running either way)
    """
    cfg = cfg or FswNodeConfig()
    cfg.validate()
    node = FswNode(cfg)
    try:
        realtime = set_realtime(cfg.rt_priority) if cfg.rt_priority else "off"
        wall0 = time.perf_counter()
        write_ready(ready_file, {"node": "fsw", "address": format_addr(node.ep.address), "pid": os.getpid(),
                                 "guidance_pid": node.worker.stats()["pid"]})
        stop_reason = node.serve()
        summary = node.summary(stop_reason, time.perf_counter() - wall0)
        summary["cpu_time_s"] = time.process_time()           # this process (the control loop), not the worker
        summary["realtime"] = realtime
    finally:
        node.close()
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "fsw_summary.json").write_text(json.dumps(summary, indent=2, default=json_default) + "\n")
        try:
            node.fsw.telemetry.to_csv(out / "fsw_telemetry.csv")
        except Exception:   # noqa: BLE001 -- artefact only
            pass
    return summary
