"""Set-up of the HIL plant exactly as the in-process loop (:func:`ground_sim.sil.run_sil`) builds it: the same
scenario file format, truth-plant configuration, initial state (engine-first when the attitude is free), first
sensor sample (the initial truth state) and actuators settled at the first command."""
from __future__ import annotations

import dataclasses

from flight_sw.assembly import FswChoices, fsw_params
from ground_sim.scenario import first_sensor, initial_truth, plant_config

__all__ = ["SimChoices", "plant_setup", "sil_config", "warm_up"]


@dataclasses.dataclass
class SimChoices:
    """The ``rlv sim`` choices shared by the plant node, the flight-software node and ``rlv hil run``."""
    case: str | None = None
    aero: str = "drag"
    wind: str = "none"
    seed: int = 1
    scenario_file: str | None = None
    t_max_s: float | None = None
    rate_hz: float | None = None
    guidance_budget_s: float | None = None     # overrides of fsw.toml (the same in HIL and in-process)
    guidance_latency_s: float | None = None


def sil_config(ch: SimChoices):
    """The :class:`ground_sim.sil.SilConfig` of these choices (scenario file: ``[scenario]`` + ``[sil]``)."""
    from ground_sim.sil import SilConfig, load_sil_scenario
    scenario, t_max = None, 200.0
    if ch.scenario_file:
        scenario, sec = load_sil_scenario(ch.scenario_file)
        t_max = sec.t_max_s
    if ch.t_max_s is not None:
        t_max = ch.t_max_s
    params = fsw_params(FswChoices(rate_hz=ch.rate_hz, guidance_budget_s=ch.guidance_budget_s,
                                   guidance_latency_s=ch.guidance_latency_s))
    case = ch.case or params.guidance.case
    cfg = SilConfig(case=case, aero=ch.aero, wind=ch.wind, seed=ch.seed, scenario=scenario, t_max_s=t_max,
                    control_rate_hz=ch.rate_hz, fsw=params)
    cfg.validate()
    return cfg


def plant_setup(ch: SimChoices):
    """``(initial_sensor, plant_factory, rate_hz)`` for :func:`ground_sim.hil.plant_node.run_plant_node`."""
    from gnc import config
    from ground_sim.plant.plant import Plant
    cfg = sil_config(ch)
    base_hz = cfg.fsw.scheduler.base_rate_hz
    vehicle = config.load_vehicle()
    plant_cfg = plant_config(cfg.aero, cfg.wind, cfg.seed, base_hz)
    initial = initial_truth(cfg.scenario)

    def factory(first_cmd):
        return Plant(initial, plant_cfg, vehicle, t_max_s=cfg.t_max_s, initial_actuators=first_cmd)

    warm_up(factory, 0.5 * vehicle.engine.thrust_max_n)
    return first_sensor(initial), factory, float(base_hz)


def warm_up(plant_factory, thrust_n: float, steps: int = 5) -> None:
    """Step a throw-away plant a few ticks so its numba kernels are compiled (or loaded from the cache) before
    the node reports ready: the real-time loop must not stall on a compile while the flight's clock runs (a
    first step of 5 s on a cold cache held mission time near 0 while the harness's wall-clock restart fired;
    tests/unit/ground_sim/hil/test_hil_setup.py)."""
    from gnc.interfaces import ActuatorCommand
    cmd = ActuatorCommand(0.0, thrust_n, 0.0, 0.0, (0.0, 0.0, 0.0, 0.0))
    plant = plant_factory(cmd)
    for _ in range(steps):
        if plant.done:
            break
        cmd = dataclasses.replace(cmd, t_s=plant.t_s)
        plant.step(cmd)
