"""``rlv montecarlo --runs N [--case NAME] [--dispersions FILE.toml] [--seed S] [--workers W]
[--scheduler ADDRESS] [--json] [--out DIR] [--resume]``: a Monte Carlo campaign of dispersed flights."""
from __future__ import annotations

import sys
from pathlib import Path

from ground_sim.errors import nonneg_int, positive_float, positive_int


def register(subparsers) -> None:
    from ground_sim.montecarlo.runners import DEFAULT_RUN_FUNCTION, RUN_FUNCTIONS
    p = subparsers.add_parser(
        "montecarlo", help="Monte Carlo campaign of dispersed flights (process pool or Dask)",
        description="Fly N dispersed runs (inputs drawn from the campaign seed and the run index, so any run can "
                    "be re-flown exactly), record one row per run incrementally (crash-safe, --resume continues), "
                    "summarise against the landing criteria.  Exit code 0: criteria met, 1: not met, "
                    "130: interrupted, 2: bad input.")
    p.add_argument("--runs", type=positive_int, default=None, help="number of runs (required unless --resume)")
    p.add_argument("--case", default=None,
                   help="case flown by the run function (open_loop: a replay scenario TOML, default the shipped "
                        "replay_default.toml; closed_loop: 'NAME[;wind=none|dryden|gust][;aero=drag|tables]"
                        "[;t_max_s=S]', default 'LosslessTime2;wind=dryden')")
    p.add_argument("--dispersions", type=Path, default=None, metavar="FILE.toml",
                   help="dispersions/criteria TOML (default: ground_sim/data/dispersions_default.toml)")
    p.add_argument("--seed", type=nonneg_int, default=None, help="campaign seed (default 1)")
    p.add_argument("--workers", type=nonneg_int, default=None,
                   help="local worker processes (default: all cores; 0 = in-process, serial) or LocalCluster size")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on Dask distributed: 'local' (a LocalCluster of --workers processes) or tcp://host:port")
    p.add_argument("--timeout", type=positive_float, default=None, metavar="S",
                   help="per-run timeout in seconds (default: [campaign].run_timeout_s of the dispersions file)")
    p.add_argument("--run-function", default=None, metavar="NAME",
                   help=f"what one run flies: {', '.join(sorted(RUN_FUNCTIONS))} or module:function "
                        f"(default: {DEFAULT_RUN_FUNCTION})")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="campaign directory (manifest, runs journal and table, summary.json, plots); "
                        "without it nothing is kept")
    p.add_argument("--resume", action="store_true",
                   help="continue the campaign in --out DIR (unspecified options are taken from its manifest)")
    p.add_argument("--trust-manifest", action="store_true",
                   help="with --resume: import the run function the folder's manifest names even if it is not a "
                        "registered one (only for folders you made or trust)")
    p.set_defaults(func=run, owns_manifest=True)


def _spec(args):
    from gnc.config import ConfigError
    from ground_sim.montecarlo.campaign import CampaignSpec, spec_from_manifest
    from ground_sim.montecarlo.dispersions import load_campaign_file
    from ground_sim.montecarlo.store import CampaignStore
    file = load_campaign_file(args.dispersions) if args.dispersions else None
    if args.resume:
        if args.out is None:
            raise ConfigError("--resume needs --out DIR (the campaign to continue)")
        store = CampaignStore(args.out)
        if store.exists():
            return spec_from_manifest(store.read_manifest(), trust=args.trust_manifest, where=args.out,
                                      runs=args.runs, seed=args.seed, case=args.case,
                                      file=file, run_function=args.run_function, timeout_s=args.timeout)
    if args.runs is None:
        raise ConfigError("--runs N is required (unless --resume of an existing campaign)")
    kw = dict(runs=args.runs, seed=1 if args.seed is None else args.seed, case=args.case,
              run_function=args.run_function, timeout_s=args.timeout)
    if file is not None:
        kw["file"] = file
    return CampaignSpec(**kw)


