"""``rlv cases``: all 16 cases of Table 1 from the same initial state (the paper's Figs. 3-6)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ground_sim.commands.solve import add_problem_args, guidance_mode, load_problem, make_guidance, summary


def register(sub) -> None:
    p = sub.add_parser("cases", help="solve all 16 Table 1 cases; table of ToF and final mass (Figs. 3-6)")
    add_problem_args(p)
    p.set_defaults(case=None)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write cases.json and plots here")
    p.set_defaults(func=run)


def run(args) -> int:
    from gnc.guidance.cases import CASES
    from ground_sim.cli import emit
    rows, results = [], {}
    names = list(CASES) if not args.case else [args.case]
    problems = {name: load_problem(args, name) for name in names}   # every file checked before the first solve
    if getattr(args, "manifest", None) is not None:
        args.manifest["guidance"] = guidance_mode(problems[names[0]], None)
    for i, name in enumerate(names, 1):
        problem = problems[name]
        g = make_guidance(problem, False)
        x0, q0_fixed = problem.initial_state()
        res = g.solve(x0, q0_fixed)
        results[name] = res
        s = summary(problem, res)
        rows.append(s)
        print(f"[{i:2d}/{len(names)}] {name:17s} {res.status:15s} {res.iterations:3d} it  ToF {res.tof_s:7.2f} s  "
              f"m_f {res.final_mass_kg:8.1f} kg  {s['timing_ms']['total']:7.1f} ms", file=sys.stderr, flush=True)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "cases.json").write_text(json.dumps(rows, indent=2))
        from ground_sim.guidance_plots import plot_cases
        plot_cases(args.out, rows, results)
    lines = [f"{'case':17s} {'status':15s} {'iter':>4s} {'ToF [s]':>8s} {'m_f [kg]':>9s} {'time [ms]':>9s}"]
    for r in rows:
        lines.append(f"{r['case']:17s} {r['status']:15s} {r['iterations']:4d} {r['tof_s'] or float('nan'):8.2f} "
                     f"{r['final_mass_kg'] or float('nan'):9.1f} {r['timing_ms']['total']:9.1f}")
    n_ok = sum(r["converged"] for r in rows)
    lines.append(f"{n_ok}/{len(rows)} converged")
    emit(args, {"nodes": rows[0]["nodes"] if rows else None, "cases": rows, "converged": n_ok}, "\n".join(lines))
    return 0 if n_ok == len(rows) else 1
