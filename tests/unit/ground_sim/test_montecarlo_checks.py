"""Campaign checks before the first run (ground_sim/montecarlo/checks.py, store lock): one campaign process per
folder, every run argument validated up front, only registered run functions imported from a manifest."""
from __future__ import annotations

import json

import pytest

from gnc.config import ConfigError
from ground_sim.montecarlo import campaign as C
from ground_sim.montecarlo.store import CampaignStore

SYN = "ground_sim.montecarlo.testing:synthetic_run"


def test_second_campaign_on_a_locked_folder(tmp_path):
    holder = CampaignStore(tmp_path)
    holder.lock()
    try:
        with pytest.raises(ConfigError, match="another rlv montecarlo is running"):
            C.run_campaign(C.CampaignSpec(runs=2, run_function=SYN), tmp_path, workers=0, progress=None,
                           plots=False)
        assert not (tmp_path / "runs.jsonl").exists()       # refused before anything was written
    finally:
        holder.unlock()
    res = C.run_campaign(C.CampaignSpec(runs=2, run_function=SYN), tmp_path, workers=0, progress=None, plots=False)
    assert res.summary["runs_recorded"] == 2
    other = CampaignStore(tmp_path)
    other.lock()                            # released at the end of the campaign
    other.unlock()


def _tampered(tmp_path, fn):
    C.run_campaign(C.CampaignSpec(runs=1, run_function=SYN), tmp_path, workers=0, progress=None, plots=False)
    man = json.loads((tmp_path / "manifest.json").read_text())
    man["run_function"] = fn
    (tmp_path / "manifest.json").write_text(json.dumps(man))
    return man


def test_manifest_names_only_registered_run_functions(tmp_path):
    man = _tampered(tmp_path, "os:system")
    with pytest.raises(ConfigError, match="--trust-manifest"):
        C.spec_from_manifest(man, where=tmp_path)
    with pytest.raises(ConfigError, match="--trust-manifest"):
        C.load_campaign_run(tmp_path, 0)
    assert C.spec_from_manifest(man, trust=True).run_function == "os:system"


def test_resume_of_a_tampered_folder_is_refused_by_the_cli(tmp_path, capsys):
    from ground_sim.cli import main
    _tampered(tmp_path, "os:system")
    assert main(["montecarlo", "--out", str(tmp_path), "--resume", "--runs", "3", "--workers", "0"]) == 2
    assert "--trust-manifest" in capsys.readouterr().err


@pytest.mark.parametrize("case, needle", [
    ("Nope", "unknown guidance case"), ("LosslessTime2;wind=hurricane", "wind"),
    ("LosslessTime2;aero=foam", "aero"), ("LosslessTime2;t_max_s=nan", "t_max_s"),
    ("LosslessTime2;t_max_s=abc", "--case"), ("LosslessTime2;colour=red", "unknown option"),
])
def test_closed_loop_case_checked_before_the_first_run(case, needle):
    with pytest.raises(ConfigError, match=needle):
        C.CampaignSpec(runs=3, case=case, run_function="closed_loop")


def test_open_loop_case_checked_before_the_first_run(tmp_path):
    with pytest.raises(ConfigError, match="--case"):
        C.CampaignSpec(runs=3, case=str(tmp_path / "missing.toml"), run_function="open_loop")
    C.CampaignSpec(runs=3, case=None, run_function="open_loop")      # the shipped replay scenario


def test_campaign_manifest_has_the_common_fields(tmp_path):
    C.run_campaign(C.CampaignSpec(runs=1, run_function=SYN), tmp_path, workers=0, progress=None, plots=False)
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert man["format"] == "rlv-montecarlo/1" and man["command"] == "rlv montecarlo"
    for k in ("version", "git_commit", "packages", "machine", "started_utc", "argv"):
        assert k in man
