"""Small process helpers shared by the HIL nodes (flight software, plant, proxy): addresses, default ports,
stop signals, ready files, real-time pacing and jitter statistics.  Standard library + numpy only."""
from __future__ import annotations

import json
import math
import os
import signal
import time
from pathlib import Path

import numpy as np

from flight_sw.hil.link import LinkError, check_address

__all__ = ["DEFAULT_PORTS", "parse_addr", "format_addr", "StopFlag", "write_ready", "read_ready",
           "jitter_summary", "sleep_until", "LOOPBACK", "set_realtime", "reset_scheduler"]

LOOPBACK = "127.0.0.1"
# default UDP ports of a stand-alone bench (``rlv hil run`` picks free ports instead)
DEFAULT_PORTS = {"plant": 47100, "fsw": 47101, "proxy_plant": 47110, "proxy_fsw": 47111, "ground": 47120}


def parse_addr(text: str, what: str = "address") -> tuple[str, int]:
    """``"127.0.0.1:47100"`` (or ``":47100"`` / ``"47100"`` for loopback) -> ``("127.0.0.1", 47100)``."""
    if isinstance(text, tuple):
        return check_address(text, what)
    s = str(text).strip()
    host, sep, port = s.rpartition(":")
    if not sep:
        host, port = LOOPBACK, s
    try:
        p = int(port)
    except ValueError:
        raise LinkError(f"{what}: expected HOST:PORT, got {text!r}") from None
    return check_address((host or LOOPBACK, p), what)


def format_addr(addr) -> str:
    return f"{addr[0]}:{addr[1]}"


class StopFlag:
    """Sets ``stopped`` (and ``signal_name``) on SIGINT / SIGTERM while installed (a context manager)."""

    def __init__(self):
        self.stopped = False
        self.signal_name = None
        self._old = {}

    def _handler(self, signum, frame):  # noqa: ARG002
        self.stopped = True
        self.signal_name = signal.Signals(signum).name

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[s] = signal.signal(s, self._handler)
            except ValueError:   # not the main thread: leave the handlers alone
                pass
        return self

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old.clear()


def write_ready(path, info: dict) -> None:
    """Write ``info`` as JSON atomically (``path.tmp`` then rename) so a reader never sees half a file."""
    if path is None:
        return
    p = Path(path)
    tmp = p.with_name(p.name + f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(info))
    os.replace(tmp, p)


def read_ready(path) -> dict | None:
    p = Path(path)
    if not p.is_file():
        return None
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return None


def jitter_summary(samples_s) -> dict:
    """p50 / p99 / max / mean of a sample of delays in seconds, reported in ms (``None`` when empty)."""
    a = np.asarray(samples_s, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"n": 0, "p50_ms": None, "p99_ms": None, "max_ms": None, "mean_ms": None}
    return {"n": int(a.size), "p50_ms": 1e3 * float(np.percentile(a, 50)), "p99_ms": 1e3 * float(np.percentile(a, 99)),
            "max_ms": 1e3 * float(a.max()), "mean_ms": 1e3 * float(a.mean())}


def sleep_until(deadline: float, clock=time.monotonic, wait=None) -> float:
    """Sleep until ``clock() >= deadline``; ``wait(timeout)`` (e.g. a socket select) is used instead of
    ``time.sleep`` when given, and may return early (the caller then handles its traffic and calls again).
    Returns the time left (<= 0 when the deadline has passed)."""
    left = deadline - clock()
    if left > 0:
        if wait is None:
            time.sleep(left)
        else:
            wait(left)
        left = deadline - clock()
    return left


def finite_or_none(x):
    return None if x is None or not math.isfinite(x) else float(x)


def set_realtime(priority: int) -> str:
    """Run the calling thread under ``SCHED_FIFO`` at ``priority`` (1..99), as a HIL rig runs its control loops;
    returns what happened (``"SCHED_FIFO <p>"`` or ``"refused: <reason>"`` -- it needs CAP_SYS_NICE).  The
    loops block in ``select`` between ticks, and the kernel's RT throttling (``sched_rt_runtime_us``) keeps a
    share of every core for ordinary processes."""
    if not 1 <= int(priority) <= 99:
        raise ValueError(f"realtime priority must be in [1, 99], got {priority!r}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except (OSError, AttributeError) as exc:
        return f"refused: {exc}"
    return f"SCHED_FIFO {int(priority)}"


def reset_scheduler() -> None:
    """Back to ``SCHED_OTHER`` (a process forked from a real-time loop, e.g. the guidance worker)."""
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (OSError, AttributeError):   # pragma: no cover
        pass
