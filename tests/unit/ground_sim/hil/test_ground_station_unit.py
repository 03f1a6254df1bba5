"""Ground station without a browser or a flight: a stand-in FSW endpoint sends TELEMETRY and answers GROUND_COMMAND
packets; the station derives the page's quantities (altitude, speed, tilt Eq. 7, mode and flag names), counts the
link, records JSONL, serves the page and its JSON API, and rejects bad commands naming the field."""
from __future__ import annotations

import json
import math
import threading
import urllib.error
import urllib.request

import numpy as np
import pytest

from flight_sw.hil.link import UdpEndpoint
from flight_sw.hil.packets import APID, AckStatus, CommandAck, CommandCode, Telemetry, TelemetryFlag
from flight_sw.modes import Mode
from ground_sim.hil.ground import GroundConfig, GroundStation, derived
from ground_sim.hil.ground_http import serve


def telemetry(t, alt, tilt_deg=10.0, mode=Mode.POWERED_DESCENT, flags=TelemetryFlag.ARMED):
    a = math.radians(tilt_deg)
    return Telemetry(t, int(mode), int(flags), 0, 1, 2, 0, 100, 3, 9000.0, (alt, 3.0, 4.0), (-30.0, 0.0, 40.0),
                     (0.0, math.sin(a / 2), 0.0, math.cos(a / 2)), (0.0, 0.01, 0.0), 2e5, 0.01, -0.02,
                     (0.0, 0.0, 0.0, 0.0), 1.5, 0.8)


def test_derived_quantities():
    d = derived(telemetry(5.0, 1200.0, tilt_deg=30.0, flags=TelemetryFlag.ARMED | TelemetryFlag.PLAN_VALID))
    assert d["altitude_m"] == 1200.0 and d["horizontal_m"] == pytest.approx(5.0)
    assert d["speed_m_s"] == pytest.approx(50.0) and d["vertical_speed_m_s"] == -30.0
    assert d["tilt_deg"] == pytest.approx(30.0) and d["rate_deg_s"] == pytest.approx(math.degrees(0.01))
    assert d["mode_name"] == "POWERED_DESCENT" and d["flag_names"] == ["ARMED", "PLAN_VALID"]
    assert d["guidance_status_name"] == "accepted" and d["thrust_kn"] == 200.0


@pytest.fixture
def rig(tmp_path):
    fsw = UdpEndpoint(("127.0.0.1", 0), accept_apids=[APID.GROUND_COMMAND], allowed_sources=None)
    st = GroundStation(GroundConfig(bind=("127.0.0.1", 0), fsw=fsw.address, http=("127.0.0.1", 0)), tmp_path)
    fsw.peer = st.ep.address
    srv, url = serve(st, ("127.0.0.1", 0))
    yield fsw, st, url, tmp_path
    srv.shutdown()
    srv.server_close()
    st.close()
    fsw.close()


def _pump_until(st, cond, n=100):
    for _ in range(n):
        st.pump(0.02)
        if cond():
            return True
    return False


def _get(url):
    with urllib.request.urlopen(url, timeout=5) as r:
        return r.status, r.headers.get("Content-Type"), r.read()


def _post(url, doc):
    req = urllib.request.Request(url, data=json.dumps(doc).encode(), method="POST",
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def test_telemetry_state_history_and_recording(rig):
    fsw, st, url, out = rig
    for k in range(20):
        fsw.send(telemetry(0.1 * k, 1000.0 - 10 * k), 0.1 * k)
    fsw.send_raw(b"\x00" * 30, st.ep.address)                         # garbage: counted, not fatal
    assert _pump_until(st, lambda: st.n_history == 20 and st.ep.receiver.total_rejected == 1)
    s = json.loads(_get(url + "api/state?since=15")[2])
    assert s["latest"]["altitude_m"] == pytest.approx(810.0) and s["latest"]["mode_name"] == "POWERED_DESCENT"
    assert s["since"] == 15 and s["next"] == 20 and s["history"]["altitude_m"] == [850.0, 840.0, 830.0, 820.0, 810.0]
    assert s["link"]["accepted"]["TELEMETRY"] == 20 and s["link"]["rejected_total"] == 1 and s["link"]["lost"] == 0
    rows = [json.loads(x) for x in (out / "ground_telemetry.jsonl").read_text().splitlines()]
    assert [r["seq"] for r in rows] == list(range(20)) and np.allclose([r["r_I_m"][0] for r in rows],
                                                                        1000.0 - 10 * np.arange(20))


def test_page_is_self_contained_and_commands_round_trip(rig):
    fsw, st, url, out = rig
    status, ctype, body = _get(url)
    page = body.decode()
    assert status == 200 and ctype.startswith("text/html")
    assert "http://" not in page and "https://" not in page and "<script src" not in page and "<link" not in page
    assert '"SCVxTime1"' in page and "__SCENARIOS__" not in page          # scenario list filled in
    assert _post(url + "api/command", {"code": "LAUNCH"}) == (
        400, {"error": "code: unknown command 'LAUNCH' (expected one of ARM, ABORT, SET_SCENARIO, PING)"})
    code, err = _post(url + "api/command", {"code": "SET_SCENARIO", "scenario_id": 999})
    assert code == 400 and "scenario_id" in err["error"]
    code, entry = _post(url + "api/command", {"code": "ping"})
    assert code == 200 and entry["code"] == "PING" and entry["status"] is None
    got = []
    assert _wait(lambda: got.extend(fsw.poll()) or got)
    pkt, addr = got[0]
    assert pkt.payload.code is CommandCode.PING and pkt.payload.token == entry["token"] and addr == st.ep.address
    fsw.send(CommandAck(CommandCode.PING, AckStatus.ACCEPTED, entry["token"], pkt.time_s), 1.0)
    assert _pump_until(st, lambda: st.commands[entry["token"]]["status"] == "ACCEPTED")
    c = json.loads(_get(url + "api/state")[2])["commands"][0]
    assert c["status"] == "ACCEPTED" and 0 < c["rtt_ms"] < 5000
    log = [json.loads(x) for x in (out / "ground_commands.jsonl").read_text().splitlines()]
    assert [("command" in x, "ack" in x) for x in log] == [(True, False), (False, True)]


def _wait(cond, n=200):
    ev = threading.Event()
    for _ in range(n):
        if cond():
            return True
        ev.wait(0.01)
    return False


def test_busy_page_port_is_one_clear_error(rig):
    from flight_sw.hil.link import LinkError
    _fsw, st, url, _out = rig
    port = int(url.rsplit(":", 1)[1].strip("/"))
    with pytest.raises(LinkError, match=rf"http: cannot serve the page on 127.0.0.1:{port}: .*--http HOST:0"):
        serve(st, ("127.0.0.1", port))
    with pytest.raises(LinkError, match="not a loopback address"):
        GroundConfig(http=("10.0.0.1", 8770)).validate()
