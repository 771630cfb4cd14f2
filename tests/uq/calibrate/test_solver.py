"""The calibration's Levenberg-Marquardt (uq/calibrate/solver.py) against scipy's
trust-region reflective least squares, and its convergence flag.

Tolerances come from the two stopping rules. The LM's chi2 test stops within
``thr = max(ftol * S, atol)`` of the local minimum in ``S = ||f||^2`` (the last decrease and
the Gauss-Newton decrement both below ``thr``); scipy's ``ftol`` test stops when the cost
(``S / 2``) fell by less than ``ftol`` relative. Near a minimum ``S - S* = d^T H d``
(``H = J^T J``, ``d`` the distance to it), so a chi2 gap ``dS`` bounds each parameter to
``sqrt(dS * (H^-1)_ii)`` (Cauchy-Schwarz). The LM's step test (zero-residual problems,
where the relative decrease never becomes small) stops on a step below ``xtol``
relative; with Gauss-Newton's quadratic convergence there, the distance left is of the
order of that last step.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from uq.calibrate.solver import STOP_REASONS, levenberg_marquardt

FTOL = 1e-12  # both solvers' relative chi2 (cost) test
EPS = 1e-12  # rounding of S at these sizes, relative


def _gap_bound(J, S):
    """Per-parameter distance allowed by a chi2 gap ``S``: ``sqrt(S * (H^-1)_ii)``."""
    return np.sqrt(S * np.diag(np.linalg.inv(J.T @ J)))


def test_linear_least_squares():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(60, 3)) * [1.0, 10.0, 0.1]
    x_true = np.array([1.0, -2.0, 30.0])
    b = A @ x_true + rng.normal(scale=0.1, size=60)
    inf = np.full(3, np.inf)
    res = levenberg_marquardt(
        lambda x: A @ x - b, np.zeros(3), -inf, inf, jac=lambda x, f: A, ftol=FTOL, atol=0.0
    )
    assert res.converged and res.reason == "chi2"
    x_star = np.linalg.lstsq(A, b, rcond=None)[0]
    S_star = float(np.sum((A @ x_star - b) ** 2))
    S = float(res.fun @ res.fun)
    thr = FTOL * S
    assert S_star - EPS * S_star <= S <= S_star + thr + EPS * S_star
    assert np.all(np.abs(res.x - x_star) <= _gap_bound(A, thr + EPS * S_star))
    sp = least_squares(lambda x: A @ x - b, np.zeros(3), method="trf", ftol=FTOL, xtol=1e-15)
    S_sp = 2 * sp.cost
    assert abs(S - S_sp) <= thr + FTOL * S_sp + 2 * EPS * S_star
    assert np.all(np.abs(res.x - sp.x) <= _gap_bound(A, thr + FTOL * S_sp + 2 * EPS * S_star))


def _rosen(x):
    return np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]])


def _rosen_jac(x, f=None):
    return np.array([[-20.0 * x[0], 10.0], [-1.0, 0.0]])


def test_rosenbrock_as_residuals():
    x0 = np.array([-1.2, 1.0])
    inf = np.full(2, np.inf)
    xtol = 1e-10
    res = levenberg_marquardt(
        _rosen, x0, -inf, inf, jac=_rosen_jac, ftol=FTOL, xtol=xtol, atol=0.0, max_iter=200
    )
    assert res.converged and res.reason in ("chi2", "step"), res.reason
    # the step test: the last step was below xtol (|x| + 1e-3) and the error is of its order
    tol_x = 10 * xtol * (1 + 1e-3)
    assert np.all(np.abs(res.x - 1.0) <= tol_x)
    sp = least_squares(_rosen, x0, jac=_rosen_jac, method="trf", xtol=1e-14, ftol=1e-15)
    assert np.all(np.abs(sp.x - 1.0) <= 1e-10)  # scipy's own stop, at its xtol
    assert np.all(np.abs(res.x - sp.x) <= tol_x + 1e-10)
    # cost: S = |J d|^2 at the distance left
    J = _rosen_jac(np.ones(2))
    assert float(res.fun @ res.fun) <= float(np.sum((J @ np.full(2, tol_x)) ** 2)) + 1e-30


@pytest.fixture
def decay():
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 4.0, 80)
    y = 2.5 * np.exp(-1.3 * t) + rng.normal(scale=0.02, size=t.size)

    def fun(x):
        return x[0] * np.exp(-x[1] * t) - y

    def jac(x, f=None):
        e = np.exp(-x[1] * t)
        return np.column_stack([e, -x[0] * t * e])

    return fun, jac


def test_a_bound_that_holds_a_parameter_slows_the_clipped_step_and_it_says_so(decay):
    """With the amplitude held by its bound, the step (solved for every parameter, then
    clipped to the box) gains only a fraction of the free parameter's way each iteration:
    after 200 iterations the chi2 is still 2.5e-4 relative above scipy's trf and the
    decrement still above the threshold, and the solver reports max_iter, not convergence.
    (A step of the free parameters alone would converge, but changes every calibration
    fit whose parameter sits at a bound: the calibration's rework, issue 22.)"""
    fun, jac = decay
    lo, hi = np.array([0.0, 0.1]), np.array([2.3, 5.0])
    x0 = np.array([1.0, 0.5])
    res = levenberg_marquardt(fun, x0, lo, hi, jac=jac, ftol=FTOL, atol=0.0, max_iter=200)
    assert not res.converged and res.reason == "max_iter"
    S = float(res.fun @ res.fun)
    assert res.decrement > FTOL * S
    sp = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", ftol=FTOL, xtol=1e-15)
    assert res.x[0] == 2.3 and abs(res.x[1] - sp.x[1]) < 0.01 * sp.x[1]
    assert 2 * sp.cost < S < 2 * sp.cost * (1 + 1e-3)


def test_exponential_decay_with_a_free_bound(decay):
    """The amplitude's bound (10) does not hold it: the solution and chi2 are trf's."""
    fun, jac = decay
    lo, hi = np.array([0.0, 0.1]), np.array([10.0, 5.0])
    x0 = np.array([1.0, 0.5])
    res = levenberg_marquardt(fun, x0, lo, hi, jac=jac, ftol=FTOL, atol=0.0, max_iter=200)
    assert res.converged, res.reason
    sp = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", ftol=FTOL, xtol=1e-15)
    S, S_sp = float(res.fun @ res.fun), 2 * sp.cost
    gap = FTOL * S + FTOL * S_sp + 2 * EPS * S
    assert abs(S - S_sp) <= gap
    assert np.all(np.abs(res.x - sp.x) <= _gap_bound(jac(res.x), gap))


def test_a_stall_at_the_iteration_limit_is_not_converged():
    inf = np.full(2, np.inf)
    for n in (1, 2):
        res = levenberg_marquardt(
            _rosen, np.array([-1.2, 1.0]), -inf, inf, jac=_rosen_jac, max_iter=n, atol=0.0
        )
        assert not res.converged and res.reason == "max_iter" and res.njev == n


def test_a_step_no_damping_makes_succeed_is_not_converged():
    x0 = np.array([0.5, 0.5])

    def fun(x):  # finite only at the start: every step fails
        return _rosen(x) if np.array_equal(x, x0) else np.full(2, np.nan)

    inf = np.full(2, np.inf)
    res = levenberg_marquardt(fun, x0, -inf, inf, jac=_rosen_jac)
    assert not res.converged and res.reason == "no_decrease"
    assert np.array_equal(res.x, x0) and res.reason in STOP_REASONS
