"""The plan that always exists: 3-DoF lossless-convexification plans (:mod:`gnc.guidance.lcvx`) for the flight
software, as on-board lookup tables the controller flies like a 6-DoF plan (attitude from the thrust direction).

* **fallback** (``objective = "fuel"``): flown while no 6-DoF plan is (the first plan and its backup case
  rejected, or the stored plan run out), re-planned at the guidance rate from the current state;
* **safe landing** (``objective = "landing-error"``, Blackmore et al. 2010): the landing point nearest to the
  pad -- the pad itself when it is reachable -- then minimum fuel to it; its landing point is where the
  terminal phase lands (:attr:`LcvxPlanner.site_yz_m`).

Both plans respect the lit engine's deep-throttle floor (``thrust_vac_min_n``, net of back pressure): a plan
that never asks for less than the floor is flown with one burn, no relight -- the minimum-fuel plan without it
coasts (T = 0) through the high-dynamic-pressure phase, and the tracking corrections of the coast relit the
engine there (Table 2 with every 6-DoF plan refused: 370 m, 6.4 m/s without the floor, 68 m, 2.2 m/s with it;
measured in the commit that added this module).  The 3-DoF plan has no angle-of-attack limit: its thrust is
30-70 deg off the flow at 30-100 kPa from Table 2 (a 6-DoF plan keeps 5 deg above 3 kPa), so it is a fallback,
not a substitute (turning its thrust into the AoA cone at those nodes instead overshot the pad by 2 km).

A solve that fails keeps the previous table (its reason is counted); the solve runs off the control tick (the
guidance task, or just after the tick that entered safe mode), and its plan starts at the time tag of the state
it was planned from.
"""
from __future__ import annotations

import time
from collections import Counter

import numpy as np

from gnc.control.layout import RF_R, RF_V, S_R, S_T, S_V, S_X, S_X_END
from gnc.control.reference import PlanTable
from gnc.guidance.lcvx import lcvx_reference, problem_from_guidance, solve_lcvx

__all__ = ["LcvxPlanner", "FallbackPlans"]


class LcvxPlanner:
    """3-DoF plans of one guidance problem into a preallocated :class:`PlanTable` (module docstring).

    Parameters
    ----------
    problem : gnc.guidance.problem.GuidanceProblem
        Vehicle, environment, boundary conditions and K of the flight's guidance.
    capacity : int
        Node capacity of the table (>= K).
    clock : callable
        Wall clock (s) for the solve-time statistics.
    floor : bool
        Plans respect the engine's deep-throttle floor (module docstring).
    """

    CLIMB_MAX_M_S = 1.0     # a safe-landing plan climbing faster than this anywhere is refused

    def __init__(self, problem, capacity: int, clock=time.perf_counter, floor: bool = True):
        self.problem = problem
        self.floor = floor
        self.table = PlanTable(max(capacity, problem.K))
        self.clock = clock
        self.requests = 0
        self.accepted = 0
        self.failures: Counter = Counter()
        self.objective = ""
        self.reachable: bool | None = None
        self.site_yz_m = np.zeros(2)
        self.last_message = ""
        self.max_solve_s = 0.0

    @property
    def has_plan(self) -> bool:
        return not self.table.empty

    def plan(self, t_s: float, x_now: np.ndarray, objective: str) -> bool:
        """Plan from the 6-DoF state ``x_now`` (``[m, r, v, q, omega]``, time tag ``t_s``); True if a new plan
        is in the table.

        Parameters
        ----------
        t_s : float
            Mission time of the state (the plan's start).
        x_now : ndarray (14,)
            The state planned from.
        objective : {"fuel", "landing-error"}

        Returns
        -------
        bool
        """
        self.requests += 1
        w0 = self.clock()
        try:
            pr = self.problem
            prob = problem_from_guidance(pr, np.asarray(x_now, float), K=pr.K)
            if self.floor:
                prob = prob.with_(thrust_vac_min_n=pr.vehicle.engine.thrust_vac_min_n)
            sol = solve_lcvx(prob, objective)
            if not sol.converged:
                self.failures[sol.status] += 1
                self.last_message = sol.message
                return False
            climb = float(np.max(sol.v_I[:, 0]))
            if objective == "landing-error" and climb > self.CLIMB_MAX_M_S:
                self.failures["climbs"] += 1      # safe mode never climbs (tests/unit/flight_sw/test_fallback.py)
                self.last_message = f"the landing plan climbs at {climb:.1f} m/s"
                return False
            X, U, sigma, _ = lcvx_reference(pr, np.asarray(x_now, float), q0_fixed=True, solution=sol)
            if X is None:
                self.failures["no-6dof-layout"] += 1
                return False
            self.table.load(t_s, np.linspace(0.0, sigma, pr.K), X, U)
        except Exception as exc:               # noqa: BLE001 -- no exception escapes the flight software
            self.failures[f"error: {type(exc).__name__}"] += 1
            self.last_message = str(exc)
            return False
        finally:
            self.max_solve_s = max(self.max_solve_s, self.clock() - w0)
        self.accepted += 1
        self.objective = objective
        self.reachable = sol.reachable
        self.site_yz_m[:] = sol.landing_point_m[1:]
        self.last_message = sol.message
        return True

    def summary(self) -> dict:
        return {"requests": self.requests, "accepted": self.accepted, "failures": dict(self.failures),
                "objective": self.objective, "reachable": self.reachable,
                "site_yz_m": [float(v) for v in self.site_yz_m], "message": self.last_message,
                "max_solve_s": self.max_solve_s}


