"""Fuzz: random ``rlv`` command lines, run in-process through ``ground_sim.cli.main`` (issue 16).

Every sub-command gets random options drawn from its real ones, with values from a pool of good and bad ones
(negative, zero, NaN, inf, huge, not a number, empty) and paths to bad files (missing, a directory, not UTF-8,
not TOML, the wrong kind of file, a mutated shipped file) and bad ``--out`` targets (a file, a non-empty
foreign folder, a path under a file).  The work itself (solve, flight, campaign, HIL nodes) is replaced by a
sentinel that raises :class:`ReachedWork`: a line that passes every check reaches it and counts as accepted.

Oracle, per line: exit code 0 (``--help``), 2 with ONE error line (``rlv CMD: error: ...``; argparse's usage
lines allowed above it), or the sentinel reached -- never exit code 1 (a traceback), never an exception out
of ``main``, never longer than the alarm.  A few end-to-end subprocess cases check the real exit codes.
"""
from __future__ import annotations

import contextlib
import io
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ground_sim.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = int(os.environ.get("RLV_FUZZ_EXAMPLES", "100"))
FUZZ = settings(max_examples=3 * EXAMPLES, deadline=None, derandomize=os.environ.get("RLV_FUZZ_RANDOM") != "1",
                suppress_health_check=list(HealthCheck), database=None)


class ReachedWork(BaseException):
    """Raised by the stubbed work: the command line passed every check."""


def _reached(*a, **k):
    raise ReachedWork


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz_cli")
    (d / "bad_utf8.toml").write_bytes(b"\xff\xfe[scenario]\n")
    (d / "bad_syntax.toml").write_text("[scenario\nname = = 1\n")
    (d / "empty.toml").write_text("")
    (d / "a_file").write_text("not a folder")
    (d / "foreign").mkdir()
    (d / "foreign" / "notes.txt").write_text("user data")
    (d / "nan_scenario.toml").write_text((ROOT / "gnc/data/scenario_table2.toml").read_text()
                                         .replace("mass_kg = 14000.0", "mass_kg = nan"))
    (d / "heavy_scenario.toml").write_text((ROOT / "gnc/data/scenario_table2.toml").read_text()
                                           .replace("mass_kg = 14000.0", "mass_kg = 1e6"))
    replay = (ROOT / "ground_sim/data/replay_default.toml").read_text()
    replay = re.sub(r"(?m)^duration_s = .*$", "duration_s = 1e12", replay)
    replay = re.sub(r'(?m)^commands_file = .*$',
                    f'commands_file = "{ROOT / "ground_sim/data/replay_default_commands.csv"}"', replay)
    (d / "long_replay.toml").write_text(replay)
    return d


@pytest.fixture(autouse=True)
def in_scratch_dir(tmp_path_factory, monkeypatch):
    """Every line runs in a scratch working directory: a random token taken as a relative ``--out`` (or a
    command's default ``out/...``) lands there, never in the source tree."""
    monkeypatch.chdir(tmp_path_factory.mktemp("cwd"))


@pytest.fixture
def stubbed():
    """The work of every command replaced by :func:`_reached` (module attributes: the commands import them
    inside their functions, at call time)."""
    import flight_sw.hil.fsw_node as fsw_node
    import gnc.guidance.scvx as scvx
    import ground_sim.hil.plant_node as plant_node
    import ground_sim.hil.proxy as proxy
    import ground_sim.hil.run as hil_run
    import ground_sim.envelope.campaign as envelope
    import ground_sim.montecarlo.campaign as campaign
    import ground_sim.replay as replay
    import ground_sim.sil as sil
    mp = pytest.MonkeyPatch()
    mp.setattr(scvx.SCvxGuidance, "__init__", _reached)
    mp.setattr(sil, "run_sil", _reached)
    mp.setattr(replay, "build_plant", _reached)
    mp.setattr(campaign, "make_executor", _reached)
    mp.setattr(envelope, "make_executor", _reached)
    mp.setattr(fsw_node, "run_fsw_node", _reached)
    mp.setattr(plant_node, "run_plant_node", _reached)
    mp.setattr(proxy, "run_proxy", _reached)
    mp.setattr(hil_run, "free_udp_ports", _reached)
    yield
    mp.undo()


NUMBERS = ["1", "0", "-1", "3", "30", "nan", "inf", "-inf", "1e308", "1e400", "abc", "", "0x10", "2.5", "-0",
           "100000000", "1000000000"]


