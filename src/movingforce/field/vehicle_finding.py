"""Vehicles of a field record found from the bridge's own gauges (``[axle_detection]``).

The record's detecting channels are read whole (chunk by chunk from the stream) and handed to
:func:`movingforce.identification.axle_finding.find_vehicles`; each vehicle comes back as a
:class:`~movingforce.model.vehicles.DetectedVehicle` with its direction, speed, entry time,
axle offsets and their standard deviations, to be weighed window by window as vehicles found
by road detectors are.
"""

from __future__ import annotations

import numpy as np

from ..errors import RecordError
from ..identification.axle_finding import detected_vehicles, find_vehicles
from ..model.vehicles import DetectedVehicle
from ..scenario import Scenario


def find_in_record(scenario: Scenario, time, values) -> list[DetectedVehicle]:
    """Every vehicle in ``values`` (N, l: all the scenario's sensors, SI units) on ``time``
    (s, uniform) from the channels ``[axle_detection] sensors`` names, in the directions
    ``[traffic] directions`` allows, at speeds within its ``min_speed``..``max_speed``."""
    detection = scenario.axle_detection
    channels = detection.channels(scenario.sensors.names)
    sensors = scenario.sensors
    distances = (None if sensors.neutral_axis_distances is None else
                 tuple(sensors.neutral_axis_distances[c] for c in channels))
    fits = find_vehicles(scenario.bridge, time, np.asarray(values)[:, channels],
                         [sensors.quantities[c] for c in channels],
                         [sensors.positions[c] for c in channels], distances,
                         directions=scenario.traffic.directions,
                         speeds=(detection.min_speed, detection.max_speed),
                         static_correction=scenario.static_correction,
                         min_axle_load=scenario.traffic.min_axle_weight,
                         traffic=scenario.traffic.kind)
    return detected_vehicles(fits, scenario.bridge.span)


def find_in_stream(stream, progress=None) -> tuple[list[DetectedVehicle], float, float]:
    """(vehicles, first time, last time) of a record stream (field.process.RecordStream)."""
    from tqdm.auto import tqdm

    times, values = [], []
    for time, chunk, _ in tqdm(stream.chunks(), desc="finding vehicles", unit="chunk",
                               disable=not progress, leave=False):
        times.append(time)
        values.append(chunk)
    if not times:
        raise RecordError(f"'{stream.path}' has a header but no samples")
    time, values = np.concatenate(times), np.concatenate(values)
    return find_in_record(stream.scenario, time, values), float(time[0]), float(time[-1])
