"""Study files: schema, units and the one loader used by the CLI, API and tests.

A study (YAML) describes one mission's docking case and optimisation
problem. Every quantity accepts a unit string (``"80 mm"``, ``"0.25 %"``,
``"23 deg/s"``) or a bare number in the field's default unit, listed in
``docs/studies.md``. Bad input raises :class:`optimise.errors.StudyError`
naming the file, the key path, the value and what is allowed; unknown keys
are refused with the closest valid name suggested.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

import model
import uq
from model.design import BOUNDS, PARAMETERS
from uq.calibrate.apply import CalibratedModel

from .errors import InputFileError, StudyError
from .units import QuantityError, from_si, to_si
from .yamlload import load_yaml

__all__ = [
    "Study",
    "load_study",
    "parse_study",
    "load_calibration",
    "DESIGN_UNITS",
    "UNCERTAIN_INPUTS",
    "field_unit",
    "json_schema",
    "unit_label",
]

#: Seeds go to numpy's RandomState (Optuna's samplers) and SciPy's Sobol: 0 <= seed < 2**32.
MAX_SEED = 2**32 - 1

#: Default (display) unit of each design parameter in study files and reports.
DESIGN_UNITS = {"d_e": "mm", "d_i": "mm", "b": "mm", "t": "mm", "H": "ShA", "eps_r": "%"}
_SI = {"mm": "m", "ShA": "shore_A", "%": "dimensionless"}
_PINT = {"mm": "mm", "ShA": "shore_A", "%": "percent"}


def _q(default: str, si: str):
    def conv(v):
        try:
            return to_si(v, default, si)
        except QuantityError as e:
            raise ValueError(str(e)) from None

    conv.unit, conv.si = default, si  # read by the command line's tables
    # the JSON schema (python -m optimise schema) takes what a study file may hold
    return BeforeValidator(conv, json_schema_input_type=float | str)


def _v3(default: str, si: str):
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


Mass = Annotated[float, _q("kg", "kg")]
Length = Annotated[float, _q("m", "m")]
LengthMM = Annotated[float, _q("mm", "m")]
Angle = Annotated[float, _q("deg", "rad")]
Freq = Annotated[float, _q("Hz", "Hz")]
Vec3Length = Annotated[list[float], _v3("m", "m")]
Vec3Velocity = Annotated[list[float], _v3("m/s", "m/s")]
Vec3Rate = Annotated[list[float], _v3("deg/s", "rad/s")]
Vec3Angle = Annotated[list[float], _v3("deg", "rad")]
Vec3Force = Annotated[list[float], _v3("N", "N")]
Vec3Torque = Annotated[list[float], _v3("N*m", "N*m")]
Vec3Inertia = Annotated[list[float], _v3("kg*m^2", "kg*m^2")]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class Chaser(_Strict):
    """The docked moving object (chaser + joint part B), joint frame."""

    mass: Mass
    inertia_cm: Vec3Inertia
    cm_offset: Vec3Length

    @field_validator("mass")
    @classmethod
    def _pos(cls, v):
        if not v > 0:
            raise ValueError("mass must be > 0 kg")
        return v

    def mass_properties(self) -> model.MassProperties:
        return model.MassProperties(self.mass, self.inertia_cm, self.cm_offset)


_BENCH = model.Interface.bench()
Stiff15 = Annotated[float, _q("dimensionless", "dimensionless")]  # N/m^1.5 as a bare number
InertiaQ = Annotated[float, _q("kg*m^2", "kg*m^2")]


class InterfaceCfg(_Strict):
    """The probe-drogue interface (:class:`model.Interface`); defaults
    :meth:`model.Interface.bench` (every number an ASSUMPTION, see its docstring).

    Lengths in mm, the half-angle in deg, the contact stiffness k_c as a bare
    number in N/m^n, masses in kg, the drogue inertia in kg m^2.
    """

    tip_radius: LengthMM = _BENCH.tip_radius
    probe_length: LengthMM = _BENCH.shaft_length
    mouth_radius: LengthMM = _BENCH.mouth_radius
    half_angle: Angle = _BENCH.half_angle
    receptacle_radius: LengthMM = _BENCH.receptacle_radius
    receptacle_depth: LengthMM = _BENCH.receptacle_depth
    mouth_z: LengthMM = _BENCH.mouth_z
    contact_stiffness: float = _BENCH.contact_stiffness
    contact_exponent: float = _BENCH.contact_exponent
    restitution: float = _BENCH.restitution
    friction: float = _BENCH.friction
    drogue_mass: Mass = _BENCH.drogue_mass
    drogue_inertia: InertiaQ = _BENCH.drogue_inertia
    latch_penetration: LengthMM = _BENCH.latch_penetration
    latch_radius: LengthMM | None = None  # None: anywhere inside the receptacle
    backout_distance: LengthMM = _BENCH.backout_distance
    thrust: Annotated[float, _q("N", "N")] = 0.076  # axial push during the contact phase

    def build(self) -> model.Interface:
        """The :class:`model.Interface` (SI)."""
        return _BENCH.replace(
            tip_radius=self.tip_radius,
            shaft_length=self.probe_length,
            mouth_radius=self.mouth_radius,
            half_angle=self.half_angle,
            receptacle_radius=self.receptacle_radius,
            receptacle_depth=self.receptacle_depth,
            mouth_z=self.mouth_z,
            contact_stiffness=self.contact_stiffness,
            contact_exponent=self.contact_exponent,
            restitution=self.restitution,
            friction=self.friction,
            drogue_mass=self.drogue_mass,
            drogue_inertia=self.drogue_inertia,
            latch_penetration=self.latch_penetration,
            latch_radius=np.inf if self.latch_radius is None else self.latch_radius,
            backout_distance=self.backout_distance,
        )


#: Checks of the interface section: key -> (test, what is allowed).
_INTERFACE_CHECKS = {
    "half_angle": (lambda i: 0 < i.half_angle < np.pi / 2, "an angle in (0, 90) deg"),
    "receptacle_radius": (
        lambda i: 0 < i.receptacle_radius < i.mouth_radius,
        "> 0 and below mouth_radius (a receptacle wider than the mouth captures nothing)",
    ),
    "tip_radius": (
        lambda i: 0 < i.tip_radius < i.receptacle_radius,
        "> 0 and below receptacle_radius (the tip must fit the receptacle)",
    ),
    "mouth_radius": (lambda i: i.mouth_radius > 0, "> 0 mm"),
    "receptacle_depth": (lambda i: i.receptacle_depth > 0, "> 0 mm"),
    "probe_length": (lambda i: i.probe_length > 0, "> 0 mm"),
    "mouth_z": (lambda i: i.mouth_z < 0, "< 0 mm (the mouth lies toward the chaser)"),
    "contact_stiffness": (lambda i: i.contact_stiffness > 0, "> 0 (N/m^n)"),
    "contact_exponent": (lambda i: 1.0 <= i.contact_exponent <= 3.0, "in [1, 3]"),
    "restitution": (lambda i: 0 <= i.restitution <= 1, "in [0, 1]"),
    "friction": (lambda i: i.friction >= 0, ">= 0"),
    "drogue_mass": (lambda i: i.drogue_mass > 0, "> 0 kg"),
    "drogue_inertia": (lambda i: i.drogue_inertia > 0, "> 0 kg m^2"),
    "latch_penetration": (lambda i: i.latch_penetration >= 0, ">= 0 mm"),
    "latch_radius": (lambda i: i.latch_radius is None or i.latch_radius > 0, "> 0 mm"),
    "backout_distance": (lambda i: i.backout_distance > 0, "> 0 mm"),
    "thrust": (lambda i: i.thrust >= 0, ">= 0 N"),
}
_INTERFACE_DISPLAY = {"half_angle": ("rad", "deg")}


class Docking(_Strict):
    """State at latch and constant loads after it (default: Eq. 18)."""

    velocity: Vec3Velocity = [0.005, 0.0, 0.012]
    angular_rate: Vec3Rate = [0.0, float(np.deg2rad(23.0)), 0.0]
    displacement: Vec3Length = [0.0, 0.0, 0.0]
    angle: Vec3Angle = [0.0, 0.0, 0.0]
    force: Vec3Force = [0.0, 0.0, 0.0]
    torque: Vec3Torque = [0.0, 0.0, 0.0]

    def conditions(self) -> model.Conditions:
        return model.Conditions(
            velocity=np.r_[self.velocity, self.angular_rate],
            displacement=np.r_[self.displacement, self.angle],
            force=self.force,
            torque=self.torque,
        )


class LossFactorCfg(_Strict):
    eta: float = Field(0.15, ge=0.0, le=2.0)
    frequency_dependent: bool = False
    f_1: Freq = 1.0
    eta_1: float = Field(0.15, ge=0.0)
    f_2: Freq = 10.0
    eta_2: float = Field(0.24, ge=0.0)

    def build(self) -> model.LossFactor:
        return model.LossFactor(**self.model_dump())


class ModelCfg(_Strict):
    fidelity: Literal["paper", "rigid-body"] = "rigid-body"
    dofs: Literal["planar", "6dof"] = "planar"
    loss_factor: LossFactorCfg = LossFactorCfg()
    extrapolate: bool = False
    calibration: str | None = None  # calibration.json from python -m optimise calibrate


def _design_value(name: str):
    unit = DESIGN_UNITS[name]
    return Annotated[float, _q(_PINT[unit], _SI[unit])]


class DesignBounds(_Strict):
    d_e: list[_design_value("d_e")] | None = None
    d_i: list[_design_value("d_i")] | None = None
    b: list[_design_value("b")] | None = None
    t: list[_design_value("t")] | None = None
    H: list[_design_value("H")] | None = None
    eps_r: list[_design_value("eps_r")] | None = None


class DesignFixed(_Strict):
    d_e: _design_value("d_e") | None = None
    d_i: _design_value("d_i") | None = None
    b: _design_value("b") | None = None
    t: _design_value("t") | None = None
    H: _design_value("H") | None = None
    eps_r: _design_value("eps_r") | None = None


class DesignSpace(_Strict):
    """Search space: Table 1 bounds, narrowed per parameter, some frozen."""

    bounds: DesignBounds = DesignBounds()
    fixed: DesignFixed = DesignFixed()
    baseline: Literal["nominal", "prototype"] = "nominal"


class Weights(_Strict):
    F_z: float = Field(1.0, ge=0.0)
    T_y: float = Field(1.0, ge=0.0)


class ContactObjectiveCfg(_Strict):
    """The contact phase's share of the objective (Table 3's loads at contact).

    Each load term of the objective becomes ``(1 - weight) * post-latch +
    weight * contact``, both parts normalised by the baseline design's value:
    the contact part is Table 3's initial peak, F^_zi (T^_yi): the largest
    |F_z| (|T_y|) on the stator from first contact to the onset of the second
    contact episode, over the contact velocity (Eq. 21), averaged over the
    approach budget's boundary cases (:data:`optimise.problem.CONTACT_CASES`)
    at the nominal closing speed. ``rtol`` is the contact integrator's
    tolerance (tight: the polish differences the objective), ``t_max`` the
    longest simulated contact phase.
    """

    weight: float = Field(0.0, ge=0.0, lt=1.0)
    rtol: float = Field(1e-7, ge=1e-10, le=1e-5)
    t_max: Annotated[float, _q("s", "s")] = 2.0


class ObjectiveCfg(_Strict):
    """Peak normalised loads (Eq. 21), each divided by the baseline design's value."""

    mode: Literal["weighted", "minimax", "pareto"] = "weighted"
    weights: Weights = Weights()
    contact: ContactObjectiveCfg = ContactObjectiveCfg()

    @model_validator(mode="after")
    def _w(self):
        if self.weights.F_z + self.weights.T_y <= 0:
            raise ValueError("objective.weights: at least one weight must be > 0")
        return self


