"""Compiled case driver of the soft-docking (first contact to latch) phase.

One numba kernel, :func:`run_cases`, integrates N independent cases in
parallel (``prange``). Each case is the planar (x, z, theta) motion of two
rigid bodies in the joint frame of Sec. 2. The pieces of the integration are in
their own modules; this one holds the case driver (:func:`_run_case`, its loop
:func:`_drive_case`) and the parts of a step that are its own (the step length, the
step control, the history, the contact switching, the exits):

* :mod:`model._contact_law`: the bodies, the geometry and the contact law (``rhs``);
* :mod:`model._free_flight`: the exact free flight;
* :mod:`model._tsit5`: the Tsitouras 5(4) pair, its continuous extension and
  the PI step-size controller, with the integrator's contract;
* :mod:`model._contact_events`: the step (exact or Runge-Kutta), the event
  functions, graze detection and event location;
* :mod:`model._contact_peaks`: the peak search;
* :mod:`model._contact_layout`: the array layouts (re-exported here).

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
decays, :func:`_ringing_bound`), so the peak trackers resolve it; and, while the
smallest gap could close within the step (it can shrink by at most twice the
drogue's amplitude bound plus the probe's travel, :func:`_look_ahead`), no longer
than it takes to close the rest and at least one radian of that mode, so that
brief contacts are still seen by the gap checks at the step ends. The
Runge-Kutta step proposal is kept for the next contact (:func:`_control`).
(Measured: the contact phase itself is accuracy-limited at
rtol 1e-6 -- its step count scales as rtol^(-1/5) -- while the explicit steps
of the free flight were held near the stability bound of the damped drogue
modes, some 500-600 rad/s on the joint alone.) Contact onset, separation and
the latch are located by re-stepping from the start of the step on the earliest
event function (:func:`model._contact_events._locate`), to a gap of 1 % of the
absolute position tolerance; the contact law switches on at the located onset
and ``v_in`` is taken there (:func:`_accept_events`). A contact that would begin
and end inside one step is caught from the minimum of the cubic Hermite of its
gap (:func:`model._contact_events._detect_events`). Each contact episode after
the first starts with the step that suited the last onset, when it is shorter
than the kept proposal. Histories are interpolated on a uniform grid by cubic
Hermite interpolation of the Runge-Kutta steps and evaluated exactly in free
flight (:func:`_history`).

Peaks after first contact (the normal force, the penetration, the joint loads
F_x, F_z, T_y, overall and in the first contact episode) are the larger of the
values at the step ends and the maxima inside the steps
(:mod:`model._contact_peaks`).

"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._contact_events import _detect_events, _locate, _step, _step_start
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
    P_KT,
    P_KX,
    P_KZ,
    P_LS,
    P_MC,
    P_MD,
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
    R_Y,
    R_YI,
    R_YNEW,
    R_YT,
    S_ACT,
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
from ._contact_peaks import _sample_point, _step_peaks
from ._free_flight import _free_flight
from ._jit import NOREF

# the integrator's tableau and dense output, reached through this module by the tests
from ._tsit5 import (  # noqa: F401
    _A21,
    _A31,
    _A32,
    _A41,
    _A42,
    _A43,
    _A51,
    _A52,
    _A53,
    _A54,
    _A61,
    _A62,
    _A63,
    _A64,
    _A65,
    _B1,
    _B2,
    _B3,
    _B4,
    _B5,
    _B6,
    _E1,
    _E2,
    _E3,
    _E4,
    _E5,
    _E6,
    _E7,
    _dense_weights,
    _pi_next,
    _shrink,
)

__all__ = ["run_cases", "place"]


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
    small, which keeps the compilation short): its work arrays, then
    :func:`_drive_case`."""
    W = np.empty((NR, NS))
    S = np.zeros(NSW)
    ev0, ev1, pd0 = np.empty(NF + 1), np.empty(NF + 1), np.empty(NF)
    pk = np.zeros(10)  # peak trackers (:mod:`model._contact_peaks`)
    _drive_case(
        c,
        params[c],
        W,
        S,
        ev0,
        ev1,
        pd0,
        pk,
        y0,
        sc,
        h_max,
        episode_gap,
        hist_dt,
        hist,
        out,
        yend,
        vin_out,
    )


