"""Windows of bounded length over the vehicles of a record: which stretch of record is
identified at once, with which vehicles as unknowns, and which vehicles each reports.

A chain of vehicles sharing the span (congested traffic) would make one problem whose memory
grows with the square of its unknowns (the smoother's covariances); :func:`windows` cuts it
into a moving horizon of overlapping windows instead. Both ``process`` (vehicles found in a
field record) and :func:`movingforce.identify` (a scenario with many vehicles) use it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..model.deck import carrying
from ..model.vehicles import DetectedVehicle
from ..scenario import DEFAULT_TRACK_WIDTH, VehicleSpec

#: record kept before a window's first entry and after its last exit, s
WINDOW_BEFORE, WINDOW_AFTER = 0.3, 0.1
#: a previous vehicle that left less than this before a window leaves the bridge ringing, s
SETTLE_TIME = 3.0


@dataclass
class Window:
    """A stretch of record [start, end] (s) identified at once.

    ``vehicles``: every vehicle on the span in it, in entry order; one only partly inside is
    an unknown too, with the axles it has on the span in the window (a copy of its
    :class:`DetectedVehicle`, entry time and offsets from its first such axle). ``report``:
    the vehicles reported from this window (their whole crossing, with margins, lies in it;
    default: all of ``vehicles``). ``at_rest``: the bridge is at rest at ``start`` (else its
    modal state there is estimated). Times in s.
    """

    vehicles: list[DetectedVehicle]
    start: float
    end: float
    at_rest: bool
    report: list[DetectedVehicle] | None = None

    def __post_init__(self) -> None:
        if self.report is None:
            self.report = list(self.vehicles)


#: A window spans at most this many crossings (with margins) of the vehicle it starts with: a
#: moving horizon, so a window's memory and time are bounded however long a chain of vehicles
#: sharing the span is (the smoother's covariances are window samples x (2n + k)^2).
WINDOW_CROSSINGS = 3.0
#: Every axle in a window is on the span in it for at least this long, s (its load is seen).
MIN_COVER = 0.05
#: A crossing within this of the record's ends (s) counts as complete in it: the times of a
#: crossing's ends carry the rounding of entry + (span + offset) / speed.
COMPLETE_TOLERANCE = 1e-3


def axle_times(vehicle: DetectedVehicle, span: float) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) at which every axle of a vehicle enters and leaves the span, (k,) each."""
    entries = vehicle.entry_time + np.asarray(vehicle.axle_offsets, dtype=float) / vehicle.speed
    return entries, entries + span / vehicle.speed


class CrossingTimes:
    """When each vehicle of a record is on the span - from its first axle's entry to its
    last axle's exit (:func:`axle_times`) - held as arrays, so that the vehicles near a
    window are found by one comparison over all of them instead of a pass of Python calls
    (a day's record holds thousands of vehicles and every window asks: that pass was
    quadratic in the traffic). A vehicle whose kinematics change (refined in its window)
    is brought up to date with :meth:`update`; one without axles or entry time is never
    near."""

    def __init__(self, vehicles: list[DetectedVehicle], span: float):
        self.vehicles = list(vehicles)
        self.span = float(span)
        self._position = {id(v): i for i, v in enumerate(self.vehicles)}
        self.starts = np.full(len(self.vehicles), np.nan)  # s
        self.ends = np.full(len(self.vehicles), np.nan)
        self.update(self.vehicles)

    def update(self, vehicles) -> None:
        """Take the current kinematics of these vehicles (others are ignored)."""
        for vehicle in vehicles:
            i = self._position.get(id(vehicle))
            if i is None:
                continue
            if vehicle.axles and np.isfinite(vehicle.entry_time):
                entries, exits = axle_times(vehicle, self.span)
                self.starts[i], self.ends[i] = entries.min(), exits.max()
            else:
                self.starts[i] = self.ends[i] = np.nan

    def near(self, start: float, end: float) -> list[DetectedVehicle]:
        """The vehicles (in their order) with an axle on the span at some time in
        [start, end] s."""
        index = np.flatnonzero((self.ends >= start) & (self.starts <= end))
        return [self.vehicles[i] for i in index]


def axles_inside(vehicle: DetectedVehicle, span: float, start: float,
            end: float) -> DetectedVehicle | None:
    """The vehicle with only its axles on the span for MIN_COVER or more in [start, end]
    (itself when that is all of them; None when none is)."""
    entries, exits = axle_times(vehicle, span)
    kept = np.flatnonzero(np.minimum(exits, end) - np.maximum(entries, start) >= MIN_COVER)
    if kept.size == vehicle.axles:
        return vehicle
    if not kept.size:
        return None
    offsets = np.asarray(vehicle.axle_offsets, dtype=float)[kept]
    stds = np.asarray(vehicle.offsets_std, dtype=float)
    return replace(vehicle, axle_offsets=tuple(offsets - offsets[0]),
                   offsets_std=tuple(stds[kept]) if stds.size == vehicle.axles else (),
                   entry_time=float(entries[kept[0]]))


