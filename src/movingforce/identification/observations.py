"""Whitened observations of the beam's modal state, with noise levels from the data.

Shared by the methods that work on the modal state (smoother, Tikhonov): the measurement
noise variance of every channel and sample from its squared fourth differences, and the
projection of each group of gauges onto the modal coordinates (eq. 6/8) where the layout
allows it.
"""

from __future__ import annotations

import numpy as np

from ..model.bridge import DERIVATIVE_ORDER
from ..model.deck import sections

#: Running window (samples) of the noise-variance estimate.
NOISE_WINDOW = 101

#: Quantities whose gauges on a deck's girders add up to the section's total bending moment.
SECTION_QUANTITIES = ("strain", "bending_moment")


def noise_variances(values: np.ndarray, window: int = NOISE_WINDOW) -> np.ndarray:
    """Per-sample noise variance of every channel, from squared fourth differences.

    The fourth difference of white noise of variance s^2 has variance 70 s^2; that of a signal
    sampled well above its bandwidth is negligible. A running mean over ``window`` samples
    follows noise that scales with the signal (the paper's eq. 23) as well as constant noise.
    """
    from scipy.ndimage import uniform_filter1d
    fourth = np.zeros_like(values)
    fourth[2:-2] = (values[:-4] - 4 * values[1:-3] + 6 * values[2:-2] - 4 * values[3:-1]
                    + values[4:])
    fourth[:2], fourth[-2:] = fourth[2], fourth[-3]
    variance = uniform_filter1d(fourth**2, size=min(window, values.shape[0]), axis=0,
                                mode="nearest") / 70.0
    # a floor: noise-free records still get a well-posed update
    rms = np.sqrt(np.mean(values**2, axis=0))
    return np.maximum(variance, (1e-7 * rms) ** 2 + 1e-300)


def observation_rows(beam, quantities, positions, neutral_axis_distance=None):
    """Rows of (V, V') for every sensor, and the rows that multiply B(t) P (accelerations).

    ``neutral_axis_distance`` (m, per sensor) is needed by strain gauges only.
    """
    n = beam.modes
    observation = np.zeros((len(positions), 2 * n))
    acceleration = np.zeros((len(positions), n))
    omega, zeta = beam.angular_frequencies, beam.damping_ratios
    # all the gauges at once: a deck's view pairs each gauge's x with its transverse position
    matrices = beam.sensor_matrices(tuple(quantities), positions, neutral_axis_distance)
    for c, quantity in enumerate(quantities):
        order = DERIVATIVE_ORDER[quantity]
        row = matrices[order, c]
        if order == 0:
            observation[c, :n] = row
        elif order == 1:
            observation[c, n:] = row
        else:  # a'' = u - 2 zeta omega V' - omega^2 V
            observation[c, :n] = -(omega**2) * row
            observation[c, n:] = -2 * zeta * omega * row
            acceleration[c] = row
    return observation, acceleration


