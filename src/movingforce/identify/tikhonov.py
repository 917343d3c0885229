"""Tikhonov-regularised least squares over the whole record at once.

The axle forces are piecewise linear in time between knots (``KNOT_RATE`` per second, on each
axle's time on the span); their responses come from the forward operator's exact
discretisation of the modal equations (nothing differentiated). The data are the smoother's
whitened observations (modal coordinates by least squares where the gauges allow, weighted
by the noise estimated from the data), giving ``z = H p``. The estimate minimises

    || H p - z ||^2 + lambda^2 || L (p - p_static) ||^2

with L the identity (zeroth order) or first differences along each axle's knots (first
order), optionally around the equivalent static weights. lambda is chosen by generalised
cross-validation (GCV) or by the corner of the L-curve, from one SVD of the problem in
standard form. The cost grows as (samples x sensors) x knots^2: this method is for single
crossings; the smoother handles long records.
"""

from __future__ import annotations

import numpy as np

from ..errors import IdentificationError
from ..numerics import moving_least_squares
from . import static
from .interpretive import reference_column_norm
from .smoother import modal_observations, noise_variances

KNOT_RATE = 100.0  # knots per second
LARGEST_PROBLEM = 4e7  # rows x unknowns of the dense design matrix
PARAMETER_CHOICES = ("gcv", "lcurve")


def _knots(on_span: np.ndarray, spacing: int):
    """Knot sample indices of every axle: its on-span interval at ``spacing`` samples."""
    knots = []
    for axle in range(on_span.shape[1]):
        rows = np.flatnonzero(on_span[:, axle])
        if rows.size == 0:
            raise IdentificationError(f"axle {axle + 1} is never on the span in this record")
        points = np.arange(rows[0], rows[-1], spacing)
        knots.append(np.append(points, rows[-1]))
    return knots


def _hat_basis(knots: np.ndarray, steps: int) -> np.ndarray:
    """(steps, K) piecewise-linear interpolation weights of the knot values (zero outside)."""
    basis = np.zeros((steps, knots.size))
    index = np.arange(steps)
    for m in range(knots.size):
        left = knots[m - 1] if m > 0 else knots[m]
        right = knots[m + 1] if m + 1 < knots.size else knots[m]
        rising = (index >= left) & (index <= knots[m])
        falling = (index >= knots[m]) & (index <= right)
        if knots[m] > left:
            basis[rising, m] = (index[rising] - left) / (knots[m] - left)
        if right > knots[m]:
            basis[falling, m] = (right - index[falling]) / (right - knots[m])
        basis[knots[m], m] = 1.0
    return basis


def design(operator, knots, state_rows, force_rows):
    """Whitened observations (N * c, K) of unit knot values of every axle, and the bases.

    ``state_rows`` (N, c, 2n) and ``force_rows`` (N, c, n) map the modal coordinates and
    inputs to the observations (smoother.modal_observations).
    """
    from scipy import signal

    steps = operator.on_span.shape[0]
    bases = [_hat_basis(k, steps) * operator.on_span[:, [a]] for a, k in enumerate(knots)]
    # the operator is linear: push every knot's force history through it at once
    influence = operator.influence  # (N, n, k)
    u = np.concatenate([influence[:, :, axle, None] * basis[:, None, :]
                        for axle, basis in enumerate(bases)], axis=2)  # (N, n, K)
    n = u.shape[1]
    displacement = np.empty_like(u)
    velocity = np.empty_like(u)
    for j, (disp_filter, vel_filter) in enumerate(operator._filters):
        displacement[:, j, :] = signal.lfilter(*disp_filter, u[:, j, :], axis=0)
        velocity[:, j, :] = signal.lfilter(*vel_filter, u[:, j, :], axis=0)
    observed = (np.einsum("tcj,tjk->tck", state_rows[:, :, :n], displacement)
                + np.einsum("tcj,tjk->tck", state_rows[:, :, n:], velocity)
                + np.einsum("tcj,tjk->tck", force_rows, u))
    return observed.reshape(steps * observed.shape[1], -1), bases


def regulariser(sizes, order: int) -> np.ndarray:
    """Square, invertible L over all knots: identity, or first differences per axle."""
    total = sum(sizes)
    if order == 0:
        return np.eye(total)
    L = np.zeros((total, total))
    start = 0
    for size in sizes:
        block = np.eye(size) - np.eye(size, k=-1)
        block[0, 0] = 1e-3  # a weak anchor on the first knot keeps L invertible
        L[start:start + size, start:start + size] = block
        start += size
    return L


