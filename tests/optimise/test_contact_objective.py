"""Contact-phase loads in the objective (``objective.contact``) and P(capture) as a
constraint of the robust optimum (``uq.capture.CaptureConstraint``)."""

import numpy as np
import pytest
import yaml
from scipy import stats

import model
import uq
from optimise import StudyError, parse_study
from optimise import families as fam
from optimise.app import uq_steps as steps
from optimise.problem import CONTACT_CASES, Problem
from optimise.screen import Screen
from tests.conftest import run_cli, study_dict
from uq.capture import CaptureConstraint, capture_probability, captured_counts, sample_approach


@pytest.fixture(scope="module")
def sroc():
    return Problem(parse_study(study_dict("sroc")))


@pytest.fixture(scope="module")
def sroc_post_only():
    d = study_dict("sroc")
    d["objective"]["contact"]["weight"] = 0.0
    return Problem(parse_study(d))


def test_studies_use_the_contact_loads():
    for name in ("sroc", "lab"):
        s = parse_study(study_dict(name))
        assert s.objective.contact.weight == 0.5
        assert s.objective.contact.rtol == 1e-7 and s.objective.contact.t_max == 2.0


@pytest.mark.parametrize("value", [1.0, -0.1, 2])
def test_contact_weight_outside_range_is_refused(value):
    d = study_dict("sroc")
    d["objective"]["contact"]["weight"] = value
    with pytest.raises(StudyError) as e:
        parse_study(d, "sroc.yaml")
    assert "objective.contact.weight" in str(e.value)


def test_search_samples_above_samples_is_refused():
    d = study_dict("sroc")
    d["constraints"]["capture"]["samples"] = 100
    with pytest.raises(StudyError) as e:
        parse_study(d, "sroc.yaml")
    assert "constraints.capture.search_samples" in str(e.value) and "<= " in str(e.value)


def test_contact_weight_without_a_budget_exits_2_naming_the_key(tmp_path):
    d = study_dict("sroc")
    d["constraints"]["misalignment"]["approach_lateral"] = 0
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    p = run_cli("validate", f)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "objective.contact.weight" in p.stderr and "approach_lateral" in p.stderr


def test_objective_is_the_stated_blend_of_post_latch_and_contact(sroc, sroc_post_only):
    p = sroc
    x0 = p.study.baseline().to_array()
    x = p.space.to_design(np.array([[0.2, 0.7, 0.5, 0.9, 0.5, 0.1][: p.space.dim]]))[0]
    # the contact part, written out: mean over the budget corners of F_zi / v_i
    m = p.study.constraints.misalignment
    a = np.array([c[0] for c in CONTACT_CASES]) * m.approach_lateral
    b = np.array([c[1] for c in CONTACT_CASES]) * m.approach_angular

    def contact(xd):
        r = model.capture(
            model.stiffness(xd),
            p.mass,
            model.Approach(a, b, np.zeros(2), np.full(2, 0.010), np.zeros(2)),
            p.interface,
            thrust=0.1,
            loss_factor=0.15,
            rtol=1e-7,
            t_max=2.0,
            post_latch=False,
        )
        return np.array(
            [r.normalised_first_peak("F_z").mean(), r.normalised_first_peak("T_y").mean()]
        )

    c0, c1 = contact(x0), contact(x)
    assert p.ref_contact == pytest.approx(c0, rel=1e-12)
    ev = p.evaluate(np.vstack([x0, x]))
    post = sroc_post_only.evaluate(np.vstack([x0, x])).objectives
    want = 0.5 * post[1] + 0.5 * c1 / c0
    assert ev.objectives[1] == pytest.approx(want, rel=1e-12)
    assert ev.objective[0] == pytest.approx(1.0, rel=1e-12)
    assert ev.objective[1] == pytest.approx(want.mean(), rel=1e-12)
    # mutation: the contact part is not the post-latch one (else the key would do nothing)
    assert np.max(np.abs(c1 / c0 - post[1])) > 0.01, (c1 / c0, post[1])
    # the initial peak comes first: it never exceeds the contact phase's maximum
    r = model.capture(
        model.stiffness(x),
        p.mass,
        model.Approach(a, b, 0.0, 0.010, 0.0),
        p.interface,
        thrust=0.1,
        rtol=1e-7,
        t_max=2.0,
        post_latch=False,
    )
    assert np.all(r.first_peak("F_z") <= r.peak("F_z") + 1e-12)


