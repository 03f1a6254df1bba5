"""Progress lines of long ``rlv`` work, on stderr (``--json`` keeps stdout to one object) -- issue 17, item 2.

:func:`note_kernels` says "compiling kernels (once, ~40 s)" before the first JIT compilation when numba's
on-disk cache of the kernels a command needs is cold (:mod:`gnc.jit_cache` clears stale caches at import, so
a cache folder without ``*.nbi`` index files means the next call compiles).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["KERNEL_GROUPS", "cold_kernel_groups", "note_kernels", "say"]

_ROOT = Path(__file__).resolve().parents[1]
#: numba cache folders of each group of kernels (``cache=True`` writes ``*.nbi`` / ``*.nbc`` there)
KERNEL_GROUPS = {
    "guidance": (_ROOT / "gnc" / "guidance" / "__pycache__", _ROOT / "gnc" / "models" / "__pycache__"),
    "control": (_ROOT / "gnc" / "control" / "__pycache__",),
    "plant": (_ROOT / "ground_sim" / "plant" / "__pycache__",),
}
_SAID: set = set()


def cold_kernel_groups(groups=("guidance",)) -> list[str]:
    """The groups among ``groups`` whose numba cache is empty (they compile on first use)."""
    if os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("NUMBA_DISABLE_JIT") == "1":
        return []       # relocated caches (not ours to inspect) or no JIT at all
    import gnc  # noqa: F401 -- runs gnc.jit_cache.ensure_gnc_fresh (clears stale caches) first
    cold = []
    for g in groups:
        if not any(any(d.glob("*.nbi")) for d in KERNEL_GROUPS[g] if d.is_dir()):
            cold.append(g)
    return cold


def say(text: str, stream=None) -> None:
    """One progress line on stderr, flushed."""
    stream = sys.stderr if stream is None else stream
    stream.write(text.rstrip("\n") + "\n")
    stream.flush()


def note_kernels(groups=("guidance",), stream=None) -> bool:
    """Print "compiling kernels (once, ~40 s)" if the kernels of ``groups`` are not cached yet (once per process
    and group); True if it printed."""
    cold = [g for g in cold_kernel_groups(groups) if g not in _SAID]
    if not cold:
        return False
    _SAID.update(cold)
    say(f"rlv: compiling the {', '.join(cold)} kernels (once per install, ~40 s; cached afterwards) ...", stream)
    return True


class HilWatcher:
    """Progress of ``rlv hil run`` / ``soak`` from the files its nodes write in the run folder: the nodes ready,
    the flight started, the flight time every ``every_s`` of wall time (simulated = wall x speed), the flight
    ended (the plant's summary), then the in-process comparison.  A daemon thread; :meth:`stop` joins it."""

    def __init__(self, out_dir, speed: float = 1.0, every_s: float = 5.0, stream=None):
        import threading
        self.out, self.speed, self.every_s, self.stream = Path(out_dir), float(speed), every_s, stream
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="hil-progress", daemon=True)
        self.lines: list[str] = []

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self.stop()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def _say(self, text: str) -> None:
        self.lines.append(text)
        say(f"hil: {text}", self.stream)

    def _loop(self) -> None:
        import json
        import time
        seen: set = set()
        started = None
        last = 0.0
        while not self._stop.wait(0.25):
            for node in ("proxy", "fsw", "plant"):
                f = self.out / f"ready_{node}.json"
                if node not in seen and f.is_file():
                    seen.add(node)
                    self._say(f"{node} node ready")
            try:
                info = json.loads((self.out / "ready_plant.json").read_text())
            except (OSError, ValueError):
                info = {}
            t0 = info.get("flight_started_monotonic")
            if t0 is not None and started is None:
                started = t0
                self._say(f"flight {info.get('flight') or 1} started (speed x{self.speed:g})")
            now = time.monotonic()
            if started is not None and "ended" not in seen and now - last >= self.every_s:
                last = now
                self._say(f"flight time t = {(now - started) * self.speed:6.1f} s (wall {now - started:.0f} s)")
            if "ended" not in seen and (self.out / "plant_summary.json").is_file():
                seen.add("ended")
                try:
                    ps = json.loads((self.out / "plant_summary.json").read_text())
                except (OSError, ValueError):
                    ps = {}
                plant = ps.get("plant") or {}
                t = ps.get("sim_time_s")
                self._say(f"flight ended: {ps.get('stop_reason', '?')}"
                          + (f" ({plant['reason']})" if plant.get("reason") else
                             f" at t = {t:.1f} s" if isinstance(t, (int, float)) else "") + "; stopping the nodes")


class SimProgress:
    """``SilConfig.progress`` of ``rlv sim``: one line every 10 s of simulated time (flight time, mode, altitude,
    speed, plans in force) plus every mode change since the previous line."""

    def __init__(self, label: str = "sim", stream=None):
        self.label, self.stream = label, stream
        self._seen = 0
        self.lines: list[str] = []

    def __call__(self, sensor, fsw) -> None:
        import math
        for tr in fsw.modes.transitions[self._seen:]:
            self._say(f"t = {tr.t_s:6.1f} s  mode -> {_mode_label(tr.target)} ({tr.reason})")
        self._seen = len(fsw.modes.transitions)
        r, v = sensor.r_I_m, sensor.v_I_m_s
        self._say(f"t = {sensor.t_s:6.1f} s  {_mode_label(fsw.mode):15s} altitude {r[0] / 1e3:7.2f} km  "
                  f"speed {math.sqrt(sum(x * x for x in v)):7.1f} m/s  plans {fsw.store.activated}")

    def _say(self, text: str) -> None:
        self.lines.append(text)
        say(f"{self.label}: {text}", self.stream)


def _mode_label(mode) -> str:
    return getattr(mode, "label", None) or str(mode)
