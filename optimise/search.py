"""The constrained search: Optuna, then a local polish, then an optimality check.

1. **Optuna** (TPE, or NSGA-II for the Pareto mode; this module), seeded,
   constraints set on each trial with ``trial.set_constraint``; designs are
   asked in batches and evaluated together by the vectorised model. The
   storage (:mod:`optimise.storage`) is an SQLite file in the output folder:
   an interrupted run resumes where it stopped, evaluating the trials that
   were in flight, and loses no finished trial; with one worker, a run stopped
   by Ctrl-C and resumed writes the history of an uninterrupted run.
2. **Polish** (:mod:`optimise.polish`): SLSQP from the best feasible trial on
   the smooth objective, in the unit cube of the free parameters, with
   forward-difference gradients computed in one vectorised batch. The final
   point is projected onto the linear constraints (box and ring width) by a
   small convex QP solved with cvxpy.
3. **Optimality check** (:mod:`optimise.optimality`): at least
   ``check_samples`` scrambled-Sobol designs through the vectorised model; the
   best feasible one is reported beside the optimiser's answer with the gap.
   If the sample found a better design, the polish is restarted from it, so
   the answer is never worse than the sample's best, and the summary says that
   this happened.
"""

from __future__ import annotations

import contextlib
import logging
import math
import signal
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import optuna

from model.design import PARAMETERS
from uq.progress import step

from .interrupt import check as check_interrupt
from .optimality import optimality_check
from .polish import POLISH_RESTARTS, polish, project
from .screen import SEARCH_MARGIN, Screen
from .storage import (
    LIVE,
    claim,
    drop_duplicates,
    fail_unclaimed,
    is_shared,
    mark_claimed,
    prune_surplus_waiting,
    shared_final,
)

log = logging.getLogger(__name__)

__all__ = [
    "PARAM_NAMES",
    "StorageMismatchError",
    "EvaluationLike",
    "Screen",
    "SEARCH_MARGIN",
    "SearchProblem",
    "SearchResult",
    "SearchSettings",
    "Space",
    "optimise",
]


class EvaluationLike(Protocol):
    """What the engine reads of an evaluation of N designs."""

    x: np.ndarray  # (N, 6) SI
    objective: np.ndarray  # (N,)
    objectives: np.ndarray  # (N, 2)
    constraints: np.ndarray  # (N, c), feasible when <= 0; NaN: not computed
    lower_bound: np.ndarray  # (N,) the objective where computed, else a lower bound of it
    status: dict  # expensive part -> (N,) codes of optimise.families.STATUS

    @property
    def feasible(self) -> np.ndarray: ...

    @property
    def violation(self) -> np.ndarray: ...


@dataclass(frozen=True)
class SearchSettings:
    """How to search: Optuna budget and sampler, polish, optimality check.

    ``rows_per_design`` is the number of model evaluations behind one design
    (the robust problem's samples), used to size the check's chunks.
    ``initial_points`` are designs (6,) in SI enqueued as the first trials
    (projected onto the space; enqueued once: a resumed run does not repeat them).
    """

    name: str
    trials: int = 300
    batch: int = 8
    seed: int = 0
    sampler: str = "tpe"
    polish: bool = True
    check_samples: int = 1_000_000
    multi_objective: bool = False
    polish_maxiter: int = 100
    rows_per_design: int = 1
    initial_points: tuple[tuple[float, ...], ...] = ()


class SearchProblem(Protocol):
    """The narrow interface the engine searches: no study, no model inside."""

    space: Space
    settings: SearchSettings
    constraint_names: tuple[str, ...]

    def evaluate(self, x: np.ndarray, screen: Screen | None = None) -> EvaluationLike: ...

    # optional: ``table(ev) -> {column: (N,) array}``, the trial table's columns
    # (``trials.csv``); without it the engine writes objective, g and feasibility.


