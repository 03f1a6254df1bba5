"""Open-loop replay: propagate the plant with a command history (``rlv replay``).

Scenario TOML (``[replay]``, e.g. ``ground_sim/data/replay_default.toml``)::

    [replay]
    name = "default"
    duration_s = 100.0          # time limit of the run
    log_rate_hz = 10.0          # telemetry rate; must divide the flight-software rate
    aero = "drag"               # "none" | "drag" | "tables"
    atmosphere = "us76"         # "us76" | "exponential" | "none" (vacuum)
    gravity = "inverse_square"  # "inverse_square" | "constant"
    wind = ["steady"]           # any of "steady", "dryden", "gusts" ([] = calm)
    wind_seed = 1
    loss_of_control = true
    dt_s = 0.001                # optional: fine step (default: the plant file)
    fsw_rate_hz = 100.0         # optional: command sampling rate (default: the plant file)
    plant_file = ""             # optional, relative to the scenario ("" = ground_sim/data/plant.toml)
    vehicle_file = ""           # optional, relative to the scenario ("" = gnc/data/vehicle.toml)
    commands_file = ""          # optional default command history, relative to the scenario
    settle_actuators = true     # start the actuators at the first command (else at rest, engine off)
    [replay.initial]
    mass_kg = 14000.0
    r_I_m = [25000.0, 0.0, -15000.0]
    v_I_m_s = [-850.0, -0.1, 950.0]
    omega_B_rad_s = [0.0, 0.0, 0.0]
    q_BI = [0.0, 0.0, 0.0, 1.0]  # optional: omitted = engine-first along the initial velocity

Commands CSV: a header with exactly the columns ``t, thrust_n, gimbal_y_rad, gimbal_z_rad, fin1_rad, fin2_rad,
fin3_rad, fin4_rad`` (any order; ``#`` comment lines and blank lines are skipped), times strictly increasing,
the first at ``t <= 0``.  Each row is held until the next one; the plant samples the history at its
flight-software ticks (the demand of tick ``k`` is the last row with ``t <= k * tick``).
"""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gnc.config import ConfigError, data_path, load_table, load_vehicle, require
from gnc.frames import engine_first_attitude
from gnc.interfaces import ActuatorCommand
from ground_sim.plant.config import (AERO_MODELS, WIND_COMPONENTS, InitialState, load_plant_config)
from ground_sim.plant.plant import TELEMETRY_COLUMNS, Plant

__all__ = ["ReplayScenario", "ReplayInitial", "CommandHistory", "load_replay_scenario", "load_commands",
           "run_replay", "resolve_path", "COMMAND_COLUMNS", "default_scenario_path"]

#: longest replay accepted (a re-entry burn lasts about a minute; the bound keeps the telemetry buffer, sized
#: from the duration, far below any machine's memory -- tests/fuzz/test_fuzz_parameter_files.py)
MAX_DURATION_S = 3600.0
COMMAND_COLUMNS = ("t", "thrust_n", "gimbal_y_rad", "gimbal_z_rad", "fin1_rad", "fin2_rad", "fin3_rad", "fin4_rad")



@dataclass(frozen=True)
class ReplayInitial:
    mass_kg: float
    r_I_m: tuple[float, float, float]
    v_I_m_s: tuple[float, float, float]
    omega_B_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    q_BI: typing.Optional[tuple[float, float, float, float]] = None

    def validate(self):
        require(self.mass_kg > 0, f"mass_kg: must be > 0, got {self.mass_kg}")
        require(self.r_I_m[0] > 0, f"r_I_m[0]: initial altitude must be > 0, got {self.r_I_m[0]}")
        if self.q_BI is None:
            require(math.hypot(*self.v_I_m_s) > 0, "q_BI: required when the initial velocity is zero")
        else:
            n = math.sqrt(sum(c * c for c in self.q_BI))
            require(abs(n - 1.0) < 1e-6, f"q_BI: must be a unit quaternion (norm {n:.6g})")


