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

:func:`compile_all` (``python -m optimise warmup``, the README's set-up line) compiles
every kernel group at install time instead, in this process and one helper at once, so
that the first run of a study starts warm.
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
from model import _block, _chi_kernel, _contact_kernel, _layout, _modal, _sdof, design
from model import warm as kernel_wait

from .analyze import sobol

__all__ = ["GROUPS", "WAIT_TIMEOUT", "Warmup", "compile_all", "start"]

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


def _conditions(n: int) -> model.Conditions:
    """Latch conditions of ``n`` cases (the studies' shape: (N, 6) velocities)."""
    v = np.zeros((n, 6))
    v[:, 2] = 0.02
    v[:, 0] = 0.002
    v[:, 4] = 0.01
    return model.Conditions(velocity=v)


def _warm_rigid() -> None:
    """Compile the rigid-body kernels of planar studies: the chi-estimator, the uncoupled
    oscillators and the coupled lateral/tilt block of an off-axis CM, for one mass and for
    sampled masses (the Monte-Carlo steps)."""
    x = np.repeat(model.JointDesign.nominal().to_array()[None], 2, axis=0)
    k = model.stiffness(x, extrapolate=True)
    # CM behind the joint on its axis (z alone, x-theta coupled), and off it (x-z-theta)
    one = model.MassProperties.from_principal(2.3, [0.02, 0.02, 0.01], [0.0, 0.0, -0.085])
    many = model.MassProperties.from_principal(
        np.full(2, 2.3), np.full((2, 3), 0.02), np.tile([0.005, 0.0, -0.085], (2, 1))
    )
    for mass in (one, many):
        model.simulate(k, mass, _conditions(2), fidelity="rigid-body", dofs="planar")


def _warm_six_dof() -> None:
    """Compile the 6-DoF off-axis path (the larger coupled blocks' modal peak search)."""
    k = model.stiffness(model.JointDesign.nominal().to_array()[None], extrapolate=True)
    mass = model.MassProperties.from_principal(2.3, [0.02, 0.02, 0.01], [0.005, 0.003, -0.085])
    model.simulate(k, mass, _conditions(1), fidelity="rigid-body", dofs="6dof")


def _warm_paper() -> None:
    """Compile the fused paper-fidelity kernel (chi-estimator, Eq. 8 and the oscillators)."""
    x = np.repeat(model.JointDesign.nominal().to_array()[None], 2, axis=0)
    mass = model.MassProperties.bench_mockup()
    for dofs in ("planar", "6dof"):
        model.simulate(x, mass, _conditions(2), fidelity="paper", dofs=dofs)


#: group -> (the kernels it compiles, the function compiling them with real argument types)
GROUPS = {
    "small": ((_sdof.sort_rows, design._screen), _warm_small),
    "contact": ((_contact_kernel.place, _contact_kernel.run_cases), _warm_contact),
    "bootstrap": ((sobol._bootstrap,), _warm_bootstrap),
    "rigid": ((_chi_kernel.chi_stiffness, _sdof.sdof_stats, _block._block_cases), _warm_rigid),
    "six_dof": ((_modal.modal_stats,), _warm_six_dof),
    "paper": ((_sdof.paper_stats,), _warm_paper),
}

#: the groups the helper of a run may take (the main process compiles the others itself)
RUN_GROUPS = ("small", "contact", "bootstrap")

#: the groups a helper process takes in :func:`compile_all` (about half the compile time)
SECOND = ("contact", "paper")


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


def start(groups=RUN_GROUPS) -> Warmup | None:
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


def compile_all(jobs: int = 2, progress=None) -> dict[str, float]:
    """Compile every kernel group of :data:`GROUPS` into numba's on-disk cache.

    With ``jobs >= 2`` a helper process compiles the :data:`SECOND` groups while this
    process compiles the others (numba compiles one function at a time per process).
    Groups already cached are skipped.

    Parameters
    ----------
    jobs : int
        1: everything here; 2 or more: this process and one helper.
    progress : callable, optional
        Called with one line per group as it is cached.

    Returns
    -------
    dict
        Seconds after the start at which each group was cached (0.0 when it already was).
    """
    t0 = time.monotonic()
    say = progress or (lambda line: None)
    todo = [g for g, (kernels, _) in GROUPS.items() if not all(map(_cached, kernels))]
    done = {g: 0.0 for g in GROUPS if g not in todo}
    for g in done:
        say(f"{g}: cached already")
    there = [g for g in todo if g in SECOND] if jobs >= 2 else []
    helper = None
    if there:
        try:
            helper = Warmup(there)
        except OSError:
            helper = None
    here = [g for g in todo if helper is None or g not in there]
    try:
        for g in here:
            GROUPS[g][1]()
            done[g] = time.monotonic() - t0
            say(f"{g}: compiled in {done[g]:.1f} s")
        if helper is not None:
            for g in there:
                if helper.wait(g):
                    done[g] = time.monotonic() - t0
                    say(f"{g}: compiled by the helper, {done[g]:.1f} s")
                else:  # the helper failed: compile it here
                    GROUPS[g][1]()
                    done[g] = time.monotonic() - t0
                    say(f"{g}: compiled in {done[g]:.1f} s (the helper failed)")
    finally:
        if helper is not None:
            helper.close()
    return {g: done[g] for g in GROUPS}


def main(groups: list[str]) -> int:
    """The helper: compile each group in turn and report it on stdout."""
    t0 = time.monotonic()
    for g in groups:
        GROUPS[g][1]()
        print(g, f"{time.monotonic() - t0:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
