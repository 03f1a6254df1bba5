"""The HIL flight-software node (flight_sw/hil/fsw_node.py): time tags checked against the mission and the
node's own clock, bounded catch-up, resources opened in order and closed on every exit path."""
from __future__ import annotations

import multiprocessing as mp
import socket
import threading

import numpy as np
import pytest

from flight_sw.hil.fsw_node import FswNodeConfig, run_fsw_node, stale_sample
from flight_sw.hil.link import LinkError
from flight_sw.hil.runtime import LOOPBACK
from gnc.control.layout import S_VALID
from node_harness import NodeHarness


@pytest.fixture
def harness():
    h = NodeHarness()
    try:
        h.feed(h.datagram(0.0))                    # the handshake sample: initial plan, tick 0
        assert h.node.k == 1 and h.node.fsw.started
        yield h
    finally:
        h.close()


def test_stale_sample_and_config_checks():
    a = np.arange(16.0)
    a[S_VALID] = 1.0
    s = stale_sample(a)
    assert s[S_VALID] == 0.0 and a[S_VALID] == 1.0 and np.array_equal(s[:S_VALID], a[:S_VALID])
    with pytest.raises(ValueError, match="guidance"):
        FswNodeConfig(guidance="gpu").validate()
    with pytest.raises(ValueError, match="unknown guidance case"):
        FswNodeConfig(case="NoSuchCase").validate()
    with pytest.raises(ValueError, match="guidance_nice"):
        FswNodeConfig(guidance_nice=40).validate()
    with pytest.raises(ValueError, match="mission_max_s"):
        FswNodeConfig(mission_max_s=float("inf")).validate()
    with pytest.raises(ValueError, match="max_catch_up_ticks"):
        FswNodeConfig(max_catch_up_ticks=0).validate()


BAD_TAGS = [(1.0e5, "out_of_mission_samples"), (1.0e12, "out_of_mission_samples"), (-0.5, "out_of_mission_samples"),
            (250.0, "far_future_samples"), (0.0155, "off_grid_samples")]


def test_a_bad_time_tag_runs_no_tick_and_is_counted_by_reason(harness):
    node = harness.node
    for t_s, reason in BAD_TAGS:
        k, before = node.k, node.n[reason]
        assert harness.feed(harness.datagram(t_s)) is not None       # a valid packet ...
        assert node.k == k and node.n[reason] == before + 1          # ... whose tag is refused
        harness.feed(harness.datagram(k / node.rate))                # and the flight goes on
        assert node.k == k + 1
    assert node.n.get("missed_ticks", 0) == 0


def test_late_and_far_past_samples(harness):
    node = harness.node
    for i in range(1, 80):
        harness.feed(harness.datagram(i / node.rate))
    assert node.k == 80
    harness.feed(harness.datagram(70 / node.rate, header_t_s=1.0))   # 10 ticks behind: late
    harness.feed(harness.datagram(5 / node.rate, header_t_s=1.1))    # 75 behind (cap 50): far past
    assert node.n["late_samples"] == 1 and node.n["far_past_samples"] == 1 and node.k == 80


def test_catch_up_is_bounded_and_the_rest_of_a_long_gap_is_skipped(harness):
    node = harness.node
    node.anchor = (node.anchor[0] - 2.0, node.anchor[1])   # the own clock counted 2 s (200 ticks) of silence
    j = 1 + 180
    harness.feed(harness.datagram(j / node.rate))
    assert node.n["missed_ticks"] == 50 and node.n["clock_jumps"] == 1 and node.n["skipped_ticks"] == 130
    assert node.k == j + 1 and node.fsw.scheduler.tick_count == j + 1
    assert node.fsw.t_s == pytest.approx((j + 1) / node.rate)


def test_port_in_use_fails_before_any_worker_starts():
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind((LOOPBACK, 0))
    port = taken.getsockname()[1]
    threads = set(threading.enumerate())
    try:
        with pytest.raises(LinkError, match=f"cannot bind UDP {LOOPBACK}:{port}"):
            run_fsw_node(FswNodeConfig(bind=(LOOPBACK, port), guidance="process", timeout_s=5.0))
    finally:
        taken.close()
    assert mp.active_children() == [] and set(threading.enumerate()) <= threads
