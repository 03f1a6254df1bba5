"""On-board control (paper Figure 2): plan lookup (:mod:`.reference`), gain-scheduled PID and roll damper
(:mod:`.controller`), TVC / fin allocation (:mod:`.allocation`), terminal phase (:mod:`.terminal`), the
gain-design tool (:mod:`.design`) and their parameters (:mod:`.params`, ``gnc/control/data/*.toml``).

Public names are imported on first use (PEP 562)::

    from gnc.control import Controller, load_control, load_gains
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from gnc.lazy_exports import lazy_exports

_EXPORTS = {
    "Controller": "controller", "control_law": "controller", "plan_demand": "controller",
    "hold_demand": "controller", "gain_lookup": "controller",
    "allocate": "allocation", "fin_effectiveness": "allocation", "sat_names": "allocation",
    "PlanTable": "reference", "ref_sample": "reference",
    "terminal_demand": "terminal", "required_deceleration": "terminal",
    "design_gains": "design", "loop_margins": "design", "place_pid": "design",
    "Control": "params", "GainTable": "params", "load_control": "params", "load_gains": "params",
}
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # pragma: no cover
    from gnc.control.allocation import allocate, fin_effectiveness, sat_names
    from gnc.control.controller import Controller, control_law, gain_lookup, hold_demand, plan_demand
    from gnc.control.design import design_gains, loop_margins, place_pid
    from gnc.control.params import Control, GainTable, load_control, load_gains
    from gnc.control.reference import PlanTable, ref_sample
    from gnc.control.terminal import required_deceleration, terminal_demand

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
