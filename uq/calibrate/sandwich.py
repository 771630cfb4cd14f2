"""Covariance of a fit under the noise spectrum measured in its own residual (sandwich).

The fit (:mod:`.engine`) whitens each load-cell channel with the AR model of
:mod:`.noise`, estimated from the first half of each pre-latch record: a few
hundred samples per run. Its covariance ``(J^T J)^-1`` holds when the whitened
noise is white with unit variance. On the independent generator's noise (AR(1)
through a Butterworth low-pass, quantised) the AR model chosen by AIC from
750 samples is off at the low frequencies that carry the parameters (the
joint's modes, and 0 Hz for the channel zeros and a bias load): by -7 % to
+13 % in spectral density for the orders AIC picks, even with exact
autocovariances, and by +-28 % (one standard deviation) from campaign to
campaign from the short record. The whitened post-latch residual holds ten
times as many samples of the same noise.

This module measures the whitened residual's spectrum and uses it. Per
load-cell channel the residual's autocovariance is pooled over runs and over
the post- and pre-latch blocks, corrected for the fitted directions (the
expectation of ``sum_t r_t r_{t+k}`` under white noise is
``N_k - sum_t H_{t,t+k}``, with ``H`` the projection onto the channel zeros
and the fit's Jacobian), and smoothed by a Parzen lag window of
:data:`MAX_LAG` lags (a spectral resolution of about ``fs / MAX_LAG``; the
Parzen window keeps the estimate positive). The covariance of the estimates
is then the sandwich

    C = G B G,   G = (J^T J)^-1,   B = J^T S J,

with ``S`` the block-Toeplitz covariance of the whitened noise implied by that
spectrum (blocks of one channel and one run's post- or pre-latch record; no
correlation between blocks or channels). ``B`` is computed exactly in the
frequency domain (zero padding beyond the block length plus the window). The
camera channels are treated as white at their own residual variance ratio
(not below 1: the pre-latch sigma includes the frame jitter at the approach
speed, so it is conservative by construction), the prior rows as unit
variance. When the whitened residual is white with unit variance the
sandwich equals ``(J^T J)^-1``; when the model does not fit to the noise, the
misfit's power near the frequencies a parameter is estimated at widens its
interval (the residual variance ratio the fit applies, ``s2``, is replaced
by this measurement, channel by channel and band by band).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .engine import FitProblem
from .fitresult import Fit

__all__ = ["MAX_LAG", "row_blocks", "residual_spectrum_covariance"]

#: lags of the Parzen window of the residual's autocovariance (resolution ~ fs / MAX_LAG)
MAX_LAG = 64


def row_blocks(P: FitProblem) -> dict[str, list[np.ndarray]]:
    """Row indices of the residual per channel and block, in the layout of the fit.

    Returns ``{"F_ch0": [...], "F_ch1": [...], "x": [...], "z": [...],
    "theta": [...]}``: per load-cell channel one index array per run and
    record (post-latch, then pre-latch), per camera channel one per run.
    """
    a0, a1 = P.noise
    out: dict[str, list[np.ndarray]] = {c: [] for c in ("F_ch0", "F_ch1", "x", "z", "theta")}
    row = 0
    pre = []
    for rd in P.runs:
        n0, n1 = len(rd.t) - a0.order, len(rd.t) - a1.order
        out["F_ch0"].append(np.arange(row, row + n0))
        row += n0
        out["F_ch1"].append(np.arange(row, row + n1))
        row += n1
        for j, c in enumerate(("x", "z", "theta")):
            m = len(rd.frames[j])
            out[c].append(np.arange(row, row + m))
            row += m
        m0, m1 = len(rd.pre0) - a0.order, len(rd.pre1) - a1.order
        pre.append(("F_ch0", np.arange(row, row + m0)))
        row += m0
        pre.append(("F_ch1", np.arange(row, row + m1)))
        row += m1
    for c, idx in pre:
        out[c].append(idx)
    return out


def _parzen(max_lag: int) -> np.ndarray:
    u = np.arange(max_lag + 1) / (max_lag + 1)
    return np.where(u <= 0.5, 1 - 6 * u**2 + 6 * u**3, 2 * (1 - u) ** 3)


def _lag_sums(a: np.ndarray, b: np.ndarray, max_lag: int, L: int) -> np.ndarray:
    """``sum_t sum_j a[t, j] b[t + k, j]`` for ``k = 0..max_lag`` (FFT, no wrap-around)."""
    fa = np.fft.rfft(a, n=L, axis=0)
    fb = np.fft.rfft(b, n=L, axis=0)
    c = np.fft.irfft(np.sum(np.conj(fa) * fb, axis=1), n=L)
    return c[: max_lag + 1]


def residual_spectrum_covariance(
    P: FitProblem, fit: Fit, max_lag: int = MAX_LAG
) -> tuple[Fit, dict]:
    """``fit`` with its covariance from the noise spectrum measured in its residual.

    Parameters
    ----------
    P : FitProblem
        The problem ``fit`` was fitted on (its nuisance columns as at the fit).
    fit : Fit
        With ``jac``, ``jac_cols`` and ``resid`` (residual rows of ``jac``).
    max_lag : int
        Lags of the Parzen window.

    Returns
    -------
    Fit
        A copy with ``cov`` the sandwich covariance of the reported parameters.
    dict
        Per load-cell channel the whitened residual's spectral level (1 under the
        noise model) at 0 Hz and at the lowest joint frequency, and its variance
        per sample; per camera channel its variance ratio; per parameter the ratio
        of the sandwich variance to the fit's (``variance_ratio``).
    """
    J, r = fit.jac, fit.resid
    if J is None or fit.jac_cols is None or r is None or J.shape[0] != len(r) or J.shape[0] < P.n:
        return fit, {}
    n_data = P.n
    nparam = J.shape[1]
    JtJ = J.T @ J
    d = np.sqrt(np.maximum(np.diag(JtJ), 1e-300))
    G = np.linalg.pinv(JtJ / np.outer(d, d), rcond=1e-12) / np.outer(d, d)
    blocks = row_blocks(P)
    # zero (and nuisance) columns of every run, as rows of the full residual
    Qrows: list[tuple[np.ndarray, np.ndarray]] = []
    row = 0
    for i in range(len(P.runs)):
        m = len(P.data[i])
        Qrows.append((np.arange(row, row + m), P._Q[i]))
        row += m
    Qfull = np.zeros((n_data, sum(q.shape[1] for _, q in Qrows)))
    col = 0
    for idx, q in Qrows:
        Qfull[idx, col : col + q.shape[1]] = q
        col += q.shape[1]
    JG = J[:n_data] @ G
    w = _parzen(max_lag)
    B = np.zeros((nparam, nparam))
    info: dict = {"channels": {}, "max_lag": int(max_lag)}
    fs = 1.0 / P.h
    f_low = min(float(np.min(rd.f_n())) for rd in P.runs)
    for ch in ("F_ch0", "F_ch1"):
        L = int(2 ** np.ceil(np.log2(max(len(b) for b in blocks[ch]) + max_lag + 1)))
        num = np.zeros(max_lag + 1)
        den = np.zeros(max_lag + 1)
        for idx in blocks[ch]:
            n = len(idx)
            if n <= max_lag + 1:
                continue
            rb = r[idx][:, None]
            num += _lag_sums(rb, rb, max_lag, L)
            # expected lag sums of the residual under unit white noise: N_k - sum_t H_{t,t+k}
            h = _lag_sums(JG[idx], J[idx], max_lag, L) + _lag_sums(
                Qfull[idx], Qfull[idx], max_lag, L
            )
            den += np.maximum(n - np.arange(max_lag + 1), 0) - h
        if not den[0] > 0:
            return fit, {}
        gam = num / np.maximum(den, 1.0) * w
        k = np.arange(1, max_lag + 1)
        for idx in blocks[ch]:
            Lb = int(2 ** np.ceil(np.log2(len(idx) + max_lag + 1)))
            om = 2 * np.pi * np.arange(Lb // 2 + 1) / Lb
            S = gam[0] + 2 * np.cos(np.outer(om, k)) @ gam[1:]
            S = np.maximum(S, 0.0)
            F = np.fft.rfft(J[idx], n=Lb, axis=0)
            # sum over the full circle: the rfft half with the interior bins counted twice
            wt = np.full(len(om), 2.0)
            wt[0] = 1.0
            if Lb % 2 == 0:
                wt[-1] = 1.0
            B += np.real(np.conj(F).T @ (F * (S * wt)[:, None])) / Lb
        om0 = 2 * np.pi * np.array([0.0, f_low / fs])
        lev = gam[0] + 2 * np.cos(np.outer(om0, k)) @ gam[1:]
        info["channels"][ch] = {
            "spectral_level_0Hz": float(lev[0]),
            f"spectral_level_{f_low:.2f}Hz": float(lev[1]),
            "variance_per_sample": float(gam[0]),
        }
    for ch in ("x", "z", "theta"):
        idx = np.concatenate(blocks[ch]) if blocks[ch] else np.zeros(0, np.int64)
        if not len(idx):
            continue
        Jc = J[idx]
        hdiag = np.sum(JG[idx] * Jc, axis=1) + np.sum(Qfull[idx] ** 2, axis=1)
        dof = max(1.0, len(idx) - float(np.sum(hdiag)))
        ratio = max(1.0, float(r[idx] @ r[idx]) / dof)
        B += ratio * (Jc.T @ Jc)
        info["channels"][ch] = {"variance_ratio": ratio}
    if J.shape[0] > n_data:  # prior rows: unit variance
        Jp = J[n_data:]
        B += Jp.T @ Jp
    C = G @ B @ G
    keep = list(fit.jac_cols)
    units = np.ones(len(keep)) if fit.jac_units is None else np.asarray(fit.jac_units, float)
    cov = C[np.ix_(keep, keep)] * np.outer(units, units)
    Gk = G[np.ix_(keep, keep)] * np.outer(units, units)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.diag(cov) / np.diag(Gk)
    info["parameters"] = {
        name: {"variance_ratio": float(ratio[j]) if np.isfinite(ratio[j]) else None}
        for j, name in enumerate(fit.names)
    }
    return dataclasses.replace(fit, cov=cov), info
