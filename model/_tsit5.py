"""Tsitouras 5(4) Runge-Kutta pair with its continuous extension (compiled, numba).

The integrator of the soft-docking phase while a contact is on (driven by
:mod:`model._contact_kernel`): Tsitouras' 5(4) pair (Ch. Tsitouras, Comput. Math.
Appl. 62 (2011) 770-775: seven stages, FSAL, smaller error coefficients than
Dormand-Prince's), its order-4 continuous extension, and the PI step-size
controller (Gustafsson's, beta = 0.04, in Hairer, Norsett & Wanner's form). As in
scipy's ``integrate/_ivp``, the bare step (:func:`_rk_step`, cf. ``rk_step``) is
apart from the step control (:func:`_shrink`, :func:`_pi_next`; the driver's
accept / reject is its ``_step_impl``) and the dense output (:func:`_dense_weights`,
:func:`_dense1`, cf. ``RkDenseOutput``).

Contract
--------
Right-hand side
    :func:`model._contact_law.rhs` (numba has no cheap function arguments):
    ``rhs(W, r, d, p, S, o, full)`` writes f(y) of the state in row r of W to row
    d and the contact outputs to the block at offset o of S. The stages are
    evaluated with ``full`` False into the S_MAIN block, the new state with
    ``full`` True (so S_MAIN then holds its gaps, normal forces and penetration
    rates for the event functions and the peak search). The system is autonomous
    (no t).
Inputs of a step
    The work array W (NR, NS): the state y_0 in row ``ry`` and its derivative
    f(y_0) in row ``rf`` (FSAL: the derivative the previous step returned); the
    step h > 0; the case parameters p and the work vector S of the right-hand
    side; the error scale ``sc`` (NS, 2), per component an absolute part and a
    relative factor.
What a step returns
    The new state y_1 (order 5) in row ``ro`` and f(y_1) in row ``rfo`` (the next
    step's first stage); the stages k_2..k_6 in rows R_K2..R_K6 (the dense output
    reads them); row ``rs`` is scratch. The return value is the error norm
    ``sqrt(mean_i (e_i / s_i)^2)`` (RMS over the NS components) of the difference
    e between the order-5 and the embedded order-4 solutions, scaled by
    ``s_i = sc[i, 0] + sc[i, 1] max(|y_0,i|, |y_1,i|)``; the step is acceptable when
    it is <= 1 (NaN when the right-hand side was not finite: never acceptable).
Step control
    A rejected step of h is retried with :func:`_shrink`; after an accepted one
    :func:`_pi_next` proposes the next step ``0.9 h err^(-alpha) err_old^beta``
    (alpha = 1/5 - 3/4 beta, the factor kept in [0.2, 5]) and the error kept for
    the next proposal.
Dense output
    After a step of hh from rows R_Y / R_F0 into R_YNEW / R_FNEW (with the stages
    in R_K2..R_K6), the state at the fraction s in [0, 1] of it is
    ``y_0 + hh sum_i b_i(s) k_i`` (order 4; k_1 = f(y_0), k_7 = f(y_1)), with the
    weights of :func:`_dense_weights` and component by component :func:`_dense1`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._contact_law import rhs
from ._contact_layout import NS, R_F0, R_FNEW, R_K2, R_K3, R_K4, R_K5, R_K6, R_Y, S_MAIN
from ._jit import NOREF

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


@njit(cache=True, inline="always", **NOREF)
def _shrink(err, hh):
    """The retry step after a step of hh was rejected with error norm ``err`` (> 1,
    or NaN): 0.9 err^(-1/5) of it, at least 0.2 of it (0.2 when err is NaN or
    infinite)."""
    fac = 0.9 * err ** (-0.2) if err == err and err < 1e300 else 0.2
    return hh * max(0.2, fac)


@njit(cache=True, inline="always", **NOREF)
def _pi_next(err, errold, hh, h_max):
    """The PI controller after an accepted step of hh with error norm ``err``
    (``errold`` that of the previous accepted step): the proposed next step
    ``0.9 hh err^(-alpha) errold^beta`` (the factor in [0.2, 5]; 5 when err is 0),
    at most h_max, and the error to keep for the next proposal (at least 1e-4)."""
    fac = 0.9 * err ** (-_PI_A) * errold**_PI_B if err > 0.0 else 5.0
    return min(h_max, hh * min(5.0, max(0.2, fac))), max(err, 1e-4)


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
