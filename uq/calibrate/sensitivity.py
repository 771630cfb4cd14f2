"""Exact parameter sensitivities of the linear model's free response (for the Jacobian).

The linear hypotheses' response after latch is ``s_n = Phi^n s_0`` for the
mechanical state ``s = [q (3), v (3)]`` (:func:`.forward.transition_matrix`,
its 6 x 6 block), with ``Phi = exp(A h)`` and
``A = [[0, I], [-M^-1 K, -M^-1 C]]``. Its derivative along a parameter that
moves ``M``, ``K``, ``C`` by ``dM``, ``dK``, ``dC`` is again the solution of a
linear recursion,

    ds_{n+1} = Phi ds_n + dPhi s_n,

with ``dPhi`` the Frechet derivative of the matrix exponential along
``dA h``: the upper right block of ``exp([[A h, dA h], [0, A h]])`` (Van
Loan's block-triangular identity). :func:`sensitivity_outputs` runs the
state and every parameter's derivative together in one compiled loop and
returns the loads and deflections the residual is made of: the
Jacobian of the variable projection then costs about one more evaluation of
the residual, where forward differences cost one per parameter (and carry a
truncation error of their step).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .forward import _expm

__all__ = [
    "state_matrix",
    "state_matrix_derivative",
    "transition_derivative",
    "propagate_states",
    "sensitivity_outputs",
    "basis_channels",
    "assemble_rows",
]


def state_matrix(M: np.ndarray, k: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Mechanical state matrix (6, 6) of ``M q'' + C q' + K q = 0`` (K, C diagonal)."""
    Minv = np.linalg.inv(M)
    A = np.zeros((6, 6))
    A[0:3, 3:6] = np.eye(3)
    A[3:6, 0:3] = -Minv * k[None, :]
    A[3:6, 3:6] = -Minv * c[None, :]
    return A


def state_matrix_derivative(M, k, c, dM, dk, dc) -> np.ndarray:
    """Derivative (6, 6) of :func:`state_matrix` along ``(dM, dk, dc)``."""
    Minv = np.linalg.inv(M)
    dMinv = -Minv @ dM @ Minv
    dA = np.zeros((6, 6))
    dA[3:6, 0:3] = -(dMinv * k[None, :] + Minv * dk[None, :])
    dA[3:6, 3:6] = -(dMinv * c[None, :] + Minv * dc[None, :])
    return dA


def transition_derivative(A: np.ndarray, dA: np.ndarray, h: float) -> np.ndarray:
    """Frechet derivative of ``exp(A h)`` along ``dA h`` (6, 6), by Van Loan's block identity."""
    n = A.shape[0]
    B = np.zeros((2 * n, 2 * n))
    B[:n, :n] = A * h
    B[n:, n:] = A * h
    B[:n, n:] = dA * h
    return _expm(B)[:n, n:]


@njit(cache=True)
def propagate_states(Phi, S0, T):
    """States (T, 6, m) from the initial states S0 (6, m) by the transition Phi (6, 6).

    :func:`.forward.propagate_linear` with the loops ordered so that the innermost
    runs over the contiguous column axis (vectorised by the compiler).
    """
    n, m = S0.shape
    out = np.zeros((T, n, m))
    out[0] = S0
    for i in range(1, T):
        for a in range(n):
            for j in range(n):
                f = Phi[a, j]
                for b in range(m):
                    out[i, a, b] += f * out[i - 1, j, b]
    return out


@njit(cache=True)
def sensitivity_outputs(Phi, dPhi, z0, dz0, ys, dys, k, c, dk, dc, T):
    """Loads and deflections of the free response and their derivatives, in one pass.

    The state is ``s_n = ys + z_n`` with ``z_{n+1} = Phi z_n`` (``ys`` the static
    deflection of a bias load), its derivative along direction ``p``
    ``ds_n = dys[p] + dz_n[p]`` with ``dz_{n+1} = Phi dz_n + dPhi[p] z_n``. Returns
    ``Fz, Ty`` (T,) (``k_j q_j + c_j v_j`` of z and theta), ``q`` (T, 3), and their
    derivatives ``dFz, dTy`` (T, m) and ``dq`` (T, 3, m), with ``dk, dc`` (m, 3).
    """
    m = dPhi.shape[0]
    Fz = np.empty(T)
    Ty = np.empty(T)
    q = np.empty((T, 3))
    dFz = np.empty((T, m))
    dTy = np.empty((T, m))
    dq = np.empty((T, 3, m))
    z = z0.copy()
    zn = np.empty(6)
    dz = dz0.copy()
    dzn = np.empty((m, 6))
    for i in range(T):
        if i > 0:
            for a in range(6):
                s = 0.0
                for j in range(6):
                    s += Phi[a, j] * z[j]
                zn[a] = s
            for p in range(m):
                for a in range(6):
                    s = 0.0
                    for j in range(6):
                        s += Phi[a, j] * dz[p, j] + dPhi[p, a, j] * z[j]
                    dzn[p, a] = s
            z[:] = zn
            dz[:, :] = dzn
        s1, s2, s4, s5 = ys[1] + z[1], ys[2] + z[2], ys[4] + z[4], ys[5] + z[5]
        Fz[i] = k[1] * s1 + c[1] * s4
        Ty[i] = k[2] * s2 + c[2] * s5
        q[i, 0] = ys[0] + z[0]
        q[i, 1] = s1
        q[i, 2] = s2
        for p in range(m):
            d1 = dys[p, 1] + dz[p, 1]
            d2 = dys[p, 2] + dz[p, 2]
            d4 = dys[p, 4] + dz[p, 4]
            d5 = dys[p, 5] + dz[p, 5]
            dFz[i, p] = dk[p, 1] * s1 + k[1] * d1 + dc[p, 1] * s4 + c[1] * d4
            dTy[i, p] = dk[p, 2] * s2 + k[2] * d2 + dc[p, 2] * s5 + c[2] * d5
            dq[i, 0, p] = dys[p, 0] + dz[p, 0]
            dq[i, 1, p] = d1
            dq[i, 2, p] = d2
    return Fz, Ty, q, dFz, dTy, dq


