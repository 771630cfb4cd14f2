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
Loan's block-triangular identity). :func:`propagate_sensitivities` runs the
state and every parameter's derivative together in one compiled loop: the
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
    "propagate_sensitivities",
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
def propagate_sensitivities(Phi, dPhi, z0, dz0, T):
    """The state (T, 6) from ``z0`` and its derivatives (T, m, 6) from ``dz0`` (m, 6).

    ``z_{n+1} = Phi z_n`` and ``dz_{n+1} = Phi dz_n + dPhi[p] z_n`` for each of
    the ``m`` directions ``p`` (``dPhi`` is (m, 6, 6)).
    """
    m = dPhi.shape[0]
    z = np.empty((T, 6))
    dz = np.empty((T, m, 6))
    for a in range(6):
        z[0, a] = z0[a]
        for p in range(m):
            dz[0, p, a] = dz0[p, a]
    for i in range(1, T):
        for a in range(6):
            s = 0.0
            for j in range(6):
                s += Phi[a, j] * z[i - 1, j]
            z[i, a] = s
        for p in range(m):
            for a in range(6):
                s = 0.0
                for j in range(6):
                    s += Phi[a, j] * dz[i - 1, p, j] + dPhi[p, a, j] * z[i - 1, j]
                dz[i, p, a] = s
    return z, dz
