"""Peak search of the soft-docking phase (compiled, numba).

Peaks after first contact (the normal force, the penetration, the joint loads
F_x, F_z, T_y, overall and in the first contact episode) are the larger of the
values at the step ends (:func:`_sample_point`) and the maxima inside the steps,
looked for only in a step that shows one (:func:`_step_peaks`: a rate that changes
sign across it) and located there on the pair's continuous extension (order 4,
:mod:`model._tsit5`) by two rounds of parabolic interpolation, or exactly on the free
motion by Newton steps (:func:`model._free_flight._ringing_max`). (At the step ends
alone the peak force was off by a median 1e-3 relative at rtol 1e-6, the penetration
of a grazing contact by up to all of it.)

The trackers are one vector pk (10,): F_x, F_z, T_y, the normal force, the
penetration; then the same in the first contact episode. Called by the case driver
of :mod:`model._contact_kernel`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._contact_law import rhs
from ._contact_layout import (
    NF,
    NS,
    P_DT,
    P_DX,
    P_DZ,
    P_ID,
    P_KC,
    P_KT,
    P_KX,
    P_KZ,
    P_MD,
    P_NC,
    R_DYI,
    R_F0,
    R_FNEW,
    R_Y,
    R_YI,
    R_YNEW,
    S_ACT,
    S_BEG,
    S_FN,
    S_GAP,
    S_HC,
    S_HIST,
    S_MAIN,
    S_PD,
)
from ._free_flight import _ringing_max
from ._jit import NOREF
from ._tsit5 import _dense1, _dense_weights


@njit(cache=True, inline="always", **NOREF)
def _sample_point(W, p, S, pk, isfirst, vzmin):
    """Raise the peak trackers pk[:4] (F_x, F_z, T_y, normal force) by their values at
    the current accepted point (row R_Y of W, its rhs outputs in the S_MAIN block of
    S), pk[4] by the penetration of the active features, and pk[5:9] too when
    ``isfirst``; returns the smallest closing speed so far, vzmin lowered by the
    chaser's z velocity."""
    fmax = 0.0
    for j in range(NF):
        if S[S_MAIN + S_FN + j] > fmax:
            fmax = S[S_MAIN + S_FN + j]
        if -S[S_MAIN + S_GAP + j] > pk[4] and S[S_ACT + j] > 0.0:
            pk[4] = -S[S_MAIN + S_GAP + j]
    vals = (
        abs(p[P_KX] * W[R_Y, 3] + p[P_DX] * W[R_Y, 9]),
        abs(p[P_KZ] * W[R_Y, 4] + p[P_DZ] * W[R_Y, 10]),
        abs(p[P_KT] * W[R_Y, 5] + p[P_DT] * W[R_Y, 11]),
        fmax,
    )
    for q in range(4):
        v = vals[q]
        if v > pk[q]:
            pk[q] = v
        if isfirst and v > pk[5 + q]:
            pk[5 + q] = v
    if W[R_Y, 7] < vzmin:
        vzmin = W[R_Y, 7]
    return vzmin


@njit(cache=True, **NOREF)
def _value_at(W, p, S, hh, s, kind):
    """Tracked quantity ``kind`` at s in [0, 1] of the Runge-Kutta step just
    taken, on its continuous extension: 0..2 the joint load |k q + c q'| of DoF
    x, z, theta; 3 + j the normal force of contact feature j, 3 + NF + j its
    penetration (the contact law as in the step)."""
    b = _dense_weights(s)
    if kind < 3:
        q, v = _dense1(W, hh, b, 3 + kind), _dense1(W, hh, b, 9 + kind)
        return abs(p[P_KX + kind] * q + p[P_DX + kind] * v)
    for i in range(NS):
        W[R_YI, i] = _dense1(W, hh, b, i)
    rhs(W, np.int64(R_YI), np.int64(R_DYI), p, S, np.int64(S_HIST), np.bool_(False))
    if kind < 3 + NF:
        return S[S_HIST + S_FN + kind - 3]
    return -S[S_HIST + S_GAP + kind - 3 - NF]


