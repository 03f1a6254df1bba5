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

**Which hand-overs fly the plan** (:class:`TerminalPlans`; tests/unit/flight_sw/test_terminal_plan.py): only the
forced one (the plan reached ``altitude_min_m``) from a state the law cannot land from, and only when the first
plan is *followable*: it was made within the terminal phase's margin share ``terminal.thrust_fraction`` of T_max.
The share is the law's own landability budget; the rest of T_max is the tracking margin the attitude and
trajectory loops fly the plan with.  A hand-over from which the plan exists only at 0.9 or 1.0 of T_max
(:attr:`TerminalPlans.SHARES`) is one the vehicle can follow only if it never errs: the Fig. 9 tables-aero
flight (506 m, 300 m off, -208 m/s) had such a plan -- full-share braking tilted 30 deg at 25 kPa, AoA to
50 deg -- left it hovering 75 m up beside its plan, tilted past 60 deg and lost control; the law alone lands
it soft.  A refused plan is recorded (``terminal-plan-refused``) and the law flies, as from any other
hand-over.

**A plan that diverges hands back to the law** (``terminal-plan-abandoned``), its burn lit: when the body tilts
beyond the plan's cone by more than the gimbal range plus :attr:`TerminalPlans.TILT_SLACK_DEG` -- no thrust
direction the plan asks for is then within reach of the engine, the attitude is no longer following it -- or
when a re-plan from the flown state is refused because every landing from it climbs: the vehicle has stopped
above its plan, and flying the old plan on from there open loop is how a Fig. 9 flight lost control (handed to
the law there, it landed soft 34 m off; tests/unit/flight_sw/test_terminal_plan.py).  A re-plan refused because no
landing exists within T_max keeps the plan in force (``terminal-plan-failed``): the vehicle falls faster than
any plan can stop, and the law, within its smaller share, can do no better -- handing back there was measured
worse on the default envelope grid (points 7 and 42: 33 m / 2.1 m/s and 0.4 m landed became 98 m /
10.5 m/s and 13 m).

**A forced hand-over flown by the law starts its burn lit** (landable, or its plan refused;
:meth:`TerminalPlans._light_law`; tests/unit/flight_sw/test_terminal_plan.py): the plan reached the floor in
its landing burn, and the law's coast sub-phase -- engine first into the flow at the floor's thrust until the
constant deceleration needs its share -- would undo that braking and leave the ignition, its attitude swing
(coast into the flow, burn within the tilt cone) and the switch of the fins for the last few hundred metres.
On the default envelope grid the law coasted 2-3.5 s from 500 m, 189 m off (points 5 and 40: 497 -> 355 m,
falling 74 -> 82 m/s), lit the burn for the divert, swung at 20-34 deg/s, overshot the pad, declared it out of
reach and lost control in safe mode; lit from the hand-over both land (2.0 and 0.9 m).  A hand-over from higher
up keeps the coast: there the suicide burn is the propellant-saving one.

