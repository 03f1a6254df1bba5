"""``rlv sim``: one closed-loop flight (plant + flight software on a simulated clock, ``ground_sim.sil``).

    rlv sim [--case NAME] [--aero drag|tables] [--wind none|dryden|gust] [--seed N] [--scenario FILE.toml]
            [--rate HZ] [--t-max S] [--json] [--out DIR]

Prints a short summary (``--json``: one JSON object with at least case, aero, final_mass_kg,
lateral_error_m, final_speed_m_s, touchdown_time_s, guidance_updates, guidance_rejected, cycle_slips,
ended_by).  ``--out DIR`` writes ``telemetry.csv`` (flight software, 10 Hz), ``truth.csv`` (plant, 10 Hz),
``summary.json``, ``events.json`` and the Figure-9-like plots ``trajectory.png``, ``altitude_velocity.png``,
``deflections.png``, ``thrust.png``.  Exit status 0 for a touchdown within the landing goal (10 m, 2 m/s),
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
    plot_flight(out, result)


def plot_flight(out: Path, result) -> None:
    """Figure-9-like plots: trajectory, altitude vs velocity, TVC and fin deflections, thrust + threshold."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from ground_sim.plant.plant import TELEMETRY_COLUMNS
    T = {c: i for i, c in enumerate(TELEMETRY_COLUMNS)}
    tr = result.truth
    tel = result.fsw.telemetry
    t = tr[:, T["t_s"]]
    case = result.summary["case"]

    fig, ax = plt.subplots(1, 2, figsize=(10, 4.5))
    ax[0].plot(tr[:, T["r_z_m"]] / 1e3, tr[:, T["r_x_m"]] / 1e3, label="flown")
    ref_x, ref_z = tel.column("ref_r_x_m"), tel.column("ref_r_z_m")
    ax[0].plot(ref_z / 1e3, ref_x / 1e3, "--", label="reference (plan)")
    ax[0].plot([0], [0], "k*", ms=10, label="landing site")
    ax[0].set(xlabel="z_I [km]", ylabel="altitude x_I [km]", title=f"{case}: trajectory")
    ax[0].legend()
    ax[0].grid(True)
    ax[1].plot(tr[:, T["r_y_m"]], tr[:, T["r_z_m"]])
    ax[1].plot([0], [0], "k*", ms=10)
    ax[1].set(xlabel="y_I [m]", ylabel="z_I [m]", title="ground track")
    ax[1].grid(True)
    fig.tight_layout()
    fig.savefig(out / "trajectory.png", dpi=110)
    plt.close(fig)

    speed = np.linalg.norm(tr[:, T["v_x_m_s"]:T["v_z_m_s"] + 1], axis=1)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(speed, tr[:, T["r_x_m"]] / 1e3)
    ax.set(xlabel="|v| [m/s]", ylabel="altitude [km]", title=f"{case}: altitude vs velocity")
    ax.grid(True)
    fig.tight_layout()
    fig.savefig(out / "altitude_velocity.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(t, np.degrees(tr[:, T["gimbal_y_rad"]]), label="gimbal y")
    ax[0].plot(t, np.degrees(tr[:, T["gimbal_z_rad"]]), label="gimbal z")
    ax[0].set(ylabel="TVC [deg]", title=f"{case}: control inputs")
    ax[0].legend()
    ax[0].grid(True)
    for k in range(4):
        ax[1].plot(t, np.degrees(tr[:, T[f"fin{k + 1}_rad"]]), label=f"fin {k + 1}")
    ax[1].set(xlabel="t [s]", ylabel="fins [deg]")
    ax[1].legend(ncol=4)
    ax[1].grid(True)
    fig.tight_layout()
    fig.savefig(out / "deflections.png", dpi=110)
    plt.close(fig)

    thr = result.fsw.control.allocation.tvc_thrust_threshold_n
    fig, ax = plt.subplots(figsize=(7, 3.8))
    ax.plot(tel.column("t_s"), tel.column("thrust_ref_net_n") / 1e3, label="reference |T| (net)")
    ax.plot(t, tr[:, T["thrust_net_n"]] / 1e3, label="delivered (net)")
    ax.axhline(thr / 1e3, color="r", ls="--", label="TVC / fins threshold")
    ax.set(xlabel="t [s]", ylabel="thrust [kN]", title=f"{case}: thrust magnitude")
    ax.legend()
    ax.grid(True)
    fig.tight_layout()
    fig.savefig(out / "thrust.png", dpi=110)
    plt.close(fig)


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
    result = _refly(campaign_run) if cfg is None else run_sil(cfg)
    s = result.summary
    if args.out:
        write_artefacts(args.out, result)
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
