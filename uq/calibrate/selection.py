"""Forward selection over the effect library, with a backward check.

Rule (each step):

1. The current model is refitted to convergence from its own values with
   the same optimiser and tolerances used for the candidates, so that a
   candidate's gain is never the shared parameters' unfinished fit.
2. A score (Rao) test at the current model prescreens the candidates:
   one whose first-order gain is below ``prescreen`` times what it would
   need (``k log n + margin``) is not fitted (reported with its score).
   Of the others, the ``max_fits`` (2) with the largest scores are
   fitted nested on the current model, started from the
   current model's converged values (its own parameters from the library
   start). Its evidence is the likelihood ratio of its own term,
   ``LR = (chi2_current - chi2_candidate) / s2`` with ``s2 = max(1,
   chi2_candidate / dof)`` (a quasi-likelihood correction: when the model
   does not fit to the noise, gains are discounted by the excess variance),
   and ``delta_bic = -LR + k log n`` with ``k`` the added parameters.
3. A candidate is acceptable when ``delta_bic < -margin``, the 95 %
   interval of one of its parameters excludes the null value (or, where the
   likelihood is far from quadratic, ``delta_bic < -margin - 40``: the
   likelihood ratio rejects the null by itself) and it drives
   no parameter to a bound (that would be bending the model to absorb
   something else); the best is kept. When the runner-up is within 10 %
   and adds nothing once the best is kept, the two are reported as
   confounded.
4. After the forward pass, every kept effect must still carry its own
   evidence in the final model (dropping it and refitting must cost more
   than the margin); effects that do not are removed, with a note.

A candidate that fails numerically is dropped with a note; a time budget
ends the selection early with what it has.
"""

from __future__ import annotations

import time

import numpy as np

from ..progress import step
from . import profile
from .diagnostics import nrms
from .effects import EFFECTS, load_channels, null_value
from .engine import FitProblem as Problem
from .fitresult import Fit
from .significance import ALPHA, chibar_p, robust_test
from .valley import hop

__all__ = [
    "select",
    "evidence",
    "identified",
    "explore_solutions",
    "at_bounds",
    "chibar_p",
    "hold_shapes",
    "robust_test",
    "form_robust",
    "candidates_for",
]

_Z = 1.959963984540054
#: delta BIC beyond the margin at which the likelihood ratio alone rejects the null
_STRONG = 40.0


def identified(
    P: Problem, fit: Fit, effect: str, lr: float | None = None
) -> tuple[bool, list[dict]]:
    """Whether one of ``effect``'s tested parameters excludes its null.

    A parameter whose null lies inside its range: its 95 % interval excludes the null
    (Wald, or the hull with a profile interval). A parameter whose null is a bound of its
    range (a friction level, which cannot be negative), given ``lr`` (the likelihood ratio
    of the effect's own term): the boundary-aware test of :func:`chibar_p` at
    :data:`ALPHA`; its interval is reported, and the estimate sitting at the bound is the
    effect being absent, never a reason to veto it. Shape parameters (``tested=False``)
    are no evidence; one held at its default is reported as held.
    """
    rows, any_sig = [], False
    alt = P.alternatives.get(effect, {})
    for q in EFFECTS[effect].params:
        v, se = fit.value(q.name), fit.se(q.name)
        nv = null_value(q, P.eta)
        lo, hi = v - _Z * se, v + _Z * se
        alt_iv = None
        if q.name in alt:  # two solutions the data cannot tell apart: both reported
            va, sa = alt[q.name][:2]
            # (value, se[, (lo, hi)]): the hull of several other solutions' intervals
            alt_iv = list(alt[q.name][2]) if len(alt[q.name]) > 2 else [va - _Z * sa, va + _Z * sa]
        prof = P.profiles.get(effect)
        wald = [lo, hi]
        if prof is not None and prof["parameter"] == q.name:
            # the profile-likelihood interval (a likelihood far from quadratic): the
            # reported interval is its hull with the Wald interval
            lo, hi = min(lo, prof["interval"][0]), max(hi, prof["interval"][1])
        test = "wald"
        if q.null_on_bound and q.tested and lr is not None:
            test, pv = "chi-bar-squared", chibar_p(lr)
            sig = bool(pv < ALPHA)
        else:
            sig = bool(np.isfinite(se) and se > 0 and (lo > nv or hi < nv))
        if alt_iv is not None:
            sig = sig and (alt_iv[0] > nv or alt_iv[1] < nv)
        any_sig |= sig and q.tested  # a shape parameter (tested=False) is no evidence
        row = {
            "name": q.name,
            "value": v,
            "unit": q.unit,
            "interval": [lo, hi],
            "null": nv,
            "excludes_null": sig,
        }
        if q.tested:
            row["test"] = test
            if test == "chi-bar-squared":
                row["p_value"] = pv
        if q.name in fit.held:
            row["held"] = True
            row["interval"] = [v, v]
            row["note"] = "a shape parameter the data cannot fix: held at its default"
        if prof is not None and prof["parameter"] == q.name:
            row["wald_interval"] = wald
            row["profile_interval"] = list(prof["interval"])
        if alt_iv is not None:
            row["alternative_solution"] = alt[q.name][0]
            row["alternative_interval"] = alt_iv
            row["note"] = (
                "two solutions fit equally well (for the CM shift: its sign, which only the "
                "camera's x carries); both are reported"
            )
        rows.append(row)
    return any_sig, rows


