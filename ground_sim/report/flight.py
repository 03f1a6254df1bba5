"""``report.html`` of one flight: ``rlv sim --out`` and ``rlv hil run --out``.

Made from the files of the ``--out`` folder (so the same page serves an in-process and an HIL flight): the
summary, the landing criteria met or not, the plots (embedded), the mode timeline and the flight-software events,
the plans, and the manifest.  The landing goal is the command's (``rlv sim``: 10 m, 2 m/s, passed in by the
caller); tilt and rate at touchdown are judged against the Monte Carlo success criteria (``[criteria]`` of the
shipped ``ground_sim/data/dispersions_default.toml``).
"""
from __future__ import annotations

import math
from pathlib import Path

from ground_sim.report.html import (Criterion, criteria_table, esc, fmt, kv_table, manifest_section, page,
                                    png_figure, raw, read_json, section, table, timeline_svg)

__all__ = ["flight_criteria", "write_sim_report", "write_hil_report", "PLOT_CAPTIONS"]

PLOT_CAPTIONS = {
    "trajectory.png": "Trajectory: altitude against distance from the pad, plan against flown, mode changes; "
                      "ground track on equal axes, and below 1 km with the landing goal",
    "altitude_velocity.png": "Altitude against speed, plan against flown",
    "thrust.png": "Thrust: plan, command and delivered, with T_max, the throttle floor and the TVC threshold",
    "deflections.png": "TVC gimbal and fin deflections with the command and actuator limits",
    "attitude.png": "Tilt from the vertical (Eq. 7) and body rate (Eq. 8) with their limits",
}


def _last_rate_deg_s(out: Path):
    """|omega_B| of the last truth record (the touchdown state when the flight touched down), deg/s."""
    path = out / "truth.csv"
    try:
        with open(path) as fh:
            names = fh.readline().strip().split(",")
            last = None
            for line in fh:
                if line.strip():
                    last = line
        if last is None:
            return None
        row = dict(zip(names, map(float, last.split(","))))
        return math.degrees(math.sqrt(sum(row[f"omega_{a}_rad_s"] ** 2 for a in "xyz")))
    except (OSError, KeyError, ValueError):
        return None


def flight_criteria(summary: dict, goal: dict, rate_deg_s=None, crit=None) -> list[Criterion]:
    """The criteria of one flight: touchdown, the command's landing ``goal`` (``lateral_error_m``,
    ``final_speed_m_s``), tilt and rate at touchdown (``crit``: Monte Carlo criteria), final mode."""
    if crit is None:                  # the shipped campaign criteria (ground_sim/data/dispersions_default.toml)
        from ground_sim.montecarlo.dispersions import load_campaign_file
        crit = load_campaign_file().criteria
    td = summary.get("ended_by") == "touchdown"
    return [
        Criterion("touched down", summary.get("ended_by"), "touchdown", ok=td),
        Criterion("lateral error from the pad", summary.get("lateral_error_m"), goal["lateral_error_m"], "m"),
        Criterion("speed at touchdown", summary.get("final_speed_m_s"), goal["final_speed_m_s"], "m/s"),
        Criterion("tilt at touchdown (Monte Carlo criterion)", summary.get("tilt_at_touchdown_deg") if td else None,
                  crit.tilt_max_deg, "deg"),
        Criterion("body rate at touchdown (Monte Carlo criterion)", rate_deg_s if td else None,
                  crit.rate_max_deg_s, "deg/s"),
        Criterion("final flight-software mode", summary.get("final_mode"), "touchdown",
                  ok=summary.get("final_mode") == "touchdown"),
    ]


def _verdict(criteria: list[Criterion], goal_names=3) -> str:
    goal_ok = all(c.met for c in criteria[:goal_names])
    all_ok = all(c.met for c in criteria)
    text = ("landing goal met" if goal_ok else "landing goal NOT met") + (
        "; every criterion met" if all_ok else "" if not goal_ok else "; some criterion NOT met")
    return f'<p><span class="verdict {"met" if goal_ok else "miss"}">{esc(text)}</span></p>'