def _paths(d: Path, shipped: str) -> list[str]:
    return [str(ROOT / shipped), str(d / "bad_utf8.toml"), str(d / "bad_syntax.toml"), str(d / "empty.toml"),
            str(d / "missing.toml"), str(d), str(d / "a_file"), str(d / "nan_scenario.toml"),
            str(d / "heavy_scenario.toml"), str(d / "long_replay.toml")]


def _outs(d: Path) -> list[str]:
    return [str(d / "a_file"), str(d / "a_file" / "sub"), str(d / "foreign"), "/proc/rlv_fuzz_out", ""]


CASES = ["SCVxTime1", "LosslessTime2", "Nope", "", "LosslessTime2;wind=dryden", "x;wind=hurricane",
         "LosslessTime2;t_max_s=nan", "LosslessTime2;bogus=1"]
#: sub-command -> options: name -> "num" | "file:<shipped>" | "case" | "out" | "flag" | list of literal values
OPTIONS = {
    ("solve",): {"--case": "case", "--nodes": "num", "--vehicle": "file:gnc/data/vehicle.toml",
                 "--environment": "file:gnc/data/environment.toml", "--scenario": "file:gnc/data/scenario_table2.toml",
                 "--guidance": "file:gnc/data/guidance.toml", "--budget": "num", "--aero-aware": "flag",
                 "--json": "flag", "--out": "out"},
    ("cases",): {"--case": "case", "--nodes": "num", "--vehicle": "file:gnc/data/vehicle.toml",
                 "--scenario": "file:gnc/data/scenario_table2.toml", "--guidance": "file:gnc/data/guidance.toml",
                 "--json": "flag", "--out": "out"},
    ("replay",): {"": "file:ground_sim/data/replay_default.toml",
                  "--commands": "file:ground_sim/data/replay_default_commands.csv", "--json": "flag", "--out": "out"},
    ("sim",): {"--case": "case", "--aero": ["drag", "tables", "bogus"], "--wind": ["none", "gust", "x"],
               "--seed": "num", "--scenario": "file:gnc/data/scenario_table2.toml", "--rate": "num",
               "--t-max": "num", "--deterministic": "flag", "--json": "flag", "--out": "out",
               "--from-campaign": "out", "--run": "num"},
    ("study",): {"--figure": ["7", "8", "9", "all", "10"], "--wind": ["none", "x"], "--seed": "num",
                 "--t-max": "num", "--json": "flag", "--out": "out", "--deterministic": "flag"},
    ("montecarlo",): {"--runs": "num", "--case": "case", "--dispersions": "file:ground_sim/data/dispersions_default.toml",
                      "--seed": "num", "--workers": "num", "--timeout": "num", "--out": "out", "--resume": "flag",
                      "--run-function": ["open_loop", "closed_loop", "os:system", "nope", "a:b"],
                      "--scheduler": ["local", "bogus", "tcp://127.0.0.1:1"], "--json": "flag", "--no-plots": "flag",
                      "--trust-manifest": "flag"},
    ("envelope",): {"--case": "case", "--planner": ["scvx", "lcvx", "x"],
                    "--grid": "file:ground_sim/data/envelope_default.toml",
                    "--nodes": "num", "--closed-loop": "flag", "--workers": "num", "--timeout": "num",
                    "--scheduler": ["local", "bogus"], "--resume": "flag", "--out": "out", "--json": "flag"},
    ("hil", "fsw"): {"--case": "case", "--bind": ["127.0.0.1:0", "0.0.0.0:47101", "x", "127.0.0.1:99999", ":1"],
                     "--plant": ["127.0.0.1:47100", "10.0.0.1:5"], "--rate": "num", "--timeout": "num",
                     "--scenario": "file:gnc/data/scenario_table2.toml", "--guidance": ["process", "thread", "x"],
                     "--guidance-budget": "num", "--guidance-latency": "num", "--rt-priority": "num",
                     "--out": "out", "--json": "flag"},
    ("hil", "plant"): {"--case": "case", "--bind": ["127.0.0.1:0", "0.0.0.0:1", "nope"], "--speed": "num",
                       "--seed": "num", "--t-max": "num", "--flights": "num", "--soak": "num",
                       "--stale-timeout": "num", "--scenario": "file:gnc/data/scenario_table2.toml",
                       "--out": "out", "--json": "flag"},
    ("hil", "proxy"): {"--profile": "file:ground_sim/data/fault_profiles/harsh.toml", "--seed": "num",
                       "--listen-plant": ["127.0.0.1:0", "1.2.3.4:5"], "--timeout": "num", "--out": "out"},
    ("hil", "run"): {"--case": "case", "--fault-profile": "file:ground_sim/data/fault_profiles/loss.toml",
                     "--fault-seed": "num", "--speed": "num", "--t-max": "num", "--timeout": "num",
                     "--scenario": "file:gnc/data/scenario_table2.toml", "--out": "out", "--json": "flag",
                     "--lockstep": "flag"},
    ("hil", "soak"): {"--minutes": "num", "--sample-s": "num", "--fault-profile": ["none", "nope"],
                      "--out": "out"},
}