@njit(cache=True)
def basis_channels(Phi, S0, Y, sgn, k, c, g, b, T):
    """Load-cell channels (T, m) and deflections (T, 3, m) of the linear basis, in one pass.

    Column ``j`` is the state ``Y[:, j] + sgn[j] Phi^n S0[:, j]`` (a unit initial
    condition: ``Y = 0``, ``sgn = 1``; a unit bias load: its static deflection ``Y`` minus
    the free response from it, ``sgn = -1``); the joint loads ``F_z = k_z q_z + c_z v_z``,
    ``T_y = k_theta q_theta + c_theta v_theta`` become the channels of Eq. 20,
    ``ch0 = (F_z / 2 + T_y / b) (1 + g)``, ``ch1 = F_z / 2 - T_y / b``.
    """
    m = S0.shape[1]
    ch0 = np.empty((T, m))
    ch1 = np.empty((T, m))
    q = np.empty((T, 3, m))
    s = S0.copy()
    sn = np.empty((6, m))
    for i in range(T):
        if i > 0:
            for a in range(6):
                for jj in range(m):
                    sn[a, jj] = 0.0
                for j in range(6):
                    f = Phi[a, j]
                    for jj in range(m):
                        sn[a, jj] += f * s[j, jj]
            s[:, :] = sn
        for jj in range(m):
            q0 = Y[0, jj] + sgn[jj] * s[0, jj]
            q1 = Y[1, jj] + sgn[jj] * s[1, jj]
            q2 = Y[2, jj] + sgn[jj] * s[2, jj]
            v1 = Y[4, jj] + sgn[jj] * s[4, jj]
            v2 = Y[5, jj] + sgn[jj] * s[5, jj]
            Fz = k[1] * q1 + c[1] * v1
            Ty = k[2] * q2 + c[2] * v2
            ch0[i, jj] = (0.5 * Fz + Ty / b) * (1.0 + g)
            ch1[i, jj] = 0.5 * Fz - Ty / b
            q[i, 0, jj] = q0
            q[i, 1, jj] = q1
            q[i, 2, jj] = q2
    return ch0, ch1, q


@njit(cache=True, inline="always")
def _whiten_into(out, row, ch, a, s):
    """Rows ``row...`` of ``out``: channel ``ch`` (T, m) through the AR filter ``a`` over ``s``,
    its first ``len(a) - 1`` samples dropped; the next free row."""
    T, m = ch.shape
    p = a.shape[0] - 1
    for t in range(p, T):
        for jj in range(m):
            e = 0.0
            for j in range(p + 1):
                e += a[j] * ch[t - j, jj]
            out[row, jj] = e / s
        row += 1
    return row


@njit(cache=True)
def assemble_rows(ch0, ch1, q, a0, s0, a1, s1, fx, fz, fth, psig, npre0, npre1):
    """The residual-space rows of predictions (what ``FitProblem._to_space`` stacks).

    The whitened load-cell channels (the AR filters ``a0``, ``a1``, first ``p`` samples
    dropped, over the innovations' sigma), the camera channels at their frames (``fx``,
    ``fz``, ``fth``) demeaned and over their sigma, and zeros for the pre-latch rows
    (``npre0``, ``npre1`` of them: the model predicts no load there).
    """
    T, m = ch0.shape
    p0 = a0.shape[0] - 1
    p1 = a1.shape[0] - 1
    n = (T - p0) + (T - p1) + fx.shape[0] + fz.shape[0] + fth.shape[0] + npre0 + npre1
    out = np.zeros((n, m))
    row = _whiten_into(out, 0, ch0, a0, s0)
    row = _whiten_into(out, row, ch1, a1, s1)
    for ax in range(3):
        fr = fx if ax == 0 else (fz if ax == 1 else fth)
        nf = fr.shape[0]
        if nf == 0:
            continue
        for jj in range(m):
            mu = 0.0
            for i in range(nf):
                mu += q[fr[i], ax, jj]
            mu /= nf
            for i in range(nf):
                out[row + i, jj] = (q[fr[i], ax, jj] - mu) / psig[ax]
        row += nf
    return out
