"""``rlv hil {plant, fsw, proxy, run}``: the hardware-in-the-loop bench over UDP on loopback.

* ``rlv hil plant``  -- the truth plant in real time (:mod:`ground_sim.hil.plant_node`);
* ``rlv hil fsw``    -- the flight software driven by sensor packets (:mod:`flight_sw.hil.fsw_node`);
* ``rlv hil proxy``  -- the fault-injecting proxy between them (:mod:`ground_sim.hil.proxy`);
* ``rlv hil run``    -- all three as subprocesses, one flight, the report (:mod:`ground_sim.hil.run`);
* ``rlv hil soak``   -- ``run`` with back-to-back flights in the same processes for M minutes, sampling their
  memory (:mod:`ground_sim.hil.soak`);
* ``rlv hil ground`` -- the ground station: telemetry recorded, live page, ground commands
  (:mod:`ground_sim.hil.ground`); ``rlv hil run --ground`` starts it alongside;
* ``rlv hil xtce``   -- the packet table as XTCE (:mod:`flight_sw.hil.xtce`).

Every sub-command prints a short human summary, or one JSON object with ``--json``; artefacts go to ``--out``.
Packets: ``flight_sw/hil/PACKETS.md``.
"""
from __future__ import annotations

import argparse

from flight_sw.hil.runtime import DEFAULT_PORTS, LOOPBACK, parse_addr
from ground_sim.commands.solve import case_name
from ground_sim.errors import nonneg_int, positive_float
from ground_sim.commands.hil_ground import GROUND_HTTP


def _addr(default_port):
    return f"{LOOPBACK}:{default_port}"


def add_sim_args(p) -> None:
    p.add_argument("--case", type=case_name, default=None, help="guidance case of Table 1 (default: flight_sw/data/fsw.toml)")
    p.add_argument("--aero", default="drag", choices=("drag", "tables"), help="plant body aero model")
    p.add_argument("--wind", default="none", choices=("none", "dryden", "gust"), help="plant wind model")
    p.add_argument("--seed", type=nonneg_int, default=1, help="plant random seed (winds, sensors)")
    p.add_argument("--scenario", default=None, help="scenario TOML ([scenario] and optional [sil], as rlv sim)")
    p.add_argument("--t-max", dest="t_max", type=positive_float, default=None, help="simulated time limit, s")
    p.add_argument("--rate", type=positive_float, default=None, help="control / sensor packet rate, Hz (default 100)")
    p.add_argument("--guidance-budget", type=positive_float, default=None,
                   help="wall s per guidance solve (default fsw.toml; <= --guidance-latency)")
    p.add_argument("--guidance-latency", type=positive_float, default=None,
                   help="s from a guidance request to the release of its plan (default fsw.toml)")


def _common(p, ready=True) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", default=None, metavar="DIR", help="write the summary and artefacts here")
    if ready:   # written by the node once its socket is bound (used by `rlv hil run`)
        p.add_argument("--ready-file", default=None, help=argparse.SUPPRESS)


