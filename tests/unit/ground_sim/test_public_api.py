"""The documented Python API: every name in the packages' __all__ resolves (lazily: importing a package imports
none of its heavy modules), the packages ship py.typed, and the public entry functions carry numpydoc
Parameters / Returns sections."""
from __future__ import annotations

import importlib
import inspect
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
PACKAGES = ("gnc", "gnc.guidance", "gnc.control", "flight_sw", "ground_sim")


@pytest.mark.parametrize("name", PACKAGES)
def test_every_exported_name_resolves(name):
    pkg = importlib.import_module(name)
    assert pkg.__all__ and len(set(pkg.__all__)) == len(pkg.__all__)
    for attr in pkg.__all__:
        assert getattr(pkg, attr) is not None, f"{name}.{attr}"
        assert attr in dir(pkg)
    with pytest.raises(AttributeError):
        getattr(pkg, "no_such_name")
    ns: dict = {}
    exec(f"from {name} import *", ns)                               # noqa: S102 -- the star import works
    assert set(pkg.__all__) <= set(ns)


def test_importing_the_packages_loads_no_heavy_module():
    code = ("import sys, gnc, gnc.guidance, gnc.control, flight_sw, ground_sim; "
            "print(' '.join(m for m in ('gnc.guidance.scvx', 'gnc.guidance.problem', 'flight_sw.fsw', "
            "'ground_sim.sil', 'ground_sim.plant', 'matplotlib') if m in sys.modules))")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == ""


def test_the_issue_s_three_lines_work_from_the_api():
    from gnc.guidance import GuidanceProblem, SCvxGuidance, solve_case
    problem = GuidanceProblem.from_files("SCVxTime1", nodes=5)
    x0, q0_fixed = problem.initial_state()
    assert x0.shape == (14,) and q0_fixed is False and x0[0] == problem.scenario.initial.mass_kg
    assert callable(SCvxGuidance(problem).solve) and callable(solve_case)


def test_py_typed_is_shipped():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    for pkg in ("gnc", "flight_sw", "ground_sim"):
        assert (ROOT / pkg / "py.typed").is_file()
        assert "py.typed" in data[pkg]


def _entry_points():
    from flight_sw.assembly import build_flight_software
    from flight_sw.fsw import FlightSoftware
    from gnc.guidance import GuidanceProblem, SCvxGuidance, replan, solve_case, warm_start
    from ground_sim.plots.flight import plot_flight
    from ground_sim.report import write_campaign_report, write_hil_report, write_sim_report
    from ground_sim.sil import run_sil
    return [solve_case, replan, SCvxGuidance.solve, GuidanceProblem.from_files, warm_start, run_sil,
            FlightSoftware.step, build_flight_software, plot_flight, write_sim_report, write_hil_report, write_campaign_report]


def test_entry_points_have_numpydoc_sections():
    for fn in _entry_points():
        doc = inspect.getdoc(fn) or ""
        assert "Parameters\n----------" in doc and "Returns\n-------" in doc, fn.__qualname__
    from gnc.guidance import GuidanceProblem
    assert "Returns\n-------" in inspect.getdoc(GuidanceProblem.initial_state)
