"""The search's second stage: SLSQP from a trial in the unit cube, then a projection.

The polish runs SLSQP on the smooth objective in the unit cube of the free
parameters, with forward-difference gradients computed in one vectorised
batch, keeping every constraint :data:`POLISH_MARGIN` inside its limit; its
end point is projected onto the linear constraints (box and ring width) by a
small convex QP solved with cvxpy (:func:`project`).
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
from scipy.optimize import minimize

__all__ = ["POLISH_MARGIN", "POLISH_RESTARTS", "polish", "project"]

#: Polish restarts from the next-best feasible trials when the first polish ends infeasible.
POLISH_RESTARTS = 2
#: The polish keeps every constraint this far inside its limit (g <= -POLISH_MARGIN; g is
#: normalised by the limit, so 1e-7 of it), far below the 1e-3 at which a constraint is
#: reported active.
POLISH_MARGIN = 1e-7


def polish(problem, space, u0, h=1e-6, maxiter=100, screen=None):
    """SLSQP in the unit cube with batched forward-difference gradients.

    ``screen`` (:class:`optimise.search.Screen`) is passed to every evaluation: the
    polish's objective and constraints are then a fixed function of the point.
    """
    cache: dict[bytes, tuple] = {}

    def batch(u):
        key = np.asarray(u, float).tobytes()
        if key not in cache:
            u = np.clip(np.asarray(u, float), 0.0, 1.0)
            # forward differences, backward where a forward step would leave the cube: a
            # step clipped at the bound instead (u = 1 - 3e-16 gives a 3e-16 step) turns
            # rounding into a gradient of -3.5e4 and stalls SLSQP on a false optimum
            steps = np.where(u + h <= 1.0, h, -h)
            U = np.vstack([u, u + np.diag(steps)])
            ev = problem.evaluate(space.to_design(U), screen)
            f = ev.objective
            g = np.where(np.isfinite(ev.constraints), ev.constraints, 1e6)
            steps = (U[1:] - U[0]).diagonal()  # the steps as represented in floating point
            cache[key] = (f[0], (f[1:] - f[0]) / steps, g[0], (g[1:] - g[0]) / steps[:, None])
        return cache[key]

    def run(u_start):
        return minimize(
            lambda u: batch(u)[0],
            u_start,
            jac=lambda u: batch(u)[1],
            method="SLSQP",
            bounds=[(0.0, 1.0)] * len(u_start),
            constraints=[
                # a margin of POLISH_MARGIN (normalised g): SLSQP ends within ~1e-10 of an
                # active constraint on either side, and the answer must be feasible (g <= 0)
                {
                    "type": "ineq",
                    "fun": lambda u: -batch(u)[2] - POLISH_MARGIN,
                    "jac": lambda u: -batch(u)[3].T,
                }
            ],
            options={"maxiter": maxiter, "ftol": 1e-10},
        )

    res = run(u0)
    return np.clip(res.x, 0, 1), {
        "iterations": int(res.nit),
        "message": str(res.message),
        "evaluations": len(cache) * (len(u0) + 1),
    }


def project(space, x):
    """Project a design onto box bounds and the ring-width constraint (convex QP, cvxpy).

    A design already inside is returned unchanged: the QP's interior-point solution would
    move it by the solver's tolerance (~1e-5 of a range) and could push a binding nonlinear
    constraint (a peak-load or settling-time limit) just past its limit.
    """
    lo, hi = space.lo, space.hi
    if np.all((x >= lo) & (x <= hi)) and x[0] - x[1] >= space.w2 * (1 - 1e-12):
        return np.asarray(x, float)
    scale = np.where(hi > lo, hi - lo, 1.0)
    z = cp.Variable(6)
    target = (x - lo) / scale
    w2 = space.w2
    cons = [
        z >= 0,
        z <= (hi - lo) / scale,
        (lo[0] + scale[0] * z[0]) - (lo[1] + scale[1] * z[1]) >= w2,
    ]
    prob = cp.Problem(cp.Minimize(cp.sum_squares(z - target)), cons)
    prob.solve(solver=cp.CLARABEL)
    if z.value is None:  # pragma: no cover - infeasible set is refused by the loader
        return x
    out = lo + scale * np.asarray(z.value)
    return np.clip(out, lo, hi)