def register(subparsers) -> None:
    hil = subparsers.add_parser("hil", help="hardware-in-the-loop bench: plant, flight software, fault proxy",
                                description=__doc__.split("\n\n")[0])
    sub = hil.add_subparsers(dest="hil_command", required=True, metavar="NODE")

    p = sub.add_parser("plant", help="the truth plant in real time, talking SENSOR/ACTUATOR packets")
    add_sim_args(p)
    p.add_argument("--speed", type=positive_float, default=1.0, help="wall pacing factor (1 = real time)")
    p.add_argument("--bind", default=_addr(DEFAULT_PORTS["plant"]), help="local address HOST:PORT")
    p.add_argument("--fsw", default=_addr(DEFAULT_PORTS["fsw"]), help="flight software (or proxy) HOST:PORT")
    p.add_argument("--stale-timeout", type=positive_float, default=0.1,
                   help="simulated s without a fresh command before the safe command (default 0.1)")
    p.add_argument("--wait-first", type=positive_float, default=60.0, help="wall s to wait for the first command")
    p.add_argument("--lockstep", action="store_true",
                   help="verification mode: step as soon as the answer to the last sample arrives (not real time)")
    p.add_argument("--flights", type=nonneg_int, default=1,
                   help="back-to-back flights in this process (0: until --soak elapses; default 1)")
    p.add_argument("--soak", type=positive_float, default=None, metavar="S",
                   help="wall s after which no new flight starts (with --flights 0)")
    p.add_argument("--rt-priority", type=nonneg_int, default=0, metavar="P",
                   help="run the loop under SCHED_FIFO at priority P (1-99; needs CAP_SYS_NICE; default 0: off)")
    p.add_argument("--timeout", type=positive_float, default=900.0, help="wall s, whole run")
    _common(p)
    p.set_defaults(func=run_plant)

    p = sub.add_parser("fsw", help="the flight software driven by sensor packets (guidance in a worker)")
    add_sim_args(p)
    p.add_argument("--speed", type=positive_float, default=1.0, help="the plant's wall pacing factor")
    p.add_argument("--bind", default=_addr(DEFAULT_PORTS["fsw"]), help="local address HOST:PORT")
    p.add_argument("--plant", default=_addr(DEFAULT_PORTS["plant"]), help="plant (or proxy) HOST:PORT")
    p.add_argument("--ground", default=None, help="ground station HOST:PORT (telemetry, command acks)")
    p.add_argument("--guidance", default="process", choices=("process", "thread"), help="guidance worker kind")
    p.add_argument("--guidance-nice", type=nonneg_int, default=0, help="niceness of the guidance worker process")
    p.add_argument("--wait-arm", action="store_true", help="answer no sensor sample before a ground ARM")
    p.add_argument("--sync-guidance", action="store_true",
                   help="verification mode: a tick at a plan's release time waits for the solve (not real time)")
    p.add_argument("--timeout", type=positive_float, default=900.0, help="wall s, whole run")
    p.add_argument("--idle-timeout", type=positive_float, default=2.0, help="wall s without sensor data that ends the run")
    p.add_argument("--rt-priority", type=nonneg_int, default=0, metavar="P",
                   help="run the loop under SCHED_FIFO at priority P (1-99; needs CAP_SYS_NICE; default 0: off)")
    p.add_argument("--multi-flight", action="store_true",
                   help="a sensor sample at t = 0 after a flight starts the next one (cold flight software, "
                        "same process and guidance worker: a soak)")
    _common(p)
    p.set_defaults(func=run_fsw)

    p = sub.add_parser("proxy", help="fault-injecting UDP proxy between plant and flight software")
    p.add_argument("--profile", default="none", help="fault profile TOML or shipped name (default none)")
    p.add_argument("--seed", type=nonneg_int, default=None, help="override the profile's seed")
    p.add_argument("--plant", default=_addr(DEFAULT_PORTS["plant"]), help="plant HOST:PORT")
    p.add_argument("--fsw", default=_addr(DEFAULT_PORTS["fsw"]), help="flight software HOST:PORT")
    p.add_argument("--listen-plant", default=_addr(DEFAULT_PORTS["proxy_plant"]),
                   help="address the plant sends to")
    p.add_argument("--listen-fsw", default=_addr(DEFAULT_PORTS["proxy_fsw"]),
                   help="address the flight software sends to")
    p.add_argument("--timeout", type=positive_float, default=3600.0, help="wall s before the proxy exits by itself")
    p.add_argument("--rt-priority", type=nonneg_int, default=0, metavar="P",
                   help="run the loop under SCHED_FIFO at priority P (1-99; needs CAP_SYS_NICE; default 0: off)")
    _common(p)
    p.set_defaults(func=run_proxy)

    p = sub.add_parser("run", help="plant + proxy + flight software as subprocesses: one flight and its report")
    add_sim_args(p)
    p.add_argument("--fault-profile", default="none", help="fault profile TOML or shipped name (default none)")
    p.add_argument("--fault-seed", type=nonneg_int, default=None, help="override the profile's seed")
    p.add_argument("--speed", type=positive_float, default=1.0, help="wall pacing factor (1 = real time)")
    p.add_argument("--guidance", default="process", choices=("process", "thread"), help="guidance worker kind")
    p.add_argument("--guidance-nice", type=nonneg_int, default=0, help="niceness of the guidance worker process")
    p.add_argument("--stale-timeout", type=positive_float, default=0.1, help="plant safe-command timeout, simulated s")
    p.add_argument("--timeout", type=positive_float, default=None, help="wall s, whole run (default from --t-max)")
    p.add_argument("--lockstep", action="store_true",
                   help="verification mode, not real time: the plant steps as soon as each answer arrives and "
                        "the flight software waits for a plan due for release (SIL-equivalent timing)")
    p.add_argument("--no-compare", action="store_true", help="skip the in-process (SIL) comparison run")
    p.add_argument("--realtime", action="store_true",
                   help="plant, proxy and flight-software loops under SCHED_FIFO (priority 10; the guidance worker "
                        "stays time-shared); needs CAP_SYS_NICE")
    p.add_argument("--ground", action="store_true",
                   help="start the ground station (rlv hil ground) alongside: live page, telemetry recorded, "
                        "ground commands")
    p.add_argument("--ground-http", default=GROUND_HTTP, metavar="HOST:PORT",
                   help=f"with --ground: address of the live page (default {GROUND_HTTP}; port 0: any)")
    _common(p, ready=False)
    p.set_defaults(func=run_run)

    p = sub.add_parser("soak", help="back-to-back HIL flights in the same processes; memory (RSS) over time")
    add_sim_args(p)
    p.add_argument("--minutes", type=positive_float, default=10.0, help="wall minutes of flights (default 10)")
    p.add_argument("--sample-s", type=positive_float, default=2.0, help="wall s between memory samples (default 2)")
    p.add_argument("--fault-profile", default="none", help="fault profile TOML or shipped name (default none)")
    p.add_argument("--fault-seed", type=nonneg_int, default=None, help="override the profile's seed")
    p.add_argument("--guidance", default="process", choices=("process", "thread"), help="guidance worker kind")
    p.add_argument("--stale-timeout", type=positive_float, default=0.1, help="plant safe-command timeout, simulated s")
    p.add_argument("--realtime", action="store_true",
                   help="plant, proxy and flight-software loops under SCHED_FIFO (priority 10; the guidance worker "
                        "stays time-shared); needs CAP_SYS_NICE")
    _common(p, ready=False)
    p.set_defaults(func=run_soak)

    from ground_sim.commands.hil_ground import register as register_ground
    register_ground(sub, _common)     # rlv hil ground, rlv hil xtce


