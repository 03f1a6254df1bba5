"""completed_outcomes: every input comes back once with its outcome (a failed task through ``failure``), and an
early stop cancels the runs not yet done."""
import concurrent.futures as cf
from contextlib import closing

from ground_sim.montecarlo.outcomes import completed_outcomes


class _Fake:
    """An executor completing each task in reverse submission order; input ``-k`` makes the task itself fail."""

    def __init__(self):
        self.futures = []

    def submit(self, fn, run_function, inp, timeout_s):
        f = cf.Future()
        self.futures.append((f, inp))
        return f

    def as_completed(self, futures):
        for f, inp in reversed(self.futures):
            if f.set_running_or_notify_cancel():
                if inp < 0:
                    f.set_exception(RuntimeError(f"worker lost {inp}"))
                else:
                    f.set_result({"status": "ok", "value": 2 * inp})
                yield f


def _failed(exc):
    return {"status": "failed", "failure": str(exc)}


def test_every_input_once_in_completion_order_with_failures_mapped():
    ex = _Fake()
    got = list(completed_outcomes(ex, "m:f", [1, -2, 3], 1.0, _failed))
    assert got == [(3, {"status": "ok", "value": 6}), (-2, {"status": "failed", "failure": "worker lost -2"}),
                   (1, {"status": "ok", "value": 2})]


def test_an_early_stop_cancels_the_pending_runs():
    ex = _Fake()
    with closing(completed_outcomes(ex, "m:f", [1, 2, 3], 1.0, _failed)) as done:
        first = next(done)
    assert first[0] == 3
    assert [f.cancelled() for f, _ in ex.futures] == [True, True, False]
