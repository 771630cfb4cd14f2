"""Benchmark of the compiled soft-docking path (first contact -> latch).

In one run, on the same random approach states (bench spread: |x| <= 20 mm,
|theta| <= 5 deg, 5-40 mm/s closing, small lateral and angular rates), the
rigid joint of Table 3, the bench interface and the 76 mN fans:

1. the compiled path (numba, prange over cases, Tsitouras 5(4) at rtol
   1e-6 while a contact is on, exact steps in free flight) on N cases with a
   1 s contact window (t_max = 1 s from the start pose, which is 0.1 mm
   before first contact), post-latch ringing off, by the wall clock (best of
   3, all numba threads) and on one numba thread by the CPU clock;
2. the per-case ``solve_ivp`` reference (LSODA, events, Python right-hand
   side) on a few of the same cases, at its test tolerance (rtol 1e-10) and
   at the compiled path's (rtol 1e-6), giving the speed-ups.

Targets: >= 1e4 cases/s and >= 100x. Usage:
``python benchmarks/bench_contact.py [--quick] [--cases N] [--rtol R]`` (``--rtol``:
the compiled path's tolerance, default that of :func:`model.capture`, 1e-6).
Wall-clock timings on this machine are disturbed by other processes on the shared
cores (the load average is printed), hence also the CPU-clock figures;
numba compilation happens in a warm-up call and is excluded.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's model/

import model  # noqa: E402
from model.contact_reference import reference_capture  # noqa: E402

DEG = np.pi / 180.0


def approaches(n: int, rng: np.random.Generator) -> model.Approach:
    return model.Approach(
        rng.uniform(-0.020, 0.020, n),
        rng.uniform(-5.0, 5.0, n) * DEG,
        rng.uniform(-0.003, 0.003, n),
        rng.uniform(0.005, 0.040, n),
        rng.uniform(-3.0, 3.0, n) * DEG,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 000 cases, 2 reference cases")
    ap.add_argument("--cases", type=int, default=None)
    ap.add_argument("--rtol", type=float, default=1e-6, help="compiled path's tolerance")
    args = ap.parse_args()
    n = args.cases or (2000 if args.quick else 20000)
    n_ref = 2 if args.quick else 5
    rng = np.random.default_rng(2026)
    a = approaches(n, rng)
    opts = dict(thrust=0.076, t_max=1.0)
    copts = dict(opts, rtol=args.rtol)
    model.capture("rigid", None, model.Approach(0.01, 0.0), **copts)  # compile / warm up
    best, cpu = np.inf, np.nan
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        res = model.capture("rigid", None, a, post_latch=False, **copts)
        wall = time.perf_counter() - t0
        if wall < best:
            best, cpu = wall, time.process_time() - c0
    rate = n / best
    # one numba thread timed by the process's CPU clock (far less disturbed by
    # other jobs on the machine than the wall clock)
    nthreads = numba.get_num_threads()
    numba.set_num_threads(1)
    cpu1 = np.inf
    for _ in range(3):
        c0 = time.process_time()
        model.capture("rigid", None, a, post_latch=False, **copts)
        cpu1 = min(cpu1, time.process_time() - c0)
    numba.set_num_threads(nthreads)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    print(
        f"compiled contact path (rtol {args.rtol:g}): {n} cases in {best:.3f} s -> "
        f"{rate:,.0f} cases/s "
        f"(target >= 10,000 cases/s); mean {res.n_steps.mean():.0f} steps/case, "
        f"{100 * res.captured.mean():.0f} % latched within 1 s"
    )
    print(
        f"  CPU time {cpu:.3f} s = {cpu / best:.2f} cores on average -> "
        f"{n / cpu * os.cpu_count():,.0f} cases/s if both cores were free"
    )
    print(
        f"  one numba thread: {n / cpu1:,.0f} cases per CPU second "
        f"(x {os.cpu_count()} cores = {n / cpu1 * os.cpu_count():,.0f} cases/s)"
    )
    sub = model.Approach(*(np.asarray(getattr(a, f))[:n_ref] for f in a.__dataclass_fields__))
    for rtol in (1e-10, 1e-6):
        t0 = time.perf_counter()
        reference_capture("rigid", None, sub, rtol=rtol, **opts)
        per_case = (time.perf_counter() - t0) / n_ref
        print(
            f"solve_ivp reference (LSODA, rtol {rtol:g}): {per_case:.3f} s/case -> speed-up "
            f"{per_case * rate:,.0f}x (target >= 100x)"
        )


if __name__ == "__main__":
    main()
