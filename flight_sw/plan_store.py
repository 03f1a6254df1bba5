"""The on-board plan store: the active lookup table, the pending plan, and the acceptance checks.

Paper ("Simulation results"): *some feasibility conditions are implemented after a new guidance update is
achieved, and when they are not met, the vehicle keeps following the previously updated reference trajectory:
(i) the guidance algorithm must have successfully converged; (ii) ToF > 0; (iii) m_f > m_dry.*  We add:
every value finite and the arrays of the right shape, the constraints of Eqs. 5-12 met within tolerances
(:func:`gnc.guidance.problem.constraint_violations`), and the plan starting at the state it was requested from.

A plan that passes is *pending* until its release time (its compute latency, see
:mod:`flight_sw.guidance_task`); :meth:`PlanStore.poll` then copies it into the active table.  A plan that
fails is counted with its reason (``rejections[reason]``) and the active plan stays in force.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from gnc.control.reference import PlanTable
from gnc.guidance.problem import constraint_violations
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, NU, NX

__all__ = ["PlanInfo", "PlanStore", "check_plan"]


@dataclass
class PlanInfo:
    request_t_s: float
    release_t_s: float = float("nan")
    status: str = ""
    message: str = ""
    accepted: bool = False
    reason: str = ""               # "" when accepted; else "<category>[: detail]"
    latency_s: float = 0.0         # measured wall-clock compute time
    iterations: int = 0
    tof_s: float = float("nan")
    final_mass_kg: float = float("nan")
    activated: bool = False

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def check_plan(result, x0: np.ndarray, q0_fixed: bool, problem, acceptance) -> str:
    """Acceptance checks of one guidance result; returns ``""`` (accepted) or the rejection reason."""
    status = getattr(result, "status", None)
    X = np.asarray(getattr(result, "X", np.zeros((0, NX))), dtype=float)
    U = np.asarray(getattr(result, "U", np.zeros((0, NU))), dtype=float)
    t = np.asarray(getattr(result, "t_s", np.zeros(0)), dtype=float)
    sigma = getattr(result, "sigma_s", float("nan"))
    if status != "converged":
        return f"not-converged: {status}"
    if X.ndim != 2 or X.shape[1] != NX or X.shape[0] < 2 or U.shape != (X.shape[0], NU) or t.shape != (X.shape[0],):
        return f"shape: X {X.shape}, U {U.shape}, t {t.shape}"
    try:
        sigma = float(sigma)
    except (TypeError, ValueError):
        return "non-finite: time of flight"
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(U)) and np.all(np.isfinite(t)) and np.isfinite(sigma)):
        return "non-finite: plan values"
    if not sigma > 0 or not t[-1] > 0:
        return f"tof: {sigma:.6g} s"
    if np.any(np.diff(t) <= 0):
        return "shape: node times not increasing"
    m_dry = problem.vehicle.mass.dry_mass_kg
    if not X[-1, I_M] > m_dry:
        return f"final-mass: {X[-1, I_M]:.6g} kg <= dry {m_dry:.6g} kg"
    a = acceptance
    dr = float(np.linalg.norm(X[0, I_R:I_R + 3] - x0[I_R:I_R + 3]))
    dv = float(np.linalg.norm(X[0, I_V:I_V + 3] - x0[I_V:I_V + 3]))
    dm = abs(float(X[0, I_M] - x0[I_M]))
    if dr > a.start_position_tol_m or dv > a.start_velocity_tol_m_s or dm > a.start_mass_tol_kg:
        return f"start-state: |dr| = {dr:.3g} m, |dv| = {dv:.3g} m/s, |dm| = {dm:.3g} kg"
    if q0_fixed:
        dq = min(np.linalg.norm(X[0, I_Q:I_Q + 4] - x0[I_Q:I_Q + 4]), np.linalg.norm(X[0, I_Q:I_Q + 4] + x0[I_Q:I_Q + 4]))
        if dq > 1e-3:
            return f"start-state: |dq| = {dq:.3g}"
    # against the thrust schedule the plan was solved with (flight_sw.engine_plan), else the problem's own
    viol = constraint_violations(problem, X, U, getattr(result, "Gamma", None),
                                 getattr(result, "thrust_schedule", "problem"))
    for key, val in viol.items():
        if np.isnan(val) or val > a.tolerance(key):
            return f"constraint: {key} violated by {val:.4g}"
    return ""


class PlanStore:
    """Active + pending plan tables with acceptance checks (module docstring)."""

    def __init__(self, problem, acceptance, capacity: int = 64):
        self.problem = problem
        self.acceptance = acceptance
        self.active = PlanTable(capacity)
        self.pending = PlanTable(capacity)
        self.active_info: PlanInfo | None = None
        self.pending_info: PlanInfo | None = None
        self.history: list[PlanInfo] = []
        self.rejections: Counter = Counter()
        self.accepted = 0
        self.rejected = 0
        self.activated = 0

    # ------------------------------------------------------------------ offers
    def reject(self, info: PlanInfo, reason: str) -> PlanInfo:
        info.accepted = False
        info.reason = reason
        self.rejected += 1
        self.rejections[reason.split(":", 1)[0]] += 1
        self.history.append(info)
        return info

    def offer(self, result, x0, q0_fixed: bool, info: PlanInfo) -> PlanInfo:
        """Check ``result`` (requested from state ``x0`` at ``info.request_t_s``); pend it if accepted."""
        info.status = str(getattr(result, "status", ""))
        info.message = str(getattr(result, "message", ""))
        info.iterations = int(getattr(result, "iterations", 0) or 0)
        try:
            info.tof_s = float(getattr(result, "sigma_s", float("nan")))
            X = np.asarray(result.X)
            info.final_mass_kg = float(X[-1, I_M]) if X.ndim == 2 and X.shape[0] else float("nan")
        except Exception:                       # noqa: BLE001 -- a malformed result is rejected below
            pass
        try:
            reason = check_plan(result, np.asarray(x0, dtype=float), q0_fixed, self.problem, self.acceptance)
        except Exception as exc:                # noqa: BLE001
            reason = f"check-error: {type(exc).__name__}: {exc}"
        if reason:
            return self.reject(info, reason)
        try:
            self.pending.load(info.request_t_s, result.t_s, result.X, result.U)
        except ValueError as exc:
            return self.reject(info, f"shape: {exc}")
        info.accepted = True
        self.accepted += 1
        self.pending_info = info
        self.history.append(info)
        return info

    @property
    def has_pending(self) -> bool:
        return self.pending_info is not None

    def poll(self, t_s: float) -> bool:
        """Activate the pending plan once its release time has come; True if a new plan became active."""
        if self.pending_info is None or t_s < self.pending_info.release_t_s:
            return False
        self.active.copy_from(self.pending)
        self.active_info = self.pending_info
        self.active_info.activated = True
        self.pending_info = None
        self.activated += 1
        return True

    def drop_pending(self) -> None:
        self.pending_info = None

    # ------------------------------------------------------------------ state of the active plan
    @property
    def has_plan(self) -> bool:
        return not self.active.empty

    def remaining_s(self, t_s: float) -> float:
        return self.active.t_end_s - t_s if self.has_plan else float("-inf")

    def predicted_final_mass_kg(self) -> float:
        return self.active.final_mass_kg

    def stats(self) -> dict:
        return {"accepted": self.accepted, "rejected": self.rejected, "activated": self.activated,
                "rejections": dict(self.rejections)}
