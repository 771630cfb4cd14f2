"""The exact Jacobian of the linear (variable projection) fits against finite differences."""

import inspect

import numpy as np
import pytest

import uq.calibrate.vpfit as vpfit
from optimise.campaign_files import load_campaign
from tests.generators import independent_bench as gen
from uq.calibrate.engine import FitProblem
from uq.calibrate.solver import levenberg_marquardt
from uq.calibrate.vpfit import linear_jacobian, solve_vp

EFFECT_SETS = [
    (),
    ("cm_offset_coupling",),
    (
        "cm_offset_coupling",
        "bias_F_z",
        "bias_T_y",
        "channel_gain_mismatch",
        "frequency_dependent_loss",
    ),
]


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fdl")
    # two designs x several masses: two design groups, so a scale moves only its own runs
    gen.CASES["frequency_dependent_loss"](folder, seed=1, runs=4, duration=0.6)
    return FitProblem(load_campaign(folder))


def _point(P, names):
    rng = np.random.default_rng(0)
    p = {n: P.start(n) for n in names}
    for n in names:
        if n.startswith("log_"):
            p[n] = float(rng.normal(0.0, 0.05))
    p.update({k: v for k, v in (("delta_cm_z", -0.03), ("eta_10", 0.25), ("g", 0.02)) if k in p})
    return p


@pytest.mark.parametrize("effects", EFFECT_SETS)
def test_exact_jacobian_is_the_projected_derivative(problem, effects):
    """Kaufman's Jacobian equals the central-difference derivative of the projected
    residual projected off the linear parameters' span, and gives the same gradient."""
    P = problem
    names = P.outer_names(effects, True)
    p = _point(P, names)
    vp = solve_vp(P, p, effects)
    Ja = linear_jacobian(P, vp, names)
    Jf = np.empty_like(Ja)
    for j, n in enumerate(names):
        h = 1e-3 * P.unit(n)
        rp = P.linear_solve({**p, n: p[n] + h}, effects)
        rm = P.linear_solve({**p, n: p[n] - h}, effects)
        Jf[:, j] = (rp - rm) / (2 * h)
    A = np.zeros((len(vp.r), vp.coef.size))
    row = 0
    for Ab, y, cols in vp.blocks:
        A[row : row + len(y), cols] = Ab
        row += len(y)
    Q = np.linalg.qr(A)[0]
    Jfp = Jf - Q @ (Q.T @ Jf)
    scale = np.abs(Jfp).max(axis=0)
    assert np.all(scale > 0)
    assert np.all(np.abs(Ja - Jfp).max(axis=0) <= 1e-4 * scale)
    g_a, g_f = Ja.T @ vp.r, Jf.T @ vp.r
    assert np.abs(g_a - g_f).max() <= 1e-5 * np.abs(g_f).max()


def _default(fn, name):
    return inspect.signature(fn).parameters[name].default


def test_exact_and_forward_difference_fits_agree(problem, monkeypatch):
    """The same optimum, to the tolerances of the LM's stopping rule; the covariance that
    of a central-difference Jacobian at the point.

    The exact fit must stop on the solver's chi2 or step test: then its chi2 exceeds the
    local minimum by at most ``thr = max(ftol * chi2, atol)`` (the chi2 test asks both the
    last decrease and the Gauss-Newton decrement, the linearised model's remaining
    decrease, to be below ``thr``; ``ftol`` is ``FitProblem.fit``'s ``tol``, ``atol`` the
    solver's). So no other point, the forward-difference fit's included, may lie lower by
    more than ``thr``. The forward-difference fit need not converge (its gradient carries
    the finite-difference noise of the residual at a relative step of 1e-6: it stalls a
    few hundredths of chi2 above the minimum, and says so); what it reaches bounds the
    values: for the quadratic model ``dchi2 = d^T C^-1 d``, so each parameter is within
    ``se * sqrt(dchi2)`` of the other fit's (Cauchy-Schwarz; ``cov`` is inflated by the
    residual variance ratio when it exceeds one, which only widens ``se``).
    """
    P = problem
    eff = ("bias_F_z", "bias_T_y")
    exact = P.fit(eff)
    assert exact.converged and exact.stop in ("chi2", "step"), exact.stop
    names = P.outer_names(eff, True)
    Jc = np.empty((P.n, len(names)))
    for j, n in enumerate(names):  # the full derivative of the projected residual
        h = 1e-3 * P.unit(n)
        rp = P.linear_solve({**exact.p, n: exact.p[n] + h}, eff)
        rm = P.linear_solve({**exact.p, n: exact.p[n] - h}, eff)
        Jc[:, j] = (rp - rm) / (2 * h)
    nout = len(names)
    Jf = exact.jac.copy()
    Jf[: P.n, :nout] = Jc  # differs from Kaufman's columns by a term in the span of -A
    ref = P.covariance(Jf, exact.resid)[np.ix_(exact.jac_cols, exact.jac_cols)]
    ref = ref * np.outer(exact.jac_units, exact.jac_units)
    assert np.allclose(np.sqrt(np.diag(exact.cov)), np.sqrt(np.diag(ref)), rtol=1e-4)
    monkeypatch.setattr(vpfit, "LINEAR_JACOBIAN", "forward")
    fwd = P.fit(eff)
    thr = max(_default(FitProblem.fit, "tol") * exact.chi2, _default(levenberg_marquardt, "atol"))
    gap = fwd.chi2 - exact.chi2
    assert gap >= -thr, (gap, thr, fwd.stop)
    if fwd.converged:  # then it too is within thr of the minimum
        assert gap <= thr, (gap, thr, fwd.stop)
    se = np.sqrt(np.diag(exact.cov))
    assert np.all(np.abs(exact.values - fwd.values) <= np.sqrt(max(gap, 0.0) + thr) * se)


def test_block_gram_covariance_equals_the_dense_one(problem):
    """The covariance from the block Gram matrix equals ``covariance`` of the dense one."""
    P = problem
    fit = P.fit(("cm_offset_coupling", "bias_F_z", "bias_T_y"))
    dense = P.covariance(fit.jac, fit.resid)[np.ix_(fit.jac_cols, fit.jac_cols)]
    dense = dense * np.outer(fit.jac_units, fit.jac_units)
    sd = np.sqrt(np.diag(dense))
    assert np.allclose(np.sqrt(np.diag(fit.cov)), sd, rtol=1e-8, atol=0)
    assert np.allclose(fit.cov / np.outer(sd, sd), dense / np.outer(sd, sd), rtol=0, atol=1e-8)


def test_compiled_rows_equal_the_residual_space_stacking(problem):
    """``rows`` (compiled) stacks model columns as ``_to_space`` does."""
    P = problem
    rd = P.runs[1]
    rng = np.random.default_rng(3)
    T = len(rd.t)
    ch0, ch1, q = rng.normal(size=(T, 5)), rng.normal(size=(T, 5)), rng.normal(size=(T, 3, 5))
    ref = P._to_space(rd, ch0, ch1, q)
    assert np.allclose(P.rows(rd, ch0, ch1, q), ref, rtol=0, atol=1e-12 * np.abs(ref).max())
