"""Exceptions of the study and optimiser layer.

Each subclasses a built-in, so callers may catch ``ValueError``. Messages
name the file, the key path (``constraints.frequency.min``), the value and
what is allowed; the command line turns them into exit status 2.
"""

from __future__ import annotations

__all__ = ["StudyError", "InputFileError"]


class InputFileError(ValueError):
    """A user's input file (study, campaign, data) is wrong.

    Parameters
    ----------
    file : str
        The file at fault.
    key : str
        Key path inside it (``a.b.c``), or a row/column description.
    value : object
        The offending value (``...`` when there is none, e.g. a missing key).
    allowed : str
        What would have been accepted.
    """

    def __init__(self, file: str, key: str, value: object, allowed: str):
        self.file, self.key, self.value, self.allowed = str(file), key, value, allowed
        shown = "" if value is ... else f" = {value!r}"
        where = f": {key}" if key else ""
        super().__init__(f"{self.file}{where}{shown}: {allowed}")


class StudyError(InputFileError):
    """A study file is wrong (unknown key, bad unit, value out of range...)."""
