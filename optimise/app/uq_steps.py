"""The application layer: the UQ steps of a study, from its file to its outputs.

Builds the :mod:`uq` objects from the study (uncertain inputs, backend),
runs Sobol sensitivity, Monte-Carlo robustness and the robust optimum (whose
search is :func:`optimise.search.optimise`), and writes ``sensitivity.json``
/ ``sensitivity.csv`` and ``robustness.json`` / ``robustness.csv``; the
capture step (tolerance, P(capture), maps, Fig. 10 histories) writes
``capture.json`` / ``capture.csv``.
"""

from __future__ import annotations

import functools
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import qmc

import model
import uq
from uq import capture as ucap
from uq import evaluate as E
from uq.parallel import record_backends
from uq.surrogate import Surrogate

from ..families import SurrogatePart
from ..output import write_atomic, write_json
from ..outputs import OUTPUT_UNITS, SOBOL_OUTPUTS
from ..problem import Problem
from ..search import optimise

__all__ = ["sensitivity", "robustness", "robust_optimum", "capture", "FIG10_CASES"]


def sensitivity(
    problem: Problem,
    designs: dict[str, np.ndarray],
    out: Path | None = None,
    backend: str | None = None,
    progress=print,
) -> dict:
    """Sobol indices (a) over the design space, (b) over the uncertain inputs at ``designs``."""
    study = problem.study
    cfg = study.uncertainty.sensitivity
    inputs = study.uncertain_inputs()
    bk = study.backend(backend)
    t0 = time.perf_counter()
    kw = dict(
        outputs=SOBOL_OUTPUTS,
        bootstrap=cfg.bootstrap,
        confidence=cfg.confidence,
        tolerance=cfg.convergence_tol,
        seed=cfg.seed,
        backend=bk,
        progress=progress,
    )
    result = {
        "outputs": list(SOBOL_OUTPUTS),
        "units": OUTPUT_UNITS,
        "inputs": {},
        "design_space": None,
    }
    tables = []
    rec = record_backends()
    if cfg.design_space:
        space = problem.space
        pd_ = {"num_vars": space.dim, "names": space.names, "bounds": [[0.0, 1.0]] * space.dim}
        parts, routes = design_space_surrogates(problem, cfg, progress)
        r = uq.sobol(
            E.outputs_over_designs,
            (functools.partial(problem.outputs, parts=parts), space.to_design),
            pd_,
            cfg.base_samples,
            label="Sobol over the design space",
            **kw,
        )
        result["design_space"] = r.to_dict() | {
            "note": "d_i enters as its fraction of the admissible range given d_e",
            "routes": routes,
            "left_out": _left_out(r, SOBOL_OUTPUTS, {}),
        }
        tables.append(r.to_pandas().assign(analysis="design space"))
    for label, x in designs.items():
        r = uq.sobol(
            E.outputs_under_inputs,
            (problem.outputs, inputs, x),
            inputs.salib_problem(),
            cfg.base_samples,
            label=f"Sobol over the inputs at {label}",
            **kw,
        )
        why = {
            g: "the capture tolerance under the inputs is not computed per sample of a Sobol "
            "analysis (a bisection of contact-phase runs per sample); its probability under "
            "the same inputs is in robustness.json (capture subsample)"
            for g in ("g_lateral", "g_angular")
            if problem.capture_tolerance is not None
        }
        result["inputs"][label] = r.to_dict() | {
            "design": np.asarray(x).tolist(),
            "routes": {o: {"route": "computed"} for o in r.indices.indices},
            "left_out": _left_out(r, SOBOL_OUTPUTS, why),
        }
        tables.append(r.to_pandas().assign(analysis=f"inputs at {label}"))
    result["seconds"] = time.perf_counter() - t0
    result["backend"] = bk.to_dict() | {"used": rec.stop()}
    if out is not None:
        write_json(Path(out) / "sensitivity.json", result)
        if tables:
            df = pd.concat(tables, ignore_index=True)
            cols = ["analysis", "output", "input", "S1", "S1_conf", "ST", "ST_conf"]
            write_atomic(Path(out) / "sensitivity.csv", df[cols].to_csv(index=False))
    return result


