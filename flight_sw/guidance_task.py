"""The guidance worker: asynchronous re-planning in simulated time.

Every guidance tick (0.1 Hz) the worker takes the measured state *at the request time*, warm-starts SCvx from
the stored plan (:func:`gnc.guidance.reference.warm_start`: shifted by the flown time, resampled, started at
the current state; attitude fixed, as in the paper after the first call), runs it with the wall-clock budget
(SCvx stops itself there: ``budget-exceeded``), and hands the result to the plan store's acceptance checks.

In simulated time the plan becomes usable only after its compute latency: ``latency = "measured"`` releases it
``L`` seconds (its measured wall time) after the request, ``"worst_case"`` after the configured
``worst_case_latency_s`` (deterministic; a solve that took longer is rejected as ``late``).  The plan's time
axis starts at the request time, so when it is released the vehicle is already ``L`` seconds into it.

Defined responses: one request in flight at a time (``busy``); no request in the last ``no_replan_last_s``
seconds of the active plan (``late-in-plan``); a guidance exception is caught, counted (``exception``) and
the previous plan stays in force.
"""
from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass
from typing import Callable

import numpy as np

from flight_sw.plan_store import PlanInfo, PlanStore
from gnc.guidance.reference import warm_start

__all__ = ["GuidanceWorker", "GuidanceJob"]


# budget_mode = "iterations": the solve is bounded by the guidance iteration cap, not by the wall clock
_NO_WALL_BUDGET_S = 1.0e6


@dataclass
class GuidanceJob:
    """One admitted request: everything the solve and the acceptance of its result need."""
    info: PlanInfo
    x_now: np.ndarray                 # (14,) the state at the request time
    q0_fixed: bool                    # attitude pinned (a re-plan) or free (the first plan)
    plan: tuple | None                # the active plan's (t, X, U) to warm-start from, or None (cold)
    elapsed_s: float | None           # request time - the active plan's t0
    latency_s: float | None           # release-latency override (the initial plan)
    budget_s: float                   # wall-clock budget of the acceptance check
    solve_budget_s: float             # budget passed to the solver (no wall budget in "iterations" mode)
    t_submit: float = 0.0             # clock() at the start of the solve


