"""Command line: ``python -m optimise SUBCOMMAND``.

Subcommands
-----------
run STUDY        optimise a study, run its UQ steps, write summary.json and reports
sensitivity STUDY  Sobol indices only (design space; inputs at the baseline)
robustness STUDY   Monte-Carlo robustness of the baseline only
calibrate DIR    compare the model with a measured campaign, find and add missing effects
bench DIR        write a campaign from the virtual test bench (for trying calibrate)
validate STUDY   check a study file and print its resolved values
evaluate STUDY   objective, constraints and loads of one design

Exit status: 0 success, 2 bad input (the message names file, key, value and
what is allowed), 130 interrupted (rerun the same command to resume).
"""

from __future__ import annotations

import argparse
import json
import sys

from .errors import InputFileError

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m optimise", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="optimise a study")
    r.add_argument("study")
    r.add_argument("--out", help="output folder (default results/<study name>/)")
    r.add_argument("--trials", type=int, help="override search.trials")
    r.add_argument("--check-samples", type=int, help="override search.check_samples")
    r.add_argument("--fresh", action="store_true", help="discard a previous run in --out")
    r.add_argument("--quiet", action="store_true")
    r.add_argument("--no-uq", action="store_true", help="skip the study's uncertainty steps")
    r.add_argument("--no-reports", action="store_true", help="skip the HTML reports")
    r.add_argument(
        "--backend",
        choices=["loky", "sequential", "dask", "ray"],
        help="override uncertainty.backend.name",
    )
    for name in ("sensitivity", "robustness"):
        q = sub.add_parser(name, help=f"{name} step alone")
        q.add_argument("study")
        q.add_argument("--out", help="output folder (default results/<study name>/)")
        q.add_argument("--backend", choices=["loky", "sequential", "dask", "ray"])
        q.add_argument("--design", default="nominal", help="as for evaluate")
    c = sub.add_parser("calibrate", help="calibrate the model on a test campaign")
    c.add_argument("campaign", help="campaign folder (campaign.yaml and run files)")
    c.add_argument("--out", help="output folder (default results/<campaign name>/)")
    c.add_argument(
        "--time-budget",
        type=float,
        metavar="SECONDS",
        help="end the effect selection early with what it has (said in the output)",
    )
    b = sub.add_parser("bench", help="write a virtual-bench campaign")
    b.add_argument("folder")
    b.add_argument("--effects", default="", help="comma list of effects to switch on (undeclared)")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--runs", type=int, default=6)
    b.add_argument("--masses", default="", help="comma list of chaser masses [kg] per run")
    b.add_argument("--noise", type=float, default=0.004, help="load-cell noise per channel [N]")
    v = sub.add_parser("validate", help="check a study file")
    v.add_argument("study")
    e = sub.add_parser("evaluate", help="evaluate one design of a study")
    e.add_argument("study")
    e.add_argument(
        "--design",
        default="nominal",
        help="nominal, prototype, or comma list d_e=80mm,d_i=40mm,...",
    )
    return ap


def _design_arg(study, text: str):
    import model

    from .study import _PINT, _SI, DESIGN_UNITS
    from .units import QuantityError, to_si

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
            x[model.PARAMETERS.index(k)] = to_si(val, _PINT[u], _SI[u])
        except QuantityError as exc:
            raise InputFileError("--design", k, val, str(exc)) from None
    return x


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        from .study import load_study

        if args.cmd == "calibrate":
            from .calibration import run_calibration

            if args.time_budget is not None and not args.time_budget > 0:
                raise InputFileError("command line", "--time-budget", args.time_budget, "> 0")
            run_calibration(args.campaign, args.out, _print, time_budget=args.time_budget)
            return 0
        if args.cmd == "bench":
            from .bench import LIBRARY, OUTSIDE, generate

            effects = [e for e in args.effects.split(",") if e]
            bad = [e for e in effects if e not in LIBRARY + OUTSIDE]
            if bad:
                raise InputFileError("--effects", bad[0], ..., f"one of {LIBRARY + OUTSIDE}")
            masses = [float(m) for m in args.masses.split(",") if m] or None
            generate(
                args.folder,
                effects,
                n_runs=args.runs,
                masses=masses,
                noise=args.noise,
                seed=args.seed,
            )
            print(
                f"campaign written to {args.folder} (effects on, undeclared: "
                f"{', '.join(effects) or 'none'})"
            )
            return 0
        if args.cmd == "validate":
            s = load_study(args.study)
            print(json.dumps(s.model_dump(mode="json", by_alias=True), indent=2))
            print(f"{args.study}: valid", file=sys.stderr)
            return 0
        if args.cmd == "evaluate":
            from .problem import Problem

            s = load_study(args.study)
            print(json.dumps(Problem(s).describe(_design_arg(s, args.design)), indent=2))
            return 0
        if args.cmd == "run":
            from .app import run_study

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
                progress=None if args.quiet else _print,
                uq=not args.no_uq,
                backend=args.backend,
                reports=not args.no_reports,
            )
            return 0
        if args.cmd in ("sensitivity", "robustness"):
            from pathlib import Path

            from uq import run as uqrun

            from .problem import Problem

            s = load_study(args.study)
            if s.uncertainty is None:
                raise InputFileError(
                    s.source, "uncertainty", ..., "this step needs an 'uncertainty' section"
                )
            out = Path(args.out) if args.out else Path("results") / s.name
            label = args.design.split(",")[0].split("=")[0]
            step = uqrun.sensitivity if args.cmd == "sensitivity" else uqrun.robustness
            step(Problem(s), {label: _design_arg(s, args.design)}, out, args.backend, _print)
            print(f"{args.cmd}: {out / (args.cmd + '.json')}")
            return 0
    except InputFileError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ValueError as e:  # model.ModelError and other value errors of the inputs
        from model import ModelError

        if not isinstance(e, ModelError):
            raise
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "interrupted: finished trials are saved; rerun the same command to resume",
            file=sys.stderr,
        )
        return 130
    return 1  # pragma: no cover


def _print(line: str) -> None:
    print(line, flush=True)
