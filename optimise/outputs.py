"""The names of a problem's constraints and outputs, their units and ``trials.csv`` columns.

The tables :class:`optimise.problem.Problem` evaluates into, that the UQ steps, the
terminal tables, ``trials.csv`` and the reports read: one place for every name.
"""

from __future__ import annotations

import numpy as np

from model.design import PARAMETERS

from .fields import DESIGN_UNITS
from .units import from_si

__all__ = [
    "CONSTRAINTS",
    "OPTIONAL_CONSTRAINTS",
    "STATIC_CONSTRAINTS",
    "CONSTRAINT_VALUES",
    "OUTPUTS",
    "SOBOL_OUTPUTS",
    "OUTPUT_UNITS",
    "DESIGN_COLUMNS",
    "design_display",
]

#: The constraints of every problem, in g order (``mode: computed``; see
#: :mod:`optimise.problem` for what each limits).
CONSTRAINTS = ("f_min", "f_max", "lateral", "angular", "axial", "annulus")
#: Optional constraints, appended when the study sets them: name -> (section, load).
OPTIONAL_CONSTRAINTS = {
    "peak_F_z": ("peak_load", "F_z"),
    "peak_T_y": ("peak_load", "T_y"),
    "t_10_F_z": ("settling_time", "F_z"),
    "t_10_T_y": ("settling_time", "T_y"),
}
#: The constraint names of ``constraints.misalignment.mode: static``.
STATIC_CONSTRAINTS = ("f_min", "f_max", "lateral_static", "angular_static", "axial", "annulus")
#: The physical value behind each constraint's g, as a ``trials.csv`` column
#: (``f_max``: the highest of the ``max_modes`` lowest frequencies, ``f_<max_modes>_Hz``).
CONSTRAINT_VALUES = {
    "f_min": "f_1_Hz",
    "f_max": "f_2_Hz",
    "lateral": "tolerance_lateral_mm",
    "angular": "tolerance_tilt_deg",
    "lateral_static": "lateral_demand_mm",
    "angular_static": "angular_demand_deg",
    "axial": "axial_deflection_mm",
    "annulus": "annulus_width_mm",
    "peak_F_z": "peak_F_z_N",
    "peak_T_y": "peak_T_y_Nm",
    "t_10_F_z": "t_10_F_z_s",
    "t_10_T_y": "t_10_T_y_s",
}
#: Outputs of the UQ analyses (the constraint values are normalised margins).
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
_DISPLAY = {"mm": ("m", "mm"), "ShA": ("shore_A", "shore_A"), "%": ("dimensionless", "percent")}
#: Column of each design parameter in ``trials.csv`` (study units) and the factor from SI.
DESIGN_COLUMNS = {
    "d_e": ("d_e_mm", 1e3),
    "d_i": ("d_i_mm", 1e3),
    "b": ("b_mm", 1e3),
    "t": ("t_mm", 1e3),
    "H": ("H_shoreA", 1.0),
    "eps_r": ("eps_r_pct", 100.0),
}


def design_display(x: np.ndarray) -> dict[str, float]:
    """A design (SI) in study units (mm, Shore A, %)."""
    return {
        p: float(f"{from_si(float(x[j]), *_DISPLAY[DESIGN_UNITS[p]]):.10g}")
        for j, p in enumerate(PARAMETERS)
    }
