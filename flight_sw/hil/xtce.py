"""XTCE (OMG XML Telemetric and Command Exchange, v1.2) description of the HIL packet table, generated from
:data:`flight_sw.hil.packets.SPECS` -- the same table as ``PACKETS.md`` -- for mission-control tools such as
Yamcs.

Layout of the document (namespace :data:`XTCE_NS`)::

    SpaceSystem RLV_HIL
      TelemetryMetaData  types (float64, uint8/16/32, the CCSDS header bit fields, enumerations),
                         the header parameters, the abstract container CCSDSPacket (primary header + time tag)
      CommandMetaData    argument types, the abstract MetaCommand CCSDSCommand (the same header)
      SpaceSystem <NAME> one per APID: TM packets as a SequenceContainer based on CCSDSPacket restricted to
                         its APID; TC packets as a MetaCommand based on CCSDSCommand with the APID (and the
                         fixed header bits) assigned.  Payload fields in table order; a field of ``count > 1``
                         becomes ``count`` scalars ``<field>_1 .. <field>_<count>``; the CRC-16 trailer is the
                         last entry ``crc``.

Byte order is big-endian (XTCE's default, most significant byte first), as on the link.  The enumerated fields
(``mode``, ``code``, ``status``) carry their enumeration labels (:class:`flight_sw.modes.Mode`,
:class:`~flight_sw.hil.packets.CommandCode`, :class:`~flight_sw.hil.packets.AckStatus`).

``python -m flight_sw.hil.xtce --write`` writes :data:`XTCE_FILE` next to ``PACKETS.md``; ``rlv hil xtce --out
FILE`` writes it anywhere.  ``tests/unit/flight_sw/hil/test_xtce.py`` parses it and compares every packet and
parameter with the table.
"""
from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from flight_sw.hil.packets import (CRC_SIZE, HEADER_SIZE, SEQ_FLAGS_UNSEGMENTED, SPECS, TC, TIME_TAG_SIZE,
                                   AckStatus, CommandCode, PacketSpec)
from flight_sw.modes import Mode

__all__ = ["XTCE_NS", "XTCE_FILE", "SPACE_SYSTEM", "HEADER_FIELDS", "FMT_TYPES", "ENUM_FIELDS", "scalar_names",
           "render_xtce", "write_xtce"]

XTCE_NS = "http://www.omg.org/spec/XTCE/20180204"
XTCE_FILE = Path(__file__).with_name("PACKETS.xtce.xml")
SPACE_SYSTEM = "RLV_HIL"
#: the CCSDS primary header (bit fields, in order) and the secondary header (time tag): (name, type, bits)
HEADER_FIELDS = (("ccsds_version", "uint3_t", 3), ("ccsds_type", "uint1_t", 1), ("ccsds_sec_hdr_flag", "uint1_t", 1),
                 ("ccsds_apid", "uint11_t", 11), ("ccsds_seq_flags", "uint2_t", 2),
                 ("ccsds_seq_count", "uint14_t", 14), ("ccsds_length", "uint16_t", 16),
                 ("time_tag_s", "float64_t", 64))
#: struct format code -> (type name, bits, float?)
FMT_TYPES = {"d": ("float64_t", 64, True), "B": ("uint8_t", 8, False), "H": ("uint16_t", 16, False),
             "I": ("uint32_t", 32, False)}
#: (packet, field) -> enumeration carried by that uint8 field
ENUM_FIELDS = {("TELEMETRY", "mode"): Mode, ("COMMAND_ACK", "code"): CommandCode,
               ("COMMAND_ACK", "status"): AckStatus, ("GROUND_COMMAND", "code"): CommandCode}

assert sum(b for _, _, b in HEADER_FIELDS) == 8 * (HEADER_SIZE + TIME_TAG_SIZE)


def scalar_names(spec: PacketSpec) -> list[tuple[str, object]]:
    """``[(scalar name, Field)]`` of a packet's payload in order (``count > 1`` expanded, 1-based)."""
    out = []
    for f in spec.fields:
        if f.count == 1:
            out.append((f.name, f))
        else:
            out.extend((f"{f.name}_{i}", f) for i in range(1, f.count + 1))
    return out


