"""Command line of the workbench: ``python -m optimise SUBCOMMAND`` (or ``cjw``).

Subcommands: run, sensitivity, robustness, calibrate, bench, validate, evaluate,
schema, warmup; ``--help`` on each says what it does, its arguments and their defaults.
``-v`` / ``-q`` (before or after the subcommand) set the log level.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import sys
import time
import traceback
from pathlib import Path

import numpy as np
import pandas as pd
import sqlalchemy

import model
from model import ModelError
from model.design import BOUNDS
from uq.progress import step
from uq.uq_errors import UQError
from uq.warmup import compile_all

from .. import interrupt
from ..bench import LIBRARY, OUTSIDE, generate
from ..fields import DESIGN_UNITS, PINT_UNITS, SI_UNITS
from ..input_errors import InputFileError
from ..output import write_atomic
from ..problem import Problem
from ..schema import json_schema
from ..study import load_study
from ..units import QuantityError, display, display_label, to_si
from . import terminal, uq_steps
from .calibrate_job import run_calibration
from .run import run_study

__all__ = ["main"]


EPILOG = """exit status:
  0    success
  1    internal error (a bug): the traceback is saved to cjw-crash-<time>.txt
  2    bad input: the message names the file, the key or row, the value and what is allowed
  130  interrupted: run keeps its finished trials (rerun the same command to resume);
       calibrate, sensitivity, robustness and bench write nothing (rerun from the start)

example:
  python -m optimise warmup        # once after installing: compile the kernels
  python -m optimise run studies/sroc.yaml
  python -m optimise evaluate studies/lab.yaml --design d_e=85mm,t=2mm
  python -m optimise evaluate studies/lab.yaml --designs designs.csv -o results.csv
  python -m optimise -q run studies/lab.yaml --trials 16 --no-uq
"""


class _Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Keep the epilog's layout and show every default."""


def _verbosity_flags(top: bool) -> argparse.ArgumentParser:
    """-v / -q, accepted before the subcommand and after it."""
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_mutually_exclusive_group()
    kw = {} if top else {"default": argparse.SUPPRESS}
    g.add_argument(
        "-v",
        "--verbose",
        action="count",
        help="more output: debug lines and Optuna's own log",
        **({"default": 0} if top else kw),
    )
    g.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="print nothing but warnings, errors and the command's result",
        **kw,
    )
    return p


