"""Unit tests of the baseline plumbing around gnc's loop hooks (fake guidance objects, nothing solved)."""
from __future__ import annotations

import ast
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from bench.baselines.replay import (Captured, CapturedRun, Recorder, ReplayIteration, capture, hooks, replay,
                                    same_decisions)
from bench.baselines.runner import replay_summary

BASELINES = Path(__file__).resolve().parents[3] / "bench" / "baselines"


def _rec(it, accepted=True, radius=1.0, disc=0.01, asm=0.002):
    return SimpleNamespace(iteration=it, accepted=accepted, trust_radius=radius, t_discretize_s=disc,
                           t_assemble_s=asm, t_solve_s=0.05, t_clarabel_s=0.04)


def _result(n, status="converged", sigma=60.0, accepted=None, radii=None):
    acc = accepted or [True] * n
    rad = radii or [1.0] * n
    return SimpleNamespace(status=status, iterations=n, sigma_s=sigma, X=np.zeros((3, 14)),
                           history=[_rec(i + 1, acc[i], rad[i]) for i in range(n)])


class FakeGuidance:
    """Calls ``on_subproblem`` like SCvxGuidance.solve does, counting the snapshots made."""

    def __init__(self, n=4, calls=None):
        self.subsolver = None
        self.on_subproblem = None
        self.n = n
        self.calls = calls
        self.made = 0
        self.seen_subsolver = None

    def solve(self, x0, q0_fixed, reference=None, budget_s=None):
        self.seen_subsolver = self.subsolver

        def make():
            self.made += 1
            return f"snapshot-{self.made}"
        for it in (self.calls or range(1, self.n + 1)):
            sub = SimpleNamespace(status="Solved", objective=float(it), usable=True, beta_sum=float(it == 2))
            if self.on_subproblem is not None:
                self.on_subproblem(it, make, 1e-4 if it < 3 else 1e-6, sub)
        return _result(self.n)


def test_recorder_makes_snapshots_only_when_asked():
    g = FakeGuidance(4)
    run = capture(g, None, False, snapshots=False)
    assert g.made == 0 and run.n == 4 and all(c.snapshot is None for c in run.iterations)
    assert [c.tol for c in run.iterations] == [1e-4, 1e-4, 1e-6, 1e-6]
    run = capture(g, None, False, snapshots=lambda it, tol, sub: sub.beta_sum > 0)
    assert g.made == 1 and [c.iteration for c in run.iterations if c.snapshot] == [2]
    run = capture(g, None, False)
    assert g.made == 5 and all(c.snapshot for c in run.iterations)
    assert g.on_subproblem is None and g.subsolver is None


def test_capture_passes_the_backend_and_checks_the_history():
    g = FakeGuidance(3)
    backend = object()
    capture(g, None, False, subsolver=backend)
    assert g.seen_subsolver is backend and g.subsolver is None
    with pytest.raises(RuntimeError):
        capture(FakeGuidance(3, calls=[1, 2]), None, False)       # an iteration without an observer call


def test_hooks_are_restored_on_error():
    g = SimpleNamespace(subsolver="mine", on_subproblem="obs")
    with pytest.raises(ZeroDivisionError):
        with hooks(g, subsolver="baseline"):
            assert g.subsolver == "baseline" and g.on_subproblem is None
            1 / 0
    assert (g.subsolver, g.on_subproblem) == ("mine", "obs")


def test_replay_solves_each_captured_snapshot_at_its_tolerance():
    res = _result(2)
    subs = [SimpleNamespace(objective=2.0, status="Solved"), SimpleNamespace(objective=-4.0, status="AlmostSolved")]
    run = CapturedRun(res, [Captured(1, 1e-4, subs[0], "sp1", 0.001), Captured(2, 1e-6, subs[1], "sp2", 0.002)])
    seen = []

    def baseline(sp, tol):
        seen.append((sp, tol))
        return SimpleNamespace(objective=2.2 if sp == "sp1" else -4.0, status="optimal", solve_time_s=0.03,
                               t_wall=0.1, t_compile=0.01)
    out = replay(run, baseline)
    assert seen == [("sp1", 1e-4), ("sp2", 1e-6)]
    assert out[0].rel_cost_diff == pytest.approx(0.2 / 2.0)
    assert out[1].rel_cost_diff == 0.0 and out[1].status_ours == "AlmostSolved"
    assert out[0].t_iteration == pytest.approx(0.012 + 0.001 + 0.1)    # our loop's work + snapshot + baseline
    run.iterations[1].snapshot = None
    with pytest.raises(ValueError):
        replay(run, baseline)


