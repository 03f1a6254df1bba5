"""The loop's records are plain Python data (rlv solve --out writes them to JSON as they are)."""
import json

import numpy as np

from gnc.guidance.records import IterationRecord


def test_iteration_record_holds_plain_python_types():
    rec = IterationRecord(np.int64(3), np.float64(1.5), np.float32(2.0), 1.0, np.float64(0.4), np.bool_(True),
                          1e-7, 2e-7, 0.1, 1.0, 60.0, "Solved", np.int64(12), 0.01, 0.001, 0.02, 0.02,
                          np.float64(1e-6))
    assert type(rec.accepted) is bool and type(rec.iteration) is int and type(rec.solver_iterations) is int
    assert all(type(getattr(rec, k)) is float for k in ("cost", "merit", "rho", "stc_violation"))
    json.dumps(rec.__dict__)          # a numpy bool here made `rlv solve --out` crash
