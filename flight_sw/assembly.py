"""The one place that assembles the flight software (F Prime's *topology*): parameters, guidance problem and
solver, controller gains, :class:`flight_sw.fsw.FlightSoftware`.

Every flight software of the project is built here -- the in-process loop (:func:`ground_sim.sil.run_sil`,
hence ``rlv sim`` and the Monte Carlo runner), the HIL flight-software node
(:mod:`flight_sw.hil.fsw_node`) and the HIL set-up (:mod:`ground_sim.hil.setup`) -- so that the same choices
give the same flight software everywhere (tests/unit/flight_sw/test_assembly.py).

* :class:`FswChoices` -- what a run may choose: guidance case, plant aero model (sets the aero-aware guidance
  default: Eq. 31 on with the ``tables`` model), scenario, rates and the guidance budget / latency overrides of
  ``flight_sw/data/fsw.toml``;
* :func:`fsw_params` -- ``fsw.toml`` with those overrides, validated;
* :func:`build_guidance` -- the guidance problem and SCvx solver of a case;
* :func:`build_flight_software` -- all of it, wired.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Callable

from flight_sw.fsw import FlightSoftware
from flight_sw.params import FswParams, load_fsw
from gnc import config
from gnc.control.params import load_control, load_gains

__all__ = ["FswChoices", "fsw_params", "build_guidance", "build_flight_software", "load_scenario_table"]


@dataclass(frozen=True)
class FswChoices:
    """The run-time choices of one flight software (``None``: the parameter file's value)."""
    case: str | None = None                   # guidance case (Table 1 name)
    plant_aero: str = "drag"                  # the plant's body aero model flown: "tables" turns Eq. 31 on
    aero_aware: bool | None = None            # guidance Eq. 31 (None: on with plant_aero = "tables")
    scenario: config.Scenario | None = None   # None: Table 2
    rate_hz: float | None = None              # base and control rate (None: fsw.toml's)
    guidance_budget_s: float | None = None    # wall s per solve (fsw.scheduler.guidance_budget_s)
    guidance_latency_s: float | None = None   # plan release delay (fsw.guidance.worst_case_latency_s)
    params: FswParams | None = None           # the base parameters (None: fsw.toml; e.g. .deterministic())

    @property
    def aero_aware_guidance(self) -> bool:
        """Eq. 31 on or off: the explicit choice, else on exactly when the plant flies the ``tables`` model."""
        return (self.plant_aero == "tables") if self.aero_aware is None else bool(self.aero_aware)


def fsw_params(choices: FswChoices | None = None) -> FswParams:
    """``flight_sw/data/fsw.toml`` (or ``choices.params``) with the choices' overrides applied and validated.

    Parameters
    ----------
    choices : the run's choices (default: none, the file as it is)

    Returns
    -------
    FswParams with ``guidance.case`` and ``guidance.aero_aware`` resolved
    """
    ch = choices or FswChoices()
    p = ch.params or load_fsw()
    sp, gp = p.scheduler, p.guidance
    if ch.rate_hz is not None:
        sp = dataclasses.replace(sp, base_rate_hz=ch.rate_hz, control_rate_hz=ch.rate_hz)
    if ch.guidance_budget_s is not None:
        sp = dataclasses.replace(sp, guidance_budget_s=ch.guidance_budget_s)
    if ch.guidance_latency_s is not None:
        gp = dataclasses.replace(gp, worst_case_latency_s=ch.guidance_latency_s)
    gp = dataclasses.replace(gp, case=ch.case or gp.case, aero_aware=ch.aero_aware_guidance)
    p = dataclasses.replace(p, scheduler=sp, guidance=gp)
    sp.validate()
    gp.validate()
    p.validate()
    return p


def build_guidance(case: str, nodes: int, aero_aware: bool, scenario=None, vehicle=None, env=None,
                   throttle_floor: bool = False, aoa_continuation: bool = False):
    """Guidance problem + SCvx solver of one case.

    Parameters
    ----------
    case : Table 1 case name
    nodes : K, the number of temporal nodes (Eq. 4)
    aero_aware : Eq. 31 drag coefficient per node from the C_D table
    scenario, vehicle, env : :mod:`gnc.config` records (default: the shipped files)
    throttle_floor : plans respect the engine's deep-throttle floor (:attr:`gnc.config.Guidance.throttle_floor`)
    aoa_continuation : a failed cold solve is rescued by the AoA continuation (:mod:`gnc.guidance.continuation`);
        off in flight (``fsw.guidance.aoa_continuation``)

    Returns
    -------
    (GuidanceProblem, SCvxGuidance)
    """
    from gnc.guidance.cases import get_case
    from gnc.guidance.problem import GuidanceProblem
    from gnc.guidance.scvx import SCvxGuidance
    settings = config.load_guidance()
    settings = dataclasses.replace(settings, throttle_floor=bool(throttle_floor), stc_continuation_ratio=(
        settings.stc_continuation_ratio if aoa_continuation else 0.0))
    problem = GuidanceProblem(vehicle or config.load_vehicle(), env or config.load_environment(),
                              scenario or config.load_scenario(), settings, get_case(case), int(nodes))
    solver = SCvxGuidance(problem)
    if aero_aware:
        from gnc.guidance.aero_aware import cax_from_drag_table
        solver.cax_function = cax_from_drag_table(problem)
    return problem, solver


def build_flight_software(choices: FswChoices | None = None, solver=None,
                          clock: Callable[[], float] = time.perf_counter,
                          wrap_solver: Callable | None = None) -> FlightSoftware:
    """The flight software of one flight.

    Parameters
    ----------
    choices : the run's choices (:class:`FswChoices`)
    solver : reuse this guidance solver (e.g. the next flight of a soak: the same problem) instead of a new one
    clock : the wall clock of the scheduler's budgets (s)
    wrap_solver : ``callable(solver) -> solver`` placed between the flight software and its solver (the SIL's
        fault injection); applied to a new and to a reused solver alike

    Returns
    -------
    FlightSoftware, not started (its first :meth:`~flight_sw.fsw.FlightSoftware.step` computes the initial plan)
    """
    ch = choices or FswChoices()
    params = fsw_params(ch)
    vehicle = config.load_vehicle()
    env = config.load_environment()
    g = params.guidance
    scenario = g.tuned_scenario(ch.scenario or config.load_scenario())

    def guidance_for(case: str, nodes: int = g.nodes):
        return build_guidance(case, nodes, g.aero_aware, scenario, vehicle, env, throttle_floor=g.throttle_floor,
                              aoa_continuation=g.aoa_continuation)[1]

    if solver is None:
        solver = guidance_for(g.case)
    if wrap_solver is not None:
        solver = wrap_solver(solver)
    control = load_control()
    return FlightSoftware(params, control, load_gains(control=control), vehicle, env, solver=solver, clock=clock,
                          guidance_factory=guidance_for)


def load_scenario_table(path=None) -> config.Scenario:
    """The ``[scenario]`` table of a scenario file (the :mod:`gnc.config` format of Table 2); ``None``: Table 2.
    A wrong or missing field is a :class:`gnc.config.ConfigError` naming the file and the field."""
    if path is None:
        return config.load_scenario()
    raw = config.read_toml(path)
    if "scenario" not in raw:
        raise config.ConfigError(f"{path}: missing top-level table [scenario]")
    try:
        return config.build(config.Scenario, raw["scenario"], "scenario")
    except config.ConfigError as exc:
        raise config.ConfigError(f"{path}: {exc}") from None
