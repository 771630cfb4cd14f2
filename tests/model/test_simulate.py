"""The exact transient solution against a reference integrator and itself."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from model import (
    Conditions,
    JointDesign,
    MassProperties,
    Stiffness,
    box_inertia,
    simulate,
    stiffness,
    time_response,
)
from model._modal import modal_stats
from model.assembly import _assemble
from model.conditions import DOF_SETS
from model.reference import reference_peaks, reference_system

NOMINAL = JointDesign.nominal()
OFFSET_MASS = MassProperties(
    3.1, [[0.02, 0.001, 0.0], [0.001, 0.03, 0.002], [0.0, 0.002, 0.025]], [0.012, -0.008, -0.09]
)
# the SROC chaser (studies/sroc.yaml) with a 5 mm lateral CM offset: widely separated modes
SROC_OFFSET = MassProperties(20.0, [0.278, 0.278, 0.170], [0.005, 0.0, -0.21])
# symmetric about the joint axis, CM off it in x and y alike: repeated frequencies in 6 DoF
SYMMETRIC_OFFSET = MassProperties(2.3, [0.02, 0.02, 0.01], [0.006, 0.006, -0.085])

CASES = [
    # (fidelity, dofs, loss factor, mass, conditions)
    ("paper", "planar", 0.15, None, None),
    ("rigid-body", "planar", 0.15, None, None),
    ("paper", "planar", 3.0, None, None),  # overdamped, zeta = 1.5
    ("paper", "planar", 2.0, None, None),  # critically damped
    ("rigid-body", "planar", 3.0, None, None),  # overdamped coupled modes
    ("paper", "planar", 1e-4, None, None),  # nearly undamped
    ("rigid-body", "planar", 1e-3, None, None),  # nearly undamped, coupled
    # CM off the axis in x: x, z and theta form one 3-DoF block
    ("rigid-body", "planar", 0.15, OFFSET_MASS, Conditions(force=[0.01, 0.0, 0.076])),
    ("rigid-body", "planar", 2.5, OFFSET_MASS, None),  # overdamped 3-DoF block
    ("rigid-body", "planar", 1e-3, OFFSET_MASS, None),  # nearly undamped 3-DoF block
    (
        "rigid-body",
        "6dof",
        0.15,
        OFFSET_MASS,
        Conditions(velocity=[0.004, -0.003, 0.012, 0.1, 0.4, -0.05], force=[0.0, 0.0, 0.076]),
    ),
    (
        "paper",
        "6dof",
        0.15,
        OFFSET_MASS,
        Conditions(
            velocity=[0.004, -0.003, 0.012, 0.1, 0.4, -0.05],
            displacement=[1e-4, 0, -2e-4, 0, 0.01, 0],
            torque=[0.0, 0.002, 0.0],
        ),
    ),
    # lightly damped off-axis 3-DoF block (many slow periods before the envelope proves the peak)
    ("rigid-body", "planar", 0.02, OFFSET_MASS, Conditions(force=[0.01, 0.0, 0.076])),
    # widely separated frequencies (f_max / f_min ~ 20) in the off-axis 3-DoF block
    ("rigid-body", "planar", 0.15, SROC_OFFSET, Conditions(force=[0.0, 0.0, 0.076])),
    ("rigid-body", "planar", 0.02, SROC_OFFSET, None),
    # repeated frequencies: x-theta and y-phi pairs coincide (6-DoF block)
    (
        "rigid-body",
        "6dof",
        0.15,
        SYMMETRIC_OFFSET,
        Conditions(velocity=[0.004, 0.004, 0.012, 0.1, 0.1, 0.0]),
    ),
]


def _quiet_start(fidelity, dofs, eta, mass, cond):
    """The same case started with zero joint loads (q0 = -c v0 / k): every load peak then
    lies at t > 0, whatever the damping (heavily damped loads otherwise peak at t = 0)."""
    cond = Conditions() if cond is None else cond
    ((M, k, c, q0, v0, Q),) = reference_system(
        NOMINAL, mass, cond, fidelity=fidelity, dofs=dofs, loss_factor=eta
    )
    disp = np.zeros(6)
    disp[list(DOF_SETS[dofs])] = -c * v0 / k
    return Conditions(
        velocity=cond.velocity, displacement=disp, force=cond.force, torque=cond.torque
    )


QUIET = [
    (f, d, eta, m, _quiet_start(f, d, eta, m, c))
    for f, d, eta, m, c in CASES
    if eta >= 2.0  # the over- and critically damped cases
]


@pytest.mark.parametrize("fidelity,dofs,eta,mass,cond", CASES + QUIET)
def test_exact_peaks_match_solve_ivp(fidelity, dofs, eta, mass, cond):
    # The reference builds M, K, C and Q itself (model/reference.py), integrates with RK45 at
    # rtol 1e-11 and puts each peak at a root of y'(t). Measured agreement 1e-11..1e-14 on the
    # peaks; tolerances: 1e-9 relative on peaks, 1e-8 s on peak times, 1e-6 s on envelope times.
    horizon = 3.0
    kw = dict(fidelity=fidelity, dofs=dofs, loss_factor=eta)
    r = simulate(NOMINAL, mass, cond, horizon=horizon, squeeze=False, **kw)
    ref = reference_peaks(NOMINAL, mass, cond, t_end=horizon, **kw)
    np.testing.assert_allclose(r.peak_load, ref["peak_load"], rtol=1e-9)
    np.testing.assert_allclose(r.peak_deflection, ref["peak_deflection"], rtol=1e-9)
    np.testing.assert_allclose(r.peak_time, ref["peak_time"], rtol=0, atol=1e-8)
    ok = np.isfinite(ref["envelope_times"])  # NaN: defective (critically damped) modes
    np.testing.assert_allclose(r.envelope_times[ok], ref["envelope_times"][ok], rtol=0, atol=1e-6)
    if cond is not None and np.any(cond.displacement):
        assert np.all(ref["peak_time"] > 1e-3), "a quiet start must peak after t = 0"


def test_exact_path_against_equations_written_in_the_test():
    """The bench (2.3 kg, CM 85 mm behind CJ) on the Table 3 compliant joint, rigid body:
    M, K, C and the fan load assembled here by hand, integrated by DOP853."""
    m, d = 2.3, -0.085
    Iy_cm = 2.3 / 12 * (0.10**2 + 0.10**2)  # box 10 x 20 x 10 cm, about y (vertical)
    kx, kz, kt = 16570.0, 3265.0, 12.88
    # q = (x, z, theta): the CM moves by (x + d theta, z), so M_x,theta = m d
    M = np.array([[m, 0, m * d], [0, m, 0], [m * d, 0, Iy_cm + m * d * d]])
    K = np.array([kx, kz, kt])
    C = 0.15 * np.sqrt(K * np.diagonal(M))  # Eq. 8 with the Eq. 2 masses
    v0 = np.array([0.005, 0.012, np.deg2rad(23.0)])  # Eq. 18
    f = 0.076  # the fans (Sec. 5.1), along z at the CM
    Q = np.array([0.0, f, 0.0])
    Minv = np.linalg.inv(M)

    def rhs(_t, s):
        q, v = s[:3], s[3:]
        return np.r_[v, Minv @ (Q - K * q - C * v)]

    t = np.linspace(0, 3, 300001)
    sol = solve_ivp(
        rhs, (0, 3), np.r_[0, 0, 0, v0], method="DOP853", rtol=1e-12, atol=1e-15, t_eval=t
    )
    loads = K[:, None] * sol.y[:3] + C[:, None] * sol.y[3:]
    r = simulate(
        Stiffness.from_array([kx, kx, kz, kt, kt, 40.0]),
        MassProperties(m, box_inertia(m, (0.10, 0.20, 0.10)), (0, 0, d)),
        Conditions(velocity=[0.005, 0, 0.012, 0, np.deg2rad(23.0), 0], force=[0, 0, f]),
        fidelity="rigid-body",
        damping_coefficients=[C[0], C[0], C[1], C[2], C[2], 0.1],
        horizon=3.0,
    )
    # a 10 us grid resolves the peaks to (2 pi f dt)^2 / 8 ~ 2e-7 relative
    np.testing.assert_allclose(r.peak_load, np.abs(loads).max(axis=1), rtol=1e-6)
    assert np.all(np.abs(loads).max(axis=1) <= r.peak_load * (1 + 1e-10))


def test_vectorised_batch_equals_one_by_one():
    rng = np.random.default_rng(3)
    x = np.tile(NOMINAL.to_array(), (6, 1))
    x[:, 3] = rng.uniform(0.0015, 0.0045, 6)
    x[:, 4] = rng.uniform(53, 73, 6)
    for fid in ("paper", "rigid-body"):
        batch = simulate(x, fidelity=fid)
        for i in (0, 5):
            one = simulate(x[i], fidelity=fid)
            np.testing.assert_allclose(batch.peak_load[i], one.peak_load, rtol=1e-13)
            np.testing.assert_allclose(batch.frequencies[i], one.frequencies, rtol=1e-12)


def test_modal_kernel_equals_closed_form_on_sdof():
    # one oscillator written in modal form, through the generic kernel
    m, k, c, v0 = 2.3, 1573.0, 6.0, 0.012
    sigma, wd = c / (2 * m), np.sqrt(k / m - (c / (2 * m)) ** 2)
    lam = np.array([[-sigma + 1j * wd, -sigma - 1j * wd]])
    # y = k q + c q', q = v0/wd e^{-sigma t} sin(wd t) = Re(R e^{lam t}) * 2 with R = v0/(2j wd)
    Rq = v0 / (2j * wd)
    res = (k + c * lam) * Rq
    out = modal_stats(lam, res, np.array([[2.0, 0.0]]), np.zeros(1), np.array([0.5, 0.1]), 5.0, 16)
    mp = MassProperties(m, [0.01, 0.02, 0.02], [0, 0, 0])
    r = simulate(
        Stiffness.from_array([1e4, 1e4, k, 1, 1, 1]),
        mp,
        Conditions(velocity=[0, 0, v0, 0, 0, 0]),
        damping_coefficients=[1, 1, c, 1, 1, 1],
    )
    assert out[0, 0] == pytest.approx(r.peak("F_z"), rel=1e-12)
    assert out[0, 5] == pytest.approx(r.envelope_time("F_z", 0.5), rel=1e-10)
    assert out[0, 6] == pytest.approx(r.envelope_time("F_z", 0.1), rel=1e-10)


@pytest.mark.parametrize("fidelity", ["paper", "rigid-body"])
def test_time_response_consistent_with_peaks(fidelity):
    t = np.linspace(0, 3, 30001)
    h = time_response(NOMINAL, t=t, fidelity=fidelity)
    r = simulate(NOMINAL, fidelity=fidelity)
    for j in range(3):
        grid_max = np.abs(h.load[j]).max()
        assert grid_max <= r.peak_load[j] * (1 + 1e-12)
        assert grid_max == pytest.approx(r.peak_load[j], rel=1e-4)
    # load-cell channels invert Eq. 20
    F0, F1 = h.signal("F_ch0"), h.signal("F_ch1")
    np.testing.assert_allclose(F0 + F1, h.signal("F_z"), atol=1e-12)
    np.testing.assert_allclose(0.138 / 2 * (F0 - F1), h.signal("T_y"), atol=1e-12)
    df = h.to_pandas()
    assert {"t_s", "F_z", "T_y", "F_ch0", "F_ch1", "theta"} <= set(df.columns)


def test_envelope_time_holds_after_tp():
    t = np.linspace(0, 5, 50001)
    for fid in ("paper", "rigid-body"):
        h = time_response(NOMINAL, t=t, fidelity=fid)
        r = simulate(NOMINAL, fidelity=fid)
        for load, j in (("F_z", 1), ("T_y", 2)):
            for p in (0.5, 0.1):
                tp = r.envelope_time(load, p)
                after = np.abs(h.load[j, t > tp])
                assert after.max() <= p * r.peak(load) * (1 + 1e-9)
        assert r.envelope_time("F_z", 0.1) > r.envelope_time("F_z", 0.5)


def test_sdof_envelope_times_closed_form():
    # underdamped, no load: t_p = ln(A / (p peak)) / sigma
    r = simulate(NOMINAL)
    m, k = 2.293, stiffness(NOMINAL).k_z
    c = 0.15 * np.sqrt(k * m)
    sigma = c / (2 * m)
    assert np.log(2) / sigma < r.envelope_time("F_z", 0.5) < np.log(2) / sigma + 0.1


def test_frequencies_and_damping_ratios():
    r = simulate(NOMINAL, fidelity="paper")
    mp = MassProperties.fem_mockup()
    k = stiffness(NOMINAL)
    expect = np.sort(
        [
            np.sqrt(k.k_x / mp.mass),
            np.sqrt(k.k_z / mp.mass),
            np.sqrt(k.k_theta / mp.inertia_cj()[1, 1]),
        ]
    ) / (2 * np.pi)
    np.testing.assert_allclose(r.frequencies, expect, rtol=1e-12)
    np.testing.assert_allclose(r.damping_ratios, 0.075, rtol=1e-12)  # Eq. 7
    rb = simulate(NOMINAL, fidelity="rigid-body")
    # CM offset couples x and theta: the low mode drops below the paper's f_theta
    assert rb.frequencies[0] < r.frequencies[0]
    assert rb.frequencies[1] == pytest.approx(r.frequencies[1])  # axial unchanged


def test_rigid_body_equals_paper_when_cm_at_joint_centre():
    mp = MassProperties(2.3, [0.004, 0.004, 0.004], [0, 0, 0])
    a = simulate(NOMINAL, mp, fidelity="paper", dofs="6dof")
    b = simulate(NOMINAL, mp, fidelity="rigid-body", dofs="6dof")
    np.testing.assert_allclose(a.peak_load, b.peak_load, rtol=1e-12)


def test_constant_load_steady_state():
    cond = Conditions(velocity=np.zeros(6), force=[0.0, 0.0, 0.076])
    r = simulate(NOMINAL, MassProperties.bench_mockup(), cond)
    # a step load drives the deflection to (1 + exp(-zeta pi / sqrt(1 - zeta^2))) f / k
    z, k_z = 0.075, stiffness(NOMINAL).k_z
    overshoot = 1 + np.exp(-z * np.pi / np.sqrt(1 - z * z))
    assert r.deflection("z") == pytest.approx(0.076 / k_z * overshoot, rel=1e-12)
    assert r.peak_time[1] > 0 and r.peak("F_z") > 0.076


def test_result_accessors_and_dataframe():
    r = simulate([NOMINAL, JointDesign.prototype()], fidelity="rigid-body")
    assert len(r) == 2
    assert r.extrapolated.tolist() == [False, True]
    np.testing.assert_allclose(r.normalised_peak("F_z"), r.peak("F_z") / 0.013)
    df = r.to_pandas()
    assert {"peak_F_z", "peak_T_y_hat", "t50_F_z", "t10_T_y", "f1_Hz"} <= set(df.columns)
    with pytest.raises(KeyError, match="T_x"):
        r.peak("T_x")


def test_bad_inputs():
    with pytest.raises(ValueError, match="fidelity"):
        simulate(NOMINAL, fidelity="fem")
    with pytest.raises(ValueError, match="dofs"):
        simulate(NOMINAL, dofs="3d")
    with pytest.raises(ValueError, match="batch"):
        simulate(
            np.tile(NOMINAL.to_array(), (3, 1)),
            conditions=Conditions(velocity=np.ones((2, 6)) * 0.01),
        )


# ---------------------------------------------------------------- properties

designs = st.tuples(
    st.floats(0.060, 0.090),
    st.floats(0.030, 0.055),
    st.floats(0.0135, 0.0195),
    st.floats(0.0015, 0.0045),
    st.floats(53, 73),
    st.floats(0, 0.015),
).filter(lambda d: d[1] < d[0] - 1e-3)
fidelities = st.sampled_from(["paper", "rigid-body"])


@settings(max_examples=25, deadline=None)
@given(designs, fidelities, st.floats(0.1, 10.0))
def test_loads_scale_linearly_with_initial_velocity(d, fid, s):
    c1 = Conditions()
    c2 = Conditions(velocity=c1.velocity * s)
    a = simulate(np.array(d), conditions=c1, fidelity=fid)
    b = simulate(np.array(d), conditions=c2, fidelity=fid)
    np.testing.assert_allclose(b.peak_load, s * a.peak_load, rtol=1e-9)
    np.testing.assert_allclose(b.normalised_peak("T_y"), a.normalised_peak("T_y"), rtol=1e-9)


@settings(max_examples=15, deadline=None)
@given(designs, fidelities)
def test_energy_never_grows(d, fid):
    t = np.linspace(0, 2, 4001)
    h = time_response(np.array(d), t=t, fidelity=fid)
    sys = _assemble(np.array(d), None, None, fid, "planar", None, 0.15)
    M, k = sys.M[0], sys.k[0]
    q, v = h.deflection, h.velocity
    E = 0.5 * np.einsum("it,ij,jt->t", v, M, v) + 0.5 * np.einsum("i,it->t", k, q * q)
    assert np.all(np.diff(E) <= 1e-12 * E[0])


@settings(max_examples=25, deadline=None)
@given(designs, st.floats(1.01, 3.0), st.sampled_from([0, 2, 4]))
def test_stiffer_joint_never_lowers_undamped_peak(d, s, j):
    k = stiffness(np.array(d)).as_array()[0]
    k2 = k.copy()
    k2[j] *= s
    zero_c = np.zeros(6)
    a = simulate(Stiffness.from_array(k), damping_coefficients=zero_c)
    b = simulate(Stiffness.from_array(k2), damping_coefficients=zero_c)
    col = {0: 0, 2: 1, 4: 2}[j]
    assert b.peak_load[col] >= a.peak_load[col] * (1 - 1e-12)


def test_results_know_how_to_become_a_figure():
    h = time_response(NOMINAL, t=np.linspace(0, 1, 101), fidelity="rigid-body")
    fig = h.plot(("F_z", "T_y", "F_ch0"))
    assert len(fig.data) == 3
    assert fig.layout.yaxis.title.text == "F_z [N]" and fig.layout.yaxis2.title.text == "T_y [N m]"
    r = simulate([NOMINAL, JointDesign.prototype()])
    assert len(r.plot().data[0].x) == 2


@pytest.mark.parametrize("dofs", ["planar", "6dof"])
def test_fused_paper_path_equals_general_path(dofs):
    rng = np.random.default_rng(8)
    x = np.tile(NOMINAL.to_array(), (200, 1))
    x[:, 0] = rng.uniform(0.07, 0.09, 200)
    x[:, 3] = rng.uniform(0.0015, 0.0045, 200)
    x[:, 5] = rng.uniform(0, 0.015, 200)
    cond = Conditions(velocity=[0.004, 0.002, 0.012, 0.1, 0.4, 0.05], force=[0.0, 0.0, 0.05])
    fast = simulate(x, OFFSET_MASS, cond, dofs=dofs)  # designs: the fused kernel
    slow = simulate(stiffness(x), OFFSET_MASS, cond, dofs=dofs)  # Stiffness: general path
    for name in (
        "peak_load",
        "peak_time",
        "first_peak",
        "initial_load",
        "envelope_times",
        "peak_deflection",
        "frequencies",
        "damping_ratios",
        "contact_velocity",
    ):
        np.testing.assert_allclose(
            getattr(fast, name), getattr(slow, name), rtol=1e-12, err_msg=name
        )
    assert fast.dofs == slow.dofs


@pytest.mark.parametrize("eta", [0.0, 0.15, 1.2, 2.0 - 1e-12, 2.0, 3.0])
def test_fused_paper_path_equals_general_path_at_any_damping(eta):
    """The fused kernel's SIMD pass covers underdamped oscillators; undamped, critically
    damped and overdamped ones (and a DoF at rest, whose response is identically zero, and
    one released from rest against a load) go through the scalar code: both must give the
    general path's numbers, over more than one chunk of CHI_BLOCK designs."""
    rng = np.random.default_rng(9)
    n = 300
    x = np.tile(NOMINAL.to_array(), (n, 1))
    x[:, 0] = rng.uniform(0.07, 0.09, n)
    x[:, 3] = rng.uniform(0.0015, 0.0045, n)
    x[:, 4] = rng.uniform(54.0, 72.0, n)
    vel = np.zeros((n, 6))
    vel[:, 2] = 0.012
    vel[:, 4] = rng.uniform(-0.5, 0.5, n)
    vel[::3, 4] = 0.0
    force = np.zeros((n, 3))
    force[:, 0] = rng.choice([-0.05, 0.0, 0.05], n)  # x released from rest against a load
    cond = Conditions(velocity=vel, force=force)
    fast = simulate(x, OFFSET_MASS, cond, dofs="6dof", loss_factor=eta)
    slow = simulate(stiffness(x), OFFSET_MASS, cond, dofs="6dof", loss_factor=eta)
    for name in (
        "peak_load",
        "peak_time",
        "first_peak",
        "first_time",
        "initial_load",
        "envelope_times",
        "peak_deflection",
        "frequencies",
        "damping_ratios",
    ):
        np.testing.assert_allclose(
            getattr(fast, name), getattr(slow, name), rtol=1e-12, atol=1e-300, err_msg=name
        )