def evidence(small: Fit, big: Fit) -> dict:
    """Likelihood-ratio evidence of the terms ``big`` adds to ``small``."""
    dof = max(1, big.n - big.n_params)
    s2 = max(1.0, big.chi2 / dof)
    lr = max(0.0, small.chi2 - big.chi2) / s2
    k = max(1, big.n_params - small.n_params)
    return {
        "likelihood_ratio": float(lr),
        "added_parameters": int(k),
        "variance_ratio": float(s2),
        "delta_bic": float(-lr + k * np.log(big.n)),
    }


def at_bounds(P: Problem, fit: Fit) -> set[str]:
    """Parameters of ``fit`` within 1e-3 of their range from a bound."""
    out = set()
    for n in fit.names:
        try:
            lo, hi = P.bounds(n)
        except KeyError:
            continue
        v = fit.value(n)
        if min(v - lo, hi - v) < 1e-3 * (hi - lo):
            out.add(n)
    return out


def _newly_at_bounds(P: Problem, current: Fit, cand: Fit) -> list[str]:
    """Parameters the candidate drives to a bound that were inside them before.

    A candidate that needs the scales (or its own parameters) at their bounds
    bends the model to absorb something else: it is not acceptable.
    """
    own = set()
    for e in cand.effects:
        if e not in current.effects:
            # a level at its null bound is the effect absent (the test decides), and a
            # shape parameter at a bound is held at its default (:func:`hold_shapes`)
            own |= {q.name for q in EFFECTS[e].params if q.tested and not q.null_on_bound}
    # the lateral scales (k_x, c_x) sit under their prior and are nuisance here: the load
    # cells see them only through the coupling, and their bound says nothing about the
    # candidate
    watched = {n for n in current.names if P.prior_sigma(n) is None} | own
    return sorted((at_bounds(P, cand) & watched) - at_bounds(P, current))


#: multiples of an effect's alternative start profiled before its fits
PROFILE = (0.125, 0.25, 0.5, 1.0, 2.0)


