"""Mass properties of the docked moving object (joint part B + chaser C).

SI units, joint frame of Sec. 2: z along the symmetry (docking) axis,
x radial horizontal, y radial vertical. The chaser's centre of mass sits at
``cm`` relative to the joint centre CJ; a chaser docked behind the joint has
``cm = (0, 0, -d)``.

Every field may carry a leading sample axis (N,), so the same object serves
one chaser or a Monte-Carlo population of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import MassPropertiesError

__all__ = ["MassProperties", "box_inertia"]


def box_inertia(mass, size) -> np.ndarray:
    """Inertia tensor about the CM of a uniform box [kg m^2].

    Parameters
    ----------
    mass : float or (N,)
    size : (3,) or (N, 3)
        Edge lengths along x, y, z [m].
    """
    m = np.asarray(mass, float)
    a = np.asarray(size, float)
    sx, sy, sz = a[..., 0] ** 2, a[..., 1] ** 2, a[..., 2] ** 2
    d = np.stack([sy + sz, sx + sz, sx + sy], axis=-1) * (m[..., None] / 12.0)
    return d[..., :, None] * np.eye(3)


def _skew(r: np.ndarray) -> np.ndarray:
    """Cross-product matrix [r x] for (..., 3) vectors."""
    z = np.zeros_like(r[..., 0])
    return np.stack(
        [
            np.stack([z, -r[..., 2], r[..., 1]], -1),
            np.stack([r[..., 2], z, -r[..., 0]], -1),
            np.stack([-r[..., 1], r[..., 0], z], -1),
        ],
        -2,
    )


@dataclass(frozen=True)
class MassProperties:
    """Mass, inertia about the CM and CM position of the moving object.

    Parameters
    ----------
    mass : float or array (N,)
        [kg], > 0.
    inertia_cm : array (3, 3) or (N, 3, 3), or (3,) principal moments
        Inertia tensor about the CM in the joint frame [kg m^2]; symmetric
        positive definite and satisfying the triangle inequality. A 2-D
        (3, 3) array is a tensor; for N sets of principal moments use
        :meth:`from_principal`.
    cm : array (3,) or (N, 3)
        CM position relative to the joint centre CJ [m].
    name : str, optional
    """

    mass: np.ndarray
    inertia_cm: np.ndarray
    cm: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        m = np.asarray(self.mass, float)
        inertia = np.asarray(self.inertia_cm, float)
        if inertia.ndim == 1 and inertia.shape == (3,):
            inertia = inertia[:, None] * np.eye(3)
        cm = np.asarray(self.cm, float)
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "inertia_cm", inertia)
        object.__setattr__(self, "cm", cm)
        label = f" ({self.name})" if self.name else ""
        if not np.all(np.isfinite(m)) or np.any(m <= 0):
            bad = m[~(np.isfinite(m) & (m > 0))].ravel()[0]
            raise MassPropertiesError(f"mass{label} = {bad!r} kg; it must be finite and > 0")
        if inertia.shape[-2:] != (3, 3):
            raise MassPropertiesError(
                f"inertia_cm{label} must be a 3x3 tensor or 3 principal moments, "
                f"got shape {inertia.shape}"
            )
        if not np.all(np.isfinite(inertia)) or not np.allclose(
            inertia, np.swapaxes(inertia, -1, -2), rtol=1e-9, atol=1e-15
        ):
            raise MassPropertiesError(f"inertia_cm{label} must be finite and symmetric")
        ev = np.linalg.eigvalsh(inertia)
        if np.any(ev <= 0):
            raise MassPropertiesError(
                f"inertia_cm{label} is not positive definite (principal moments "
                f"{np.array2string(ev.reshape(-1, 3)[np.any(ev.reshape(-1, 3) <= 0, 1)][0])} "
                "kg m^2); every principal moment must be > 0"
            )
        tri = ev[..., 0] + ev[..., 1] < ev[..., 2] * (1 - 1e-9)
        if np.any(tri):
            raise MassPropertiesError(
                f"inertia_cm{label}: principal moments violate the triangle inequality "
                "(I1 + I2 >= I3), no rigid body has them"
            )
        if cm.shape[-1:] != (3,) or not np.all(np.isfinite(cm)):
            raise MassPropertiesError(f"cm{label} must be a finite 3-vector [m], got {cm!r}")

    @classmethod
    def from_principal(cls, mass, moments, cm, name: str = "") -> MassProperties:
        """Build from principal moments (3,) or (N, 3) about the CM, axes along the joint frame."""
        mom = np.asarray(moments, float)
        return cls(mass, mom[..., :, None] * np.eye(3), cm, name)

    # -- presets ---------------------------------------------------------
    @classmethod
    def bench_mockup(cls) -> MassProperties:
        """The paper's air-bearing 2U mock-up (Sec. 5.1).

        2.3 kg uniform box, 10 x 20 x 10 cm (x, y vertical, z), CM 85 mm behind
        the joint centre. The offset is derived (erratum E7): the measured
        k_theta = 12.88 N m/rad and f_theta = 4.00 Hz of Table 3 imply
        I_y^(CJ) = 0.0204 kg m^2, and the box has I_y = 0.00383 kg m^2 about
        its CM, so d = sqrt((0.0204 - 0.00383) / 2.3) = 85 mm.
        """
        return cls(2.3, box_inertia(2.3, (0.10, 0.20, 0.10)), (0.0, 0.0, -0.085), "bench 2U")

    @classmethod
    def fem_mockup(cls) -> MassProperties:
        """The rigid body of the FEM study (Sec. 4.1): 2.293 kg, same box and offset."""
        return cls(2.293, box_inertia(2.293, (0.10, 0.20, 0.10)), (0.0, 0.0, -0.085), "FEM 2U")

    # -- derived ---------------------------------------------------------
    @property
    def single(self) -> bool:
        """True for one set of mass properties (no sample axis)."""
        return self.mass.ndim == 0 and self.inertia_cm.ndim == 2 and self.cm.ndim == 1

    @property
    def size(self) -> int:
        """Number of samples (1 for scalar fields)."""
        shapes = [self.mass.shape, self.inertia_cm.shape[:-2], self.cm.shape[:-1]]
        return int(np.broadcast_shapes(*shapes, (1,))[0]) if any(shapes) else 1

    def inertia_cj(self) -> np.ndarray:
        """Inertia tensor about the joint centre CJ, parallel-axis theorem (..., 3, 3)."""
        r = self.cm
        rr = np.einsum("...i,...j->...ij", r, r)
        r2 = np.einsum("...i,...i->...", r, r)
        return self.inertia_cm + self.mass[..., None, None] * (r2[..., None, None] * np.eye(3) - rr)

    def mass_matrix(self) -> np.ndarray:
        """Rigid-body 6x6 mass matrix about CJ in joint coordinates (..., 6, 6).

        For joint deflections q = (u, theta) of the point CJ, the CM moves by
        u + theta x cm, so the kinetic energy gives
        ``M = [[m I, -m [cm x]], [m [cm x], I^(CJ)]]``.
        """
        m = self.mass[..., None, None]
        S = _skew(self.cm)
        top = np.concatenate([np.broadcast_to(m * np.eye(3), S.shape), -m * S], axis=-1)
        bot = np.concatenate([m * S, np.broadcast_to(self.inertia_cj(), S.shape)], axis=-1)
        return np.concatenate([top, bot], axis=-2)

    def modal_masses(self) -> np.ndarray:
        """The paper's vector m of Eq. 2: (m, m, m, I_x^CJ, I_y^CJ, I_z^CJ), (..., 6)."""
        I = self.inertia_cj()
        m = np.broadcast_to(self.mass[..., None], I.shape[:-2] + (3,))
        return np.concatenate([m, np.diagonal(I, axis1=-2, axis2=-1)], axis=-1)

    def to_dict(self) -> dict:
        return {
            "mass_kg": self.mass.tolist(),
            "inertia_cm_kg_m2": self.inertia_cm.tolist(),
            "cm_m": self.cm.tolist(),
            "name": self.name,
        }
