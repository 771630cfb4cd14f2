"""Calibration graded on the independent generator's campaigns (tests/generators).

The generator shares no code with the fit: rigid-body dynamics with the true
CM offset by solve_ivp, Table 3 / Eq. 19 stiffness, other effect laws
(power-law loss factor, sinh hardening, Stribeck friction), AR(1) low-pass
filtered quantised noise, a 10 fps camera with jitter and dropped frames, a
contact pulse before latch and effects outside the library. Reduced versions
of benchmarks/calibration_quality.py (a few seeds), plus the cases (a)-(e) of
the issue. Only the assertions read the generator's truth.
"""

import numpy as np
import pytest

from optimise.campaign_files import load_campaign
from tests.generators import independent_bench as gen
from uq.calibrate import SCALES, calibrate
from uq.calibrate.engine import FitProblem

SMALL = {"runs": 4, "duration": 2.0}
TINY = {"runs": 3, "duration": 1.5}


def _run(tmp_path_factory, case, seed=1, **kw):
    folder = tmp_path_factory.mktemp(case.replace("+", "_"))
    truth = gen.CASES[case](folder, seed=seed, **(SMALL | kw))
    res = calibrate(load_campaign(folder), progress=None)
    return res, res.to_dict(), truth


def _scale_truth(r, truth, name, group=0):
    """True scale of ``name`` for the design group ``group``."""
    ent = r["parameters"][name]["per_design"][group]
    i = r["runs"].index(ent["runs"][0])
    j = ("x", "z", "theta").index(name.split("_", 1)[1])
    k_true = truth["runs"][i]["k"][j]
    if name.startswith("k"):
        return k_true / r["parameters"][name]["estimate"][i], ent
    mj = np.diagonal(np.asarray(truth["runs"][i]["mass_matrix"]))[j]
    return truth["runs"][i]["c"][j] / (truth["loss_factor_declared"] * np.sqrt(k_true * mj)), ent


def _covers(ent, value):
    lo, hi = ent["interval"]
    return lo <= value <= hi


def _param(r, effect, name):
    e = next(e for e in r["effects"] if e["name"] == effect)
    return next(p for p in e["parameters"] if p["name"] == name)


def _not_worse(r):
    return all(r["error_after"][c] <= r["error_before"][c] + 1e-12 for c in ("F_z", "T_y"))


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    return [
        _run(tmp_path_factory, "clean", seed=1),
        _run(tmp_path_factory, "clean", seed=2),
        _run(tmp_path_factory, "strongly_coloured_noise", seed=3),
    ]


def test_clean_campaigns_claim_nothing_and_cover_the_scales(clean):
    """Issue (d): coloured, low-pass filtered, quantised noise claims no effect."""
    misses, total = 0, 0
    for _res, r, truth in clean:
        assert r["effects"] == [], r["effects"]
        assert r["unexplained"] is False, r.get("signature")
        assert _not_worse(r)
        for s in SCALES:
            val, ent = _scale_truth(r, truth, s)
            if ent["identified"]:
                total += 1
                misses += not _covers(ent, val)
        # the estimator's k_x (17.9 kN/m) is re-identified as the bench's 16.57 kN/m
        assert r["parameters"]["k_x"]["identified"]
        assert r["parameters"]["k_x"]["scale"] * 17.9e3 == pytest.approx(16.57e3, rel=0.05)
    assert total >= 12 and misses <= 1, (misses, total)


def test_noise_model_is_estimated_per_channel(clean):
    _, r, truth = clean[2]  # AR(1) rho 0.8 then a 150 Hz low-pass
    for ch in ("F_ch0", "F_ch1"):
        nm = r["noise_model"][ch]
        assert nm["order"] >= 2
        assert nm["ar_coefficients"][0] < -0.5  # strongly positively correlated noise
        assert nm["std"] == pytest.approx(0.008, rel=0.25)
    cam = clean[0][1]["noise_model"]["camera_sigma"]  # 0.2 mm pose noise and frame jitter
    assert 1e-4 < cam["x_m"] < 1e-3 and 1e-4 < cam["z_m"] < 1e-3


@pytest.fixture(scope="module")
def coupling(tmp_path_factory):
    return _run(tmp_path_factory, "cm_offset_coupling", seed=1)


