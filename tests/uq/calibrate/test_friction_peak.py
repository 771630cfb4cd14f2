"""The dry friction with a static peak and the per-sample refinement of the RK4 substeps,
against solve_ivp at tight tolerance, at the bounds of the fit's friction parameters."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tests.uq.calibrate.conftest import bench_system
from uq.calibrate.effects import EFFECTS, FIT_V_EPS, Q_REF
from uq.calibrate.forward import choose_substeps, integrate_many_stribeck


def _friction(v, fc, fs, vs, ve):
    return fc * np.tanh(v / ve) * (1.0 + fs / (1.0 + (v / vs) ** 2))


def _reference(M, k, c, beta, fc, fs, vs, ve, q0, v0, t):
    Minv = np.linalg.inv(M)

    def rhs(_, s):
        q, v = s[:3], s[3:]
        el = k * q * (1 + beta * (q / Q_REF) ** 2)
        return np.r_[v, Minv @ (-el - c * v - _friction(v, fc, fs, vs, ve))]

    sol = solve_ivp(
        rhs, (t[0], t[-1]), np.r_[q0, v0], t_eval=t, rtol=1e-11, atol=1e-14, method="DOP853"
    )
    q, v = sol.y[:3].T, sol.y[3:].T
    return k * q * (1 + beta * (q / Q_REF) ** 2) + c * v + _friction(v, fc, fs, vs, ve)


def _bounds():
    return {q.name: q.bounds for e in ("friction_z", "friction_theta") for q in EFFECTS[e].params}


def _case(name):
    b = _bounds()
    fc, fs, vs = np.zeros(3), np.zeros(3), np.ones(3)
    if name == "largest_peak":  # the highest, narrowest peak at the largest levels
        fc[1:] = (b["F_c"][1], b["T_c"][1])
        fs[1:] = b["s_z"][1]
        vs[1:] = (b["v_s"][0], b["w_s"][0])
    elif name == "broad_peak":
        fc[1:] = (b["F_c"][1], b["T_c"][1])
        fs[1:] = b["s_z"][1]
        vs[1:] = (b["v_s"][1], b["w_s"][1])
    elif name == "dip":  # the lowest ratio: friction rising from 0.1 F_c to F_c
        fc[1:] = (b["F_c"][1], b["T_c"][1])
        fs[1:] = b["s_z"][0]
        vs[1:] = (2e-3, 2e-2)
    else:  # the generator's size at 10x
        fc[1:] = (0.0187, 0.00187)
        fs[1:] = 0.5
        vs[1:] = (1.7e-3, 1.7e-2)
    return fc, fs, vs


@pytest.mark.parametrize("name", ["largest_peak", "broad_peak", "dip", "ten_x"])
def test_refined_rk4_meets_its_tolerance(name):
    """The loads are within 1e-4 of solve_ivp (DOP853, rtol 1e-11) with the base substep
    count choose_substeps measures and the refinement where the friction switches; the
    refinement costs fewer RK4 steps than the uniform count that meets the same bound."""
    M, k, c = bench_system()
    fc, fs, vs = _case(name)
    ve = FIT_V_EPS.copy()
    t = np.arange(1500) / 1000.0
    q0, v0 = np.array([2e-4, 1e-4, 2e-3]), np.array([0.006, 0.016, 0.45])
    ref = _reference(M, k, c, np.zeros(3), fc, fs, vs, ve, q0, v0, t)
    base = [a[None] for a in (M, k, c, np.zeros(3), fc, np.zeros(3), q0, v0)]
    n, err = choose_substeps(*base, t[None], fs=fs[None], vs=vs[None], ve=ve[None])
    args = [a[None] for a in (M, k, c, np.zeros(3), fc, fs, vs, ve, np.zeros(3), q0, v0)]
    lens = np.array([len(t)])
    pat = np.zeros((1, len(t)), np.int64)
    loads, _ = integrate_many_stribeck(*args, t[None], lens, n, pat)
    rel = np.abs(loads[0, :, 1:] - ref[:, 1:]).max() / np.abs(ref[:, 1:]).max()
    assert rel < 1e-4, (name, n, err, rel)
    assert (pat[0, 1:] >= n).all() and (pat[0, 1:] > n).any()  # refined somewhere
    steps = int(pat[0, 1:].sum())
    # the same integration with the pattern frozen is the same function (the fit's
    # finite differences rely on it)
    again, _ = integrate_many_stribeck(*args, t[None], lens, n, pat.copy())
    assert np.array_equal(again, loads)
    # uniform substeps (no refinement: every sample's count given) meeting the same bound
    # need more RK4 steps in all
    m = n
    while True:
        uni = np.full((1, len(t)), m, np.int64)
        lu, _ = integrate_many_stribeck(*args, t[None], lens, m, uni)
        rel_u = np.abs(lu[0, :, 1:] - ref[:, 1:]).max() / np.abs(ref[:, 1:]).max()
        if rel_u <= max(rel, 1e-12) or m >= 1024:
            break
        m *= 2
    assert steps < m * (len(t) - 1), (name, steps, m, rel, rel_u)


def test_zero_peak_is_coulomb():
    """With a ratio of 0 the law is the Coulomb friction (the peak's scale is void)."""
    M, k, c = bench_system()
    fc = np.array([0.0, 0.05, 0.002])
    t = np.arange(800) / 1000.0
    q0, v0 = np.array([0.0, 1e-4, 1e-3]), np.array([0.003, 0.012, 0.3])
    ve = FIT_V_EPS.copy()
    out = []
    for vs in (np.ones(3), np.full(3, 1e-3)):
        args = [a[None] for a in (M, k, c, np.zeros(3), fc, np.zeros(3), vs, ve, np.zeros(3))]
        pat = np.zeros((1, len(t)), np.int64)
        out.append(
            integrate_many_stribeck(*args, q0[None], v0[None], t[None], np.array([len(t)]), 1, pat)[
                0
            ]
        )
    assert np.array_equal(out[0], out[1])
