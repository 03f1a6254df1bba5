"""Plots of a Monte Carlo campaign (``rlv montecarlo``): the landing dispersion with its ellipses and one
integer-count histogram per success criterion with its threshold.

* ``landing_dispersion.png``: end-of-run points (success, touchdown outside the criteria, no touchdown), the
  criterion circle, the touchdown points' mean and their 1/2/3-sigma covariance ellipses (the 2-D normal
  containment of each is 39.3 / 86.5 / 98.9 %), next to a zoom of +-3 criterion radii drawn the same size;
* ``histograms.png``: final mass, lateral error, touchdown speed, tilt and rate at touchdown, each criterion's
  threshold drawn and the runs beyond the axis counted in the title; counts are whole numbers.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator

from ground_sim.plots.common import integer_counts, limit_lines, new_figure, save

__all__ = ["covariance_ellipse", "dispersion_figure", "histograms_figure", "campaign_figures", "plot_campaign",
           "SIGMA_CONTAINMENT", "HISTOGRAMS"]

#: probability mass of a 2-D normal inside its k-sigma ellipse: 1 - exp(-k^2 / 2)
SIGMA_CONTAINMENT = {k: 1.0 - math.exp(-k * k / 2.0) for k in (1, 2, 3)}
#: (row key, axis label, criteria attribute or None)
HISTOGRAMS = (("final_mass_kg", "final mass [kg]", None),
              ("lateral_error_m", "lateral error at touchdown [m]", "lateral_error_max_m"),
              ("final_speed_m_s", "speed at end of run [m/s]", "touchdown_speed_max_m_s"),
              ("tilt_at_touchdown_deg", "tilt at touchdown [deg]", "tilt_max_deg"),
              ("rate_at_touchdown_deg_s", "|omega| at touchdown [deg/s]", "rate_max_deg_s"))


def _num(row: dict, key: str):
    v = row.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def covariance_ellipse(points: np.ndarray, k: float = 1.0, n: int = 200) -> np.ndarray:
    """The ``k``-sigma ellipse of the sample covariance of ``points`` (N, 2), as (n, 2) boundary points around
    their mean: ``mean + k * L [cos, sin]`` with ``L L^T = cov`` (eigen-decomposition, so a degenerate
    covariance gives a segment, not an error).  Needs N >= 2."""
    p = np.asarray(points, float)
    mu = p.mean(axis=0)
    w, V = np.linalg.eigh(np.cov(p.T))
    L = V * np.sqrt(np.clip(w, 0.0, None))
    th = np.linspace(0.0, 2.0 * np.pi, n)
    return mu + k * (L @ np.vstack([np.cos(th), np.sin(th)])).T


_GROUPS = ((lambda r: bool(r.get("success")), "tab:green", "o", "success"),
           (lambda r: not r.get("success") and r.get("event") == "touchdown", "tab:red", "o", "touchdown, miss"),
           (lambda r: r.get("event") != "touchdown", "tab:purple", "x", "no touchdown (end of run)"))


def _end_points(rows, sel) -> np.ndarray:
    pts = [(r["final_r_y_m"], r["final_r_z_m"]) for r in rows if sel(r)
           and _num(r, "final_r_y_m") is not None and _num(r, "final_r_z_m") is not None]
    return np.array(pts, float).reshape(-1, 2)


def dispersion_figure(rows: list[dict], crit):
    """Landing dispersion (module docstring) of the finished runs ``rows`` against ``crit``
    (:class:`ground_sim.montecarlo.dispersions.Criteria`)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    fig, axes = new_figure(1, 2, figsize=(12, 5.8))
    rr = crit.lateral_error_max_m
    th = np.linspace(0, 2 * np.pi, 200)
    td = _end_points(ok, lambda r: r.get("event") == "touchdown")
    for ax, zoom in ((axes[0], False), (axes[1], True)):
        for sel, colour, marker, label in _GROUPS:
            pts = _end_points(ok, sel)
            if len(pts):
                ax.scatter(pts[:, 0], pts[:, 1], s=12, c=colour, marker=marker, label=f"{label} ({len(pts)})",
                           alpha=0.7)
        ax.plot(rr * np.cos(th), rr * np.sin(th), "k--", lw=1, label=f"criterion {rr:g} m")
        ax.plot(0, 0, "k+", ms=12)
        if len(td) >= 2:
            mu = td.mean(axis=0)
            ax.plot(*mu, "D", color="tab:blue", ms=6, label=f"touchdown mean ({mu[0]:+.1f}, {mu[1]:+.1f}) m")
            for k, ls in ((1, "-"), (2, "--"), (3, ":")):
                e = covariance_ellipse(td, k)
                ax.plot(e[:, 0], e[:, 1], color="tab:blue", ls=ls, lw=1.2,
                        label=f"{k}-sigma ellipse ({100 * SIGMA_CONTAINMENT[k]:.1f} %)")
        ax.set_xlabel("y_I at end of run [m]")
        ax.set_ylabel("z_I at end of run [m]")
        ax.grid(alpha=0.3)
        if zoom:
            ax.set_xlim(-3 * rr, 3 * rr)
            ax.set_ylim(-3 * rr, 3 * rr)
            ax.set_aspect("equal", adjustable="box")
            ax.set_title(f"zoom: +-{3 * rr:g} m")
        else:
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_title(f"Landing dispersion ({len(ok)} finished runs)")
            ax.legend(loc="best", fontsize=7)
    return fig


