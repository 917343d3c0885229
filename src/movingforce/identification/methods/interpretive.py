"""``interpretive``: the paper's method (section 2.3), responses -> modal coordinates -> forces.

1. Modal displacements V(t) from the responses by least squares on eq. 6 (deflections) or eq. 8
   (moments): one pseudo-inverse applied to every sample at once.
2. Modal velocities and accelerations by central differences.
3. At every step, eq. 4 ``B(t) P(t) = V'' + 2 zeta omega V' + omega^2 V`` with
   ``B_ji = 2 / (mu L) sin(j pi x_i(t) / L)`` is solved by least squares for the axles on the
   span. Steps are grouped by which axles are on the span and each group is solved by one batched
   SVD, which also gives each step's condition number.

Steps whose condition number (see :mod:`..conditioning`) exceeds ``condition_limit`` are
left empty instead of the paper's spikes; ``raw`` keeps them.
"""

from __future__ import annotations

import numpy as np

from ...errors import IdentificationError
from ...model.bridge import QUASI_STATIC_QUANTITIES
from ...schema import BOOLEAN, POSITIVE
from ..base import Method, Option, Problem, Solution
from ..conditioning import DEFAULT_CONDITION_LIMIT, reference_column_norm
from ..constant_loads import fit_constant_loads

MEASURABLE = QUASI_STATIC_QUANTITIES


def modal_pseudo_inverse(beam, quantity, positions, channel_scale=None,
                         neutral_axis_distance=None) -> np.ndarray:
    """(n, l) least-squares map from sensor responses to modal displacements, after checks.

    ``quantity`` is one quantity or one per sensor (displacements, moments and strains may be
    mixed); ``channel_scale`` (l,), when given, weights each sensor's row by its inverse (a
    mixed layout in different units needs it); ``neutral_axis_distance`` (m, per sensor) is
    needed by strain gauges only.
    """
    quantities = (quantity,) * len(positions) if isinstance(quantity, str) else tuple(quantity)
    wrong = [q for q in quantities if q not in MEASURABLE]
    if wrong:
        raise IdentificationError(
            f"the interpretive method needs {' or '.join(MEASURABLE)} records, "
            f"not {wrong[0]}"
        )
    matrix = beam.sensor_matrices(quantities, positions, neutral_axis_distance)[0]
    if channel_scale is not None:
        matrix = matrix / channel_scale[:, None]
    sensors, modes = matrix.shape
    if sensors < modes:
        raise IdentificationError(
            f"the interpretive method needs at least as many sensors as modes: "
            f"{sensors} sensors for {modes} modes"
        )
    column_norms = np.linalg.norm(matrix, axis=0)
    blind = column_norms < 1e-9 * column_norms.max()
    if blind.any():
        raise IdentificationError(
            f"the sensors cannot see mode {int(np.argmax(blind)) + 1}: every sensor is on a node "
            "of it; move a sensor or use fewer modes"
        )
    singular = np.linalg.svd(matrix / column_norms, compute_uv=False)
    if singular[-1] < 1e-8 * singular[0]:
        rank = int(np.sum(singular > 1e-8 * singular[0]))
        raise IdentificationError(
            f"the sensor layout cannot tell the {modes} modes apart (modal matrix rank {rank}); "
            "spread the sensors or use fewer modes"
        )
    inverse = np.linalg.pinv(matrix)
    return inverse if channel_scale is None else inverse / channel_scale[None, :]


def modal_derivatives(modal: np.ndarray, interval: float):
    """Central differences: velocity (2nd order) and acceleration (3-point), ends one-sided."""
    velocity = np.gradient(modal, interval, axis=0, edge_order=2)
    acceleration = np.empty_like(modal)
    inner = acceleration[1:-1]  # ((V+ - 2 V) + V-) / dt^2, written in place: no temporaries
    np.multiply(modal[1:-1], 2, out=inner)
    np.subtract(modal[2:], inner, out=inner)
    inner += modal[:-2]
    inner /= interval**2
    acceleration[0], acceleration[-1] = acceleration[1], acceleration[-2]
    return velocity, acceleration


#: Steps worse conditioned than this are solved by SVD; better ones by the normal equations,
#: which lose at most cond^2 * eps = 1e-10 relative accuracy there and are far cheaper.
NORMAL_EQUATIONS_LIMIT = 1e3


