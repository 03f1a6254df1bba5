"""One-call entry points of the guidance API: solve a Table 1 case from the shipped (or given) TOML files, and
re-plan warm from a previous plan -- what ``rlv solve`` and the flight software's guidance task do, in two
functions (``examples/solve_case.py``, ``examples/replan_warm.py``).

    sol = solve_case("SCVxTime1", nodes=30)          # GuidanceProblem + SCvxGuidance + the cold solve
    res = replan(sol.guidance, sol.result, elapsed_s=5.0, x_now=state_after_5_s)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.reference import warm_start
from gnc.guidance.scvx import GuidanceResult, SCvxGuidance

__all__ = ["CaseSolution", "solve_case", "replan"]


@dataclass
class CaseSolution:
    """A solved case: the problem definition, the re-usable guidance (its solver set up, ready for warm
    re-plans) and the result of the cold solve."""
    problem: GuidanceProblem
    guidance: SCvxGuidance
    result: GuidanceResult


def solve_case(case: str = "SCVxTime1", nodes: int | None = None, *, aero_aware: bool = False,
               budget_s: float | None = None, vehicle=None, environment=None, scenario=None,
               guidance=None) -> CaseSolution:
    """Solve one Table 1 case cold from the scenario's initial state (Table 2 by default).

    Parameters
    ----------
    case : str
        Table 1 case name, e.g. ``"SCVxTime1"`` or ``"LosslessMass2"`` (:data:`gnc.guidance.cases.CASES`).
    nodes : int, optional
        Number of nodes K (Eq. 4); default: ``gnc/data/guidance.toml``.
    aero_aware : bool
        Eq. 31: ``c_ax`` per node from the C_D(pi, Mach) table.
    budget_s : float, optional
        Wall-clock budget of the solve in seconds; default: the guidance settings'.
    vehicle, environment, scenario, guidance : path, optional
        TOML files replacing the shipped ones (a wrong field raises :class:`gnc.config.ConfigError` naming it).

    Returns
    -------
    CaseSolution
        ``problem``, ``guidance`` (re-use it for :func:`replan`) and ``result`` (``status``, ``t_s``, ``X``,
        ``U``, ``tof_s``, ``final_mass_kg``, ...).
    """
    problem = GuidanceProblem.from_files(case, nodes=nodes, vehicle=vehicle, environment=environment,
                                         scenario=scenario, guidance=guidance)
    g = SCvxGuidance(problem)
    if aero_aware:
        from gnc.guidance.aero_aware import cax_from_drag_table
        g.cax_function = cax_from_drag_table(problem)
    x0, q0_fixed = problem.initial_state()
    return CaseSolution(problem, g, g.solve(x0, q0_fixed, budget_s=budget_s))


def replan(guidance: SCvxGuidance, previous: GuidanceResult, elapsed_s: float, x_now: np.ndarray,
           budget_s: float | None = None) -> GuidanceResult:
    """Re-plan warm: the previous plan shifted by ``elapsed_s`` and resampled from ``x_now``
    (:func:`gnc.guidance.reference.warm_start`), solved with the attitude fixed at ``x_now``'s.

    Parameters
    ----------
    guidance : SCvxGuidance
        The guidance that made ``previous`` (same case and K).
    previous : GuidanceResult
        The plan in use (nodes ``t_s``, ``X``, ``U`` from its start).
    elapsed_s : float
        Time flown since the start of ``previous``, s.
    x_now : numpy.ndarray
        Current state (NX,): mass, r_I, v_I, q_BI (scalar-last), omega_B (:mod:`gnc.models.dynamics` layout).
    budget_s : float, optional
        Wall-clock budget of the solve in seconds.

    Returns
    -------
    GuidanceResult
        The new plan, its times counted from ``x_now``.
    """
    K = guidance.problem.K
    X, U, sigma = warm_start(previous.t_s, previous.X, previous.U, elapsed_s, np.asarray(x_now, float), K)
    return guidance.solve(x_now, True, reference=(X, U, sigma), budget_s=budget_s)
