"""The ``rlv`` command line.  Sub-commands live in ``ground_sim/commands/<name>.py``.

Only the sub-command being run is imported (``rlv --help`` lists them from :data:`COMMANDS` without importing
numpy, numba or the guidance), so ``rlv --help`` and ``rlv --version`` answer in a fraction of a second.
Errors follow one policy (:mod:`ground_sim.errors`): an expected failure is one line and exit code 2, found
before any work starts (argument types at parse time, ``--out`` before the command runs); a bug is a
traceback with a hint to report it, exit code 1.  Every ``--out`` folder gets a ``manifest.json`` and every
``--json`` summary a ``manifest`` key (:mod:`ground_sim.manifest`).
"""
from __future__ import annotations

import argparse
import datetime
import importlib
import json
import sys

#: sub-command module -> one-line help shown by ``rlv --help`` (the module is imported only when it runs)
COMMANDS = {
    "solve": "solve one guidance problem (SCvx, cold start)",
    "cases": "solve all 16 Table 1 cases; table of ToF and final mass (Figs. 3-6)",
    "replay": "propagate the 6-DoF plant open-loop with a command history",
    "sim": "closed-loop flight: plant + flight software (SIL)",
    "study": "closed-loop comparison of Figures 7-9 beside the paper's numbers",
    "hil": "hardware-in-the-loop bench: plant, flight software, fault proxy",
    "montecarlo": "Monte Carlo campaign of dispersed flights (process pool or Dask)",
    "envelope": "solve (or fly, --closed-loop) a grid of initial conditions around Table 2",
}


#: commands that write their own ``manifest.json`` (a resumable campaign folder; the CLI's fields are in it)
OWNS_MANIFEST = frozenset({"montecarlo", "envelope"})


class _VersionAction(argparse.Action):
    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings=option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from ground_sim.manifest import version_line
        print(version_line())
        parser.exit()


def _chosen(argv) -> str | None:
    for a in argv:
        if not a.startswith("-"):
            return a if a in COMMANDS else None
    return None


def build_parser(argv=None) -> argparse.ArgumentParser:
    """The parser; only the sub-command named in ``argv`` is imported (``None``: all of them)."""
    parser = argparse.ArgumentParser(prog="rlv", description="6-DoF RLV re-entry GNC: guidance, plant, closed loop")
    parser.add_argument("--version", action=_VersionAction, help="print the version, commit and Python, then exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = None if argv is None else _chosen(argv)
    for name, text in COMMANDS.items():
        if argv is not None and name != chosen and text:
            sub.add_parser(name, help=text, add_help=False)     # placeholder: never parsed
            continue
        try:
            mod = importlib.import_module(f"ground_sim.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"ground_sim.commands.{name}":
                continue  # a command module absent from this install is left out of the parser
            raise
        mod.register(sub)
    return parser


def emit(args, summary: dict, human: str) -> None:
    """Print ``summary`` as one JSON object with ``--json`` (with the run's ``manifest``), else the human text."""
    if getattr(args, "json", False):
        from ground_sim.manifest import jsonable
        out = dict(summary)
        if getattr(args, "manifest", None) is not None:
            out.setdefault("manifest", args.manifest)
        print(json.dumps(jsonable(out)))
    else:
        print(human)


def command_name(args) -> str:
    """``"solve"``, ``"hil run"``, ...: the sub-command of parsed ``args``."""
    name = getattr(args, "command", None) or "?"
    sub = getattr(args, "hil_command", None)
    return f"{name} {sub}" if sub else name


def _begin(args, argv, started) -> None:
    """Before the command runs: the manifest, and the ``--out`` folder checked, created and stamped."""
    from ground_sim.errors import prepare_out
    from ground_sim.manifest import build_manifest, write_manifest
    command = command_name(args)
    args.manifest = build_manifest(command, ["rlv", *argv], started=started)
    args.out_checked = None
    out = getattr(args, "out", None)
    # a node started by `rlv hil run` (--ready-file) writes into its parent's checked folder, which owns the
    # manifest; `rlv montecarlo` writes its own campaign manifest (ground_sim/montecarlo/campaign.py)
    if out is None or getattr(args, "ready_file", None):
        return
    args.out_checked = prepare_out(out, command)
    if not _owns_manifest(args):
        write_manifest(args.out_checked, args.manifest, status="running")


def _owns_manifest(args) -> bool:
    return getattr(args, "owns_manifest", False) or getattr(args, "command", None) in OWNS_MANIFEST


def _end(args, code: int) -> None:
    out = getattr(args, "out_checked", None)
    if out is None or _owns_manifest(args):
        return
    from ground_sim.manifest import write_manifest
    try:
        write_manifest(out, args.manifest, status="finished", exit_code=code)
    except OSError as exc:      # the folder vanished under us: say so, keep the command's own exit code
        print(f"rlv {command_name(args)}: warning: could not finish {out}/manifest.json ({exc})", file=sys.stderr)


def main(argv=None) -> int:
    """Run ``rlv`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code (never raises for bad input)."""
    from ground_sim.errors import report_failure
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    started = datetime.datetime.now(datetime.timezone.utc)
    try:
        parser = build_parser(argv)
        args = parser.parse_args(argv)
    except SystemExit as exc:        # --help, --version, or a usage error argparse already printed
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except Exception as exc:         # noqa: BLE001 -- a sub-command that does not import is a bug
        return report_failure(_chosen(argv) or "", exc)
    try:
        _begin(args, argv, started)
        code = int(args.func(args) or 0)
    except (Exception, KeyboardInterrupt) as exc:   # noqa: BLE001 -- the policy: one line (exit 2) or a bug (1)
        code = report_failure(command_name(args), exc)
    _end(args, code)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
