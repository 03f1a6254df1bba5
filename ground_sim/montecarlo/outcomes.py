"""Driver side of one session of runs: submit every pending run, hand back each outcome as it completes.

Shared by the Monte Carlo driver (:mod:`ground_sim.montecarlo.campaign`) and the envelope driver
(:mod:`ground_sim.envelope.campaign`): each records the outcomes in its own journal row format.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

from ground_sim.montecarlo.executors import Executor
from ground_sim.montecarlo.worker import RunTimeout, execute_run

__all__ = ["completed_outcomes"]


def completed_outcomes(executor: Executor, run_function: str, inputs: Iterable, timeout_s: float,
                       failure: Callable[[BaseException], dict]) -> Iterator[tuple]:
    """Submit :func:`~ground_sim.montecarlo.worker.execute_run` of every input, yield ``(inputs, outcome)`` in
    completion order; the runs not yet done are cancelled when the iteration ends early (Ctrl-C, ``close()``).

    Parameters
    ----------
    executor : Executor
        Where the runs go (:func:`ground_sim.montecarlo.executors.make_executor`); not closed here.
    run_function : str
        ``module:function`` that each run executes.
    inputs : iterable
        One run's inputs each (submitted in this order, all up front).
    timeout_s : float
        Per-run soft timeout.
    failure : callable
        ``exception -> outcome`` of a run whose task itself failed (worker died, cancelled, timeout).

    Returns
    -------
    Iterator[tuple]
        ``(inputs, outcome)`` per finished run; use it in ``contextlib.closing`` so that an early stop cancels
        the pending runs at once.
    """
    futures = {}
    try:
        for inp in inputs:
            futures[executor.submit(execute_run, run_function, inp, timeout_s)] = inp
        for f in executor.as_completed(futures):
            try:
                outcome = f.result()
            except (Exception, RunTimeout) as exc:   # noqa: BLE001 -- infrastructure failure of one run
                outcome = failure(exc)
            yield futures[f], outcome
    finally:
        for f in futures:
            if not f.done():
                f.cancel()
