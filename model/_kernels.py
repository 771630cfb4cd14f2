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


@njit(cache=True, inline="always")
def _sdof_output(sigma, Delta, w, rho, P, D, yss):
    """Peak statistics of y = yss + u(t), u the free response with u(0)=P, u'(0)=D.

    ``w = sqrt(|Delta|)`` and ``rho = exp(-sigma pi / w)`` (underdamped) are
    shared by every output of one oscillator. Returns peak |y|, its time, the
    first local maximum of |y|, its time, the transient peak max|u| and beta
    (for the envelope).
    """
    beta = D + sigma * P
    E = -sigma * beta - Delta * P
    y0 = yss + P
    t1 = -1.0  # first critical point of u after t = 0 (none if < 0)
    u1 = 0.0
    u2 = 0.0
    t2 = -1.0
    if Delta > 0.0:
        # u' = e^{-sigma t} (D cos wt + E sin wt / w) = 0 at tan(wt) = -D w / E
        a, b = E, -D * w
        r = math.hypot(a, b)
        if r == 0.0:  # u is identically zero
            cphi, sphi, phi = -1.0, 0.0, math.pi
        else:
            phi = math.atan2(b, a)
            cphi, sphi = a / r, b / r
            if phi <= 0.0:
                phi += math.pi
                cphi, sphi = -cphi, -sphi
        t1 = phi / w
        u1 = math.exp(-sigma * t1) * (P * cphi + beta * sphi / w)
        t2 = t1 + math.pi / w
        u2 = -rho * u1  # the next extremum, half a period later
    elif Delta < 0.0:
        if E != 0.0:
            rr = -D * w / E
            if 0.0 < rr < 1.0:
                t1 = math.atanh(rr) / w
                u1 = _u(sigma, Delta, P, beta, t1)
    else:
        if E != 0.0 and -D / E > 0.0:
            t1 = -D / E
            u1 = _u(sigma, Delta, P, beta, t1)
    peak = abs(y0)
    tpk = 0.0
    if t1 > 0.0:
        v = abs(yss + u1)
        if v > peak:
            peak, tpk = v, t1
    if t2 > 0.0:
        v = abs(yss + u2)
        if v > peak:
            peak, tpk = v, t2
    if abs(yss) > peak:  # supremum approached as t -> infinity
        peak, tpk = abs(yss), math.inf
    # first local maximum of |y|: at t = 0 unless |y| is increasing there
    if (y0 * D > 0.0 or (y0 == 0.0 and D != 0.0)) and t1 > 0.0:
        first, tfirst = abs(yss + u1), t1
    else:
        first, tfirst = abs(y0), 0.0
    # transient peak, the reference of the envelope times (|u2| < |u1|)
    ptr = abs(P)
    if t1 > 0.0:
        ptr = max(ptr, abs(u1))
    return peak, tpk, first, tfirst, ptr, beta


@njit(cache=True, inline="always")
def _sdof_tp(sigma, Delta, P, beta, ptr, logp):
    """Time after which the envelope of u stays below p * ptr."""
    if ptr == 0.0:
        return 0.0
    if sigma <= 0.0:
        return math.inf
    if Delta > 0.0:
        A = math.sqrt(P * P + beta * beta / Delta)
        return max(0.0, (math.log(A / ptr) - logp) / sigma)
    return _bisect_envelope(sigma, Delta, P, beta, math.exp(logp) * ptr)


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


@njit(cache=True, inline="always")
def _oscillator(
    mi, ci, ki, fi, qi, vi, logps, i, j, peak, tpk, first, tfirst, env, pdef, init, fn, zeta
):
    """Closed-form statistics of one damped oscillator, written at ``[i, j]``.

    ``m q'' + c q' + k q = f`` from ``q(0) = qi``, ``q'(0) = vi``: the load
    ``k q + c q'`` (peak, first peak, their times, envelope times, initial
    value), the deflection peak, the natural frequency and damping ratio.
    """
    sigma = 0.5 * ci / mi
    wn2 = ki / mi
    Delta = wn2 - sigma * sigma
    if abs(Delta) <= _CRIT_TOL * wn2:
        Delta = 0.0
    w = math.sqrt(abs(Delta))
    rho = math.exp(-sigma * math.pi / w) if Delta > 0.0 else 0.0
    a0 = (fi - ci * vi - ki * qi) / mi
    yl0 = ki * qi + ci * vi
    P = yl0 - fi
    pk, tp, fs, tf, ptr, beta = _sdof_output(sigma, Delta, w, rho, P, ki * vi + ci * a0, fi)
    peak[i, j], tpk[i, j], first[i, j], tfirst[i, j] = pk, tp, fs, tf
    for p in range(logps.shape[0]):
        env[i, j, p] = _sdof_tp(sigma, Delta, P, beta, ptr, logps[p])
    pdef[i, j] = _sdof_output(sigma, Delta, w, rho, qi - fi / ki, vi, fi / ki)[0]
    init[i, j] = yl0
    wn = math.sqrt(wn2)
    fn[i, j] = wn / (2.0 * math.pi)
    zeta[i, j] = sigma / wn