def _choices(args):
    from ground_sim.hil.setup import SimChoices
    return SimChoices(case=args.case, aero=args.aero, wind=args.wind, seed=args.seed, scenario_file=args.scenario,
                      t_max_s=args.t_max, rate_hz=args.rate, guidance_budget_s=args.guidance_budget,
                      guidance_latency_s=args.guidance_latency)


def _fmt_j(j, what="") -> str:
    if not j or not j.get("n"):
        return f"{what}n/a"
    return f"{what}p50 {j['p50_ms']:.3f} / p99 {j['p99_ms']:.3f} / max {j['max_ms']:.3f} ms"


def _emit(args, summary: dict, human: str) -> None:
    from ground_sim.cli import emit
    emit(args, summary, human)


# ---------------------------------------------------------------------------------------------- plant
def run_plant(args) -> int:
    from ground_sim.hil.plant_node import PlantNodeConfig, run_plant_node
    from ground_sim.hil.setup import plant_setup
    from ground_sim.plant.plant import TELEMETRY_COLUMNS
    sens0, factory, rate = plant_setup(_choices(args))
    cfg = PlantNodeConfig(rate_hz=rate, speed=args.speed, bind=parse_addr(args.bind, "--bind"),
                          fsw=parse_addr(args.fsw, "--fsw"), stale_timeout_s=args.stale_timeout,
                          wait_first_s=args.wait_first, timeout_s=args.timeout, lockstep=args.lockstep,
                          flights=args.flights, soak_s=args.soak, rt_priority=args.rt_priority)
    s = run_plant_node(sens0, factory, cfg, out_dir=args.out, ready_file=args.ready_file,
                       truth_columns=TELEMETRY_COLUMNS)
    c, ps = s["commands"], s["plant"] or {}
    human = "\n".join([
        f"hil plant: {s['stop_reason']} after {s['ticks']} ticks ({s['sim_time_s']:.2f} s simulated, "
        f"{s['wall_time_s']:.1f} s wall, speed {s['speed']:g})",
        f"  pacing lateness: {_fmt_j(s['pacing'])}  overruns {s['pacing']['overruns']}",
        f"  commands: fresh {c['fresh']}  held {c['held']}  safe {c['safe']} ({c['safe_episodes']} episodes)"
        f"  ignored future/older {c['future_ignored']}/{c['older_ignored']}",
        f"  round trip sensor->command: {_fmt_j(s['rtt'])}",
        f"  link rx: accepted {s['link']['accepted_total']}  rejected {s['link']['rejected_total']}"
        f"  lost {s['link']['lost']}",
    ] + ([f"  flights flown: {s['flights_flown']}"] if s["flights"] else []) + ([f"  final: m={ps['final_mass_kg']:.1f} kg  lateral {ps['lateral_error_m']:.1f} m  "
          f"speed {ps['final_speed_m_s']:.2f} m/s  ({ps['reason']})"] if ps else []))
    _emit(args, s, human)
    return 0 if s["stop_reason"] not in ("no-command",) else 1


