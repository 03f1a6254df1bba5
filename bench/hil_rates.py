"""Control-rate sweep of the HIL bench: one ``rlv hil run`` (no faults, no in-process twin) per rate, and the
table of what held: control jitter, deadline misses, held commands, landing.

    python -m bench.hil_rates [--rates 100,200,500] [--t-max S] [--profile NAME] [--realtime] [--json] [--out DIR]

A rate *holds* when its deadlines hold: the plant found the command answering its last sample at (almost)
every step -- *deadline misses* (steps on a held or safe command) at most 0.5 % of the ticks -- and the flight
software's scheduler slipped at most 0.1 % of its cycles.  Single OS hiccups of a loaded machine (a 50-200 ms
stall of every process, visible as the max jitter and as plant pacing overruns) are reported, not judged.
The machine's load averages (``/proc/loadavg``) are recorded before and after every run: the numbers are
only as good as the machine was quiet.  ``--tabulate DIR`` re-reads the reports of an earlier sweep.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

MISSED_FRACTION_OK = 0.005     # deadline misses (held + safe steps at the plant) per tick
SLIP_FRACTION_OK = 0.001       # FSW scheduler cycle slips per tick


def loadavg() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "n/a"


def row(rate: float, rep: dict, load_before: str, load_after: str) -> dict:
    m = rep["metrics"]
    pc = rep.get("plant_commands") or {}
    fc = rep.get("fsw_counters") or {}
    pace = rep.get("plant_pacing") or {}
    ticks = (pc.get("fresh") or 0) + (pc.get("held") or 0) + (pc.get("safe") or 0)
    fsw = {}
    if rep.get("out_dir"):
        try:
            fsw = json.loads((Path(rep["out_dir"]) / "fsw_summary.json").read_text())
        except (OSError, ValueError):
            fsw = {}
    # control steps longer than a period, except tick 0: the initial plan, computed while the plant waits
    slow = sum(1 for t, _dt in fsw.get("slow_ticks") or [] if t > 0)
    j = rep.get("control_jitter") or {}
    held = pc.get("held") or 0
    misses = held + (pc.get("safe") or 0)
    holds = (ticks > 0 and misses <= MISSED_FRACTION_OK * ticks
             and (m.get("cycle_slips") or 0) <= SLIP_FRACTION_OK * ticks)
    return {"rate_hz": rate, "jitter_p50_ms": j.get("p50_ms"), "jitter_p99_ms": j.get("p99_ms"),
            "jitter_max_ms": j.get("max_ms"), "cycle_slips": m.get("cycle_slips"),
            "control_overruns": m.get("control_overruns"), "slow_steps": slow,
            "step_p99_ms": (rep.get("fsw_step_time") or {}).get("p99_ms"),
            "missed_ticks": fc.get("missed_ticks", 0), "plant_overruns": pace.get("overruns"),
            "plant_lateness_p99_ms": pace.get("p99_ms"), "ticks": ticks, "held": held, "safe": pc.get("safe"),
            "deadline_misses_pct": 100.0 * misses / ticks if ticks else None,
            "ended_by": m.get("ended_by"), "final_mode": m.get("final_mode"),
            "lateral_error_m": m.get("lateral_error_m"), "final_speed_m_s": m.get("final_speed_m_s"),
            "guidance_updates": m.get("guidance_updates"), "guidance_rejected": m.get("guidance_rejected"),
            "cpu_s": rep.get("cpu_time_s"), "wall_s": rep.get("wall_time_s"),
            "load_before": load_before, "load_after": load_after, "holds": bool(holds)}


def _f(v, fmt):
    return "n/a" if v is None else format(v, fmt)


def table(rows) -> str:
    head = (f"{'rate':>6} {'jit p50':>8} {'p99':>7} {'max':>7} {'slips':>5} {'slow':>5} {'missed':>6} "
            f"{'p.ovr':>5} {'held':>6} {'safe':>4} {'miss%':>6} {'lateral':>8} {'speed':>6}  {'end':<10} {'mode':<15} "
            f"{'load before -> after':<34} holds")
    lines = [head]
    for r in rows:
        lines.append(f"{r['rate_hz']:>6g} {_f(r['jitter_p50_ms'], '8.3f')} {_f(r['jitter_p99_ms'], '7.3f')} "
                     f"{_f(r['jitter_max_ms'], '7.1f')} {_f(r['cycle_slips'], '5d')} {r['slow_steps']:>5d} "
                     f"{r['missed_ticks']:>6d} {_f(r['plant_overruns'], '5d')} {r['held']:>6d} {_f(r['safe'], '4d')} "
                     f"{_f(r['deadline_misses_pct'], '6.2f')} "
                     f"{_f(r['lateral_error_m'], '8.2f')} {_f(r['final_speed_m_s'], '6.2f')}  "
                     f"{str(r['ended_by']):<10} {str(r['final_mode']):<15} "
                     f"{r['load_before'] + ' -> ' + r['load_after']:<34} {'yes' if r['holds'] else 'NO'}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.hil_rates", description=__doc__.split("\n\n")[0])
    ap.add_argument("--rates", default="100,200,500", help="comma-separated control rates, Hz")
    ap.add_argument("--t-max", type=float, default=None, help="simulated s per flight (default: to touchdown)")
    ap.add_argument("--profile", default="none", help="fault profile (default none)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--out", default="out/hil_rates", metavar="DIR", help="artefacts (one directory per rate)")
    ap.add_argument("--realtime", action="store_true", help="loops under SCHED_FIFO (rlv hil run --realtime)")
    ap.add_argument("--tabulate", default=None, metavar="DIR", help="re-read DIR/hil_rates.json's runs, no new run")
    args = ap.parse_args(argv)
    if args.tabulate:
        return _tabulate(Path(args.tabulate), args.json)
    try:
        rates = [float(x) for x in args.rates.split(",") if x.strip()]
    except ValueError:
        ap.error(f"--rates: expected numbers separated by commas, got {args.rates!r}")
    if not rates or any(not r > 0 for r in rates):
        ap.error(f"--rates: every rate must be > 0 Hz, got {args.rates!r}")
    from ground_sim.hil.run import HilRunConfig, run_hil
    from ground_sim.hil.setup import SimChoices
    out = Path(args.out)
    rows = []
    for rate in rates:
        before = loadavg()
        try:
            rep = run_hil(HilRunConfig(choices=SimChoices(rate_hz=rate, t_max_s=args.t_max), profile=args.profile,
                                       compare=False, out_dir=str(out / f"rate_{rate:g}"),
                                       rt_priority=10 if args.realtime else 0))
        except (RuntimeError, ValueError) as exc:
            print(f"bench.hil_rates: {rate:g} Hz: error: {exc}", file=sys.stderr)
            return 2
        rows.append(row(rate, rep, before, loadavg()))
        if not args.json:
            print(table(rows[-1:]).splitlines()[-1] if len(rows) > 1 else table(rows), flush=True)
    held = [r["rate_hz"] for r in rows if r["holds"]]
    summary = {"rows": rows, "highest_rate_held_hz": max(held) if held else None, "out_dir": str(out)}
    (out / "hil_rates.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"highest rate that held: {_f(summary['highest_rate_held_hz'], 'g')} Hz  (wrote {out}/hil_rates.json)")
    return 0


def _tabulate(out: Path, as_json: bool) -> int:
    try:
        old = json.loads((out / "hil_rates.json").read_text())["rows"]
    except (OSError, ValueError, KeyError) as exc:
        print(f"bench.hil_rates: --tabulate {out}: no readable hil_rates.json ({exc})", file=sys.stderr)
        return 2
    rows = []
    for r in old:
        rep = json.loads((out / f"rate_{r['rate_hz']:g}" / "hil_report.json").read_text())
        rep["out_dir"] = str(out / f"rate_{r['rate_hz']:g}")
        rows.append(row(r["rate_hz"], rep, r["load_before"], r["load_after"]))
    held = [r["rate_hz"] for r in rows if r["holds"]]
    summary = {"rows": rows, "highest_rate_held_hz": max(held) if held else None, "out_dir": str(out)}
    print(json.dumps(summary, indent=2) if as_json else table(rows) + "\nhighest rate that held: "
          + _f(summary["highest_rate_held_hz"], "g") + " Hz")
    return 0


if __name__ == "__main__":
    sys.exit(main())
