"""gnc.guidance.scvx: a candidate whose step may end the loop is integrated states_only (its defects alone); the
plan, iterations and history are those of the loop that integrates every candidate's model, and a candidate
that goes on gets its model before the next subproblem is assembled."""
import numpy as np
import pytest

import gnc.guidance.scvx as scvx
from gnc.guidance.problem import GuidanceProblem


@pytest.mark.parametrize("case", ["SCVxTime1", "SCVxMass2"])
def test_states_only_candidates_leave_the_solve_unchanged(case, monkeypatch):
    pr = GuidanceProblem.from_files(case, nodes=12)
    x0, q0 = pr.initial_state()
    calls = []
    lazy = scvx.timed_discretize

    def record(ws, *args):
        calls.append(bool(args[-1]) if len(args) == 7 else False)
        return lazy(ws, *args)

    monkeypatch.setattr(scvx, "timed_discretize", record)
    g = scvx.SCvxGuidance(pr)
    res = g.solve(x0, q0)
    assert res.converged and any(calls)                     # the states_only path was taken
    assert not g._ws[0].sensitivities                      # the final candidate's model was never integrated
    monkeypatch.setattr(scvx, "timed_discretize", lambda ws, *a: lazy(ws, *a[:6]))     # every model integrated
    ref = scvx.SCvxGuidance(pr).solve(x0, q0)
    assert res.iterations == ref.iterations and res.status == ref.status
    np.testing.assert_array_equal(res.X, ref.X)
    np.testing.assert_array_equal(res.U, ref.U)
    assert res.sigma_s == ref.sigma_s and res.reintegration_defect == ref.reintegration_defect
    assert [h.accepted for h in res.history] == [h.accepted for h in ref.history]
