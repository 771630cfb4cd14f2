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
