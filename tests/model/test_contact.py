"""Soft docking (first contact -> latch -> ringing): compiled path against the
solve_ivp reference, physical properties, the bench interface, and Table 3 /
Fig. 10 / Fig. 11 of the paper."""

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import model
from model import (
    PRESETS,
    Approach,
    CaptureResult,
    ContactParameterError,
    Interface,
    MassProperties,
    capture,
    capture_map,
    misalignment_tolerance,
)
from model.contact_reference import reference_capture

BENCH = Interface.bench()
DEG = np.pi / 180.0
MEASURED_TABLE3 = {"F_zi": -61.0, "F_zmax": -63.0, "T_yi": -61.0, "T_ymax": -47.0}

# ---------------------------------------------------------------------------
# compiled path vs the solve_ivp reference

REF_CASES = {
    # name: (joint, approach, interface, options)
    "single contact, aligned, slow, thrust": (
        "rigid",
        Approach(0.0, 0.0, 0.0, 0.008, 0.0),
        BENCH,
        {},
    ),
    "double contact (tip on wall + shaft on rim)": (
        "compliant",
        Approach(0.0102, 4.1 * DEG, 0.0, 0.02, 0.0),
        BENCH,
        {},
    ),
    "rebound, rigid joint (Fig. 10b)": (
        "rigid",
        Approach(0.0102, 4.1 * DEG, 0.0, 0.03, 0.0),
        BENCH,
        {},
    ),
    "miss outside the mouth": ("rigid", Approach(0.037, 2 * DEG, 0.001, 0.02, 0.0), BENCH, {}),
    "sliding with friction mu = 0.5": (
        "compliant",
        Approach(0.0052, -2.7 * DEG, 0.0, 0.01, 0.0),
        BENCH.replace(friction=0.5),
        {},
    ),
    "thrust off, rigid": (
        "rigid",
        Approach(0.015, 0.0, -0.002, 0.025, 0.05),
        BENCH,
        {"thrust": 0.0},
    ),
    "thrust off, compliant": (
        "compliant",
        Approach(-0.012, 3 * DEG, 0.002, 0.02, -0.05),
        BENCH,
        {"thrust": 0.0},
    ),
    "printed prototype (k, c) preset, rates": (
        PRESETS["prototype"],
        Approach(-0.018, -4 * DEG, 0.003, 0.015, 0.1),
        BENCH,
        {},
    ),
    "chi-estimated nominal design": (
        model.JointDesign.nominal(),
        Approach(0.008, 1 * DEG, 0.0, 0.035, 0.0),
        BENCH,
        {},
    ),
}


@pytest.mark.parametrize("name", list(REF_CASES))
def test_compiled_matches_solve_ivp_reference(name):
    joint, app, iface, opts = REF_CASES[name]
    res = capture(joint, None, app, iface, rtol=1e-8, t_max=1.5, **opts)
    ref = reference_capture(joint, None, app, iface, t_max=1.5, **opts)
    assert res.outcome == ref["outcome"][0]
    assert res.n_contacts == ref["n_contacts"][0]
    if ref["n_contacts"][0]:
        assert res.peak_contact_force == pytest.approx(ref["peak_contact_force"][0], rel=1e-3)
        assert res.peak("F_z") == pytest.approx(ref["peak_F_z"][0], rel=1e-3)
        assert res.peak("T_y") == pytest.approx(ref["peak_T_y"][0], rel=1e-3, abs=1e-6)
    if ref["captured"][0]:
        assert abs(res.latch_time - ref["latch_time"][0]) < 1e-3


# peaks between the steps: grazing contacts (the tip sphere touches the mouth rim
# for a fraction of a millisecond; a maximum inside one step), a single contact, a
# double contact and a rebound, on a 0.4 s window
PEAK_CASES = {
    "grazing the rim, rigid": ("rigid", Approach(0.03496, 0.68 * DEG, 0.00284, 0.02165, 0.0)),
    "grazing the rim, compliant": ("compliant", Approach(0.034986, 0.86 * DEG, 0.001, 0.0119, 0.0)),
    "single contact": REF_CASES["single contact, aligned, slow, thrust"][:2],
    "double contact": REF_CASES["double contact (tip on wall + shaft on rim)"][:2],
    "rebound": REF_CASES["rebound, rigid joint (Fig. 10b)"][:2],
}


