"""``rlv hil ...`` as real subprocesses on 127.0.0.1: a short HIL flight without and with faults (vs the in-process
loop), the flight-software node's ground commands and missing-sample handling, and clean shutdown of the plant
and proxy nodes on SIGTERM.  Every child runs in its own process group and is killed in a ``finally``; every
wait is bounded.  No assertion on wall-clock speed."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flight_sw.hil.link import UdpEndpoint
from flight_sw.hil.packets import APID, AckStatus, CommandCode, GroundCommand, TelemetryFlag
from gnc.interfaces import SensorData

ROOT = Path(__file__).resolve().parents[2]
T_MAX = 2.0          # s of simulated flight per HIL run (the handshake and start-up dominate the wall time)


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _rlv(args, timeout):
    return subprocess.run([sys.executable, "-m", "ground_sim.cli"] + args, capture_output=True, text=True,
                          timeout=timeout, cwd=str(ROOT), env=_env())


def _alive(pid) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # pragma: no cover
        return True
    # a zombie is not a live process
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def _free_ports(n):
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


class Child:
    """A node as a subprocess in its own process group, always killed on exit."""

    def __init__(self, args, tmp: Path, name: str):
        self.ready = tmp / f"ready_{name}.json"
        self.p = subprocess.Popen([sys.executable, "-m", "ground_sim.cli"] + args + ["--ready-file", str(self.ready)],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=str(ROOT),
                                  env=_env(), start_new_session=True)

    def wait_ready(self, timeout):
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if self.ready.is_file():
                return json.loads(self.ready.read_text())
            if self.p.poll() is not None:
                raise AssertionError(f"node exited early: {self.p.communicate()}")
            time.sleep(0.05)
        raise AssertionError("node not ready in time")

    def terminate(self, timeout=30):
        self.p.send_signal(signal.SIGTERM)
        out, err = self.p.communicate(timeout=timeout)
        return self.p.returncode, out, err

    def kill(self):
        if self.p.poll() is None:
            try:
                os.killpg(self.p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.p.wait(timeout=10)


# ------------------------------------------------------------------------------------------------ rlv hil run
def _run(tmp, *extra):
    r = _rlv(["hil", "run", "--t-max", str(T_MAX), "--json", "--out", str(tmp), *extra], timeout=400)
    assert r.returncode == 0, r.stderr[-3000:]
    rep = json.loads(r.stdout)
    # no orphans: the three nodes and the guidance worker are gone
    pids = [json.loads((tmp / f"ready_{n}.json").read_text())["pid"] for n in ("plant", "fsw")]
    pids.append(json.loads((tmp / "fsw_summary.json").read_text())["guidance_worker"]["pid"])
    for pid in pids:
        assert not _alive(pid), f"process {pid} survived the run"
    assert rep["exit_codes"] == {"plant": 0, "fsw": 0, "proxy": 0}
    assert rep["complete"]
    return rep


def test_hil_run_without_faults_matches_the_in_process_loop(tmp_path):
    rep = _run(tmp_path)
    m = rep["metrics"]
    ticks = int(round(T_MAX * 100))
    assert m["ended_by"] == "time_limit"
    plant_rx, fsw_rx, proxy = rep["link"]["plant_rx"], rep["link"]["fsw_rx"], rep["link"]["proxy"]
    plant = json.loads((tmp_path / "plant_summary.json").read_text())
    assert plant["ticks"] == ticks
    # every sample reached the flight software once, every command the plant once; nothing lost or rejected
    # except the handshake's re-sent copies (duplicates of one packet)
    assert fsw_rx["accepted"]["SENSOR"] == ticks + 1 and fsw_rx["lost"] == 0
    assert set(k for k, v in fsw_rx["rejected"].items() if v) <= {"duplicate"}
    assert fsw_rx["rejected"]["duplicate"] == plant["handshake_sends"] - 1
    assert proxy["plant_to_fsw"]["received"] == proxy["plant_to_fsw"]["sent"] == ticks + plant["handshake_sends"]
    # (the answer to the last sample arrives after the plant has stopped)
    # (re-sent answers to the handshake sample, when the plant took long to build, are accepted: new packets)
    resent = rep["fsw_counters"].get("handshake_answers_resent", 0)
    assert plant_rx["accepted"]["ACTUATOR"] == ticks + resent and fsw_rx["sent"]["ACTUATOR"] == ticks + 1 + resent
    assert plant_rx["rejected_total"] == 0
    c = rep["plant_commands"]
    assert c["fresh"] + c["held"] == ticks and c["safe"] == 0
    for key in ("control_jitter", "plant_pacing", "round_trip", "guidance_latency"):
        assert rep[key]["n"] > 0 and rep[key]["max_ms"] >= rep[key]["p99_ms"] >= rep[key]["p50_ms"] >= 0
    cmp_ = rep["comparison"]
    assert cmp_["same_plans"] and cmp_["matched"], cmp_
    assert (tmp_path / "hil_report.json").is_file() and (tmp_path / "truth.csv").is_file()


def test_lockstep_hil_flight_is_the_in_process_flight_bit_for_bit(tmp_path):
    rep = _run(tmp_path, "--lockstep")
    c = rep["plant_commands"]
    assert c["fresh"] == int(round(T_MAX * 100)) and c["held"] == 0 and c["safe"] == 0
    cmp_ = rep["comparison"]
    assert cmp_["same_plans"] and cmp_["identical"], cmp_
    assert all(d == 0 for d in cmp_["differences"].values() if d is not None)


def test_hil_run_with_loss_counts_every_drop(tmp_path):
    rep = _run(tmp_path, "--fault-profile", "loss", "--fault-seed", "11", "--no-compare")
    proxy = rep["link"]["proxy"]
    fsw_rx, plant_rx = rep["link"]["fsw_rx"], rep["link"]["plant_rx"]
    down, up = proxy["plant_to_fsw"], proxy["fsw_to_plant"]
    assert down["dropped"] > 0 and up["dropped"] > 0
    assert down["received"] == down["sent"] + down["dropped"]
    # sequence gaps seen by the receivers = the proxy's drops (a drop after the last delivered packet, or of
    # a handshake copy, is not a gap)
    assert 0 < fsw_rx["lost"] <= down["dropped"] and 0 < plant_rx["lost"] <= up["dropped"]
    # the flight software ran one stale tick per lost sample and never ran ahead of the plant
    assert rep["fsw_counters"].get("missed_ticks", 0) == fsw_rx["lost"]
    assert rep["fsw_counters"].get("late_samples", 0) == 0
    c = rep["plant_commands"]
    assert c["held"] >= plant_rx["lost"]                   # every lost command left the previous one held
    assert "comparison" not in rep


# ------------------------------------------------------------------------------------------------ fsw node
def _sample(t):
    return SensorData(t, 14000.0, (25000.0, 0.0, -15000.0), (-850.0, -0.1, 950.0), _q0(), (0.0, 0.0, 0.0), True)


def _q0():
    from gnc.frames import engine_first_attitude
    return tuple(float(x) for x in engine_first_attitude((-850.0, -0.1, 950.0)))


def _recv(ep, pred, timeout):
    """Packets from ``ep`` until ``pred(packet)`` holds (bounded); returns the matching packet or None."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        for pkt, _ in ep.receive(0.05):
            if pred(pkt):
                return pkt
    return None


