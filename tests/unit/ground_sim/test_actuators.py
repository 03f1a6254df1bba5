"""Actuator dynamics and limits (TVC 2nd order, fins 1st order, throttle lag), command clipping."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gnc.config import load_vehicle
from gnc.interfaces import ActuatorCommand
from ground_sim.plant import layout as L
from ground_sim.plant.actuators import simulate_actuators
from ground_sim.plant.params import pack_params
from ground_sim.plant.plant import Plant

from gs_helpers import make_cfg, state

VEH = load_vehicle()
CFG = make_cfg()
P = pack_params(VEH, CFG)
DT = CFG.integrator.dt_s
TVC_LIM, TVC_RATE = math.radians(CFG.actuators.tvc.limit_deg), math.radians(CFG.actuators.tvc.rate_limit_deg_s)
FIN_LIM, FIN_RATE = math.radians(CFG.actuators.fins.limit_deg), math.radians(CFG.actuators.fins.rate_limit_deg_s)


def _cmds(rows):
    c = np.zeros((len(rows), L.NC))
    for i, (t, by, bz, f) in enumerate(rows):
        c[i, L.C_TVAC], c[i, L.C_BY], c[i, L.C_BZ] = t, by, bz
        c[i, L.C_FIN:L.C_FIN + 4] = f
    return c


def test_fin_small_step_is_exact_first_order():
    u = 0.01                       # below the rate limit: 0.01/0.05 = 0.2 rad/s < 80 deg/s
    out, m = simulate_actuators(np.zeros(L.NA), _cmds([(0.0, 0.0, 0.0, (u, -u, 0.0, 0.0))]), 400, P, DT)
    t = np.arange(out.shape[0]) * DT
    tau = CFG.actuators.fins.tau_s
    assert np.allclose(out[:, L.A_FIN], u * (1 - np.exp(-t / tau)), atol=1e-14)
    assert np.allclose(out[:, L.A_FIN + 1], -u * (1 - np.exp(-t / tau)), atol=1e-14)
    assert m[L.M_N_RATE_FIN] == 0


def test_tvc_small_step_is_exact_second_order():
    u = 0.004
    out, m = simulate_actuators(np.zeros(L.NA), _cmds([(0.0, u, 0.0, (0, 0, 0, 0))]), 500, P, DT)
    t = np.arange(out.shape[0]) * DT
    wn, z = CFG.actuators.tvc.wn_rad_s, CFG.actuators.tvc.zeta
    wd = wn * math.sqrt(1 - z * z)
    ref = u * (1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t)))
    assert np.allclose(out[:, L.A_BY], ref, atol=1e-12)
    assert np.max(np.abs(np.diff(out[:, L.A_BY]))) / DT < TVC_RATE  # stayed linear (no rate limiting)
    assert m[L.M_N_RATE_TVC] == 0
    assert np.all(out[:, L.A_BZ] == 0.0)


def test_large_steps_move_at_the_rate_limit():
    out, m = simulate_actuators(np.zeros(L.NA), _cmds([(0.0, TVC_LIM, -TVC_LIM, (FIN_LIM,) * 4)]), 100, P, DT)
    # after the gimbal's short acceleration phase (it starts at rest), both slew at exactly their rate limit
    assert out[50, L.A_BY] - out[30, L.A_BY] == pytest.approx(20 * DT * TVC_RATE, rel=1e-12)
    assert out[50, L.A_BZ] - out[30, L.A_BZ] == pytest.approx(-20 * DT * TVC_RATE, rel=1e-12)
    assert out[50, L.A_BY_DOT] == pytest.approx(TVC_RATE)
    assert out[50, L.A_FIN + 2] == pytest.approx(50 * DT * FIN_RATE, rel=1e-12)
    assert m[L.M_N_RATE_TVC] > 0 and m[L.M_N_RATE_FIN] > 0


angles = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(angles, angles, angles, angles, angles, angles), min_size=1, max_size=12),
       st.integers(min_value=1, max_value=80))
def test_limits_never_exceeded(rows, hold):
    # demands reach the kernel clipped to the position range (as Plant.step does); the dynamics must keep
    # position and rate limits at every fine step, also from an initial state at the stops moving outwards
    rows = [(0.0, float(np.clip(a, -TVC_LIM, TVC_LIM)), float(np.clip(b, -TVC_LIM, TVC_LIM)),
             tuple(float(np.clip(f, -FIN_LIM, FIN_LIM)) for f in fs)) for a, b, *fs in rows]
    act0 = np.zeros(L.NA)
    act0[L.A_BY], act0[L.A_BY_DOT] = TVC_LIM, TVC_RATE
    act0[L.A_FIN] = -FIN_LIM
    out, _ = simulate_actuators(act0, _cmds(rows), hold, P, DT)
    tol = 1e-12
    for i in (L.A_BY, L.A_BZ):
        assert np.max(np.abs(out[:, i])) <= TVC_LIM * (1 + tol)
        assert np.max(np.abs(np.diff(out[:, i]))) <= TVC_RATE * DT * (1 + tol)
        assert np.max(np.abs(out[:, i + 1])) <= TVC_RATE * (1 + tol)
    for k in range(4):
        assert np.max(np.abs(out[:, L.A_FIN + k])) <= FIN_LIM * (1 + tol)
        assert np.max(np.abs(np.diff(out[:, L.A_FIN + k]))) <= FIN_RATE * DT * (1 + tol)


def test_throttle_lag_and_shutdown():
    th = CFG.actuators.throttle
    t_c = 500e3
    out, _ = simulate_actuators(np.zeros(L.NA), _cmds([(t_c, 0, 0, (0,) * 4), (0.0, 0, 0, (0,) * 4)]), 2000, P, DT)
    t = np.arange(2001) * DT
    assert np.allclose(out[:2001, L.A_TVAC], t_c * (1 - np.exp(-t / th.tau_s)), rtol=1e-12, atol=1e-6)
    tail = out[2000:, L.A_TVAC]
    assert tail[-1] == 0.0                                  # cut to zero below the cut-off ...
    k_cut = int(np.argmax(tail == 0.0))
    assert tail[k_cut - 1] >= th.shutdown_cutoff_n          # ... and not before
    assert np.all(np.diff(tail) <= 0)


def test_plant_clips_and_counts_out_of_range_commands():
    # switching limits off: this test is about clipping (the engine's refusals: tests/unit/ground_sim/test_engine.py)
    pl = Plant(state(m=12000.0), make_cfg(gravity="none", engine__min_burn_s=0.0, engine__min_coast_s=0.0), VEH)
    th = pl.config.actuators.throttle
    pl.step(ActuatorCommand(0.0, 5e6, gimbal_y_rad=0.5, gimbal_z_rad=-0.5, fin_rad=(1.0, -1.0, 0.1, 0.0)))
    assert pl.clip_counts == {"thrust": 1, "gimbal_y": 1, "gimbal_z": 1, "fins": 2}
    assert pl._cmd[L.C_TVAC] == th.thrust_vac_max_n
    assert pl._cmd[L.C_BY] == pytest.approx(TVC_LIM) and pl._cmd[L.C_BZ] == pytest.approx(-TVC_LIM)
    pl.step(ActuatorCommand(0.0, 1.0))                # positive but below the minimum throttle
    assert pl._cmd[L.C_TVAC] == th.thrust_vac_min_n and pl.clip_counts["thrust"] == 2
    pl.step(ActuatorCommand(0.0, -10.0))              # negative demand = off
    assert pl._cmd[L.C_TVAC] == 0.0 and pl.clip_counts["thrust"] == 3
    pl.step(ActuatorCommand(0.0, 0.0))                # off is legal
    assert pl.clip_counts["thrust"] == 3
    for _ in range(100):
        pl.step(ActuatorCommand(0.0, 0.0, 0.9, -0.9, (2.0, 2.0, -2.0, -2.0)))
        a = pl.actuator_state()
        assert abs(a["gimbal_y_rad"]) <= TVC_LIM and abs(a["gimbal_z_rad"]) <= TVC_LIM
        assert max(abs(f) for f in a["fin_rad"]) <= FIN_LIM
    assert a["gimbal_y_rad"] == pytest.approx(TVC_LIM) and a["fin_rad"][2] == pytest.approx(-FIN_LIM)


def test_commanded_thrust_reaches_the_vehicle_through_the_lag():
    # engine starts from off: the delivered thrust follows the start transient (startup_tau_s up to 95 % of the
    # demand, t1 = tau_s ln 20), then the throttle lag, so the velocity gain is the integral of both
    cfg = make_cfg(gravity="none")
    pl = Plant(state(m=12000.0), cfg, VEH)
    t_c = 300e3
    pl.run(ActuatorCommand(0.0, t_c), 1.0)
    dt = cfg.integrator.dt_s
    d_thr, d_start = math.exp(-dt / cfg.actuators.throttle.tau_s), math.exp(-dt / cfg.engine.startup_tau_s)
    T, starting, seq = 0.0, True, [0.0]
    for _ in range(int(round(1.0 / dt))):       # the fine-step recurrence; RK4 sees it linear in each step
        T = t_c + (T - t_c) * (d_start if starting else d_thr)
        starting = starting and T < 0.95 * t_c
        seq.append(T)
    impulse = float(np.trapezoid(seq, dx=dt))
    t1 = cfg.engine.startup_tau_s * math.log(20.0)     # continuous start transient: the same within one step
    assert impulse == pytest.approx(t_c * (t1 - 0.95 * cfg.engine.startup_tau_s) + t_c * (
        (1.0 - t1) - 0.05 * cfg.actuators.throttle.tau_s * (1 - math.exp(-(1.0 - t1) / cfg.actuators.throttle.tau_s))),
        abs=t_c * dt)
    m1 = pl.state[L.X_M]
    assert 12000.0 - m1 == pytest.approx(impulse / (VEH.engine.isp_s * 9.80665), rel=1e-6)
    assert pl.state[L.X_V] == pytest.approx(VEH.engine.isp_s * 9.80665 * math.log(12000.0 / m1), rel=1e-6)
