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
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from optimise.campaign_files import load_campaign  # noqa: E402
from tests.generators import independent_bench as gen  # noqa: E402
from uq.calibrate import calibrate  # noqa: E402

#: generator effect -> the library's per-DoF effects of the fit it may appear as
LIB = {
    "frequency_dependent_loss": ("frequency_dependent_loss",),
    "cm_offset_coupling": ("cm_offset_coupling",),
    "bias_load": ("bias_F_z", "bias_T_y"),
    "hardening": ("hardening_z", "hardening_theta"),
    "friction": ("friction_z", "friction_theta"),
    "channel_gain_mismatch": ("channel_gain_mismatch",),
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


def expected_effects(truth: dict) -> set[str]:
    """The library effects a campaign's truth carries, per DoF (from the generator's
    parameters: a level of 0 on a DoF is no effect there)."""
    out = set()
    for name, e in truth["effects"].items():
        if name == "friction":
            if e.get("F_c", 0.0):
                out.add("friction_z")
            if e.get("T_c", 0.0):
                out.add("friction_theta")
        elif name == "bias_load":
            if e.get("force", 0.0):
                out.add("bias_F_z")
            if e.get("torque", 0.0):
                out.add("bias_T_y")
        elif name == "hardening":
            hz, ht = e.get("h_z", e.get("h", 0.0)), e.get("h_theta", e.get("h", 0.0))
            if hz:
                out.add("hardening_z")
            if ht:
                out.add("hardening_theta")
        elif name == "cm_offset_coupling":
            if e.get("d_true") != e.get("d_declared"):
                out.add("cm_offset_coupling")
        elif name in LIB:
            out.add(name)
    return out


def _truth_effect_params(effect: str, truth: dict) -> dict:
    """Truth of the fit's parameters whose law matches the generator's, per library effect."""
    eff = truth["effects"]
    if effect == "bias_F_z":
        return {"F_z": eff.get("bias_load", {}).get("force", 0.0)}
    if effect == "bias_T_y":
        return {"T_y": eff.get("bias_load", {}).get("torque", 0.0)}
    if effect == "cm_offset_coupling":
        return {"delta_cm_z": truth["cm_offset"]["d_true"] - truth["cm_offset"]["d_declared"]}
    if effect == "channel_gain_mismatch":
        return {"g": eff.get("channel_gain_mismatch", {}).get("g", 0.0)}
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


def run_case(label, make, seeds, time_budget=None):
    """Calibrate the campaign ``make(folder, seed)`` writes, for each seed."""
    rows = []
    for seed in seeds:
        with tempfile.TemporaryDirectory() as tmp:
            truth = make(tmp, seed)
            t0 = time.perf_counter()
            res = calibrate(load_campaign(tmp), progress=None, time_budget=time_budget)
            dt = time.perf_counter() - t0
        r = res.to_dict()
        found = {e["name"] for e in r["effects"]}
        want = expected_effects(truth)
        cover, width, single = {}, {}, {}
        loss = "frequency_dependent_loss" in want
        for (s, g), (val, ent) in _scale_truth(r, truth).items():
            if ent["identified"] and not (loss and s[0] == "c"):
                lo, hi = ent["interval"]
                cover[f"{s}[{g}]"] = bool(lo <= val <= hi)
                # the width over the primary law form's alone (uq.calibrate.modelform)
                lo1, hi1 = ent.get("single_form_interval", ent["interval"])
                width[f"{s}[{g}]"] = math.log(hi / lo) / math.log(hi1 / lo1)
                single[f"{s}[{g}]"] = bool(lo1 <= val <= hi1)
        for e in r["effects"]:
            if e["name"] not in want:
                continue
            tp = _truth_effect_params(e["name"], truth)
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
                "want": want,
                "unexplained": bool(r["unexplained"]),
                "improved": all(ea[c] <= eb[c] + 1e-12 for c in eb),
                "cover": cover,
                "width_ratio": width,
                "cover_single": single,
                "seconds": dt,
                "runs": len(r["runs"]),
            }
        )
        print(
            f"  {label} seed {seed}: found {sorted(found) or '-'} (truth {sorted(want) or '-'}), "
            f"unexplained {r['unexplained']}, {dt:.1f} s",
            file=sys.stderr,
            flush=True,
        )
    return rows


def summarise(label, kind, rows):
    n = len(rows)
    any_claim = sum(bool(r["found"]) for r in rows) / n
    lib = kind == "library"
    det = sum(bool(r["found"] & r["want"]) for r in rows) / n if lib else None
    det_all = sum(r["want"] <= r["found"] for r in rows) / n if lib else None
    other = sum(bool(r["found"] - r["want"]) for r in rows) / n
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
        "runs": sorted({r["runs"] for r in rows}),
        "any_claim": any_claim,
        "detection": det,
        "detection_every_dof": det_all,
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


