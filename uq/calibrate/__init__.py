"""Calibration, the inverse UQ: fit the model to a measured campaign, find and add
the effects it lacks, report the error before and after.

One algorithm per module: :mod:`.campaign` (a campaign as plain data),
:mod:`.effects` (the effect library, one table), :mod:`.noise` (noise model
and prewhitening), :mod:`.forward` (exact linear solution and error-controlled
RK4), :mod:`.engine` (variable-projection fit over every channel),
:mod:`.selection` (forward selection), :mod:`.diagnostics` (residual
diagnostics and spectra), :mod:`.screening` (lasso), :mod:`.record` (the
result object), :mod:`.pipeline` (:func:`calibrate`), :mod:`.apply` (a
calibration record as model changes). Files are read and written by the
application (``python -m optimise calibrate``).
"""

from . import _cache  # noqa: F401  (first: drops stale numba caches, uq/calibrate/_cache.py)
from .apply import APPLIED, NOT_APPLIED, CalibratedModel
from .campaign import Campaign, Run
from .effects import EFFECTS, SCALES
from .pipeline import calibrate
from .record import CalibrationResult

__all__ = [
    "APPLIED",
    "NOT_APPLIED",
    "CalibratedModel",
    "CalibrationResult",
    "Campaign",
    "EFFECTS",
    "Run",
    "SCALES",
    "calibrate",
]
