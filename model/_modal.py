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

__all__ = ["modal_stats", "envelope_time"]


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True)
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


@njit(cache=True)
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
def _modal_peak(lam, res, wgt, yss, horizon, ppp, zc, zr):
    """(peak, t_peak, first, t_first) of |y| on [0, horizon].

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


@njit(cache=True)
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
    t = 0.0
    lt = math.log(target)
    for _ in range(200):
        B = 0.0
        dB = 0.0
        for k in range(lam.shape[0]):
            if wgt[k] != 0.0:
                a = wgt[k] * abs(res[k]) * math.exp(lam[k].real * t)
                B += a
                dB += a * lam[k].real
        tn = t - (math.log(B) - lt) * B / dB
        if abs(tn - t) <= 1e-14 * max(tn, 1e-300):
            return tn
        t = tn
    return t


@njit(parallel=True, cache=True)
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
        zc = np.empty((2, K), np.complex128)
        zr = np.empty((2, K))
        pk, tpk, fst, tfst = _modal_peak(lam[i], res[i], wgt[i], yss[i], horizon, ppp, zc, zr)
        out[i, 0] = pk
        out[i, 1] = tpk
        out[i, 2] = fst
        out[i, 3] = tfst
        out[i, 4] = _eval(lam[i], res[i], wgt[i], yss[i], 0.0, 0)
        if yss[i] == 0.0:
            ptr = pk
        else:
            ptr = _modal_peak(lam[i], res[i], wgt[i], 0.0, horizon, ppp, zc, zr)[0]
        for j in range(npp):
            out[i, 5 + j] = envelope_time(lam[i], res[i], wgt[i], ps[j] * ptr)
    return out
