"""Flight-software parameters: ``flight_sw/data/fsw.toml`` -> frozen, validated dataclasses.

Same machinery as :mod:`gnc.config` (:func:`gnc.config.build`): a missing, unknown, mistyped or out-of-range
field raises :class:`gnc.config.ConfigError` naming the file and the dotted field (``fsw.scheduler.base_rate_hz``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from gnc.config import data_path, load_table, require

__all__ = ["SchedulerParams", "GuidanceParams", "AcceptanceParams", "SensorParams", "ModeParams",
           "TelemetryParams", "FswParams", "load_fsw", "fsw_path"]



def _divisor(base_hz: float, rate_hz: float, what: str) -> int:
    n = base_hz / rate_hz
    require(n >= 1 - 1e-9 and abs(n - round(n)) < 1e-9,
             f"{what}: {rate_hz:g} Hz is not the base rate {base_hz:g} Hz divided by a whole number")
    return int(round(n))


@dataclass(frozen=True)
class SchedulerParams:
    """One clock: the base tick; every task runs every ``divisor`` ticks (rate groups)."""
    base_rate_hz: float = 100.0          # base tick = control rate (>= 500 Hz allowed)
    control_rate_hz: float = 100.0
    telemetry_rate_hz: float = 10.0
    guidance_rate_hz: float = 0.1        # paper: f_gui = 0.1 Hz
    control_budget_s: float = 0.004      # wall-clock budget per control tick (an overrun is a counted fault)
    telemetry_budget_s: float = 0.002
    guidance_budget_s: float = 3.0       # wall-clock budget of one guidance solve (SCvx is stopped there)

    def validate(self):
        require(self.base_rate_hz > 0 and math.isfinite(self.base_rate_hz), "base_rate_hz: must be > 0")
        for name in ("control_rate_hz", "telemetry_rate_hz", "guidance_rate_hz"):
            require(getattr(self, name) > 0, f"{name}: must be > 0")
            _divisor(self.base_rate_hz, getattr(self, name), name)
        for name in ("control_budget_s", "telemetry_budget_s", "guidance_budget_s"):
            require(getattr(self, name) > 0, f"{name}: must be > 0")

    @property
    def tick_s(self) -> float:
        return 1.0 / self.base_rate_hz

    def divisor(self, task: str) -> int:
        return _divisor(self.base_rate_hz, getattr(self, f"{task}_rate_hz"), f"{task}_rate_hz")


@dataclass(frozen=True)
class GuidanceParams:
    case: str = "LosslessTime2"
    nodes: int = 30
    aero_aware: bool = False             # Eq. 31 (c_ax per node from the C_D table)
    latency: str = "worst_case"          # "worst_case": a plan is usable worst_case_latency_s after the request;
                                         # "measured": after its measured compute time
    worst_case_latency_s: float = 3.0
    initial_latency_s: float = 0.0       # the first plan is computed before the burn starts (paper)
    initial_budget_s: float = 30.0       # ... with this wall-clock budget (it is not on the flight loop)
    no_replan_last_s: float = 10.0       # no new request when the active plan has less than this left
    # "wall": SCvx is stopped by the wall-clock budget and a plan later than its budget / worst case is
    # rejected (flight-like; results depend on the machine's load).  "iterations": only the iteration cap of
    # the guidance settings bounds a solve and the plan is released after worst_case_latency_s of simulated
    # time -- deterministic, for Monte Carlo campaigns and regression runs on a target of known worst case
    budget_mode: str = "wall"
    entry_timeout_s: float = 12.0        # no plan this long after the start: safe mode
    # backup guidance of the initial plan: when the first plan of `case` is rejected (there is no previous
    # plan to keep), the same request is solved once with this case ("" = none: straight to safe mode)
    fallback_case: str = "LosslessTime1"
    # On-board tuning of the state-triggered AoA constraint (Eq. 10) for the fin-stabilised vehicle; 0 keeps
    # the scenario's value (the paper's Q_max = 40 kPa, alpha_max = 5 deg)
    stc_q_max_pa: float = 3000.0
    stc_alpha_max_deg: float = 5.0
    # plans respect the engine's deep-throttle floor (gnc.config.Guidance.throttle_floor): the plant cannot
    # fly the paper's T_min = 0 coasts with the engine lit, and the plan's mass would be optimistic
    throttle_floor: bool = False
    # every re-plan inside the engine's mode sequence: the floor while lit, explicit coasts where an ignition
    # allows one (flight_sw.engine_plan, issue 13); false: the paper's bounds (or throttle_floor's)
    engine_aware: bool = True
    # a failed cold solve (initial plan, fallback case) rescued by the AoA continuation of the guidance
    # (gnc.guidance.continuation): off -- on the closed-loop envelope grid it landed 2 more points and lost 7
    aoa_continuation: bool = False

    def validate(self):
        require(self.nodes >= 3, "nodes: must be >= 3")
        require(self.budget_mode in ("wall", "iterations"),
                 f"budget_mode: expected 'wall' or 'iterations', got {self.budget_mode!r}")
        require(self.budget_mode == "wall" or self.latency == "worst_case",
                 "budget_mode = 'iterations' needs latency = 'worst_case' (a measured latency is not deterministic)")
        require(self.latency in ("worst_case", "measured"),
                 f"latency: expected 'worst_case' or 'measured', got {self.latency!r}")
        require(self.worst_case_latency_s > 0, "worst_case_latency_s: must be > 0")
        require(self.initial_latency_s >= 0, "initial_latency_s: must be >= 0")
        require(self.initial_budget_s > 0, "initial_budget_s: must be > 0")
        require(self.no_replan_last_s >= 0, "no_replan_last_s: must be >= 0")
        require(self.entry_timeout_s > 0, "entry_timeout_s: must be > 0")
        if self.fallback_case:
            from gnc.guidance.cases import get_case
            try:
                get_case(self.fallback_case)
            except ValueError as exc:
                require(False, f"fallback_case: {exc}")
        require(self.stc_q_max_pa >= 0, "stc_q_max_pa: must be >= 0 (0: the scenario's value)")
        require(0 <= self.stc_alpha_max_deg < 180, "stc_alpha_max_deg: must be in [0, 180) (0: the scenario's)")

    def tuned_scenario(self, scenario):
        """The scenario with the on-board STC overrides applied."""
        import dataclasses
        kw = {}
        if self.stc_q_max_pa > 0:
            kw["q_max_pa"] = self.stc_q_max_pa
        if self.stc_alpha_max_deg > 0:
            kw["alpha_max_deg"] = self.stc_alpha_max_deg
        return dataclasses.replace(scenario, **kw) if kw else scenario


@dataclass(frozen=True)
class AcceptanceParams:
    """Plan acceptance checks (paper: converged, ToF > 0, m_f > m_dry; plus ours) and their tolerances."""
    start_position_tol_m: float = 1.0        # plan must start at the state of the request
    start_velocity_tol_m_s: float = 0.5
    start_mass_tol_kg: float = 1.0
    # largest allowed value of each gnc.guidance.problem.constraint_violations entry (own unit)
    mass_kg: float = 1.0
    glide_slope_m: float = 5.0
    tilt_rad: float = 0.02
    omega_rad_s: float = 0.02
    quat_norm: float = 0.01
    aoa_rad: float = 0.25                    # Eq. 10 is a soft (buffered) state-triggered constraint
    gimbal_rad: float = 0.01
    thrust_max_n: float = 2000.0
    thrust_min_n: float = 2000.0

    def validate(self):
        for f in self.__dataclass_fields__:
            require(getattr(self, f) >= 0, f"{f}: must be >= 0")

    def tolerance(self, key: str) -> float:
        return {"mass": self.mass_kg, "glide_slope": self.glide_slope_m, "tilt": self.tilt_rad,
                "omega": self.omega_rad_s, "quat_norm": self.quat_norm, "aoa": self.aoa_rad,
                "gimbal": self.gimbal_rad, "thrust_max": self.thrust_max_n,
                "thrust_min": self.thrust_min_n}.get(key, 0.0)


@dataclass(frozen=True)
class SensorParams:
    stale_limit_ticks: int = 10          # consecutive invalid / stale samples tolerated (last command held)
    max_age_s: float = 0.05              # a sample older than this (FSW clock - sample time) is stale

    def validate(self):
        require(self.stale_limit_ticks >= 0, "stale_limit_ticks: must be >= 0")
        require(self.max_age_s > 0, "max_age_s: must be > 0")


@dataclass(frozen=True)
class ModeParams:
    touchdown_altitude_m: float = 5.0    # landed: navigated CG altitude at most this (covers the nav error) ...
    landed_speed_m_s: float = 0.3        # ... and |v| at most this ...
    landed_confirm_s: float = 0.5        # ... for this long (then engine off, latched)
    plan_grace_s: float = 1.0            # a plan that ended this long ago (not in terminal) is "lost"
    safe_descent_speed_m_s: float = 5.0  # safe mode: body vertical, descend at this speed
    safe_speed_gain_per_s: float = 0.5

    def validate(self):
        require(self.touchdown_altitude_m >= 0, "touchdown_altitude_m: must be >= 0")
        require(self.landed_speed_m_s > 0, "landed_speed_m_s: must be > 0")
        require(self.landed_confirm_s >= 0, "landed_confirm_s: must be >= 0")
        require(self.plan_grace_s >= 0, "plan_grace_s: must be >= 0")
        require(self.safe_descent_speed_m_s >= 0 and self.safe_speed_gain_per_s > 0,
                 "safe_descent_speed_m_s >= 0 and safe_speed_gain_per_s > 0 required")


@dataclass(frozen=True)
class TelemetryParams:
    capacity: int = 20000                # records preallocated (20000 at 10 Hz = 2000 s)

    def validate(self):
        require(1 <= self.capacity <= 200_000, f"capacity: must be in [1, 200000] records, got {self.capacity}")


@dataclass(frozen=True)
class FswParams:
    scheduler: SchedulerParams
    guidance: GuidanceParams
    acceptance: AcceptanceParams
    sensors: SensorParams
    modes: ModeParams
    telemetry: TelemetryParams

    def validate(self):
        s = self.scheduler
        g = self.guidance
        require(s.control_rate_hz == s.base_rate_hz,
                 "scheduler.control_rate_hz: the control task runs on every base tick (set both equal)")
        if g.latency == "worst_case":
            require(s.guidance_budget_s <= g.worst_case_latency_s,
                     f"scheduler.guidance_budget_s ({s.guidance_budget_s:g} s) must not exceed "
                     f"guidance.worst_case_latency_s ({g.worst_case_latency_s:g} s)")
        require(g.worst_case_latency_s < 1.0 / s.guidance_rate_hz,
                 "guidance.worst_case_latency_s: must be shorter than the guidance period")

    def deterministic(self) -> "FswParams":
        """A copy with ``guidance.budget_mode = "iterations"``: SCvx bounded by its iteration cap, plans released
        after the worst-case latency -- the same flight on any machine and under any load."""
        import dataclasses
        return dataclasses.replace(self, guidance=dataclasses.replace(self.guidance, budget_mode="iterations"))


def fsw_path(name: str = "fsw.toml") -> Path:
    return data_path(name, "flight_sw")


def load_fsw(path: str | Path | None = None) -> FswParams:
    path = Path(path) if path else fsw_path()
    return load_table(FswParams, path, "fsw")