@njit(cache=True, **NOREF)
def _drive_case(
    c, p, W, S, ev0, ev1, pd0, pk, y0, sc, h_max, episode_gap, hist_dt, hist, out, yend, vin_out
):
    """The case driver of case c (parameters p; the work arrays W, S, the events ev0,
    ev1, pd0 and the peak trackers pk from :func:`_run_case`; compiled without
    reference counting, so that the helpers inlined here cost none): the loop of
    steps, each chosen (:func:`_step_length`), taken (:func:`_step`) and controlled
    (:func:`_control`), then its events (:func:`_detect_events`, :func:`_locate`),
    peaks (:func:`_step_peaks`) and history (:func:`_history`), its acceptance
    (:func:`_accept_events`) and the exit tests (:func:`_exits`)."""
    _start(W, S, ev0, pd0, y0, out, c, p)
    scales = _drogue_scales(p)
    # events are located to a gap (or latch distance) of 1 % of the absolute
    # position tolerance (1e-12 m at rtol 1e-6), and at least 1e-14 m
    gtol = max(1e-14, 1e-2 * sc[0, 0])
    t, tmax, h = 0.0, p[P_TMAX], min(1e-4, h_max)
    h_on, errold, onset_step = h, 1.0, False  # h_on: first step of a contact episode
    outcome, t_first, t_sep, vzmin = TIMEOUT, -1.0, -1e300, 1e300  # t_sep: last separation
    n_act = ncont = nsim = nstep = nrej = nloc = ih = 0
    done, fresh = False, True
    while not done:
        if fresh and t_first >= 0.0:  # the peaks at the current accepted point
            vzmin = _sample_point(W, p, S, pk, ncont <= 1, vzmin)
        fresh = False
        if t >= tmax:
            break
        # ---- one step: exact while no contact is on (free flight), else Tsitouras 5(4)
        free = n_act == 0
        hh, ring = _step_length(W, p, S, pk, free, h, tmax - t, t_first, h_max, scales)
        if hh < 1e-14:
            break
        err = _step(W, np.int64(R_YNEW), np.int64(R_FNEW), np.int64(R_YT), hh, p, S, sc, free)
        ok, hnext, errold, onset_step, h_on = _control(
            err, hh, h, errold, h_max, free, onset_step, h_on
        )
        if not ok:
            nrej += 1
            h = hnext
            if h < 1e-13:
                break
            continue
        nstep += 1
        # ---- events, peaks inside the step (its ends are sampled above), history
        trig, h_hi = _detect_events(W, p, S, sc, ev0, ev1, pd0, hh, free)
        if trig:
            hh, k = _locate(W, p, S, sc, ev0, ev1, pd0, h_hi, hh, free, gtol)
            nloc += k
            if not free:
                hnext = max(hnext, 1e-7)
        if t_first >= 0.0:
            _step_peaks(W, p, S, hh, free, pk, ncont <= 1, ring)
        if ih < hist.shape[2]:
            ih = _history(W, p, S, hist, c, ih, hist_dt, t, hh, free)
        # ---- accept
        t += hh
        _advance(W)
        h = hnext
        fresh = True
        if trig:
            n_act, ncont, t_first, t_sep, began, outcome = _accept_events(
                W, p, S, ev0, ev1, out, vin_out, c, t, episode_gap, n_act, ncont, t_first, t_sep
            )
            if began:  # the step proposal of the last episode is often too long for the onset
                h, onset_step = min(h, h_on), True
            nsim = max(nsim, n_act)
            done = outcome != TIMEOUT
        _step_start(S, ev0, pd0)
        if not done:
            done, outcome = _exits(W, p, S, n_act, t, tmax, outcome)
    if t_first >= 0.0:  # the peaks at the end point
        _sample_point(W, p, S, pk, ncont <= 1, vzmin)
    _finish(
        c, W, pk, ih, outcome, t_first, t, ncont, nsim, nstep, nrej, vzmin, nloc, hist, out, yend
    )


