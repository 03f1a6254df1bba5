"""Plot smoke test: every figure of ground_sim.plots built from small synthetic data; its axes carry labels,
the limit lines and legends a reader needs, and the geometry rules hold (equal-axis ground track, zoom panel no
wider than the main one, integer histogram counts, differences measured from the best case)."""
from __future__ import annotations

import io
import math
from types import SimpleNamespace

import numpy as np
import pytest

from flight_sw.telemetry import COLUMNS
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NX
from ground_sim.montecarlo.dispersions import Criteria
from ground_sim.plant.plant import TELEMETRY_COLUMNS
from ground_sim.plots.flight import FLIGHT_PLOTS, FlightRecord, default_limits, flight_figures, tilt_deg
from ground_sim.plots.guidance import SOLUTION_PLOTS, cases_figures, solution_figures, tilt_angle_deg
from ground_sim.plots.montecarlo import SIGMA_CONTAINMENT, campaign_figures, covariance_ellipse

TRANSITIONS = [{"t_s": 0.0, "from": "entry", "to": "powered_descent", "reason": "plan"},
               {"t_s": 30.0, "from": "powered_descent", "to": "terminal", "reason": "below 1 km"},
               {"t_s": 40.0, "from": "terminal", "to": "touchdown", "reason": "landed"}]


def _tilted_q(angle_rad):
    """Rotation about y_B by ``angle``: tilt of x_B from x_I equals the angle."""
    return np.column_stack([np.zeros_like(angle_rad), np.sin(angle_rad / 2), np.zeros_like(angle_rad),
                            np.cos(angle_rad / 2)])


def flight_record() -> FlightRecord:
    t = np.linspace(0.0, 40.0, 81)
    s = 1.0 - t / 40.0
    truth = {c: np.zeros_like(t) for c in TELEMETRY_COLUMNS}
    truth.update(t_s=t, r_x_m=5000.0 * s, r_z_m=-3000.0 * s, r_y_m=20.0 * s * np.sin(t), v_x_m_s=-125.0 * s,
                 thrust_net_n=2e5 + 1e5 * s, gimbal_y_rad=np.radians(3.0) * np.sin(t), fin1_rad=0.1 * s)
    q = _tilted_q(np.radians(30.0) * s)
    for i in range(4):
        truth[f"q{i + 1}"] = q[:, i]
    tel = {c: np.zeros_like(t) for c in COLUMNS}
    tel.update(t_s=t, ref_r_x_m=5000.0 * s, ref_r_z_m=-3000.0 * s, ref_v_x_m_s=-120.0 * s,
               thrust_ref_net_n=2e5 + 1e5 * s, thrust_cmd_net_n=2e5 + 1e5 * s)
    return FlightRecord("Synthetic", truth, tel, TRANSITIONS, default_limits())


def _labels(ax) -> list[str]:
    return [ln.get_label() for ln in ax.get_lines()] + [c.get_label() for c in ax.collections]


def _assert_readable(fig, name):
    for ax in fig.axes:
        xlabel = ax.get_xlabel() or any(a.get_xlabel() for a in ax.get_shared_x_axes().get_siblings(ax))
        assert xlabel and ax.get_ylabel(), f"{name}: an axes without axis labels"
        assert ax.get_legend() is not None, f"{name}: an axes without a legend"


def test_tilt_is_the_angle_from_vertical():
    a = np.radians([0.0, 10.0, 45.0, 89.0])
    assert np.allclose(tilt_deg(_tilted_q(a)), np.degrees(a))
    X = np.zeros((4, NX))
    X[:, I_Q:I_Q + 4] = _tilted_q(a)
    assert np.allclose(tilt_angle_deg(X), np.degrees(a))


def test_flight_figures_draw_limits_modes_and_plan():
    figs = flight_figures(flight_record())
    assert set(figs) == set(FLIGHT_PLOTS)
    for name, fig in figs.items():
        _assert_readable(fig, name)
    lim = default_limits()
    defl = figs["deflections"].axes
    gimbal_lines = {ln.get_ydata()[0] for ln in defl[0].get_lines() if len(set(ln.get_ydata())) == 1}
    assert {lim.gimbal_cmd_deg, -lim.gimbal_cmd_deg} <= gimbal_lines
    assert any("limit" in lab for lab in _labels(defl[1]))
    for ax in defl + figs["thrust"].axes + figs["attitude"].axes:    # a vertical line at every mode change
        vlines = {ln.get_xdata()[0] for ln in ax.get_lines() if len(set(np.atleast_1d(ln.get_xdata()))) == 1}
        assert {tr["t_s"] for tr in TRANSITIONS} <= vlines
    th = _labels(figs["thrust"].axes[0])
    assert any(lab.startswith("T_max") for lab in th) and any("threshold" in lab for lab in th)
    att = figs["attitude"].axes
    assert "tilt" in att[0].get_ylabel() and "pitch" not in att[0].get_ylabel()
    assert any("tilt limit" in lab for lab in _labels(att[0]))
    traj = figs["trajectory"].axes
    for ax in traj:
        labs = _labels(ax)
        assert any(lab.startswith("flown") for lab in labs) and any(lab.startswith("plan") for lab in labs)
    for ax in traj[1:]:                                              # ground tracks on equal axes
        assert ax.get_aspect() == 1.0