# ---------------------------------------------------------------------------------------------- fsw
def run_fsw(args) -> int:
    from flight_sw.hil.fsw_node import FswNodeConfig, run_fsw_node
    _guidance_mode(args)
    cfg = FswNodeConfig(case=args.case, aero=args.aero, scenario_file=args.scenario, rate_hz=args.rate,
                        guidance_budget_s=args.guidance_budget, guidance_latency_s=args.guidance_latency,
                        speed=args.speed, bind=parse_addr(args.bind, "--bind"), plant=parse_addr(args.plant, "--plant"),
                        ground=parse_addr(args.ground, "--ground") if args.ground else None, guidance=args.guidance,
                        guidance_nice=args.guidance_nice,
                        wait_arm=args.wait_arm, sync_guidance=args.sync_guidance, timeout_s=args.timeout,
                        idle_timeout_s=args.idle_timeout, multi_flight=args.multi_flight,
                        rt_priority=args.rt_priority)
    s = run_fsw_node(cfg, out_dir=args.out, ready_file=args.ready_file)
    fs = s["fsw"]
    human = "\n".join([
        f"hil fsw: {s['stop_reason']} after {s['ticks']} ticks ({s['mission_time_s']:.2f} s mission, "
        f"{s['wall_time_s']:.1f} s wall), final mode {fs['mode']}",
        f"  control period jitter: {_fmt_j(s['control_period_jitter'])}",
        f"  sensor->command: {_fmt_j(s['sensor_to_command'])}   step: {_fmt_j(s['step_time'])}",
        f"  guidance ({s['guidance_mode']}): {fs['guidance_requests']} requests, {fs['guidance_updates']} updates, "
        f"{fs['guidance_rejected']} rejected; latency {_fmt_j(s['guidance_latency'])}",
        f"  cycle slips {fs['cycle_slips']}  missed ticks {s['counters'].get('missed_ticks', 0)}  "
        f"sensor timeouts {s['counters'].get('sensor_timeouts', 0)}",
        f"  link rx: accepted {s['link']['accepted_total']}  rejected {s['link']['rejected_total']}  "
        f"lost {s['link']['lost']}",
    ])
    _emit(args, s, human)
    return 0