def verdict(s) -> str:
    """Whether a row meets its targets (clean and shape rows: no claim in >= 95 %;
    library rows at 10x and fixed sizes: detection >= 90 %; outside: unexplained with no
    claim >= 90 %; every row: error not worse in every seed, coverage >= 85 %)."""
    bad = []
    if s["kind"] == "clean" and s["any_claim"] > 0.05:
        bad.append("false claims")
    if s["kind"] == "library" and s.get("graded_detection") and s["detection"] < 0.9:
        bad.append("detection")
    if s["kind"] == "outside" and (s["unexplained"] < 0.9 or s["any_claim"] > 0.1):
        bad.append("unexplained")
    if not s["error_not_worse_all"]:
        bad.append("error")
    if s["coverage_min"] is not None and s["coverage_min"][0] < 0.85:
        bad.append("coverage")
    return "met" if not bad else "NOT met: " + ", ".join(bad)


def table(summ, markdown=True):
    head = (
        "| case | runs | seeds | claims any effect | detects its effect (every DoF) | "
        "other claims | unexplained | error after <= before | lowest coverage (parameter) | "
        "median s | targets |"
    )
    lines = [head, "|" + "---|" * 11]
    for s in summ:
        det = "-"
        if s["detection"] is not None:
            det = f"{100 * s['detection']:.0f} % ({100 * s['detection_every_dof']:.0f} %)"
        cov = "-"
        if s["coverage_min"] is not None:
            c, k, m = s["coverage_min"]
            cov = f"{100 * c:.0f} % ({k}, {m} seeds)"
        lines.append(
            f"| {s['case']} | {'/'.join(map(str, s['runs']))} | {s['seeds']} | "
            f"{100 * s['any_claim']:.0f} % | {det} | "
            f"{100 * s['other_claims']:.0f} % | {100 * s['unexplained']:.0f} % | "
            f"{'all seeds' if s['error_not_worse_all'] else 'NOT all'} | {cov} | "
            f"{s['median_s']:.1f} | {verdict(s)} |"
        )
    return "\n".join(lines)


def _maker(effects, **kw):
    def make(folder, seed):
        return gen.generate(folder, effects, seed=seed, **kw)

    return make


def _named(case, **kw):
    def make(folder, seed):
        return gen.CASES[case](folder, seed=seed, **kw)

    return make


#: Campaign shapes beyond the effect-size rows (issue 22): (label, kind, generator case,
#: graded detection). Each uses the generator's named scenario at its own run count.
SHAPES = (
    ("three_run_single_design", "clean", True),
    ("no_camera", "clean", True),
    ("two_masses", "clean", True),
    ("adc_12bit_noisy", "clean", True),
    ("designs_masses_clean", "clean", True),
    ("friction_z_only", "library", True),
    ("friction_theta_only", "library", True),
    ("friction_both", "library", True),
    ("no_camera_friction", "library", True),
    ("friction_lugre", "library", True),
    ("friction_dahl", "library", True),
    ("bias_torque_only", "library", True),
    ("hardening_z_only", "library", True),
    ("hardening_theta_only", "library", True),
    ("cm_declared_off_22mm", "library", True),
    ("two_effects_bias_friction", "library", True),
    ("two_effects_gain_hardening", "library", True),
)


def cases(runs: int, duration: float) -> list[tuple]:
    """Every row: ``(label, kind, make, size_of, multiple)``; effect-size rows size their
    effect from its noise-equivalent size at run time."""
    out = [("clean", "clean", _maker({}, runs=runs, duration=duration), None, None)]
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
            kw = {"runs": runs, "duration": duration}
            if e == "frequency_dependent_loss":
                kw.update({k: [v[i % len(v)] for i in range(runs)] for k, v in _SIX.items()})
            for m in (3, 10):
                out.append((f"{e}@{m}", "library", kw, e, m))
        else:
            out.append((e, "outside", _maker(OUTSIDE[e], runs=runs, duration=duration), None, None))
    for name, kind, _graded in SHAPES:
        if name in gen.CASES:
            out.append((name, kind, _named(name, duration=duration), None, None))
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--cases", default="", help="comma list, e.g. clean,bias_load@10,no_camera")
    ap.add_argument("--time-budget", type=float, default=None)
    ap.add_argument("--json", help="write the summaries to this file")
    args = ap.parse_args(argv)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    rows = cases(args.runs, args.duration)
    if args.cases:
        want = set(args.cases.split(","))
        rows = [c for c in rows if c[0] in want]
    summ = []
    sizes = {}
    for label, kind, make, e, m in rows:
        if e is not None:  # an effect-size row: make holds the campaign's keywords
            kw = make
            if e not in sizes:
                sizes[e] = gen.noise_equivalent_size(e, seed=0, **kw)
                print(f"noise-equivalent size of {e}: {sizes[e]:.4g}", file=sys.stderr)
            make = _maker(gen.sized_effect(e, m * sizes[e]), **kw)
            label = f"{e} at {m}x ({m * sizes[e]:.3g})"
        s = summarise(label, kind, run_case(label, make, seeds, args.time_budget))
        s["graded_detection"] = kind == "library" and (m is None or m >= 10)
        summ.append(s)
        print(table(summ[-1:]).splitlines()[-1], flush=True)
    print()
    print(
        f"effect-size rows: {args.runs} runs x {args.duration:g} s at 1 kHz per campaign; shape "
        f"rows: the generator's scenario, {args.duration:g} s; seeds {seeds[0]}-{seeds[-1]}"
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
    if args.json:
        Path(args.json).write_text(json.dumps(summ, indent=1, default=str))


if __name__ == "__main__":
    main()
