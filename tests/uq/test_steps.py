"""uq.steps: Sobol with its convergence check and paired Monte Carlo, on a model function."""

import json

import numpy as np
import pytest
import yaml
from scipy import stats

import model
from tests.conftest import run_cli, study_dict
from uq import Backend, Nominal, UncertainInput, UncertainInputs, evaluate, montecarlo, sobol


def linear_model(x, overrides):
    """y = 2 m + v_z: a model function whose indices are known."""
    m = overrides.mass.mass
    vz = overrides.conditions.velocity[:, 2]
    y = 2.0 * m + vz
    return {"y": y, "g_y": y - 6.0, "feasible": y <= 6.0}


INPUTS = UncertainInputs(
    [
        UncertainInput("mass", stats.uniform(2, 1)),
        UncertainInput("velocity_z", stats.uniform(0, 1)),
    ],
    Nominal(model.MassProperties.bench_mockup(), model.Conditions.eq18(), 0.15),
)


def test_sobol_of_a_linear_model_function():
    r = sobol(
        evaluate.outputs_under_inputs,
        (linear_model, INPUTS, np.zeros(6)),
        INPUTS.salib_problem(),
        1024,
        backend=Backend("sequential", chunk=1000),
    )
    # Var(2 m) = 4/12, Var(v) = 1/12: S1 = (0.8, 0.2)
    np.testing.assert_allclose(r.indices.indices["y"]["S1"], [0.8, 0.2], atol=0.03)
    assert r.convergence["converged"] and r.to_pandas()["output"].unique().tolist() == ["y", "g_y"]


def test_montecarlo_probability_and_pairs():
    res = montecarlo(linear_model, INPUTS, {"a": np.zeros(6), "b": np.zeros(6)}, 20000, seed=1)
    p = res.designs["a"]["violation"]["any"]
    exact = 0.25  # P(2 m + v > 6), m ~ U(2, 3), v ~ U(0, 1): area 1/2 of 2
    assert p["interval"][0] <= exact <= p["interval"][1]
    assert res.paired["b - a"]["y"]["mean"] == 0.0
    assert json.loads(json.dumps(res.to_dict()))["inputs"] == ["mass", "velocity_z"]


@pytest.mark.parametrize("step", ["sensitivity", "robustness"])
def test_single_steps_through_the_command_line(tmp_path, step):
    d = study_dict("sroc")
    d["uncertainty"]["sensitivity"] |= {"base_samples": 64, "bootstrap": 20, "design_space": False}
    d["uncertainty"]["robustness"]["samples"] = 2000
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(d))
    p = run_cli(step, f, "--out", tmp_path, "--design", "prototype")
    assert p.returncode == 0, p.stderr
    out = json.loads((tmp_path / f"{step}.json").read_text())
    if step == "sensitivity":
        idx = out["inputs"]["prototype"]["indices"]
        assert set(idx) >= {"F_z_hat", "T_y_hat"} and len(idx["F_z_hat"]["ST"]) == 12
    else:
        assert out["designs"]["prototype"]["samples"] == 2000
    assert (tmp_path / f"{step}.csv").read_text().count("\n") > 10  # the tidy table beside it
    # a study without an uncertainty section: clear error, exit 2
    d.pop("uncertainty")
    f.write_text(yaml.safe_dump(d))
    p = run_cli(step, f)
    assert p.returncode == 2 and "uncertainty" in p.stderr and "Traceback" not in p.stderr
