"""Lanes of the vehicles ``process`` finds on a deck: from the detectors that saw them, or from
the transverse distribution of the response.

Per-lane axle detectors (``[[axle_sensors]]``, each pair with its ``lane``: strips across
that lane only) give every vehicle they see their lane; the vehicle drives its lane's
direction, and one whose hits say the other way is reported, not weighed. A pair without a
lane (one pair across the whole road) gives the direction only; the lane is then the one,
among those running that direction, whose wheel lines best explain the record
(:func:`movingforce.identification.lanes.find_lane`, constant axle loads, least squares over
every gauge and sample of the window). In both cases the transverse offset from the lane
centre (m) is estimated in the lane, with its standard error, from the window that holds the
vehicle's whole crossing, with the vehicles sharing the span with it where they are.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import MovingForceError
from ..identification.lanes import (
    OFFSET_SEARCH,
    OFFSET_TOLERANCE,
    constant_load_misfit,
    find_lane,
)
from ..identification.windows import Window, with_detected
from ..model.deck import DeckView
from ..model.measure import Record
from ..model.vehicles import DetectedVehicle
from .axle_detection import Hits, find_vehicles


def vehicles_of_pairs(scenario, hits: list[Hits]) -> list[DetectedVehicle]:
    """The vehicles of every pair of axle detectors (``hits``: two per pair, in
    ``scenario.detector_pairs`` order), in order of their first hit, numbered from 0.

    A pair with a lane gives its vehicles that lane; a vehicle whose hits run against the
    lane's direction gets a problem (not identified) instead of a guess.
    """
    span = scenario.bridge.span
    lanes = {lane.name: lane for lane in getattr(scenario.bridge, "lanes", ())}
    vehicles: list[DetectedVehicle] = []
    for number, pair in enumerate(scenario.detector_pairs):
        found = find_vehicles(hits[2 * number], hits[2 * number + 1], pair, span)
        for vehicle in found:
            if pair.lane is None:
                vehicles.append(vehicle)
                continue
            vehicle.lane = pair.lane
            direction = lanes[pair.lane].direction
            if vehicle.direction is not None and vehicle.direction != direction:
                vehicle.problems.append(
                    f"detected {vehicle.direction} by the detectors of lane {pair.lane} "
                    f"({', '.join(pair.names)}), which runs {direction}")
            vehicles.append(vehicle)
    vehicles.sort(key=lambda v: v.first_hit)
    for index, vehicle in enumerate(vehicles):
        vehicle.index = index
    return vehicles


def place_in_lanes(scenario, window: Window, record: Record,
                   vehicles: list[DetectedVehicle]) -> bool:
    """Place the vehicles of a window not placed yet on a deck: lane (kept when a lane's
    detectors gave it), wheel lines and transverse offset from ``record`` (the conditioned
    window and its context, s). Vehicles partly in the window (copies) take what their
    vehicle (in ``vehicles``, by index) has found. Returns whether any vehicle was placed
    here; nothing on a beam.

    Vehicles sharing the span trade their offsets against each other (weighing the one
    nearer a gauge heavier explains much of what a wrong offset of the other leaves), so
    their offsets are fitted jointly: each vehicle's lane first (find_lane, the others at
    their lanes' centres), then all offsets together (the constant-load misfit minimised by
    Powell's method within the lanes' search bounds), then once more each with the others
    at the joint fit, which gives its lane and its offset's standard error.

    Raises
    ------
    MovingForceError
        When a vehicle's lane cannot be found (no lane runs its direction, no room for its
        wheels).
    """
    if not isinstance(scenario.bridge, DeckView):
        return False
    originals = {v.index: v for v in vehicles}
    members = window.vehicles
    for member in members:
        source = originals.get(member.index)
        if source is not None and source is not member and source.wheel_lines is not None:
            member.lane, member.wheel_lines = source.lane, source.wheel_lines
            member.transverse_offset = source.transverse_offset
            member.transverse_offset_std = source.transverse_offset_std
    todo = [i for i, member in enumerate(members) if member.wheel_lines is None]
    if not todo:
        return False
    inside = (record.time >= window.start - 1e-9) & (record.time <= window.end + 1e-9)
    piece = Record(record.time[inside], record.values[inside], record.names, record.quantity)
    detected = {i: members[i].lane for i in todo}  # the lanes their detectors gave
    for i in todo:
        _place_one(scenario, members, i, piece, detected[i])
    if len(members) > 1:
        _fit_offsets(scenario, members, todo, piece)
        for i in todo:
            _place_one(scenario, members, i, piece, detected[i])
    return True


def _place_one(scenario, members, i: int, piece: Record, lane: str | None) -> None:
    """Vehicle ``i`` of ``members`` placed by find_lane, the others where they are (or at
    their lanes' centres): in ``lane`` (its detectors'), or in the best of the lanes running
    its direction (None)."""
    member = members[i]
    local = with_detected(scenario, members, provisional=True)
    if lane is not None:  # its lane's detectors saw it: the offset only
        lane = tuple(x for x in scenario.bridge.lanes if x.name == lane)
        local = local.with_changes(bridge=replace(local.bridge, lanes=lane))
    try:
        fit = find_lane(local, piece, i)
    except MovingForceError as error:
        raise type(error)(f"vehicle {member.index + 1}: its lane was not found: "
                          f"{error}") from None
    member.lane = fit.lane
    member.wheel_lines = tuple(float(y) for y in fit.scenario.vehicles[i].wheel_lines)
    member.transverse_offset = float(fit.transverse_offset)
    member.transverse_offset_std = (float(fit.offset_std) if np.isfinite(fit.offset_std)
                                    else float("nan"))


def _fit_offsets(scenario, members, todo, piece: Record) -> None:
    """The offsets (m) of vehicles ``todo`` of ``members``, in their lanes, fitted together:
    Powell's method on the constant-load misfit, from where they are, within the bounds
    find_lane searches (:data:`~movingforce.identification.lanes.OFFSET_SEARCH` either side
    of the centre, the wheels on the deck)."""
    from scipy.optimize import minimize

    lanes = {lane.name: lane for lane in scenario.bridge.lanes}
    left, right = scenario.bridge.deck.edges
    halves = [0.5 * (members[i].wheel_lines[1] - members[i].wheel_lines[0]) for i in todo]
    centres = [lanes[members[i].lane].centre for i in todo]
    bounds = [(max(-OFFSET_SEARCH, left + h - c), min(OFFSET_SEARCH, right - h - c))
              for h, c in zip(halves, centres, strict=True)]

    def moved(offsets):
        out = list(members)
        for i, offset, half, centre in zip(todo, offsets, halves, centres, strict=True):
            out[i] = replace(members[i], wheel_lines=(centre + offset - half,
                                                      centre + offset + half))
        return out

    def misfit(offsets):
        return constant_load_misfit(with_detected(scenario, moved(offsets)), piece)

    start = [members[i].transverse_offset for i in todo]
    found = minimize(misfit, start, method="Powell", bounds=bounds,
                     options={"xtol": OFFSET_TOLERANCE / 5, "ftol": 1e-6})
    if found.fun <= misfit(start):
        for i, member in zip(todo, moved(found.x), strict=True):
            members[i].wheel_lines = member.wheel_lines
