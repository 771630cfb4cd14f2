"""The ``uncertainty`` section of a study: uncertain inputs, the approach dispersion, UQ steps.

Each uncertain input or approach quantity is a :class:`Distribution` in the
quantity's study-file unit (or ``from_calibration``: the lognormal a
calibration identified); :meth:`Distribution.frozen` gives the scipy.stats
distribution in SI. The vocabulary of inputs is :data:`uq.INPUTS`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, field_validator, model_validator
from scipy import stats

import uq

from .calibration_file import calibration_lognormal
from .fields import MAX_SEED, Strict
from .input_errors import StudyError
from .units import QuantityError, to_si

__all__ = [
    "APPROACH_UNITS",
    "UNCERTAIN_INPUTS",
    "ApproachCfg",
    "BackendCfg",
    "Distribution",
    "UncertaintyCfg",
]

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


class Distribution(Strict):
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


class SurrogateCfg(Strict):
    """Points a surrogate of an expensive part is fitted on and checked on."""

    train: int = Field(64, ge=8, le=1 << 16)
    test: int = Field(32, ge=4, le=1 << 16)


class SensitivityCfg(Strict):
    base_samples: int = Field(4096, ge=64, le=1 << 22)
    # the design-space analysis computes the expensive parts on a surrogate fitted on
    # computed designs and checked on held-out ones (optimise.app.uq_steps.sensitivity)
    capture_surrogate: SurrogateCfg = SurrogateCfg(train=64, test=32)
    contact_surrogate: SurrogateCfg = SurrogateCfg(train=128, test=32)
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


class RobustnessCfg(Strict):
    samples: int = Field(100_000, ge=100, le=100_000_000)
    # the capture constraints under the inputs are computed on the first
    # capture_samples of the common samples (0: not computed, reported as such)
    capture_samples: int = Field(256, ge=0, le=100_000_000)
    seed: int = Field(0, ge=0, le=MAX_SEED)


class RobustCfg(Strict):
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


class BackendCfg(Strict):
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


class ApproachCfg(Strict):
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


class UncertaintyCfg(Strict):
    inputs: dict[str, Distribution]
    approach: ApproachCfg | None = None
    sensitivity: SensitivityCfg | None = SensitivityCfg()
    robustness: RobustnessCfg | None = RobustnessCfg()
    robust: RobustCfg = RobustCfg()
    backend: BackendCfg = BackendCfg()