def human_summary(res) -> str:
    s = res.summary
    c = s["criteria"]
    lines = [
        f"montecarlo: {s['runs_recorded']}/{s['runs_planned']} runs recorded ({s['runs_ok']} ok, "
        f"{s['runs_failed']} failed){'  INTERRUPTED' if res.interrupted else ''}",
        f"  run function {s['run_function']}, case {s['case'] or 'default'}, seed {s['seed']}, {s['executor']}",
        f"  success {s['successes']}/{s['runs_recorded']} = {100 * s['success_rate']:.1f} % against "
        f"{c['lateral_error_max_m']:g} m, {c['touchdown_speed_max_m_s']:g} m/s, tilt {c['tilt_max_deg']:g} deg, "
        f"rate {c['rate_max_deg_s']:g} deg/s (required {100 * c['required_success_rate']:.0f} %): "
        f"{'MET' if s['criteria_met'] else 'NOT MET'}",
    ]
    if s["events"]:
        lines.append("  events: " + ", ".join(f"{k} {v}" for k, v in sorted(s["events"].items())))
    m = s["metrics"]
    for key, label, unit in (("lateral_error_m", "lateral error", "m"), ("final_speed_m_s", "final speed", "m/s"),
                             ("final_mass_kg", "final mass", "kg")):
        if key in m:
            st = m[key]
            lines.append(f"  {label}: p50 {st['p50']:.2f} {unit}, p95 {st['p95']:.2f}, p99 {st['p99']:.2f}, "
                         f"max {st['max']:.2f}")
    w = s["worst_runs"].get("lateral_error_m") or []
    if w:
        lines.append("  worst lateral error: " + ", ".join(f"#{r['index']} {r['lateral_error_m']:.1f} m" for r in w[:5]))
    for f in s["failed_runs"][:5]:
        lines.append(f"  failed #{f['index']}: {f['failure']}")
    if len(s["failed_runs"]) > 5:
        lines.append(f"  ... {len(s['failed_runs']) - 5} more failed runs (summary.json)")
    sess = s["session"]
    if sess["runs"]:
        per = ""
        if s.get("run_wall_s") and s.get("run_cpu_s"):
            per = f"; per run p50 {s['run_wall_s']['p50']:.2f} s wall, {s['run_cpu_s']['p50']:.2f} s CPU"
        lines.append(f"  this session: {sess['runs']} runs in {sess['wall_s']:.1f} s "
                     f"({sess['runs_per_minute']:.1f} runs/min{per})")
    if res.table_path is not None and res.table_path.suffix == ".csv":
        lines.append("  note: pyarrow is not installed, so the table is runs.csv, not runs.parquet "
                     "(pip install pyarrow, a run-time dependency of rlv-gnc)")
    if res.out_dir is not None:
        lines.append(f"  wrote {res.out_dir}/ ({res.table_path.name if res.table_path else 'no table'}, runs.jsonl, "
                     f"summary.json{', plots' if s.get('plots') else ''})")
    if res.interrupted:
        lines.append(f"  continue with: rlv montecarlo --out {res.out_dir} --resume")
    return "\n".join(lines)


def run(args) -> int:
    from ground_sim.cli import emit
    from ground_sim.montecarlo.campaign import run_campaign
    from ground_sim.progress import note_kernels
    spec = _spec(args)              # every run argument checked here, before the first run
    if "closed_loop" in spec.run_function:
        note_kernels(("guidance", "control", "plant"))
    elif "open_loop" in spec.run_function:
        note_kernels(("plant",))
    res = run_campaign(spec, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                       progress=sys.stderr, plots=not args.no_plots, trust_manifest=args.trust_manifest)
    if res.out_dir is not None:
        from ground_sim.report import write_campaign_report
        write_campaign_report(res.out_dir, res.summary)
    out = dict(res.summary)
    out["exit_code"] = res.exit_code
    out["out_dir"] = str(res.out_dir) if res.out_dir else None
    out["table"] = str(res.table_path) if res.table_path else None
    emit(args, out, human_summary(res))
    return res.exit_code
