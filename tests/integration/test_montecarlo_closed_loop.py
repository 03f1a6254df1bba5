"""Monte Carlo of the closed loop (ground_sim.sil): dispersed truth, deterministic physics, exact re-fly."""
from __future__ import annotations

import contextlib
import io
import json
import math

import pytest

from ground_sim.montecarlo import campaign as C
from ground_sim.montecarlo.executors import SerialExecutor

pytestmark = pytest.mark.slow

PHYSICS = ("event", "final_mass_kg", "lateral_error_m", "final_speed_m_s", "t_final_s", "final_r_y_m",
           "final_r_z_m", "max_dynamic_pressure_pa")


def test_closed_loop_campaign_and_refly(tmp_path, monkeypatch):
    # 20 s of each flight (the first plan and one re-plan): the campaign's plumbing -- dispersed truth,
    # journal, exact re-fly -- not the landing, which `rlv montecarlo` measures (three 50 s flights before)
    spec = C.CampaignSpec(runs=2, seed=7, case="LosslessTime2;t_max_s=20", run_function="closed_loop",
                          timeout_s=300.0)
    res = C.run_campaign(spec, tmp_path, executor=SerialExecutor(), progress=None, plots=False)
    rows = res.rows
    assert [r["status"] for r in rows] == ["ok", "ok"], [r["failure"] for r in rows]
    assert all("guidance.updates" in r and r["run_function"] == "closed_loop" for r in rows)
    # the dispersions reached the truth: the two runs fly differently
    assert rows[0]["final_mass_kg"] != rows[1]["final_mass_kg"]
    # re-flying run 1 from the directory: the same inputs bitwise, and the same flight
    run = C.load_campaign_run(tmp_path, 1)
    assert all(rows[1][k] == v for k, v in run.inputs.flat().items())
    # the re-fly is flown once: the command line below re-draws the run from the folder and must ask for the
    # very same inputs, which then get the flight already flown (a flight saved; a miss would fly again
    # and fail the hit count)
    from ground_sim.montecarlo import runners
    real, flown, hits = runners.fly_closed_loop, {}, []

    def fly_once(inputs):
        key = tuple(sorted(inputs.flat().items()))
        if key in flown:
            hits.append(key)
        else:
            flown[key] = real(inputs)
        return flown[key]
    monkeypatch.setattr(runners, "fly_closed_loop", fly_once)
    m = run.fly()
    differ = [k for k in PHYSICS if not (rows[1][k] == m[k] or (isinstance(m[k], float)
                                                                and math.isclose(rows[1][k], m[k], rel_tol=1e-9)))]
    # the runner flies deterministic guidance (budget_mode = "iterations"): the re-fly is the same flight on
    # any machine and under any load
    assert not differ, differ
    # and the command line re-flies it too, with the exit code of its outcome
    from ground_sim.cli import main
    from ground_sim.commands.sim import landed
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["sim", "--from-campaign", str(tmp_path), "--run", "1", "--json"])
    out = json.loads(buf.getvalue())
    assert len(hits) == 1 and len(flown) == 1          # the command line re-drew run 1's inputs exactly
    assert out["final_mass_kg"] == pytest.approx(m["final_mass_kg"], rel=1e-9)
    assert rc == (0 if landed(out) else 1)
