"""Test doubles for the flight-software tests (NOT the real plant or the real guidance).

* :class:`FakeClock` -- a wall clock that only moves when told to (tasks advance it to look slow).
* :class:`FakeGuidance` -- stands in for ``SCvxGuidance``: returns the straight-line cold guess of
  :func:`gnc.guidance.reference.cold_guess` started at the requested state, marked converged; scripted
  failures (exception, non-converged, NaN, wrong start) and a simulated compute time (advances the clock).
"""
from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np

from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.reference import cold_guess
from gnc.interfaces import SensorData
from gnc.models.dynamics import I_Q


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


class FakeGuidance:
    """Scripted guidance double; ``script`` is consumed one entry per call (then ``default``)."""

    def __init__(self, clock: FakeClock, compute_s: float = 0.5, script=(), default="ok", tof_s=60.0):
        self.problem = GuidanceProblem.from_files("SCVxTime1")
        self.clock = clock
        self.compute_s = compute_s
        self.script = list(script)
        self.default = default
        self.tof_s = tof_s
        self.calls = []

    def solve(self, x0, q0_fixed=False, reference=None, budget_s=None):
        kind = self.script.pop(0) if self.script else self.default
        self.calls.append(SimpleNamespace(x0=np.array(x0), q0_fixed=q0_fixed, warm=reference is not None,
                                          budget_s=budget_s, kind=kind))
        self.clock.advance(self.compute_s if kind != "slow" else 10.0 * (budget_s or 1.0))
        if kind == "raise":
            raise RuntimeError("guidance double: scripted failure")
        pr = self.problem
        xf = pr.final_state()
        X, U, sigma = cold_guess(np.asarray(x0, float), xf, pr.K, self.tof_s, pr.env.g0_m_s2,
                                 pr.vehicle.mass.dry_mass_kg, q0_fixed, pr.vehicle.engine.thrust_max_n)
        X[0] = x0
        if not q0_fixed:
            X[0, I_Q:I_Q + 4] = X[1, I_Q:I_Q + 4]
        status = "converged"
        if kind == "not-converged":
            status = "max-iterations"
        elif kind == "nan":
            X[5, 2] = np.nan
        elif kind == "wrong-start":
            X[0, 1] += 500.0
        elif kind == "dry":
            X[-1, 0] = pr.vehicle.mass.dry_mass_kg - 1.0
        return SimpleNamespace(status=status, message=kind, t_s=np.linspace(0.0, sigma, pr.K), X=X, U=U,
                               sigma_s=sigma, Gamma=None, iterations=3)


def sensor(t=0.0, h=20000.0, v=(-600.0, 0.0, 300.0), m=12000.0, valid=True):
    """A sample of an engine-first vehicle (:func:`gnc.frames.engine_first_attitude`) at altitude ``h``."""
    from gnc.frames import engine_first_attitude
    q = engine_first_attitude(v)
    return SensorData(t, m, (h, 0.0, -5000.0), tuple(float(x) for x in v), tuple(q), (0.0, 0.0, 0.0), valid)


def fsw_params(**guidance):
    """The shipped parameters with ``guidance`` overrides; the engine-aware planner off unless asked for (the
    scripted double stands for one solve per request; flight_sw.engine_plan has its own tests)."""
    from flight_sw.params import load_fsw
    p = load_fsw()
    guidance.setdefault("engine_aware", False)
    return dataclasses.replace(p, guidance=dataclasses.replace(p.guidance, **guidance))
