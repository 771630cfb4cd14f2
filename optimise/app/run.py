"""The application layer: the ``run`` job, end to end.

The only place that knows every other layer: it builds the problem from the
study, runs the search (:mod:`optimise.search`) and the UQ steps (:mod:`uq`),
writes the outputs and renders the reports (:mod:`reports`).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib.metadata
import json
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import optuna
import pandas as pd
import sqlalchemy

import model
from reports import write_reports
from uq.warmup import start as start_warmup

from ..input_errors import InputFileError, StudyError
from ..output import write_atomic, write_json
from ..problem import Problem
from ..search import SearchResult, StorageMismatchError, optimise
from ..storage import (
    FRESH_JOIN,
    GRACE_PERIOD,
    is_shared,
    make_storage,
    start_fresh,
    trials_in_flight,
)
from ..study import Study
from . import terminal, uq_steps
from .stages import check_sentence, stage_lines, stage_table

__all__ = [
    "run_study",
    "RunResult",
    "ACTIVE_TOL",
    "transient_histories",
    "design_summary",
    "versions",
    "seeds",
]

#: A constraint whose normalised margin is below this is reported active.
ACTIVE_TOL = 1e-3
#: The distributions whose versions ``summary.json`` records (``versions``).
DEPENDENCIES = (
    "compliant-joint-workbench",
    "numpy",
    "scipy",
    "numba",
    "optuna",
    "SALib",
    "pandas",
    "pydantic",
    "cvxpy",
    "joblib",
)


def versions() -> dict[str, str | None]:
    """Python and the installed version of each of :data:`DEPENDENCIES` (None: not installed)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in DEPENDENCIES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def seeds(study: Study) -> dict[str, int]:
    """Every seed a run of ``study`` uses, as used (defaults resolved)."""
    s = study.search
    out = {"search": s.seed, "optimality_check": s.seed}
    u = study.uncertainty
    if u is not None:
        if u.robust.enabled:
            out |= {"robust_search": s.seed, "robust_samples": u.robust.sample_seed(s.seed)}
        if u.sensitivity is not None:
            out["sensitivity"] = u.sensitivity.seed
        if u.robustness is not None:
            out["robustness"] = u.robustness.seed
    out["capture"] = study.constraints.capture.seed
    return out


#: The marker naming the study whose results an output folder holds.
MARKER = ".cjw-study.json"
#: The advisory lock of an output folder (holds the PID of the run using it).
LOCK = ".cjw.lock"
#: The files a run writes (``--fresh`` removes them, and only them).
RESULT_FILES = (
    "summary.json",
    "trials.csv",
    "check_histogram.json",
    "transient.json",
    "sensitivity.json",
    "sensitivity.csv",
    "robustness.json",
    "robustness.csv",
    "capture.json",
    "capture.csv",
    "plotly.min.js",
    *(f"{p}.html" for p in ("index", "optimisation", "sensitivity", "robustness")),
    *(f"{p}.html" for p in ("transient", "capture")),
)


def study_fingerprint(study: Study) -> str:
    """sha256 of the normalised study (validated, SI, sorted keys; not its path or comments)."""
    d = study.model_dump(mode="json", by_alias=True, exclude={"source", "sha256"})
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


def sqlite_url(db: Path) -> str:
    """The SQLAlchemy URL of the SQLite file ``db``, quoted: ``?``, ``#``, ``%`` stay in the
    path (an f-string URL would cut it at ``?`` and open another file)."""
    url = sqlalchemy.engine.URL.create("sqlite", database=str(Path(db).absolute()))
    return url.render_as_string(hide_password=False)


@contextlib.contextmanager
def folder_lock(out: Path):
    """Hold the advisory lock of ``out`` (``fcntl.flock`` on ``.cjw.lock``, holding the PID).

    A second run on the same folder gets :class:`InputFileError` naming the running PID.
    The lock goes with the process (a killed run leaves no stale lock).
    """
    path = out / LOCK
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            raise InputFileError(
                str(out),
                "--out",
                ...,
                f"another run (PID {pid}) is using this output folder; wait for it to end "
                "or choose another --out",
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)


