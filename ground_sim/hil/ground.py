"""The ground station of the HIL rig (``rlv hil ground``): receives the flight-software node's TELEMETRY and
COMMAND_ACK packets (``flight_sw/hil/PACKETS.md``), records them, serves a live page on 127.0.0.1 and sends
the ground commands (ARM, ABORT, SET_SCENARIO, PING) that the page's buttons ask for.

::

    FSW node --TELEMETRY / COMMAND_ACK--> UDP bind (the node's --ground address) --> GroundStation state
    FSW node <--GROUND_COMMAND----------- the same socket (the node accepts commands only from it)
    browser  <--HTTP 127.0.0.1: /  (the page), /api/state (JSON, polled), POST /api/command

* **Link.**  One :class:`flight_sw.hil.link.UdpEndpoint` bound to the address the node sends to, accepting only
  TELEMETRY and COMMAND_ACK from the node's address: the receiver's counters (accepted, rejected by reason,
  lost) are the page's link counters.
* **State.**  The latest telemetry record with derived quantities (altitude, speed, tilt Eq. 7, |omega|, mode
  and flag names), a history of a few quantities for the plots (one point per TELEMETRY packet, capped), and
  the command log (token, code, ack status, round trip on the station's own monotonic clock).
* **Recording** (``out_dir``): ``ground_telemetry.jsonl`` (every accepted TELEMETRY record with its receive
  time), ``ground_commands.jsonl`` (every command sent and every ack), ``ground_summary.json`` at the end.
* **End.**  SIGINT/SIGTERM, ``timeout_s``, or ``idle_timeout_s`` without telemetry after the first packet;
  the HTTP server and the socket are closed in every case.

The page and the HTTP handler are in :mod:`ground_sim.hil.ground_http`.
"""
from __future__ import annotations

import json
import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from flight_sw.hil.link import UdpEndpoint, check_address
from flight_sw.hil.packets import APID, AckStatus, CommandCode, GroundCommand, TelemetryFlag
from flight_sw.hil.runtime import DEFAULT_PORTS, LOOPBACK, StopFlag, format_addr, write_ready
from flight_sw.modes import Mode
from flight_sw.telemetry import GUID_ACCEPTED, GUID_NONE, GUID_REJECTED

__all__ = ["GroundConfig", "GroundStation", "run_ground", "derived", "HISTORY_KEYS", "GUIDANCE_STATUS",
           "DEFAULT_HTTP_PORT", "start_ground_child"]

DEFAULT_HTTP_PORT = 8770
#: quantities kept per telemetry packet for the page's plots
HISTORY_KEYS = ("t_s", "altitude_m", "speed_m_s", "tilt_deg", "thrust_kn", "mode")
HISTORY_MAX = 50000
GUIDANCE_STATUS = {int(GUID_NONE): "none", int(GUID_ACCEPTED): "accepted", int(GUID_REJECTED): "rejected"}


@dataclass
class GroundConfig:
    bind: tuple = (LOOPBACK, DEFAULT_PORTS["ground"])    # UDP: the FSW node's --ground address
    fsw: tuple = (LOOPBACK, DEFAULT_PORTS["fsw"])         # the FSW node's --bind address (commands go there)
    http: tuple = (LOOPBACK, DEFAULT_HTTP_PORT)           # the page (port 0: any free port)
    timeout_s: float | None = None                        # wall s, whole run (None: until a signal)
    idle_timeout_s: float | None = None                   # wall s without telemetry after the first packet

    def validate(self):
        self.bind = check_address(self.bind, "bind")
        self.fsw = check_address(self.fsw, "fsw")
        self.http = check_address(self.http, "http")
        for name in ("timeout_s", "idle_timeout_s"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"ground: {name} must be a positive number of seconds, got {v!r}")


def _flag_names(flags: int) -> list[str]:
    return [f.name for f in TelemetryFlag if flags & f]


def derived(rec) -> dict:
    """The telemetry record ``rec`` (:class:`flight_sw.hil.packets.Telemetry`) as a dict with the quantities the
    page shows: altitude ``r_x``, speed, vertical speed, tilt of x_B from the vertical (Eq. 7), |omega_B|, thrust
    in kN, gimbal in degrees, and the names of the mode, flags and guidance status."""
    r, v, q, w = rec.r_I_m, rec.v_I_m_s, rec.q_BI, rec.omega_B_rad_s
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2)))))
    try:
        mode = Mode(rec.mode).name
    except ValueError:
        mode = f"mode {rec.mode}"
    d = {k: getattr(rec, k) for k in rec.__dataclass_fields__}
    d.update(altitude_m=r[0], horizontal_m=math.hypot(r[1], r[2]), speed_m_s=math.sqrt(sum(x * x for x in v)),
             vertical_speed_m_s=v[0], tilt_deg=tilt, rate_deg_s=math.degrees(math.sqrt(sum(x * x for x in w))),
             thrust_kn=rec.thrust_n / 1e3, gimbal_y_deg=math.degrees(rec.gimbal_y_rad),
             gimbal_z_deg=math.degrees(rec.gimbal_z_rad), mode_name=mode, flag_names=_flag_names(rec.flags),
             guidance_status_name=GUIDANCE_STATUS.get(rec.guidance_status, str(rec.guidance_status)))
    return d


