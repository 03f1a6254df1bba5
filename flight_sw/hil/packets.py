"""CCSDS Space Packet codec of the HIL link: fixed big-endian layouts, a time tag, a CRC-16 trailer.

One UDP datagram carries exactly one packet::

    +---------------------------+----------------------+---------------------------+-----------------+
    | primary header (6 bytes)  | time tag (8 bytes)   | payload (fixed per APID)  | CRC-16 (2 bytes)|
    +---------------------------+----------------------+---------------------------+-----------------+

* **Primary header** (CCSDS 133.0-B-2, big-endian): version (3 bits, always 0), packet type (1 bit: 0 = TM,
  1 = TC), secondary-header flag (1 bit, always 1 here), APID (11 bits), sequence flags (2 bits, always
  ``0b11`` = unsegmented), sequence count (14 bits, per APID and per sender, wrapping at 16384), packet data
  length (16 bits) = number of bytes after the primary header minus 1 (time tag + payload + CRC - 1).
* **Secondary header**: the time tag, an IEEE-754 float64, big-endian, seconds on the *sender's* mission clock
  when the packet was made (the plant: simulated time of the sample; the flight software: its own time).  A
  float64 was chosen over CCSDS CUC (4+2) because every record time in :mod:`gnc.interfaces` is a float64: the
  tag round-trips them exactly and needs no epoch.  Non-finite tags are rejected.
* **Payload**: a fixed big-endian layout per APID (see :data:`SPECS`).  Sensor and actuator packets carry
  exactly the flat ``float64`` layouts of :class:`gnc.interfaces.SensorData` / :class:`~gnc.interfaces.
  ActuatorCommand` (``LAYOUT`` order); NaN/inf values are rejected on both encode and decode.
* **Trailer**: CRC-16/CCITT-FALSE (polynomial 0x1021, init 0xFFFF, no reflection, no final xor; check value
  0x29B1 for ``b"123456789"``) over every preceding byte of the packet, big-endian.

Decoding returns a typed :class:`Packet` (the payload is the typed record) or raises :class:`PacketError`
whose ``reason`` is a :class:`Reason` code.  The checks run in a fixed order and the first failing one is
reported (:data:`DECODE_CHECKS`): a bit flip in the header is reported as the header field it broke (version,
APID, length), one anywhere else as a CRC failure.  Only :mod:`struct` with explicit formats is used: no
pickle, no eval.  The Markdown packet table ``flight_sw/hil/PACKETS.md`` is generated from this module
(:func:`render_markdown`; ``python -m flight_sw.hil.packets --write``).
"""
from __future__ import annotations

import binascii
import enum
import math
import struct
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from flight_sw.hil.records import AckStatus, CommandAck, CommandCode, GroundCommand, Telemetry, TelemetryFlag
from gnc.interfaces import ActuatorCommand, InterfaceError, SensorData

__all__ = [
    "TM", "TC", "APID", "Reason", "PacketError", "CommandCode", "AckStatus", "TelemetryFlag",
    "Telemetry", "GroundCommand", "CommandAck", "Packet", "PrimaryHeader", "Field", "PacketSpec", "SPECS",
    "SPEC_BY_RECORD", "crc16_ccitt", "encode", "encode_payload", "frame", "decode", "parse_header",
    "PacketEncoder", "render_markdown", "PACKETS_MD", "HEADER_SIZE", "TIME_TAG_SIZE", "CRC_SIZE",
    "SEQ_MODULO", "MAX_PACKET_SIZE", "DECODE_CHECKS", "FMT_NAMES",
]

TM, TC = 0, 1
VERSION = 0
SEQ_FLAGS_UNSEGMENTED = 0b11
SEQ_MODULO = 1 << 14
APID_MAX = (1 << 11) - 1
HEADER_SIZE = 6
TIME_TAG_SIZE = 8
CRC_SIZE = 2
_HDR = struct.Struct(">HHH")
_TIME = struct.Struct(">d")
_CRC = struct.Struct(">H")
PACKETS_MD = Path(__file__).with_name("PACKETS.md")


