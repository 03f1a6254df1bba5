"""The ``rlv`` error policy, in one place (issue 16, item 4).

* An **expected** failure -- a bad or unreadable parameter file (missing, not UTF-8, not TOML, a wrong field),
  a bad argument, an ``--out`` that cannot be used, an address refused or in use (``LinkError``), a resource
  limit (``MemoryError``) -- is ONE line on stderr, ``rlv CMD: error: <file/field>: <what>``, exit code 2.
* Anything else is a bug: the traceback, then one line asking to report it, exit code 1.
* Ctrl-C: one line, exit code 130.

Expected failures are found before any work starts: argument values are checked by the argparse types below
and ``--out`` by :func:`prepare_out` (called by ``ground_sim.cli.main`` before the command runs).  Guarded by
``tests/unit/ground_sim/test_cli_errors.py`` and the fuzz suites in ``tests/fuzz/``.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import traceback
from pathlib import Path

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "expected_message", "report_failure",
           "prepare_out", "positive_int", "nonneg_int", "positive_float", "nonneg_float", "finite_float",
           "BUG_HINT"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
BUG_HINT = ("this is a bug in rlv, not in your input: please report it with the command line, the traceback above "
            "and the output of `rlv --version`")


def _oserror_text(exc: OSError) -> str:
    """``path: reason`` for an OSError that names a file (``FileExistsError``, ``PermissionError``, ...)."""
    if getattr(exc, "filename", None) is not None and exc.strerror:
        where = str(exc.filename)
        if getattr(exc, "filename2", None):
            where += f" -> {exc.filename2}"
        return f"{where}: {exc.strerror}"
    return str(exc) or type(exc).__name__


def expected_message(exc: BaseException) -> str | None:
    """The one-line message of an expected failure, or ``None`` when ``exc`` is a bug.

    Parameters
    ----------
    exc : BaseException
        The exception that ended the command.

    Returns
    -------
    str or None
        One line (no newline) naming the file and field, or None (a bug: show the traceback).
    """
    if isinstance(exc, MemoryError):
        return ("out of memory: an input asks for more than this machine has (check durations, rates, node counts "
                "and run counts)")
    if isinstance(exc, UnicodeDecodeError):
        return f"a file is not UTF-8 text ({exc.reason} at byte {exc.start})"
    if isinstance(exc, (ValueError, OSError)):      # ConfigError, TOMLDecodeError, LinkError (an OSError), ...
        text = _oserror_text(exc) if isinstance(exc, OSError) else str(exc)
        return " ".join(text.split()) or type(exc).__name__
    return None


def report_failure(command: str, exc: BaseException, stream=None) -> int:
    """Print ``exc`` by the policy (module docstring) and return the exit code."""
    stream = sys.stderr if stream is None else stream
    if isinstance(exc, KeyboardInterrupt):
        print(f"rlv {command}: interrupted", file=stream)
        return EXIT_INTERRUPTED
    msg = expected_message(exc)
    if msg is not None:
        print(f"rlv {command}: error: {msg}", file=stream)
        return EXIT_BAD_INPUT
    traceback.print_exception(type(exc), exc, exc.__traceback__, file=stream)
    print(f"rlv {command}: internal error ({type(exc).__name__}): {BUG_HINT}", file=stream)
    return EXIT_FAILED


# ---------------------------------------------------------------------------------------------- --out
def _bad_out(path: Path, why: str):
    from gnc.config import ConfigError
    return ConfigError(f"--out {path}: {why}")


def prepare_out(path, command: str) -> Path:
    """Check and create the ``--out`` folder of ``rlv command`` before any work starts.

    Accepted: a new folder (parents created), an empty one, or one that already holds the output of the same
    command family (its ``manifest.json`` says ``rlv <command>``; it is overwritten file by file).  Refused with
    a one-line error: an existing file, a non-empty folder that is not an ``rlv`` output (no ``manifest.json``:
    ``--out .`` or ``--out ~`` must not scatter artefacts among the user's files), another command's output,
    a folder that cannot be created or written.

    Parameters
    ----------
    path : str or Path
        The ``--out`` argument.
    command : str
        The sub-command (``"solve"``, ``"hil run"``, ...).

    Returns
    -------
    Path
        The folder, existing and writable.
    """
    p = Path(path)
    if str(path).strip() == "":
        raise _bad_out(p, "empty path")
    if p.exists() and not p.is_dir():
        raise _bad_out(p, "exists and is not a directory")
    if p.is_dir():
        man = p / "manifest.json"
        try:
            entries = [e.name for e in p.iterdir()]
        except OSError as exc:
            raise _bad_out(p, f"cannot list the folder ({exc.strerror})") from None
        if entries and not man.is_file():
            raise _bad_out(p, "the folder is not empty and holds no manifest.json (not an rlv output folder); "
                              "choose a new or empty folder")
        if man.is_file():
            other = _manifest_command(man)
            family = command.split()[0]
            if other is not None and other.split()[:2] != ["rlv", family]:
                raise _bad_out(p, f"holds the output of `{other}`, not of `rlv {command}`; choose another folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / f".rlv-write-probe-{id(p)}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise _bad_out(p, f"cannot create or write the folder ({exc.strerror or exc})") from None
    return p


def _manifest_command(man: Path) -> str | None:
    try:
        m = json.loads(man.read_text())
    except (OSError, ValueError):
        return None                    # unreadable: the command's own writer will replace it
    if not isinstance(m, dict):
        return None
    if isinstance(m.get("command"), str):
        return m["command"]
    if str(m.get("format", "")).startswith("rlv-montecarlo"):
        return "rlv montecarlo"
    return None


# ---------------------------------------------------------------------------------------------- argparse types
def _number(text: str, kind, what: str, ok=None):
    """``kind(text)``, finite, and ``ok(value)`` when given; else ``ArgumentTypeError("expected {what}, ...")``."""
    try:
        v = kind(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if (isinstance(v, float) and not math.isfinite(v)) or (ok is not None and not ok(v)):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return v


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _number(text, int, "an integer >= 1", lambda v: v >= 1)


def nonneg_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    return _number(text, int, "an integer >= 0", lambda v: v >= 0)


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    return _number(text, float, "a finite number")


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    return _number(text, float, "a finite number > 0", lambda v: v > 0)


def nonneg_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    return _number(text, float, "a finite number >= 0", lambda v: v >= 0)