def _q(tag: str) -> str:
    return f"{{{XTCE_NS}}}{tag}"


def _el(parent, tag: str, **attrs):
    return ET.SubElement(parent, _q(tag), {k.rstrip("_"): str(v) for k, v in attrs.items()})


def _int_type(parent, kind: str, name: str, bits: int):
    t = _el(parent, f"Integer{kind}Type", name=name, signed="false", sizeInBits=bits)
    _el(t, "UnitSet")
    _el(t, "IntegerDataEncoding", sizeInBits=bits, encoding="unsigned")


def _types(parent, kind: str) -> None:
    """Every data type, as ``Parameter`` (``kind="Parameter"``) or ``Argument`` types."""
    t = _el(parent, f"Float{kind}Type", name="float64_t", sizeInBits=64)
    _el(t, "UnitSet")
    _el(t, "FloatDataEncoding", sizeInBits=64, encoding="IEEE754_1985")
    for name, bits in (("uint8_t", 8), ("uint16_t", 16), ("uint32_t", 32), ("uint1_t", 1), ("uint2_t", 2),
                       ("uint3_t", 3), ("uint11_t", 11), ("uint14_t", 14)):
        _int_type(parent, kind, name, bits)
    for enum_cls in (Mode, CommandCode, AckStatus):
        t = _el(parent, f"Enumerated{kind}Type", name=f"{enum_cls.__name__}_t")
        _el(t, "UnitSet")
        _el(t, "IntegerDataEncoding", sizeInBits=8, encoding="unsigned")
        lst = _el(t, "EnumerationList")
        for m in enum_cls:
            _el(lst, "Enumeration", value=int(m.value), label=m.name)


def _type_of(spec: PacketSpec, f) -> str:
    enum_cls = ENUM_FIELDS.get((spec.name, f.name))
    return f"/{SPACE_SYSTEM}/{enum_cls.__name__}_t" if enum_cls else f"/{SPACE_SYSTEM}/{FMT_TYPES[f.fmt][0]}"


def _describe(el, f) -> None:
    el.set("shortDescription", f"{f.doc} [{f.unit}]" if f.unit not in ("-", "") else f.doc)


def _root_telemetry(ss) -> None:
    tm = _el(ss, "TelemetryMetaData")
    _types(_el(tm, "ParameterTypeSet"), "Parameter")
    ps = _el(tm, "ParameterSet")
    for name, typ, _bits in HEADER_FIELDS:
        _el(ps, "Parameter", name=name, parameterTypeRef=typ)
    cs = _el(tm, "ContainerSet")
    c = _el(cs, "SequenceContainer", name="CCSDSPacket", abstract="true",
            shortDescription="CCSDS 133.0-B-2 primary header + float64 time tag (secondary header)")
    el = _el(c, "EntryList")
    for name, _typ, _bits in HEADER_FIELDS:
        _el(el, "ParameterRefEntry", parameterRef=name)


def _root_commands(ss) -> None:
    cm = _el(ss, "CommandMetaData")
    _types(_el(cm, "ArgumentTypeSet"), "Argument")
    mcs = _el(cm, "MetaCommandSet")
    mc = _el(mcs, "MetaCommand", name="CCSDSCommand", abstract="true",
             shortDescription="CCSDS 133.0-B-2 primary header + float64 time tag (secondary header)")
    al = _el(mc, "ArgumentList")
    for name, typ, _bits in HEADER_FIELDS:
        _el(al, "Argument", name=name, argumentTypeRef=typ)
    cc = _el(mc, "CommandContainer", name="CCSDSCommand_container")
    el = _el(cc, "EntryList")
    for name, _typ, _bits in HEADER_FIELDS:
        _el(el, "ArgumentRefEntry", argumentRef=name)