def test_fsw_node_ground_commands_and_missing_samples(tmp_path):
    p_fsw, p_plant, p_ground = _free_ports(3)
    plant = UdpEndpoint(("127.0.0.1", p_plant), peer=("127.0.0.1", p_fsw), accept_apids=[APID.ACTUATOR])
    ground = UdpEndpoint(("127.0.0.1", p_ground), peer=("127.0.0.1", p_fsw),
                         accept_apids=[APID.TELEMETRY, APID.COMMAND_ACK])
    node = Child(["hil", "fsw", "--bind", f"127.0.0.1:{p_fsw}", "--plant", f"127.0.0.1:{p_plant}",
                  "--ground", f"127.0.0.1:{p_ground}", "--wait-arm", "--json", "--timeout", "120"], tmp_path, "fsw")
    try:
        node.wait_ready(180)

        def ack(code):
            return lambda p: p.apid == APID.COMMAND_ACK and p.payload.code == code

        ground.send(GroundCommand(CommandCode.PING, 0, 77), 123.5)
        a = _recv(ground, ack(CommandCode.PING), 10)
        assert a is not None and a.payload.token == 77 and a.payload.echo_time_s == 123.5
        ground.send(GroundCommand(CommandCode.SET_SCENARIO, 250, 1), 0.0)
        assert _recv(ground, ack(CommandCode.SET_SCENARIO), 10).payload.status == AckStatus.INVALID
        # not armed: the first sample is kept, not answered
        plant.send(_sample(0.0), 0.0)
        assert _recv(plant, lambda p: True, 1.0) is None
        ground.send(GroundCommand(CommandCode.ARM, 0, 2), 0.0)
        assert _recv(ground, ack(CommandCode.ARM), 10).payload.status == AckStatus.ACCEPTED
        first = _recv(plant, lambda p: True, 120)           # after the initial guidance solve
        assert first is not None and first.payload.t_s == 0.0
        # no next sample: the answer to the handshake may have been lost, it is sent again (a new packet)
        again = _recv(plant, lambda p: True, 5)
        assert again is not None and again.payload.t_s == 0.0 and again.seq != first.seq
        stamps = []

        def collect(p):
            if p.payload.t_s == 0.0:                        # a re-sent handshake answer still on its way
                return False
            stamps.append(round(p.payload.t_s, 6))
            return p.payload.t_s >= k / 100 - 1e-9

        for k in list(range(1, 6)) + list(range(7, 25)):    # sample 6 is "lost" on the wire
            if k == 7:
                plant.encoder.encode(_sample(0.06), 0.06)   # encoded (sequence count used), never sent
            plant.send(_sample(k / 100), k / 100)
            assert _recv(plant, collect, 10) is not None
        # one command per tick, in order; tick 6 ran on a stale sample when sample 7 arrived
        assert stamps == [round(k / 100, 6) for k in range(1, 25)]
        ground.send(GroundCommand(CommandCode.SET_SCENARIO, 1, 3), 0.0)
        assert _recv(ground, ack(CommandCode.SET_SCENARIO), 10).payload.status == AckStatus.REJECTED
        ground.send(GroundCommand(CommandCode.ABORT, 0, 4), 0.0)
        assert _recv(ground, ack(CommandCode.ABORT), 10).payload.status == AckStatus.ACCEPTED
        for k in range(25, 40):
            plant.send(_sample(k / 100), k / 100)
            assert _recv(plant, lambda p: p.payload.t_s >= k / 100 - 1e-9, 10) is not None
        tlm = _recv(ground, lambda p: p.apid == APID.TELEMETRY and p.payload.flags & TelemetryFlag.ABORTED, 10)
        assert tlm is not None and tlm.payload.mode == 4 and tlm.payload.flags & TelemetryFlag.ARMED
        rc, out, err = node.terminate()
        assert rc == 0, err[-2000:]
        s = json.loads(out)
        assert s["stop_reason"] == "signal SIGTERM" and s["ticks"] == 40
        assert s["counters"]["missed_ticks"] == 1 and s["link"]["lost"] == 1
        assert s["counters"]["ground_ping"] == 1 and s["counters"]["ground_set_scenario"] == 2
        assert s["counters"]["handshake_answers_resent"] >= 1
        assert s["fsw"]["mode"] == "safe" and not _alive(s["guidance_worker"]["pid"])
    finally:
        node.kill()
        plant.close()
        ground.close()


