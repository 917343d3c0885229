"""Vehicles found by two axle detectors on the road (their signals: model.detectors).

Two detectors at known positions p1 < p2 (paper section 9) give every vehicle's direction
(the detector it reaches first: p1 for left to right, p2 for right to left), its speed (their
distance over the time between matching hits), its axle spacings (speed times the time between
axles at one detector) and the time its first axle is over the support it enters over (the
left one, or the right end).

Detection is robust to noise (threshold at many robust standard deviations), baseline drift
(a running block median is removed) and double hits (peaks closer than a tyre bounce merge);
hit times are pulse centroids, with sub-sample precision and a standard deviation propagated
from the noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.measure import robust_sigma
from ..model.vehicles import DIRECTIONS, DetectedVehicle

#: Peaks closer than this distance (m) at the fastest plausible speed are one hit.
DOUBLE_HIT_DISTANCE = 1.0
#: Detection threshold, in robust standard deviations of the detrended signal.
THRESHOLD_SIGMAS = 8.0
#: Length (s) of the blocks whose medians form the baseline.
BASELINE_BLOCK = 0.1


# --- detection ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Hits:
    """Axle hits at one detector: times (s), their standard deviations (s), peak heights."""

    times: np.ndarray
    stds: np.ndarray
    heights: np.ndarray


def baseline(values: np.ndarray, rate: float) -> np.ndarray:
    """Running baseline: medians of short blocks, interpolated (pulses are short and rare)."""
    block = max(3, int(round(BASELINE_BLOCK * rate)))
    count = max(1, values.size // block)
    usable = values[: count * block].reshape(count, block)
    centres = (np.arange(count) + 0.5) * block
    return np.interp(np.arange(values.size), centres, np.median(usable, axis=1))


def detect_hits(time: np.ndarray, values: np.ndarray, max_speed: float) -> Hits:
    """Find axle hits in one detector signal (see the module docstring)."""
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    if time.size < 8:
        return Hits(np.zeros(0), np.zeros(0), np.zeros(0))
    rate = (time.size - 1) / (time[-1] - time[0])
    detrended = values - baseline(values, rate)
    sigma = robust_sigma(detrended, axis=None)
    sigma = max(sigma, 1e-12 * max(np.abs(detrended).max(), 1e-300))
    distance = max(1, int(DOUBLE_HIT_DISTANCE / max_speed * rate))
    from scipy import signal as sp_signal  # it pulls in scipy.stats: only where detectors are

    peaks, properties = sp_signal.find_peaks(detrended, height=THRESHOLD_SIGMAS * sigma,
                                             distance=distance)
    times, stds, heights = [], [], []
    for peak, height in zip(peaks, properties["peak_heights"], strict=True):
        level = 0.25 * height
        left, right = peak, peak
        while left > 0 and detrended[left - 1] > level:
            left -= 1
        while right < detrended.size - 1 and detrended[right + 1] > level:
            right += 1
        window = slice(left, right + 1)
        weights = detrended[window]
        centroid = float(np.sum(time[window] * weights) / np.sum(weights))
        # white noise of deviation sigma on every sample moves the centroid by this much
        spread = np.sqrt(np.sum((time[window] - centroid) ** 2)) * sigma / np.sum(weights)
        resolution = 1.0 / (rate * np.sqrt(12.0))
        times.append(centroid)
        stds.append(float(np.hypot(spread, 0.1 * resolution)))
        heights.append(float(height))
    return Hits(np.array(times), np.array(stds), np.array(heights))


def _vehicle_from_pairs(index, pairs, lead, trail, axle_sensors, direction=DIRECTIONS[0],
                        bridge_length=None) -> DetectedVehicle:
    """Speed, spacings, entry time (and deviations) from matched hit pairs of one vehicle.

    ``lead`` holds the hits of the detector the vehicle reaches first (the first detector
    left to right, the second right to left), ``trail`` the other's; each pair indexes
    both. The entry time is over the support it enters over: the left one left to right,
    the right end (``bridge_length``, m, needed) right to left.
    """
    t1, s1 = lead.times[[p[0] for p in pairs]], lead.stds[[p[0] for p in pairs]]
    t2, s2 = trail.times[[p[1] for p in pairs]], trail.stds[[p[1] for p in pairs]]
    distance = axle_sensors.spacing
    transit = t2 - t1
    transit_std = np.hypot(s1, s2)
    # weighted mean of the axles' speeds (inverse variance of their transit times)
    w = 1.0 / transit_std**2
    mean_transit = float(np.sum(w * transit) / np.sum(w))
    mean_transit_std = float(1.0 / np.sqrt(np.sum(w)))
    spread = float(np.std(transit, ddof=1) / np.sqrt(transit.size)) if transit.size > 1 else 0.0
    transit_std_total = max(mean_transit_std, spread)
    speed = distance / mean_transit
    speed_std = speed * transit_std_total / mean_transit
    # offsets: speed x time behind the first axle, averaged over the two detectors
    lag = 0.5 * ((t1 - t1[0]) + (t2 - t2[0]))
    lag_std = 0.5 * np.sqrt(s1**2 + s1[0] ** 2 + s2**2 + s2[0] ** 2)
    offsets = speed * lag
    offsets_std = np.sqrt((speed * lag_std) ** 2 + (lag * speed_std) ** 2)
    offsets_std[0] = 0.0
    problems = []
    if direction == DIRECTIONS[0]:
        # the detectors' distances past the entry support, in the order they are reached
        reached = axle_sensors.positions
    elif bridge_length is not None:
        reached = (bridge_length - axle_sensors.positions[1],
                   bridge_length - axle_sensors.positions[0])
    else:
        reached = (np.nan, np.nan)
        problems.append("travelling right to left: its entry time needs the bridge's length")
    entries = 0.5 * ((t1[0] - reached[0] / speed) + (t2[0] - reached[1] / speed))
    mean_position = 0.5 * sum(reached)
    entry_std = float(np.hypot(0.5 * np.hypot(s1[0], s2[0]),
                               abs(mean_position) / speed**2 * speed_std))
    vehicle = DetectedVehicle(index, float(speed), float(speed_std), tuple(map(float, offsets)),
                              tuple(map(float, offsets_std)), float(entries), entry_std,
                              float(t1[0]), problems, direction)
    if transit.size > 1 and np.std(transit) > 5 * np.sqrt(np.mean(transit_std**2)) + \
            0.02 * mean_transit:
        vehicle.problems.append(
            "axles crossed the detectors at different speeds (a missed or extra hit?)")
    if not axle_sensors.min_speed <= speed <= axle_sensors.max_speed:
        vehicle.problems.append(
            f"implausible speed {speed:.3g} m/s (plausible {axle_sensors.min_speed:g}-"
            f"{axle_sensors.max_speed:g} m/s)")
    return vehicle


def _lags(starts, ends, shortest: float, longest: float) -> list[float]:
    """Lag from each hit time in ``starts`` to the next time in ``ends`` at least half the
    shortest transit later and at most the longest (s); hits with none are left out."""
    lags = []
    for t in starts:
        later = ends[(ends >= t + 0.5 * shortest) & (ends <= t + longest)]
        if later.size:
            lags.append(later[0] - t)
    return lags


def _typical_transit(first: Hits, second: Hits, shortest: float, longest: float) -> float:
    """Median lag (s) from a hit at either detector to the next hit at the other.

    Both ways: a vehicle's axles each give the true transit from the detector they reach
    first, and the other way round at most one lag fewer, between different axles (where
    the axles are farther apart than the detectors, the hits interleave); one way only, a
    right-to-left vehicle would read one such lag alone (a 96 m/s transit for 15 m/s)."""
    lags = (_lags(first.times, second.times, shortest, longest)
            + _lags(second.times, first.times, shortest, longest))
    return float(np.median(lags)) if lags else longest


def _quiet(axle_sensors, transit: float) -> float:
    """The gap (s) that ends an event: a vehicle's longest gap at half the typical speed (the
    detectors' distance over the typical ``transit``, s)."""
    typical_speed = axle_sensors.spacing / transit
    return max(axle_sensors.max_axle_spacing, axle_sensors.spacing) / (0.5 * typical_speed)


