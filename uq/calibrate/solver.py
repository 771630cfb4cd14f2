"""Bounded Levenberg-Marquardt on the normal equations (small parameter count).

The residuals are long (tens of thousands of samples) and the parameters
few (tens): the Gauss-Newton matrix ``J^T J`` is formed once per iteration
(``n m^2``) instead of a factorisation of ``J`` (``n m^2`` with a larger
constant, every trust-region step), with Marquardt's diagonal scaling; steps
are projected on the bounds. The iteration stops when an accepted step lowers
``S`` by at most ``thr = max(ftol * S, atol)`` or moves every parameter by less
than ``xtol`` (relative, ``|x| + 1e-3``); whether that stop is convergence is
recorded separately (``LMResult.converged``, ``reason``):

* ``"chi2"``: the decrease was at most ``thr`` *and* the Gauss-Newton decrement at the
  step's start, ``g_F^T H_FF^{-1} g_F`` (``g = J^T f``, ``H = J^T J``, on the parameters
  not held by a bound), is at most ``thr``. The decrement is the decrease the
  linearised model predicts from there to its minimum, so at this stop ``S`` exceeds
  the local minimum by about ``thr`` at most.
* ``"step"``: the step was taken on the iteration's first damping and moved every
  parameter by less than ``xtol``.

Not converged (``converged=False``): ``"stalled"`` (the stop rule fired on a decrease or
a step that the damping had shortened while the model still expected more than ``thr``:
a poor Jacobian), ``"max_iter"`` (iterations spent) and ``"no_decrease"`` (no damping of
the step lowered ``S``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["LMResult", "levenberg_marquardt", "forward_jacobian", "STOP_REASONS"]

#: Why :func:`levenberg_marquardt` stopped; the first two are convergence.
STOP_REASONS = ("chi2", "step", "stalled", "max_iter", "no_decrease")


@dataclass
class LMResult:
    """The result of :func:`levenberg_marquardt`.

    Attributes
    ----------
    x, fun, jac : ndarray
        Solution, residual there, and the last Jacobian evaluated (at the start of the
        last iteration).
    nfev, njev : int
        Residual evaluations of the steps (not those of a forward-difference Jacobian)
        and Jacobian evaluations.
    converged : bool
        A stopping criterion (``reason`` ``"chi2"`` or ``"step"``) was met.
    reason : str
        One of :data:`STOP_REASONS`.
    decrement : float
        The Gauss-Newton decrement at the start of the last iteration (the chi^2 the
        linearised model expected to gain there).
    """

    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    nfev: int
    njev: int
    converged: bool
    reason: str = "chi2"
    decrement: float = float("nan")


def forward_jacobian(
    fun: Callable[[np.ndarray], np.ndarray],
    x: np.ndarray,
    f0: np.ndarray,
    hi: np.ndarray,
    rel: float = 1e-6,
) -> np.ndarray:
    """Forward-difference Jacobian (steps away from the upper bound).

    Parameters
    ----------
    fun : callable
        Residual vector of ``x``.
    x, f0 : ndarray
        The point and ``fun(x)``.
    hi : ndarray
        Upper bounds (a step that would cross one is taken backwards).
    rel : float
        Step relative to ``max(1, |x_j|)``.

    Returns
    -------
    ndarray
        ``(len(f0), len(x))``.
    """
    J = np.empty((len(f0), len(x)))
    for j in range(len(x)):
        h = rel * max(1.0, abs(x[j]))
        if x[j] + h > hi[j]:
            h = -h
        x1 = x.copy()
        x1[j] += h
        J[:, j] = (fun(x1) - f0) / h
    return J


def _free(g: np.ndarray, x, lo, hi) -> np.ndarray:
    """The parameters a bound does not hold (held: at a bound with the descent direction
    ``-g`` pointing out of the box)."""
    return ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))


def _decrement(H: np.ndarray, g: np.ndarray, F: np.ndarray) -> float:
    """``g_F^T H_FF^{-1} g_F`` over the free parameters ``F``."""
    if not F.any():
        return 0.0
    gF = g[F]
    sol = np.linalg.lstsq(H[np.ix_(F, F)], gF, rcond=1e-12)[0]
    return max(float(gF @ sol), 0.0)


def levenberg_marquardt(
    fun: Callable[[np.ndarray], np.ndarray],
    x0,
    lo,
    hi,
    jac: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    ftol: float = 1e-9,
    xtol: float = 1e-8,
    max_iter: int = 50,
    atol: float = 0.01,
    gram: Callable[[np.ndarray], np.ndarray] | None = None,
) -> LMResult:
    """Minimise ``||fun(x)||^2`` over ``lo <= x <= hi``.

    Parameters
    ----------
    fun : callable
        Residual vector of ``x``.
    x0, lo, hi : array_like
        Start and bounds.
    jac : callable, optional
        ``jac(x, f)``; forward differences when omitted.
    ftol, atol : float
        The chi^2 test's threshold ``max(ftol * S, atol)`` (the likelihood's chi^2 is
        needed to ~0.01): see the module's stopping rule.
    xtol : float
        The step test's relative step.
    max_iter : int
        Iterations (Jacobian evaluations) at most.
    gram : callable, optional
        ``gram(J)`` returning ``J^T J`` (e.g. from the Jacobian's block structure);
        ``J.T @ J`` when omitted.

    Returns
    -------
    LMResult
        ``converged`` is True only when the chi^2 or the step test stopped it.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    x = np.clip(np.asarray(x0, float), lo, hi)
    f = fun(x)
    nfev, njev = 1, 0
    S = float(f @ f)
    lam = 1e-4
    reason = "max_iter"
    dec = float("nan")
    J = None
    for _ in range(max_iter):
        J = jac(x, f) if jac is not None else forward_jacobian(fun, x, f, hi)
        njev += 1
        H = J.T @ J if gram is None else gram(J)
        g = J.T @ f
        dec = _decrement(H, g, _free(g, x, lo, hi))
        d = np.maximum(np.diag(H), 1e-300)
        improved = False
        for tries in range(12):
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
                undamped = tries == 0  # taken on the iteration's first damping
                break
            lam *= 8.0
        if not improved:
            reason = "no_decrease"  # no damping of the step lowered S
            break
        step = np.abs(xn - x) / (np.abs(x) + 1e-3)
        dS = S - Sn
        x, f, S = xn, fn, Sn
        lam = max(lam / 10.0, 1e-9)
        thr = max(ftol * S, atol)
        small_step = np.max(step, initial=0.0) < xtol
        if dS <= thr or small_step:
            if dS <= thr and dec <= thr:
                reason = "chi2"
            elif small_step and undamped:
                reason = "step"
            else:
                reason = "stalled"
            break
    if J is None or njev == 0:  # pragma: no cover
        J = forward_jacobian(fun, x, f, hi)
    return LMResult(x, f, J, nfev, njev, reason in ("chi2", "step"), reason, dec)
