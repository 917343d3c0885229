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
from ..identification.lanes import find_lane
from ..identification.windows import Window, with_detected
from ..model.deck import DeckView
from ..model.measure import Record
from ..model.vehicles import DetectedVehicle
from .axle_detection import Hits, find_vehicles

#: Sweeps over a window's vehicles placing each with the others where they are.
SWEEPS = 2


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
    window and its context, s), one vehicle after the other with the others where they are
    (the placed ones) or at their lanes' centres, in :data:`SWEEPS` sweeps. Vehicles partly
    in the window (copies) take what their vehicle (in ``vehicles``, by index) has found.
    Returns whether any vehicle was placed here; nothing on a beam.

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
    lanes = scenario.bridge.lanes
    # each placement holds the others where the last one left them: a second sweep frees
    # the first-placed vehicle of the others' provisional lane centres
    sweeps = SWEEPS if len(members) > 1 else 1
    for i in [i for _ in range(sweeps) for i in todo]:
        member = members[i]
        local = with_detected(scenario, members, provisional=True)
        if member.lane is not None:  # its lane's detectors saw it: the offset only
            lane = tuple(x for x in lanes if x.name == member.lane)
            local = local.with_changes(bridge=replace(local.bridge, lanes=lane))
        try:
            fit = find_lane(local, piece, i)
        except MovingForceError as error:
            raise type(error)(f"vehicle {member.index + 1}: its lane was not found: "
                              f"{error}") from None
        member.lane = fit.lane
        member.wheel_lines = tuple(float(y) for y in fit.scenario.vehicles[i].wheel_lines)
        member.transverse_offset = float(fit.transverse_offset)
        member.transverse_offset_std = float(fit.offset_std) if np.isfinite(
            fit.offset_std) else float("nan")
    return True
