"""Benchmark of ``calibrate`` on six-run campaigns (3 s per run at 1 kHz).

Campaigns from the independent generator (tests/generators), including the
out-of-library cases, and one from the virtual bench (the user's demo). Each
campaign is calibrated once after a warm-up that compiles the kernels; the
column ``declared fit s`` is the cheapest step alone (the declared model's
fit), for scale. Target: < 30 s per campaign.

Usage: ``python benchmarks/bench_calibrate.py [--cases clean,friction,...]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from optimise.bench import generate as bench_generate  # noqa: E402
from optimise.campaign import load_campaign  # noqa: E402
from tests.generators import independent_bench as gen  # noqa: E402
from uq.calibrate import calibrate  # noqa: E402
from uq.calibrate.engine import Problem  # noqa: E402

CASES = [
    "clean",
    "strongly_coloured_noise",
    "designs_masses_clean",
    "frequency_dependent_loss",
    "cm_offset_coupling",
    "bias_load",
    "bias_load+cm_offset_coupling",
    "hardening",
    "friction",
    "channel_gain_mismatch",
    "support_mode_near_tilt",
    "support_mode_23hz",
    "mains_pickup",
    "thermal_drift",
]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="", help="comma list of generator cases (default all)")
    args = ap.parse_args(argv)
    cases = args.cases.split(",") if args.cases else CASES
    with tempfile.TemporaryDirectory() as tmp:
        warm = Path(tmp) / "warm"
        gen.CASES["friction"](warm, seed=0, runs=2, duration=0.5)
        calibrate(load_campaign(warm), progress=None)  # compile the kernels
        print(
            f"{'campaign (6 runs x 3 s, 1 kHz)':34s} {'declared fit s':>14s} "
            f"{'calibrate s':>12s}  found"
        )
        rows = [(c, "generator") for c in cases] + [("bench: bias_load", "bench")]
        for label, src in rows:
            folder = Path(tmp) / label.replace(":", "").replace(" ", "_").replace("+", "_")
            if src == "generator":
                gen.CASES[label](folder, seed=1, runs=6, duration=3.0)
            else:
                bench_generate(folder, ["bias_load"], n_runs=6, duration=3.0, seed=1)
            camp = load_campaign(folder)
            t0 = time.perf_counter()
            Problem(camp).fit((), update=False)
            t_base = time.perf_counter() - t0
            t0 = time.perf_counter()
            res = calibrate(camp, progress=None)
            dt = time.perf_counter() - t0
            r = res.to_dict()
            found = ", ".join(e["name"] for e in r["effects"]) or "none"
            if r["unexplained"]:
                found += f"; unexplained ({r['signature']['spectral_peak_Hz']:.1f} Hz)"
            print(f"{label:34s} {t_base:14.2f} {dt:12.1f}  {found}", flush=True)


if __name__ == "__main__":
    main()
