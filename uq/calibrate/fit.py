"""Close the loop: fit the model to a campaign, analyse the residual, select effects.

Steps, over the post-latch window of every run (Sec. 5.2):

1. **Declared model**: chi-estimator stiffness, Eq. 8 damping with the
   declared loss factor, paper fidelity, the campaign's mass properties.
   Initial deflections and velocities are nuisance parameters; the response
   is linear in them, so they are fitted by linear least squares.
2. **Parameter update**: scale factors on k and c of z and theta, shared by
   all runs (variable projection: the initial conditions are re-solved by
   linear least squares inside the nonlinear fit).
3. **Residual analysis**: mean, spectrum, envelope decay, amplitude and
   frequency dependence across runs, cross-talk, whiteness against the
   noise floor estimated from the pre-contact part of each record.
4. **Forward selection** over the effect library: each candidate is fitted
   with the rest; it is kept when it lowers BIC by more than ``margin`` and
   its confidence interval excludes the null value; repeated until no
   candidate helps. Candidates that the campaign cannot tell apart are
   reported as confounded, not guessed.
5. If the final residual is still structured (not white at the noise
   level), ``unexplained: true`` with the residual's signature.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy import signal
from scipy.optimize import least_squares

import model

from ..errors import CalibrationDataError
from .campaign import Campaign
from .forward import integrate, integrate_many

__all__ = ["EFFECTS", "calibrate", "Hypothesis"]

#: The effect library: name -> [(parameter, unit, null value or None for "declared eta")].
EFFECTS: dict[str, list[tuple[str, str, float | None]]] = {
    "frequency_dependent_loss": [("eta_10", "-", None)],
    "cm_offset_coupling": [("kappa", "-", 0.0)],
    "bias_load": [("F_z", "N", 0.0), ("T_y", "N m", 0.0)],
    "cubic_stiffness": [("beta_z", "-", 0.0), ("beta_theta", "-", 0.0)],
    "coulomb_friction": [("F_c", "N", 0.0), ("T_c", "N m", 0.0)],
    "channel_gain_mismatch": [("g", "-", 0.0)],
}
NONLINEAR = {"cubic_stiffness", "coulomb_friction"}
_BOUNDS = {
    "eta_10": (0.0, 1.5),
    "kappa": (-1.0, 2.0),
    "F_z": (-1.0, 1.0),
    "T_y": (-0.1, 0.1),
    "beta_z": (-3.0, 3.0),
    "beta_theta": (-3.0, 3.0),
    "F_c": (-0.5, 0.5),
    "T_c": (-0.05, 0.05),
    "g": (-0.3, 0.3),
}
_SCALES = ("s_kz", "s_cz", "s_kt", "s_ct")
_Z = 1.959963984540054  # 95 % two-sided


@dataclass
class _RunData:
    t: np.ndarray
    Fz: np.ndarray
    Ty: np.ndarray
    k: np.ndarray  # chi-estimate (x, z, theta)
    M: np.ndarray  # rigid-body 3x3 about CJ
    mj: np.ndarray  # diagonal masses (Eq. 2)
    f_n: np.ndarray  # declared natural frequencies [Hz]


@dataclass
class Hypothesis:
    effects: tuple[str, ...]
    update: bool = True


@dataclass
class Fit:
    hyp: Hypothesis
    names: list[str]
    values: np.ndarray
    se: np.ndarray
    chi2: float
    n: int
    n_params: int
    residual: list[tuple[np.ndarray, np.ndarray]]  # per run (r_Fz, r_Ty), N and N m
    prediction: list[tuple[np.ndarray, np.ndarray]]
    ics: np.ndarray
    extra: dict = field(default_factory=dict)

    @property
    def bic(self) -> float:
        return self.chi2 + self.n_params * np.log(self.n)

    def param(self, name: str) -> float:
        return float(self.values[self.names.index(name)])


class Calibrator:
    """Fits hypotheses to one campaign."""

    def __init__(self, camp: Campaign, substeps: int = 1):
        self.camp = camp
        self.b = camp.b_lc
        self.substeps = substeps
        self.runs: list[_RunData] = []
        s0, s1 = [], []
        for r in camp.runs:
            pre = r.t < r.latch_time
            half = np.flatnonzero(pre)[: max(10, int(pre.sum()) // 2)]
            for arr, acc in ((r.F_ch0, s0), (r.F_ch1, s1)):
                d = np.diff(arr[half])
                acc.append(1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(2.0))
            post = r.t >= r.latch_time
            t = r.t[post] - r.t[post][0]
            Fz = r.F_ch0[post] + r.F_ch1[post]
            Ty = 0.5 * self.b * (r.F_ch0[post] - r.F_ch1[post])
            mp = r.mass_properties()
            M = mp.mass_matrix()[np.ix_([0, 2, 4], [0, 2, 4])]
            k = model.stiffness(r.design, extrapolate=True).as_array()[0][[0, 2, 4]]
            mj = np.diagonal(M).copy()
            self.runs.append(_RunData(t, Fz, Ty, k, M, mj, np.sqrt(k / mj) / (2 * np.pi)))
        self.sigma_ch = (float(np.median(s0)), float(np.median(s1)))
        sc = np.hypot(*self.sigma_ch)
        self.sigma = (sc, 0.5 * self.b * sc)  # noise of F_z and T_y
        self.n = sum(2 * len(r.t) for r in self.runs)
        self.nuisance: list[np.ndarray] | None = None  # per run, orthonormal (2T, q) columns
        self._lens = np.array([len(r.t) for r in self.runs], np.int64)
        self._tpad = np.zeros((len(self.runs), int(self._lens.max())))
        for i, r in enumerate(self.runs):
            self._tpad[i, : len(r.t)] = r.t
        # exact linear solutions on a common uniform grid (the records' own rate)
        self._tgrid = np.arange(int(self._lens.max())) / camp.load_rate
        for r in self.runs:
            if not np.allclose(r.t, self._tgrid[: len(r.t)], atol=1e-9 + 1e-6 / camp.load_rate):
                raise CalibrationDataError(
                    f"{camp.folder / 'campaign.yaml'}: sensors.load_rate = {camp.load_rate!r}: "
                    "the post-latch samples of every run must be uniformly spaced at this rate"
                )

    # ---------------------------------------------------------------- model
    def _physics(self, rd: _RunData, p: dict):
        k = rd.k * np.array([1.0, p.get("s_kz", 1.0), p.get("s_kt", 1.0)])
        eta = np.full(3, self.camp.loss_factor)
        if "eta_10" in p:
            f = np.sqrt(k / rd.mj) / (2 * np.pi)
            eta = np.maximum(
                self.camp.loss_factor + (p["eta_10"] - self.camp.loss_factor) * np.log10(f), 0.0
            )
        c = eta * np.sqrt(k * rd.mj) * np.array([1.0, p.get("s_cz", 1.0), p.get("s_ct", 1.0)])
        M = np.diag(rd.mj).astype(float)
        kap = p.get("kappa", 0.0)
        M[0, 2] = M[2, 0] = kap * rd.M[0, 2]
        beta = np.array([0.0, p.get("beta_z", 0.0), p.get("beta_theta", 0.0)])
        fc = np.array([0.0, p.get("F_c", 0.0), p.get("T_c", 0.0)])
        return M, k, c, beta, fc

    def _measured(self, Fz, Ty, p):
        g = p.get("g", 0.0)
        if g == 0.0:
            return Fz, Ty
        ch0 = (0.5 * Fz + Ty / self.b) * (1.0 + g)
        ch1 = 0.5 * Fz - Ty / self.b
        return ch0 + ch1, 0.5 * self.b * (ch0 - ch1)

    def _simulate(self, rd, p, q0, v0, f=(0.0, 0.0)):
        M, k, c, beta, fc = self._physics(rd, p)
        loads, _ = integrate(
            M, k, c, beta, fc, np.array([0.0, f[0], f[1]]), q0, v0, rd.t, self.substeps
        )
        return self._measured(loads[:, 1], loads[:, 2], p)

    # ---------------------------------------------------------------- fitting
    _IC_UNITS = (1e-3, 1e-2, 1e-3, 1e-2, 1e-2, 1e-1)  # z0, vz0, th0, vth0, x0, vx0

    def _linear_solve(self, p: dict, effects: tuple[str, ...]):
        """Inner LS: ICs per run (and shared bias); return residuals, coefficients, A."""
        nb = 6 if "cm_offset_coupling" in effects else 4
        bias = "bias_load" in effects
        ncase = nb + (2 if bias else 0)
        R = len(self.runs)
        J = R * ncase
        Ms = np.empty((J, 3, 3))
        ks, cs, bs, fcs = (np.empty((J, 3)) for _ in range(4))
        fs, q0s, v0s = (np.zeros((J, 3)) for _ in range(3))
        dof = (1, 1, 2, 2, 0, 0)  # z0, vz0, th0, vth0, x0, vx0
        for i, rd in enumerate(self.runs):
            M, k, c, beta, fc = self._physics(rd, p)
            for j in range(ncase):
                a = i * ncase + j
                Ms[a], ks[a], cs[a], bs[a], fcs[a] = M, k, c, beta, fc
                if j < nb:
                    (q0s if j % 2 == 0 else v0s)[a, dof[j]] = self._IC_UNITS[j]
                else:
                    fs[a, 1 + (j - nb)] = 1.0 if j == nb else 0.01
        loads = self._exact_loads(Ms, ks, cs, fs, q0s, v0s, "cm_offset_coupling" in effects)
        sF, sT = self.sigma
        ncols = nb * R + (2 if bias else 0)
        G = np.zeros((ncols, ncols))
        h = np.zeros(ncols)
        blocks = []
        for i, rd in enumerate(self.runs):
            T = len(rd.t)
            L = loads[i * ncase : (i + 1) * ncase, :T]
            Fz, Ty = self._measured(L[:, :, 1].T, L[:, :, 2].T, p)  # (T, ncase)
            A = self._proj(np.vstack([Fz / sF, Ty / sT]), i)
            y = self._proj(np.r_[rd.Fz / sF, rd.Ty / sT], i)
            cols = list(range(i * nb, (i + 1) * nb)) + ([ncols - 2, ncols - 1] if bias else [])
            G[np.ix_(cols, cols)] += A.T @ A
            h[cols] += A.T @ y
            blocks.append((A, y, cols))
        # scaled normal equations (columns are O(1) after the unit scaling)
        d = np.sqrt(np.maximum(np.diag(G), 1e-300))
        coef = np.linalg.lstsq(G / np.outer(d, d), h / d, rcond=1e-12)[0] / d
        r = np.concatenate([y - A @ coef[cols] for A, y, cols in blocks])
        self._last_blocks = (blocks, ncols)
        return r, coef, None, nb, bias

    def _exact_loads(self, Ms, ks, cs, fs, q0s, v0s, coupled):
        """Joint loads (J, Tmax, 3) of linear cases from the exact solution of
        :func:`model.time_response` (closed form / modal, no time stepping).

        The mass matrix Ms (3x3 over x, z, theta) is realised as a rigid body:
        the coupling term M_x,theta = m d_eff with the CM at d_eff on the axis
        and the inertia about the CM chosen so that M_theta,theta is kept.
        """
        J = len(Ms)
        m = Ms[:, 0, 0]
        d_eff = Ms[:, 0, 2] / m  # M[x, theta] = m * cm_z for a CM on the z axis
        I_y = Ms[:, 2, 2] - m * d_eff**2
        mom = np.stack([I_y, I_y, 0.5 * I_y], axis=1)  # x/z moments do not enter the planar model
        mp = model.MassProperties.from_principal(
            m, mom, np.stack([np.zeros(J), np.zeros(J), d_eff], axis=1)
        )
        k6 = np.stack([ks[:, 0], ks[:, 0], ks[:, 1], ks[:, 2], ks[:, 2], ks[:, 2]], axis=1)
        c6 = np.stack([cs[:, 0], cs[:, 0], cs[:, 1], cs[:, 2], cs[:, 2], cs[:, 2]], axis=1)
        z = np.zeros(J)
        cond = model.Conditions(
            velocity=np.stack([v0s[:, 0], z, v0s[:, 1], z, v0s[:, 2], z], axis=1),
            displacement=np.stack([q0s[:, 0], z, q0s[:, 1], z, q0s[:, 2], z], axis=1),
            force=np.stack([fs[:, 0], z, fs[:, 1]], axis=1),
            torque=np.stack([z, fs[:, 2], z], axis=1),
        )
        h = model.time_response(
            model.Stiffness.from_array(k6),
            mp,
            cond,
            self._tgrid,
            fidelity="rigid-body" if coupled else "paper",
            damping_coefficients=c6,
        )
        return np.swapaxes(h.load, 1, 2)  # (J, T, 3) over x, z, theta

    def _dense_A(self):
        blocks, ncols = self._last_blocks
        rows = sum(len(y) for _, y, _ in blocks)
        A = np.zeros((rows, ncols))
        row = 0
        for Ab, y, cols in blocks:
            A[row : row + len(y), cols] = Ab
            row += len(y)
        return A

    def _outer_names(self, hyp: Hypothesis, linear: bool):
        names = list(_SCALES) if hyp.update else []
        for e in hyp.effects:
            for pname, _, _ in EFFECTS[e]:
                if linear and e == "bias_load":
                    continue  # solved by the inner linear least squares
                names.append(pname)
        return names

    def _start(self, name):
        if name.startswith("s_"):
            return 1.0
        if name == "eta_10":
            return self.camp.loss_factor + 0.02
        if name == "kappa":
            return 0.05
        if name in ("beta_z", "beta_theta"):
            return 0.05
        if name == "F_c":
            return 0.005
        if name == "T_c":
            return 0.0002
        return 0.0

    def fit(self, hyp: Hypothesis, start: dict | None = None) -> Fit:
        linear = not (set(hyp.effects) & NONLINEAR)
        names = self._outer_names(hyp, linear)
        x0 = np.array([(start or {}).get(n, self._start(n)) for n in names], float)
        lo = np.array([_BOUNDS.get(n, (0.3, 3.0))[0] for n in names])
        hi = np.array([_BOUNDS.get(n, (0.3, 3.0))[1] for n in names])
        x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
        if linear:

            def fun(x):
                return self._linear_solve(dict(zip(names, x, strict=True)), hyp.effects)[0]

            if names:
                res = least_squares(
                    fun,
                    x0,
                    bounds=(lo, hi),
                    x_scale="jac",
                    diff_step=1e-5,
                    xtol=1e-8,
                    ftol=1e-8,
                    max_nfev=30,
                )
                x, J = res.x, res.jac
            else:
                x, J = x0, np.zeros((self.n, 0))
            p = dict(zip(names, x, strict=True))
            r, coef, _, nb, bias = self._linear_solve(p, hyp.effects)
            A = self._dense_A()
            all_names = names + (["F_z", "T_y"] if bias else [])
            full_J = np.hstack([J, A[:, -2:] if bias else np.zeros((len(r), 0))])
            ics = coef[: nb * len(self.runs)].reshape(len(self.runs), nb) * np.array(
                self._IC_UNITS[:nb]
            )
            vals = np.r_[x, coef[-2:] * np.array([1.0, 0.01])] if bias else x
            n_ic = nb * len(self.runs)
            # covariance of the outer parameters with the initial conditions profiled out
            if full_J.shape[1]:
                # the bias columns must be orthogonalised against the IC columns too
                Aic = A[:, :n_ic]
                Q, _ = np.linalg.qr(Aic)
                Jp = full_J - Q @ (Q.T @ full_J)
                se = self._se(Jp, r)
                if bias:
                    se[-2:] *= np.array([1.0, 0.01])
            else:
                se = np.zeros(0)
            n_params = len(all_names) + n_ic
        else:
            # nonlinear effects: initial conditions become outer parameters
            base = self.fit(
                Hypothesis(tuple(e for e in hyp.effects if e not in NONLINEAR), hyp.update), start
            )
            ic0 = base.ics
            nb = ic0.shape[1]
            n_runs = len(self.runs)
            bias = "bias_load" in hyp.effects
            x0 = np.array(
                [
                    base.values[base.names.index(n)]
                    if n in base.names
                    else (start or {}).get(n, self._start(n))
                    for n in names
                ]
            )
            x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
            units = np.tile(np.array(self._IC_UNITS[:nb]), n_runs)
            xf = np.r_[x0, ic0.ravel() / units]
            lof = np.r_[lo, np.full(nb * n_runs, -np.inf)]
            hif = np.r_[hi, np.full(nb * n_runs, np.inf)]
            ng = len(names)

            def fun(xx):
                p = dict(zip(names, xx[:ng], strict=True))
                ic = (xx[ng:] * units).reshape(n_runs, nb)
                return self._nl_residual(p, ic, bias)

            # sparsity: the ICs of a run only touch that run's residuals
            sizes = [2 * len(rd.t) for rd in self.runs]
            S = np.zeros((sum(sizes), len(xf)), bool)
            S[:, :ng] = True
            row = 0
            for i, sz in enumerate(sizes):
                S[row : row + sz, ng + i * nb : ng + (i + 1) * nb] = True
                row += sz
            res = least_squares(
                fun,
                xf,
                bounds=(lof, hif),
                jac_sparsity=S,
                x_scale="jac",
                diff_step=1e-5,
                xtol=1e-8,
                ftol=1e-8,
                max_nfev=25,
            )
            r = res.fun
            J = res.jac.toarray() if hasattr(res.jac, "toarray") else res.jac
            se_all = self._se(J, r)
            x = res.x[:ng]
            all_names, vals, se = names, x, se_all[:ng]
            ics = (res.x[ng:] * units).reshape(n_runs, nb)
            n_params = len(names) + nb * n_runs
        # split residuals per run (physical units)
        p = dict(zip(all_names, vals, strict=True))
        resid, pred = [], []
        row = 0
        sF, sT = self.sigma
        for rd in self.runs:
            T = len(rd.t)
            rF, rT = r[row : row + T] * sF, r[row + T : row + 2 * T] * sT
            resid.append((rF, rT))
            pred.append((rd.Fz - rF, rd.Ty - rT))
            row += 2 * T
        return Fit(
            hyp,
            all_names,
            np.asarray(vals, float),
            np.asarray(se, float),
            float(r @ r),
            self.n,
            n_params,
            resid,
            pred,
            ics,
            {"p": p},
        )

    def _nl_residual(self, p, ic, bias):
        sF, sT = self.sigma
        f = (p.get("F_z", 0.0), p.get("T_y", 0.0)) if bias else (0.0, 0.0)
        R = len(self.runs)
        Ms = np.empty((R, 3, 3))
        ks, cs, bs, fcs = (np.empty((R, 3)) for _ in range(4))
        fs, q0s, v0s = (np.zeros((R, 3)) for _ in range(3))
        for i, rd in enumerate(self.runs):
            Ms[i], ks[i], cs[i], bs[i], fcs[i] = self._physics(rd, p)
            fs[i, 1:] = f
            q0s[i] = (ic[i, 4] if ic.shape[1] > 4 else 0.0, ic[i, 0], ic[i, 2])
            v0s[i] = (ic[i, 5] if ic.shape[1] > 4 else 0.0, ic[i, 1], ic[i, 3])
        loads = integrate_many(
            Ms, ks, cs, bs, fcs, fs, q0s, v0s, self._tpad, self._lens, self.substeps
        )
        out = []
        for i, rd in enumerate(self.runs):
            T = len(rd.t)
            Fz, Ty = self._measured(loads[i, :T, 1], loads[i, :T, 2], p)
            out.append(self._proj(np.r_[(rd.Fz - Fz) / sF, (rd.Ty - Ty) / sT], i))
        return np.concatenate(out)

    def _proj(self, a, i):
        """Project the nuisance component of run ``i`` out of ``a`` (variable projection)."""
        if self.nuisance is None:
            return a
        Q = self.nuisance[i]
        return a - Q @ (Q.T @ a)

    def set_line_nuisance(self, fit: Fit, f0: float) -> dict:
        """Model a damped oscillation at ~f0 in both channels as a nuisance component.

        Its frequency and damping are estimated from ``fit``'s residual (pooled
        over runs and channels, grid search with amplitudes by least squares);
        its amplitude and phase are free per run and channel and are projected
        out of every later fit, so no library effect is used to absorb it.
        """
        sF, sT = self.sigma
        best = (np.inf, f0, 0.0)
        for f in np.linspace(f0 - 1.0, f0 + 1.0, 41):
            for zeta in np.geomspace(1e-3, 0.3, 30):
                w = 2 * np.pi * f
                rss = 0.0
                for (rF, rT), rd in zip(fit.residual, self.runs, strict=True):
                    e = np.exp(-zeta * w * rd.t)
                    B = np.column_stack([e * np.cos(w * rd.t), e * np.sin(w * rd.t)])
                    for r, s in ((rF, sF), (rT, sT)):
                        c, *_ = np.linalg.lstsq(B, r / s, rcond=None)
                        rss += float(np.sum((r / s - B @ c) ** 2))
                if rss < best[0]:
                    best = (rss, f, zeta)
        _, f, zeta = best
        w = 2 * np.pi * f
        self.nuisance = []
        for rd in self.runs:
            T = len(rd.t)
            e = np.exp(-zeta * w * rd.t)
            B = np.zeros((2 * T, 4))
            B[:T, 0], B[:T, 1] = e * np.cos(w * rd.t), e * np.sin(w * rd.t)
            B[T:, 2], B[T:, 3] = B[:T, 0], B[:T, 1]
            self.nuisance.append(np.linalg.qr(B)[0])
        return {"frequency_Hz": float(f), "damping_ratio": float(zeta)}

    @staticmethod
    def _se(J, r):
        dof = max(1, len(r) - J.shape[1])
        s2 = max(1.0, float(r @ r) / dof)  # inflate when the model does not fit to noise
        try:
            cov = np.linalg.pinv(J.T @ J) * s2
        except np.linalg.LinAlgError:  # pragma: no cover
            return np.full(J.shape[1], np.inf)
        return np.sqrt(np.clip(np.diag(cov), 0, None))

    # ---------------------------------------------------------------- diagnostics
    def diagnostics(self, fit: Fit) -> dict:
        fs = self.camp.load_rate
        sF, sT = self.sigma
        out = {}
        for ch, idx, s in (("F_z", 0, sF), ("T_y", 1, sT)):
            r = [x[idx] for x in fit.residual]
            allr = np.concatenate(r)
            n = len(allr)
            chi2n = float(np.mean((allr / s) ** 2))
            psd = []
            for rr in r:
                f, P = signal.welch(rr / s, fs=fs, nperseg=min(512, len(rr)))
                psd.append(P)
            P = np.mean(psd, axis=0)
            k = int(np.argmax(P[1:]) + 1)
            ratio = float(P[k] / np.median(P[1:]))
            lag1 = float(np.mean([np.corrcoef(rr[:-1], rr[1:])[0, 1] for rr in r]))
            means = [float(np.mean(rr) / (s / np.sqrt(len(rr)))) for rr in r]
            out[ch] = {
                "chi2_per_sample": chi2n,
                "rms": float(np.sqrt(np.mean(allr**2))),
                "noise_sigma": s,
                "spectral_peak_Hz": float(f[k]),
                "spectral_peak_ratio": ratio,
                "lag1_autocorrelation": lag1,
                "mean_t_statistic_per_run": means,
                "samples": n,
            }
        # cross-talk: residual of one channel against the other's prediction
        xt = []
        for (rF, rT), (pF, pT) in zip(fit.residual, fit.prediction, strict=True):
            xt.append((float(np.corrcoef(rF, pT)[0, 1]), float(np.corrcoef(rT, pF)[0, 1])))
        out["cross_talk"] = {
            "corr_rFz_Ty": float(np.mean([a for a, _ in xt])),
            "corr_rTy_Fz": float(np.mean([b for _, b in xt])),
        }
        out["envelope"] = self._envelope_shape()
        out["amplitude_frequency"] = self._amplitude_frequency()
        f_z = [r.f_n[1] for r in self.runs]
        f_t = [r.f_n[2] for r in self.runs]
        out["frequency_span_Hz"] = {
            "z": [float(min(f_z)), float(max(f_z))],
            "theta": [float(min(f_t)), float(max(f_t))],
        }
        return out

    def _envelope_shape(self):
        """Exponential vs linear decay of the measured peaks (R^2 of each fit)."""
        exp_r2, lin_r2 = [], []
        for rd in self.runs:
            y = np.abs(rd.Fz)
            pk, _ = signal.find_peaks(
                y, distance=max(1, int(0.3 * self.camp.load_rate / max(rd.f_n[1], 0.1)))
            )
            pk = pk[y[pk] > 5 * self.sigma[0]]
            if len(pk) < 4:
                continue
            t, a = rd.t[pk], y[pk]
            for target, store in ((np.log(a), exp_r2), (a, lin_r2)):
                cf = np.polyfit(t, target, 1)
                res = target - np.polyval(cf, t)
                store.append(1 - res.var() / max(target.var(), 1e-300))
        return {
            "exponential_r2": float(np.mean(exp_r2)) if exp_r2 else None,
            "linear_r2": float(np.mean(lin_r2)) if lin_r2 else None,
        }

    def _amplitude_frequency(self):
        """Period of the first and of the last half of each run's F_z ringing."""
        early, late = [], []
        for rd in self.runs:
            z = np.flatnonzero(np.diff(np.signbit(rd.Fz - np.mean(rd.Fz[-200:]))))
            if len(z) < 8:
                continue
            tz = rd.t[z]
            half = len(tz) // 2
            early.append(1 / (2 * np.mean(np.diff(tz[:half]))))
            late.append(1 / (2 * np.mean(np.diff(tz[half:]))))
        if not early:
            return None
        return {
            "early_Hz": float(np.mean(early)),
            "late_Hz": float(np.mean(late)),
            "relative_shift": float(np.mean(early) / np.mean(late) - 1),
        }