def _tm_packet(ss, spec: PacketSpec) -> None:
    tm = _el(ss, "TelemetryMetaData")
    ps = _el(tm, "ParameterSet")
    for name, f in scalar_names(spec):
        _describe(_el(ps, "Parameter", name=name, parameterTypeRef=_type_of(spec, f)), f)
    _el(ps, "Parameter", name="crc", parameterTypeRef=f"/{SPACE_SYSTEM}/uint16_t",
        shortDescription="CRC-16/CCITT-FALSE over all preceding bytes")
    cs = _el(tm, "ContainerSet")
    c = _el(cs, "SequenceContainer", name=spec.name, shortDescription=f"{spec.direction}: {spec.doc}")
    el = _el(c, "EntryList")
    for name, _f in scalar_names(spec):
        _el(el, "ParameterRefEntry", parameterRef=name)
    _el(el, "ParameterRefEntry", parameterRef="crc")
    base = _el(c, "BaseContainer", containerRef=f"/{SPACE_SYSTEM}/CCSDSPacket")
    cl = _el(_el(base, "RestrictionCriteria"), "ComparisonList")
    _el(cl, "Comparison", parameterRef=f"/{SPACE_SYSTEM}/ccsds_apid", value=spec.apid)
    _el(cl, "Comparison", parameterRef=f"/{SPACE_SYSTEM}/ccsds_type", value=spec.ptype)


def _tc_packet(ss, spec: PacketSpec) -> None:
    cm = _el(ss, "CommandMetaData")
    mcs = _el(cm, "MetaCommandSet")
    mc = _el(mcs, "MetaCommand", name=spec.name, shortDescription=f"{spec.direction}: {spec.doc}")
    base = _el(mc, "BaseMetaCommand", metaCommandRef=f"/{SPACE_SYSTEM}/CCSDSCommand")
    aal = _el(base, "ArgumentAssignmentList")
    data_length = TIME_TAG_SIZE + spec.payload_size + CRC_SIZE - 1
    for name, value in (("ccsds_version", 0), ("ccsds_type", TC), ("ccsds_sec_hdr_flag", 1),
                        ("ccsds_apid", spec.apid), ("ccsds_seq_flags", SEQ_FLAGS_UNSEGMENTED),
                        ("ccsds_length", data_length)):
        _el(aal, "ArgumentAssignment", argumentName=name, argumentValue=value)
    al = _el(mc, "ArgumentList")
    for name, f in scalar_names(spec):
        _describe(_el(al, "Argument", name=name, argumentTypeRef=_type_of(spec, f)), f)
    _el(al, "Argument", name="crc", argumentTypeRef=f"/{SPACE_SYSTEM}/uint16_t",
        shortDescription="CRC-16/CCITT-FALSE over all preceding bytes (computed by the sender)")
    cc = _el(mc, "CommandContainer", name=f"{spec.name}_container")
    el = _el(cc, "EntryList")
    for name, _f in scalar_names(spec):
        _el(el, "ArgumentRefEntry", argumentRef=name)
    _el(el, "ArgumentRefEntry", argumentRef="crc")
    _el(cc, "BaseContainer", containerRef=f"/{SPACE_SYSTEM}/CCSDSCommand_container")


def render_xtce() -> str:
    """The XTCE document of :data:`~flight_sw.hil.packets.SPECS` (module docstring), as text.

    Returns
    -------
    str
        UTF-8 XML, deterministic (same table, same text).
    """
    ET.register_namespace("xtce", XTCE_NS)
    ss = ET.Element(_q("SpaceSystem"), {"name": SPACE_SYSTEM, "shortDescription":
                                        "RLV GNC hardware-in-the-loop link (generated from "
                                        "flight_sw/hil/packets.py; do not edit)"})
    _root_telemetry(ss)
    _root_commands(ss)
    for spec in SPECS.values():
        sub = _el(ss, "SpaceSystem", name=spec.name, shortDescription=f"APID 0x{spec.apid:03X}, "
                  f"{spec.packet_size} bytes")
        (_tc_packet if spec.ptype == TC else _tm_packet)(sub, spec)
    ET.indent(ss, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(ss, encoding="unicode") + "\n"


def write_xtce(path: str | Path = XTCE_FILE) -> Path:
    """Write :func:`render_xtce` to ``path`` (default :data:`XTCE_FILE`, next to ``PACKETS.md``); returns it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render_xtce())
    return path


def main(argv=None) -> int:  # pragma: no cover - tiny CLI
    argv = sys.argv[1:] if argv is None else argv
    if "--write" in argv:
        print(f"wrote {write_xtce()}")
    else:
        sys.stdout.write(render_xtce())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
