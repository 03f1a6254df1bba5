"""The asynchronous guidance worker (flight_sw/guidance_async.py), with a scripted solver and plan store
(process and thread workers; bounded waits; no timing assertions); a worker process dies with its parent."""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from flight_sw.guidance_async import WATCHDOG_PERIOD_S, AsyncGuidanceWorker, die_with_parent


@dataclass
class Params:
    latency: str = "worst_case"
    worst_case_latency_s: float = 3.0
    no_replan_last_s: float = 10.0


class Problem:
    K = 5


class Result:
    def __init__(self, **kw):
        self.__dict__.update(kw)


class Unpicklable(Result):
    def __reduce__(self):
        raise TypeError("cannot pickle this")


class Solver:
    """Returns a result tagged with the request state; raises when x0[0] < 0; x0[0] == 0: untransferable."""
    problem = Problem()

    def solve(self, x0, q0_fixed=False, reference=None, budget_s=None):
        if x0[0] < 0:
            raise RuntimeError("scripted failure")
        cls = Unpicklable if x0[0] == 0 else Result
        return cls(status="converged", x0=np.array(x0), q0_fixed=q0_fixed, has_reference=reference is not None,
                   budget=budget_s, history=[1, 2, 3])


class Store:
    def __init__(self):
        self.has_pending = False
        self.has_plan = False
        self.offers, self.rejects = [], []
        self.rejections = Counter()

    def remaining_s(self, t):
        return 100.0

    def offer(self, result, x0, q0_fixed, info):
        self.offers.append((result, info))
        info.accepted = True
        self.has_pending = True
        return info

    def reject(self, info, reason):
        info.accepted, info.reason = False, reason
        self.rejects.append(info)
        return info


class Inner:
    def __init__(self):
        self.solver, self.params, self.budget_s, self.store = Solver(), Params(), 3.0, Store()


def wait_poll(w, timeout=20.0):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        info = w.poll()
        if info is not None:
            return info
        time.sleep(0.005)
    raise AssertionError("no guidance result")


@pytest.mark.parametrize("mode", ["thread", "process"])
def test_async_request_poll_release_and_busy(mode):
    inner = Inner()
    clock = {"t": 10.0}
    w = AsyncGuidanceWorker(inner, lambda: clock["t"], mode)
    try:
        x = np.arange(14.0) + 1.0
        assert w.request(10.0, x) is None and w.busy
        assert w.request(10.01, x) is None and w.skipped["busy"] == 1      # one job at a time
        seen = []
        w.on_result = seen.append
        info = wait_poll(w)
        assert info.accepted and info.release_t_s == 13.0 and seen == [info]
        res, _ = inner.store.offers[0]
        assert np.array_equal(res.x0, x) and res.budget == 3.0 and res.history == [3]   # slimmed history
        assert not w.busy and w.requests == 1 and len(w.latencies_s) == 1
        inner.store.has_pending = False
        # a result that comes back after its release time (mission clock moved past t_req + 3 s) is late
        assert w.request(20.0, x) is None
        clock["t"] = 23.5
        info = wait_poll(w)
        assert not info.accepted and info.reason.startswith("late")
        # an exception in the worker is a rejected plan, the worker survives it
        assert w.request(30.0, -x) is None
        clock["t"] = 30.1
        info = wait_poll(w)
        assert not info.accepted and "scripted failure" in info.reason
        if mode == "process":       # a result that cannot cross the pipe is reported, the worker survives
            assert w.request(35.0, np.zeros(14)) is None
            clock["t"] = 35.1
            info = wait_poll(w)
            assert not info.accepted and "not transferable" in info.reason
        assert w.request(40.0, x) is None
        clock["t"] = 40.1
        assert wait_poll(w).accepted
    finally:
        w.close()
    if mode == "process":
        assert not w._proc.is_alive()


def test_initial_request_waits_and_uses_its_latency_and_budget():
    inner = Inner()
    w = AsyncGuidanceWorker(inner, lambda: 0.0, "thread")
    try:
        info = w.request(0.0, np.ones(14), latency_s=0.0, budget_s=7.0)
        assert info is not None and info.accepted and info.release_t_s == 0.0
        assert inner.store.offers[0][0].budget == 7.0 and not w.busy
    finally:
        w.close()


_ORPHAN_PROBE = """
import sys, time
sys.path.insert(0, {here!r})
from test_guidance_async import Inner
from flight_sw.guidance_async import WATCHDOG_PERIOD_S, AsyncGuidanceWorker, die_with_parent
w = AsyncGuidanceWorker(Inner(), lambda: 0.0, "process")
print(w.stats()["pid"], flush=True)
time.sleep(60)
"""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc (Linux)")
def test_worker_process_dies_with_its_parent():
    """SIGKILL of the process that started a worker (no chance to stop it): the worker goes too, by the
    parent-death signal or, failing that, its watchdog on the parent pid."""
    here = str(Path(__file__).parent)
    parent = subprocess.Popen([sys.executable, "-c", _ORPHAN_PROBE.format(here=here)], stdout=subprocess.PIPE,
                              text=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    try:
        line = parent.stdout.readline()
        assert line.strip().isdigit(), line
        worker = int(line)
        assert _alive(worker)
        parent.send_signal(signal.SIGKILL)
        parent.wait(10.0)
        t_end = time.monotonic() + 10.0 * WATCHDOG_PERIOD_S + 5.0
        while _alive(worker) and time.monotonic() < t_end:
            time.sleep(0.05)
        assert not _alive(worker)
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait(5.0)


def test_die_with_parent_arms_the_signal_and_survives_a_living_parent():
    ok = {}

    def child(conn):
        conn.send(die_with_parent(os.getppid(), period_s=0.05))
        time.sleep(0.3)                       # the watchdog runs and finds the parent alive
        conn.send("alive")

    a, b = mp.get_context("fork").Pipe()
    p = mp.get_context("fork").Process(target=child, args=(b,))
    p.start()
    try:
        assert a.poll(20.0)
        ok["armed"] = a.recv()
        assert a.poll(20.0) and a.recv() == "alive"
    finally:
        p.join(10.0)
    assert p.exitcode == 0
    assert ok["armed"] is (sys.platform.startswith("linux"))
