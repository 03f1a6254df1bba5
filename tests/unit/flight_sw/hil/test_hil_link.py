"""HIL link: sequence tracking, receiver validation per reason, loopback UDP endpoints, fuzzing.

Socket tests bind 127.0.0.1 only, use few packets and bounded waits (no timing assertions)."""
from __future__ import annotations

import math
import random
import struct

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from flight_sw.hil import packets as P
from flight_sw.hil.link import LinkError, LinkReceiver, SequenceTracker, UdpEndpoint, check_address
from flight_sw.hil.packets import APID, CommandCode, GroundCommand, Reason, encode, frame
from gnc.interfaces import ActuatorCommand, SensorData

SRC = ("127.0.0.1", 40000)


def sensor(t=0.0):
    return SensorData(t, 14000.0, (25000.0, 0.0, -15000.0), (-850.0, -0.1, 950.0), (0.0, 0.0, 0.0, 1.0),
                      (0.0, 0.0, 0.0), True)


def cmd(t=0.0):
    return ActuatorCommand(t, 3e5, 0.01, 0.0, (0.0, 0.1, 0.0, -0.1))


# ------------------------------------------------------------------------------------------------ sequence
def run_seq(seqs, **kw):
    tr = SequenceTracker(**kw)
    return [tr.classify(s) for s in seqs], tr


def test_in_order_and_gap():
    v, tr = run_seq([0, 1, 2, 5, 6])
    assert v == [None] * 5 and tr.lost == 2


def test_duplicate_reordered_stale():
    v, tr = run_seq([10, 11, 13, 12, 12, 13, 11])
    assert v == [None, None, None, Reason.REORDERED, Reason.DUPLICATE, Reason.DUPLICATE, Reason.DUPLICATE]
    assert tr.lost == 0               # the gap at 12 was filled by the late arrival
    v, tr = run_seq([0] + list(range(100, 110)) + [20], window=64)
    assert v[-1] is Reason.STALE and tr.lost == 99 - 0
    v, tr = run_seq([50, 49])         # before the first packet seen: stale, not a filled gap
    assert v == [None, Reason.STALE] and tr.lost == 0


def test_wraparound():
    seqs = [16381, 16382, 16383, 0, 2]
    v, tr = run_seq(seqs)
    assert v == [None] * 5 and tr.lost == 1
    assert tr.classify(1) is Reason.REORDERED and tr.lost == 0
    assert tr.classify(16383) is Reason.DUPLICATE


def test_resync_after_sender_restart():
    tr = SequenceTracker(window=16, resync_after=3)
    for s in range(5000, 5100):
        assert tr.classify(s) is None
    out = [tr.classify(s) for s in range(0, 6)]   # restarted sender: far behind
    assert out == [Reason.STALE, Reason.STALE, None, None, None, None]
    assert tr.resyncs == 1


def test_tracker_rejects_bad_settings():
    with pytest.raises(ValueError, match="window"):
        SequenceTracker(window=0)
    with pytest.raises(ValueError, match="resync_after"):
        SequenceTracker(resync_after=0)


# ------------------------------------------------------------------------------------------------ receiver
def test_every_malformed_case_counted_by_reason():
    rx = LinkReceiver([APID.SENSOR], allowed_sources=[SRC])
    good = encode(sensor(), 0, 0.0)
    pl = P.encode_payload(sensor())[1]
    nan_pl = struct.pack(">16d", *([math.nan] + list(struct.unpack(">16d", pl))[1:]))
    cases = {
        "short": good[:-3],
        "long": good + b"xyz",
        "bad_crc": good[:-1] + bytes([good[-1] ^ 0xFF]),
        "bad_version": frame(APID.SENSOR, 1, 0.0, pl, version=2),
        "unknown_apid": frame(0x055, 1, 0.0, pl),
        "bad_length_field": frame(APID.SENSOR, 1, 0.0, pl, data_length=5),
        "bad_header": frame(APID.SENSOR, 1, 0.0, pl, ptype=P.TC),
        "non_finite": frame(APID.SENSOR, 1, 0.0, nan_pl),
        "bad_field": frame(APID.SENSOR, 1, 0.0, struct.pack(">16d", *([1.0] * 16))),
        "wrong_apid": encode(cmd(), 0, 0.0),
    }
    for reason, buf in cases.items():
        before = dict(rx.rejected)
        assert rx.process(buf, SRC) is None, reason
        diff = {k: rx.rejected[k] - before[k] for k in rx.rejected if rx.rejected[k] != before[k]}
        assert diff == {reason: 1}, (reason, diff)
    assert rx.process(good, ("127.0.0.1", 40001)) is None and rx.rejected["wrong_source"] == 1
    assert rx.process(good, ("127.0.0.2", 40000)) is None and rx.rejected["wrong_source"] == 2
    assert rx.process(good, SRC).payload == sensor()
    assert rx.process(good, SRC) is None and rx.rejected["duplicate"] == 1
    assert rx.accepted == {"SENSOR": 1} and rx.internal_errors == 0
    assert rx.datagrams == len(cases) + 4


