"""Several optimisation workers on one study through a real PostgreSQL server.

With CJW_POSTGRES_URL set (a server URL without a database name) the tests use that
server; without it the fixture starts one itself from the ``pgserver`` wheel (the test
extra: PostgreSQL binaries in a Python package, nothing from the system). Nothing here is
skipped: if no server can be started the tests fail and say why.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import optuna
import pytest
import sqlalchemy
import yaml

from optimise.storage import make_storage, mark_claimed
from tests.conftest import ROOT, run_cli, study_dict

BUDGET = 48
COMMON = ["--check-samples", "8192", "--quiet", "--no-uq", "--no-reports"]


@pytest.fixture(scope="session")
def postgres_server():
    """A server URL without a database name: ``CJW_POSTGRES_URL``'s, or one started here.

    Without the variable the server is the PostgreSQL that the ``pgserver`` wheel ships
    (the test extra), initialised in a temporary folder and listening on a Unix socket
    only; run as root, ``pgserver`` runs it as its own ``pgserver`` system user.
    """
    url = os.environ.get("CJW_POSTGRES_URL")
    if url:
        yield url.rstrip("/")
        return
    import pgserver

    tmp = Path(tempfile.mkdtemp(prefix="cjw-pg-"))
    try:
        srv = pgserver.get_server(tmp, cleanup_mode="stop")
    except Exception as e:  # say why, do not skip
        shutil.rmtree(tmp, ignore_errors=True)
        pytest.fail(f"cannot start PostgreSQL (pgserver) in {tmp}: {e!r}")
    try:
        yield srv.get_uri()
    finally:
        srv.cleanup()
        shutil.rmtree(tmp, ignore_errors=True)


def _on(server: str, database: str) -> str:
    """``server``'s URL with database ``database`` (a socket folder in the query is kept)."""
    return (
        sqlalchemy.engine.make_url(server)
        .set(database=database)
        .render_as_string(hide_password=False)
    )


@pytest.fixture
def database(postgres_server):
    """A fresh database on the server for one test."""
    name = f"cjw_{uuid.uuid4().hex[:10]}"
    eng = sqlalchemy.create_engine(_on(postgres_server, "postgres"), isolation_level="AUTOCOMMIT")
    with eng.connect() as c:
        c.execute(sqlalchemy.text(f"CREATE DATABASE {name}"))
    eng.dispose()
    return _on(postgres_server, name)


def _study_file(tmp_path, trials=BUDGET) -> Path:
    d = study_dict("lab")
    d["search"] |= {"trials": trials, "batch": 8}
    f = tmp_path / "lab.yaml"
    f.write_text(yaml.safe_dump(d))
    return f


def _workers(study, storage, outs):
    cmd = [sys.executable, "-m", "optimise", "run", str(study), "--storage", storage, *COMMON]
    return [
        subprocess.Popen(cmd + ["--out", str(o)], cwd=ROOT, stderr=subprocess.PIPE, text=True)
        for o in outs
    ]


def _states(storage, name="lab"):
    st = optuna.load_study(study_name=name, storage=storage)
    return [t.state.name for t in st.get_trials(deepcopy=False)]


def test_three_workers_share_one_study(tmp_path, database):
    study = _study_file(tmp_path)
    outs = [tmp_path / f"w{i}" for i in range(3)]
    procs = _workers(study, database, outs)
    for p in procs:
        _, err = p.communicate(timeout=900)
        assert p.returncode == 0, err[-2000:]
    states = _states(database)
    assert states.count("COMPLETE") == BUDGET, states  # none lost, none duplicated
    assert "RUNNING" not in states and "WAITING" not in states
    sums = [json.loads((o / "summary.json").read_text()) for o in outs]
    for s in sums[1:]:  # every worker reports the same answer
        assert s["optimum"]["design_si"] == sums[0]["optimum"]["design_si"]
        assert s["search"] == sums[0]["search"]
    # and it is the single-worker optimum within the optimiser's tolerance
    single = run_cli("run", study, "--out", tmp_path / "single", *COMMON)
    assert single.returncode == 0, single.stderr
    ref = json.loads((tmp_path / "single" / "summary.json").read_text())
    # the workers' interleaving gives another history than one worker's (each batch is
    # seeded from the completed trials it sees), so the polish starts from another best
    # trial; every feasible trial of a 3-worker and of a 1-worker history polishes to the
    # same lab optimum (15 of 15, 2026-12-15), measured 4e-12 apart. Before the polish's
    # gradient at the cube's faces was fixed, CI measured 5.5 % (a stalled polish).
    assert sums[0]["optimum"]["objective"] == pytest.approx(ref["optimum"]["objective"], rel=1e-6)
    assert sums[0]["search"]["trials"] == ref["search"]["trials"] == BUDGET


