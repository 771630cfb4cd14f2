"""L1-regularised screening of the library's terms (cvxpy lasso), a second opinion.

Each candidate parameter's effect on the whitened residual is linearised
around its null value with the fitted initial conditions held; the lasso
``min 1/2 ||r - B w||^2 + lam ||w||_1`` over the whitened residual ``r`` with
unit-norm columns and ``lam = sqrt(2 log p)`` (the universal threshold for
unit noise) keeps the terms the residual points at. The forward selection
decides; the screening is reported beside it (``screened_in``: weight above
one noise unit).
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from .effects import EFFECTS, null_value, parameter_owner
from .engine import FitProblem
from .fitresult import Fit

__all__ = ["screen"]


def screen(P: FitProblem, fit: Fit) -> dict:
    """Lasso screening of the library terms at ``fit`` (plain data)."""
    nulls, steps = {}, {}
    for e in EFFECTS.values():
        for q in e.params:
            nulls[q.name] = null_value(q, P.eta)
            steps[q.name] = q.step
    base = {**fit.p, **nulls}
    bias = True
    r0 = P.nl_residual(base, fit.ics, bias, 2)
    cols, names = [], []
    for name, h in steps.items():
        r1 = P.nl_residual({**base, name: nulls[name] + h}, fit.ics, bias, 2)
        col = (r0 - r1) / h
        nrm = float(np.linalg.norm(col))
        if nrm > 0:
            cols.append(col / nrm)
            names.append(name)
    B = np.column_stack(cols)
    w = cp.Variable(len(names))
    lam = float(np.sqrt(2.0 * np.log(max(len(names), 2))))
    prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(r0 - B @ w) + lam * cp.norm1(w)))
    try:
        prob.solve(solver=cp.CLARABEL)
        wv = np.asarray(w.value, float)
    except (cp.error.SolverError, TypeError):  # pragma: no cover
        return {"method": "lasso (solver failed)", "screened_in": [], "weights": {}}
    weights = dict(zip(names, wv.tolist(), strict=True))
    owner = parameter_owner()
    score: dict[str, float] = {}
    for pn, v in weights.items():
        score[owner[pn]] = max(score.get(owner[pn], 0.0), abs(v))
    return {
        "method": "lasso on linearised library terms (cvxpy, Clarabel)",
        "lambda": lam,
        "weights": weights,
        "screened_in": sorted([e for e, v in score.items() if v > 1.0], key=lambda e: -score[e]),
        "score": score,
    }
