"""What a run reports about itself: the optimality check's sentence and the stage table.

:func:`check_sentence` says the check's outcome as computed, complete or partial, with
its counts; :func:`stage_table` gives each stage of a run its wall time, share,
evaluations and rate (summary.json ``stages``), :func:`stage_lines` prints it.
"""

from __future__ import annotations

from . import terminal

__all__ = ["STAGES", "check_sentence", "stage_table", "stage_lines"]


def check_sentence(chk: dict) -> str:
    """The optimality check in one sentence, as computed: complete or partial, with counts."""
    o = chk["outcomes"]
    head = f"optimality check: {chk['samples']} scrambled-Sobol designs"
    if not chk["complete"]:
        head += (
            f", PARTIAL: {chk['skipped']} candidate(s) not determined (over the check's limits "
            f"{chk['candidates']['limits']})"
        )
    counts = (
        f"{o['feasible']} shown feasible, {o['infeasible_cheap']} violate a constraint computed "
        f"for every design, {o['ruled_out_by_bound'] + o['ruled_out_by_objective']} cannot beat "
        f"the optimum, {o['infeasible']} at least as good but violating the capture constraints"
    )
    if chk.get("best_x") is None:
        verdict = (
            "no sample is both feasible and at least as good as the optimum"
            if chk["complete"]
            else "no sample determined is both feasible and at least as good as the optimum"
        )
    else:
        verdict = f"best feasible sample {chk['best_objective']:.5g}: {chk.get('verdict', '')}"
    return f"{head}; {counts}; {verdict}"


#: The stages of a run in order: (name, what is counted as one evaluation).
STAGES = (
    ("search", "trials"),
    ("polish", "designs"),
    ("optimality check", "designs"),
    ("robust search", "trials"),
    ("Sobol", "model evaluations"),
    ("Monte Carlo", "model evaluations"),
    ("capture", "designs"),
    ("reports", "pages"),
)


def stage_table(summary: dict, res, t_reports: float | None) -> list[dict]:
    """One row per stage of a run: wall time, share of the run, evaluations and their rate.

    The evaluations are what the stage computed: Optuna trials, polish designs (the
    finite-difference stencils included), check samples, robust-search trials, model
    evaluations of the Sobol and Monte-Carlo steps (samples x designs), designs of the
    capture step, report pages. The rest of the run (loading, the baseline, the
    descriptions, writing files) is the row ``other``.
    """
    t = summary["timings_s"]
    uq_ = summary.get("uq", {})
    pol = res.polish or {}
    n_pol = (pol.get("evaluations") or 0) + sum(
        r.get("evaluations") or 0 for r in pol.get("restarts", [])
    )
    rob = uq_.get("robust_optimum") or {}
    cap = summary.get("capture") or {}
    rows = {
        "search": (t.get("optuna_s"), res.trials),
        "polish": (t.get("polish_s"), n_pol),
        "optimality check": (t.get("check_s"), res.check.get("samples")),
        "robust search": (rob.get("seconds"), (rob.get("search") or {}).get("trials")),
        "Sobol": (
            (uq_.get("sensitivity") or {}).get("seconds"),
            (uq_.get("sensitivity") or {}).get("evaluations"),
        ),
        "Monte Carlo": (
            (uq_.get("robustness") or {}).get("seconds"),
            (uq_.get("robustness") or {}).get("evaluations"),
        ),
        "capture": (cap.get("seconds"), len(cap.get("designs", {})) or None),
        "reports": (t_reports, 6 if t_reports is not None else None),
    }
    total = t["total"]
    out = []
    for name, unit in STAGES:
        sec, n = rows[name]
        if sec is None:
            continue
        out.append(
            {
                "stage": name,
                "seconds": sec,
                "share": sec / total if total > 0 else None,
                "evaluations": n,
                "unit": unit,
                "rate_per_s": n / sec if n and sec > 0 else None,
            }
        )
    rest = total - sum(r["seconds"] for r in out)
    out.append(
        {
            "stage": "other",
            "seconds": rest,
            "share": rest / total if total > 0 else None,
            "evaluations": None,
            "unit": "",
            "rate_per_s": None,
        }
    )
    out.append(
        {
            "stage": "total",
            "seconds": total,
            "share": 1.0,
            "evaluations": None,
            "unit": "",
            "rate_per_s": None,
        }
    )
    return out


def stage_lines(stages: list[dict]) -> list[str]:
    """The stage table for the terminal."""
    rows = [
        [
            r["stage"],
            f"{r['seconds']:.1f}",
            "" if r["share"] is None else f"{100 * r['share']:.0f} %",
            "" if r["evaluations"] is None else f"{r['evaluations']} {r['unit']}",
            "" if r["rate_per_s"] is None else f"{r['rate_per_s']:.3g}/s",
        ]
        for r in stages
    ]
    return terminal.table(["stage", "s", "share", "evaluations", "rate"], rows)
