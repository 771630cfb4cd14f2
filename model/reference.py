"""Reference solution by numerical integration, for checking the exact path.

Builds ``M q'' + C q' + K q = Q`` on its own (it shares no assembly code with
:func:`model.simulate`: the rigid-body mass matrix about CJ is written out
here from the kinetic energy, Eq. 8 damping and the generalised loads too),
integrates it with ``scipy.integrate.solve_ivp`` (RK45, Dormand-Prince, as
the paper's Simscape run of Sec. 4.2, maximum step 1 ms) at tight
tolerances, one case at a time, and locates every peak at a root of the
signal's derivative. Envelope times come from a ``scipy.linalg.eig``
decomposition of the state matrix (not the kernels' characteristic
polynomial). Slow by design; used by the tests and the benchmark only.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import eig
from scipy.optimize import brentq

from .chi import Stiffness, stiffness_reference
from .conditions import DOF_SETS, FIDELITIES, Conditions
from .damping import KCPreset, LossFactor
from .mass import MassProperties

__all__ = ["reference_system", "reference_peaks"]


def _rigid_mass_matrix(m: float, I_cm: np.ndarray, r: np.ndarray) -> np.ndarray:
    """6x6 mass matrix about CJ for q = (u, theta): the CM moves by u + theta x r.

    T = 1/2 m |u' + w x r|^2 + 1/2 w.I_cm.w, so M_uu = m 1, M_uw = m [r x]^T
    (= -m [r x]), M_ww = I_cm + m (|r|^2 1 - r r^T) (parallel axes).
    """
    rx = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * rx
    M[3:, :3] = m * rx
    M[3:, 3:] = I_cm + m * (r @ r * np.eye(3) - np.outer(r, r))
    return M


def reference_system(
    joint,
    mass=None,
    conditions=None,
    *,
    fidelity="paper",
    dofs="planar",
    damping_coefficients=None,
    loss_factor=0.15,
    extrapolate=True,
):
    """The per-case matrices (M, k, c, q0, v0, Q) of the selected DoFs, built here.

    Returns a list of tuples, one per case.
    """
    if fidelity not in FIDELITIES or dofs not in DOF_SETS:
        raise ValueError(f"fidelity {fidelity!r} / dofs {dofs!r}")
    mass = MassProperties.fem_mockup() if mass is None else mass
    conditions = Conditions() if conditions is None else conditions
    if isinstance(joint, KCPreset):
        K6, C6 = joint.k6()[None], joint.c6()[None]
    elif isinstance(joint, Stiffness):
        K6, C6 = joint.as_array(), None
    else:
        K6, C6 = np.atleast_2d(stiffness_reference(joint, extrapolate=extrapolate)), None
    if damping_coefficients is not None:
        C6 = np.atleast_2d(np.asarray(damping_coefficients, float))
    m = np.atleast_1d(mass.mass)
    I = np.asarray(mass.inertia_cm, float).reshape(-1, 3, 3)
    r = np.atleast_2d(mass.cm)
    vel, disp = np.atleast_2d(conditions.velocity), np.atleast_2d(conditions.displacement)
    F, T = np.atleast_2d(conditions.force), np.atleast_2d(conditions.torque)
    N = max(len(K6), len(m), len(I), len(r), len(vel), len(disp), len(F), len(T))
    row = lambda a, i: a[i if len(a) > 1 else 0]  # noqa: E731
    sel = list(DOF_SETS[dofs])
    out = []
    for i in range(N):
        Mf = _rigid_mass_matrix(row(m, i), row(I, i), row(r, i))
        k = row(K6, i)
        if C6 is not None:
            c = row(C6, i)
        else:  # Eq. 8 with the Eq. 2 masses (the diagonal of the mass matrix about CJ)
            mj = np.diagonal(Mf)
            if isinstance(loss_factor, LossFactor):
                eta = loss_factor(np.sqrt(k / mj) / (2 * np.pi))
            else:
                eta = float(loss_factor)
            c = eta * np.sqrt(k * mj)
        f = row(F, i)
        Q = np.r_[f, row(T, i) + np.cross(row(r, i), f)]  # force at the CM, moved to CJ
        M = Mf[np.ix_(sel, sel)]
        if fidelity == "paper":
            M = np.diag(np.diagonal(M))
        out.append((M, k[sel], c[sel], row(disp, i)[sel], row(vel, i)[sel], Q[sel]))
    return out


def _peak(fun, dfun, t_grid):
    """max |y| on the grid, refined at the root of y' between the neighbours."""
    y = np.abs(fun(t_grid))
    i = int(np.argmax(y))
    best, tb = float(y[i]), float(t_grid[i])
    for a, b in ((max(i - 1, 0), i), (i, min(i + 1, len(t_grid) - 1))):
        ta, tb_ = t_grid[a], t_grid[b]
        if tb_ > ta and dfun(ta) * dfun(tb_) < 0:
            tr = brentq(dfun, ta, tb_, xtol=1e-14, rtol=1e-15)
            v = abs(float(fun(tr)))
            if v >= best:
                best, tb = v, tr
    return best, tb


