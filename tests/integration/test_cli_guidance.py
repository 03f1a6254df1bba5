"""``rlv solve`` and ``rlv cases``: JSON fields, artefacts, and errors on bad input."""
import csv
import json

import pytest

from ground_sim.cli import main
from ground_sim.commands.solve import TRAJECTORY_COLUMNS


def test_solve_json_and_artefacts(tmp_path, capsys):
    rc = main(["solve", "--case", "SCVxTime1", "--nodes", "15", "--json", "--out", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    for key in ("case", "nodes", "status", "converged", "iterations", "tof_s", "final_mass_kg",
                "max_virtual_control", "timing_ms"):
        assert key in out
    assert set(out["timing_ms"]) >= {"discretize", "assemble", "solve", "total"}
    assert out["nodes"] == 15 and out["converged"] is True
    with (tmp_path / "trajectory.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == TRAJECTORY_COLUMNS and len(rows) == 16
    sol = json.loads((tmp_path / "solution.json").read_text())
    for key in ("isp_s", "g0_m_s2", "nozzle_exit_area_m2", "reference_area_m2", "c_ax", "dry_mass_kg",
                "wet_mass_kg", "thrust_max_n", "gimbal_max_deg", "tilt_max_deg", "omega_max_deg_s",
                "glide_slope_deg"):
        assert key in sol["vehicle"]
    for png in ("thrust.png", "tilt.png", "trajectory.png"):
        assert (tmp_path / png).stat().st_size > 1000
    # the CSV is the plan: last row is the Table 2 target
    last = dict(zip(rows[0], map(float, rows[-1])))
    assert abs(last["rx"]) < 1e-3 and abs(last["vx"] + 5.0) < 1e-3 and abs(last["q4"] - 1.0) < 1e-6


def test_solve_human_summary(capsys):
    assert main(["solve", "--nodes", "12"]) == 0
    assert "converged" in capsys.readouterr().out


@pytest.mark.parametrize("argv,msg", [
    (["solve", "--case", "SCVxWarp1"], "unknown case"),
    (["solve", "--nodes", "2"], "K must be >= 3"),
    (["solve", "--scenario", "/nonexistent.toml"], "not found"),
])
def test_solve_bad_input_is_a_clear_error(argv, msg, capsys):
    assert main(argv) == 2
    assert msg in capsys.readouterr().err


def test_cases_single_case_table(tmp_path, capsys):
    rc = main(["cases", "--case", "LosslessTime1", "--nodes", "12", "--json", "--out", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["converged"] == 1 and out["cases"][0]["case"] == "LosslessTime1"
    assert (tmp_path / "cases.json").exists() and (tmp_path / "profiles.png").exists()


def test_solve_out_writes_the_history_of_every_case_kind(tmp_path, capsys):
    """SCVxMass1 --out crashed on a numpy bool in the history: every record is plain JSON now."""
    main(["solve", "--case", "SCVxMass1", "--nodes", "12", "--json", "--out", str(tmp_path)])
    sol = json.loads((tmp_path / "solution.json").read_text())
    assert sol["history"] and all(isinstance(h["accepted"], bool) for h in sol["history"])
    assert json.loads(capsys.readouterr().out)["case"] == "SCVxMass1"


def test_cases_reports_both_algorithms(tmp_path, capsys):
    main(["cases", "--case", "SCVxTime1", "--nodes", "12", "--algorithm", "both", "--json", "--out", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert set(out["algorithms"]) == {"ptr", "paper"}
    for name, rows in out["algorithms"].items():
        assert rows[0]["algorithm"] == name and rows[0]["case"] == "SCVxTime1"
        assert (tmp_path / f"cases_{name}.json").exists()