class _Parser(argparse.ArgumentParser):
    """Every (sub)command shows its defaults and the exit codes, and takes -v / -q."""

    def __init__(self, *args, top: bool = False, **kwargs):
        kwargs.setdefault("formatter_class", _Formatter)
        kwargs.setdefault("epilog", EPILOG)
        kwargs.setdefault("parents", [_verbosity_flags(top)])
        super().__init__(*args, **kwargs)


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(
        top=True,
        prog="python -m optimise",
        description="Design optimisation and uncertainty quantification of the compliant "
        "docking joint (chi-estimator Eq. 13-16, exact transient, Optuna search, Sobol and "
        "Monte-Carlo UQ, calibration on test data).",
    )
    ap.add_argument("--version", action="version", version=f"%(prog)s {model.__version__}")
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=_Parser, metavar="COMMAND")
    r = sub.add_parser(
        "run",
        help="optimise a study, run its UQ steps, write summary.json and the reports",
        description="Optimise the joint design of a study (Optuna, SLSQP polish, optimality "
        "check), then its Sobol sensitivity, Monte-Carlo robustness and robust optimum, and "
        "write summary.json, trials.csv and the HTML reports. Resumable.",
    )
    r.add_argument("study", help="study file (YAML), e.g. studies/sroc.yaml")
    r.add_argument("--out", help="output folder (default results/<study name>/)")
    r.add_argument("--trials", type=int, help="override search.trials")
    r.add_argument("--check-samples", type=int, help="override search.check_samples")
    r.add_argument("--fresh", action="store_true", help="discard a previous run in --out")
    r.add_argument("--no-uq", action="store_true", help="skip the study's uncertainty steps")
    r.add_argument("--no-reports", action="store_true", help="skip the HTML reports")
    r.add_argument(
        "--storage",
        help="SQLAlchemy URL of a shared Optuna storage (e.g. postgresql://host/db): start "
        "the same command on several machines and they share the trials "
        "(default: SQLite in --out; overrides search.storage)",
    )
    r.add_argument(
        "--backend",
        choices=["loky", "sequential", "dask"],
        help="override uncertainty.backend.name",
    )
    for name in ("sensitivity", "robustness"):
        q = sub.add_parser(
            name,
            help=f"the {name} step of a study alone",
            description=f"Run the study's {name} step for one design and write {name}.json "
            f"and {name}.csv.",
        )
        q.add_argument("study", help="study file (YAML) with an uncertainty section")
        q.add_argument("--out", help="output folder (default results/<study name>/)")
        q.add_argument(
            "--backend",
            choices=["loky", "sequential", "dask"],
            help="override uncertainty.backend.name",
        )
        q.add_argument(
            "--design",
            default="nominal",
            help="nominal, prototype, or comma list d_e=80mm,d_i=40mm,...",
        )
    c = sub.add_parser("calibrate", help="calibrate the model on a test campaign")
    c.add_argument("campaign", help="campaign folder (campaign.yaml and run files)")
    c.add_argument("--out", help="output folder (default results/<campaign name>/)")
    c.add_argument(
        "--time-budget",
        type=float,
        metavar="SECONDS",
        help="end the effect selection early with what it has (said in the output)",
    )
    c.add_argument(
        "--effects",
        metavar="A,B",
        help="a hypothesis: fit exactly these library effects (or families: friction, "
        "hardening, bias_load) and report their evidence beside the automatic selection",
    )
    c.add_argument(
        "--exclude",
        metavar="A,B",
        help="library effects (or families) the automatic selection does not consider",
    )
    c.add_argument(
        "--decimate",
        type=int,
        default=1,
        metavar="N",
        help="average blocks of N load samples into one (records longer than 20000 samples "
        "after latch need it; N <= load_rate / camera_rate)",
    )
    b = sub.add_parser("bench", help="write a virtual-bench campaign")
    b.add_argument("folder")
    b.add_argument(
        "--effects",
        default="",
        help="comma list of effects to switch on (undeclared): library effects "
        f"{', '.join(LIBRARY)}; outside the library {', '.join(OUTSIDE)}",
    )
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--runs", type=int, default=6)
    b.add_argument("--masses", default="", help="comma list of chaser masses [kg] per run")
    b.add_argument("--noise", type=float, default=0.004, help="load-cell noise per channel [N]")
    v = sub.add_parser(
        "validate",
        help="check a study file and print it resolved in SI",
        description="Check a study file; print it resolved in SI (JSON) or the error.",
    )
    v.add_argument("study", help="study file (YAML)")
    v.add_argument("--json", action="store_true", help="print the resolved study as JSON (SI)")
    e = sub.add_parser(
        "evaluate",
        help="objective, constraints and loads of one design",
        description="Evaluate one design of a study: objective, every constraint, "
        "frequencies, loads, deflections (a table, or JSON with --json). With --designs, "
        "evaluate every row of a CSV file (a list parameter study) and write one row of "
        "results per design.",
    )
    e.add_argument("study", help="study file (YAML)")
    how = e.add_mutually_exclusive_group()
    how.add_argument(
        "--design",
        default="nominal",
        help="nominal, prototype, or comma list d_e=80mm,d_i=40mm,...",
    )
    how.add_argument(
        "--designs",
        metavar="FILE.csv",
        help="CSV file of designs, one per row, columns d_e, d_i, b, t [mm], H [Shore A], "
        "eps_r [%%] (a column left out takes the study's baseline value; an optional "
        "'name' column labels the rows)",
    )
    e.add_argument(
        "-o",
        "--out",
        metavar="FILE.csv",
        help="with --designs: write the results CSV here (without it, print them)",
    )
    e.add_argument(
        "--no-capture",
        action="store_true",
        help="with --designs: skip the computed capture tolerance (60-80 ms a design): its "
        "columns and feasible are left empty",
    )
    e.add_argument("--json", action="store_true", help="print JSON instead of a table")
    sub.add_parser(
        "schema",
        help="print the JSON schema of a study file (for editor completion)",
        description="Print the JSON schema (draft 2020-12) of a study file: point an editor's "
        "YAML/JSON support at it for completion, hover text and checks as you type.",
    )
    w = sub.add_parser(
        "warmup",
        help="compile the numba kernels into the cache (once, after installing)",
        description="Compile every numba kernel of the workbench into numba's on-disk cache, "
        "so that the first run of a study starts as fast as later ones (the README's set-up "
        "line runs it after the install). Kernels already cached are skipped; a changed "
        "source file is recompiled. Prints one line per kernel group.",
    )
    w.add_argument(
        "--jobs",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="processes compiling at once (1 or 2: numba compiles one kernel at a time "
        "per process)",
    )
    return ap


