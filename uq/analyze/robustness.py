"""Monte-Carlo robustness statistics. Samples from :mod:`uq.sample.montecarlo`."""

from __future__ import annotations

import numpy as np
from scipy import stats

__all__ = ["analyze", "wilson_interval", "QUANTILES"]

QUANTILES = (0.5, 0.95, 0.99)
_CONSTRAINTS = ("g_f_min", "g_f_max", "g_lateral", "g_angular", "g_axial")


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n."""
    if n == 0:
        return (0.0, 1.0)
    z = stats.norm.ppf(0.5 + confidence / 2)
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def _stats(y: np.ndarray) -> dict:
    q = np.quantile(y, QUANTILES)
    return {
        "mean": float(np.mean(y)),
        "std": float(np.std(y, ddof=1)),
        **{f"p{round(100 * p)}": float(v) for p, v in zip(QUANTILES, q, strict=True)},
    }


def analyze(Y: dict[str, dict[str, np.ndarray]], confidence: float = 0.95) -> dict:
    """Statistics of each design's outputs, on common samples, and paired differences.

    ``Y[design][output]`` holds the outputs of one design on the shared samples.
    Returns, per design: load and frequency statistics (mean, std, P50, P95,
    P99), the probability of violating each constraint and of any violation,
    each with a Wilson interval; and for every design after the first, the
    paired difference with the first (mean with a t interval, quantiles).
    """
    designs = list(Y)
    out = {"designs": {}, "paired": {}, "confidence": confidence}
    for d in designs:
        y = Y[d]
        n = len(y["F_z_hat"])
        res = {
            "samples": n,
            "outputs": {k: _stats(y[k]) for k in ("F_z_hat", "T_y_hat", "objective", "f_1", "f_2")},
        }
        viol = {}
        for g in _CONSTRAINTS:
            k = int(np.sum(y[g] > 0))
            viol[g[2:]] = {"probability": k / n, "interval": wilson_interval(k, n, confidence)}
        k = int(np.sum(~y["feasible"]))
        viol["any"] = {"probability": k / n, "interval": wilson_interval(k, n, confidence)}
        res["violation"] = viol
        out["designs"][d] = res
    ref = designs[0]
    for d in designs[1:]:
        pd_ = {}
        for k in ("F_z_hat", "T_y_hat", "objective"):
            diff = Y[d][k] - Y[ref][k]
            n = len(diff)
            se = np.std(diff, ddof=1) / np.sqrt(n)
            t = stats.t.ppf(0.5 + confidence / 2, n - 1)
            pd_[k] = {
                "mean": float(diff.mean()),
                "interval": (float(diff.mean() - t * se), float(diff.mean() + t * se)),
                "p05": float(np.quantile(diff, 0.05)),
                "p95": float(np.quantile(diff, 0.95)),
                "fraction_better": float(np.mean(diff < 0)),
            }
        out["paired"][f"{d} - {ref}"] = pd_
    return out