def _left_out(r, wanted, why: dict) -> dict:
    """The outputs of ``wanted`` an analysis does not have, each with the reason."""
    have = set(r.indices.indices) | set(r.indices.constant)
    return {
        o: why.get(o, "not an output of this problem (e.g. mode: static has no computed capture)")
        for o in wanted
        if o not in have
    }


def design_space_surrogates(problem: Problem, cfg, progress=print) -> tuple[dict, dict]:
    """Surrogates of the expensive parts for the design-space Sobol analysis.

    Both expensive parts (the contact phase's loads of the objective, the capture
    tolerance) depend on a design only through its joint stiffness; each is computed
    on ``train`` designs of a Latin hypercube of the design space, fitted in log-k
    coordinates (:class:`uq.surrogate.Surrogate`) and checked on ``test`` designs of
    another (``uncertainty.sensitivity.contact_surrogate`` / ``capture_surrogate``).
    Returns the parts for :meth:`Problem.outputs` and, per Sobol output, how it is
    computed: exactly, or through a surrogate with the error of that output measured
    on the held-out designs.
    """
    space = problem.space
    parts: dict = {}
    routes: dict = {
        o: {"route": "computed"} for o in ("F_z_hat", "T_y_hat", "f_1", "f_2", "g_axial")
    }
    specs = []
    if problem.contact_loads is not None:
        specs.append(("contact", cfg.contact_surrogate, 0))
    if problem.capture_tolerance is not None:
        specs.append(("capture", cfg.capture_surrogate, 1))
    else:
        routes |= {o: {"route": "computed"} for o in ("g_lateral", "g_angular")}
    if problem.contact_loads is None:
        routes["objective"] = {"route": "computed"}
    m = problem.study.constraints.misalignment
    for name, sc, k in specs:
        t0 = time.perf_counter()
        U = [
            qmc.LatinHypercube(d=max(space.dim, 1), seed=cfg.seed + 100 * k + j).random(n)
            for j, n in ((1, sc.train), (2, sc.test))
        ]
        Xt, Xv = (space.to_design(u[:, : space.dim]) for u in U)
        Ft, Fv = problem.stiffness_features(Xt), problem.stiffness_features(Xv)
        if name == "contact":
            Yt, Yv = problem.contact_loads(Xt), problem.contact_loads(Xv)
            sur = Surrogate.fit(("F_z_hat_contact", "T_y_hat_contact"), Ft, Yt, Fv, Yv)
            part = SurrogatePart(sur, problem.stiffness_features)
            outs = ("objective",)
        else:
            Yt, Yv = problem.tolerance(Xt)[:, :1], problem.tolerance(Xv)[:, :1]
            sur = Surrogate.fit(("tolerance_scale",), Ft, Yt, Fv, Yv)
            a, b, smax = m.approach_lateral, m.approach_angular, m.scale_max

            def columns(y, a=a, b=b, smax=smax):
                s_ = np.clip(y[:, 0], 0.0, smax)
                return np.column_stack([s_, s_ * a, s_ * b])

            part = SurrogatePart(sur, problem.stiffness_features, columns)
            outs = ("g_lateral", "g_angular")
        parts[name] = part
        # the error of each Sobol output it enters, on the held-out designs
        exact = problem.outputs(Xv, parts={} if name == "contact" else {"contact": None})
        approx = problem.outputs(
            Xv, parts={name: part} | ({} if name == "contact" else {"contact": None})
        )
        for o in outs:
            e = approx[o] - exact[o]
            routes[o] = {
                "route": f"surrogate of the {name} part",
                "method": "thin-plate radial basis function in log k_x, log k_z, log k_theta "
                "(uq.surrogate); fitted on a Latin hypercube of the design space",
                "train": sc.train,
                "test": sc.test,
                "rmse": float(np.sqrt(np.mean(e**2))),
                "max_abs": float(np.max(np.abs(e))),
                "std_test": float(np.std(exact[o])),
                "part_error": sur.error,
                "seconds": time.perf_counter() - t0,
            }
            if name == "capture":
                routes[o]["resolution"] = problem.capture_tolerance.resolution
        if progress:
            r0 = routes[outs[0]]
            progress(
                f"design-space Sobol: {name} part through a surrogate fitted on {sc.train} "
                f"computed designs; held-out error of {outs[0]} on {sc.test}: RMSE "
                f"{r0['rmse']:.3g}, max {r0['max_abs']:.3g} (spread {r0['std_test']:.3g}) "
                f"[{r0['seconds']:.1f} s]"
            )
    return parts, routes


