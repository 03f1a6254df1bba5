"""HTTP side of the ground station (:mod:`ground_sim.hil.ground`): the live page and its JSON API, served on a
loopback address by the standard library's threading HTTP server.

* ``GET /``              the page (:data:`PAGE`): inline style and script, nothing fetched from elsewhere;
  it polls ``/api/state`` every :data:`POLL_MS` ms and draws its plots on canvases;
* ``GET /api/state?since=N``  :meth:`GroundStation.snapshot` as JSON (history points from index ``N``);
* ``POST /api/command``  ``{"code": "PING" | "ARM" | "ABORT" | "SET_SCENARIO", "scenario_id": n}`` -> the
  command's log entry (400 with ``{"error": ...}`` naming the bad field).
"""
from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlparse

from flight_sw.hil.link import LinkError, check_address

__all__ = ["serve", "PAGE", "POLL_MS", "scenario_names"]

POLL_MS = 250


def scenario_names() -> list[str]:
    """Scenario ids of SET_SCENARIO: index into the Table 1 cases (the FSW node's ``case_names``)."""
    from gnc.guidance.cases import CASES
    return list(CASES)


class _Handler(BaseHTTPRequestHandler):
    server_version = "rlv-ground/1"

    def log_message(self, fmt, *args):   # noqa: D102 -- quiet: the station logs what matters
        pass

    def _send(self, code: int, body: bytes, ctype: str) -> None:
        self.send_response(code)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, code: int, doc) -> None:
        self._send(code, json.dumps(doc, default=str).encode(), "application/json")

    def do_GET(self):  # noqa: N802
        u = urlparse(self.path)
        if u.path in ("/", "/index.html"):
            page = PAGE.replace("__SCENARIOS__", json.dumps(scenario_names())).replace("__POLL_MS__", str(POLL_MS))
            self._send(200, page.encode(), "text/html; charset=utf-8")
        elif u.path == "/api/state":
            try:
                since = int(parse_qs(u.query).get("since", ["0"])[0])
            except ValueError:
                return self._json(400, {"error": "since: expected an integer"})
            self._json(200, self.server.station.snapshot(since))
        else:
            self._json(404, {"error": f"no such path {u.path}"})

    def do_POST(self):  # noqa: N802
        if urlparse(self.path).path != "/api/command":
            return self._json(404, {"error": "no such path"})
        try:
            n = int(self.headers.get("Content-Length", "0"))
            doc = json.loads(self.rfile.read(min(n, 4096)) or b"{}")
            if not isinstance(doc, dict):
                raise ValueError("body: expected a JSON object")
            entry = self.server.station.command(doc.get("code", ""), doc.get("scenario_id", 0))
        except (ValueError, TypeError) as exc:
            return self._json(400, {"error": str(exc)})
        self._json(200, entry)


def serve(station, addr) -> tuple[ThreadingHTTPServer, str]:
    """Start the HTTP server for ``station`` on the loopback ``addr`` (port 0: a free one) in a daemon thread;
    returns ``(server, url)``."""
    host, port = check_address(addr, "http")
    try:
        srv = ThreadingHTTPServer((host, port), _Handler)
    except OSError as exc:
        raise LinkError(f"http: cannot serve the page on {host}:{port}: {exc.strerror or exc} (another ground "
                        "station? --http HOST:0 takes any free port)") from None
    srv.daemon_threads = True
    srv.station = station
    threading.Thread(target=srv.serve_forever, name="ground-http", daemon=True).start()
    h, p = srv.server_address[:2]
    return srv, f"http://{h}:{p}/"


