"""Solve one Table 1 case with the SCvx guidance and plot it.

    python examples/solve_case.py [--case SCVxTime1] [--nodes 30] [--out DIR]

The long way round is three lines (what ``solve_case`` does)::

    problem = GuidanceProblem.from_files("SCVxTime1", nodes=30)
    x0, q0_fixed = problem.initial_state()          # Table 2's initial state; attitude free -> q0_fixed False
    result = SCvxGuidance(problem).solve(x0, q0_fixed)
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from gnc.guidance import solve_case
from gnc.models.dynamics import I_M, I_R


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="SCVxTime1")
    ap.add_argument("--nodes", type=int, default=30)
    ap.add_argument("--out", type=Path, default=Path("solve_case_out"))
    args = ap.parse_args(argv)

    sol = solve_case(args.case, nodes=args.nodes)
    res = sol.result
    print(f"{res.case} K={res.K}: {res.status} after {res.iterations} iterations, ToF {res.tof_s:.2f} s, "
          f"final mass {res.final_mass_kg:.1f} kg")
    # the plan: node times t_s, states X (mass, r_I, v_I, q_BI, omega_B), body-frame thrust U
    print(f"  starts at altitude {res.X[0, I_R]:.0f} m, ends at {res.X[-1, I_R]:.1f} m; "
          f"peak thrust {np.max(np.linalg.norm(res.U, axis=1)) / 1e3:.0f} kN; "
          f"propellant used {res.X[0, I_M] - res.X[-1, I_M]:.0f} kg")

    from ground_sim.plots.guidance import plot_guidance_solution
    for path in plot_guidance_solution(args.out, res, sol.problem):   # thrust (bounds), tilt (limit), trajectory
        print(f"  wrote {path}")
    return 0 if res.converged else 1


if __name__ == "__main__":
    raise SystemExit(main())
