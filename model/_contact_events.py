"""Steps and events of the soft-docking phase (compiled, numba).

A step (:func:`_step`) is exact in free flight (no contact on,
:func:`model._free_flight._free_flight`) and Tsitouras 5(4) otherwise
(:func:`model._tsit5._rk_step`). The event functions (:func:`_events`), positive
once triggered: the onset of a contact (the penetration of an inactive feature),
its separation (the gap of an active one) and the latch.

Contact onset, separation and the latch are located (:func:`_locate`) by
re-stepping from the start of the step (exactly or with Runge-Kutta, as the step
was taken) on the earliest event function: first guess the root of each event's
cubic Hermite on the step (gaps and penetration rates at both ends), then Newton
steps with the event's rate at the trial end (a secant for the latch) inside an
Illinois bracket, to a gap of 1 % of the absolute position tolerance; the contact
law switches on at the located onset and ``v_in`` is taken there
(:func:`model._contact_kernel._accept_events`). A contact that would begin and
end inside one step is caught from the minimum of the cubic Hermite of its gap
(:func:`_graze_min`, :func:`_detect_events`). Called by the case driver of
:mod:`model._contact_kernel`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._contact_law import rhs
from ._contact_layout import (
    CUT,
    NF,
    NS,
    R_F0,
    R_FNEW,
    R_Y,
    R_YLO,
    R_YNEW,
    R_YT,
    S_ACT,
    S_BEG,
    S_GAP,
    S_MAIN,
    S_PD,
)
from ._free_flight import _free_flight
from ._jit import NOREF
from ._tsit5 import _rk_step


@njit(cache=True, **NOREF)
def _step(W, ro, rfo, rs, h, p, S, sc, free):
    """A step of h from rows R_Y / R_F0 of W into rows ro / rfo: exact
    (:func:`_free_flight`, error 0) when ``free``, else Tsitouras 5(4)."""
    if free:
        _free_flight(W, np.int64(R_Y), ro, h, p)
        rhs(W, ro, rfo, p, S, np.int64(S_MAIN), np.bool_(True))
        return 0.0
    return _rk_step(W, np.int64(R_Y), np.int64(R_F0), ro, rfo, rs, h, p, S, sc)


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


@njit(cache=True, inline="always", **NOREF)
def _triggered(ev0, ev1):
    """Whether an event not triggered at the step's start (``ev0 <= 0``) is at its end
    (``ev1 > 0``)."""
    trig = False
    for k in range(NF + 1):
        if ev1[k] > 0.0 and ev0[k] <= 0.0:
            trig = True
    return trig


@njit(cache=True, inline="always", **NOREF)
def _step_start(S, ev0, pd0):
    """The events ev0 and penetration rates pd0 at the start of the next step, and the
    S_BEG copy of its rhs outputs (for the peaks), from the S_MAIN block of S."""
    _events(S, ev0)
    for j in range(NF):
        pd0[j] = S[S_MAIN + S_PD + j]
    for i in range(3 * NF + 1):
        S[S_BEG + i] = S[S_MAIN + i]


@njit(cache=True, inline="always", **NOREF)
def _graze_min(S, ev0, ev1, pd0, hh):
    """A grazing contact that begins and ends inside the step of hh just taken: the
    gap of an inactive feature near the surface (below CUT at both ends) has a
    minimum inside (approaching at the start, receding at the end). Returns the
    fraction s of the step and the value of the smallest negative gap of the cubic
    Hermites of those gaps at s = 1/16, ..., 15/16, or (0, 0) when none is."""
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
    return s_best, g_best


@njit(cache=True, inline="always", **NOREF)
def _detect_events(W, p, S, sc, ev0, ev1, pd0, hh, free):
    """Whether the step of hh just taken (rows R_YNEW / R_FNEW of W, its rhs outputs
    in S) triggers an event, and the end of the bracket it is in. The events at its
    end go to ev1; when none is triggered, a graze inside it (:func:`_graze_min`) is
    confirmed by re-stepping to the gap's minimum, whose events then are in ev1 and
    W, S (else the full step's values are restored). Returns (trig, h_hi)."""
    _events(S, ev1)  # S holds rhs(ynew)'s gaps
    trig = _triggered(ev0, ev1)
    h_hi = hh
    if not trig:
        s_best, g_best = _graze_min(S, ev0, ev1, pd0, hh)
        if g_best < 0.0:
            h_hi = s_best * hh
            _step(W, np.int64(R_YT), np.int64(R_FNEW), np.int64(R_YLO), h_hi, p, S, sc, free)
            _events(S, ev1)
            trig = _triggered(ev0, ev1)
            if not trig:  # not confirmed: restore the full step's values
                _step(W, np.int64(R_YNEW), np.int64(R_FNEW), np.int64(R_YT), hh, p, S, sc, free)
                _events(S, ev1)
                h_hi = hh
    return trig, h_hi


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
