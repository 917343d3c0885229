"""The zero-phase low-pass (identification.filtering) against scipy's and against physics."""

import numpy as np
import pytest
from scipy import signal

from movingforce.identification.filtering import FILTER_ORDER, lowpass_filter


@pytest.mark.parametrize("shape", [(17,), (500, 3), (2001, 2, 2), (60001, 3)])
@pytest.mark.parametrize("fraction", [0.02, 0.1, 0.45])
def test_lowpass_is_scipys_sosfiltfilt(shape, fraction):
    """Oracle: scipy.signal.sosfiltfilt of the same Butterworth sections along axis 0 (odd
    extension, steady-state starts): the compiled passes do its arithmetic in its order, so
    the results are equal to the last bit, for one column, many, and more than one axis."""
    rng = np.random.default_rng(shape[0])
    values = np.cumsum(rng.standard_normal(shape), axis=0) + 1e3
    rate = 1000.0
    cutoff = fraction * 0.5 * rate
    sos = signal.butter(FILTER_ORDER, fraction, output="sos")
    expected = signal.sosfiltfilt(sos, values, axis=0)
    assert np.array_equal(lowpass_filter(values, cutoff, rate), expected)


def test_lowpass_passes_the_band_and_stops_above_it():
    """Oracle: a zero-phase Butterworth of order 4 run twice has gain |H|^2 = 1 / (1 +
    (f / fc)^8): a sine at fc / 4 passes unchanged in phase (gain 1 - 1.5e-5), one at 4 fc
    is cut to 1.5e-5 of its amplitude (away from the ends)."""
    rate, cutoff = 1000.0, 40.0
    t = np.arange(20_000) / rate
    low, high = np.sin(2 * np.pi * 10.0 * t), np.sin(2 * np.pi * 160.0 * t)
    out = lowpass_filter(np.column_stack([low, high]), cutoff, rate)
    inner = slice(2000, -2000)
    assert np.abs(out[inner, 0] - low[inner] / (1 + 0.25**8)).max() < 1e-6
    assert np.abs(out[inner, 1]).max() < 2e-5
