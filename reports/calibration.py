"""calibration.html: the loop closed on measured data, for review."""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
from jinja2 import Environment, PackageLoader, select_autoescape
from scipy import signal

from optimise.output import write_atomic

__all__ = ["write_calibration_report"]

_LAYOUT = dict(template="plotly_white", margin=dict(l=70, r=20, t=50, b=60), height=380)


def _fig(title, xt, yt):
    f = go.Figure()
    f.update_layout(title=title, xaxis_title=xt, yaxis_title=yt, **_LAYOUT)
    return f


def write_calibration_report(out: str | Path, res: dict, series: dict, max_runs: int = 3) -> Path:
    import model

    out = Path(out)
    cal, dec, fin = series["cal"], series["declared"], series["final"]
    figs = []
    for i, rd in enumerate(cal.runs[:max_runs]):
        for j, (name, unit) in enumerate((("F_z", "N"), ("T_y", "N m"))):
            f = _fig(
                f"{res['runs'][i]}: {name} after latch, measured and simulated",
                "time after latch [s]",
                f"{name} [{unit}]",
            )
            meas = rd.Fz if j == 0 else rd.Ty
            step = max(1, len(rd.t) // 1500)
            f.add_trace(
                go.Scatter(
                    x=rd.t[::step],
                    y=meas[::step],
                    mode="lines",
                    name="measured",
                    line=dict(color="#999"),
                )
            )
            f.add_trace(
                go.Scatter(
                    x=rd.t[::step],
                    y=dec.prediction[i][j][::step],
                    mode="lines",
                    name="declared model",
                    line=dict(color="#636efa"),
                )
            )
            f.add_trace(
                go.Scatter(
                    x=rd.t[::step],
                    y=fin.prediction[i][j][::step],
                    mode="lines",
                    name="calibrated model",
                    line=dict(color="#ef553b"),
                )
            )
            figs.append(f)
    fs = cal.camp.load_rate
    for j, (name, unit) in enumerate((("F_z", "N"), ("T_y", "N m"))):
        f = _fig(
            f"Residual spectrum of {name} (Welch, mean over runs)",
            "frequency [Hz]",
            f"PSD [{unit}^2/Hz]",
        )
        for label, fit, colour in (
            ("declared model", dec, "#636efa"),
            ("calibrated model", fin, "#ef553b"),
        ):
            P = []
            for r in fit.residual:
                fr, p = signal.welch(r[j], fs=fs, nperseg=min(512, len(r[j])))
                P.append(p)
            f.add_trace(
                go.Scatter(
                    x=fr, y=np.mean(P, axis=0), mode="lines", name=label, line=dict(color=colour)
                )
            )
        noise = (cal.sigma[j] ** 2) * 2 / fs
        f.add_hline(
            y=noise, line_dash="dot", line_color="#555", annotation_text="noise floor (pre-contact)"
        )
        f.update_yaxes(type="log")
        figs.append(f)
    env = Environment(
        loader=PackageLoader("reports", "templates"), autoescape=select_autoescape(["html"])
    )
    env.filters["num"] = lambda v, d=4: (
        "-" if v is None else (f"{v:.{d}g}" if isinstance(v, (int, float)) else str(v))
    )
    meta = {
        "study": {"name": res["campaign"], "file": str(cal.camp.folder), "sha256": "-"},
        "seed": "-",
        "version": model.__version__,
        "run_time": res["seconds"],
        "generated": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "pages": (),
    }
    html = env.get_template("calibration.html").render(
        page="calibration",
        meta=meta,
        r=res,
        figures=[f.to_json().replace("</", "<\\/") for f in figs],
    )
    path = write_atomic(out / "calibration.html", html)
    js = out / "plotly.min.js"
    if not js.exists():
        from plotly.offline import get_plotlyjs

        write_atomic(js, get_plotlyjs())
    return path
