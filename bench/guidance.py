"""Guidance latency: cold solves, warm re-plans, per-phase split, scaling in K (our SCvx, in-process)."""
from __future__ import annotations

import gc
import re
import time

import numpy as np

from bench.stats import overhead_ratio, summarize
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.reference import resample_plan, warm_start
from gnc.guidance.scvx import SCvxGuidance

REPLAN_ELAPSED_S = 10.0     # the paper's guidance period: re-plan after 10 s of flown trajectory
PHASES = ("discretize", "assemble", "solve_interface", "clarabel", "other")


def plan_state(res, t_s: float) -> np.ndarray:
    """State of a plan at ``t_s`` (linear interpolation on its nodes, unit quaternion)."""
    X, _ = resample_plan(res.t_s, res.X, res.U, np.array([float(t_s)]))
    return X[0]


def replan_inputs(res, K: int, elapsed_s: float = REPLAN_ELAPSED_S):
    """Current state = the plan's state at ``elapsed_s``; reference = the plan shifted by ``elapsed_s``."""
    x_now = plan_state(res, elapsed_s)
    return x_now, warm_start(res.t_s, res.X, res.U, elapsed_s, x_now, K)


TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "\u00b5s": 1e-6, "ns": 1e-9}


def capture_stdout_fd(fn) -> str:
    """Run ``fn`` with file descriptor 1 redirected to a temporary file; return what was written."""
    import os
    import sys
    import tempfile
    sys.stdout.flush()
    with tempfile.TemporaryFile() as tmp:
        saved = os.dup(1)
        try:
            os.dup2(tmp.fileno(), 1)
            fn()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
        tmp.seek(0)
        return tmp.read().decode("utf-8", "replace")


def clarabel_setup_s(solver) -> float:
    """The one-time setup time a Clarabel 0.11 solver object reports in its timers (NaN if unreadable).

    Clarabel's ``solution.solve_time`` is the sum of its timers, and the ``setup`` timer (KKT init,
    equilibration) is kept from the construction: a re-used solver reports setup + solve on every call.
    """
    if solver is None or not hasattr(solver, "print_timers"):
        return float("nan")
    try:
        text = capture_stdout_fd(solver.print_timers)   # the Rust side writes to fd 1 directly
    except Exception:   # API not there: leave the raw figure alone
        return float("nan")
    m = re.search(r"^setup\s*:\s*([0-9.eE+-]+)\s*([a-z\u00b5]+)", text, flags=re.M)
    if not m or m.group(2) not in TIME_UNITS:
        return float("nan")
    return float(m.group(1)) * TIME_UNITS[m.group(2)]


def record(res, wall: float, setup_s: float = 0.0) -> dict:
    """Figures of one ``g.solve`` call.

    ``clarabel`` is Clarabel's own reported solve time with the re-counted one-time setup ``setup_s`` removed
    (see :func:`clarabel_setup_s`) and bounded per iteration by the wall time of the solve call;
    ``clarabel_reported`` is the raw sum.  ``solve_interface`` = solve call wall - ``clarabel`` (update,
    settings, FFI), ``other`` = total - discretise - assemble - solve call.
    """
    t = res.timing_s
    h = res.history
    setup_s = 0.0 if not np.isfinite(setup_s) else setup_s
    rep = float(sum(x.t_clarabel_s for x in h))
    clar = float(sum(min(max(x.t_clarabel_s - setup_s, 0.0), x.t_solve_s) for x in h))
    total = float(t["total"])
    other = total - t["discretize"] - t["assemble"] - t["solve"]
    return dict(wall=wall, total=total, discretize=float(t["discretize"]), assemble=float(t["assemble"]),
                solve=float(t["solve"]), clarabel=clar, clarabel_reported=rep,
                solve_interface=float(t["solve"]) - clar, other=other,
                overhead=overhead_ratio(total, clar), overhead_reported=overhead_ratio(total, rep),
                iterations=int(res.iterations), status=res.status, sigma_s=float(res.sigma_s),
                final_mass_kg=float(res.final_mass_kg), solver_iterations=int(sum(x.solver_iterations for x in h)),
                accepted=int(sum(bool(x.accepted) for x in h)))


def timed_solve(g, x0, q0_fixed, reference=None, setup_s: float = 0.0) -> tuple:
    """One ``g.solve``: its figures (:func:`record`) plus ``cpu``, the process CPU time of the call -- on a
    shared machine the wall clock also counts the time other processes held the core; CPU time does not."""
    gc.collect()
    c0 = time.process_time()
    t0 = time.perf_counter()
    res = g.solve(x0, q0_fixed, reference=reference)
    wall = time.perf_counter() - t0
    rec = record(res, wall, setup_s)
    rec["cpu"] = time.process_time() - c0
    return res, rec


