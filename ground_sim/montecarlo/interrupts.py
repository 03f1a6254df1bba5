"""How a campaign driver stops cleanly: ``SIGTERM`` (batch schedulers, ``kill``) is handled like Ctrl-C.

Shared by the Monte Carlo driver (:func:`ground_sim.montecarlo.campaign.run_campaign`) and the envelope driver
(:func:`ground_sim.envelope.campaign.run_envelope`): both record every finished run and stop on
``KeyboardInterrupt``, so a ``SIGTERM`` leaves the same resumable campaign directory as a Ctrl-C.
"""
from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

__all__ = ["sigterm_as_interrupt"]


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, ``SIGTERM`` raises ``KeyboardInterrupt``; the previous handler is restored on exit.

    Only the main thread may install signal handlers: called from another thread, the block runs with the
    handlers untouched.

    Returns
    -------
    Iterator[None]
        A context manager; it yields nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old_term = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old_term)