@njit(cache=True, **NOREF)
def _start(W, S, ev0, pd0, y0, out, c, p):
    """The start of case c: its state y0[c] in row R_Y of W, its derivative in row
    R_F0, the inverse masses and the reference angle 0 in S, the events and the rhs
    outputs at the start (:func:`_step_start`); the closing speed at first contact
    out[c, O_VI] is 0 until there is one (:func:`_accept_events`)."""
    out[c, O_VI] = 0.0
    for i in range(NS):
        W[R_Y, i] = y0[c, i]
    S[S_INV] = 1.0 / p[P_MC]
    S[S_INV + 1] = 1.0 / p[P_IC]
    S[S_INV + 2] = 1.0 / p[P_MD]
    S[S_INV + 3] = 1.0 / p[P_ID]
    S[S_INV + 4] = 1.0 / p[P_VEPS]
    S[S_REF + 1] = 1.0  # reference angle 0
    rhs(W, np.int64(R_Y), np.int64(R_F0), p, S, np.int64(S_MAIN), np.bool_(True))
    _step_start(S, ev0, pd0)


@njit(cache=True, **NOREF)
def _drogue_scales(p):
    """The scales of the free-flight step: the rate of the drogue's fastest mode (its
    largest eigenvalue), the lever arms of the look-ahead (the drogue's surface
    points from CJ, the probe's points from the chaser's CM; upper bounds): the
    tuple (lam_max, lever_d, lever_c) the step length takes."""
    lam_max = 0.0
    for i in range(3):
        mi = p[P_ID] if i == 2 else p[P_MD]
        sig = 0.5 * p[P_DX + i] / mi
        w02 = p[P_KX + i] / mi
        lam = math.sqrt(w02) if w02 >= sig * sig else sig + math.sqrt(sig * sig - w02)
        if lam > lam_max:
            lam_max = lam
    lever_d = math.hypot(p[P_RM], p[P_ZM]) + math.hypot(p[P_RR], p[P_ZE])
    lever_c = math.hypot(p[P_CX], p[P_TIPZ] - p[P_CZ]) + p[P_LS]
    return lam_max, lever_d, lever_c


@njit(cache=True, inline="always", **NOREF)
def _ringing_bound(W, p, pk, t_first, h_max, scales):
    """The free-flight step's bound from the drogue's ringing: h_max, or, after first
    contact while the ringing could still raise a joint-load peak (the bound
    |k q + c q'| <= sqrt(2 E) (sqrt(k) + c / sqrt(m)) of a DoF's energy E, which only
    decays, at or above the peak so far), a quarter radian of its fastest mode, so
    that the peak trackers resolve it. Returns (hf, ring, amp): the bound, whether
    the ringing could raise a joint-load peak, and a bound of the drogue's future
    displacement at its surface."""
    lam_max, lever_d = scales[0], scales[1]
    hf = h_max
    ring = False
    amp = 0.0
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
    return hf, ring, amp


@njit(cache=True, inline="always", **NOREF)
def _look_ahead(W, p, S, hf, amp, scales):
    """The free-flight step hf shortened by the contact look-ahead: the smallest gap
    can close by at most twice the drogue's amplitude ``amp`` plus the probe's
    travel; while it could within hf, steps of at most one radian of the drogue's
    fastest mode, so that the gap checks at the step ends (and the Hermite graze
    check) resolve it, or as long as it takes to close the rest if longer."""
    lam_max, lever_c = scales[0], scales[2]
    gmin = CUT
    for j in range(NF):
        if S[S_MAIN + S_GAP + j] < gmin:
            gmin = S[S_MAIN + S_GAP + j]
    vp = math.hypot(W[R_Y, 6], W[R_Y, 7]) + abs(W[R_Y, 8]) * lever_c + p[P_THRUST] / p[P_MC] * hf
    room = gmin - 2.0 * amp
    if room <= vp * hf:
        hs = room / vp if vp > 0.0 else hf
        h1 = 1.0 / lam_max if lam_max > 0.0 else hf
        hf = min(hf, max(hs, h1))
    return hf


@njit(cache=True, inline="always", **NOREF)
def _step_length(W, p, S, pk, free, h, t_left, t_first, h_max, scales):
    """The length of the next step, at most ``t_left``: in free flight that of
    :func:`_ringing_bound` and :func:`_look_ahead`, else the step proposal h. Returns
    (hh, ring), ring False when the ringing of free flight cannot raise a joint-load
    peak (:func:`_step_peaks` then skips the loads)."""
    if free:
        hf, ring, amp = _ringing_bound(W, p, pk, t_first, h_max, scales)
        hf = _look_ahead(W, p, S, hf, amp, scales)
        return min(hf, t_left), ring
    return min(h, t_left), True


