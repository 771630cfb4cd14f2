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

#: Local error tolerance of a refined sample (:func:`integrate_stribeck`).
LOCAL_TOL = 1e-6
#: Change of a friction force over one sample, relative to its level, above which the
#: sample's substeps are refined (a velocity reversal or the static peak's steep part).
SWITCH_FRACTION = 3e-3

__all__ = [
    "integrate",
    "integrate_many",
    "integrate_stribeck",
    "integrate_many_stribeck",
    "integrate_form",
    "integrate_many_form",
    "choose_substeps",
    "propagate_linear",
    "transition_matrix",
    "Q_REF",
    "V_EPS",
]


@njit(cache=True, inline="always")
def _peak(u, pe):
    """Shape of the static peak over the velocity ratio ``u = v / v_s``: ``1 / (1 + |u|^pe)``
    (1 at rest); ``pe = 2`` the Lorentzian of Hess and Soom 1990, the fit's law; other
    exponents are the model-form alternatives of :mod:`.modelform`."""
    if pe == 2.0:
        return 1.0 / (1.0 + u * u)
    if pe == 4.0:
        u2 = u * u
        return 1.0 / (1.0 + u2 * u2)
    return 1.0 / (1.0 + abs(u) ** pe)


@njit(cache=True, inline="always")
def _acc(q0, q1, q2, v0, v1, v2, Minv, k, c, beta, gam, fc, fs, vs, pe, ve, f):
    """Accelerations and joint loads of the 3 planar DoFs (x, z, theta).

    Elastic load ``k q (1 + beta r^2 + gam r^4)``, ``r = q / Q_REF`` (``gam = 0``: the
    fit's cubic law). Dry friction ``fc (1 + fs / (1 + |v / vs|^pe)) tanh(v / ve)``: the
    Coulomb level ``fc`` under a static peak ``(1 + fs) fc`` that falls off over the
    velocity ``vs`` (``pe = 2``: the Lorentzian Stribeck curve of Hess and Soom; ``fs =
    0``: Coulomb friction).
    """
    q = (q0, q1, q2)
    v = (v0, v1, v2)
    l0 = l1 = l2 = 0.0
    for j in range(3):
        r = q[j] / Q_REF[j]
        r2 = r * r
        el = k[j] * q[j] * (1.0 + beta[j] * r2 + gam[j] * r2 * r2)
        fr = 0.0
        if fc[j] != 0.0:
            fr = fc[j] * math.tanh(v[j] / ve[j])
            if fs[j] != 0.0:
                u = v[j] / vs[j]
                fr *= 1.0 + fs[j] * _peak(u, pe[j])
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


@njit(cache=True, inline="always")
def _rk4(x0, x1, x2, u0, u1, u2, h, n, Minv, k, c, beta, gam, fc, fs, vs, pe, ve, f):
    """``n`` classical RK4 steps of size ``h`` from the state (x, u); the new state."""
    for _ in range(n):
        a = _acc(x0, x1, x2, u0, u1, u2, Minv, k, c, beta, gam, fc, fs, vs, pe, ve, f)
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
            gam,
            fc,
            fs,
            vs,
            pe,
            ve,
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
            gam,
            fc,
            fs,
            vs,
            pe,
            ve,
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
            gam,
            fc,
            fs,
            vs,
            pe,
            ve,
            f,
        )
        # velocities at the stages: v1 = u, v2 = u + h/2 a, v3 = u + h/2 b, v4 = u + h c
        x0 += h / 6.0 * (6.0 * u0 + h * (a[0] + b[0] + cc[0]))
        x1 += h / 6.0 * (6.0 * u1 + h * (a[1] + b[1] + cc[1]))
        x2 += h / 6.0 * (6.0 * u2 + h * (a[2] + b[2] + cc[2]))
        u0 += h / 6.0 * (a[0] + 2.0 * b[0] + 2.0 * cc[0] + d[0])
        u1 += h / 6.0 * (a[1] + 2.0 * b[1] + 2.0 * cc[1] + d[1])
        u2 += h / 6.0 * (a[2] + 2.0 * b[2] + 2.0 * cc[2] + d[2])
    return x0, x1, x2, u0, u1, u2


@njit(cache=True)
def integrate_stribeck(
    M, k, c, beta, fc, fs, vs, ve, f, q0, v0, t, substeps, pattern, tol=LOCAL_TOL, max_level=10
):
    """:func:`integrate_form` with the fit's laws: cubic hardening, Lorentzian peak."""
    return integrate_form(
        M,
        k,
        c,
        beta,
        np.zeros(3),
        fc,
        fs,
        vs,
        np.full(3, 2.0),
        ve,
        f,
        q0,
        v0,
        t,
        substeps,
        pattern,
        tol,
        max_level,
    )