def _summary_rows(s: dict) -> list:
    return [
        ("case", s.get("case")), ("plant aero / wind / seed", f"{s.get('aero')} / {s.get('wind')} / {s.get('seed')}"),
        ("control rate", raw(fmt(s.get("control_rate_hz"), "g", "Hz"))),
        ("ended by", s.get("ended_by")), ("end reason", s.get("end_reason")),
        ("touchdown time", raw(fmt(s.get("touchdown_time_s"), ".2f", "s"))),
        ("final mass", raw(fmt(s.get("final_mass_kg"), ".1f", "kg"))),
        ("final mass predicted by the last plan", raw(fmt(s.get("predicted_final_mass_kg"), ".1f", "kg"))),
        ("final mass error vs the plan", raw(fmt(s.get("final_mass_error_pct"), "+.2f", "%"))),
        ("lateral error", raw(fmt(s.get("lateral_error_m"), ".2f", "m"))),
        ("final speed (vertical)", raw(fmt(s.get("final_speed_m_s"), ".2f", "m/s") + " ("
                                       + fmt(s.get("final_vertical_speed_m_s"), ".2f", "m/s") + ")")),
        ("max dynamic pressure", raw(fmt((s.get("max_q_pa") or math.nan) / 1e3, ".1f", "kPa"))),
        ("guidance: requests / plans in force / rejected",
         f"{s.get('guidance_requests')} / {s.get('guidance_updates')} / {s.get('guidance_rejected')} "
         f"{s.get('rejections') or ''}"),
        ("guidance max latency", raw(fmt(s.get("guidance_max_latency_s"), ".2f", "s"))),
        ("cycle slips / control overruns", f"{s.get('cycle_slips')} / {s.get('control_overruns')}"),
        ("final mode", s.get("final_mode")), ("safe reason", s.get("safe_reason") or "-"),
        ("faults", s.get("faults") or "-"),
    ]


def _plots_section(out: Path) -> tuple:
    figs = [png_figure(out / name, cap) for name, cap in PLOT_CAPTIONS.items() if (out / name).exists()]
    return section("plots", "Plots", "\n".join(figs) or "<p>No plots in this folder.</p>")


def _events_section(transitions: list, events: list, t_end) -> tuple:
    body = [timeline_svg(transitions, t_end)]
    body.append(table([(tr["t_s"], tr["from"], tr["to"], tr["reason"]) for tr in transitions],
                      ("t [s]", "from", "to", "reason")))
    if events:
        rows = []
        for e in events[:200]:
            detail = ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in e.items()
                               if k not in ("t_s", "event") and v not in ("", None))
            rows.append((e.get("t_s"), e.get("event"), detail))
        body.append("<h3>Flight-software events</h3>" + table(rows, ("t [s]", "event", "details")))
        if len(events) > 200:
            body.append(f"<p>... {len(events) - 200} more events (events.json / fsw_summary.json)</p>")
    return section("events", "Mode timeline and events", "\n".join(body))


def _plans_section(plans: list) -> tuple:
    rows = [(p.get("request_t_s"), p.get("status"), p.get("iterations"), p.get("latency_s"), p.get("tof_s"),
             p.get("final_mass_kg"), "yes" if p.get("accepted") else f"no ({p.get('reason')})",
             "yes" if p.get("activated") else "no") for p in plans]
    return section("plans", "Guidance plans", table(rows, ("requested t [s]", "status", "iterations",
                                                          "latency [s]", "ToF [s]", "m_f [kg]", "accepted",
                                                          "activated")))


def write_sim_report(out: Path, summary: dict, goal: dict, manifest: dict | None = None) -> Path:
    """Write ``out/report.html`` of an ``rlv sim`` flight whose artefacts are in ``out``.

    Parameters
    ----------
    out : Path
        The ``--out`` folder (``summary.json`` is not needed: ``summary`` is given; ``events.json``, the plots,
        ``truth.csv`` and ``manifest.json`` are read when present).
    summary : dict
        The ``rlv sim`` summary.
    goal : dict
        Landing goal ``{"lateral_error_m", "final_speed_m_s"}``.
    manifest : dict, optional
        Shown instead of ``out/manifest.json``.

    Returns
    -------
    Path
        The report written.
    """
    out = Path(out)
    ev = read_json(out / "events.json") or {}
    crit = flight_criteria(summary, goal, _last_rate_deg_s(out))
    t_end = summary.get("touchdown_time_s") or (ev.get("scheduler") or {}).get("ticks", 0) / max(
        summary.get("control_rate_hz") or 1.0, 1e-9)
    secs = [section("summary", "Summary", _verdict(crit) + table(_summary_rows(summary), ("quantity", "value"))),
            section("criteria", "Criteria", criteria_table(crit)),
            _plots_section(out),
            _events_section(ev.get("transitions") or summary.get("transitions") or [], ev.get("fsw_events") or [],
                            t_end)]
    if ev.get("plans"):
        secs.append(_plans_section(ev["plans"]))
    if ev.get("scheduler"):
        secs.append(section("scheduler", "Scheduler", kv_table(ev["scheduler"])))
    secs.append(manifest_section(out, manifest))
    title = f"rlv sim: {summary.get('case')} flight report"
    sub = f"{summary.get('ended_by')} -- {summary.get('end_reason') or ''}"
    path = out / "report.html"
    path.write_text(page(title, sub, secs))
    return path