def windows(vehicles: list[DetectedVehicle], span: float, record_start: float,
            record_end: float) -> list[Window]:
    """Windows of bounded length over the usable vehicles; each vehicle reported from one.

    Vehicles whose crossings overlap are identified together, but a chain of them (congested
    traffic) is cut into windows of at most ``WINDOW_CROSSINGS`` crossings, a moving horizon
    with overlap: a window starts ``WINDOW_BEFORE`` before the entry of the first vehicle not
    yet reported, reports every vehicle not yet reported whose crossing (plus
    ``WINDOW_AFTER``) ends within the horizon, and holds as unknowns every vehicle on the span
    in it (see :class:`Window`). Its edges are moved out so that no axle is on the span for
    less than ``MIN_COVER`` in it. The bridge is at rest at a window's start when no vehicle
    left it less than ``SETTLE_TIME`` before its first entry. A vehicle whose crossing is not
    complete in the record is flagged and not reported (it stays an unknown of its windows).
    A chain that fits in one horizon is one window, as isolated vehicles are.

    Parameters
    ----------
    vehicles : list of DetectedVehicle
        The vehicles found (only the usable ones are windowed).
    span : float
        Length of the bridge, m.
    record_start, record_end : float
        First and last sample time of the record, s (-inf, inf: no limit).

    Returns
    -------
    list of Window
        Sorted by start.
    """
    usable = sorted((v for v in vehicles if v.usable), key=lambda v: v.entry_time)
    if not usable:
        return []
    times = [axle_times(v, span) for v in usable]
    entries = np.array([t[0][0] for t in times])
    exits = np.array([t[1][-1] for t in times])
    axle_in = np.concatenate([t[0] for t in times])
    axle_out = np.concatenate([t[1] for t in times])
    tolerance = COMPLETE_TOLERANCE
    complete = (entries >= record_start - tolerance) & (exits <= record_end + tolerance)
    for vehicle, whole in zip(usable, complete, strict=True):
        if not whole:
            vehicle.problems.append("crossing not complete in the record")
    out: list[Window] = []
    # the vehicles not reported yet, as an array: a day's record holds thousands, and a pass
    # of Python over them per window would be quadratic in the traffic
    todo = np.flatnonzero(complete)
    while todo.size:
        first = int(todo[0])
        start = entries[first] - WINDOW_BEFORE
        horizon = start + WINDOW_CROSSINGS * (exits[first] - entries[first]
                                              + WINDOW_BEFORE + WINDOW_AFTER)
        report = todo[exits[todo] + WINDOW_AFTER <= horizon].tolist() or [first]
        reported = set(report)
        end = float(exits[report].max()) + WINDOW_AFTER
        while True:  # an axle leaving just after the start: start before it
            leaving = axle_out[(axle_out > start) & (axle_out < start + MIN_COVER)]
            if not leaving.size:
                break
            start = float(leaving.min()) - MIN_COVER
        while True:  # an axle arriving just before the end: end after it
            arriving = axle_in[(axle_in < end) & (axle_in > end - MIN_COVER)]
            if not arriving.size:
                break
            end = float(arriving.max()) + MIN_COVER
        start, end = max(start, record_start), min(end, record_end)
        members = []
        for i in np.flatnonzero((entries < end) & (exits > start)):
            member = usable[i] if i in reported else axles_inside(usable[i], span, start, end)
            if member is not None:
                members.append(member)
        before = exits[entries < entries[first]]
        at_rest = not before.size or entries[first] - before.max() > SETTLE_TIME
        out.append(Window(members, start, end, bool(at_rest), [usable[i] for i in report]))
        todo = todo[~np.isin(todo, report)]
    return out


def with_detected(scenario, vehicles, provisional: bool = False):
    """The scenario with ``vehicles`` (DetectedVehicle) as its vehicles, each on its wheel
    lines on a deck (the bridge as they see it, :func:`~movingforce.model.deck.carrying`).

    A vehicle not placed yet (no wheel lines) stays so - the deck then refuses to weigh it in
    a lane it may not have driven - unless ``provisional``: then it drives the centre of its
    lane, or of the first lane running its direction (for what needs the vehicles roughly
    where they are, such as the baseline under a crossing, before their lanes are found).
    """
    span = scenario.bridge.span
    lanes = getattr(scenario.bridge, "lanes", ())
    specs = []
    for vehicle in vehicles:
        lines = vehicle.wheel_lines
        if lines is None and provisional and lanes:
            lane = next((x for x in lanes if x.name == vehicle.lane), None) or next(
                (x for x in lanes if x.direction == vehicle.direction), lanes[0])
            half = 0.5 * DEFAULT_TRACK_WIDTH
            lines = (lane.centre - half, lane.centre + half)
        specs.append(VehicleSpec(vehicle.layout(span), lane=vehicle.lane, wheel_lines=lines))
    specs = tuple(specs)
    return scenario.with_changes(vehicles=specs, bridge=carrying(scenario.bridge, specs))