@njit(parallel=True, cache=True)
def sdof_stats(m, c, k, q0, v0, f, cols, ps, peak, tpk, first, tfirst, env, pdef, init, fn, zeta):
    """Exact statistics of independent damped oscillators, written in place.

    Parameters
    ----------
    m, c, k, q0, v0, f : float arrays (N or 1, n)
        Mass, damping, stiffness, initial deflection and velocity and constant
        generalised load of the n DoFs of N cases; a single row is shared by
        every case (no copy is made of broadcast inputs).
    cols : int array
        The DoF columns to treat (the uncoupled ones).
    ps : float array (P,)
        Envelope fractions (e.g. 0.5, 0.1).
    peak, tpk, first, tfirst, pdef, init, fn, zeta : float arrays (N, n)
        Outputs: load peak and its time, first load peak and its time, peak
        deflection, load at t = 0, natural frequency [Hz], damping ratio.
    env : float array (N, n, P)
        Output: t_p of the load for each p.
    """
    N = peak.shape[0]
    logps = np.log(ps)
    sm = 1 if m.shape[0] > 1 else 0  # row strides: 0 for a row shared by all cases
    sc = 1 if c.shape[0] > 1 else 0
    sk = 1 if k.shape[0] > 1 else 0
    sf = 1 if f.shape[0] > 1 else 0
    sq = 1 if q0.shape[0] > 1 else 0
    sv = 1 if v0.shape[0] > 1 else 0
    for i in prange(N):
        for jj in range(cols.shape[0]):
            j = cols[jj]
            mi = m[i * sm, j]
            ci = c[i * sc, j]
            ki = k[i * sk, j]
            fi = f[i * sf, j]
            qi = q0[i * sq, j]
            vi = v0[i * sv, j]
            _oscillator(
                mi,
                ci,
                ki,
                fi,
                qi,
                vi,
                logps,
                i,
                j,
                peak,
                tpk,
                first,
                tfirst,
                env,
                pdef,
                init,
                fn,
                zeta,
            )


@njit(cache=True, inline="always")
def _sort_row(key, other, i):
    """Sort row ``i`` of ``key`` ascending in place, permuting ``other`` alike."""
    n = key.shape[1]
    for a in range(1, n):  # insertion sort: rows are short (3 or 6)
        kv, ov = key[i, a], other[i, a]
        b = a - 1
        while b >= 0 and key[i, b] > kv:
            key[i, b + 1] = key[i, b]
            other[i, b + 1] = other[i, b]
            b -= 1
        key[i, b + 1] = kv
        other[i, b + 1] = ov


@njit(parallel=True, cache=True)
def sort_rows_by(key, other):
    """Sort each row of ``key`` ascending in place, permuting ``other`` alike."""
    for i in prange(key.shape[0]):
        _sort_row(key, other, i)