@njit(cache=True)
def integrate_form(
    M,
    k,
    c,
    beta,
    gam,
    fc,
    fs,
    vs,
    pe,
    ve,
    f,
    q0,
    v0,
    t,
    substeps,
    pattern,
    tol=LOCAL_TOL,
    max_level=10,
):
    """Joint loads (T, 3) and deflections (T, 3) at times ``t`` (t[0] = 0), friction peak.

    ``gam`` (3,) the quintic coefficient of the elastic law and ``pe`` (3,) the exponent of
    the friction peak's shape (:func:`_acc`; 0 and 2 are the fit's laws, other values the
    model-form alternatives of :mod:`.modelform`).

    As :func:`integrate`, with the friction's static peak (ratio ``fs`` and velocity
    scale ``vs``, (3,)), its sign's regularisation width ``ve`` (3,), and the number of
    RK4 substeps chosen per sample where the friction switches. Each sample is stepped
    with ``substeps`` substeps; where a friction force changes over it by more than
    ``SWITCH_FRACTION`` of its level (a velocity reversal, or the peak's steep part),
    the count is doubled until the end states of ``n`` and ``2 n`` substeps differ by
    less than ``tol`` in the local error norm ``max_j (|dq_j| + |dv_j| / w_j) / A_j``
    (``w_j`` the DoF's undamped frequency, ``A_j`` the amplitude of the initial state),
    up to ``2**max_level`` times ``substeps``. ``pattern`` (T,) int: the substep count
    of each sample; where it is positive on entry it is used as given (a frozen pattern,
    so that finite differences of the parameters see a smooth function), where it is 0
    it is chosen and written.
    """
    Minv = np.linalg.inv(M)
    T = t.shape[0]
    loads = np.empty((T, 3))
    defl = np.empty((T, 3))
    w = np.empty(3)
    A = np.empty(3)
    for j in range(3):
        w[j] = math.sqrt(max(k[j], 1e-300) / max(M[j, j], 1e-300))
        A[j] = abs(q0[j]) + abs(v0[j]) / w[j] + 1e-12 * Q_REF[j]
    fric = fc[1] != 0.0 or fc[2] != 0.0 or fc[0] != 0.0
    x0, x1, x2 = q0[0], q0[1], q0[2]
    u0, u1, u2 = v0[0], v0[1], v0[2]
    r = _acc(x0, x1, x2, u0, u1, u2, Minv, k, c, beta, gam, fc, fs, vs, pe, ve, f)
    loads[0, 0], loads[0, 1], loads[0, 2] = r[3], r[4], r[5]
    defl[0, 0], defl[0, 1], defl[0, 2] = x0, x1, x2
    for i in range(1, T):
        dt = t[i] - t[i - 1]
        n = pattern[i]
        if n > 0:
            s = _rk4(
                x0, x1, x2, u0, u1, u2, dt / n, n, Minv, k, c, beta, gam, fc, fs, vs, pe, ve, f
            )
        else:
            n = substeps
            s = _rk4(
                x0, x1, x2, u0, u1, u2, dt / n, n, Minv, k, c, beta, gam, fc, fs, vs, pe, ve, f
            )
            if fric:
                # friction at both ends of the sample: a switch inside it?
                sw = False
                for j in range(3):
                    if fc[j] != 0.0:
                        vj0 = (u0, u1, u2)[j]
                        vj1 = (s[3], s[4], s[5])[j]
                        g0 = math.tanh(vj0 / ve[j])
                        g1 = math.tanh(vj1 / ve[j])
                        if fs[j] != 0.0:
                            g0 *= 1.0 + fs[j] * _peak(vj0 / vs[j], pe[j])
                            g1 *= 1.0 + fs[j] * _peak(vj1 / vs[j], pe[j])
                        if abs(g1 - g0) > SWITCH_FRACTION * (1.0 + abs(fs[j])):
                            sw = True
                if sw:
                    for _lev in range(max_level):
                        s2 = _rk4(
                            x0,
                            x1,
                            x2,
                            u0,
                            u1,
                            u2,
                            dt / (2 * n),
                            2 * n,
                            Minv,
                            k,
                            c,
                            beta,
                            gam,
                            fc,
                            fs,
                            vs,
                            pe,
                            ve,
                            f,
                        )
                        e = 0.0
                        for j in range(3):
                            ej = (abs(s2[j] - s[j]) + abs(s2[3 + j] - s[3 + j]) / w[j]) / A[j]
                            e = max(e, ej)
                        s = s2
                        n *= 2
                        if e < tol:
                            break
            pattern[i] = n
        x0, x1, x2, u0, u1, u2 = s
        r = _acc(x0, x1, x2, u0, u1, u2, Minv, k, c, beta, gam, fc, fs, vs, pe, ve, f)
        loads[i, 0], loads[i, 1], loads[i, 2] = r[3], r[4], r[5]
        defl[i, 0], defl[i, 1], defl[i, 2] = x0, x1, x2
    return loads, defl


