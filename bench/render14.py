"""Text sections of the issue-14 measurements (subproblem study, loop settings study, closed-loop split)."""
from __future__ import annotations

from bench.stats import fmt_num, fmt_ratio, fmt_time, ratio, render_table


def _per_ip(report) -> list[str]:
    from bench.cli import clarabel_cpu_per_ip
    rows = []
    for c in report.get("guidance", []):
        for mode in ("cold", "warm"):
            s = c[mode]
            rows.append([f"{c['case']} {mode}", fmt_time(s["cpu"]["median"]), fmt_time(s["latency"]["median"]),
                         f"{s['iterations']['median']:.0f}", f"{s['solver_iterations']['median']:.0f}",
                         fmt_time(clarabel_cpu_per_ip(s)),
                         fmt_num(ratio(s["discretize"]["median"], s["latency"]["median"]), ".3f"),
                         fmt_num(ratio(s["latency"]["median"] - s["clarabel"]["median"], s["latency"]["median"]),
                                 ".3f")])
    return rows


def render_subproblem(sub: dict) -> list[str]:
    out = []
    k, ldl, br, br0 = sub["kkt"], sub["ldl"], sub["breakdown"], sub["breakdown_no_ir"]
    bt = sub.get("breakdown_ir_1e10")
    out.append(render_table(
        ["KKT of one subproblem", "n", "m", "nnz(A)", "cones", "SOC", "SOC > 4 (expanded)", "largest SOC",
         "KKT dim", "KKT nnz (upper)", "nnz(L)"],
        [[f"{sub['case']} K={sub['K']}", k["n"], k["m"], k["nnz_A"], k["cones"], k["soc"], k["soc_expanded"],
          k["soc_max_dim"], k["kkt_dim"], k["kkt_nnz_upper"], ldl["nnz_L"]]],
        "\n8. One subproblem (the first of a cold solve): KKT size; Clarabel's own timers per interior-point "
        "iteration against one\n   LDL factorisation + solve of a KKT matrix of the same structure (x LDL: median "
        "of interleaved pairs of CPU times; Clarabel's own timers are wall)"))
    rows = [["Clarabel, gnc settings", fmt_time(br["cpu_per_ip"]), fmt_time(br["wall"]), fmt_time(br["ip"]),
             fmt_time(br["kkt_update"]), fmt_time(br["kkt_solve"]), f"{br['iterations']:.0f}",
             fmt_ratio(br["ip_over_ldl"])],
            *([["Clarabel, IR stop 1e-10 / 1e-11", fmt_time(bt["cpu_per_ip"]), fmt_time(bt["wall"]),
                 fmt_time(bt["ip"]), fmt_time(bt["kkt_update"]), fmt_time(bt["kkt_solve"]),
                 f"{bt['iterations']:.0f}", fmt_ratio(bt["ip_over_ldl"])]] if bt else []),
            ["Clarabel, iterative refinement off", fmt_time(br0["cpu_per_ip"]), fmt_time(br0["wall"]),
             fmt_time(br0["ip"]), fmt_time(br0["kkt_update"]), fmt_time(br0["kkt_solve"]),
             f"{br0['iterations']:.0f}", fmt_ratio(br0["ip_over_ldl"])],
            [f"one LDL + solve ({ldl['method']})", fmt_time(br["ldl_cpu_s"]), "-", fmt_time(ldl["total_s"]),
             fmt_time(ldl["factor_s"]), fmt_time(ldl["solve_s"]), "-", "1.00x"]]
    out.append(render_table(["per IP iteration", "CPU/it", "wall/it", "IP iteration", "kkt update / factor",
                             "kkt solve / solve", "IP it", "x LDL (CPU)"], rows))
    rows = []
    for v in sub["settings"]:
        if "error" in v:
            rows.append([v["name"], "error: " + v["error"][:60]])
            continue
        rows.append([v["name"], fmt_time(v["wall_s"]), v["iterations"], fmt_time(v["per_ip_iteration_s"]),
                     fmt_num(v["obj_rel_err_max"], ".1e"), fmt_num(v["residual_max"], ".1e"),
                     ", ".join(f"{s} {n}" for s, n in v["statuses"].items())])
    out.append(render_table(["Clarabel settings", "CPU", "IP it", "per IP it", "obj err", "residual", "statuses"],
                            rows, f"\n9. Clarabel settings on {sub['subproblems']} subproblems of the cold solve "
                                  f"(tolerances {', '.join(f'{t:g}' for t in sub['tolerances'])}); obj err = relative "
                                  "objective error against a 1e-10 solve,\n   residual = largest cone violation of "
                                  "the returned x (scaled units)"))
    rows = []
    for r in sub["reformulations"]:
        rows.append([r["name"], fmt_time(r["wall_s"]), r["ip_iterations"], fmt_time(r["per_ip_iteration_s"]),
                     f"{r['kkt']['n']}/{r['kkt']['m']}", r["kkt"]["kkt_dim"], r["kkt"]["kkt_nnz_upper"],
                     r["ldl"]["nnz_L"], fmt_time(r["ldl"]["cpu_s"]),
                     fmt_ratio(ratio(r["per_ip_iteration_s"], r["ldl"]["cpu_s"])),
                     fmt_num(r["obj_rel_diff_max"], ".1e"), r["note"]])
    out.append(render_table(["reformulation", "CPU", "IP it", "per IP it", "n/m", "KKT dim", "KKT nnz", "nnz(L)",
                             "LDL CPU", "x LDL", "obj diff", "what"], rows,
                            "\n10. Reformulations of the same subproblems (prototypes in bench/subproblem.py), "
                            "Clarabel with gnc's settings; obj diff = relative to ours"))
    return out


