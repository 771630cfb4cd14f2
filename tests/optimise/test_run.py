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
import yaml

from optimise import parse_study
from optimise.app.run import run_study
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


#: Measured at the CI budget (FAST, the studies' seeds), with the computed misalignment
#: constraints (constraints.misalignment.mode: computed) and the contact-phase loads in the
#: objective (objective.contact.weight 0.5): improvement over the nominal design sroc 0.361
#: (0.420 with the post-latch objective alone: the contact part of the sroc optimum, F_z 0.530
#: and T_y 0.867 of the baseline's, is reduced less than the post-latch part), lab 0.646
#: (0.632 post-latch alone; 0.271 under the old static sum, whose angular constraint bound
#: there). The optimality check only reports samples at least as good as the optimiser: none
#: at either study, so the pins can only be met by the optimiser (Optuna + polish; at both
#: studies the polish from the best trial is accepted: the sroc restart from the third-best
#: trial that was needed before 2026-12-15 came from a polish stalled by a false gradient at
#: a face of the cube, tests/optimise/test_polish.py).
PINS = {"sroc.yaml": 0.34, "lab.yaml": 0.60}
#: The answer must beat the check sample's best by this relative margin when the check
#: reports one (it reports only samples at least as good as the optimiser's answer).
CHECK_MARGIN = 0.05
#: Constraints that bind at the optimum, recomputed below from the physical values.
ACTIVE = {"sroc.yaml": {"f_min", "axial"}, "lab.yaml": set()}


def beats_nominal_via_optimiser(s: dict, pin: float) -> tuple[bool, str]:
    """The claim "the optimiser lowers the peak loads by at least ``pin``", from a summary."""
    best, check = s["optimum"], s["optimality_check"]
    if s["search"]["answer_from"] not in ("optuna", "polish"):
        return False, f"answer taken from {s['search']['answer_from']!r}, not the optimiser"
    if not best["feasible"]:
        return False, "optimum infeasible"
    improvement = 1.0 - best["objective"] / s["baseline"]["objective"]
    if improvement < pin:
        return False, f"improvement {improvement:.3f} < {pin}"
    cb = check["best_objective"]
    if cb is not None and best["objective"] > (1.0 - CHECK_MARGIN) * cb:
        return False, f"objective {best['objective']:.4f} not {CHECK_MARGIN:.0%} below the check"
    return True, ""


def test_optimum_beats_nominal(summary, request):
    s, _ = summary
    name = request.node.callspec.params["summary"]
    ok, why = beats_nominal_via_optimiser(s, PINS[name])
    assert ok, why
    assert s["optimum_beats_baseline"]


def test_the_claim_fails_without_the_optimiser(tmp_path):
    """Mutation check: polish off and only 8 Optuna trials: the claim above must fail."""
    d = study_dict("lab")
    d["search"] |= {"polish": False, "trials": 8}
    f = tmp_path / "lab.yaml"
    f.write_text(yaml.safe_dump(d))
    p = run_cli(
        "run",
        f,
        "--out",
        tmp_path / "out",
        "--check-samples",
        "32768",
        "--quiet",
        "--no-uq",
        "--no-reports",
    )
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    ok, why = beats_nominal_via_optimiser(s, PINS["lab.yaml"])
    assert not ok, "a crippled optimiser passed the optimiser test"


def test_the_expected_constraints_bind(summary, request):
    s, _ = summary
    name = request.node.callspec.params["summary"]
    d = study_dict(name.split(".")[0])
    best = s["optimum"]
    # recomputed from the physical values and the study's limits, not from the code's g
    f1 = best["frequencies_Hz"][0]
    defl = best["peak_deflections"]
    c = d["constraints"]
    limits = {
        "f_min": (f1, float(str(c["frequency"]["min"]).split()[0])),
        "axial": (defl["axial_mm"], float(str(c["axial_stroke"]).split()[0])),
        # computed mode: the contact-phase tolerance must cover the GNC approach budget
        "angular": (
            best["misalignment_tolerance"]["tilt_deg"],
            float(str(c["misalignment"]["approach_angular"]).split()[0]),
        ),
    }
    assert defl["angular_deg"] >= 0
    binding = {k for k, (v, lim) in limits.items() if abs(v - lim) <= 1e-3 * lim}
    slack = {k for k, (v, lim) in limits.items() if abs(v - lim) >= 1e-2 * lim}
    assert binding | slack == set(limits), limits  # each clearly binds or clearly does not
    assert binding == ACTIVE[name], (binding, {k: v for k, v in limits.items()})
    assert set(s["active_constraints"]) == ACTIVE[name]
    for k, (v, lim) in limits.items():  # and none of them is violated
        if k in ("f_min", "angular"):
            assert v >= lim * (1 - 1e-6)
        else:
            assert v <= lim * (1 + 1e-6)


