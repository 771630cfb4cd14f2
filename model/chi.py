"""The chi-estimator: joint stiffness from the six design parameters.

Eq. 13 multiplies the nominal stiffnesses of Eq. 12 by one empirical
modifier per design parameter (Eq. 14-16), each a fit of the one-at-a-time
FEM study of the paper's appendix (Fig. A1-A3). Lengths are in metres, H in
Shore A and eps_r a fraction, which makes every modifier 1.00 +- 0.01 at the
Table 1 nominal design.

Errata choices (``docs/errata.md`` has the full record):

* **E1** -- the first term of chi_de^(z) (Eq. 15) is printed ``3.844^-6``;
  we use ``3.844e6``, which gives chi_de^(z)(80 mm) = 1.0004 (the literal
  reading gives 0.958 and breaks Eq. 12).
* **E2** -- chi_b^(x) (Eq. 14) is printed ``5.222 b^0.914``, which is 0.12 at
  nominal. We use the normalised power law ``(b / 16.5 mm)^0.914`` (exactly 1
  at nominal; the printed coefficient with b in decimetres gives 1.006). The
  Table 2 prototype then gives k_x = 17.9 kN/m against the 16.57 kN/m printed
  in Eq. 19 (+8 %); that disagreement is the paper's, and it is kept.

The paper fits only k_x, k_z, k_theta. Eq. 9 (axial symmetry) gives
k_y = k_x and k_phi = k_theta. For k_psi (torsion about the symmetry axis)
there is no fit; see :func:`k_psi` for the derivation from the single
6-DoF FEM point of Eq. 17.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import erfinv

from ._chi_kernel import chi_stiffness
from .design import PARAMETERS, as_design_array, is_single

__all__ = [
    "K0",
    "K_3D",
    "DOFS",
    "Stiffness",
    "modifiers",
    "stiffness",
    "youngs_modulus",
    "k_psi_membrane",
]

#: Nominal stiffnesses, Eq. 12 [N/m, N/m, N m/rad].
K0 = {"x": 14471.0, "z": 1573.0, "theta": 9.361}

#: Stiffnesses of the single 6-DoF FEM run at the nominal design, Eq. 17.
K_3D = {
    "x": 16028.0,
    "y": 19724.0,
    "z": 1574.0,
    "phi": 9.501,
    "theta": 9.472,
    "psi": 40.12,
}

#: The six joint DoFs of Eq. 1, in the column order of every stiffness array.
DOFS: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi")

_B_NOMINAL = 0.0165  # m, Table 1 nominal ring spacing (reference of erratum E2)


def youngs_modulus(H):
    """Young's modulus from Shore A hardness, Eq. 5 [Pa].

    ``E = (erfinv(H/100) / 3.186e-4)^2`` in Pa (Eq. 5 prints the factor
    1e-6 to express it in MPa). At 73 Sh A this is 5.99 MPa; the text's
    20.21 MPa does not follow from Eq. 5 (erratum E3). The chi-estimator does
    not use E; the torsional stiffness :func:`k_psi_membrane` does, and with
    5.99 MPa it reproduces the FEM value of Eq. 17 within 0.2 %, which
    supports Eq. 5 over the text's figure.
    """
    H = np.asarray(H, dtype=float)
    return (erfinv(H / 100.0) / 3.186e-4) ** 2


def modifiers(designs, extrapolate: bool = False) -> dict[str, dict[str, np.ndarray]]:
    """The 18 modifier coefficients chi_p^(dof) of Eq. 14-16.

    Parameters
    ----------
    designs : JointDesign or array_like (N, 6)
        SI units, see :mod:`model.design`.

    Returns
    -------
    dict
        ``out[dof][param]`` is an (N,) array, ``dof`` in ``("x", "z",
        "theta")`` and ``param`` in :data:`model.design.PARAMETERS`.
    """
    x, _ = as_design_array(designs, extrapolate=extrapolate)
    return _modifiers(x)


def _modifiers(x: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    de, di, b, t, H, er = (x[:, j] for j in range(6))
    one = np.ones_like(de)
    return {
        # Eq. 14 (erratum E2 on chi_b)
        "x": {
            "d_e": 5.298e-5 * de**-3.598 + 0.528,
            "d_i": 0.262 * np.exp(33.3 * di) + 7.48e-6 * np.exp(178.1 * di),
            "b": (b / _B_NOMINAL) ** 0.914,
            "t": 668.7 * t,
            "H": 3.27e-7 * H**3.444 + 0.1465,
            "eps_r": 4.922 * er + 1.0,
        },
        # Eq. 15 (erratum E1 on chi_de)
        "z": {
            "d_e": 3.844e6 * np.exp(-228.9 * de) + 108.1 * np.exp(-59.08 * de),
            "d_i": 0.056 * np.exp(70.86 * di) + 4.341e-6 * np.exp(235.9 * di),
            "b": one,
            "t": 1.596e7 * t**2.523 - 0.1985,
            "H": 3.438e-7 * H**3.432 + 0.145,
            "eps_r": 346.7 * er**0.9688 + 1.0,
        },
        # Eq. 16
        "theta": {
            "d_e": 4.062e-6 * de**-4.556 + 0.5945,
            "d_i": 0.211 * np.exp(37.28 * di) + 1.137e-4 * np.exp(158.2 * di),
            "b": 2197.0 * b**1.872,
            "t": 1.688e4 * t**1.545 + 0.269,
            "H": 1.167e-6 * H**3.157 + 0.110,
            "eps_r": 19.35 * er**0.9073 + 1.0,
        },
    }


def k_psi_membrane(x: np.ndarray) -> np.ndarray:
    """Torsional stiffness of two annular membranes, closed form [N m/rad].

    An annulus of thickness t clamped at radius r_e and twisted at r_i
    carries a uniform torque T with shear stress T / (2 pi r^2 t); integrating
    the shear strain gives ``k = 4 pi G t / (1/r_i^2 - 1/r_e^2)`` per ring,
    with G = E / 3 (incompressible rubber) and E from Eq. 5. Two rings act in
    parallel. At the nominal design this gives 40.17 N m/rad against the FEM
    value 40.12 N m/rad of Eq. 17 (+0.12 %).
    """
    de, di, t, H = x[:, 0], x[:, 1], x[:, 3], x[:, 4]
    G = youngs_modulus(H) / 3.0
    return 2.0 * 4.0 * np.pi * G * t / (4.0 / di**2 - 4.0 / de**2)


_NOMINAL_X = np.array([[0.080, 0.040, 0.0165, 0.0015, 73.0, 0.0]])
_K_PSI_SCALE = K_3D["psi"] / float(k_psi_membrane(_NOMINAL_X)[0])
_ANCHOR = np.array(
    [
        float(np.prod([_modifiers(_NOMINAL_X)[d][p][0] for p in PARAMETERS]))
        for d in ("x", "x", "z", "theta", "theta")
    ]
    + [1.0]
)


@dataclass(frozen=True)
class Stiffness:
    """Joint stiffness per DoF for N designs (SI).

    Parameters
    ----------
    k : ndarray (N, 6)
        Stiffness in :data:`DOFS` order: k_x, k_y, k_z [N/m], k_phi,
        k_theta, k_psi [N m/rad].
    flags : ndarray of bool (N,)
        True where the design lies outside Table 1 (the fits are then used
        outside the range they were made on).
    squeeze : bool
        One design in: the accessors return floats.

    The accessors ``k_x`` ... ``k_psi`` and ``extrapolated`` give (N,) arrays,
    or scalars when ``squeeze``; :meth:`as_array` always gives (N, 6).
    """

    k: np.ndarray
    flags: np.ndarray
    squeeze: bool = False

    def __len__(self) -> int:
        return int(self.k.shape[0])

    def _get(self, j: int):
        v = self.k[:, j]
        return float(v[0]) if self.squeeze else v

    k_x = property(lambda self: self._get(0), doc="k_x [N/m]")
    k_y = property(lambda self: self._get(1), doc="k_y [N/m] (Eq. 9: = k_x)")
    k_z = property(lambda self: self._get(2), doc="k_z [N/m]")
    k_phi = property(lambda self: self._get(3), doc="k_phi [N m/rad] (Eq. 9: = k_theta)")
    k_theta = property(lambda self: self._get(4), doc="k_theta [N m/rad]")
    k_psi = property(lambda self: self._get(5), doc="k_psi [N m/rad]")

    @property
    def extrapolated(self):
        """Design outside Table 1: (N,) bool, or a bool when squeezed."""
        return bool(self.flags[0]) if self.squeeze else self.flags

    def as_array(self) -> np.ndarray:
        """(N, 6) array in :data:`DOFS` order (shared: do not modify)."""
        return self.k

    def __getitem__(self, key: str):
        """``k["k_z"]``: the named accessor."""
        if not (isinstance(key, str) and key in {f"k_{d}" for d in DOFS}):
            raise KeyError(f"{key!r}; valid keys: {[f'k_{d}' for d in DOFS]}")
        return getattr(self, key)

    def to_pandas(self):
        import pandas as pd

        return pd.DataFrame(
            {f"k_{d}": self.k[:, j] for j, d in enumerate(DOFS)} | {"extrapolated": self.flags}
        )

    @classmethod
    def from_array(cls, k, extrapolated=None) -> Stiffness:
        """Build from a (6,) or (N, 6) array in :data:`DOFS` order (e.g. measured values)."""
        k = np.asarray(k, dtype=float)
        single = k.ndim == 1
        k = np.atleast_2d(k)
        if k.ndim != 2 or k.shape[1] != 6:
            raise ValueError(f"stiffness array must have 6 columns {DOFS}, got {k.shape}")
        if not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise ValueError("every stiffness must be finite and positive")
        ex = np.zeros(len(k), bool) if extrapolated is None else np.atleast_1d(extrapolated)
        return cls(k.copy(), np.asarray(ex, bool).copy(), squeeze=single)


def stiffness(
    designs, *, extrapolate: bool = False, anchor: bool = False, squeeze: bool | None = None
) -> Stiffness:
    """Joint stiffness of one or N designs, Eq. 13 extended to 6 DoF.

    ``k_x = k_x0 prod_p chi_p^(x)`` and likewise for z and theta (Eq. 13,
    modifiers Eq. 14-16, nominal values Eq. 12). Eq. 9 gives k_y = k_x and
    k_phi = k_theta. k_psi is the membrane torsion formula
    :func:`k_psi_membrane` scaled so that the nominal design returns the
    Eq. 17 FEM value 40.12 N m/rad exactly (a 0.12 % correction), times the
    pre-strain modifier of the other in-plane mode, chi_eps^(x) (an
    assumption: the paper has no pre-strained torsion result).

    Parameters
    ----------
    designs : JointDesign, list of JointDesign, or array_like (6,) / (N, 6)
        SI units; columns ``d_e, d_i, b, t, H, eps_r``.
    extrapolate : bool, default False
        Allow designs outside Table 1 (they are flagged in the result).
    anchor : bool, default False
        Divide each product of modifiers by its value at the nominal design,
        so that the nominal design returns Eq. 12 exactly. The default is the
        paper's own arithmetic (raw modifiers): it returns k_x, k_z, k_theta
        at nominal 0.28 %, 0.56 % and 1.22 % above Eq. 12 (the modifiers'
        fit residuals multiplied together) and it is the arithmetic that
        reproduces the prototype values of Eq. 19 (15.42 N m/rad); anchoring
        would move the prototype's k_theta 1.2 % below Eq. 19.
    squeeze : bool, optional
        Return floats from the accessors; default: when one design is given
        (a :class:`JointDesign` or a (6,) array).

    Returns
    -------
    Stiffness
        Accessors k_x, k_y, k_z, k_phi, k_theta, k_psi: (N,) arrays, or
        floats for one design.

    Examples
    --------
    >>> from model import JointDesign, stiffness
    >>> round(stiffness(JointDesign.nominal()).k_z)
    1582
    """
    x, flags = as_design_array(designs, extrapolate=extrapolate)
    single = is_single(designs)
    k = chi_stiffness(np.ascontiguousarray(x), K0["x"], K0["z"], K0["theta"], _K_PSI_SCALE)
    if anchor:
        k = k / _ANCHOR
    return Stiffness(k, np.asarray(flags, bool), single if squeeze is None else bool(squeeze))


def stiffness_reference(designs, *, extrapolate: bool = False) -> np.ndarray:
    """Plain-numpy Eq. 13 (N, 6), the reference for the compiled :func:`stiffness`."""
    x, _ = as_design_array(designs, extrapolate=extrapolate)
    chi = _modifiers(x)
    prod = {d: np.prod(np.stack([chi[d][p] for p in PARAMETERS]), axis=0) for d in chi}
    k_x = K0["x"] * prod["x"]
    k_t = K0["theta"] * prod["theta"]
    k_psi = _K_PSI_SCALE * k_psi_membrane(x) * chi["x"]["eps_r"]
    return np.stack([k_x, k_x, K0["z"] * prod["z"], k_t, k_t, k_psi], axis=-1)