def render_loop_study(studies: list) -> list[str]:
    from bench.solver_study import RENDER_HEADERS, render_rows
    out = []
    for st in studies:
        out.append(render_table(RENDER_HEADERS, render_rows(st),
                                f"\n11. Settings and tolerances on the whole SCvx loop, {st['case']} K={st['K']} "
                                f"({st['reps']} rounds, round-robin: the speed-ups are same-run ratios; dToF / dm_f = "
                                "plan minus gnc settings' plan)"))
    return out


def render_throughput(report) -> list[str]:
    pr = report.get("probes", {})
    cl, mc = pr.get("closed_loop", {}), pr.get("montecarlo", {})
    rows = []
    if cl.get("available"):
        t = cl["per_tick"]
        rows.append(["SIL deterministic nominal flight", f"{cl['realtime_factor_cpu']:.1f}x (CPU), {cl['value']:.1f}x (wall)",
                     f"{cl['sim_s']:.1f} s in {cl['cpu_s']:.2f} CPU s, {cl['wall_s']:.2f} s wall; per control tick (wall): guidance {fmt_time(t['guidance'])}, "
                     f"control {fmt_time(t['control'])}, plant {fmt_time(t['plant'])}, other {fmt_time(t['other'])}; "
                     f"without guidance {cl['without_guidance']:.0f}x; CPU: guidance {cl['guidance_cpu_s']:.2f} s, "
                     f"plant {fmt_time(cl['plant_cpu_s'] / max(cl['ticks'], 1))}/tick, FSW + SIL loop "
                     f"{fmt_time(cl['rest_cpu_per_tick_s'])}/tick, without guidance {cl['without_guidance_cpu']:.0f}x; "
                     f"{cl['ended_by']}"])
    elif cl:
        rows.append(["SIL deterministic nominal flight", "-", cl.get("reason", "")])
    if mc.get("available"):
        rows.append(["Monte Carlo, 2 workers", f"{mc['runs_per_min_cpu']:.1f}/min (CPU), {mc['value']:.1f}/min (wall)",
                     f"{mc['runs']} runs in {mc['wall_s']:.1f} s wall (start-up included); per run p50 "
                     f"{fmt_time(mc['per_run_cpu']['median'])} CPU, {fmt_time(mc['per_run_wall']['median'])} wall; "
                     f"{mc['touchdowns']} touchdowns"])
    elif mc:
        rows.append(["Monte Carlo, 2 workers", "-", mc.get("reason", "")])
    return [render_table(["throughput", "value", "details"], rows, "\n11b. Closed-loop and Monte Carlo throughput "
                                                                    "(absolute: noisy on a shared machine)")]


def render_issue14(report) -> list[str]:
    out = [render_table(["per solve (medians)", "CPU", "wall", "SCvx it", "IP it", "Clarabel CPU/IP it",
                         "discretise share", "non-Clarabel share"], _per_ip(report),
                        "\n7. CPU time (what the targets judge: not inflated by the other processes), iterations and "
                        "shares of a solve")]
    if report.get("subproblem"):
        out.extend(render_subproblem(report["subproblem"]))
    if report.get("loop_study"):
        out.extend(render_loop_study(report["loop_study"]))
    if report.get("cases_study"):
        from bench.cases_study import render as render_cases
        out.append(render_cases(report["cases_study"]))
    emb = report.get("embersarc")
    if emb:
        if emb.get("available"):
            r = emb["reference"]
            rows = [["ours (SCvxGuidance)", emb["ours_iterations"], emb["ours_status"], fmt_num(emb["ours_tof"], ".4f"),
                     fmt_time(emb["ours_cpu_s"]), "-", "-", "-", "1.00x"],
                    ["EmbersArc-style (odeint + CVXPY rebuild + ECOS)", r["iterations"], r["status"],
                     fmt_num(r["tof"], ".4f"), fmt_time(emb["reference_cpu_s"]), fmt_time(r["t_discretize_s"]),
                     fmt_time(r["t_cvxpy_s"]), fmt_time(r["t_solver_s"]), fmt_ratio(emb["speedup"])]]
            out.append(render_table(["non-dimensional problem", "it", "status", "t_f", "CPU (full solve)",
                                     "odeint", "CVXPY", "ECOS", "x ours"], rows,
                                    f"\n10b. Against an EmbersArc-style loop, non-dimensional problem K={emb['K']} "
                                    f"({emb['note']})"))
        else:
            out.append(f"\n10b. EmbersArc-style reference: n/a ({emb['reason']})")
    if report.get("probes"):
        out.extend(render_throughput(report))
    return out
