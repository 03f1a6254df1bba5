"""3-DoF lossless-convexification (LCvx) landing planner: minimum fuel and minimum landing error.

Acikmese & Ploen 2007 (lossless thrust bounds, log-mass variables), Blackmore, Acikmese & Scharf 2010
(minimum landing error: first the landing point nearest to the target, then minimum fuel to it).  One convex
SOCP per final time (:mod:`.lcvx_socp`, Clarabel only, assembled in sparse form); the final time is found by a
bracketed golden-section search, one Clarabel solver per structure re-used (``update``) across the search.

Drag (Eq. 15), gravity (Eq. 3), the thrust floor and the back-pressure flow (Eq. 1) are *evaluated on the
previous iterate* (:mod:`.lcvx_model`): the first SOCP sees them on the straight-line guess, then

1. a search of t_f (bracket, then parabolic steps safeguarded by golden section) whose every evaluation is
   one solve with the terms of the nearest t_f solved so far and one re-solve with its own terms;
2. re-solves at the optimum until the terms move by less than ``tol_w`` (m/s^2) -- the fixed point.

:func:`solve_lcvx` reports the number of solves and the re-integration defects of the plan through the exact
point-mass dynamics; :func:`initial_guess_6dof` turns a plan into the 6-DoF guidance's state/control layout.
Bad input never raises: the solution's status says ``invalid-input`` with the reason.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from gnc.guidance.lcvx_model import (LcvxProblem, evaluate_reference, initial_state_vector, point_mass_defects,
                                     straight_line_reference)
from gnc.guidance.lcvx_guess import initial_guess_6dof, lcvx_reference
from gnc.guidance.lcvx_search import FIXED_POINT_MAX, Planner

__all__ = ["LcvxProblem", "LcvxSolution", "solve_lcvx", "solve_at_tf", "initial_guess_6dof", "lcvx_reference",
           "problem_from_guidance", "OBJECTIVES", "STATUSES"]

OBJECTIVES = ("fuel", "landing-error")
#: converged: a self-consistent plan (fixed point settled); unsettled: a plan whose linearised drag did not
#: settle (returned, not to be flown); infeasible: no t_f admits a plan; invalid-input: see the message
STATUSES = ("converged", "unsettled", "infeasible", "invalid-input")
#: relative re-integration defects (position / L, velocity / V, mass / m0) under which a plan whose drag terms
#: still move between iterates counts as converged (its dynamics are met; defects_within_tolerance)
DEFECT_TOL = (1e-4, 1e-3, 1e-4)


@dataclass
class LcvxSolution:
    """A 3-DoF plan on K nodes (SI, inertial frame) and how it was found."""
    status: str
    message: str
    objective: str
    t: np.ndarray = field(repr=False)          # (K,) s
    r_I: np.ndarray = field(repr=False)        # (K, 3) m
    v_I: np.ndarray = field(repr=False)        # (K, 3) m/s
    m: np.ndarray = field(repr=False)          # (K,) kg
    T_I: np.ndarray = field(repr=False)        # (K, 3) net thrust, inertial, N
    Gamma: np.ndarray = field(repr=False)      # (K,) lossless slack, N (>= |T_I|)
    t_f: float = float("nan")
    target_m: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)
    reachable: bool | None = None              # landing-error objective: the target itself is reachable
    solve_time_s: float = 0.0                  # wall time of the whole search (all SOCPs and the bookkeeping)
    socp_times_s: list = field(default_factory=list, repr=False)
    n_solves: int = 0
    drag_change_m_s2: float = float("nan")     # last fixed-point change of gravity + drag (m/s^2)
    defects: dict = field(default_factory=dict)  # point-mass re-integration defects of the plan
    aoa_slack_m_s2: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)  # soft AoA cone, (K,)

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def landing_point_m(self) -> np.ndarray:
        return self.r_I[-1].copy() if self.r_I.size else np.full(3, np.nan)

    @property
    def landing_error_m(self) -> float:
        if not self.r_I.size:
            return float("nan")
        return float(np.linalg.norm(self.r_I[-1, 1:] - self.target_m[1:]))

    @property
    def final_mass_kg(self) -> float:
        return float(self.m[-1]) if self.m.size else float("nan")

    @property
    def lossless_gap_n(self) -> float:
        return float(np.max(self.Gamma - np.linalg.norm(self.T_I, axis=1))) if self.m.size else float("nan")

    def summary(self) -> dict:
        num = (lambda x: float(x) if x is not None and np.isfinite(x) else None)
        return {"planner": "lcvx", "objective": self.objective, "status": self.status, "message": self.message,
                "converged": self.converged, "nodes": int(self.t.size), "tof_s": num(self.t_f),
                "final_mass_kg": num(self.final_mass_kg), "n_solves": self.n_solves,
                "solve_time_ms": 1e3 * self.solve_time_s,
                "socp_time_ms_median": 1e3 * float(np.median(self.socp_times_s)) if self.socp_times_s else None,
                "landing_point_m": [num(x) for x in self.landing_point_m], "landing_error_m": num(self.landing_error_m),
                "reachable": self.reachable, "lossless_gap_n": num(self.lossless_gap_n),
                "drag_change_m_s2": num(self.drag_change_m_s2),
                "aoa_slack_max_m_s2": num(self.aoa_slack_m_s2.max()) if self.aoa_slack_m_s2.size else None,
                "defects": {k: num(v) for k, v in self.defects.items()}}


def problem_from_guidance(problem, x0=None, K: int | None = None, aoa: bool = False,
                          aoa_penalty: float = 0.0) -> LcvxProblem:
    """The 3-DoF problem of a :class:`gnc.guidance.problem.GuidanceProblem` from state ``x0``.

    Parameters
    ----------
    problem : GuidanceProblem
        Same vehicle limits, on-board model, boundary conditions and thrust-floor setting.
    x0 : ndarray (14,), optional
        6-DoF state (default the scenario's initial state).  K : nodes (default the problem's).
    aoa : bool
        Impose the scenario's angle-of-attack limit (Eq. 10) on the thrust direction: a cone of half-angle
        alpha_max + gimbal_max (the body within alpha_max of -v, the thrust within the gimbal of the body,
        Eq. 11) about -v_ref where the reference's Q exceeds Q_max.  With alpha_max alone (5 deg above 3 kPa)
        15 of the 49 default envelope points had no feasible t_f.  The
        planner then starts from the plan without it and keeps a node's trigger once set (the trigger set
        otherwise cycled 13 -> 20 -> 25 nodes into infeasibility on Table 2; test_lcvx_aoa).
    aoa_penalty : float
        With ``aoa``: 0 the cone is hard; > 0 it is soft, this exact-penalty weight on its slack
        (:mod:`.lcvx_socp`; the flight software's plans, which keep the throttle floor, :mod:`flight_sw.fallback`).

    Returns
    -------
    LcvxProblem
    """
    if x0 is None:
        x0 = problem.initial_state()[0]
    r0, v0, m0 = initial_state_vector(x0)
    v, sc, s = problem.vehicle, problem.scenario, problem.settings
    return LcvxProblem(
        r0_m=tuple(r0), v0_m_s=tuple(v0), m0_kg=m0, rf_m=tuple(sc.final.r_I_m), vf_m_s=tuple(sc.final.v_I_m_s),
        m_dry_kg=v.mass.dry_mass_kg, m_wet_kg=v.mass.wet_mass_kg, thrust_max_n=v.engine.thrust_max_n,
        thrust_min_n=v.engine.thrust_min_n,
        thrust_vac_min_n=v.engine.thrust_vac_min_n if s.throttle_floor else 0.0,
        tilt_max_rad=math.radians(v.limits.tilt_max_deg), final_tilt_max_rad=math.radians(v.engine.gimbal_max_deg),
        glide_slope_rad=math.radians(sc.glide_slope_deg), c_ax=v.aero.c_ax, params=problem.params.copy(),
        K=int(K or problem.K), tf_guess_s=sc.tof_guess_s, tf_min_s=s.sigma_min_s, tf_max_s=s.sigma_max_s,
        q_max_pa=sc.q_max_pa if aoa else 0.0, alpha_max_rad=math.radians(sc.alpha_max_deg + v.engine.gimbal_max_deg) if aoa else math.pi,
        aoa_penalty=float(aoa_penalty) if aoa else 0.0)


LcvxProblem.from_guidance_problem = staticmethod(problem_from_guidance)


def _empty_solution(status, message, objective, prob: LcvxProblem | None, n=0, t0=None) -> LcvxSolution:
    e3, e1 = np.zeros((0, 3)), np.zeros(0)
    target = np.asarray(prob.rf_m, float) if prob is not None else np.zeros(3)
    return LcvxSolution(status, message, objective, e1, e3, e3, e1, e3, e1, target_m=target, n_solves=n,
                        solve_time_s=(time.perf_counter() - t0) if t0 else 0.0)


def solve_lcvx(prob: LcvxProblem, objective: str = "fuel", K: int | None = None, tol_w: float = 1e-2) -> LcvxSolution:
    """Plan a landing.

    Parameters
    ----------
    prob : LcvxProblem
        The problem (e.g. :func:`problem_from_guidance`).
    objective : {"fuel", "landing-error"}
        ``fuel``: minimum propellant to the target.  ``landing-error``: Blackmore et al. 2010 -- the landing
        point nearest to the target over all t_f, then minimum propellant to it (the target when reachable).
    K : int, optional
        Number of nodes (default ``prob.K``).
    tol_w : float
        Fixed-point tolerance on the gravity + drag terms evaluated on the previous iterate (m/s^2).

    Returns
    -------
    LcvxSolution
        ``status`` one of :data:`STATUSES`; never raises on bad input.
    """
    t0 = time.perf_counter()
    if objective not in OBJECTIVES:
        return _empty_solution("invalid-input", f"objective: expected one of {OBJECTIVES}, got {objective!r}",
                               str(objective), None)
    try:
        if K is not None:
            prob = prob.with_(K=int(K))
        why = prob.check()
    except (TypeError, ValueError) as exc:
        why = f"malformed problem: {exc}"
    if why:
        return _empty_solution("invalid-input", why, objective, None if not isinstance(prob, LcvxProblem) else prob)
    pl = Planner(prob)
    ref, t_first, _n = _starting_reference(pl, prob, objective, tol_w)
    reachable, free, d_max, message, t_start = None, False, 0.0, "", t_first
    if objective == "landing-error":
        # Blackmore's first problem lands on the target whenever it is reachable, and its second is then the
        # minimum-fuel problem to it: try that first, it decides the common case in one search
        sol = _fuel_plan(pl, prob, ref, False, 0.0, t_first, tol_w, objective, "", True, t0)
        if sol.converged:
            return sol
        d_tol = max(1e-6 * pl.socp[True].sc.L, 0.05)       # the target itself counts as reached (m)
        t_b, d_b, res_b, ref = pl.search(ref, True, "landing-error", stop_below=d_tol)
        if res_b is not None:
            d_b, res_b, ref, change = pl.fixed_point(t_b, ref, True, "landing-error", 0.0, FIXED_POINT_MAX, tol_w)
            if res_b.feasible and d_b > d_tol:     # the terms moved: search again from the fixed point's terms
                t2, d2, res2, ref2 = pl.search(ref, True, "landing-error", t_start=t_b, stop_below=d_tol)
                if res2 is not None and d2 < d_b:
                    t_b, d_b, res_b, ref = t2, d2, res2, ref2
        if res_b is None or not res_b.feasible:
            return _no_plan(pl, prob, objective, "no landing possible at any final time in "
                            f"[{prob.tf_min_s:g}, {prob.tf_max_s:g}] s (fuel, thrust or glide slope)", t0)
        d_b = pl.distance_m(res_b)                 # the cost without the soft AoA cone's penalty
        reachable = bool(d_b <= d_tol)
        if not reachable:
            free, d_max = True, d_b * (1 + 1e-4) + 1e-3
            message = f"target out of reach: nearest landing point {d_b:.1f} m from it"
        t_start = t_b
    return _fuel_plan(pl, prob, ref, free, d_max, t_start, tol_w, objective, message, reachable, t0)


def _fuel_plan(pl, prob, ref, free, d_max, t_start, tol_w, objective, message, reachable, t0) -> LcvxSolution:
    """Minimum fuel to the target (``free`` False) or to within ``d_max`` of it: search, then fixed point."""
    t_b, cost, res_b, ref = pl.search(ref, free, "fuel", d_max, t_start=t_start)
    if res_b is None:
        return _no_plan(pl, prob, objective, "no feasible final time" + (f" ({message})" if message else ""), t0)
    cost, res, ref, change = pl.fixed_point(t_b, ref, free, "fuel", d_max, FIXED_POINT_MAX, tol_w)
    status = "converged"
    if not res.feasible:
        res, change, status = res_b, math.inf, "unsettled"
        message = (message + "; " if message else "") + f"fixed point infeasible at t_f = {t_b:.2f} s"
    elif change >= 10 * tol_w:
        status = "unsettled"
        message = (message + "; " if message else "") + f"drag fixed point not settled ({change:.2g} m/s^2)"
    sol = _package(pl, prob, objective, res, free, status, message or "ok", reachable, change, t0)
    if status == "unsettled" and res is not res_b and defects_within_tolerance(prob, sol.defects):
        sol.status = "converged"    # the terms still move, but the plan is consistent with the dynamics
        sol.message += " (plan within the defect tolerance)"
    return sol


def defects_within_tolerance(prob: LcvxProblem, defects: dict) -> bool:
    """Re-integration defects under :data:`DEFECT_TOL` times the problem's own scales (distance to go L, the
    larger of the initial speed and L / t_guess V, initial mass): for Table 2 2.9 m, 1.3 m/s, 1.4 kg."""
    from gnc.guidance.lcvx_socp import Scales
    sc = Scales.for_problem(prob)
    tol_r, tol_v, tol_m = DEFECT_TOL
    return bool(defects) and (defects["position_m"] <= tol_r * sc.L and defects["velocity_m_s"] <= tol_v * sc.V
                              and defects["mass_kg"] <= tol_m * prob.m0_kg)


def _starting_reference(pl: Planner, prob: LcvxProblem, objective, tol_w):
    """``(reference, t_f to start at, solves spent)``: drag evaluated on the straight line; with the
    angle-of-attack cone, the plan without it (the straight line's constant velocity direction is no place to
    centre a 15-degree cone: the first SOCPs are infeasible at every t_f, test_lcvx_aoa)."""
    ref = evaluate_reference(prob, *straight_line_reference(prob)).evaluated_only()
    if not prob.aoa_enabled:
        return ref, None, 0
    free = prob.with_(q_max_pa=0.0)
    base = solve_lcvx(free, objective, tol_w=tol_w)
    pl.times.extend(base.socp_times_s)
    if base.r_I.size == 0:
        return ref, None, base.n_solves
    return (pl.evaluate(base.r_I, base.v_I, base.m, base.T_I / base.m[:, None], base.Gamma / base.m, t_f=base.t_f),
            base.t_f, base.n_solves)


def solve_at_tf(prob: LcvxProblem, t_f: float, objective: str = "fuel", tol_w: float = 1e-2,
                iters: int = FIXED_POINT_MAX) -> LcvxSolution:
    """The SOCP at a fixed final time ``t_f``, its linearised terms iterated to a fixed point from the
    straight-line reference (the function the t_f search minimises; tests use it as a grid oracle).

    Parameters
    ----------
    prob : LcvxProblem
    t_f : float
        Final time (s).
    objective : {"fuel", "landing-error"}
        ``landing-error`` uses the free-landing structure (distance to the target minimised).

    Returns
    -------
    LcvxSolution
        ``infeasible`` when the SOCP has no solution at this t_f.
    """
    t0 = time.perf_counter()
    why = prob.check() if objective in OBJECTIVES else f"objective: expected one of {OBJECTIVES}"
    if why:
        return _empty_solution("invalid-input", why, str(objective), prob)
    pl = Planner(prob)
    free = objective == "landing-error"
    ref = evaluate_reference(prob, *straight_line_reference(prob)).evaluated_only()
    _c, res, _ref, change = pl.fixed_point(float(t_f), ref, free, objective, 0.0, iters, tol_w)
    if not res.feasible:
        return _no_plan(pl, prob, objective, f"SOCP {res.status} at t_f = {t_f:g} s", t0)
    return _package(pl, prob, objective, res, free, "converged", "ok", None, change, t0)


def _no_plan(pl: Planner, prob, objective, why, t0) -> LcvxSolution:
    sol = _empty_solution("infeasible", why, objective, prob, len(pl.times), t0)
    sol.socp_times_s = list(pl.times)
    return sol


def _package(pl: Planner, prob, objective, res, free, status, message, reachable, change, t0) -> LcvxSolution:
    r, v, m, u, s = pl.trajectory(res, free)
    t = np.linspace(0.0, res.t_f, prob.K)
    sol = LcvxSolution(status, message, objective, t, r, v, m, m[:, None] * u, m * s, t_f=res.t_f,
                       target_m=np.asarray(prob.rf_m, float), reachable=reachable, n_solves=len(pl.times),
                       socp_times_s=list(pl.times), drag_change_m_s2=change, aoa_slack_m_s2=pl.aoa_slack(res, free))
    sol.defects = point_mass_defects(prob, t, r, v, m, u)
    sol.solve_time_s = time.perf_counter() - t0
    return sol
