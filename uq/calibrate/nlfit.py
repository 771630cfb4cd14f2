"""The fit of a nonlinear hypothesis (partner: :mod:`.vpfit`).

A hypothesis with a nonlinear effect (cubic stiffness, dry friction with its
static peak) has no exact discrete-time solution: each run is integrated by
compiled RK4 (:func:`.forward.integrate_many_stribeck`) with substeps from a
measured error bound (:func:`.forward.choose_substeps`), refined by step
doubling where the friction switches. The initial conditions of every run
become outer parameters beside the k and c log-scales and the effect
parameters, started from the linear fit of the hypothesis' linear part
(:func:`.vpfit.fit_linear`, through :meth:`.engine.FitProblem.fit`). The
minimiser is the bounded Levenberg-Marquardt of :mod:`.solver` with forward
differences (the initial conditions of all runs perturbed at once, each run's
rows taking its own column) and the block Gram matrix; the substeps are
re-chosen at the solution and the fit repeated once if they grow. A new dry
friction starts from the damping the current model holds in excess
(:func:`friction_start`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .effects import EFFECTS, bias_params
from .fitresult import IC_UNITS, Fit
from .forward import choose_substeps
from .solver import levenberg_marquardt

if TYPE_CHECKING:  # annotations only: the problem calls this module
    from .engine import FitProblem

__all__ = ["FRICTION_ITER", "FRICTION_SHAPE_STARTS", "fit_nonlinear", "friction_start"]

#: The most Levenberg-Marquardt iterations of a new dry friction's fit from each start.
FRICTION_ITER = 30
#: Starting velocity scales of a new friction's static peak (z in m/s, theta in rad/s);
#: with several, each is fitted and the best kept. A second start at 1 mm/s and 10 mrad/s
#: doubled the cost and changed the solution in 1 of 3 campaigns tried (friction at 10x,
#: seed 103: chi2 per sample 1.21 -> 1.12, k_theta still 5.7 standard errors off).
FRICTION_SHAPE_STARTS = ({"v_s": 5e-3, "w_s": 5e-2},)


def fit_nonlinear(P: FitProblem, effects, start, update, max_nfev, tol, hold=None) -> Fit:
    hold = dict(hold or {})
    lin = tuple(e for e in effects if EFFECTS[e].linear)
    if "ics" in start:
        st, ic0 = start, np.asarray(start["ics"], float)
    else:
        base = P.fit(lin, start, update=update)
        st, ic0 = {**start, **base.p}, base.ics
    names = P.outer_names(effects, False, update, hold=frozenset(hold))
    x0, lo, hi, u = P.start_vector(names, st)
    R = len(P.runs)
    units = np.tile(IC_UNITS, R)
    xf = np.r_[x0, ic0.ravel() / units]
    uf = np.r_[u, units]
    lof = np.r_[lo, np.full(6 * R, -np.inf)]
    hif = np.r_[hi, np.full(6 * R, np.inf)]
    ng = len(names)
    bias = bool(bias_params(effects))

    def unpack(xx):
        p = {**hold, **dict(zip(names, xx[:ng] * u, strict=True))}
        return p, (xx[ng:] * units).reshape(R, 6)

    def substeps_at(xx):
        p, ic = unpack(xx)
        arrs = P.nl_arrays(p, ic, bias)
        ps, vs, ve = P.friction_peak(p, R)
        gam, pe = P.law_arrays(p, R)
        n, _ = choose_substeps(
            *arrs, P.tpad[:, : int(P.lens.min())], fs=ps, vs=vs, ve=ve, gam=gam, pe=pe
        )
        return n

    sizes = [len(P.data[i]) for i in range(R)]
    bounds_rows = np.cumsum([0] + sizes)

    pidx, pw = P.priors(names)

    def prior_rows(xx):
        return xx[pidx] * u[pidx] * pw

    def make(sub):
        patterns: dict[bytes, np.ndarray] = {}  # substeps per sample at recent points

        def fun(xx, pattern=None):
            p, ic = unpack(xx)
            pat = np.zeros(P.tpad.shape, np.int64) if pattern is None else pattern
            r = P.nl_residual(p, ic, bias, sub, pattern=pat)
            if pattern is None:
                if len(patterns) > 8:
                    patterns.pop(next(iter(patterns)))
                patterns[xx.tobytes()] = pat
            return np.r_[r, prior_rows(xx)] if len(pidx) else r

        def jac(xx, f0):
            # forward differences; the initial conditions of all runs at once; every
            # perturbed point integrated with the substeps per sample of ``xx`` (a
            # refinement switching between the points would be a jump, not a slope)
            pat = patterns.get(xx.tobytes())
            if pat is None:
                pat = np.zeros(P.tpad.shape, np.int64)
                f0 = fun(xx, pat)

            def fp(x1):
                return fun(x1, pat.copy())

            J = np.zeros((len(f0), len(xx)))
            for j in range(ng):
                h = 1e-6 * max(1.0, abs(xx[j]))
                x1 = xx.copy()
                x1[j] = min(xx[j] + h, hif[j]) if xx[j] + h <= hif[j] else xx[j] - h
                J[:, j] = (fp(x1) - f0) / (x1[j] - xx[j])
            for j in range(6):
                x1 = xx.copy()
                idx = ng + 6 * np.arange(R) + j
                hs = 1e-6 * np.maximum(1.0, np.abs(xx[idx]))
                x1[idx] += hs
                d = fp(x1) - f0
                for i in range(R):
                    a, b = bounds_rows[i], bounds_rows[i + 1]
                    J[a:b, idx[i]] = d[a:b] / hs[i]
            return J

        return fun, jac

    def gram(J):
        # J^T J from the block structure: the initial conditions of run i move only
        # run i's rows (and no prior row): 7-8 times fewer products than J.T @ J
        H = np.zeros((J.shape[1], J.shape[1]))
        Jg = J[:, :ng]
        H[:ng, :ng] = Jg.T @ Jg
        for i in range(R):
            a, b = bounds_rows[i], bounds_rows[i + 1]
            c = slice(ng + 6 * i, ng + 6 * (i + 1))
            Ji = J[a:b, c]
            H[c, c] = Ji.T @ Ji
            H[:ng, c] = Jg[a:b].T @ Ji
            H[c, :ng] = H[:ng, c].T
        return H

    sub = substeps_at(xf)
    xstarts = [xf]
    new_friction = [n for n in ("F_c", "T_c") if n in names and n not in start]
    if new_friction:
        # a new dry friction: from the current model's excess damping, and from each of
        # the peak's starting velocity scales (the best solution kept)
        x1 = friction_start(P, names, xf, u, ng, st, ic0)
        xstarts = []
        for shape in FRICTION_SHAPE_STARTS:
            x2 = x1.copy()
            for nm, v in shape.items():
                if nm in names:
                    j = names.index(nm)
                    x2[j] = np.clip(v / u[j], lof[j], hif[j])
            xstarts.append(x2)
        max_nfev = max(max_nfev, FRICTION_ITER)
    best = None
    for xs in xstarts:
        fun, jac = make(sub)
        r1 = levenberg_marquardt(fun, xs, lof, hif, jac=jac, ftol=tol, max_iter=max_nfev, gram=gram)
        if best is None or float(r1.fun @ r1.fun) < float(best.fun @ best.fun):
            best = r1
    xf = best.x
    for _attempt in range(2):
        fun, jac = make(sub)
        if _attempt == 0:
            res = best
        else:
            res = levenberg_marquardt(
                fun, xf, lof, hif, jac=jac, ftol=tol, max_iter=max_nfev, gram=gram
            )
        sub2 = substeps_at(res.x)
        if sub2 <= sub:
            break
        sub, xf = sub2, res.x
    p, ic = unpack(res.x)
    r, raw = P.nl_residual(p, ic, bias, sub, detail=True)
    r_data = r
    if len(pidx):
        r = np.r_[r, prior_rows(res.x)]
    J = np.asarray(res.jac) / uf[None, :]
    cov = P.covariance(J, r)[:ng, :ng]
    fit = Fit(
        effects,
        names,
        np.array([p[n] for n in names]),
        cov,
        float(r @ r),
        P.n,
        len(xf) + P.n_fixed,
        p,
        ic,
        substeps=sub,
        nfev=int(res.nfev),
        converged=bool(res.converged),
        stop=res.reason,
        jac=J,
        jac_cols=list(range(len(names))),
        resid=r,
        held=hold,
    )
    fit.p = dict(p)
    P.fill(fit, r_data, raw, None)
    return fit


def friction_start(P: FitProblem, names, xf, u, ng, st, ic0):
    """Start of a new dry friction from the damping the current model holds in excess.

    The current (friction-free) model carries the friction's decay as viscous damping
    above Eq. 8; a dry friction ``F`` dissipates ``4 F A`` per cycle of amplitude ``A``,
    a viscous ``c`` dissipates ``pi c w A^2``: ``F = pi w A (c - c_8) / 4`` (equivalent
    linearisation at the runs' mean amplitude, half the initial one), and the damping
    scales start at Eq. 8. Started from the current scales instead, the fit stays in a
    local minimum (a low Coulomb level under a broad peak, k_z at the friction-free
    value) in about half the campaigns of the independent generator at 10x.
    """
    x = xf.copy()
    p = {n: float(v) for n, v in zip(names, x[:ng] * u, strict=True)}
    p0 = {
        n: (0.0 if n.startswith("log_c_z") or n.startswith("log_c_theta") else v)
        for n, v in p.items()
    }
    lev = np.zeros(3)
    for i, rd in enumerate(P.runs):
        M, k, c, _, _ = P.physics(rd, p)
        _, _, c8, _, _ = P.physics(rd, p0)
        w = np.sqrt(k / np.diagonal(M))
        amp = np.abs(ic0[i, :3]) + np.abs(ic0[i, 3:]) / w
        lev += np.pi * w * 0.5 * amp * np.maximum(c - c8, 0.0) / 4.0 / len(P.runs)
    for j, nm in enumerate(names):
        if nm in ("F_c", "T_c"):
            lo, hi = P.bounds(nm)
            s_name = "s_z" if nm == "F_c" else "s_theta"
            s0 = float(p.get(s_name, st.get(s_name, P.start(s_name))))
            v = lev[1 if nm == "F_c" else 2] / (1.0 + 0.5 * s0)
            if v > 0:
                x[j] = np.clip(v, lo + 1e-3 * (hi - lo), hi - 1e-3 * (hi - lo)) / u[j]
        elif nm.startswith("log_c_z") or nm.startswith("log_c_theta"):
            x[j] = 0.0
    return x