@njit(cache=True, **NOREF)
def _maximise(W, p, S, hh, kind, s, f0, f1):
    """Largest value of quantity ``kind`` (:func:`_value_at`) on the step just
    taken, from a first guess s of its interior maximum and its values f0, f1 at
    the step's ends: two rounds of a parabola through s and s +- d (d = 0.05,
    then 0.005 of the step) and its vertex. (One call of :func:`_value_at` in
    the code: the compilation stays short.)"""
    best = f0 if f0 > f1 else f1
    d = 0.05
    sa = sb = fa = fm = fb = 0.0
    for k in range(8):
        m = k % 4  # 0, 1, 2: s - d, s, s + d; 3: the vertex
        if m < 3:
            u = s + (m - 1) * d
            u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
        else:
            a, b = sa - s, sb - s
            da, db = fa - fm, fb - fm
            den = a * b * (a - b)
            if den == 0.0:
                break
            alpha = (da * b - db * a) / den
            beta = (db * a * a - da * b * b) / den
            if alpha < 0.0:
                x = -beta / (2.0 * alpha)
                x = a if x < a else (b if x > b else x)
            else:  # not concave: toward the larger side
                x = a if fa > fb else b
            u = s + x
        if u == 0.0:
            f = f0
        elif u == 1.0:
            f = f1
        else:
            f = _value_at(W, p, S, hh, u, kind)
        if f > best:
            best = f
        if m == 0:
            sa, fa = u, f
        elif m == 1:
            fm = f
        elif m == 2:
            sb, fb = u, f
        else:
            s = u
            d *= 0.1
    return best


@njit(cache=True, **NOREF)
def _cubic_max(v0, v1, d0, d1):
    """Interior critical point s in (0, 1) of the cubic Hermite through (v0, d0),
    (v1, d1) (values, derivatives times the step) where its |value| is largest,
    and that |value|; s = -1 when there is none."""
    a = 6.0 * (v0 - v1) + 3.0 * (d0 + d1)
    b = -6.0 * (v0 - v1) - 4.0 * d0 - 2.0 * d1
    c = d0
    sb, vb = -1.0, -1.0
    if a == 0.0:
        r1 = -c / b if b != 0.0 else -1.0
        r2 = -1.0
    else:
        disc = b * b - 4.0 * a * c
        if disc < 0.0:
            return sb, vb
        q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
        r1 = q / a
        r2 = c / q if q != 0.0 else -1.0
    for k in range(2):
        u = r1 if k == 0 else r2
        if u > 0.0 and u < 1.0:
            u2 = u * u
            v = (2 * u - 3) * u2 * (v0 - v1) + v0 + (u2 - 2 * u + 1) * u * d0 + (u - 1) * u2 * d1
            if abs(v) > vb:
                sb, vb = u, abs(v)
    return sb, vb


@njit(cache=True, inline="always", **NOREF)
def _raise(pk, k, v, isfirst):
    """pk[k] = max(pk[k], v), and pk[5 + k] too when ``isfirst``."""
    if v > pk[k]:
        pk[k] = v
    if isfirst and v > pk[5 + k]:
        pk[5 + k] = v


