"""``report.html`` of a Monte Carlo campaign (``rlv montecarlo --out``): the verdict against the required
success rate, the per-run criteria and how many runs missed each, the plots (embedded), percentiles of every
metric, the worst and the failed runs, and the campaign manifest."""
from __future__ import annotations

from pathlib import Path

from ground_sim.report.html import (Criterion, criteria_table, esc, kv_table, manifest_section, page, png_figure,
                                    raw, section, table)

__all__ = ["write_campaign_report", "CAMPAIGN_PLOTS"]

CAMPAIGN_PLOTS = {
    "landing_dispersion.png": "Landing dispersion: end-of-run points, criterion circle, touchdown mean and "
                              "1/2/3-sigma ellipses; zoom on the right",
    "histograms.png": "Histograms of final mass and of every success criterion with its threshold",
}


def write_campaign_report(out: Path, summary: dict) -> Path:
    """Write ``out/report.html`` of the campaign whose ``summary.json`` content is ``summary``.

    Parameters
    ----------
    out : Path
        Campaign folder (plots and ``manifest.json`` read from it when present).
    summary : dict
        The campaign summary (:func:`ground_sim.montecarlo.summary.summarize` plus the campaign's extra fields).

    Returns
    -------
    Path
        The report written.
    """
    out = Path(out)
    c = summary.get("criteria") or {}
    rate = summary.get("success_rate") or 0.0
    met = bool(summary.get("criteria_met"))
    verdict = (f'<p><span class="verdict {"met" if met else "miss"}">success {summary.get("successes")}/'
               f'{summary.get("runs_recorded")} = {100 * rate:.1f} % (required '
               f'{100 * (c.get("required_success_rate") or 0):.0f} %): {"MET" if met else "NOT MET"}</span></p>')
    overview = [("runs planned / recorded / ok / failed",
                 f"{summary.get('runs_planned')} / {summary.get('runs_recorded')} / {summary.get('runs_ok')} / "
                 f"{summary.get('runs_failed')}"),
                ("complete", summary.get("complete")), ("run function", summary.get("run_function")),
                ("case", summary.get("case") or "default"), ("seed", summary.get("seed")),
                ("executor", summary.get("executor")),
                ("events", ", ".join(f"{k} {v}" for k, v in sorted((summary.get("events") or {}).items())) or "-")]
    misses = summary.get("criteria_missed_counts") or {}
    n = summary.get("runs_recorded") or 0
    per_run = [Criterion(f"{name} (runs within)", n - misses.get(code, 0) - misses.get(f"{code}_missing", 0),
                         f"of {n}; limit {c.get(key, float('nan')):g} {unit}", ok=misses.get(code, 0) == 0
                         and misses.get(f"{code}_missing", 0) == 0)
               for name, code, key, unit in (("lateral error", "lateral_error", "lateral_error_max_m", "m"),
                                             ("touchdown speed", "touchdown_speed", "touchdown_speed_max_m_s", "m/s"),
                                             ("tilt at touchdown", "tilt", "tilt_max_deg", "deg"),
                                             ("rate at touchdown", "rate", "rate_max_deg_s", "deg/s"))]
    per_run.append(Criterion("touched down", n - misses.get("no_touchdown", 0) - misses.get("run_failed", 0),
                             f"of {n}", ok=not misses.get("no_touchdown") and not misses.get("run_failed")))
    crit_body = (criteria_table(per_run) + "<h3>Runs missing each criterion</h3>"
                 + table(sorted(misses.items()), ("criterion missed", "runs")))
    figs = [png_figure(out / k, v) for k, v in CAMPAIGN_PLOTS.items() if (out / k).exists()]
    metrics = summary.get("metrics") or {}
    mrows = [(k, st.get("n"), st.get("mean"), st.get("std"), st.get("p1"), st.get("p50"), st.get("p95"),
              st.get("p99"), st.get("max")) for k, st in metrics.items()]
    worst = summary.get("worst_runs") or {}
    wrows = [(k, ", ".join(f"#{r['index']} {r[k]:.3g}" for r in v[:10])) for k, v in worst.items() if v]
    failed = [(f.get("index"), f.get("failure")) for f in summary.get("failed_runs") or []][:100]
    secs = [section("summary", "Summary", verdict + table(overview, ("quantity", "value"))),
            section("criteria", "Criteria", crit_body),
            section("plots", "Plots", "\n".join(figs) or "<p>No plots (run with plots on).</p>"),
            section("metrics", "Metrics of the finished runs",
                    table(mrows, ("metric", "n", "mean", "std", "p1", "p50", "p95", "p99", "max"))),
            section("runs", "Worst and failed runs",
                    table(wrows, ("metric", "worst runs (index value)"))
                    + (table(failed, ("run", "failure")) if failed else "<p>No failed runs.</p>")
                    + raw(f"<p>Re-fly any run exactly: <code>rlv sim --from-campaign {esc(out)} --run I</code></p>")),
            section("session", "This session", kv_table(summary.get("session") or {})),
            manifest_section(out)]
    path = out / "report.html"
    path.write_text(page("rlv montecarlo: campaign report", f"{summary.get('runs_recorded')} runs, "
                         f"{100 * rate:.1f} % success", secs))
    return path