class _Recorder:
    def __init__(self, out_dir):
        self.out = Path(out_dir) if out_dir is not None else None
        self.files = {}
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            for name in ("telemetry", "commands"):
                self.files[name] = open(self.out / f"ground_{name}.jsonl", "w", buffering=1)

    def write(self, stream: str, doc: dict) -> None:
        fh = self.files.get(stream)
        if fh is not None:
            fh.write(json.dumps(doc) + "\n")

    def close(self) -> None:
        for fh in self.files.values():
            fh.close()
        self.files.clear()


class GroundStation:
    """Link, state, recording and commanding of the ground segment (module docstring).  Thread-safe: the receive
    loop (:meth:`pump`) and the HTTP threads (:meth:`snapshot`, :meth:`command`) share one lock."""

    def __init__(self, cfg: GroundConfig, out_dir=None):
        cfg.validate()
        self.cfg = cfg
        self.ep = UdpEndpoint(cfg.bind, peer=cfg.fsw, accept_apids=[APID.TELEMETRY, APID.COMMAND_ACK])
        self.lock = threading.Lock()
        self.t0 = time.monotonic()
        self.latest: dict | None = None
        self.history = {k: deque(maxlen=HISTORY_MAX) for k in HISTORY_KEYS}
        self.n_history = 0                                  # points ever appended (the page asks "since")
        self.commands: dict[int, dict] = {}
        self.next_token = 1
        self.t_first = self.t_last = None
        self.rx_times = deque(maxlen=50)
        self.recorder = _Recorder(out_dir)

    def now(self) -> float:
        """Seconds on the station's own monotonic clock (the time tag of its commands)."""
        return time.monotonic() - self.t0

    # ------------------------------------------------------------------------------------------- link
    def pump(self, timeout_s: float) -> int:
        """Receive what arrives within ``timeout_s``; returns the number of packets accepted."""
        got = self.ep.receive(timeout_s)
        t = self.now()
        with self.lock:
            for pkt, _addr in got:
                if pkt.apid == APID.TELEMETRY:
                    self._on_telemetry(pkt, t)
                else:
                    self._on_ack(pkt.payload, t)
        return len(got)

    def _on_telemetry(self, pkt, t: float) -> None:
        d = derived(pkt.payload)
        self.latest = d
        self.t_first = t if self.t_first is None else self.t_first
        self.t_last = t
        self.rx_times.append(t)
        for k in HISTORY_KEYS:
            self.history[k].append(d[k])
        self.n_history += 1
        self.recorder.write("telemetry", {"rx_s": t, "seq": pkt.seq, "time_s": pkt.time_s,
                                          **{k: v for k, v in d.items() if k != "flag_names"}})

    def _on_ack(self, ack, t: float) -> None:
        c = self.commands.get(ack.token)
        doc = {"rx_s": t, "ack": ack.code.name, "status": ack.status.name, "token": ack.token,
               "echo_time_s": ack.echo_time_s}
        if c is not None and c["status"] is None:
            c.update(status=ack.status.name, ack_s=t, rtt_ms=1e3 * (t - ack.echo_time_s))
            doc["rtt_ms"] = c["rtt_ms"]
        self.recorder.write("commands", doc)

    # ------------------------------------------------------------------------------------------- commands
    def command(self, code: str, scenario_id: int = 0) -> dict:
        """Send one ground command by name (``ARM``, ``ABORT``, ``SET_SCENARIO``, ``PING``); returns its log
        entry.  Raises ``ValueError`` naming the bad field (unknown code, scenario id out of 0..255)."""
        try:
            cc = CommandCode[str(code).upper()]
        except KeyError:
            raise ValueError(f"code: unknown command {code!r} (expected one of "
                             f"{', '.join(c.name for c in CommandCode)})") from None
        sid = int(scenario_id) if cc is CommandCode.SET_SCENARIO else 0
        with self.lock:
            token = self.next_token
            self.next_token = (self.next_token % 0xFFFFFFFF) + 1
            rec = GroundCommand(cc, sid, token)          # validates scenario_id (InterfaceError is a ValueError)
            t = self.now()
            self.ep.send(rec, t)
            entry = {"token": token, "code": cc.name, "scenario_id": sid, "sent_s": t, "status": None,
                     "ack_s": None, "rtt_ms": None}
            self.commands[token] = entry
            self.recorder.write("commands", {"tx_s": t, "command": cc.name, "scenario_id": sid, "token": token})
            return dict(entry)

    # ------------------------------------------------------------------------------------------- views
    def link_stats(self) -> dict:
        s = self.ep.stats()
        rate = 0.0
        if len(self.rx_times) >= 2 and self.rx_times[-1] > self.rx_times[0]:
            rate = (len(self.rx_times) - 1) / (self.rx_times[-1] - self.rx_times[0])
        return {"accepted": s["accepted"], "accepted_total": s["accepted_total"], "rejected": s["rejected"],
                "rejected_total": s["rejected_total"], "lost": s["lost"], "sent": s["sent"],
                "telemetry_rate_hz": rate,
                "last_packet_age_s": None if self.t_last is None else self.now() - self.t_last}

    def snapshot(self, since: int = 0) -> dict:
        """The page's JSON: latest record, link counters, history points ``since`` .. now, command log."""
        with self.lock:
            n = self.n_history
            kept = len(self.history["t_s"])
            start = max(int(since), n - kept, 0)
            hist = {k: list(self.history[k])[start - (n - kept):] for k in HISTORY_KEYS}
            return {"uptime_s": self.now(), "latest": self.latest, "link": self.link_stats(),
                    "history": hist, "since": start, "next": n,
                    "commands": [dict(c) for c in list(self.commands.values())[-50:]],
                    "udp": format_addr(self.ep.address), "fsw": format_addr(self.cfg.fsw)}

    def summary(self, stop_reason: str) -> dict:
        with self.lock:
            acks = [c for c in self.commands.values() if c["status"] is not None]
            return {"node": "ground", "stop_reason": stop_reason, "wall_time_s": self.now(),
                    "udp": format_addr(self.ep.address), "fsw": format_addr(self.cfg.fsw),
                    "telemetry_received": self.n_history, "link": self.link_stats(),
                    "commands_sent": len(self.commands), "commands_acknowledged": len(acks),
                    "commands_accepted": sum(c["status"] == AckStatus.ACCEPTED.name for c in acks),
                    "commands": list(self.commands.values())[-200:],
                    "last_telemetry": self.latest}

    def close(self) -> None:
        self.ep.close()
        self.recorder.close()