def test_contact_loads_are_one_vectorised_call_per_batch(monkeypatch):
    p = Problem(parse_study(study_dict("sroc")))
    X = p.space.to_design(np.random.default_rng(4).uniform(size=(6, p.space.dim)))
    calls = []
    real = model.capture

    def counting(*a, **k):
        calls.append(len(a[2]))
        return real(*a, **k)

    monkeypatch.setattr(model, "capture", counting)
    v = p.contact_loads(X)
    assert calls == [6 * len(CONTACT_CASES)]  # every design and case in one call
    p.contact_loads._memo.clear()
    each = np.array([p.contact_loads(xi[None])[0] for xi in X])
    assert len(calls) == 7
    assert v == pytest.approx(each, rel=1e-12)


def test_the_check_screen_computes_the_contact_part_where_the_bound_passes(sroc_post_only):
    p = Problem(parse_study(study_dict("sroc")))
    X = p.space.to_design(np.random.default_rng(5).uniform(size=(400, p.space.dim)))
    screen = Screen(1.0, feasible_only=True, bound=True, constraints=False)
    ev = p.evaluate(X, screen)
    done = np.isfinite(ev.objective)
    st = ev.status["contact"]
    assert ((st == fam.COMPUTED) == done).all() and 0 < done.sum() < len(X)
    assert not ev.feasible[~done].any() and np.isnan(ev.constraints[~done & ev.valid, 2]).all()
    # the ones computed are exactly the otherwise-feasible designs whose bound
    # 0.5 x post-latch passes the screen; the others say why they were skipped
    q = sroc_post_only.evaluate(X)
    others = q.valid & np.all(q.constraints[:, [0, 1, 4, 5]] <= 0, axis=1)
    lb = 0.5 * q.objective
    cand = others & (lb <= 1.0)
    assert not (done & ~cand).any()
    assert (st[q.valid & ~others] == fam.SKIPPED_INFEASIBLE).all()
    assert (st[others & (lb > 1.0)] == fam.SKIPPED_BOUND).all()
    np.testing.assert_allclose(ev.lower_bound[others & (lb > 1.0)], lb[others & (lb > 1.0)])
    # a candidate left out was ruled out by its first approach case: a bound above the
    # screen, and the full objective (both cases) is indeed above it
    first = cand & ~done
    assert first.any() and (st[first] == fam.SKIPPED_BOUND).all()
    assert (ev.lower_bound[first] > 1.0).all()
    assert (p.evaluate(X[first]).objective >= ev.lower_bound[first] - 1e-12).all()
    np.testing.assert_array_equal(ev.lower_bound[done], ev.objective[done])
    # the capture part was asked for none (constraints=False)
    assert (ev.status["capture"][ev.valid] == fam.NOT_EVALUATED).all()
    # without the contact part (a surrogate's place): NaN objective, status not evaluated
    e2 = p.evaluate(X[:4], parts={"contact": None})
    assert np.isnan(e2.objective[e2.valid]).all()
    assert (e2.status["contact"][e2.valid] == fam.NOT_EVALUATED).all()


def test_stop_at_second_contact_keeps_the_initial_peaks():
    a = model.Approach(
        np.array([0.0102, 0.0052, 0.015]),
        np.deg2rad([4.1, -2.7, 0.0]),
        0.0,
        np.array([0.02, 0.02, 0.03]),
        0.0,
    )
    full = model.capture("rigid", None, a, post_latch=False)
    stop = model.capture("rigid", None, a, post_latch=False, stop_at_second_contact=True)
    assert (full.n_contacts >= 2).all()
    assert set(stop.outcome) == {"stopped"} and not stop.captured.any()
    for L in ("F_z", "T_y"):
        assert stop.first_peak(L) == pytest.approx(full.first_peak(L), rel=1e-12)
    assert (stop.n_steps < full.n_steps).all()


# ---------------------------------------------------------------------------
# P(capture) in the robust optimum

MASS = model.MassProperties.bench_mockup()
IFACE = model.Interface.bench()


def _disp(lateral):
    return {
        "lateral": lateral,
        "tilt": stats.norm(0.0, np.deg2rad(1.0)),
        "lateral_velocity": 0.0,
        "axial_velocity": 0.012,
        "tilt_rate": 0.0,
    }


def test_counts_are_the_single_design_probability_on_common_numbers():
    X = np.vstack(
        [model.JointDesign.nominal().to_array(), model.JointDesign.prototype().to_array()]
    )
    disp = _disp(stats.uniform(-0.045, 0.090))
    a = sample_approach(disp, 48, 3)
    c = captured_counts(X, MASS, IFACE, a)
    for i in range(2):
        p = capture_probability(X[i], MASS, IFACE, disp, 48, seed=3)
        assert c[i] == p.captured
    assert 0 < c.min() and c.max() < 48  # the +-45 mm spread reaches outside the mouth


