"""The model's public API: one design in, scalars out; one keyword set for every entry point."""

import inspect

import numpy as np
import pytest

import model
from model import Conditions, JointDesign, MassProperties, simulate, stiffness, time_response

NOMINAL = JointDesign.nominal()

#: Every public function of the model that takes a joint (designs or stiffness).
ENTRY_POINTS = [model.stiffness, model.simulate, model.simulate_chunks, model.time_response]
DESIGN_KEYWORDS = {"extrapolate", "anchor"}


def test_one_design_gives_floats():
    k = stiffness(NOMINAL)
    assert isinstance(k.k_z, float) and float(k.k_z) == pytest.approx(1581.81, rel=1e-5)
    assert isinstance(k.extrapolated, bool)
    assert k.as_array().shape == (1, 6)  # the full-rank array stays available
    r = simulate(NOMINAL)
    assert isinstance(r.peak("F_z"), float)
    assert isinstance(r.normalised_peak("T_y"), float)
    assert isinstance(r.envelope_time("F_z", 0.1), float)
    assert isinstance(r.contact_velocity, float)
    assert r.frequencies.shape == (3,) and r.peak_load.shape == (3,)
    assert r.envelope_times.shape == (3, 2)
    h = time_response(NOMINAL, t=np.linspace(0, 1, 11))
    assert h.load.shape == (3, 11) and h.signal("F_ch0").shape == (11,)


def test_single_array_design_and_batches():
    assert isinstance(stiffness(NOMINAL.to_array()).k_x, float)  # (6,) array: one design
    kb = stiffness(np.tile(NOMINAL.to_array(), (1, 1)))  # (1, 6): a batch of one
    assert kb.k_x.shape == (1,)
    r = simulate([NOMINAL, JointDesign.prototype()])
    assert r.peak("F_z").shape == (2,)
    # a batch of mass samples is a batch, even with one design
    mp = MassProperties(np.array([2.2, 2.4]), np.eye(3) * 0.01, np.zeros(3))
    assert simulate(NOMINAL, mp).peak("F_z").shape == (2,)
    cond = Conditions(velocity=np.full((3, 6), 0.01))
    assert simulate(NOMINAL, None, cond).peak("F_z").shape == (3,)


def test_squeeze_keyword_overrides():
    assert simulate(NOMINAL, squeeze=False).peak("F_z").shape == (1,)
    one = simulate(NOMINAL.to_array()[None, :], squeeze=True)
    assert isinstance(one.peak("F_z"), float)
    assert isinstance(stiffness(NOMINAL.to_array()[None, :], squeeze=True).k_z, float)
    assert time_response(NOMINAL, squeeze=False).load.ndim == 3


def test_result_is_a_sequence_of_cases():
    x = np.tile(NOMINAL.to_array(), (4, 1))
    x[:, 3] = [0.0015, 0.002, 0.003, 0.004]
    r = simulate(x, MassProperties.bench_mockup(), fidelity="rigid-body")
    assert len(r) == 4
    for i in range(4):
        one = simulate(x[i], MassProperties.bench_mockup(), fidelity="rigid-body")
        assert r[i].peak("T_y") == one.peak("T_y")
        np.testing.assert_array_equal(r[i].frequencies, one.frequencies)
    assert r[-1].peak("F_z") == r.peak("F_z")[3]
    assert len(r[1:3]) == 2 and r[1:3].peak("F_z").shape == (2,)
    with pytest.raises(IndexError):
        r[4]
    h = time_response(x, t=np.linspace(0, 1, 5))
    assert len(h) == 4 and h[2].load.shape == (3, 5)


@pytest.mark.parametrize("fn", ENTRY_POINTS, ids=lambda f: f.__name__)
def test_every_entry_point_takes_the_design_keywords(fn):
    params = inspect.signature(fn).parameters
    assert DESIGN_KEYWORDS <= set(params), f"{fn.__name__} lacks {DESIGN_KEYWORDS - set(params)}"
    assert not any(p.kind is p.VAR_KEYWORD for p in params.values()), "no **kwargs catch-all"


@pytest.mark.parametrize("fn", ENTRY_POINTS, ids=lambda f: f.__name__)
def test_every_entry_point_rejects_unknown_keywords(fn):
    with pytest.raises(TypeError, match="unexpected keyword"):
        out = fn(NOMINAL, extrapolte=True)  # misspelt on purpose
        if inspect.isgenerator(out):
            next(out)


@pytest.mark.parametrize("fn", ENTRY_POINTS, ids=lambda f: f.__name__)
def test_extrapolate_does_what_the_error_message_says(fn):
    outside = NOMINAL.to_array()
    outside[2] = 0.0205  # b above Table 1 (the prototype's)
    with pytest.raises(model.DesignRangeError, match="extrapolate=True"):
        out = fn(outside)
        if inspect.isgenerator(out):
            next(out)
    out = fn(outside, extrapolate=True)
    if inspect.isgenerator(out):
        out = next(out)[1]
    assert np.all(out.extrapolated) if not isinstance(out, model.TimeHistory) else True


def test_anchor_is_the_same_everywhere():
    a = stiffness(NOMINAL, anchor=True)
    assert (a.k_x, a.k_z, a.k_theta) == pytest.approx((14471, 1573, 9.361), rel=1e-12)
    fast = simulate(NOMINAL, anchor=True)  # fused paper kernel
    slow = simulate(a)  # general path from the anchored stiffness
    np.testing.assert_allclose(fast.peak_load, slow.peak_load, rtol=1e-12)
    np.testing.assert_allclose(fast.frequencies, slow.frequencies, rtol=1e-12)
