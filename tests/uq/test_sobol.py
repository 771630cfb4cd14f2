"""uq.sample.saltelli with its partner uq.analyze.sobol: Sobol indices on a known answer."""

import numpy as np
import pytest

from uq.analyze import sobol as sob
from uq.sample import saltelli as sobol_sample

PROBLEM = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[0, 1]] * 3}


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
    U = sobol_sample.sample(PROBLEM, 1 << 13, seed=3)
    r = sob.analyze(PROBLEM, {"y": ishigami(U)}, 1 << 13, bootstrap=200, seed=3)
    d = r.indices["y"]
    assert np.all(np.abs(d["S1"] - S1) <= d["S1_conf"]), (d["S1"], S1, d["S1_conf"])
    assert np.all(np.abs(d["ST"] - ST) <= d["ST_conf"]), (d["ST"], ST, d["ST_conf"])
    # and the intervals are narrow enough to mean something (measured at N = 2^13 over seeds
    # 0-4: S1_conf <= 0.023, ST_conf <= 0.032; a broken bootstrap would widen them)
    assert d["S1_conf"].max() <= 0.03 and d["ST_conf"].max() <= 0.04, (d["S1_conf"], d["ST_conf"])
    assert set(r.to_pandas().columns) >= {"output", "input", "S1", "S1_conf", "ST", "ST_conf"}


@pytest.mark.parametrize("seed", range(5))
def test_sobol_convergence_check_flags_a_too_small_n(seed):
    # Ishigami: max change of S1/ST from N to 2N is 0.036-0.127 at N = 64 and < 0.002 at
    # N = 4096 (seeds 0-4); with tol 0.02 the first must be "not converged", the second not.
    def at(n):
        U = sobol_sample.sample(PROBLEM, n, seed=seed)
        return sob.analyze(PROBLEM, {"y": ishigami(U)}, n, bootstrap=20, seed=seed)

    small = sob.convergence(at(64), at(128), tol=0.02)
    large = sob.convergence(at(4096), at(8192), tol=0.02)
    assert not small["converged"] and small["max_change"] > 0.02
    assert large["converged"] and large["max_change"] < 0.005
    assert large["N"] == 4096 and large["2N"] == 8192 and large["output"] == "y"


def test_same_seed_same_sample():
    a = sobol_sample.sample(PROBLEM, 64, seed=4)
    b = sobol_sample.sample(PROBLEM, 64, seed=4)
    assert a.shape == (64 * 5, 3) and np.array_equal(a, b)