def test_replay_summary():
    def it(i, ours, base, status="optimal"):
        return ReplayIteration(i, 1e-4, ours, base, "Solved", status, 0.01, 0.001, 0.1, 0.08, 0.005)
    inexact = it(4, 4.0, 8.0)
    inexact.status_ours = "InsufficientProgress"
    runs = [[it(1, 1.0, 1.01), it(2, 2.0, 2.0), it(3, 3.0, 9.0, "solver_error: " + "x" * 60), inexact]] * 2
    s = replay_summary(runs)
    assert s["iterations"] == 4 and s["reps"] == 2 and s["optimal_iterations"] == 3
    assert s["compared_iterations"] == 2
    assert s["statuses"] == {"optimal": 3, "solver_error": 1}
    assert s["cost_rel_diff_max"] == pytest.approx(0.01)     # neither the failed nor our inexact iteration counts
    assert s["full_solve"]["median"] == pytest.approx(4 * 0.111)
    assert s["cvxpy_overhead"]["median"] == pytest.approx(0.02)
    assert [c["it"] for c in s["per_iteration_costs"]] == [1, 2, 3, 4]


def test_same_decisions():
    a = _result(3, accepted=[True, False, True])
    assert same_decisions(a, _result(3, accepted=[True, False, True]))["identical"]
    d = same_decisions(a, _result(3))
    assert not d["identical"] and d["accept_mismatch"] == 1
    d = same_decisions(a, _result(4, accepted=[True, False, True, True], sigma=61.0))
    assert not d["identical"] and d["tof_diff_s"] == pytest.approx(1.0)
    d = same_decisions(_result(2, radii=[1.0, 0.5]), _result(2))
    assert not d["identical"] and d["radius_mismatch"] == 1
    empty = SimpleNamespace(status="invalid-input", iterations=0, sigma_s=math.nan, X=np.zeros((0, 14)), history=[])
    assert math.isnan(same_decisions(empty, a)["tof_diff_s"])


# --------------------------------------------------------------------------- structure of the baselines
def _tree(name):
    return ast.parse((BASELINES / name).read_text())


def test_the_cvxpy_statement_never_reads_our_assembled_problem():
    """The oracle is built from the snapshot's model only: our A (data), b, c, layout, Clarabel instance and
    problem constants are not read, and nothing of the SOCP layout module is imported."""
    banned = {"data", "b", "c", "layout", "instance", "consts", "solve_clarabel"}
    tree = _tree("cvxpy_scvx.py")
    used = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    assert not used & banned, used & banned
    mods = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert "gnc.guidance.socp" not in mods


def test_no_copy_of_the_scvx_loop_in_bench():
    """The loop lives in gnc only: bench imports none of its building blocks and defines no replacement.

    One exception by design: ``embersarc.py`` is the reference of a *foreign* loop (EmbersArc's, CVXPY + ECOS,
    odeint discretisation) -- it shares only gnc's problem definition and cold guess (the same start)."""
    loop_parts = {"discretize", "Workspace", "cold_guess", "stc_linearisation", "objective", "objective_model",
                  "trajectory_cost", "usage", "usage_weight"}
    for path in BASELINES.glob("*.py"):
        tree = ast.parse(path.read_text())
        imported = {a.name for n in ast.walk(tree)
                    if isinstance(n, ast.ImportFrom) and (n.module or "").startswith("gnc") for a in n.names}
        allowed = {"cold_guess"} if path.name == "embersarc.py" else set()
        assert not imported & (loop_parts - allowed), (path.name, imported & loop_parts)
        defined = {n.name for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
        assert not defined & {"run_scvx", "_Merit", "compare_with_gnc", "loop_tolerance"}, path.name
