"""StopRequest: a signal becomes a flag the loop checks; a second Ctrl-C still interrupts."""

import os
import signal
import threading

import pytest

from slotlifter_node.stop_request import StopRequest


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_becomes_a_request_and_the_handler_is_restored(signum):
    before = signal.getsignal(signum)
    with StopRequest("finishing this item") as stop:
        assert not stop.requested
        os.kill(os.getpid(), signum)  # handled on the main thread before kill returns to Python code
        assert stop.requested and stop.signum == signum
    assert signal.getsignal(signum) is before  # the caller's handler is back


def test_a_second_sigint_interrupts_at_once():
    with StopRequest("finishing this item"):
        os.kill(os.getpid(), signal.SIGINT)
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)


def test_off_the_main_thread_it_installs_nothing():
    seen = []

    def worker():
        with StopRequest("finishing this item") as stop:
            seen.append(stop.requested)

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join()
    assert seen == [False]