@njit(cache=True, inline="always", **NOREF)
def _control(err, hh, h, errold, h_max, free, onset_step, h_on):
    """Accept or reject the step of hh just taken with error norm ``err`` (0 in free
    flight) and propose the next (:mod:`model._tsit5`: :func:`_shrink`,
    :func:`_pi_next`); in free flight the Runge-Kutta proposal h waits for the next
    contact. The first step of a contact episode (``onset_step``) sets h_on, the
    step the next episode starts with: the one that would have given an error of
    about 0.6. Returns (accepted, the next step, errold, onset_step, h_on)."""
    if not (err <= 1.0):
        return False, _shrink(err, hh), errold, onset_step, h_on
    if free:
        return True, h, errold, onset_step, h_on
    hnext, errold = _pi_next(err, errold, hh, h_max)
    if onset_step:
        h_on = hh * min(2.0, max(0.5, 0.9 * err ** (-0.25) if err > 0.0 else 2.0))
        onset_step = False
    return True, hnext, errold, onset_step, h_on


@njit(cache=True, **NOREF)
def _hermite_state(W, s, hh):
    """The state at the fraction s of the Runge-Kutta step of hh just taken, on the
    cubic Hermite of its ends (rows R_Y / R_F0 and R_YNEW / R_FNEW of W), into row
    R_YI."""
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    for i in range(NS):
        W[R_YI, i] = (
            h00 * W[R_Y, i] + h10 * hh * W[R_F0, i] + h01 * W[R_YNEW, i] + h11 * hh * W[R_FNEW, i]
        )


@njit(cache=True, **NOREF)
def _record(W, p, S, hist, c, ih):
    """History point ih of case c from the state in row R_YI of W: the state, the
    joint loads, the total normal force, the energy and the probe tip."""
    ep = rhs(W, np.int64(R_YI), np.int64(R_DYI), p, S, np.int64(S_HIST), np.bool_(False))
    for i in range(NS):
        hist[c, i, ih] = W[R_YI, i]
    hist[c, H_FX, ih] = p[P_KX] * W[R_YI, 3] + p[P_DX] * W[R_YI, 9]
    hist[c, H_FZ, ih] = p[P_KZ] * W[R_YI, 4] + p[P_DZ] * W[R_YI, 10]
    hist[c, H_TY, ih] = p[P_KT] * W[R_YI, 5] + p[P_DT] * W[R_YI, 11]
    fs = 0.0
    for j in range(NF):
        fs += S[S_HIST + S_FN + j]
    hist[c, H_FN, ih] = fs
    hist[c, H_ENERGY, ih] = energy(W, np.int64(R_YI), p, ep)
    cph, sph = math.cos(W[R_YI, 2]), math.sin(W[R_YI, 2])
    qx, qz, _sx, _sz, _a, _b = _probe(W, np.int64(R_YI), p, cph, sph)
    hist[c, H_TIPX, ih] = qx
    hist[c, H_TIPZ, ih] = qz


@njit(cache=True, **NOREF)
def _history(W, p, S, hist, c, ih, hist_dt, t, hh, free):
    """The history points of case c on (t, t + hh], the step just taken, from point
    ih on: exact in free flight, else the cubic Hermite of the step. Returns the
    next point's index."""
    T = hist.shape[2]
    while ih < T and ih * hist_dt <= t + hh:
        th = ih * hist_dt
        s = (th - t) / hh
        if s < 0.0:
            s = 0.0
        if free:
            _free_flight(W, np.int64(R_Y), np.int64(R_YI), th - t, p)
        else:
            _hermite_state(W, s, hh)
        _record(W, p, S, hist, c, ih)
        ih += 1
    return ih


@njit(cache=True, inline="always", **NOREF)
def _advance(W):
    """Accept the step: its end (rows R_YNEW / R_FNEW of W) is the next one's start
    (rows R_Y / R_F0)."""
    for i in range(NS):
        W[R_Y, i] = W[R_YNEW, i]
        W[R_F0, i] = W[R_FNEW, i]