@dataclass(frozen=True)
class ReplayScenario:
    name: str
    duration_s: float
    initial: ReplayInitial
    log_rate_hz: float = 10.0
    aero: str = "drag"
    atmosphere: str = "us76"
    gravity: str = "inverse_square"
    wind: tuple[str, ...] = ()
    wind_seed: int = 1
    loss_of_control: bool = True
    dt_s: typing.Optional[float] = None
    fsw_rate_hz: typing.Optional[float] = None
    plant_file: str = ""
    vehicle_file: str = ""
    commands_file: str = ""
    settle_actuators: bool = True

    def validate(self):
        require(0 < self.duration_s <= MAX_DURATION_S,
                 f"duration_s: must be in (0, {MAX_DURATION_S:g}] s, got {self.duration_s}")
        require(0 < self.log_rate_hz <= 1e4, f"log_rate_hz: must be in (0, 1e4] Hz, got {self.log_rate_hz}")
        require(self.aero in AERO_MODELS,
                 f"aero: unknown aero model {self.aero!r} (expected one of {', '.join(AERO_MODELS)})")
        require(self.atmosphere in ("us76", "exponential", "none"),
                 f"atmosphere: unknown model {self.atmosphere!r} (expected 'us76', 'exponential' or 'none')")
        require(self.gravity in ("inverse_square", "constant"),
                 f"gravity: unknown model {self.gravity!r} (expected 'inverse_square' or 'constant')")
        for i, c in enumerate(self.wind):
            require(c in WIND_COMPONENTS,
                     f"wind[{i}]: unknown wind model {c!r} (expected any of {', '.join(WIND_COMPONENTS)})")
        require(self.wind_seed >= 0, "wind_seed: must be >= 0")


def default_scenario_path() -> Path:
    return data_path("replay_default.toml", "ground_sim")


def load_replay_scenario(path: str | Path | None = None) -> tuple[ReplayScenario, Path]:
    """``(scenario, path)``; errors name the file and the field (``replay.initial.mass_kg``)."""
    path = Path(path) if path else default_scenario_path()
    return load_table(ReplayScenario, path, "replay"), path


# ---------------------------------------------------------------------------------------------- commands
@dataclass(frozen=True)
class CommandHistory:
    """Rows of a command file: ``t_s`` (n,) and ``values`` (n, 7) in ``COMMAND_COLUMNS[1:]`` order."""
    t_s: np.ndarray
    values: np.ndarray
    source: str = ""

    def command(self, i: int) -> ActuatorCommand:
        v = self.values[i]
        return ActuatorCommand(float(self.t_s[i]), float(v[0]), float(v[1]), float(v[2]),
                               (float(v[3]), float(v[4]), float(v[5]), float(v[6])))

    def index_at(self, t: float) -> int:
        """Index of the row in force at ``t`` (the last row with ``t_row <= t``)."""
        return int(np.searchsorted(self.t_s, t + 1e-9, side="right")) - 1


def load_commands(path: str | Path) -> CommandHistory:
    """Parse a command CSV; a malformed file raises :class:`ConfigError` naming the file, line and column."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"commands file not found: {path}")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read the commands file ({exc})") from None
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ConfigError(f"{path}: empty commands file (expected a header {','.join(COMMAND_COLUMNS)})")
    hdr_line, hdr = lines[0]
    header = [h.strip() for h in next(csv.reader([hdr]))]
    missing = [c for c in COMMAND_COLUMNS if c not in header]
    unknown = [h for h in header if h not in COMMAND_COLUMNS]
    if missing or unknown or len(set(header)) != len(header):
        raise ConfigError(f"{path} line {hdr_line}: bad header {header}: "
                          + (f"missing column(s) {missing}; " if missing else "")
                          + (f"unknown column(s) {unknown}; " if unknown else "")
                          + f"expected exactly {', '.join(COMMAND_COLUMNS)}")
    order = [header.index(c) for c in COMMAND_COLUMNS]
    rows = []
    for lineno, ln in lines[1:]:
        cells = [c.strip() for c in next(csv.reader([ln]))]
        if len(cells) != len(header):
            raise ConfigError(f"{path} line {lineno}: expected {len(header)} values, got {len(cells)}")
        vals = []
        for j in order:
            try:
                v = float(cells[j])
            except ValueError:
                raise ConfigError(f"{path} line {lineno}, column {header[j]!r}: not a number: {cells[j]!r}") from None
            if not math.isfinite(v):
                raise ConfigError(f"{path} line {lineno}, column {header[j]!r}: must be finite, got {cells[j]!r}")
            vals.append(v)
        if rows and not vals[0] > rows[-1][1][0]:
            raise ConfigError(f"{path} line {lineno}: times must be strictly increasing "
                              f"(t = {vals[0]:g} after t = {rows[-1][1][0]:g})")
        rows.append((lineno, vals))
    if not rows:
        raise ConfigError(f"{path}: no command rows after the header")
    if rows[0][1][0] > 0.0:
        raise ConfigError(f"{path} line {rows[0][0]}: the first row must start at t <= 0 (got t = {rows[0][1][0]:g})")
    arr = np.array([v for _, v in rows], dtype=float)
    return CommandHistory(arr[:, 0].copy(), np.ascontiguousarray(arr[:, 1:]), str(path))


# ---------------------------------------------------------------------------------------------- running
def resolve_path(base: Path, name: str) -> Path | None:
    """``name`` (a file named in the scenario file ``base``) as a path: absolute as given, relative to
    ``base``'s folder otherwise; None for an empty name."""
    if not name:
        return None
    p = Path(name)
    return p if p.is_absolute() else (base.parent / p)