class FrequencyCfg(_Strict):
    """Band for the docked system's natural frequencies.

    ``min`` bounds the lowest mode (separation from the attitude controller);
    ``max`` bounds the highest of the ``max_modes`` lowest modes (Sec. 3: the
    constant loss factor holds for the first two modes below ~10 Hz).
    """

    min: Freq | None = None
    max: Freq | None = None
    max_modes: int = Field(2, ge=1, le=6)


class MisalignmentCfg(_Strict):
    """The GNC approach budget against the capture envelope of the probe-drogue.

    ``mode: computed`` (default): the design's misalignment tolerance (the
    largest centred lateral x tilt rectangle of the budget's aspect inside its
    computed capture region, :func:`model.misalignment_tolerance`) must cover
    the approach budget. ``mode: static``: the old sum, approach budget + peak
    post-latch deflection <= the stated envelope ``capture_lateral`` /
    ``capture_angular`` (Sec. 5.1), kept for comparison under the constraint
    names ``lateral_static`` / ``angular_static``.
    """

    mode: Literal["computed", "static"] = "computed"
    approach_lateral: LengthMM = 0.0
    approach_angular: Angle = 0.0
    capture_lateral: LengthMM = 0.020
    capture_angular: Angle = float(np.deg2rad(5.0))
    # resolution of the computed tolerance (see docs/studies.md)
    points_per_edge: int = Field(3, ge=2, le=9)
    iterations: int = Field(7, ge=2, le=16)
    scale_max: float = Field(3.0, gt=1.0, le=10.0)


