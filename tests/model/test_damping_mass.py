"""Damping (Eq. 7-8, presets) and mass properties."""

import numpy as np
import pytest

from model import PRESETS, LossFactor, MassProperties, MassPropertiesError, damping


def test_eq8_reproduces_cz_of_eq19():
    # errata item 4: c_z of Eq. 19 follows from Eq. 8 with m = 2.293 kg
    assert damping(3211.0, 2.293, 0.15) == pytest.approx(12.87, rel=2e-3)


def test_printed_sets_kept_verbatim_and_their_implied_masses():
    nom, pro = PRESETS["nominal"], PRESETS["prototype"]
    assert (nom.k_x, nom.k_z, nom.k_theta) == (14471.0, 1573.0, 9.361)
    assert (nom.c_x, nom.c_z, nom.c_theta) == (3.014, 6.756, 0.056)
    assert (pro.k_x, pro.k_z, pro.k_theta) == (16570.0, 3211.0, 15.42)
    assert (pro.c_x, pro.c_z, pro.c_theta) == (4.054, 12.87, 0.097)
    implied = lambda c, k: (c / 0.15) ** 2 / k  # noqa: E731
    assert implied(nom.c_x, nom.k_x) == pytest.approx(0.028, abs=5e-4)
    assert implied(nom.c_z, nom.k_z) == pytest.approx(1.29, abs=0.01)
    assert implied(nom.c_theta, nom.k_theta) == pytest.approx(0.0149, abs=2e-4)
    assert implied(pro.c_z, pro.k_z) == pytest.approx(2.293, abs=0.01)


def test_zeta_is_half_eta():
    k, m = 1000.0, 2.0
    c = damping(k, m, 0.15)
    assert c / (2 * np.sqrt(k * m)) == pytest.approx(0.075)


def test_frequency_dependent_loss_factor():
    lf = LossFactor(frequency_dependent=True)
    assert lf(1.0) == pytest.approx(0.15)
    assert lf(10.0) == pytest.approx(0.24)
    assert lf(np.sqrt(10.0)) == pytest.approx(0.195)
    assert lf(1e-9) >= 0.0
    assert LossFactor()(5.0) == pytest.approx(0.15)
    # a 10 Hz mode gets 0.24 through Eq. 8
    m, k = 1.0, (2 * np.pi * 10) ** 2
    assert damping(k, m, lf) == pytest.approx(0.24 * np.sqrt(k * m))


def test_loss_factor_validation():
    with pytest.raises(ValueError, match="eta"):
        LossFactor(eta=-0.1)
    with pytest.raises(ValueError, match="f_1"):
        LossFactor(f_1=0.0)


def test_bench_mockup_inertia_matches_table3():
    # errata item 7: k_theta = 12.88 N m/rad at f_theta = 4.00 Hz -> I_y^CJ = 0.0204
    mp = MassProperties.bench_mockup()
    assert mp.inertia_cm[1, 1] == pytest.approx(0.00383, abs=1e-5)
    assert mp.inertia_cj()[1, 1] == pytest.approx(12.88 / (2 * np.pi * 4.0) ** 2, rel=0.01)


def test_parallel_axis_and_mass_matrix_symmetry():
    mp = MassProperties(3.0, [0.01, 0.02, 0.025], [0.01, -0.02, -0.1])
    M = mp.mass_matrix()
    np.testing.assert_allclose(M, M.T, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    r = np.array([0.01, -0.02, -0.1])
    np.testing.assert_allclose(
        mp.inertia_cj(), np.diag([0.01, 0.02, 0.025]) + 3.0 * (r @ r * np.eye(3) - np.outer(r, r))
    )


def test_batched_mass_properties():
    m = np.array([2.0, 2.5, 3.0])
    mp = MassProperties.from_principal(m, np.tile([0.01, 0.02, 0.02], (3, 1)), np.zeros((3, 3)))
    assert mp.mass_matrix().shape == (3, 6, 6)
    assert mp.modal_masses().shape == (3, 6)


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"mass": -1.0}, "mass"),
        ({"inertia_cm": [0.01, -0.02, 0.02]}, "positive definite"),
        ({"inertia_cm": [0.01, 0.01, 0.05]}, "triangle"),
        ({"cm": [0.0, np.nan, 0.0]}, "cm"),
    ],
)
def test_unphysical_mass_properties_refused(kw, match):
    args = {"mass": 2.0, "inertia_cm": [0.01, 0.02, 0.02], "cm": [0, 0, -0.08]} | kw
    with pytest.raises(MassPropertiesError, match=match):
        MassProperties(**args)
