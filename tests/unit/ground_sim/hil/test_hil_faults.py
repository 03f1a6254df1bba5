"""Fault profiles and the fault channel of the HIL proxy (socket-free, simulated time), plus one loopback run
of the proxy.  Statistical checks use fixed seeds and wide binomial bounds."""
from __future__ import annotations

import dataclasses
import math

import pytest

from flight_sw.hil import packets as P
from flight_sw.hil.link import LinkReceiver, UdpEndpoint
from gnc.config import ConfigError
from gnc.interfaces import ActuatorCommand, SensorData
from ground_sim.hil.faults import DirectionFaults, FaultChannel, FaultProfile, Window, list_profiles, load_profile
from ground_sim.hil.proxy import FaultProxy

DT = 0.01


def sensor(t):
    return SensorData(t, 14000.0, (1000.0, 0.0, 0.0), (-50.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))


def stream(n, t0=0.0):
    enc = P.PacketEncoder()
    return [enc.encode(sensor(t0 + k * DT), t0 + k * DT) for k in range(n)]


def run_channel(faults, n=2000, seed=1, tail_s=1.0):
    """Submit ``n`` packets at 100 Hz (simulated time), releasing after each; returns (channel, out)."""
    ch = FaultChannel("sensor", faults, seed, 1)
    out = []
    for k, data in enumerate(stream(n)):
        now = k * DT
        ch.submit(data, now)
        out += [(now, d) for d in ch.due(now)]
    end = n * DT + tail_s
    out += [(end, d) for d in ch.due(end)]
    return ch, out


def binom_ok(k, n, p, sigmas=5.0):
    sd = math.sqrt(n * p * (1 - p))
    return abs(k - n * p) <= sigmas * sd + 1


# ------------------------------------------------------------------------------------------------ profiles
def test_all_shipped_profiles_load():
    names = list_profiles()
    for required in ("none", "loss", "bursts", "corruption", "duplication", "reordering", "delay", "stall",
                     "restart", "fsw_restart"):
        assert required in names
    for n in names:
        p = load_profile(n)
        assert p.name == n
        assert (n in ("none", "fsw_restart")) == (not p.sensor.active and not p.command.active)
        assert (n == "fsw_restart") == p.restart.active


BAD_PROFILES = [
    ('[profile]\nname = "r"\n[profile.restart]\nprocess = "plant"\nat_s = 3.0\n', "plant restart is not meaningful"),
    ('[profile]\nname = "r"\n[profile.restart]\nprocess = "fsw"\nat_s = 0.0\n', "at_s"),
    ("[profile]\nname='x'\n[profile.sensor]\nloss_probability = 1.5\n",
     r"bad\.toml.*profile\.sensor.*loss_probability"),
    ("[profile]\nname='x'\n[profile.command]\nlos_probability = 0.1\n", "unknown field"),
    ("[profile]\nname='x'\n[profile.sensor]\nstalls = [{at_s = 1.0, duration_s = 0.0}]\n", "duration_s"),
]


def test_process_restart_field():
    p = load_profile("fsw_restart")
    assert (p.restart.process, p.restart.at_s) == ("fsw", 40.0)


