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
measured in the commit that added this module).

The angle-of-attack limit (Eq. 10 on the thrust direction: within alpha_max + gimbal of -v where the plan's Q
exceeds the flight software's Q_max) is a *soft* cone with an exact penalty (:attr:`LcvxPlanner.AOA_PENALTY`,
:mod:`gnc.guidance.lcvx_socp`): with the throttle floor the hard cone has no plan from Table 2 itself (the
lit engine cannot coast through the high-Q phase and the cone leaves it no way to steer there), the soft one
keeps the cone wherever it can and violates it least where it cannot (without it the thrust was 30-70 deg off
the flow at 30-100 kPa).  Every plan keeps :attr:`LcvxPlanner.RESERVE_FRACTION` of the propellant.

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
    aoa : bool
        The soft angle-of-attack cone (when the guidance has the STC of Eq. 10; module docstring).
    terminal : gnc.control.params.Terminal, optional
        The terminal phase the plans hand over to: below :attr:`GATE_ALTITUDES` times its altitude every node
        keeps the fall stoppable with its thrust share (the stopping gate of :mod:`gnc.guidance.lcvx_socp`).
    """

    CLIMB_MAX_M_S = 1.0     # a safe-landing plan climbing faster than this anywhere is refused
    #: propellant kept in reserve by every plan (fraction of the propellant on board when planned): a plan
    #: that lands with the tanks dry is flown into exhaustion by the first tracking error (the pad-out-of-reach
    #: flight of tests/integration/test_safe_landing.py ran dry 40 m up with a zero-reserve plan)
    RESERVE_FRACTION = 0.05
    #: the angle-of-attack cone (Eq. 10 on the thrust direction, lcvx_socp) soft with this exact-penalty
    #: weight: hard whenever the throttle floor admits it, the least violation where not (test_lcvx_aoa)
    AOA_PENALTY = 1.0
    FLY_DEFECTS = (5.0, 1.0, 5.0)   # m, m/s, kg: an unsettled plan within these is flown (flyable)

    #: the stopping gate (lcvx_socp) is imposed below this many terminal altitudes
    GATE_ALTITUDES = 3.0

    def __init__(self, problem, capacity: int, clock=time.perf_counter, floor: bool = True, aoa: bool = True,
                 terminal=None):
        self.problem = problem
        self.floor = floor
        self.aoa = bool(aoa and problem.settings.stc_enable)
        # the terminal phase's landability (its thrust share) at every node under the gate altitude
        self.stop_gate = ((float(terminal.thrust_fraction), self.GATE_ALTITUDES * float(terminal.altitude_m))
                          if terminal is not None and terminal.enabled else (0.0, 0.0))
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
            sol = solve_lcvx(self.lcvx_problem(x_now), objective)
            if not self.flyable(sol):
                self.failures[sol.status] += 1
                self.last_message = sol.message
                return False
            climb = float(np.max(sol.v_I[:, 0]))
            if objective == "landing-error" and climb > self.CLIMB_MAX_M_S:
                self.failures["climbs"] += 1      # safe mode never climbs (tests/unit/flight_sw/test_fallback.py)
                self.last_message = f"the landing plan climbs at {climb:.1f} m/s"
                return False
            pr = self.problem
            X, U, sigma, _ = lcvx_reference(pr, np.asarray(x_now, float), q0_fixed=True, solution=sol)
            if X is None:
                self.failures["no-6dof-layout"] += 1
                self.last_message = f"no 6-DoF layout of the {sol.status} plan ({sol.t.size} nodes)"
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

    @classmethod
    def flyable(cls, sol) -> bool:
        """A plan to fly: converged, or ``unsettled`` (its linearised terms still moving between iterates --
        with the soft AoA cone the least-violation plan is flat and its cone axis, -v, swings a few degrees)
        with re-integration defects through the exact point-mass dynamics within :attr:`FLY_DEFECTS` (the
        envelope's plan check, ground_sim/data/envelope_default.toml): the plan is physics either way, and it
        is re-planned at the guidance rate."""
        if sol.converged:
            return True
        d, (tr, tv, tm) = sol.defects, cls.FLY_DEFECTS
        return (sol.status == "unsettled" and bool(d) and d["position_m"] <= tr and d["velocity_m_s"] <= tv
                and d["mass_kg"] <= tm)

    def lcvx_problem(self, x_now):
        """The 3-DoF problem from the 6-DoF state ``x_now``: the flight's guidance problem with the engine's
        throttle floor (:attr:`floor`), the soft angle-of-attack cone (:attr:`AOA_PENALTY`, when the
        guidance has the STC of Eq. 10) and :attr:`RESERVE_FRACTION` of the propellant kept.

        Parameters
        ----------
        x_now : ndarray (14,)

        Returns
        -------
        gnc.guidance.lcvx.LcvxProblem
        """
        pr = self.problem
        prob = problem_from_guidance(pr, np.asarray(x_now, float), K=pr.K, aoa=self.aoa,
                                     aoa_penalty=self.AOA_PENALTY)
        if self.floor:
            prob = prob.with_(thrust_vac_min_n=pr.vehicle.engine.thrust_vac_min_n)
        prob = prob.with_(stop_thrust_fraction=self.stop_gate[0], stop_gate_altitude_m=self.stop_gate[1])
        m0, m_dry = prob.m0_kg, prob.m_dry_kg
        if np.isfinite(m0) and m0 > m_dry:
            prob = prob.with_(m_dry_kg=m_dry + self.RESERVE_FRACTION * (m0 - m_dry))
        return prob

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
    terminal : gnc.control.params.Terminal, optional
        The terminal phase the plans hand over to: their stopping gate (:class:`LcvxPlanner`).
    """

    OFF_PLAN_M = 300.0      # a kept 6-DoF plan is "no longer flown" beyond these position / velocity errors
    OFF_PLAN_M_S = 30.0

    def __init__(self, problem, capacity: int, clock=time.perf_counter, grace_s: float = 1.0, terminal=None):
        self.planner = LcvxPlanner(problem, capacity, clock, terminal=terminal)
        self.grace_s = float(grace_s)
        self.prefer = False           # fly the LCvx plan although a 6-DoF plan is stored (it is off it)
        self.flying = "none"          # "6dof" | "lcvx" | "none"
        self.due = ""                 # "" | "fuel" | "landing-error"
        self.handed_over = False      # safe mode: the terminal phase flies the rest
        self.handover_note = ""
        self.safe_requested = False   # safe mode's landing plan asked for at least once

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
        self.safe_requested = True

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
        recorded in :attr:`handover_note`; the terminal phase's own off-pad check stays armed).

        Without a plan yet the first tick asks for one (safe mode entered anywhere, also before the first
        control tick) and, above the terminal altitude, the request is repeated at the guidance rate instead of
        handing over: the terminal phase from altitude brakes early and runs dry hovering down (6 km up,
        1.9 km from the reachable point: propellant exhausted 40 m up; tests/integration/test_safe_landing.py).
        """
        lc = self.planner
        mine = lc.has_plan and lc.objective == "landing-error"
        above = s[S_R] > ctl.control.terminal.altitude_m
        if mine and t <= lc.table.t_end_s and above:
            ctl.fins = True
            return ctl.tick_plan(s, lc.table)
        if not mine and not self.safe_requested:
            self.request_safe()               # planned just after this tick
        if not mine and (self.due == "landing-error" or above):
            return ctl.tick_terminal(s)       # the landing plan is being made (or re-tried at the guidance rate)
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