def histograms_figure(rows: list[dict], crit):
    """One histogram per entry of :data:`HISTOGRAMS` (module docstring)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    fig, axes = new_figure(2, 3, figsize=(14, 7.5))
    axes = axes.ravel()
    for ax, (key, label, attr) in zip(axes, HISTOGRAMS):
        vals = np.array([v for v in (_num(r, key) for r in ok) if v is not None])
        lim = getattr(crit, attr) if attr else None
        beyond = 0
        if vals.size:
            hi = float(np.max(vals))
            if lim is not None and hi > 5 * lim:        # outliers: the axis shows 0..5x the threshold
                hi = 5 * lim
                beyond = int(np.sum(vals > hi))
            lo = float(np.min(vals)) if lim is None else 0.0
            if hi <= lo:
                hi = lo + 1.0
            bins = int(min(40, max(5, 2 * math.sqrt(vals.size))))
            ax.hist(vals[vals <= hi], bins=np.linspace(lo, hi, bins + 1), color="tab:blue", alpha=0.8,
                    label=f"runs ({vals.size})")
        if lim is not None:
            limit_lines(ax, lim, f"criterion {lim:g}", vertical=True, colour="k")
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.set_title(f"{beyond} runs beyond the axis" if beyond else label.split(" [")[0], fontsize=9)
        integer_counts(ax)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    missed: dict[str, int] = {}
    for r in rows:
        for m in (r.get("criteria_missed") or "").split(";"):
            if m:
                missed[m] = missed.get(m, 0) + 1
    ax = axes[len(HISTOGRAMS)]
    names = sorted(missed) or ["(none)"]
    ax.barh(range(len(names)), [missed.get(n, 0) for n in names], height=0.6, color="tab:red", label="runs missing it")
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.set_xlabel("runs")
    ax.set_ylabel("criterion missed")
    ax.set_title("misses by criterion", fontsize=9)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.legend(fontsize=7)
    return fig


def campaign_figures(rows: list[dict], crit) -> dict:
    """``{"landing_dispersion": Figure, "histograms": Figure}``.

    Parameters
    ----------
    rows : list of dict
        The campaign's run rows (``status``, ``event``, ``success``, ``final_r_y_m``, ``final_r_z_m`` and the
        metrics of :data:`HISTOGRAMS`).
    crit : ground_sim.montecarlo.dispersions.Criteria
        The success criteria (thresholds drawn).

    Returns
    -------
    dict of str to matplotlib.figure.Figure
    """
    return {"landing_dispersion": dispersion_figure(rows, crit), "histograms": histograms_figure(rows, crit)}


def plot_campaign(out_dir: Path, rows: list[dict], crit) -> list[Path]:
    """Write ``landing_dispersion.png`` and ``histograms.png`` into ``out_dir``; returns the files written."""
    return [save(fig, Path(out_dir) / f"{name}.png") for name, fig in campaign_figures(rows, crit).items()]
