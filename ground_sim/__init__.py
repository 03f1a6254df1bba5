"""Ground segment: the nonlinear 6-DoF truth plant, the closed-loop harness and the ``rlv`` command line.

``ground_sim`` may import ``gnc`` and ``flight_sw``; neither imports it.  Public names are imported on first
use (PEP 562)::

    from ground_sim import SilConfig, run_sil
    result = run_sil(SilConfig(case="LosslessTime2", t_max_s=200.0))
    result.summary["lateral_error_m"], result.fsw.telemetry.column("r_x_m")
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from gnc.lazy_exports import lazy_exports

_EXPORTS = {
    "SilConfig": "sil", "SilResult": "sil", "Fault": "sil", "run_sil": "sil", "load_sil_scenario": "sil",
    "initial_truth": "scenario", "first_sensor": "scenario", "plant_config": "scenario",
    "Plant": "plant", "PlantConfig": "plant", "InitialState": "plant", "load_plant_config": "plant",
    "TELEMETRY_COLUMNS": "ground_sim.plant.plant",
    "FlightRecord": "ground_sim.plots.flight", "record_from_sil": "ground_sim.plots.flight",
    "plot_flight": "ground_sim.plots.flight",
    "write_sim_report": "report",
    "design_gains": "gain_design", "loop_margins": "gain_design", "place_pid": "gain_design",
}
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # pragma: no cover
    from ground_sim.gain_design import design_gains, loop_margins, place_pid
    from ground_sim.plant import InitialState, Plant, PlantConfig, load_plant_config
    from ground_sim.plant.plant import TELEMETRY_COLUMNS
    from ground_sim.plots.flight import FlightRecord, plot_flight, record_from_sil
    from ground_sim.scenario import first_sensor, initial_truth, plant_config
    from ground_sim.report import write_sim_report
    from ground_sim.sil import Fault, SilConfig, SilResult, load_sil_scenario, run_sil

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