@njit(cache=True, **NOREF)
def _step_peaks(W, p, S, hh, free, pk, isfirst, ring):
    """Raise the peak trackers pk[:5] (F_x, F_z, T_y, normal force, penetration),
    and pk[5:] (the same in the first contact episode) when ``isfirst``, by the
    interior maxima of the step of hh just taken (rows R_Y / R_F0 and R_YNEW /
    R_FNEW of W, the rhs outputs of its ends in the S_BEG and S_MAIN blocks of S).

    A maximum is looked for only where the step shows one that could raise its
    tracker (a first estimate at least 0.9 of it; 0.95 for the loads): a joint load whose
    magnitude falls at the step's end and whose cubic Hermite (exact end values
    and rates) has an interior critical point; a penetration whose rate turns from
    positive to negative; a normal force whose rate does (its rate at an end from
    the penetration, its rate and the penetration's acceleration from the
    penetration's cubic Hermite on the step). It is then located on the step's
    continuous extension (:func:`_maximise`), or exactly on the free motion
    (:func:`_ringing_max`). The loads are not looked at in free flight when
    ``ring`` is False (the bound of the ringing from its energy is below the
    peaks)."""
    kc, nc = p[P_KC], p[P_NC]
    for q in range(3 + 2 * NF):  # the loads, the penetrations, the normal forces
        if q < 3:  # joint load |k q + c q'| of DoF q
            if not ring:
                continue
            ki, ci = p[P_KX + q], p[P_DX + q]
            L0 = ki * W[R_Y, 3 + q] + ci * W[R_Y, 9 + q]
            L1 = ki * W[R_YNEW, 3 + q] + ci * W[R_YNEW, 9 + q]
            d0 = hh * (ki * W[R_F0, 3 + q] + ci * W[R_F0, 9 + q])
            d1 = hh * (ki * W[R_FNEW, 3 + q] + ci * W[R_FNEW, 9 + q])
            tgt = 0.95 * pk[5 + q if isfirst else q]
            # first a bound of the cubic Hermite (|h10|, |h11| <= 4 / 27; mostly
            # below the peak, a branch that is well predicted), then |L| falling
            if max(abs(L0), abs(L1)) + 0.15 * (abs(d0) + abs(d1)) < tgt or not d1 * L1 < 0.0:
                continue
            s, v = _cubic_max(L0, L1, d0, d1)
            if s < 0.0 or v < tgt:
                continue
            if free:
                mi = p[P_ID] if q == 2 else p[P_MD]
                v = _ringing_max(W[R_Y, 3 + q], W[R_Y, 9 + q], ki, ci, mi, s * hh, hh)
                _raise(pk, q, v, isfirst)
                continue
            kind, slot, f0, f1 = q, q, abs(L0), abs(L1)
        else:
            j = (q - 3) % NF
            if free or not S[S_ACT + j] > 0.0:
                continue
            x0, x1 = -S[S_BEG + S_GAP + j], -S[S_MAIN + S_GAP + j]  # penetrations
            e0, e1 = S[S_BEG + S_PD + j], S[S_MAIN + S_PD + j]  # their rates
            if q < 3 + NF:  # penetration: its rate turns from positive to negative
                if not (e0 > 0.0 and e1 < 0.0):
                    continue
                s, v = _cubic_max(x0, x1, e0 * hh, e1 * hh)
                if s < 0.0:
                    s, v = 0.5, max(x0, x1)
                if v < 0.9 * pk[9 if isfirst else 4]:
                    continue
                kind, slot, f0, f1 = 3 + NF + j, 4, x0, x1
            else:
                # normal force F = k_c x^n (1 + hc x'), F' = k_c x^(n-1) (n x' (1 +
                # hc x') + x hc x''): its rate at the ends, x'' from the cubic
                # Hermite of x
                hc = S[S_HC + j]
                D = x1 - x0
                r0, r1 = e0 > 0.0, e1 < 0.0  # rising at the start, falling at the end
                q0 = q1 = 0.0
                h2 = hh * hh
                if x0 > 0.0:  # q0 = hh^2 F'(0) / (k_c x^(n-1))
                    q0 = nc * e0 * (1.0 + hc * e0) * h2 + x0 * hc * (
                        6.0 * D - hh * (4.0 * e0 + 2.0 * e1)
                    )
                    r0 = q0 > 0.0
                if x1 > 0.0:
                    q1 = nc * e1 * (1.0 + hc * e1) * h2 + x1 * hc * (
                        -6.0 * D + hh * (2.0 * e0 + 4.0 * e1)
                    )
                    r1 = q1 < 0.0
                if not (r0 and r1):
                    continue
                F0, F1 = S[S_BEG + S_FN + j], S[S_MAIN + S_FN + j]
                g0 = (
                    q0 / hh * kc * (math.sqrt(x0) if nc == 1.5 else x0 ** (nc - 1.0))
                    if x0 > 0.0
                    else 0.0
                )
                g1 = (
                    q1 / hh * kc * (math.sqrt(x1) if nc == 1.5 else x1 ** (nc - 1.0))
                    if x1 > 0.0
                    else 0.0
                )
                s, v = _cubic_max(F0, F1, g0, g1)
                if x0 > 0.0 and x1 > 0.0 and max(v, F0, F1) < 0.9 * pk[8 if isfirst else 3]:
                    continue  # in contact over the whole step, far below the peak
                if s < 0.0:
                    s, v = _cubic_max(x0, x1, e0 * hh, e1 * hh)
                    if s < 0.0:
                        s = 0.5
                kind, slot, f0, f1 = 3 + j, 3, F0, F1
        v = _maximise(W, p, S, hh, kind, s, f0, f1)
        _raise(pk, slot, v, isfirst)
