"""The SCvx guidance core (paper Sections 2-3): the problem definition :class:`GuidanceProblem` (vehicle,
environment, scenario, settings, Table 1 case, K), the algorithm :class:`SCvxGuidance` (``solve(x0, q0_fixed,
reference=None, budget_s=None) -> GuidanceResult``), the 16 cases, the warm start, and one-call helpers::

    from gnc.guidance import GuidanceProblem, SCvxGuidance
    problem = GuidanceProblem.from_files("SCVxTime1", nodes=30)
    x0, q0_fixed = problem.initial_state()            # Table 2 initial state, attitude fixed or free
    result = SCvxGuidance(problem).solve(x0, q0_fixed)

    from gnc.guidance import solve_case, replan       # the same in one call; re-plan warm
    sol = solve_case("SCVxTime1", nodes=30)

Names are imported on first use (PEP 562), so ``import gnc.guidance`` costs nothing and compiles no kernel.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from gnc.lazy_exports import lazy_exports

#: public name -> defining module (under gnc.guidance)
_EXPORTS = {
    "GuidanceProblem": "problem", "constraint_violations": "problem", "trajectory_cost": "problem",
    "SCvxGuidance": "scvx", "GuidanceResult": "scvx",
    "Case": "cases", "CASES": "cases", "get_case": "cases",
    "warm_start": "reference", "cold_guess": "reference", "resample_plan": "reference",
    "cax_from_drag_table": "aero_aware",
    "CaseSolution": "quickstart", "solve_case": "quickstart", "replan": "quickstart",
    "LcvxProblem": "lcvx", "LcvxSolution": "lcvx", "solve_lcvx": "lcvx",
}
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from gnc.guidance.aero_aware import cax_from_drag_table
    from gnc.guidance.cases import CASES, Case, get_case
    from gnc.guidance.lcvx import LcvxProblem, LcvxSolution, solve_lcvx
    from gnc.guidance.problem import GuidanceProblem, constraint_violations, trajectory_cost
    from gnc.guidance.quickstart import CaseSolution, replan, solve_case
    from gnc.guidance.reference import cold_guess, resample_plan, warm_start
    from gnc.guidance.scvx import GuidanceResult, SCvxGuidance


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