def test_adaptive_peak_search_never_below_fixed_march_or_dense_grid():
    """The adaptive modal peak search against the former fixed 12-points-per-period march and
    a dense grid, on random signals of three modes: lightly damped (zeta down to 0.002),
    widely separated (up to 50x) and repeated frequencies, with and without a steady part."""
    from model._modal import NTAYLOR, SCRATCH, _modal_peak, _modal_peak_grid

    rng = np.random.default_rng(11)
    for case in range(300):
        f = np.exp(rng.uniform(np.log(0.5), np.log(25.0), 3))
        if case % 3 == 1:
            f[1] = f[0] * (1 + 1e-9)  # repeated frequency
        zeta = np.exp(rng.uniform(np.log(0.002), np.log(0.3), 3))
        w = 2 * np.pi * f
        lam = np.empty(6, complex)
        lam[0::2] = -zeta * w + 1j * w * np.sqrt(1 - zeta**2)
        lam[1::2] = np.conj(lam[0::2])
        res = np.empty(6, complex)
        res[0::2] = rng.normal(size=3) + 1j * rng.normal(size=3)
        res[1::2] = np.conj(res[0::2])
        wgt = np.array([2.0, 0.0] * 3)
        yss = 0.0 if case % 2 else rng.normal()
        zc = np.empty((SCRATCH, 6), complex)
        zr = np.empty((SCRATCH, 6))
        ct = np.empty(NTAYLOR)
        new = _modal_peak(lam, res, wgt, yss, 20.0, 12, zc, zr, ct)
        old = _modal_peak_grid(lam, res, wgt, yss, 20.0, 12, zc, zr)
        assert new[0] >= old[0] * (1 - 1e-13), (case, new, old)
        t = np.linspace(0.0, min(20.0, new[1] + 2.0 / f.min()), 200001)
        y = yss + (wgt * res * np.exp(np.outer(t, lam))).real.sum(axis=1)
        assert np.abs(y).max() <= new[0] * (1 + 1e-12), (case, np.abs(y).max(), new)
        # the value reported is |y| at the time reported
        y_at = yss + (wgt * res * np.exp(lam * new[1])).real.sum()
        assert abs(y_at) == pytest.approx(new[0], rel=1e-12)


