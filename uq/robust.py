"""Robust optimum: minimise a quantile of the objective under the uncertain inputs.

For a design x and a fixed set of M input samples (common random numbers,
drawn once and reused for every design, so the objective is a deterministic
function of x), the robust problem is

    minimise   Q_q( objective(x, s) )                 (e.g. q = 0.95)
    subject to at most k* of the M samples violate any constraint

with k* the largest count whose Wilson upper 95 % bound on the violation
probability is still <= p: the limit then holds with confidence, not only
on the search samples. The constraint is written as the (M - k*)-th smallest
worst-constraint value <= 0, which is continuous in x. The same optimiser
as the deterministic problem (:func:`optimise.search.optimise`) searches it.
"""

from __future__ import annotations

import numpy as np

from optimise.problem import Evaluation, Problem

from .inputs import UncertainInputs
from .sample import montecarlo

__all__ = ["RobustProblem"]


class RobustProblem:
    """Problem-like wrapper evaluating quantiles over M shared samples."""

    constraint_names = ("robust_feasibility",)

    def __init__(
        self,
        problem: Problem,
        inputs: UncertainInputs,
        samples: int,
        quantile: float,
        max_violation: float,
        seed: int,
    ):
        self.base = problem
        self.study = problem.study
        self.lo, self.hi = problem.lo, problem.hi
        self.q = quantile
        self.p = max_violation
        self.U = montecarlo.sample(inputs.dim, samples, seed)
        self.ov = inputs.overrides(inputs.transform(self.U))
        self.M = samples
        from .analyze.robustness import wilson_interval

        self.k_max = max(
            [k for k in range(samples) if wilson_interval(k, samples)[1] <= max_violation],
            default=0,
        )
        self.rows_per_design = samples  # model evaluations behind one design
        self.polish_maxiter = 25  # the quantile objective is only piecewise smooth

    def _tile(self, n: int):
        import model

        o = self.ov
        mp = o.mass
        rep = lambda a: np.tile(a, (n,) + (1,) * (a.ndim - 1))  # noqa: E731
        mass = model.MassProperties(rep(mp.mass), rep(mp.inertia_cm), rep(mp.cm))
        c = o.conditions
        cond = model.Conditions(
            velocity=rep(np.atleast_2d(c.velocity)),
            displacement=c.displacement,
            force=c.force,
            torque=c.torque,
        )
        from optimise.problem import Overrides

        return Overrides(
            mass=mass,
            conditions=cond,
            k_factor=None if o.k_factor is None else rep(o.k_factor),
            loss_factor=None if o.loss_factor is None else rep(o.loss_factor),
        )

    def evaluate(self, x, extrapolate=None) -> Evaluation:
        x = np.atleast_2d(np.asarray(x, float))
        N = len(x)
        valid = x[:, 1] < x[:, 0]
        obj = np.full(N, np.inf)
        objs = np.full((N, 2), np.inf)
        cons = np.full((N, 1), np.inf)
        if valid.any():
            xv = x[valid]
            nv = len(xv)
            ev = self.base.evaluate(np.repeat(xv, self.M, axis=0), extrapolate, self._tile(nv))
            f = ev.objective.reshape(nv, self.M)
            F = ev.objectives.reshape(nv, self.M, 2)
            g = ev.constraints.max(axis=1).reshape(nv, self.M)
            obj[valid] = np.quantile(f, self.q, axis=1)
            objs[valid] = np.quantile(F, self.q, axis=1)
            # at most k_max of the M samples may violate: the (M - k_max)-th smallest
            # worst-constraint value must be <= 0
            kth = self.M - self.k_max - 1
            cons[valid, 0] = np.partition(g, kth, axis=1)[:, kth]
        return Evaluation(x, obj, objs, cons, None, valid)

    def violation_probability(self, x) -> float:
        x = np.asarray(x, float)[None, :]
        ev = self.base.evaluate(np.repeat(x, self.M, axis=0), overrides=self._tile(1))
        return float(np.mean(~ev.feasible))