class CaptureCfg(_Strict):
    """P(capture) under ``uncertainty.approach`` required of the robust optimum."""

    min_probability: float = Field(0.95, gt=0.0, lt=1.0)
    samples: int = Field(2000, ge=50, le=1_000_000)
    seed: int = Field(0, ge=0, le=MAX_SEED)
    # the robust search's constraint uses the first search_samples of them (None: all)
    search_samples: int | None = Field(None, ge=50, le=1_000_000)


Force = Annotated[float, _q("N", "N")]
Torque = Annotated[float, _q("N*m", "N*m")]
Seconds = Annotated[float, _q("s", "s")]


class PeakLoadCfg(_Strict):
    """Allowable peak loads after latch: max over t >= 0 of |F_z| [N] and |T_y| [N m]
    (Eq. 4 reactions on the target, not divided by the contact speed); optional each."""

    F_z: Force | None = None
    T_y: Torque | None = None


class SettlingTimeCfg(_Strict):
    """Allowable settling time t_10 [s] of F_z and T_y: the time after which the load's
    modal envelope stays below 10 % of its transient peak; optional each."""

    F_z: Seconds | None = None
    T_y: Seconds | None = None


class ConstraintsCfg(_Strict):
    frequency: FrequencyCfg = FrequencyCfg()
    misalignment: MisalignmentCfg = MisalignmentCfg()
    capture: CaptureCfg = CaptureCfg()
    axial_stroke: LengthMM | None = None
    annulus_min_width: LengthMM = 0.005
    peak_load: PeakLoadCfg = PeakLoadCfg()
    settling_time: SettlingTimeCfg = SettlingTimeCfg()


