"""Restarts of a nonlinear fit along the lateral-tilt valley (basin hopping).

With a CM offset the tilt mode carries lateral motion, so the data fix a combination
of k_x and k_theta far better than either: the likelihood has a long valley along
which ``log k_x`` and ``log k_theta`` trade (``d log k_theta / d log k_x`` about -0.07
on the bench). With a dry friction in the model the valley is also rugged: every
velocity reversal in the records is a step of the friction force (twice the Coulomb
level within a sample or two), the whitening filter weighs the steps' high-frequency
content heavily, and a step's timing moves with the stiffnesses, so each reversal
digs a narrow well in the parameter space. Levenberg-Marquardt from the selection's
start stops in one of the wells: measured on the independent generator (friction at
10x its noise-equivalent size, seed 108) the selected fit sat 5 562 chi2 units above a
fit 10 % lower in k_x, its k_x and k_theta 10.8 and -11.1 standard errors from the
truth, where that fit has -0.3 and +0.5; a refit from its own values did not move
(Levenberg-Marquardt found no descent along its scaled steps).

:func:`hop` refits the model from starts displaced along the valley (``log k_x`` by
each of :data:`STEPS` for every design group, ``log k_theta`` by the valley's slope
from the fit's own covariance times the same step), keeps the best solution, and
repeats from it while a round lowers chi2 by more than :data:`MIN_GAIN`, up to
:data:`ROUNDS` rounds. Only a fit that does not reach the noise is restarted (a load
channel's whitened residual variance per sample at or above ``1 +``
:data:`.diagnostics.CHI2_TOL`, the residual analysis' threshold): a fit in a well
leaves the misfit of its misaligned steps (seed 108: 1.46 and 1.34), and a fit at the
noise has no well left to leave worth the four refits (on the six-run friction bench
campaign they made ``calibrate`` take 32-33 s instead of 22 s, to return to the same
solution). A linear (variable-projection) fit is not rugged and is left as
it is (the restarts of a CM shift's fit return to its basin: :func:`.selection.explore_solutions`
handles that effect's own ambiguity).
"""

from __future__ import annotations

import time

import numpy as np

from .diagnostics import CHI2_TOL
from .effects import EFFECTS
from .engine import FitProblem
from .fitresult import Fit

__all__ = ["STEPS", "ROUNDS", "MIN_GAIN", "load_variance", "valley_slope", "hop"]

#: Displacements of ``log k_x`` of the restarts (``log k_theta`` moves along the valley).
STEPS = (-0.10, -0.05, 0.05, 0.10)
#: The most rounds of restarts.
ROUNDS = 3
#: A round that lowers chi2 by less than this ends the search (chi2 units).
MIN_GAIN = 1.0


def load_variance(fit: Fit) -> dict[str, float]:
    """Whitened residual variance per sample of each load-cell channel (1 at the noise)."""
    out = {}
    for ch in ("F_ch0", "F_ch1"):
        r = [np.asarray(w[ch]) for w in fit.wres if len(w.get(ch, ()))]
        n = sum(len(v) for v in r)
        if n:
            out[ch] = float(sum(float(v @ v) for v in r) / n)
    return out


def valley_slope(fit: Fit, x_name: str, t_name: str) -> float:
    """``d log k_theta / d log k_x`` along the valley of ``fit``'s likelihood.

    The major axis of the covariance of the two log scales (the direction the data fix
    worst), as the ratio of its components; 0 when the axis has no k_x component.
    """
    i, j = fit.names.index(x_name), fit.names.index(t_name)
    C = fit.cov[np.ix_([i, j], [i, j])]
    if not np.all(np.isfinite(C)):
        return 0.0
    _, U = np.linalg.eigh(C)
    v = U[:, -1]
    return float(v[1] / v[0]) if abs(v[0]) > 1e-12 else 0.0


def hop(
    P: FitProblem, fit: Fit, say=None, deadline: float | None = None
) -> tuple[Fit, dict | None]:
    """The best of ``fit`` and its refits from starts along the lateral-tilt valley.

    Parameters
    ----------
    P : FitProblem
    fit : Fit
        A converged fit; nothing is done unless it holds a nonlinear effect, fits
        ``log k_x`` and ``log k_theta`` and leaves a load channel's residual above the
        noise (:func:`load_variance`).
    say : callable, optional
        Progress lines.
    deadline : float, optional
        ``time.perf_counter()`` value after which no restart is started.

    Returns
    -------
    Fit
        The solution with the lowest chi2 (``fit`` itself when no restart beats it).
    dict or None
        The record (None when not applied): the valley slope per design group, per
        round the chi2 of each start relative to the round's starting fit, and the total
        ``chi2_gain``.
    """
    if all(EFFECTS[e].linear for e in fit.effects):
        return fit, None
    misfit = load_variance(fit)
    if max(misfit.values(), default=0.0) < 1.0 + CHI2_TOL:
        return fit, None
    pairs = []
    for n in fit.names:
        if n.startswith("log_k_x"):
            t = "log_k_theta" + n[len("log_k_x") :]
            if t in fit.names:
                pairs.append((n, t))
    if not pairs:
        return fit, None
    best, chi0 = fit, fit.chi2
    rec: dict = {
        "load_variance_per_sample": misfit,
        "steps_log_k_x": list(STEPS),
        "rounds": [],
        "stopped": None,
    }
    for _round in range(ROUNDS):
        slopes = {x: valley_slope(best, x, t) for x, t in pairs}
        trial = []
        for d in STEPS:
            if deadline is not None and time.perf_counter() > deadline:
                rec["stopped"] = "time budget"
                break
            st = dict(best.p)
            for x, t in pairs:
                st[x] = best.p[x] + d
                st[t] = best.p[t] + d * slopes[x]
            try:
                with np.errstate(all="ignore"):
                    f = P.fit(best.effects, start={**st, "ics": best.ics, "held": best.held})
            except (np.linalg.LinAlgError, FloatingPointError, ValueError, ZeroDivisionError):
                f = None
            ok = f is not None and np.isfinite(f.chi2)
            trial.append((d, f if ok else None))
        gains = {f"{d:+.2f}": (None if f is None else float(f.chi2 - best.chi2)) for d, f in trial}
        rec["rounds"].append({"valley_slope": slopes, "chi2_change": gains})
        cands = [f for _, f in trial if f is not None]
        new = min(cands, key=lambda f: f.chi2) if cands else None
        if new is None or new.chi2 >= best.chi2 - MIN_GAIN:
            if new is not None and new.chi2 < best.chi2:
                best = new
            break
        best = new
        if rec["stopped"]:
            break
    rec["chi2_gain"] = float(chi0 - best.chi2)
    if say:
        say(
            f"  restarts along the lateral-tilt valley ({len(rec['rounds'])} round(s)): chi2 "
            + (f"lower by {rec['chi2_gain']:.1f}" if rec["chi2_gain"] > 0 else "not lowered")
        )
    return best, rec