def _value(draw, spec, d: Path):
    if isinstance(spec, list):
        return draw(st.sampled_from(spec))
    if spec == "num":
        return draw(st.sampled_from(NUMBERS))
    if spec == "case":
        return draw(st.sampled_from(CASES))
    if spec == "out":
        return draw(st.sampled_from(_outs(d)))
    if spec.startswith("file:"):
        return draw(st.sampled_from(_paths(d, spec[5:])))
    raise ValueError(spec)


@st.composite
def command_lines(draw, d: Path):
    cmd = draw(st.sampled_from(sorted(OPTIONS)))
    opts = OPTIONS[cmd]
    names = draw(st.lists(st.sampled_from(sorted(opts)), min_size=0, max_size=5, unique=True))
    argv = list(cmd)
    for n in names:
        spec = opts[n]
        if spec == "flag":
            argv.append(n)
        elif n == "":
            argv.append(_value(draw, spec, d))
        else:
            argv += [n, _value(draw, spec, d)]
    if draw(st.booleans()):     # a guaranteed-bad element, so that most lines stop before the work
        argv += draw(st.sampled_from([["--out", str(d / "a_file")], ["--bogus-option"], ["--nodes", "0"],
                                      ["--seed", "-3"], ["--out", str(d / "foreign")]]))
    if draw(st.integers(0, 9)) == 0:
        argv.insert(draw(st.integers(0, len(argv))), draw(st.text(max_size=6)))
    if cmd == ("envelope",) and "--out" not in argv:    # its default folder is ./out/envelope: keep tests out
        argv += ["--out", str(d / "envelope_out")]
    return argv


def _alarm(signum, frame):
    raise TimeoutError("rlv main took longer than 30 s (a hang)")


def run_main(argv) -> tuple[object, str, str]:
    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(30)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except ReachedWork:
                code = "reached"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return code, out.getvalue(), err.getvalue()


def check_policy(argv, code, err: str) -> None:
    assert "Traceback" not in err, f"traceback for {argv}:\n{err}"
    assert code in (0, 2, "reached"), f"exit code {code!r} for {argv}:\n{err}"
    if code == 2:
        lines = [ln for ln in err.split("\n") if ln.strip() and not ln.startswith("rlv: compiling")]
        assert lines and " error: " in lines[-1] and lines[-1].startswith("rlv"), f"{argv}: {err!r}"
        if not lines[0].startswith("usage:"):
            assert len(lines) == 1, f"more than one error line for {argv}: {err!r}"


@FUZZ
@given(data=st.data())
def test_random_command_lines_follow_the_error_policy(data, files, stubbed, tmp_path_factory):
    argv = data.draw(command_lines(files), label="argv")
    before = set(os.listdir(ROOT))
    code, out, err = run_main(argv)
    check_policy(argv, code, err)
    assert set(os.listdir(ROOT)) == before, f"{argv} wrote into the source tree"