class GuidanceWorker:
    """Synchronous worker (SIL): :meth:`request` = :meth:`admit` + solve + :meth:`finish`.  An asynchronous
    worker (the HIL node's) reuses :meth:`admit`, :meth:`reference` and :meth:`finish` around its own transport."""

    def __init__(self, solver, params, budget_s: float, store: PlanStore, clock: Callable[[], float] = time.perf_counter):
        self.solver = solver                  # object with .solve(x0, q0_fixed, reference=, budget_s=) and .problem
        self.params = params                  # flight_sw.params.GuidanceParams
        self.budget_s = float(budget_s)
        self.store = store
        self.clock = clock
        self.requests = 0
        self.skipped = Counter()
        self.last_info: PlanInfo | None = None
        self.last_latency_s = 0.0
        self.max_latency_s = 0.0
        self.overruns = 0

    @property
    def K(self) -> int:
        return int(self.solver.problem.K)

    @property
    def busy(self) -> bool:
        """A job of this worker is still running (never, for the synchronous worker)."""
        return False

    @property
    def deterministic(self) -> bool:
        return getattr(self.params, "budget_mode", "wall") == "iterations"

    def request(self, t_req: float, x_now: np.ndarray, latency_s: float | None = None,
                budget_s: float | None = None) -> PlanInfo | None:
        """Plan from ``x_now`` (14, the state at ``t_req``); returns the plan's record or None if skipped.

        ``latency_s`` / ``budget_s`` override the configured release latency and wall-clock budget (the initial
        plan is computed before the burn, off the flight loop).
        """
        job = self.admit(t_req, x_now, latency_s, budget_s)
        if job is None:
            return None
        job.t_submit = self.clock()
        try:
            result = self.solver.solve(job.x_now, job.q0_fixed, reference=self.reference(job),
                                       budget_s=job.solve_budget_s)
        except Exception as exc:              # noqa: BLE001 -- a guidance failure must not stop the flight loop
            return self.fail(job, self.clock() - job.t_submit, f"exception: {type(exc).__name__}: {exc}")
        return self.finish(job, result, self.clock() - job.t_submit)

    # ------------------------------------------------------------------ the steps of one request
    def admit(self, t_req: float, x_now, latency_s: float | None = None,
              budget_s: float | None = None) -> GuidanceJob | None:
        """The defined skips (``busy``: a job running or a plan pending; ``late-in-plan``), else the job."""
        st = self.store
        if self.busy or st.has_pending:
            self.skipped["busy"] += 1
            return None
        if st.has_plan and st.remaining_s(t_req) < self.params.no_replan_last_s:
            self.skipped["late-in-plan"] += 1
            return None
        self.requests += 1
        budget = self.budget_s if budget_s is None else float(budget_s)
        plan = elapsed = None
        if st.has_plan:
            plan = st.active.plan_arrays()
            elapsed = t_req - st.active.t0_s
        return GuidanceJob(PlanInfo(request_t_s=float(t_req)), np.array(x_now, dtype=float), bool(st.has_plan),
                           plan, elapsed, latency_s, budget, _NO_WALL_BUDGET_S if self.deterministic else budget)

    def reference(self, job: GuidanceJob):
        """Warm start of the job from the active plan (shifted by the flown time), or None (cold start)."""
        if job.plan is None:
            return None
        t_plan, X_plan, U_plan = job.plan
        return warm_start(t_plan, X_plan, U_plan, job.elapsed_s, job.x_now, self.K)

    def fail(self, job: GuidanceJob, L: float, reason: str) -> PlanInfo:
        """The solve raised (or its transport failed): a rejected plan, the previous one stays in force."""
        self._latency(L)
        job.info.latency_s = L
        self.last_info = self.store.reject(job.info, reason)
        return self.last_info

    def finish(self, job: GuidanceJob, result, L: float, speed: float = 1.0,
               now_s: float | None = None) -> PlanInfo:
        """Release time and the latency checks, then the plan store's acceptance checks.

        ``L``: wall seconds of the solve; ``speed``: wall pacing of the mission clock (mission s = ``L * speed``);
        ``now_s``: the mission time the result arrived at when the mission clock ran during the solve (an
        asynchronous worker) -- a ``worst_case`` plan arriving after its release time is then ``late``."""
        info = job.info
        self._latency(L)
        info.latency_s = L
        L_mission = L * speed
        if job.latency_s is not None:
            info.release_t_s = info.request_t_s + job.latency_s
        elif self.params.latency == "measured":
            info.release_t_s = info.request_t_s + L_mission
            if now_s is not None:
                info.release_t_s = max(now_s, info.release_t_s)
        else:
            info.release_t_s = info.request_t_s + self.params.worst_case_latency_s
        det = self.deterministic
        if L > job.budget_s and not det:
            self.overruns += 1
            info.status = str(getattr(result, "status", ""))
            return self._reject(info, f"budget: {L:.3g} s > {job.budget_s:.3g} s")
        worst_case = job.latency_s is None and self.params.latency == "worst_case"
        wc = self.params.worst_case_latency_s
        if worst_case and L_mission > wc and not det:
            return self._reject(info, f"late: {L_mission:.3g} s > worst case {wc:.3g} s")
        if worst_case and now_s is not None and now_s > info.release_t_s + 1e-9:
            return self._reject(info, f"late: arrived at t = {now_s:.3f} s after its release time "
                                      f"{info.release_t_s:.3f} s (latency {L:.3g} s wall)")
        choice = getattr(result, "engine_plan", None) or {}
        if choice.get("engine_switch"):   # solved for a state the engine leaves before the release: not solved
            info.status = str(getattr(result, "status", ""))
            return self._reject(info, f"engine-switch: {choice['engine_switch']}")
        regress = choice.get("regress")
        if regress:                   # worse than the active plan's remainder (flight_sw.engine_plan)
            info.status = str(getattr(result, "status", ""))
            return self._reject(info, f"regress: {regress}")
        self.last_info = self.store.offer(result, job.x_now, job.q0_fixed, info)
        return self.last_info

    def _reject(self, info: PlanInfo, reason: str) -> PlanInfo:
        self.last_info = self.store.reject(info, reason)
        return self.last_info

    def _latency(self, L: float) -> None:
        self.last_latency_s = L
        self.max_latency_s = max(self.max_latency_s, L)

    def stats(self) -> dict:
        return {"requests": self.requests, "skipped": dict(self.skipped), "overruns": self.overruns,
                "last_latency_s": self.last_latency_s, "max_latency_s": self.max_latency_s}
