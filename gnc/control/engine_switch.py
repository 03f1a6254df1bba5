"""On-board engine switching: when the flight software lights or shuts down the engine.

The engine (``[plant.engine]`` of the truth side; its limits as the flight software knows them in
``[control.engine]``) has a few ignitions per flight -- the lit start counts as one -- and minimum burn and
coast times.  The paper's plans (Eq. 12's lower bound ``T_min = 0``) ask for thrust below the lit engine's
deep-throttle floor ``T_vac,min - A_e P_amb(h)`` (net); the flight software's plans respect it but on their
explicit coasts (:meth:`IgnitionManager.state` gives the re-plan what the engine allows: ``flight_sw.engine_plan``),
and feedback can still ask for less.  :class:`IgnitionManager` decides each control tick
whether the engine is lit, from the demand's magnitude ``T``, the floor at the current altitude and the
plan's coast ahead (:func:`planned_coast_s`):

* **shutdown** (lit -> off) when ``T < off_fraction * floor`` (hysteresis, low side), the engine has burnt at
  least ``min_burn_s``, the plan's coast from now lasts at least ``coast_min_s`` (a shorter one is flown at the
  floor: no ignition spent on it), the caller allows it (only while following a plan) and at least
  ``1 + ignitions_reserve`` ignitions are left (one to relight, the reserve for a failed start);
* **ignition** (off -> lit) when ``T >= on_fraction * floor`` (hysteresis, high side) or the plan's burn
  starts within ``relight_lead_s`` (the start transient), once ``min_coast_s`` has passed, if an ignition is
  left.  Outside a plan (terminal, safe, entry modes) the coast ahead is zero: the engine is relit at once.

The count is the flight software's own command history (every off -> lit command is an attempt); a start
that fails is seen in the measured mass (:meth:`IgnitionManager.confirm`: no propellant flow after the start
transient), and the engine is then relit after the minimum coast if an ignition is left -- what the reserve is
for.  The limits
of ``[control.engine]`` are the truth's with a margin of a few ticks, so the engine never refuses a command
(``tests/unit/gnc/test_engine_switch.py``; the nominal flight's count: ``tests/integration/test_closed_loop.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from gnc.models.atmosphere import atmosphere_state
from gnc.models.dynamics import I_R

__all__ = ["EngineLimits", "EngineState", "IgnitionManager", "planned_coast_s", "floor_net_n"]


@dataclass(frozen=True)
class EngineLimits:
    """The engine's switching limits as the flight software flies them (``[control.engine]``)."""
    ignitions_max: int = 3          # attempts in all, the lit start included
    min_burn_s: float = 2.2         # the engine's 2 s plus a margin
    min_coast_s: float = 2.2
    ignitions_reserve: int = 0      # kept for a failed start: a coast needs 1 + reserve ignitions left
    off_fraction: float = 0.8       # shutdown below this fraction of the floor's net thrust ...
    on_fraction: float = 0.9        # ... relight above this one (hysteresis)
    coast_min_s: float = 4.0        # a planned coast shorter than this is flown lit at the floor
    relight_lead_s: float = 1.0     # relight this early before the plan's burn (start transient ~0.9 s)
    # start confirmation from the measured mass: mean mass over [a, a + w] and [b, b + w] after an ignition;
    # a drop under confirm_fraction of the floor's flow over b - a is a failed start
    confirm_a_s: float = 0.5
    confirm_b_s: float = 1.5
    confirm_window_s: float = 0.3
    confirm_fraction: float = 0.4

    def validate(self):
        from gnc.config import ConfigError
        if self.ignitions_max < 1:
            raise ConfigError(f"ignitions_max: must be >= 1, got {self.ignitions_max}")
        if self.ignitions_reserve < 0:
            raise ConfigError("ignitions_reserve: must be >= 0")
        for n in ("min_burn_s", "min_coast_s", "coast_min_s", "relight_lead_s"):
            if not getattr(self, n) >= 0:
                raise ConfigError(f"{n}: must be >= 0")
        if not 0 <= self.off_fraction <= self.on_fraction:
            raise ConfigError("off_fraction, on_fraction: need 0 <= off_fraction <= on_fraction")
        if not (0 <= self.confirm_a_s and self.confirm_a_s + self.confirm_window_s <= self.confirm_b_s
                and self.confirm_window_s > 0):
            raise ConfigError("confirm_a_s, confirm_b_s, confirm_window_s: need 0 <= a, a + window <= b, window > 0")
        if not 0 <= self.confirm_fraction < 1:
            raise ConfigError("confirm_fraction: must be in [0, 1)")


