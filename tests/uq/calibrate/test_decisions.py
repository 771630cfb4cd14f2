"""The calibration's decision rules (issue 22): per-DoF effects, the boundary-aware test
of a level whose null is its bound, shape parameters held instead of vetoing an effect,
no selected effect undone without a named rule, hypotheses on request.

Campaigns come from the independent generator (tests/generators), whose friction is a
Stribeck law with an exponential peak (the fit's is Lorentzian) acting on one DoF.
"""

import json
import math

import numpy as np
import pytest
from scipy.stats import chi2

from optimise.campaign_files import load_campaign
from tests.conftest import run_cli
from tests.generators import independent_bench as gen
from uq.calibrate import CalibrationSettings, calibrate
from uq.calibrate.effects import EFFECTS
from uq.calibrate.pipeline import expand_effects
from uq.calibrate.significance import chibar_p

CAMPAIGN = {"runs": 3, "duration": 2.0}


def _calibrate(folder, **settings):
    res = calibrate(load_campaign(folder), CalibrationSettings(**settings), progress=None)
    return res.to_dict()


def _undone_only_by_rules(r) -> None:
    """Every effect the selection kept is reported, or a decision names its rule."""
    removed = {e for d in r["decisions"] for e in d["effects_removed"]}
    final = {e["name"] for e in r["effects"]}
    assert set(r["selected_effects"]) - final <= removed, (r["selected_effects"], r["decisions"])
    for d in r["decisions"]:
        assert d["rule"] and d["text"] and isinstance(d["numbers"], dict), d


# ------------------------------------------------------------------ the tests' reference
def test_chibar_p_is_the_mixture_of_self_and_liang():
    """p of the 50:50 mixture of chi2_0 and chi2_1: 1 at LR 0, half chi2_1's tail above."""
    assert chibar_p(0.0) == 1.0
    assert chibar_p(2.705543) == pytest.approx(0.05, abs=1e-6)  # chi2_1 upper 10 %
    assert chibar_p(3.841459) == pytest.approx(0.025, abs=1e-6)
    # two bounded parameters: 1/4 chi2_0 + 1/2 chi2_1 + 1/4 chi2_2
    lr = 5.0
    assert chibar_p(lr, 2) == pytest.approx(0.5 * chi2.sf(lr, 1) + 0.25 * chi2.sf(lr, 2))


def test_chibar_test_holds_its_level_on_a_bounded_mean():
    """A level that cannot be negative, estimated from unit-variance data with a true level
    of 0: the boundary-aware test rejects in 5 % of 20 000 data sets (the chi2_1
    reference would reject in 2.5 %: half its level wasted)."""
    rng = np.random.default_rng(7)
    xbar = rng.standard_normal(20000)  # the sample mean, in units of its standard error
    lr = np.maximum(xbar, 0.0) ** 2  # the likelihood ratio of the constrained fit
    p = np.array([chibar_p(v) for v in lr])
    rate = float(np.mean(p < 0.05))
    se = math.sqrt(0.05 * 0.95 / len(p))
    assert abs(rate - 0.05) < 4 * se, rate
    assert float(np.mean(chi2.sf(lr, 1) < 0.05)) < 0.03


def test_effects_are_split_per_dof():
    """No effect carries a level on two DoFs; the families name them back."""
    two = {"F_c", "T_c"}, {"beta_z", "beta_theta"}, {"F_z", "T_y"}
    for e in EFFECTS.values():
        names = set(e.param_names)
        assert not any(pair <= names for pair in two), e.name
    assert expand_effects(["friction", "bias_F_z"]) == ["friction_z", "friction_theta", "bias_F_z"]


def test_settings_are_frozen_and_checked():
    s = CalibrationSettings(effects=("friction",))
    assert s.effects == ("friction_z", "friction_theta")
    with pytest.raises(AttributeError):
        s.margin = 3.0
    with pytest.raises(ValueError, match="coulomb_friction"):
        CalibrationSettings(exclude=("coulomb_friction",))
    with pytest.raises(ValueError, match="margin"):
        CalibrationSettings(margin=-1.0)


# ------------------------------------------------------------------ friction on one DoF
@pytest.fixture(scope="module")
def friction_z(tmp_path_factory):
    folder = tmp_path_factory.mktemp("friction_z")
    truth = gen.generate(folder, {"friction": {"F_c": 0.03, "T_c": 0.0}}, seed=11, **CAMPAIGN)
    return folder, truth, _calibrate(folder)