def _profile_starts(P: Problem, current: Fit, e: str) -> tuple[dict, ...]:
    """Per alternative start of ``e`` (e.g. each sign of a CM shift), the best of a profile.

    The likelihood of a CM shift is far from quadratic and has distant basins
    (a large shift with the scales at their bounds); its fits start from the
    value, among ``PROFILE`` times each alternative start, that gives the
    lowest residual with the other parameters of the current model (one
    variable-projection solve per value).
    """
    out = []
    for alt in EFFECTS[e].starts:
        best, best_s = alt, np.inf
        for m in PROFILE:
            trial = {k: v * m for k, v in alt.items()}
            with np.errstate(all="ignore"):
                r = P.linear_solve({**current.p, **trial}, tuple(current.effects) + (e,))
            ssq = float(r @ r)
            if np.isfinite(ssq) and ssq < best_s:
                best, best_s = trial, ssq
        out.append(best)
    return tuple(out)


def _half_space(e: str, alt: dict) -> dict[str, tuple[float, float]]:
    """Bounds keeping the sign of ``alt``'s values (for an effect with alternative starts)."""
    out = {}
    for q in EFFECTS[e].params:
        v = alt.get(q.name)
        if v is None or not EFFECTS[e].starts:
            continue
        lo, hi = q.bounds
        out[q.name] = (max(lo, 0.0), hi) if v > 0 else (lo, min(hi, 0.0))
    return out


def _start(fit: Fit) -> dict:
    return fit.start()


def _safe_fit(P, effects, start, notes, say, hold=None):
    try:
        with np.errstate(all="ignore"):
            f = P.fit(effects, start, hold=hold)
        if not np.isfinite(f.chi2):
            raise FloatingPointError("non-finite likelihood")
        return f
    except (np.linalg.LinAlgError, FloatingPointError, ValueError, ZeroDivisionError) as e:
        msg = (
            f"{' + '.join(effects)}: the fit failed numerically ({type(e).__name__}: {e}); dropped"
        )
        notes.append(msg)
        say(f"  note: {msg}")
        return None


def form_robust(
    P: Problem, current: Fit, cand: Fit, margin: float, notes: list, say
) -> tuple[bool, list[dict]]:
    """Whether ``cand``'s gain over ``current`` holds under the other law forms of the
    nonlinear effects ``current`` keeps (:data:`.modelform.FORMS`).

    Both models are refitted with each alternative form (from their own solutions); the
    candidate must still clear the margin under every form that fits. With no kept
    nonlinear effect, or only ones sharing the candidate's own forms (friction on the
    other DoF), nothing to check.
    """
    from .modelform import FORMS  # modelform reads this module's at_bounds

    new = [e for e in cand.effects if e not in current.effects]
    own = {id(FORMS[e]) for e in new if e in FORMS}  # the candidate's own law: its forms
    groups = {id(FORMS[e]): FORMS[e] for e in current.effects if e in FORMS}
    groups = {k: v for k, v in groups.items() if k not in own}
    rec: list[dict] = []
    for forms in groups.values():
        for form in forms:
            P.law_form, P.form_params = dict(form.fixed), tuple(form.params)
            try:
                small = _safe_fit(P, current.effects, current.start(), notes, say)
                big = _safe_fit(P, cand.effects, cand.start(), notes, say)
            finally:
                P.law_form, P.form_params = {}, ()
            if small is None or big is None:
                continue
            rec.append({"form": form.name, "delta_bic": evidence(small, big)["delta_bic"]})
    held = {
        n: v
        for n, v in current.held.items()
        if n not in {q.name for e in new for q in EFFECTS[e].params}
    }
    if held and groups:
        # the kept effects' held shapes free: the law with the peak the data could not fix
        # is another form of it too
        free = {"held": {}}
        small = _safe_fit(P, current.effects, {**current.start(), **free}, notes, say)
        big = _safe_fit(P, cand.effects, {**cand.start(), **free}, notes, say)
        if small is not None and big is not None:
            rec.append(
                {
                    "form": "shapes free: " + ", ".join(sorted(held)),
                    "delta_bic": evidence(small, big)["delta_bic"],
                }
            )
    return all(r["delta_bic"] < -margin for r in rec), rec


