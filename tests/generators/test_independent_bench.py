"""Self-checks of the independent bench generator (fast; no project code involved)."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
import yaml
from scipy import linalg, signal

from tests.generators import independent_bench as ib

HEADER = "t_s,F_ch0_N,F_ch1_N,x_m,z_m,theta_rad"


def _read_campaign(folder):
    with open(os.path.join(folder, "campaign.yaml"), encoding="ascii") as fh:
        doc = yaml.safe_load(fh)
    runs = []
    for r in doc["runs"]:
        path = os.path.join(folder, r["file"])
        with open(path, encoding="ascii") as fh:
            assert fh.readline().strip() == HEADER
        runs.append(np.loadtxt(path, delimiter=",", skiprows=1))
    return doc, runs


def _files(folder):
    out = {}
    for name in sorted(os.listdir(folder)):
        with open(os.path.join(folder, name), "rb") as fh:
            out[name] = fh.read()
    return out


def _physics_from_truth(truth, run, effects=None):
    r = truth["runs"][run]
    return ib.build_run_physics(
        r["k"], r["mass"], r["d_true"], r["initial_state"], c=r["c"], effects=effects
    )


def test_determinism_and_format(tmp_path):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    kw = {"runs": 2, "duration": 1.0}
    ib.generate(a, ["bias_load", "mains_pickup"], seed=7, **kw)
    ib.generate(b, ["bias_load", "mains_pickup"], seed=7, **kw)
    ib.generate(c, ["bias_load", "mains_pickup"], seed=8, **kw)
    fa, fb, fc = _files(a), _files(b), _files(c)
    assert fa == fb
    assert fa["run01.csv"] != fc["run01.csv"]
    doc, runs = _read_campaign(a)
    assert set(doc) == {"name", "joint", "chaser", "loss_factor", "sensors", "runs"}
    assert doc["joint"] == {"d_e": 80, "d_i": 40, "b": 20.5, "t": 1.5, "H": 73, "eps_r": 0.25}
    assert doc["chaser"]["cm_offset"] == [0.0, 0.0, -0.085]
    np.testing.assert_allclose(doc["chaser"]["inertia_cm"], [0.009583, 0.003833, 0.009583], 1e-3)
    for run in runs:
        t = run[:, 0]
        np.testing.assert_allclose(np.diff(t), 1e-3, atol=1e-9)
        assert np.all(np.isfinite(run[:, :3]))
        assert t[-1] == pytest.approx(1.5)


def test_per_run_overrides_require_k(tmp_path):
    with pytest.raises(ValueError):
        ib.generate(tmp_path / "x", runs=1, designs=[ib.NOMINAL_DESIGN], duration=0.2)
    tr = ib.CASES["designs_masses_clean"](tmp_path / "y", duration=0.3)
    doc, _ = _read_campaign(tmp_path / "y")
    assert doc["runs"][3]["joint"]["b"] == 16.5
    assert doc["runs"][0]["chaser"]["mass"] == 1.5
    assert tr["runs"][4]["k"] == list(ib.K_NOMINAL)


def test_mass_matrix_coupling_sign():
    M = ib.mass_matrix(2.3, 0.003833, -0.085)
    assert M[0, 2] == M[2, 0] == pytest.approx(2.3 * -0.085)
    assert M[2, 2] == pytest.approx(0.003833 + 2.3 * 0.085**2)
    M0 = ib.mass_matrix(2.3, 0.003833, 0.0)
    assert np.count_nonzero(M0 - np.diag(np.diag(M0))) == 0
    # kinetic energy of a pure rotation about CJ equals that of the CM motion + spin
    qd = np.array([0.0, 0.0, 0.3])
    ke = 0.5 * qd @ M @ qd
    v_cm = -0.085 * 0.3  # CM lateral speed: d * theta'
    assert ke == pytest.approx(0.5 * 2.3 * v_cm**2 + 0.5 * 0.003833 * 0.09)


@pytest.mark.parametrize(
    "effects",
    [
        (),
        ["bias_load"],
        {"bias_load": {"torque": 0.004}, "cm_offset_coupling": {}},
        {"bias_load": {"force": 0.0, "torque": 3e-3}},
        ["support_mode"],
    ],
)
def test_eq20_and_closed_form(tmp_path, effects):
    truth = ib.generate(tmp_path, effects, runs=2, noise=0.0, duration=2.0, camera_noise=(0, 0, 0))
    eff = truth["effects"]
    _, runs = _read_campaign(tmp_path)
    for i, run in enumerate(runs):
        il = truth["runs"][i]["latch_index"]
        ch0, ch1 = run[il:, 1], run[il:, 2]
        Fz = ch0 + ch1
        Ty = ib.B_LC / 2 * (ch0 - ch1)
        p = _physics_from_truth(truth, i, eff)
        tau = run[il:, 0] - truth["runs"][i]["latch_time"]
        ref = ib.closed_form_run(p, tau)
        for got, want in ((Fz, ref["F_z"]), (Ty, ref["T_y"])):
            assert np.max(np.abs(got - want)) <= 1e-8 * np.max(np.abs(want))
        # Eq. 20 inverse: channels from the loads
        np.testing.assert_allclose(ch0, ref["F_z"] / 2 + ref["T_y"] / ib.B_LC, atol=1e-9)
        # noise-free pre-latch record: zero except the contact pulse
        pre = run[:il, 1:3]
        pulse = truth["runs"][i]["contact_pulse"]
        assert np.all(pre[: il // 2] == 0.0)
        assert 0.15 < pre.max() <= 0.5
        assert pulse["t_start"] + pulse["duration"] < truth["runs"][i]["latch_time"] - 0.049


def test_energy_decays():
    y0 = [1e-4, -5e-5, 0.002, 0.004, 0.012, math.radians(20)]
    tau = np.arange(0, 3.0, 1e-3)
    for eff in ({}, ib._resolve_effects({"hardening": {"h": 2.0}}, 0.15)):
        p = ib.build_run_physics(ib.K_PROTOTYPE, 2.3, -0.085, y0, effects=eff)
        e = ib.mechanical_energy(p, ib.simulate_run(p, tau)["y"])
        assert np.all(np.diff(e) <= 1e-9 * e[0])
        assert e[-1] < 1e-3 * e[0]


def test_noise_colour_and_level():
    m = ib.noise_model(0.004)
    x = ib._quantise(ib._make_noise(m, 2**16, np.random.default_rng(3)), m)
    assert np.std(x) == pytest.approx(0.004, rel=0.03)
    xc = x - x.mean()
    r1 = np.dot(xc[1:], xc[:-1]) / np.dot(xc, xc)
    assert r1 > 0.5
    f, pxx = signal.welch(x, fs=1000.0, nperseg=1024)
    low = pxx[(f > 5) & (f < 50)].mean()
    high = pxx[(f > 300) & (f < 450)].mean()
    assert high < 0.1 * low
    np.testing.assert_allclose(low, ib.noise_psd(m, np.array([25.0]))[0], rtol=0.15)
    # white-equivalent sigma: fs/2 * one-sided PSD at 0 Hz
    assert m["sigma_white_equivalent"] == pytest.approx(
        math.sqrt(500.0 * ib.noise_psd(m, np.array([0.0]))[0]), rel=1e-9
    )
    assert m["sigma_white_equivalent"] > m["sigma_marginal"]


def test_prelatch_noise_floor_in_file(tmp_path):
    truth = ib.clean_campaign(tmp_path, runs=6, duration=0.2, seed=2)
    _, runs = _read_campaign(tmp_path)
    seg = np.concatenate([r[: truth["runs"][0]["latch_index"] // 2, 1:3] for r in runs])
    assert np.std(seg) == pytest.approx(0.004, rel=0.15)
    lsb = truth["noise"]["ch0"]["lsb"]
    assert lsb == pytest.approx(20 / 2**14)
    np.testing.assert_allclose(seg / lsb, np.round(seg / lsb), atol=1e-4)
    r1 = np.mean([np.corrcoef(r[:250, c][1:], r[:250, c][:-1])[0, 1] for r in runs for c in (1, 2)])
    assert r1 > 0.4


def test_camera_frames_jitter_and_drops(tmp_path):
    truth = ib.clean_campaign(tmp_path, runs=6, duration=3.0, camera_drop=0.1, seed=4)
    _, runs = _read_campaign(tmp_path)
    dropped = sum(r["camera_dropped"] for r in truth["runs"])
    assert dropped > 0
    for r, rt in zip(runs, truth["runs"], strict=True):
        pose = r[:, 3:]
        have = np.isfinite(pose[:, 0])
        assert np.all(np.isfinite(pose[have]))
        assert have.sum() == rt["camera_frames"] - rt["camera_dropped"]
        assert np.all(~have[rt["camera_dropped_rows"]])
        rows = np.flatnonzero(have)
        assert np.all(np.abs(np.diff(rows) % 100) <= 1)  # 10 fps on a 1 kHz grid
        assert rows.tolist() == rt["camera_rows"]
        # the pose belongs to the jittered instant, not to the row's time
        lag = np.array(rt["camera_times_actual"]) - r[rows, 0]
        assert 0.002 < np.max(np.abs(lag)) <= 0.0055


def test_camera_pose_is_the_deflection(tmp_path):
    truth = ib.generate(
        tmp_path, runs=1, noise=0.0, camera_noise=(0, 0, 0), camera_drop=0.0, camera_rows="actual"
    )
    _, (run,) = _read_campaign(tmp_path)
    rt = truth["runs"][0]
    p = _physics_from_truth(truth, 0)
    have = np.flatnonzero(np.isfinite(run[:, 3]))
    ta = np.array(rt["camera_times_actual"])
    post = ta >= rt["latch_time"]
    ref = ib.closed_form_run(p, ta[post] - rt["latch_time"])["y"][:3]
    np.testing.assert_allclose(run[have[post], 3:].T, ref, rtol=1e-7, atol=1e-12)
    y0 = np.array(rt["initial_state"])
    pre = y0[:3, None] + y0[3:, None] * (ta[~post] - rt["latch_time"])
    np.testing.assert_allclose(run[have[~post], 3:].T, pre, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(run[have, 0] - ta)) <= 0.0005 + 1e-9


def _amp_spectrum(x, fs, f0, half=0.6):
    x = x - x.mean()
    win = np.hanning(x.size)
    spec = np.abs(np.fft.rfft(x * win))
    f = np.fft.rfftfreq(x.size, 1 / fs)
    return spec[(f > f0 - half) & (f < f0 + half)].max()


@pytest.mark.parametrize("case", ["support_mode_9hz", "support_mode_23hz"])
def test_support_mode_visible_in_torque(tmp_path, case):
    kw = {"runs": 1, "duration": 3.0, "noise": 0.0}
    tr = ib.CASES[case](tmp_path / "s", **kw)
    ib.CASES["clean"](tmp_path / "c", **kw)
    fsup = tr["runs"][0]["support"]["theta"]["f_coupled_support_mode_hz"]
    spectra = []
    for folder in ("s", "c"):
        _, (run,) = _read_campaign(tmp_path / folder)
        il = tr["runs"][0]["latch_index"]
        ty = ib.B_LC / 2 * (run[il:, 1] - run[il:, 2])
        spectra.append(_amp_spectrum(ty, 1000.0, fsup))
    assert spectra[0] > 5 * spectra[1]


def test_effects_change_the_record(tmp_path):
    kw = {"runs": 1, "duration": 1.0, "noise": 0.0}
    base = ib._post_latch_records((), 0, kw)[0][0]
    for name in ib.EFFECT_DEFAULTS:
        if name == "cm_offset_coupling":
            # default truth already has d = -0.085: the effect is the wrong declaration (0)
            tr = ib.generate(tmp_path / "cm", [name], **kw)
            assert tr["cm_offset"] == {"d_true": -0.085, "d_declared": 0.0}
            doc, _ = _read_campaign(tmp_path / "cm")
            assert doc["chaser"]["cm_offset"] == [0.0, 0.0, 0.0]
            continue
        rec = ib._post_latch_records([name], 0, kw)[0][0]
        assert np.sqrt(np.mean((rec - base) ** 2)) > 1e-3, name
    with pytest.raises(ValueError):
        ib.generate(tmp_path, ["no_such_effect"], runs=1)
    with pytest.raises(ValueError):
        ib.generate(tmp_path, {"bias_load": {"forse": 1.0}}, runs=1)


@pytest.mark.parametrize("effect", ib.LIBRARY_EFFECTS)
def test_noise_equivalent_size(tmp_path, effect):
    kw = {"runs": 2, "duration": 1.5}
    s = ib.noise_equivalent_size(effect, seed=3, **kw)
    assert np.isfinite(s) and s > 0
    # independent check through the written files
    t0 = ib.generate(tmp_path / "0", ib.sized_effect(effect, 0.0), seed=3, noise=0.0, **kw)
    ib.generate(tmp_path / "1", ib.sized_effect(effect, s), seed=3, noise=0.0, **kw)
    _, r0 = _read_campaign(tmp_path / "0")
    _, r1 = _read_campaign(tmp_path / "1")
    diffs = []
    for i, (a, b) in enumerate(zip(r0, r1, strict=True)):
        il = t0["runs"][i]["latch_index"]
        diffs.append((b[il:, 1:3] - a[il:, 1:3]).ravel())
    rms = np.sqrt(np.mean(np.concatenate(diffs) ** 2))
    sigma = ib.noise_model(0.004)["sigma_white_equivalent"]
    assert rms == pytest.approx(sigma, rel=0.02)


@pytest.mark.parametrize("effects", [(), ["bias_load"]])
def test_expm_path_written_from_scratch(tmp_path, effects):
    """Third path, sharing nothing with the module: state-transition matrix by expm."""
    truth = ib.generate(tmp_path, effects, runs=2, noise=0.0, duration=1.5)
    _, runs = _read_campaign(tmp_path)
    f_bias = 0.076 if effects else 0.0
    for i, run in enumerate(runs):
        r = truth["runs"][i]
        m, d = r["mass"], r["d_true"]
        iy = m * (0.10**2 + 0.10**2) / 12
        M = np.array([[m, 0, m * d], [0, m, 0], [m * d, 0, iy + m * d * d]])
        K, C = np.diag(r["k"]), np.diag(r["c"])
        Mi = np.linalg.inv(M)
        A = np.zeros((7, 7))  # state (q, q', 1): the constant load rides on the last entry
        A[:3, 3:6] = np.eye(3)
        A[3:6, :3] = -Mi @ K
        A[3:6, 3:6] = -Mi @ C
        A[3:6, 6] = Mi @ np.array([0.0, f_bias, 0.0])
        step = linalg.expm(A * 1e-3)
        y = np.array([*r["initial_state"], 1.0])
        il = r["latch_index"]
        fz, ty = [], []
        for _ in range(run.shape[0] - il):
            fz.append(K[1, 1] * y[1] + C[1, 1] * y[4])
            ty.append(K[2, 2] * y[2] + C[2, 2] * y[5])
            y = step @ y
        fz, ty = np.array(fz), np.array(ty)
        got_fz = run[il:, 1] + run[il:, 2]
        got_ty = ib.B_LC / 2 * (run[il:, 1] - run[il:, 2])
        assert np.max(np.abs(got_fz - fz)) <= 1e-8 * np.max(np.abs(fz))
        assert np.max(np.abs(got_ty - ty)) <= 1e-8 * np.max(np.abs(ty))


def test_all_cases_run_and_truth_is_plain(tmp_path):
    for name, case in ib.CASES.items():
        truth = case(tmp_path / name, seed=1, runs=1, duration=0.4)
        json.dumps(truth)
        assert os.path.exists(tmp_path / name / "run01.csv"), name
    m = truth["noise"]["ch0"]
    assert 0.5 < m["lag1_autocorrelation"] < 0.95
    sup = ib.CASES["support_mode_near_tilt"](tmp_path / "near", runs=1, duration=0.2)
    info = sup["runs"][0]["support"]["theta"]
    assert 1.0 < info["f_support_alone_hz"] / info["f_tilt_joint_hz"] < 1.2
    assert 3.5 < info["f_tilt_joint_hz"] < 4.2


# --------------------------------------------------------------------------------------
# Friction laws, one-DoF effects, no camera, campaign shapes
# --------------------------------------------------------------------------------------
# The constants below are restated from the module docstring, not read from the module, so
# that the tests check the implementation against the documented physics.
F_C, T_C, STATIC, V_S, W_S = 0.02, 0.002, 1.5, 2e-3, 0.02
BRISTLE = (1e-5, 1e-4)  # rest deflections F_c / sigma0 (m, rad)
Y0 = [1e-4, -5e-5, 0.002, 0.004, 0.012, math.radians(20)]


def _law_physics(law, **params):
    eff = ib._resolve_effects({"friction": {"law": law, **params}}, 0.15)
    return ib.build_run_physics(ib.K_PROTOTYPE, 2.3, -0.085, Y0, effects=eff)


def _g(level, vs, v):
    return level + (STATIC - 1) * level * math.exp(-((v / vs) ** 2))


@pytest.mark.parametrize("dof", ["z", "theta"])
def test_lugre_constant_velocity_tends_to_the_stribeck_curve(dof):
    j = ("z", "theta").index(dof)
    level, vs = (F_C, V_S) if dof == "z" else (T_C, W_S)
    sigma2 = (0.5, 0.004)[j]
    p = _law_physics("lugre", **{f"sigma2_{dof}": sigma2})
    s0 = level / BRISTLE[j]
    iy_cj = 2.3 * (0.1**2 + 0.1**2) / 12 + 2.3 * 0.085**2
    s1 = 2 * 0.01 * math.sqrt(s0 * (2.3, iy_cj)[j])
    for v in (-5 * vs, -vs, 0.25 * vs, 2 * vs):
        g = _g(level, vs, abs(v))
        lam = s0 * abs(v) / g  # relaxation rate of the bristles at constant v
        t = np.linspace(0.0, 25 / lam, 2001)
        r = ib.friction_element_response(p, dof, t, lambda _t, v=v: v)
        zss = g * math.copysign(1.0, v) / s0
        z = zss * (1 - np.exp(-lam * t))
        want = s0 * z + s1 * zss * lam * np.exp(-lam * t) + sigma2 * v
        np.testing.assert_allclose(r["state"], z, rtol=0, atol=1e-8 * abs(zss))
        np.testing.assert_allclose(r["F"], want, rtol=0, atol=1e-7 * level)
        assert r["F"][-1] == pytest.approx(g * math.copysign(1.0, v) + sigma2 * v, rel=1e-9)


def test_dahl_constant_velocity_and_hysteresis_loop():
    p = _law_physics("dahl")
    s0 = F_C / BRISTLE[0]
    for v in (-3e-3, 1e-3):
        t = np.linspace(0.0, 30 * F_C / (s0 * abs(v)), 2001)
        r = ib.friction_element_response(p, "z", t, lambda _t, v=v: v)
        want = F_C * math.copysign(1.0, v) * (1 - np.exp(-s0 * abs(v) * t / F_C))
        np.testing.assert_allclose(r["F"], want, rtol=0, atol=1e-8 * F_C)
    # imposed x = A sin(w t): the steady loop encloses 4 F_c (A - l tanh(A / l)), l = F_c/s0
    ell = F_C / s0
    for amp in (20 * ell, 2 * ell):
        w = 2 * np.pi * 5.0
        t = np.linspace(0.0, 3 * 0.2, 3 * 20000 + 1)
        r = ib.friction_element_response(p, "z", t, lambda tt, a=amp, w=w: a * w * math.cos(w * tt))
        last = t >= 0.4 - 1e-12
        area = integrate_simpson(r["F"][last] * r["v"][last], t[last])
        assert area > 0
        assert area == pytest.approx(4 * F_C * (amp - ell * math.tanh(amp / ell)), rel=1e-5)


def integrate_simpson(y, x):
    from scipy.integrate import simpson

    return float(simpson(y, x=x))


def test_lugre_hysteresis_dissipates():
    p = _law_physics("lugre")
    w = 2 * np.pi * 5.0
    amp = 3e-4
    t = np.linspace(0.0, 0.6, 60001)
    r = ib.friction_element_response(p, "z", t, lambda tt: amp * w * math.cos(w * tt))
    last = t >= 0.4 - 1e-12
    work = integrate_simpson(r["F"][last] * r["v"][last], t[last])
    # bristle energy returns to its value after a period, so the work is the dissipation;
    # at this amplitude the loop is nearly the Coulomb-Stribeck rectangle 4 F_c A
    assert 0.9 * 4 * F_C * amp < work < 4 * STATIC * F_C * amp


@pytest.mark.parametrize("law", ["lugre", "dahl"])
def test_state_friction_is_passive_over_a_run(law):
    p = _law_physics(law)
    assert p.n_fs == 2
    dt = 2e-4
    tau = np.arange(0.0, 1.5 + dt / 2, dt)
    y = ib.simulate_run(p, tau)["y"]
    e = ib.mechanical_energy(p, y)  # includes the energy stored in the friction element
    assert np.all(np.diff(e) <= 1e-10 * e[0])
    # pointwise: the element's power minus its storage rate is >= 0
    fs = ib.friction_states(p, y)
    diss = np.zeros_like(tau)
    for j, dof in enumerate(("z", "theta")):
        st = fs[dof]
        s0 = (F_C, T_C)[j] / BRISTLE[j]
        store_rate = s0 * st["state"] * st["state_rate"]
        if law == "dahl":
            store_rate = st["state"] * st["state_rate"] / s0
        pf = st["F"] * st["v"] - store_rate
        assert np.min(pf) >= -1e-12 * np.max(np.abs(st["F"] * st["v"])), dof
        diss += pf
    # energy balance: E(0) - E(t) = int (c_j v_j^2 + friction dissipation) dt
    v = y[p.n : 2 * p.n]
    visc = np.einsum("j,jn->n", p.cj, v**2)
    from scipy.integrate import cumulative_simpson

    lost = cumulative_simpson(visc + diss, x=tau, initial=0.0)
    # quadrature error (Simpson across the kinks of |v| at reversals) ~5e-6; the friction
    # share of the dissipation is ~15 %, so a wrong friction load would miss by far more
    np.testing.assert_allclose(e[0] - e, lost, rtol=0, atol=5e-5 * e[0])
    assert lost[-1] > 0.9 * e[0]
    fric_share = integrate_simpson(diss, tau) / lost[-1]
    assert 0.05 < fric_share < 0.95


@pytest.mark.parametrize("law", ["lugre", "dahl"])
def test_state_friction_run_converges_under_rtol_refinement(law):
    p = _law_physics(law)
    tau = np.arange(0.0, 1.5, 1e-3)
    coarse = ib.simulate_run(p, tau, rtol=1e-9)
    fine = ib.simulate_run(p, tau, rtol=1e-11)
    other = ib.simulate_run(p, tau, rtol=1e-11, method="LSODA")
    for key in ("F_z", "T_y"):
        scale = np.max(np.abs(fine[key]))
        # stated tolerances (relative to the peak load): 3e-7 between rtol 1e-9 and 1e-11
        # (observed <= 3.1e-8), 1e-8 between DOP853 and LSODA at 1e-11 (observed <= 1.7e-10)
        assert np.max(np.abs(coarse[key] - fine[key])) <= 3e-7 * scale, key
        assert np.max(np.abs(other[key] - fine[key])) <= 1e-8 * scale, key


def _loads(folder, truth):
    _, runs = _read_campaign(folder)
    out = []
    for i, run in enumerate(runs):
        il = truth["runs"][i]["latch_index"]
        ch0, ch1 = run[il:, 1], run[il:, 2]
        out.append(
            (run[il:, 0] - truth["runs"][i]["latch_time"], ch0 + ch1, ib.B_LC / 2 * (ch0 - ch1))
        )
    return out


@pytest.mark.parametrize(
    ("effects", "linear"),
    [
        ({"friction": {"F_c": 0.02, "T_c": 0.0}}, "T_y"),
        ({"friction": {"F_c": 0.0, "T_c": 0.002}}, "F_z"),
        ({"friction": {"law": "lugre", "F_c": 0.02, "T_c": 0.0}}, "T_y"),
        ({"friction": {"law": "lugre", "F_c": 0.0, "T_c": 0.002}}, "F_z"),
        ({"friction": {"law": "dahl", "F_c": 0.0, "T_c": 0.002}}, "F_z"),
        ({"hardening": {"h_z": 1.0, "h_theta": 0.0}}, "T_y"),
        ({"hardening": {"h_z": 0.0, "h_theta": 1.0}}, "F_z"),
    ],
    ids=[
        "stribeck_z",
        "stribeck_theta",
        "lugre_z",
        "lugre_theta",
        "dahl_theta",
        "hardening_z",
        "hardening_theta",
    ],
)
def test_one_dof_effect_leaves_the_other_channel_linear(tmp_path, effects, linear):
    """z is decoupled from (x, theta) (M_xz = M_ztheta = 0): an effect on one of them only
    leaves the other's load the linear closed form, to integrator tolerance."""
    truth = ib.generate(tmp_path, effects, runs=2, noise=0.0, duration=1.5, seed=5)
    for i, (tau, fz, ty) in enumerate(_loads(tmp_path, truth)):
        ref = ib.closed_form_run(_physics_from_truth(truth, i), tau)
        same, other = (ty, fz) if linear == "T_y" else (fz, ty)
        key_same, key_other = ("T_y", "F_z") if linear == "T_y" else ("F_z", "T_y")
        scale = np.max(np.abs(ref[key_same]))
        assert np.max(np.abs(same - ref[key_same])) <= 1e-8 * scale
        # ... while the effect does act on its own DoF
        assert np.max(np.abs(other - ref[key_other])) > 1e-3 * np.max(np.abs(ref[key_other]))
    if "friction" in effects:
        assert truth["runs"][0]["friction"]["dofs"] == (["z"] if linear == "T_y" else ["theta"])
    else:
        h = truth["effects"]["hardening"]
        assert math.isinf(h["q0_theta"] if linear == "T_y" else h["q0_z"])


