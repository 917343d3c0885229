"""``influence_line``: static axle weights from the site's measured influence lines (Moses).

Bridge weigh-in-motion's classical algorithm (Moses 1979; OBrien, Quilligan and Karoumi 2006):
the record of every gauge is modelled as ``r(t) = sum_a W_a I(x_a(t))`` with I the gauge's
influence line measured on the bridge from calibration crossings
(:func:`movingforce.field.influence_lines.measure_influence_lines`), and the k axle weights W are
the least-squares fit over every sample with an axle on the lines and every gauge. No bridge
model enters the weights: the scenario's ``[influence_lines]`` do. A low-pass (``--lowpass``)
is applied to the record and, so that both sides stay comparable, to the influence-line
columns too. The forces are the constant weights while each axle is on the span; the
rebuilt responses (and so the residuals and the verdict) are the lines times the weights.
The lines must have been measured with the site's gauge scales (InfluenceLines.scale).
On a deck every vehicle's axles are weighed with the lines measured in its lane
(LaneInfluenceLines); lines of no lane are refused there, as they would weigh a vehicle with
another lane's transverse distribution.
"""

from __future__ import annotations

import numpy as np

from ...errors import IdentificationError
from ...model.influence_lines import LaneInfluenceLines, entered
from ...model.least_squares import tall_least_squares
from ..base import Method, Problem, Solution
from ..constant_loads import SINGULAR_CONDITION


def _lines_for(problem: Problem):
    """The scenario's influence lines in the order of the record's gauges, or one line why
    they cannot weigh this record."""
    scenario = problem.scenario
    lines = scenario.influence_lines
    if lines is None:
        raise IdentificationError(
            "method 'influence_line' needs measured influence lines: give the site "
            "[influence_lines] file = \"il.csv\" (made by 'movingforce influence-lines')")
    names = scenario.sensors.names
    missing = [n for n in names if n not in lines.names]
    if missing:
        raise IdentificationError(
            f"method 'influence_line': the influence lines have no gauge {missing[0]!r} of the "
            f"record (they cover {', '.join(lines.names)})")
    if lines.quantity != scenario.sensors.quantity:
        raise IdentificationError(
            f"method 'influence_line': the influence lines are of {lines.quantity}, the "
            f"record's gauges measure {scenario.sensors.quantity}")
    lanes = [v.lane for v in scenario.vehicles]
    if isinstance(lines, LaneInfluenceLines):
        for lane in dict.fromkeys(lanes):
            if lane not in lines.lanes:
                raise IdentificationError(
                    f"method 'influence_line': no influence lines were measured in lane "
                    f"{lane!r} (they cover lanes {', '.join(lines.lanes)}): calibrate runs in "
                    "that lane too")
        sets = [lines.of_lane(lane) for lane in dict.fromkeys(lanes)]
    elif any(lane is not None for lane in lanes):
        raise IdentificationError(
            "method 'influence_line': the influence lines were measured in no lane, and on a "
            "deck a vehicle is weighed with its own lane's lines (measure them again with "
            "'movingforce influence-lines' on runs that name their lanes)")
    else:
        sets = [lines]
    length = scenario.bridge.span
    tolerance = 1e-6 * length
    for one in sets:
        if one.positions[0] > tolerance or one.positions[-1] < length - tolerance:
            raise IdentificationError(
                f"method 'influence_line': the influence lines cover x = {one.positions[0]:g} "
                f"to {one.positions[-1]:g} m, not the whole bridge (0 to {length:g} m)")
    return lines.select(names)


def _unit_responses(lines, problem: Problem) -> np.ndarray:
    """(N, k, l): every axle's response per unit weight at every gauge, from its lane's
    lines on a deck; an axle on its approach loads nothing."""
    operator = problem.operator
    positions = operator.axle_positions  # (N, k), m
    if isinstance(lines, LaneInfluenceLines):
        parts, first = [], 0
        for vehicle in problem.scenario.vehicles:
            count = len(vehicle.layout.axle_offsets)
            parts.append(lines.of_lane(vehicle.lane).at(positions[:, first:first + count]))
            first += count
        units = np.concatenate(parts, axis=1)
        before = min(line.positions[0] for line in lines.lines)
    else:
        units, before = lines.at(positions), lines.positions[0]
    if before < 0:  # lines measured right to left too: an approach loads nothing
        units = np.where(entered(operator.layouts, operator.time)[..., None], units, 0.0)
    return units


class InfluenceLineMethod(Method):
    name = "influence_line"
    summary = ("static axle weights by least squares against the measured influence lines "
               "(Moses; needs [influence_lines])")
    options = ()
    needs = ("influence_lines",)

    def solve(self, problem: Problem) -> Solution:
        lines = _lines_for(problem)
        units = np.moveaxis(_unit_responses(lines, problem), 1, 2)  # (N, l, k)
        lines_alone = units
        target = problem.filtered_responses
        if problem.response_filter is not None:
            shape = units.shape
            units = problem.response_filter(units.reshape(shape[0], -1)).reshape(shape)
        seen = problem.on_span.any(axis=1)  # as the lines were measured (influence_lines.py)
        units, target = units[seen], target[seen]
        quantities = problem.scenario.sensors.quantities
        if len(set(quantities)) > 1:  # mixed units: weight the gauges by their RMS
            channel = np.sqrt(np.mean(target**2, axis=0))
            channel = np.where(channel > 0, channel, 1.0)
            units, target = units / channel[None, :, None], target / channel
        design = units.reshape(-1, units.shape[2])
        target = target.reshape(-1)
        scale = np.linalg.norm(design, axis=0)
        if np.any(scale == 0):
            axle = int(np.argmin(scale)) + 1
            raise IdentificationError(f"method 'influence_line': axle {axle} is never seen by "
                                      "the gauges' influence lines in this record")
        solution, condition = tall_least_squares(design / scale, target)
        if not np.isfinite(condition) or condition > SINGULAR_CONDITION:
            raise IdentificationError("method 'influence_line': the axles cannot be told apart "
                                      "from this record (singular least squares)")
        weights = solution / scale
        norm = np.linalg.norm(target)
        residual = float(np.linalg.norm(target - design @ weights) / norm) if norm > 0 \
            else float("nan")
        return Solution(
            forces=np.where(problem.on_span, weights, np.nan),
            axle_weights=weights,
            weights_from="least squares against the measured influence lines (Moses)",
            # judged by its own model: the measured lines times the weights, not the bridge's
            rebuilt=lines_alone @ weights,
            details={"influence_line_fit_residual": residual,
                     "influence_line_condition_number": condition},
        )


METHOD = InfluenceLineMethod()
