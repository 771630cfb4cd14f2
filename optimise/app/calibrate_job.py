"""The application layer: the ``calibrate`` job, end to end.

Reads a campaign folder (:mod:`optimise.campaign_files`), calibrates
(:mod:`uq.calibrate`), writes ``calibration.json`` and renders
``calibration.html`` (:mod:`reports.calibration`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from reports.calibration import write_calibration_report
from uq.calibrate import EFFECTS, FAMILIES, CalibrationSettings, calibrate

from ..campaign_files import load_campaign
from ..input_errors import InputFileError
from ..output import write_json
from .terminal import calibration_tables

__all__ = ["run_calibration"]


def run_calibration(
    folder,
    out=None,
    progress=print,
    time_budget: float | None = None,
    decimate: int = 1,
    effects: str | None = None,
    exclude: str | None = None,
) -> Path:
    """Calibrate the campaign in ``folder``; write calibration.json and calibration.html.

    ``time_budget`` (seconds) ends the effect selection early with what it
    has; the output says so. ``decimate`` averages blocks of that many load
    samples (:func:`optimise.campaign_files.load_campaign`). Nothing is written
    before the fit ends (an interrupted calibration leaves no partial file).
    The default output folder ``results/<campaign name>/`` stays inside
    ``results/`` (the loader refuses names with separators or ``..``).
    ``effects`` and ``exclude`` are comma lists of library effects or families
    (``calibrate --effects``, ``--exclude``): a hypothesis fitted and reported beside
    the automatic selection, and candidates the selection leaves out.
    """
    settings = CalibrationSettings(
        time_budget=time_budget,
        effects=_effect_list("--effects", effects),
        exclude=_effect_list("--exclude", exclude) or (),
    )
    camp = load_campaign(folder, decimate=decimate)
    out = Path(out) if out is not None else Path("results") / camp.name
    where = Path(folder) / "campaign.yaml"
    if progress:
        n = sum(len(r.t) for r in camp.runs)
        progress(f"campaign {camp.name!r}: {len(camp.runs)} runs, {n} samples; calibrating")
    try:
        with np.errstate(over="raise", invalid="ignore"):
            res = calibrate(camp, settings, progress=progress)
    except (np.linalg.LinAlgError, FloatingPointError) as e:
        raise InputFileError(
            str(where),
            "runs",
            ...,
            f"the fit failed numerically on this data ({type(e).__name__}: {e}); check the "
            "run files (flat or saturated channels, mass properties) ",
        ) from None
    r = res.to_dict()
    bad = [k for k in ("error_before", "error_after") for v in r[k].values() if v is None]
    if bad:
        raise InputFileError(
            str(where),
            "runs",
            ...,
            f"the fit gives no finite {bad[0].replace('_', ' ')} on this data; check the run "
            "files (flat or saturated load channels, noise far above the signal)",
        )
    path = write_json(out / "calibration.json", r)
    html = write_calibration_report(out, res)
    if progress:
        r = res.to_dict()
        found = ", ".join(e["name"] for e in r["effects"]) or "none"
        progress(f"effects found: {found}")
        for line in calibration_tables(res):
            progress(line)
        for c in r["confounded"]:
            progress(f"confounded: {' / '.join(c['effects'])}: {c['reason']}")
        for d in r["decisions"]:
            progress(f"decision ({d['stage']}, rule '{d['rule']}'): {d['text']}")
        h = r.get("hypothesis")
        if h:
            progress(
                f"hypothesis {' + '.join(h['effects'])}: dBIC "
                f"{h['delta_bic_vs_parameter_update']:.1f} against the parameter update, "
                f"{h['delta_bic_vs_reported_model']:+.1f} against the reported model"
            )
            for e in h["per_effect"]:
                progress(
                    f"  {e['name']}: own term dBIC {e['delta_bic_own_term']:.1f}, "
                    + ("identified" if e["identified"] else "not identified")
                )
        for n in r["notes"]:
            progress(f"note: {n}")
        if r["time_budget"]["stopped_early"]:
            progress(
                f"time budget of {r['time_budget']['seconds']:g} s reached: "
                f"{r['time_budget']['reason']}; the result holds what was found so far"
            )
        eb, ea = r["error_before"], r["error_after"]
        progress(
            f"error before: F_z {eb['F_z']:.4f}, T_y {eb['T_y']:.4f} (normalised RMS); "
            f"after: F_z {ea['F_z']:.4f}, T_y {ea['T_y']:.4f}"
        )
        if r["unexplained"]:
            sg = r["signature"]
            progress(
                f"unexplained: true; residual signature: spectral line at "
                f"{sg['spectral_peak_Hz']:.2f} Hz ({sg['spectral_peak_ratio']:.0f}x the "
                f"noise background) in {sg['channel']}"
            )
        progress(f"calibration: {path}")
        progress(f"report: {html}")
    return path


def _effect_list(flag: str, value: str | None) -> tuple[str, ...] | None:
    """A comma list of library effects or families, checked (exit 2 naming the flag)."""
    if value is None:
        return None
    names = tuple(v.strip() for v in value.split(",") if v.strip())
    allowed = [*EFFECTS, *FAMILIES]
    for n in names:
        if n not in allowed:
            raise InputFileError("command line", flag, n, f"one of {', '.join(allowed)}")
    if not names:
        raise InputFileError("command line", flag, value, f"a comma list of {', '.join(allowed)}")
    return names
