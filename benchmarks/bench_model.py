"""Benchmark of the model layer's exact, vectorised transient.

In one run, on the same random designs inside Table 1:

1. paper fidelity, 10^6 designs: stiffness + peaks + t_50/t_10 + frequencies;
2. rigid-body fidelity (planar, CM 85 mm behind the joint), 10^5 designs;
3. the reference ``solve_ivp`` path (RK45, max step 1 ms) on a handful of the
   same designs, per fidelity, giving the speed-up of the exact path;
4. 10^7 paper-fidelity designs in chunks, printing the peak resident memory.

Usage: ``python benchmarks/bench_model.py [--quick]``. Figures are printed;
the README records them. Timings are wall clock on this machine; numba
compilation happens in a warm-up call and is excluded.
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

import model
from model.design import BOUNDS, PARAMETERS
from model.reference import reference_peaks

LO = np.array([BOUNDS[p][0] for p in PARAMETERS])
HI = np.array([BOUNDS[p][1] for p in PARAMETERS])


def random_designs(n: int, rng: np.random.Generator) -> np.ndarray:
    x = LO + (HI - LO) * rng.random((n, 6))
    x[:, 1] = np.minimum(x[:, 1], x[:, 0] - 1e-3)  # keep d_i < d_e
    return x


def timed(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10x smaller sizes")
    args = ap.parse_args()
    scale = 10 if args.quick else 1
    rng = np.random.default_rng(2026)
    mass = model.MassProperties.bench_mockup()
    rows = []
    for fid, n in (("paper", 10**6 // scale), ("rigid-body", 10**5 // scale)):
        x = random_designs(n, rng)
        model.simulate(x[:64], mass, fidelity=fid)  # compile / warm up

        def run(x=x, fid=fid):
            # designs in, stiffness estimated inside (fused with the solution at paper fidelity)
            r = model.simulate(x, mass, fidelity=fid)
            return r.peak("F_z"), r.peak("T_y"), r.envelope_times, r.frequencies

        t_exact = timed(run)
        few = x[:5]
        t0 = time.perf_counter()
        reference_peaks(few, mass, fidelity=fid, t_end=3.0, rtol=1e-8, atol=1e-12)
        t_ivp = (time.perf_counter() - t0) / len(few)
        rate = n / t_exact
        rows.append((fid, n, t_exact, rate, 1 / t_ivp, rate * t_ivp))
    print(
        f"{'fidelity':12s} {'designs':>9s} {'time s':>8s} {'designs/s':>11s} "
        f"{'ivp cases/s':>12s} {'speed-up':>9s}"
    )
    for fid, n, t, rate, ivp, ratio in rows:
        print(f"{fid:12s} {n:9d} {t:8.3f} {rate:11.3g} {ivp:12.3g} {ratio:9.3g}")

    n_big = 10**7 // scale
    chunk = 1 << 17
    t0 = time.perf_counter()
    best = np.inf
    for start in range(0, n_big, chunk):
        x = random_designs(min(chunk, n_big - start), rng)
        for _, r in model.simulate_chunks(x, chunk_size=chunk, mass=mass):
            best = min(best, float(r.normalised_peak("F_z").min()))
    dt = time.perf_counter() - t0
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"chunked: {n_big} paper-fidelity designs in {dt:.1f} s "
        f"({n_big / dt:.3g} designs/s), peak RSS {peak_mib:.0f} MiB; "
        f"best F_z/v_i {best:.2f} N s/m"
    )


if __name__ == "__main__":
    main()
