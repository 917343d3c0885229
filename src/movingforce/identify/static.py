"""Constant (equivalent static) axle loads by least squares over the whole crossing.

The record is modelled as ``R(t) = sum_i P_i u_i(t)`` with u_i the response to a unit constant
force on axle i (the forward operator, exact for constant loads, damping included: eqs 10-14 of
the paper). All samples with an axle on the span and all sensors form one least-squares problem
with k unknowns.
"""

from __future__ import annotations

import numpy as np

from ..errors import IdentificationError


def solve(scenario, operator, responses, interval, condition_limit, response_filter=None,
          at_rest=None):
    """Constant loads; with ``at_rest`` False (default: an axle on the span at the first
    sample) the beam's modal state at the first sample is estimated too."""
    if response_filter is not None:
        responses = response_filter(responses)
    if at_rest is None:
        at_rest = not operator.on_span[0].any()
    on_span = operator.on_span
    rows = on_span.any(axis=1) if at_rest else np.ones(on_span.shape[0], dtype=bool)
    units = operator.unit_responses()
    k = units.shape[2]
    if not at_rest:  # free vibration already under way at the first sample: 2n unknowns more
        units = np.concatenate([units, operator.free_responses()], axis=2)
    units = units[rows]
    target = responses[rows]
    if len(set(scenario.sensors.quantities)) > 1:  # mixed units: weight channels by their RMS
        channel = np.sqrt(np.mean(target**2, axis=0))
        units = units / channel[None, :, None]
        target = target / channel
    design = units.reshape(-1, units.shape[2])
    target = target.reshape(-1)
    scale = np.linalg.norm(design, axis=0)
    if np.any(scale[:k] == 0):
        axle = int(np.argmin(scale[:k])) + 1
        raise IdentificationError(f"axle {axle} is never seen by the sensors in this record")
    scale = np.where(scale > 0, scale, 1.0)
    solution, _, _, singular = np.linalg.lstsq(design / scale, target, rcond=None)
    condition = singular[0] / singular[-1]
    if not np.isfinite(condition) or condition > 1e10:
        raise IdentificationError(
            "static identification is singular: the axles cannot be told apart from this record"
        )
    solution = solution / scale
    weights = solution[:k]
    forces = np.where(on_span, weights, np.nan)
    steps = np.where(rows, condition, np.nan)
    fit = design @ solution
    extra = {
        "static_condition_number": float(condition),
        "static_fit_residual": float(np.linalg.norm(target - fit) / np.linalg.norm(target)),
    }
    if not at_rest:
        n = scenario.bridge.modes
        extra["initial_state"] = (solution[k:k + n], solution[k + n:])
    return forces, weights, steps, np.zeros(rows.size, dtype=bool), extra
