"""``rlv replay SCENARIO.toml --commands COMMANDS.csv [--json] [--out DIR]``: open-loop plant propagation."""
from __future__ import annotations

from ground_sim.cli import emit


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "replay", help="propagate the 6-DoF plant open-loop with a command history",
        description="Propagate the truth plant open-loop with a command history (CSV columns t, thrust_n, "
                    "gimbal_y_rad, gimbal_z_rad, fin1_rad..fin4_rad; each row held until the next).")
    p.add_argument("scenario", nargs="?", default=None,
                   help="scenario TOML ([replay]); default: the shipped ground_sim/data/replay_default.toml")
    p.add_argument("--commands", default=None,
                   help="command history CSV (default: the scenario's commands_file)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--out", default=None, metavar="DIR", help="write telemetry.csv and summary.json here")
    p.set_defaults(func=run)


def _fmt(v, unit="", prec=1):
    return "n/a" if v is None else f"{v:.{prec}f}{unit}"


def run(args) -> int:
    from ground_sim.progress import note_kernels
    from ground_sim.replay import run_replay
    s = run_replay(args.scenario, args.commands, args.out, on_validated=lambda: note_kernels(("plant",)))
    wall = s.pop("_wall_s")
    clipped = sum(s["commands_clipped"].values())
    human = "\n".join([
        f"replay {s['scenario']!r}: {s['reason']}  ({s['ticks']} ticks, {wall:.2f} s wall)",
        f"  models: aero={s['aero']} atmosphere={s['atmosphere']} wind={'+'.join(s['wind']) or 'calm'}"
        f" dt={s['dt_s'] * 1e3:g} ms",
        f"  final: m={s['final_mass_kg']:.1f} kg (margin {s['propellant_margin_kg']:.1f} kg)"
        f"  altitude={s['final_altitude_m']:.1f} m  lateral error={s['lateral_error_m']:.1f} m",
        f"  speed={s['final_speed_m_s']:.2f} m/s (vertical {s['final_vertical_speed_m_s']:.2f} m/s)"
        f"  tilt={s['final_tilt_deg']:.2f} deg  rate={s['final_rate_deg_s']:.2f} deg/s",
        f"  max Q={s['max_dynamic_pressure_pa'] / 1e3:.1f} kPa at t={s['t_max_dynamic_pressure_s']:.1f} s"
        f"  max Q*alpha={s['max_q_alpha_pa_rad'] / 1e3:.2f} kPa rad  max Mach={s['max_mach']:.2f}",
        f"  clipped commands: {clipped}  burn time: {_fmt(s['burn_time_s'], ' s')}"
        + (f"\n  wrote {s['out_dir']}/telemetry.csv, summary.json" if "out_dir" in s else ""),
    ])
    emit(args, s, human)
    return 0
