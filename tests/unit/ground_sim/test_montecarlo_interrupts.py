"""SIGTERM stops a campaign driver like Ctrl-C, and the previous handler comes back afterwards."""
import os
import signal
import threading
import time

import pytest

from ground_sim.montecarlo.interrupts import sigterm_as_interrupt


def test_sigterm_raises_keyboard_interrupt_and_handler_is_restored():
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt):
        with sigterm_as_interrupt():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)               # the handler interrupts the sleep at once
            pytest.fail("SIGTERM did not raise KeyboardInterrupt")
    assert signal.getsignal(signal.SIGTERM) is before


def test_off_the_main_thread_the_handlers_are_untouched():
    before = signal.getsignal(signal.SIGTERM)
    seen = []

    def body():
        with sigterm_as_interrupt():
            seen.append(signal.getsignal(signal.SIGTERM))

    t = threading.Thread(target=body)
    t.start()
    t.join()
    assert seen == [before]
