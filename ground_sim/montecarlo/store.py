"""Campaign directory: manifest, crash-safe journal of finished runs, the results table.

Layout of ``--out DIR``::

    manifest.json   what the campaign is (seed, case, run function, dispersions, criteria); written once,
                    atomically; ``--resume`` refuses a different campaign
    runs.jsonl      the journal: one JSON object per FINISHED run (ok or failed), appended, flushed and fsync'd
                    before the next result is taken -- a crash, SIGKILL or Ctrl-C loses no finished run; a torn
                    last line (killed mid-write) is ignored on reading
    runs.parquet    the table, one row per run sorted by index (pyarrow present) -- or runs.csv otherwise;
                    rewritten atomically (temporary file, fsync, rename) at checkpoints and at the end
    summary.json    success rate, percentiles, worst runs (:mod:`ground_sim.montecarlo.summary`)
    *.png           plots

JSON keeps floats exactly (``repr`` round trip), so the journal, the table and a re-draw of the inputs agree
bitwise.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

from gnc.config import ConfigError

__all__ = ["CampaignStore", "atomic_write_bytes", "atomic_write_text", "table_columns", "write_table",
           "read_table", "pyarrow_available", "FIRST_COLUMNS"]

FIRST_COLUMNS = ("index", "status", "failure", "success", "criteria_missed", "event", "wall_s", "cpu_s", "worker")


def pyarrow_available() -> bool:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


# ---------------------------------------------------------------------------------------------- table
def table_columns(rows: list[dict]) -> list[str]:
    """Fixed first columns, then inputs (``in.*`` in draw order), then metrics in order of first appearance."""
    seen: dict[str, None] = {}
    for r in rows:
        for k in r:
            seen.setdefault(k, None)
    first = [c for c in FIRST_COLUMNS if c in seen]
    ins = [c for c in seen if c.startswith("in.")]
    rest = [c for c in seen if c not in first and not c.startswith("in.")]
    return first + ins + rest


def _column_type(values) -> str:
    kinds = {type(v) for v in values if v is not None}
    if not kinds:
        return "null"
    if kinds == {bool}:
        return "bool"
    if kinds <= {int}:
        return "int"
    if kinds <= {int, float}:
        return "float"
    return "str"


def _cell_str(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return str(v)


def write_table(path_stem: Path, rows: list[dict], fmt: str | None = None) -> Path:
    """Write ``rows`` (sorted by index) to ``<stem>.parquet`` (pyarrow) or ``<stem>.csv``, atomically."""
    fmt = fmt or ("parquet" if pyarrow_available() else "csv")
    rows = sorted(rows, key=lambda r: r["index"])
    cols = table_columns(rows)
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq
        arrays, fields = [], []
        for c in cols:
            vals = [r.get(c) for r in rows]
            t = _column_type(vals)
            if t == "float":
                vals = [None if v is None else float(v) for v in vals]
                typ = pa.float64()
            elif t == "int":
                typ = pa.int64()
            elif t == "bool":
                typ = pa.bool_()
            else:
                vals = [None if v is None else (v if isinstance(v, str) else _cell_str(v)) for v in vals]
                typ = pa.string()
            arrays.append(pa.array(vals, type=typ))
            fields.append(pa.field(c, typ))
        table = pa.Table.from_arrays(arrays, schema=pa.schema(fields))
        buf = pa.BufferOutputStream()
        pq.write_table(table, buf)
        path = Path(f"{path_stem}.parquet")
        atomic_write_bytes(path, buf.getvalue().to_pybytes())
        return path
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell_str(r.get(c)) for c in cols])
    path = Path(f"{path_stem}.csv")
    atomic_write_text(path, out.getvalue())
    return path


def _parse_cell(s: str):
    if s == "":
        return None
    if s in ("true", "false"):
        return s == "true"
    try:
        return int(s)
    except ValueError:
        pass
    try:
        return float(s)
    except ValueError:
        return s


def read_table(path: str | Path) -> list[dict]:
    """Rows of a results table (``.parquet`` or ``.csv``) as dicts (missing cells: ``None``)."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq
        return pq.read_table(path).to_pylist()
    with path.open(newline="") as fh:
        rd = csv.reader(fh)
        header = next(rd)
        return [{c: _parse_cell(v) for c, v in zip(header, row)} for row in rd]


