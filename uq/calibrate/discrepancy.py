"""Model-discrepancy inflation of the fitted parameters' intervals.

The covariance of a fit (:class:`.fitresult.Fit`) holds when the model is right
and the whitened residual is noise. A real bench is never exactly the model:
a loss factor that follows another law than the fitted one, a hardening of
another form, a friction with a static peak. Then the estimates of the k and
c scales are precise (the load cells pin k_z to a few 1e-4) but biased by
more than their standard errors, and their 95 % intervals miss the truth.

Most such discrepancies make the best-fitting parameters change along the
record: with the amplitude (a nonlinearity) as the ringing decays, or with
the frequency between runs of different masses (a loss law). This module
measures that. The post-latch record of each run is cut into segments of two
periods of the slowest joint mode; in each segment a one-step (Gauss-Newton)
estimate of every parameter is taken from the fit's own Jacobian and
residual restricted to the segment's rows (the run's initial conditions free,
so each segment re-estimates its own state), with its covariance. Under the
model the segment estimates scatter as their covariances say; Cochran's
heterogeneity statistic per parameter,

    Q_p = sum_b w_b (theta_b - theta_bar)^2,   w_b = 1 / V_b,pp,

has expectation B - 1. The Birge ratio ``phi_p = Q_p / (B - 1)`` is the
variance inflation the data ask for; the parameter's variance becomes
``max(s2, phi_p)`` times the unit-noise variance (``s2`` the residual
variance ratio the fit already applies), so an interval only widens.

This is a random-effects (DerSimonian-Laird style) treatment of the
discrepancy: it widens intervals where the parameters drift along the
record; a bias common to every segment stays invisible to it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .engine import FitProblem
from .fitresult import Fit

__all__ = ["segment_labels", "heterogeneity", "inflate"]

#: segment length in periods of the slowest joint mode
PERIODS = 2.0
#: fewest informative segments for a heterogeneity estimate
MIN_SEGMENTS = 4


def segment_labels(P: FitProblem, periods: float = PERIODS) -> np.ndarray:
    """Segment label of every residual row of ``P`` (-1: pre-latch noise rows).

    Rows are laid out per run as :meth:`.engine.FitProblem._to_space` stacks
    them: the two whitened load channels, the three camera channels at their
    frames, the two pre-latch noise segments.
    """
    f_min = min(float(np.min(rd.f_n())) for rd in P.runs)
    seg = periods / max(f_min, 1e-6)
    labels, base = [], 0
    a0, a1 = P.noise
    for rd in P.runs:
        t = rd.t - rd.t[0]
        idx = np.floor(t / seg).astype(np.int64)
        n_seg = int(idx[-1]) + 1
        if n_seg > 1 and (t[-1] - seg * (n_seg - 1)) < 0.5 * seg:
            idx[idx == n_seg - 1] = n_seg - 2  # a short tail joins the segment before it
            n_seg -= 1
        parts = [idx[a0.order :], idx[a1.order :]]
        parts += [idx[fr] for fr in rd.frames]
        parts += [
            np.full(len(rd.pre0) - a0.order, -1 - base, np.int64),
            np.full(len(rd.pre1) - a1.order, -1 - base, np.int64),
        ]
        lab = np.concatenate(parts)
        labels.append(np.where(lab >= 0, lab + base, -1))
        base += n_seg
    return np.concatenate(labels)


def heterogeneity(fit: Fit, residual: np.ndarray, labels: np.ndarray, cols: list[int]):
    """Birge ratio per reported parameter from segment-wise one-step estimates.

    Parameters
    ----------
    fit : Fit
        With ``jac`` (residual Jacobian over every fitted parameter).
    residual : ndarray
        The whitened residual at the fit (rows of ``jac``).
    labels : ndarray
        Segment of each row (-1: not in any segment).
    cols : list of int
        Column of ``jac`` of each reported parameter (``fit.names``).

    Returns
    -------
    phi : ndarray
        (P,) ``Q_p / (B_p - 1)``; NaN where fewer than ``MIN_SEGMENTS``
        segments carry information on the parameter.
    n_segments : ndarray
        (P,) segments used per parameter.
    """
    J = fit.jac
    est, var = [], []
    for b in np.unique(labels[labels >= 0]):
        rows = labels == b
        Jb, rb = J[rows], residual[rows]
        active = np.flatnonzero(np.any(Jb != 0.0, axis=0))
        e = np.full(len(cols), np.nan)
        v = np.full(len(cols), np.nan)
        if len(active) and rows.sum() > 2 * len(active):
            A = Jb[:, active]
            d = np.linalg.norm(A, axis=0)
            d[d == 0] = 1.0
            H = (A / d).T @ (A / d)
            w, U = np.linalg.eigh(H)
            if w[0] > 1e-10 * w[-1]:
                Hinv = (U / w) @ U.T
                step = -(Hinv @ ((A / d).T @ rb)) / d  # Gauss-Newton: min |r + J step|
                cov = Hinv / np.outer(d, d)
                pos = {c: i for i, c in enumerate(active)}
                for j, c in enumerate(cols):
                    if c in pos:
                        e[j] = step[pos[c]]
                        v[j] = cov[pos[c], pos[c]]
        est.append(e)
        var.append(v)
    if not est:
        return np.full(len(cols), np.nan), np.zeros(len(cols), int)
    est, var = np.array(est), np.array(var)
    ok = np.isfinite(est) & np.isfinite(var) & (var > 0)
    phi = np.full(len(cols), np.nan)
    nb = ok.sum(axis=0)
    for j in range(len(cols)):
        if nb[j] < MIN_SEGMENTS:
            continue
        w = 1.0 / var[ok[:, j], j]
        x = est[ok[:, j], j]
        xbar = np.sum(w * x) / np.sum(w)
        phi[j] = float(np.sum(w * (x - xbar) ** 2) / (nb[j] - 1))
    return phi, nb


def inflate(
    P: FitProblem, fit: Fit, residual: np.ndarray, base_ratio: np.ndarray | None = None
) -> tuple[Fit, dict]:
    """``fit`` with its covariance widened by the segment heterogeneity.

    ``base_ratio`` (per reported parameter) is the ratio of ``fit.cov`` to the
    unit-noise covariance already applied (default: the residual variance ratio
    ``s2`` of the fit; after :func:`.sandwich.residual_spectrum_covariance`, its
    ``variance_ratio``): the Birge ratio widens an interval only beyond it.

    Returns the new fit and a record ``{parameter: {birge_ratio, segments,
    inflation}}`` (``inflation`` the factor on the standard error, >= 1).
    """
    if fit.jac is None or fit.jac_cols is None or fit.jac.shape[0] != len(residual):
        return fit, {}
    labels = segment_labels(P)
    if len(labels) > len(residual):
        return fit, {}
    # rows after the data's are the priors' (see ``engine.PRIOR_SIGMA``): in no segment
    labels = np.r_[labels, np.full(len(residual) - len(labels), -1, np.int64)]
    phi, nb = heterogeneity(fit, residual, labels, fit.jac_cols)
    if base_ratio is None:
        dof = max(1, fit.n - fit.n_params)
        base_ratio = np.full(len(fit.names), max(1.0, fit.chi2 / dof))
    base = np.where(np.isfinite(base_ratio) & (base_ratio > 0), base_ratio, 1.0)
    factor = np.where(np.isfinite(phi), np.sqrt(np.maximum(1.0, phi / base)), 1.0)
    cov = fit.cov * np.outer(factor, factor)
    info = {
        name: {
            "birge_ratio": None if not np.isfinite(phi[j]) else float(phi[j]),
            "segments": int(nb[j]),
            "inflation": float(factor[j]),
        }
        for j, name in enumerate(fit.names)
    }
    return dataclasses.replace(fit, cov=cov), info
