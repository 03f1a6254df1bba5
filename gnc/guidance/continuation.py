"""Continuation on the trigger of the angle-of-attack constraint (Eq. 10) for cold solves.

Where the start is already above ``Q_max`` (the flight software's 5 deg above 3 kPa against a re-entry at
30-70 kPa), Eq. 10 binds from the first node and a cold solve from the straight-line guess crawls: the
product form's trigger (Eq. 17) switches nodes on and off between iterates and the step stays at the minimum
radius with virtual control near 1e-3 to the iteration cap.  When that direct solve fails, the continuation
solves the same problem with the trigger first at the start's own dynamic pressure ``Q(x0)`` (few nodes
bound), then ``x stc_continuation_ratio`` per stage down to the scenario's ``Q_max``, each stage warm-started
from the plan of the one before, so every stage starts near a plan that already satisfies most of its AoA
bounds.  Its stages use the second-order correction (:mod:`.correction`) in the paper loop as well: at the
minimum radius the re-integrated defects, quadratic in the step and priced at w_nu = 1e5 (weight set 2),
eat half the predicted gain and the loop crawls (rho ~ 0.47).  And the virtual control is priced at least
``RESCUE_NU_OVER_STC`` times the AoA buffer: in the rescue the dynamics are hard and Eq. 10 soft, so a start
from which Eq. 10 cannot be met with the dynamics ends on a dynamically feasible plan that exceeds alpha_max
(reported by the caller, e.g. ``rlv envelope``'s ``aoa_excess_deg``).  The final stage is the scenario's
problem itself.

A start under ``Q_max`` (the paper's Table 2: Q(x0) = 32.6 kPa, Q_max = 40 kPa) gets no stage: one solve, the
paper's loop unchanged.  The flight software builds its guidance without the rescue (``aoa_continuation`` in
``flight_sw/data/fsw.toml``: its rescued plans flew worse than its LCvx fallback).  Guarded by
``tests/unit/gnc/guidance/test_continuation.py``.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from gnc.guidance.problem import dynamic_pressure
from gnc.guidance.records import history_timing

__all__ = ["aoa_stages", "solve_continued"]

# a stage within this factor of Q_max is not worth its own solve: the final stage takes it
MERGE_FACTOR = 2.0
# in the rescue the dynamics are hard and Eq. 10 is the soft constraint: w_nu at least this times the AoA
# buffer's price (weight set 2's own ratio, 1e5 / 1e3; set 1's 1e3 / 1e3 stalls on plans with virtual control)
RESCUE_NU_OVER_STC = 100.0


def aoa_stages(problem, x0: np.ndarray) -> tuple[float, ...]:
    """Trigger levels (Pa) of the stages before the final one at ``Q_max``: ``Q(x0) r^j`` for ``j = 0, 1, ...``
    while above ``2 Q_max`` (``r = stc_continuation_ratio``); empty when continuation is off, Eq. 10 is off,
    or the start is not above ``2 Q_max``."""
    s, q_max = problem.settings, problem.scenario.q_max_pa
    r = s.stc_continuation_ratio
    if r <= 0.0 or not s.stc_enable or q_max <= 0.0:
        return ()
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (problem.final_state().size,) or not np.all(np.isfinite(x0)):
        return ()          # the solve itself reports the bad input
    q = float(dynamic_pressure(problem, x0[None, :])[0])
    stages = []
    while np.isfinite(q) and q > MERGE_FACTOR * q_max:
        stages.append(q)
        q *= r
    return tuple(stages)


def solve_continued(guidance, stages, x0, q0_fixed, budget_s, xf, thrust_schedule):
    """The cold solve at ``Q_max``; if it does not converge, the rescue: ``stages`` (:func:`aoa_stages`) then
    ``Q_max`` again, each stage from the last one's plan, with the second-order correction of
    :mod:`.correction` in the paper loop too and ``w_nu`` at least ``RESCUE_NU_OVER_STC`` times the AoA
    buffer's price (``GuidanceProblem.nu_weight_floor``, put back to 0 afterwards).

    A direct solve that converges is returned as it is (bit for bit the solve without continuation).  The
    wall-clock budget is shared; the result is the rescue's final plan if it converged, else the direct
    solve's, with the whole history either way (``iterations`` and ``timing_s`` count every stage) and a
    message that lists the stages.  A stage without a finite plan hands the next one a cold start.
    """
    t_start = time.perf_counter()
    pr = guidance.problem
    budget = pr.settings.time_budget_s if budget_s is None else budget_s
    q_final = pr.scenario.q_max_pa
    direct = guidance.solve_once(x0, q0_fixed, None, budget, xf, thrust_schedule)
    if direct.converged or direct.status in ("invalid-input", "budget-exceeded"):
        return direct
    history, parts = list(direct.history), [f"{q_final / 1e3:.3g} kPa {direct.iterations} it"]
    ref, res, res_q = None, None, None
    try:
        guidance.paper_second_order = True
        pr.nu_weight_floor = RESCUE_NU_OVER_STC * pr.settings.stc_buffer_weight
        for q in tuple(stages) + (q_final,):
            left = budget - (time.perf_counter() - t_start)
            if left <= 0.0:
                break
            guidance.q_max_pa = q
            res = guidance.solve_once(x0, q0_fixed, ref, left, xf, thrust_schedule)
            res_q = q
            history.extend(res.history)
            parts.append(f"{q / 1e3:.3g} kPa {res.iterations} it")
            finite = res.X.size and bool(np.all(np.isfinite(res.X)))
            ref = (res.X, res.U, res.sigma_s) if finite else None
    finally:
        guidance.q_max_pa, guidance.paper_second_order, pr.nu_weight_floor = q_final, False, 0.0
    best = res if res is not None and res.converged and res_q == q_final else direct
    timing = history_timing(history, t_start)
    return dataclasses.replace(best, iterations=len(history), history=history, timing_s=timing,
                               message=f"{best.message} (AoA continuation: {', '.join(parts)})")
