"""Branch-free exp, log and atan2 that LLVM can vectorise (compiled).

numba calls libm's scalar ``exp`` / ``log`` for every ``math.exp`` and, without
SVML (the pip build of llvmlite here lacks its patch), a loop of them never
runs in SIMD lanes. :func:`vexp` and :func:`vlog` are written with selects
instead of branches and a bit cast for the powers of two, so a loop over
contiguous arrays that calls them is vectorised (4 or 8 lanes) by LLVM. Both
are accurate to about 1 ulp on the normal range (tested against numpy),
including the special values 0, inf and nan; :func:`vatan2` likewise, with
C99's special values (signed zeros, infinities, nan).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import intrinsic, overload

__all__ = ["vexp", "vlog", "vatan2"]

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


_PIO2_HI = 1.5707963267948966  #: pi / 2, rounded
_PIO2_LO = 6.123233995736766e-17  #: pi / 2 - _PIO2_HI
_PI_HI = 3.141592653589793
_PI_LO = 1.2246467991473532e-16
_ATAN_HALF_HI = 0.4636476090008061  #: atan(1/2), rounded
_ATAN_HALF_LO = 2.2698777452961687e-17
_ATAN_ONE_HI = 0.7853981633974483  #: atan(1) = pi / 4, rounded
_ATAN_ONE_LO = 3.061616997868383e-17


@njit(cache=True, inline="always", fastmath={"contract"})
def vatan2(y, x):
    """atan2(y, x) (float64), branch-free: fdlibm's reduction and polynomial, with selects.

    t = min(|x|, |y|) / max(|x|, |y|) in [0, 1] is reduced to |s| <= 7/16 by
    atan t = atan c + atan((t - c) / (1 + t c)), c = 0 (t < 7/16), 1/2 (t < 11/16) or 1,
    atan s by fdlibm's degree-22 odd polynomial, then the octant and half plane as
    c + a or c - a, c = 0, pi / 2 or pi split in two (hi + lo), and the sign of y.
    Its divisions vectorise only in a caller compiled with ``error_model="numpy"``."""
    ax = abs(x)
    ay = abs(y)
    swap = ay > ax
    num = ay if ax >= ay else ax
    den = ax if ax >= ay else ay
    both_inf = ax == math.inf and ay == math.inf
    num = 1.0 if both_inf else num
    den = 1.0 if both_inf else den
    den = 1.0 if den == 0.0 else den  # atan2(+-0, +-0): t = 0
    t = num / den
    mid = t >= 0.4375
    top = t >= 0.6875
    sn = (t - 1.0) if top else (2.0 * t - 1.0 if mid else t)
    sd = (t + 1.0) if top else (2.0 + t if mid else 1.0)
    hi = _ATAN_ONE_HI if top else (_ATAN_HALF_HI if mid else 0.0)
    lo = _ATAN_ONE_LO if top else (_ATAN_HALF_LO if mid else 0.0)
    s = sn / sd
    z = s * s
    w = z * z
    s1 = z * (
        3.33333333333329318027e-01
        + w
        * (
            1.42857142725034663711e-01
            + w
            * (
                9.09088713343650656196e-02
                + w
                * (
                    6.66107313738753120669e-02
                    + w * (4.97687799461593236017e-02 + w * 1.62858201153657823623e-02)
                )
            )
        )
    )
    s2 = w * (
        -1.99999999998764832476e-01
        + w
        * (
            -1.11111104054623557880e-01
            + w
            * (
                -7.69187620504482999495e-02
                + w * (-5.83357013379057348645e-02 + w * -3.65315727442169155270e-02)
            )
        )
    )
    a = hi - ((s * (s1 + s2) - lo) - s)  # atan t (>= 0)
    # the octant and the half plane in one step: c + a or c - a, c = 0, pi / 2 or pi
    neg_x = x < 0.0 or (x == 0.0 and math.copysign(1.0, x) < 0.0)
    c_hi = (_PIO2_HI if swap else _PI_HI) if neg_x else (_PIO2_HI if swap else 0.0)
    c_lo = (_PIO2_LO if swap else _PI_LO) if neg_x else (_PIO2_LO if swap else 0.0)
    a = -a if swap != neg_x else a
    a = c_hi + (a + c_lo)
    a = math.copysign(a, y)
    return a if (x == x and y == y) else x + y  # nan
