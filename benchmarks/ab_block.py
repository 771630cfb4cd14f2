"""Before/after comparison of the coupled-block kernel in one process.

The block kernel's modules (``model/_block.py``, ``_modal.py``, ``_layout.py``) of a
baseline commit are exported with ``git show`` into a temporary package, compiled there
beside this checkout's, and both run ``model.simulate`` (rigid-body fidelity) on the
same designs: the baseline through its own ``block_stats`` (patched into
``model.simulate``), alternated with this checkout's, best of ``--repeat``. Printed:
designs per CPU second on one numba thread, designs per wall second on all threads, the
ratios, the largest relative difference of every output column, and the load average.

Usage: ``python benchmarks/ab_block.py [--base main] [--n 40000] [--repeat 7]
[--path off|on]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numba  # noqa: E402
from bench_model import random_designs, sroc_offset_mass  # noqa: E402

import model  # noqa: E402

SIM = sys.modules["model.simulate"]


def export_base(rev: str, into: Path) -> None:
    """The baseline's block kernel modules as package ``ab_base`` under ``into``."""
    pkg = into / "ab_base"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name in ("_block.py", "_modal.py", "_layout.py"):
        src = subprocess.run(
            ["git", "show", f"{rev}:model/{name}"], cwd=ROOT, check=True, capture_output=True
        ).stdout
        (pkg / name).write_bytes(src)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="main", help="baseline commit (default main)")
    ap.add_argument("--n", type=int, default=40000, help="designs")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--path", choices=("off", "on"), default="off", help="CM off / on the axis")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="ab_block_"))
    export_base(args.base, tmp)
    sys.path.insert(0, str(tmp))
    import ab_base._block as base

    new = SIM._block
    x = random_designs(args.n, np.random.default_rng(2026))
    mass = sroc_offset_mass() if args.path == "off" else model.MassProperties.bench_mockup()

    def run(mod):
        SIM._block = mod
        try:
            return model.simulate(x, mass, fidelity="rigid-body").data.copy()
        finally:
            SIM._block = new

    a, b = run(base), run(new)  # compile both
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.abs(a - b) / np.abs(a)
    rel[(a == b) | (np.isnan(a) & np.isnan(b))] = 0.0
    print(
        f"{args.path}-axis, {args.n} designs, base {args.base}; "
        f"bit-identical {np.array_equal(a, b, equal_nan=True)}"
    )
    print(
        "largest relative difference per output column: "
        + " ".join(f"{v:.1e}" for v in np.nanmax(rel, axis=(0, 1)))
    )
    for nthreads in (1, numba.config.NUMBA_NUM_THREADS):
        numba.set_num_threads(nthreads)
        clock = time.process_time if nthreads == 1 else time.perf_counter
        best = {"base": np.inf, "new": np.inf}
        for r in range(args.repeat):
            order = (("base", base), ("new", new)) if r % 2 == 0 else (("new", new), ("base", base))
            for name, mod in order:
                t0 = clock()
                run(mod)
                best[name] = min(best[name], clock() - t0)
        kind = "per CPU s, 1 thread" if nthreads == 1 else f"per wall s, {nthreads} threads"
        print(
            f"  designs {kind}: base {args.n / best['base']:.4g}, new {args.n / best['new']:.4g}, "
            f"x {best['base'] / best['new']:.3f} (load {os.getloadavg()[0]:.2f})"
        )


if __name__ == "__main__":
    main()
