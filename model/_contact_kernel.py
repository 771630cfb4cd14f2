"""Compiled integrator of the soft-docking (first contact to latch) phase.

One numba kernel, :func:`run_cases`, integrates N independent cases in
parallel (``prange``). Each case is the planar (x, z, theta) motion of two
rigid bodies in the joint frame of Sec. 2:

* the chaser (mass ``m_c``, inertia ``I_c`` about its CM), carrying the
  probe: a capsule of radius ``r_t`` whose axis runs from the tip-sphere
  centre back along the chaser axis for the shaft length;
* the drogue, i.e. the joint's mobile part B, CM at the joint centre CJ, held
  by the joint's springs and dampers (Eq. 4, one per DoF).

State y (12): chaser CM (X, Z), chaser angle phi, drogue CJ deflection
(x, z, theta), then the six velocities. A rotation a about +y maps body
coordinates (b_x, b_z) to (b_x cos a + b_z sin a, -b_x sin a + b_z cos a);
a moment about +y of a force F at r is ``r_z F_x - r_x F_z``.

Contacts (three features per case, all in the drogue frame): on each side
the wall polyline (mouth rim corner -> cone wall -> throat corner ->
receptacle wall -> bottom corner) against the whole probe capsule, tip
sphere and shaft (the double contact of Sec. 5.2 is the tip on one wall and
the shaft on the opposite rim: one contact on each side), and the receptacle
bottom against the tip. Each feature's gap is the exact distance between
the polyline and the probe axis minus ``r_t`` (one contact per feature, at
its deepest point; two parts of the probe pressing the same side at once
are represented by the deeper one). The normal force is the Hunt-Crossley
law

    F_n = k_c delta^n (1 + 3 (1 - e) / 2 * delta_dot / v_in),  F_n >= 0,

``v_in`` the penetration rate at onset (floored), and the tangential force
the regularised Coulomb law ``F_t = -mu F_n tanh(v_t / v_eps)``; both act
with opposite signs on the two bodies at the drogue's surface point.

Equations of motion (Newton-Euler, planar): ``m_c X'' = F_c + T e``,
``I_c phi'' = M_c`` for the chaser (thrust T along its axis e through the
CM); ``m_d q'' = -F_c - k q - c q'`` per DoF for the drogue, with the joint
reaction ``k q + c q'`` of Eq. 4 and c from Eq. 8.

Integration: Dormand-Prince 5(4) with step-size control (RMS norm), FSAL.
Contact onset, separation and the latch are located by re-stepping from the
start of the step with an Illinois (regula falsi) iteration on the earliest
event function, so the contact law switches on at the located onset and
``v_in`` is taken there; a contact that would begin and end inside one step
is caught from the minimum of the cubic Hermite of its gap. Histories are
interpolated on a uniform grid by cubic Hermite interpolation of the
accepted steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# parameter vector layout (one row per case)
P_RM, P_ZM, P_RR, P_ZB, P_ZE, P_RT, P_LS, P_TIPZ = 0, 1, 2, 3, 4, 5, 6, 7
P_CX, P_CZ, P_MC, P_IC, P_MD, P_ID = 8, 9, 10, 11, 12, 13
P_KX, P_KZ, P_KT, P_DX, P_DZ, P_DT = 14, 15, 16, 17, 18, 19
P_KC, P_NC, P_E, P_MU, P_VEPS, P_THRUST = 20, 21, 22, 23, 24, 25
P_ZLATCH, P_RLATCH, P_ZBACK, P_VINMIN, P_TMAX = 26, 27, 28, 29, 30
P_UX, P_UZ, P_L0, P_LR, P_IW2 = 31, 32, 33, 34, 35  # derived: cone-wall unit vector, lengths
P_STOP2 = 36  # > 0: end the case at the onset of the second contact episode
NP = 37
CUT = 1e-3  # gaps above this are reported as CUT (no contact is near)

NF = 3  # contact features: right wall, left wall (probe capsule), bottom (tip)
NS = 12  # state size
# history channels
H_STATE = 0  # 0..11 the state
H_FX, H_FZ, H_TY, H_FN, H_ENERGY, H_TIPX, H_TIPZ = 12, 13, 14, 15, 16, 17, 18
NH = 19

# outcome codes
TIMEOUT, CAPTURED, BACKED_OUT, MISSED, STOPPED = 0, 1, 2, 3, 4

# per-case scalar outputs
O_OUTCOME, O_TFIRST, O_TEND, O_NCONT, O_PEAKFN, O_PEN = 0, 1, 2, 3, 4, 5
O_PFX, O_PFZ, O_PTY, O_FFX, O_FFZ, O_FTY, O_VI, O_NSIM, O_NSTEP, O_NREJ = (
    6,
    7,
    8,
    9,
    10,
    11,
    12,
    13,
    14,
    15,
)
O_VZMIN = 16
O_NLOC = 17
NO = 18

# Dormand-Prince 5(4) tableau
_C2, _C3, _C4, _C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
_A21 = 1 / 5
_A31, _A32 = 3 / 40, 9 / 40
_A41, _A42, _A43 = 44 / 45, -56 / 15, 32 / 9
_A51, _A52, _A53, _A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
_A61, _A62, _A63, _A64, _A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
_B1, _B3, _B4, _B5, _B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
_E1, _E3, _E4, _E5, _E6, _E7 = (
    71 / 57600,
    -71 / 16695,
    71 / 1920,
    -17253 / 339200,
    22 / 525,
    -1 / 40,
)


@njit(cache=True)
def _wall_point(ux, uz, L, ax, az, qx, qz, best):
    """Signed distance of q to the interior of the wall a + s u, 0 < s < L, along
    its left-hand normal (-u_z, u_x), which points into the cavity; returns
    (d, ok) with ok when the interior is closer than ``best``."""
    dx, dz = qx - ax, qz - az
    s = dx * ux + dz * uz
    if s <= 0.0 or s >= L:
        return 0.0, False
    d = -dx * uz + dz * ux
    return d, d >= 0.0 and d < best


@njit(cache=True)
def _polyline(p, px, pz, sx, sz):
    """Right wall polyline (x >= 0 side, drogue frame) against the probe capsule.

    The polyline runs rim corner -> cone wall -> throat corner -> receptacle
    wall -> bottom corner; the capsule is the axis S -> P (shaft end to tip
    centre) dilated by r_t. Their distance is the smallest of: either axis end
    against either wall's interior (signed, toward the cavity) and every
    corner against the axis segment -- the exact distance of a segment to a
    polyline it does not cross. One contact per polyline: the deepest point.

    Returns (gap, nx, nz, cx, cz): gap = distance - r_t (reported as CUT when
    larger), n the unit normal on the probe (from the drogue toward the
    probe), c the drogue surface point.
    """
    rm, zm, rr, zb, ze, rt = p[P_RM], p[P_ZM], p[P_RR], p[P_ZB], p[P_ZE], p[P_RT]
    best = rt + CUT
    bnx, bnz, bcx, bcz = 0.0, -1.0, 0.0, 0.0
    ux, uz, L0 = p[P_UX], p[P_UZ], p[P_L0]
    for e in range(2):
        qx, qz = (px, pz) if e == 0 else (sx, sz)
        # cone wall from the rim corner inward; normal (-u_z, u_x) = (-x, -z)
        d, ok = _wall_point(ux, uz, L0, rm, zm, qx, qz, best)
        if ok:
            best, bnx, bnz = d, -uz, ux
            bcx, bcz = qx + d * uz, qz - d * ux
        # receptacle wall x = r_r from the throat to the bottom corner; normal -x
        d, ok = _wall_point(0.0, 1.0, ze - zb, rr, zb, qx, qz, best)
        if ok:
            best, bnx, bnz, bcx, bcz = d, -1.0, 0.0, rr, qz
    wx, wz = px - sx, pz - sz
    for k in range(3):
        if k == 0:
            vx, vz = rm, zm
        elif k == 1:
            vx, vz = rr, zb
        else:
            vx, vz = rr, ze
        s = ((vx - sx) * wx + (vz - sz) * wz) * p[P_IW2]
        if s < 0.0:
            s = 0.0
        elif s > 1.0:
            s = 1.0
        qx, qz = sx + s * wx - vx, sz + s * wz - vz
        if abs(qx) >= best or abs(qz) >= best:
            continue
        d = math.sqrt(qx * qx + qz * qz)
        if d < best and d > 0.0:
            best, bnx, bnz, bcx, bcz = d, qx / d, qz / d, vx, vz
    return best - rt, bnx, bnz, bcx, bcz


@njit(cache=True)
def _feature(p, j, px, pz, sx, sz):
    """Gap, normal (on the probe) and surface point of feature j, drogue frame.

    j = 0 right wall polyline / probe, 1 left (mirror image), 2 receptacle
    bottom / tip sphere."""
    if j == 0:
        return _polyline(p, px, pz, sx, sz)
    if j == 1:
        g, nx, nz, cx, cz = _polyline(p, -px, pz, -sx, sz)
        return g, -nx, nz, -cx, cz
    # bottom: tip sphere only, plane z = z_e, normal -z, |x| < r_r
    rr, ze, rt = p[P_RR], p[P_ZE], p[P_RT]
    if abs(px) < rr:
        d = ze - pz
        if d >= 0.0 and d < rt + CUT:
            return d - rt, 0.0, -1.0, px, ze
    return CUT, 0.0, -1.0, px, ze


@njit(cache=True)
def _sincos_small(a):
    """cos, sin of a small angle (the drogue's tilt) by Taylor series when |a| < 0.01."""
    if abs(a) < 0.01:
        a2 = a * a
        return 1.0 - a2 * (0.5 - a2 * (1.0 / 24.0 - a2 / 720.0)), a * (
            1.0 - a2 * (1.0 / 6.0 - a2 * (1.0 / 120.0 - a2 / 5040.0))
        )
    return math.cos(a), math.sin(a)


@njit(cache=True)
def _probe(y, p):
    """Tip centre P and shaft end S in the drogue frame, and the trig values."""
    cph, sph = math.cos(y[2]), math.sin(y[2])
    cth, sth = _sincos_small(y[5])
    bx = -p[P_CX]
    bzt = p[P_TIPZ] - p[P_CZ]
    bzs = bzt - p[P_LS]
    # world positions relative to CJ
    Px = y[0] + bx * cph + bzt * sph - y[3]
    Pz = y[1] - bx * sph + bzt * cph - y[4]
    Sx = y[0] + bx * cph + bzs * sph - y[3]
    Sz = y[1] - bx * sph + bzs * cph - y[4]
    # into the drogue frame (R^T)
    px = Px * cth - Pz * sth
    pz = Px * sth + Pz * cth
    sx = Sx * cth - Sz * sth
    sz = Sx * sth + Sz * cth
    return px, pz, sx, sz, cth, sth, cph, sph


@njit(cache=True)
def gaps(y, p, out):
    """Gap of every feature (NF,) for state y; returns tip (x, z) in the drogue frame."""
    px, pz, sx, sz, cth, sth, cph, sph = _probe(y, p)
    for j in range(NF):
        g, nx, nz, cx, cz = _feature(p, j, px, pz, sx, sz)
        out[j] = g
    return px, pz


@njit(cache=True)
def rhs(y, p, active, vin, dy, fn, gap, pdot):
    """Equations of motion. Fills dy (12,); the normal force fn, gap and
    penetration rate pdot of every feature (NF,), and gap[NF] = the latch
    function; returns the contact potential energy sum k_c delta^(n+1) / (n+1)
    over the active features."""
    px, pz, sx, sz, cth, sth, cph, sph = _probe(y, p)
    a = pz - p[P_ZLATCH]
    b = p[P_RLATCH] - abs(px)
    gap[NF] = a if a < b else b
    mc, ic, md, idr = p[P_MC], p[P_IC], p[P_MD], p[P_ID]
    kc, nc, e, mu, veps = p[P_KC], p[P_NC], p[P_E], p[P_MU], p[P_VEPS]
    Fcx, Fcz, Tc = 0.0, 0.0, 0.0
    Fdx, Fdz, Td = 0.0, 0.0, 0.0
    epot = 0.0
    for j in range(NF):
        g, nx, nz, cx, cz = _feature(p, j, px, pz, sx, sz)
        gap[j] = g
        fn[j] = 0.0
        pdot[j] = 0.0
        if g >= CUT:  # far from contact: no rate needed (onsets are located at g = 0)
            continue
        # to the world frame
        nwx = nx * cth + nz * sth
        nwz = -nx * sth + nz * cth
        cwx = y[3] + cx * cth + cz * sth
        cwz = y[4] - cx * sth + cz * cth
        rcx, rcz = cwx - y[0], cwz - y[1]  # from chaser CM
        rdx, rdz = cwx - y[3], cwz - y[4]  # from CJ
        vpx = y[6] + y[8] * rcz
        vpz = y[7] - y[8] * rcx
        vdx = y[9] + y[11] * rdz
        vdz = y[10] - y[11] * rdx
        vrx, vrz = vpx - vdx, vpz - vdz
        ddot = -(vrx * nwx + vrz * nwz)
        pdot[j] = ddot
        if g >= 0.0 or not active[j]:
            continue
        delta = -g
        dn = delta**nc
        epot += kc * dn * delta / (nc + 1.0)
        F = kc * dn * (1.0 + 1.5 * (1.0 - e) * ddot / vin[j])
        if F < 0.0:
            F = 0.0
        fn[j] = F
        twx, twz = nwz, -nwx
        vt = vrx * twx + vrz * twz
        Ft = -mu * F * math.tanh(vt / veps) if mu > 0.0 else 0.0
        fx = F * nwx + Ft * twx
        fz = F * nwz + Ft * twz
        Fcx += fx
        Fcz += fz
        Tc += rcz * fx - rcx * fz
        Fdx -= fx
        Fdz -= fz
        Td -= rdz * fx - rdx * fz
    T = p[P_THRUST]
    dy[0] = y[6]
    dy[1] = y[7]
    dy[2] = y[8]
    dy[3] = y[9]
    dy[4] = y[10]
    dy[5] = y[11]
    dy[6] = (Fcx + T * sph) / mc
    dy[7] = (Fcz + T * cph) / mc
    dy[8] = Tc / ic
    dy[9] = (Fdx - p[P_KX] * y[3] - p[P_DX] * y[9]) / md
    dy[10] = (Fdz - p[P_KZ] * y[4] - p[P_DZ] * y[10]) / md
    dy[11] = (Td - p[P_KT] * y[5] - p[P_DT] * y[11]) / idr
    return epot


@njit(cache=True)
def energy(y, p, epot):
    """Mechanical energy: kinetic of both bodies + joint springs + contact potential."""
    ke = 0.5 * p[P_MC] * (y[6] ** 2 + y[7] ** 2) + 0.5 * p[P_IC] * y[8] ** 2
    ke += 0.5 * p[P_MD] * (y[9] ** 2 + y[10] ** 2) + 0.5 * p[P_ID] * y[11] ** 2
    pe = 0.5 * (p[P_KX] * y[3] ** 2 + p[P_KZ] * y[4] ** 2 + p[P_KT] * y[5] ** 2)
    return ke + pe + epot


@njit(cache=True)
def latch_function(y, p):
    """>= 0 when the latch condition holds: the tip pressed into the receptacle
    bottom by the latch penetration, within the latch radius (drogue frame)."""
    px, pz, sx, sz, cth, sth, cph, sph = _probe(y, p)
    a = pz - p[P_ZLATCH]
    b = p[P_RLATCH] - abs(px)
    return a if a < b else b


@njit(cache=True)
def _dp_step(y, f0, h, p, active, vin, ynew, fnew, k2, k3, k4, k5, k6, yt, fn, gp, pd, sc):
    """One Dormand-Prince step from (y, f0); returns the scaled RMS error norm
    (Hairer, Norsett & Wanner's DOPRI5 norm).

    ``sc`` holds per-component (absolute scale, relative factor)."""
    for i in range(NS):
        yt[i] = y[i] + h * _A21 * f0[i]
    rhs(yt, p, active, vin, k2, fn, gp, pd)
    for i in range(NS):
        yt[i] = y[i] + h * (_A31 * f0[i] + _A32 * k2[i])
    rhs(yt, p, active, vin, k3, fn, gp, pd)
    for i in range(NS):
        yt[i] = y[i] + h * (_A41 * f0[i] + _A42 * k2[i] + _A43 * k3[i])
    rhs(yt, p, active, vin, k4, fn, gp, pd)
    for i in range(NS):
        yt[i] = y[i] + h * (_A51 * f0[i] + _A52 * k2[i] + _A53 * k3[i] + _A54 * k4[i])
    rhs(yt, p, active, vin, k5, fn, gp, pd)
    for i in range(NS):
        yt[i] = y[i] + h * (
            _A61 * f0[i] + _A62 * k2[i] + _A63 * k3[i] + _A64 * k4[i] + _A65 * k5[i]
        )
    rhs(yt, p, active, vin, k6, fn, gp, pd)
    for i in range(NS):
        ynew[i] = y[i] + h * (_B1 * f0[i] + _B3 * k3[i] + _B4 * k4[i] + _B5 * k5[i] + _B6 * k6[i])
    rhs(ynew, p, active, vin, fnew, fn, gp, pd)
    err = 0.0
    for i in range(NS):
        ei = h * (
            _E1 * f0[i] + _E3 * k3[i] + _E4 * k4[i] + _E5 * k5[i] + _E6 * k6[i] + _E7 * fnew[i]
        )
        s = sc[i, 0] + sc[i, 1] * max(abs(y[i]), abs(ynew[i]))
        r = ei / s
        err += r * r
    return math.sqrt(err / NS)


@njit(cache=True)
def _parabola_max(t0, v0, t1, v1, t2, v2):
    """Vertex value of the parabola through three samples with v1 the largest."""
    a, b = t0 - t1, t2 - t1
    da, db = v0 - v1, v2 - v1
    den = a * b * (a - b)
    if den == 0.0:
        return v1
    alpha = (da * b - db * a) / den
    beta = (db * a * a - da * b * b) / den
    if alpha >= 0.0:
        return v1
    x = -beta / (2.0 * alpha)
    if x < a or x > b:
        return v1
    v = v1 - beta * beta / (4.0 * alpha)
    return v if v > v1 else v1


@njit(cache=True)
def _events(gap, active, out):
    """Event functions, positive once triggered, from rhs's gap array: onset
    (penetration of an inactive feature), separation (gap of an active one),
    latch. Fills out (NF + 1,)."""
    for j in range(NF):
        out[j] = gap[j] if active[j] else -gap[j]
    out[NF] = gap[NF]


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
    T = hist.shape[2]
    for c in prange(N):
        p = params[c]
        y = y0[c].copy()
        ynew = np.empty(NS)
        f0 = np.empty(NS)
        fnew = np.empty(NS)
        k2 = np.empty(NS)
        k3 = np.empty(NS)
        k4 = np.empty(NS)
        k5 = np.empty(NS)
        k6 = np.empty(NS)
        yt = np.empty(NS)
        ylo = np.empty(NS)
        fn = np.empty(NF)
        pen = np.empty(NF + 1)
        pd = np.empty(NF)
        fnh = np.empty(NF)
        penh = np.empty(NF + 1)
        pdh = np.empty(NF)
        ev0 = np.empty(NF + 1)
        pd0 = np.empty(NF)
        ev1 = np.empty(NF + 1)
        yi = np.empty(NS)
        dyi = np.empty(NS)
        active = np.zeros(NF, np.bool_)
        vin = np.ones(NF)
        t = 0.0
        tmax = p[P_TMAX]
        h = min(1e-4, h_max)
        rhs(y, p, active, vin, f0, fn, pen, pd)
        _events(pen, active, ev0)
        for j in range(NF):
            pd0[j] = pd[j]
        outcome = TIMEOUT
        t_first = -1.0
        t_last_sep = -1e300
        n_act = 0
        ncont = 0
        nsim = 0
        pmax = 0.0
        vi = 0.0
        nstep = 0
        nrej = 0
        nloc = 0
        # peak trackers for F_x, F_z, T_y and the normal force: last two samples
        lt0 = np.zeros(4)
        lv0 = np.zeros(4)
        lt1 = np.zeros(4)
        lv1 = np.zeros(4)
        pk = np.zeros(4)
        first = np.zeros(4)
        nsamp = 0
        vzmin = 1e300
        ih = 0
        kx, kz, kt = p[P_KX], p[P_KZ], p[P_KT]
        dx, dz, dt_ = p[P_DX], p[P_DZ], p[P_DT]
        done = False
        fresh = True
        while not done:
            # ---- sample for peaks at the current accepted point
            if fresh and t_first >= 0.0:
                fmax = 0.0
                for j in range(NF):
                    if fn[j] > fmax:
                        fmax = fn[j]
                    if -pen[j] > pmax and active[j]:
                        pmax = -pen[j]
                vals = (
                    abs(kx * y[3] + dx * y[9]),
                    abs(kz * y[4] + dz * y[10]),
                    abs(kt * y[5] + dt_ * y[11]),
                    fmax,
                )
                for q in range(4):
                    v = vals[q]
                    if nsamp >= 2 and lv1[q] >= lv0[q] and lv1[q] >= v:
                        ref = _parabola_max(lt0[q], lv0[q], lt1[q], lv1[q], t, v)
                        if ref > pk[q]:
                            pk[q] = ref
                        if ncont <= 1 and ref > first[q]:
                            first[q] = ref
                    if v > pk[q]:
                        pk[q] = v
                    if ncont <= 1 and v > first[q]:
                        first[q] = v
                    lt0[q], lv0[q] = lt1[q], lv1[q]
                    lt1[q], lv1[q] = t, v
                nsamp += 1
                if y[7] < vzmin:
                    vzmin = y[7]
            fresh = False
            if t >= tmax:
                break
            # ---- one step
            hh = min(h, tmax - t)
            if hh < 1e-14:
                break
            err = _dp_step(
                y, f0, hh, p, active, vin, ynew, fnew, k2, k3, k4, k5, k6, yt, fn, pen, pd, sc
            )
            if not (err <= 1.0):
                nrej += 1
                fac = 0.9 * err ** (-0.2) if err == err and err < 1e300 else 0.2
                h = hh * max(0.2, fac)
                if h < 1e-13:
                    break
                continue
            nstep += 1
            fac = 0.9 * err ** (-0.2) if err > 0.0 else 5.0
            hnext = min(h_max, hh * min(5.0, max(0.2, fac)))
            # ---- events
            _events(pen, active, ev1)  # pen holds rhs(ynew)'s gaps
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
                    if active[j] or not (ev0[j] < 0.0 and ev1[j] < 0.0):
                        continue
                    g0, g1 = -ev0[j], -ev1[j]
                    if g0 >= CUT or g1 >= CUT or not (pd0[j] > 0.0 and pd[j] < 0.0):
                        continue
                    d0, d1 = -pd0[j] * hh, -pd[j] * hh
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
                    _dp_step(
                        y,
                        f0,
                        h_hi,
                        p,
                        active,
                        vin,
                        yt,
                        fnew,
                        k2,
                        k3,
                        k4,
                        k5,
                        k6,
                        ylo,
                        fn,
                        pen,
                        pd,
                        sc,
                    )
                    _events(pen, active, ev1)
                    for k in range(NF + 1):
                        if ev1[k] > 0.0 and ev0[k] <= 0.0:
                            trig = True
                    if not trig:  # not confirmed: restore the full step's values
                        _dp_step(
                            y,
                            f0,
                            hh,
                            p,
                            active,
                            vin,
                            ynew,
                            fnew,
                            k2,
                            k3,
                            k4,
                            k5,
                            k6,
                            yt,
                            fn,
                            pen,
                            pd,
                            sc,
                        )
                        _events(pen, active, ev1)
                        h_hi = hh
            if trig:
                # Illinois on G(h) = max over candidate events, re-stepping from y
                lo, hi = 0.0, h_hi
                glo = -1e300
                for k in range(NF + 1):
                    if ev0[k] <= 0.0 and ev0[k] > glo:
                        glo = ev0[k]
                ghi = -1e300
                for k in range(NF + 1):
                    if ev0[k] <= 0.0 and ev1[k] > ghi:
                        ghi = ev1[k]
                side = 0
                for _it in range(60):
                    if hi - lo <= 1e-12 + 1e-10 * hh:
                        break
                    nloc += 1
                    hm = hi - ghi * (hi - lo) / (ghi - glo)
                    if not (hm > lo and hm < hi):
                        hm = 0.5 * (lo + hi)
                    _dp_step(
                        y,
                        f0,
                        hm,
                        p,
                        active,
                        vin,
                        yt,
                        fnew,
                        k2,
                        k3,
                        k4,
                        k5,
                        k6,
                        ylo,
                        fn,
                        pen,
                        pd,
                        sc,
                    )
                    _events(pen, active, ev1)
                    gm = -1e300
                    for k in range(NF + 1):
                        if ev0[k] <= 0.0 and ev1[k] > gm:
                            gm = ev1[k]
                    if gm > 0.0:
                        hi, ghi = hm, gm
                        if side == 1:
                            glo *= 0.5
                        side = 1
                        if gm < 1e-14:
                            break
                    else:
                        lo, glo = hm, gm
                        if side == -1:
                            ghi *= 0.5
                        side = -1
                hh = hi
                _dp_step(
                    y, f0, hh, p, active, vin, ynew, fnew, k2, k3, k4, k5, k6, yt, fn, pen, pd, sc
                )
                _events(pen, active, ev1)
                hnext = max(hnext, 1e-7)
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
                    for i in range(NS):
                        yi[i] = h00 * y[i] + h10 * hh * f0[i] + h01 * ynew[i] + h11 * hh * fnew[i]
                    ep = rhs(yi, p, active, vin, dyi, fnh, penh, pdh)
                    for i in range(NS):
                        hist[c, i, ih] = yi[i]
                    hist[c, H_FX, ih] = kx * yi[3] + dx * yi[9]
                    hist[c, H_FZ, ih] = kz * yi[4] + dz * yi[10]
                    hist[c, H_TY, ih] = kt * yi[5] + dt_ * yi[11]
                    fs = 0.0
                    for j in range(NF):
                        fs += fnh[j]
                    hist[c, H_FN, ih] = fs
                    hist[c, H_ENERGY, ih] = energy(yi, p, ep)
                    qx, qz, _sx, _sz, _a, _b, _c, _d = _probe(yi, p)
                    hist[c, H_TIPX, ih] = qx
                    hist[c, H_TIPZ, ih] = qz
                    ih += 1
            # ---- accept
            t += hh
            for i in range(NS):
                y[i] = ynew[i]
                f0[i] = fnew[i]
            h = hnext
            fresh = True
            if trig:
                changed = False
                for j in range(NF):
                    if ev1[j] > 0.0 and ev0[j] <= 0.0:
                        if active[j]:
                            active[j] = False
                            n_act -= 1
                            if n_act == 0:
                                t_last_sep = t
                        else:
                            # onset: penetration rate at the located onset
                            rhs(y, p, active, vin, yt, fn, pen, pd)
                            active[j] = True
                            vin[j] = max(pd[j], p[P_VINMIN])
                            vin_out[c, j] = pd[j]
                            if n_act == 0:
                                if t_first < 0.0:
                                    t_first = t
                                    # closing speed of the tip along the drogue axis
                                    cph = math.cos(y[2])
                                    sph = math.sin(y[2])
                                    bx = -p[P_CX]
                                    bz = p[P_TIPZ] - p[P_CZ]
                                    rx = bx * cph + bz * sph
                                    vi = y[7] - y[8] * rx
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
                    rhs(y, p, active, vin, f0, fn, pen, pd)
            _events(pen, active, ev0)
            for j in range(NF):
                pd0[j] = pd[j]
            # ---- exits
            if not done:
                px, pz, _sx, _sz, _a, _b, _c, _d = _probe(y, p)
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
                if fn[j] > fmax:
                    fmax = fn[j]
            vals4 = (
                abs(kx * y[3] + dx * y[9]),
                abs(kz * y[4] + dz * y[10]),
                abs(kt * y[5] + dt_ * y[11]),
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
        out[c, O_PEN] = pmax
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
            yend[c, i] = y[i]


@njit(cache=True)
def place(params, lateral, tilt, ux, uz, gap0, out):
    """Start pose of each case: chaser CM (X, Z) and angle with the tip at
    ``lateral``, the axis tilted by ``tilt``, and the tip ``gap0`` back along
    the unit path direction (ux, uz) from where it first touches the drogue
    moving along the drogue axis at that lateral offset. out (N, 4): X, Z,
    phi, touched (1.0 if a contact point exists)."""
    N = params.shape[0]
    y = np.zeros(NS)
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
            y[0] = lateral[c] - rx
            y[1] = zc - rz
            y[2] = phi
            gaps(y, p, g)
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
                y[0] = lateral[c] - rx
                y[1] = mid - rz
                gaps(y, p, g)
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
