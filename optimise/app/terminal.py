"""What the command line prints for a person: tables, progress, log levels.

The tables put every number in the study's units (mm, Shore A, %, Hz, deg)
with its unit beside it, rounded to four significant digits, and the Table 1
bounds resolved. Progress goes through the ``logging`` module (logger
``optimise``: ``-q`` shows warnings only, ``-v`` adds debug lines and Optuna's
own log); on a terminal, long steps draw a progress bar with an ETA (tqdm)
and the other lines are written above it; to a file or a pipe the lines are
the plain ones.
"""

from __future__ import annotations

import logging
import math
import sys
from collections.abc import Sequence

import numpy as np

from model.design import BOUNDS, PARAMETERS
from uq.calibrate.record import CalibrationResult

from .. import interrupt
from ..fields import DESIGN_UNITS, field_unit, unit_label
from ..outputs import design_display
from ..study import Study, nominal_input
from ..uncertainty import APPROACH_UNITS, UNCERTAIN_INPUTS
from ..units import display, display_label, from_si, to_si

__all__ = [
    "LOGGER",
    "Reporter",
    "BarReporter",
    "configure",
    "table",
    "fmt",
    "design_table",
    "outcome_table",
    "constraint_value",
    "evaluate_tables",
    "validate_tables",
    "calibration_tables",
]

LOGGER = logging.getLogger("optimise")

# ----------------------------------------------------------------------------
# progress and logging


class _TqdmHandler(logging.Handler):
    """Writes records above any progress bar (``tqdm.write``)."""

    def emit(self, record: logging.LogRecord) -> None:
        from tqdm import tqdm

        try:
            tqdm.write(self.format(record), file=sys.stdout)
            sys.stdout.flush()
        except Exception:  # pragma: no cover - logging must never raise
            self.handleError(record)


class _StdoutHandler(logging.StreamHandler):
    """A stream handler on whatever ``sys.stdout`` is at the time of the record."""

    def __init__(self):
        super().__init__(sys.stdout)

    def emit(self, record: logging.LogRecord) -> None:
        self.setStream(sys.stdout)
        super().emit(record)
        self.flush()


def configure(verbosity: int = 0, bars: bool | None = None) -> Reporter:
    """Set up the ``optimise`` logger for one command; the progress receiver to use.

    Parameters
    ----------
    verbosity : int
        -1 (``-q``): warnings and errors only; 0: progress lines; 1 or more
        (``-v``): debug lines too, and Optuna's INFO log.
    bars : bool, optional
        Draw progress bars; default: when stdout is a terminal and not quiet.

    Returns
    -------
    Reporter
        A :class:`BarReporter` when bars are drawn, else a :class:`Reporter`.
    """
    import optuna

    if bars is None:
        bars = verbosity >= 0 and sys.stdout.isatty()
    for h in list(LOGGER.handlers):
        if getattr(h, "_cjw", False):
            LOGGER.removeHandler(h)
    h = _TqdmHandler() if bars else _StdoutHandler()
    h._cjw = True
    h.setFormatter(logging.Formatter("%(message)s"))
    LOGGER.addHandler(h)
    LOGGER.propagate = False
    LOGGER.setLevel(
        logging.WARNING if verbosity < 0 else logging.DEBUG if verbosity else logging.INFO
    )
    # the command line prints its own progress: Optuna's per-trial log only with -v
    optuna.logging.set_verbosity(optuna.logging.INFO if verbosity > 0 else optuna.logging.WARNING)
    return BarReporter() if bars else Reporter()


class Reporter:
    """The progress receiver of the long steps: one INFO log record per line."""

    def __call__(self, line: str) -> None:
        interrupt.check()  # every progress line is a safe point for a swallowed Ctrl-C
        LOGGER.info(line)


class BarReporter(Reporter):
    """A :class:`Reporter` that also draws one tqdm bar (with ETA) per running task.

    Steps tell it every unit done through :func:`uq.progress.step`; when a task
    completes its bar goes and the task's last line is logged.
    """

    def __init__(self):
        self._bars: dict = {}

    def advance(self, task: str, done: int, total: int, line: str) -> None:
        from tqdm import tqdm

        interrupt.check()

        bar = self._bars.get(task)
        if bar is not None and bar.total != total:
            bar.close()
            bar = None
        if bar is None:
            bar = tqdm(
                total=total,
                desc=task.strip(),
                file=sys.stdout,
                leave=False,
                dynamic_ncols=True,
                mininterval=0.2,
            )
            self._bars[task] = bar
        bar.update(max(0, done - bar.n))
        if done >= total:
            bar.close()
            del self._bars[task]
            if line:
                self(line)

    def close(self) -> None:
        """Remove every bar still drawn."""
        for bar in self._bars.values():
            bar.close()
        self._bars.clear()


