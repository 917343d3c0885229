"""A vehicle's lane and transverse position on a deck, from the transverse distribution of the
response.

Gauges on several girders see a wheel on their girder far more than one two girders away, so
the share of the response each girder takes says where the vehicle drove. For each candidate
lane (those running the vehicle's direction) the vehicle's constant axle loads are fitted with
its wheel lines moved across the lane, and the transverse offset that best explains the record
(least squares over all gauges and samples) is kept; the lane with the smallest misfit is
the vehicle's. The spread of the offset is read from the curvature of the misfit at its
minimum (a Gauss-Newton standard error with the residual variance of the fit).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import IdentificationError, ScenarioError
from ..model.deck import vehicle_path
from ..model.measure import Record
from ..model.operator import make_operator

#: Largest transverse offset searched either side of a lane centre, m (about half a lane).
OFFSET_SEARCH = 1.5

#: Tolerance of the offset search, m.
OFFSET_TOLERANCE = 0.05


@dataclass(frozen=True)
class LaneFit:
    """What :func:`find_lane` found for one vehicle.

    lane : the lane's name; transverse_offset, offset_std : m from its centre, and the
    offset's standard error; misfits : {lane: sum of squared misfits relative to the record's
    energy at the best offset}; scenario : the scenario with the vehicle there.
    """

    lane: str
    transverse_offset: float
    offset_std: float
    misfits: dict
    scenario: object

    def summary(self) -> dict:
        return {"lane": self.lane, "transverse_offset": self.transverse_offset,
                "transverse_offset_std": self.offset_std, "lane_misfits": dict(self.misfits)}


def _placed(scenario, index: int, lane, offset: float):
    """The scenario with vehicle ``index`` on ``lane`` at ``offset`` (m) from its centre."""
    spec = scenario.vehicles[index]
    left, right = spec.wheel_lines
    half = 0.5 * (right - left)
    centre = lane.centre + offset
    moved = replace(spec, lane=lane.name, wheel_lines=(centre - half, centre + half))
    vehicles = tuple(moved if i == index else v for i, v in enumerate(scenario.vehicles))
    bridge = scenario.bridge
    if len(vehicles) == 1:
        bridge = vehicle_path(bridge, moved)
    return scenario.with_changes(vehicles=vehicles, bridge=bridge)


def _misfit(scenario, record: Record) -> tuple[float, int]:
    """Sum of squared misfits of the best constant axle loads (the static method's model:
    least squares over every sample) over the record's energy, and the number of samples."""
    operator = make_operator(scenario, record)
    units = operator.unit_responses()  # (N, l, k)
    measured = np.asarray(record.values, dtype=float)
    design = units.reshape(-1, units.shape[2])
    loads, *_ = np.linalg.lstsq(design, measured.ravel(), rcond=None)
    residual = measured.ravel() - design @ loads
    return float(residual @ residual / np.sum(measured**2)), measured.size


def constant_load_misfit(scenario, record: Record) -> float:
    """The misfit :func:`find_lane` minimises: the sum of squared misfits of the best
    constant axle loads of every vehicle where the scenario puts it, over the record's
    energy (dimensionless)."""
    return _misfit(scenario, record)[0]


def find_lane(scenario, record: Record, vehicle: int = 0) -> LaneFit:
    """The lane and transverse offset of vehicle ``vehicle`` (0-based) of a deck scenario.

    Parameters
    ----------
    scenario : Scenario on a deck with ``[[lanes]]``; the vehicle's kinematics known.
    record : its record.
    vehicle : which vehicle (the others stay where the scenario puts them).

    The misfit is that of constant axle loads (the ``static`` method's model), which is
    what the transverse distribution of a crossing decides; identify the vehicle with any
    method in ``LaneFit.scenario`` afterwards.

    Raises
    ------
    ScenarioError
        When the scenario is not on a deck, or no lane runs the vehicle's direction.
    """
    from scipy.optimize import minimize_scalar

    lanes = getattr(scenario.bridge, "lanes", ())
    spec = scenario.vehicles[vehicle]
    if not lanes or spec.wheel_lines is None:
        raise ScenarioError("scenario: finding a lane needs a deck with [[lanes]] "
                            "([bridge.deck])")
    candidates = [lane for lane in lanes if lane.direction == spec.layout.direction]
    if not candidates:
        raise ScenarioError(f"scenario: no lane runs {spec.layout.direction}, the direction of "
                            f"vehicle {vehicle + 1}")
    deck = scenario.bridge.deck
    half = 0.5 * (spec.wheel_lines[1] - spec.wheel_lines[0])
    edge_left, edge_right = deck.edges
    fits = {}
    for lane in candidates:
        low = max(-OFFSET_SEARCH, edge_left + half - lane.centre)
        high = min(OFFSET_SEARCH, edge_right - half - lane.centre)
        if not low < high:
            continue
        cost = _remembered(lambda offset, lane=lane: _misfit(
            _placed(scenario, vehicle, lane, offset), record))
        search = minimize_scalar(lambda offset, cost=cost: cost(offset)[0], bounds=(low, high),
                                 method="bounded", options={"xatol": OFFSET_TOLERANCE})
        fits[lane.name] = (float(search.fun), float(search.x), cost, low, high)
    if not fits:
        raise IdentificationError(f"vehicle {vehicle + 1}: no lane leaves room for its wheels "
                                  "on the deck")
    name = min(fits, key=lambda n: fits[n][0])
    misfit, offset, cost, low, high = fits[name]
    lane = next(lane for lane in candidates if lane.name == name)
    return LaneFit(name, offset, _offset_std(cost, offset, misfit, low, high),
                   {n: f[0] for n, f in fits.items()},
                   _placed(scenario, vehicle, lane, offset))


def _remembered(function):
    """``function`` of one float remembered by value (the bounded search revisits points)."""
    known = {}

    def cached(value):
        key = round(float(value), 9)
        if key not in known:
            known[key] = function(value)
        return known[key]

    return cached


def _offset_std(cost, offset: float, misfit: float, low: float, high: float) -> float:
    """Standard error (m) of the offset: for a least-squares misfit S(d) relative to the
    record's energy E over m samples, var(d) = 2 sigma^2 / S''(d) with sigma^2 = S(d) E / m,
    here in relative units (the energy cancels)."""
    step = 0.1
    if offset - step < low or offset + step > high:
        step = max(min(offset - low, high - offset), 1e-3)
    left, samples = cost(offset - step)
    right, _ = cost(offset + step)
    curvature = (left + right - 2 * misfit) / step**2
    if not curvature > 0:
        return float("inf")
    return float(np.sqrt(2 * misfit / samples / curvature))
