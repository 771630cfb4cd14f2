"""Model-form ensemble: intervals that cover the law forms the data do not reject.

A nonlinear library effect is fitted with one law (the friction's Lorentzian static
peak, the cubic hardening). When the bench follows another law, the k and c scales
take up the difference: the estimates are precise and biased, and the bias is common
to the whole record, so the segment heterogeneity of :mod:`.discrepancy` cannot see
it (measured on the independent generator: c_theta covered in 30 % of seeds under a
Stribeck law of another form at 10x, 65 % under a hardening of another form).

This module refits the final model with alternative law forms of each kept nonlinear
effect, defined here on the fit's own grounds (not taken from any generator):

* ``friction_z``, ``friction_theta``: the static peak's shape
  ``1 / (1 + |v / v_s|^n)`` with ``n = 4`` beside the fit's Lorentzian ``n = 2``: the
  same static level and velocity scale, a peak that falls off faster (the Lorentzian's
  tail keeps friction above the Coulomb
  level at intermediate velocities, which the viscous damping then trades against);
* ``hardening_z``, ``hardening_theta``: a quintic term,
  ``k q (1 + beta r^2 + gamma r^4)`` (``r = q / q_ref``), the next term of an odd
  polynomial hardening law, nested in the cubic.

Each refit starts from the primary fit's solution (its parameters and initial
conditions; a new parameter at zero), so it stays in the primary's basin instead of
falling into distant minima. A form is **not rejected by the data** when

* Vuong's (1989) test of non-nested models does not prefer the best of the forms (the
  primary included) to it at 5 %: with ``d_t = r_form,t^2 - r_best,t^2`` the difference
  of the squared whitened residuals per row, ``Z = sum d / sqrt(V)`` with ``V`` the
  long-run variance of ``sum d`` (per channel and run, a Parzen window of
  :data:`.sandwich.MAX_LAG` lags: the residual stays coloured after the whitening), and
  the form is kept while ``Z <= 1.96``. Vuong's test allows both forms to be wrong,
  which they are here (the bench follows neither law); it asks whether the data tell
  them apart, with the sampling scatter of the likelihood ratio, not only its size (for
  two forms whose predictions differ by ``delta`` on unit white noise ``Z`` is about
  ``sqrt(sum delta^2) / 2``: a chi2 difference of about 15). No complexity penalty: the
  question is whether the data reject the form, not which form is simplest (a nested
  form is never rejected in favour of the form it contains). BIC weights are not used:
  on 10^4-10^5 samples a difference of a few tens of chi2 gives weights of 1e-5, so
  they collapse onto one form where the data do not tell the forms apart beyond their
  sampling scatter, which would report the primary form's bias as certainty;
* and it drives no parameter to a bound (as in the selection: the form then bends the
  model to absorb something else).

The reported k and c scale intervals are the primary estimate with a standard error
that reaches every non-rejected form's 95 % interval (the forms' standard errors taken
at the primary's inflation by :mod:`.sandwich` and :mod:`.discrepancy`):
``record.scale_entries`` reports ``single_form_interval`` (the primary form alone) and
``model_form_interval`` (the hull of the forms' intervals) beside ``interval``, so the
share of the width that is model form is visible. The estimate stays the primary
form's. This is the "union of intervals" rule of model-form uncertainty (e.g. Draper
1995, the model-set intervals of Burnham and Anderson 2002 ch. 4 without the weights).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .effects import Param
from .engine import FitProblem
from .fitresult import Fit
from .sandwich import MAX_LAG, row_blocks
from .selection import at_bounds

__all__ = ["LawForm", "FORMS", "fit_forms", "apply_forms"]

_Z = 1.959963984540054


@dataclass(frozen=True)
class LawForm:
    """An alternative law form of a nonlinear library effect.

    Attributes
    ----------
    name : str
        Short description, reported.
    fixed : dict
        Constants of the law the engine reads (:attr:`.engine.FitProblem.law_form`).
    params : tuple of Param
        Free parameters the form adds (:attr:`.engine.FitProblem.form_params`).
    """

    name: str
    fixed: dict = field(default_factory=dict)
    params: tuple[Param, ...] = ()


#: The alternative forms per nonlinear effect.
_PEAK_FORMS = (
    LawForm("static peak 1 / (1 + |v / v_s|^4) (the fit's: exponent 2)", {"peak_exponent": 4.0}),
)
FORMS: dict[str, tuple[LawForm, ...]] = {
    # one peak-shape form for the dry friction of both DoFs (fitted once when both are kept)
    "friction_z": _PEAK_FORMS,
    "friction_theta": _PEAK_FORMS,
    "hardening_z": (
        LawForm(
            "cubic + quintic k_z z (1 + beta_z r^2 + gamma_z r^4)",
            {},
            (Param("gamma_z", "-", 0.0, (-3.0, 3.0), 0.0, 0.05),),
        ),
    ),
    "hardening_theta": (
        LawForm(
            "cubic + quintic k_theta theta (1 + beta_theta r^2 + gamma_theta r^4)",
            {},
            (Param("gamma_theta", "-", 0.0, (-3.0, 3.0), 0.0, 0.05),),
        ),
    ),
}

#: Vuong statistic above which the data reject a form (two-sided 5 %).
REJECT_Z = 1.959963984540054


def vuong_z(P: FitProblem, r_form: np.ndarray, r_best: np.ndarray, max_lag: int = MAX_LAG) -> float:
    """Vuong's statistic of ``r_form`` against ``r_best`` (whitened residuals of ``P``).

    ``sum d / sqrt(V)``, ``d`` the difference of the squared residuals per data row and
    ``V`` its sum's long-run variance: per channel and run block (:func:`.sandwich.row_blocks`)
    the autocovariances of the centred ``d`` to ``max_lag`` lags under a Parzen window.
    Positive: ``r_form`` fits worse.
    """
    blocks = [idx for b in row_blocks(P).values() for idx in b if len(idx)]
    rows = np.concatenate(blocks)
    d = r_form[rows] ** 2 - r_best[rows] ** 2
    total = float(d.sum())
    x = d - d.mean()
    u = np.arange(max_lag + 1) / (max_lag + 1)
    w = np.where(u <= 0.5, 1 - 6 * u**2 + 6 * u**3, 2 * (1 - u) ** 3)
    var, row = 0.0, 0
    for idx in blocks:
        xb = x[row : row + len(idx)]
        row += len(idx)
        m = min(max_lag, len(xb) - 1)
        g = np.array([xb[: len(xb) - k] @ xb[k:] for k in range(m + 1)])
        var += g[0] + 2.0 * float(w[1 : m + 1] @ g[1:])
    if var <= 0:
        return 0.0 if total == 0 else float(np.sign(total) * np.inf)
    return total / float(np.sqrt(var))


def _at_bound(P: FitProblem, fit: Fit) -> list[str]:
    """Parameters of ``fit`` at a bound (:func:`.selection.at_bounds`), but the lateral
    scales, which sit under their prior as nuisance (as in the selection)."""
    pinned = at_bounds(P, fit)
    return [n for n in fit.names if n in pinned and not n.startswith(("log_k_x", "log_c_x"))]


def fit_forms(
    P: FitProblem,
    fit: Fit,
    chosen: list[str],
    z_reject: float = REJECT_Z,
    say=None,
    deadline: float | None = None,
) -> dict:
    """Refit ``fit`` with each alternative form of its kept nonlinear effects.

    Parameters
    ----------
    P : FitProblem
    fit : Fit
        The primary (final) fit, with the library's forms.
    chosen : list of str
        The kept effects.
    z_reject : float
        Vuong statistic (:func:`vuong_z`) against the best form beyond which the data
        reject a form.
    say : callable, optional
        Progress lines.
    deadline : float, optional
        ``time.perf_counter()`` value after which no form is fitted (said in the record).

    Returns
    -------
    dict
        Per effect: the primary's ``primary_chi2`` and ``primary_vuong_z``, and ``forms``, a
        list of form records: ``form``, ``chi2``, ``likelihood_ratio`` and ``vuong_z``
        (against the best form), ``at_bounds``, ``accepted``, the reported parameters'
        ``values`` and ``se`` (the fit's own), and ``_fit`` (the refit, not serialised).
    """
    out: dict[str, list[dict]] = {}
    done: dict[int, str] = {}  # forms shared by several effects: fitted once
    for e in chosen:
        if e not in FORMS or e not in fit.effects:
            continue
        if id(FORMS[e]) in done:
            out[e] = out[done[id(FORMS[e])]]
            continue
        done[id(FORMS[e])] = e
        recs = []
        for form in FORMS[e]:
            if deadline is not None and time.perf_counter() > deadline:
                recs.append({"form": form.name, "accepted": False, "reason": "time budget"})
                continue
            P.law_form, P.form_params = dict(form.fixed), tuple(form.params)
            try:
                with np.errstate(all="ignore"):
                    f = P.fit(fit.effects, start=fit.start())
                bent = _at_bound(P, f)
            except (np.linalg.LinAlgError, FloatingPointError, ValueError, ZeroDivisionError):
                f, bent = None, []
            finally:
                P.law_form, P.form_params = {}, ()
            if f is None or not np.isfinite(f.chi2):
                recs.append({"form": form.name, "accepted": False, "reason": "fit failed"})
                continue
            recs.append(
                {
                    "form": form.name,
                    "chi2": float(f.chi2),
                    "at_bounds": bent,
                    "values": {n: f.value(n) for n in f.names},
                    "se": {n: f.se(n) for n in f.names},
                    "_fit": f,
                }
            )
        fits = [r for r in recs if "_fit" in r]
        best = min([fit] + [r["_fit"] for r in fits], key=lambda f: f.chi2)
        for r in fits:
            z = vuong_z(P, r["_fit"].resid, best.resid)
            r["likelihood_ratio"] = float(r["chi2"] - best.chi2)
            r["vuong_z"] = float(z)
            r["accepted"] = bool(z <= z_reject and not r["at_bounds"])
            if not r["accepted"]:
                r["reason"] = (
                    f"parameters at a bound: {', '.join(r['at_bounds'])}"
                    if r["at_bounds"]
                    else f"rejected by the data: Vuong z {z:.2f} > {z_reject:.2f}"
                )
        out[e] = {
            "primary_chi2": float(fit.chi2),
            "primary_vuong_z": float(vuong_z(P, fit.resid, best.resid)),
            "forms": recs,
        }
        if say:
            for r in recs:
                z = r.get("vuong_z")
                say(
                    f"  {e}, law form '{r['form']}': "
                    + (f"Vuong z {z:.2f}, " if z is not None else "")
                    + ("kept in the intervals" if r["accepted"] else r.get("reason", ""))
                )
    return out


def apply_forms(P: FitProblem, raw: Fit, final: Fit, forms: dict) -> dict:
    """Set ``P.model_form_scales`` from ``forms``; the record for ``calibration.json``.

    ``raw`` is the primary fit before the noise (:mod:`.sandwich`) and discrepancy
    (:mod:`.discrepancy`) inflation, ``final`` after them: each form's standard errors
    are multiplied by the primary's inflation of the same parameter, so the forms'
    intervals rest on the same noise model as the primary's.
    """
    P.model_form_scales = {}
    rec = {}
    for e, ent in forms.items():
        scales = []
        for r in ent["forms"]:
            if not r.get("accepted"):
                continue
            alt = {}
            for n in raw.names:
                if not n.startswith("log_") or n not in r["values"]:
                    continue
                s0, s1 = raw.se(n), final.se(n)
                infl = s1 / s0 if s0 > 0 and np.isfinite(s1 / s0) else 1.0
                alt[n] = (r["values"][n], r["se"][n] * max(1.0, infl))
            scales.append(alt)
        if scales:
            P.model_form_scales[e] = scales
        rec[e] = {
            "primary_vuong_z": ent["primary_vuong_z"],
            "forms": [{k: v for k, v in r.items() if k != "_fit"} for r in ent["forms"]],
        }
    return rec
