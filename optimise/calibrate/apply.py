"""Hand a calibration back to the optimiser (``model: {calibration: FILE}`` in a study)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["CalibratedModel", "load_calibration"]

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


def load_calibration(path: str | Path, study_file: str) -> CalibratedModel:
    from ..errors import StudyError

    p = Path(path)
    if not p.is_absolute():
        p = Path(study_file).parent / p
    try:
        rec = json.loads(p.read_text())
        rec["parameters"]["k_z"]["scale"]
    except FileNotFoundError:
        raise StudyError(
            study_file,
            "model.calibration",
            str(path),
            f"calibration file {p} not found (run python -m optimise calibrate)",
        ) from None
    except (ValueError, KeyError, TypeError):
        raise StudyError(
            study_file,
            "model.calibration",
            str(path),
            "not a calibration.json written by python -m optimise calibrate",
        ) from None
    return CalibratedModel(rec, str(p))
