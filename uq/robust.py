"""Robust optimum: minimise a quantile of the objective under the uncertain inputs.

For a design x and a fixed set of M input samples (common random numbers,
drawn once and reused for every design, so the objective is a deterministic
function of x), the robust problem is

    minimise   Q_q( objective(x, s) )                 (e.g. q = 0.95)
    subject to at most k* of the M samples violate any constraint

with k* the largest count whose Wilson upper 95 % bound on the violation
probability is still <= p: the limit then holds with confidence, not only
on the search samples. The constraint is written as the (M - k*)-th smallest
worst-constraint value <= 0, which is continuous in x.

With a :class:`uq.capture.CaptureConstraint` (the study's approach
dispersion), a second constraint ``P(capture) >= limit`` joins it, on the
constraint's own S approach samples, the same for every design (common
random numbers). It costs S contact cases a design, so the search engine's
screen (:class:`optimise.search.Screen`, passed to :meth:`RobustProblem.evaluate`)
says for which designs it is computed: the robust-feasible ones that could
become the answer. It is memoised on 0.1 % cells of the design space and
computed at the cell's centre, so a design's value does not depend on the
order designs arrive in; designs skipped get NaN (not feasible) and a status
saying why.

:class:`RobustProblem` has the shape of the optimiser's search problem
(``evaluate``, ``space``, ``settings``, ``constraint_names``), so the same
search engine (:func:`optimise.search.optimise`, called by the application)
searches it; it wraps any evaluation function ``evaluate(x, overrides)`` that
returns objective, objectives, constraints and feasibility for N rows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from .analyze.robustness import wilson_interval
from .inputs import Overrides, UncertainInputs
from .parallel import map_chunks
from .sample import montecarlo

__all__ = ["RobustProblem", "RobustEvaluation", "RobustOptimumResult"]


@dataclass(frozen=True)
class RobustEvaluation:
    """Quantile objective and the violation-count constraint of N designs.

    ``constraints`` holds NaN where P(capture) was not computed (``status["capture"]``,
    the codes of the search problem's evaluation: 0 computed, 1 skipped by the screen's
    incumbent, 2 skipped because the violation-count constraint is violated, 3 invalid,
    4 not evaluated).
    """

    x: np.ndarray
    objective: np.ndarray
    objectives: np.ndarray
    constraints: np.ndarray
    valid: np.ndarray
    status: dict = field(default_factory=dict)

    @property
    def lower_bound(self) -> np.ndarray:
        """The objective (every part of it is computed for every valid design)."""
        return self.objective

    @property
    def feasible(self) -> np.ndarray:
        return self.valid & np.all(self.constraints <= 0.0, axis=1)

    @property
    def violation(self) -> np.ndarray:
        return np.where(self.valid, np.clip(self.constraints, 0, None).sum(axis=1), np.inf)


class RobustProblem:
    """The robust-optimum problem over M shared samples of ``inputs``.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(x, overrides)`` of the deterministic problem: x (N, 6) SI,
        per-sample overrides of N rows; returns objective (N,), objectives
        (N, 2), constraints (N, c) and feasible (N,).
    inputs : UncertainInputs
    samples, quantile, max_violation, seed
        M, q, the violation-probability limit p, the sample seed.
    space, settings
        The design space and the search settings of the search engine (the
        settings' ``rows_per_design`` is set to M).
    backend : Backend, optional
        Where the M samples of each design are evaluated (:mod:`uq.parallel`,
        chunks of whole designs); results do not depend on it.
    capture : CaptureConstraint, optional
        Adds ``P(capture) >= capture.min_probability`` (constraint
        ``capture_probability``); None: no capture constraint.
    """

    constraint_names: tuple[str, ...] = ("robust_feasibility",)
    #: P(capture) is memoised on the design rounded to this many decimals of its range.
    DECIMALS = 3

    def __init__(
        self,
        evaluate: Callable,
        inputs: UncertainInputs,
        samples: int,
        quantile: float,
        max_violation: float,
        seed: int,
        space,
        settings,
        backend=None,
        capture=None,
    ):
        self.base_evaluate = evaluate
        self.capture = capture
        if capture is not None:
            self.constraint_names = ("robust_feasibility", "capture_probability")
        self.backend = backend
        self.q = quantile
        self.p = max_violation
        self.seed = seed
        self.M = samples
        self.U = montecarlo.sample(inputs.dim, samples, seed)
        self.ov = inputs.overrides(inputs.transform(self.U))
        self.k_max = max(
            [k for k in range(samples) if wilson_interval(k, samples)[1] <= max_violation],
            default=0,
        )
        self.space = space
        lo, hi = np.asarray(space.lo, float), np.asarray(space.hi, float)
        self._span = np.where(hi > lo, hi - lo, 1.0)
        # the quantile objective is only piecewise smooth: a short polish
        self.settings = replace(settings, rows_per_design=samples, polish_maxiter=25)

    def evaluate(self, x, screen=None) -> RobustEvaluation:
        """Quantile objective and constraints of designs (N, 6).

        A pure function of the designs and the search engine's ``screen``
        (:class:`optimise.search.Screen`, duck-typed: ``passes``, ``constraints``):
        P(capture) is computed for the valid, robust-feasible designs the screen
        passes (every valid design without a screen); NaN elsewhere.
        """
        x = np.atleast_2d(np.asarray(x, float))
        N = len(x)
        valid = x[:, 1] < x[:, 0]
        obj = np.full(N, np.inf)
        objs = np.full((N, 2), np.inf)
        cons = np.full((N, len(self.constraint_names)), np.inf)
        if valid.any():
            xv = x[valid]
            if self.backend is None:
                parts = [_sample_rows(self.base_evaluate, self.ov, self.M, xv)]
            else:
                kw = self.backend.kwargs() | {"chunk": max(1, self.backend.chunk // self.M)}
                parts = map_chunks(
                    _sample_rows, [xv], extra=(self.base_evaluate, self.ov, self.M), **kw
                )
            f, F, g = (np.concatenate([pt[k] for pt in parts]) for k in ("f", "F", "g"))
            obj[valid] = np.quantile(f, self.q, axis=1)
            objs[valid] = np.quantile(F, self.q, axis=1)
            # at most k_max of the M samples may violate: the (M - k_max)-th smallest
            # worst-constraint value must be <= 0
            kth = self.M - self.k_max - 1
            cons[valid, 0] = np.partition(g, kth, axis=1)[:, kth]
        status = {}
        if self.capture is not None:
            status["capture"] = self._capture_constraint(x, valid, obj, cons, screen)
        return RobustEvaluation(x, obj, objs, cons, valid, status)

    def _capture_constraint(self, x, valid, obj, cons, screen) -> np.ndarray:
        """Fill ``cons[:, 1]`` (P(capture)) where the screen asks; NaN elsewhere. Returns
        the status codes (0 computed, 1 / 2 skipped by the screen, 3 invalid, 4 not
        evaluated)."""
        N = len(x)
        ok0 = valid & (cons[:, 0] <= 0.0)
        status = np.where(valid, 2, 3)
        if screen is None:
            need = valid.copy()
        elif not screen.constraints:
            need = np.zeros(N, bool)
            status[valid] = 4
        else:
            passes = screen.passes(obj)
            status[ok0 & ~passes] = 1
            need = ok0 & passes
        status[need] = 0
        cons[:, 1] = np.where(valid, np.nan, np.inf)
        idx = np.flatnonzero(need)
        if idx.size:
            # the memo cell's centre: the value is a function of the cell alone
            cells = self._cells(x[idx])
            keys = [c.tobytes() for c in cells]
            centre = self.space.lo + cells * self._span
            cons[idx, 1] = self.capture.g(centre, keys)
        return status

    def _cells(self, x: np.ndarray) -> np.ndarray:
        return np.round((np.atleast_2d(x) - self.space.lo) / self._span, self.DECIMALS)

    def capture_summary(self, x) -> dict | None:
        """P(capture) of design ``x`` with its Wilson interval (None without a constraint)."""
        if self.capture is None:
            return None
        cell = self._cells(np.asarray(x, float))[0]
        return self.capture.describe(self.space.lo + cell * self._span, cell.tobytes())

    def violation_probability(self, x) -> float:
        """Fraction of the M search samples on which design ``x`` violates a constraint."""
        x = np.asarray(x, float)[None, :]
        ev = self.base_evaluate(np.repeat(x, self.M, axis=0), self.ov.tile(1))
        return float(np.mean(~np.asarray(ev.feasible, bool)))


def _sample_rows(evaluate, ov: Overrides, M: int, xv: np.ndarray) -> dict:
    """Objective, objectives and worst constraint of designs ``xv`` on the M samples."""
    nv = len(xv)
    ev = evaluate(np.repeat(xv, M, axis=0), ov.tile(nv))
    return {
        "f": np.asarray(ev.objective).reshape(nv, M),
        "F": np.asarray(ev.objectives).reshape(nv, M, 2),
        "g": np.asarray(ev.constraints).max(axis=1).reshape(nv, M),
    }


@dataclass(frozen=True)
class RobustOptimumResult:
    """The robust optimum and how it was found (plain numbers only)."""

    x: np.ndarray
    quantile: float
    quantile_objective: float
    feasible: bool
    violation_probability_on_search_samples: float
    samples: int
    seed: int
    search: dict
    design: dict = field(default_factory=dict)
    capture: dict | None = None

    def to_dict(self) -> dict:
        return {
            "x": np.asarray(self.x, float).tolist(),
            "quantile": self.quantile,
            "quantile_objective": self.quantile_objective,
            "feasible": self.feasible,
            "violation_probability_on_search_samples": self.violation_probability_on_search_samples,
            "samples": self.samples,
            "seed": self.seed,
            "search": self.search,
            "design": self.design,
            "capture": self.capture,
        }

    def to_pandas(self):
        import pandas as pd

        return pd.DataFrame([{k: v for k, v in self.to_dict().items() if not isinstance(v, dict)}])