@pytest.mark.parametrize("argv, needle", [
    (["solve", "--nodes", "0"], "--nodes"),
    (["solve", "--nodes", "100000000"], "K must be"),                      # resource limits, up front
    (["montecarlo", "--runs", "1000000000", "--workers", "0"], "runs"),
    (["montecarlo", "--runs", "3", "--workers", "100000"], "--workers"),
    (["solve", "--budget", "nan"], "--budget"),
    (["solve", "--case", "Nope"], "Nope"),
    (["solve", "--scenario", "{d}/bad_utf8.toml"], "bad_utf8.toml: not UTF-8"),
    (["solve", "--scenario", "{d}/bad_syntax.toml"], "bad_syntax.toml: not valid TOML"),
    (["solve", "--vehicle", "{d}"], "is a directory"),
    (["solve", "--out", "{d}/a_file"], "--out"),
    (["solve", "--out", "{d}/a_file/sub"], "--out"),
    (["solve", "--out", "{d}/foreign"], "not an rlv output folder"),
    (["replay", "{d}/long_replay.toml"], "duration_s"),
    (["sim", "--t-max", "-1"], "--t-max"),
    (["sim", "--run", "3"], "--from-campaign"),
    (["sim", "--from-campaign", "{d}", "--run", "0"], "manifest.json"),
    (["montecarlo", "--runs", "2", "--case", "x;wind=hurricane", "--workers", "0"], "--case"),
    (["montecarlo", "--runs", "2", "--resume"], "--resume"),
    (["hil", "fsw", "--bind", "0.0.0.0:47101"], "loopback"),
    (["hil", "run", "--fault-profile", "nope"], "nope"),
])
def test_known_bad_lines_name_the_problem(argv, needle, files, stubbed):
    """The issue's cases, each one line naming the file or option, exit code 2, before the work."""
    argv = [a.replace("{d}", str(files)) for a in argv]
    code, out, err = run_main(argv)
    check_policy(argv, code, err)
    assert code == 2 and needle in err, (argv, code, err)


@pytest.mark.parametrize("argv, needle", [
    (["replay", "{d}/long_replay.toml"], "duration_s"),
    (["solve", "--scenario", "{d}/heavy_scenario.toml", "--nodes", "10"], "initial.mass_kg"),
    (["sim", "--scenario", "{d}/heavy_scenario.toml"], "mass_kg"),
    (["montecarlo", "--runs", "2", "--case", "x;wind=hurricane", "--workers", "0"], "--case"),
])
def test_bad_input_is_one_line_even_with_cold_kernels(argv, needle, files, stubbed, monkeypatch):
    """On a fresh install every kernel cache is cold: the "compiling kernels" note comes only after the input
    has been checked, so bad input still gets exactly one stderr line (CI on a clean clone caught replay
    announcing the compile before reading its scenario)."""
    import ground_sim.progress as progress
    monkeypatch.setattr(progress, "cold_kernel_groups", lambda groups=("guidance",): list(groups))
    monkeypatch.setattr(progress, "_SAID", set())
    argv = [a.replace("{d}", str(files)) for a in argv]
    code, out, err = run_main(argv)
    assert code == 2 and needle in err, (argv, code, err)
    assert len(err.strip().splitlines()) == 1, err


@pytest.fixture(scope="module")
def warm_guidance():
    """Compile (or load) the guidance kernels outside the per-line alarm (a cold cache takes ~40 s)."""
    from gnc.guidance.problem import GuidanceProblem
    from gnc.guidance.scvx import SCvxGuidance
    SCvxGuidance(GuidanceProblem.from_files("SCVxTime1", nodes=10))


@pytest.mark.parametrize("mass_kg", ["1e6", "14000.5"])
def test_initial_mass_above_the_wet_mass_is_exit_2_naming_file_and_field(files, warm_guidance, mass_kg):
    """``rlv solve`` of a scenario heavier than the vehicle's wet mass (even by 0.5 kg): refused before any
    work, one line naming the scenario file and ``initial.mass_kg``, exit 2."""
    path = files / f"heavy_{mass_kg}.toml"
    path.write_text((ROOT / "gnc/data/scenario_table2.toml").read_text()
                    .replace("mass_kg = 14000.0", f"mass_kg = {mass_kg}"))
    code, out, err = run_main(["solve", "--scenario", str(path), "--nodes", "10"])
    assert code == 2 and str(path) in err and "initial.mass_kg" in err and "wet" in err, err
    assert len(err.strip().splitlines()) == 1 and not out.strip()


def _rlv(*argv, timeout=120):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "ground_sim.cli", *argv], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=os.getcwd())


@pytest.mark.parametrize("argv, code", [
    (["--help"], 0), (["--version"], 0), ([], 2), (["solve", "--nodes", "0"], 2),
    (["hil", "fsw", "--bind", "0.0.0.0:47101", "--timeout", "1"], 2),
])
def test_exit_codes_end_to_end(argv, code):
    p = _rlv(*argv)
    assert p.returncode == code, (argv, p.returncode, p.stderr)
    assert "Traceback" not in p.stderr


def test_replay_memory_bound_end_to_end(files):
    p = _rlv("replay", str(files / "long_replay.toml"))
    assert p.returncode == 2 and "duration_s" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
