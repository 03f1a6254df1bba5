"""Memory of the HIL processes over a long run (``rlv hil soak``): resident set sizes read from
``/proc/PID/status`` (``VmRSS``; Linux, no psutil), a linear fit per process, a CSV of the samples and a plot.

The processes sampled: the plant node, the flight-software node and its children (the guidance worker
process), the proxy.  A process that is gone (or restarted under a new pid) simply stops (or starts) its series.
"""
from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

__all__ = ["rss_mb", "child_pids", "MemorySampler", "fit_slope"]


def rss_mb(pid: int) -> float | None:
    """Resident set size of ``pid`` in MB (``VmRSS``), None if the process is gone (or a zombie)."""
    try:
        with open(f"/proc/{int(pid)}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        return None
    return None


def child_pids(pid: int) -> list[int]:
    """Direct children of ``pid`` (scan of ``/proc/*/stat``: parent pid is field 4)."""
    out = []
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat") as fh:
                rest = fh.read().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if len(rest) > 1 and rest[1] == str(pid) and rest[0] != "Z":
            out.append(int(name))
    return sorted(out)


def fit_slope(t_s, mb) -> dict:
    """Start / end / max RSS and the least-squares slope in MB/min (None with fewer than 3 samples)."""
    t = np.asarray(t_s, float)
    y = np.asarray(mb, float)
    if y.size == 0:
        return {"n": 0, "start_mb": None, "end_mb": None, "max_mb": None, "slope_mb_per_min": None}
    slope = float(np.polyfit(t / 60.0, y, 1)[0]) if y.size >= 3 and np.ptp(t) > 0 else None
    return {"n": int(y.size), "start_mb": float(y[0]), "end_mb": float(y[-1]), "max_mb": float(y.max()),
            "slope_mb_per_min": slope, "span_min": float(np.ptp(t) / 60.0)}


class MemorySampler:
    """Samples ``{name: pid}`` (plus the children of the ``fsw`` entry as ``guidance``) into rows
    ``(t_s, name, pid, rss_mb)``; ``t_s`` counts from the first sample."""

    def __init__(self):
        self.rows: list[tuple[float, str, int, float]] = []
        self.t0 = None

    def sample(self, t_now: float, pids: dict) -> None:
        if self.t0 is None:
            self.t0 = t_now
        t = t_now - self.t0
        targets = dict(pids)
        if pids.get("fsw"):
            kids = child_pids(pids["fsw"])
            if kids:
                targets["guidance"] = kids[0]
        for name, pid in targets.items():
            if not pid:
                continue
            mb = rss_mb(pid)
            if mb is not None:
                self.rows.append((t, name, int(pid), mb))

    def series(self, name: str, skip_s: float = 0.0):
        """``(t, mb)`` of one process, from ``skip_s`` on (the start-up transient excluded from the fit)."""
        rows = [(t, mb) for t, n, _p, mb in self.rows if n == name and t >= skip_s]
        return [r[0] for r in rows], [r[1] for r in rows]

    def names(self) -> list[str]:
        return list(dict.fromkeys(n for _t, n, _p, _m in self.rows))

    def report(self, skip_s: float = 0.0) -> dict:
        return {n: fit_slope(*self.series(n, skip_s)) for n in self.names()}

    def write_csv(self, path) -> Path:
        path = Path(path)
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t_s", "process", "pid", "rss_mb"])
            for t, n, p, mb in self.rows:
                w.writerow([f"{t:.3f}", n, p, f"{mb:.3f}"])
        return path

    def plot(self, path, title: str = "", flight_starts_s=()) -> Path:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for n in self.names():
            t, y = self.series(n)
            ax.plot(np.asarray(t) / 60.0, y, label=n, lw=1.2)
        for ts in flight_starts_s:
            ax.axvline(ts / 60.0, color="0.8", lw=0.6, zorder=0)
        ax.set_xlabel("wall time, min")
        ax.set_ylabel("RSS, MB")
        ax.set_title(title or "HIL soak: resident memory")
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return Path(path)
