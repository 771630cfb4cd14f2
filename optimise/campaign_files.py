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
import re
from pathlib import Path

import numpy as np
import yaml

import model
from model.design import PARAMETERS
from uq.calibrate.campaign import Campaign, Run

from .fields import DESIGN_UNITS, PINT_UNITS, SI_UNITS
from .input_errors import InputFileError
from .output import write_atomic
from .units import QuantityError, display, to_si
from .yamlload import load_yaml

__all__ = [
    "Campaign",
    "Run",
    "load_campaign",
    "write_campaign",
    "HEADER",
    "MAX_POST_LATCH",
    "MAX_PRE_LATCH",
]

#: Most post-latch load samples per run (after ``--decimate``): 20 s at 1 kHz. The fit's cost
#: grows with them (docs/calibration.md, benchmarks/bench_calibrate.py --long); a longer
#: record is refused while it is read, before it is held in memory, naming the decimation.
MAX_POST_LATCH = 20_000
#: Most pre-latch samples per run (after ``--decimate``): the noise estimate needs a few hundred.
MAX_PRE_LATCH = 20_000
#: Campaign names become folder names (results/<name>/): no separators, no ``..``.
NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
#: Sanity ranges of the campaign's quantities (SI): key -> (low, high, low inclusive, unit).
_RANGES = {
    "mass": (0.0, 1e4, False, "kg"),
    "inertia_cm": (0.0, 1e4, False, "kg m^2"),
    "cm_offset": (-10.0, 10.0, True, "m"),
    "load_cell_spacing": (0.0, 10.0, False, "m"),
    "load_rate": (0.0, 1e6, False, "Hz"),
    "camera_rate": (0.0, 1e6, False, "Hz"),
}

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


def _qty(v, unit, si, file, key, rng: str | None = None):
    try:
        out = to_si(v, unit, si)
    except QuantityError as e:
        raise _err(file, key, v, str(e)) from None
    if not math.isfinite(out):
        raise _err(file, key, v, "a finite number (not NaN or infinite)")
    if rng is not None:
        lo, hi, closed, u = _RANGES[rng]
        if not ((lo <= out if closed else lo < out) and out <= hi):
            raise _err(
                file,
                key,
                v,
                f"must lie in {'[' if closed else '('}{lo:g}, {hi:g}] {u} "
                "(physical and sanity range, docs/calibration.md)",
            )
    return out


