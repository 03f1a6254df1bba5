"""The guidance solve off the control thread: :class:`AsyncGuidanceWorker`, a drop-in for
:class:`flight_sw.guidance_task.GuidanceWorker` whose solves run in a worker process (default) or thread
(:func:`guidance_server`).

The request is taken on the control tick exactly as by the synchronous worker (same state, same warm start,
same admission decisions); the result comes back asynchronously, is handed to the same release and plan-store
acceptance checks by :meth:`AsyncGuidanceWorker.poll` (called before every tick) and then to the public result
hook :attr:`AsyncGuidanceWorker.on_result` (e.g. :meth:`flight_sw.fsw.FlightSoftware.note_guidance`).  Release
time as configured (``worst_case``: ``t_req + worst_case_latency_s``, a result later than that -- in mission time
-- is rejected ``late``; ``measured``: the mission time at which it arrived).

A worker process never outlives the process that started it: the Linux parent-death signal
(``prctl(PR_SET_PDEATHSIG, SIGKILL)``) plus a watchdog thread on the parent's pid as a fallback
(:func:`die_with_parent`; tests/unit/flight_sw/test_guidance_async.py::test_worker_process_dies_with_its_parent).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time

from flight_sw.guidance_task import GuidanceWorker
from flight_sw.hil.runtime import reset_scheduler

__all__ = ["AsyncGuidanceWorker", "guidance_server", "pipe_messages", "slim_result", "die_with_parent",
           "WATCHDOG_PERIOD_S"]

#: s between two checks of the parent's pid by a worker process's watchdog
WATCHDOG_PERIOD_S = 0.5
_PR_SET_PDEATHSIG = 1      # linux/prctl.h


def die_with_parent(parent_pid: int, period_s: float = WATCHDOG_PERIOD_S) -> bool:
    """Make this process end when ``parent_pid`` does: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (Linux, through
    ctypes) and, on every platform, a daemon thread that exits the process once its parent pid is no longer
    ``parent_pid`` (re-parented: the parent died, perhaps before the prctl took effect).

    Parameters
    ----------
    parent_pid : the pid this process must not outlive
    period_s : watchdog period (s)

    Returns
    -------
    True if the parent-death signal was set (False: the watchdog alone guards)
    """
    armed = False
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):   # not Linux / no libc prctl: the watchdog alone
        armed = False
    if os.getppid() != parent_pid:      # the parent is already gone
        os._exit(0)

    def watch():
        while True:
            time.sleep(period_s)
            if os.getppid() != parent_pid:
                os._exit(0)

    threading.Thread(target=watch, daemon=True, name="fsw-guidance-watchdog").start()
    return armed


def slim_result(result):
    """The guidance result without its per-iteration history (only the last record is used on board)."""
    hist = getattr(result, "history", None)
    if hist:
        result.history = hist[-1:]
    return result


def pipe_messages(conn):
    """The messages arriving on ``conn`` until it closes or the stop message ``None`` comes."""
    try:
        yield from iter(conn.recv, None)
    except (EOFError, OSError):
        return


def guidance_server(conn, solver, K, nice: int = 0, parent_pid: int | None = None):
    """Worker loop (process or thread): ``(x_now, q0_fixed, plan, elapsed, budget, engine)`` -> ``(kind,
    payload, L)`` (``engine``: the engine's state for :class:`flight_sw.engine_plan.EngineAwareGuidance`).

    In a worker process ``nice`` lowers its scheduling priority below the control loop's (as a flight computer
    runs guidance below control), and the process dies with ``parent_pid`` (:func:`die_with_parent`)."""
    from gnc.guidance.reference import warm_start
    reset_scheduler()          # never real-time (this process or thread): the control loop may be, fork inherits it
    if threading.current_thread() is threading.main_thread():
        if parent_pid is not None:
            die_with_parent(parent_pid)
        # a worker process ignores the process group's SIGINT / SIGTERM: they are for the node, which stops
        # this worker through the pipe (then terminate / kill), so its last request is answered, not lost
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    if nice:
        try:
            os.nice(nice)
        except OSError:   # pragma: no cover
            pass
    for msg in pipe_messages(conn):
        x_now, q0_fixed, plan, elapsed, budget, *engine = msg
        if hasattr(solver, "engine"):     # flight_sw.engine_plan.EngineAwareGuidance: the engine's state
            solver.engine = engine[0] if engine else None
        t0 = time.perf_counter()
        try:
            ref = warm_start(*plan, elapsed, x_now, K) if plan is not None else None
            res = slim_result(solver.solve(x_now, q0_fixed, reference=ref, budget_s=budget))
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
            self._proc = ctx.Process(target=guidance_server, args=(child, self.solver, K, int(nice), os.getpid()),
                                     daemon=True, name="fsw-guidance")
            self._proc.start()
            child.close()
        else:
            self._proc = threading.Thread(target=guidance_server, args=(child, self.solver, K), daemon=True,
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
        self._conn.send((job.x_now, job.q0_fixed, job.plan, job.elapsed_s, job.solve_budget_s,
                         getattr(self.solver, "engine", None)))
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
