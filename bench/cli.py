"""``python -m bench``: guidance latency and its phase split, one subproblem under the microscope (KKT size,
Clarabel per interior-point iteration against one LDL factorisation, settings, reformulations), the settings
and tolerances on the whole loop, CVXPY baselines, closed-loop and Monte Carlo throughput, cold-process costs.

Nothing is asserted about speed: every figure is reported, and the issue-14 targets (ratios of the figures
of commit 8c20c71, :mod:`bench.calibrate`) are printed beside the measured numbers with met / NOT met.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bench.render14 import render_issue14
from bench.stats import Target, fmt_num, fmt_ratio, fmt_time, ratio, render_table
from ground_sim.manifest import jsonable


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
    subproblem: bool = True
    embersarc: bool = True
    loop_study_cases: tuple = ("SCVxTime1", "LosslessTime2")
    loop_study_reps: int = 3
    cases_study: bool = True         # bench/cases_study.py: settings over the 16 cases (full mode)
    quick: bool = False
    notes: list = field(default_factory=list)

    @classmethod
    def quick_plan(cls) -> "Plan":
        return cls(reps=3, scaling_Ks=(10, 50), scaling_cases=("SCVxTime1",), scaling_reps=2,
                   baselines=(("param", "CLARABEL"),), baseline_cases=("SCVxTime1",), baseline_reps=2,
                   free_running=False, coldproc=False, loop_study_cases=("SCVxTime1",), loop_study_reps=2,
                   cases_study=False, quick=True)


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
    from bench.calibrate import BASELINE, calibration
    report = dict(machine=machine.describe(), git=machine.git_info(), plan=dict(plan.__dict__),
                  started=time.strftime("%Y-%m-%d %H:%M:%S"), baseline=dict(BASELINE))
    t_start = time.perf_counter()
    cal = [calibration()]
    from bench.guidance import bench_case, bench_scaling
    report["guidance"] = [bench_case(c, plan.reps, progress=progress) for c in plan.cases]
    cal.append(calibration())
    report["scaling"] = [r for c in plan.scaling_cases for r in bench_scaling(c, plan.scaling_Ks, plan.scaling_reps,
                                                                               progress)]
    if plan.baselines:
        from bench.baselines.runner import bench_baselines
        report["baselines"] = [bench_baselines(c, plan.baselines, plan.baseline_reps,
                                               free_running=plan.free_running, progress=progress)
                               for c in plan.baseline_cases]
    else:
        report["baselines"] = []
    if plan.embersarc:
        from bench.baselines.embersarc import bench_embersarc
        report["embersarc"] = bench_embersarc(plan.quick, progress=progress)
    if plan.subproblem:
        from bench.subproblem import study
        report["subproblem"] = study("SCVxTime1", quick=plan.quick, progress=progress)
    if plan.loop_study_cases:
        from bench.solver_study import QUICK_VARIANTS, loop_settings_study
        report["loop_study"] = [loop_settings_study(c, reps=plan.loop_study_reps, progress=progress,
                                                    names=QUICK_VARIANTS if plan.quick else None)
                                for c in plan.loop_study_cases]
    if plan.cases_study:
        from bench.cases_study import cases_study
        report["cases_study"] = cases_study(progress=progress)
    if plan.coldproc:
        from bench.coldproc import bench_coldproc
        report["coldproc"] = bench_coldproc(progress=progress)
    if plan.probes:
        from bench.probes import run_probes
        report["probes"] = run_probes(plan.quick, progress)
    cal.append(calibration())
    report["calibration"] = dict(samples_s=cal, median_s=float(np.median(cal)), baseline_s=BASELINE["calibration_s"])
    report["targets"] = [t.as_dict() for t in targets(report)]
    report["elapsed_s"] = time.perf_counter() - t_start
    return report


# ================================================================================================ targets
def _guid(report, case):
    return next((c for c in report.get("guidance", []) if c["case"] == case), None)


def _scal(report, case, K):
    return next((r for r in report.get("scaling", []) if r["case"] == case and r["K"] == K), None)


def machine_factor(report: dict) -> float:
    """This run's calibration over the baseline's (> 1: slower now); 1 when unknown."""
    from bench.calibrate import machine_factor as mf
    f = mf(report.get("calibration", {}).get("median_s", math.nan))
    return f if math.isfinite(f) else 1.0


def clarabel_cpu_per_ip(s: dict) -> float:
    """Clarabel's CPU time per interior-point iteration of a solve summary: the CPU time of the solves times
    Clarabel's share of their wall time, over the IP iterations (medians)."""
    return ratio(s["cpu"]["median"] * ratio(s["clarabel"]["median"], s["latency"]["median"]),
                 s["solver_iterations"]["median"])


