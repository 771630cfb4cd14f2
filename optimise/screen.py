"""The search engine's screening policy: which designs an evaluation computes its
expensive parts for.

The engine owns the policy and passes it to every evaluation; a problem's
evaluation is then a pure function of the designs and of the screen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Screen", "SEARCH_MARGIN"]


@dataclass(frozen=True)
class Screen:
    """Which designs an evaluation computes its expensive parts for: the engine's policy.

    A problem's evaluation is a pure function of the designs and of this screen:
    the same design gets the same answer in any batch. The engine builds one per
    stage from what it knows (the best feasible objective so far) and passes it in;
    ``None`` in place of a screen computes every part of every design.

    Attributes
    ----------
    incumbent : float
        The best feasible objective known; a design passes when its objective (or
        the objective's lower bound, see ``bound``) is <= ``incumbent * (1 + margin)``.
        ``inf``: every design passes; ``-inf``: none does (the cheap parts only).
    margin : float
        Relative margin on the incumbent (the search's batches and the polish use 5 %,
        so that finite-difference stencils and line searches see finite values).
    feasible_only : bool
        Only designs that meet every constraint computed for all designs pass.
    bound : bool
        The objective's expensive part is computed only for designs whose lower bound
        passes; otherwise for every valid design.
    constraints : bool
        The expensive constraint families are computed for the designs that pass
        (False: for none, e.g. a screening pass of the optimality check).
    """

    incumbent: float = math.inf
    margin: float = 0.0
    feasible_only: bool = False
    bound: bool = False
    constraints: bool = True

    @property
    def limit(self) -> float:
        """The objective a design must not exceed to pass."""
        if math.isinf(self.incumbent):
            return self.incumbent
        return self.incumbent * (1.0 + self.margin)

    def passes(self, f: np.ndarray) -> np.ndarray:
        """Designs whose objective (or bound) ``f`` passes (NaN never does)."""
        return np.asarray(f, float) <= self.limit


#: The screen of the search's batches and the polish: within 5 % of the incumbent.
SEARCH_MARGIN = 0.05
