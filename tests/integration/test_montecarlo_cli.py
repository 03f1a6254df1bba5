"""``rlv montecarlo`` end to end: JSON and artefacts, bad input, a campaign killed (SIGKILL) or interrupted
(SIGINT, i.e. Ctrl-C) mid-way and resumed gives the same table as an uninterrupted one, Dask LocalCluster."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ground_sim.cli import main
from ground_sim.montecarlo import store as S
from ground_sim.montecarlo.executors import dask_available

ROOT = Path(__file__).resolve().parents[2]
SYN = "ground_sim.montecarlo.testing:synthetic_run"
VOLATILE = ("wall_s", "cpu_s", "worker")


def stable(rows):
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def _cli(*args):
    return [sys.executable, "-m", "ground_sim.cli", "montecarlo", *args]


def _env(**extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.update(extra)
    return env


def test_json_summary_and_artefacts(tmp_path, capsys):
    rc = main(["montecarlo", "--runs", "5", "--workers", "0", "--seed", "11", "--run-function", SYN, "--json",
               "--out", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)           # exactly one JSON object on stdout
    assert rc == out["exit_code"] == 0 and out["criteria_met"] is True
    assert out["runs_recorded"] == 5 and out["seed"] == 11 and out["run_function"] == SYN
    for k in ("success_rate", "metrics", "worst_runs", "failed_runs", "criteria", "session"):
        assert k in out
    for name in ("manifest.json", "runs.jsonl", "summary.json", "landing_dispersion.png", "histograms.png"):
        assert (tmp_path / name).stat().st_size > 0
    rows = S.read_table(Path(out["table"]))
    assert [r["index"] for r in rows] == list(range(5))
    assert all(r["success"] is True for r in rows)


def test_human_summary_and_failure_exit_code(tmp_path, capsys):
    rc = main(["montecarlo", "--runs", "3", "--workers", "0", "--run-function", SYN, "--case", "fail=1",
               "--out", str(tmp_path / "o")])
    text = capsys.readouterr()
    assert rc == 1
    assert "2/3" in text.out and "NOT MET" in text.out and "failed #1: RuntimeError" in text.out
    assert "montecarlo: 3/3 runs" in text.err                       # progress on stderr


@pytest.mark.parametrize("args,needle", [
    (["--workers", "0"], "--runs"),
    (["--runs", "2", "--workers", "-1"], "--workers"),
    (["--runs", "2", "--run-function", "nope"], "run function"),
    (["--runs", "2", "--scheduler", "nowhere"], "--scheduler"),
])
def test_bad_arguments(args, needle, capsys, tmp_path):
    assert main(["montecarlo", *args, "--out", str(tmp_path / "o")]) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "o" / "manifest.json").exists()      # nothing written for a campaign that never started


def test_resume_needs_out(capsys):
    assert main(["montecarlo", "--runs", "2", "--resume"]) == 2
    assert "--out" in capsys.readouterr().err


def test_bad_dispersions_file_names_the_field(tmp_path, capsys):
    p = tmp_path / "d.toml"
    p.write_text('[dispersions.rho_scale]\ndist = "uniform"\nlow = 0.9\nhigh = "x"\n')
    assert main(["montecarlo", "--runs", "2", "--dispersions", str(p)]) == 2
    assert "dispersions.rho_scale.high" in capsys.readouterr().err


def _default_sigint():
    # a shell's background job (`pytest &`) starts with SIGINT ignored and its children inherit that: the
    # campaign would never see the test's Ctrl-C; the CLI under test gets the disposition of a terminal's job
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(out: Path, runs: int):
    # 1 s a run on 2 workers: after the third run the test has ~5 s to send its signal before the last of the
    # 14 ends (0.25 s and 0.6 s left 1.4 s and 3 s, which a starved test process missed at load 3.4: finished)
    return subprocess.Popen(_cli("--runs", str(runs), "--workers", "2", "--run-function", SYN, "--no-plots",
                                 "--out", str(out)),
                            env=_env(RLV_MC_TEST_SLEEP_S="1.0"), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True, preexec_fn=_default_sigint)


def _wait_for_runs(out: Path, k: int, proc, limit_s=120.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit_s:
        if len(S.CampaignStore(out).read_journal()) >= k:
            return
        if proc.poll() is not None:
            pytest.fail(f"campaign ended before {k} runs: {proc.stderr.read().decode()[-2000:]}")
        time.sleep(0.05)
    pytest.fail("campaign did not progress")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    d = tmp_path_factory.mktemp("whole")
    assert main(["montecarlo", "--runs", "14", "--workers", "0", "--run-function", SYN, "--no-plots",
                 "--out", str(d)]) == 0
    return S.read_table(S.CampaignStore(d).table_path())


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT, signal.SIGTERM])
def test_killed_campaign_resumes_to_the_same_table(tmp_path, uninterrupted, sig):
    out = tmp_path / "c"
    proc = _start(out, 14)
    try:
        _wait_for_runs(out, 3, proc)
        if sig == signal.SIGKILL:
            os.killpg(proc.pid, signal.SIGKILL)          # the whole campaign: driver and workers
        else:
            os.kill(proc.pid, sig)                       # Ctrl-C / a scheduler's TERM reaches the driver
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    done = S.CampaignStore(out).read_journal()
    assert 3 <= len(done) < 14, "the campaign must have been stopped mid-way"
    if sig != signal.SIGKILL:
        assert rc == 130 and b"--resume" in proc.stderr.read()
        assert len(S.read_table(S.CampaignStore(out).table_path())) == len(done)   # table of every finished run
    else:
        assert rc == -signal.SIGKILL
    assert main(["montecarlo", "--out", str(out), "--resume", "--workers", "2", "--no-plots"]) == 0
    resumed = S.read_table(S.CampaignStore(out).table_path())
    assert stable(resumed) == stable(uninterrupted)


@pytest.mark.skipif(not dask_available(), reason="dask distributed not installed (pip install '.[distributed]')")
def test_dask_local_cluster_from_the_cli(tmp_path, uninterrupted, capsys):
    rc = main(["montecarlo", "--runs", "14", "--scheduler", "local", "--workers", "2", "--run-function", SYN,
               "--no-plots", "--json", "--out", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["executor"].startswith("dask LocalCluster(2 process")
    assert stable(S.read_table(Path(out["table"]))) == stable(uninterrupted)


@pytest.mark.skipif(not dask_available(), reason="dask distributed not installed (pip install '.[distributed]')")
def test_dask_records_failures_timeouts_and_worker_deaths(tmp_path):
    import dask

    from ground_sim.montecarlo import campaign as C
    from ground_sim.montecarlo.executors import DaskExecutor
    spec = C.CampaignSpec(runs=5, seed=3, case="fail=1;hang=2;kill=3", run_function=SYN, timeout_s=1.0)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):   # innocent co-located runs are retried
        ex = DaskExecutor("local", 1, processes=True)
        try:
            res = C.run_campaign(spec, tmp_path, executor=ex, progress=None, plots=False)
        finally:
            ex.close()
    by = {r["index"]: r for r in res.rows}
    assert sorted(by) == list(range(5))
    assert by[0]["status"] == by[4]["status"] == "ok"
    assert "RuntimeError: injected failure" in by[1]["failure"]
    assert by[2]["failure"].startswith("timeout")               # soft timeout in the worker
    assert "worker died" in by[3]["failure"] and "KilledWorker" in by[3]["failure"]
    assert res.exit_code == 1


def test_workers_of_a_killed_driver_exit(tmp_path):
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "o"
    proc = subprocess.Popen(_cli("--runs", "3", "--workers", "1", "--run-function", SYN, "--case", "hang=1",
                                 "--timeout", "600", "--no-plots", "--out", str(out)),
                            env=_env(), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        _wait_for_runs(out, 1, proc)                         # run 0 done, run 1 hangs in the worker
        workers = [c for c in psutil.Process(proc.pid).children(recursive=True)
                   if any("spawn_main" in a for a in c.cmdline())]
        assert workers, "expected a worker process"
        os.kill(proc.pid, signal.SIGKILL)                    # the driver only
        proc.wait(timeout=30)
        gone, alive = psutil.wait_procs(workers, timeout=30)
        assert not alive, f"orphaned workers still running: {alive}"
    finally:
        if proc.poll() is None:
            proc.kill()
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