def _claim_folder(study: Study, out: Path, fresh: bool) -> None:
    """Refuse a folder holding another study's results (unless ``fresh``); write the marker."""
    fp = study_fingerprint(study)
    marker = out / MARKER
    prev = None
    if marker.exists():
        try:
            prev = json.loads(marker.read_text())
            prev["sha256"]
        except (ValueError, KeyError, TypeError):
            prev = {"name": "?", "file": "?", "sha256": "unreadable marker"}
    elif (out / "summary.json").exists() or (out / "optuna.db").exists():
        prev = {"name": "?", "file": "?", "sha256": "results without a study marker"}
    if prev is not None and prev["sha256"] != fp:
        if not fresh:
            raise StudyError(
                study.source,
                "",
                ...,
                f"the output folder {out} holds results of study {prev.get('name')!r} "
                f"({prev.get('file')}, sha256 {str(prev['sha256'])[:12]}), not of this study "
                f"{study.name!r} ({study.source}, sha256 {fp[:12]}); pass --fresh to discard "
                "them or --out to use another folder",
            )
    if fresh:
        for name in (*RESULT_FILES, "optuna.db"):
            (out / name).unlink(missing_ok=True)
    write_atomic(
        marker, json.dumps({"name": study.name, "file": study.source, "sha256": fp}) + "\n"
    )


def _init_sqlite(url: str, attempts: int = 6) -> None:
    """Create Optuna's tables in a SQLite storage, retrying when another process (a reader
    watching the folder) creates them at the same moment."""
    for attempt in range(attempts):
        try:
            optuna.storages.RDBStorage(url).remove_session()
            return
        except (sqlalchemy.exc.IntegrityError, sqlalchemy.exc.OperationalError):
            if attempt == attempts - 1:
                raise
            time.sleep(0.2 * (attempt + 1))


def _check_storage(study: Study, out: Path, fresh: bool, url: str | None = None):
    """The Optuna storage of a run: SQLite in the output folder, or a server URL."""
    if url is None:
        db = out / "optuna.db"
        if fresh and db.exists():
            db.unlink()
        url = sqlite_url(db)
        _init_sqlite(url)
        exists = db.exists()
    else:
        exists = True
    storage = make_storage(url)
    if fresh and is_shared(storage):

        def discard():
            busy = trials_in_flight(storage, study.name)
            if busy:
                shown = sqlalchemy.engine.make_url(url).render_as_string(hide_password=True)
                raise InputFileError(
                    shown,
                    f"study {study.name!r}",
                    f"{busy} trial(s) in flight",
                    "--fresh would discard the trials of a worker that is running this "
                    "study now; start further workers without --fresh, or stop the running "
                    f"ones first (a dead worker's trials count for {GRACE_PERIOD} s after "
                    f"its last heartbeat; workers started with --fresh within {FRESH_JOIN:g} "
                    "s of each other share one fresh start)",
                )
            for s in optuna.get_all_study_summaries(storage):
                if (
                    s.study_name == study.name
                    or s.study_name.startswith(f"{study.name}:final:")
                    or (s.study_name.startswith(f"{study.name}-robust"))
                ):
                    optuna.delete_study(study_name=s.study_name, storage=storage)

        # workers launched together all carry --fresh: one discards, the others join
        start_fresh(storage, study.name, discard)
    if exists:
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


@dataclass(frozen=True)
class RunResult:
    """The outcome of ``run``: the summary (plain numbers) and the trial table.

    Attributes
    ----------
    summary : dict
        What ``summary.json`` holds.
    search : SearchResult
        The deterministic search (answer, polish, check, trial history).
    folder : Path
        The output folder.
    """

    summary: dict
    search: SearchResult
    folder: Path

    @property
    def path(self) -> Path:
        """``summary.json``."""
        return self.folder / "summary.json"

    def to_dict(self) -> dict:
        return self.summary

    def to_pandas(self) -> pd.DataFrame:
        """One row per finished trial (``trials.csv``)."""
        return self.search.to_pandas()


