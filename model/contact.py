"""Soft docking: from first contact of the probe with the drogue to the latch.

The bench of Sec. 5.1 (errata item 9): the probe is on the floating chaser,
the passive drogue is the joint's mobile part B on the fixed structure. The
planar (x, z, theta) phase from first contact to hard docking is integrated
for N cases at once (:mod:`model._contact_kernel`); at latch the chaser and
the drogue become one body whose state is handed to the existing post-latch
solution :func:`model.simulate` (``fidelity="rigid-body"``), so one call runs
approach -> contact -> latch -> ringing. The result types are in
:mod:`model.contact_results` (re-exported here).

Frames and signs (Sec. 2): z is the drogue (docking) axis, pointing from the
chaser into the target; x lateral; theta a rotation about y. The chaser
closes with a positive z velocity (Eq. 18 uses z' = +12 mm/s). The joint
deflection q = (x, z, theta) of CJ and the load on the stator ``k q + c q'``
per DoF (Eq. 4); the load cells of Eq. 20 read
``F_ch0 = F_z / 2 + T_y / b_LC`` and ``F_ch1 = F_z / 2 - T_y / b_LC``.

Bodies
------
Chaser
    :class:`~model.MassProperties` of the chaser with its probe: mass, the
    inertia about its CM (I_y is used) and ``cm``, the CM relative to the
    chaser's reference point. The reference point is the point that
    coincides with CJ when the probe is fully home (tip sphere touching the
    receptacle bottom, axes aligned); so ``MassProperties.bench_mockup()``
    (CM 85 mm behind CJ when docked, erratum 7) is read unchanged. The probe
    tip centre is ``z_e - r_tip`` ahead of the reference point on the chaser
    axis (``z_e`` the receptacle bottom in the drogue frame), or
    ``Interface.probe_offset`` when given.
Drogue
    The joint's mobile part B with the drogue: mass and I_y from
    :class:`Interface`, its CM at CJ (ASSUMPTION: B is symmetric about the
    plane between the two rubber rings and the drogue is short), carried by
    the joint's k and c in x, z, theta.

Contact law (per contact, normal n, penetration delta): Hunt-Crossley
``F_n = k_c delta^n (1 + 3 (1 - e) / 2 * delta_dot / v_in)``, never pulling,
``v_in`` the penetration rate at the located onset; regularised Coulomb
friction ``F_t = -mu F_n tanh(v_t / v_eps)``; both on the chaser and, with
the opposite sign, on the drogue at the drogue's surface point.

Latch: perfectly plastic at the relative pose reached (no pull-in);
linear momentum and the angular momentum about CJ are conserved, the
combined body's mass properties about CJ and its velocity at CJ become the
:class:`~model.Conditions` of the post-latch solution (the thrust stays on,
applied at the chaser's CM).

Joint damping is one set of dampers for the contact and the post-latch
phases: Eq. 8 ``c_j = eta sqrt(k_j m_j)`` with the modal masses of Eq. 2 of
the docked body (chaser + drogue, about CJ), unless a printed
:class:`~model.KCPreset` or explicit ``damping_coefficients`` are given.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from . import _contact_kernel as K
from . import _contact_layout as L
from . import warm as kernel_wait
from .chi import Stiffness, stiffness
from .conditions import Conditions
from .contact_results import CaptureResult, ContactHistory
from .damping import KCPreset, LossFactor, damping
from .design import JointDesign
from .errors import ContactParameterError
from .mass import MassProperties
from .simulate import simulate

__all__ = [
    "Approach",
    "Interface",
    "CaptureResult",
    "ContactHistory",
    "OUTCOMES",
    "TABLE3_JOINTS",
    "capture",
]

#: Outcome names by kernel code.
OUTCOMES = ("timeout", "captured", "backed out", "missed", "stopped")

#: Table 3 (errata item 6): the rigid polycarbonate set-up and the compliant
#: joint, k_x from Eq. 19 for both (the only printed k_x of the prototype;
#: the polycarbonate k_x was not measured), k_psi the Eq. 17 FEM value (it
#: does not enter the planar model).
TABLE3_JOINTS: dict[str, np.ndarray] = {
    "rigid": np.array([16570.0, 16570.0, 29206.0, 41.93, 41.93, 40.12]),
    "compliant": np.array([16570.0, 16570.0, 3265.0, 12.88, 12.88, 40.12]),
}


def _check(name, value, low=-np.inf, high=np.inf, low_open=False, high_open=False):
    v = np.asarray(value, float)
    lo_ok = v > low if low_open else v >= low
    hi_ok = v < high if high_open else v <= high
    if not np.all(np.isfinite(v) & lo_ok & hi_ok):
        bad = v[~(np.isfinite(v) & lo_ok & hi_ok)].ravel()[0]
        rng = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise ContactParameterError(name, float(bad), rng)
    return v


@dataclass(frozen=True)
class Approach:
    """State of the chaser at first contact (scalars or (N,) arrays, SI).

    Parameters
    ----------
    lateral : float or (N,)
        Lateral offset x of the probe tip centre from the drogue axis [m].
    tilt : float or (N,)
        Angle of the probe axis against the drogue axis, about +y [rad].
    lateral_velocity : float or (N,)
        x velocity of the probe tip [m/s].
    axial_velocity : float or (N,)
        Closing speed of the probe tip along +z, toward the target [m/s], >= 0.
    tilt_rate : float or (N,)
        Angular rate of the chaser about +y [rad/s].

    The chaser is placed with the tip at ``lateral`` and the axis at
    ``tilt``, ``Interface.start_gap`` back along the velocity direction from
    the point where it would first touch the drogue moving along the drogue
    axis (so the state above is the state at first contact, up to the tiny
    start gap).
    """

    lateral: np.ndarray = 0.0
    tilt: np.ndarray = 0.0
    lateral_velocity: np.ndarray = 0.0
    axial_velocity: np.ndarray = 0.02
    tilt_rate: np.ndarray = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = _check(f"approach.{f.name}", getattr(self, f.name))
            if v.ndim > 1:
                raise ContactParameterError(f"approach.{f.name} shape", v.shape, "() or (N,)")
            object.__setattr__(self, f.name, v)
        _check("approach.axial_velocity", self.axial_velocity, 0.0)
        sizes = {getattr(self, f.name).size for f in fields(self) if getattr(self, f.name).ndim}
        if len(sizes - {1}) > 1:
            raise ContactParameterError("approach array lengths", sorted(sizes), "one common N")

    @property
    def scalar(self) -> bool:
        """True when every field is a scalar (one case)."""
        return all(getattr(self, f.name).ndim == 0 for f in fields(self))

    def __len__(self) -> int:
        return max([getattr(self, f.name).size for f in fields(self)] + [1])

    def arrays(self, n: int) -> dict[str, np.ndarray]:
        return {f.name: np.broadcast_to(getattr(self, f.name), (n,)) for f in fields(self)}


@dataclass(frozen=True)
class Interface:
    """Drogue geometry, contact law and drogue inertia (SI, frozen).

    Geometry in the drogue frame (origin CJ, z into the target): the mouth
    plane at ``mouth_z`` (< 0, toward the chaser), the cone from the mouth
    radius down to the receptacle radius at the throat with half-angle
    ``half_angle`` from the axis, then the cylindrical receptacle of
    ``receptacle_depth`` ending at its bottom ``z_e``. In the plane the rim
    corners are (+-mouth_radius, mouth_z).

    Parameters
    ----------
    mouth_radius, half_angle, receptacle_radius, receptacle_depth, mouth_z
        Drogue geometry [m, rad].
    tip_radius : float
        Radius of the probe tip sphere and of the shaft (the probe is a
        capsule) [m].
    shaft_length : float
        Length of the shaft axis back from the tip-sphere centre [m].
    contact_stiffness, contact_exponent : float
        k_c [N/m^n] and n of the Hunt-Crossley law.
    restitution : float
        e in [0, 1] (1: elastic).
    friction : float
        Coulomb coefficient mu (0: frictionless).
    friction_velocity : float
        v_eps of ``tanh(v_t / v_eps)`` [m/s].
    min_approach_velocity : float
        Floor of v_in in the damping term [m/s] (grazing onsets).
    drogue_mass, drogue_inertia : float
        Mobile part B with the drogue: mass [kg] and I_y about CJ [kg m^2].
    latch_penetration : float
        The latch (the hard-docking switch at the receptacle bottom) fires
        when the tip sphere presses into the bottom by this much [m] ...
    latch_radius : float
        ... and its centre within this lateral distance of the axis [m].
    backout_distance : float
        Not captured once the tip centre is this far back out of the mouth
        plane [m].
    start_gap : float
        Distance of the start pose before first contact along the path [m].
    probe_offset : float or None
        Distance of the tip-sphere centre ahead of the chaser's reference
        point (the origin of ``MassProperties.cm``) along the chaser axis [m].
        None: ``bottom_z - tip_radius``, i.e. the reference point is the point
        that coincides with CJ when the probe is fully home, so that a
        ``MassProperties`` whose ``cm`` is given relative to CJ in the docked
        state (as ``bench_mockup``) is read unchanged.
    """

    mouth_radius: float
    half_angle: float
    receptacle_radius: float
    receptacle_depth: float
    mouth_z: float
    tip_radius: float
    shaft_length: float
    contact_stiffness: float
    contact_exponent: float = 1.5
    restitution: float = 0.5
    friction: float = 0.2
    friction_velocity: float = 1e-3
    min_approach_velocity: float = 1e-3
    drogue_mass: float = 0.12
    drogue_inertia: float = 1.2e-4
    latch_penetration: float = 2e-6
    latch_radius: float = np.inf
    backout_distance: float = 0.02
    start_gap: float = 1e-4
    probe_offset: float | None = None

    def __post_init__(self) -> None:
        pos = (
            "mouth_radius",
            "receptacle_radius",
            "receptacle_depth",
            "tip_radius",
            "shaft_length",
            "contact_stiffness",
            "contact_exponent",
            "friction_velocity",
            "min_approach_velocity",
            "drogue_mass",
            "drogue_inertia",
            "backout_distance",
            "start_gap",
        )
        for n in pos:
            object.__setattr__(
                self, n, float(_check(f"interface.{n}", getattr(self, n), 0.0, low_open=True))
            )
        object.__setattr__(
            self,
            "half_angle",
            float(_check("interface.half_angle", self.half_angle, 0.0, np.pi / 2, True, True)),
        )
        object.__setattr__(
            self, "restitution", float(_check("interface.restitution", self.restitution, 0.0, 1.0))
        )
        object.__setattr__(
            self, "friction", float(_check("interface.friction", self.friction, 0.0))
        )
        object.__setattr__(self, "mouth_z", float(_check("interface.mouth_z", self.mouth_z)))
        object.__setattr__(
            self,
            "latch_penetration",
            float(_check("interface.latch_penetration", self.latch_penetration, 0.0)),
        )
        if self.probe_offset is not None:
            object.__setattr__(
                self, "probe_offset", float(_check("interface.probe_offset", self.probe_offset))
            )
        lr = float(self.latch_radius)
        if not lr > 0:
            raise ContactParameterError("interface.latch_radius", lr, "(0, inf]")
        object.__setattr__(self, "latch_radius", lr)
        if self.receptacle_radius >= self.mouth_radius:
            raise ContactParameterError(
                "interface.receptacle_radius",
                self.receptacle_radius,
                f"(0, mouth_radius = {self.mouth_radius:g})",
            )
        if self.tip_radius >= self.receptacle_radius:
            raise ContactParameterError(
                "interface.tip_radius",
                self.tip_radius,
                f"(0, receptacle_radius = {self.receptacle_radius:g})",
            )

    @classmethod
    def bench(cls) -> Interface:
        """A drogue for the 2U bench of Sec. 5.1 (every number an ASSUMPTION).

        The paper gives no drogue geometry, only that the mechanism of [5]
        tolerates more than +-20 mm in x and +-5 deg in theta (Sec. 5.1):

        * mouth radius 30 mm: the mouth must clear the 20 mm offset plus the
          5 mm tip radius and the 5 deg tilt, and fit the 80 mm joint ring
          (d_e) on a 10 cm CubeSat face;
        * cone half-angle 50 deg: steep enough that the probe slides in under
          the 76 mN fan thrust for mu up to 1 / tan(50 deg) = 0.84;
        * receptacle radius 6.5 mm (1.5 mm radial clearance on the tip),
          depth 12 mm; mouth plane 30 mm in front of CJ, so the receptacle
          bottom is 1.7 mm past CJ (the joint sits around the drogue);
        * probe: 5 mm tip/shaft radius, 30 mm of shaft (the probe protrudes
          from the chaser's front face, which is 35 mm behind CJ when docked
          with the CM 85 mm behind it);
        * contact: Hunt-Crossley, n = 1.5 (Hertz, sphere on a surface),
          k_c = 5e7 N/m^1.5 (a 5 mm polymer tip on a 3D-printed drogue wall,
          Hertz with E* ~ 0.5 GPa, the lower end because the wall also
          bends), e = 0.5 (polymer pairs at cm/s), mu = 0.2, v_eps = 1 mm/s;
        * drogue + joint part B: 0.12 kg and I_y = 1.2e-4 kg m^2 about CJ
          (a 60 mm printed cone with an aluminium ring);
        * latch when the tip presses the receptacle bottom by 2 um (~0.1 N on
          the bottom switch), any lateral offset inside the receptacle;
          back-out at 20 mm.

        Its computed envelope (:func:`model.misalignment_tolerance`) covers
        the +-20 mm, +-5 deg rectangle with the rigid joint of Table 3 (see
        docs/validation.md and the tests).
        """
        return cls(
            mouth_radius=0.030,
            half_angle=np.deg2rad(50.0),
            receptacle_radius=0.0065,
            receptacle_depth=0.012,
            mouth_z=-0.030,
            tip_radius=0.005,
            shaft_length=0.030,
            contact_stiffness=5e7,
            contact_exponent=1.5,
            restitution=0.5,
            friction=0.2,
            friction_velocity=1e-3,
            min_approach_velocity=1e-3,
            drogue_mass=0.12,
            drogue_inertia=1.2e-4,
            latch_penetration=2e-6,
            latch_radius=np.inf,
            backout_distance=0.02,
            start_gap=1e-4,
        )

    def replace(self, **changes) -> Interface:
        return replace(self, **changes)

    # derived geometry (drogue frame)
    @property
    def throat_z(self) -> float:
        """z of the throat (cone bottom) [m]."""
        return self.mouth_z + (self.mouth_radius - self.receptacle_radius) / np.tan(self.half_angle)

    @property
    def bottom_z(self) -> float:
        """z_e of the receptacle bottom [m]."""
        return self.throat_z + self.receptacle_depth

    @property
    def tip_offset(self) -> float:
        """Tip-centre position ahead of the chaser reference point [m]."""
        if self.probe_offset is not None:
            return self.probe_offset
        return self.bottom_z - self.tip_radius

    @property
    def reference_z(self) -> float:
        """z of the chaser reference point relative to CJ when docked, aligned and
        fully home [m] (0 unless ``probe_offset`` is given)."""
        return self.bottom_z - self.tip_radius - self.tip_offset


# ----------------------------------------------------------------------------
# assembly


def _joint_kc(joint, m6_docked, loss_factor, damping_coefficients):
    """(k6, c6) rows (1 or N) for the joint input: k from the preset, the
    Stiffness, Table 3 or the chi-estimator (Eq. 13-16); c printed (preset)
    or Eq. 8 ``c_j = eta sqrt(k_j m_j)`` with the docked modal masses."""
    if isinstance(joint, KCPreset):
        k6, c6 = joint.k6()[None, :], joint.c6()[None, :]
    else:
        if isinstance(joint, Stiffness):
            k6 = np.asarray(joint.as_array(), float)
        elif isinstance(joint, str):
            if joint not in TABLE3_JOINTS:
                raise ContactParameterError("joint", joint, f"one of {tuple(TABLE3_JOINTS)}")
            k6 = TABLE3_JOINTS[joint][None, :]
        elif isinstance(joint, (JointDesign, list, tuple, np.ndarray)):
            k6 = stiffness(joint).as_array()  # design errors propagate
        else:
            raise TypeError(
                "joint must be a Stiffness, KCPreset, JointDesign / design array, or one of "
                f"{tuple(TABLE3_JOINTS)}; got {type(joint).__name__}"
            )
        k6 = np.atleast_2d(k6)
        c6 = damping(k6, m6_docked, loss_factor)
    if damping_coefficients is not None:
        c6 = np.atleast_2d(np.asarray(damping_coefficients, float))
        if c6.shape[-1] != 6:
            raise ContactParameterError("damping_coefficients shape", c6.shape, "(6,) or (N, 6)")
        _check("damping_coefficients", c6, 0.0)
    return np.atleast_2d(k6), np.atleast_2d(c6)


def _docked_modal_masses(mass: MassProperties, iface: Interface) -> np.ndarray:
    """Eq. 2 masses of chaser + drogue docked at the nominal pose (rows, 6)."""
    if iface.reference_z != 0.0:
        mass = MassProperties(
            mass.mass, mass.inertia_cm, np.asarray(mass.cm) + [0.0, 0.0, iface.reference_z]
        )
    m6 = np.atleast_2d(mass.modal_masses()).reshape(-1, 6).copy()
    m6[:, :3] += iface.drogue_mass
    m6[:, 3:] += iface.drogue_inertia  # drogue inertia isotropic (ASSUMPTION)
    return m6


@dataclass
class _Assembly:
    params: np.ndarray
    y0: np.ndarray
    k6: np.ndarray
    c6: np.ndarray
    inertia_c: np.ndarray  # (N, 3, 3) chaser inertia about its CM
    touched: np.ndarray
    n: int
    scalar: bool


def _assemble(joint, mass, approach, iface, *, thrust, t_max, loss_factor, damping_coefficients):
    if not isinstance(approach, Approach):
        raise TypeError(f"approach must be an Approach, got {type(approach).__name__}")
    if mass is None:
        mass = MassProperties.bench_mockup()
    if not isinstance(mass, MassProperties):
        raise TypeError(f"mass must be a MassProperties, got {type(mass).__name__}")
    iface = Interface.bench() if iface is None else iface
    if not isinstance(iface, Interface):
        raise TypeError(f"interface must be an Interface, got {type(iface).__name__}")
    _check("thrust", thrust, 0.0)
    _check("t_max", t_max, 0.0, low_open=True)
    m6 = _docked_modal_masses(mass, iface)
    k6, c6 = _joint_kc(joint, m6, loss_factor, damping_coefficients)
    mc = np.atleast_1d(mass.mass).reshape(-1)
    Ic = np.asarray(mass.inertia_cm, float).reshape(-1, 3, 3)
    cm = np.asarray(mass.cm, float).reshape(-1, 3)
    na = len(approach)
    sizes = [len(k6), len(c6), len(mc), len(Ic), len(cm), na]
    N = max(sizes)
    if any(s not in (1, N) for s in sizes):
        raise ContactParameterError("batch sizes", sizes, f"each 1 or {N}")
    b = lambda a: np.broadcast_to(a, (N,) + a.shape[1:])  # noqa: E731
    k6, c6, mc, Ic, cm = b(k6), b(c6), b(mc), b(Ic), b(cm)
    P = np.empty((N, L.NP))
    P[:, L.P_RM] = iface.mouth_radius
    P[:, L.P_ZM] = iface.mouth_z
    P[:, L.P_RR] = iface.receptacle_radius
    P[:, L.P_ZB] = iface.throat_z
    P[:, L.P_ZE] = iface.bottom_z
    P[:, L.P_RT] = iface.tip_radius
    P[:, L.P_LS] = iface.shaft_length
    P[:, L.P_TIPZ] = iface.tip_offset
    P[:, L.P_CX] = cm[:, 0]
    P[:, L.P_CZ] = cm[:, 2]
    P[:, L.P_MC] = mc
    P[:, L.P_IC] = Ic[:, 1, 1]
    P[:, L.P_MD] = iface.drogue_mass
    P[:, L.P_ID] = iface.drogue_inertia
    P[:, L.P_KX], P[:, L.P_KZ], P[:, L.P_KT] = k6[:, 0], k6[:, 2], k6[:, 4]
    P[:, L.P_DX], P[:, L.P_DZ], P[:, L.P_DT] = c6[:, 0], c6[:, 2], c6[:, 4]
    P[:, L.P_KC] = iface.contact_stiffness
    P[:, L.P_NC] = iface.contact_exponent
    P[:, L.P_E] = iface.restitution
    P[:, L.P_MU] = iface.friction
    P[:, L.P_VEPS] = iface.friction_velocity
    P[:, L.P_THRUST] = float(thrust)
    P[:, L.P_ZLATCH] = iface.bottom_z - iface.tip_radius + iface.latch_penetration
    P[:, L.P_RLATCH] = iface.latch_radius if np.isfinite(iface.latch_radius) else 1e300
    P[:, L.P_ZBACK] = iface.mouth_z - iface.backout_distance
    P[:, L.P_VINMIN] = iface.min_approach_velocity
    P[:, L.P_TMAX] = float(t_max)
    a = iface.half_angle
    P[:, L.P_UX], P[:, L.P_UZ] = -np.sin(a), np.cos(a)
    P[:, L.P_L0] = (iface.mouth_radius - iface.receptacle_radius) / np.sin(a)
    P[:, L.P_LR] = iface.receptacle_depth
    P[:, L.P_IW2] = 1.0 / iface.shaft_length**2
    P[:, L.P_STOP2] = 0.0
    ap = approach.arrays(N)
    vx = np.ascontiguousarray(ap["lateral_velocity"], float)
    vz = np.ascontiguousarray(ap["axial_velocity"], float)
    sp = np.hypot(vx, vz)
    ux = np.where(sp > 0, vx / np.where(sp > 0, sp, 1.0), 0.0)
    uz = np.where(sp > 0, vz / np.where(sp > 0, sp, 1.0), 1.0)
    pose = np.zeros((N, 4))
    K.place(  # fresh writable copies: one compiled signature whatever the caller passed
        P,
        np.array(ap["lateral"], float),
        np.array(ap["tilt"], float),
        ux,
        uz,
        iface.start_gap,
        pose,
    )
    y0 = np.zeros((N, L.NS))
    y0[:, :3] = pose[:, :3]
    # chaser CM velocity from the tip velocity and the rate: v_cm = v_tip - w x r
    phi = pose[:, 2]
    bx, bz = -cm[:, 0], iface.tip_offset - cm[:, 2]
    rx = bx * np.cos(phi) + bz * np.sin(phi)
    rz = -bx * np.sin(phi) + bz * np.cos(phi)
    w = ap["tilt_rate"]
    y0[:, 6] = vx - w * rz
    y0[:, 7] = vz + w * rx
    y0[:, 8] = w
    return _Assembly(
        params=np.ascontiguousarray(P),
        y0=np.ascontiguousarray(y0),
        k6=np.ascontiguousarray(k6),
        c6=np.ascontiguousarray(c6),
        inertia_c=np.ascontiguousarray(Ic),
        touched=pose[:, 3] > 0,
        n=N,
        scalar=approach.scalar and N == 1,
    )


def error_scale(rtol: float) -> np.ndarray:
    """Per-component (absolute, relative) error scale of the 12 states.

    Positions and angles are controlled absolutely (penetrations are a few
    micrometres on coordinates of tenths of a metre): rtol times 0.1 mm and
    1 mrad; velocities mixed: rtol times (1 cm/s or 0.1 rad/s + |v|).
    """
    sc = np.empty((L.NS, 2))
    sc[[0, 1, 3, 4], 0] = rtol * 1e-4
    sc[[2, 5], 0] = rtol * 1e-3
    sc[:6, 1] = 0.0
    sc[[6, 7, 9, 10], 0] = rtol * 1e-2
    sc[[8, 11], 0] = rtol * 1e-1
    sc[6:, 1] = rtol
    return sc


def _latch_state(asm: _Assembly, yend: np.ndarray, idx: np.ndarray, thrust: float):
    """Combined body and its Conditions after a perfectly plastic latch.

    Linear momentum and the angular momentum about CJ are conserved; the
    joint forces are finite, so the latch impulse is internal.
    """
    P = asm.params[idx]
    y = yend[idx]
    mc, md, Id = P[:, L.P_MC], P[:, L.P_MD], P[:, L.P_ID]
    M = mc + md
    rc = np.stack([y[:, 0] - y[:, 3], y[:, 1] - y[:, 4]], 1)  # chaser CM from CJ (x, z)
    rel = (mc[:, None] * rc) / M[:, None]  # combined CM from CJ
    phi = y[:, 2]
    c, s = np.cos(phi), np.sin(phi)
    R = np.zeros((len(idx), 3, 3))
    R[:, 0, 0], R[:, 0, 2], R[:, 1, 1], R[:, 2, 0], R[:, 2, 2] = c, s, 1.0, -s, c
    Ic = R @ asm.inertia_c[idx] @ np.swapaxes(R, 1, 2)

    def steiner(m, d):  # (n,), (n, 3)
        d2 = np.einsum("ni,ni->n", d, d)
        return m[:, None, None] * (d2[:, None, None] * np.eye(3) - np.einsum("ni,nj->nij", d, d))

    z0 = np.zeros(len(idx))
    d_c = np.stack([rc[:, 0] - rel[:, 0], z0, rc[:, 1] - rel[:, 1]], 1)
    d_d = np.stack([-rel[:, 0], z0, -rel[:, 1]], 1)
    I_cm = Ic + steiner(mc, d_c) + Id[:, None, None] * np.eye(3) + steiner(md, d_d)
    cm3 = np.stack([rel[:, 0], z0, rel[:, 1]], 1)
    mass = MassProperties(M, I_cm, cm3, "chaser + drogue at latch")
    # momentum about CJ
    vc = y[:, 6:8]
    vd = y[:, 9:11]
    Px = mc * vc[:, 0] + md * vd[:, 0]
    Pz = mc * vc[:, 1] + md * vd[:, 1]
    H = Ic[:, 1, 1] * y[:, 8] + mc * (rc[:, 1] * vc[:, 0] - rc[:, 0] * vc[:, 1]) + Id * y[:, 11]
    Icj = I_cm[:, 1, 1] + M * (rel[:, 0] ** 2 + rel[:, 1] ** 2)
    A = np.zeros((len(idx), 3, 3))
    A[:, 0, 0] = A[:, 1, 1] = M
    A[:, 0, 2] = A[:, 2, 0] = M * rel[:, 1]
    A[:, 1, 2] = A[:, 2, 1] = -M * rel[:, 0]
    A[:, 2, 2] = Icj
    V = np.linalg.solve(A, np.stack([Px, Pz, H], 1)[:, :, None])[:, :, 0]
    vel = np.zeros((len(idx), 6))
    vel[:, 0], vel[:, 2], vel[:, 4] = V[:, 0], V[:, 1], V[:, 2]
    disp = np.zeros((len(idx), 6))
    disp[:, 0], disp[:, 2], disp[:, 4] = y[:, 3], y[:, 4], y[:, 5]
    F = np.stack([thrust * s, z0, thrust * c], 1)
    # thrust acts at the chaser CM: its moment about the combined CM
    tq = np.stack([z0, d_c[:, 2] * F[:, 0] - d_c[:, 0] * F[:, 2], z0], 1)
    return mass, Conditions(velocity=vel, displacement=disp, force=F, torque=tq)


def capture(
    joint,
    mass: MassProperties | None,
    approach: Approach,
    interface: Interface | None = None,
    *,
    thrust: float = 0.076,
    t_max: float = 5.0,
    rtol: float = 1e-6,
    max_step: float = 0.01,
    episode_gap: float = 2e-3,
    loss_factor: float | LossFactor = 0.15,
    damping_coefficients=None,
    histories: bool = False,
    history_dt: float = 1e-3,
    post_latch: bool = True,
    stop_at_second_contact: bool = False,
    squeeze: bool | None = None,
) -> CaptureResult:
    """Soft docking from first contact to latch, then the post-latch ringing.

    Parameters
    ----------
    joint : Stiffness, KCPreset, JointDesign / (N, 6) design array, or "rigid" / "compliant"
        The joint's k (and c for a preset). A design goes through the
        chi-estimator (Eq. 13-16); "rigid" / "compliant" are
        :data:`TABLE3_JOINTS`. Damping: Eq. 8 with ``loss_factor`` and the
        docked modal masses (Eq. 2), unless a preset or
        ``damping_coefficients`` (6,) / (N, 6) give it.
    mass : MassProperties or None
        The chaser with its probe (default :meth:`MassProperties.bench_mockup`).
    approach : Approach
        State at first contact, one or N cases.
    interface : Interface, optional
        Default :meth:`Interface.bench`.
    thrust : float
        Constant thrust along the chaser axis at its CM [N]; the bench fans
        give 0.076 N (Sec. 5.1); 0 for none. Kept on after latch.
    t_max : float
        Time-out of the contact phase, from the start pose [s].
    rtol : float
        Error tolerance of the Tsitouras 5(4) integrator; the absolute
        parts follow from it (:func:`error_scale`).
    max_step : float
        Largest step [s].
    episode_gap : float
        Free flight shorter than this joins two contacts into one episode [s].
    loss_factor : float or LossFactor
        eta of Eq. 8.
    damping_coefficients : array (6,) or (N, 6), optional
        Explicit joint damping per DoF (x, y, z, phi, theta, psi).
    histories : bool
        Record :class:`ContactHistory` on a grid of ``history_dt``.
    post_latch : bool
        Run :func:`model.simulate` on the captured cases.
    stop_at_second_contact : bool
        End each case at the onset of its second contact episode (outcome
        ``"stopped"``, not captured): the initial peaks (:meth:`CaptureResult.first_peak`,
        Table 3's F_zi, T_yi) are then complete and equal to those of the full
        run, at a fraction of its cost; the other outputs cover the shortened phase.
    squeeze : bool, optional
        Return scalars for one case; default: when a single scalar approach
        and a single joint and mass are given.

    Returns
    -------
    CaptureResult
    """
    _check("rtol", rtol, 1e-14, 1e-2)
    _check("max_step", max_step, 0.0, low_open=True)
    _check("episode_gap", episode_gap, 0.0)
    _check("history_dt", history_dt, 0.0, low_open=True)
    kernel_wait.wait("contact")  # on a cold start another process may be compiling the kernels
    asm = _assemble(
        joint,
        mass,
        approach,
        interface,
        thrust=thrust,
        t_max=t_max,
        loss_factor=loss_factor,
        damping_coefficients=damping_coefficients,
    )
    N = asm.n
    if stop_at_second_contact:
        asm.params[:, L.P_STOP2] = 1.0
    T = int(np.floor(t_max / history_dt)) + 1 if histories else 0
    hist = np.empty((N, L.NH, T))
    out = np.zeros((N, L.NO))
    yend = np.zeros((N, L.NS))
    vin = np.zeros((N, L.NF))
    K.run_cases(
        asm.params,
        asm.y0,
        error_scale(float(rtol)),
        float(max_step),
        float(episode_gap),
        float(history_dt),
        hist,
        out,
        yend,
        vin,
    )
    code = out[:, L.O_OUTCOME].astype(int)
    captured = code == L.CAPTURED
    t_first = np.where(out[:, L.O_TFIRST] >= 0, out[:, L.O_TFIRST], np.nan)
    latch_time = np.where(captured, out[:, L.O_TEND] - t_first, np.nan)
    idx = np.flatnonzero(captured)
    lc = lm = pl = None
    if idx.size:
        lm, lc = _latch_state(asm, yend, idx, float(thrust))
        if post_latch:
            pl = simulate(
                Stiffness.from_array(asm.k6[idx]),
                lm,
                lc,
                fidelity="rigid-body",
                dofs="planar",
                damping_coefficients=asm.c6[idx],
            )
    res = CaptureResult(
        captured=captured,
        outcome=np.array([OUTCOMES[c] for c in code]),
        n_contacts=out[:, L.O_NCONT].astype(int),
        peak_contact_force=out[:, L.O_PEAKFN],
        latch_time=latch_time,
        latch_conditions=lc,
        latch_mass=lm,
        post_latch=pl,
        contact_velocity=out[:, L.O_VI],
        first_contact_time=t_first,
        max_penetration=out[:, L.O_PEN],
        max_simultaneous=out[:, L.O_NSIM].astype(int),
        min_closing_speed=np.where(out[:, L.O_VZMIN] < 1e299, out[:, L.O_VZMIN], np.nan),
        contact_peak=out[:, [L.O_PFX, L.O_PFZ, L.O_PTY]],
        contact_first=out[:, [L.O_FFX, L.O_FFZ, L.O_FTY]],
        end_time=out[:, L.O_TEND],
        end_state=yend,
        n_steps=out[:, L.O_NSTEP].astype(int),
        captured_index=idx,
        histories=ContactHistory(np.arange(T) * history_dt, hist) if histories else None,
    )
    sq = asm.scalar if squeeze is None else bool(squeeze)
    if sq:
        if N != 1:
            raise ContactParameterError("squeeze with cases", N, "1")
        return res[0]
    return res