class SearchCfg(_Strict):
    trials: int = Field(300, ge=1, le=100000)
    batch: int = Field(8, ge=1, le=1024)
    seed: int = Field(0, ge=0, le=MAX_SEED)
    sampler: Literal["tpe", "nsga2"] = "tpe"
    polish: bool = True
    check_samples: int = Field(1_000_000, ge=0, le=1 << 30)
    storage: str | None = None  # SQLAlchemy URL of a shared Optuna storage; default SQLite in --out
    initial_point: bool = True  # enqueue the baseline design as the first trial


#: Uncertain inputs a study may declare (the vocabulary is :data:`uq.INPUTS`):
#: name -> (default unit in study files, SI unit, kind). ``kind`` "abs" inputs
#: default their centre to the study's nominal value; "factor" inputs multiply
#: a nominal value and default to 1.
_INPUT_UNITS = {
    "mass": ("kg", "kg"),
    "cm_x": ("mm", "m"),
    "cm_y": ("mm", "m"),
    "cm_z": ("mm", "m"),
    "velocity_x": ("mm/s", "m/s"),
    "velocity_y": ("mm/s", "m/s"),
    "velocity_z": ("mm/s", "m/s"),
    "rate_x": ("deg/s", "rad/s"),
    "rate_y": ("deg/s", "rad/s"),
    "rate_z": ("deg/s", "rad/s"),
}
UNCERTAIN_INPUTS: dict[str, tuple[str, str, str]] = {
    name: (*_INPUT_UNITS.get(name, ("dimensionless", "dimensionless")), spec.kind)
    for name, spec in uq.INPUTS.items()
}


