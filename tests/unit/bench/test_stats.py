"""Unit tests of the benchmark's statistics and report helpers (no solving, no timing)."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from bench.cli import _jsonable, targets
from bench.guidance import clarabel_setup_s
from bench.stats import Target, fmt_ratio, fmt_time, overhead_ratio, ratio, render_table, summarize


def test_summarize_known_sample():
    s = summarize(range(1, 21))
    assert s["n"] == 20
    assert s["min"] == 1 and s["max"] == 20
    assert s["median"] == pytest.approx(10.5)
    assert s["p95"] == pytest.approx(19.05)          # linear interpolation between 19 and 20
    assert s["mean"] == pytest.approx(10.5)


def test_summarize_ignores_missing_and_handles_empty():
    s = summarize([1.0, None, float("nan"), "x", 3.0, float("inf")])
    assert s["n"] == 2 and s["median"] == 2.0
    e = summarize([])
    assert e["n"] == 0 and math.isnan(e["median"]) and math.isnan(e["p95"])


def test_ratio_and_overhead():
    assert ratio(3.0, 2.0) == 1.5
    assert math.isnan(ratio(1.0, 0.0))
    assert math.isnan(ratio(None, 1.0))
    assert math.isnan(ratio(1.0, float("nan")))
    assert overhead_ratio(1.1, 1.0) == pytest.approx(0.1)
    assert overhead_ratio(0.9, 1.0) == pytest.approx(-0.1)


def test_formatting():
    assert fmt_time(5e-5) == "50 us"
    assert fmt_time(0.0123) == "12.3 ms"
    assert fmt_time(1.5) == "1.50 s"
    assert fmt_time(float("nan")) == "-" and fmt_time(None) == "-"
    assert fmt_ratio(12.345) == "12.35x" and fmt_ratio(float("nan")) == "-"


def test_target_verdicts():
    assert Target("t", 0.25, 0.3, "<=").verdict == "met"
    assert Target("t", 0.35, 0.3, "<=").verdict == "NOT met"
    assert Target("t", 25.0, 20.0, ">=", "x").verdict == "met"
    assert Target("t", float("nan"), 20.0, ">=", "x").verdict == "n/a"
    assert Target("t", 0.3, 0.3, "<=").met is True                # the boundary counts as met
    row = Target("cold", 0.25, 0.3, "<=", "s").row()
    assert row[:4] == ["cold", "<= 300.0 ms", "250.0 ms", "met"]
    with pytest.raises(ValueError):
        Target("t", 1.0, 1.0, "<").met


def test_render_table_alignment():
    txt = render_table(["name", "value"], [["a", "1"], ["longer", "22"]], title="T")
    lines = txt.splitlines()
    assert lines[0] == "T"
    assert lines[1] == "name    value"
    assert set(lines[2].replace(" ", "")) == {"-"}
    assert lines[3] == "a           1"              # first column left, the others right-aligned
    assert lines[4] == "longer     22"


def _fake_case(case, cold_med, warm_med, it, clar_frac=0.9, ip=100, warm_converged=True):
    lat = lambda m: dict(median=m, p95=m, max=m, n=5)    # noqa: E731
    med = lambda m: dict(median=m)                       # noqa: E731

    def mode(m, n_it, converged=True):
        return dict(latency=lat(m), n=5, statuses={"converged": 5} if converged else {"max-iterations": 5},
                    iterations=med(n_it), clarabel=med(clar_frac * m), solver_iterations=med(ip),
                    discretize=med(0.03 * m), cpu=med(m))
    return dict(case=case, K=30, cold=mode(cold_med, it), warm=mode(warm_med, 3, warm_converged))


def test_issue14_targets_from_a_synthetic_report():
    from bench.calibrate import BASELINE as B
    report = dict(
        calibration=dict(median_s=B["calibration_s"]),            # machine factor 1: limits as in the issue
        guidance=[_fake_case("SCVxTime1", 0.25 * B["scvx_time1_cold_s"], 0.5 * B["scvx_time1_warm_s"], 4),
                  _fake_case("LosslessTime2", 0.1, 0.01, 5, warm_converged=False)],
        baselines=[dict(case="SCVxTime1", K=30, baselines={
            "cvxpy-param+clarabel": dict(cold=dict(full_solve=dict(median=2.0), iterations=8))})],
        subproblem=dict(breakdown=dict(ip=2e-3, ip_over_ldl=2.0), ldl=dict(total_s=1e-3, method="qdldl")))
    t = {x.name: x for x in targets(report)}
    assert t["SCVxTime1 K=30 cold, median CPU time"].verdict == "met"          # 0.25x <= 0.30x
    assert t["SCVxTime1 K=30 warm, median CPU time"].verdict == "NOT met"      # 0.5x > 0.17x
    assert t["LosslessTime2 K=30 cold, median CPU time"].verdict == "met"
    # fast but not converging is no answer
    assert t["LosslessTime2 K=30 warm, median CPU time"].verdict == "NOT met"
    assert "NOT all converged" in t["LosslessTime2 K=30 warm, median CPU time"].note
    sp = t["speed-up vs CVXPY + Clarabel, full cold solve (SCVxTime1)"]
    assert sp.measured == pytest.approx(2.0 * 4 / 8 / (0.25 * B["scvx_time1_cold_s"]))   # scaled to our 4 its
    assert "scaled" in sp.note
    assert t["Clarabel per IP iteration / one LDL factorisation + solve"].measured == pytest.approx(2.0)
    assert t["discretisation, share of a cold solve"].measured == pytest.approx(0.03)
    assert t["discretise + assemble + interface, share of a cold solve"].measured == pytest.approx(0.1)


def test_machine_factor_scales_absolute_limits_only():
    from bench.calibrate import BASELINE as B
    base = dict(guidance=[_fake_case("SCVxTime1", 0.1, 0.01, 4)],
                subproblem=dict(breakdown=dict(ip=2e-3, ip_over_ldl=2.0), ldl=dict(total_s=1e-3, method="qdldl")))
    t1 = {x.name: x for x in targets(dict(base, calibration=dict(median_s=B["calibration_s"])))}
    t2 = {x.name: x for x in targets(dict(base, calibration=dict(median_s=2 * B["calibration_s"])))}
    name = "SCVxTime1 K=30 cold, median CPU time"
    assert t2[name].limit == pytest.approx(2 * t1[name].limit)        # a 2x slower machine: 2x the time
    r = "Clarabel per IP iteration / one LDL factorisation + solve"
    assert t2[r].limit == t1[r].limit                                 # same-run ratios are not scaled


def test_json_sanitising():
    out = _jsonable({"a": np.float64(1.5), "b": float("nan"), "c": (np.int64(3), np.array([1.0, 2.0])), 4: True})
    assert out == {"a": 1.5, "b": None, "c": [3, [1.0, 2.0]], "4": True}


class _FakeSolver:
    """Stands in for a Clarabel solver whose timers are printed on fd 1 by native code."""

    def __init__(self, text):
        self.text = text

    def print_timers(self):
        os.write(1, self.text.encode())


def test_clarabel_setup_time_is_parsed_from_the_timers():
    text = "solve : 25.2ms\n    IP iteration : 24.3ms\nsetup : 3.091973ms\n    kktinit : 2.4ms\n"
    assert clarabel_setup_s(_FakeSolver(text)) == pytest.approx(3.091973e-3)
    assert clarabel_setup_s(_FakeSolver("setup : 850\u00b5s\n")) == pytest.approx(850e-6)
    assert math.isnan(clarabel_setup_s(_FakeSolver("no timers here\n")))
    assert math.isnan(clarabel_setup_s(None))


def test_probe_registry_reports_what_is_missing():
    from bench import probes
    assert probes.missing(("os", "os:path")) is None
    assert probes.missing(("os:no_such_attribute",)) == "os:no_such_attribute"
    assert probes.missing(("no_such_module_for_bench",)) == "no_such_module_for_bench"
    saved = list(probes.PROBES)
    try:
        probes.PROBES.clear()

        @probes.probe("absent", "Absent thing", needs=("no_such_module_for_bench",))
        def absent(quick):                       # pragma: no cover - must not be called
            raise AssertionError("called although its requirement is missing")

        @probes.probe("pending", "Pending thing")
        def pending(quick):
            raise probes.NotAvailable("hook not written")

        @probes.probe("broken", "Broken thing")
        def broken(quick):
            raise RuntimeError("boom")

        @probes.probe("ok", "Working thing")
        def ok(quick):
            return dict(value=2.0, unit="x")

        r = probes.run_probes(quick=True)
        assert r["absent"]["available"] is False and "no_such_module_for_bench" in r["absent"]["reason"]
        assert r["pending"]["reason"] == "not available yet (hook not written)"
        assert r["broken"]["reason"].startswith("probe failed: RuntimeError")
        assert r["ok"] == dict(value=2.0, unit="x", title="Working thing", available=True)
    finally:
        probes.PROBES[:] = saved
