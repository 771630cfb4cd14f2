"""The application layer: the UQ steps of a study, from its file to its outputs.

Builds the :mod:`uq` objects from the study (uncertain inputs, backend),
runs Sobol sensitivity, Monte-Carlo robustness and the robust optimum (whose
search is :func:`optimise.search.optimise`), and writes ``sensitivity.json``
/ ``sensitivity.csv`` and ``robustness.json`` / ``robustness.csv``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

import uq
from uq import evaluate as E

from .output import write_atomic, write_json
from .problem import OUTPUT_UNITS, SOBOL_OUTPUTS, Problem
from .search import optimise

__all__ = ["sensitivity", "robustness", "robust_optimum"]


def sensitivity(
    problem: Problem,
    designs: dict[str, np.ndarray],
    out: Path | None = None,
    backend: str | None = None,
    progress=print,
) -> dict:
    """Sobol indices (a) over the design space, (b) over the uncertain inputs at ``designs``."""
    study = problem.study
    cfg = study.uncertainty.sensitivity
    inputs = study.uncertain_inputs()
    bk = study.backend(backend)
    t0 = time.perf_counter()
    kw = dict(
        outputs=SOBOL_OUTPUTS,
        bootstrap=cfg.bootstrap,
        confidence=cfg.confidence,
        tolerance=cfg.convergence_tol,
        seed=cfg.seed,
        backend=bk,
        progress=progress,
    )
    result = {
        "outputs": list(SOBOL_OUTPUTS),
        "units": OUTPUT_UNITS,
        "inputs": {},
        "design_space": None,
    }
    tables = []
    if cfg.design_space:
        space = problem.space
        pd_ = {"num_vars": space.dim, "names": space.names, "bounds": [[0.0, 1.0]] * space.dim}
        r = uq.sobol(
            E.outputs_over_designs,
            (problem.outputs, space.to_design),
            pd_,
            cfg.base_samples,
            label="Sobol over the design space",
            **kw,
        )
        result["design_space"] = r.to_dict() | {
            "note": "d_i enters as its fraction of the admissible range given d_e"
        }
        tables.append(r.to_pandas().assign(analysis="design space"))
    for label, x in designs.items():
        r = uq.sobol(
            E.outputs_under_inputs,
            (problem.outputs, inputs, x),
            inputs.salib_problem(),
            cfg.base_samples,
            label=f"Sobol over the inputs at {label}",
            **kw,
        )
        result["inputs"][label] = r.to_dict() | {"design": np.asarray(x).tolist()}
        tables.append(r.to_pandas().assign(analysis=f"inputs at {label}"))
    result["seconds"] = time.perf_counter() - t0
    result["backend"] = bk.to_dict()
    if out is not None:
        write_json(Path(out) / "sensitivity.json", result)
        if tables:
            df = pd.concat(tables, ignore_index=True)
            cols = ["analysis", "output", "input", "S1", "S1_conf", "ST", "ST_conf"]
            write_atomic(Path(out) / "sensitivity.csv", df[cols].to_csv(index=False))
    return result


def robustness(
    problem: Problem,
    designs: dict[str, np.ndarray],
    out: Path | None = None,
    backend: str | None = None,
    progress=print,
) -> dict:
    """Monte-Carlo statistics of ``designs`` on common samples (paired comparison)."""
    study = problem.study
    cfg = study.uncertainty.robustness
    res = uq.montecarlo(
        problem.outputs,
        study.uncertain_inputs(),
        designs,
        cfg.samples,
        seed=cfg.seed,
        backend=study.backend(backend),
        progress=progress,
    )
    d = res.to_dict()
    if out is not None:
        write_json(Path(out) / "robustness.json", d)
        write_atomic(Path(out) / "robustness.csv", res.to_pandas().to_csv(index=False))
    return d


def robust_optimum(
    problem: Problem, storage: str, progress=print, backend: str | None = None
) -> uq.RobustOptimumResult:
    """Search the quantile objective under the violation-probability limit."""
    study = problem.study
    cfg = study.uncertainty.robust
    seed = study.search.seed + 1
    rp = uq.RobustProblem(
        problem.evaluate_samples,
        study.uncertain_inputs(),
        cfg.samples,
        cfg.quantile,
        cfg.max_violation_probability,
        seed,
        problem.space,
        problem.settings.__class__(
            name=f"{study.name}-robust",
            trials=cfg.trials,
            batch=study.search.batch,
            seed=study.search.seed,
            sampler=study.search.sampler,
            polish=study.search.polish,
            check_samples=cfg.check_samples,
        ),
        backend=study.backend(backend),
    )
    if progress:
        progress(
            f"robust optimum: P{round(100 * cfg.quantile)} of the objective over "
            f"{cfg.samples} samples (seed {seed}), violation probability <= "
            f"{cfg.max_violation_probability}"
        )
    res = optimise(rp, storage, progress=progress)
    ev = rp.evaluate(res.best_x[None])
    return uq.RobustOptimumResult(
        x=res.best_x,
        quantile=cfg.quantile,
        quantile_objective=float(ev.objective[0]),
        feasible=bool(ev.feasible[0]),
        violation_probability_on_search_samples=rp.violation_probability(res.best_x),
        samples=cfg.samples,
        seed=seed,
        search={
            "trials": res.trials,
            "answer_from": res.source,
            "polish": res.polish,
            "check": {k: v for k, v in res.check.items() if k != "histogram"},
        },
        design=problem.describe(res.best_x),
    )
