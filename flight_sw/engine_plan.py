"""Plans the engine can fly: each re-plan solved inside the engine's mode sequence (issue 13).

The paper's plans (Eq. 12, ``T_min = 0``) coast at ``T ~ 0`` wherever that is optimal.  The engine has a
deep-throttle floor while lit, a few ignitions and minimum burn and coast times
(:class:`gnc.control.engine_switch.IgnitionManager`), so such a "coast" is flown either lit at the floor
(propellant the plan did not count) or off (an ignition).  :class:`EngineAwareGuidance` wraps the SCvx solver
and gives every request a :class:`gnc.guidance.thrust_schedule.ThrustSchedule` the engine can fly, from its
state at the request (:meth:`IgnitionManager.state`, set in :attr:`EngineAwareGuidance.engine` by the flight
software):

* **lit, no coast left** (no relight, or only the reserve): the floor on every node, one solve;
* **a coast allowed** (or the engine off now): burn-coast-burn with free switching times, chosen by
  measurement.  (1) The *relaxed* solve: the present state held on the nodes the engine cannot leave it
  (release latency, minimum burn or coast left), the paper's bounds elsewhere.  (2) Its below-floor runs
  become candidate coast windows (node indices) if the engine can fly them: at least ``coast_min_s`` long,
  burns of at least ``min_burn_s`` between them, at most ``coasts_max`` of them, the largest propellant
  saving first (:func:`choose_windows`).  (3) The explicit schedule (lit everywhere but the windows, ``T ~ 0``
  in them) and, while lit, the single burn are solved warm from the relaxed plan, and the better one by the
  case's own cost (ties within ``COST_TIE``: the higher final mass) is the plan.  When the relaxed plan is
  already lit at the floor or above on every node, it is the single burn's plan as it is (one solve).
* **the engine unchanged since the last search** (lit or off, and the coasts left: :func:`engine_signature`),
  with ``REUSE_WINDOWS`` (off by default, see there): one solve, warm from the active plan, with the coasts
  that plan flies (:meth:`active_schedule`); only if it does not converge, the search above.

Each schedule is passed to its solve (``SCvxGuidance.solve(thrust_schedule=)``): the shared problem is never
modified.  The chosen one rides on the result (``result.thrust_schedule``: the plan store's acceptance checks
test the plan against it, and the asynchronous worker sends it to its parent).  The active plan is a
candidate too: when the best costs more than ``REGRESS_TOL`` above the active plan's remainder (its warm
start), the result says so (``engine_plan["regress"]``) and the worker rejects it -- the active plan stays.

Every schedule of a warm-started re-plan also keeps the thrust magnitude of its first nodes (those within the
hold) within ``HOLD_BAND`` of the previous plan's: the vehicle flies the previous plan until the new one is
released, and a plan that predicts other thrust there starts its tracking with an error (in SCVxTime2 an
80 kN difference over the 3 s latency held the engine at its floor under a feedback demand for 8 s).

No engine state (``engine = None``) is the plain solve with the paper's bounds.  Guarded by
``tests/unit/flight_sw/test_engine_plan.py`` and, in closed loop, ``tests/integration/test_closed_loop.py``.
"""
from __future__ import annotations

import math
import time

import numpy as np

from gnc.guidance.problem import trajectory_cost
from gnc.guidance.records import make_result
from gnc.guidance.thrust_schedule import ThrustSchedule

__all__ = ["EngineAwareGuidance", "choose_windows", "held_nodes", "switch_in_hold", "COST_TIE"]

