"""The calibration result: a frozen object of plain data.

:class:`CalibrationResult` is what :func:`uq.calibrate.calibrate` returns.
``to_dict()`` is the JSON written to ``calibration.json``; ``to_pandas()``
a tidy table of the effects' parameters and the parameter updates (value,
unit, 95 % interval); ``lognormals()`` the lognormal uncertain inputs the
identified scales imply (also stored under ``lognormal_inputs``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from .effects import EFFECTS, SCALE_UNITS, SCALES

__all__ = ["CalibrationResult", "scale_entries", "Z95"]

Z95 = 1.959963984540054


def _plain(v):
    """Convert numpy scalars and arrays into JSON-ready Python values."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        f = float(v)
        return f if np.isfinite(f) else None
    if isinstance(v, float):
        return v if np.isfinite(v) else None
    return v


def scale_entries(P, fit, identified_limit: float = 0.25) -> dict:
    """Per scale: value, 95 % interval, per-design values, identified flag.

    A scale is identified when the standard error of its logarithm is below
    ``identified_limit`` (the interval spans less than a factor
    ``exp(2 * 1.96 * limit)``), or, for a scale with a prior (k_x, c_x), below
    half the prior's sigma; otherwise the estimate is held (scale 1).
    The campaign value pools the design groups by inverse variance of the
    log scale, with the spread between designs added to its variance.
    Where a kept nonlinear effect has law forms the data do not reject
    (``P.model_form_scales``, :mod:`.modelform`), a design's interval is the
    hull of the primary's and those forms' intervals (``model_form_interval``;
    the primary's alone as ``single_form_interval``), and its ``log_sigma``
    reaches the hull's farther end. Where a kept effect's parameter was profiled
    (``P.profile_scales``, :mod:`.profile`), the interval also reaches the scale's
    profile region (``profile_interval``).
    """
    out = {}
    for s in SCALES:
        per, logs, ws = [], [], []
        for g in range(P.n_groups):
            name = f"log_{s}" if P.n_groups == 1 else f"log_{s}[{g}]"
            runs = [rd.id for rd in P.runs if rd.group == g]
            if name in fit.names:
                u, se = fit.value(name), fit.se(name)
                # a scale with a prior is identified when the data, not the prior, fix it:
                # its standard error at most half the prior's
                prior = P.prior_sigma(name)
                limit = identified_limit if prior is None else min(identified_limit, 0.5 * prior)
                ok = bool(np.isfinite(se) and 0 < se < limit)
            else:
                u, se, ok = 0.0, float("nan"), False
            ent = {"runs": runs, "identified": ok}
            if ok:
                lo, hi = u - Z95 * se, u + Z95 * se
                # an effect with a second solution the data cannot reject (the sign of a
                # CM shift): the interval is the hull of both solutions' intervals
                far = -1.0
                for e in fit.effects:
                    alts = P.alternative_scales.get(e, [])
                    for alt in [alts] if isinstance(alts, dict) else alts:
                        if name in alt and np.isfinite(alt[name][1]):
                            ua, sa = alt[name]
                            if abs(ua - u) > far:
                                far, ent["alternative_scale"] = abs(ua - u), float(np.exp(ua))
                            lo, hi = min(lo, ua - Z95 * sa), max(hi, ua + Z95 * sa)
                # law forms of a kept nonlinear effect the data do not reject
                # (:mod:`.modelform`): the interval reaches their intervals too
                forms = [a for e in fit.effects for a in P.model_form_scales.get(e, [])]
                forms = [a[name] for a in forms if name in a and np.isfinite(a[name][1])]
                if forms:
                    ent["single_form_interval"] = [float(np.exp(lo)), float(np.exp(hi))]
                    lo = min([lo] + [ua - Z95 * sa for ua, sa in forms])
                    hi = max([hi] + [ua + Z95 * sa for ua, sa in forms])
                    ent["model_form_interval"] = [float(np.exp(lo)), float(np.exp(hi))]
                # the profile region along a kept effect's parameter (:mod:`.profile`)
                region = [a for e in fit.effects for a in P.profile_scales.get(e, [])]
                region = [a[name] for a in region if name in a and np.isfinite(a[name][1])]
                if region:
                    plo = min(ua - Z95 * sa for ua, sa in region)
                    phi = max(ua + Z95 * sa for ua, sa in region)
                    ent["profile_interval"] = [float(np.exp(plo)), float(np.exp(phi))]
                    lo, hi = min(lo, plo), max(hi, phi)
                # the hull (log_sigma reaches its farther end)
                se = max(se, (u - lo) / Z95, (hi - u) / Z95)
                ent.update(
                    scale=float(np.exp(u)),
                    interval=[float(np.exp(lo)), float(np.exp(hi))],
                    log_sigma=float(se),
                )
                logs.append(u)
                ws.append(1.0 / se**2)
            else:
                ent.update(scale=1.0, interval=None, log_sigma=None)
            per.append(ent)
        if logs:
            logs, ws = np.array(logs), np.array(ws)
            m = float(np.sum(ws * logs) / np.sum(ws))
            var = 1.0 / np.sum(ws) + (float(np.var(logs)) if len(logs) > 1 else 0.0)
            sg = float(np.sqrt(var))
            ent = {
                "scale": float(np.exp(m)),
                "interval": [float(np.exp(m - Z95 * sg)), float(np.exp(m + Z95 * sg))],
                "log_sigma": sg,
                "identified": True,
            }
            if len(logs) == 1:  # one design group: its interval (a hull need not be symmetric)
                ent["interval"] = list(next(p for p in per if p["identified"])["interval"])
        else:
            ent = {
                "scale": 1.0,
                "interval": None,
                "log_sigma": None,
                "identified": False,
                "note": "not identified by this campaign; the estimate is held",
            }
        ent["unit_of_base"] = SCALE_UNITS[s]
        ent["per_design"] = per
        out[s] = ent
    return out