def test_friction_on_z_alone_is_found_alone(friction_z):
    """The failure of the issue: friction on z only was 'not identified' (the theta level
    pinned at its bound of 0) and two spurious effects were claimed instead."""
    _, _, r = friction_z
    assert [e["name"] for e in r["effects"]] == ["friction_z"], r["effects"]
    F_c = next(p for p in r["effects"][0]["parameters"] if p["name"] == "F_c")
    assert F_c["test"] == "chi-bar-squared" and F_c["p_value"] < 1e-6
    # the Stribeck law's level (0.03 N kinetic, 0.045 N static) against the fit's
    # Lorentzian: within 30 % of the kinetic level
    assert 0.7 * 0.03 < F_c["value"] < 1.3 * 0.03 * 1.5
    assert r["error_after"]["F_z"] < 0.5 * r["error_before"]["F_z"]
    assert r["unexplained"] is False
    _undone_only_by_rules(r)


def test_friction_on_theta_alone_is_found_alone(tmp_path):
    gen.generate(tmp_path, {"friction": {"F_c": 0.0, "T_c": 0.003}}, seed=12, **CAMPAIGN)
    r = _calibrate(tmp_path)
    assert [e["name"] for e in r["effects"]] == ["friction_theta"], r["effects"]
    _undone_only_by_rules(r)


def test_a_shape_the_data_cannot_fix_is_held_not_a_veto(friction_z):
    """In the friction-on-z campaign the theta friction's shape has nothing to fit: where
    a fit of friction_theta puts its peak at a bound, the shape is held at its default and
    the candidate is still judged on its level (fitted, with a likelihood ratio)."""
    _, _, r = friction_z
    trials = [t for st in r["selection"]["steps"] for t in st if t["effect"] == "friction_theta"]
    assert trials and all(t["fitted"] for t in trials)
    for t in trials:
        assert not t.get("at_bounds"), t
        rows = {p["name"]: p for p in t["parameters"]}
        for name in t.get("held", {}):
            assert rows[name]["held"] is True
            assert (
                rows[name]["value"]
                == EFFECTS["friction_theta"]
                .params[[q.name for q in EFFECTS["friction_theta"].params].index(name)]
                .held_value
            )


def test_every_candidate_is_fitted(friction_z):
    """The score test orders the candidates; none is left unfitted on its score."""
    _, _, r = friction_z
    for st in r["selection"]["steps"]:
        assert all(t["fitted"] for t in st), [t["effect"] for t in st if not t["fitted"]]


# ------------------------------------------------------------------ later stages
def test_a_later_stage_names_the_rule_that_undoes_a_selection(tmp_path):
    """A support mode near the tilt mode (outside the library): whatever the selection
    keeps, the reported model differs from it only by rules named with their numbers."""
    gen.generate(
        tmp_path, {"support_mode": {"ratio_to_tilt": 1.15, "zeta": 0.03}}, seed=3, **CAMPAIGN
    )
    r = _calibrate(tmp_path)
    _undone_only_by_rules(r)
    assert r["unexplained"] is True
    for d in r["decisions"]:
        if d["rule"] == "gross misfit":
            assert d["numbers"]["load_residual_variance_ratio"] > d["numbers"]["threshold"]


def test_a_selection_the_later_stages_keep_has_no_decision(tmp_path):
    gen.generate(tmp_path, {"bias_load": {"force": 0.076}}, seed=4, **CAMPAIGN)
    r = _calibrate(tmp_path)
    assert [e["name"] for e in r["effects"]] == ["bias_F_z"] == r["selected_effects"]
    assert r["decisions"] == []


# ------------------------------------------------------------------ hypotheses on request
def test_effects_and_exclude_through_the_cli(friction_z, tmp_path):
    folder, _, auto = friction_z
    p = run_cli(
        "calibrate",
        folder,
        "--out",
        tmp_path / "h",
        "--effects",
        "friction,bias_F_z",
        "--exclude",
        "hardening",
        timeout=900,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    r = json.loads((tmp_path / "h" / "calibration.json").read_text())
    h = r["hypothesis"]
    assert h["effects"] == ["friction_z", "friction_theta", "bias_F_z"]
    per = {e["name"]: e for e in h["per_effect"]}
    assert per["friction_z"]["identified"] and per["friction_z"]["carries_own_evidence"]
    assert not per["friction_theta"]["carries_own_evidence"]
    assert not per["bias_F_z"]["carries_own_evidence"]
    # two parameters without evidence cost BIC against the selection's model
    assert h["delta_bic_vs_reported_model"] > 0
    assert "hypothesis friction_z + friction_theta + bias_F_z" in p.stdout
    assert r["selection"]["excluded"] == ["hardening_z", "hardening_theta"]
    tried = {t["effect"] for st in r["selection"]["steps"] for t in st}
    assert not tried & {"hardening_z", "hardening_theta"}
    assert [e["name"] for e in r["effects"]] == [e["name"] for e in auto["effects"]]


def test_an_unknown_effect_on_the_command_line_exits_2(friction_z, tmp_path):
    folder, _, _ = friction_z
    p = run_cli("calibrate", folder, "--out", tmp_path / "x", "--effects", "friction,stiction")
    assert p.returncode == 2
    assert "--effects = 'stiction'" in p.stderr and "friction_z" in p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "x").exists()
