"""On-board GNC algorithms: the SCvx guidance core, the on-board models, attitude control and allocation.

``gnc`` imports neither ``flight_sw`` nor ``ground_sim``.  Frame conventions: :mod:`gnc.frames`.  Public
surface: :mod:`gnc.guidance` (``GuidanceProblem``, ``SCvxGuidance``, ``solve_case``, ...), :mod:`gnc.control`,
:mod:`gnc.config` (the TOML loaders), :mod:`gnc.interfaces` (``SensorData``, ``ActuatorCommand``).
"""

from gnc.jit_cache import ensure_gnc_fresh as _ensure_gnc_fresh
from gnc.lazy_exports import lazy_exports as _lazy_exports

_ensure_gnc_fresh()

_EXPORTS = {"SensorData": "interfaces", "ActuatorCommand": "interfaces", "InterfaceError": "interfaces",
            "ConfigError": "config", "load_vehicle": "config", "load_environment": "config",
            "load_scenario": "config", "load_guidance": "config"}
__all__ = sorted([*_EXPORTS, "config", "control", "frames", "guidance", "interfaces", "models"])
__getattr__, __dir__ = _lazy_exports(__name__, {**_EXPORTS, **{m: m for m in ("config", "control", "frames",
                                                                             "guidance", "interfaces", "models")}},
                                     globals())
