"""flight_sw.fsw: the whole flight software on a fake clock and a guidance double (no plant needed).

Bad input of every kind gets its defined response and a counted fault; the loop never raises."""
import dataclasses
import math

import numpy as np
import pytest

from flight_sw.fsw import FlightSoftware
from flight_sw.modes import Mode
from flight_sw.params import load_fsw
from flight_sw.telemetry import COLUMNS
from fsw_doubles import FakeClock, FakeGuidance, fsw_params, sensor
from gnc.interfaces import ActuatorCommand, SensorData


def make(script=(), compute_s=0.5, params=None, fallback="raise"):
    """FSW on guidance doubles; the backup guidance of the initial plan answers ``fallback`` every time."""
    clk = FakeClock()
    g = FakeGuidance(clk, compute_s=compute_s, script=script)
    f = FlightSoftware(params or fsw_params(), solver=g, clock=clk,
                       fallback_solver=FakeGuidance(clk, compute_s=compute_s, default=fallback))
    return f, g, clk


def fly(f, n, make_sensor=None):
    """Feed ``n`` ticks of a frozen vehicle state (a TEST DOUBLE of the plant); returns the commands."""
    out = []
    for _ in range(n):
        t = f.t_s
        s = make_sensor(t) if make_sensor else sensor(t=t)
        out.append(f.step(s))
    return out


def test_nominal_start_follows_the_first_plan():
    f, g, clk = make()
    cmds = fly(f, 50)
    assert f.mode == Mode.POWERED_DESCENT and f.store.activated == 1
    assert all(isinstance(c, ActuatorCommand) for c in cmds)
    assert cmds[-1].thrust_n > 0 and all(math.isfinite(c.gimbal_y_rad) for c in cmds)
    assert g.calls[0].budget_s == f.params.guidance.initial_budget_s and not g.calls[0].q0_fixed


def test_replans_every_ten_seconds_and_telemetry_at_ten_hz():
    f, g, clk = make()
    fly(f, 2500)                                              # 25 s
    assert len(g.calls) == 3                                  # t = 0 (initial), 10, 20
    assert [c.warm for c in g.calls] == [False, True, True]
    assert f.telemetry.n == 250
    t = f.telemetry.column("t_s")
    assert np.allclose(np.diff(t), 0.1) and t[0] == 0.0
    # the plan requested at 10 s is active from 13 s (worst-case latency 3 s)
    assert [e["t_s"] for e in f.events if e["event"] == "plan-activated"] == [13.0, 23.0]
    assert f.telemetry.data.shape[1] == len(COLUMNS)


def test_failing_guidance_keeps_the_previous_plan():
    f, g, clk = make(script=["ok", "raise", "nan"])
    fly(f, 2500)
    assert f.store.activated == 1 and f.store.active.t0_s == 0.0
    assert f.store.rejections == {"exception": 1, "non-finite": 1}
    assert f.mode == Mode.POWERED_DESCENT


def test_no_initial_6dof_plan_flies_the_lcvx_fallback_from_the_first_tick():
    f, g, clk = make(script=["raise"])
    g.default = "raise"
    cmds = fly(f, 700)
    assert f.mode == Mode.POWERED_DESCENT and f.fallback.flying == "lcvx" and f.fallback_requests == 1
    assert [e for e in f.events if e["event"] == "fallback-lcvx"][0]["t_s"] == 0.0
    assert f.fallback.planner.table.t0_s == 0.0 and cmds[-1].thrust_n > 0


def test_no_plan_at_all_is_safe_from_the_first_tick(monkeypatch):
    import flight_sw.fallback as fb
    from gnc.guidance.lcvx import LcvxSolution
    def no_plan(prob, objective="fuel", **kw):
        e = np.zeros((0, 3))
        return LcvxSolution("infeasible", "no feasible final time", objective, np.zeros(0), e, e, np.zeros(0), e,
                            np.zeros(0))
    monkeypatch.setattr(fb, "solve_lcvx", no_plan)
    f, g, clk = make(script=["raise"])
    g.default = "raise"
    cmds = fly(f, 700)
    assert f.mode == Mode.SAFE and "initial plan rejected" in f.modes.safe_reason
    assert "no fallback plan (no feasible final time)" in f.modes.safe_reason and f.fallback_requests == 1
    assert f.fallback.planner.failures["infeasible"] >= 2      # the fuel plan, then safe mode's landing plan
    assert cmds[-1].thrust_n > 0                             # the terminal phase still flies the vehicle


