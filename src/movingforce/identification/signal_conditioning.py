"""Field signal conditioning: a measured record made fit for identification.

Real loggers write records that the models cannot take as they are: every gauge has its own
zero (dead load, temperature, amplifier), the zero drifts slowly, mains lines ride on the
signal, and the time stamps jitter or skip a sample. :func:`condition_record` (called by
``identify``, ``process`` and ``calibrate`` on every record, driven by the scenario's
``[record]`` keys) does, in this order:

1. **time**: steps that differ from the median interval (jitter, a few missing samples, up
   to ``max_gap_intervals`` intervals) are resampled onto the uniform grid of the median
   interval by four-point cubic interpolation (:func:`regular_time`; exact for a cubic, so
   the quasi-static band and a drift pass unchanged, far better than linear for
   accelerations, and local, so ``process`` resamples its stream chunk by chunk exactly as
   a whole); a longer gap is refused (``process`` cuts the record there instead);
2. **lines**: every frequency of ``notch`` is removed with its harmonics up to the Nyquist
   frequency by zero-phase notches (:func:`notch_filter`: ``iirnotch`` run forward and
   backward; gain exactly 1 at 0 Hz, so the quasi-static response is not biased); strong
   narrow lines not notched and not at a bridge mode are reported (:func:`find_lines`);
3. **zero offset and drift**: a polynomial baseline of order ``drift_order`` per gauge
   (:func:`fit_baseline` on the quiet samples before the first axle enters and after the last
   leaves, with the bridge's free vibration fitted there too; or, when the record has no
   quiet stretch on both sides, :func:`fit_baseline_with_loads`, the baseline as nuisance
   columns of the constant-load least-squares fit) is removed. A baseline within its
   resolution (``NEGLIGIBLE_BASELINE`` of a gauge's response range, and at least
   ``MISFIT_MULTIPLE`` times its uncertainty: from the quiet stretches their misfit over the
   root of their independent samples, from the constant-load fit that fit's misfit) is left
   in the record, one far beyond it removed whole, with a share ``1 - (resolution / size)^2``
   between (continuous in the data), so a record without offsets is identified as measured.

The :class:`Conditioning` result says what was done (per gauge offset and drift, lines,
resampled steps) and goes into the identification's summary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import RecordError
from ..model.measure import MAX_GAP_INTERVALS, Record, check_record

#: A step is irregular when it differs from the median interval by more than this fraction.
STEP_TOLERANCE = 1e-3
#: Quality factor of every notch: the -3 dB width is the notched frequency over this (1.7 Hz
#: at 50 Hz), wide enough for the drift of mains frequency, narrow against the bridge band.
NOTCH_QUALITY = 30.0
#: A baseline whose largest magnitude is below this fraction of the gauge's response range is
#: left in the record: it would change the weights by about as little.
NEGLIGIBLE_BASELINE = 1e-3
#: A baseline from the constant-load fit is told from the model's misfit when it exceeds this
#: many times the fit's RMS misfit on the gauge.
MISFIT_MULTIPLE = 3.0
#: A quiet stretch is used for the baseline when it lasts at least this many periods of the
#: bridge's fundamental mode (shorter, its free vibration cannot be told from a drift) ...
MIN_QUIET_PERIODS = 2.0
#: ... and holds at least this many samples.
MIN_QUIET_SAMPLES = 16
#: Record left out of the quiet stretches next to an axle's entry and exit, s (the given entry
#: times are not exact).
QUIET_GUARD = 0.05
#: A narrow spectral peak this many times its neighbourhood's median power is a line ...
LINE_RATIO = 100.0
#: ... when its amplitude is at least this fraction of the gauge's response range ...
LINE_AMPLITUDE = 2e-3
#: ... and it lies farther than this relative distance from every bridge mode.
MODE_CLEARANCE = 0.1
#: The line search's spectrum averages at most this many Welch segments (2 s each at any
#: rate), spread evenly over the record: a noise bin of a mean of 16 periodograms is within a
#: factor 3 of its neighbourhood's median all but never (the test asks LINE_RATIO = 100),
#: and a steady line stands as high above it as in the mean of every segment.
LINE_SEGMENTS = 16
#: Lines are looked for above this frequency, Hz (below it lies the quasi-static band and the
#: vehicles' own bounce and pitch).
LINE_SEARCH_FROM = 5.0


@dataclass(frozen=True)
class ConditioningSettings:
    """What :func:`condition_record` does (the scenario's ``[record]`` keys).

    remove_offsets : estimate and remove each gauge's zero offset and drift.
    drift_order : polynomial order of the baseline (0: offset only, 1: linear drift).
    notch : line frequencies, Hz, each removed with its harmonics up to Nyquist.
    max_gap_intervals : longest step (in median intervals) resampled; longer is a gap.
    """

    remove_offsets: bool = True
    drift_order: int = 1
    notch: tuple[float, ...] = ()
    max_gap_intervals: float = MAX_GAP_INTERVALS

    @classmethod
    def of(cls, scenario) -> ConditioningSettings:
        """The settings of a scenario's ``[record]`` section."""
        record = scenario.record
        return cls(remove_offsets=record.remove_offsets, drift_order=record.drift_order,
                   notch=tuple(record.notch), max_gap_intervals=record.max_gap_intervals)


@dataclass(frozen=True)
class Conditioning:
    """What :func:`condition_record` did to a record.

    Attributes
    ----------
    names : the gauges.
    interval : sampling interval of the conditioned record, s.
    irregular_steps : steps of the measured time that were resampled (0: uniform as read).
    largest_step : the longest measured step, s.
    notch_hz : every frequency notched (harmonics included), Hz.
    baseline_from : "quiet" (fitted on the quiet stretches), "fit" (nuisance columns of the
        constant-load fit), "none" (no quiet stretches, no fit asked), "off"
        (``remove_offsets = false``).
    offsets : (l,) removed baseline at the first sample, SI (0 where left in).
    drifts : (l,) its change from the first to the last sample, SI.
    removed : (l,) True where the baseline was removed (False: negligible, or off).
    lines : strong lines found and not notched: dicts of frequency (Hz), ratio to the
        neighbouring spectrum, amplitude (SI) and gauges.
    faults : {gauge index: reason} of the dead, stuck, clipped and flat gauges of the
        conditioned record (sensor_checks.find_faulty_gauges) when the conditioning judged
        that very record (no baseline removed from it), else None.
    """

    names: tuple[str, ...]
    interval: float
    irregular_steps: int = 0
    largest_step: float = 0.0
    notch_hz: tuple[float, ...] = ()
    baseline_from: str = "off"
    offsets: np.ndarray = field(default_factory=lambda: np.zeros(0))
    drifts: np.ndarray = field(default_factory=lambda: np.zeros(0))
    removed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    lines: tuple[dict, ...] = ()
    faults: dict | None = None

    def summary(self) -> dict:
        """JSON-ready: what was done, per gauge offset and drift in SI."""
        return {
            "interval": self.interval,
            "irregular_steps": self.irregular_steps,
            "largest_step": self.largest_step,
            "notch_hz": [float(f) for f in self.notch_hz],
            "baseline_from": self.baseline_from,
            "offsets": {n: float(v) for n, v in zip(self.names, self.offsets, strict=True)},
            "drifts": {n: float(v) for n, v in zip(self.names, self.drifts, strict=True)},
            "removed": [n for n, r in zip(self.names, self.removed, strict=True) if r],
            "lines": [dict(line) for line in self.lines],
        }

    def text(self) -> str:
        """One line for the CLI summary (:func:`conditioning_line`)."""
        return conditioning_line(self.summary())


def conditioning_line(summary: dict) -> str:
    """One line saying what conditioning did, from :meth:`Conditioning.summary`: each gauge's
    removed offset (at the first sample) and drift (over the record), SI, the lines notched
    and the steps resampled."""
    parts = []
    removed = summary["removed"]
    if removed:
        gauges = ", ".join(f"{n} {summary['offsets'][n]:.4g} {summary['drifts'][n]:+.3g}"
                           for n in removed)
        parts.append(f"offset and drift removed ({summary['baseline_from']}): {gauges}")
    elif summary["baseline_from"] == "none":
        parts.append("offsets not estimated (no quiet stretch before and after the vehicles)")
    elif summary["baseline_from"] != "off":
        parts.append("offsets negligible, none removed")
    else:
        parts.append("offsets kept (remove_offsets = false)")
    if summary["notch_hz"]:
        parts.append("notched " + ", ".join(f"{f:g}" for f in summary["notch_hz"]) + " Hz")
    if summary["irregular_steps"]:
        parts.append(f"{summary['irregular_steps']} irregular time steps resampled")
    return "conditioning: " + "; ".join(parts)


# --- time -----------------------------------------------------------------------------------


def sampling_steps(time, max_gap_intervals: float = MAX_GAP_INTERVALS):
    """The sampling interval (s), the indices of irregular steps and of gaps of ``time``.

    The interval is the median step when at least half the steps are equal to it (a logger's
    exact clock with a few irregular steps), else the mean of the steps within 45% of the
    median (jittered stamps average to the logger's interval; longer steps left out). Step
    ``i`` goes from ``time[i]`` to ``time[i + 1]``; it is irregular when it differs from the
    interval by more than ``STEP_TOLERANCE`` of it, a gap when it is longer than
    ``max_gap_intervals`` intervals. Time must increase.
    """
    steps = np.diff(np.asarray(time, dtype=float))
    median = float(np.median(steps))
    interval = median
    if np.mean(np.abs(steps - median) <= STEP_TOLERANCE * median) < 0.5:
        # jittered stamps (no exact clock): the ordinary steps average to the interval
        ordinary = steps[np.abs(steps - median) < 0.45 * median]
        interval = float(np.mean(ordinary))
    irregular = np.flatnonzero(np.abs(steps - interval) > STEP_TOLERANCE * interval)
    gaps = irregular[steps[irregular] > max_gap_intervals * interval]
    return interval, irregular, gaps


def gap_message(source: str, time, index: int, interval: float,
                max_gap_intervals: float) -> str:
    """The words for a gap after sample ``index`` (from 0) of ``time``."""
    step = float(time[index + 1] - time[index])
    return (f"{source}: sampling is not uniform: a gap of {step:.6g} s "
            f"({step / interval:.3g} intervals of {interval:.6g} s) after t = "
            f"{float(time[index]):.6g} s (sample {index + 1}); steps up to "
            f"max_gap_intervals = {max_gap_intervals:g} intervals are resampled, so cut the "
            "record at the gap or raise record.max_gap_intervals")


def local_cubic(time, values, at) -> np.ndarray:
    """Values (M, ...) at times ``at`` (M,) by four-point cubic (Lagrange) interpolation of
    ``values`` (N, ...) sampled at increasing ``time`` (N,): the two samples on each side of
    every point (shifted inwards at the ends). Exact for cubics; local, so a stream resampled
    chunk by chunk with two samples of overlap is resampled exactly as a whole."""
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    at = np.asarray(at, dtype=float)
    if time.size < 4:
        from scipy.interpolate import interp1d

        return interp1d(time, values, axis=0, kind="linear" if time.size > 1 else "nearest",
                        fill_value="extrapolate")(at)
    first = np.clip(np.searchsorted(time, at, side="right") - 2, 0, time.size - 4)
    nodes = first[:, None] + np.arange(4)
    t = time[nodes]
    weights = np.ones((at.size, 4))
    for j in range(4):
        for m in range(4):
            if m != j:
                weights[:, j] *= (at - t[:, m]) / (t[:, j] - t[:, m])
    return np.einsum("mj,mj...->m...", weights, values[nodes])


def regular_time(time, values, max_gap_intervals: float = MAX_GAP_INTERVALS,
                 source: str = "record", interval: float | None = None):
    """Resample ``values`` (N, ...) at irregular ``time`` (N,) s onto a uniform grid.

    The grid starts at ``time[0]`` with the median step (or ``interval``, s); a grid point
    with a sample within ``STEP_TOLERANCE`` of the interval takes it as it is, the others
    come from :func:`local_cubic` (exact for cubics: the quasi-static band and a drift pass
    unchanged, the band below about a tenth of the sampling rate is kept within 1e-3). Uniform
    time is returned as given.

    Returns
    -------
    (time (M,), values (M, ...), irregular steps (int), longest step (s))

    Raises
    ------
    RecordError
        A step longer than ``max_gap_intervals`` median intervals (naming its time), or time
        that does not increase.
    """
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    steps = np.diff(time)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0)) + 1
        raise RecordError(f"{source}: time must increase from row to row; it does not at "
                          f"sample {bad + 1} (t = {time[bad]:.6g} s)")
    median, irregular, gaps = sampling_steps(time, max_gap_intervals)
    interval = median if interval is None else interval
    longest = float(steps.max()) if steps.size else 0.0
    if gaps.size:
        raise RecordError(gap_message(source, time, int(gaps[0]), interval, max_gap_intervals))
    if not irregular.size:
        return time, values, 0, longest
    count = int(math.floor((time[-1] - time[0]) / interval + 1e-6)) + 1
    grid = time[0] + interval * np.arange(count)
    return grid, on_grid(time, values, grid, interval), int(irregular.size), longest


