"""``rlv study`` progress (issue 17 item 2): each flight's table line on stderr as it finishes, ``study.csv``
written row by row (a killed study keeps its rows), the manifest in the folder and in ``--json``."""
from __future__ import annotations

import csv
import json
from types import SimpleNamespace

from ground_sim.cli import main


def test_rows_stream_and_csv_grows(tmp_path, monkeypatch, capsys):
    import ground_sim.commands.sim as sim_cmd
    import ground_sim.sil as sil
    out = tmp_path / "study"
    seen_rows = []

    def fake_run_sil(cfg):
        f = out / "study.csv"
        seen_rows.append(len(list(csv.DictReader(f.open()))) if f.exists() else 0)
        s = {"final_mass_kg": 8000.0 + len(seen_rows), "lateral_error_m": 1.0, "final_speed_m_s": 0.5,
             "ended_by": "touchdown", "final_mass_error_pct": 0.5, "guidance_updates": 3, "guidance_rejected": 0,
             "touchdown_time_s": 60.0}
        return SimpleNamespace(summary=s)

    monkeypatch.setattr(sil, "run_sil", fake_run_sil)
    monkeypatch.setattr(sim_cmd, "write_artefacts", lambda *a, **k: None)
    assert main(["study", "--figure", "8", "--out", str(out), "--json"]) == 0
    cap = capsys.readouterr()
    assert seen_rows == [0, 1, 2]                       # the CSV held every finished row before the next flight
    progress = [ln for ln in cap.err.splitlines() if ln.startswith("[")]
    assert [ln.split()[0] for ln in progress] == ["[1/3]", "[2/3]", "[3/3]"]
    assert "SCVxMass2" in progress[0] and "8001" in progress[0]
    summary = json.loads(cap.out)
    assert len(summary["rows"]) == 3 and summary["manifest"]["command"] == "rlv study"
    man = json.loads((out / "manifest.json").read_text())
    assert man["exit_code"] == 0 and man["guidance"]["mode"] == "wall-clock budget"
    assert len(list(csv.DictReader((out / "study.csv").open()))) == 3
