"""Waiting points for kernels another process is compiling (the cold start).

numba compiles a kernel on its first call and, with ``cache=True``, writes the
machine code to its on-disk cache; a later process loads it from there. On a
fresh checkout the main command would compile every kernel one after the
other on one core (numba's compiler lock serialises threads), so
:mod:`uq.warmup` starts a second process that compiles some kernels
into the shared cache while this process compiles the others.

This module is the meeting point, a leaf importing nothing of the project:
the process that started the helper registers, per group of kernels, a
function that blocks until the helper reports the group cached; the first
caller of a kernel of that group (:func:`model.capture` for ``"contact"``)
calls :func:`wait` just before, and then loads the kernel from the cache
instead of compiling it again. Without a registration :func:`wait` returns at
once, so library users and worker processes never wait.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

__all__ = ["register", "wait"]

_lock = threading.Lock()
_waiters: dict[str, Callable[[], None]] = {}


def register(group: str, waiter: Callable[[], None]) -> None:
    """Make the next :func:`wait` on ``group`` call ``waiter`` (once)."""
    with _lock:
        _waiters[group] = waiter


def wait(group: str) -> None:
    """Block until the kernels of ``group`` are in the cache, if another process is
    compiling them for this one; return at once otherwise."""
    if not _waiters:  # the common case: nothing registered, no lock taken
        return
    with _lock:
        waiter = _waiters.pop(group, None)
    if waiter is not None:
        waiter()
