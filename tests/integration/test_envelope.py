"""``rlv envelope`` end to end on a tiny grid: solves, records, resumes, summarises, plots; one closed-loop point."""
from __future__ import annotations

import json

import numpy as np
import pytest

from ground_sim.cli import main
from ground_sim.envelope import EnvelopeSpec, load_grid, run_envelope
from ground_sim.montecarlo.store import read_table

TINY = """[envelope]
name = "tiny"
points = 2
seed = 3
[envelope.ranges]
altitude_m = [-1000.0, 1000.0]
downrange_m = [-1000.0, 1000.0]
cross_range_m = [-3000.0, 3000.0]
"""


@pytest.fixture(scope="module")
def tiny_grid(tmp_path_factory):
    f = tmp_path_factory.mktemp("grid") / "tiny.toml"
    f.write_text(TINY)
    return f


def test_lcvx_envelope_records_summarises_and_resumes(tiny_grid, tmp_path):
    spec = EnvelopeSpec(grid=load_grid(tiny_grid), cases=("SCVxTime1",), planner="lcvx", nodes=20)
    res = run_envelope(spec, tmp_path, workers=0, progress=None)
    rows = read_table(tmp_path / "points.csv")
    assert len(rows) == 3 and sorted(r["index"] for r in rows) == [0, 1, 2]
    for r in rows:
        assert r["planner"] == "lcvx" and r["case"] == "SCVxTime1"
        assert r["status"] == "converged", r.get("message")
        assert r["passes_check"] is True and r["defect_position_m"] <= 5.0
        assert 12000.0 <= r["in.mass_kg"] <= 14000.0 and r["final_mass_kg"] < r["in.mass_kg"]
    summ = json.loads((tmp_path / "summary.json").read_text())
    case = summ["cases"]["SCVxTime1"]
    assert case["converged"] == sum(r["converged"] for r in rows) and case["converged_fraction"] == 1.0
    assert (tmp_path / "envelope_map.png").stat().st_size > 0
    assert json.loads((tmp_path / "manifest.json").read_text())["grid_digest"] == spec.grid.digest()
    # resume: nothing left to do, the same rows
    again = run_envelope(spec, tmp_path, workers=0, resume=True, progress=None)
    assert len(again.rows) == 3 and again.summary["cases"] == res.summary["cases"]


def test_scvx_envelope_via_the_cli(tiny_grid, tmp_path, capsys):
    rc = main(["envelope", "--grid", str(tiny_grid), "--case", "SCVxTime1", "--nodes", "12", "--workers", "0",
               "--json", "--out", str(tmp_path)])
    summ = json.loads(capsys.readouterr().out)
    rows = read_table(tmp_path / "points.csv")
    case = summ["cases"]["SCVxTime1"]
    assert case["recorded"] == 3 and case["converged"] == sum(bool(r["converged"]) for r in rows)
    assert rc == (0 if case["converged"] == 3 else 1)
    for r in rows:
        assert r["status"] in ("converged", "max-iterations", "budget-exceeded", "solver-failed")
        assert r["iterations"] >= 1 and np.isfinite(r["solve_time_s"])
        if r["converged"]:
            assert r["passes_check"] == (r["defect_position_m"] <= 5.0 and r["defect_velocity_m_s"] <= 1.0
                                         and r["defect_mass_kg"] <= 5.0)


def test_resume_of_another_envelope_is_refused(tiny_grid, tmp_path, capsys):
    args = ["envelope", "--grid", str(tiny_grid), "--case", "SCVxTime1", "--planner", "lcvx", "--nodes", "10",
            "--workers", "0", "--out", str(tmp_path)]
    assert main(args) == 0
    assert main(args) == 2                                            # the directory holds one already
    assert main(args[:-2] + ["--nodes", "11", "--out", str(tmp_path), "--resume"]) == 2
    assert "different envelope" in capsys.readouterr().err


@pytest.mark.slow
def test_closed_loop_point(tmp_path):
    """Table 2 itself flown through the SIL: lands within 10 m / 2 m/s (or ends safe with its reason)."""
    g = load_grid()
    spec = EnvelopeSpec(grid=g.__class__(name="nominal", points=1, include_nominal=True, ranges=g.ranges),
                        cases=("SCVxTime1",), closed_loop=True)
    res = run_envelope(spec, tmp_path, workers=0, progress=None, plots=False)
    r = next(r for r in res.rows if r["point"] == 0)
    assert r["ended_by"] in ("touchdown", "time limit") or r["status"] == "safe"
    if r["landed"]:
        assert r["lateral_error_m"] <= 10.0 and r["final_speed_m_s"] <= 2.0
    else:
        assert r["status"] != "landed" and (r["status"] != "safe" or r["safe_reason"])
    assert r["ignitions"] >= 1
    assert res.summary["cases"]["SCVxTime1"]["landed"] == sum(bool(x["landed"]) for x in res.rows)


def test_rlv_solve_planner_lcvx(tmp_path, capsys):
    """``rlv solve --planner lcvx``: the plan's summary, trajectory.csv in the 6-DoF layout (plus Gamma)."""
    rc = main(["solve", "--planner", "lcvx", "--nodes", "15", "--json", "--out", str(tmp_path)])
    summ = json.loads(capsys.readouterr().out)
    assert rc == 0 and summ["planner"] == "lcvx" and summ["status"] == "converged"
    assert summ["n_solves"] >= 3 and summ["tof_s"] > 0 and 2750.0 < summ["final_mass_kg"] < 14000.0
    import csv
    with (tmp_path / "trajectory.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 15 and float(rows[-1]["t"]) == pytest.approx(summ["tof_s"])
    assert float(rows[0]["m"]) == 14000.0 and abs(float(rows[-1]["rx"])) < 1e-3
    T = np.array([[float(r[c]) for c in ("Tx", "Ty", "Tz")] for r in rows])
    assert np.all(np.linalg.norm(T, axis=1) <= np.array([float(r["Gamma"]) for r in rows]) + 1.0)
    assert (tmp_path / "solution.json").is_file() and (tmp_path / "manifest.json").is_file()
