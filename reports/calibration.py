"""calibration.html: the loop closed on measured data, for review.

Renders a :class:`uq.calibrate.CalibrationResult` only: the time series and
the residual spectra are computed in :mod:`uq.calibrate` and stored on the
result; nothing is simulated or transformed here.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import plotly.graph_objects as go
from jinja2 import Environment, PackageLoader, select_autoescape
from plotly.offline import get_plotlyjs

from optimise.output import write_atomic
from optimise.units import from_si
from uq.calibrate import EFFECTS

from ._package_version import package_version

__all__ = ["write_calibration_report"]

_LAYOUT = dict(template="plotly_white", margin=dict(l=70, r=20, t=50, b=60), height=380)
_COLOURS = {"measured": "#999", "declared": "#636efa", "calibrated": "#ef553b"}
_LABELS = {"measured": "measured", "declared": "declared model", "calibrated": "calibrated model"}


def _fig(title, xt, yt):
    f = go.Figure()
    f.update_layout(title=title, xaxis_title=xt, yaxis_title=yt, **_LAYOUT)
    return f


def write_calibration_report(out: str | Path, res, folder: str | None = None) -> Path:
    """Write ``calibration.html`` (and plotly.min.js) into ``out`` from the result ``res``."""
    out = Path(out)
    r = res.to_dict()
    figs = []
    for run in res.series.get("runs", []):
        for name, unit in (("F_z", "N"), ("T_y", "N m")):
            f = _fig(
                f"{run['run']}: {name} after latch, measured and simulated",
                "time after latch [s]",
                f"{name} [{unit}]",
            )
            for key in ("measured", "declared", "calibrated"):
                f.add_trace(
                    go.Scatter(
                        x=run["t"],
                        y=run[name][key],
                        mode="lines",
                        name=_LABELS[key],
                        line=dict(color=_COLOURS[key]),
                    )
                )
            figs.append(f)
    sp = r["spectra"]
    for name, unit in (("F_z", "N"), ("T_y", "N m")):
        f = _fig(
            f"Residual spectrum of {name} (Welch, mean over runs)",
            "frequency [Hz]",
            f"PSD [{unit}^2/Hz]",
        )
        for key in ("declared", "calibrated"):
            f.add_trace(
                go.Scatter(
                    x=sp["frequency_Hz"],
                    y=sp[name][key],
                    mode="lines",
                    name=_LABELS[key],
                    line=dict(color=_COLOURS[key]),
                )
            )
        f.add_trace(
            go.Scatter(
                x=sp["frequency_Hz"],
                y=sp[name]["noise_floor"],
                mode="lines",
                name="noise floor (AR model, pre-contact)",
                line=dict(color="#555", dash="dot"),
            )
        )
        f.update_yaxes(type="log")
        figs.append(f)
    profiles = []
    for name, pr in r.get("profile_likelihood", {}).get("effects", {}).items():
        # the held values and the best solution, in mm (the parameter is a length in m)
        pts = sorted(
            [(p["value"], p["likelihood_ratio"]) for p in pr["path"]] + [(pr["value"], 0.0)]
        )
        mm = [from_si(v, "m", "mm") for v, _ in pts]
        lo, hi = (from_si(v, "m", "mm") for v in pr["interval"])
        f = _fig(
            f"{name}: profile likelihood of {pr['parameter']} (every other parameter refitted)",
            f"{pr['parameter']} [mm]",
            "likelihood ratio to the best solution [chi2 units]",
        )
        f.add_trace(
            go.Scatter(
                x=mm,
                y=[lr for _, lr in pts],
                mode="lines+markers",
                name="held values",
                line=dict(color=_COLOURS["calibrated"]),
            )
        )
        f.add_hline(y=pr["threshold"], line=dict(color="#555", dash="dot"))
        f.add_vrect(x0=lo, x1=hi, fillcolor="#ef553b", opacity=0.08, line_width=0)
        figs.append(f)
        profiles.append({"effect": name, **pr, "interval_mm": [lo, hi]})
    env = Environment(
        loader=PackageLoader("reports", "templates"), autoescape=select_autoescape(["html"])
    )
    env.filters["num"] = lambda v, d=4: (
        "-" if v is None else (f"{v:.{d}g}" if isinstance(v, (int, float)) else str(v))
    )
    meta = {
        "study": {"name": r["campaign"], "file": folder or "-", "sha256": "-"},
        "seed": "-",
        "version": package_version(),
        "run_time": r["seconds"],
        "generated": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "pages": (),
    }
    html = env.get_template("calibration.html").render(
        page="calibration",
        meta=meta,
        r=r,
        library={n: e.description for n, e in EFFECTS.items()},
        profiles=profiles,
        figures=[f.to_json().replace("</", "<\\/") for f in figs],
    )
    path = write_atomic(out / "calibration.html", html)
    js = out / "plotly.min.js"
    if not js.exists():
        write_atomic(js, get_plotlyjs())
    return path
