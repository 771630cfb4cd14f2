"""Residual diagnostics: whiteness against the noise model, spectra, lines.

Everything here works on fitted :class:`~.fitresult.Fit` objects of a
:class:`~.engine.FitProblem` and returns plain data (floats, lists), so the
report only renders.

* :func:`residual_diagnostics`: per channel the whitened residual's variance
  per sample (1 under the noise model), the Welch spectrum's peak and its
  ratio to the median background, lag-1 autocorrelation, per-run mean
  t-statistics; cross-talk between channels; frequency span of the runs.
* :func:`is_white`: the verdict used for ``unexplained``.
* :func:`noise_record_lines`: narrow lines in the pre-latch noise itself
  (e.g. mains pick-up), which the AR model would otherwise absorb.
* :func:`fit_line_nuisance`: a damped oscillation fitted to the residual,
  used as a nuisance component (free amplitude and phase per run and
  channel) when a line outside the library is present.
* :func:`spectra`: the residual Welch spectra of F_z and T_y (declared and
  calibrated) and the noise floor implied by the noise model.
"""

from __future__ import annotations

import numpy as np
from scipy import signal, stats

from .engine import FitProblem
from .fitresult import Fit

__all__ = [
    "residual_diagnostics",
    "is_white",
    "noise_record_lines",
    "fit_line_nuisance",
    "spectra",
    "nrms",
    "PEAK_RATIO",
    "CHI2_TOL",
]

#: A spectral peak of the whitened residual this many times the median background is a line.
PEAK_RATIO = 6.0
#: Whitened residual variance per sample above 1 + CHI2_TOL is structure, not noise.
CHI2_TOL = 0.12
_LOADS = ("F_ch0", "F_ch1")
_POSE = ("x", "z", "theta")


def nrms(P: FitProblem, fit: Fit) -> dict:
    """Normalised RMS of the F_z and T_y residuals, runs pooled."""
    out = {}
    for ch in ("F_z", "T_y"):
        meas = [rd.Fz if ch == "F_z" else rd.Ty(P.b) for rd in P.runs]
        r = np.concatenate([m - pr[ch] for m, pr in zip(meas, fit.pred, strict=True)])
        y = np.concatenate(meas)
        out[ch] = float(np.sqrt(np.mean(r**2)) / np.sqrt(np.mean(y**2)))
    return out


def _welch(x: np.ndarray, fs: float, nperseg: int = 512):
    return signal.welch(x, fs=fs, nperseg=min(nperseg, len(x)))


def residual_diagnostics(P: FitProblem, fit: Fit) -> dict:
    """Diagnostics of ``fit``'s residual (plain data)."""
    fs = float(P.camp.load_rate)
    out: dict = {}
    for ch in _LOADS + _POSE:
        r = [w[ch] for w in fit.wres if len(w[ch])]
        if not r:
            out[ch] = None
            continue
        allr = np.concatenate(r)
        d = {"chi2_per_sample": float(np.mean(allr**2)), "samples": int(allr.size)}
        if ch in _LOADS:
            psd = []
            for rr in r:
                f, Pw = _welch(rr, fs)
                psd.append(Pw)
            Pm = np.mean(psd, axis=0)
            k = int(np.argmax(Pm[1:]) + 1)
            d["spectral_peak_Hz"] = float(f[k])
            d["spectral_peak_ratio"] = float(Pm[k] / np.median(Pm[1:]))
            d["lag1_autocorrelation"] = float(
                np.mean([np.corrcoef(x[:-1], x[1:])[0, 1] for x in r])
            )
            d["mean_t_statistic_per_run"] = [float(np.mean(x) * np.sqrt(len(x))) for x in r]
        out[ch] = d
    for ch, d in trend_test(P, fit).items():
        if out.get(ch):
            out[ch].update(d)
    xt = []
    for rd, pr in zip(P.runs, fit.pred, strict=True):
        rF, rT = rd.Fz - pr["F_z"], rd.Ty(P.b) - pr["T_y"]
        xt.append(
            (float(np.corrcoef(rF, pr["T_y"])[0, 1]), float(np.corrcoef(rT, pr["F_z"])[0, 1]))
        )
    out["cross_talk"] = {
        "corr_rFz_Ty": float(np.mean([a for a, _ in xt])),
        "corr_rTy_Fz": float(np.mean([b for _, b in xt])),
    }
    fn = np.array([rd.f_n() for rd in P.runs])
    out["frequency_span_Hz"] = {
        dof: [float(fn[:, j].min()), float(fn[:, j].max())]
        for j, dof in enumerate(("x", "z", "theta"))
    }
    return out