def robustness(
    problem: Problem,
    designs: dict[str, np.ndarray],
    out: Path | None = None,
    backend: str | None = None,
    progress=print,
) -> dict:
    """Monte-Carlo statistics of ``designs`` on common samples (paired comparison)."""
    study = problem.study
    cfg = study.uncertainty.robustness
    inputs, bk = study.uncertain_inputs(), study.backend(backend)
    res = uq.montecarlo(
        problem.outputs,
        inputs,
        designs,
        cfg.samples,
        seed=cfg.seed,
        backend=bk,
        progress=progress,
    )
    d = res.to_dict()
    d["any_covers"] = problem.feasible_covers(overrides=True)
    d["capture"] = _capture_under_inputs(problem, designs, cfg, inputs, bk, progress)
    for dn, v in d["capture"].get("violation", {}).items():
        d["designs"][dn]["violation"] |= v
    if out is not None:
        write_json(Path(out) / "robustness.json", d)
        write_atomic(Path(out) / "robustness.csv", res.to_pandas().to_csv(index=False))
    return d


def _capture_under_inputs(problem, designs, cfg, inputs, bk, progress) -> dict:
    """The capture constraints under the uncertain inputs, on the first
    ``capture_samples`` of the common samples (:meth:`Problem.capture_outputs`), with
    their own Wilson intervals over the samples computed; or why they were not."""
    if problem.capture_tolerance is None:
        return {"computed": False, "reason": "the study has no computed capture constraints"}
    S = min(cfg.capture_samples, cfg.samples)
    if S <= 0:
        return {
            "computed": False,
            "reason": "uncertainty.robustness.capture_samples is 0: P(violate lateral / "
            "angular) under the inputs is not computed",
        }
    t0 = time.perf_counter()
    rc = uq.montecarlo(
        problem.capture_outputs, inputs, designs, S, seed=cfg.seed, backend=bk, progress=progress
    )
    viol = {}
    for dn, v in rc.designs.items():
        viol[dn] = {
            "lateral": v["violation"]["lateral"],
            "angular": v["violation"]["angular"],
            "any_with_capture": v["violation"]["any"],
        }
    if progress:
        parts = [
            f"{dn} P(violate lateral) {w['lateral']['probability']:.4f} "
            f"[{w['lateral']['interval'][0]:.4f}, {w['lateral']['interval'][1]:.4f}]"
            for dn, w in viol.items()
        ]
        progress(
            f"capture under the inputs, first {S} of the common samples: "
            + "; ".join(parts)
            + f" [{time.perf_counter() - t0:.1f} s]"
        )
    return {
        "computed": True,
        "samples": S,
        "of": f"the first {S} of the {cfg.samples} common samples",
        "method": "the approach budget's rectangle captured by the sampled chaser and joint "
        "(model.rectangle_captured, nominal approach velocities); any_with_capture: every "
        "constraint of the full sample and the capture met",
        "violation": viol,
        "seconds": time.perf_counter() - t0,
    }