@njit(cache=True, inline="always")
def _chi_row(de, di, b, t, H, er, k0x, k0z, k0t, kpsi_scale, need_psi):
    """(k_x, k_z, k_theta, k_psi) of one design: Eq. 13-16 (errata E1, E2), k_psi formula."""
    lnH = math.log(H)
    chix = (
        (5.298e-5 * de**-3.598 + 0.528)
        * (0.262 * math.exp(33.3 * di) + 7.48e-6 * math.exp(178.1 * di))
        * (b / 0.0165) ** 0.914
        * (668.7 * t)
        * (3.27e-7 * math.exp(3.444 * lnH) + 0.1465)
    )
    epsx = 4.922 * er + 1.0
    chiz = (
        (3.844e6 * math.exp(-228.9 * de) + 108.1 * math.exp(-59.08 * de))
        * (0.056 * math.exp(70.86 * di) + 4.341e-6 * math.exp(235.9 * di))
        * (1.596e7 * t**2.523 - 0.1985)
        * (3.438e-7 * math.exp(3.432 * lnH) + 0.145)
        * (346.7 * er**0.9688 + 1.0)
    )
    chit = (
        (4.062e-6 * de**-4.556 + 0.5945)
        * (0.211 * math.exp(37.28 * di) + 1.137e-4 * math.exp(158.2 * di))
        * (2197.0 * b**1.872)
        * (1.688e4 * t**1.545 + 0.269)
        * (1.167e-6 * math.exp(3.157 * lnH) + 0.110)
        * (19.35 * er**0.9073 + 1.0)
    )
    kpsi = 0.0
    if need_psi:
        # torsion of two annular membranes, G = E(H)/3 (Eq. 5), see chi.k_psi_membrane
        g = _erfinv(H / 100.0) / 3.186e-4
        G = g * g / 3.0
        kpsi = kpsi_scale * 8.0 * math.pi * G * t / (4.0 / (di * di) - 4.0 / (de * de)) * epsx
    return k0x * chix * epsx, k0z * chiz, k0t * chit, kpsi


@njit(parallel=True, cache=True)
def chi_stiffness(x, k0x, k0z, k0t, kpsi_scale):
    """Eq. 13-16 (errata E1, E2) and the k_psi formula, fused; (N, 6) -> (N, 6).

    Compiled twin of :func:`model.chi.stiffness` (which is the plain-numpy
    reference the tests compare it with).
    """
    N = x.shape[0]
    out = np.empty((N, 6))
    for i in prange(N):
        kx, kz, kt, kpsi = _chi_row(
            x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 4], x[i, 5], k0x, k0z, k0t, kpsi_scale, True
        )
        out[i, 0] = kx
        out[i, 1] = kx
        out[i, 2] = kz
        out[i, 3] = kt
        out[i, 4] = kt
        out[i, 5] = kpsi
    return out


@njit(parallel=True, cache=True)
def paper_stats(
    x,
    k0x,
    k0z,
    k0t,
    kpsi_scale,
    m,
    eta,
    q0,
    v0,
    f,
    cols,
    ps,
    peak,
    tpk,
    first,
    tfirst,
    env,
    pdef,
    init,
    fn,
    zeta,
):
    """The paper's decoupled model straight from designs, fused and in place.

    Per design: the chi-estimator (only the DoFs in ``cols``), Eq. 8 damping
    ``c = eta sqrt(k m)``, and the closed-form statistics of each DoF as in
    :func:`sdof_stats`; the frequencies of each row are then sorted (with
    their damping ratios). ``m``, ``q0``, ``v0``, ``f`` are (N or 1, 6) over
    all six DoFs; outputs are (N, len(cols)).
    """
    N = x.shape[0]
    n = cols.shape[0]
    logps = np.log(ps)
    need_psi = False
    for jj in range(n):
        if cols[jj] == 5:
            need_psi = True
    sm = 1 if m.shape[0] > 1 else 0
    sq = 1 if q0.shape[0] > 1 else 0
    sv = 1 if v0.shape[0] > 1 else 0
    sf = 1 if f.shape[0] > 1 else 0
    for i in prange(N):
        kx, kz, kt, kpsi = _chi_row(
            x[i, 0],
            x[i, 1],
            x[i, 2],
            x[i, 3],
            x[i, 4],
            x[i, 5],
            k0x,
            k0z,
            k0t,
            kpsi_scale,
            need_psi,
        )
        for jj in range(n):
            g = cols[jj]
            ki = kx if g <= 1 else (kz if g == 2 else (kt if g <= 4 else kpsi))
            mi = m[i * sm, g]
            ci = eta * math.sqrt(ki * mi)
            fi, qi, vi = f[i * sf, g], q0[i * sq, g], v0[i * sv, g]
            _oscillator(
                mi,
                ci,
                ki,
                fi,
                qi,
                vi,
                logps,
                i,
                jj,
                peak,
                tpk,
                first,
                tfirst,
                env,
                pdef,
                init,
                fn,
                zeta,
            )
        _sort_row(fn, zeta, i)  # the row's modes by frequency


