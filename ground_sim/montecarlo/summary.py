"""Landing criteria per run and campaign statistics (``summary.json``); the plots are in
:mod:`ground_sim.plots.montecarlo`."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ground_sim.montecarlo.dispersions import Criteria

__all__ = ["evaluate", "summarize", "plot_campaign", "PERCENTILES", "METRIC_EXCLUDE"]

PERCENTILES = (1, 5, 50, 95, 99)
#: numeric columns that are not flight metrics (no percentiles for them)
METRIC_EXCLUDE = ("index", "wall_s", "cpu_s", "success")


def _num(row: dict, key: str):
    v = row.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def evaluate(row: dict, crit: Criteria) -> tuple[bool, list[str]]:
    """``(success, missed)``: a run succeeds when it finished, touched down and meets every criterion.
    ``missed`` lists codes: ``run_failed``, ``no_touchdown``, ``lateral_error``, ``touchdown_speed``, ``tilt``,
    ``rate`` (a criterion whose metric the run function did not report counts as missed, ``<code>_missing``)."""
    if row.get("status") != "ok":
        return False, ["run_failed"]
    if row.get("event") != "touchdown":
        return False, ["no_touchdown"]
    missed = []
    for key, lim, code in (("lateral_error_m", crit.lateral_error_max_m, "lateral_error"),
                           ("final_speed_m_s", crit.touchdown_speed_max_m_s, "touchdown_speed"),
                           ("tilt_at_touchdown_deg", crit.tilt_max_deg, "tilt"),
                           ("rate_at_touchdown_deg_s", crit.rate_max_deg_s, "rate")):
        v = _num(row, key)
        if v is None:
            missed.append(f"{code}_missing")
        elif v > lim:
            missed.append(code)
    return not missed, missed


def _stats(x: np.ndarray) -> dict:
    out = {"n": int(x.size), "mean": float(np.mean(x)), "std": float(np.std(x)), "min": float(np.min(x)),
           "max": float(np.max(x))}
    for p, v in zip(PERCENTILES, np.percentile(x, PERCENTILES)):
        out[f"p{p}"] = float(v)
    return out


def summarize(rows: list[dict], crit: Criteria, n_planned: int, *, extra: dict | None = None,
              worst: int = 10) -> dict:
    """``summary.json``: counts, success rate against the criteria, percentiles of every numeric metric of the
    finished runs, the worst runs by index, the failed runs with their reasons."""
    rows = sorted(rows, key=lambda r: r["index"])
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [r for r in rows if r.get("status") != "ok"]
    n_success = sum(1 for r in rows if r.get("success"))
    n = len(rows)
    rate = n_success / n if n else 0.0
    metrics = {}
    keys: dict[str, None] = {}
    for r in ok:
        for k in r:
            if not k.startswith("in.") and k not in METRIC_EXCLUDE:
                keys.setdefault(k, None)
    for k in keys:
        vals = [v for v in (_num(r, k) for r in ok) if v is not None]
        if vals and any(isinstance(r.get(k), (int, float)) and not isinstance(r.get(k), bool) for r in ok):
            metrics[k] = _stats(np.asarray(vals))
    events: dict[str, int] = {}
    for r in ok:
        events[str(r.get("event"))] = events.get(str(r.get("event")), 0) + 1

    def worst_by(key, largest=True):
        cand = [(v, r["index"]) for r in ok if (v := _num(r, key)) is not None]
        cand.sort(key=lambda t: (-t[0] if largest else t[0], t[1]))
        return [{"index": i, key: v} for v, i in cand[:worst]]

    misses: dict[str, int] = {}
    for r in rows:
        for m in (r.get("criteria_missed") or "").split(";"):
            if m:
                misses[m] = misses.get(m, 0) + 1
    wall = [r["wall_s"] for r in rows if _num(r, "wall_s") is not None]
    cpu = [r["cpu_s"] for r in rows if _num(r, "cpu_s") is not None]
    out = {
        "runs_planned": n_planned, "runs_recorded": n, "runs_ok": len(ok), "runs_failed": len(failed),
        "complete": n >= n_planned,
        "successes": n_success, "success_rate": rate,
        "criteria": {"lateral_error_max_m": crit.lateral_error_max_m,
                     "touchdown_speed_max_m_s": crit.touchdown_speed_max_m_s, "tilt_max_deg": crit.tilt_max_deg,
                     "rate_max_deg_s": crit.rate_max_deg_s, "required_success_rate": crit.required_success_rate},
        "criteria_met": bool(n >= n_planned and n_planned > 0 and rate >= crit.required_success_rate),
        "criteria_missed_counts": misses,
        "events": events,
        "run_wall_s": _stats(np.asarray(wall)) if wall else None,
        "run_cpu_s": _stats(np.asarray(cpu)) if cpu else None,
        "metrics": metrics,
        "worst_runs": {
            "lateral_error_m": worst_by("lateral_error_m"),
            "final_speed_m_s": worst_by("final_speed_m_s"),
            "final_mass_kg": worst_by("final_mass_kg", largest=False),
            "tilt_at_touchdown_deg": worst_by("tilt_at_touchdown_deg"),
        },
        "failed_runs": [{"index": r["index"], "failure": r.get("failure")} for r in failed],
    }
    if extra:
        out.update(extra)
    return out


def plot_campaign(out_dir: Path, rows: list[dict], crit: Criteria) -> list[Path]:
    """The campaign plots (:func:`ground_sim.plots.montecarlo.plot_campaign`, imported on use: matplotlib stays
    out of the workers)."""
    from ground_sim.plots.montecarlo import plot_campaign as plot
    return plot(out_dir, rows, crit)
