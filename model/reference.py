"""Reference solution by numerical integration, for checking the exact path.

Integrates ``M q'' + C q' + K q = Q`` with ``scipy.integrate.solve_ivp``
(RK45, Dormand-Prince, as the paper's Simscape run of Sec. 4.2, maximum step
1 ms) at tight tolerances, one case at a time. It is slow by design and is
used only by the tests and the benchmark; the exact path is
:func:`model.simulate`.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from .assembly import _assemble

__all__ = ["reference_peaks"]


def _refined_max(sol, t_grid, y_of):
    vals = np.abs(y_of(sol.sol(t_grid)))
    i = int(np.argmax(vals))
    lo, hi = t_grid[max(i - 1, 0)], t_grid[min(i + 1, len(t_grid) - 1)]
    if hi <= lo:
        return float(vals[i]), float(t_grid[i])
    res = minimize_scalar(
        lambda tt: -abs(float(y_of(sol.sol(tt)))),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-12},
    )
    if -res.fun > vals[i]:
        return float(-res.fun), float(res.x)
    return float(vals[i]), float(t_grid[i])


def reference_peaks(
    joint,
    mass=None,
    conditions=None,
    *,
    fidelity: str = "paper",
    dofs: str = "planar",
    damping_coefficients=None,
    loss_factor=0.15,
    t_end: float = 5.0,
    rtol: float = 1e-11,
    atol: float = 1e-15,
    max_step: float = 1e-3,
) -> dict[str, np.ndarray]:
    """Peak |load| and |deflection| per DoF by RK45 integration, (N, n) each.

    Returns a dict with ``peak_load``, ``peak_time`` and ``peak_deflection``.
    """
    sys = _assemble(joint, mass, conditions, fidelity, dofs, damping_coefficients, loss_factor)
    N, n = sys.k.shape
    out = {k: np.empty((N, n)) for k in ("peak_load", "peak_time", "peak_deflection")}
    for i in range(N):
        M, k, c, Q = sys.M[i], sys.k[i], sys.c[i], sys.Q[i]
        Minv = np.linalg.inv(M)

        def rhs(_t, x, Minv=Minv, k=k, c=c, Q=Q):
            q, v = x[:n], x[n:]
            return np.concatenate([v, Minv @ (Q - k * q - c * v)])

        sol = solve_ivp(
            rhs,
            (0.0, t_end),
            np.concatenate([sys.q0[i], sys.v0[i]]),
            method="RK45",
            rtol=rtol,
            atol=atol,
            max_step=max_step,
            dense_output=True,
        )
        if not sol.success:  # pragma: no cover
            raise RuntimeError(sol.message)
        ts = np.unique(np.concatenate([sol.t, np.linspace(0, t_end, 20 * len(sol.t))]))
        for j in range(n):
            pk, tp = _refined_max(sol, ts, lambda x, j=j, k=k, c=c: k[j] * x[j] + c[j] * x[n + j])
            out["peak_load"][i, j], out["peak_time"][i, j] = pk, tp
            out["peak_deflection"][i, j] = _refined_max(sol, ts, lambda x, j=j: x[j])[0]
    return out