@pytest.mark.parametrize(
    ("cam", "ref"), [("no_camera", "clean"), ("no_camera_friction", "friction")]
)
def test_no_camera(tmp_path, cam, ref):
    kw = {"seed": 4, "runs": 2, "duration": 0.6}
    tn = ib.CASES[cam](tmp_path / "n", **kw)
    tc = ib.CASES[ref](tmp_path / "c", **kw)
    fn, fc = _files(tmp_path / "n"), _files(tmp_path / "c")
    assert fn["campaign.yaml"] == fc["campaign.yaml"]  # camera_rate still declared (10 Hz)
    doc, runs = _read_campaign(tmp_path / "n")
    assert doc["sensors"]["camera_rate"] == 10
    for name in ("run01.csv", "run02.csv"):
        ln = fn[name].decode().splitlines()
        lc = fc[name].decode().splitlines()
        assert ln[0] == lc[0] == HEADER
        assert [r.split(",")[:3] for r in ln] == [r.split(",")[:3] for r in lc]
        assert all(r.split(",")[3:] == ["nan"] * 3 for r in ln[1:])
        assert any(r.split(",")[3] != "nan" for r in lc[1:])
    assert all(np.all(np.isnan(r[:, 3:])) for r in runs)
    assert tn["camera"]["present"] is False and tc["camera"]["present"] is True
    assert tn["camera"]["rate"] == 10.0
    assert all(r["camera_frames"] == 0 and r["camera_rows"] == [] for r in tn["runs"])


