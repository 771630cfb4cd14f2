"""Profile likelihood of an effect's parameter, traced by continuation.

The likelihood of a small CM shift is far from quadratic: the data fix the coupled
lateral-tilt frequency, and along the shift the lateral stiffness and the tilt stiffness
trade to keep it. Measured on the independent generator (CM shift at 3x its
noise-equivalent size, 10.7 mm, seed 103) the best fit sat at -3.0 mm with k_x 1.03
+- 0.011 (the truth 0.925, 9.5 standard errors off), while with the shift held at
-10.5 mm the refitted model was only 3.1 chi2 units worse, its k_x 0.931 and k_theta
0.832 (truth 0.925, 0.835). Refits from the fit's or the updated model's scales never
reached those solutions (they fall back to the basin at -3 mm), and the Wald interval at
the best fit, from its local curvature, does not reach them either.

:func:`trace` holds the parameter at a sequence of values stepping away from the fit on
each side, refits every other parameter at each (warm-started from the previous value,
so the path follows the valley continuously) and stops where the likelihood ratio to
the fit reaches the threshold (the profile-likelihood interval's end, linearly
interpolated) or the parameter's sign changes. A scale's region is then, in the
quadratic approximation about each point of the path, the union of
``u(q) +- sqrt(threshold - LR(q)) * se(u | q)`` over the path, ``se(u | q)`` the
scale's standard error with the parameter held (the Schur complement of the fit's
covariance). That is the set of scale values whose profile likelihood ratio stays below
the threshold, the profile-likelihood interval of each scale (Venzon and Moolgavkar's
construction, here along one direction). A point of the path better than the fit
(the fit in a shallower basin) is refitted free and, when better, becomes the fit.
"""

from __future__ import annotations

import time

import numpy as np

from .effects import EFFECTS
from .engine import FitProblem
from .fitresult import Fit

__all__ = ["MAX_STEPS", "MIN_GAIN", "conditional_se", "trace"]

#: The most held values on each side of the fit.
MAX_STEPS = 12
#: A point of the path this much better than the fit (chi2 units) is refitted free.
MIN_GAIN = 1.0
_Z = 1.959963984540054
_ERRORS = (np.linalg.LinAlgError, FloatingPointError, ValueError, ZeroDivisionError)


def conditional_se(fit: Fit, held: str) -> dict[str, float]:
    """Standard error of each log scale of ``fit`` with ``held`` fixed.

    The Schur complement of ``held``'s entry in the fit's covariance:
    ``var(u | q) = C_uu - C_uq^2 / C_qq``; a fit with ``held`` out of its parameters
    has that covariance already.
    """
    if held not in fit.names:
        return {n: fit.se(n) for n in fit.names if n.startswith("log_")}
    j = fit.names.index(held)
    cqq = float(fit.cov[j, j])
    out = {}
    for i, n in enumerate(fit.names):
        if not n.startswith("log_"):
            continue
        v = float(fit.cov[i, i])
        if cqq > 0 and np.isfinite(cqq):
            v -= float(fit.cov[i, j]) ** 2 / cqq
        out[n] = float(np.sqrt(max(v, 0.0)))
    return out


def _refit(P: FitProblem, fit: Fit, start: Fit, *, held=None, bounds=None) -> Fit | None:
    """``fit``'s model refitted from ``start``: with ``held`` (``{name: value}``) out of the
    fitted parameters (its covariance is then conditional), or within ``bounds``
    (``{name: (lo, hi)}``); None when the fit fails."""
    P.held, P.search_bounds = dict(held or {}), dict(bounds or {})
    try:
        with np.errstate(all="ignore"):
            f = P.fit(fit.effects, start.start())
    except _ERRORS:
        f = None
    finally:
        P.held, P.search_bounds = {}, {}
    return f if f is not None and np.isfinite(f.chi2) else None


def _side(P, fit, name, sgn, bounds, threshold, s2, deadline):
    """Held values stepping from ``fit`` in direction ``sgn``; the points and the end."""
    v0, se0 = fit.value(name), fit.se(name)
    lo, hi = bounds
    h = 0.5 * se0 if np.isfinite(se0) and se0 > 0 else 0.005 * (hi - lo)
    pts, prev, prev_lr, prev_q = [], fit, 0.0, v0
    end = None
    for _ in range(MAX_STEPS):
        if deadline is not None and time.perf_counter() > deadline:
            end = "time budget"
            break
        q = prev_q + sgn * h
        last = False
        edge = hi if sgn > 0 else lo
        if (q - edge) * sgn >= 0:
            q, last = edge - sgn * 1e-6 * (hi - lo), True
        f = _refit(P, fit, prev, held={name: q})
        if f is None:
            end = "refit failed"
            break
        lr = (f.chi2 - fit.chi2) / s2
        pts.append((q, lr, f))
        if lr >= threshold:
            end = "threshold"
            break
        if last:
            end = "bound"
            break
        inc = lr - prev_lr
        # steps of about a quarter to one chi2 unit: a quadratic likelihood is sampled at
        # half a standard error, where the region's supremum is reached within 0.3 %
        h = h * 2.0 if inc < 0.25 else (h * 0.5 if inc > 1.0 else h)
        prev, prev_lr, prev_q = f, lr, q
    else:
        end = "steps"
    return pts, end


