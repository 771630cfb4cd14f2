"""Model outputs that the UQ analyses study, for many samples at once."""

from __future__ import annotations

import numpy as np

from optimise.problem import Problem
from optimise.search import Space

from .inputs import UncertainInputs

__all__ = [
    "OUTPUTS",
    "SOBOL_OUTPUTS",
    "OUTPUT_UNITS",
    "outputs_under_inputs",
    "outputs_over_designs",
]

#: Outputs of every UQ analysis (the constraint values are normalised margins).
OUTPUTS = (
    "F_z_hat",
    "T_y_hat",
    "objective",
    "f_1",
    "f_2",
    "g_f_min",
    "g_f_max",
    "g_lateral",
    "g_angular",
    "g_axial",
)
#: Outputs of the Sobol analyses: the frequency margins g_f_min, g_f_max are affine
#: in f_1, f_2 (same indices), so they are left out there.
SOBOL_OUTPUTS = (
    "F_z_hat",
    "T_y_hat",
    "objective",
    "f_1",
    "f_2",
    "g_lateral",
    "g_angular",
    "g_axial",
)
OUTPUT_UNITS = {
    "F_z_hat": "N s/m",
    "T_y_hat": "N m s/m",
    "objective": "-",
    "f_1": "Hz",
    "f_2": "Hz",
    "g_f_min": "-",
    "g_f_max": "-",
    "g_lateral": "-",
    "g_angular": "-",
    "g_axial": "-",
}


def _collect(problem: Problem, ev) -> dict[str, np.ndarray]:
    r = ev.result
    out = {
        "F_z_hat": ev.objectives[:, 0] * problem.ref[0],
        "T_y_hat": ev.objectives[:, 1] * problem.ref[1],
        "objective": ev.objective,
        "f_1": r.frequencies[:, 0],
        "f_2": r.frequencies[:, 1],
    }
    for j, name in enumerate(("f_min", "f_max", "lateral", "angular", "axial")):
        out[f"g_{name}"] = ev.constraints[:, j]
    out["feasible"] = ev.feasible
    return out


def outputs_under_inputs(problem: Problem, inputs: UncertainInputs, x, U) -> dict[str, np.ndarray]:
    """Outputs of design ``x`` (6,) under unit-cube input samples ``U`` (M, d)."""
    ov = inputs.overrides(inputs.transform(U))
    # the design is named explicitly (baseline, optimum, --design): evaluate it even
    # outside Table 1 (e.g. the prototype); the model flags such results
    ev = problem.evaluate(np.asarray(x, float)[None, :], extrapolate=True, overrides=ov)
    return _collect(problem, ev)


def outputs_over_designs(problem: Problem, space: Space, U) -> dict[str, np.ndarray]:
    """Outputs at nominal inputs over designs given in the unit cube of the free parameters."""
    return _collect(problem, problem.evaluate(space.to_design(U)))


def concat(parts: list[dict]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
