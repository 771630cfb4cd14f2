"""A calibration handed back to a study: ``model.calibration`` and ``from_calibration``.

The record is the JSON ``python -m optimise calibrate`` writes (its keys as
documented in docs/calibration.md); the calibration itself is graded in
tests/uq/calibrate/.
"""

import json
import math

import numpy as np
import pytest

from optimise.input_errors import StudyError
from optimise.problem import Problem
from optimise.study import parse_study


def _record(k_z_identified=True, delta_cm_z=None):
    def scale(v, sigma, ident=True):
        iv = [v * math.exp(-1.959964 * sigma), v * math.exp(1.959964 * sigma)] if ident else None
        return {
            "scale": v if ident else 1.0,
            "interval": iv,
            "identified": ident,
            "log_sigma": sigma if ident else None,
        }

    params = {
        "k_x": scale(0.93, 0.03),
        "k_z": scale(1.0094, 0.0002, k_z_identified),
        "k_theta": scale(0.835, 0.002),
        "c_x": scale(1.0, 0.07),
        "c_z": scale(1.001, 0.001),
        "c_theta": scale(0.998, 0.003),
    }
    effects = []
    if delta_cm_z is not None:
        effects.append(
            {
                "name": "cm_offset_coupling",
                "parameters": [{"name": "delta_cm_z", "value": delta_cm_z}],
            }
        )
    return {
        "campaign": "test",
        "parameters": params,
        "effects": effects,
        "unexplained": False,
        "lognormal_inputs": {
            s: {"median": p["scale"], "sigma": p["log_sigma"], "identified": p["identified"]}
            for s, p in params.items()
        },
    }


def _study(tmp_path, lab_dict, rec, inputs, applied=False):
    f = tmp_path / "calibration.json"
    f.write_text(json.dumps(rec))
    d = dict(lab_dict)
    d["uncertainty"] = {"inputs": inputs}
    if applied:
        d["model"] = {**d["model"], "calibration": "calibration.json"}
    return parse_study(d, str(tmp_path / "study.yaml"))


def test_from_calibration_is_the_identified_lognormal(tmp_path, lab_dict):
    s = _study(
        tmp_path,
        lab_dict,
        _record(),
        {
            "k_z": {"from_calibration": "calibration.json"},
            "k_theta": {"from_calibration": "calibration.json"},
        },
    )
    ins = {u.name: u.dist for u in s.uncertain_inputs().inputs}
    assert ins["k_z"].median() == pytest.approx(1.0094, rel=1e-12)
    assert ins["k_theta"].median() == pytest.approx(0.835, rel=1e-12)
    # the 95 % interval of the record is the lognormal's 2.5 / 97.5 % quantiles
    lo, hi = ins["k_theta"].ppf([0.025, 0.975])
    assert lo == pytest.approx(0.835 * math.exp(-1.959964 * 0.002), rel=1e-6)
    assert hi == pytest.approx(0.835 * math.exp(1.959964 * 0.002), rel=1e-6)


def test_from_calibration_of_the_applied_file_adds_only_the_uncertainty(tmp_path, lab_dict):
    s = _study(
        tmp_path,
        lab_dict,
        _record(),
        {"k_z": {"from_calibration": "calibration.json"}},
        applied=True,
    )
    (u,) = s.uncertain_inputs().inputs
    assert u.dist.median() == pytest.approx(1.0, rel=1e-12)
    assert u.dist.std() == pytest.approx(
        math.sqrt((math.exp(0.0002**2) - 1) * math.exp(0.0002**2)), rel=1e-6
    )


@pytest.mark.parametrize(
    "inputs,rec,key,words",
    [
        (
            {"k_z": {"from_calibration": "calibration.json"}},
            _record(k_z_identified=False),
            "uncertainty.inputs.k_z.from_calibration",
            "did not identify k_z",
        ),
        (
            {"mass": {"from_calibration": "calibration.json"}},
            _record(),
            "uncertainty.inputs.mass.from_calibration",
            "only k_x, k_z, k_theta",
        ),
        (
            {"k_z": {"from_calibration": "missing.json"}},
            _record(),
            "uncertainty.inputs.k_z.from_calibration",
            "not found",
        ),
        (
            {"k_z": {"from_calibration": "calibration.json", "dist": "normal"}},
            _record(),
            "uncertainty.inputs.k_z",
            "remove ['dist']",
        ),
    ],
)
def test_from_calibration_refusals_name_the_key(tmp_path, lab_dict, inputs, rec, key, words):
    with pytest.raises(StudyError) as e:
        _study(tmp_path, lab_dict, rec, inputs)
    assert e.value.key == key
    assert words in str(e.value)


def test_identified_cm_shift_moves_the_study_cm(tmp_path, lab_dict):
    f = tmp_path / "calibration.json"
    f.write_text(json.dumps(_record(delta_cm_z=-0.012)))
    d = {**lab_dict, "model": {**lab_dict["model"], "calibration": "calibration.json"}}
    d.pop("uncertainty", None)
    s = parse_study(d, str(tmp_path / "study.yaml"))
    p = Problem(s)
    cm0 = np.asarray(s.chaser.mass_properties().cm, float)
    assert p.fidelity == "rigid-body"
    assert np.asarray(p.mass.cm, float) == pytest.approx(cm0 + [0.0, 0.0, -0.012], abs=1e-15)
    # the inertia about the CM is the declared one
    assert np.asarray(p.mass.inertia_cm) == pytest.approx(
        np.asarray(s.chaser.mass_properties().inertia_cm)
    )