@njit(cache=True, **NOREF)
def _accept_events(
    W, p, S, ev0, ev1, out, vin_out, c, t, episode_gap, n_act, ncont, t_first, t_sep
):
    """Switch the contact law at the events located at the end t of the step just
    accepted (rows R_Y / R_F0 of W, events ev0 at the step's start, ev1 at t): a
    separation turns a feature's law off, an onset turns it on with the Hunt-Crossley
    factor from the penetration rate there (``v_in``, floored; also to vin_out[c]).
    An onset while no contact is on begins a contact episode; the first one takes
    the closing speed of the tip along the drogue axis (to out[c, O_VI]), and a
    contact is counted when it is more than ``episode_gap`` after the last
    separation t_sep (ending the case as STOPPED at the second one when asked);
    the latch captures. Returns the updated (n_act, ncont, t_first, t_sep), whether
    a contact episode began and the outcome (TIMEOUT: the case goes on)."""
    outcome = TIMEOUT
    began = False
    changed = False
    for j in range(NF):
        if ev1[j] > 0.0 and ev0[j] <= 0.0:
            if S[S_ACT + j] > 0.0:
                S[S_ACT + j] = 0.0
                n_act -= 1
                if n_act == 0:
                    t_sep = t
            else:
                # onset: penetration rate at the located onset
                rhs(W, np.int64(R_Y), np.int64(R_YT), p, S, np.int64(S_MAIN), np.bool_(True))
                S[S_ACT + j] = 1.0
                vin = max(S[S_MAIN + S_PD + j], p[P_VINMIN])
                S[S_HC + j] = 1.5 * (1.0 - p[P_E]) / vin
                vin_out[c, j] = S[S_MAIN + S_PD + j]
                if n_act == 0:
                    began = True  # a contact episode begins
                    if t_first < 0.0:
                        t_first = t
                        # closing speed of the tip along the drogue axis
                        cph = math.cos(W[R_Y, 2])
                        sph = math.sin(W[R_Y, 2])
                        bx = -p[P_CX]
                        bz = p[P_TIPZ] - p[P_CZ]
                        rx = bx * cph + bz * sph
                        out[c, O_VI] = W[R_Y, 7] - W[R_Y, 8] * rx
                        ncont += 1
                    elif t - t_sep >= episode_gap:
                        ncont += 1
                        if p[P_STOP2] > 0.0:  # the initial peak is complete
                            outcome = STOPPED
                n_act += 1
            changed = True
    if ev1[NF] > 0.0 and ev0[NF] <= 0.0 and outcome != STOPPED:
        outcome = CAPTURED
    if changed:
        rhs(W, np.int64(R_Y), np.int64(R_F0), p, S, np.int64(S_MAIN), np.bool_(True))
    return n_act, ncont, t_first, t_sep, began, outcome


@njit(cache=True, inline="always", **NOREF)
def _exits(W, p, S, n_act, t, tmax, outcome):
    """The exit tests at the accepted point (row R_Y of W): the probe tip backed out
    of the mouth, missed the drogue (beside the mouth, out of contact), or the
    time-out. Returns (done, outcome)."""
    cph, sph = _sincos_near(W[R_Y, 2], S)
    px, pz, _sx, _sz, _a, _b = _probe(W, np.int64(R_Y), p, cph, sph)
    if pz < p[P_ZBACK]:
        return True, BACKED_OUT
    if pz > p[P_ZM] and abs(px) > p[P_RM] + p[P_RT] and n_act == 0:
        return True, MISSED
    return t >= tmax, outcome


@njit(cache=True, **NOREF)
def _finish(
    c, W, pk, ih, outcome, t_first, t, ncont, nsim, nstep, nrej, vzmin, nloc, hist, out, yend
):
    """Write the outputs of case c: NaN in the history points from ih on, the scalar
    outputs (layout O_*; the peaks from the trackers pk; O_VI is written on the way)
    and the end state."""
    for k in range(ih, hist.shape[2]):
        for i in range(NH):
            hist[c, i, k] = np.nan
    out[c, O_OUTCOME] = outcome
    out[c, O_TFIRST] = t_first
    out[c, O_TEND] = t
    out[c, O_NCONT] = ncont
    out[c, O_PEAKFN] = pk[3]
    out[c, O_PEN] = pk[4]
    out[c, O_PFX] = pk[0]
    out[c, O_PFZ] = pk[1]
    out[c, O_PTY] = pk[2]
    out[c, O_FFX] = pk[5]
    out[c, O_FFZ] = pk[6]
    out[c, O_FTY] = pk[7]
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