@pytest.mark.parametrize("ppp", [8, 12, 16])
def test_refined_peaks_are_the_roots_of_the_derivative(ppp):
    """Each refined maximum of the adaptive search (Taylor series about the step's middle,
    Newton from the root of its quadratic model, stopped on the error bound) against the
    root of y'(t) found by bisection to the last bit, on random signals: lightly damped
    pairs (zeta 1e-3), nearly real pairs (zeta 0.999), over-damped real modes, repeated
    and widely separated (up to 100x) frequencies, with and without a steady part."""
    from scipy.optimize import brentq

    from model._modal import NTAYLOR, SCRATCH, _modal_peak

    rng = np.random.default_rng(5)
    checked = 0
    for case in range(240):
        kind = case % 4
        f = np.exp(rng.uniform(np.log(0.3), np.log(30.0), 3))
        zeta = np.exp(rng.uniform(np.log(1e-3), np.log(0.5), 3))
        if kind == 1:
            f[1] = f[0] * (1 + 1e-9)  # repeated frequency
        elif kind == 2:
            zeta[rng.integers(3)] = 0.999  # a nearly real pair
        w = 2 * np.pi * f
        lam = np.empty(6, complex)
        lam[0::2] = -zeta * w + 1j * w * np.sqrt(1 - zeta**2)
        lam[1::2] = np.conj(lam[0::2])
        res = np.empty(6, complex)
        res[0::2] = rng.normal(size=3) + 1j * rng.normal(size=3)
        res[1::2] = np.conj(res[0::2])
        wgt = np.array([2.0, 0.0] * 3)
        if kind == 3:  # one pair replaced by two over-damped real modes
            lam[4], lam[5] = -0.4 * w[2], -2.5 * w[2]
            res[4], res[5] = rng.normal(), rng.normal()
            wgt[4], wgt[5] = 1.0, 1.0
        yss = 0.0 if case % 2 else rng.normal()

        def y(t, order=0, lam=lam, res=res, wgt=wgt, yss=yss):
            z = (wgt * res * lam**order * np.exp(lam * t)).real.sum()
            return z + (yss if order == 0 else 0.0)

        zc = np.empty((SCRATCH, 6), complex)
        zr = np.empty((SCRATCH, 6))
        ct = np.empty(NTAYLOR)
        pk, tp, fs, tf = _modal_peak(lam, res, wgt, yss, 20.0, ppp, zc, zr, ct)
        dt = 2 * np.pi / (np.abs(lam[wgt != 0]).max() * ppp)
        for value, t in ((pk, tp), (fs, tf)):
            a, b = t - 0.01 * dt, t + 0.01 * dt
            if t <= 0.01 * dt or y(a, 1) * y(b, 1) > 0.0:
                continue  # a maximum at t = 0 or at the horizon
            root = brentq(lambda s: y(s, 1), a, b, xtol=1e-16, rtol=8.9e-16, maxiter=500)
            # the stopping rule's bound is 1e-10 of a grid step
            assert abs(t - root) <= 1e-9 * dt, (case, t, root, dt)
            # the value: |y| at the root, to the march's own accuracy (its complex
            # recurrence over many steps: main's kernel is off by up to 4e-14 of the envelope)
            env = (wgt * np.abs(res) * np.exp(lam.real * root)).sum() + abs(yss)
            assert abs(value - abs(y(root))) <= 1e-13 * env, (case, value, abs(y(root)))
            checked += 1
    assert checked > 200


