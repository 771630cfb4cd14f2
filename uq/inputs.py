"""Uncertain inputs of a study: distributions, unit-cube transform, overrides.

The study's ``uncertainty.inputs`` maps input names (see
:data:`optimise.study.UNCERTAIN_INPUTS`) to distributions. Samples are drawn
in the unit hypercube (by :mod:`uq.sample.sobol` or
:mod:`uq.sample.montecarlo`) and mapped through each distribution's inverse
CDF, so the same machinery serves Sobol and Monte-Carlo.
"""

from __future__ import annotations

import numpy as np

import model
from optimise.problem import Overrides
from optimise.study import UNCERTAIN_INPUTS, Study, nominal_input

__all__ = ["UncertainInputs"]

_EPS = 1e-12


class UncertainInputs:
    """The declared uncertain inputs of ``study``, in declaration order."""

    def __init__(self, study: Study):
        if study.uncertainty is None:
            raise ValueError(f"{study.source}: the study declares no uncertainty section")
        self.study = study
        self.names = list(study.uncertainty.inputs)
        self.dists = [
            study.uncertainty.inputs[n].frozen(n, nominal_input(study, n), study.source)
            for n in self.names
        ]
        self.units = {n: UNCERTAIN_INPUTS[n][1] for n in self.names}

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

    def overrides(self, values: dict[str, np.ndarray]) -> Overrides:
        """Model inputs for N samples of the uncertain inputs (others nominal)."""
        s = self.study
        n = len(next(iter(values.values())))
        mass = values.get("mass", np.full(n, s.chaser.mass))
        mom = np.tile(np.asarray(s.chaser.inertia_cm, float), (n, 1))
        if "inertia_scale" in values:
            mom *= values["inertia_scale"][:, None]
        for j, a in enumerate("xyz"):
            if f"inertia_{a}" in values:
                mom[:, j] *= values[f"inertia_{a}"]
        if "mass" in values:  # inertia scales with mass at fixed geometry
            mom *= (mass / s.chaser.mass)[:, None]
        cm = np.tile(np.asarray(s.chaser.cm_offset, float), (n, 1))
        for j, a in enumerate("xyz"):
            if f"cm_{a}" in values:
                cm[:, j] = values[f"cm_{a}"]
        mp = model.MassProperties.from_principal(mass, mom, cm)
        vel = np.tile(np.r_[s.docking.velocity, s.docking.angular_rate], (n, 1))
        for j, a in enumerate("xyz"):
            if f"velocity_{a}" in values:
                vel[:, j] = values[f"velocity_{a}"]
            if f"rate_{a}" in values:
                vel[:, 3 + j] = values[f"rate_{a}"]
        base = s.docking.conditions()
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
