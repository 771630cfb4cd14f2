"""Hand a calibration back to the optimiser (``model: {calibration: FILE}`` in a study).

:class:`CalibratedModel` turns a calibration record (the JSON the ``calibrate``
command writes) into stiffness and damping factors and the model changes the
exact linear model can carry; reading the file is the study loader's job.
What is applied and how comes from the effect table (:mod:`.effects`).
"""

from __future__ import annotations

import numpy as np

from .effects import EFFECTS

__all__ = ["CalibratedModel", "APPLIED", "NOT_APPLIED"]

#: Effects the linear exact model can represent, and how.
APPLIED = {e.name: e.how for e in EFFECTS.values() if e.applied}
#: Effects it cannot, and why.
NOT_APPLIED = {e.name: e.how for e in EFFECTS.values() if not e.applied}


def _scale(p: dict, name: str) -> float:
    ent = p.get(name)
    if not ent:
        return 1.0
    if ent.get("identified", True) is False:
        return 1.0
    return float(ent.get("scale", 1.0))


class CalibratedModel:
    """Stiffness and damping factors and model changes from calibration.json.

    Attributes
    ----------
    k_factor, c_factor : ndarray
        (6,) factors over (x, y, z, theta_x, theta_y, theta_z): the planar
        scales k_x (x and y), k_z, k_theta (both tilts); 1 where the
        campaign did not identify a scale.
    effects : dict
        ``{effect: {parameter: value}}``.
    """

    def __init__(self, record: dict, source: str):
        self.source = source
        self.record = record
        p = record["parameters"]
        kx, kz, kt = (_scale(p, s) for s in ("k_x", "k_z", "k_theta"))
        cx, cz, ct = (_scale(p, s) for s in ("c_x", "c_z", "c_theta"))
        self.k_factor = np.array([kx, kx, kz, kt, kt, 1.0])
        self.c_factor = np.array([cx, cx, cz, ct, ct, 1.0])
        self.effects = {
            e["name"]: {q["name"]: q["value"] for q in e["parameters"]} for e in record["effects"]
        }
        if "cm_offset_coupling" in self.effects:
            # the coupling is the full rigid-body one (kappa = 1) at the identified CM offset
            self.effects["cm_offset_coupling"].setdefault("kappa", 1.0)

    def describe(self) -> dict:
        return {
            "calibration": self.source,
            "campaign": self.record.get("campaign"),
            "k_factor": self.k_factor.tolist(),
            "c_factor": self.c_factor.tolist(),
            "applied": {e: APPLIED[e] for e in self.effects if e in APPLIED},
            "not_applied": {e: NOT_APPLIED[e] for e in self.effects if e in NOT_APPLIED},
            "unexplained_residual": bool(self.record.get("unexplained")),
        }
