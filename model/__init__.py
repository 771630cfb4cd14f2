"""The model layer: joint stiffness, damping, mass properties and the exact
transient of the docked chaser.

Plain floats and arrays in SI inside (H in Shore A, eps_r a fraction); this
package imports nothing from ``optimise``, ``uq`` or ``reports``.
"""

from . import _numba_cache  # noqa: F401  (first: drops stale numba caches, model/_numba_cache.py)
from ._numba_cache import refresh as refresh_kernel_cache
from ._version import package_version
from .capture_envelope import (
    CaptureMap,
    Tolerance,
    capture_map,
    misalignment_tolerance,
    rectangle_captured,
)
from .chi import DOFS, K0, K_3D, Stiffness, modifiers, stiffness, youngs_modulus
from .conditions import DOF_SETS, FIDELITIES, Conditions
from .contact import (
    OUTCOMES,
    TABLE3_JOINTS,
    Approach,
    CaptureResult,
    ContactHistory,
    Interface,
    capture,
)
from .damping import PRESETS, KCPreset, LossFactor, damping
from .design import BOUNDS, PARAMETERS, JointDesign
from .errors import (
    ContactParameterError,
    DesignRangeError,
    DesignValueError,
    MassPropertiesError,
    ModelError,
)
from .mass import MassProperties, box_inertia
from .results import B_LC, LOADS, TimeHistory, TransientResult
from .simulate import simulate, simulate_chunks, time_response

__version__ = package_version()

__all__ = [
    "refresh_kernel_cache",
    "BOUNDS",
    "B_LC",
    "DOFS",
    "DOF_SETS",
    "FIDELITIES",
    "K0",
    "K_3D",
    "LOADS",
    "PARAMETERS",
    "OUTCOMES",
    "PRESETS",
    "TABLE3_JOINTS",
    "Approach",
    "CaptureMap",
    "Tolerance",
    "capture_map",
    "misalignment_tolerance",
    "rectangle_captured",
    "CaptureResult",
    "ContactHistory",
    "ContactParameterError",
    "Interface",
    "capture",
    "Conditions",
    "DesignRangeError",
    "DesignValueError",
    "JointDesign",
    "KCPreset",
    "LossFactor",
    "MassProperties",
    "MassPropertiesError",
    "ModelError",
    "Stiffness",
    "TimeHistory",
    "TransientResult",
    "box_inertia",
    "damping",
    "modifiers",
    "simulate",
    "simulate_chunks",
    "stiffness",
    "time_response",
    "youngs_modulus",
]
