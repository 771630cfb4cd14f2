"""The polish (optimise.polish): gradients at the cube's faces and stalls on false optima."""

from __future__ import annotations

import numpy as np
import pytest

from optimise.polish import polish
from optimise.problem import Problem
from optimise.study import load_study
from tests.conftest import STUDIES

#: The best of 48 trials of a three-worker lab run (CI, 2026-12-15; trials.csv, 6 digits):
#: d_e, d_i, b, t [m], H [Shore A], eps_r.
TRIAL = np.array([89.795561e-3, 30.457189e-3, 17.822949e-3, 1.671968e-3, 65.217088, 0.014551e-2])
#: The lab optimum from that trial: every free parameter on a Table 1 bound (d_e 90 mm,
#: d_i 30, b 13.5, t 1.5, H 53, eps_r 0), no constraint active; the objective measured
#: (2026-12-15) from 30 starts within 1e-6 of the trial, all alike to 1e-9: 0.3293146 since
#: the contact kernel locates its peaks between the steps (commit 6355ff3; 0.3293264 with the
#: peaks sampled at the step ends: the contact-phase T^_yi of this design and of the baseline
#: each moved by 4e-4 relative).
LAB_OPTIMUM = 0.3293146


@pytest.fixture(scope="module")
def lab():
    p = Problem(load_study(STUDIES / "lab.yaml"))
    return p, p.space


def test_every_start_near_one_trial_reaches_the_same_optimum(lab):
    """Before the fix 2 of these 30 starts ended at 0.4457 with "terminated successfully":
    the first step put d_e at 1 - 3e-16 in the cube, the forward step was clipped to 3e-16,
    and the gradient in d_e came out as -3.5e4."""
    p, sp = lab
    u0 = sp.to_unit(TRIAL[None])[0]
    rng = np.random.default_rng(0)
    ends = []
    for _ in range(30):
        u, info = polish(p, sp, np.clip(u0 + rng.normal(0.0, 1e-6, 6), 0, 1))
        ends.append(float(p.evaluate(sp.to_design(u[None])).objective[0]))
    assert np.allclose(ends, LAB_OPTIMUM, rtol=2e-6), sorted(ends)[-3:]


def test_the_gradient_next_to_an_upper_bound_is_a_backward_difference(lab):
    """A point 3e-16 inside the face u = 1 gets a step of -h, not a clipped step of 3e-16."""
    p, sp = lab
    u = sp.to_unit(TRIAL[None])[0]
    u[0] = 1.0 - 3.3e-16
    calls = []
    real = p.evaluate

    class Spy:
        def __getattr__(self, name):
            return getattr(p, name)

        def evaluate(self, X, screen=None):
            calls.append(np.array(X))
            return real(X)

    polish(Spy(), sp, u, maxiter=1)
    U = sp.to_unit(calls[0])
    steps = (U[1:] - U[0]).diagonal()
    assert steps[0] == pytest.approx(-1e-6, rel=1e-6)
    assert np.allclose(steps[1:], 1e-6, rtol=1e-6)
