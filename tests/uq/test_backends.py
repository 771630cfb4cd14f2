"""Every UQ step gives bit-identical results on every backend, on the rigid-body off-axis
SROC inputs (the CM uncertainty couples x, z and theta into one 3-DoF block): sequential,
loky with 2 worker processes, and Dask on a LocalCluster of 2 worker processes."""

import numpy as np
import pytest

from optimise import Problem, parse_study
from optimise.app import uq_steps as steps
from tests.conftest import study_dict

BACKENDS = [("loky", 2), ("dask", 2)]


@pytest.fixture(scope="module")
def problem():
    d = study_dict("sroc")
    u = d["uncertainty"]
    assert d["model"]["fidelity"] == "rigid-body" and "cm_x" in u["inputs"]
    u["sensitivity"] |= {"base_samples": 128, "bootstrap": 20, "design_space": True}
    u["robustness"]["samples"] = 3000
    u["robust"] |= {"samples": 32, "trials": 16, "check_samples": 64}
    u["backend"] |= {"chunk": 512}  # several chunks per step, so the workers really share it
    d["search"] |= {"trials": 16, "check_samples": 64}
    return Problem(parse_study(d, "sroc-backends.yaml"))


def _strip(d):
    """Drop the fields that legitimately differ between backends (timing, the backend)."""
    if isinstance(d, dict):
        return {k: _strip(v) for k, v in d.items() if k not in ("seconds", "backend")}
    if isinstance(d, list):
        return [_strip(v) for v in d]
    return d


def _steps(problem, name, tmp_path):
    designs = {"baseline": problem.study.baseline().to_array()}
    sens = steps.sensitivity(problem, designs, None, name, None)
    rob = steps.robustness(problem, designs, None, name, None)
    storage = f"sqlite:///{tmp_path / (name + '.db')}"
    rbo = steps.robust_optimum(problem, storage, progress=None, backend=name)
    return _strip(sens), _strip(rob), rbo


def test_every_step_is_identical_on_every_backend(problem, tmp_path):
    ref_sens, ref_rob, ref_rbo = _steps(problem, "sequential", tmp_path)
    for name, _ in BACKENDS:
        sens, rob, rbo = _steps(problem, name, tmp_path)
        assert sens == ref_sens, name
        assert rob == ref_rob, name
        assert np.array_equal(rbo.x, ref_rbo.x), name
        assert rbo.quantile_objective == ref_rbo.quantile_objective, name