def hold_shapes(P: Problem, fit: Fit, effect: str, notes: list, say) -> Fit:
    """``fit`` refitted with the shape parameters of ``effect`` the data cannot fix held.

    A shape parameter (``tested=False``: a friction peak's height and velocity scale)
    the data cannot fix (no finite standard error, or a 95 % interval as wide as its whole
    range) is held at its default (:attr:`.effects.Param.held_value`) and the model
    refitted; a shape held at its null (a peak of height 0) voids the others, which are
    then held too. A shape the data fix at a bound of its range stays there. The effect
    stays a candidate either way: a shape is never a reason to drop it.
    """
    shapes = [q for q in EFFECTS[effect].params if q.shape]
    held = dict(fit.held)

    def unfixed(q) -> bool:
        # no finite standard error, or a 95 % interval as wide as the whole range
        se = fit.se(q.name)
        lo, hi = q.bounds
        return not np.isfinite(se) or 2 * _Z * se > hi - lo

    for _ in shapes:
        new = [q for q in shapes if q.name not in held and q.name in fit.names and unfixed(q)]
        if not new:
            break
        held.update({q.name: q.held_value for q in new})
        if any(q.held_value == null_value(q, P.eta) for q in new):
            held.update({q.name: q.held_value for q in shapes if q.name not in held})
        f2 = _safe_fit(P, fit.effects, fit.start(), notes, say, hold=held)
        if f2 is None:
            break
        fit = f2
    return fit


def candidates_for(P: Problem, exclude=()) -> tuple[list[str], list[dict], list[str]]:
    """Library candidates this campaign can test (less ``exclude``), confounded pairs
    and notes."""
    cands = [e for e in EFFECTS if e not in set(exclude)]
    confounded, notes = [], []
    # frequency spread within design groups (the damping scales are per design)
    spans = []
    for g in range(P.n_groups):
        fn = np.array([rd.f_n() for rd in P.runs if rd.group == g])
        spans.append(max(fn[:, j].max() / fn[:, j].min() for j in (1, 2)))
    if max(spans) < 1.25 and "frequency_dependent_loss" in cands:
        cands.remove("frequency_dependent_loss")
        confounded.append(
            {
                "effects": ["frequency_dependent_loss", "damping re-identification"],
                "reason": "the runs of each design ring at nearly one frequency per DoF "
                f"(spread x{max(spans):.2f}); a frequency-dependent loss factor cannot be told "
                "apart from a damping scale. Add runs with other masses to test it.",
            }
        )
    return cands, confounded, notes


