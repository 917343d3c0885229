"""Kalman filter + Rauch-Tung-Striebel smoother with the axle forces as random-walk states.

The state is the beam's modal displacements and velocities and the axle forces. Each mode is
discretised exactly (modal input linear between samples, the forward operator's
discretisation), its input matrix moving with the axles. Nothing is differentiated: every
sample of every sensor updates the state once, forward then backward, so the cost is linear in
the record length and the result is the exact posterior mean of the forces under the model,
with its standard deviation (the confidence band).

Noise levels come from the data: the measurement noise variance of every channel and sample
from a running mean of its squared fourth differences (signals at these sampling rates are
smooth, white noise is not), and the random-walk intensity of the forces by maximising the
likelihood of the innovations (golden-section search on its logarithm).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter1d

from ..bridge import DERIVATIVE_ORDER
from ..numerics import kalman_pass, moving_least_squares
from ..operator import modal_discretisation
from . import static
from .interpretive import reference_column_norm

#: Running window (samples) of the noise-variance estimate.
NOISE_WINDOW = 101
#: Search range of log10 of the force random walk (per step, in units of the mean axle weight^2).
FORCE_NOISE_RANGE = (-14.0, -1.0)
SEARCH_TOLERANCE = 0.05  # in log10


def noise_variances(values: np.ndarray, window: int = NOISE_WINDOW) -> np.ndarray:
    """Per-sample noise variance of every channel, from squared fourth differences.

    The fourth difference of white noise of variance s^2 has variance 70 s^2; that of a signal
    sampled well above its bandwidth is negligible. A running mean over ``window`` samples
    follows noise that scales with the signal (the paper's eq. 23) as well as constant noise.
    """
    fourth = np.zeros_like(values)
    fourth[2:-2] = (values[:-4] - 4 * values[1:-3] + 6 * values[2:-2] - 4 * values[3:-1]
                    + values[4:])
    fourth[:2], fourth[-2:] = fourth[2], fourth[-3]
    variance = uniform_filter1d(fourth**2, size=min(window, values.shape[0]), axis=0,
                                mode="nearest") / 70.0
    # a floor: noise-free records still get a well-posed update
    rms = np.sqrt(np.mean(values**2, axis=0))
    return np.maximum(variance, (1e-7 * rms) ** 2 + 1e-300)


def observation_rows(beam, quantities, positions):
    """Rows of (V, V') for every sensor, and the rows that multiply B(t) P (accelerations)."""
    n = beam.modes
    observation = np.zeros((len(positions), 2 * n))
    acceleration = np.zeros((len(positions), n))
    omega, zeta = beam.angular_frequencies, beam.damping_ratios
    for c, (quantity, x) in enumerate(zip(quantities, positions, strict=True)):
        row = beam.observation_matrix(quantity, [x])[0]
        order = DERIVATIVE_ORDER[quantity]
        if order == 0:
            observation[c, :n] = row
        elif order == 1:
            observation[c, n:] = row
        else:  # a'' = u - 2 zeta omega V' - omega^2 V
            observation[c, :n] = -(omega**2) * row
            observation[c, n:] = -2 * zeta * omega * row
            acceleration[c] = row
    return observation, acceleration


def modal_observations(beam, quantities, positions, responses, variances):
    """Whitened observations of the state: modal coordinates where the sensors allow it.

    Sensors are grouped by the modal coordinate their quantity is built from (V, V' or V'').
    A group of at least n sensors that tells the n modes apart is projected on its modal
    coordinates by least squares (eq. 6 or 8) and whitened at every sample with the Cholesky
    factor of the projected noise covariance: the components of the responses outside the
    model's n modes - the quasi-static part of the modes the model leaves out, sensor noise -
    do not reach the forces. A smaller group is
    used channel by channel. Every returned observation has unit noise variance.

    Returns values (T, c), rows on (V, V') (T, c, 2n), rows on B(t) P (T, c, n).
    """
    n = beam.modes
    steps = responses.shape[0]
    quantities = tuple(quantities)
    rows, accel = observation_rows(beam, quantities, positions)
    matrices = beam.sensor_matrices(quantities, positions)
    values, state_rows, force_rows = [], [], []
    orders = [DERIVATIVE_ORDER[q] for q in quantities]
    for order in sorted(set(orders)):
        members = np.flatnonzero(np.asarray(orders) == order)
        M = matrices[order][members]  # (l_o, n)
        if members.size >= n and np.linalg.matrix_rank(M / np.linalg.norm(M, axis=0)) == n:
            # plain least squares, as eq. 6/8: with well-spread gauges the modes the model
            # leaves out are (nearly) orthogonal to its n modes and drop out; weighting the
            # channels by their noise would mix them back in
            projection = np.linalg.pinv(M)  # (n, l_o)
            covariance = np.einsum("ic,tc,jc->tij", projection, variances[:, members],
                                   projection)
            factor = np.linalg.cholesky(covariance)  # cov = C C^T; z = C^-1 (modal) is white
            modal = responses[:, members] @ projection.T
            z = np.linalg.solve(factor, modal[..., None])[..., 0]
            transform = np.linalg.inv(factor)  # (T, n, n): z = C^-1 coordinate + noise
            state = np.zeros((steps, n, 2 * n))
            force = np.zeros((steps, n, n))
            omega, zeta = beam.angular_frequencies, beam.damping_ratios
            if order == 0:
                state[:, :, :n] = transform
            elif order == 1:
                state[:, :, n:] = transform
            else:
                state[:, :, :n] = transform * -(omega**2)
                state[:, :, n:] = transform * (-2 * zeta * omega)
                force[:] = transform
            values.append(z)
            state_rows.append(state)
            force_rows.append(force)
        else:
            sigma = np.sqrt(variances[:, members])
            values.append(responses[:, members] / sigma)
            state_rows.append(rows[members][None, :, :] / sigma[:, :, None])
            force_rows.append(accel[members][None, :, :] / sigma[:, :, None])
    return (np.ascontiguousarray(np.concatenate(values, axis=1)),
            np.ascontiguousarray(np.concatenate(state_rows, axis=1)),
            np.ascontiguousarray(np.concatenate(force_rows, axis=1)))


def _golden_section(function, low, high, tolerance):
    """Maximise a unimodal function of one variable on [low, high]."""
    ratio = (np.sqrt(5) - 1) / 2
    a, b = low, high
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = function(c), function(d)
    while b - a > tolerance:
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = function(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = function(d)
    return (a + b) / 2


def solve(scenario, operator, responses, interval, condition_limit, response_filter=None,
          force_noise=None, at_rest=None):
    beam = scenario.bridge
    if response_filter is not None:
        responses = response_filter(responses)
    on_span = operator.on_span
    # the equivalent static weights: the prior mean of the forces and their scale
    prior, _, _, _, _ = static.solve(scenario, operator, responses, interval, None,
                                     at_rest=at_rest)
    weights = np.nanmean(prior, axis=0)
    scale = float(np.mean(np.abs(weights)))
    influence = np.ascontiguousarray(operator.influence) * scale  # (T, n, k), per unit scale
    transition, hold, ramp = modal_discretisation(beam, interval)
    values, observation, acceleration_rows = modal_observations(
        beam, scenario.sensors.quantities, scenario.sensors.positions, responses,
        noise_variances(responses))
    variances = np.ones_like(values)
    sigma = np.sqrt(np.median(noise_variances(responses), axis=0))

    n, k = beam.modes, on_span.shape[1]
    x0 = np.zeros(2 * n + k)
    x0[2 * n:] = weights / scale
    deflection = beam.modal_force_factor * scale / beam.angular_frequencies**2
    if at_rest is None:  # a record that starts before the first axle: the bridge is at rest
        at_rest = not on_span[0].any()
    spread = 1e-6 if at_rest else 10.0
    p0 = np.diag(np.concatenate([(spread * deflection) ** 2,
                                 (spread * deflection * beam.angular_frequencies) ** 2,
                                 np.full(k, 0.3**2)]))

    def loglik(log_noise):
        return kalman_pass(transition, hold, ramp, influence, observation, acceleration_rows,
                           values, variances, 10.0**log_noise, x0, p0, False)[0]

    if force_noise is None:
        log_noise = _golden_section(loglik, *FORCE_NOISE_RANGE, SEARCH_TOLERANCE)
    else:
        log_noise = np.log10(force_noise / scale**2)
    likelihood, means, diagonals = kalman_pass(
        transition, hold, ramp, influence, observation, acceleration_rows, values, variances,
        10.0**log_noise, x0, p0, True)
    forces = np.where(on_span, means[:, 2 * n:] * scale, np.nan)
    std = np.where(on_span, np.sqrt(np.maximum(diagonals[:, 2 * n:], 0.0)) * scale, np.nan)
    identified = np.array([forces[on_span[:, i], i].mean() for i in range(k)])
    _, condition, _ = moving_least_squares(
        np.ascontiguousarray(np.swapaxes(operator.influence, 1, 2)),
        np.zeros((on_span.shape[0], n)), on_span, reference_column_norm(beam), np.inf)
    extra = {
        "initial_state": (means[0, :n], means[0, n:2 * n]),
        "force_noise": float(10.0**log_noise * scale**2),  # N^2 per step
        "log_likelihood": float(likelihood),
        "noise_std": dict(zip(scenario.sensors.names, map(float, sigma), strict=True)),
    }
    return forces, identified, condition, np.zeros(condition.size, dtype=bool), extra, std
