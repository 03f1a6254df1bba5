"""Memory sampling helpers of the HIL soak (``ground_sim.hil.soak``): /proc readings of this process and its
children, the linear fit."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from ground_sim.hil.soak import MemorySampler, child_pids, fit_slope, rss_mb


def test_rss_of_this_process_and_of_a_missing_one():
    mb = rss_mb(os.getpid())
    assert mb is not None and mb > 1.0
    big = np.ones(50_000_000 // 8)            # 50 MB touched
    assert rss_mb(os.getpid()) > mb + 30.0
    del big
    assert rss_mb(2 ** 22 + 12345) is None    # above the default pid_max: no such process


def test_children_are_found_and_sampled_as_guidance():
    p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        assert p.pid in child_pids(os.getpid())
        s = MemorySampler()
        s.sample(100.0, {"fsw": os.getpid()})
        s.sample(101.5, {"fsw": os.getpid()})
        assert s.names() == ["fsw", "guidance"]
        t, y = s.series("guidance")
        assert t == [0.0, 1.5] and all(v > 0 for v in y)
    finally:
        p.kill()
        p.wait()


def test_fit_slope():
    t = np.arange(0.0, 600.0, 2.0)
    r = fit_slope(t, 100.0 + 0.5 * t / 60.0)
    assert r["slope_mb_per_min"] == pytest.approx(0.5) and r["start_mb"] == 100.0
    assert r["max_mb"] == pytest.approx(100.0 + 0.5 * 598 / 60) and r["span_min"] == pytest.approx(598 / 60)
    assert fit_slope([0.0, 1.0], [1.0, 2.0])["slope_mb_per_min"] is None
    assert fit_slope([], [])["n"] == 0


def test_realtime_priority_range_and_reset():
    from flight_sw.hil.runtime import reset_scheduler, set_realtime
    with pytest.raises(ValueError, match="priority"):
        set_realtime(0)
    with pytest.raises(ValueError, match="priority"):
        set_realtime(100)
    reset_scheduler()                          # already time-shared: a no-op
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
