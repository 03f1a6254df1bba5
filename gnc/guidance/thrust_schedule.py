"""Per-node thrust bounds of the engine's mode sequence: lit at its floor, or an explicit coast (Eq. 12 / 18).

The paper's Eq. 12 bounds ``|T|`` (``Gamma`` when lossless) to ``[T_min, T_max]`` with ``T_min = 0``: its plans
"coast" at ``T ~ 0``, which an engine with a deep-throttle floor flies either lit at the floor (more propellant
than planned) or switched off (one ignition to relight, minimum burn and coast times).  A
:class:`ThrustSchedule` states, per node, which one the plan must be:

* ``lit`` nodes: lower bound ``max(T_min, T_vac,min - A_e P(h_k))``, the lit engine's net floor at the
  reference altitude (:func:`gnc.guidance.problem.thrust_lower_bounds`, exact at convergence);
* ``coast`` nodes: upper bound ``COAST_THRUST_FRACTION * T_max`` -- ``T ~ 0``, the engine off (a strictly
  positive bound keeps the cone's interior non-empty for the interior-point solver);
* other nodes: the problem's own bounds (the paper's, or the floor everywhere with ``Guidance.throttle_floor``);
* and on any node an optional band ``[band_lo, band_hi]`` (N) on the magnitude (:meth:`ThrustSchedule.hold`): a
  re-plan's first nodes are flown under the previous plan during its release latency, so they keep that
  plan's thrust rather than predict one that will not be flown.

Only values of the fixed SOCP change -- the lower-bound rows (Eq. 18 by Taylor for SCVx, ``-Gamma <= -T_min``
for lossless) and the upper-bound rows (``|T| <= T_max`` / ``Gamma <= T_max``, :attr:`gnc.guidance.socp.Layout.r_thi`)
-- never its sparsity pattern.  No schedule (``GuidanceProblem.thrust_schedule = None``) writes exactly the
paper's numbers (``tests/unit/gnc/guidance/test_thrust_schedule.py``).  The flight software chooses the
schedule from the engine's state (:mod:`flight_sw.engine_plan`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

__all__ = ["ThrustSchedule", "COAST_THRUST_FRACTION", "write_thrust_bounds", "coast_windows"]

#: upper bound of the thrust magnitude on a coast node, as a fraction of T_max (600 N of 600 kN: "off")
COAST_THRUST_FRACTION = 1.0e-3


def coast_windows(coast: np.ndarray) -> list[tuple[int, int]]:
    """The runs ``[a, b)`` of consecutive nodes with ``coast[k] > 0``, in order."""
    out, a = [], None
    for k, c in enumerate(np.asarray(coast) > 0):
        if c and a is None:
            a = k
        elif not c and a is not None:
            out.append((a, k))
            a = None
    if a is not None:
        out.append((a, len(coast)))
    return out


@dataclass
class ThrustSchedule:
    """Which nodes of a plan are lit (floor imposed) and which coast (``T ~ 0``), module docstring.

    Parameters
    ----------
    lit, coast : numpy.ndarray
        (K,) 1.0 where the node is lit / coasting, else 0.0 (a node is never both).
    """
    lit: np.ndarray
    coast: np.ndarray
    band_lo: np.ndarray | None = None     # (K,) N, optional: |T| >= band_lo
    band_hi: np.ndarray | None = None     # (K,) N, optional: |T| <= band_hi
    _floor: np.ndarray = field(init=False, repr=False, compare=False)
    _blo: np.ndarray = field(init=False, repr=False, compare=False)
    _bhi: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        self.lit = np.ascontiguousarray(self.lit, dtype=float)
        self.coast = np.ascontiguousarray(self.coast, dtype=float)
        if self.lit.shape != self.coast.shape or self.lit.ndim != 1:
            raise ValueError("lit, coast: need two (K,) arrays")
        if np.any((self.lit > 0) & (self.coast > 0)):
            raise ValueError("lit, coast: a node cannot be both")
        K = self.lit.size
        self.band_lo = np.zeros(K) if self.band_lo is None else np.ascontiguousarray(self.band_lo, dtype=float)
        self.band_hi = np.full(K, np.inf) if self.band_hi is None else np.ascontiguousarray(self.band_hi, dtype=float)
        if self.band_lo.shape != (K,) or self.band_hi.shape != (K,):
            raise ValueError("band_lo, band_hi: need (K,) arrays")
        self._floor = np.empty(K)     # scratch of write_thrust_bounds (no allocation per call)
        self._blo, self._bhi = np.empty(K), np.empty(K)

    def hold(self, k_end: int, thrust_n, rel: float) -> "ThrustSchedule":
        """This schedule with the magnitude of nodes ``[0, k_end)`` kept within ``rel`` of ``thrust_n`` (N)."""
        lo, hi = self.band_lo.copy(), self.band_hi.copy()
        T = np.asarray(thrust_n, dtype=float)[:k_end]
        lo[:k_end] = (1.0 - rel) * T
        hi[:k_end] = (1.0 + rel) * T
        return ThrustSchedule(self.lit, self.coast, lo, hi)

    def _band_lo_hat(self, du: float) -> np.ndarray:
        return np.divide(self.band_lo, du, out=self._blo)

    def _band_hi_hat(self, du: float) -> np.ndarray:
        return np.divide(self.band_hi, du, out=self._bhi)

    @property
    def K(self) -> int:
        return self.lit.size

    @classmethod
    def lit_throughout(cls, K: int) -> "ThrustSchedule":
        """One burn to the end: the floor on every node (no relight left, or no coast worth one)."""
        return cls(np.ones(K), np.zeros(K))

    @classmethod
    def burns_and_coasts(cls, K: int, windows) -> "ThrustSchedule":
        """Lit everywhere except the coast windows ``[(a, b), ...]`` (node indices, ``b`` exclusive)."""
        lit, coast = np.ones(K), np.zeros(K)
        for a, b in windows:
            if not 0 <= a < b <= K:
                raise ValueError(f"coast window ({a}, {b}) outside 0..{K}")
            lit[a:b] = 0.0
            coast[a:b] = 1.0
        return cls(lit, coast)

    @property
    def windows(self) -> list[tuple[int, int]]:
        return coast_windows(self.coast)

    def describe(self) -> str:
        w = self.windows
        return "lit throughout" if not w else "coasts at nodes " + ", ".join(f"{a}-{b - 1}" for a, b in w)

    # ------------------------------------------------------------ the bounds in newtons (acceptance checks)
    def floor_n(self, problem, X) -> np.ndarray:
        """Per-node lower bound of ``|T|`` (N) this schedule imposes on ``X`` (0 on coasts)."""
        from gnc.guidance.problem import thrust_lower_bounds
        c, du = problem.consts, problem.scaling.u
        lo = np.empty(self.K)
        X = np.ascontiguousarray(X, dtype=float)
        thrust_lower_bounds(X, problem.params, c.t_min_hat, c.t_vac_min_hat, du, lo)
        thrust_lower_bounds(X, problem.params, c.t_min_hat, problem.vehicle.engine.thrust_vac_min_n / du, du,
                            self._floor)
        combine_bounds(lo, self._floor, self.lit, self.coast, c.t_min_hat, self.band_lo / du)
        return lo * du

    def ceiling_n(self, problem, X) -> np.ndarray:
        """Per-node upper bound of ``|T|`` (N) on ``X``: ``T_max``, ``COAST_THRUST_FRACTION T_max`` on coasts,
        the band's upper edge where lower, never under the lower bound (:meth:`floor_n`)."""
        t_max = problem.vehicle.engine.thrust_max_n
        hi = np.minimum(np.where(self.coast > 0, COAST_THRUST_FRACTION * t_max, t_max), self.band_hi)
        return np.maximum(hi, self.floor_n(problem, X))