def on_grid(time, values, grid, interval: float) -> np.ndarray:
    """``values`` at ``time`` taken onto ``grid``: a sample within ``STEP_TOLERANCE`` of the
    interval from a grid point as it is, :func:`local_cubic` elsewhere."""
    nearest = np.clip(np.searchsorted(time, grid), 1, time.size - 1)
    nearest = np.where(np.abs(time[nearest - 1] - grid) < np.abs(time[nearest] - grid),
                       nearest - 1, nearest)
    exact = np.abs(time[nearest] - grid) <= STEP_TOLERANCE * interval
    out = np.empty((grid.size, *np.shape(values)[1:]))
    out[exact] = values[nearest[exact]]
    if not exact.all():
        out[~exact] = local_cubic(time, values, grid[~exact])
    return out


class StreamResampler:
    """:func:`regular_time` over a stream of (time, values) blocks, block by block.

    ``feed`` returns the uniform samples (grid from the first sample, step ``interval``)
    that the blocks so far determine - all but the last two samples' worth, held for the
    four-point interpolation - and ``finish`` the rest; a stream cut into any blocks gives
    the same samples. ``irregular`` counts the steps that were not uniform.
    """

    HOLD = 3  # raw samples kept for the next block: two for the interpolation, one spare

    def __init__(self, interval: float, max_gap_intervals: float = MAX_GAP_INTERVALS,
                 source: str = "record"):
        self.interval = float(interval)
        self.max_gap = max_gap_intervals
        self.source = source
        self.time = np.zeros(0)
        self.values = None
        self.start = None  # the grid's first time, s
        self.next = 0  # the index of the next grid time to produce
        self.irregular = 0
        self.longest = 0.0

    def feed(self, time, values, final: bool = False):
        """Uniform (time, values) ready after this block (possibly empty)."""
        time = np.asarray(time, dtype=float)
        values = np.asarray(values, dtype=float)
        if self.values is None:
            self.values = np.zeros((0, *values.shape[1:]))
        if self.start is None and time.size:
            self.start = float(time[0])
        steps = np.diff(np.concatenate([self.time[-1:], time]))
        if steps.size:
            off = np.abs(steps - self.interval) > STEP_TOLERANCE * self.interval
            long = steps > self.max_gap * self.interval
            if long.any():
                joined = np.concatenate([self.time[-1:], time])
                raise RecordError(gap_message(self.source, joined, int(np.argmax(long)),
                                              self.interval, self.max_gap))
            self.irregular += int(off.sum())
            self.longest = max(self.longest, float(steps.max()))
        self.time = np.concatenate([self.time, time])
        self.values = np.concatenate([self.values, values])
        if self.time.size == 0:
            return self.time, self.values
        limit = self.time[-1] if final else (
            self.time[-self.HOLD] if self.time.size > self.HOLD else -np.inf)
        if self.start is None:
            return np.zeros(0), self.values[:0]
        count = int(math.floor((limit - self.start) / self.interval + 1e-6)) + 1 - self.next
        if count <= 0:
            return np.zeros(0), self.values[:0]
        grid = self.start + self.interval * np.arange(self.next, self.next + count)
        out = on_grid(self.time, self.values, grid, self.interval)
        self.next += count
        following = self.start + self.interval * self.next
        keep = max(0, int(np.searchsorted(self.time, following) - self.HOLD))
        self.time, self.values = self.time[keep:], self.values[keep:]
        return grid, out

    def finish(self):
        """The uniform samples still held at the end of the stream."""
        return self.feed(np.zeros(0), self.values[:0], final=True)


