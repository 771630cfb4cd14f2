"""Damping of the joint: loss factor, Eq. 7, and Eq. 8.

``zeta = eta / 2`` (Eq. 7) and ``c_j = eta sqrt(k_j m_j)`` (Eq. 8), j one
of the six DoFs, m_j the matching element of the mass vector of Eq. 2.

The loss factor of neoprene is 0.15 at 1 Hz and 0.24 at 10 Hz (Sec. 3); the
paper freezes it at 0.15 (erratum E8). :class:`LossFactor` offers that
constant and, as an option, a log-linear law through two (frequency, eta)
points evaluated at each DoF's natural frequency.

The paper's printed (k, c) sets of Eq. 12 and Eq. 19 are not mutually
consistent with Eq. 8 and one mass (erratum E4: only c_z of Eq. 19 follows
from m = 2.293 kg). They are kept verbatim in :data:`PRESETS` to reproduce
Fig. 8; new designs get their damping from :func:`damping`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LossFactor", "damping", "PRESETS", "KCPreset"]


@dataclass(frozen=True)
class LossFactor:
    """Material loss factor eta, constant or log-linear in frequency.

    Parameters
    ----------
    eta : float, default 0.15
        The constant value (Sec. 3). Used when ``frequency_dependent`` is False.
    frequency_dependent : bool, default False
        Use ``eta(f) = eta_1 + (eta_2 - eta_1) log(f / f_1) / log(f_2 / f_1)``,
        clipped at ``eta_min``.
    f_1, eta_1, f_2, eta_2 : float
        The two points of the law; defaults 1 Hz -> 0.15 and 10 Hz -> 0.24
        (Sec. 3, neoprene at room temperature, no pre-strain).
    eta_min : float, default 0.0
        Lower clip, so the law never returns negative damping at very low f.
    """

    eta: float = 0.15
    frequency_dependent: bool = False
    f_1: float = 1.0
    eta_1: float = 0.15
    f_2: float = 10.0
    eta_2: float = 0.24
    eta_min: float = 0.0

    def __post_init__(self) -> None:
        for name in ("eta", "eta_1", "eta_2", "eta_min"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"loss factor {name} = {v!r}; it must be finite and >= 0")
        if not (self.f_1 > 0 and self.f_2 > 0 and self.f_1 != self.f_2):
            raise ValueError(
                f"loss-factor law points f_1 = {self.f_1!r} Hz, f_2 = {self.f_2!r} Hz must be "
                "positive and distinct"
            )

    def __call__(self, f) -> np.ndarray:
        """Loss factor at frequency ``f`` [Hz] (array-like)."""
        f = np.asarray(f, float)
        if not self.frequency_dependent:
            return np.full_like(f, self.eta)
        slope = (self.eta_2 - self.eta_1) / np.log(self.f_2 / self.f_1)
        with np.errstate(divide="ignore"):
            val = self.eta_1 + slope * np.log(np.maximum(f, 1e-300) / self.f_1)
        return np.maximum(val, self.eta_min)


def damping(k, m, loss_factor: float | LossFactor = 0.15) -> np.ndarray:
    """Equivalent viscous damping per DoF, Eq. 8: ``c_j = eta_j sqrt(k_j m_j)``.

    Parameters
    ----------
    k : array (..., n)
        Stiffness per DoF [N/m or N m/rad].
    m : array (..., n)
        Mass or inertia per DoF [kg or kg m^2] (Eq. 2).
    loss_factor : float or LossFactor
        A constant eta, or a law evaluated at each DoF's natural frequency
        ``f_j = sqrt(k_j / m_j) / (2 pi)``.

    Returns
    -------
    c : array (..., n) [N s/m or N m s/rad]
    """
    k = np.asarray(k, float)
    m = np.asarray(m, float)
    if isinstance(loss_factor, LossFactor):
        eta = loss_factor(np.sqrt(k / m) / (2 * np.pi))
    else:
        eta = float(loss_factor)
        if not np.isfinite(eta) or eta < 0:
            raise ValueError(f"loss factor = {loss_factor!r}; it must be finite and >= 0")
    return eta * np.sqrt(k * m)


@dataclass(frozen=True)
class KCPreset:
    """A printed (k, c) set for the planar DoFs x, z, theta (SI)."""

    name: str
    k_x: float
    k_z: float
    k_theta: float
    c_x: float
    c_z: float
    c_theta: float
    source: str

    def k6(self) -> np.ndarray:
        """Stiffness vector of the six DoFs, using Eq. 9 for y and phi.

        psi has no printed value; the Eq. 17 FEM figure 40.12 N m/rad is used.
        """
        return np.array([self.k_x, self.k_x, self.k_z, self.k_theta, self.k_theta, 40.12])

    def c6(self) -> np.ndarray:
        """Damping vector of the six DoFs (Eq. 9); psi from Eq. 8 with eta = 0.15 and
        the bench I_z^(CJ) = 0.00958 kg m^2 (no printed value exists)."""
        c_psi = 0.15 * np.sqrt(40.12 * 0.00958333)
        return np.array([self.c_x, self.c_x, self.c_z, self.c_theta, self.c_theta, c_psi])


#: The paper's printed sets (erratum E4: keep them verbatim).
PRESETS: dict[str, KCPreset] = {
    "nominal": KCPreset("nominal", 14471.0, 1573.0, 9.361, 3.014, 6.756, 0.056, "Eq. 12"),
    "prototype": KCPreset("prototype", 16570.0, 3211.0, 15.42, 4.054, 12.87, 0.097, "Eq. 19"),
}
