"""``rlv sim``: one closed-loop flight (plant + flight software on a simulated clock, ``ground_sim.sil``).

    rlv sim [--case NAME] [--aero drag|tables] [--wind none|dryden|gust] [--seed N] [--scenario FILE.toml]
            [--rate HZ] [--t-max S] [--json] [--out DIR]

Prints a short summary (``--json``: one JSON object with at least case, aero, final_mass_kg,
lateral_error_m, final_speed_m_s, touchdown_time_s, guidance_updates, guidance_rejected, cycle_slips,
ended_by).  ``--out DIR`` writes ``telemetry.csv`` (flight software, 10 Hz), ``truth.csv`` (plant, 10 Hz),
``summary.json``, ``events.json``, the Figure-9-like plots ``trajectory.png``, ``altitude_velocity.png``,
``deflections.png``, ``thrust.png``, ``attitude.png`` (:mod:`ground_sim.plots.flight`) and ``report.html``.  Exit status 0 for a touchdown within the landing goal (10 m, 2 m/s),
1 for any other ending, 2 for bad input.
"""
from __future__ import annotations

import json
from pathlib import Path

from ground_sim.commands.solve import case_name
from ground_sim.errors import nonneg_int, positive_float
from ground_sim.manifest import jsonable

LANDING_GOAL = {"lateral_error_m": 10.0, "final_speed_m_s": 2.0}


def register(sub) -> None:
    p = sub.add_parser("sim", help="closed-loop flight: plant + flight software (SIL)")
    p.add_argument("--case", type=case_name, default="LosslessTime2",
                   help="Table 1 guidance case (default LosslessTime2)")
    p.add_argument("--aero", default="drag", choices=("drag", "tables"), help="plant body aero model")
    p.add_argument("--wind", default="none", choices=("none", "dryden", "gust"), help="plant wind model")
    p.add_argument("--seed", type=nonneg_int, default=1, help="wind / turbulence seed")
    p.add_argument("--scenario", type=Path, default=None,
                   help="scenario TOML: [scenario] (Table 2 format) and optional [sil] (t_max_s, [[sil.fault]])")
    p.add_argument("--aero-aware", dest="aero_aware", action="store_true", default=None,
                   help="guidance Eq. 31 (default: on with --aero tables)")
    p.add_argument("--rate", type=positive_float, default=None, help="flight-software base / control rate in Hz (default 100)")
    p.add_argument("--t-max", dest="t_max", type=positive_float, default=None, help="time limit of the flight in s")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write telemetry, summary and plots here")
    p.add_argument("--deterministic", action="store_true",
                   help="guidance bounded by its iteration cap, plans released after the configured worst-case "
                        "latency (budget_mode = 'iterations'): the same flight on any machine")
    p.add_argument("--from-campaign", dest="from_campaign", type=Path, default=None, metavar="DIR",
                   help="re-fly one run of a Monte Carlo campaign exactly (with --run I; other flight options "
                        "come from the campaign)")
    p.add_argument("--run", dest="run_index", type=nonneg_int, default=None, metavar="I", help="run index, with --from-campaign")
    p.set_defaults(func=run)


def config_from_args(args):
    from ground_sim.sil import SilConfig, load_sil_scenario
    scenario, t_max, faults = None, 200.0, ()
    if args.scenario is not None:
        scenario, sil = load_sil_scenario(args.scenario)
        t_max, faults = sil.t_max_s, sil.fault
    if args.t_max is not None:
        t_max = args.t_max
    fsw = None
    if getattr(args, "deterministic", False):
        from flight_sw.params import load_fsw
        fsw = load_fsw().deterministic()
    return SilConfig(case=args.case, aero=args.aero, wind=args.wind, seed=args.seed, aero_aware=args.aero_aware,
                     scenario=scenario, t_max_s=t_max, faults=tuple(faults), control_rate_hz=args.rate, fsw=fsw)


def landed(summary: dict) -> bool:
    return (summary["ended_by"] == "touchdown"
            and summary["lateral_error_m"] <= LANDING_GOAL["lateral_error_m"]
            and summary["final_speed_m_s"] <= LANDING_GOAL["final_speed_m_s"])


def guidance_mode(fsw=None) -> dict:
    """The manifest's guidance mode of a flight with flight-software parameters ``fsw`` (default fsw.toml)."""
    from flight_sw.params import load_fsw
    p = fsw if fsw is not None else load_fsw()
    g = p.guidance
    det = g.budget_mode == "iterations"
    return {"mode": "deterministic" if det else "wall-clock budget", "budget_mode": g.budget_mode,
            "budget_wall_s": None if det else p.scheduler.guidance_budget_s, "latency": g.latency,
            "worst_case_latency_s": g.worst_case_latency_s}


