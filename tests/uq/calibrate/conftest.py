"""Shared helpers of the calibration tests."""

import numpy as np

import model


def bench_system():
    """Mass matrix, stiffness and damping (x, z, theta) of the bench mock-up on the
    prototype joint, 15 % of critical per DoF: the system of the kernel checks against
    solve_ivp (test_friction_peak, test_modelform)."""
    mp = model.MassProperties.bench_mockup()
    M = mp.mass_matrix()[np.ix_([0, 2, 4], [0, 2, 4])]
    k = model.stiffness(model.JointDesign.prototype()).as_array()[0][[0, 2, 4]]
    c = 0.15 * np.sqrt(k * np.diagonal(M))
    return M, k, c
