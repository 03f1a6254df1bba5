"""Mode manager: entry -> powered descent -> terminal -> touchdown, and safe; every transition logged.

=================  ===========================================================================================
mode               behaviour (flight_sw.fsw)
=================  ===========================================================================================
ENTRY              waiting for the first plan: retro-thrust along ``g e1 + k (v_safe - v)`` (body aligned with
                   the flow, engine first)
POWERED_DESCENT    following the plan in force (gnc.control: lookup, PID, allocation): the stored 6-DoF plan,
                   or the 3-DoF LCvx fallback plan (flight_sw.fallback); re-plans every 10 s
TERMINAL           terminal burn below 1 km, TVC only (gnc.control.terminal); no more 6-DoF re-plans.  Handed
                   a state the burn cannot land from (the forced hand-over at altitude_min_m), it first flies
                   its own short LCvx plan to a gate above the pad (flight_sw.terminal_plan)
TOUCHDOWN          landed (at rest near the pad, confirmed): engine off, actuators centred (latched)
SAFE               defined fault response (latched), a defined landing: the minimum-landing-error LCvx plan
                   (the pad, or the nearest reachable point; re-planned every 10 s; it never climbs) down to
                   the terminal altitude, then the terminal phase to its landing point; with no valid sensor
                   data the last thrust is held and the actuators centred.  Entered from TERMINAL when the pad
                   is out of reach: the terminal burn then lands softly at the reachable point ahead (off-pad
                   landing, gnc.control.terminal) and the reason gives the numbers
=================  ===========================================================================================

Transitions (checked every control tick, in this order): touchdown from any mode; SAFE is latched; sensor data
invalid or stale for more than ``stale_limit_ticks`` -> SAFE; ENTRY -> POWERED_DESCENT when a plan is active,
-> SAFE after ``entry_timeout_s`` without one; POWERED_DESCENT -> TERMINAL at the terminal entry (below its altitude, near the pad); the plan
running out (lost plan) -> TERMINAL below the terminal altitude, else SAFE; TERMINAL -> SAFE when the terminal
phase declares the pad out of reach (``Controller.off_pad``, set by the flight software after the control tick).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = ["Mode", "Transition", "ModeManager"]


class Mode(enum.IntEnum):
    ENTRY = 0
    POWERED_DESCENT = 1
    TERMINAL = 2
    TOUCHDOWN = 3
    SAFE = 4

    @property
    def label(self) -> str:
        return self.name.lower()


@dataclass(frozen=True)
class Transition:
    t_s: float
    source: Mode
    target: Mode
    reason: str

    def as_dict(self) -> dict:
        return {"t_s": self.t_s, "from": self.source.label, "to": self.target.label, "reason": self.reason}


class ModeManager:
    """The mode state machine (module docstring).

    Parameters
    ----------
    terminal : the terminal-phase parameters (:class:`gnc.control.params.Terminal`, ``control.toml``): whether
        the phase exists (``enabled``) and its altitude (``altitude_m``), below which a lost plan hands over to it
    """

    def __init__(self, terminal):
        self.mode = Mode.ENTRY
        self.transitions: list[Transition] = []
        self.terminal_enabled = bool(terminal.enabled)
        self.terminal_altitude_m = float(terminal.altitude_m)
        self.safe_reason = ""

    def to(self, t_s: float, mode: Mode, reason: str) -> Mode:
        if mode != self.mode:
            self.transitions.append(Transition(float(t_s), self.mode, mode, reason))
            if mode == Mode.SAFE:
                self.safe_reason = reason
            self.mode = mode
        return self.mode

    def update(self, t_s: float, *, altitude_m: float, sensors_ok: bool, has_plan: bool, plan_lost: bool,
               ignite: bool, touchdown: bool, entry_timed_out: bool) -> Mode:
        m = self.mode
        if m == Mode.TOUCHDOWN:
            return m
        if touchdown:
            return self.to(t_s, Mode.TOUCHDOWN, "landed (at rest near the pad)")
        if m == Mode.SAFE:
            return m
        if not sensors_ok:
            return self.to(t_s, Mode.SAFE, "sensor data invalid or stale beyond the limit")
        if m == Mode.ENTRY:
            if has_plan:
                return self.to(t_s, Mode.POWERED_DESCENT, "first plan active")
            if entry_timed_out:
                return self.to(t_s, Mode.SAFE, "no accepted plan within the entry timeout")
            return m
        if m == Mode.POWERED_DESCENT:
            if self.terminal_enabled and ignite:
                return self.to(t_s, Mode.TERMINAL, "terminal entry condition met")
            if plan_lost or not has_plan:
                if self.terminal_enabled and altitude_m <= self.terminal_altitude_m:
                    return self.to(t_s, Mode.TERMINAL, "plan ended below the terminal altitude")
                return self.to(t_s, Mode.SAFE, "plan lost (ended before the terminal phase)")
        return self.mode

    def log(self) -> list[dict]:
        return [tr.as_dict() for tr in self.transitions]