def _nrms(fit: Fit, cal: Calibrator) -> dict:
    out = {}
    for ch, idx in (("F_z", 0), ("T_y", 1)):
        r = np.concatenate([x[idx] for x in fit.residual])
        y = np.concatenate([rd.Fz if idx == 0 else rd.Ty for rd in cal.runs])
        out[ch] = float(np.sqrt(np.mean(r**2)) / np.sqrt(np.mean(y**2)))
    return out


def _identified(fit: Fit, effect: str, eta: float) -> tuple[bool, list[dict]]:
    rows, any_sig = [], False
    for pname, unit, null in EFFECTS[effect]:
        j = fit.names.index(pname)
        v, se = float(fit.values[j]), float(fit.se[j])
        nv = eta if null is None else null
        lo, hi = v - _Z * se, v + _Z * se
        sig = bool(np.isfinite(se) and (lo > nv or hi < nv))
        any_sig |= sig
        rows.append(
            {
                "name": pname,
                "value": v,
                "unit": unit,
                "interval": [lo, hi],
                "null": nv,
                "excludes_null": sig,
            }
        )
    return any_sig, rows


def _select(cal: Calibrator, camp: Campaign, margin: float, say):
    """Parameter update, then forward selection over the library."""
    declared = cal.fit(Hypothesis((), update=False))
    updated = cal.fit(Hypothesis((), update=True))
    current = updated
    chosen: list[str] = []
    steps, confounded = [], []
    f_span = [max(r.f_n[j] for r in cal.runs) / min(r.f_n[j] for r in cal.runs) for j in (1, 2)]
    candidates = list(EFFECTS)
    if max(f_span) < 1.25:
        candidates.remove("frequency_dependent_loss")
        confounded.append(
            {
                "effects": ["frequency_dependent_loss", "damping re-identification"],
                "reason": "all runs ring at nearly one frequency per DoF "
                f"(spread x{max(f_span):.2f}); "
                "a frequency-dependent loss factor cannot be told apart from a damping "
                "scale. Add runs with other designs or masses to test it.",
            }
        )
    while candidates:
        trials = []
        for e in candidates:
            hyp = Hypothesis(tuple(chosen + [e]))
            tc = time.perf_counter()
            f = cal.fit(hyp, start=current.extra["p"])
            ok, rows = _identified(f, e, camp.loss_factor)
            trials.append(
                {
                    "effect": e,
                    "delta_bic": f.bic - current.bic,
                    "identified": ok,
                    "parameters": rows,
                    "fit": f,
                    "seconds": time.perf_counter() - tc,
                }
            )
        good = sorted(
            [t for t in trials if t["delta_bic"] < -margin and t["identified"]],
            key=lambda t: t["delta_bic"],
        )
        steps.append([{k: v for k, v in t.items() if k != "fit"} for t in trials])
        line = ", ".join(
            f"{t['effect']} dBIC {t['delta_bic']:.1f} [{t['seconds']:.1f} s]"
            f"{'' if t['identified'] else ' (not identified)'}"
            for t in trials
        )
        say(f"  step {len(steps)}: {line}")
        if not good:
            break
        best = good[0]
        if len(good) > 1 and abs(good[1]["delta_bic"] - best["delta_bic"]) < 0.1 * abs(
            best["delta_bic"]
        ):
            # two effects explain nearly the same: does the second still help after the first?
            second = good[1]["effect"]
            f2 = cal.fit(
                Hypothesis(tuple(chosen + [best["effect"], second])), start=best["fit"].extra["p"]
            )
            ok2, _ = _identified(f2, second, camp.loss_factor)
            if not (f2.bic - best["fit"].bic < -margin and ok2):
                confounded.append(
                    {
                        "effects": [best["effect"], second],
                        "reason": "both lower BIC by nearly the same amount and "
                        "neither adds to the other; this campaign cannot "
                        "tell them apart",
                        "delta_bic": [best["delta_bic"], good[1]["delta_bic"]],
                    }
                )
                break
        chosen.append(best["effect"])
        current = best["fit"]
        candidates.remove(best["effect"])
        say(f"  kept {best['effect']} (dBIC {best['delta_bic']:.1f})")
    return declared, updated, current, chosen, steps, confounded


