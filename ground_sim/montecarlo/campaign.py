"""The campaign driver: draw inputs, submit runs to an executor, record every finished run, summarise.

ONE code path whatever the executor (:mod:`ground_sim.montecarlo.executors`): inputs are drawn here, in the
driver, from the campaign seed and the run index only (:func:`ground_sim.montecarlo.dispersions.draw_run_inputs`),
so they are bitwise identical for any executor, worker count or completion order; the table is sorted by index.
"""
from __future__ import annotations

import dataclasses
import datetime
import json
import math
import sys
import time
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from gnc.config import ConfigError
from ground_sim.manifest import read_git_state
from ground_sim.montecarlo.dispersions import (CampaignFile, RunInputs, draw_run_inputs, load_campaign_file,
                                               parse_campaign_table)
from ground_sim.montecarlo.checks import check_case, check_trusted
from ground_sim.montecarlo.executors import Executor, check_scheduler, make_executor
from ground_sim.montecarlo.runners import resolve_run_function, run_function_name
from ground_sim.montecarlo.store import FIRST_COLUMNS, CampaignStore, atomic_write_text
from ground_sim.montecarlo.summary import evaluate, plot_campaign, summarize
from ground_sim.montecarlo.interrupts import sigterm_as_interrupt
from ground_sim.montecarlo.outcomes import completed_outcomes
from ground_sim.montecarlo.worker import RunTimeout

__all__ = ["CampaignSpec", "CampaignResult", "CampaignRun", "run_campaign", "load_campaign_run", "spec_from_manifest",
           "journal_row", "table_rows", "HARD_TIMEOUT_GRACE", "code_version"]

FORMAT = "rlv-montecarlo/1"
#: most runs of one campaign (every pending run is submitted up front: the bound keeps that in memory)
MAX_RUNS = 1_000_000


def HARD_TIMEOUT_GRACE(timeout_s: float) -> float:
    """Extra time after the soft timeout before the local pool kills a worker that does not return to Python."""
    return max(2.0, 0.25 * timeout_s)


@dataclass(frozen=True)
class CampaignSpec:
    runs: int
    seed: int = 1
    case: str | None = None
    file: CampaignFile = dataclasses.field(default_factory=load_campaign_file)
    run_function: str = dataclasses.field(default_factory=lambda: run_function_name(None))
    timeout_s: float | None = None          # None: the file's [campaign].run_timeout_s

    def __post_init__(self):
        if not (isinstance(self.runs, int) and 1 <= self.runs <= MAX_RUNS):
            raise ConfigError(f"runs: must be an integer in [1, {MAX_RUNS}], got {self.runs!r}")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ConfigError(f"seed: must be an integer >= 0, got {self.seed!r}")
        object.__setattr__(self, "run_function", run_function_name(self.run_function))
        t = self.file.run_timeout_s if self.timeout_s is None else float(self.timeout_s)
        if not (t > 0 and math.isfinite(t)):
            raise ConfigError(f"timeout: must be a finite number of seconds > 0, got {self.timeout_s!r}")
        object.__setattr__(self, "timeout_s", t)
        check_case(self.run_function, self.case)     # a bad --case is one error, not N failed runs

    def inputs(self, index: int) -> RunInputs:
        return draw_run_inputs(self.file.dispersions, self.seed, index, self.case)

    def manifest(self) -> dict:
        """The campaign's ``manifest.json``: what it is (seed, case, run function, dispersions) and how it was
        made (the fields of every ``rlv`` manifest, :func:`ground_sim.manifest.build_manifest`)."""
        from ground_sim.manifest import build_manifest
        common = build_manifest("montecarlo", guidance={"mode": "deterministic"} if "closed_loop" in
                                self.run_function else None)
        common["manifest_format"] = common.pop("format")
        m = {"format": FORMAT, "runs": self.runs, "seed": self.seed, "case": self.case,
             "run_function": self.run_function, "timeout_s": self.timeout_s,
             "dispersions_digest": self.file.digest(), "dispersions_source": self.file.source,
             "campaign_file": self.file.to_table(), "created_utc": common["started_utc"],
             "numpy": common["packages"]["numpy"], "host": common["machine"]["host"],
             "code_version": code_version()}
        m.update({k: v for k, v in common.items() if k not in m})
        return m


def code_version() -> str | None:
    """``git`` commit of the source tree (``+dirty`` with uncommitted changes), or None outside a checkout.

    Asked anew at each call (:func:`ground_sim.manifest.read_git_state`): a re-fly compares it with the
    campaign's recorded one.

    Returns
    -------
    str or None
        ``sha`` or ``sha+dirty``.
    """
    g = read_git_state(Path(__file__).resolve().parents[2])
    if g["commit"] is None:
        return None
    return g["commit"] + ("+dirty" if g["dirty"] else "")