def _design_arg(study, text: str):
    if text in ("nominal", "prototype"):
        return getattr(model.JointDesign, text)().to_array()
    x = study.baseline().to_array()
    for item in text.split(","):
        if "=" not in item:
            raise InputFileError("--design", item, ..., "expected name=value, e.g. d_e=80mm")
        k, val = (s.strip() for s in item.split("=", 1))
        if k not in model.PARAMETERS:
            raise InputFileError(
                "--design", k, ..., f"unknown parameter; valid: {model.PARAMETERS}"
            )
        u = DESIGN_UNITS[k]
        try:
            x[model.PARAMETERS.index(k)] = to_si(val, PINT_UNITS[u], SI_UNITS[u])
        except QuantityError as exc:
            raise InputFileError("--design", k, val, str(exc)) from None
        lo, hi = model.BOUNDS[k]
        v = x[model.PARAMETERS.index(k)]
        if not np.isfinite(v) or (not study.model.extrapolate and not lo <= v <= hi):
            raise InputFileError(
                "--design",
                k,
                val,
                f"must lie in Table 1 [{display(lo, u):g}, {display(hi, u):g}] {u} "
                "(model.extrapolate: true in the study allows designs outside it)",
            )
    try:
        model.stiffness(x, extrapolate=True)
    except ValueError as exc:
        raise InputFileError("--design", text, ..., f"not a valid design: {exc}") from None
    return x


def read_designs(
    path: str | Path, baseline: np.ndarray | None = None
) -> tuple[list[str], np.ndarray, list[str]]:
    """Designs of a CSV file: (row names, (N, 6) SI designs, the parameter columns given).

    Columns ``d_e, d_i, b, t`` in mm, ``H`` in Shore A, ``eps_r`` in % (a bare
    number, or a unit string such as ``85 mm``); an optional ``name`` column. A
    parameter column left out takes the ``baseline`` value (SI; default the Table 1
    nominal design). Every value must lie in Table 1 and every row have d_i < d_e.

    Raises
    ------
    InputFileError
        Naming the file, the row (and its line), the column, the value and the
        allowed range.
    """
    p = Path(path)
    f = str(p)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputFileError(f, "", ..., "file not found") from None
    reader = csv.reader(io.StringIO(text))
    rows, lines = [], []  # each row and the line of the file it starts on
    while True:
        start = reader.line_num + 1
        try:
            r = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:
            raise InputFileError(f, f"line {start}", ..., f"not valid CSV: {exc}") from None
        rows.append(r)
        lines.append(start)
    while rows and not any(c.strip() for c in rows[-1]):
        rows.pop()
    if not rows:
        raise InputFileError(f, "", ..., f"empty: expected a header row with {model.PARAMETERS}")
    head = [h.strip() for h in rows[0]]
    for h in head:
        if h not in model.PARAMETERS and h != "name":
            raise InputFileError(
                f, "header", h, f"unknown column; columns are 'name' and {model.PARAMETERS}"
            )
    if len(set(head)) != len(head):
        raise InputFileError(f, "header", head, "each column once")
    given = [h for h in head if h in model.PARAMETERS]
    if not given:
        raise InputFileError(f, "header", head, f"at least one of {model.PARAMETERS}")
    nominal = model.JointDesign.nominal().to_array() if baseline is None else baseline
    names, X = [], []
    for i, r in enumerate(rows[1:], start=1):
        line = lines[i]
        if not any(c.strip() for c in r):
            continue
        if len(r) != len(head):
            raise InputFileError(
                f,
                f"row {i} (line {line})",
                ...,
                f"{len(r)} field{'' if len(r) == 1 else 's'}, expected {len(head)} "
                f"(one per column of the header {','.join(head)})",
            )
        x = nominal.copy()
        cells = dict(zip(head, (c.strip() for c in r), strict=True))
        for k in given:
            u = DESIGN_UNITS[k]
            lo, hi = BOUNDS[k]
            shown = f"[{display(lo, u):g}, {display(hi, u):g}] {display_label(u)}"
            allowed = f"a number in {shown} (Table 1)"
            where = f"row {i} (line {line}), column {k}"
            v = cells[k]
            try:
                val = float(v)
                val = to_si(val, PINT_UNITS[u], SI_UNITS[u])
            except ValueError:
                try:
                    val = to_si(v, PINT_UNITS[u], SI_UNITS[u])
                except QuantityError as exc:
                    raise InputFileError(f, where, v, f"{allowed}: {exc}") from None
            if not (np.isfinite(val) and lo * (1 - 1e-9) <= val <= hi * (1 + 1e-9)):
                raise InputFileError(f, where, v, allowed)
            x[model.PARAMETERS.index(k)] = val
        if not x[1] < x[0]:
            raise InputFileError(
                f,
                f"row {i} (line {line}), columns d_e, d_i",
                [cells.get("d_e"), cells.get("d_i")],
                "d_i must be below d_e",
            )
        names.append(cells.get("name") or f"row {i}")
        X.append(x)
    if not X:
        raise InputFileError(f, "", ..., "no design rows below the header")
    return names, np.array(X), given


