"""Field records: every vehicle of a long record, found, identified and reported one by one.

Two streaming passes over a record (CSV, Parquet or HDF5, see recordio), so memory is bounded
by a chunk plus one window, whatever the record's length and however many vehicles chain on
the span:

1. find the vehicles: from the axle detectors (direction of travel, speed, axle spacings, entry
   time and their uncertainties, see axle_detection) or, without detectors, from the bridge
   response alone by a matched filter with the scenario's vehicle (its speed, axle offsets and
   direction);
2. cut the record into windows (:func:`windows`): vehicles sharing the span are identified
   together, a chain of them in overlapping windows of at most ``WINDOW_CROSSINGS``
   crossings, each vehicle reported from the window holding its whole crossing.

The record is conditioned on the way (signal_conditioning, the scenario's ``[record]``
keys): irregular time steps are resampled as it streams, gaps longer than
``max_gap_intervals`` cut it into spans processed separately, and every window is freed of
its gauges' offsets, drift and ``notch`` lines with 3 s of record around it.

One row per vehicle: direction (on a deck its lane and transverse offset too,
:mod:`movingforce.field.lane_assignment`), entry time (over the support it enters over), speed,
axles, spacings, axle weights, gross weight, the largest dynamic factor (identified force over
identified static weight), a verdict column (one word of quality.quality_label: good, fair,
poor, suspect, implausible; "failed" for a vehicle not identified) and a quality column (the
rebuilt-response residual, the checks' findings - gauges left out, gain outliers, implausible
weights - and every problem found; a vehicle that cannot be identified keeps its row with the
reason), and the offsets and drifts removed from its gauges.

Many records are sorted by time and consecutive files joined: each record is processed with
the edges of its neighbours (:class:`RecordJob`), so records are independent jobs, run in
parallel by :mod:`movingforce.field.engine` and resumed from their journal beside the output
(:class:`RecordJournal`).
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import os
import re
import shutil
import tempfile
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import MovingForceError, MovingForceWarning, RecordError, ScenarioError
from ..formats.extensions import OUTPUT_EXTENSIONS, check_extension
from ..formats.files import write_forces, write_rows
from ..formats.frames import rows_frame
from ..formats.journal import append_journal, read_journal
from ..formats.outputs import write_text
from ..identification import DEFAULT_GROUP_SPACING, DEFAULT_METHOD, get_method, identify
from ..identification.quality import findings, quality_label
from ..identification.signal_conditioning import (
    StreamResampler,
    condition_record,
    gap_message,
    line_warning,
    sampling_steps,
)
from ..identification.windows import (
    SETTLE_TIME,
    WINDOW_AFTER,
    WINDOW_BEFORE,
    CrossingTimes,
    Window,
    axle_times,
    axles_inside,
    windows,
    with_detected,
)
from ..model.deck import DeckView
from ..model.measure import Record
from ..model.vehicles import DetectedVehicle
from ..scenario import Scenario
from .axle_detection import Hits, detect_hits
from .lane_assignment import place_in_lanes, vehicles_of_pairs

CHUNK_SAMPLES = 60_000


def _disable(progress):
    """tqdm's disable: None shows a bar only on a terminal."""
    return None if progress is None else not progress

OVERLAP = 4.0  # s of record shared by consecutive chunks when searching for vehicles

VEHICLE_COLUMNS = ("record", "vehicle", "direction", "lane", "transverse_offset",
                   "transverse_offset_std", "entry_time", "entry_time_std", "speed",
                   "speed_std",
                   "axles", "axle_spacings", "axle_spacings_std", "axle_weights",
                   "axle_weights_std", "axle_groups", "group_weights", "gross_weight",
                   "max_dynamic_factor", "verdict", "quality", "offsets", "drifts")


LIST_COLUMNS = ("axle_spacings", "axle_spacings_std", "axle_weights", "axle_weights_std",
                "axle_groups", "group_weights", "offsets", "drifts")
"""The columns of ``VEHICLE_COLUMNS`` that hold lists (JSON arrays in a CSV cell)."""


class VehicleTable(list):
    """The rows :func:`process` returns: a list of dicts (``VEHICLE_COLUMNS``), one per
    vehicle, with :meth:`to_dataframe`."""

    def to_dataframe(self):
        """The rows as a pandas DataFrame, ``VEHICLE_COLUMNS`` in order, lists (weights N,
        spacings m, groups of axle numbers from 1) as Python lists in their cells."""
        return rows_frame(self, VEHICLE_COLUMNS, "VehicleTable.to_dataframe()")


@dataclass(frozen=True)
class Piece:
    """Rows [start, stop) of one record file (``stop`` None: to the end of the file)."""

    path: Path
    start: int = 0
    stop: int | None = None


class RecordStream:
    """Reads a record chunk by chunk: time, sensor values and axle-detector signals.

    ``source`` is one record file (CSV, Parquet or HDF5, see :mod:`movingforce.formats.recordio`) or
    consecutive :class:`Piece` s of several, read as one record. Time is float seconds; for
    ISO 8601 timestamps, seconds from ``clock`` (default: the first file's first sample).
    Chunks hold exactly ``chunk_samples`` samples (the last one fewer) whatever the format, so
    the result does not depend on it. Sensor values are multiplied by ``sensors.scale``.
    """

    def __init__(self, source, scenario: Scenario, chunk_samples: int = CHUNK_SAMPLES,
                 clock=None, span: tuple[float, float] | None = None):
        from ..formats.recordio import RecordFile

        if isinstance(source, str | os.PathLike):
            source = [Piece(Path(source))]
        self.pieces = list(source)
        self.scenario = scenario
        self.chunk_samples = chunk_samples
        required = [(scenario.sensors.names, "a sensor of the scenario"),
                    *_detector_columns(scenario)]
        self.files = [RecordFile(piece.path, required) for piece in self.pieces]
        self.path = self.pieces[0].path
        self.clock = self.files[0].clock() if clock is None else clock
        self.names = list(scenario.sensors.names)
        self.axle_names = [name for pair in scenario.detector_pairs for name in pair.names]
        from ..formats.recordio import scale_of

        self.scale = scale_of(scenario.sensors)
        self.interval = None
        self.samples = 0
        self.resampler = None  # irregular steps onto the uniform grid (signal_conditioning)
        self.span = span  # [from, to) s: the samples read (a piece between gaps), or None

    def chunks(self):
        """Yield (time (n,) s, values (n, l), axle signals (n, 2 per pair) or None) chunk by
        chunk."""
        previous = None
        held, count = [], 0
        sensors = len(self.names)
        for file, piece in zip(self.files, self.pieces, strict=True):
            row = piece.start
            for raw, table in file.read(self.names + self.axle_names, piece.start, piece.stop,
                                        self.chunk_samples):
                time = file.seconds(raw, self.clock)
                if self.span is not None:
                    if time.size and time[0] >= self.span[1]:
                        break
                    inside = (time >= self.span[0]) & (time < self.span[1])
                    row += int(np.argmax(inside)) if inside.any() else time.size
                    time, table = time[inside], table[inside]
                    if not time.size:
                        continue
                if not np.all(np.isfinite(table)):
                    bad = int(np.argmax(~np.all(np.isfinite(table), axis=1)))
                    raise RecordError(f"{file.source}: NaN near sample {row + bad + 1}")
                self._check_time(time, previous, file, row)
                previous = time[-1]
                row += time.size
                self.samples += time.size
                time, table = self.resampler.feed(time, table)
                held.append((time, table))
                count += time.size
                while count >= self.chunk_samples:
                    time, table = _take(held, self.chunk_samples)
                    count -= self.chunk_samples
                    yield self._split(time, table, sensors)
        if self.resampler is not None:
            time, table = self.resampler.finish()
            held.append((time, table))
            count += time.size
        while count:
            take = min(count, self.chunk_samples)
            count -= take
            yield self._split(*_take(held, take), sensors)

    def _split(self, time, table, sensors):
        values = table[:, :sensors]
        if self.scale is not None:
            values = values * self.scale
        return time, values, (table[:, sensors:] if self.axle_names else None)

    def _when(self, seconds: float) -> str:
        if self.clock is not None:
            return self.clock.stamp(seconds, "us")
        return f"{seconds:.6g} s"

    def _check_time(self, time, previous, file, row: int):
        stitched = time if previous is None else np.concatenate([[previous], time])
        steps = np.diff(stitched)
        if steps.size == 0:
            return
        first = row - (previous is not None)  # the sample of stitched[0]
        if np.any(steps <= 0):
            bad = int(np.argmax(steps <= 0))
            raise RecordError(f"{file.source}: time goes backwards or repeats at sample "
                              f"{first + bad + 2} ({self._when(stitched[bad + 1])} after "
                              f"{self._when(stitched[bad])})")
        if self.interval is None:
            self.interval = sampling_steps(stitched)[0]
            self.resampler = StreamResampler(self.interval,
                                             self.scenario.record.max_gap_intervals,
                                             file.source)


