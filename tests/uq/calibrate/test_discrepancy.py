"""The model-discrepancy inflation (uq/calibrate/discrepancy.py) on problems of known answer.

A damped oscillation observed in white noise, fitted by Gauss-Newton in its
frequency, decay and two amplitudes, with the record cut into segments: when
the record follows the model the Birge ratio of Cochran's Q is chi2_{B-1}/(B-1)
(mean 1, graded over 120 seeds); when the frequency varies from segment to
segment (random effects: what a discrepancy between model and bench does to the
best-fitting parameters along a record) the ratio grows and the widened
interval covers the mean frequency more often (not nominally: see the test).
"""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy import optimize, stats

from uq.calibrate.discrepancy import MIN_SEGMENTS, heterogeneity

T = np.arange(4000) / 1000.0
SEG = (T // 0.5).astype(int)  # 8 segments of 0.5 s


def _record(rng, tau):
    """The record, its frequency varying from segment to segment by N(0, tau^2) (relative)."""
    f = 4.0 * (1.0 + tau * rng.standard_normal(SEG.max() + 1))[SEG]
    phase = 2 * np.pi * np.cumsum(f) / 1000.0
    return np.exp(-0.3 * T) * np.sin(phase) + 0.05 * rng.standard_normal(T.size)


def _model(p):
    f, a, b, s = p
    w = 2 * np.pi * f
    return np.exp(-s * T) * (a * np.sin(w * T) + b * np.cos(w * T))


def _fit(y):
    res = optimize.least_squares(lambda p: (y - _model(p)) / 0.05, [4.0, 1.0, 0.0, 0.3])
    return res.x, res.fun, res.jac, np.linalg.inv(res.jac.T @ res.jac)


def test_birge_ratio_is_one_when_the_record_follows_the_model():
    rng = np.random.default_rng(7)
    phis, cover = [], 0
    for _ in range(120):
        x, r, J, C = _fit(_record(rng, 0.0))
        phi, nb = heterogeneity(SimpleNamespace(jac=J), r, SEG, [0])
        assert nb[0] == 8
        phis.append(phi[0])
        se = np.sqrt(C[0, 0] * max(1.0, phi[0]))
        cover += abs(x[0] - 4.0) <= 1.959964 * se
    # mean of chi2_7 / 7 is 1 with standard error sqrt(2/7 / 120) = 0.049
    assert np.mean(phis) == pytest.approx(1.0, abs=4 * 0.049)
    # its distribution: a KS test against chi2_7 / 7
    assert stats.kstest(np.array(phis) * 7, "chi2", args=(7,)).pvalue > 1e-3
    assert cover / 120 >= 0.92  # max(1, phi) only widens: at least nominal within MC error


def test_segment_to_segment_variation_is_measured_and_covered():
    """Random effects: the frequency of each segment scatters about 4 Hz by 0.3 %."""
    rng = np.random.default_rng(11)
    cover_raw = cover_inflated = 0
    ratios = []
    n = 100
    for _ in range(n):
        x, r, J, C = _fit(_record(rng, 0.003))
        phi, _ = heterogeneity(SimpleNamespace(jac=J), r, SEG, [0])
        ratios.append(phi[0])
        se = np.sqrt(C[0, 0])
        cover_raw += abs(x[0] - 4.0) <= 1.959964 * se
        cover_inflated += abs(x[0] - 4.0) <= 1.959964 * se * np.sqrt(max(1.0, phi[0]))
    # most seeds beyond the null's 95 % point (chi2_7 / 7: 2.01)
    assert np.median(ratios) > stats.chi2.ppf(0.95, 7) / 7
    # the model's own interval undercovers badly (measured: 5 of 100); the widened one
    # covers more (measured: 19 of 100) but not nominally: the frequency error of a
    # segment carries over to every later one as a phase offset, which a statistic of
    # independent segments underrates (docs/calibration.md, "Model discrepancy")
    assert cover_raw / n < 0.2
    assert cover_inflated >= 2 * cover_raw + 5


def test_too_few_informative_segments_give_no_ratio():
    rng = np.random.default_rng(3)
    x, r, J, C = _fit(_record(rng, 0.0))
    labels = np.where(SEG < MIN_SEGMENTS - 1, SEG, -1)
    phi, nb = heterogeneity(SimpleNamespace(jac=J), r, labels, [0])
    assert np.isnan(phi[0]) and nb[0] == MIN_SEGMENTS - 1