@dataclass(frozen=True)
class CalibrationResult:
    """Result of :func:`uq.calibrate.calibrate` (plain data only).

    Attributes
    ----------
    record : dict
        Everything written to ``calibration.json`` (see ``docs/calibration.md``).
    series : dict
        Time series for the report (per run: ``t``, measured, declared and
        calibrated ``F_z`` and ``T_y``, as lists); not written to the JSON.
    """

    record: dict
    series: dict = field(default_factory=dict, repr=False)

    # ---------------------------------------------------------------- access
    def __getitem__(self, key):
        return self.record[key]

    def __contains__(self, key) -> bool:
        return key in self.record

    @property
    def effects(self) -> list[dict]:
        return self.record["effects"]

    @property
    def found(self) -> set[str]:
        return {e["name"] for e in self.record["effects"]}

    @property
    def unexplained(self) -> bool:
        return bool(self.record["unexplained"])

    def to_dict(self) -> dict:
        """The JSON-ready record (a deep copy)."""
        return copy.deepcopy(self.record)

    # ---------------------------------------------------------------- lognormal
    def lognormal(self, name: str) -> dict:
        """Lognormal uncertain input implied by the scale ``name``'s estimate and interval.

        Returns ``{"median": exp(mu), "sigma": sigma of log}`` (the 95 %
        interval is ``median * exp(+-1.96 sigma)``); for a scale this
        campaign does not identify, ``sigma`` is None and the median 1.
        """
        if name not in SCALES:
            raise KeyError(f"{name!r}: not a scale; one of {SCALES}")
        p = self.record["parameters"][name]
        return {"median": p["scale"], "sigma": p["log_sigma"], "identified": p["identified"]}

    def lognormals(self) -> dict:
        """:meth:`lognormal` for every scale (stored as ``lognormal_inputs``)."""
        return {s: self.lognormal(s) for s in SCALES}

    # ---------------------------------------------------------------- tables
    def rows(self) -> list[dict]:
        """Tidy rows: one per effect parameter and per scale."""
        out = []
        for e in self.record["effects"]:
            for p in e["parameters"]:
                out.append(
                    {
                        "kind": "effect",
                        "effect": e["name"],
                        "parameter": p["name"],
                        "value": p["value"],
                        "unit": p["unit"],
                        "lower_95": p["interval"][0],
                        "upper_95": p["interval"][1],
                        "null": p["null"],
                    }
                )
        for s, p in self.record["parameters"].items():
            iv = p["interval"] or [None, None]
            out.append(
                {
                    "kind": "parameter update",
                    "effect": None,
                    "parameter": s,
                    "value": p["scale"],
                    "unit": f"x estimate ({p['unit_of_base']})",
                    "lower_95": iv[0],
                    "upper_95": iv[1],
                    "null": 1.0,
                }
            )
        return out

    def to_pandas(self):
        """Tidy :class:`pandas.DataFrame` of :meth:`rows`."""
        import pandas as pd  # optional dependency, as in model.TransientResult.to_pandas

        return pd.DataFrame(self.rows())

    def summary_lines(self) -> list[str]:
        """What a person acts on: kept effects and parameter updates with intervals."""
        r = self.record
        lines = []
        if r["effects"]:
            lines.append("effects found:")
            for e in r["effects"]:
                for p in e["parameters"]:
                    line = (
                        f"  {e['name']}: {p['name']} = {p['value']:.4g} {p['unit']} "
                        f"(95 % [{p['interval'][0]:.4g}, {p['interval'][1]:.4g}])"
                    )
                    if "alternative_interval" in p:
                        a = p["alternative_interval"]
                        line += (
                            f" or {p['alternative_solution']:.4g} {p['unit']} "
                            f"(95 % [{a[0]:.4g}, {a[1]:.4g}]): not told apart by this campaign"
                        )
                    lines.append(line)
        else:
            lines.append("effects found: none")
        lines.append("parameter updates (scale on the estimate):")
        for s, p in r["parameters"].items():
            if p["identified"]:
                lines.append(
                    f"  {s}: x{p['scale']:.4f} (95 % [{p['interval'][0]:.4f}, "
                    f"{p['interval'][1]:.4f}])"
                )
            else:
                lines.append(f"  {s}: not identified (estimate held)")
        return lines


def effect_description(name: str) -> str:
    return EFFECTS[name].description
