"""Benchmark of the model layer's exact, vectorised transient.

In one run, on the same random designs inside Table 1:

1. paper fidelity, 10^6 designs: stiffness + peaks + t_50/t_10 + frequencies;
2. rigid-body fidelity (planar, bench mock-up: CM 85 mm behind the joint, on
   its axis; x-theta is a 2-DoF block), 10^5 designs;
3. rigid-body fidelity with the CM off the joint axis (the SROC chaser of
   studies/sroc.yaml with a 5 mm lateral CM offset: x, z, theta form one
   3-DoF block), 10^5 designs;
4. the reference ``solve_ivp`` path (RK45, max step 1 ms) on a handful of the
   same designs, per path, giving the speed-up of the exact path;
5. a machine-limit loop per path: the same number of transcendental calls
   (exp, pow, log, sin, cos, atan2, acos of libm, and the branch-free SIMD
   vexp / vlog / vatan2 of model._vmath) per design as the kernel makes (counted
   by running the kernels as plain Python with counting functions on 50 of the
   designs, after the imports), compiled, parallel, on the same design arrays
   (the vexp / vlog / vatan2 calls over blocks of designs, in SIMD lanes as in
   the kernel); the
   kernel's throughput is printed as a fraction of it;
6. designs per CPU second of each path on one numba thread (steadier than the wall
   clock on a shared machine);
7. 10^7 paper-fidelity designs in chunks, printing the peak resident memory.

``--compile`` instead measures the kernels' cold compilation: a fresh process
with an empty numba cache (a temporary ``NUMBA_CACHE_DIR``) evaluates the
paper path and both rigid-body paths on 64 designs, and prints the CPU seconds
of numba's ``numba:compile`` events per kernel (nested compilations indented
under their caller, and included in its figure).

The load average (``os.getloadavg``) is printed before and after, and numba's
SVML state (off with the pip llvmlite, whose LLVM lacks the SVML patch).

Usage: ``python benchmarks/bench_model.py [--quick | --compile]``. Figures are printed
with their targets; the README records them. Timings are wall clock on this
machine (2 cores shared: compare figures of one run only); numba
compilation happens in a warm-up call and is excluded.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit, prange

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # measure the checkout this file is in

import model  # noqa: E402
from model._vmath import vatan2, vexp, vlog  # noqa: E402
from model.design import BOUNDS, PARAMETERS  # noqa: E402
from model.reference import reference_peaks  # noqa: E402

LO = np.array([BOUNDS[p][0] for p in PARAMETERS])
HI = np.array([BOUNDS[p][1] for p in PARAMETERS])
FUNCS = ("exp", "pow", "log", "sin", "cos", "atan2", "acos", "vexp", "vlog", "vatan2")


def random_designs(n: int, rng: np.random.Generator) -> np.ndarray:
    x = LO + (HI - LO) * rng.random((n, 6))
    x[:, 1] = np.minimum(x[:, 1], x[:, 0] - 1e-3)  # keep d_i < d_e
    return x


def sroc_offset_mass() -> model.MassProperties:
    """The SROC chaser (studies/sroc.yaml) with its CM 5 mm off the joint axis in x."""
    return model.MassProperties(20.0, [0.278, 0.278, 0.170], [0.005, 0.0, -0.21], "SROC +5 mm")


PATHS = {  # label: (fidelity, mass, designs, target designs/s, target speed-up)
    "paper": ("paper", model.MassProperties.bench_mockup, 10**6, 5e6, 1e6),
    "rigid-body": ("rigid-body", model.MassProperties.bench_mockup, 10**5, 5e5, 1e5),
    "off-axis 3-DoF": ("rigid-body", sroc_offset_mass, 10**5, 3e5, None),
}


def timed(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def cpu_rate(fn, n: int, repeat: int = 3) -> float:
    """Designs per CPU second of ``fn`` on one numba thread: on a shared machine the
    process's CPU time is far steadier than the wall clock."""
    import numba

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        best = np.inf
        for _ in range(repeat):
            t0 = time.process_time()
            fn()
            best = min(best, time.process_time() - t0)
    finally:
        numba.set_num_threads(threads)
    return n / best


# ----------------------------------------------------------------- machine limit

