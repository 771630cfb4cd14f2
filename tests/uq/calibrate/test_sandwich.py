"""The sandwich covariance from the residual's noise spectrum (uq/calibrate/sandwich.py).

Known answers: the frequency-domain form of ``J^T S J`` equals the dense
Toeplitz product; on campaigns of the independent generator whose noise the
fit's whitening gets wrong on purpose (an AR(0) model, ``max_ar_order=0``, on
the generator's AR(1) low-passed noise, whose spectral density at 0 Hz is
``sigma_we^2 / sigma^2 = 4.8`` times the white level of the same variance),
the sandwich measures that ratio for the bias load and restores the coverage
the model's own covariance loses; on white noise it changes nothing.
"""

import tempfile

import numpy as np
import pytest
from scipy.linalg import toeplitz

from optimise.campaign_files import load_campaign
from tests.generators import independent_bench as gen
from uq.calibrate.engine import FitProblem
from uq.calibrate.sandwich import _lag_sums, _parzen, residual_spectrum_covariance, row_blocks


def test_frequency_domain_product_equals_dense_toeplitz():
    rng = np.random.default_rng(3)
    n, p, lags = 300, 4, 20
    J = rng.standard_normal((n, p))
    g = np.exp(-np.arange(lags + 1) / 5.0) * _parzen(lags)
    dense = J.T @ toeplitz(np.r_[g, np.zeros(n - lags - 1)]) @ J
    L = 512
    om = 2 * np.pi * np.arange(L // 2 + 1) / L
    S = g[0] + 2 * np.cos(np.outer(om, np.arange(1, lags + 1))) @ g[1:]
    F = np.fft.rfft(J, n=L, axis=0)
    wt = np.full(len(om), 2.0)
    wt[[0, -1]] = 1.0
    fft = np.real(np.conj(F).T @ (F * (S * wt)[:, None])) / L
    assert np.allclose(fft, dense, rtol=1e-12, atol=1e-10)
    a, b = rng.standard_normal((n, p)), rng.standard_normal((n, p))
    direct = [np.sum(a[: n - k] * b[k:]) for k in range(lags + 1)]
    assert np.allclose(_lag_sums(a, b, lags, L), direct, rtol=1e-12, atol=1e-10)


def _fits(seeds, max_ar_order, **kw):
    out = []
    for seed in seeds:
        with tempfile.TemporaryDirectory() as tmp:
            gen.generate(tmp, {"bias_load": {"force": 0.05}}, seed=seed, runs=3, duration=2.0, **kw)
            P = FitProblem(load_campaign(tmp), max_ar_order=max_ar_order)
        fit = P.fit(("bias_F_z",))
        sw, info = residual_spectrum_covariance(P, fit)
        out.append((P, fit, sw, info))
    return out


def test_row_blocks_cover_every_data_row_once():
    (P, _, _, _) = _fits([5], 8)[0]
    rows = np.concatenate([np.concatenate(v) for v in row_blocks(P).values()])
    assert np.array_equal(np.sort(rows), np.arange(P.n))


def test_wrong_whitening_is_measured_and_covered():
    """AR(0) on coloured noise: the model's own F_z interval is 2.2 times too narrow."""
    res = _fits(range(12), 0)
    ratio = np.array([info["parameters"]["F_z"]["variance_ratio"] for *_, info in res])
    # the generator's S(0) / sigma^2 (its truth: sigma_we = 8.76 mN, sigma = 4 mN) is 4.8;
    # the channel zeros' pre-latch rows and the post-latch mean carry the bias load
    assert np.median(ratio) == pytest.approx(4.8, rel=0.3)
    z_model = np.array([(f.value("F_z") - 0.05) / f.se("F_z") for _, f, _, _ in res])
    z_sw = np.array([(s.value("F_z") - 0.05) / s.se("F_z") for _, _, s, _ in res])
    assert np.mean(z_model**2) > 2.5  # expectation 4.8
    assert np.mean(z_sw**2) < 2.0  # expectation 1 (sd of the mean of 12: 0.41)
    # the same estimates: only the covariance changes
    assert all(s.value("F_z") == f.value("F_z") for _, f, s, _ in res)


def test_white_noise_leaves_the_covariance_as_it_was():
    res = _fits(range(4), 8, noise_rho=0.0, noise_cutoff=499.0, adc_bits=None)
    for _, fit, _, info in res:
        for name in fit.names:
            assert info["parameters"][name]["variance_ratio"] == pytest.approx(1.0, abs=0.3)
