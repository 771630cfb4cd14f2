"""The fitting problem: a campaign's data, the residual space and the parameter space.

:class:`FitProblem` holds a campaign prepared for fitting: per run the
post-latch load-cell channels (tared by the pre-latch mean), the camera
frames after latch, the chi-estimate of k, the rigid-body mass matrix and
the design group; the noise model of :mod:`.noise`.

The residual of a hypothesis stacks, per run, the whitened residuals of the
two load-cell channels (innovations of the AR noise model, unit variance)
and the camera residuals of x, z, theta divided by their noise levels (NaN
frames skipped, a constant pose offset per run and channel profiled out).
Its squared norm is -2 log L up to a constant; :meth:`FitProblem.fit`
minimises it with a bounded Levenberg-Marquardt (:mod:`.solver`), by one of
two algorithms, one module each:

* linear hypotheses (:mod:`.vpfit`): the response is linear in the initial
  conditions of each run (and in a bias load), which are solved exactly by
  linear least squares inside the nonlinear fit (variable projection); the
  forward model is the exact discrete-time solution.
* nonlinear hypotheses (:mod:`.nlfit`): the initial conditions become outer
  parameters (started from the linear fit); the forward model is RK4 with
  substeps from a measured error bound.

This module keeps what both share: the data of each run, the residual space
(:meth:`FitProblem.rows`, :meth:`FitProblem.project`), the parameters' names,
bounds, units and priors, the physics of a parameter point
(:meth:`FitProblem.physics`), the nonlinear forward model, the covariance, the
per-run predictions (:meth:`FitProblem.fill`) and the score test of a candidate
effect (:meth:`FitProblem.score`). The fitted result is :class:`.fitresult.Fit`.

The parameter update is a log-scale factor on each of k_x, k_z, k_theta,
c_x, c_z, c_theta per design group (runs with the same joint design share
them). The declared model is the rigid-body mass matrix of the declared
mass properties (the paper's decoupled model when the declared CM offset is
zero); the CM coupling effect moves the CM along z, keeping I_y about the CM,
so the mass matrix stays positive definite for every parameter value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import model

from ..uq_errors import CalibrationDataError
from . import nlfit, vpfit
from .campaign import Campaign
from .effects import BIAS_PARAMS, BIAS_UNITS, EFFECTS, FIT_V_EPS, SCALES, bias_params, null_value
from .fitresult import IC_UNITS, Fit
from .forward import (
    integrate_many_form,
)
from .noise import ARNoise, camera_sigma, fit_ar
from .sensitivity import (
    assemble_rows,
)

__all__ = ["FitProblem", "RunData"]

_POSE_FLOOR = (1e-6, 1e-6, 1e-5)
_LOG_BOUND = np.log(2.0)  # scales within [0.5, 2] of the estimate
_SCALE_UNIT = 0.01  # internal unit of the log scales
#: Gaussian priors (sigma of the log scale, mean 0: the estimate) on the lateral scales,
#: which the load cells see only through the CM coupling and the camera at 10 fps. The
#: chi-estimator's k_x is 8 % above the bench's (errata item 2): sigma 0.15 is about twice
#: that; Eq. 8's damping per DoF rests on one loss factor for all DoFs: sigma 0.3. With the
#: prior the lateral scales are always fitted, so an ill-determined k_x widens the
#: intervals of the scales it trades off against (k_theta through the tilt mode's lateral
#: motion) instead of biasing them while held at the estimate.
PRIOR_SIGMA = {"k_x": 0.15, "c_x": 0.3}


@dataclass
class RunData:
    """One run prepared for the fit (post-latch, SI)."""

    id: str
    group: int
    t: np.ndarray
    ch0: np.ndarray
    ch1: np.ndarray
    frames: list[np.ndarray]  # per pose channel: indices into t of valid frames
    pose: list[np.ndarray]  # per pose channel: measured values at those frames
    k_est: np.ndarray  # (3,) chi-estimate (x, z, theta)
    M: np.ndarray  # (3, 3) rigid-body mass matrix about CJ
    mj: np.ndarray  # (3,) its diagonal (Eq. 2)
    cm_z: float
    m: float
    pre0: np.ndarray = None  # pre-latch noise segment of channel 0 (tared)
    pre1: np.ndarray = None

    @property
    def Fz(self) -> np.ndarray:
        return self.ch0 + self.ch1

    def Ty(self, b: float) -> np.ndarray:
        return 0.5 * b * (self.ch0 - self.ch1)

    def f_n(self, k_scale=(1.0, 1.0, 1.0)) -> np.ndarray:
        return np.sqrt(self.k_est * np.asarray(k_scale) / self.mj) / (2 * np.pi)


def _design_groups(designs: list[np.ndarray]) -> list[int]:
    keys: list[tuple] = []
    out = []
    for x in designs:
        key = tuple(np.round(np.asarray(x, float), 12))
        if key not in keys:
            keys.append(key)
        out.append(keys.index(key))
    return out


class FitProblem:
    """A campaign prepared for fitting, and the fit of hypotheses to it.

    Parameters
    ----------
    camp : Campaign
    max_ar_order : int
        Largest AR order of the load-cell noise model.
    """

    def __init__(self, camp: Campaign, max_ar_order: int = 8):
        self.camp = camp
        self.b = float(camp.b_lc)
        self.eta = float(camp.loss_factor)
        self.h = 1.0 / float(camp.load_rate)
        groups = _design_groups([r.design for r in camp.runs])
        self.n_groups = max(groups) + 1
        self.runs: list[RunData] = []
        seg0, seg1, pre_frames = [], [], [[], [], []]
        for r, g in zip(camp.runs, groups, strict=True):
            pre = np.flatnonzero(r.t < r.latch_time)
            half = pre[: max(8, len(pre) // 2)] if len(pre) >= 16 else pre
            if len(half) < 8:
                raise CalibrationDataError(
                    f"{camp.folder / 'campaign.yaml'}: run {r.id}: latch_time {r.latch_time!r}: "
                    "at least 16 samples before latch are needed to estimate the noise"
                )
            m0, m1 = float(np.mean(r.F_ch0[half])), float(np.mean(r.F_ch1[half]))
            seg0.append(r.F_ch0[half] - m0)
            seg1.append(r.F_ch1[half] - m1)
            for j in range(3):
                ok = pre[np.isfinite(r.pose[pre, j])]
                pre_frames[j].append((r.t[ok], r.pose[ok, j]))
            post = np.flatnonzero(r.t >= r.latch_time)
            t = r.t[post] - r.t[post[0]]
            if not np.allclose(t, np.arange(len(t)) * self.h, atol=1e-9 + 1e-6 * self.h):
                raise CalibrationDataError(
                    f"{camp.folder / 'campaign.yaml'}: sensors.load_rate = {camp.load_rate!r}: "
                    f"run {r.id}: the post-latch samples must be uniformly spaced at this rate"
                )
            frames, pose = [], []
            for j in range(3):
                ok = np.flatnonzero(np.isfinite(r.pose[post, j]))
                frames.append(ok)
                pose.append(r.pose[post][ok, j])
            mp = r.mass_properties()
            M = mp.mass_matrix()[np.ix_([0, 2, 4], [0, 2, 4])]
            k = model.stiffness(r.design, extrapolate=True).as_array()[0][[0, 2, 4]]
            self.runs.append(
                RunData(
                    r.id,
                    g,
                    t,
                    r.F_ch0[post] - m0,
                    r.F_ch1[post] - m1,
                    frames,
                    pose,
                    k,
                    M,
                    np.diagonal(M).copy(),
                    float(np.asarray(r.cm_offset)[2]),
                    float(r.mass),
                    r.F_ch0[half] - m0,
                    r.F_ch1[half] - m1,
                )
            )
        self.noise: tuple[ARNoise, ARNoise] = (
            fit_ar(seg0, max_ar_order),
            fit_ar(seg1, max_ar_order),
        )
        self.pose_sigma = np.array([camera_sigma(pre_frames[j], _POSE_FLOOR[j]) for j in range(3)])
        p0, p1 = self.noise[0].order, self.noise[1].order
        self.n = sum(
            len(rd.t)
            - p0
            + len(rd.t)
            - p1
            + sum(len(f) for f in rd.frames)
            + len(rd.pre0)
            - p0
            + len(rd.pre1)
            - p1
            for rd in self.runs
        )
        #: linear nuisance parameters profiled out of every fit: per run the two
        #: load-cell zeros (shared by the pre- and post-latch records) and the
        #: three camera offsets
        self.n_fixed = 5 * len(camp.runs)
        #: per effect, a second solution the data cannot reject (see selection):
        #: ``{param: (value, se[, (lo, hi) hull of several solutions' intervals])}``
        self.alternatives: dict[str, dict] = {}
        #: per such effect, the log scales ``{name: (value, se)}`` of the other solution
        #: (or a list of them, one per other solution)
        self.alternative_scales: dict[str, dict | list[dict]] = {}
        #: per effect, the profile likelihood of its parameter (:mod:`.profile`): the record
        #: and, per point of the path inside the region, ``{log scale: (value, width)}``
        self.profiles: dict[str, dict] = {}
        self.profile_scales: dict[str, list[dict]] = {}
        #: parameters held at a value, out of the fitted ones (a linear fit only: the path
        #: of :func:`.profile.trace`)
        self.held: dict[str, float] = {}
        #: bounds of a fit narrower than the parameter's (one sign of a CM shift at a time)
        self.search_bounds: dict[str, tuple[float, float]] = {}
        #: law-form alternative of the nonlinear fits (:mod:`.modelform`): fixed constants
        #: (``peak_exponent`` of the friction peak; default 2, the fit's Lorentzian) and
        #: free parameters beyond the library's (the quintic ``gamma_z``, ``gamma_theta``)
        self.law_form: dict[str, float] = {}
        self.form_params: tuple = ()
        #: per kept nonlinear effect, the log scales ``{name: (value, se)}`` of each law form
        #: the data do not reject (:func:`.modelform.apply_forms`); the intervals reach them
        self.model_form_scales: dict[str, list[dict]] = {}
        self._nuisance: list[np.ndarray] | None = None  # per run orthonormal residual columns
        self.lens = np.array([len(rd.t) for rd in self.runs], np.int64)
        self.tpad = np.zeros((len(self.runs), int(self.lens.max())))
        for i, rd in enumerate(self.runs):
            self.tpad[i, : len(rd.t)] = rd.t
        self.data = [self._data_vector(rd) for rd in self.runs]
        self._Qzero = [self._zero_basis(rd) for rd in self.runs]
        self._Q = self._Qzero
        self._yproj, self._yproj_for = None, None

    # ------------------------------------------------------------ names, bounds
    def scale_names(self) -> list[str]:
        sfx = (lambda g: "") if self.n_groups == 1 else (lambda g: f"[{g}]")
        return [f"log_{s}{sfx(g)}" for g in range(self.n_groups) for s in SCALES]

    def _scale_of(self, p: dict, s: str, g: int) -> float:
        key = f"log_{s}" if self.n_groups == 1 else f"log_{s}[{g}]"
        return float(np.exp(p.get(key, 0.0)))

    def outer_names(
        self, effects: tuple[str, ...], linear: bool, update: bool = True, hold=frozenset()
    ):
        """Names of the outer (iterated) parameters of a fit of ``effects``.

        The bias loads of a linear fit are solved by its inner least squares; held
        parameters (:attr:`held`, ``hold``) are not fitted.
        """
        names = self.scale_names() if update else []
        for e in effects:
            names += [
                n
                for n in EFFECTS[e].param_names
                if n not in self.held and n not in hold and not (linear and n in BIAS_PARAMS)
            ]
        if not linear:
            names += [q.name for q in self.form_params]
        return names

    def _param(self, name: str):
        for q in [*(q for e in EFFECTS.values() for q in e.params), *self.form_params]:
            if q.name == name:
                return q
        raise KeyError(name)

    @staticmethod
    def prior_sigma(name: str) -> float | None:
        """Prior sigma of the log scale ``name`` (``log_k_x[0]`` ...), None: no prior."""
        if not name.startswith("log_"):
            return None
        return PRIOR_SIGMA.get(name[4:].split("[", 1)[0])

    def priors(self, names: list[str]):
        """``(index, 1/sigma)`` of the outer parameters with a prior, as arrays."""
        idx = [j for j, n in enumerate(names) if self.prior_sigma(n) is not None]
        w = np.array([1.0 / self.prior_sigma(names[j]) for j in idx])
        return np.array(idx, np.int64), w

    def bounds(self, name: str) -> tuple[float, float]:
        if name.startswith("log_"):
            return (-_LOG_BOUND, _LOG_BOUND)
        return self._param(name).bounds

    def unit(self, name: str) -> float:
        if name.startswith("log_"):
            return _SCALE_UNIT
        return self._param(name).step

    def start(self, name: str) -> float:
        if name.startswith("log_"):
            return 0.0
        q = self._param(name)
        if q.start is not None:
            return q.start
        return null_value(q, self.eta) + 2 * q.step

    # ------------------------------------------------------------ physics
    def physics(self, rd: RunData, p: dict):
        """Mass matrix, k, c, cubic coefficients and friction levels of one run."""
        g = rd.group
        ks = np.array([self._scale_of(p, s, g) for s in ("k_x", "k_z", "k_theta")])
        cs = np.array([self._scale_of(p, s, g) for s in ("c_x", "c_z", "c_theta")])
        k = rd.k_est * ks
        M = self.mass_matrix(rd, p.get("delta_cm_z", 0.0))
        mj = np.diagonal(M)
        eta = np.full(3, self.eta)
        if "eta_10" in p:
            f = np.sqrt(k / mj) / (2 * np.pi)
            eta = np.maximum(self.eta + (p["eta_10"] - self.eta) * np.log10(f), 0.0)
        c = eta * np.sqrt(k * mj) * cs
        beta = np.array([0.0, p.get("beta_z", 0.0), p.get("beta_theta", 0.0)])
        fc = np.array([0.0, p.get("F_c", 0.0), p.get("T_c", 0.0)])
        return M, k, c, beta, fc

    @staticmethod
    def friction_peak(p: dict, R: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Static friction peak and sign width per run and DoF, (R, 3) each.

        The peak's ratio and velocity scale, and the velocity over which the friction's
        sign is smoothed (:data:`.effects.V_EPS` where the fit has no width).
        """
        fs = np.tile([0.0, p.get("s_z", 0.0), p.get("s_theta", 0.0)], (R, 1))
        vs = np.tile([1.0, p.get("v_s", 1.0) or 1.0, p.get("w_s", 1.0) or 1.0], (R, 1))
        ve = np.tile(
            [
                FIT_V_EPS[0],
                p.get("v_eps", 0.0) or FIT_V_EPS[1],
                p.get("w_eps", 0.0) or FIT_V_EPS[2],
            ],
            (R, 1),
        )
        return fs, vs, ve

    def law_arrays(self, p: dict, R: int) -> tuple[np.ndarray, np.ndarray]:
        """Quintic coefficients and friction-peak exponents per run and DoF, (R, 3) each.

        Zero and 2 (the fit's cubic and Lorentzian laws) unless a law-form alternative
        (:attr:`law_form`, :attr:`form_params`) sets them.
        """
        gam = np.tile([0.0, p.get("gamma_z", 0.0), p.get("gamma_theta", 0.0)], (R, 1))
        pe = np.full((R, 3), float(self.law_form.get("peak_exponent", 2.0)))
        return gam, pe

    @staticmethod
    def mass_matrix(rd: RunData, shift: float = 0.0) -> np.ndarray:
        """Rigid-body mass matrix (x, z, theta) about CJ with the CM moved by ``shift`` along z.

        ``M[x, theta] = m d`` and ``M[theta, theta] = I_y^CM + m (d^2 + c_x^2)`` follow the
        offset ``d``; ``I_y^CM`` is kept, so ``det = m^2 I_y^CM > 0`` (positive definite).
        """
        if shift == 0.0:
            return rd.M
        d = rd.cm_z + shift
        M = rd.M.copy()
        M[0, 2] = M[2, 0] = rd.m * d
        M[2, 2] = rd.M[2, 2] + rd.m * (d * d - rd.cm_z * rd.cm_z)
        return M

    def channels(self, Fz, Ty, p):
        """Load-cell channels (Eq. 20 inverted) with the gain mismatch of channel 0."""
        ch0 = (0.5 * Fz + Ty / self.b) * (1.0 + p.get("g", 0.0))
        ch1 = 0.5 * Fz - Ty / self.b
        return ch0, ch1

    # ------------------------------------------------------------ residual space
    def _to_space(self, rd: RunData, ch0, ch1, q, pre=None):
        """Stack whitened load channels, scaled demeaned camera frames, pre-latch noise.

        ``ch0``, ``ch1`` (T, ...) and ``q`` (T, 3, ...) share trailing axes;
        ``pre`` is the pair of pre-latch segments (data only; the model
        predicts zero load there, up to the channel zeros).
        """
        a0, a1 = self.noise
        parts = [a0.whiten(ch0, axis=0), a1.whiten(ch1, axis=0)]
        for j in range(3):
            v = q[rd.frames[j], j]
            if len(v):
                v = (v - v.mean(axis=0)) / self.pose_sigma[j]
            parts.append(v)
        trail = ch0.shape[1:]
        for seg, a in zip((rd.pre0, rd.pre1), (a0, a1), strict=True):
            if pre is None:
                parts.append(np.zeros((len(seg) - a.order,) + trail))
            else:
                parts.append(a.whiten(pre[0] if a is a0 else pre[1], axis=0))
        return np.concatenate(parts, axis=0)

    def rows(self, rd: RunData, ch0, ch1, q) -> np.ndarray:
        """:meth:`_to_space` of model columns (``ch0``, ``ch1`` (T, m), ``q`` (T, 3, m); the
        pre-latch rows zero), compiled (:func:`.sensitivity.assemble_rows`)."""
        a0, a1 = self.noise
        return assemble_rows(
            np.ascontiguousarray(ch0),
            np.ascontiguousarray(ch1),
            np.ascontiguousarray(q),
            a0.a,
            a0.sigma,
            a1.a,
            a1.sigma,
            rd.frames[0],
            rd.frames[1],
            rd.frames[2],
            self.pose_sigma,
            len(rd.pre0) - a0.order,
            len(rd.pre1) - a1.order,
        )

    def data_projected(self, i: int) -> np.ndarray:
        """The data vector of run ``i`` projected off the zero (and nuisance) columns
        (cached per projection basis)."""
        if self._yproj_for is not self._Q:
            self._yproj = [self.project(self.data[j], j) for j in range(len(self.runs))]
            self._yproj_for = self._Q
        return self._yproj[i]

    def _data_vector(self, rd: RunData) -> np.ndarray:
        T = len(rd.t)
        q = np.zeros((T, 3))
        for j in range(3):
            q[rd.frames[j], j] = rd.pose[j]
        return self._to_space(rd, rd.ch0, rd.ch1, q, pre=(rd.pre0, rd.pre1))

    def _zero_basis(self, rd: RunData) -> np.ndarray:
        """Orthonormal columns of the two channel zeros (pre- and post-latch rows)."""
        a0, a1 = self.noise
        T = len(rd.t)
        one = np.ones(T)
        z = np.zeros(T)
        q0 = np.zeros((T, 3))
        c0 = self._to_space(rd, one, z, q0, pre=(np.ones(len(rd.pre0)), np.zeros(len(rd.pre1))))
        c1 = self._to_space(rd, z, one, q0, pre=(np.zeros(len(rd.pre0)), np.ones(len(rd.pre1))))
        return np.linalg.qr(np.column_stack([c0, c1]))[0]

    @property
    def nuisance(self):
        """Extra per-run residual columns projected out of every fit (None: none)."""
        return self._nuisance

    @nuisance.setter
    def nuisance(self, cols):
        self._nuisance = cols
        if cols is None:
            self._Q = self._Qzero
        else:
            self._Q = [
                np.linalg.qr(np.hstack([Z, B]))[0] for Z, B in zip(self._Qzero, cols, strict=True)
            ]

    def project(self, a: np.ndarray, i: int) -> np.ndarray:
        Q = self._Q[i]
        return a - Q @ (Q.T @ a)

    def _split(self, rd: RunData, v: np.ndarray) -> dict:
        n0 = len(rd.t) - self.noise[0].order
        n1 = len(rd.t) - self.noise[1].order
        out = {"F_ch0": v[:n0], "F_ch1": v[n0 : n0 + n1]}
        o = n0 + n1
        for j, name in enumerate(("x", "z", "theta")):
            m = len(rd.frames[j])
            out[name] = v[o : o + m]
            o += m
        return out

    # ------------------------------------------------------------ linear model
    def linear_solve(self, p: dict, effects: tuple[str, ...], detail: bool = False):
        """Variable projection: residual with the linear parameters solved."""
        vp = vpfit.solve_vp(self, p, effects)
        if not detail:
            return vp.r
        return vp.r, vp.coef, vp.blocks, vp.raw

    # ------------------------------------------------------------ nonlinear model
    def nl_arrays(self, p: dict, ic: np.ndarray, bias: bool):
        R = len(self.runs)
        Ms = np.empty((R, 3, 3))
        ks, cs, bs, fcs = (np.empty((R, 3)) for _ in range(4))
        fs = np.zeros((R, 3))
        for i, rd in enumerate(self.runs):
            Ms[i], ks[i], cs[i], bs[i], fcs[i] = self.physics(rd, p)
            if bias:
                fs[i, 1:] = (p.get("F_z", 0.0), p.get("T_y", 0.0))
        q0s = np.ascontiguousarray(ic[:, :3])
        v0s = np.ascontiguousarray(ic[:, 3:])
        return Ms, ks, cs, bs, fcs, fs, q0s, v0s

    def nl_simulate(self, p, ic, bias, substeps, pattern=None):
        """Loads (R, Tmax, 3) and deflections of every run (compiled RK4).

        ``pattern`` (R, Tmax) int: substeps per sample (zeros are chosen where the
        friction switches and written, positive counts used as given:
        :func:`.forward.integrate_stribeck`); None: chosen afresh.
        """
        Ms, ks, cs, bs, fcs, fs, q0s, v0s = self.nl_arrays(p, ic, bias)
        ps, vs, ve = self.friction_peak(p, len(self.runs))
        gam, pe = self.law_arrays(p, len(self.runs))
        if pattern is None:
            pattern = np.zeros(self.tpad.shape, np.int64)
        return integrate_many_form(
            Ms,
            ks,
            cs,
            bs,
            gam,
            fcs,
            ps,
            vs,
            pe,
            ve,
            fs,
            q0s,
            v0s,
            self.tpad,
            self.lens,
            substeps,
            pattern,
        )

    def nl_residual(self, p, ic, bias, substeps, detail=False, pattern=None):
        loads, defl = self.nl_simulate(p, ic, bias, substeps, pattern)
        out, raw = [], []
        for i, rd in enumerate(self.runs):
            T = len(rd.t)
            L, Q = loads[i, :T], defl[i, :T]
            ch0, ch1 = self.channels(L[:, 1], L[:, 2], p)
            pred = self._to_space(rd, ch0, ch1, Q)
            out.append(self.project(self.data[i] - pred, i))
            if detail:
                raw.append((ch0, ch1, Q, L))
        r = np.concatenate(out)
        return (r, raw) if detail else r

    # ------------------------------------------------------------ fitting
    def fit(
        self,
        effects: tuple[str, ...],
        start: dict | None = None,
        *,
        update: bool = True,
        max_nfev: int | None = None,
        tol: float = 1e-7,
        hold: dict | None = None,
    ) -> Fit:
        """Fit ``effects`` (with the parameter update unless ``update=False``).

        ``start`` maps internal parameter names to start values (e.g. the
        converged values of the current model); missing ones start at the
        library's start values. ``hold`` maps shape parameters of nonlinear effects to
        the values they are held at (not fitted; the fit's ``held``).
        """
        effects = tuple(effects)
        linear = all(EFFECTS[e].linear for e in effects)
        own = {q.name for e in effects for q in EFFECTS[e].params}
        hold = {
            n: v for n, v in {**(start or {}).get("held", {}), **(hold or {})}.items() if n in own
        }
        if self.held and not linear:
            raise ValueError(f"held parameters {sorted(self.held)} need a linear fit")
        if linear:
            return vpfit.fit_linear(self, effects, start or {}, update, max_nfev or 30, tol)
        return nlfit.fit_nonlinear(
            self, effects, start or {}, update, max_nfev or 15, tol, dict(hold or {})
        )

    def start_vector(self, names, start):
        x0, lo, hi, u = [], [], [], []
        for n in names:
            b = self.search_bounds.get(n) or self.bounds(n)
            un = self.unit(n)
            v = float(start.get(n, self.start(n)))
            w = 1e-6 * (b[1] - b[0])
            x0.append(np.clip(v, b[0] + w, b[1] - w) / un)
            lo.append(b[0] / un)
            hi.append(b[1] / un)
            u.append(un)
        return np.array(x0), np.array(lo), np.array(hi), np.array(u)

    def covariance(self, J, r, gram=None):
        dof = max(1, len(r) - J.shape[1])
        s2 = max(1.0, float(r @ r) / dof)  # inflate when the model does not fit to noise
        JtJ = J.T @ J if gram is None else gram
        d = np.sqrt(np.maximum(np.diag(JtJ), 1e-300))
        C = np.linalg.pinv(JtJ / np.outer(d, d), rcond=1e-12) / np.outer(d, d)
        return C * s2

    def fill(self, fit: Fit, r: np.ndarray, raw, _):
        """Per-run predictions (physical units) and whitened residuals."""
        row = 0
        fit.pred, fit.wres = [], []
        for i, rd in enumerate(self.runs):
            n = len(self.data[i])
            fit.wres.append(self._split(rd, r[row : row + n]))
            row += n
            ch0, ch1, q, loads = raw[i]
            if ch0.ndim == 2:  # linear basis: combine with the solved coefficients
                c = np.r_[fit.ics[i] / IC_UNITS]
                for n in bias_params(fit.effects):
                    c = np.r_[c, fit.p[n] / BIAS_UNITS[n]]
                ch0, ch1 = ch0 @ c, ch1 @ c
                q = q @ c
            Fz = ch0 + ch1
            Ty = 0.5 * self.b * (ch0 - ch1)
            pose = []
            for j in range(3):
                fr = rd.frames[j]
                v = q[fr, j]
                if len(v):
                    v = v + (rd.pose[j].mean() - v.mean())
                pose.append(v)
            fit.pred.append({"F_ch0": ch0, "F_ch1": ch1, "F_z": Fz, "T_y": Ty, "pose": pose})

    # ------------------------------------------------------------ score test
    def score(self, fit: Fit, effect: str) -> float:
        """Score (Rao) statistic of adding ``effect`` to ``fit``, first order at its null.

        The candidate's columns ``d r / d theta`` (finite differences, initial
        conditions held) are projected off the span of the fit's Jacobian;
        ``g^T H^-1 g / s2`` with ``g`` their product with the residual and
        ``H`` their Gram matrix approximates the likelihood-ratio gain of the
        candidate without fitting it (exact for terms linear in their
        parameters).
        """
        bias = bool(bias_params((*fit.effects, effect)))
        p0 = dict(fit.p)
        cols = []
        for q in EFFECTS[effect].params:
            nv = null_value(q, self.eta) if q.name not in p0 else p0[q.name]
            p0[q.name] = nv
        r0 = self.nl_residual(p0, fit.ics, bias, 2)
        for q in EFFECTS[effect].params:
            h = q.step
            lo, hi = q.bounds
            if p0[q.name] + h > hi:
                h = -h
            r1 = self.nl_residual({**p0, q.name: p0[q.name] + h}, fit.ics, bias, 2)
            cols.append((r1 - r0) / h)
        D = np.column_stack(cols)
        Q = getattr(fit, "_qbasis", None)
        if Q is None and fit.jac is not None and fit.jac.shape[1]:
            J = fit.jac[: self.n]  # the data rows (the priors' rows follow)
            d = np.sqrt(np.maximum(np.sum(J * J, axis=0), 1e-300))
            Q, Rr = np.linalg.qr(J / d[None, :])
            keep = np.abs(np.diag(Rr)) > 1e-10 * np.abs(np.diag(Rr)).max()
            Q = Q[:, keep]
            fit._qbasis = Q
        if Q is not None:
            D = D - Q @ (Q.T @ D)
        g = D.T @ r0
        H = D.T @ D
        dof = max(1, fit.n - fit.n_params)
        s2 = max(1.0, fit.chi2 / dof)
        return float(g @ np.linalg.lstsq(H, g, rcond=1e-12)[0] / s2)