@dataclass(frozen=True)
class EngineState:
    """What a re-plan must respect of the engine (:meth:`IgnitionManager.state`): its state at the request,
    how long it must stay so (minimum burn or coast left, and ``hold_s``: the plan's first seconds are flown
    under the previous plan, its release latency), and how many coasts the ignitions left allow."""
    lit: bool
    hold_s: float                   # from the request: the engine keeps its present state this long at least
    coasts_max: int                 # coast windows the plan may have (each ends with a relight)
    coast_min_s: float              # a coast shorter than this is flown lit at the floor (EngineLimits)
    min_burn_s: float               # burns between two coasts last at least this
    # the switching thresholds :meth:`IgnitionManager.decide` flies (EngineLimits): what a re-plan predicts the
    # active plan makes the engine do before its release (flight_sw.engine_plan.switch_in_hold)
    off_fraction: float = EngineLimits.off_fraction
    on_fraction: float = EngineLimits.on_fraction
    relight_lead_s: float = EngineLimits.relight_lead_s

    @property
    def coast_allowed(self) -> bool:
        return self.coasts_max > 0


@njit(cache=True)
def floor_net_n(h, t_vac_min, a_e, atm, rho0, p0, hscale):
    """Net thrust (N) of the lit engine at its deep-throttle floor at altitude ``h``: ``T_vac,min - A_e P(h)``."""
    _r, _dr, P, _dP, _a = atmosphere_state(atm, h, rho0, p0, hscale)
    return t_vac_min - a_e * P


@njit(cache=True)
def planned_coast_s(t, tn, X, U, n, frac, t_vac_min, a_e, atm, rho0, p0, hscale):
    """Seconds from ``t`` until the plan ``(tn, X, U)[:n]`` asks for at least ``frac`` of the floor's net
    thrust again (linear in each node interval, the floor at the interpolated altitude): the coast ahead.
    0 if it asks for it now; the time to the plan's end if never (its last node: the terminal phase's
    hand-over)."""
    if n < 2:
        return 0.0
    t_prev = t
    g_prev = _excess(t, tn, X, U, n, frac, t_vac_min, a_e, atm, rho0, p0, hscale)
    if g_prev >= 0.0:
        return 0.0
    for k in range(n):
        if tn[k] <= t:
            continue
        g = _excess(tn[k], tn, X, U, n, frac, t_vac_min, a_e, atm, rho0, p0, hscale)
        if g >= 0.0:
            return (t_prev - t) + (tn[k] - t_prev) * (-g_prev) / (g - g_prev)
        t_prev, g_prev = tn[k], g
    return max(tn[n - 1] - t, 0.0)


@njit(cache=True)
def _excess(t, tn, X, U, n, frac, t_vac_min, a_e, atm, rho0, p0, hscale):
    """Planned |T| minus ``frac`` of the floor's net thrust at time ``t`` (linear between nodes)."""
    if t <= tn[0]:
        i, w = 0, 0.0
    elif t >= tn[n - 1]:
        i, w = n - 2, 1.0
    else:
        i = 0
        while tn[i + 1] <= t:
            i += 1
        w = (t - tn[i]) / (tn[i + 1] - tn[i])
    ti = math.sqrt(U[i, 0] ** 2 + U[i, 1] ** 2 + U[i, 2] ** 2)
    tj = math.sqrt(U[i + 1, 0] ** 2 + U[i + 1, 1] ** 2 + U[i + 1, 2] ** 2)
    h = (1.0 - w) * X[i, I_R] + w * X[i + 1, I_R]
    return (1.0 - w) * ti + w * tj - frac * floor_net_n(h, t_vac_min, a_e, atm, rho0, p0, hscale)


