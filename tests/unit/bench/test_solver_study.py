"""bench.solver_study.apply_settings: a Clarabel setting under study is the one the loop's solves use."""
import numpy as np

from bench.solver_study import apply_settings
from gnc.guidance.backend import refinement_settings
from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.scvx import SCvxGuidance


def test_refinement_stop_under_study_survives_the_loop():
    """The loop sets the refinement stop from its tolerance at every solve; a studied value must win over that
    rule (it silently did not before SolverInstance.refinement), and other settings pass straight through."""
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=8)
    g = SCvxGuidance(pr)
    x0, q0 = pr.initial_state()
    inst = g.instance(q0)
    studied = dict(iterative_refinement_enable=True, iterative_refinement_reltol=3e-9,
                   iterative_refinement_abstol=4e-10)
    apply_settings(inst, dict(studied, max_iter=77))
    r = g.solve(x0, q0)
    assert np.isfinite(r.final_mass_kg) and r.history
    assert {k: getattr(inst.settings, k) for k in studied} == studied
    assert inst.settings.max_iter == 77
    rule = refinement_settings(pr.settings.solver_tol, pr.settings.algorithm)
    assert rule != studied                            # the rule alone would have put something else there
    inst.refinement = {}
    g.solve(x0, q0)
    assert {k: getattr(inst.settings, k) for k in studied} == rule
