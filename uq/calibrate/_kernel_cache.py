"""Keep numba's on-disk cache of the calibration kernels consistent with their sources.

The kernels of :mod:`.forward` and :mod:`.sensitivity` read the effect table's
constants (``effects.Q_REF``, ``V_EPS``) and call each other's functions, and numba
re-checks a cached kernel against its own file only: a changed constant would stay
frozen in the cached machine code. Imported first by the package; the mechanism is
:func:`model.refresh_kernel_cache` (``model/_numba_cache.py``).
"""

from __future__ import annotations

from pathlib import Path

from model import refresh_kernel_cache

#: The sources the folder's kernels are compiled from.
SOURCES = ("effects.py", "forward.py", "sensitivity.py")

refresh_kernel_cache(Path(__file__).resolve().parent, SOURCES)