def test_a_rejected_initial_plan_is_solved_again_by_the_backup_case():
    f, g, clk = make(script=["not-converged"], fallback="ok")
    fly(f, 1)
    assert f.mode == Mode.POWERED_DESCENT and f.store.activated == 1 and f.fallback_requests == 1
    assert f.store.rejections == {"not-converged": 1}
    assert [e["event"] for e in f.events[:3]] == ["plan-rejected", "fallback-guidance", "plan-accepted"]
    fly(f, 1100)                                              # re-plans: the primary case, warm-started
    assert len(g.calls) >= 2 and g.calls[-1].warm and f.fallback_requests == 1


def test_without_a_backup_case_a_rejected_initial_plan_flies_the_lcvx_fallback():
    f, g, clk = make(script=["not-converged"], fallback="ok", params=fsw_params(fallback_case=""))
    fly(f, 1)
    assert f.mode == Mode.POWERED_DESCENT and f.fallback.flying == "lcvx" and f.fallback_requests == 0


def test_entry_timeout_without_a_plan_goes_safe():
    f, g, clk = make(params=fsw_params(entry_timeout_s=5.0, initial_latency_s=100.0))   # plan "arrives" late
    fly(f, 700)
    assert f.mode == Mode.SAFE and "no accepted plan" in f.modes.safe_reason


@pytest.mark.parametrize("bad", ["nan", "stale-flag", "old", "shape", "garbage", "none", "quaternion"])
def test_bad_sensor_samples_hold_the_last_command_then_go_safe(bad):
    f, g, clk = make()
    good = fly(f, 100)
    last = good[-1]

    def corrupt(t):
        a = sensor(t=t).to_array()
        if bad == "nan":
            a[3] = np.nan
            return a
        if bad == "stale-flag":
            return sensor(t=t, valid=False)
        if bad == "old":
            return sensor(t=t - 1.0)
        if bad == "shape":
            return a[:10]
        if bad == "garbage":
            return "not a sensor sample"
        if bad == "none":
            return None
        a[8:12] = [0.0, 0.0, 0.0, 2.0]
        return a
    limit = f.params.sensors.stale_limit_ticks
    held = fly(f, limit, make_sensor=corrupt)
    assert f.mode == Mode.POWERED_DESCENT
    for c in held:                                            # last command held (time stamp moves on)
        assert (c.thrust_n, c.gimbal_y_rad, c.gimbal_z_rad, c.fin_rad) == \
            (last.thrust_n, last.gimbal_y_rad, last.gimbal_z_rad, last.fin_rad)
    after = fly(f, 5, make_sensor=corrupt)
    assert f.mode == Mode.SAFE and "sensor" in f.modes.safe_reason
    assert after[-1].gimbal_y_rad == 0.0 and after[-1].fin_rad == (0.0, 0.0, 0.0, 0.0)
    assert sum(v for k, v in f.faults.items() if k.startswith("sensor")) == limit + 5


def test_a_lost_sample_at_the_guidance_tick_plans_from_the_last_good_one():
    f, g, clk = make()
    n = int(round(10.0 / f.tick_s))                              # the first re-plan is due at t = 10 s
    fly(f, n - 2)
    fly(f, 3, make_sensor=lambda t: sensor(t=t, valid=False))    # t = 9.98 .. 10.00 s lost
    assert len(g.calls) == 2 and f.guidance_from_last_good == 1
    info = f.worker.last_info
    assert info.request_t_s == pytest.approx(10.0 - 3 * f.tick_s)   # the time tag of the sample it used
    assert np.allclose(g.calls[-1].x0, f._good[1:15]) and f.worker.skipped.get("sensor", 0) == 0


def test_a_single_dropout_does_not_trip_safe_mode():
    f, g, clk = make()
    fly(f, 100)
    fly(f, 1, make_sensor=lambda t: sensor(t=t, valid=False))
    fly(f, 100)
    assert f.mode == Mode.POWERED_DESCENT and f.faults["sensor-stale-flag"] == 1


