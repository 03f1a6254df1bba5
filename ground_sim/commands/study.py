"""``rlv study``: the paper's closed-loop comparisons (Figures 7, 8 and 9) as one table beside the published
final mass, lateral (downrange) error and final velocity.

    rlv study [--figure 7|8|9|all] [--wind none|dryden|gust] [--seed N] [--json] [--out DIR]

* Figure 7 -- minimum-time strategies, drag model: SCVxTime1, LosslessTime1, SCVxTime2, LosslessTime2;
* Figure 8 -- cost functions, drag model: SCVxMass2, SCVxThrust2, SCVxHybrid2;
* Figure 9 -- LosslessTime2 with the tables model and the aero-aware guidance (Eq. 31).

Every row is one ``rlv sim`` flight (:func:`ground_sim.sil.run_sil`).  Our vehicle, plant and flight software
are not the paper's (its simulator is not public), so the comparison is of trends, not of numbers; the
published values are printed beside ours.  ``--out DIR`` writes ``study.json``, ``study.csv`` and, per flight,
the ``rlv sim`` artefacts in ``DIR/<figure>_<case>/``.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

# published closed-loop results (paper, Figures 7-9): final mass kg, lateral error m, final velocity m/s
PAPER = {
    ("7", "SCVxTime1"): (2803.0, 492.0, 9.2),
    ("7", "LosslessTime1"): (2792.0, 682.0, 9.0),
    ("7", "SCVxTime2"): (3794.0, 98.0, 20.0),
    ("7", "LosslessTime2"): (3521.0, 247.0, 33.0),
    ("8", "SCVxMass2"): (3985.0, 268.0, 16.0),
    ("8", "SCVxThrust2"): (4073.0, 235.0, 49.0),
    ("8", "SCVxHybrid2"): (5465.0, 596.0, 16.0),
    ("9", "LosslessTime2"): (4063.0, 67.0, 2.8),
}
FIGURES = {"7": ("drag", ["SCVxTime1", "LosslessTime1", "SCVxTime2", "LosslessTime2"]),
           "8": ("drag", ["SCVxMass2", "SCVxThrust2", "SCVxHybrid2"]),
           "9": ("tables", ["LosslessTime2"])}


def register(sub) -> None:
    p = sub.add_parser("study", help="closed-loop comparison of Figures 7-9 beside the paper's numbers")
    p.add_argument("--figure", default="all", choices=("7", "8", "9", "all"))
    p.add_argument("--wind", default="none", choices=("none", "dryden", "gust"))
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--t-max", dest="t_max", type=float, default=200.0)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write study.json / study.csv and per-flight artefacts")
    p.add_argument("--deterministic", action="store_true",
                   help="as rlv sim --deterministic: guidance bounded by its iteration cap (the same table on any "
                        "machine and under any load)")
    p.set_defaults(func=run)


def rows_for(figure: str):
    figs = ["7", "8", "9"] if figure == "all" else [figure]
    return [(f, FIGURES[f][0], case) for f in figs for case in FIGURES[f][1]]


def run(args) -> int:
    from ground_sim.cli import emit
    from ground_sim.commands.sim import _jsonable, landed, write_artefacts
    from ground_sim.sil import SilConfig, run_sil
    from flight_sw.params import load_fsw
    fsw = load_fsw().deterministic() if args.deterministic else None
    rows = []
    for fig, aero, case in rows_for(args.figure):
        cfg = SilConfig(case=case, aero=aero, wind=args.wind, seed=args.seed, aero_aware=(fig == "9"),
                        t_max_s=args.t_max, fsw=fsw)
        res = run_sil(cfg)
        s = res.summary
        pm, pl, pv = PAPER[(fig, case)]
        rows.append({"figure": fig, "case": case, "aero": aero, "aero_aware_guidance": fig == "9",
                     "final_mass_kg": s["final_mass_kg"], "lateral_error_m": s["lateral_error_m"],
                     "final_speed_m_s": s["final_speed_m_s"], "ended_by": s["ended_by"],
                     "final_mass_error_pct": s["final_mass_error_pct"], "guidance_updates": s["guidance_updates"],
                     "guidance_rejected": s["guidance_rejected"], "landing_goal_met": landed(s),
                     "mass_goal_met": s["final_mass_error_pct"] is not None and abs(s["final_mass_error_pct"]) <= 3.0,
                     "paper_final_mass_kg": pm, "paper_lateral_error_m": pl, "paper_final_speed_m_s": pv})
        if args.out:
            write_artefacts(Path(args.out) / f"fig{fig}_{case}", res)
    summary = {"figure": args.figure, "wind": args.wind, "rows": _jsonable(rows)}
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "study.json").write_text(json.dumps(summary, indent=2))
        with (out / "study.csv").open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(_jsonable(rows))
    head = (f"{'fig':>3} {'case':<14} {'aero':<6} | {'m_f [kg]':>9} {'vs plan':>7} {'e_lat [m]':>9} "
            f"{'v_f [m/s]':>9} {'ended by':<12} | paper: {'m_f':>6} {'e_lat':>6} {'v_f':>5}")
    lines = [head, "-" * len(head)]
    for r in rows:
        dm = r["final_mass_error_pct"]
        lines.append(f"{r['figure']:>3} {r['case']:<14} {r['aero']:<6} | {r['final_mass_kg']:9.0f} "
                     f"{(f'{dm:+.1f} %' if dm is not None else '-'):>7} {r['lateral_error_m']:9.1f} {r['final_speed_m_s']:9.2f} {r['ended_by']:<12} | "
                     f"       {r['paper_final_mass_kg']:6.0f} {r['paper_lateral_error_m']:6.0f} "
                     f"{r['paper_final_speed_m_s']:5.1f}")
    if args.out:
        lines.append(f"artefacts in {args.out}")
    emit(args, summary, "\n".join(lines))
    return 0 if all(r["ended_by"] == "touchdown" for r in rows) else 1