@njit(cache=True)
def integrate(M, k, c, beta, fc, f, q0, v0, t, substeps):
    """Joint loads (T, 3) and deflections (T, 3) at times ``t`` (t[0] = 0).

    M (3, 3) mass matrix about CJ for (x, z, theta); k, c, beta, fc, f (3,)
    stiffness, damping, cubic coefficient, Coulomb level, constant load;
    q0, v0 initial deflection and velocity; ``substeps`` RK4 substeps per sample,
    refined where the friction switches (:func:`integrate_stribeck`: no peak, the sign
    regularised over :data:`V_EPS`).
    """
    pattern = np.zeros(t.shape[0], np.int64)
    return integrate_stribeck(
        M, k, c, beta, fc, np.zeros(3), np.ones(3), V_EPS, f, q0, v0, t, substeps, pattern
    )


@njit(cache=True)
def integrate_many_stribeck(M, k, c, beta, fc, fs, vs, ve, f, q0, v0, t, lens, substeps, pattern):
    """:func:`integrate_many_form` with the fit's laws (cubic hardening, Lorentzian peak)."""
    J = M.shape[0]
    return integrate_many_form(
        M,
        k,
        c,
        beta,
        np.zeros((J, 3)),
        fc,
        fs,
        vs,
        np.full((J, 3), 2.0),
        ve,
        f,
        q0,
        v0,
        t,
        lens,
        substeps,
        pattern,
    )


@njit(cache=True)
def integrate_many_form(
    M, k, c, beta, gam, fc, fs, vs, pe, ve, f, q0, v0, t, lens, substeps, pattern
):
    """:func:`integrate_form` for J cases at once (compiled; serial, the cores are shared).

    All inputs have a leading case axis (J, ...); ``t`` and ``pattern`` are (J, Tmax)
    and ``lens`` (J,) the number of valid samples of each case (``pattern`` as in
    :func:`integrate_stribeck`: zeros are chosen and written, positive counts used).
    Returns the joint loads and the deflections, each (J, Tmax, 3); samples past
    ``lens`` are zero.
    """
    J = M.shape[0]
    Tm = t.shape[1]
    out = np.zeros((J, Tm, 3))
    dfl = np.zeros((J, Tm, 3))
    for j in range(J):
        n = lens[j]
        pj = pattern[j, :n].copy()
        loads, defl = integrate_form(
            M[j],
            k[j],
            c[j],
            beta[j],
            gam[j],
            fc[j],
            fs[j],
            vs[j],
            pe[j],
            ve[j],
            f[j],
            q0[j],
            v0[j],
            t[j, :n],
            substeps,
            pj,
        )
        pattern[j, :n] = pj
        out[j, :n] = loads
        dfl[j, :n] = defl
    return out, dfl


@njit(cache=True)
def integrate_many(M, k, c, beta, fc, f, q0, v0, t, lens, substeps):
    """:func:`integrate` for J cases at once (see :func:`integrate_many_stribeck`)."""
    J = M.shape[0]
    pattern = np.zeros(t.shape, np.int64)
    ve = np.empty((J, 3))
    for j in range(J):
        ve[j] = V_EPS
    return integrate_many_stribeck(
        M,
        k,
        c,
        beta,
        fc,
        np.zeros((J, 3)),
        np.ones((J, 3)),
        ve,
        f,
        q0,
        v0,
        t,
        lens,
        substeps,
        pattern,
    )


def choose_substeps(
    M,
    k,
    c,
    beta,
    fc,
    f,
    q0,
    v0,
    t,
    tol=1e-4,
    max_substeps=256,
    fs=None,
    vs=None,
    ve=None,
    gam=None,
    pe=None,
):
    """Smallest power-of-two base substep count whose RK4 loads meet ``tol``.

    The error of the solution with ``n`` substeps is estimated by step
    doubling, ``|L_n - L_2n| * 16 / 15`` relative to ``max |L_2n|`` (RK4 is
    fourth order), each with its own refinement where the friction switches
    (:func:`integrate_stribeck`). Inputs as for :func:`integrate_many` (a leading
    case axis), and the friction peak ``fs``, ``vs`` (J, 3) (None: no peak); the
    worst case decides; ``ve`` (J, 3) the sign's regularisation (None: :data:`V_EPS`);
    ``gam``, ``pe`` (J, 3) the law-form constants of :func:`integrate_form` (None: the
    fit's laws).

    Returns
    -------
    n : int
    err : float
        The estimated relative error at ``n``.
    """
    J = M.shape[0]
    fs = np.zeros((J, 3)) if fs is None else np.ascontiguousarray(fs, dtype=float)
    vs = np.ones((J, 3)) if vs is None else np.ascontiguousarray(vs, dtype=float)
    ve = np.tile(V_EPS, (J, 1)) if ve is None else np.ascontiguousarray(ve, dtype=float)
    gam = np.zeros((J, 3)) if gam is None else np.ascontiguousarray(gam, dtype=float)
    pe = np.full((J, 3), 2.0) if pe is None else np.ascontiguousarray(pe, dtype=float)
    lens = np.array([t.shape[1]] * J, np.int64)

    def run(n):
        pat = np.zeros(t.shape, np.int64)
        return integrate_many_form(
            M, k, c, beta, gam, fc, fs, vs, pe, ve, f, q0, v0, t, lens, n, pat
        )[0]

    n = 1
    L1 = run(n)
    while True:
        L2 = run(2 * n)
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
