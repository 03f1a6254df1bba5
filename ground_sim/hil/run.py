"""``rlv hil run``: plant node, fault proxy and flight-software node as three subprocesses on loopback, one flight
to its end, then the report: the ``rlv sim`` metrics, link statistics, control jitter, guidance latency,
cycle slips, and the comparison with the in-process loop (:func:`ground_sim.sil.run_sil`) of the same choices.

Process hygiene: each child runs in its own session / process group (``start_new_session``); every wait is
bounded; at the end (normal or not) every child still alive gets SIGTERM, then SIGKILL, to its whole group, in
a ``finally``.  Children report readiness through small JSON files (``<out>/ready_<node>.json``); their stdout
and stderr go to ``<out>/<node>.log``.  Ports are picked free on 127.0.0.1 by the parent.

A profile's ``[profile.restart]`` (``process = "fsw"``, ``at_s``) makes this harness SIGKILL the flight-software
process group ``at_s`` mission seconds after the plant's flight started (its ready file says when) and spawn a
new one with the same arguments (log ``fsw_restarted.log``).  With ``soak_s`` the plant flies back-to-back
flights and the flight-software node starts a cold flight software on each (``rlv hil soak``), and with
``memory_sample_s`` the nodes' RSS is sampled (:mod:`ground_sim.hil.soak`).  Ctrl-C stops the nodes (they write
their summaries) and the report is made of what there is (``interrupted``).

Topology::

    plant node  <-->  proxy (plant side | fsw side)  <-->  flight-software node
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from flight_sw.hil.runtime import LOOPBACK, read_ready
from ground_sim.hil.faults import load_profile, profile_path
from ground_sim.hil.setup import SimChoices

__all__ = ["HilRunConfig", "run_hil", "sim_metrics", "compare_runs", "free_udp_ports", "MATCH_TOLERANCES", "activated_requests"]

REPO_ROOT = Path(__file__).resolve().parents[2]

# |HIL - SIL| allowed for "the landing matched the in-process run" (same ending and final mode as well)
MATCH_TOLERANCES = {"final_mass_kg": 50.0, "lateral_error_m": 5.0, "final_speed_m_s": 1.0,
                    "touchdown_time_s": 1.0}


@dataclass
class HilRunConfig:
    choices: SimChoices = field(default_factory=SimChoices)
    profile: str = "none"
    seed: int | None = None              # overrides the profile's seed
    speed: float = 1.0
    guidance: str = "process"
    guidance_nice: int = 0
    stale_timeout_s: float = 0.1
    out_dir: str | None = None
    timeout_s: float | None = None       # wall, whole run (default from t_max / speed)
    compare: bool = True
    lockstep: bool = False               # verification mode: plant lockstep + FSW sync guidance (not real time)
    start_timeout_s: float = 180.0       # wall, per node start-up (numba caches, guidance set-up)
    soak_s: float | None = None          # soak: back-to-back flights in the same processes for this long (wall)
    memory_sample_s: float | None = None  # sample the nodes' RSS this often (wall s); None: not sampled
    rt_priority: int = 0                 # > 0: plant, proxy and FSW loops under SCHED_FIFO at this priority
    ground_http: str | None = None       # HOST:PORT: start the ground station (rlv hil ground) serving its page there


def free_udp_ports(n: int) -> list[int]:
    """``n`` distinct free UDP ports on 127.0.0.1 (held open together while chosen)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind((LOOPBACK, 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _sim_args(ch: SimChoices) -> list[str]:
    a = ["--aero", ch.aero, "--wind", ch.wind, "--seed", str(ch.seed)]
    if ch.case:
        a += ["--case", ch.case]
    if ch.scenario_file:
        a += ["--scenario", str(ch.scenario_file)]
    if ch.t_max_s is not None:
        a += ["--t-max", repr(float(ch.t_max_s))]
    if ch.rate_hz is not None:
        a += ["--rate", repr(float(ch.rate_hz))]
    if ch.guidance_budget_s is not None:
        a += ["--guidance-budget", repr(float(ch.guidance_budget_s))]
    if ch.guidance_latency_s is not None:
        a += ["--guidance-latency", repr(float(ch.guidance_latency_s))]
    return a


class _Children:
    """The child processes of one run; :meth:`stop_all` is safe to call any number of times."""

    def __init__(self, out: Path):
        self.out = out
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs = {}
        env = dict(os.environ)
        env["PYTHONPATH"] = str(REPO_ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        env.setdefault("PYTHONUNBUFFERED", "1")
        self.env = env

    def start(self, name: str, args: list[str], log_name: str | None = None) -> subprocess.Popen:
        old = self.logs.pop(name, None)
        if old is not None:
            old.close()
        log = open(self.out / f"{log_name or name}.log", "wb")
        self.logs[name] = log
        cmd = [sys.executable, "-m", "ground_sim.cli", "hil", name] + args
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=self.env,
                             cwd=str(REPO_ROOT), start_new_session=True)
        self.procs[name] = p
        return p

    def wait_ready(self, name: str, timeout_s: float) -> dict:
        p = self.procs[name]
        path = self.out / f"ready_{name}.json"
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            info = read_ready(path)
            if info is not None:
                return info
            if p.poll() is not None:
                raise RuntimeError(f"hil run: the {name} node exited with code {p.returncode} before it was "
                                   f"ready:\n{self.tail(name)}")
            time.sleep(0.05)
        raise RuntimeError(f"hil run: the {name} node was not ready after {timeout_s:g} s:\n{self.tail(name)}")

    def tail(self, name: str, n: int = 2000) -> str:
        try:
            self.logs[name].flush()
            return Path(self.logs[name].name).read_bytes()[-n:].decode(errors="replace")
        except OSError:
            return ""

    def _signal_group(self, p: subprocess.Popen, sig) -> None:
        try:
            os.killpg(p.pid, sig)       # the child leads its own group (start_new_session)
        except (ProcessLookupError, PermissionError):
            pass

    def stop(self, name: str, grace_s: float = 15.0) -> int | None:
        p = self.procs.get(name)
        if p is None:
            return None
        if p.poll() is None:
            self._signal_group(p, signal.SIGTERM)
            try:
                p.wait(timeout=grace_s)
            except subprocess.TimeoutExpired:
                self._signal_group(p, signal.SIGKILL)
                try:
                    p.wait(timeout=5.0)
                except subprocess.TimeoutExpired:  # pragma: no cover
                    pass
        else:
            self._signal_group(p, signal.SIGKILL)   # stragglers of an exited leader (e.g. a guidance worker)
        return p.returncode

    def kill(self, name: str) -> int:
        """SIGKILL the node's whole process group (a crash: no summary, no clean-up); returns its pid."""
        p = self.procs[name]
        self._signal_group(p, signal.SIGKILL)
        try:
            p.wait(timeout=10.0)
        except subprocess.TimeoutExpired:  # pragma: no cover
            pass
        return p.pid

    def stop_all(self) -> None:
        for name in list(self.procs):
            self.stop(name, grace_s=5.0)
        for log in self.logs.values():
            try:
                log.close()
            except OSError:
                pass


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def sim_metrics(plant: dict | None, fsw: dict | None, ch: SimChoices, case: str | None) -> dict:
    """The ``rlv sim`` summary fields from the two nodes' summaries."""
    ps = (plant or {}).get("plant") or {}
    fs = (fsw or {}).get("fsw") or {}
    touchdown = ps.get("event") == "touchdown"
    m_f = ps.get("final_mass_kg")
    m_pred = fs.get("predicted_final_mass_kg")
    ok_pred = isinstance(m_pred, (int, float)) and math.isfinite(m_pred) and m_pred and m_f is not None
    return {
        "case": case, "aero": ch.aero, "wind": ch.wind, "seed": ch.seed,
        "control_rate_hz": (plant or {}).get("rate_hz"),
        "final_mass_kg": m_f, "lateral_error_m": ps.get("lateral_error_m"),
        "final_speed_m_s": ps.get("final_speed_m_s"), "final_vertical_speed_m_s": ps.get("final_vertical_speed_m_s"),
        "touchdown_time_s": ps.get("t_final_s") if touchdown else None,
        "guidance_updates": fs.get("guidance_updates"), "guidance_rejected": fs.get("guidance_rejected"),
        "cycle_slips": fs.get("cycle_slips"), "ended_by": ps.get("event"), "end_reason": ps.get("reason"),
        "final_mode": fs.get("mode"), "safe_reason": fs.get("safe_reason", ""), "predicted_final_mass_kg": m_pred,
        "final_mass_error_pct": 100.0 * (m_f - m_pred) / m_pred if ok_pred else None,
        "tilt_at_touchdown_deg": ps.get("tilt_at_touchdown_deg"), "max_q_pa": ps.get("max_dynamic_pressure_pa"),
        "guidance_requests": fs.get("guidance_requests"), "rejections": fs.get("rejections"),
        "guidance_max_latency_s": fs.get("guidance_max_latency_s"), "control_overruns": fs.get("control_overruns"),
        "max_cycle_s": fs.get("max_cycle_s"), "faults": fs.get("faults"), "transitions": fs.get("transitions"),
        "plant_clip_counts": ps.get("commands_clipped"),
    }


def activated_requests(events) -> list[float]:
    """Request times of the plans that became active (the guidance outcome of a flight)."""
    return [round(float(e["request_t_s"]), 6) for e in events or () if e.get("event") == "plan-activated"]


def compare_runs(hil: dict, sil: dict, tol: dict | None = None, hil_plans=None, sil_plans=None) -> dict:
    """Per-metric differences HIL - SIL and the verdict ``matched`` (same ending, within ``MATCH_TOLERANCES``).

    Guidance solves are wall-clock budgeted in both runs, so a solve that converges in one and hits its budget in
    the other changes the flight: ``same_plans`` says whether the same plans became active (only then is a close
    match to be expected)."""
    tol = tol or MATCH_TOLERANCES
    diffs, ok = {}, hil.get("ended_by") == sil.get("ended_by") and hil.get("final_mode") == sil.get("final_mode")
    for k, t in tol.items():
        a, b = hil.get(k), sil.get(k)
        if a is None or b is None:
            diffs[k] = None
            ok = ok and a is None and b is None
            continue
        diffs[k] = a - b
        ok = ok and abs(a - b) <= t
    same_updates = hil.get("guidance_updates") == sil.get("guidance_updates")
    same_plans = None if hil_plans is None or sil_plans is None else hil_plans == sil_plans
    exact = [k for k in (*tol, "final_vertical_speed_m_s") if hil.get(k) is not None or sil.get(k) is not None]
    identical = ok and all(hil.get(k) == sil.get(k) for k in exact)
    return {"matched": bool(ok), "same_plans": same_plans, "activated_plan_requests_s": [hil_plans, sil_plans],
            "ended_by": [hil.get("ended_by"), sil.get("ended_by")],
            "final_mode": [hil.get("final_mode"), sil.get("final_mode")],
            "guidance_updates": [hil.get("guidance_updates"), sil.get("guidance_updates")],
            "same_guidance_updates": same_updates, "differences": diffs, "tolerances": tol,
            "identical": bool(identical)}


def _wait_plant(kids: _Children, out: Path, timeout_s: float, cfg: HilRunConfig, sampler, restart, fsw_args,
                starts: dict):
    """Wait (bounded) for the plant node to end; meanwhile sample the nodes' memory, note the flights' start
    times (``starts``: flight -> monotonic s) and do the profile's real process restart (``restart``: filled in
    with what happened)."""
    plant = kids.procs["plant"]
    t_end = time.monotonic() + timeout_s
    t_sample = time.monotonic()
    while plant.poll() is None and time.monotonic() < t_end:
        now = time.monotonic()
        info = read_ready(out / "ready_plant.json") or {}
        if info.get("flight_started_monotonic") is not None:
            starts.setdefault(info.get("flight"), info["flight_started_monotonic"])
        if sampler is not None and now >= t_sample:
            sampler.sample(now, {n: p.pid for n, p in kids.procs.items() if p.poll() is None})
            t_sample = now + cfg.memory_sample_s
        if restart is not None and "killed_pid" not in restart:
            t0 = starts.get(1)
            if t0 is not None and now >= t0 + restart["at_s"] / cfg.speed:
                restart["killed_guidance_pid"] = (read_ready(out / "ready_fsw.json") or {}).get("guidance_pid")
                restart["killed_pid"] = kids.kill("fsw")
                restart["killed_at_mission_s"] = (time.monotonic() - t0) * cfg.speed   # approximate (wall)
                (out / "ready_fsw.json").unlink(missing_ok=True)
                t_kill = time.monotonic()
                kids.start("fsw", fsw_args, log_name="fsw_restarted")
                restart["new_pid"] = kids.wait_ready("fsw", cfg.start_timeout_s)["pid"]
                restart["respawn_ready_after_s"] = time.monotonic() - t_kill
        wait = 0.1 if sampler is None else min(0.1, max(0.0, t_sample - time.monotonic()))
        try:
            plant.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            pass


def run_hil(cfg: HilRunConfig) -> dict:
    """One HIL flight (module docstring); returns the report (``rlv hil run --json``)."""
    ch = cfg.choices
    prof = load_profile(cfg.profile, cfg.seed)          # validate before starting anything
    prof_file = profile_path(cfg.profile)
    tmp = None
    if cfg.out_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="rlv-hil-")
        out = Path(tmp.name)
    else:
        out = Path(cfg.out_dir)
        out.mkdir(parents=True, exist_ok=True)
    for old in ("ready_proxy.json", "ready_fsw.json", "ready_plant.json", "plant_summary.json", "fsw_summary.json",
                "proxy_stats.json", "hil_report.json", "ready_ground.json", "ground_summary.json"):
        (out / old).unlink(missing_ok=True)     # never report a previous run's files
    from ground_sim.hil.setup import sil_config
    scfg = sil_config(ch)                               # validates the choices, gives t_max and case
    t_max = scfg.t_max_s
    soak = cfg.soak_s is not None
    timeout = cfg.timeout_s if cfg.timeout_s is not None else (
        t_max / cfg.speed * 1.5 + 120.0 + (cfg.soak_s if soak else 0.0))
    p_plant, p_fsw, p_pp, p_pf = free_udp_ports(4)
    a_plant, a_fsw = f"{LOOPBACK}:{p_plant}", f"{LOOPBACK}:{p_fsw}"
    a_pp, a_pf = f"{LOOPBACK}:{p_pp}", f"{LOOPBACK}:{p_pf}"
    kids = _Children(out)
    wall0 = time.monotonic()
    codes = {}
    flight_starts: dict = {}
    interrupted = False
    sampler = None
    if cfg.memory_sample_s is not None:
        from ground_sim.hil.soak import MemorySampler
        sampler = MemorySampler()
    restart = {"process": prof.restart.process, "at_s": prof.restart.at_s} if prof.restart.active else None
    fsw_args = _sim_args(ch) + ["--bind", a_fsw, "--plant", a_pf, "--speed", repr(cfg.speed),
                                "--guidance", cfg.guidance, "--guidance-nice", str(cfg.guidance_nice),
                                *(["--sync-guidance"] if cfg.lockstep else []),
                                *(["--multi-flight"] if soak else []), "--timeout", repr(timeout + 30.0),
                                "--rt-priority", str(cfg.rt_priority),
                                "--out", str(out), "--ready-file", str(out / "ready_fsw.json"), "--json"]
    try:
        kids.start("proxy", ["--profile", str(prof_file), "--seed", str(prof.seed), "--plant", a_plant,
                             "--fsw", a_fsw, "--listen-plant", a_pp, "--listen-fsw", a_pf,
                             "--timeout", repr(timeout + 60.0), "--out", str(out), "--rt-priority", str(cfg.rt_priority),
                             "--ready-file", str(out / "ready_proxy.json"), "--json"])
        kids.wait_ready("proxy", cfg.start_timeout_s)
        if cfg.ground_http is not None:     # --ground: the ground station first, the FSW node sends to it
            from ground_sim.hil.ground import start_ground_child
            fsw_args += ["--ground", start_ground_child(kids, out, a_fsw, cfg.ground_http, free_udp_ports(1)[0],
                                                        timeout + 60.0, cfg.start_timeout_s)["udp"]]
        kids.start("fsw", fsw_args)
        kids.wait_ready("fsw", cfg.start_timeout_s)
        kids.start("plant", _sim_args(ch) + ["--bind", a_plant, "--fsw", a_pp, "--speed", repr(cfg.speed),
                                             "--stale-timeout", repr(cfg.stale_timeout_s),
                                             *(["--lockstep"] if cfg.lockstep else []),
                                             *(["--flights", "0", "--soak", repr(cfg.soak_s)] if soak else []),
                                             "--rt-priority", str(cfg.rt_priority),
                                             "--timeout", repr(timeout), "--out", str(out),
                                             "--ready-file", str(out / "ready_plant.json"), "--json"])
        kids.wait_ready("plant", cfg.start_timeout_s)
        try:
            _wait_plant(kids, out, timeout + 30.0, cfg, sampler, restart, fsw_args, flight_starts)
        except KeyboardInterrupt:        # Ctrl-C: stop the nodes (they write their summaries), then report
            interrupted = True
        codes["plant"] = kids.stop("plant", grace_s=10.0)
        codes["fsw"] = kids.stop("fsw", grace_s=20.0)
        codes["proxy"] = kids.stop("proxy", grace_s=10.0)
    finally:
        kids.stop_all()
    wall = time.monotonic() - wall0
    plant = _read_json(out / "plant_summary.json")
    fsw = _read_json(out / "fsw_summary.json")
    proxy = _read_json(out / "proxy_stats.json")
    case = (fsw or {}).get("case") or scfg.case
    metrics = sim_metrics(plant, fsw, ch, case)
    report = {
        "mode": "hil", "profile": prof.name, "profile_file": str(prof_file), "profile_seed": prof.seed,
        "speed": cfg.speed, "lockstep": cfg.lockstep, "guidance_worker": cfg.guidance, "t_max_s": t_max,
        "exit_codes": codes, "wall_time_s": wall,
        "metrics": metrics,
        "control_jitter": (fsw or {}).get("control_period_jitter"),
        "plant_pacing": (plant or {}).get("pacing"),
        "sensor_to_command": (fsw or {}).get("sensor_to_command"),
        "fsw_step_time": (fsw or {}).get("step_time"),
        "round_trip": (plant or {}).get("rtt"),
        "guidance_latency": (fsw or {}).get("guidance_latency"),
        "guidance_solve_time": (fsw or {}).get("guidance_solve_time"),
        "cycle_slips": {"fsw_scheduler": metrics.get("cycle_slips"),
                        "commands_not_fresh_at_plant_step": ((plant or {}).get("commands") or {}).get("held"),
                        "safe_command_ticks": ((plant or {}).get("commands") or {}).get("safe"),
                        "fsw_missed_ticks": ((fsw or {}).get("counters") or {}).get("missed_ticks", 0),
                        "fsw_sensor_timeouts": ((fsw or {}).get("counters") or {}).get("sensor_timeouts", 0)},
        "link": {"plant_rx": (plant or {}).get("link"), "fsw_rx": (fsw or {}).get("link"), "proxy": proxy},
        "plant_commands": (plant or {}).get("commands"),
        "cpu_time_s": {"plant": (plant or {}).get("cpu_time_s"), "fsw": (fsw or {}).get("cpu_time_s")},
        "fsw_counters": (fsw or {}).get("counters"),
        "ground": _read_json(out / "ground_summary.json") if cfg.ground_http is not None else None,
        "complete": plant is not None and fsw is not None and proxy is not None and not interrupted,
        "interrupted": interrupted,
        "realtime": None if not cfg.rt_priority else {"plant": (plant or {}).get("realtime"),
                                                      "fsw": (fsw or {}).get("realtime"),
                                                      "proxy": (proxy or {}).get("realtime")},
    }
    if restart is not None:
        restart["fsw_cold_start_at_t_s"] = (fsw or {}).get("cold_start_at_t_s")
        restart["plant_safe_windows_s"] = ((plant or {}).get("commands") or {}).get("safe_windows_s")
        restart["done"] = "new_pid" in restart
        first = next((e for e in (fsw or {}).get("events") or () if e.get("event") in ("plan-accepted",
                                                                                      "plan-rejected")), None)
        restart["initial_plan"] = None if first is None else (
            f"accepted (t = {first['t_s']:.2f} s, {first['latency_s']:.2f} s wall)" if first["event"] == "plan-accepted"
            else f"rejected at t = {first['t_s']:.2f} s: {first['reason']}")
        report["fsw_transitions"] = ((fsw or {}).get("fsw") or {}).get("transitions")
        report["restart"] = restart
    if soak:
        report["flights"] = {"plant": (plant or {}).get("flights"), "fsw": (fsw or {}).get("flights")}
    if sampler is not None:
        t0 = sampler.t0 or 0.0
        starts = sorted((v - t0) for v in flight_starts.values())
        report["memory"] = {"sample_period_s": cfg.memory_sample_s, "flight_starts_s": starts,
                            "all": sampler.report(),
                            # steady state: from the start of the second flight (caches, pools warmed up)
                            "after_first_flight": sampler.report(starts[1]) if len(starts) > 1 else None}
        if cfg.out_dir is not None:
            sampler.write_csv(out / "memory.csv")
            sampler.plot(out / "memory.png", title=f"HIL soak, {len(starts)} flights, "
                                                   f"{(ch.rate_hz or 100):g} Hz", flight_starts_s=starts)
    if soak or restart is not None or interrupted:
        cfg = dataclasses.replace(cfg, compare=False)    # no in-process twin of a soak, a crash or a Ctrl-C
    if cfg.compare and plant is not None:
        from ground_sim.sil import run_sil
        t0 = time.monotonic()
        try:
            sres = run_sil(scfg)
        except Exception as exc:   # noqa: BLE001 -- the HIL report stands without its twin
            report["comparison_error"] = f"in-process run failed: {type(exc).__name__}: {exc}"
        else:
            sil = sres.summary
            report["sil"] = {k: sil.get(k) for k in metrics}
            report["sil_wall_time_s"] = time.monotonic() - t0
            report["comparison"] = compare_runs(metrics, sil,
                                                hil_plans=activated_requests((fsw or {}).get("events")),
                                                sil_plans=activated_requests(sres.fsw.events))
    if cfg.out_dir is not None:
        (out / "hil_report.json").write_text(json.dumps(report, indent=2, default=str) + "\n")
        report["out_dir"] = str(out)
    if tmp is not None:
        tmp.cleanup()
    return report
