"""Fault-injecting UDP proxy between the plant node and the flight-software node (both directions).

Two loopback sockets: ``plant_side`` (the plant sends its sensor packets here, and receives the commands from
here) and ``fsw_side`` (the flight software sends its commands here and receives the sensor packets from here).
Each direction runs a :class:`~ground_sim.hil.faults.FaultChannel` of the profile.  The proxy is a dumb wire
apart from the faults: it does not decode packets (the ``restart`` fault rewrites sequence counts only).
Datagrams from an address other than the configured plant / flight software are counted ``foreign`` and
dropped.  The time origin of stalls and restarts (``at_s``) is the first packet from the flight
software -- its first command starts the flight, so ``at_s`` is close to mission time; before it the
channels see ``now = 0``.  On exit (SIGINT / SIGTERM, ``timeout_s``) the stats are returned (``rlv hil proxy`` prints them as
JSON and writes ``proxy_stats.json``).
"""
from __future__ import annotations

import json
import select
import socket
import time
from pathlib import Path

from flight_sw.hil.link import LinkError, check_address
from flight_sw.hil.runtime import StopFlag, format_addr, write_ready
from ground_sim.hil.faults import FaultChannel, FaultProfile

__all__ = ["FaultProxy", "run_proxy"]


def _bind(addr) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        s.setblocking(False)
        s.bind(addr)
    except OSError as exc:
        s.close()
        raise LinkError(f"proxy: cannot bind UDP {addr[0]}:{addr[1]}: {exc.strerror or exc}") from None
    return s


class FaultProxy:
    """The proxy's sockets and channels; :meth:`step` does one select/forward round (used by :func:`run_proxy`
    and directly by tests)."""

    def __init__(self, profile: FaultProfile, plant_addr, fsw_addr, listen_plant=("127.0.0.1", 0),
                 listen_fsw=("127.0.0.1", 0), clock=time.monotonic):
        self.profile = profile
        self.plant_addr = check_address(plant_addr, "plant address")
        self.fsw_addr = check_address(fsw_addr, "fsw address")
        self.plant_side = _bind(check_address(listen_plant, "listen-plant address"))
        try:
            self.fsw_side = _bind(check_address(listen_fsw, "listen-fsw address"))
        except LinkError:
            self.plant_side.close()
            raise
        self.clock = clock
        self.t0: float | None = None
        self.sensor = FaultChannel("sensor", profile.sensor, profile.seed, 1)     # plant -> fsw
        self.command = FaultChannel("command", profile.command, profile.seed, 2)  # fsw -> plant
        self.sensor.origin = self.command.origin = None
        self.t_flight: float | None = None
        self.foreign = 0
        self.send_errors = 0

    @property
    def addresses(self) -> dict:
        return {"plant_side": self.plant_side.getsockname(), "fsw_side": self.fsw_side.getsockname()}

    def now(self) -> float:
        return 0.0 if self.t0 is None else self.clock() - self.t0

    def _drain(self, sock, expect, channel, limit=512):
        for _ in range(limit):
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                continue
            if addr != expect:
                self.foreign += 1
                continue
            if self.t0 is None:
                self.t0 = self.clock()
            if self.t_flight is None and channel is self.command:
                self.t_flight = self.now()     # the first command starts the flight: the windows' origin
                self.sensor.origin = self.command.origin = self.t_flight
            channel.submit(data, self.now())

    def _flush(self, now):
        for ch, sock, dest in ((self.sensor, self.fsw_side, self.fsw_addr),
                               (self.command, self.plant_side, self.plant_addr)):
            for data in ch.due(now):
                try:
                    sock.sendto(data, dest)
                except OSError:
                    self.send_errors += 1

    def step(self, max_wait_s: float = 0.05) -> None:
        now = self.now()
        nexts = [t for t in (self.sensor.next_due(), self.command.next_due()) if t is not None]
        wait = max_wait_s if not nexts else min(max_wait_s, max(0.0, min(nexts) - now))
        try:
            r, _, _ = select.select([self.plant_side, self.fsw_side], [], [], wait)
        except InterruptedError:  # pragma: no cover
            r = []
        if self.plant_side in r:
            self._drain(self.plant_side, self.plant_addr, self.sensor)
        if self.fsw_side in r:
            self._drain(self.fsw_side, self.fsw_addr, self.command)
        self._flush(self.now())

    def report(self) -> dict:
        return {"profile": self.profile.name, "seed": self.profile.seed,
                "plant_to_fsw": self.sensor.report(), "fsw_to_plant": self.command.report(),
                "foreign": self.foreign, "send_errors": self.send_errors,
                "run_time_s": self.now(), "flight_started_at_s": self.t_flight}

    def close(self) -> None:
        for s in (self.plant_side, self.fsw_side):
            s.close()


def run_proxy(profile: FaultProfile, plant_addr, fsw_addr, listen_plant, listen_fsw, *, timeout_s: float = 600.0,
              out_dir=None, ready_file=None, rt_priority: int = 0) -> dict:
    """Run until SIGINT/SIGTERM or ``timeout_s``; returns the stats (also written to ``out_dir``)."""
    proxy = FaultProxy(profile, plant_addr, fsw_addr, listen_plant, listen_fsw)
    from flight_sw.hil.runtime import set_realtime
    realtime = set_realtime(rt_priority) if rt_priority else "off"
    end = time.monotonic() + timeout_s
    reason = "timeout"
    try:
        a = proxy.addresses
        write_ready(ready_file, {"node": "proxy", "plant_side": format_addr(a["plant_side"]),
                                 "fsw_side": format_addr(a["fsw_side"])})
        with StopFlag() as stop:
            while time.monotonic() < end:
                if stop.stopped:
                    reason = f"signal {stop.signal_name}"
                    break
                proxy.step()
        stats = proxy.report()
    finally:
        proxy.close()
    stats["stop_reason"] = reason
    stats["realtime"] = realtime
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "proxy_stats.json").write_text(json.dumps(stats, indent=2) + "\n")
    return stats
