"""Progress lines (ground_sim/progress.py): the cold-cache compile notice and the HIL run watcher."""
from __future__ import annotations

import io
import json
import time

from ground_sim import progress


def test_compile_notice_only_when_the_cache_is_cold(tmp_path, monkeypatch):
    cache = tmp_path / "__pycache__"
    monkeypatch.setattr(progress, "KERNEL_GROUPS", {"guidance": (cache,)})
    monkeypatch.setattr(progress, "_SAID", set())
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    out = io.StringIO()
    assert progress.note_kernels(("guidance",), out) and "compiling" in out.getvalue()
    assert not progress.note_kernels(("guidance",), out)          # once per process
    monkeypatch.setattr(progress, "_SAID", set())
    cache.mkdir()
    (cache / "discretize.foh-1.py311.nbi").write_bytes(b"")
    assert not progress.note_kernels(("guidance",), io.StringIO())   # warm: silent


def test_hil_watcher_reports_nodes_flight_and_end(tmp_path):
    out = io.StringIO()
    with progress.HilWatcher(tmp_path, speed=2.0, every_s=0.2, stream=out) as w:
        for node in ("proxy", "fsw"):
            (tmp_path / f"ready_{node}.json").write_text("{}")
        (tmp_path / "ready_plant.json").write_text(json.dumps({"flight": 1,
                                                               "flight_started_monotonic": time.monotonic()}))
        time.sleep(1.0)
        (tmp_path / "plant_summary.json").write_text(json.dumps({"stop_reason": "event", "sim_time_s": 61.5,
                                                                 "plant": {"reason": "touchdown"}}))
        time.sleep(0.6)
    text = "\n".join(w.lines)
    for needle in ("proxy node ready", "fsw node ready", "plant node ready", "flight 1 started",
                   "flight time t =", "flight ended: event (touchdown)"):
        assert needle in text, text
    assert out.getvalue().count("hil: ") == len(w.lines)


def test_sim_progress_lines_and_mode_changes():
    from types import SimpleNamespace as NS
    from flight_sw.modes import Mode, Transition
    modes = NS(transitions=[Transition(0.0, Mode.ENTRY, Mode.POWERED_DESCENT, "first plan active")])
    fsw = NS(modes=modes, mode=Mode.POWERED_DESCENT, store=NS(activated=2))
    out = io.StringIO()
    p = progress.SimProgress(stream=out)
    p(NS(t_s=10.0, r_I_m=(12000.0, 0.0, 0.0), v_I_m_s=(-300.0, 0.0, 400.0)), fsw)
    modes.transitions.append(Transition(71.6, Mode.POWERED_DESCENT, Mode.TERMINAL, "terminal entry"))
    fsw.mode = Mode.TERMINAL
    p(NS(t_s=80.0, r_I_m=(0.0, 0.0, 0.0), v_I_m_s=(0.0, 0.0, 0.0)), fsw)
    assert p.lines[0].startswith("t =    0.0 s  mode -> powered_descent")
    assert "altitude   12.00 km" in p.lines[1] and "speed   500.0 m/s" in p.lines[1] and "plans 2" in p.lines[1]
    assert "mode -> terminal (terminal entry)" in p.lines[2] and p.lines[3].split()[4] == "terminal"
    assert out.getvalue().count("sim: ") == 4
