"""Units at the edge: parse engineers' quantities into SI floats with pint.

Study and campaign files give quantities as unit strings (``"80 mm"``,
``"0.25 %"``, ``"23 deg/s"``, ``"2.3 kg"``, ``"0.31 kg m^2"``, ``"73 ShA"``)
or as bare numbers in the documented default unit of each field. Inside the
model everything is SI (H in Shore A, eps_r a fraction).
"""

from __future__ import annotations

from functools import lru_cache

import pint

__all__ = ["ureg", "to_si", "from_si", "QuantityError"]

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
            f"{value!r} has units of {q.units:~}, not convertible to {default_unit}"
        ) from None
    return float(out)


def from_si(value: float, si_unit: str, unit: str) -> float:
    """Express an SI value in ``unit`` (for reports)."""
    return float(ureg.Quantity(value, _unit(si_unit)).to(_unit(unit)).magnitude)