def run_ground(cfg: GroundConfig, out_dir=None, ready_file=None, on_ready=None) -> dict:
    """Run the station until a signal, ``timeout_s`` or ``idle_timeout_s``; returns (and writes to
    ``out_dir/ground_summary.json``) the summary.  ``on_ready(url)`` is called once the page is served."""
    from ground_sim.hil.ground_http import serve
    station = GroundStation(cfg, out_dir)
    server = None
    stop_reason = "signal"
    try:
        server, url = serve(station, cfg.http)
        write_ready(ready_file, {"node": "ground", "udp": format_addr(station.ep.address), "http_url": url,
                                 "pid": __import__("os").getpid()})
        if on_ready is not None:
            on_ready(url)
        t_end = None if cfg.timeout_s is None else time.monotonic() + cfg.timeout_s
        with StopFlag() as stop:
            while not stop.stopped:
                station.pump(0.05)
                if t_end is not None and time.monotonic() > t_end:
                    stop_reason = "timeout"
                    break
                idle = cfg.idle_timeout_s
                if idle is not None and station.t_last is not None and station.now() - station.t_last > idle:
                    stop_reason = "telemetry-quiet"
                    break
            else:
                stop_reason = f"signal {stop.signal_name}"
        summary = station.summary(stop_reason)
    finally:
        if server is not None:
            server.shutdown()
            server.server_close()
        station.close()
    if out_dir is not None:
        Path(out_dir, "ground_summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return summary


def start_ground_child(kids, out: Path, fsw_addr: str, http: str, udp_port: int, timeout_s: float,
                       start_timeout_s: float) -> dict:
    """``rlv hil run --ground``: start ``rlv hil ground`` as the harness's child ``ground`` (log
    ``ground.log``), wait until it serves its page, print the page's address; returns its ready info
    (``udp``: the address for the FSW node's ``--ground``, ``http_url``)."""
    import sys
    kids.start("ground", ["--bind", f"{LOOPBACK}:{udp_port}", "--fsw", fsw_addr, "--http", http,
                          "--timeout", repr(float(timeout_s)), "--out", str(out),
                          "--ready-file", str(Path(out) / "ready_ground.json"), "--json"])
    info = kids.wait_ready("ground", start_timeout_s)
    print(f"ground station: {info['http_url']} (telemetry on udp {info['udp']})", file=sys.stderr, flush=True)
    return info
