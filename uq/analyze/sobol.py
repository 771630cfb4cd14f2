"""Sobol first-order and total indices (SALib). Samples from :mod:`uq.sample.sobol`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from SALib.analyze import sobol as _salib_sobol

__all__ = ["SobolResult", "analyze", "convergence"]


@dataclass(frozen=True)
class SobolResult:
    """Indices per output: ``indices[output]`` has S1, S1_conf, ST, ST_conf (D,).

    Outputs with no variance are listed in ``constant`` and have no indices.
    """

    names: list[str]
    base_samples: int
    confidence: float
    indices: dict[str, dict[str, np.ndarray]]
    constant: list[str]

    def to_pandas(self):
        import pandas as pd

        rows = []
        for out, d in self.indices.items():
            for j, n in enumerate(self.names):
                rows.append(
                    {
                        "output": out,
                        "input": n,
                        "S1": d["S1"][j],
                        "S1_conf": d["S1_conf"][j],
                        "ST": d["ST"][j],
                        "ST_conf": d["ST_conf"][j],
                    }
                )
        return pd.DataFrame(rows)

    def to_dict(self) -> dict:
        return {
            "names": self.names,
            "base_samples": self.base_samples,
            "confidence": self.confidence,
            "constant": self.constant,
            "indices": {
                o: {k: np.asarray(v).tolist() for k, v in d.items()}
                for o, d in self.indices.items()
            },
        }


def analyze(
    problem: dict,
    Y: dict[str, np.ndarray],
    base_samples: int,
    *,
    bootstrap: int = 200,
    confidence: float = 0.95,
    seed: int = 0,
) -> SobolResult:
    """First-order and total indices of every output in ``Y`` with bootstrap intervals."""
    from joblib import Parallel, delayed

    const, todo = [], []
    for out, y in Y.items():
        y = np.asarray(y, float)
        if not np.all(np.isfinite(y)) or np.ptp(y) <= 1e-12 * max(1.0, np.abs(y).max()):
            const.append(out)
        else:
            todo.append((out, y))

    def one(y):
        r = _salib_sobol.analyze(
            problem,
            y,
            calc_second_order=False,
            num_resamples=bootstrap,
            conf_level=confidence,
            seed=seed,
        )
        return {k: np.asarray(r[k]) for k in ("S1", "S1_conf", "ST", "ST_conf")}

    res = Parallel(n_jobs=2, prefer="threads")(delayed(one)(y) for _, y in todo)
    idx = {out: r for (out, _), r in zip(todo, res, strict=True)}
    return SobolResult(list(problem["names"]), base_samples, confidence, idx, const)


def convergence(a: SobolResult, b: SobolResult, tol: float) -> dict:
    """Largest change of S1 / ST between base sizes N (``a``) and 2N (``b``)."""
    worst, where = 0.0, None
    per = {}
    for out in a.indices:
        if out not in b.indices:
            continue
        d = max(float(np.max(np.abs(a.indices[out][k] - b.indices[out][k]))) for k in ("S1", "ST"))
        per[out] = d
        if d > worst:
            worst, where = d, out
    return {
        "N": a.base_samples,
        "2N": b.base_samples,
        "max_change": worst,
        "output": where,
        "per_output": per,
        "tolerance": tol,
        "converged": worst <= tol,
    }
