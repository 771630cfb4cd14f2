"""The cold start of the main command: a first run on an empty numba cache against a warm run.

Whole processes of ``python -m optimise run <study> --fresh -q`` (default
studies/sroc.yaml), each into a new output folder:

* **first**: an empty ``NUMBA_CACHE_DIR`` (what a fresh checkout sees), with the
  compile helper of :mod:`optimise.warmup`;
* **warm**: a cache filled by an uncounted warm-up run;
* **first, no helper** (``--baseline``): an empty cache with ``CJW_NO_WARMUP=1``, the
  main process compiling every kernel itself, as before the helper.

The three are alternated (first, warm, first-no-helper, first, warm, ...) so a drift of
the machine's speed falls on all of them; each process's wall time and CPU time (user +
system of the process and its children, the helper included) are recorded, and the
medians and the ratios first / warm are printed with the target (first <= 1.3 x warm,
issue 11).

Usage: ``python benchmarks/bench_coldstart.py [--pairs 2] [--baseline] [--study PATH]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = 1.3
NO_HELPER = "first, no helper"
SLUG = {"first": "first", "warm": "warm", NO_HELPER: "nohelper"}


def _run(study: Path, out: Path, cache: Path, *, helper: bool) -> tuple[float, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    env.pop("CJW_NO_WARMUP", None)
    if not helper:
        env["CJW_NO_WARMUP"] = "1"
    cmd = [sys.executable, "-m", "optimise", "run", str(study), "--out", str(out), "--fresh", "-q"]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=2, help="counted rounds (default 2)")
    ap.add_argument("--baseline", action="store_true", help="also first runs without the helper")
    ap.add_argument("--study", type=Path, default=ROOT / "studies" / "sroc.yaml")
    a = ap.parse_args(argv)
    kinds = ["first", "warm"] + ([NO_HELPER] if a.baseline else [])
    rows: dict[str, list[tuple[float, float]]] = {k: [] for k in kinds}
    with tempfile.TemporaryDirectory(prefix="cjw-cold-") as tmp:
        tmp = Path(tmp)
        warm = tmp / "warm-cache"
        print(f"warm-up (fills {warm}) ...", flush=True)
        _run(a.study, tmp / "out-warmup", warm, helper=True)
        for i in range(a.pairs):
            for k in kinds:
                slug = SLUG[k]
                cache = warm if k == "warm" else tmp / f"cache-{i}-{slug}"  # empty: a new path
                w, c = _run(a.study, tmp / f"out-{i}-{slug}", cache, helper=k != NO_HELPER)
                rows[k].append((w, c))
                print(f"round {i + 1}: {k:17s} {w:6.1f} s wall {c:6.1f} s CPU", flush=True)
    med = {
        k: (statistics.median(r[0] for r in v), statistics.median(r[1] for r in v))
        for k, v in rows.items()
    }
    load = os.getloadavg()[0]
    print(f"\nmain command {a.study.name}, medians of {a.pairs} rounds (load {load:.2f}):")
    for k, (w, c) in med.items():
        print(f"  {k:17s} {w:6.1f} s wall {c:6.1f} s CPU")
    ww, wc = med["warm"]
    for k in kinds:
        if k == "warm":
            continue
        per = [f"{f[0] / m[0]:.2f}" for f, m in zip(rows[k], rows["warm"], strict=True)]
        verdict = "met" if med[k][0] / ww <= TARGET else "NOT met"
        print(
            f"  {k} / warm: x {med[k][0] / ww:.2f} wall (rounds {', '.join(per)}), "
            f"x {med[k][1] / wc:.2f} CPU; target x {TARGET} wall: {verdict}"
        )


if __name__ == "__main__":
    main()
