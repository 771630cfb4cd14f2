"""Benchmark of ``calibrate`` on six-run campaigns (3 s per run at 1 kHz).

Campaigns from the independent generator (tests/generators), including the
out-of-library cases, and one from the virtual bench (the user's demo). Each
campaign is calibrated once after a warm-up that compiles the kernels; the
column ``declared fit s`` is the cheapest step alone (the declared model's
fit), for scale. Target: < 30 s per campaign.

Usage: ``python benchmarks/bench_calibrate.py [--cases clean,friction,...]``;
``--normal-equations friction:friction_z`` times one nonlinear fit with the block
normal equations against ``J.T @ J`` (alternated in one process);
``--linear-jacobian both`` calibrates each campaign with the linear fits' exact Jacobian
and with forward differences (``uq.calibrate.vpfit.LINEAR_JACOBIAN``), alternated in one
process, ``--repeat`` times. Every row prints wall and CPU seconds (``time.process_time``)
and the load average at its start.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import uq.calibrate.nlfit as nlfit  # noqa: E402
import uq.calibrate.solver as solver  # noqa: E402
import uq.calibrate.vpfit as vpfit  # noqa: E402
from optimise.bench import generate as bench_generate  # noqa: E402
from optimise.campaign_files import load_campaign  # noqa: E402
from tests.generators import independent_bench as gen  # noqa: E402
from uq.calibrate import calibrate  # noqa: E402
from uq.calibrate.engine import FitProblem  # noqa: E402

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
    ap.add_argument(
        "--long",
        default="",
        metavar="SECONDS",
        help="instead: time one 2-run bench campaign per comma-listed record length after "
        "latch (s, 1 kHz), and a 20-minute record's refusal (docs/calibration.md)",
    )
    ap.add_argument(
        "--normal-equations",
        default="",
        metavar="CASE:EFFECT",
        help="instead: one nonlinear fit of EFFECT on the six-run CASE campaign with the "
        "block J^T J and with J.T @ J, alternated three times in this process (CPU, wall)",
    )
    ap.add_argument(
        "--linear-jacobian",
        default="exact",
        choices=("exact", "forward", "both"),
        help="the linear fits' Jacobian: exact, forward differences, or both alternated",
    )
    ap.add_argument("--repeat", type=int, default=1, help="calibrations per campaign and mode")
    args = ap.parse_args(argv)
    if args.normal_equations:
        return normal_equations(*args.normal_equations.split(":"))
    if args.long:
        return long_records([float(v) for v in args.long.split(",")])
    cases = args.cases.split(",") if args.cases else CASES
    with tempfile.TemporaryDirectory() as tmp:
        warm = Path(tmp) / "warm"
        gen.CASES["friction"](warm, seed=0, runs=2, duration=0.5)
        calibrate(load_campaign(warm), progress=None)  # compile the kernels
        print(
            f"{'campaign (6 runs x 3 s, 1 kHz)':34s} {'jacobian':>8s} {'declared fit s':>14s} "
            f"{'calibrate s':>12s} {'cpu s':>7s} {'load':>5s}  found"
        )
        modes = ("exact", "forward") if args.linear_jacobian == "both" else (args.linear_jacobian,)
        rows = [(c, "generator") for c in cases] + [("bench: bias_load", "bench")]
        for label, src in rows:
            folder = Path(tmp) / label.replace(":", "").replace(" ", "_").replace("+", "_")
            if src == "generator":
                gen.CASES[label](folder, seed=1, runs=6, duration=3.0)
            else:
                bench_generate(folder, ["bias_load"], n_runs=6, duration=3.0, seed=1)
            camp = load_campaign(folder)
            for _ in range(args.repeat):
                for mode in modes:
                    vpfit.LINEAR_JACOBIAN = mode
                    t0 = time.perf_counter()
                    FitProblem(camp).fit((), update=False)
                    t_base = time.perf_counter() - t0
                    load = open("/proc/loadavg").read().split()[0]
                    c0, t0 = time.process_time(), time.perf_counter()
                    res = calibrate(camp, progress=None)
                    dt, dc = time.perf_counter() - t0, time.process_time() - c0
                    r = res.to_dict()
                    found = ", ".join(e["name"] for e in r["effects"]) or "none"
                    if r["unexplained"]:
                        found += f"; unexplained ({r['signature']['spectral_peak_Hz']:.1f} Hz)"
                    print(
                        f"{label:34s} {mode:>8s} {t_base:14.2f} {dt:12.1f} {dc:7.1f} {load:>5s}  "
                        f"{found}",
                        flush=True,
                    )
        vpfit.LINEAR_JACOBIAN = "exact"


def normal_equations(case: str, effect: str, repeats: int = 3) -> None:
    """One nonlinear fit with the block normal equations and with ``J.T @ J``, alternated."""
    lm = solver.levenberg_marquardt
    block = {"on": True}

    def patched(*a, gram=None, **kw):
        return lm(*a, gram=gram if block["on"] else None, **kw)

    nlfit.levenberg_marquardt = patched
    with tempfile.TemporaryDirectory() as tmp:
        gen.CASES[case](tmp, seed=1, runs=6, duration=3.0)
        P = FitProblem(load_campaign(tmp))
        up = P.fit(())
        start = {**up.p, "ics": up.ics}
        P.fit((effect,), start=start, max_nfev=1)  # compile
        rows = {True: [], False: []}
        for _ in range(repeats):
            for on in (False, True):
                block["on"] = on
                load = open("/proc/loadavg").read().split()[0]
                c0, w0 = time.process_time(), time.perf_counter()
                f = P.fit((effect,), start=start)
                rows[on].append(
                    (time.process_time() - c0, time.perf_counter() - w0, f.chi2, f.nfev, load)
                )
        nlfit.levenberg_marquardt = lm
    for on in (False, True):
        print(f"{'block J^T J' if on else 'J.T @ J':12s}", end="")
        for cpu, wall, _chi2, _nfev, load in rows[on]:
            print(f"  cpu {cpu:.2f} s wall {wall:.2f} s (load {load})", end="")
        print(f"  chi2 {np.mean([r[2] for r in rows[on]]):.6f} nfev {rows[on][0][3]}")


def _peak_rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def long_records(durations: list[float]) -> None:
    """Calibrate time against the record length; the refusal of a 20-minute record."""
    import numpy as np

    from optimise.campaign_files import HEADER, MAX_POST_LATCH
    from optimise.input_errors import InputFileError

    with tempfile.TemporaryDirectory() as tmp:
        warm = Path(tmp) / "warm"
        bench_generate(warm, [], n_runs=2, duration=1.0, seed=0)
        calibrate(load_campaign(warm), progress=None)
        print(f"{'record after latch':20s} {'samples':>8s} {'load s':>7s} {'calibrate s':>12s}")
        for d in durations:
            folder = Path(tmp) / f"d{d:g}"
            bench_generate(folder, [], n_runs=2, duration=d, seed=1)
            t0 = time.perf_counter()
            camp = load_campaign(folder)
            t_load = time.perf_counter() - t0
            t0 = time.perf_counter()
            calibrate(camp, progress=None)
            dt = time.perf_counter() - t0
            n = sum(len(r.t) for r in camp.runs)
            print(f"{f'2 runs x {d:g} s':20s} {n:8d} {t_load:7.2f} {dt:12.1f}", flush=True)
        big = Path(tmp) / "big"
        bench_generate(big, [], n_runs=1, duration=1.0, seed=1)
        rows = 1_200_000
        a = np.zeros((rows, 6))
        a[:, 0] = np.arange(rows) / 1000.0
        a[:, 3:] = np.nan
        a[::100, 3:] = 0.0
        a[:, 1] = 1e-3 * np.sin(a[:, 0])
        np.savetxt(big / "run01.csv", a, delimiter=",", header=",".join(HEADER), comments="")
        rss0 = _peak_rss_mb()
        t0 = time.perf_counter()
        try:
            load_campaign(big)
            msg = "accepted (unexpected)"
        except InputFileError as e:
            msg = str(e)[:90] + "..."
        dt = time.perf_counter() - t0
        print(
            f"20-minute 1 kHz record ({rows} rows, limit {MAX_POST_LATCH} after latch): "
            f"refused in {dt:.2f} s, peak RSS {_peak_rss_mb():.0f} MB (before: {rss0:.0f} MB): "
            f"{msg}"
        )


if __name__ == "__main__":
    main()
