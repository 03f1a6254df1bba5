"""The envelope driver: every (case, point) of a grid on a Monte Carlo executor, recorded and resumable.

Same machinery as a Monte Carlo campaign (:mod:`ground_sim.montecarlo`): the executors of
:func:`~ground_sim.montecarlo.executors.make_executor` (local process pool by default, Dask with
``scheduler``, serial with ``workers = 0``), the guarded task :func:`~ground_sim.montecarlo.worker.execute_run`
(exception capture, per-point timeout), and the campaign directory of
:class:`~ground_sim.montecarlo.store.CampaignStore` (manifest, fsync'd journal ``runs.jsonl``, table) -- the
table here is ``points.csv``.  A ``resume`` skips the points already in the journal; the manifest must describe
the same envelope (grid digest, cases, planner, nodes, AoA settings, closed loop).
"""
from __future__ import annotations

import json
import math
import sys
import time
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from gnc.config import ConfigError
from ground_sim.envelope.grid import EnvelopeGrid, load_grid
from ground_sim.envelope.runner import FLY_FUNCTION, SOLVE_FUNCTION, EnvelopeInputs
from ground_sim.montecarlo.campaign import code_version
from ground_sim.montecarlo.executors import check_scheduler, make_executor
from ground_sim.montecarlo.store import CampaignStore, atomic_write_text, write_table
from ground_sim.montecarlo.interrupts import sigterm_as_interrupt
from ground_sim.montecarlo.outcomes import completed_outcomes
from ground_sim.montecarlo.worker import RunTimeout

__all__ = ["EnvelopeSpec", "EnvelopeResult", "run_envelope", "DEFAULT_CASES", "FORMAT"]

FORMAT = "rlv-envelope/1"
DEFAULT_CASES = ("SCVxTime1", "LosslessTime2")


@dataclass(frozen=True)
class EnvelopeSpec:
    grid: EnvelopeGrid = field(default_factory=load_grid)
    cases: tuple = DEFAULT_CASES
    planner: str = "scvx"
    nodes: int | None = None
    fsw_aoa: bool = True
    closed_loop: bool = False
    timeout_s: float = 300.0
    grid_source: str = ""
    guidance_file: str | None = None      # guidance settings TOML (e.g. algorithm = "ptr"); None: shipped

    def __post_init__(self):
        from gnc.guidance.cases import get_case
        if self.planner not in ("scvx", "lcvx"):
            raise ConfigError(f"--planner: expected scvx or lcvx, got {self.planner!r}")
        if self.closed_loop and (self.planner != "scvx" or self.guidance_file):
            raise ConfigError("--planner / --guidance: apply to guidance solves; --closed-loop flies the flight "
                              "software's own guidance")
        object.__setattr__(self, "cases", tuple(get_case(c).name for c in self.cases))
        if not self.cases:
            raise ConfigError("--case: at least one case")
        if self.nodes is not None and self.nodes < 3:
            raise ConfigError(f"--nodes: K must be >= 3 (got {self.nodes})")
        if not (self.timeout_s > 0 and math.isfinite(self.timeout_s)):
            raise ConfigError(f"--timeout: must be a positive number of seconds, got {self.timeout_s!r}")

    @property
    def run_function(self) -> str:
        return FLY_FUNCTION if self.closed_loop else SOLVE_FUNCTION

    def inputs(self) -> list[EnvelopeInputs]:
        from ground_sim.envelope.grid import DIMENSIONS
        pts = self.grid.points_table()
        g = self.grid
        out = []
        for ci, case in enumerate(self.cases):
            for pi, p in enumerate(pts):
                out.append(EnvelopeInputs(
                    index=ci * len(pts) + pi, point_index=pi, case=case, point=tuple(p[d] for d in DIMENSIONS),
                    planner=self.planner, nodes=self.nodes, fsw_aoa=self.fsw_aoa, guidance_file=self.guidance_file,
                    check=(g.check.position_m, g.check.velocity_m_s, g.check.mass_kg),
                    landing=(g.landing.lateral_error_m, g.landing.speed_m_s)))
        return out

    def identity(self) -> dict:
        """What a resume must match."""
        return {"format": FORMAT, "grid_digest": self.grid.digest(), "cases": list(self.cases),
                "planner": self.planner, "nodes": self.nodes, "fsw_aoa": self.fsw_aoa, "closed_loop": self.closed_loop,
                "guidance_settings": self._settings_table()}

    def _settings_table(self) -> dict:
        """The guidance settings the points are solved with (a resume must use the same)."""
        import dataclasses
        from gnc import config
        return dataclasses.asdict(config.load_guidance(self.guidance_file))

    def manifest(self) -> dict:
        """The envelope's ``manifest.json``: what it is (:meth:`identity`, the grid) and how it was made (the
        fields of every ``rlv`` manifest, :func:`ground_sim.manifest.build_manifest`)."""
        from ground_sim.manifest import build_manifest
        mode = ({"mode": "deterministic", "note": "flight software with budget_mode = iterations"}
                if self.closed_loop else {"mode": "iteration cap", "budget_s": 120.0, "planner": self.planner})
        common = build_manifest("envelope", guidance=mode)
        common["manifest_format"] = common.pop("format")
        m = self.identity()
        m.update({"grid": self.grid.to_table(), "grid_source": self.grid_source, "timeout_s": self.timeout_s,
                  "run_function": self.run_function, "points_per_case": len(self.grid.points_table()),
                  "created_utc": common["started_utc"], "code_version": code_version()})
        m.update({k: v for k, v in common.items() if k not in m})
        return m


