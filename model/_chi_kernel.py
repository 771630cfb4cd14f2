"""The chi-estimator of Eq. 13-16 compiled (numba): the hot path of :mod:`model.chi`.

:mod:`model.chi` wraps :func:`chi_stiffness`; its plain-numpy twin
(:func:`model.chi.stiffness_reference`) is the test oracle.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = ["chi_stiffness"]

_LN_B0 = math.log(0.0165)  #: ln of the reference width b0 = 16.5 mm of Eq. 13


@njit(cache=True, inline="always")
def _chi_row(de, di, b, t, H, er, k0x, k0z, k0t, kpsi_scale, need_psi):
    """(k_x, k_z, k_theta, k_psi) of one design: Eq. 13-16 (errata E1, E2), k_psi formula."""
    # the eight non-integer powers share the logarithms of their four bases:
    # x**a = exp(a ln x), one log per base instead of one pow per term
    lnH = math.log(H)
    lde = math.log(de)
    lb = math.log(b)
    lt = math.log(t)
    ler = math.log(er) if er > 0.0 else (-math.inf if er == 0.0 else math.nan)  # as er**a
    chix = (
        (5.298e-5 * math.exp(-3.598 * lde) + 0.528)
        * (0.262 * math.exp(33.3 * di) + 7.48e-6 * math.exp(178.1 * di))
        * math.exp(0.914 * (lb - _LN_B0))
        * (668.7 * t)
        * (3.27e-7 * math.exp(3.444 * lnH) + 0.1465)
    )
    epsx = 4.922 * er + 1.0
    chiz = (
        (3.844e6 * math.exp(-228.9 * de) + 108.1 * math.exp(-59.08 * de))
        * (0.056 * math.exp(70.86 * di) + 4.341e-6 * math.exp(235.9 * di))
        * (1.596e7 * math.exp(2.523 * lt) - 0.1985)
        * (3.438e-7 * math.exp(3.432 * lnH) + 0.145)
        * (346.7 * math.exp(0.9688 * ler) + 1.0)
    )
    chit = (
        (4.062e-6 * math.exp(-4.556 * lde) + 0.5945)
        * (0.211 * math.exp(37.28 * di) + 1.137e-4 * math.exp(158.2 * di))
        * (2197.0 * math.exp(1.872 * lb))
        * (1.688e4 * math.exp(1.545 * lt) + 0.269)
        * (1.167e-6 * math.exp(3.157 * lnH) + 0.110)
        * (19.35 * math.exp(0.9073 * ler) + 1.0)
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
