"""The flight-software node of the HIL bench (``rlv hil fsw``): the same flight-software objects as the
in-process loop (``rlv sim``), driven by arriving sensor packets and by the node's own clock.

Per control tick (the flight software's base tick, mission time ``k / rate``)::

    SENSOR(t_k) arrives -> guidance results polled -> FlightSoftware.step(sample) -> ACTUATOR(t_k) sent

* **Missing samples.**  The plant is the time master and the node keeps the flight software's tick counter
  equal to the plant's time: when SENSOR(t_j) arrives with ``j > k`` (samples lost on the link), the ticks
  ``k .. j-1`` run first on a stale sample (the last one with ``valid = 0``: the flight software holds its
  command and counts it; more than ``fsw.sensors.stale_limit_ticks`` in a row is its own SAFE transition),
  then tick ``j`` on the new sample.  The node never runs a tick ahead of the plant's samples; its own clock
  detects overdue samples (``sensor_gaps``: no sample ``(1 + grace)`` periods after the expected time) and
  silence (``idle_timeout_s``).  A sample for an already-run tick is ignored (``late_samples``).
* **Guidance off the control thread.**  The solve runs in a worker process (default; ``thread`` also
  possible) through :class:`AsyncGuidanceWorker`, a drop-in for :class:`flight_sw.guidance_task.GuidanceWorker`:
  the request is taken on the control tick as in SIL (same state, same warm start), the result comes back
  asynchronously and goes through the same plan-store acceptance checks.  Release time as configured
  (``worst_case``: ``t_req + worst_case_latency_s``, a result later than that -- in mission time -- is rejected
  ``late``, exactly as in SIL; ``measured``: the mission time at which it arrived).  The initial plan is
  computed before the first command is sent (the plant waits in its handshake), as in SIL.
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
  duplicates: a lost first command would stop both nodes).  A node whose first sample is mid-flight (its process
  was restarted) takes the plant's mission clock from it -- no replay of the ticks it never saw -- and runs the
  flight software's initial-plan path there (a cold start: fresh plan from the current state, or SAFE).
* **Back-to-back flights** (``multi_flight``, a soak): SENSOR(t = 0) after a flight starts the next one: the
  finished flight's record is kept, a cold flight software is built around the same solver and guidance worker
  (the previous one released first), and the node's per-flight state is reset.
* **Real time** (``rt_priority``): the control loop under ``SCHED_FIFO``; the guidance worker is always
  time-shared (and ignores the process group's SIGINT/SIGTERM: the node stops it through its pipe).
* **End.**  SIGINT/SIGTERM, ``timeout_s`` of wall time, or ``idle_timeout_s`` without a sensor packet after the
  flight started.  The worker is stopped and the socket closed in every case; the summary is returned.
"""
from __future__ import annotations

import dataclasses
import gc
import json
import math
import multiprocessing as mp
import threading
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flight_sw.guidance_task import GuidanceWorker
from flight_sw.hil.link import UdpEndpoint
from flight_sw.hil.packets import (APID, AckStatus, CommandAck, CommandCode, Telemetry, TelemetryFlag)
from flight_sw.hil.runtime import (DEFAULT_PORTS, LOOPBACK, StopFlag, format_addr, jitter_summary, reset_scheduler,
                                   set_realtime, write_ready)
from gnc.interfaces import SensorData

__all__ = ["FswNodeConfig", "AsyncGuidanceWorker", "build_flight_software", "fsw_params", "run_fsw_node",
           "case_names"]


# wall s (at speed 1) after which the answer to the handshake sample is re-sent while no next sample came
HANDSHAKE_RESEND_S = 0.2


def case_names() -> list[str]:
    from gnc.guidance.cases import CASES
    return list(CASES)