def crc16_ccitt(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, MSB first, no xorout (``binascii.crc_hqx``)."""
    return binascii.crc_hqx(data, crc)


# ------------------------------------------------------------------------------------------------- errors
class Reason(str, enum.Enum):
    """Why a datagram was rejected; the value is the receiver's counter name."""
    SHORT = "short"                      # fewer bytes than the APID's packet (or than a primary header)
    LONG = "long"                        # more bytes than the APID's packet
    VERSION = "bad_version"              # version field != 0
    UNKNOWN_APID = "unknown_apid"        # APID not in the packet table
    LENGTH_FIELD = "bad_length_field"    # data-length field disagrees with the datagram length
    CRC = "bad_crc"                      # CRC-16 trailer mismatch
    HEADER = "bad_header"                # wrong type bit, no secondary header flag, segmented sequence flags
    NON_FINITE = "non_finite"            # NaN/inf in the time tag or a float payload field
    FIELD = "bad_field"                  # finite but invalid payload (non-unit quaternion, unknown code, ...)
    # raised by the link receiver (flight_sw.hil.link), not by decode():
    WRONG_APID = "wrong_apid"            # valid packet of an APID this endpoint does not accept
    WRONG_SOURCE = "wrong_source"        # datagram from an address that is not an allowed peer
    DUPLICATE = "duplicate"              # sequence count already received
    REORDERED = "reordered"              # older than the newest accepted, never seen before (late arrival)
    STALE = "stale"                      # older than the sequence window (or after a sender restart)


class PacketError(ValueError):
    """A datagram is not a valid packet; ``reason`` is a :class:`Reason`, the message says what was wrong."""

    def __init__(self, reason: Reason, message: str):
        super().__init__(f"{reason.value}: {message}")
        self.reason = reason


DECODE_CHECKS = (
    (Reason.SHORT, "datagram shorter than a primary header (6 bytes)"),
    (Reason.VERSION, "version field (bits 0-2) is not 0"),
    (Reason.UNKNOWN_APID, "APID is not in the packet table"),
    (Reason.SHORT, "datagram shorter than the APID's fixed packet size"),
    (Reason.LONG, "datagram longer than the APID's fixed packet size"),
    (Reason.LENGTH_FIELD, "packet data length field != datagram length - 7"),
    (Reason.CRC, "CRC-16/CCITT-FALSE over all preceding bytes != trailer"),
    (Reason.HEADER, "type bit differs from the APID's type, secondary-header flag 0, sequence flags != 0b11"),
    (Reason.NON_FINITE, "time tag or a float64 payload field is NaN or infinite"),
    (Reason.FIELD, "payload field out of its domain (record validation, enumerations, reserved bits)"),
)


# ------------------------------------------------------------------------------------------------- layout
@dataclass(frozen=True)
class Field:
    name: str
    fmt: str          # struct code: d = float64, B = uint8, H = uint16, I = uint32
    count: int
    unit: str
    doc: str


FMT_NAMES = {"d": "float64", "B": "uint8", "H": "uint16", "I": "uint32"}


@dataclass(frozen=True)
class PacketSpec:
    apid: int
    name: str
    ptype: int
    direction: str
    record: type
    fields: tuple[Field, ...]
    to_values: Callable
    from_values: Callable
    doc: str

    def __post_init__(self):
        fmt = ">" + "".join(f"{f.count}{f.fmt}" if f.count > 1 else f.fmt for f in self.fields)
        object.__setattr__(self, "struct", struct.Struct(fmt))
        floats = []
        i = 0
        for f in self.fields:
            if f.fmt == "d":
                floats.extend(range(i, i + f.count))
            i += f.count
        object.__setattr__(self, "float_slots", tuple(floats))
        object.__setattr__(self, "all_float", len(floats) == i)

    @property
    def payload_size(self) -> int:
        return self.struct.size

    @property
    def packet_size(self) -> int:
        return HEADER_SIZE + TIME_TAG_SIZE + self.struct.size + CRC_SIZE


class APID(enum.IntEnum):
    SENSOR = 0x100
    ACTUATOR = 0x101
    TELEMETRY = 0x200
    COMMAND_ACK = 0x201
    GROUND_COMMAND = 0x300


_SENSOR_DOC = {
    "t_s": "sample time (simulated)", "m_kg": "vehicle mass", "r_I_m": "CG position (x up, landing-site origin)",
    "v_I_m_s": "CG velocity", "q_BI": "attitude quaternion q1..q4 (q4 scalar), unit norm",
    "omega_B_rad_s": "angular velocity of B w.r.t. I", "valid": "1.0 = fresh sample, 0.0 = stale (repeats last)",
}
_ACT_DOC = {
    "t_s": "time the command was issued (= the sensor t_s it answers)", "thrust_n": "vacuum thrust demand, 0 = off",
    "gimbal_y_rad": "TVC gimbal, +: +pitch moment about +y_B", "gimbal_z_rad": "TVC gimbal, +: +yaw moment about +z_B",
    "fin_rad": "fin deflections, fins 1..4",
}


def _layout_fields(layout, docs) -> tuple[Field, ...]:
    return tuple(Field(name, "d", n, unit, docs[name]) for name, n, unit in layout)


def _sensor_values(s: SensorData) -> tuple:
    return (s.t_s, s.m_kg, *s.r_I_m, *s.v_I_m_s, *s.q_BI, *s.omega_B_rad_s, 1.0 if s.valid else 0.0)


def _sensor_from(v) -> SensorData:
    return SensorData(v[0], v[1], v[2:5], v[5:8], v[8:12], v[12:15], v[15])


def _act_values(c: ActuatorCommand) -> tuple:
    return (c.t_s, c.thrust_n, c.gimbal_y_rad, c.gimbal_z_rad, *c.fin_rad)


def _act_from(v) -> ActuatorCommand:
    return ActuatorCommand(v[0], v[1], v[2], v[3], v[4:8])


_TLM_FIELDS = (
    Field("t_s", "d", 1, "s", "flight-software time of the record"),
    Field("mode", "B", 1, "-", "mode id (flight software mode table)"),
    Field("flags", "B", 1, "-", "TelemetryFlag bits"),
    Field("scenario_id", "B", 1, "-", "selected scenario id"),
    Field("guidance_status", "B", 1, "-", "status id of the last guidance solve"),
    Field("plans_accepted", "I", 1, "-", "plans accepted into the plan store"),
    Field("cycle_slips", "I", 1, "-", "control cycles that missed their deadline"),
    Field("sensor_accepted", "I", 1, "-", "sensor packets accepted"),
    Field("sensor_rejected", "I", 1, "-", "sensor datagrams rejected (all reasons)"),
    Field("m_kg", "d", 1, "kg", "last sensor mass"),
    Field("r_I_m", "d", 3, "m, I", "last sensor position"),
    Field("v_I_m_s", "d", 3, "m/s, I", "last sensor velocity"),
    Field("q_BI", "d", 4, "scalar-last, B->I", "last sensor attitude"),
    Field("omega_B_rad_s", "d", 3, "rad/s, B", "last sensor angular velocity"),
    Field("thrust_n", "d", 1, "N vacuum", "last commanded thrust"),
    Field("gimbal_y_rad", "d", 1, "rad", "last commanded gimbal y"),
    Field("gimbal_z_rad", "d", 1, "rad", "last commanded gimbal z"),
    Field("fin_rad", "d", 4, "rad", "last commanded fins 1..4"),
    Field("plan_age_s", "d", 1, "s", "age of the plan in use (-1: none)"),
    Field("guidance_latency_s", "d", 1, "s", "latency of the last guidance solve (-1: none)"),
)


def _tlm_values(t: Telemetry) -> tuple:
    return (t.t_s, t.mode, t.flags, t.scenario_id, t.guidance_status, t.plans_accepted, t.cycle_slips,
            t.sensor_accepted, t.sensor_rejected, t.m_kg, *t.r_I_m, *t.v_I_m_s, *t.q_BI, *t.omega_B_rad_s,
            t.thrust_n, t.gimbal_y_rad, t.gimbal_z_rad, *t.fin_rad, t.plan_age_s, t.guidance_latency_s)


def _tlm_from(v) -> Telemetry:
    return Telemetry(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10:13], v[13:16], v[16:20],
                     v[20:23], v[23], v[24], v[25], v[26:30], v[30], v[31])


