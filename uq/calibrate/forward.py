"""Forward model of one bench run after latch, for the effect library.

The planar DoFs x, z, theta of the chaser on the joint (Sec. 5.1), joint
loads measured by two load cells (Eq. 20); effect laws in
:mod:`.effects`.

* Linear hypotheses: :func:`propagate_linear`, the exact discrete-time
  solution (matrix exponential of the state matrix over one sample, the
  constant loads carried as states), no time-stepping error.
* Nonlinear hypotheses (cubic stiffness, friction): compiled fixed-step RK4,
  :func:`integrate`, with the number of substeps per sample chosen by
  :func:`choose_substeps` from a measured error bound (step doubling,
  Richardson estimate) so that the relative error of the loads is below a
  tolerance; the tests check it against :func:`scipy.integrate.solve_ivp`
  at tight tolerance.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .effects import Q_REF, V_EPS

__all__ = [
    "integrate",
    "integrate_many",
    "choose_substeps",
    "propagate_linear",
    "transition_matrix",
    "Q_REF",
    "V_EPS",
]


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


@njit(cache=True)
def integrate_many(M, k, c, beta, fc, f, q0, v0, t, lens, substeps):
    """:func:`integrate` for J cases at once (compiled; serial, the cores are shared).

    All inputs have a leading case axis (J, ...); ``t`` is (J, Tmax) and
    ``lens`` (J,) the number of valid samples of each case. Returns the
    joint loads and the deflections, each (J, Tmax, 3); samples past
    ``lens`` are zero.
    """
    J = M.shape[0]
    Tm = t.shape[1]
    out = np.zeros((J, Tm, 3))
    dfl = np.zeros((J, Tm, 3))
    for j in range(J):
        n = lens[j]
        loads, defl = integrate(
            M[j], k[j], c[j], beta[j], fc[j], f[j], q0[j], v0[j], t[j, :n], substeps
        )
        out[j, :n] = loads
        dfl[j, :n] = defl
    return out, dfl


def choose_substeps(M, k, c, beta, fc, f, q0, v0, t, tol=1e-4, max_substeps=256):
    """Smallest power-of-two substep count whose RK4 loads meet ``tol``.

    The error of the solution with ``n`` substeps is estimated by step
    doubling, ``|L_n - L_2n| * 16 / 15`` relative to ``max |L_2n|`` (RK4 is
    fourth order). Inputs as for :func:`integrate_many` (a leading case
    axis); the worst case decides.

    Returns
    -------
    n : int
    err : float
        The estimated relative error at ``n``.
    """
    lens = np.array([t.shape[1]] * M.shape[0], np.int64)
    n = 1
    L1 = integrate_many(M, k, c, beta, fc, f, q0, v0, t, lens, n)[0]
    while True:
        L2 = integrate_many(M, k, c, beta, fc, f, q0, v0, t, lens, 2 * n)[0]
        scale = np.abs(L2).max(axis=(1, 2)) + 1e-300
        err = float(np.max(np.abs(L1 - L2).max(axis=(1, 2)) / scale) * 16.0 / 15.0)
        if (err < tol and np.all(np.isfinite(L1))) or 2 * n >= max_substeps:
            return (n if err < tol else 2 * n), err
        n, L1 = 2 * n, L2


def transition_matrix(M, k, c, h):
    """Exact one-sample transition (9, 9) of the linear planar model.

    State ``[q (3), v (3), f (3)]`` with ``M q'' + C q' + K q = f`` and the
    constant load ``f`` carried as a state; the matrix exponential by
    scaling and squaring of a degree-18 Taylor series (:func:`_expm`).
    """
    Minv = np.linalg.inv(M)
    A = np.zeros((9, 9))
    A[0:3, 3:6] = np.eye(3)
    A[3:6, 0:3] = -Minv * k[None, :]
    A[3:6, 3:6] = -Minv * c[None, :]
    A[3:6, 6:9] = Minv
    return _expm(A * h)


@njit(cache=True)
def _expm(A):
    """exp(A) of a small matrix: scaling to norm <= 0.5, Taylor to degree 18, squaring."""
    n = A.shape[0]
    nrm = np.max(np.sum(np.abs(A), axis=0))
    s = 0
    while nrm > 0.5:
        nrm *= 0.5
        s += 1
    B = A / (2.0**s)
    E = np.eye(n)
    term = np.eye(n)
    for j in range(1, 19):
        term = term @ B / j
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


@njit(cache=True)
def propagate_linear(Phi, S0, T):
    """States (T, 9, m) from the initial states S0 (9, m) by the transition Phi."""
    n, m = S0.shape
    out = np.empty((T, n, m))
    for a in range(n):
        for b in range(m):
            out[0, a, b] = S0[a, b]
    for i in range(1, T):
        for a in range(n):
            for b in range(m):
                s = 0.0
                for j in range(n):
                    s += Phi[a, j] * out[i - 1, j, b]
                out[i, a, b] = s
    return out
