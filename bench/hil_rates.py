"""Control-rate sweep of the HIL bench: one ``rlv hil run`` (no faults, no in-process twin) per rate, and the
table of what held: control jitter, deadline misses, held commands, landing.

    python -m bench.hil_rates [--rates 100,200,500] [--t-max S] [--profile NAME] [--json] [--out DIR]

A rate *holds* when the flight software never slipped a cycle, no control step took longer than a period, and
the plant found a fresh command at (almost) every step (held <= 0.5 % of the ticks) without a pacing overrun.
The machine's load averages (``/proc/loadavg``) are recorded before and after every run: the numbers are
only as good as the machine was quiet.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HELD_FRACTION_OK = 0.005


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
    slow = len(fsw.get("slow_ticks") or [])
    j = rep.get("control_jitter") or {}
    held = pc.get("held") or 0
    holds = (m.get("cycle_slips") == 0 and slow == 0 and (pace.get("overruns") or 0) == 0
             and pc.get("safe", 0) == 0 and ticks > 0 and held <= HELD_FRACTION_OK * ticks)
    return {"rate_hz": rate, "jitter_p50_ms": j.get("p50_ms"), "jitter_p99_ms": j.get("p99_ms"),
            "jitter_max_ms": j.get("max_ms"), "cycle_slips": m.get("cycle_slips"),
            "control_overruns": m.get("control_overruns"), "slow_steps": slow,
            "step_p99_ms": (rep.get("fsw_step_time") or {}).get("p99_ms"),
            "missed_ticks": fc.get("missed_ticks", 0), "plant_overruns": pace.get("overruns"),
            "plant_lateness_p99_ms": pace.get("p99_ms"), "ticks": ticks, "held": held, "safe": pc.get("safe"),
            "ended_by": m.get("ended_by"), "final_mode": m.get("final_mode"),
            "lateral_error_m": m.get("lateral_error_m"), "final_speed_m_s": m.get("final_speed_m_s"),
            "guidance_updates": m.get("guidance_updates"), "guidance_rejected": m.get("guidance_rejected"),
            "cpu_s": rep.get("cpu_time_s"), "wall_s": rep.get("wall_time_s"),
            "load_before": load_before, "load_after": load_after, "holds": bool(holds)}


def _f(v, fmt):
    return "n/a" if v is None else format(v, fmt)


def table(rows) -> str:
    head = (f"{'rate':>6} {'jit p50':>8} {'p99':>7} {'max':>7} {'slips':>5} {'slow':>5} {'missed':>6} "
            f"{'p.ovr':>5} {'held':>6} {'safe':>4} {'lateral':>8} {'speed':>6}  {'end':<10} {'mode':<15} "
            f"{'load before -> after':<34} holds")
    lines = [head]
    for r in rows:
        lines.append(f"{r['rate_hz']:>6g} {_f(r['jitter_p50_ms'], '8.3f')} {_f(r['jitter_p99_ms'], '7.3f')} "
                     f"{_f(r['jitter_max_ms'], '7.1f')} {_f(r['cycle_slips'], '5d')} {r['slow_steps']:>5d} "
                     f"{r['missed_ticks']:>6d} {_f(r['plant_overruns'], '5d')} {r['held']:>6d} {_f(r['safe'], '4d')} "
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
    args = ap.parse_args(argv)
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
                                       compare=False, out_dir=str(out / f"rate_{rate:g}")))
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


if __name__ == "__main__":
    sys.exit(main())
