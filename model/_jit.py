"""Options of numba's compiler that the kernels share.

``NOREF`` compiles a kernel that allocates nothing without numba's reference counting of
its array arguments (the ``_nrt`` option): every call of such a helper otherwise took and
dropped a reference on each array on entry and exit (an atomic add and subtract per
array), a quarter of the off-axis path's CPU time in perf samples (:mod:`._modal`). The
option is private to numba (present in 0.59 to 0.68, the versions tested); where a numba
lacks it the kernels compile with reference counting, slower but the same numbers.
"""

from __future__ import annotations

try:
    from numba.core.cpu import CPUTargetOptions as _CPUTargetOptions
except ImportError:  # pragma: no cover - a numba that moved its target options
    _CPUTargetOptions = None

__all__ = ["NOREF"]

#: ``{"_nrt": False}`` where numba has the option, else empty (see the module docstring)
NOREF: dict = (
    {"_nrt": False} if _CPUTargetOptions is not None and hasattr(_CPUTargetOptions, "_nrt") else {}
)
