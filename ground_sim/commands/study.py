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

from ground_sim.errors import nonneg_int, positive_float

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
    p.add_argument("--seed", type=nonneg_int, default=1)
    p.add_argument("--t-max", dest="t_max", type=positive_float, default=200.0)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write study.json / study.csv and per-flight artefacts")
    p.add_argument("--deterministic", action="store_true",
                   help="as rlv sim --deterministic: guidance bounded by its iteration cap (the same table on any "
                        "machine and under any load)")
    p.set_defaults(func=run)


def rows_for(figure: str):
    figs = ["7", "8", "9"] if figure == "all" else [figure]
    return [(f, FIGURES[f][0], case) for f in figs for case in FIGURES[f][1]]


HEAD = (f"{'fig':>3} {'case':<14} {'aero':<6} | {'m_f [kg]':>9} {'vs plan':>7} {'e_lat [m]':>9} "
        f"{'v_f [m/s]':>9} {'ended by':<12} | paper: {'m_f':>6} {'e_lat':>6} {'v_f':>5}")


def table_line(r: dict) -> str:
    """One row of the study table (the same line in the progress output and the final table)."""
    dm = r["final_mass_error_pct"]
    return (f"{r['figure']:>3} {r['case']:<14} {r['aero']:<6} | {r['final_mass_kg']:9.0f} "
            f"{(f'{dm:+.1f} %' if dm is not None else '-'):>7} {r['lateral_error_m']:9.1f} "
            f"{r['final_speed_m_s']:9.2f} {r['ended_by']:<12} | "
            f"       {r['paper_final_mass_kg']:6.0f} {r['paper_lateral_error_m']:6.0f} "
            f"{r['paper_final_speed_m_s']:5.1f}")


def study_row(fig: str, aero: str, case: str, s: dict) -> dict:
    """The table row of one flight's SIL summary ``s`` beside the paper's numbers."""
    from ground_sim.commands.sim import landed
    pm, pl, pv = PAPER[(fig, case)]
    return {"figure": fig, "case": case, "aero": aero, "aero_aware_guidance": fig == "9",
            "final_mass_kg": s["final_mass_kg"], "lateral_error_m": s["lateral_error_m"],
            "final_speed_m_s": s["final_speed_m_s"], "ended_by": s["ended_by"],
            "final_mass_error_pct": s["final_mass_error_pct"], "guidance_updates": s["guidance_updates"],
            "guidance_rejected": s["guidance_rejected"], "landing_goal_met": landed(s),
            "mass_goal_met": s["final_mass_error_pct"] is not None and abs(s["final_mass_error_pct"]) <= 3.0,
            "paper_final_mass_kg": pm, "paper_lateral_error_m": pl, "paper_final_speed_m_s": pv}


class IncrementalCsv:
    """``study.csv`` written row by row (flushed after each flight: a killed study keeps its finished rows)."""

    def __init__(self, path: Path | None):
        self.path, self._fh, self._w = path, None, None

    def add(self, row: dict) -> None:
        if self.path is None:
            return
        if self._w is None:
            self._fh = self.path.open("w", newline="")
            self._w = csv.DictWriter(self._fh, fieldnames=list(row))
            self._w.writeheader()
        self._w.writerow(row)
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()


def run(args) -> int:
    import time
    from ground_sim.cli import emit
    from ground_sim.commands.sim import guidance_mode, write_artefacts
    from ground_sim.manifest import jsonable
    from ground_sim.progress import note_kernels, say
    from ground_sim.sil import SilConfig, run_sil
    from flight_sw.params import load_fsw
    fsw = load_fsw().deterministic() if args.deterministic else None
    if getattr(args, "manifest", None) is not None:
        args.manifest["guidance"] = guidance_mode(fsw)
    out = Path(args.out) if args.out else None
    plan = rows_for(args.figure)
    table = IncrementalCsv(out / "study.csv" if out else None)
    note_kernels(("guidance", "control", "plant"))
    say(f"study: {len(plan)} closed-loop flights ({'deterministic' if fsw else 'wall-clock'} guidance)")
    say("      " + HEAD)
    rows = []
    try:
        for i, (fig, aero, case) in enumerate(plan, 1):
            cfg = SilConfig(case=case, aero=aero, wind=args.wind, seed=args.seed, aero_aware=(fig == "9"),
                            t_max_s=args.t_max, fsw=fsw)
            t0 = time.monotonic()
            res = run_sil(cfg)
            row = jsonable(study_row(fig, aero, case, res.summary))
            rows.append(row)
            table.add(row)
            say(f"[{i}/{len(plan)}] {table_line(row)}  ({time.monotonic() - t0:.0f} s)")
            if out:
                write_artefacts(out / f"fig{fig}_{case}", res, args.manifest)
    finally:
        table.close()
    summary = {"figure": args.figure, "wind": args.wind, "rows": rows}
    if out:
        (out / "study.json").write_text(json.dumps(jsonable(summary), indent=2))
    lines = [HEAD, "-" * len(HEAD)] + [table_line(r) for r in rows]
    if out:
        lines.append(f"artefacts in {out}")
    emit(args, summary, "\n".join(lines))
    return 0 if all(r["ended_by"] == "touchdown" for r in rows) else 1
