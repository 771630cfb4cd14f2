"""Sobol first-order and total indices (SALib). Samples from :mod:`uq.sample.saltelli`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from SALib.analyze import sobol as _salib_sobol

from model import warm as kernel_wait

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
    """First-order and total indices of every output in ``Y`` with bootstrap intervals.

    The estimators are SALib's (Saltelli 2010 first order, Jansen total order, on the
    output normalised by its standard deviation; point estimates computed by SALib's
    own functions). The bootstrap draws one resample matrix
    ``default_rng(seed).integers(N, size=(N, bootstrap))`` -- the one SALib draws for
    a non-zero seed -- shared by every output, and evaluates all inputs of one
    resample in a single compiled pass instead of re-gathering the resampled
    arrays per input and per index.
    """
    from SALib.analyze.sobol import first_order, total_order
    from scipy.stats import norm

    if "groups" in problem and problem["groups"] is not None:  # pragma: no cover
        return _analyze_salib(problem, Y, base_samples, bootstrap, confidence, seed)
    D = len(problem["names"])
    const, todo = [], []
    for out, y in Y.items():
        y = np.asarray(y, float)
        if not np.all(np.isfinite(y)) or np.ptp(y) <= 1e-12 * max(1.0, np.abs(y).max()):
            const.append(out)
        else:
            todo.append((out, y))
    idx = {}
    if todo:
        n_rows = todo[0][1].size // (D + 2)
        r = np.random.default_rng(seed).integers(n_rows, size=(n_rows, bootstrap))
        rT = np.ascontiguousarray(r.T)
        Z = norm.ppf(0.5 + confidence / 2)
    for out, y in todo:
        if y.size % (D + 2):
            raise RuntimeError("Incorrect number of samples in model output file.")
        y = (y - y.mean()) / y.std()
        step = D + 2
        A = y[0::step]
        B = y[step - 1 :: step]
        AB = np.empty((A.size, D))
        for j in range(D):
            AB[:, j] = y[j + 1 :: step]
        S1 = np.array([first_order(A, AB[:, j], B) for j in range(D)])
        ST = np.array([total_order(A, AB[:, j], B) for j in range(D)])
        kernel_wait.wait("bootstrap")  # compiled by uq.warmup's helper on a cold start
        s1b, stb, ptp = _bootstrap(A, B, AB, rT)
        if ptp != 0.0:
            S1c = Z * s1b.std(axis=0, ddof=1)
            STc = Z * stb.std(axis=0, ddof=1)
        else:  # pragma: no cover - constant outputs are filtered above
            S1c = np.zeros(D)
            STc = np.zeros(D)
        idx[out] = {"S1": S1, "S1_conf": S1c, "ST": ST, "ST_conf": STc}
    return SobolResult(list(problem["names"]), base_samples, confidence, idx, const)


@njit(parallel=True, cache=True)
def _bootstrap(A, B, AB, rT):
    """S1 and ST of every resample (rows of ``rT``) and input, SALib's estimators.

    Returns (S1 (R, D), ST (R, D), peak-to-peak of the resampled A and B).
    """
    R, N = rT.shape
    D = AB.shape[1]
    s1 = np.zeros((R, D))
    st = np.zeros((R, D))
    lo = np.empty(R)
    hi = np.empty(R)
    eps = np.finfo(np.float64).eps
    for b in prange(R):
        m = 0.0
        mn = np.inf
        mx = -np.inf
        for i in range(N):
            q = rT[b, i]
            m += A[q] + B[q]
            mn = min(mn, A[q], B[q])
            mx = max(mx, A[q], B[q])
        m /= 2 * N
        v = 0.0
        acc1 = np.zeros(D)
        acc2 = np.zeros(D)
        for i in range(N):
            q = rT[b, i]
            a = A[q]
            bb = B[q]
            v += (a - m) ** 2 + (bb - m) ** 2
            for j in range(D):
                ab = AB[q, j]
                acc1[j] += bb * (ab - a)
                acc2[j] += (a - ab) ** 2
        v /= 2 * N
        lo[b] = mn
        hi[b] = mx
        if v > eps:
            for j in range(D):
                s1[b, j] = acc1[j] / N / v
                st[b, j] = 0.5 * (acc2[j] / N) / v
    return s1, st, hi.max() - lo.min()


def _analyze_salib(problem, Y, base_samples, bootstrap, confidence, seed):  # pragma: no cover
    """The same through SALib per output (problems with groups)."""
    const, idx = [], {}
    for out, y in Y.items():
        y = np.asarray(y, float)
        if not np.all(np.isfinite(y)) or np.ptp(y) <= 1e-12 * max(1.0, np.abs(y).max()):
            const.append(out)
            continue
        r = _salib_sobol.analyze(
            problem,
            y,
            calc_second_order=False,
            num_resamples=bootstrap,
            conf_level=confidence,
            seed=seed,
        )
        idx[out] = {k: np.asarray(r[k]) for k in ("S1", "S1_conf", "ST", "ST_conf")}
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
