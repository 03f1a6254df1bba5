"""``rlv solve``: one guidance solve (cold, from the scenario's initial state) and its artefacts."""
from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

from ground_sim.errors import positive_float, positive_int

TRAJECTORY_COLUMNS = ["t", "m", "rx", "ry", "rz", "vx", "vy", "vz", "q1", "q2", "q3", "q4", "wx", "wy", "wz",
                      "Tx", "Ty", "Tz"]


def register(sub) -> None:
    p = sub.add_parser("solve", help="solve one guidance problem (SCvx, cold start)")
    add_problem_args(p)
    p.add_argument("--aero-aware", action="store_true", help="Eq. 31: c_ax per node from the C_D(pi, Mach) table")
    p.add_argument("--budget", type=positive_float, default=None,
                   help="wall-clock budget in seconds (default: settings)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", type=Path, default=None, help="write trajectory.csv, solution.json and plots here")
    p.add_argument("--planner", choices=("scvx", "lcvx"), default="scvx",
                   help="scvx: the 6-DoF SCvx guidance (default); lcvx: the 3-DoF lossless-convexification plan")
    p.add_argument("--objective", choices=("fuel", "landing-error"), default="fuel",
                   help="lcvx only: minimum fuel, or minimum landing error then fuel (Blackmore et al. 2010)")
    p.set_defaults(func=run)


def case_name(text: str) -> str:
    """argparse type: one of the 16 case names of Table 1."""
    from gnc.guidance.cases import CASES
    if text not in CASES:
        raise argparse.ArgumentTypeError(f"unknown case {text!r}; the 16 cases of Table 1 are: {', '.join(CASES)}")
    return text


def node_count(text: str) -> int:
    """argparse type: the number of nodes K, in [3, gnc.config.MAX_NODES]."""
    from gnc.config import MAX_NODES
    k = positive_int(text)
    if not 3 <= k <= MAX_NODES:
        raise argparse.ArgumentTypeError(f"K must be >= 3 and <= {MAX_NODES}, got {text!r}")
    return k


def add_problem_args(p) -> None:
    p.add_argument("--case", type=case_name, default="SCVxTime1", help="Table 1 case name (default SCVxTime1)")
    p.add_argument("--nodes", type=node_count, default=None, help="number of nodes K (default: guidance.toml)")
    p.add_argument("--vehicle", type=Path, default=None, help="vehicle TOML (default: shipped reference)")
    p.add_argument("--environment", type=Path, default=None, help="environment TOML")
    p.add_argument("--scenario", type=Path, default=None, help="scenario TOML (default: Table 2)")
    p.add_argument("--guidance", type=Path, default=None, help="guidance settings TOML")


def load_problem(args, case: str | None = None):
    """The :class:`~gnc.guidance.problem.GuidanceProblem` of the parsed problem arguments."""
    from gnc.guidance.problem import GuidanceProblem
    return GuidanceProblem.from_files(case or args.case, nodes=args.nodes, vehicle=args.vehicle,
                                      environment=args.environment, scenario=args.scenario, guidance=args.guidance)


def make_guidance(problem, aero_aware: bool):
    """The :class:`~gnc.guidance.scvx.SCvxGuidance` of ``problem`` (Eq. 31 c_ax with ``aero_aware``)."""
    from gnc.guidance.scvx import SCvxGuidance
    from ground_sim.progress import note_kernels
    note_kernels()
    g = SCvxGuidance(problem)
    if aero_aware:
        from gnc.guidance.aero_aware import cax_from_drag_table
        g.cax_function = cax_from_drag_table(problem)
    return g


def summary(problem, res) -> dict:
    """The ``--json`` summary of one solve ``res`` of ``problem``."""
    import numpy as np
    from gnc.guidance.problem import constraint_violations
    t = res.timing_s
    out = {
        "case": res.case, "nodes": res.K, "status": res.status, "converged": res.converged,
        "message": res.message, "iterations": res.iterations,
        "tof_s": _num(res.tof_s), "final_mass_kg": _num(res.final_mass_kg),
        "max_virtual_control": _num(res.max_virtual_control),
        "timing_ms": {k: 1e3 * t.get(k, 0.0) for k in ("discretize", "assemble", "solve", "clarabel", "total")},
    }
    if res.X.size:
        viol = constraint_violations(problem, res.X, res.U, res.Gamma)
        out["max_constraint_violation"] = {k: _num(v) for k, v in viol.items()}
        if res.Gamma is not None:
            out["lossless_gap_n"] = _num(np.max(res.Gamma - np.linalg.norm(res.U, axis=1)))
    return out


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def guidance_mode(problem, budget_s: float | None) -> dict:
    """The manifest's guidance mode of a ground solve: always the wall-clock budget of the core."""
    s = problem.settings
    return {"mode": "wall-clock budget", "budget_s": s.time_budget_s if budget_s is None else budget_s,
            "max_iterations": s.max_iterations}


