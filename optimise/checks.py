"""The loader's checks of a study beyond its schema: keys, finite numbers, ranges, rules.

Before validation, :func:`check_keys` refuses unknown keys (with the closest
valid name suggested) and booleans given for numbers; after it,
:func:`check_study` requires every number finite, every quantity inside
:data:`RANGES` (docs/studies.md's table) and the cross-field rules (bounds may
only narrow Table 1, envelopes above budgets, a contact velocity, ...). Each
raises :class:`optimise.input_errors.StudyError` naming the key path.
"""

from __future__ import annotations

import difflib
import types
import typing
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel

import model
from model.design import BOUNDS, PARAMETERS

from .calibration_file import load_calibration
from .fields import DESIGN_UNITS
from .input_errors import StudyError
from .interface import check_interface
from .uncertainty import UNCERTAIN_INPUTS
from .units import display, display_factor, to_si

__all__ = ["RANGES", "check_keys", "check_study"]

# ----------------------------------------------------------------------------
# unknown keys, with suggestions


def _model_of(annotation) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        for a in typing.get_args(annotation):
            m = _model_of(a)
            if m is not None:
                return m
    return None


def check_keys(data: Any, cls: type[BaseModel], path: str, file: str) -> None:
    """Refuse unknown keys and booleans for numbers in a raw section, recursively.

    ``data`` is the mapping of section ``cls`` at key path ``path`` (``""`` for the
    study); an unknown key is named with the closest valid one.
    """
    if not isinstance(data, dict):
        return
    names = {}
    for fname, info in cls.model_fields.items():
        if fname in ("source", "sha256"):
            continue
        names[info.alias or fname] = info
    for key, val in data.items():
        if not isinstance(key, str) or key not in names:
            close = difflib.get_close_matches(str(key), list(names), n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise StudyError(
                file, f"{path}{key}", ..., f"unknown key{hint} Valid keys here: {sorted(names)}"
            )
        ann = names[key].annotation
        if isinstance(val, bool) and _bool_as_number(ann):
            raise StudyError(file, f"{path}{key}", val, "a number, not a boolean (true/false)")
        if typing.get_origin(ann) is dict and isinstance(val, dict):
            vcls = typing.get_args(ann)[1]
            if key == "inputs":
                from_vocab = list(UNCERTAIN_INPUTS)
                for k2, v2 in val.items():
                    if k2 not in UNCERTAIN_INPUTS:
                        close = difflib.get_close_matches(str(k2), from_vocab, n=1, cutoff=0.5)
                        hint = f"; did you mean {close[0]!r}?" if close else ""
                        raise StudyError(
                            file,
                            f"{path}{key}.{k2}",
                            ...,
                            f"unknown uncertain input{hint} Valid inputs: {from_vocab}",
                        )
                    check_keys(v2, vcls, f"{path}{key}.{k2}.", file)
            continue
        sub = _model_of(ann)
        if sub is not None:
            check_keys(val, sub, f"{path}{key}.", file)


def _bool_as_number(ann) -> bool:
    """True when a field annotation takes a number but not a bool."""

    def flat(a):
        origin = typing.get_origin(a)
        if origin is Annotated:
            return flat(typing.get_args(a)[0])
        if origin in (typing.Union, types.UnionType):
            return [x for y in typing.get_args(a) for x in flat(y)]
        return [a]

    kinds = flat(ann)
    return bool not in kinds and any(k in (int, float) for k in kinds)


# ----------------------------------------------------------------------------
# every number finite, every quantity in its physical and sanity range

_MM, _MM_S, _DEG = display_factor("mm"), display_factor("mm/s"), display_factor("deg")

#: Physical and sanity ranges (SI) checked before any work: key path (``[i]`` for each
#: element of a vector) -> (low, high, low inclusive, display unit, SI -> display factor).
#: Physical: masses, inertias, lengths, widths, frequencies > 0. Sanity: magnitudes far
#: beyond any CubeSat docking case (a 1e300 kg chaser) are refused rather than run to
#: overflowing, all-infeasible results. The table is docs/studies.md's.
RANGES: dict[str, tuple[float, float, bool, str, float]] = {
    "chaser.mass": (0.0, 1e4, False, "kg", 1.0),
    "chaser.inertia_cm[]": (0.0, 1e4, False, "kg m^2", 1.0),
    "chaser.cm_offset[]": (-10.0, 10.0, True, "m", 1.0),
    "docking.velocity[]": (-1.0, 1.0, True, "mm/s", _MM_S),
    "docking.angular_rate[]": (
        -to_si(360.0, "deg", "rad"),
        to_si(360.0, "deg", "rad"),
        True,
        "deg/s",
        _DEG,
    ),
    "docking.displacement[]": (-0.1, 0.1, True, "mm", _MM),
    "docking.angle[]": (-to_si(45.0, "deg", "rad"), to_si(45.0, "deg", "rad"), True, "deg", _DEG),
    "docking.force[]": (-1e3, 1e3, True, "N", 1.0),
    "docking.torque[]": (-1e3, 1e3, True, "N m", 1.0),
    "model.loss_factor.f_1": (0.0, 1e4, False, "Hz", 1.0),
    "model.loss_factor.f_2": (0.0, 1e4, False, "Hz", 1.0),
    "model.loss_factor.eta_1": (0.0, 2.0, True, "", 1.0),
    "model.loss_factor.eta_2": (0.0, 2.0, True, "", 1.0),
    "objective.weights.F_z": (0.0, 1e6, True, "", 1.0),
    "objective.weights.T_y": (0.0, 1e6, True, "", 1.0),
    "constraints.frequency.min": (0.0, 1e4, False, "Hz", 1.0),
    "constraints.frequency.max": (0.0, 1e4, False, "Hz", 1.0),
    "constraints.misalignment.approach_lateral": (0.0, 1.0, True, "mm", _MM),
    "constraints.misalignment.approach_angular": (
        0.0,
        to_si(90.0, "deg", "rad"),
        True,
        "deg",
        _DEG,
    ),
    "constraints.misalignment.capture_lateral": (0.0, 1.0, False, "mm", _MM),
    "constraints.misalignment.capture_angular": (
        0.0,
        to_si(90.0, "deg", "rad"),
        False,
        "deg",
        _DEG,
    ),
    "constraints.axial_stroke": (0.0, 1.0, False, "mm", _MM),
    "constraints.annulus_min_width": (0.0, 0.1, False, "mm", _MM),
    "interface.tip_radius": (0.0, 1.0, False, "mm", _MM),
    "interface.probe_length": (0.0, 1.0, False, "mm", _MM),
    "interface.mouth_radius": (0.0, 1.0, False, "mm", _MM),
    "interface.receptacle_radius": (0.0, 1.0, False, "mm", _MM),
    "interface.receptacle_depth": (0.0, 1.0, False, "mm", _MM),
    "interface.mouth_z": (-1.0, 0.0, True, "mm", _MM),
    "interface.contact_stiffness": (0.0, 1e13, False, "N/m^n", 1.0),
    "interface.friction": (0.0, 10.0, True, "", 1.0),
    "interface.drogue_mass": (0.0, 1e3, False, "kg", 1.0),
    "interface.drogue_inertia": (0.0, 1e3, False, "kg m^2", 1.0),
    "interface.latch_penetration": (0.0, 1.0, True, "mm", _MM),
    "interface.latch_radius": (0.0, 1.0, False, "mm", _MM),
    "interface.backout_distance": (0.0, 1.0, False, "mm", _MM),
    "interface.thrust": (0.0, 1e3, True, "N", 1.0),
}


def _numbers(obj, path: str = ""):
    """(key path, value) of every float in a validated model, lists indexed ``[i]``."""
    if isinstance(obj, BaseModel):
        for name in type(obj).model_fields:
            if name in ("source", "sha256"):
                continue
            yield from _numbers(getattr(obj, name), f"{path}{name}.")
    elif isinstance(obj, dict):
        for k, v in obj.items():
            yield from _numbers(v, f"{path}{k}.")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            yield from _numbers(v, f"{path.rstrip('.')}[{i}].")
    elif isinstance(obj, float):
        yield path.rstrip("."), obj


def _fmt_range(lo, hi, closed, unit, k) -> str:
    a, b = lo * k, hi * k
    return f"{'[' if closed else '('}{a:.6g}, {b:.6g}] {unit}".rstrip()


def _finite_and_ranges(study: BaseModel, file: str) -> None:
    """Every number finite and every quantity inside :data:`RANGES`; raise StudyError."""
    for key, v in _numbers(study):
        if not np.isfinite(v):
            raise StudyError(file, key, v, "a finite number (not NaN or infinite)")
        base = key.split("[")[0] + ("[]" if "[" in key else "")
        if base not in RANGES:
            continue
        lo, hi, closed, unit, k = RANGES[base]
        if not ((lo <= v if closed else lo < v) and v <= hi):
            shown = f"{v * k:.6g} {unit}".rstrip() if unit else v
            raise StudyError(
                file,
                key,
                shown,
                f"must lie in {_fmt_range(lo, hi, closed, unit, k)}, i.e. "
                f"{'>=' if closed else '>'} {lo * k:.6g} and <= {hi * k:.6g} "
                "(physical and sanity range, docs/studies.md)",
            )
    d = study.docking
    used = (
        [d.velocity[0], d.velocity[2], d.angular_rate[1]]
        if study.model.dofs == "planar"
        else [*d.velocity, *d.angular_rate]
    )
    if not any(u != 0 for u in used):
        which = "x, z velocity or the y angular rate" if study.model.dofs == "planar" else "any"
        raise StudyError(
            file,
            "docking.velocity",
            [display(v, "mm/s") for v in d.velocity],
            f"a non-zero contact velocity: {study.model.dofs} docking needs {which} "
            "component non-zero (mm/s, deg/s), else every load is zero",
        )


# ----------------------------------------------------------------------------
# the study as a whole


def check_study(study: BaseModel, file: str) -> None:
    """Every number finite and in :data:`RANGES`, then the rules across fields.

    ``study`` is the validated :class:`optimise.study.Study` (the loader, its one
    caller, passes it; this module does not import it back).
    """
    _finite_and_ranges(study, file)
    for p in PARAMETERS:
        lo_t, hi_t = BOUNDS[p]
        unit = DESIGN_UNITS[p]
        scale = display_factor(unit)
        b = getattr(study.design.bounds, p)
        if b is not None:
            if len(b) != 2 or not b[0] < b[1]:
                raise StudyError(
                    file,
                    f"design.bounds.{p}",
                    [v * scale for v in b],
                    f"a [low, high] pair with low < high, in {unit}",
                )
            if b[0] < lo_t * (1 - 1e-9) or b[1] > hi_t * (1 + 1e-9):
                raise StudyError(
                    file,
                    f"design.bounds.{p}",
                    [round(v * scale, 6) for v in b],
                    f"bounds may only narrow Table 1: [{lo_t * scale:g}, {hi_t * scale:g}] {unit}",
                )
        f = getattr(study.design.fixed, p)
        if f is not None:
            lo, hi = b if b is not None else (lo_t, hi_t)
            if not (lo * (1 - 1e-9) <= f <= hi * (1 + 1e-9)):
                raise StudyError(
                    file,
                    f"design.fixed.{p}",
                    round(f * scale, 6),
                    f"must lie in [{lo * scale:g}, {hi * scale:g}] {unit}",
                )
    lo, hi = study.bounds()
    w = study.constraints.annulus_min_width
    if hi[0] - lo[1] < 2 * w:
        raise StudyError(
            file,
            "constraints.annulus_min_width",
            f"{display(w, 'mm'):g} mm",
            f"no design is possible: the largest annulus width (d_e,max - d_i,min)/2 is "
            f"{display((hi[0] - lo[1]) / 2, 'mm'):g} mm",
        )
    fc = study.constraints.frequency
    if fc.min is not None and fc.max is not None and not fc.min < fc.max:
        raise StudyError(
            file, "constraints.frequency", {"min": fc.min, "max": fc.max}, "min must be < max"
        )
    for key, v in (("min", fc.min), ("max", fc.max)):
        if v is not None and not v > 0:
            raise StudyError(file, f"constraints.frequency.{key}", v, "a frequency > 0 Hz")
    m = study.constraints.misalignment
    for key in ("approach_lateral", "approach_angular"):
        if getattr(m, key) < 0:
            raise StudyError(file, f"constraints.misalignment.{key}", getattr(m, key), ">= 0")
    if m.approach_lateral >= m.capture_lateral:
        raise StudyError(
            file,
            "constraints.misalignment.approach_lateral",
            f"{display(m.approach_lateral, 'mm'):g} mm",
            f"must be below the capture envelope {display(m.capture_lateral, 'mm'):g} mm",
        )
    if m.approach_angular >= m.capture_angular:
        raise StudyError(
            file,
            "constraints.misalignment.approach_angular",
            f"{display(m.approach_angular, 'deg'):g} deg",
            f"must be below the capture envelope {display(m.capture_angular, 'deg'):g} deg",
        )
    check_interface(study.interface, file)
    if study.constraints.axial_stroke is not None and not study.constraints.axial_stroke > 0:
        raise StudyError(file, "constraints.axial_stroke", study.constraints.axial_stroke, "> 0")
    for section, units in (("peak_load", {"F_z": "N", "T_y": "N m"}), ("settling_time", None)):
        cfg = getattr(study.constraints, section)
        for load in ("F_z", "T_y"):
            v = getattr(cfg, load)
            unit = "s" if units is None else units[load]
            if v is not None and not (np.isfinite(v) and v > 0):
                raise StudyError(
                    file, f"constraints.{section}.{load}", f"{v:g} {unit}", f"finite and > 0 {unit}"
                )
    try:
        study.chaser.mass_properties()
    except model.MassPropertiesError as e:
        raise StudyError(file, "chaser", ..., str(e)) from None
    if study.uncertainty is not None:
        if not study.uncertainty.inputs:
            raise StudyError(file, "uncertainty.inputs", {}, "declare at least one uncertain input")
        for name, dist in study.uncertainty.inputs.items():
            dist.frozen(name, study.nominal().value(name), file, study.model.calibration)
        study.approach_dispersion()
        if "inertia_scale" in study.uncertainty.inputs and any(
            f"inertia_{a}" in study.uncertainty.inputs for a in "xyz"
        ):
            raise StudyError(
                file,
                "uncertainty.inputs.inertia_scale",
                ...,
                "give either inertia_scale or per-axis inertia_x/y/z, not both",
            )
    if study.model.calibration is not None:
        load_calibration(study.model.calibration, file)
    cc = study.constraints.capture
    if cc.search_samples is not None and cc.search_samples > cc.samples:
        raise StudyError(
            file,
            "constraints.capture.search_samples",
            cc.search_samples,
            f"<= constraints.capture.samples = {cc.samples}",
        )
    oc = study.objective.contact
    if oc.weight > 0 and not (m.approach_lateral > 0 and m.approach_angular > 0):
        raise StudyError(
            file,
            "objective.contact.weight",
            oc.weight,
            "0 unless constraints.misalignment.approach_lateral and approach_angular are > 0 "
            "(the contact loads are taken over the approach budget's boundary cases)",
        )
    if oc.weight > 0 and not oc.t_max > 0:
        raise StudyError(file, "objective.contact.t_max", f"{oc.t_max:g} s", "> 0 s")
    if study.objective.mode == "pareto" and study.search.sampler != "nsga2":
        raise StudyError(
            file,
            "search.sampler",
            study.search.sampler,
            "objective.mode 'pareto' needs sampler 'nsga2'",
        )
