"""``rlv cases``: all 16 cases of Table 1 from the same initial state (the paper's Figs. 3-6), under the guidance
settings' SCP algorithm or (``--algorithm``) another one, or every one (``both``: one table each)."""
from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

from ground_sim.commands.solve import add_problem_args, guidance_mode, load_problem, make_guidance, summary


def register(sub) -> None:
    from gnc.config import ALGORITHMS
    p = sub.add_parser("cases", help="solve all 16 Table 1 cases; table of ToF and final mass (Figs. 3-6)")
    add_problem_args(p)
    p.set_defaults(case=None)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write cases.json and plots here")
    p.add_argument("--algorithm", choices=ALGORITHMS + ("both",), default=None,
                   help="SCP algorithm (default: the guidance settings'); 'both' tables every algorithm")
    p.set_defaults(func=run)


def _with_algorithm(problem, algorithm: str | None):
    if algorithm is None or algorithm == problem.settings.algorithm:
        return problem
    from gnc.guidance.problem import GuidanceProblem
    s = dataclasses.replace(problem.settings, algorithm=algorithm)
    return GuidanceProblem(problem.vehicle, problem.env, problem.scenario, s, problem.case, problem.K)


def run(args) -> int:
    from gnc.config import ALGORITHMS
    from gnc.guidance.cases import CASES
    from ground_sim.cli import emit
    names = list(CASES) if not args.case else [args.case]
    problems = {name: load_problem(args, name) for name in names}   # every file checked before the first solve
    if getattr(args, "manifest", None) is not None:
        args.manifest["guidance"] = guidance_mode(problems[names[0]], None)
    chosen = getattr(args, "algorithm", None)
    algorithms = list(ALGORITHMS) if chosen == "both" else [chosen]
    tables, payload, n_ok, n_all = [], {}, 0, 0
    for algorithm in algorithms:
        rows, results = _solve_all({n: _with_algorithm(p, algorithm) for n, p in problems.items()})
        tag = rows[0]["algorithm"] if rows else str(algorithm)
        payload[tag] = rows
        if args.out:
            args.out.mkdir(parents=True, exist_ok=True)
            suffix = "" if len(algorithms) == 1 else f"_{tag}"
            (args.out / f"cases{suffix}.json").write_text(json.dumps(rows, indent=2))
            if len(algorithms) == 1:
                from ground_sim.guidance_plots import plot_cases
                plot_cases(args.out, rows, results)
        ok = sum(r["converged"] for r in rows)
        tables.append(_table(tag, rows, ok))
        n_ok, n_all = n_ok + ok, n_all + len(rows)
    first = next(iter(payload.values()), [])
    out = {"nodes": first[0]["nodes"] if first else None, "cases": first, "converged": n_ok}
    if len(payload) > 1:
        out["algorithms"] = payload
    emit(args, out, "\n\n".join(tables))
    return 0 if n_ok == n_all else 1


def _solve_all(problems: dict):
    rows, results = [], {}
    for i, (name, problem) in enumerate(problems.items(), 1):
        g = make_guidance(problem, False)
        x0, q0_fixed = problem.initial_state()
        res = g.solve(x0, q0_fixed)
        results[name] = res
        s = summary(problem, res)
        s["algorithm"] = problem.settings.algorithm
        s["reintegration_defect"] = s["max_virtual_control"]
        rows.append(s)
        print(f"[{i:2d}/{len(problems)}] {s['algorithm']:5s} {name:17s} {res.status:15s} {res.iterations:3d} it  "
              f"ToF {res.tof_s:7.2f} s  m_f {res.final_mass_kg:8.1f} kg  {s['timing_ms']['total']:7.1f} ms",
              file=sys.stderr, flush=True)
    return rows, results


def _table(tag: str, rows: list, n_ok: int) -> str:
    lines = [f"algorithm {tag}",
             f"{'case':17s} {'status':15s} {'iter':>4s} {'ToF [s]':>8s} {'m_f [kg]':>9s} {'time [ms]':>9s}"]
    for r in rows:
        lines.append(f"{r['case']:17s} {r['status']:15s} {r['iterations']:4d} {r['tof_s'] or float('nan'):8.2f} "
                     f"{r['final_mass_kg'] or float('nan'):9.1f} {r['timing_ms']['total']:9.1f}")
    lines.append(f"{n_ok}/{len(rows)} converged")
    return "\n".join(lines)
