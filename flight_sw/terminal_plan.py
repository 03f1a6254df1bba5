"""The terminal phase's own plan: a short 3-DoF lossless-convexification re-plan to touchdown from the hand-over
state (issue 13), flown like a 6-DoF plan (attitude from the thrust direction) and re-planned every
:attr:`TerminalPlans.REPLAN_S`, down to :attr:`TerminalPlans.SWITCH_ALTITUDE_M`; from there -- or whenever no
plan is in force -- the closed-form terminal law (:mod:`gnc.control.terminal`) with its burn lit lands it.

Why a plan and not the closed-form law alone: the 6-DoF plan hands over states the law cannot land from. Its
minimum-time trajectories end with a hard lateral manoeuvre near the ground -- on the default envelope grid,
92 m off sliding 48 m/s towards the pad at 525 m (point 3), 538 m off at 520 m still to be flown sideways at
100 m (point 8) -- while the law's tilt cone and lateral authority assume a vertical final approach, and its
constant-deceleration burn flies 2-7 % more propellant than the plan.  The convex plan from the hand-over state
is the minimum-propellant landing within the terminal phase's own limits (thrust share
``terminal.thrust_fraction`` of T_max, the lit engine's floor, its propellant reserve), so what it flies is both
reachable and close to the plan's propellant; the minimum-landing-error objective (Blackmore et al. 2010) makes
it the nearest reachable point when physics puts the pad out of reach -- proven by the solve, reason recorded.

A failed solve keeps the previous plan (or none: the law flies); the solve runs off the control tick.
"""
from __future__ import annotations

import math
import time

import numpy as np

from flight_sw.fallback import LcvxPlanner
from gnc.control.layout import S_R, S_T, S_X, S_X_END

__all__ = ["TerminalLcvx", "TerminalPlans"]


class TerminalLcvx(LcvxPlanner):
    """:class:`LcvxPlanner` for the terminal phase: thrust up to ``terminal.thrust_fraction`` of T_max (the rest
    is the tracking margin the law also keeps), at least :attr:`FLOOR_SHARE` of it, thrust within
    :attr:`TILT_MAX_DEG` of the vertical, to a gate :attr:`GATE_ALTITUDE_M` above the landing point, no
    angle-of-attack cone (low dynamic pressure), flight times from :attr:`TF_MIN_S` to :attr:`TF_MAX_S`."""

    TILT_MAX_DEG = 30.0       # 45 deg: envelope point 17 lost control in closed loop (30: 24 m, 1.87 m/s)
    TF_MIN_S = 1.0
    TF_MAX_S = 60.0
    FLOOR_SHARE = 0.2         # no coast in the terminal plan: a tilted body at the engine's floor has no
                              # attitude authority left (point 8 of the grid lost control at 45 deg, 65 kN)
    NODES = 15                # 0.11 s of CPU per plan from 500 m (30 nodes: 0.26 s), the same propellant to 1 kg
    GATE_ALTITUDE_M = 6.0    # the plan ends this high above its landing point, descending at GATE_SPEED_M_S:
    GATE_SPEED_M_S = 3.0      # the law's lit burn and final descent fly the rest (soft, upright)

    def __init__(self, problem, capacity: int, terminal, clock=time.perf_counter):
        from gnc.guidance.problem import GuidanceProblem
        short = GuidanceProblem(problem.vehicle, problem.env, problem.scenario, problem.settings, problem.case,
                                self.NODES)
        super().__init__(short, capacity, clock, floor=True, aoa=False, terminal=None)
        self.thrust_fraction = float(terminal.thrust_fraction)

    def lcvx_problem(self, x_now):
        """The terminal 3-DoF problem from the 6-DoF state ``x_now`` (class docstring).

        Parameters
        ----------
        x_now : ndarray (14,)

        Returns
        -------
        gnc.guidance.lcvx.LcvxProblem
        """
        prob = super().lcvx_problem(x_now)
        h, vx = float(x_now[1]), float(x_now[4])
        guess = min(max(2.0 * h / max(-vx, 1.0), 2.0 * self.TF_MIN_S), self.TF_MAX_S - 1.0)
        floor = max(prob.thrust_vac_min_n, self.FLOOR_SHARE * prob.thrust_max_n)
        return prob.with_(thrust_vac_min_n=floor, rf_m=(self.GATE_ALTITUDE_M, 0.0, 0.0), vf_m_s=(-self.GATE_SPEED_M_S, 0.0, 0.0),
                          thrust_max_n=self.thrust_fraction * prob.thrust_max_n,
                          tilt_max_rad=math.radians(self.TILT_MAX_DEG), tf_min_s=self.TF_MIN_S,
                          tf_max_s=self.TF_MAX_S, tf_guess_s=guess)