def solver_setup(g, q0_fixed: bool) -> float:
    """Setup time reported by the Clarabel solver of this structure (after a warm-up solve)."""
    inst = g.instance(q0_fixed)
    return clarabel_setup_s(getattr(inst, "solver", None))


def summary_of(samples: list[dict]) -> dict:
    """Distributions of the per-solve figures (latency = ``total``), statuses and iteration counts."""
    out = {"n": len(samples), "latency": summarize([s["total"] for s in samples])}
    for k in ("discretize", "assemble", "solve", "clarabel", "clarabel_reported", "solve_interface", "other",
              "overhead", "overhead_reported", "iterations", "solver_iterations", "sigma_s", "final_mass_kg", "cpu"):
        out[k] = summarize([s[k] for s in samples])
    st = {}
    for s in samples:
        st[s["status"]] = st.get(s["status"], 0) + 1
    out["statuses"] = st
    its = [s["iterations"] for s in samples if s["iterations"]]
    out["per_iteration"] = summarize([s["total"] / s["iterations"] for s in samples if s["iterations"]])
    out["clarabel_per_iteration"] = summarize([s["clarabel"] / s["iterations"] for s in samples if s["iterations"]])
    out["iterations_range"] = [min(its), max(its)] if its else None
    return out


def make_problem(case: str, K: int | None = None) -> GuidanceProblem:
    return GuidanceProblem.from_files(case, nodes=K)


def bench_case(case: str, reps: int, K: int | None = None, progress=None) -> dict:
    """Cold solves and warm re-plans of one case, after a warm-up of both structures."""
    say = progress or (lambda *_: None)
    pr = make_problem(case, K)
    x0, q0_fixed = pr.initial_state()
    # one cold solve in a fresh instance: layout build + Clarabel setup + first call, JIT already warm
    g = SCvxGuidance(pr)
    say(f"{case} K={pr.K}: warm-up")
    t0 = time.perf_counter()
    res0 = g.solve(x0, q0_fixed)
    first_call = time.perf_counter() - t0
    x_now, ref = replan_inputs(res0, pr.K)
    g.solve(x_now, True, reference=ref)                    # warm-up of the q0-fixed structure
    g.solve(x0, q0_fixed)
    setup_c, setup_w = solver_setup(g, q0_fixed), solver_setup(g, True)
    cold, warm = [], []
    for i in range(reps):
        cold.append(timed_solve(g, x0, q0_fixed, setup_s=setup_c)[1])
        say(f"{case} K={pr.K}: cold {i + 1}/{reps}  {cold[-1]['total'] * 1e3:.0f} ms, {cold[-1]['iterations']} it")
    for i in range(reps):
        warm.append(timed_solve(g, x_now, True, ref, setup_s=setup_w)[1])
        say(f"{case} K={pr.K}: warm {i + 1}/{reps}  {warm[-1]['total'] * 1e3:.0f} ms, {warm[-1]['iterations']} it")
    return dict(case=case, K=pr.K, reps=reps, first_call_fresh_instance_s=first_call,
                clarabel_setup_s=dict(cold=setup_c, warm=setup_w),
                cold=summary_of(cold), warm=summary_of(warm), cold_samples=cold, warm_samples=warm,
                reference_plan=dict(status=res0.status, tof_s=float(res0.sigma_s), final_mass_kg=res0.final_mass_kg,
                                    iterations=res0.iterations),
                replan=dict(elapsed_s=REPLAN_ELAPSED_S, x_now=x_now.tolist(), tof_ref_s=float(ref[2])))


def bench_scaling(case: str, Ks, reps: int, progress=None) -> list[dict]:
    """Cold solves of ``case`` for each K (own warm-up per K)."""
    say = progress or (lambda *_: None)
    out = []
    for K in Ks:
        pr = make_problem(case, K)
        x0, q0_fixed = pr.initial_state()
        g = SCvxGuidance(pr)
        g.solve(x0, q0_fixed)
        setup = solver_setup(g, q0_fixed)
        samples = []
        for i in range(reps):
            samples.append(timed_solve(g, x0, q0_fixed, setup_s=setup)[1])
            say(f"scaling {case} K={K}: {i + 1}/{reps}  {samples[-1]['total'] * 1e3:.0f} ms")
        L = g.instance(q0_fixed).layout
        out.append(dict(case=case, K=K, reps=reps, n_variables=int(L.n), n_rows=int(L.m), clarabel_setup_s=setup,
                        n_soc=int(sum(1 for kind, _ in L.cones if kind == 2)), summary=summary_of(samples),
                        samples=samples))
    return out