def test_receiver_sequence_counters_per_source_and_late_delivery():
    rx = LinkReceiver([APID.SENSOR, APID.GROUND_COMMAND], allowed_sources=[("127.0.0.1", 0)], accept_late=True)
    a, b = ("127.0.0.1", 1), ("127.0.0.1", 2)
    for s in (0, 1, 3):
        assert rx.process(encode(sensor(s), s, s), a) is not None
    assert rx.process(encode(sensor(2), 2, 2), a).seq == 2       # late, delivered with accept_late
    assert rx.process(encode(sensor(0), 0, 0), b) is not None    # another source: its own stream
    assert rx.process(encode(GroundCommand(CommandCode.PING, 0, 1), 0, 0), a) is not None   # own APID stream
    assert rx.rejected["reordered"] == 1 and rx.lost == 0


def test_receiver_rejects_unknown_accept_apid():
    with pytest.raises(ValueError, match="unknown APID"):
        LinkReceiver([0x123])


def _fuzz_datagrams(n, rng, valid_records):
    out = []
    for i in range(n):
        if i % 2 == 0:
            out.append(rng.randbytes(rng.randrange(0, 300)))
        else:
            rec = valid_records[i % len(valid_records)]
            buf = bytearray(encode(rec, rng.randrange(P.SEQ_MODULO), rng.uniform(-1e3, 1e3)))
            for bit in rng.sample(range(len(buf) * 8), rng.randrange(1, 4)):    # 1-3 distinct bits
                buf[bit // 8] ^= 1 << (bit % 8)
            out.append(bytes(buf))
    return out


RECORDS = [sensor(1.0), cmd(1.0), GroundCommand(CommandCode.ARM, 0, 5),
           P.CommandAck(CommandCode.PING, P.AckStatus.ACCEPTED, 5, 1.0)]


def test_fuzz_receiver_in_process_never_crashes():
    rng = random.Random(1234)
    rx = LinkReceiver(list(P.SPECS))
    for buf in _fuzz_datagrams(1000, rng, RECORDS):
        rx.process(buf, SRC)
    assert rx.datagrams == 1000 and rx.internal_errors == 0
    # 1-3 bit flips are always caught (CRC-16/CCITT has Hamming distance 4 at these lengths, and header flips
    # are caught by the checks before it); random bytes essentially never form a valid packet
    assert rx.total_rejected == 1000 and sum(rx.accepted.values()) == 0
    assert rx.rejected["bad_crc"] > 100


# ------------------------------------------------------------------------------------------------ sockets
def test_addresses_must_be_loopback_numeric():
    with pytest.raises(LinkError, match="not a loopback"):
        check_address(("10.0.0.1", 5000), "bind")
    with pytest.raises(LinkError, match="numeric IPv4"):
        check_address(("localhost", 5000), "bind")
    with pytest.raises(LinkError, match="port"):
        check_address(("127.0.0.1", 70000), "peer")
    assert check_address(("10.0.0.1", 1), "bind", allow_non_loopback=True) == ("10.0.0.1", 1)


def _drain(ep, n_expected, max_wait_s=2.0, step=0.05):
    """Receive until ``n_expected`` datagrams were processed or ``max_wait_s`` elapsed (bounded)."""
    got = []
    for _ in range(int(max_wait_s / step)):
        got += ep.receive(step)
        if ep.receiver.datagrams >= n_expected:
            break
    return got


@pytest.fixture()
def pair():
    plant = UdpEndpoint(accept_apids=[APID.ACTUATOR])
    fsw = UdpEndpoint(accept_apids=[APID.SENSOR, APID.GROUND_COMMAND], peer=plant.address)
    plant.peer = fsw.address
    plant.receiver.allowed_sources = {fsw.address}
    try:
        yield plant, fsw
    finally:
        plant.close()
        fsw.close()


def test_loopback_exchange_and_counters(pair):
    plant, fsw = pair
    for k in range(20):
        plant.send(sensor(0.01 * k), 0.01 * k)
    got = _drain(fsw, 20)
    assert [p.payload.t_s for p, _ in got] == [0.01 * k for k in range(20)]
    assert all(addr == plant.address for _, addr in got)
    for k in range(5):
        fsw.send(cmd(0.01 * k), 0.01 * k)
    got = _drain(plant, 5)
    assert [p.seq for p, _ in got] == list(range(5))
    assert plant.stats()["sent"]["SENSOR"] == 20 and fsw.stats()["accepted"] == {"GROUND_COMMAND": 0, "SENSOR": 20}


def test_wrong_source_over_the_wire(pair):
    plant, fsw = pair
    with UdpEndpoint() as intruder:
        intruder.send(sensor(), 0.0, addr=fsw.address)
        _drain(fsw, 1)
    assert fsw.receiver.rejected["wrong_source"] == 1 and fsw.receiver.accepted["SENSOR"] == 0


def test_fuzz_1000_datagrams_to_each_receiver(pair):
    plant, fsw = pair
    rng = random.Random(99)
    ground = UdpEndpoint(accept_apids=[APID.TELEMETRY, APID.COMMAND_ACK], allowed_sources=None)
    try:
        for rx, tx in ((fsw, plant), (plant, fsw), (ground, plant)):
            data = _fuzz_datagrams(1000, rng, RECORDS)
            for i in range(0, 1000, 50):             # batches keep the receive buffer far from full
                for buf in data[i:i + 50]:
                    tx.send_raw(buf, rx.address)
                _drain(rx, i + 50)
            s = rx.receiver.stats()
            assert s["datagrams"] == 1000 and s["internal_errors"] == 0
            assert s["accepted_total"] == 0 and s["rejected_total"] == 1000
        # the endpoints still work after the garbage
        plant.send(sensor(5.0), 5.0)
        assert any(p.payload.t_s == 5.0 for p, _ in _drain(fsw, 1001))
    finally:
        ground.close()


@pytest.fixture(scope="module")
def wire():
    a = UdpEndpoint(accept_apids=list(P.SPECS))
    b = UdpEndpoint(accept_apids=list(P.SPECS), peer=a.address)
    a.peer = b.address
    yield a, b
    a.close()
    b.close()


fin = st.floats(allow_nan=False, allow_infinity=False, width=64)
from test_hil_packets import sensors, telemetries  # noqa: E402  (the codec tests' strategies, same folder)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rec=st.one_of(
    sensors, telemetries,
    st.builds(ActuatorCommand, fin, fin, fin, fin, st.tuples(fin, fin, fin, fin)),
    st.builds(GroundCommand, st.just(CommandCode.SET_SCENARIO), st.integers(0, 255), st.integers(0, 2**32 - 1)),
    st.builds(P.CommandAck, st.sampled_from(list(CommandCode)), st.sampled_from(list(P.AckStatus)),
              st.integers(0, 2**32 - 1), fin)), t=fin)