@njit(cache=True)
def _erfinv(y):
    """Inverse error function on (-1, 1): Giles' approximation + two Newton steps."""
    w = -math.log((1.0 - y) * (1.0 + y))
    if w < 5.0:
        w -= 2.5
        p = 2.81022636e-08
        p = 3.43273939e-07 + p * w
        p = -3.5233877e-06 + p * w
        p = -4.39150654e-06 + p * w
        p = 0.00021858087 + p * w
        p = -0.00125372503 + p * w
        p = -0.00417768164 + p * w
        p = 0.246640727 + p * w
        p = 1.50140941 + p * w
    else:
        w = math.sqrt(w) - 3.0
        p = -0.000200214257
        p = 0.000100950558 + p * w
        p = 0.00134934322 + p * w
        p = -0.00367342844 + p * w
        p = 0.00573950773 + p * w
        p = -0.0076224613 + p * w
        p = 0.00943887047 + p * w
        p = 1.00167406 + p * w
        p = 2.83297682 + p * w
    x = p * y
    for _ in range(2):  # Newton on erf(x) - y
        x -= (math.erf(x) - y) / (2.0 / math.sqrt(math.pi) * math.exp(-x * x))
    return x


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


# --------------------------------------------------------------------------
# small coupled blocks (2 or 3 DoFs): characteristic polynomial + Aberth


@njit(cache=True, inline="always")
def _pmul(a, na, b, nb, out):
    """out[:na+nb-1] = a[:na] * b[:nb] (polynomials, low order first)."""
    for i in range(na + nb - 1):
        out[i] = 0.0
    for i in range(na):
        for j in range(nb):
            out[i + j] += a[i] * b[j]
    return na + nb - 1


@njit(cache=True)
def _det_poly(n, Dq, out):
    """Coefficients of det D(s), D_ij(s) = Dq[i, j, 0] + Dq[i, j, 1] s + Dq[i, j, 2] s^2."""
    for i in range(2 * n + 1):
        out[i] = 0.0
    t1 = np.empty(7)
    t2 = np.empty(7)
    if n == 2:
        _pmul(Dq[0, 0], 3, Dq[1, 1], 3, t1)
        _pmul(Dq[0, 1], 3, Dq[1, 0], 3, t2)
        for i in range(5):
            out[i] = t1[i] - t2[i]
        return
    perms = (
        (0, 1, 2, 1.0),
        (1, 2, 0, 1.0),
        (2, 0, 1, 1.0),
        (0, 2, 1, -1.0),
        (2, 1, 0, -1.0),
        (1, 0, 2, -1.0),
    )
    for p in perms:
        _pmul(Dq[0, p[0]], 3, Dq[1, p[1]], 3, t1)
        _pmul(t1, 5, Dq[2, p[2]], 3, t2)
        for i in range(7):
            out[i] += p[3] * t2[i]


@njit(cache=True)
def _undamped_mu(n, M, k, mu):
    """Eigenvalues mu = omega^2 of K phi = mu M phi (ascending) for n = 2 or 3."""
    # det(K - mu M) = sum c_i mu^i
    Dq = np.zeros((3, 3, 3))
    for i in range(n):
        for j in range(n):
            Dq[i, j, 1] = -M[i, j]
        Dq[i, i, 0] = k[i]
    cf = np.zeros(7)
    # reuse _det_poly with s -> mu, entries linear in mu
    _det_poly(n, Dq, cf)
    if n == 2:
        a, b, c = cf[2], cf[1], cf[0]
        disc = math.sqrt(max(b * b - 4.0 * a * c, 0.0))
        q = -0.5 * (b + math.copysign(disc, b))
        r1, r2 = q / a, c / q
        mu[0], mu[1] = min(r1, r2), max(r1, r2)
        return
    a, b, c, d = cf[3], cf[2], cf[1], cf[0]
    # depressed cubic, three real roots (symmetric-definite pencil): trigonometric form
    p = (3 * a * c - b * b) / (3 * a * a)
    q = (2 * b**3 - 9 * a * b * c + 27 * a * a * d) / (27 * a**3)
    shift = -b / (3 * a)
    if p >= 0.0:  # pragma: no cover - triple root
        for i in range(3):
            mu[i] = shift
        return
    m = 2.0 * math.sqrt(-p / 3.0)
    arg = max(-1.0, min(1.0, 3.0 * q / (p * m)))
    th = math.acos(arg) / 3.0
    for i in range(3):
        mu[i] = shift + m * math.cos(th - 2.0 * math.pi * i / 3.0)
    mu[:3] = np.sort(mu[:3])
    # polish each root by Newton on the cubic
    for i in range(3):
        x = mu[i]
        for _ in range(3):
            fx = ((a * x + b) * x + c) * x + d
            dfx = (3 * a * x + 2 * b) * x + c
            if dfx != 0.0:
                x -= fx / dfx
        mu[i] = x