def reference_peaks(
    joint,
    mass=None,
    conditions=None,
    *,
    fidelity: str = "paper",
    dofs: str = "planar",
    damping_coefficients=None,
    loss_factor=0.15,
    envelope=(0.5, 0.1),
    t_end: float = 5.0,
    rtol: float = 1e-11,
    atol: float = 1e-15,
    max_step: float = 1e-3,
) -> dict[str, np.ndarray]:
    """Peak |load| and |deflection| per DoF by RK45 integration, (N, n) each.

    Returns a dict with ``peak_load``, ``peak_time``, ``peak_deflection`` and
    ``envelope_times`` (N, n, P): the time after which the modal envelope
    ``sum_k |R_k| exp(Re(lambda_k) t)`` of the load's transient stays below
    p times its peak (NaN where the state matrix is defective, e.g. critical
    damping).
    """
    cases = reference_system(
        joint,
        mass,
        conditions,
        fidelity=fidelity,
        dofs=dofs,
        damping_coefficients=damping_coefficients,
        loss_factor=loss_factor,
    )
    N, n = len(cases), len(cases[0][1])
    out = {k: np.empty((N, n)) for k in ("peak_load", "peak_time", "peak_deflection")}
    out["envelope_times"] = np.full((N, n, len(envelope)), np.nan)
    for i, (M, k, c, q0, v0, Q) in enumerate(cases):
        Minv = np.linalg.inv(M)

        def acc(q, v, Minv=Minv, k=k, c=c, Q=Q):
            # q, v of shape (n,) or (n, T)
            ex = (slice(None),) + (None,) * (np.ndim(q) - 1)
            return Minv @ (Q[ex] - k[ex] * q - c[ex] * v)

        def rhs(_t, x, acc=acc):
            return np.concatenate([x[n:], acc(x[:n], x[n:])])

        sol = solve_ivp(
            rhs,
            (0.0, t_end),
            np.concatenate([q0, v0]),
            method="RK45",
            rtol=rtol,
            atol=atol,
            max_step=max_step,
            dense_output=True,
        ).sol
        ts = np.linspace(0.0, t_end, 60001)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -Minv * k
        A[n:, n:] = -Minv * c
        lam, V = eig(A)
        qss = Q / k
        defective = np.linalg.cond(V) > 1e8
        a = None if defective else np.linalg.solve(V, np.r_[q0 - qss, v0].astype(complex))
        for j in range(n):

            def load(t, j=j, k=k, c=c, sol=sol):
                x = sol(t)
                return k[j] * x[j] + c[j] * x[n + j]

            def dload(t, j=j, k=k, c=c, acc=acc, sol=sol):
                x = sol(t)
                return k[j] * x[n + j] + c[j] * acc(x[:n], x[n:])[j]

            pk, tp = _peak(load, dload, ts)
            out["peak_load"][i, j], out["peak_time"][i, j] = pk, tp
            out["peak_deflection"][i, j] = _peak(
                lambda t, j=j, sol=sol: sol(t)[j], lambda t, j=j, sol=sol: sol(t)[n + j], ts
            )[0]
            if a is None:
                continue
            R = (k[j] * V[j] + c[j] * V[n + j]) * a  # residues of the load's transient
            ytr = lambda t, j=j, Q=Q: load(t) - Q[j]  # noqa: E731
            ptr = _peak(ytr, dload, ts)[0]

            def B(t, R=R, lam=lam):
                return float(np.sum(np.abs(R) * np.exp(lam.real * t)))

            for p_, frac in enumerate(envelope):
                target = frac * ptr
                if B(0.0) <= target:
                    out["envelope_times"][i, j, p_] = 0.0
                    continue
                hi = 1.0
                while B(hi) > target:
                    hi *= 2.0
                out["envelope_times"][i, j, p_] = brentq(
                    lambda t, target=target: B(t) - target, 0.0, hi, xtol=1e-13
                )
    return out
