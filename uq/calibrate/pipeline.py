"""Close the loop: fit the model to a campaign, analyse the residual, select effects.

Steps, over the post-latch window of every run (Sec. 5.2):

1. **Noise model** (:mod:`.noise`): AR model per load-cell channel and a
   sigma per camera channel, from the pre-latch record.
2. **Declared model**: chi-estimator stiffness, Eq. 8 damping with the
   declared loss factor, paper fidelity, the campaign's mass properties;
   initial conditions by linear least squares (:mod:`.engine`).
3. **Parameter update**: log-scale factors on k and c (x, z, theta) per
   design group; k_x / c_x only when the data carry them.
4. **Forward selection** over the library (:mod:`.selection`).
5. **Residual analysis** (:mod:`.diagnostics`); a line no library effect
   removes becomes a nuisance component and the selection is repeated, so
   library effects are not bent to absorb it; ``unexplained: true`` with
   the signature.
6. **Result** (:mod:`.record`).
"""

from __future__ import annotations

import time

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
from .effects import EFFECTS
from .engine import Problem
from .fitresult import Fit
from .modelform import apply_forms, fit_forms
from .record import CalibrationResult, _plain, scale_entries
from .sandwich import residual_spectrum_covariance
from .screening import screen
from .selection import LR_REGION, at_bounds, evidence, explore_solutions, identified, select
from .valley import hop

__all__ = ["calibrate"]

#: Frequency match (Hz, beyond the pre-latch periodogram's resolution) of a residual line
#: and a line of the pre-latch record: the same pick-up.
PRE_LINE_HZ = 2.0
#: Load-cell residual variance (over the noise's) above which, with the library's effects
#: in, no effect is claimed: the library then lacks what the data carry.
GROSS_MISFIT = 10.0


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


