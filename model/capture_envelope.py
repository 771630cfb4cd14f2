"""Capture envelope and misalignment tolerance of a docking interface.

:func:`capture_map` runs :func:`model.capture` over a grid of approach
states at first contact (lateral offset x tilt, optionally x closing speed).
:func:`misalignment_tolerance` finds, for one or N joints, the largest
centred rectangle ``|x| <= a, |theta| <= b`` of a given aspect ratio inside
the capture region: the scale of the rectangle is bisected on the region's
boundary (every bisection step runs the rectangle's boundary points of all
designs in one vectorised call), not read off a grid. The aspect defaults
to the Sec. 5.1 requirement, 20 mm : 5 deg, so a scale >= 1 means the
interface meets it. The pure-axis tolerances (lateral at zero tilt, tilt at
zero offset) are bisected alongside.

Inputs and internals are SI; the tolerance is reported in mm and deg
(``lateral_mm``, ``tilt_deg``) and in SI (``lateral``, ``tilt``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .chi import Stiffness
from .contact import Approach, Interface, _check, _docked_modal_masses, _joint_kc, capture
from .errors import ContactParameterError
from .mass import MassProperties

__all__ = [
    "CaptureMap",
    "Tolerance",
    "capture_map",
    "misalignment_tolerance",
    "rectangle_captured",
    "SEC51_TOLERANCE",
]

#: The Sec. 5.1 requirement: +-20 mm lateral, +-5 deg tilt (SI half-widths).
SEC51_TOLERANCE = (0.020, float(np.deg2rad(5.0)))


@dataclass(frozen=True)
class CaptureMap:
    """Capture outcome over a grid of approach states.

    Arrays are (L, T) over ``lateral`` x ``tilt``, or (L, T, V) when a
    closing-speed axis was asked for.
    """

    lateral: np.ndarray
    tilt: np.ndarray
    axial_velocity: np.ndarray
    captured: np.ndarray
    n_contacts: np.ndarray
    peak_contact_force: np.ndarray
    outcome: np.ndarray
    latch_time: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        return self.captured.shape

    def to_pandas(self):
        """Long table: one row per grid point (lateral_m, tilt_rad, axial_velocity_m_s, ...)."""
        import pandas as pd

        L, T, V = np.meshgrid(self.lateral, self.tilt, self.axial_velocity, indexing="ij")
        shp = L.shape

        def flat(a):
            return np.asarray(a).reshape(shp).ravel()

        return pd.DataFrame(
            {
                "lateral_m": L.ravel(),
                "tilt_rad": T.ravel(),
                "axial_velocity_m_s": V.ravel(),
                "captured": flat(self.captured),
                "n_contacts": flat(self.n_contacts),
                "peak_contact_force_N": flat(self.peak_contact_force),
                "latch_time_s": flat(self.latch_time),
                "outcome": flat(self.outcome),
            }
        )


def capture_map(
    joint,
    mass: MassProperties | None,
    lateral_grid,
    tilt_grid,
    interface: Interface | None = None,
    axial_velocity=0.02,
    *,
    lateral_velocity: float = 0.0,
    tilt_rate: float = 0.0,
    **options,
) -> CaptureMap:
    """Capture over lateral offset [m] x tilt [rad] at first contact.

    Parameters
    ----------
    joint, mass, interface
        As :func:`model.capture` (one joint).
    lateral_grid, tilt_grid : array_like (L,), (T,)
        Tip offset [m] and probe tilt [rad] at first contact.
    axial_velocity : float or array_like (V,)
        Closing speed [m/s]; an array adds a third axis.
    lateral_velocity, tilt_rate : float
        Held fixed over the grid.
    **options
        Passed to :func:`model.capture` (``thrust``, ``t_max``, ``rtol``...).
    """
    lat = np.atleast_1d(np.asarray(lateral_grid, float))
    til = np.atleast_1d(np.asarray(tilt_grid, float))
    vel = np.asarray(axial_velocity, float)
    third = vel.ndim > 0
    vel = np.atleast_1d(vel)
    for name, g in (("lateral_grid", lat), ("tilt_grid", til), ("axial_velocity", vel)):
        if g.ndim != 1 or g.size == 0:
            raise ContactParameterError(f"{name} shape", g.shape, "a non-empty 1-D grid")
    L, T, V = np.meshgrid(lat, til, vel, indexing="ij")
    n = L.size
    res = capture(
        joint,
        mass,
        Approach(
            L.ravel(),
            T.ravel(),
            np.full(n, float(lateral_velocity)),
            V.ravel(),
            np.full(n, float(tilt_rate)),
        ),
        interface,
        post_latch=False,
        squeeze=False,
        **options,
    )
    shp = L.shape if third else L.shape[:2]
    return CaptureMap(
        lateral=lat,
        tilt=til,
        axial_velocity=vel,
        captured=res.captured.reshape(shp),
        n_contacts=res.n_contacts.reshape(shp),
        peak_contact_force=res.peak_contact_force.reshape(shp),
        outcome=res.outcome.reshape(shp),
        latch_time=res.latch_time.reshape(shp),
    )


@dataclass(frozen=True)
class Tolerance:
    """Misalignment tolerance of N joints (SI fields and mm / deg views).

    Attributes
    ----------
    lateral, tilt : (N,)
        Half-widths of the largest centred rectangle of the given aspect
        inside the capture region [m, rad].
    scale : (N,)
        The rectangle's size relative to ``aspect`` (>= 1: the reference
        rectangle, by default +-20 mm x +-5 deg, is covered).
    lateral_only, tilt_only : (N,)
        Largest |x| at zero tilt and |theta| at zero offset such that the
        whole axis segment's end points are captured [m, rad].
    aspect : (2,)
        The reference half-widths (lateral [m], tilt [rad]).
    at_limit : (N,)
        True where the bisection's upper bound was captured (tolerance >= it).
    """

    lateral: np.ndarray
    tilt: np.ndarray
    scale: np.ndarray
    lateral_only: np.ndarray
    tilt_only: np.ndarray
    aspect: np.ndarray
    at_limit: np.ndarray

    @property
    def lateral_mm(self) -> np.ndarray:
        return self.lateral * 1e3

    @property
    def tilt_deg(self) -> np.ndarray:
        return np.rad2deg(self.tilt)

    def __len__(self) -> int:
        return int(np.asarray(self.scale).size)

    def to_pandas(self):
        import pandas as pd

        return pd.DataFrame(
            {
                "lateral_mm": np.atleast_1d(self.lateral_mm),
                "tilt_deg": np.atleast_1d(self.tilt_deg),
                "scale": np.atleast_1d(self.scale),
                "lateral_only_mm": np.atleast_1d(self.lateral_only) * 1e3,
                "tilt_only_deg": np.rad2deg(np.atleast_1d(self.tilt_only)),
                "at_limit": np.atleast_1d(self.at_limit),
            }
        )


def _boundary(m: int) -> np.ndarray:
    """Unit-rectangle boundary points (P, 2): m per edge including the corners."""
    u = np.linspace(-1.0, 1.0, m)
    pts = [(x, s) for x in u for s in (-1.0, 1.0)]
    pts += [(s, y) for y in u[1:-1] for s in (-1.0, 1.0)]
    return np.array(pts)


def misalignment_tolerance(
    joint,
    mass: MassProperties | None = None,
    interface: Interface | None = None,
    *,
    axial_velocity: float = 0.02,
    lateral_velocity: float = 0.0,
    tilt_rate: float = 0.0,
    aspect=SEC51_TOLERANCE,
    points_per_edge: int = 5,
    scale_max: float = 3.0,
    iterations: int = 12,
    loss_factor=0.15,
    damping_coefficients=None,
    **options,
) -> Tolerance:
    """Largest centred (lateral, tilt) rectangle inside the capture region.

    The rectangle ``|x| <= s a_0, |theta| <= s b_0`` (``aspect = (a_0,
    b_0)``) counts as inside when every one of its boundary points
    (``points_per_edge`` per edge, corners included) is captured; ``s`` is
    bisected in ``[0, scale_max]`` for ``iterations`` steps (resolution
    ``scale_max / 2**iterations``). The region is assumed star-shaped about
    the aligned approach (captured by construction). The pure-axis
    tolerances are bisected at the same time on ``[0, scale_max a_0]`` and
    ``[0, scale_max b_0]``.

    Parameters
    ----------
    joint : as :func:`model.capture`; N rows give N tolerances in one run
    mass, interface : as :func:`model.capture`
    axial_velocity, lateral_velocity, tilt_rate : float
        The approach velocities, held fixed [m/s, rad/s].
    aspect : (float, float)
        Reference half-widths [m, rad]; default the Sec. 5.1 requirement.
    **options
        Passed to :func:`model.capture`.

    Returns
    -------
    Tolerance
    """
    a0, b0 = (float(v) for v in aspect)
    _check("aspect lateral", a0, 0.0, low_open=True)
    _check("aspect tilt", b0, 0.0, low_open=True)
    _check("scale_max", scale_max, 0.0, low_open=True)
    if int(points_per_edge) < 2:
        raise ContactParameterError("points_per_edge", points_per_edge, "[2, inf)")
    if int(iterations) < 1:
        raise ContactParameterError("iterations", iterations, "[1, inf)")
    mass = MassProperties.bench_mockup() if mass is None else mass
    iface = Interface.bench() if interface is None else interface
    k6, c6 = _joint_kc(joint, _docked_modal_masses(mass, iface), loss_factor, damping_coefficients)
    n = max(len(k6), len(c6))
    k6 = np.broadcast_to(k6, (n, 6))
    c6 = np.broadcast_to(c6, (n, 6))
    B = _boundary(int(points_per_edge))
    P = len(B)
    lo = np.zeros((3, n))  # rectangle scale, lateral-only, tilt-only (in units of a0/b0)
    hi = np.full((3, n), float(scale_max))
    ok_hi = None
    for it in range(int(iterations) + 1):
        s = hi if it == 0 else 0.5 * (lo + hi)
        # rectangle boundary points, then +-lateral at zero tilt, then +-tilt at zero offset
        lat = np.concatenate(
            [
                s[0][:, None] * a0 * B[None, :, 0],
                s[1][:, None] * a0 * np.array([[-1.0, 1.0]]),
                np.zeros((n, 2)),
            ],
            axis=1,
        )
        til = np.concatenate(
            [
                s[0][:, None] * b0 * B[None, :, 1],
                np.zeros((n, 2)),
                s[2][:, None] * b0 * np.array([[-1.0, 1.0]]),
            ],
            axis=1,
        )
        m = lat.shape[1]
        res = capture(
            Stiffness.from_array(np.repeat(k6, m, axis=0)),
            mass,
            Approach(
                lat.ravel(),
                til.ravel(),
                np.full(n * m, float(lateral_velocity)),
                np.full(n * m, float(axial_velocity)),
                np.full(n * m, float(tilt_rate)),
            ),
            iface,
            damping_coefficients=np.repeat(c6, m, axis=0),
            post_latch=False,
            squeeze=False,
            **options,
        )
        cap = res.captured.reshape(n, m)
        ok = np.stack([cap[:, :P].all(1), cap[:, P : P + 2].all(1), cap[:, P + 2 :].all(1)])
        if it == 0:
            ok_hi = ok
            lo = np.where(ok, hi, lo)
            continue
        lo = np.where(ok, s, lo)
        hi = np.where(ok, hi, s)
    return Tolerance(
        lateral=lo[0] * a0,
        tilt=lo[0] * b0,
        scale=lo[0],
        lateral_only=lo[1] * a0,
        tilt_only=lo[2] * b0,
        aspect=np.array([a0, b0]),
        at_limit=ok_hi[0],
    )


def rectangle_captured(
    joint,
    mass: MassProperties | None,
    interface: Interface | None,
    half_widths,
    *,
    axial_velocity: float = 0.02,
    lateral_velocity: float = 0.0,
    tilt_rate: float = 0.0,
    points_per_edge: int = 5,
    loss_factor=0.15,
    **options,
) -> np.ndarray:
    """Whether each case captures the whole rectangle ``|x| <= a, |theta| <= b``.

    The test behind :func:`misalignment_tolerance` at one scale: every one of the
    rectangle's boundary points (``points_per_edge`` per edge, corners included)
    captured, without the bisection. Each of the N cases has its own joint, chaser
    and loss factor, so a Monte Carlo over the chaser's mass properties and the
    joint's stiffness runs in one vectorised call.

    Parameters
    ----------
    joint : Stiffness (N or 1 rows), as :func:`model.capture`
    mass : MassProperties with N (or 1) samples
    interface : Interface
    half_widths : (float, float)
        The rectangle's half-widths (a [m], b [rad]).
    axial_velocity, lateral_velocity, tilt_rate : float
        The approach velocities [m/s, rad/s].
    loss_factor : float or (N,) array
        eta of Eq. 8 per case (with the docked modal masses of each case's chaser).
    **options
        Passed to :func:`model.capture`.

    Returns
    -------
    (N,) bool
    """
    a0, b0 = (float(v) for v in half_widths)
    _check("half-width lateral", a0, 0.0)
    _check("half-width tilt", b0, 0.0)
    if int(points_per_edge) < 2:
        raise ContactParameterError("points_per_edge", points_per_edge, "[2, inf)")
    mass = MassProperties.bench_mockup() if mass is None else mass
    iface = Interface.bench() if interface is None else interface
    k6 = np.atleast_2d(np.asarray(joint.as_array(), float))
    m6 = _docked_modal_masses(mass, iface)
    eta = np.atleast_1d(np.asarray(loss_factor, float))
    n = max(len(k6), len(m6), len(eta))
    k6 = np.broadcast_to(k6, (n, 6))
    c6 = eta.reshape(-1, 1) * np.sqrt(k6 * m6)  # Eq. 8 per case
    B = _boundary(int(points_per_edge))
    P = len(B)
    if mass.size > 1:
        mass = MassProperties(
            np.repeat(np.broadcast_to(mass.mass, (n,)), P),
            np.repeat(np.broadcast_to(mass.inertia_cm, (n, 3, 3)), P, axis=0),
            np.repeat(np.broadcast_to(mass.cm, (n, 3)), P, axis=0),
        )
    res = capture(
        Stiffness.from_array(np.repeat(k6, P, axis=0)),
        mass,
        Approach(
            np.tile(a0 * B[:, 0], n),
            np.tile(b0 * B[:, 1], n),
            np.full(n * P, float(lateral_velocity)),
            np.full(n * P, float(axial_velocity)),
            np.full(n * P, float(tilt_rate)),
        ),
        iface,
        damping_coefficients=np.repeat(np.broadcast_to(c6, (n, 6)), P, axis=0),
        post_latch=False,
        squeeze=False,
        **options,
    )
    return np.asarray(res.captured, bool).reshape(n, P).all(axis=1)