#: A record (or piece) whose chunks take at most this many bytes is held after the first
#: pass (finding the vehicles) for the second (identifying them) instead of read again: a
#: logger's file of minutes to an hour at 1 kHz, whose second read was a seventh of each
#: vehicle's cost.
HOLD_BYTES = 128 * 2**20


class HeldStream:
    """A :class:`RecordStream` whose chunks are kept as its first pass reads them (up to
    HOLD_BYTES in all) for a second pass (:meth:`again`); a longer record, or a first pass
    that stopped early, is read again. Every other attribute is the stream's."""

    def __init__(self, stream: RecordStream):
        self.stream = stream
        self.held: list | None = []
        self.size = 0
        self.whole = False

    def __getattr__(self, name):
        return getattr(self.stream, name)

    def chunks(self):
        for chunk in self.stream.chunks():
            if self.held is not None:
                self.size += sum(part.nbytes for part in chunk if part is not None)
                if self.size <= HOLD_BYTES:
                    self.held.append(chunk)
                else:
                    self.held = None
            yield chunk
        self.whole = self.held is not None

    def again(self, reopen):
        """The chunks once more: those held, or those of ``reopen()``'s stream."""
        return iter(self.held) if self.whole else reopen().chunks()


def _take(held: list, count: int):
    """The first ``count`` samples of the held (time, table) blocks, removed from them."""
    times, tables, taken = [], [], 0
    while taken < count:
        time, table = held[0]
        need = count - taken
        if time.size <= need:
            held.pop(0)
        else:
            held[0] = (time[need:], table[need:])
            time, table = time[:need], table[:need]
        times.append(time)
        tables.append(table)
        taken += time.size
    if len(times) == 1:
        return times[0], tables[0]
    return np.concatenate(times), np.concatenate(tables)


# --- pass 1: the vehicles -----------------------------------------------------------------------

def _detector_columns(scenario: Scenario) -> list[tuple]:
    """The record columns of the scenario's axle detectors, for RecordFile's check."""
    return [(pair.names, "an axle detector of the scenario (axle_sensors.names)")
            for pair in scenario.detector_pairs]


def _stream_hits(stream: RecordStream, progress) -> tuple[list[Hits], float, float]:
    """Axle hits of every detector (two per pair, in the pairs' order) over the whole record,
    chunk by chunk with overlap.

    Each chunk is searched together with the last OVERLAP seconds of the one before; a hit is
    kept once, from the chunk in which it lies at least OVERLAP / 2 from the end.
    """
    from tqdm.auto import tqdm
    columns = 2 * len(stream.scenario.detector_pairs)
    found = tuple(tuple([] for _ in range(columns)) for _ in range(3))
    tail = None
    start = end = None
    searched_until = -np.inf
    max_speeds = [pair.max_speed for pair in stream.scenario.detector_pairs for _ in (0, 1)]

    def search(time, axles, until):
        for column in range(columns):
            hits = detect_hits(time, axles[:, column], max_speeds[column])
            mask = (hits.times >= searched_until) & (hits.times < until)
            for store, values in zip(found, (hits.times, hits.stds, hits.heights), strict=True):
                store[column].append(values[mask])

    for time, _, axles in tqdm(stream.chunks(), desc="finding vehicles", unit="chunk",
                               disable=_disable(progress), leave=False):
        start = time[0] if start is None else start
        end = time[-1]
        if tail is not None:
            time = np.concatenate([tail[0], time])
            axles = np.concatenate([tail[1], axles])
        until = time[-1] - OVERLAP / 2
        if until > searched_until:
            search(time, axles, until)
            searched_until = until
        keep = time >= time[-1] - OVERLAP
        tail = (time[keep], axles[keep])
    if start is None:
        raise RecordError(f"'{stream.path}' has a header but no samples")
    search(*tail, np.inf)  # the end of the record
    hits = [Hits(*(np.concatenate(store[column]) for store in found))
            for column in range(columns)]
    return hits, float(start), float(end)


def _crossing_template(scenario: Scenario, interval: float):
    """The matched filter of the scenario's first vehicle: (template, blind, weights).

    ``weights`` combine the gauges into one signal (signs that make each gauge's response to
    the vehicle positive, scaled by its peak); ``template`` is that combination of the
    responses to unit constant axle loads over one crossing at ``interval`` s; ``blind`` is
    the template less its straight-line fit (None without ``record.remove_offsets``), which
    correlates to zero with any offset plus linear drift.
    """
    from ..model.operator import MovingForceOperator

    layout = scenario.vehicles[0].layout
    duration = (scenario.bridge.span + layout.length) / layout.speed
    t = np.arange(0.0, duration + interval, interval)
    operator = MovingForceOperator(scenario.bridge, (replace(layout, entry_time=0.0),), t,
                                   scenario.sensors.quantities, scenario.sensors.positions,
                                   neutral_axis_distance=scenario.sensors.neutral_axis_distances)
    responses = operator(np.where(operator.on_span, 1.0, 0.0))
    signs = np.sign(responses.sum(axis=0))
    scale = np.abs(responses).max(axis=0)
    weights = signs / np.where(scale > 0, scale, 1.0)
    template = responses @ weights
    blind = None
    if scenario.record.remove_offsets:
        trend = np.vander(np.linspace(-1.0, 1.0, template.size), 2)
        blind = template - trend @ np.linalg.lstsq(trend, template, rcond=None)[0]
    return template, blind, weights


