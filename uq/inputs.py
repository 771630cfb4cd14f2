"""Uncertain inputs: their vocabulary, distributions, the unit-cube transform and
the per-sample model inputs they give.

An :class:`UncertainInputs` pairs named input distributions (scipy frozen
distributions, SI) with the :class:`Nominal` model inputs they perturb. Samples
are drawn in the unit hypercube (by :mod:`uq.sample.saltelli` or
:mod:`uq.sample.montecarlo`) and mapped through each distribution's inverse
CDF, so the same machinery serves Sobol and Monte-Carlo; :meth:`overrides`
turns them into the per-sample model inputs (:class:`Overrides`) of N
evaluations. Nothing here knows of study files: the study loader builds these
objects.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

import model

from .uq_errors import UncertainInputError

__all__ = ["INPUTS", "InputSpec", "UncertainInput", "Nominal", "Overrides", "UncertainInputs"]

_EPS = 1e-12


@dataclass(frozen=True)
class InputSpec:
    """What an uncertain input is.

    Attributes
    ----------
    si_unit : str
        Unit of its values inside the workbench.
    kind : {"abs", "factor"}
        ``abs`` inputs replace a nominal value (their distribution is centred
        on it by default); ``factor`` inputs multiply one (centred on 1).
    positive : bool
        The value must stay > 0 (a distribution with mass on <= 0 is refused).
    meaning : str
    """

    si_unit: str
    kind: str
    positive: bool
    meaning: str


#: The inputs an uncertainty analysis may perturb.
INPUTS: dict[str, InputSpec] = {
    "mass": InputSpec("kg", "abs", True, "mass of the moving object; rescales the inertia too"),
    "inertia_scale": InputSpec("1", "factor", True, "factor on every principal moment"),
    "inertia_x": InputSpec("1", "factor", True, "factor on the principal moment about x"),
    "inertia_y": InputSpec("1", "factor", True, "factor on the principal moment about y"),
    "inertia_z": InputSpec("1", "factor", True, "factor on the principal moment about z"),
    "cm_x": InputSpec("m", "abs", False, "CM position relative to the joint centre, x"),
    "cm_y": InputSpec("m", "abs", False, "CM position, y"),
    "cm_z": InputSpec("m", "abs", False, "CM position, z"),
    "loss_factor": InputSpec("1", "abs", True, "constant loss factor of Eq. 8"),
    "k_x": InputSpec("1", "factor", True, "estimator error on k_x = k_y (Eq. 9)"),
    "k_z": InputSpec("1", "factor", True, "estimator error on k_z"),
    "k_theta": InputSpec("1", "factor", True, "estimator error on k_theta = k_phi (Eq. 9)"),
    "k_psi": InputSpec("1", "factor", True, "estimator error on k_psi"),
    "velocity_x": InputSpec("m/s", "abs", False, "joint velocity at latch, x"),
    "velocity_y": InputSpec("m/s", "abs", False, "joint velocity at latch, y"),
    "velocity_z": InputSpec("m/s", "abs", False, "joint velocity at latch, z (closing)"),
    "rate_x": InputSpec("rad/s", "abs", False, "angular rate at latch about x"),
    "rate_y": InputSpec("rad/s", "abs", False, "angular rate at latch about y"),
    "rate_z": InputSpec("rad/s", "abs", False, "angular rate at latch about z"),
}


@dataclass(frozen=True)
class UncertainInput:
    """One uncertain input: its name (a key of :data:`INPUTS`) and distribution (SI)."""

    name: str
    dist: object  # a scipy.stats frozen distribution

    def __post_init__(self) -> None:
        if self.name not in INPUTS:
            raise UncertainInputError(
                f"unknown uncertain input {self.name!r}; valid inputs: {list(INPUTS)}"
            )
        spec = INPUTS[self.name]
        lo, hi = (float(v) for v in self.dist.ppf([1e-7, 1 - 1e-7]))
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise UncertainInputError(
                f"uncertain input {self.name!r}: its distribution is not finite (1e-7 quantiles "
                f"{lo!r}, {hi!r})"
            )
        if spec.positive and lo <= 0:
            raise UncertainInputError(
                f"uncertain input {self.name!r} must stay > 0: this distribution puts probability "
                "on values <= 0 (use truncnorm or lognormal)"
            )


@dataclass(frozen=True)
class Nominal:
    """The model inputs an uncertainty analysis perturbs, at their nominal values.

    Attributes
    ----------
    mass : MassProperties
        One set (no sample axis).
    conditions : Conditions
        One row.
    loss_factor : float
        The constant eta of Eq. 8.
    """

    mass: model.MassProperties
    conditions: model.Conditions
    loss_factor: float

    def value(self, name: str) -> float:
        """Nominal value of input ``name`` in SI (1 for factors)."""
        spec = INPUTS[name]
        if spec.kind == "factor":
            return 1.0
        if name == "mass":
            return float(self.mass.mass)
        if name.startswith("cm_"):
            return float(self.mass.cm["xyz".index(name[-1])])
        if name == "loss_factor":
            return float(self.loss_factor)
        v = np.asarray(self.conditions.velocity, float)
        if name.startswith("velocity_"):
            return float(v["xyz".index(name[-1])])
        return float(v[3 + "xyz".index(name[-1])])

    def principal_moments(self) -> np.ndarray:
        return np.diagonal(np.asarray(self.mass.inertia_cm, float)).copy()


@dataclass(frozen=True)
class Overrides:
    """Per-sample replacements of the nominal model inputs (N rows each).

    Attributes
    ----------
    mass : MassProperties with N samples, optional
    conditions : Conditions with N rows, optional
    k_factor : (N, 6) multiplicative error of the stiffness estimate, optional
    loss_factor : (N,) constant loss factor per sample, optional (Eq. 8)
    """

    mass: model.MassProperties | None = None
    conditions: model.Conditions | None = None
    k_factor: np.ndarray | None = None
    loss_factor: np.ndarray | None = None

    @property
    def rows(self) -> int:
        sizes = [1]
        if self.k_factor is not None:
            sizes.append(len(np.atleast_2d(self.k_factor)))
        if self.loss_factor is not None:
            sizes.append(len(np.atleast_1d(self.loss_factor)))
        if self.mass is not None:
            sizes.append(self.mass.size)
        if self.conditions is not None:
            sizes.append(len(np.atleast_2d(self.conditions.velocity)))
        return max(sizes)

    def tile(self, n: int) -> Overrides:
        """The same samples repeated for n designs (design-major order)."""

        def rep(a):
            a = np.asarray(a)
            return np.tile(a, (n,) + (1,) * (a.ndim - 1))

        mp, c = self.mass, self.conditions
        mass = (
            None
            if mp is None
            else model.MassProperties(rep(mp.mass), rep(mp.inertia_cm), rep(mp.cm))
        )
        cond = None
        if c is not None:
            cond = model.Conditions(
                velocity=rep(np.atleast_2d(c.velocity)),
                displacement=c.displacement,
                force=c.force,
                torque=c.torque,
            )
        return Overrides(
            mass=mass,
            conditions=cond,
            k_factor=None if self.k_factor is None else rep(self.k_factor),
            loss_factor=None if self.loss_factor is None else rep(self.loss_factor),
        )


class UncertainInputs:
    """Named uncertain inputs over a nominal case, in declaration order.

    Parameters
    ----------
    inputs : sequence of UncertainInput
    nominal : Nominal
    """

    def __init__(self, inputs: Sequence[UncertainInput], nominal: Nominal):
        names = [u.name for u in inputs]
        if not names:
            raise UncertainInputError("declare at least one uncertain input")
        if len(set(names)) != len(names):
            raise UncertainInputError(f"uncertain inputs named twice: {names}")
        if "inertia_scale" in names and any(f"inertia_{a}" in names for a in "xyz"):
            raise UncertainInputError(
                "give either inertia_scale or per-axis inertia_x/y/z, not both"
            )
        self.inputs = tuple(inputs)
        self.nominal = nominal
        self.names = names
        self.dists = [u.dist for u in inputs]
        self.units = {n: INPUTS[n].si_unit for n in names}

    @classmethod
    def from_mapping(cls, dists: Mapping[str, object], nominal: Nominal) -> UncertainInputs:
        return cls([UncertainInput(n, d) for n, d in dists.items()], nominal)

    @property
    def dim(self) -> int:
        return len(self.names)

    def salib_problem(self) -> dict:
        """SALib problem dict over the unit hypercube (the transform is ours)."""
        return {"num_vars": self.dim, "names": list(self.names), "bounds": [[0.0, 1.0]] * self.dim}

    def transform(self, U: np.ndarray) -> dict[str, np.ndarray]:
        """Unit-cube samples (N, d) -> physical values (SI) per input name."""
        U = np.clip(np.asarray(U, float), _EPS, 1.0 - _EPS)
        return {
            n: d.ppf(U[:, j]) for j, (n, d) in enumerate(zip(self.names, self.dists, strict=True))
        }

    def overrides(self, values: Mapping[str, np.ndarray]) -> Overrides:
        """Model inputs for N samples of the uncertain inputs (the others nominal).

        Sampling the mass rescales the principal moments by the same factor
        (same geometry, different density), then the inertia factors apply.
        """
        nom = self.nominal
        n = len(next(iter(values.values())))
        m0 = float(nom.mass.mass)
        mass = values.get("mass", np.full(n, m0))
        mom = np.tile(nom.principal_moments(), (n, 1))
        if "inertia_scale" in values:
            mom *= values["inertia_scale"][:, None]
        for j, a in enumerate("xyz"):
            if f"inertia_{a}" in values:
                mom[:, j] *= values[f"inertia_{a}"]
        if "mass" in values:  # inertia scales with mass at fixed geometry
            mom *= (mass / m0)[:, None]
        cm = np.tile(np.asarray(nom.mass.cm, float), (n, 1))
        for j, a in enumerate("xyz"):
            if f"cm_{a}" in values:
                cm[:, j] = values[f"cm_{a}"]
        mp = model.MassProperties.from_principal(mass, mom, cm)
        vel = np.tile(np.asarray(nom.conditions.velocity, float), (n, 1))
        for j, a in enumerate("xyz"):
            if f"velocity_{a}" in values:
                vel[:, j] = values[f"velocity_{a}"]
            if f"rate_{a}" in values:
                vel[:, 3 + j] = values[f"rate_{a}"]
        base = nom.conditions
        cond = model.Conditions(
            velocity=vel, displacement=base.displacement, force=base.force, torque=base.torque
        )
        kf = None
        if any(k in values for k in ("k_x", "k_z", "k_theta", "k_psi")):
            kf = np.ones((n, 6))
            # Eq. 9: the same estimator error on the symmetric pairs
            for name, cols in (
                ("k_x", (0, 1)),
                ("k_z", (2,)),
                ("k_theta", (3, 4)),
                ("k_psi", (5,)),
            ):
                if name in values:
                    kf[:, cols] = values[name][:, None]
        eta = values.get("loss_factor")
        return Overrides(mass=mp, conditions=cond, k_factor=kf, loss_factor=eta)
