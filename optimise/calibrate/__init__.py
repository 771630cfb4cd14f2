"""Close the loop with measured data (``python -m optimise calibrate``).

:mod:`.campaign` reads test campaigns, :mod:`.bench` writes virtual ones,
:mod:`.forward` is the model with the effect library, :mod:`.fit` fits,
analyses the residual and selects effects, :mod:`.apply` hands the result to
the optimiser.
"""

from .campaign import Campaign, load_campaign
from .fit import EFFECTS, calibrate

__all__ = ["Campaign", "load_campaign", "calibrate", "EFFECTS", "run_calibration"]


def run_calibration(folder, out=None, progress=print):
    """Calibrate the campaign in ``folder``; write calibration.json and calibration.html."""
    from pathlib import Path

    from ..output import write_json

    camp = load_campaign(folder)
    out = Path(out) if out is not None else Path("results") / camp.name
    res = calibrate(camp, progress=progress)
    series = res.pop("_series")
    path = write_json(out / "calibration.json", res)
    from reports.calibration import write_calibration_report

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