def _matched_filter(stream: RecordStream, progress) -> tuple[list[DetectedVehicle], float, float]:
    """Crossings of the scenario's vehicle found in the bridge response alone.

    The template is the response to unit constant axle loads of the scenario's first vehicle
    (its speed and offsets), summed over sensors with signs that make it positive; entry times
    are the peaks of the cross-correlation with the record, at least one crossing apart. With
    ``record.remove_offsets`` the peaks are weighed by the correlation with the template less
    its straight-line fit, which is blind to each gauge's zero offset and a linear drift (an
    offset moves no peak of the plain correlation; it only lifts them all).
    """
    from scipy import signal as sp_signal
    from tqdm.auto import tqdm

    scenario = stream.scenario
    layout = scenario.vehicles[0].layout
    peaks, heights = [], []
    tail = None
    start = end = None
    template = blind = None
    searched_until = -np.inf

    def search(time, combined, final):
        """Correlation peaks with entry times in [searched_until, a safe end of this chunk)."""
        nonlocal searched_until
        if combined.size < template.size:
            return searched_until
        correlation = sp_signal.correlate(combined, template, mode="valid")
        if blind is None:
            found, props = sp_signal.find_peaks(correlation, distance=separation, height=0.0)
        else:
            found, _ = sp_signal.find_peaks(correlation, distance=separation)
            strength = sp_signal.correlate(combined, blind, mode="valid")[found]
            found = found[strength > 0]
            props = {"peak_heights": strength[strength > 0]}
        until = np.inf if final else time[correlation.size - 1] - separation * stream.interval
        for index, height in zip(found, props["peak_heights"], strict=True):
            if searched_until <= time[index] < until:
                peaks.append(time[index])
                heights.append(height)
        searched_until = max(searched_until, until)
        return searched_until
    for time, values, _ in tqdm(stream.chunks(), desc="finding vehicles", unit="chunk",
                                disable=_disable(progress), leave=False):
        start = time[0] if start is None else start
        end = time[-1]
        if template is None:
            template, blind, weights = _crossing_template(
                scenario, stream.interval or (time[1] - time[0]))
            separation = max(1, int(0.8 * template.size))
        combined = values @ weights
        if tail is not None:
            time = np.concatenate([tail[0], time])
            combined = np.concatenate([tail[1], combined])
        else:  # zeros before the record: a crossing may start with it
            lead = template.size
            time = np.concatenate([time[0] - stream.interval * np.arange(lead, 0, -1), time])
            combined = np.concatenate([np.zeros(lead), combined])
        searched_until = search(time, combined, final=False)
        keep = time >= time[-1] - (2 * template.size + separation) * stream.interval
        tail = (time[keep], combined[keep])
    if start is None:
        raise RecordError(f"'{stream.path}' has a header but no samples")
    lag = template.size  # zeros after the record: a crossing may end with it
    search(np.concatenate([tail[0], tail[0][-1] + stream.interval * np.arange(1, lag + 1)]),
           np.concatenate([tail[1], np.zeros(lag)]), final=True)
    peaks, heights = np.array(peaks), np.array(heights)
    vehicles = []
    if heights.size:
        strong = heights >= 0.3 * heights.max()
        for index, entry in enumerate(np.unique(np.round(peaks[strong], 9))):
            vehicles.append(DetectedVehicle(
                index, float(layout.speed), 0.0, tuple(layout.axle_offsets),
                (0.0,) * layout.axles, float(entry), float(stream.interval or 0.0),
                float(entry), direction=layout.direction))
    return vehicles, float(start), float(end)


# --- pass 2: identification window by window ----------------------------------------------------

#: The misfit of an entry time at which no constant-load fit exists (any fit is below 1).
UNFIT = 1e6


def refine_entry_times(scenario: Scenario, window: Window, time, values) -> None:
    """Entry times found from the bridge response alone, refined to a fraction of a sample.

    Each vehicle's entry time is moved (within two samples) to where constant axle loads fit
    the window best (the static method's residual; golden-section search).
    """
    from scipy.optimize import minimize_scalar

    interval = float(time[1] - time[0])
    record = Record(time, values, scenario.sensors.names, scenario.sensors.quantity)

    def misfit(vehicle, entry):
        local = with_detected(scenario, [replace(v, entry_time=entry) if v is vehicle else v
                                         for v in window.vehicles])
        try:
            return identify(local, record, method="static", at_rest=window.at_rest,
                            condition=False).details["static_fit_residual"]
        except MovingForceError:
            return UNFIT  # finite: the bounded search interpolates between its samples

    for vehicle in window.vehicles:
        centre = vehicle.entry_time
        best = minimize_scalar(lambda shift, v=vehicle, c=centre: misfit(v, c + shift * interval),
                               bounds=(-2.0, 2.0), method="bounded", options={"xatol": 0.02})
        vehicle.entry_time = centre + float(best.x) * interval


def _identify_window(scenario: Scenario, window: Window, time, values, settings: dict):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MovingForceWarning)
        result = _identify_cut(scenario, window, time, values, settings)
    # the checks' findings go into the vehicles' quality column, not once more to stderr; a
    # window cuts the crossings of the vehicles only partly in it, by design
    said = {item["message"] for item in findings(result)}
    for warning in caught:
        text = str(warning.message)
        if text not in said and not text.startswith("the record covers"):
            warnings.warn_explicit(warning.message, warning.category, warning.filename,
                                   warning.lineno)
    return result


def _identify_cut(scenario: Scenario, window: Window, time, values, settings: dict):
    if scenario.axle_sensors is None:
        refine_entry_times(scenario, window, time, values)
    local = with_detected(scenario, window.vehicles)  # on a deck: in their lanes
    record = Record(time, values, scenario.sensors.names, scenario.sensors.quantity)
    options = dict(settings["options"])
    if "at_rest" in get_method(settings["method"]).option_names:
        options.setdefault("at_rest", window.at_rest)
    refine = settings.get("refine_kinematics", False)
    held = settings.get("held_levels")  # the record's noise levels, from its windows before
    if held is not None and not held and scenario.noise_levels is not None:
        # the first window holds the site's (calibrate's [identification]) unless it rejects them
        held.update(scenario.noise_levels.held(float(time[1] - time[0])))

    # vehicles found from their whole response have load groups for axles, which the
    # kinematics check's spacing probes would only call wrong: their speed is measured
    check = not all(vehicle.findings for vehicle in window.vehicles)

    def run(refine_kinematics):
        return identify(local, record, method=settings["method"], lowpass=settings["lowpass"],
                        group_spacing=settings["group_spacing"], options=options,
                        refine_kinematics=refine_kinematics and check, condition=False,
                        held_levels=held or None, check_kinematics=check)

    # without detectors the kinematics are nominal: refine them; with detectors, only where
    # the bridge response disagrees with them (a kinematics finding)
    result = run(refine and scenario.axle_sensors is None)
    if refine and any(c["check"] == "kinematics" for c in result.details.get("checks", ())):
        result = run(True)
    if held is not None and "noise_levels" in result.details:
        held.clear()
        held.update(result.details["noise_levels"])
    return result


def _adopt_kinematics(vehicles: list[DetectedVehicle], summary: dict) -> None:
    """Take the refined speed, entry time and spacings (and deviations) of a window's
    identification (details["kinematics"]) into its vehicles."""
    for entry in summary["parameters"]:
        vehicle = vehicles[entry["vehicle"] - 1]
        value, std = entry["refined"], entry["std"]
        if entry["parameter"] == "speed":
            vehicle.speed, vehicle.speed_std = value, std
        elif entry["parameter"] == "entry_time":
            vehicle.entry_time, vehicle.entry_std = value, std
        else:
            axle = entry["axles"][0]
            offsets = np.array(vehicle.axle_offsets)
            offsets[axle:] += value - (offsets[axle] - offsets[axle - 1])
            vehicle.axle_offsets = tuple(float(o) for o in offsets)


# --- one record: its vehicles, with the neighbours' rows around it -----------------------------

@dataclass(frozen=True)
class RecordJob:
    """One record to process, with the rows of the records joined to it.

    ``pieces`` are in time order: the tail of the preceding records, the record itself
    (``pieces[own]``, from its first row to its end) and the head of the following ones. The
    record's vehicles are those whose entry time (first hit for an unpaired one) is in the
    record: from its first sample (or from -inf without a joined predecessor) to the first
    sample of the next record (or +inf).
    """

    label: str
    pieces: tuple[Piece, ...]
    own: int
    joined_before: bool
    joined_after: bool
    forces_name: str | None = None  # sub-folder of forces_dir (several records)

    @property
    def path(self) -> Path:
        return self.pieces[self.own].path