def transient_histories(problem: Problem, designs: dict[str, np.ndarray], t_end: float) -> dict:
    """Exact load histories of named designs after latch (F_z, T_y, load-cell channels).

    The data of the reports' transient page: ``t`` and, per signal, one list
    per design, on 2001 points over [0, t_end].
    """
    t = np.linspace(0.0, t_end, 2001)
    X = np.array(list(designs.values()))
    h = model.time_response(
        model.stiffness(X, extrapolate=True),
        problem.mass,
        problem.conditions,
        t,
        fidelity=problem.fidelity,
        dofs=problem.study.model.dofs,
        loss_factor=problem.loss,
    )
    return {
        "t_s": t.tolist(),
        "designs": list(designs),
        "signals": {
            sig: {d: h.signal(sig)[i].tolist() for i, d in enumerate(designs)}
            for sig in ("F_z", "T_y", "F_ch0", "F_ch1")
        },
        "units": {"F_z": "N", "T_y": "N m", "F_ch0": "N", "F_ch1": "N"},
        "b_lc_m": model.B_LC,
    }


def run_study(
    study: Study,
    out: str | Path | None = None,
    *,
    trials: int | None = None,
    check_samples: int | None = None,
    fresh: bool = False,
    progress=print,
    uq: bool = True,
    backend: str | None = None,
    reports: bool = True,
    storage: str | None = None,
) -> RunResult:
    """Optimise ``study``; write ``summary.json``, ``trials.csv`` and the rest to ``out``.

    Interrupting it (Ctrl-C, kill) loses no finished trial: the next call
    with the same ``out`` resumes. ``storage`` (or the study's ``search.storage``) is
    an SQLAlchemy URL of a shared Optuna storage (e.g. PostgreSQL): several workers
    started on the same study then share its trials; default SQLite in ``out``.
    """
    t_start = time.perf_counter()
    out = Path(out) if out is not None else Path("results") / study.name
    if out.exists() and not out.is_dir():
        raise InputFileError(str(out), "--out", ..., "an output folder, but this is a file")
    out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out):
        _claim_folder(study, out, fresh)
        return _run_locked(
            study,
            out,
            t_start,
            trials,
            check_samples,
            fresh,
            progress,
            uq,
            backend,
            reports,
            storage,
        )


def _run_locked(
    study, out, t_start, trials, check_samples, fresh, progress, uq, backend, reports, storage
) -> RunResult:
    """:func:`run_study` inside the folder's lock."""
    storage = _check_storage(study, out, fresh, storage or study.search.storage)
    # a cold cache: a second process compiles the contact and bootstrap kernels this run
    # needs while this one compiles the rigid-body kernels the Problem's first evaluations need
    u, c = study.uncertainty, study.constraints
    contact = uq or c.misalignment.mode == "computed" or study.objective.contact.weight > 0
    sobol = uq and u is not None and u.sensitivity is not None
    helper = start_warmup(("small",) + ("contact",) * contact + ("bootstrap",) * sobol)
    try:
        return _run_problem(
            study, out, t_start, trials, check_samples, progress, uq, backend, reports, storage
        )
    finally:
        if helper is not None:
            helper.close()