def vehicle_summary(problem) -> dict:
    v, e = problem.vehicle, problem.env
    return {
        "name": v.name, "isp_s": v.engine.isp_s, "g0_m_s2": e.g0_m_s2,
        "nozzle_exit_area_m2": v.engine.nozzle_exit_area_m2, "reference_area_m2": v.geometry.reference_area_m2,
        "c_ax": v.aero.c_ax, "dry_mass_kg": v.mass.dry_mass_kg, "wet_mass_kg": v.mass.wet_mass_kg,
        "thrust_max_n": v.engine.thrust_max_n, "thrust_min_n": v.engine.thrust_min_n,
        "gimbal_max_deg": v.engine.gimbal_max_deg, "tilt_max_deg": v.limits.tilt_max_deg,
        "omega_max_deg_s": v.limits.omega_max_deg_s, "glide_slope_deg": problem.scenario.glide_slope_deg,
        "x_cp_m": v.aero.x_cp_m, "x_cg_wet_m": v.mass.x_cg_wet_m, "x_cg_dry_m": v.mass.x_cg_dry_m,
        "atmosphere": e.atmosphere, "gravity": e.gravity,
    }


def write_trajectory_csv(path: Path, res) -> None:
    import numpy as np
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(TRAJECTORY_COLUMNS)
        for k in range(res.K):
            w.writerow([f"{v:.10g}" for v in np.concatenate([[res.t_s[k]], res.X[k], res.U[k]])])


def write_artefacts(out: Path, problem, res, summ: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    if res.X.size:
        write_trajectory_csv(out / "trajectory.csv", res)
    sol = dict(summ)
    sol["vehicle"] = vehicle_summary(problem)
    sol["history"] = [{k: (_num(v) if isinstance(v, float) else v) for k, v in h.__dict__.items()} for h in res.history]
    (out / "solution.json").write_text(json.dumps(sol, indent=2))
    if res.X.size:
        from ground_sim.guidance_plots import plot_guidance_solution
        plot_guidance_solution(out, res, problem)


def run(args) -> int:
    from ground_sim.cli import emit
    if getattr(args, "planner", "scvx") == "lcvx":
        from ground_sim.commands.solve_lcvx import run_lcvx
        return run_lcvx(args, load_problem(args))
    problem = load_problem(args)
    if getattr(args, "manifest", None) is not None:
        args.manifest["guidance"] = guidance_mode(problem, args.budget)
    g = make_guidance(problem, args.aero_aware)
    x0, q0_fixed = problem.initial_state()
    res = g.solve(x0, q0_fixed, budget_s=args.budget)
    summ = summary(problem, res)
    if res.status == "invalid-input":       # the core refused the problem: its reason, exit 2, nothing written
        if args.json:
            emit(args, summ, "")
        raise_invalid(res)
    if args.out:
        write_artefacts(args.out, problem, res, summ)
    t = summ["timing_ms"]
    human = (f"{res.case} K={res.K}: {res.status} after {res.iterations} iterations -- "
             f"ToF {res.tof_s:.2f} s, final mass {res.final_mass_kg:.1f} kg, max defect {res.max_virtual_control:.1e}\n"
             f"time {t['total']:.1f} ms (discretise {t['discretize']:.1f}, assemble {t['assemble']:.1f}, "
             f"solve {t['solve']:.1f}; Clarabel {t['clarabel']:.1f})")
    if args.out:
        human += f"\nartefacts in {args.out}"
    emit(args, summ, human)
    return 0 if res.status in ("converged",) else 1


def raise_invalid(res):
    """``invalid-input`` of the guidance core as the CLI's bad-input error (one line with the reason, exit 2)."""
    from gnc.config import ConfigError
    raise ConfigError(f"guidance refused the problem (invalid-input): {res.message}")
