"""Virtual test bench: the paper's air-bearing set-up (Sec. 5.1) in software.

It writes campaigns in the :mod:`optimise.campaign_files` format with
any combination of the library's effects switched on, and, on purpose, not
declared in ``campaign.yaml``; the truth is returned to the caller only.
Deterministic by seed.

Each run: the chaser drifts toward the target under the fans' thrust
(camera frames at ``camera_rate``, load cells reading noise only), latches at
``latch_time``, then rings on the joint. The post-latch dynamics are the
planar x, z, theta rigid-body model of :mod:`uq.calibrate.forward` (the
CM offset couples x and theta), integrated with 16 RK4 substeps per load
sample, from random latch conditions (around Eq. 18). ``cm_offset_coupling``
declares the CM on the joint axis (0) while the truth has it at -85 mm.
The stiffness truth differs from the chi-estimate by a few per cent (the
estimator error the calibration re-identifies). Load cells add white
noise at ``load_rate``; the camera adds pose noise.

Effects outside the library, for testing honesty: ``support_resonance`` (a
lightly damped mode of the load-cell support, seen by both channels).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import model
from uq.calibrate.forward import integrate

from .campaign_files import write_campaign

__all__ = ["LIBRARY", "OUTSIDE", "DEFAULT_SIZES", "generate"]

LIBRARY = (
    "frequency_dependent_loss",
    "cm_offset_coupling",
    "bias_load",
    "cubic_stiffness",
    "coulomb_friction",
    "channel_gain_mismatch",
)
OUTSIDE = ("support_resonance",)

#: Default size of each effect in the bench truth.
DEFAULT_SIZES = {
    "frequency_dependent_loss": {"eta_10": 0.24},  # Sec. 3 (0.15 at 1 Hz)
    # the true CM offset differs from the declared one (the declaration omits it)
    "cm_offset_coupling": {"d_true": -0.085, "d_declared": 0.0},
    "bias_load": {"F_z": 0.076, "T_y": 0.0},  # the fans' 76 mN (Sec. 5.1)
    "cubic_stiffness": {"beta_z": 0.25, "beta_theta": 0.25},
    "coulomb_friction": {"F_c": 0.03, "T_c": 0.0012},
    "channel_gain_mismatch": {"g": 0.05},
    "support_resonance": {"amplitude": 0.08, "frequency": 23.0, "zeta": 0.02},
}


def _eta_law(eta1, eta10, f):
    return np.maximum(eta1 + (eta10 - eta1) * np.log10(np.maximum(f, 1e-9)), 0.0)


def generate(
    folder: str | Path,
    effects: dict[str, dict] | list[str] | tuple = (),
    *,
    n_runs: int = 6,
    masses: list[float] | None = None,
    designs: list[np.ndarray] | None = None,
    noise: float = 0.004,
    seed: int = 0,
    duration: float = 3.0,
    latch_time: float = 0.5,
    load_rate: float = 1000.0,
    camera_rate: float = 10.0,
    eta: float = 0.15,
    k_error: tuple[float, float, float] = (1.0, 1.04, 0.96),
    name: str | None = None,
) -> dict:
    """Write a campaign into ``folder``; return the truth (effects and parameters).

    ``effects`` names effects (default sizes) or maps names to their
    parameters. ``masses`` / ``designs`` vary the runs (frequency spread);
    ``noise`` is the load-cell noise per channel [N]; ``k_error`` the true
    stiffness over the chi-estimate for (x, z, theta).
    """
    if not isinstance(effects, dict):
        effects = {e: {} for e in effects}
    unknown = set(effects) - set(LIBRARY) - set(OUTSIDE)
    if unknown:
        raise ValueError(f"unknown bench effects {sorted(unknown)}; have {LIBRARY + OUTSIDE}")
    eff = {e: DEFAULT_SIZES[e] | (p or {}) for e, p in effects.items()}
    rng = np.random.default_rng(seed)
    b_lc = model.B_LC
    base = model.MassProperties.bench_mockup()
    I_cm = np.diagonal(base.inertia_cm).copy()
    d_cm = float(base.cm[2])
    cm_eff = eff.get("cm_offset_coupling", {})
    d_true = float(cm_eff.get("d_true", d_cm))
    d_decl = float(cm_eff.get("d_declared", d_cm))
    proto = model.JointDesign.prototype().to_array()
    masses = masses or [2.3] * n_runs
    designs = designs or [proto] * n_runs
    runs, records, truth_runs = [], {}, []
    for i in range(n_runs):
        m = float(masses[i % len(masses)])
        x = np.asarray(designs[i % len(designs)], float)
        mom = I_cm * m / 2.3
        mp = model.MassProperties(m, mom, (0.0, 0.0, d_true))
        k6 = model.stiffness(x, extrapolate=True).as_array()[0]
        k = k6[[0, 2, 4]] * np.asarray(k_error)
        Mc = mp.mass_matrix()[np.ix_([0, 2, 4], [0, 2, 4])]
        mj = np.diagonal(Mc)
        f_n = np.sqrt(k / mj) / (2 * np.pi)
        e = (
            _eta_law(eta, eff["frequency_dependent_loss"]["eta_10"], f_n)
            if "frequency_dependent_loss" in eff
            else np.full(3, eta)
        )
        c = e * np.sqrt(k * mj)
        beta = np.zeros(3)
        if "cubic_stiffness" in eff:
            beta[1] = eff["cubic_stiffness"]["beta_z"]
            beta[2] = eff["cubic_stiffness"]["beta_theta"]
        fc = np.zeros(3)
        if "coulomb_friction" in eff:
            fc[1] = eff["coulomb_friction"]["F_c"]
            fc[2] = eff["coulomb_friction"]["T_c"]
        fb = np.zeros(3)
        if "bias_load" in eff:
            fb[1] = eff["bias_load"]["F_z"]
            fb[2] = eff["bias_load"]["T_y"]
        # latch conditions around Eq. 18, random sign of the lateral components
        v0 = np.array(
            [
                rng.uniform(2, 7) * 1e-3 * rng.choice([-1, 1]),
                rng.uniform(8, 16) * 1e-3,
                np.deg2rad(rng.uniform(8, 25)) * rng.choice([-1, 1]),
            ]
        )
        q0 = np.array([rng.normal(0, 0.2e-3), rng.normal(0, 0.1e-3), rng.normal(0, 2e-3)])
        n_pre = int(round(latch_time * load_rate))
        n_post = int(round(duration * load_rate))
        t_post = np.arange(n_post) / load_rate
        loads, defl = integrate(Mc, k, c, beta, fc, fb, q0, v0, t_post, 16)
        Fz, Ty = loads[:, 1].copy(), loads[:, 2].copy()
        ch0 = 0.5 * Fz + Ty / b_lc
        ch1 = 0.5 * Fz - Ty / b_lc
        if "support_resonance" in eff:
            p = eff["support_resonance"]
            w = 2 * np.pi * p["frequency"]
            osc = p["amplitude"] * np.exp(-p["zeta"] * w * t_post) * np.sin(w * t_post)
            ch0 = ch0 + osc
            ch1 = ch1 + 0.6 * osc
        if "channel_gain_mismatch" in eff:
            ch0 = ch0 * (1.0 + eff["channel_gain_mismatch"]["g"])
        t_all = np.arange(n_pre + n_post) / load_rate
        c0 = np.r_[np.zeros(n_pre), ch0] + rng.normal(0, noise, n_pre + n_post)
        c1 = np.r_[np.zeros(n_pre), ch1] + rng.normal(0, noise, n_pre + n_post)
        pose = np.full((n_pre + n_post, 3), np.nan)
        step = int(round(load_rate / camera_rate))
        for j in range(0, n_pre + n_post, step):
            tj = t_all[j]
            if j < n_pre:  # approach: drifting toward the target at the closing speed
                pz = -(latch_time - tj) * v0[1]
                px = -(latch_time - tj) * v0[0]
                pth = -(latch_time - tj) * v0[2]
            else:
                px, pz, pth = defl[j - n_pre]
            pose[j] = (
                px + rng.normal(0, 2e-4),
                pz + rng.normal(0, 2e-4),
                pth + rng.normal(0, np.deg2rad(0.1)),
            )
        fname = f"run{i + 1:02d}.csv"
        records[fname] = np.column_stack([t_all, c0, c1, pose])
        run = {"id": f"run{i + 1:02d}", "file": fname, "latch_time": latch_time}
        if m != 2.3:
            run["chaser"] = {"mass": m, "inertia_cm": mom.tolist(), "cm_offset": [0, 0, d_decl]}
        if not np.allclose(x, proto):
            run["joint"] = {
                "d_e": x[0] * 1e3,
                "d_i": x[1] * 1e3,
                "b": x[2] * 1e3,
                "t": x[3] * 1e3,
                "H": float(x[4]),
                "eps_r": x[5] * 100,
            }
        runs.append(run)
        truth_runs.append(
            {
                "k": k.tolist(),
                "c": c.tolist(),
                "f_n": f_n.tolist(),
                "q0": q0.tolist(),
                "v0": v0.tolist(),
            }
        )
    meta = {
        "name": name or f"bench-{seed}",
        "joint": {"d_e": 80.0, "d_i": 40.0, "b": 20.5, "t": 1.5, "H": 73.0, "eps_r": 0.25},
        "chaser": {"mass": 2.3, "inertia_cm": I_cm.tolist(), "cm_offset": [0.0, 0.0, d_decl]},
        "loss_factor": eta,
        "sensors": {"load_cell_spacing": b_lc, "load_rate": load_rate, "camera_rate": camera_rate},
        "runs": runs,
    }
    write_campaign(folder, meta, records)
    return {
        "effects": eff,
        "noise": noise,
        "seed": seed,
        "k_error": list(k_error),
        "runs": truth_runs,
    }
