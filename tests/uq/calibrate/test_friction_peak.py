"""The dry friction's static peak (``stribeck_peak``) in the RK4 kernel: equal to the
Coulomb kernel at a zero peak, and within its error bound of solve_ivp at the bounds
of the peak's parameters."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import model
from uq.calibrate.effects import EFFECTS, V_EPS
from uq.calibrate.forward import choose_substeps, integrate_many, integrate_many_peak


def _system():
    mp = model.MassProperties.bench_mockup()
    M = mp.mass_matrix()[np.ix_([0, 2, 4], [0, 2, 4])]
    k = model.stiffness(model.JointDesign.prototype()).as_array()[0][[0, 2, 4]]
    c = 0.15 * np.sqrt(k * np.diagonal(M))
    return M, k, c


def _friction(fc, fs, vs, v):
    return fc * (1.0 + fs / (1.0 + (v / vs) ** 2)) * np.tanh(v / V_EPS)


def _reference(M, k, c, fc, fs, vs, q0, v0, t):
    Minv = np.linalg.inv(M)

    def rhs(_, s):
        q, v = s[:3], s[3:]
        return np.r_[v, Minv @ (-k * q - c * v - _friction(fc, fs, vs, v))]

    sol = solve_ivp(
        rhs, (t[0], t[-1]), np.r_[q0, v0], t_eval=t, rtol=1e-11, atol=1e-14, method="DOP853"
    )
    q, v = sol.y[:3].T, sol.y[3:].T
    return k * q + c * v + _friction(fc, fs, vs, v)


def _args(fc, fs, vs):
    M, k, c = _system()
    q0, v0 = np.array([2e-4, 1e-4, 2e-3]), np.array([0.006, 0.016, 0.45])
    return [a[None] for a in (M, k, c, np.zeros(3), fc, fs, vs, np.zeros(3), q0, v0)]


def test_zero_peak_is_the_coulomb_kernel():
    fc = np.array([0.0, 0.05, 0.004])
    a = _args(fc, np.zeros(3), np.array([1.0, 1e-3, 1e-2]))
    t = (np.arange(800) / 1000.0)[None]
    plain = [a[i] for i in (0, 1, 2, 3, 4, 7, 8, 9)]
    L0, D0 = integrate_many(*plain, t, np.array([800]), 2)
    L1, D1 = integrate_many_peak(*a, t, np.array([800]), 2)
    assert np.array_equal(L0, L1) and np.array_equal(D0, D1)


@pytest.mark.parametrize("corner", ["narrow", "wide"])
def test_peak_within_its_error_bound_of_solve_ivp(corner):
    """The largest peak (s at its bound) at the narrowest and widest velocity scales."""
    b = {q.name: q.bounds for q in EFFECTS["stribeck_peak"].params}
    fb = {q.name: q.bounds for q in EFFECTS["coulomb_friction"].params}
    pick = 0 if corner == "narrow" else 1
    fc = np.array([0.0, fb["F_c"][1], fb["T_c"][1]])
    s = b["s_static"][1]
    fs = np.array([0.0, s, s])
    vs = np.array([1.0, b["v_s"][pick], b["w_s"][pick]])
    a = _args(fc, fs, vs)
    t = np.arange(1500) / 1000.0
    # the error bound is measured without the peak's own arrays mixed up: pass them
    plain = [a[i] for i in (0, 1, 2, 3, 4, 7, 8, 9)]
    n, err = choose_substeps(*plain, t[None], tol=2e-5, fs=a[5], vs=a[6])
    loads, _ = integrate_many_peak(*a, t[None], np.array([len(t)]), n)
    M, k, c = _system()
    ref = _reference(M, k, c, fc, fs, vs, a[8][0], a[9][0], t)
    rel = np.abs(loads[0, :, 1:] - ref[:, 1:]).max() / np.abs(ref[:, 1:]).max()
    assert rel < 1e-4, (corner, n, err, rel)
    # the peak changes the loads (the test is not of a void term)
    L0, _ = integrate_many(*plain, t[None], np.array([len(t)]), n)
    assert np.abs(L0[0, :, 1:] - loads[0, :, 1:]).max() > 100 * rel * np.abs(ref[:, 1:]).max()
