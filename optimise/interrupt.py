"""A Ctrl-C that is never lost.

Python raises :class:`KeyboardInterrupt` at the next bytecode after SIGINT. When that
bytecode runs inside a ctypes callback (llvmlite's object-cache hook, called while numba
compiles a kernel: the first run of a fresh checkout spends half a minute there), ctypes
prints "Exception ignored on calling ctypes callback function" and the program carries
on, so a Ctrl-C during compilation used to be ignored and the command finished with exit
status 0. The command line's handler (:func:`catching`) therefore also records the
signal, and :func:`check` raises it again at the next safe point: before any output file
is written (:func:`optimise.output.write_atomic`), at every search batch and at every
progress line.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

__all__ = ["catching", "check", "interrupted"]

_flag = threading.Event()


def _handler(signum, frame) -> None:
    _flag.set()
    raise KeyboardInterrupt


def interrupted() -> bool:
    """Whether SIGINT arrived since :func:`catching` began."""
    return _flag.is_set()


def check() -> None:
    """Raise :class:`KeyboardInterrupt` if SIGINT arrived (and was perhaps swallowed)."""
    if _flag.is_set():
        raise KeyboardInterrupt


@contextlib.contextmanager
def catching() -> Iterator[None]:
    """Record SIGINT for the duration of one command (main thread only); the previous
    handler is restored afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _flag.clear()
    previous = signal.signal(signal.SIGINT, _handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _flag.clear()
