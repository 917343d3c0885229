"""``tikhonov``: Tikhonov-regularised least squares over the whole record at once.

The axle forces are piecewise linear in time between knots (``KNOT_RATE`` per second, on each
axle's time on the span); their responses come from the forward operator (its exact
discretisation of the modal equations, nothing differentiated). The data are the smoother's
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

from ...errors import IdentificationError
from ...schema import BOOLEAN, INTEGER, STRING, OneOf
from ..base import Method, Option, Problem, Solution
from ..constant_loads import fit_constant_loads
from ..observations import modal_observations
from ..weights import weights_from_forces

KNOT_RATE = 100.0  # knots per second, where the problem's size allows
LARGEST_PROBLEM = 4e7  # rows x unknowns of the dense design matrix (320 MB)
LARGEST_WORK = 1e10  # rows x unknowns^2, the SVD's flops (about 20 s on one core)
#: The coarsest knots: one every half second still weighs an axle (its mean force over a
#: crossing of seconds) and follows the slow part of its dynamics.
MIN_KNOT_RATE = 2.0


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


def knots_within_budget(on_span: np.ndarray, interval: float, rows: int):
    """(knots, spacing in samples): every axle's knots at ``KNOT_RATE``, or as much coarser as
    the dense problem of ``rows`` observations needs to stay within ``LARGEST_PROBLEM`` and
    ``LARGEST_WORK`` (a long train: tens of axles for tens of seconds). Coarser than
    ``MIN_KNOT_RATE`` is an IdentificationError naming the sizes."""
    spacing = max(1, int(round(1.0 / (interval * KNOT_RATE))))
    axle_samples = int(on_span.sum())
    axles = on_span.shape[1]
    # an axle on the span for s samples has ceil((s - 1) / spacing) + 1 <= s / spacing + 2
    # knots: the largest count both budgets allow
    allowed = min(LARGEST_PROBLEM / rows, np.sqrt(LARGEST_WORK / rows))
    if allowed > 2 * axles:
        spacing = max(spacing, int(np.ceil(axle_samples / (allowed - 2 * axles))))
    knots = _knots(on_span, spacing)
    unknowns = sum(kn.size for kn in knots)
    if unknowns > allowed or spacing * interval > 1.0 / MIN_KNOT_RATE:
        raise IdentificationError(
            f"the record is too large for tikhonov ({rows} observations x {axles} axles over "
            f"{axle_samples * interval:.0f} axle-seconds: knots coarser than "
            f"{MIN_KNOT_RATE:g} per second would be needed); use method='smoother', whose "
            "cost is linear in the record's length")
    return knots, spacing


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

    ``state_rows`` (N, c, 2n) and ``force_rows`` (N, c, k) map the modal coordinates and the
    axle forces to the observations (observations.modal_observations); the modal coordinates
    of every knot's force history come from the forward operator.
    """
    steps = operator.on_span.shape[0]
    bases = [_hat_basis(k, steps) * operator.on_span[:, [a]] for a, k in enumerate(knots)]
    influence = operator.influence  # (N, n, k)
    u = np.concatenate([influence[:, :, axle, None] * basis[:, None, :]
                        for axle, basis in enumerate(bases)], axis=2)  # (N, n, K)
    direct = np.concatenate([force_rows[:, :, axle, None] * basis[:, None, :]
                             for axle, basis in enumerate(bases)], axis=2)  # (N, c, K)
    n = u.shape[1]
    displacement, velocity = operator.modal_state_columns(u)
    observed = (np.einsum("tcj,tjk->tck", state_rows[:, :, :n], displacement)
                + np.einsum("tcj,tjk->tck", state_rows[:, :, n:], velocity)
                + direct)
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


ORDER = Option("order", 1, "regularisation order: 0 (the forces) or 1 (their first "
               "differences)", type=INTEGER, constraint=OneOf((0, 1)))
PARAMETER_CHOICE = Option("parameter_choice", "gcv", "how lambda is chosen: gcv or lcurve",
                          type=STRING, constraint=OneOf(("gcv", "lcurve")))
AROUND_STATIC = Option("around_static", True, "regularise the deviation from the equivalent "
                       "static weights (false: the forces themselves)", type=BOOLEAN,
                       flag="static-prior")


class TikhonovMethod(Method):
    name = "tikhonov"
    stiff_modes_quasi_static = True
    summary = ("the whole record at once, Tikhonov of order 0 or 1, lambda by GCV or the "
               "L-curve")
    options = (ORDER, PARAMETER_CHOICE, AROUND_STATIC)

    def solve(self, problem: Problem, *, order=1, parameter_choice="gcv",
              around_static=True) -> Solution:
        scenario, operator = problem.scenario, problem.operator
        responses = problem.filtered_responses
        on_span = operator.on_span
        steps, k = on_span.shape
        knots, spacing = knots_within_budget(on_span, problem.interval,
                                             steps * scenario.sensors.count)
        unknowns = sum(kn.size for kn in knots)
        values, state_rows, force_rows, _ = modal_observations(
            scenario.bridge, scenario.sensors.quantities, scenario.sensors.positions, responses,
            problem.white_noise, operator.influence, operator.direct,
            scenario.sensors.neutral_axis_distances)
        H, bases = design(operator, knots, state_rows, force_rows)
        y = values.reshape(-1)
        prior = np.zeros(unknowns)
        if around_static:
            static_weights = fit_constant_loads(operator, responses,
                                                scenario.sensors.quantities).weights
            prior = np.concatenate([np.full(kn.size, w)
                                    for kn, w in zip(knots, static_weights, strict=True)])
        b = y - H @ prior
        L = regulariser([kn.size for kn in knots], order)
        L_inverse = np.linalg.inv(L)
        U, singular, Vt = np.linalg.svd(H @ L_inverse, full_matrices=False)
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
        identified, weights_from = weights_from_forces(forces, operator, problem.groups)
        return Solution(
            forces=forces,
            axle_weights=identified,
            weights_from=weights_from,
            details={"regularisation_order": order, "parameter_choice": parameter_choice,
                     "lambda": float(lam), "knots": int(unknowns),
                     "knot_rate": float(1.0 / (spacing * problem.interval)),  # per second
                     "around_static": around_static},
        )


METHOD = TikhonovMethod()