def select(
    P: Problem,
    current: Fit,
    margin: float,
    say,
    deadline: float | None = None,
    *,
    keep: tuple[str, ...] = (),
    keep_start: dict | None = None,
    exclude: tuple[str, ...] = (),
) -> dict:
    """Forward selection from ``current`` (the parameter-updated model).

    ``keep``: effects an earlier selection kept, in the model from the start (a later
    stage may add to them; the backward check may remove one, which is then a
    ``decisions`` entry with its numbers), fitted from ``keep_start`` (the earlier
    selection's solution) where given. ``exclude``: effects not to consider.
    """
    cands, confounded, notes = candidates_for(P, exclude)
    chosen: list[str] = []
    decisions: list[dict] = []
    if keep:
        fk = _safe_fit(P, tuple(keep), keep_start or _start(current), notes, say)
        if fk is not None:
            current, chosen = fk, list(keep)
            cands = [c for c in cands if c not in keep]
        else:
            decisions.append(
                {
                    "stage": "selection",
                    "rule": "refit failed",
                    "effects_removed": list(keep),
                    "numbers": {},
                    "text": f"the model with {' + '.join(keep)} failed to refit numerically; "
                    "the selection starts again from the parameter update",
                }
            )
    steps: list[list[dict]] = []
    valley: list[dict] = []  # restarts along the lateral-tilt valley after each nonlinear
    stopped = None
    while cands:
        if deadline is not None and time.perf_counter() > deadline:
            stopped = f"time budget reached before step {len(steps) + 1}"
            break
        # 1. the current model to convergence, from its own values
        re = _safe_fit(P, tuple(chosen), _start(current), notes, say)
        if re is not None and re.chi2 <= current.chi2:
            current = re
        trials = []
        scores = {}
        warm: dict[str, dict] = {}
        starts: dict[str, tuple[dict, ...]] = {}
        dof = max(1, current.n - current.n_params)
        s2 = max(1.0, current.chi2 / dof)
        for e in list(cands):
            try:
                scores[e] = P.score(current, e)
                # the score is local: effects far from linear in their parameter (the CM
                # shift) are also tried at their alternative starts (one evaluation each)
                # (a short fit from each, as its benefit may need the scales to move too)
                if EFFECTS[e].linear:
                    starts[e] = _profile_starts(P, current, e)
                    for alt in starts[e]:
                        with np.errstate(all="ignore"):
                            fq = P.fit(tuple(chosen + [e]), {**current.p, **alt}, max_nfev=6)
                        gain = (current.chi2 - fq.chi2) / s2
                        if np.isfinite(gain) and gain > scores[e]:
                            scores[e] = gain
                            warm[e] = fq.p
            except (np.linalg.LinAlgError, FloatingPointError, ValueError):
                scores[e] = np.inf
        # the score test ranks the candidates (the order they are fitted in); every
        # candidate is fitted, none is dropped on its score
        ranked = sorted(cands, key=lambda e: -scores[e])
        for i_e, e in enumerate(ranked):
            step(
                say,
                "",
                task=f"calibration step {len(steps) + 1}",
                done=i_e,
                total=len(ranked),
                emit=False,
            )
            tc = time.perf_counter()
            if deadline is not None and time.perf_counter() > deadline:
                stopped = f"time budget reached during step {len(steps) + 1}"
                trials.append(
                    {
                        "effect": e,
                        "score_statistic": scores[e],
                        "likelihood_ratio": None,
                        "delta_bic": None,
                        "identified": False,
                        "fitted": False,
                        "reason": "time budget",
                        "parameters": [],
                        "seconds": 0.0,
                    }
                )
                continue
            f = None
            sols = []
            alts = starts.get(e, EFFECTS[e].starts)
            for alt in alts + ((warm[e],) if e in warm else ()) or ({},):
                # an alternative start of a sign-ambiguous parameter keeps its sign, so each
                # sign's best solution is found (and the two compared) instead of both
                # starts falling into one basin
                P.search_bounds = _half_space(e, alt) if alt in alts else {}
                try:
                    fa = _safe_fit(P, tuple(chosen + [e]), {**_start(current), **alt}, notes, say)
                finally:
                    P.search_bounds = {}
                if fa is not None:
                    sols.append(fa)
                if fa is not None and (f is None or fa.chi2 < f.chi2):
                    f = fa
            # a second solution the data cannot reject (e.g. the other sign of a CM shift)
            P.alternatives.pop(e, None)
            P.alternative_scales.pop(e, None)
            if f is not None:
                for fa in sols:
                    q = EFFECTS[e].params[0].name
                    # another solution whose 95 % interval does not overlap the best's
                    far = abs(fa.value(q) - f.value(q)) > _Z * (f.se(q) + fa.se(q)) + 1e-12
                    if far and (fa.chi2 - f.chi2) / max(1.0, f.chi2 / f.n) < 4.0:
                        P.alternatives[e] = {
                            p.name: (fa.value(p.name), fa.se(p.name)) for p in EFFECTS[e].params
                        }
                        # the scales of that solution too: their intervals cover both
                        P.alternative_scales[e] = {
                            n: (fa.value(n), fa.se(n)) for n in fa.names if n.startswith("log_")
                        }
            if f is None:
                cands.remove(e)
                continue
            f = hold_shapes(P, f, e, notes, say)
            ev = evidence(current, f)
            ok, rows = identified(P, f, e, ev["likelihood_ratio"])
            if not ok and ev["delta_bic"] < -margin - _STRONG:
                # the Wald interval is a poor guide when the likelihood is far from
                # quadratic (e.g. a small CM shift, even in its sign): an overwhelming
                # likelihood ratio rejects the null by itself (profile likelihood)
                ok = True
                ev["null_rejected_by"] = "likelihood ratio"
            bent = _newly_at_bounds(P, current, f)
            if bent:
                ok = False
                ev["at_bounds"] = bent
            if ok and ev["delta_bic"] < -margin:
                robust, rz, vr = robust_test(P, f, e)
                k = ev["added_parameters"]
                ev["sandwich_z"] = rz
                ev["sandwich_variance_ratio"] = vr
                ev["delta_bic_sandwich"] = float(-ev["likelihood_ratio"] / vr + k * np.log(f.n))
                need = -margin - (_STRONG if ev.get("null_rejected_by") else 0.0)
                # an effect identified by its likelihood ratio alone (far from quadratic)
                # is not held to the sandwich's Wald z, only to its adjusted ratio
                if not (robust or ev.get("null_rejected_by")) or not (
                    ev["delta_bic_sandwich"] < need
                ):
                    ok = False
                    ev["rejected_by"] = "sandwich"
            if ok:
                # a claimed effect lowers the raw misfit of the load it acts on: a gain
                # of the whitened likelihood alone (the high-frequency content of a
                # friction step) that leaves that load's error higher is not one
                ea, eb = nrms(P, f), nrms(P, current)
                chans = load_channels(e)
                ev["error_change"] = {c: ea[c] - eb[c] for c in chans}
                if not sum(ea[c] for c in chans) < sum(eb[c] for c in chans):
                    ok = False
                    ev["rejected_by"] = "load error"
            trials.append(
                {
                    "effect": e,
                    **ev,
                    "score_statistic": scores[e],
                    "identified": ok,
                    "fitted": True,
                    "held": dict(f.held),
                    "parameters": rows,
                    "seconds": time.perf_counter() - tc,
                    "_fit": f,
                }
            )
        n = len(steps) + 1
        m = len(ranked)
        step(say, "", task=f"calibration step {n}", done=m, total=m, emit=False)
        steps.append([{k: v for k, v in t.items() if k != "_fit"} for t in trials])
        if trials:
            say(
                f"  step {len(steps)}: "
                + ", ".join(
                    (
                        f"{t['effect']} not fitted ({t.get('reason')})"
                        if not t["fitted"]
                        else f"{t['effect']} dBIC {t['delta_bic']:.1f} [{t['seconds']:.1f} s]"
                        + (
                            ""
                            if t["identified"]
                            else (
                                " (not identified under the residual's spectrum)"
                                if t.get("rejected_by") == "sandwich"
                                else (
                                    " (does not lower the error of its load)"
                                    if t.get("rejected_by") == "load error"
                                    else " (not identified)"
                                )
                            )
                        )
                        + (f" (held {', '.join(t['held'])})" if t.get("held") else "")
                    )
                    for t in trials
                )
            )
        good = sorted(
            [t for t in trials if t["fitted"] and t["delta_bic"] < -margin and t["identified"]],
            key=lambda t: t["delta_bic"],
        )
        # the evidence must not rest on the law form of an effect already kept
        # (:func:`form_robust`): a candidate whose gain vanishes under another form the
        # data do not reject only absorbs that effect's law
        while good and not stopped:
            rob, rec = form_robust(P, current, good[0]["_fit"], margin, notes, say)
            if rob:
                break
            t = good.pop(0)
            t["identified"] = False
            t["rejected_by"] = "law form"
            t["law_forms"] = rec
            steps[-1] = [{k: v for k, v in x.items() if k != "_fit"} for x in trials]
            say(
                f"  {t['effect']}: its gain rests on the law form of "
                f"{', '.join(e for e in current.effects if not EFFECTS[e].linear)} "
                f"(dBIC {max(r['delta_bic'] for r in rec):.1f} under another form): not kept"
            )
        if not good or stopped:
            break
        best = good[0]
        if len(good) > 1 and abs(good[1]["delta_bic"] - best["delta_bic"]) < 0.1 * abs(
            best["delta_bic"]
        ):
            second = good[1]["effect"]
            f2 = _safe_fit(
                P, tuple(chosen + [best["effect"], second]), _start(best["_fit"]), notes, say
            )
            ok2 = f2 is not None and identified(P, f2, second)[0]
            if f2 is None or not (evidence(best["_fit"], f2)["delta_bic"] < -margin and ok2):
                confounded.append(
                    {
                        "effects": [best["effect"], second],
                        "reason": "both lower BIC by nearly the same amount and neither adds to "
                        "the other; this campaign cannot tell them apart",
                        "delta_bic": [best["delta_bic"], good[1]["delta_bic"]],
                    }
                )
                break
        chosen.append(best["effect"])
        current = best["_fit"]
        cands.remove(best["effect"])
        say(f"  kept {best['effect']} (dBIC {best['delta_bic']:.1f})")
        if not EFFECTS[best["effect"]].linear:
            # a nonlinear fit stops in one of the wells of the rugged lateral-tilt valley
            # (:mod:`.valley`): leave it before the next candidates are judged against it,
            # or they gain likelihood by moving the model out of the well (a CM shift of
            # 3 700 BIC units beside friction that has none)
            hopped, rec = hop(P, current, say, deadline)
            if rec is not None:
                valley.append({"after": best["effect"], **rec})
            if rec is not None and hopped.chi2 < current.chi2:
                current = hopped
    # backward check: each kept effect must carry its own evidence in the final model
    own: dict[str, dict] = {}
    changed = True
    while changed and chosen:
        changed = False
        for e in list(chosen):
            if deadline is not None and time.perf_counter() > deadline:
                stopped = stopped or "time budget reached during the backward check"
                break
            rest = tuple(x for x in chosen if x != e)
            fr = _safe_fit(P, rest, _start(current), notes, say)
            if fr is None:
                continue
            ev = evidence(fr, current)
            own[e] = {**ev, "_fit": fr}
            if not ev["delta_bic"] < -margin:
                msg = (
                    f"{e} removed: in the final model its own term carries dBIC "
                    f"{ev['delta_bic']:.1f} (margin {margin})"
                )
                notes.append(msg)
                say(f"  {msg}")
                decisions.append(
                    {
                        "stage": "selection",
                        "rule": "backward check",
                        "effects_removed": [e],
                        "numbers": {"delta_bic_own_term": ev["delta_bic"], "margin": margin},
                        "text": msg,
                    }
                )
                chosen.remove(e)
                current = fr
                own.clear()
                changed = True
                break
    if current is not None and not current.converged:
        msg = (
            f"the final fit ({' + '.join(current.effects) or 'declared model'}) did not "
            f"converge (Levenberg-Marquardt stop: {current.stop}); its values and chi2 are "
            "those of its last step"
        )
        notes.append(msg)
        say(f"  note: {msg}")
    return {
        "final": current,
        "chosen": chosen,
        "steps": steps,
        "confounded": confounded,
        "notes": notes,
        "stopped": stopped,
        "own_evidence": own,
        "decisions": decisions,
        "valley": valley,
    }