def write_artefacts(out: Path, result, manifest: dict | None = None) -> None:
    """``rlv sim`` artefacts of ``result`` in ``out`` (with ``manifest.json`` when ``manifest`` is given)."""
    import numpy as np
    from ground_sim.plant.plant import TELEMETRY_COLUMNS
    out.mkdir(parents=True, exist_ok=True)
    if manifest is not None:
        from ground_sim.manifest import write_manifest
        write_manifest(out, manifest)
    result.fsw.telemetry.to_csv(out / "telemetry.csv")
    np.savetxt(out / "truth.csv", result.truth, delimiter=",", header=",".join(TELEMETRY_COLUMNS), comments="",
               fmt="%.10g")
    (out / "summary.json").write_text(json.dumps(jsonable(result.summary), indent=2))
    events = {"fsw_events": result.fsw.events, "transitions": result.fsw.modes.log(),
              "plans": [i.as_dict() for i in result.fsw.store.history],
              "scheduler": result.fsw.scheduler.stats()}
    (out / "events.json").write_text(json.dumps(jsonable(events), indent=2))
    from ground_sim.plots.flight import plot_flight
    plot_flight(out, result)
    from ground_sim.report import write_sim_report
    write_sim_report(out, jsonable(result.summary), LANDING_GOAL, manifest=manifest)


def human_summary(s: dict) -> str:
    td = f"touchdown at t = {s['touchdown_time_s']:.2f} s" if s["touchdown_time_s"] is not None else \
        f"ended by {s['ended_by']} ({s['end_reason']})"
    err = s.get("final_mass_error_pct")
    err_txt = f" ({err:+.2f} % vs the last plan)" if err is not None else ""
    lines = [
        f"{s['case']} / aero {s['aero']} / wind {s['wind']}: {td}",
        f"  lateral error {s['lateral_error_m']:.2f} m, final speed {s['final_speed_m_s']:.2f} m/s "
        f"(goal 10 m, 2 m/s: {'met' if landed(s) else 'NOT met'}), final mass {s['final_mass_kg']:.1f} kg{err_txt}",
        f"  guidance: {s['guidance_updates']} plans in force, {s['guidance_rejected']} rejected "
        f"{s['rejections'] or ''}; cycle slips {s['cycle_slips']}, control overruns {s['control_overruns']}; "
        f"final mode {s['final_mode']}",
    ]
    return "\n".join(lines)


def run(args) -> int:
    from ground_sim.cli import emit
    from ground_sim.progress import note_kernels
    from ground_sim.sil import run_sil
    from flight_sw.params import load_fsw
    if args.from_campaign is not None or args.run_index is not None:
        cfg, campaign_run = None, _campaign_run(args)
        mode = guidance_mode(load_fsw().deterministic())     # a campaign's closed loop flies deterministic
    else:
        cfg, campaign_run = config_from_args(args), None
        mode = guidance_mode(cfg.fsw)
    if getattr(args, "manifest", None) is not None:
        args.manifest["guidance"] = mode
    note_kernels(("guidance", "control", "plant"))
    if cfg is not None:
        from ground_sim.progress import SimProgress
        cfg.progress = SimProgress()
    result = _refly(campaign_run) if cfg is None else run_sil(cfg)
    s = result.summary
    if args.out:
        write_artefacts(args.out, result, manifest=getattr(args, "manifest", None))
    human = human_summary(s) + (f"\n  artefacts in {args.out}" if args.out else "")
    emit(args, jsonable(s), human)
    return 0 if landed(s) else 1


def _campaign_run(args):
    """``--from-campaign DIR --run I``: the run's inputs re-drawn from the campaign seed and index (checked
    bitwise against the recorded ones); only a closed-loop campaign can be re-flown here."""
    from gnc.config import ConfigError
    from ground_sim.montecarlo import load_campaign_run
    if args.from_campaign is None or args.run_index is None:
        raise ConfigError("--from-campaign DIR and --run I go together")
    run = load_campaign_run(args.from_campaign, args.run_index)
    if "closed_loop" not in str(run.run_function):
        raise ConfigError(f"{args.from_campaign}: the campaign flew {run.run_function!r}, not the closed loop")
    return run


def _refly(run):
    """Fly campaign run ``run`` through the same closed loop as the campaign (deterministic guidance)."""
    from ground_sim.montecarlo.runners import fly_closed_loop
    result, _hook = fly_closed_loop(run.inputs)
    return result
