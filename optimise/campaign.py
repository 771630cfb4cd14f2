"""Measured test campaigns: the folder format, its loader and writer.

A campaign is a folder with ``campaign.yaml`` and the run files it names::

    name: bench-2026-12
    joint: {d_e: 80 mm, d_i: 40 mm, b: 20.5 mm, t: 1.5 mm, H: 73, eps_r: 0.25 %}
    chaser: {mass: 2.3 kg, inertia_cm: [0.00958, 0.00383, 0.00958], cm_offset: [0, 0, -0.085]}
    loss_factor: 0.15
    sensors: {load_cell_spacing: 0.138, load_rate: 1000, camera_rate: 10}
    runs:
      - {id: r1, file: r1.csv, latch_time: 0.5}
      - {id: r2, file: r2.csv, latch_time: 0.5, chaser: {mass: 2.8 kg}}

Each run file is CSV with the header ``t_s,F_ch0_N,F_ch1_N,x_m,z_m,theta_rad``;
the pose columns are NaN between camera frames. Values are bare numbers in
the units above (mm for joint lengths, % for eps_r, Shore A for H, SI
elsewhere) or unit strings. Bad data is refused naming the file, the row and
the column; nothing is dropped silently.
"""

from __future__ import annotations

import copy
import csv
import math
from pathlib import Path

import numpy as np
import yaml

import model
from model.design import PARAMETERS
from uq.calibrate.campaign import Campaign, Run

from .errors import InputFileError
from .output import write_atomic
from .study import _PINT, _SI, DESIGN_UNITS
from .units import QuantityError, to_si

__all__ = ["Campaign", "Run", "load_campaign", "write_campaign", "HEADER"]

HEADER = ("t_s", "F_ch0_N", "F_ch1_N", "x_m", "z_m", "theta_rad")
_TOP = {"name", "joint", "chaser", "loss_factor", "sensors", "runs"}
_CHASER = {"mass": ("kg", "kg"), "inertia_cm": ("kg*m^2", "kg*m^2"), "cm_offset": ("m", "m")}
_SENSORS = {"load_cell_spacing": ("m", "m"), "load_rate": ("Hz", "Hz"), "camera_rate": ("Hz", "Hz")}


def _err(file, key, value, allowed):
    return InputFileError(str(file), key, value, allowed)


