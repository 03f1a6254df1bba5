"""The t_f search of the LCvx planner (:mod:`gnc.guidance.lcvx`): counted, timed solves of the fixed-t_f SOCP
(:mod:`.lcvx_socp`, one Clarabel solver per structure re-used), the fixed point of the linearised drag at a
given t_f, and the scan / bracket / parabolic-golden search of t_f.
"""
from __future__ import annotations

import math

import numpy as np

from gnc.guidance.lcvx_model import LcvxProblem, Reference, defect_correction, evaluate_reference
from gnc.guidance.lcvx_socp import LcvxSocp, SocpResult

__all__ = ["Planner", "parabola_vertex", "GOLDEN", "FIXED_POINT_MAX", "SCAN", "SCAN_WIDE", "TOL_TF"]

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
FIXED_POINT_MAX = 8        # re-solves at the optimum, at most
SCAN = (0.6, 0.8, 1.0, 1.25, 1.6)    # first look at t_f around the guess (the fuel is not unimodal in t_f:
SCAN_WIDE = (0.4, 2.3, 3.2)          # a long and a short, drag-braked branch -- test_lcvx_search)
TOL_TF = 1e-2              # relative width of the final t_f bracket (the fuel is flat there: test_lcvx_search)


class Planner:
    """Solves of one problem: one SOCP (and one Clarabel solver) per structure, counted and timed."""

    def __init__(self, prob: LcvxProblem):
        self.prob = prob
        self.socp = {False: LcvxSocp(prob, False), True: LcvxSocp(prob, True)}
        self.times: list[float] = []
        self.aoa_on = np.zeros(prob.K, dtype=bool)
        self.correct = True          # defect correction of the discrete model (lcvx_model.defect_correction)

    def solve(self, t_f, ref, free, objective, d_max=0.0) -> tuple[float, SocpResult]:
        sp_ = self.socp[free]
        sp_.set_objective(objective)
        if objective == "landing-error":      # the distance itself is minimised: no bound on it
            d_max = 1e3 * sp_.sc.L
        res = sp_.solve(t_f, ref, d_max, self.prob.rf_m[1:])
        self.times.append(res.solve_time_s)
        if not res.feasible:
            return math.inf, res
        cost = float(sp_.c @ res.x)          # -z_N or d_hat, plus the soft AoA cone's penalty
        return (cost if objective == "fuel" else cost * sp_.sc.L), res

    def distance_m(self, res: SocpResult) -> float:
        """Landing point to target of a free-landing solution (m), without the AoA penalty of its cost."""
        sp_ = self.socp[True]
        return float(res.x[sp_.i_d] * sp_.sc.L)

    def aoa_slack(self, res: SocpResult, free: bool) -> np.ndarray:
        return self.socp[free].aoa_slack(res.x)

    def trajectory(self, res: SocpResult, free: bool):
        return self.socp[free].unpack(res.x)

    def reference(self, res: SocpResult, free: bool) -> Reference:
        return self.evaluate(*self.trajectory(res, free), t_f=res.t_f)

    def evaluate(self, r, v, m, u=None, sigma=None, t_f=None) -> Reference:
        """The terms on ``(r, v, m)`` -- with the plan's controls and t_f, the defect correction too; the
        angle-of-attack trigger of a hard cone is sticky over the planner's life (a node once triggered stays
        so: the trigger set cannot cycle into infeasibility, test_lcvx_aoa).  A soft cone cannot be infeasible:
        its trigger is the reference's own Q (sticky, an early iterate's high-Q nodes kept the cone on 29 of 30
        nodes down to the slow landing, where -v swung 5-30 deg between iterates and the fixed point never
        settled)."""
        ref = evaluate_reference(self.prob, r, v, m, self.aoa_on)
        if self.prob.aoa_enabled and self.prob.aoa_penalty <= 0.0:
            self.aoa_on |= ref.aoa_cos > -1.0
        if u is not None and self.correct:
            ref.correction = defect_correction(self.prob, ref, t_f, r, v, m, u, sigma)
        return ref

    def search(self, ref, free, objective, d_max=0.0, t_start=None, stop_below=-math.inf, tol_rel=TOL_TF):
        """Scan, bracket, then parabolic / golden-section search of t_f for the least cost (``inf`` where
        infeasible).  The scan (:data:`SCAN` times the start) picks the branch; the bracket is its neighbours.

        Each evaluation is a short fixed point: one solve with the exogenous terms of the nearest t_f solved so
        far, one re-solve with the terms of that solution (drag depends on t_f strongly enough that a reference
        from another t_f biases the comparison; after one re-solve the cost is within ~1e-4 of its fixed point,
        test_lcvx_search).  Returns ``(t_best, cost_best, res_best, ref_best)``; ``res_best`` is None when no
        t_f was feasible."""
        p = self.prob
        lo, hi = p.tf_min_s, p.tf_max_s
        memo: dict[float, tuple[float, SocpResult, Reference]] = {}

        def f(t):
            t = min(max(t, lo), hi)
            if t not in memo:
                feas = [s for s in memo if memo[s][1].feasible]
                r0 = memo[min(feas, key=lambda s: abs(s - t))][2] if feas else ref
                cost, res = self.solve(t, r0, free, objective, d_max)
                r1 = r0
                if res.feasible:
                    r1 = self.reference(res, free)
                    # infeasible with its own terms: the first plan leaned on drag it will not get -> infeasible
                    cost, res = self.solve(t, r1, free, objective, d_max)
                    if not res.feasible:
                        r1 = r0
                memo[t] = (cost, res, r1)
            return memo[t][0]

        def best():
            t = min(memo, key=lambda s: memo[s][0])
            ok = math.isfinite(memo[t][0])
            return t, memo[t][0], (memo[t][1] if ok else None), memo[t][2]

        t0 = min(max(t_start or p.tf_guess_s, lo), hi)
        grid = sorted({min(max(t0 * fac, lo), hi) for fac in SCAN})
        vals = [f(t) for t in grid]
        if not any(math.isfinite(v) for v in vals):      # nothing feasible near the guess: look wider
            for fac in SCAN_WIDE:
                if math.isfinite(f(t0 * fac)):
                    break
            else:
                return best()
            grid = sorted(memo)
            vals = [memo[t][0] for t in grid]
        i = int(np.argmin(vals))
        if vals[i] <= stop_below:
            return best()
        while i == 0 and grid[0] > lo:                   # the least cost at an edge of the scan: extend it
            grid.insert(0, max(grid[0] * SCAN[1], lo))
            vals.insert(0, f(grid[0]))
            i = 0 if vals[0] < vals[1] else 1
        while i == len(grid) - 1 and grid[-1] < hi:
            grid.append(min(grid[-1] / SCAN[1], hi))
            vals.append(f(grid[-1]))
            i = len(grid) - 1 if vals[-1] < vals[-2] else len(grid) - 2
        if i == 0 or i == len(grid) - 1 or vals[i] <= stop_below:
            return best()
        a, b, c = grid[i - 1], grid[i], grid[i + 1]
        while c - a > tol_rel * b:                  # parabolic step through (a, b, c), golden when it fails
            x = parabola_vertex(a, b, c, f(a), f(b), f(c))
            if not (a < x < c) or abs(x - b) < 0.25 * tol_rel * b:
                x = b + (1 - GOLDEN) * (c - b) if (c - b) > (b - a) else b - (1 - GOLDEN) * (b - a)
            if f(x) < f(b):
                a, b, c = (b, x, c) if x > b else (a, x, b)
            else:
                a, c = (a, x) if x > b else (x, c)
            if f(b) <= stop_below:
                break
        return best()

    def fixed_point(self, t_f, ref, free, objective, d_max, iters, tol_w, first=None):
        """Re-solve at ``t_f`` with the terms of the previous solution (``first``: the solve of ``ref`` at
        ``t_f`` if already done) until the plan's own terms differ from the ones it was planned with by less
        than ``tol_w``: ``(cost, res, ref, change)``.

        Where the change does not contract (a burn hopping between two nodes from one iterate to the next --
        a 2-cycle of near-equal plans), the next terms are evaluated on the mean of the last two plans."""
        cost, res = first if first is not None else self.solve(t_f, ref, free, objective, d_max)
        change, last, prev = math.inf, math.inf, None
        for _ in range(iters):
            if res is None or not res.feasible:
                break
            traj = self.trajectory(res, free)
            new = self.evaluate(*traj, t_f=t_f)
            change = float(np.max(np.abs(new.w - ref.w)))
            if change < tol_w:
                ref = new
                break
            if prev is not None and change > 0.5 * last:
                traj = tuple(0.5 * (a + b) for a, b in zip(traj, prev))
                new = self.evaluate(*traj, t_f=t_f)
            prev, last, ref = traj, change, new
            cost, res = self.solve(t_f, ref, free, objective, d_max)
        return cost, res, ref, change


def parabola_vertex(a, b, c, fa, fb, fc) -> float:
    """Abscissa of the vertex of the parabola through three points (nan if not a finite minimum)."""
    if not (math.isfinite(fa) and math.isfinite(fc)):
        return math.nan
    num = (b - a) ** 2 * (fb - fc) - (b - c) ** 2 * (fb - fa)
    den = (b - a) * (fb - fc) - (b - c) * (fb - fa)
    return b - 0.5 * num / den if den > 0 else math.nan
