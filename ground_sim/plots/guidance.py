"""Plots of guidance solutions (``rlv solve``) and of the 16-case comparison (``rlv cases``, Figs. 3-6).

* ``thrust.png``: |T| per node with T_max and the lower bound (Eq. 12 / 18, the throttle floor when on), the
  lossless slack Gamma (Eqs. 27-29), and the gimbal angle of T_B from x_B with its limit (Eq. 11);
* ``tilt.png``: tilt of x_B from the vertical (Eq. 7; the paper calls it "pitch") with the tilt limit, and
  |omega_B| with its limit (Eq. 8);
* ``trajectory.png``: altitude against horizontal distance with the glide-slope boundary (Eq. 6);
* ``cases_set{1,2}.png``: per weight set, a dot plot of each case's ToF and final mass as the *difference from
  the best case* (ToF and m_f on their own axes, SCvx and lossless marked), so that 0.5 s and 20 kg are visible;
* ``profiles.png``: thrust and tilt profiles of the set-1 and minimum-time cases, with T_max and the tilt limit.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from gnc.models.dynamics import I_Q, I_R, I_W
from ground_sim.plots.common import grid_and_legend, limit_lines, new_figure, save

__all__ = ["tilt_angle_deg", "gimbal_angle_deg", "solution_figures", "plot_guidance_solution", "cases_figures",
           "plot_cases", "SOLUTION_PLOTS"]

SOLUTION_PLOTS = ("thrust", "tilt", "trajectory")


def tilt_angle_deg(X: np.ndarray) -> np.ndarray:
    """Tilt of x_B from the vertical x_I in degrees (Eq. 7), the paper's 'pitch' profile, per node of ``X``."""
    q = X[:, I_Q:I_Q + 4]
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))


def gimbal_angle_deg(U: np.ndarray) -> np.ndarray:
    """Angle between the body-frame thrust T_B and x_B in degrees (Eq. 11 bounds it); 0 where T = 0."""
    n = np.linalg.norm(U, axis=1)
    c = np.divide(U[:, 0], n, out=np.ones_like(n), where=n > 0)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def _bounds(problem):
    if problem is None:
        from gnc import config
        veh, floor, glide = config.load_vehicle(), False, config.load_scenario().glide_slope_deg
    else:
        veh, floor, glide = problem.vehicle, problem.settings.throttle_floor, problem.scenario.glide_slope_deg
    e = veh.engine
    return {"t_max": e.thrust_max_n, "t_min": e.thrust_min_n, "t_floor": e.thrust_vac_min_n if floor else 0.0,
            "gimbal": e.gimbal_max_deg, "tilt": veh.limits.tilt_max_deg, "omega": veh.limits.omega_max_deg_s,
            "glide": glide}


