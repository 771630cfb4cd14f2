"""The cold start: compile some kernels in a second process while this one compiles others.

On a fresh checkout numba compiles every kernel on its first call, one after
the other (its compiler lock serialises threads), while the machine's other
cores idle. ``python -m optimise run`` therefore starts this module as a
helper process when the on-disk cache lacks the kernels of :data:`GROUPS`:
it compiles them into the shared cache while the main process compiles the
rigid-body kernels its first evaluations need, and prints one line per group
as it finishes. The main process registers a waiter per group with
:mod:`model.warm`; the first :func:`model.capture` (group ``"contact"``) or
Sobol bootstrap (``"bootstrap"``) blocks until the helper has reported the
group, then loads the kernels from the cache. A helper that fails, hangs past
:data:`WAIT_TIMEOUT` or is missing costs nothing but the time: the main
process then compiles the kernels itself, with the same result (compiled and
cache-loaded kernels are bit-identical: ``tests/model/test_cache.py``).

With a warm cache (every later run) nothing is started. ``CJW_NO_WARMUP=1``
turns the helper off.
"""

from __future__ import annotations

import logging
import os
import selectors
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import model
from model import _contact_kernel, _layout, _sdof, design
from model import warm as kernel_wait

from .analyze import sobol

__all__ = ["GROUPS", "WAIT_TIMEOUT", "Warmup", "start"]

log = logging.getLogger(__name__)

#: Longest wait for a group before compiling it here instead [s].
WAIT_TIMEOUT = 300.0


def _warm_contact() -> None:
    """Compile the contact-phase kernels with the argument types every caller passes."""
    model.capture(
        "compliant",
        None,
        model.Approach(np.array([0.0, 0.004]), np.array([0.0, 0.01]), 0.0, 0.02, 0.0),
        post_latch=False,
        squeeze=False,
    )


def _warm_small() -> None:
    """Compile two small kernels the main process meets soon after its first simulation
    (the row sort of every simulation, the design screen of batches over 64 rows). Nothing
    waits for them: the main process loads them from the cache if they are there by then."""
    out = _layout.allocate(1, 2, 2)
    out[:] = 0.0
    _sdof.sort_rows(out)
    design.check_designs(np.repeat(model.JointDesign.nominal().to_array()[None], 65, axis=0))


def _warm_bootstrap() -> None:
    """Compile the Sobol bootstrap kernel on a small Saltelli sample."""
    rng = np.random.default_rng(0)
    problem = {"num_vars": 2, "names": ["a", "b"], "bounds": [[0.0, 1.0]] * 2}
    y = rng.random(8 * 4)
    sobol.analyze(problem, {"y": y}, 8, bootstrap=4, seed=0)


#: group -> (the kernels it compiles, the function compiling them with real argument types)
GROUPS = {
    "small": ((_sdof.sort_rows, design._screen), _warm_small),
    "contact": ((_contact_kernel.place, _contact_kernel.run_cases), _warm_contact),
    "bootstrap": ((sobol._bootstrap,), _warm_bootstrap),
}


def _cached(dispatcher) -> bool:
    """Whether numba's on-disk cache holds an index for ``dispatcher``."""
    cache = getattr(dispatcher, "_cache", None)
    path = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
    return path is None or Path(path).exists()  # no cache at all: nothing to gain


class Warmup:
    """The helper process and the groups it has reported cached."""

    def __init__(self, groups: list[str]):
        self.groups = list(groups)
        self.done: set[str] = set()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "uq.warmup", *self.groups],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            start_new_session=True,  # a Ctrl-C at the terminal is the main process's to handle
        )
        self._sel = selectors.DefaultSelector()
        self._sel.register(self.proc.stdout, selectors.EVENT_READ)
        for g in self.groups:
            kernel_wait.register(g, lambda g=g: self.wait(g))

    def wait(self, group: str, timeout: float = WAIT_TIMEOUT) -> bool:
        """Block until the helper reports ``group`` (True), ends or times out (False)."""
        t0 = time.monotonic()
        end = t0 + timeout
        while group not in self.done:
            left = end - time.monotonic()
            if left <= 0 or not self._sel.select(left):
                log.debug("compile helper: no %s after %.1f s; compiling here", group, timeout)
                self.close()
                return False
            line = self.proc.stdout.readline()
            if not line:  # the helper ended without reporting the group
                log.debug("compile helper ended without %s; compiling here", group)
                self.close()
                return False
            name, _, took = line.partition(" ")
            self.done.add(name)
            log.debug("compile helper: %s cached %s s after its start", name, took.strip())
        log.debug("compile helper: waited %.1f s for %s", time.monotonic() - t0, group)
        return True

    def close(self) -> None:
        """Stop the helper (if still running) and release its pipe."""
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self._sel.close()
        self.proc.stdout.close()


def start(groups=tuple(GROUPS)) -> Warmup | None:
    """Start the helper for those of ``groups`` (the run's needs, :data:`GROUPS` order)
    whose kernels are not cached; None if none is needed."""
    if os.environ.get("CJW_NO_WARMUP"):
        return None
    todo = [
        g for g, (kernels, _) in GROUPS.items() if g in groups and not all(map(_cached, kernels))
    ]
    if not todo:
        return None
    try:
        return Warmup(todo)
    except OSError:  # no process can be started: compile here as before
        return None


def main(groups: list[str]) -> int:
    """The helper: compile each group in turn and report it on stdout."""
    t0 = time.monotonic()
    for g in groups:
        GROUPS[g][1]()
        print(g, f"{time.monotonic() - t0:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