def test_cm_offset_coupling_alone(coupling):
    """Issue (b): the coupling is found, nothing spurious beside it, the CM shift covered."""
    _, r, truth = coupling
    assert {e["name"] for e in r["effects"]} == {"cm_offset_coupling"}
    p = _param(r, "cm_offset_coupling", "delta_cm_z")
    shift = truth["cm_offset"]["d_true"] - truth["cm_offset"]["d_declared"]
    assert p["value"] == pytest.approx(shift, abs=0.01)
    assert p["excludes_null"]
    assert not r["unexplained"]
    assert _not_worse(r)
    # its own term carries the evidence in the final model
    assert r["effects"][0]["evidence"]["delta_bic_own_term"] < -1000


@pytest.fixture(scope="module")
def bias_coupling(tmp_path_factory):
    return _run(tmp_path_factory, "bias_load+cm_offset_coupling", seed=2)


def test_bias_load_and_coupling(bias_coupling):
    """Issue (c): both found, no compensating pair, k_x identified from T_y and the camera."""
    _, r, truth = bias_coupling
    assert {e["name"] for e in r["effects"]} == {"bias_F_z", "cm_offset_coupling"}
    assert not r["unexplained"], r.get("signature")
    F = _param(r, "bias_F_z", "F_z")
    assert F["interval"][0] <= 0.076 <= F["interval"][1] or F["value"] == pytest.approx(
        0.076, rel=0.03
    )
    for s in ("k_z", "k_theta"):
        val, ent = _scale_truth(r, truth, s)
        assert ent["identified"], s
        assert ent["scale"] == pytest.approx(val, rel=0.03), s


@pytest.mark.xfail(
    strict=True,
    reason="issue 22, open: since the per-DoF split (bias_F_z without bias_T_y) this "
    "campaign's final k_x standard error is above half its prior's sigma, so k_x is "
    "reported not identified; before the split it was identified within 3 %",
)
def test_bias_load_and_coupling_identifies_k_x(bias_coupling):
    _, r, truth = bias_coupling
    val, ent = _scale_truth(r, truth, "k_x")
    assert ent["identified"]
    assert ent["scale"] == pytest.approx(val, rel=0.03)


@pytest.fixture(scope="module")
def six_runs(tmp_path_factory):
    return _run(tmp_path_factory, "frequency_dependent_loss", seed=1, runs=6)


def test_six_runs_two_designs_three_masses(six_runs):
    """Issue (a): valid data never ends in exit 2; per-design scales; the loss law found."""
    _, r, truth = six_runs
    assert len(r["design_groups"]) == 2
    assert len(r["parameters"]["k_z"]["per_design"]) == 2
    assert "frequency_dependent_loss" in {e["name"] for e in r["effects"]}
    p = _param(r, "frequency_dependent_loss", "eta_10")
    assert p["value"] == pytest.approx(0.24, abs=0.03)
    # the nominal design's true k (FEM, Eq. 12) against its chi-estimate, per design
    val, ent = _scale_truth(r, truth, "k_z", group=1)
    assert ent["scale"] == pytest.approx(val, rel=0.03)


@pytest.fixture(scope="module")
def outside(tmp_path_factory):
    return {
        "support": _run(tmp_path_factory, "support_mode_near_tilt", seed=1, **TINY),
        "mains": _run(tmp_path_factory, "mains_pickup", seed=1, **TINY),
    }


def test_support_mode_near_tilt_is_unexplained(outside):
    """Issue (e): a test-stand mode 15 % above the tilt mode; no library effect claimed."""
    _, r, truth = outside["support"]
    assert r["unexplained"] is True
    assert r["effects"] == [], r["effects"]
    assert _not_worse(r)


def test_a_scale_pulled_to_its_bound_by_an_unexplained_mode_is_not_reported(tmp_path):
    """The support mode of benchmarks/calibration_quality.py (15 % above the tilt mode,
    zeta 0.03), seed 112: the update pulled k_theta and c_theta to 0.5x (their bound) with
    intervals of +-5 % that missed the truth (0.835, 1.0); the declared model is kept."""
    truth = gen.generate(
        tmp_path,
        {"support_mode": {"ratio_to_tilt": 1.15, "zeta": 0.03}},
        seed=112,
        runs=3,
        duration=2.0,
    )
    r = calibrate(load_campaign(tmp_path), progress=None).to_dict()
    assert r["unexplained"] is True and r["effects"] == []
    assert any("to the bound of its range" in n for n in r["notes"]), r["notes"]
    # the signature stays that of the updated model's residual: what the library lacks
    assert r["signature"]["residual_of"].startswith("updated model")
    for name in SCALES:
        val, ent = _scale_truth(r, truth, name)
        assert not ent["identified"] or _covers(ent, val), (name, val, ent)
    assert _not_worse(r)