def robust_optimum(
    problem: Problem, storage: str, progress=print, backend: str | None = None
) -> uq.RobustOptimumResult:
    """Search the quantile objective under the violation-probability limit."""
    study = problem.study
    cfg = study.uncertainty.robust
    seed = cfg.sample_seed(study.search.seed)  # uncertainty.robust.seed, default search.seed + 1
    cc = study.constraints.capture
    cap = None
    if study.uncertainty.approach is not None:
        cap = ucap.CaptureConstraint(
            problem.mass,
            problem.interface,
            study.approach_dispersion(),
            cc.samples,
            cc.min_probability,
            seed=cc.seed,
            thrust=problem.thrust,
            loss_factor=problem.loss.eta,
            backend=study.backend(backend),
            search_samples=cc.search_samples,
        )
    rp = uq.RobustProblem(
        problem.evaluate_samples,
        study.uncertain_inputs(),
        cfg.samples,
        cfg.quantile,
        cfg.max_violation_probability,
        seed,
        problem.space,
        problem.settings.__class__(
            name=f"{study.name}-robust",
            trials=cfg.trials,
            batch=study.search.batch,
            seed=study.search.seed,
            sampler=study.search.sampler,
            polish=study.search.polish,
            check_samples=cfg.check_samples,
        ),
        backend=study.backend(backend),
        capture=cap,
    )
    if progress:
        progress(
            f"robust optimum: P{round(100 * cfg.quantile)} of the objective over "
            f"{cfg.samples} samples (seed {seed}), violation probability <= "
            f"{cfg.max_violation_probability}"
            + (
                f", P(capture) >= {cc.min_probability} over {cap.search_samples} approaches "
                f"(seed {cc.seed}, the same for every design; the answer's over {cc.samples})"
                if cap is not None
                else "; no uncertainty.approach: the P(capture) constraint is skipped"
            )
        )
    res = optimise(rp, storage, progress=progress)
    ev = rp.evaluate(res.best_x[None])
    if cap is not None:
        capture_info = rp.capture_summary(res.best_x) | {"constraint": "capture_probability"}
        if progress:
            c = capture_info
            progress(
                f"robust optimum P(capture) {c['probability']:.4f} "
                f"[{c['interval'][0]:.4f}, {c['interval'][1]:.4f}] over {c['samples']} "
                f"approaches (limit {c['min_probability']}): "
                f"{'BINDS' if c['binds'] else 'does not bind'}; "
                f"{c['evaluations']} designs evaluated in {c['seconds']:.1f} s"
            )
    else:
        capture_info = {
            "skipped": True,
            "reason": "the study has no uncertainty.approach dispersion",
        }
    return uq.RobustOptimumResult(
        x=res.best_x,
        quantile=cfg.quantile,
        quantile_objective=float(ev.objective[0]),
        feasible=bool(ev.feasible[0]),
        violation_probability_on_search_samples=rp.violation_probability(res.best_x),
        samples=cfg.samples,
        seed=seed,
        search={
            "trials": res.trials,
            "answer_from": res.source,
            "polish": res.polish,
            "check": {k: v for k, v in res.check.items() if k != "histogram"},
        },
        design=problem.describe(res.best_x),
        capture=capture_info,
    )


def why_capture_binds(cap: dict, active: list[str] | None, robust: dict | None) -> str:
    """Whether the capture constraints bind at the optimum, and why, in numbers."""
    b = cap["binds_at_optimum"]
    o = cap["designs"]["optimum"]
    t, p, bud = o["tolerance"], o["probability"], cap["budget"]
    parts = [
        f"tolerance +-{t['lateral_mm']:.1f} mm x +-{t['tilt_deg']:.2f} deg = "
        f"{t['scale']:.2f} x the approach budget +-{bud['lateral_mm']:g} mm x "
        f"+-{bud['angular_deg']:g} deg (g = {b['g']:.3f}; binding means |g| <= the "
        f"bisection step {cap['resolution']['scale_step']:.3f})",
        f"P(capture) of the optimum {p['captured']}/{p['samples']} = {p['probability']:.4f} "
        f"[{p['interval'][0]:.4f}, {p['interval'][1]:.4f}] against the limit "
        f"{cap['min_probability']}",
    ]
    if active is not None:
        parts.append(f"the optimum is held by: {', '.join(active) or 'no constraint'}")
    if robust and not robust.get("skipped"):
        parts.append(
            f"robust optimum P(capture) {robust['captured']}/{robust['samples']} "
            f"[{robust['interval'][0]:.4f}, {robust['interval'][1]:.4f}] "
            f"({robust['margin_samples']} captures above the limit: "
            f"{'binds' if robust['binds'] else 'does not bind'})"
        )
    elif robust:
        parts.append(f"robust P(capture) constraint skipped: {robust['reason']}")
    verdict = "binds" if b["tolerance_constraint"] else "does not bind"
    return f"the capture tolerance constraint {verdict}: " + "; ".join(parts)


