"""A measured test campaign as plain data (SI arrays), the input of calibration.

Files are read and written by the edge (:mod:`optimise.campaign_files`); this module
only holds what the fit needs: per run the post-processing inputs (design,
mass properties, latch instant) and the record (time, the two load-cell
channels of Eq. 20, the camera pose).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import model

__all__ = ["Campaign", "Run"]


@dataclass
class Run:
    """One run: its post-processing inputs and its record (SI)."""

    id: str
    file: str
    latch_time: float
    design: np.ndarray  # (6,) SI
    mass: float
    inertia_cm: np.ndarray  # (3,) principal moments
    cm_offset: np.ndarray  # (3,)
    t: np.ndarray
    F_ch0: np.ndarray
    F_ch1: np.ndarray
    pose: np.ndarray  # (T, 3) x, z, theta (NaN between frames)

    def mass_properties(self) -> model.MassProperties:
        return model.MassProperties(self.mass, self.inertia_cm, self.cm_offset)


@dataclass
class Campaign:
    """A campaign: declared loss factor, sensor set-up and runs."""

    name: str
    folder: Path
    loss_factor: float
    b_lc: float
    load_rate: float
    camera_rate: float
    runs: list[Run] = field(default_factory=list)