def forces_folder_name(label: str) -> str:
    """The sub-folder of ``--forces-dir`` for record ``label`` when several records are
    processed: the label without its extension, ``/`` as ``_``."""
    return Path(label).with_suffix("").as_posix().replace("/", "_")


def vehicle_forces_name(number: int) -> str:
    """The axle-force file of vehicle ``number`` (the table's ``vehicle``) in a forces folder."""
    return f"vehicle_{number:04d}.csv"


def _join_margin(scenario: Scenario) -> float:
    """Seconds of a neighbouring record read with a record: enough that a vehicle whose entry
    is in the record is found, identified with every vehicle sharing the span, and knows
    whether the bridge was at rest, at the slowest plausible speed."""
    span = scenario.bridge.span
    if scenario.axle_sensors is not None:
        reach = max((max(span, pair.positions[1]) - min(0.0, pair.positions[0])
                     + pair.max_axle_spacing) / pair.min_speed
                    for pair in scenario.detector_pairs)
    elif scenario.axle_detection is not None:  # the longest vehicle at the slowest speed
        from ..identification.axle_finding import AXLE_RULES

        reach = ((span + AXLE_RULES[scenario.traffic.kind].max_length)
                 / scenario.axle_detection.min_speed)
    else:  # the matched filter's template and its search tail
        layout = scenario.vehicles[0].layout
        reach = 3 * (span + layout.length) / layout.speed
    return (reach + SETTLE_TIME + WINDOW_BEFORE + WINDOW_AFTER + 2 * OVERLAP
            + CONDITIONING_CONTEXT)


def _labels(paths: list[Path]) -> list[str]:
    """The ``record`` column: file names, or paths from their common folder if names repeat."""
    names = [p.name for p in paths]
    if len(set(names)) == len(names):
        return names
    root = os.path.commonpath([str(p.resolve()) for p in paths])
    return [os.path.relpath(p.resolve(), root) for p in paths]


def plan_records(scenario: Scenario, records, margin: float | None = None) -> list[RecordJob]:
    """Jobs for the records (paths or globs), sorted by start time, consecutive files joined.

    Every file's columns and time range are checked first (a few kB each). Files that overlap
    in time, or mix float seconds and timestamps, raise RecordError; two files are joined when
    the second starts one sampling interval after the first ends, and a gap between them is
    warned about (a vehicle crossing then is reported incomplete).
    """
    from ..formats.recordio import NS, RecordFile, expand

    paths = expand(records)
    required = [(scenario.sensors.names, "a sensor of the scenario"),
                *_detector_columns(scenario)]
    files = [RecordFile(path, required) for path in paths]
    labels = dict(zip(paths, _labels(paths), strict=True))
    kinds = {f.kind for f in files}
    if len(kinds) > 1:
        seconds = next(f for f in files if f.kind != "iso")
        stamps = next(f for f in files if f.kind == "iso")
        raise RecordError(f"records mix float seconds ({seconds.source}) and ISO 8601 "
                          f"timestamps ({stamps.source})")
    if len({f.utc for f in files}) > 1:
        raise RecordError("records mix timestamps with and without a zone offset")
    files.sort(key=lambda f: f.first)
    unit = NS if files[0].kind == "iso" else 1

    def when(f, raw):
        clock = f.clock()
        return clock.stamp((raw - f.first) / NS, "us") if clock else f"{raw:.6g} s"

    joined = []
    for a, b in itertools.pairwise(files):
        gap = (b.first - a.last) / unit
        if gap < 0.5 * a.interval:
            raise RecordError(f"records overlap in time: {b.source} starts at "
                              f"{when(b, b.first)}, before {a.source} ends at "
                              f"{when(a, a.last)}")
        together = (abs(gap - a.interval) <= 0.01 * a.interval
                    and abs(b.interval - a.interval) <= 1e-3 * a.interval)
        if not together:
            what = (f"a gap of {gap - a.interval:.6g} s" if gap > a.interval
                    else f"sampling {1 / a.interval:.6g} Hz then {1 / b.interval:.6g} Hz")
            warnings.warn(f"{a.source} and {b.source} are not joined ({what}): a vehicle "
                          "crossing between them is reported incomplete", MovingForceWarning,
                          stacklevel=2)
        joined.append(together)
    margin = _join_margin(scenario) if margin is None else margin
    jobs = []
    for k, f in enumerate(files):
        before, after = [], []
        need, i = margin, k
        while need > 0 and i > 0 and joined[i - 1]:
            i -= 1
            rows = min(files[i].rows, math.ceil(need / files[i].interval))
            before.insert(0, Piece(files[i].path, files[i].rows - rows))
            need -= rows * files[i].interval
        need, i = margin, k
        while need > 0 and i < len(files) - 1 and joined[i]:
            i += 1
            rows = min(files[i].rows, math.ceil(need / files[i].interval))
            after.append(Piece(files[i].path, 0, rows))
            need -= rows * files[i].interval
        label = labels[f.path]
        jobs.append(RecordJob(label, (*before, Piece(f.path), *after), len(before),
                              k > 0 and joined[k - 1], k < len(files) - 1 and joined[k],
                              None if len(files) == 1 else forces_folder_name(label)))
    return jobs


def _entry_key(vehicle: DetectedVehicle) -> float:
    return vehicle.entry_time if np.isfinite(vehicle.entry_time) else vehicle.first_hit


def process_record(scenario: Scenario, job: RecordJob, settings: dict, *, forces_dir=None,
                   chunk_samples: int = CHUNK_SAMPLES, progress=None) -> list[dict]:
    """Find and identify the vehicles of one record (with its joined neighbours around it).

    Returns one row per vehicle whose entry is in the record (see :class:`RecordJob`), with
    the ``record`` column; ``settings`` holds method, options, lowpass and group_spacing. A
    record with gaps longer than ``record.max_gap_intervals`` sampling intervals is cut
    there and its pieces are processed one after the other (:func:`split_at_gaps`).
    """
    clock = _own_clock(job)
    # the first window fits the noise levels, later ones hold them unless they reject them
    settings = {**settings, "held_levels": {}}
    stream = RecordStream(job.pieces, scenario, chunk_samples, clock=clock)
    own_file = stream.files[job.own]
    low = float(own_file.seconds([own_file.first], clock)[0]) if job.joined_before else -np.inf
    if job.joined_after:
        following = stream.files[job.own + 1]
        high = float(following.seconds([following.first], clock)[0])
    else:
        high = np.inf
    rows: list[dict] = []
    lines = LinesFound()
    with once_each_warning():  # every window of a record says the same of the model
        spans = split_at_gaps(scenario, job.pieces, clock, chunk_samples)
        for span in spans:
            rows += _process_pieces(scenario, job, span if len(spans) > 1 else None, low,
                                    high, settings, forces_dir, chunk_samples, progress,
                                    clock, len(rows) + 1, lines)
    if lines:
        warnings.warn(f"{job.label}: " + line_warning(list(lines.values()),
                                                       scenario.record.notch),
                      MovingForceWarning, stacklevel=2)
    return rows


@contextlib.contextmanager
def once_each_warning():
    """Warnings of the block said once each (the same category and text) when it ends,
    even if it raises."""
    held: list = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                yield
            finally:
                held = list(caught)
    finally:
        said = set()
        for warning in held:
            key = (warning.category, str(warning.message))
            if key not in said:
                said.add(key)
                warnings.warn_explicit(warning.message, warning.category, warning.filename,
                                       warning.lineno)


