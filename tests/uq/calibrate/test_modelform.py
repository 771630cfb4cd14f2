"""The model-form ensemble (uq/calibrate/modelform.py): the alternative laws' kernels
against solve_ivp, Vuong's statistic on constructed residuals, and one campaign of the
independent generator whose single-form intervals miss the truth and whose ensemble
intervals hold it."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from optimise.campaign_files import load_campaign
from tests.generators import independent_bench as gen
from tests.uq.calibrate.conftest import bench_system
from uq.calibrate import calibrate
from uq.calibrate.effects import FIT_V_EPS, Q_REF
from uq.calibrate.engine import FitProblem
from uq.calibrate.forward import choose_substeps, integrate_many_form, integrate_many_stribeck
from uq.calibrate.modelform import vuong_z


def _loads_ref(M, k, c, beta, gam, fc, fs, vs, pe, ve, q0, v0, t):
    Minv = np.linalg.inv(M)

    def law(q, v):
        r2 = (q / Q_REF) ** 2
        fr = fc * np.tanh(v / ve) * (1.0 + fs / (1.0 + np.abs(v / vs) ** pe))
        return k * q * (1 + beta * r2 + gam * r2**2) + c * v + fr

    def rhs(_, s):
        return np.r_[s[3:], Minv @ -law(s[:3], s[3:])]

    sol = solve_ivp(
        rhs, (t[0], t[-1]), np.r_[q0, v0], t_eval=t, rtol=1e-11, atol=1e-14, method="DOP853"
    )
    return law(sol.y[:3].T, sol.y[3:].T)


def test_alternative_laws_against_solve_ivp():
    """The quintic term and the peak exponent 4 in the compiled RK4 (with the substeps
    choose_substeps measures) are within 1e-4 of solve_ivp; at gamma 0 and exponent 2 the
    kernel is the fit's (bit-identical to integrate_many_stribeck)."""
    M, k, c = bench_system()
    t = np.arange(1200) / 1000.0
    q0, v0 = np.array([2e-4, 1e-3, 1.5e-2]), np.array([0.006, 0.016, 0.45])
    beta, gam = np.array([0.0, 0.8, 0.6]), np.array([0.0, 0.5, -0.2])
    fc, fs = np.array([0.0, 0.0187, 0.00187]), np.array([0.0, 0.5, 0.5])
    vs, pe, ve = np.array([1.0, 1.7e-3, 1.7e-2]), np.array([2.0, 4.0, 4.0]), FIT_V_EPS.copy()
    f = np.zeros(3)
    ref = _loads_ref(M, k, c, beta, gam, fc, fs, vs, pe, ve, q0, v0, t)
    one = [a[None] for a in (M, k, c, beta)]
    n, _ = choose_substeps(
        *one, fc[None], f[None], q0[None], v0[None], t[None],
        fs=fs[None], vs=vs[None], ve=ve[None], gam=gam[None], pe=pe[None],
    )  # fmt: skip
    lens, pat = np.array([len(t)]), np.zeros((1, len(t)), np.int64)
    args = [a[None] for a in (M, k, c, beta, gam, fc, fs, vs, pe, ve, f, q0, v0)]
    loads, _ = integrate_many_form(*args, t[None], lens, n, pat)
    rel = np.abs(loads[0, :, 1:] - ref[:, 1:]).max() / np.abs(ref[:, 1:]).max()
    assert rel < 1e-4, (n, rel)
    # the fit's laws: gamma 0, exponent 2
    base = [a[None] for a in (M, k, c, beta, fc, fs, vs, ve, f, q0, v0)]
    a, _ = integrate_many_stribeck(*base, t[None], lens, 1, np.zeros((1, len(t)), np.int64))
    two = [a_[None] for a_ in (M, k, c, beta, 0 * gam, fc, fs, vs, 0 * pe + 2.0, ve, f, q0, v0)]
    b, _ = integrate_many_form(*two, t[None], lens, 1, np.zeros((1, len(t)), np.int64))
    assert np.array_equal(a, b)
    # and the alternative laws change the loads (the forms are other laws)
    assert np.abs(loads[0] - a[0]).max() > 1e-3 * np.abs(a[0]).max()


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clean")
    gen.CASES["clean"](folder, seed=3, runs=2, duration=1.0)
    return FitProblem(load_campaign(folder))


def test_vuong_statistic(problem):
    """Equal residuals give 0; a form whose residual adds a misfit of chi2 excess D to the
    best's unit white noise gives about sqrt(D) / 2 (sum d has mean D and standard
    deviation 2 sqrt(D)): 10 at D = 400, rejected; about 1 at D = 4, within the noise's
    scatter, kept in most draws; the sign says which fits worse."""
    P = problem
    rng = np.random.default_rng(0)
    n = P.n
    r = rng.standard_normal(n)
    assert vuong_z(P, r, r) == 0.0
    med = {}
    for excess in (400.0, 4.0):
        delta = rng.standard_normal(n)
        delta *= np.sqrt(excess / float(delta @ delta))
        zs = [vuong_z(P, (e := rng.standard_normal(n)) + delta, e) for _ in range(40)]
        med[excess] = float(np.median(zs))
        if excess > 100:  # the other way round: the best fits better
            assert vuong_z(P, e, e + delta) < -5
    assert 8.0 < med[400.0] < 12.0, med
    assert 0.3 < med[4.0] < 1.7, med


def test_ensemble_interval_holds_the_truth_where_the_single_form_missed(tmp_path):
    """Sinh hardening at 10x of its noise-equivalent size (seed 102, 3 runs x 2 s): the cubic
    alone reports k_theta and c_theta intervals that miss the truth; the quintic form, which
    the data do not reject, widens them to hold it; k_z and c_z stay covered."""
    kw = {"runs": 3, "duration": 2.0}
    size = gen.noise_equivalent_size("hardening", seed=0, **kw)
    truth = gen.generate(tmp_path, gen.sized_effect("hardening", 10 * size), seed=102, **kw)
    r = calibrate(load_campaign(tmp_path), progress=None).to_dict()
    assert "hardening_theta" in [e["name"] for e in r["effects"]]
    forms = r["model_form"]["effects"]["hardening_theta"]["forms"]
    assert forms and forms[0]["accepted"] and forms[0]["vuong_z"] <= 1.96
    eta = truth["loss_factor_declared"]
    for s in ("k_z", "k_theta", "c_z", "c_theta"):
        ent = r["parameters"][s]["per_design"][0]
        j = ("x", "z", "theta").index(s.split("_")[1])
        tr = truth["runs"][0]
        if s[0] == "k":
            val = tr["k"][j] / r["parameters"][s]["estimate"][0]
        else:
            mj = np.diagonal(np.asarray(tr["mass_matrix"]))[j]
            val = tr["c"][j] / (eta * np.sqrt(tr["k"][j] * mj))
        lo, hi = ent["interval"]
        lo1, hi1 = ent["single_form_interval"]
        assert lo <= lo1 and hi >= hi1  # the ensemble only widens
        assert lo <= val <= hi, (s, val, ent)
        if s in ("k_theta", "c_theta"):
            assert not lo1 <= val <= hi1, (s, val, ent)  # the single form missed it
