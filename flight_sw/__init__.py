"""Flight software around the gnc algorithms: scheduler (one clock, rate groups, budgets, cycle slips),
guidance worker (asynchronous re-plans in simulated time), plan store (acceptance checks), mode manager,
telemetry, and :class:`flight_sw.fsw.FlightSoftware` tying them together.  Imports ``gnc`` only.

Public names are imported on first use (PEP 562)::

    from flight_sw import FswChoices, build_flight_software
    fsw = build_flight_software(FswChoices(case="LosslessTime2"))   # then: command = fsw.step(sensor_data)
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from gnc.lazy_exports import lazy_exports

_EXPORTS = {
    "FlightSoftware": "fsw",
    "FswChoices": "assembly", "build_flight_software": "assembly", "build_guidance": "assembly",
    "fsw_params": "assembly",
    "FswParams": "params", "load_fsw": "params",
    "Mode": "modes", "Transition": "modes", "ModeManager": "modes",
    "PlanStore": "plan_store", "PlanInfo": "plan_store", "check_plan": "plan_store",
    "Scheduler": "scheduler", "Task": "scheduler",
    "GuidanceWorker": "guidance_task",
    "Telemetry": "telemetry", "COLUMNS": "telemetry",
}
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # pragma: no cover
    from flight_sw.assembly import FswChoices, build_flight_software, build_guidance, fsw_params
    from flight_sw.fsw import FlightSoftware
    from flight_sw.guidance_task import GuidanceWorker
    from flight_sw.modes import Mode, ModeManager, Transition
    from flight_sw.params import FswParams, load_fsw
    from flight_sw.plan_store import PlanInfo, PlanStore, check_plan
    from flight_sw.scheduler import Scheduler, Task
    from flight_sw.telemetry import COLUMNS, Telemetry

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
