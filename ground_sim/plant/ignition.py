"""The engine's switching logic: ignitions, minimum burn and coast times, ignition failures, their events.

The truth engine (``[plant.engine]`` of ``ground_sim/data/plant.toml``) is either *lit* or *off*.  Every
command's vacuum-thrust demand (already clipped to the throttle range: 0 = off) is judged against that state
at the command's plant time ``t``:

* **off -> on (ignition)**: honoured when an ignition is left (``ignitions_used < ignitions_max``) and the
  engine has been off for at least ``min_coast_s``.  The attempt uses one ignition whatever its outcome; it
  fails with probability ``ignition_failure_probability`` (attempt ``k`` fails when the ``k``-th uniform draw
  of ``default_rng(SeedSequence([seed, 0x1A17]))`` is below it -- deterministic per seed), and a failed
  attempt leaves the engine off and restarts the minimum coast; a start is edge-triggered, so the next
  attempt needs an off command first (a held on demand after a failed start is refused, not retried).  A
  successful one lights the engine with its
  start transient (:data:`ground_sim.plant.layout.ENG_STARTING`, :mod:`ground_sim.plant.actuators`).
* **on -> off (shutdown)**: honoured once the engine has burnt for at least ``min_burn_s`` since its
  ignition (shut-down transient in the actuator kernel).
* **refused demands** (the defined response to a command the engine cannot honour, never an error): a relight
  with no ignition left or before the minimum coast leaves the engine off; a shutdown before the minimum burn
  keeps it lit at the demand's floor (``thrust_vac_min_n``).  Each refused *episode* (a run of consecutive
  commands refused for the same reason) is counted once under its reason and recorded as an event.

The flight's lit start (the first command lit, :meth:`EngineSwitch.start`) counts as the first ignition: the
re-entry burn was lit before the simulation starts (and never fails).  Tests:
``tests/unit/ground_sim/test_engine.py``.
"""
from __future__ import annotations

import math
from collections import Counter

import numpy as np

from ground_sim.plant.config import Engine

__all__ = ["EngineSwitch", "REFUSALS"]

#: reasons of refused demands (keys of :attr:`EngineSwitch.refused`)
REFUSALS = ("relight-no-ignition-left", "relight-before-min-coast", "shutdown-before-min-burn",
            "relight-after-failed-start")


class EngineSwitch:
    """Lit/off state of the truth engine and its ignition budget (module docstring).

    Parameters
    ----------
    engine : ground_sim.plant.config.Engine
        Switching limits, transients and the failure probability.
    thrust_vac_min_n : float
        The throttle floor (vacuum, N): a refused shutdown keeps the engine lit at it.
    """

    def __init__(self, engine: Engine, thrust_vac_min_n: float):
        self.cfg = engine
        self.floor_n = float(thrust_vac_min_n)
        self._rng = np.random.default_rng(np.random.SeedSequence([engine.seed, 0x1A17]))
        self.lit = False
        self.ignitions = 0            # attempts, the lit start included
        self.failed = 0
        self.shutdowns = 0
        self.t_switch_s = -math.inf   # time of the last ignition / shutdown / failed attempt
        self.refused: Counter = Counter()
        self.events: list[dict] = []
        self._refusing = ""
        self._failed_start = False    # the last attempt failed and no off command came since

    def start(self, lit: bool) -> None:
        """The state at ``t = 0``: ``lit`` counts as the first ignition (no transient, never fails)."""
        self.lit = bool(lit)
        self.ignitions = 1 if lit else 0
        self.t_switch_s = 0.0 if lit else -math.inf
        if lit:
            self.events.append({"t_s": 0.0, "event": "ignition", "ignition": 1, "note": "lit at the start"})

    @property
    def ignitions_left(self) -> int:
        return self.cfg.ignitions_max - self.ignitions

    def command(self, t_s: float, demand_n: float) -> tuple[float, bool]:
        """Judge one (clipped) vacuum-thrust demand at plant time ``t_s``.

        Parameters
        ----------
        t_s : float
            Plant time of the command (s).
        demand_n : float
            Clipped vacuum-thrust demand (N): 0 = off, else within the throttle range.

        Returns
        -------
        (thrust_n, ignited) : tuple of float and bool
            The demand the engine flies (0 while off, the floor for a refused shutdown) and whether this
            command lit the engine (the caller starts the start transient).
        """
        want_on = demand_n > 0.0
        refusal = ""
        ignited = False
        if not want_on:
            self._failed_start = False
        if want_on and not self.lit:
            if self._failed_start:
                refusal = REFUSALS[3]
            elif self.ignitions >= self.cfg.ignitions_max:
                refusal = REFUSALS[0]
            elif t_s - self.t_switch_s < self.cfg.min_coast_s - 1e-9:
                refusal = REFUSALS[1]
            else:
                ignited = self._ignite(t_s)
        elif not want_on and self.lit:
            if t_s - self.t_switch_s < self.cfg.min_burn_s - 1e-9:
                refusal = REFUSALS[2]
            else:
                self.lit = False
                self.shutdowns += 1
                self.events.append({"t_s": float(t_s), "event": "shutdown", "burn_s": float(t_s - self.t_switch_s)})
                self.t_switch_s = t_s
        self._note_refusal(t_s, refusal)
        if not self.lit:
            return 0.0, False
        return (demand_n if want_on else self.floor_n), ignited

    def pending_until(self) -> float:
        """Plant time from which the currently refused demand (if any) could be honoured (``inf``: none)."""
        if self._refusing == REFUSALS[1]:
            return self.t_switch_s + self.cfg.min_coast_s
        if self._refusing == REFUSALS[2]:
            return self.t_switch_s + self.cfg.min_burn_s
        return math.inf

    def _ignite(self, t_s: float) -> bool:
        self.ignitions += 1
        self.t_switch_s = t_s
        fail = bool(self._rng.random() < self.cfg.ignition_failure_probability)
        if fail:
            self.failed += 1
            self._failed_start = True
            self.events.append({"t_s": float(t_s), "event": "ignition-failed", "ignition": self.ignitions})
            return False
        self.lit = True
        self.events.append({"t_s": float(t_s), "event": "ignition", "ignition": self.ignitions})
        return True

    def _note_refusal(self, t_s: float, refusal: str) -> None:
        if refusal and refusal != self._refusing:
            self.refused[refusal] += 1
            self.events.append({"t_s": float(t_s), "event": "refused", "reason": refusal,
                                "ignitions_left": self.ignitions_left})
        self._refusing = refusal

    def summary(self) -> dict:
        """Counts and events of the run (JSON-able)."""
        return {"ignitions": self.ignitions, "ignitions_failed": self.failed, "shutdowns": self.shutdowns,
                "ignitions_max": self.cfg.ignitions_max, "lit": self.lit,
                "refused": {r: int(self.refused.get(r, 0)) for r in REFUSALS}, "events": list(self.events)}