class FallbackPlans:
    """Which plan the powered descent flies, and safe mode's landing.

    * :meth:`in_force` -- the 6-DoF plan of the store while it lasts, unless a rejection left it no longer
      flown (:meth:`off_plan`) and an LCvx plan was made from the state of that request; else the LCvx
      fallback plan; else none (the mode manager's "plan lost").
    * :meth:`note_rejected` / :meth:`note_activated` -- the guidance's verdicts; a rejection makes an LCvx
      request due (run by :meth:`run_due` off the control task), an activated 6-DoF plan takes over again.
    * :meth:`request_safe` / :meth:`safe_tick` -- safe mode: the minimum-landing-error plan down to the
      terminal phase's altitude, then the terminal phase to its landing point.

    Parameters
    ----------
    problem : gnc.guidance.problem.GuidanceProblem
    capacity : int
        Plan-table capacity.
    clock : callable
        Wall clock (solve-time statistics).
    grace_s : float
        How long after its last node a plan still counts as in force (``modes.plan_grace_s``).
    """

    OFF_PLAN_M = 300.0      # a kept 6-DoF plan is "no longer flown" beyond these position / velocity errors
    OFF_PLAN_M_S = 30.0

    def __init__(self, problem, capacity: int, clock=time.perf_counter, grace_s: float = 1.0):
        self.planner = LcvxPlanner(problem, capacity, clock)
        self.grace_s = float(grace_s)
        self.prefer = False           # fly the LCvx plan although a 6-DoF plan is stored (it is off it)
        self.flying = "none"          # "6dof" | "lcvx" | "none"
        self.due = ""                 # "" | "fuel" | "landing-error"
        self.handed_over = False      # safe mode: the terminal phase flies the rest
        self.handover_note = ""

    def in_force(self, t: float, store):
        """The table flown at ``t`` (or None), and :attr:`flying` set to say which."""
        lc = self.planner
        lc_ok = lc.has_plan and lc.objective == "fuel" and t <= lc.table.t_end_s + self.grace_s
        if store.has_plan and t <= store.active.t_end_s + self.grace_s and not (self.prefer and lc_ok):
            self.flying = "6dof"
            return store.active
        self.flying = "lcvx" if lc_ok else "none"
        return lc.table if lc_ok else None

    def note_rejected(self) -> None:
        if self.due != "landing-error":
            self.due = "fuel"

    def note_activated(self) -> None:
        self.prefer = False

    def request_safe(self) -> None:
        self.due = "landing-error"

    @classmethod
    def off_plan(cls, ref: np.ndarray, s: np.ndarray) -> bool:
        """The state ``s`` (SensorData layout) is off the sampled reference ``ref`` (``RF_*`` layout) by more
        than :attr:`OFF_PLAN_M` or :attr:`OFF_PLAN_M_S`: a 6-DoF plan kept after rejections, from an old
        state, that the tracking no longer holds."""
        dr = float(np.linalg.norm(s[S_R:S_R + 3] - ref[RF_R:RF_R + 3]))
        dv = float(np.linalg.norm(s[S_V:S_V + 3] - ref[RF_V:RF_V + 3]))
        return dr > cls.OFF_PLAN_M or dv > cls.OFF_PLAN_M_S

    def run_due(self, s: np.ndarray, ref: np.ndarray) -> dict | None:
        """Run the due LCvx request from the last good sample ``s``; returns an event record or None.  A
        fallback request is skipped while a 6-DoF plan is in force and flown (the previous plan kept)."""
        due, self.due = self.due, ""
        if not due:
            return None
        t, x = float(s[S_T]), s[S_X:S_X_END]
        if due == "fuel":
            if self.flying == "6dof" and not self.off_plan(ref, s):
                return None
            ok = self.planner.plan(t, x, "fuel")
            self.prefer = self.prefer or ok
            return {"t_s": t, "event": "fallback-lcvx" if ok else "fallback-lcvx-failed",
                    "message": self.planner.last_message}
        ok = self.planner.plan(t, x, "landing-error")
        return {"t_s": t, "event": "safe-landing-plan" if ok else "safe-landing-plan-failed",
                "message": self.planner.last_message, "reachable": self.planner.reachable,
                "site_yz_m": [float(v) for v in self.planner.site_yz_m]}

    def safe_tick(self, t: float, s: np.ndarray, ctl):
        """Safe mode's control tick: the landing plan while above the terminal altitude, then -- once -- the
        hand-over to the terminal phase at the plan's landing point (the pad, or the nearest reachable point,
        recorded in :attr:`handover_note`; the terminal phase's own off-pad check stays armed); without a plan,
        the terminal phase from here."""
        lc = self.planner
        mine = lc.has_plan and lc.objective == "landing-error"
        if mine and t <= lc.table.t_end_s and s[S_R] > ctl.control.terminal.altitude_m:
            ctl.fins = True
            return ctl.tick_plan(s, lc.table)
        if not mine and self.due == "landing-error":
            return ctl.tick_terminal(s)       # the landing plan is being made (just after this tick)
        if not self.handed_over:
            self.handed_over = True
            if mine:
                ctl.site_yz_m[:] = lc.site_yz_m
                self.handover_note = (f"terminal phase to the LCvx landing point {np.hypot(*lc.site_yz_m):.0f} m "
                                      f"from the pad ({'the pad' if lc.reachable else 'pad out of reach'})")
            else:
                self.handover_note = f"terminal phase to the pad (no LCvx landing plan: {lc.last_message})"
        return ctl.tick_terminal(s)

    def summary(self) -> dict:
        return {**self.planner.summary(), "flying": self.flying, "safe_handover": self.handover_note}
