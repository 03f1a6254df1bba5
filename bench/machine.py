"""Machine and code description attached to every benchmark report."""
from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

from ground_sim.manifest import cpu_model, package_versions

__all__ = ["REPO", "PACKAGES", "cpu_model", "versions", "describe", "git_info"]

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("numpy", "scipy", "clarabel", "numba", "llvmlite", "cvxpy", "ecos", "matplotlib")


def versions() -> dict:
    """Installed versions of the benchmarked packages (``None``: not installed)."""
    return package_versions(PACKAGES)


def describe() -> dict:
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return dict(cpu=cpu_model(), logical_cores=os.cpu_count(), usable_cores=usable, load_average=load,
                platform=platform.platform(), python=sys.version.split()[0], implementation=platform.python_implementation(),
                versions=versions())


def git_info(repo: Path = REPO) -> dict:
    def run(*args):
        try:
            return subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True, timeout=10).stdout.rstrip("\n")
        except (OSError, subprocess.SubprocessError):
            return ""
    commit = run("rev-parse", "HEAD").strip()
    status = run("status", "--porcelain", "--untracked-files=no")
    return dict(commit=commit or None, branch=run("rev-parse", "--abbrev-ref", "HEAD").strip() or None,
                dirty=bool(status.strip()), modified=[ln[3:] for ln in status.splitlines() if ln.strip()])