def split_at_gaps(scenario: Scenario, pieces, clock, chunk_samples: int = CHUNK_SAMPLES):
    """The time spans [from, to) s of ``pieces`` between steps longer than
    ``record.max_gap_intervals`` sampling intervals.

    One pass over the time column alone. Returns a list of spans (one when there is no gap);
    each gap is warned about with its time: a vehicle on the span then is lost, the spans are
    processed separately. Shorter irregular steps are resampled as the record is read
    (:class:`RecordStream`), with one warning giving their count.
    """
    from ..formats.recordio import RecordFile

    limit = scenario.record.max_gap_intervals
    cuts = [-np.inf]
    previous, interval, irregular, source = None, None, 0, None
    for piece in pieces:
        file = RecordFile(piece.path)
        source = source or file.source
        for raw, _ in file.read([], piece.start, piece.stop, chunk_samples):
            time = file.seconds(raw, clock)
            stitched = time if previous is None else np.concatenate([[previous], time])
            if interval is None and stitched.size > 1:
                interval = sampling_steps(stitched)[0]
            if interval is not None and stitched.size > 1:
                steps = np.diff(stitched)
                gaps = np.flatnonzero(steps > limit * interval)
                irregular += int(np.sum(np.abs(steps - interval) > 1e-3 * interval)) - gaps.size
                for index in gaps:
                    warnings.warn(gap_message(file.source, stitched, int(index), interval, limit)
                                  .split("; steps up to")[0] + ": the record is processed in "
                                  "pieces, a vehicle on the span then is not weighed",
                                  MovingForceWarning, stacklevel=2)
                    cuts.append(float(stitched[index + 1]))
            previous = time[-1] if time.size else previous
    if irregular:
        warnings.warn(f"{source}: {irregular} irregular time steps resampled onto the uniform "
                      f"grid of {interval:.6g} s by cubic interpolation", MovingForceWarning,
                      stacklevel=2)
    return list(zip(cuts, [*cuts[1:], np.inf], strict=True))


#: Record read around a window to condition it (offsets and drift from the quiet stretches
#: beside it, notch transients away from it), s.
CONDITIONING_CONTEXT = SETTLE_TIME


def _process_pieces(scenario, job, span, low, high, settings, forces_dir, chunk_samples,
                    progress, clock, first: int, lines: LinesFound) -> list[dict]:
    """The rows of the vehicles entering in [low, high) of the job's record within ``span``
    (s, between gaps; None: all of it), numbered from ``first``."""
    from tqdm.auto import tqdm
    stream = HeldStream(RecordStream(job.pieces, scenario, chunk_samples, clock=clock,
                                     span=span))
    if scenario.axle_sensors is not None:
        hits, start, end = _stream_hits(stream, progress)
        vehicles = vehicles_of_pairs(scenario, hits)  # on a deck: a lane's pair, its lane
    elif scenario.axle_detection is not None:  # nothing on the road: the gauges find them
        from .vehicle_finding import find_in_stream

        vehicles, start, end = find_in_stream(stream, not _disable(progress))
    else:
        vehicles, start, end = _matched_filter(stream, progress)
    own = [v for v in vehicles if low <= _entry_key(v) < high]
    mine = {id(v) for v in own}
    groups = [g for g in windows(vehicles, scenario.bridge.span, start, end)
              if any(id(v) in mine for v in g.report)]
    forces = None
    if forces_dir:
        folder = Path(forces_dir) / job.forces_name if job.forces_name else Path(forces_dir)
        folder.mkdir(parents=True, exist_ok=True)
        forces = {v.index: folder / vehicle_forces_name(n) for n, v in enumerate(own, first)}
    results: dict[int, dict] = {}
    pending = list(groups)
    buffer_time, buffer_values = np.zeros(0), np.zeros((0, scenario.sensors.count))
    chunks = stream.again(lambda: RecordStream(job.pieces, scenario, chunk_samples,
                                               clock=clock, span=span))
    bar = tqdm(total=len(groups), desc="identifying", unit="window",
               disable=_disable(progress), leave=False)
    context = CONDITIONING_CONTEXT

    crossings = CrossingTimes(vehicles, scenario.bridge.span)

    def report(window):
        _condition_and_report(scenario, crossings, window, buffer_time, buffer_values,
                              settings, results, forces, clock, lines)
        crossings.update(window.vehicles)  # their kinematics may be refined in it
        bar.update(1)

    for time, values, _ in chunks:
        if not pending:
            break
        buffer_time = np.concatenate([buffer_time, time])
        buffer_values = np.concatenate([buffer_values, values])
        while pending and pending[0].end + context <= buffer_time[-1]:
            report(pending.pop(0))
        # keep only what a pending window may still need
        keep_from = pending[0].start - context if pending else buffer_time[-1]
        keep = buffer_time >= keep_from
        buffer_time, buffer_values = buffer_time[keep], buffer_values[keep]
    while pending and buffer_time.size:  # the record ends within their context
        report(pending.pop(0))
    bar.close()
    return [_row(v, results.get(v.index), n, job.label, clock) for n, v in enumerate(own, first)]


#: A record's windows look for strong lines not notched (signal_conditioning.find_lines) at
#: most once per this many seconds of record: a line is the installation's (mains, a
#: generator), not a crossing's, and the search costs as much as a tenth of a window's
#: identification.
LINE_SEARCH_INTERVAL = 60.0


class LinesFound(dict):
    """The lines a record's windows found, by frequency rounded to 0.1 Hz, and the record
    time (s) from which a window searches again (:data:`LINE_SEARCH_INTERVAL`)."""

    next_search = -np.inf


def _condition_and_report(scenario, crossings: CrossingTimes, window, buffer_time,
                          buffer_values, settings, results, forces, clock,
                          lines: LinesFound) -> None:
    """Condition the record around a window (signal_conditioning.condition_record, with every
    vehicle found on the span in it), then identify and report the window.

    The record around it reaches CONDITIONING_CONTEXT beyond the window, but never into the
    crossing of another window's vehicle: a vehicle whose kinematics are wrong (swapped
    detectors) would otherwise bend the baseline of its neighbours' windows. Only the
    vehicles on the span within that reach (``crossings``) can bound it or be in it."""
    span = scenario.bridge.span
    low, high = window.start - CONDITIONING_CONTEXT, window.end + CONDITIONING_CONTEXT
    vehicles = crossings.near(low, high)
    own = {id(v) for v in window.vehicles}
    for other in vehicles:
        if id(other) in own or not np.isfinite(other.entry_time):
            continue
        entries, exits = axle_times(other, span)
        if exits.max() <= window.start:
            low = max(low, float(exits.max()))
        elif entries.min() >= window.end:
            high = min(high, float(entries.min()))
    inside = (buffer_time >= low) & (buffer_time <= high)
    time, values = buffer_time[inside], buffer_values[inside]

    def near():  # the vehicles with an axle on the span in it, as they are placed now
        parts = [axles_inside(v, scenario.bridge.span, time[0], time[-1]) for v in vehicles
                 if np.isfinite(v.entry_time)]
        return [v for v in parts if v is not None]

    raw = Record(time, values, scenario.sensors.names, scenario.sensors.quantity)
    search = window.start >= lines.next_search
    step = "conditioning failed"
    try:
        # on a deck the vehicles not placed yet drive their lanes' centres for the baseline,
        # then their lanes and offsets are found and the baseline estimated again (the
        # lines found the first time hold)
        record, done = condition_record(with_detected(scenario, near(), provisional=True),
                                        raw, detect_lines=search)
        found_lines = done.lines
        step = "placing in lanes failed"
        if place_in_lanes(scenario, window, record, vehicles):
            step = "conditioning failed"
            record, done = condition_record(with_detected(scenario, near(), provisional=True),
                                            raw, detect_lines=False)
    except MovingForceError as error:
        for vehicle in window.report:
            vehicle.problems.append(f"{step}: {error}")
        return
    if search:
        lines.next_search = window.start + LINE_SEARCH_INTERVAL
    for line in found_lines:
        lines.setdefault(round(line["frequency"], 1), line)
    cut = (record.time >= window.start - 1e-9) & (record.time <= window.end + 1e-9)
    _report_window(scenario, window, record.time[cut], record.values[cut], settings, results,
                   forces, clock)
    for vehicle in window.report:
        if vehicle.index in results:
            results[vehicle.index].update(offsets=done.offsets, drifts=done.drifts)