# ---------------------------------------------------------------------------------------------- store
class CampaignStore:
    """One campaign directory (see the module docstring)."""

    def __init__(self, out_dir: str | Path):
        self.dir = Path(out_dir)
        self.manifest_path = self.dir / "manifest.json"
        self.journal_path = self.dir / "runs.jsonl"
        self.lock_path = self.dir / "campaign.lock"
        self._fh = None
        self._lock = None

    # -- lock: one campaign process per folder (a second --resume while one runs would fly runs twice)
    def lock(self) -> None:
        """Take the folder's exclusive lock (``fcntl.flock`` on ``campaign.lock``, released by :meth:`unlock`
        or when the process dies); ConfigError if another process holds it.  Guarded by
        ``tests/unit/ground_sim/montecarlo/test_campaign_checks.py::test_second_campaign_on_a_locked_folder``."""
        import fcntl
        self.dir.mkdir(parents=True, exist_ok=True)
        fh = open(self.lock_path, "a+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            raise ConfigError(f"{self.dir}: another rlv montecarlo is running on this campaign (it holds "
                              f"{self.lock_path.name}); wait for it to finish or stop it, then --resume") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"{os.getpid()}\n")
        fh.flush()
        self._lock = fh

    def unlock(self) -> None:
        if self._lock is not None:
            import fcntl
            try:
                fcntl.flock(self._lock.fileno(), fcntl.LOCK_UN)
            finally:
                self._lock.close()
                self._lock = None

    # -- manifest
    def exists(self) -> bool:
        return self.manifest_path.is_file()

    def read_manifest(self) -> dict:
        try:
            return json.loads(self.manifest_path.read_text())
        except FileNotFoundError:
            raise ConfigError(f"{self.dir}: not a campaign directory (no manifest.json)") from None
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{self.manifest_path}: corrupt manifest ({exc})") from None

    def write_manifest(self, manifest: dict) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.manifest_path, json.dumps(manifest, indent=2, sort_keys=True) + "\n")

    # -- journal
    def read_journal(self) -> dict[int, dict]:
        """Finished runs by index (the first record of an index wins; a torn last line is ignored)."""
        rows: dict[int, dict] = {}
        if not self.journal_path.is_file():
            return rows
        with self.journal_path.open("rb") as fh:
            data = fh.read()
        for line in data.split(b"\n"):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue          # torn write of a killed campaign: that run was not finished
            if isinstance(row, dict) and isinstance(row.get("index"), int):
                rows.setdefault(row["index"], row)
        return rows

    def open_journal(self) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        # a torn last line must not glue itself to the next record
        if self.journal_path.is_file() and self.journal_path.stat().st_size:
            with self.journal_path.open("rb") as fh:
                fh.seek(-1, os.SEEK_END)
                torn = fh.read(1) != b"\n"
            if torn:
                with self.journal_path.open("ab") as fh:
                    fh.write(b"\n")
        self._fh = self.journal_path.open("ab")

    def append(self, row: dict) -> None:
        line = json.dumps(row, allow_nan=True, separators=(",", ":")) + "\n"
        self._fh.write(line.encode())
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    # -- table
    def table_path(self) -> Path | None:
        for ext in ("parquet", "csv"):
            p = self.dir / f"runs.{ext}"
            if p.is_file():
                return p
        return None

    def write_table(self, rows: list[dict], fmt: str | None = None) -> Path:
        path = write_table(self.dir / "runs", rows, fmt)
        other = self.dir / ("runs.csv" if path.suffix == ".parquet" else "runs.parquet")
        if other.is_file():     # never leave a stale table of the other format next to the fresh one
            other.unlink()
        return path


def finite_or_none(x):
    return x if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else None
