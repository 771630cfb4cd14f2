"""Restarts along the lateral-tilt valley (uq/calibrate/valley.py)."""

import dataclasses

import numpy as np
import pytest

from optimise.campaign_files import load_campaign
from tests.generators import independent_bench as gen
from uq.calibrate import calibrate
from uq.calibrate.engine import FitProblem
from uq.calibrate.valley import hop, load_variance, valley_slope

from .test_independent import _covers, _not_worse, _scale_truth

#: The friction at 10x of benchmarks/calibration_quality.py (F_c 10 times its
#: noise-equivalent size on 3 runs of 2 s, the generator's seed 0: 1.87 mN).
FRICTION_10X = gen.sized_effect("friction", 0.018679506039299944)


def test_valley_slope_is_the_major_axis_of_the_covariance():
    fit = dataclasses.make_dataclass("F", ["names", "cov"])
    # log k_theta = -0.07 log k_x along the worst-determined direction
    v = np.array([1.0, -0.07]) / np.hypot(1.0, 0.07)
    w = np.array([0.07, 1.0]) / np.hypot(1.0, 0.07)
    C = 1e-2 * np.outer(v, v) + 1e-6 * np.outer(w, w)
    f = fit(["log_k_x[0]", "log_k_theta[0]"], C)
    assert valley_slope(f, "log_k_x[0]", "log_k_theta[0]") == pytest.approx(-0.07, rel=1e-6)


def test_a_linear_fit_is_left_as_it_is(tmp_path):
    gen.generate(tmp_path, {}, seed=3, runs=2, duration=1.5)
    P = FitProblem(load_campaign(tmp_path))
    fit = P.fit(())
    out, rec = hop(P, fit)
    assert out is fit and rec is None


def test_friction_fit_leaves_the_well_it_stopped_in(tmp_path):
    """Friction at 10x, seed 108 of the quality benchmark: the selected fit stopped 5 562
    chi2 units above the fit near the truth, with k_x and k_theta 10.8 and -11.1
    standard errors off (their intervals missed the truth, and the residual was flagged
    unexplained); from the restarts every scale's interval covers the truth."""
    truth = gen.generate(tmp_path, FRICTION_10X, seed=108, runs=3, duration=2.0)
    r = calibrate(load_campaign(tmp_path), progress=None).to_dict()
    assert sorted(e["name"] for e in r["effects"]) == ["friction_theta", "friction_z"]
    v = r["valley_restarts"]
    assert v["applied"] and v["chi2_gain"] > 1000.0, v
    assert r["unexplained"] is False, r.get("signature")
    for name in ("k_x", "k_theta", "k_z", "c_theta"):
        val, ent = _scale_truth(r, truth, name)
        assert ent["identified"] and _covers(ent, val), (name, val, ent)
    assert _not_worse(r)


def test_a_nonlinear_fit_at_the_noise_is_not_restarted():
    """The restarts are for a fit stopped in a well, which leaves the misfit of its
    misaligned friction steps; one whose load residual is at the noise level (whitened
    variance per sample below 1.12) is returned as it is, without a refit."""

    class Refit(Exception):
        pass

    class P:
        def fit(self, *a, **k):
            raise Refit

    rng = np.random.default_rng(0)
    F = dataclasses.make_dataclass(
        "F",
        [
            "effects",
            "names",
            "wres",
            "cov",
            "p",
            "ics",
            "chi2",
            ("held", dict, dataclasses.field(default_factory=dict)),
        ],
    )
    white = [{"F_ch0": rng.standard_normal(2000), "F_ch1": rng.standard_normal(2000)}]
    names = ["log_k_x[0]", "log_k_theta[0]"]
    fit = F(
        ("friction_z", "friction_theta"),
        names,
        white,
        np.eye(2),
        dict.fromkeys(names, 0.0),
        None,
        1.0,
    )
    assert max(load_variance(fit).values()) < 1.12
    out, rec = hop(P(), fit)
    assert out is fit and rec is None
    # the same fit with a misfit in one channel is refitted from the starts
    white[0]["F_ch1"] = 1.3 * white[0]["F_ch1"]
    assert load_variance(fit)["F_ch1"] > 1.12
    with pytest.raises(Refit):
        hop(P(), fit)
