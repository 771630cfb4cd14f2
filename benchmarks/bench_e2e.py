"""The warm main job against another commit's, alternated in one session.

Whole processes of ``python -m optimise run <study> -q`` (default studies/sroc.yaml),
each into a new output folder, on a warm numba cache: this checkout, and the commit
given with ``--base`` checked out in a temporary git worktree (its own kernels are
compiled there once by ``python -m optimise warmup`` before any timing). The two
alternate (this, base, this, base, ...) so a drift of the machine's speed falls on
both. Printed per run: the wall time of the process and the stage timings of its
summary.json (``timings_s``: Optuna, polish, optimality check; ``uq.seconds``); then
the medians and the ratio this / base.

Usage: ``python benchmarks/bench_e2e.py [--base ef0a072] [--pairs 2] [--study PATH]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(tree: Path, study: str, out: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-m", "optimise", "run", study, "--out", str(out), "--fresh", "-q"],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"{tree}: run failed ({p.returncode}):\n{p.stderr[-2000:]}")
    s = json.loads((out / "summary.json").read_text())
    t = s["timings_s"]
    return {
        "wall_s": wall,
        "optuna_s": t.get("optuna_s"),
        "polish_s": t.get("polish_s"),
        "check_s": t.get("check_s"),
        "uq_s": s.get("uq", {}).get("seconds"),
        "objective": s["optimum"]["objective"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="ef0a072", help="the commit to compare with")
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--study", default="studies/sroc.yaml")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="cjw-e2e-") as tmp:
        tmp = Path(tmp)
        base = tmp / "base"
        subprocess.run(
            ["git", "worktree", "add", "--detach", "-q", str(base), a.base], cwd=ROOT, check=True
        )
        try:
            trees = {"this": ROOT, "base": base}
            for tree in trees.values():  # warm caches, untimed
                subprocess.run(
                    [sys.executable, "-m", "optimise", "warmup"],
                    cwd=tree,
                    env=dict(os.environ, PYTHONPATH=str(tree)),
                    check=True,
                    capture_output=True,
                )
            rows = {k: [] for k in trees}
            for i in range(a.pairs):
                for name, tree in trees.items():
                    r = _run(tree, a.study, tmp / f"{name}-{i}")
                    rows[name].append(r)
                    cells = "  ".join(
                        f"{k} {v:.1f}" if isinstance(v, float) and k != "objective" else ""
                        for k, v in r.items()
                    )
                    print(f"{name:5s} run {i + 1}: {cells} objective {r['objective']:.6f}")
            med = {k: statistics.median(r["wall_s"] for r in v) for k, v in rows.items()}
            print(
                f"median wall: this {med['this']:.1f} s, base ({a.base}) {med['base']:.1f} s, "
                f"ratio {med['this'] / med['base']:.2f}"
            )
        finally:
            subprocess.run(
                ["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, check=False
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
