"""uq.sample.sobol with its partner uq.analyze.sobol: Sobol indices on a known answer."""

import numpy as np

from uq.analyze import sobol as sob
from uq.sample import sobol as sobol_sample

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
    assert set(r.to_pandas().columns) >= {"output", "input", "S1", "S1_conf", "ST", "ST_conf"}


def test_sobol_convergence_report():
    rs = []
    for n in (256, 512):
        U = sobol_sample.sample(PROBLEM, n, seed=1)
        rs.append(sob.analyze(PROBLEM, {"y": ishigami(U)}, n, bootstrap=20, seed=1))
    c = sob.convergence(rs[0], rs[1], tol=1e-6)
    assert c["max_change"] > 1e-6 and not c["converged"]  # "not converged" is reported
    assert sob.convergence(rs[0], rs[1], tol=1.0)["converged"]


def test_same_seed_same_sample():
    a = sobol_sample.sample(PROBLEM, 64, seed=4)
    b = sobol_sample.sample(PROBLEM, 64, seed=4)
    assert a.shape == (64 * 5, 3) and np.array_equal(a, b)