# ------------------------------------------------------------------------------------------------ shutdown
@pytest.mark.parametrize("which", ["plant", "proxy"])
def test_nodes_stop_cleanly_on_sigterm_and_release_their_ports(tmp_path, which):
    ports = _free_ports(4)
    a = [f"127.0.0.1:{p}" for p in ports]
    if which == "plant":
        args = ["hil", "plant", "--t-max", "5", "--bind", a[0], "--fsw", a[1], "--json"]
    else:
        args = ["hil", "proxy", "--plant", a[0], "--fsw", a[1], "--listen-plant", a[2], "--listen-fsw", a[3],
                "--profile", "duplication", "--json", "--out", str(tmp_path)]
    node = Child(args, tmp_path, which)
    try:
        node.wait_ready(120)
        if which == "proxy":
            with UdpEndpoint(("127.0.0.1", ports[0])) as src:
                for k in range(20):
                    src.send(_sample(k / 100), k / 100, addr=("127.0.0.1", ports[2]))
            time.sleep(0.3)
        rc, out, err = node.terminate()
        assert rc == 0, err[-2000:]
        s = json.loads(out)
        assert s["stop_reason"] == "signal SIGTERM"
        if which == "proxy":
            assert s["plant_to_fsw"]["received"] == 20
            assert s["plant_to_fsw"]["sent"] == 20 + s["plant_to_fsw"]["duplicated"]
            # the --json summary is the stats file plus the run's manifest (ground_sim/manifest.py)
            assert s.pop("manifest")["command"] == "rlv hil proxy"
            assert json.loads((tmp_path / "proxy_stats.json").read_text()) == s
        else:
            assert s["ticks"] == 0 and s["handshake_sends"] >= 1
        for p in ports[:1] + ports[2:] if which == "proxy" else ports[:1]:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as again:
                again.bind(("127.0.0.1", p))      # released
    finally:
        node.kill()