A failed first solve leaves no plan (the law flies); the solve runs off the control tick.
"""
from __future__ import annotations

import math
import time

import numpy as np

from flight_sw.fallback import LcvxPlanner
from gnc.control.layout import S_Q, S_R, S_T, S_X, S_X_END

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
    events : list, optional
        Where the records of the control tick go (the flight software's event log); default a list of its own.
    """

    #: a hand-over this close above ``altitude_min_m`` is the forced one; a hand-over from higher up was
    #: landable when made and stays with the law (the Fig. 9 tables-aero flight handed over at 900 m and lost
    #: control on the plan one tick later: 60 deg/s; with the law, as before, it lands soft)
    FORCED_MARGIN_M = 10.0
    REPLAN_S = 1.0            # re-planned at this period from the current state (feedback on the plan)
    SWITCH_ALTITUDE_M = TerminalLcvx.GATE_ALTITUDE_M   # the law, also if the plan is late at its gate
    #: diverged: the body tilted beyond TILT_MAX_DEG + gimbal limit + this (module docstring; envelope point 17
    #: flew its 30 deg plan with the body at up to 38 deg, the Fig. 9 plan diverged through 44 to 63 deg)
    TILT_SLACK_DEG = 5.0

    def __init__(self, problem, capacity: int, terminal, clock=time.perf_counter, events: list | None = None):
        self.planner = TerminalLcvx(problem, capacity, terminal, clock)
        self.SHARES = (float(terminal.thrust_fraction), 0.9, 1.0)
        self.enabled = bool(terminal.enabled)
        self.next_s = -math.inf
        self.due = False
        self.flown = False
        self.handed_to_law = False
        self.out_of_reach = ""
        self.use_plan: bool | None = None    # the plan only from a hand-over state the law cannot land from
        self.forced = False                  # the hand-over was the forced one (the plan reached the floor)
        self.refused = ""                    # why the first plan was not flown (the gate), or ""
        self.abandoned = ""                  # why a flown plan was handed back to the law, or ""
        self.events: list[dict] = [] if events is None else events   # records of the control tick
        self._cos_diverged = 0.0             # cos of the diverged body tilt (set at the hand-over)
        self._law_lit = False

    def tick(self, t: float, s: np.ndarray, ctl) -> np.ndarray:
        """One terminal-phase control tick on the sample ``s``: the plan (asking for the next re-plan when due)
        or the law."""
        lc = self.planner
        if self.use_plan is None:             # decided once, at the hand-over: only a forced one (the plan
            self.forced = s[S_R] <= ctl.control.terminal.altitude_min_m + self.FORCED_MARGIN_M   # reached the floor)
            self.use_plan = bool(self.enabled and self.forced and not ctl.terminal_landable(s))
            self._cos_diverged = math.cos(math.radians(min(
                TerminalLcvx.TILT_MAX_DEG + ctl.control.allocation.gimbal_limit_deg + self.TILT_SLACK_DEG, 90.0)))
        if not self.use_plan:
            if self.forced and not self._law_lit:
                self._light_law(ctl)          # the plan's landing burn goes on: no coast (module docstring)
            return ctl.tick_terminal(s)
        if self.flown and not self.handed_to_law and self._body_up(s) < self._cos_diverged:
            self._abandon(t, f"body tilt {math.degrees(math.acos(max(-1.0, min(1.0, self._body_up(s))))):.0f} deg "
                             f"beyond the plan's {TerminalLcvx.TILT_MAX_DEG:.0f} deg cone + gimbal + slack")
        if not self.handed_to_law and t >= self.next_s:
            self.due, self.next_s = True, t + self.REPLAN_S
        if not self.handed_to_law and lc.has_plan and t <= lc.table.t_end_s and s[S_R] > self.SWITCH_ALTITUDE_M \
                and not ctl.off_pad and lc.reachable:
            if not self.flown:
                ctl.seed_prefilter(s)
                self.flown = True
            ctl.site_yz_m[:] = lc.site_yz_m
            ctl.fins = True
            return ctl.tick_plan(s, lc.table)
        if self.flown and not self.handed_to_law:
            self._hand_to_law()
        if self.handed_to_law and not self._law_lit:
            self._light_law(ctl)              # the law takes over with its burn lit (no coast this low)
        return ctl.tick_terminal(s)

    def _light_law(self, ctl) -> None:
        """The law flies on with its burn lit from this tick (its coast sub-phase skipped), once."""
        self._law_lit = True
        ctl.terminal_ignited = True

    @staticmethod
    def _body_up(s: np.ndarray) -> float:
        """cos of the body tilt: the vertical component of x_B (``q_BI`` scalar-last, :mod:`gnc.frames`)."""
        q1, q2, q3 = s[S_Q], s[S_Q + 1], s[S_Q + 2]
        return 1.0 - 2.0 * (q2 * q2 + q3 * q3)

    def _hand_to_law(self) -> None:
        self.handed_to_law = True
        self.due = False

    def _abandon(self, t: float, why: str) -> None:
        """A flown plan diverged: the law from this tick on (module docstring), the reason recorded."""
        if self.handed_to_law:
            return
        self._hand_to_law()
        self.abandoned = why
        self.events.append({"t_s": float(t), "event": "terminal-plan-abandoned", "message": why})

    def run_due(self, s: np.ndarray) -> dict | None:
        """The due re-plan from the last good sample ``s``; an event record or None."""
        if not self.due:
            return None
        self.due = False
        lc = self.planner
        climbs0 = lc.failures["climbs"]
        for share in self.SHARES:             # the margin first; a state behind the plan may need all of T_max
            lc.thrust_fraction = share
            ok = lc.plan(float(s[S_T]), s[S_X:S_X_END], "landing-error")
            if ok:
                break
        t = float(s[S_T])
        if not self.flown and ok and share > self.SHARES[0]:
            # the gate (module docstring): no plan within the margin share -> not followable, the law flies
            self.use_plan = False
            self.refused = (f"not followable: the plan needs {share:.2f} of T_max, no plan within the margin "
                            f"share {self.SHARES[0]:.2f}")
            lc.table.clear()
            return {"t_s": t, "event": "terminal-plan-refused", "message": self.refused}
        if not ok and self.flown and lc.failures["climbs"] > climbs0:
            # the vehicle stopped above its plan: the law's final descent lands it (module docstring)
            self._abandon(t, f"re-plan refused: {lc.last_message}")
        if ok and lc.reachable is False and not self.out_of_reach:
            self.out_of_reach = (f"pad out of reach (terminal LCvx plan): nearest reachable point "
                                 f"{np.hypot(*lc.site_yz_m):.0f} m from the pad")
        if ok and self.flown:
            return None                       # a refused re-plan keeps the plan in force (module docstring)
        return {"t_s": t, "event": "terminal-plan" if ok else "terminal-plan-failed", "message": lc.last_message}
