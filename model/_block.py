"""Coupled blocks of 2 or 3 DoFs, solved exactly (compiled).

The characteristic polynomial det(s^2 M + s C + K) is formed symbolically, its
roots refined by Aberth-Ehrlich from the undamped modes, and the residues of
every load and deflection taken from the adjugate (no eigen-solver); the peak
search of :mod:`model._modal` then runs on the modal form. Outputs go to the
array of :mod:`model._layout`.
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
from numba import njit

from ._layout import DAMPING, DEFLECTION, ENVELOPE, FIRST, FREQUENCY, INITIAL, PEAK, T_FIRST, T_PEAK
from ._modal import (
    FASTMATH_MODAL,
    HELPER_NOREF,
    NTAYLOR,
    SCRATCH,
    _amplitudes,
    _envelope_time_amp,
    _grid,
    _ladder,
    _march,
)

__all__ = ["block_stats"]


@njit(cache=True, fastmath=FASTMATH_MODAL, inline="always")
def _pmul(a, na, b, nb, out):
    """out[:na+nb-1] = a[:na] * b[:nb] (polynomials, low order first)."""
    for i in range(na + nb - 1):
        out[i] = 0.0
    for i in range(na):
        for j in range(nb):
            out[i + j] += a[i] * b[j]
    return na + nb - 1


@njit(**HELPER_NOREF)
def _det_poly(n, Dq, out, t1, t2):
    """Coefficients of det D(s), D_ij(s) = Dq[i, j, 0] + Dq[i, j, 1] s + Dq[i, j, 2] s^2.

    ``t1``, ``t2`` (7,) are scratch.
    """
    for i in range(2 * n + 1):
        out[i] = 0.0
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


@njit(**HELPER_NOREF)
def _undamped_mu(n, M, k, mu, Dq, cf, t1, t2):
    """Eigenvalues mu = omega^2 of K phi = mu M phi (ascending) for n = 2 or 3.

    ``Dq`` (3, 3, 3), ``cf``, ``t1``, ``t2`` (7,) are scratch.
    """
    # det(K - mu M) = sum c_i mu^i
    Dq[:] = 0.0
    for i in range(n):
        for j in range(n):
            Dq[i, j, 1] = -M[i, j]
        Dq[i, i, 0] = k[i]
    # reuse _det_poly with s -> mu, entries linear in mu
    _det_poly(n, Dq, cf, t1, t2)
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
    _sort3(mu)
    # polish each root by Newton on the cubic
    for i in range(3):
        x = mu[i]
        for _ in range(3):
            fx = ((a * x + b) * x + c) * x + d
            dfx = (3 * a * x + 2 * b) * x + c
            if dfx != 0.0:
                x -= fx / dfx
        mu[i] = x


@njit(cache=True, fastmath=FASTMATH_MODAL, inline="always")
def _sort3(v):
    """Sort v[0], v[1], v[2] ascending in place."""
    if v[1] < v[0]:
        v[0], v[1] = v[1], v[0]
    if v[2] < v[1]:
        v[1], v[2] = v[2], v[1]
        if v[1] < v[0]:
            v[0], v[1] = v[1], v[0]


@njit(cache=True, fastmath=FASTMATH_MODAL, inline="always")
def _aberth_correction(cf, deg, z, k):
    """Aberth-Ehrlich correction of root z[k] of sum cf[i] s^i against the others:
    (True, 0) when the polynomial vanishes there exactly, else (False, step) with the
    refined root z[k] - step. Reciprocals are taken as conj(w) / |w|^2."""
    zk = z[k]
    p = complex(cf[deg], 0.0)
    dp = 0j
    for i in range(deg - 1, -1, -1):
        dp = dp * zk + p
        p = p * zk + cf[i]
    if p == 0:
        return True, 0j
    ratio = p / dp
    sr = 0.0
    si = 0.0
    for m in range(deg):
        if m != k:
            w = zk - z[m]
            q = 1.0 / (w.real * w.real + w.imag * w.imag)
            sr += w.real * q
            si -= w.imag * q
    return False, ratio / (1.0 - ratio * complex(sr, si))


@njit(**HELPER_NOREF)
def _aberth(cf, deg, z):
    """Refine the deg roots z of sum cf[i] s^i in place (Aberth-Ehrlich).

    Stops when the largest relative correction is below 1e-15, or below 1e-6
    while converging superlinearly (at least with order 1.5 over the last
    sweep): Aberth's convergence is cubic, so the correction just applied
    leaves an error of order its cube. Reciprocals are taken as conj(w) / |w|^2.
    """
    prev = 1.0
    for _ in range(200):
        worst = 0.0
        for k in range(deg):
            zk = z[k]
            at_root, step = _aberth_correction(cf, deg, z, k)
            if at_root:
                continue
            zn = zk - step
            z[k] = zn
            a2 = zn.real * zn.real + zn.imag * zn.imag
            r2 = (step.real * step.real + step.imag * step.imag) / max(a2, 1e-300)
            worst = max(worst, r2)
        worst = math.sqrt(worst)
        if worst < 1e-15 or (worst < 1e-6 and worst < prev**1.5):
            break
        prev = worst


@njit(**HELPER_NOREF)
def _aberth_pairs(cf, deg, z):
    """:func:`_aberth` for roots in complex-conjugate pairs, z[2j + 1] = conj(z[2j]).

    The polynomial is real, so the Aberth correction of conj(z) is the conjugate of
    that of z: one polynomial evaluation and one correction per pair (the partner
    follows exactly), half the work of :func:`_aberth`. Returns False, leaving ``z``
    to be restarted, when a pair comes within 1e-3 of the real axis (two real
    roots, which a conjugate pair cannot reach) or does not converge in 60 sweeps.
    Same stopping rule as :func:`_aberth`.
    """
    npair = deg // 2
    prev = 1.0
    for _ in range(60):
        worst = 0.0
        for kp in range(npair):
            k = 2 * kp
            zk = z[k]
            at_root, step = _aberth_correction(cf, deg, z, k)
            if at_root:
                continue
            zn = zk - step
            a2 = zn.real * zn.real + zn.imag * zn.imag
            if zn.imag * zn.imag <= 1e-6 * a2:
                return False
            z[k] = zn
            z[k + 1] = zn.conjugate()
            r2 = (step.real * step.real + step.imag * step.imag) / max(a2, 1e-300)
            worst = max(worst, r2)
        worst = math.sqrt(worst)
        if worst < 1e-15 or (worst < 1e-6 and worst < prev**1.5):
            return True
        prev = worst
    return False


@njit(**HELPER_NOREF)
def _block_modes(n, M, k, c, q, v, lam, rq, rf, wgt, mu, Dq, Dq2, cf, cf2, t1, t2, z, A, b):
    """Eigenvalues and residues of an n-DoF block (n = 2, 3), in place.

    Q(s) = adj D(s) b(s) / det D(s), D(s) = s^2 M + s C + K,
    b(s) = M (s q0 + v0) + C q0; residue at a simple root l:
    adj D(l) b(l) / det'(l). ``Dq``, ``Dq2`` (3, 3, 3), ``cf``, ``cf2``,
    ``t1``, ``t2`` (7,), ``z`` (6,) complex, ``A`` (3, 3) and ``b`` (3,)
    complex are scratch (allocated once per thread by the caller).
    """
    deg = 2 * n
    Dq[:] = 0.0
    for i in range(n):
        for j in range(n):
            Dq[i, j, 2] = M[i, j]
        Dq[i, i, 1] = c[i]
        Dq[i, i, 0] = k[i]
    _det_poly(n, Dq, cf, t1, t2)
    _undamped_mu(n, M, k, mu, Dq2, cf2, t1, t2)
    for j in range(n):
        w = math.sqrt(max(mu[j], 1e-300))
        zeta = min(0.5 * c[j] / math.sqrt(k[j] * M[j, j]), 0.9) + 0.013 * (j + 1)
        z[2 * j] = complex(-zeta * w, w * math.sqrt(1.0 - zeta * zeta))
        z[2 * j + 1] = z[2 * j].conjugate()
    if not _aberth_pairs(cf, deg, z):  # real roots: every root on its own, from the start
        for j in range(n):
            w = math.sqrt(max(mu[j], 1e-300))
            zeta = min(0.5 * c[j] / math.sqrt(k[j] * M[j, j]), 0.9) + 0.013 * (j + 1)
            z[2 * j] = complex(-zeta * w, w * math.sqrt(1.0 - zeta * zeta))
            z[2 * j + 1] = complex(-zeta * w, -w * math.sqrt(1.0 - zeta * zeta)) * 1.0001
        _aberth(cf, deg, z)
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
        if wgt[kk] == 0.0:  # the conjugate member of a pair carries no weight: no residue
            for i in range(n):
                rq[i, kk] = 0.0
                rf[i, kk] = 0.0
            continue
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


@njit(cache=True, fastmath=FASTMATH_MODAL, inline="always")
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


def block_stats(
    M: np.ndarray,
    k: np.ndarray,
    c: np.ndarray,
    q0: np.ndarray,
    v0: np.ndarray,
    f: np.ndarray,
    cols: np.ndarray,
    ps: np.ndarray,
    horizon: float,
    ppp: int,
    out: np.ndarray,
) -> None:
    """Exact statistics of one coupled block of 2 or 3 DoFs ``cols``, in place.

    Parameters
    ----------
    M : float array (N or 1, n, n)
        Mass matrix rows [kg, kg m, kg m^2].
    k, c, q0, v0, f : float arrays (N or 1, n)
        Stiffness, damping, initial deflection and rate, constant load per DoF (SI).
    cols : int64 array (2,) or (3,)
        The block's DoFs (columns of the inputs and of ``out``).
    ps : float array (P,)
        Envelope fractions.
    horizon : float
        Peak search window [s].
    ppp : int
        Grid points per period of the fastest mode.
    out : float array (N, n, ENVELOPE + P)
        The structure of :mod:`model._layout`; the FREQUENCY column receives the
        block's undamped natural frequencies [Hz] (ascending) in the block's columns
        and DAMPING the damping ratio of the modes in the same order.

    Notes
    -----
    The compiled case loop :func:`_block_cases` (``nogil``) runs on
    ``numba.get_num_threads()`` threads, one contiguous share of the cases each
    (the calling thread takes the first), instead of a ``prange`` loop: a
    parallel kernel compiles its body again as a gufunc, with wrappers, and
    LLVM optimised and emitted the linked module of every helper once per
    layer (about a third of the block kernel's compile time).
    """
    N = out.shape[0]
    nb = cols.shape[0]
    flags = (
        1 if M.shape[0] > 1 else 0,
        1 if k.shape[0] > 1 else 0,
        1 if c.shape[0] > 1 else 0,
        1 if q0.shape[0] > 1 else 0,
        1 if v0.shape[0] > 1 else 0,
        1 if f.shape[0] > 1 else 0,
    )
    args = (M, k, c, q0, v0, f, cols, ps, float(horizon), int(ppp), out, *flags)
    args += (nb, 2 * nb, ps.shape[0])
    nth = max(1, min(numba.get_num_threads(), N // _MIN_SHARE))
    if nth == 1:
        _block_cases(0, N, *args)
        return
    cuts = [N * t // nth for t in range(nth + 1)]
    pool = _pool(nth - 1)
    jobs = [pool.submit(_block_cases, cuts[t], cuts[t + 1], *args) for t in range(1, nth)]
    _block_cases(cuts[0], cuts[1], *args)
    for j in jobs:
        j.result()


_MIN_SHARE = 16  #: cases per thread at least (fewer run in the calling thread alone)
_POOL: dict = {"pool": None, "size": 0, "pid": 0}  #: the worker threads of block_stats
_POOL_LOCK = threading.Lock()


def _pool(n: int) -> ThreadPoolExecutor:
    """A pool of at least ``n`` worker threads, created once per process (and grown)."""
    with _POOL_LOCK:
        # a forked child inherits the pool object but not its threads: make a new one
        if _POOL["size"] < n or _POOL["pid"] != os.getpid():
            if _POOL["pool"] is not None and _POOL["pid"] == os.getpid():
                _POOL["pool"].shutdown(wait=False)
            _POOL["pool"] = ThreadPoolExecutor(max_workers=n, thread_name_prefix="block_stats")
            _POOL["size"] = n
            _POOL["pid"] = os.getpid()
        return _POOL["pool"]


@njit(cache=True, fastmath=FASTMATH_MODAL, nogil=True)
def _block_cases(
    i0, i1, M, k, c, q0, v0, f, cols, ps, horizon, ppp, out, sM, sk, sc, sq, sv, sf, nb, deg, npp
):  # fmt: skip
    """Cases ``i0 <= i < i1`` of :func:`block_stats`, scratch allocated once per call.

    ``sM`` .. ``sf`` are 1 where the input has a row per case, 0 where one row
    serves all; ``nb`` the block's size, ``deg = 2 nb``, ``npp`` the number of
    envelope fractions. Runs without the GIL, so threads share the cases.
    """
    Mb = np.empty((3, 3))
    kb = np.empty(3)
    cb = np.empty(3)
    qb = np.empty(3)
    vb = np.empty(3)
    qs = np.empty(3)
    lam = np.empty(deg, np.complex128)
    rq = np.empty((3, deg), np.complex128)
    rf = np.empty((3, deg), np.complex128)
    wgt = np.empty(deg)
    mu = np.empty(3)
    zc = np.empty((SCRATCH, deg), np.complex128)
    zr = np.empty((SCRATCH, deg))
    ct = np.empty(NTAYLOR)
    lc = np.empty(deg, np.complex128)
    wc = np.empty(deg)
    rc = np.empty(deg, np.complex128)
    amp = np.empty(deg)
    lamp = np.empty(deg)
    Dq = np.empty((3, 3, 3))
    Dq2 = np.empty((3, 3, 3))
    cf = np.empty(7)
    cf2 = np.empty(7)
    t1 = np.empty(7)
    t2 = np.empty(7)
    zz = np.empty(deg, np.complex128)
    A = np.empty((3, 3), np.complex128)
    bb = np.empty(3, np.complex128)
    wn = np.empty(3)
    zt = np.empty(3)
    reals = np.empty(deg)
    for i in range(i0, i1):
        for a in range(nb):
            ca = cols[a]
            for b in range(nb):
                Mb[a, b] = M[i * sM, ca, cols[b]]
            kb[a] = k[i * sk, ca]
            cb[a] = c[i * sc, ca]
            qs[a] = f[i * sf, ca] / kb[a]
            qb[a] = q0[i * sq, ca] - qs[a]
            vb[a] = v0[i * sv, ca]
        _block_modes(
            nb, Mb, kb, cb, qb, vb, lam, rq, rf, wgt, mu, Dq, Dq2, cf, cf2, t1, t2, zz, A, bb
        )
        # the modes that carry the signals (one member of each complex pair), with their
        # weights folded into the residues; one grid and step ladder for every signal
        na = 0
        fastest = 0.0
        growth = 0.0  # 1 if a mode grows: a bool flag set in this loop would be typed as a
        # literal True at the first call of _march and compile a second copy of it
        for kk in range(deg):
            if wgt[kk] != 0.0:
                lc[na] = lam[kk]
                wc[na] = 1.0
                fastest = max(fastest, math.sqrt(lam[kk].real ** 2 + lam[kk].imag ** 2))
                if lam[kk].real > 0.0:
                    growth = 1.0
                na += 1
        decays = growth == 0.0
        lamc = lc[:na]
        wgc = wc[:na]
        resc = rc[:na]
        dt, imax, nlev = _grid(fastest, horizon, ppp)
        _ladder(lamc, wgc, dt, nlev, zc, zr)
        for a in range(nb):
            j = cols[a]
            yss = f[i * sf, j]
            # out[i, j, .] indexed in place: a view would touch the shared array's reference
            # count (an atomic on a cache line every thread writes) once per signal
            m = 0
            y0 = yss
            for kk in range(deg):
                if wgt[kk] != 0.0:
                    resc[m] = wgt[kk] * rf[a, kk]
                    y0 += resc[m].real
                    m += 1
            pk, tp, fs, tf = _march(lamc, resc, wgc, yss, ppp, dt, imax, nlev, decays, zc, zr, ct)
            out[i, j, PEAK], out[i, j, T_PEAK], out[i, j, FIRST], out[i, j, T_FIRST] = (
                pk,
                tp,
                fs,
                tf,
            )
            out[i, j, INITIAL] = y0
            ptr = pk
            if yss != 0.0:
                ptr = _march(lamc, resc, wgc, 0.0, ppp, dt, imax, nlev, decays, zc, zr, ct)[0]
            if npp > 0:
                _amplitudes(resc, wgc, amp, lamp)
                for p in range(npp):
                    out[i, j, ENVELOPE + p] = _envelope_time_amp(lamc, amp, lamp, ps[p] * ptr)
            m = 0
            for kk in range(deg):
                if wgt[kk] != 0.0:
                    resc[m] = wgt[kk] * rq[a, kk]
                    m += 1
            out[i, j, DEFLECTION] = _march(
                lamc, resc, wgc, qs[a], ppp, dt, imax, nlev, decays, zc, zr, ct
            )[0]
        # modal damping: complex pairs, or real roots paired in sorted order
        nm = 0
        nr = 0
        for kk in range(deg):
            if wgt[kk] == 2.0:
                wn[nm] = abs(lam[kk])
                zt[nm] = -lam[kk].real / abs(lam[kk])
                nm += 1
            elif wgt[kk] == 1.0:
                reals[nr] = lam[kk].real
                nr += 1
        for r in range(1, nr):  # insertion sort of the real roots
            v = reals[r]
            s = r - 1
            while s >= 0 and reals[s] > v:
                reals[s + 1] = reals[s]
                s -= 1
            reals[s + 1] = v
        for r in range(0, nr - 1, 2):
            w0 = math.sqrt(reals[r] * reals[r + 1])
            wn[nm] = w0
            zt[nm] = -(reals[r] + reals[r + 1]) / (2.0 * w0)
            nm += 1
        for r in range(1, nm):  # stable insertion sort of the modes by frequency
            v, u = wn[r], zt[r]
            s = r - 1
            while s >= 0 and wn[s] > v:
                wn[s + 1] = wn[s]
                zt[s + 1] = zt[s]
                s -= 1
            wn[s + 1] = v
            zt[s + 1] = u
        for a in range(nb):
            out[i, cols[a], FREQUENCY] = math.sqrt(max(mu[a], 0.0)) / (2.0 * math.pi)
            out[i, cols[a], DAMPING] = zt[a] if a < nm else np.nan
