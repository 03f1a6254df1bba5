"""Solver settings and tolerances judged on gnc's whole SCvx loop: CPU time, SCvx and interior-point iterations,
and where the loop ends (status, time of flight, final mass) against the loop with gnc's own settings.

A single subproblem (``bench.subproblem.settings_study``) says what a setting does to one solve; this says
whether the loop still converges to the same plan with it, which is what matters.  Variants are applied to
the Clarabel settings of the loop's instances (``SCvxGuidance.instance(q0).settings``) or, for the tolerance
schedule, to the guidance settings of the problem.
"""
from __future__ import annotations

import dataclasses
import gc
import time

import numpy as np

from bench.guidance import make_problem, replan_inputs
from bench.stats import summarize

LOOP_VARIANTS = (
    ("gnc settings", {}, {}),
    ("IR stop 1e-10 / 1e-11", dict(iterative_refinement_enable=True, iterative_refinement_reltol=1e-10,
                                   iterative_refinement_abstol=1e-11), {}),
    ("iterative refinement off", dict(iterative_refinement_enable=False), {}),
    ("IR at most 2 steps", dict(iterative_refinement_enable=True, iterative_refinement_max_iter=2), {}),
    ("IR at most 1 step, reltol 1e-10", dict(iterative_refinement_enable=True, iterative_refinement_max_iter=1,
                                             iterative_refinement_reltol=1e-10), {}),
    ("static regularisation off", dict(static_regularization_enable=False), {}),
    ("equilibration off", dict(equilibrate_enable=False), {}),
    ("tight everywhere (coarse tol = fine tol)", {}, "tight"),
    ("coarse tol 1e-3", {}, dict(solver_tol_coarse=1e-3)),
    ("IR at most 1 step, reltol 1e-10, abstol 1e-10",
     dict(iterative_refinement_enable=True, iterative_refinement_max_iter=1, iterative_refinement_reltol=1e-10,
          iterative_refinement_abstol=1e-10), {}),
    ("IR reltol 1e-9 / abstol 1e-10", dict(iterative_refinement_enable=True, iterative_refinement_reltol=1e-9,
                                           iterative_refinement_abstol=1e-10), {}),
    ("static regularisation 1e-10", dict(static_regularization_constant=1e-10), {}),
    ("static regularisation 1e-11", dict(static_regularization_constant=1e-11), {}),
    ("direct_solve_method faer, 1 thread", dict(direct_solve_method="faer", max_threads=1), {}),
)
QUICK_VARIANTS = ("gnc settings", "IR stop 1e-10 / 1e-11", "iterative refinement off",
                  "IR at most 2 steps", "tight everywhere (coarse tol = fine tol)", "coarse tol 1e-3")


def _guidance(case: str, K, clarabel_kw: dict, settings_kw):
    from gnc.guidance.scvx import SCvxGuidance
    pr = make_problem(case, K)
    if settings_kw == "tight":
        settings_kw = dict(solver_tol_coarse=pr.settings.solver_tol)
    if settings_kw:
        pr.settings = dataclasses.replace(pr.settings, **settings_kw)
    g = SCvxGuidance(pr)
    for q0 in (False, True):
        apply_settings(g.instance(q0), clarabel_kw)
    return pr, g


IR_FIELDS = ("iterative_refinement_enable", "iterative_refinement_reltol", "iterative_refinement_abstol")


def apply_settings(inst, clarabel_kw: dict) -> None:
    """Clarabel settings ``clarabel_kw`` on one :class:`gnc.guidance.backend.SolverInstance`, set up again.
    The refinement fields also go into ``inst.refinement`` (the loop sets them at every solve from its
    tolerance, which would silently undo a plain setting of them)."""
    for k, v in clarabel_kw.items():
        setattr(inst.settings, k, v)
    inst.refinement = {k: v for k, v in clarabel_kw.items() if k in IR_FIELDS}
    inst.solver = None                       # set up again with the changed settings


