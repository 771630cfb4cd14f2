"""Optuna storages of the search: a SQLite file for one worker, or a server for several.

A server storage (PostgreSQL, say) is shared by workers on one study: heartbeats
and a retry of failed trials cover a worker that dies, asked trials are claimed
within the budget, an initial point enqueued twice runs once, and the polish and
check run once for all (:func:`shared_final`).
"""

from __future__ import annotations

import datetime
import json
import time
import warnings

import optuna
import sqlalchemy

__all__ = [
    "FRESH_JOIN",
    "LIVE",
    "UNCLAIMED_AGE",
    "claim",
    "drop_duplicates",
    "fail_unclaimed",
    "is_shared",
    "make_storage",
    "shared_final",
    "start_fresh",
]


def is_shared(storage) -> bool:
    """True for a server storage that several workers may share (not a SQLite file)."""
    url = storage if isinstance(storage, str) else getattr(storage, "url", "")
    return not str(url).startswith("sqlite")


#: Seconds without a heartbeat before another worker fails a trial and enqueues it again.
#: The heartbeat is a Python thread, and a compiled batch holds the GIL while it runs: on
#: a loaded machine one batch took more than 8 s (the first value), so live trials were
#: failed as stale. A dead worker's trials are retried this long after it died.
GRACE_PERIOD = 60


def make_storage(url: str):
    """The Optuna storage of ``url``: the URL itself for SQLite (one worker per folder), an
    RDB storage with heartbeats and a retry of failed trials for a shared server storage
    (a worker that dies leaves its trials to the others: Optuna marks them failed after the
    grace period and enqueues them again)."""
    if not is_shared(url):
        return url
    for attempt in range(6):
        try:
            # heartbeats and their retry callback are "experimental" in Optuna 5: only that
            # warning is silenced, a deprecation still shows
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                retry = optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=3)
                return optuna.storages.RDBStorage(
                    url,
                    heartbeat_interval=1,
                    grace_period=GRACE_PERIOD,
                    heartbeat_stale_trial_callback=retry,
                )
        except sqlalchemy.exc.DBAPIError:
            # workers started together race to create Optuna's tables: the losers retry
            if attempt == 5:
                raise
            time.sleep(0.2 * (attempt + 1))
    raise AssertionError("unreachable")  # pragma: no cover


LIVE = (
    optuna.trial.TrialState.COMPLETE,
    optuna.trial.TrialState.RUNNING,
    optuna.trial.TrialState.WAITING,
)


#: A RUNNING trial that no worker claimed (heartbeat and ``claimed`` mark) this long after its
#: creation belongs to a worker that died inside ``ask`` (TPE samples after creating it).
UNCLAIMED_AGE = 30.0


def fail_unclaimed(ost, retry) -> None:
    """Fail (and retry) trials left RUNNING without a claim by a worker that died in ``ask``.

    Optuna's heartbeat covers a trial only from its first heartbeat on; a worker killed
    between the trial's creation and that heartbeat leaves a trial no heartbeat check sees.
    """
    now = datetime.datetime.now()
    for t in ost.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        if is_claimed(t) or t.datetime_start is None:
            continue
        if (now - t.datetime_start).total_seconds() > UNCLAIMED_AGE:
            try:
                if ost._storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.FAIL):
                    retry(ost, ost._storage.get_trial(t._trial_id))
            except optuna.exceptions.UpdateFinishedTrialError:
                pass  # another worker got there first


def trials_in_flight(storage, name: str) -> int:
    """RUNNING trials of study ``name`` that a live worker holds.

    A trial counts while its heartbeat is within the grace period; one without a claim
    (a worker inside ``ask``) counts for :data:`UNCLAIMED_AGE` seconds after its start.
    Zero for a SQLite storage (one worker per folder) or a study not in the storage.
    """
    if not is_shared(storage):
        return 0
    try:
        st = optuna.load_study(study_name=name, storage=storage)
    except KeyError:
        return 0
    stale = set(storage._get_stale_trial_ids(st._study_id))
    now = datetime.datetime.now()
    n = 0
    for t in st.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        if t._trial_id in stale:
            continue
        if not is_claimed(t) and t.datetime_start is not None:
            if (now - t.datetime_start).total_seconds() > UNCLAIMED_AGE:
                continue
        n += 1
    return n