def _svd_least_squares(B, rhs, reference):
    """Minimum-norm least squares by SVD, as numpy's lstsq: an axle exactly on a support (zero
    column) gets no force instead of an infinite one. Returns the solutions and each step's
    smallest singular value (0 where it is below the rounding of the columns)."""
    U, s, Vt = np.linalg.svd(B, full_matrices=False)
    cutoff = np.finfo(float).eps * max(B.shape[1:]) * reference
    with np.errstate(divide="ignore"):
        inverse = np.where(s > cutoff, 1.0 / s, 0.0)
    projected = np.einsum("tnc,tn->tc", U, rhs) * inverse
    # a singular value the solve dropped is zero at working precision (an axle on a
    # support: its column is a sine's rounding there, 1e-16): the step is singular, inf
    smallest = np.where(s[:, -1] > cutoff, s[:, -1], 0.0)
    return np.einsum("tcj,tc->tj", Vt, projected), smallest


def solve_steps(influence, modal_force, on_span, reference):
    """Least-squares axle forces at every step.

    ``influence`` is (N, n, k), the matrix of eq. 4 at every step (a transposed view of a
    C-contiguous (N, k, n) array is taken as it is, without a copy). Returns forces (N, k)
    (NaN off the span) and condition numbers (N,) (NaN with no axle on, inf with an axle
    exactly on a support). Steps worse conditioned than NORMAL_EQUATIONS_LIMIT are solved by
    SVD (minimum norm), the others in one compiled pass by the normal equations.
    """
    from ...model.numerics import moving_least_squares

    steps, modes, axles = influence.shape
    forces, condition, hard = moving_least_squares(
        np.ascontiguousarray(np.swapaxes(influence, 1, 2)), np.ascontiguousarray(modal_force),
        on_span, reference, NORMAL_EQUATIONS_LIMIT)
    if hard.any():
        codes = on_span.astype(np.int64) @ (1 << np.arange(axles, dtype=np.int64))
        for code in np.unique(codes[hard]):
            rows = np.flatnonzero(hard & (codes == code))
            columns = np.flatnonzero(on_span[rows[0]])
            B = influence[np.ix_(rows, np.arange(modes), columns)]
            solution, sigma = _svd_least_squares(B, modal_force[rows], reference)
            forces[np.ix_(rows, columns)] = solution
            with np.errstate(divide="ignore"):
                condition[rows] = reference / sigma
    return forces, condition


def projected_direct(inverse: np.ndarray, direct: np.ndarray) -> np.ndarray:
    """(N, k, n) the static correction ``direct`` (N, l, k) seen through the modal
    pseudo-inverse ``inverse`` (n, l): every axle's row of modes at every step, as one
    matrix product (no batch of small ones)."""
    steps, sensors, axles = direct.shape
    rows = np.swapaxes(direct, 1, 2).reshape(steps * axles, sensors)  # (N k, l)
    return (rows @ inverse.T).reshape(steps, axles, -1)


CONDITION_LIMIT = Option(
    "condition_limit", DEFAULT_CONDITION_LIMIT, "leave steps whose load matrix is worse "
    "conditioned than this empty (None: keep every step)", constraint=POSITIVE, nullable=True)
RAW = Option("raw", False, "keep every step however ill-conditioned (the paper's behaviour; "
             "the same as condition_limit=None)", type=BOOLEAN)


def modal_forces(velocity, acceleration, displacement, zeta, omega) -> np.ndarray:
    """Eq. 4's left side, V'' + 2 zeta omega V' + omega^2 V (N, n), from the modal
    velocities (1/s), accelerations (1/s^2) and displacements, the damping ratios and the
    angular frequencies (rad/s) of the n modes."""
    # summed in that order into one array, mode by mode (long loops over the samples; a row
    # of n factors broadcast runs n-long ones)
    out = np.empty_like(velocity)
    damping, squared = 2 * zeta * omega, omega**2
    for j in range(out.shape[1]):
        column = out[:, j]
        np.multiply(velocity[:, j], damping[j], out=column)
        column += acceleration[:, j]
        column += squared[j] * displacement[:, j]
    return out


