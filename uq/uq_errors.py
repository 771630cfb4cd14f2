"""Exceptions of the UQ layer.

Each subclasses a built-in (``ValueError``) so callers may catch either, in the
manner of python-control's exceptions module; messages name the input, the
value and what is allowed. The command line maps them to exit status 2.
"""

from __future__ import annotations

__all__ = ["UQError", "UncertainInputError", "CalibrationDataError"]


class UQError(ValueError):
    """Base class of every error raised by :mod:`uq`."""


class UncertainInputError(UQError):
    """An uncertain input or its distribution is not usable (name, parameter, value)."""


class CalibrationDataError(UQError):
    """Campaign data that the calibration cannot use (e.g. non-uniform sampling)."""