def _own_clock(job: RecordJob):
    """The time base of a job: its own record's first sample (None for float seconds)."""
    from ..formats.recordio import RecordFile

    return RecordFile(job.path).clock()


def _run_record(arguments) -> list[dict]:
    """One job on a worker: (scenario, job, settings, forces_dir, chunk_samples, progress)."""
    scenario, job, settings, forces_dir, chunk_samples, progress = arguments
    return process_record(scenario, job, settings, forces_dir=forces_dir,
                          chunk_samples=chunk_samples, progress=progress)


# --- many records: parallel, resumable ----------------------------------------------------------

OUTPUT_FORMATS = OUTPUT_EXTENSIONS["table"]
#: Samples (all records of a run) from which a local Dask cluster pays. Its start and the
#: workers' first loading of the compiled kernels cost about 10 s; serial processing runs
#: about 80 000 samples of a nine-channel record a second per core (README, *Scale*), so
#: two workers save more than that only beyond about 25 s of serial work (two small files
#: took 18.8 s on two workers against 8.5 s serially; eight 20-minute records ran 1.73x
#: faster).
PARALLEL_SAMPLES = 2_000_000


class ProcessInterrupted(KeyboardInterrupt):
    """process stopped by Ctrl-C (or SIGTERM through the CLI); its message says what was kept."""


def require_deck_detectors(scenario: Scenario, command: str) -> None:
    """Refuse ``command`` ("process", "follow") on a deck that has no way to find its
    vehicles with their directions, in one line saying what it needs (ScenarioError); nothing
    on a beam, with ``[[axle_sensors]]``, or for process with ``[axle_detection]``.

    A vehicle on a deck is weighed in its lane, so it must be found with its direction first:
    the matched filter's nominal vehicle drives no lane. ``process`` finds them in the
    deck's own gauges (``[axle_detection]``: each section's total over its girders,
    :func:`movingforce.identification.deck_axles.deck_sections`); ``follow`` does not find
    vehicles from the gauges on any bridge.
    """
    bridge = getattr(scenario.bridge, "bridge", scenario.bridge)  # through a modal subset
    if scenario.axle_sensors is not None or not isinstance(bridge, DeckView):
        return
    if scenario.axle_detection is not None and command == "process":
        from ..identification.deck_axles import deck_sections

        # the detecting sections checked before any record is read
        deck_sections(scenario, scenario.axle_detection.channels(scenario.sensors.names))
        return
    need = (f"bridge.deck: {command} on a deck needs [[axle_sensors]] (one pair per lane, "
            "each with its lane, or one pair across the road: the lane then comes from the "
            "response)")
    if command == "process":
        raise ScenarioError(f"{need} or [axle_detection] (shear_force or reaction gauges on "
                            "every girder of two sections or support lines); the matched "
                            "filter's nominal vehicle drives no lane")
    raise ScenarioError(f"{need}; the matched filter's nominal vehicle drives no lane")


def process(scenario: Scenario, records, *, method: str = DEFAULT_METHOD, options=None,
            lowpass="default", group_spacing: float = DEFAULT_GROUP_SPACING, forces_dir=None,
            chunk_samples: int = CHUNK_SAMPLES, progress=None, output=None,
            workers: int | None = None, scheduler: str | None = None,
            strict: bool = True, refine_kinematics: bool = False,
            parallel_samples: int = PARALLEL_SAMPLES) -> VehicleTable:
    """Find and identify every vehicle of one or many records; one row (dict) per vehicle.

    Parameters
    ----------
    scenario : Scenario
        The site: bridge, sensors, axle detectors (or the vehicle's speed and axles).
    records : path, glob, or a list of them
        Record files (CSV, Parquet, HDF5). They are sorted by start time and consecutive
        files are joined, so a vehicle crossing from one file to the next is found once, in
        the record its entry time is in.
    method, options, lowpass, group_spacing
        Those of :func:`movingforce.identification` (``group_spacing`` in m).
    On a deck (``[bridge.deck]``, axle detectors or ``[axle_detection]`` needed) each
    vehicle takes the lane of the pair of ``[[axle_sensors]]`` that saw it, or, found by a
    pair without a lane or by the deck's own gauges, the lane its response says
    (:mod:`movingforce.field.lane_assignment`); the rows carry ``lane`` and
    ``transverse_offset`` (m from the lane centre) with its ``transverse_offset_std``.
    forces_dir : path, optional
        One axle-force CSV per vehicle (a sub-folder per record when there are several,
        its files numbered within the record).
    chunk_samples : int
        Samples read at a time (memory: a chunk plus the longest crossing).
    progress : bool or None
        Progress bars (None: on a terminal only): one over records when there are several.
    output : path, optional
        Table to write, ``.csv`` or ``.parquet``, written (atomically) once every record has
        been tried. With several records a journal beside it (``OUTPUT.journal.jsonl``,
        each finished record's rows, :class:`RecordJournal`) lets a rerun into the same output
        skip the records already processed with the same settings, data and neighbours
        (identical rows); one record leaves the table alone.
    workers, scheduler
        Records in parallel on a local Dask cluster of ``workers`` processes, or on the
        Dask scheduler at ``scheduler`` (see :mod:`movingforce.field.engine`).
    parallel_samples : int
        A local cluster (``workers`` > 1) is started only for records of more samples than
        this in all (:data:`PARALLEL_SAMPLES`); smaller jobs run in this process, with a
        warning saying so (starting a cluster costs more than they take).
    strict : bool
        Raise RecordError if a record could not be processed (after writing ``output``);
        False leaves its row, "record not processed: ...", in the table only.
    refine_kinematics : bool
        Estimate speed, entry time and axle spacings from the bridge response
        (identify.kinematics) for the vehicles without axle detectors, and for those whose
        detected kinematics the response rejects; the rows carry the refined values.

    Returns
    -------
    VehicleTable
        A list of dict rows (``.to_dataframe()``: a pandas DataFrame) in record order:
        ``record``, ``vehicle`` (from 1, over all the records), ``entry_time``
        (s, or an ISO 8601 string with milliseconds for timestamped records), speed, axles,
        weights and ``quality`` (see ``VEHICLE_COLUMNS``).
    """
    require_deck_detectors(scenario, "process")
    from .engine import Engine

    if scenario.axle_sensors is None and scenario.axle_detection is None:
        # the matched filter needs the nominal vehicle's speed
        scenario.require_kinematics("process without [axle_sensors] (its matched filter)")
    settings = {"method": method, "lowpass": lowpass, "options": dict(options or {}),
                "group_spacing": group_spacing}
    if refine_kinematics:  # only when set: earlier outputs keep their settings key
        settings["refine_kinematics"] = True
    get_method(method).resolve_options(settings["options"])  # refuse bad settings up front
    check_extension(output, "table", "output")
    jobs = plan_records(scenario, records)
    single = len(jobs) == 1
    # one record has nothing to resume from: its table is written whole or not at all
    resume = (RecordJournal(Path(output), _settings_key(scenario, settings, forces_dir,
                                                  chunk_samples))
              if output is not None and not single else None)
    done = {job.label: resume.rows(job) for job in jobs} if resume else {}
    done = {label: rows for label, rows in done.items() if rows is not None}
    todo = [job for job in jobs if job.label not in done]
    if resume:
        resume.start(jobs)
    inner = progress if single else False
    failures: dict[str, str] = {}
    results = dict(done)
    if workers and workers > 1 and len(todo) > 1 and scheduler is None:
        samples = _samples(todo)
        if samples <= parallel_samples:
            warnings.warn(f"process: {len(todo)} records of {samples} samples in all run in "
                          f"this process, not on {workers} workers (a local cluster pays from "
                          f"about {parallel_samples:.2g} samples: starting it costs more "
                          "than these take)", MovingForceWarning, stacklevel=2)
            workers = None
    try:
        with Engine(workers=None if len(todo) <= 1 and scheduler is None else workers,
                    scheduler=scheduler, progress=False if single else progress) as engine:
            arguments = [(scenario, job, settings, forces_dir, chunk_samples, inner)
                         for job in todo]
            for outcome in engine.map(_run_record, arguments, desc="records", unit="record",
                                      initial=len(done), total=len(jobs)):
                job = todo[outcome.index]
                if outcome.ok:
                    results[job.label] = outcome.value
                    if resume:
                        resume.save(job, outcome.value)
                else:
                    failures[job.label] = outcome.error
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM through the CLI: say what was kept
        kept = (f"kept in '{resume.path}'; run the same command again to resume"
                if resume and results else "nothing kept")
        raise ProcessInterrupted(f"process interrupted: {len(results)} of {len(jobs)} "
                                 f"records done, {kept}") from None
    rows = []
    for job in jobs:
        rows.extend(results.get(job.label) or
                    ([_failed_row(job.label, failures[job.label])] if job.label in failures
                     else []))
    number_vehicles(rows)
    if output is not None:
        write_vehicles(output, rows)
        if resume:
            resume.finish(complete=not failures)
        else:
            RecordJournal.remove(Path(output))  # left by an earlier run of several records
    if failures and strict:
        label, message = next(iter(failures.items()))
        if single:
            raise RecordError(message)
        raise RecordError(f"{len(failures)} of {len(jobs)} records could not be processed "
                          f"(see their rows); {label}: {message}")
    return VehicleTable(rows)


