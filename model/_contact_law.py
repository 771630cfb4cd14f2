"""Geometry and contact law of the soft-docking phase (compiled, numba).

The bodies, state, contacts and equations of motion integrated by
:mod:`model._contact_kernel`:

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
"""

from __future__ import annotations

import math

from numba import njit

from ._contact_layout import (
    CUT,
    NF,
    P_CX,
    P_CZ,
    P_DT,
    P_DX,
    P_DZ,
    P_IC,
    P_ID,
    P_IW2,
    P_KC,
    P_KT,
    P_KX,
    P_KZ,
    P_L0,
    P_LS,
    P_MC,
    P_MD,
    P_MU,
    P_NC,
    P_RLATCH,
    P_RM,
    P_RR,
    P_RT,
    P_THRUST,
    P_TIPZ,
    P_UX,
    P_UZ,
    P_ZB,
    P_ZE,
    P_ZLATCH,
    P_ZM,
    S_ACT,
    S_FN,
    S_GAP,
    S_HC,
    S_INV,
    S_PD,
    S_REF,
)

# Taylor coefficients
_I6, _I24, _I120, _I720 = 1 / 6, 1 / 24, 1 / 120, 1 / 720
_I5040, _I40320, _I362880 = 1 / 5040, 1 / 40320, 1 / 362880


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
def _tanh(x):
    """tanh(x) to about 1 ulp, by exp (libm's tanh goes through the slower expm1):
    Cephes' rational form below |x| = 0.625, 1 - 2 / (exp(2|x|) + 1) above, 1
    beyond |x| = 19.1 (where tanh rounds to 1)."""
    ax = abs(x)
    if ax < 0.625:
        z = x * x
        r = (
            -9.64399179425052238628e-1 * z - 9.92877231001918586564e1
        ) * z - 1.61468768441708447952e3
        q = ((z + 1.12811678491632931402e2) * z + 2.23548839060100448583e3) * z
        return x + x * z * r / (q + 4.84406305325125486048e3)
    if ax > 19.1:
        t = 1.0
    else:
        t = 1.0 - 2.0 / (math.exp(2.0 * ax) + 1.0)
    return t if x > 0.0 else -t


@njit(cache=True, _nrt=False)
def _cos_sin_series(a):
    """cos, sin of |a| < 0.01 by their Taylor series (to a^8, a^9)."""
    a2 = a * a
    c = 1.0 - a2 * (0.5 - a2 * (_I24 - a2 * (_I720 - a2 * _I40320)))
    return c, a * (1.0 - a2 * (_I6 - a2 * (_I120 - a2 * (_I5040 - a2 * _I362880))))


@njit(cache=True, _nrt=False)
def _sincos_small(a):
    """cos, sin of a small angle (the drogue's tilt) by Taylor series when |a| < 0.01."""
    if abs(a) < 0.01:
        return _cos_sin_series(a)
    return math.cos(a), math.sin(a)


@njit(cache=True, _nrt=False)
def _sincos_near(a, S):
    """cos, sin of the chaser's angle a: by rotating those of the reference angle
    in S[S_REF:] (angle, cos, sin) through the difference while it is below
    0.01 rad, else from libm, and a becomes the reference (the angle moves by
    mrad a step: one libm call per many right-hand sides)."""
    d = a - S[S_REF]
    if abs(d) < 0.01:
        cd, sd = _cos_sin_series(d)
        c0, s0 = S[S_REF + 1], S[S_REF + 2]
        return c0 * cd - s0 * sd, s0 * cd + c0 * sd
    c, s = math.cos(a), math.sin(a)
    S[S_REF], S[S_REF + 1], S[S_REF + 2] = a, c, s
    return c, s


@njit(cache=True, _nrt=False)
def _probe(W, r, p, cph, sph):
    """Tip centre P and shaft end S in the drogue frame, and the drogue's trig
    values, for the state in row r of W (cph, sph: cos, sin of its angle)."""
    cth, sth = _sincos_small(W[r, 5])
    bx = -p[P_CX]
    bzt = p[P_TIPZ] - p[P_CZ]
    bzs = bzt - p[P_LS]
    # world positions relative to CJ
    Px = W[r, 0] + bx * cph + bzt * sph - W[r, 3]
    Pz = W[r, 1] - bx * sph + bzt * cph - W[r, 4]
    Sx = W[r, 0] + bx * cph + bzs * sph - W[r, 3]
    Sz = W[r, 1] - bx * sph + bzs * cph - W[r, 4]
    # into the drogue frame (R^T)
    px = Px * cth - Pz * sth
    pz = Px * sth + Pz * cth
    sx = Sx * cth - Sz * sth
    sz = Sx * sth + Sz * cth
    return px, pz, sx, sz, cth, sth


@njit(cache=True, _nrt=False)
def gaps(W, r, p, out):
    """Gap of every feature (NF,) for the state in row r of W; returns tip (x, z)
    in the drogue frame."""
    px, pz, sx, sz, cth, sth = _probe(W, r, p, math.cos(W[r, 2]), math.sin(W[r, 2]))
    for j in range(NF):
        g, nx, nz, cx, cz = _feature(p, j, px, pz, sx, sz)
        out[j] = g
    return px, pz