def spec_from_manifest(m: dict, trust: bool = False, where="campaign", **override) -> CampaignSpec:
    """The spec recorded in manifest ``m`` (``override``: the non-None values replace the recorded ones).  The
    recorded run function must be a registered one unless ``trust`` (``--trust-manifest``)."""
    if not isinstance(m, dict) or m.get("format") != FORMAT:
        got = m.get("format") if isinstance(m, dict) else type(m).__name__
        raise ConfigError(f"{where}/manifest.json: unknown campaign format {got!r} (expected {FORMAT!r})")
    missing = [k for k in ("campaign_file", "runs", "seed", "case", "run_function", "timeout_s") if k not in m]
    if missing:
        raise ConfigError(f"{where}/manifest.json: missing field(s) {missing}")
    if override.get("run_function") is None:
        check_trusted(run_function_name(m["run_function"]), trust, where)
    f = parse_campaign_table(m["campaign_file"], "manifest.campaign_file")
    f = dataclasses.replace(f, source=m.get("dispersions_source", ""))
    kw = dict(runs=m["runs"], seed=m["seed"], case=m["case"], file=f, run_function=m["run_function"],
              timeout_s=m["timeout_s"])
    kw.update({k: v for k, v in override.items() if v is not None})
    return CampaignSpec(**kw)


def _check_same(old: CampaignSpec, new: CampaignSpec, where: Path) -> None:
    diffs = []
    if old.seed != new.seed:
        diffs.append(f"seed {new.seed} != {old.seed}")
    if old.case != new.case:
        diffs.append(f"case {new.case!r} != {old.case!r}")
    if old.run_function != new.run_function:
        diffs.append(f"run function {new.run_function!r} != {old.run_function!r}")
    if old.file.digest() != new.file.digest():
        diffs.append("dispersions differ")
    if diffs:
        raise ConfigError(f"{where}: --resume of a different campaign ({'; '.join(diffs)}); use another --out")


# ---------------------------------------------------------------------------------------------- rows
def journal_row(inputs: RunInputs, outcome: dict) -> dict:
    metrics = dict(outcome.get("metrics") or {})
    row = {"index": inputs.index, "status": outcome["status"], "failure": outcome.get("failure"),
           "event": metrics.pop("event", None), "wall_s": float(outcome.get("wall_s", 0.0)),
           "cpu_s": float(outcome.get("cpu_s", math.nan)), "worker": outcome.get("worker")}
    row.update(inputs.flat())
    for k, v in metrics.items():
        row[f"metric.{k}" if (k in FIRST_COLUMNS or k.startswith("in.")) else k] = v
    return row


def table_rows(journal: dict[int, dict], spec: CampaignSpec) -> list[dict]:
    """Journal rows of runs ``< spec.runs`` with the derived ``success`` / ``criteria_missed`` columns."""
    out = []
    for i in sorted(journal):
        if i >= spec.runs:
            continue
        r = dict(journal[i])
        ok, missed = evaluate(r, spec.file.criteria)
        r["success"] = ok
        r["criteria_missed"] = ";".join(missed) or None
        out.append(r)
    return out


def _failure_outcome(exc: BaseException) -> dict:
    name = type(exc).__name__
    if isinstance(exc, RunTimeout):
        reason = str(exc)
    elif name == "WorkerDied":
        reason = f"worker died: {exc}"
    elif name == "KilledWorker":
        reason = f"worker died: dask KilledWorker ({exc})"
    elif name == "CancelledError":
        reason = "cancelled"
    else:
        reason = f"{name}: {exc}"
    return {"status": "failed", "failure": reason, "metrics": {}, "wall_s": math.nan, "cpu_s": math.nan, "worker": None}


