"""Time the CVXPY baselines on our iterations (replay) and, optionally, free-running; compare costs.

Both go through gnc's own loop (:mod:`bench.baselines.replay`): our cold solve and warm re-plan are captured
with ``g.on_subproblem`` and each captured subproblem is re-solved by each baseline; the free-running runs set
the baseline as ``g.subsolver``.
"""
from __future__ import annotations

import gc
import time
import warnings

import numpy as np

from bench.baselines.cvxpy_scvx import CvxpyBaseline
from bench.baselines.replay import FREE_RUNNING_BUDGET_S, capture, free_run, replay, same_decisions
from bench.guidance import make_problem, replan_inputs, solver_setup
from bench.stats import summarize
from gnc.guidance.scvx import SCvxGuidance

ALL = (("param", "CLARABEL"), ("param", "ECOS"), ("naive", "CLARABEL"), ("naive", "ECOS"))


def _status_key(status: str) -> str:
    return status if len(status) < 40 else status.split(":")[0]


def replay_summary(runs: list[list]) -> dict:
    """``runs``: one list of :class:`~bench.baselines.replay.ReplayIteration` per repetition of the same run."""
    its = [r for run in runs for r in run]
    # costs are compared where both sides claim an accurate optimum (an inaccurate stop is no optimum)
    ok = [r for r in its if r.status == "optimal" and r.status_ours == "Solved"]
    statuses = {}
    for r in runs[0]:
        statuses[_status_key(r.status)] = statuses.get(_status_key(r.status), 0) + 1
    return dict(
        iterations=len(runs[0]), reps=len(runs),
        per_iteration=summarize([r.t_iteration for r in its]),
        cvxpy_call=summarize([r.t_wall for r in its]),
        solver=summarize([r.t_solver for r in its]),
        compile=summarize([r.t_compile for r in its]),
        cvxpy_overhead=summarize([r.t_wall - r.t_solver for r in its]),
        full_solve=summarize([sum(r.t_iteration for r in run) for run in runs]),
        solver_full=summarize([np.nansum([r.t_solver for r in run]) for run in runs]),
        statuses=statuses,
        optimal_iterations=int(sum(1 for r in runs[0] if r.status == "optimal")),
        compared_iterations=int(sum(1 for r in runs[0] if r.status == "optimal" and r.status_ours == "Solved")),
        cost_rel_diff_max=float(max((r.rel_cost_diff for r in ok), default=float("nan"))),
        cost_rel_diff_median=float(np.median([r.rel_cost_diff for r in ok])) if ok else float("nan"),
        per_iteration_costs=[dict(it=r.iteration, tol=r.tol, ours=r.obj_ours, baseline=r.obj_baseline,
                                  status=r.status, status_ours=r.status_ours) for r in runs[0]],
    )


def run_summary(run, plain, setup_s: float) -> dict:
    """Our captured run: its figures, and whether it took the same path as the plain ``g.solve`` (the
    observer must not change the loop)."""
    res = run.result
    h = res.history
    setup = setup_s if np.isfinite(setup_s) else 0.0
    return dict(iterations=res.iterations, status=res.status, tof_s=float(res.sigma_s),
                vs_plain_solve=same_decisions(res, plain),
                ours_loop=summarize([x.t_discretize_s + x.t_assemble_s for x in h]),
                ours_solve_call=summarize([x.t_solve_s for x in h]),
                ours_clarabel=summarize([min(max(x.t_clarabel_s - setup, 0.0), x.t_solve_s) for x in h]),
                snapshot=summarize([c.t_snapshot for c in run.iterations]))


def bench_baselines(case: str, which=ALL, reps: int = 2, K: int | None = None, free_running: bool = False,
                    progress=None) -> dict:
    """Replay our cold and warm iterations of ``case`` with each baseline ``(flavour, solver)``."""
    say = progress or (lambda *_: None)
    warnings.filterwarnings("ignore", message="Solution may be inaccurate")
    pr = make_problem(case, K)
    x0, q0_fixed = pr.initial_state()
    g = SCvxGuidance(pr)
    say(f"baselines {case}: capturing our iterations")
    plain = g.solve(x0, q0_fixed)                       # also the Clarabel setup of this structure
    cold = capture(g, x0, q0_fixed)
    x_now, ref = replan_inputs(cold.result, pr.K)
    plain_w = g.solve(x_now, True, reference=ref)
    warm = capture(g, x_now, True, reference=ref)
    runs = {"cold": (cold, plain, solver_setup(g, q0_fixed)), "warm": (warm, plain_w, solver_setup(g, True))}
    out = dict(case=case, K=pr.K, reps=reps, traces={}, baselines={})
    for mode, (run, pl, setup) in runs.items():
        out["traces"][mode] = run_summary(run, pl, setup)
    s = pr.settings
    for flavour, solver in which:
        b = CvxpyBaseline(flavour, solver, tol=s.solver_tol, max_iter=s.solver_max_iter)
        entry = dict(flavour=flavour, solver=solver, name=b.name)
        # one-time costs: building + compiling each structure (param) / first-call effects (naive)
        entry["setup_s"] = {mode: b.warm_up(run.iterations[0].snapshot, run.iterations[0].tol)
                            for mode, (run, _, _) in runs.items()}
        for mode, (run, _, _) in runs.items():
            reps_out, cpu = [], []
            for i in range(reps):
                gc.collect()
                c0 = time.process_time()
                reps_out.append(replay(run, b))
                cpu.append(time.process_time() - c0)
                say(f"baselines {case} {mode} {b.name}: replay {i + 1}/{reps}  "
                    f"{sum(r.t_iteration for r in reps_out[-1]):.2f} s for {len(reps_out[-1])} it")
            entry[mode] = replay_summary(reps_out)
            entry[mode]["replay_cpu"] = summarize(cpu)      # CPU time of the baseline calls of one replay
        if free_running:
            fr = free_run(g, b, x0, q0_fixed)
            r = fr.result
            entry["free_running_cold"] = dict(
                wall_s=fr.wall_s, iterations=r.iterations, status=r.status, tof_s=float(r.sigma_s),
                budget_s=FREE_RUNNING_BUDGET_S, solve_calls_s=float(r.timing_s["solve"]),
                vs_ours=same_decisions(r, cold.result))
            say(f"baselines {case} {b.name}: free-running {r.iterations} it, {r.status}, {fr.wall_s:.2f} s")
        out["baselines"][b.name] = entry
    return out
