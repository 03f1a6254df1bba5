"""The real-time plant node against a scripted in-thread flight-software stub (loopback, a few seconds of a
vacuum drop at 4x real time).  No assertion on wall-clock speed: only on what was applied and counted."""
from __future__ import annotations

import socket
import threading

import pytest

from flight_sw.hil.link import UdpEndpoint
from flight_sw.hil.packets import APID
from gnc.interfaces import ActuatorCommand, SensorData
from ground_sim.hil.plant_node import PlantNodeConfig, run_plant_node, safe_command
from ground_sim.plant.config import InitialState
from ground_sim.plant.plant import TELEMETRY_COLUMNS, Plant

import sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from gs_helpers import make_cfg  # noqa: E402

H0 = 60.0     # m: a vacuum drop from 60 m lasts 3.5 s of simulated time


def initial():
    return InitialState(14000.0, (H0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))


def initial_sensor():
    i = initial()
    return SensorData(0.0, i.mass_kg, i.r_I_m, i.v_I_m_s, i.q_BI, i.omega_B_rad_s)


class Stub(threading.Thread):
    """Answers every SENSOR packet with ``law(sensor)`` until ``stop_after_s`` (simulated), replying to the
    packet's source.  Bounded: exits after ``max_wall_s`` or when told."""

    def __init__(self, law, stop_after_s=1e9, max_wall_s=30.0):
        super().__init__(daemon=True)
        self.ep = UdpEndpoint(accept_apids=[APID.SENSOR], allowed_sources=None)
        self.law, self.stop_after_s, self.max_wall_s = law, stop_after_s, max_wall_s
        self.done = threading.Event()
        self.answered = 0

    def run(self):
        import time
        t_end = time.monotonic() + self.max_wall_s
        try:
            while not self.done.is_set() and time.monotonic() < t_end:
                for pkt, addr in self.ep.receive(0.05):
                    s = pkt.payload
                    if s.t_s <= self.stop_after_s:
                        self.ep.send(self.law(s), s.t_s, addr=addr)
                        self.answered += 1
        finally:
            self.ep.close()


def factory(holder):
    def make(first_cmd):
        p = Plant(initial(), make_cfg(), t_max_s=20.0, initial_actuators=first_cmd)
        holder.append(p)
        return p
    return make


def cfg_for(stub, **kw):
    base = dict(rate_hz=100.0, speed=4.0, bind=("127.0.0.1", 0), fsw=stub.ep.address, stale_timeout_s=0.5,
                wait_first_s=5.0, timeout_s=60.0)
    base.update(kw)
    return PlantNodeConfig(**base)


def test_safe_command_definition():
    last = ActuatorCommand(1.0, 3e5, 0.05, -0.02, (0.1, 0.2, 0.3, 0.4))
    s = safe_command(2.0, last)
    assert (s.t_s, s.thrust_n, s.gimbal_y_rad, s.gimbal_z_rad, s.fin_rad) == (2.0, 3e5, 0.0, 0.0, (0.0,) * 4)
    assert safe_command(0.0, None).thrust_n == 0.0


def test_drop_to_touchdown_with_a_responsive_stub(tmp_path):
    law = lambda s: ActuatorCommand(s.t_s, 0.0, 0.01, 0.0, (0.02, 0.0, 0.0, 0.0))   # noqa: E731
    stub = Stub(law)
    stub.start()
    plants = []
    try:
        s = run_plant_node(initial_sensor(), factory(plants), cfg_for(stub), out_dir=tmp_path,
                           truth_columns=TELEMETRY_COLUMNS)
    finally:
        stub.done.set()
        stub.join(5.0)
    assert s["stop_reason"] == "touchdown"
    c = s["commands"]
    assert c["fresh"] + c["held"] == s["ticks"] and c["safe"] == 0
    assert c["fresh"] > 0 and c["future_ignored"] == 0
    assert s["link"]["accepted"]["ACTUATOR"] == c["accepted_packets"] <= s["ticks"] + 1
    assert s["link"]["sent"]["SENSOR"] == s["ticks"] + 1            # handshake sample + one per tick
    assert s["pacing"]["n"] == s["ticks"] and s["rtt"]["n"] >= 1
    assert plants[0].last_command.gimbal_y_rad == 0.01               # the stub's command reached the plant
    assert s["plant"]["event"] == "touchdown" and 3.0 < s["sim_time_s"] < 4.0
    assert (tmp_path / "plant_summary.json").is_file() and (tmp_path / "truth.csv").is_file()


def test_stale_commands_trigger_the_safe_command():
    law = lambda s: ActuatorCommand(s.t_s, 7e4, 0.03, -0.01, (0.1, 0.1, 0.1, 0.1))   # noqa: E731
    stub = Stub(law, stop_after_s=1.0)
    stub.start()
    plants = []
    try:
        s = run_plant_node(initial_sensor(), factory(plants), cfg_for(stub, stale_timeout_s=0.2))
    finally:
        stub.done.set()
        stub.join(5.0)
    c = s["commands"]
    assert c["safe_episodes"] == 1 and c["safe"] > 0
    # silence from t = 1.01 s on: the last answered sample is t = 1.00, safe once its age exceeds 0.2 s
    assert c["first_safe_t_s"] == pytest.approx(1.21, abs=0.011)
    last = plants[0].last_command
    assert (last.thrust_n, last.gimbal_y_rad, last.gimbal_z_rad, last.fin_rad) == (7e4, 0.0, 0.0, (0.0,) * 4)
    assert s["stop_reason"] == "touchdown"


def test_no_flight_software_ends_cleanly_and_releases_the_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tmp:
        tmp.bind(("127.0.0.1", 0))
        port = tmp.getsockname()[1]
    with UdpEndpoint() as silent:
        cfg = PlantNodeConfig(bind=("127.0.0.1", port), fsw=silent.address, wait_first_s=0.3,
                              handshake_period_s=0.1)
        s = run_plant_node(initial_sensor(), factory([]), cfg)
        assert s["stop_reason"] == "no-command" and s["ticks"] == 0 and s["handshake_sends"] >= 1
        # the copies are the same packet: one accepted, the rest duplicates at the receiver
        silent.receiver.accept_apids = frozenset([APID.SENSOR])
        silent.receiver.accepted = {"SENSOR": 0}
        got = silent.poll()
        assert len(got) == 1 and silent.receiver.rejected["duplicate"] == s["handshake_sends"] - 1
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as again:
        again.bind(("127.0.0.1", port))          # released


def test_run_timeout_stops_the_loop():
    law = lambda s: ActuatorCommand(s.t_s, 0.0)   # noqa: E731
    stub = Stub(law)
    stub.start()
    try:
        s = run_plant_node(initial_sensor(), factory([]), cfg_for(stub, speed=1.0, timeout_s=0.4))
    finally:
        stub.done.set()
        stub.join(5.0)
    assert s["stop_reason"] == "timeout" and 0 < s["ticks"] < 350


def test_config_validation():
    with pytest.raises(ValueError, match="speed"):
        PlantNodeConfig(speed=0.0).validate()
