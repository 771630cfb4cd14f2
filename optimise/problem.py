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

The evaluation is a pure function of the designs and of the search engine's
screen (:class:`optimise.search.Screen`): the same design gets the same answer
in any batch. The two expensive parts, the contact phase's loads of the
objective and the computed capture tolerance, are objects of their own
(:mod:`optimise.families`, each with its memo and its record of what it
computed); the screen says for which designs they are computed, and the
evaluation says for every design whether each part was computed or skipped,
and why (``Evaluation.status``). A part not computed leaves ``NaN`` (the
objective, or the ``lateral`` / ``angular`` g): such a design is not feasible,
and not counted as infeasible either (``Evaluation.undetermined``). Without a
screen every part of every valid design is computed.

``mode: static`` keeps the old sums (approach budget + peak post-latch
deflection <= the stated Sec. 5.1 envelope) under the names
``lateral_static`` / ``angular_static``, for comparison.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

import model
from model.design import PARAMETERS, in_bounds
from uq.inputs import Overrides

from . import families as fam
from .calibration_file import load_calibration
from .evaluation import Evaluation
from .families import CONTACT_CASES, CaptureTolerance, ContactLoads
from .fields import DESIGN_UNITS
from .input_errors import StudyError
from .outputs import (
    CONSTRAINT_VALUES,
    CONSTRAINTS,
    DESIGN_COLUMNS,
    OPTIONAL_CONSTRAINTS,
    OUTPUT_UNITS,
    OUTPUTS,
    SOBOL_OUTPUTS,
    STATIC_CONSTRAINTS,
    ConstraintSet,
    constraint_set,
    design_display,
)
from .screen import Screen
from .search import SearchSettings, Space
from .study import Study
from .units import display_factor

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
    "CONTACT_CASES",
    "design_display",
]

#: The tolerance is memoised on the design rounded to this many decimals of each
#: parameter's range (cells of 0.1 %, computed at the cell's centre: k changes by well
#: under 1 % inside one, against the tolerance's own bisection resolution of 2.3 % of
#: the budget).
TOL_DECIMALS = 3
#: A part of the evaluation: designs (N, 6) SI -> values, e.g. a surrogate of an
#: expensive part (``evaluate(..., parts=...)``); None leaves the part out.
Part = Callable[..., np.ndarray]


def _shift_cm(mass: model.MassProperties, dz: float) -> model.MassProperties:
    """``mass`` with its CM moved by ``dz`` along the joint axis (inertia about the CM kept)."""
    if dz == 0.0:
        return mass
    return dataclasses.replace(mass, cm=np.asarray(mass.cm, float) + np.array([0.0, 0.0, dz]))


@dataclass(frozen=True)
class _Calibrated:
    """What a calibration changes in a study's problem (:func:`_calibrated`)."""

    calibration: object
    loss: model.LossFactor
    fidelity: str
    cm_shift: float
    mass: model.MassProperties
    conditions: model.Conditions


def _calibrated(study: Study, mass, conditions, loss, fidelity) -> _Calibrated:
    """The k and c factors and the effects the linear model can represent, of the study's
    calibration (``model.calibration``), applied to the declared inputs."""
    if study.model.calibration is None:
        return _Calibrated(None, loss, fidelity, 0.0, mass, conditions)
    cal = load_calibration(study.model.calibration, study.source)
    eff = cal.effects
    cm_shift = 0.0
    if "frequency_dependent_loss" in eff:
        loss = model.LossFactor(
            frequency_dependent=True,
            eta_1=loss.eta,
            eta_2=eff["frequency_dependent_loss"]["eta_10"],
        )
    if "cm_offset_coupling" in eff and eff["cm_offset_coupling"]["kappa"] >= 0.5:
        fidelity = "rigid-body"
        #: CM shift along z (m) the calibration identified (``cm_offset_coupling.delta_cm_z``)
        cm_shift = float(eff["cm_offset_coupling"].get("delta_cm_z", 0.0))
        mass = _shift_cm(mass, cm_shift)
    # the bias loads, one effect per DoF (a record before the split holds both in one
    # ``bias_load``)
    bias = {**eff.get("bias_load", {}), **eff.get("bias_F_z", {}), **eff.get("bias_T_y", {})}
    if bias:
        c = conditions
        conditions = model.Conditions(
            velocity=c.velocity,
            displacement=c.displacement,
            force=np.asarray(c.force) + [0.0, 0.0, bias.get("F_z", 0.0)],
            torque=np.asarray(c.torque) + [0.0, bias.get("T_y", 0.0), 0.0],
        )
    return _Calibrated(cal, loss, fidelity, cm_shift, mass, conditions)


