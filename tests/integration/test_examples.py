"""The scripts of examples/ run as a new user runs them (``python examples/<name>.py``, from the repository
root) and do what they say: a solved and plotted case, warm re-plans that converge in fewer iterations than the
cold solve, a closed-loop flight whose telemetry is read back."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def run_example(name: str, *args: str, timeout: float = 600) -> str:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    p = subprocess.run([sys.executable, str(ROOT / "examples" / name), *args], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def test_solve_case_and_plot(tmp_path):
    out = run_example("solve_case.py", "--case", "SCVxTime1", "--nodes", "15", "--out", str(tmp_path))
    m = re.search(r"SCVxTime1 K=15: converged after \d+ iterations, ToF ([\d.]+) s, final mass ([\d.]+) kg", out)
    assert m, out
    tof, m_f = map(float, m.groups())
    assert 40.0 < tof < 90.0 and 2750.0 < m_f < 14000.0          # between dry and wet mass
    for name in ("thrust.png", "tilt.png", "trajectory.png"):
        assert (tmp_path / name).stat().st_size > 5000


def test_replan_warm_in_a_loop():
    out = run_example("replan_warm.py", "--nodes", "15", "--replans", "3")
    cold = int(re.search(r"cold: converged, (\d+) iterations", out).group(1))
    warm = [int(n) for n in re.findall(r"re-plan \d at .*?: converged, (\d+) iterations", out)]
    assert len(warm) == 3, out
    assert all(n <= cold for n in warm), out                      # the warm start pays: never more iterations
    togo = [float(x) for x in re.findall(r"time to go ([\d.]+) s", out)]
    assert all(a > b for a, b in zip(togo, togo[1:]))              # time to go shrinks as the flight goes on


@pytest.mark.slow
def test_closed_loop_and_its_telemetry(tmp_path):
    out = run_example("closed_loop.py", "--t-max", "12", "--out", str(tmp_path))
    assert "ended by time_limit" in out and "entry -> powered_descent" in out, out
    n = int(re.search(r"telemetry: (\d+) records from 0.0 to ([\d.]+) s", out).group(1))
    assert 110 <= n <= 125                                         # 10 Hz over 12 s
    assert (tmp_path / "report.html").stat().st_size > 0 and (tmp_path / "trajectory.png").exists()
