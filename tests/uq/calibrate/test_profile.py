"""Profile likelihood of the CM shift (uq/calibrate/profile.py)."""

import dataclasses

import numpy as np
import pytest

from optimise.campaign_files import load_campaign
from tests.generators import independent_bench as gen
from uq.calibrate import calibrate
from uq.calibrate.fitresult import Fit
from uq.calibrate.profile import conditional_se, trace

from .test_independent import _covers, _not_worse, _param, _scale_truth

#: The CM shift at 3x of benchmarks/calibration_quality.py (3 times its noise-equivalent
#: size on 3 runs of 2 s, the generator's seed 0: 10.65 mm).
SHIFT_3X = gen.sized_effect("cm_offset_coupling", 0.010653203222214356)

NAMES = ["log_k_x[0]", "log_k_theta[0]", "delta_cm_z"]


def _quadratic_problem(C, x0, chi0=100.0, n=10_000):
    """A problem whose chi2 is exactly quadratic, chi0 + (x - x0)' C^-1 (x - x0); a held
    shift (``held``) is out of the fitted parameters, as in the real problem's fits."""
    H = np.linalg.inv(C)
    calls = []

    class P:
        search_bounds: dict = {}
        held: dict = {}

        def bounds(self, name):
            return (-0.25, 0.25) if name == "delta_cm_z" else (-0.7, 0.7)

        def fit(self, effects, start):
            x, names, cov = x0.copy(), list(NAMES), C
            if "delta_cm_z" in self.held:  # the others at their optimum given the shift
                v = self.held["delta_cm_z"]
                x = x0 + C[:, 2] / C[2, 2] * (v - x0[2])
                names, cov = NAMES[:2], np.linalg.inv(H[:2, :2])
            calls.append(x[2])
            d = x - x0
            p = dict(zip(NAMES, x, strict=True))
            vals = np.array([p[k] for k in names])
            return Fit(effects, names, vals, cov, chi0 + d @ H @ d, n, 3, p, np.zeros((1, 6)))

    return P(), calls


def test_conditional_se_is_the_schur_complement():
    C = np.array([[4e-4, 1e-4, 1e-5], [1e-4, 9e-4, -2e-5], [1e-5, -2e-5, 1e-6]])
    F = dataclasses.make_dataclass("F", ["names", "cov"])
    se = conditional_se(F(NAMES, C), "delta_cm_z")
    assert se["log_k_x[0]"] == pytest.approx(np.sqrt(4e-4 - 1e-5**2 / 1e-6), rel=1e-12)
    assert se["log_k_theta[0]"] == pytest.approx(np.sqrt(9e-4 - 2e-5**2 / 1e-6), rel=1e-12)
    assert set(se) == {"log_k_x[0]", "log_k_theta[0]"}


def test_on_a_quadratic_likelihood_the_profile_is_the_wald_interval():
    """For a quadratic chi2 the profile-likelihood interval of the held parameter is
    x0 +- sqrt(threshold) * se, and a scale's profile region along it reaches
    u0 +- sqrt(threshold) * se(u) (the supremum of u(q) + sqrt(t - LR(q)) se(u | q))."""
    sd = np.array([0.02, 0.03, 0.0015])
    R = np.array([[1.0, -0.6, -0.8], [-0.6, 1.0, 0.7], [-0.8, 0.7, 1.0]])
    C = R * np.outer(sd, sd)
    x0 = np.array([0.03, -0.2, -0.004])
    P, calls = _quadratic_problem(C, x0)
    fit = P.fit(("cm_offset_coupling",), {})
    out, rec, region = trace(P, fit, "cm_offset_coupling", 4.0)
    assert out is fit
    assert rec["ends"] == {"low": "threshold", "high": "threshold"}
    lo, hi = rec["interval"]
    # the ends interpolated linearly between held values: a chord of the parabola
    assert lo == pytest.approx(x0[2] - 2.0 * sd[2], abs=0.05 * sd[2])
    assert hi == pytest.approx(x0[2] + 2.0 * sd[2], abs=0.05 * sd[2])
    for i, n in enumerate(NAMES[:2]):
        rlo = min(u - 1.96 * s for u, s in (a[n] for a in region))
        rhi = max(u + 1.96 * s for u, s in (a[n] for a in region))
        # the held values sample the path: the region reaches within 3 % of the bound,
        # never beyond it
        for got, want in ((rlo, x0[i] - 2.0 * sd[i]), (rhi, x0[i] + 2.0 * sd[i])):
            assert abs(got - x0[i]) <= abs(want - x0[i]) * (1 + 1e-9)
            assert abs(got - x0[i]) >= 0.97 * abs(want - x0[i]), (n, got, want)
    # the shift kept its sign (the fit's half space) at every held value
    assert all(v < 0 for v in calls)


