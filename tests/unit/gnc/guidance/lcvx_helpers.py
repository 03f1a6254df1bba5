"""Shared set-up of the LCvx planner tests: Table 2 and variations of its initial state."""
from __future__ import annotations

import functools

from gnc.guidance.lcvx import problem_from_guidance
from gnc.guidance.problem import GuidanceProblem
from gnc.models.dynamics import I_M, I_R, I_V


@functools.lru_cache(maxsize=4)
def guidance_problem(K: int = 30, case: str = "SCVxTime1") -> GuidanceProblem:
    return GuidanceProblem.from_files(case, nodes=K)


def table2(K: int = 20, cross_range_m: float = 0.0, speed_factor: float = 1.0, mass_kg: float | None = None,
           downrange_m: float = 0.0):
    """Table 2's initial state with cross-range (r_y), downrange added to r_z (the pad is at +15 km in z from
    the start), the velocity scaled and the mass replaced."""
    gp = guidance_problem(K)
    x0 = gp.initial_state()[0].copy()
    x0[I_R + 1] += cross_range_m
    x0[I_R + 2] += downrange_m
    x0[I_V:I_V + 3] *= speed_factor
    if mass_kg is not None:
        x0[I_M] = mass_kg
    return problem_from_guidance(gp, x0, K=K)