def is_white(d: dict, chi2_tol: float = CHI2_TOL, peak_ratio: float = PEAK_RATIO) -> bool:
    """Load-cell residuals white at the noise level (variance, no line, no drift)."""
    return all(
        d[c]["chi2_per_sample"] < 1 + chi2_tol
        and d[c]["spectral_peak_ratio"] < peak_ratio
        and d[c].get("trend_p_value", 1.0) > TREND_P
        for c in _LOADS
    )


#: p-value below which the residual's per-run linear trends are a drift, not noise.
TREND_P = 1e-3


def _ramp_cols(P: FitProblem, rd, a):
    T = len(rd.t)
    tt = (rd.t - rd.t.mean()) / max(rd.t[-1], 1e-9)
    return a.whiten(np.column_stack([np.ones(T), tt]), axis=0)


def trend_test(P: FitProblem, fit: Fit) -> dict:
    """Per load channel: chi^2 of the per-run linear trends of the whitened residual.

    For each run, the whitened residual is regressed on the whitened
    constant and ramp of the post-latch window; the squared t-statistics of
    the ramps are summed over runs (chi^2 with one degree of freedom per run
    under the noise model).
    """
    out = {}
    for ch, a in zip(_LOADS, P.noise, strict=True):
        tot, k = 0.0, 0
        for rd, w in zip(P.runs, fit.wres, strict=True):
            B = _ramp_cols(P, rd, a)
            r = w[ch]
            G = B.T @ B
            c = np.linalg.solve(G, B.T @ r)
            tot += float(c[1] ** 2 / np.linalg.inv(G)[1, 1])
            k += 1
        out[ch] = {"trend_chi2": tot, "trend_p_value": float(stats.chi2.sf(tot, k))}
    return out


def set_drift_nuisance(P: FitProblem, extra: list | None = None) -> dict:
    """Per run and load channel, a post-latch offset and ramp as nuisance columns.

    A slow drift of the load-cell zeros (outside the library) then is not
    absorbed by a bias load: the post-latch level is no longer tied to the
    pre-latch zero.
    """
    basis = []
    a0, a1 = P.noise
    for i, rd in enumerate(P.runs):
        n = len(P.data[i])
        B0, B1 = _ramp_cols(P, rd, a0), _ramp_cols(P, rd, a1)
        Bf = np.zeros((n, 4))
        Bf[: len(B0), :2] = B0
        Bf[len(B0) : len(B0) + len(B1), 2:] = B1
        if extra is not None:
            Bf = np.hstack([Bf, extra[i]])
        basis.append(np.linalg.qr(Bf)[0])
    P.nuisance = basis
    return {"kind": "drift", "columns": "post-latch offset and ramp per run and channel"}


def signature(d: dict) -> dict:
    """The residual's signature (worst load channel)."""
    ch = max(_LOADS, key=lambda c: d[c]["spectral_peak_ratio"])
    return {
        "channel": ch,
        "spectral_peak_Hz": d[ch]["spectral_peak_Hz"],
        "spectral_peak_ratio": d[ch]["spectral_peak_ratio"],
        "chi2_per_sample": {c: d[c]["chi2_per_sample"] for c in _LOADS},
        "lag1_autocorrelation": {c: d[c]["lag1_autocorrelation"] for c in _LOADS},
        "trend_p_value": {c: d[c].get("trend_p_value") for c in _LOADS},
    }


