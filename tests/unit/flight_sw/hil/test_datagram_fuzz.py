"""Datagram fuzz (seeded random): random bytes and mutated valid packets at the link codec
(flight_sw.hil.link.LinkReceiver) and at the flight-software node's receive path (receiver + dispatch step).
Each datagram is rejected by a reason or handled: never an exception, never an unbounded run of ticks, and the
whole suite finishes within its timeout (a hang fails it)."""
from __future__ import annotations

import random
import struct
import threading

from flight_sw.hil import packets as P
from flight_sw.hil.link import LinkReceiver
from gnc.interfaces import ActuatorCommand, SensorData
from node_harness import NodeHarness

SEED = 20261217
HANG_TIMEOUT_S = 120.0


def _records(rng):
    s = SensorData(rng.uniform(0, 100), rng.uniform(1, 2e4), (rng.uniform(-1e4, 3e4), 0.0, 1.0), (-800.0, 0.0, 9.0),
                   (0.0, 0.0, 0.0, 1.0), (0.0, 0.1, 0.0), rng.random() < 0.8)
    a = ActuatorCommand(rng.uniform(0, 100), rng.uniform(0, 8e5), 0.01, -0.02, (0.1, 0.0, -0.1, 0.2))
    g = P.GroundCommand(P.CommandCode.SET_SCENARIO, rng.randrange(256), rng.randrange(1 << 32))
    k = P.CommandAck(P.CommandCode.PING, P.AckStatus.ACCEPTED, rng.randrange(1 << 32), rng.uniform(-1, 1))
    return [s, a, g, k]


def _recrc(buf: bytes) -> bytes:
    body = buf[:-P.CRC_SIZE]
    return body + struct.pack(">H", P.crc16_ccitt(body))


def mutate(rng, data: bytes) -> bytes:
    """One mutation of a valid datagram (the CRC recomputed half of the time, so the payload checks are
    reached too)."""
    b = bytearray(data)
    op = rng.randrange(7)
    if op == 0:                                            # bit flips
        for _ in range(rng.randint(1, 8)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
    elif op == 1:                                          # truncation
        b = b[:rng.randrange(len(b))]
    elif op == 2:                                          # extension
        b += bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
    elif op == 3:                                          # a header word replaced
        i = rng.randrange(3) * 2
        b[i:i + 2] = struct.pack(">H", rng.randrange(1 << 16))
    elif op == 4:                                          # the time tag: nan, inf, huge, negative, random
        t = rng.choice([float("nan"), float("inf"), -float("inf"), 1e300, -1e5, rng.uniform(-1e6, 1e6)])
        b[P.HEADER_SIZE:P.HEADER_SIZE + 8] = struct.pack(">d", t)
    elif op == 5:                                          # a payload float: nan / inf / huge / garbage
        n = (len(b) - P.HEADER_SIZE - P.TIME_TAG_SIZE - P.CRC_SIZE) // 8
        if n > 0:
            i = P.HEADER_SIZE + P.TIME_TAG_SIZE + 8 * rng.randrange(n)
            b[i:i + 8] = struct.pack(">d", rng.choice([float("nan"), float("inf"), 1e308, -0.0, 2.0, -1.0]))
    else:                                                  # random bytes in the payload
        for _ in range(rng.randint(1, 16)):
            b[rng.randrange(len(b))] = rng.randrange(256)
    out = bytes(b)
    if len(out) > P.CRC_SIZE and rng.random() < 0.5:
        out = _recrc(out)
    return out


def fuzz_datagrams(rng, n: int):
    enc = P.PacketEncoder()
    for i in range(n):
        r = rng.random()
        if r < 0.15:
            yield bytes(rng.randrange(256) for _ in range(rng.randrange(P.MAX_PACKET_SIZE + 80)))
        else:
            rec = rng.choice(_records(rng))
            data = enc.encode(rec, rng.uniform(0.0, 100.0))
            yield data if r < 0.25 else mutate(rng, data)


def _bounded(fn):
    """Run ``fn`` in a thread; fail if it raises or does not finish within HANG_TIMEOUT_S."""
    err = []

    def run():
        try:
            fn()
        except BaseException as exc:    # noqa: BLE001 -- reported by the test
            err.append(exc)

    th = threading.Thread(target=run, daemon=True)
    th.start()
    th.join(HANG_TIMEOUT_S)
    assert not th.is_alive(), "fuzz run did not finish (a hang)"
    if err:
        raise err[0]


def test_codec_rejects_every_bad_datagram_by_reason():
    rng = random.Random(SEED)
    apids = [P.APID.SENSOR, P.APID.ACTUATOR, P.APID.GROUND_COMMAND, P.APID.COMMAND_ACK]
    rx = LinkReceiver(apids[:3], allowed_sources=[("127.0.0.1", 0)])
    n = 4000

    def run():
        for i, d in enumerate(fuzz_datagrams(rng, n)):
            out = rx.process(d, ("127.0.0.1", 1000 + (i % 3)) if i % 97 else ("10.0.0.1", 5))
            assert out is None or isinstance(out, P.Packet)

    _bounded(run)
    st = rx.stats()
    assert st["internal_errors"] == 0
    assert st["datagrams"] == n == st["accepted_total"] + st["rejected_total"]
    hit = {r for r, c in st["rejected"].items() if c}
    assert {"short", "long", "bad_crc", "bad_version", "unknown_apid", "bad_length_field", "non_finite",
            "wrong_apid", "wrong_source"} <= hit, hit
    assert st["accepted_total"] > 0


def test_fsw_node_receive_path_survives_fuzzed_datagrams():
    rng = random.Random(SEED + 1)
    h = NodeHarness(max_catch_up_ticks=20)
    node = h.node
    counts = {"sensor_accepted": 0}

    def run():
        h.feed(h.datagram(0.0))                                  # the handshake: the flight starts
        for i, d in enumerate(fuzz_datagrams(rng, 1200)):
            if i % 4 == 0:                                       # a valid SENSOR packet, its time tag fuzzed
                k = node.k
                t = rng.choice([k / node.rate, (k + rng.randint(1, 40)) / node.rate, (k - rng.randint(1, 90)) / 100,
                                rng.uniform(-10, 1e6), 1e5, 1e12, (k + 0.37) / node.rate, 0.0])
                d = h.datagram(t)
            k0, stale0, steps0 = node.k, node.n["missed_ticks"], len(node.step_times)
            pkt = h.feed(d)
            steps = len(node.step_times) - steps0                # flight-software ticks this datagram ran
            if pkt is not None and pkt.apid == P.APID.SENSOR:
                counts["sensor_accepted"] += 1
                assert node.n["missed_ticks"] - stale0 <= node.cfg.max_catch_up_ticks     # bounded catch-up
                assert steps <= node.cfg.max_catch_up_ticks + 1
            else:
                assert node.k == k0 and steps == 0               # nothing else runs a tick
        k = node.k
        h.feed(h.datagram(k / node.rate))                        # the flight software still flies
        assert node.k == k + 1

    try:
        _bounded(run)
        st = node.ep.receiver.stats()
        assert st["internal_errors"] == 0 and st["datagrams"] == st["accepted_total"] + st["rejected_total"]
        refused = sum(node.n[r] for r in ("out_of_mission_samples", "far_future_samples", "off_grid_samples",
                                           "late_samples", "far_past_samples"))
        assert refused > 0 and counts["sensor_accepted"] > refused
        assert node.fsw.summary()["task_errors"] == {}
    finally:
        h.close()
