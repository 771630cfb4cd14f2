"""The chi-estimator of Eq. 13-16 compiled (numba): the hot path of :mod:`model.chi`.

:mod:`model.chi` wraps :func:`chi_stiffness`; its plain-numpy twin
(:func:`model.chi.stiffness_reference`) is the test oracle.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._vmath import vexp, vlog

__all__ = ["chi_stiffness", "CHI_BLOCK", "WS_ROWS", "KX", "KZ", "KT"]

_LN_B0 = math.log(0.0165)  #: ln of the reference width b0 = 16.5 mm of Eq. 13


CHI_BLOCK = 256  #: designs per vectorised chi pass (the scratch ``ws`` is (WS_ROWS, CHI_BLOCK))
KX, KZ, KT = 30, 31, 32  #: rows of ``ws`` receiving k_x, k_z, k_theta
WS_ROWS = 33
_LOG_SRC = np.array([4, 0, 2, 3, 5])  #: rows of H, d_e, b, t, eps_r -> their logs in rows 6-10
# the 19 exponentials of Eq. 14-16 as exp(coef * (ws[src] + shift)), into rows 11-29:
# rows 0-5 hold d_e, d_i, b, t, H, eps_r and rows 6-10 ln H, ln d_e, ln b, ln t, ln eps_r
_EXP_SRC = np.array([7, 1, 1, 8, 6, 0, 0, 1, 1, 9, 6, 10, 7, 1, 1, 8, 9, 6, 10])
_EXP_COEF = np.array(
    [-3.598, 33.3, 178.1, 0.914, 3.444]  # chi_x: d_e, d_i (2), b / b0, H
    + [-228.9, -59.08, 70.86, 235.9, 2.523, 3.432, 0.9688]  # chi_z: d_e (2), d_i (2), t, H, eps_r
    + [-4.556, 37.28, 158.2, 1.872, 1.545, 3.157, 0.9073]  # chi_theta: d_e, d_i (2), b, t, H, eps_r
)
_EXP_SHIFT = np.zeros(19)
_EXP_SHIFT[3] = -_LN_B0  # (b / b0)^0.914 = exp(0.914 (ln b - ln b0))


@njit(
    cache=True,
    fastmath={"contract"},
    error_model="numpy",
    no_cpython_wrapper=True,
    no_cfunc_wrapper=True,
)
def _chi_block(x, i0, nb, k0x, k0z, k0t, ws):
    """(k_x, k_z, k_theta) of designs ``x[i0 : i0 + nb]`` into ``ws[KX:KT + 1, :nb]`` (Eq. 13-16).

    Errata E1, E2. The designs are transposed into rows 0-5 of ``ws``, then
    every logarithm and every exponential of the estimator is one loop over
    the block's designs through a single inlined branch-free
    :func:`~model._vmath.vlog` / :func:`~model._vmath.vexp` (so LLVM runs it
    in SIMD lanes, with no zero-division checks: ``error_model="numpy"``, and
    compiles one copy of each): the eight non-integer powers x**a are
    exp(a ln x) on the five shared logarithms.
    """
    for j in range(nb):
        for p in range(6):
            ws[p, j] = x[i0 + j, p]
    for q in range(5):
        src = _LOG_SRC[q]
        for j in range(nb):
            ws[6 + q, j] = vlog(ws[src, j])  # -inf at eps_r = 0 (exp of it is 0, as er**a)
    for c in range(19):
        src = _EXP_SRC[c]
        a = _EXP_COEF[c]
        sh = _EXP_SHIFT[c]
        for j in range(nb):
            ws[11 + c, j] = vexp(a * (ws[src, j] + sh))
    for j in range(nb):
        e = 11
        chix = (
            (5.298e-5 * ws[e, j] + 0.528)
            * (0.262 * ws[e + 1, j] + 7.48e-6 * ws[e + 2, j])
            * ws[e + 3, j]
            * (668.7 * ws[3, j])
            * (3.27e-7 * ws[e + 4, j] + 0.1465)
        )
        chiz = (
            (3.844e6 * ws[e + 5, j] + 108.1 * ws[e + 6, j])
            * (0.056 * ws[e + 7, j] + 4.341e-6 * ws[e + 8, j])
            * (1.596e7 * ws[e + 9, j] - 0.1985)
            * (3.438e-7 * ws[e + 10, j] + 0.145)
            * (346.7 * ws[e + 11, j] + 1.0)
        )
        chit = (
            (4.062e-6 * ws[e + 12, j] + 0.5945)
            * (0.211 * ws[e + 13, j] + 1.137e-4 * ws[e + 14, j])
            * (2197.0 * ws[e + 15, j])
            * (1.688e4 * ws[e + 16, j] + 0.269)
            * (1.167e-6 * ws[e + 17, j] + 0.110)
            * (19.35 * ws[e + 18, j] + 1.0)
        )
        ws[KX, j] = k0x * chix * (4.922 * ws[5, j] + 1.0)
        ws[KZ, j] = k0z * chiz
        ws[KT, j] = k0t * chit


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
        ws = np.empty((WS_ROWS, CHI_BLOCK))
        i0 = ch * CHI_BLOCK
        nb = min(CHI_BLOCK, N - i0)
        _chi_block(x, i0, nb, k0x, k0z, k0t, ws)
        for j in range(nb):
            i = i0 + j
            out[i, 0] = ws[KX, j]
            out[i, 1] = ws[KX, j]
            out[i, 2] = ws[KZ, j]
            out[i, 3] = ws[KT, j]
            out[i, 4] = ws[KT, j]
            out[i, 5] = _kpsi(x[i, 0], x[i, 1], x[i, 3], x[i, 4], x[i, 5], kpsi_scale)
    return out


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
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
