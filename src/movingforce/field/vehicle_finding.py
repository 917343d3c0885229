"""Vehicles of a field record found from the bridge's own gauges (``[axle_detection]``).

The record's detecting channels are read block by block from the stream and handed to
:func:`movingforce.identification.axle_finding.find_vehicles`; each vehicle comes back as a
:class:`~movingforce.model.vehicles.DetectedVehicle` with its direction, speed, entry time,
axle offsets and their standard deviations, to be weighed window by window as vehicles found
by road detectors are.

Memory is bounded by the block, not the record: each block owns ``BLOCK`` seconds and is read
with the longest crossing (the bridge plus the traffic's longest vehicle at the slowest speed
searched) after it and before it, so that a vehicle entering in the block is whole in what is
read; a vehicle belongs to the block its entry time falls in, and is found there only.

On a deck (``[bridge.deck]``) the axles are found in each detecting section's total over its
girders, read by the deck's equivalent beam
(:func:`movingforce.identification.deck_axles.deck_sections`); each vehicle comes back with
its direction and no lane, which ``process`` then finds from the response
(:mod:`movingforce.field.lane_assignment`).
"""

from __future__ import annotations

import numpy as np

from ..errors import RecordError
from ..identification.axle_finding import AXLE_RULES, detected_vehicles, find_vehicles
from ..identification.deck_axles import detecting_channels
from ..model.vehicles import DetectedVehicle
from ..scenario import Scenario

#: Seconds of record each block owns (the longest crossing is read on either side of it).
BLOCK = 120.0


def _detecting(scenario: Scenario) -> list[int]:
    return scenario.axle_detection.channels(scenario.sensors.names)


def crossing_time(scenario: Scenario) -> float:
    """Seconds the longest vehicle of the site's traffic takes to cross at the slowest speed
    searched: the overlap of consecutive blocks."""
    rules = AXLE_RULES[scenario.traffic.kind]
    return (scenario.bridge.span + rules.max_length) / scenario.axle_detection.min_speed


def _find(scenario: Scenario, time, detecting) -> list[DetectedVehicle]:
    """Vehicles in ``detecting`` (N, d): the detecting channels only, SI units."""
    detection = scenario.axle_detection
    channels = _detecting(scenario)
    # on a deck the sections' totals, on the equivalent beam
    bridge, detecting, quantities, positions, distances = detecting_channels(
        scenario, channels, detecting)
    fits = find_vehicles(bridge, time, detecting, quantities, positions, distances,
                         directions=scenario.traffic.directions,
                         speeds=(detection.min_speed, detection.max_speed),
                         static_correction=scenario.static_correction,
                         min_axle_load=scenario.traffic.min_axle_weight,
                         traffic=scenario.traffic.kind)
    return detected_vehicles(fits, scenario.bridge.span)


def find_in_record(scenario: Scenario, time, values) -> list[DetectedVehicle]:
    """Every vehicle in ``values`` (N, l: all the scenario's sensors, SI units) on ``time``
    (s, uniform) from the channels ``[axle_detection] sensors`` names, in the directions
    ``[traffic] directions`` allows, at speeds within its ``min_speed``..``max_speed``."""
    return _find(scenario, np.asarray(time), np.asarray(values)[:, _detecting(scenario)])


def find_in_stream(stream, progress=None, block: float | None = None
                   ) -> tuple[list[DetectedVehicle], float, float]:
    """(vehicles, first time, last time) of a record stream (field.process.RecordStream),
    read in blocks of ``block`` seconds (see the module docstring); vehicles in entry order,
    indexed from 0."""
    from tqdm.auto import tqdm

    scenario = stream.scenario
    block = BLOCK if block is None else float(block)
    channels = _detecting(scenario)
    margin = crossing_time(scenario)
    held_time, held_values = [], []  # chunks of the detecting channels still needed
    found: list[DetectedVehicle] = []
    first = last = owned = None

    def search(until):
        """The vehicles entering in [owned, until) from what is held."""
        time, values = np.concatenate(held_time), np.concatenate(held_values)
        if time.size >= 16:
            found.extend(v for v in _find(scenario, time, values)
                         if owned <= v.entry_time < until)

    for time, chunk, _ in tqdm(stream.chunks(), desc="finding vehicles", unit="chunk",
                               disable=not progress, leave=False):
        if not time.size:
            continue
        if first is None:
            first = owned = float(time[0])
        last = float(time[-1])
        held_time.append(time)
        held_values.append(np.asarray(chunk)[:, channels])
        while last - owned >= block + margin:  # the block and a crossing after it are in
            search(owned + block)
            owned += block
            keep = [i for i, t in enumerate(held_time) if t[-1] >= owned - margin]
            held_time = [held_time[i] for i in keep]
            held_values = [held_values[i] for i in keep]
    if first is None:
        raise RecordError(f"'{stream.path}' has a header but no samples")
    search(np.inf)
    found.sort(key=lambda v: v.entry_time)
    for index, vehicle in enumerate(found):
        vehicle.index = index
    return found, first, last