_COUNTER = r"""
import json, math, os, sys
import numpy as np
sys.path.insert(0, {root!r})
counts = dict.fromkeys({funcs!r}, 0.0)
def wrap(mod, name, key, per_complex=None):
    f = getattr(mod, name)
    def g(*a):
        n = np.size(a[0]) if a else 1
        if per_complex and np.iscomplexobj(a[0]):
            for k in per_complex:
                counts[k] += n
        else:
            counts[key] += n
        return f(*a)
    setattr(mod, name, g)
for name in ("exp", "log", "sin", "cos", "atan2", "acos", "pow", "atanh", "cosh", "sinh"):
    wrap(math, name, {{"atanh": "log", "cosh": "exp", "sinh": "exp"}}.get(name, name))
wrap(np, "exp", "exp", per_complex=("exp", "sin", "cos"))  # complex exp = exp + sin + cos
wrap(np, "log", "log")
import model
import model._chi_kernel as ck
import model._sdof as sd
for mod in (ck, sd):  # the branch-free SIMD exp / log / atan2 of model._vmath
    for name in ("vexp", "vlog", "vatan2"):
        if hasattr(mod, name):
            wrap(mod, name, name)
for k in counts:  # not the module constants computed at import
    counts[k] = 0.0
x = np.asarray(json.loads(sys.argv[1]))
fid, which = sys.argv[2], sys.argv[3]
mass = model.MassProperties.bench_mockup() if which == "bench" else model.MassProperties(
    20.0, [0.278, 0.278, 0.170], [0.005, 0.0, -0.21])
model.simulate(x, mass, fidelity=fid)
print(json.dumps({{k: v / len(x) for k, v in counts.items()}}))
"""


