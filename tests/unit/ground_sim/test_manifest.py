"""The manifest of every ``rlv`` output (ground_sim/manifest.py, issue 17 item 1)."""
from __future__ import annotations

import json
import math
import re

import numpy as np

from ground_sim import cli
from ground_sim.manifest import build_manifest, jsonable, write_manifest


def test_manifest_says_how_the_output_was_made():
    m = build_manifest("solve", ["rlv", "solve", "--nodes", "20"], guidance={"mode": "deterministic"})
    assert m["command"] == "rlv solve" and m["argv"] == ["rlv", "solve", "--nodes", "20"]
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", m["version"])
    assert m["git_commit"] is None or re.fullmatch(r"[0-9a-f]{40}", m["git_commit"])
    assert (m["git_dirty"] is None) == (m["git_commit"] is None)
    assert m["packages"]["numpy"] == np.__version__
    assert set(m["packages"]) >= {"numpy", "scipy", "clarabel", "numba"}
    assert m["guidance"] == {"mode": "deterministic"}
    mach = m["machine"]
    assert mach["cores"] >= 1 and mach["cpu_model"] and len(mach["load_average"]) == 3
    json.dumps(m, allow_nan=False)          # strict JSON


def test_jsonable_is_strict_json():
    out = jsonable({"a": np.float64(1.5), "b": math.nan, 3: (np.int64(2), np.array([1.0, np.inf])),
                    "c": np.bool_(True), "d": None})
    assert out == {"a": 1.5, "b": None, "3": [2, [1.0, None]], "c": True, "d": None}
    json.dumps(out, allow_nan=False)


def test_write_manifest_records_the_end(tmp_path):
    m = build_manifest("replay", ["rlv", "replay"])
    write_manifest(tmp_path, m, exit_code=2)
    back = json.loads((tmp_path / "manifest.json").read_text())
    assert back["exit_code"] == 2 and back["finished_utc"] >= back["started_utc"]


def test_json_summary_carries_the_manifest(capsys):
    class Args:
        json = True
        manifest = {"command": "rlv solve"}
    cli.emit(Args(), {"status": "converged", "x": np.float32(2.0)}, "human")
    out = json.loads(capsys.readouterr().out)
    assert out["manifest"] == {"command": "rlv solve"} and out["x"] == 2.0


def test_a_running_manifest_has_no_finish_time(tmp_path):
    write_manifest(tmp_path, build_manifest("sim", ["rlv", "sim"]), status="running")
    back = json.loads((tmp_path / "manifest.json").read_text())
    assert back["status"] == "running" and "finished_utc" not in back and "exit_code" not in back