def _cmd_from(v) -> GroundCommand:
    if v[2] != 0:
        raise InterfaceError(f"GroundCommand.reserved: must be 0, got {v[2]}")
    return GroundCommand(v[0], v[1], v[3])


def _ack_from(v) -> CommandAck:
    if v[2] != 0:
        raise InterfaceError(f"CommandAck.reserved: must be 0, got {v[2]}")
    return CommandAck(v[0], v[1], v[3], v[4])


SPECS: dict[int, PacketSpec] = {s.apid: s for s in (
    PacketSpec(APID.SENSOR, "SENSOR", TM, "plant -> FSW", SensorData,
               _layout_fields(SensorData.LAYOUT, _SENSOR_DOC), _sensor_values, _sensor_from,
               "gnc.interfaces.SensorData, flat LAYOUT order; one per control tick"),
    PacketSpec(APID.ACTUATOR, "ACTUATOR", TC, "FSW -> plant", ActuatorCommand,
               _layout_fields(ActuatorCommand.LAYOUT, _ACT_DOC), _act_values, _act_from,
               "gnc.interfaces.ActuatorCommand, flat LAYOUT order; one per control tick"),
    PacketSpec(APID.TELEMETRY, "TELEMETRY", TM, "FSW -> ground", Telemetry, _TLM_FIELDS, _tlm_values, _tlm_from,
               "fixed-rate flight-software telemetry: mode, counters, last sensor sample, last command"),
    PacketSpec(APID.COMMAND_ACK, "COMMAND_ACK", TM, "FSW -> ground", CommandAck, (
        Field("code", "B", 1, "-", "CommandCode answered"),
        Field("status", "B", 1, "-", "AckStatus"),
        Field("reserved", "H", 1, "-", "must be 0"),
        Field("token", "I", 1, "-", "token of the command"),
        Field("echo_time_s", "d", 1, "s", "time tag of the command packet"),
    ), lambda a: (a.code, a.status, 0, a.token, a.echo_time_s), _ack_from,
        "answer to every ground command (PING: round-trip check)"),
    PacketSpec(APID.GROUND_COMMAND, "GROUND_COMMAND", TC, "ground -> FSW", GroundCommand, (
        Field("code", "B", 1, "-", "CommandCode: 1 ARM, 2 ABORT, 3 SET_SCENARIO, 4 PING"),
        Field("scenario_id", "B", 1, "-", "SET_SCENARIO: scenario id 0..255; else 0"),
        Field("reserved", "H", 1, "-", "must be 0"),
        Field("token", "I", 1, "-", "chosen by the ground, echoed in the COMMAND_ACK"),
    ), lambda c: (c.code, c.scenario_id, 0, c.token), _cmd_from,
        "arm, abort, set scenario, ping"),
)}
SPEC_BY_RECORD: dict[type, PacketSpec] = {s.record: s for s in SPECS.values()}
MAX_PACKET_SIZE = max(s.packet_size for s in SPECS.values())
_MIN_PACKET_SIZE = min(s.packet_size for s in SPECS.values())


