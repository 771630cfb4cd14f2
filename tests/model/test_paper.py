"""The paper's own dynamic results: Fig. 8 (Sec. 4.2) and Table 3 (Sec. 5.2).

Model-vs-measurement figures asserted here are tabulated in docs/validation.md.
"""

import numpy as np
import pytest

from model import PRESETS, MassProperties, Stiffness, simulate

FEM = MassProperties.fem_mockup()
BENCH = MassProperties.bench_mockup()


def test_fig8_prototype_peaks_above_nominal():
    nom = simulate(PRESETS["nominal"], FEM)
    pro = simulate(PRESETS["prototype"], FEM)
    assert pro.peak("F_z") > nom.peak("F_z")
    assert pro.peak("T_y") > nom.peak("T_y")
    # and it oscillates faster (stiffer joint)
    assert np.all(pro.frequencies > nom.frequencies)


def test_fig8_low_damping_decays_slower():
    nom = PRESETS["nominal"]
    c_low = nom.c6() * 0.05 / 0.15  # eta = 0.05 instead of 0.15 (Eq. 8 is linear in eta)
    hi = simulate(nom, FEM)
    lo = simulate(Stiffness.from_array(nom.k6()), FEM, damping_coefficients=c_low)
    for load in ("F_z", "T_y"):
        for p in (0.5, 0.1):
            assert lo.envelope_time(load, p) > 2.5 * hi.envelope_time(load, p)
        assert lo.peak(load) > hi.peak(load)


def _table3(fidelity, eta_rigid=0.15):
    # Table 3 (errata item 6): rigid k_z = 29206 N/m, k_theta = 41.93 N m/rad;
    # with joint 3265 N/m, 12.88 N m/rad. k_x: the prototype estimate 17.9 kN/m
    # for both (F_z and T_y of the paper model do not depend on it).
    def run(kz, kt, eta):
        k = Stiffness.from_array([17913.0, 17913.0, kz, kt, kt, 40.6])
        return simulate(k, BENCH, fidelity=fidelity, loss_factor=eta)

    rigid, joint = run(29206.0, 41.93, eta_rigid), run(3265.0, 12.88, 0.15)
    red = lambda a, b: b / a - 1  # noqa: E731
    # the flexional (theta) mode is the lowest of both configurations
    assert rigid.frequencies[0] == pytest.approx(7.2, abs=0.7)
    assert joint.frequencies[0] == pytest.approx(4.0, abs=0.15)

    def f_theta(r):
        return r.frequencies[0]

    return {
        "F_z_max": red(rigid.normalised_peak("F_z"), joint.normalised_peak("F_z")),
        "T_y_max": red(rigid.normalised_peak("T_y"), joint.normalised_peak("T_y")),
        "f_theta": red(f_theta(rigid), f_theta(joint)),
    }


def test_table3_reductions_paper_model():
    r = _table3("paper")
    # measured: -63 %, -47 %, -45 %. Model (paper fidelity, eta = 0.15 both):
    # -66.6 %, -44.6 %, -44.6 %. Tolerance: 5 percentage points, about half the
    # spread of the measured F^_z_max (std/mean 0.23 to 0.28 per configuration).
    assert r["F_z_max"] == pytest.approx(-0.666, abs=0.002)
    assert r["T_y_max"] == pytest.approx(-0.446, abs=0.002)
    assert r["f_theta"] == pytest.approx(-0.446, abs=0.002)
    assert r["F_z_max"] == pytest.approx(-0.63, abs=0.05)
    assert r["T_y_max"] == pytest.approx(-0.47, abs=0.05)
    assert r["f_theta"] == pytest.approx(-0.45, abs=0.05)


def test_table3_rigid_body_model_same_signs():
    r = _table3("rigid-body")
    assert r["F_z_max"] == pytest.approx(-0.63, abs=0.05)
    assert r["T_y_max"] == pytest.approx(-0.47, abs=0.07)
    assert r["f_theta"] < 0


def test_table3_stiffness_ratios_erratum_E6():
    # the text says 3x in z and 9x in rotation; the table gives the reverse
    assert 29206 / 3265 == pytest.approx(8.9, abs=0.05)
    assert 41.93 / 12.88 == pytest.approx(3.3, abs=0.05)
