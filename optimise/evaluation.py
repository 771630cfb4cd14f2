"""What an evaluation of N designs returns: objective, constraints, and for each
expensive part whether it was computed or skipped and why (:class:`Evaluation`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import model

__all__ = ["Evaluation"]


@dataclass(frozen=True)
class Evaluation:
    """Objective and constraints of N designs.

    Attributes
    ----------
    x : (N, 6) designs, SI.
    objective : (N,) scalar objective (inf where the design cannot be evaluated, NaN
        where its contact part was not computed: ``status["contact"]``).
    objectives : (N, 2) normalised F^_z and T^_y (each over the baseline).
    constraints : (N, c) g values in ``constraint_names`` order, feasible when <= 0;
        NaN where an expensive part was not computed (``status``).
    result : TransientResult or None (rows of the evaluable designs only).
    valid : (N,) bool, designs the model could evaluate (d_i < d_e).
    tolerance : (N, 3) computed misalignment tolerance (scale, lateral [m], tilt [rad]),
        NaN where it was not computed; None in ``mode: static`` or under overrides.
    constraint_names : the names of the constraint columns (under per-sample overrides
        the capture tolerance is not part of the evaluation: its columns are absent).
    lower_bound : (N,) the objective where it was computed; where its contact part was
        not, the bound ``(1 - w)`` x post-latch (the contact part is >= 0).
    status : expensive part (``contact``, ``capture``) -> (N,) codes of
        :data:`optimise.families.STATUS`: computed, or skipped and why.
    """

    x: np.ndarray
    objective: np.ndarray
    objectives: np.ndarray
    constraints: np.ndarray
    result: model.TransientResult | None
    valid: np.ndarray
    tolerance: np.ndarray | None = None
    constraint_names: tuple[str, ...] = ()
    lower_bound: np.ndarray | None = None
    status: dict = field(default_factory=dict)

    @property
    def feasible(self) -> np.ndarray:
        """Designs shown feasible: every constraint computed and met, objective computed."""
        return self.valid & np.all(self.constraints <= 0.0, axis=1) & np.isfinite(self.objective)

    @property
    def undetermined(self) -> np.ndarray:
        """Valid designs whose feasibility is unknown: an expensive part was skipped and no
        computed constraint is violated."""
        c = np.where(np.isnan(self.constraints), -np.inf, self.constraints)
        skipped = np.isnan(self.constraints).any(axis=1) | np.isnan(self.objective)
        return self.valid & skipped & np.all(c <= 0.0, axis=1)

    @property
    def violation(self) -> np.ndarray:
        """Sum of positive constraint values (0 when feasible)."""
        return np.where(self.valid, np.clip(self.constraints, 0, None).sum(axis=1), np.inf)

    def g(self, name: str) -> np.ndarray:
        """The column of constraint ``name``."""
        try:
            return self.constraints[:, self.constraint_names.index(name)]
        except ValueError:
            raise KeyError(
                f"constraint {name!r} is not part of this evaluation "
                f"({list(self.constraint_names)})"
            ) from None
