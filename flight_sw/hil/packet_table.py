"""The Markdown packet table ``flight_sw/hil/PACKETS.md``, generated from :data:`flight_sw.hil.packets.SPECS`
(``python -m flight_sw.hil.packets --write``; tests/unit/flight_sw/hil/test_hil_packets.py checks the file is
current)."""
from __future__ import annotations

import struct

from flight_sw.hil.packets import (DECODE_CHECKS, FMT_NAMES, HEADER_SIZE, SEQ_MODULO, SPECS, TIME_TAG_SIZE, AckStatus,
                                   CommandCode, Reason, TelemetryFlag)

__all__ = ["render_markdown"]


def render_markdown() -> str:
    """The packet table (every APID and field) as Markdown, generated from :data:`SPECS`."""
    out = ["# HIL packet table", "",
           "<!-- generated from flight_sw/hil/packets.py by `python -m flight_sw.hil.packets --write`; "
           "do not edit -->", "",
           "One UDP datagram = one CCSDS Space Packet.  All multi-byte fields are big-endian.", "",
           "## Framing", "",
           "| bytes | bits | field | value |", "|---|---|---|---|",
           "| 0-1 | 0-2 | version | 0 |",
           "| 0-1 | 3 | packet type | 0 = TM, 1 = TC (fixed per APID) |",
           "| 0-1 | 4 | secondary-header flag | 1 (time tag present) |",
           "| 0-1 | 5-15 | APID | 11 bits, see below |",
           "| 2-3 | 0-1 | sequence flags | 0b11 (unsegmented) |",
           f"| 2-3 | 2-15 | sequence count | 14 bits per APID per sender, wraps at {SEQ_MODULO} |",
           "| 4-5 | 0-15 | packet data length | bytes after the primary header - 1 |",
           "| 6-13 | | time tag (secondary header) | float64 s, sender's mission clock, finite |",
           "| 14-.. | | payload | fixed layout per APID |",
           "| last 2 | | CRC-16/CCITT-FALSE | poly 0x1021, init 0xFFFF, no reflection, no xorout, "
           "over all preceding bytes (check 0x29B1) |", "",
           "## Decoder checks (in order; the first failure is the reason)", "",
           "| # | reason | check |", "|---|---|---|"]
    for i, (r, text) in enumerate(DECODE_CHECKS, 1):
        out.append(f"| {i} | `{r.value}` | {text} |")
    out += ["", "Receiver-level reasons (`flight_sw.hil.link`): "
            + ", ".join(f"`{r.value}`" for r in (Reason.WRONG_APID, Reason.WRONG_SOURCE, Reason.DUPLICATE,
                                                 Reason.REORDERED, Reason.STALE)) + "; sequence gaps count as `lost`.",
            "", "## APIDs", "",
            "| APID | name | type | direction | payload bytes | packet bytes | content |",
            "|---|---|---|---|---|---|---|"]
    for s in SPECS.values():
        out.append(f"| 0x{s.apid:03X} | {s.name} | {'TC' if s.ptype else 'TM'} | {s.direction} | "
                   f"{s.payload_size} | {s.packet_size} | {s.doc} |")
    for s in SPECS.values():
        out += ["", f"## 0x{s.apid:03X} {s.name} ({'TC' if s.ptype else 'TM'}, {s.direction}, "
                    f"{s.packet_size} bytes)", "",
                "| offset | field | type | count | unit | description |", "|---|---|---|---|---|---|"]
        off = HEADER_SIZE + TIME_TAG_SIZE
        for f in s.fields:
            out.append(f"| {off} | {f.name} | {FMT_NAMES[f.fmt]} | {f.count} | {f.unit} | {f.doc} |")
            off += struct.calcsize(">" + f.fmt) * f.count
        out.append(f"| {off} | crc | uint16 | 1 | - | CRC-16/CCITT-FALSE |")
    out += ["", "## Enumerations", "", "| enumeration | value | name |", "|---|---|---|"]
    for enum_cls in (CommandCode, AckStatus, TelemetryFlag):
        for m in enum_cls:
            v = f"0x{m.value:02X}" if enum_cls is TelemetryFlag else str(m.value)
            out.append(f"| {enum_cls.__name__} | {v} | {m.name} |")
    return "\n".join(out) + "\n"