def _design(d, file, key):
    _check_keys(d, set(PARAMETERS), file, f"{key}.")
    missing = [p for p in PARAMETERS if p not in d]
    if missing:
        raise _err(file, f"{key}.{missing[0]}", ..., "required")
    x = np.array(
        [
            _qty(d[p], PINT_UNITS[DESIGN_UNITS[p]], SI_UNITS[DESIGN_UNITS[p]], file, f"{key}.{p}")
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
            out[k] = _qty(v, u, si, file, f"{key}.{k}", "mass")
        else:
            if not isinstance(v, list) or len(v) != 3:
                raise _err(file, f"{key}.{k}", v, "a list of 3 values (x, y, z)")
            out[k] = np.array([_qty(a, u, si, file, f"{key}.{k}[{j}]", k) for j, a in enumerate(v)])
    try:
        model.MassProperties(out["mass"], out["inertia_cm"], out["cm_offset"])
    except model.MassPropertiesError as e:
        raise _err(file, key, d, str(e)) from None
    return out


def _run_path(folder: Path, name, campaign_file: Path, key: str) -> Path:
    """The run file ``name`` inside ``folder``; refused (unread) when it escapes it."""
    if not isinstance(name, str) or not name.strip():
        raise _err(campaign_file, key, name, "a file name relative to the campaign folder")
    rel = Path(name)
    root = folder.resolve()
    path = (folder / rel).resolve()
    if rel.is_absolute() or not path.is_relative_to(root):
        raise _err(
            campaign_file,
            key,
            name,
            "a run file inside the campaign folder (no absolute path, no '..' out of it); "
            "the file was not read",
        )
    if not path.exists():
        raise _err(campaign_file, key, name, f"run file {folder / rel} does not exist")
    if not path.is_file():
        raise _err(campaign_file, key, name, f"run file {folder / rel} is not a regular file")
    return path


def _decimate_rows(block: list[list[float]]) -> list[float]:
    """One row from ``block``: mean time and loads, mean of the camera frames in it (or NaN)."""
    a = np.asarray(block, float)
    pose = a[:, 3:]
    seen = np.isfinite(pose)
    n = seen.sum(axis=0)
    pm = np.where(n > 0, np.where(seen, pose, 0.0).sum(axis=0) / np.maximum(n, 1), np.nan)
    return [*a[:, :3].mean(axis=0), *pm]


def _too_long(path: Path, where: str, limit: int, decimate: int, rows_seen: int, nbytes: int):
    size = path.stat().st_size
    est = max(rows_seen, int(size / max(nbytes / max(rows_seen, 1), 1.0)))
    need = max(decimate + 1, math.ceil(est / limit))
    return _err(
        path,
        f"rows ({where})",
        f"more than {limit * decimate} samples {where}",
        f"at most {limit} samples {where} per run (after --decimate {decimate}); this record "
        f"has about {est} rows: decimate it, e.g. python -m optimise calibrate FOLDER "
        f"--decimate {need} (block means of {need} samples), or cut the record; "
        "see docs/calibration.md",
    )


def _read_csv(
    path: Path, campaign_file: Path, key: str, latch_time: float = -np.inf, decimate: int = 1
):
    """Stream a run file: validated rows, ``decimate`` samples averaged into one; refused
    while reading once it exceeds :data:`MAX_PRE_LATCH` / :data:`MAX_POST_LATCH`."""
    with path.open(newline="", encoding="utf-8") as fh:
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
                ",".join(header)[:200],
                f"missing column(s) {missing}; expected {','.join(HEADER)}",
            )
        cols = [header.index(h) for h in HEADER]
        rows, block, n_pre, n_post, nbytes = [], [], 0, 0, 0
        for i, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) != len(header):  # never read past or short of the header's columns
                raise _err(
                    path,
                    f"line {reader.line_num}",
                    ...,
                    f"{len(row)} field{'' if len(row) == 1 else 's'}, expected {len(header)} "
                    f"(one per column of the header {','.join(header)[:200]})",
                )
            try:
                vals = [float(row[c]) for c in cols]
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
            nbytes += sum(len(c) for c in row) + len(row)
            if vals[0] >= latch_time:
                n_post += 1
                if n_post > MAX_POST_LATCH * decimate:
                    raise _too_long(path, "after latch", MAX_POST_LATCH, decimate, i, nbytes)
            else:
                n_pre += 1
                if n_pre > MAX_PRE_LATCH * decimate:
                    raise _too_long(path, "before latch", MAX_PRE_LATCH, decimate, i, nbytes)
            if decimate == 1:
                rows.append(vals)
                continue
            block.append(vals)
            if len(block) == decimate:
                rows.append(_decimate_rows(block))
                block = []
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
    post = a[:, 0] >= latch_time
    if post.any() and not np.any(a[post, 1:3]):
        raise _err(
            path,
            "columns F_ch0_N, F_ch1_N",
            0.0,
            "load samples after latch that are not all zero (a disconnected load cell?)",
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


def load_campaign(folder: str | Path, decimate: int = 1) -> Campaign:
    """Read and validate a campaign folder.

    ``decimate`` averages blocks of that many load samples into one (the load rate
    becomes ``load_rate / decimate``); runs longer than :data:`MAX_POST_LATCH` samples
    after latch (after decimation) are refused while they are read.
    """
    folder = Path(folder)
    f = folder / "campaign.yaml"
    if not f.is_file():
        raise _err(f, "", ..., "campaign.yaml not found in the campaign folder")
    if isinstance(decimate, bool) or not isinstance(decimate, int) or not 1 <= decimate <= 1000:
        raise _err("command line", "--decimate", decimate, "an integer in [1, 1000]")
    d = load_yaml(f.read_bytes(), str(f))
    _check_keys(d, _TOP, f, "")
    for k in _TOP:
        if k not in d:
            raise _err(f, k, ..., "required")
    joint = _design(d["joint"], f, "joint")
    chaser = _chaser(d["chaser"], f, "chaser")
    eta = d["loss_factor"]
    if isinstance(eta, bool) or not isinstance(eta, (int, float)) or not 0 <= eta <= 2:
        raise _err(f, "loss_factor", eta, "a number in [0, 2] (not a boolean)")
    name = d["name"]
    if not isinstance(name, str) or not NAME_RE.match(name) or name in (".", ".."):
        raise _err(
            f,
            "name",
            name,
            "a name of letters, digits, '_', '.', '-' (it names the output folder "
            "results/<name>/: no path separators, no '..')",
        )
    _check_keys(d["sensors"], set(_SENSORS), f, "sensors.")
    sens = {}
    for k, (u, si) in _SENSORS.items():
        if k not in d["sensors"]:
            raise _err(f, f"sensors.{k}", ..., "required")
        sens[k] = _qty(d["sensors"][k], u, si, f, f"sensors.{k}", k)
    if decimate > 1 and decimate * sens["camera_rate"] > sens["load_rate"]:
        raise _err(
            "command line",
            "--decimate",
            decimate,
            f"at most load_rate / camera_rate = {sens['load_rate'] / sens['camera_rate']:g} "
            "(one camera frame per averaged block)",
        )
    if not isinstance(d["runs"], list) or not d["runs"]:
        raise _err(f, "runs", d["runs"], "a non-empty list of runs")
    camp = Campaign(
        str(d["name"]),
        folder,
        float(eta),
        sens["load_cell_spacing"],
        sens["load_rate"] / decimate,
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
        lt = _qty(r["latch_time"], "s", "s", f, f"{key}.latch_time")
        path = _run_path(folder, r["file"], f, f"{key}.file")
        a = _read_csv(path, f, f"{key}.file", lt, decimate)
        if not a[0, 0] <= lt < a[-1, 0] - 10.0 * decimate / sens["load_rate"]:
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
    """A design (6,) in SI as the campaign file gives it (mm, Shore A, %)."""
    return [display(v, DESIGN_UNITS[p]) for p, v in zip(PARAMETERS, x, strict=True)]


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
