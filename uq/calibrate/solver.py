"""Bounded Levenberg-Marquardt on the normal equations (small parameter count).

The residuals are long (tens of thousands of samples) and the parameters
few (tens): the Gauss-Newton matrix ``J^T J`` is formed once per iteration
(``n m^2``) instead of a factorisation of ``J`` (``n m^2`` with a larger
constant, every trust-region step), with Marquardt's diagonal scaling; steps
are projected on the bounds. Converged when the relative decrease of the sum
of squares falls below ``ftol`` (and the step below ``xtol``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LMResult", "levenberg_marquardt", "forward_jacobian"]


@dataclass
class LMResult:
    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    nfev: int
    njev: int
    converged: bool


def forward_jacobian(fun, x, f0, hi, rel=1e-6):
    """Forward-difference Jacobian (steps away from the upper bound)."""
    J = np.empty((len(f0), len(x)))
    for j in range(len(x)):
        h = rel * max(1.0, abs(x[j]))
        if x[j] + h > hi[j]:
            h = -h
        x1 = x.copy()
        x1[j] += h
        J[:, j] = (fun(x1) - f0) / h
    return J


def levenberg_marquardt(
    fun, x0, lo, hi, jac=None, ftol=1e-9, xtol=1e-8, max_iter=50, atol=0.01, gram=None
):
    """Minimise ``||fun(x)||^2`` over ``lo <= x <= hi``.

    Parameters
    ----------
    fun : callable
        Residual vector of ``x``.
    x0, lo, hi : ndarray
    jac : callable, optional
        ``jac(x, f)``; forward differences when omitted.
    ftol, atol : float
        Converged when an accepted step lowers the sum of squares by less than
        ``max(ftol * S, atol)`` (the likelihood's chi^2 is needed to ~0.01).
    gram : callable, optional
        ``gram(J)`` returning ``J^T J`` (e.g. from the Jacobian's block structure);
        ``J.T @ J`` when omitted.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    x = np.clip(np.asarray(x0, float), lo, hi)
    f = fun(x)
    nfev, njev = 1, 0
    S = float(f @ f)
    lam = 1e-4
    converged = False
    J = None
    for _ in range(max_iter):
        J = jac(x, f) if jac is not None else forward_jacobian(fun, x, f, hi)
        njev += 1
        H = J.T @ J if gram is None else gram(J)
        g = J.T @ f
        d = np.maximum(np.diag(H), 1e-300)
        improved = False
        for _try in range(12):
            A = H + lam * np.diag(d)
            try:
                dx = -np.linalg.solve(A, g)
            except np.linalg.LinAlgError:
                dx = -np.linalg.lstsq(A, g, rcond=1e-12)[0]
            xn = np.clip(x + dx, lo, hi)
            fn = fun(xn)
            nfev += 1
            Sn = float(fn @ fn)
            if np.isfinite(Sn) and Sn <= S:
                improved = True
                break
            lam *= 8.0
        if not improved:
            converged = True  # no decrease possible along the scaled steps
            break
        step = np.abs(xn - x) / (np.abs(x) + 1e-3)
        dS = S - Sn
        x, f, S = xn, fn, Sn
        lam = max(lam / 10.0, 1e-9)
        if dS <= max(ftol * S, atol) or np.max(step, initial=0.0) < xtol:
            converged = True
            break
    if J is None or njev == 0:  # pragma: no cover
        J = forward_jacobian(fun, x, f, hi)
    return LMResult(x, f, J, nfev, njev, converged)
