"""A Ctrl-C raised inside a ctypes callback is swallowed by ctypes ("Exception ignored on
calling ctypes callback function"); llvmlite calls one while numba compiles, so on a cold
cache a Ctrl-C used to be ignored and `calibrate` finished with exit 0 (CI's clean clone).
optimise.interrupt records the signal and raises it again at the next safe point."""

from __future__ import annotations

import ctypes
import os
import signal
import time

import pytest

from optimise import interrupt
from optimise.output import write_atomic


def _swallowed_sigint() -> None:
    """SIGINT delivered while Python runs a ctypes callback: ctypes eats the
    KeyboardInterrupt (as it does in llvmlite's object-cache hook)."""

    @ctypes.CFUNCTYPE(None)
    def callback():
        os.kill(os.getpid(), signal.SIGINT)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.0:  # the handler runs at a bytecode in here
            pass

    callback()


@pytest.fixture(params=["inherited", "ignored"])
def handler_before(request):
    """The SIGINT disposition before the command: whatever this process inherited, or
    ignored (a process started in the background or under nohup inherits SIG_IGN)."""
    inherited = signal.getsignal(signal.SIGINT)
    if request.param == "ignored":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    yield signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, inherited)


def test_a_swallowed_ctrl_c_stops_the_next_write(tmp_path, handler_before):
    target = tmp_path / "summary.json"
    with interrupt.catching():
        _swallowed_sigint()  # returns normally: the KeyboardInterrupt was swallowed
        assert interrupt.interrupted()
        with pytest.raises(KeyboardInterrupt):
            write_atomic(target, "{}")
    assert not target.exists() and not list(tmp_path.iterdir())
    assert not interrupt.interrupted()  # cleared with the command
    assert signal.getsignal(signal.SIGINT) is handler_before  # restored, whatever it was


def test_without_a_signal_nothing_changes(tmp_path):
    with interrupt.catching():
        interrupt.check()
        write_atomic(tmp_path / "a.txt", "x")
    assert (tmp_path / "a.txt").read_text() == "x"
