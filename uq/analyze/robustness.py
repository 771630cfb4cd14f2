"""Monte-Carlo robustness statistics. Samples from :mod:`uq.sample.montecarlo`.

Outputs named ``g_*`` are constraint values (violated when > 0), outputs named
``violated_*`` indicators (1.0 violated, 0.0 met), and a boolean ``feasible``
output marks samples that satisfy every constraint given; every other output
gets its distribution statistics. A constraint's probability is counted over the
samples where it was computed (``NaN`` marks a sample where it was not), and its
record says over how many (``samples``): a value never computed is never counted
as met.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

__all__ = ["RobustnessResult", "analyze", "wilson_interval", "QUANTILES"]

QUANTILES = (0.5, 0.95, 0.99)


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n (two-sided, scipy)."""
    if n == 0:
        return (0.0, 1.0)
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def _is_constraint(name: str) -> bool:
    return name.startswith("g_") or name.startswith("violated_")


def _stats(y: np.ndarray) -> dict:
    q = np.quantile(y, QUANTILES)
    return {
        "mean": float(np.mean(y)),
        "std": float(np.std(y, ddof=1)),
        **{f"p{round(100 * p)}": float(v) for p, v in zip(QUANTILES, q, strict=True)},
    }


@dataclass(frozen=True)
class RobustnessResult:
    """Statistics of several designs on common samples (plain numbers only).

    Attributes
    ----------
    designs : dict
        ``designs[d]`` has ``samples`` (count), ``outputs`` (per output: mean,
        std, p50, p95, p99) and ``violation`` (per constraint and ``any``: the
        probability and its Wilson interval).
    paired : dict
        ``paired["d - ref"][output]``: the paired difference with the first
        design (mean with a t interval, p05, p95, fraction better).
    confidence : float
    samples : dict
        A thinned copy of some outputs per design (for histograms and CDFs).
    extra : dict
        Run metadata (inputs, timing, backend) merged into :meth:`to_dict`.
    """

    designs: dict
    paired: dict
    confidence: float
    samples: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    def with_extra(self, **kw) -> RobustnessResult:
        return RobustnessResult(
            self.designs, self.paired, self.confidence, self.samples, self.extra | kw
        )

    def to_dict(self) -> dict:
        """The JSON form (``robustness.json``)."""
        return {
            "designs": self.designs,
            "paired": self.paired,
            "confidence": self.confidence,
            **self.extra,
            "samples": self.samples,
        }

    def to_pandas(self):
        """Tidy table: one row per design and statistic (``robustness.csv``)."""
        import pandas as pd

        rows = []
        for d, res in self.designs.items():
            for out, st in res["outputs"].items():
                rows.append({"design": d, "output": out, **st, "samples": res["samples"]})
            for g, v in res["violation"].items():
                rows.append(
                    {
                        "design": d,
                        "output": f"P(violation {g})",
                        "mean": v["probability"],
                        "ci_low": v["interval"][0],
                        "ci_high": v["interval"][1],
                        "samples": v.get("samples", res["samples"]),
                    }
                )
        return pd.DataFrame(rows)


def analyze(
    Y: dict[str, dict[str, np.ndarray]],
    confidence: float = 0.95,
    paired: Sequence[str] | None = None,
    keep: Sequence[str] = ("F_z_hat", "T_y_hat", "objective"),
    keep_samples: int = 5000,
) -> RobustnessResult:
    """Statistics of each design's outputs, on common samples, and paired differences.

    ``Y[design][output]`` holds the outputs of one design on the shared samples.
    Returns, per design: the statistics of every output (mean, std, P50,
    P95, P99), the probability of violating each ``g_*`` constraint and of
    any violation (from ``feasible``), each with a Wilson interval; and for
    every design after the first, the paired difference with the first on
    the outputs ``paired`` (default: all but the constraints).
    """
    designs = list(Y)
    out_d = {}
    for d in designs:
        y = Y[d]
        names = [k for k in y if k != "feasible" and not _is_constraint(k)]
        n = len(next(iter(y.values())))
        res = {"samples": n, "outputs": {k: _stats(np.asarray(y[k], float)) for k in names}}
        viol = {}
        for g in (k for k in y if _is_constraint(k)):
            v = np.asarray(y[g], float)
            ok = np.isfinite(v)
            m, k = int(ok.sum()), int(np.sum(v[ok] > (0.0 if g.startswith("g_") else 0.5)))
            if m == 0:
                raise ValueError(
                    f"constraint output {g!r} of design {d!r} was computed on no sample"
                )
            viol[g.split("_", 1)[1]] = {
                "probability": k / m,
                "interval": wilson_interval(k, m, confidence),
                "samples": m,
            }
        if "feasible" in y:
            k = int(np.sum(~np.asarray(y["feasible"], bool)))
            viol["any"] = {
                "probability": k / n,
                "interval": wilson_interval(k, n, confidence),
                "samples": n,
            }
        res["violation"] = viol
        out_d[d] = res
    ref = designs[0]
    pair_names = paired or [k for k in Y[ref] if k != "feasible" and not _is_constraint(k)]
    pairs = {}
    for d in designs[1:]:
        pd_ = {}
        for k in pair_names:
            diff = np.asarray(Y[d][k], float) - np.asarray(Y[ref][k], float)
            if np.ptp(diff) == 0.0:  # identical outputs: a zero-width interval
                ci = (float(diff[0]), float(diff[0]))
            else:
                c = stats.ttest_1samp(diff, 0.0).confidence_interval(confidence)
                ci = (float(c.low), float(c.high))
            pd_[k] = {
                "mean": float(diff.mean()),
                "interval": ci,
                "p05": float(np.quantile(diff, 0.05)),
                "p95": float(np.quantile(diff, 0.95)),
                "fraction_better": float(np.mean(diff < 0)),
            }
        pairs[f"{d} - {ref}"] = pd_
    thin = {
        d: {
            k: np.asarray(Y[d][k][:keep_samples], float).round(8).tolist()
            for k in keep
            if k in Y[d]
        }
        for d in designs
    }
    return RobustnessResult(out_d, pairs, confidence, thin)
