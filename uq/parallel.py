"""Chunked evaluation through joblib, on loky, Dask or Ray.

Samples are generated up front (seeded) and cut into fixed-size chunks that
do not depend on the number of workers or the backend; chunks are evaluated
independently and concatenated in order, so results are identical, bit for
bit, whichever backend and however many workers run them.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import contextmanager

import numpy as np
from joblib import Parallel, delayed, parallel_config

from .progress import step
from .uq_errors import UQError

__all__ = ["map_chunks", "backend", "record_backends", "BackendRecord", "BackendUnavailableError"]


class BackendUnavailableError(UQError):
    """A requested joblib backend is not installed or cannot start (exit 2, no fallback)."""


_RECORDS: list[list[tuple[str, int]]] = []


class BackendRecord:
    """Where :func:`map_chunks` really ran from this record's creation on (a single
    chunk runs in process: ``sequential``, whatever was requested).

    ``used()`` gives the distinct ``{"name", "workers"}`` seen so far; ``stop()`` ends
    the record and gives the same. A context manager too.
    """

    def __init__(self):
        self._seen: list[tuple[str, int]] = []
        _RECORDS.append(self._seen)

    def used(self) -> list[dict]:
        return [{"name": n, "workers": w} for n, w in dict.fromkeys(self._seen)]

    def stop(self) -> list[dict]:
        if any(r is self._seen for r in _RECORDS):
            _RECORDS[:] = [r for r in _RECORDS if r is not self._seen]
        return self.used()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def record_backends() -> BackendRecord:
    """Start a :class:`BackendRecord`."""
    return BackendRecord()


def _note(name: str, workers: int) -> None:
    for r in _RECORDS:
        r.append((name, int(workers)))


@contextmanager
def backend(name: str, workers: int, scheduler: str | None = None):
    """Context in which joblib runs on ``name`` (loky, sequential, dask).

    Ray is not offered: it is not tested here (no ``ray start --head`` in CI).
    """
    if name not in ("loky", "sequential", "dask"):
        raise BackendUnavailableError(f"backend {name!r}; allowed: loky, sequential, dask")
    if name == "dask":
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise BackendUnavailableError(
                "uncertainty.backend.name / --backend = 'dask': not installed "
                "(pip install 'dask[distributed]'); no silent fallback"
            ) from None
        if scheduler:
            try:
                client = Client(scheduler, timeout="10s")
            except OSError as e:
                raise BackendUnavailableError(
                    f"uncertainty.backend.scheduler = {scheduler!r}: cannot connect ({e})"
                ) from None
            cluster = None
        else:
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
        try:
            with parallel_config(backend="dask"):
                yield workers
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    elif name == "sequential":
        yield 1
    else:
        with parallel_config(backend="loky", n_jobs=workers):
            yield workers


def _run(fn, args, single_thread: bool):
    if single_thread:  # one numba thread per worker process: no oversubscription
        import numba

        numba.set_num_threads(1)
    return fn(*args)


def map_chunks(
    fn: Callable,
    arrays: list[np.ndarray],
    *,
    chunk: int,
    backend_name: str = "loky",
    workers: int = 2,
    scheduler: str | None = None,
    label: str = "",
    progress: Callable[[str], None] | None = None,
    extra: tuple = (),
) -> list:
    """Apply ``fn(*extra, *chunk_arrays)`` to fixed-size row chunks, in order."""
    n = len(arrays[0])
    starts = list(range(0, n, chunk))
    t0 = time.perf_counter()
    if backend_name == "sequential" or len(starts) == 1:
        _note("sequential", 1)
        out = []
        for i, s in enumerate(starts):
            out.append(fn(*extra, *(a[s : s + chunk] for a in arrays)))
            if progress:
                done = min(n, s + chunk)
                rate = done / max(time.perf_counter() - t0, 1e-9)
                step(
                    progress,
                    f"  {label}: {done}/{n} evaluations ({rate:.3g}/s)",
                    task=label,
                    done=done,
                    total=n,
                    emit=(i + 1) % max(1, len(starts) // 4) == 0,
                )
        return out
    with backend(backend_name, workers, scheduler) as nj:
        _note(backend_name, nj)
        gen = Parallel(n_jobs=nj, return_as="generator")(
            delayed(_run)(fn, (*extra, *(a[s : s + chunk] for a in arrays)), True) for s in starts
        )
        out = []
        for i, part in enumerate(gen):  # results arrive in submission order
            out.append(part)
            if progress and i + 1 < len(starts):
                done = min(n, starts[i] + chunk)
                rate = done / max(time.perf_counter() - t0, 1e-9)
                step(
                    progress,
                    f"  {label}: {done}/{n} evaluations on {backend_name} x{nj} ({rate:.3g}/s)",
                    task=label,
                    done=done,
                    total=n,
                    emit=(i + 1) % max(1, len(starts) // 4) == 0,
                )
    if progress:
        dt = time.perf_counter() - t0
        step(
            progress,
            f"  {label}: {n}/{n} evaluations on {backend_name} x{nj} in {dt:.1f} s "
            f"({n / dt:.3g}/s)",
            task=label,
            done=n,
            total=n,
        )
    return out
