"""The calibrate command's contract on the virtual bench (the user's demo).

The fit's quality is graded on the independent generator's data in
``test_independent.py``; here: the forward model, the CLI (JSON, report,
hand-back to a study, time budget) and bad campaign data ending in exit 2.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import model
from uq.calibrate.forward import integrate

ROOT = Path(__file__).resolve().parents[3]


def test_forward_model_matches_exact_solution():
    mp = model.MassProperties.bench_mockup()
    M = mp.mass_matrix()[np.ix_([0, 2, 4], [0, 2, 4])]
    k6 = model.stiffness(model.JointDesign.prototype()).as_array()[0]
    k = k6[[0, 2, 4]]
    c = 0.15 * np.sqrt(k * np.diagonal(M))
    t = np.arange(2000) / 1000.0
    v0 = np.array([0.005, 0.012, 0.4])
    loads, _ = integrate(M, k, c, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), v0, t, 2)
    h = model.time_response(
        model.Stiffness.from_array(k6),
        mp,
        model.Conditions(velocity=[0.005, 0, 0.012, 0, 0.4, 0]),
        t,
        fidelity="rigid-body",
        damping_coefficients=[c[0], c[0], c[1], c[2], c[2], 1.0],
    )
    for j, name in ((1, "F_z"), (2, "T_y")):
        ref = h.signal(name)
        assert np.abs(loads[:, j] - ref).max() <= 1e-6 * np.abs(ref).max()


# ------------------------------------------------------------- the command line


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "optimise", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )


@pytest.fixture(scope="module")
def bench_campaign(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bench") / "campaign"
    p = run_cli("bench", str(folder), "--effects", "bias_load", "--seed", "3", "--runs", "4")
    assert p.returncode == 0, p.stderr
    return folder


def test_cli_calibrate_and_hand_back_to_optimiser(bench_campaign, tmp_path):
    out = tmp_path / "cal"
    p = run_cli("calibrate", str(bench_campaign), "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "effects found: bias_F_z" in p.stdout
    # each kept effect with value, unit and interval; the parameter updates with theirs,
    # as tables (cells split on runs of two or more spaces)
    rows, first = {}, {}
    for line in p.stdout.splitlines():
        cells = re.split(r"\s{2,}", line.strip())
        rows.setdefault(tuple(cells[:2]), cells)
        first.setdefault(cells[0], cells)
    assert ("effect", "parameter") in rows and ("parameter", "scale") in rows
    cal_json = json.loads((out / "calibration.json").read_text())
    fz = next(q for e in cal_json["effects"] for q in e["parameters"] if q["name"] == "F_z")
    cells = rows[("bias_F_z", "F_z")]
    assert cells[3] == "N" and float(cells[2]) == pytest.approx(fz["value"], rel=5e-4)
    assert [float(c) for c in cells[4:6]] == pytest.approx(fz["interval"], rel=5e-4)
    for s in ("k_z", "k_theta"):
        cells = first[s]
        ps = cal_json["parameters"][s]
        assert float(cells[1]) == pytest.approx(ps["scale"], rel=5e-4)
        if ps["identified"]:
            assert [float(c) for c in cells[2:4]] == pytest.approx(ps["interval"], rel=5e-4)
    assert "error before:" in p.stdout and "after:" in p.stdout
    cal = json.loads((out / "calibration.json").read_text())
    for key in (
        "effects",
        "parameters",
        "error_before",
        "error_after",
        "unexplained",
        "noise_floor",
        "noise_model",
        "lognormal_inputs",
        "spectra",
    ):
        assert key in cal
    ln = cal["lognormal_inputs"]["k_z"]
    lo, hi = cal["parameters"]["k_z"]["interval"]
    assert ln["median"] * np.exp(-1.959964 * ln["sigma"]) == pytest.approx(lo, rel=1e-6)
    assert ln["median"] * np.exp(1.959964 * ln["sigma"]) == pytest.approx(hi, rel=1e-6)
    assert (out / "calibration.html").exists()
    # a study naming the calibration optimises with the calibrated model
    d = yaml.safe_load((ROOT / "studies" / "lab.yaml").read_text())
    d["model"]["calibration"] = str(out / "calibration.json")
    study = tmp_path / "lab_cal.yaml"
    study.write_text(yaml.safe_dump(d))
    p = run_cli(
        "run",
        str(study),
        "--out",
        str(tmp_path / "run"),
        "--trials",
        "16",
        "--check-samples",
        "1024",
        "--quiet",
        "--no-uq",
        "--no-reports",
    )
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    used = s["model"]["calibration"]
    assert used["calibration"].endswith("calibration.json")
    assert "bias_F_z" in used["applied"]
    assert used["k_factor"][2] == pytest.approx(cal["parameters"]["k_z"]["scale"])


def test_cli_time_budget_ends_selection_early(bench_campaign, tmp_path):
    p = run_cli(
        "calibrate", str(bench_campaign), "--out", str(tmp_path / "o"), "--time-budget", "0.01"
    )
    assert p.returncode == 0, p.stderr
    assert "time budget of 0.01 s reached" in p.stdout
    cal = json.loads((tmp_path / "o" / "calibration.json").read_text())
    assert cal["time_budget"]["stopped_early"] is True


def _campaign_copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


@pytest.mark.parametrize(
    "edit,expect",
    [
        ("drop_column", "missing column(s) ['F_ch1_N']"),
        ("time_backwards", "column t_s"),
        ("nan_load", "column F_ch0_N"),
        ("latch_outside", "latch_time"),
        ("missing_file", "does not exist"),
        ("unknown_key", "did you mean 'loss_factor'"),
    ],
)
def test_bad_campaign_data_exit_2(bench_campaign, tmp_path, edit, expect):
    c = _campaign_copy(bench_campaign, tmp_path / "c")
    meta = yaml.safe_load((c / "campaign.yaml").read_text())
    f = c / "run01.csv"
    lines = f.read_text().splitlines()
    if edit == "drop_column":
        lines = [",".join(x.split(",")[:2] + x.split(",")[3:]) for x in lines]
    elif edit == "time_backwards":
        parts = lines[50].split(",")
        parts[0] = "0.001"
        lines[50] = ",".join(parts)
    elif edit == "nan_load":
        parts = lines[80].split(",")
        parts[1] = "nan"
        lines[80] = ",".join(parts)
    elif edit == "latch_outside":
        meta["runs"][0]["latch_time"] = 99.0
    elif edit == "missing_file":
        meta["runs"][1]["file"] = "nope.csv"
    elif edit == "unknown_key":
        meta["loss_factr"] = meta.pop("loss_factor")
    f.write_text("\n".join(lines) + "\n")
    (c / "campaign.yaml").write_text(yaml.safe_dump(meta))
    p = run_cli("calibrate", str(c), "--out", str(tmp_path / "o"))
    assert p.returncode == 2, p.stdout + p.stderr
    assert "Traceback" not in p.stderr
    assert expect in p.stderr, p.stderr
    if edit in ("time_backwards", "nan_load"):
        assert "run01.csv" in p.stderr and "row" in p.stderr