# ------------------------------------------------------------------------------------------------ real restart
def test_real_fsw_restart_comes_up_cold_and_flies_on_or_goes_safe(tmp_path):
    """The harness SIGKILLs the flight-software process group 3 s into the flight and spawns a new one: the
    old node and its guidance worker are gone, the new node takes the plant's clock from its first sample,
    runs the initial-plan path from that state and commands the plant again: on its fresh 6-DoF plan, on the
    3-DoF fallback plan when that is rejected, or in SAFE with a reason when neither exists."""
    prof = tmp_path / "restart_at_3.toml"
    prof.write_text('[profile]\nname = "restart_at_3"\nseed = 1\n[profile.restart]\nprocess = "fsw"\nat_s = 3.0\n')
    # long enough to see the commands resume: the new process comes up ~2.5 s after the kill and its initial
    # plan (the engine-aware planner of flight_sw/engine_plan.py: up to three solves) takes 3-7 s on a quiet
    # 2-core machine, all in real time
    t_max = 18.0
    r = _rlv(["hil", "run", "--t-max", str(t_max), "--json", "--out", str(tmp_path / "out"), "--fault-profile",
              str(prof)], timeout=400)
    assert r.returncode == 0, r.stderr[-3000:]
    rep = json.loads(r.stdout)
    rs = rep["restart"]
    assert rs["done"] and rs["new_pid"] != rs["killed_pid"]
    assert not _alive(rs["killed_pid"]) and not _alive(rs["killed_guidance_pid"])
    assert rep["exit_codes"] == {"plant": 0, "fsw": 0, "proxy": 0} and "comparison" not in rep
    assert rep["metrics"]["ended_by"] == "time_limit"
    fsw = json.loads((tmp_path / "out" / "fsw_summary.json").read_text())
    assert not _alive(fsw["guidance_worker"]["pid"])
    t_cold = fsw["cold_start_at_t_s"]
    assert 3.0 <= t_cold < t_max                       # the new process started on a mid-flight sample ...
    assert fsw["counters"].get("missed_ticks", 0) < 50  # ... without replaying the ticks it never saw
    first = fsw["events"][0]
    assert first["t_s"] == pytest.approx(t_cold) and first["event"] in ("plan-accepted", "plan-rejected")
    # the initial-plan path's outcome at t_cold (flight_sw/fsw.py): a 6-DoF plan (the case's, or the backup
    # case's after a rejection), else the 3-DoF LCvx fallback plan, else SAFE with its reason
    at_cold = [e["event"] for e in fsw["events"] if e["t_s"] == pytest.approx(t_cold)]
    safe = [t for t in fsw["fsw"]["transitions"] if t["to"] == "safe"]
    if "plan-accepted" in at_cold:
        assert fsw["fsw"]["transitions"][0]["to"] == "powered_descent" and not safe
        assert first["event"] == "plan-accepted" or "fallback-guidance" in at_cold
    elif "fallback-lcvx" in at_cold:
        assert not safe
    else:
        assert safe and safe[0]["reason"].startswith("initial plan rejected")
    # the plant applied its safe command while no command came, then fresh commands again
    c = rep["plant_commands"]
    assert c["safe_episodes"] >= 1
    t_in, t_out = c["safe_windows_s"][0]
    assert 3.0 <= t_in <= t_cold + 0.2 and t_out is not None and t_out < t_max
    assert rep["link"]["plant_rx"]["resyncs"] >= 1    # the new process's command counts restart at 0


