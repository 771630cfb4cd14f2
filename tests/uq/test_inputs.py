"""uq.inputs: the uncertain inputs, their transform, and how a study declares them."""

import numpy as np
import pytest
from scipy import stats

import model
from optimise import StudyError, parse_study
from tests.conftest import study_dict
from uq import INPUTS, Nominal, UncertainInput, UncertainInputs
from uq.uq_errors import UncertainInputError

NOMINAL = Nominal(model.MassProperties.bench_mockup(), model.Conditions.eq18(), 0.15)


def test_transform_maps_the_unit_cube_through_each_inverse_cdf():
    u = UncertainInputs(
        [UncertainInput("mass", stats.norm(2.3, 0.1)), UncertainInput("k_z", stats.lognorm(0.1))],
        NOMINAL,
    )
    v = u.transform(np.array([[0.5, 0.5], [0.975, 0.025]]))
    assert v["mass"][0] == pytest.approx(2.3) and v["k_z"][0] == pytest.approx(1.0)
    assert v["mass"][1] == pytest.approx(2.3 + 1.959964 * 0.1, rel=1e-6)


def test_overrides_scale_inertia_with_mass_and_set_the_cm():
    u = UncertainInputs.from_mapping(
        {"mass": stats.uniform(2, 1), "cm_x": stats.norm(0, 0.005)}, NOMINAL
    )
    ov = u.overrides({"mass": np.array([4.6]), "cm_x": np.array([0.003])})
    np.testing.assert_allclose(
        ov.mass.inertia_cm[0], 2 * np.asarray(NOMINAL.mass.inertia_cm), rtol=1e-12
    )
    assert ov.mass.cm[0, 0] == 0.003 and ov.mass.cm[0, 2] == pytest.approx(-0.085)
    assert ov.rows == 1 and ov.tile(3).rows == 3


def test_nominal_values_and_vocabulary():
    assert NOMINAL.value("mass") == 2.3 and NOMINAL.value("k_theta") == 1.0
    assert NOMINAL.value("velocity_z") == pytest.approx(0.012)
    assert NOMINAL.value("rate_y") == pytest.approx(np.deg2rad(23))
    assert set(INPUTS) >= {"mass", "cm_x", "loss_factor", "k_x", "velocity_z", "rate_y"}


def test_bad_inputs_are_refused_with_the_name():
    with pytest.raises(UncertainInputError, match="unknown uncertain input 'mas'"):
        UncertainInput("mas", stats.norm(2, 0.1))
    with pytest.raises(UncertainInputError, match="must stay > 0"):
        UncertainInput("mass", stats.norm(2, 1))
    with pytest.raises(UncertainInputError, match="not both"):
        UncertainInputs.from_mapping(
            {"inertia_scale": stats.uniform(0.9, 0.2), "inertia_x": stats.uniform(0.9, 0.2)},
            NOMINAL,
        )


@pytest.mark.parametrize(
    "inputs,key,text",
    [
        ({"mas": {"dist": "normal", "std": 1}}, "uncertainty.inputs.mas", "did you mean 'mass'"),
        (
            {"mass": {"dist": "normal", "std": "1 mm"}},
            "uncertainty.inputs.mass.std",
            "not convertible",
        ),
        ({"mass": {"dist": "normal", "std": 15}}, "uncertainty.inputs.mass", "must stay > 0"),
        (
            {"mass": {"dist": "uniform", "low": 22, "high": 18}},
            "uncertainty.inputs.mass",
            "low < high",
        ),
        ({"k_x": {"dist": "lognormal"}}, "uncertainty.inputs.k_x.sigma", "required"),
        ({"mass": {"dist": "gamma", "std": 1}}, "uncertainty.inputs.mass.dist", "normal"),
        ({"mass": {"dist": "normal", "sd": 1}}, "uncertainty.inputs.mass.sd", "did you mean 'std'"),
    ],
)
def test_bad_uncertainty_section(inputs, key, text):
    d = study_dict("sroc")
    d["uncertainty"]["inputs"] = inputs
    with pytest.raises(StudyError) as e:
        parse_study(d, "u.yaml")
    assert e.value.key == key, str(e.value)
    assert text in str(e.value)


def test_base_samples_power_of_two():
    d = study_dict("sroc")
    d["uncertainty"]["sensitivity"]["base_samples"] = 1000
    with pytest.raises(StudyError, match="power of two"):
        parse_study(d, "u.yaml")


def test_study_builds_the_uq_objects():
    s = parse_study(study_dict("sroc"))
    u = s.uncertain_inputs()
    assert u.names[0] == "mass" and u.dim == 12
    assert u.nominal.mass.mass == 20.0
