"""Benchmark of ``calibrate`` on virtual-bench campaigns of 6 runs x 3 s at 1 kHz.

Each campaign is calibrated once; the baseline of the same run is the
declared-model fit alone (the cheapest step), so the ratio shows what the
residual analysis and the forward selection cost on top of it.

Usage: ``python benchmarks/bench_calibrate.py``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from uq.calibrate.fit import Calibrator, Hypothesis

from optimise.bench import generate
from optimise.campaign import load_campaign
from uq.calibrate import calibrate

CASES = [
    ("no effect", [], {}),
    ("bias_load", ["bias_load"], {}),
    ("cubic_stiffness", ["cubic_stiffness"], {}),
    ("coulomb_friction", ["coulomb_friction"], {}),
    (
        "frequency_dependent_loss (3 masses)",
        ["frequency_dependent_loss"],
        {"masses": [1.6, 2.3, 3.4]},
    ),
    ("bias_load + channel_gain_mismatch", ["bias_load", "channel_gain_mismatch"], {}),
    ("support_resonance (outside the library)", ["support_resonance"], {}),
]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        warm = Path(tmp) / "warm"
        generate(warm, ["bias_load"], n_runs=2, duration=0.5, seed=0)
        calibrate(load_campaign(warm), progress=None)  # compile the kernels
        print(
            f"{'campaign (6 runs x 3 s, 1 kHz)':42s} {'declared fit s':>14s} "
            f"{'calibrate s':>12s}  found"
        )
        for label, effects, kw in CASES:
            folder = Path(tmp) / label.split()[0]
            generate(folder, effects, n_runs=6, duration=3.0, seed=1, **kw)
            camp = load_campaign(folder)
            t0 = time.perf_counter()
            Calibrator(camp).fit(Hypothesis((), update=False))
            t_base = time.perf_counter() - t0
            t0 = time.perf_counter()
            res = calibrate(camp, progress=None)
            dt = time.perf_counter() - t0
            found = ", ".join(e["name"] for e in res["effects"]) or "none"
            if res["unexplained"]:
                found += f"; unexplained line {res['signature']['spectral_peak_Hz']:.1f} Hz"
            print(f"{label:42s} {t_base:14.2f} {dt:12.1f}  {found}")


if __name__ == "__main__":
    main()
