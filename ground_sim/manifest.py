"""How an artefact was made: the one manifest and JSON helper of every ``rlv`` command (issue 17, item 1).

Every ``--out DIR`` gets ``DIR/manifest.json`` and every ``--json`` summary a ``manifest`` key, both from
:func:`build_manifest`: project version, git commit and dirty flag (when the sources are a git checkout; else
the installed version only), Python and key package versions, the guidance mode (wall-clock budget or
deterministic), the command line, the start time, the load average and the machine (CPU model, cores).  The
Monte Carlo campaign manifest carries the same fields beside its own (``ground_sim/montecarlo/campaign.py``).

Nothing here imports numpy, scipy or numba at module level: ``rlv --version`` and ``rlv --help`` stay fast
(guarded by ``tests/unit/ground_sim/test_cli_errors.py``).
"""
from __future__ import annotations

import datetime
import functools
import json
import math
import os
import platform
import subprocess
import sys
from pathlib import Path

__all__ = ["FORMAT", "KEY_PACKAGES", "jsonable", "project_version", "git_state", "read_git_state",
           "package_versions", "cpu_model", "machine", "build_manifest", "write_manifest", "version_line", "ROOT"]

FORMAT = "rlv-manifest/1"
#: packages whose versions change numbers (solver, kernels) or artefacts (plots, tables)
KEY_PACKAGES = ("numpy", "scipy", "clarabel", "numba", "matplotlib", "pyarrow")
#: the source tree (parent of ``ground_sim/``)
ROOT = Path(__file__).resolve().parents[1]


def jsonable(x):
    """``x`` with numpy scalars/arrays as Python numbers/lists, tuples as lists, keys as strings and non-finite
    floats as ``None`` (strict JSON); anything else unknown as ``str``."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, int):
        return x
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, Path):
        return str(x)
    tolist = getattr(x, "tolist", None)       # numpy scalars and arrays
    if tolist is not None:
        return jsonable(tolist())
    return str(x)


@functools.lru_cache(maxsize=1)
def project_version() -> str:
    """Installed version of ``rlv-gnc`` (the ``pyproject.toml`` one when run from an uninstalled checkout)."""
    try:
        from importlib.metadata import PackageNotFoundError, version
        return version("rlv-gnc")
    except (ImportError, PackageNotFoundError):   # pragma: no cover - uninstalled checkout
        pass
    try:
        import tomllib
        return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    except (OSError, KeyError, ValueError):       # pragma: no cover
        return "unknown"


@functools.lru_cache(maxsize=1)
def git_state() -> dict:
    """``{"commit": sha, "dirty": bool}`` of the source tree, or ``{"commit": None, "dirty": None}`` when it is
    not a git checkout (an installed wheel) or git is missing (read once a process: :func:`read_git_state`)."""
    if not (ROOT / ".git").exists():
        return {"commit": None, "dirty": None}
    return read_git_state()


def read_git_state(root: Path = ROOT) -> dict:
    """Ask ``git`` now (uncached) for the commit and dirtiness of the checkout at ``root``.

    Parameters
    ----------
    root : Path
        Folder inside the checkout (default: the source tree).

    Returns
    -------
    dict
        ``{"commit": sha, "dirty": bool}``; ``"dirty"`` is None when ``git status`` fails, and both are None
        when ``root`` is not a git checkout or git is missing.
    """
    none = {"commit": None, "dirty": None}
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return none
        st = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                            capture_output=True, text=True, timeout=10)
        return {"commit": head.stdout.strip(), "dirty": bool(st.stdout.strip()) if st.returncode == 0 else None}
    except (OSError, subprocess.SubprocessError):
        return none


def package_versions(names=KEY_PACKAGES) -> dict:
    """Installed versions of ``names`` from the package metadata (no import; ``None``: not installed)."""
    from importlib.metadata import PackageNotFoundError, version
    out = {}
    for n in names:
        try:
            out[n] = version(n)
        except PackageNotFoundError:
            out[n] = None
    return out


@functools.lru_cache(maxsize=1)
def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; else what :mod:`platform` knows), read once a process.

    Returns
    -------
    str
        e.g. ``"AMD EPYC 7B13"``.
    """
    try:
        for line in Path("/proc/cpuinfo").read_text(errors="replace").splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    """Host, OS, CPU model, logical cores (all / usable by this process) and the 1/5/15-min load average."""
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):   # pragma: no cover - not Linux
        usable = os.cpu_count()
    try:
        load = [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):   # pragma: no cover
        load = None
    return {"host": platform.node(), "os": platform.platform(), "arch": platform.machine(), "cpu_model": cpu_model(),
            "cores": os.cpu_count(), "cores_usable": usable, "load_average": load}


def build_manifest(command: str, argv=None, guidance: dict | None = None, started: datetime.datetime | None = None,
                   **extra) -> dict:
    """The manifest of one command run.

    Parameters
    ----------
    command : str
        Sub-command, e.g. ``"solve"`` or ``"hil run"``.
    argv : list of str, optional
        The command line (default ``sys.argv``).
    guidance : dict, optional
        Guidance mode: ``{"mode": "wall-clock budget" | "deterministic", ...}`` (budget, iteration cap).
    started : datetime, optional
        Start time (default: now, UTC).
    **extra
        Further command-specific fields.

    Returns
    -------
    dict
        JSON-able manifest (``format`` = :data:`FORMAT`).
    """
    started = started or datetime.datetime.now(datetime.timezone.utc)
    argv = list(sys.argv if argv is None else argv)
    g = git_state()
    m = {"format": FORMAT, "command": f"rlv {command}", "argv": [str(a) for a in argv],
         "started_utc": started.isoformat(timespec="seconds"), "version": project_version(),
         "git_commit": g["commit"], "git_dirty": g["dirty"],
         "python": platform.python_version(), "python_implementation": platform.python_implementation(),
         "packages": package_versions(), "guidance": guidance, "machine": machine()}
    m.update(extra)
    return jsonable(m)


def write_manifest(out_dir: str | Path, manifest: dict, **fields) -> Path:
    """Write ``out_dir/manifest.json`` atomically, with ``fields`` added (``status``; with ``exit_code`` also
    ``finished_utc``, the time of this call); returns its path."""
    out = Path(out_dir)
    m = dict(manifest)
    if "exit_code" in fields:
        m["finished_utc"] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    m.update(jsonable(fields))
    path = out / "manifest.json"
    tmp = out / f".manifest.json.tmp-{os.getpid()}"
    tmp.write_text(json.dumps(m, indent=2) + "\n")
    os.replace(tmp, path)
    return path


def version_line() -> str:
    """``rlv 0.1.0 (commit 8c20c71, dirty)`` -- the answer of ``rlv --version``."""
    g = git_state()
    where = "installed package" if g["commit"] is None else \
        f"commit {g['commit'][:12]}{', dirty' if g['dirty'] else ''}"
    return f"rlv {project_version()} ({where}; Python {platform.python_version()})"