# ------------------------------------------------------------------------------------------------- packets
@dataclass(frozen=True)
class PrimaryHeader:
    version: int
    ptype: int
    sec_hdr: int
    apid: int
    seq_flags: int
    seq: int
    data_length: int


def parse_header(buf: bytes) -> PrimaryHeader:
    """Unpack the 6-byte primary header (no validation beyond its length)."""
    if len(buf) < HEADER_SIZE:
        raise PacketError(Reason.SHORT, f"{len(buf)} bytes: shorter than a primary header ({HEADER_SIZE} bytes)")
    w0, w1, w2 = _HDR.unpack_from(buf, 0)
    return PrimaryHeader(w0 >> 13, (w0 >> 12) & 1, (w0 >> 11) & 1, w0 & APID_MAX, w1 >> 14, w1 & 0x3FFF, w2)


@dataclass(frozen=True)
class Packet:
    """A decoded packet: header fields, the time tag and the typed payload record."""
    apid: int
    name: str
    ptype: int
    seq: int
    time_s: float
    payload: object
    size: int


def frame(apid: int, seq: int, time_s: float, payload: bytes, *, ptype: int | None = None, version: int = VERSION,
          sec_hdr: int = 1, seq_flags: int = SEQ_FLAGS_UNSEGMENTED, data_length: int | None = None,
          crc: int | None = None) -> bytes:
    """Frame raw payload bytes into a packet.  The keyword overrides exist to build *malformed* packets in
    tests (wrong version, type, length field or CRC); :func:`encode` is the normal path."""
    if not 0 <= apid <= APID_MAX:
        raise ValueError(f"apid: must be in [0, {APID_MAX}], got {apid}")
    if ptype is None:
        ptype = SPECS[apid].ptype if apid in SPECS else TM
    w0 = ((version & 7) << 13) | ((ptype & 1) << 12) | ((sec_hdr & 1) << 11) | apid
    w1 = ((seq_flags & 3) << 14) | (seq % SEQ_MODULO)
    n = TIME_TAG_SIZE + len(payload) + CRC_SIZE
    body = _HDR.pack(w0, w1, (n - 1) if data_length is None else data_length) + _TIME.pack(time_s) + payload
    return body + _CRC.pack(crc16_ccitt(body) if crc is None else crc)


