"""Close the loop: fit the model to a campaign, analyse the residual, select effects.

:func:`calibrate` runs these stages in order, over the post-latch window of every
run (Sec. 5.2); each stage is a function below, in the same order, and returns its
own result:

1. :func:`prepare` (:mod:`.engine`): the campaign as fitting data; noise model
   (:mod:`.noise`): an AR model per load-cell channel and a sigma per camera
   channel, from the pre-latch record.
2. :func:`baseline`: the declared model (chi-estimator stiffness, Eq. 8 damping with
   the declared loss factor, the rigid-body mass matrix with the declared CM; initial
   conditions by linear least squares) and the parameter update (log-scale factors on
   k and c per DoF and design group).
3. :func:`.selection.select`: forward selection over the effect library with a
   backward check; ``settings.exclude`` leaves candidates out.
4. :func:`adequacy`: residual analysis (:mod:`.diagnostics`). A line or a drift no
   library effect removes becomes a nuisance component and the selection is repeated
   with the selected effects kept in: the nuisance may add effects, and an effect it
   removes is a decision with its numbers.
5. :func:`guard`: rules that may keep the declared parameters or withhold effects
   when the residual is far from the noise; each one that acts is a decision.
6. :func:`quantify`: second solutions and the profile likelihood of sign-ambiguous
   effects, law-form alternatives, the residual-spectrum covariance and the model
   discrepancy (:mod:`.selection`, :mod:`.modelform`, :mod:`.sandwich`,
   :mod:`.discrepancy`).
7. :func:`hypothesis`: with ``settings.effects``, the named effects fitted exactly,
   with their evidence beside the selection's.
8. :func:`record`: the result (:mod:`.record`). ``decisions`` lists every rule that
   made the reported model differ from the selection, with its numbers.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from .campaign import Campaign
from .diagnostics import (
    PEAK_RATIO,
    TREND_P,
    fit_line_nuisance,
    is_white,
    noise_record_lines,
    nrms,
    residual_diagnostics,
    set_drift_nuisance,
    signature,
    spectra,
)
from .discrepancy import inflate
from .effects import EFFECTS, FAMILIES
from .engine import FitProblem as Problem
from .fitresult import Fit
from .modelform import apply_forms, fit_forms
from .record import CalibrationResult, _plain, scale_entries
from .sandwich import residual_spectrum_covariance
from .screening import screen
from .selection import (
    LR_REGION,
    at_bounds,
    evidence,
    explore_solutions,
    hold_shapes,
    identified,
    select,
)
from .valley import hop

__all__ = ["calibrate", "CalibrationSettings", "expand_effects"]

#: The declared model as the report names it.
DECLARED_MODEL = (
    "declared model: chi-estimator stiffness, Eq. 8 damping with the declared loss factor, "
    "the rigid-body mass matrix with the declared CM"
)


@dataclass(frozen=True)
class CalibrationSettings:
    """The calibration's settings and tuning constants, in one frozen object.

    Attributes
    ----------
    margin : float
        BIC margin an effect's own term must clear.
    time_budget : float or None
        Seconds; the selection ends early with what it has when exceeded.
    effects : tuple of str or None
        A hypothesis: these effects are fitted exactly and their evidence reported
        beside the automatic selection (``calibrate --effects``).
    exclude : tuple of str
        Effects the selection does not consider (``calibrate --exclude``).
    pre_line_hz : float
        Frequency match (Hz, beyond the pre-latch periodogram's resolution) of a
        residual line and a line of the pre-latch record: the same pick-up.
    gross_misfit : float
        Load-cell residual variance (over the noise's) above which, with the library's
        effects in, no effect is claimed: the library then lacks what the data carry.
    """

    margin: float = 10.0
    time_budget: float | None = None
    effects: tuple[str, ...] | None = None
    exclude: tuple[str, ...] = ()
    pre_line_hz: float = 2.0
    gross_misfit: float = 10.0

    def __post_init__(self):
        for key in ("effects", "exclude"):
            v = getattr(self, key)
            if v is None:
                continue
            names = expand_effects(v)
            bad = [e for e in names if e not in EFFECTS]
            if bad:
                raise ValueError(
                    f"{key}: {bad[0]!r} is not a library effect; allowed: "
                    f"{', '.join([*EFFECTS, *FAMILIES])}"
                )
            object.__setattr__(self, key, tuple(names))
        if not self.margin >= 0:
            raise ValueError(f"margin: {self.margin!r}; allowed: >= 0")
        if self.time_budget is not None and not self.time_budget > 0:
            raise ValueError(f"time_budget: {self.time_budget!r}; allowed: > 0 s")


def expand_effects(names) -> list[str]:
    """Effect names with the families (``friction``, ``hardening``, ``bias_load``) expanded
    to their per-DoF effects, in order, without repeats."""
    out: list[str] = []
    for n in names:
        for e in FAMILIES.get(n, (n,)):
            if e not in out:
                out.append(e)
    return out


# ---------------------------------------------------------------- stage results
@dataclass(frozen=True)
class Baseline:
    """The declared model and the parameter update, no effects."""

    declared: Fit
    updated: Fit


@dataclass(frozen=True)
class Adequacy:
    """The residual analysis after the selection, and the model it leaves."""

    final: Fit
    chosen: tuple[str, ...]
    diagnostics: dict
    steps: tuple
    confounded: tuple
    notes: tuple
    stopped: str | None
    nuisance_lines: tuple
    decisions: tuple
    valley: dict | None


@dataclass(frozen=True)
class Guarded:
    """The reported model after the rules on a residual far from the noise."""

    final: Fit
    chosen: tuple[str, ...]
    withheld: tuple[str, ...]
    diagnostics: dict
    white: bool
    unexplained: bool
    signature_diagnostics: dict
    signature_of: str
    noise_lines: tuple
    notes: tuple
    confounded: tuple
    decisions: tuple


@dataclass(frozen=True)
class Quantified:
    """The reported fit with its intervals, and the records of how they were widened."""

    final: Fit
    noise_check: dict
    discrepancy: dict
    model_form: dict


@dataclass
class _Clock:
    deadline: float | None

    def left(self) -> bool:
        return self.deadline is None or time.perf_counter() < self.deadline


# ---------------------------------------------------------------- stages
def prepare(camp: Campaign) -> Problem:
    """Stage 1: the campaign as fitting data, with its noise model (:class:`.engine.FitProblem`)."""
    return Problem(camp)


def baseline(P: Problem, say) -> Baseline:
    """Stage 2: the declared model and the parameter update."""
    declared = P.fit((), update=False)
    updated = P.fit(())
    say(
        f"declared model: chi2/sample {declared.chi2 / declared.n:.3g}; after the parameter "
        f"update {updated.chi2 / updated.n:.3g} (1 = fits to the noise model)"
    )
    return Baseline(declared, updated)


def _hopper(P: Problem, say, clock: _Clock):
    """Restarts along the lateral-tilt valley (:mod:`.valley`); the last record kept."""
    state: dict = {"valley": None}

    def hop_(f: Fit) -> Fit:
        f, rec = hop(P, f, say, clock.deadline)
        if rec is not None:
            state["valley"] = rec
        return f

    return hop_, state


def adequacy(
    P: Problem, base: Baseline, sel: dict, settings: CalibrationSettings, say, clock: _Clock
) -> Adequacy:
    """Stage 4: the residual after the selection; a nuisance rerun where it needs one.

    A damped line or a drift of the load-cell zeros the library does not remove becomes
    a nuisance component, and the selection is repeated with the effects the first one
    kept already in (:func:`.selection.select` ``keep``): the rerun may add effects, and
    one its backward check removes is a decision. The reported parameters are those with
    a line of pick-up (in the pre-latch record too) profiled out; not with a drift's
    post-latch offsets, which remove the pre-latch zero a bias load is measured against.
    The diagnostics are those of the library model alone.
    """
    hop_, state = _hopper(P, say, clock)
    final = hop_(sel["final"])
    if sel["valley"]:
        # the restarts the selection made after each kept nonlinear effect, and this one
        gains = [v["chi2_gain"] for v in sel["valley"]]
        last = state["valley"] or {}
        state["valley"] = {
            **sel["valley"][-1],
            **last,
            "during_selection": sel["valley"],
            "chi2_gain": float(sum(gains) + last.get("chi2_gain", 0.0)),
        }
    chosen = list(sel["chosen"])
    steps, confounded = list(sel["steps"]), list(sel["confounded"])
    notes, decisions = list(sel["notes"]), list(sel["decisions"])
    stopped = sel["stopped"]
    diag = residual_diagnostics(P, final)
    excluded = []
    if not is_white(diag) and clock.left():
        camp = P.camp
        ch = max(("F_ch0", "F_ch1"), key=lambda c: diag[c]["spectral_peak_ratio"])
        f0 = diag[ch]["spectral_peak_Hz"]
        line = diag[ch]["spectral_peak_ratio"] >= PEAK_RATIO and 0 < f0 < 0.45 * camp.load_rate
        drift = any(diag[c]["trend_p_value"] <= TREND_P for c in ("F_ch0", "F_ch1"))
        line_basis = None
        if line:
            ln = fit_line_nuisance(P, final, f0)
            # a line also in the pre-latch noise record is pick-up added to the
            # measurement, which the nuisance component models; a line only after latch is
            # of the dynamics (a support mode couples with the joint's modes)
            tol = float(camp.load_rate) / min(len(rd.pre0) for rd in P.runs)
            tol += settings.pre_line_hz
            if any(
                abs(p["frequency_Hz"] - ln["frequency_Hz"]) <= tol for p in noise_record_lines(P)
            ):
                line_basis = P.nuisance
            excluded.append(ln)
            say(
                f"  residual keeps a damped line at {ln['frequency_Hz']:.2f} Hz "
                f"(zeta {ln['damping_ratio']:.3f}) that no library effect removes: repeating "
                "the selection with it as a nuisance component"
            )
        if drift:
            excluded.append(set_drift_nuisance(P, P.nuisance))
            say(
                "  residual keeps slow drifts of the load-cell zeros: repeating the selection "
                "with a post-latch offset and ramp per run and channel as nuisance"
            )
        if line or drift:
            upd_n = P.fit((), start=base.updated.p)
            sel_n = select(
                P,
                upd_n,
                settings.margin,
                say,
                clock.deadline,
                keep=tuple(chosen),
                keep_start=final.start(),
                exclude=settings.exclude,
            )
            chosen = list(sel_n["chosen"])
            steps += sel_n["steps"]
            confounded += [c for c in sel_n["confounded"] if c not in confounded]
            notes += [n for n in sel_n["notes"] if n not in notes]
            decisions += [
                {**d, "stage": "nuisance rerun (" + ", ".join(_kinds(line, drift)) + ")"}
                for d in sel_n["decisions"]
            ]
            stopped = stopped or sel_n["stopped"]
            start = sel_n["final"].start()
            P.nuisance = None
            lib = hop_(P.fit(tuple(chosen), start=start))
            diag = residual_diagnostics(P, lib)
            final = lib
            if line_basis is not None:
                P.nuisance = line_basis
                final = hop_(sel_n["final"] if not drift else P.fit(tuple(chosen), start=start))
    return Adequacy(
        final,
        tuple(chosen),
        diag,
        tuple(steps),
        tuple(confounded),
        tuple(notes),
        stopped,
        tuple(excluded),
        tuple(decisions),
        state["valley"],
    )


def _kinds(line: bool, drift: bool) -> list[str]:
    return [k for k, on in (("line", line), ("drift", drift)) if on]


def guard(P: Problem, base: Baseline, ad: Adequacy, settings: CalibrationSettings) -> Guarded:
    """Stage 5: the rules that act when the residual stays far from the noise.

    * ``gross misfit``: the load-cell residual stays above ``settings.gross_misfit``
      times the noise variance with the library's effects in: they would only absorb
      part of what the library lacks, and none is claimed (the effects are listed as
      withheld, the pair as confounded); the parameter update is kept only if it lowers
      the error of every channel.
    * ``scale at its bound``: with the residual unexplained and no effect claimed, a
      scale the update drives to its bound (0.5x or 2x the estimate) is the update
      absorbing what the library lacks: the declared parameters are kept.
    * ``worse channel``: likewise, an update that worsens a load channel's error.

    Each rule that acts adds a decision naming itself and its numbers.
    """
    declared, updated = base.declared, base.updated
    final, chosen = ad.final, list(ad.chosen)
    diag = ad.diagnostics
    notes, confounded, decisions = list(ad.notes), list(ad.confounded), list(ad.decisions)
    white = is_white(diag)
    gross = float(np.mean([diag[c]["chi2_per_sample"] for c in ("F_ch0", "F_ch1")]))
    withheld: list[str] = []
    if chosen and gross > settings.gross_misfit:
        P.nuisance = None
        withheld = list(chosen)
        msg = (
            f"the residual stays {gross:.0f} times the noise variance with the library's effects "
            f"({', '.join(chosen)}): they are confounded with what the library lacks; none is "
            "claimed"
        )
        notes.append(msg)
        decisions.append(
            {
                "stage": "guard",
                "rule": "gross misfit",
                "effects_removed": list(chosen),
                "numbers": {
                    "load_residual_variance_ratio": gross,
                    "threshold": settings.gross_misfit,
                },
                "text": msg,
            }
        )
        confounded.append(
            {
                "effects": withheld + ["unexplained residual"],
                "reason": "the library leaves most of the residual unexplained; its effects "
                "would only absorb part of an effect it does not have",
            }
        )
        chosen = []
        final = P.fit((), start=updated.start())
        eb, ea = nrms(P, declared), nrms(P, final)
        if any(ea[c] > eb[c] for c in eb):
            msg = (
                "with the residual this far from the noise, the parameter update does not lower "
                "the error of every channel: the declared parameters are kept"
            )
            notes.append(msg)
            decisions.append(_keep_declared("gross misfit, worse channel", eb, ea, msg))
            final = declared
        diag = residual_diagnostics(P, final)
        white = False
    lines_pre = noise_record_lines(P)
    for ln in lines_pre:
        notes.append(
            f"the pre-latch noise of {ln['channel']} carries a line at {ln['frequency_Hz']:.1f} Hz "
            f"({ln['ratio']:.0f}x its neighbourhood): deterministic pick-up, not noise"
        )
    unexplained = (not white) or bool(lines_pre)
    # the residual the signature describes: the best library model's, also where the
    # declared parameters are kept below (its misfit is then the declared model's too,
    # which would hide the frequency of what the library lacks)
    diag_signature, signature_of = diag, "reported model"
    if unexplained and not chosen and final is not declared:
        eb, ea = nrms(P, declared), nrms(P, final)
        pinned = sorted(n for n in at_bounds(P, final) if n.startswith("log_"))
        worse = [c for c in eb if ea[c] > eb[c]]
        msg = None
        if pinned:
            msg = (
                "the residual is unexplained and the parameter update drives "
                f"{', '.join(n[4:] for n in pinned)} to the bound of its range (0.5x-2x the "
                "estimate): the declared parameters are kept"
            )
            decisions.append(
                {
                    "stage": "guard",
                    "rule": "scale at its bound",
                    "effects_removed": [],
                    "numbers": {n: float(final.value(n)) for n in pinned},
                    "text": msg,
                }
            )
        elif worse:
            msg = (
                "the residual is unexplained and the parameter update does not lower the "
                f"error of every load channel ({', '.join(worse)}): the declared parameters "
                "are kept"
            )
            decisions.append(_keep_declared("worse channel", eb, ea, msg))
        if msg is not None:
            notes.append(msg)
            final = declared
            P.nuisance = None  # the declared fit has no nuisance component
            signature_of = "updated model (the declared parameters are reported)"
            diag = residual_diagnostics(P, final)
    return Guarded(
        final,
        tuple(chosen),
        tuple(withheld),
        diag,
        white,
        unexplained,
        diag_signature,
        signature_of,
        tuple(lines_pre),
        tuple(notes),
        tuple(confounded),
        tuple(decisions),
    )


def _keep_declared(rule: str, eb: dict, ea: dict, msg: str) -> dict:
    return {
        "stage": "guard",
        "rule": rule,
        "effects_removed": [],
        "numbers": {"error_declared": dict(eb), "error_updated": dict(ea)},
        "text": msg,
    }


def quantify(P: Problem, base: Baseline, g: Guarded, say, clock: _Clock) -> Quantified:
    """Stage 6: the reported fit's intervals.

    Second solutions and the profile likelihood of each kept sign-ambiguous effect
    (:func:`.selection.explore_solutions`), the law forms the data do not reject
    (:mod:`.modelform`), the residual-spectrum (sandwich) covariance
    (:mod:`.sandwich`) and the model discrepancy between record segments
    (:mod:`.discrepancy`).
    """
    final = g.final
    for e in g.chosen:
        if EFFECTS[e].starts and not g.withheld:
            final = explore_solutions(P, final, e, base.updated.p, say)
    forms = (
        {} if g.withheld else fit_forms(P, final, list(g.chosen), say=say, deadline=clock.deadline)
    )
    raw = final
    final, noise_check = residual_spectrum_covariance(P, final)
    ratio = np.array(
        [
            (noise_check.get("parameters", {}).get(n) or {}).get("variance_ratio") or np.nan
            for n in final.names
        ],
        float,
    )
    final, discrepancy = inflate(P, final, final.resid, ratio if noise_check else None)
    model_form = apply_forms(P, raw, final, forms)
    return Quantified(final, noise_check, discrepancy, model_form)


def effect_rows(P: Problem, q: Quantified, g: Guarded, ad: Adequacy, sel: dict, margin) -> list:
    """Per kept effect: its parameters (tests and intervals) and its evidence."""
    final = q.final
    effects = []
    err_final = nrms(P, final)
    for e in g.chosen:
        own_fit = None if ad.nuisance_lines else sel["own_evidence"].get(e, {}).get("_fit")
        if own_fit is None:
            rest = tuple(x for x in g.chosen if x != e)
            own_fit = P.fit(rest, start=final.start())
        own = evidence(own_fit, final)
        _, rows = identified(P, final, e, own["likelihood_ratio"])
        ev_steps = [t for st in ad.steps for t in st if t["effect"] == e and t["fitted"]]
        a = nrms(P, own_fit)
        if own["delta_bic"] < -margin:
            for row in rows:
                row["null_rejected_by_likelihood_ratio"] = True
        effects.append(
            {
                "name": e,
                "description": EFFECTS[e].description,
                "parameters": rows,
                "evidence": {
                    "delta_bic": min(t["delta_bic"] for t in ev_steps) if ev_steps else None,
                    "delta_bic_own_term": own["delta_bic"],
                    "likelihood_ratio_own_term": own["likelihood_ratio"],
                    "error_removed": {ch: a[ch] - err_final[ch] for ch in a},
                },
            }
        )
    return effects


def hypothesis(
    P: Problem, base: Baseline, names: tuple[str, ...], reported: Fit, margin: float, say
) -> dict:
    """Stage 7: the effects ``names`` fitted exactly, with their evidence.

    The fit of exactly these effects on the parameter update (shape parameters the
    data cannot fix held), its likelihood ratio and BIC against the update alone and
    against the reported model, and per effect the evidence of its own term (the
    hypothesis without it, refitted) and its parameters' tests.
    """
    P.nuisance = None
    notes: list[str] = []
    fit = P.fit(tuple(names), start=base.updated.start())
    for e in names:
        if not EFFECTS[e].linear:
            fit = hold_shapes(P, fit, e, notes, say)
    per = []
    for e in names:
        rest = tuple(x for x in names if x != e)
        small = P.fit(rest, start=fit.start())
        own = evidence(small, fit)
        ok, rows = identified(P, fit, e, own["likelihood_ratio"])
        per.append(
            {
                "name": e,
                "identified": bool(ok),
                "carries_own_evidence": bool(own["delta_bic"] < -margin),
                "delta_bic_own_term": own["delta_bic"],
                "likelihood_ratio_own_term": own["likelihood_ratio"],
                "parameters": rows,
            }
        )
    vs_update = evidence(base.updated, fit)
    bic_gap = float(fit.bic - reported.bic)
    say(
        f"  hypothesis {' + '.join(names)}: dBIC {vs_update['delta_bic']:.1f} against the "
        f"parameter update, {bic_gap:+.1f} against the reported model"
    )
    return {
        "effects": list(names),
        "chi2_per_sample": float(fit.chi2 / fit.n),
        "delta_bic_vs_parameter_update": vs_update["delta_bic"],
        "delta_bic_vs_reported_model": bic_gap,
        "converged": bool(fit.converged),
        "per_effect": per,
        "error_after": nrms(P, fit),
        "notes": notes,
    }


def _series(P: Problem, declared: Fit, final: Fit, max_runs: int = 3, max_points: int = 1500):
    out = []
    for i, rd in enumerate(P.runs[:max_runs]):
        step = max(1, len(rd.t) // max_points)
        out.append(
            {
                "run": rd.id,
                "t": rd.t[::step].tolist(),
                "F_z": {
                    "measured": rd.Fz[::step].tolist(),
                    "declared": declared.pred[i]["F_z"][::step].tolist(),
                    "calibrated": final.pred[i]["F_z"][::step].tolist(),
                },
                "T_y": {
                    "measured": rd.Ty(P.b)[::step].tolist(),
                    "declared": declared.pred[i]["T_y"][::step].tolist(),
                    "calibrated": final.pred[i]["T_y"][::step].tolist(),
                },
            }
        )
    return {"runs": out}


# ---------------------------------------------------------------- the pipeline
def calibrate(
    camp: Campaign,
    settings: CalibrationSettings | None = None,
    *,
    progress=print,
    margin: float | None = None,
    time_budget: float | None = None,
) -> CalibrationResult:
    """Calibrate the model on ``camp``: the stages of this module, in order.

    Parameters
    ----------
    camp : Campaign
    settings : CalibrationSettings, optional
        Defaults to ``CalibrationSettings()``.
    progress : callable or None
        Receives progress lines.
    margin, time_budget : float, optional
        Shorthands for the settings' fields of the same names.

    Returns
    -------
    CalibrationResult
    """
    t0 = time.perf_counter()
    settings = settings or CalibrationSettings()
    over = {k: v for k, v in (("margin", margin), ("time_budget", time_budget)) if v is not None}
    settings = dataclasses.replace(settings, **over)
    clock = _Clock(None if settings.time_budget is None else t0 + float(settings.time_budget))
    say = progress or (lambda s: None)
    timings: dict[str, float] = {}

    def timed(name, fn, *a):
        t = time.perf_counter()
        out = fn(*a)
        timings[name] = time.perf_counter() - t
        return out

    P = timed("prepare", prepare, camp)
    base = timed("baseline", baseline, P, say)
    sel = timed(
        "selection",
        lambda: select(
            P, base.updated, settings.margin, say, clock.deadline, exclude=settings.exclude
        ),
    )
    ad = timed("adequacy", adequacy, P, base, sel, settings, say, clock)
    g = timed("guard", guard, P, base, ad, settings)
    q = timed("quantify", quantify, P, base, g, say, clock)
    effects = timed("evidence", effect_rows, P, q, g, ad, sel, settings.margin)
    hyp = None
    if settings.effects:
        hyp = timed(
            "hypothesis", hypothesis, P, base, settings.effects, q.final, settings.margin, say
        )
    rec = timed("record", record, P, camp, settings, base, sel, ad, g, q, effects, hyp)
    rec["stage_seconds"] = timings
    rec["seconds"] = time.perf_counter() - t0
    rec = _plain(rec)
    res = CalibrationResult(rec, _series(P, base.declared, q.final))
    rec["lognormal_inputs"] = res.lognormals()
    return res


def record(P, camp, settings, base, sel, ad, g, q, effects, hyp) -> dict:
    """Stage 8: the calibration record (``calibration.json``)."""
    declared, updated, final = base.declared, base.updated, q.final
    noise_check, margin = q.noise_check, settings.margin
    notes = list(g.notes)
    P.nuisance = None
    fits_noise = not (not is_white(residual_diagnostics(P, updated)) or g.chosen)
    try:
        screening = screen(P, updated)
    except (ValueError, np.linalg.LinAlgError) as exc:  # pragma: no cover
        screening = {"method": f"lasso failed: {exc}", "screened_in": []}
    params = scale_entries(P, final)
    for s in ("k_x", "k_z", "k_theta"):
        j = ("k_x", "k_z", "k_theta").index(s)
        params[s]["estimate"] = [float(rd.k_est[j]) for rd in P.runs]
        params[s]["identified_value"] = [
            float(rd.k_est[j] * params[s]["per_design"][rd.group]["scale"]) for rd in P.runs
        ]
    a0, a1 = P.noise
    selected = list(sel["chosen"])
    rec = {
        "campaign": camp.name,
        "runs": [r.id for r in camp.runs],
        "design_groups": [[rd.id for rd in P.runs if rd.group == g_] for g_ in range(P.n_groups)],
        "declared_model": DECLARED_MODEL,
        "noise_floor": {
            "F_ch0_N": a0.std,
            "F_ch1_N": a1.std,
            "F_z_N": float(np.hypot(a0.std, a1.std)),
            "T_y_Nm": float(0.5 * camp.b_lc * np.hypot(a0.std, a1.std)),
            "x_m": float(P.pose_sigma[0]),
            "z_m": float(P.pose_sigma[1]),
            "theta_rad": float(P.pose_sigma[2]),
        },
        "noise_model": {
            "F_ch0": a0.to_dict(),
            "F_ch1": a1.to_dict(),
            "camera_sigma": {
                "x_m": float(P.pose_sigma[0]),
                "z_m": float(P.pose_sigma[1]),
                "theta_rad": float(P.pose_sigma[2]),
            },
            "method": "AR(p) per load-cell channel (Yule-Walker, order by AIC, p <= 8) from the "
            "first half of the pre-latch records; prewhitened Gaussian likelihood",
        },
        "error_before": nrms(P, declared),
        "error_after_parameter_update": nrms(P, updated),
        "error_after": nrms(P, final),
        "parameters": params,
        "effects": effects,
        "selected_effects": selected,
        "decisions": list(g.decisions),
        "confounded": list(g.confounded),
        "notes": notes,
        "screening": screening,
        "residual_noise": {
            "method": "sandwich covariance C = G J^T S J G (G = (J^T J)^-1) with S the "
            "whitened residual's autocovariance per load-cell channel (pooled over runs and "
            "the post- and pre-latch records, corrected for the fitted directions, Parzen "
            f"window of {noise_check.get('max_lag')} lags); camera channels white at their "
            "residual variance ratio (not below 1)",
            **{k: v for k, v in noise_check.items() if k != "max_lag"},
        },
        "model_discrepancy": {
            "method": "segment-wise one-step estimates (two periods of the slowest joint mode "
            "per segment); per parameter the Birge ratio Q / (B - 1) of Cochran's Q; its "
            "standard error is multiplied by sqrt(max(1, ratio / s2))",
            "parameters": q.discrepancy,
        },
        "model_form": {
            "method": "each kept nonlinear effect refitted with alternative law forms "
            "(uq.calibrate.modelform.FORMS), warm-started from the final fit; a form is kept "
            "unless Vuong's test (squared whitened residuals, long-run variance by a Parzen "
            "window) prefers the best form to it at 5 % (z > 1.96) or a parameter sits at a "
            "bound; the k and c scale intervals reach the kept forms' intervals (per design: "
            "single_form_interval, model_form_interval)",
            "effects": q.model_form,
        },
        "valley_restarts": {
            "method": "a fit with a nonlinear effect whose load residual stays above the noise "
            "(whitened variance per sample >= 1.12) refitted from starts displaced along the "
            "lateral-tilt valley (log k_x by each step, log k_theta by the valley's slope), the "
            "best kept, repeated while a round lowers chi2 by more than 1 (uq.calibrate.valley)",
            "applied": ad.valley is not None,
            **(ad.valley or {}),
        },
        "profile_likelihood": {
            "method": "a kept sign-ambiguous effect's parameter (the CM shift) held at values "
            "stepping away from the best solution on each side within its sign, every other "
            "parameter refitted from the previous value, until the likelihood ratio reaches "
            f"{LR_REGION:g} (uq.calibrate.profile); the parameter's interval is the hull of "
            "its Wald and profile intervals, each scale's reaches value +- sqrt(threshold - "
            "LR) * se(scale | parameter held) along the path (profile_interval)",
            "effects": {e: P.profiles[e] for e in g.chosen if e in P.profiles},
        },
        "selection": {
            "criterion": "likelihood ratio of each effect's own term on the refitted nested "
            "pair (prewhitened likelihood, discounted by the residual variance ratio), "
            "delta BIC = -LR + k log n; kept when below -margin and a test of its level "
            "rejects the null at 5 % (a 95 % interval excluding it; for a level whose null is "
            "its bound, the chi-bar-squared likelihood-ratio test); every candidate fitted, "
            "in the order of its score statistic",
            "margin": margin,
            "excluded": list(settings.exclude),
            "n": int(final.n),
            "steps": list(ad.steps),
        },
        "hypothesis": hyp,
        "diagnostics_declared": residual_diagnostics(P, declared),
        "diagnostics_after": g.diagnostics,
        "unexplained": g.unexplained,
        "fits_to_noise_after_update": fits_noise,
        "nuisance_lines": list(ad.nuisance_lines),
        "withheld_effects": list(g.withheld),
        "noise_record_lines": list(g.noise_lines),
        "time_budget": {
            "seconds": settings.time_budget,
            "stopped_early": bool(ad.stopped),
            "reason": ad.stopped,
        },
        "spectra": spectra(P, {"declared": declared, "calibrated": final}),
        "lognormal_inputs": None,
    }
    if ad.stopped:
        notes.append(f"selection ended early: {ad.stopped}; the result holds what was found")
    if fits_noise:
        rec["note"] = (
            "after the parameter update the model fits to the noise level; no effect is added"
        )
    if g.unexplained:
        if not g.white:
            rec["signature"] = {**signature(g.signature_diagnostics), "residual_of": g.signature_of}
        else:
            ln = g.noise_lines[0]
            rec["signature"] = {
                "channel": ln["channel"],
                "spectral_peak_Hz": ln["frequency_Hz"],
                "spectral_peak_ratio": ln["ratio"],
                "source": "pre-latch noise record",
            }
    return rec