@pytest.mark.parametrize("name", list(PEAK_CASES))
def test_peaks_between_steps_match_reference(name):
    """Peak contact force, largest penetration and peak joint loads are located
    inside the steps, on the step's continuous extension, not sampled at the step
    ends: against the reference (LSODA rtol 1e-10, peaks on its dense output). At
    the default rtol 1e-6 the peak force and the penetration are within 1e-4
    (grazing: 2e-4; measured 1.1e-4 and 6e-5 there, 1e-5 elsewhere), at rtol 1e-8
    within 1e-5 (measured 3e-6) and the joint loads within 1e-4 (measured 1.4e-5).
    Sampled at the steps they were off by up to 7 % (force) and 58 % (penetration)
    at rtol 1e-6, and 1.6 % / 29 % at rtol 1e-8."""
    joint, app = PEAK_CASES[name]
    ref = reference_capture(joint, None, app, BENCH, t_max=0.4)
    grazing = name.startswith("grazing")
    for rtol, tol in ((1e-6, 2e-4 if grazing else 1e-4), (1e-8, 1e-5)):
        res = capture(joint, None, app, BENCH, rtol=rtol, t_max=0.4, post_latch=False)
        assert res.n_contacts == ref["n_contacts"][0]
        assert res.peak_contact_force == pytest.approx(ref["peak_contact_force"][0], rel=tol)
        assert res.max_penetration == pytest.approx(ref["max_penetration"][0], rel=tol)
    assert res.peak("F_z") == pytest.approx(ref["peak_F_z"][0], rel=1e-4)
    assert res.peak("T_y") == pytest.approx(ref["peak_T_y"][0], rel=1e-4, abs=1e-9)
    assert res.first_peak("F_z") == pytest.approx(ref["first_F_z"][0], rel=1e-4)
    assert res.first_peak("T_y") == pytest.approx(ref["first_T_y"][0], rel=1e-4, abs=1e-9)


def test_reference_cases_cover_the_listed_behaviours():
    """The cases above do show what their names say."""
    r = {
        n: capture(j, None, a, i, rtol=1e-8, t_max=1.5, **o)
        for n, (j, a, i, o) in REF_CASES.items()
    }
    assert r["single contact, aligned, slow, thrust"].n_contacts == 1
    assert r["double contact (tip on wall + shaft on rim)"].max_simultaneous >= 2
    assert r["rebound, rigid joint (Fig. 10b)"].rebound
    assert r["miss outside the mouth"].outcome == "missed"
    assert r["miss outside the mouth"].n_contacts == 0
    assert r["sliding with friction mu = 0.5"].captured


# ---------------------------------------------------------------------------
# properties

ELASTIC = BENCH.replace(restitution=1.0, friction=0.0)
approach_st = st.tuples(
    st.floats(-0.024, 0.024),  # lateral [m]
    st.floats(-6.0, 6.0),  # tilt [deg]
    st.floats(-0.004, 0.004),  # lateral velocity
    st.floats(0.01, 0.04),  # closing speed
    st.floats(-0.1, 0.1),  # tilt rate
)


def _approach(t):
    x, th, vx, vz, w = t
    return Approach(x, th * DEG, vx, vz, w)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=approach_st, joint=st.sampled_from(["rigid", "compliant"]))
