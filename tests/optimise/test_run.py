"""``python -m optimise run`` end to end, through a subprocess.

Budgets are reduced on the command line (--trials, --check-samples) to keep
CI short; the study files' own budgets are what the README's main command
runs.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest

from optimise import parse_study
from optimise.app import run_study
from tests.conftest import ROOT, run_cli, study_dict

FAST = ["--trials", "48", "--check-samples", "32768", "--quiet", "--no-uq", "--no-reports"]


def run(study, out, *extra):
    p = run_cli("run", ROOT / "studies" / study, "--out", out, *extra)
    assert p.returncode == 0, p.stderr
    return json.loads((Path(out) / "summary.json").read_text())


@pytest.fixture(scope="module", params=["sroc.yaml", "lab.yaml"])
def summary(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param.split(".")[0])
    return run(request.param, out, *FAST), out


def test_optimum_beats_nominal(summary):
    s, _ = summary
    base, best = s["baseline"], s["optimum"]
    assert best["feasible"]
    if base["feasible"]:
        assert best["objective"] <= 0.9 * base["objective"], (best["objective"], base["objective"])
    assert s["optimum_beats_baseline"]


def test_some_constraint_is_active(summary):
    s, _ = summary
    # a study where nothing binds at the optimum is mis-posed
    assert s["active_constraints"], "no constraint binds at the optimum: the study is mis-posed"
    for name in s["active_constraints"]:
        assert abs(s["optimum"]["constraints"][name]["g"]) < 1e-3


def test_optimality_check(summary):
    s, out = summary
    c = s["optimality_check"]
    assert c["samples"] >= 32768 and c["feasible"] > 0
    assert s["optimum"]["objective"] <= c["best_objective"] + 1e-12
    assert (out / "trials.csv").read_text().count("\n") == 49
    assert s["study"]["sha256"] and s["seed"] is not None and s["package_version"]


def test_summary_units_and_fields(summary):
    s, out = summary
    assert "uq" not in s and not (out / "index.html").exists()  # --no-uq, --no-reports
    best = s["optimum"]
    for p in ("d_e", "d_i", "b", "t"):
        assert best["design"][p] == pytest.approx(best["design_si"][p] * 1e3, rel=1e-9)
    assert best["design"]["eps_r"] == pytest.approx(best["design_si"]["eps_r"] * 100, rel=1e-9)
    for key in (
        "frequencies_Hz",
        "peak_loads",
        "normalised_loads",
        "t50_s",
        "t10_s",
        "constraints",
        "peak_deflections",
    ):
        assert key in best


def test_same_seed_same_optimum(tmp_path):
    a = run(
        "sroc.yaml",
        tmp_path / "a",
        "--trials",
        "32",
        "--check-samples",
        "4096",
        "--quiet",
        "--no-uq",
    )
    b = run(
        "sroc.yaml",
        tmp_path / "b",
        "--trials",
        "32",
        "--check-samples",
        "4096",
        "--quiet",
        "--no-uq",
    )
    assert a["optimum"]["design_si"] == b["optimum"]["design_si"]
    assert a["optimum"]["objective"] == b["optimum"]["objective"]


def _complete(db):
    try:
        st = optuna.load_study(study_name="sroc", storage=f"sqlite:///{db}")
    except (KeyError, Exception):
        return []
    return [t for t in st.get_trials(deepcopy=False) if t.state.name == "COMPLETE"]


def test_resume_after_kill(tmp_path):
    out = tmp_path / "r"
    cmd = [
        sys.executable,
        "-m",
        "optimise",
        "run",
        str(ROOT / "studies" / "sroc.yaml"),
        "--out",
        str(out),
        "--trials",
        "160",
        "--check-samples",
        "0",
        "--quiet",
    ]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    db = out / "optuna.db"
    t0 = time.time()
    while time.time() - t0 < 120:
        if db.exists() and len(_complete(db)) >= 24:
            break
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {t.number: t.params for t in _complete(db)}
    assert 24 <= len(before) < 160, "the run must be killed mid-study"
    assert not (out / "summary.json").exists()
    s = run("sroc.yaml", out, "--trials", "160", "--check-samples", "0", "--quiet", "--no-uq")
    after = {t.number: t.params for t in _complete(db)}
    assert len(after) == 160 == s["search"]["trials"]
    assert all(after[n] == p for n, p in before.items())  # no finished trial lost or redone


def test_interrupt_in_process_exit_130(tmp_path):
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "optimise",
            "run",
            str(ROOT / "studies" / "lab.yaml"),
            "--out",
            str(tmp_path),
            "--trials",
            "400",
            "--check-samples",
            "0",
            "--quiet",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    db = tmp_path / "optuna.db"
    t0 = time.time()
    while time.time() - t0 < 120 and not (db.exists() and db.stat().st_size > 0):
        time.sleep(0.2)
    time.sleep(3)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "rerun the same command to resume" in err and "Traceback" not in err


def test_pareto_mode_returns_a_non_dominated_front(tmp_path):
    d = study_dict("lab")
    d["objective"]["mode"] = "pareto"
    d["search"] |= {"sampler": "nsga2", "trials": 48, "check_samples": 0}
    s = run_study(
        parse_study(d, str(ROOT / "studies" / "lab.yaml")),
        tmp_path,
        progress=None,
        uq=False,
        reports=False,
    )
    assert s.summary == json.loads(s.path.read_text())
    front = s.summary["pareto_front"]
    assert len(s.to_pandas()) == 48
    assert len(front) >= 2
    F = [(p["F_z"], p["T_y"]) for p in front]
    for a in F:
        assert not any(b[0] <= a[0] and b[1] <= a[1] and b != a for b in F)
    assert F == sorted(F)  # ordered along F_z; T_y falls as F_z rises
    assert all(F[i][1] >= F[i + 1][1] for i in range(len(F) - 1))
