"""Study files: the loader, units, and every bad-input case."""

import copy

import numpy as np
import pytest
import yaml

from optimise import StudyError, load_study, parse_study
from tests.conftest import ROOT, run_cli, study_dict

SROC = ROOT / "studies" / "sroc.yaml"
LAB = ROOT / "studies" / "lab.yaml"


def sroc_dict():
    return study_dict("sroc")


def test_both_studies_load_and_convert_units():
    s = load_study(SROC)
    assert s.chaser.mass == 20.0
    assert s.chaser.cm_offset == pytest.approx([0, 0, -0.210])
    assert s.docking.angular_rate[1] == pytest.approx(np.deg2rad(0.5))
    assert s.constraints.misalignment.capture_angular == pytest.approx(np.deg2rad(5))
    assert s.constraints.axial_stroke == pytest.approx(0.002)
    assert len(s.sha256) == 64
    lab = load_study(LAB)
    # the lab study is the paper's bench: Eq. 18 and the 85 mm CM offset
    assert lab.docking.velocity == pytest.approx([0.005, 0.0, 0.012])
    assert lab.docking.angular_rate[1] == pytest.approx(np.deg2rad(23))
    assert lab.chaser.cm_offset[2] == pytest.approx(-0.085)


def test_bare_numbers_take_the_documented_default_units():
    d = sroc_dict()
    d["design"] = {
        "bounds": {"d_e": [70, 85], "eps_r": [0, 1.0], "H": ["60 ShA", 73]},
        "fixed": {"t": 2.0},
    }
    d["constraints"]["axial_stroke"] = 3  # mm
    s = parse_study(d)
    lo, hi = s.bounds()
    assert (lo[0], hi[0]) == pytest.approx((0.070, 0.085))
    assert (lo[5], hi[5]) == pytest.approx((0.0, 0.010))  # eps_r in %
    assert (lo[4], hi[4]) == pytest.approx((60, 73))
    assert lo[3] == hi[3] == pytest.approx(0.002)
    assert s.constraints.axial_stroke == pytest.approx(0.003)
    assert s.free().tolist() == [True, True, True, False, True, True]


def _set(d, path, value):
    keys = path.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    if value is KeyError:
        del d[keys[-1]]
    else:
        d[keys[-1]] = value


BAD = [
    ("constraints.frequncy", {"min": 1}, "constraints.frequncy", "did you mean 'frequency'"),
    ("chaser.mas", 2.0, "chaser.mas", "did you mean 'mass'"),
    ("chaser.mass", "2.3 mm", "chaser.mass", "not convertible"),
    ("chaser.mass", -1.0, "chaser.mass", "> 0"),
    ("chaser.mass", KeyError, "chaser.mass", "required"),
    ("chaser.inertia_cm", [0.1, 0.1, 0.5], "chaser", "triangle"),
    ("chaser.inertia_cm", [0.1, -0.1, 0.1], "chaser.inertia_cm[1]", "(0, 10000] kg m^2"),
    ("chaser.cm_offset", [0, 0], "chaser.cm_offset", "3 values"),
    ("design.bounds.d_e", ["50 mm", "90 mm"], "design.bounds.d_e", "Table 1"),
    ("design.bounds.H", [53, 80], "design.bounds.H", "Table 1"),
    ("design.bounds.t", [3, 2], "design.bounds.t", "low < high"),
    ("design.fixed.b", "25 mm", "design.fixed.b", "must lie in"),
    (
        "design.bounds",
        {"d_e": [60, 65], "d_i": [58, 60]},
        "constraints.annulus_min_width",
        "no design is possible",
    ),
    ("constraints.frequency.min", "20 Hz", "constraints.frequency", "min must be < max"),
    ("constraints.frequency.min", "-1 Hz", "constraints.frequency.min", "> 0"),
    (
        "constraints.misalignment.approach_angular",
        "6 deg",
        "constraints.misalignment.approach_angular",
        "capture envelope",
    ),
    ("model.fidelity", "fem", "model.fidelity", "paper"),
    ("search.trials", 0, "search.trials", "greater than or equal to 1"),
    ("objective.mode", "pareto", "search.sampler", "nsga2"),
]


@pytest.mark.parametrize("path,value,key,text", BAD)
def test_bad_study_names_key_and_allowed(path, value, key, text):
    d = sroc_dict()
    _set(d, path, value)
    with pytest.raises(StudyError) as e:
        parse_study(copy.deepcopy(d), file="x.yaml")
    assert e.value.key == key, str(e.value)
    assert text in str(e.value)
    assert str(e.value).startswith("x.yaml: ")


@pytest.mark.parametrize(
    "edit,expect",
    [
        (
            {"chaser": {"mass": "2 parsecs", "inertia_cm": [1, 1, 1], "cm_offset": [0, 0, 0]}},
            "chaser.mass",
        ),
        ({"constraints": {"frequency": {"mni": 1}}}, "did you mean 'min'"),
        ({"design": {"bounds": {"d_e": [100, 120]}}}, "design.bounds.d_e"),
    ],
)
def test_cli_bad_study_exits_2_without_traceback(tmp_path, edit, expect):
    d = sroc_dict() | edit
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    for cmd in ("run", "validate"):
        p = (
            run_cli(cmd, str(f), "--out", str(tmp_path / "o"))
            if cmd == "run"
            else run_cli(cmd, str(f))
        )
        assert p.returncode == 2, p.stderr
        assert "Traceback" not in p.stderr
        assert str(f) in p.stderr and expect in p.stderr


def test_cli_missing_file_and_bad_yaml(tmp_path):
    p = run_cli("run", str(tmp_path / "nope.yaml"))
    assert p.returncode == 2 and "file not found" in p.stderr
    f = tmp_path / "broken.yaml"
    f.write_text("name: x\nchaser: [1, 2\n")
    p = run_cli("validate", str(f))
    assert p.returncode == 2 and "not valid YAML" in p.stderr and "line" in p.stderr
    assert "Traceback" not in p.stderr


def test_cli_validate_and_evaluate():
    p = run_cli("validate", str(SROC), "--json")
    assert p.returncode == 0 and '"name": "sroc"' in p.stdout
    p = run_cli("evaluate", str(LAB), "--design", "nominal", "--json")
    assert p.returncode == 0
    assert '"objective": 1.0' in p.stdout
    p = run_cli("evaluate", str(LAB), "--design", "d_e=85mm,tt=2")
    assert p.returncode == 2 and "unknown parameter" in p.stderr
