"""Closed loop with the real engine (issue 13): a failed relight seen and retried, the 3-DoF fallback when every
6-DoF plan is refused, and safe mode as a defined landing.  The nominal flight's ignitions (at most 3, never a
refused command, the flight software's count agreeing with the truth engine's) are asserted on the nominal
flight of tests/integration/test_closed_loop.py, flown once there."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flight_sw.fallback import LcvxPlanner
from flight_sw.params import load_fsw
from ground_sim.sil import Fault, SilConfig, run_sil


def _engine_ok(res):
    """The truth engine's count and refusals, and the flight software's own count agreeing with it."""
    ps = res.plant.summary()
    assert ps["engine_ignitions"] <= 3
    assert sum(ps["engine_refused"].values()) == 0, ps["engine_refused"]
    assert res.fsw.controller.ignition.ignitions == ps["engine_ignitions"]
    return ps


def _climb_after(res, t0):
    tr, cols = res.truth, list(res.truth_columns)
    t, vx = tr[:, cols.index("t_s")], tr[:, cols.index("v_x_m_s")]
    return float(np.max(vx[t >= t0]))


def test_failed_relight_is_seen_in_the_mass_and_retried_with_the_reserve():
    def engine_fails_once(cfg, vehicle, initial):
        # p = 0.5 with seed 1: the first relight attempt fails, the second lights (draws 0.11, 0.71)
        return cfg.with_(engine=dataclasses.replace(cfg.engine, ignition_failure_probability=0.5, seed=1)), \
            vehicle, initial
    res = run_sil(SilConfig(fsw=load_fsw().deterministic(), perturb=engine_fails_once))
    s, ps = res.summary, res.plant.summary()
    assert ps["engine_failed_starts"] == 1 and res.fsw.controller.ignition.failed_starts == 1
    assert ps["engine_ignitions"] == 3 == res.fsw.controller.ignition.ignitions
    assert s["ended_by"] == "touchdown" and s["lateral_error_m"] <= 10.0 and s["final_speed_m_s"] <= 2.0


@pytest.mark.slow
def test_every_6dof_plan_refused_flies_the_lcvx_fallback_down_softly():
    p = load_fsw().deterministic()
    p = dataclasses.replace(p, guidance=dataclasses.replace(p.guidance, fallback_case=""))
    res = run_sil(SilConfig(fsw=p, faults=(Fault("guidance_exception", 0.0, 1.0e3),)))
    s = res.summary
    assert s["guidance_updates"] == 0 and res.fsw.fallback.planner.accepted >= 3       # re-planned at the guidance rate
    assert s["ended_by"] == "touchdown", s["end_reason"]
    # the 3-DoF plan with the soft AoA cone and the stopping gate (flight_sw.fallback), flown by the 6-DoF
    # vehicle: soft (measured 1.50 m/s, 0.4 deg; without the cone and the gate 3.6 m/s)
    assert s["final_speed_m_s"] <= 2.0 and s["tilt_at_touchdown_deg"] <= 5.0
    # on the pad, or the terminal phase's defined off-pad response (measured 45 m, "21 m off at 408 m altitude";
    # 0.2 m with the gate at the terminal phase's full thrust share, which crashed envelope points 5 and 9)
    assert s["lateral_error_m"] <= 10.0 or "pad out of reach" in s["safe_reason"], s["safe_reason"]
    _engine_ok(res)


def test_safe_mode_at_altitude_is_a_soft_landing_that_never_climbs():
    """A 1 s sensor outage at 30 s (10 km, 280 m/s): safe mode, latched.  Its defined landing is the
    minimum-landing-error LCvx plan down to the terminal phase -- not a 5 m/s descent from altitude."""
    res = run_sil(SilConfig(case="SCVxTime1", fsw=load_fsw().deterministic(),
                            faults=(Fault("sensor_stale", 30.0, 31.0),)))
    s = res.summary
    t_safe = next(t["t_s"] for t in s["transitions"] if t["to"] == "safe")
    assert 30.0 <= t_safe <= 31.2 and res.fsw.fallback.planner.objective == "landing-error"
    assert s["ended_by"] == "touchdown", s["end_reason"]
    assert s["final_speed_m_s"] <= 2.0 and s["tilt_at_touchdown_deg"] <= 5.0
    assert s["lateral_error_m"] <= 20.0             # the pad is reachable: the plan's landing point is the pad
    assert s["touchdown_time_s"] - t_safe < 80.0    # 10 km in well under 80 s: no hover down from altitude
    assert _climb_after(res, t_safe) <= LcvxPlanner.CLIMB_MAX_M_S      # measured 0.8 m/s (final descent)
    _engine_ok(res)
