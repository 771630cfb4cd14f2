"""Forward model: the exact linear solution and the error-controlled RK4 against
solve_ivp at tight tolerance, inside the fit's own bounds."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import model
from uq.calibrate.effects import EFFECTS, Q_REF, V_EPS
from uq.calibrate.forward import (
    choose_substeps,
    integrate_many,
    propagate_linear,
    transition_matrix,
)


def _system(kappa=1.0):
    mp = model.MassProperties.bench_mockup()
    M = mp.mass_matrix()[np.ix_([0, 2, 4], [0, 2, 4])]
    Mc = np.diag(np.diagonal(M)) + kappa * (M - np.diag(np.diagonal(M)))
    k = model.stiffness(model.JointDesign.prototype()).as_array()[0][[0, 2, 4]]
    c = 0.15 * np.sqrt(k * np.diagonal(M))
    return Mc, k, c


def _reference(M, k, c, beta, fc, f, q0, v0, t):
    Minv = np.linalg.inv(M)

    def rhs(_, s):
        q, v = s[:3], s[3:]
        el = k * q * (1 + beta * (q / Q_REF) ** 2)
        fr = fc * np.tanh(v / V_EPS)
        return np.r_[v, Minv @ (f - el - c * v - fr)]

    sol = solve_ivp(
        rhs, (t[0], t[-1]), np.r_[q0, v0], t_eval=t, rtol=1e-11, atol=1e-14, method="DOP853"
    )
    q, v = sol.y[:3].T, sol.y[3:].T
    return k * q * (1 + beta * (q / Q_REF) ** 2) + c * v + fc * np.tanh(v / V_EPS)


def test_linear_transition_is_exact():
    M, k, c = _system(0.9)
    t = np.arange(2000) / 1000.0
    q0, v0 = np.array([1e-4, 2e-4, 1e-3]), np.array([0.005, 0.012, 0.4])
    f = np.array([0.0, 0.076, 0.002])
    S0 = np.r_[q0, v0, f][:, None]
    st = propagate_linear(transition_matrix(M, k, c, 1e-3), S0, len(t))[:, :, 0]
    loads = k * st[:, :3] + c * st[:, 3:6]
    ref = _reference(M, k, c, np.zeros(3), np.zeros(3), f, q0, v0, t)
    assert np.abs(loads - ref).max() <= 1e-7 * np.abs(ref).max()


@pytest.mark.parametrize("case", ["max_cubic", "max_friction", "both"])
def test_rk4_with_measured_substeps_meets_its_tolerance(case):
    """At the bounds of the fit's nonlinear parameters the loads are within 1e-4 of
    solve_ivp (DOP853, rtol 1e-11)."""
    M, k, c = _system(1.0)
    b = {q.name: q.bounds for e in EFFECTS.values() for q in e.params}
    beta = np.zeros(3)
    fc = np.zeros(3)
    if case in ("max_cubic", "both"):
        beta[1:] = (b["beta_z"][1], b["beta_theta"][1])
    if case in ("max_friction", "both"):
        fc[1:] = (b["F_c"][1], b["T_c"][1])
    t = np.arange(1500) / 1000.0
    q0, v0 = np.array([2e-4, 1e-4, 2e-3]), np.array([0.006, 0.016, 0.45])
    args = [a[None] for a in (M, k, c, beta, fc, np.zeros(3), q0, v0)]
    n, err = choose_substeps(*args, t[None], tol=2e-5)
    loads, _ = integrate_many(*args, t[None], np.array([len(t)]), n)
    ref = _reference(M, k, c, beta, fc, np.zeros(3), q0, v0, t)
    rel = np.abs(loads[0, :, 1:] - ref[:, 1:]).max() / np.abs(ref[:, 1:]).max()
    assert rel < 1e-4, (case, n, err, rel)
    # one substep (the old fixed-step scheme) is visibly worse where the problem is stiff
    if case != "max_cubic":
        loads1, _ = integrate_many(*args, t[None], np.array([len(t)]), 1)
        rel1 = np.abs(loads1[0, :, 1:] - ref[:, 1:]).max() / np.abs(ref[:, 1:]).max()
        assert rel1 > rel
