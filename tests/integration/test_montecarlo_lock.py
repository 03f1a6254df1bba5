"""End to end: a second ``rlv montecarlo --resume`` on a folder whose campaign is running exits 2 with one
clear line, and no run is flown twice (issue 16 item 6: it flew runs twice)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SYN = "ground_sim.montecarlo.testing:synthetic_run"


def _rlv(*argv):
    return [sys.executable, "-m", "ground_sim.cli", "montecarlo", *argv]


def test_second_resume_while_running_is_refused(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = tmp_path / "mc"
    first = subprocess.Popen(_rlv("--runs", "4", "--run-function", SYN, "--case", "sleep=1.0", "--workers", "0",
                                  "--no-plots", "--out", str(out)), cwd=ROOT, env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t_end = time.monotonic() + 60
        while not (out / "runs.jsonl").exists() and time.monotonic() < t_end:
            time.sleep(0.1)
        assert (out / "runs.jsonl").exists(), "the first campaign did not start"
        second = subprocess.run(_rlv("--out", str(out), "--resume", "--workers", "0", "--no-plots"), cwd=ROOT,
                                env=env, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stderr
        lines = [ln for ln in second.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and "another rlv montecarlo is running" in lines[0], second.stderr
        _, err = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert first.returncode in (0, 1) and "Traceback" not in err, err
    idx = [json.loads(ln)["index"] for ln in (out / "runs.jsonl").read_text().splitlines() if ln.strip()]
    assert sorted(idx) == [0, 1, 2, 3]          # each run flown exactly once
    man = json.loads((out / "manifest.json").read_text())
    assert man["command"] == "rlv montecarlo" and man["run_function"] == SYN
