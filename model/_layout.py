"""One output structure for the exact-transient kernels.

Every kernel writes its statistics into one float array ``out`` of shape
(N, n, ENVELOPE + P): case, DoF, then the columns below (P envelope
fractions last). The Python side builds :class:`model.TransientResult` from
views of it, so the nine statistics travel as one array.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "PEAK",
    "T_PEAK",
    "FIRST",
    "T_FIRST",
    "DEFLECTION",
    "INITIAL",
    "FREQUENCY",
    "DAMPING",
    "ENVELOPE",
    "allocate",
]

PEAK = 0  #: max over t >= 0 of |load|
T_PEAK = 1  #: time of the peak [s]
FIRST = 2  #: first local maximum of |load|
T_FIRST = 3  #: its time [s]
DEFLECTION = 4  #: max |deflection|
INITIAL = 5  #: load at t = 0+
FREQUENCY = 6  #: undamped natural frequency [Hz] (rows sorted ascending)
DAMPING = 7  #: damping ratio of the mode in the FREQUENCY column
ENVELOPE = 8  #: first envelope time t_p; one column per fraction p


def allocate(N: int, n: int, P: int) -> np.ndarray:
    """The output array of N cases, n DoFs and P envelope fractions."""
    return np.empty((N, n, ENVELOPE + P))