def test_solution_figures_draw_bounds():
    K = 6
    X = np.zeros((K, NX))
    X[:, I_M] = np.linspace(14000, 9000, K)
    X[:, I_R] = np.linspace(5000, 0, K)
    X[:, I_R + 2] = np.linspace(-2000, 0, K)
    X[:, I_V] = np.linspace(-200, 0, K)
    X[:, I_Q:I_Q + 4] = _tilted_q(np.linspace(0.5, 0.0, K))
    X[:, I_W + 1] = 0.01
    U = np.column_stack([np.linspace(1e5, 5e5, K), np.full(K, 1e4), np.zeros(K)])
    res = SimpleNamespace(case="SCVxTime1", t_s=np.linspace(0, 30, K), X=X, U=U, Gamma=np.linalg.norm(U, axis=1))
    figs = solution_figures(res)
    assert set(figs) == set(SOLUTION_PLOTS)
    for name, fig in figs.items():
        _assert_readable(fig, name)
    labs = _labels(figs["thrust"].axes[0])
    assert any(lab.startswith("T_max") for lab in labs) and any(lab.startswith("T_min") for lab in labs)
    assert any("gimbal limit" in lab for lab in _labels(figs["thrust"].axes[1]))
    assert any("tilt limit" in lab for lab in _labels(figs["tilt"].axes[0]))
    assert any("glide-slope" in lab for lab in _labels(figs["trajectory"].axes[0]))


def test_cases_dot_plots_show_differences_from_the_best_case():
    rows = [{"case": n, "tof_s": tof, "final_mass_kg": m} for n, tof, m in (
        ("SCVxTime1", 61.33, 8334.9), ("SCVxMass1", 61.85, 8313.8), ("LosslessTime1", 61.38, 8333.2),
        ("LosslessMass1", 61.84, 8314.0), ("SCVxTime2", 58.78, 8231.0), ("LosslessTime2", None, None))]
    figs = cases_figures(rows, {})
    assert {"cases_set1", "cases_set2", "profiles"} <= set(figs)
    tof_ax, mass_ax = figs["cases_set1"].axes
    assert tof_ax is not mass_ax and "ToF" in tof_ax.get_xlabel() and "m_f" in mass_ax.get_xlabel()
    for ax in (tof_ax, mass_ax):
        xs = np.concatenate([ln.get_xdata() for ln in ax.get_lines() if ln.get_label() in ("SCVx", "Lossless")])
        xs = xs[np.isfinite(xs)]
        assert xs.min() == pytest.approx(0.0) and xs.min() >= 0.0      # the best case sits at 0
        assert {t.get_text() for t in ax.get_legend().get_texts()} == {"SCVx", "Lossless"}
    xs = np.concatenate([ln.get_xdata() for ln in tof_ax.get_lines() if ln.get_label() in ("SCVx", "Lossless")])
    assert np.nanmax(xs) == pytest.approx(61.85 - 61.33)                # 0.52 s, visible on its own axis


def campaign_rows(n=60, seed=3):
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        y, z = rng.normal([2.0, -1.0], [4.0, 1.5])
        touchdown = i % 15 != 0
        rows.append({"index": i, "status": "ok", "event": "touchdown" if touchdown else "time_limit",
                     "success": touchdown and math.hypot(y, z) < 10, "final_r_y_m": y, "final_r_z_m": z,
                     "lateral_error_m": math.hypot(y, z) if i != 7 else 900.0, "final_speed_m_s": abs(rng.normal(1, .5)),
                     "final_mass_kg": rng.normal(7500, 30), "tilt_at_touchdown_deg": abs(rng.normal(1, 1)),
                     "rate_at_touchdown_deg_s": abs(rng.normal(1, 1)),
                     "criteria_missed": "" if touchdown else "no_touchdown"})
    return rows


def test_covariance_ellipse_matches_the_sample_covariance():
    rng = np.random.default_rng(0)
    C = np.array([[4.0, 1.2], [1.2, 1.0]])
    p = rng.multivariate_normal([1.0, -2.0], C, size=4000)
    e = covariance_ellipse(p, 2.0)
    d = e - p.mean(axis=0)
    m = np.einsum("ij,jk,ik->i", d, np.linalg.inv(np.cov(p.T)), d)      # Mahalanobis^2 on the boundary = k^2
    assert np.allclose(m, 4.0)
    inside = np.einsum("ij,jk,ik->i", p - p.mean(0), np.linalg.inv(np.cov(p.T)), p - p.mean(0)) <= 4.0
    assert abs(inside.mean() - SIGMA_CONTAINMENT[2]) < 0.02


def test_campaign_figures_ellipses_zoom_and_integer_histograms():
    crit = Criteria(lateral_error_max_m=10.0)
    figs = campaign_figures(campaign_rows(), crit)
    disp, hist = figs["landing_dispersion"], figs["histograms"]
    main, zoom = disp.axes
    labs = _labels(main)
    assert sum("sigma ellipse" in lab for lab in labs) == 3 and any("criterion" in lab for lab in labs)
    assert main.get_legend() is not None and main.get_xlabel() and zoom.get_ylabel()
    disp.savefig(io.BytesIO(), format="png")                          # lay out, then compare the panels
    assert zoom.get_position().width <= main.get_position().width + 1e-9
    assert zoom.get_aspect() == 1.0 and main.get_aspect() == 1.0
    keys = ("lateral error", "speed", "tilt", "omega")
    axes = hist.axes
    for k in keys:
        ax = next(a for a in axes if k in a.get_xlabel())
        assert any(lab.startswith("criterion") for lab in _labels(ax)), k
    for ax in axes:
        assert ax.get_xlabel() and ax.get_ylabel() and ax.get_legend() is not None
    for ax in axes[:5]:
        ticks = ax.yaxis.get_major_locator()()
        assert np.allclose(ticks, np.round(ticks)), ax.get_xlabel()
        counts = [p.get_height() for p in ax.patches]
        assert all(float(c).is_integer() for c in counts)
    lat = next(a for a in axes if "lateral" in a.get_xlabel())
    assert "1 runs beyond" in lat.get_title()                         # the 900 m outlier is counted, not lost
