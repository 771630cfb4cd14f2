"""UQ: Sobol on a known answer, MC against an analytic probability, backends."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats

from optimise import Problem, StudyError, parse_study
from uq import evaluate as E
from uq.analyze import robustness as rob
from uq.analyze import sobol as sob
from uq.inputs import UncertainInputs
from uq.parallel import map_chunks
from uq.sample import montecarlo
from uq.sample import sobol as sobol_sample

ROOT = Path(__file__).resolve().parents[2]


def ishigami(U, a=7.0, b=0.1):
    x = -np.pi + 2 * np.pi * U
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def test_sobol_ishigami_within_bootstrap_interval():
    # analytic indices of the Ishigami function (a = 7, b = 0.1)
    a, b = 7.0, 0.1
    V = a**2 / 8 + b * np.pi**4 / 5 + b**2 * np.pi**8 / 18 + 0.5
    V1 = 0.5 * (1 + b * np.pi**4 / 5) ** 2
    V2 = a**2 / 8
    V13 = b**2 * np.pi**8 * (1 / 18 - 1 / 50)
    S1 = np.array([V1, V2, 0.0]) / V
    ST = np.array([V1 + V13, V2, V13]) / V
    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[0, 1]] * 3}
    U = sobol_sample.sample(problem, 1 << 13, seed=3)
    r = sob.analyze(problem, {"y": ishigami(U)}, 1 << 13, bootstrap=200, seed=3)
    d = r.indices["y"]
    assert np.all(np.abs(d["S1"] - S1) <= d["S1_conf"]), (d["S1"], S1, d["S1_conf"])
    assert np.all(np.abs(d["ST"] - ST) <= d["ST_conf"]), (d["ST"], ST, d["ST_conf"])
    assert set(r.to_pandas().columns) >= {"output", "input", "S1", "S1_conf", "ST", "ST_conf"}


def test_sobol_convergence_report():
    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[0, 1]] * 3}
    rs = []
    for n in (256, 512):
        U = sobol_sample.sample(problem, n, seed=1)
        rs.append(sob.analyze(problem, {"y": ishigami(U)}, n, bootstrap=20, seed=1))
    c = sob.convergence(rs[0], rs[1], tol=1e-6)
    assert c["max_change"] > 1e-6 and not c["converged"]  # "not converged" is reported
    assert sob.convergence(rs[0], rs[1], tol=1.0)["converged"]


def _study(**unc):
    d = yaml.safe_load((ROOT / "studies" / "sroc.yaml").read_text())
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
    s = _study(velocity_z={"dist": "normal", "mean": "16 mm/s", "std": "4 mm/s"})
    p = Problem(s)
    inputs = UncertainInputs(s)
    x = np.array(list(p.describe(s.baseline().to_array())["design_si"].values()))
    z_at_unit = p.evaluate(x[None]).result.axial_deflection[0] / s.docking.velocity[2]
    v_star = s.constraints.axial_stroke / z_at_unit
    exact = stats.norm.sf(v_star, mu, sd)
    U = montecarlo.sample(inputs.dim, 200_000, seed=5)
    Y = E.outputs_under_inputs(p, inputs, x, U)
    res = rob.analyze({"baseline": Y})
    v = res["designs"]["baseline"]["violation"]["axial"]
    lo, hi = v["interval"]
    assert 0.01 < exact < 0.5
    assert lo <= exact <= hi, (exact, v)


def test_wilson_interval():
    lo, hi = rob.wilson_interval(50, 1000)
    assert lo < 0.05 < hi and hi - lo < 0.03
    assert rob.wilson_interval(0, 100)[0] == pytest.approx(0.0, abs=1e-15)


def _sobol_with(backend, workers=2):
    s = _study(
        mass={"dist": "normal", "std": "1 kg"},
        k_z={"dist": "lognormal", "sigma": 0.08},
        cm_x={"dist": "normal", "std": "5 mm"},
    )
    p = Problem(s)
    inputs = UncertainInputs(s)
    x = s.baseline().to_array()
    U = sobol_sample.sample(inputs.salib_problem(), 512, seed=2)
    parts = map_chunks(
        E.outputs_under_inputs,
        [U],
        extra=(p, inputs, x),
        chunk=700,
        backend_name=backend,
        workers=workers,
    )
    Y = E.concat(parts)
    return sob.analyze(
        inputs.salib_problem(),
        {k: Y[k] for k in ("F_z_hat", "T_y_hat", "f_1")},
        512,
        bootstrap=50,
        seed=2,
    ), Y


def test_backends_give_identical_results():
    ref, Yref = _sobol_with("sequential")
    for name, w in (("loky", 2), ("loky", 1), ("dask", 2)):
        r, Y = _sobol_with(name, w)
        for k in Yref:
            assert np.array_equal(Y[k], Yref[k]), (name, w, k)
        for out in ref.indices:
            for key in ("S1", "ST", "S1_conf", "ST_conf"):
                assert np.array_equal(r.indices[out][key], ref.indices[out][key]), (name, out, key)


def test_unknown_backend_engine_message():
    with pytest.raises(RuntimeError, match="pip install"):
        import importlib.util

        from uq.parallel import backend

        if importlib.util.find_spec("ray") is not None:
            pytest.skip("ray is installed here")
        with backend("ray", 1):
            pass


@pytest.mark.parametrize(
    "inputs,key,text",
    [
        ({"mas": {"dist": "normal", "std": 1}}, "uncertainty.inputs.mas", "did you mean 'mass'"),
        (
            {"mass": {"dist": "normal", "std": "1 mm"}},
            "uncertainty.inputs.mass.std",
            "not convertible",
        ),
        ({"mass": {"dist": "normal", "std": 15}}, "uncertainty.inputs.mass", "must stay > 0"),
        (
            {"mass": {"dist": "uniform", "low": 22, "high": 18}},
            "uncertainty.inputs.mass",
            "low < high",
        ),
        ({"k_x": {"dist": "lognormal"}}, "uncertainty.inputs.k_x.sigma", "required"),
        ({"mass": {"dist": "gamma", "std": 1}}, "uncertainty.inputs.mass.dist", "normal"),
        ({"mass": {"dist": "normal", "sd": 1}}, "uncertainty.inputs.mass.sd", "did you mean 'std'"),
    ],
)
def test_bad_uncertainty_section(inputs, key, text):
    d = yaml.safe_load((ROOT / "studies" / "sroc.yaml").read_text())
    d["uncertainty"]["inputs"] = inputs
    with pytest.raises(StudyError) as e:
        parse_study(d, "u.yaml")
    assert e.value.key == key, str(e.value)
    assert text in str(e.value)


def test_base_samples_power_of_two():
    d = yaml.safe_load((ROOT / "studies" / "sroc.yaml").read_text())
    d["uncertainty"]["sensitivity"]["base_samples"] = 1000
    with pytest.raises(StudyError, match="power of two"):
        parse_study(d, "u.yaml")


@pytest.mark.parametrize("step", ["sensitivity", "robustness"])
def test_single_steps_through_the_command_line(tmp_path, step):
    import json
    import subprocess
    import sys

    d = yaml.safe_load((ROOT / "studies" / "sroc.yaml").read_text())
    d["uncertainty"]["sensitivity"] |= {"base_samples": 64, "bootstrap": 20, "design_space": False}
    d["uncertainty"]["robustness"]["samples"] = 2000
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(d))
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "optimise",
            step,
            str(f),
            "--out",
            str(tmp_path),
            "--design",
            "prototype",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    out = json.loads((tmp_path / f"{step}.json").read_text())
    if step == "sensitivity":
        idx = out["inputs"]["prototype"]["indices"]
        assert set(idx) >= {"F_z_hat", "T_y_hat"} and len(idx["F_z_hat"]["ST"]) == 12
    else:
        assert out["designs"]["prototype"]["samples"] == 2000
    # a study without an uncertainty section: clear error, exit 2
    d.pop("uncertainty")
    f.write_text(yaml.safe_dump(d))
    p = subprocess.run(
        [sys.executable, "-m", "optimise", step, str(f)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert p.returncode == 2 and "uncertainty" in p.stderr and "Traceback" not in p.stderr
