"""Benchmark of the UQ evaluations on studies/sroc.yaml (rigid-body fidelity).

In one run: Sobol over the study's 12 uncertain inputs with base N = 2^14
(N (D + 2) = 229 376 model evaluations; with the N / 2N convergence pair
that is 688 128), and Monte Carlo of 10^5 paired samples on the nominal and
the optimum designs (2 x 10^5 evaluations); each on the sequential backend
(in-process, numba threads) and on loky with 2 workers, which is the
baseline comparison, and on Dask (LocalCluster, 2 worker processes), checked
bit for bit against the sequential run. Then the per-chunk overhead of
loky and Dask (many chunks of a trivial function against few) and the chunk
size above which that overhead is below 10 % of the chunk's model time.
Prints evaluations per second and wall times.

Usage: ``python benchmarks/bench_uq.py``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # measure the checkout this file is in (and so do workers)
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))

from optimise import Problem, load_study  # noqa: E402
from optimise.problem import SOBOL_OUTPUTS  # noqa: E402
from uq import evaluate as E  # noqa: E402
from uq.analyze import robustness as rob  # noqa: E402
from uq.analyze import sobol as sob  # noqa: E402
from uq.parallel import map_chunks  # noqa: E402
from uq.sample import montecarlo  # noqa: E402
from uq.sample import saltelli as sobol_sample  # noqa: E402


def main() -> None:
    # warm-up, untimed: the problem's set-up (which already runs the model: capture
    # tolerance, contact phase) and one run of every compiled kernel of the timed steps, so
    # a first run (empty numba cache) does not count its compilation in a timed step: the
    # model kernels, the bootstrap of the indices (uq.analyze.sobol), the MC statistics
    t_warm = time.perf_counter()
    cpu_warm = time.process_time()
    study = load_study(ROOT / "studies" / "sroc.yaml")
    problem = Problem(study)
    inputs = study.uncertain_inputs()
    x_nom = study.baseline().to_array()
    x_opt = np.array([0.09, 0.03004, 0.014634, 0.0015, 73.0, 2.3e-7])  # the sroc optimum
    U0 = montecarlo.sample(inputs.dim, 1000, 0)
    Y0 = E.outputs_under_inputs(problem.outputs, inputs, x_nom, U0)
    Uw = sobol_sample.sample(inputs.salib_problem(), 1 << 6, seed=1)
    Yw = E.outputs_under_inputs(problem.outputs, inputs, x_nom, Uw)
    sob.analyze(inputs.salib_problem(), {k: Yw[k] for k in SOBOL_OUTPUTS}, 1 << 6, bootstrap=10)
    rob.analyze(
        {"nominal": Y0, "optimum": E.outputs_under_inputs(problem.outputs, inputs, x_opt, U0)}
    )
    print(
        f"warm-up (set-up and first evaluations; compiles the kernels if the numba cache is "
        f"empty): "
        f"{time.perf_counter() - t_warm:.1f} s wall, {time.process_time() - cpu_warm:.1f} s CPU; "
        f"load average {os.getloadavg()[0]:.2f}"
    )
    print(f"{inputs.dim} uncertain inputs: {', '.join(inputs.names)}")
    results = {}
    for backend in ("sequential", "loky", "dask"):
        t0 = time.perf_counter()
        U = sobol_sample.sample(inputs.salib_problem(), 1 << 14, seed=1)
        parts = map_chunks(
            E.outputs_under_inputs,
            [U],
            extra=(problem.outputs, inputs, x_nom),
            chunk=1 << 15,
            backend_name=backend,
            workers=2,
        )
        Y = E.concat(parts)
        t_eval = time.perf_counter() - t0
        S = sob.analyze(
            inputs.salib_problem(), {k: Y[k] for k in SOBOL_OUTPUTS}, 1 << 14, bootstrap=100
        )
        t_sobol = time.perf_counter() - t0
        t1 = time.perf_counter()
        Um = montecarlo.sample(inputs.dim, 100_000, 2)
        Ym = {}
        for label, x in (("nominal", x_nom), ("optimum", x_opt)):
            Ym[label] = E.concat(
                map_chunks(
                    E.outputs_under_inputs,
                    [Um],
                    extra=(problem.outputs, inputs, x),
                    chunk=1 << 15,
                    backend_name=backend,
                    workers=2,
                )
            )
        rob.analyze(Ym)
        t_mc = time.perf_counter() - t1
        n_s, n_m = len(U), 2 * len(Um)
        results[backend] = (Y, S, Ym)
        same = ""
        if backend != "sequential":
            Y0, S0, Ym0 = results["sequential"]
            ok = all(np.array_equal(Y[k], Y0[k]) for k in Y0)
            ok &= all(
                np.array_equal(S.indices[o][q], S0.indices[o][q])
                for o in S0.indices
                for q in ("S1", "S1_conf", "ST", "ST_conf")
            )
            ok &= all(np.array_equal(Ym[c][k], Ym0[c][k]) for c in Ym0 for k in Ym0[c])
            same = "; bit-identical to sequential: " + ("yes" if ok else "NO")
        print(
            f"{backend:10s}: Sobol N=2^14 {n_s} evaluations {t_eval:.2f} s "
            f"({n_s / t_eval:.3g}/s), with indices {t_sobol:.2f} s; MC {n_m} paired "
            f"evaluations {t_mc:.2f} s ({n_m / t_mc:.3g}/s); total {t_sobol + t_mc:.2f} s "
            f"(target < 10 s){same}"
        )

    # per-chunk overhead: many chunks of a trivial function against few
    rate = n_s / t_eval_seq if (t_eval_seq := _seq_eval_time(problem, inputs, x_nom)) else 0.0
    z = np.zeros((1 << 12, 1))
    for backend in ("loky", "dask"):
        times = {}
        for k in (4, 256):
            best = np.inf
            for _ in range(2):  # best of two: the cores are shared
                t0 = time.perf_counter()
                map_chunks(np.sum, [z], chunk=len(z) // k, backend_name=backend, workers=2)
                best = min(best, time.perf_counter() - t0)
            times[k] = best
        per_chunk = max((times[256] - times[4]) / 252, 0.0)
        start = times[4] - 4 * per_chunk
        # the chunk pays when its model time (per worker: one numba thread) is 10x the overhead
        pays = 10 * per_chunk * rate / 2
        print(
            f"{backend:10s}: start-up {start:.2f} s, overhead {per_chunk * 1e3:.1f} ms per chunk; "
            f"chunks above ~{pays:.3g} evaluations keep it under 10 % (at {rate:.3g}/s on 2 cores)"
        )


def _seq_eval_time(problem, inputs, x):
    """Wall time of 2^15 rigid-body SROC evaluations in-process (numba threads)."""
    U = montecarlo.sample(inputs.dim, 1 << 15, 5)
    t0 = time.perf_counter()
    E.outputs_under_inputs(problem.outputs, inputs, x, U)
    return (time.perf_counter() - t0) * (1 << 14) * (inputs.dim + 2) / (1 << 15)


if __name__ == "__main__":
    main()