def _check_keys(d, allowed, file, path):
    if not isinstance(d, dict):
        raise _err(file, path.rstrip("."), d, "must be a mapping")
    import difflib

    for k in d:
        if k not in allowed:
            close = difflib.get_close_matches(str(k), sorted(allowed), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise _err(file, f"{path}{k}", ..., f"unknown key{hint} Valid: {sorted(allowed)}")


def _qty(v, unit, si, file, key):
    try:
        return to_si(v, unit, si)
    except QuantityError as e:
        raise _err(file, key, v, str(e)) from None


def _design(d, file, key):
    _check_keys(d, set(PARAMETERS), file, f"{key}.")
    missing = [p for p in PARAMETERS if p not in d]
    if missing:
        raise _err(file, f"{key}.{missing[0]}", ..., "required")
    x = np.array(
        [
            _qty(d[p], _PINT[DESIGN_UNITS[p]], _SI[DESIGN_UNITS[p]], file, f"{key}.{p}")
            for p in PARAMETERS
        ]
    )
    try:
        model.JointDesign.from_array(x, extrapolate=True)
    except model.DesignValueError as e:
        raise _err(file, key, d, str(e)) from None
    return x


def _chaser(d, file, key):
    _check_keys(d, set(_CHASER), file, f"{key}.")
    out = {}
    for k, (u, si) in _CHASER.items():
        if k not in d:
            raise _err(file, f"{key}.{k}", ..., "required")
        v = d[k]
        if k == "mass":
            out[k] = _qty(v, u, si, file, f"{key}.{k}")
            if not out[k] > 0:
                raise _err(file, f"{key}.{k}", v, "must be > 0 kg")
        else:
            if not isinstance(v, list) or len(v) != 3:
                raise _err(file, f"{key}.{k}", v, "a list of 3 values (x, y, z)")
            out[k] = np.array([_qty(a, u, si, file, f"{key}.{k}") for a in v])
    try:
        model.MassProperties(out["mass"], out["inertia_cm"], out["cm_offset"])
    except model.MassPropertiesError as e:
        raise _err(file, key, d, str(e)) from None
    return out


def _read_csv(path: Path, campaign_file: Path, key: str):
    if not path.exists():
        raise _err(campaign_file, key, path.name, f"run file {path} does not exist")
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            raise _err(
                path, "row 1", ..., f"empty file; expected the header {','.join(HEADER)}"
            ) from None
        header = [h.strip() for h in header]
        missing = [h for h in HEADER if h not in header]
        if missing:
            raise _err(
                path,
                "header",
                ",".join(header),
                f"missing column(s) {missing}; expected {','.join(HEADER)}",
            )
        cols = [header.index(h) for h in HEADER]
        rows = []
        for i, row in enumerate(reader, start=2):
            if not row:
                continue
            try:
                rows.append([float(row[c]) for c in cols])
            except (ValueError, IndexError):
                bad = next(
                    (
                        HEADER[j]
                        for j, c in enumerate(cols)
                        if c >= len(row) or not _is_float(row[c])
                    ),
                    "?",
                )
                raise _err(
                    path,
                    f"row {i}, column {bad}",
                    row[cols[HEADER.index(bad)]]
                    if bad != "?" and cols[HEADER.index(bad)] < len(row)
                    else ...,
                    "a number (NaN allowed only in the pose columns)",
                ) from None
    a = np.array(rows, float).reshape(-1, 6)
    if len(a) < 10:
        raise _err(path, "rows", len(a), "at least 10 samples")
    for j, name in enumerate(HEADER[:3]):
        bad = ~np.isfinite(a[:, j])
        if bad.any():
            i = int(np.argmax(bad))
            raise _err(
                path,
                f"row {i + 2}, column {name}",
                a[i, j],
                "a finite number (time and load channels may not be NaN or inf)",
            )
    dt = np.diff(a[:, 0])
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise _err(
            path,
            f"row {i + 3}, column t_s",
            a[i + 1, 0],
            f"time must increase strictly (previous row has {a[i, 0]})",
        )
    for j, name in enumerate(HEADER[3:], start=3):
        bad = np.isinf(a[:, j])
        if bad.any():
            i = int(np.argmax(bad))
            raise _err(path, f"row {i + 2}, column {name}", a[i, j], "finite or NaN")
    return a


def _is_float(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def load_campaign(folder: str | Path) -> Campaign:
    """Read and validate a campaign folder."""
    folder = Path(folder)
    f = folder / "campaign.yaml"
    if not f.exists():
        raise _err(f, "", ..., "campaign.yaml not found in the campaign folder")
    try:
        d = yaml.safe_load(f.read_text())
    except yaml.YAMLError as e:
        raise _err(f, "", ..., f"not valid YAML: {e}") from None
    _check_keys(d, _TOP, f, "")
    for k in _TOP:
        if k not in d:
            raise _err(f, k, ..., "required")
    joint = _design(d["joint"], f, "joint")
    chaser = _chaser(d["chaser"], f, "chaser")
    eta = d["loss_factor"]
    if not isinstance(eta, (int, float)) or not 0 <= eta <= 2:
        raise _err(f, "loss_factor", eta, "a number in [0, 2]")
    _check_keys(d["sensors"], set(_SENSORS), f, "sensors.")
    sens = {}
    for k, (u, si) in _SENSORS.items():
        if k not in d["sensors"]:
            raise _err(f, f"sensors.{k}", ..., "required")
        sens[k] = _qty(d["sensors"][k], u, si, f, f"sensors.{k}")
        if not sens[k] > 0:
            raise _err(f, f"sensors.{k}", d["sensors"][k], "must be > 0")
    if not isinstance(d["runs"], list) or not d["runs"]:
        raise _err(f, "runs", d["runs"], "a non-empty list of runs")
    camp = Campaign(
        str(d["name"]),
        folder,
        float(eta),
        sens["load_cell_spacing"],
        sens["load_rate"],
        sens["camera_rate"],
    )
    seen = set()
    for i, r in enumerate(d["runs"]):
        key = f"runs[{i}]"
        _check_keys(r, {"id", "file", "latch_time", "joint", "chaser"}, f, f"{key}.")
        for k in ("id", "file", "latch_time"):
            if k not in r:
                raise _err(f, f"{key}.{k}", ..., "required")
        rid = str(r["id"])
        if rid in seen:
            raise _err(f, f"{key}.id", rid, "run ids must be unique")
        seen.add(rid)
        x = (
            joint
            if "joint" not in r
            else _design(
                {**dict(zip(PARAMETERS, _display(joint), strict=True)), **r["joint"]},
                f,
                f"{key}.joint",
            )
        )
        ch = (
            chaser
            if "chaser" not in r
            else _chaser({**_chaser_display(chaser), **r["chaser"]}, f, f"{key}.chaser")
        )
        a = _read_csv(folder / str(r["file"]), f, f"{key}.file")
        lt = _qty(r["latch_time"], "s", "s", f, f"{key}.latch_time")
        if not a[0, 0] <= lt < a[-1, 0] - 10.0 / sens["load_rate"]:
            raise _err(
                f,
                f"{key}.latch_time",
                r["latch_time"],
                f"must lie inside the record of {r['file']} "
                f"[{a[0, 0]:g}, {a[-1, 0]:g}] s, with data after it",
            )
        camp.runs.append(
            Run(
                rid,
                str(r["file"]),
                lt,
                x,
                ch["mass"],
                ch["inertia_cm"],
                ch["cm_offset"],
                a[:, 0],
                a[:, 1],
                a[:, 2],
                a[:, 3:],
            )
        )
    return camp


def _display(x):
    scale = {"mm": 1e3, "ShA": 1.0, "%": 100.0}
    return [float(v) * scale[DESIGN_UNITS[p]] for p, v in zip(PARAMETERS, x, strict=True)]


def _chaser_display(ch):
    return {
        "mass": ch["mass"],
        "inertia_cm": list(map(float, ch["inertia_cm"])),
        "cm_offset": list(map(float, ch["cm_offset"])),
    }


def write_campaign(folder: str | Path, meta: dict, records: dict[str, np.ndarray]) -> Path:
    """Write ``campaign.yaml`` (``meta``) and one CSV per run (``records[file]``, (T, 6))."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name, a in records.items():
        lines = [",".join(HEADER)]
        for row in a:
            lines.append(",".join("nan" if not math.isfinite(v) else f"{v:.9g}" for v in row))
        write_atomic(folder / name, "\n".join(lines) + "\n")
    return write_atomic(
        folder / "campaign.yaml", yaml.safe_dump(copy.deepcopy(meta), sort_keys=False)
    )