@njit(cache=True, _nrt=False)
def rhs(W, r, d, p, S, o, full):
    """Equations of motion for the state in row r of W; fills row d with its
    derivative and the output block of S at offset o: the normal force
    (S_FN), gap (S_GAP; its last entry the latch function) and penetration
    rate (S_PD) of every feature. The contact law is on for the features
    flagged in S[S_ACT:], with the onset factors S[S_HC:]. Returns the contact
    potential energy sum k_c delta^(n+1) / (n+1) over the active features.

    With ``full`` False only the active features are evaluated (the other
    entries of the output block but their zero force, and the latch
    function, are left as they are): an inactive feature exerts no force, so
    the derivative is the same; used for the inner stages of a step and the
    history samples, whose gaps are never read."""
    Fcx, Fcz, Tc = 0.0, 0.0, 0.0
    Fdx, Fdz, Td = 0.0, 0.0, 0.0
    epot = 0.0
    n_on = 0
    for j in range(NF):
        if S[S_ACT + j] > 0.0:
            n_on += 1
    cph, sph = _sincos_near(W[r, 2], S)
    if full or n_on > 0:
        px, pz, sx, sz, cth, sth = _probe(W, r, p, cph, sph)
    else:
        px = pz = sx = sz = cth = sth = 0.0
    if full:
        a = pz - p[P_ZLATCH]
        b = p[P_RLATCH] - abs(px)
        S[o + S_GAP + NF] = a if a < b else b
    kc, nc, mu = p[P_KC], p[P_NC], p[P_MU]
    y0, y1, y3, y4 = W[r, 0], W[r, 1], W[r, 3], W[r, 4]
    y6, y7, y8, y9, y10, y11 = W[r, 6], W[r, 7], W[r, 8], W[r, 9], W[r, 10], W[r, 11]
    for j in range(NF):
        act = S[S_ACT + j] > 0.0
        S[o + S_FN + j] = 0.0
        if not (full or act):
            continue
        g, nx, nz, cx, cz = _feature(p, j, px, pz, sx, sz)
        S[o + S_GAP + j] = g
        S[o + S_PD + j] = 0.0
        if g >= CUT:  # far from contact: no rate needed (onsets are located at g = 0)
            continue
        # to the world frame
        nwx = nx * cth + nz * sth
        nwz = -nx * sth + nz * cth
        cwx = y3 + cx * cth + cz * sth
        cwz = y4 - cx * sth + cz * cth
        rcx, rcz = cwx - y0, cwz - y1  # from chaser CM
        rdx, rdz = cwx - y3, cwz - y4  # from CJ
        vpx = y6 + y8 * rcz
        vpz = y7 - y8 * rcx
        vdx = y9 + y11 * rdz
        vdz = y10 - y11 * rdx
        vrx, vrz = vpx - vdx, vpz - vdz
        ddot = -(vrx * nwx + vrz * nwz)
        S[o + S_PD + j] = ddot
        if g >= 0.0 or not act:
            continue
        delta = -g
        dn = delta * math.sqrt(delta) if nc == 1.5 else delta**nc  # Hertz: no pow
        epot += kc * dn * delta / (nc + 1.0)
        F = kc * dn * (1.0 + S[S_HC + j] * ddot)
        if F < 0.0:
            F = 0.0
        S[o + S_FN + j] = F
        twx, twz = nwz, -nwx
        vt = vrx * twx + vrz * twz
        Ft = -mu * F * _tanh(vt * S[S_INV + 4]) if mu > 0.0 else 0.0
        fx = F * nwx + Ft * twx
        fz = F * nwz + Ft * twz
        Fcx += fx
        Fcz += fz
        Tc += rcz * fx - rcx * fz
        Fdx -= fx
        Fdz -= fz
        Td -= rdz * fx - rdx * fz
    T = p[P_THRUST]
    W[d, 0] = y6
    W[d, 1] = y7
    W[d, 2] = y8
    W[d, 3] = y9
    W[d, 4] = y10
    W[d, 5] = y11
    W[d, 6] = (Fcx + T * sph) * S[S_INV]
    W[d, 7] = (Fcz + T * cph) * S[S_INV]
    W[d, 8] = Tc * S[S_INV + 1]
    W[d, 9] = (Fdx - p[P_KX] * y3 - p[P_DX] * y9) * S[S_INV + 2]
    W[d, 10] = (Fdz - p[P_KZ] * y4 - p[P_DZ] * y10) * S[S_INV + 2]
    W[d, 11] = (Td - p[P_KT] * W[r, 5] - p[P_DT] * y11) * S[S_INV + 3]
    return epot


@njit(cache=True, _nrt=False)
def energy(W, r, p, epot):
    """Mechanical energy of the state in row r of W: kinetic of both bodies +
    joint springs + contact potential."""
    ke = 0.5 * p[P_MC] * (W[r, 6] ** 2 + W[r, 7] ** 2) + 0.5 * p[P_IC] * W[r, 8] ** 2
    ke += 0.5 * p[P_MD] * (W[r, 9] ** 2 + W[r, 10] ** 2) + 0.5 * p[P_ID] * W[r, 11] ** 2
    pe = 0.5 * (p[P_KX] * W[r, 3] ** 2 + p[P_KZ] * W[r, 4] ** 2 + p[P_KT] * W[r, 5] ** 2)
    return ke + pe + epot