#: The Optuna parameter of each free design parameter: its name and the factor from SI
#: to the study unit (mm, Shore A, %). ``d_i`` is searched as its fraction of the
#: admissible range given ``d_e`` (see :class:`Space`): a range in mm would depend on d_e.
PARAM_NAMES: dict[str, tuple[str, float | None]] = {
    "d_e": ("d_e_mm", 1e3),
    "d_i": ("d_i_frac", None),
    "b": ("b_mm", 1e3),
    "t": ("t_mm", 1e3),
    "H": ("H_shoreA", 1.0),
    "eps_r": ("eps_r_pct", 100.0),
}


class Space:
    """Map between the unit cube of the free parameters and designs (SI).

    ``d_i`` is parametrised as a fraction of its admissible range given
    ``d_e`` and the minimum ring width, so every point of the cube is a
    geometrically valid design (d_i < d_e) whenever the bounds allow one.

    Parameters
    ----------
    lo, hi : (6,) arrays
        Bounds of the six parameters in SI (equal where a parameter is fixed).
    annulus_min_width : float
        Minimum ring width (d_e - d_i) / 2 [m].
    """

    def __init__(self, lo, hi, annulus_min_width: float):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.free = np.flatnonzero(self.hi > self.lo)
        self.names = [PARAMETERS[j] for j in self.free]
        self.w2 = 2.0 * float(annulus_min_width)

    @property
    def dim(self) -> int:
        return len(self.free)

    @property
    def param_names(self) -> list[str]:
        """Names of the Optuna parameters (study units), in the order of the cube's axes."""
        return [PARAM_NAMES[n][0] for n in self.names]

    def param_bounds(self) -> list[tuple[float, float]]:
        """(low, high) of each Optuna parameter in its study unit (d_i: [0, 1])."""
        out = []
        for c, j in enumerate(self.free):
            f = PARAM_NAMES[self.names[c]][1]
            out.append((0.0, 1.0) if f is None else (self.lo[j] * f, self.hi[j] * f))
        return out

    def params_to_unit(self, p) -> np.ndarray:
        """Optuna parameter values (N, dim) in study units -> the unit cube (N, dim).

        An affine map per axis, so a sampler sees the same problem as in the cube.
        """
        p = np.atleast_2d(np.asarray(p, float))
        b = np.array(self.param_bounds()).reshape(-1, 2)
        return (p - b[:, 0]) / (b[:, 1] - b[:, 0])

    def unit_to_params(self, u) -> np.ndarray:
        """Inverse of :meth:`params_to_unit`."""
        u = np.atleast_2d(np.asarray(u, float))
        b = np.array(self.param_bounds()).reshape(-1, 2)
        return b[:, 0] + u * (b[:, 1] - b[:, 0])

    def to_design(self, u) -> np.ndarray:
        """(N, dim) in [0, 1] -> (N, 6) designs, SI."""
        u = np.atleast_2d(np.clip(np.asarray(u, float), 0.0, 1.0))
        x = np.tile(self.lo, (len(u), 1))
        for c, j in enumerate(self.free):
            x[:, j] = self.lo[j] + u[:, c] * (self.hi[j] - self.lo[j])
        if 1 in self.free:  # d_i within [lo, min(hi, d_e - 2 w_min)]
            c = list(self.free).index(1)
            top = np.clip(np.minimum(self.hi[1], x[:, 0] - self.w2), self.lo[1], None)
            x[:, 1] = self.lo[1] + u[:, c] * (top - self.lo[1])
        return x

    def to_unit(self, x) -> np.ndarray:
        """Inverse of :meth:`to_design` (N, 6) -> (N, dim)."""
        x = np.atleast_2d(np.asarray(x, float))
        u = np.empty((len(x), self.dim))
        for c, j in enumerate(self.free):
            u[:, c] = (x[:, j] - self.lo[j]) / (self.hi[j] - self.lo[j])
        if 1 in self.free:
            c = list(self.free).index(1)
            top = np.clip(np.minimum(self.hi[1], x[:, 0] - self.w2), self.lo[1], None)
            span = np.where(top > self.lo[1], top - self.lo[1], 1.0)
            u[:, c] = (x[:, 1] - self.lo[1]) / span
        return np.clip(u, 0.0, 1.0)


