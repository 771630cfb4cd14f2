"""Plotly figures of the reports, built from the run's JSON outputs (no computation
beyond formatting; the transient histories come from :func:`model.time_response`)."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

__all__ = [
    "convergence_figure",
    "check_figure",
    "pareto_figure",
    "sobol_figure",
    "robustness_histogram",
    "robustness_cdf",
    "transient_figure",
    "capture_heatmap",
    "capture_history",
]

COLOURS = {"baseline": "#636efa", "optimum": "#ef553b", "robust": "#00cc96"}
_LAYOUT = dict(template="plotly_white", margin=dict(l=70, r=20, t=50, b=60), height=420)


def _fig(title, xt, yt, **kw) -> go.Figure:
    f = go.Figure()
    f.update_layout(title=title, xaxis_title=xt, yaxis_title=yt, **(_LAYOUT | kw))
    return f


def convergence_figure(history: list[dict]) -> go.Figure:
    f = _fig("Optuna trials", "trial number", "objective (normalised peak loads, -)")
    n = [h["number"] for h in history]
    y = [h["objective"] for h in history]
    feas = [h["feasible"] for h in history]
    f.add_trace(
        go.Scatter(
            x=[a for a, ok in zip(n, feas, strict=True) if ok],
            y=[b for b, ok in zip(y, feas, strict=True) if ok],
            mode="markers",
            name="feasible trial",
            marker=dict(color="#636efa", size=6),
        )
    )
    f.add_trace(
        go.Scatter(
            x=[a for a, ok in zip(n, feas, strict=True) if not ok],
            y=[min(b, 5.0) for b, ok in zip(y, feas, strict=True) if not ok],
            mode="markers",
            name="infeasible trial (clipped at 5)",
            marker=dict(color="#bbbbbb", size=5, symbol="x"),
        )
    )
    best, run = [], np.inf
    for b, ok in zip(y, feas, strict=True):
        if ok:
            run = min(run, b)
        best.append(run if np.isfinite(run) else None)
    f.add_trace(
        go.Scatter(
            x=n, y=best, mode="lines", name="best feasible so far", line=dict(color="#ef553b")
        )
    )
    return f


def check_figure(hist: dict, optimum: float, baseline: float) -> go.Figure:
    f = _fig(
        "Optimality check: lower bound of the objective of the Sobol designs meeting the "
        "constraints computed for every design",
        "objective lower bound (-)",
        "designs (count)",
    )
    if hist and hist.get("counts"):
        e = np.asarray(hist["edges"])
        f.add_trace(
            go.Bar(
                x=0.5 * (e[1:] + e[:-1]),
                y=hist["counts"],
                width=np.diff(e),
                name="samples meeting the cheap constraints",
                marker_color="#9aa5ff",
            )
        )
    for v, name, c in ((optimum, "optimum", "#ef553b"), (baseline, "baseline", "#636efa")):
        f.add_vline(x=v, line_color=c, line_dash="dash", annotation_text=name)
    return f


def pareto_figure(front: list[dict], history: list[dict]) -> go.Figure:
    f = _fig("Pareto front", "F^_z / F^_z,baseline (-)", "T^_y / T^_y,baseline (-)")
    feas = [h for h in history if h["feasible"]]
    f.add_trace(
        go.Scatter(
            x=[h["F_z"] for h in feas],
            y=[h["T_y"] for h in feas],
            mode="markers",
            name="feasible trials",
            marker=dict(color="#bbbbbb"),
        )
    )
    f.add_trace(
        go.Scatter(
            x=[p["F_z"] for p in front],
            y=[p["T_y"] for p in front],
            mode="lines+markers",
            name="non-dominated",
            marker=dict(color="#ef553b"),
        )
    )
    return f


def sobol_figure(indices: dict, names: list[str], output: str, unit: str, label: str) -> go.Figure:
    f = _fig(f"Sobol indices of {output} [{unit}] - {label}", "input", "index (-)", barmode="group")
    for key, colour in (("S1", "#636efa"), ("ST", "#ef553b")):
        f.add_trace(
            go.Bar(
                x=names,
                y=indices[key],
                name=f"{key} (first order)" if key == "S1" else f"{key} (total)",
                marker_color=colour,
                error_y=dict(type="data", array=indices[f"{key}_conf"], visible=True),
            )
        )
    f.update_yaxes(range=[-0.05, 1.05])
    return f


_LABELS = {
    "F_z_hat": ("peak F_z / v_i", "N s/m"),
    "T_y_hat": ("peak T_y / v_i", "N m s/m"),
    "objective": ("objective", "-"),
}


def robustness_histogram(samples: dict, output: str) -> go.Figure:
    name, unit = _LABELS[output]
    f = _fig(
        f"Distribution of {name} under the uncertain inputs",
        f"{name} [{unit}]",
        "probability density [1/unit]",
        barmode="overlay",
    )
    for d, y in samples.items():
        f.add_trace(
            go.Histogram(
                x=y[output],
                name=d,
                histnorm="probability density",
                opacity=0.55,
                nbinsx=80,
                marker_color=COLOURS.get(d),
            )
        )
    return f


def robustness_cdf(samples: dict, output: str, p95: dict) -> go.Figure:
    name, unit = _LABELS[output]
    f = _fig(f"CDF of {name}", f"{name} [{unit}]", "cumulative probability (-)")
    for d, y in samples.items():
        v = np.sort(np.asarray(y[output]))
        step = max(1, len(v) // 2000)
        f.add_trace(
            go.Scatter(
                x=v[::step],
                y=(np.arange(len(v)) + 1)[::step] / len(v),
                mode="lines",
                name=d,
                line=dict(color=COLOURS.get(d)),
            )
        )
        if d in p95:
            f.add_vline(x=p95[d], line_color=COLOURS.get(d), line_dash="dot")
    f.add_hline(y=0.95, line_color="#888", line_dash="dot", annotation_text="P95")
    return f


def transient_figure(
    t: np.ndarray, series: dict[str, np.ndarray], title: str, yt: str
) -> go.Figure:
    f = _fig(title, "time after latch [s]", yt)
    for d, y in series.items():
        f.add_trace(go.Scatter(x=t, y=y, mode="lines", name=d, line=dict(color=COLOURS.get(d))))
    return f


_MAP_QTY = {
    "captured": ("captured (1) / not (0)", "-"),
    "n_contacts": ("number of contact episodes", "-"),
    "peak_contact_force_N": ("peak contact force", "N"),
}


def capture_heatmap(cmap: dict, design: str, quantity: str, envelopes: dict) -> go.Figure:
    """Capture map of one design over lateral offset x tilt at first contact, with the
    misalignment-tolerance rectangles (``envelopes``: name -> (lateral_mm, tilt_deg))."""
    name, unit = _MAP_QTY[quantity]
    f = _fig(
        f"Capture map of the {design}: {name}",
        "lateral offset at first contact [mm]",
        "tilt at first contact [deg]",
        height=460,
    )
    z = np.asarray(cmap["designs"][design][quantity], float).T  # rows: tilt
    f.add_trace(
        go.Heatmap(
            x=cmap["lateral_mm"],
            y=cmap["tilt_deg"],
            z=z,
            colorscale="Viridis",
            colorbar=dict(title=f"{quantity} [{unit}]"),
        )
    )
    for label, (a, b) in envelopes.items():
        f.add_trace(
            go.Scatter(
                x=[-a, a, a, -a, -a],
                y=[-b, -b, b, b, -b],
                mode="lines",
                name=label,
                line=dict(
                    color=COLOURS.get(label.split()[0], "#ffffff"),
                    width=3,
                    dash="dash" if "budget" in label else "solid",
                ),
            )
        )
    return f


def capture_history(t: np.ndarray, case: dict, name: str, design: str) -> list[go.Figure]:
    """Fig. 10 style: both load-cell channels over time, and the tip path in the drogue."""
    n = case["n"]
    head = (
        f"{name} approach ({case['lateral_mm']:g} mm, {case['tilt_deg']:g} deg), {design}: "
        f"{'captured' if case['captured'] else 'not captured'}, {case['n_contacts']} contacts"
    )
    f = _fig(f"Load cells, {head}", "time from first contact [s]", "load-cell force [N]")
    for ch in ("F_ch0_N", "F_ch1_N"):
        f.add_trace(go.Scatter(x=t[:n], y=case[ch], mode="lines", name=ch.removesuffix("_N")))
    g = _fig(
        f"Tip path, {head}", "tip x in the drogue frame [mm]", "tip z in the drogue frame [mm]"
    )
    g.add_trace(go.Scatter(x=case["tip_x_mm"], y=case["tip_z_mm"], mode="lines", name="tip centre"))
    g.update_yaxes(autorange="reversed")
    return [f, g]
