"""Saltelli sampling for Sobol indices (SALib). Analyse with :mod:`uq.analyze.sobol`."""

from __future__ import annotations

import numpy as np
from SALib.sample import sobol as _salib_sobol

__all__ = ["sample"]


def sample(problem: dict, base_samples: int, seed: int) -> np.ndarray:
    """N (D + 2) points of the unit hypercube for first-order and total indices.

    Parameters
    ----------
    problem : dict
        SALib problem dict (``num_vars``, ``names``, ``bounds``).
    base_samples : int
        N, a power of two.
    seed : int
        Scrambling seed: same seed, same sample.
    """
    return _salib_sobol.sample(
        problem, base_samples, calc_second_order=False, scramble=True, seed=seed
    )
