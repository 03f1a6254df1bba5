"""``rlv envelope``: the guidance (or, with ``--closed-loop``, the closed loop) over a grid of initial conditions
around Table 2, on the Monte Carlo executors; resumable; ``points.csv``, ``summary.json``, ``envelope_map.png``
and ``manifest.json`` under ``--out``."""
from __future__ import annotations

import sys
from pathlib import Path

from ground_sim.commands.solve import case_name, node_count
from ground_sim.errors import nonneg_int, positive_float


def register(sub) -> None:
    p = sub.add_parser("envelope", help="solve (or fly, --closed-loop) a grid of initial conditions around Table 2")
    p.add_argument("--case", action="append", type=case_name, default=None,
                   help="Table 1 case (repeatable; default SCVxTime1 and LosslessTime2; with --closed-loop the "
                        "flight software's own case, fsw.toml)")
    p.add_argument("--planner", choices=("scvx", "lcvx"), default="scvx", help="guidance planner (default scvx)")
    p.add_argument("--grid", type=Path, default=None, help="grid TOML (default ground_sim/data/envelope_default.toml)")
    p.add_argument("--nodes", type=node_count, default=None, help="number of nodes K (default: guidance.toml)")
    p.add_argument("--guidance", type=Path, default=None,
                   help="guidance settings TOML (default gnc/data/guidance.toml; e.g. algorithm = \"ptr\")")
    p.add_argument("--closed-loop", action="store_true", help="fly every point through the SIL instead")
    p.add_argument("--scenario-aoa", action="store_true",
                   help="the scenario's angle-of-attack limits instead of the flight software's (fsw.toml)")
    p.add_argument("--workers", type=nonneg_int, default=None, help="local worker processes (0 = serial; default: cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler: 'local' or tcp://host:port")
    p.add_argument("--timeout", type=positive_float, default=None,
                   help="per-point timeout in seconds (default 300; 1200 with --closed-loop)")
    p.add_argument("--resume", action="store_true", help="continue the envelope recorded in --out")
    p.add_argument("--out", type=Path, default=None, help="directory for the results (default out/envelope)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    from ground_sim.cli import emit
    from ground_sim.envelope import DEFAULT_CASES, EnvelopeSpec, load_grid, run_envelope
    from ground_sim.envelope.report import human_summary
    grid = load_grid(args.grid)
    cases = args.case
    if not cases:
        if args.closed_loop:
            from flight_sw.params import load_fsw
            cases = [load_fsw().guidance.case]
        else:
            cases = list(DEFAULT_CASES)
    spec = EnvelopeSpec(grid=grid, cases=tuple(cases), planner=args.planner, nodes=args.nodes,
                        fsw_aoa=not args.scenario_aoa, closed_loop=args.closed_loop,
                        timeout_s=args.timeout or (1200.0 if args.closed_loop else 300.0),
                        guidance_file=str(args.guidance) if args.guidance else None,
                        grid_source=str(args.grid or "ground_sim/data/envelope_default.toml"))
    out = args.out or Path("out/envelope" + ("_closed_loop" if args.closed_loop else ""))
    res = run_envelope(spec, out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                       progress=sys.stderr)
    human = human_summary(res.summary) + f"\nwrote {out}/points.csv, summary.json, envelope_map.png, manifest.json"
    emit(args, res.summary, human)
    if res.interrupted:
        return 130
    key = "landed" if args.closed_loop else "converged"
    return 0 if all(d[key] == d["points"] for d in res.summary["cases"].values()) else 1
