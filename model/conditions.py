"""Initial state at latch and constant loads after it; the fidelity levels and DoF sets.

Sign conventions: q is the deflection of the joint's mobile part B relative to
the stator A at the joint centre CJ, in the joint frame (Sec. 2: z along the
symmetry axis, x radial horizontal, y radial vertical); the load on the stator
is the joint's reaction ``k q + c q'`` per DoF (Eq. 4).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["FIDELITIES", "DOF_SETS", "Conditions"]

FIDELITIES = ("paper", "rigid-body")
DOF_SETS = {"planar": (0, 2, 4), "6dof": (0, 1, 2, 3, 4, 5)}


@dataclass(frozen=True)
class Conditions:
    """Initial state at latch and constant loads.

    Parameters
    ----------
    velocity : array (6,) or (N, 6)
        Initial joint velocities (x, y, z, phi, theta, psi) [m/s, rad/s].
    displacement : array (6,) or (N, 6)
        Initial joint deflections [m, rad]; Sec. 4.2 starts from zero.
    force : array (3,) or (N, 3)
        Constant force on the chaser at its CM after latch [N] (e.g. the
        76 mN fan thrust of Sec. 5.1).
    torque : array (3,) or (N, 3)
        Constant torque on the chaser [N m].
    """

    velocity: np.ndarray = field(
        default_factory=lambda: np.array([0.005, 0.0, 0.012, 0.0, np.deg2rad(23.0), 0.0])
    )
    displacement: np.ndarray = field(default_factory=lambda: np.zeros(6))
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    torque: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        for name, width in (("velocity", 6), ("displacement", 6), ("force", 3), ("torque", 3)):
            v = np.asarray(getattr(self, name), float)
            if v.shape[-1:] != (width,) or v.ndim > 2:
                raise ValueError(f"conditions.{name} must have shape ({width},) or (N, {width})")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"conditions.{name} must be finite, got {v!r}")
            object.__setattr__(self, name, v)

    @classmethod
    def eq18(cls) -> Conditions:
        """Eq. 18: x' = 5 mm/s, z' = 12 mm/s, theta' = 23 deg/s, zero deflection."""
        return cls()

    @property
    def single(self) -> bool:
        """True when every field is one row (not a batch)."""
        return all(
            np.ndim(getattr(self, n)) == 1 for n in ("velocity", "displacement", "force", "torque")
        )

    @property
    def contact_velocity(self) -> np.ndarray:
        """v_i of Eq. 21: magnitude of the translational velocity at CJ [m/s]."""
        return np.linalg.norm(np.atleast_2d(self.velocity)[:, :3], axis=-1)
