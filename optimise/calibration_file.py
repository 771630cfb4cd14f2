"""The calibration.json files a study names, read and checked for the study.

``model.calibration`` applies a file's identified scales to the model
(:func:`load_calibration`); ``uncertainty.inputs.<k>.from_calibration`` takes
an input's lognormal from a file (:func:`calibration_lognormal`). Both paths
are relative to the study file; a missing or foreign file is a StudyError
naming the key.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from scipy import stats

from uq.calibrate.apply import CalibratedModel

from .input_errors import StudyError

__all__ = ["FROM_CALIBRATION", "calibration_lognormal", "load_calibration"]

#: uncertain inputs a calibration's identified scales can feed (``from_calibration``)
FROM_CALIBRATION = ("k_x", "k_z", "k_theta")


def _calibration_path(path: str | Path, study_file: str) -> Path:
    p = Path(path)
    return p if p.is_absolute() else Path(study_file).parent / p


def _read_calibration(path: str | Path, study_file: str, key: str) -> tuple[dict, Path]:
    """The record of a calibration.json named at ``key`` of a study, and its path."""
    p = _calibration_path(path, study_file)
    try:
        rec = json.loads(p.read_text())
        rec["parameters"]["k_z"]["scale"]
    except FileNotFoundError:
        raise StudyError(
            study_file,
            key,
            str(path),
            f"calibration file {p} not found (run python -m optimise calibrate)",
        ) from None
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        raise StudyError(
            study_file,
            key,
            str(path),
            "not a calibration.json written by python -m optimise calibrate",
        ) from None
    return rec, p


def load_calibration(path: str | Path, study_file: str) -> CalibratedModel:
    """The calibration a study's ``model.calibration`` names, as model changes."""
    rec, p = _read_calibration(path, study_file, "model.calibration")
    return CalibratedModel(rec, str(p))


def calibration_lognormal(path: str, study_file: str, name: str, applied: str | None = None):
    """``uncertainty.inputs.<name>: {from_calibration: path}`` as a scipy.stats lognormal.

    The factor on the estimator's ``name`` is ``median * exp(sigma N(0, 1))`` with
    ``median`` and ``sigma`` stored under ``lognormal_inputs.<name>`` of the file
    (``CalibrationResult.lognormal``). When the study's ``model.calibration`` is the
    same file, the identified scale is already applied to the model and the factor
    is centred on 1 (only the uncertainty is added).
    """
    key = f"uncertainty.inputs.{name}.from_calibration"
    if name not in FROM_CALIBRATION:
        raise StudyError(
            study_file, key, path, f"only {', '.join(FROM_CALIBRATION)} can come from a calibration"
        )
    rec, p = _read_calibration(path, study_file, key)
    ent = (rec.get("lognormal_inputs") or {}).get(name) or {}
    sigma, median = ent.get("sigma"), ent.get("median")
    if not ent.get("identified") or sigma is None or median is None:
        raise StudyError(
            study_file,
            key,
            path,
            f"the campaign of {p} did not identify {name} (lognormal_inputs.{name}.identified "
            "is false): give the input a distribution instead",
        )
    if not (math.isfinite(sigma) and sigma > 0 and math.isfinite(median) and median > 0):
        raise StudyError(
            study_file, key, path, f"lognormal_inputs.{name} needs finite median > 0 and sigma > 0"
        )
    if applied is not None and _calibration_path(applied, study_file).resolve() == p.resolve():
        median = 1.0
    return stats.lognorm(float(sigma), scale=float(median))