PAGE = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>RLV ground station</title>
<style>
body{font-family:system-ui,Helvetica,Arial,sans-serif;margin:0;background:#0f172a;color:#e2e8f0}
header{padding:10px 18px;background:#1e293b;display:flex;gap:24px;align-items:center}
header h1{font-size:18px;margin:0}#status{font-size:13px;color:#94a3b8}
#mode{font-size:20px;font-weight:700;padding:4px 12px;border-radius:4px;background:#334155}
.grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(170px,1fr));gap:8px;padding:12px 18px}
.card{background:#1e293b;border-radius:6px;padding:8px 10px}.card .k{font-size:11px;color:#94a3b8}
.card .v{font-size:20px;font-variant-numeric:tabular-nums}
.plots{display:grid;grid-template-columns:repeat(auto-fill,minmax(420px,1fr));gap:8px;padding:0 18px}
canvas{background:#111827;border-radius:6px;width:100%;height:200px}
.cmd{padding:10px 18px}button{font-size:14px;padding:6px 14px;margin-right:8px;border-radius:4px;border:0;
background:#2563eb;color:#fff;cursor:pointer}button.danger{background:#dc2626}select{font-size:14px}
table{border-collapse:collapse;font-size:12px;margin:8px 18px}td,th{border:1px solid #334155;padding:2px 8px}
.ACCEPTED{color:#4ade80}.REJECTED{color:#fbbf24}.INVALID{color:#f87171}
</style></head><body>
<header><h1>RLV ground station</h1><span id="mode">-</span><span id="flags"></span>
<span id="status">connecting...</span></header>
<div class="grid">
<div class="card"><div class="k">mission time [s]</div><div class="v" id="t_s">-</div></div>
<div class="card"><div class="k">altitude [m]</div><div class="v" id="altitude_m">-</div></div>
<div class="card"><div class="k">speed [m/s]</div><div class="v" id="speed_m_s">-</div></div>
<div class="card"><div class="k">vertical speed [m/s]</div><div class="v" id="vertical_speed_m_s">-</div></div>
<div class="card"><div class="k">distance from pad [m]</div><div class="v" id="horizontal_m">-</div></div>
<div class="card"><div class="k">tilt from vertical [deg]</div><div class="v" id="tilt_deg">-</div></div>
<div class="card"><div class="k">|omega_B| [deg/s]</div><div class="v" id="rate_deg_s">-</div></div>
<div class="card"><div class="k">attitude q_BI (q1 q2 q3, q4 scalar)</div><div class="v" id="q_BI">-</div></div>
<div class="card"><div class="k">mass [kg]</div><div class="v" id="m_kg">-</div></div>
<div class="card"><div class="k">thrust command [kN]</div><div class="v" id="thrust_kn">-</div></div>
<div class="card"><div class="k">gimbal y / z [deg]</div><div class="v" id="gimbal">-</div></div>
<div class="card"><div class="k">guidance status</div><div class="v" id="guidance_status_name">-</div></div>
<div class="card"><div class="k">guidance latency [s]</div><div class="v" id="guidance_latency_s">-</div></div>
<div class="card"><div class="k">plan age [s]</div><div class="v" id="plan_age_s">-</div></div>
<div class="card"><div class="k">plans accepted</div><div class="v" id="plans_accepted">-</div></div>
<div class="card"><div class="k">cycle slips</div><div class="v" id="cycle_slips">-</div></div>
<div class="card"><div class="k">FSW sensor accepted / rejected</div><div class="v" id="sensor">-</div></div>
<div class="card"><div class="k">ground: telemetry packets</div><div class="v" id="link_tlm">-</div></div>
<div class="card"><div class="k">ground: rejected / lost</div><div class="v" id="link_bad">-</div></div>
<div class="card"><div class="k">telemetry rate [Hz]</div><div class="v" id="link_rate">-</div></div>
<div class="card"><div class="k">last packet age [s]</div><div class="v" id="link_age">-</div></div>
</div>
<div class="plots"><canvas id="p_alt"></canvas><canvas id="p_speed"></canvas><canvas id="p_tilt"></canvas>
<canvas id="p_thrust"></canvas></div>
<div class="cmd"><button id="b_ping">PING</button><button id="b_arm">ARM</button>
<select id="scenario"></select><button id="b_scenario">SET SCENARIO</button>
<label><input type="checkbox" id="abort_enable"> enable</label>
<button id="b_abort" class="danger">ABORT</button><span id="cmd_result"></span></div>
<table id="cmd_log"><tr><th>token</th><th>command</th><th>sent [s]</th><th>ack</th><th>round trip [ms]</th></tr>
</table>
<script>
"use strict";
const SCENARIOS = __SCENARIOS__, POLL_MS = __POLL_MS__;
const H = {t_s: [], altitude_m: [], speed_m_s: [], tilt_deg: [], thrust_kn: [], mode: []};
let next = 0, polls = 0;
const $ = id => document.getElementById(id);
const f = (v, d) => (v === null || v === undefined) ? "-" : (typeof v === "number" ? v.toFixed(d) : String(v));
SCENARIOS.forEach((n, i) => { const o = document.createElement("option"); o.value = i; o.textContent = i + " " + n;
  $("scenario").appendChild(o); });
function plot(id, key, label, colour) {
  const c = $(id), w = c.width = c.clientWidth, h = c.height = c.clientHeight, g = c.getContext("2d");
  const t = H.t_s, y = H[key];
  g.fillStyle = "#94a3b8"; g.font = "12px sans-serif"; g.fillText(label, 8, 14);
  if (t.length < 2) return;
  let t0 = t[0], t1 = t[t.length - 1], y0 = Math.min(...y), y1 = Math.max(...y);
  if (t1 <= t0) t1 = t0 + 1; if (y1 <= y0) { y1 = y0 + 1; }
  const X = v => 40 + (w - 50) * (v - t0) / (t1 - t0), Y = v => h - 20 - (h - 40) * (v - y0) / (y1 - y0);
  g.fillText(y1.toPrecision(4), 2, 28); g.fillText(y0.toPrecision(4), 2, h - 22);
  g.fillText(t0.toFixed(1) + " s", 40, h - 4); g.fillText(t1.toFixed(1) + " s", w - 60, h - 4);
  for (let i = 1; i < t.length; i++) if (H.mode[i] !== H.mode[i - 1]) {   // mode changes
    g.strokeStyle = "#f59e0b"; g.beginPath(); g.moveTo(X(t[i]), 20); g.lineTo(X(t[i]), h - 20); g.stroke(); }
  g.strokeStyle = colour; g.lineWidth = 1.5; g.beginPath(); g.moveTo(X(t[0]), Y(y[0]));
  for (let i = 1; i < t.length; i++) g.lineTo(X(t[i]), Y(y[i]));
  g.stroke();
}
function render(s) {
  const L = s.latest, k = s.link;
  $("status").textContent = "udp " + s.udp + " <- FSW " + s.fsw + "  |  up " + s.uptime_s.toFixed(0) + " s";
  if (L) {
    $("mode").textContent = L.mode_name; $("flags").textContent = L.flag_names.join(" ");
    for (const [id, d] of [["t_s", 2], ["altitude_m", 1], ["speed_m_s", 1], ["vertical_speed_m_s", 1],
        ["horizontal_m", 1], ["tilt_deg", 2], ["rate_deg_s", 2], ["m_kg", 1], ["thrust_kn", 1],
        ["guidance_latency_s", 2], ["plan_age_s", 1], ["plans_accepted", 0], ["cycle_slips", 0],
        ["guidance_status_name", 0]]) $(id).textContent = f(L[id], d);
    $("gimbal").textContent = f(L.gimbal_y_deg, 2) + " / " + f(L.gimbal_z_deg, 2);
    $("q_BI").textContent = L.q_BI.map(v => v.toFixed(3)).join(" ");
    $("sensor").textContent = L.sensor_accepted + " / " + L.sensor_rejected;
  }
  $("link_tlm").textContent = k.accepted.TELEMETRY; $("link_bad").textContent = k.rejected_total + " / " + k.lost;
  $("link_rate").textContent = f(k.telemetry_rate_hz, 1); $("link_age").textContent = f(k.last_packet_age_s, 2);
  for (const key in H) H[key].push(...s.history[key]);
  next = s.next;
  plot("p_alt", "altitude_m", "altitude [m]", "#38bdf8"); plot("p_speed", "speed_m_s", "speed [m/s]", "#a78bfa");
  plot("p_tilt", "tilt_deg", "tilt from vertical [deg]", "#34d399");
  plot("p_thrust", "thrust_kn", "thrust command [kN]", "#f472b6");
  const rows = s.commands.slice().reverse().map(c => "<tr><td>" + c.token + "</td><td>" + c.code +
    (c.code === "SET_SCENARIO" ? " " + c.scenario_id : "") + "</td><td>" + f(c.sent_s, 2) + "</td><td class=\"" +
    (c.status || "") + "\">" + (c.status || "waiting") + "</td><td>" + f(c.rtt_ms, 1) + "</td></tr>");
  $("cmd_log").innerHTML = "<tr><th>token</th><th>command</th><th>sent [s]</th><th>ack</th>" +
    "<th>round trip [ms]</th></tr>" + rows.join("");
  document.body.dataset.polls = ++polls;
}
async function poll() {
  try { const r = await fetch("/api/state?since=" + next, {cache: "no-store"}); render(await r.json()); }
  catch (e) { $("status").textContent = "no connection to the ground station (" + e + ")"; }
  setTimeout(poll, POLL_MS);
}
async function send(code, extra) {
  const r = await fetch("/api/command", {method: "POST", headers: {"Content-Type": "application/json"},
    body: JSON.stringify(Object.assign({code: code}, extra || {}))});
  const d = await r.json(); $("cmd_result").textContent = r.ok ? (code + " sent, token " + d.token) : d.error;
}
$("b_ping").onclick = () => send("PING"); $("b_arm").onclick = () => send("ARM");
$("b_scenario").onclick = () => send("SET_SCENARIO", {scenario_id: Number($("scenario").value)});
$("b_abort").onclick = () => { if ($("abort_enable").checked) send("ABORT");
  else $("cmd_result").textContent = "tick 'enable' first: ABORT puts the vehicle in SAFE (latched)"; };
poll();
</script></body></html>
"""
