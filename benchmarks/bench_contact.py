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
``python benchmarks/bench_contact.py [--quick] [--cases N] [--rtol R] [--base [REV]
[--rounds K]]`` (``--rtol``: the compiled path's tolerance, default that of
:func:`model.capture`, 1e-6).
Wall-clock timings on this machine are disturbed by other processes on the shared
cores (the load average is printed), hence also the CPU-clock figures;
numba compilation happens in a warm-up call and is excluded.

``--base REV`` (default ``HEAD~1``, the parent commit) compares the compiled path of
this checkout with that of commit REV in the same run, instead of item 2: REV's
``model/`` is extracted (``git archive``) to a folder of the temporary directory
(kept, with its own numba cache, so that a second comparison does not compile it
again), and K rounds (default 5) each time item 1 in a fresh process per checkout, in
alternating order (REV first in odd rounds); the medians of each checkout and their
ratio are printed. The one-thread CPU-clock figure is the most robust one on shared
cores.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# the checkout whose model/ is timed: this one, or the one a --child run names
_child = sys.argv.index("--child") + 1 if "--child" in sys.argv else 0
sys.path.insert(0, sys.argv[_child] if _child else str(ROOT))

import model  # noqa: E402
from model.contact_reference import reference_capture  # noqa: E402

DEG = np.pi / 180.0


def approaches(n: int, rng: np.random.Generator):
    return model.Approach(
        rng.uniform(-0.020, 0.020, n),
        rng.uniform(-5.0, 5.0, n) * DEG,
        rng.uniform(-0.003, 0.003, n),
        rng.uniform(0.005, 0.040, n),
        rng.uniform(-3.0, 3.0, n) * DEG,
    )


def time_compiled(n: int, rtol: float) -> dict:
    """Item 1: the compiled path on n cases, by the wall clock (best of 3, all numba
    threads) and on one numba thread by the CPU clock (best of 3)."""
    rng = np.random.default_rng(2026)
    a = approaches(n, rng)
    copts = dict(thrust=0.076, t_max=1.0, rtol=rtol)
    model.capture("rigid", None, model.Approach(0.01, 0.0), **copts)  # compile / warm up
    best, cpu = np.inf, np.nan
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        res = model.capture("rigid", None, a, post_latch=False, **copts)
        wall = time.perf_counter() - t0
        if wall < best:
            best, cpu = wall, time.process_time() - c0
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
    return dict(
        n=n,
        wall=best,
        cpu=cpu,
        cpu1=cpu1,
        steps=float(res.n_steps.mean()),
        captured=float(res.captured.mean()),
        model=model.__file__,
    )


def base_tree(rev: str) -> Path:
    """A folder holding ``model/`` of commit ``rev`` (extracted once, then reused)."""
    git = ["git", "-C", str(ROOT)]
    sha = subprocess.run(
        [*git, "rev-parse", "--verify", f"{rev}^{{commit}}"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    dest = Path(tempfile.gettempdir()) / f"bench_contact-{sha[:12]}"
    if not (dest / "model" / "__init__.py").exists():
        tar = subprocess.run([*git, "archive", "--format=tar", sha, "model"], capture_output=True)
        if tar.returncode:
            sys.exit(f"git archive {rev}: {tar.stderr.decode().strip()}")
        dest.mkdir(parents=True, exist_ok=True)
        with tarfile.open(fileobj=io.BytesIO(tar.stdout)) as tf:
            safe = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}
            tf.extractall(dest, **safe)
    return dest


def compare(rev: str, rounds: int, n: int, rtol: float) -> None:
    """Alternate item 1 on commit ``rev`` and on this checkout in fresh processes."""
    base = base_tree(rev)
    trees = {
        f"base {rev}": (base, dict(os.environ, NUMBA_CACHE_DIR=str(base / "numba-cache"))),
        "this checkout": (ROOT, dict(os.environ)),
    }
    runs: dict[str, list[dict]] = {k: [] for k in trees}
    print(f"machine: {os.cpu_count()} cores; base {rev} extracted in {base}")
    for r in range(rounds):
        order = list(trees) if r % 2 == 0 else list(trees)[::-1]
        for label in order:
            root, env = trees[label]
            cmd = [sys.executable, __file__, "--child", str(root)]
            cmd += ["--cases", str(n), "--rtol", repr(rtol)]
            p = subprocess.run(cmd, env=env, capture_output=True, text=True)
            if p.returncode:
                sys.exit(f"{label}: the timing run failed:\n{p.stderr[-3000:]}")
            d = json.loads(p.stdout.strip().splitlines()[-1])
            runs[label].append(d)
            print(
                f"round {r + 1} {label:>16}: {d['n'] / d['wall']:>9,.0f} cases/s wall, "
                f"{d['n'] / d['cpu1']:>9,.0f} cases per CPU second on one thread "
                f"(load {os.getloadavg()[0]:.2f}; {d['steps']:.1f} steps/case)"
            )
    med = {
        k: (
            float(np.median([d["n"] / d["wall"] for d in v])),
            float(np.median([d["n"] / d["cpu1"] for d in v])),
        )
        for k, v in runs.items()
    }
    for k, (w, c1) in med.items():
        print(f"median {k:>16}: {w:>9,.0f} cases/s wall, {c1:>9,.0f} cases per CPU second")
    (wb, cb), (wt, ct) = med.values()
    print(f"this checkout / base: {wt / wb:.3f} (wall), {ct / cb:.3f} (one thread, CPU clock)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 000 cases, 2 reference cases")
    ap.add_argument("--cases", type=int, default=None)
    ap.add_argument("--rtol", type=float, default=1e-6, help="compiled path's tolerance")
    ap.add_argument(
        "--base",
        nargs="?",
        const="HEAD~1",
        default=None,
        metavar="REV",
        help="compare the compiled path with commit REV's (default HEAD~1) instead of "
        "timing the reference",
    )
    ap.add_argument("--rounds", type=int, default=5, help="alternations of --base")
    ap.add_argument("--child", metavar="ROOT", help=argparse.SUPPRESS)  # one timing run
    args = ap.parse_args()
    n = args.cases or (2000 if args.quick else 20000)
    if args.child:
        print(json.dumps(time_compiled(n, args.rtol)))
        return
    if args.base:
        compare(args.base, args.rounds, n, args.rtol)
        return
    n_ref = 2 if args.quick else 5
    d = time_compiled(n, args.rtol)
    best, cpu, cpu1 = d["wall"], d["cpu"], d["cpu1"]
    rate = n / best
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    print(
        f"compiled contact path (rtol {args.rtol:g}): {n} cases in {best:.3f} s -> "
        f"{rate:,.0f} cases/s "
        f"(target >= 10,000 cases/s); mean {d['steps']:.0f} steps/case, "
        f"{100 * d['captured']:.0f} % latched within 1 s"
    )
    print(
        f"  CPU time {cpu:.3f} s = {cpu / best:.2f} cores on average -> "
        f"{n / cpu * os.cpu_count():,.0f} cases/s if both cores were free"
    )
    print(
        f"  one numba thread: {n / cpu1:,.0f} cases per CPU second "
        f"(x {os.cpu_count()} cores = {n / cpu1 * os.cpu_count():,.0f} cases/s)"
    )
    rng = np.random.default_rng(2026)
    a = approaches(n, rng)
    opts = dict(thrust=0.076, t_max=1.0)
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