def _events(first: Hits, second: Hits, quiet: float) -> list[list[tuple]]:
    """Hits of both detectors, (time, detector 0/1, index), in time order, cut into events
    where the next hit comes more than ``quiet`` s after the last."""
    labelled = sorted([(t, 0, i) for i, t in enumerate(first.times)]
                      + [(t, 1, i) for i, t in enumerate(second.times)])
    events, current = [], []
    for hit in labelled:
        if current and hit[0] - current[-1][0] > quiet:
            events.append(current)
            current = []
        current.append(hit)
    if current:
        events.append(current)
    return events


def _split_mixed(events, first: Hits, second: Hits) -> list[list[tuple]]:
    """Events whose pairs run both ways (as many hits at both detectors, some axles reaching
    the first one first, some the second) cut where vehicles in opposite directions follow
    each other: swept in time order, a hit opens an axle at the detector its vehicle reaches
    first and closes one at the other; a hit that finds nothing open to close starts a
    vehicle the other way."""
    out = []
    for event in events:
        ones = [i for _, d, i in event if d == 0]
        twos = [i for _, d, i in event if d == 1]
        orders = {bool(second.times[j] < first.times[i])
                  for i, j in zip(ones, twos, strict=True)} if len(ones) == len(twos) else ()
        if len(orders) < 2:
            out.append(event)
            continue
        current, lead, open_ = [], None, 0
        for hit in event:
            if lead is None or (open_ == 0 and hit[1] != lead):
                if current:
                    out.append(current)
                current, lead, open_ = [], hit[1], 0
            current.append(hit)
            open_ += 1 if hit[1] == lead else -1
        out.append(current)
    return out


