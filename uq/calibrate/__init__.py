"""Calibration, the inverse UQ: fit the model to a measured campaign, find and add
the effects it lacks, report the error before and after.

:mod:`.campaign` holds a campaign as plain data, :mod:`.forward` is the model
with the effect library, :mod:`.fit` fits, analyses the residual and selects
effects, :mod:`.apply` turns a calibration record into model changes. Files are
read and written by the application (``python -m optimise calibrate``).
"""

from .apply import APPLIED, NOT_APPLIED, CalibratedModel
from .campaign import Campaign, Run
from .fit import EFFECTS, calibrate

__all__ = ["APPLIED", "NOT_APPLIED", "CalibratedModel", "Campaign", "EFFECTS", "Run", "calibrate"]
