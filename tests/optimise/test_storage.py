"""Unit checks of the shared-storage bookkeeping (optimise/storage.py) on a SQLite study.

The races they pin were met on CI with PostgreSQL and three worker processes
(test_shared_storage.py); here each state is built directly, so the check is exact.
"""

from __future__ import annotations

import datetime
import warnings

import optuna
import pytest

from optimise.storage import (
    FRESH_JOIN,
    fail_unclaimed,
    is_claimed,
    mark_claimed,
    prune_surplus_waiting,
    start_fresh,
)

DIST = {"x": optuna.distributions.FloatDistribution(0.0, 1.0)}


@pytest.fixture
def study(tmp_path):
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna.create_study(storage=f"sqlite:///{tmp_path / 's.db'}", study_name="s")


def _complete(study, n):
    for i in range(n):
        study.add_trial(
            optuna.create_trial(params={"x": 0.1 * i}, distributions=DIST, value=float(i))
        )


def _states(study):
    return [t.state.name for t in study.get_trials(deepcopy=False)]


def test_a_retry_enqueued_after_the_budget_filled_is_pruned(study):
    # the CI race: a stale trial failed, another worker asked a trial in its place before
    # the retry was enqueued, so the budget (4) completed and the retry waits beyond it
    _complete(study, 4)
    study.enqueue_trial({"x": 0.5})
    assert _states(study) == ["COMPLETE"] * 4 + ["WAITING"]
    assert prune_surplus_waiting(study, 4) == 1
    last = study.get_trials(deepcopy=False)[-1]
    assert last.state.name == "PRUNED" and last.user_attrs["surplus"] is True
    assert prune_surplus_waiting(study, 4) == 0  # idempotent: nothing left to take


def test_a_waiting_trial_within_the_budget_is_kept(study):
    _complete(study, 3)
    study.enqueue_trial({"x": 0.5})
    assert prune_surplus_waiting(study, 4) == 0
    assert _states(study)[-1] == "WAITING"
    # and one beyond the first n live trials (by number) is surplus before the budget fills
    study.enqueue_trial({"x": 0.6})
    assert prune_surplus_waiting(study, 4) == 1
    assert _states(study)[-2:] == ["WAITING", "PRUNED"]


def test_a_waiting_trial_popped_by_another_worker_is_left_to_it(study):
    _complete(study, 4)
    study.enqueue_trial({"x": 0.5})
    t = study.get_trials(deepcopy=False)[-1]
    assert study._storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.RUNNING)
    assert prune_surplus_waiting(study, 4) == 0
    assert _states(study)[-1] == "RUNNING"


def test_the_claim_mark_is_not_inherited_by_a_retry(study):
    t = study.ask()
    mark_claimed(t)
    frozen = study.get_trials(deepcopy=False)[-1]
    assert is_claimed(frozen)
    # Optuna's retry copies the user attributes into the new trial
    study.add_trial(
        optuna.create_trial(
            state=optuna.trial.TrialState.WAITING, user_attrs=dict(frozen.user_attrs)
        )
    )
    copy = study.get_trials(deepcopy=False)[-1]
    assert copy.user_attrs["claimed"] == frozen.number and not is_claimed(copy)


def test_a_popped_retry_without_a_heartbeat_is_failed_and_retried(study, monkeypatch):
    # a worker killed between popping a retried trial and its first heartbeat: the trial
    # carries the original's claim mark, and must still be failed once it is old enough
    first = study.ask()
    mark_claimed(first)
    study.tell(first, state=optuna.trial.TrialState.FAIL)
    frozen = study.get_trials(deepcopy=False)[-1]
    study.add_trial(
        optuna.create_trial(
            state=optuna.trial.TrialState.WAITING, user_attrs=dict(frozen.user_attrs)
        )
    )
    popped = study.ask()  # pops the retry: RUNNING, never claimed by its own number
    assert popped.number == 1
    retried = []
    later = datetime.datetime.now() + datetime.timedelta(seconds=3600)

    class _Clock(datetime.datetime):
        @classmethod
        def now(cls, tz=None):
            return later

    monkeypatch.setattr("optimise.storage.datetime.datetime", _Clock)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fail_unclaimed(study, lambda s, t: retried.append(t.number))
    assert _states(study)[1] == "FAIL" and retried == [1]


def test_a_bool_mark_is_not_a_claim(study):
    # True == 1 in Python: the mark of a study written before the fix must not read as
    # trial 1's own claim
    study.ask()
    t = study.ask()
    t.set_user_attr("claimed", True)
    assert not is_claimed(study.get_trials(deepcopy=False)[1])


def _names(storage):
    return sorted(s.study_name for s in optuna.get_all_study_summaries(storage))


def test_workers_started_together_share_one_fresh_start(tmp_path):
    """The first --fresh worker discards the study; one a moment later joins that fresh
    start instead of discarding again (it would discard the first one's trials)."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(f"sqlite:///{tmp_path / 'f.db'}")
    calls = []
    assert start_fresh(storage, "lab", lambda: calls.append(1)) is None
    assert calls == [1] and _names(storage) == ["lab:fresh:1"]
    age = start_fresh(storage, "lab", lambda: calls.append(2))
    assert calls == [1] and 0.0 <= age < FRESH_JOIN  # joined, nothing discarded


def test_a_fresh_start_long_ago_is_made_again(tmp_path):
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(f"sqlite:///{tmp_path / 'f.db'}")
    start_fresh(storage, "lab", lambda: None)
    tok = optuna.load_study(study_name="lab:fresh:1", storage=storage)
    tok.set_user_attr("created", tok.user_attrs["created"] - FRESH_JOIN - 1)
    calls = []
    assert start_fresh(storage, "lab", lambda: calls.append(1)) is None
    assert calls == [1] and _names(storage) == ["lab:fresh:2"]  # the old generation gone


def test_a_refused_fresh_start_is_not_joined(tmp_path):
    """A fresh start whose discard was refused (trials in flight) is marked failed: the
    next worker runs the check itself instead of joining a start that never happened."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(f"sqlite:///{tmp_path / 'f.db'}")

    def refuse():
        raise ValueError("1 trial(s) in flight")

    with pytest.raises(ValueError):
        start_fresh(storage, "lab", refuse)
    tok = optuna.load_study(study_name="lab:fresh:1", storage=storage)
    assert "in flight" in tok.user_attrs["failed"]
    with pytest.raises(ValueError):
        start_fresh(storage, "lab", refuse)
    calls = []
    assert start_fresh(storage, "lab", lambda: calls.append(1)) is None and calls == [1]