# ----------------------------------------------------------------------------
# formatting


def fmt(v, digits: int = 4) -> str:
    """A value for a table: four significant digits, yes/no, '-' for nothing."""
    if v is None:
        return "-"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if math.isnan(v):
            return "n/a"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if v != 0 and (abs(v) >= 10**6 or abs(v) < 10**-3):
            return f"{v:.{digits - 1}e}"
        if abs(v) >= 10**digits:
            return f"{v:.0f}"
        return f"{v:.{digits}g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x, digits) for x in v) + "]"
    return str(v)


def _numeric(s: str) -> bool:
    try:
        float(s.split()[0].strip("[]+"))
    except (ValueError, IndexError):
        return False
    return True


def table(headers: Sequence[str], rows: Sequence[Sequence], indent: str = "  ") -> list[str]:
    """Lines of an aligned table: numbers right-aligned, text left-aligned."""
    cells = [[c if isinstance(c, str) else fmt(c) for c in r] for r in rows]
    n = len(headers)
    width = [max([len(headers[j])] + [len(r[j]) for r in cells if j < len(r)]) for j in range(n)]
    right = [
        j > 0 and all(_numeric(r[j]) or r[j] in ("-", "n/a") for r in cells if j < len(r))
        for j in range(n)
    ]

    def line(cols):
        out = []
        for j, c in enumerate(cols):
            out.append(c.rjust(width[j]) if right[j] else c.ljust(width[j]))
        return (indent + "  ".join(out)).rstrip()

    rule = (indent + "  ".join("-" * w for w in width)).rstrip()
    return [line(headers), rule] + [line(r) for r in cells]


def _range(lo: float, hi: float, unit: str) -> str:
    return f"[{fmt(display(lo, unit))}, {fmt(display(hi, unit))}]"


# ----------------------------------------------------------------------------
# designs and their outcome


def _design_value(p: str, v: float) -> float:
    """A design value in study units, rounded to 10^-4 of its Table 1 range (no 2.7e-05 %)."""
    u = DESIGN_UNITS[p]
    span = display(BOUNDS[p][1] - BOUNDS[p][0], u)
    q = 10.0 ** math.floor(math.log10(span * 1e-4))
    return float(f"{round(v / q) * q:.10g}") + 0.0


def design_table(study: Study, designs: dict[str, np.ndarray]) -> list[str]:
    """Parameter, unit, each named design (SI arrays), the study's and Table 1's bounds."""
    shown = {
        name: {p: _design_value(p, v) for p, v in design_display(np.asarray(x, float)).items()}
        for name, x in designs.items()
    }
    lo, hi = study.bounds()
    rows = []
    for j, p in enumerate(PARAMETERS):
        u = DESIGN_UNITS[p]
        search = "fixed" if lo[j] == hi[j] else _range(lo[j], hi[j], u)
        row = [p, display_label(u), *(shown[n][p] for n in designs), search]
        rows.append([*row, _range(*BOUNDS[p], u)])
    return table(["parameter", "unit", *designs, "search bounds", "Table 1"], rows)


def constraint_value(study: Study, d: dict, name: str) -> tuple[float | None, str, str]:
    """(physical value, unit, the limit) of constraint ``name`` in a design description."""
    c = study.constraints
    f = d.get("frequencies_Hz") or []
    defl = d.get("peak_deflections", {})
    tol = d.get("misalignment_tolerance", {})
    m = c.misalignment
    if name == "f_min":
        lim = f">= {c.frequency.min:g} Hz" if c.frequency.min is not None else "none"
        return (f[0] if f else None), "Hz", lim
    if name == "f_max":
        k = min(c.frequency.max_modes, len(f)) if f else 0
        lim = f"<= {c.frequency.max:g} Hz" if c.frequency.max is not None else "none"
        return (f[k - 1] if f else None), "Hz", f"mode {c.frequency.max_modes} {lim}"
    if name == "lateral":
        return (
            tol.get("lateral_mm"),
            "mm",
            f">= {display(m.approach_lateral, 'mm'):g} mm (approach budget)",
        )
    if name == "angular":
        return (
            tol.get("tilt_deg"),
            "deg",
            f">= {display(m.approach_angular, 'deg'):g} deg (approach budget)",
        )
    if name == "lateral_static":
        v = defl.get("lateral_mm")
        return (
            None if v is None else display(m.approach_lateral, "mm") + v,
            "mm",
            f"<= {display(m.capture_lateral, 'mm'):g} mm (capture envelope)",
        )
    if name == "angular_static":
        v = defl.get("angular_deg")
        return (
            None if v is None else display(m.approach_angular, "deg") + v,
            "deg",
            f"<= {display(m.capture_angular, 'deg'):g} deg (capture envelope)",
        )
    if name == "axial":
        lim = f"<= {display(c.axial_stroke, 'mm'):g} mm" if c.axial_stroke is not None else "none"
        return defl.get("axial_mm"), "mm", lim
    if name == "annulus":
        x = d["design_si"]
        width = display((x["d_e"] - x["d_i"]) / 2, "mm")
        return width, "mm", f">= {display(c.annulus_min_width, 'mm'):g} mm"
    return None, "", ""


