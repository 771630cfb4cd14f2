"""Branch-free exp and log that LLVM can vectorise (compiled).

numba calls libm's scalar ``exp`` / ``log`` for every ``math.exp`` and, without
SVML (the pip build of llvmlite here lacks its patch), a loop of them never
runs in SIMD lanes. :func:`vexp` and :func:`vlog` are written with selects
instead of branches and a bit cast for the powers of two, so a loop over
contiguous arrays that calls them is vectorised (4 or 8 lanes) by LLVM. Both
are accurate to about 1 ulp on the normal range (tested against numpy),
including the special values 0, inf and nan.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import intrinsic, overload

__all__ = ["vexp", "vlog"]

_LN2_HI = 6.93147180369123816490e-01  #: ln 2, high part (kf * _LN2_HI is exact)
_LN2_LO = 1.90821492927058770002e-10  #: ln 2 - _LN2_HI
_INV_LN2 = 1.44269504088896338700e00
_SQRT2 = 1.4142135623730951
_TINY = 2.2250738585072014e-308  #: smallest normal float64
_EXP_MIN = -745.1332191019412  #: exp(x) rounds to 0 below
_EXP_MAX = 709.782712893384  #: and overflows above
_MANT = 0x000FFFFFFFFFFFFF
_ONE_BITS = 0x3FF0000000000000


def _i64_as_f64(i):
    """The float64 whose bits are the int64 ``i`` (Python fallback, e.g. NUMBA_DISABLE_JIT)."""
    return float(np.array(i, np.int64).view(np.float64))


def _f64_as_i64(x):
    """The int64 whose bits are the float64 ``x`` (Python fallback)."""
    return int(np.array(x, np.float64).view(np.int64))


@intrinsic
def _bitcast_i64_f64(typingctx, i):
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return types.float64(types.int64), codegen


@intrinsic
def _bitcast_f64_i64(typingctx, x):
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return types.int64(types.float64), codegen


@overload(_i64_as_f64, inline="always")
def _ov_i64_as_f64(i):
    return lambda i: _bitcast_i64_f64(i)


@overload(_f64_as_i64, inline="always")
def _ov_f64_as_i64(x):
    return lambda x: _bitcast_f64_i64(x)


@njit(cache=True, inline="always", fastmath={"contract"})
def vexp(x):
    """exp(x) (float64), branch-free: x = k ln 2 + r, |r| <= ln 2 / 2, Taylor to r^13.

    Inlined into the caller (whose ``error_model="numpy"`` keeps divisions free of
    zero checks, so its loop can be vectorised)."""
    xc = min(max(x, _EXP_MIN), _EXP_MAX)
    kf = math.floor(xc * _INV_LN2 + 0.5)
    r = (xc - kf * _LN2_HI) - kf * _LN2_LO
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r + 1.0
    k = np.int64(kf)
    k1 = k >> 1  # 2^k as 2^k1 2^(k - k1): both normal for every k of the range
    v = p * _i64_as_f64((k1 + 1023) << 52) * _i64_as_f64((k - k1 + 1023) << 52)
    v = v if x >= _EXP_MIN else 0.0  # underflow (and -inf)
    v = v if x <= _EXP_MAX else math.inf  # overflow
    return v if x == x else x  # nan


@njit(cache=True, inline="always", fastmath={"contract"})
def vlog(x):
    """log(x) (float64), branch-free: x = 2^e m, sqrt(1/2) < m <= sqrt(2), 2 atanh series.

    Its one division vectorises only in a caller compiled with ``error_model="numpy"``."""
    sub = x < _TINY
    xs = x * 18014398509481984.0 if sub else x  # 2^54: subnormals made normal
    ix = _f64_as_i64(xs)
    e = (ix >> 52) - (1023 + 54 if sub else 1023)
    m = _i64_as_f64((ix & _MANT) | _ONE_BITS)  # [1, 2)
    big = m > _SQRT2
    m = 0.5 * m if big else m
    ef = float(e + 1 if big else e)
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    # log m = 2 atanh s = 2 s + s z (2/3 + 2/5 z + ...), |s| <= 0.1716, z^12 / 25 < 1e-19
    q = 2.0 / 25.0
    q = q * z + 2.0 / 23.0
    q = q * z + 2.0 / 21.0
    q = q * z + 2.0 / 19.0
    q = q * z + 2.0 / 17.0
    q = q * z + 2.0 / 15.0
    q = q * z + 2.0 / 13.0
    q = q * z + 2.0 / 11.0
    q = q * z + 2.0 / 9.0
    q = q * z + 2.0 / 7.0
    q = q * z + 2.0 / 5.0
    q = q * z + 2.0 / 3.0
    # f - s f = 2 s exactly in real arithmetic; written so the large part f is exact
    lm = f - s * (f - z * q)
    v = ef * _LN2_HI + (lm + ef * _LN2_LO)
    v = v if x > 0.0 else (-math.inf if x == 0.0 else math.nan)
    return v if x < math.inf else x  # inf, nan
