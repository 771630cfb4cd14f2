"""The paper's own dynamic results: Fig. 8 (Sec. 4.2) and Table 3 (Sec. 5.2).

Model-vs-measurement figures asserted here are tabulated in docs/validation.md.
"""

import numpy as np
import pytest

from model import PRESETS, JointDesign, MassProperties, Stiffness, simulate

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


RIGID = (29206.0, 41.93)  # Table 3, no joint: k_z [N/m], k_theta [N m/rad] (errata item 6)
JOINT = (3265.0, 12.88)  # Table 3, with joint
K_X = 17913.0  # the prototype's estimate; F_z and T_y of the planar bench hardly depend on it


def _bench(kz, kt, fidelity):
    k = Stiffness.from_array([K_X, K_X, kz, kt, kt, 40.6])
    return simulate(k, BENCH, fidelity=fidelity)


def _reductions(rigid, joint):
    red = lambda a, b: b / a - 1  # noqa: E731
    return {
        "F_z_max": red(rigid.normalised_peak("F_z"), joint.normalised_peak("F_z")),
        "T_y_max": red(rigid.normalised_peak("T_y"), joint.normalised_peak("T_y")),
        "f_theta": red(rigid.frequencies[0], joint.frequencies[0]),  # the lowest (tilt) mode
    }


# Measured (Table 3): F^_z,max -63 %, T^_y,max -47 %, f_theta -45 %. Tolerance 5 percentage
# points, about half the spread of the measured F^_z,max (std/mean 0.23 to 0.28). The
# frequencies are not compared in absolute terms: the bench's CM offset was derived from
# f_theta = 4.00 Hz and k_theta = 12.88 N m/rad (errata item 7), so 4.0 Hz would be circular.


def test_table3_reductions_with_the_measured_stiffness():
    r = _reductions(_bench(*RIGID, "paper"), _bench(*JOINT, "paper"))
    assert r["F_z_max"] == pytest.approx(-0.63, abs=0.05)  # model -66.6 %
    assert r["T_y_max"] == pytest.approx(-0.47, abs=0.05)  # model -44.6 %
    assert r["f_theta"] == pytest.approx(-0.45, abs=0.05)  # model -44.6 %


def test_table3_rigid_body_model():
    r = _reductions(_bench(*RIGID, "rigid-body"), _bench(*JOINT, "rigid-body"))
    assert r["F_z_max"] == pytest.approx(-0.63, abs=0.05)  # model -66.6 %
    assert r["T_y_max"] == pytest.approx(-0.47, abs=0.07)  # model -41.5 %
    assert r["f_theta"] == pytest.approx(-0.45, abs=0.05)  # model -40.7 %


def test_table3_through_the_stiffness_estimator():
    """The Table 2 prototype design -> chi-estimator (Eq. 13-16) -> model, against the rigid
    set-up: the estimator's own k_z = 3235 N/m and k_theta = 15.42 N m/rad, not Table 3's."""
    for fid in ("paper", "rigid-body"):
        joint = simulate(JointDesign.prototype(), BENCH, fidelity=fid)
        r = _reductions(_bench(*RIGID, fid), joint)
        measured_k = _reductions(_bench(*RIGID, fid), _bench(*JOINT, fid))
        assert r["F_z_max"] == pytest.approx(-0.63, abs=0.05), fid  # model -66.7 %
        # the estimator's k_theta is 20 % above the measured 12.88 N m/rad: a stiffer tilt
        # mode, so less torque reduction (-39 % paper, -37 % rigid-body, against -47 %)
        assert r["T_y_max"] == pytest.approx(-0.47, abs=0.12), fid
        assert measured_k["T_y_max"] < r["T_y_max"] < 0, fid


def test_table3_stiffness_ratios_erratum_E6():
    # the text says 3x in z and 9x in rotation; the table gives the reverse
    assert 29206 / 3265 == pytest.approx(8.9, abs=0.05)
    assert 41.93 / 12.88 == pytest.approx(3.3, abs=0.05)
