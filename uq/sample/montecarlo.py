"""Plain Monte-Carlo sampling of the unit hypercube. Analyse with :mod:`uq.analyze.robustness`."""

from __future__ import annotations

import numpy as np

__all__ = ["sample"]


def sample(dim: int, n: int, seed: int) -> np.ndarray:
    """``n`` independent uniform points in [0, 1]^dim from a seeded PCG64 generator.

    The same array is used for every design compared (common random numbers),
    so differences between designs are paired.
    """
    return np.random.default_rng(seed).random((n, dim))
