"""The two forward-UQ steps on a model function, with their chunked evaluation.

* :func:`sobol` -- Saltelli sampling (:mod:`uq.sample.saltelli`) and Sobol indices
  (:mod:`uq.analyze.sobol`) at base sizes N and 2N, the change between them as
  the convergence check; returns a :class:`SensitivityResult`.
* :func:`montecarlo` -- one Monte-Carlo sample (:mod:`uq.sample.montecarlo`)
  shared by every design (common random numbers, so differences are paired)
  and its statistics (:mod:`uq.analyze.robustness`); returns a
  :class:`~uq.analyze.robustness.RobustnessResult`.

Both evaluate through :func:`uq.parallel.map_chunks` on the chosen joblib
backend; chunks are fixed, so results do not depend on the backend.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import evaluate as E
from .analyze import robustness as rob
from .analyze import sobol as sob
from .inputs import UncertainInputs
from .parallel import map_chunks, record_backends
from .sample import montecarlo as mc_sample
from .sample import saltelli as sobol_sample

__all__ = ["SensitivityResult", "Backend", "sobol", "montecarlo"]


@dataclass(frozen=True)
class Backend:
    """Where chunks run: joblib backend name, workers, Dask scheduler, chunk size."""

    name: str = "sequential"
    workers: int = 2
    scheduler: str | None = None
    chunk: int = 1 << 15

    def kwargs(self) -> dict:
        return dict(
            backend_name=self.name, workers=self.workers, scheduler=self.scheduler, chunk=self.chunk
        )

    def to_dict(self) -> dict:
        return self.kwargs()


@dataclass(frozen=True)
class SensitivityResult:
    """Sobol indices at 2N with the N -> 2N convergence check.

    Attributes
    ----------
    indices : SobolResult
        First-order and total indices with bootstrap intervals (at 2N).
    convergence : dict
        Largest change of S1/ST from N to 2N, per output, and the verdict.
    extra : dict
        Metadata merged into :meth:`to_dict` (design, note...).
    """

    indices: sob.SobolResult
    convergence: dict
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return self.indices.to_dict() | {"convergence": self.convergence} | self.extra

    def to_pandas(self):
        """Tidy table: one row per output and input (S1, S1_conf, ST, ST_conf)."""
        return self.indices.to_pandas()


def sobol(
    fn: Callable,
    extra: tuple,
    problem: dict,
    base_samples: int,
    *,
    outputs: Sequence[str] | None = None,
    bootstrap: int = 200,
    confidence: float = 0.95,
    tolerance: float = 0.05,
    seed: int = 0,
    backend: Backend = Backend(),
    label: str = "Sobol",
    progress: Callable[[str], None] | None = None,
) -> SensitivityResult:
    """Sobol indices of ``fn(*extra, U)`` over the unit cube of ``problem`` at N and 2N.

    ``fn`` evaluates a chunk of unit-cube samples (e.g.
    :func:`uq.evaluate.outputs_under_inputs` with ``extra = (model_fn,
    inputs, x)``); ``outputs`` selects the outputs analysed (default all).
    Point estimates suffice at N (the convergence check); the intervals are
    bootstrapped at 2N.
    """
    res = {}
    for n in (base_samples, 2 * base_samples):
        U = sobol_sample.sample(problem, n, seed)
        parts = map_chunks(
            fn, [U], extra=extra, label=f"{label} N={n}", progress=progress, **backend.kwargs()
        )
        Y = E.concat(parts)
        Y = {k: v for k, v in Y.items() if k != "feasible" and (outputs is None or k in outputs)}
        res[n] = sob.analyze(
            problem,
            Y,
            n,
            bootstrap=bootstrap if n > base_samples else 10,
            confidence=confidence,
            seed=seed,
        )
    conv = sob.convergence(res[base_samples], res[2 * base_samples], tolerance)
    return SensitivityResult(res[2 * base_samples], conv)


def montecarlo(
    model_fn: Callable,
    inputs: UncertainInputs,
    designs: dict[str, np.ndarray],
    samples: int,
    *,
    seed: int = 0,
    confidence: float = 0.95,
    backend: Backend = Backend(),
    progress: Callable[[str], None] | None = None,
    keep_samples: int = 5000,
) -> rob.RobustnessResult:
    """Outputs of every design on one shared Monte-Carlo sample of ``inputs``, analysed."""
    t0 = time.perf_counter()
    U = mc_sample.sample(inputs.dim, samples, seed)
    Y = {}
    rec = record_backends()
    for label, x in designs.items():
        parts = map_chunks(
            E.outputs_under_inputs,
            [U],
            extra=(model_fn, inputs, x),
            label=f"Monte Carlo at {label}",
            progress=progress,
            **backend.kwargs(),
        )
        Y[label] = E.concat(parts)
    res = rob.analyze(Y, confidence, keep_samples=keep_samples)
    return res.with_extra(
        seconds=time.perf_counter() - t0,
        inputs=list(inputs.names),
        backend=backend.to_dict() | {"used": rec.stop()},
    )