def _safe(unit: str) -> str:
    return {"N m": "Nm", "deg": "deg", "mm": "mm", "Hz": "Hz"}.get(unit, unit.replace(" ", ""))


def _list_row(study, name: str, d: dict) -> dict:
    """One results row of a list study from a design's description."""
    row = {"name": name} | d["design"]
    row |= {
        "objective": d["objective"],
        "F_z_part": d["objectives"]["F_z"],
        "T_y_part": d["objectives"]["T_y"],
        "feasible": d["feasible"],
    }
    for c in d["constraints"]:
        v, unit, _ = terminal.constraint_value(study, d, c)
        row[f"{c}_{_safe(unit)}"] = v
        row[f"g_{c}"] = d["constraints"][c]["g"]
    if "frequencies_Hz" in d:
        for j, fr in enumerate(d["frequencies_Hz"], start=1):
            row[f"f_{j}_Hz"] = fr
        row |= {
            "F_z_peak_N": d["peak_loads"]["F_z_N"],
            "T_y_peak_Nm": d["peak_loads"]["T_y_Nm"],
            "F_z_hat_Ns_per_m": d["normalised_loads"]["F_z_Ns_per_m"],
            "T_y_hat_Nms_per_m": d["normalised_loads"]["T_y_Nms_per_m"],
            "t_10_F_z_s": d["t10_s"]["F_z"],
            "t_10_T_y_s": d["t10_s"]["T_y"],
            "axial_deflection_mm": d["peak_deflections"]["axial_mm"],
        }
    return row


#: Designs per vectorised evaluation of a list study.
LIST_CHUNK = 4096


def designs_table(
    study, names: list[str], X: np.ndarray, *, capture: bool = True, progress=None
) -> pd.DataFrame:
    """One tidy row per design: the design in study units, objective, constraints, loads.

    The designs are evaluated in chunks of :data:`LIST_CHUNK` through the vectorised
    problem (:meth:`Problem.describe_many`), with a progress bar and an ETA on a
    terminal; ``capture=False`` skips the capture tolerance (its columns and
    ``feasible`` empty).
    """
    problem = Problem(study)
    out = []
    t0 = time.perf_counter()
    for s0 in range(0, len(X), LIST_CHUNK):
        chunk = problem.describe_many(X[s0 : s0 + LIST_CHUNK], capture=capture)
        out += [_list_row(study, name, d) for name, d in zip(names[s0:], chunk, strict=False)]
        n = len(out)
        rate = n / max(time.perf_counter() - t0, 1e-9)
        step(
            progress,
            f"  designs {n}/{len(X)} ({rate:.3g} designs/s)",
            task="designs",
            done=n,
            total=len(X),
        )
    return pd.DataFrame(out)


