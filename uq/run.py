"""The UQ steps of a study: Sobol sensitivity, Monte-Carlo robustness, robust optimum."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from optimise.output import write_json
from optimise.problem import Problem
from optimise.search import Space, optimise

from . import evaluate as E
from .analyze import robustness as rob
from .analyze import sobol as sob
from .inputs import UncertainInputs
from .robust import RobustProblem
from .sample import montecarlo
from .sample import sobol as sobol_sample

__all__ = ["sensitivity", "robustness", "robust_optimum"]


def _backend(study, override):
    b = study.uncertainty.backend
    return dict(
        backend_name=override or b.name, workers=b.workers, scheduler=b.scheduler, chunk=b.chunk
    )


def _sobol_pair(problem_dict, fn, extra, base, cfg, bk, label, progress):
    """Indices at N and 2N (the convergence check) through chunked evaluation."""
    from .parallel import map_chunks

    res = {}
    for n in (base, 2 * base):
        U = sobol_sample.sample(problem_dict, n, cfg.seed)
        parts = map_chunks(fn, [U], extra=extra, label=f"{label} N={n}", progress=progress, **bk)
        Y = E.concat(parts)
        Y = {k: v for k, v in Y.items() if k in E.SOBOL_OUTPUTS}
        # point estimates suffice at N (convergence check); intervals at 2N
        res[n] = sob.analyze(
            problem_dict,
            Y,
            n,
            bootstrap=cfg.bootstrap if n > base else 10,
            confidence=cfg.confidence,
            seed=cfg.seed,
        )
    conv = sob.convergence(res[base], res[2 * base], cfg.convergence_tol)
    return res[2 * base], conv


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
    inputs = UncertainInputs(study)
    bk = _backend(study, backend)
    t0 = time.perf_counter()
    result = {
        "outputs": list(E.SOBOL_OUTPUTS),
        "units": E.OUTPUT_UNITS,
        "inputs": {},
        "design_space": None,
    }
    if cfg.design_space:
        space = Space(problem)
        pd_ = {"num_vars": space.dim, "names": space.names, "bounds": [[0.0, 1.0]] * space.dim}
        r, conv = _sobol_pair(
            pd_,
            E.outputs_over_designs,
            (problem, space),
            cfg.base_samples,
            cfg,
            bk,
            "Sobol over the design space",
            progress,
        )
        result["design_space"] = r.to_dict() | {
            "convergence": conv,
            "note": "d_i enters as its fraction of the admissible range given d_e",
        }
    for label, x in designs.items():
        r, conv = _sobol_pair(
            inputs.salib_problem(),
            E.outputs_under_inputs,
            (problem, inputs, x),
            cfg.base_samples,
            cfg,
            bk,
            f"Sobol over the inputs at {label}",
            progress,
        )
        result["inputs"][label] = r.to_dict() | {
            "convergence": conv,
            "design": np.asarray(x).tolist(),
        }
    result["seconds"] = time.perf_counter() - t0
    result["backend"] = bk
    if out is not None:
        write_json(Path(out) / "sensitivity.json", result)
    return result


def robustness(
    problem: Problem,
    designs: dict[str, np.ndarray],
    out: Path | None = None,
    backend: str | None = None,
    progress=print,
    keep_samples: int = 5000,
) -> dict:
    """Monte-Carlo statistics of ``designs`` on common samples (paired comparison)."""
    from .parallel import map_chunks

    study = problem.study
    cfg = study.uncertainty.robustness
    inputs = UncertainInputs(study)
    bk = _backend(study, backend)
    t0 = time.perf_counter()
    U = montecarlo.sample(inputs.dim, cfg.samples, cfg.seed)
    Y = {}
    for label, x in designs.items():
        parts = map_chunks(
            E.outputs_under_inputs,
            [U],
            extra=(problem, inputs, x),
            label=f"Monte Carlo at {label}",
            progress=progress,
            **bk,
        )
        Y[label] = E.concat(parts)
    res = rob.analyze(Y)
    res["seconds"] = time.perf_counter() - t0
    res["inputs"] = inputs.names
    res["backend"] = bk
    # a thinned copy of the samples for the report's histograms and CDFs
    keep = min(keep_samples, cfg.samples)
    res["samples"] = {
        d: {
            k: Y[d][k][:keep].astype(float).round(8).tolist()
            for k in ("F_z_hat", "T_y_hat", "objective")
        }
        for d in Y
    }
    if out is not None:
        write_json(Path(out) / "robustness.json", res)
    return res


def robust_optimum(problem: Problem, storage: str, progress=print) -> dict:
    """Search the quantile objective under the violation-probability limit."""
    study = problem.study
    cfg = study.uncertainty.robust
    inputs = UncertainInputs(study)
    rp = RobustProblem(
        problem,
        inputs,
        cfg.samples,
        cfg.quantile,
        cfg.max_violation_probability,
        study.search.seed + 1,
    )
    if progress:
        progress(
            f"robust optimum: P{round(100 * cfg.quantile)} of the objective over "
            f"{cfg.samples} samples, violation probability <= {cfg.max_violation_probability}"
        )
    res = optimise(
        rp,
        storage,
        trials=cfg.trials,
        check_samples=cfg.check_samples,
        progress=progress,
        name=f"{study.name}-robust",
    )
    ev = rp.evaluate(res.best_x[None])
    return {
        "x": res.best_x.tolist(),
        "quantile_objective": float(ev.objective[0]),
        "feasible": bool(ev.feasible[0]),
        "violation_probability_on_search_samples": rp.violation_probability(res.best_x),
        "search": {
            "trials": res.trials,
            "answer_from": res.source,
            "polish": res.polish,
            "check": {k: v for k, v in res.check.items() if k != "histogram"},
        },
    }