class Distribution(_Strict):
    """One uncertain input: ``dist`` and its parameters in the input's unit.

    normal: mean (default: nominal), std. truncnorm: mean, std, low, high.
    uniform: low, high. lognormal: median (default: nominal), sigma (of log).
    """

    dist: Literal["normal", "truncnorm", "uniform", "lognormal"] | None = None
    from_calibration: str | None = None  # calibration.json: the identified scale's lognormal
    mean: float | str | None = None
    median: float | str | None = None
    std: float | str | None = None
    low: float | str | None = None
    high: float | str | None = None
    sigma: float | None = Field(None, gt=0.0)

    @model_validator(mode="after")
    def _one_source(self):
        if self.from_calibration is not None:
            given = [
                f
                for f in ("dist", "mean", "median", "std", "low", "high", "sigma")
                if getattr(self, f) is not None
            ]
            if given:
                raise ValueError(
                    f"from_calibration takes the distribution from the file; remove {given}"
                )
        elif self.dist is None:
            raise ValueError(
                "give dist (normal, truncnorm, uniform, lognormal) or from_calibration"
            )
        return self

    def frozen(self, name: str, nominal: float, file: str = "<study>", applied: str | None = None):
        """The scipy.stats distribution of input ``name`` in SI.

        ``applied`` is the study's ``model.calibration``: a ``from_calibration``
        naming the same file is centred on 1 (its median is already in the model).
        """
        if self.from_calibration is not None:
            return calibration_lognormal(self.from_calibration, file, name, applied)
        unit, si, kind = UNCERTAIN_INPUTS[name]
        centre = 1.0 if kind == "factor" else nominal
        d = self.frozen_as(f"uncertainty.inputs.{name}", unit, si, centre, file)
        positive = uq.INPUTS[name].positive
        if positive and d.ppf(1e-7) <= 0:
            raise StudyError(
                file,
                f"uncertainty.inputs.{name}",
                self.model_dump(exclude_none=True),
                f"{name} must stay > 0: this distribution puts probability on values <= 0 "
                "(use truncnorm or lognormal)",
            )
        return d

    def frozen_as(self, key: str, unit: str, si: str, centre: float, file: str = "<study>"):
        """The scipy.stats distribution (SI) of a quantity at ``key`` given in ``unit``."""
        from scipy import stats

        def val(field, default=None):
            v = getattr(self, field)
            if v is None:
                if default is None:
                    raise StudyError(
                        file, f"{key}.{field}", ..., f"required for dist {self.dist!r}"
                    )
                return default
            try:
                out = to_si(v, unit, si)
            except QuantityError as e:
                raise StudyError(file, f"{key}.{field}", v, str(e)) from None
            if not np.isfinite(out):
                raise StudyError(file, f"{key}.{field}", v, "a finite number (not NaN or infinite)")
            return out

        if self.dist == "normal":
            mu, sd = val("mean", centre), val("std")
            if not sd > 0:
                raise StudyError(file, f"{key}.std", self.std, "must be > 0")
            d = stats.norm(mu, sd)
        elif self.dist == "truncnorm":
            mu, sd, lo, hi = val("mean", centre), val("std"), val("low"), val("high")
            if not sd > 0 or not lo < hi:
                raise StudyError(
                    file, key, self.model_dump(exclude_none=True), "needs std > 0 and low < high"
                )
            d = stats.truncnorm((lo - mu) / sd, (hi - mu) / sd, loc=mu, scale=sd)
        elif self.dist == "uniform":
            lo, hi = val("low"), val("high")
            if not lo < hi:
                raise StudyError(file, key, self.model_dump(exclude_none=True), "needs low < high")
            d = stats.uniform(lo, hi - lo)
        else:
            med = val("median", centre)
            if self.sigma is None:
                raise StudyError(file, f"{key}.sigma", ..., "required for dist 'lognormal'")
            if not med > 0:
                raise StudyError(file, f"{key}.median", self.median, "must be > 0")
            d = stats.lognorm(self.sigma, scale=med)
        return d


class SensitivityCfg(_Strict):
    base_samples: int = Field(4096, ge=64, le=1 << 22)
    bootstrap: int = Field(200, ge=10, le=100_000)
    confidence: float = Field(0.95, gt=0.5, lt=1.0)
    convergence_tol: float = Field(0.05, gt=0.0)
    design_space: bool = True
    seed: int = Field(0, ge=0, le=MAX_SEED)

    @field_validator("base_samples")
    @classmethod
    def _pow2(cls, v):
        if v & (v - 1):
            raise ValueError(f"must be a power of two (e.g. {1 << (v.bit_length() - 1)})")
        return v


class RobustnessCfg(_Strict):
    samples: int = Field(100_000, ge=100, le=100_000_000)
    seed: int = Field(0, ge=0, le=MAX_SEED)


class RobustCfg(_Strict):
    enabled: bool = False
    quantile: float = Field(0.95, gt=0.5, lt=1.0)
    max_violation_probability: float = Field(0.05, gt=0.0, lt=0.5)
    samples: int = Field(512, ge=32, le=1_000_000)
    trials: int = Field(160, ge=8, le=100_000)
    check_samples: int = Field(2048, ge=0, le=1 << 24)
    # the seed of the search samples; None: search.seed + 1
    seed: int | None = Field(None, ge=0, le=MAX_SEED)

    def sample_seed(self, search_seed: int) -> int:
        """The seed of the robust search's input samples (default ``search.seed + 1``)."""
        return search_seed + 1 if self.seed is None else self.seed


class BackendCfg(_Strict):
    name: Literal["loky", "sequential", "dask"] = "loky"
    workers: int = Field(2, ge=1, le=1024)
    chunk: int = Field(1 << 15, ge=256, le=1 << 24)
    scheduler: str | None = None  # dask scheduler address; None starts a LocalCluster


#: Approach state at first contact: name -> (default unit in study files, SI unit).
APPROACH_UNITS = {
    "lateral": ("mm", "m"),
    "tilt": ("deg", "rad"),
    "lateral_velocity": ("mm/s", "m/s"),
    "axial_velocity": ("mm/s", "m/s"),
    "tilt_rate": ("deg/s", "rad/s"),
}


