"""report.html is self-contained (nothing to fetch: every src/href is a data: URI or an in-page anchor, no
script, link, import or external url()) and carries its sections; criteria verdicts follow the numbers."""
from __future__ import annotations

import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np

from ground_sim.cli import main
from ground_sim.plots.common import new_figure, save
from ground_sim.report import write_campaign_report, write_sim_report
from ground_sim.report.html import Criterion, timeline_svg

GOAL = {"lateral_error_m": 10.0, "final_speed_m_s": 2.0}
FLIGHT_SECTIONS = {"summary", "criteria", "plots", "events", "manifest"}


class _Doc(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.refs, self.ids, self.styles, self.text = [], [], set(), [], []
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self._in_style = tag == "style"
        for k, v in attrs:
            if k == "id":
                self.ids.add(v)
            if k in ("src", "href", "srcset", "action", "data", "poster", "background", "xlink:href"):
                self.refs.append(v or "")
            if k == "style":
                self.styles.append(v or "")

    def handle_endtag(self, tag):
        self._in_style = False if tag == "style" else self._in_style

    def handle_data(self, data):
        (self.styles if self._in_style else self.text).append(data)


def parse(path: Path) -> _Doc:
    d = _Doc()
    d.feed(path.read_text())
    return d


def assert_self_contained(path: Path) -> _Doc:
    doc = parse(path)
    raw = path.read_text()
    assert "http://" not in raw and "https://" not in raw
    for ref in doc.refs:
        assert ref.startswith("data:") or ref.startswith("#"), ref
    assert not {"script", "link", "iframe", "object", "embed"} & set(doc.tags)
    css = " ".join(doc.styles)
    assert "@import" not in css and "url(" not in css
    return doc


def _flight_folder(tmp_path: Path, lateral=1.2, speed=1.5) -> tuple[Path, dict]:
    out = tmp_path / "sim"
    out.mkdir()
    fig, ax = new_figure()
    ax.plot([0, 1], [1, 0])
    save(fig, out / "trajectory.png")
    cols = ["t_s", "omega_x_rad_s", "omega_y_rad_s", "omega_z_rad_s"]
    np.savetxt(out / "truth.csv", np.array([[0, 0, 0, 0], [80.0, 0.0, np.radians(3.0), np.radians(4.0)]]),
               delimiter=",", header=",".join(cols), comments="")
    trans = [{"t_s": 0.0, "from": "entry", "to": "powered_descent", "reason": "first plan active"},
             {"t_s": 71.5, "from": "powered_descent", "to": "terminal", "reason": "terminal entry"},
             {"t_s": 80.5, "from": "terminal", "to": "touchdown", "reason": "landed"}]
    (out / "events.json").write_text(json.dumps({
        "fsw_events": [{"t_s": 0.0, "event": "plan-accepted", "status": "converged", "latency_s": 1.0}],
        "transitions": trans, "plans": [{"request_t_s": 0.0, "status": "converged", "accepted": True,
                                         "activated": True, "iterations": 9, "tof_s": 80.0}],
        "scheduler": {"ticks": 8050}}))
    (out / "manifest.json").write_text(json.dumps({"format": "rlv-manifest/1", "version": "0.1.0",
                                                   "git": {"commit": "abc123", "dirty": False}}))
    summary = {"case": "LosslessTime2", "aero": "drag", "wind": "none", "seed": 1, "ended_by": "touchdown",
               "end_reason": "touchdown", "touchdown_time_s": 80.0, "final_mass_kg": 7535.2,
               "lateral_error_m": lateral, "final_speed_m_s": speed, "tilt_at_touchdown_deg": 0.3,
               "final_mode": "touchdown", "transitions": trans}
    return out, summary


def test_sim_report_is_self_contained_with_sections(tmp_path):
    out, summary = _flight_folder(tmp_path)
    doc = assert_self_contained(write_sim_report(out, summary, GOAL))
    assert FLIGHT_SECTIONS <= doc.ids
    text = " ".join(doc.text)
    assert "landing goal met" in text and "abc123" in text          # verdict and the manifest's commit
    assert "terminal" in text and "plan-accepted" in text           # timeline and events
    assert any(r.startswith("data:image/png;base64,") for r in doc.refs)
    assert "5 deg/s" in text and "NOT met" not in text              # rate 5.0 deg/s from truth.csv: met (<= 5)


def test_sim_report_says_not_met(tmp_path):
    out, summary = _flight_folder(tmp_path, lateral=15.0)
    doc = parse(write_sim_report(out, summary, GOAL))
    text = " ".join(doc.text)
    assert "landing goal NOT met" in text and "NOT met" in text


def test_criterion_verdicts():
    assert Criterion("x", 1.0, 2.0).met is True
    assert Criterion("x", 3.0, 2.0).met is False
    assert Criterion("x", float("nan"), 2.0).met is False
    assert Criterion("x", None, 2.0).met is None
    assert Criterion("x", "safe", "touchdown", ok=False).met is False


def test_timeline_has_one_bar_per_mode():
    trans = [{"t_s": 0.0, "to": "powered_descent"}, {"t_s": 50.0, "to": "safe"}]
    svg = timeline_svg(trans, 60.0)
    assert svg.count("<rect") == 3 and "safe: 50.00 - 60.00 s" in svg


def test_campaign_report_from_a_real_campaign(tmp_path, capsys):
    out = tmp_path / "mc"
    rc = main(["montecarlo", "--runs", "4", "--workers", "0", "--run-function",
               "ground_sim.montecarlo.testing:synthetic_run", "--case", "fail=2", "--json", "--out", str(out)])
    capsys.readouterr()
    assert rc == 1
    doc = assert_self_contained(out / "report.html")
    assert {"summary", "criteria", "plots", "metrics", "runs", "manifest"} <= doc.ids
    text = " ".join(doc.text)
    assert "NOT MET" in text and "3/4" in text and "run_failed" in text
    assert sum(r.startswith("data:image/png;base64,") for r in doc.refs) == 2
    summary = json.loads((out / "summary.json").read_text())
    assert write_campaign_report(out, summary) == out / "report.html"


def test_hil_report_draws_the_plots_from_the_node_files(tmp_path):
    from flight_sw.telemetry import COLUMNS
    from ground_sim.plant.plant import TELEMETRY_COLUMNS
    from ground_sim.plots.flight import FLIGHT_PLOTS
    from ground_sim.report import write_hil_report
    out = tmp_path / "hil"
    out.mkdir()
    t = np.linspace(0.0, 10.0, 11)
    truth = np.zeros((t.size, len(TELEMETRY_COLUMNS)))
    truth[:, 0], truth[:, TELEMETRY_COLUMNS.index("r_x_m")] = t, 1000.0 - 90.0 * t
    truth[:, TELEMETRY_COLUMNS.index("q4")] = 1.0
    tel = np.zeros((t.size, len(COLUMNS)))
    tel[:, 0], tel[:, COLUMNS.index("ref_r_x_m")] = t, 1000.0 - 90.0 * t
    for name, arr, cols in (("truth.csv", truth, TELEMETRY_COLUMNS), ("fsw_telemetry.csv", tel, COLUMNS)):
        np.savetxt(out / name, arr, delimiter=",", header=",".join(cols), comments="")
    (out / "fsw_summary.json").write_text(json.dumps({"case": "LosslessTime2", "events": [], "fsw": {
        "transitions": [{"t_s": 0.0, "from": "entry", "to": "powered_descent", "reason": "plan"}]}}))
    report = {"profile": "none", "metrics": {"case": "LosslessTime2", "ended_by": "time_limit", "final_mode":
                                             "powered_descent", "lateral_error_m": 80.0, "final_speed_m_s": 90.0},
              "link": {"fsw_rx": {"accepted_total": 10, "lost": 0, "rejected_total": 0, "rejected": {}}},
              "ground": {"telemetry_received": 11, "commands_sent": 1, "commands_acknowledged": 1,
                         "commands_accepted": 1, "link": {"rejected_total": 0, "lost": 0},
                         "commands": [{"token": 1, "code": "PING", "sent_s": 1.0, "status": "ACCEPTED",
                                       "rtt_ms": 0.7}]}}
    doc = assert_self_contained(write_hil_report(out, report, GOAL))
    assert FLIGHT_SECTIONS | {"link", "ground"} <= doc.ids
    for name in FLIGHT_PLOTS:
        assert (out / f"{name}.png").stat().st_size > 0
    assert sum(r.startswith("data:image/png;base64,") for r in doc.refs) == len(FLIGHT_PLOTS)
    text = " ".join(doc.text)
    assert "landing goal NOT met" in text and "PING" in text and "in this folder" in text
