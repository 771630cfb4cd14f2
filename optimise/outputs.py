"""The names of a problem's constraints and outputs, their units and ``trials.csv`` columns.

The tables :class:`optimise.problem.Problem` evaluates into, that the UQ steps, the
terminal tables, ``trials.csv`` and the reports read: one place for every name.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.design import PARAMETERS

from .fields import DESIGN_UNITS
from .units import from_si

__all__ = [
    "ConstraintSet",
    "constraint_set",
    "EXPENSIVE_FAMILIES",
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


#: The constraint families that cost a contact-phase run per design: computed only where
#: the search engine's screen asks (:class:`optimise.search.Screen`), each design saying
#: whether it was computed or skipped and why (:mod:`optimise.families`).
EXPENSIVE_FAMILIES = {"capture": ("lateral", "angular")}


@dataclass(frozen=True)
class ConstraintSet:
    """The constraints of one problem, in ``g`` column order, looked up by name.

    Attributes
    ----------
    names : the constraint names, the columns of every ``constraints`` array.
    families : expensive family -> the names it gives (a subset of ``names``).
    """

    names: tuple[str, ...]
    families: dict[str, tuple[str, ...]]

    def index(self, name: str) -> int:
        """The column of constraint ``name``."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no constraint {name!r}; this problem has {list(self.names)}") from None

    def columns(self, family: str) -> list[int]:
        """The columns of an expensive family (empty when the problem does not have it)."""
        return [self.index(n) for n in self.families.get(family, ())]

    def others(self, family: str) -> np.ndarray:
        """Boolean mask of the columns outside ``family``."""
        keep = np.ones(len(self.names), bool)
        keep[self.columns(family)] = False
        return keep

    def __len__(self) -> int:
        return len(self.names)


def constraint_set(computed: bool, optional: tuple[str, ...] = ()) -> ConstraintSet:
    """The constraint set of a problem: :data:`CONSTRAINTS` (``mode: computed``) or
    :data:`STATIC_CONSTRAINTS`, then the ``optional`` ones the study sets, in
    :data:`OPTIONAL_CONSTRAINTS` order."""
    unknown = set(optional) - set(OPTIONAL_CONSTRAINTS)
    if unknown:
        raise KeyError(f"unknown optional constraints {sorted(unknown)}")
    base = CONSTRAINTS if computed else STATIC_CONSTRAINTS
    names = base + tuple(n for n in OPTIONAL_CONSTRAINTS if n in optional)
    return ConstraintSet(names, dict(EXPENSIVE_FAMILIES) if computed else {})