#: likelihood-ratio threshold (chi2, one parameter) of the solutions an interval must cover
LR_REGION = 4.0


#: multiples of an effect's alternative start from which :func:`explore_solutions` refits
EXPLORE = (0.5, 1.0)


def explore_solutions(P: Problem, fit: Fit, effect: str, base: dict | None = None, say=None) -> Fit:
    """Local optima of ``fit`` along ``effect``'s ambiguous parameter; intervals cover them.

    The likelihood of a small CM shift has several basins a few chi2 units apart
    (measured on the independent generator at 3x: the true shift, a shift near zero
    with a larger lateral amplitude and a k_x that makes up the coupled frequency, the
    other sign), each with a narrow local interval. The model is refitted from
    ``EXPLORE`` times each of the effect's alternative starts, each sign in its half
    space, the other parameters from the fit's own values and from ``base`` (the
    parameter-updated model without effects: from the fit's own scales some fits fall
    back into its basin, from the updated model's others). The best solution becomes
    the fit. Every other solution whose likelihood ratio to it is below
    :data:`LR_REGION` (about the 95 % point of chi2_1: the data do not reject it)
    and that lies outside the best's interval is reported: the effect parameter's
    ``alternative_interval`` is the hull of their 95 % intervals, and the scale
    intervals reach theirs (``record.scale_entries``). The best solution's profile
    likelihood along the parameter (:func:`.profile.trace`) adds the solutions between
    the basins: the parameter's reported interval is the hull of its Wald and
    profile-likelihood intervals, and each scale's reaches its profile region.
    """
    starts = [{k: v * m for k, v in alt.items()} for alt in EFFECTS[effect].starts for m in EXPLORE]
    bases = [fit.p] if base is None else [fit.p, {**fit.p, **base}]
    if not starts or not all(EFFECTS[e].linear for e in fit.effects):
        return fit
    sols = [fit]
    for st, b in ((st, b) for st in starts for b in bases):
        P.search_bounds = _half_space(effect, st)
        try:
            with np.errstate(all="ignore"):
                f = P.fit(fit.effects, {**b, **st})
        except (np.linalg.LinAlgError, FloatingPointError, ValueError, ZeroDivisionError):
            f = None
        finally:
            P.search_bounds = {}
        if f is not None and np.isfinite(f.chi2):
            sols.append(f)
    best = min(sols, key=lambda f: f.chi2)
    # the profile likelihood along the effect's parameter from the best solution: the
    # solutions the refits above do not reach (they fall back into a basin) but the data
    # do not reject (:mod:`.profile`)
    P.profiles.pop(effect, None)
    P.profile_scales.pop(effect, None)
    traced, prof, region = profile.trace(P, best, effect, LR_REGION)
    if traced is not best:
        sols.append(traced)
        best = traced
    P.profiles[effect], P.profile_scales[effect] = prof, region
    if say:
        lo, hi = prof["interval"]
        say(
            f"  {effect}: profile likelihood of {prof['parameter']} over {len(prof['path'])} "
            f"held values: [{lo:.4g}, {hi:.4g}] at a likelihood ratio of {LR_REGION:g}"
        )
    q = EFFECTS[effect].params[0].name
    s2 = max(1.0, best.chi2 / max(1, best.n - best.n_params))
    vb, sb = best.value(q), best.se(q)
    others = [
        f
        for f in sols
        if (f.chi2 - best.chi2) / s2 < LR_REGION and abs(f.value(q) - vb) > _Z * sb + 1e-12
    ]
    P.alternatives.pop(effect, None)
    P.alternative_scales.pop(effect, None)
    if others:
        runner = min(others, key=lambda f: f.chi2)
        P.alternatives[effect] = {}
        for p in EFFECTS[effect].params:
            lo = min(f.value(p.name) - _Z * f.se(p.name) for f in others)
            hi = max(f.value(p.name) + _Z * f.se(p.name) for f in others)
            P.alternatives[effect][p.name] = (
                runner.value(p.name),
                runner.se(p.name),
                (lo, hi),
            )
        P.alternative_scales[effect] = [
            {n: (f.value(n), f.se(n)) for n in f.names if n.startswith("log_")} for f in others
        ]
        if say:
            say(
                f"  {effect}: {len(others)} other solution(s) within a likelihood ratio of "
                f"{LR_REGION:g} ({q} {', '.join(f'{f.value(q):.4g}' for f in others)}); "
                "the intervals cover them"
            )
    return best
