"""Configuration of the HIL flight-software node (:mod:`flight_sw.hil.fsw_node`): :class:`FswNodeConfig`, its
validation, and the :class:`flight_sw.assembly.FswChoices` it builds the flight software from."""
from __future__ import annotations

import math
from dataclasses import dataclass

from flight_sw.assembly import FswChoices, load_scenario_table
from flight_sw.hil.runtime import DEFAULT_PORTS, LOOPBACK

__all__ = ["FswNodeConfig", "node_choices", "case_names"]


def case_names() -> list[str]:
    from gnc.guidance.cases import CASES
    return list(CASES)


@dataclass
class FswNodeConfig:
    case: str | None = None            # guidance case (None: fsw.toml's)
    aero: str = "drag"                 # plant model flown (sets the aero-aware guidance default, as in SIL)
    aero_aware: bool | None = None
    scenario_file: str | None = None   # [scenario] table (gnc.config.Scenario); None: Table 2
    rate_hz: float | None = None       # control rate (None: fsw.toml's base rate)
    speed: float = 1.0                 # wall pacing of the plant (scales the own-clock timeouts and latencies)
    bind: tuple = (LOOPBACK, DEFAULT_PORTS["fsw"])
    plant: tuple = (LOOPBACK, DEFAULT_PORTS["plant"])     # where ACTUATOR packets go (plant or proxy)
    ground: tuple | None = None        # telemetry / acks destination and command source
    guidance_budget_s: float | None = None    # override fsw.scheduler.guidance_budget_s (wall s per solve)
    guidance_latency_s: float | None = None   # override fsw.guidance.worst_case_latency_s (plan release delay)
    guidance: str = "process"          # "process" | "thread"
    guidance_nice: int = 0             # process worker: scheduling niceness added (0 = same as control)
    grace: float = 1.0                 # a sample is overdue (1 + grace) periods after its expected time
    wait_arm: bool = False
    sync_guidance: bool = False        # verification mode: a tick at a plan's release time waits for its result
    timeout_s: float = 900.0
    idle_timeout_s: float = 2.0
    wait_first_s: float = 120.0        # wall s to wait for the first sample
    multi_flight: bool = False         # a SENSOR(t = 0) after a flight starts the next one (a soak)
    rt_priority: int = 0               # > 0: the node's control loop under SCHED_FIFO (not the guidance worker)
    mission_max_s: float = 1800.0      # a sample tagged later than this (mission s) is rejected
    max_catch_up_ticks: int = 200      # stale ticks run at most for one gap (2 s at 100 Hz); the horizon slack

    def validate(self):
        if self.guidance not in ("process", "thread"):
            raise ValueError(f"fsw node: guidance must be 'process' or 'thread', got {self.guidance!r}")
        for name in ("speed", "timeout_s", "idle_timeout_s", "wait_first_s", "mission_max_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"fsw node: {name} must be a positive number, got {v!r}")
        if not 0 <= self.rt_priority <= 99:
            raise ValueError(f"fsw node: rt_priority must be in [0, 99], got {self.rt_priority!r}")
        if not 0 <= self.guidance_nice <= 19:
            raise ValueError(f"fsw node: guidance_nice must be in [0, 19], got {self.guidance_nice!r}")
        if not (self.grace >= 0 and math.isfinite(self.grace)):
            raise ValueError(f"fsw node: grace must be >= 0, got {self.grace!r}")
        if self.rate_hz is not None and not self.rate_hz > 0:
            raise ValueError(f"fsw node: rate_hz must be > 0, got {self.rate_hz!r}")
        if not 1 <= self.max_catch_up_ticks <= 100_000:
            raise ValueError(f"fsw node: max_catch_up_ticks must be in [1, 100000], got {self.max_catch_up_ticks!r}")
        if self.case is not None and self.case not in case_names():
            raise ValueError(f"fsw node: unknown guidance case {self.case!r} (expected one of "
                             f"{', '.join(case_names())})")


def node_choices(cfg: FswNodeConfig) -> FswChoices:
    """The :class:`flight_sw.assembly.FswChoices` of a node configuration (the same flight software as SIL's)."""
    return FswChoices(case=cfg.case, plant_aero=cfg.aero, aero_aware=cfg.aero_aware,
                      scenario=load_scenario_table(cfg.scenario_file), rate_hz=cfg.rate_hz,
                      guidance_budget_s=cfg.guidance_budget_s, guidance_latency_s=cfg.guidance_latency_s)