def test_energy_conserved_with_elastic_frictionless_contact(a, joint):
    """e = 1, mu = 0, no joint damping, no thrust: kinetic + joint springs +
    k_c delta^(n+1)/(n+1) is constant within 1e-4 through the contacts."""
    r = capture(
        joint,
        None,
        _approach(a),
        ELASTIC,
        thrust=0.0,
        damping_coefficients=np.zeros(6),
        t_max=0.4,
        rtol=1e-9,
        histories=True,
        history_dt=2e-4,
    )
    E = r.histories.signal("energy")[0]
    E = E[np.isfinite(E)]
    assert np.max(np.abs(E - E[0])) <= 1e-4 * E[0]


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    a=approach_st,
    e=st.floats(0.0, 0.95),
    mu=st.floats(0.0, 0.6),
    joint=st.sampled_from(["rigid", "compliant"]),
)
def test_energy_never_increases_with_dissipation(a, e, mu, joint):
    """Any restitution < 1, friction, joint damping (Eq. 8): the mechanical
    energy is non-increasing, to integration tolerance (1e-6 of E0 per sample)."""
    r = capture(
        joint,
        None,
        _approach(a),
        BENCH.replace(restitution=e, friction=mu),
        thrust=0.0,
        t_max=0.4,
        rtol=1e-9,
        histories=True,
        history_dt=2e-4,
    )
    E = r.histories.signal("energy")[0]
    E = E[np.isfinite(E)]
    assert np.all(np.diff(E) <= 1e-6 * E[0])
    assert E[-1] <= E[0] * (1 + 1e-6)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=approach_st, joint=st.sampled_from(["rigid", "compliant"]))
def test_mirror_symmetry(a, joint):
    """Negating offset, tilt, lateral velocity and tilt rate mirrors the
    histories: x, theta, T_y change sign, z and F_z do not."""
    x, th, vx, vz, w = a
    kw = dict(t_max=0.6, rtol=1e-9, histories=True, history_dt=1e-3, post_latch=False)
    r = capture(joint, None, Approach([x, -x], [th * DEG, -th * DEG], [vx, -vx], vz, [w, -w]), **kw)
    assert r.outcome[0] == r.outcome[1]
    assert r.n_contacts[0] == r.n_contacts[1]
    h = r.histories
    ok = np.isfinite(h.signal("z")[0]) & np.isfinite(h.signal("z")[1])
    for name, sign, scale in [
        ("x", -1, 1e-5),
        ("theta", -1, 1e-3),
        ("T_y", -1, 0.05),
        ("z", 1, 1e-5),
        ("F_z", 1, 1.0),
        ("X", -1, 1e-2),
        ("tip_x", -1, 1e-2),
    ]:
        s = h.signal(name)
        np.testing.assert_allclose(s[1][ok], sign * s[0][ok], rtol=0, atol=1e-6 * scale)


@settings(max_examples=10, deadline=None)
@given(
    side=st.sampled_from([-1.0, 1.0]),
    extra=st.floats(0.0005, 0.02),
    tilt=st.floats(-10.0, 10.0),
    vx=st.floats(0.0, 0.003),
)
def test_probe_outside_the_mouth_never_touches(side, extra, tilt, vx):
    lateral = side * (BENCH.mouth_radius + BENCH.tip_radius + extra)
    r = capture("rigid", None, Approach(lateral, tilt * DEG, side * vx, 0.02, 0.0), t_max=3.0)
    assert r.n_contacts == 0
    assert r.outcome == "missed"
    assert r.peak_contact_force == 0.0


def test_aligned_slow_approach_with_thrust_is_captured_with_one_contact():
    for joint in ("rigid", "compliant"):
        r = capture(joint, None, Approach(0.0, 0.0, 0.0, 0.005, 0.0), thrust=0.076)
        assert r.captured and r.n_contacts == 1
        assert r.post_latch is not None and len(r.post_latch) == 1


# ---------------------------------------------------------------------------
# latch hand-over and API


