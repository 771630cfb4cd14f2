"""Joint design parameters, their Table 1 bounds and named designs.

The six design parameters of the elastomeric joint (paper Sec. 2 and 4.1,
Table 1) are, in SI inside the model:

========  ===========================================  ======  ================
name      meaning                                      unit    Table 1 range
========  ===========================================  ======  ================
``d_e``   external diameter of the rubber rings        m       0.060 - 0.090
``d_i``   internal diameter of the rubber rings        m       0.030 - 0.060
``b``     axial distance between ring mid-planes       m       0.0135 - 0.0195
``t``     ring thickness                               m       0.0015 - 0.0045
``H``     hardness                                     Shore A 53 - 73
``eps_r`` radial pre-strain, Eq. 11 (a fraction)       1       0 - 0.015
========  ===========================================  ======  ================

The Table 2 prototype has ``b`` = 20.5 mm, above the Table 1 range, so
:meth:`JointDesign.prototype` is an extrapolated design by construction.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from .errors import DesignRangeError, DesignValueError

__all__ = [
    "PARAMETERS",
    "BOUNDS",
    "JointDesign",
    "as_design_array",
    "check_designs",
    "is_single",
]

#: Parameter names, in the column order of every (N, 6) design array.
PARAMETERS: tuple[str, ...] = ("d_e", "d_i", "b", "t", "H", "eps_r")

#: Table 1 ranges in SI (H in Shore A, eps_r a fraction).
BOUNDS: dict[str, tuple[float, float]] = {
    "d_e": (0.060, 0.090),
    "d_i": (0.030, 0.060),
    "b": (0.0135, 0.0195),
    "t": (0.0015, 0.0045),
    "H": (53.0, 73.0),
    "eps_r": (0.0, 0.015),
}

_LOW = np.array([BOUNDS[p][0] for p in PARAMETERS])
_HIGH = np.array([BOUNDS[p][1] for p in PARAMETERS])
# Relative slack on the bounds so that values typed in mm and converted to m
# (e.g. 13.5 mm -> 0.0135000000001 m) are not refused for round-off.
_RTOL = 1e-9


@dataclass(frozen=True)
class JointDesign:
    """One joint design (immutable), SI units.

    Parameters
    ----------
    d_e, d_i, b, t : float
        External and internal ring diameter, ring spacing and thickness [m].
    H : float
        Hardness [Shore A].
    eps_r : float
        Radial pre-strain as a fraction (Eq. 11); 1.5 % is 0.015.
    extrapolate : bool, default False
        Allow values outside the Table 1 ranges. The estimator then flags
        every result computed from this design as extrapolated.

    Raises
    ------
    DesignValueError
        A value is not finite, or ``d_i >= d_e``.
    DesignRangeError
        A value is outside Table 1 and ``extrapolate`` is False.
    """

    d_e: float
    d_i: float
    b: float
    t: float
    H: float
    eps_r: float
    extrapolate: bool = False

    def __post_init__(self) -> None:
        for p in PARAMETERS:
            v = getattr(self, p)
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise DesignValueError(
                    f"design parameter {p!r} must be a number, got {v!r}"
                ) from None
            object.__setattr__(self, p, fv)
        check_designs(self.to_array()[None, :], extrapolate=self.extrapolate)

    # -- named designs -------------------------------------------------
    @classmethod
    def nominal(cls) -> JointDesign:
        """The Table 1 nominal design (80, 40, 16.5, 1.5 mm, 73 Sh A, 0 %)."""
        return cls(0.080, 0.040, 0.0165, 0.0015, 73.0, 0.0)

    @classmethod
    def prototype(cls) -> JointDesign:
        """The Table 2 laboratory prototype (b = 20.5 mm, eps_r = 0.25 %).

        ``b`` lies outside the Table 1 range, so the design is built with
        ``extrapolate=True``.
        """
        return cls(0.080, 0.040, 0.0205, 0.0015, 73.0, 0.0025, extrapolate=True)

    # -- conversions ---------------------------------------------------
    def to_array(self) -> np.ndarray:
        """The design as a length-6 float array in :data:`PARAMETERS` order."""
        return np.array([getattr(self, p) for p in PARAMETERS], dtype=float)

    def to_dict(self) -> dict[str, float]:
        return {p: getattr(self, p) for p in PARAMETERS}

    @property
    def in_bounds(self) -> bool:
        """True when every parameter lies inside its Table 1 range."""
        return bool(in_bounds(self.to_array()[None, :])[0])

    @classmethod
    def from_array(cls, x: Iterable[float], extrapolate: bool = False) -> JointDesign:
        v = np.asarray(list(x), dtype=float)
        if v.shape != (6,):
            raise DesignValueError(f"a design needs 6 values {PARAMETERS}, got shape {v.shape}")
        return cls(*v.tolist(), extrapolate=extrapolate)

    @classmethod
    def from_dict(cls, d: Mapping[str, float], extrapolate: bool = False) -> JointDesign:
        unknown = set(d) - set(PARAMETERS)
        if unknown:
            raise DesignValueError(
                f"unknown design parameter(s) {sorted(unknown)}; valid names are {PARAMETERS}"
            )
        missing = [p for p in PARAMETERS if p not in d]
        if missing:
            raise DesignValueError(f"missing design parameter(s) {missing}")
        return cls(**{p: d[p] for p in PARAMETERS}, extrapolate=extrapolate)

    def replace(self, **changes: float) -> JointDesign:
        names = {f.name for f in fields(self)}
        bad = set(changes) - names
        if bad:
            raise DesignValueError(
                f"unknown design parameter(s) {sorted(bad)}; valid: {PARAMETERS}"
            )
        d = {n: getattr(self, n) for n in names}
        d.update(changes)
        return JointDesign(**d)


def in_bounds(x: np.ndarray) -> np.ndarray:
    """Boolean mask (N,) of designs inside every Table 1 range."""
    tol = _RTOL * np.maximum(np.abs(_HIGH), 1.0)
    return np.all((x >= _LOW - tol) & (x <= _HIGH + tol), axis=-1)


@njit(cache=True)
def _screen(x, lo, hi):
    """One compiled pass over (N, 6) designs: (rows failing a value check, in-bounds mask).

    The value checks are those of :func:`check_designs` (finite, d_i < d_e,
    positive, eps_r >= 0); ``lo``, ``hi`` are the bounds with their tolerance,
    compared as :func:`in_bounds` does.
    """
    N = x.shape[0]
    inside = np.empty(N, np.bool_)
    bad = 0
    for i in range(N):  # serial: a few ms per 10^6 designs, and a quick compile
        ok = True
        b = x[i, 1] >= x[i, 0] or x[i, 5] < 0.0
        for j in range(6):
            v = x[i, j]
            if not (v >= lo[j] and v <= hi[j]):
                ok = False
            if not np.isfinite(v) or (j < 5 and v <= 0.0):
                b = True
        inside[i] = ok
        if b:
            bad += 1
    return bad, inside


def check_designs(x: np.ndarray, extrapolate: bool = False) -> np.ndarray:
    """Validate an (N, 6) design array; return the per-row extrapolation flag.

    Raises :class:`DesignValueError` for non-finite values or ``d_i >= d_e``
    and, unless ``extrapolate``, :class:`DesignRangeError` naming the first
    offending parameter and row.
    """
    if x.ndim != 2 or x.shape[1] != 6:
        raise DesignValueError(f"designs must have shape (N, 6) {PARAMETERS}, got {x.shape}")
    if len(x) > 64 and x.dtype == np.float64:
        # large batches: one compiled pass; the checks below then only name the culprit
        tol = _RTOL * np.maximum(np.abs(_HIGH), 1.0)
        nbad, inside = _screen(x, _LOW - tol, _HIGH + tol)
        if nbad == 0:
            if not extrapolate and not inside.all():
                _raise_range(x, inside)
            return ~inside
    bad = ~np.isfinite(x)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise DesignValueError(
            f"design parameter {PARAMETERS[j]!r} (design row {i}) is {x[i, j]!r}; "
            "it must be a finite number"
        )
    geo = x[:, 1] >= x[:, 0]
    if geo.any():
        i = int(np.argmax(geo))
        raise DesignValueError(
            f"design row {i}: internal diameter d_i = {x[i, 1]:.6g} m must be smaller than "
            f"external diameter d_e = {x[i, 0]:.6g} m"
        )
    positive = x[:, :5] <= 0
    if positive.any():
        i, j = np.argwhere(positive)[0]
        raise DesignValueError(
            f"design parameter {PARAMETERS[j]!r} (design row {i}) = {x[i, j]:.6g} must be positive"
        )
    if (x[:, 5] < 0).any():
        i = int(np.argmax(x[:, 5] < 0))
        raise DesignValueError(
            f"design parameter 'eps_r' (design row {i}) = {x[i, 5]:.6g} must be >= 0 "
            "(the fits of Eq. 14-16 use eps_r to a fractional power)"
        )
    inside = in_bounds(x)
    if not extrapolate and not inside.all():
        _raise_range(x, inside)
    return ~inside


def _raise_range(x: np.ndarray, inside: np.ndarray) -> None:
    """Raise :class:`DesignRangeError` for the first design outside Table 1."""
    i = int(np.argmin(inside))
    tol = _RTOL * np.maximum(np.abs(_HIGH), 1.0)
    out = (x[i] < _LOW - tol) | (x[i] > _HIGH + tol)
    j = int(np.argmax(out))
    raise DesignRangeError(
        PARAMETERS[j],
        float(x[i, j]),
        float(_LOW[j]),
        float(_HIGH[j]),
        index=i if len(x) > 1 else None,
    )


def as_design_array(designs, extrapolate: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Coerce designs to an (N, 6) float array and validate them.

    Parameters
    ----------
    designs : JointDesign, sequence of JointDesign, or array_like (6,) or (N, 6)
        SI units, columns in :data:`PARAMETERS` order.
    extrapolate : bool
        Allow designs outside Table 1. A :class:`JointDesign` built with
        ``extrapolate=True`` is always allowed.

    Returns
    -------
    x : ndarray (N, 6)
    extrapolated : ndarray of bool (N,)
    """
    if isinstance(designs, JointDesign):
        return designs.to_array()[None, :], np.array([not designs.in_bounds])
    if isinstance(designs, (list, tuple)) and designs and isinstance(designs[0], JointDesign):
        x = np.stack([d.to_array() for d in designs])
        allowed = extrapolate or all(d.extrapolate for d in designs)
        if not allowed:
            flags = check_designs(x, extrapolate=True)
            ok = np.array([d.extrapolate for d in designs]) | ~flags
            if not ok.all():
                check_designs(x[~ok], extrapolate=False)
        return x, check_designs(x, extrapolate=True)
    x = np.asarray(designs, dtype=float)
    if x.ndim == 1:
        x = x[None, :]
    return x, check_designs(x, extrapolate=extrapolate)


def is_single(designs) -> bool:
    """True for one design (a :class:`JointDesign` or a (6,) array), not a batch."""
    if isinstance(designs, JointDesign):
        return True
    if isinstance(designs, (list, tuple)) and designs and isinstance(designs[0], JointDesign):
        return False
    return np.ndim(designs) == 1
