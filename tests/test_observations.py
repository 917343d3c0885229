"""The whitened modal observations shared by the smoother and Tikhonov (identify/observations.py).

Oracles: linear algebra (an inverse Cholesky factor whitens its covariance), the variance of
the fourth difference of white noise (70 s^2), and whitening (noise-only responses become unit,
uncorrelated noise whatever the channels' variances).
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from movingforce.identification.observations import (
    inverse_cholesky,
    modal_observations,
    noise_variances,
)
from scenarios import table1


@settings(max_examples=50, deadline=None)
@given(size=st.integers(1, 8), count=st.integers(1, 20), seed=st.integers(0, 2**32 - 1))
def test_the_inverse_cholesky_factor_whitens_its_covariance(size, count, seed):
    """Oracle: the definition - for a stack of well-conditioned covariances S (samples
    last), W S W^T = I with W lower-triangular, W^-1 is LAPACK's Cholesky factor and the
    log-diagonal sums are half the log-determinants."""
    rng = np.random.default_rng(seed)
    root = rng.normal(size=(count, size, size))
    covariance = root @ np.swapaxes(root, 1, 2) + size * np.eye(size)  # eigenvalues >= size
    inverse, log_diagonal = inverse_cholesky(np.ascontiguousarray(covariance.transpose(1, 2, 0)))
    inverse = inverse.transpose(2, 0, 1)
    identity = np.broadcast_to(np.eye(size), covariance.shape)
    np.testing.assert_allclose(inverse @ covariance @ np.swapaxes(inverse, 1, 2), identity,
                               atol=1e-9)
    assert np.all(np.triu(inverse, 1) == 0)
    np.testing.assert_allclose(np.linalg.inv(inverse), np.linalg.cholesky(covariance),
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(2 * log_diagonal, np.linalg.slogdet(covariance)[1], rtol=1e-10,
                               atol=1e-10)


def test_the_inverse_cholesky_factor_refuses_a_covariance_not_positive_definite():
    """A covariance with a negative eigenvalue has no Cholesky factor: LinAlgError, as
    LAPACK's, not NaN whitening."""
    import pytest

    covariance = np.array([[1.0, 2.0], [2.0, 1.0]])[:, :, None]
    with pytest.raises(np.linalg.LinAlgError):
        inverse_cholesky(covariance)


def test_the_noise_variance_of_white_noise_is_its_variance():
    """Oracle: the fourth difference of white noise of variance s^2 has variance 70 s^2, so
    the running estimate of a constant-variance channel averages s^2 (within 5% over 20 000
    samples)."""
    rng = np.random.default_rng(4)
    sigma = np.array([0.5, 3.0])
    values = rng.normal(size=(20_000, 2)) * sigma
    np.testing.assert_allclose(np.mean(noise_variances(values), axis=0), sigma**2, rtol=0.05)


def test_noise_only_responses_are_whitened_to_unit_variance():
    """Oracle: whitening - moments measured by seven gauges with noise of different variances
    per channel (the projected group of five modes) and no load: the returned values are
    uncorrelated with unit variance (sample covariance within 4% of the identity over
    20 000 samples), the log-Jacobian is minus the sum of the log-diagonals of the projected
    noise's Cholesky factors, and with no influence the force rows are zero."""
    scenario = table1(bridge={"modes": 5})
    beam, sensors = scenario.bridge, scenario.sensors
    steps, channels, axles = 20_000, len(sensors.positions), 2
    rng = np.random.default_rng(7)
    scale = np.linspace(1.0, 4.0, channels)
    responses = rng.normal(size=(steps, channels)) * scale
    variances = np.broadcast_to(scale**2, (steps, channels)).copy()
    zeros = np.zeros((steps, beam.modes, axles))
    values, state, forces, log_jacobian = modal_observations(
        beam, sensors.quantities, sensors.positions, responses, variances, zeros,
        np.zeros((steps, channels, axles)))
    assert values.shape == (steps, beam.modes)
    np.testing.assert_allclose(np.cov(values.T), np.eye(beam.modes), atol=0.04)
    matrix = beam.sensor_matrices(sensors.quantities, sensors.positions, None)[0]
    projection = np.linalg.pinv(matrix)
    factor = np.linalg.cholesky(projection @ np.diag(scale**2) @ projection.T)
    assert np.isclose(log_jacobian, -steps * np.sum(np.log(np.diag(factor))), rtol=1e-12)
    assert np.all(forces == 0) and state.shape == (steps, beam.modes, 2 * beam.modes)