def _run_problem(
    study, out, t_start, trials, check_samples, progress, uq, backend, reports, storage
) -> RunResult:
    """:func:`run_study` once the storage is checked."""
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
    try:
        res = optimise(
            problem, storage, trials=n_trials, check_samples=check_samples, progress=progress
        )
    except StorageMismatchError as e:
        where = out / "optuna.db" if not is_shared(storage) else "the --storage"
        raise StudyError(
            study.source,
            "",
            ...,
            f"{where}: {e}; pass --fresh to discard it or --out to use another folder",
        ) from None
    base = problem.describe(study.baseline().to_array())
    best = problem.describe(res.best_x)
    active = [c for c in problem.constraint_names if abs(best["constraints"][c]["g"]) < ACTIVE_TOL]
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
        "versions": versions(),
        "seed": study.search.seed,
        "seeds": seeds(study),
        "model": {
            "fidelity": problem.fidelity,
            "dofs": study.model.dofs,
            "loss_factor": study.model.loss_factor.model_dump(),
            "stiffness": "chi-estimator (Eq. 13-16), errata E1/E2",
            "calibration": None if problem.calibration is None else problem.calibration.describe(),
        },
        "objective": {
            "mode": study.objective.mode,
            "weights": study.objective.weights.model_dump(),
            "contact": study.objective.contact.model_dump()
            | {
                "terms": "each load term = (1 - weight) x post-latch / baseline + weight x "
                "contact-phase initial peak (F^_zi, T^_yi) / baseline",
                "reference_contact_values": {
                    "F_z_Ns_per_m": float(problem.ref_contact[0]),
                    "T_y_Nms_per_m": float(problem.ref_contact[1]),
                }
                if problem.contact_weight > 0
                else None,
            },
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
            "initial_point": study.design.baseline if study.search.initial_point else None,
            "polish": res.polish,
        },
        "optimality_check": {k: v for k, v in res.check.items() if k != "histogram"}
        | ({"sentence": check_sentence(res.check)} if res.check.get("samples") else {}),
        "pareto_front": res.pareto,
        "timings_s": res.timings | {"total": time.perf_counter() - t_start},
    }
    designs = {"baseline": study.baseline().to_array(), "optimum": np.asarray(res.best_x)}
    if uq and study.uncertainty is not None:
        summary["uq"] = _run_uq(problem, study, storage, out, designs, backend, progress)
    if uq:
        rob = summary.get("uq", {}).get("robust_optimum")
        cap = uq_steps.capture(
            problem,
            designs,
            out,
            backend,
            progress,
            robust_constraint=None if rob is None else rob.get("capture"),
            active=active,
        )
        summary["capture"] = _capture_summary(cap)
        if progress and "binds_at_optimum" in cap:
            b = cap["binds_at_optimum"]
            o = cap["designs"]["optimum"]["tolerance"]
            progress(
                f"capture constraint at the optimum: "
                f"{'BINDS' if b['tolerance_constraint'] else 'does not bind'} -- tolerance "
                f"+-{o['lateral_mm']:.1f} mm x +-{o['tilt_deg']:.2f} deg vs the approach budget "
                f"+-{cap['budget']['lateral_mm']:g} mm x +-{cap['budget']['angular_deg']:g} deg "
                f"(g = {b['g']:.3f})"
            )
    none = {"designs": 0, "seconds": 0.0}
    summary["tolerance_evaluations"] = (
        problem.capture_tolerance.stats.to_dict() if problem.capture_tolerance else none
    )
    summary["contact_objective_evaluations"] = (
        problem.contact_loads.stats.to_dict() if problem.contact_loads else none
    )
    summary["timings_s"]["total"] = time.perf_counter() - t_start
    write_json(out / "check_histogram.json", res.check.get("histogram") or {})
    t10 = [v for d in (base, best) for v in d.get("t10_s", {}).values() if v is not None]
    write_json(
        out / "transient.json",
        transient_histories(problem, designs, float(min(20.0, max(0.5, 1.2 * max(t10 or [1]))))),
    )
    result = RunResult(summary, res, out)
    write_atomic(out / "trials.csv", result.to_pandas().to_csv(index=False, float_format="%.10g"))
    path = write_json(out / "summary.json", summary)
    if progress:
        f0, f1 = base["objective"], best["objective"]
        progress(
            f"optimum ({res.source}): objective {f1:.4f} vs baseline {f0:.4f} "
            f"({100 * improvement:.1f} % lower), feasible {best['feasible']}, "
            f"active: {', '.join(active) or 'none'}"
        )
        if res.check.get("samples"):
            progress(check_sentence(res.check))
        progress(f"summary: {path}")
    if reports:
        t1 = time.perf_counter()
        index = write_reports(out)
        t_reports = time.perf_counter() - t1
        if progress:
            progress(f"reports: {index}")
    summary["timings_s"]["total"] = time.perf_counter() - t_start
    summary["stages"] = stage_table(summary, res, t_reports if reports else None)
    write_json(out / "summary.json", summary)  # again, with the reports' time
    if progress:
        progress("")
        progress("where the time went")
        for line in stage_lines(summary["stages"]):
            progress(line)
        for line in design_summary(problem, designs, {"baseline": base, "optimum": best}):
            progress(line)
    return result


def design_summary(problem: Problem, designs: dict, described: dict | None = None) -> list[str]:
    """The closing tables of ``run``: the designs in study units beside the baseline,
    with Table 1 bounds, and each design's objective and constraints.

    ``designs`` maps names (baseline, optimum, robust) to SI arrays; ``described``
    holds :meth:`Problem.describe` results already computed.
    """
    described = dict(described or {})
    for name, x in designs.items():
        if name not in described:
            described[name] = problem.describe(x)
    study = problem.study
    lines = ["", "designs (study units)"]
    lines += terminal.design_table(study, designs)
    lines += ["", "objective and constraints (g <= 0 is feasible)"]
    lines += terminal.outcome_table(study, {n: described[n] for n in designs})
    return lines