class TerminalPlans:
    """The terminal phase: its LCvx plan while one is in force above :attr:`SWITCH_ALTITUDE_M`, else the law.

    Parameters
    ----------
    problem : gnc.guidance.problem.GuidanceProblem
    capacity : int
        Plan-table capacity.
    terminal : gnc.control.params.Terminal
    clock : callable
    """

    #: a hand-over this close above ``altitude_min_m`` is the forced one; a hand-over from higher up was
    #: landable when made and stays with the law (the Fig. 9 tables-aero flight handed over at 900 m and lost
    #: control on the plan one tick later: 60 deg/s; with the law, as before, it lands soft)
    FORCED_MARGIN_M = 10.0
    REPLAN_S = 1.0            # re-planned at this period from the current state (feedback on the plan)
    SWITCH_ALTITUDE_M = TerminalLcvx.GATE_ALTITUDE_M   # the law, also if the plan is late at its gate

    def __init__(self, problem, capacity: int, terminal, clock=time.perf_counter):
        self.planner = TerminalLcvx(problem, capacity, terminal, clock)
        self.SHARES = (float(terminal.thrust_fraction), 0.9, 1.0)
        self.enabled = bool(terminal.enabled)
        self.next_s = -math.inf
        self.due = False
        self.flown = False
        self.handed_to_law = False
        self.out_of_reach = ""
        self.use_plan: bool | None = None    # the plan only from a hand-over state the law cannot land from

    def tick(self, t: float, s: np.ndarray, ctl) -> np.ndarray:
        """One terminal-phase control tick on the sample ``s``: the plan (asking for the next re-plan when due)
        or the law."""
        lc = self.planner
        if self.use_plan is None:             # decided once, at the hand-over: only a forced one (the plan
            forced = s[S_R] <= ctl.control.terminal.altitude_min_m + self.FORCED_MARGIN_M   # reached the floor)
            self.use_plan = bool(self.enabled and forced and not ctl.terminal_landable(s))
        if not self.use_plan:
            return ctl.tick_terminal(s)
        if not self.handed_to_law and t >= self.next_s:
            self.due, self.next_s = True, t + self.REPLAN_S
        if lc.has_plan and t <= lc.table.t_end_s and s[S_R] > self.SWITCH_ALTITUDE_M and not ctl.off_pad \
                and lc.reachable:
            if not self.flown:
                ctl.seed_prefilter(s)
                self.flown = True
            ctl.site_yz_m[:] = lc.site_yz_m
            ctl.fins = True
            return ctl.tick_plan(s, lc.table)
        if self.flown and not self.handed_to_law:
            self.handed_to_law = True         # the law takes over with its burn lit (no coast this low)
            self.due = False
            ctl.terminal_ignited = True
        return ctl.tick_terminal(s)

    def run_due(self, s: np.ndarray) -> dict | None:
        """The due re-plan from the last good sample ``s``; an event record or None."""
        if not self.due:
            return None
        self.due = False
        lc = self.planner
        for share in self.SHARES:             # the margin first; a state behind the plan may need all of T_max
            lc.thrust_fraction = share
            ok = lc.plan(float(s[S_T]), s[S_X:S_X_END], "landing-error")
            if ok:
                break
        if ok and lc.reachable is False and not self.out_of_reach:
            self.out_of_reach = (f"pad out of reach (terminal LCvx plan): nearest reachable point "
                                 f"{np.hypot(*lc.site_yz_m):.0f} m from the pad")
        if ok and self.flown:
            return None
        return {"t_s": float(s[S_T]), "event": "terminal-plan" if ok else "terminal-plan-failed",
                "message": lc.last_message}
