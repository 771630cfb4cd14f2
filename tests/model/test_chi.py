"""The chi-estimator against the paper's printed numbers (Eq. 12-17, 19)."""

import numpy as np
import pytest

from model import BOUNDS, PARAMETERS, JointDesign, modifiers, stiffness, youngs_modulus
from model.chi import k_psi_membrane

NOMINAL = JointDesign.nominal()
PROTOTYPE = JointDesign.prototype()


def test_every_modifier_is_one_within_1pct_at_nominal():
    chi = modifiers(NOMINAL)
    for dof in ("x", "z", "theta"):
        for p in PARAMETERS:
            if (dof, p) == ("theta", "b"):
                continue
            assert chi[dof][p][0] == pytest.approx(1.0, abs=0.01), (dof, p)
    # The one exception, as printed: 2197 * 0.0165^1.872 = 1.0115 (1.15 %).
    # It is kept because it is what makes the prototype's k_theta match Eq. 19.
    assert chi["theta"]["b"][0] == pytest.approx(1.0115, abs=1e-4)


def test_erratum_E1_chi_de_z_uses_3844e6():
    # errata item 1: with 3.844e6 the modifier is 1.0004 at d_e = 80 mm
    assert modifiers(NOMINAL)["z"]["d_e"][0] == pytest.approx(1.0004, abs=1e-4)
    literal = 3.844**-6 * np.exp(-228.9 * 0.08) + 108.1 * np.exp(-59.08 * 0.08)
    assert literal == pytest.approx(0.958, abs=1e-3)  # the printed reading, refused


def test_erratum_E2_chi_b_x_normalised_power_law():
    chi = modifiers(NOMINAL)["x"]["b"][0]
    assert chi == pytest.approx(1.0, abs=1e-12)
    assert 5.222 * 0.0165**0.914 == pytest.approx(0.1226, abs=1e-4)  # literal: refused
    assert 5.222 * 0.165**0.914 == pytest.approx(1.006, abs=1e-3)  # b in dm: within 1 %


def test_nominal_returns_eq12():
    # Eq. 12: 14471 N/m, 1573 N/m, 9.361 N m/rad. The raw product of the
    # fitted modifiers (the paper's arithmetic, which reproduces Eq. 19) is
    # 0.28 %, 0.56 % and 1.22 % high at nominal.
    k = stiffness(NOMINAL)
    assert k.k_x == pytest.approx(14471 * 1.0028, rel=5e-4)
    assert k.k_z == pytest.approx(1573 * 1.0056, rel=5e-4)
    assert k.k_theta == pytest.approx(9.361 * 1.0122, rel=5e-4)
    ka = stiffness(NOMINAL, anchor=True)
    assert (ka.k_x, ka.k_z, ka.k_theta) == pytest.approx((14471, 1573, 9.361), rel=1e-12)


def test_prototype_reproduces_eq19_kz_ktheta_within_1pct():
    k = stiffness(PROTOTYPE)
    assert k.k_z == pytest.approx(3211, rel=0.01)  # model 3235 (+0.7 %)
    assert k.k_theta == pytest.approx(15.42, rel=0.01)  # model 15.424 (+0.03 %)
    assert k.extrapolated


def test_prototype_kx_is_8pct_above_eq19():
    # errata item 2: the fits give 17.9 kN/m against the printed 16.57 kN/m
    k_x = stiffness(PROTOTYPE).k_x
    assert k_x == pytest.approx(17913, rel=1e-3)
    assert k_x / 16570 - 1 == pytest.approx(0.081, abs=0.002)


def test_eq9_symmetry_and_kpsi_from_eq17():
    k = stiffness(NOMINAL)
    assert k.k_y == k.k_x
    assert k.k_phi == k.k_theta
    assert k.k_psi == pytest.approx(40.12, rel=1e-12)
    # the uncalibrated membrane formula with Eq. 5's E = 5.99 MPa is within 0.2 %
    assert k_psi_membrane(NOMINAL.to_array()[None])[0] == pytest.approx(40.12, rel=2e-3)


def test_eq5_youngs_modulus_and_erratum_E3():
    assert youngs_modulus(73) / 1e6 == pytest.approx(5.99, abs=0.01)
    assert youngs_modulus(53) / 1e6 == pytest.approx(2.57, abs=0.01)
    assert youngs_modulus(63) / 1e6 == pytest.approx(3.96, abs=0.01)
    assert youngs_modulus(73) / 1e6 != pytest.approx(20.21, rel=0.5)  # text's value refused


# Fig. A1-A3 trends: (parameter, sign of dk/dp for k_x, k_z, k_theta); 0 = independent
TRENDS = {
    "d_e": (-1, -1, -1),
    "d_i": (+1, +1, +1),
    "b": (+1, 0, +1),
    "t": (+1, +1, +1),
    "H": (+1, +1, +1),
    "eps_r": (+1, +1, +1),
}


@pytest.mark.parametrize("param", PARAMETERS)
def test_trends_of_appendix(param):
    lo, hi = BOUNDS[param]
    j = PARAMETERS.index(param)
    x = np.tile(NOMINAL.to_array(), (41, 1))
    x[:, j] = np.linspace(lo, hi, 41)
    if param == "d_e":
        x[:, 1] = 0.030  # keep d_i < d_e across the range
    if param == "d_i":
        x[:, 0] = 0.090
    k = stiffness(x)
    for sign, arr in zip(TRENDS[param], (k.k_x, k.k_z, k.k_theta), strict=True):
        d = np.diff(arr)
        if sign == 0:
            assert np.allclose(d, 0.0)
        else:
            assert np.all(sign * d > 0), param


def test_vectorised_matches_single():
    rng = np.random.default_rng(0)
    lo = np.array([BOUNDS[p][0] for p in PARAMETERS])
    hi = np.array([BOUNDS[p][1] for p in PARAMETERS])
    x = lo + (hi - lo) * rng.random((50, 6))
    x[:, 1] = np.minimum(x[:, 1], x[:, 0] - 0.005)
    K = stiffness(x).as_array()
    for i in (0, 17, 49):
        np.testing.assert_allclose(stiffness(x[i]).as_array()[0], K[i], rtol=1e-15)
    df = stiffness(x).to_pandas()
    assert list(df.columns)[:6] == ["k_x", "k_y", "k_z", "k_phi", "k_theta", "k_psi"]


def test_compiled_estimator_equals_numpy_reference():
    from model.chi import stiffness_reference

    rng = np.random.default_rng(1)
    lo = np.array([BOUNDS[p][0] for p in PARAMETERS])
    hi = np.array([BOUNDS[p][1] for p in PARAMETERS])
    x = lo + (hi - lo) * rng.random((2000, 6))
    x[:, 1] = np.minimum(x[:, 1], x[:, 0] - 0.005)
    np.testing.assert_allclose(stiffness(x).as_array(), stiffness_reference(x), rtol=1e-13)
