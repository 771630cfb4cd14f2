"""Forward model of one bench run after latch, with the effect library.

The planar DoFs x, z, theta of the chaser on the joint (Sec. 5.1), joint
loads F_z, T_y measured by two load cells (Eq. 20). The linear part is the
workbench model (chi-estimator stiffness, Eq. 8 damping, paper or
rigid-body mass matrix); the effects of the library add terms to it:

=========================  ==================================================
``frequency_dependent_loss``  eta per DoF from the log-linear law, Sec. 3
``cm_offset_coupling``     fraction kappa of the rigid-body x/theta coupling
                           m d through the CM offset (0 = paper model)
``bias_load``              constant F_z, T_y on the chaser after latch
``cubic_stiffness``        k q (1 + beta (q / q_ref)^2), q_ref 1 mm / 1 deg
``coulomb_friction``       dry friction F_c tanh(q' / v_eps) in z and theta
``channel_gain_mismatch``  channel 0 reads (1 + g) times its load
=========================  ==================================================

Integrated by fixed-step RK4 (compiled), ``substeps`` per sample; for
linear hypotheses the tests check it against :func:`model.time_response`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = ["integrate", "integrate_many", "Q_REF", "V_EPS"]

#: Reference amplitudes of the cubic stiffness terms (z [m], theta [rad]).
Q_REF = np.array([1e-3, 1e-3, np.deg2rad(1.0)])
#: Velocity scale of the smoothed Coulomb friction [m/s or rad/s].
V_EPS = np.array([2e-5, 2e-5, 2e-4])


@njit(cache=True, inline="always")
def _acc(q0, q1, q2, v0, v1, v2, Minv, k, c, beta, fc, f):
    """Accelerations and joint loads of the 3 planar DoFs (x, z, theta)."""
    q = (q0, q1, q2)
    v = (v0, v1, v2)
    l0 = l1 = l2 = 0.0
    for j in range(3):
        r = q[j] / Q_REF[j]
        el = k[j] * q[j] * (1.0 + beta[j] * r * r)
        fr = fc[j] * math.tanh(v[j] / V_EPS[j]) if fc[j] != 0.0 else 0.0
        lj = el + c[j] * v[j] + fr
        if j == 0:
            l0 = lj
        elif j == 1:
            l1 = lj
        else:
            l2 = lj
    g0, g1, g2 = f[0] - l0, f[1] - l1, f[2] - l2
    a0 = Minv[0, 0] * g0 + Minv[0, 1] * g1 + Minv[0, 2] * g2
    a1 = Minv[1, 0] * g0 + Minv[1, 1] * g1 + Minv[1, 2] * g2
    a2 = Minv[2, 0] * g0 + Minv[2, 1] * g1 + Minv[2, 2] * g2
    return a0, a1, a2, l0, l1, l2


@njit(cache=True)
def integrate(M, k, c, beta, fc, f, q0, v0, t, substeps):
    """Joint loads (T, 3) and deflections (T, 3) at times ``t`` (t[0] = 0).

    M (3, 3) mass matrix about CJ for (x, z, theta); k, c, beta, fc, f (3,)
    stiffness, damping, cubic coefficient, Coulomb level, constant load;
    q0, v0 initial deflection and velocity.
    """
    Minv = np.linalg.inv(M)
    T = t.shape[0]
    loads = np.empty((T, 3))
    defl = np.empty((T, 3))
    x0, x1, x2 = q0[0], q0[1], q0[2]
    u0, u1, u2 = v0[0], v0[1], v0[2]
    r = _acc(x0, x1, x2, u0, u1, u2, Minv, k, c, beta, fc, f)
    loads[0, 0], loads[0, 1], loads[0, 2] = r[3], r[4], r[5]
    defl[0, 0], defl[0, 1], defl[0, 2] = x0, x1, x2
    for i in range(1, T):
        h = (t[i] - t[i - 1]) / substeps
        for _ in range(substeps):
            a = _acc(x0, x1, x2, u0, u1, u2, Minv, k, c, beta, fc, f)
            b = _acc(
                x0 + 0.5 * h * u0,
                x1 + 0.5 * h * u1,
                x2 + 0.5 * h * u2,
                u0 + 0.5 * h * a[0],
                u1 + 0.5 * h * a[1],
                u2 + 0.5 * h * a[2],
                Minv,
                k,
                c,
                beta,
                fc,
                f,
            )
            cc = _acc(
                x0 + 0.5 * h * (u0 + 0.5 * h * a[0]),
                x1 + 0.5 * h * (u1 + 0.5 * h * a[1]),
                x2 + 0.5 * h * (u2 + 0.5 * h * a[2]),
                u0 + 0.5 * h * b[0],
                u1 + 0.5 * h * b[1],
                u2 + 0.5 * h * b[2],
                Minv,
                k,
                c,
                beta,
                fc,
                f,
            )
            d = _acc(
                x0 + h * (u0 + 0.5 * h * b[0]),
                x1 + h * (u1 + 0.5 * h * b[1]),
                x2 + h * (u2 + 0.5 * h * b[2]),
                u0 + h * cc[0],
                u1 + h * cc[1],
                u2 + h * cc[2],
                Minv,
                k,
                c,
                beta,
                fc,
                f,
            )
            # velocities at the stages: v1 = u, v2 = u + h/2 a, v3 = u + h/2 b, v4 = u + h c
            x0 += h / 6.0 * (6.0 * u0 + h * (a[0] + b[0] + cc[0]))
            x1 += h / 6.0 * (6.0 * u1 + h * (a[1] + b[1] + cc[1]))
            x2 += h / 6.0 * (6.0 * u2 + h * (a[2] + b[2] + cc[2]))
            u0 += h / 6.0 * (a[0] + 2.0 * b[0] + 2.0 * cc[0] + d[0])
            u1 += h / 6.0 * (a[1] + 2.0 * b[1] + 2.0 * cc[1] + d[1])
            u2 += h / 6.0 * (a[2] + 2.0 * b[2] + 2.0 * cc[2] + d[2])
        r = _acc(x0, x1, x2, u0, u1, u2, Minv, k, c, beta, fc, f)
        loads[i, 0], loads[i, 1], loads[i, 2] = r[3], r[4], r[5]
        defl[i, 0], defl[i, 1], defl[i, 2] = x0, x1, x2
    return loads, defl


@njit(parallel=True, cache=True)
def integrate_many(M, k, c, beta, fc, f, q0, v0, t, lens, substeps):
    """:func:`integrate` for J cases at once (compiled, in parallel).

    All inputs have a leading case axis (J, ...); ``t`` is (J, Tmax) and
    ``lens`` (J,) the number of valid samples of each case. Returns the
    joint loads (J, Tmax, 3); samples past ``lens`` are zero.
    """
    J = M.shape[0]
    Tm = t.shape[1]
    out = np.zeros((J, Tm, 3))
    for j in prange(J):
        n = lens[j]
        loads, _ = integrate(
            M[j], k[j], c[j], beta[j], fc[j], f[j], q0[j], v0[j], t[j, :n], substeps
        )
        out[j, :n] = loads
    return out