class Problem:
    """Vectorised objective and constraints of a study.

    Satisfies the search engine's :class:`~optimise.search.SearchProblem`
    (``space``, ``settings``, ``constraint_names``, ``evaluate``) and gives the
    UQ layer its model function (:meth:`outputs`). Every attribute is set in the
    constructor; the expensive parts (:attr:`contact_loads`, :attr:`capture_tolerance`)
    keep their own memo and record.
    """

    def __init__(self, study: Study):
        self.study = study
        s, c = study.search, study.constraints
        m = c.misalignment
        self.computed = m.mode == "computed"
        self.limits = {
            name: getattr(getattr(c, sec), load)
            for name, (sec, load) in OPTIONAL_CONSTRAINTS.items()
            if getattr(getattr(c, sec), load) is not None
        }
        #: the constraints, looked up by name (:func:`optimise.outputs.constraint_set`)
        self.constraints: ConstraintSet = constraint_set(self.computed, tuple(self.limits))
        self.constraint_names = self.constraints.names
        #: the constraints of an evaluation under per-sample overrides: without the
        #: capture tolerance (the robust problem's capture is P(capture), uq.capture)
        self.sample_constraint_names = tuple(
            n for j, n in enumerate(self.constraint_names) if self.constraints.others("capture")[j]
        )
        self.interface = study.interface.build()
        self.thrust = study.interface.thrust
        self.approach = study.approach_nominal()
        self.contact_settings = study.objective.contact
        self.contact_weight = float(self.contact_settings.weight)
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
        cal = _calibrated(
            study,
            study.chaser.mass_properties(),
            study.docking.conditions(),
            study.model.loss_factor.build(),
            study.model.fidelity,
        )
        self.calibration = cal.calibration
        self.loss, self.fidelity = cal.loss, cal.fidelity
        #: CM shift along z (m) a calibration identified (``cm_offset_coupling.delta_cm_z``)
        self.cm_shift = cal.cm_shift
        self.mass, self.conditions = cal.mass, cal.conditions
        self.lo, self.hi = study.bounds()
        self.space = Space(self.lo, self.hi, c.annulus_min_width)
        budget = (m.approach_lateral, m.approach_angular)
        self.has_budget = budget[0] > 0 and budget[1] > 0
        #: the contact part of the objective (None when its weight is 0)
        self.contact_loads: ContactLoads | None = (
            ContactLoads(
                self.mass,
                self.interface,
                self.approach,
                budget,
                thrust=self.thrust,
                loss_factor=self.loss.eta,
                rtol=self.contact_settings.rtol,
                t_max=self.contact_settings.t_max,
            )
            if self.contact_weight > 0
            else None
        )
        #: the computed capture tolerance (None in ``mode: static`` or with no budget)
        self.capture_tolerance: CaptureTolerance | None = (
            CaptureTolerance(
                self.mass,
                self.interface,
                self.approach,
                budget,
                self.lo,
                self.hi,
                points_per_edge=m.points_per_edge,
                iterations=m.iterations,
                scale_max=m.scale_max,
                thrust=self.thrust,
                loss_factor=self.loss.eta,
                decimals=TOL_DECIMALS,
            )
            if self.computed and self.has_budget
            else None
        )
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
        if self.contact_loads is not None:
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

    def tolerance(self, x, extrapolate: bool = True) -> np.ndarray:
        """Misalignment tolerance of designs (N, 6): (N, 3) scale, lateral [m], tilt [rad]
        (:class:`optimise.families.CaptureTolerance`)."""
        if self.capture_tolerance is None:
            raise ValueError(
                "the capture tolerance is computed only in misalignment mode: computed"
            )
        return self.capture_tolerance(x, extrapolate=extrapolate)

    def combine(self, objectives: np.ndarray) -> np.ndarray:
        """The scalar objective of normalised (N, 2) F^_z, T^_y terms (weighted mean or
        minimax, ``objective.mode``)."""
        w = self.study.objective.weights
        wv = np.array([w.F_z, w.T_y])
        if self.study.objective.mode == "minimax":
            return np.max(np.where(wv > 0, objectives, -np.inf), axis=1)
        return objectives @ wv / wv.sum()

    def stiffness_features(self, x, extrapolate: bool = True) -> np.ndarray:
        """log k of the designs' distinct stiffness columns (N, 3): x, z, theta.

        Both expensive parts depend on a design only through its joint stiffness
        (chi-estimator, Eq. 13-16; Eq. 9 gives k_y = k_x, k_phi = k_theta): the
        coordinates of a surrogate of them (:mod:`uq.surrogate`).
        """
        k = model.stiffness(np.atleast_2d(x), extrapolate=extrapolate).as_array()
        return np.log(k[:, [0, 2, 4]])

    def _cheap_constraints(self, x, valid, res, names) -> np.ndarray:
        """g of the constraints computed for every design (the capture columns NaN)."""
        N = len(x)
        c = self.study.constraints
        cons = np.full((N, len(names)), np.inf)
        col = {n: j for j, n in enumerate(names)}
        width = 0.5 * (x[:, 0] - x[:, 1])
        cons[:, col["annulus"]] = (c.annulus_min_width - width) / c.annulus_min_width
        if res is None:
            return cons
        f = res.frequencies
        g = {n: np.full(int(valid.sum()), -1.0) for n in ("f_min", "f_max", "axial")}
        if c.frequency.min is not None:
            g["f_min"] = (c.frequency.min - f[:, 0]) / c.frequency.min
        if c.frequency.max is not None:
            top = f[:, min(c.frequency.max_modes, f.shape[1]) - 1]
            g["f_max"] = (top - c.frequency.max) / c.frequency.max
        if c.axial_stroke is not None:
            g["axial"] = (res.axial_deflection - c.axial_stroke) / c.axial_stroke
        m = c.misalignment
        if not self.computed:
            g["lateral_static"] = (
                m.approach_lateral + res.lateral_deflection - m.capture_lateral
            ) / m.capture_lateral
            g["angular_static"] = (
                m.approach_angular + res.angular_deflection - m.capture_angular
            ) / m.capture_angular
        elif not self.has_budget:  # a zero budget: any tolerance >= 0 meets it
            g["lateral"] = g["angular"] = np.full(int(valid.sum()), -1.0)
        for name, lim in self.limits.items():
            load = OPTIONAL_CONSTRAINTS[name][1]
            v = res.peak(load) if name.startswith("peak") else res.envelope_time(load, 0.1)
            g[name] = (np.asarray(v) - lim) / lim
        for name, v in g.items():
            if name in col:
                cons[valid, col[name]] = v
        if self.computed and self.has_budget:
            for name in ("lateral", "angular"):
                if name in col:
                    cons[valid, col[name]] = np.nan
        return cons

    def evaluate(
        self,
        x,
        screen: Screen | None = None,
        *,
        extrapolate: bool | None = None,
        overrides: Overrides | None = None,
        parts: Mapping[str, Part | None] | None = None,
    ) -> Evaluation:
        """Evaluate designs (N, 6) in SI, optionally under per-sample ``overrides``.

        A pure function of the designs, the ``screen`` and ``parts``: the same design
        gets the same answer in any batch.

        Parameters
        ----------
        x : (N, 6) designs, SI. With overrides of N samples, one design (broadcast) or N.
        screen : Screen, optional
            For which designs the expensive parts are computed (the search engine's
            policy). None: every part of every valid design.
        extrapolate : bool, optional
            Allow designs outside Table 1 (default: the study's ``model.extrapolate``).
        overrides : Overrides, optional
            Per-sample model inputs (mass, inertia, CM, k errors, eta, latch state). The
            contact part is then computed once per distinct design at the study's nominal
            chaser; the capture tolerance is not part of the evaluation (its columns are
            absent: the robust problem's capture is P(capture), :mod:`uq.capture`, and
            the robustness step computes the capture constraints under the inputs on
            a subsample, :meth:`capture_outputs`).
        parts : mapping, optional
            ``contact`` / ``capture`` -> a function of the designs replacing the
            problem's own part in this call (a surrogate, e.g. the design-space Sobol
            analysis), or None to leave the part out (status ``not evaluated``).
        """
        x = np.atleast_2d(np.asarray(x, float))
        if overrides is not None:
            n = overrides.rows
            if len(x) == 1 and n > 1:
                x = np.repeat(x, n, axis=0)
        N = len(x)
        parts = dict(parts or {})
        valid = x[:, 1] < x[:, 0]
        names = self.constraint_names if overrides is None else self.sample_constraint_names
        res = None
        post = np.full((N, 2), np.inf)
        if valid.any():
            if overrides is not None and not valid.all():
                raise ValueError("designs evaluated under overrides must all have d_i < d_e")
            res = self._simulate(x[valid], extrapolate, overrides)
            post[valid, 0] = res.normalised_peak("F_z") / self.ref[0]
            post[valid, 1] = res.normalised_peak("T_y") / self.ref[1]
        cons = self._cheap_constraints(x, valid, res, names)
        cheap = np.all(np.where(np.isnan(cons), -np.inf, cons) <= 0.0, axis=1)
        ext = self.study.model.extrapolate if extrapolate is None else extrapolate
        status: dict[str, np.ndarray] = {}
        # the contact part of the objective: (1 - w) post-latch + w contact, the contact
        # part >= 0, so (1 - w) x post-latch bounds the objective from below
        wc = self.contact_weight
        objs = post.copy()
        lower = self.combine(post)
        if self.contact_loads is not None:
            fn = parts.get("contact", self.contact_loads)
            lower = np.where(valid, self.combine((1.0 - wc) * post), np.inf)
            st = np.full(N, fam.INVALID)
            need = valid.copy()
            if fn is None:
                need[:] = False
                st[valid] = fam.NOT_EVALUATED
            elif screen is not None and screen.bound and overrides is None:
                ok = valid & cheap if screen.feasible_only else valid
                st[valid & ~ok] = fam.SKIPPED_INFEASIBLE
                st[ok & ~screen.passes(lower)] = fam.SKIPPED_BOUND
                need = ok & screen.passes(lower)
                if need.any() and hasattr(fn, "cases") and len(CONTACT_CASES) > 1:
                    # the first approach case alone: the mean over the cases is at least
                    # its share (the others are >= 0), a tighter bound for the same screen
                    idx = np.flatnonzero(need)
                    c1 = fn.cases(x[idx], [0], extrapolate=ext)[:, 0, :] / self.ref_contact
                    lower[idx] = self.combine((1.0 - wc) * post[idx] + wc * c1 / len(CONTACT_CASES))
                    out = idx[~screen.passes(lower[idx])]
                    st[out] = fam.SKIPPED_BOUND
                    need[out] = False
            st[need] = fam.COMPUTED
            cpart = np.full((N, 2), np.nan)
            if need.any():
                if overrides is not None:  # per distinct design, at the nominal chaser
                    ux, inv = np.unique(x[need], axis=0, return_inverse=True)
                    cpart[need] = fn(ux, extrapolate=ext)[np.asarray(inv).reshape(-1)]
                else:
                    cpart[need] = fn(x[need], extrapolate=ext)
                cpart[need] /= self.ref_contact
            objs = np.where(need[:, None], (1.0 - wc) * post + wc * cpart, np.nan)
            objs[~valid] = np.inf
            status["contact"] = st
        obj = self.combine(objs)
        lower = np.where(np.isnan(obj), lower, obj)
        # the computed capture tolerance: lateral and angular constraints
        tolerance = None
        if self.capture_tolerance is not None and overrides is None:
            fn = parts.get("capture", self.capture_tolerance)
            tolerance = np.full((N, 3), np.nan)
            st = np.full(N, fam.INVALID)
            need = valid.copy()
            if fn is None or (screen is not None and not screen.constraints):
                need[:] = False
                st[valid] = fam.NOT_EVALUATED
            elif screen is not None:
                ok = valid & cheap if screen.feasible_only else valid
                st[valid & ~ok] = fam.SKIPPED_INFEASIBLE
                st[ok & ~screen.passes(obj)] = fam.SKIPPED_BOUND
                need = ok & screen.passes(obj)
            st[need] = fam.COMPUTED
            if need.any():
                tolerance[need] = fn(x[need], extrapolate=ext)
                for j in self.constraints.columns("capture"):
                    cons[need, j] = 1.0 - tolerance[need, 0]
            status["capture"] = st
        return Evaluation(
            x, obj, objs, cons, res, valid, tolerance, names, np.where(valid, lower, np.inf), status
        )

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
        for j, name in enumerate(ev.constraint_names):
            cols[f"g_{name}"] = ev.constraints[:, j]
            v = values[name]
            if v in phys:
                cols[v] = phys.pop(v)
        cols |= phys
        cols["feasible"] = ev.feasible
        return cols

    def evaluate_samples(self, x, overrides: Overrides, screen: Screen | None = None) -> Evaluation:
        """:meth:`evaluate` under per-sample ``overrides`` (the robust problem's hook): the
        constraints :attr:`sample_constraint_names`, the capture tolerance not among them."""
        return self.evaluate(x, screen, overrides=overrides)

    def outputs(
        self,
        x,
        overrides: Overrides | None = None,
        *,
        parts: Mapping[str, Part | None] | None = None,
    ) -> dict[str, np.ndarray]:
        """The model function of the UQ layer: :data:`OUTPUTS` and ``feasible`` of N rows.

        Every part is computed (no screen), or taken from ``parts`` (surrogates; see
        :meth:`evaluate`). An output the evaluation does not have is absent, never
        filled in: under overrides the capture constraints ``g_lateral``, ``g_angular``
        (see :meth:`capture_outputs`); with ``parts`` leaving a part out, the outputs
        that depend on it. ``feasible`` covers the constraints present (named by
        :meth:`feasible_covers`). Under overrides (named designs: baseline, optimum,
        ``--design``) the design is evaluated even outside Table 1 (e.g. the
        prototype); the model flags such results.
        """
        ev = self.evaluate(
            x,
            extrapolate=True if overrides is not None else None,
            overrides=overrides,
            parts=parts,
        )
        r = ev.result
        out = {
            "F_z_hat": r.normalised_peak("F_z"),  # post-latch, Eq. 21
            "T_y_hat": r.normalised_peak("T_y"),
        }
        left_out = {k for k, v in ev.status.items() if (v == fam.NOT_EVALUATED).any()}
        if "contact" not in left_out:
            out["objective"] = ev.objective
        out |= {"f_1": r.frequencies[:, 0], "f_2": r.frequencies[:, 1]}
        for name in ("f_min", "f_max", "lateral", "angular", "axial"):
            capture = name in ("lateral", "angular")
            cname = name if self.computed or not capture else f"{name}_static"
            if cname in ev.constraint_names and not (capture and "capture" in left_out):
                out[f"g_{name}"] = ev.g(cname)
        out["feasible"] = ev.feasible
        return out

    def feasible_covers(self, overrides: bool) -> list[str]:
        """The constraints the ``feasible`` output of :meth:`outputs` covers."""
        return list(self.sample_constraint_names if overrides else self.constraint_names)

    def capture_outputs(self, x, overrides: Overrides) -> dict[str, np.ndarray]:
        """The capture constraints of design(s) ``x`` under per-sample ``overrides``.

        For each sample: is the approach budget's rectangle captured by the sampled
        chaser (mass, inertia, CM) with the sampled joint (k errors, eta)?
        (:func:`model.rectangle_captured`: its ``points_per_edge`` boundary points at
        the study's nominal approach velocities; the sign of ``g_lateral = g_angular
        = 1 - s`` without the bisection's quantisation.) Outputs ``violated_lateral``,
        ``violated_angular`` (1.0 violated, 0.0 met) and ``feasible`` (every
        constraint of :meth:`outputs` and the capture met), N rows.
        """
        if self.capture_tolerance is None:
            raise ValueError("the capture constraints are computed only in mode: computed")
        x = np.atleast_2d(np.asarray(x, float))
        n = overrides.rows
        if len(x) == 1 and n > 1:
            x = np.repeat(x, n, axis=0)
        o = overrides
        k = model.stiffness(x, extrapolate=True).as_array()
        if o.k_factor is not None:
            k = k * o.k_factor
        mass = self.mass if o.mass is None else _shift_cm(o.mass, self.cm_shift)
        eta = self.loss.eta if o.loss_factor is None else np.asarray(o.loss_factor, float)
        m = self.study.constraints.misalignment
        ok = model.rectangle_captured(
            model.Stiffness.from_array(k),
            mass,
            self.interface,
            (m.approach_lateral, m.approach_angular),
            axial_velocity=self.approach["axial_velocity"],
            lateral_velocity=self.approach["lateral_velocity"],
            tilt_rate=self.approach["tilt_rate"],
            points_per_edge=m.points_per_edge,
            loss_factor=eta,
            thrust=self.thrust,
        )
        v = np.where(ok, 0.0, 1.0)
        base = self.evaluate(x, extrapolate=True, overrides=overrides)
        return {"violated_lateral": v, "violated_angular": v.copy(), "feasible": base.feasible & ok}

    # -- descriptions for the summary ---------------------------------------
    def describe(self, x) -> dict:
        """Everything the summary reports about one design (SI and display units)."""
        return self.describe_many(np.asarray(x, float)[None, :])[0]

    def describe_many(self, X, *, capture: bool = True) -> list[dict]:
        """:meth:`describe` of N designs (N, 6) from one vectorised evaluation.

        Every part is computed (no screen), the capture tolerance too unless
        ``capture`` is False (its constraints are then NaN and ``feasible`` is not
        determined: None). The dictionaries equal :meth:`describe`'s row for row.
        """
        X = np.atleast_2d(np.asarray(X, float))
        ev = self.evaluate(X, extrapolate=True, parts=None if capture else {"capture": None})
        N = len(X)
        fac = {p: display_factor(DESIGN_UNITS[p]) for p in PARAMETERS}
        inside = in_bounds(X)
        m = self.study.constraints.misalignment
        valid = np.asarray(ev.valid, bool)
        row = np.cumsum(valid) - 1  # a valid design's row in ev.result
        r = ev.result
        if r is not None:
            freq = np.atleast_2d(r.frequencies)
            zeta = np.atleast_2d(r.damping_ratios)
            k = model.stiffness(X[valid], extrapolate=True)
            kk = {n: np.atleast_1d(getattr(k, f"k_{n}")) for n in model.DOFS}
            a1 = {
                "peak": {L: np.atleast_1d(r.peak(L)) for L in ("F_z", "T_y")},
                "nl": {L: np.atleast_1d(r.normalised_peak(L)) for L in ("F_z", "T_y")},
                "first": {L: np.atleast_1d(r.normalised_first_peak(L)) for L in ("F_z", "T_y")},
                "t50": {L: np.atleast_1d(r.envelope_time(L, 0.5)) for L in ("F_z", "T_y")},
                "t10": {L: np.atleast_1d(r.envelope_time(L, 0.1)) for L in ("F_z", "T_y")},
                "lat": np.atleast_1d(r.lateral_deflection),
                "ax": np.atleast_1d(r.axial_deflection),
                "ang": np.atleast_1d(r.angular_deflection),
            }
        if self.contact_loads is not None and valid.any():
            cl_all = self.contact_loads(X[valid], extrapolate=True)
        out = []
        for i in range(N):
            x = X[i]
            d = {
                "design_si": {p: float(x[j]) for j, p in enumerate(PARAMETERS)},
                "design": {
                    p: float(f"{float(x[j]) * fac[p]:.10g}") for j, p in enumerate(PARAMETERS)
                },
                "design_units": DESIGN_UNITS,
                "in_table1_bounds": bool(inside[i]),
                "objective": float(ev.objective[i]),
                "objectives": {
                    "F_z": float(ev.objectives[i, 0]),
                    "T_y": float(ev.objectives[i, 1]),
                },
                "feasible": bool(ev.feasible[i]) if capture else None,
                "constraints": {
                    name: {"g": float(ev.constraints[i, j]), "margin": float(-ev.constraints[i, j])}
                    for j, name in enumerate(ev.constraint_names)
                },
            }
            if ev.tolerance is not None and valid[i] and capture:
                tol = ev.tolerance[i]
                d["misalignment_tolerance"] = {
                    "scale": float(tol[0]),
                    "lateral_mm": float(tol[1] * 1e3),
                    "tilt_deg": float(np.rad2deg(tol[2])),
                    "budget_lateral_mm": m.approach_lateral * 1e3,
                    "budget_angular_deg": float(np.rad2deg(m.approach_angular)),
                    "resolution_scale": m.scale_max / 2**m.iterations,
                    "at_limit": bool(tol[0] >= m.scale_max),
                }
            if not valid[i]:
                out.append(d)
                continue
            j = int(row[i])
            if self.contact_loads is not None:
                cl = cl_all[j]
                post = np.array([a1["nl"]["F_z"][j], a1["nl"]["T_y"][j]]) / self.ref
                d["contact_objective"] = {
                    "weight": self.contact_weight,
                    "peak": "initial (F^_zi, T^_yi: first contact to the second contact episode)",
                    "cases": [
                        {
                            "lateral_mm": a * m.approach_lateral * 1e3,
                            "tilt_deg": float(np.rad2deg(b * m.approach_angular)),
                        }
                        for a, b in CONTACT_CASES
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
            d |= {
                "stiffness": {f"k_{n}": float(kk[n][j]) for n in model.DOFS},
                "frequencies_Hz": freq[j].tolist(),
                "damping_ratios": zeta[j].tolist(),
                "peak_loads": {
                    "F_z_N": float(a1["peak"]["F_z"][j]),
                    "T_y_Nm": float(a1["peak"]["T_y"][j]),
                },
                "normalised_loads": {
                    "F_z_Ns_per_m": float(a1["nl"]["F_z"][j]),
                    "T_y_Nms_per_m": float(a1["nl"]["T_y"][j]),
                    "F_z_initial_Ns_per_m": float(a1["first"]["F_z"][j]),
                    "T_y_initial_Nms_per_m": float(a1["first"]["T_y"][j]),
                },
                "t50_s": {L: float(a1["t50"][L][j]) for L in ("F_z", "T_y")},
                "t10_s": {L: float(a1["t10"][L][j]) for L in ("F_z", "T_y")},
                "peak_deflections": {
                    "lateral_mm": float(a1["lat"][j] * 1e3),
                    "axial_mm": float(a1["ax"][j] * 1e3),
                    "angular_deg": float(np.rad2deg(a1["ang"][j])),
                },
            }
            out.append(d)
        return out
