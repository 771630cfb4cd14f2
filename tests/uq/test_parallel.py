"""uq.parallel: chunked evaluation gives identical results on every backend."""

import numpy as np
import pytest

from optimise import Problem
from tests.uq.test_robustness import uq_study
from uq import evaluate as E
from uq.analyze import sobol as sob
from uq.parallel import backend, map_chunks
from uq.sample import saltelli as sobol_sample


def _sobol_with(name, workers=2):
    s = uq_study(
        mass={"dist": "normal", "std": "1 kg"},
        k_z={"dist": "lognormal", "sigma": 0.08},
        cm_x={"dist": "normal", "std": "5 mm"},
    )
    p = Problem(s)
    inputs = s.uncertain_inputs()
    x = s.baseline().to_array()
    U = sobol_sample.sample(inputs.salib_problem(), 512, seed=2)
    parts = map_chunks(
        E.outputs_under_inputs,
        [U],
        extra=(p.outputs, inputs, x),
        chunk=700,
        backend_name=name,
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


def test_unknown_backend_is_refused_by_name():
    with pytest.raises(ValueError, match="backend 'ray'; allowed: loky, sequential, dask"):
        with backend("ray", 1):
            pass