#: two candidate plans whose costs differ by less than this (relative) are tied: the heavier one wins
COST_TIE = 1.0e-3
#: a re-plan whose cost exceeds the active plan's remaining cost (its warm start) by more than this fraction
#: is a regression: the flight software keeps the active plan (guidance_task: rejected as ``regress``)
REGRESS_TOL = 0.2
#: a re-plan's first nodes (within the hold: its release latency) keep the previous plan's thrust magnitude
#: within this fraction -- the vehicle flies that plan until the new one is released
HOLD_BAND = 0.05
#: a candidate coast must last this factor times coast_min_s at the relaxed plan's node spacing (the solve with
#: the explicit window moves the time of flight a little)
COAST_LENGTH_MARGIN = 1.1
#: a relaxed plan whose thrust is within this fraction of the floor on every node is flown lit throughout as is
FLOOR_TOL = 1.0e-3
#: re-plan in one solve with the active plan's coasts while the engine's state is unchanged (else: search every
#: request).  Off: measured on the deterministic flights it cut the nominal's SCvx solves 22 -> 10 and Monte
#: Carlo CPU per run by ~40 %, landings kept (all 4 Fig. 7 flights, 3 dispersed runs), but the nominal then never
#: searches again from its first single-burn plan: it flies one burn (1 ignition, m_f 7502 vs 7471 kg) with the
#: engine 6.5 s at its floor above the plan, and test_failed_relight_... loses its relight (commit body).
REUSE_WINDOWS = False
#: a node of the active plan is one of its coasts when its thrust is under this fraction of the floor (a coast
#: flies T ~ 0; a node at the floor may sit ~0.3 % under it, the lossless gap): EngineAwareGuidance.active_schedule
COAST_DETECT = 0.5


#: status of the result of a request not solved (:func:`switch_in_hold`: no plan, the reason in ``engine_plan``)
NOT_SOLVED = "not-solved"
#: time step of the prediction of switch_in_hold (s)
SWITCH_DT_S = 0.05


def switch_in_hold(T_n, floor_n, sigma_s: float, engine) -> str:
    """Why the engine will not be in ``engine``'s state at the release of a re-plan, or ``""``: the warm start
    ``T_n`` (N, per node over ``sigma_s``: the active plan, flown until the release) shuts the lit engine down
    within ``engine.hold_s`` (under ``engine.off_fraction`` of the floor ``floor_n``) for a coast of at least
    ``coast_min_s`` (until it is back over ``on_fraction``), or relights the engine that is off
    (over ``on_fraction`` within ``hold_s + relight_lead_s``) -- the thresholds of
    :meth:`gnc.control.engine_switch.IgnitionManager.decide`, carried by the engine state.

    A schedule solved from the state at the request then plans the hold's nodes lit where the engine is off
    (or the reverse) and counts a coast or an ignition that the active plan spends first: SCVxTime2 with the
    warm re-plan rules (``Guidance.warm_radius_from_step``) relit at the release of such a plan, its last
    ignition, and flew the plan's 17 s coast lit at the floor.  Guarded by
    ``tests/unit/flight_sw/test_engine_plan.py``."""
    T_n, floor_n = np.asarray(T_n, dtype=float), np.asarray(floor_n, dtype=float)
    K = len(T_n)
    t_n = np.linspace(0.0, float(sigma_s), K)
    t = np.arange(0.0, float(sigma_s) + 0.5 * SWITCH_DT_S, SWITCH_DT_S)
    ratio = np.interp(t, t_n, T_n) / np.maximum(np.interp(t, t_n, floor_n), 1e-9)
    hold = float(engine.hold_s)
    if engine.lit:
        if not engine.coast_allowed:
            return ""
        off = np.flatnonzero((ratio < engine.off_fraction) & (t <= hold + 1e-9))
        if off.size == 0:
            return ""
        a = int(off[0])
        back = np.flatnonzero(ratio[a:] >= engine.on_fraction)        # the coast ahead (controller: planned_coast_s)
        coast_s = (float(t[a + back[0]]) if back.size else float(t[-1])) - float(t[a])
        if coast_s < engine.coast_min_s:
            return ""
        return f"the active plan shuts the engine down {t[a]:.2f} s after the request (hold {hold:.2f} s)"
    on = np.flatnonzero((ratio >= engine.on_fraction) & (t <= hold + engine.relight_lead_s + 1e-9))
    if on.size == 0:
        return ""
    return f"the active plan relights the engine {t[on[0]]:.2f} s after the request (hold {hold:.2f} s)"


def held_nodes(hold_s: float, sigma_s: float, K: int) -> int:
    """Number of leading nodes within ``hold_s`` of the plan's start (node 0 always), for a flight of
    ``sigma_s`` on ``K`` uniform nodes."""
    dt = sigma_s / (K - 1)
    return int(min(K, math.floor(hold_s / dt + 1e-9) + 1))


