"""Noise model of the measured channels, estimated from the pre-latch record.

Load cells: an AR(p) model per channel (Yule-Walker on the autocovariance
pooled over runs, order by AIC, p <= 8) fitted to the first half of each
run's pre-latch record (the second half may hold the first contact). The
whitening filter ``A(z) = 1 + a_1 z^-1 + ... + a_p z^-p`` turns the noise into
its innovations, of standard deviation ``sigma``; applied identically to the
data and to the model's predictions (:func:`scipy.signal.lfilter`), it makes
the Gaussian likelihood (and so BIC and the intervals) hold on coloured noise.
The first ``p`` whitened samples of each record are dropped (conditional
likelihood).

Camera: the pose channels are sparse (camera rate) and close to white; each
gets its own sigma from the pre-latch frames relative to a straight-line
drift per run (pooled, with the degrees of freedom of the line removed).
NaN frames are skipped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal

__all__ = ["ARNoise", "fit_ar", "camera_sigma"]


@dataclass(frozen=True)
class ARNoise:
    """AR(p) noise of one channel.

    Attributes
    ----------
    a : ndarray
        Whitening polynomial ``[1, a_1, ..., a_p]``.
    sigma : float
        Standard deviation of the innovations.
    std : float
        Standard deviation of the raw noise.
    """

    a: np.ndarray
    sigma: float
    std: float

    @property
    def order(self) -> int:
        return len(self.a) - 1

    def whiten(self, x: np.ndarray, axis: int = 0) -> np.ndarray:
        """Innovations of ``x`` divided by sigma, first ``p`` samples dropped.

        The FIR filter ``A(z)`` (what :func:`scipy.signal.lfilter` computes with
        denominator 1), written as ``p + 1`` shifted slices along ``axis``.
        """
        x = np.moveaxis(np.asarray(x, float), axis, 0)
        p, T = self.order, x.shape[0]
        e = self.a[0] * x[p:T]
        for j in range(1, p + 1):
            e = e + self.a[j] * x[p - j : T - j]
        return np.moveaxis(e / self.sigma, 0, axis)

    def psd(self, f: np.ndarray, fs: float) -> np.ndarray:
        """One-sided noise power spectral density implied by the model [unit^2/Hz]."""
        _, h = signal.freqz([1.0], self.a, worN=np.asarray(f, float), fs=fs)
        return 2.0 * self.sigma**2 / fs * np.abs(h) ** 2

    def to_dict(self) -> dict:
        return {
            "order": self.order,
            "ar_coefficients": [float(v) for v in self.a[1:]],
            "innovation_sigma": float(self.sigma),
            "std": float(self.std),
        }


def _autocov(segments: list[np.ndarray], maxlag: int) -> tuple[np.ndarray, int]:
    acc = np.zeros(maxlag + 1)
    n = 0
    for s in segments:
        s = np.asarray(s, float) - np.mean(s)
        m = len(s)
        for k in range(min(maxlag, m - 1) + 1):
            acc[k] += float(s[: m - k] @ s[k:])
        n += m
    return acc / max(n, 1), n


def fit_ar(segments: list[np.ndarray], max_order: int = 8) -> ARNoise:
    """AR model of the noise in ``segments`` (each demeaned), order by AIC.

    Parameters
    ----------
    segments : list of ndarray
        Noise-only records (one per run).
    max_order : int
        Largest order tried.

    Returns
    -------
    ARNoise
    """
    r, n = _autocov(segments, max_order)
    if r[0] <= 0:
        return ARNoise(np.array([1.0]), 1e-12, 1e-12)
    best = None
    for p in range(0, max_order + 1):
        if p == 0:
            a, s2 = np.array([1.0]), r[0]
        else:
            phi = linalg.solve_toeplitz(r[:p], r[1 : p + 1])
            s2 = r[0] - phi @ r[1 : p + 1]
            if not s2 > 0:
                break
            a = np.r_[1.0, -phi]
        aic = n * np.log(s2) + 2 * p
        if best is None or aic < best[0]:
            best = (aic, a, s2)
    _, a, s2 = best
    return ARNoise(np.asarray(a, float), float(np.sqrt(s2)), float(np.sqrt(r[0])))


def camera_sigma(frames: list[tuple[np.ndarray, np.ndarray]], floor: float) -> float:
    """Pose noise of one channel from pre-latch frames (t, value) of each run.

    A straight line is removed per run; the residual variance is pooled with
    the line's two degrees of freedom removed. Returns ``floor`` when there
    are too few frames.
    """
    ss, dof = 0.0, 0
    for t, y in frames:
        ok = np.isfinite(y)
        t, y = t[ok], y[ok]
        if len(y) < 4:
            continue
        c = np.polyfit(t, y, 1)
        res = y - np.polyval(c, t)
        ss += float(res @ res)
        dof += len(y) - 2
    if dof < 3:
        return floor
    return max(float(np.sqrt(ss / dof)), floor)
