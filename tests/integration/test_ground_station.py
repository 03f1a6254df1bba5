"""The HIL ground station in a real headless browser (Debian's Chromium) against a short HIL flight
(``rlv hil run --t-max 15 --ground``): the live page loads with nothing fetched from elsewhere, its numbers
update as the flight goes (mission time up, altitude down), a PING round-trips (the node's COMMAND_ACK shows in
the page's log with its round trip), ABORT is refused until enabled and then takes the flight software to SAFE
(the telemetry shows the mode and the ABORTED flag), everything is recorded under --out, and a screenshot of
the page is kept as a test artefact (its path is printed)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from headless_chromium import CHROMIUM, Browser

ROOT = Path(__file__).resolve().parents[2]

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not Path(CHROMIUM).exists(),
                                 reason=f"{CHROMIUM} is absent (CI installs Debian's chromium and chromium-driver)")]


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _wait_file(path: Path, proc, timeout_s: float) -> dict:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if path.is_file():
            try:
                return json.loads(path.read_text())
            except ValueError:
                pass
        if proc.poll() is not None:
            raise AssertionError(f"rlv hil run exited early ({proc.returncode}): {proc.stderr.read()[-3000:]}")
        time.sleep(0.1)
    raise AssertionError(f"{path} did not appear within {timeout_s} s")


def _num(b, element_id):
    v = b.text(element_id)
    return None if v in ("-", "") else float(v)


def test_live_page_updates_and_commands_round_trip(tmp_path):
    out = tmp_path / "hil"
    proc = subprocess.Popen([sys.executable, "-m", "ground_sim.cli", "hil", "run", "--t-max", "15", "--ground",
                             "--ground-http", "127.0.0.1:0", "--no-compare", "--json", "--out", str(out)],
                            cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready = _wait_file(out / "ready_ground.json", proc, 300)
        url = ready["http_url"]
        assert url.startswith("http://127.0.0.1:")
        with Browser() as b:
            b.navigate(url)
            # self-contained: no element loads anything (the page's only requests are its own /api calls)
            assert b.eval("document.querySelectorAll('[src], link, iframe').length") == 0
            b.wait_for("document.body.dataset.polls > 0", 30)
            # numbers update as the flight goes: mission time up, altitude down (the vehicle descends)
            b.wait_for("document.getElementById('t_s').textContent !== '-'", 240)
            t1, h1, n1 = _num(b, "t_s"), _num(b, "altitude_m"), int(b.text("link_tlm"))
            b.wait_for(f"parseFloat(document.getElementById('t_s').textContent) > {t1 + 1.0}", 20)
            t2, h2, n2 = _num(b, "t_s"), _num(b, "altitude_m"), int(b.text("link_tlm"))
            assert t2 > t1 and h2 < h1 and n2 > n1
            assert b.text("mode") == "POWERED_DESCENT" and "ARMED" in b.text("flags")
            q = [float(x) for x in b.text("q_BI").split()]
            assert len(q) == 4 and abs(sum(x * x for x in q) - 1.0) < 0.01     # a unit quaternion shown
            assert b.eval("H.t_s.length") >= 10                          # the plots' history fills
            # PING round trip: the node's COMMAND_ACK appears in the page's command log
            b.click("b_ping")
            b.wait_for("[...document.querySelectorAll('#cmd_log tr')].some(r => r.textContent.includes('PING')"
                       " && r.textContent.includes('ACCEPTED'))", 10)
            # ABORT needs the enable box; then the flight software goes to SAFE (latched) and says so
            b.click("b_abort")
            assert "enable" in b.text("cmd_result")
            assert b.eval("document.querySelectorAll('#cmd_log tr').length") == 2     # header + PING only
            b.click("abort_enable")
            b.click("b_abort")
            b.wait_for("document.getElementById('mode').textContent === 'SAFE'", 10)
            assert "ABORTED" in b.text("flags")
            b.wait_for("[...document.querySelectorAll('#cmd_log tr')].some(r => r.textContent.includes('ABORT')"
                       " && r.textContent.includes('ACCEPTED'))", 10)
            shot = b.screenshot(tmp_path / "ground_station.png")
            print(f"\nground station screenshot: {shot}")
            assert shot.stat().st_size > 20000
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stderr[-3000:]
    r = json.loads(stdout)
    m, g = r["metrics"], r["ground"]
    assert m["final_mode"] == "safe" and "ground abort" in m["safe_reason"]
    assert [c["code"] for c in g["commands"]] == ["PING", "ABORT"]
    assert all(c["status"] == "ACCEPTED" and c["rtt_ms"] > 0 for c in g["commands"])
    assert g["link"]["rejected_total"] == 0 and g["link"]["lost"] == 0
    rows = [json.loads(line) for line in (out / "ground_telemetry.jsonl").read_text().splitlines()]
    assert len(rows) == g["telemetry_received"] >= 50
    t = [row["t_s"] for row in rows]
    assert t == sorted(t) and t[-1] >= 10.0
    assert rows[-1]["mode"] == 4                                          # Mode.SAFE in the recorded stream
    acks = [json.loads(line) for line in (out / "ground_commands.jsonl").read_text().splitlines()]
    assert sum("ack" in a for a in acks) == 2 and sum("command" in a for a in acks) == 2
    page = (out / "report.html").read_text()
    assert 'id="ground"' in page and "https://" not in page and "ground station:" in stderr