@dataclass(frozen=True)
class SearchResult:
    """What a search found and how (plain numbers only).

    Attributes
    ----------
    best_x : (6,) the answer, SI.
    source : where the answer came from: ``optuna``, ``polish`` (from the best trial),
        ``check`` (the optimality check's best sample) or ``check+polish`` (polished from it).
    trials : finished Optuna trials.
    optuna_best : best objective among the trials.
    polish, check : the polish and optimality-check records.
    history : one record per finished trial: number, source (the sampler, ``initial
        point`` or ``retry``) and the problem's table columns (``table``), as computed
        when the trial was told (stored in the trial, so a resumed run has them all).
    pareto : the non-dominated feasible trials (Pareto mode).
    discarded_in_flight : trials of an interrupted run marked failed on resume (asked
        again); the in-flight trials with all their parameters are evaluated instead.
    timings : seconds per stage.
    """

    best_x: np.ndarray
    source: str
    trials: int
    optuna_best: float
    polish: dict
    check: dict
    history: list[dict] = field(default_factory=list)
    pareto: list[dict] = field(default_factory=list)
    discarded_in_flight: int = 0
    timings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The JSON form (without the trial history, see :meth:`to_pandas`)."""
        return {
            "best_x": np.asarray(self.best_x, float).tolist(),
            "answer_from": self.source,
            "trials": self.trials,
            "optuna_best": self.optuna_best,
            "polish": self.polish,
            "check": {k: v for k, v in self.check.items() if k != "histogram"},
            "pareto": self.pareto,
            "discarded_in_flight": self.discarded_in_flight,
            "timings": self.timings,
        }

    def to_pandas(self):
        """One tidy row per finished trial (``trials.csv``), see ``history``."""
        import pandas as pd

        return pd.DataFrame(self.history)


def _rank(ev, i=None):
    """Sort key: feasible first by objective, infeasible by violation."""
    if i is None:
        return np.where(ev.feasible, ev.objective, np.inf), ev.violation
    return (0, ev.objective[i]) if ev.feasible[i] else (1, ev.violation[i])


def _num(v):
    """A table cell as JSON: bool, finite float, or None (NaN, inf)."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    v = float(v)
    return v if math.isfinite(v) else None


def _table(problem, ev) -> dict[str, np.ndarray]:
    """The trial-table columns of an evaluation: the problem's ``table``, or a generic one."""
    fn = getattr(problem, "table", None)
    if fn is not None:
        return fn(ev)
    cols = {"objective": np.asarray(ev.objective)}
    F = np.asarray(ev.objectives)
    for k in range(F.shape[1]):
        cols[f"objective_{k}"] = F[:, k]
    for j, name in enumerate(problem.constraint_names):
        cols[f"g_{name}"] = np.asarray(ev.constraints)[:, j]
    cols["feasible"] = np.asarray(ev.feasible)
    return cols


def _source(t, sampler: str) -> str:
    """Where a trial's parameters came from."""
    if "source" in t.user_attrs:
        return str(t.user_attrs["source"])
    return "retry" if "failed_trial" in t.system_attrs else sampler


def _tell(ost, trial, ev, i, multi: bool, names, row: dict | None = None):
    """Tell one trial its result; a trial another worker already failed as stale (and
    enqueued again for retry) is left to that retry."""
    try:
        _tell_one(ost, trial, ev, i, multi, names, row)
    except optuna.exceptions.UpdateFinishedTrialError:
        log.warning(
            "trial %d was failed as stale by another worker; its retry will evaluate it",
            trial.number,
        )


