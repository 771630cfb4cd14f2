"""Hand a calibration back to the optimiser (``model: {calibration: FILE}`` in a study).

:class:`CalibratedModel` turns a calibration record (the JSON the ``calibrate``
command writes) into stiffness and damping factors and the model changes the
exact linear model can carry; reading the file is the study loader's job.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CalibratedModel", "APPLIED", "NOT_APPLIED"]

#: Effects the linear exact model can represent, and how.
APPLIED = {
    "frequency_dependent_loss": "loss-factor law: eta(1 Hz) declared, eta(10 Hz) fitted",
    "cm_offset_coupling": "rigid-body fidelity (CM-offset coupling)",
    "bias_load": "constant load after latch added to the docking conditions",
}
NOT_APPLIED = {
    "channel_gain_mismatch": "a sensor effect: it changes the measurement, not the joint",
    "cubic_stiffness": "nonlinear: the exact linear model cannot represent it",
    "coulomb_friction": "nonlinear: the exact linear model cannot represent it",
}


class CalibratedModel:
    """Stiffness and damping factors and model changes from calibration.json."""

    def __init__(self, record: dict, source: str):
        self.source = source
        self.record = record
        p = record["parameters"]
        self.k_factor = np.array(
            [1.0, 1.0, p["k_z"]["scale"], p["k_theta"]["scale"], p["k_theta"]["scale"], 1.0]
        )
        self.c_factor = np.array(
            [1.0, 1.0, p["c_z"]["scale"], p["c_theta"]["scale"], p["c_theta"]["scale"], 1.0]
        )
        self.effects = {
            e["name"]: {q["name"]: q["value"] for q in e["parameters"]} for e in record["effects"]
        }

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
