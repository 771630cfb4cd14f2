"""The exact Jacobian of the linear (variable projection) fits against finite differences."""

import numpy as np
import pytest

import uq.calibrate.vpfit as vpfit
from optimise.campaign import load_campaign
from tests.generators import independent_bench as gen
from uq.calibrate.engine import Problem
from uq.calibrate.vpfit import linear_jacobian, solve_vp

EFFECT_SETS = [
    (),
    ("cm_offset_coupling",),
    ("cm_offset_coupling", "bias_load", "channel_gain_mismatch", "frequency_dependent_loss"),
]


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fdl")
    # two designs x several masses: two design groups, so a scale moves only its own runs
    gen.CASES["frequency_dependent_loss"](folder, seed=1, runs=4, duration=0.6)
    return Problem(load_campaign(folder))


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


def test_exact_and_forward_difference_fits_agree(problem, monkeypatch):
    """The same optimum (to the LM's tolerance: chi2 within 0.05, values within 0.2
    standard errors); the covariance that of a central-difference Jacobian at the point."""
    P = problem
    eff = ("bias_load",)
    exact = P.fit(eff)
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
    se_f = np.sqrt(np.diag(fwd.cov))
    assert abs(exact.chi2 - fwd.chi2) <= 0.05
    assert np.all(np.abs(exact.values - fwd.values) <= 0.2 * se_f)


def test_block_gram_covariance_equals_the_dense_one(problem):
    """The covariance from the block Gram matrix equals ``covariance`` of the dense one."""
    P = problem
    fit = P.fit(("cm_offset_coupling", "bias_load"))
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