def build_plant(sc: ReplayScenario, scenario_path: Path, first_command: ActuatorCommand | None) -> Plant:
    plant_path = resolve_path(scenario_path, sc.plant_file)
    cfg = load_plant_config(plant_path)
    vehicle = load_vehicle(resolve_path(scenario_path, sc.vehicle_file)) if sc.vehicle_file else load_vehicle()
    integ = cfg.integrator
    integ = dataclasses.replace(integ, dt_s=sc.dt_s if sc.dt_s is not None else integ.dt_s,
                                fsw_rate_hz=sc.fsw_rate_hz if sc.fsw_rate_hz is not None else integ.fsw_rate_hz)
    env = dataclasses.replace(cfg.environment, atmosphere=sc.atmosphere, gravity=sc.gravity)
    try:
        cfg = cfg.with_(integrator=integ, environment=env, aero__model=sc.aero, wind__components=tuple(sc.wind),
                        wind__seed=sc.wind_seed, loss_of_control__enabled=sc.loss_of_control)
    except ConfigError as exc:
        raise ConfigError(f"{scenario_path}: {exc}") from None
    ini = sc.initial
    q = ini.q_BI if ini.q_BI is not None else tuple(float(x) for x in engine_first_attitude(ini.v_I_m_s))
    try:
        initial = InitialState(ini.mass_kg, ini.r_I_m, ini.v_I_m_s, q, ini.omega_B_rad_s)
        return Plant(initial, cfg, vehicle, t_max_s=sc.duration_s,
                     initial_actuators=first_command if sc.settle_actuators else None)
    except ConfigError as exc:
        raise ConfigError(f"{scenario_path}: replay.{exc}") from None


def run_replay(scenario_path: str | Path | None, commands_path: str | Path | None = None,
               out_dir: str | Path | None = None, on_validated=None) -> dict:
    """Run a replay; returns the summary (metrics, ending event, run facts).  ``out_dir`` receives
    ``telemetry.csv`` (``TELEMETRY_COLUMNS`` at the log rate plus the final state) and ``summary.json``.
    ``on_validated()``, if given, is called once every input has been checked and before the first plant
    step (``rlv replay`` announces the kernel compile there, so bad input gets its one error line alone:
    ``tests/fuzz/test_fuzz_cli.py::test_bad_input_is_one_line_even_with_cold_kernels``)."""
    sc, spath = load_replay_scenario(scenario_path)
    cpath = Path(commands_path) if commands_path else resolve_path(spath, sc.commands_file)
    if cpath is None:
        raise ConfigError(f"{spath}: no command history: pass --commands FILE or set replay.commands_file")
    hist = load_commands(cpath)
    plant = build_plant(sc, spath, hist.command(0))
    fsw_hz = 1.0 / plant.tick_s
    ratio = fsw_hz / sc.log_rate_hz
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        raise ConfigError(f"{spath}: replay.log_rate_hz: {sc.log_rate_hz} Hz must divide the flight-software "
                          f"rate {fsw_hz:g} Hz")
    log_every = int(round(ratio))
    if on_validated is not None:
        on_validated()
    n_max = int(math.ceil(sc.duration_s * sc.log_rate_hz)) + 3
    tele = np.empty((n_max, len(TELEMETRY_COLUMNS)))
    n_log = 0
    plant.telemetry_row(tele[n_log])
    n_log += 1
    cmds = {}
    wall0 = time.perf_counter()
    while not plant.done:
        i = hist.index_at(plant.t_s)
        cmd = cmds.get(i)
        if cmd is None:
            cmd = cmds[i] = hist.command(i)
        plant.step(cmd)
        if (plant.ticks % log_every == 0 or plant.done) and n_log < n_max:
            plant.telemetry_row(tele[n_log])
            n_log += 1
    wall = time.perf_counter() - wall0
    summary = {"scenario": sc.name, "scenario_file": str(spath), "commands_file": str(cpath),
               "command_rows": int(hist.t_s.size), "aero": sc.aero, "atmosphere": sc.atmosphere,
               "wind": list(sc.wind), "wind_seed": sc.wind_seed, "dt_s": plant.dt_s, "fsw_rate_hz": fsw_hz,
               "ticks": plant.ticks, "telemetry_rows": n_log}
    summary.update(plant.summary())
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        np.savetxt(out / "telemetry.csv", tele[:n_log], delimiter=",", header=",".join(TELEMETRY_COLUMNS),
                   comments="", fmt="%.10g")
        (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
        summary["out_dir"] = str(out)
    summary["_wall_s"] = wall   # not written to summary.json (non-deterministic)
    return summary
