"""Re-plan warm in a loop, as the flight software's guidance task does every 10 s: each new plan starts from
the previous one shifted by the time flown (``gnc.guidance.reference.warm_start``) and from the current state.

    python examples/replan_warm.py [--case SCVxTime1] [--nodes 20] [--every 5] [--replans 4]

Here the "current state" is where the previous plan says the vehicle is (perfect tracking); in a flight it is
the navigated state (``examples/closed_loop.py``).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from gnc.guidance import replan, resample_plan, solve_case
from gnc.models.dynamics import I_M, I_R


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="SCVxTime1")
    ap.add_argument("--nodes", type=int, default=20)
    ap.add_argument("--every", type=float, default=5.0, help="seconds flown between re-plans")
    ap.add_argument("--replans", type=int, default=4)
    args = ap.parse_args(argv)

    sol = solve_case(args.case, nodes=args.nodes)
    plan = sol.result
    print(f"cold: {plan.status}, {plan.iterations} iterations, {1e3 * plan.timing_s['total']:.0f} ms, "
          f"ToF {plan.tof_s:.2f} s, m_f {plan.final_mass_kg:.1f} kg")
    ok = plan.converged
    for i in range(1, args.replans + 1):
        x_now, _ = resample_plan(plan.t_s, plan.X, plan.U, np.array([args.every]))
        t0 = time.perf_counter()
        new = replan(sol.guidance, plan, args.every, x_now[0])
        ms = 1e3 * (time.perf_counter() - t0)
        print(f"re-plan {i} at {args.every * i:5.1f} s (altitude {x_now[0, I_R]:7.0f} m): {new.status}, "
              f"{new.iterations} iterations, {ms:.0f} ms, time to go {new.tof_s:.2f} s, m_f {new.final_mass_kg:.1f} kg "
              f"(mass now {x_now[0, I_M]:.0f} kg)")
        ok = ok and new.converged
        plan = new
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
