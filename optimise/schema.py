"""The JSON schema of a study file (``python -m optimise schema``), for editors.

pydantic's schema of :class:`optimise.study.Study`, by the file's key names,
with each quantity's unit in its description and its default in that unit,
and every plain number also accepted as a number written as text.
"""

from __future__ import annotations

import json
import typing

from pydantic import BaseModel

from .fields import field_unit, unit_label
from .study import Study
from .units import from_si

__all__ = ["json_schema"]


def _models(cls: type[BaseModel], seen: dict | None = None) -> dict[str, type[BaseModel]]:
    seen = {} if seen is None else seen
    seen[cls.__name__] = cls
    for f in cls.model_fields.values():
        stack = [f.annotation]
        while stack:
            a = stack.pop()
            if isinstance(a, type) and issubclass(a, BaseModel):
                if a.__name__ not in seen:
                    _models(a, seen)
            else:
                stack.extend(typing.get_args(a))
    return seen


def _display_default(v, si: str, unit: str):
    if isinstance(v, bool) or v is None:
        return v
    if isinstance(v, (int, float)):
        return float(f"{from_si(float(v), si, unit):.10g}")
    if isinstance(v, list):
        return [_display_default(x, si, unit) for x in v]
    return v


def json_schema() -> dict:
    """JSON schema of a study file (for editors: completion, hover text, checks).

    pydantic's :meth:`~pydantic.BaseModel.model_json_schema` of :class:`Study`
    in validation mode, by the file's key names, without the keys the loader
    fills in, and with each quantity's unit: a field takes a bare number in
    that unit or a unit string, and its default is given in that unit.
    """
    schema = Study.model_json_schema(by_alias=True, mode="validation")
    for key in ("source", "sha256"):
        schema["properties"].pop(key, None)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "Study of the compliant joint workbench"
    for cname, cls in _models(Study).items():
        node = schema if cls is Study else schema["$defs"].get(cname)
        if node is None:
            continue
        for name, f in cls.model_fields.items():
            prop = node.get("properties", {}).get(f.alias or name)
            u = field_unit(cls, name)
            if prop is None or u is None:
                continue
            unit, si = u
            vector = "items" in json.dumps(prop)
            prop["description"] = (
                f"[x, y, z], each a number in {unit_label(unit)} or a quantity string "
                f"such as '1.5 {unit}' (or 0 for all three)"
                if vector
                else f"a number in {unit_label(unit)} or a quantity string such as '1.5 {unit}'"
            )
            if "default" in prop:
                prop["default"] = _display_default(prop["default"], si, unit)
    return _numeric_strings(schema)


#: A number written as text: pydantic reads it as the number (YAML 1.1 loads 5.0e7 as text).
_NUMBER_TEXT = r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*$"
_NUMBER_KEYS = ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum")


def _numeric_strings(node):
    """Let every plain ``number`` of the schema also be a number written as text."""
    if isinstance(node, list):
        return [_numeric_strings(x) for x in node]
    if not isinstance(node, dict):
        return node
    node = {k: _numeric_strings(v) for k, v in node.items()}
    if node.get("type") == "number":
        num = {"type": "number"} | {k: node.pop(k) for k in _NUMBER_KEYS if k in node}
        del node["type"]
        node["anyOf"] = [num, {"type": "string", "pattern": _NUMBER_TEXT}]
    return node
