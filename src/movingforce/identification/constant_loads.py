"""Constant (equivalent static) axle loads by least squares over the whole crossing.

The record is modelled as ``R(t) = sum_i P_i u_i(t)`` with u_i the response to a unit constant
force on axle i (the forward operator, exact for constant loads, damping included: eqs 10-14 of
the paper). All samples with an axle on the span and all sensors form one least-squares problem
with k unknowns (2n more when the beam is already vibrating at the first sample).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import IdentificationError
from ..model.least_squares import ColumnBlocks, SeparableBlock, blocked_least_squares
from ..schema import BOOLEAN
from .base import Option

#: The option of every method that starts from the constant-load fit.
AT_REST = Option(
    "at_rest", None, "the bridge is at rest at the first sample (default: when no axle is on "
    "it then; otherwise its modal state there is estimated too)", type=BOOLEAN, nullable=True)

#: Above this the constant-load problem is taken as singular (axles not told apart).
SINGULAR_CONDITION = 1e10


@dataclass(frozen=True)
class ConstantLoads:
    """The constant-load fit of a record.

    Attributes
    ----------
    weights : (k,) axle loads, N.
    initial_state : (displacement (n,), velocity (n,)) modal state at the first sample, or None
        when the beam was taken at rest.
    condition_number : condition number of the (column-scaled) least-squares problem.
    fit_residual : relative RMS misfit of the fit over the samples used.
    """

    weights: np.ndarray
    initial_state: tuple[np.ndarray, np.ndarray] | None
    condition_number: float
    fit_residual: float


def fit_constant_loads(operator, responses: np.ndarray, quantities,
                       at_rest: bool | None = None) -> ConstantLoads:
    """Least-squares constant axle loads of ``responses`` (N, l) through ``operator``.

    ``at_rest`` None means: at rest when no axle is on the span at the first sample; when not at
    rest, the beam's modal state at the first sample is estimated too.
    """
    on_span = operator.on_span
    if at_rest is None:
        at_rest = not on_span[0].any()
    rows = operator.occupied if at_rest else slice(None)
    if at_rest:  # one vehicle's samples are one run: a view of them, not a copy
        index = np.flatnonzero(rows)
        if index.size and index[-1] - index[0] + 1 == index.size:
            rows = slice(index[0], index[-1] + 1)
    units = operator.unit_responses()[rows]
    k = units.shape[2]
    free = None
    if not at_rest:  # free vibration already under way at the first sample: 2n unknowns more
        free = SeparableBlock(*operator.free_vibration_terms()).rows(rows)
    target = responses[rows]
    if len(set(quantities)) > 1:  # mixed units: weight channels by their RMS
        channel = np.sqrt(np.mean(target**2, axis=0))
        units = units / channel[None, :, None]
        free = None if free is None else free.weighted(1.0 / channel)
        target = target / channel
    # the design [unit responses | free responses] block by block: never joined, the free
    # responses never formed
    design = ColumnBlocks([units.reshape(-1, k)] + ([] if free is None else [free]))
    target = target.reshape(-1)
    solution, condition, norms = blocked_least_squares(design, target)
    if np.any(norms[:k] == 0):
        axle = int(np.argmin(norms[:k])) + 1
        raise IdentificationError(f"axle {axle} is never seen by the sensors in this record")
    if not np.isfinite(condition) or condition > SINGULAR_CONDITION:
        raise IdentificationError(
            "static identification is singular: the axles cannot be told apart from this record"
        )
    fit = design.apply(solution)
    norm = np.linalg.norm(target)
    initial = None
    if not at_rest:
        n = operator.beam.modes
        initial = (solution[k:k + n], solution[k + n:])
    return ConstantLoads(
        weights=solution[:k],
        initial_state=initial,
        condition_number=float(condition),
        fit_residual=float(np.linalg.norm(target - fit) / norm) if norm > 0 else float("nan"),
    )
