"""The chi-estimator of Eq. 13-16 compiled (numba): the hot path of :mod:`model.chi`.

:mod:`model.chi` wraps :func:`chi_stiffness`; its plain-numpy twin
(:func:`model.chi.stiffness_reference`) is the test oracle.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._vmath import vexp, vlog

__all__ = ["chi_stiffness", "CHI_BLOCK"]

_LN_B0 = math.log(0.0165)  #: ln of the reference width b0 = 16.5 mm of Eq. 13


CHI_BLOCK = 256  #: designs per vectorised chi pass (the scratch ``ws`` is (9, CHI_BLOCK))


@njit(cache=True, fastmath={"contract"}, error_model="numpy")
def _chi_block(x, i0, nb, k0x, k0z, k0t, ws):
    """(k_x, k_z, k_theta) of designs ``x[i0 : i0 + nb]`` into ``ws[6:9, :nb]`` (Eq. 13-16).

    Errata E1, E2. The rows of the designs are first transposed into
    ``ws[0:6]``, so the second loop reads contiguous arrays and, with the
    branch-free :func:`~model._vmath.vexp` / :func:`~model._vmath.vlog` and no
    zero-division checks (``error_model="numpy"``), runs in SIMD lanes. The
    eight non-integer powers share the logarithms of their five bases:
    x**a = exp(a ln x).
    """
    for j in range(nb):
        for p in range(6):
            ws[p, j] = x[i0 + j, p]
    for j in range(nb):
        de = ws[0, j]
        di = ws[1, j]
        b = ws[2, j]
        t = ws[3, j]
        H = ws[4, j]
        er = ws[5, j]
        lnH = vlog(H)
        lde = vlog(de)
        lb = vlog(b)
        lt = vlog(t)
        ler = vlog(er)  # -inf at er = 0 (exp of it is then 0, as er**a), nan below
        chix = (
            (5.298e-5 * vexp(-3.598 * lde) + 0.528)
            * (0.262 * vexp(33.3 * di) + 7.48e-6 * vexp(178.1 * di))
            * vexp(0.914 * (lb - _LN_B0))
            * (668.7 * t)
            * (3.27e-7 * vexp(3.444 * lnH) + 0.1465)
        )
        chiz = (
            (3.844e6 * vexp(-228.9 * de) + 108.1 * vexp(-59.08 * de))
            * (0.056 * vexp(70.86 * di) + 4.341e-6 * vexp(235.9 * di))
            * (1.596e7 * vexp(2.523 * lt) - 0.1985)
            * (3.438e-7 * vexp(3.432 * lnH) + 0.145)
            * (346.7 * vexp(0.9688 * ler) + 1.0)
        )
        chit = (
            (4.062e-6 * vexp(-4.556 * lde) + 0.5945)
            * (0.211 * vexp(37.28 * di) + 1.137e-4 * vexp(158.2 * di))
            * (2197.0 * vexp(1.872 * lb))
            * (1.688e4 * vexp(1.545 * lt) + 0.269)
            * (1.167e-6 * vexp(3.157 * lnH) + 0.110)
            * (19.35 * vexp(0.9073 * ler) + 1.0)
        )
        ws[6, j] = k0x * chix * (4.922 * er + 1.0)
        ws[7, j] = k0z * chiz
        ws[8, j] = k0t * chit


@njit(cache=True, inline="always")
def _kpsi(de, di, t, H, er, kpsi_scale):
    """k_psi: torsion of two annular membranes, G = E(H)/3 (Eq. 5), see chi.k_psi_membrane."""
    g = _erfinv(H / 100.0) / 3.186e-4
    G = g * g / 3.0
    epsx = 4.922 * er + 1.0
    return kpsi_scale * 8.0 * math.pi * G * t / (4.0 / (di * di) - 4.0 / (de * de)) * epsx


@njit(parallel=True, cache=True)
def chi_stiffness(x, k0x, k0z, k0t, kpsi_scale):
    """Eq. 13-16 (errata E1, E2) and the k_psi formula, fused; (N, 6) -> (N, 6).

    Compiled twin of :func:`model.chi.stiffness` (which is the plain-numpy
    reference the tests compare it with).
    """
    N = x.shape[0]
    out = np.empty((N, 6))
    nch = (N + CHI_BLOCK - 1) // CHI_BLOCK
    for ch in prange(nch):
        ws = np.empty((9, CHI_BLOCK))
        i0 = ch * CHI_BLOCK
        nb = min(CHI_BLOCK, N - i0)
        _chi_block(x, i0, nb, k0x, k0z, k0t, ws)
        for j in range(nb):
            i = i0 + j
            out[i, 0] = ws[6, j]
            out[i, 1] = ws[6, j]
            out[i, 2] = ws[7, j]
            out[i, 3] = ws[8, j]
            out[i, 4] = ws[8, j]
            out[i, 5] = _kpsi(x[i, 0], x[i, 1], x[i, 3], x[i, 4], x[i, 5], kpsi_scale)
    return out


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
