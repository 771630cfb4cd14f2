"""Field types of the study schema: quantities with units, and the strict section base.

Every quantity of a study file accepts a unit string (``"80 mm"``, ``"0.25 %"``,
``"23 deg/s"``) or a bare number in the field's default unit; the validator
converts it to SI. :func:`field_unit` reads a field's (study-file unit, SI
unit) back for the command line's tables and the JSON schema.
"""

from __future__ import annotations

import typing
from typing import Annotated, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from .units import QuantityError, to_si

__all__ = [
    "MAX_SEED",
    "DESIGN_UNITS",
    "PINT_UNITS",
    "SI_UNITS",
    "Strict",
    "design_value",
    "field_unit",
    "quantity",
    "unit_label",
    "vector3",
]

#: Seeds go to numpy's RandomState (Optuna's samplers) and SciPy's Sobol: 0 <= seed < 2**32.
MAX_SEED = 2**32 - 1

#: Default (display) unit of each design parameter in study files and reports.
DESIGN_UNITS = {"d_e": "mm", "d_i": "mm", "b": "mm", "t": "mm", "H": "ShA", "eps_r": "%"}
#: A design unit of :data:`DESIGN_UNITS` as pint writes it, and the SI unit it converts to.
PINT_UNITS = {"mm": "mm", "ShA": "shore_A", "%": "percent"}
SI_UNITS = {"mm": "m", "ShA": "shore_A", "%": "dimensionless"}


def quantity(default: str, si: str) -> BeforeValidator:
    """A field's validator: a number in ``default`` or a unit string, to ``si``."""

    def conv(v):
        try:
            return to_si(v, default, si)
        except QuantityError as e:
            raise ValueError(str(e)) from None

    conv.unit, conv.si = default, si  # read by field_unit
    # the JSON schema (python -m optimise schema) takes what a study file may hold
    return BeforeValidator(conv, json_schema_input_type=float | str)


def vector3(default: str, si: str) -> BeforeValidator:
    """A field's validator: three numbers in ``default`` or unit strings (or 0), to ``si``."""

    def conv(v):
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v == 0:
            return [0.0, 0.0, 0.0]
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            raise ValueError(f"expected a list of 3 values in {default} (x, y, z), got {v!r}")
        try:
            return [to_si(x, default, si) for x in v]
        except QuantityError as e:
            raise ValueError(str(e)) from None

    conv.unit, conv.si = default, si
    return BeforeValidator(
        conv,
        json_schema_input_type=Annotated[list[float | str], Field(min_length=3, max_length=3)]
        | Literal[0],
    )


def design_value(name: str):
    """The field type of design parameter ``name``, in its :data:`DESIGN_UNITS` unit."""
    unit = DESIGN_UNITS[name]
    return Annotated[float, quantity(PINT_UNITS[unit], SI_UNITS[unit])]


Mass = Annotated[float, quantity("kg", "kg")]
LengthMM = Annotated[float, quantity("mm", "m")]
Angle = Annotated[float, quantity("deg", "rad")]
Freq = Annotated[float, quantity("Hz", "Hz")]
Force = Annotated[float, quantity("N", "N")]
Torque = Annotated[float, quantity("N*m", "N*m")]
Seconds = Annotated[float, quantity("s", "s")]
Inertia = Annotated[float, quantity("kg*m^2", "kg*m^2")]
Vec3Length = Annotated[list[float], vector3("m", "m")]
Vec3Velocity = Annotated[list[float], vector3("m/s", "m/s")]
Vec3Rate = Annotated[list[float], vector3("deg/s", "rad/s")]
Vec3Angle = Annotated[list[float], vector3("deg", "rad")]
Vec3Force = Annotated[list[float], vector3("N", "N")]
Vec3Torque = Annotated[list[float], vector3("N*m", "N*m")]
Vec3Inertia = Annotated[list[float], vector3("kg*m^2", "kg*m^2")]


class Strict(BaseModel):
    """A section of a study file: unknown keys refused, frozen once validated."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


def unit_label(unit: str) -> str:
    """A pint unit string as a person writes it (``kg*m^2`` -> ``kg m^2``, ``percent`` -> %)."""
    return {"shore_A": "Shore A", "percent": "%", "dimensionless": "-"}.get(
        unit, unit.replace("*", " ")
    )


def field_unit(cls: type[BaseModel], name: str) -> tuple[str, str] | None:
    """(study-file unit, SI unit) of field ``name`` of ``cls``; None if it is no quantity."""

    def find(meta, annotation):
        for m in meta:
            f = getattr(m, "func", None)
            if isinstance(m, BeforeValidator) and hasattr(f, "unit"):
                return f.unit, f.si
        for a in typing.get_args(annotation):
            if typing.get_origin(a) is Annotated:
                got = find(a.__metadata__, a.__origin__)
            else:
                got = find((), a)
            if got:
                return got
        return None

    f = cls.model_fields[name]
    return find(f.metadata, f.annotation)