@dataclass
class EnvelopeResult:
    spec: EnvelopeSpec
    summary: dict
    rows: list
    out_dir: Path | None
    interrupted: bool


def _row(inputs: EnvelopeInputs, outcome: dict) -> dict:
    m = dict(outcome.get("metrics") or {})
    row = {"index": inputs.index, "run_status": outcome["status"], "failure": outcome.get("failure"),
           "wall_s": outcome.get("wall_s"), "worker": outcome.get("worker")}
    row.update(inputs.flat())
    row["status"] = m.pop("status", "failed" if outcome["status"] != "ok" else None)
    row["converged"] = bool(m.pop("converged", False))
    row.update(m)
    return row


def _failure(exc: BaseException) -> dict:
    reason = str(exc) if isinstance(exc, RunTimeout) else f"{type(exc).__name__}: {exc}"
    return {"status": "failed", "failure": reason, "metrics": {}, "wall_s": math.nan, "worker": None}


class Progress:
    """``envelope: done/total points, converged so far`` every ``every_s`` seconds and at the end."""

    def __init__(self, total: int, done: int, converged: int, stream: TextIO | None, label: str, every_s=2.0):
        self.total, self.done, self.conv, self.stream, self.label, self.every_s = total, done, converged, stream, \
            label, every_s
        self.last = -math.inf

    def add(self, row: dict) -> None:
        self.done += 1
        self.conv += bool(row.get("converged"))
        now = time.monotonic()
        if self.stream is not None and (now - self.last >= self.every_s or self.done >= self.total):
            self.last = now
            self.stream.write(f"envelope: {self.done}/{self.total} points done, {self.conv} {self.label} so far\n")
            self.stream.flush()


def run_envelope(spec: EnvelopeSpec, out_dir: str | Path, *, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False, progress: TextIO | None = sys.stderr,
                 plots: bool = True) -> EnvelopeResult:
    """Run (or ``resume``) the envelope into ``out_dir``; returns the summary and the rows (index order).

    Ctrl-C or (in the main thread) SIGTERM stops it after recording every finished point (``interrupted``)."""
    from ground_sim.envelope.report import plot_envelope, summarize
    out = Path(out_dir)
    store = CampaignStore(out)
    check_scheduler(scheduler, workers)
    if store.exists():
        if not resume:
            raise ConfigError(f"{out}: already holds an envelope (manifest.json); pass --resume or another --out")
        old = store.read_manifest()
        diff = [k for k, v in spec.identity().items() if old.get(k) != v]
        if diff:
            raise ConfigError(f"{out}: --resume of a different envelope ({', '.join(diff)} differ)")
    else:
        store.write_manifest(spec.manifest())
    journal = store.read_journal()
    todo = [i for i in spec.inputs() if i.index not in journal]
    total = len(spec.inputs())
    label = "landed" if spec.closed_loop else "converged"
    prog = Progress(total, total - len(todo), sum(bool(r.get("converged")) for r in journal.values()), progress, label)
    interrupted = False
    t0 = time.monotonic()
    desc = "none (nothing to run)"
    store.open_journal()
    with sigterm_as_interrupt():
        try:
            if todo:
                ex = make_executor(workers, scheduler,
                                   hard_timeout_s=spec.timeout_s + max(2.0, 0.25 * spec.timeout_s))
                desc = ex.describe()
                if progress is not None:
                    progress.write(f"envelope: {len(todo)} point(s) to do ({total - len(todo)} already recorded) on "
                                   f"{desc}\n")
                try:
                    with closing(completed_outcomes(ex, spec.run_function, todo, spec.timeout_s, _failure)) as done:
                        for inp, outcome in done:
                            row = _row(inp, outcome)
                            store.append(row)
                            prog.add(row)
                except KeyboardInterrupt:
                    interrupted = True
                    if progress is not None:
                        progress.write("envelope: interrupted -- finished points are recorded; continue with "
                                       "--resume\n")
                finally:
                    ex.close()
        finally:
            store.close()
    rows = sorted(store.read_journal().values(), key=lambda r: r["index"])
    if rows:
        write_table(out / "points", rows, fmt="csv")
    summary = summarize(spec, rows, total)
    summary.update({"executor": desc, "interrupted": interrupted, "session_wall_s": time.monotonic() - t0,
                    "out_dir": str(out)})
    if plots and rows:
        summary["plots"] = [str(p) for p in plot_envelope(out, spec, rows)]
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, default=float) + "\n")
    return EnvelopeResult(spec, summary, rows, out, interrupted)
