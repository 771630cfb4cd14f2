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


def _sdof_output_py(sigma, Delta, w, rho, P, D, yss, t1g, u1g):
    """Peak statistics of y = yss + u(t), u the free response with u(0)=P, u'(0)=D.

    ``w = sqrt(|Delta|)`` and ``rho = exp(-sigma pi / w)`` (underdamped) are
    shared by every output of one oscillator. ``t1g``, ``u1g``: the first
    critical point of u and u there when the caller has them for an
    underdamped oscillator (the SIMD pass of :func:`paper_stats`); ``u1g``
    nan to compute them here. Returns peak |y|, its time, the first local
    maximum of |y|, its time, the transient peak max|u| and beta (for the
    envelope).
    """
    beta = D + sigma * P
    E = -sigma * beta - Delta * P
    y0 = yss + P
    t1 = -1.0  # first critical point of u after t = 0 (none if < 0)
    u1 = 0.0
    u2 = 0.0
    t2 = -1.0
    if Delta > 0.0 and u1g == u1g:
        t1 = t1g
        u1 = u1g
        t2 = t1 + math.pi / w
        u2 = -rho * u1
    elif Delta > 0.0:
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


#: the same statistics twice: a compiled helper that sdof_stats calls (the rigid-body path
#: of the studies: compiled in a third of the time of an inlined copy per call site) and a
#: copy inlined into the fused paper kernel (4 % more designs per CPU second there). The
#: inlined copy is not cached on its own (it would share the helper's cache file, which is
#: named after the Python function); its code is cached within paper_stats.
_sdof_output = njit(**HELPER)(_sdof_output_py)
_sdof_output_inline = njit(fastmath=FASTMATH, inline="always")(_sdof_output_py)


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
PRE_T1, PRE_U1, PRE_T1D, PRE_U1D, PRE_LA = 0, 1, 2, 3, 4  #: rows of _underdamped_block's output
PRE_ROWS = 5