def test_new_case_is_deterministic(tmp_path):
    kw = {"runs": 2, "duration": 0.8}
    ib.CASES["friction_lugre"](tmp_path / "a", seed=9, **kw)
    ib.CASES["friction_lugre"](tmp_path / "b", seed=9, **kw)
    ib.CASES["friction_lugre"](tmp_path / "c", seed=10, **kw)
    fa, fb, fc = _files(tmp_path / "a"), _files(tmp_path / "b"), _files(tmp_path / "c")
    assert fa == fb
    assert fa["run01.csv"] != fc["run01.csv"]
    # friction_both is the historical "friction" case with the law written out
    ib.CASES["friction"](tmp_path / "d", seed=9, **kw)
    ib.CASES["friction_both"](tmp_path / "e", seed=9, **kw)
    assert _files(tmp_path / "d") == _files(tmp_path / "e")


def test_friction_truth_and_validation(tmp_path):
    tr = ib.CASES["friction_lugre"](tmp_path / "l", runs=2, masses=[2.3, 3.4], duration=0.3)
    eff = tr["effects"]["friction"]
    assert eff["law"] == "lugre" and eff["sigma0_z"] == pytest.approx(2000.0)
    assert eff["sigma0_theta"] == pytest.approx(20.0)
    fr = [r["friction"] for r in tr["runs"]]
    assert fr[0]["law"] == "lugre" and fr[0]["dofs"] == ["z", "theta"]
    assert fr[0]["sigma1"][0] == pytest.approx(2 * 0.01 * math.sqrt(2000.0 * 2.3))
    assert fr[1]["sigma1"][0] == pytest.approx(2 * 0.01 * math.sqrt(2000.0 * 3.4))
    assert fr[0]["sigma2"] == [0.0, 0.0]
    assert fr[0]["rest_deflection"] == pytest.approx([1e-5, 1e-4])
    assert fr[0]["passive_below_speed"]["z"] > 0.016  # above the largest latch speed
    assert fr[0]["passive_below_speed"]["theta"] > math.radians(25)
    td = ib.CASES["friction_dahl"](tmp_path / "d", runs=1, duration=0.3)
    assert td["runs"][0]["friction"]["sigma0"] == pytest.approx([2000.0, 20.0])
    assert "sigma1" not in td["runs"][0]["friction"]
    ts = ib.CASES["friction_theta_only"](tmp_path / "s", runs=1, duration=0.3)
    assert ts["runs"][0]["friction"]["law"] == "stribeck"
    assert ts["runs"][0]["friction"]["dofs"] == ["theta"]
    assert ib.CASES["clean"](tmp_path / "c", runs=1, duration=0.2)["runs"][0]["friction"] is None
    for bad in (
        {"law": "coulomb"},
        {"law": "lugre", "reg": 0.1},
        {"law": "dahl", "v_s": 1e-3},
        {"F_c": -0.01},
        {"law": "lugre", "bristle_z": 0.0},
    ):
        with pytest.raises(ValueError):
            ib.generate(tmp_path / "x", {"friction": bad}, runs=1, duration=0.2)
    with pytest.raises(ValueError):
        ib.generate(tmp_path / "x", camera_rate=0.0, camera=False, runs=1, duration=0.2)