def _cvxpy_speedup(report, case):
    b = next((x for x in report.get("baselines", []) if x["case"] == case), None)
    c = _guid(report, case)
    if b is None or c is None or "cvxpy-param+clarabel" not in b["baselines"]:
        return math.nan, ""
    e = b["baselines"]["cvxpy-param+clarabel"]
    s = c["cold"]
    n_ours = s["iterations"]["median"]
    n_tr = e["cold"]["iterations"]
    if "replay_cpu" in e["cold"] and "cpu" in s:
        # CPU: the baseline's calls on our iterations + what our loop spends around its solver
        around = s["cpu"]["median"] * (1.0 - ratio(s["clarabel"]["median"], s["latency"]["median"]))
        full = e["cold"]["replay_cpu"]["median"] + around
        ours = s["cpu"]["median"]
        note = "CPU times, same iterations"
    else:
        full, ours = e["cold"]["full_solve"]["median"], s["latency"]["median"]
        note = "wall times, same iterations"
    if n_tr and n_ours and n_tr != n_ours:
        full = full * n_ours / n_tr
        note += f"; baseline scaled from {n_tr} replayed to {n_ours:.0f} of our iterations"
    return ratio(full, ours), note


def targets(report: dict) -> list[Target]:
    """The issue-14 targets: ratios of the 8c20c71 figures (:data:`bench.calibrate.BASELINE`), absolute ones
    scaled by this run's machine factor (calibration now / then)."""
    from bench.calibrate import BASELINE as B
    f = machine_factor(report)
    sc = f"x{f:.2f} machine factor"
    out = []
    rows = (("SCVxTime1", "cold", 0.30, B["scvx_time1_cold_s"]), ("SCVxTime1", "warm", 0.17, B["scvx_time1_warm_s"]),
            ("LosslessTime2", "cold", 0.14, B["lossless_time2_cold_s"]),
            ("LosslessTime2", "warm", None, 0.080 * B["issue_machine_factor"]))
    for case, mode, r, base in rows:
        c = _guid(report, case)
        if c is None:
            continue
        limit = (r * base if r is not None else base) * f
        s = c[mode]
        conv = s["statuses"].get("converged", 0) == s["n"]
        what = f"{r:.2f}x of {base * 1e3:.0f} ms" if r is not None else "80 ms on the issue's machine"
        # a fast answer that does not converge is no answer
        out.append(Target(f"{case} K={c['K']} {mode}, median CPU time", s["cpu"]["median"], limit, "<=", "s",
                          f"{what}, {sc}; wall {fmt_time(s['latency']['median'])}"
                          + ("" if conv else "; NOT all converged"), valid=conv))
    c = _guid(report, "SCVxTime1")
    if c is not None:
        s = c["cold"]
        out.append(Target("Clarabel per IP iteration, SCVxTime1 K=30 cold (CPU)", clarabel_cpu_per_ip(s),
                          0.25 * B["clarabel_per_ip_iteration_s"] * f, "<=", "s",
                          f"0.25x of {B['clarabel_per_ip_iteration_s'] * 1e3:.2f} ms, {sc}"))
        tot = s["latency"]["median"]
        out.append(Target("discretise + assemble + interface, share of a cold solve",
                          ratio(tot - s["clarabel"]["median"], tot), 0.10, "<=", "",
                          "(total - Clarabel) / total, SCVxTime1 cold"))
        out.append(Target("discretisation, share of a cold solve", ratio(s["discretize"]["median"], tot), 0.05, "<=",
                          "", "SCVxTime1 cold"))
    sub = report.get("subproblem")
    if sub:
        out.append(Target("Clarabel per IP iteration / one LDL factorisation + solve",
                          sub["breakdown"]["ip_over_ldl"], 3.0, "<=", "x",
                          f"same subproblem, interleaved pairs; LDL by {sub['ldl']['method']}"))
    sp_, note = _cvxpy_speedup(report, "SCVxTime1")
    if math.isfinite(sp_):
        out.append(Target("speed-up vs CVXPY + Clarabel, full cold solve (SCVxTime1)", sp_, 5.0, ">=", "x", note))
    emb = report.get("embersarc")
    if emb and emb.get("available"):
        out.append(Target("speed-up vs CVXPY + ECOS rebuild loop (nondim, K=50)", emb.get("speedup", math.nan), 20.0,
                          ">=", "x", emb.get("note", "")))
    pr = report.get("probes", {})
    cl = pr.get("closed_loop", {})
    if cl.get("available"):
        out.append(Target("closed-loop SIL real-time factor (deterministic, nominal flight, CPU)",
                          cl.get("realtime_factor_cpu", math.nan), 30.0 / f, ">=", "",
                          f"30x, {sc}; wall {cl['value']:.1f}x; ended by {cl.get('ended_by')}"))
    mc = pr.get("montecarlo", {})
    if mc.get("available"):
        out.append(Target("Monte Carlo runs / min on 2 workers (per-run CPU)", mc.get("runs_per_min_cpu", math.nan),
                          60.0 / f, ">=", "", f"60 / min, {sc}; wall {mc['value']:.1f} / min over {mc.get('runs')} runs"))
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

    out.extend(render_issue14(report))
    cal = report.get("calibration", {})
    out.append(render_table(["target (issue 14)", "target", "measured", "verdict", "note"],
                            [Target(**{k: t[k] for k in ("name", "measured", "limit", "op", "unit", "note",
                                                         "valid")}).row()
                             for t in report.get("targets", [])],
                            f"\n12. Targets (issue 14; baseline {report.get('baseline', {}).get('commit')}; machine factor "
                            f"{machine_factor(report):.2f} = calibration {fmt_time(cal.get('median_s'))} now / "
                            f"{fmt_time(cal.get('baseline_s'))} then: absolute limits scaled by it, ratios not)"))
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
