"""Closed-form statistics of damped single-DoF oscillators (compiled).

``m q'' + c q' + k q = f`` from ``q(0), q'(0)``: the paper's decoupled model of
Eq. 2-4 and every uncoupled DoF of the rigid-body model. Peaks are found at
the analytic critical points, so they are exact; envelope times t_p use the
amplitude envelope ``A exp(-sigma t)`` (or the exact over/critically damped
envelope). :func:`paper_stats` fuses the chi-estimator
(:mod:`model._chi_kernel`), Eq. 8 and these statistics in one pass. Outputs
go to the array described in :mod:`model._layout`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._chi_kernel import CHI_BLOCK, KT, KX, KZ, WS_ROWS, _chi_block, _kpsi
from ._layout import DAMPING, DEFLECTION, ENVELOPE, FIRST, FREQUENCY, INITIAL, PEAK, T_FIRST, T_PEAK
from ._modal import FASTMATH, HELPER
from ._vmath import vatan2, vexp, vlog

__all__ = ["sdof_stats", "paper_stats", "sort_rows"]

_CRIT_TOL = 1e-10  # |Delta| / omega_n^2 below which damping is treated as critical
_HELPER_NOREF = dict(HELPER, _nrt=False)  #: a helper that allocates nothing (model._modal)


@njit(**HELPER)
def _cs(Delta, t):
    """C(t), S(t) with C' = -Delta S, S' = C, C(0) = 1, S(0) = 0."""
    if Delta > 0.0:
        w = math.sqrt(Delta)
        return math.cos(w * t), math.sin(w * t) / w
    elif Delta < 0.0:
        kk = math.sqrt(-Delta)
        return math.cosh(kk * t), math.sinh(kk * t) / kk
    return 1.0, t


@njit(**HELPER)
def _u(sigma, Delta, P, beta, t):
    C, S = _cs(Delta, t)
    return math.exp(-sigma * t) * (P * C + beta * S)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _peaks(yss, P, D, t1, u1, t2, u2):
    """Peak statistics of y = yss + u(t) given u(0) = P, u'(0) = D and u's first two
    critical points after t = 0 (t1, u1), (t2, u2) (a time <= 0: none).

    Returns peak |y|, its time, the first local maximum of |y|, its time and the
    transient peak max|u| (|u2| < |u1|)."""
    y0 = yss + P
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
    # transient peak, the reference of the envelope times
    ptr = abs(P)
    if t1 > 0.0:
        ptr = max(ptr, abs(u1))
    return peak, tpk, first, tfirst, ptr


@njit(**HELPER)
def _sdof_output(sigma, Delta, w, rho, P, D, yss):
    """Peak statistics of y = yss + u(t), u the free response with u(0)=P, u'(0)=D.

    ``w = sqrt(|Delta|)`` and ``rho = exp(-sigma pi / w)`` (underdamped) are
    shared by every output of one oscillator. Returns peak |y|, its time, the
    first local maximum of |y|, its time, the transient peak max|u| and beta
    (for the envelope). A called helper (sdof_stats, and paper_stats where its
    SIMD pass does not apply): an inlined copy per call site took 3 x the compile time.
    """
    beta = D + sigma * P
    E = -sigma * beta - Delta * P
    t1 = -1.0  # first critical point of u after t = 0 (none if < 0)
    u1 = 0.0
    u2 = 0.0
    t2 = -1.0
    if Delta > 0.0:
        # u' = e^{-sigma t} (D cos wt + E sin wt / w) = 0 at tan(wt) = -D w / E
        a, b = E, -D * w
        r2 = a * a + b * b
        # sqrt(a^2 + b^2) unless the square under- or overflows (hypot is a slower call)
        r = math.sqrt(r2) if 1e-290 < r2 < 1e290 else math.hypot(a, b)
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
    peak, tpk, first, tfirst, ptr = _peaks(yss, P, D, t1, u1, t2, u2)
    return peak, tpk, first, tfirst, ptr, beta


@njit(**HELPER)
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


@njit(**HELPER)
def _sdof_envelope(sigma, Delta, P, beta, t):
    if Delta < 0.0:
        kk = math.sqrt(-Delta)
        r1 = 0.5 * (P + beta / kk)  # coefficient of exp((-sigma + kk) t)
        r2 = 0.5 * (P - beta / kk)
        return abs(r1) * math.exp((-sigma + kk) * t) + abs(r2) * math.exp((-sigma - kk) * t)
    return (abs(P) + abs(beta) * t) * math.exp(-sigma * t)


@njit(**HELPER)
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


KPSI = WS_ROWS  #: row of paper_stats' scratch receiving k_psi
#: rows of the scratch ``pre`` (PRE_ROWS, 2 CHI_BLOCK) of _underdamped_block: column jb holds
#: design jb's load, column nb + jb its deflection (the inputs k, m, f, q0, v0 and the
#: envelope's logarithm in the first nb columns only)
_KI, _MI, _FI, _QI, _VI = range(5)
_E, _B, _P, _BETA, _SIG, _W, _OK, _DELTA = range(5, 13)
PRE_T1, PRE_U1, PRE_LA = range(13, 16)
PRE_ROWS = 16


@njit(
    cache=True,
    fastmath={"contract"},  # not "nsz": vatan2 tells -0 from +0
    error_model="numpy",
    no_cpython_wrapper=True,
    no_cfunc_wrapper=True,
    _nrt=False,
)
def _underdamped_block(ws, kr, m, q0, v0, f, g, i0, nb, sm, sq, sv, sf, eta, pre):
    """The transcendental part of DoF ``g`` of designs ``i0 : i0 + nb`` of :func:`paper_stats`,
    in SIMD lanes: loops over the block through the branch-free
    :func:`~model._vmath.vatan2`, :func:`~model._vmath.vexp` and
    :func:`~model._vmath.vlog` (``error_model="numpy"``: no zero-division checks, so
    LLVM vectorises them; the load and the deflection in one loop of 2 nb, so each is
    inlined once). k is ``ws[kr]``, c = eta sqrt(k m) (Eq. 8).

    Writes, for an underdamped oscillator (Delta > 0), the first critical point
    t_1 > 0 of the free response u and u(t_1) (rows PRE_T1, PRE_U1: column jb the
    load, nb + jb the deflection) and ln(A / max|u|) of the load's amplitude
    envelope (PRE_LA, column jb), as :func:`_sdof_output` and :func:`_oscillator`
    compute them with libm. u(t_1) is nan where that does not apply (Delta <= 0, u
    identically zero, a square out of range): the scalar code then computes
    everything itself.
    """
    pi = math.pi
    for jb in range(nb):  # gathered into rows first, so that the SIMD loops read rows only
        i = i0 + jb
        pre[_KI, jb] = ws[kr, jb]
        pre[_MI, jb] = m[i * sm, g]
        pre[_FI, jb] = f[i * sf, g]
        pre[_QI, jb] = q0[i * sq, g]
        pre[_VI, jb] = v0[i * sv, g]
    for jb in range(nb):
        ki = pre[_KI, jb]
        mi = pre[_MI, jb]
        fi = pre[_FI, jb]
        qi = pre[_QI, jb]
        vi = pre[_VI, jb]
        ci = eta * math.sqrt(ki * mi)
        sigma = 0.5 * ci / mi
        wn2 = ki / mi
        Delta = wn2 - sigma * sigma
        ok = 1.0 if Delta > _CRIT_TOL * wn2 else 0.0
        w = math.sqrt(abs(Delta))
        a0 = (fi - ci * vi - ki * qi) / mi
        # the load: u(0) = P, u'(0) = D; u' = 0 at tan(w t) = -D w / E (as _sdof_output)
        P = ki * qi + ci * vi - fi
        D = ki * vi + ci * a0
        beta = D + sigma * P
        pre[_P, jb] = P
        pre[_BETA, jb] = beta
        pre[_E, jb] = -sigma * beta - Delta * P
        pre[_B, jb] = -D * w
        # the deflection: u(0) = q0 - f / k, u'(0) = v0
        Pd = qi - fi / ki
        betad = vi + sigma * Pd
        pre[_P, nb + jb] = Pd
        pre[_BETA, nb + jb] = betad
        pre[_E, nb + jb] = -sigma * betad - Delta * Pd
        pre[_B, nb + jb] = -vi * w
        for c in (jb, nb + jb):
            pre[_SIG, c] = sigma
            pre[_W, c] = w
            pre[_OK, c] = ok
        pre[_DELTA, jb] = Delta
    for c in range(2 * nb):
        E = pre[_E, c]
        b = pre[_B, c]
        w = pre[_W, c]
        r2 = E * E + b * b
        phi = vatan2(b, E)
        flip = phi <= 0.0
        phi = phi + pi if flip else phi
        rinv = (-1.0 if flip else 1.0) / math.sqrt(r2)
        t1 = phi / w
        u1 = vexp(-pre[_SIG, c] * t1) * (pre[_P, c] * (E * rinv) + pre[_BETA, c] * (b * rinv) / w)
        pre[PRE_T1, c] = t1
        pre[PRE_U1, c] = u1 if (pre[_OK, c] != 0.0 and 1e-290 < r2 < 1e290) else math.nan
    for jb in range(nb):
        P = pre[_P, jb]
        beta = pre[_BETA, jb]
        ptr = max(abs(P), abs(pre[PRE_U1, jb]))
        pre[PRE_LA, jb] = vlog(math.sqrt(P * P + beta * beta / pre[_DELTA, jb]) / ptr)


@njit(**_HELPER_NOREF)
def _oscillator(mi, ci, ki, fi, qi, vi, logps, out, i, j, rho_eta):
    """Closed-form statistics of one damped oscillator, written at ``out[i, j]``.

    ``m q'' + c q' + k q = f`` from ``q(0) = qi``, ``q'(0) = vi``: the load
    ``k q + c q'`` (peak, first peak, their times, envelope times, initial
    value), the deflection peak, the natural frequency and damping ratio.
    ``rho_eta`` > 0 is the decay per half period exp(-sigma pi / w) when the caller
    knows it for every oscillator (Eq. 8 damping, one loss factor: it depends on eta
    only), used when the oscillator is underdamped; 0 to compute it. A called helper
    shared by :func:`sdof_stats` and :func:`paper_stats` (where the SIMD pass does not
    apply), compiled once, without reference counting (it allocates nothing).
    """
    sigma = 0.5 * ci / mi
    wn2 = ki / mi
    Delta = wn2 - sigma * sigma
    if abs(Delta) <= _CRIT_TOL * wn2:
        Delta = 0.0
    w = math.sqrt(abs(Delta))
    rho = 0.0
    if Delta > 0.0:
        rho = rho_eta if rho_eta > 0.0 else math.exp(-sigma * math.pi / w)
    a0 = (fi - ci * vi - ki * qi) / mi
    yl0 = ki * qi + ci * vi
    P = yl0 - fi
    pk, tp, fs, tf, ptr, beta = _sdof_output(sigma, Delta, w, rho, P, ki * vi + ci * a0, fi)
    # out[i, j, .] indexed in place: a view would touch the shared array's reference
    # count (an atomic on a cache line every thread writes) once per signal
    out[i, j, PEAK], out[i, j, T_PEAK], out[i, j, FIRST], out[i, j, T_FIRST] = pk, tp, fs, tf
    if Delta > 0.0 and sigma > 0.0 and ptr != 0.0:
        # amplitude envelope A e^{-sigma t}: one logarithm for every fraction p
        lA = math.log(math.sqrt(P * P + beta * beta / Delta) / ptr)
        for p in range(logps.shape[0]):
            out[i, j, ENVELOPE + p] = max(0.0, (lA - logps[p]) / sigma)
    else:
        for p in range(logps.shape[0]):
            out[i, j, ENVELOPE + p] = _sdof_tp(sigma, Delta, P, beta, ptr, logps[p])
    out[i, j, DEFLECTION] = _sdof_output(sigma, Delta, w, rho, qi - fi / ki, vi, fi / ki)[0]
    out[i, j, INITIAL] = yl0
    wn = math.sqrt(wn2)
    out[i, j, FREQUENCY] = wn / (2.0 * math.pi)
    out[i, j, DAMPING] = sigma / wn


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _oscillator_pre(mi, ci, ki, fi, qi, vi, logps, out, i, j, rho_eta, pre, jb, nb):
    """:func:`_oscillator` given what :func:`_underdamped_block` computed in ``pre[:, jb]``.

    The underdamped oscillator's statistics from t_1, u(t_1) of the load and the
    deflection and the envelope's logarithm, with no transcendental call (inlined
    into :func:`paper_stats`); where the SIMD pass does not apply (``pre[PRE_U1, jb]``
    nan, not underdamped, no damping) :func:`_oscillator` computes everything.
    """
    sigma = 0.5 * ci / mi
    wn2 = ki / mi
    Delta = wn2 - sigma * sigma
    t1, u1 = pre[PRE_T1, jb], pre[PRE_U1, jb]
    t1d, u1d = pre[PRE_T1, nb + jb], pre[PRE_U1, nb + jb]
    lA = pre[PRE_LA, jb]
    if not (
        Delta > _CRIT_TOL * wn2 and sigma > 0.0 and u1 == u1 and u1d == u1d and abs(lA) < math.inf
    ):
        _oscillator(mi, ci, ki, fi, qi, vi, logps, out, i, j, rho_eta)
        return
    w = math.sqrt(Delta)
    rho = rho_eta if rho_eta > 0.0 else math.exp(-sigma * math.pi / w)
    half = math.pi / w  # the next extremum half a period later, rho times as large
    a0 = (fi - ci * vi - ki * qi) / mi
    yl0 = ki * qi + ci * vi
    P = yl0 - fi
    pk, tp, fs, tf, ptr = _peaks(fi, P, ki * vi + ci * a0, t1, u1, t1 + half, -rho * u1)
    out[i, j, PEAK], out[i, j, T_PEAK], out[i, j, FIRST], out[i, j, T_FIRST] = pk, tp, fs, tf
    for p in range(logps.shape[0]):  # lA: ln(A / ptr) of the same t_1, u(t_1), so ptr
        out[i, j, ENVELOPE + p] = max(0.0, (lA - logps[p]) / sigma)
    qss = fi / ki
    out[i, j, DEFLECTION] = _peaks(qss, qi - qss, vi, t1d, u1d, t1d + half, -rho * u1d)[0]
    out[i, j, INITIAL] = yl0
    wn = math.sqrt(wn2)
    out[i, j, FREQUENCY] = wn / (2.0 * math.pi)
    out[i, j, DAMPING] = sigma / wn


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def sdof_stats(m, c, k, q0, v0, f, cols, ps, out):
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
    out : float array (N, n, ENVELOPE + P)
        The output structure of :mod:`model._layout`.
    """
    N = out.shape[0]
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
            _oscillator(
                m[i * sm, j],
                c[i * sc, j],
                k[i * sk, j],
                f[i * sf, j],
                q0[i * sq, j],
                v0[i * sv, j],
                logps,
                out,
                i,
                j,
                0.0,
            )


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _sort_row(out, i):
    """Sort the modes of row ``i`` by frequency in place (damping ratios follow)."""
    n = out.shape[1]
    for a in range(1, n):  # insertion sort: rows are short (3 or 6)
        kv, ov = out[i, a, FREQUENCY], out[i, a, DAMPING]
        b = a - 1
        while b >= 0 and out[i, b, FREQUENCY] > kv:
            out[i, b + 1, FREQUENCY] = out[i, b, FREQUENCY]
            out[i, b + 1, DAMPING] = out[i, b, DAMPING]
            b -= 1
        out[i, b + 1, FREQUENCY] = kv
        out[i, b + 1, DAMPING] = ov


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def sort_rows(out):
    """Sort every case's modes by frequency in place (damping ratios follow)."""
    for i in prange(out.shape[0]):
        _sort_row(out, i)


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def paper_stats(x, k0x, k0z, k0t, kpsi_scale, m, eta, q0, v0, f, cols, ps, out):
    """The paper's decoupled model straight from designs, fused and in place.

    Per design: the chi-estimator (only the DoFs in ``cols``), Eq. 8 damping
    ``c = eta sqrt(k m)``, and the closed-form statistics of each DoF as in
    :func:`sdof_stats`; the frequencies of each row are then sorted (with
    their damping ratios). ``m``, ``q0``, ``v0``, ``f`` are (N or 1, 6) over
    all six DoFs; ``out`` is (N, len(cols), ENVELOPE + P).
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
    # c = eta sqrt(k m): sigma / w = (eta / 2) / sqrt(1 - eta^2 / 4) for every oscillator, so
    # the decay per half period is one exponential per call (far from critical damping,
    # where an oscillator's own roundings could make it critical or overdamped)
    rho_eta = 0.0
    if eta < 1.9:
        rho_eta = math.exp(-math.pi * 0.5 * eta / math.sqrt(1.0 - 0.25 * eta * eta))
    # chunks of CHI_BLOCK designs: the chi-estimator of a chunk in one vectorised pass
    # into a scratch buffer allocated once per chunk, then the oscillators design by design
    # then per DoF the underdamped oscillators' atan2, exp and log in one SIMD pass
    # (_underdamped_block) and their statistics design by design
    nch = (N + CHI_BLOCK - 1) // CHI_BLOCK
    for ch in prange(nch):
        ws = np.empty((WS_ROWS + 1, CHI_BLOCK))
        pre = np.empty((PRE_ROWS, 2 * CHI_BLOCK))
        i0 = ch * CHI_BLOCK
        nb = min(CHI_BLOCK, N - i0)
        _chi_block(x, i0, nb, k0x, k0z, k0t, ws)
        if need_psi:
            for jb in range(nb):
                i = i0 + jb
                ws[KPSI, jb] = _kpsi(x[i, 0], x[i, 1], x[i, 3], x[i, 4], x[i, 5], kpsi_scale)
        for jj in range(n):
            g = cols[jj]
            kr = KX if g <= 1 else (KZ if g == 2 else (KT if g <= 4 else KPSI))
            _underdamped_block(ws, kr, m, q0, v0, f, g, i0, nb, sm, sq, sv, sf, eta, pre)
            for jb in range(nb):
                i = i0 + jb
                ki = ws[kr, jb]
                mi = m[i * sm, g]
                ci = eta * math.sqrt(ki * mi)
                _oscillator_pre(
                    mi,
                    ci,
                    ki,
                    f[i * sf, g],
                    q0[i * sq, g],
                    v0[i * sv, g],
                    logps,
                    out,
                    i,
                    jj,
                    rho_eta,
                    pre,
                    jb,
                    nb,
                )
        for jb in range(nb):
            _sort_row(out, i0 + jb)  # the row's modes by frequency