def section_totals(beam, quantities, positions, neutral_axis_distance=None):
    """(c, l) combination of a deck's channels reading each cross-section through its total
    moment, and the quantity of each combined channel; None on a beam (or a deck with no
    section read by two girders).

    The girders' bending moments at a cross-section add up to the statics of the whole deck
    there, whatever the slab's rigidities and the girders' relative stiffness, which decide
    only how the total is shared across the girders - what a deck model knows least well.
    The strain (or moment) gauges of one section combine into their total moment: each
    gauged girder's moment (EI_g / d_c times a strain) weighted by the girders it stands for
    (itself and its share of the ungauged girders, linearly interpolated between gauged
    neighbours, the nearest one beyond the outermost), as a weighted mean with weights
    summing to 1 (so a strain stays a strain). Every other channel stays as it is.
    """
    across = getattr(beam, "transverse_positions", None)
    deck = getattr(beam, "deck", None)
    quantities = tuple(quantities)
    positions = np.asarray(positions, dtype=float)
    if deck is None or not across or len(across) != positions.size:
        return None
    girders = np.asarray(deck.girders, dtype=float)
    rigidities = np.asarray(deck.girder_flexural_rigidity, dtype=float)
    distances = (np.ones(positions.size) if neutral_axis_distance is None
                 else np.broadcast_to(np.asarray(neutral_axis_distance, dtype=float),
                                      positions.shape))
    line = np.abs(np.asarray(across, dtype=float)[:, None] - girders[None, :]).argmin(axis=1)
    on_line = np.isclose(np.asarray(across, dtype=float), girders[line], atol=1e-6, rtol=0)
    rows, kinds = [], []
    joins = [q in SECTION_QUANTITIES and on for q, on in zip(quantities, on_line, strict=True)]
    for members in sections(quantities, positions, joins):
        c = members[0]
        row = np.zeros(positions.size)
        gauged = np.unique(line[members])
        if gauged.size < 2:
            row[members] = 1.0 / len(members)
        else:
            stands_for = _girder_shares(girders, gauged)
            for j in members:
                per_line = np.count_nonzero(line[members] == line[j])  # repeated gauges share
                moment = (rigidities[line[j]] / distances[j] if quantities[j] == "strain"
                          else 1.0)
                row[j] = stands_for[line[j]] * moment / per_line
            row /= row.sum()
        rows.append(row)
        kinds.append(quantities[c])
    if len(rows) == positions.size:
        return None
    return np.array(rows), tuple(kinds)


def section_shares(beam, quantities, positions, neutral_axis_distance=None):
    """(r, l) orthonormal rows spanning what each deck section's gauges read beyond their
    total (:func:`section_totals`): how the moment is shared across the girders, one row
    fewer than the section's gauges, each orthogonal to its total's row; None where
    section_totals is None."""
    combined = section_totals(beam, quantities, positions, neutral_axis_distance)
    if combined is None:
        return None
    rows = []
    for total in combined[0]:
        members = np.flatnonzero(total)
        if members.size < 2:
            continue
        basis = np.linalg.qr(np.column_stack([total[members], np.eye(members.size)]))[0]
        for column in basis[:, 1:members.size].T:
            row = np.zeros(total.size)
            row[members] = column
            rows.append(row)
    return np.array(rows)


def _girder_shares(girders: np.ndarray, gauged: np.ndarray) -> dict:
    """{gauged girder: how many girders its moment stands for}: every girder line split
    between the gauged lines either side of it by linear interpolation (the nearest beyond
    the outermost)."""
    shares = dict.fromkeys(gauged.tolist(), 0.0)
    y = girders[gauged]
    for position in girders:
        right = int(np.searchsorted(y, position))
        if right == 0 or right == y.size:
            shares[int(gauged[min(right, y.size - 1)])] += 1.0
            continue
        t = (position - y[right - 1]) / (y[right] - y[right - 1])
        shares[int(gauged[right - 1])] += 1.0 - t
        shares[int(gauged[right])] += t
    return shares


def inverse_cholesky(covariance: np.ndarray):
    """(W, log_diagonal): for covariances laid out (n, n, T) - entry (i, j) of every sample
    along the last axis - the inverses W (n, n, T) of their lower Cholesky factors C
    (covariance = C C^T, so W applied to a vector of that covariance whitens it) and the sum
    over i of log C_ii per sample (T,).

    Both by the Cholesky recurrences and forward substitution on whole rows of samples: a
    few products of length T per entry instead of a LAPACK call per sample (n is the modes,
    a handful). np.linalg.LinAlgError where a covariance is not positive definite."""
    n = covariance.shape[0]
    factor: dict = {}
    for j in range(n):
        pivot = covariance[j, j] - sum(factor[j, m] ** 2 for m in range(j))
        if not np.all(pivot > 0):
            raise np.linalg.LinAlgError("a projected noise covariance is not positive definite")
        factor[j, j] = np.sqrt(pivot)
        for i in range(j + 1, n):
            factor[i, j] = (covariance[i, j] - sum(factor[i, m] * factor[j, m]
                                                   for m in range(j))) / factor[j, j]
    inverse = np.zeros_like(covariance)
    for i in range(n):
        inverse[i, i] = 1.0 / factor[i, i]
        for j in range(i):
            inverse[i, j] = -sum(factor[i, m] * inverse[m, j] for m in range(j, i)) / factor[i, i]
    return inverse, sum(np.log(factor[i, i]) for i in range(n))


