"""``rlv envelope``: a grid of initial conditions around Table 2, solved by the guidance or flown in closed loop.

* :mod:`.grid` -- the grid from TOML (``ground_sim/data/envelope_default.toml``) and the scenario of a point;
* :mod:`.runner` -- what one point runs on a worker (guidance solve, or SIL flight with ``--closed-loop``);
* :mod:`.campaign` -- the driver on the Monte Carlo executors, resumable (:func:`run_envelope`);
* :mod:`.report` -- summary (converged fraction per case) and the map plot.
"""
from ground_sim.envelope.campaign import DEFAULT_CASES, EnvelopeResult, EnvelopeSpec, run_envelope
from ground_sim.envelope.grid import DIMENSIONS, EnvelopeGrid, load_grid, point_scenario

__all__ = ["DEFAULT_CASES", "EnvelopeResult", "EnvelopeSpec", "run_envelope", "DIMENSIONS", "EnvelopeGrid",
           "load_grid", "point_scenario"]