@pytest.mark.parametrize("text, match", BAD_PROFILES)
def test_profile_errors_name_file_and_field(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_profile(f)


def test_shipped_profile_lookup():
    with pytest.raises(ConfigError, match="no shipped profile"):
        load_profile("does-not-exist")
    assert load_profile("loss", seed=42).seed == 42


# ------------------------------------------------------------------------------------------------ channel
def test_none_is_a_plain_wire():
    ch, out = run_channel(DirectionFaults(), n=300)
    assert [d for _, d in out] == stream(300)
    assert all(t == k * DT for k, (t, _) in enumerate(out))      # released at once
    r = ch.report()
    assert r["received"] == r["sent"] == 300 and r["dropped"] == 0 and r["delayed"] == 0


def test_loss_is_seeded_reproducible_and_near_its_rate():
    f = DirectionFaults(loss_probability=0.05)
    ch1, out1 = run_channel(f, seed=7)
    ch2, out2 = run_channel(f, seed=7)
    ch3, out3 = run_channel(f, seed=8)
    assert out1 == out2 and out1 != out3
    r = ch1.report()
    assert r["dropped"] == r["dropped_random"] == 2000 - r["sent"]
    assert binom_ok(r["dropped"], 2000, 0.05)
    # the receiver sees exactly the proxy's drops as sequence gaps (no other loss on this wire)
    rx = LinkReceiver([P.APID.SENSOR])
    for _, d in out1:
        rx.process(d, ("127.0.0.1", 1))
    seqs = [P.decode(d).seq for _, d in out1]
    dropped_tail = 1999 - seqs[-1]           # drops after the last delivered packet are invisible
    assert rx.lost + dropped_tail == r["dropped"]


def test_bursts_drop_runs_of_the_configured_length():
    f = DirectionFaults(burst_probability=0.01, burst_length_min=3, burst_length_max=6)
    ch, out = run_channel(f, n=3000)
    seqs = [P.decode(d).seq for _, d in out]
    gaps = [b - a - 1 for a, b in zip(seqs, seqs[1:]) if b - a > 1]
    assert gaps and all(3 <= g for g in gaps)
    # back-to-back bursts can merge; a single burst is at most 6 long
    assert sum(gaps) + (2999 - seqs[-1]) + seqs[0] == ch.report()["dropped_burst"]
    assert any(g <= 6 for g in gaps)


def test_corruption_flips_exact_bits_and_the_crc_catches_it():
    f = DirectionFaults(corrupt_probability=0.1, corrupt_bits=3)
    ch, out = run_channel(f, n=1000)
    orig = stream(1000)
    bad = 0
    for (_, d), o in zip(out, orig):
        diff = sum(bin(a ^ b).count("1") for a, b in zip(d, o))
        assert diff in (0, 3)
        if diff:
            bad += 1
            with pytest.raises(P.PacketError):
                P.decode(d)
    assert bad == ch.report()["corrupted"] and binom_ok(bad, 1000, 0.1)


def test_duplication_and_receiver_counts_agree():
    f = DirectionFaults(duplicate_probability=0.05)
    ch, out = run_channel(f, n=1000)
    r = ch.report()
    assert len(out) == 1000 + r["duplicated"] and binom_ok(r["duplicated"], 1000, 0.05)
    rx = LinkReceiver([P.APID.SENSOR])
    for _, d in out:
        rx.process(d, ("127.0.0.1", 1))
    assert rx.rejected["duplicate"] == r["duplicated"] and rx.accepted["SENSOR"] == 1000


def test_reordering_swaps_neighbours_and_receiver_counts_agree():
    f = DirectionFaults(reorder_probability=0.05)
    ch, out = run_channel(f, n=1000)
    r = ch.report()
    seqs = [P.decode(d).seq for _, d in out]
    assert sorted(seqs) == list(range(1000))
    assert r["reordered"] > 0 and r["reordered"] + r["reorder_expired"] <= 1000
    rx = LinkReceiver([P.APID.SENSOR], accept_late=True)
    for _, d in out:
        rx.process(d, ("127.0.0.1", 1))
    assert rx.rejected["reordered"] == r["reordered"] and rx.lost == 0


def test_delay_and_jitter_bounds_and_order():
    f = DirectionFaults(delay_s=0.02, jitter_s=0.015)
    ch = FaultChannel("x", f, 3, 1)
    data = stream(500)
    released = []
    t = 0.0
    k = 0
    while len(released) < 500 and t < 20.0:          # 1 ms simulated polling
        if k < 500 and t >= k * DT - 1e-12:
            ch.submit(data[k], k * DT)
            k += 1
        released += [(t, d) for d in ch.due(t)]
        t = round(t + 0.001, 6)
    assert [d for _, d in released] == data          # order preserved
    lat = [rt - i * DT for i, (rt, _) in enumerate(released)]
    assert min(lat) >= 0.005 - 1e-9 and max(lat) <= 0.035 + 0.001 + DT
    assert ch.report()["delayed"] == 500


def test_stall_hold_and_drop():
    w = (Window(1.0, 0.2),)
    ch, out = run_channel(DirectionFaults(stalls=w, stall_mode="hold"), n=300)
    assert not any(1.0 <= t < 1.2 for t, _ in out)
    assert [d for _, d in out] == stream(300)           # nothing lost
    assert ch.report()["stalled"] == 20
    ch, out = run_channel(DirectionFaults(stalls=w, stall_mode="drop"), n=300)
    assert len(out) == 280 and ch.report()["dropped_stall"] == 20


def test_restart_renumbers_and_the_receiver_resyncs():
    f = DirectionFaults(restarts=(Window(2.0, 0.15),))
    ch, out = run_channel(f, n=600)
    r = ch.report()
    assert r["dropped_restart"] == 15 and r["renumbered"] == 600 - 215
    seqs = [P.decode(d).seq for _, d in out]           # CRC recomputed: all still valid
    assert seqs[:200] == list(range(200)) and seqs[200:] == list(range(600 - 215))
    rx = LinkReceiver([P.APID.SENSOR], resync_after=8)
    for _, d in out:
        rx.process(d, ("127.0.0.1", 1))
    assert rx.resyncs == 1
    assert rx.rejected["duplicate"] + rx.rejected["stale"] == 7
    assert rx.accepted["SENSOR"] == 600 - 15 - 7


# ------------------------------------------------------------------------------------------------ sockets
def test_proxy_forwards_both_ways_over_loopback():
    plant = UdpEndpoint(accept_apids=[P.APID.ACTUATOR], allowed_sources=None)
    fsw = UdpEndpoint(accept_apids=[P.APID.SENSOR], allowed_sources=None)
    prof = FaultProfile("dup", seed=1, sensor=DirectionFaults(duplicate_probability=0.5))
    proxy = FaultProxy(prof, plant.address, fsw.address)
    try:
        a = proxy.addresses
        for k in range(30):
            plant.send(sensor(k * DT), k * DT, addr=a["plant_side"])
            fsw.send(ActuatorCommand(k * DT, 1e5), k * DT, addr=a["fsw_side"])
        with UdpEndpoint() as intruder:
            intruder.send(sensor(0.0), 0.0, addr=a["plant_side"])
            for _ in range(100):                     # bounded: at most 100 rounds of <= 20 ms
                proxy.step(0.02)
                fsw.poll()
                plant.poll()
                if fsw.receiver.datagrams >= 30 + proxy.sensor.stats["duplicated"] and \
                        plant.receiver.datagrams >= 30 and proxy.foreign == 1:
                    break
        rep = proxy.report()
        assert rep["foreign"] == 1
        assert rep["plant_to_fsw"]["received"] == 30 and rep["fsw_to_plant"]["sent"] == 30
        assert fsw.receiver.accepted["SENSOR"] == 30
        assert fsw.receiver.rejected["duplicate"] == rep["plant_to_fsw"]["duplicated"] > 0
        assert plant.receiver.accepted["ACTUATOR"] == 30
    finally:
        proxy.close()
        plant.close()
        fsw.close()


def test_profile_dataclass_defaults_are_no_faults():
    assert not FaultProfile("x").sensor.active
    assert dataclasses.replace(DirectionFaults(), delay_s=0.001).active


def test_windows_count_from_the_channel_origin():
    f = DirectionFaults(stalls=(Window(1.0, 0.2),), stall_mode="drop")
    ch = FaultChannel("x", f, 0, 1)
    ch.origin = None                       # the flight has not started: no window is active
    ch.submit(b"a" * 20, 1.1)
    ch.origin = 5.0                        # the flight started at channel time 5 s
    for t in (5.9, 6.05, 6.15, 6.25):
        ch.submit(b"b" * 20, t)
    r = ch.report()
    assert r["dropped_stall"] == 2 and len(ch.due(10.0)) == 3