def test_cm_shift_at_3x_covers_the_truth(tmp_path):
    """The CM shift at 3x, seed 103 of the quality benchmark: the best solution sits at a
    shift of -3.0 mm (truth -10.65 mm), k_x 1.03 with a Wald interval of +-2 % (truth
    0.925, 9.5 standard errors off), and the refits from both signs' starts return to
    it; held at -10.5 mm the refit model is only 3.1 chi2 units worse. Along the
    profile every scale's interval and the shift's cover the truth."""
    truth = gen.generate(tmp_path, SHIFT_3X, seed=103, runs=3, duration=2.0)
    r = calibrate(load_campaign(tmp_path), progress=None).to_dict()
    assert [e["name"] for e in r["effects"]] == ["cm_offset_coupling"]
    rec = r["profile_likelihood"]["effects"]["cm_offset_coupling"]
    assert rec["ends"] == {"low": "threshold", "high": "threshold"}
    p = _param(r, "cm_offset_coupling", "delta_cm_z")
    shift = truth["cm_offset"]["d_true"] - truth["cm_offset"]["d_declared"]
    assert p["interval"][0] <= shift <= p["interval"][1], p
    assert p["excludes_null"]
    for name in ("k_x", "k_theta", "c_x", "c_theta", "k_z", "c_z"):
        val, ent = _scale_truth(r, truth, name)
        assert ent["identified"] and _covers(ent, val), (name, val, ent)
    val, ent = _scale_truth(r, truth, "k_x")
    lo, hi = ent["profile_interval"]
    assert lo <= val <= hi  # the profile region, not the Wald interval, reaches the truth
    assert _not_worse(r)


def test_a_scale_interval_is_the_hull_of_the_solutions_intervals():
    """The best solution's interval and another solution's (the CM shift's other sign) and
    the profile region: their hull, not the best's widened symmetrically to reach them."""
    from types import SimpleNamespace

    from uq.calibrate.record import scale_entries

    names = ["log_k_x", "delta_cm_z"]
    fit = Fit(
        ("cm_offset_coupling",),
        names,
        np.array([0.03, -0.003]),
        np.diag([0.01**2, 1e-6]),
        1.0,
        100,
        2,
        {},
        np.zeros((1, 6)),
    )
    P = SimpleNamespace(
        n_groups=1,
        runs=[SimpleNamespace(id="r1", group=0)],
        prior_sigma=lambda n: None,
        alternative_scales={"cm_offset_coupling": [{"log_k_x": (-0.05, 0.02)}]},
        model_form_scales={},
        profile_scales={"cm_offset_coupling": [{"log_k_x": (-0.02, 0.01)}]},
    )
    ent = scale_entries(P, fit)["k_x"]
    lo, hi = ent["per_design"][0]["interval"]
    assert lo == pytest.approx(np.exp(-0.05 - 1.959963984540054 * 0.02), rel=1e-12)
    assert hi == pytest.approx(np.exp(0.03 + 1.959963984540054 * 0.01), rel=1e-12)
    assert ent["interval"] == [lo, hi]  # one design group: the campaign's is its interval
    assert ent["per_design"][0]["alternative_scale"] == pytest.approx(np.exp(-0.05))
    # the lognormal's sigma reaches the farther end
    assert ent["log_sigma"] == pytest.approx((0.03 - np.log(lo)) / 1.959963984540054)