def transcendental_counts(x: np.ndarray, fidelity: str, which: str) -> dict[str, float]:
    """Mean transcendental calls per design of the kernels (run with numba's JIT off)."""
    code = _COUNTER.format(root=str(ROOT), funcs=FUNCS)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    r = subprocess.run(
        [sys.executable, "-c", code, json.dumps(x.tolist()), fidelity, which],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return json.loads(r.stdout.strip().splitlines()[-1])


@njit(parallel=True, cache=True)
def _limit_loop(x, n_exp, n_pow, n_log, n_sin, n_cos, n_atan2, n_acos):
    """The same number of transcendental calls per design, on the same design arrays."""
    N = x.shape[0]
    out = np.empty(N)
    for i in prange(N):
        s = 0.0
        for j in range(n_exp):
            s += math.exp(-x[i, j % 6] * (j + 1.0))
        for j in range(n_pow):
            s += x[i, j % 6] ** (0.5 + 0.1 * j)
        for j in range(n_log):
            s += math.log(x[i, j % 6] + j)
        for j in range(n_sin):
            s += math.sin(x[i, j % 6] * (j + 1.0))
        for j in range(n_cos):
            s += math.cos(x[i, j % 6] * (j + 1.0))
        for j in range(n_atan2):
            s += math.atan2(x[i, j % 6], j + 1.0)
        for j in range(n_acos):
            s += math.acos(x[i, j % 6] / (j + 2.0))
        out[i] = s
    return out


@njit(parallel=True, cache=True, error_model="numpy")
def _limit_loop_simd(xt, n_vexp, n_vlog, n_vatan2, out):
    """The kernel's vexp / vlog / vatan2 calls per design, over blocks of designs (vectorised
    as in the kernel), added to ``out``; ``xt`` is the (6, N) transposed designs."""
    N = xt.shape[1]
    nch = (N + 255) // 256
    for ch in prange(nch):
        i0 = ch * 256
        i1 = min(N, i0 + 256)
        for j in range(n_vexp):
            c = -(j + 1.0)
            for i in range(i0, i1):
                out[i] += vexp(c * xt[j % 6, i])
        for j in range(n_vlog):
            for i in range(i0, i1):
                out[i] += vlog(xt[j % 6, i] + j)
        for j in range(n_vatan2):
            for i in range(i0, i1):
                out[i] += vatan2(xt[j % 6, i] - 0.05, xt[(j + 1) % 6, i] - 0.01)


def limit_rate(x: np.ndarray, counts: dict[str, float]) -> float:
    """Designs/s of the loops making the kernel's transcendental calls on the same designs."""
    n = [int(round(counts[f])) for f in FUNCS[:7]]
    nv = [int(round(counts[f])) for f in FUNCS[7:]]
    xt = np.ascontiguousarray(x.T)

    def run():
        out = _limit_loop(x, *n)
        if any(nv):
            _limit_loop_simd(xt, *nv, out)
        return out

    _limit_loop(x[:64], *n)
    _limit_loop_simd(xt[:, :64].copy(), *nv, np.zeros(64))  # compile
    return len(x) / timed(run)


# ----------------------------------------------------------------- cold compilation

_COMPILE = r"""
import sys, time
sys.path.insert(0, {root!r})
import numpy as np
from numba.core import event
stack, rows = [], []
class Timer(event.Listener):
    def on_start(self, ev):
        stack.append((ev.data["dispatcher"].py_func.__qualname__, time.process_time()))
    def on_end(self, ev):
        name, t0 = stack.pop()
        rows.append((len(stack), name, time.process_time() - t0))
event.register("numba:compile", Timer())
import model
sys.path.insert(0, {bench!r})
from bench_model import random_designs, sroc_offset_mass
x = random_designs(64, np.random.default_rng(1))
t0 = time.process_time()
model.simulate(x, model.MassProperties.bench_mockup(), fidelity="paper")
t1 = time.process_time()
model.simulate(x, model.MassProperties.bench_mockup(), fidelity="rigid-body")
model.simulate(x, sroc_offset_mass(), fidelity="rigid-body")
t2 = time.process_time()
for depth, name, t in reversed(rows):
    if t >= 0.2 or depth == 0:
        print(f"  {{'  ' * depth}}{{name:28s}} {{t:6.2f}} s")
print(f"  paper path {{t1 - t0:.1f}} s CPU, rigid-body paths {{t2 - t1:.1f}} s CPU")
"""


def compile_times() -> None:
    """Cold compilation of the model kernels, CPU s, in a fresh process with an empty cache."""
    import tempfile

    code = _COMPILE.format(root=str(ROOT), bench=str(Path(__file__).resolve().parent))
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        print(f"load average {os.getloadavg()[0]:.2f} (1 min); numba:compile CPU seconds:")
        subprocess.run([sys.executable, "-c", code], env=env, check=True)
    print(f"load average {os.getloadavg()[0]:.2f} (1 min)")


# ----------------------------------------------------------------- main


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10x smaller sizes")
    ap.add_argument("--compile", action="store_true", help="cold compile times only")
    args = ap.parse_args()
    if args.compile:
        compile_times()
        return
    scale = 10 if args.quick else 1
    rng = np.random.default_rng(2026)
    import llvmlite.binding as llvm
    import numba

    print(
        f"load average {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores; numba "
        f"{numba.__version__}, SVML in use {numba.config.USING_SVML} "
        f"(llvmlite built with SVML: {llvm.targets.has_svml()})"
    )
    rows = []
    for label, (fid, make_mass, n, target, sp_target) in PATHS.items():
        n //= scale
        mass = make_mass()
        x = random_designs(n, rng)
        model.simulate(x[:64], mass, fidelity=fid)  # compile / warm up

        def run(x=x, fid=fid, mass=mass):
            # designs in, stiffness estimated inside (fused with the solution at paper fidelity)
            r = model.simulate(x, mass, fidelity=fid)
            return r.peak("F_z"), r.peak("T_y"), r.envelope_times, r.frequencies

        t_exact = timed(run)
        per_cpu = cpu_rate(run, n)
        few = x[:5]
        t0 = time.perf_counter()
        reference_peaks(few, mass, fidelity=fid, t_end=3.0, rtol=1e-8, atol=1e-12)
        t_ivp = (time.perf_counter() - t0) / len(few)
        which = "sroc" if "off-axis" in label else "bench"
        counts = transcendental_counts(x[:50], fid, which)
        lim = limit_rate(x, counts)
        rate = n / t_exact
        ivp_ratio = rate * t_ivp
        rows.append((label, n, t_exact, rate, target, ivp_ratio, sp_target, lim, counts, per_cpu))
    print(
        f"{'path':15s} {'designs':>8s} {'time s':>7s} {'designs/s':>10s} {'target':>8s} "
        f"{'x target':>8s} {'vs ivp':>8s} {'target':>7s} {'limit/s':>9s} {'of limit':>8s}"
    )
    for label, n, t, rate, target, ratio, sp_t, lim, _, _ in rows:
        sp = f"{sp_t:7.0e}" if sp_t else f"{'-':>7s}"
        print(
            f"{label:15s} {n:8d} {t:7.3f} {rate:10.3g} {target:8.0e} {rate / target:8.2f} "
            f"{ratio:8.3g} {sp} {lim:9.3g} {rate / lim:8.2f}"
        )
    for label, *_, per_cpu in rows:
        print(f"  {label}: {per_cpu:.3g} designs per CPU second on one numba thread")
    for label, *_, counts, _ in rows:
        print(
            f"  transcendental calls per design, {label}: "
            + ", ".join(f"{k} {v:.1f}" for k, v in counts.items() if v)
        )

    print(f"load average {os.getloadavg()[0]:.2f} (1 min)")
    mass = model.MassProperties.bench_mockup()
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