def outcome_table(study: Study, descs: dict[str, dict]) -> list[str]:
    """Objective, its parts, feasibility and every constraint (value, unit, g) per design."""
    names = list(descs)
    first = next(iter(descs.values()))
    rows = [
        ["objective", "-", "", *(d["objective"] for d in descs.values())],
        ["  F_z part", "-", "over the baseline", *(d["objectives"]["F_z"] for d in descs.values())],
        ["  T_y part", "-", "over the baseline", *(d["objectives"]["T_y"] for d in descs.values())],
        ["feasible", "", "", *(d["feasible"] for d in descs.values())],
    ]
    for c in first["constraints"]:
        cells, unit, limit = [], "", ""
        for d in descs.values():
            v, unit, limit = constraint_value(study, d, c)
            g = d["constraints"][c]["g"]
            cells.append(f"{fmt(v)} (g {g:+.3f})" if not math.isnan(g) else f"{fmt(v)} (g n/a)")
        rows.append([c, unit, limit, *cells])
    return table(["", "unit", "limit", *names], rows)


def evaluate_tables(study: Study, label: str, d: dict) -> list[str]:
    """The readable form of ``evaluate``: the design, its outcome, loads and frequencies."""
    x = np.array([d["design_si"][p] for p in PARAMETERS])
    lines = [f"design {label!r} of study {study.name!r} ({study.source})"]
    lines += design_table(study, {label: x})
    if not d["in_table1_bounds"]:
        lines.append("  (outside Table 1: the chi-estimator is extrapolated)")
    lines += ["", "objective and constraints (g <= 0 is feasible)"]
    lines += outcome_table(study, {label: d})
    if "frequencies_Hz" in d:
        pl, nl, t50, t10 = d["peak_loads"], d["normalised_loads"], d["t50_s"], d["t10_s"]
        defl = d["peak_deflections"]
        rows = [
            ["frequencies", "Hz", ", ".join(fmt(f) for f in d["frequencies_Hz"])],
            ["damping ratios", "-", ", ".join(fmt(z) for z in d["damping_ratios"])],
            ["peak F_z", "N", pl["F_z_N"]],
            ["peak T_y", "N m", pl["T_y_Nm"]],
            ["normalised F_z (F^_z)", "N s/m", nl["F_z_Ns_per_m"]],
            ["normalised T_y (T^_y)", "N m s/m", nl["T_y_Nms_per_m"]],
            ["t_50 F_z / T_y", "s", f"{fmt(t50['F_z'])} / {fmt(t50['T_y'])}"],
            ["t_10 F_z / T_y", "s", f"{fmt(t10['F_z'])} / {fmt(t10['T_y'])}"],
            ["peak lateral deflection", "mm", defl["lateral_mm"]],
            ["peak axial deflection", "mm", defl["axial_mm"]],
            ["peak angular deflection", "deg", defl["angular_deg"]],
        ]
        k = d["stiffness"]
        rows += [
            ["stiffness k_x, k_y, k_z", "N/m", ", ".join(fmt(k[f"k_{a}"]) for a in "xyz")],
            [
                "stiffness k_phi, k_theta, k_psi",
                "N m/rad",
                ", ".join(fmt(k[f"k_{a}"]) for a in ("phi", "theta", "psi")),
            ],
        ]
        lines += ["", "transient after latch"] + table(["quantity", "unit", "value"], rows)
    return lines


# ----------------------------------------------------------------------------
# a study resolved


#: Study-file units shown in engineers' units instead.
_SHOWN = {"m": "mm", "m/s": "mm/s"}


def _walk(obj, prefix: str, rows: list, skip: tuple = ()) -> None:
    """Rows (key, value, unit) of a study section, quantities in the study-file units."""
    from pydantic import BaseModel

    for name, f in type(obj).model_fields.items():
        if name in skip:
            continue
        key = f"{prefix}{f.alias or name}"
        v = getattr(obj, name)
        if isinstance(v, BaseModel):
            _walk(v, key + ".", rows)
            continue
        u = field_unit(type(obj), name)
        if u is not None and v is not None:
            unit, si = u
            unit = _SHOWN.get(unit, unit)
            v = (
                [from_si(x, si, unit) for x in v]
                if isinstance(v, list)
                else from_si(float(v), si, unit)
            )
            rows.append([key, v, unit_label(unit)])
        else:
            rows.append([key, v, ""])