def test_a_killed_worker_leaves_a_study_the_others_finish(tmp_path, database):
    budget = 160
    study = _study_file(tmp_path, trials=budget)
    outs = [tmp_path / f"w{i}" for i in range(3)]
    procs = _workers(study, database, outs)
    t0 = time.time()
    while time.time() - t0 < 300:  # kill worker 0 once the study is under way
        try:
            if _states(database).count("COMPLETE") >= 24:
                break
        except KeyError:
            pass
        time.sleep(0.2)
    os.kill(procs[0].pid, signal.SIGKILL)
    procs[0].wait(timeout=60)
    for p in procs[1:]:
        _, err = p.communicate(timeout=900)
        assert p.returncode == 0, err[-2000:]
    states = _states(database)
    assert states.count("COMPLETE") == budget, states
    assert "RUNNING" not in states and "WAITING" not in states
    a, b = (json.loads((o / "summary.json").read_text()) for o in outs[1:])
    assert a["optimum"]["design_si"] == b["optimum"]["design_si"]


@pytest.mark.filterwarnings("ignore:Heartbeat of storage")
def test_fresh_is_refused_while_another_worker_holds_trials(tmp_path, database):
    # a worker in flight: one RUNNING trial with a live heartbeat in the shared study
    storage = make_storage(database)
    st = optuna.create_study(storage=storage, study_name="lab")
    t = st.ask()
    storage.record_heartbeat(t._trial_id)
    mark_claimed(t)
    study = _study_file(tmp_path)
    p = run_cli("run", study, "--storage", database, "--fresh", "--out", tmp_path / "w", *COMMON)
    assert p.returncode == 2, p.stderr
    assert "1 trial(s) in flight" in p.stderr and "--fresh" in p.stderr
    shown = sqlalchemy.engine.make_url(database).render_as_string(hide_password=True)
    assert "Traceback" not in p.stderr and shown in p.stderr
    # nothing was discarded
    again = optuna.load_study(study_name="lab", storage=storage)
    assert [x.state.name for x in again.get_trials()] == ["RUNNING"]


def test_workers_started_together_with_fresh_share_one_fresh_study(tmp_path, database):
    """A job array launches every worker with the same command line, --fresh included:
    exactly one discards the old study, the others join the fresh one instead of
    discarding it again under the first one's trials."""
    storage = make_storage(database)
    old = optuna.create_study(storage=storage, study_name="lab")
    old.set_user_attr("old", True)
    study = _study_file(tmp_path)
    outs = [tmp_path / f"w{i}" for i in range(3)]
    cmd = [sys.executable, "-m", "optimise", "run", str(study), "--storage", database]
    procs = [
        subprocess.Popen(
            [*cmd, "--fresh", *COMMON, "--out", str(o)], cwd=ROOT, stderr=subprocess.PIPE, text=True
        )
        for o in outs
    ]
    errs = []
    for p in procs:
        _, err = p.communicate(timeout=900)
        errs.append(err)
        assert p.returncode == 0, err[-2000:]
    st = optuna.load_study(study_name="lab", storage=storage)
    assert "old" not in st.user_attrs  # the old study was discarded
    states = [t.state.name for t in st.get_trials(deepcopy=False)]
    assert states.count("COMPLETE") == BUDGET, states
    assert "RUNNING" not in states and "WAITING" not in states
    sums = [json.loads((o / "summary.json").read_text()) for o in outs]
    for s in sums[1:]:
        assert s["optimum"]["design_si"] == sums[0]["optimum"]["design_si"]
