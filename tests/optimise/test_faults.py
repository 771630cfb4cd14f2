"""Bad files and faults end with a clear exit, never a traceback; a bug says where its
traceback went (exit 1)."""

import json
import os
import signal
import subprocess
import sys
import time

import optuna
import pandas as pd
import pytest
import yaml

from optimise.app import cli
from tests.conftest import ROOT, run_cli, study_dict

LAB = ROOT / "studies" / "lab.yaml"


def _bad(tmp_path, name, text):
    f = tmp_path / name
    f.write_bytes(text if isinstance(text, bytes) else text.encode())
    return f


@pytest.mark.parametrize(
    "content,expect",
    [
        ("name: a\nname: b\n", "duplicate key 'name' (first at line 1)"),
        ("a: " + "[" * 5000 + "]" * 5000 + "\n", "nesting deeper than 32"),
        (
            "a: &a [x,x,x,x,x,x,x,x,x,x]\n"
            + "".join(
                f"a{i}: &a{i} [" + ",".join([f"*a{i - 1 if i > 1 else ''}"] * 10) + "]\n"
                for i in range(1, 8)
            ),
            "after expanding aliases",
        ),
        (bytes(range(256)) * 8, "not UTF-8 text"),
        ("x" * (1 << 21), "at most 1048576 bytes"),
        ("name: [unclosed\n", "not valid YAML"),
    ],
    ids=["duplicate-key", "deep", "alias-bomb", "binary", "huge", "syntax"],
)
def test_hostile_yaml_is_refused_with_the_file_named(tmp_path, content, expect):
    f = _bad(tmp_path, "s.yaml", content)
    p = run_cli("validate", f, timeout=120)
    assert p.returncode == 2, p.stderr
    assert str(f) in p.stderr and expect in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize(
    "args,expect",
    [
        (["validate", "/etc"], "Is a directory"),
        (["validate", "/nonexistent/s.yaml"], "file not found"),
        (["run", str(LAB), "--out", "/etc/passwd", "--quiet"], "/etc/passwd"),
        (["run", str(LAB), "--storage", "notadb://x", "--out", "OUT", "--quiet"], "--storage"),
    ],
    ids=["folder", "missing", "out-is-a-file", "bad-storage"],
)
def test_faults_exit_2_with_a_one_line_message(tmp_path, args, expect):
    args = [str(tmp_path / "o") if a == "OUT" else a for a in args]
    p = run_cli(*args, timeout=300)
    assert p.returncode == 2, p.stderr
    assert expect in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_a_bug_exits_1_and_says_where_the_traceback_is(tmp_path, monkeypatch, capsys):
    def broken(*args):
        raise RuntimeError("deliberate")

    monkeypatch.setattr(cli, "_dispatch", broken)
    rc = cli.main(["run", str(LAB), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 1 and "traceback saved to" in err
    logs = list(tmp_path.glob("cjw-crash-*.txt"))
    assert len(logs) == 1 and "RuntimeError: deliberate" in logs[0].read_text()


# ---------------------------------------------------------------- issue 12: run faults

FAST = ["--check-samples", "0", "--no-uq", "--no-reports"]


def _fast_study(tmp_path, name="lab", trials=32, **search):
    """A study that runs in seconds: static misalignment constraints (no contact phase)."""
    d = study_dict(name)
    d["constraints"]["misalignment"]["mode"] = "static"
    d["search"].update({"trials": trials, "batch": 8, **search})
    d.pop("uncertainty", None)
    f = tmp_path / f"{name}-fast.yaml"
    f.write_text(yaml.safe_dump(d))
    return f


def _start(study, out, log, *extra):
    return subprocess.Popen(
        [sys.executable, "-m", "optimise", "run", str(study), "--out", str(out), *FAST, *extra],
        stdout=log.open("w"),
        stderr=subprocess.STDOUT,
        cwd=ROOT,
    )


def _wait_for(pred, timeout=300.0):
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout:
            raise TimeoutError
        time.sleep(0.1)


def test_a_second_run_on_a_busy_folder_exits_2_naming_the_pid(tmp_path):
    # a budget the first run cannot finish while the second starts (400 trials took 32 s
    # under load, less than the second process's start): it is interrupted at the end
    study = _fast_study(tmp_path, trials=20000)
    out = tmp_path / "o"
    first = _start(study, out, tmp_path / "first.log")
    try:
        lock = out / ".cjw.lock"
        _wait_for(lambda: lock.exists() and lock.read_text().strip() == str(first.pid))
        p = run_cli("run", study, "--out", out, *FAST, "--quiet", timeout=300)
        assert p.returncode == 2, p.stderr
        assert f"another run (PID {first.pid}) is using this output folder" in p.stderr
        assert "Traceback" not in p.stderr
    finally:
        first.send_signal(signal.SIGINT)
        rc = first.wait(timeout=300)
    assert rc == 130, (tmp_path / "first.log").read_text()
    assert "UpdateFinishedTrialError" not in (tmp_path / "first.log").read_text()


def test_a_folder_of_another_study_is_refused_unless_fresh(tmp_path):
    out = tmp_path / "o"
    lab = _fast_study(tmp_path, "lab", trials=8)
    sroc = _fast_study(tmp_path, "sroc", trials=8)
    assert run_cli("run", lab, "--out", out, *FAST, "--quiet").returncode == 0
    p = run_cli("run", sroc, "--out", out, *FAST, "--quiet")
    assert p.returncode == 2, p.stderr
    assert "holds results of study 'lab'" in p.stderr and "'sroc'" in p.stderr
    assert json.loads((out / "summary.json").read_text())["study"]["name"] == "lab"
    p = run_cli("run", sroc, "--out", out, *FAST, "--quiet", "--fresh")
    assert p.returncode == 0, p.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["study"]["name"] == "sroc" and s["search"]["trials"] == 8
    assert json.loads((out / ".cjw-study.json").read_text())["name"] == "sroc"


def test_a_folder_name_with_url_characters_keeps_its_own_storage(tmp_path):
    """'?', '#' and '%' in --out do not cut the SQLite URL: the storage is inside the folder
    and holds only this run's trials (not those of the folder the cut URL names)."""
    lab = _fast_study(tmp_path, "lab", trials=8)
    other = tmp_path / "a"
    assert run_cli("run", lab, "--out", other, *FAST, "--quiet", "--trials", "16").returncode == 0
    out = tmp_path / "a?b#c%41d"
    p = run_cli("run", lab, "--out", out, *FAST, "--quiet")
    assert p.returncode == 0, p.stderr
    assert (out / "optuna.db").is_file()
    assert json.loads((out / "summary.json").read_text())["search"]["trials"] == 8
    assert sorted(x.name for x in tmp_path.iterdir() if x.name.startswith("a")) == sorted(
        ["a", "a?b#c%41d"]
    )


@pytest.mark.parametrize("where", ["sys", "chmod"])
def test_out_unwritable_exits_2(tmp_path, where):
    if where == "sys":
        out = "/sys/cjw-test"
    else:
        if os.geteuid() == 0:
            pytest.skip("root writes into a read-only folder")
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        out = ro / "o"
    p = run_cli("run", _fast_study(tmp_path, trials=8), "--out", out, *FAST, "--quiet")
    assert p.returncode == 2, p.stderr
    assert str(out) in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def _trials(out):
    return pd.read_csv(out / "trials.csv")


@pytest.mark.parametrize("how", ["SIGKILL", "SIGINT"])
def test_resumed_run_writes_the_uninterrupted_history(tmp_path, how):
    """Interrupted mid-batch and resumed: every trial completed before the interruption is
    kept as it was, the budget is finished with no trial lost or repeated, and trials.csv is
    the uninterrupted run's: every row and column after a Ctrl-C (the batch in flight is
    evaluated in place); after a SIGKILL every column but the trial number (a run killed
    while asking leaves trials without their parameters: failed, asked again under new
    numbers)."""
    study = _fast_study(tmp_path, trials=40, seed=11)
    ref = tmp_path / "ref"
    assert run_cli("run", study, "--out", ref, *FAST, "--quiet").returncode == 0
    out = tmp_path / "o"
    log = tmp_path / "run.log"
    p = _start(study, out, log)
    _wait_for(lambda: "trials 8/" in log.read_text() or p.poll() is not None)
    time.sleep(0.05)  # inside the next batch's ask / evaluate / tell
    p.send_signal(signal.SIGKILL if how == "SIGKILL" else signal.SIGINT)
    rc = p.wait(timeout=120)
    if rc != 0:
        assert rc == (-9 if how == "SIGKILL" else 130), log.read_text()
    db = out / "optuna.db"
    st = optuna.load_study(
        study_name=optuna.get_all_study_names(f"sqlite:///{db}")[0], storage=f"sqlite:///{db}"
    )
    kept = {t.number: t.values for t in st.trials if t.state.name == "COMPLETE"}
    assert len(kept) >= 8
    if how == "SIGINT":  # no trial left without all its parameters
        running = [t for t in st.trials if t.state.name == "RUNNING"]
        assert all(len(t.params) == len(running[0].params) for t in running)
    assert run_cli("run", study, "--out", out, *FAST, "--quiet").returncode == 0
    a, b = _trials(ref), _trials(out)
    assert len(a) == len(b) == 40
    if how == "SIGKILL":
        a, b = a.drop(columns="number"), b.drop(columns="number")
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    st = optuna.load_study(study_name=st.study_name, storage=f"sqlite:///{db}")
    after = {t.number: t.values for t in st.trials if t.state.name == "COMPLETE"}
    assert all(after[n] == v for n, v in kept.items())
    sb = json.loads((out / "summary.json").read_text())["optimum"]
    assert sb["feasible"]


@pytest.fixture(scope="module")
def computed_lab(tmp_path_factory):
    """lab.yaml with its computed misalignment tolerance (the search's screen skips some
    tolerances): 32 trials, no polish, and its uninterrupted history."""
    from optimise import parse_study
    from optimise.problem import Problem
    from optimise.search import optimise

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    d = study_dict("lab")
    d["search"].update({"trials": 32, "batch": 8, "seed": 11, "polish": False})
    d.pop("uncertainty", None)
    st = parse_study(d, "lab.yaml")

    def run(url, trials=None, problem=None):
        problem = Problem(st) if problem is None else problem
        return optimise(problem, url, trials=trials, check_samples=0, progress=None)

    ref = run(f"sqlite:///{tmp_path_factory.mktemp('ref') / 'q.db'}").to_pandas()
    return st, run, ref


@pytest.mark.parametrize("stop", ["between-batches", "in-flight"])
def test_resumed_search_keeps_the_problems_running_state(tmp_path, computed_lab, stop):
    """A search stopped between batches or with a batch in flight and resumed in a fresh
    process (a new Problem) has the uninterrupted run's history, row for row: the screen's
    incumbent comes from the told trials in the storage and the evaluation keeps no running
    state (before, a resumed Problem started with no incumbent and its first batch computed
    tolerances the uninterrupted run skipped, NaN there)."""
    from optimise.problem import Problem

    st, run, ref = computed_lab
    url = f"sqlite:///{tmp_path / 'q.db'}"
    if stop == "between-batches":
        run(url, trials=24)
    else:
        problem = Problem(st)
        evaluate, calls = problem.evaluate, []

        def stopped(x, *args, **kwargs):  # Ctrl-C while the 4th batch is evaluated
            calls.append(len(x))
            if len(calls) == 4:
                raise KeyboardInterrupt
            return evaluate(x, *args, **kwargs)

        problem.evaluate = stopped
        with pytest.raises(KeyboardInterrupt):
            run(url, problem=problem)
    got = run(url).to_pandas()
    assert got["tolerance_scale"].isna().any()  # the incumbent skipped some designs
    pd.testing.assert_frame_equal(ref, got, check_exact=True)


# ---------------------------------------------------------------- python -m reports


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rep")
    out = tmp / "o"
    study = _fast_study(tmp, trials=8)
    p = run_cli("run", study, "--out", out, "--check-samples", "0", "--no-uq", "--quiet")
    assert p.returncode == 0, p.stderr
    return out


def _partial(text):
    d = json.loads(text)
    del d["optimum"]["constraints"]
    return json.dumps(d)


@pytest.mark.parametrize(
    "damage,expect",
    [
        (lambda t: t[: len(t) // 2], "not valid JSON"),
        (lambda t: "", "not valid JSON"),
        (lambda t: bytes(range(256)) * 4, "not UTF-8"),
        (_partial, "optimum.constraints is missing"),
        (lambda t: "[1, 2]", "not a run summary"),
        (lambda t: json.dumps({**json.loads(t), "seed": "seven"}), "seed is a str"),
    ],
    ids=["truncated", "empty", "binary", "partial", "a-list", "wrong-type"],
)
def test_reports_refuse_a_corrupt_summary(finished_run, tmp_path, damage, expect):
    import shutil

    out = tmp_path / "o"
    shutil.copytree(finished_run, out)
    f = out / "summary.json"
    bad = damage(f.read_text())
    f.write_bytes(bad if isinstance(bad, bytes) else bad.encode())
    p = run_cli(out, module="reports", timeout=120)
    assert p.returncode == 2, p.stderr
    assert str(f) in p.stderr and expect in p.stderr, p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_reports_render_an_intact_run(finished_run):
    p = run_cli(finished_run, module="reports", timeout=120)
    assert p.returncode == 0, p.stderr
    assert (finished_run / "index.html").exists()