def _one(g, x0, q0, ref=None) -> dict:
    gc.collect()
    c0 = time.process_time()
    r = g.solve(x0, q0, reference=ref)
    cpu = time.process_time() - c0
    h = r.history
    ip = sum(x.solver_iterations for x in h)
    clar_share = sum(x.t_solve_s for x in h) / max(r.timing_s["total"], 1e-12)
    return dict(wall=cpu, iterations=r.iterations, ip_iterations=ip, status=r.status, sigma_s=float(r.sigma_s),
                final_mass_kg=float(r.final_mass_kg), solve_s=float(sum(x.t_solve_s for x in h)),
                per_ip_iteration_s=cpu * clar_share / max(ip, 1),
                solver_statuses=sorted({x.solver_status for x in h}))


def loop_settings_study(case: str = "SCVxTime1", K=None, reps: int = 3, names=None, progress=None) -> dict:
    """Cold solve and warm re-plan of ``case`` under each variant (round-robin over ``reps``, so a load change
    hits every variant alike); medians, and the plan's distance from gnc's own settings'."""
    say = progress or (lambda *_: None)
    variants = [v for v in LOOP_VARIANTS if names is None or v[0] in names]
    built = []
    for name, ckw, skw in variants:
        pr, g = _guidance(case, K, ckw, skw)
        x0, q0 = pr.initial_state()
        res0 = g.solve(x0, q0)                  # warm-up, and the reference plan of the re-plan
        x_now, ref = replan_inputs(res0, pr.K)
        g.solve(x_now, True, reference=ref)
        built.append((name, ckw, skw, g, x0, q0, x_now, ref))
    samples = {name: dict(cold=[], warm=[]) for name, *_ in built}
    for i in range(reps):
        for name, _, _, g, x0, q0, x_now, ref in built:
            samples[name]["cold"].append(_one(g, x0, q0))
            samples[name]["warm"].append(_one(g, x_now, True, ref))
        say(f"loop settings study {case}: round {i + 1}/{reps}")
    out = []
    base = samples[built[0][0]]
    for name, ckw, skw, *_ in built:
        row = dict(name=name, clarabel=ckw, guidance=skw)
        for mode in ("cold", "warm"):
            s = samples[name][mode]
            b = base[mode][0]
            row[mode] = dict(wall=summarize([x["wall"] for x in s]), iterations=s[0]["iterations"],
                             ip_iterations=s[0]["ip_iterations"], status=s[0]["status"],
                             per_ip_iteration=summarize([x["per_ip_iteration_s"] for x in s]),
                             solver_statuses=s[0]["solver_statuses"],
                             d_tof_s=s[0]["sigma_s"] - b["sigma_s"],
                             d_final_mass_kg=s[0]["final_mass_kg"] - b["final_mass_kg"])
        out.append(row)
    return dict(case=case, K=built[0][3].problem.K, reps=reps, variants=out)


def speedup(study: dict, name: str, mode: str = "cold") -> float:
    """Median wall of gnc's settings over the variant's (same run, round-robin: a trustworthy ratio)."""
    rows = {r["name"]: r for r in study["variants"]}
    if name not in rows:
        return float("nan")
    return rows["gnc settings"][mode]["wall"]["median"] / rows[name][mode]["wall"]["median"]


def render_rows(study: dict) -> list[list]:
    from bench.stats import fmt_num, fmt_time
    rows = []
    for r in study["variants"]:
        for mode in ("cold", "warm"):
            m = r[mode]
            rows.append([f"{r['name']} [{mode}]", fmt_time(m["wall"]["median"]),
                         f"{fmt_num(speedup(study, r['name'], mode), '.2f')}x", m["iterations"], m["ip_iterations"],
                         fmt_time(m["per_ip_iteration"]["median"]), m["status"], fmt_num(m["d_tof_s"], ".1e"),
                         fmt_num(m["d_final_mass_kg"], ".1e"), ",".join(m["solver_statuses"])])
    return rows


RENDER_HEADERS = ["loop variant", "CPU median", "speed-up", "SCvx it", "IP it", "per IP it", "status", "dToF [s]",
                  "dm_f [kg]", "Clarabel statuses"]


def quick_names():
    return QUICK_VARIANTS


def _nan_safe(x):
    return float(x) if np.isfinite(x) else float("nan")