def encode_payload(record) -> tuple[PacketSpec, bytes]:
    spec = SPEC_BY_RECORD.get(type(record))
    if spec is None:
        raise TypeError(f"no packet carries a {type(record).__name__} (expected one of "
                        f"{', '.join(s.record.__name__ for s in SPECS.values())})")
    return spec, spec.struct.pack(*spec.to_values(record))


def encode(record, seq: int, time_s: float) -> bytes:
    """Encode a record (its APID follows from its type) with sequence count ``seq`` and time tag ``time_s``."""
    if not (isinstance(seq, int) and 0 <= seq < SEQ_MODULO):
        raise ValueError(f"seq: must be an integer in [0, {SEQ_MODULO - 1}], got {seq!r}")
    t = float(time_s)
    if not math.isfinite(t):
        raise ValueError(f"time_s: the time tag must be finite, got {t!r}")
    spec, payload = encode_payload(record)
    return frame(spec.apid, seq, t, payload)


class PacketEncoder:
    """Encoder of one sender: a 14-bit sequence counter per APID, starting at ``start_seq``."""

    def __init__(self, start_seq: int = 0):
        self._next = {apid: start_seq % SEQ_MODULO for apid in SPECS}
        self.sent = {SPECS[a].name: 0 for a in SPECS}

    def encode(self, record, time_s: float) -> bytes:
        spec = SPEC_BY_RECORD.get(type(record))
        if spec is None:
            encode_payload(record)   # raises the TypeError naming the record
        seq = self._next[spec.apid]
        buf = encode(record, seq, time_s)
        self._next[spec.apid] = (seq + 1) % SEQ_MODULO
        self.sent[spec.name] += 1
        return buf

    def next_seq(self, apid: int) -> int:
        return self._next[apid]