# --- lines ------------------------------------------------------------------------------------


def harmonics(frequency: float, sampling_rate: float) -> np.ndarray:
    """``frequency`` and its multiples below the Nyquist frequency, Hz."""
    nyquist = 0.5 * sampling_rate
    count = int(math.ceil(nyquist / frequency)) if frequency > 0 else 0
    multiples = frequency * np.arange(1, count + 1)
    return multiples[multiples < nyquist * (1 - 1e-9)]


def notch_filter(values, sampling_rate: float, frequencies,
                 quality: float = NOTCH_QUALITY) -> tuple[np.ndarray, tuple[float, ...]]:
    """Remove narrow lines and their harmonics by zero-phase notches, along axis 0.

    Each frequency (Hz) and each of its multiples below Nyquist gets a second-order notch
    (``scipy.signal.iirnotch``, -3 dB width f / ``quality``) run forward and backward
    (``filtfilt``): no phase shift, gain 1 at 0 Hz and within 1e-3 of 1 below a tenth of the
    notched frequency.

    Returns
    -------
    (filtered values, every frequency notched, Hz)

    Raises
    ------
    RecordError
        A frequency at or above the Nyquist frequency.
    """
    frequencies = [float(f) for f in frequencies]
    values = np.asarray(values, dtype=float)
    nyquist = 0.5 * sampling_rate
    for f in frequencies:
        if not 0 < f < nyquist:
            raise RecordError(f"record.notch: {f:g} Hz is not between 0 and the Nyquist "
                              f"frequency of the record ({nyquist:g} Hz)")
    if not frequencies:
        return values, ()
    from scipy import signal

    done: list[float] = []
    for f in frequencies:
        done += [h for h in harmonics(f, sampling_rate)
                 if not any(abs(h - d) <= 1e-6 * h for d in done)]
    # about the mean, so that a large zero offset costs no precision in the filter's states
    mean = values.mean(axis=0)
    out = values - mean
    for f in done:
        b, a = signal.iirnotch(f, quality, fs=sampling_rate)
        out = signal.filtfilt(b, a, out, axis=0, method="gust") if out.shape[0] > 12 else out
    return out + mean, tuple(done)


def row_medians(rows: np.ndarray) -> np.ndarray:
    """(m,) the median of every row of ``rows`` (m, n), finite values, as ``np.median(rows,
    axis=1)`` gives it: one selection per row (the upper middle), the lower middle of an even
    count the largest value before it - a partition about two positions at once costs about
    five times one."""
    rows = np.asarray(rows, dtype=float)
    size = rows.shape[1]
    middle = size // 2
    parted = np.partition(rows, middle, axis=1)
    upper = parted[:, middle]
    if size % 2:
        return upper
    return 0.5 * (parted[:, :middle].max(axis=1) + upper)