@njit(cache=True)
def combine_bounds(lo, floor, lit, coast, t_min_hat, band_lo_hat):
    """``lo`` (the problem's own bounds) raised to ``floor`` on lit nodes and to the band, ``t_min_hat`` on
    coasts."""
    for k in range(lo.shape[0]):
        if coast[k] > 0.0:
            lo[k] = t_min_hat
            continue
        if lit[k] > 0.0 and floor[k] > lo[k]:
            lo[k] = floor[k]
        if band_lo_hat[k] > lo[k]:
            lo[k] = band_lo_hat[k]


@njit(cache=True)
def write_upper_bounds(b, r_thi, coast, t_max_hat, coast_hat, band_hi_hat, lo):
    """``b`` of the upper-bound rows: ``coast_hat`` on coasts, else ``t_max_hat``, lowered to the band's upper
    edge but never under ``lo`` (``coast`` empty: ``t_max_hat`` everywhere)."""
    n = coast.shape[0]
    for k in range(r_thi.shape[0]):
        if n == 0:
            b[r_thi[k]] = t_max_hat
            continue
        hi = coast_hat if coast[k] > 0.0 else t_max_hat
        if band_hi_hat[k] < hi:
            hi = band_hi_hat[k]
        if hi < lo[k]:
            hi = lo[k]
        b[r_thi[k]] = hi


_NO_COAST = np.zeros(0)
#: ``schedule`` argument meaning "the problem's own ``thrust_schedule``" (``SCvxGuidance.solve`` default)
PROBLEM_SCHEDULE = "problem"


def write_thrust_bounds(problem, X, lo, b, layout, schedule=PROBLEM_SCHEDULE) -> None:
    """Per-node thrust bounds of one subproblem about the reference ``X`` (physical): the lower bounds into
    ``lo`` (scaled, for :func:`gnc.guidance.socp.write_linearisations`), the upper bounds straight into ``b``
    (rows ``layout.r_thi``).  Without a schedule: the problem's own bounds (Eq. 12 / 18, the paper's numbers).

    Parameters
    ----------
    problem : gnc.guidance.problem.GuidanceProblem
        Its ``thrust_schedule`` (None or :class:`ThrustSchedule` of K nodes) selects the bounds.
    X : numpy.ndarray
        (K, 14) reference trajectory (physical).
    lo : numpy.ndarray
        (K,) out: scaled lower bounds.
    b, layout
        The subproblem's right-hand side and its :class:`gnc.guidance.socp.Layout`.
    schedule : ThrustSchedule, None or "problem"
        The schedule of this subproblem (None: no schedule); ``"problem"``: ``problem.thrust_schedule``.
    """
    from gnc.guidance.problem import thrust_lower_bounds
    c, du = problem.consts, problem.scaling.u
    thrust_lower_bounds(X, problem.params, c.t_min_hat, c.t_vac_min_hat, du, lo)
    s = problem.thrust_schedule if isinstance(schedule, str) else schedule
    if s is None:
        write_upper_bounds(b, layout.r_thi, _NO_COAST, c.t_max_hat, c.t_max_hat, _NO_COAST, lo)
        return
    thrust_lower_bounds(X, problem.params, c.t_min_hat, problem.vehicle.engine.thrust_vac_min_n / du, du, s._floor)
    combine_bounds(lo, s._floor, s.lit, s.coast, c.t_min_hat, s._band_lo_hat(du))
    write_upper_bounds(b, layout.r_thi, s.coast, c.t_max_hat, COAST_THRUST_FRACTION * c.t_max_hat,
                       s._band_hi_hat(du), lo)