def _samples(jobs) -> int:
    """Samples of the jobs' own records (read from their headers, a few kB each)."""
    from ..formats.recordio import RecordFile

    return sum(RecordFile(job.path).rows for job in jobs)


def number_vehicles(rows: list[dict], first: int = 1) -> int:
    """Number the vehicles of rows in order over the whole run, from ``first`` (a failed
    record's row has none); the next number. One number per vehicle, so a table of several
    records goes into ``accuracy`` as it is; each vehicle's force file keeps the number it
    has in its own record (its record's sub-folder of ``forces_dir``)."""
    number = first
    for row in rows:
        if row.get("vehicle") is not None:
            row["vehicle"] = number
            number += 1
    return number


def _failed_row(label: str, message: str) -> dict:
    row = {column: None for column in VEHICLE_COLUMNS}
    row.update(record=label, transverse_offset=np.nan, transverse_offset_std=np.nan,
               axle_spacings=[], axle_spacings_std=[], axle_weights=[],
               axle_weights_std=[], axle_groups=[], group_weights=[], offsets=[], drifts=[],
               gross_weight=np.nan,
               max_dynamic_factor=np.nan, verdict="failed",
               quality=f"record not processed: {message}")
    return row


def _settings_key(scenario, settings, forces_dir, chunk_samples) -> str:
    """A fingerprint of everything but the data that a record's rows depend on."""
    text = repr((scenario, sorted(settings.items(), key=str),
                 None if forces_dir is None else str(Path(forces_dir).resolve()),
                 chunk_samples))
    return hashlib.sha1(text.encode()).hexdigest()


class RecordJournal:
    """The journal of ``process`` beside its output, ``OUTPUT.journal.jsonl``
    (:mod:`movingforce.formats.journal`): which records are done, and their rows.

    Its first line names the settings' fingerprint; each finished record appends one line
    (its label, its job's key, its rows); a run that ends writes ``{"complete": ...}`` last. A
    record counts as done when its line names the same job: the same settings, and the same
    files (path, size, modification time) and rows read for it, its neighbours' too. The
    journal is rewritten only at the start and the end of a run (aside and renamed); between,
    it is appended to, so a killed run leaves every record it finished.
    """

    # 2: verdict column; 3: direction; 4: offsets; 5: lanes, and a journal, not a manifest
    VERSION = 5

    def __init__(self, output: Path, settings: str):
        self.output = output
        self.path = self.path_for(output)
        self.settings = settings
        self.records: dict[str, dict] = {}
        self.complete = False
        if self.path.exists():
            self.records, self.complete = self._read()

    @staticmethod
    def path_for(output: Path) -> Path:
        """Where the journal of ``output`` is."""
        return output.with_name(output.name + ".journal.jsonl")

    @classmethod
    def remove(cls, output: Path) -> None:
        """Remove the journal an earlier run of several records left beside ``output`` (and
        the manifest and parts folder of the layout before the journal)."""
        cls.path_for(output).unlink(missing_ok=True)
        output.with_name(output.name + ".manifest.json").unlink(missing_ok=True)
        shutil.rmtree(output.with_name(output.name + ".parts"), ignore_errors=True)

    def _read(self) -> tuple[dict[str, dict], bool]:
        advice = "remove it to process every record again"
        text, _ = read_journal(self.path, "process journal", advice)  # a cut line: run again
        records, complete = {}, False
        try:
            lines = [json.loads(line) for line in text.split("\n") if line]
            header = lines[0] if lines else {}
            if header.get("version") != self.VERSION or header.get("settings") != self.settings:
                return {}, False  # other settings or an older layout: every record again
            for entry in lines[1:]:
                if "complete" in entry:
                    complete = bool(entry["complete"])
                else:
                    records[str(entry["record"])] = entry
        except (ValueError, KeyError, TypeError, AttributeError):
            raise RecordError(f"journal '{self.path}' is unreadable: {advice}") from None
        return records, complete

    def key(self, job: RecordJob) -> str:
        pieces = []
        for piece in job.pieces:
            stat = piece.path.stat()
            pieces.append((str(piece.path.resolve()), stat.st_size, stat.st_mtime_ns,
                           piece.start, piece.stop))
        text = json.dumps([self.settings, job.label, pieces, job.own, job.joined_before,
                           job.joined_after, job.forces_name])
        return hashlib.sha1(text.encode()).hexdigest()

    def rows(self, job: RecordJob) -> list[dict] | None:
        """The rows of a record done before with the same job, or None."""
        entry = self.records.get(job.label)
        if not entry or entry.get("job") != self.key(job):
            return None
        return list(entry["rows"])

    def start(self, jobs) -> None:
        """Rewrite the journal with the records still valid, marked incomplete, before any
        record runs (an old table is removed: a partial run never leaves one that looks whole)."""
        self.records = {job.label: self.records[job.label] for job in jobs
                        if self.rows(job) is not None}
        self.complete = False
        self._write()
        # the manifest and parts folder of the layout before the journal
        self.output.with_name(self.output.name + ".manifest.json").unlink(missing_ok=True)
        shutil.rmtree(self.output.with_name(self.output.name + ".parts"), ignore_errors=True)
        if self.output.exists():
            self.output.unlink()

    def save(self, job: RecordJob, rows: list[dict]) -> None:
        """Journal a finished record (one forced append)."""
        entry = {"record": job.label, "job": self.key(job), "rows": rows}
        self.records[job.label] = entry
        append_journal(self.path, json.dumps(entry, default=_plain) + "\n",
                       kept="the records finished before are kept in it")

    def finish(self, complete: bool) -> None:
        """Say that the table is whole (one appended line; start() kept this run's records
        only), or leave the journal saying it is not."""
        self.complete = complete
        if complete:
            append_journal(self.path, json.dumps({"complete": True}) + "\n")

    def _write(self) -> None:
        header = {"journal": "movingforce process", "version": self.VERSION,
                  "output": self.output.name, "settings": self.settings}
        lines = [header, *self.records.values()]
        if self.complete:
            lines.append({"complete": True})
        write_text(self.path, "".join(json.dumps(line, default=_plain) + "\n"
                                      for line in lines))