def choose_parameter(singular, projected, residual_outside, rows, choice: str):
    """lambda by GCV or by the L-curve corner, from the SVD of the standard-form problem."""
    grid = np.logspace(np.log10(singular[-1] * 1e-2 + 1e-300), np.log10(singular[0] * 10), 200)
    s2 = singular**2
    filters = s2[None, :] / (s2[None, :] + grid[:, None] ** 2)  # (grid, K)
    residual = ((1 - filters) * projected[None, :]) ** 2
    residual = residual.sum(axis=1) + residual_outside
    if choice == "gcv":
        dof = rows - filters.sum(axis=1)
        return grid[np.argmin(residual / dof**2)]
    seminorm = ((filters * projected[None, :] / singular[None, :]) ** 2).sum(axis=1)
    x, y = np.log(np.sqrt(residual)), np.log(np.sqrt(seminorm))
    t = np.log(grid)
    dx, dy = np.gradient(x, t), np.gradient(y, t)
    ddx, ddy = np.gradient(dx, t), np.gradient(dy, t)
    curvature = (dx * ddy - dy * ddx) / np.maximum((dx**2 + dy**2) ** 1.5, 1e-300)
    inner = slice(5, -5)  # the ends of the grid are flat, not corners
    return grid[inner][np.argmax(curvature[inner])]


def solve(scenario, operator, responses, interval, condition_limit, response_filter=None,
          order: int = 1, parameter_choice: str = "gcv", around_static: bool = True):
    if order not in (0, 1):
        raise IdentificationError(f"tikhonov order must be 0 or 1, got {order!r}")
    if parameter_choice not in PARAMETER_CHOICES:
        raise IdentificationError(
            f"parameter choice must be one of {', '.join(PARAMETER_CHOICES)}, "
            f"got {parameter_choice!r}")
    if response_filter is not None:
        responses = response_filter(responses)
    on_span = operator.on_span
    steps, k = on_span.shape
    spacing = max(1, int(round(1.0 / (interval * KNOT_RATE))))
    knots = _knots(on_span, spacing)
    unknowns = sum(kn.size for kn in knots)
    if steps * scenario.sensors.count * unknowns > LARGEST_PROBLEM:
        raise IdentificationError(
            f"the record is too long for tikhonov ({steps} samples x {unknowns} knots); "
            "use method='smoother', which costs linear time")
    values, state_rows, force_rows = modal_observations(
        scenario.bridge, scenario.sensors.quantities, scenario.sensors.positions, responses,
        noise_variances(responses))
    H, bases = design(operator, knots, state_rows, force_rows)
    y = values.reshape(-1)
    prior = np.zeros(unknowns)
    static_forces = None
    if around_static:
        static_forces, _, _, _, _ = static.solve(scenario, operator, responses, interval, None)
        static_weights = np.nanmean(static_forces, axis=0)
        prior = np.concatenate([np.full(kn.size, w) for kn, w in zip(knots, static_weights,
                                                                       strict=True)])
    A = H
    b = y - H @ prior
    L = regulariser([kn.size for kn in knots], order)
    L_inverse = np.linalg.inv(L)
    standard = A @ L_inverse
    U, singular, Vt = np.linalg.svd(standard, full_matrices=False)
    projected = U.T @ b
    outside = float(b @ b - projected @ projected)
    lam = choose_parameter(singular, projected, max(outside, 0.0), b.size, parameter_choice)
    z = Vt.T @ (singular / (singular**2 + lam**2) * projected)
    knot_values = prior + L_inverse @ z
    forces = np.full((steps, k), np.nan)
    start = 0
    for axle, basis in enumerate(bases):
        size = basis.shape[1]
        series = basis @ knot_values[start:start + size]
        forces[:, axle] = np.where(on_span[:, axle], series, np.nan)
        start += size
    identified = np.array([forces[on_span[:, i], i].mean() for i in range(k)])
    _, condition, _ = moving_least_squares(
        np.ascontiguousarray(np.swapaxes(operator.influence, 1, 2)),
        np.zeros((steps, scenario.bridge.modes)), on_span, reference_column_norm(scenario.bridge),
        np.inf)
    extra = {"regularisation_order": order, "parameter_choice": parameter_choice,
             "lambda": float(lam), "knots": int(unknowns), "around_static": around_static}
    return forces, identified, condition, np.zeros(steps, dtype=bool), extra