def _leftward(event, first: Hits, second: Hits) -> bool:
    """True when every axle of an event reached the second detector first (as many hits at
    both, the i-th of one paired with the i-th of the other): a vehicle right to left."""
    ones = [i for _, d, i in event if d == 0]
    twos = [i for _, d, i in event if d == 1]
    return (len(ones) == len(twos) and bool(ones)
            and all(second.times[j] < first.times[i] for i, j in zip(ones, twos, strict=True)))


def find_vehicles(first: Hits, second: Hits, axle_sensors,
                  bridge_length: float | None = None) -> list[DetectedVehicle]:
    """Group the two detectors' hits into vehicles, each with its direction of travel.

    Hits of both detectors are swept in time order into events, an event ending where the next
    hit comes later than a vehicle's longest gap at half the typical speed. Inside an event the
    i-th hit of the first detector pairs with the i-th of the second; when every pair reached
    the second detector (the larger position) first the event travels right to left, else
    left to right (an event with pairs both ways is first cut where vehicles in opposite
    directions follow each other, :func:`_split_mixed`). The pairs split into vehicles where
    the distance between axles (speed x time) exceeds ``max_axle_spacing`` or the speed
    changes by more than 3% (and five standard deviations). The typical speed is the median
    transit from the first detector to the second; when some events travel right to left it
    is taken again from each event's own direction and the events are cut again. An event
    whose detectors disagree (a hit seen by one only) is reported as a vehicle with that
    problem: nothing is silently dropped.

    ``bridge_length`` (m, the bridge's total length) places the entry time of a vehicle
    travelling right to left (over the right end); without it such a vehicle is reported
    with that problem.
    """
    distance = axle_sensors.spacing
    shortest = distance / axle_sensors.max_speed
    longest = distance / axle_sensors.min_speed
    transit = _typical_transit(first, second, shortest, longest)
    events = _split_mixed(_events(first, second, _quiet(axle_sensors, transit)), first, second)
    if any(_leftward(event, first, second) for event in events):
        # right_to_left vehicles: their transits run from the second detector to the first
        lags = []
        for event in events:
            leftward = _leftward(event, first, second)
            lead, trail = (second, first) if leftward else (first, second)
            starts = lead.times[[i for _, d, i in event if d == (1 if leftward else 0)]]
            lags += _lags(starts, trail.times, shortest, longest)
        if lags:
            events = _split_mixed(_events(first, second,
                                          _quiet(axle_sensors, float(np.median(lags)))),
                                  first, second)
    vehicles: list[DetectedVehicle] = []
    for event in events:
        ones = [i for _, d, i in event if d == 0]
        twos = [i for _, d, i in event if d == 1]
        start = event[0][0]
        if len(ones) != len(twos) or not ones:
            # which way it went cannot be told from unpaired hits
            vehicle = DetectedVehicle(len(vehicles), first_hit=float(start), direction=None)
            vehicle.problems.append(
                f"vehicle near {start:.3f} s seen by one detector only for some axles "
                f"({len(ones)} hits at {axle_sensors.names[0]}, {len(twos)} at "
                f"{axle_sensors.names[1]})")
            vehicles.append(vehicle)
            continue
        if _leftward(event, first, second):
            direction, lead, trail = DIRECTIONS[1], second, first
            pairs = list(zip(twos, ones, strict=True))
        else:
            direction, lead, trail = DIRECTIONS[0], first, second
            pairs = list(zip(ones, twos, strict=True))

        def pair_speed(pair, lead=lead, trail=trail):
            transit = max(trail.times[pair[1]] - lead.times[pair[0]], 1e-9)
            spread = np.hypot(lead.stds[pair[0]], trail.stds[pair[1]]) / transit
            return distance / transit, spread

        group = [pairs[0]]
        for pair in pairs[1:]:
            speed, spread = pair_speed(pair)
            group_speed = np.mean([pair_speed(p)[0] for p in group])
            gap = (lead.times[pair[0]] - lead.times[group[-1][0]]) * speed
            # axles of one vehicle share its speed; a vehicle close behind rarely does
            other_speed = abs(speed / group_speed - 1) > max(0.03, 5 * spread)
            if gap > axle_sensors.max_axle_spacing or other_speed:
                vehicles.append(_vehicle_from_pairs(len(vehicles), group, lead, trail,
                                                    axle_sensors, direction, bridge_length))
                group = []
            group.append(pair)
        vehicles.append(_vehicle_from_pairs(len(vehicles), group, lead, trail, axle_sensors,
                                            direction, bridge_length))
    vehicles.sort(key=lambda v: v.first_hit)
    for index, vehicle in enumerate(vehicles):
        vehicle.index = index
    return vehicles