class IgnitionManager:
    """The flight software's lit/off decision and ignition count (module docstring).

    Parameters
    ----------
    limits : EngineLimits
        Switching limits and thresholds.
    """

    def __init__(self, limits: EngineLimits, floor_flow_kg_s: float = 0.0):
        self.limits = limits
        self.floor_flow_kg_s = float(floor_flow_kg_s)     # T_vac,min / (Isp g0): 0 = no start confirmation
        self.reset()

    def reset(self) -> None:
        """Engine off, no ignition used, nothing logged (:meth:`start` sets the first state)."""
        self.lit = False
        self.ignitions = 0
        self.shutdowns = 0
        self.t_switch_s = -math.inf
        self.started = False
        self.failed_starts = 0
        self.events: list[tuple[float, str]] = []
        self._confirming = False
        self._acc = [0.0, 0, 0.0, 0]      # mass sums and counts of the two confirmation windows

    def start(self, t_s: float, lit: bool) -> None:
        """The state at the first command: a lit start counts as the first ignition."""
        self.started = True
        self.lit = bool(lit)
        self.ignitions = 1 if lit else 0
        self.t_switch_s = t_s if lit else -math.inf
        if lit:
            self.events.append((float(t_s), "lit at the start"))

    @property
    def ignitions_left(self) -> int:
        return self.limits.ignitions_max - self.ignitions

    def state(self, t_s: float, latency_s: float) -> EngineState:
        """The engine as a plan requested at ``t_s`` and released ``latency_s`` later must take it.

        Lit: each coast needs a shutdown, which :meth:`decide` allows only with ``1 + ignitions_reserve``
        ignitions left, so ``ignitions_left - ignitions_reserve`` coasts; the engine burns on at least until
        the minimum burn is over.  Off (coasting): the present coast is the first window, its relight one of
        the ``ignitions_left`` (none left: ``coasts_max`` 0, no plan can light the engine).  Guarded by
        ``tests/unit/gnc/control/test_control_engine_switch.py``.
        """
        lim = self.limits
        lit = self.lit or not self.started          # not started yet: the flight starts lit (one ignition)
        left = self.ignitions_left - (0 if self.started else 1)
        dt = t_s - self.t_switch_s
        if lit:
            coasts = max(0, left - lim.ignitions_reserve)
            hold = max(latency_s, lim.min_burn_s - dt)
        else:
            coasts = max(0, left)
            hold = max(latency_s, lim.min_coast_s - dt)
        return EngineState(lit=bool(lit), hold_s=float(max(hold, 0.0)),
                           coasts_max=int(coasts), coast_min_s=lim.coast_min_s, min_burn_s=lim.min_burn_s,
                           off_fraction=lim.off_fraction, on_fraction=lim.on_fraction,
                           relight_lead_s=lim.relight_lead_s)

    def decide(self, t_s: float, thrust_n: float, floor_n: float, coast_ahead_s: float,
               allow_shutdown: bool) -> bool:
        """Whether the engine is lit for this tick's demand (and the switch it implies, counted).

        Parameters
        ----------
        t_s : float
            Mission time (s).
        thrust_n : float
            Magnitude of the wanted net thrust (N).
        floor_n : float
            Net thrust of the lit engine at its floor here (N, :func:`floor_net_n`).
        coast_ahead_s : float
            The plan's coast from now (s, :func:`planned_coast_s`); 0 outside a plan.
        allow_shutdown : bool
            Whether this mode may shut the engine down (only while following a plan).

        Returns
        -------
        bool
            True: lit (the demand is raised to the floor if below it); False: off.
        """
        lim = self.limits
        if not self.started:
            self.start(t_s, thrust_n > 0.0)
        dt = t_s - self.t_switch_s
        if self.lit:
            if (allow_shutdown and thrust_n < lim.off_fraction * floor_n and dt >= lim.min_burn_s
                    and coast_ahead_s >= lim.coast_min_s and self.ignitions_left >= 1 + lim.ignitions_reserve):
                self.lit = False
                self.shutdowns += 1
                self.t_switch_s = t_s
                self.events.append((float(t_s), "shutdown"))
        else:
            wanted = thrust_n >= lim.on_fraction * floor_n or coast_ahead_s <= lim.relight_lead_s
            if wanted and dt >= lim.min_coast_s and self.ignitions_left >= 1:
                self.lit = True
                self.ignitions += 1
                self.t_switch_s = t_s
                self.events.append((float(t_s), f"ignition {self.ignitions}"))
                self._confirming = self.floor_flow_kg_s > 0.0
                self._acc = [0.0, 0, 0.0, 0]
        return self.lit

    def confirm(self, t_s: float, m_kg: float) -> None:
        """Start confirmation from the measured mass (call every tick with a valid sample): a start whose mass
        drop between the two windows after the ignition is under ``confirm_fraction`` of the floor's flow has
        failed -- the engine is off, the attempt counted, the minimum coast runs from the attempt (the truth
        engine needs an off command before it tries again, which the off state gives it)."""
        if not self._confirming or not self.lit:
            return
        lim, acc = self.limits, self._acc
        dt = t_s - self.t_switch_s
        if lim.confirm_a_s <= dt < lim.confirm_a_s + lim.confirm_window_s:
            acc[0] += m_kg
            acc[1] += 1
        elif lim.confirm_b_s <= dt < lim.confirm_b_s + lim.confirm_window_s:
            acc[2] += m_kg
            acc[3] += 1
        elif dt >= lim.confirm_b_s + lim.confirm_window_s:
            self._confirming = False
            if acc[1] and acc[3]:
                drop = acc[0] / acc[1] - acc[2] / acc[3]
                if drop < lim.confirm_fraction * self.floor_flow_kg_s * (lim.confirm_b_s - lim.confirm_a_s):
                    self.lit = False
                    self.failed_starts += 1
                    self.events.append((float(t_s), f"failed start (mass drop {drop:.1f} kg)"))

    def note_off(self, t_s: float) -> None:
        """The engine was commanded off outside :meth:`decide` (landed: engine off)."""
        if self.lit:
            self.lit = False
            self.shutdowns += 1
            self.t_switch_s = t_s
            self.events.append((float(t_s), "shutdown (landed)"))

    def summary(self) -> dict:
        return {"ignitions": self.ignitions, "shutdowns": self.shutdowns, "ignitions_left": self.ignitions_left,
                "failed_starts": self.failed_starts,
                "lit": self.lit, "events": [{"t_s": t, "event": e} for t, e in self.events]}
