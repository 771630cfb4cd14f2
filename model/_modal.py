"""Exact peak search of signals in modal form (compiled).

Any output written ``y(t) = y_ss + sum_k w_k Re(R_k exp(lambda_k t))`` (coupled
DoFs of the rigid-body model). The signal is marched on a grid of at least
``ppp`` points per period of its fastest mode (by exact complex recurrence,
not by integration), every grid maximum that could beat the current best by
the curvature bound is refined to the root of y'(t) by safeguarded Newton, and
the march stops when the modal envelope proves no later value can exceed the
best found (or at the horizon).

The load envelope used for t_50 / t_10 is the modal envelope
``B(t) = sum_k w_k |R_k| exp(Re(lambda_k) t)``: the smallest bound on the
transient that holds for every modal phase. For one damped oscillator it is
the usual amplitude envelope ``A exp(-sigma t)``. ``t_p`` is the time after
which ``B(t) <= p * peak``, ``peak`` being the largest |transient|, so the
transient provably stays below p times its peak after t_p.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._jit import NOREF

__all__ = ["modal_stats", "envelope_time", "FASTMATH", "FASTMATH_MODAL", "HELPER", "HELPER_MODAL"]

#: LLVM fast-math flags of the kernels: fused multiply-add ("contract"), reciprocal
#: multiplication ("arcp") and no signed zeros ("nsz"). No reassociation and no
#: finite-math assumption: inf / nan tests and the order of every sum are kept, so
#: results move by a rounding or two (1e-16 relative), far inside the tested tolerances.
FASTMATH = {"contract", "arcp", "nsz"}

#: the flags of the block and modal kernels (here and :mod:`model._block`): FASTMATH without
#: "contract". Where LLVM fuses a multiply-add depends on how the code is emitted: with
#: "contract" a kernel compiled in the process and the same kernel loaded from numba's
#: cache gave results differing by up to 2e-13 relative on the block path (so a first run,
#: or loky / Dask workers loading the cache the parent just wrote, were not bit-identical
#: to later runs). Without it they are identical; it cost 2-3 % per CPU second there.
FASTMATH_MODAL = {"arcp", "nsz"}

#: options of the compiled helpers that only other kernels call: no CPython and no C
#: entry point (numba would otherwise generate, optimise and emit a wrapper unboxing every
#: argument for each helper, compile time that no caller uses). The helpers are linked
#: into their callers' machine code, which is what numba caches.
HELPER = {"cache": True, "fastmath": FASTMATH, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}
HELPER_MODAL = dict(HELPER, fastmath=FASTMATH_MODAL)  #: HELPER for the block / modal kernels
#: HELPER_MODAL for helpers that allocate nothing, compiled without numba's reference
#: counting (:data:`._jit.NOREF`). With it, every call took and dropped a reference on each
#: array argument on entry and exit (an atomic add / subtract per array, NRT_incref /
#: NRT_decref): a quarter of the off-axis path's CPU time in perf samples. The caller keeps
#: its arrays alive for the call, so the references are not needed; such a helper must not
#: allocate.
HELPER_NOREF = dict(HELPER_MODAL, **NOREF)


@njit(cache=True, fastmath=FASTMATH_MODAL, inline="always")
def _eval(lam, res, wgt, yss, t, order):
    """d^order/dt^order of y at t (order 0, 1 or 2)."""
    s = yss if order == 0 else 0.0
    for k in range(lam.shape[0]):
        if wgt[k] == 0.0:
            continue
        z = res[k] * np.exp(lam[k] * t)
        if order == 1:
            z = z * lam[k]
        elif order == 2:
            z = z * lam[k] * lam[k]
        s += wgt[k] * z.real
    return s


@njit(cache=True, fastmath=FASTMATH_MODAL, inline="always")
def _eval_d12(lam, res, wgt, t):
    """(y'(t), y''(t)) sharing one exponential per mode."""
    d1 = 0.0
    d2 = 0.0
    for k in range(lam.shape[0]):
        if wgt[k] == 0.0:
            continue
        z = res[k] * np.exp(lam[k] * t) * lam[k]
        d1 += wgt[k] * z.real
        d2 += wgt[k] * (z * lam[k]).real
    return d1, d2


@njit(**HELPER_NOREF)
def _refine(lam, res, wgt, yss, a, b):
    """Maximum of |y| on [a, b] given that a sampled local maximum lies inside.

    Safeguarded Newton on y'(t) = 0 (bisection when Newton leaves the
    bracket or when y' does not change sign); returns (value, time).
    """
    ya = _eval(lam, res, wgt, yss, a, 0)
    yb = _eval(lam, res, wgt, yss, b, 0)
    best, tb = abs(ya), a
    if abs(yb) > best:
        best, tb = abs(yb), b
    da = _eval(lam, res, wgt, yss, a, 1)
    db = _eval(lam, res, wgt, yss, b, 1)
    if da * db > 0.0:
        return best, tb
    lo, hi = a, b
    dlo = da
    t = 0.5 * (a + b)
    for _ in range(100):
        d, d2 = _eval_d12(lam, res, wgt, t)
        if d == 0.0:
            break
        if (d > 0.0) == (dlo > 0.0):
            lo, dlo = t, d
        else:
            hi = t
        tn = t - d / d2 if d2 != 0.0 else 0.5 * (lo + hi)
        if not (lo < tn < hi):
            tn = 0.5 * (lo + hi)
        if abs(tn - t) <= 1e-15 * max(1.0, abs(t)) or hi - lo <= 1e-15 * max(1.0, hi):
            t = tn
            break
        t = tn
    v = abs(_eval(lam, res, wgt, yss, t, 0))
    if v > best:
        best, tb = v, t
    return best, tb


@njit(cache=True, fastmath=FASTMATH_MODAL, inline="always")
def _eval_012(lam, res, wgt, yss, t):
    """(y(t), y'(t), y''(t)) sharing one exponential per mode."""
    y = yss
    d1 = 0.0
    d2 = 0.0
    for k in range(lam.shape[0]):
        if wgt[k] == 0.0:
            continue
        z = res[k] * np.exp(lam[k] * t)
        y += wgt[k] * z.real
        z = z * lam[k]
        d1 += wgt[k] * z.real
        d2 += wgt[k] * (z * lam[k]).real
    return y, d1, d2


@njit(**HELPER_NOREF)
def _refine_bracket(lam, res, wgt, yss, a, b, ya, yb, da, db):
    """:func:`_refine` given y and y' at both ends (known from the march).

    y' changes sign on [a, b]; safeguarded Newton on y' from the secant point,
    each step one exponential per mode for y, y' and y'' together; returns
    (max |y| on [a, b], its time).
    """
    best, tb = abs(ya), a
    if abs(yb) > best:
        best, tb = abs(yb), b
    if da * db > 0.0:
        return best, tb
    lo, hi = a, b
    dlo = da
    t = a + (b - a) * (da / (da - db)) if da != db else 0.5 * (a + b)
    if not (lo < t < hi):
        t = 0.5 * (lo + hi)
    v = -1.0
    small = 1e-6 * (b - a)
    for _ in range(100):
        y, d, d2 = _eval_012(lam, res, wgt, yss, t)
        v = abs(y)
        if d == 0.0:
            break
        if (d > 0.0) == (dlo > 0.0):
            lo, dlo = t, d
        else:
            hi = t
        if d2 != 0.0:
            s = -d / d2
            tn = t + s
            if lo < tn < hi and abs(s) <= small:
                # Newton has converged: the error after this step is ~ s^2 / period,
                # and the quadratic model's maximum y + d s / 2 is exact to O(s^3)
                v = abs(y + 0.5 * d * s)
                t = tn
                break
        else:
            tn = 0.5 * (lo + hi)
        if not (lo < tn < hi):
            tn = 0.5 * (lo + hi)
        if abs(tn - t) <= 1e-15 * max(1.0, abs(t)) or hi - lo <= 1e-15 * max(1.0, hi):
            break
        t = tn
    if v > best:
        best, tb = v, t
    return best, tb


NTAYLOR = 18  #: Taylor terms at most: |lam h| / 2 <= 2 pi / 16 needs 15 for < 1e-17 relative
_TAYLOR_TOL = 1e-17  #: truncation of the refinement's series, relative to each mode's amplitude
_INV_FACT = np.array([1.0 / math.factorial(n) for n in range(NTAYLOR)])  #: 1 / n!, rounded once
#: n terms suffice for a mode with (|lam| h / 2)^2 < _TAYLOR_R2[n - 1] (r^n / n! < _TAYLOR_TOL)
_TAYLOR_R2 = np.array(
    [(_TAYLOR_TOL * math.factorial(n)) ** (2.0 / n) for n in range(1, NTAYLOR + 1)]
)


@njit(cache=True, fastmath=FASTMATH_MODAL, inline="always")
def _taylor_terms(r2):
    """Terms needed for r^n / n! < _TAYLOR_TOL given r^2 (comparisons only, no division)."""
    n = 1
    while n < NTAYLOR and r2 >= _TAYLOR_R2[n - 1]:
        n += 1
    return n


@njit(**HELPER_NOREF)
def _refine_taylor(lam, wgt, yss, a, h, ya, yb, da, db, zc, zr, ct):
    """:func:`_refine_bracket` on [a, a + h] by the Taylor series of y about a + h / 2.

    Called by :func:`_march` right after its grid step from a to a + h, h the
    grid step dt of the ladder, so ``zc[0, k]`` holds R_k e^{lam_k (a + h)}
    and rows ``TAYLOR..`` of ``zc`` the table P_kn = w_k e^{-lam_k h / 2}
    lam_k^n / n! of :func:`_ladder` (``zr[TAYLOR, 0]`` its number of terms): the
    n-th coefficient about the midpoint is sum_k Re(zc[0, k] P_kn), with no
    exponential and no chain of complex products here. Requires
    |lam_k| h <= 2 pi / 8 for every mode (one step of the march at ``ppp >= 8``).
    y is expanded once about the midpoint (``ct`` (NTAYLOR,) receiving the
    coefficients), each mode to as many terms as ``r_k^n / n! < 1e-17`` needs,
    ``r_k = |lam_k| h / 2`` (13 for the fastest mode at 12 points per period);
    each Newton step is then a polynomial evaluation of y, y' and y'' of the
    fastest mode's degree.
    """
    best, tb = abs(ya), a
    if abs(yb) > best:
        best, tb = abs(yb), a + h
    if da * db > 0.0:
        return best, tb
    half = 0.5 * h
    nt = int(zr[TAYLOR, 0])
    for n in range(nt):
        ct[n] = 0.0
    ct[0] = yss
    # c_n = sum_k Re(R_k e^{lam_k (a + h)} P_kn), P_kn = w_k e^{-lam_k h / 2} lam_k^n / n!
    # (rows TAYLOR.. of zc, from _ladder): independent products, no chain of
    # complex multiplications per refinement
    for n in range(nt):
        s = ct[n]
        for k in range(lam.shape[0]):
            p = zc[TAYLOR + n, k]
            z = zc[0, k]
            s += z.real * p.real - z.imag * p.imag
        ct[n] = s
    lo, hi = 0.0, h
    dlo = da
    # first guess: the root nearest the midpoint of the quadratic model c_1 + 2 c_2 u
    # + 3 c_3 u^2 of y'; the secant of y' (then the midpoint) if it has none in the step
    c3 = ct[3] if nt > 3 else 0.0
    c2 = ct[2] if nt > 2 else 0.0
    c1 = ct[1] if nt > 1 else 0.0
    x = -1.0
    disc = 4.0 * c2 * c2 - 12.0 * c3 * c1
    if disc >= 0.0:
        q = -(c2 + 0.5 * math.copysign(math.sqrt(disc), c2))
        if q != 0.0:
            x = half + c1 / q
    if not (lo < x < hi):
        x = h * (da / (da - db)) if da != db else half
        if not (lo < x < hi):
            x = half
    # Newton's error after a step st is |y''' / (2 y'')| st^2 to leading order, and
    # |y'''| <= M3 on the step (the modal envelope's bound): stop when M3 st^2 / (2 |y''|)
    # is below 1e-10 h (t_peak to 1e-10 of a grid step) and |st| <= 1e-4 h, so that the
    # peak's value from the cubic Taylor series about x is exact to (|lam| st)^4 / 24
    # < 4e-19 of the envelope (|lam| h <= 2 pi / 8)
    M3 = 0.0
    for k in range(lam.shape[0]):
        M3 += zr[0, k] * zr[TAYLOR + 1, k]
    tol2 = 2e-10 * h
    small = 1e-4 * h
    v = -1.0
    for _ in range(100):
        u = x - half
        y = ct[nt - 1]
        d = 0.0
        d2 = 0.0
        d3 = 0.0
        for n in range(nt - 2, -1, -1):
            d3 = d3 * u + d2
            d2 = d2 * u + d
            d = d * u + y
            y = y * u + ct[n]
        d2 *= 2.0  # d3 is y''' / 6
        v = abs(y)
        if d == 0.0:
            break
        if (d > 0.0) == (dlo > 0.0):
            lo, dlo = x, d
        else:
            hi = x
        if d2 != 0.0:
            st = -d / d2
            xn = x + st
            if lo < xn < hi and abs(st) <= small and M3 * st * st <= tol2 * abs(d2):
                # converged: y at the new point from its Taylor series about x
                v = abs(y + st * (d + st * (0.5 * d2 + st * d3)))
                x = xn
                break
        else:
            xn = 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= 1e-15 * max(1.0, abs(a + x)) or hi - lo <= 1e-15 * max(1.0, a + hi):
            break
        x = xn
    if v > best:
        best, tb = v, a + x
    return best, tb


@njit(**HELPER_NOREF)
def _envelope(lam, res, wgt, t, order):
    s = 0.0
    for k in range(lam.shape[0]):
        if wgt[k] == 0.0:
            continue
        a = wgt[k] * abs(res[k]) * math.exp(lam[k].real * t)
        if order == 2:
            a *= abs(lam[k]) ** 2
        s += a
    return s


@njit(cache=True)
def _modal_peak_grid(lam, res, wgt, yss, horizon, ppp, zc, zr):
    """The former fixed-density march (kept as the comparison path of the tests).

    (peak, t_peak, first, t_first) of |y| on [0, horizon].

    ``zc`` (2, K) complex and ``zr`` (2, K) float are scratch space, so that
    the kernel allocates nothing per signal.
    """
    K = lam.shape[0]
    fastest = 0.0
    for k in range(K):
        if wgt[k] != 0.0 and res[k] != 0.0:
            fastest = max(fastest, abs(lam[k]))
    y0 = _eval(lam, res, wgt, yss, 0.0, 0)
    if fastest == 0.0:
        return abs(y0), 0.0, abs(y0), 0.0
    dt = 2.0 * math.pi / (fastest * ppp)
    z, step = zc[0], zc[1]
    env, estep = zr[0], zr[1]  # w_k |R_k| e^{Re(lam_k) t}, advanced by recurrence
    for k in range(K):
        z[k] = res[k]
        step[k] = np.exp(lam[k] * dt)
        env[k] = wgt[k] * abs(res[k])
        estep[k] = math.exp(lam[k].real * dt)
    best, tbest = abs(y0), 0.0
    first, tfirst = -1.0, 0.0
    ym2 = 0.0
    ym1 = abs(y0)
    i = 0
    while True:
        i += 1
        t = i * dt
        s = yss
        bound = abs(yss)
        for k in range(K):
            if wgt[k] != 0.0:
                z[k] = z[k] * step[k]
                s += wgt[k] * z[k].real
                env[k] *= estep[k]
                bound += env[k]
        yi = abs(s)
        tm1 = (i - 1) * dt
        if ym1 >= yi and (i == 1 or ym1 >= ym2):  # a sampled local maximum at t - dt
            a = tm1 - dt if i > 1 else 0.0
            # the true maximum is within dt/2 of a sample, so the sample is
            # at most max|y''| dt^2 / 8 below it
            curv = _envelope(lam, res, wgt, a, 2)
            if first < 0.0 or ym1 + 0.125 * curv * dt * dt >= best:
                v, tv = _refine(lam, res, wgt, yss, a, t)
                if first < 0.0:
                    first, tfirst = v, tv
                if v > best:
                    best, tbest = v, tv
        ym2, ym1 = ym1, yi
        if yi > best:
            best, tbest = yi, t
        if t >= horizon:
            break
        if first >= 0.0 and bound < best:  # no later value can exceed the best
            break
    if first < 0.0:
        first, tfirst = best, tbest
    return best, tbest, first, tfirst


LEVELS = 30  #: step ladder: steps of 2^j dt, j < LEVELS
TAYLOR = 2 + LEVELS  #: first row of zc holding the Taylor table of _refine_taylor (_ladder)
SCRATCH = TAYLOR + NTAYLOR  #: rows of the complex and float scratch arrays of _modal_peak


@njit(cache=True, fastmath=FASTMATH_MODAL)
def _modal_peak(lam, res, wgt, yss, horizon, ppp, zc, zr, ct):
    """(peak, t_peak, first, t_first) of |y| on [0, horizon].

    Adaptive march on the grid t = i dt, dt = 1 / (ppp f_fastest), in steps
    of 2^j dt (each one complex multiply per mode, by a ladder of step
    factors built by squaring). From t = a, with M2 = sum w |R| |lam|^2
    e^{Re(lam) a} >= |y''| on [a, inf) (every mode decays):

    * a *prune* step of length h is taken when |y(a)| + |y'(a)| h + M2 h^2 / 2
      < best (no value in it can beat the best found), once the first local
      maximum is known;
    * a *monotone* step of length h <= |y'(a)| / M2 (y' keeps its sign, so
      |y| has no interior maximum);
    * otherwise one step of dt, refined by safeguarded Newton when y' changes
      sign the way of a maximum of |y| that could beat the best (curvature
      bound), as in the fixed march.

    So the cost follows the structure of the signal (a few steps per slow
    half period, and per fast period only while the fast modes are alive),
    not the ratio of the fastest frequency to the slowest decay. The march
    stops when the modal envelope proves no later value exceeds the best, or
    at the horizon. ``zc`` (SCRATCH, K) complex, ``zr`` (SCRATCH, K) and ``ct``
    (NTAYLOR,) float are scratch space, so that the kernel allocates nothing
    per signal.
    """
    K = lam.shape[0]
    fastest = 0.0
    decays = True
    for k in range(K):
        if wgt[k] != 0.0 and res[k] != 0.0:
            fastest = max(fastest, abs(lam[k]))
            if lam[k].real > 0.0:
                decays = False
    if fastest == 0.0:
        y0 = yss
        for k in range(K):
            if wgt[k] != 0.0:
                y0 += wgt[k] * res[k].real
        return abs(y0), 0.0, abs(y0), 0.0
    dt, imax, nlev = _grid(fastest, horizon, ppp)
    _ladder(lam, wgt, dt, nlev, zc, zr)
    return _march(lam, res, wgt, yss, ppp, dt, imax, nlev, decays, zc, zr, ct)


@njit(cache=True, fastmath=FASTMATH_MODAL, inline="always")
def _grid(fastest, horizon, ppp):
    """(dt, imax, nlev): grid step, horizon index and ladder levels of the march."""
    dt = 2.0 * math.pi / (fastest * ppp)
    imax = max(1, int(math.ceil(horizon / dt)))
    nlev = 1
    while nlev < LEVELS and (1 << nlev) <= imax:
        nlev += 1
    return dt, imax, nlev


@njit(**HELPER_NOREF)
def _ladder(lam, wgt, dt, nlev, zc, zr):
    """Step factors e^{lam 2^j dt} (rows 2.. of ``zc``) and e^{Re(lam) 2^j dt} (of ``zr``),
    and the Taylor table of :func:`_refine_taylor` for steps of dt.

    Rows ``TAYLOR + n`` of ``zc`` receive P_kn = w_k e^{-lam_k dt / 2} lam_k^n / n!
    for the n < n_k terms mode k needs (r_k^n / n! < 1e-17, r_k = |lam_k| dt / 2), 0
    beyond; ``zr[TAYLOR, 0]`` the largest n_k (a float); ``zr[TAYLOR + 1, k]``
    |lam_k|^3 max(1, e^{-Re(lam_k) dt}), so that sum_k zr[0, k] zr[TAYLOR + 1, k]
    bounds |y'''| over the grid step that ends where ``zr[0]`` holds the envelope.
    """
    h2 = 0.25 * dt * dt
    ntmax = 1
    for k in range(lam.shape[0]):
        if wgt[k] == 0.0:
            for j in range(nlev):
                zc[2 + j, k] = 1.0
                zr[2 + j, k] = 1.0
            for n in range(NTAYLOR):
                zc[TAYLOR + n, k] = 0.0
            zr[TAYLOR + 1, k] = 0.0
            continue
        lk = lam[k]
        nk = _taylor_terms((lk.real * lk.real + lk.imag * lk.imag) * h2)
        ntmax = max(ntmax, nk)
        p = np.exp(lk * (-0.5 * dt)) * wgt[k]
        for n in range(NTAYLOR):
            if n < nk:
                zc[TAYLOR + n, k] = p * _INV_FACT[n]
                p = p * lk
            else:
                zc[TAYLOR + n, k] = 0.0
        st = np.exp(lk * dt)
        es = math.exp(lk.real * dt)
        a2 = lk.real * lk.real + lk.imag * lk.imag
        zr[TAYLOR + 1, k] = a2 * math.sqrt(a2) * max(1.0, 1.0 / es)
        zc[2, k] = st
        zr[2, k] = es
        for j in range(1, nlev):
            st = st * st
            es = es * es
            zc[2 + j, k] = st
            zr[2 + j, k] = es
    zr[TAYLOR, 0] = ntmax


@njit(**HELPER_NOREF)
def _march(lam, res, wgt, yss, ppp, dt, imax, nlev, decays, zc, zr, ct):
    """The march of :func:`_modal_peak` given its grid and step ladder (rows 2.. of zc, zr).

    ``decays``: every mode of the signal decays (Re(lam) <= 0), which the
    step bounds need. A ladder built for a finer grid (a faster mode) is valid.
    """
    K = lam.shape[0]
    # rows 0, 1 of zc: R_k e^{lam_k t}, lam_k; of zr: w_k |R_k| e^{Re(lam_k) t}, |lam_k|^2
    # (indexed in place: a view per row would cost reference counting per call)
    y = yss
    d = 0.0
    for k in range(K):
        if wgt[k] == 0.0 or res[k] == 0.0:
            zc[0, k] = 0.0
            zr[0, k] = 0.0
            zr[1, k] = 0.0
            zc[1, k] = 0.0
            continue
        zc[0, k] = res[k]
        zc[1, k] = lam[k]
        zr[0, k] = wgt[k] * math.sqrt(res[k].real * res[k].real + res[k].imag * res[k].imag)
        zr[1, k] = lam[k].real * lam[k].real + lam[k].imag * lam[k].imag
        y += wgt[k] * res[k].real
        d += wgt[k] * (res[k] * lam[k]).real
    y0 = y
    quiet = True
    for k in range(K):
        if zr[0, k] != 0.0:
            quiet = False
    if quiet:  # no mode is excited: y is constant
        return abs(y0), 0.0, abs(y0), 0.0
    best, tbest = abs(y0), 0.0
    first, tfirst = -1.0, 0.0
    if y0 != 0.0:
        if y0 * d < 0.0:
            first, tfirst = abs(y0), 0.0
        elif d == 0.0 and y0 * _eval(lam, res, wgt, yss, 0.0, 2) < 0.0:
            first, tfirst = abs(y0), 0.0
    ayss = abs(yss)
    # a step of 2^j dt is taken when 2^j dt / 0.9 is proven safe: T = 2^j dt / 0.9 <= h,
    # tested without dividing (h_monotone = |y'| / M2, and h_prune the positive root of
    # M2 T^2 / 2 + |y'| T = best - |y|, the quadratic being increasing in T > 0)
    tunit = dt / 0.9
    # envelope bound and curvature bound at the current point, updated with each step
    M2 = 0.0
    bound = ayss
    for k in range(K):
        bound += zr[0, k]
        M2 += zr[0, k] * zr[1, k]
    i = 0
    while True:
        if first >= 0.0 and bound < best:  # no later value can exceed the best
            break
        if i >= imax:
            break
        j = -1
        if decays and M2 > 0.0:
            ad = abs(d)
            g = best - abs(y) if first >= 0.0 else 0.0  # prune only after the first maximum
            tj = tunit
            while j + 1 < nlev and (M2 * tj <= ad or tj * (ad + 0.5 * M2 * tj) <= g):
                j += 1
                tj += tj
        safe = j >= 0
        if not safe:
            j = 0
        while j > 0 and i + (1 << j) > imax:
            j -= 1
        a = i * dt
        i += 1 << j
        yn = yss
        dn = 0.0
        bound = ayss
        M2n = 0.0
        for k in range(K):
            zk = zc[0, k] * zc[2 + j, k]
            zc[0, k] = zk
            ek = zr[0, k] * zr[2 + j, k]
            zr[0, k] = ek
            bound += ek
            M2n += ek * zr[1, k]
            yn += wgt[k] * zk.real
            dn += wgt[k] * (zk * zc[1, k]).real
        t = i * dt
        if not safe:
            cand = (d > 0.0 and dn <= 0.0 and (y > 0.0 or yn > 0.0)) or (
                d < 0.0 and dn >= 0.0 and (y < 0.0 or yn < 0.0)
            )
            if cand and (first < 0.0 or max(abs(y), abs(yn)) + 0.125 * M2 * dt * dt >= best):
                if ppp >= 8:
                    v, tv = _refine_taylor(lam, wgt, yss, a, dt, y, yn, d, dn, zc, zr, ct)
                else:
                    v, tv = _refine_bracket(lam, res, wgt, yss, a, t, y, yn, d, dn)
                if first < 0.0:
                    first, tfirst = v, tv
                if v > best:
                    best, tbest = v, tv
        if abs(yn) > best:
            best, tbest = abs(yn), t
        y, d, M2 = yn, dn, M2n
    if first < 0.0:
        first, tfirst = best, tbest
    return best, tbest, first, tfirst


@njit(cache=True, fastmath=FASTMATH_MODAL)
def envelope_time(lam, res, wgt, target):
    """Time after which the modal envelope stays <= target (inf if undamped)."""
    if _envelope(lam, res, wgt, 0.0, 0) <= target:
        return 0.0
    for k in range(lam.shape[0]):
        if wgt[k] != 0.0 and res[k] != 0.0 and lam[k].real >= 0.0:
            return math.inf
    # log B is a log-sum-exp of linear functions of t: convex and decreasing,
    # so Newton on log B - log target from the left converges monotonically,
    # and fast, since log B is nearly linear once the fastest modes are gone.
    # start at the latest time any single term reaches the target: B >= that term,
    # so the root lies to the right and Newton still converges from the left
    lt = math.log(target)
    t = 0.0
    for k in range(lam.shape[0]):
        if wgt[k] != 0.0 and res[k] != 0.0:
            tk = (math.log(wgt[k] * abs(res[k])) - lt) / -lam[k].real
            if tk > t:
                t = tk
    for _ in range(200):
        B = 0.0
        dB = 0.0
        for k in range(lam.shape[0]):
            if wgt[k] != 0.0:
                a = wgt[k] * abs(res[k]) * math.exp(lam[k].real * t)
                B += a
                dB += a * lam[k].real
        tn = t - (math.log(B) - lt) * B / dB
        if abs(tn - t) <= 1e-7 * max(tn, 1e-300):
            return tn  # quadratic convergence: tn is exact to ~1e-14 relative
        t = tn
    return t


@njit(**HELPER_NOREF)
def _amplitudes(res, wgt, amp, lamp):
    """amp_k = w_k |R_k| and its logarithm (-inf for a mode that carries nothing)."""
    for k in range(res.shape[0]):
        a = 0.0
        if wgt[k] != 0.0:
            a = wgt[k] * math.sqrt(res[k].real * res[k].real + res[k].imag * res[k].imag)
        amp[k] = a
        lamp[k] = math.log(a) if a > 0.0 else -math.inf


@njit(**HELPER_NOREF)
def _envelope_time_amp(lam, amp, lamp, target):
    """:func:`envelope_time` given the modal amplitudes and their logs (:func:`_amplitudes`),
    which every envelope fraction of one signal shares."""
    B0 = 0.0
    for k in range(lam.shape[0]):
        B0 += amp[k]
    if B0 <= target:
        return 0.0
    for k in range(lam.shape[0]):
        if amp[k] > 0.0 and lam[k].real >= 0.0:
            return math.inf
    lt = math.log(target)
    t = 0.0
    for k in range(lam.shape[0]):
        if amp[k] > 0.0:
            tk = (lamp[k] - lt) / -lam[k].real
            if tk > t:
                t = tk
    for _ in range(200):
        B = 0.0
        dB = 0.0
        for k in range(lam.shape[0]):
            if amp[k] > 0.0:
                a = amp[k] * math.exp(lam[k].real * t)
                B += a
                dB += a * lam[k].real
        tn = t - (math.log(B) - lt) * B / dB
        if abs(tn - t) <= 1e-7 * max(tn, 1e-300):
            return tn
        t = tn
    return t


@njit(parallel=True, cache=True, fastmath=FASTMATH_MODAL)
def modal_stats(lam, res, wgt, yss, ps, horizon, ppp):
    """Exact peak statistics of N signals given in modal form.

    Parameters
    ----------
    lam, res : complex arrays (N, K)
        Eigenvalues and residues of each signal.
    wgt : float array (N, K)
        2 for one member of a complex-conjugate pair, 1 for a real mode, 0 to
        skip (the other member of the pair).
    yss : float array (N,)
        Steady value under the constant load.
    ps : float array (P,)
        Envelope fractions.
    horizon : float
        Upper end of the search window [s] (matters only for undamped systems).
    ppp : int
        Grid points per period of the fastest mode (>= 8).

    Returns
    -------
    out : (N, 5 + P)
        peak, t_peak, first peak, t_first, y(0), then t_p for each p.
    """
    n = lam.shape[0]
    npp = ps.shape[0]
    out = np.empty((n, 5 + npp))
    K = lam.shape[1]
    for i in prange(n):
        zc = np.empty((SCRATCH, K), np.complex128)
        zr = np.empty((SCRATCH, K))
        ct = np.empty(NTAYLOR)
        pk, tpk, fst, tfst = _modal_peak(lam[i], res[i], wgt[i], yss[i], horizon, ppp, zc, zr, ct)
        out[i, 0] = pk
        out[i, 1] = tpk
        out[i, 2] = fst
        out[i, 3] = tfst
        out[i, 4] = _eval(lam[i], res[i], wgt[i], yss[i], 0.0, 0)
        if yss[i] == 0.0:
            ptr = pk
        else:
            ptr = _modal_peak(lam[i], res[i], wgt[i], 0.0, horizon, ppp, zc, zr, ct)[0]
        for j in range(npp):
            out[i, 5 + j] = envelope_time(lam[i], res[i], wgt[i], ps[j] * ptr)
    return out