@njit(cache=True)
def _aberth(cf, deg, z):
    """Refine the deg roots z of sum cf[i] s^i in place (Aberth-Ehrlich)."""
    for _ in range(200):
        worst = 0.0
        for k in range(deg):
            zk = z[k]
            p = complex(cf[deg], 0.0)
            dp = 0j
            for i in range(deg - 1, -1, -1):
                dp = dp * zk + p
                p = p * zk + cf[i]
            if p == 0:
                continue
            ratio = p / dp
            s = 0j
            for m in range(deg):
                if m != k:
                    s += 1.0 / (zk - z[m])
            step = ratio / (1.0 - ratio * s)
            z[k] = zk - step
            worst = max(worst, abs(step) / max(abs(z[k]), 1e-300))
        if worst < 1e-15:
            break


@njit(cache=True)
def _block_modes(n, M, k, c, q, v, lam, rq, rf, wgt, mu):
    """Eigenvalues and residues of an n-DoF block (n = 2, 3), in place.

    Q(s) = adj D(s) b(s) / det D(s), D(s) = s^2 M + s C + K,
    b(s) = M (s q0 + v0) + C q0; residue at a simple root l:
    adj D(l) b(l) / det'(l).
    """
    deg = 2 * n
    Dq = np.zeros((3, 3, 3))
    for i in range(n):
        for j in range(n):
            Dq[i, j, 2] = M[i, j]
        Dq[i, i, 1] = c[i]
        Dq[i, i, 0] = k[i]
    cf = np.zeros(7)
    _det_poly(n, Dq, cf)
    _undamped_mu(n, M, k, mu)
    z = np.empty(deg, np.complex128)
    for j in range(n):
        w = math.sqrt(max(mu[j], 1e-300))
        zeta = min(0.5 * c[j] / math.sqrt(k[j] * M[j, j]), 0.9) + 0.013 * (j + 1)
        z[2 * j] = complex(-zeta * w, w * math.sqrt(1.0 - zeta * zeta))
        z[2 * j + 1] = complex(-zeta * w, -w * math.sqrt(1.0 - zeta * zeta)) * 1.0001
    _aberth(cf, deg, z)
    A = np.empty((3, 3), np.complex128)
    b = np.empty(3, np.complex128)
    for kk in range(deg):
        l = z[kk]
        if abs(l.imag) <= 1e-9 * abs(l):
            l = complex(l.real, 0.0)
            wgt[kk] = 1.0
        elif l.imag > 0.0:
            wgt[kk] = 2.0
        else:
            wgt[kk] = 0.0
        lam[kk] = l
        for i in range(n):
            for j in range(n):
                A[i, j] = (Dq[i, j, 2] * l + Dq[i, j, 1]) * l + Dq[i, j, 0]
            bi = 0j
            for j in range(n):
                bi += M[i, j] * (l * q[j] + v[j])
            b[i] = bi + c[i] * q[i]
        dd = 0j
        for i in range(deg, 0, -1):
            dd = dd * l + i * cf[i]
        # adj(A) b
        for i in range(n):
            s = 0j
            for j in range(n):
                s += _cofactor(A, n, j, i) * b[j]
            rq[i, kk] = s / dd
            rf[i, kk] = (k[i] + c[i] * l) * rq[i, kk]


@njit(cache=True, inline="always")
def _cofactor(A, n, i, j):
    """Cofactor C_ij of the n x n (n = 2, 3) matrix A."""
    if n == 2:
        v = A[1 - i, 1 - j]
        return v if (i + j) % 2 == 0 else -v
    r0 = 1 if i == 0 else 0
    r1 = 2 if i != 2 else 1
    c0 = 1 if j == 0 else 0
    c1 = 2 if j != 2 else 1
    minor = A[r0, c0] * A[r1, c1] - A[r0, c1] * A[r1, c0]
    return minor if (i + j) % 2 == 0 else -minor