def _neighbourhood_medians(column: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """The median of each peak's neighbourhood in ``column``: bins i-20..i+20 but its own
    i-2..i+2, cut at the ends; NaN where fewer than 8 bins remain. ``column`` (f,) or every
    gauge's spectrum (l, f) with ``peaks`` (P,) flat indices into it (gauge * f + bin): all
    peaks with a whole neighbourhood at once (gathered, one selection per row), those near
    the ends at once too (their bins off the column NaN, left out of the median)."""
    column = np.asarray(column)
    size = column.shape[-1]
    flat = column.reshape(-1)
    bins = peaks % size
    floors = np.full(peaks.size, np.nan)
    offsets = np.delete(np.arange(-20, 21), np.arange(18, 23))
    whole = (bins >= 20) & (bins + 21 <= size)
    if whole.any():
        floors[whole] = row_medians(flat[peaks[whole, None] + offsets])
    cut = np.flatnonzero(~whole)
    if cut.size:  # the neighbourhoods cut by an end, NaN where they run off it
        where = bins[cut, None] + offsets
        inside = (where >= 0) & (where < size)
        neighbours = np.where(inside, flat[np.clip(where, 0, size - 1)
                                           + (peaks[cut] - bins[cut])[:, None]], np.nan)
        counts = inside.sum(axis=1)
        enough = counts >= 8
        if enough.any():
            # the median of each row's bins on the column: sorted, the NaN last
            ordered = np.sort(neighbours[enough], axis=1)
            middle = counts[enough]
            rows = np.arange(ordered.shape[0])
            floors[cut[enough]] = 0.5 * (ordered[rows, (middle - 1) // 2]
                                         + ordered[rows, middle // 2])
    return floors


def column_ranges(values: np.ndarray, less: np.ndarray | None = None) -> np.ndarray:
    """(l,) max - min of every column of ``values`` (N, l) - less ``less`` (N, l) when
    given - along each column's own contiguous copy (a reduction down the columns of a
    row-major array runs row by row): the difference written transposed at once, one array
    of the record's size."""
    values = np.asarray(values, dtype=float)
    if less is None:
        rows = np.ascontiguousarray(values.T)
    else:
        rows = np.subtract(values.T, np.asarray(less, dtype=float).T,
                           out=np.empty(values.shape[::-1]))
    return rows.max(axis=1) - rows.min(axis=1)


def linear_detrend(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """``values`` less their least-squares straight line along ``axis`` (scipy.signal's
    "linear" detrend, in closed form: the mean and the centred ramp are orthogonal, so the
    line's two coefficients are two projections - no least-squares solve per segment)."""
    values = np.moveaxis(np.asarray(values, dtype=float), axis, -1)
    size = values.shape[-1]
    ramp = np.arange(size) - 0.5 * (size - 1)
    energy = float(ramp @ ramp)
    centred = values - values.mean(axis=-1, keepdims=True)
    if energy > 0:
        rows = centred.reshape(-1, size)  # a view: centred is a new array
        slopes = rows @ (ramp / energy)
        # the ramps taken off a few rows at a time: products of about a megabyte, reused in
        # cache instead of one as large as the record
        step = max(1, 2**17 // max(size, 1))
        for start in range(0, rows.shape[0], step):
            rows[start:start + step] -= slopes[start:start + step, None] * ramp
    return np.moveaxis(centred, -1, axis)


def welch_density(columns: np.ndarray, sampling_rate: float, segment: int,
                  most: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies (f,) Hz, one-sided power spectral density (l, f), unit^2/Hz) of every
    row of ``columns`` (l, N) by Welch's method as ``scipy.signal.welch`` computes it with
    ``nperseg=segment`` and a linear detrend per segment: periodic Hann window, half
    overlap, the segments' mean - every segment of every row detrended, windowed and
    transformed at once. ``most``: the mean of at most this many of the segments, spread
    evenly over the record (all of them when there are fewer)."""
    samples = columns.shape[1]
    step = segment - segment // 2
    count = (samples - segment) // step + 1
    chosen = slice(0, count)
    if most is not None and count > most:
        chosen = np.unique(np.round(np.linspace(0, count - 1, most)).astype(int))
        count = chosen.size
    window = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(segment) / segment)
    ramp = np.arange(segment) - 0.5 * (segment - 1)
    energy = float(ramp @ ramp)
    pieces = np.lib.stride_tricks.sliding_window_view(columns, segment, axis=1)[:, ::step]
    detrended = np.empty((columns.shape[0], count, segment))
    for row, segments in zip(detrended, pieces[:, chosen], strict=True):
        # one gauge's segments at a time (a few hundred kilobytes, kept in cache): each less
        # its least-squares line (mean and centred ramp: orthogonal, two projections), windowed
        np.subtract(segments, segments.mean(axis=1)[:, None], out=row)
        if energy > 0:
            row -= (row @ (ramp / energy))[:, None] * ramp
        row *= window
    spectra = np.fft.rfft(detrended, axis=2)
    # the segments' mean of |X|^2, as two contractions over them (no |X|^2 array)
    power = (np.einsum("lcf,lcf->lf", spectra.real, spectra.real)
             + np.einsum("lcf,lcf->lf", spectra.imag, spectra.imag)) / count
    power *= 1.0 / (sampling_rate * float(window @ window))
    if segment % 2:
        power[:, 1:] *= 2
    else:
        power[:, 1:-1] *= 2
    return np.fft.rfftfreq(segment, 1.0 / sampling_rate), power


def find_lines(values, sampling_rate: float, modes_hz=(), notched=(),
               names=None, columns=None) -> list[dict]:
    """Strong narrow lines in the spectra of the gauges, at no bridge mode and not notched.

    A line is a peak of the Welch spectrum (linear detrend per segment) at least
    ``LINE_RATIO`` times the median of its neighbourhood (+-20 bins, the peak's own +-2
    bins left out), of amplitude at least ``LINE_AMPLITUDE`` of the gauge's response range,
    above ``LINE_SEARCH_FROM`` Hz, farther than ``MODE_CLEARANCE`` (relative) from every
    bridge mode and from the notched frequencies. Multiples of a line found are folded into
    it.

    ``columns``: ``values`` transposed, one gauge a contiguous row (l, N), when made already.

    Returns
    -------
    list of dict: frequency (Hz), ratio, amplitude (SI), gauges (names), harmonics (Hz).
    """
    values = np.asarray(values, dtype=float).reshape(len(values), -1)
    samples = values.shape[0]
    names = list(names) if names is not None else [f"S{i + 1}" for i in range(values.shape[1])]
    segment = int(min(samples, max(256, 2 ** round(math.log2(2.0 * sampling_rate)))))
    if samples < 64:
        return []
    if columns is None:  # one gauge a row: every pass below along it
        columns = np.ascontiguousarray(values.T)
    freq, rows = welch_density(columns, sampling_rate, segment,  # (l, f): a gauge a row
                               LINE_SEGMENTS)
    resolution = freq[1] - freq[0]
    spreads: dict[int, float] = {}

    def spread(c: int) -> float:  # the gauge's detrended range, for its strong peaks only
        if c not in spreads:
            detrended = linear_detrend(columns[c])
            spreads[c] = float(detrended.max() - detrended.min())
        return spreads[c]

    modes = np.asarray(modes_hz, dtype=float)
    found: dict[int, dict] = {}
    inner = np.arange(3, freq.size - 3)
    clear = freq[inner] >= LINE_SEARCH_FROM
    if modes.size:
        clear &= np.min(np.abs(freq[inner, None] - modes) / modes, axis=1) > MODE_CLEARANCE
    for n in notched:
        clear &= np.abs(freq[inner] - n) > max(2 * resolution, 0.02 * n)
    # a flat gauge has no spectrum to judge (a straight line, its detrended range zero:
    # told at its strong peaks below, the few there are)
    judged = np.all(rows > 0, axis=1)
    maxima = (clear & (rows[:, inner] >= rows[:, inner - 1])
              & (rows[:, inner] >= rows[:, inner + 1]) & judged[:, None])
    gauges, at = np.nonzero(maxima)  # gauge by gauge, bins rising: the order of the loop below
    peaks = inner[at]
    floors = _neighbourhood_medians(rows, gauges * rows.shape[1] + peaks)
    heights = rows[gauges, peaks]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = np.where(floors > 0, heights / floors, np.inf)
    # a floor from fewer than 8 neighbours (NaN) judges nothing; the few peaks left are
    # looked at one by one
    strong = np.isfinite(floors) & (ratios >= LINE_RATIO)
    for c, i, floor, ratio in zip(gauges[strong], peaks[strong], floors[strong], ratios[strong],
                                  strict=True):
        if not spread(c) > 0:
            continue
        column = rows[c]
        f = freq[i]
        band = column[i - 2:i + 3]
        amplitude = math.sqrt(2.0 * max(float(np.sum(band - floor)), 0.0) * resolution)
        if amplitude < LINE_AMPLITUDE * spread(c):
            continue
        # the peak between bins: a parabola through the log power of three
        left, mid, right = np.log(column[i - 1:i + 2])
        curvature = left - 2 * mid + right
        shift = 0.5 * (left - right) / curvature if curvature < 0 else 0.0
        entry = found.setdefault(i, {"frequency": float(f + shift * resolution),
                                     "ratio": 0.0,
                                     "amplitude": 0.0, "gauges": []})
        entry["ratio"] = float(max(entry["ratio"], ratio))
        entry["amplitude"] = float(max(entry["amplitude"], amplitude))
        entry["gauges"].append(names[c])
    lines: list[dict] = []
    for i in sorted(found):
        entry = found[i]
        f = entry["frequency"]
        base = next((line for line in lines
                     if abs(f / line["frequency"] - round(f / line["frequency"]))
                     * line["frequency"] <= 1.5 * resolution), None)
        if base is not None:
            base["harmonics"].append(f)
            continue
        lines.append({**entry, "harmonics": []})
    return lines


def line_warning(lines: list[dict], notch=()) -> str:
    """The warning for lines found (see :func:`find_lines`), suggesting the notch key."""
    words = "; ".join(
        f"{line['frequency']:.1f} Hz" + (" (and " + ", ".join(f"{h:.1f}" for h in
                                                            line["harmonics"]) + " Hz)"
                                         if line["harmonics"] else "")
        + f" in {', '.join(line['gauges'])}, {10 * math.log10(line['ratio']):.0f} dB above "
        f"its neighbourhood" for line in lines)
    suggested = sorted({*map(float, notch), *(round(line["frequency"], 1) for line in lines)})
    return (f"the record has narrow lines at no bridge mode: {words}; remove them with "
            f"notch = [{', '.join(f'{f:g}' for f in suggested)}] in [record]")


# --- offset and drift -------------------------------------------------------------------------


def polynomial_columns(time, order: int, start: float, end: float) -> np.ndarray:
    """(N, order + 1) Legendre polynomials of ``time`` mapped from [start, end] onto [-1, 1]
    (well conditioned for any record length and time origin)."""
    half = 0.5 * (end - start) if end > start else 1.0
    x = (np.asarray(time, dtype=float) - 0.5 * (start + end)) / half
    return np.polynomial.legendre.legvander(x, order)


def decay_columns(time, start: float, angular_frequencies, damping_ratios) -> np.ndarray:
    """(N, 2 m) free vibration of m modes from ``start`` (s): exp(-zeta w t) cos and sin of
    the damped frequency, zero before ``start``."""
    t = np.asarray(time, dtype=float) - start
    omega = np.asarray(angular_frequencies, dtype=float)
    zeta = np.asarray(damping_ratios, dtype=float)
    envelope = np.exp(-np.outer(np.maximum(t, 0.0), zeta * omega))
    phase = np.outer(t, omega * np.sqrt(1 - zeta**2))
    columns = np.concatenate([envelope * np.cos(phase), envelope * np.sin(phase)], axis=1)
    columns[t < 0] = 0.0
    return columns


def fit_baseline(time, values, quiet, order: int = 1, angular_frequencies=(),
                 damping_ratios=()) -> np.ndarray:
    """Baseline (N, l): a polynomial of ``order`` per channel fitted on the quiet samples.

    ``quiet`` (N,) bool marks the samples on which the bridge carries no axle. Each run of
    quiet samples also gets the free vibration of the given modes (rad/s, damping ratios)
    from its start, fitted with the polynomial and not kept: the bridge rings after a vehicle
    leaves. An exact polynomial added to a quiet (or freely vibrating) signal is recovered.

    Returns the polynomial at every sample of ``time``.
    """
    return fit_quiet_baseline(time, values, quiet, order, angular_frequencies,
                              damping_ratios)[0]


def fit_quiet_baseline(time, values, quiet, order: int = 1, angular_frequencies=(),
                       damping_ratios=()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(baseline (N, l), misfit (l,), spread (l,)): :func:`fit_baseline`, the RMS of what it
    and each quiet run's free vibration leave of the quiet samples - the noise where the
    stretches are quiet, a vehicle's response where the kinematics that called them quiet
    are wrong - and the baseline's standard error at the ends of the record, ``order + 1``
    times the misfit over the root of the independent samples (the quiet samples over the
    residual's correlation time: white noise averages out, a slow response the stretch holds
    does not), at most the misfit."""
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float).reshape(time.size, -1)
    quiet = np.asarray(quiet, dtype=bool)
    from ..model.least_squares import tall_least_squares

    poly = polynomial_columns(time, order, time[0], time[-1])
    centre = values[quiet].mean(axis=0)  # about the mean: a large offset costs no precision
    edges = np.flatnonzero(np.diff(np.concatenate([[0], quiet.astype(int), [0]])))
    # each run's free vibration projected out of its rows (its amplitudes are the run's own),
    # so memory is one run's columns at a time however many runs a long record has
    designs, targets = [], []
    for begin, stop in zip(edges[::2], edges[1::2], strict=True):
        block = np.concatenate([poly[begin:stop], values[begin:stop] - centre], axis=1)
        if len(angular_frequencies):
            ring = decay_columns(time[begin:stop], time[begin], angular_frequencies,
                                 damping_ratios)
            # through the small normal matrix of the scaled columns (the SVD only when it
            # shows them nearly dependent): the ring of a run of two periods or more is
            # well conditioned
            norms = np.linalg.norm(ring, axis=0)
            norms = np.where(norms > 0, norms, 1.0)
            block = block - ring @ (tall_least_squares(ring / norms, block)[0]
                                    / norms[:, None])
        designs.append(block[:, :order + 1])
        targets.append(block[:, order + 1:])
    design, target = np.concatenate(designs), np.concatenate(targets)
    scale = np.linalg.norm(design, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    solution = tall_least_squares(design / scale, target)[0] / scale[:, None]
    # the projection is linear: the fit's residual is what the baseline and the free
    # vibration leave of the quiet samples
    residual = target - design @ solution
    misfit = np.sqrt(np.mean(residual**2, axis=0))
    from .methods.smoother import correlation_times

    taus = correlation_times(residual, np.ones(residual.shape[0], dtype=bool))
    # a Legendre fit's value at an end of its interval has (order + 1)^2 times the variance
    # of a mean over the samples: the size the threshold is judged on is the largest value
    spread = misfit * np.minimum((order + 1) * np.sqrt(taus / residual.shape[0]), 1.0)
    return poly @ solution + centre, misfit, spread


#: The constant-load fit of the baseline is not attempted above this many bytes of design
#: (a long record with many vehicles and no quiet stretch: identify windows it instead).
FIT_MEMORY = 256e6


def _range_weights(values, quantities) -> np.ndarray:
    """(l,) each channel's weight in a fit of mixed quantities: one over its range (1 for
    one quantity, or a flat channel)."""
    weight = np.ones(values.shape[1])
    if quantities is not None and len(set(quantities)) > 1:
        spread = np.ptp(values, axis=0)
        weight = 1.0 / np.where(spread > 0, spread, 1.0)
    return weight


def _shared_and_per_channel(grams, rights, squared, terms: int):
    """The normal matrix and right side of a least squares whose first columns are shared by
    every channel and whose last ``terms`` are each channel's own, from each channel's
    moments ``grams`` (l, p, p) and ``rights`` (l, p) of [shared | own] columns, the channels
    weighted by ``squared`` (l,: a channel weighted by w has its moments by w^2): the shared
    block the weighted sum, each own block on the diagonal, their couplings beside it."""
    channels = grams.shape[0]
    physical = grams.shape[1] - terms
    unknowns = physical + channels * terms
    gram = np.zeros((unknowns, unknowns))
    right = np.empty(unknowns)
    gram[:physical, :physical] = np.einsum("c,cpq->pq", squared, grams[:, :physical, :physical])
    right[:physical] = squared @ rights[:, :physical]
    for c in range(channels):
        block = slice(physical + c * terms, physical + (c + 1) * terms)
        gram[:physical, block] = squared[c] * grams[c, :physical, physical:]
        gram[block, :physical] = squared[c] * grams[c, physical:, :physical]
        gram[block, block] = squared[c] * grams[c, physical:, physical:]
        right[block] = squared[c] * rights[c, physical:]
    return gram, right


def fit_baseline_with_loads(operator, values, order: int = 1, at_rest: bool | None = None,
                            quantities=None) -> tuple[np.ndarray, np.ndarray]:
    """Baseline (N, l) estimated as nuisance parameters of the constant-load fit.

    The record is modelled as ``R(t) = sum_i P_i u_i(t) + [free vibration from the first
    sample] + b_c(t)``: the unit responses of every axle (the forward operator, free decay
    after an axle leaves included), the modal state at the first sample when the bridge is not
    at rest there (``at_rest`` None: at rest when no axle is on the span at the first sample),
    and per channel c a polynomial b_c of ``order`` in time; every sample of every channel,
    one linear least-squares problem. Mixed quantities are weighted by each channel's range.

    Returns the fitted polynomials at every sample, and the RMS misfit of the fit per channel
    (SI): what the constant-load model does not explain.
    """
    from ..model.least_squares import (
        ColumnBlocks,
        SeparableBlock,
        channel_moments,
        normal_least_squares,
    )

    values = np.asarray(values, dtype=float)
    samples, channels = values.shape
    time = operator.time
    units = operator.unit_responses()
    axles = units.shape[2]
    free = None
    if at_rest is None:
        at_rest = not operator.on_span[0].any()
    if not at_rest:
        free = SeparableBlock(*operator.free_vibration_terms())
    poly = polynomial_columns(time, order, time[0], time[-1])
    centre = np.ones(samples) @ values / samples  # the mean, as one product
    weight = _range_weights(values, quantities)  # a range: the same about the mean
    terms = order + 1
    # every channel's moments of its columns [unit and free responses | polynomial] about
    # its mean (one pass over the record, block by block): the fit's normal matrix, its
    # right side and each channel's misfit are sums and quadratic forms of them - the
    # design and the centred record are never formed, but for the refinement of an
    # ill-conditioned fit
    grams, rights, energies = channel_moments(units, free, poly, values, offset=centre,
                                              grams=operator.unit_grams())
    physical = grams.shape[1] - terms
    unknowns = physical + channels * terms
    gram, right = _shared_and_per_channel(grams, rights, weight**2, terms)
    scale = np.sqrt(np.diag(gram))
    scale = np.where(scale > 0, scale, 1.0)
    weighted = bool(np.any(weight != 1.0))

    def right_side():  # the weighted, centred record (N, l)
        target = values - centre
        return target * weight if weighted else target

    def design_blocks():
        # the weighted design [unit and free responses | one polynomial block per channel],
        # block by block (the polynomial columns of channel c meet only that channel's rows)
        scaled = units * weight[None, :, None] if weighted else units
        flat = ColumnBlocks([scaled.reshape(-1, axles)]
                            + ([] if free is None else [free.weighted(weight)]))
        return flat

    def apply(x, flat):  # design @ x, (N, l)
        x = x / scale
        coefficients = x[physical:].reshape(channels, terms).T * weight
        return flat.apply(x[:physical]).reshape(samples, channels) + poly @ coefficients

    def apply_transpose(r, flat):  # design.T @ r for r (N, l)
        on_units = flat.apply_transpose(r.reshape(-1))
        on_poly = ((poly.T @ r) * weight).T.reshape(-1)
        return np.concatenate([on_units, on_poly]) / scale

    def refinement(x):
        flat = design_blocks()
        return apply_transpose(right_side() - apply(x, flat), flat)

    def formed():
        flat = design_blocks()
        design = np.zeros((samples, channels, unknowns))
        design[:, :, :physical] = flat.formed().reshape(samples, channels, physical)
        for c in range(channels):
            design[:, c, physical + c * terms:physical + (c + 1) * terms] = poly * weight[c]
        return design.reshape(samples * channels, -1) / scale, right_side().reshape(-1)

    solution, _ = normal_least_squares(gram / np.outer(scale, scale), right / scale,
                                       refinement, formed)
    solution = solution / scale
    coefficients = solution[physical:].reshape(channels, terms)  # (l, terms)
    misfit = _misfits_from_moments(solution[:physical], coefficients, grams, rights,
                                   energies, samples)
    # the mean added through the constant Legendre column (P0 = 1): one product, no pass
    # adding a row to the record's every sample
    shifted = coefficients.T.copy()  # (terms, l)
    shifted[0] += centre
    return poly @ shifted, misfit


def _misfits_from_moments(shared, coefficients, grams, rights, energies, samples):
    """RMS misfit per channel (l,) of a fit with the ``shared`` unknowns and each channel's
    polynomial ``coefficients`` (l, terms), from the channels' moments: ||t - D z||^2 =
    t.t - 2 z.D't + z.D'D z, z a channel's unknowns."""
    channels = coefficients.shape[0]
    # only weighed against NEGLIGIBLE_BASELINE of the range: the cancellation of a near-exact
    # fit (a few eps of the energy: a misfit near 1e-8 of the RMS) is moot
    own = np.concatenate([np.broadcast_to(shared, (channels, shared.size)), coefficients],
                         axis=1)
    squares = (energies - 2 * np.einsum("cp,cp->c", own, rights)
               + np.einsum("cp,cpq,cq->c", own, grams, own))
    return np.sqrt(np.maximum(squares, 0.0) / samples)


def quiet_samples(scenario, time) -> np.ndarray:
    """(N,) True where no axle of the scenario's vehicles is on the span, ``QUIET_GUARD``
    away from every entry and exit and one fundamental period after every exit (the bridge
    rings most just after a vehicle leaves)."""
    time = np.asarray(time, dtype=float)
    busy = np.zeros(time.size, dtype=bool)
    period = 1.0 / float(scenario.bridge.frequencies[0])
    for vehicle in scenario.vehicles:
        entries = vehicle.layout.entry_times()
        exits = vehicle.layout.exit_times(scenario.bridge.span)
        for entry, leaving in zip(entries, exits, strict=True):  # axle by axle: 1-D passes
            busy |= (time >= entry - QUIET_GUARD) & (time <= leaving + QUIET_GUARD + period)
    return ~busy


def usable_quiet(scenario, time, quiet) -> tuple[np.ndarray, bool, bool]:
    """The quiet samples in runs long enough for :func:`fit_baseline`, and whether there is
    such a run before the first axle enters and after the last one leaves."""
    time = np.asarray(time, dtype=float)
    period = 1.0 / float(scenario.bridge.frequencies[0])
    edges = np.flatnonzero(np.diff(np.concatenate([[0], quiet.astype(int), [0]])))
    kept = np.zeros(time.size, dtype=bool)
    first_entry = min(float(v.layout.entry_times()[0]) for v in scenario.vehicles)
    last_exit = max(float(v.layout.exit_times(scenario.bridge.span)[-1])
                    for v in scenario.vehicles)
    before = after = False
    for begin, stop in zip(edges[::2], edges[1::2], strict=True):
        if (stop - begin >= MIN_QUIET_SAMPLES
                and time[stop - 1] - time[begin] >= MIN_QUIET_PERIODS * period):
            kept[begin:stop] = True
            before |= bool(time[stop - 1] < first_entry)
            after |= bool(time[begin] > last_exit)
    return kept, before, after


def estimate_baseline(scenario, record: Record, order: int = 1, at_rest: bool | None = None,
                      with_loads: bool = True, operator=None
                      ) -> tuple[np.ndarray, str, np.ndarray]:
    """Each gauge's zero offset and drift over the record.

    "quiet": from the quiet stretches before the first axle and after the last
    (:func:`fit_baseline`, the bridge's modes fitted with it) when the record has both (one
    is enough for an offset alone, ``order`` 0); otherwise "fit": nuisance columns of the
    constant-load fit (:func:`fit_baseline_with_loads`).

    Returns
    -------
    (baseline (N, l) SI, how, resolution (l,) SI)
        ``resolution``: below it a baseline is not told from what the estimate cannot
        separate from it - ``NEGLIGIBLE_BASELINE`` of the gauge's response range, and at
        least ``MISFIT_MULTIPLE`` times its uncertainty: for "quiet" the standard error of
        the quiet stretches' fit (their RMS residual over the root of their independent
        samples, :func:`fit_quiet_baseline`: small for noise, the RMS itself for a vehicle
        the kinematics missed), for "fit" the RMS misfit of the constant-load model (the
        vehicles' dynamic loads and the model's own error). "none": no quiet stretch on
        both sides and ``with_loads`` False (or the fit larger than ``FIT_MEMORY``); nothing
        estimated. ``operator``: the scenario's forward operator at the record's times, when
        built already (operator.make_operator).
    """
    from ..model.operator import make_operator

    time = np.asarray(record.time, dtype=float)
    values = np.asarray(record.values, dtype=float)
    kept, before, after = usable_quiet(scenario, time, quiet_samples(scenario, time))
    if (before and after) or (order == 0 and (before or after)):
        bridge = scenario.bridge
        # a baseline no larger than a few times its standard error is not told from what
        # the quiet stretches hold besides it: the noise, which averages out over their
        # samples, or a vehicle that wrong kinematics put elsewhere (swapped detectors),
        # whose slow response does not (its correlation time is the stretch's length, the
        # error its RMS). The noise's RMS itself would leave a gauge's zero of a few times
        # the noise partly in the record, and the girders' different zeros, so left, read
        # as a load across the deck off its place and a weight about 1% off
        baseline, _, spread = fit_quiet_baseline(time, values, kept, order,
                                                 bridge.angular_frequencies,
                                                 bridge.damping_ratios)
        floor = NEGLIGIBLE_BASELINE * column_ranges(values, baseline)
        return baseline, "quiet", np.maximum(floor, MISFIT_MULTIPLE * spread)
    columns = scenario.axles + 2 * scenario.bridge.modes + values.shape[1] * (order + 1)
    if not with_loads or 8.0 * values.size * columns > FIT_MEMORY:
        return np.zeros_like(values), "none", np.full(values.shape[1], np.inf)
    operator = make_operator(scenario, record) if operator is None else operator
    baseline, misfit = fit_baseline_with_loads(operator, values, order, at_rest,
                                               scenario.sensors.quantities)
    floor = NEGLIGIBLE_BASELINE * column_ranges(values, baseline)
    return baseline, "fit", np.maximum(floor, MISFIT_MULTIPLE * misfit)


def _share(estimate: np.ndarray, resolution: np.ndarray) -> np.ndarray:
    """(l,) the share of each gauge's baseline estimate (N, l) removed: none within its
    resolution, all far beyond it, ``1 - (resolution / size)^2`` between."""
    rows = np.ascontiguousarray(estimate.T)  # along each gauge's row; |x| max: no abs copy
    size = np.maximum(rows.max(axis=1), -rows.min(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(size > 0, np.clip(1.0 - (resolution / size) ** 2, 0.0, 1.0), 0.0)


def live_baseline(scenario, record: Record, order: int = 1, at_rest: bool | None = None,
                  with_loads: bool = True) -> tuple[np.ndarray, str]:
    """The baseline (N, l) to remove from each gauge, and how it was estimated.

    :func:`estimate_baseline` over the live gauges only: a dead, stuck or clipped gauge (on
    the record as measured) and a flat one (on the record with the others' baselines removed,
    sensor_checks.find_faulty_gauges) keep their record, so that the identification names
    and leaves them out as it would without conditioning, and they do not bend the others'
    constant-load fit. A soft threshold: nothing of a baseline within its resolution, all of
    one far beyond it, a share ``1 - (resolution / size)^2`` between (continuous in the data:
    a record rounded differently is weighed the same).
    """
    return _live_baseline(scenario, record, order, at_rest, with_loads)[:2]


def _live_baseline(scenario, record: Record, order: int, at_rest, with_loads: bool,
                   first: dict | None = None):
    """:func:`live_baseline`, and the faults first found on the record as given (None when
    none were looked for); ``first``: those faults when found already
    (sensor_checks.find_faulty_gauges on this scenario and record)."""
    from ..model.operator import make_operator
    from .sensor_checks import find_faulty_gauges, keep_gauges

    count = len(record.names)
    baseline = None  # (N, l), made when a share of an estimate is to go into it
    if not with_loads:
        # quiet stretches only: each gauge's baseline is its own, a faulty gauge bends no
        # other's, and the model's responses of the whole record (memory growing with its
        # vehicles) are not needed
        estimate, how, resolution = estimate_baseline(scenario, record, order, at_rest, False)
        return estimate * _share(estimate, resolution), how, None
    whole = make_operator(scenario, record)
    if first is None:
        first = find_faulty_gauges(scenario, record, whole)
    faults = {j for j, reason in first.items()
              if not reason.startswith("flat")}  # flat is judged with the offsets out
    how = "none"
    for attempt in range(2):
        live = [j for j in range(count) if j not in faults]
        if not live:
            return np.zeros((record.time.size, count)), how, first
        local, part = keep_gauges(scenario, record, live)
        # every gauge live: the same operator (it depends on the times, not the values)
        operator = whole if len(live) == count else make_operator(local, part)
        estimate, how, resolution = estimate_baseline(local, part, order, at_rest, with_loads,
                                                      operator)
        share = _share(estimate, resolution)
        if len(live) < count:
            baseline = np.zeros((record.time.size, count))
            baseline[:, live] = estimate * share
        else:  # every gauge: the estimate itself scaled in place, no copy of its size
            if share.any():
                estimate *= share
            else:  # nothing of it removed (within every gauge's resolution)
                estimate.fill(0.0)
            baseline = estimate
        if len(live) < 2:
            break
        if attempt == 0 and not baseline.any():
            # nothing removed: the live gauges' record is the one judged first, and its flat
            # gauges are those found then (among the same gauges, on the same values)
            flat = {j for j, reason in first.items() if reason.startswith("flat")}
        else:
            cleaned = replace(part, values=part.values - baseline[:, live])
            flat = {live[j] for j in find_faulty_gauges(local, cleaned, operator)}
        if not flat:
            break
        faults |= flat
        baseline[:, sorted(flat)] = 0.0
    return baseline, how, first


# --- the whole record -------------------------------------------------------------------------


def condition_record(scenario, record: Record, settings: ConditioningSettings | None = None,
                     at_rest: bool | None = None, source: str = "record",
                     detect_lines: bool = True,
                     with_loads: bool = True) -> tuple[Record, Conditioning]:
    """The record resampled, notched and freed of its offsets and drift, and what was done.

    Parameters
    ----------
    scenario : Scenario
        Bridge (modes for the line test and the quiet fit), sensors, and the vehicles'
        kinematics (when axles are on the span).
    record : Record
        Measured responses, SI; time increasing, not necessarily uniform.
    settings : ConditioningSettings, optional
        Default: the scenario's ``[record]`` keys.
    at_rest : bool or None
        For the constant-load fit of the baseline: the bridge at rest at the first sample
        (None: when no axle is on the span then).
    source : what to name in messages.
    detect_lines : look for strong lines not notched (:func:`find_lines`).
    with_loads : without quiet stretches on both sides, estimate the baseline with the
        constant-load model (:func:`fit_baseline_with_loads`); False leaves it (calibration:
        the model is what is being fitted, its errors must not go into the offsets).

    Returns
    -------
    (Record, Conditioning)
        The conditioned record (same class and extra fields as ``record``; the record itself
        when nothing changed) and the report.

    Raises
    ------
    RecordError
        A gap longer than ``max_gap_intervals`` intervals; a notch at or above Nyquist.
    """
    settings = ConditioningSettings.of(scenario) if settings is None else settings
    check_record(scenario, record, uniform=False)  # columns, NaN, coverage: the usual words
    time, values, irregular, longest = regular_time(record.time, record.values,
                                                    settings.max_gap_intervals, source)
    interval = float((time[-1] - time[0]) / (time.size - 1))
    rate = 1.0 / interval
    values, notched = notch_filter(values, rate, settings.notch)
    changed = irregular > 0 or bool(notched)
    lines: list[dict] = []
    # one gauge a contiguous row, for the line search and the faulty-gauge checks alike
    columns = (np.ascontiguousarray(values.T)
               if detect_lines or (settings.remove_offsets and scenario.vehicles) else None)
    if detect_lines:
        lines = find_lines(values, rate, scenario.bridge.frequencies, notched, record.names,
                           columns)
    count = values.shape[1]
    offsets, drifts = np.zeros(count), np.zeros(count)
    removed = np.zeros(count, dtype=bool)
    how = "off"
    conditioned = replace(record, time=time, values=values) if changed else record
    faults = first = None
    if settings.remove_offsets and scenario.vehicles:
        if with_loads:  # the gauges judged on the record as given, from its rows made above
            from ..model.operator import make_operator
            from .sensor_checks import find_faulty_gauges

            first = find_faulty_gauges(scenario, conditioned,
                                       make_operator(scenario, conditioned), columns)
        del columns  # not held through the baseline's fit
        baseline, how, faults = _live_baseline(scenario, conditioned, settings.drift_order,
                                               at_rest, with_loads, first)
        removed = (np.ascontiguousarray(baseline.T).any(axis=1)  # along each gauge's row
                   if baseline.any() else np.zeros(count, dtype=bool))
        if removed.any():
            values = values - baseline
            conditioned = replace(record, time=time, values=values)
            faults = None  # judged on the record before: not this one
        offsets, drifts = baseline[0], baseline[-1] - baseline[0]
    report = Conditioning(tuple(record.names), interval, irregular, longest, notched, how,
                          offsets, drifts, removed, tuple(lines), faults)
    return conditioned, report


def conditioning_warnings(report: Conditioning, notch=(), source: str = "record") -> list[str]:
    """The warnings a conditioning gives: resampled steps, lines found."""
    notes = []
    if report.irregular_steps:
        notes.append(f"{source}: {report.irregular_steps} irregular time steps (the longest "
                     f"{report.largest_step:.6g} s, {report.largest_step / report.interval:.3g}"
                     f" intervals of {report.interval:.6g} s) resampled onto the uniform grid "
                     "by cubic interpolation")
    if report.lines:
        notes.append(line_warning(list(report.lines), notch))
    return notes