class ApproachCfg(_Strict):
    """Dispersion of the approach state at first contact (the GNC's), for P(capture).

    Each entry is a :class:`Distribution` in mm, deg, mm/s, deg/s; an entry
    left out is held at its nominal value (``nominal_*``; 0 except the closing
    speed, which defaults to the docking section's axial velocity).
    """

    lateral: Distribution | None = None
    tilt: Distribution | None = None
    lateral_velocity: Distribution | None = None
    axial_velocity: Distribution | None = None
    tilt_rate: Distribution | None = None

    def frozen(self, nominal: dict[str, float], file: str = "<study>") -> dict:
        """name -> scipy.stats distribution (SI), or the nominal float when not dispersed."""
        out = {}
        for name, (unit, si) in APPROACH_UNITS.items():
            d = getattr(self, name)
            if d is None:
                out[name] = float(nominal[name])
            else:
                out[name] = d.frozen_as(
                    f"uncertainty.approach.{name}", unit, si, nominal[name], file
                )
        return out


class UncertaintyCfg(_Strict):
    inputs: dict[str, Distribution]
    approach: ApproachCfg | None = None
    sensitivity: SensitivityCfg | None = SensitivityCfg()
    robustness: RobustnessCfg | None = RobustnessCfg()
    robust: RobustCfg = RobustCfg()
    backend: BackendCfg = BackendCfg()


class Study(_Strict):
    """A validated study; every number in SI."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    chaser: Chaser
    docking: Docking = Docking()
    model: ModelCfg = Field(ModelCfg(), alias="model")
    design: DesignSpace = DesignSpace()
    objective: ObjectiveCfg = ObjectiveCfg()
    constraints: ConstraintsCfg = ConstraintsCfg()
    interface: InterfaceCfg = InterfaceCfg()
    search: SearchCfg = SearchCfg()
    uncertainty: UncertaintyCfg | None = None
    # filled in by the loader
    source: str = ""
    sha256: str = ""

    # -- derived -------------------------------------------------------
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the six parameters in SI, after narrowing and fixing."""
        lo = np.array([BOUNDS[p][0] for p in PARAMETERS])
        hi = np.array([BOUNDS[p][1] for p in PARAMETERS])
        for j, p in enumerate(PARAMETERS):
            b = getattr(self.design.bounds, p)
            if b is not None:
                lo[j], hi[j] = b
            f = getattr(self.design.fixed, p)
            if f is not None:
                lo[j] = hi[j] = f
        return lo, hi

    def free(self) -> np.ndarray:
        lo, hi = self.bounds()
        return hi > lo

    def baseline(self) -> model.JointDesign:
        return getattr(model.JointDesign, self.design.baseline)()

    # -- the UQ layer's objects ----------------------------------------
    def nominal(self) -> uq.Nominal:
        """The nominal model inputs the uncertain inputs perturb."""
        return uq.Nominal(
            self.chaser.mass_properties(), self.docking.conditions(), self.model.loss_factor.eta
        )

    def uncertain_inputs(self) -> uq.UncertainInputs:
        """The ``uncertainty.inputs`` section as :class:`uq.UncertainInputs` (SI)."""
        if self.uncertainty is None:
            raise StudyError(self.source, "uncertainty", ..., "the study declares no uncertainty")
        nom = self.nominal()
        return uq.UncertainInputs(
            [
                uq.UncertainInput(n, d.frozen(n, nom.value(n), self.source, self.model.calibration))
                for n, d in self.uncertainty.inputs.items()
            ],
            nom,
        )

    def approach_nominal(self) -> dict[str, float]:
        """Nominal approach at first contact (SI): aligned, closing at the docking speed."""
        return {
            "lateral": 0.0,
            "tilt": 0.0,
            "lateral_velocity": 0.0,
            "axial_velocity": float(self.docking.velocity[2]),
            "tilt_rate": 0.0,
        }

    def approach_dispersion(self) -> dict:
        """``uncertainty.approach`` frozen (SI): name -> distribution or nominal float."""
        nom = self.approach_nominal()
        if self.uncertainty is None or self.uncertainty.approach is None:
            return nom
        return self.uncertainty.approach.frozen(nom, self.source)

    def backend(self, override: str | None = None) -> uq.Backend:
        """The joblib backend of the UQ steps (``--backend`` overrides the name)."""
        b = self.uncertainty.backend if self.uncertainty is not None else BackendCfg()
        return uq.Backend(override or b.name, b.workers, b.scheduler, b.chunk)


# ----------------------------------------------------------------------------
# units of the fields and the JSON schema of a study file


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


def _check_keys(data: Any, cls: type[BaseModel], path: str, file: str) -> None:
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
                    _check_keys(v2, vcls, f"{path}{key}.{k2}.", file)
            continue
        sub = _model_of(ann)
        if sub is not None:
            _check_keys(val, sub, f"{path}{key}.", file)


# ----------------------------------------------------------------------------
# every number finite, every quantity in its physical and sanity range

_DEG = float(np.rad2deg(1.0))

