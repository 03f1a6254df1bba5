"""ground_sim.gain_design: linearisation, pole placement, margins, and the gain table it writes."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gnc.config import load_environment, load_vehicle
from gnc.control.params import GainTable, load_control, load_gains
from gnc.frames import quat_from_axis_angle, quat_mul
from gnc.models.dynamics import I_Q, I_W, NX, dynamics, pack_params
from ground_sim import gain_design as design

VEH = load_vehicle()
ENV = load_environment()
CTL = load_control()


def closed_loop_matrix(a, b, tau, kp, ki, kd):
    """Independent state-space closed loop: states [z = int e, theta, omega, u], reference 0."""
    return np.array([
        [0.0, -1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, a, b, 1.0],
        [ki / tau, -kp / tau, -kd / tau, -1.0 / tau],
    ])


@settings(max_examples=40, deadline=None)
@given(st.floats(-2.0, 2.0), st.floats(-0.5, 0.0), st.floats(0.02, 0.08), st.floats(0.5, 4.0),
       st.floats(0.4, 1.0), st.floats(0.1, 0.5))
def test_pole_placement_puts_the_poles_where_asked(a, b, tau, wn, zeta, ratio):
    try:
        kp, ki, kd = design.place_pid(a, b, tau, wn, zeta, ratio)
    except ValueError:
        assert wn * (2 * zeta + ratio) >= 1 / tau - b     # documented refusal: fourth pole unstable
        return
    eig = np.sort_complex(np.linalg.eigvals(closed_loop_matrix(a, b, tau, kp, ki, kd)))
    wanted = [complex(-zeta * wn, wn * math.sqrt(max(0.0, 1 - zeta ** 2))),
              complex(-zeta * wn, -wn * math.sqrt(max(0.0, 1 - zeta ** 2))), complex(-ratio * wn, 0.0)]
    for p in wanted:
        assert np.min(np.abs(eig - p)) < 1e-5 * max(1.0, wn)
    assert np.all(eig.real < 0)


def closed_loop_roots_with_delay(a, b, tau, kp, ki, kd, T, k=1.0):
    """Independent: char. polynomial of the loop with a 2nd-order Pade delay, scaled by the gain k."""
    pn = np.array([T * T / 12.0, -T / 2.0, 1.0])
    pd = np.array([T * T / 12.0, T / 2.0, 1.0])
    den = np.polymul(np.polymul([tau, 1.0], [1.0, -b, -a]), [1.0, 0.0])     # s (tau s + 1)(s^2 - b s - a)
    num = k * np.array([kd, kp, ki])
    return np.roots(np.polyadd(np.polymul(den, pd), np.polymul(num, pn)))


def test_gain_margins_are_where_the_loop_goes_unstable():
    a, b, tau, T = 0.0, 0.0, 0.05, 0.02
    kp, ki, kd = design.place_pid(a, b, tau, 3.0, 0.7, 0.25)
    m = design.loop_margins(a, b, tau, kp, ki, kd, T)
    assert np.max(closed_loop_roots_with_delay(a, b, tau, kp, ki, kd, T).real) < 0
    for key in ("gain_margin_db", "gain_margin_low_db"):
        k = 10 ** (m[key] / 20.0)
        # just inside the margin: stable; just outside: unstable
        inside = 0.97 * k if k > 1 else 1.03 * k
        outside = 1.03 * k if k > 1 else 0.97 * k
        assert np.max(closed_loop_roots_with_delay(a, b, tau, kp, ki, kd, T, inside).real) < 0, key
        assert np.max(closed_loop_roots_with_delay(a, b, tau, kp, ki, kd, T, outside).real) > 0, key
    assert 20 < m["phase_margin_deg"] < 90


def test_no_delay_no_lag_crossing_means_infinite_upper_margin():
    kp, ki, kd = design.place_pid(0.0, 0.0, 0.05, 3.0, 0.7, 0.25)
    assert design.loop_margins(0.0, 0.0, 0.05, kp, ki, kd, 0.0)["gain_margin_db"] == math.inf


def test_phase_margin_of_a_pure_delay_loop():
    """With a delay T the phase margin drops by wc * T (independent: evaluate at the crossover)."""
    a, b, tau = 0.0, 0.0, 0.05
    kp, ki, kd = design.place_pid(a, b, tau, 3.0, 0.7, 0.25)
    m0 = design.loop_margins(a, b, tau, kp, ki, kd, 0.0)
    m1 = design.loop_margins(a, b, tau, kp, ki, kd, 0.05)
    assert m0["phase_margin_deg"] - m1["phase_margin_deg"] == pytest.approx(
        math.degrees(m0["crossover_rad_s"] * 0.05), abs=0.3)


def test_axis_model_matches_finite_differences_of_the_dynamics():
    p = pack_params(VEH, ENV)
    x = np.zeros(NX)
    x[0] = 11000.0
    x[1] = 8000.0
    x[4:7] = [-300.0, 5.0, 60.0]
    x[I_Q:I_Q + 4] = quat_from_axis_angle([0.1, 1.0, 0.3], 2.9)   # roughly engine-first
    u = np.array([80e3, 1e3, -2e3])
    lin = design.axis_model(x, u, VEH.aero.c_ax, p)
    for name, axis, row in (("pitch", 1, I_W + 1), ("yaw", 2, I_W + 2)):
        h = 1e-6
        f = []
        for sgn in (+1, -1):
            xp = x.copy()
            e = np.zeros(3)
            e[axis] = sgn * h
            xp[I_Q:I_Q + 4] = quat_mul(x[I_Q:I_Q + 4], quat_from_axis_angle(e / np.linalg.norm(e), h))
            fv = np.zeros(NX)
            dynamics(xp, u, VEH.aero.c_ax, p, fv)
            f.append(fv[row])
        assert lin[f"a_{name}"] == pytest.approx((f[0] - f[1]) / (2 * h), rel=1e-4, abs=1e-8)


def synthetic_reference(K=20):
    t = np.linspace(0.0, 60.0, K)
    X = np.zeros((K, NX))
    X[:, 0] = np.linspace(14000.0, 8000.0, K)
    X[:, 1] = np.linspace(25000.0, 0.0, K)
    X[:, 4] = np.linspace(-900.0, -5.0, K)
    X[:, I_Q + 3] = 1.0                     # upright, falling engine first
    U = np.zeros((K, 3))
    U[:, 0] = np.r_[np.full(K // 2, 600e3), np.full(K - K // 2, 50e3)]
    return t, X, U


def test_design_writes_a_gain_table_that_loads_back(tmp_path):
    t, X, U = synthetic_reference()
    table, record = design.design_gains(t, X, U, CTL, VEH, ENV)
    out = design.write_gain_table(tmp_path / "g.toml", table, record)
    back = load_gains(out)
    assert back.altitude_m == pytest.approx(table.altitude_m)
    assert back.kp_pitch == pytest.approx(table.kp_pitch)
    assert len(back.altitude_m) == CTL.design.points
    assert record["all_stable"]
    text = out.read_text()
    assert "[design]" in text and f'case = "{CTL.design.case}"' in text and "phase_margin_deg" in text
    # the fins/TVC switch shows up in the schedule: lags differ, hence the gains
    prim = {r["primary"] for r in record["points"]}
    assert prim == {"tvc", "fins"}


def test_low_authority_lowers_the_bandwidth():
    d = CTL.design
    hi = design.design_point(0.0, 0.0, d, True, 0.05, alpha_max=100.0)
    lo = design.design_point(0.0, 0.0, d, True, 0.05, alpha_max=0.3)
    assert lo["wn_rad_s"] < hi["wn_rad_s"]
    assert lo["kp"] * d.authority_error_rad <= 0.3 or lo["wn_rad_s"] * 0.9 < d.wn_min_rad_s


def test_shipped_gain_table_is_the_tools_output():
    g = load_gains(control=CTL)
    # written by the tool, named by the module path it had when it ran
    assert g.source.startswith(("ground_sim.gain_design,", "gnc.control.design,"))
    assert len(g.altitude_m) == CTL.design.points
    assert all(k > 0 for k in g.kp_pitch + g.ki_pitch + g.kd_pitch)


def test_bad_gain_table_is_a_clear_error(tmp_path):
    from gnc.config import ConfigError
    p = tmp_path / "bad.toml"
    p.write_text("[gains]\naltitude_m = [0.0, 1.0]\nkp_pitch = [1.0]\nki_pitch = [1.0, 1.0]\n"
                 "kd_pitch = [1.0, 1.0]\nkp_yaw = [1.0, 1.0]\nki_yaw = [1.0, 1.0]\nkd_yaw = [1.0, 1.0]\n")
    with pytest.raises(ConfigError, match="kp_pitch"):
        load_gains(p)