def _plain(value):
    """numpy scalars in rows as JSON numbers."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot store {type(value).__name__} in a process journal")


def _report_window(scenario, window, time, values, settings, results, forces, clock=None):
    try:
        result = _identify_window(scenario, window, time, values, settings)
    except MovingForceError as error:
        for vehicle in window.report:
            vehicle.problems.append(f"identification failed: {error}")
        return
    residual = float(np.max(result.residuals))
    if "kinematics" in result.details:
        _adopt_kinematics(window.vehicles, result.details["kinematics"])
    for check in result.details.get("checks", ()):
        if check["check"] == "kinematics":
            for vehicle in window.vehicles:
                vehicle.problems.append(f"suspect kinematics: {check['message']}")
    reported = {id(vehicle) for vehicle in window.report}
    start = 0
    for vehicle in window.vehicles:
        columns = slice(start, start + vehicle.axles)
        start += vehicle.axles
        if id(vehicle) not in reported:  # reported from another window
            continue
        forces_of = result.forces[:, columns]
        weights = result.axle_weights[columns]
        std = (np.nanmean(result.force_std[:, columns], axis=0)
               if result.force_std is not None else np.full(vehicle.axles, np.nan))
        with np.errstate(invalid="ignore", divide="ignore"):
            factor = (float(np.nanmax(forces_of / weights)) if np.isfinite(forces_of).any()
                      else np.nan)
        groups = [[a - columns.start for a in members] for members in result.groups
                  if columns.start < members[0] <= columns.stop]  # numbers from 1
        results[vehicle.index] = {"axle_weights": weights, "axle_weights_std": std,
                                  "axle_groups": groups,
                                  "group_weights": [float(weights[[a - 1 for a in g]].sum())
                                                    for g in groups],
                                  "max_dynamic_factor": factor, "residual": residual,
                                  "shared": shares_span(vehicle, window.vehicles,
                                                        scenario.bridge.span),
                                  "verdict": quality_label(result),
                                  "checks": [item["message"] for item in findings(result)]}
        if forces and vehicle.index in forces:
            write_forces(forces[vehicle.index], result.time, forces_of, clock)


def shares_span(vehicle: DetectedVehicle, others, span: float) -> bool:
    """Whether another of ``others`` has an axle on the span while one of ``vehicle``'s is
    (a window holds a chain of vehicles, not all of them on the span together)."""
    entries, exits = axle_times(vehicle, span)
    for other in others:
        if other is vehicle or not np.isfinite(other.entry_time):
            continue
        their_entries, their_exits = axle_times(other, span)
        if their_entries.min() < exits.max() and their_exits.max() > entries.min():
            return True
    return False


def _row(vehicle: DetectedVehicle, result: dict | None, number: int | None = None,
         label: str | None = None, clock=None) -> dict:
    def listing(values, digits=4):
        return [round(float(v), digits) for v in values]

    entry = vehicle.entry_time
    row = {
        "record": label,
        "vehicle": vehicle.index + 1 if number is None else number,
        "direction": vehicle.direction,
        "lane": vehicle.lane,
        "transverse_offset": vehicle.transverse_offset,
        "transverse_offset_std": vehicle.transverse_offset_std,
        "entry_time": (clock.stamp(entry) if np.isfinite(entry) else None) if clock else entry,
        "entry_time_std": vehicle.entry_std,
        "speed": vehicle.speed, "speed_std": vehicle.speed_std,
        "axles": vehicle.axles,
        "axle_spacings": listing(vehicle.axle_spacings),
        "axle_spacings_std": listing(np.hypot(vehicle.offsets_std[1:],
                                              vehicle.offsets_std[:-1])
                                     if vehicle.axles > 1 else []),
        "axle_weights": [], "axle_weights_std": [], "axle_groups": [], "group_weights": [],
        "gross_weight": np.nan,
        "max_dynamic_factor": np.nan,
        "offsets": [], "drifts": [],
    }
    quality = [*vehicle.problems, *vehicle.findings]
    if result is not None:
        # a kinematics check is in the checks already: not again as the problem it makes
        said = {f"suspect kinematics: {check}" for check in result.get("checks", ())}
        quality = [problem for problem in quality if problem not in said]
        row.update(axle_weights=listing(result["axle_weights"], 1),
                   axle_weights_std=listing(result["axle_weights_std"], 1),
                   axle_groups=result["axle_groups"],
                   group_weights=listing(result["group_weights"], 1),
                   gross_weight=float(np.sum(result["axle_weights"])),
                   max_dynamic_factor=result["max_dynamic_factor"],
                   offsets=[float(f"{v:.6g}") for v in result.get("offsets", ())],
                   drifts=[float(f"{v:.6g}") for v in result.get("drifts", ())])
        quality[:0] = [f"residual {100 * result['residual']:.2f}%"
                       + (" (identified with the other vehicles on the span)"
                          if result["shared"] else ""), *result.get("checks", ())]
    elif not quality:
        quality.append("not identified")
    verdict = result.get("verdict") if result is not None else "failed"
    # never "good" beside a problem or a finding of the vehicle's kinematics
    if verdict == "good" and (vehicle.problems or vehicle.findings):
        verdict = "fair"
    row["verdict"] = verdict
    # a finding a vehicle's windows (or a check and its warning) said more than once: once
    row["quality"] = "; ".join(dict.fromkeys(quality))
    return row


def write_vehicles(path, rows: list[dict]) -> None:
    """Write the per-vehicle table, CSV or Parquet by extension, atomically (the previous
    table or the new one)."""
    if Path(path).suffix.lower() == ".parquet":
        from ..formats.recordio import write_table

        write_table(Path(path), rows, VEHICLE_COLUMNS)
        return
    write_rows(path, rows, VEHICLE_COLUMNS, digits=6, exact_columns=("entry_time",))


#: the per-vehicle force files of a forces folder
VEHICLE_FORCES = re.compile(r"vehicle_\d{4,}\.csv")
STAGING_PREFIX = ".staging-"


@contextlib.contextmanager
def staged_forces_dir(forces_dir):
    """A hidden folder inside ``forces_dir`` for one run's per-vehicle force files.

    Yields its path (None if ``forces_dir`` is None). When the block succeeds the files are
    moved into ``forces_dir`` (each rename atomic) and the ``vehicle_*.csv`` files of an
    earlier run that this run did not write are removed, so the folder holds one run's files;
    if the block fails or is interrupted the folder is left as it was. The caller holds the
    folder's lock (:func:`movingforce.formats.outputs.output_lock`): staging folders left by
    killed runs are removed here.
    """
    if forces_dir is None:
        yield None
        return
    forces_dir = Path(forces_dir)
    forces_dir.mkdir(parents=True, exist_ok=True)
    for stale in forces_dir.glob(f"{STAGING_PREFIX}*"):
        shutil.rmtree(stale, ignore_errors=True)
    staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=forces_dir))
    try:
        yield staging
        written = {path.name for path in staging.iterdir()}
        for name in sorted(written):
            os.replace(staging / name, forces_dir / name)
        for old in forces_dir.iterdir():
            if VEHICLE_FORCES.fullmatch(old.name) and old.name not in written:
                old.unlink()
    finally:
        shutil.rmtree(staging, ignore_errors=True)