#: Physical and sanity ranges (SI) checked before any work: key path (``[i]`` for each
#: element of a vector) -> (low, high, low inclusive, display unit, SI -> display factor).
#: Physical: masses, inertias, lengths, widths, frequencies > 0. Sanity: magnitudes far
#: beyond any CubeSat docking case (a 1e300 kg chaser) are refused rather than run to
#: overflowing, all-infeasible results. The table is docs/studies.md's.
RANGES: dict[str, tuple[float, float, bool, str, float]] = {
    "chaser.mass": (0.0, 1e4, False, "kg", 1.0),
    "chaser.inertia_cm[]": (0.0, 1e4, False, "kg m^2", 1.0),
    "chaser.cm_offset[]": (-10.0, 10.0, True, "m", 1.0),
    "docking.velocity[]": (-1.0, 1.0, True, "mm/s", 1e3),
    "docking.angular_rate[]": (-np.deg2rad(360.0), np.deg2rad(360.0), True, "deg/s", _DEG),
    "docking.displacement[]": (-0.1, 0.1, True, "mm", 1e3),
    "docking.angle[]": (-np.deg2rad(45.0), np.deg2rad(45.0), True, "deg", _DEG),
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
    "constraints.misalignment.approach_lateral": (0.0, 1.0, True, "mm", 1e3),
    "constraints.misalignment.approach_angular": (0.0, np.pi / 2, True, "deg", _DEG),
    "constraints.misalignment.capture_lateral": (0.0, 1.0, False, "mm", 1e3),
    "constraints.misalignment.capture_angular": (0.0, np.pi / 2, False, "deg", _DEG),
    "constraints.axial_stroke": (0.0, 1.0, False, "mm", 1e3),
    "constraints.annulus_min_width": (0.0, 0.1, False, "mm", 1e3),
    "interface.tip_radius": (0.0, 1.0, False, "mm", 1e3),
    "interface.probe_length": (0.0, 1.0, False, "mm", 1e3),
    "interface.mouth_radius": (0.0, 1.0, False, "mm", 1e3),
    "interface.receptacle_radius": (0.0, 1.0, False, "mm", 1e3),
    "interface.receptacle_depth": (0.0, 1.0, False, "mm", 1e3),
    "interface.mouth_z": (-1.0, 0.0, True, "mm", 1e3),
    "interface.contact_stiffness": (0.0, 1e13, False, "N/m^n", 1.0),
    "interface.friction": (0.0, 10.0, True, "", 1.0),
    "interface.drogue_mass": (0.0, 1e3, False, "kg", 1.0),
    "interface.drogue_inertia": (0.0, 1e3, False, "kg m^2", 1.0),
    "interface.latch_penetration": (0.0, 1.0, True, "mm", 1e3),
    "interface.latch_radius": (0.0, 1.0, False, "mm", 1e3),
    "interface.backout_distance": (0.0, 1.0, False, "mm", 1e3),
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


def _finite_and_ranges(study: Study, file: str) -> None:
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
            [v * 1e3 for v in d.velocity],
            f"a non-zero contact velocity: {study.model.dofs} docking needs {which} "
            "component non-zero (mm/s, deg/s), else every load is zero",
        )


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


def _range_checks(study: Study, file: str) -> None:
    _finite_and_ranges(study, file)
    for p in PARAMETERS:
        lo_t, hi_t = BOUNDS[p]
        unit = DESIGN_UNITS[p]
        scale = {"mm": 1e3, "ShA": 1.0, "%": 100.0}[unit]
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
            f"{w * 1e3:g} mm",
            f"no design is possible: the largest annulus width (d_e,max - d_i,min)/2 is "
            f"{(hi[0] - lo[1]) / 2 * 1e3:g} mm",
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
            f"{m.approach_lateral * 1e3:g} mm",
            f"must be below the capture envelope {m.capture_lateral * 1e3:g} mm",
        )
    if m.approach_angular >= m.capture_angular:
        raise StudyError(
            file,
            "constraints.misalignment.approach_angular",
            f"{np.rad2deg(m.approach_angular):g} deg",
            f"must be below the capture envelope {np.rad2deg(m.capture_angular):g} deg",
        )
    iface = study.interface
    for key, (ok, allowed) in _INTERFACE_CHECKS.items():
        if not ok(iface):
            v = getattr(iface, key)
            if key in _INTERFACE_DISPLAY:
                v = f"{np.rad2deg(v):g} deg"
            elif key in ("contact_stiffness", "contact_exponent", "restitution", "friction"):
                pass
            elif isinstance(v, float) and key not in ("drogue_mass", "drogue_inertia", "thrust"):
                v = f"{v * 1e3:g} mm"
            raise StudyError(file, f"interface.{key}", v, allowed)
    try:
        iface.build()
    except model.ContactParameterError as e:
        raise StudyError(file, "interface", ..., str(e)) from None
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
            dist.frozen(name, nominal_input(study, name), file, study.model.calibration)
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