def _screen(cal: Calibrator, fit: Fit) -> dict:
    """L1-regularised screening of the library's terms, linearised at ``fit`` (cvxpy).

    Each candidate parameter's effect on the prediction is linearised around
    its null value with the fitted initial conditions held; the lasso
    ``min 1/2 ||r - B w||^2 + lam ||w||_1`` over the noise-normalised residual
    ``r`` with ``lam = sqrt(2 log p)`` (the universal threshold for unit
    noise and unit-norm columns) keeps the terms the residual points at. The
    forward selection decides; the screening is an independent, convex
    second opinion reported beside it (``screened_in``: weight above one
    noise unit). ``cm_offset_coupling`` is not screened: its effect is
    zero to first order when the lateral initial conditions are zero.
    """
    import cvxpy as cp

    ic = fit.ics
    if ic.shape[1] < 6:
        ic = np.hstack([ic, np.zeros((len(ic), 6 - ic.shape[1]))])
    p0 = dict(fit.extra["p"])
    nulls = {
        "eta_10": cal.camp.loss_factor,
        "F_z": 0.0,
        "T_y": 0.0,
        "beta_z": 0.0,
        "beta_theta": 0.0,
        "F_c": 0.0,
        "T_c": 0.0,
        "g": 0.0,
    }
    steps = {
        "eta_10": 0.01,
        "F_z": 0.01,
        "T_y": 1e-4,
        "beta_z": 0.05,
        "beta_theta": 0.05,
        "F_c": 0.005,
        "T_c": 2e-4,
        "g": 0.01,
    }
    base = {**p0, **nulls}
    r0 = cal._nl_residual(base, ic, True)
    cols, names = [], []
    for name, h in steps.items():
        r1 = cal._nl_residual({**base, name: nulls[name] + h}, ic, True)
        col = (r0 - r1) / h
        nrm = float(np.linalg.norm(col))
        if nrm > 0:
            cols.append(col / nrm)
            names.append(name)
    B = np.column_stack(cols)
    w = cp.Variable(len(names))
    lam = float(np.sqrt(2.0 * np.log(max(len(names), 2))))
    prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(r0 - B @ w) + lam * cp.norm1(w)))
    prob.solve(solver=cp.CLARABEL)
    weights = dict(zip(names, np.asarray(w.value, float).tolist(), strict=True))
    owner = {pn: e for e, ps in EFFECTS.items() for pn, _, _ in ps}
    score: dict[str, float] = {}
    for pn, v in weights.items():
        score[owner[pn]] = max(score.get(owner[pn], 0.0), abs(v))
    return {
        "method": "lasso on linearised library terms (cvxpy, Clarabel)",
        "lambda": lam,
        "weights": weights,
        "screened_in": sorted([e for e, v in score.items() if v > 1.0], key=lambda e: -score[e]),
        "score": score,
    }


