"""The one unit helper: SI to the named display units with factors pint gives once."""

from __future__ import annotations

import numpy as np
import pytest

from optimise.units import DISPLAY_UNITS, QuantityError, display, display_factor, factor, from_si


def test_display_factors_are_the_hand_written_ones_bit_for_bit():
    """The factors the display code wrote by hand (1e3, 100, rad2deg) are pint's exactly,
    so tables and messages print the same digits through the helper."""
    assert display_factor("mm") == 1e3 and display_factor("mm/s") == 1e3
    assert display_factor("%") == 100.0 and display_factor("ShA") == 1.0
    x = np.random.default_rng(0).uniform(-7.0, 7.0, 10_000)
    assert np.array_equal(display(x, "deg"), np.rad2deg(x))
    assert np.array_equal(display(x, "deg/s"), np.rad2deg(x))
    assert all(display(float(v), "mm") == from_si(float(v), "m", "mm") for v in x[:200])
    assert isinstance(display(np.float64(0.08), "mm"), float)


def test_an_array_asks_pint_once_per_unit_pair():
    factor.cache_clear()
    out = display(np.linspace(0.0, 1.0, 100_000), "mm")
    assert out.shape == (100_000,) and out[-1] == 1000.0
    display([0.1, 0.2], "mm")
    info = factor.cache_info()
    assert info.misses == 1 and info.hits == 1


def test_every_named_unit_converts_and_a_wrong_pair_is_refused():
    for name in DISPLAY_UNITS:
        assert display_factor(name) > 0
    with pytest.raises(QuantityError, match="not convertible"):
        factor("m", "deg")