def _lower_times(inverse: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(n, T, ...) = W x per sample, for W (n, n, T) lower-triangular (inverse_cholesky's)
    and x (n, T or 1, ...): the triangle's products only."""
    extra = (None,) * (x.ndim - 2)
    out = np.empty((x.shape[0], inverse.shape[2]) + x.shape[2:])
    for i in range(x.shape[0]):
        out[i] = sum(inverse[(i, j, slice(None)) + extra] * x[j] for j in range(i + 1))
    return out


def modal_observations(beam, quantities, positions, responses, variances, influence,
                       direct, neutral_axis_distance=None, shares=None):
    """Whitened observations of the state: modal coordinates where the sensors allow it.

    Sensors are grouped by the modal coordinate their quantity is built from (V, V' or V'').
    A group of at least n sensors that tells the n modes apart is projected on its modal
    coordinates by least squares (eq. 6 or 8) and whitened at every sample with the Cholesky
    factor of the projected noise covariance; a smaller group is used channel by channel.
    Every returned observation has unit noise variance (``variances`` (T, l) per channel and
    sample, noise and model error together).

    The forces enter the observations twice: through the modal input B(t) P (``influence``
    (T, n, k)) of accelerations, and through the static correction of the modes the model
    leaves out (``direct`` (T, l, k), see static_correction.py), which projected gauges see
    as ``pinv @ direct``. ``neutral_axis_distance`` (m, per sensor) is needed by strain
    gauges only; they are grouped with moments and deflections (all built from V).

    With ``shares`` (r,) variances, a deck's strain and moment gauges of each section are read
    through their total moment (:func:`section_totals`) and how it is shared across the
    girders (:func:`section_shares`), each combined channel's variance its gauges' and, for
    the shares, ``shares`` too: what the model's transverse distribution is taken to miss.

    Returns values (T, c), rows on (V, V') (T, c, 2n), rows on the axle forces P (T, c, k),
    and the log-Jacobian of the whitening (the log-likelihood of the projected responses is
    that of the returned values plus it, so likelihoods under different variances compare).
    :class:`ObservationBasis` gives the same under many variances of one record.
    """
    return ObservationBasis(beam, quantities, positions, responses, influence, direct,
                            neutral_axis_distance, shares).whitened(variances)


class ObservationBasis:
    """:func:`modal_observations` of one record under many noise variances (its arguments
    but ``variances``): what does not depend on the variances - each group's projection on
    the modal coordinates, the projected responses and force terms, a deck's sections - is
    built once, and :meth:`whitened` whitens under a set of variances (the smoother's
    noise-level search tries many model-error levels on one record). ``influence`` and
    ``direct`` may be the same at every sample, (1, n, k) and (1, l, k): linear maps whitened
    sample by sample (the kinematics check's)."""

    def __init__(self, beam, quantities, positions, responses, influence, direct,
                 neutral_axis_distance=None, shares=None):
        n = self.modes = beam.modes
        self.steps = responses.shape[0]
        quantities = tuple(quantities)
        rows, accel = observation_rows(beam, quantities, positions, neutral_axis_distance)
        matrices = beam.sensor_matrices(quantities, positions, neutral_axis_distance)
        combined = None if shares is None else section_totals(beam, quantities, positions,
                                                              neutral_axis_distance)
        self.squares = self.extra = None
        if combined is not None:  # a deck: each section through its total and its shares
            across = section_shares(beam, quantities, positions, neutral_axis_distance)
            combination = np.vstack([combined[0], across])
            quantities = combined[1] + tuple(quantities[int(np.flatnonzero(row)[0])]
                                             for row in across)
            self.extra = np.concatenate([np.zeros(len(combined[1])),
                                         np.asarray(shares, dtype=float)])
            self.squares = (combination**2).T  # the gauges' errors independent
            responses = responses @ combination.T
            direct = np.einsum("cl,tlk->tck", combination, direct)
            rows, accel = combination @ rows, combination @ accel
            matrices = np.einsum("cl,oln->ocn", combination, matrices)
        omega, zeta = beam.angular_frequencies, beam.damping_ratios
        orders = np.array([DERIVATIVE_ORDER[q] for q in quantities])
        self.groups = []
        for order in sorted(set(orders.tolist())):
            members = np.flatnonzero(orders == order)
            M = matrices[order][members]  # (l_o, n)
            if members.size >= n and np.linalg.matrix_rank(M / np.linalg.norm(M, axis=0)) == n:
                # plain least squares, as eq. 6/8: with well-spread gauges the modes the
                # model leaves out are (nearly) orthogonal to its n modes and drop out;
                # weighting the channels by their noise would mix them back in
                projection = np.linalg.pinv(M)  # (n, l_o)
                # the projected noise covariance of every sample is one product with the
                # channels' variances: (T, l_o) @ (l_o, n n)
                products = (projection[:, None, :] * projection[None, :, :]).reshape(n * n, -1)
                on_forces = projection @ direct[:, members, :]  # (T, n, k)
                if order == 2:
                    on_forces = on_forces + influence
                # what each modal coordinate reads of its mode's V and V' (diagonal)
                ones, zeros = np.ones(n), np.zeros(n)
                reads = ((ones, zeros) if order == 0 else (zeros, ones) if order == 1
                         else (-(omega**2), -2 * zeta * omega))
                # samples last (the whitening works on whole rows of samples)
                self.groups.append((members, products,
                                    np.ascontiguousarray((responses[:, members]
                                                          @ projection.T).T),
                                    np.ascontiguousarray(np.moveaxis(on_forces, 1, 0)),
                                    reads))
            else:
                on_forces = accel[members] @ influence + direct[:, members, :]
                self.groups.append((members, None, responses[:, members], on_forces,
                                    rows[members]))

    def whitened(self, variances):
        """(values, state rows, force rows, log-Jacobian) as :func:`modal_observations`
        returns them, under ``variances`` (T, l) per channel and sample."""
        if self.squares is not None:
            variances = variances @ self.squares + self.extra
        n, steps = self.modes, self.steps
        values, state_rows, force_rows = [], [], []
        log_jacobian = 0.0
        for members, products, measured, on_forces, reads in self.groups:
            if products is not None:
                # every sample's projected noise covariance in one product: (n n, T)
                covariance = (products @ variances[:, members].T).reshape(n, n, steps)
                transform, log_diagonal = inverse_cholesky(covariance)  # C^-1 (modal) white
                log_jacobian -= float(np.sum(log_diagonal))
                values.append(_lower_times(transform, measured).T)
                per_sample = transform.transpose(2, 0, 1)  # (T, n, n), whitened rows
                state = np.empty((steps, n, 2 * n))
                state[:, :, :n] = per_sample * reads[0]
                state[:, :, n:] = per_sample * reads[1]
                state_rows.append(state)
                force_rows.append(_lower_times(transform, on_forces).transpose(1, 0, 2))
            else:
                sigma = np.sqrt(variances[:, members])
                log_jacobian -= float(np.sum(np.log(sigma)))
                values.append(measured / sigma)
                state_rows.append(reads[None, :, :] / sigma[:, :, None])
                force_rows.append(on_forces / sigma[:, :, None])
        if len(self.groups) == 1:  # one group (the usual gauges of one kind): no joined copies
            return (np.ascontiguousarray(values[0]), np.ascontiguousarray(state_rows[0]),
                    np.ascontiguousarray(force_rows[0]), log_jacobian)
        return (np.ascontiguousarray(np.concatenate(values, axis=1)),
                np.ascontiguousarray(np.concatenate(state_rows, axis=1)),
                np.ascontiguousarray(np.concatenate(force_rows, axis=1)), log_jacobian)
