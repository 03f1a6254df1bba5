"""``rlv solve --planner lcvx``: the 3-DoF lossless-convexification plan of the same problem and its artefacts.

The plan is written in the 6-DoF layout of ``rlv solve`` (``trajectory.csv``: attitude with x_B along the
thrust, :func:`gnc.guidance.lcvx.lcvx_reference`) so the same tools read both.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from gnc.guidance.lcvx import lcvx_reference, problem_from_guidance, solve_lcvx
from gnc.guidance.problem import GuidanceProblem

TRAJECTORY_COLUMNS = ["t", "m", "rx", "ry", "rz", "vx", "vy", "vz", "q1", "q2", "q3", "q4", "wx", "wy", "wz",
                      "Tx", "Ty", "Tz", "Gamma"]


def write_lcvx_trajectory(path: Path, t, X, U, Gamma) -> None:
    """``trajectory.csv`` of ``rlv solve`` (thrust in the body frame) plus the lossless slack Gamma (N)."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(TRAJECTORY_COLUMNS)
        for k in range(t.size):
            w.writerow([f"{v:.10g}" for v in np.concatenate([[t[k]], X[k], U[k], [Gamma[k]]])])


def run_lcvx(args, problem: GuidanceProblem) -> int:
    """Solve, print the summary (``--json``: one object), write the artefacts under ``--out``; exit 0 if
    converged, 1 otherwise."""
    from ground_sim.cli import emit
    lp = problem_from_guidance(problem)
    if getattr(args, "manifest", None) is not None:
        args.manifest["guidance"] = {"mode": "lcvx (one SOCP per t_f, no budget)", "objective": args.objective}
    sol = solve_lcvx(lp, args.objective)
    summ = sol.summary()
    summ["case_settings"] = {"nodes": problem.K, "scenario": problem.scenario.name}
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        if sol.t.size:
            X, U, _sigma, _ = lcvx_reference(problem, solution=sol)
            if X is not None:
                write_lcvx_trajectory(out / "trajectory.csv", sol.t, X, U, sol.Gamma)
        (out / "solution.json").write_text(json.dumps(summ, indent=2, default=float))
    ok = sol.status == "converged"
    if sol.t.size:
        human = (f"LCvx ({args.objective}) K={problem.K}: {sol.status} -- t_f {sol.t_f:.2f} s, final mass "
                 f"{sol.final_mass_kg:.1f} kg, landing error {sol.landing_error_m:.1f} m\n"
                 f"{sol.n_solves} SOCP solves in {1e3 * sol.solve_time_s:.1f} ms (median SOCP "
                 f"{summ['socp_time_ms_median']:.1f} ms); re-integration defects {sol.defects['position_m']:.2f} m, "
                 f"{sol.defects['velocity_m_s']:.2f} m/s, {sol.defects['mass_kg']:.2f} kg")
        if sol.message != "ok":
            human += f"\n{sol.message}"
    else:
        human = f"LCvx ({args.objective}) K={problem.K}: {sol.status} -- {sol.message} ({sol.n_solves} solves)"
    if args.out:
        human += f"\nartefacts in {args.out}"
    emit(args, summ, human)
    return 0 if ok else 1
