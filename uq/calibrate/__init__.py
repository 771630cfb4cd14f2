"""Calibration, the inverse UQ: fit the model to a measured campaign, find and add
the effects it lacks, report the error before and after.

:func:`calibrate` (:mod:`.pipeline`) runs its stages in this order, one module
each where a stage has an algorithm of its own:

1. prepare: :mod:`.campaign` (a campaign as plain data), :mod:`.engine` (the
   fitting data and residual space), :mod:`.noise` (noise model, prewhitening);
2. baseline and every fit: :mod:`.vpfit` (linear hypotheses, variable
   projection on the exact solution, :mod:`.forward`, :mod:`.sensitivity`),
   :mod:`.nlfit` (nonlinear hypotheses, compiled RK4), :mod:`.solver`
   (bounded Levenberg-Marquardt), :mod:`.fitresult` (a fit);
3. selection: :mod:`.effects` (the library, one table), :mod:`.selection`
   (forward selection, held shapes, backward check), :mod:`.significance` (the
   boundary-aware and residual-spectrum tests of a level);
4. adequacy: :mod:`.diagnostics` (residual tests, spectra, nuisance lines and
   drifts), :mod:`.valley` (restarts along the lateral-tilt valley);
5. guard: rules on a residual far from the noise (in :mod:`.pipeline`);
6. quantify: :mod:`.profile` (profile likelihood), :mod:`.modelform` (law
   forms), :mod:`.sandwich` (residual-spectrum covariance),
   :mod:`.discrepancy` (model discrepancy);
7. hypothesis (``--effects``, in :mod:`.pipeline`);
8. record: :mod:`.record` (the result object), :mod:`.screening` (lasso
   screen reported beside the selection); :mod:`.apply` hands a record to a
   study.

Files are read and written by the application (``python -m optimise calibrate``).
"""

from . import _kernel_cache  # noqa: F401  (first: drops stale numba caches, uq/calibrate/_kernel_cache.py)
from .apply import APPLIED, NOT_APPLIED, CalibratedModel
from .campaign import Campaign, Run
from .effects import EFFECTS, FAMILIES, SCALES
from .pipeline import CalibrationSettings, calibrate
from .record import CalibrationResult

__all__ = [
    "APPLIED",
    "NOT_APPLIED",
    "CalibratedModel",
    "CalibrationResult",
    "Campaign",
    "CalibrationSettings",
    "EFFECTS",
    "FAMILIES",
    "Run",
    "SCALES",
    "calibrate",
]
