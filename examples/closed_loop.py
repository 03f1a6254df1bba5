"""Fly one closed-loop re-entry and landing (truth plant + flight software on one simulated clock) and read the
telemetry -- what ``rlv sim`` does, from Python.

    python examples/closed_loop.py [--case LosslessTime2] [--t-max 200] [--out DIR]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ground_sim import SilConfig, run_sil


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="LosslessTime2")
    ap.add_argument("--t-max", type=float, default=200.0, help="time limit of the flight, s")
    ap.add_argument("--out", type=Path, default=None, help="also write the flight plots and report.html here")
    args = ap.parse_args(argv)

    result = run_sil(SilConfig(case=args.case, t_max_s=args.t_max))
    s = result.summary
    print(f"{s['case']}: ended by {s['ended_by']} at mode {s['final_mode']}; lateral error {s['lateral_error_m']:.2f} m,"
          f" speed {s['final_speed_m_s']:.2f} m/s, final mass {s['final_mass_kg']:.1f} kg")
    for tr in s["transitions"]:
        print(f"  t = {tr['t_s']:6.2f} s  {tr['from']} -> {tr['to']} ({tr['reason']})")

    # flight-software telemetry (10 Hz): named columns, flight_sw.telemetry.COLUMNS
    tel = result.fsw.telemetry
    t, alt, ref_alt = tel.column("t_s"), tel.column("r_x_m"), tel.column("ref_r_x_m")
    tracking = np.nanmax(np.abs(alt - ref_alt)) if alt.size else float("nan")
    print(f"  telemetry: {t.size} records from {t[0]:.1f} to {t[-1]:.1f} s; altitude {alt[0]:.0f} -> {alt[-1]:.0f} m;"
          f" worst |altitude - plan| {tracking:.1f} m; {int(np.nanmax(tel.column('guidance_updates')))} plans in force")
    # truth (plant) records: result.truth rows, result.truth_columns names
    truth = dict(zip(result.truth_columns, result.truth.T))
    print(f"  truth: max dynamic pressure {np.max(truth['q_pa']) / 1e3:.1f} kPa, max Mach {np.max(truth['mach']):.2f}")

    if args.out is not None:
        from ground_sim.commands.sim import LANDING_GOAL
        from ground_sim.plots.flight import plot_flight
        from ground_sim.report import write_sim_report
        args.out.mkdir(parents=True, exist_ok=True)
        plot_flight(args.out, result)
        print(f"  wrote {write_sim_report(args.out, s, LANDING_GOAL)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