def mark_claimed(trial) -> None:
    """Mark an asked trial as claimed by this worker (its heartbeat is already recorded).

    The mark is the trial's own number: Optuna's retry of a failed trial copies its user
    attributes into the new WAITING trial, so a plain flag would mark the copy claimed
    before any worker has popped it, and a worker killed between that pop and its first
    heartbeat would leave a RUNNING trial no check ever fails.
    """
    trial.set_user_attr("claimed", int(trial.number))


def is_claimed(t) -> bool:
    """True if ``t`` (a frozen trial) carries its own claim mark (see `mark_claimed`)."""
    mark = t.user_attrs.get("claimed")
    return isinstance(mark, int) and not isinstance(mark, bool) and mark == t.number


def prune_surplus_waiting(ost, n_trials: int) -> int:
    """Prune, as surplus and unevaluated, the WAITING trials the budget no longer needs.

    A worker that fails a dead worker's stale trials enqueues their retries one by one
    after failing them all; another worker polling in between sees the budget short and
    asks a new trial, which takes the failed trial's place. The retry then waits beyond
    the budget (``claim``'s rule: the first ``n_trials`` live trials by number), and once
    the budget is complete no worker asks again, so it would stay WAITING for good. Each
    such trial is taken atomically (WAITING to RUNNING, as Optuna's own pop does, so two
    workers never both take it) and pruned. Returns the number pruned.
    """
    live = ost.get_trials(deepcopy=False, states=LIVE)
    done = sum(t.state == optuna.trial.TrialState.COMPLETE for t in live) >= n_trials
    allowed = set(sorted(t.number for t in live)[:n_trials])
    n = 0
    for t in live:
        if t.state != optuna.trial.TrialState.WAITING or (t.number in allowed and not done):
            continue
        st = ost._storage
        try:
            if not st.set_trial_state_values(t._trial_id, optuna.trial.TrialState.RUNNING):
                continue  # another worker popped it first
            st.set_trial_user_attr(t._trial_id, "surplus", True)
            st.set_trial_state_values(t._trial_id, optuna.trial.TrialState.PRUNED)
            n += 1
        except optuna.exceptions.UpdateFinishedTrialError:
            continue
    return n


def claim(ost, trials, n_trials):
    """Keep the asked trials that fit in the budget (by trial number among the live ones);
    the others, asked concurrently by another worker, are pruned as surplus unevaluated."""
    live = sorted(t.number for t in ost.get_trials(deepcopy=False, states=LIVE))
    allowed = set(live[:n_trials])
    keep = []
    for t in trials:
        if t.number in allowed:
            keep.append(t)
        else:
            t.set_user_attr("surplus", True)
            ost.tell(t, state=optuna.trial.TrialState.PRUNED)
    return keep


def drop_duplicates(ost, trials):
    """Prune (as surplus, unevaluated) an enqueued trial whose parameters an earlier live
    trial already has: workers starting together may each enqueue the initial point."""
    live = {o.number: o for o in ost.get_trials(deepcopy=False, states=LIVE)}
    keep = []
    for t in trials:
        fixed = live[t.number].system_attrs.get("fixed_params") if t.number in live else None
        if fixed and any(
            n < t.number and o.system_attrs.get("fixed_params") == fixed for n, o in live.items()
        ):
            t.set_user_attr("surplus", True)
            ost.tell(t, state=optuna.trial.TrialState.PRUNED)
        else:
            keep.append(t)
    return keep