def trace(
    P: FitProblem,
    fit: Fit,
    effect: str,
    threshold: float,
    *,
    deadline: float | None = None,
    restarts: int = 2,
) -> tuple[Fit, dict, list[dict]]:
    """Profile likelihood of ``effect``'s first parameter about ``fit``.

    Parameters
    ----------
    P : FitProblem
    fit : Fit
        A converged fit holding ``effect``.
    effect : str
        An effect whose first parameter has a sign (searched in ``fit``'s half space).
    threshold : float
        Likelihood ratio (chi2 units, divided by the fit's residual variance ratio when
        above one) at which the profile-likelihood interval ends.
    deadline : float, optional
        ``time.perf_counter()`` value after which no further value is held.
    restarts : int
        The most times a better point of the path is refitted free and the trace
        repeated from it.

    Returns
    -------
    Fit
        ``fit``, or the better solution a free refit from the path found.
    dict
        The record: the parameter, its profile-likelihood interval, each side's end
        (``threshold``, ``bound``, ``steps``, ``time budget``) and the path (held value,
        likelihood ratio, log scales).
    list of dict
        Per point of the path inside the region, ``{log scale: (value, half width /
        1.96)}``: the scale's profile region is the union of ``value +- 1.96 * that``.
    """
    q = EFFECTS[effect].params[0].name
    moved = 0
    for attempt in range(restarts + 1):
        v0 = fit.value(q)
        plo, phi = P.bounds(q)
        bounds = (max(plo, 0.0), phi) if v0 > 0 else (plo, min(phi, 0.0))
        s2 = max(1.0, fit.chi2 / max(1, fit.n - fit.n_params))
        sides = {sgn: _side(P, fit, q, sgn, bounds, threshold, s2, deadline) for sgn in (-1, 1)}
        pts = [p for side, _ in sides.values() for p in side]
        better = min(pts, key=lambda p: p[1], default=None)
        if attempt == restarts or better is None or better[1] > -MIN_GAIN:
            break
        f = _refit(P, fit, better[2], bounds={q: bounds})
        if f is None or f.chi2 >= fit.chi2 - MIN_GAIN:
            break
        fit, moved = f, moved + 1
    c0 = conditional_se(fit, q)
    region = [{n: (fit.value(n), c0[n] * np.sqrt(threshold) / _Z) for n in c0}]
    interval, path, ends = [fit.value(q), fit.value(q)], [], {}
    for sgn, (pts, end) in sides.items():
        ends["low" if sgn < 0 else "high"] = end
        qa, la, ua = fit.value(q), 0.0, {n: fit.value(n) for n in c0}
        for qb, lb, f in pts:
            cb = conditional_se(f, q)
            ub = {n: f.value(n) for n in c0}
            path.append(
                {
                    "value": qb,
                    "likelihood_ratio": lb,
                    "scales": {n[4:]: float(np.exp(ub[n])) for n in c0},
                }
            )
            if lb < threshold:
                w = np.sqrt(threshold - max(lb, 0.0)) / _Z
                region.append({n: (ub[n], cb[n] * w) for n in c0})
                qa, la, ua = qb, lb, ub
                interval[0 if sgn < 0 else 1] = qb
            else:  # the end: interpolated where the ratio crosses the threshold
                t = (threshold - la) / (lb - la) if lb > la else 1.0
                qe = qa + t * (qb - qa)
                region.append({n: (ua[n] + t * (ub[n] - ua[n]), 0.0) for n in c0})
                interval[0 if sgn < 0 else 1] = qe
    path.sort(key=lambda p: p["value"])
    rec = {
        "parameter": q,
        "value": fit.value(q),
        "threshold": threshold,
        "interval": [float(min(interval)), float(max(interval))],
        "ends": ends,
        "free_refits_adopted": moved,
        "path": path,
    }
    return fit, rec, region
