"""JointDesign: named designs, Table 1 bounds and validation."""

import numpy as np
import pytest

from model import BOUNDS, PARAMETERS, DesignRangeError, DesignValueError, JointDesign
from model.design import as_design_array


def test_nominal_is_table1():
    d = JointDesign.nominal()
    assert d.to_dict() == pytest.approx(
        {"d_e": 0.080, "d_i": 0.040, "b": 0.0165, "t": 0.0015, "H": 73.0, "eps_r": 0.0}
    )
    assert d.in_bounds


def test_prototype_is_table2_and_extrapolated():
    d = JointDesign.prototype()
    assert d.b == pytest.approx(0.0205)
    assert d.eps_r == pytest.approx(0.0025)
    assert not d.in_bounds  # b = 20.5 mm is above Table 1's 19.5 mm
    assert d.extrapolate


def test_bounds_are_table1():
    assert BOUNDS["d_e"] == (0.060, 0.090)
    assert BOUNDS["d_i"] == (0.030, 0.060)
    assert BOUNDS["b"] == (0.0135, 0.0195)
    assert BOUNDS["t"] == (0.0015, 0.0045)
    assert BOUNDS["H"] == (53.0, 73.0)
    assert BOUNDS["eps_r"] == (0.0, 0.015)


@pytest.mark.parametrize("name,value", [("d_e", 0.1), ("t", 0.001), ("H", 80.0), ("eps_r", 0.02)])
def test_out_of_range_names_parameter_value_and_range(name, value):
    with pytest.raises(DesignRangeError) as e:
        JointDesign.nominal().replace(**{name: value})
    msg = str(e.value)
    assert repr(name) in msg and f"{value:.6g}" in msg
    lo, hi = BOUNDS[name]
    assert f"[{lo:.6g}, {hi:.6g}]" in msg
    assert isinstance(e.value, ValueError)


def test_extrapolate_opt_in():
    d = JointDesign(0.080, 0.040, 0.0205, 0.0015, 73.0, 0.0025, extrapolate=True)
    assert not d.in_bounds


@pytest.mark.parametrize("bad", [np.nan, np.inf, "abc"])
def test_non_finite_refused(bad):
    with pytest.raises(DesignValueError, match="d_e"):
        JointDesign(bad, 0.04, 0.0165, 0.0015, 73.0, 0.0)


def test_di_not_below_de_refused_even_when_extrapolating():
    with pytest.raises(DesignValueError, match="d_i"):
        JointDesign(0.060, 0.060, 0.0165, 0.0015, 73.0, 0.0, extrapolate=True)


def test_batch_error_names_row():
    x = np.tile(JointDesign.nominal().to_array(), (5, 1))
    x[3, 4] = 90.0
    with pytest.raises(DesignRangeError, match="row 3") as e:
        as_design_array(x)
    assert e.value.name == "H" and e.value.index == 3


def test_batch_flags_when_extrapolating():
    x = np.tile(JointDesign.nominal().to_array(), (3, 1))
    x[1, 2] = 0.0205
    _, flags = as_design_array(x, extrapolate=True)
    assert flags.tolist() == [False, True, False]


def test_mm_roundoff_at_bound_accepted():
    d = JointDesign(0.090000000000001, 0.030, 0.0135, 0.0045, 53.0, 0.015)
    assert d.in_bounds


def test_from_dict_rejects_unknown_keys():
    with pytest.raises(DesignValueError, match="unknown"):
        JointDesign.from_dict({**JointDesign.nominal().to_dict(), "shore": 70})
    assert JointDesign.from_dict(JointDesign.nominal().to_dict()) == JointDesign.nominal()
    assert tuple(JointDesign.nominal().to_dict()) == PARAMETERS


def test_large_batches_screened_in_one_pass_give_the_same_flags_and_errors():
    """Batches above 64 designs go through the compiled screen (model.design._screen)."""
    from model.design import in_bounds

    rng = np.random.default_rng(12)
    lo = np.array([BOUNDS[p][0] for p in PARAMETERS])
    hi = np.array([BOUNDS[p][1] for p in PARAMETERS])
    x = lo + (hi - lo) * rng.random((500, 6))
    x[:, 1] = np.minimum(x[:, 1], x[:, 0] - 1e-3)
    x[::7, 2] *= 1.5  # outside Table 1 in b
    x[3] = hi * (1 + 1e-10)  # inside by the round-off tolerance (d_i's top is below d_e's)
    _, flags = as_design_array(x, extrapolate=True)
    np.testing.assert_array_equal(flags, ~in_bounds(x))
    assert flags[7] and not flags[3]
    with pytest.raises(DesignRangeError) as e:
        as_design_array(x)
    assert "row 0" in str(e.value) and "'b'" in str(e.value)
    for row, col, value, words in [
        (100, 0, np.nan, "'d_e' (design row 100)"),
        (120, 5, -0.01, "'eps_r' (design row 120)"),
        (130, 3, 0.0, "'t' (design row 130)"),
        (140, 1, None, "design row 140: internal diameter"),
    ]:
        y = x.copy()
        y[row, col] = y[row, 0] if value is None else value
        with pytest.raises(DesignValueError, match=words.replace("(", r"\(").replace(")", r"\)")):
            as_design_array(y, extrapolate=True)