def calibrate(
    camp: Campaign,
    *,
    margin: float = 10.0,
    progress=print,
    time_budget: float | None = None,
) -> CalibrationResult:
    """Calibrate the model on ``camp``.

    Parameters
    ----------
    camp : Campaign
    margin : float
        BIC margin an effect's own term must clear.
    progress : callable or None
        Receives progress lines.
    time_budget : float, optional
        Seconds; the selection ends early with what it has when exceeded
        (said in the result's ``time_budget`` and notes).

    Returns
    -------
    CalibrationResult
    """
    t0 = time.perf_counter()
    deadline = None if time_budget is None else t0 + float(time_budget)
    say = progress or (lambda s: None)
    P = Problem(camp)
    declared = P.fit((), update=False)
    updated = P.fit(())
    say(
        f"declared model: chi2/sample {declared.chi2 / declared.n:.3g}; after the parameter "
        f"update {updated.chi2 / updated.n:.3g} (1 = fits to the noise model)"
    )
    sel = select(P, updated, margin, say, deadline)
    valley: dict | None = None

    def _hop(f: Fit) -> Fit:
        # a nonlinear fit stops in one of the wells of its rugged lateral-tilt valley:
        # restarts along it (:mod:`.valley`)
        nonlocal valley
        f, rec = hop(P, f, say, deadline)
        if rec is not None:
            valley = rec
        return f

    final: Fit = _hop(sel["final"])
    chosen: list[str] = sel["chosen"]
    steps, confounded, notes = sel["steps"], sel["confounded"], list(sel["notes"])
    stopped = sel["stopped"]
    diag_after = residual_diagnostics(P, final)
    excluded = []
    if not is_white(diag_after) and (deadline is None or time.perf_counter() < deadline):
        d = diag_after
        ch = max(("F_ch0", "F_ch1"), key=lambda c: d[c]["spectral_peak_ratio"])
        f0 = d[ch]["spectral_peak_Hz"]
        line = d[ch]["spectral_peak_ratio"] >= PEAK_RATIO and 0 < f0 < 0.45 * camp.load_rate
        drift = any(d[c]["trend_p_value"] <= TREND_P for c in ("F_ch0", "F_ch1"))
        line_basis = None
        if line:
            ln = fit_line_nuisance(P, final, f0)
            # a line also in the pre-latch noise record is pick-up added to the
            # measurement, which the nuisance component models; a line only after latch is
            # of the dynamics (a support mode couples with the joint's modes, which an
            # added oscillation does not represent)
            tol = float(camp.load_rate) / min(len(rd.pre0) for rd in P.runs) + PRE_LINE_HZ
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
            upd_n = P.fit((), start=updated.p)
            sel_n = select(P, upd_n, margin, say, deadline)
            chosen = sel_n["chosen"]
            steps = steps + sel_n["steps"]
            confounded = confounded + [c for c in sel_n["confounded"] if c not in confounded]
            notes += [n for n in sel_n["notes"] if n not in notes]
            stopped = stopped or sel_n["stopped"]
            # the reported parameters and intervals are those with a line of pick-up (in the
            # pre-latch record too) profiled out, as in the selection; not with the drift's
            # post-latch offsets, which remove the pre-latch zero a bias load is measured
            # against (kept, a bias load beside a drift is undetermined: F_z 0.17 +- 550 N
            # on the friction bench campaign). The diagnostics are those of the library
            # model alone, refitted without either.
            start = {**sel_n["final"].p, "ics": sel_n["final"].ics}
            P.nuisance = None
            lib = _hop(P.fit(tuple(chosen), start=start))
            diag_after = residual_diagnostics(P, lib)
            final = lib
            if line_basis is not None:
                P.nuisance = line_basis
                final = _hop(sel_n["final"] if not drift else P.fit(tuple(chosen), start=start))
    white = is_white(diag_after)
    gross = float(np.mean([diag_after[c]["chi2_per_sample"] for c in ("F_ch0", "F_ch1")]))
    withheld = []
    if chosen and gross > GROSS_MISFIT:
        P.nuisance = None
        withheld = list(chosen)
        notes.append(
            f"the residual stays {gross:.0f} times the noise variance with the library's effects "
            f"({', '.join(chosen)}): they are confounded with what the library lacks; none is "
            "claimed"
        )
        confounded.append(
            {
                "effects": withheld + ["unexplained residual"],
                "reason": "the library leaves most of the residual unexplained; its effects "
                "would only absorb part of an effect it does not have",
            }
        )
        chosen = []
        final = P.fit((), start={**updated.p, "ics": updated.ics})
        eb, ea = nrms(P, declared), nrms(P, final)
        if any(ea[c] > eb[c] for c in eb):
            notes.append(
                "with the residual this far from the noise, the parameter update does not lower "
                "the error of every channel: the declared parameters are kept"
            )
            final = declared
        diag_after = residual_diagnostics(P, final)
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
    # which would hide the frequency of what the library lacks: a 23 Hz test-stand mode
    # reported at the joint's 3.9 Hz)
    diag_signature, signature_of = diag_after, "reported model"
    if unexplained and not chosen and final is not declared:
        eb, ea = nrms(P, declared), nrms(P, final)
        pinned = sorted(n for n in at_bounds(P, final) if n.startswith("log_"))
        if pinned:
            # a scale at its bound (0.5x or 2x the estimate) is the update absorbing what
            # the library lacks (a support mode near a joint mode pulled k_theta and
            # c_theta to 0.5x with intervals of +-5 % that missed the truth): not a
            # measurement of the joint
            notes.append(
                "the residual is unexplained and the parameter update drives "
                f"{', '.join(n[4:] for n in pinned)} to the bound of its range (0.5x-2x the "
                "estimate): the declared parameters are kept"
            )
            final = declared
            P.nuisance = None
            signature_of = "updated model (the declared parameters are reported)"
            diag_after = residual_diagnostics(P, final)
        elif any(ea[c] > eb[c] for c in eb):
            # the likelihood weighs every channel (camera included); with a residual the
            # library does not explain, an update that worsens a load channel's error is
            # the model bent to absorb the unexplained part: keep the declared parameters
            notes.append(
                "the residual is unexplained and the parameter update does not lower the "
                f"error of every load channel ({', '.join(c for c in eb if ea[c] > eb[c])}): "
                "the declared parameters are kept"
            )
            final = declared
            P.nuisance = None  # the declared fit has no nuisance component
            signature_of = "updated model (the declared parameters are reported)"
            diag_after = residual_diagnostics(P, final)
    for e in chosen:
        if EFFECTS[e].starts and not withheld:
            final = explore_solutions(P, final, e, updated.p, say)
    forms = {} if withheld else fit_forms(P, final, chosen, say=say, deadline=deadline)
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
    effects = []
    err_final = nrms(P, final)
    for e in chosen:
        _, rows = identified(P, final, e)
        ev_steps = [t for st in steps for t in st if t["effect"] == e]
        own_fit = None if excluded else sel["own_evidence"].get(e, {}).get("_fit")
        if own_fit is None:
            rest = tuple(x for x in chosen if x != e)
            own_fit = P.fit(rest, start={**final.p, "ics": final.ics})
        fr = own_fit
        a = nrms(P, fr)
        own = evidence(fr, final)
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
    P.nuisance = None
    if not is_white(residual_diagnostics(P, updated)) or chosen:
        fits_noise = False
    else:
        fits_noise = True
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
    n_eff = {
        ch: (P.noise[i].sigma if i < 2 else float(P.pose_sigma[i - 2]))
        for i, ch in enumerate(("F_ch0", "F_ch1", "x", "z", "theta"))
    }
    a0, a1 = P.noise
    rec = {
        "campaign": camp.name,
        "runs": [r.id for r in camp.runs],
        "design_groups": [[rd.id for rd in P.runs if rd.group == g] for g in range(P.n_groups)],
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
            "camera_sigma": {"x_m": n_eff["x"], "z_m": n_eff["z"], "theta_rad": n_eff["theta"]},
            "method": "AR(p) per load-cell channel (Yule-Walker, order by AIC, p <= 8) from the "
            "first half of the pre-latch records; prewhitened Gaussian likelihood",
        },
        "error_before": nrms(P, declared),
        "error_after_parameter_update": nrms(P, updated),
        "error_after": err_final,
        "parameters": params,
        "effects": effects,
        "confounded": confounded,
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
            "parameters": discrepancy,
        },
        "model_form": {
            "method": "each kept nonlinear effect refitted with alternative law forms "
            "(uq.calibrate.modelform.FORMS), warm-started from the final fit; a form is kept "
            "unless Vuong's test (squared whitened residuals, long-run variance by a Parzen "
            "window) prefers the best form to it at 5 % (z > 1.96) or a parameter sits at a "
            "bound; the k and c scale intervals reach the kept forms' intervals (per design: "
            "single_form_interval, model_form_interval)",
            "effects": model_form,
        },
        "valley_restarts": {
            "method": "a fit with a nonlinear effect whose load residual stays above the noise "
            "(whitened variance per sample >= 1.12) refitted from starts displaced along the "
            "lateral-tilt valley (log k_x by each step, log k_theta by the valley's slope), the "
            "best kept, repeated while a round lowers chi2 by more than 1 (uq.calibrate.valley)",
            "applied": valley is not None,
            **(valley or {}),
        },
        "profile_likelihood": {
            "method": "a kept sign-ambiguous effect's parameter (the CM shift) held at values "
            "stepping away from the best solution on each side within its sign, every other "
            "parameter refitted from the previous value, until the likelihood ratio reaches "
            f"{LR_REGION:g} (uq.calibrate.profile); the parameter's interval is the hull of "
            "its Wald and profile intervals, each scale's reaches value +- sqrt(threshold - "
            "LR) * se(scale | parameter held) along the path (profile_interval)",
            "effects": {e: P.profiles[e] for e in chosen if e in P.profiles},
        },
        "selection": {
            "criterion": "likelihood ratio of each effect's own term on the refitted nested "
            "pair (prewhitened likelihood, discounted by the residual variance ratio), "
            "delta BIC = -LR + k log n; kept when below -margin and a 95 % interval "
            "excludes the null",
            "margin": margin,
            "n": int(final.n),
            "steps": steps,
        },
        "diagnostics_declared": residual_diagnostics(P, declared),
        "diagnostics_after": diag_after,
        "unexplained": unexplained,
        "fits_to_noise_after_update": fits_noise,
        "nuisance_lines": excluded,
        "withheld_effects": withheld,
        "noise_record_lines": lines_pre,
        "time_budget": {
            "seconds": time_budget,
            "stopped_early": bool(stopped),
            "reason": stopped,
        },
        "spectra": spectra(P, {"declared": declared, "calibrated": final}),
        "lognormal_inputs": None,
        "seconds": time.perf_counter() - t0,
    }
    if stopped:
        notes.append(f"selection ended early: {stopped}; the result holds what was found")
    if fits_noise:
        rec["note"] = (
            "after the parameter update the model fits to the noise level; no effect is added"
        )
    if unexplained:
        if not white:
            rec["signature"] = {**signature(diag_signature), "residual_of": signature_of}
        else:
            ln = lines_pre[0]
            rec["signature"] = {
                "channel": ln["channel"],
                "spectral_peak_Hz": ln["frequency_Hz"],
                "spectral_peak_ratio": ln["ratio"],
                "source": "pre-latch noise record",
            }
    rec = _plain(rec)
    res = CalibrationResult(rec, _series(P, declared, final))
    rec["lognormal_inputs"] = res.lognormals()
    return res