class InterpretiveMethod(Method):
    name = "interpretive"
    summary = "the paper's method: modal least squares, central differences, eq. 4 per step"
    options = (CONDITION_LIMIT, RAW)
    default_lowpass_fraction = 0.10  # the paper's filter: 10% of the Nyquist frequency

    def solve(self, problem: Problem, *, condition_limit=DEFAULT_CONDITION_LIMIT,
              raw=False) -> Solution:
        scenario, operator = problem.scenario, problem.operator
        beam = scenario.bridge
        limit = None if raw else condition_limit
        on_span = operator.on_span
        aboard = np.zeros(on_span.shape[0], dtype=np.intp)
        for column in on_span.T:  # a few axles: column by column, faster than sum(axis=1)
            aboard += column
        most = int(aboard.max()) if aboard.size else 0
        if most > beam.modes:
            raise IdentificationError(
                f"{most} axles are on the span at once but the model has {beam.modes} modes; "
                "eq. 4 needs at least as many modes as axles on the span (raise bridge.modes)"
            )
        responses = problem.responses
        mixed = len(set(scenario.sensors.quantities)) > 1
        scale = np.sqrt(np.mean(responses**2, axis=0)) if mixed else None
        inverse = modal_pseudo_inverse(beam, scenario.sensors.quantities,
                                       scenario.sensors.positions, scale,
                                       scenario.sensors.neutral_axis_distances)
        # the static correction of the modes left out reaches the projected gauges as
        # A(t) P with A = pinv @ D(t); its kink where an axle passes a gauge must not be
        # differentiated, so the part of the constant-load fit W, A(t) W, is removed first and
        # the rest, A(t) (P - W), enters eq. 4 quasi-statically: omega^2 A(t) added to the
        # load matrix (its time derivatives, (f / omega)^2 smaller, are neglected)
        omega, zeta = beam.angular_frequencies, beam.damping_ratios
        modal = responses @ inverse.T
        # eq. 4's columns, one row of modes per axle (N, k, n): the operator's own storage
        columns = np.swapaxes(operator.influence, 1, 2)
        static_part = None
        if operator.static_correction and np.any(operator.direct):
            direct = projected_direct(inverse, operator.direct)  # (N, k, n)
            weights = fit_constant_loads(operator, responses, scenario.sensors.quantities).weights
            static_part = weights[0] * direct[:, 0]
            for axle in range(1, direct.shape[1]):
                static_part = static_part + weights[axle] * direct[:, axle]
            modal = modal - static_part
            columns = columns + (omega**2) * direct
        if problem.response_filter is not None:
            # a filter along time commutes with the projection across sensors: filtering the n
            # modal coordinates equals filtering the l >= n responses, at n / l of the cost
            modal = problem.response_filter(modal)
        velocity, acceleration = modal_derivatives(modal, problem.interval)
        stiffness = modal if static_part is None else modal + static_part
        modal_force = modal_forces(velocity, acceleration, stiffness, zeta, omega)
        forces, condition = solve_steps(np.swapaxes(columns, 1, 2), modal_force, on_span,
                                        reference_column_norm(beam))
        ill = np.zeros(condition.size, dtype=bool)
        if limit is not None:
            ill = ~np.isnan(condition) & (condition > limit)  # inf: axle on a support
            forces[ill] = np.nan
        # raw spikes never enter the weights, whatever the user's limit
        weight_limit = min(limit or np.inf, DEFAULT_CONDITION_LIMIT)
        usable = (np.isfinite(condition) & (condition <= weight_limit))[:, None] \
            & np.isfinite(forces)
        weights = np.array([
            forces[usable[:, i], i].mean() if usable[:, i].any() else np.nan
            for i in range(forces.shape[1])
        ])
        if np.isnan(weights).any():
            axle = int(np.argmax(np.isnan(weights))) + 1
            raise IdentificationError(
                f"axle {axle} has no well-conditioned step on the span: it is never far enough "
                "from a support or from the other axles (raise the condition limit or the "
                "sampling rate)"
            )
        return Solution(
            forces=forces,
            axle_weights=weights,
            weights_from=f"mean force over the steps with condition number <= {weight_limit:g}",
            ill_conditioned=ill,
            condition_numbers=condition,
            details={"condition_limit": limit},
        )


METHOD = InterpretiveMethod()