def test_capture_constraint_g_wilson_and_a_mutation():
    x = model.JointDesign.nominal().to_array()
    ok = CaptureConstraint(MASS, IFACE, _disp(stats.norm(0, 0.003)), 64, 0.9, seed=1)
    bad = CaptureConstraint(MASS, IFACE, _disp(stats.uniform(0.028, 0.02)), 64, 0.9, seed=1)
    assert ok.g(x[None])[0] == pytest.approx((0.9 - 1.0) / 0.9)
    assert bad.g(x[None])[0] > 0  # offsets beyond the mouth: the constraint is violated
    d = ok.describe(x)
    assert d["probability"] == 1.0 and d["interval"][0] < 1.0 == d["interval"][1]
    assert d["meets_min_probability"] and not d["binds"] and d["margin_samples"] == 6
    n = ok.evaluations
    ok.g(x[None])
    assert ok.evaluations == n  # memoised
    # the search may use the first samples only; the report counts all of them
    half = CaptureConstraint(
        MASS, IFACE, _disp(stats.uniform(-0.045, 0.09)), 64, 0.9, seed=1, search_samples=32
    )
    full = CaptureConstraint(MASS, IFACE, _disp(stats.uniform(-0.045, 0.09)), 64, 0.9, seed=1)
    dh, df = half.describe(x), full.describe(x)
    assert dh["captured"] == df["captured"] and dh["search_samples"] == 32
    first = captured_counts(x[None], MASS, IFACE, {k: v[:32] for k, v in half.approach.items()})
    assert half.g(x[None])[0] == pytest.approx((0.9 - first[0] / 32) / 0.9)


def _robust(study_name, capture, monkeypatch=None):
    p = Problem(parse_study(study_dict(study_name)))
    s = p.study
    cfg = s.uncertainty.robust
    rp = uq.RobustProblem(
        p.evaluate_samples,
        s.uncertain_inputs(),
        32,
        cfg.quantile,
        0.2,
        1,
        p.space,
        p.settings,
        capture=capture,
    )
    return p, rp


def test_robust_problem_gains_the_capture_constraint():
    cap = CaptureConstraint(MASS, IFACE, _disp(stats.uniform(0.028, 0.02)), 32, 0.9, seed=1)
    p, rp = _robust("sroc", cap)
    assert rp.constraint_names == ("robust_feasibility", "capture_probability")
    X = p.space.to_design(np.random.default_rng(2).uniform(size=(4, p.space.dim)))
    ev = rp.evaluate(X, Screen())
    assert ev.constraints.shape == (4, 2)
    # under a screen with no incumbent yet every robust-feasible design gets P(capture)
    # (computed, and violated); the others are skipped and say why
    ok = ev.constraints[:, 0] <= 0
    assert ok.any() and np.all(ev.constraints[ok, 1] > 0) and not ev.feasible.any()
    assert np.isnan(ev.constraints[~ok, 1]).all()
    assert (ev.status["capture"][~ok] == 2).all() and (ev.status["capture"][ok] == 0).all()
    assert cap.evaluations == ok.sum()
    # without a screen every valid design gets it
    full = rp.evaluate(X)
    assert np.isfinite(full.constraints[:, 1]).all()
    _, rp0 = _robust("sroc", None)
    assert rp0.constraint_names == ("robust_feasibility",)
    assert rp0.evaluate(X).constraints.shape == (4, 1)


def test_robust_step_reports_p_capture_or_skips_explicitly(tmp_path):
    for name, has in (("sroc", True), ("sroc-noapproach", False)):
        d = study_dict("sroc")
        if not has:
            d["uncertainty"].pop("approach")
        d["uncertainty"]["robust"] |= {"samples": 32, "trials": 8, "check_samples": 0}
        d["search"]["polish"] = False
        d["constraints"]["capture"] |= {"samples": 50, "search_samples": 50}
        p = Problem(parse_study(d))
        r = steps.robust_optimum(p, f"sqlite:///{tmp_path / name}.db", progress=None)
        c = r.to_dict()["capture"]
        if has:
            lo, hi = c["interval"]
            assert lo <= c["probability"] <= hi and c["samples"] == 50
            assert c["constraint"] == "capture_probability"
        else:
            assert c["skipped"] and "uncertainty.approach" in c["reason"]
