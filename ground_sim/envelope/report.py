"""Envelope results: the summary (converged fraction per case, ...) and the map plot coloured by status."""
from __future__ import annotations

import collections
import math
from pathlib import Path

import numpy as np

__all__ = ["summarize", "plot_envelope", "human_summary"]


def _median(vals):
    v = [x for x in vals if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)]
    return float(np.median(v)) if v else None


def summarize(spec, rows: list[dict], total: int) -> dict:
    """Per case: points recorded, converged (closed loop: landed) count and fraction, statuses, re-integration
    check, medians; the grid and how it was run."""
    per_case = {}
    n_per = total // max(1, len(spec.cases))
    for case in spec.cases:
        rs = [r for r in rows if r.get("case") == case]
        n = len(rs)
        conv = [r for r in rs if r.get("converged")]
        d = {"points": n_per, "recorded": n, "converged": len(conv),
             "converged_fraction": len(conv) / n_per if n_per else None,
             "statuses": dict(collections.Counter(str(r.get("status")) for r in rs)),
             "failed_runs": sum(1 for r in rs if r.get("run_status") != "ok"),
             "median_wall_s": _median(r.get("wall_s") for r in rs)}
        if spec.closed_loop:
            d["landed_fraction"] = d.pop("converged_fraction")
            d["landed"] = d.pop("converged")
            d["safe_reasons"] = dict(collections.Counter(str(r.get("safe_reason")) for r in rs
                                                         if r.get("status") == "safe"))
            # issue 13's target: landed, or (pad out of reach) a soft safe landing at the predicted point
            d["safe_landings"] = sum(1 for r in rs if r.get("status") == "safe-landing")
            d["target_met"] = d["landed"] + d["safe_landings"]
            d["max_safe_climb_m_s"] = max((r["safe_max_climb_m_s"] for r in rs
                                           if isinstance(r.get("safe_max_climb_m_s"), float)), default=None)
            d["ended_by"] = dict(collections.Counter(str(r.get("ended_by")) for r in rs))
            ign = [r.get("ignitions") for r in rs if isinstance(r.get("ignitions"), int)]
            d["max_ignitions"] = max(ign) if ign else None
            d["max_lateral_error_m_landed"] = max((r["lateral_error_m"] for r in rs if r.get("landed")), default=None)
        else:
            passed = [r for r in conv if r.get("passes_check")]
            d["converged_passing_check"] = len(passed)
            d["every_converged_plan_passes"] = len(passed) == len(conv)
            d["median_iterations"] = _median(r.get("iterations") for r in conv)
            d["median_solve_time_s"] = _median(r.get("solve_time_s") for r in conv)
            d["worst_defect_position_m"] = max((r["defect_position_m"] for r in conv
                                                if isinstance(r.get("defect_position_m"), float)), default=None)
            d["median_tof_s"] = _median(r.get("tof_s") for r in conv)
            d["median_final_mass_kg"] = _median(r.get("final_mass_kg") for r in conv)
        per_case[case] = d
    return {"format": "rlv-envelope/1", "mode": "closed-loop" if spec.closed_loop else "guidance",
            "planner": spec.planner, "nodes": spec.nodes, "fsw_aoa": spec.fsw_aoa, "grid": spec.grid.name,
            "grid_design": spec.grid.design, "grid_source": spec.grid_source, "points_per_case": n_per,
            "total_points": total, "recorded": len(rows), "cases": per_case}


def human_summary(summary: dict) -> str:
    key = "landed" if summary["mode"] == "closed-loop" else "converged"
    lines = [f"envelope '{summary['grid']}' ({summary['grid_design']}, {summary['points_per_case']} points/case, "
             f"{summary['mode']}, planner {summary['planner']}, "
             f"{'FSW' if summary['fsw_aoa'] else 'scenario'} AoA settings)"]
    for case, d in summary["cases"].items():
        frac = d.get(f"{key}_fraction")
        s = f"  {case:<16} {d[key]}/{d['points']} {key} ({100 * frac:.1f} %)" if frac is not None else f"  {case}"
        if key == "converged":
            s += (f", {d['converged_passing_check']} pass the re-integration check; median "
                  f"{d['median_iterations']} it, {d['median_solve_time_s'] or float('nan'):.2f} s")
        else:
            s += (f", {d.get('safe_landings', 0)} soft safe landings at the predicted point (target met "
                  f"{d.get('target_met', d[key])}/{d['points']}), safe: {sum(d['safe_reasons'].values())}, "
                  f"max ignitions {d['max_ignitions']}")
        s += "  statuses " + ", ".join(f"{k} {v}" for k, v in sorted(d["statuses"].items()))
        lines.append(s)
    return "\n".join(lines)


_COLOURS = {"converged": "tab:green", "landed": "tab:green", "safe-landing": "tab:cyan", "unsettled": "tab:olive", "max-iterations": "tab:orange",
            "budget-exceeded": "tab:purple", "safe": "tab:red", "infeasible": "tab:red", "failed": "black"}


def plot_envelope(out: Path, spec, rows: list[dict]) -> list[Path]:
    """``envelope_map.png``: per case, downrange x cross-range and speed x flight-path angle, points coloured
    by status (a cross where a converged plan fails the re-integration check)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = list(spec.cases)
    fig, axes = plt.subplots(len(cases), 2, figsize=(10, 4 * len(cases)), squeeze=False)
    for ax_row, case in zip(axes, cases):
        rs = [r for r in rows if r.get("case") == case]
        for ax, (xk, yk, xl, yl) in zip(ax_row, [("in.downrange_m", "in.cross_range_m", "downrange offset [m]",
                                                  "cross-range [m]"),
                                                 ("in.speed_factor", "in.flight_path_deg", "speed factor [-]",
                                                  "flight-path offset [deg]")]):
            seen = set()
            for r in rs:
                st = str(r.get("status"))
                c = _COLOURS.get(st, "tab:gray")
                mk = "x" if (st == "converged" and r.get("passes_check") is False) else "o"
                ax.scatter(r.get(xk), r.get(yk), c=c, marker=mk, s=20 + 30 * (r.get("in.mass_kg", 13000) - 12000) / 2000,
                           label=st if st not in seen else None, edgecolors="none" if mk == "o" else None)
                seen.add(st)
            ax.set_xlabel(xl)
            ax.set_ylabel(yl)
            ax.set_title(f"{case}: {sum(1 for r in rs if r.get('converged'))}/{len(rs)} "
                         f"{'landed' if spec.closed_loop else 'converged'}")
            ax.grid(True, alpha=0.3)
            if seen:
                ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path = Path(out) / "envelope_map.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]
