"""Exceptions of the study and optimiser layer.

Each subclasses a built-in, so callers may catch ``ValueError``. Messages
name the file, the key path (``constraints.frequency.min``), the value and
what is allowed; the command line turns them into exit status 2.
"""

from __future__ import annotations

import numpy as np

__all__ = ["StudyError", "InputFileError", "plain"]


def plain(value: object) -> str:
    """``value`` as a message shows it: numbers plainly, strings quoted.

    A numpy scalar is shown as the Python number it holds (``nan``, ``0.5``, not numpy
    2's ``np.float64(nan)``), an array as a list; lists, tuples and mappings element by
    element; anything else as its ``repr``.
    """
    if isinstance(value, np.generic):
        value = value.item()
    elif isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list):
        return "[" + ", ".join(plain(v) for v in value) + "]"
    if isinstance(value, tuple):
        inner = ", ".join(plain(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{plain(k)}: {plain(v)}" for k, v in value.items()) + "}"
    return repr(value)


class InputFileError(ValueError):
    """A user's input file (study, campaign, data) is wrong.

    Parameters
    ----------
    file : str
        The file at fault.
    key : str
        Key path inside it (``a.b.c``), or a row/column description.
    value : object
        The offending value (``...`` when there is none, e.g. a missing key), shown by
        :func:`plain` (numbers plainly, strings quoted).
    allowed : str
        What would have been accepted.
    """

    def __init__(self, file: str, key: str, value: object, allowed: str):
        self.file, self.key, self.value, self.allowed = str(file), key, value, allowed
        shown = "" if value is ... else f" = {plain(value)}"
        where = f": {key}" if key else ""
        super().__init__(f"{self.file}{where}{shown}: {allowed}")


class StudyError(InputFileError):
    """A study file is wrong (unknown key, bad unit, value out of range...)."""
