"""Close the loop: campaigns from the virtual bench with undeclared effects.

The user's requirement: data with an undeclared effect in it. For each
library effect alone, two combinations, no effect, and an effect outside the
library, over several noise levels and effect sizes.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import model
from optimise.bench import generate
from optimise.campaign import load_campaign
from uq.calibrate import calibrate
from uq.calibrate.forward import integrate

ROOT = Path(__file__).resolve().parents[3]
SMALL = {"n_runs": 4, "duration": 2.0}
SPREAD = [1.6, 2.3, 3.4, 1.9]  # masses: the runs ring at several frequencies


def _calibrate(tmp, effects, seed=1, **kw):
    folder = tmp / "campaign"
    truth = generate(folder, effects, seed=seed, **(SMALL | kw))
    res = calibrate(load_campaign(folder), progress=None)
    res.pop("_series")
    return res, truth


def _found(res):
    return {e["name"] for e in res["effects"]}


def _param(res, effect, name):
    e = next(e for e in res["effects"] if e["name"] == effect)
    return next(p for p in e["parameters"] if p["name"] == name)


def _assert_improved(res, factor=0.5):
    before = res["error_before"]["F_z"] + res["error_before"]["T_y"]
    after = res["error_after"]["F_z"] + res["error_after"]["T_y"]
    assert after < factor * before, (before, after)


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


@pytest.mark.parametrize(
    "effect,kw,param,truth",
    [
        ("bias_load", {}, "F_z", 0.076),
        ("channel_gain_mismatch", {}, "g", 0.05),
        ("cm_offset_coupling", {}, "kappa", 1.0),
        ("cubic_stiffness", {}, "beta_theta", 0.25),
        ("coulomb_friction", {}, "F_c", 0.03),
        ("frequency_dependent_loss", {"masses": SPREAD}, "eta_10", 0.24),
    ],
)
def test_each_library_effect_alone(tmp_path, effect, kw, param, truth):
    res, _ = _calibrate(tmp_path, [effect], **kw)
    assert _found(res) == {effect}, res["effects"]
    p = _param(res, effect, param)
    assert p["excludes_null"]
    assert p["value"] == pytest.approx(truth, rel=0.1)
    assert (
        p["interval"][0] <= truth * 1.02
        and p["interval"][1] >= truth * 0.98
        or abs(p["value"] - truth) < 0.05 * truth
    )
    _assert_improved(res)
    assert not res["unexplained"]
    # the estimator error is re-identified as a parameter update, not as an effect
    assert res["parameters"]["k_z"]["scale"] == pytest.approx(1.04, abs=0.01)
    assert res["parameters"]["k_theta"]["scale"] == pytest.approx(0.96, abs=0.01)


@pytest.mark.parametrize(
    "effects,kw",
    [
        (["bias_load", "cubic_stiffness"], {}),
        (["channel_gain_mismatch", "cm_offset_coupling"], {"seed": 4}),
        (["frequency_dependent_loss", "bias_load"], {"masses": SPREAD}),
    ],
)
def test_combinations(tmp_path, effects, kw):
    res, _ = _calibrate(tmp_path, effects, **kw)
    assert _found(res) == set(effects), res["effects"]
    _assert_improved(res)
    assert not res["unexplained"]


@pytest.mark.parametrize("noise", [0.002, 0.010])
def test_no_undeclared_effect_claims_nothing(tmp_path, noise):
    res, _ = _calibrate(tmp_path, [], noise=noise, seed=7)
    assert res["effects"] == []
    assert not res["unexplained"]
    assert res["fits_to_noise_after_update"] and "no effect is added" in res["note"]
    assert res["error_after"]["F_z"] < res["error_before"]["F_z"]


def test_effect_outside_library_is_unexplained(tmp_path):
    res, truth = _calibrate(tmp_path, ["support_resonance"], seed=2)
    assert res["effects"] == [], res["effects"]
    assert res["unexplained"] is True
    assert res["signature"]["spectral_peak_Hz"] == pytest.approx(23.0, abs=1.0)
    assert res["nuisance_lines"][0]["frequency_Hz"] == pytest.approx(23.0, abs=0.3)


@pytest.mark.parametrize(
    "effect,size,noise,param,truth",
    [
        ("bias_load", {"F_z": 0.03}, 0.008, "F_z", 0.03),
        ("cubic_stiffness", {"beta_z": 0.12, "beta_theta": 0.12}, 0.008, "beta_theta", 0.12),
        ("channel_gain_mismatch", {"g": 0.02}, 0.002, "g", 0.02),
        ("coulomb_friction", {"F_c": 0.015, "T_c": 0.0006}, 0.006, "F_c", 0.015),
    ],
)
def test_other_noise_levels_and_sizes(tmp_path, effect, size, noise, param, truth):
    res, _ = _calibrate(tmp_path, {effect: size}, noise=noise, seed=11)
    assert _found(res) == {effect}, res["effects"]
    assert _param(res, effect, param)["value"] == pytest.approx(truth, rel=0.15)


def test_frequency_loss_at_one_frequency_is_reported_confounded(tmp_path):
    res, _ = _calibrate(tmp_path, ["frequency_dependent_loss"], seed=3)
    assert "frequency_dependent_loss" not in _found(res)
    conf = [c for c in res["confounded"] if "frequency_dependent_loss" in c["effects"]]
    assert conf and "cannot be told apart" in conf[0]["reason"]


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
    assert "effects found: bias_load" in p.stdout
    assert "error before:" in p.stdout and "after:" in p.stdout
    cal = json.loads((out / "calibration.json").read_text())
    for key in (
        "effects",
        "parameters",
        "error_before",
        "error_after",
        "unexplained",
        "noise_floor",
    ):
        assert key in cal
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
    assert "bias_load" in used["applied"]
    assert used["k_factor"][2] == pytest.approx(cal["parameters"]["k_z"]["scale"])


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


def test_l1_screening_points_at_the_undeclared_effects(tmp_path):
    res, _ = _calibrate(tmp_path, ["bias_load", "cubic_stiffness"], seed=5)
    scr = res["screening"]
    assert scr["screened_in"][:2] == ["bias_load", "cubic_stiffness"] or set(
        scr["screened_in"][:2]
    ) == {"bias_load", "cubic_stiffness"}
    res0, _ = _calibrate(tmp_path / "none", [], seed=5)
    assert res0["screening"]["screened_in"] == []