def _block_roots():
    """A compiled caller of the coupled block's root finder (its helpers have no Python
    entry point): (eigenvalues, weights, characteristic polynomial) of one block."""
    from numba import njit

    from model._block import _block_modes

    @njit
    def roots(n, M, k, c):
        deg = 2 * n
        lam = np.empty(deg, np.complex128)
        rq = np.empty((3, deg), np.complex128)
        rf = np.empty((3, deg), np.complex128)
        wgt = np.empty(deg)
        cf = np.empty(7)
        q = np.ones(n)
        v = np.ones(n)
        _block_modes(
            n, M, k, c, q, v, lam, rq, rf, wgt, np.empty(3), np.empty((3, 3, 3)),
            np.empty((3, 3, 3)), cf, np.empty(7), np.empty(7), np.empty(7),
            np.empty(deg, np.complex128), np.empty((3, 3), np.complex128),
            np.empty(3, np.complex128),
        )  # fmt: skip
        return lam, wgt, cf

    return roots


@pytest.mark.parametrize(
    "kind", ["light", "over", "nearly-real", "separated", "repeated", "mixed", "two-dof"]
)
def test_block_roots_against_extended_precision(kind):
    """The roots of det(s^2 M + s C + K) of 2- and 3-DoF blocks (Aberth on conjugate pairs,
    the general Aberth when a pair has real roots) against mpmath's at 50 digits: every
    root found once, with a backward error of a few roundings, and to 1e-10 relative where
    it is well separated from the others (near-double roots are ill-conditioned)."""
    import mpmath

    roots = _block_roots()
    rng = np.random.default_rng(["light", "over", "nearly-real", "separated", "repeated",
                                 "mixed", "two-dof"].index(kind))  # fmt: skip
    mpmath.mp.dps = 50
    for _ in range(40):
        n = 2 if kind == "two-dof" else 3
        B = rng.normal(size=(n, n))
        M = B @ B.T + np.diag(rng.uniform(0.5, 2.0, n))
        k = np.exp(rng.uniform(0.0, 4.0, n))
        if kind == "separated":
            k = k * np.array([1.0, 1e4, 1e2])[:n]
        if kind == "repeated":  # two equal undamped frequencies, weakly coupled
            M = np.diag([1.0, 1.0, 2.0]) + 1e-9 * (B + B.T)
            k = np.array([3.0, 3.0, 5.0]) * (1 + 1e-12 * rng.normal(size=3))
        zeta = {"light": 1e-3, "over": 3.0, "nearly-real": 0.999, "separated": 0.15,
                "repeated": 0.02, "mixed": 0.0, "two-dof": 0.5}[kind]  # fmt: skip
        zeta = np.full(n, zeta)
        if kind == "mixed":
            zeta = np.array([2.5, 0.01, 0.3])
        if kind == "nearly-real":
            M = np.diag(np.diag(M)) + 1e-3 * (B + B.T)  # nearly uncoupled: nearly critical
        c = 2.0 * zeta * np.sqrt(k * np.diag(M))
        lam, wgt, cf = roots(n, M, k, c)
        coeffs = [mpmath.mpf(float(x)) for x in cf[: 2 * n + 1][::-1]]
        exact = mpmath.polyroots(coeffs, maxsteps=400, extraprec=200)
        exact = np.array([complex(r) for r in exact])
        scale = np.abs(exact).max()
        # backward error: |p(z)| against sum |c_i| |z|^i
        for z in lam:
            pz = sum(cf[i] * z**i for i in range(2 * n + 1))
            size = sum(abs(cf[i]) * abs(z) ** i for i in range(2 * n + 1))
            assert abs(pz) <= 1e-13 * size, (kind, z, abs(pz) / size)
        # each exact root matched by one computed root (greedy nearest)
        left = list(lam)
        for i, r in enumerate(exact):
            j = int(np.argmin([abs(z - r) for z in left]))
            z = left.pop(j)
            gap = np.delete(np.abs(exact - r), i).min()
            # Aberth's stopping rule (last correction below 1e-6 while converging with
            # order >= 1.5) leaves up to 7e-12 on nearly real pairs, and a near-double root
            # is fixed only to ~sqrt(rounding) (main's kernel: 1.3e-11 on the nearly real
            # pairs here, 1.4e-6 relative on a triple root)
            tol = 1e-10 * abs(r) if gap > 1e-3 * abs(r) else 1e-5 * scale
            assert abs(z - r) <= tol, (kind, z, r, gap)
        # one weighted member per complex pair, weight 1 per real root
        assert wgt.sum() == pytest.approx(2 * n)
