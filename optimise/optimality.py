"""The search's third stage: the optimality check, a scrambled-Sobol sample of designs.

At least ``n`` designs of the unit cube go through the problem's evaluation, which
is a pure function of the designs and of the screen the check passes in
(:class:`optimise.search.Screen`). The check's claim is "no sample is both feasible
and better than the optimiser's answer", and it establishes it in three passes,
each design ending in exactly one count of :data:`OUTCOMES`:

1. every sample, its cheap parts only (the post-latch transient and the
   constraints computed for every design): designs violating one of those, and
   designs whose objective's lower bound exceeds the incumbent (the optimiser's
   answer), are ruled out;
2. the candidates left, lowest bound first: their objective's expensive part (the
   contact phase) is computed, its first approach case first (the mean over the
   cases is at least that case's share, a tighter bound); those whose bound or
   objective exceeds the incumbent are ruled out;
3. the candidates still at least as good, best objective first, in mini-batches:
   their expensive constraints (the capture tolerance) are computed. The first
   feasible one found lowers the bar: the candidates after it that it beats are
   ruled out by the best sample.

A candidate is never dropped silently: when more candidates remain than the limits
(``max_candidates`` for pass 2, ``max_constraint_evaluations`` for pass 3) allow,
the check is partial, and says how many it skipped and why; ``complete`` is false.
``feasible`` counts samples shown feasible, nothing else.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.stats import qmc

from .screen import Screen

__all__ = ["optimality_check", "OUTCOMES"]

#: How each sample ended, the keys of the check's ``outcomes`` record.
OUTCOMES = {
    "invalid": "not a design the model can evaluate (d_i >= d_e)",
    "infeasible_cheap": "violates a constraint computed for every design",
    "ruled_out_by_bound": "the objective's lower bound exceeds the optimiser's objective",
    "ruled_out_by_objective": "the objective exceeds the optimiser's objective",
    "infeasible": "the objective is at least as good, but a constraint is violated",
    "feasible": "shown feasible (every constraint computed and met)",
    "ruled_out_by_best_sample": "beaten by a feasible sample at least as good",
    "skipped": "not determined: over the check's limits (the check is partial)",
}
#: Pass 3's mini-batch of designs (best objective first).
STEP = 8


def _met(ev) -> np.ndarray:
    """Valid designs violating no computed constraint (NaN: not computed, not violated)."""
    c = np.asarray(ev.constraints, float)
    return _valid(ev) & np.all(np.where(np.isnan(c), -np.inf, c) <= 0.0, axis=1)


def _valid(ev) -> np.ndarray:
    v = getattr(ev, "valid", None)
    return np.ones(len(ev.objective), bool) if v is None else np.asarray(v, bool)


def _lower(ev) -> np.ndarray:
    lb = getattr(ev, "lower_bound", None)
    return np.asarray(ev.objective if lb is None else lb, float)


def optimality_check(
    problem,
    space,
    n,
    seed,
    chunk=1 << 16,
    *,
    incumbent: float = math.inf,
    max_candidates: int = 1 << 18,
    max_constraint_evaluations: int = 4096,
):
    """Best feasible design among >= n scrambled-Sobol designs, against ``incumbent``.

    Parameters
    ----------
    problem : SearchProblem
    space : Space
    n : int
        Samples (rounded up to a power of two).
    seed : int
    chunk : int
        Model evaluations per call (divided by the problem's ``rows_per_design``).
    incumbent : float
        The optimiser's objective (inf when it found no feasible design).
    max_candidates, max_constraint_evaluations : int
        Limits of passes 2 and 3; a candidate beyond them is counted as skipped and
        the check reports itself partial.

    Returns
    -------
    dict
        ``samples``, ``feasible`` (shown feasible), ``outcomes`` (a count per
        :data:`OUTCOMES` key, summing to ``samples``), ``complete``, ``best_objective``
        and ``best_x`` (None when no sample is both feasible and at least as good),
        the quantiles and histogram of the objective's lower bound over the designs
        meeting the constraints computed for every design, timings.
    """
    if n <= 0:
        return {"samples": 0}
    chunk = max(1, chunk // problem.settings.rows_per_design)
    m = max(0, math.ceil(math.log2(n)))
    total = 1 << m
    sob = qmc.Sobol(d=max(space.dim, 1), scramble=True, seed=seed)
    t0 = time.perf_counter()
    count = dict.fromkeys(OUTCOMES, 0)
    best_f, best_x = math.inf, None
    cand_x, cand_lb, cand_f = [], [], []
    lbs = []

    def found_feasible(ev, idx) -> None:
        nonlocal best_f, best_x
        f = np.where(idx, ev.objective, np.inf)
        i = int(np.argmin(f))
        if f[i] < best_f:
            best_f, best_x = float(f[i]), np.asarray(ev.x[i], float).copy()

    # pass 1: the cheap parts of every sample
    t1 = time.perf_counter()
    for s0 in range(0, total, chunk):
        u = sob.random(min(chunk, total - s0))[:, : space.dim]
        ev = problem.evaluate(space.to_design(u), Screen(-math.inf, bound=True))
        valid, met, lb = _valid(ev), _met(ev), _lower(ev)
        lbs.append(lb[met].astype(np.float32))
        feas = np.asarray(ev.feasible, bool)  # determined already: no expensive part left
        count["invalid"] += int((~valid).sum())
        count["infeasible_cheap"] += int((valid & ~met).sum())
        count["ruled_out_by_bound"] += int((met & ~feas & ~(lb <= incumbent)).sum())
        count["feasible"] += int(feas.sum())
        if feas.any():
            found_feasible(ev, feas)
        rest = met & (lb <= incumbent) & ~feas
        cand_x.append(np.asarray(ev.x)[rest])
        cand_lb.append(lb[rest])
        cand_f.append(np.where(np.isfinite(ev.objective), ev.objective, np.nan)[rest])
    t_pass1 = time.perf_counter() - t1
    X = np.concatenate(cand_x) if cand_x else np.empty((0, 6))
    LB = np.concatenate(cand_lb) if cand_lb else np.empty(0)
    F = np.concatenate(cand_f) if cand_f else np.empty(0)
    order = np.argsort(LB, kind="stable")
    X, LB, F = X[order], LB[order], F[order]
    candidates = len(X)
    # pass 2: the objective's expensive part of the candidates, lowest bound first
    t2 = time.perf_counter()
    n2 = min(candidates, max_candidates)
    count["skipped"] += candidates - n2
    todo = np.flatnonzero(np.isnan(F[:n2]))
    LB = LB[:n2].copy()
    screen2 = Screen(incumbent, feasible_only=True, bound=True, constraints=False)
    for s0 in range(0, len(todo), chunk):
        idx = todo[s0 : s0 + chunk]
        ev = problem.evaluate(X[idx], screen2)
        F[idx], LB[idx] = ev.objective, _lower(ev)
    t_pass2 = time.perf_counter() - t2
    X, F = X[:n2], F[:n2]
    good = F <= incumbent
    # a part of the objective may already rule a candidate out (a tighter bound)
    by_bound = np.isnan(F) & (LB > incumbent)
    count["ruled_out_by_bound"] += int(by_bound.sum())
    count["ruled_out_by_objective"] += int((~good & ~by_bound & ~np.isnan(F)).sum())
    count["skipped"] += int((np.isnan(F) & ~by_bound).sum())
    # pass 3: the expensive constraints, best objective first; a feasible sample lowers the bar
    t3 = time.perf_counter()
    idx3 = np.flatnonzero(good)
    idx3 = idx3[np.argsort(F[idx3], kind="stable")]
    bar, done = min(incumbent, best_f), 0
    for s0 in range(0, len(idx3), STEP):
        idx = idx3[s0 : s0 + STEP]
        idx = idx[F[idx] <= bar]
        if idx.size == 0:
            break
        if done + idx.size > max_constraint_evaluations:
            break
        ev = problem.evaluate(X[idx], Screen(bar, feasible_only=True, bound=True))
        feas = np.asarray(ev.feasible, bool)
        count["feasible"] += int(feas.sum())
        count["infeasible"] += int((~feas).sum())
        done += idx.size
        if feas.any():
            found_feasible(ev, feas)
            bar = min(bar, best_f)
    left = idx3[done:] if done < len(idx3) else idx3[:0]
    beaten = F[left] > bar
    count["ruled_out_by_best_sample"] += int(beaten.sum())
    count["skipped"] += int((~beaten).sum())
    t_pass3 = time.perf_counter() - t3
    dt = time.perf_counter() - t0
    allf = np.concatenate(lbs) if lbs else np.array([])
    allf = allf[np.isfinite(allf)]
    q = np.quantile(allf, [0.0, 0.01, 0.1, 0.5, 0.9]).tolist() if allf.size else []
    hist = np.histogram(allf, bins=40) if allf.size else ([], [])
    assert sum(count.values()) == total, count
    complete = count["skipped"] == 0
    return {
        "samples": total,
        "feasible": count["feasible"],
        "outcomes": count,
        "outcome_meaning": OUTCOMES,
        "complete": complete,
        "skipped": count["skipped"],
        "incumbent": incumbent if math.isfinite(incumbent) else None,
        "candidates": {
            "by_bound": candidates,
            "objective_computed": int(len(todo)),
            "constraints_computed": done,
            "limits": {
                "max_candidates": max_candidates,
                "max_constraint_evaluations": max_constraint_evaluations,
            },
        },
        "best_objective": best_f,
        "best_x": None if best_x is None else best_x.tolist(),
        "quantiles_of": "lower bound of the objective of the designs meeting the constraints "
        "computed for every design",
        "quantiles": dict(zip(["min", "p01", "p10", "p50", "p90"], q, strict=False)),
        "histogram": {
            "of": "lower bound of the objective ((1 - w) x post-latch part where the contact "
            "part is weighted; the objective otherwise) of the designs meeting the "
            "constraints computed for every design",
            "counts": np.asarray(hist[0]).tolist(),
            "edges": np.asarray(hist[1]).tolist(),
        },
        "seconds": dt,
        "pass_seconds": {"cheap": t_pass1, "objective": t_pass2, "constraints": t_pass3},
        "designs_per_second": total / dt if dt > 0 else None,
    }