def _capture_summary(cap: dict) -> dict:
    """The summary's view of ``capture.json``: tolerance and P(capture) per design."""
    return {
        "file": "capture.json",
        "budget": cap["budget"],
        "min_probability": cap["min_probability"],
        "dispersed": cap["dispersed"],
        "designs": {
            n: {
                "tolerance_lateral_mm": d["tolerance"]["lateral_mm"],
                "tolerance_tilt_deg": d["tolerance"]["tilt_deg"],
                "tolerance_scale": d["tolerance"]["scale"],
                "p_capture": d["probability"]["probability"],
                "p_capture_interval": d["probability"]["interval"],
                "samples": d["probability"]["samples"],
                "meets_min_probability": d["meets_min_probability"],
            }
            for n, d in cap["designs"].items()
        },
        "binds_at_optimum": cap.get("binds_at_optimum"),
        "robust_constraint": cap.get("robust_constraint"),
        "robust_meets_min_probability": cap.get("robust_meets_min_probability"),
        "seconds": cap["seconds"],
    }


def _run_uq(problem, study, storage, out, designs, backend, progress) -> dict:
    """Robust optimum, Sobol sensitivity and Monte-Carlo robustness of a study.

    ``designs`` (baseline, optimum) gains the robust optimum when it is searched.
    """
    t0 = time.perf_counter()
    u = study.uncertainty
    result: dict = {"inputs": list(u.inputs)}
    det = dict(designs)
    if u.robust.enabled:
        t1 = time.perf_counter()
        r = uq_steps.robust_optimum(problem, storage, progress=progress, backend=backend)
        designs["robust"] = np.asarray(r.x)
        result["robust_optimum"] = r.to_dict() | {"seconds": time.perf_counter() - t1}
    if u.sensitivity is not None:
        if progress:
            progress(f"Sobol sensitivity: base N = {u.sensitivity.base_samples} (and 2N)")
        t1 = time.perf_counter()
        sens = uq_steps.sensitivity(problem, det, out, backend, progress)
        t_sens = time.perf_counter() - t1
        result["sensitivity"] = {
            "file": "sensitivity.json",
            "convergence": {k: v["convergence"] for k, v in sens["inputs"].items()}
            | (
                {"design_space": sens["design_space"]["convergence"]}
                if sens["design_space"]
                else {}
            ),
            "seconds": t_sens,
            "evaluations": 3
            * u.sensitivity.base_samples
            * (
                (problem.space.dim + 2 if sens["design_space"] else 0)
                + len(sens["inputs"]) * (len(u.inputs) + 2)
            ),
        }
    if u.robustness is not None:
        if progress:
            progress(f"Monte-Carlo robustness: {u.robustness.samples} paired samples")
        t1 = time.perf_counter()
        rob = uq_steps.robustness(problem, designs, out, backend, progress)
        t_rob = time.perf_counter() - t1
        result["robustness"] = {
            "file": "robustness.json",
            "P95_objective": {
                d: v["outputs"]["objective"]["p95"] for d, v in rob["designs"].items()
            },
            "P95_F_z_hat": {d: v["outputs"]["F_z_hat"]["p95"] for d, v in rob["designs"].items()},
            "P95_T_y_hat": {d: v["outputs"]["T_y_hat"]["p95"] for d, v in rob["designs"].items()},
            "violation_probability": {d: v["violation"]["any"] for d, v in rob["designs"].items()},
            "any_covers": rob["any_covers"],
            "capture_violation": {
                d: v["violation"]["any_with_capture"]
                for d, v in rob["designs"].items()
                if "any_with_capture" in v["violation"]
            },
            "paired": rob["paired"],
            "seconds": t_rob,
            "evaluations": len(rob["designs"])
            * (u.robustness.samples + (rob["capture"].get("samples") or 0)),
        }
    result["seconds"] = time.perf_counter() - t0
    return result
