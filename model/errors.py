"""Exceptions raised by the model layer.

Each subclasses a built-in so that callers may catch either the specific
class or the built-in (``ValueError``), in the manner of python-control's
exceptions module. Messages name the parameter, the offending value and the
allowed range.
"""

from __future__ import annotations

__all__ = [
    "ModelError",
    "DesignRangeError",
    "DesignValueError",
    "MassPropertiesError",
    "ContactParameterError",
]


class ModelError(Exception):
    """Base class of every error raised by :mod:`model`."""


class DesignValueError(ModelError, ValueError):
    """A joint design parameter is not a finite number or is inconsistent."""


class DesignRangeError(DesignValueError):
    """A joint design parameter lies outside the Table 1 range.

    Parameters
    ----------
    name : str
        Parameter name (``d_e``, ``d_i``, ``b``, ``t``, ``H``, ``eps_r``).
    value : float
        The offending value, in SI (H in Shore A, eps_r a fraction).
    low, high : float
        The allowed closed interval, same units.
    index : int, optional
        Row of the offending design in a batch.
    """

    def __init__(self, name: str, value: float, low: float, high: float, index: int | None = None):
        self.name, self.value, self.low, self.high, self.index = name, value, low, high, index
        where = f" (design row {index})" if index is not None else ""
        super().__init__(
            f"design parameter {name!r}{where} = {value:.6g} is outside the Table 1 range "
            f"[{low:.6g}, {high:.6g}]; pass extrapolate=True to evaluate it anyway "
            "(results are then flagged as extrapolated)"
        )


class MassPropertiesError(ModelError, ValueError):
    """Mass properties are not physical (negative mass, inertia not positive definite)."""


class ContactParameterError(ModelError, ValueError):
    """A soft-docking input (interface geometry, contact law, approach state,
    integrator option) is not finite or lies outside its allowed range.

    Parameters
    ----------
    name : str
        Parameter name.
    value : float
        The offending value (SI).
    allowed : str
        The allowed range, e.g. ``"(0, inf)"``.
    """

    def __init__(self, name: str, value, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        super().__init__(f"{name} = {value!r} is outside the allowed range {allowed}")
