"""Render the report pages of one run folder."""

from __future__ import annotations

import csv
import datetime as _dt
import json
import sys
from pathlib import Path

import numpy as np
from jinja2 import Environment, PackageLoader, select_autoescape

from optimise.output import write_atomic

from . import figures as F
from ._package_version import package_version

__all__ = ["write_reports", "main"]

PAGES = ("index", "optimisation", "sensitivity", "robustness", "transient", "capture")


class ReportInputError(ValueError):
    """A run folder's file cannot be rendered (corrupt, truncated, not the expected shape)."""


def _load(path: Path):
    """The JSON of ``path`` (None when absent); :class:`ReportInputError` naming it when
    it is empty, truncated, binary or not JSON."""
    if not path.exists():
        return None
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise ReportInputError(f"{path}: not UTF-8 text (a binary file?)") from None
    except json.JSONDecodeError as e:
        raise ReportInputError(
            f"{path}: not valid JSON ({e.msg}, line {e.lineno}, column {e.colno}); "
            "rerun the study to rewrite it"
        ) from None


#: What the pages read of summary.json: key path -> type.
_SUMMARY_KEYS = {
    "study": dict,
    "study.name": str,
    "seed": int,
    "package_version": str,
    "timings_s": dict,
    "timings_s.total": (int, float),
    "baseline": dict,
    "baseline.objective": (int, float),
    "baseline.constraints": dict,
    "optimum": dict,
    "optimum.objective": (int, float),
    "optimum.constraints": dict,
    "optimum.design_units": dict,
    "active_constraints": list,
}


def validate_summary(summary, path: Path) -> dict:
    """Check that ``summary`` (parsed summary.json) has what the pages read."""
    if not isinstance(summary, dict):
        raise ReportInputError(f"{path}: not a run summary (a JSON object expected)")
    for key, typ in _SUMMARY_KEYS.items():
        v = summary
        for part in key.split("."):
            v = v.get(part, ...) if isinstance(v, dict) else ...
        if v is ... or isinstance(v, bool) or not isinstance(v, typ):
            what = "missing" if v is ... else f"a {type(v).__name__}"
            raise ReportInputError(
                f"{path}: {key} is {what}, not the summary a run writes; "
                "rerun the study to rewrite it"
            )
    for name, c in summary["optimum"]["constraints"].items():
        for d in ("baseline", "optimum"):
            if name not in summary[d]["constraints"]:
                raise ReportInputError(f"{path}: {d}.constraints.{name} is missing")
        if not isinstance(c, dict):
            raise ReportInputError(f"{path}: optimum.constraints.{name} is not a mapping")
    return summary


def _fig_json(fig) -> str:
    return fig.to_json().replace("</", "<\\/")