def test_campaign_shapes():
    shapes = ib.campaign_shapes()
    assert [s["name"] for s in shapes] == list(ib.CASES)
    json.dumps(shapes, allow_nan=False)
    by = {s["name"]: s for s in shapes}
    assert by["three_run_single_design"]["runs"] == 3
    assert by["three_run_single_design"]["n_designs"] == 1
    assert by["designs_masses_clean"]["n_designs"] == 2
    assert by["two_masses"]["masses"] == [2.3, 3.4, 2.3, 3.4]
    assert by["no_camera"]["camera"] is False and by["clean"]["camera"] is True
    assert by["no_camera"]["camera_rate"] == 10.0
    assert by["adc_12bit_noisy"]["adc_bits"] == 12
    assert by["adc_12bit_noisy"]["noise"] == [0.008, 0.008]
    assert by["noiseless"]["adc_bits"] is None
    assert by["cm_declared_off_22mm"]["cm_offset"] == {"d_true": -0.085, "d_declared": -0.063}
    assert by["friction_theta_only"]["friction_dofs"] == ["theta"]
    assert by["friction_dahl"]["friction_law"] == "dahl"
    assert by["hardening_z_only"]["hardening_dofs"] == ["z"]
    assert by["two_effects_bias_friction"]["library_effects"] == ["bias_load", "friction"]
    assert by["mains_pickup"]["out_of_library_effects"] == ["mains_pickup"]
    assert by["bias_torque_only"]["effects"]["bias_load"] == {"force": 0.0, "torque": 0.003}