def test_optimality_check(summary):
    s, out = summary
    c = s["optimality_check"]
    assert c["samples"] >= 32768
    # only samples at least as good as the optimiser get their tolerance computed; none may
    # be feasible and better than it
    assert c["best_objective"] is None or s["optimum"]["objective"] <= c["best_objective"] + 1e-12
    assert (out / "trials.csv").read_text().count("\n") == 49
    assert s["study"]["sha256"] and s["seed"] is not None and s["package_version"]


def test_the_stage_table_accounts_for_the_run(summary):
    """summary.json's stages: the search, polish and check with their evaluations and rates,
    the rest of the run as ``other``, the rows summing to the total."""
    s, _ = summary
    st = {r["stage"]: r for r in s["stages"]}
    assert {"search", "polish", "optimality check", "other", "total"} <= set(st)
    assert "Sobol" not in st and "reports" not in st  # --no-uq, --no-reports
    assert st["search"]["evaluations"] == 48 and st["optimality check"]["evaluations"] >= 32768
    for name in ("search", "optimality check"):
        r = st[name]
        assert r["rate_per_s"] == pytest.approx(r["evaluations"] / r["seconds"])
    parts = sum(r["seconds"] for r in s["stages"] if r["stage"] != "total")
    assert parts == pytest.approx(st["total"]["seconds"]) == pytest.approx(s["timings_s"]["total"])
    assert st["other"]["seconds"] >= 0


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
    # 300 s: the first batches compute the capture tolerance of every otherwise-feasible
    # design (no incumbent yet), ~1-2 s each on the shared machine, after numba's first compile
    while time.time() - t0 < 300:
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
    assert p.poll() is None, "the run ended before it could be interrupted"
    p.send_signal(signal.SIGINT)
    # the signal is taken between batches: under a loaded machine a batch can take a
    # minute, so the guard against a hang is generous
    _, err = p.communicate(timeout=300)
    assert p.returncode == 130, err
    assert "rerun the same command to resume" in err and "Traceback" not in err


def test_pareto_mode_returns_a_non_dominated_front(tmp_path):
    d = study_dict("lab")
    d["objective"]["mode"] = "pareto"
    d["search"] |= {"sampler": "nsga2", "trials": 64, "check_samples": 0}
    s = run_study(
        parse_study(d, str(ROOT / "studies" / "lab.yaml")),
        tmp_path,
        progress=None,
        uq=False,
        reports=False,
    )
    assert s.summary == json.loads(s.path.read_text())
    front = s.summary["pareto_front"]
    trials = s.to_pandas()
    assert len(trials) == 64
    assert len(front) >= 1
    # no feasible trial dominates a member of the front (the front is of every trial)
    ok = trials[trials["feasible"].astype(bool)]
    for p in front:
        better = (ok["F_z_over_baseline"] < p["F_z"] - 1e-9) & (
            ok["T_y_over_baseline"] < p["T_y"] - 1e-9
        )
        assert not better.any(), p
    assert min(p["F_z"] for p in front) <= ok["F_z_over_baseline"].min() + 1e-9
    assert min(p["T_y"] for p in front) <= ok["T_y_over_baseline"].min() + 1e-9
    F = [(p["F_z"], p["T_y"]) for p in front]
    for a in F:
        assert not any(b[0] <= a[0] and b[1] <= a[1] and b != a for b in F)
    assert F == sorted(F)  # ordered along F_z; T_y falls as F_z rises
    assert all(F[i][1] >= F[i + 1][1] for i in range(len(F) - 1))