@dataclass
class FswNodeConfig:
    case: str | None = None            # guidance case (None: fsw.toml's)
    aero: str = "drag"                 # plant model flown (sets the aero-aware guidance default, as in SIL)
    aero_aware: bool | None = None
    scenario_file: str | None = None   # [scenario] table (gnc.config.Scenario); None: Table 2
    rate_hz: float | None = None       # control rate (None: fsw.toml's base rate)
    speed: float = 1.0                 # wall pacing of the plant (scales the own-clock timeouts and latencies)
    bind: tuple = (LOOPBACK, DEFAULT_PORTS["fsw"])
    plant: tuple = (LOOPBACK, DEFAULT_PORTS["plant"])     # where ACTUATOR packets go (plant or proxy)
    ground: tuple | None = None        # telemetry / acks destination and command source
    guidance_budget_s: float | None = None    # override fsw.scheduler.guidance_budget_s (wall s per solve)
    guidance_latency_s: float | None = None   # override fsw.guidance.worst_case_latency_s (plan release delay)
    guidance: str = "process"          # "process" | "thread"
    guidance_nice: int = 0             # process worker: scheduling niceness added (0 = same as control)
    grace: float = 1.0                 # a sample is overdue (1 + grace) periods after its expected time
    wait_arm: bool = False
    sync_guidance: bool = False        # verification mode: a tick at a plan's release time waits for its result
    timeout_s: float = 900.0
    idle_timeout_s: float = 2.0
    wait_first_s: float = 120.0        # wall s to wait for the first sample
    multi_flight: bool = False         # a SENSOR(t = 0) after a flight starts the next one (a soak)
    rt_priority: int = 0               # > 0: the node's control loop under SCHED_FIFO (not the guidance worker)

    def validate(self):
        if self.guidance not in ("process", "thread"):
            raise ValueError(f"fsw node: guidance must be 'process' or 'thread', got {self.guidance!r}")
        for name in ("speed", "timeout_s", "idle_timeout_s", "wait_first_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"fsw node: {name} must be a positive number, got {v!r}")
        if not 0 <= self.rt_priority <= 99:
            raise ValueError(f"fsw node: rt_priority must be in [0, 99], got {self.rt_priority!r}")
        if not 0 <= self.guidance_nice <= 19:
            raise ValueError(f"fsw node: guidance_nice must be in [0, 19], got {self.guidance_nice!r}")
        if not (self.grace >= 0 and math.isfinite(self.grace)):
            raise ValueError(f"fsw node: grace must be >= 0, got {self.grace!r}")
        if self.rate_hz is not None and not self.rate_hz > 0:
            raise ValueError(f"fsw node: rate_hz must be > 0, got {self.rate_hz!r}")
        if self.case is not None and self.case not in case_names():
            raise ValueError(f"fsw node: unknown guidance case {self.case!r} (expected one of "
                             f"{', '.join(case_names())})")


def _load_scenario(path):
    from gnc import config
    if path is None:
        return config.load_scenario()
    raw = config.read_toml(path)
    if "scenario" not in raw:
        raise config.ConfigError(f"{path}: missing top-level table [scenario]")
    try:
        return config.build(config.Scenario, raw["scenario"], "scenario")
    except config.ConfigError as exc:
        raise config.ConfigError(f"{path}: {exc}") from None


def fsw_params(rate_hz=None, guidance_budget_s=None, guidance_latency_s=None):
    """``flight_sw/data/fsw.toml`` with the bench's overrides (shared by the HIL node and its SIL twin)."""
    from flight_sw.params import load_fsw
    p = load_fsw()
    if rate_hz is not None:
        p = dataclasses.replace(p, scheduler=dataclasses.replace(p.scheduler, base_rate_hz=rate_hz,
                                                                 control_rate_hz=rate_hz))
    if guidance_budget_s is not None:
        p = dataclasses.replace(p, scheduler=dataclasses.replace(p.scheduler, guidance_budget_s=guidance_budget_s))
    if guidance_latency_s is not None:
        p = dataclasses.replace(p, guidance=dataclasses.replace(p.guidance, worst_case_latency_s=guidance_latency_s))
    p.scheduler.validate()
    p.guidance.validate()
    p.validate()
    return p


def build_flight_software(cfg: FswNodeConfig, clock=time.perf_counter, solver=None):
    """The flight software of one flight, built as the in-process loop builds it (``ground_sim.sil``).
    ``solver``: reuse this guidance solver (the next flight of a soak: the same problem) instead of a new one."""
    from flight_sw.fsw import FlightSoftware, make_guidance
    from gnc import config
    from gnc.control.params import load_control, load_gains
    vehicle = config.load_vehicle()
    env = config.load_environment()
    scenario = _load_scenario(cfg.scenario_file)
    fsw_params_ = fsw_params(cfg.rate_hz, cfg.guidance_budget_s, cfg.guidance_latency_s)
    case = cfg.case or fsw_params_.guidance.case
    aero_aware = (cfg.aero == "tables") if cfg.aero_aware is None else cfg.aero_aware
    g = dataclasses.replace(fsw_params_.guidance, case=case, aero_aware=aero_aware)
    fsw_params_ = dataclasses.replace(fsw_params_, guidance=g)
    if solver is None:
        _problem, solver = make_guidance(case, g.nodes, aero_aware, g.tuned_scenario(scenario), vehicle, env,
                                         throttle_floor=g.throttle_floor)
    control = load_control()
    return FlightSoftware(fsw_params_, control, load_gains(control=control), vehicle, env, solver=solver,
                          clock=clock)


# ------------------------------------------------------------------------------------------------ guidance
def _slim(result):
    """The guidance result without its per-iteration history (only the last record is used on board)."""
    hist = getattr(result, "history", None)
    if hist:
        result.history = hist[-1:]
    return result


def _guidance_server(conn, solver, K, nice: int = 0):
    """Worker loop (process or thread): ``(x_now, q0_fixed, plan, elapsed, budget)`` -> ``(kind, payload, L)``.

    In a worker process ``nice`` lowers its scheduling priority below the control loop's (as a flight computer
    runs guidance below control)."""
    from gnc.guidance.reference import warm_start
    reset_scheduler()          # never real-time (this process or thread): the control loop may be, fork inherits it
    if threading.current_thread() is threading.main_thread():
        # a worker process: Ctrl-C / SIGTERM to the process group are for the node, which stops this worker
        # through the pipe (then terminate / kill) -- dying with the node made its last request a rejected
        # "worker lost" plan in the node's summary
        import signal
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    if nice:
        try:
            import os
            os.nice(nice)
        except OSError:   # pragma: no cover
            pass
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        x_now, q0_fixed, plan, elapsed, budget = msg
        t0 = time.perf_counter()
        try:
            ref = warm_start(*plan, elapsed, x_now, K) if plan is not None else None
            res = _slim(solver.solve(x_now, q0_fixed, reference=ref, budget_s=budget))
            out = ("ok", res, time.perf_counter() - t0)
        except Exception as exc:   # noqa: BLE001 -- reported to the flight software as a guidance exception
            out = ("error", f"{type(exc).__name__}: {exc}", time.perf_counter() - t0)
        try:
            conn.send(out)
        except (OSError, EOFError):
            return
        except Exception as exc:   # noqa: BLE001 -- e.g. a result that cannot be transferred
            try:
                conn.send(("error", f"result not transferable: {type(exc).__name__}: {exc}",
                           time.perf_counter() - t0))
            except Exception:      # noqa: BLE001
                return


class AsyncGuidanceWorker(GuidanceWorker):
    """:class:`flight_sw.guidance_task.GuidanceWorker` with the solve off the control thread.

    :meth:`request` takes the same decisions as the synchronous worker (:meth:`~GuidanceWorker.admit`: busy,
    late-in-plan, warm start from the active plan) and submits the job; :meth:`poll` (called by the node before
    every tick) hands a finished result to the same release and acceptance checks
    (:meth:`~GuidanceWorker.finish`, with the mission time of its arrival: a ``worst_case`` plan that arrives
    after its release time is ``late``).  ``mission_time()`` is the flight software's time.  The worker (process
    or thread) outlives the flight software it serves: :meth:`attach` hands it the next one's store."""

    def __init__(self, inner, mission_time, mode: str = "process", speed: float = 1.0, nice: int = 0):
        super().__init__(inner.solver, inner.params, inner.budget_s, inner.store, time.perf_counter)
        self.mission_time = mission_time
        self.speed = float(speed)
        self.mode = mode
        self.latencies_s: list[float] = []          # wall: submit -> result received
        self.solve_times_s: list[float] = []        # wall: inside the worker
        self.on_result = None                        # callback(info) (the node logs it like SIL)
        self._job = None
        parent, child = mp.Pipe(duplex=True)
        self._conn = parent
        K = int(self.solver.problem.K)
        if mode == "process":
            ctx = mp.get_context("fork")
            self._proc = ctx.Process(target=_guidance_server, args=(child, self.solver, K, int(nice)), daemon=True,
                                     name="fsw-guidance")
            self._proc.start()
            child.close()
        else:
            self._proc = threading.Thread(target=_guidance_server, args=(child, self.solver, K), daemon=True,
                                          name="fsw-guidance")
            self._proc.start()
        self._child = child

    def attach(self, inner, mission_time) -> None:
        """Serve another flight software of the same guidance problem (a new flight in the same process):
        its parameters, budget and plan store; per-flight statistics restart.  A job still running is dropped
        (its result is discarded when it comes back)."""
        self.params, self.budget_s, self.store = inner.params, inner.budget_s, inner.store
        self.mission_time = mission_time
        if self._job is not None:
            self._drain(self._job.budget_s * 3 + 30.0)
        self.requests, self.overruns = 0, 0
        self.skipped.clear()
        self.last_info, self.last_latency_s, self.max_latency_s = None, 0.0, 0.0
        self.latencies_s.clear()
        self.solve_times_s.clear()

    def _drain(self, timeout_s: float) -> None:
        if self._conn.poll(timeout_s):
            try:
                self._conn.recv()
            except (EOFError, OSError):
                pass
        self._job = None

    @property
    def busy(self) -> bool:
        return self._job is not None

    def request(self, t_req: float, x_now, latency_s: float | None = None, budget_s: float | None = None):
        job = self.admit(t_req, x_now, latency_s, budget_s)
        if job is None:
            return None
        job.t_submit = time.perf_counter()
        self._conn.send((job.x_now, job.q0_fixed, job.plan, job.elapsed_s, job.solve_budget_s))
        self._job = job
        if latency_s is not None:       # the initial plan: wait for it (bounded by the budget + margin)
            if not self._conn.poll(job.budget_s * 3 + 30.0):
                self._job = None
                return self.fail(job, time.perf_counter() - job.t_submit,
                                 "exception: TimeoutError: initial guidance did not answer")
            return self._receive()
        return None

    def wait_due(self, now: float) -> bool:
        """Verification mode: when the pending job's plan would be released by mission time ``now``
        (``t_req + worst_case_latency_s``), block until its result is in (bounded), as the in-process loop
        always has it by then.  True if it waited."""
        if self._job is None or self._job.latency_s is not None or self.params.latency != "worst_case":
            return False
        job = self._job
        if now + 1e-9 < job.info.request_t_s + self.params.worst_case_latency_s:
            return False
        self._conn.poll(job.budget_s * 3 + 30.0)
        return True

    def poll(self):
        """Hand a finished result to the plan store; returns its PlanInfo or None."""
        if self._job is None or not self._conn.poll():
            return None
        info = self._receive()
        if self.on_result is not None:
            self.on_result(info)
        return info

    def _receive(self):
        try:
            kind, payload, solve_s = self._conn.recv()
        except (EOFError, OSError) as exc:
            kind, payload, solve_s = "error", f"worker lost: {exc}", 0.0
        job, self._job = self._job, None
        L = time.perf_counter() - job.t_submit
        self.latencies_s.append(L)
        self.solve_times_s.append(solve_s)
        if kind != "ok":
            return self.fail(job, L, f"exception: {payload}")
        return self.finish(job, payload, L, speed=self.speed,
                           now_s=None if job.latency_s is not None else self.mission_time())

    def stats(self) -> dict:
        return {**super().stats(), "mode": self.mode, "pid": getattr(self._proc, "pid", None)}

    def close(self) -> None:
        try:
            self._conn.send(None)
        except (OSError, ValueError):
            pass
        if isinstance(self._proc, threading.Thread):
            self._proc.join(timeout=self.budget_s + 5.0)
        else:
            self._proc.join(timeout=2.0)
            if self._proc.is_alive():
                self._proc.terminate()
                self._proc.join(timeout=2.0)
            if self._proc.is_alive():   # pragma: no cover
                self._proc.kill()
                self._proc.join(timeout=2.0)
        for c in (self._conn, self._child):
            try:
                c.close()
            except OSError:
                pass


# ------------------------------------------------------------------------------------------------ node
def _stale(sample_arr: np.ndarray) -> np.ndarray:
    a = sample_arr.copy()
    a[15] = 0.0
    return a


class _Node:
    def __init__(self, cfg: FswNodeConfig):
        self.cfg = cfg
        self.fsw = None
        self.worker = None
        self.build()
        allowed = [cfg.plant] + ([cfg.ground] if cfg.ground is not None else [])
        self.ep = UdpEndpoint(cfg.bind, peer=cfg.plant, accept_apids=[APID.SENSOR, APID.GROUND_COMMAND],
                              allowed_sources=allowed, accept_late=False)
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
            # (scheduler tasks -> bound methods -> the flight software) that only a full collection frees, and
            # its telemetry buffer alone is 8.5 MB -- without this every flight of a soak kept one
            self.fsw = self.worker.on_result = None
            self.worker.store = None
            gc.collect()
            self.fsw = build_flight_software(self.cfg, solver=solver)
            fsw = self.fsw
            self.worker.attach(fsw.worker, lambda: fsw.t_s)
        else:
            if self.worker is not None:
                self.worker.close()
            self.fsw = build_flight_software(self.cfg)
            fsw = self.fsw
            self.worker = AsyncGuidanceWorker(fsw.worker, lambda: fsw.t_s, self.cfg.guidance, self.cfg.speed,
                                              self.cfg.guidance_nice)
        self.rate = fsw.scheduler.base_rate_hz
        self.period_wall = 1.0 / (self.rate * self.cfg.speed)
        self.worker.on_result = fsw._note_guidance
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

    def flight_record(self) -> dict:
        fs = self.fsw
        return {"flight": len(self.flights) + 1, "ticks": self.k, "mission_time_s": fs.t_s, "mode": fs.mode.label,
                "control_period_jitter": self._period_jitter(), "step_time": jitter_summary(self.step_times),
                "sensor_to_command": jitter_summary(self.response), "missed_ticks": self.n.get("missed_ticks", 0),
                "late_samples": self.n.get("late_samples", 0), "slow_ticks": len(self.slow_ticks),
                "cycle_slips": fs.scheduler.cycle_slips, "control_overruns": fs.scheduler.tasks[0].overruns,
                "guidance_updates": fs.store.activated, "guidance_rejected": fs.store.rejected,
                "guidance_latency": jitter_summary(self.worker.latencies_s)}

    def _period_jitter(self) -> dict:
        per = np.asarray(self.periods) * self.cfg.speed          # in mission seconds
        return jitter_summary(np.abs(per - 1.0 / self.rate) if per.size else per)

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

    def on_sample(self, s: SensorData, t_rx):
        if self.gap_open:
            self.gap_open = False
            self.gaps_s.append((t_rx if t_rx is not None else time.perf_counter()) - self.anchor[0])
        j = int(round(s.t_s * self.rate))
        if abs(j / self.rate - s.t_s) > 1e-6:
            self.n["off_grid_samples"] += 1
            return
        if j == 0 and self.k > 0 and self.cfg.multi_flight:
            self.new_flight()                 # the plant's next flight (its handshake sample)
        if self.k == 0 and j > 0 and not self.fsw.started:
            # a cold start mid-flight (this process was restarted): the mission clock is the plant's, the
            # flight software's initial-plan path runs on this sample (FlightSoftware.start)
            self.fsw.scheduler.tick_count = self.k = j
            self.cold_start_tick = j
            self.anchor = (time.perf_counter(), j)
        if j < self.k:
            self.n["late_samples"] += 1
            if len(self.late_log) < 20:
                self.late_log.append([s.t_s, self.k])
            return
        while self.k < j:                     # samples lost on the link: stale ticks keep the clock aligned
            self.n["missed_ticks"] += 1
            self.tick(_stale(self.last_arr) if self.last_arr is not None else _stale(s.to_array()))
        self.last_arr = s.to_array()
        self.tick(s, t_rx)

    def own_deadline(self) -> float:
        """Wall time after which the sample of tick ``k`` is overdue: the last real sample's answer +
        (k - its tick + grace) periods."""
        w, j = self.anchor
        return w + (self.k - j + self.cfg.grace) * self.period_wall

    def landed(self) -> bool:
        from flight_sw.modes import Mode
        return self.fsw.mode == Mode.TOUCHDOWN

    # ---------------------------------------------------------------------------------------- ground
    def send_telemetry(self, cmd, stale: bool = False):
        fsw = self.fsw
        from flight_sw.modes import Mode
        s = self.last_arr
        if s is None:
            return
        flags = 0
        if self.armed:
            flags |= TelemetryFlag.ARMED
        if self.aborted:
            flags |= TelemetryFlag.ABORTED
        if fsw.store.has_plan:
            flags |= TelemetryFlag.PLAN_VALID
        if stale:
            flags |= TelemetryFlag.SENSOR_STALE
        if self.worker.busy:
            flags |= TelemetryFlag.GUIDANCE_BUSY
        if fsw.mode == Mode.TOUCHDOWN:
            flags |= TelemetryFlag.TOUCHDOWN
        li = self.worker.last_info
        gstat = 0 if li is None else (1 if li.accepted else 2)
        t = fsw.t_s
        plan_age = t - fsw.store.active.t0_s if fsw.store.has_plan else -1.0
        rx = self.ep.receiver
        q = s[8:12] / np.linalg.norm(s[8:12])
        try:
            rec = Telemetry(t, int(fsw.mode), int(flags), self.scenario_id, gstat, fsw.store.activated & 0xFFFFFFFF,
                            fsw.scheduler.cycle_slips & 0xFFFFFFFF, rx.accepted["SENSOR"] & 0xFFFFFFFF,
                            rx.total_rejected & 0xFFFFFFFF, s[1], s[2:5], s[5:8], q, s[12:15], cmd.thrust_n,
                            cmd.gimbal_y_rad, cmd.gimbal_z_rad, cmd.fin_rad, plan_age,
                            self.worker.last_latency_s if li is not None else -1.0)
        except ValueError:
            self.n["telemetry_errors"] += 1
            return
        self.ep.send(rec, t, addr=self.cfg.ground)
        self.n["telemetry_sent"] += 1

    def on_ground(self, pkt, addr):
        c = pkt.payload
        if self.cfg.ground is None or (addr[0], addr[1]) != tuple(self.cfg.ground):
            self.n["ground_from_plant"] += 1       # a ground command from the plant's address: ignored
            return
        status = AckStatus.ACCEPTED
        if c.code == CommandCode.PING:
            pass
        elif c.code == CommandCode.ARM:
            if self.armed:
                status = AckStatus.REJECTED
            self.armed = True
        elif c.code == CommandCode.ABORT:
            from flight_sw.modes import Mode
            self.aborted = True
            self.fsw.modes.to(self.fsw.t_s, Mode.SAFE, "ground abort")
        elif c.code == CommandCode.SET_SCENARIO:
            names = case_names()
            if self.started:
                status = AckStatus.REJECTED
            elif not 0 <= c.scenario_id < len(names):
                status = AckStatus.INVALID
            else:
                self.cfg = dataclasses.replace(self.cfg, case=names[c.scenario_id])
                self.scenario_id = c.scenario_id
                self.build()
        self.n[f"ground_{c.code.name.lower()}"] += 1
        self.ep.send(CommandAck(c.code, status, c.token, pkt.time_s), self.fsw.t_s, addr=self.cfg.ground)

    # ---------------------------------------------------------------------------------------- summary
    def summary(self, stop_reason, wall_s):
        fsw = self.fsw
        fs = fsw.summary()
        flights = self.flights + [self.flight_record()] if self.cfg.multi_flight else []
        return {
            "node": "fsw", "stop_reason": stop_reason, "case": fsw.params.guidance.case,
            "rate_hz": self.rate, "speed": self.cfg.speed, "guidance_mode": self.cfg.guidance,
            "ticks": self.k, "mission_time_s": fsw.t_s, "wall_time_s": wall_s,
            "counters": dict(self.n),
            "sensor_gaps": {**jitter_summary(self.gaps_s), "count": len(self.gaps_s)},
            "control_period_jitter": self._period_jitter(),      # |interval of consecutive real ticks - period|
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
            "fsw": fs,
            "events": fsw.events[-200:],
        }

    def close(self):
        try:
            self.worker.close()
        finally:
            self.ep.close()


def run_fsw_node(cfg: FswNodeConfig | None = None, *, out_dir=None, ready_file=None) -> dict:
    """Run the node until the plant goes quiet, a signal, or the timeout; returns the summary."""
    cfg = cfg or FswNodeConfig()
    cfg.validate()
    node = _Node(cfg)
    realtime = set_realtime(cfg.rt_priority) if cfg.rt_priority else "off"
    wall0 = time.perf_counter()
    stop_reason = None
    try:
        write_ready(ready_file, {"node": "fsw", "address": format_addr(node.ep.address), "pid": _pid(),
                                 "guidance_pid": node.worker.stats()["pid"]})
        with StopFlag() as stop:
            t_end = wall0 + cfg.timeout_s
            t_first = wall0 + cfg.wait_first_s
            while True:
                now = time.perf_counter()
                if stop.stopped:
                    stop_reason = f"signal {stop.signal_name}"
                    break
                if now > t_end:
                    stop_reason = "timeout"
                    break
                if not node.started and now > t_first:
                    stop_reason = "no-sensor-data"
                    break
                if node.started and now - max(node.t_last_sensor_wall, node.t_last_tick_end) > cfg.idle_timeout_s:
                    stop_reason = "plant-quiet"
                    break
                # wait for traffic until the own-clock deadline of the next tick; once it has passed (the gap is
                # counted) just wait for the next packet -- never spin on a zero timeout through a gap (a lost
                # sample, a stall, the plant's end): that took a core from the guidance worker
                wait = 0.05
                if node.started and node.armed:
                    left = node.own_deadline() - now
                    if left > 0:
                        wait = min(left, 0.05)
                    elif not node.gap_open and not node.landed():
                        wait = 0.0                           # the deadline just passed: count the gap first
                got = node.ep.receive(wait)
                t_rx = time.perf_counter()
                samples = []
                for pkt, addr in got:
                    if pkt.apid == APID.GROUND_COMMAND:
                        node.on_ground(pkt, addr)
                    else:
                        samples.append(pkt.payload)
                        node.t_last_sensor_wall = t_rx
                if samples:
                    samples.sort(key=lambda s: s.t_s)
                    if not node.armed:
                        node.pending_sample = samples[-1]
                        continue
                    if not node.started:
                        node.started = True
                    if node.pending_sample is not None:
                        samples.insert(0, node.pending_sample)
                        node.pending_sample = None
                    for s in samples:
                        node.on_sample(s, t_rx)
                elif node.armed and node.pending_sample is not None:
                    s, node.pending_sample = node.pending_sample, None
                    node.started = True
                    node.t_last_sensor_wall = time.perf_counter()
                    node.on_sample(s, None)
                elif node.started and node.armed and not node.landed() and node.gap_open is False and \
                        time.perf_counter() > node.own_deadline():
                    node.gap_open = True                     # own clock: the next sample is overdue
                    node.n["sensor_gaps"] += 1
                if node.k == 1 and time.perf_counter() >= node.t_resend:
                    # only the handshake sample was answered and the next sample does not come: the answer
                    # (ACTUATOR(t = 0)) may be lost, and the plant's re-sent handshake copies are duplicates the
                    # receiver drops -- without this a lost first command stopped both nodes
                    node.ep.send(node.last_cmd, node.last_cmd.t_s)
                    node.n["handshake_answers_resent"] += 1
                    node.t_resend = time.perf_counter() + HANDSHAKE_RESEND_S / cfg.speed
                node.worker.poll()
        summary = node.summary(stop_reason, time.perf_counter() - wall0)
        summary["cpu_time_s"] = time.process_time()           # this process (the control loop), not the worker
        summary["realtime"] = realtime
    finally:
        node.close()
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "fsw_summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
        try:
            node.fsw.telemetry.to_csv(out / "fsw_telemetry.csv")
        except Exception:   # noqa: BLE001 -- artefact only
            pass
    return summary


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _pid() -> int:
    import os
    return os.getpid()