#: Fig. 10's two bench runs at first contact: (lateral offset [m], tilt [rad]).
FIG10_CASES = {
    "smooth": (0.0052, float(np.deg2rad(-2.7))),
    "rough": (0.0102, float(np.deg2rad(4.1))),
}
#: Grid of the capture map (study units: mm, deg), half-widths and points per axis.
MAP_GRID = {"lateral_mm": (30.0, 13), "tilt_deg": (8.0, 9)}


def capture(
    problem: Problem,
    designs: dict[str, np.ndarray],
    out: Path | None = None,
    backend: str | None = None,
    progress=print,
    *,
    robust_constraint: dict | None = None,
    active: list[str] | None = None,
) -> dict:
    """Capture tolerance and P(capture) of ``designs``; capture maps and Fig. 10 histories.

    Tolerance: :meth:`Problem.tolerance` (the budget-aspect rectangle,
    :func:`model.misalignment_tolerance`). P(capture): Monte Carlo over
    ``uncertainty.approach`` (:func:`uq.capture.capture_probability`, Wilson
    interval, common random numbers). Maps over lateral offset x tilt for the
    baseline and the optimum; histories of the smooth and rough cases of
    Fig. 10 with the optimum. Writes ``capture.json`` and ``capture.csv``.

    ``robust_constraint`` (the robust optimum's P(capture) constraint record,
    :meth:`uq.RobustProblem.capture_summary`) and ``active`` (the optimum's
    active constraints) go into the record of whether the capture constraints
    bind (``binds_at_optimum.why``, in numbers).
    """
    study = problem.study
    cc = study.constraints.capture
    m = study.constraints.misalignment
    t0 = time.perf_counter()
    disp = study.approach_dispersion()
    nominal = study.approach_nominal()
    bk = study.backend(backend)
    res: dict = {
        "interface": {
            k: float(v) if isinstance(v, (int, float)) else v
            for k, v in study.interface.model_dump().items()
        },
        "approach_nominal": nominal,
        "dispersed": [k for k, v in disp.items() if not isinstance(v, (int, float))],
        "budget": {
            "lateral_mm": m.approach_lateral * 1e3,
            "angular_deg": float(np.rad2deg(m.approach_angular)),
        },
        "min_probability": cc.min_probability,
        "resolution": {
            "points_per_edge": m.points_per_edge,
            "iterations": m.iterations,
            "scale_max": m.scale_max,
            "scale_step": m.scale_max / 2**m.iterations,
        },
        "designs": {},
    }
    rows = []
    rec = record_backends()
    for name, x in designs.items():
        t1 = time.perf_counter()
        tol = problem.tolerance(np.asarray(x)[None], extrapolate=True)[0]
        t_tol = time.perf_counter() - t1
        p = ucap.capture_probability(
            x,
            problem.mass,
            problem.interface,
            disp,
            cc.samples,
            seed=cc.seed,
            thrust=problem.thrust,
            loss_factor=problem.loss.eta,
            backend=bk,
        )
        d = {
            "tolerance": {
                "scale": float(tol[0]),
                "lateral_mm": float(tol[1] * 1e3),
                "tilt_deg": float(np.rad2deg(tol[2])),
                "g": float(1.0 - tol[0]),
                "seconds": t_tol,
            },
            "probability": p.to_dict(),
            "meets_min_probability": bool(p.probability >= cc.min_probability),
        }
        res["designs"][name] = d
        rows.append(
            {
                "design": name,
                "tolerance_scale": tol[0],
                "tolerance_lateral_mm": tol[1] * 1e3,
                "tolerance_tilt_deg": np.rad2deg(tol[2]),
                "p_capture": p.probability,
                "p_low": p.interval[0],
                "p_high": p.interval[1],
                "samples": p.samples,
            }
        )
        if progress:
            progress(
                f"capture {name}: tolerance +-{tol[1] * 1e3:.1f} mm x +-{np.rad2deg(tol[2]):.2f} "
                f"deg (scale {tol[0]:.3f} of the budget, {t_tol:.1f} s); P(capture) "
                f"{p.probability:.4f} [{p.interval[0]:.4f}, {p.interval[1]:.4f}] over "
                f"{p.samples} approaches ({p.seconds:.1f} s)"
            )
    res["backend"] = bk.to_dict() | {"used": rec.stop()}
    # capture maps
    (hl, nl), (ht, nt) = MAP_GRID["lateral_mm"], MAP_GRID["tilt_deg"]
    lat = np.linspace(-hl, hl, nl) * 1e-3
    til = np.deg2rad(np.linspace(-ht, ht, nt))
    maps = {}
    for name in [n for n in ("baseline", "optimum") if n in designs]:
        cm = model.capture_map(
            model.stiffness(np.asarray(designs[name]), extrapolate=True),
            problem.mass,
            lat,
            til,
            problem.interface,
            axial_velocity=nominal["axial_velocity"],
            thrust=problem.thrust,
            loss_factor=problem.loss.eta,
        )
        maps[name] = {
            "captured": cm.captured.astype(int).tolist(),
            "n_contacts": cm.n_contacts.astype(int).tolist(),
            "peak_contact_force_N": cm.peak_contact_force.tolist(),
        }
    res["map"] = {
        "lateral_mm": (lat * 1e3).tolist(),
        "tilt_deg": np.rad2deg(til).tolist(),
        "axial_velocity_mm_s": nominal["axial_velocity"] * 1e3,
        "designs": maps,
    }
    # Fig. 10-style histories with the optimum (or the first design)
    hname = "optimum" if "optimum" in designs else next(iter(designs))
    cases = list(FIG10_CASES.values())
    r = model.capture(
        model.stiffness(np.asarray(designs[hname]), extrapolate=True),
        problem.mass,
        model.Approach(
            np.array([c[0] for c in cases]),
            np.array([c[1] for c in cases]),
            np.zeros(2),
            np.full(2, nominal["axial_velocity"]),
            np.zeros(2),
        ),
        problem.interface,
        thrust=problem.thrust,
        loss_factor=problem.loss.eta,
        histories=True,
        history_dt=2e-3,
        post_latch=False,
        squeeze=False,
    )
    h = r.histories
    hist = {"design": hname, "t_s": h.t.tolist(), "cases": {}}
    for i, cname in enumerate(FIG10_CASES):
        ok = np.isfinite(h.signal("F_z")[i])
        hist["cases"][cname] = {
            "lateral_mm": cases[i][0] * 1e3,
            "tilt_deg": float(np.rad2deg(cases[i][1])),
            "captured": bool(r.captured[i]),
            "n_contacts": int(r.n_contacts[i]),
            "n": int(ok.sum()),
            "F_ch0_N": np.nan_to_num(h.signal("F_ch0")[i][ok]).tolist(),
            "F_ch1_N": np.nan_to_num(h.signal("F_ch1")[i][ok]).tolist(),
            "tip_x_mm": (h.signal("tip_x")[i][ok] * 1e3).tolist(),
            "tip_z_mm": (h.signal("tip_z")[i][ok] * 1e3).tolist(),
        }
    res["histories"] = hist
    # does the capture constraint bind at the optimum?
    if "optimum" in res["designs"]:
        o = res["designs"]["optimum"]
        res["binds_at_optimum"] = {
            "tolerance_constraint": bool(
                abs(o["tolerance"]["g"]) <= res["resolution"]["scale_step"]
            ),
            "g": o["tolerance"]["g"],
            "margin_lateral_mm": o["tolerance"]["lateral_mm"] - res["budget"]["lateral_mm"],
            "margin_angular_deg": o["tolerance"]["tilt_deg"] - res["budget"]["angular_deg"],
        }
    if "robust" in res["designs"]:
        rb = res["designs"]["robust"]
        res["robust_meets_min_probability"] = rb["meets_min_probability"]
    res["robust_constraint"] = robust_constraint
    if "binds_at_optimum" in res:
        res["binds_at_optimum"]["why"] = why_capture_binds(res, active, robust_constraint)
    res["seconds"] = time.perf_counter() - t0
    if out is not None:
        write_json(Path(out) / "capture.json", res)
        write_atomic(Path(out) / "capture.csv", pd.DataFrame(rows).to_csv(index=False))
    return res