def test_round_trip_over_loopback(wire, rec, t):
    a, b = wire
    n0 = b.receiver.datagrams
    a.send(rec, t)
    got = _drain(b, n0 + 1)
    assert len(got) == 1 and got[0][0].payload == rec and got[0][0].time_s == t


def test_copies_of_the_newest_never_trigger_a_resync():
    tr = SequenceTracker(window=16, resync_after=3)
    assert tr.classify(7) is None
    assert [tr.classify(7) for _ in range(20)] == [Reason.DUPLICATE] * 20
    assert tr.resyncs == 0 and tr.classify(8) is None


def test_replayed_old_packets_never_rebaseline_the_window():
    # in order, with their old time tags: a recording played back
    tr = SequenceTracker(window=16, resync_after=3)
    for s in range(100, 400):
        assert tr.classify(s, 0.01 * s) is None
    replay = [tr.classify(s, 0.01 * s) for s in range(100, 160)]
    assert all(v is Reason.STALE for v in replay) and tr.resyncs == 0
    assert tr.classify(400, 4.0) is None and tr.lost == 0
    # without time tags, in any order but one by one: never a run of consecutive counts
    tr = SequenceTracker(window=16, resync_after=3)
    for s in range(1000, 1100):
        tr.classify(s)
    old = [5, 3, 9, 1, 40, 2, 7, 30, 11, 4] * 5
    assert all(tr.classify(s) is Reason.STALE for s in old) and tr.resyncs == 0


def test_a_restarted_sender_carrying_on_in_time_is_resynced():
    tr = SequenceTracker(window=16, resync_after=3)
    for s in range(5000, 5100):
        tr.classify(s, 0.01 * (s - 5000))
    t0 = 1.0
    out = [tr.classify(s, t0 + 0.01 * s) for s in range(0, 5)]
    assert out == [Reason.STALE, Reason.STALE, None, None, None] and tr.resyncs == 1
