"""The branch-free exp, log and atan2 of model._vmath against numpy, ulp by ulp, with specials."""

import numpy as np
from numba import njit

from model._vmath import vatan2, vexp, vlog


@njit(error_model="numpy")
def _apply_exp(x):
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = vexp(x[i])
    return out


@njit(error_model="numpy")
def _apply_log(x):
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = vlog(x[i])
    return out


@njit(error_model="numpy")
def _apply_atan2(y, x):
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = vatan2(y[i], x[i])
    return out


def _ulps(got, want):
    return np.abs(got - want) / np.spacing(np.abs(want))


def test_vexp_within_one_ulp_of_numpy_over_the_whole_range():
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-708.0, 709.7, 200_000), rng.uniform(-40.0, 40.0, 200_000)])
    want = np.exp(x)
    assert _ulps(_apply_exp(x), want).max() <= 1.0


def test_vexp_special_values():
    x = np.array([-np.inf, np.inf, np.nan, 0.0, -745.2, 709.8, -0.0, 1.0])
    got = _apply_exp(x)
    np.testing.assert_array_equal(got[:2], [0.0, np.inf])
    assert np.isnan(got[2])
    np.testing.assert_array_equal(got[3:6], [1.0, 0.0, np.inf])
    assert got[6] == 1.0 and _ulps(got[7], np.exp(1.0)) <= 1.0


def test_vlog_within_one_ulp_of_numpy_including_subnormals():
    rng = np.random.default_rng(4)
    x = np.concatenate(
        [np.exp(rng.uniform(-700.0, 700.0, 200_000)), rng.uniform(1e-4, 100.0, 200_000), [5e-320]]
    )
    want = np.log(x)
    assert _ulps(_apply_log(x), want).max() <= 1.0


def test_vlog_special_values():
    got = _apply_log(np.array([0.0, -1.0, np.inf, np.nan, 1.0, 2.0, 0.5]))
    assert got[0] == -np.inf and np.isnan(got[1]) and got[2] == np.inf and np.isnan(got[3])
    np.testing.assert_array_equal(got[4:], np.log([1.0, 2.0, 0.5]))


def test_python_fallback_bitcasts_agree_with_the_compiled_ones():
    """Under NUMBA_DISABLE_JIT the kernels run the pure-Python bit casts."""
    from model._vmath import _f64_as_i64, _i64_as_f64

    for v in (1.0, -2.5, 3e-310, np.inf):
        assert _i64_as_f64(_f64_as_i64(v)) == v
    assert _i64_as_f64(1023 << 52) == 1.0
    assert _ulps(vexp.py_func(1.0), np.exp(1.0)) <= 1.0
    assert _ulps(vlog.py_func(10.0), np.log(10.0)) <= 1.0
    assert vexp.py_func(-np.inf) == 0.0 and vlog.py_func(0.0) == -np.inf


def test_vatan2_within_two_ulps_of_numpy_in_every_quadrant_and_octant():
    rng = np.random.default_rng(5)
    n = 400_000
    sign = rng.choice([-1.0, 1.0], (2, n))
    wide = np.exp(rng.uniform(-700.0, 700.0, (2, n))) * sign
    y = np.concatenate([rng.uniform(-1.0, 1.0, n), wide[0], rng.uniform(-1.0, 1.0, n)])
    x = np.concatenate([rng.uniform(-1.0, 1.0, n), wide[1], y[-n:] * (1.0 + 1e-3 * sign[0])])
    u = _ulps(_apply_atan2(y, x), np.arctan2(y, x))
    # atan t of the reduction is within 1 ulp; the octant step pi / 2 - atan t adds the
    # rounding of t = min / max: up to 1.6 ulps from the exact value in a few per million
    assert u.max() <= 2.0
    assert np.mean(u > 1.0) < 1e-5


def test_vatan2_ratios_across_the_reduction_breakpoints():
    t = np.concatenate([np.linspace(0.0, 1.0, 100_001), [7 / 16, 11 / 16, np.nextafter(7 / 16, 0)]])
    u = _ulps(_apply_atan2(t, np.ones_like(t)), np.arctan2(t, 1.0))
    assert u[t > 0].max() <= 1.0


def test_vatan2_special_values_as_c99():
    v = [0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, np.nan, 5e-324, -5e-324, 1e308, -1e308]
    y, x = (a.ravel() for a in np.meshgrid(v, v))
    got, want = _apply_atan2(y, x), np.arctan2(y, x)
    nan = np.isnan(want)
    assert np.array_equal(np.isnan(got), nan)
    assert np.all(_ulps(got[~nan], want[~nan]) <= 1.0)
    assert np.array_equal(np.signbit(got[~nan]), np.signbit(want[~nan]))  # signed zeros, +-pi


def test_vatan2_python_fallback():
    assert _ulps(vatan2.py_func(1.0, -2.0), np.arctan2(1.0, -2.0)) <= 1.0
    assert vatan2.py_func(-0.0, -1.0) == -np.pi
