"""Compiled kernels of the exact transient solution.

Two kernels, both loops over independent designs compiled by numba
(``prange``, so both cores work):

* :func:`sdof_stats` -- the closed-form response of one damped single-DoF
  oscillator ``m q'' + c q' + k q = f`` (the paper's decoupled model of
  Eq. 2-4, and every uncoupled DoF of the rigid-body model). Peaks are found
  from the analytic critical points, so they are exact.
* :func:`modal_stats` -- any output written in modal form
  ``y(t) = y_ss + sum_k w_k Re(R_k exp(lambda_k t))`` (coupled DoFs of the
  rigid-body model). The signal is marched on a grid of at least ``ppp``
  points per period of its fastest mode (by exact complex recurrence, not by
  integration), every grid maximum that could beat the current best by the
  curvature bound is refined to the root of y'(t) by safeguarded Newton, and
  the march stops when the modal envelope proves no later value can exceed
  the best found (or at the horizon).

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

__all__ = ["sdof_stats", "modal_stats", "envelope_time"]

_CRIT_TOL = 1e-10  # |Delta| / omega_n^2 below which damping is treated as critical


@njit(cache=True, inline="always")
def _cs(Delta, t):
    """C(t), S(t) with C' = -Delta S, S' = C, C(0) = 1, S(0) = 0."""
    if Delta > 0.0:
        w = math.sqrt(Delta)
        return math.cos(w * t), math.sin(w * t) / w
    elif Delta < 0.0:
        kk = math.sqrt(-Delta)
        return math.cosh(kk * t), math.sinh(kk * t) / kk
    return 1.0, t


@njit(cache=True, inline="always")
def _u(sigma, Delta, P, beta, t):
    C, S = _cs(Delta, t)
    return math.exp(-sigma * t) * (P * C + beta * S)


@njit(cache=True)
def _sdof_output(sigma, Delta, P, D, yss, ps, out, o):
    """Peak statistics of y = yss + u(t), u the free response with u(0)=P, u'(0)=D.

    Writes into ``out[o:o+4+len(ps)]``: peak |y|, its time, first local max of
    |y|, its time, then t_p for each p in ``ps``.
    """
    beta = D + sigma * P
    E = -sigma * beta - Delta * P
    y0 = yss + P
    # first critical point t1 (> 0) of u, and the next one t2 (underdamped only)
    t1 = -1.0
    t2 = -1.0
    if Delta > 0.0:
        w = math.sqrt(Delta)
        phi = math.atan2(-D * w, E)
        if phi <= 0.0:
            phi += math.pi
        if phi <= 0.0:
            phi += math.pi
        t1 = phi / w
        t2 = t1 + math.pi / w
    elif Delta < 0.0:
        kk = math.sqrt(-Delta)
        if E != 0.0:
            r = -D * kk / E
            if 0.0 < r < 1.0:
                t1 = math.atanh(r) / kk
    else:
        if E != 0.0 and -D / E > 0.0:
            t1 = -D / E
    peak = abs(y0)
    tpk = 0.0
    if t1 > 0.0:
        v = abs(yss + _u(sigma, Delta, P, beta, t1))
        if v > peak:
            peak, tpk = v, t1
    if t2 > 0.0:
        v = abs(yss + _u(sigma, Delta, P, beta, t2))
        if v > peak:
            peak, tpk = v, t2
    if abs(yss) > peak:  # supremum approached as t -> infinity
        peak, tpk = abs(yss), math.inf
    # first local maximum of |y|: at t = 0 if |y| is not increasing there
    if (y0 * D > 0.0 or (y0 == 0.0 and D != 0.0)) and t1 > 0.0:
        first, tfirst = abs(yss + _u(sigma, Delta, P, beta, t1)), t1
    else:
        first, tfirst = abs(y0), 0.0
    out[o] = peak
    out[o + 1] = tpk
    out[o + 2] = first
    out[o + 3] = tfirst
    # transient peak (reference of the envelope times)
    ptr = abs(P)
    if t1 > 0.0:
        ptr = max(ptr, abs(_u(sigma, Delta, P, beta, t1)))
    if t2 > 0.0:
        ptr = max(ptr, abs(_u(sigma, Delta, P, beta, t2)))
    for j in range(len(ps)):
        target = ps[j] * ptr
        if ptr == 0.0:
            out[o + 4 + j] = 0.0
        elif sigma <= 0.0:
            out[o + 4 + j] = math.inf
        elif Delta > 0.0:
            A = math.sqrt(P * P + beta * beta / Delta)
            out[o + 4 + j] = max(0.0, math.log(A / target) / sigma)
        else:
            out[o + 4 + j] = _bisect_envelope(sigma, Delta, P, beta, target)


@njit(cache=True)
def _sdof_envelope(sigma, Delta, P, beta, t):
    if Delta < 0.0:
        kk = math.sqrt(-Delta)
        r1 = 0.5 * (P + beta / kk)  # coefficient of exp((-sigma + kk) t)
        r2 = 0.5 * (P - beta / kk)
        return abs(r1) * math.exp((-sigma + kk) * t) + abs(r2) * math.exp((-sigma - kk) * t)
    return (abs(P) + abs(beta) * t) * math.exp(-sigma * t)


@njit(cache=True)
def _bisect_envelope(sigma, Delta, P, beta, target):
    """Last time the (over/critically damped) envelope is >= target."""
    lo = 0.0
    if Delta >= 0.0 and beta != 0.0:  # critical: envelope rises up to its maximum
        lo = max(0.0, 1.0 / sigma - abs(P) / abs(beta))
    if _sdof_envelope(sigma, Delta, P, beta, lo) <= target:
        return lo
    hi = max(lo, 1.0 / sigma) + 1.0 / sigma
    while _sdof_envelope(sigma, Delta, P, beta, hi) > target:
        hi = 2.0 * hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _sdof_envelope(sigma, Delta, P, beta, mid) > target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    return 0.5 * (lo + hi)


@njit(parallel=True, cache=True)
def sdof_stats(m, c, k, q0, v0, f, ps):
    """Exact statistics of N independent damped oscillators.

    Parameters
    ----------
    m, c, k, q0, v0, f : float arrays (N,)
        Mass, damping, stiffness, initial deflection and velocity, constant
        generalised load.
    ps : float array (P,)
        Envelope fractions (e.g. 0.5, 0.1).

    Returns
    -------
    out : (N, 10 + 2 P) float array
        Load y = k q + c q' block: peak, t_peak, first peak, t_first, t_p...;
        then the deflection block (same layout); then y(0), f_n [Hz], zeta.
    """
    n = m.shape[0]
    npp = ps.shape[0]
    w = 4 + npp
    out = np.empty((n, 2 * w + 3))
    for i in prange(n):
        mi, ci, ki = m[i], c[i], k[i]
        sigma = 0.5 * ci / mi
        wn2 = ki / mi
        Delta = wn2 - sigma * sigma
        if abs(Delta) <= _CRIT_TOL * wn2:
            Delta = 0.0
        a0 = (f[i] - ci * v0[i] - ki * q0[i]) / mi
        # load y = k q + c q'
        yl0 = ki * q0[i] + ci * v0[i]
        _sdof_output(sigma, Delta, yl0 - f[i], ki * v0[i] + ci * a0, f[i], ps, out[i], 0)
        # deflection q
        _sdof_output(sigma, Delta, q0[i] - f[i] / ki, v0[i], f[i] / ki, ps, out[i], w)
        out[i, 2 * w] = yl0
        wn = math.sqrt(wn2)
        out[i, 2 * w + 1] = wn / (2.0 * math.pi)
        out[i, 2 * w + 2] = sigma / wn
    return out


# --------------------------------------------------------------------------
# generic modal form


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
        d = _eval(lam, res, wgt, yss, t, 1)
        if d == 0.0:
            break
        if (d > 0.0) == (dlo > 0.0):
            lo, dlo = t, d
        else:
            hi = t
        d2 = _eval(lam, res, wgt, yss, t, 2)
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
def _modal_peak(lam, res, wgt, yss, horizon, ppp):
    """(peak, t_peak, first, t_first) of |y| on [0, horizon]."""
    K = lam.shape[0]
    fastest = 0.0
    for k in range(K):
        if wgt[k] != 0.0 and res[k] != 0.0:
            fastest = max(fastest, abs(lam[k]))
    y0 = _eval(lam, res, wgt, yss, 0.0, 0)
    if fastest == 0.0:
        return abs(y0), 0.0, abs(y0), 0.0
    dt = 2.0 * math.pi / (fastest * ppp)
    z = np.empty(K, np.complex128)
    step = np.empty(K, np.complex128)
    for k in range(K):
        z[k] = res[k]
        step[k] = np.exp(lam[k] * dt)
    best, tbest = abs(y0), 0.0
    first, tfirst = -1.0, 0.0
    ym2 = 0.0
    ym1 = abs(y0)
    i = 0
    while True:
        i += 1
        t = i * dt
        s = yss
        for k in range(K):
            z[k] = z[k] * step[k]
            if wgt[k] != 0.0:
                s += wgt[k] * z[k].real
        yi = abs(s)
        tm1 = (i - 1) * dt
        is_max = ym1 >= yi and (i == 1 or ym1 >= ym2)
        if is_max:
            a = tm1 - dt if i > 1 else 0.0
            curv = _envelope(lam, res, wgt, a, 2)
            if first < 0.0 or ym1 + curv * dt * dt >= best:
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
        if first >= 0.0 and abs(yss) + _envelope(lam, res, wgt, t, 0) < best:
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
    # B is a positive sum of decaying exponentials: convex and decreasing, so
    # Newton from the left converges monotonically.
    t = 0.0
    for _ in range(200):
        B = _envelope(lam, res, wgt, t, 0) - target
        dB = 0.0
        for k in range(lam.shape[0]):
            if wgt[k] != 0.0:
                dB += wgt[k] * abs(res[k]) * lam[k].real * math.exp(lam[k].real * t)
        tn = t - B / dB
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
    for i in prange(n):
        pk, tpk, fst, tfst = _modal_peak(lam[i], res[i], wgt[i], yss[i], horizon, ppp)
        out[i, 0] = pk
        out[i, 1] = tpk
        out[i, 2] = fst
        out[i, 3] = tfst
        out[i, 4] = _eval(lam[i], res[i], wgt[i], yss[i], 0.0, 0)
        if yss[i] == 0.0:
            ptr = pk
        else:
            ptr = _modal_peak(lam[i], res[i], wgt[i], 0.0, horizon, ppp)[0]
        for j in range(npp):
            out[i, 5 + j] = envelope_time(lam[i], res[i], wgt[i], ps[j] * ptr)
    return out
