"""CCSDS packet codec: CRC, header bit layout, round trips of every packet type, every malformed case."""
from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given, settings, strategies as st

from flight_sw.hil import packets as P
from flight_sw.hil.packets import (APID, AckStatus, CommandAck, CommandCode, GroundCommand, PacketError, Reason,
                                   Telemetry, decode, encode, frame)
from gnc.interfaces import ActuatorCommand, SensorData


# ------------------------------------------------------------------------------------------------ oracles
def crc_bitwise(data: bytes) -> int:
    """Independent bit-by-bit CRC-16/CCITT-FALSE."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def test_crc_check_value():
    assert P.crc16_ccitt(b"123456789") == 0x29B1
    assert crc_bitwise(b"123456789") == 0x29B1
    assert P.crc16_ccitt(b"") == 0xFFFF


@given(st.binary(max_size=300))
def test_crc_matches_bitwise_reference(data):
    assert P.crc16_ccitt(data) == crc_bitwise(data)


def sensor(t=1.5, valid=True):
    q = (0.1, -0.2, 0.3, 0.0)
    n = math.sqrt(sum(c * c for c in q) + 0.8)
    q = (0.1 / n, -0.2 / n, 0.3 / n, math.sqrt(0.8) / n)
    return SensorData(t, 14000.0, (25000.0, 1.0, -15000.0), (-850.0, -0.1, 950.0), q, (0.01, -0.02, 0.03), valid)


def command(t=1.5):
    return ActuatorCommand(t, 500e3, 0.01, -0.02, (0.1, -0.1, 0.2, -0.2))


def telemetry(t=2.0):
    s = sensor()
    return Telemetry(t, 3, int(P.TelemetryFlag.ARMED | P.TelemetryFlag.PLAN_VALID), 7, 1, 12, 0, 1000, 5, s.m_kg,
                     s.r_I_m, s.v_I_m_s, s.q_BI, s.omega_B_rad_s, 4e5, 0.0, 0.01, (0.0, 0.1, 0.0, -0.1), 1.25, 0.3)


def test_header_bits_by_hand():
    buf = encode(sensor(), 5, 1.5)
    # version 0 | type TM 0 | sec-hdr 1 | APID 0x100  ->  000 0 1 00100000000 = 0x0900
    assert buf[0:2] == bytes([0x09, 0x00])
    # seq flags 11 | count 5  -> 0xC005
    assert buf[2:4] == bytes([0xC0, 0x05])
    # data length = 144 - 6 - 1 = 137
    assert len(buf) == 6 + 8 + 16 * 8 + 2
    assert buf[4:6] == (137).to_bytes(2, "big")
    assert struct.unpack(">d", buf[6:14])[0] == 1.5
    assert struct.unpack(">16d", buf[14:142])[1] == 14000.0
    assert int.from_bytes(buf[-2:], "big") == crc_bitwise(buf[:-2])
    # actuator: TC -> type bit set: 000 1 1 00100000001 = 0x1901
    cbuf = encode(command(), 16383, 0.0)
    assert cbuf[0:2] == bytes([0x19, 0x01])
    assert cbuf[2:4] == bytes([0xFF, 0xFF])
    h = P.parse_header(cbuf)
    assert (h.version, h.ptype, h.sec_hdr, h.apid, h.seq_flags, h.seq) == (0, 1, 1, 0x101, 3, 16383)


def test_every_record_round_trips_and_sizes_match_table():
    recs = [sensor(), sensor(valid=False), command(), telemetry(), GroundCommand(CommandCode.PING, 0, 77),
            GroundCommand(CommandCode.SET_SCENARIO, 200, 1), CommandAck(CommandCode.ARM, AckStatus.REJECTED, 9, 3.5)]
    for i, r in enumerate(recs):
        buf = encode(r, i, 10.0 + i)
        p = decode(buf)
        assert p.payload == r and type(p.payload) is type(r)
        assert p.seq == i and p.time_s == 10.0 + i
        spec = P.SPEC_BY_RECORD[type(r)]
        assert p.apid == spec.apid and len(buf) == spec.packet_size == p.size
        assert p.ptype == spec.ptype


# --------------------------------------------------------------------------------------------- hypothesis
fin = st.floats(allow_nan=False, allow_infinity=False, width=64)
seqs = st.integers(0, P.SEQ_MODULO - 1)
u8, u32 = st.integers(0, 255), st.integers(0, 2**32 - 1)


@st.composite
def quats(draw):
    q = draw(st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda v: sum(c * c for c in v) > 1e-3))
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


sensors = st.builds(SensorData, fin, st.floats(1e-6, 1e9), st.tuples(fin, fin, fin), st.tuples(fin, fin, fin),
                    quats(), st.tuples(fin, fin, fin), st.booleans())
commands = st.builds(ActuatorCommand, fin, fin, fin, fin, st.tuples(fin, fin, fin, fin))
telemetries = st.builds(Telemetry, fin, u8, u8, u8, u8, u32, u32, u32, u32, fin, st.tuples(fin, fin, fin),
                        st.tuples(fin, fin, fin), st.tuples(fin, fin, fin, fin), st.tuples(fin, fin, fin), fin,
                        fin, fin, st.tuples(fin, fin, fin, fin), fin, fin)
ground = st.one_of(st.builds(GroundCommand, st.sampled_from([CommandCode.ARM, CommandCode.ABORT, CommandCode.PING]),
                             st.just(0), u32),
                   st.builds(GroundCommand, st.just(CommandCode.SET_SCENARIO), u8, u32))
acks = st.builds(CommandAck, st.sampled_from(list(CommandCode)), st.sampled_from(list(AckStatus)), u32, fin)


@settings(max_examples=150, deadline=None)
@given(st.one_of(sensors, commands, telemetries, ground, acks), seqs, fin)
def test_round_trip_any_record(rec, seq, t):
    buf = encode(rec, seq, t)
    p = decode(buf)
    assert p.payload == rec and p.seq == seq and p.time_s == t
    assert encode(p.payload, p.seq, p.time_s) == buf      # bit-exact (covers -0.0 and the float64 bits)


def test_encoder_counts_per_apid_and_wraps():
    enc = P.PacketEncoder(start_seq=P.SEQ_MODULO - 2)
    seq_s = [decode(enc.encode(sensor(), 0.0)).seq for _ in range(4)]
    assert seq_s == [16382, 16383, 0, 1]
    assert decode(enc.encode(command(), 0.0)).seq == 16382        # independent counter
    assert enc.sent["SENSOR"] == 4 and enc.sent["ACTUATOR"] == 1


def test_encode_refuses_bad_inputs():
    with pytest.raises(ValueError, match="time tag"):
        encode(sensor(), 0, math.nan)
    with pytest.raises(ValueError, match="seq"):
        encode(sensor(), P.SEQ_MODULO, 0.0)
    with pytest.raises(TypeError, match="no packet carries"):
        encode("hello", 0, 0.0)
    with pytest.raises(ValueError, match="Telemetry.mode"):
        telemetry().__class__(**{**telemetry().__dict__, "mode": 256})
    with pytest.raises(ValueError, match="scenario_id"):
        GroundCommand(CommandCode.ARM, 3, 0)
    with pytest.raises(ValueError, match="unknown command code"):
        GroundCommand(9)


# --------------------------------------------------------------------------------------------- malformed
def reason_of(buf) -> Reason:
    with pytest.raises(PacketError) as ei:
        decode(buf)
    return ei.value.reason


def _payload(rec):
    return P.encode_payload(rec)[1]


def test_malformed_cases_each_have_their_reason():
    good = encode(sensor(), 3, 1.0)
    assert reason_of(good[:4]) is Reason.SHORT
    assert reason_of(b"") is Reason.SHORT
    assert reason_of(good[:-1]) is Reason.SHORT
    assert reason_of(good + b"\x00") is Reason.LONG
    bad_crc = good[:-2] + bytes([good[-2] ^ 0x01, good[-1]])
    assert reason_of(bad_crc) is Reason.CRC
    flipped = bytearray(good)
    flipped[40] ^= 0x10
    assert reason_of(bytes(flipped)) is Reason.CRC
    pl = _payload(sensor())
    assert reason_of(frame(APID.SENSOR, 0, 1.0, pl, version=1)) is Reason.VERSION
    assert reason_of(frame(0x7FE, 0, 1.0, pl)) is Reason.UNKNOWN_APID
    assert reason_of(frame(APID.SENSOR, 0, 1.0, pl, data_length=200)) is Reason.LENGTH_FIELD
    assert reason_of(frame(APID.SENSOR, 0, 1.0, pl, ptype=P.TC)) is Reason.HEADER
    assert reason_of(frame(APID.SENSOR, 0, 1.0, pl, sec_hdr=0)) is Reason.HEADER
    assert reason_of(frame(APID.SENSOR, 0, 1.0, pl, seq_flags=0b01)) is Reason.HEADER
    assert reason_of(frame(APID.SENSOR, 0, math.inf, pl)) is Reason.NON_FINITE
    # NaN / inf in a payload float, CRC recomputed so only the value is wrong
    for slot, bad in ((0, math.nan), (5, math.inf), (15, -math.inf)):
        vals = list(struct.unpack(">16d", pl))
        vals[slot] = bad
        assert reason_of(frame(APID.SENSOR, 0, 1.0, struct.pack(">16d", *vals))) is Reason.NON_FINITE
    vals = list(struct.unpack(">8d", _payload(command())))
    vals[2] = math.nan
    assert reason_of(frame(APID.ACTUATOR, 0, 1.0, struct.pack(">8d", *vals))) is Reason.NON_FINITE
    tl = bytearray(_payload(telemetry()))
    tl[-8:] = struct.pack(">d", math.nan)
    assert reason_of(frame(APID.TELEMETRY, 0, 1.0, bytes(tl))) is Reason.NON_FINITE


def test_invalid_fields_are_bad_field():
    pl = list(struct.unpack(">16d", _payload(sensor())))
    q = pl[:]
    q[8:12] = [1.0, 1.0, 0.0, 0.0]                     # non-unit quaternion
    assert reason_of(frame(APID.SENSOR, 0, 1.0, struct.pack(">16d", *q))) is Reason.FIELD
    m = pl[:]
    m[1] = -1.0                                        # negative mass
    assert reason_of(frame(APID.SENSOR, 0, 1.0, struct.pack(">16d", *m))) is Reason.FIELD
    v = pl[:]
    v[15] = 0.5                                        # valid flag neither 0 nor 1
    assert reason_of(frame(APID.SENSOR, 0, 1.0, struct.pack(">16d", *v))) is Reason.FIELD
    assert reason_of(frame(APID.GROUND_COMMAND, 0, 1.0, struct.pack(">BBHI", 9, 0, 0, 1))) is Reason.FIELD
    assert reason_of(frame(APID.GROUND_COMMAND, 0, 1.0, struct.pack(">BBHI", 4, 0, 1, 1))) is Reason.FIELD
    assert reason_of(frame(APID.GROUND_COMMAND, 0, 1.0, struct.pack(">BBHI", 1, 5, 0, 1))) is Reason.FIELD
    assert reason_of(frame(APID.COMMAND_ACK, 0, 1.0, struct.pack(">BBHId", 4, 7, 0, 1, 0.0))) is Reason.FIELD


def test_wrong_payload_size_with_consistent_length_field():
    # a self-consistent packet (length field and CRC right) with 8 extra payload bytes: too long for the APID
    pl = _payload(sensor()) + bytes(8)
    assert reason_of(frame(APID.SENSOR, 0, 1.0, pl)) is Reason.LONG
    assert reason_of(frame(APID.SENSOR, 0, 1.0, pl[:-16])) is Reason.SHORT


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_random_bytes_raise_only_packet_error(data):
    try:
        p = decode(data)
    except PacketError as exc:
        assert isinstance(exc.reason, Reason)
    else:   # astronomically unlikely, but a valid packet must then be a real record
        assert p.apid in P.SPECS


# --------------------------------------------------------------------------------------------- the table
def test_packets_md_is_the_generated_table():
    assert P.PACKETS_MD.read_text() == P.render_markdown(), \
        "flight_sw/hil/PACKETS.md is stale: run `python -m flight_sw.hil.packets --write`"


def test_table_lists_every_apid_and_field():
    md = P.render_markdown()
    for spec in P.SPECS.values():
        assert f"0x{spec.apid:03X} {spec.name}" in md
        for f in spec.fields:
            assert f"| {f.name} |" in md
    for r in Reason:
        if r not in (Reason.WRONG_APID, Reason.WRONG_SOURCE, Reason.DUPLICATE, Reason.REORDERED, Reason.STALE):
            assert f"`{r.value}`" in md