def noise_record_lines(P: FitProblem, ratio: float = 25.0) -> list[dict]:
    """Narrow spectral lines in the pre-latch noise records (periodogram, runs averaged).

    A line is a bin ``ratio`` times the median of its neighbourhood (+-15
    bins); such a line is deterministic pick-up the AR noise model absorbs,
    reported as an unexplained signature.
    """
    fs = float(P.camp.load_rate)
    out = []
    for name, key in (("F_ch0", "F_ch0"), ("F_ch1", "F_ch1")):
        segs = []
        for r in P.camp.runs:
            pre = np.flatnonzero(r.t < r.latch_time)
            half = pre[: max(8, len(pre) // 2)]
            x = getattr(r, key)[half]
            segs.append(x - np.mean(x))
        n = min(len(s) for s in segs)
        if n < 64:
            continue
        Pm = np.mean([np.abs(np.fft.rfft(s[:n] * np.hanning(n))) ** 2 for s in segs], axis=0)
        f = np.fft.rfftfreq(n, 1 / fs)
        best = (0.0, 0.0)
        for k in range(3, len(Pm) - 1):
            lo, hi = max(1, k - 15), min(len(Pm), k + 16)
            nb = np.r_[Pm[lo : max(lo, k - 1)], Pm[k + 2 : hi]]
            if len(nb) < 6:
                continue
            rr = Pm[k] / np.median(nb)
            if rr > best[0]:
                best = (rr, f[k])
        if best[0] > ratio:
            out.append({"channel": name, "frequency_Hz": float(best[1]), "ratio": float(best[0])})
    return out


def fit_line_nuisance(P: FitProblem, fit: Fit, f0: float, span: float = 1.5) -> dict:
    """Damped oscillation near ``f0`` in the load channels, as a nuisance component.

    Frequency and damping by grid search on the whitened residual (pooled
    over runs and channels, amplitudes and phases by least squares); then
    its columns (per run and channel, whitened) are set on ``P.nuisance`` so
    that every later fit projects them out.
    """
    a0, a1 = P.noise
    best = (np.inf, f0, 0.01)
    freqs = np.linspace(max(0.2, f0 - span), f0 + span, 31)
    zetas = np.geomspace(1e-3, 0.3, 16)

    def cols(rd, f, zeta):
        w = 2 * np.pi * f
        e = np.exp(-zeta * w * rd.t)
        B = np.column_stack([e * np.cos(w * rd.t), e * np.sin(w * rd.t)])
        return a0.whiten(B, axis=0), a1.whiten(B, axis=0)

    for f in freqs:
        for zeta in zetas:
            rss = 0.0
            for rd, w in zip(P.runs, fit.wres, strict=True):
                B0, B1 = cols(rd, f, zeta)
                for B, r in ((B0, w["F_ch0"]), (B1, w["F_ch1"])):
                    c, *_ = np.linalg.lstsq(B, r, rcond=None)
                    rss += float(np.sum((r - B @ c) ** 2))
            if rss < best[0]:
                best = (rss, f, zeta)
    _, f, zeta = best
    basis = []
    for i, rd in enumerate(P.runs):
        B0, B1 = cols(rd, f, zeta)
        n = len(P.data[i])
        n0, n1 = len(B0), len(B1)
        Bf = np.zeros((n, 4))
        Bf[:n0, :2] = B0
        Bf[n0 : n0 + n1, 2:] = B1
        basis.append(np.linalg.qr(Bf)[0])
    P.nuisance = basis
    return {"frequency_Hz": float(f), "damping_ratio": float(zeta)}


def spectra(P: FitProblem, fits: dict[str, Fit], nperseg: int = 512) -> dict:
    """Residual Welch spectra of F_z and T_y per fit (mean over runs) and the noise floor."""
    fs = float(P.camp.load_rate)
    out: dict = {}
    f = None
    for ch in ("F_z", "T_y"):
        d = {}
        for label, fit in fits.items():
            Ps = []
            for rd, pr in zip(P.runs, fit.pred, strict=True):
                meas = rd.Fz if ch == "F_z" else rd.Ty(P.b)
                f, Pw = _welch(meas - pr[ch], fs, nperseg)
                Ps.append(Pw)
            d[label] = np.mean(Ps, axis=0).tolist()
        a0, a1 = P.noise
        floor = a0.psd(f, fs) + a1.psd(f, fs)
        if ch == "T_y":
            floor = floor * (0.5 * P.b) ** 2
        d["noise_floor"] = floor.tolist()
        out[ch] = d
    out["frequency_Hz"] = np.asarray(f).tolist()
    return out
