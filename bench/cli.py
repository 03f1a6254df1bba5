"""``python -m bench``: guidance latency, CVXPY baselines, cold-process costs and runtime probes.

Nothing is asserted about speed: every figure is reported, and the issue-5 targets are printed beside the
measured numbers with met / NOT met.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from bench.stats import Target, fmt_num, fmt_ratio, fmt_time, ratio, render_table
from ground_sim.manifest import jsonable

EMBERSARC_FULL_SOLVE_S = 6.6        # issue 5: EmbersArc free-final-time SCvx, CVXPY + ECOS, K = 50, 15 iterations


@dataclass
class Plan:
    cases: tuple = ("SCVxTime1", "LosslessTime2")
    reps: int = 20
    scaling_Ks: tuple = (10, 20, 30, 50, 80)
    scaling_cases: tuple = ("SCVxTime1", "LosslessTime2")
    scaling_reps: int = 5
    baselines: tuple = (("param", "CLARABEL"), ("param", "ECOS"), ("naive", "CLARABEL"), ("naive", "ECOS"))
    baseline_cases: tuple = ("SCVxTime1", "LosslessTime2")
    baseline_reps: int = 3
    free_running: bool = True
    coldproc: bool = True
    probes: bool = True
    quick: bool = False
    notes: list = field(default_factory=list)

    @classmethod
    def quick_plan(cls) -> "Plan":
        return cls(reps=5, scaling_Ks=(10, 30, 50), scaling_cases=("SCVxTime1",), scaling_reps=3,
                   baselines=(("param", "CLARABEL"),), baseline_cases=("SCVxTime1",), baseline_reps=2,
                   free_running=False, quick=True)


class Progress:
    def __init__(self, stream=sys.stderr, quiet=False):
        self.t0 = time.perf_counter()
        self.stream = stream
        self.quiet = quiet

    def __call__(self, msg: str) -> None:
        if not self.quiet:
            print(f"[bench {time.perf_counter() - self.t0:6.1f} s] {msg}", file=self.stream, flush=True)


# ================================================================================================ running
def run(plan: Plan, progress) -> dict:
    from bench import machine
    report = dict(machine=machine.describe(), git=machine.git_info(), plan=dict(plan.__dict__),
                  started=time.strftime("%Y-%m-%d %H:%M:%S"))
    t_start = time.perf_counter()
    from bench.guidance import bench_case, bench_scaling
    report["guidance"] = [bench_case(c, plan.reps, progress=progress) for c in plan.cases]
    report["scaling"] = [r for c in plan.scaling_cases for r in bench_scaling(c, plan.scaling_Ks, plan.scaling_reps,
                                                                               progress)]
    if plan.baselines:
        from bench.baselines.runner import bench_baselines
        report["baselines"] = [bench_baselines(c, plan.baselines, plan.baseline_reps,
                                               free_running=plan.free_running, progress=progress)
                               for c in plan.baseline_cases]
    else:
        report["baselines"] = []
    if plan.coldproc:
        from bench.coldproc import bench_coldproc
        report["coldproc"] = bench_coldproc(progress=progress)
    if plan.probes:
        from bench.probes import run_probes
        report["probes"] = run_probes(plan.quick, progress)
    report["targets"] = [t.as_dict() for t in targets(report)]
    report["elapsed_s"] = time.perf_counter() - t_start
    return report


# ================================================================================================ targets
def _guid(report, case):
    return next((c for c in report.get("guidance", []) if c["case"] == case), None)


def _scal(report, case, K):
    return next((r for r in report.get("scaling", []) if r["case"] == case and r["K"] == K), None)


def targets(report: dict) -> list[Target]:
    out = []
    for c in report.get("guidance", []):
        tag = f"{c['case']} K={c['K']}"
        out.append(Target(f"cold full solve, median ({tag})", c["cold"]["latency"]["median"], 0.3, "<=", "s"))
        out.append(Target(f"warm re-plan, median ({tag})", c["warm"]["latency"]["median"], 0.060, "<=", "s"))
        out.append(Target(f"overhead (total-solver)/solver, cold ({tag})", c["cold"]["overhead"]["median"], 0.10,
                          "<=", "", "solver = Clarabel's own time, setup re-count removed"))
        out.append(Target(f"overhead (total-solver)/solver, warm ({tag})", c["warm"]["overhead"]["median"], 0.10,
                          "<=", ""))
    for b in report.get("baselines", []):
        e = b["baselines"].get("cvxpy-param+clarabel")
        c = _guid(report, b["case"])
        if e is None or c is None:
            continue
        n_ours = c["cold"]["iterations"]["median"]
        n_tr = e["cold"]["iterations"]
        full = e["cold"]["full_solve"]["median"]
        note = ""
        if n_tr and n_ours and n_tr != n_ours:
            full = full * n_ours / n_tr
            note = f"baseline scaled from {n_tr} replayed to {n_ours:.0f} of our iterations"
        out.append(Target(f"speed-up vs param CVXPY+Clarabel, full cold solve ({b['case']})",
                          ratio(full, c["cold"]["latency"]["median"]), 20.0, ">=", "x", note))
    s50 = _scal(report, "SCVxTime1", 50)
    if s50:
        out.append(Target("speed-up vs EmbersArc peer (6.6 s, K=50, CVXPY+ECOS), SCVxTime1 K=50",
                          ratio(EMBERSARC_FULL_SOLVE_S, s50["summary"]["latency"]["median"]), 1.0, ">=", "x",
                          "reference figure, not a target of issue 5"))
    return out


# ================================================================================================ report
def render(report: dict) -> str:
    out = []
    m = report["machine"]
    g = report["git"]
    v = m["versions"]
    out.append("=" * 100)
    out.append(f"rlv-gnc benchmark  {report['started']}   git {str(g.get('commit'))[:12]}"
               f"{' (dirty: ' + ', '.join(g['modified'][:6]) + ')' if g.get('dirty') else ''}")
    out.append(f"CPU {m['cpu']}, {m['usable_cores']}/{m['logical_cores']} cores usable, load {m['load_average']};"
               f" Python {m['python']}; " + ", ".join(f"{k} {v[k]}" for k in v if v[k]))
    out.append("Timings are wall-clock on a shared machine (noisy); nothing is asserted about speed.")
    out.append("=" * 100)

    rows = []
    for c in report.get("guidance", []):
        for mode in ("cold", "warm"):
            s = c[mode]
            lat = s["latency"]
            its = s["iterations_range"]
            st = ", ".join(f"{k} {n}" for k, n in s["statuses"].items())
            rows.append([f"{c['case']} {mode}", c["K"], s["n"], fmt_time(lat["median"]), fmt_time(lat["p95"]),
                         fmt_time(lat["max"]), f"{s['iterations']['median']:.0f} [{its[0]}-{its[1]}]" if its else "-",
                         fmt_time(s["per_iteration"]["median"]), st])
    out.append(render_table(["guidance latency", "K", "n", "median", "p95", "max", "SCvx it [range]", "per it",
                             "status"], rows,
                            "\n1. Guidance latency (in-process, after JIT warm-up; warm = re-plan from the plan "
                            "shifted by 10 s, attitude fixed)"))
    rows = []
    for c in report.get("guidance", []):
        rows.append([f"{c['case']} first call, fresh instance", fmt_time(c["first_call_fresh_instance_s"])])
    if rows:
        out.append(render_table(["one-time", "time"], rows, "   (layout build + Clarabel setup + first solve in a "
                                                             "new SCvxGuidance, numba already compiled)"))

    rows = []
    for c in report.get("guidance", []):
        for mode in ("cold", "warm"):
            s = c[mode]
            tot = s["latency"]["median"]
            rows.append([f"{c['case']} {mode}", fmt_time(tot), fmt_time(s["discretize"]["median"]),
                         fmt_time(s["assemble"]["median"]), fmt_time(s["solve"]["median"]),
                         fmt_time(s["clarabel"]["median"]), fmt_time(s["clarabel_reported"]["median"]),
                         fmt_time(s["solve_interface"]["median"]), fmt_time(s["other"]["median"]),
                         fmt_num(s["overhead"]["median"], ".3f"), fmt_num(s["overhead_reported"]["median"], ".3f")])
    out.append(render_table(["phase split (medians)", "total", "discretise", "assemble", "solve call", "Clarabel",
                             "Clar. raw", "interface", "other", "overhead", "ovh raw"], rows,
                            "\n2. Per-phase split of a full solve.  Clarabel = its own solve time minus its re-counted setup, bounded by the "
                            "call (raw = reported, which\n   re-counts the one-time setup on every re-use); "
                            "interface = solve call - Clarabel; overhead = (total - Clarabel) / Clarabel"))

    rows = []
    for r in report.get("scaling", []):
        s = r["summary"]
        rows.append([f"{r['case']} K={r['K']}", f"{r['n_variables']}/{r['n_rows']}/{r['n_soc']}", s["n"],
                     fmt_time(s["latency"]["median"]), fmt_time(s["latency"]["p95"]),
                     f"{s['iterations']['median']:.0f}", fmt_time(s["per_iteration"]["median"]),
                     fmt_time(s["clarabel_per_iteration"]["median"]), fmt_num(s["overhead"]["median"], ".3f"),
                     ", ".join(f"{k} {n}" for k, n in s["statuses"].items())])
    if rows:
        out.append(render_table(["scaling (cold)", "vars/rows/SOC", "n", "median", "p95", "SCvx it", "per it",
                                 "Clarabel/it", "overhead", "status"], rows, "\n3. Scaling in K (cold solves)"))

    for b in report.get("baselines", []):
        c = _guid(report, b["case"])
        for mode in ("cold", "warm"):
            tr = b["traces"][mode]
            vp = tr["vs_plain_solve"]
            ours_full = c[mode]["latency"]["median"] if c else math.nan
            ours_it = c[mode]["per_iteration"]["median"] if c else math.nan
            rows = [["ours (gnc SCvxGuidance)", f"{c[mode]['iterations']['median']:.0f}" if c else "-",
                     fmt_time(ours_it), fmt_time(c[mode]["clarabel_per_iteration"]["median"]) if c else "-", "-",
                     fmt_time(ours_full), "1.00x", "1.00x", "-", "-", "-"]]
            for name, e in b["baselines"].items():
                r = e[mode]
                st = ", ".join(f"{k} {n}" for k, n in r["statuses"].items())
                rows.append([name, r["iterations"], fmt_time(r["per_iteration"]["median"]),
                             fmt_time(r["solver"]["median"]), fmt_time(r["cvxpy_overhead"]["median"]),
                             fmt_time(r["full_solve"]["median"]),
                             fmt_ratio(ratio(r["per_iteration"]["median"], ours_it)),
                             fmt_ratio(ratio(r["full_solve"]["median"], ours_full)),
                             fmt_time(e["setup_s"][mode]), fmt_num(r["cost_rel_diff_max"], ".1e"), st])
            title = (f"\n4. CVXPY baselines, {b['case']} K={b['K']} {mode}: replay of our {tr['iterations']} "
                     f"iterations ({tr['status']}; captured with g.on_subproblem, "
                     f"{'same' if vp['identical'] else 'PATH DIFFERS from the'} path as the plain g.solve)")
            out.append(render_table(["sub-solver", "it", "per it", "solver/it", "CVXPY ovh/it", "full solve",
                                     "x ours/it", "x ours/full", "one-time", "max cost diff", "statuses"], rows, title))
            if mode == "cold":
                fr = [(n, e["free_running_cold"]) for n, e in b["baselines"].items() if "free_running_cold" in e]
                if fr:
                    out.append(render_table(
                        ["free-running (gnc loop, baseline backend)", "it", "status", "ToF", "wall", "path vs ours"],
                        [[n, f["iterations"], f["status"], f"{f['tof_s']:.2f} s", fmt_time(f["wall_s"]),
                          ("same" if f["vs_ours"]["identical"] else
                           f"differs ({f['vs_ours']['accept_mismatch']} accept diff)")
                          + f", dToF {fmt_num(f['vs_ours']['tof_diff_s'], '.1e')} s"] for n, f in fr]
                        + ([["ours", f"{c['cold']['iterations']['median']:.0f}", "",
                             f"{c['cold']['sigma_s']['median']:.2f} s", fmt_time(c["cold"]["latency"]["median"]), ""]]
                           if c else [])))
    if report.get("baselines"):
        out.append("\n".join((
            "   per it = our loop's discretise + assemble of that iteration + snapshot copy + CVXPY call (what gnc's "
            "loop spends with this",
            "   backend); solver/it = the solver's own time (Clarabel's setup re-count removed when CVXPY re-uses "
            "its solver);",
            "   x ours = baseline / ours (>1: ours faster); one-time = build + compile + first solve of the structure; "
            "max cost diff =",
            "   max relative optimal-cost difference to our loop's Clarabel where both solved accurately (baseline "
            "'optimal', ours 'Solved'),",
            "   each at our loop's tolerance (1e-4 coarse / 1e-6 fine)")))

    cpd = report.get("coldproc")
    if cpd:
        rows = []
        for key, label in (("empty_cache", "empty numba cache"), ("warm_cache", "warm numba cache"),
                           ("repo_cache", "repository cache")):
            d = cpd.get(key, {})
            if "error" in d:
                rows.append([label, "error: " + d["error"].splitlines()[-1][:60]])
                continue
            rows.append([label, fmt_time(d["import_deps"]), fmt_time(d["import_gnc"]), fmt_time(d["first_snapshot"]),
                         fmt_time(d["second_snapshot"]), fmt_time(d["jit_s"]), fmt_time(d["first_solve"]),
                         fmt_time(d["second_solve"]), fmt_time(d["first_call_overhead_s"])])
        out.append(render_table(["cold process (" + cpd["case"] + ")", "import deps", "import gnc", "1st snapshot",
                                 "2nd snapshot", "JIT/cache", "1st solve", "2nd solve", "1st-call total"], rows,
                                "\n5. Cold-process costs (fresh subprocess each; JIT = 1st - 2nd snapshot; "
                                "1st-call total adds 1st - 2nd solve)"))

    pr = report.get("probes")
    if pr:
        rows = []
        for k, d in pr.items():
            if not d.get("available"):
                rows.append([d["title"], "-", d["reason"]])
            elif k == "plant":
                rows.append([d["title"], f"{d['value']:.0f} {d['unit']}",
                             f"per-tick stepping {d['per_tick_step']['median']:.0f} sim s/wall s "
                             f"({fmt_time(d['per_tick_wall_s']['median'])}/tick of {d['tick_s'] * 1e3:.0f} ms, "
                             f"{d['tick_s'] / d['fine_dt_s']:.0f} RK4 steps); first call {fmt_time(d['first_call_s'])}"
                             + (f"; ended early: {d['ended_early']}" if d.get("ended_early") else "")])
            elif k == "control_tick":
                rows.append([d["title"], f"{fmt_time(d['value'])} mean",
                             f"max {fmt_time(d['max_s'])} over {d['runs']} ticks at {d['base_rate_hz']:.0f} Hz, budget "
                             f"{fmt_time(d['budget_s'])}, {d['overruns']} overruns; foreground cycle max "
                             f"{fmt_time(d['max_cycle_s'])}"])
            elif k == "closed_loop":
                rows.append([d["title"], f"{d['value']:.1f} {d['unit']}",
                             f"{d['case']}: {d['sim_s']:.1f} s flown in {d['wall_s']:.1f} s wall ({d['ended_by']}); "
                             f"{d['guidance_runs']} re-plans took {d['guidance_wall_s']:.1f} s; without them "
                             f"{d['without_guidance']:.0f} sim s/wall s"])
            else:
                rows.append([d["title"], f"{fmt_num(d['value'])} {d['unit']}", ""])
        out.append(render_table(["runtime probe", "value", "details"], rows, "\n6. Control tick, closed loop, plant"))

    out.append(render_table(["target (issue 5)", "target", "measured", "verdict", "note"],
                            [Target(**{k: t[k] for k in ("name", "measured", "limit", "op", "unit", "note")}).row()
                             for t in report.get("targets", [])], "\n7. Targets"))
    out.append(f"\nbenchmark wall time {report.get('elapsed_s', float('nan')):.0f} s")
    return "\n".join(out)


_jsonable = jsonable     # the one JSON helper of every command (ground_sim/manifest.py)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="reduced set (5 reps, K in {10, 30, 50}, one baseline)")
    ap.add_argument("--json", metavar="PATH", help="write every figure + machine description as JSON")
    ap.add_argument("--out", metavar="DIR", help="write PNG plots into DIR")
    ap.add_argument("--reps", type=int, help="repetitions of each latency measurement (default 20, quick 5)")
    ap.add_argument("--cases", nargs="+", help="cases for the latency part (default SCVxTime1 LosslessTime2)")
    ap.add_argument("--no-baselines", action="store_true", help="skip the CVXPY baselines")
    ap.add_argument("--no-coldproc", action="store_true", help="skip the cold-process subprocesses")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    args = ap.parse_args(argv)
    plan = Plan.quick_plan() if args.quick else Plan()
    if args.reps:
        plan.reps = args.reps
    if args.cases:
        plan.cases = tuple(args.cases)
        plan.baseline_cases = tuple(c for c in plan.baseline_cases if c in plan.cases) or plan.cases[:1]
    if args.no_baselines:
        plan.baselines = ()
    if args.no_coldproc:
        plan.coldproc = False
    progress = Progress(quiet=args.quiet)
    report = run(plan, progress)
    if args.out:
        from bench.plots import write_all
        report["plots"] = write_all(report, args.out)
        progress(f"plots: {', '.join(report['plots'])}")
    print(render(report))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(_jsonable(report), indent=1))
        progress(f"JSON written to {args.json}")
    return 0
