"""uq.sample.montecarlo with its partner uq.analyze.robustness: against an analytic probability."""

import numpy as np
import pytest
from scipy import stats

from optimise import Problem, parse_study
from tests.conftest import study_dict
from uq import evaluate as E
from uq.analyze import robustness as rob
from uq.sample import montecarlo


def uq_study(**unc):
    """The sroc study at paper fidelity with the given uncertain inputs only."""
    d = study_dict("sroc")
    d["model"]["fidelity"] = "paper"
    d["uncertainty"] = {
        "inputs": unc,
        "robust": {"enabled": False},
        "backend": {"name": "sequential", "chunk": 4096},
    }
    return parse_study(d)


def test_violation_probability_matches_analytic():
    # paper fidelity, no constant load: the axial deflection peak is linear in the
    # closing speed, so P(axial > stroke) = P(v_z > v*) for a normal v_z
    mu, sd = 0.016, 0.004
    s = uq_study(velocity_z={"dist": "normal", "mean": "16 mm/s", "std": "4 mm/s"})
    p = Problem(s)
    inputs = s.uncertain_inputs()
    x = s.baseline().to_array()
    z_at_unit = p.evaluate(x[None]).result[0].axial_deflection / s.docking.velocity[2]
    v_star = s.constraints.axial_stroke / z_at_unit
    exact = stats.norm.sf(v_star, mu, sd)
    U = montecarlo.sample(inputs.dim, 200_000, seed=5)
    Y = E.outputs_under_inputs(p.outputs, inputs, x, U)
    res = rob.analyze({"baseline": Y})
    v = res.designs["baseline"]["violation"]["axial"]
    lo, hi = v["interval"]
    assert 0.01 < exact < 0.5
    assert lo <= exact <= hi, (exact, v)
    df = res.to_pandas()
    assert {"design", "output", "mean", "p95"} <= set(df.columns)
    assert res.to_dict()["designs"]["baseline"]["samples"] == 200_000


def test_wilson_interval():
    lo, hi = rob.wilson_interval(50, 1000)
    assert lo < 0.05 < hi and hi - lo < 0.03
    assert rob.wilson_interval(0, 100)[0] == pytest.approx(0.0, abs=1e-15)


def test_paired_differences_on_common_samples():
    rng = np.random.default_rng(0)
    y = rng.normal(size=1000)
    Y = {"a": {"F_z_hat": y, "feasible": y < 1}, "b": {"F_z_hat": y - 0.1, "feasible": y < 1}}
    res = rob.analyze(Y)
    d = res.paired["b - a"]["F_z_hat"]
    assert d["mean"] == pytest.approx(-0.1) and d["fraction_better"] == 1.0
    assert res.designs["a"]["violation"]["any"]["probability"] == pytest.approx(np.mean(y >= 1))


def test_violation_counts_are_exact_and_skip_only_what_was_not_computed():
    """P(violate) is the violated count over the samples where the constraint was computed
    (a NaN is a sample not computed, never a met one), for g values and 0/1 indicators."""
    g = np.array([0.5, -0.1, np.nan, 0.0, 2.0, np.nan, -3.0])  # 2 violated of 5 computed
    v = np.array([1.0, 0.0, 0.0, 1.0])
    y = {"out": np.arange(7.0), "g_a": g, "feasible": np.zeros(7, bool)}
    res = rob.analyze({"d": y})
    a = res.designs["d"]["violation"]["a"]
    assert a["probability"] == 2 / 5 and a["samples"] == 5
    assert tuple(a["interval"]) == rob.wilson_interval(2, 5)
    res2 = rob.analyze({"d": {"out": np.arange(4.0), "violated_b": v}})
    b = res2.designs["d"]["violation"]["b"]
    assert b["probability"] == 0.5 and b["samples"] == 4
    with pytest.raises(ValueError, match="computed on no sample"):
        rob.analyze({"d": {"out": np.arange(2.0), "g_c": np.full(2, np.nan)}})