def test_latch_conserves_momentum_about_cj():
    """The plastic latch: linear momentum and angular momentum about CJ of the
    two bodies just before equal the combined body's just after."""
    r = capture("compliant", None, Approach([0.0052, 0.0102], [-2.7 * DEG, 4.1 * DEG], 0, 0.02, 0))
    assert r.captured.all()
    mp, cond, y = r.latch_mass, r.latch_conditions, r.end_state
    mc, md, Ic, Id = (
        2.3,
        BENCH.drogue_mass,
        MassProperties.bench_mockup().inertia_cm[1, 1],
        (BENCH.drogue_inertia),
    )
    P = np.stack([mc * y[:, 6] + md * y[:, 9], mc * y[:, 7] + md * y[:, 10]], 1)
    rx, rz = y[:, 0] - y[:, 3], y[:, 1] - y[:, 4]
    H = Ic * y[:, 8] + mc * (rz * y[:, 6] - rx * y[:, 7]) + Id * y[:, 11]
    M = mp.mass_matrix()[:, [0, 2, 4]][:, :, [0, 2, 4]]
    after = np.einsum("nij,nj->ni", M, cond.velocity[:, [0, 2, 4]])
    np.testing.assert_allclose(after[:, :2], P, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(after[:, 2], H, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(cond.displacement[:, [0, 2, 4]], y[:, 3:6])
    assert np.allclose(mp.mass, mc + md)
    # the post-latch transient is the rigid-body fidelity of model.simulate
    assert r.post_latch.fidelity == "rigid-body" and len(r.post_latch) == 2


def test_probe_offset_moves_the_reference_point_only():
    """Giving the default probe offset explicitly changes nothing."""
    a = Approach(0.008, 2 * DEG, 0.0, 0.02, 0.0)
    r0 = capture("rigid", None, a)
    r1 = capture("rigid", None, a, BENCH.replace(probe_offset=BENCH.tip_offset))
    assert r0.n_contacts == r1.n_contacts and r0.latch_time == r1.latch_time


def test_api_squeeze_len_index_pandas_and_errors():
    one = capture("rigid", None, Approach(0.01, 0.0))
    assert isinstance(one, CaptureResult) and len(one) == 1
    assert np.ndim(one.captured) == 0 and np.ndim(one.peak("F_z")) == 0
    many = capture("rigid", None, Approach([0.01, 0.02, 0.04], 0.0))
    assert len(many) == 3 and many[1].captured == many.captured[1]
    assert many[2].latch_conditions is None and many[2].outcome == "missed"
    assert many[0].peak("T_y", phase="all") >= many[0].peak("T_y")
    df = many.to_pandas()
    assert len(df) == 3 and {"captured", "peak_F_z_hat", "first_T_y_hat"} <= set(df.columns)
    sq = capture("rigid", None, Approach(0.01, 0.0), squeeze=False)
    assert len(sq) == 1 and sq.captured.shape == (1,)
    nolatch = capture("rigid", None, Approach(0.01, 0.0), post_latch=False)  # squeezed
    assert nolatch.captured and nolatch.post_latch is None
    assert nolatch.latch_conditions is not None
    with pytest.raises(TypeError):
        capture("rigid", None, Approach(0.01, 0.0), not_an_option=1)
    with pytest.raises(TypeError):
        capture(42, None, Approach(0.01, 0.0))
    with pytest.raises(model.DesignRangeError):  # a design outside Table 1 is refused
        capture([0.08, 0.04, 0.03, 0.0015, 73.0, 0.0], None, Approach(0.01, 0.0))
    with pytest.raises(ContactParameterError, match="restitution"):
        BENCH.replace(restitution=1.5)
    with pytest.raises(ValueError, match="axial_velocity"):
        Approach(0.0, 0.0, 0.0, -0.01)
    h = capture("rigid", None, Approach(0.01, 0.0), histories=True).histories
    ch = h.to_pandas()
    np.testing.assert_allclose(ch["F_ch0"] + ch["F_ch1"], ch["F_z"], atol=1e-12)
    np.testing.assert_allclose(0.069 * (ch["F_ch0"] - ch["F_ch1"]), ch["T_y"], atol=1e-12)


def test_capture_map_shape_and_pandas():
    m = capture_map(
        "rigid", None, [-0.01, 0.0, 0.01], [-2 * DEG, 2 * DEG], axial_velocity=[0.01, 0.03]
    )
    assert m.shape == (3, 2, 2)
    assert len(m.to_pandas()) == 12
    m2 = capture_map("rigid", None, [0.0, 0.05], [0.0])
    assert m2.shape == (2, 1) and m2.captured[0, 0] and not m2.captured[1, 0]


# ---------------------------------------------------------------------------
# the bench interface


def test_bench_interface_tolerates_sec51_misalignment():
    """The rigid configuration captures the +-20 mm, +-5 deg corners, and its
    computed tolerance rectangle covers them (Sec. 5.1), at closing speeds of
    10 and 20 mm/s (Eq. 18 uses 12 mm/s). At 30-40 mm/s the two corners with
    the probe tilted toward the axis are not captured within 5 s: the first
    impact spins the free chaser up (docs/validation.md)."""
    corners = [(sx * 0.020, st_ * 5 * DEG) for sx in (-1, 1) for st_ in (-1, 1)]
    for v in (0.01, 0.02):
        r = capture(
            "rigid", None, Approach([c[0] for c in corners], [c[1] for c in corners], 0, v, 0)
        )
        assert r.captured.all(), (v, r.outcome)
    tol = misalignment_tolerance(
        model.Stiffness.from_array(
            np.stack([model.TABLE3_JOINTS[k] for k in ("rigid", "compliant")])
        ),
        MassProperties.bench_mockup(),
        BENCH,
    )
    assert np.all(tol.lateral_mm >= 20.0) and np.all(tol.tilt_deg >= 5.0)
    assert np.all(tol.scale >= 1.0)
    # bisection, not a grid: the boundary is resolved to scale_max / 2**12
    assert np.all(tol.lateral_mm < 0.035e3)


# ---------------------------------------------------------------------------
# the paper: Table 3, Fig. 10, Fig. 11


def _bench_population(n=200, seed=7):
    """Approach states spread like the bench's: misalignments up to Fig. 10's
    rough case (10.2 mm, 4.1 deg), contact speeds over Fig. 11's ~5-40 mm/s,
    small residual lateral and angular rates (the vehicle is released
    'approximately along z')."""
    rng = np.random.default_rng(seed)
    return Approach(
        rng.uniform(-0.0102, 0.0102, n),
        rng.uniform(-4.1, 4.1, n) * DEG,
        rng.uniform(-0.003, 0.003, n),
        rng.uniform(0.005, 0.040, n),
        rng.uniform(-3.0, 3.0, n) * DEG,
    )


def _table3():
    a = _bench_population()
    r = {
        j: capture(j, MassProperties.bench_mockup(), a, BENCH, thrust=0.076)
        for j in ("rigid", "compliant")
    }
    both = r["rigid"].captured & r["compliant"].captured
    q = {
        "F_zi": lambda x: x.normalised_first_peak("F_z"),
        "F_zmax": lambda x: x.normalised_peak("F_z"),
        "T_yi": lambda x: x.normalised_first_peak("T_y"),
        "T_ymax": lambda x: x.normalised_peak("T_y"),
    }
    red = {}
    for k, f in q.items():
        rig, com = f(r["rigid"])[both].mean(), f(r["compliant"])[both].mean()
        red[k] = (rig, com, 100.0 * (com / rig - 1.0))
    return red, both


def test_table3_load_reductions():
    """Model reductions of the Eq. 21 normalised loads with the joint.

    Initial peak: largest |load| from first contact to the second contact
    episode; maximum: largest over the contact phase (first contact to
    latch). The post-latch ringing is left out of the maximum: with it the
    thrust-driven latch speed dominates (F_zmax / F_zi ~ 6 against the
    measured 1.3); docs/validation.md gives both readings.

    Tolerance: each reduction negative and within 25 percentage points of the
    measured one. Why 25: the drogue geometry, contact law and drogue inertia
    are assumptions (Interface.bench), the bench's approach distribution is
    known only by its range, the rigid set-up's k_x and damping are not
    measured (Eq. 19 k_x and Eq. 8 eta = 0.15 used for both), and the
    measured means themselves scatter by 30-50 % (Table 3 stds); the part the
    model does fix -- the joint's stiffness ratio -- alone gives
    sqrt(3265 / 29206) - 1 = -67 % for an impact-limited force peak.
    """
    red, both = _table3()
    assert both.mean() > 0.9
    for k, (_, _, pct) in red.items():
        assert pct < 0.0, (k, pct)
        assert abs(pct - MEASURED_TABLE3[k]) <= 25.0, (k, pct)


def test_fig10_smooth_and_rough_cases():
    """Fig. 10: smooth (5.2 mm, -2.7 deg) and rough (10.2 mm, 4.1 deg) first
    contacts, both captured by either joint; the rough one (at 30 mm/s)
    rebounds with the rigid set-up as in the paper's Fig. 10b, not with the
    compliant joint."""
    smooth = Approach(0.0052, -2.7 * DEG, 0.0, 0.02, 0.0)
    rough = Approach(0.0102, 4.1 * DEG, 0.0, 0.03, 0.0)
    for j in ("rigid", "compliant"):
        s, r = capture(j, None, smooth), capture(j, None, rough)
        assert s.captured and r.captured
        assert not s.rebound
        assert r.n_contacts >= s.n_contacts
    assert capture("rigid", None, rough).rebound
    assert not capture("compliant", None, rough).rebound


def test_fig11_loads_grow_with_contact_velocity_and_joint_lowers_them():
    """Fig. 11: contact-phase peak F_z against the contact velocity, both
    configurations (60 approach states of the bench spread at each speed)."""
    a = _bench_population(60, seed=11)
    v = np.array([0.005, 0.01, 0.02, 0.04])
    peaks = {}
    for j in ("rigid", "compliant"):
        rows = []
        for vi in v:
            r = capture(
                j, None, dataclasses.replace(a, axial_velocity=np.full(60, vi)), post_latch=False
            )
            rows.append(r.peak("F_z")[r.captured].mean())
        peaks[j] = np.array(rows)
    assert np.all(np.diff(peaks["rigid"]) > 0)
    assert np.all(np.diff(peaks["compliant"]) > 0)
    assert np.all(peaks["compliant"] < peaks["rigid"])
    # the paper: the joint's advantage is smaller at low contact velocity; the
    # model shows it too (the thrust-driven sliding loads, the same for both
    # joints, weigh more when the impact is weak), if less strongly
    reduction = peaks["compliant"] / peaks["rigid"] - 1.0
    assert reduction[0] > reduction[-1]


@pytest.mark.parametrize(
    "joint, dc", [("rigid", None), ("compliant", None), ("rigid", 0.0), ("rigid", 300.0)]
)
def test_free_flight_step_is_the_exact_solution(joint, dc):
    """The kernel's free-flight step (no contact on) against solve_ivp of the free
    equations: thrust along the turning chaser axis, each drogue DoF a damped
    oscillator (under-, un- and over-damped); spin rates from 0 to 5 rad/s."""
    from scipy.integrate import solve_ivp

    from model import _contact_kernel as K
    from model.contact import _assemble

    asm = _assemble(
        joint,
        None,
        Approach(0.01, 0.0),
        None,
        thrust=0.076,
        t_max=1.0,
        loss_factor=0.15,
        damping_coefficients=None if dc is None else np.full(6, dc),
    )
    p = asm.params[0]
    kq = p[[K.P_KX, K.P_KZ, K.P_KT]]
    cq = p[[K.P_DX, K.P_DZ, K.P_DT]]
    mq = p[[K.P_MD, K.P_MD, K.P_ID]]

    def f(t, y):
        d = np.zeros(12)
        d[:6] = y[6:]
        d[6] = p[K.P_THRUST] * np.sin(y[2]) / p[K.P_MC]
        d[7] = p[K.P_THRUST] * np.cos(y[2]) / p[K.P_MC]
        d[9:] = -(kq * y[3:6] + cq * y[9:]) / mq
        return d

    for w in (0.0, 1e-3, 0.3, 5.0):
        y0 = np.array([0.01, -0.1, 0.05, 1e-5, -2e-5, 3e-4, 0.003, 0.02, w, 0.01, -0.02, 0.3])
        for h in (1e-4, 3e-3, 0.05):
            ref = solve_ivp(f, (0, h), y0, method="DOP853", rtol=1e-13, atol=1e-16).y[:, -1]
            W = np.zeros((K.NR, K.NS))
            W[K.R_Y] = y0
            K._free_flight(W, np.int64(K.R_Y), np.int64(K.R_YT), h, p)
            np.testing.assert_allclose(W[K.R_YT], ref, rtol=1e-9, atol=1e-15)


def test_kernel_tanh_and_rotated_sincos_match_libm():
    """The kernel's own tanh (friction law) and the chaser angle's cos, sin by
    rotation from a reference angle agree with libm to a few ulp, across the
    reference renewals."""
    import math

    from model import _contact_kernel as K

    x = np.concatenate(
        [np.linspace(-25.0, 25.0, 20001), np.logspace(-300, 1.5, 2000), [0.0, 0.625, 19.1]]
    )
    x = np.concatenate([x, -x])
    for v in x:
        t, ref = K._tanh(v), math.tanh(v)
        assert abs(t - ref) <= 2 * np.spacing(abs(ref)), v
    S = np.zeros(K.NSW)
    S[K.S_REF + 1] = 1.0
    rng = np.random.default_rng(3)
    a = np.cumsum(rng.normal(0.0, 3e-3, 5000)) + 0.4  # steps of mrad, renewals past 0.01
    for v in a:
        c, s = K._sincos_near(v, S)
        assert abs(c - math.cos(v)) <= 4e-16 and abs(s - math.sin(v)) <= 4e-16, v
    assert abs(S[K.S_REF] - a[-1]) < 0.01


def test_tsitouras_tableau_and_continuous_extension_orders():
    """The contact integrator's Tsitouras 5(4) coefficients as typed: the
    stage times are the row sums, the solution meets the order-5 conditions
    (quadrature to c^4 and the four trees of orders 3-4 with A), the embedded
    solution the order-4 quadrature conditions, and the continuous extension
    (used by the peak search) the order-4 quadrature conditions at every s and
    the solution's weights at s = 1."""
    from model import _contact_kernel as K

    A = np.zeros((7, 7))
    A[1, 0] = K._A21
    A[2, :2] = K._A31, K._A32
    A[3, :3] = K._A41, K._A42, K._A43
    A[4, :4] = K._A51, K._A52, K._A53, K._A54
    A[5, :5] = K._A61, K._A62, K._A63, K._A64, K._A65
    b = np.array([K._B1, K._B2, K._B3, K._B4, K._B5, K._B6, 0.0])
    A[6] = b  # FSAL
    c = A.sum(1)
    np.testing.assert_allclose(c, [0, 0.161, 0.327, 0.9, 0.9800255409045097, 1, 1], atol=1e-14)
    for q in range(5):
        assert abs(b @ c**q - 1 / (q + 1)) < 1e-13, q
    Ac = A @ c
    for val, ref in ((b @ Ac, 1 / 6), (b @ (c * Ac), 1 / 8), (b @ A @ c**2, 1 / 12)):
        assert abs(val - ref) < 1e-13
    assert abs(b @ A @ Ac - 1 / 24) < 1e-13
    e = np.array([K._E1, K._E2, K._E3, K._E4, K._E5, K._E6, K._E7])
    bhat = b - e
    for q in range(4):
        assert abs(bhat @ c**q - 1 / (q + 1)) < 1e-13, q
    assert abs(bhat @ c**4 - 1 / 5) > 1e-4  # a genuine order-4 estimate
    for s in np.linspace(0.0, 1.0, 11):
        w = np.array(K._dense_weights.py_func(s))
        for q in range(4):
            assert abs(w @ c**q - s ** (q + 1) / (q + 1)) < 1e-13, (s, q)
    np.testing.assert_allclose(K._dense_weights.py_func(1.0), b, atol=1e-13)
