"""The search's third stage: the optimality check, a scrambled-Sobol sample of designs.

At least ``n`` designs of the unit cube through the vectorised model, in
chunks; the best feasible one, with the quantiles and a histogram of the
feasible objectives, is what the search compares its answer with.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.stats import qmc

__all__ = ["optimality_check"]


def optimality_check(problem, space, n, seed, chunk=1 << 16):
    """Best feasible design among >= n scrambled-Sobol designs."""
    if n <= 0:
        return {"samples": 0}
    chunk = max(1, chunk // problem.settings.rows_per_design)
    m = max(0, math.ceil(math.log2(n)))
    sob = qmc.Sobol(d=max(space.dim, 1), scramble=True, seed=seed)
    best_f, best_x, n_feas, total = np.inf, None, 0, 0
    objs = []
    t0 = time.perf_counter()
    remaining = 1 << m
    while remaining > 0:
        k = min(chunk, remaining)
        u = sob.random(k)
        ev = problem.evaluate(space.to_design(u[:, : space.dim]))
        feas = ev.feasible
        n_feas += int(feas.sum())
        total += k
        if feas.any():
            f = np.where(feas, ev.objective, np.inf)
            i = int(np.argmin(f))
            if f[i] < best_f:
                best_f, best_x = float(f[i]), ev.x[i].copy()
            objs.append(ev.objective[feas].astype(np.float32))
        remaining -= k
    dt = time.perf_counter() - t0
    allf = np.concatenate(objs) if objs else np.array([])
    q = np.quantile(allf, [0.0, 0.01, 0.1, 0.5, 0.9]).tolist() if allf.size else []
    hist = np.histogram(allf, bins=40) if allf.size else ([], [])
    return {
        "samples": total,
        "feasible": n_feas,
        "best_objective": best_f,
        "best_x": None if best_x is None else best_x.tolist(),
        "quantiles": dict(zip(["min", "p01", "p10", "p50", "p90"], q, strict=False)),
        "histogram": {
            "counts": np.asarray(hist[0]).tolist(),
            "edges": np.asarray(hist[1]).tolist(),
        },
        "seconds": dt,
        "designs_per_second": total / dt if dt > 0 else None,
    }