def nominal_input(study: Study, name: str) -> float:
    """The study's nominal value of uncertain input ``name`` (SI; 1 for factors)."""
    return study.nominal().value(name)


def _fmt_loc(loc) -> str:
    return ".".join(str(x) for x in loc if not isinstance(x, int)) + "".join(
        f"[{x}]" for x in loc if isinstance(x, int)
    )


def parse_study(data: Any, file: str = "<study>", sha256: str = "") -> Study:
    """Validate a study given as a dict (e.g. parsed YAML); raise StudyError."""
    if not isinstance(data, dict):
        raise StudyError(file, "", type(data).__name__, "a study file must be a YAML mapping")
    _check_keys(data, Study, "", file)
    try:
        study = Study.model_validate({**data, "source": str(file), "sha256": sha256})
    except ValidationError as e:
        err = e.errors()[0]
        loc = _fmt_loc(err["loc"])
        value = err.get("input", ...)
        if err["type"] == "missing":
            value = ...
        msg = err["msg"].removeprefix("Value error, ")
        if loc.endswith("seed"):
            msg += " (a seed is what numpy's RandomState takes: 0 <= seed < 2**32)"
        raise StudyError(file, loc, value, msg) from None
    _range_checks(study, file)
    return study


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (YAML). The one loader of the project."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise StudyError(str(p), "", ..., "file not found") from None
    except OSError as e:
        raise StudyError(str(p), "", ..., f"cannot read: {e.strerror}") from None
    try:
        data = load_yaml(raw, str(p))
    except InputFileError as e:
        raise StudyError(e.file, e.key, e.value, e.allowed) from None
    return parse_study(data, str(p), hashlib.sha256(raw).hexdigest())


def _calibration_path(path: str | Path, study_file: str) -> Path:
    p = Path(path)
    return p if p.is_absolute() else Path(study_file).parent / p


def _read_calibration(path: str | Path, study_file: str, key: str) -> tuple[dict, Path]:
    """The record of a calibration.json named at ``key`` of a study, and its path."""
    p = _calibration_path(path, study_file)
    try:
        rec = json.loads(p.read_text())
        rec["parameters"]["k_z"]["scale"]
    except FileNotFoundError:
        raise StudyError(
            study_file,
            key,
            str(path),
            f"calibration file {p} not found (run python -m optimise calibrate)",
        ) from None
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        raise StudyError(
            study_file,
            key,
            str(path),
            "not a calibration.json written by python -m optimise calibrate",
        ) from None
    return rec, p


def load_calibration(path: str | Path, study_file: str) -> CalibratedModel:
    """The calibration a study's ``model.calibration`` names, as model changes."""
    rec, p = _read_calibration(path, study_file, "model.calibration")
    return CalibratedModel(rec, str(p))


#: uncertain inputs a calibration's identified scales can feed (``from_calibration``)
FROM_CALIBRATION = ("k_x", "k_z", "k_theta")


def calibration_lognormal(path: str, study_file: str, name: str, applied: str | None = None):
    """``uncertainty.inputs.<name>: {from_calibration: path}`` as a scipy.stats lognormal.

    The factor on the estimator's ``name`` is ``median * exp(sigma N(0, 1))`` with
    ``median`` and ``sigma`` stored under ``lognormal_inputs.<name>`` of the file
    (``CalibrationResult.lognormal``). When the study's ``model.calibration`` is the
    same file, the identified scale is already applied to the model and the factor
    is centred on 1 (only the uncertainty is added).
    """
    from scipy import stats

    key = f"uncertainty.inputs.{name}.from_calibration"
    if name not in FROM_CALIBRATION:
        raise StudyError(
            study_file, key, path, f"only {', '.join(FROM_CALIBRATION)} can come from a calibration"
        )
    rec, p = _read_calibration(path, study_file, key)
    ent = (rec.get("lognormal_inputs") or {}).get(name) or {}
    sigma, median = ent.get("sigma"), ent.get("median")
    if not ent.get("identified") or sigma is None or median is None:
        raise StudyError(
            study_file,
            key,
            path,
            f"the campaign of {p} did not identify {name} (lognormal_inputs.{name}.identified "
            "is false): give the input a distribution instead",
        )
    if not (math.isfinite(sigma) and sigma > 0 and math.isfinite(median) and median > 0):
        raise StudyError(
            study_file, key, path, f"lognormal_inputs.{name} needs finite median > 0 and sigma > 0"
        )
    if applied is not None and _calibration_path(applied, study_file).resolve() == p.resolve():
        median = 1.0
    return stats.lognorm(float(sigma), scale=float(median))