# ---------------------------------------------------------------------------------------------- progress
class Progress:
    def __init__(self, total: int, already: int, stream: TextIO | None, every_s: float = 2.0):
        self.total, self.already, self.stream, self.every_s = total, already, stream, every_s
        self.t0 = time.monotonic()
        self.last = -math.inf
        self.n = 0
        self.ok = self.failed = self.success = 0

    def add(self, row: dict, success: bool) -> None:
        self.n += 1
        if row["status"] == "ok":
            self.ok += 1
        else:
            self.failed += 1
        self.success += bool(success)
        now = time.monotonic()
        if self.stream is not None and (now - self.last >= self.every_s or self.already + self.n >= self.total):
            self.last = now
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    @property
    def rate_per_min(self) -> float:
        dt = time.monotonic() - self.t0
        return 60.0 * self.n / dt if dt > 0 else 0.0

    def line(self) -> str:
        done = self.already + self.n
        rate = self.rate_per_min
        left = self.total - done
        eta = left / rate * 60.0 if rate > 0 else math.inf
        eta_s = "--" if not math.isfinite(eta) else (f"{eta / 60:.0f}m{eta % 60:02.0f}s" if eta >= 60 else f"{eta:.0f}s")
        return (f"montecarlo: {done}/{self.total} runs ({self.ok} ok, {self.failed} failed, {self.success} within "
                f"criteria this session)  {rate:.1f} runs/min  ETA {eta_s}")


# ---------------------------------------------------------------------------------------------- driver
@dataclass
class CampaignResult:
    spec: CampaignSpec
    summary: dict
    rows: list[dict]
    out_dir: Path | None
    table_path: Path | None
    interrupted: bool

    @property
    def exit_code(self) -> int:
        """0: criteria met; 1: not met (or runs missing); 130: interrupted."""
        if self.interrupted:
            return 130
        return 0 if self.summary.get("criteria_met") else 1


def run_campaign(spec: CampaignSpec, out_dir: str | Path | None = None, *, workers: int | None = None,
                 scheduler: str | None = None, executor: Executor | None = None, resume: bool = False,
                 progress: TextIO | None = sys.stderr, checkpoint_every: int = 25, plots: bool = True,
                 dask_processes: bool = True, trust_manifest: bool = False) -> CampaignResult:
    """Run (or ``resume``) a campaign into ``out_dir`` (``None``: a temporary directory, removed afterwards).

    ``executor``: an :class:`~ground_sim.montecarlo.executors.Executor` (not closed here); else one is made from
    ``workers`` / ``scheduler`` (:func:`~ground_sim.montecarlo.executors.make_executor`) and closed at the end.
    A ``KeyboardInterrupt`` (Ctrl-C) or, in the main thread, ``SIGTERM`` stops the campaign after recording every
    finished run (``interrupted = True``).
    """
    import tempfile
    tmp = None
    if out_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="rlv-montecarlo-")
        out_dir = tmp.name
    out = Path(out_dir)
    store = CampaignStore(out)
    resolve_run_function(spec.run_function)          # fail early on a bad name, before anything is written
    if executor is None:
        check_scheduler(scheduler, workers)
    store.lock()                                     # held to the end: one campaign process per folder
    try:
        return _run_locked(spec, out, store, tmp, workers, scheduler, executor, resume, progress,
                           checkpoint_every, plots, dask_processes, trust_manifest)
    finally:
        store.unlock()
        if tmp is not None:
            tmp.cleanup()


def _resume_session() -> dict:
    from ground_sim.manifest import build_manifest
    m = build_manifest("montecarlo")
    return {k: m[k] for k in ("started_utc", "argv", "version", "git_commit", "git_dirty", "machine")}