# ---------------------------------------------------------------------------------------------- proxy
def run_proxy(args) -> int:
    from ground_sim.hil.faults import load_profile
    from ground_sim.hil.proxy import run_proxy as _run
    prof = load_profile(args.profile, args.seed)
    s = _run(prof, parse_addr(args.plant, "--plant"), parse_addr(args.fsw, "--fsw"),
             parse_addr(args.listen_plant, "--listen-plant"), parse_addr(args.listen_fsw, "--listen-fsw"),
             timeout_s=args.timeout, out_dir=args.out, ready_file=args.ready_file, rt_priority=args.rt_priority)
    lines = [f"hil proxy: profile {s['profile']!r} (seed {s['seed']}), {s['stop_reason']}, "
             f"{s['run_time_s']:.1f} s of traffic, foreign {s['foreign']}"]
    for d in ("plant_to_fsw", "fsw_to_plant"):
        r = s[d]
        lines.append(f"  {d}: received {r['received']}  sent {r['sent']}  dropped {r['dropped']}  corrupted "
                     f"{r['corrupted']}  duplicated {r['duplicated']}  reordered {r['reordered']}  delayed "
                     f"{r['delayed']}  stalled {r['stalled']}  renumbered {r['renumbered']}")
    _emit(args, s, "\n".join(lines))
    return 0


# ---------------------------------------------------------------------------------------------- run
def _guidance_mode(args) -> None:
    """The manifest's guidance mode of the flight software these HIL options give."""
    from flight_sw.assembly import FswChoices, fsw_params
    from ground_sim.commands.sim import guidance_mode
    if getattr(args, "manifest", None) is not None:
        args.manifest["guidance"] = guidance_mode(fsw_params(FswChoices(
            rate_hz=args.rate, guidance_budget_s=args.guidance_budget, guidance_latency_s=args.guidance_latency)))


def _watched(args, cfg, run_hil):
    """``run_hil(cfg)`` with its progress on stderr (:class:`ground_sim.progress.HilWatcher` reads the run folder;
    without ``--out`` a temporary one, removed afterwards)."""
    import dataclasses
    import tempfile
    from ground_sim.progress import HilWatcher, note_kernels
    note_kernels(("guidance", "control", "plant"))
    tmp = None
    if cfg.out_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="rlv-hil-")
        cfg = dataclasses.replace(cfg, out_dir=tmp.name)
    try:
        with HilWatcher(cfg.out_dir, speed=cfg.speed):
            r = run_hil(cfg)
    finally:
        if tmp is not None:
            tmp.cleanup()
    if tmp is not None:
        r.pop("out_dir", None)
    return r


