"""Closed loop (ground_sim.sil, ``rlv sim``): the real plant and the flight software on one simulated clock.

Asserted for the nominal flight of ``rlv sim`` (its default case LosslessTime2, drag model, no wind) and for
the paper's other three minimum-time cases (Figure 7): the issue's goal (10 m, 2 m/s, the final mass within 3 %
of the last accepted plan's prediction), a touchdown upright, the flight software declaring the landing
(engine off) once the vehicle rests on the pad, and plans the engine can fly (issue 13: at most 3 ignitions,
the engine never held at its floor above the plan's demand but for the ramps into and out of a coast).
"""
import functools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ground_sim.sil import Fault, SilConfig, run_sil

ROOT = Path(__file__).resolve().parents[2]
REQUIRED = ("case", "aero", "final_mass_kg", "lateral_error_m", "final_speed_m_s", "touchdown_time_s",
            "guidance_updates", "guidance_rejected", "cycle_slips", "ended_by")


def rlv(*args):
    return subprocess.run([sys.executable, "-m", "ground_sim.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


#: the issue-4 goal: final mass within 3 % of the last accepted plan's prediction
MASS_VS_PLAN_PCT = 3.0
#: flights known to miss that goal (strict xfail, so a fix shows as XPASS).  Not the engine any more: with plans
#: the engine can fly (flight_sw.engine_plan, issue 13; before: nominal 3.18 %, SCVxTime2 3.73 %) the flown mass
#: at the hand-over to the terminal phase is within 0.1 % of the last plan's; the rest of the gap is the
#: terminal phase's longer landing burn (gnc.control.terminal), typically a quarter more propellant than the plan's.
MASS_GOAL_MISSED = {"SCVxTime2": "3.06 % measured"}
#: seconds of powered descent the engine may be held at its floor above the demand (plan + tracking feedback):
#: the FOH ramps into and out of a planned coast and the feedback's brief dips under the floor (the nominal
#: flight: 12.5 s with the paper's T ~ 0 coasts, 0.2 s with explicit ones; SCVxTime2 2.5 s = 1.1 s of coast
#: ramps + 1.4 s of feedback under the floor before its terminal hand-over, numpy 2.4.6 / clarabel 0.11.1)
FLOOR_ABOVE_PLAN_MAX_S = 3.0


def floor_above_plan_s(mode, thrust_ref_n, thrust_cmd_n, dt_s=0.1) -> float:
    """Seconds of powered descent (mode 1) in telemetry where the command exceeds the reference by more than
    2 kN: the engine raised to its floor because the plan asked for less."""
    return float(np.count_nonzero((mode == 1) & (thrust_cmd_n > thrust_ref_n + 2e3)) * dt_s)


@pytest.fixture(scope="module")
def nominal_flight(tmp_path_factory):
    """``rlv sim --deterministic --json --out DIR``, flown once for the tests of this module."""
    out = tmp_path_factory.mktemp("sim") / "sim"
    p = rlv("sim", "--deterministic", "--json", "--out", str(out))
    assert p.returncode == 0, p.stderr
    return out, json.loads(p.stdout)


@functools.lru_cache(maxsize=None)
def minimum_time_flight(case: str) -> dict:
    """Summary of Figure 7's ``case`` flown deterministically (iteration-capped guidance, worst-case latency)."""
    from flight_sw.params import load_fsw
    res = run_sil(SilConfig(case=case, fsw=load_fsw().deterministic()))
    tm = res.fsw.telemetry
    return {**res.summary, "floor_above_plan_s": floor_above_plan_s(
        tm.column("mode"), tm.column("thrust_ref_net_n"), tm.column("thrust_cmd_net_n"))}


def test_nominal_closed_loop_flight_lands(nominal_flight):
    out, s = nominal_flight
    assert set(REQUIRED) <= set(s)
    assert s["ended_by"] == "touchdown" and s["final_mode"] == "touchdown"
    assert s["lateral_error_m"] <= 10.0
    assert s["final_speed_m_s"] <= 2.0
    assert s["tilt_at_touchdown_deg"] < 8.0
    assert s["final_mass_kg"] > 2750.0
    assert s["guidance_updates"] >= 3 and s["task_errors"] == {}
    assert [t["to"] for t in s["transitions"]] == ["powered_descent", "terminal", "touchdown"]
    # artefacts: 10 Hz telemetry, truth, plots
    for name in ("telemetry.csv", "truth.csv", "summary.json", "events.json", "trajectory.png",
                 "altitude_velocity.png", "deflections.png", "thrust.png", "attitude.png", "report.html"):
        assert (out / name).stat().st_size > 0, name
    tel = np.genfromtxt(out / "telemetry.csv", delimiter=",", names=True)
    assert np.allclose(np.diff(tel["t_s"]), 0.1)
    # the flight software declares the landing (at rest on the pad, engine off) within its confirmation time
    landed_s = s["landed_detected_after_s"]
    assert landed_s is not None and landed_s <= 1.5
    assert s["touchdown_time_s"] - 0.1 <= tel["t_s"][-1] <= s["touchdown_time_s"] + landed_s + 0.1
    # the plan was followed: during powered descent the flown altitude stays near the reference
    pd = tel["mode"] == 1
    assert np.max(np.abs(tel["r_x_m"][pd] - tel["ref_r_x_m"][pd])) < 300.0


@pytest.mark.parametrize("case", ["SCVxTime1", "LosslessTime1", "SCVxTime2"])
def test_minimum_time_cases_land_within_the_goal(case):
    """Figure 7's other rows: 10 m, 2 m/s, upright."""
    s = minimum_time_flight(case)
    assert s["ended_by"] == "touchdown" and s["final_mode"] == "touchdown", s["end_reason"]
    assert s["lateral_error_m"] <= 10.0 and s["final_speed_m_s"] <= 2.0
    assert s["tilt_at_touchdown_deg"] < 8.0


@pytest.mark.parametrize("flight", [
    pytest.param(f, marks=pytest.mark.xfail(reason=f"known miss, issue 13: {MASS_GOAL_MISSED[f]}", strict=True))
    if f in MASS_GOAL_MISSED else f
    for f in ("nominal", "SCVxTime1", "LosslessTime1", "SCVxTime2")])
def test_final_mass_within_3_pct_of_the_last_plan(flight, nominal_flight):
    """The issue-4 mass goal, per flight (the same flights as the landing tests above, flown once)."""
    s = nominal_flight[1] if flight == "nominal" else minimum_time_flight(flight)
    assert abs(s["final_mass_error_pct"]) <= MASS_VS_PLAN_PCT


@pytest.mark.parametrize("flight", ["nominal", "SCVxTime1", "LosslessTime1", "SCVxTime2"])
def test_the_engine_flies_the_plans(flight, nominal_flight):
    """Issue 13: at most 3 ignitions, and the plans respect the floor while lit (coasts are explicit), so the
    engine is not held at its floor above the plan's demand but for the ramps of a coast."""
    if flight == "nominal":
        s = nominal_flight[1]
        tel = np.genfromtxt(nominal_flight[0] / "telemetry.csv", delimiter=",", names=True)
        held = floor_above_plan_s(tel["mode"], tel["thrust_ref_net_n"], tel["thrust_cmd_net_n"])
    else:
        s = minimum_time_flight(flight)
        held = s["floor_above_plan_s"]
    assert 1 <= s["engine_ignitions"] <= 3 and sum(s["engine_refused"].values()) == 0
    # the flight software counts the ignitions the truth engine saw (it never asks for one it has not got)
    assert s["fsw_engine_ignitions"] == s["engine_ignitions"]
    assert held <= FLOOR_ABOVE_PLAN_MAX_S


def test_injected_faults_get_their_defined_responses():
    faults = (Fault("guidance_exception", 9.0, 11.0), Fault("guidance_nonfinite", 19.0, 21.0),
              Fault("sensor_nan", 25.0, 25.04))
    s = run_sil(SilConfig(case="SCVxTime1", faults=faults)).summary
    assert s["rejections"].get("exception") == 1          # the request at 10 s raised: previous plan kept
    assert s["rejections"].get("non-finite") == 1         # the plan requested at 20 s had NaNs: rejected
    assert s["faults"].get("sensor-nan") == 5              # 5 corrupted ticks, last command held
    assert s["final_mode"] == "touchdown" and s["ended_by"] == "touchdown"
    assert s["lateral_error_m"] <= 10.0 and s["final_speed_m_s"] <= 2.5
    assert s["task_errors"] == {}


def test_long_sensor_outage_enters_safe_mode_and_the_loop_goes_on():
    s = run_sil(SilConfig(case="SCVxTime1", t_max_s=40.0, faults=(Fault("sensor_stale", 30.0, 31.0),))).summary
    assert s["final_mode"] == "safe"
    assert any(t["to"] == "safe" and "sensor" in t["reason"] for t in s["transitions"])
    assert s["faults"]["sensor-stale-flag"] >= 90
    assert s["ended_by"] == "time_limit" and s["task_errors"] == {}


def test_bad_scenario_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(ROOT / "gnc/data/scenario_table2.toml").read_text().replace("mass_kg = 14000.0",
                                                                                      "mass_kg = 2000.0"))
    p = rlv("sim", "--scenario", str(bad), "--json")
    assert p.returncode == 2
    assert "mass" in p.stderr and "Traceback" not in p.stderr


def test_impossible_scenario_gets_the_safe_response(tmp_path):
    """50 kg of propellant for a 25 km re-entry: no plan exists; the flight software must go safe, not crash."""
    sc = tmp_path / "impossible.toml"
    sc.write_text(Path(ROOT / "gnc/data/scenario_table2.toml").read_text().replace("mass_kg = 14000.0",
                                                                                     "mass_kg = 2800.0")
                  + "\n[sil]\nt_max_s = 20.0\n")
    p = rlv("sim", "--scenario", str(sc), "--case", "SCVxTime1", "--json")
    assert p.returncode == 1, p.stderr
    s = json.loads(p.stdout)
    assert s["guidance_updates"] == 0 and s["guidance_rejected"] >= 1
    assert s["final_mode"] == "safe" and s["ended_by"] != "touchdown"
    assert s["transitions"][0]["to"] == "safe" and "initial plan rejected" in s["transitions"][0]["reason"]
    assert s["task_errors"] == {}
