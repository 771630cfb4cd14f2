"""Model outputs for many samples at once, through a plain model function.

The analyses take any *model function* ``fn(x, overrides) -> dict[str, array]``:
designs ``x`` (N, 6) in SI (or one design broadcast against the samples), an
:class:`~uq.inputs.Overrides` of per-sample inputs (or None for the nominal
ones), and named outputs of equal length back (a boolean ``feasible`` among
them when constraints apply). The optimiser's problem provides one; so can a
user's own function.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .inputs import UncertainInputs

__all__ = ["ModelFunction", "outputs_under_inputs", "outputs_over_designs", "concat"]

#: ``fn(x, overrides) -> {output name: (N,) array}``.
ModelFunction = Callable[[np.ndarray, object], dict]


def outputs_under_inputs(fn: ModelFunction, inputs: UncertainInputs, x, U) -> dict[str, np.ndarray]:
    """Outputs of design ``x`` (6,) under unit-cube input samples ``U`` (M, d)."""
    return fn(np.asarray(x, float)[None, :], inputs.overrides(inputs.transform(U)))


def outputs_over_designs(fn: ModelFunction, to_design: Callable, U) -> dict[str, np.ndarray]:
    """Outputs at nominal inputs over designs given in a unit cube (``to_design(U)``)."""
    return fn(to_design(U), None)


def concat(parts: list[dict]) -> dict[str, np.ndarray]:
    """Join the chunks of :func:`uq.parallel.map_chunks` in order."""
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