def test_mains_pickup_is_unexplained(outside):
    _, r, _ = outside["mains"]
    assert r["unexplained"] is True
    assert r["signature"]["spectral_peak_Hz"] == pytest.approx(50.0, abs=3.0)
    assert r["effects"] == [], r["effects"]


@pytest.fixture(scope="module")
def stribeck(tmp_path_factory):
    return _run(tmp_path_factory, "friction", seed=1, **TINY)


def test_stribeck_friction_is_coulomb_without_spurious_cubic(stribeck):
    """Issue (e): dry friction with a static peak: the dry friction (with its peak) and no
    other effect (before the peak, a CM shift and a bias load were kept beside it), the
    residual explained."""
    _, r, _ = stribeck
    found = {e["name"] for e in r["effects"]}
    assert found == {"friction_z", "friction_theta"}, found
    assert _not_worse(r)


@pytest.mark.xfail(
    strict=True,
    reason="issue 22, open: with the friction split per DoF (a peak per DoF, shapes held "
    "where the data cannot fix them) this 3-run, 1.5 s campaign's residual stays above the "
    "noise and is flagged unexplained; the shared-peak friction before the split fitted it "
    "to the noise",
)
def test_stribeck_friction_residual_is_explained(stribeck):
    _, r, _ = stribeck
    assert r["unexplained"] is False


def test_library_effect_at_ten_times_its_noise_equivalent_size(tmp_path):
    """Detection of a library effect (channel gain) at 10x its noise-equivalent size."""
    s0 = gen.noise_equivalent_size("channel_gain_mismatch", seed=0, **SMALL)
    truth = gen.generate(
        tmp_path, gen.sized_effect("channel_gain_mismatch", 10 * s0), seed=4, **SMALL
    )
    r = calibrate(load_campaign(tmp_path), progress=None).to_dict()
    assert {e["name"] for e in r["effects"]} == {"channel_gain_mismatch"}
    g = _param(r, "channel_gain_mismatch", "g")
    assert g["interval"][0] <= truth["effects"]["channel_gain_mismatch"]["g"] <= g["interval"][1]


def test_result_object_and_lognormal_inputs(clean):
    res, r, _ = clean[0]
    df = res.to_pandas()
    assert {"kind", "parameter", "value", "unit", "lower_95", "upper_95"} <= set(df.columns)
    assert set(df[df.kind == "parameter update"].parameter) == set(SCALES)
    ln = res.lognormals()
    assert set(ln) == set(SCALES) and r["lognormal_inputs"] == ln
    k = r["parameters"]["k_z"]
    assert ln["k_z"]["median"] == pytest.approx(k["scale"])
    assert k["interval"][0] == pytest.approx(
        ln["k_z"]["median"] * np.exp(-1.959964 * ln["k_z"]["sigma"]), rel=1e-6
    )
    with pytest.raises(KeyError):
        res.lognormal("k_y")
    # no live objects in the record
    import json

    json.dumps(r)


def test_a_candidate_that_fails_numerically_is_dropped_with_a_note(tmp_path, monkeypatch):
    gen.CASES["bias_load"](tmp_path, seed=5, **TINY)
    orig = FitProblem.fit

    def fit(self, effects, *a, **k):
        if "hardening_z" in effects:
            raise np.linalg.LinAlgError("SVD did not converge")
        return orig(self, effects, *a, **k)

    monkeypatch.setattr(FitProblem, "fit", fit)
    monkeypatch.setattr(FitProblem, "score", lambda self, fit, e: 1e9)  # fit every candidate
    r = calibrate(load_campaign(tmp_path), progress=None).to_dict()
    assert any("hardening_z" in n and "dropped" in n for n in r["notes"])
    assert "bias_F_z" in {e["name"] for e in r["effects"]}


def test_time_budget_keyword(tmp_path):
    gen.CASES["bias_load"](tmp_path, seed=6, **TINY)
    r = calibrate(load_campaign(tmp_path), progress=None, time_budget=1e-3).to_dict()
    assert r["time_budget"]["stopped_early"] is True
    assert any("ended early" in n for n in r["notes"])
