"""Measurement noise (measure.py): the paper's eq. 23 and an additive alternative."""

import numpy as np
import pytest

from movingforce.model.measure import add_noise


def test_noise_models_are_seeded_and_scaled():
    """Oracle: eq. 23 (data (1 + E_p / 100 N(0, 1))) - the relative deviation has standard
    deviation E_p / 100 = 0.02; additive noise has 2% of each channel's RMS; the same seed
    gives the same noise (20 000 samples, 3% tolerance on the sample deviation)."""
    values = np.outer(np.linspace(1, 2, 20000), [1.0, 100.0])
    a = add_noise(values, noise_percent=2.0, seed=3)
    assert np.array_equal(a, add_noise(values, noise_percent=2.0, seed=3))
    assert np.std(a / values - 1) == pytest.approx(0.02, rel=0.03)
    b = add_noise(values, rms_noise_percent=2.0, seed=3)
    rms = np.sqrt(np.mean(values**2, axis=0))
    assert np.std(b - values, axis=0) == pytest.approx(0.02 * rms, rel=0.03)


def test_robust_sigma_reads_gaussian_noise_through_spikes():
    """Oracle: the Gaussian's MAD - 1.4826 MAD estimates sigma; 2% of samples 100 sigma away
    move it by under 5%; along an axis, per column."""
    from movingforce.model.measure import robust_sigma

    rng = np.random.default_rng(7)
    noise = rng.normal(size=(50000, 2)) * np.array([1.0, 3.0])
    noise[::50] += 100.0
    np.testing.assert_allclose(robust_sigma(noise), [1.0, 3.0], rtol=0.05)
    assert robust_sigma(noise[:, 0], axis=None) == pytest.approx(1.0, rel=0.05)