def _tell_one(ost, trial, ev, i, multi: bool, names, row: dict | None = None):
    for j, name in enumerate(names):
        g = float(ev.constraints[i, j])
        trial.set_constraint(name, g if math.isfinite(g) else 1e6)
    trial.set_user_attr("x", [float(v) for v in ev.x[i]])
    trial.set_user_attr("feasible", bool(ev.feasible[i]))
    if row is not None:
        trial.set_user_attr("row", row)
    if multi:
        vals = [float(v) if math.isfinite(v) else 1e6 for v in ev.objectives[i]]
    else:
        v = float(ev.objective[i])
        vals = v if math.isfinite(v) else 1e6
    ost.tell(trial, vals)


def _seed_batch(sampler, seed: int, n_done: int) -> None:
    """Reseed ``sampler`` (and its random sampler) from (study seed, completed trials).

    A batch's points then depend only on the seed and on the completed trials it sees,
    not on the sampler's running state: a run interrupted and resumed (its in-flight
    trials failed and asked again) asks the same points as an uninterrupted run.
    """
    a, b = np.random.SeedSequence([int(seed), int(n_done)]).generate_state(2)
    for holder, v in ((sampler, a), (getattr(sampler, "_random_sampler", None), b)):
        rng = getattr(holder, "_rng", None)
        if rng is not None:
            rng.rng.seed(int(v))


def _in_flight(ost, pnames, n_trials: int) -> tuple[list, int]:
    """The trials a stopped run left running: (trials to evaluate first, number failed).

    A run stopped by Ctrl-C leaves either no trial of its batch or every trial with all
    its parameters (the batch is asked with SIGINT held): those are evaluated in place,
    so the resumed run has the trial numbers and points of an uninterrupted one. A trial
    without all its parameters (a run killed while asking) fails the batch's trials: they
    are asked again (the same points, :func:`_seed_batch`, under new trial numbers). Trials
    beyond the budget are failed.
    """
    stale = ost.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    n_done = len(ost.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))
    keep = []
    if all(set(pnames) <= set(t.params) for t in stale):
        keep = stale[: max(0, n_trials - n_done)]
    for t in stale[len(keep) :]:
        ost.tell(t.number, state=optuna.trial.TrialState.FAIL)
    return [optuna.trial.Trial(ost, t._trial_id) for t in keep], len(stale) - len(keep)