def solution_figures(res, problem=None) -> dict:
    """``{name: Figure}`` for :data:`SOLUTION_PLOTS` of one guidance result.

    Parameters
    ----------
    res : gnc.guidance.scvx.GuidanceResult
        A solution with nodes (``res.X.size > 0``).
    problem : gnc.guidance.problem.GuidanceProblem, optional
        Gives the bounds drawn; default: the shipped vehicle and scenario.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
    """
    b = _bounds(problem)
    t = res.t_s
    figs = {}
    fig, ax = new_figure(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(t, np.linalg.norm(res.U, axis=1) / 1e3, "o-", ms=3, label="|T| (nodes)")
    if res.Gamma is not None:
        ax[0].plot(t, res.Gamma / 1e3, "x", ms=4, label="Gamma (lossless slack)")
    limit_lines(ax[0], b["t_max"] / 1e3, f"T_max {b['t_max'] / 1e3:g} kN")
    limit_lines(ax[0], b["t_min"] / 1e3, f"T_min {b['t_min'] / 1e3:g} kN", colour="tab:orange")
    if b["t_floor"] > 0:
        limit_lines(ax[0], b["t_floor"] / 1e3, f"throttle floor {b['t_floor'] / 1e3:.0f} kN (vacuum)",
                    colour="tab:brown")
    ax[0].set(ylabel="|T| [kN]", title=f"{res.case}: thrust magnitude (Eq. 12)")
    ax[1].plot(t, gimbal_angle_deg(res.U), "o-", ms=3, label="angle of T_B from x_B")
    limit_lines(ax[1], b["gimbal"], f"gimbal limit {b['gimbal']:g} deg (Eq. 11)")
    ax[1].set(xlabel="t [s]", ylabel="gimbal angle [deg]")
    grid_and_legend(ax)
    figs["thrust"] = fig

    fig, ax = new_figure(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(t, tilt_angle_deg(res.X), "o-", ms=3, label="tilt of x_B from vertical")
    limit_lines(ax[0], b["tilt"], f"tilt limit {b['tilt']:g} deg (Eq. 7)")
    ax[0].set(ylabel="tilt [deg]", title=f"{res.case}: tilt from vertical (the paper's pitch)")
    ax[1].plot(t, np.degrees(np.linalg.norm(res.X[:, I_W:I_W + 3], axis=1)), "o-", ms=3, label="|omega_B|")
    limit_lines(ax[1], b["omega"], f"rate limit {b['omega']:g} deg/s (Eq. 8)")
    ax[1].set(xlabel="t [s]", ylabel="|omega_B| [deg/s]")
    grid_and_legend(ax)
    figs["tilt"] = fig

    r = res.X[:, I_R:I_R + 3]
    down = np.hypot(r[:, 1], r[:, 2])
    fig, ax = new_figure(figsize=(6, 5))
    ax.plot(down / 1e3, r[:, 0] / 1e3, "o-", ms=3, label="plan (nodes)")
    d = np.linspace(0.0, max(float(np.max(down)), 1.0), 50)
    ax.plot(d / 1e3, np.tan(np.radians(b["glide"])) * d / 1e3, color="tab:red", ls="--", lw=1,
            label=f"glide-slope limit {b['glide']:g} deg (Eq. 6)")
    ax.plot([0], [0], "k*", ms=10, label="landing site")
    ax.set(xlabel="horizontal distance from the pad [km]", ylabel="altitude x_I [km]", title=f"{res.case}: trajectory")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    figs["trajectory"] = fig
    return figs


def plot_guidance_solution(out: Path, res, problem=None) -> list[Path]:
    """Write ``thrust.png``, ``tilt.png``, ``trajectory.png`` of one solution into ``out``; returns the files."""
    return [save(fig, Path(out) / f"{name}.png") for name, fig in solution_figures(res, problem).items()]


def _dot_panel(ax, sel: list[dict], key: str, best: float, sign: float, label: str) -> None:
    y = np.arange(len(sel))
    for method, marker, colour in (("SCVx", "o", "tab:blue"), ("Lossless", "s", "tab:orange")):
        idx = [i for i, r in enumerate(sel) if r["case"].startswith(method)]
        vals = [sign * ((sel[i][key] if sel[i][key] is not None else np.nan) - best) for i in idx]
        ax.plot(vals, y[idx], marker, color=colour, ls="none", ms=7, label=method)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(y, [r["case"] for r in sel], fontsize=8)
    ax.set_xlabel(label)
    ax.grid(True, axis="x", alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")


def cases_figures(rows: list[dict], results: dict) -> dict:
    """``{name: Figure}``: ``cases_set1``/``cases_set2`` (dot plots of the differences from the best case) and
    ``profiles``.

    Parameters
    ----------
    rows : list of dict
        ``rlv cases`` rows (``case``, ``tof_s``, ``final_mass_kg``; None for a failed solve).
    results : dict
        Case name -> GuidanceResult (for the profiles).

    Returns
    -------
    dict of str to matplotlib.figure.Figure
    """
    figs = {}
    for wset in (1, 2):
        sel = [r for r in rows if r["case"].endswith(str(wset))]
        if not sel:
            continue
        tofs = [r["tof_s"] for r in sel if r["tof_s"] is not None]
        masses = [r["final_mass_kg"] for r in sel if r["final_mass_kg"] is not None]
        fig, ax = new_figure(1, 2, figsize=(11, 0.35 * len(sel) + 2.2), sharey=True)
        if tofs:
            _dot_panel(ax[0], sel, "tof_s", min(tofs), 1.0, f"ToF - best ToF ({min(tofs):.2f} s) [s]")
        if masses:
            _dot_panel(ax[1], sel, "final_mass_kg", max(masses), -1.0,
                       f"best m_f ({max(masses):.1f} kg) - m_f [kg]")
        ax[0].set_title("time of flight: difference from the shortest")
        ax[1].set_title("final mass: shortfall from the heaviest")
        fig.suptitle(f"Weight set {wset} (cf. paper Fig. {3 if wset == 1 else 5})")
        figs[f"cases_set{wset}"] = fig
    fig, axs = new_figure(1, 2, figsize=(12, 4.5))
    b = _bounds(None)
    for name, res in results.items():
        if res.X.size == 0 or not name.endswith("1") and "Time" not in name:
            continue
        style = "-" if name.startswith("SCVx") else "--"
        axs[0].plot(res.t_s, np.linalg.norm(res.U, axis=1) / 1e3, style, label=name)
        axs[1].plot(res.t_s, tilt_angle_deg(res.X), style, label=name)
    limit_lines(axs[0], b["t_max"] / 1e3, f"T_max {b['t_max'] / 1e3:g} kN")
    limit_lines(axs[1], b["tilt"], f"tilt limit {b['tilt']:g} deg")
    axs[0].set(xlabel="t [s]", ylabel="|T| [kN]", title="thrust profiles (cf. Figs. 4, 6a)")
    axs[1].set(xlabel="t [s]", ylabel="tilt from vertical [deg]", title="tilt ('pitch') profiles (cf. Fig. 6b)")
    grid_and_legend(axs, fontsize=6)
    figs["profiles"] = fig
    return figs


def plot_cases(out: Path, rows: list[dict], results: dict) -> list[Path]:
    """Write ``cases_set1.png``, ``cases_set2.png`` and ``profiles.png`` into ``out``; returns the files."""
    return [save(fig, Path(out) / f"{name}.png") for name, fig in cases_figures(rows, results).items()]
