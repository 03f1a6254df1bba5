"""The ``rlv`` error policy (ground_sim/errors.py, ground_sim/cli.py): expected failures are one line and exit
code 2 before any work; a bug is a traceback, a hint to report it and exit code 1; ``--out`` is checked first;
``rlv --help`` imports no sub-command (so it answers without numpy, numba or the guidance)."""
from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from gnc.config import ConfigError
from ground_sim import cli
from ground_sim.errors import BUG_HINT, expected_message, prepare_out, report_failure
from flight_sw.hil.link import LinkError

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("exc, needle", [
    (ConfigError("vehicle.toml: vehicle.mass.wet_mass_kg: must be finite"), "wet_mass_kg"),
    (FileExistsError(17, "File exists", "/x/out"), "/x/out: File exists"),
    (PermissionError(13, "Permission denied", "/root/out"), "/root/out: Permission denied"),
    (NotADirectoryError(20, "Not a directory", "/etc/passwd/out"), "/etc/passwd/out: Not a directory"),
    (LinkError("--bind: 0.0.0.0 is not a loopback address"), "loopback"),
    (MemoryError(), "out of memory"),
    (UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"), "UTF-8"),
])
def test_expected_failures_are_one_line_exit_2(exc, needle):
    err = io.StringIO()
    assert report_failure("solve", exc, err) == 2
    out = err.getvalue()
    assert out.count("\n") == 1 and out.startswith("rlv solve: error: ") and needle in out, out


@pytest.mark.parametrize("exc", [KeyError("x"), TypeError("bad operand"), AttributeError("no attribute"),
                                 ZeroDivisionError("float division by zero"), RuntimeError("boom")])
def test_a_bug_is_a_traceback_with_a_hint_exit_1(exc):
    assert expected_message(exc) is None
    try:
        raise exc
    except Exception as e:      # give it a traceback
        err = io.StringIO()
        assert report_failure("sim", e, err) == 1
    out = err.getvalue()
    assert "Traceback" in out and BUG_HINT in out.splitlines()[-1]


def test_keyboard_interrupt_is_130():
    err = io.StringIO()
    assert report_failure("study", KeyboardInterrupt(), err) == 130 and "interrupted" in err.getvalue()


def test_main_turns_a_bug_in_a_command_into_exit_1(monkeypatch, capsys):
    import ground_sim.commands.replay as replay_cmd
    monkeypatch.setattr(replay_cmd, "run", lambda args: {}["missing"])
    parser = cli.build_parser(["replay"])
    monkeypatch.setattr(cli, "build_parser", lambda argv=None: parser)
    assert cli.main(["replay"]) == 1
    err = capsys.readouterr().err
    assert "KeyError" in err and "please report it" in err


def test_out_is_checked_before_the_work(tmp_path, monkeypatch, capsys):
    """A bad --out stops the command before it runs (the issue lost a whole flight to it)."""
    import ground_sim.commands.solve as solve_cmd
    ran = []
    monkeypatch.setattr(solve_cmd, "load_problem", lambda *a, **k: ran.append(1))
    f = tmp_path / "file"
    f.write_text("x")
    for out in (f, f / "sub"):
        assert cli.main(["solve", "--out", str(out)]) == 2
    assert not ran
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("rlv solve: error: --out ") for line in err)


def _folder(path, manifest, files):
    """``path`` made, holding ``manifest.json`` (unless ``manifest`` is None) and ``files`` (name -> text)."""
    path.mkdir(parents=True, exist_ok=True)
    if manifest is not None:
        (path / "manifest.json").write_text(json.dumps(manifest))
    for name, text in files.items():
        (path / name).write_text(text)
    return path


def test_prepare_out_rules(tmp_path):
    new = prepare_out(tmp_path / "a" / "b", "solve")
    assert new.is_dir()
    _folder(new, {"command": "rlv solve"}, {"trajectory.csv": "t\n"})
    assert prepare_out(new, "solve") == new                      # the same command's output: re-used
    with pytest.raises(ConfigError, match="holds the output of `rlv solve`"):
        prepare_out(new, "sim")
    hil = _folder(tmp_path / "hil", {"command": "rlv hil run"}, {"fsw_summary.json": "{}"})
    assert prepare_out(hil, "hil fsw") == hil                    # a HIL node writes into its run's folder
    foreign = _folder(tmp_path / "home", None, {"thesis.tex": "..."})
    with pytest.raises(ConfigError, match="not an rlv output folder"):
        prepare_out(foreign, "solve")
    campaign = _folder(tmp_path / "mc", {"format": "rlv-montecarlo/1"}, {"runs.jsonl": ""})
    assert prepare_out(campaign, "montecarlo") == campaign


def test_argument_types_refuse_bad_numbers(capsys):
    for argv in (["solve", "--nodes", "0"], ["solve", "--budget", "inf"], ["sim", "--seed", "-1"],
                 ["montecarlo", "--runs", "0"], ["hil", "run", "--t-max", "nan"], ["sim", "--case", "Nope"]):
        assert cli.main(argv) == 2, argv
        assert "error: argument" in capsys.readouterr().err


def test_help_imports_no_sub_command():
    """``rlv --help`` builds the parser from the names alone: numpy and the commands stay unimported."""
    code = ("import sys, contextlib, io\nfrom ground_sim.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n    rc = main(['--help'])\n"
            "assert rc == 0 and 'montecarlo' in out.getvalue()\n"
            "heavy = [m for m in ('numpy', 'numba', 'scipy', 'gnc.guidance.scvx', 'ground_sim.commands.solve')"
            " if m in sys.modules]\nassert not heavy, heavy\n")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert p.returncode == 0, p.stderr


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("rlv ") and "Python" in out
