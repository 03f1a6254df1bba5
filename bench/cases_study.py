"""Clarabel settings judged over the 16 cases of Table 1, against the loop's own rounding-level noise.

``python -m bench.cases_study [--variants NAME ...] [--json PATH]``: for every case and variant, a fresh
:class:`~gnc.guidance.scvx.SCvxGuidance` solves cold (as ``rlv cases`` does) and re-plans warm from its plan
(:func:`bench.guidance.replan_inputs`); CPU time, SCvx and interior-point iterations, how many subproblems
Clarabel did not report ``Solved``, and where the plan lands (ToF, final mass).

The first variant, ``noise``, is gnc's settings solved a *second* time on the same instance: the Clarabel
object is then ``update``-d instead of set up, which changes the subproblem data at the rounding level only
(same settings, same problem).  Measured on 85a50a7: SCVxTime2 ends after 23 SCvx iterations at m_f 8199.0 kg
on a fresh instance and after 27 at 8211.8 kg on a re-used one -- the set-2 paper loop amplifies 1e-16 into
0.15 % of final mass.  A settings variant whose plans move no more than ``noise``'s has not been shown to
change anything; one that changes the plan by more than that on some cases and speeds up others is a
reshuffle of the same chaotic paths, not a gain.
"""
from __future__ import annotations

import argparse
import gc
import json
import sys
import time
from collections import Counter

import numpy as np

VARIANTS = (
    ("gnc settings", {}),
    ("noise: gnc settings, Clarabel object re-used", "reuse"),
    ("iterative refinement off", dict(iterative_refinement_enable=False)),
    ("IR on, stop 1e-10 / 1e-11", dict(iterative_refinement_enable=True, iterative_refinement_reltol=1e-10,
                                       iterative_refinement_abstol=1e-11)),
    ("static regularisation 1e-10", dict(static_regularization_constant=1e-10)),
    ("faer, 1 thread", dict(direct_solve_method="faer", max_threads=1)),
    ("Clarabel max_iter 50", dict(max_iter=50)),
)
QUICK = ("gnc settings", "noise: gnc settings, Clarabel object re-used",
         "iterative refinement off")


def _guidance(case: str, kw):
    from bench.guidance import make_problem
    from bench.solver_study import apply_settings
    from gnc.guidance.scvx import SCvxGuidance
    pr = make_problem(case)
    g = SCvxGuidance(pr)
    if isinstance(kw, dict) and kw:
        for q0 in (False, True):
            apply_settings(g.instance(q0), kw)
    return pr, g


def _figures(r, cpu: float) -> dict:
    h = r.history
    st = Counter(x.solver_status for x in h)
    return dict(status=r.status, iterations=r.iterations, ip_iterations=int(sum(x.solver_iterations for x in h)),
                not_solved=int(sum(v for k, v in st.items() if k != "Solved")), cpu_s=cpu,
                tof_s=float(r.sigma_s), final_mass_kg=float(r.final_mass_kg))


def _timed(fn):
    gc.collect()
    c0 = time.process_time()
    r = fn()
    return r, time.process_time() - c0


def one_case(case: str, kw) -> dict:
    """Cold solve and warm re-plan of ``case`` on a fresh instance with the settings ``kw`` (``"reuse"``: gnc's
    settings, the same solves a second time on the same instance)."""
    from bench.guidance import replan_inputs
    pr, g = _guidance(case, kw)
    x0, q0 = pr.initial_state()
    if kw == "reuse":
        first = g.solve(x0, q0)
        x_now, ref = replan_inputs(first, pr.K)
        g.solve(x_now, True, reference=ref)
    cold, c_cpu = _timed(lambda: g.solve(x0, q0))
    out = dict(case=case, cold=_figures(cold, c_cpu))
    if cold.X.size:
        x_now, ref = replan_inputs(cold, pr.K)
        warm, w_cpu = _timed(lambda: g.solve(x_now, True, reference=ref))
        out["warm"] = _figures(warm, w_cpu)
    return out


def cases_study(cases=None, names=None, progress=None) -> dict:
    """Every variant (``names``, default all) on every case (default the 16 of Table 1), case by case so that
    a load change hits the variants of one case alike."""
    from gnc.guidance.cases import CASES
    say = progress or (lambda *_: None)
    cases = list(cases or CASES)
    variants = [v for v in VARIANTS if names is None or v[0] in names]
    rows = {name: [] for name, _ in variants}
    for i, case in enumerate(cases):
        for name, kw in variants:
            rows[name].append(one_case(case, kw))
        say(f"cases study: {case} ({i + 1}/{len(cases)})")
    base = {r["case"]: r for r in rows[variants[0][0]]}
    summary = [dict(name=name, **summarize_variant(rows[name], base)) for name, _ in variants]
    return dict(cases=cases, variants=summary, rows=rows)


def summarize_variant(rows: list, base: dict) -> dict:
    """Totals over the cases and the largest plan change against gnc's settings (cold and warm)."""
    out = {}
    for mode in ("cold", "warm"):
        got = [(r[mode], base[r["case"]].get(mode)) for r in rows if mode in r and base[r["case"]].get(mode)]
        dm = [abs(a["final_mass_kg"] - b["final_mass_kg"]) for a, b in got]
        out[mode] = dict(cpu_s=float(sum(a["cpu_s"] for a, _ in got)),
                         ip_iterations=int(sum(a["ip_iterations"] for a, _ in got)),
                         scvx_iterations=int(sum(a["iterations"] for a, _ in got)),
                         not_solved=int(sum(a["not_solved"] for a, _ in got)),
                         converged=int(sum(a["status"] == "converged" for a, _ in got)),
                         moved=int(sum(d > 1e-3 for d in dm)), max_dm_kg=float(max(dm, default=0.0)),
                         cpu_per_ip_s=float(sum(a["cpu_s"] for a, _ in got) / max(1, sum(a["ip_iterations"]
                                                                                           for a, _ in got))))
    return out


def render(study: dict) -> str:
    from bench.stats import fmt_time, render_table
    rows = []
    for v in study["variants"]:
        for mode in ("cold", "warm"):
            m = v[mode]
            rows.append([f"{v['name']} [{mode}]", fmt_time(m["cpu_s"]), m["scvx_iterations"], m["ip_iterations"],
                         fmt_time(m["cpu_per_ip_s"]), m["not_solved"], f"{m['converged']}/{len(study['cases'])}",
                         m["moved"], f"{m['max_dm_kg']:.2f}"])
    return render_table(["variant (sums over the cases)", "CPU", "SCvx it", "IP it", "CPU/IP it", "not Solved",
                         "converged", "plans moved", "max |dm_f| kg"], rows,
                        f"\n11c. Clarabel settings over the {len(study['cases'])} cases of Table 1 (fresh instance "
                        "per case and variant; 'noise' = the same settings on a re-used Clarabel object: a plan "
                        "change no larger than its is rounding)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.cases_study", description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="*", default=None, help="variant names (default: all)")
    ap.add_argument("--cases", nargs="*", default=None, help="Table 1 case names (default: the 16)")
    ap.add_argument("--quick", action="store_true", help="gnc settings, the noise reference and IR off only")
    ap.add_argument("--json", default=None, help="write every figure to this file")
    a = ap.parse_args(argv)
    names = QUICK if a.quick else a.variants
    st = cases_study(a.cases, names, progress=lambda m: print(m, file=sys.stderr, flush=True))
    print(render(st))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(st, f, indent=1, default=lambda x: float(x) if isinstance(x, np.floating) else str(x))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
