"""The ``interface`` section of a study: the probe-drogue, its checks and its model object."""

from __future__ import annotations

import numpy as np

import model

from .fields import Angle, Force, Inertia, LengthMM, Mass, Strict
from .input_errors import StudyError

__all__ = ["InterfaceCfg", "check_interface"]

_BENCH = model.Interface.bench()


class InterfaceCfg(Strict):
    """The probe-drogue interface (:class:`model.Interface`); defaults
    :meth:`model.Interface.bench` (every number an ASSUMPTION, see its docstring).

    Lengths in mm, the half-angle in deg, the contact stiffness k_c as a bare
    number in N/m^n, masses in kg, the drogue inertia in kg m^2.
    """

    tip_radius: LengthMM = _BENCH.tip_radius
    probe_length: LengthMM = _BENCH.shaft_length
    mouth_radius: LengthMM = _BENCH.mouth_radius
    half_angle: Angle = _BENCH.half_angle
    receptacle_radius: LengthMM = _BENCH.receptacle_radius
    receptacle_depth: LengthMM = _BENCH.receptacle_depth
    mouth_z: LengthMM = _BENCH.mouth_z
    contact_stiffness: float = _BENCH.contact_stiffness
    contact_exponent: float = _BENCH.contact_exponent
    restitution: float = _BENCH.restitution
    friction: float = _BENCH.friction
    drogue_mass: Mass = _BENCH.drogue_mass
    drogue_inertia: Inertia = _BENCH.drogue_inertia
    latch_penetration: LengthMM = _BENCH.latch_penetration
    latch_radius: LengthMM | None = None  # None: anywhere inside the receptacle
    backout_distance: LengthMM = _BENCH.backout_distance
    thrust: Force = 0.076  # axial push during the contact phase

    def build(self) -> model.Interface:
        """The :class:`model.Interface` (SI)."""
        return _BENCH.replace(
            tip_radius=self.tip_radius,
            shaft_length=self.probe_length,
            mouth_radius=self.mouth_radius,
            half_angle=self.half_angle,
            receptacle_radius=self.receptacle_radius,
            receptacle_depth=self.receptacle_depth,
            mouth_z=self.mouth_z,
            contact_stiffness=self.contact_stiffness,
            contact_exponent=self.contact_exponent,
            restitution=self.restitution,
            friction=self.friction,
            drogue_mass=self.drogue_mass,
            drogue_inertia=self.drogue_inertia,
            latch_penetration=self.latch_penetration,
            latch_radius=np.inf if self.latch_radius is None else self.latch_radius,
            backout_distance=self.backout_distance,
        )


#: Checks of the interface section: key -> (test, what is allowed).
_CHECKS = {
    "half_angle": (lambda i: 0 < i.half_angle < np.pi / 2, "an angle in (0, 90) deg"),
    "receptacle_radius": (
        lambda i: 0 < i.receptacle_radius < i.mouth_radius,
        "> 0 and below mouth_radius (a receptacle wider than the mouth captures nothing)",
    ),
    "tip_radius": (
        lambda i: 0 < i.tip_radius < i.receptacle_radius,
        "> 0 and below receptacle_radius (the tip must fit the receptacle)",
    ),
    "mouth_radius": (lambda i: i.mouth_radius > 0, "> 0 mm"),
    "receptacle_depth": (lambda i: i.receptacle_depth > 0, "> 0 mm"),
    "probe_length": (lambda i: i.probe_length > 0, "> 0 mm"),
    "mouth_z": (lambda i: i.mouth_z < 0, "< 0 mm (the mouth lies toward the chaser)"),
    "contact_stiffness": (lambda i: i.contact_stiffness > 0, "> 0 (N/m^n)"),
    "contact_exponent": (lambda i: 1.0 <= i.contact_exponent <= 3.0, "in [1, 3]"),
    "restitution": (lambda i: 0 <= i.restitution <= 1, "in [0, 1]"),
    "friction": (lambda i: i.friction >= 0, ">= 0"),
    "drogue_mass": (lambda i: i.drogue_mass > 0, "> 0 kg"),
    "drogue_inertia": (lambda i: i.drogue_inertia > 0, "> 0 kg m^2"),
    "latch_penetration": (lambda i: i.latch_penetration >= 0, ">= 0 mm"),
    "latch_radius": (lambda i: i.latch_radius is None or i.latch_radius > 0, "> 0 mm"),
    "backout_distance": (lambda i: i.backout_distance > 0, "> 0 mm"),
    "thrust": (lambda i: i.thrust >= 0, ">= 0 N"),
}
#: Keys whose value the message shows as is (bare numbers), and the masses and forces
#: (neither in mm); every other float of the section is a length, shown in mm.
_BARE = ("contact_stiffness", "contact_exponent", "restitution", "friction")
_NOT_MM = ("drogue_mass", "drogue_inertia", "thrust")


def check_interface(iface: InterfaceCfg, file: str) -> None:
    """Refuse an interface that cannot capture or that :class:`model.Interface` refuses.

    Raises
    ------
    StudyError
        Naming ``interface.<key>``, the value in the study-file unit, and what is allowed.
    """
    for key, (ok, allowed) in _CHECKS.items():
        if not ok(iface):
            v = getattr(iface, key)
            if key == "half_angle":
                v = f"{np.rad2deg(v):g} deg"
            elif key in _BARE:
                pass
            elif isinstance(v, float) and key not in _NOT_MM:
                v = f"{v * 1e3:g} mm"
            raise StudyError(file, f"interface.{key}", v, allowed)
    try:
        iface.build()
    except model.ContactParameterError as e:
        raise StudyError(file, "interface", ..., str(e)) from None