def _run_locked(spec, out, store, tmp, workers, scheduler, executor, resume, progress, checkpoint_every, plots,
                dask_processes, trust_manifest) -> CampaignResult:
    if store.exists():
        if not resume:
            raise ConfigError(f"{out}: already holds a campaign (manifest.json); pass --resume to continue it "
                              f"or choose another --out")
        man = store.read_manifest()
        old = spec_from_manifest(man, trust=trust_manifest or man.get("run_function") == spec.run_function,
                                 where=out)
        _check_same(old, spec, out)
        man.update(runs=spec.runs, timeout_s=spec.timeout_s)
        man.setdefault("resumes", []).append(_resume_session())
        store.write_manifest(man)
    else:
        if out.exists() and any(out.glob("runs.*")):
            raise ConfigError(f"{out}: holds run files but no manifest.json; choose another --out")
        store.write_manifest(spec.manifest())

    journal = {i: r for i, r in store.read_journal().items()}
    todo = [i for i in range(spec.runs) if i not in journal]
    already = sum(1 for i in journal if i < spec.runs)
    prog = Progress(spec.runs, already, progress)
    own = executor is None
    interrupted = False
    t_start = time.monotonic()
    desc = "none (nothing to run)"
    table_path = None
    store.open_journal()
    with sigterm_as_interrupt():
        try:
            if todo:
                if own:
                    executor = make_executor(workers, scheduler, hard_timeout_s=spec.timeout_s
                                             + HARD_TIMEOUT_GRACE(spec.timeout_s), dask_processes=dask_processes)
                desc = executor.describe()
                if progress is not None:
                    progress.write(f"montecarlo: {len(todo)} run(s) to do ({already} already recorded) on {desc}; "
                                   f"run function {spec.run_function}\n")
                    progress.flush()
                try:
                    since = 0
                    with closing(completed_outcomes(executor, spec.run_function, (spec.inputs(i) for i in todo),
                                                    spec.timeout_s, _failure_outcome)) as done:
                        for inputs, outcome in done:
                            row = journal_row(inputs, outcome)
                            store.append(row)
                            journal[inputs.index] = row
                            prog.add(row, evaluate(row, spec.file.criteria)[0])
                            since += 1
                            if since >= checkpoint_every:
                                table_path = store.write_table(table_rows(journal, spec))
                                since = 0
                except KeyboardInterrupt:
                    interrupted = True
                    if progress is not None:
                        progress.write("montecarlo: interrupted -- every finished run is recorded; continue with "
                                       "--resume\n")
                finally:
                    if own and executor is not None:
                        executor.close()
        finally:
            store.close()
    wall = time.monotonic() - t_start
    journal = store.read_journal()      # the journal on disk is the truth (an interrupt may hit between the
    rows = table_rows(journal, spec)    # fsync'd append and the in-memory bookkeeping)
    table_path = store.write_table(rows) if rows else None
    extra = {"seed": spec.seed, "case": spec.case, "run_function": spec.run_function, "executor": desc,
             "interrupted": interrupted, "dispersed_parameters": list(spec.file.dispersions.names),
             "dispersions_source": spec.file.source, "session": {
                 "runs": prog.n, "wall_s": wall, "runs_per_minute": 60.0 * prog.n / wall if wall > 0 else None}}
    summary = summarize(rows, spec.file.criteria, spec.runs, extra=extra)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, default=float, allow_nan=True) + "\n")
    if plots and rows and tmp is None:
        summary["plots"] = [str(p) for p in plot_campaign(out, rows, spec.file.criteria)]
    return CampaignResult(spec, summary, rows, None if tmp else out, None if tmp else table_path, interrupted)


# ---------------------------------------------------------------------------------------------- re-fly
@dataclass(frozen=True)
class CampaignRun:
    """One run of a recorded campaign, ready to be re-flown exactly (``rlv sim --from-campaign DIR --run I``)."""
    inputs: RunInputs
    case: str | None
    run_function: str
    recorded: dict | None           # the run's journal row, if it was recorded
    code_version_campaign: str | None = None
    code_version_now: str | None = None

    @property
    def same_code(self) -> bool | None:
        """True when the source tree is the campaign's (a clean checkout of the same commit); None: unknown.
        Only then is a re-fly guaranteed to reproduce the recorded metrics."""
        a, b = self.code_version_campaign, self.code_version_now
        if a is None or b is None:
            return None
        return a == b and not a.endswith("+dirty")

    @property
    def index(self) -> int:
        return self.inputs.index

    def apply(self, cfg, vehicle, initial):
        """``(PlantConfig, Vehicle, InitialState)`` of this run: the nominal ones, dispersed and re-seeded."""
        return self.inputs.apply(cfg, vehicle, initial)

    def fly(self) -> dict:
        """Re-fly with the campaign's run function; returns its metrics (no timeout)."""
        return resolve_run_function(self.run_function)(self.inputs)


def load_campaign_run(campaign_dir: str | Path, index: int, trust: bool = False) -> CampaignRun:
    """Re-draw run ``index`` of the campaign in ``campaign_dir`` from its manifest; checks the re-drawn inputs
    against the recorded ones bitwise (a mismatch means the dispersion code changed since the campaign).
    ``trust``: allow an unregistered run function (see :func:`spec_from_manifest`)."""
    store = CampaignStore(campaign_dir)
    spec = spec_from_manifest(store.read_manifest(), trust=trust, where=campaign_dir)
    if not (isinstance(index, int) and 0 <= index < spec.runs):
        raise ConfigError(f"--run: index {index!r} out of range for a campaign of {spec.runs} runs (0..{spec.runs - 1})")
    inputs = spec.inputs(index)
    rec = store.read_journal().get(index)
    if rec is not None:
        bad = [k for k, v in inputs.flat().items() if rec.get(k) != v]
        if bad:
            raise ConfigError(f"{campaign_dir}: run {index}: re-drawn inputs differ from the recorded ones ({bad[:3]}"
                              f"{'...' if len(bad) > 3 else ''}); the dispersion code changed since the campaign")
    return CampaignRun(inputs, spec.case, spec.run_function, rec, store.read_manifest().get("code_version"),
                       code_version())