def _trials(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open() as fh:
        return [
            {
                "number": int(r["number"]),
                "objective": _float(r["objective"]),
                "feasible": r["feasible"] in ("1", "True", "true"),
                "F_z": _float(r["F_z_over_baseline"]),
                "T_y": _float(r["T_y_over_baseline"]),
            }
            for r in csv.DictReader(fh)
        ]


def _float(cell: str) -> float:
    """A ``trials.csv`` cell: empty (not computed, or not finite) is inf."""
    return float(cell) if cell else float("inf")


def _transient(data: dict) -> list:
    """Figures of the exact load histories the run wrote (``transient.json``)."""
    t = np.asarray(data["t_s"])
    figs = []
    for sig, title in (
        ("F_z", "Axial force on the target, F_z (Eq. 4)"),
        ("T_y", "Torque on the target, T_y (Eq. 4)"),
        ("F_ch0", f"Load cell channel 0 (Eq. 20 inverted, b_LC = {1e3 * data['b_lc_m']:g} mm)"),
        ("F_ch1", f"Load cell channel 1 (Eq. 20 inverted, b_LC = {1e3 * data['b_lc_m']:g} mm)"),
    ):
        series = {d: np.asarray(y) for d, y in data["signals"][sig].items()}
        figs.append(F.transient_figure(t, series, title, f"{sig} [{data['units'][sig]}]"))
    return figs


def write_reports(out: str | Path) -> Path:
    """Render the six pages into ``out`` from its summary.json (and friends)."""
    out = Path(out)
    summary = _load(out / "summary.json")
    if summary is None:
        raise FileNotFoundError(f"{out / 'summary.json'} not found: run the study first")
    validate_summary(summary, out / "summary.json")
    sens = _load(out / "sensitivity.json")
    rob = _load(out / "robustness.json")
    hist = _load(out / "check_histogram.json") or {}
    trials = _trials(out / "trials.csv")
    transient = _load(out / "transient.json")
    capture = _load(out / "capture.json")
    env = Environment(
        loader=PackageLoader("reports", "templates"), autoescape=select_autoescape(["html"])
    )
    env.filters["num"] = lambda v, d=4: (
        "-" if v is None else (f"{v:.{d}g}" if isinstance(v, (int, float)) else str(v))
    )
    meta = {
        "study": summary["study"],
        "seed": summary["seed"],
        "version": summary["package_version"],
        "run_time": summary["timings_s"]["total"],
        "generated": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "pages": PAGES,
    }
    designs = {"baseline": summary["baseline"], "optimum": summary["optimum"]}
    robust = summary.get("uq", {}).get("robust_optimum")
    if robust:
        designs["robust"] = robust["design"]
    # ---- figures
    figs: dict[str, list] = {p: [] for p in PAGES}
    figs["optimisation"].append(F.convergence_figure(trials))
    figs["optimisation"].append(
        F.check_figure(hist, summary["optimum"]["objective"], summary["baseline"]["objective"])
    )
    if summary.get("pareto_front"):
        figs["optimisation"].append(F.pareto_figure(summary["pareto_front"], trials))
    sens_tables = []
    if sens:
        blocks = []
        if sens.get("design_space"):
            blocks.append(("design space (Table 1 ranges)", sens["design_space"]))
        for label, d in sens["inputs"].items():
            blocks.append((f"uncertain inputs at the {label}", d))
        for label, d in blocks:
            for out_name in ("objective", "F_z_hat", "T_y_hat", "f_1", "g_lateral", "g_axial"):
                if out_name in d["indices"]:
                    figs["sensitivity"].append(
                        F.sobol_figure(
                            d["indices"][out_name],
                            d["names"],
                            out_name,
                            sens["units"][out_name],
                            label,
                        )
                    )
            c = d["convergence"]
            sens_tables.append(
                {
                    "label": label,
                    "N": c["N"],
                    "N2": c["2N"],
                    "max_change": c["max_change"],
                    "output": c["output"],
                    "tolerance": c["tolerance"],
                    "converged": c["converged"],
                    "constant": d["constant"],
                    "surrogates": [
                        f"{o} ({r['route']}: held-out RMSE {r['rmse']:.3g}, max "
                        f"{r['max_abs']:.3g}, spread {r['std_test']:.3g}; {r['train']} fitted, "
                        f"{r['test']} held out)"
                        for o, r in d.get("routes", {}).items()
                        if r.get("route", "computed") != "computed"
                    ],
                    "left_out": [f"{o}: {why}" for o, why in d.get("left_out", {}).items()],
                }
            )
    if rob:
        p95 = {d: v["outputs"] for d, v in rob["designs"].items()}
        for o in ("F_z_hat", "T_y_hat", "objective"):
            figs["robustness"].append(F.robustness_histogram(rob["samples"], o))
            figs["robustness"].append(
                F.robustness_cdf(rob["samples"], o, {d: p95[d][o]["p95"] for d in p95})
            )
    transient_note = None
    if transient:
        figs["transient"].extend(_transient(transient))
    else:
        transient_note = "transient.json not found in the run folder"
    capture_note = None
    if capture:
        env_rects = {
            f"{d} tolerance": (v["tolerance"]["lateral_mm"], v["tolerance"]["tilt_deg"])
            for d, v in capture["designs"].items()
            if d in ("baseline", "optimum")
        }
        env_rects["approach budget"] = (
            capture["budget"]["lateral_mm"],
            capture["budget"]["angular_deg"],
        )
        for d in capture["map"]["designs"]:
            for q in ("captured", "n_contacts", "peak_contact_force_N"):
                figs["capture"].append(F.capture_heatmap(capture["map"], d, q, env_rects))
        h = capture["histories"]
        for name, case in h["cases"].items():
            figs["capture"].extend(F.capture_history(np.asarray(h["t_s"]), case, name, h["design"]))
    else:
        capture_note = "capture.json not found in the run folder (run without --no-uq)"
    # ---- pages
    constraint_rows = []
    for name in summary["optimum"]["constraints"]:
        constraint_rows.append(
            {
                "name": name,
                **{d: v["constraints"][name] for d, v in designs.items()},
                "active": name in summary["active_constraints"],
            }
        )
    ctx = dict(
        meta=meta,
        s=summary,
        designs=designs,
        constraint_rows=constraint_rows,
        units=summary["optimum"]["design_units"],
        sens=sens,
        sens_tables=sens_tables,
        rob=rob,
        transient_note=transient_note,
        capture=capture,
        capture_note=capture_note,
        model_version=summary["package_version"],
    )
    for page in PAGES:
        html = env.get_template(f"{page}.html").render(
            page=page, figures=[_fig_json(f) for f in figs[page]], **ctx
        )
        write_atomic(out / f"{page}.html", html)
    js = out / "plotly.min.js"
    if not js.exists():
        from plotly.offline import get_plotlyjs

        write_atomic(js, get_plotlyjs())
    return out / "index.html"


def main(argv: list[str] | None = None) -> int:
    """``python -m reports RESULTS_DIR``: re-render the report pages of a run folder."""
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m reports",
        description="Re-render the static HTML reports (index, optimisation, sensitivity,\n"
        "robustness, transient, capture) of a run folder from its result files\n"
        "(summary.json and the others written by python -m optimise run). No simulation;\n"
        "the pages open offline (plotly's JavaScript is written beside them).",
        epilog="""exit status:
  0    success: prints the path of index.html
  2    bad input: the folder or its summary.json is missing, or a result file is unreadable

example:
  python -m reports results/sroc
""",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    ap.add_argument("results_dir", metavar="RESULTS_DIR", help="run folder, e.g. results/sroc")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        print(write_reports(args.results_dir))
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ReportInputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: {e.filename or args.results_dir}: {e.strerror or e}", file=sys.stderr)
        return 2
    except (KeyError, TypeError, ValueError, IndexError) as e:  # a file of a valid run, damaged
        print(
            f"error: {args.results_dir}: a result file is not what a run writes "
            f"({type(e).__name__}: {e}); rerun the study to rewrite it",
            file=sys.stderr,
        )
        return 2
    return 0