def run_run(args) -> int:
    from ground_sim.hil.run import HilRunConfig, run_hil
    _guidance_mode(args)
    cfg = HilRunConfig(choices=_choices(args), profile=args.fault_profile, seed=args.fault_seed, speed=args.speed,
                       guidance=args.guidance, guidance_nice=args.guidance_nice, stale_timeout_s=args.stale_timeout,
                       out_dir=args.out, lockstep=args.lockstep,
                       timeout_s=args.timeout, compare=not args.no_compare, rt_priority=10 if args.realtime else 0,
                       ground_http=args.ground_http if args.ground else None)
    try:
        r = _watched(args, cfg, run_hil)
    except RuntimeError as exc:       # a node failed to start (its log tail is in the message)
        import sys
        print(f"rlv hil run: error: {exc}", file=sys.stderr)
        return 2
    m = r["metrics"]
    cmp_ = r.get("comparison")

    def f(v, fmt):
        return "n/a" if v is None else format(v, fmt)

    lk = r["link"]
    prx = lk.get("proxy") or {}
    lines = [
        f"hil run: profile {r['profile']!r}, {m['ended_by']} ({m['end_reason']}), final mode {m['final_mode']}, "
        f"{r['wall_time_s']:.1f} s wall",
        f"  final mass {f(m['final_mass_kg'], '.1f')} kg  lateral error {f(m['lateral_error_m'], '.2f')} m  "
        f"speed {f(m['final_speed_m_s'], '.2f')} m/s  touchdown t {f(m['touchdown_time_s'], '.2f')} s",
        f"  guidance: {m['guidance_updates']} updates, {m['guidance_rejected']} rejected; "
        f"latency {_fmt_j(r['guidance_latency'])}",
        f"  control jitter (tick period): {_fmt_j(r['control_jitter'])}",
        f"  plant pacing lateness: {_fmt_j(r['plant_pacing'])}   round trip: {_fmt_j(r['round_trip'])}",
        f"  cycle slips: FSW scheduler {r['cycle_slips']['fsw_scheduler']}, commands held at the plant "
        f"{r['cycle_slips']['commands_not_fresh_at_plant_step']}, safe ticks {r['cycle_slips']['safe_command_ticks']}",
    ]
    for d in ("plant_to_fsw", "fsw_to_plant"):
        s = prx.get(d)
        if s:
            lines.append(f"  proxy {d}: received {s['received']} dropped {s['dropped']} corrupted {s['corrupted']} "
                         f"duplicated {s['duplicated']} reordered {s['reordered']} delayed {s['delayed']}")
    for name in ("plant_rx", "fsw_rx"):
        s = lk.get(name)
        if s:
            rej = {k: v for k, v in s["rejected"].items() if v}
            lines.append(f"  {name}: accepted {s['accepted_total']} lost {s['lost']} rejected {rej or 0}")
    if r.get("realtime"):
        lines.append(f"  realtime loops: {r['realtime']}")
    rs = r.get("restart")
    if rs:
        if rs.get("done"):
            tr = [t for t in (r.get("fsw_transitions") or []) if t["to"] == "safe"]
            lines.append(f"  restart: {rs['process']} killed (SIGKILL) at t ~ {rs['killed_at_mission_s']:.2f} s, new "
                         f"process ready after {rs['respawn_ready_after_s']:.2f} s wall, cold start at t = "
                         f"{f(rs.get('fsw_cold_start_at_t_s'), '.2f')} s; initial plan "
                         f"{rs.get('initial_plan') or 'n/a'}; plant safe windows {rs.get('plant_safe_windows_s')}"
                         + (f"; SAFE: {tr[-1]['reason']}" if tr else ""))
        else:
            lines.append(f"  restart: {rs['process']} at {rs['at_s']} s NOT done (the flight did not get there)")
    if cmp_:
        d = cmp_["differences"]
        lines.append(f"  vs in-process run: {'MATCHED' if cmp_['matched'] else 'DIFFERENT'}"
                     f"{' (identical)' if cmp_['identical'] else ''}; d(mass) {f(d['final_mass_kg'], '+.3f')} kg, "
                     f"d(lateral) {f(d['lateral_error_m'], '+.3f')} m, d(speed) {f(d['final_speed_m_s'], '+.3f')} m/s")
        if cmp_.get("same_plans") is False:
            hp, sp = cmp_["activated_plan_requests_s"]
            lines.append(f"    (different guidance outcomes: plans requested at {hp} s became active in HIL, {sp} s "
                         "in-process; the solves are wall-clock budgeted)")
    if "comparison_error" in r:
        lines.append(f"  vs in-process run: not available ({r['comparison_error']})")
    g = r.get("ground")
    if g:
        lines.append(f"  ground station: {g['telemetry_received']} telemetry packets (lost {g['link']['lost']}), "
                     f"{g['commands_sent']} commands, {g['commands_accepted']} accepted")
    if "out_dir" in r:
        from ground_sim.commands.sim import LANDING_GOAL
        from ground_sim.report import write_hil_report
        write_hil_report(r["out_dir"], r, LANDING_GOAL, manifest=getattr(args, "manifest", None))
        lines.append(f"  wrote {r['out_dir']}/hil_report.json, report.html, plots and the node logs")
    return _finish(args, r, lines)



