"""The optimisation problem of a study, evaluated for many designs at once.

Objective (Eq. 21): the peak normalised axial force F^_z = max|F_z| / v_i and
torque T^_y = max|T_y| / v_i after latch, each divided by the baseline
design's value, combined as the study says (weighted mean or minimax), or
both kept (Pareto). With ``objective.contact.weight`` w > 0 each term is
``(1 - w)`` x that + ``w`` x the contact phase's initial peak (Table 3's
F^_zi, T^_yi, :meth:`Problem.contact_loads`) over the baseline's.

Constraints, each written ``g <= 0`` and normalised by its limit:

=============  ===============================================================
``f_min``      lowest natural frequency >= min (attitude-loop separation)
``f_max``      highest of the ``max_modes`` lowest frequencies <= max (Sec. 3)
``lateral``    computed tolerance >= approach lateral budget (``mode: computed``)
``angular``    computed tolerance >= approach angular budget (``mode: computed``)
``axial``      peak axial deflection <= allowed stroke
``annulus``    ring width (d_e - d_i) / 2 >= study minimum
``peak_F_z``   peak |F_z| after latch <= allowable [N] (optional, ``peak_load``)
``peak_T_y``   peak |T_y| after latch <= allowable [N m] (optional)
``t_10_F_z``   settling time t_10 of F_z <= limit [s] (optional, ``settling_time``)
``t_10_T_y``   settling time t_10 of T_y <= limit [s] (optional)
=============  ===============================================================

The optional ones are constraints of the problem only when the study sets
them (appended to :data:`CONSTRAINTS` in this order).

Computed misalignment constraints (default): the design's misalignment
tolerance is the largest centred rectangle ``|x| <= s a, |theta| <= s b``
with the aspect of the GNC approach budget ``(a, b)`` inside its computed
capture region (:func:`model.misalignment_tolerance`: contact phase with the
joint's own stiffness and Eq. 8 damping, the study's chaser, interface and
nominal closing speed), so ``g_lateral = (a - s a) / a = 1 - s`` and
``g_angular = (b - s b) / b = 1 - s``: both equal, because lateral offset and
tilt occur together and the whole budget rectangle must be captured.

Cost (about 1 s per design on the shared 2-core machine): the tolerance is
computed only for designs that are otherwise feasible (all other g <= 0) and
whose objective beats the running incumbent (the best objective of a fully
feasible design so far; in batches of <= 64 designs, every design within 5 %
of it, feasible otherwise or not, so that the polish's finite-difference
stencils and line searches see finite values) -- no
other design can become the answer; it is memoised on the design rounded to
1e-3 of the parameter ranges (the polish's finite differences and short line
search steps reuse it; k changes by well under 1 % within such a cell, while
the tolerance's own bisection resolution is 2.3 % of the budget).
Designs skipped get ``NaN`` (not computed), i.e. are not counted as feasible
(the optimality check's feasible count therefore counts only designs that could beat the incumbent).
:meth:`Problem.describe` always computes it. In ``objective.mode: pareto``
there is no scalar incumbent: every otherwise-feasible design gets it.

``mode: static`` keeps the old sums (approach budget + peak post-latch
deflection <= the stated Sec. 5.1 envelope) under the names
``lateral_static`` / ``angular_static``, for comparison.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

import model
from model.design import PARAMETERS
from uq.inputs import Overrides

from .calfile import load_calibration
from .errors import StudyError
from .fields import DESIGN_UNITS
from .outputs import (
    CONSTRAINT_VALUES,
    CONSTRAINTS,
    DESIGN_COLUMNS,
    OPTIONAL_CONSTRAINTS,
    OUTPUT_UNITS,
    OUTPUTS,
    SOBOL_OUTPUTS,
    STATIC_CONSTRAINTS,
    design_display,
)
from .search import SearchSettings, Space
from .study import Study

__all__ = [
    "Problem",
    "Evaluation",
    "Overrides",
    "CONSTRAINTS",
    "STATIC_CONSTRAINTS",
    "OPTIONAL_CONSTRAINTS",
    "OUTPUTS",
    "SOBOL_OUTPUTS",
    "OUTPUT_UNITS",
    "CONSTRAINT_VALUES",
    "DESIGN_COLUMNS",
    "design_display",
]

#: Batches up to this many designs (search batches, the polish's finite-difference
#: stencils) compute the tolerance of otherwise-feasible designs within
#: :data:`INCUMBENT_MARGIN` of the incumbent; larger ones (the optimality check's
#: chunks) only of designs strictly better than it.
SMALL_BATCH = 64
INCUMBENT_MARGIN = 0.05
#: The tolerance is memoised on the design rounded to this many decimals of each
#: parameter's range (cells of 0.1 %: k changes by well under 1 % inside one, against
#: the tolerance's own bisection resolution of 2.3 % of the budget).
TOL_DECIMALS = 3
#: Mini-batch of the bulk evaluation's tolerance computations (best objective first).
BULK_STEP = 8
#: With ``objective.contact.weight`` > 0: the contact part is computed, per bulk
#: evaluation (a chunk of the optimality check), for this many otherwise-feasible
#: designs with the lowest lower bound ``(1 - w)`` x post-latch <= the incumbent.
#: 64 (8 before the exact free flight of the contact kernel): the SROC contact loads
#: cost 1.5 ms of CPU a design against 10 ms before, so 64 cost what 8 did.
BULK_CONTACT = 64
#: Approach cases of the contact part of the objective (``objective.contact``), as
#: fractions of the approach budget (lateral, tilt): the budget rectangle's corners
#: with the tip offset and the tilt on the same and on opposite sides. Mirror
#: symmetry (zero nominal lateral velocity and tilt rate) gives the other two
#: corners the same loads.
CONTACT_CASES = ((1.0, 1.0), (1.0, -1.0))


@dataclass(frozen=True)
class Evaluation:
    """Objective and constraints of N designs.

    Attributes
    ----------
    x : (N, 6) designs, SI.
    objective : (N,) scalar objective (inf where the design cannot be evaluated).
    objectives : (N, 2) normalised F^_z and T^_y (each over the baseline).
    constraints : (N, 6) g values in :data:`CONSTRAINTS` order, feasible when <= 0.
    result : TransientResult or None (rows of the evaluable designs only).
    valid : (N,) bool, designs the model could evaluate (d_i < d_e).
    tolerance : (N, 3) computed misalignment tolerance (scale, lateral [m], tilt [rad]),
        NaN where it was not computed; None in ``mode: static`` or under overrides.
    """

    x: np.ndarray
    objective: np.ndarray
    objectives: np.ndarray
    constraints: np.ndarray
    result: model.TransientResult | None
    valid: np.ndarray
    tolerance: np.ndarray | None = None

    @property
    def feasible(self) -> np.ndarray:
        return self.valid & np.all(self.constraints <= 0.0, axis=1)

    @property
    def violation(self) -> np.ndarray:
        """Sum of positive constraint values (0 when feasible)."""
        return np.where(self.valid, np.clip(self.constraints, 0, None).sum(axis=1), np.inf)


def _shift_cm(mass: model.MassProperties, dz: float) -> model.MassProperties:
    """``mass`` with its CM moved by ``dz`` along the joint axis (inertia about the CM kept)."""
    if dz == 0.0:
        return mass
    return dataclasses.replace(mass, cm=np.asarray(mass.cm, float) + np.array([0.0, 0.0, dz]))


class Problem:
    """Vectorised objective and constraints of a study.

    Satisfies the search engine's :class:`~optimise.search.SearchProblem`
    (``space``, ``settings``, ``constraint_names``, ``evaluate``) and gives the
    UQ layer its model function (:meth:`outputs`).
    """

    def __init__(self, study: Study):
        self.study = study
        s, c = study.search, study.constraints
        m = c.misalignment
        self.computed = m.mode == "computed"
        base = CONSTRAINTS if self.computed else STATIC_CONSTRAINTS
        self.limits = {
            name: getattr(getattr(c, sec), load)
            for name, (sec, load) in OPTIONAL_CONSTRAINTS.items()
            if getattr(getattr(c, sec), load) is not None
        }
        self.constraint_names = base + tuple(self.limits)
        self.interface = study.interface.build()
        self.thrust = study.interface.thrust
        self.approach = study.approach_nominal()
        self.incumbent = np.inf
        self._tol_cache: dict[bytes, tuple[float, float, float]] = {}
        self.tolerance_evaluations = 0
        self.tolerance_seconds = 0.0
        self.contact = study.objective.contact
        self.contact_weight = float(self.contact.weight)
        self._contact_cache: dict[bytes, np.ndarray] = {}
        self.contact_evaluations = 0
        self.contact_seconds = 0.0
        self.contact_bulk_candidates = 0
        self.contact_bulk_skipped = 0
        self.settings = SearchSettings(
            name=study.name,
            trials=s.trials,
            batch=s.batch,
            seed=s.seed,
            sampler=s.sampler,
            polish=s.polish,
            check_samples=s.check_samples,
            multi_objective=study.objective.mode == "pareto",
            initial_points=(tuple(study.baseline().to_array()),) if s.initial_point else (),
        )
        self.mass = study.chaser.mass_properties()
        self.conditions = study.docking.conditions()
        self.loss = study.model.loss_factor.build()
        self.fidelity = study.model.fidelity
        self.calibration = None
        #: CM shift along z (m) a calibration identified (``cm_offset_coupling.delta_cm_z``)
        self.cm_shift = 0.0
        if study.model.calibration is not None:
            self._apply_calibration()
        self.lo, self.hi = study.bounds()
        self._span = np.where(self.hi > self.lo, self.hi - self.lo, 1.0)
        self.space = Space(self.lo, self.hi, c.annulus_min_width)
        base = self._simulate(study.baseline().to_array()[None, :], extrapolate=True)
        self.ref = np.array([base[0].normalised_peak("F_z"), base[0].normalised_peak("T_y")])
        if not np.all(np.isfinite(self.ref) & (self.ref > 0)):
            raise StudyError(
                study.source,
                "docking",
                ...,
                f"the baseline design has zero or non-finite normalised loads ({self.ref}); "
                "the docking conditions must give a non-zero contact velocity",
            )
        self.ref_contact = np.ones(2)
        if self.contact_weight > 0:
            self.ref_contact = self.contact_loads(
                study.baseline().to_array()[None, :], extrapolate=True
            )[0]
            if not np.all(np.isfinite(self.ref_contact) & (self.ref_contact > 0)):
                raise StudyError(
                    study.source,
                    "objective.contact.weight",
                    self.contact_weight,
                    f"the baseline design has zero or non-finite contact-phase loads "
                    f"({self.ref_contact}) over the approach cases: the probe must reach the "
                    "drogue (docking.velocity[2] > 0 toward the target and the interface "
                    "geometry); set the weight to 0 to leave contact loads out",
                )

    def _apply_calibration(self) -> None:
        """Use a calibration: k and c factors and the effects the linear model can represent."""
        cal = load_calibration(self.study.model.calibration, self.study.source)
        self.calibration = cal
        eff = cal.effects
        if "frequency_dependent_loss" in eff:
            self.loss = model.LossFactor(
                frequency_dependent=True,
                eta_1=self.loss.eta,
                eta_2=eff["frequency_dependent_loss"]["eta_10"],
            )
        if "cm_offset_coupling" in eff and eff["cm_offset_coupling"]["kappa"] >= 0.5:
            self.fidelity = "rigid-body"
            self.cm_shift = float(eff["cm_offset_coupling"].get("delta_cm_z", 0.0))
            self.mass = _shift_cm(self.mass, self.cm_shift)
        if "bias_load" in eff:
            c = self.conditions
            self.conditions = model.Conditions(
                velocity=c.velocity,
                displacement=c.displacement,
                force=np.asarray(c.force) + [0.0, 0.0, eff["bias_load"]["F_z"]],
                torque=np.asarray(c.torque) + [0.0, eff["bias_load"]["T_y"], 0.0],
            )

    def _simulate(
        self, x: np.ndarray, extrapolate: bool | None = None, overrides: Overrides | None = None
    ) -> model.TransientResult:
        ex = self.study.model.extrapolate if extrapolate is None else extrapolate
        o = overrides or Overrides()
        k = model.stiffness(x, extrapolate=ex)
        mass = self.mass if o.mass is None else _shift_cm(o.mass, self.cm_shift)
        c = None
        if o.k_factor is not None:
            k = model.Stiffness.from_array(k.as_array() * o.k_factor, k.extrapolated)
        if o.loss_factor is not None:  # Eq. 8 with a per-sample constant eta
            m6 = np.atleast_2d(mass.modal_masses())
            c = np.asarray(o.loss_factor, float)[:, None] * np.sqrt(k.as_array() * m6)
        if self.calibration is not None:
            k = model.Stiffness.from_array(k.as_array() * self.calibration.k_factor, k.extrapolated)
            if c is None:
                c = model.damping(k.as_array(), np.atleast_2d(mass.modal_masses()), self.loss)
            c = c * self.calibration.c_factor
        return model.simulate(
            k,
            mass,
            self.conditions if o.conditions is None else o.conditions,
            fidelity=self.fidelity,
            dofs=self.study.model.dofs,
            loss_factor=self.loss,
            damping_coefficients=c,
        )

    def contact_loads(self, x, extrapolate: bool = True) -> np.ndarray:
        """Contact-phase Eq. 21 loads of designs (N, 6): (N, 2) F^_z [N s/m], T^_y [N m s/m].

        The mean over :data:`CONTACT_CASES` (the approach budget's boundary, at the
        nominal closing speed) of the normalised initial peak (Table 3's F^_zi,
        T^_yi: first contact to the second contact episode, where each case
        stops, ``stop_at_second_contact``); the joint's
        own k (chi-estimator) and Eq. 8 damping with the study's eta, the study's
        chaser, interface and thrust. All designs and cases run in one vectorised
        :func:`model.capture` call; memoised per design (exact).
        """
        x = np.atleast_2d(np.asarray(x, float))
        keys = [xi.tobytes() for xi in x]
        todo, seen = [], set()
        for i, key in enumerate(keys):
            if key not in self._contact_cache and key not in seen:
                todo.append(i)
                seen.add(key)
        if todo:
            t0 = time.perf_counter()
            m = self.study.constraints.misalignment
            C = np.asarray(CONTACT_CASES)
            nc, nt = len(C), len(todo)
            k = model.stiffness(x[todo], extrapolate=extrapolate).as_array()
            a = self.approach
            res = model.capture(
                model.Stiffness.from_array(np.repeat(k, nc, axis=0)),
                self.mass,
                model.Approach(
                    np.tile(C[:, 0] * m.approach_lateral, nt),
                    np.tile(C[:, 1] * m.approach_angular, nt),
                    np.full(nc * nt, a["lateral_velocity"]),
                    np.full(nc * nt, a["axial_velocity"]),
                    np.full(nc * nt, a["tilt_rate"]),
                ),
                self.interface,
                thrust=self.thrust,
                loss_factor=self.loss.eta,
                rtol=self.contact.rtol,
                t_max=self.contact.t_max,
                post_latch=False,
                stop_at_second_contact=True,
                squeeze=False,
            )
            v = np.stack([res.normalised_first_peak(L) for L in ("F_z", "T_y")], 1)
            v = v.reshape(nt, nc, 2).mean(axis=1)
            for j, i in enumerate(todo):
                self._contact_cache[keys[i]] = v[j]
            self.contact_evaluations += nt
            self.contact_seconds += time.perf_counter() - t0
        return np.array([self._contact_cache[key] for key in keys]).reshape(len(x), 2)

    def _key(self, x: np.ndarray) -> bytes:
        return np.round((x - self.lo) / self._span, TOL_DECIMALS).tobytes()

    def restore(self, x: np.ndarray, rows: list[dict]) -> None:
        """The running state of a resumed search, from its completed trials in trial order.

        ``x`` (N, 6) SI and ``rows`` (:meth:`table`'s rows as stored in the trials, None
        for NaN): the incumbent and the tolerance memo become what an uninterrupted run
        holds after evaluating these trials, so the resumed run skips and memoises the
        same designs (the memo's values are ``(s, s a, s b)``, as
        :func:`model.misalignment_tolerance` returns them).
        """
        m = self.study.constraints.misalignment
        if not (self.computed and m.approach_lateral > 0 and m.approach_angular > 0):
            return  # evaluate keeps no running state
        a, b = float(m.approach_lateral), float(m.approach_angular)
        for xi, row in zip(np.atleast_2d(np.asarray(x, float)), rows, strict=True):
            s = row.get("tolerance_scale")
            if s is not None:
                self._tol_cache.setdefault(self._key(xi), (s, s * a, s * b))
            if row.get("feasible") and row.get("objective") is not None:
                self.incumbent = min(self.incumbent, float(row["objective"]))

    def tolerance(self, x, extrapolate: bool = True) -> np.ndarray:
        """Misalignment tolerance of designs (N, 6): (N, 3) scale, lateral [m], tilt [rad].

        The rectangle has the approach budget's aspect; memoised per design.
        """
        x = np.atleast_2d(np.asarray(x, float))
        out = np.empty((len(x), 3))
        keys = [self._key(xi) for xi in x]
        todo, seen = [], set()
        for i, key in enumerate(keys):  # one computation per memo cell
            if key not in self._tol_cache and key not in seen:
                todo.append(i)
                seen.add(key)
        if todo:
            t0 = time.perf_counter()
            m = self.study.constraints.misalignment
            k = model.stiffness(x[todo], extrapolate=extrapolate)
            tol = model.misalignment_tolerance(
                k,
                self.mass,
                self.interface,
                axial_velocity=self.approach["axial_velocity"],
                lateral_velocity=self.approach["lateral_velocity"],
                tilt_rate=self.approach["tilt_rate"],
                aspect=(m.approach_lateral, m.approach_angular),
                points_per_edge=m.points_per_edge,
                iterations=m.iterations,
                scale_max=m.scale_max,
                loss_factor=self.loss.eta,
                thrust=self.thrust,
            )
            for j, i in enumerate(todo):
                self._tol_cache[keys[i]] = (tol.scale[j], tol.lateral[j], tol.tilt[j])
            self.tolerance_evaluations += len(todo)
            self.tolerance_seconds += time.perf_counter() - t0
        for i, key in enumerate(keys):
            out[i] = self._tol_cache[key]
        return out

    def evaluate(
        self,
        x,
        extrapolate: bool | None = None,
        overrides: Overrides | None = None,
        *,
        all_tolerances: bool = False,
        contact: bool = True,
    ) -> Evaluation:
        """Evaluate designs (N, 6) in SI, optionally under per-sample ``overrides``.

        With overrides of N samples, ``x`` may be one design (broadcast) or N.
        Under overrides (the robust problem's samples) the computed misalignment
        constraints are not evaluated (g = -1): the approach dispersion enters
        the robust optimum through P(capture), checked by the capture step.
        ``all_tolerances`` computes the tolerance of every valid design (no
        incumbent skip).

        With ``objective.contact.weight`` > 0 each load term is ``(1 - w)``
        post-latch + ``w`` contact phase (:meth:`contact_loads`, over the
        baseline's). The contact part is computed for every valid design in
        batches of <= :data:`SMALL_BATCH`; in bulk (the optimality check) only for
        otherwise-feasible designs whose lower bound ``(1 - w)`` x post-latch
        does not exceed the incumbent (the others get a NaN objective and NaN
        misalignment constraints: not computed, not feasible); under overrides
        once per distinct design, at the study's nominal chaser (the sampled
        chaser and latch state enter the post-latch part only). ``contact=False``
        skips it (NaN objective: the design-space Sobol analysis).
        """
        x = np.atleast_2d(np.asarray(x, float))
        if overrides is not None:
            n = overrides.rows
            if len(x) == 1 and n > 1:
                x = np.repeat(x, n, axis=0)
        N = len(x)
        valid = x[:, 1] < x[:, 0]
        cons = np.full((N, len(self.constraint_names)), np.inf)
        tolerance = None
        objs = np.full((N, 2), np.inf)
        c = self.study.constraints
        width = 0.5 * (x[:, 0] - x[:, 1])
        cons[:, 5] = (c.annulus_min_width - width) / c.annulus_min_width
        res = None
        if valid.any():
            xv = x[valid]
            if overrides is not None and not valid.all():
                raise ValueError("designs evaluated under overrides must all have d_i < d_e")
            res = self._simulate(xv, extrapolate, overrides)
            objs[valid, 0] = res.normalised_peak("F_z") / self.ref[0]
            objs[valid, 1] = res.normalised_peak("T_y") / self.ref[1]
            post = objs.copy()
            f = res.frequencies
            g = np.full((len(xv), 5), -1.0)
            if c.frequency.min is not None:
                g[:, 0] = (c.frequency.min - f[:, 0]) / c.frequency.min
            if c.frequency.max is not None:
                top = f[:, min(c.frequency.max_modes, f.shape[1]) - 1]
                g[:, 1] = (top - c.frequency.max) / c.frequency.max
            m = c.misalignment
            if not self.computed:
                g[:, 2] = (m.approach_lateral + res.lateral_deflection - m.capture_lateral) / (
                    m.capture_lateral
                )
                g[:, 3] = (m.approach_angular + res.angular_deflection - m.capture_angular) / (
                    m.capture_angular
                )
            if c.axial_stroke is not None:
                g[:, 4] = (res.axial_deflection - c.axial_stroke) / c.axial_stroke
            cons[valid, :5] = g
            for j, (name, lim) in enumerate(self.limits.items(), start=len(CONSTRAINTS)):
                load = OPTIONAL_CONSTRAINTS[name][1]
                v = res.peak(load) if name.startswith("peak") else res.envelope_time(load, 0.1)
                cons[valid, j] = (np.asarray(v) - lim) / lim
        w = self.study.objective.weights
        wv = np.array([w.F_z, w.T_y])

        def combine(o):
            if self.study.objective.mode == "minimax":
                return np.max(np.where(wv > 0, o, -np.inf), axis=1)
            return o @ wv / wv.sum()

        wc = self.contact_weight
        if wc > 0 and valid.any() and not contact:
            objs = np.where(valid[:, None], np.full((N, 2), np.nan), np.inf)
            cons[valid, 2:4] = np.nan
        elif wc > 0 and valid.any():
            # the contact part: (1 - wc) post-latch + wc contact; the contact part is
            # >= 0, so (1 - wc) x post-latch bounds the objective from below (bulk skip)
            ext = self.study.model.extrapolate if extrapolate is None else extrapolate
            if overrides is not None:  # per distinct design (nominal chaser, see docs)
                ux, inv = np.unique(x[valid], axis=0, return_inverse=True)
                cl = self.contact_loads(ux, extrapolate=ext)
                cpart = np.full((N, 2), np.nan)
                cpart[valid] = cl[np.asarray(inv).reshape(-1)] / self.ref_contact
                need_c = valid.copy()
            else:
                lb = combine((1.0 - wc) * post)
                others_c = valid & np.all(np.delete(cons, [2, 3], axis=1) <= 0.0, axis=1)
                cached_c = np.array([xi.tobytes() in self._contact_cache for xi in x])
                if all_tolerances or len(x) <= SMALL_BATCH:
                    need_c = valid.copy()
                else:  # bulk (the optimality check): the BULK_CONTACT designs with the
                    # lowest bound among those that could beat the incumbent
                    cand = np.flatnonzero(others_c & (lb <= self.incumbent) & ~cached_c)
                    cand = cand[np.argsort(lb[cand], kind="stable")]
                    self.contact_bulk_candidates += len(cand)
                    need_c = valid & cached_c
                    need_c[cand[:BULK_CONTACT]] = True
                    self.contact_bulk_skipped += max(0, len(cand) - BULK_CONTACT)
                cpart = np.full((N, 2), np.nan)
                if need_c.any():
                    cpart[need_c] = self.contact_loads(x[need_c], extrapolate=ext) / (
                        self.ref_contact
                    )
            objs = np.where(need_c[:, None], (1.0 - wc) * post + wc * cpart, np.nan)
            objs[~valid] = np.inf
            # designs whose contact part was skipped cannot be the answer: not computed
            cons[valid & ~need_c, 2:4] = np.nan
        obj = combine(objs)
        m = c.misalignment
        budget = m.approach_lateral > 0 and m.approach_angular > 0
        if self.computed and overrides is None and budget and valid.any():
            tolerance = np.full((N, 3), np.nan)
            others = valid & np.all(np.delete(cons, [2, 3], axis=1) <= 0.0, axis=1)
            cached = np.array([self._key(xi) in self._tol_cache for xi in x])
            pareto = self.study.objective.mode == "pareto"
            if all_tolerances:
                need = valid.copy()
            elif pareto:  # no scalar incumbent: every
                need = others.copy()  # otherwise-feasible design may be non-dominated
            elif len(x) <= SMALL_BATCH:  # search batches, polish stencils: a margin
                need = valid & (obj <= self.incumbent * (1.0 + INCUMBENT_MARGIN))
            else:  # bulk (the optimality check): designs at least as good only
                need = others & (obj <= self.incumbent)
            need |= valid & cached
            cons[valid & ~need, 2:4] = np.nan
            ext = self.study.model.extrapolate if extrapolate is None else extrapolate
            if all_tolerances or pareto or len(x) <= SMALL_BATCH:
                idx = np.flatnonzero(need)
                if idx.size:
                    tol = self.tolerance(x[idx], extrapolate=ext)
                    cons[idx, 2] = cons[idx, 3] = 1.0 - tol[:, 0]
                    tolerance[idx] = tol
            else:
                # bulk: best objective first, in mini-batches; the first fully feasible
                # design is the chunk's best, the rest cannot beat it and stay NaN
                order = np.flatnonzero(need)
                order = order[np.argsort(obj[order], kind="stable")]
                for s0 in range(0, len(order), BULK_STEP):
                    idx = order[s0 : s0 + BULK_STEP]
                    tol = self.tolerance(x[idx], extrapolate=ext)
                    cons[idx, 2] = cons[idx, 3] = 1.0 - tol[:, 0]
                    tolerance[idx] = tol
                    if np.any(others[idx] & (tol[:, 0] >= 1.0)):
                        break
            feas = others & np.all(cons[:, 2:4] <= 0.0, axis=1)
            if feas.any():
                self.incumbent = min(self.incumbent, float(obj[feas].min()))
        return Evaluation(x, obj, objs, cons, res, valid, tolerance)

    def table(self, ev: Evaluation) -> dict[str, np.ndarray]:
        """The trial-table columns of N evaluated designs (``trials.csv``), each (N,).

        In order: the design in study units (``d_e_mm`` ... ``H_shoreA``, ``eps_r_pct``);
        the objective's parts (Eq. 21 peaks ``F_z_hat_Ns_per_m``, ``T_y_hat_Nms_per_m``
        and each over the baseline's, ``F_z_over_baseline``, ``T_y_over_baseline``) and
        ``objective``; each constraint's ``g_<name>`` followed by the physical value it
        constrains (:data:`CONSTRAINT_VALUES`); the other physical values (every natural
        frequency, tolerance scale, peaks, t_10, deflections); ``feasible``. Values come
        from the evaluation itself (nothing recomputed); NaN where not computed.
        """
        x = np.asarray(ev.x, float)
        N = len(x)
        cols: dict[str, np.ndarray] = {}
        for j, p in enumerate(PARAMETERS):
            name, f = DESIGN_COLUMNS[p]
            cols[name] = x[:, j] * f

        def full(v_valid) -> np.ndarray:
            out = np.full(N, np.nan)
            out[ev.valid] = v_valid
            return out

        fin = np.isfinite(ev.objectives)
        cols["F_z_hat_Ns_per_m"] = np.where(fin[:, 0], ev.objectives[:, 0] * self.ref[0], np.nan)
        cols["T_y_hat_Nms_per_m"] = np.where(fin[:, 1], ev.objectives[:, 1] * self.ref[1], np.nan)
        cols["F_z_over_baseline"] = np.where(fin[:, 0], ev.objectives[:, 0], np.nan)
        cols["T_y_over_baseline"] = np.where(fin[:, 1], ev.objectives[:, 1], np.nan)
        cols["objective"] = np.where(np.isfinite(ev.objective), ev.objective, np.nan)
        phys: dict[str, np.ndarray] = {}
        r = ev.result
        c = self.study.constraints
        if r is not None:
            f = np.atleast_2d(r.frequencies)
            for k in range(f.shape[1]):
                phys[f"f_{k + 1}_Hz"] = full(f[:, k])
            phys["annulus_width_mm"] = 0.5 * (x[:, 0] - x[:, 1]) * 1e3
            phys["axial_deflection_mm"] = full(np.asarray(r.axial_deflection) * 1e3)
            phys["lateral_deflection_mm"] = full(np.asarray(r.lateral_deflection) * 1e3)
            phys["angular_deflection_deg"] = full(np.rad2deg(r.angular_deflection))
            if not self.computed:  # the static sums: budget + post-latch deflection
                m = c.misalignment
                phys["lateral_demand_mm"] = m.approach_lateral * 1e3 + phys["lateral_deflection_mm"]
                phys["angular_demand_deg"] = (
                    np.rad2deg(m.approach_angular) + phys["angular_deflection_deg"]
                )
            for load, unit in (("F_z", "N"), ("T_y", "Nm")):
                phys[f"peak_{load}_{unit}"] = full(np.asarray(r.peak(load)))
            for load in ("F_z", "T_y"):
                phys[f"t_10_{load}_s"] = full(np.asarray(r.envelope_time(load, 0.1)))
        else:
            phys["annulus_width_mm"] = 0.5 * (x[:, 0] - x[:, 1]) * 1e3
        if ev.tolerance is not None:
            t = ev.tolerance
            phys["tolerance_lateral_mm"] = t[:, 1] * 1e3
            phys["tolerance_tilt_deg"] = np.rad2deg(t[:, 2])
            phys["tolerance_scale"] = t[:, 0]
        values = CONSTRAINT_VALUES | {"f_max": f"f_{c.frequency.max_modes}_Hz"}
        for j, name in enumerate(self.constraint_names):
            cols[f"g_{name}"] = ev.constraints[:, j]
            v = values[name]
            if v in phys:
                cols[v] = phys.pop(v)
        cols |= phys
        cols["feasible"] = ev.feasible
        return cols

    def evaluate_samples(self, x, overrides: Overrides) -> Evaluation:
        """:meth:`evaluate` under per-sample ``overrides`` (the robust problem's hook)."""
        return self.evaluate(x, overrides=overrides)

    def outputs(self, x, overrides: Overrides | None = None) -> dict[str, np.ndarray]:
        """The model function of the UQ layer: :data:`OUTPUTS` and ``feasible`` of N rows.

        Under overrides (named designs: baseline, optimum, ``--design``) the
        design is evaluated even outside Table 1 (e.g. the prototype); the
        model flags such results.
        """
        ev = self.evaluate(
            x,
            extrapolate=True if overrides is not None else None,
            overrides=overrides,
            contact=overrides is not None,
        )
        r = ev.result
        out = {
            "F_z_hat": r.normalised_peak("F_z"),  # post-latch, Eq. 21
            "T_y_hat": r.normalised_peak("T_y"),
            "objective": ev.objective,
            "f_1": r.frequencies[:, 0],
            "f_2": r.frequencies[:, 1],
        }
        for j, name in enumerate(("f_min", "f_max", "lateral", "angular", "axial")):
            out[f"g_{name}"] = ev.constraints[:, j]  # computed mode: -1 under overrides
        out["feasible"] = ev.feasible
        return out

    # -- descriptions for the summary ---------------------------------------
    def describe(self, x) -> dict:
        """Everything the summary reports about one design (SI and display units)."""
        x = np.asarray(x, float)
        ev = self.evaluate(x[None, :], extrapolate=True, all_tolerances=True)
        d = {
            "design_si": {p: float(x[j]) for j, p in enumerate(PARAMETERS)},
            "design": design_display(x),
            "design_units": DESIGN_UNITS,
            "in_table1_bounds": bool(model.JointDesign.from_array(x, extrapolate=True).in_bounds),
            "objective": float(ev.objective[0]),
            "objectives": {"F_z": float(ev.objectives[0, 0]), "T_y": float(ev.objectives[0, 1])},
            "feasible": bool(ev.feasible[0]),
            "constraints": {
                name: {"g": float(ev.constraints[0, j]), "margin": float(-ev.constraints[0, j])}
                for j, name in enumerate(self.constraint_names)
            },
        }
        if self.computed and ev.valid[0] and not np.isnan(ev.constraints[0, 2]):
            tol = self.tolerance(x[None], extrapolate=True)[0]
            m = self.study.constraints.misalignment
            d["misalignment_tolerance"] = {
                "scale": float(tol[0]),
                "lateral_mm": float(tol[1] * 1e3),
                "tilt_deg": float(np.rad2deg(tol[2])),
                "budget_lateral_mm": m.approach_lateral * 1e3,
                "budget_angular_deg": float(np.rad2deg(m.approach_angular)),
                "resolution_scale": m.scale_max / 2**m.iterations,
                "at_limit": bool(tol[0] >= m.scale_max),
            }
        if self.contact_weight > 0 and ev.valid[0]:
            cl = self.contact_loads(x[None], extrapolate=True)[0]
            r0 = ev.result[0]
            post = np.array([r0.normalised_peak("F_z"), r0.normalised_peak("T_y")]) / self.ref
            d["contact_objective"] = {
                "weight": self.contact_weight,
                "peak": "initial (F^_zi, T^_yi: first contact to the second contact episode)",
                "cases": [
                    {
                        "lateral_mm": a * m_.approach_lateral * 1e3,
                        "tilt_deg": float(np.rad2deg(b * m_.approach_angular)),
                    }
                    for a, b in CONTACT_CASES
                    for m_ in (self.study.constraints.misalignment,)
                ],
                "F_z_hat_contact_Ns_per_m": float(cl[0]),
                "T_y_hat_contact_Nms_per_m": float(cl[1]),
                "reference_contact": {
                    "F_z_Ns_per_m": float(self.ref_contact[0]),
                    "T_y_Nms_per_m": float(self.ref_contact[1]),
                },
                "parts": {
                    "F_z_post_latch": float(post[0]),
                    "F_z_contact": float(cl[0] / self.ref_contact[0]),
                    "T_y_post_latch": float(post[1]),
                    "T_y_contact": float(cl[1] / self.ref_contact[1]),
                },
            }
        if ev.result is not None:
            r = ev.result[0]  # the one case, squeezed to scalars
            k = model.stiffness(x, extrapolate=True)
            d |= {
                "stiffness": {f"k_{n}": getattr(k, f"k_{n}") for n in model.DOFS},
                "frequencies_Hz": r.frequencies.tolist(),
                "damping_ratios": r.damping_ratios.tolist(),
                "peak_loads": {"F_z_N": r.peak("F_z"), "T_y_Nm": r.peak("T_y")},
                "normalised_loads": {
                    "F_z_Ns_per_m": r.normalised_peak("F_z"),
                    "T_y_Nms_per_m": r.normalised_peak("T_y"),
                    "F_z_initial_Ns_per_m": r.normalised_first_peak("F_z"),
                    "T_y_initial_Nms_per_m": r.normalised_first_peak("T_y"),
                },
                "t50_s": {"F_z": r.envelope_time("F_z", 0.5), "T_y": r.envelope_time("T_y", 0.5)},
                "t10_s": {"F_z": r.envelope_time("F_z", 0.1), "T_y": r.envelope_time("T_y", 0.1)},
                "peak_deflections": {
                    "lateral_mm": r.lateral_deflection * 1e3,
                    "axial_mm": r.axial_deflection * 1e3,
                    "angular_deg": float(np.rad2deg(r.angular_deflection)),
                },
            }
        return d
