"""The main job says only what it computed (issue 25).

The problem's evaluation is a pure function of the designs and of the screen;
every report claim -- the optimality check, the design-space Sobol table, the
robustness probabilities, the capture step -- rests on values that were computed,
or says what it left out.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from optimise import families as fam
from optimise import parse_study
from optimise.app import uq_steps as steps
from optimise.optimality import OUTCOMES, optimality_check
from optimise.problem import Problem
from optimise.screen import SEARCH_MARGIN, Screen
from tests.conftest import study_dict


@pytest.fixture(scope="module")
def sroc():
    return Problem(parse_study(study_dict("sroc")))


def _designs(p: Problem, n: int, seed: int) -> np.ndarray:
    return p.space.to_design(np.random.default_rng(seed).uniform(size=(n, p.space.dim)))


def _same(a, b) -> None:
    np.testing.assert_array_equal(a.objective, b.objective)
    np.testing.assert_array_equal(a.constraints, b.constraints)
    np.testing.assert_array_equal(a.lower_bound, b.lower_bound)
    for k in a.status:
        np.testing.assert_array_equal(a.status[k], b.status[k])


@pytest.mark.parametrize(
    "screen",
    [
        Screen(2.5, SEARCH_MARGIN),  # the search's batches and the polish
        Screen(2.5, feasible_only=True, bound=True),  # the optimality check
    ],
    ids=["search", "check"],
)
def test_the_same_design_gets_the_same_answer_in_any_batch(screen):
    """Batches of 1, 7, 64 and 4096 designs give identical results under one screen, in any
    order and after any history: no incumbent, no batch-size rule, no memo order. The
    large batches hold the probe designs among repeats, other designs and invalid ones."""
    X = _designs(Problem(parse_study(study_dict("sroc"))), 40, 7)
    bad = X.copy()
    bad[:, 1] = bad[:, 0] + 1e-3  # d_i > d_e: not a design the model can evaluate
    results = {}
    for size in (1, 7, 64, 4096):
        p = Problem(parse_study(study_dict("sroc")))  # a fresh memo each time
        if size == 1:
            results[size] = _concat([p.evaluate(xi[None], screen) for xi in X])
            continue
        p.evaluate(_designs(p, 16, 99), screen)  # another history first
        big = np.concatenate([np.tile(np.r_[X, bad], (size // 80 + 1, 1))])[: max(size, 40)]
        rows = np.random.default_rng(size).permutation(len(big))
        big = big[rows]
        ev = (
            p.evaluate(big, screen)
            if size > 7
            else _concat([p.evaluate(big[i : i + 7], screen) for i in range(0, len(big), 7)])
        )
        first = [int(np.flatnonzero((big == xi).all(axis=1))[0]) for xi in X]
        results[size] = _take(ev, np.array(first))
        assert not ev.valid[(big[:, 1] >= big[:, 0])].any()
    for ev in results.values():
        _same(results[1], ev)
    # the policy skipped values and said so, for some designs; the rest were computed
    st = results[1].status["capture"]
    assert (st == fam.COMPUTED).any() and (st != fam.COMPUTED).any()
    assert np.isnan(results[1].constraints[st != fam.COMPUTED, 2]).all()


def _take(ev, idx):
    from optimise.problem import Evaluation

    return Evaluation(
        ev.x[idx],
        ev.objective[idx],
        ev.objectives[idx],
        ev.constraints[idx],
        None,
        ev.valid[idx],
        None if ev.tolerance is None else ev.tolerance[idx],
        ev.constraint_names,
        ev.lower_bound[idx],
        {k: v[idx] for k, v in ev.status.items()},
    )


def _concat(evs):
    from optimise.problem import Evaluation

    e0 = evs[0]
    cat = np.concatenate
    return Evaluation(
        cat([e.x for e in evs]),
        cat([e.objective for e in evs]),
        cat([e.objectives for e in evs]),
        cat([e.constraints for e in evs]),
        None,
        cat([e.valid for e in evs]),
        cat([e.tolerance for e in evs]),
        e0.constraint_names,
        cat([e.lower_bound for e in evs]),
        {k: cat([e.status[k] for e in evs]) for k in e0.status},
    )


def test_no_method_of_the_problem_writes_an_attribute(sroc):
    """Every attribute of the problem is set in its constructor: after evaluations under
    screens, overrides, surrogate parts, descriptions and tables, each attribute is the
    same object it was."""
    p = sroc
    before = {k: id(v) for k, v in vars(p).items()}
    X = _designs(p, 16, 3)
    p.evaluate(X)
    p.evaluate(X, Screen(0.5, SEARCH_MARGIN))
    p.evaluate(X, Screen(-math.inf, bound=True))
    ev = p.evaluate(X, parts={"contact": None, "capture": None})
    p.table(ev)
    p.describe(X[0])
    s = p.study
    ov = s.uncertain_inputs().overrides(s.uncertain_inputs().transform(np.full((4, 12), 0.3)))
    p.outputs(X[:1], ov)
    p.capture_outputs(X[:1], ov)
    assert {k: id(v) for k, v in vars(p).items()} == before


def test_the_certificate_evaluates_every_candidate_or_says_it_is_partial(sroc):
    """The optimality check: each sample ends in exactly one outcome; every candidate the
    bound does not rule out gets its objective computed; over a limit, it says partial and
    how many it skipped; "feasible" counts only samples shown feasible."""
    p = sroc
    n = 1 << 12
    inc = 0.7
    chk = optimality_check(p, p.space, n, 5, incumbent=inc)
    o = chk["outcomes"]
    assert set(o) == set(OUTCOMES) and sum(o.values()) == n == chk["samples"]
    assert chk["complete"] and o["skipped"] == 0
    c = chk["candidates"]
    assert c["by_bound"] > 0 and c["objective_computed"] == c["by_bound"]
    assert o["ruled_out_by_objective"] > 0  # some need the full contact part
    # recount from one evaluation of every sample under the check's own screen
    from scipy.stats import qmc

    U = qmc.Sobol(d=p.space.dim, scramble=True, seed=5).random(n)
    full = p.evaluate(p.space.to_design(U), Screen(inc, feasible_only=True, bound=True))
    c_ = full.constraints.copy()
    met = full.valid & np.all(np.where(np.isnan(c_), -np.inf, c_) <= 0, axis=1)
    lb = p.evaluate(p.space.to_design(U), Screen(-math.inf, bound=True)).lower_bound
    assert o["ruled_out_by_bound"] >= int((met & (lb > inc)).sum())  # tighter with a case
    out = met & (lb <= inc) & ~(full.objective <= inc)
    assert o["ruled_out_by_bound"] + o["ruled_out_by_objective"] == int(
        (met & (lb > inc)).sum() + out.sum()
    )
    better = met & (full.objective <= inc)
    assert o["infeasible"] + o["feasible"] + o["ruled_out_by_best_sample"] == int(better.sum())
    assert o["feasible"] <= int((full.feasible & better).sum())
    # a limit below the candidate count: partial, with the count, and the verdict says so
    part = optimality_check(p, p.space, n, 5, incumbent=inc, max_candidates=3)
    assert not part["complete"] and part["skipped"] == c["by_bound"] - 3
    assert sum(part["outcomes"].values()) == n


def test_the_check_verdict_and_sentence_say_partial_when_partial():
    from optimise.app.stages import check_sentence

    base = {
        "samples": 8,
        "outcomes": dict.fromkeys(OUTCOMES, 0) | {"infeasible_cheap": 5, "skipped": 3},
        "candidates": {"limits": {"max_candidates": 1, "max_constraint_evaluations": 1}},
        "best_x": None,
    }
    done = check_sentence(base | {"complete": True, "skipped": 0})
    assert "no sample is both feasible and at least as good as the optimum" in done
    partial = check_sentence(base | {"complete": False, "skipped": 3})
    assert "PARTIAL" in partial and "3 candidate(s) not determined" in partial
    assert "no sample is both feasible" not in partial.replace("no sample determined", "")


def test_the_design_space_sobol_reports_the_objective_and_the_capture_constraints():
    """No output is "constant" because it was not computed: the objective and the capture
    constraints are analysed (through surrogates whose held-out error is reported), every
    Sobol output is either analysed or listed as left out with its reason."""
    d = study_dict("sroc")
    u = d["uncertainty"]
    u["sensitivity"] |= {
        "base_samples": 64,
        "bootstrap": 10,
        "capture_surrogate": {"train": 24, "test": 8},
        "contact_surrogate": {"train": 48, "test": 16},
    }
    p = Problem(parse_study(d))
    res = steps.sensitivity(p, {}, None, "sequential", progress=None)
    ds = res["design_space"]
    for o in ("objective", "g_lateral", "g_angular"):
        assert o in ds["indices"] and o not in ds["constant"], o
        r = ds["routes"][o]
        assert r["route"].startswith("surrogate") and r["test"] > 0
        assert np.isfinite(r["rmse"]) and r["rmse"] <= r["max_abs"]
    assert ds["left_out"] == {}
    for o in ("F_z_hat", "T_y_hat", "f_1", "g_axial"):
        assert ds["routes"][o] == {"route": "computed"}


def test_the_inputs_sobol_lists_the_capture_constraints_as_left_out(sroc):
    d = study_dict("sroc")
    d["uncertainty"]["sensitivity"] |= {"base_samples": 64, "bootstrap": 10, "design_space": False}
    p = Problem(parse_study(d))
    res = steps.sensitivity(p, {"baseline": p.study.baseline().to_array()}, None, progress=None)
    r = res["inputs"]["baseline"]
    assert set(r["left_out"]) == {"g_lateral", "g_angular"}
    assert "g_lateral" not in r["constant"] and "g_lateral" not in r["indices"]
    assert "robustness" in r["left_out"]["g_lateral"]


def test_no_robustness_probability_rests_on_a_placeholder():
    """Every probability of robustness.json comes with the number of samples it was
    computed on; the capture constraints are computed on their subsample (never a -1
    standing in for a computed margin), and the capture is really tested (a budget far
    outside the drogue's reach is violated)."""
    d = study_dict("sroc")
    d["uncertainty"]["robustness"] |= {"samples": 400, "capture_samples": 24}
    p = Problem(parse_study(d))
    x = p.study.baseline().to_array()
    res = steps.robustness(p, {"baseline": x}, None, "sequential", progress=None)
    v = res["designs"]["baseline"]["violation"]
    assert {"lateral", "angular", "any_with_capture", "f_min", "axial", "any"} <= set(v)
    for name, w in v.items():
        assert w["samples"] > 0, name
        assert w["interval"][0] <= w["probability"] <= w["interval"][1]
    assert v["lateral"]["samples"] == 24 and v["any"]["samples"] == 400
    assert res["any_covers"] == ["f_min", "f_max", "axial", "annulus"]
    assert res["capture"]["computed"] is True
    # mutation: a budget beyond the drogue's 30 mm mouth is never captured
    d["constraints"]["misalignment"] |= {
        "approach_lateral": "40 mm",
        "approach_angular": "10 deg",
        "capture_lateral": "60 mm",
        "capture_angular": "20 deg",
    }
    d["objective"]["contact"]["weight"] = 0.0  # its corners would miss the drogue too
    q = Problem(parse_study(d))
    far = steps.robustness(q, {"baseline": x}, None, "sequential", progress=None)
    assert far["designs"]["baseline"]["violation"]["lateral"]["probability"] > 0.5
    # not computed is said, not filled in
    d["uncertainty"]["robustness"]["capture_samples"] = 0
    none = steps.robustness(Problem(parse_study(d)), {"b": x}, None, "sequential", progress=None)
    assert (
        none["capture"]["computed"] is False and "lateral" not in none["designs"]["b"]["violation"]
    )


def test_the_capture_test_under_the_inputs_is_the_tolerance_s_sign(sroc):
    """model.rectangle_captured at the budget agrees with the bisected tolerance (scale >= 1
    captured) away from the bisection step, for the nominal chaser."""
    p = sroc
    X = _designs(p, 24, 11)
    tol = p.tolerance(X)[:, 0]
    ov = p.study.uncertain_inputs().overrides(
        p.study.uncertain_inputs().transform(np.full((1, 12), 0.5))
    )
    got = np.array([p.capture_outputs(xi[None], ov)["violated_lateral"][0] for xi in X])
    far = np.abs(tol - 1.0) > 2 * p.capture_tolerance.resolution
    assert ((got[far] > 0) == (tol[far] < 1.0)).all()


def test_the_list_study_is_one_vectorised_evaluation_with_the_per_design_rows():
    """``evaluate --designs``: describe_many over 50 designs gives, row for row, what
    describe gives one design at a time in a fresh problem (no memo shared); without the
    capture tolerance its constraints are NaN and feasibility is left undetermined."""
    import json

    X = _designs(Problem(parse_study(study_dict("sroc"))), 50, 21)
    many = Problem(parse_study(study_dict("sroc"))).describe_many(X)
    one_p = Problem(parse_study(study_dict("sroc")))
    one = [one_p.describe(x) for x in X]

    def same(a, b):
        return json.dumps(a, sort_keys=True, default=float) == json.dumps(
            b, sort_keys=True, default=float
        )

    assert all(same(a, b) for a, b in zip(many, one, strict=True))
    quick = Problem(parse_study(study_dict("sroc"))).describe_many(X[:5], capture=False)
    for q, a in zip(quick, many, strict=False):
        assert q["feasible"] is None and math.isnan(q["constraints"]["lateral"]["g"])
        assert "misalignment_tolerance" not in q and q["objective"] == a["objective"]