def _evaluate_list(study, args, progress) -> int:
    """``evaluate --designs FILE.csv``: one row of results per design (Dakota's list study)."""
    names, X, _ = read_designs(args.designs, study.baseline().to_array())
    if args.json:
        raise InputFileError("command line", "--json", True, "not with --designs (CSV out)")
    if progress and args.out is not None:  # stdout carries the CSV otherwise
        progress(f"evaluating {len(X)} designs of {args.designs}")
    t0 = time.perf_counter()
    # stdout carries the CSV without --out: no progress lines there
    bar = progress if args.out is not None else None
    df = designs_table(study, names, X, capture=not args.no_capture, progress=bar)
    if progress and args.out is not None:
        dt = time.perf_counter() - t0
        progress(f"evaluated {len(X)} designs in {dt:.1f} s ({len(X) / dt:.3g} designs/s)")
    text = df.to_csv(index=False, float_format="%.10g")
    if args.out is None:
        sys.stdout.write(text)
    else:
        path = write_atomic(args.out, text)
        if progress:
            feas = (
                "feasibility not determined (--no-capture)"
                if args.no_capture
                else f"{int(df['feasible'].sum())} feasible"
            )
            progress(f"results: {path} ({len(df)} designs, {feas})")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run one subcommand behind the error boundary: exit 0, 2 (bad input), 1 (a bug), 130."""
    args = _parser().parse_args(argv)
    verbosity = -1 if getattr(args, "quiet", False) else getattr(args, "verbose", 0) or 0
    # log levels (also Optuna's) are set here, for this command only, never on import
    reporter = terminal.configure(verbosity)
    try:
        with interrupt.catching():
            return _dispatch(args, None if verbosity < 0 else reporter)
    except (InputFileError, ModelError, UQError) as e:  # bad input, found by any layer
        return _fail(f"error: {e}")
    except UnicodeDecodeError as e:
        return _fail(f"error: {getattr(e, 'filename', '') or 'input'}: not UTF-8 text ({e.reason})")
    except json.JSONDecodeError as e:
        return _fail(f"error: not valid JSON: {e.msg} (line {e.lineno}, column {e.colno})")
    except BrokenPipeError:  # the reader of stdout went away (e.g. `| head`): not an error
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except OSError:
            pass
        return 141  # 128 + SIGPIPE, what a shell reports for a writer killed by SIGPIPE
    except OSError as e:  # unreadable, unwritable, missing, a folder where a file should be
        where = e.filename or getattr(args, "out", None) or "file"
        return _fail(f"error: {where}: {e.strerror or e}")
    except (np.linalg.LinAlgError, FloatingPointError) as e:  # valid-looking data, no answer
        src = getattr(args, "study", None) or getattr(args, "campaign", None) or "input"
        return _fail(f"error: {src}: numerical failure on this input ({type(e).__name__}: {e})")
    except sqlalchemy.exc.SQLAlchemyError as e:
        first = str(e).splitlines()[0]
        return _fail(f"error: --storage / search.storage: cannot use the storage: {first}")
    except KeyboardInterrupt:
        if args.cmd in ("run",):
            msg = "interrupted: finished trials are saved; rerun the same command to resume"
        else:
            msg = (
                f"interrupted: {args.cmd} stopped; nothing of this run was written "
                "(no resume: rerun the command from the start)"
            )
        print(msg, file=sys.stderr)
        return 130
    except Exception:  # a bug: say where the traceback is, never fail silently
        folder = Path(getattr(args, "out", None) or ".")
        try:
            folder.mkdir(parents=True, exist_ok=True)
            log = folder / f"cjw-crash-{time.strftime('%Y%m%d-%H%M%S')}.txt"
            log.write_text(traceback.format_exc())
        except OSError:
            log = None
        print(
            "internal error (a bug, please report it): "
            + (f"traceback saved to {log}" if log else traceback.format_exc()),
            file=sys.stderr,
        )
        return 1
    finally:
        if hasattr(reporter, "close"):
            reporter.close()


def _fail(message: str) -> int:
    print(message, file=sys.stderr)
    return 2


def _dispatch(args, progress) -> int:
    """One subcommand; errors propagate to :func:`main`'s boundary.

    ``progress`` receives the progress lines (None with ``-q``).
    """
    if args.cmd == "schema":
        print(json.dumps(json_schema(), indent=2))
        return 0
    if args.cmd == "warmup":
        if args.jobs < 1:
            raise InputFileError("--jobs", "", args.jobs, "must be 1 or more")
        t0 = time.monotonic()
        done = compile_all(args.jobs, progress)
        fresh = sum(v > 0 for v in done.values())
        print(
            f"kernels cached: {len(done)} groups ({fresh} compiled now) "
            f"in {time.monotonic() - t0:.1f} s"
        )
        return 0
    if args.cmd == "calibrate":
        if args.time_budget is not None and not args.time_budget > 0:
            raise InputFileError("command line", "--time-budget", args.time_budget, "> 0")
        run_calibration(
            args.campaign,
            args.out,
            progress,
            time_budget=args.time_budget,
            decimate=args.decimate,
            effects=args.effects,
            exclude=args.exclude,
        )
        return 0
    if args.cmd == "bench":
        effects = [e for e in args.effects.split(",") if e]
        bad = [e for e in effects if e not in LIBRARY + OUTSIDE]
        if bad:
            raise InputFileError("--effects", bad[0], ..., f"one of {LIBRARY + OUTSIDE}")
        try:
            masses = [float(m) for m in args.masses.split(",") if m] or None
        except ValueError:
            raise InputFileError(
                "command line", "--masses", args.masses, "a comma list of masses in kg"
            ) from None
        if masses is not None and not all(np.isfinite(m) and 0 < m <= 1e4 for m in masses):
            raise InputFileError("command line", "--masses", args.masses, "masses in (0, 1e4] kg")
        if not (np.isfinite(args.noise) and 0 <= args.noise <= 1e3):
            raise InputFileError(
                "command line", "--noise", args.noise, "a noise level in [0, 1e3] N"
            )
        if not 1 <= args.runs <= 1000:
            raise InputFileError("command line", "--runs", args.runs, "1 to 1000 runs")
        if not 0 <= args.seed <= 2**32 - 1:
            raise InputFileError("command line", "--seed", args.seed, "0 <= seed < 2**32")
        generate(
            args.folder,
            effects,
            n_runs=args.runs,
            masses=masses,
            noise=args.noise,
            seed=args.seed,
        )
        terminal.LOGGER.info(
            f"campaign written to {args.folder} (effects on, undeclared: "
            f"{', '.join(effects) or 'none'})"
        )
        return 0
    if args.cmd == "validate":
        s = load_study(args.study)
        if args.json:
            print(json.dumps(s.model_dump(mode="json", by_alias=True), indent=2))
            print(f"{args.study}: valid", file=sys.stderr)
        else:
            print("\n".join(terminal.validate_tables(s)))
        return 0
    if args.cmd == "evaluate":
        s = load_study(args.study)
        if args.designs is not None:
            return _evaluate_list(s, args, progress)
        if args.out is not None:
            raise InputFileError("command line", "--out", args.out, "only with --designs")
        x = _design_arg(s, args.design)  # a bad design is refused before any kernel compiles
        d = Problem(s).describe(x)
        if args.json:
            print(json.dumps(d, indent=2))
        else:
            label = args.design if args.design in ("nominal", "prototype") else "design"
            print("\n".join(terminal.evaluate_tables(s, label, d)))
        return 0
    if args.cmd == "run":
        s = load_study(args.study)
        for name in ("trials", "check_samples"):
            v = getattr(args, name)
            if v is not None and v < (1 if name == "trials" else 0):
                raise InputFileError(
                    "command line",
                    f"--{name.replace('_', '-')}",
                    v,
                    "must be >= 1" if name == "trials" else "must be >= 0",
                )
        run_study(
            s,
            args.out,
            trials=args.trials,
            check_samples=args.check_samples,
            fresh=args.fresh,
            progress=progress,
            uq=not args.no_uq,
            backend=args.backend,
            reports=not args.no_reports,
            storage=args.storage,
        )
        return 0
    if args.cmd in ("sensitivity", "robustness"):
        s = load_study(args.study)
        if s.uncertainty is None:
            raise InputFileError(
                s.source, "uncertainty", ..., "this step needs an 'uncertainty' section"
            )
        out = Path(args.out) if args.out else Path("results") / s.name
        label = args.design.split(",")[0].split("=")[0]
        step = uq_steps.sensitivity if args.cmd == "sensitivity" else uq_steps.robustness
        step(Problem(s), {label: _design_arg(s, args.design)}, out, args.backend, progress)
        terminal.LOGGER.info(f"{args.cmd}: {out / (args.cmd + '.json')}")
        return 0
    raise AssertionError(f"unhandled subcommand {args.cmd!r}")  # pragma: no cover
