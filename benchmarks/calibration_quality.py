"""Measured quality of ``calibrate`` on the independent generator's campaigns.

Cases (``tests/generators/independent_bench.py``, which shares no code with
the project): clean campaigns; each library effect at about 3x and 10x its
noise-equivalent size (the size whose noise-free contribution to the
post-latch record has an RMS equal to the noise's white-equivalent sigma,
``noise_equivalent_size``); effects outside the library. Each case over
``--seeds`` seeds (default 20). Graded, per case:

* claims: the share of seeds claiming any library effect (clean and
  out-of-library cases), detection of the case's effect (library cases) and
  claims of other effects;
* ``unexplained: true`` (out-of-library cases);
* error after <= error before (F_z and T_y) in every seed;
* coverage: the share of seeds whose reported 95 % interval holds the truth,
  per identified parameter (k and c scales per design group; effect
  parameters whose law the fit shares with the generator).

Usage: ``python benchmarks/calibration_quality.py [--seeds 20] [--runs 4]
[--duration 2.0] [--cases clean,bias_load@10,...] [--markdown]``. Prints a
table (markdown with ``--markdown``, as in docs/calibration.md).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from optimise.campaign import load_campaign  # noqa: E402
from tests.generators import independent_bench as gen  # noqa: E402
from uq.calibrate import calibrate  # noqa: E402

#: generator effect -> library effect of the fit
LIB = {
    "frequency_dependent_loss": "frequency_dependent_loss",
    "cm_offset_coupling": "cm_offset_coupling",
    "bias_load": "bias_load",
    "hardening": "cubic_stiffness",
    "friction": "coulomb_friction",
    "channel_gain_mismatch": "channel_gain_mismatch",
}
OUTSIDE = {
    "support_mode_near_tilt": {"support_mode": {"ratio_to_tilt": 1.15, "zeta": 0.03}},
    "mains_pickup": {"mains_pickup": {"amplitude": 0.01}},
    "thermal_drift": {"thermal_drift": {"amplitude": 0.005, "tau": 2.0}},
}
_SIX = {
    "designs": gen.SIX_RUN_DESIGNS,
    "masses": gen.SIX_RUN_MASSES,
    "k_true": gen.SIX_RUN_K,
}


def _campaign_kwargs(effect: str | None, runs: int, duration: float) -> dict:
    kw = {"runs": runs, "duration": duration}
    if effect == "frequency_dependent_loss":
        for key, v in _SIX.items():
            kw[key] = [v[i % len(v)] for i in range(runs)]
    return kw


def _truth_effect_params(effect: str, truth: dict) -> dict:
    """Truth of the fit's parameters whose law matches the generator's."""
    e = truth["effects"].get(effect, {})
    if effect == "bias_load":
        return {"F_z": e.get("force", 0.0), "T_y": e.get("torque", 0.0)}
    if effect == "cm_offset_coupling":
        return {"delta_cm_z": truth["cm_offset"]["d_true"] - truth["cm_offset"]["d_declared"]}
    if effect == "channel_gain_mismatch":
        return {"g": e.get("g", 0.0)}
    return {}  # power-law loss, sinh hardening, Stribeck friction: other laws than the fit's


def _scale_truth(r: dict, truth: dict) -> dict:
    """True scales per design group: k_true / estimate; c_true / Eq. 8 at the true k."""
    out = {}
    eta = truth["loss_factor_declared"]
    runs = r["runs"]
    for s in ("k_x", "k_z", "k_theta", "c_x", "c_z", "c_theta"):
        j = ("x", "z", "theta").index(s.split("_", 1)[1])
        for g, ent in enumerate(r["parameters"][s]["per_design"]):
            i = runs.index(ent["runs"][0])
            tr = truth["runs"][i]
            k_true = tr["k"][j]
            if s.startswith("k"):
                val = k_true / r["parameters"]["k" + s[1:]]["estimate"][i]
            else:
                mj = np.diagonal(np.asarray(tr["mass_matrix"]))[j] if "mass_matrix" in tr else None
                if mj is None:
                    continue
                val = tr["c"][j] / (eta * math.sqrt(k_true * mj))
            out[(s, g)] = (val, ent)
    return out


def run_case(label, effects, kw, seeds, lib_effect=None, time_budget=None):
    rows = []
    for seed in seeds:
        with tempfile.TemporaryDirectory() as tmp:
            truth = gen.generate(tmp, effects, seed=seed, **kw)
            t0 = time.perf_counter()
            res = calibrate(load_campaign(tmp), progress=None, time_budget=time_budget)
            dt = time.perf_counter() - t0
        r = res.to_dict()
        found = {e["name"] for e in r["effects"]}
        cover, width, single = {}, {}, {}
        for (s, g), (val, ent) in _scale_truth(r, truth).items():
            if ent["identified"] and not (lib_effect == "frequency_dependent_loss" and s[0] == "c"):
                lo, hi = ent["interval"]
                cover[f"{s}[{g}]"] = bool(lo <= val <= hi)
                # the width over the primary law form's alone (uq.calibrate.modelform)
                lo1, hi1 = ent.get("single_form_interval", ent["interval"])
                width[f"{s}[{g}]"] = math.log(hi / lo) / math.log(hi1 / lo1)
                single[f"{s}[{g}]"] = bool(lo1 <= val <= hi1)
        if lib_effect in found:
            e = next(e for e in r["effects"] if e["name"] == lib_effect)
            tp = _truth_effect_params(next(iter(effects)) if effects else "", truth)
            for p in e["parameters"]:
                if p["name"] in tp and tp[p["name"]] is not None:
                    ivs = [p["interval"]] + (
                        [p["alternative_interval"]] if "alternative_interval" in p else []
                    )
                    cover[p["name"]] = any(lo <= tp[p["name"]] <= hi for lo, hi in ivs)
        eb, ea = r["error_before"], r["error_after"]
        rows.append(
            {
                "found": found,
                "unexplained": bool(r["unexplained"]),
                "improved": all(ea[c] <= eb[c] + 1e-12 for c in eb),
                "cover": cover,
                "width_ratio": width,
                "cover_single": single,
                "seconds": dt,
            }
        )
        print(
            f"  {label} seed {seed}: found {sorted(found) or '-'}, unexplained "
            f"{r['unexplained']}, {dt:.1f} s",
            file=sys.stderr,
            flush=True,
        )
    return rows


def summarise(label, kind, rows, lib_effect=None):
    n = len(rows)
    any_claim = sum(bool(r["found"]) for r in rows) / n
    det = sum(lib_effect in r["found"] for r in rows) / n if lib_effect else None
    other = sum(bool(r["found"] - {lib_effect}) for r in rows) / n
    unexpl = sum(r["unexplained"] for r in rows) / n
    improved = all(r["improved"] for r in rows)
    cov: dict[str, list[bool]] = {}
    for r in rows:
        for k, v in r["cover"].items():
            cov.setdefault(k, []).append(v)
    worst = min(((sum(v) / len(v), k, len(v)) for k, v in cov.items()), default=None)
    ratios = [w for r in rows for w in r.get("width_ratio", {}).values()]
    c_theta = [w for r in rows for k, w in r.get("width_ratio", {}).items() if "c_theta" in k]
    return {
        "case": label,
        "kind": kind,
        "seeds": n,
        "any_claim": any_claim,
        "detection": det,
        "other_claims": other,
        "unexplained": unexpl,
        "error_not_worse_all": improved,
        "coverage_min": worst,
        "coverage": {k: sum(v) / len(v) for k, v in cov.items()},
        "coverage_single_form": {
            k: sum(r["cover_single"][k] for r in rows if k in r.get("cover_single", {}))
            / max(1, sum(k in r.get("cover_single", {}) for r in rows))
            for k in cov
            if any(k in r.get("cover_single", {}) for r in rows)
        },
        "median_s": float(np.median([r["seconds"] for r in rows])),
        "width_ratio_median": float(np.median(ratios)) if ratios else None,
        "width_ratio_max": float(np.max(ratios)) if ratios else None,
        "width_ratio_c_theta_median": float(np.median(c_theta)) if c_theta else None,
    }


def table(summ, markdown=True):
    head = (
        "| case | seeds | claims any effect | detects its effect | other claims | "
        "unexplained | error after <= before | lowest coverage (parameter) | median s |"
    )
    lines = [head, "|" + "---|" * 9]
    for s in summ:
        det = "-" if s["detection"] is None else f"{100 * s['detection']:.0f} %"
        cov = "-"
        if s["coverage_min"] is not None:
            c, k, m = s["coverage_min"]
            cov = f"{100 * c:.0f} % ({k}, {m} seeds)"
        lines.append(
            f"| {s['case']} | {s['seeds']} | {100 * s['any_claim']:.0f} % | {det} | "
            f"{100 * s['other_claims']:.0f} % | {100 * s['unexplained']:.0f} % | "
            f"{'all seeds' if s['error_not_worse_all'] else 'NOT all'} | {cov} | "
            f"{s['median_s']:.1f} |"
        )
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--cases", default="", help="comma list, e.g. clean,bias_load@10,thermal_drift")
    ap.add_argument("--time-budget", type=float, default=None)
    args = ap.parse_args(argv)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    cases = [("clean", "clean", None, None)]
    order = [
        "frequency_dependent_loss",
        "cm_offset_coupling",
        "bias_load",
        "channel_gain_mismatch",
        "mains_pickup",
        "thermal_drift",
        "support_mode_near_tilt",
        "hardening",
        "friction",
    ]
    for e in order:  # the slow nonlinear cases last
        if e in LIB:
            for m in (3, 10):
                cases.append((f"{e}@{m}", "library", e, m))
        else:
            cases.append((e, "outside", e, None))
    if args.cases:
        want = set(args.cases.split(","))
        cases = [c for c in cases if c[0] in want]
    summ = []
    sizes = {}
    for label, kind, e, m in cases:
        if kind == "clean":
            kw = _campaign_kwargs(None, args.runs, args.duration)
            rows = run_case(label, {}, kw, seeds, time_budget=args.time_budget)
            summ.append(summarise(label, kind, rows))
        elif kind == "library":
            kw = _campaign_kwargs(e, args.runs, args.duration)
            if e not in sizes:
                sizes[e] = gen.noise_equivalent_size(e, seed=0, **kw)
                print(f"noise-equivalent size of {e}: {sizes[e]:.4g}", file=sys.stderr)
            eff = gen.sized_effect(e, m * sizes[e])
            rows = run_case(label, eff, kw, seeds, LIB[e], time_budget=args.time_budget)
            s = summarise(f"{e} at {m}x ({m * sizes[e]:.3g})", kind, rows, LIB[e])
            summ.append(s)
        else:
            kw = _campaign_kwargs(None, args.runs, args.duration)
            rows = run_case(label, OUTSIDE[e], kw, seeds, time_budget=args.time_budget)
            summ.append(summarise(label, kind, rows))
        print(table(summ[-1:]).splitlines()[-1], flush=True)
    print()
    print(
        f"{args.runs} runs x {args.duration:g} s at 1 kHz per campaign, seeds "
        f"{seeds[0]}-{seeds[-1]}"
    )
    print(table(summ))
    print()
    print(
        "interval width over the single law form's (log width ratio, every identified scale "
        "and seed; 1 = no model-form widening):"
    )
    for s in summ:
        if s["width_ratio_median"] is not None:
            ct = s["width_ratio_c_theta_median"]
            print(
                f"  {s['case']}: median {s['width_ratio_median']:.3f}, max "
                f"{s['width_ratio_max']:.3f}"
                + (f", c_theta median {ct:.3f}" if ct is not None else "")
            )
    print()
    print("coverage per parameter, reported interval (single law form's interval):")
    for s in summ:
        one = s["coverage_single_form"]
        print(
            f"  {s['case']}: "
            + ", ".join(
                f"{k} {100 * v:.0f} %" + (f" ({100 * one[k]:.0f} %)" if k in one else "")
                for k, v in sorted(s["coverage"].items())
            )
        )


if __name__ == "__main__":
    main()
