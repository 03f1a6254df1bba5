"""The XTCE export describes exactly the packet table of flight_sw.hil.packets (the table PACKETS.md is made
from): every APID, every payload scalar in order with its size and kind, the CRC trailer, the header bit
fields, the enumerations; the shipped file is the generated one; rlv hil xtce writes it."""
from __future__ import annotations

import struct
import xml.etree.ElementTree as ET

import pytest

from flight_sw.hil import packets as P
from flight_sw.hil import xtce as X
from flight_sw.modes import Mode

NS = {"x": X.XTCE_NS}


@pytest.fixture(scope="module")
def root():
    return ET.fromstring(X.render_xtce())


def _types(root) -> dict:
    """Type name -> (bits, 'float' | 'int' | 'enum', {value: label})."""
    out = {}
    for tset in ("x:TelemetryMetaData/x:ParameterTypeSet", "x:CommandMetaData/x:ArgumentTypeSet"):
        for t in root.find(tset, NS):
            enc = next(iter(t.findall("x:FloatDataEncoding", NS) + t.findall("x:IntegerDataEncoding", NS)))
            kind = "float" if "Float" in t.tag else "enum" if "Enumerated" in t.tag else "int"
            labels = {int(e.get("value")): e.get("label") for e in t.findall(".//x:Enumeration", NS)}
            if kind == "float":
                assert enc.get("encoding") == "IEEE754_1985"
            else:
                assert enc.get("encoding") == "unsigned"
            out[f"/{X.SPACE_SYSTEM}/{t.get('name')}"] = (int(enc.get("sizeInBits")), kind, labels)
            out[t.get("name")] = out[f"/{X.SPACE_SYSTEM}/{t.get('name')}"]
    return out


def _expected_scalars(spec):
    for f in spec.fields:
        names = [f.name] if f.count == 1 else [f"{f.name}_{i}" for i in range(1, f.count + 1)]
        for n in names:
            yield n, f


def test_every_packet_and_parameter_matches_the_table(root):
    types = _types(root)
    subs = {s.get("name"): s for s in root.findall("x:SpaceSystem", NS)}
    assert set(subs) == {s.name for s in P.SPECS.values()}
    for spec in P.SPECS.values():
        ss = subs[spec.name]
        if spec.ptype == P.TM:
            c = ss.find("x:TelemetryMetaData/x:ContainerSet/x:SequenceContainer", NS)
            entries = [e.get("parameterRef") for e in c.find("x:EntryList", NS)]
            items = {p.get("name"): p.get("parameterTypeRef")
                     for p in ss.findall("x:TelemetryMetaData/x:ParameterSet/x:Parameter", NS)}
            base = c.find("x:BaseContainer", NS)
            assert base.get("containerRef") == f"/{X.SPACE_SYSTEM}/CCSDSPacket"
            comp = {x.get("parameterRef").rsplit("/", 1)[1]: int(x.get("value"))
                    for x in base.findall(".//x:Comparison", NS)}
            assert comp == {"ccsds_apid": spec.apid, "ccsds_type": P.TM}
        else:
            mc = ss.find("x:CommandMetaData/x:MetaCommandSet/x:MetaCommand", NS)
            cc = mc.find("x:CommandContainer", NS)
            entries = [e.get("argumentRef") for e in cc.find("x:EntryList", NS)]
            items = {a.get("name"): a.get("argumentTypeRef") for a in mc.findall("x:ArgumentList/x:Argument", NS)}
            assign = {a.get("argumentName"): int(a.get("argumentValue")) for a in mc.findall(".//x:ArgumentAssignment", NS)}
            assert assign["ccsds_apid"] == spec.apid and assign["ccsds_type"] == P.TC
            assert assign["ccsds_length"] == spec.packet_size - P.HEADER_SIZE - 1
            assert assign["ccsds_seq_flags"] == 0b11 and assign["ccsds_sec_hdr_flag"] == 1
        expected = list(_expected_scalars(spec))
        assert entries == [n for n, _ in expected] + ["crc"], spec.name
        bits = 0
        for name, f in expected:
            size, kind, labels = types[items[name]]
            assert size == 8 * struct.calcsize(">" + f.fmt), (spec.name, name)
            assert (kind == "float") == (f.fmt == "d"), (spec.name, name)
            bits += size
        assert types[items["crc"]][:2] == (16, "int")
        assert bits == 8 * spec.payload_size                                  # the payload, bit for bit
        assert X.HEADER_FIELDS and sum(b for *_, b in X.HEADER_FIELDS) + bits + 16 == 8 * spec.packet_size


def test_enumerations_match_the_codes(root):
    types = _types(root)
    assert types["CommandCode_t"][2] == {c.value: c.name for c in P.CommandCode}
    assert types["AckStatus_t"][2] == {c.value: c.name for c in P.AckStatus}
    assert types["Mode_t"][2] == {m.value: m.name for m in Mode}
    tlm = next(s for s in root.findall("x:SpaceSystem", NS) if s.get("name") == "TELEMETRY")
    mode = next(p for p in tlm.iter(f"{{{X.XTCE_NS}}}Parameter") if p.get("name") == "mode")
    assert mode.get("parameterTypeRef").endswith("Mode_t")


def test_header_container_is_the_primary_header_and_time_tag(root):
    c = root.find("x:TelemetryMetaData/x:ContainerSet/x:SequenceContainer", NS)
    assert c.get("name") == "CCSDSPacket" and c.get("abstract") == "true"
    types = _types(root)
    params = {p.get("name"): p.get("parameterTypeRef") for p in root.findall("x:TelemetryMetaData/x:ParameterSet/x:Parameter", NS)}
    entries = [e.get("parameterRef") for e in c.find("x:EntryList", NS)]
    assert entries == [n for n, *_ in X.HEADER_FIELDS]
    assert [types[params[n]][0] for n in entries] == [3, 1, 1, 11, 2, 14, 16, 64]


def test_shipped_file_is_generated(tmp_path):
    assert X.XTCE_FILE.read_text() == X.render_xtce(), "run: python -m flight_sw.hil.xtce --write"


def test_rlv_hil_xtce_writes_the_file(tmp_path, capsys):
    from ground_sim.cli import main
    out = tmp_path / "sub" / "rlv.xml"
    assert main(["hil", "xtce", "--out", str(out)]) == 0
    assert out.read_text() == X.render_xtce()
    assert str(out) in capsys.readouterr().out
