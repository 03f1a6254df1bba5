"""On-board control (paper Figure 2): plan lookup (:mod:`.reference`), gain-scheduled PID and roll damper
(:mod:`.controller`, its stages in :mod:`.demand` and :mod:`.law_stages`, its packed layouts in :mod:`.layout`),
TVC / fin allocation (:mod:`.allocation`), terminal phase (:mod:`.terminal`) and their parameters
(:mod:`.params`, ``gnc/control/data/*.toml``; the offline gain-design tool is :mod:`ground_sim.gain_design`).

Public names are imported on first use (PEP 562)::

    from gnc.control import Controller, load_control, load_gains
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from gnc.lazy_exports import lazy_exports

_EXPORTS = {
    "Controller": "controller", "control_law": "controller", "plan_demand": "demand",
    "hold_demand": "demand", "vector_demand": "demand", "gain_lookup": "law_stages",
    "allocate": "allocation", "fin_effectiveness": "allocation", "sat_names": "allocation",
    "PlanTable": "reference", "ref_sample": "reference",
    "terminal_demand": "terminal", "required_deceleration": "terminal",
    "Control": "params", "GainTable": "params", "load_control": "params", "load_gains": "params",
}
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # pragma: no cover
    from gnc.control.allocation import allocate, fin_effectiveness, sat_names
    from gnc.control.controller import Controller, control_law
    from gnc.control.demand import hold_demand, plan_demand, vector_demand
    from gnc.control.law_stages import gain_lookup
    from gnc.control.params import Control, GainTable, load_control, load_gains
    from gnc.control.reference import PlanTable, ref_sample
    from gnc.control.terminal import required_deceleration, terminal_demand

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