@contextlib.contextmanager
def _sigint_deferred():
    """Hold SIGINT while a batch is asked or told, so a Ctrl-C never leaves a batch half
    asked or half told (it is delivered when the block ends).

    A Python-level handler records the signal: blocking it in the main thread alone
    (``pthread_sigmask``) does not hold it, the kernel gives it to another thread (numba's
    workers) and Python still raises it in the main thread at the next bytecode.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: got.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if got:  # delivered now, to the handler it was meant for
            signal.raise_signal(signal.SIGINT)


class StorageMismatchError(ValueError):
    """The storage holds trials of another parametrisation (e.g. an older version's)."""


def _check_params(ost, pnames, name: str) -> None:
    """Refuse a storage whose trials were searched under other parameter names."""
    for t in ost.get_trials(deepcopy=False):
        # a subset is fine: a trial killed while its parameters were being suggested
        if set(t.params) - set(pnames):
            raise StorageMismatchError(
                f"Optuna study {name!r} in the storage holds trials with the parameters "
                f"{sorted(t.params)}, this search uses {sorted(pnames)} (study units; a run of "
                "an older version stored the unit cube u_*): it cannot be resumed"
            )


def _enqueue_once(ost, space, designs) -> None:
    """Enqueue ``designs`` (SI) as trials unless a live trial (waiting, running or complete)
    already has their parameters: a resumed run does not repeat them, and one lost in flight
    by a killed run is enqueued again."""
    live = ost.get_trials(deepcopy=False, states=LIVE)
    for x0 in designs:
        p0 = space.unit_to_params(space.to_unit(np.asarray(x0, float)[None]))[0]
        params = {n: float(v) for n, v in zip(space.param_names, p0, strict=True)}
        if params and not any(t.system_attrs.get("fixed_params") == params for t in live):
            ost.enqueue_trial(params, user_attrs={"source": "initial point"})


def _run_optuna(problem, space, storage, n_trials, progress, name):
    s = problem.settings
    shared = is_shared(storage)
    multi = s.multi_objective
    if s.sampler == "nsga2":
        sampler = optuna.samplers.NSGAIISampler(seed=s.seed, population_size=max(8, s.batch))
    else:
        sampler = optuna.samplers.TPESampler(
            seed=s.seed,
            multivariate=True,
            constant_liar=True,
            n_startup_trials=min(max(16, 2 * space.dim), n_trials),
        )
    kw = {"directions": ["minimize", "minimize"]} if multi else {"direction": "minimize"}
    ost = optuna.create_study(
        storage=storage,
        sampler=sampler,
        study_name=name,
        load_if_exists=True,
        **kw,
    )
    pnames, pb = space.param_names, space.param_bounds()
    _check_params(ost, pnames, name)
    resumed, pending = 0, []
    if not shared:
        # one worker per folder: the trials in flight when a previous run stopped
        pending, resumed = _in_flight(ost, pnames, n_trials)
    _enqueue_once(ost, space, s.initial_points)
    t0 = time.perf_counter()
    while True:
        if shared:  # a dead worker's trials: failed after the grace period, then retried
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                optuna.storages.fail_stale_trials(ost)
                fail_unclaimed(ost, storage.get_heartbeat_stale_trial_callback())
            prune_surplus_waiting(ost, n_trials)
        live = ost.get_trials(deepcopy=False, states=LIVE)
        n_done = sum(t.state == optuna.trial.TrialState.COMPLETE for t in live)
        if n_done >= n_trials:
            break
        nb = min(s.batch, n_trials - len(live) + sum(t.state.name == "WAITING" for t in live))
        if nb <= 0 and not pending:  # the budget is claimed: other workers are finishing
            time.sleep(0.25)
            continue
        check_interrupt()  # a Ctrl-C a ctypes callback swallowed (optimise.interrupt)
        trials, pending = pending, []  # the interrupted batch first, as it was asked
        # a batch is asked and its parameters suggested with SIGINT held: a Ctrl-C leaves
        # either no trial of it or every trial with all its parameters (evaluated on resume)
        with _sigint_deferred():
            if not trials:
                _seed_batch(sampler, s.seed, n_done)
            for _ in range(0 if trials else nb):
                with warnings.catch_warnings():  # heartbeats with ask-and-tell are deliberate
                    warnings.filterwarnings("ignore", message="Heartbeat of storage")
                    trials.append(ost.ask())
                if shared:  # at once: a worker killed from here on leaves a stale, retried trial
                    storage.record_heartbeat(trials[-1]._trial_id)
                    mark_claimed(trials[-1])
            if shared:
                trials = claim(ost, drop_duplicates(ost, trials), n_trials)
                if not trials:
                    continue
            # parameters in study units (mm, Shore A, %): what optuna-dashboard shows
            p = np.array(
                [
                    [t.suggest_float(n, lo, hi) for n, (lo, hi) in zip(pnames, pb, strict=True)]
                    for t in trials
                ],
                float,
            ).reshape(len(trials), space.dim)
        ev = problem.evaluate(space.to_design(space.params_to_unit(p)), _search_screen(ost, multi))
        tab = _table(problem, ev)
        with _sigint_deferred():
            for i, t in enumerate(trials):
                row = {k: _num(v[i]) for k, v in tab.items()}
                _tell(ost, t, ev, i, multi, problem.constraint_names, row)
        if progress:
            n_now = n_done + len(trials)
            line = _progress_line(ost, n_now, n_trials, multi, time.perf_counter() - t0)
            step(progress, line, task=f"{name} trials", done=n_now, total=n_trials)
    return ost, resumed


def _incumbent(ost) -> float:
    """The best objective of the study's completed feasible trials (inf: none yet)."""
    vals = [
        t.value
        for t in ost.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
        if t.user_attrs.get("feasible") and t.value is not None
    ]
    return min(vals, default=math.inf)


def _search_screen(ost, multi: bool) -> Screen:
    """The screen of a search batch, from the storage alone (so a resumed run screens as an
    uninterrupted one): within :data:`SEARCH_MARGIN` of the best feasible trial; in the
    Pareto mode (no scalar incumbent) every design that meets the other constraints."""
    if multi:
        return Screen(feasible_only=True)
    return Screen(incumbent=_incumbent(ost), margin=SEARCH_MARGIN)


def _progress_line(ost, n_done, n_trials, multi, elapsed):
    if multi:
        try:
            front = len(ost.best_trials)
        except ValueError:
            front = 0
        return f"  trials {n_done}/{n_trials}  Pareto front {front}  [{elapsed:.1f} s]"
    feas = [
        t
        for t in ost.get_trials(deepcopy=False)
        if t.state.name == "COMPLETE" and t.user_attrs.get("feasible")
    ]
    best = min((t.value for t in feas), default=None)
    b = f"best {best:.4f} (feasible)" if best is not None else "no feasible trial yet"
    return f"  trials {n_done}/{n_trials}  {b}  [{elapsed:.1f} s]"


def optimise(
    problem: SearchProblem,
    storage: str,
    *,
    trials: int | None = None,
    check_samples: int | None = None,
    progress: Callable[[str], None] | None = print,
) -> SearchResult:
    """Run the three stages on ``problem``; Optuna state lives in ``storage``.

    ``problem`` is any :class:`SearchProblem`: its ``space``, its
    ``settings`` (whose ``name`` is the Optuna study name) and a vectorised
    ``evaluate``. ``trials`` and ``check_samples`` override the settings.
    """
    s = problem.settings
    n_trials = s.trials if trials is None else trials
    n_check = s.check_samples if check_samples is None else check_samples
    space = problem.space
    times = {}
    t0 = time.perf_counter()
    ost, resumed = _run_optuna(problem, space, storage, n_trials, progress, s.name)
    times["optuna_s"] = time.perf_counter() - t0
    complete = [t for t in ost.trials if t.state == optuna.trial.TrialState.COMPLETE]
    X = np.array([t.user_attrs["x"] for t in complete])
    # ranked under the screen of the best feasible trial: a design that could be the answer
    # has every part computed
    best_told = Screen(feasible_only=True) if s.multi_objective else Screen(_incumbent(ost))
    ev = problem.evaluate(X, best_told)
    # the table as told (stored in each trial); the re-evaluation fills a trial without one
    tab = None
    history = []
    for i, t in enumerate(complete):
        row = t.user_attrs.get("row")
        if row is None:
            tab = _table(problem, ev) if tab is None else tab
            row = {k: _num(v[i]) for k, v in tab.items()}
        history.append({"number": t.number, "source": _source(t, s.sampler)} | row)
    key_f, key_v = _rank(ev)
    order = np.lexsort((key_v, key_f))
    i_best = int(order[0])
    best_x, best_f, source = X[i_best], float(ev.objective[i_best]), "optuna"
    best_feasible = bool(ev.feasible[i_best])
    optuna_best = best_f
    pareto = []
    if s.multi_objective:
        F = ev.objectives
        index = {t.number: i for i, t in enumerate(complete)}
        # Optuna's front: the non-dominated trials among the feasible ones (constraints
        # set with trial.set_constraint <= 0), in trial order
        for i in (index[t.number] for t in ost.best_trials):
            pareto.append(
                {
                    "x": X[i].tolist(),
                    "F_z": float(F[i, 0]),
                    "T_y": float(F[i, 1]),
                    "objective": float(ev.objective[i]),
                }
            )
        pareto.sort(key=lambda p: p["F_z"])

    def try_polish(x_start):
        nonlocal best_x, best_f, best_feasible, source
        u, info = polish(
            problem,
            space,
            space.to_unit(x_start[None])[0],
            maxiter=s.polish_maxiter,
            screen=Screen(best_f if best_feasible else math.inf, SEARCH_MARGIN),
        )
        xp = project(space, space.to_design(u[None])[0])
        evp = problem.evaluate(xp[None])
        info |= {"objective": float(evp.objective[0]), "feasible": bool(evp.feasible[0])}
        if evp.feasible[0] and (not best_feasible or evp.objective[0] < best_f):
            best_x, best_f, best_feasible, source = xp, float(evp.objective[0]), True, "polish"
            info["accepted"] = True
        else:
            info["accepted"] = False
        return info

    def final() -> dict:
        """Polish, then the optimality check; the record every worker reports."""
        nonlocal best_x, best_f, best_feasible, source
        t1 = time.perf_counter()
        polish_info = {"run": False}
        if s.polish and space.dim > 0 and not s.multi_objective:
            polish_info = {"run": True} | try_polish(best_x)
            # a polish that ends infeasible (SLSQP's line search can stall on a constraint
            # corner) is restarted from the next-best feasible trials, at most POLISH_RESTARTS
            restarts = []
            if not polish_info["accepted"]:
                others = [int(i) for i in order[1:] if ev.feasible[i]][:POLISH_RESTARTS]
                for i in others:
                    info = try_polish(X[i])
                    restarts.append({"trial": int(complete[i].number)} | info)
                    if info["accepted"]:
                        break
            polish_info["restarts"] = restarts
        t_polish = time.perf_counter() - t1
        t2 = time.perf_counter()
        check = optimality_check(
            problem, space, n_check, s.seed, incumbent=best_f if best_feasible else math.inf
        )
        if check.get("best_x") is not None:
            cb = check["best_objective"]
            check["optimiser_objective"] = best_f
            check["gap"] = (best_f - cb) / abs(cb) if cb else None
            if best_feasible and best_f <= cb:
                check["verdict"] = "optimiser at least as good as the best sample"
            else:
                # the sample beat the optimiser: the answer comes from the sample, polished
                # from there when the study polishes ("check+polish"), else as sampled ("check")
                info = {"run": False}
                if s.polish and space.dim > 0 and not s.multi_objective:
                    info = {"run": True} | try_polish(np.asarray(check["best_x"]))
                if info.get("accepted") and best_f <= cb:
                    source = "check+polish"
                else:
                    best_x, best_f, best_feasible, source = (
                        np.asarray(check["best_x"]),
                        cb,
                        True,
                        "check",
                    )
                check["verdict"] = "the sample beat the optimiser; answer taken from the sample" + (
                    " after polishing it" if source == "check+polish" else ""
                )
                check["repolish"] = info
                check["final_objective"] = best_f
        elif check.get("samples"):
            check["optimiser_objective"] = best_f
            check["verdict"] = (
                "no sample is both feasible and at least as good as the optimiser's answer"
                if check["complete"]
                else f"partial: no sample determined is both feasible and at least as good as "
                f"the optimiser's answer; {check['skipped']} candidate(s) not determined"
            )
        return {
            "best_x": np.asarray(best_x, float).tolist(),
            "source": source,
            "polish": polish_info,
            "check": check,
            "polish_s": t_polish,
            "check_s": time.perf_counter() - t2,
        }

    rec = shared_final(storage, s.name, n_trials, n_check, final) if is_shared(storage) else final()
    times["polish_s"], times["check_s"] = rec["polish_s"], rec["check_s"]
    return SearchResult(
        best_x=np.asarray(rec["best_x"], float),
        source=rec["source"],
        trials=len(complete),
        optuna_best=optuna_best,
        polish=rec["polish"],
        check=rec["check"],
        history=history,
        pareto=pareto,
        discarded_in_flight=resumed,
        timings=times,
    )
