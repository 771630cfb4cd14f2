"""Study files: the schema of a study and the one loader used by the CLI, API and tests.

A study (YAML) describes one mission's docking case and optimisation
problem. Every quantity accepts a unit string (``"80 mm"``, ``"0.25 %"``,
``"23 deg/s"``) or a bare number in the field's default unit, listed in
``docs/studies.md`` (the field types: :mod:`optimise.fields`). Bad input
raises :class:`optimise.input_errors.StudyError` naming the file, the key path, the
value and what is allowed; unknown keys are refused with the closest valid
name suggested (the checks: :mod:`optimise.checks`). The ``interface`` and
``uncertainty`` sections have modules of their own (:mod:`optimise.interface`,
:mod:`optimise.uncertainty`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

import model
import uq
from model.design import BOUNDS, PARAMETERS

from .checks import check_keys, check_study
from .fields import (
    MAX_SEED,
    Angle,
    Force,
    Freq,
    LengthMM,
    Mass,
    Seconds,
    Strict,
    Torque,
    Vec3Angle,
    Vec3Force,
    Vec3Inertia,
    Vec3Length,
    Vec3Rate,
    Vec3Torque,
    Vec3Velocity,
    design_value,
)
from .input_errors import InputFileError, StudyError
from .interface import InterfaceCfg
from .uncertainty import BackendCfg, UncertaintyCfg
from .yamlload import load_yaml

__all__ = ["Study", "load_study", "nominal_input", "parse_study"]


class Chaser(Strict):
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


class Docking(Strict):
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


class LossFactorCfg(Strict):
    eta: float = Field(0.15, ge=0.0, le=2.0)
    frequency_dependent: bool = False
    f_1: Freq = 1.0
    eta_1: float = Field(0.15, ge=0.0)
    f_2: Freq = 10.0
    eta_2: float = Field(0.24, ge=0.0)

    def build(self) -> model.LossFactor:
        return model.LossFactor(**self.model_dump())


class ModelCfg(Strict):
    fidelity: Literal["paper", "rigid-body"] = "rigid-body"
    dofs: Literal["planar", "6dof"] = "planar"
    loss_factor: LossFactorCfg = LossFactorCfg()
    extrapolate: bool = False
    calibration: str | None = None  # calibration.json from python -m optimise calibrate


class DesignBounds(Strict):
    d_e: list[design_value("d_e")] | None = None
    d_i: list[design_value("d_i")] | None = None
    b: list[design_value("b")] | None = None
    t: list[design_value("t")] | None = None
    H: list[design_value("H")] | None = None
    eps_r: list[design_value("eps_r")] | None = None


class DesignFixed(Strict):
    d_e: design_value("d_e") | None = None
    d_i: design_value("d_i") | None = None
    b: design_value("b") | None = None
    t: design_value("t") | None = None
    H: design_value("H") | None = None
    eps_r: design_value("eps_r") | None = None


class DesignSpace(Strict):
    """Search space: Table 1 bounds, narrowed per parameter, some frozen."""

    bounds: DesignBounds = DesignBounds()
    fixed: DesignFixed = DesignFixed()
    baseline: Literal["nominal", "prototype"] = "nominal"


class Weights(Strict):
    F_z: float = Field(1.0, ge=0.0)
    T_y: float = Field(1.0, ge=0.0)


class ContactObjectiveCfg(Strict):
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
    t_max: Seconds = 2.0


class ObjectiveCfg(Strict):
    """Peak normalised loads (Eq. 21), each divided by the baseline design's value."""

    mode: Literal["weighted", "minimax", "pareto"] = "weighted"
    weights: Weights = Weights()
    contact: ContactObjectiveCfg = ContactObjectiveCfg()

    @model_validator(mode="after")
    def _w(self):
        if self.weights.F_z + self.weights.T_y <= 0:
            raise ValueError("objective.weights: at least one weight must be > 0")
        return self


class FrequencyCfg(Strict):
    """Band for the docked system's natural frequencies.

    ``min`` bounds the lowest mode (separation from the attitude controller);
    ``max`` bounds the highest of the ``max_modes`` lowest modes (Sec. 3: the
    constant loss factor holds for the first two modes below ~10 Hz).
    """

    min: Freq | None = None
    max: Freq | None = None
    max_modes: int = Field(2, ge=1, le=6)


class MisalignmentCfg(Strict):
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


class CaptureCfg(Strict):
    """P(capture) under ``uncertainty.approach`` required of the robust optimum."""

    min_probability: float = Field(0.95, gt=0.0, lt=1.0)
    samples: int = Field(2000, ge=50, le=1_000_000)
    seed: int = Field(0, ge=0, le=MAX_SEED)
    # the robust search's constraint uses the first search_samples of them (None: all)
    search_samples: int | None = Field(None, ge=50, le=1_000_000)


class PeakLoadCfg(Strict):
    """Allowable peak loads after latch: max over t >= 0 of |F_z| [N] and |T_y| [N m]
    (Eq. 4 reactions on the target, not divided by the contact speed); optional each."""

    F_z: Force | None = None
    T_y: Torque | None = None


class SettlingTimeCfg(Strict):
    """Allowable settling time t_10 [s] of F_z and T_y: the time after which the load's
    modal envelope stays below 10 % of its transient peak; optional each."""

    F_z: Seconds | None = None
    T_y: Seconds | None = None


class ConstraintsCfg(Strict):
    frequency: FrequencyCfg = FrequencyCfg()
    misalignment: MisalignmentCfg = MisalignmentCfg()
    capture: CaptureCfg = CaptureCfg()
    axial_stroke: LengthMM | None = None
    annulus_min_width: LengthMM = 0.005
    peak_load: PeakLoadCfg = PeakLoadCfg()
    settling_time: SettlingTimeCfg = SettlingTimeCfg()


class SearchCfg(Strict):
    trials: int = Field(300, ge=1, le=100000)
    batch: int = Field(8, ge=1, le=1024)
    seed: int = Field(0, ge=0, le=MAX_SEED)
    sampler: Literal["tpe", "nsga2"] = "tpe"
    polish: bool = True
    check_samples: int = Field(1_000_000, ge=0, le=1 << 30)
    storage: str | None = None  # SQLAlchemy URL of a shared Optuna storage; default SQLite in --out
    initial_point: bool = True  # enqueue the baseline design as the first trial


class Study(Strict):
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
    check_keys(data, Study, "", file)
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
    check_study(study, file)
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
