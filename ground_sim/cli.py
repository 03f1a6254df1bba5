"""The ``rlv`` command line.  Sub-commands live in ``ground_sim/commands/<name>.py``."""
from __future__ import annotations

import argparse
import importlib
import json
import sys

# module name -> sub-command; a module that fails to import is reported, not hidden
COMMANDS = ("solve", "cases", "replay", "sim", "study", "hil", "montecarlo", "envelope")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rlv", description="6-DoF RLV re-entry GNC: guidance, plant, closed loop")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"ground_sim.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"ground_sim.commands.{name}":
                continue  # not built yet
            raise
        mod.register(sub)
    return parser


def emit(args, summary: dict, human: str) -> None:
    """Print ``summary`` as one JSON object with ``--json``, else the human text."""
    if getattr(args, "json", False):
        print(json.dumps(summary, default=float))
    else:
        print(human)


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError) as exc:  # ConfigError is a ValueError
        print(f"rlv {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
