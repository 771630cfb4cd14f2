"""``run``: optimise one study and write its summary (the workbench's main job)."""

from __future__ import annotations

import platform
import time
from pathlib import Path

import optuna

import model

from .errors import StudyError
from .output import write_atomic, write_json
from .problem import CONSTRAINTS, Problem
from .search import optimise
from .study import Study

__all__ = ["run_study", "ACTIVE_TOL"]

#: A constraint whose normalised margin is below this is reported active.
ACTIVE_TOL = 1e-3


def _check_storage(study: Study, out: Path, fresh: bool) -> str:
    db = out / "optuna.db"
    if fresh and db.exists():
        db.unlink()
    storage = f"sqlite:///{db}"
    if db.exists():
        try:
            prev = optuna.load_study(study_name=study.name, storage=storage)
        except KeyError:
            return storage
        h = prev.user_attrs.get("study_sha256")
        if h and h != study.sha256:
            raise StudyError(
                study.source,
                "",
                ...,
                f"the output folder {out} holds a run of a different version of this study "
                f"(sha256 {h[:12]}...); pass --fresh to discard it or --out to use another folder",
            )
    return storage


def run_study(
    study: Study,
    out: str | Path | None = None,
    *,
    trials: int | None = None,
    check_samples: int | None = None,
    fresh: bool = False,
    progress=print,
    stop_after: int | None = None,
) -> Path:
    """Optimise ``study``; write ``summary.json`` and ``trials.csv`` to ``out``.

    Returns the summary's path. Interrupting it (Ctrl-C, kill) loses no
    finished trial: the next call with the same ``out`` resumes.
    """
    t_start = time.perf_counter()
    out = Path(out) if out is not None else Path("results") / study.name
    out.mkdir(parents=True, exist_ok=True)
    storage = _check_storage(study, out, fresh)
    problem = Problem(study)
    ost = optuna.create_study(
        storage=storage,
        study_name=study.name,
        load_if_exists=True,
        **(
            {"directions": ["minimize", "minimize"]}
            if study.objective.mode == "pareto"
            else {"direction": "minimize"}
        ),
    )
    ost.set_user_attr("study_sha256", study.sha256)
    n_trials = study.search.trials if trials is None else trials
    if progress:
        progress(
            f"study {study.name!r} ({study.source}): {n_trials} trials, "
            f"{study.model.fidelity} fidelity, {study.model.dofs}, seed {study.search.seed}"
        )
    res = optimise(
        problem,
        storage,
        trials=n_trials,
        check_samples=check_samples,
        progress=progress,
        stop_after=stop_after,
    )
    base = problem.describe(study.baseline().to_array())
    best = problem.describe(res.best_x)
    active = [c for c in CONSTRAINTS if abs(best["constraints"][c]["g"]) < ACTIVE_TOL]
    improvement = 1.0 - best["objective"] / base["objective"]
    summary = {
        "study": {
            "name": study.name,
            "file": study.source,
            "sha256": study.sha256,
            "description": study.description,
        },
        "package_version": model.__version__,
        "python": platform.python_version(),
        "seed": study.search.seed,
        "model": {
            "fidelity": study.model.fidelity,
            "dofs": study.model.dofs,
            "loss_factor": study.model.loss_factor.model_dump(),
            "stiffness": "chi-estimator (Eq. 13-16), errata E1/E2",
        },
        "objective": {
            "mode": study.objective.mode,
            "weights": study.objective.weights.model_dump(),
            "reference": study.design.baseline,
            "reference_values": {
                "F_z_Ns_per_m": float(problem.ref[0]),
                "T_y_Nms_per_m": float(problem.ref[1]),
            },
        },
        "baseline": base,
        "optimum": best,
        "improvement": improvement,
        "optimum_beats_baseline": bool(
            best["feasible"] and (not base["feasible"] or best["objective"] < base["objective"])
        ),
        "active_constraints": active,
        "search": {
            "trials": res.trials,
            "answer_from": res.source,
            "optuna_best": res.optuna_best,
            "discarded_in_flight": res.discarded_in_flight,
            "polish": res.polish,
        },
        "optimality_check": {k: v for k, v in res.check.items() if k != "histogram"},
        "pareto_front": res.pareto,
        "timings_s": res.timings | {"total": time.perf_counter() - t_start},
    }
    hist = res.check.get("histogram")
    write_json(out / "check_histogram.json", hist or {})
    lines = ["number,objective,feasible,F_z,T_y"] + [
        f"{h['number']},{h['objective']:.10g},{int(h['feasible'])},{h['F_z']:.10g},{h['T_y']:.10g}"
        for h in res.history
    ]
    write_atomic(out / "trials.csv", "\n".join(lines) + "\n")
    path = write_json(out / "summary.json", summary)
    if progress:
        f0, f1 = base["objective"], best["objective"]
        progress(
            f"optimum ({res.source}): objective {f1:.4f} vs baseline {f0:.4f} "
            f"({100 * improvement:.1f} % lower), feasible {best['feasible']}, "
            f"active: {', '.join(active) or 'none'}"
        )
        chk = res.check
        if chk.get("samples"):
            progress(
                f"optimality check: {chk['samples']} Sobol designs, {chk['feasible']} feasible, "
                f"best {chk['best_objective']:.4f}; {chk.get('verdict', '')}"
            )
        progress(f"summary: {path}")
    return path
