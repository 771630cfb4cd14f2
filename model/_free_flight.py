"""Exact free flight of the soft-docking phase (compiled, numba).

While no contact is on, the motion is linear and is stepped exactly instead of
integrated (:func:`_free_flight`): the chaser turns at its constant rate and
moves under the thrust along its turning axis (closed-form integrals), each
drogue DoF rings on its joint spring and damper (:func:`_ringing`, the exact
damped-oscillator solution, under-, critically or over-damped). A joint load
``k q + c q'`` of a ringing DoF rings the same way; its maxima inside a step are
found exactly (:func:`_ringing_max`). The step lengths are chosen by
:mod:`model._contact_kernel`.
"""

from __future__ import annotations

import math

from numba import njit

from ._contact_layout import (
    P_DT,
    P_DX,
    P_DZ,
    P_ID,
    P_KT,
    P_KX,
    P_KZ,
    P_MC,
    P_MD,
    P_THRUST,
)


@njit(cache=True, _nrt=False)
def _ringing(q0, v0, k, c, m, h):
    """Exact free motion of a damped oscillator m q'' + c q' + k q = 0 over h:
    (q, q') from (q0, v0), under-, critically or over-damped."""
    sig = 0.5 * c / m
    w02 = k / m
    wd2 = w02 - sig * sig
    x2 = wd2 * h * h
    # EC = exp(-sig h) cos(wd h), ES = exp(-sig h) sin(wd h) / wd (and their
    # continuations through critical damping into the over-damped range)
    if abs(x2) < 1e-8:  # near critical damping: series of cos x and sin(x) / x
        ex = math.exp(-sig * h)
        EC = ex * (1.0 - 0.5 * x2 * (1.0 - x2 / 12.0))
        ES = ex * h * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0))
    elif wd2 > 0.0:
        wd = math.sqrt(wd2)
        ex = math.exp(-sig * h)
        EC = ex * math.cos(wd * h)
        ES = ex * math.sin(wd * h) / wd
    else:  # over-damped: two decaying exponentials (no overflow of cosh, sinh)
        wd = math.sqrt(-wd2)
        e1 = math.exp((wd - sig) * h)
        e2 = math.exp(-(wd + sig) * h)
        EC = 0.5 * (e1 + e2)
        ES = 0.5 * (e1 - e2) / wd
    return q0 * EC + (v0 + sig * q0) * ES, v0 * EC - (sig * v0 + w02 * q0) * ES


@njit(cache=True, _nrt=False)
def _free_flight(W, r, ro, h, p):
    """Exact motion over h from the state in row r of W into row ro while no
    contact is on: the chaser spins at its constant rate (the thrust acts at
    its CM) and moves under the thrust along its turning axis (closed-form
    integrals), each drogue DoF rings on its joint spring and damper."""
    phi0, w = W[r, 2], W[r, 8]
    c0, s0 = math.cos(phi0), math.sin(phi0)
    a = w * h
    a2 = a * a
    if abs(a) < 1e-2:  # series of the integrals below
        f1 = 1.0 - a2 / 6.0 * (1.0 - a2 / 20.0)
        f2 = a * (0.5 - a2 / 24.0 * (1.0 - a2 / 30.0))
        g1 = 0.5 - a2 / 24.0 * (1.0 - a2 / 30.0)
        g2 = a * (1.0 / 6.0 - a2 / 120.0 * (1.0 - a2 / 42.0))
    else:
        ca, sa = math.cos(a), math.sin(a)
        f1 = sa / a  # (1/h) int_0^h cos(w s) ds
        f2 = (1.0 - ca) / a  # (1/h) int_0^h sin(w s) ds
        g1 = (1.0 - ca) / a2  # (1/h^2) double integrals of the same
        g2 = (a - sa) / a2
    tm = p[P_THRUST] / p[P_MC]
    W[ro, 0] = W[r, 0] + W[r, 6] * h + tm * h * h * (s0 * g1 + c0 * g2)
    W[ro, 1] = W[r, 1] + W[r, 7] * h + tm * h * h * (c0 * g1 - s0 * g2)
    W[ro, 2] = phi0 + a
    W[ro, 6] = W[r, 6] + tm * h * (s0 * f1 + c0 * f2)
    W[ro, 7] = W[r, 7] + tm * h * (c0 * f1 - s0 * f2)
    W[ro, 8] = w
    for i in range(3):
        if i == 0:
            k, cd, m = p[P_KX], p[P_DX], p[P_MD]
        elif i == 1:
            k, cd, m = p[P_KZ], p[P_DZ], p[P_MD]
        else:
            k, cd, m = p[P_KT], p[P_DT], p[P_ID]
        W[ro, 3 + i], W[ro, 9 + i] = _ringing(W[r, 3 + i], W[r, 9 + i], k, cd, m, h)


@njit(cache=True, _nrt=False)
def _ringing_max(q0, v0, k, c, m, tau, hh):
    """|k q + c q'| at its critical point near tau in (0, hh) of the exact free
    motion of a damped oscillator from (q0, v0) (:func:`_ringing`): Newton steps on
    the load's rate (the load rings like q: L'' = -(c L' + k L) / m)."""
    done = False
    L = 0.0
    for n in range(8):
        q, v = _ringing(q0, v0, k, c, m, tau)  # one call in the code: a short compilation
        L = k * q + c * v
        if done or n == 7:
            break
        a = -L / m
        L1 = k * v + c * a
        L2 = -(c * L1 + k * L) / m
        if L2 == 0.0:
            break
        dt = L1 / L2
        tau = min(hh, max(0.0, tau - dt))
        done = abs(dt) <= 1e-9 * hh
    return abs(L)
