"""Compiled integrator of the soft-docking (first contact to latch) phase.

One numba kernel, :func:`run_cases`, integrates N independent cases in
parallel (``prange``). Each case is the planar (x, z, theta) motion of two
rigid bodies in the joint frame of Sec. 2:

The bodies, the geometry and the contact law are in :mod:`model._contact_law`
(``rhs``), the exact free flight in :mod:`model._free_flight`, the array
layouts in :mod:`model._contact_layout` (re-exported here).

Integration: while a contact is on, Tsitouras' 5(4) pair (Ch. Tsitouras,
Comput. Math. Appl. 62 (2011) 770-775: seven stages, FSAL, smaller error
coefficients than Dormand-Prince's) with a PI step-size controller (RMS
norm; Gustafsson's, beta = 0.04, in Hairer, Norsett & Wanner's form). In
free flight (no contact on) the motion is linear and is stepped exactly
instead (:func:`_free_flight`): the chaser
turns at its constant rate and moves under the thrust along its turning axis
(closed-form integrals), each drogue DoF rings on its joint spring and damper
(exact damped-oscillator solution). Free-flight steps are ``h_max`` long;
at most a quarter radian of the drogue's fastest mode while its ringing
could still raise a joint-load peak (a bound from its energy, which only
decays), so the peak trackers resolve it; and, while the smallest gap could
close within the step (it can shrink by at most twice the drogue's amplitude
bound plus the probe's travel), no longer than it takes to close the rest
and at least one radian of that mode, so that brief contacts are still seen
by the gap checks at the step ends. The Runge-Kutta step proposal is kept
for the next contact. (Measured: the contact phase itself is accuracy-limited at
rtol 1e-6 -- its step count scales as rtol^(-1/5) -- while the explicit steps
of the free flight were held near the stability bound of the damped drogue
modes, some 500-600 rad/s on the joint alone.) Contact onset, separation and
the latch are located by re-stepping from the start of the step (exactly or
with Runge-Kutta, as the step was taken) on the earliest event function:
first guess the root of each event's cubic Hermite on the step (gaps and
penetration rates at both ends), then Newton steps with the event's rate at
the trial end (a secant for the latch) inside an Illinois bracket, to a gap
of 1 % of the absolute position tolerance; the contact law switches on at
the located onset and ``v_in`` is taken there. A contact that would begin
and end inside one step is caught from the minimum of the cubic Hermite of
its gap. Each contact episode after the first starts with the step that
suited the last onset, when it is shorter than the kept proposal.
Histories are interpolated on a uniform grid by cubic Hermite interpolation
of the Runge-Kutta steps and evaluated exactly in free flight.

Peaks after first contact (the normal force, the penetration, the joint loads
F_x, F_z, T_y, overall and in the first contact episode) are the larger of the
values at the step ends and the maxima inside the steps, looked for only in a
step that shows one (:func:`_step_peaks`: a rate that changes sign across it) and
located there on the pair's continuous extension (order 4) by two rounds
of parabolic interpolation, or exactly on the free motion by Newton steps. (At
the step ends alone the peak force was off by a median 1e-3 relative at rtol
1e-6, the penetration of a grazing contact by up to all of it.)

"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._contact_law import (
    _probe,
    _sincos_near,
    _tanh,  # noqa: F401  (reached through this module by the tests)
    energy,
    gaps,
    rhs,
)
from ._contact_layout import (
    BACKED_OUT,
    CAPTURED,
    CUT,
    H_ENERGY,
    H_FN,
    H_FX,
    H_FZ,
    H_TIPX,
    H_TIPZ,
    H_TY,
    MISSED,
    NF,
    NH,
    NR,
    NS,
    NSW,
    O_FFX,
    O_FFZ,
    O_FTY,
    O_NCONT,
    O_NLOC,
    O_NREJ,
    O_NSIM,
    O_NSTEP,
    O_OUTCOME,
    O_PEAKFN,
    O_PEN,
    O_PFX,
    O_PFZ,
    O_PTY,
    O_TEND,
    O_TFIRST,
    O_VI,
    O_VZMIN,
    P_CX,
    P_CZ,
    P_DT,
    P_DX,
    P_DZ,
    P_E,
    P_IC,
    P_ID,
    P_KC,
    P_KT,
    P_KX,
    P_KZ,
    P_LS,
    P_MC,
    P_MD,
    P_NC,
    P_RM,
    P_RR,
    P_RT,
    P_STOP2,
    P_THRUST,
    P_TIPZ,
    P_TMAX,
    P_VEPS,
    P_VINMIN,
    P_ZBACK,
    P_ZE,
    P_ZM,
    R_DYI,
    R_F0,
    R_FNEW,
    R_K2,
    R_K3,
    R_K4,
    R_K5,
    R_K6,
    R_Y,
    R_YI,
    R_YLO,
    R_YNEW,
    R_YT,
    S_ACT,
    S_BEG,
    S_FN,
    S_GAP,
    S_HC,
    S_HIST,
    S_INV,
    S_MAIN,
    S_PD,
    S_REF,
    STOPPED,
    TIMEOUT,
)
from ._free_flight import (
    _free_flight,
    _ringing_max,
)
from ._jit import NOREF

__all__ = ["run_cases", "place"]

# Tsitouras 5(4) tableau (Ch. Tsitouras, Comput. Math. Appl. 62 (2011) 770-775;
# the decimals as published, FSAL: the last row is the solution's weights)
_A21 = 0.161
_A31, _A32 = -0.008480655492356989, 0.335480655492357
_A41, _A42, _A43 = 2.8971530571054935, -6.359448489975075, 4.3622954328695815
_A51, _A52, _A53, _A54 = (
    5.325864828439257,
    -11.748883564062828,
    7.4955393428898365,
    -0.09249506636175525,
)
_A61, _A62, _A63, _A64, _A65 = (
    5.86145544294642,
    -12.92096931784711,
    8.159367898576159,
    -0.071584973281401,
    -0.028269050394068383,
)
_B1, _B2, _B3, _B4, _B5, _B6 = (
    0.09646076681806523,
    0.01,
    0.4798896504144996,
    1.379008574103742,
    -3.290069515436081,
    2.324710524099774,
)
# the error estimate: the solution's weights less the embedded order-4 ones
_E1, _E2, _E3, _E4, _E5, _E6, _E7 = (
    -0.00178001105222577714,
    -0.0008164344596567469,
    0.007880878010261995,
    -0.1447110071732629,
    0.5823571654525552,
    -0.45808210592918697,
    1.0 / 66.0,
)
# its continuous extension (order 4): stage i's weight at s in [0, 1] is
# s (R_i1 + s (R_i2 + s (R_i3 + s R_i4))), R_i1 = 1 for i = 1, else 0
_R12, _R13, _R14 = -2.763706197274826, 2.9132554618219126, -1.0530884977290216
_R22, _R23, _R24 = 0.13169999999999998, -0.2234, 0.1017
_R32, _R33, _R34 = 3.9302962368947516, -5.941033872131505, 2.490627285651253
_R42, _R43, _R44 = -12.411077166933676, 30.33818863028232, -16.548102889244902
_R52, _R53, _R54 = 37.50931341651104, -88.1789048947664, 47.37952196281928
_R62, _R63, _R64 = -27.896526289197286, 65.09189467479366, -34.87065786149661
_R72, _R73, _R74 = 1.5, -4.0, 2.5
# PI step-size control (Gustafsson; Hairer, Norsett & Wanner's DOPRI5 form):
# h_new = 0.9 h err^(-alpha) err_old^beta, alpha = 1/5 - 3/4 beta
_PI_B = 0.04
_PI_A = 0.2 - 0.75 * _PI_B


@njit(cache=True, **NOREF)
def _rk_step(W, ry, rf, ro, rfo, rs, h, p, S, sc):
    """One Tsitouras 5(4) step of h from the state in row ry of W and its
    derivative in row rf; the new state goes to row ro, its derivative to
    row rfo (rhs outputs to the S_MAIN block of S), the stages to rows
    R_K2..R_K6 with row rs as scratch. Returns the scaled RMS error norm of
    the embedded order-4 solution; ``sc`` holds per-component (absolute
    scale, relative factor)."""
    for i in range(NS):
        W[rs, i] = W[ry, i] + h * _A21 * W[rf, i]
    rhs(W, rs, np.int64(R_K2), p, S, np.int64(S_MAIN), np.bool_(False))
    for i in range(NS):
        W[rs, i] = W[ry, i] + h * (_A31 * W[rf, i] + _A32 * W[R_K2, i])
    rhs(W, rs, np.int64(R_K3), p, S, np.int64(S_MAIN), np.bool_(False))
    for i in range(NS):
        W[rs, i] = W[ry, i] + h * (_A41 * W[rf, i] + _A42 * W[R_K2, i] + _A43 * W[R_K3, i])
    rhs(W, rs, np.int64(R_K4), p, S, np.int64(S_MAIN), np.bool_(False))
    for i in range(NS):
        W[rs, i] = W[ry, i] + h * (
            _A51 * W[rf, i] + _A52 * W[R_K2, i] + _A53 * W[R_K3, i] + _A54 * W[R_K4, i]
        )
    rhs(W, rs, np.int64(R_K5), p, S, np.int64(S_MAIN), np.bool_(False))
    for i in range(NS):
        W[rs, i] = W[ry, i] + h * (
            _A61 * W[rf, i]
            + _A62 * W[R_K2, i]
            + _A63 * W[R_K3, i]
            + _A64 * W[R_K4, i]
            + _A65 * W[R_K5, i]
        )
    rhs(W, rs, np.int64(R_K6), p, S, np.int64(S_MAIN), np.bool_(False))
    for i in range(NS):
        W[ro, i] = W[ry, i] + h * (
            _B1 * W[rf, i]
            + _B2 * W[R_K2, i]
            + _B3 * W[R_K3, i]
            + _B4 * W[R_K4, i]
            + _B5 * W[R_K5, i]
            + _B6 * W[R_K6, i]
        )
    rhs(W, ro, rfo, p, S, np.int64(S_MAIN), np.bool_(True))
    err = 0.0
    for i in range(NS):
        ei = h * (
            _E1 * W[rf, i]
            + _E2 * W[R_K2, i]
            + _E3 * W[R_K3, i]
            + _E4 * W[R_K4, i]
            + _E5 * W[R_K5, i]
            + _E6 * W[R_K6, i]
            + _E7 * W[rfo, i]
        )
        s = sc[i, 0] + sc[i, 1] * max(abs(W[ry, i]), abs(W[ro, i]))
        r = ei / s
        err += r * r
    return math.sqrt(err / NS)


@njit(cache=True, **NOREF)
def _step(W, ro, rfo, rs, h, p, S, sc, free):
    """A step of h from rows R_Y / R_F0 of W into rows ro / rfo: exact
    (:func:`_free_flight`, error 0) when ``free``, else Tsitouras 5(4)."""
    if free:
        _free_flight(W, np.int64(R_Y), ro, h, p)
        rhs(W, ro, rfo, p, S, np.int64(S_MAIN), np.bool_(True))
        return 0.0
    return _rk_step(W, np.int64(R_Y), np.int64(R_F0), ro, rfo, rs, h, p, S, sc)


@njit(cache=True, inline="always", **NOREF)
def _dense_weights(s):
    """The stage weights b_1..b_7 at s in [0, 1] of the Tsitouras continuous
    extension (order 4)."""
    return (
        s * (1.0 + s * (_R12 + s * (_R13 + s * _R14))),
        s * s * (_R22 + s * (_R23 + s * _R24)),
        s * s * (_R32 + s * (_R33 + s * _R34)),
        s * s * (_R42 + s * (_R43 + s * _R44)),
        s * s * (_R52 + s * (_R53 + s * _R54)),
        s * s * (_R62 + s * (_R63 + s * _R64)),
        s * s * (_R72 + s * (_R73 + s * _R74)),
    )


@njit(cache=True, inline="always", **NOREF)
def _dense1(W, hh, b, i):
    """Component i of the state inside the Tsitouras step of hh just taken
    (rows R_Y, R_F0, the stages R_K2..R_K6, R_FNEW of W), at the point whose
    stage weights (:func:`_dense_weights`) are b."""
    return W[R_Y, i] + hh * (
        b[0] * W[R_F0, i]
        + b[1] * W[R_K2, i]
        + b[2] * W[R_K3, i]
        + b[3] * W[R_K4, i]
        + b[4] * W[R_K5, i]
        + b[5] * W[R_K6, i]
        + b[6] * W[R_FNEW, i]
    )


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


@njit(cache=True, **NOREF)
def _events(S, ev):
    """Event functions, positive once triggered, from the gaps rhs left in the
    S_MAIN block of S: onset (penetration of an inactive feature), separation
    (gap of an active one), latch. Fills ev (NF + 1,)."""
    for j in range(NF):
        g = S[S_MAIN + S_GAP + j]
        ev[j] = g if S[S_ACT + j] > 0.0 else -g
    ev[NF] = S[S_MAIN + S_GAP + NF]


@njit(cache=True, inline="always", **NOREF)
def _leading(ev0, ev1):
    """The largest event value in ``ev1`` among the events not triggered at the step's
    start (``ev0 <= 0``), and its index."""
    g = -1e300
    kk = 0
    for k in range(NF + 1):
        if ev0[k] <= 0.0 and ev1[k] > g:
            g = ev1[k]
            kk = k
    return g, kk


@njit(cache=True, **NOREF)
def _locate(W, p, S, sc, ev0, ev1, pd0, h_hi, hh, free, gtol):
    """Locate the earliest event in the step of h_hi from row R_Y of W (its
    events ev0, pd0 at the start, ev1 and the rates in S at the end): the
    step to it ends in rows R_YNEW / R_FNEW, S and ev1 hold its outputs.
    Returns its length and the number of trial steps."""
    nloc = 0
    # Locate the earliest event: G(h) = max over the candidate events
    # (those not triggered at the start) of the step of h from y, G(0) <= 0
    # < G(h_hi). First guess: the root of each triggered event's cubic
    # Hermite on the step (Newton from the linear guess; its rates are the
    # penetration rates rhs left in S), the earliest one; then Newton steps
    # on the re-stepped G with the event's rate at the trial end (secant for
    # the latch), aimed at the middle of the accepted 0 < G < gtol, inside
    # the bracket, falling back to Illinois and bisection.
    lo, hi = 0.0, h_hi
    glo = -1e300
    for k in range(NF + 1):
        if ev0[k] <= 0.0 and ev0[k] > glo:
            glo = ev0[k]
    ghi, kp = _leading(ev0, ev1)
    hp, gp = hi, ghi  # the previous trial and its leading event (for the secant)
    hm = hi
    for k in range(NF + 1):
        if not (ev0[k] <= 0.0 and ev1[k] > 0.0):
            continue
        e0, e1 = ev0[k], ev1[k]
        u = -e0 / (e1 - e0)
        if k < NF:  # Newton on the cubic Hermite from the linear guess
            sg = h_hi if S[S_ACT + k] == 0.0 else -h_hi  # event = -gap at onset
            d0, d1 = sg * pd0[k], sg * S[S_MAIN + S_PD + k]
            for _n in range(4):
                u2 = u * u
                f = (2 * u - 3) * u2 * (e0 - e1) + e0 + (u2 - 2 * u + 1) * u * d0
                f += (u - 1) * u2 * d1
                df = 6 * (u - 1) * u * (e0 - e1) + (3 * u2 - 4 * u + 1) * d0
                df += (3 * u - 2) * u * d1
                if not df > 0.0:
                    break
                u = min(1.0, max(0.0, u - f / df))
        if u * h_hi < hm:
            hm = u * h_hi
    side = 0
    at_hi = False  # the last trial step ended at hi (its result is in row R_YT)
    for _it in range(60):
        if hi - lo <= 1e-12 + 1e-10 * hh:
            break
        if not (hm > lo and hm < hi):
            hm = hi - ghi * (hi - lo) / (ghi - glo)
            if not (hm > lo and hm < hi):
                hm = 0.5 * (lo + hi)
        nloc += 1
        _step(W, np.int64(R_YT), np.int64(R_FNEW), np.int64(R_YLO), hm, p, S, sc, free)
        _events(S, ev1)
        gm, km = _leading(ev0, ev1)
        at_hi = gm > 0.0
        if gm > 0.0:
            hi, ghi = hm, gm
            if side == 1:
                glo *= 0.5
            side = 1
            if gm < gtol:
                break
        else:
            lo, glo = hm, gm
            if side == -1:
                ghi *= 0.5
            side = -1
        # next trial: Newton on the event's rate, else the secant
        rate = 0.0
        if km < NF:
            rate = S[S_MAIN + S_PD + km] * (1.0 if S[S_ACT + km] == 0.0 else -1.0)
        elif km == kp and hp != hm:
            rate = (gm - gp) / (hm - hp)
        hp, gp, kp = hm, gm, km
        hm = hm - (gm - 0.5 * gtol) / rate if rate > 0.0 else -1.0
    hh = hi
    if at_hi:  # the step to hi is the last one taken: keep it (R_FNEW, S, ev1 are its)
        for i in range(NS):
            W[R_YNEW, i] = W[R_YT, i]
    else:
        _step(W, np.int64(R_YNEW), np.int64(R_FNEW), np.int64(R_YT), hh, p, S, sc, free)
        _events(S, ev1)
    return hh, nloc


@njit(parallel=True, cache=True)
def run_cases(params, y0, sc, h_max, episode_gap, hist_dt, hist, out, yend, vin_out):
    """Integrate every case from its start state to latch, exit or time-out.

    Parameters
    ----------
    params : (N, NP) case parameters (layout P_*).
    y0 : (N, 12) start states.
    sc : (12, 2) error scale: absolute part and relative factor per component.
    h_max : float, largest step [s].
    episode_gap : float, free flight shorter than this merges two contacts [s].
    hist_dt : float, history grid spacing [s] (hist has T points from t = 0).
    hist : (N, NH, T) history output (T may be 0), NaN after the end.
    out : (N, NO) scalar outputs (layout O_*).
    yend : (N, 12) state at the end (at latch for captured cases).
    vin_out : (N, NF) approach speed at the last onset of each feature.
    """
    N = params.shape[0]
    for c in prange(N):
        # np.int64: the loop index is signed while typing, unsigned in the parallel body
        _run_case(
            np.int64(c), params, y0, sc, h_max, episode_gap, hist_dt, hist, out, yend, vin_out
        )


@njit(cache=True)
def _run_case(c, params, y0, sc, h_max, episode_gap, hist_dt, hist, out, yend, vin_out):
    """Case c of :func:`run_cases` (its own function: the parallel loop stays
    small, which keeps the compilation short)."""
    T = hist.shape[2]
    p = params[c]
    W = np.empty((NR, NS))
    for i in range(NS):
        W[R_Y, i] = y0[c, i]
    S = np.zeros(NSW)
    S[S_INV] = 1.0 / p[P_MC]
    S[S_INV + 1] = 1.0 / p[P_IC]
    S[S_INV + 2] = 1.0 / p[P_MD]
    S[S_INV + 3] = 1.0 / p[P_ID]
    S[S_INV + 4] = 1.0 / p[P_VEPS]
    S[S_REF + 1] = 1.0  # reference angle 0
    ev0 = np.empty(NF + 1)
    pd0 = np.empty(NF)
    ev1 = np.empty(NF + 1)
    t = 0.0
    tmax = p[P_TMAX]
    h = min(1e-4, h_max)
    h_on = h  # first step of a contact episode
    errold = 1.0
    onset_step = False
    rhs(W, np.int64(R_Y), np.int64(R_F0), p, S, np.int64(S_MAIN), np.bool_(True))
    _events(S, ev0)
    for j in range(NF):
        pd0[j] = S[S_MAIN + S_PD + j]
    for i in range(3 * NF + 1):
        S[S_BEG + i] = S[S_MAIN + i]
    outcome = TIMEOUT
    t_first = -1.0
    t_last_sep = -1e300
    n_act = 0
    ncont = 0
    nsim = 0
    vi = 0.0
    nstep = 0
    nrej = 0
    nloc = 0
    # peak trackers: F_x, F_z, T_y, the normal force, the penetration; then the
    # same in the first contact episode
    pk = np.zeros(10)
    first = pk[5:]
    vzmin = 1e300
    ih = 0
    kx, kz, kt = p[P_KX], p[P_KZ], p[P_KT]
    dx, dz, dt_ = p[P_DX], p[P_DZ], p[P_DT]
    # fastest drogue mode (rate of its largest eigenvalue) for the free-flight step
    lam_max = 0.0
    for i in range(3):
        mi = p[P_ID] if i == 2 else p[P_MD]
        sig = 0.5 * p[P_DX + i] / mi
        w02 = p[P_KX + i] / mi
        lam = math.sqrt(w02) if w02 >= sig * sig else sig + math.sqrt(sig * sig - w02)
        if lam > lam_max:
            lam_max = lam
    # lever arms of the look-ahead: drogue surface points from CJ, probe points
    # from the chaser's CM (upper bounds)
    lever_d = math.hypot(p[P_RM], p[P_ZM]) + math.hypot(p[P_RR], p[P_ZE])
    lever_c = math.hypot(p[P_CX], p[P_TIPZ] - p[P_CZ]) + p[P_LS]
    # events are located to a gap (or latch distance) of 1 % of the absolute
    # position tolerance (1e-12 m at rtol 1e-6), and at least 1e-14 m
    gtol = max(1e-14, 1e-2 * sc[0, 0])
    done = False
    fresh = True
    free = True
    while not done:
        # ---- sample for peaks at the current accepted point
        if fresh and t_first >= 0.0:
            fmax = 0.0
            for j in range(NF):
                if S[S_MAIN + S_FN + j] > fmax:
                    fmax = S[S_MAIN + S_FN + j]
                if -S[S_MAIN + S_GAP + j] > pk[4] and S[S_ACT + j] > 0.0:
                    pk[4] = -S[S_MAIN + S_GAP + j]
            vals = (
                abs(kx * W[R_Y, 3] + dx * W[R_Y, 9]),
                abs(kz * W[R_Y, 4] + dz * W[R_Y, 10]),
                abs(kt * W[R_Y, 5] + dt_ * W[R_Y, 11]),
                fmax,
            )
            for q in range(4):
                v = vals[q]
                if v > pk[q]:
                    pk[q] = v
                if ncont <= 1 and v > first[q]:
                    first[q] = v
            if W[R_Y, 7] < vzmin:
                vzmin = W[R_Y, 7]
        fresh = False
        if t >= tmax:
            break
        # ---- one step: exact while no contact is on (free flight), else Tsitouras 5(4)
        free = n_act == 0
        if free:
            # the free-flight step: h_max, or, after first contact while the
            # drogue's ringing could still raise a joint-load peak (the bound
            # |k q + c q'| <= sqrt(2 E) (sqrt(k) + c / sqrt(m)) of a DoF's
            # energy E, which only decays, at or above the peak so far), a
            # quarter radian of its fastest mode, so that the peak trackers
            # resolve it
            hf = h_max
            ring = False  # the ringing could raise a joint-load peak
            amp = 0.0  # bound of the drogue's future displacement at its surface
            for i in range(3):
                q, v = W[R_Y, 3 + i], W[R_Y, 9 + i]
                mi = p[P_ID] if i == 2 else p[P_MD]
                ki, ci = p[P_KX + i], p[P_DX + i]
                e2 = ki * q * q + mi * v * v  # 2 E of the DoF
                if t_first >= 0.0 and lam_max > 0.0:
                    if math.sqrt(e2) * (math.sqrt(ki) + ci / math.sqrt(mi)) >= pk[i]:
                        hf = min(hf, 0.25 / lam_max)
                        ring = True
                if e2 > 0.0:
                    a_i = math.sqrt(e2 / ki) if ki > 0.0 else 1e300
                    amp += a_i * (lever_d if i == 2 else 1.0)
            # contact look-ahead: the smallest gap can close by at most twice the
            # drogue's amplitude plus the probe's travel; while it could, steps of
            # at most one radian of the drogue's fastest mode, so that the gap
            # checks at the step ends (and the Hermite graze check) resolve it
            gmin = CUT
            for j in range(NF):
                if S[S_MAIN + S_GAP + j] < gmin:
                    gmin = S[S_MAIN + S_GAP + j]
            vp = (
                math.hypot(W[R_Y, 6], W[R_Y, 7])
                + abs(W[R_Y, 8]) * lever_c
                + p[P_THRUST] / p[P_MC] * hf
            )
            room = gmin - 2.0 * amp
            if room <= vp * hf:
                hs = room / vp if vp > 0.0 else hf
                h1 = 1.0 / lam_max if lam_max > 0.0 else hf
                hf = min(hf, max(hs, h1))
            hh = min(hf, tmax - t)
        else:
            hh = min(h, tmax - t)
            ring = True
        if hh < 1e-14:
            break
        err = _step(W, np.int64(R_YNEW), np.int64(R_FNEW), np.int64(R_YT), hh, p, S, sc, free)
        if not (err <= 1.0):
            nrej += 1
            fac = 0.9 * err ** (-0.2) if err == err and err < 1e300 else 0.2
            h = hh * max(0.2, fac)
            if h < 1e-13:
                break
            continue
        nstep += 1
        if free:
            hnext = h  # the Runge-Kutta proposal waits for the next contact
        else:
            fac = 0.9 * err ** (-_PI_A) * errold**_PI_B if err > 0.0 else 5.0
            errold = max(err, 1e-4)
            hnext = min(h_max, hh * min(5.0, max(0.2, fac)))
            if onset_step:
                # the first step of a contact episode: the next episode starts
                # with the step that would have given an error of about 0.6
                h_on = hh * min(2.0, max(0.5, 0.9 * err ** (-0.25) if err > 0.0 else 2.0))
                onset_step = False
        # ---- events
        _events(S, ev1)  # S holds rhs(ynew)'s gaps
        trig = False
        for k in range(NF + 1):
            if ev1[k] > 0.0 and ev0[k] <= 0.0:
                trig = True
        h_hi = hh
        if not trig:
            # a grazing contact that begins and ends inside the step: the gap
            # has a minimum inside (approaching at the start, receding at the
            # end); look for it on the cubic Hermite of the gap and re-step
            s_best, g_best = 0.0, 0.0
            for j in range(NF):
                if S[S_ACT + j] > 0.0 or not (ev0[j] < 0.0 and ev1[j] < 0.0):
                    continue
                g0, g1 = -ev0[j], -ev1[j]
                if g0 >= CUT or g1 >= CUT or not (pd0[j] > 0.0 and S[S_MAIN + S_PD + j] < 0.0):
                    continue
                d0, d1 = -pd0[j] * hh, -S[S_MAIN + S_PD + j] * hh
                for m in range(1, 16):
                    u = m / 16.0
                    gu = (
                        (2 * u**3 - 3 * u**2 + 1) * g0
                        + (u**3 - 2 * u**2 + u) * d0
                        + (-2 * u**3 + 3 * u**2) * g1
                        + (u**3 - u**2) * d1
                    )
                    if gu < g_best:
                        g_best, s_best = gu, u
            if g_best < 0.0:
                h_hi = s_best * hh
                _step(W, np.int64(R_YT), np.int64(R_FNEW), np.int64(R_YLO), h_hi, p, S, sc, free)
                _events(S, ev1)
                for k in range(NF + 1):
                    if ev1[k] > 0.0 and ev0[k] <= 0.0:
                        trig = True
                if not trig:  # not confirmed: restore the full step's values
                    _step(W, np.int64(R_YNEW), np.int64(R_FNEW), np.int64(R_YT), hh, p, S, sc, free)
                    _events(S, ev1)
                    h_hi = hh
        if trig:
            hh, k = _locate(W, p, S, sc, ev0, ev1, pd0, h_hi, hh, free, gtol)
            nloc += k
            if not free:
                hnext = max(hnext, 1e-7)
        # ---- the peaks inside the step (between its ends, which are sampled above)
        if t_first >= 0.0:
            _step_peaks(W, p, S, hh, free, pk, ncont <= 1, ring)
        # ---- history on (t, t + hh]
        if T > 0:
            while ih < T and ih * hist_dt <= t + hh:
                th = ih * hist_dt
                s = (th - t) / hh
                if s < 0.0:
                    s = 0.0
                h00 = 2 * s**3 - 3 * s**2 + 1
                h10 = s**3 - 2 * s**2 + s
                h01 = -2 * s**3 + 3 * s**2
                h11 = s**3 - s**2
                if free:
                    _free_flight(W, np.int64(R_Y), np.int64(R_YI), th - t, p)
                else:
                    for i in range(NS):
                        W[R_YI, i] = (
                            h00 * W[R_Y, i]
                            + h10 * hh * W[R_F0, i]
                            + h01 * W[R_YNEW, i]
                            + h11 * hh * W[R_FNEW, i]
                        )
                ep = rhs(
                    W, np.int64(R_YI), np.int64(R_DYI), p, S, np.int64(S_HIST), np.bool_(False)
                )
                for i in range(NS):
                    hist[c, i, ih] = W[R_YI, i]
                hist[c, H_FX, ih] = kx * W[R_YI, 3] + dx * W[R_YI, 9]
                hist[c, H_FZ, ih] = kz * W[R_YI, 4] + dz * W[R_YI, 10]
                hist[c, H_TY, ih] = kt * W[R_YI, 5] + dt_ * W[R_YI, 11]
                fs = 0.0
                for j in range(NF):
                    fs += S[S_HIST + S_FN + j]
                hist[c, H_FN, ih] = fs
                hist[c, H_ENERGY, ih] = energy(W, np.int64(R_YI), p, ep)
                cph, sph = math.cos(W[R_YI, 2]), math.sin(W[R_YI, 2])
                qx, qz, _sx, _sz, _a, _b = _probe(W, np.int64(R_YI), p, cph, sph)
                hist[c, H_TIPX, ih] = qx
                hist[c, H_TIPZ, ih] = qz
                ih += 1
        # ---- accept
        t += hh
        for i in range(NS):
            W[R_Y, i] = W[R_YNEW, i]
            W[R_F0, i] = W[R_FNEW, i]
        h = hnext
        fresh = True
        if trig:
            changed = False
            for j in range(NF):
                if ev1[j] > 0.0 and ev0[j] <= 0.0:
                    if S[S_ACT + j] > 0.0:
                        S[S_ACT + j] = 0.0
                        n_act -= 1
                        if n_act == 0:
                            t_last_sep = t
                    else:
                        # onset: penetration rate at the located onset
                        rhs(
                            W,
                            np.int64(R_Y),
                            np.int64(R_YT),
                            p,
                            S,
                            np.int64(S_MAIN),
                            np.bool_(True),
                        )
                        S[S_ACT + j] = 1.0
                        vin = max(S[S_MAIN + S_PD + j], p[P_VINMIN])
                        S[S_HC + j] = 1.5 * (1.0 - p[P_E]) / vin
                        vin_out[c, j] = S[S_MAIN + S_PD + j]
                        if n_act == 0:
                            # a contact episode begins: the step proposal of the
                            # last one is often too long for the onset
                            h = min(h, h_on)
                            onset_step = True
                            if t_first < 0.0:
                                t_first = t
                                # closing speed of the tip along the drogue axis
                                cph = math.cos(W[R_Y, 2])
                                sph = math.sin(W[R_Y, 2])
                                bx = -p[P_CX]
                                bz = p[P_TIPZ] - p[P_CZ]
                                rx = bx * cph + bz * sph
                                vi = W[R_Y, 7] - W[R_Y, 8] * rx
                                ncont += 1
                            elif t - t_last_sep >= episode_gap:
                                ncont += 1
                                if p[P_STOP2] > 0.0:  # the initial peak is complete
                                    outcome = STOPPED
                                    done = True
                        n_act += 1
                    changed = True
            if n_act > nsim:
                nsim = n_act
            if ev1[NF] > 0.0 and ev0[NF] <= 0.0 and outcome != STOPPED:
                outcome = CAPTURED
                done = True
            if changed:
                rhs(W, np.int64(R_Y), np.int64(R_F0), p, S, np.int64(S_MAIN), np.bool_(True))
        _events(S, ev0)
        for j in range(NF):
            pd0[j] = S[S_MAIN + S_PD + j]
        for i in range(3 * NF + 1):
            S[S_BEG + i] = S[S_MAIN + i]
        # ---- exits
        if not done:
            cph, sph = _sincos_near(W[R_Y, 2], S)
            px, pz, _sx, _sz, _a, _b = _probe(W, np.int64(R_Y), p, cph, sph)
            if pz < p[P_ZBACK]:
                outcome = BACKED_OUT
                done = True
            elif pz > p[P_ZM] and abs(px) > p[P_RM] + p[P_RT] and n_act == 0:
                outcome = MISSED
                done = True
            elif t >= tmax:
                done = True
    # final sample of the peak trackers at the end point is included above
    if t_first >= 0.0:
        fmax = 0.0
        for j in range(NF):
            if S[S_MAIN + S_FN + j] > fmax:
                fmax = S[S_MAIN + S_FN + j]
            if -S[S_MAIN + S_GAP + j] > pk[4] and S[S_ACT + j] > 0.0:
                pk[4] = -S[S_MAIN + S_GAP + j]
        vals4 = (
            abs(kx * W[R_Y, 3] + dx * W[R_Y, 9]),
            abs(kz * W[R_Y, 4] + dz * W[R_Y, 10]),
            abs(kt * W[R_Y, 5] + dt_ * W[R_Y, 11]),
            fmax,
        )
        for q in range(4):
            if vals4[q] > pk[q]:
                pk[q] = vals4[q]
            if ncont <= 1 and vals4[q] > first[q]:
                first[q] = vals4[q]
    while ih < T:
        for i in range(NH):
            hist[c, i, ih] = np.nan
        ih += 1
    out[c, O_OUTCOME] = outcome
    out[c, O_TFIRST] = t_first
    out[c, O_TEND] = t
    out[c, O_NCONT] = ncont
    out[c, O_PEAKFN] = pk[3]
    out[c, O_PEN] = pk[4]
    out[c, O_PFX] = pk[0]
    out[c, O_PFZ] = pk[1]
    out[c, O_PTY] = pk[2]
    out[c, O_FFX] = first[0]
    out[c, O_FFZ] = first[1]
    out[c, O_FTY] = first[2]
    out[c, O_VI] = vi
    out[c, O_NSIM] = nsim
    out[c, O_NSTEP] = nstep
    out[c, O_NREJ] = nrej
    out[c, O_VZMIN] = vzmin
    out[c, O_NLOC] = nloc
    for i in range(NS):
        yend[c, i] = W[R_Y, i]


@njit(cache=True)
def place(params, lateral, tilt, ux, uz, gap0, out):
    """Start pose of each case: chaser CM (X, Z) and angle with the tip at
    ``lateral``, the axis tilted by ``tilt``, and the tip ``gap0`` back along
    the unit path direction (ux, uz) from where it first touches the drogue
    moving along the drogue axis at that lateral offset. out (N, 4): X, Z,
    phi, touched (1.0 if a contact point exists)."""
    N = params.shape[0]
    W = np.zeros((1, NS))
    g = np.empty(NF)
    for c in range(N):
        p = params[c]
        phi = tilt[c]
        cph, sph = math.cos(phi), math.sin(phi)
        bx = -p[P_CX]
        bz = p[P_TIPZ] - p[P_CZ]
        rx = bx * cph + bz * sph
        rz = -bx * sph + bz * cph
        z0 = p[P_ZM] - p[P_RT] - p[P_LS] * abs(sph) - 0.002
        z1 = p[P_ZE]
        step = 2e-4
        zc = z0
        found = False

        prev = z0
        while zc <= z1:
            W[0, 0] = lateral[c] - rx
            W[0, 1] = zc - rz
            W[0, 2] = phi
            gaps(W, np.int64(0), p, g)
            m = g[0]
            for j in range(1, NF):
                if g[j] < m:
                    m = g[j]
            if m <= 0.0:
                found = True
                break
            prev = zc
            zc += step
        if found:
            lo, hi = prev, zc
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                W[0, 0] = lateral[c] - rx
                W[0, 1] = mid - rz
                gaps(W, np.int64(0), p, g)
                m = g[0]
                for j in range(1, NF):
                    if g[j] < m:
                        m = g[j]
                if m <= 0.0:
                    hi = mid
                else:
                    lo = mid
            tipx = lateral[c] - gap0 * ux[c]
            tipz = lo - gap0 * uz[c]
            out[c, 3] = 1.0
        else:
            tipx = lateral[c]
            tipz = p[P_ZM] - p[P_RT] - gap0
            out[c, 3] = 0.0
        out[c, 0] = tipx - rx
        out[c, 1] = tipz - rz
        out[c, 2] = phi