def _distribution_row(key: str, dist, unit: str, centre: float) -> list:
    """One uncertain quantity: distribution and its parameters in ``unit`` (centre in it)."""
    src = getattr(dist, "from_calibration", None)  # a lognormal read from a calibration.json
    if src is not None:
        return [key, unit_label(unit), "lognormal", f"from calibration {src}"]
    parts = []
    for p in ("mean", "median", "std", "low", "high"):
        v = getattr(dist, p)
        if v is None and p == ("median" if dist.dist == "lognormal" else "mean"):
            if dist.dist != "uniform":
                parts.append(f"{p} {fmt(centre)} (nominal)")
            continue
        if v is not None:
            parts.append(f"{p} {fmt(to_si(v, unit, unit))}")
    if dist.sigma is not None:
        parts.append(f"sigma {fmt(dist.sigma)} (of log)")
    return [key, unit_label(unit), dist.dist, ", ".join(parts)]


def validate_tables(study: Study) -> list[str]:
    """The readable form of ``validate``: the study resolved, in the study-file units."""
    lines = [f"study {study.name!r} ({study.source}): valid"]
    if study.description:
        lines.append(f"  {study.description}")
    lo, hi = study.bounds()
    rows = []
    base = design_display(study.baseline().to_array())
    for j, p in enumerate(PARAMETERS):
        u = DESIGN_UNITS[p]
        narrowed = getattr(study.design.bounds, p) is not None
        src = "fixed" if lo[j] == hi[j] else "narrowed" if narrowed else "Table 1"
        low, high = display(lo[j], u), display(hi[j], u)
        rows.append([p, display_label(u), low, high, src, _range(*BOUNDS[p], u), base[p]])
    lines += ["", f"design space (baseline: {study.design.baseline})"]
    lines += table(["parameter", "unit", "lower", "upper", "bounds", "Table 1", "baseline"], rows)
    rows = []
    _walk(
        study, "", rows, skip=("name", "description", "design", "uncertainty", "source", "sha256")
    )
    lines += ["", "settings (quantities in the study-file units)"]
    lines += table(["key", "value", "unit"], rows)
    u = study.uncertainty
    if u is not None:
        rows = []
        for name, dist in u.inputs.items():
            unit, si, kind = UNCERTAIN_INPUTS[name]
            centre = 1.0 if kind == "factor" else from_si(nominal_input(study, name), si, unit)
            rows.append(_distribution_row(name, dist, unit, centre))
        if u.approach is not None:
            nom = study.approach_nominal()
            for name, (unit, si) in APPROACH_UNITS.items():
                dist = getattr(u.approach, name)
                if dist is not None:
                    centre = from_si(nom[name], si, unit)
                    rows.append(_distribution_row(f"approach.{name}", dist, unit, centre))
        lines += ["", "uncertain inputs"]
        lines += table(["input", "unit", "distribution", "parameters"], rows)
        rows = []
        _walk(u, "uncertainty.", rows, skip=("inputs", "approach"))
        lines += ["", "uncertainty steps"] + table(["key", "value", "unit"], rows)
    return lines


# ----------------------------------------------------------------------------
# calibration


def calibration_tables(res: CalibrationResult) -> list[str]:
    """Kept effects (value, unit, 95 % interval) and the parameter updates, as tables."""
    r = res.record
    lines = []
    if r["effects"]:
        rows = []
        for e in r["effects"]:
            for p in e["parameters"]:
                lo, hi = p["interval"]
                note = ""
                if "alternative_interval" in p:
                    a = p["alternative_interval"]
                    note = (
                        f"or {fmt(p['alternative_solution'])} [{fmt(a[0])}, {fmt(a[1])}]: "
                        "not told apart by this campaign"
                    )
                rows.append([e["name"], p["name"], p["value"], p["unit"], lo, hi, note])
        lines.append("effects kept:")
        head = ["effect", "parameter", "value", "unit", "95 % low", "95 % high", ""]
        if not any(r[-1] for r in rows):
            head, rows = head[:-1], [r[:-1] for r in rows]
        lines += table(head, rows)
    else:
        lines.append("effects kept: none")
    rows = []
    for s, p in r["parameters"].items():
        if p["identified"]:  # scales near 1: four decimals
            lo, hi = p["interval"]
            rows.append([s, f"{p['scale']:.4f}", f"{lo:.4f}", f"{hi:.4f}", p["unit_of_base"], ""])
        else:
            rows.append([s, "1", "-", "-", p["unit_of_base"], "not identified: estimate held"])
    head = ["parameter", "scale", "95 % low", "95 % high", "unit of the estimate", ""]
    if not any(r[-1] for r in rows):
        head, rows = head[:-1], [r[:-1] for r in rows]
    lines.append("parameter updates (scale on the estimate):")
    lines += table(head, rows)
    return lines