def _lines(d: dict, fs: float, peak_ratio: float) -> list[float]:
    return sorted(
        {
            round(d[c]["spectral_peak_Hz"], 3)
            for c in ("F_z", "T_y")
            if d[c]["spectral_peak_ratio"] >= peak_ratio
            and 0 < d[c]["spectral_peak_Hz"] < 0.45 * fs
        }
    )


def calibrate(camp: Campaign, *, margin: float = 10.0, progress=print) -> dict:
    """Run the five steps on ``camp``; return the calibration record (JSON-ready).

    When the residual keeps a spectral line that no library effect removes,
    the selection is repeated with that band notched out of the likelihood
    (data and model filtered alike), so that library effects are not used to
    absorb part of an effect the library does not have; the line is then
    reported as the unexplained residual's signature.
    """
    t0 = time.perf_counter()
    cal = Calibrator(camp)
    say = progress or (lambda s: None)
    declared, updated, current, chosen, steps, confounded = _select(cal, camp, margin, say)
    screening = _screen(cal, updated)
    say(
        f"declared model: NRMS F_z {_nrms(declared, cal)['F_z']:.4f}, "
        f"T_y {_nrms(declared, cal)['T_y']:.4f}; noise sigma F_z {cal.sigma[0]:.4g} N"
    )
    white_before = _is_white(cal.diagnostics(updated))
    diag_after = cal.diagnostics(current)
    excluded = []
    if not _is_white(diag_after):
        lines = _lines(diag_after, camp.load_rate, _PEAK_RATIO)
        if lines:
            line = cal.set_line_nuisance(current, lines[0])
            excluded.append(line)
            say(
                f"  residual keeps a damped line at {line['frequency_Hz']:.2f} Hz "
                f"(zeta {line['damping_ratio']:.3f}) that no library effect removes: repeating "
                "the selection with it as a nuisance component"
            )
            _, _, cur_n, chosen, steps_n, conf_n = _select(cal, camp, margin, say)
            steps = steps + steps_n
            confounded = confounded + [c for c in conf_n if c not in confounded]
            # the diagnostics are those of the library model alone (line included)
            cal.nuisance, keep = None, cal.nuisance
            current = cal.fit(Hypothesis(tuple(chosen)), start=cur_n.extra["p"])
            diag_after = cal.diagnostics(current)
            cal.nuisance = keep
    white = _is_white(diag_after)
    effects = []
    for e in chosen:
        _, rows = _identified(current, e, camp.loss_factor)
        ev = [t for st in steps for t in st if t["effect"] == e and "delta_bic" in t]
        effects.append(
            {
                "name": e,
                "parameters": rows,
                "evidence": {"delta_bic": min(t["delta_bic"] for t in ev)},
            }
        )
    cal.nuisance = None
    # the error each effect removed: drop it from the final model
    for ent in effects:
        rest = tuple(x for x in chosen if x != ent["name"])
        fr = cal.fit(Hypothesis(rest), start=current.extra["p"])
        a, b = _nrms(fr, cal), _nrms(current, cal)
        ent["evidence"]["error_removed"] = {ch: a[ch] - b[ch] for ch in a}
        ent["evidence"]["delta_bic_when_removed"] = fr.bic - current.bic
    k_est = {"k_z": [float(r.k[1]) for r in cal.runs], "k_theta": [float(r.k[2]) for r in cal.runs]}
    pup = {}
    for s, label in zip(_SCALES, ("k_z", "c_z", "k_theta", "c_theta"), strict=True):
        j = current.names.index(s)
        pup[label] = {
            "scale": float(current.values[j]),
            "interval": [
                float(current.values[j] - _Z * current.se[j]),
                float(current.values[j] + _Z * current.se[j]),
            ],
        }
    pup["k_z"]["estimate_N_per_m"] = k_est["k_z"]
    pup["k_z"]["identified_N_per_m"] = [v * pup["k_z"]["scale"] for v in k_est["k_z"]]
    pup["k_theta"]["estimate_Nm_per_rad"] = k_est["k_theta"]
    pup["k_theta"]["identified_Nm_per_rad"] = [
        v * pup["k_theta"]["scale"] for v in k_est["k_theta"]
    ]
    c_est = [float(camp.loss_factor * np.sqrt(r.k[1] * r.mj[1])) for r in cal.runs]
    pup["c_z"]["estimate_Ns_per_m"] = c_est
    result = {
        "campaign": camp.name,
        "runs": [r.id for r in camp.runs],
        "noise_floor": {
            "F_ch0_N": cal.sigma_ch[0],
            "F_ch1_N": cal.sigma_ch[1],
            "F_z_N": cal.sigma[0],
            "T_y_Nm": cal.sigma[1],
        },
        "error_before": _nrms(declared, cal),
        "error_after_parameter_update": _nrms(updated, cal),
        "error_after": _nrms(current, cal),
        "parameters": pup,
        "effects": effects,
        "confounded": confounded,
        "screening": screening,
        "selection": {
            "criterion": "BIC with known noise variance",
            "margin": margin,
            "steps": steps,
        },
        "diagnostics_declared": cal.diagnostics(declared),
        "diagnostics_after": diag_after,
        "unexplained": not white,
        "fits_to_noise_after_update": bool(white_before),
        "nuisance_lines": excluded,
        "seconds": time.perf_counter() - t0,
    }
    if white_before and not chosen:
        result["note"] = (
            "after the parameter update the model fits to the noise level; no effect is added"
        )
    if not white:
        d = diag_after
        ch = max(("F_z", "T_y"), key=lambda c: d[c]["spectral_peak_ratio"])
        result["signature"] = {
            "channel": ch,
            "spectral_peak_Hz": d[ch]["spectral_peak_Hz"],
            "spectral_peak_ratio": d[ch]["spectral_peak_ratio"],
            "chi2_per_sample": {c: d[c]["chi2_per_sample"] for c in ("F_z", "T_y")},
            "lag1_autocorrelation": {c: d[c]["lag1_autocorrelation"] for c in ("F_z", "T_y")},
        }
    result["_series"] = {"declared": declared, "final": current, "cal": cal}
    return result


_PEAK_RATIO = 8.0


def _is_white(d: dict, chi2_tol: float = 0.1, peak_ratio: float = _PEAK_RATIO) -> bool:
    """Residual white at the noise level: variance within tolerance of the noise floor
    and no spectral line well above the white-noise background."""
    return all(
        d[c]["chi2_per_sample"] < 1 + chi2_tol and d[c]["spectral_peak_ratio"] < peak_ratio
        for c in ("F_z", "T_y")
    )