def write_hil_report(out: Path, report: dict, goal: dict, manifest: dict | None = None) -> Path:
    """Write ``out/report.html`` of an ``rlv hil run`` flight: the plots are drawn from the nodes' CSV files
    (``truth.csv``, ``fsw_telemetry.csv``) first, then the page as :func:`write_sim_report` with the link,
    timing and in-process comparison sections of the HIL report.

    Parameters
    ----------
    out : Path
        The ``--out`` folder of the run.
    report : dict
        The ``rlv hil run`` report (``hil_report.json``).
    goal : dict
        Landing goal ``{"lateral_error_m", "final_speed_m_s"}``.
    manifest : dict, optional
        Shown instead of ``out/manifest.json``.

    Returns
    -------
    Path
        The report written.
    """
    out = Path(out)
    m = report.get("metrics") or {}
    plot_note = ""
    try:
        from ground_sim.plots.flight import plot_flight, record_from_hil_dir
        plot_flight(out, record_from_hil_dir(out, m.get("case") or ""))
    except (OSError, ValueError, KeyError) as exc:
        plot_note = f"<p>Plots not drawn: {esc(exc)}</p>"
    fsw = read_json(out / "fsw_summary.json") or {}
    plant = (read_json(out / "plant_summary.json") or {}).get("plant") or {}
    rate = plant.get("rate_at_touchdown_deg_s")
    crit = flight_criteria(m, goal, rate if rate is not None else _last_rate_deg_s(out))
    link = report.get("link") or {}
    link_rows = []
    for name in ("plant_rx", "fsw_rx"):
        s = link.get(name) or {}
        if s:
            link_rows.append((name, s.get("accepted_total"), s.get("lost"), s.get("rejected_total"),
                              ", ".join(f"{k} {v}" for k, v in (s.get("rejected") or {}).items() if v) or "-"))
    timing = [(k, (report.get(k) or {}).get("p50_ms"), (report.get(k) or {}).get("p99_ms"),
               (report.get(k) or {}).get("max_ms"))
              for k in ("control_jitter", "plant_pacing", "sensor_to_command", "round_trip", "fsw_step_time",
                        "guidance_latency")]
    hil_rows = [("fault profile", report.get("profile")), ("speed", report.get("speed")),
                ("lockstep", report.get("lockstep")), ("guidance worker", report.get("guidance_worker")),
                ("wall time", raw(fmt(report.get("wall_time_s"), ".1f", "s"))),
                ("complete", report.get("complete")), ("interrupted", report.get("interrupted"))]
    body = (table(link_rows, ("receiver", "accepted", "lost", "rejected", "rejections")) + "<h3>Timing [ms]</h3>"
            + table(timing, ("quantity", "p50", "p99", "max")) + "<h3>Cycle slips</h3>"
            + kv_table(report.get("cycle_slips") or {}))
    secs = [section("summary", "Summary", _verdict(crit) + table(hil_rows + _summary_rows(m), ("quantity", "value"))),
            section("criteria", "Criteria", criteria_table(crit))]
    plots = _plots_section(out)
    secs.append((plots[0], plots[1], plot_note + plots[2]))
    secs.append(_events_section(m.get("transitions") or (fsw.get("fsw") or {}).get("transitions") or [],
                                fsw.get("events") or [], m.get("touchdown_time_s") or fsw.get("mission_time_s")))
    secs.append(section("link", "Link and timing", body))
    g = report.get("ground")
    if g:
        cmds = [(c.get("token"), c.get("code"), c.get("sent_s"), c.get("status") or "no ack", c.get("rtt_ms"))
                for c in g.get("commands") or []]
        secs.append(section("ground", "Ground station",
                            table([("telemetry packets received", g.get("telemetry_received")),
                                   ("rejected / lost", f"{(g.get('link') or {}).get('rejected_total')} / "
                                                       f"{(g.get('link') or {}).get('lost')}"),
                                   ("commands sent / acknowledged / accepted",
                                    f"{g.get('commands_sent')} / {g.get('commands_acknowledged')} / "
                                    f"{g.get('commands_accepted')}")], ("quantity", "value"))
                            + (table(cmds, ("token", "command", "sent [s]", "ack", "round trip [ms]")) if cmds
                               else "<p>No ground command was sent.</p>")))
    cmp_ = report.get("comparison")
    if cmp_:
        rows = [(k, v, (cmp_.get("tolerances") or {}).get(k)) for k, v in (cmp_.get("differences") or {}).items()]
        secs.append(section("comparison", "HIL against the in-process flight",
                            f"<p>{'MATCHED' if cmp_.get('matched') else 'DIFFERENT'}"
                            f"{' (identical)' if cmp_.get('identical') else ''}</p>"
                            + table(rows, ("metric", "HIL - SIL", "tolerance"))))
    secs.append(manifest_section(out, manifest))
    path = out / "report.html"
    path.write_text(page(f"rlv hil run: {m.get('case')} flight report",
                         f"{m.get('ended_by')} -- {m.get('end_reason') or ''}", secs))
    return path
