"""Units at the edge: parse engineers' quantities into SI floats with pint.

Study and campaign files give quantities as unit strings (``"80 mm"``,
``"0.25 %"``, ``"23 deg/s"``, ``"2.3 kg"``, ``"0.31 kg m^2"``, ``"73 ShA"``)
or as bare numbers in the documented default unit of each field. Inside the
model everything is SI (H in Shore A, eps_r a fraction).

This module is the one place that knows the factors: :func:`to_si` parses,
:func:`from_si` converts one value for a report, and :func:`display` puts SI
values (scalars or arrays) in a named display unit of :data:`DISPLAY_UNITS`
(mm, Shore A, %, deg, mm/s, deg/s) with a factor asked of pint once per unit
pair (:func:`factor`), so tables and messages never call pint per element.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pint

from .input_errors import plain

__all__ = [
    "DISPLAY_UNITS",
    "QuantityError",
    "display",
    "display_factor",
    "display_label",
    "factor",
    "from_si",
    "to_si",
    "ureg",
]

ureg = pint.UnitRegistry()
# Shore A hardness: its own dimension, so that "73 ShA" cannot be confused
# with anything else; the model takes the bare number.
ureg.define("shore_A = [hardness] = ShA = Sh_A")


class QuantityError(ValueError):
    """A value is not a quantity of the expected dimension."""


@lru_cache(maxsize=256)
def _unit(u: str) -> pint.Unit:
    return ureg.Unit(u)


def to_si(value, default_unit: str, si_unit: str) -> float:
    """Convert ``value`` (number in ``default_unit``, or a unit string) to ``si_unit``.

    Raises
    ------
    QuantityError
        ``value`` cannot be parsed, or its dimension does not match.
    """
    if isinstance(value, bool):
        raise QuantityError(f"expected a quantity in {default_unit}, got a boolean")
    if isinstance(value, (int, float)):
        q = ureg.Quantity(float(value), _unit(default_unit))
    elif isinstance(value, str):
        try:
            q = ureg.Quantity(value)
        except Exception as exc:  # pint raises several kinds
            raise QuantityError(
                f"cannot read {value!r} as a quantity (e.g. '12 {default_unit}'): {exc}"
            ) from None
        if not isinstance(q, pint.Quantity) or q.unitless:  # a bare number in a string
            q = ureg.Quantity(
                float(q.magnitude if hasattr(q, "magnitude") else q), _unit(default_unit)
            )
    else:
        raise QuantityError(
            f"expected a number (in {default_unit}) or a unit string, got {type(value).__name__}"
        )
    try:
        out = q.to(_unit(si_unit)).magnitude
    except pint.DimensionalityError:
        raise QuantityError(
            f"{plain(value)} has units of {q.units:~}, not convertible to {default_unit}"
        ) from None
    return float(out)


def from_si(value: float, si_unit: str, unit: str) -> float:
    """Express an SI value in ``unit`` (for reports)."""
    return float(ureg.Quantity(value, _unit(si_unit)).to(_unit(unit)).magnitude)


#: Named display units (what a person reads in tables and messages): name -> (the SI
#: unit of the model, the unit as pint writes it, the label shown beside a number).
DISPLAY_UNITS: dict[str, tuple[str, str, str]] = {
    "mm": ("m", "mm", "mm"),
    "ShA": ("shore_A", "shore_A", "Shore A"),
    "%": ("dimensionless", "percent", "%"),
    "deg": ("rad", "deg", "deg"),
    "mm/s": ("m/s", "mm/s", "mm/s"),
    "deg/s": ("rad/s", "deg/s", "deg/s"),
}


@lru_cache(maxsize=256)
def factor(si_unit: str, unit: str) -> float:
    """The factor from ``si_unit`` to ``unit``: value in ``unit`` = SI value x factor.

    One pint conversion per pair (cached); for multiplicative units only (no offset
    units such as degC). ``m`` -> ``mm`` is 1000.0 and ``rad`` -> ``deg`` is 180 / pi
    exactly as :func:`numpy.rad2deg` multiplies.

    Raises
    ------
    QuantityError
        The units are of different dimensions.
    """
    try:
        return float(ureg.Quantity(1.0, _unit(si_unit)).to(_unit(unit)).magnitude)
    except pint.DimensionalityError:
        raise QuantityError(f"{si_unit} is not convertible to {unit}") from None


def display_factor(unit: str) -> float:
    """The factor from the SI unit to the named display unit ``unit`` (:data:`DISPLAY_UNITS`)."""
    si, pint_unit, _ = DISPLAY_UNITS[unit]
    return factor(si, pint_unit)


def display_label(unit: str) -> str:
    """The label of the named display unit ``unit`` (``ShA`` -> ``Shore A``)."""
    return DISPLAY_UNITS[unit][2]


def display(value, unit: str):
    """SI ``value`` in the named display unit ``unit``: a float, or an array for an array.

    Parameters
    ----------
    value : float or array_like
        Value(s) in the SI unit of ``unit`` (m for mm, rad for deg, a fraction for %).
    unit : str
        A key of :data:`DISPLAY_UNITS`.

    Returns
    -------
    float or numpy.ndarray
        ``value`` times :func:`display_factor` (a float for a scalar, else an array).
    """
    f = display_factor(unit)
    if np.ndim(value) == 0:
        return float(value) * f
    return np.asarray(value, float) * f
