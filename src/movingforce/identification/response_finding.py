"""Vehicles whose axles the record cannot resolve, found from their whole response.

The axle finder (:mod:`.axle_finding`) sees axles by their sharp signatures, the steps of
shear and reaction gauges and the kinks of moment, strain and deflection gauges. A kink's
spike is P v / rate in the second difference, against a noise that grows with the response's
peak: a 600 t train on a 47 m span read at 100-250 Hz by strain gauges puts each axle's kink
at a few hundredths of the noise, and the finder sees nothing. The train's smooth response is
far above the noise, and it measures the speed, the direction and the gross on its own.

At a direction s and speed v a vehicle is a load q(tau) >= 0 entering the span at times tau,
and gauge c reads the convolution y_c(t) = sum_tau q(tau) u_c(t - tau), u_c the gauge's
response to 1 N entering at 0 (the forward operator's: dynamics and static correction
included). The record is first low-passed, zero phase, to half the fundamental frequency
(the static part and the first mode's quasi-static response: dynamic loads and the modes'
ringing are left out) and decimated; the templates are filtered alike. Per stretch of record
that no detected vehicle explains (an event: a channel's low-passed reading moving faster
than its noise does, which offsets and a logger's drift do not):

1. the loads on a grid of entry times are the non-negative least squares fit (each channel
   weighed by its noise, on the drift-free readings), and its misfit is the
   profile likelihood of (s, v). A speed other than the vehicle's cannot fit every gauge:
   each sees an axle for L / v, and gauges at other positions see it at other times;
2. the speed of least misfit, each direction, on a geometric grid, then refined (bounded
   scalar search on log v); its spread from the profile's curvature, the misfit's variance
   taken from its own size and its samples' correlation (the channels' integrated
   autocorrelation time: effective samples);
3. the direction: the one of least misfit, determined only when the other one's misfit is a
   likelihood ratio of ``DIRECTION_CHI2`` or more above it (gauges placed symmetrically about
   mid-span cannot tell the directions apart: the finding says so);
4. a vehicle only if its fit beats the offsets alone by the penalty of every speed,
   direction and load searched; its loads lumped into groups (runs of positive loads, merged
   closer than the traffic's closest axles): the group loads sum to the gross, their
   positions are the loads' centroids, and the axles within are not resolved. Groups farther
   apart than the traffic's farthest consecutive axles are vehicles following each other;
5. two vehicles on the span at once (meeting, or one overtaking): where one vehicle's constant
   loads leave more of the event unexplained than a vehicle's dynamic loads could
   (``SECOND_VEHICLE_SHARE``), a second is searched (its direction and speed, with the
   first's loads fitted alongside; then each speed in turn with the other's, until neither
   moves), and kept
   only if the record prefers it by the penalty of its search and its loads.

Vehicles that the axle finder found by kinks are claims here: constant loads at their axles
must explain the event's whole response within what dynamic loads leave (``CLAIM_SHARE``,
with no more vehicles than the free fit needs) or as well as the free loads do (less the
free loads' penalty and the searches of each side's vehicles), or the event's vehicles found
here replace them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.measure import robust_sigma
from ..model.operator import unit_load_response
from ..model.vehicles import DIRECTIONS

#: The record is low-passed to this share of the fundamental frequency.
CUTOFF_FRACTION = 0.5
#: ... and decimated to at least this many times the cutoff (the zero-phase filter's response
#: there is below 1e-3: no aliasing into the band).
DECIMATED_RATE_FACTOR = 5.0
#: Butterworth order of the low-pass (run forwards and backwards: twice the attenuation).
FILTER_ORDER = 4
#: A sample belongs to an event when a channel's low-passed reading moves this many times
#: faster than its noise does.
EVENT_Z = 6.0
#: Fundamental periods of record either side of an event that its fit reads (besides the
#: leads of its loads): the quiet samples pin every channel's offset and drift.
QUIET_PERIODS = 5.0
#: Entry-time unknowns of one event's fit, at most (the grid is coarsened to fit) ...
MAX_LOADS = 300
#: ... and elements of its design matrix (rows x unknowns: 32 MB of float64), at most.
MAX_DESIGN = 4_000_000
#: The loads of an event enter from this share of a crossing before its first sample beyond
#: the noise to this share of a crossing before its last (a response rises from the entry).
ENTRY_LEAD, EXIT_LEAD = 0.3, 0.7
#: Speeds of the coarse grid: consecutive ones in this ratio.
COARSE_RATIO = 1.08
#: The directions are told apart when the other one's misfit is at least this likelihood
#: ratio (chi-square, 1 degree of freedom, 0.1%) above the best one's.
DIRECTION_CHI2 = 10.8
#: A speed within this ratio of an end of the range searched is at the search limit.
LIMIT_RATIO = 1.002
#: A vehicle's dynamic loads (a tenth of its weight, about the most a road's roughness
#: drives) leave at most this share of its event's response unexplained by constant loads:
#: where more is left, a second vehicle on the span at once is tried (and the penalised
#: likelihood decides).
SECOND_VEHICLE_SHARE = 0.01
#: Vehicles found by their axles' kinks (claims) that leave at most this share of an event's
#: response unexplained by constant loads are held whatever the free loads gain: a truck
#: bouncing on a class B road leaves 1.3-2% (its dynamic loads up to a sixth of its weight;
#: a fifth leaves 4%), a phantom at a wrong speed most of its event.
CLAIM_SHARE = 0.04
#: Two vehicles' speeds are refined in turn, each with the other's loads fitted alongside,
#: at most this many rounds, until neither moves by this share.
PAIR_ROUNDS, PAIR_TOLERANCE = 6, 5e-4


@dataclass(frozen=True)
class ResponseFit:
    """One vehicle found from its whole response: direction (+1/-1), speed (m/s) and its
    standard deviation, the load groups' entry times (s) and loads (N, summing to the
    gross), whether the direction is determined (and the likelihood ratio that says so), and
    whether the speed is at a limit of the range searched."""

    direction: int
    speed: float
    speed_std: float
    entries: np.ndarray
    loads: np.ndarray
    direction_ratio: float
    at_limit: bool
    #: indices (into ``claims``) of the vehicles found by their axles that this one replaces:
    #: the whole response rejected them
    replaces: tuple[int, ...] = ()

    @property
    def direction_determined(self) -> bool:
        return self.direction_ratio >= DIRECTION_CHI2


def _lowpass(rate: float, cutoff: float):
    from scipy import signal

    return signal.butter(FILTER_ORDER, cutoff / (0.5 * rate), output="sos")


def _filtered(sos, values: np.ndarray) -> np.ndarray:
    from scipy import signal

    pad = min(values.shape[0] - 1, 3 * (2 * sos.shape[0] + 1) * 8)
    return signal.sosfiltfilt(sos, values, axis=0, padlen=max(pad, 0))


def _noise_gains(sos, factor: int, interval: float, size: int = 4096) -> tuple:
    """(value, slope /s) RMS gains of the low-pass (forwards and backwards) on white noise of
    unit variance: of a filtered sample, and of the central difference of the decimated
    samples (a sample ``factor`` fine intervals of ``interval`` s either side)."""
    impulse = np.zeros(size)
    impulse[size // 2] = 1.0
    h = _filtered(sos, impulse)
    slope = (np.roll(h, -factor) - np.roll(h, factor)) / (2 * factor * interval)
    return float(np.sqrt(np.sum(h ** 2))), float(np.sqrt(np.sum(slope ** 2)))


def _events(time, excess, gap: float) -> list[tuple[int, int]]:
    """(first, last) sample indices of the stretches where ``excess`` (N,) is set, merged
    across gaps shorter than ``gap`` s."""
    index = np.flatnonzero(excess)
    if not index.size:
        return []
    interval = float(time[1] - time[0])
    splits = np.flatnonzero(np.diff(index) * interval > gap)
    starts = np.concatenate(([index[0]], index[splits + 1]))
    ends = np.concatenate((index[splits], [index[-1]]))
    return [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


class _EventFit:
    """The non-negative loads of one event at any direction and speed (steps 1-2)."""

    def __init__(self, bridge, quantities, positions, neutral_axis_distance,
                 static_correction, fine_interval, sos, factor, time, values, weights):
        """The event's decimated ``time`` (s) and low-passed ``values`` (N, l), each channel
        weighed by ``weights`` (l,: one over its low-passed noise); the record's own
        ``fine_interval`` (s), its low-pass ``sos`` and the decimation ``factor``."""
        self.bridge, self.quantities, self.positions = bridge, quantities, positions
        self.neutral_axis_distance, self.static_correction = (neutral_axis_distance,
                                                              static_correction)
        self.fine_interval = float(fine_interval)
        self.sos, self.factor = sos, factor
        self.time, self.values, self.channel_weights = time, values, weights
        self.interval = self.factor * self.fine_interval
        # an offset and a drift per channel over the window, eliminated (rows channel-major)
        x = (self.time - self.time[0]) / max(float(np.ptp(self.time)), 1e-9)
        nuisance = np.kron(np.eye(weights.size), np.column_stack((np.ones_like(x), x)))
        self.nuisance, _ = np.linalg.qr(nuisance)
        self.target = self.project((self.values * weights).T.reshape(-1))

    def project(self, rows: np.ndarray) -> np.ndarray:
        """``rows`` (channel-major, any columns) less their offsets and drifts."""
        return rows - self.nuisance @ (self.nuisance.T @ rows)

    def template(self, direction: int, speed: float, phases=(0,)) -> tuple[dict, int]:
        """({phase: (M, l) the low-passed response to 1 N entering at the template's sample
        ``before``, decimated from ``phase`` fine samples after the entry}, ``before``): the
        zero-phase filter spreads the entry's step both ways, so the template starts that
        many decimated samples before the entry."""
        duration = self.bridge.span / speed + 3.0 / float(self.bridge.frequencies[0])
        # zeros on both sides, longer than the filter's transient (its padding)
        lead = 3 * self.factor * 8
        steps = int(np.ceil(duration / self.fine_interval)) + 1
        unit = unit_load_response(self.bridge, direction, speed,
                                  np.arange(steps) * self.fine_interval, self.quantities,
                                  self.positions, self.static_correction,
                                  self.neutral_axis_distance)
        padded = np.vstack((np.zeros((lead, unit.shape[1])), unit,
                            np.zeros((lead, unit.shape[1]))))
        smooth = _filtered(self.sos, padded)
        # sample k of the decimated template is the response k decimated samples after the
        # entry; what the zero-phase filter moves before the entry is kept
        before = lead // self.factor
        start = lead - before * self.factor
        return {p: smooth[start + p::self.factor] for p in phases}, before

    def entries(self, speed: float, first: float, last: float) -> np.ndarray:
        """Entry times (s) on the decimated grid, coarsened to MAX_LOADS: from ENTRY_LEAD of
        a crossing before the event's ``first`` sample (s) to ``EXIT_LEAD`` of one before its
        ``last`` (a load entering earlier or later would have shown outside the event)."""
        crossing = self.bridge.span / speed
        # on the window's own grid: a whole number of decimated samples from its first
        start = self.time[0] + np.floor((first - ENTRY_LEAD * crossing - self.time[0])
                                        / self.interval) * self.interval
        count = int(np.floor((last - EXIT_LEAD * crossing - start) / self.interval)) + 1
        count = max(count, 1)
        most = min(MAX_LOADS, MAX_DESIGN // max(self.target.size, 1))
        stride = max(1, int(np.ceil(count / max(most, 1))))
        return start + np.arange(0, count, stride) * self.interval

    def design(self, direction, speed, entries) -> np.ndarray:
        """(rows, k) weighted, projected columns of 1 N entering at each of ``entries`` (s):
        off the window's grid, the template is the one decimated from the nearest fine
        sample (the record's own rate) after the entry."""
        steps = (self.time[0] - entries) / self.interval
        whole = np.floor(steps + 1e-9)
        # an entry between the window's samples: its response reaches them that many fine
        # samples later
        phase = np.rint((steps - whole) * self.factor).astype(int)
        whole = whole.astype(int) + phase // self.factor
        phase = phase % self.factor
        templates, before = self.template(direction, speed, tuple(np.unique(phase)))
        n, channels = self.time.size, len(self.quantities)
        columns = np.zeros((channels, n, entries.size))
        for j, (shift, p) in enumerate(zip(whole, phase, strict=True)):
            template = templates[p]
            # the window's sample i is template sample i + shift (+ what precedes the entry)
            low = max(0, -(shift + before))
            high = min(n, template.shape[0] - shift - before)
            if high > low:
                columns[:, low:high, j] = template[low + shift + before:high + shift
                                                   + before].T
        columns *= self.channel_weights[:, None, None]
        return self.project(columns.reshape(channels * n, -1))

    def misfit(self, direction, speed, entries, held=None):
        """(weighted residual sum of squares, loads N) of the non-negative fit of loads at
        ``entries``, with those of the ``held`` columns (rows, k: other vehicles' designs,
        their loads last in the result) fitted with them."""
        columns = self.design(direction, speed, entries)
        if held is not None:
            columns = np.hstack((columns, held))
        return _nonnegative_fit(columns, self.target)


def _nonnegative_fit(columns: np.ndarray, target: np.ndarray) -> tuple[float, np.ndarray]:
    """(residual sum of squares, loads) of ``target`` by non-negative least squares on
    ``columns``, each scaled to unit norm for the solve (a column of zeros gets no load)."""
    from scipy.optimize import nnls

    scale = np.sqrt(np.sum(columns ** 2, axis=0))
    usable = scale > 0
    loads = np.zeros(columns.shape[1])
    if not usable.any():
        return float(np.sum(target ** 2)), loads
    solved, norm = nnls(columns[:, usable] / scale[usable], target,
                        maxiter=50 * columns.shape[1])
    loads[usable] = solved / scale[usable]
    return float(norm ** 2), loads


def _best_speed(fit: _EventFit, direction, low, high, first, last, held=None):
    """(misfit, speed, loads, entries, curvature of the misfit in log speed) of the least
    misfit at ``direction`` within [low, high] m/s, with the ``held`` columns (another
    vehicle's, see :meth:`_EventFit.misfit`) fitted alongside: their loads end ``loads``."""
    from scipy.optimize import minimize_scalar

    grid = np.exp(np.arange(np.log(low), np.log(high) + 1e-12, np.log(COARSE_RATIO)))
    grid = np.unique(np.append(grid, high))
    coarse = [fit.misfit(direction, v, fit.entries(v, first, last), held)[0] for v in grid]
    best = int(np.argmin(coarse))
    entries = fit.entries(grid[max(best - 1, 0)], first, last)  # the grid of the slowest
    lo, hi = np.log(grid[max(best - 1, 0)]), np.log(grid[min(best + 1, grid.size - 1)])
    if hi > lo:
        result = minimize_scalar(lambda u: fit.misfit(direction, np.exp(u), entries, held)[0],
                                 bounds=(lo, hi), method="bounded",
                                 options={"xatol": 1e-4})
        u = float(result.x)
    else:
        u = lo
    rss, loads = fit.misfit(direction, np.exp(u), entries, held)
    h = 0.003
    around = [fit.misfit(direction, np.exp(u + d), entries, held)[0] for d in (-h, h)]
    curvature = (around[0] - 2 * rss + around[1]) / h**2
    return rss, float(np.exp(u)), loads, entries, curvature


def _groups(entries, loads, speed, min_spacing, min_load):
    """(entry times, loads) of the runs of positive loads, merged closer than
    ``min_spacing`` m. A group lighter than ``min_load`` N or a quarter of the median group
    (the fit's small loads at the ends of the event, where the model's error sits) is not a
    group: its load is shared by the others in proportion, so that they keep the gross."""
    positive = np.flatnonzero(loads > 1e-9 * max(float(loads.max()), 1e-300))
    if not positive.size:
        return np.array([]), np.array([])
    gap = min_spacing / speed
    runs = np.split(positive, np.flatnonzero(np.diff(entries[positive]) > gap) + 1)
    times = np.array([float(np.average(entries[r], weights=loads[r])) for r in runs])
    weights = np.array([float(loads[r].sum()) for r in runs])
    kept = weights >= max(min_load, 0.25 * float(np.median(weights)))
    if not kept.any():
        kept = weights == weights.max()
    return times[kept], weights[kept] * (weights.sum() / weights[kept].sum())


def find_by_response(bridge, time, values, quantities, positions, neutral_axis_distance=None,
                     *, directions=DIRECTIONS, speeds=(3.0, 50.0), static_correction=True,
                     min_spacing: float = 0.8, max_spacing: float = 12.0,
                     max_length: float = 108.0, min_load: float = 9.81e3,
                     claims=()) -> list[ResponseFit]:
    """The vehicles of the record's events that the ``claims`` there do not explain (see
    the module docstring).

    Parameters
    ----------
    bridge : Beam or FiniteElementBeam
    time : (N,) s, uniform; values : (N, l) the detecting channels' readings (SI units)
    quantities, positions : one per channel (m); neutral_axis_distance : m, strain gauges
    directions : the directions the site carries; speeds : (low, high) m/s searched
    min_spacing : m, a group of loads closer to the next one joins it
    max_spacing : m, groups farther apart are two vehicles (following at one speed)
    max_length : m, the longest vehicle: an event's loads reach this far
    min_load : N, a vehicle lighter than this is none, a group lighter joins a neighbour
    claims : (direction +1/-1, speed m/s, axle entry times s) of vehicles found by their
        axles' kinks. An event they reach is searched all the same, and they are tested
        against it (see the module docstring: within what dynamic loads leave, or as well
        as the free loads do, less their penalty). Rejected, the
        event's vehicles are returned naming them (``ResponseFit.replaces``); held, the
        event is theirs. Kinks at a few times the noise of a second difference are as
        often the vehicles' own bounce or the bridge's ringing as axles.

    Returns
    -------
    list of ResponseFit, in entry order.
    """
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float).reshape(time.size, -1)
    rate = (time.size - 1) / (time[-1] - time[0])
    f1 = float(bridge.frequencies[0])
    cutoff = min(CUTOFF_FRACTION * f1, 0.2 * rate)
    factor = max(1, int(rate // (DECIMATED_RATE_FACTOR * cutoff)))
    if time.size < 16 * factor:
        return []
    sos = _lowpass(rate, cutoff)
    noise = robust_sigma(np.diff(values, axis=0)) / np.sqrt(2.0)
    noise = np.where(noise > 0, noise, np.inf)
    value_gain, slope_gain = _noise_gains(sos, factor, 1.0 / rate)
    smooth = _filtered(sos, values - np.median(values, axis=0))[::factor]
    coarse_time = time[::factor]
    # a vehicle's response moves; offsets and a logger's drift do not (at this scale)
    slope = np.gradient(smooth, coarse_time, axis=0)
    excess = np.any(np.abs(slope) > EVENT_Z * slope_gain * noise, axis=1)
    noise = noise * value_gain
    low, high = map(float, speeds)
    period = 1.0 / f1
    # a vehicle's reading moves until it has left; a pause of two crossings at the highest
    # speed is between vehicles (those closer are told apart by their axles' gaps)
    events = _events(coarse_time, excess, 2.0 * bridge.span / high)
    allowed = [1 if d == DIRECTIONS[0] else -1 for d in directions]
    found = []
    claims = [(int(d), float(v), np.asarray(e, dtype=float).reshape(-1)) for d, v, e in claims]
    # a claim's crossing, a period before and its ringing after: the events it may explain
    reach = [(e[0] - period, e[-1] + bridge.span / v + QUIET_PERIODS * period) if e.size
             else (np.inf, -np.inf) for _, v, e in claims]
    for first, last in events:
        t0, t1 = coarse_time[first], coarse_time[last]
        if (t1 - t0) * low > bridge.span + max_length:
            continue  # longer than the longest vehicle at the slowest speed: not one vehicle
        near = [i for i, (a, b) in enumerate(reach) if a <= t1 and b >= t0]
        # quiet record either side pins each channel's offset and drift
        inside = ((coarse_time >= t0 - ENTRY_LEAD * bridge.span / low - QUIET_PERIODS * period)
                  & (coarse_time <= t1 + QUIET_PERIODS * period))
        fit = _EventFit(bridge, quantities, positions, neutral_axis_distance,
                        static_correction, 1.0 / rate, sos, factor, coarse_time[inside],
                        smooth[inside], 1.0 / noise)
        found += _event_vehicles(fit, allowed, low, high, t0, t1, min_spacing, max_spacing,
                                 min_load, {i: claims[i] for i in near})
    return sorted(found, key=lambda f: f.entries[0])


def _claimed_misfit(fit: _EventFit, claims: dict) -> tuple[float, int]:
    """(weighted residual sum of squares, loads fitted) of constant non-negative loads at
    the ``claims``' axles (their directions, speeds and entry times held)."""
    columns = np.hstack([fit.design(d, v, e) for d, v, e in claims.values()])
    rss, loads = _nonnegative_fit(columns, fit.target)
    return rss, int(np.count_nonzero(loads))


def _misfit_scale(fit: _EventFit, residual, unknowns: int) -> tuple[float, float]:
    """(variance of the misfit per effective sample, effective samples) of ``residual``
    (the weighted rows, channel-major) with ``unknowns`` loads fitted."""
    from .methods.smoother import correlation_time

    rows = residual.size
    # the channels' rows are channel-major: each channel's run its own column
    by_channel = residual.reshape(fit.channel_weights.size, -1).T
    effective = rows / correlation_time(by_channel, np.ones(by_channel.shape[0], bool))
    variance = float(residual @ residual) / max(rows - unknowns - fit.nuisance.shape[1], 1)
    # per effective sample: a correlated misfit carries less evidence than its rows
    return variance * rows / max(effective, 1.0), effective


def _event_vehicles(fit: _EventFit, allowed, low, high, t0, t1, min_spacing, max_spacing,
                    min_load, claims=None) -> list[ResponseFit]:
    """One event's vehicles (steps 2-5 of the module docstring): none, one, several
    following each other at one speed, or two on the span at once; none where the
    ``claims`` ({index: (direction, speed, entries)}) explain it as well, less the free
    loads' penalty."""
    null = float(np.sum(fit.target ** 2))
    best = {s: _best_speed(fit, s, low, high, t0, t1) for s in allowed}
    direction = min(best, key=lambda s: best[s][0])
    rss, speed, loads, entries, curvature = best[direction]
    positive = int(np.count_nonzero(loads))
    scale, effective = _misfit_scale(
        fit, fit.target - fit.design(direction, speed, entries) @ loads, positive)
    # the speeds, directions and entry times searched: the evidence a chance fit finds
    search = 2.0 * np.log(fit.time.size * len(allowed) * np.log(high / low)
                          / np.log(COARSE_RATIO))
    if ((null - rss) / scale < positive * np.log(max(effective, 2.0)) + search
            or loads.sum() < min_load):
        return []
    other = [best[s][0] for s in allowed if s != direction]
    ratio = float((min(other) - rss) / scale) if other else np.inf
    vehicles = [(direction, speed, _speed_std(speed, scale, curvature), entries, loads,
                 ratio)]
    if rss > SECOND_VEHICLE_SHARE * null:
        pair = _two_vehicles(fit, vehicles[0], allowed, low, high, t0, t1, rss, positive,
                             search, min_load)
        if pair is not None:
            vehicles, rss, positive, scale, effective = pair
    claims = claims or {}
    if claims:
        claimed, axles = _claimed_misfit(fit, claims)
        # held if they are no more vehicles than the free fit needs and explain the event
        # within what dynamic loads leave, or if the free loads' extra unknowns do not pay
        # their evidence (each side's vehicles paid a search: the kinks' or this one)
        if ((claimed <= CLAIM_SHARE * null and len(claims) <= len(vehicles))
                or (claimed - rss) / scale < (positive - axles) * np.log(max(effective, 2.0))
                + (len(vehicles) - len(claims)) * search):
            return []
    out = []
    for direction, speed, speed_std, entries, loads, ratio in vehicles:
        times, groups = _groups(entries, loads, speed, min_spacing, min_load)
        at_limit = bool(speed <= low * LIMIT_RATIO or speed >= high / LIMIT_RATIO)
        # vehicles following each other in one event: groups farther apart than one
        # vehicle's axles may be are the next vehicle's
        parts = np.split(np.arange(times.size),
                         np.flatnonzero(np.diff(times) * speed > max_spacing) + 1)
        out += [ResponseFit(direction, speed, speed_std, times[p], groups[p], ratio,
                            at_limit, tuple(claims))
                for p in parts if groups[p].sum() >= min_load]
    return out


def _speed_std(speed: float, scale: float, curvature: float) -> float:
    """m/s, from the misfit's curvature in log speed (its variance ``scale``)."""
    return float(speed * np.sqrt(2.0 * scale / curvature)) if curvature > 0 else float("nan")


def _two_vehicles(fit: _EventFit, first, allowed, low, high, t0, t1, rss, positive, search,
                  min_load):
    """Step 5: the event as two vehicles on the span at once (each direction or both, at
    their own speeds): (the two, misfit, loads fitted, misfit scale, effective samples), or
    None when the record does not prefer them by the penalty of the
    second's search and its loads. The second is searched with the first's loads fitted
    alongside, then each speed in turn with the other's loads fitted alongside (each within
    a coarse step of where it was) until neither moves (``PAIR_ROUNDS``,
    ``PAIR_TOLERANCE``)."""
    d1, v1, _, e1, _, _ = first
    held = fit.design(d1, v1, e1)
    second = {s: _best_speed(fit, s, low, high, t0, t1, held) for s in allowed}
    d2 = min(second, key=lambda s: second[s][0])
    _, v2, _, e2, _ = second[d2]
    for _ in range(PAIR_ROUNDS):  # coordinate descent on the two speeds
        before = (v1, v2)
        held = fit.design(d2, v2, e2)
        _, v1, _, e1, curvature1 = _best_speed(
            fit, d1, max(low, v1 / COARSE_RATIO), min(high, v1 * COARSE_RATIO), t0, t1, held)
        held = fit.design(d1, v1, e1)
        rss2, v2, both, e2, curvature2 = _best_speed(
            fit, d2, max(low, v2 / COARSE_RATIO), min(high, v2 * COARSE_RATIO), t0, t1, held)
        if max(abs(v1 / before[0] - 1), abs(v2 / before[1] - 1)) < PAIR_TOLERANCE:
            break
    loads2, loads1 = both[:e2.size], both[e2.size:]
    if (v2 <= low * LIMIT_RATIO or v2 >= high / LIMIT_RATIO
            or (d2 == d1 and abs(np.log(v2 / v1)) < np.log(COARSE_RATIO))):
        # at a search limit, or as fast as the first the same way: the first's own
        # dynamic loads, not a vehicle
        return None
    held = fit.design(d2, v2, e2)
    unknowns = int(np.count_nonzero(both))
    residual = fit.target - fit.design(d1, v1, e1) @ loads1 - held @ loads2
    scale, effective = _misfit_scale(fit, residual, unknowns)
    if ((rss - rss2) / scale < (unknowns - positive) * np.log(max(effective, 2.0)) + search
            or min(loads1.sum(), loads2.sum()) < min_load):
        return None
    other = [second[s][0] for s in allowed if s != d2]
    ratio2 = float((min(other) - second[d2][0]) / scale) if other else np.inf
    # the first's direction told again with the second's loads fitted alongside
    other = [_best_speed(fit, s, low, high, t0, t1, held)[0] for s in allowed if s != d1]
    ratio1 = float((min(other) - rss2) / scale) if other else np.inf
    return ([(d1, v1, _speed_std(v1, scale, curvature1), e1, loads1, ratio1),
             (d2, v2, _speed_std(v2, scale, curvature2), e2, loads2, ratio2)],
            rss2, unknowns, scale, effective)
