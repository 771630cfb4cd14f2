"""The fit of a linear hypothesis by variable projection (partner: :mod:`.nlfit`).

A hypothesis whose effects are all linear (:data:`.effects.EFFECTS`, ``linear``)
predicts a response linear in each run's initial conditions and in a bias
load. Those are solved exactly by linear least squares inside the nonlinear
fit of the outer parameters (the k and c log-scales per design group and the
effect parameters): variable projection (Golub and Pereyra). The forward
model is the exact discrete-time solution (the transition matrix of the
mechanical state, :func:`.forward.transition_matrix`); the outer Jacobian is
exact too (:func:`linear_jacobian`, the state's sensitivities by linear
recursions, :mod:`.sensitivity`), in Kaufman's form. The minimiser is the
bounded Levenberg-Marquardt of :mod:`.solver`; the covariance of the outer and
linear parameters together comes from the block Gram matrix.

The residual space (whitened load cells, scaled camera frames, pre-latch
noise) and the parameter space are the problem's (:class:`.engine.FitProblem`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .effects import BIAS_UNITS, bias_params
from .fitresult import IC_UNITS, Fit
from .forward import transition_matrix
from .sensitivity import (
    basis_channels,
    sensitivity_outputs,
    state_matrix,
    state_matrix_derivative,
    transition_derivative,
)
from .solver import levenberg_marquardt

if TYPE_CHECKING:  # annotations only: the problem calls this module
    from .engine import FitProblem, RunData

__all__ = [
    "LINEAR_JACOBIAN",
    "VPSolve",
    "fit_linear",
    "linear_basis",
    "linear_jacobian",
    "solve_vp",
]

#: Jacobian of the linear (variable projection) fits: "exact" (:func:`linear_jacobian`,
#: the state's sensitivities) or "forward" (forward differences, one residual per parameter;
#: kept for the comparison in ``benchmarks/bench_calibrate.py --linear-jacobian``).
LINEAR_JACOBIAN = "exact"


@dataclass
class VPSolve:
    """One variable-projection solve (:func:`solve_vp`)."""

    p: dict
    effects: tuple[str, ...]
    r: np.ndarray
    coef: np.ndarray
    blocks: list
    raw: list
    phys: list  # per run (M, k, c, Phi)
    G: np.ndarray  # the scaled Gram matrix of the linear parameters' columns
    d: np.ndarray  # its scaling


def linear_basis(P: FitProblem, rd: RunData, p: dict, bias: tuple[str, ...]):
    """Responses (T, ...) to unit initial conditions (and unit bias loads ``bias``, names
    of :data:`.effects.BIAS_PARAMS`).

    Returns ``ch0, ch1, q`` and the run's ``(M, k, c, Phi)`` (for the Jacobian).
    """
    M, k, c, _, _ = P.physics(rd, p)
    # the mechanical block of the exact transition (the constant-load states are not
    # propagated: a load from rest is its static deflection minus the free response
    # from that deflection, which the unit initial conditions already span)
    Phi = np.ascontiguousarray(transition_matrix(M, k, c, P.h)[:6, :6])
    m = 6 + len(bias)
    S0 = np.zeros((6, m))
    S0[:, :6] = np.diag(IC_UNITS)
    Y = np.zeros((6, m))
    sgn = np.ones(m)
    for j, name in enumerate(bias, start=6):
        # unit F_z [N], T_y [0.01 N m]: static deflection minus the free response
        dof = 1 if name == "F_z" else 2
        S0[dof, j] = Y[dof, j] = BIAS_UNITS[name] / k[dof]
        sgn[j] = -1.0
    ch0, ch1, q = basis_channels(Phi, S0, Y, sgn, k, c, float(p.get("g", 0.0)), P.b, len(rd.t))
    return ch0, ch1, q, (M, k, c, Phi)


def solve_vp(P: FitProblem, p: dict, effects: tuple[str, ...]) -> VPSolve:
    """Variable projection at ``p``: the linear parameters solved, and what the
    Jacobian needs (:meth:`linear_jacobian`)."""
    bias = bias_params(effects)
    nbias = len(bias)
    R = len(P.runs)
    nb = 6
    ncols = nb * R + nbias
    G = np.zeros((ncols, ncols))
    hv = np.zeros(ncols)
    blocks, raw, phys = [], [], []
    for i, rd in enumerate(P.runs):
        ch0, ch1, q, ph = linear_basis(P, rd, p, bias)
        A = P.project(P.rows(rd, ch0, ch1, q), i)
        y = P.data_projected(i)
        cols = list(range(i * nb, (i + 1) * nb)) + list(range(ncols - nbias, ncols))
        G[np.ix_(cols, cols)] += A.T @ A
        hv[cols] += A.T @ y
        blocks.append((A, y, cols))
        raw.append((ch0, ch1, q, None))
        phys.append(ph)
    d = np.sqrt(np.maximum(np.diag(G), 1e-300))
    Gs = G / np.outer(d, d)
    coef = np.linalg.lstsq(Gs, hv / d, rcond=1e-12)[0] / d
    r = np.concatenate([y - A @ coef[cols] for A, y, cols in blocks])
    return VPSolve(dict(p), tuple(effects), r, coef, blocks, raw, phys, Gs, d)


def linear_jacobian(P: FitProblem, vp: VPSolve, names: list[str]) -> np.ndarray:
    """Jacobian (rows of the data residual, one column per name) of the variable
    projection at ``vp`` (:meth:`_solve_vp`), exact.

    The derivative of the prediction with the linear parameters held (the state's
    sensitivities are linear recursions, :mod:`.sensitivity`; the k, c and mass
    matrix derivatives of :meth:`physics` by central differences, exact for its
    polynomial and smooth forms to ~1e-10), projected off the span of the linear
    parameters' columns (Kaufman's form of the variable projection Jacobian). It
    differs from the full derivative of the projected residual by a term in that
    span: the gradient ``J^T r`` is the same (``r`` is orthogonal to the span), and
    so is the covariance of ``[J, -A]`` (a change of variables within it).
    """
    p, effects = vp.p, vp.effects
    bias = bias_params(effects)
    solved = {n: float(vp.coef[6 * len(P.runs) + j]) * BIAS_UNITS[n] for j, n in enumerate(bias)}
    Fb, Tb = solved.get("F_z", 0.0), solved.get("T_y", 0.0)
    m = len(names)
    ncols = vp.coef.size
    rows = []
    for i, rd in enumerate(P.runs):
        M, k, c, Phi = vp.phys[i]
        T = len(rd.t)
        x0 = vp.coef[6 * i : 6 * i + 6] * IC_UNITS
        ys = np.zeros(6)
        ys[1], ys[2] = Fb / k[1], Tb / k[2]
        phys_j = [j for j, n in enumerate(names) if n != "g"]
        A6 = state_matrix(M, k, c)
        dPhi = np.zeros((len(phys_j), 6, 6))
        dys = np.zeros((len(phys_j), 6))
        dk = np.zeros((len(phys_j), 3))
        dc = np.zeros((len(phys_j), 3))
        for jj, j in enumerate(phys_j):
            n = names[j]
            hs = 1e-3 * P.unit(n)
            Mp, kp, cp, _, _ = P.physics(rd, {**p, n: p[n] + hs})
            Mm, km, cm, _, _ = P.physics(rd, {**p, n: p[n] - hs})
            dM, dk[jj], dc[jj] = (
                (Mp - Mm) / (2 * hs),
                (kp - km) / (2 * hs),
                (cp - cm) / (2 * hs),
            )
            if not (dM.any() or dk[jj].any() or dc[jj].any()):
                continue  # a scale of another design group
            dA = state_matrix_derivative(M, k, c, dM, dk[jj], dc[jj])
            dPhi[jj] = transition_derivative(A6, dA, P.h)
            dys[jj, 1] = -Fb * dk[jj, 1] / k[1] ** 2
            dys[jj, 2] = -Tb * dk[jj, 2] / k[2] ** 2
        Fz, Ty, q0, dFz, dTy, dq = sensitivity_outputs(
            Phi, dPhi, x0 - ys, -dys, ys, dys, k, c, dk, dc, T
        )
        d0, d1 = P.channels(dFz, dTy, p)
        if len(phys_j) == m:
            ch0, ch1, q = d0, d1, dq
        else:
            ch0 = np.zeros((T, m))
            ch1 = np.zeros((T, m))
            q = np.zeros((T, 3, m))
            ch0[:, phys_j], ch1[:, phys_j], q[:, :, phys_j] = d0, d1, dq
        if "g" in names:  # channel 0's gain: d ch0 / dg = its load
            ch0[:, names.index("g")] = 0.5 * Fz + Ty / P.b
        rows.append(-P.project(P.rows(rd, ch0, ch1, q), i))
    # Kaufman: project the columns off the span of the linear parameters' columns
    AtJ = np.zeros((ncols, m))
    for (A, _, cols), Ji in zip(vp.blocks, rows, strict=True):
        AtJ[cols] += A.T @ Ji
    cj = np.linalg.lstsq(vp.G, AtJ / vp.d[:, None], rcond=1e-12)[0] / vp.d[:, None]
    return np.concatenate(
        [Ji - A @ cj[cols] for (A, _, cols), Ji in zip(vp.blocks, rows, strict=True)]
    )


def fit_linear(P: FitProblem, effects, start, update, max_nfev, tol) -> Fit:
    names = P.outer_names(effects, True, update)
    x0, lo, hi, u = P.start_vector(names, start)

    pidx, pw = P.priors(names)
    Jprior = np.zeros((len(pidx), len(names)))
    Jprior[np.arange(len(pidx)), pidx] = pw  # d(prior row)/d(parameter), physical units
    last: dict = {}

    held = dict(P.held)  # parameters held at a value (a profile likelihood's path)

    def fun(x):
        vp = solve_vp(P, {**held, **dict(zip(names, x * u, strict=True))}, effects)
        last["x"], last["vp"] = x.copy(), vp
        r = vp.r
        return np.r_[r, x[pidx] * u[pidx] * pw] if len(pidx) else r

    def jac(x, f):
        if "x" not in last or not np.array_equal(last["x"], x):
            fun(x)
        return np.vstack([linear_jacobian(P, last["vp"], names), Jprior]) * u[None, :]

    nfev = 0
    exact = LINEAR_JACOBIAN == "exact"
    if names:
        res = levenberg_marquardt(
            fun, x0, lo, hi, jac=jac if exact else None, ftol=tol, max_iter=max_nfev
        )
        x, J, nfev = res.x, res.jac / u[None, :], res.nfev
        converged, stop = res.converged, res.reason
    else:
        x, J = x0, np.zeros((P.n, 0))
        converged, stop = True, "none"
    p = {**held, **dict(zip(names, x * u, strict=True))}
    if names and "x" in last and np.array_equal(last["x"], x):
        vp = last["vp"]  # the LM's last evaluation is its solution
    else:
        vp = solve_vp(P, p, effects)
    r, coef, blocks, raw = vp.r, vp.coef, vp.blocks, vp.raw
    if names and exact:  # the Jacobian at the solution (cheap when exact)
        J = np.vstack([linear_jacobian(P, vp, names), Jprior])
    r_data = r
    if len(pidx):
        r = np.r_[r, x[pidx] * u[pidx] * pw]
    bias = bias_params(effects)
    nbias = len(bias)
    R = len(P.runs)
    # covariance of outer and linear parameters together (dense Jacobian)
    ncols = coef.size
    A = np.zeros((len(r_data), ncols))
    row = 0
    for Ab, y, cols in blocks:
        A[row : row + len(y), cols] = Ab
        row += len(y)
    if len(pidx):  # the prior rows do not depend on the linear parameters
        A = np.vstack([A, np.zeros((len(pidx), ncols))])
    bunits = np.array([BIAS_UNITS[n] for n in bias])
    Jf = np.hstack([J, -A])
    # its Gram matrix from the blocks (the linear parameters' columns of run i are
    # nonzero in run i's rows only; their Gram matrix is the solve's)
    nout = len(names)
    H = np.empty((nout + ncols, nout + ncols))
    H[:nout, :nout] = J.T @ J
    JtA = np.zeros((nout, ncols))
    row = 0
    for Ab, y, cols in blocks:
        JtA[:, cols] += J[row : row + len(y)].T @ Ab
        row += len(y)
    H[:nout, nout:] = -JtA
    H[nout:, :nout] = -JtA.T
    H[nout:, nout:] = vp.G * np.outer(vp.d, vp.d)
    cov_all = P.covariance(Jf, r, gram=H)
    keep = list(range(nout)) + list(range(nout + ncols - nbias, nout + ncols))
    cov = cov_all[np.ix_(keep, keep)]
    if bias:
        cov[nout:, :] *= bunits[:, None]
        cov[:, nout:] *= bunits[None, :]
        for j, n in enumerate(bias):
            p[n] = float(coef[6 * R + j] * BIAS_UNITS[n])
    all_names = names + list(bias)
    vals = np.array([p[n] for n in all_names])
    ics = coef[: 6 * R].reshape(R, 6) * IC_UNITS
    fit = Fit(
        effects,
        all_names,
        vals,
        cov,
        float(r @ r),
        P.n,
        nout + ncols + P.n_fixed,
        p,
        ics,
        nfev=nfev,
        converged=converged,
        stop=stop,
        jac=Jf,
        jac_cols=keep,
        resid=r,
        jac_units=np.r_[np.ones(nout), bunits],
    )
    P.fill(fit, r_data, raw, coef if False else None)
    return fit
