"""Software-in-the-loop closed loop: the truth plant and the flight software in one process, one simulated
clock (the flight software's base tick; the plant integrates its fine RK4 steps in between).

    sensor_0 = truth(t = 0) -> FSW.start (first plan, cold) -> cmd_0
    repeat:  sensor = plant.step(cmd)  ->  cmd = fsw.step(sensor)      until a plant event or t_max

Set-up: the flight software from :func:`flight_sw.assembly.build_flight_software`, the truth side (plant
configuration, initial truth state, first sample) from :mod:`ground_sim.scenario` -- the HIL bench builds both
the same way; the actuators start settled at the first command (the burn is already lit when the simulation
starts, as in the paper).

Fault injection (scenario file ``[[sil.fault]]`` entries, or :class:`Fault` objects) sits *between* the
two, never inside them: ``sensor_nan`` / ``sensor_stale`` corrupt the samples of a time window before the
flight software sees them, ``guidance_exception`` / ``guidance_nonfinite`` make the guidance solver raise or
return a plan with NaNs during a window.  The flight software must answer each with its defined response.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from flight_sw.assembly import FswChoices, build_flight_software
from flight_sw.fsw import FlightSoftware
from flight_sw.modes import Mode
from flight_sw.params import FswParams
from gnc import config
from gnc.config import ConfigError, build, read_toml
from gnc.control.layout import S_R, S_VALID
from gnc.guidance.problem import check_initial_mass
from gnc.interfaces import SensorData
from ground_sim.plant.plant import TELEMETRY_COLUMNS, Plant
from ground_sim.scenario import WIND_MODELS, first_sensor, initial_truth, plant_config

__all__ = ["Fault", "FaultySolver", "SilConfig", "SilResult", "run_sil", "load_sil_scenario", "WIND_CHOICES", "AERO_CHOICES",
           "FAULT_KINDS"]

WIND_CHOICES = tuple(WIND_MODELS)
AERO_CHOICES = ("drag", "tables")
FAULT_KINDS = ("sensor_nan", "sensor_stale", "guidance_exception", "guidance_nonfinite")


@dataclass(frozen=True)
class Fault:
    kind: str
    t_start_s: float
    t_end_s: float

    def validate(self):
        if self.kind not in FAULT_KINDS:
            raise ConfigError(f"kind: unknown fault {self.kind!r} (expected one of {', '.join(FAULT_KINDS)})")
        if not self.t_end_s >= self.t_start_s:
            raise ConfigError("t_end_s: must be >= t_start_s")

    def active(self, t: float) -> bool:
        return self.t_start_s <= t <= self.t_end_s


@dataclass(frozen=True)
class SilSection:
    t_max_s: float = 200.0
    fault: tuple[Fault, ...] = ()

    def validate(self):
        if not self.t_max_s > 0:
            raise ConfigError("t_max_s: must be > 0")


#: simulated seconds between two calls of ``SilConfig.progress``
PROGRESS_EVERY_S = 10.0


@dataclass
class SilConfig:
    case: str = "LosslessTime2"
    aero: str = "drag"                   # plant body aero: "drag" (Eq. 15) | "tables"
    wind: str = "none"                   # "none" | "dryden" | "gust"
    seed: int = 1
    aero_aware: bool | None = None       # guidance Eq. 31 (default: on with the tables model)
    scenario: config.Scenario | None = None
    t_max_s: float = 200.0
    faults: tuple[Fault, ...] = ()
    fsw: FswParams | None = None
    control_rate_hz: float | None = None
    telemetry_rate_hz: float = 10.0      # ground (truth) record rate
    # truth dispersions (Monte Carlo): callable(plant_cfg, vehicle, initial) -> (plant_cfg, truth_vehicle,
    # initial); the flight software keeps the nominal vehicle and sees the dispersed initial state
    perturb: Callable | None = None
    # progress (rlv sim): called as progress(sensor, fsw) every PROGRESS_EVERY_S of simulated time
    progress: Callable | None = None

    def validate(self):
        if self.aero not in AERO_CHOICES:
            raise ConfigError(f"aero: expected one of {', '.join(AERO_CHOICES)}, got {self.aero!r}")
        if self.wind not in WIND_CHOICES:
            raise ConfigError(f"wind: expected one of {', '.join(WIND_CHOICES)}, got {self.wind!r}")
        if not (self.t_max_s > 0 and math.isfinite(self.t_max_s)):
            raise ConfigError(f"t_max_s: must be a positive number of seconds, got {self.t_max_s!r}")
        if self.seed < 0:
            raise ConfigError("seed: must be >= 0")


@dataclass
class SilResult:
    summary: dict
    fsw: FlightSoftware = field(repr=False)
    plant: Plant = field(repr=False)
    truth: np.ndarray = field(repr=False)          # (n, len(TELEMETRY_COLUMNS)) truth records
    truth_columns: tuple = TELEMETRY_COLUMNS


def load_sil_scenario(path: str | Path) -> tuple[config.Scenario, SilSection]:
    """A scenario file: ``[scenario]`` (the :mod:`gnc.config` format of Table 2) and an optional ``[sil]``."""
    path = Path(path)
    raw = read_toml(path)
    if "scenario" not in raw:
        raise ConfigError(f"{path}: missing top-level table [scenario]")
    extra = set(raw) - {"scenario", "sil"}
    if extra:
        raise ConfigError(f"{path}: unknown top-level table(s) {sorted(extra)}")
    try:
        sc = build(config.Scenario, raw["scenario"], "scenario")
        sil = build(SilSection, raw.get("sil", {}), "sil")
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    check_initial_mass(config.load_vehicle(), sc, path)     # the SIL flies the shipped vehicle
    return sc, sil


class FaultySolver:
    """Fault-injection proxy around the guidance solver (ground side; the FSW sees an ordinary solver)."""

    def __init__(self, solver, faults, clock_t):
        self.inner = solver
        self.problem = solver.problem
        self.faults = [f for f in faults if f.kind.startswith("guidance")]
        self.clock_t = clock_t
        self.injected = 0

    def solve(self, x0, q0_fixed=False, reference=None, budget_s=None, **kw):
        t = self.clock_t()
        for f in self.faults:
            if f.active(t):
                self.injected += 1
                if f.kind == "guidance_exception":
                    raise RuntimeError(f"injected guidance fault at t = {t:.2f} s")
                res = self.inner.solve(x0, q0_fixed, reference=reference, budget_s=budget_s, **kw)
                if res.X.size:
                    res.X = res.X.copy()
                    res.X[len(res.X) // 2, 1] = np.nan
                return res
        return self.inner.solve(x0, q0_fixed, reference=reference, budget_s=budget_s, **kw)


def _rest_on_pad(fsw: FlightSoftware, last: SensorData, cmd, window_s: float = 3.0):
    """After the plant's touchdown event: the vehicle rests on the pad (the plant has no ground-contact model:
    its last measured position and attitude, zero velocity and rate), fed to the flight software until it
    declares the landing (engine off) or ``window_s`` passes.  Returns the seconds it took, or None."""
    dt = 1.0 / fsw.params.scheduler.base_rate_hz
    t = last.t_s
    for i in range(1, int(round(window_s / dt)) + 1):
        if fsw.mode == Mode.TOUCHDOWN and cmd.thrust_n == 0.0:
            return (i - 1) * dt
        rest = SensorData(t + i * dt, last.m_kg, last.r_I_m, (0.0, 0.0, 0.0), last.q_BI, (0.0, 0.0, 0.0))
        cmd = fsw.step(rest)
    return None


def run_sil(cfg: SilConfig | None = None, clock=time.perf_counter) -> SilResult:
    """Fly one closed-loop re-entry (plant and flight software on one simulated clock).

    Parameters
    ----------
    cfg : SilConfig, optional
        Case, plant aero and wind, seed, scenario, time limit, faults, flight-software parameters; default
        ``SilConfig()`` (LosslessTime2, Table 2, drag, no wind).
    clock : callable
        Wall clock of the flight software's budgets.

    Returns
    -------
    SilResult
        ``summary`` (the ``rlv sim --json`` fields and more), ``fsw`` (the flight software: ``telemetry``,
        ``events``, ``modes``, ``store``), ``plant`` and ``truth`` (rows of ``truth_columns``).
    """
    cfg = cfg or SilConfig()
    cfg.validate()
    wall0 = time.perf_counter()
    choices = FswChoices(case=cfg.case, plant_aero=cfg.aero, aero_aware=cfg.aero_aware, scenario=cfg.scenario,
                         rate_hz=cfg.control_rate_hz, params=cfg.fsw)
    fsw = build_flight_software(choices, clock=clock,
                                wrap_solver=lambda solver: FaultySolver(solver, cfg.faults, lambda: fsw.t_s))
    aero_aware = fsw.params.guidance.aero_aware
    base_hz = fsw.params.scheduler.base_rate_hz
    plant_cfg = plant_config(cfg.aero, cfg.wind, cfg.seed, base_hz)
    initial = initial_truth(cfg.scenario)
    truth_vehicle = fsw.vehicle
    if cfg.perturb is not None:
        plant_cfg, truth_vehicle, initial = cfg.perturb(plant_cfg, fsw.vehicle, initial)
        initial.validate()

    cmd = fsw.step(first_sensor(initial))
    plant = Plant(initial, plant_cfg, truth_vehicle, t_max_s=cfg.t_max_s, initial_actuators=cmd)
    rec_div = max(1, int(round(base_hz / cfg.telemetry_rate_hz)))
    truth = [plant.telemetry_row()]
    sensor_faults = [f for f in cfg.faults if f.kind.startswith("sensor")]
    ticks = 0
    prog_div = max(1, int(round(PROGRESS_EVERY_S * base_hz)))
    while not plant.done:
        sens = plant.step(cmd)
        ticks += 1
        if cfg.progress is not None and ticks % prog_div == 0:
            cfg.progress(sens, fsw)
        feed = sens
        for f in sensor_faults:
            if f.active(sens.t_s):
                a = sens.to_array()
                if f.kind == "sensor_nan":
                    a[S_R:S_R + 3] = np.nan
                else:
                    a[S_VALID] = 0.0
                feed = a
        cmd = fsw.step(feed)
        if ticks % rec_div == 0 or plant.done:
            truth.append(plant.telemetry_row())
    ps = plant.summary()
    landed_after_s = _rest_on_pad(fsw, sens, cmd) if ps["event"] == "touchdown" else None
    fs = fsw.summary()
    m_pred = fs["predicted_final_mass_kg"]
    m_f = ps["final_mass_kg"]
    touchdown = ps["event"] == "touchdown"
    summary = {
        "case": cfg.case, "aero": cfg.aero, "wind": cfg.wind, "seed": cfg.seed, "aero_aware_guidance": aero_aware,
        "control_rate_hz": base_hz,
        "final_mass_kg": m_f,
        "lateral_error_m": ps["lateral_error_m"],
        "final_speed_m_s": ps["final_speed_m_s"],
        "final_vertical_speed_m_s": ps["final_vertical_speed_m_s"],
        "touchdown_time_s": ps["t_final_s"] if touchdown else None,
        "guidance_updates": fs["guidance_updates"],
        "guidance_rejected": fs["guidance_rejected"],
        "cycle_slips": fs["cycle_slips"],
        "ended_by": ps["event"],
        "end_reason": ps["reason"],
        "final_mode": fs["mode"],
        "safe_reason": fs["safe_reason"],
        "predicted_final_mass_kg": m_pred,
        "final_mass_error_pct": 100.0 * (m_f - m_pred) / m_pred if m_pred and math.isfinite(m_pred) else None,
        "tilt_at_touchdown_deg": ps.get("tilt_at_touchdown_deg"),
        "max_q_pa": ps.get("max_dynamic_pressure_pa"),
        "guidance_requests": fs["guidance_requests"],
        "rejections": fs["rejections"],
        "guidance_max_latency_s": fs["guidance_max_latency_s"],
        "control_overruns": fs["control_overruns"],
        "max_cycle_s": fs["max_cycle_s"],
        "faults": fs["faults"],
        "task_errors": fs["task_errors"],
        "faults_injected": {"guidance": fsw.solver.injected, "sensor_windows": len(sensor_faults)},
        "transitions": fs["transitions"],
        "landed_detected_after_s": landed_after_s,
        "plant_clip_counts": ps.get("clip_counts", dict(plant.clip_counts)),
        "engine_ignitions": ps["engine_ignitions"],          # the truth engine's attempts, the lit start included
        "engine_failed_starts": ps["engine_failed_starts"],
        "engine_refused": ps["engine_refused"],
        "fsw_engine_ignitions": fs["engine"]["ignitions"],   # the flight software's own count of the same
        "lcvx_plans": fs["lcvx"]["accepted"],
        "flying": fs["lcvx"]["flying"],
        "wall_time_s": time.perf_counter() - wall0,
    }
    return SilResult(summary, fsw, plant, np.array(truth))
