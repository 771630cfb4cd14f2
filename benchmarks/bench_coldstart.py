"""The cold start of the main command: a first run on an empty numba cache against a warm run.

Whole processes of ``python -m optimise run <study> --fresh -q`` (default
studies/sroc.yaml), each into a new output folder:

* **first**: an empty ``NUMBA_CACHE_DIR`` (what a fresh checkout sees), with the
  compile helper of :mod:`optimise.warmup`;
* **warm**: a cache filled by an uncounted warm-up run;
* **first, no helper** (``--baseline``): an empty cache with ``CJW_NO_WARMUP=1``, the
  main process compiling every kernel itself, as before the helper;
* **after warmup**: an empty cache, then ``python -m optimise warmup`` (the README's
  set-up line; timed on its own and printed beside), then the run.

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
INSTALLED = "after warmup"
SLUG = {"first": "first", "warm": "warm", NO_HELPER: "nohelper", INSTALLED: "installed"}


def _run(study: Path | None, out: Path | None, cache: Path, *, helper: bool) -> tuple[float, float]:
    """One whole process: ``run`` of the study, or ``warmup`` when ``study`` is None."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    env.pop("CJW_NO_WARMUP", None)
    if not helper:
        env["CJW_NO_WARMUP"] = "1"
    cmd = [sys.executable, "-m", "optimise"]
    if study is None:
        cmd += ["warmup", "-q"]
    else:
        cmd += ["run", str(study), "--out", str(out), "--fresh", "-q"]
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
    kinds = ["first", "warm", INSTALLED] + ([NO_HELPER] if a.baseline else [])
    rows: dict[str, list[tuple[float, float]]] = {k: [] for k in kinds}
    setup: list[tuple[float, float]] = []  # the warmup command before each INSTALLED run
    with tempfile.TemporaryDirectory(prefix="cjw-cold-") as tmp:
        tmp = Path(tmp)
        warm = tmp / "warm-cache"
        print(f"warm-up (fills {warm}) ...", flush=True)
        _run(a.study, tmp / "out-warmup", warm, helper=True)
        for i in range(a.pairs):
            for k in kinds:
                slug = SLUG[k]
                cache = warm if k == "warm" else tmp / f"cache-{i}-{slug}"  # empty: a new path
                if k == INSTALLED:
                    setup.append(_run(None, None, cache, helper=True))
                    print(
                        f"round {i + 1}: {'warmup command':17s} {setup[-1][0]:6.1f} s wall "
                        f"{setup[-1][1]:6.1f} s CPU",
                        flush=True,
                    )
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
    sw = statistics.median(r[0] for r in setup)
    sc = statistics.median(r[1] for r in setup)
    print(f"  {'warmup command':17s} {sw:6.1f} s wall {sc:6.1f} s CPU (once, at set-up)")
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
    both = [
        (s[0] + f[0]) / m[0] for s, f, m in zip(setup, rows[INSTALLED], rows["warm"], strict=True)
    ]
    print(
        f"  warmup command + {INSTALLED} / warm: x {statistics.median(both):.2f} wall "
        f"(rounds {', '.join(f'{b:.2f}' for b in both)}): the compile time moved to set-up"
    )


if __name__ == "__main__":
    main()