def shared_final(storage, name: str, n_trials: int, n_check: int, final, wait: float = 3600.0):
    """Run ``final`` once for every worker sharing a server storage.

    The worker that creates the Optuna study ``<name>:final:<trials>:<check>`` (a unique
    name in the storage, so exactly one succeeds) runs the polish and the check and stores
    the record there; the others wait for it, so every worker reports the same answer.
    """
    lock_name = f"{name}:final:{n_trials}:{n_check}"
    try:
        lock = optuna.create_study(storage=storage, study_name=lock_name)
    except optuna.exceptions.DuplicatedStudyError:
        lock = optuna.load_study(study_name=lock_name, storage=storage)
        t0 = time.perf_counter()
        while "record" not in lock.user_attrs:
            if time.perf_counter() - t0 > wait:
                raise TimeoutError(
                    f"storage study {lock_name!r}: the worker running the polish and check "
                    f"did not finish within {wait:.0f} s; delete that study to retry"
                ) from None
            time.sleep(0.5)
            lock = optuna.load_study(study_name=lock_name, storage=storage)
        return json.loads(lock.user_attrs["record"])
    rec = final()
    lock.set_user_attr("record", json.dumps(rec, default=float))
    return json.loads(lock.user_attrs["record"])


#: Seconds within which another worker's fresh start of a study is joined instead of made
#: again (workers launched together, e.g. a job array, all carry ``--fresh``).
FRESH_JOIN = 60.0


def _fresh_tokens(storage, name: str) -> dict[int, str]:
    out = {}
    for s in optuna.get_all_study_summaries(storage, include_best_trial=False):
        head, _, gen = s.study_name.rpartition(":")
        if head == f"{name}:fresh" and gen.isdigit():
            out[int(gen)] = s.study_name
    return out


def _wait_done(storage, token: str, wait: float) -> str:
    """``done`` or ``failed`` once the token's worker finished its fresh start, else ``gone``
    (deleted) or ``timeout``."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < wait:
        try:
            attrs = optuna.load_study(study_name=token, storage=storage).user_attrs
        except KeyError:
            return "gone"
        for key in ("done", "failed"):
            if key in attrs:
                return key
        time.sleep(0.2)
    return "timeout"


def start_fresh(storage, name: str, discard, wait: float = 120.0) -> float | None:
    """Discard study ``name`` (``discard()``) once for all workers started with ``--fresh``.

    Each fresh start of the study is a generation, an Optuna study named
    ``<name>:fresh:<k>`` (a unique name, so of the workers that try to create one, exactly
    one succeeds, as in :func:`shared_final`). The worker that creates generation ``k``
    calls ``discard()`` and marks it done; a worker that finds a generation started less
    than :data:`FRESH_JOIN` seconds ago waits until it is done and joins the fresh study
    without discarding it again. Starting a fresh run, the in-flight check and the
    deletion were otherwise a race: a worker a moment late saw the first one's trials in
    flight and was refused, or discarded the study under them.

    Returns
    -------
    float or None
        None when this worker made the fresh start; the seconds since the fresh start it
        joined otherwise.
    """
    for _attempt in range(3):
        tokens = _fresh_tokens(storage, name)
        k = max(tokens, default=0)
        if k:
            try:
                attrs = optuna.load_study(study_name=tokens[k], storage=storage).user_attrs
            except KeyError:
                attrs = None
            if attrs is not None:
                age = time.time() - float(attrs.get("created", time.time()))
                if age < FRESH_JOIN and "failed" not in attrs:
                    if "done" in attrs or _wait_done(storage, tokens[k], wait) == "done":
                        return max(age, 0.0)
                    continue
        token = f"{name}:fresh:{k + 1}"
        try:
            tok = optuna.create_study(storage=storage, study_name=token)
        except optuna.exceptions.DuplicatedStudyError:
            continue  # another worker made this generation a moment ago: join it
        tok.set_user_attr("created", time.time())
        try:
            discard()
        except BaseException as exc:
            tok.set_user_attr("failed", f"{type(exc).__name__}: {exc}"[:500])
            raise
        tok.set_user_attr("done", time.time())
        for g, older in tokens.items():  # the generations before this one
            if g < k + 1:
                try:
                    optuna.delete_study(study_name=older, storage=storage)
                except KeyError:
                    pass
        return None
    raise TimeoutError(
        f"storage study {name!r}: another worker's fresh start did not finish within "
        f"{wait:.0f} s; delete the studies {name}:fresh:* to retry"
    )