def test_control_overrun_is_a_counted_fault():
    f, g, clk = make()
    fly(f, 10)
    ctl_task = f.scheduler.tasks[0]
    orig = ctl_task.func

    def slow(k):
        orig(k)
        clk.advance(0.02)                                      # 20 ms > 4 ms budget and > 10 ms tick
    ctl_task.func = slow
    fly(f, 7)
    assert f.faults["control-overrun"] == 7 and ctl_task.overruns == 7
    assert f.scheduler.cycle_slips == 7


def test_terminal_mode_below_its_altitude():
    f, g, clk = make()
    fly(f, 10)
    fly(f, 5, make_sensor=lambda t: sensor(t=t, h=450.0, v=(-150.0, 0.0, 10.0), m=8000.0))
    assert f.mode == Mode.TERMINAL
    assert [tr["to"] for tr in f.modes.log()] == ["powered_descent", "terminal"]


def test_landed_only_when_at_rest_near_the_pad():
    """A biased navigated altitude at or below 0 while still descending must not cut the engine; at rest
    near the pad for landed_confirm_s it does (engine off, latched)."""
    f, g, clk = make()
    fly(f, 10)
    fly(f, 5, make_sensor=lambda t: sensor(t=t, h=450.0, v=(-150.0, 0.0, 10.0), m=8000.0))
    assert f.mode == Mode.TERMINAL
    cmds = fly(f, 200, make_sensor=lambda t: sensor(t=t, h=-2.0, v=(-1.5, 0.0, 0.0), m=7000.0))
    assert f.mode == Mode.TERMINAL and cmds[-1].thrust_n > 0.0
    mp = f.params.modes
    n_confirm = round(mp.landed_confirm_s / f.tick_s)
    rest = lambda t: sensor(t=t, h=mp.touchdown_altitude_m - 1.0, v=(-0.05, 0.0, 0.01), m=7000.0)
    fly(f, n_confirm - 2, make_sensor=rest)                    # at rest, not yet confirmed ...
    fly(f, 1, make_sensor=lambda t: sensor(t=t, h=1.0, v=(-1.5, 0.0, 0.0), m=7000.0))   # ... moving again
    fly(f, n_confirm - 1, make_sensor=rest)
    assert f.mode == Mode.TERMINAL
    cmds = fly(f, 1, make_sensor=rest)
    assert f.mode == Mode.TOUCHDOWN and cmds[-1].thrust_n == 0.0
    assert f.modes.log()[-1]["reason"].startswith("landed")
    fly(f, 10, make_sensor=lambda t: sensor(t=t, h=50.0, v=(-1.5, 0.0, 0.0), m=7000.0))
    assert f.mode == Mode.TOUCHDOWN                             # latched


@pytest.mark.parametrize("rate", [500.0, 1000.0])
def test_fast_control_rates(rate):
    p = load_fsw()
    sp = dataclasses.replace(p.scheduler, base_rate_hz=rate, control_rate_hz=rate)
    p = dataclasses.replace(p, scheduler=sp)
    p.validate()
    f, g, clk = make(params=p)
    for _ in range(int(rate)):                                 # one second
        f.step(sensor(t=f.t_s))
    assert f.scheduler.task("control").runs == int(rate) and f.telemetry.n == 10
    assert f.controller.dt_s == 1.0 / rate


def test_bad_parameters_are_clear_errors(tmp_path):
    from gnc.config import ConfigError
    src = (load_fsw.__globals__["fsw_path"]()).read_text()
    p = tmp_path / "f.toml"
    p.write_text(src.replace("telemetry_rate_hz = 10.0", "telemetry_rate_hz = 7.0"))
    with pytest.raises(ConfigError, match="telemetry_rate_hz"):
        load_fsw(p)
    p.write_text(src.replace('latency = "worst_case"', 'latency = "whenever"'))
    with pytest.raises(ConfigError, match="latency"):
        load_fsw(p)
    p.write_text(src.replace('fallback_case = "LosslessTime1"', 'fallback_case = "LosslessTime9"'))
    with pytest.raises(ConfigError, match="fallback_case.*LosslessTime9"):
        load_fsw(p)