def choose_windows(T_n, floor_n, sigma_s: float, engine, k_held: int) -> list[tuple[int, int]]:
    """Coast windows ``[(a, b), ...]`` (node indices, ``b`` exclusive) the engine can fly, from a relaxed
    plan's thrust magnitudes ``T_n`` and floors ``floor_n`` (N) per node.

    Candidates are the runs of nodes below the floor; while lit they start after the ``k_held`` nodes the
    engine must burn on, while off the run from node 0 is the present coast and always kept.  A window
    lasts at least ``COAST_LENGTH_MARGIN * coast_min_s``, ends at least two nodes before the last (the landing
    burn), and is separated from the next one by a burn of at least ``min_burn_s`` plus a node; of those,
    at most ``engine.coasts_max``, the largest propellant saving ``sum (floor - T) dt`` first.
    """
    K = len(T_n)
    dt = sigma_s / (K - 1)
    below = np.asarray(T_n) < np.asarray(floor_n)
    if not engine.lit:
        below[:k_held] = True
    runs, a = [], None
    for k in range(K):
        if below[k] and a is None:
            a = k
        elif not below[k] and a is not None:
            runs.append((a, k))
            a = None
    if a is not None:
        runs.append((a, K))
    mandatory = None
    cands = []
    for a, b in runs:
        b = min(b, K - 2)
        if not engine.lit and a == 0:
            mandatory = (0, max(b, k_held))
            continue
        if engine.lit:
            a = max(a, k_held)
        if b - a < 1 or (b - a) * dt < COAST_LENGTH_MARGIN * engine.coast_min_s:
            continue
        saving = float(np.sum(np.asarray(floor_n)[a:b] - np.asarray(T_n)[a:b]) * dt)
        cands.append((saving, a, b))
    chosen = [mandatory] if mandatory is not None else []
    gap = engine.min_burn_s + dt
    for _saving, a, b in sorted(cands, reverse=True):
        if len(chosen) >= engine.coasts_max:
            break
        if all(a - b2 >= 1 and (a - b2) * dt >= gap or a2 - b >= 1 and (a2 - b) * dt >= gap for a2, b2 in chosen):
            chosen.append((a, b))
    return sorted(chosen)


def lifted_reference(problem, reference, schedule: ThrustSchedule):
    """The warm start ``(X, U, sigma)`` with the thrust of its lit nodes raised to the floor along its own
    direction (along ``+x_B`` where it is nearly zero): Eq. 18 is linearised about the reference's thrust
    direction, which a coast's ``T ~ 0`` does not define.  (Also lowering the thrust of nodes over the
    schedule's upper bounds -- coasts, the hold band -- made the replayed warm subproblems feasible at small
    trust radii but the closed-loop flights worse: SCVxTime2 landed 16 m off; not done.)"""
    X, U, sigma = np.array(reference[0], dtype=float), np.array(reference[1], dtype=float), float(reference[2])
    floor = schedule.floor_n(problem, X)
    n = np.linalg.norm(U, axis=1)
    for k in np.flatnonzero((schedule.lit > 0) & (n < floor)):
        d = U[k] / n[k] if n[k] > 1e-2 * floor[k] and U[k, 0] > 0.0 else np.array([1.0, 0.0, 0.0])
        U[k] = floor[k] * d
    return X, U, sigma