# ------------------------------------------------------------------------------------------------ soak
def test_soak_flies_back_to_back_flights_in_the_same_processes_and_samples_memory(tmp_path):
    """``rlv hil soak`` with 2 s flights for ~15 s: several flights by one plant, one FSW node and one guidance
    worker (the pids do not change), one record per flight on both sides, RSS series with their fits, the CSV
    and the plot."""
    out = tmp_path / "soak"
    r = _rlv(["hil", "soak", "--minutes", "0.25", "--t-max", str(T_MAX), "--sample-s", "0.5", "--json",
              "--out", str(out), "--realtime"], timeout=400)
    assert r.returncode == 0, r.stderr[-3000:]
    rep = json.loads(r.stdout)
    assert rep["exit_codes"] == {"plant": 0, "fsw": 0, "proxy": 0}
    # the three loops asked for SCHED_FIFO: granted to all (CAP_SYS_NICE) or refused to all, and reported
    rt = set(rep["realtime"].values())
    assert rt == {"SCHED_FIFO 10"} or all(v.startswith("refused") for v in rt), rt
    pf, ff = rep["flights"]["plant"], rep["flights"]["fsw"]
    assert len(pf) >= 2 and len(ff) == len(pf)
    ticks = int(round(T_MAX * 100))
    assert all(f["stop_reason"] == "time_limit" and f["ticks"] == ticks for f in pf)
    assert all(f["ticks"] == ticks + 1 and f["control_period_jitter"]["n"] > 0 for f in ff)
    mem = rep["memory"]
    assert len(mem["flight_starts_s"]) == len(pf)
    for name in ("plant", "fsw", "guidance", "proxy"):
        a = mem["all"][name]
        assert a["n"] >= 3 and a["max_mb"] >= max(a["start_mb"], a["end_mb"]) > 0
        assert a["slope_mb_per_min"] is not None
    rows = (out / "memory.csv").read_text().splitlines()
    assert rows[0] == "t_s,process,pid,rss_mb"
    pids = {}
    for line in rows[1:]:
        _t, name, pid, _mb = line.split(",")
        pids.setdefault(name, set()).add(int(pid))
    assert all(len(v) == 1 for v in pids.values()), pids      # the same processes throughout
    assert (out / "memory.png").stat().st_size > 1000
    for pid in (p for v in pids.values() for p in v):
        assert not _alive(pid)



# ------------------------------------------------------------------------------------------------ the case
def test_full_flight_through_the_acceptance_fault_profile_lands_or_goes_safe(tmp_path):
    """A whole re-entry over the faulty link (20 % loss, 1 % corruption, duplication and reordering both ways,
    one 100 ms stall; ground_sim/data/fault_profiles/acceptance.toml), paced at twice real time: the vehicle
    lands within the closed-loop bounds (10 m, 2 m/s) or enters the defined safe mode with its reason (an
    off-pad landing when lost re-plans left the pad out of the terminal burn's reach)."""
    r = _rlv(["hil", "run", "--fault-profile", "acceptance", "--speed", "2", "--no-compare", "--json",
              "--out", str(tmp_path)], timeout=600)
    assert r.returncode in (0, 1), r.stderr[-3000:]
    rep = json.loads(r.stdout)
    m = rep["metrics"]
    proxy = rep["link"]["proxy"]
    assert proxy["plant_to_fsw"]["dropped"] > 0 and proxy["fsw_to_plant"]["dropped"] > 0   # the faults happened
    fsw = json.loads((tmp_path / "fsw_summary.json").read_text())["fsw"]
    if m["ended_by"] == "touchdown" and m["lateral_error_m"] <= 10.0 and m["final_speed_m_s"] <= 2.0:
        return
    safe = [t for t in fsw["transitions"] if t["to"] == "safe"]
    assert safe and safe[0]["reason"] and fsw["safe_reason"] == m["safe_reason"] == safe[0]["reason"], (m, fsw)


# ------------------------------------------------------------------------------------------------ port in use
def test_fsw_node_with_its_port_taken_says_so_and_leaves_nothing_running(tmp_path):
    """``rlv hil fsw --timeout 5`` on a taken port: one line naming the address, exit 2, no traceback, no
    guidance worker started (the socket is bound before anything else), no hang."""
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    port = taken.getsockname()[1]
    ready = tmp_path / "ready.json"
    try:
        r = _rlv(["hil", "fsw", "--timeout", "5", "--bind", f"127.0.0.1:{port}", "--ready-file", str(ready)],
                 timeout=60)
    finally:
        taken.close()
    assert r.returncode == 2, r.stderr[-2000:]
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and f"127.0.0.1:{port}" in lines[0] and "Traceback" not in r.stderr
    assert not ready.exists()                                  # the node never came up, no worker pid to find