def decode(buf: bytes) -> Packet:
    """Decode one datagram; raises :class:`PacketError` with the first failing check (:data:`DECODE_CHECKS`)."""
    n = len(buf)
    if n < HEADER_SIZE:
        raise PacketError(Reason.SHORT, f"{n} bytes: shorter than a primary header ({HEADER_SIZE} bytes)")
    w0, w1, w2 = _HDR.unpack_from(buf, 0)
    version = w0 >> 13
    if version != VERSION:
        raise PacketError(Reason.VERSION, f"version {version} (expected {VERSION})")
    apid = w0 & APID_MAX
    spec = SPECS.get(apid)
    if spec is None:
        raise PacketError(Reason.UNKNOWN_APID, f"APID 0x{apid:03X} is not in the packet table")
    size = spec.packet_size
    if n < size:
        raise PacketError(Reason.SHORT, f"{spec.name}: {n} bytes, expected {size}")
    if n > size:
        raise PacketError(Reason.LONG, f"{spec.name}: {n} bytes, expected {size}")
    if w2 != n - HEADER_SIZE - 1:
        raise PacketError(Reason.LENGTH_FIELD, f"{spec.name}: data length field {w2}, expected {n - HEADER_SIZE - 1}")
    crc_rx = (buf[n - 2] << 8) | buf[n - 1]
    crc = crc16_ccitt(bytes(buf[:n - 2]) if not isinstance(buf, bytes) else buf[:n - 2])
    if crc != crc_rx:
        raise PacketError(Reason.CRC, f"{spec.name}: CRC 0x{crc_rx:04X} in the trailer, computed 0x{crc:04X}")
    ptype = (w0 >> 12) & 1
    if ptype != spec.ptype:
        raise PacketError(Reason.HEADER, f"{spec.name}: type bit {ptype} (expected {'TC' if spec.ptype else 'TM'})")
    if not (w0 >> 11) & 1:
        raise PacketError(Reason.HEADER, f"{spec.name}: secondary-header flag is 0 (the time tag is mandatory)")
    if w1 >> 14 != SEQ_FLAGS_UNSEGMENTED:
        raise PacketError(Reason.HEADER, f"{spec.name}: sequence flags {w1 >> 14:02b} (expected 11, unsegmented)")
    (t,) = _TIME.unpack_from(buf, HEADER_SIZE)
    if not math.isfinite(t):
        raise PacketError(Reason.NON_FINITE, f"{spec.name}: time tag {t!r}")
    vals = spec.struct.unpack_from(buf, HEADER_SIZE + TIME_TAG_SIZE)
    isfinite = math.isfinite
    if spec.all_float:
        for i, v in enumerate(vals):
            if not isfinite(v):
                raise PacketError(Reason.NON_FINITE, f"{spec.name}: payload slot {i} is {v!r}")
    else:
        for i in spec.float_slots:
            if not isfinite(vals[i]):
                raise PacketError(Reason.NON_FINITE, f"{spec.name}: payload slot {i} is {vals[i]!r}")
    try:
        rec = spec.from_values(vals)
    except InterfaceError as exc:
        raise PacketError(Reason.FIELD, f"{spec.name}: {exc}") from None
    return Packet(apid, spec.name, ptype, w1 & 0x3FFF, t, rec, n)


# ------------------------------------------------------------------------------------------------- table
def render_markdown() -> str:
    """The packet table (every APID and field) as Markdown, generated from :data:`SPECS`
    (:func:`flight_sw.hil.packet_table.render_markdown`)."""
    from flight_sw.hil.packet_table import render_markdown as render
    return render()


def main(argv=None) -> int:  # pragma: no cover - tiny CLI
    argv = sys.argv[1:] if argv is None else argv
    text = render_markdown()
    if "--write" in argv:
        PACKETS_MD.write_text(text)
        print(f"wrote {PACKETS_MD}")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
