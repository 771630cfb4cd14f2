"""The application layer: the ``calibrate`` job, end to end.

Reads a campaign folder (:mod:`optimise.campaign`), calibrates
(:mod:`uq.calibrate`), writes ``calibration.json`` and renders
``calibration.html`` (:mod:`reports.calibration`).
"""

from __future__ import annotations

from pathlib import Path

from reports.calibration import write_calibration_report
from uq.calibrate import calibrate

from .campaign import load_campaign
from .output import write_json

__all__ = ["run_calibration"]


def run_calibration(folder, out=None, progress=print) -> Path:
    """Calibrate the campaign in ``folder``; write calibration.json and calibration.html."""
    camp = load_campaign(folder)
    out = Path(out) if out is not None else Path("results") / camp.name
    res = calibrate(camp, progress=progress)
    series = res.pop("_series")
    path = write_json(out / "calibration.json", res)
    html = write_calibration_report(out, res, series)
    if progress:
        eb, ea = res["error_before"], res["error_after"]
        found = ", ".join(e["name"] for e in res["effects"]) or "none"
        progress(f"effects found: {found}")
        if res["confounded"]:
            for c in res["confounded"]:
                progress(f"confounded: {' / '.join(c['effects'])}: {c['reason']}")
        progress(
            f"error before: F_z {eb['F_z']:.4f}, T_y {eb['T_y']:.4f} (normalised RMS); "
            f"after: F_z {ea['F_z']:.4f}, T_y {ea['T_y']:.4f}"
        )
        if res["unexplained"]:
            sg = res["signature"]
            progress(
                f"unexplained: true; residual signature: spectral line at "
                f"{sg['spectral_peak_Hz']:.2f} Hz ({sg['spectral_peak_ratio']:.0f}x the "
                f"noise background) in {sg['channel']}"
            )
        progress(f"calibration: {path}")
        progress(f"report: {html}")
    return path