@njit(
    cache=True,
    fastmath={"contract"},  # not "nsz": vatan2 tells -0 from +0
    error_model="numpy",
    no_cpython_wrapper=True,
    no_cfunc_wrapper=True,
    _nrt=False,
)
def _underdamped_block(ws, kr, m, q0, v0, f, g, i0, nb, sm, sq, sv, sf, eta, inp, pre):
    """The transcendental part of DoF ``g`` of designs ``i0 : i0 + nb`` of :func:`paper_stats`,
    in SIMD lanes: one loop over the block through the branch-free
    :func:`~model._vmath.vatan2`, :func:`~model._vmath.vexp` and
    :func:`~model._vmath.vlog` (``error_model="numpy"``: no zero-division checks, so
    LLVM vectorises it). k is ``ws[kr]``, c = eta sqrt(k m) (Eq. 8).

    Writes, for an underdamped oscillator (Delta > 0), into ``pre[:, jb]``: the
    first critical point t_1 > 0 of the load's free response u and u(t_1)
    (rows PRE_T1, PRE_U1), the same of the deflection (PRE_T1D, PRE_U1D) and
    ln(A / max|u|) of the load's amplitude envelope (PRE_LA), as
    :func:`_sdof_output_py` and :func:`_oscillator` compute them with libm. u(t_1) is
    nan where that does not apply (Delta <= 0, u identically zero, a square out
    of range): the scalar code then computes everything itself.
    """
    pi = math.pi
    for jb in range(nb):  # gathered into rows first, so that the SIMD loop reads rows only
        i = i0 + jb
        inp[0, jb] = ws[kr, jb]
        inp[1, jb] = m[i * sm, g]
        inp[2, jb] = f[i * sf, g]
        inp[3, jb] = q0[i * sq, g]
        inp[4, jb] = v0[i * sv, g]
    for jb in range(nb):
        ki = inp[0, jb]
        mi = inp[1, jb]
        fi = inp[2, jb]
        qi = inp[3, jb]
        vi = inp[4, jb]
        ci = eta * math.sqrt(ki * mi)
        sigma = 0.5 * ci / mi
        wn2 = ki / mi
        Delta = wn2 - sigma * sigma
        ok = Delta > _CRIT_TOL * wn2
        w = math.sqrt(abs(Delta))
        a0 = (fi - ci * vi - ki * qi) / mi
        P = ki * qi + ci * vi - fi
        D = ki * vi + ci * a0
        # the load: u' = 0 at tan(w t) = -D w / E (as _sdof_output_py)
        beta = D + sigma * P
        E = -sigma * beta - Delta * P
        b = -D * w
        r2 = E * E + b * b
        phi = vatan2(b, E)
        flip = phi <= 0.0
        phi = phi + pi if flip else phi
        sgn = -1.0 if flip else 1.0
        rinv = sgn / math.sqrt(r2)
        t1 = phi / w
        u1 = vexp(-sigma * t1) * (P * (E * rinv) + beta * (b * rinv) / w)
        good = ok and 1e-290 < r2 < 1e290
        pre[PRE_T1, jb] = t1
        pre[PRE_U1, jb] = u1 if good else math.nan
        ptr = max(abs(P), abs(u1))
        pre[PRE_LA, jb] = vlog(math.sqrt(P * P + beta * beta / Delta) / ptr)
        # the deflection: u(0) = q0 - f / k, u'(0) = v0
        Pd = qi - fi / ki
        betad = vi + sigma * Pd
        Ed = -sigma * betad - Delta * Pd
        bd = -vi * w
        r2d = Ed * Ed + bd * bd
        phid = vatan2(bd, Ed)
        flipd = phid <= 0.0
        phid = phid + pi if flipd else phid
        rinvd = (-1.0 if flipd else 1.0) / math.sqrt(r2d)
        t1d = phid / w
        u1d = vexp(-sigma * t1d) * (Pd * (Ed * rinvd) + betad * (bd * rinvd) / w)
        pre[PRE_T1D, jb] = t1d
        pre[PRE_U1D, jb] = u1d if (ok and 1e-290 < r2d < 1e290) else math.nan


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _oscillator(mi, ci, ki, fi, qi, vi, logps, out, i, j, output, rho_eta, pre, jb):
    """Closed-form statistics of one damped oscillator, written at ``out[i, j]``.

    ``m q'' + c q' + k q = f`` from ``q(0) = qi``, ``q'(0) = vi``: the load
    ``k q + c q'`` (peak, first peak, their times, envelope times, initial
    value), the deflection peak, the natural frequency and damping ratio.
    ``rho_eta`` > 0 is the decay per half period exp(-sigma pi / w) when the caller
    knows it for every oscillator (Eq. 8 damping, one loss factor: it depends on eta
    only), used when the oscillator is underdamped; 0 to compute it. ``pre[:, jb]``
    holds what the SIMD pass :func:`_underdamped_block` computed for this oscillator
    (``pre[PRE_U1, jb]`` nan where it did not apply; ``pre`` of 0 columns: none).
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
    nan = math.nan
    have = pre.shape[1] > 0
    t1l, u1l, t1d, u1d, lAg = 0.0, nan, 0.0, nan, nan
    if have:
        t1l, u1l = pre[PRE_T1, jb], pre[PRE_U1, jb]
        t1d, u1d = pre[PRE_T1D, jb], pre[PRE_U1D, jb]
        lAg = pre[PRE_LA, jb]
    pk, tp, fs, tf, ptr, beta = output(sigma, Delta, w, rho, P, ki * vi + ci * a0, fi, t1l, u1l)
    # out[i, j, .] indexed in place: a view would touch the shared array's reference
    # count (an atomic on a cache line every thread writes) once per signal
    out[i, j, PEAK], out[i, j, T_PEAK], out[i, j, FIRST], out[i, j, T_FIRST] = pk, tp, fs, tf
    if Delta > 0.0 and sigma > 0.0 and ptr != 0.0:
        # amplitude envelope A e^{-sigma t}: one logarithm for every fraction p
        if u1l == u1l and abs(lAg) < math.inf:  # the SIMD pass's (same t1, u1, so same ptr)
            lA = lAg
        else:
            lA = math.log(math.sqrt(P * P + beta * beta / Delta) / ptr)
        for p in range(logps.shape[0]):
            out[i, j, ENVELOPE + p] = max(0.0, (lA - logps[p]) / sigma)
    else:
        for p in range(logps.shape[0]):
            out[i, j, ENVELOPE + p] = _sdof_tp(sigma, Delta, P, beta, ptr, logps[p])
    out[i, j, DEFLECTION] = output(sigma, Delta, w, rho, qi - fi / ki, vi, fi / ki, t1d, u1d)[0]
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
    _NO_PRE = np.empty((PRE_ROWS, 0))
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
                _sdof_output,
                0.0,
                _NO_PRE,
                0,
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
        pre = np.empty((PRE_ROWS, CHI_BLOCK))
        inp = np.empty((5, CHI_BLOCK))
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
            _underdamped_block(ws, kr, m, q0, v0, f, g, i0, nb, sm, sq, sv, sf, eta, inp, pre)
            for jb in range(nb):
                i = i0 + jb
                ki = ws[kr, jb]
                mi = m[i * sm, g]
                ci = eta * math.sqrt(ki * mi)
                _oscillator(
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
                    _sdof_output_inline,
                    rho_eta,
                    pre,
                    jb,
                )
        for jb in range(nb):
            _sort_row(out, i0 + jb)  # the row's modes by frequency
