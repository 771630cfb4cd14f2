"""Tests of an effect's level at the calibration's level :data:`ALPHA`: the boundary-aware
likelihood-ratio reference (:func:`chibar_p`) and the check under the residual's own
noise spectrum (:func:`robust_test`), read by :mod:`.selection`."""

from __future__ import annotations

import numpy as np

from .effects import EFFECTS, null_value
from .engine import FitProblem as Problem
from .fitresult import Fit
from .sandwich import residual_spectrum_covariance

__all__ = ["ALPHA", "chibar_p", "robust_test"]

#: Level of the tests that decide whether an effect's parameter excludes its null.
ALPHA = 0.05


def chibar_p(lr: float, k: int = 1) -> float:
    """p-value of a likelihood ratio whose ``k`` parameters' nulls lie on their bounds.

    Under the null the statistic follows the chi-bar-squared mixture
    ``sum_i C(k, i) 2^-k chi2_i`` (Self and Liang 1987, case 5, for parameters with
    uncorrelated estimates; ``chi2_0`` a point mass at 0), not ``chi2_k``: a level that
    cannot be negative sits at its bound in half the null data sets.
    """
    from math import comb

    from scipy.stats import chi2

    lr = max(0.0, float(lr))
    p = sum(comb(k, i) * 2.0**-k * chi2.sf(lr, i) for i in range(1, k + 1))
    return float(p + (2.0**-k if lr <= 0.0 else 0.0))


#: One-sided and two-sided normal quantiles of :data:`ALPHA`.
_Z1, _Z2 = 1.6448536269514722, 1.959963984540054


def robust_test(P: Problem, fit: Fit, effect: str) -> tuple[bool, dict, float]:
    """Whether ``effect``'s level still excludes its null under the residual's own spectrum.

    The likelihood ratio and the Wald interval rest on the noise model; a model that
    misses part of the record (a friction law of another form, a line of pick-up the AR
    model absorbs) leaves a residual whose spectrum differs from it, and a nested effect
    then gains likelihood it would not under the measured spectrum. With the sandwich
    covariance of :mod:`.sandwich` (the noise spectrum measured in the candidate's own
    residual) each tested parameter's ``z = (value - null) / se`` must reach the normal
    quantile of :data:`ALPHA` (one-sided for a level whose null is its bound, two-sided
    otherwise).

    Returns
    -------
    bool
        The z test passed (True where the sandwich is not available).
    dict
        ``z`` per tested parameter.
    float
        The largest ratio of a tested parameter's sandwich variance to the model's (not
        below 1): the caller divides the likelihood ratio by it (the quasi-likelihood
        adjustment of a likelihood ratio under a misspecified variance) and holds the
        result to the same BIC margin.
    """
    f2, info = residual_spectrum_covariance(P, fit)
    if not info:
        return True, {}, 1.0
    out, ok, ratio = {}, False, 1.0
    for q in EFFECTS[effect].params:
        if not q.tested or q.name not in f2.names:
            continue
        se = f2.se(q.name)
        z = (f2.value(q.name) - null_value(q, P.eta)) / se if se > 0 else np.inf
        out[q.name] = float(z)
        ok |= bool(z >= _Z1) if q.null_on_bound else bool(abs(z) >= _Z2)
        vr = (info["parameters"].get(q.name) or {}).get("variance_ratio")
        if vr is not None and np.isfinite(vr):
            ratio = max(ratio, float(vr))
    return ok or not out, out, ratio