class EngineAwareGuidance:
    """The SCvx solver (``inner``) solved inside the engine's mode sequence (module docstring)."""

    def __init__(self, inner):
        self.inner = inner
        self.engine = None            # gnc.control.engine_switch.EngineState of the next request, or None
        self.last_choice: dict = {}
        self._band = None             # (nodes, previous plan's |T|) kept by this request's schedules
        self._explored = None         # engine_signature of the last request that searched the windows

    @property
    def problem(self):
        return self.inner.problem

    def __getattr__(self, name):      # the rest of the solver's interface (cax_function, algorithm, ...)
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def solve(self, x0, q0_fixed=False, reference=None, budget_s=None, **kw):
        """The plan for ``self.engine`` (module docstring); the arguments are ``SCvxGuidance.solve``'s."""
        r = self._plan(x0, q0_fixed, reference, budget_s, kw)
        info = getattr(r, "engine_plan", None)
        if reference is not None and info is not None and _usable(r):
            pr = self.problem
            cost = trajectory_cost(pr, r.X, r.U, r.sigma_s, r.Gamma)
            inc = trajectory_cost(pr, np.asarray(reference[0]), np.asarray(reference[1]), float(reference[2]))
            if cost > inc + REGRESS_TOL * abs(inc):
                info["regress"] = f"cost {cost:.4g} against the active plan's {inc:.4g}"
        return r

    def _plan(self, x0, q0_fixed, reference, budget_s, kw):
        st, pr = self.engine, self.problem
        t0 = time.perf_counter()
        budget = math.inf if budget_s is None else float(budget_s)
        if st is None or (not st.lit and st.coasts_max == 0):
            return self._solve(None, x0, q0_fixed, reference, budget_s, kw, {"rule": "no engine state"})
        K = pr.K
        self._band = None
        if reference is not None:
            self._band = (held_nodes(st.hold_s, float(reference[2]), K), np.linalg.norm(reference[1], axis=1))
        if st.lit and not st.coast_allowed:
            return self._solve(ThrustSchedule.lit_throughout(K), x0, q0_fixed, reference, budget_s, kw,
                               {"rule": "lit, no relight left: the floor on every node"})
        sigma0 = float(reference[2]) if reference is not None else pr.scenario.tof_guess_s
        if reference is not None:
            why = switch_in_hold(self._band[1], ThrustSchedule.lit_throughout(K).floor_n(pr, reference[0]), sigma0, st)
            if why:               # the worker rejects it (guidance_task: engine-switch), the active plan stays
                self.last_choice = {"rule": "engine switch in the hold", "chosen": "none", "engine_switch": why}
                return self._tag(make_result(pr, NOT_SOLVED, why, None, [], time.perf_counter(), math.nan, {},
                                             pr.settings.algorithm), None, self.last_choice)
        k0 = held_nodes(st.hold_s, sigma0, K)
        if REUSE_WINDOWS and reference is not None and engine_signature(st) == self._explored:
            kept = self._solve(self.active_schedule(reference, k0), x0, q0_fixed, reference, budget_s, kw,
                               {"rule": "engine unchanged: the active plan's windows kept"})
            if _usable(kept):
                return kept
        self._explored = None
        relaxed = self._held(K, k0, st.lit)
        r1 = self._solve(relaxed, x0, q0_fixed, reference, budget_s, kw, {})
        if not _usable(r1):
            return self._tag(r1, relaxed, {"rule": "relaxed plan not converged", "chosen": relaxed.describe()})
        self._explored = engine_signature(st)
        k1 = held_nodes(st.hold_s, r1.sigma_s, K)
        T1 = np.linalg.norm(r1.U, axis=1) if r1.Gamma is None else r1.Gamma
        floor1 = ThrustSchedule.lit_throughout(K).floor_n(pr, r1.X)
        windows = choose_windows(T1, floor1, r1.sigma_s, st, k1)
        info = {"rule": "lit, coast allowed" if st.lit else "off: coast, then relight"}
        if st.lit and not windows and bool(np.all(T1 >= floor1 * (1.0 - FLOOR_TOL))):
            # the relaxation's optimum is lit at or above the floor everywhere: it is the single burn's too
            info["chosen"] = ThrustSchedule.lit_throughout(K).describe() + " (the relaxed plan)"
            return self._tag(r1, ThrustSchedule.lit_throughout(K), info)
        cands = ([ThrustSchedule.burns_and_coasts(K, windows)] if windows else []) + \
                ([ThrustSchedule.lit_throughout(K)] if st.lit else [])
        tried, best = [], None
        ref = (r1.X, r1.U, r1.sigma_s)
        for sch in cands:
            left = budget - (time.perf_counter() - t0)
            if left <= 0:
                break
            r = self._solve(sch, x0, q0_fixed, ref, left if budget_s is not None else None, kw, {})
            cost = trajectory_cost(pr, r.X, r.U, r.sigma_s, r.Gamma) if _usable(r) else math.inf
            tried.append({"schedule": sch.describe(), "status": r.status, "cost": cost,
                          "final_mass_kg": r.final_mass_kg if _usable(r) else math.nan})
            if _usable(r) and (best is None or _better(cost, r, best[0], best[1])):
                best = (cost, r, sch)
        info["candidates"] = tried
        if best is None:
            info["chosen"] = relaxed.describe() + " (relaxed: no explicit candidate converged)"
            return self._tag(r1, relaxed, info)
        info["chosen"] = best[2].describe()
        return self._tag(best[1], best[2], info)

    def active_schedule(self, reference, k_held: int) -> ThrustSchedule:
        """The schedule of the warm start (the active plan, shifted onto the new nodes): its coasts (thrust
        under ``COAST_DETECT`` times the floor) that the engine can still fly (:func:`choose_windows`), lit
        elsewhere -- the previous request's choice, re-used without the search's relaxed and candidate solves.

        (Runs where the active plan's floor binds are *not* taken as coasts: measured on the Monte Carlo
        dispersions, that guess gave re-plans rejected as regressions and a 100 m miss.)"""
        pr, st = self.problem, self.engine
        X, U, sigma = np.asarray(reference[0], float), np.asarray(reference[1], float), float(reference[2])
        K = pr.K
        floor = ThrustSchedule.lit_throughout(K).floor_n(pr, X)
        windows = choose_windows(np.linalg.norm(U, axis=1) / COAST_DETECT, floor, sigma, st, k_held)
        return ThrustSchedule.burns_and_coasts(K, windows) if windows else ThrustSchedule.lit_throughout(K)

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _held(K: int, k0: int, lit: bool) -> ThrustSchedule:
        """The relaxed schedule: the present state (lit or coasting) on the first ``k0`` nodes, free after."""
        on, off = np.zeros(K), np.zeros(K)
        (on if lit else off)[:k0] = 1.0
        return ThrustSchedule(on, off)

    def _solve(self, schedule, x0, q0_fixed, reference, budget_s, kw, info):
        """One solve of the inner solver with ``schedule`` (held to the previous plan's thrust on its first
        nodes) passed to that solve alone -- the shared problem is not modified."""
        if schedule is not None and self._band is not None:
            schedule = schedule.hold(*self._band, HOLD_BAND)
        if schedule is not None and reference is not None:
            reference = lifted_reference(self.problem, reference, schedule)
        r = self.inner.solve(x0, q0_fixed, reference=reference, budget_s=budget_s, thrust_schedule=schedule, **kw)
        return self._tag(r, schedule, info) if info else r

    def _tag(self, result, schedule, info):
        """The schedule the result was solved with onto it (``result.thrust_schedule``: the plan store's
        acceptance checks and the asynchronous worker's parent) and the choice (``result.engine_plan``)."""
        if schedule is not None and self._band is not None:
            schedule = schedule.hold(*self._band, HOLD_BAND)
        info.setdefault("chosen", "paper bounds" if schedule is None else schedule.describe())
        self.last_choice = info
        try:
            result.thrust_schedule = schedule
            result.engine_plan = info
        except AttributeError:        # a result type without attributes (a test double)
            pass
        return result


def engine_signature(st) -> tuple:
    """What of the engine's state decides the candidate schedules: lit or not, and the coasts left."""
    return (bool(st.lit), int(st.coasts_max))


def _usable(r) -> bool:
    return getattr(r, "status", "") == "converged" and bool(np.all(np.isfinite(r.X))) and bool(
        np.all(np.isfinite(r.U)))


def _better(cost: float, r, best_cost: float, best) -> bool:
    """Lower cost wins; within ``COST_TIE`` (relative) the heavier final mass."""
    tie = abs(cost - best_cost) <= COST_TIE * max(abs(best_cost), 1e-9)
    return r.final_mass_kg > best.final_mass_kg if tie else cost < best_cost