# ---------------------------------------------------------------------------------------------- soak
def run_soak(args) -> int:
    import math
    import sys
    from ground_sim.hil.run import HilRunConfig, run_hil
    for name, v in (("--minutes", args.minutes), ("--sample-s", args.sample_s)):
        if not (math.isfinite(v) and v > 0):
            print(f"rlv hil soak: error: {name} must be a positive number, got {v!r}", file=sys.stderr)
            return 2
    cfg = HilRunConfig(choices=_choices(args), profile=args.fault_profile, seed=args.fault_seed,
                       guidance=args.guidance, stale_timeout_s=args.stale_timeout, out_dir=args.out,
                       compare=False, soak_s=60.0 * args.minutes, memory_sample_s=args.sample_s,
                       rt_priority=10 if args.realtime else 0)
    _guidance_mode(args)
    try:
        r = _watched(args, cfg, run_hil)
    except RuntimeError as exc:
        print(f"rlv hil soak: error: {exc}", file=sys.stderr)
        return 2
    mem = r.get("memory") or {}
    fl = (r.get("flights") or {})
    pf, ff = fl.get("plant") or [], fl.get("fsw") or []
    lines = [f"hil soak: profile {r['profile']!r}, {len(pf)} flights in {r['wall_time_s'] / 60:.1f} min wall "
             f"(same plant, FSW and guidance processes), {mem.get('sample_period_s')} s samples"]
    steady = mem.get("after_first_flight") or {}
    for name, a in (mem.get("all") or {}).items():
        st = steady.get(name) or {}
        sl = st.get("slope_mb_per_min")
        lines.append(f"  RSS {name:9s}: start {a['start_mb']:.1f}  end {a['end_mb']:.1f}  max {a['max_mb']:.1f} MB;"
                     f"  slope {a['slope_mb_per_min']:+.3f} MB/min (all)"
                     + (f", {sl:+.3f} MB/min (after flight 1)" if sl is not None else "") if a["n"] >= 3 else
                     f"  RSS {name}: {a['n']} samples")
    for p_, f_ in zip(pf, ff + [None] * (len(pf) - len(ff))):
        j = (f_ or {}).get("control_period_jitter") or {}
        end = p_["event"] if p_["event"] not in (None, "running") else p_["stop_reason"]
        lines.append(f"  flight {p_['flight']}: {end}, lateral "
                     f"{_num(p_['lateral_error_m'], '.2f')} m, speed {_num(p_['final_speed_m_s'], '.2f')} m/s; "
                     f"jitter {_fmt_j(j)}; held {p_['commands']['held']}, safe {p_['commands']['safe']}, "
                     f"missed {(f_ or {}).get('missed_ticks')}, slips {(f_ or {}).get('cycle_slips')}, "
                     f"pacing overruns {p_['pacing']['overruns']}")
    if "out_dir" in r:
        lines.append(f"  wrote {r['out_dir']}/memory.csv, memory.png, hil_report.json")
    return _finish(args, r, lines)


def _finish(args, r, lines) -> int:
    """Print the summary (or the JSON); exit code 130 if interrupted, 0 if the run completed, else 1."""
    if r.get("interrupted"):
        lines.append("  interrupted (Ctrl-C): the nodes were stopped; the report covers the run so far")
    _emit(args, r, "\n".join(lines))
    return 130 if r.get("interrupted") else (0 if r["complete"] else 1)


def _num(v, fmt):
    return "n/a" if v is None else format(v, fmt)