@njit(parallel=True, cache=True)
def block_stats(
    M,
    k,
    c,
    q0,
    v0,
    f,
    cols,
    ps,
    horizon,
    ppp,
    peak,
    tpk,
    first,
    tfirst,
    env,
    pdef,
    init,
    fn,
    zeta,
):
    """Exact statistics of one coupled block of 2 or 3 DoFs ``cols``, in place.

    Inputs are (N or 1, n, n) for M and (N or 1, n) for the rest; outputs are
    (N, n) as in :func:`sdof_stats`. ``fn`` receives the block's undamped
    natural frequencies [Hz] (ascending) in the block's columns and ``zeta``
    the damping ratio of the modes in the same order.
    """
    N = peak.shape[0]
    nb = cols.shape[0]
    deg = 2 * nb
    sM = 1 if M.shape[0] > 1 else 0
    sk = 1 if k.shape[0] > 1 else 0
    sc = 1 if c.shape[0] > 1 else 0
    sq = 1 if q0.shape[0] > 1 else 0
    sv = 1 if v0.shape[0] > 1 else 0
    sf = 1 if f.shape[0] > 1 else 0
    npp = ps.shape[0]
    for i in prange(N):
        Mb = np.empty((3, 3))
        kb = np.empty(3)
        cb = np.empty(3)
        qb = np.empty(3)
        vb = np.empty(3)
        qs = np.empty(3)
        for a in range(nb):
            ca = cols[a]
            for b in range(nb):
                Mb[a, b] = M[i * sM, ca, cols[b]]
            kb[a] = k[i * sk, ca]
            cb[a] = c[i * sc, ca]
            qs[a] = f[i * sf, ca] / kb[a]
            qb[a] = q0[i * sq, ca] - qs[a]
            vb[a] = v0[i * sv, ca]
        lam = np.empty(deg, np.complex128)
        rq = np.empty((3, deg), np.complex128)
        rf = np.empty((3, deg), np.complex128)
        wgt = np.empty(deg)
        mu = np.empty(3)
        zc = np.empty((2, deg), np.complex128)
        zr = np.empty((2, deg))
        _block_modes(nb, Mb, kb, cb, qb, vb, lam, rq, rf, wgt, mu)
        for a in range(nb):
            j = cols[a]
            yss = f[i * sf, j]
            pk, tp, fs, tf = _modal_peak(lam, rf[a], wgt, yss, horizon, ppp, zc, zr)
            peak[i, j], tpk[i, j], first[i, j], tfirst[i, j] = pk, tp, fs, tf
            init[i, j] = _eval(lam, rf[a], wgt, yss, 0.0, 0)
            ptr = pk
            if yss != 0.0:
                ptr = _modal_peak(lam, rf[a], wgt, 0.0, horizon, ppp, zc, zr)[0]
            for p in range(npp):
                env[i, j, p] = envelope_time(lam, rf[a], wgt, ps[p] * ptr)
            pdef[i, j] = _modal_peak(lam, rq[a], wgt, qs[a], horizon, ppp, zc, zr)[0]
        # modal damping: complex pairs, or real roots paired in sorted order
        wn = np.empty(3)
        zt = np.empty(3)
        nm = 0
        reals = np.empty(deg)
        nr = 0
        for kk in range(deg):
            if wgt[kk] == 2.0:
                wn[nm] = abs(lam[kk])
                zt[nm] = -lam[kk].real / abs(lam[kk])
                nm += 1
            elif wgt[kk] == 1.0:
                reals[nr] = lam[kk].real
                nr += 1
        rs = np.sort(reals[:nr])
        for r in range(0, nr - 1, 2):
            w0 = math.sqrt(rs[r] * rs[r + 1])
            wn[nm] = w0
            zt[nm] = -(rs[r] + rs[r + 1]) / (2.0 * w0)
            nm += 1
        order = np.argsort(wn[:nm])
        for a in range(nb):
            fn[i, cols[a]] = math.sqrt(max(mu[a], 0.0)) / (2.0 * math.pi)
            zeta[i, cols[a]] = zt[order[a]] if a < nm else np.nan
