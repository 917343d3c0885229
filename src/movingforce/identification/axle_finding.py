"""Vehicles found from the bridge's response alone: direction, speed, axles (nothing on the road).

Bridge weigh-in-motion free of axle detectors finds the axles in gauges with sharp axle
signatures. A gauge's static influence line tells where they are: a shear gauge's reading
steps by +1 N per N as a load passes it left to right, a support reaction's by +-1 at the
support, a moment's or strain's slope jumps under the gauge (:func:`axle_signatures`). An
axle crossing in direction s (+1 left to right, -1 right to left) at speed v thus puts a
spike of known sign into the m-th time derivative of the reading (m = 1 for a step, 2 for a
kink) at the time it passes
each signature's position. Vehicles are found in four steps:

1. Detection. Every channel's m-th difference (a kink's second difference prewhitened by
   its own AR model: it sits in coloured noise) is normalised by its robust noise (a
   z-score; spikes are rare) and signed so that an axle's spike is positive. The signatures
   at one place (a moment gauge's kinks at a support, several gauges' there) are one score,
   their z-scores weighed by their spikes' sizes in noise units (the matched test: a
   gauge's kink at the far support, a quarter of the one under it, no longer vetoes the
   axle alone). For every direction and speed of a geometric grid the places' scores are
   read at the times one axle reaches them from the entry support. An axle is there only if
   every place saw it (an intersection-union test, each at least ``PRESENCE_Z``: one
   channel's spike never passes for an axle at any speed); there the statistic is their
   combined z-score. Its largest value over speeds and times is the strongest axle of the
   record (coarse to fine: on every ``COARSE``-th speed with the scores widened by the
   lag's change over a coarse step, then the fine grid around the best few). The vehicle's
   speed is then the one at which the statistic's energy over the vehicle's reach is
   largest (every axle aligned at every section), the lag between the sections, searched
   coarse to fine as well. The grid reaches ``SEARCH_MARGIN`` beyond the speeds allowed, so
   that a vehicle just outside them is still found, and then reported at the limit.
2. Candidates. At that direction and speed the statistic's peaks above ``CANDIDATE_Z``
   (where every place but one sees the axle: the vehicle is detected already)
   within the farthest spacing of each other (:data:`AXLE_RULES` of the traffic: a road
   vehicle's or a train's) are the candidate axles of one vehicle; their spikes (and the
   detection's own, unless the speed went to a stronger vehicle close behind it, which then
   no longer outweighs it) are masked and the next vehicle sought, until none reaches
   ``DETECTION_Z`` (the statistic kept: only the entries whose readings a mask cleared
   are computed again). A detection below ``LEFTOVER_RATIO`` of a stronger vehicle's, within its
   crossing, is what that vehicle's steps leave beyond the mask, and is not fitted.
3. Model selection and maximum likelihood. The detecting channels in the vehicle's window
   are fitted by the response model (the forward operator's response to a unit constant
   load, dynamics and static correction included, shifted to each axle's entry time; a
   constant load per axle and an offset per channel are linear): k axles, k from the
   candidates less the rules' ``dropped`` (all of a road vehicle's) to all, the richest
   first, started at the k strongest, each within half the closest spacing of its detection,
   fitted by least squares (channels weighed by their noise), until two consecutive counts
   are ``BIC_STOP`` above the best. The number of axles is the one of least BIC. Its
   likelihood is that of autoregressive errors (AR(2) per channel, fitted to the richest
   model's residual): model error is smooth, its samples are not independent, and the
   innovations weigh the sharp misfit of a missing axle over the smooth misfit of the
   dynamics. Fits with a non-positive load or two axles closer than ``MIN_AXLE_SPACING`` are
   not admissible, and no axle at all (offsets only) is a model too (its likelihood at its
   own AR errors): a group of spikes that no vehicle explains better, by the multiplicity of
   the search (2 log of the samples, speeds and directions tried), is none. The chosen model
   is refined with the speed free within ``SPEED_BAND`` of the detection's (the lag of the
   sharp signatures measures it; the smooth parts of the response, under dynamic axle loads,
   would trade it away), by maximum likelihood under the same AR errors: generalised least
   squares of the innovations, continuous in speed and entry times (templates at
   ``OVERSAMPLING`` times the rate, interpolated). Ordinary least squares would let the
   smooth misfit of the dynamics (many samples) outweigh the few samples of the steps and
   place them to a sample only; the AR filter, close to a second difference for a smooth
   misfit, weighs the steps, and the fit places them between samples through the phases at
   which the detecting positions see each axle. The spreads of speed, entry time and
   spacings come from the curvature (inverse Gauss-Newton Hessian, scaled by the
   innovations' variance) plus the floor of point sampling (a step anywhere within its
   sample: dt^2 / 12 per detecting position). A speed at the edge of the range searched is
   the finding "speed at the search limit".
4. Vehicles together. Every vehicle is fitted first with all its candidates, then its axle
   count chosen again with all the others' fitted responses subtracted, then once more from
   there: vehicles on the span together are told apart. A fit whose every axle is lighter
   than the site's ``[checks] min_axle_weight`` (1 t by default) is what another vehicle's
   misfit at its steps leaves, not a vehicle, and is dropped. A fit asked again with the
   same start and values is not redone; a group no vehicle explained is tried again only
   when the others' vehicles change.
5. Resolution. A fit whose heaviest axle's own spikes cannot start a detection
   (``DETECTION_Z`` combined, ``PRESENCE_Z`` at every place; its spike P / dt, or P v / dt
   for a kink, at the highest the whitening and the triangle make of it, in each place's
   noise units) was not started by its own axles: the bridge's ringing or noise aligned at
   some speed. It is kept with the finding "axles not resolved" and no spreads: kinks on
   longer spans, where the response's peak, and with it the noise, grows and the kink P v
   does not.
6. The whole response. With kinks only, what no resolved axle explains (a stretch of record
   moving faster than its noise does, or a fit marked in step 5) is fitted as a load
   entering the span, convolved with each gauge's unit-load response, by
   :mod:`.response_finding`: a train on a long span, whose kinks are far below the noise, is
   found with its speed, gross and (where the gauges tell) direction, its load groups
   standing for the axles (:attr:`VehicleFit.note`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import as_strided

from ..errors import IdentificationError, MovingForceWarning
from ..model.measure import robust_sigma
from ..model.operator import MovingForceOperator
from ..model.static_correction import static_influence
from ..model.traffic import DEFAULT_LIMITS
from ..model.vehicles import DIRECTIONS, AxleLayout, DetectedVehicle
from .deck_axles import detecting_channels

#: Speeds searched (m/s) by default: a walking pace in a traffic jam to 180 km/h.
SEARCH_SPEEDS = (3.0, 50.0)
#: The maximum-likelihood speed stays within this ratio of the detection's (two grid steps).
SPEED_BAND = 1.01
#: The detection grid reaches this ratio beyond the speeds allowed (the fit does not).
SEARCH_MARGIN = 1.1
#: Ratio of consecutive speeds of the detection grid: a lag error of 0.5% at most, which the
#: maximum likelihood then removes.
SPEED_RATIO = 1.005
#: The strongest axle is sought on every COARSE-th speed of the grid first (the statistic
#: falls off smoothly within a few steps of the true lag: the spikes are three samples wide).
COARSE = 4
#: Local maxima of the coarse pass searched on the fine grid.
COARSE_CANDIDATES = 6
#: Elements (speeds x samples) of the statistic evaluated at once: bounds the memory of the
#: vectorised search (16 MB a block of float64) on a long record.
STATISTIC_BLOCK = 1 << 21
#: The detection runs on the record averaged down to at most this rate (Hz).
DETECTION_RATE = 400.0
#: An axle is there only where every signature's z-score reaches this (the intersection-union
#: test); there the statistic is their combined z-score (their sum over the root of their
#: number), elsewhere the weakest one.
PRESENCE_Z = 2.0
#: A vehicle needs one axle this significant (under noise alone every one of two or more
#: signatures must pass PRESENCE_Z at once and their sum this: a false-alarm rate below 5e-4
#: per sample and speed with two signatures, 3e-7 with four).
DETECTION_Z = 5.0
#: A detection weaker than this share of a vehicle found before, within that vehicle's
#: crossing, is what its steps leave beyond the mask (the bridge's ringing after each step
#: scales with the step): masked, not fitted.
LEFTOVER_RATIO = 0.1
#: Peaks of the statistic at least this significant are candidate axles of a vehicle found,
CANDIDATE_Z = 3.0
#: ... where every place but one reaches PRESENCE_Z (with three places or more; the one
#: left above -PRESENCE_Z: not a spike of the other sign): the vehicle is detected already,
#: and the model selection decides on each candidate. An axle one place sees weakly (the
#: steer axle or a tandem's first axle at the shear gauge at 0.9 L of an FE record: z 1.0-2.0
#: where the other places read 6-13) must not be left out of its vehicle, to be missed or
#: found as a vehicle of its own.


@dataclass(frozen=True)
class AxleRules:
    """What one vehicle of a kind of traffic may be: most axles, the closest and farthest
    (m) two consecutive ones may be, its longest length (m), and the most candidate axles
    the BIC may leave out (the axle counts tried are candidates - ``dropped`` ..
    candidates, so that a train's fits number ``dropped + 1``, not its axles)."""

    max_axles: int
    min_spacing: float
    max_spacing: float
    max_length: float
    dropped: int = 8


#: A road vehicle: up to 9 axles (a 5-axle truck with a 4-axle trailer), tandems from 0.8 m,
#: a trailer's drawbar gap up to 12 m. A train: up to 200 axles (50 four-axle wagons) and
#: 750 m (Europe's longest freight trains), bogies from 1.2 m, up to 25 m between a coach's
#: bogies (the farthest consecutive axles of a train; a gap beyond it ends the train).
AXLE_RULES = {"road": AxleRules(9, 0.8, 12.0, 9 * 12.0),
              "rail": AxleRules(200, 1.2, 25.0, 750.0)}
#: The road's rules, the default.
MAX_AXLES = AXLE_RULES["road"].max_axles
MIN_AXLE_SPACING = AXLE_RULES["road"].min_spacing
MAX_AXLE_SPACING = AXLE_RULES["road"].max_spacing
#: Template time step as a share of the record's interval.
OVERSAMPLING = 2
#: Free vibration kept after the last axle leaves, in fundamental periods.
TAIL_PERIODS = 3.0
#: Most vehicles searched for in one record.
MAX_VEHICLES = 200
#: A speed within this ratio of an end of the range searched is "at the search limit".
LIMIT_RATIO = 1.002


#: A channel's signature weaker than this share of its strongest of the same kind is left
#: out: the detection wants every place to see an axle, and such a place sees it only when
#: the strongest one does at ten times the presence level (a moment gauge's kink at a far
#: support of a continuous beam, 1-5% of the one under it).
SIGNATURE_FLOOR = 0.1


@dataclass(frozen=True)
class Signature:
    """Where one channel's reading is sharp: ``position`` (m) of a step (``order`` 1, jump
    ``weight`` per N) or a kink (``order`` 2, slope jump ``weight`` per N per m)."""

    channel: int
    position: float
    order: int
    weight: float


def axle_signatures(bridge, quantities, positions, neutral_axis_distance=None
                    ) -> list[Signature]:
    """The steps and kinks of every channel's exact static influence line (see the module
    docstring): at the gauge's own position and at the supports. ``positions`` in m."""
    L = bridge.span
    eps, h = 1e-7 * L, 1e-3 * L
    offsets = np.array([-2 * h, -h, -eps, eps, h, 2 * h])
    out = []
    for c, (quantity, position) in enumerate(zip(quantities, positions, strict=True)):
        d = None if neutral_axis_distance is None else neutral_axis_distance[c]

        def line(a, quantity=quantity, position=position, d=d):
            values = static_influence(bridge, quantity, position, a, d)
            return None if values is None else np.where(bridge.on_span(a), values, 0.0)

        grid = line(np.linspace(0.0, L, 201))
        if grid is None:
            continue
        scale = float(np.abs(grid).max())
        if scale == 0.0:
            continue
        mine = []
        for x in sorted({float(position), *map(float, bridge.supports_positions)}):
            S = line(x + offsets)
            step = S[3] - S[2]
            kink = (S[5] - S[4]) / h - (S[1] - S[0]) / h
            if abs(step) > 1e-3 * scale:
                mine.append(Signature(c, x, 1, float(step)))
            elif abs(kink) * L > 1e-2 * scale:
                mine.append(Signature(c, x, 2, float(kink)))
        out += [s for s in mine if abs(s.weight) >= SIGNATURE_FLOOR * max(
            abs(t.weight) for t in mine if t.order == s.order)]
    return out


def detection_signatures(signatures: list[Signature]) -> list[Signature]:
    """The sharpest kind present: the steps if any channel has one, else the kinks."""
    order = min((s.order for s in signatures), default=None)
    return [s for s in signatures if s.order == order]


# --- detection -------------------------------------------------------------------------------

def _averaged(time, values, factor: int):
    if factor <= 1:
        return time, values
    blocks = time.size // factor
    return (time[:blocks * factor].reshape(blocks, factor).mean(axis=1),
            values[:blocks * factor].reshape(blocks, factor, -1).mean(axis=1))


#: Order of the autoregressive prewhitening of the kinks' second differences.
KINK_AR_ORDER = 8


def _prewhitened(diff: np.ndarray, models: list | None = None) -> np.ndarray:
    """(N - p, l) innovations of each channel's second difference (N, l) under its own
    AR(KINK_AR_ORDER) model. A kink is an impulse in the second difference, but what it sits
    in is not white: white noise's second difference is MA(2) (lag-1 correlation -2/3), and
    at low noise the bridge's ringing (a narrow band at its modes) dominates, which aligns
    across the signatures at the wrong speeds (its period fits their lags). A z-score on
    coloured noise is not the matched test; on the innovations it is (the impulse passes,
    the predictable ringing after it does not). The AR model is fitted by least squares,
    then once more without the samples beyond 3 robust sigma (the spikes: rare, but large
    enough to bias the first fit). ``models`` (a list) receives each channel's AR
    coefficients."""
    p = KINK_AR_ORDER
    out = np.empty((diff.shape[0] - p, diff.shape[1]))
    for c in range(diff.shape[1]):
        x = diff[:, c]
        lagged = np.column_stack([x[p - j - 1:x.size - j - 1] for j in range(p)])
        keep = np.ones(x.size - p, dtype=bool)
        for _ in range(2):
            a, *_ = np.linalg.lstsq(lagged[keep], x[p:][keep], rcond=None)
            innovations = x[p:] - lagged @ a
            keep = np.abs(innovations) <= 3.0 * robust_sigma(innovations)
        out[:, c] = innovations
        if models is not None:
            models.append(a)
    return out


#: The detection's 3-sample triangle: a spike between two samples still reads most of its
#: height.
TRIANGLE = np.array([0.25, 0.5, 0.25])


def _spike_heights(order: int, models: list | None, channels: int) -> np.ndarray:
    """(channels,) the highest any sample of the detection's processed difference reaches
    under a unit spike (a step's first difference, a kink's second difference of unit area
    at any phase between two samples), after each channel's whitening (its AR model spreads
    and, against the second difference's negative correlation, raises an impulse) and the
    triangle. Steps: 0.5."""
    heights = np.zeros(channels)
    for c in range(channels):
        a = None if models is None else models[c]
        best = 0.0
        for f in np.linspace(0.0, 1.0, 9) if order == 2 else [0.0]:
            x = np.zeros(KINK_AR_ORDER + 8)
            x[0], x[1] = (1.0 - f, f) if order == 2 else (1.0, 0.0)
            if a is not None:  # the innovations x[n] - sum_j a_j x[n - 1 - j]
                x = x - np.array([sum(a[j] * x[n - 1 - j] for j in range(a.size)
                                      if n - 1 - j >= 0) for n in range(x.size)])
            best = max(best, float(np.convolve(x, TRIANGLE).max()))
        heights[c] = best
    return heights


def _rows(series: np.ndarray, n: int) -> np.ndarray:
    """(E, M - n + 1, n) read-only view of (E, M) whose row k of each is series[e, k:k + n]
    (numpy's sliding window, without its checks: it is built for every speed block)."""
    e, m = series.shape
    return as_strided(series, (e, m - n + 1, n),
                      (series.strides[0], series.strides[1], series.strides[1]),
                      writeable=False)


@dataclass
class _Detector:
    """The detection statistic of a record (step 1 of the module docstring)."""

    time: np.ndarray  # (N,) s, times of the differenced samples
    scores: np.ndarray  # (E, N) signed z-scores of every place, before the direction
    signatures: list  # one per place: position, order, weight: the most a unit spike
    # (1 N step or 1 N m/s kink per sample interval) scores there
    span: float
    speeds: np.ndarray
    rules: AxleRules

    @classmethod
    def of(cls, time, values, signatures, span, speeds, rules):
        order = signatures[0].order
        interval = float((time[-1] - time[0]) / (time.size - 1))
        diff = np.diff(values, n=order, axis=0) / interval**order
        t = time[:diff.shape[0]] + 0.5 * order * interval
        models = [] if order == 2 else None
        if order == 2:  # a kink's spike sits in coloured noise: whitened, then matched
            diff = _prewhitened(diff, models)
            t = t[t.size - diff.shape[0]:]
        heights = _spike_heights(order, models, diff.shape[1])
        diff = np.apply_along_axis(lambda v: np.convolve(v, TRIANGLE, mode="same"), 0, diff)
        # a noise-free record's differences are exactly zero while the span is empty: its
        # noise is taken as a millionth of its largest difference (a constant channel none)
        floor = 1e-6 * np.max(np.abs(diff), axis=0, initial=0.0)
        sigma = np.maximum(robust_sigma(diff), floor)
        sigma = np.where(sigma > 0, sigma, np.inf)
        # one score per place: the signatures there (a moment gauge's kinks at a support,
        # several gauges') combined as the matched test, each z-score weighed by its
        # spike's size in noise units, |weight| / sigma (with one signature, its z-score)
        places, scores = [], []
        for x in sorted({s.position for s in signatures}):
            here = [s for s in signatures if s.position == x]
            gains = np.array([abs(s.weight) / sigma[s.channel] for s in here])
            if not np.any(gains > 0):
                continue
            scores.append(sum(g * np.sign(s.weight) * diff[:, s.channel] / sigma[s.channel]
                              for g, s in zip(gains, here, strict=True))
                          / np.sqrt(np.sum(gains ** 2)))
            # the most a unit spike there can score: the combined gain times the highest
            # processed sample of any of its channels
            places.append(Signature(here[int(np.argmax(gains))].channel, x, order,
                                    float(np.sqrt(np.sum(gains ** 2)) * max(
                                        heights[s.channel] for s in here))))
        if len(places) < 2:
            raise IdentificationError(
                "axle_detection: the detecting channels read nothing at two positions (a "
                "constant channel shows no axle): the speed needs the lag between two")
        return cls(t, np.array(scores), places, float(span), speeds, rules)

    widened: dict = field(default_factory=dict)
    #: (first, last + 1) sample of the scores each mask cleared, and per place the runs
    #: (first, last + 1) it cleared (a (n, 2) array)
    cleared: list = field(default_factory=list)
    runs: list = field(default_factory=list)
    #: rows of the statistic on the speed grid, by (direction, ratio): grid index ->
    #: [values (N,), masks applied, largest value, its first sample] (see grid_rows)
    kept: dict = field(default_factory=dict)

    def tolerances(self, speeds, ratio: float) -> np.ndarray:
        """Samples by which the lag between the farthest signatures moves over half a speed
        step of ``ratio`` at each of ``speeds``: the alignment a grid of that step must
        tolerate."""
        positions = [s.position for s in self.signatures]
        lag = (max(positions) - min(positions)) / np.asarray(speeds, dtype=float)
        interval = float(self.time[1] - self.time[0])
        return np.ceil(0.5 * lag * (ratio - 1.0) / interval).astype(int)

    def _signed(self, direction: int, widen: int) -> tuple[np.ndarray, np.ndarray]:
        """(E, N + P) scores signed for the direction (an axle's spikes positive), each the
        largest within ``widen`` samples (a coarse speed step then misses no alignment),
        followed by P zeros (the longest lag of any signature at any speed searched, beyond
        the record), and their differences along time. Kept, and brought up to date where
        :meth:`mask` has cleared scores since."""
        from scipy.ndimage import maximum_filter1d

        key = (widen, direction)
        signs = np.array([direction ** s.order for s in self.signatures], dtype=float)
        if key not in self.widened:
            scores = self.scores * signs[:, None]
            if widen > 0:
                scores = maximum_filter1d(scores, 2 * widen + 1, axis=1)
            interval = float(self.time[1] - self.time[0])
            longest = max(max(s.position, self.span - s.position) for s in self.signatures)
            padded = np.zeros((scores.shape[0], scores.shape[1]
                               + int(np.ceil(longest / (self.speeds.min() * interval))) + 3))
            padded[:, :scores.shape[1]] = scores
            self.widened[key] = [padded, np.diff(padded, axis=1), len(self.cleared)]
        padded, differences, applied = self.widened[key]
        if applied < len(self.cleared):
            # a widened score moves only within ``widen`` samples of a cleared one: those are
            # recomputed from the scores within ``widen`` of them (or the record's ends, as
            # the filter over the whole record treats them)
            size = self.time.size
            low = max(min(c[0] for c in self.cleared[applied:]) - widen, 0)
            high = min(max(c[1] for c in self.cleared[applied:]) + widen, size)
            source = slice(max(low - widen, 0), min(high + widen, size))
            values = self.scores[:, source] * signs[:, None]
            if widen > 0:
                values = maximum_filter1d(values, 2 * widen + 1, axis=1)
            padded[:, low:high] = values[:, low - source.start:high - source.start]
            first = max(low - 1, 0)
            differences[:, first:high] = padded[:, first + 1:high + 1] - padded[:, first:high]
            self.widened[key][2] = len(self.cleared)
        return padded, differences

    def statistics(self, direction: int, speeds, samples=None, ratio: float | None = None,
                   widen: int = 0, spare: bool = False) -> np.ndarray:
        """(S, n) statistic of an axle entering at each sample of the slice ``samples``
        (default all: the entry times ``time[samples]``) at each of ``speeds`` (m/s): the
        signatures' signed z-scores read where the axle passes them, combined as the
        intersection-union test of the module docstring. Each score is widened by ``widen``
        samples, or with ``ratio`` by the :meth:`tolerances` of a grid of that step at each
        speed. The entries are samples, so each signature's reading at one speed is the
        score shifted by its lag d / v: a whole number of samples and one fraction, a slice
        and a linear interpolation (zero outside the record), a block of speeds at a time.
        With ``spare`` an axle is present where every place but one reaches PRESENCE_Z (the
        candidates of a vehicle detected already: :data:`CANDIDATE_Z`)."""
        speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
        samples = slice(0, self.time.size) if samples is None else samples
        start, stop, _ = samples.indices(self.time.size)
        n = max(stop - start, 0)
        widens = (self.tolerances(speeds, ratio) if ratio is not None
                  else np.full(speeds.size, int(widen)))
        out = np.empty((speeds.size, n))
        interval = float(self.time[1] - self.time[0])
        distances = np.array([s.position if direction > 0 else self.span - s.position
                              for s in self.signatures])
        # lags in samples of every (signature, speed), their whole and fractional parts
        lags = distances[:, None] / (speeds[None, :] * interval)
        whole = np.floor(lags).astype(np.intp)
        fraction = lags - whole
        # each score padded with zeros so that every shifted slice is inside it
        reach = start + int(whole.max(initial=0)) + n + 1
        rows = max(1, STATISTIC_BLOCK // max(n, 1))
        scale = np.sqrt(len(self.signatures))
        for w in np.unique(widens):
            scores, differences = self._signed(direction, int(w))
            if reach + 1 > scores.shape[1]:  # a speed below the grid's: longer lags
                more = ((0, 0), (0, reach + 1 - scores.shape[1]))
                scores, differences = np.pad(scores, more), np.pad(differences, more)
            # row k of a signature's view is its score from sample start + k on (no copy): a
            # speed's reading is one row, and the next row's difference its interpolation
            views = _rows(scores[:, start:reach + 1], n)
            steps = _rows(differences[:, start:reach], n)
            chosen = np.flatnonzero(widens == w)
            for block in range(0, chosen.size, rows):
                which = chosen[block:block + rows]
                for e in range(len(self.signatures)):  # in place: a block is large
                    value = views[e][whole[e, which]]
                    step = steps[e][whole[e, which]]
                    step *= fraction[e, which, None]
                    value += step
                    if e == 0:
                        weakest, total = value.copy(), value
                        second = np.full_like(value, np.inf) if spare else None
                        continue
                    if spare:  # the second weakest: every place but one
                        np.minimum(second, np.maximum(weakest, value), out=second)
                    np.minimum(weakest, value, out=weakest)
                    total += value
                combined = total
                combined /= scale
                present = weakest >= PRESENCE_Z
                if spare:
                    present = (second >= PRESENCE_Z) & (weakest > -PRESENCE_Z)
                out[which] = np.where(present, np.maximum(combined, weakest), weakest)
        return out

    def grid_rows(self, direction: int, indices, ratio: float) -> list:
        """The statistic (:meth:`statistics`, widened for a grid of ``ratio``) at the grid's
        speeds ``speeds[indices]``: per speed [values (N,), masks applied, largest value, its
        first sample], kept across masks. A mask clears a few samples of some places'
        scores, and an entry's statistic at one speed reads each place's score only at its
        lag (widened), so only the entries whose readings fall within the widening of a
        cleared sample are computed again (the same numbers as the whole pass; on a long
        record a vehicle's few thousandths of it). Rows beyond STATISTIC_BLOCK elements not
        asked for are let go."""
        kept = self.kept.setdefault((direction, ratio), {})
        done = len(self.runs)
        indices = [int(i) for i in indices]
        missing = [i for i in indices if i not in kept]
        if missing:
            for i, row in zip(missing, self.statistics(direction, self.speeds[missing],
                                                       ratio=ratio), strict=True):
                kept[i] = [row, done, None, None]
        stale = np.array([i for i in indices if kept[i][1] < done], dtype=np.intp)
        if stale.size:
            speeds = self.speeds[stale]
            widens = self.tolerances(speeds, ratio)
            since = min(kept[int(i)][1] for i in stale)
            rows, columns = self._affected(direction, speeds, widens, self.runs[since:])
            values = self._statistics_at(direction, speeds, widens, rows, columns)
            bounds = np.searchsorted(rows, np.arange(stale.size + 1))  # rows ascend
            for j, i in enumerate(stale):
                row = kept[int(i)]
                chosen = slice(bounds[j], bounds[j + 1])
                row[0][columns[chosen]] = values[chosen]
                row[1], row[2] = done, None
        out = [kept[i] for i in indices]
        fresh = [row for row in out if row[2] is None]
        if fresh:  # their largest values in one pass (one argmax per row is call-bound)
            values = np.stack([row[0] for row in fresh])
            at = np.argmax(values, axis=1)
            for row, a, z in zip(fresh, at.tolist(), values[np.arange(at.size), at].tolist(),
                                 strict=True):
                row[2], row[3] = z, a
        if len(kept) * self.time.size > max(STATISTIC_BLOCK, len(out) * self.time.size):
            asked = set(indices)
            for i in [i for i in kept if i not in asked]:
                del kept[i]
        return out

    def grid_statistics(self, direction: int, indices, ratio: float, samples=None):
        """(len(indices), n) the statistic at the grid's speeds ``speeds[indices]`` and the
        entries ``time[samples]`` (default all), kept across masks (:meth:`grid_rows`)."""
        samples = slice(None) if samples is None else samples
        return np.stack([row[0][samples] for row in self.grid_rows(direction, indices,
                                                                   ratio)])

    def _lags(self, direction: int, speeds) -> tuple[np.ndarray, np.ndarray]:
        """(E, S) whole samples and fraction of every place's lag at each of ``speeds``."""
        interval = float(self.time[1] - self.time[0])
        distances = np.array([s.position if direction > 0 else self.span - s.position
                              for s in self.signatures])
        lags = distances[:, None] / (speeds[None, :] * interval)
        whole = np.floor(lags).astype(np.intp)
        return whole, lags - whole

    def _affected(self, direction: int, speeds, widens, masks) -> tuple:
        """(rows, columns): the speeds (of ``speeds``, widened by ``widens``) and entries
        whose statistic reads a sample the ``masks`` (:attr:`runs`) cleared: it reads place
        e's widened score at k + lag and k + lag + 1, each the largest within ``widen``.
        Overlapping runs may name an entry twice."""
        size = self.time.size
        whole, _ = self._lags(direction, speeds)
        # every run cleared (place, first, last + 1), all at once against every speed
        cleared = [np.column_stack((np.full(len(place), e), place)) for runs in masks
                   for e, place in enumerate(runs) if len(place)]
        if not cleared:
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
        place, low, high = np.concatenate(cleared).T
        lag = whole[place]  # (runs, speeds)
        first = np.minimum(np.maximum(low[:, None] - lag - 1 - widens, 0), size).T.ravel()
        last = np.minimum(np.maximum(high[:, None] - lag + widens, 0), size).T.ravel()
        lengths = np.maximum(last - first, 0)
        rows = np.repeat(np.repeat(np.arange(speeds.size), len(first) // speeds.size),
                         lengths)
        starts = np.cumsum(lengths) - lengths
        columns = np.arange(int(lengths.sum())) - np.repeat(starts - first, lengths)
        return rows, columns

    def _statistics_at(self, direction: int, speeds, widens, rows, columns) -> np.ndarray:
        """(P,) the statistic at (speeds[rows], entry sample columns), as
        :meth:`statistics` computes it."""
        whole, fraction = self._lags(direction, speeds)
        weakest, total = np.empty(rows.size), np.empty(rows.size)
        pairs = widens[rows]
        order = np.argsort(pairs, kind="stable")
        bounds = np.flatnonzero(np.diff(pairs[order])) + 1
        for chosen in np.split(order, bounds):  # the pairs of one widening
            scores, differences = self._signed(direction, int(pairs[chosen[0]]))
            r, c = rows[chosen], columns[chosen]
            low = add = None
            for e in range(len(self.signatures)):
                at = c + whole[e][r]
                value = scores[e][at]
                value += fraction[e][r] * differences[e][at]
                low = value if low is None else np.minimum(low, value)
                add = value if add is None else add + value
            weakest[chosen], total[chosen] = low, add
        combined = total / np.sqrt(len(self.signatures))
        return np.where(weakest >= PRESENCE_Z, np.maximum(combined, weakest), weakest)

    def statistic(self, direction: int, speed: float, samples=None, widen: int = 0,
                  spare: bool = False):
        """(n,) the statistic (:meth:`statistics`) at one speed; with ``spare``, an axle is
        present where every place's z-score but one reaches PRESENCE_Z (and that one is not
        significantly negative: above -PRESENCE_Z)."""
        return self.statistics(direction, [speed], samples, widen=widen,
                               spare=spare and len(self.signatures) >= 3)[0]

    def vehicle_speed(self, direction: int, when: float) -> tuple[float, float]:
        """(speed, strongest axle's entry time) of the vehicle around an axle found at
        ``when``: the speed at which the statistic's energy over the vehicle's reach is
        largest. One axle's best speed may pair it with a neighbour's spike at another
        section (a tandem's axles at two sections align at a speed a few percent off); at the
        vehicle's speed every axle aligns at every section. Coarse to fine as
        :func:`_strongest`: the energy of the statistic widened for a grid COARSE times wider
        ranks the speeds, the fine grid is searched around its best few local maxima."""
        speeds = self.speeds
        reach = self.rules.max_length / speeds
        inside = np.flatnonzero(np.abs(self.time - when) <= reach.max())
        samples = slice(int(inside[0]), int(inside[-1]) + 1)
        times = self.time[samples]

        def energies(z, which):
            # each speed's own reach: the vehicle's longest crossing of one section
            z = np.where(np.abs(times[None, :] - when) <= reach[which, None], z, -np.inf)
            return np.sum(np.clip(z, 0.0, None) ** 2, axis=1), z

        coarse = np.arange(0, speeds.size, COARSE)
        fine = _refined(speeds.size, energies(self.grid_statistics(
            direction, coarse, SPEED_RATIO ** COARSE, samples), coarse)[0])
        energy, z = energies(self.grid_statistics(direction, fine, SPEED_RATIO, samples),
                             fine)
        best = int(np.argmax(energy))
        return float(speeds[fine[best]]), float(times[int(np.argmax(z[best]))])

    def axle_reach(self, load: float, speed: float) -> tuple[float, float, float]:
        """(combined z, z, position m): the most an axle of ``load`` (N) at ``speed`` (m/s)
        can score, noise aside, in the detection's statistic (the places' scores combined)
        and at the place where it scores least. A step of w P is a spike of area w P
        in the first difference, a kink's slope jump w P v one of area w P v dt in the
        second: w P / dt and w P v / dt in the detection's units, whose processed height is
        at most the place's weight per unit."""
        interval = float(self.time[1] - self.time[0])
        z = np.array([load * speed ** (s.order - 1) / interval * s.weight
                      for s in self.signatures])
        i = int(np.argmin(z))
        return float(z.sum() / np.sqrt(z.size)), float(z[i]), float(self.signatures[i].position)

    def mask(self, direction: int, speed: float, entries) -> None:
        """Clear every signature's scores where axles entering at ``entries`` pass it: their
        spikes are explained, and no other vehicle may claim them."""
        interval = float(self.time[1] - self.time[0])
        spans, runs = [], []
        for s, score in zip(self.signatures, self.scores, strict=True):
            distance = s.position if direction > 0 else self.span - s.position
            cleared = np.zeros(self.time.size, dtype=bool)
            for entry in entries:
                cleared |= np.abs(self.time - (entry + distance / speed)) <= 3.5 * interval
            score[cleared] = 0.0
            where = np.flatnonzero(cleared)
            if where.size:
                spans.append((int(where[0]), int(where[-1]) + 1))
            edges = np.flatnonzero(np.diff(np.concatenate(([0], cleared.astype(np.int8), [0]))))
            runs.append(edges.reshape(-1, 2))
        if spans:  # the samples cleared, for the statistic kept (the widened scores and
            # the grid's rows)
            self.cleared.append((min(s[0] for s in spans), max(s[1] for s in spans)))
            self.runs.append(runs)

    def candidates(self, direction: int, speed: float, centre: float) -> tuple:
        """Candidate axle entry times (s) and z-scores of one vehicle at its speed: peaks above
        CANDIDATE_Z chained to the strongest, each within the rules' farthest spacing."""
        from scipy import signal as sp_signal
        band = speed * np.array([1 / 1.01, 1.0, 1.01])
        z = np.max([self.statistic(direction, v, spare=True) for v in band], axis=0)
        interval = float(self.time[1] - self.time[0])
        distance = max(1, int(0.5 * self.rules.min_spacing / speed / interval))
        peaks, _ = sp_signal.find_peaks(z, height=CANDIDATE_Z, distance=distance)
        times, heights = self.time[peaks], z[peaks]
        if not times.size:
            return np.array([centre]), np.array([DETECTION_Z])
        start = int(np.argmin(np.abs(times - centre)))
        gap = self.rules.max_spacing / speed
        low = high = start
        while low > 0 and times[low] - times[low - 1] <= gap:
            low -= 1
        while high < times.size - 1 and times[high + 1] - times[high] <= gap:
            high += 1
        return times[low:high + 1], heights[low:high + 1]


# --- the response model and its fit ----------------------------------------------------------

@dataclass
class _Model:
    """Templates of one axle (1 N, constant) on the detecting channels, by speed."""

    bridge: object
    quantities: tuple
    positions: tuple
    neutral_axis_distance: tuple | None
    static_correction: bool
    interval: float
    places: tuple = ()  # m, the distinct positions of the detecting signatures
    rules: AxleRules = AXLE_RULES["road"]
    cache: dict = field(default_factory=dict)

    def template(self, direction: int, speed: float):
        key = (direction, round(speed, 9))
        if key not in self.cache:
            if len(self.cache) > 64:
                self.cache.clear()
            step = self.interval / OVERSAMPLING
            duration = self.bridge.span / speed + TAIL_PERIODS / float(
                self.bridge.frequencies[0])
            t = np.arange(0.0, duration + step, step)
            layout = AxleLayout(speed, (0.0,), 0.0, DIRECTIONS[0 if direction > 0 else 1],
                                self.bridge.span)
            operator = MovingForceOperator(self.bridge, (layout,), t, self.quantities,
                                           self.positions, self.static_correction,
                                           self.neutral_axis_distance)
            unit = operator.responses_of(operator.on_span[:, :, None].astype(float))[:, :, 0]
            slope = np.gradient(unit, step, axis=0)
            # each with its increments to the next node: the interpolation reads two arrays
            self.cache[key] = (t, (unit, np.diff(unit, axis=0)), (slope, np.diff(slope, axis=0)))
        return self.cache[key]

    def columns(self, direction, speed, entries, time, derivative=False, anchor=None):
        """(N, l, k) responses to 1 N on each axle entering at ``entries`` (s).

        With ``anchor`` (m/s) the template of that speed is stretched in time to ``speed``:
        exact for the quasi-static part, and the dynamics of a speed a fraction of a percent
        away differ by far less than the noise (the fit then recomputes it at its speed)."""
        reference = speed if anchor is None else anchor
        t, unit, slope = self.template(direction, reference)
        stretch = speed / reference
        source, increments = slope if derivative else unit
        # the template's times are uniform: one index and weight per (sample, axle) serve
        # every channel (linear interpolation, zero outside the template)
        position = (time[:, None] - np.asarray(entries, dtype=float)[None, :]) * (
            stretch / (t[1] - t[0]))
        inside = (position >= 0.0) & (position <= t.size - 1)
        low = np.clip(np.floor(position).astype(int), 0, t.size - 2)
        weight = np.where(inside, position - low, 0.0)
        if derivative:  # d/dt of the template stretched in time
            weight, inside = weight * stretch, inside * stretch
        out = np.take(source, low, axis=0)  # (N, k, l), in place from here (take: a tenth
        out *= inside[:, :, None]  # of fancy indexing's time)
        step = np.take(increments, low, axis=0)
        step *= weight[:, :, None]
        out += step
        # contiguous (N, l, k): the whitening and the normal equations run along it
        return np.ascontiguousarray(out.transpose(0, 2, 1))


@dataclass
class VehicleFit:
    """One vehicle's fit: direction (+1/-1), speed (m/s), axle entry times (s), loads (N),
    the covariance of (speed, entry times), residual sum of squares (weighted), the samples
    and effective samples, BIC, and the BIC of every axle count tried."""

    direction: int
    speed: float
    entries: np.ndarray
    loads: np.ndarray
    covariance: np.ndarray | None
    rss: float
    samples: int
    effective: float
    bic: float
    tried: dict
    at_limit: bool = False
    #: why the detection cannot have resolved these axles ("" when it can)
    unresolved: str = ""
    #: what qualifies a vehicle found from its whole response, weighed all the same ("")
    note: str = ""

    @property
    def axle_offsets(self) -> np.ndarray:
        return self.speed * (self.entries - self.entries[0])

    def offsets_std(self) -> np.ndarray:
        if self.covariance is None:
            return np.full(self.entries.size, np.nan)
        var_v = self.covariance[0, 0]
        out = np.zeros(self.entries.size)
        for i in range(1, self.entries.size):
            dt = self.entries[i] - self.entries[0]
            var_dt = (self.covariance[1 + i, 1 + i] + self.covariance[1, 1]
                      - 2 * self.covariance[1, 1 + i])
            cov = self.covariance[0, 1 + i] - self.covariance[0, 1]
            out[i] = np.sqrt(max(dt**2 * var_v + self.speed**2 * var_dt
                                 + 2 * self.speed * dt * cov, 0.0))
        return out

    def detected(self, index: int, span: float) -> DetectedVehicle:
        cov = self.covariance
        speed_std = float(np.sqrt(cov[0, 0])) if cov is not None else float("nan")
        entry_std = float(np.sqrt(cov[1, 1])) if cov is not None else float("nan")
        problems = []
        if self.at_limit:
            problems.append(f"speed at the search limit: the record fits best at "
                            f"{self.speed:.2f} m/s, an end of the speeds searched")
        if self.unresolved:
            problems.append(self.unresolved)
        return DetectedVehicle(
            index, float(self.speed), speed_std, tuple(float(d) for d in self.axle_offsets),
            tuple(float(s) for s in self.offsets_std()), float(self.entries[0]), entry_std,
            float(self.entries[0]), problems,
            DIRECTIONS[0] if self.direction > 0 else DIRECTIONS[1],
            findings=[self.note] if self.note else [])


#: The axle counts tried fall from the richest until two consecutive ones are this far (on
#: the -2 log likelihood scale; 10 is "very strong" evidence) above the best: candidates are
#: dropped weakest first, so each further count leaves out a stronger spike than the one
#: before it, and its misfit (and BIC) only grows.
BIC_STOP = 10.0
#: Order of the autoregressive model of the misfit whose innovations the likelihood weighs.
AR_ORDER = 2
#: Where the fits stop: a step below STEP_TOLERANCE samples (a hundredth of the sampling
#: floor's spread dt / sqrt(12 x positions)), or a relative fall of the misfit below 1e-6
#: (its BIC then moves by ~10^-3). Tighter only repeats the damped steps on the templates'
#: piecewise-linear interpolation; 10 times looser stopped a 1.3 m tandem of the 60 s
#: traffic bench at 6.7% (a sample's travel) instead of 3.1%.
STEP_TOLERANCE = 1e-3
TOLERANCES = {"ftol": 1e-6}


def _whitener(residual: np.ndarray):
    """A function mapping (N, l) residuals to their innovations under the AR(AR_ORDER) model
    of each channel fitted (least squares) to ``residual``."""
    coefficients = []
    p = AR_ORDER
    for c in range(residual.shape[1]):
        x = residual[:, c]
        lagged = np.column_stack([x[p - j - 1:x.size - j - 1] for j in range(p)])
        a, *_ = np.linalg.lstsq(lagged, x[p:], rcond=None)
        coefficients.append(a)
    coefficients = np.array(coefficients)  # (l, p)

    def whiten(r):  # (N, l) or (N, l, k): the filter runs along time, per channel
        a = coefficients.reshape(coefficients.shape + (1,) * (r.ndim - 2))
        out = r[p:].copy()
        for j in range(p):
            out -= a[:, j] * r[p - j - 1:r.shape[0] - j - 1]
        return out

    return whiten


def _effective_fraction(residual: np.ndarray) -> float:
    """N_eff / N of a residual (N, l) from its lag-1 autocorrelation (AR(1))."""
    r = residual - residual.mean(axis=0)
    denominator = float(np.sum(r * r))
    if denominator <= 0:
        return 1.0
    rho = float(np.sum(r[1:] * r[:-1]) / denominator)
    rho = min(max(rho, 0.0), 0.999)
    return (1.0 - rho) / (1.0 + rho)


class _Fitter:
    """The least-squares fit of one vehicle in a window (step 3 of the module docstring)."""

    def __init__(self, model: _Model, time, values, weights, direction, limits):
        self.model, self.time, self.values = model, time, values
        self.weights, self.direction, self.limits = weights, direction, limits
        self.channels = values.shape[1]

    anchor = None  # m/s: the templates are those of this speed, stretched
    whiten = None  # the AR filter of the misfit: the fit is then generalised least squares
    _last = None  # (key, answer) of the last linear fit

    def _design(self, speed, entries):
        columns = self.model.columns(self.direction, speed, entries, self.time,
                                     anchor=self.anchor)
        columns *= self.weights[None, :, None]  # a fresh array: weighed in place
        return columns

    _targets = None  # (whiten, the weighted readings or their innovations centred, means)

    def _target(self):
        """The weighted readings (whitened when the fit is generalised) centred, and their
        means: the same for every kinematics tried."""
        if self._targets is None or self._targets[0] is not self.whiten:
            y = self.values * self.weights
            if self.whiten is not None:
                y = self.whiten(y)
            means = y.mean(axis=0)
            self._targets = (self.whiten, y - means, means)
        return self._targets[1], self._targets[2]

    def linear(self, speed, entries):
        """Loads (N), offsets and the weighted residual (flat) at fixed kinematics: each
        channel's offset eliminated in closed form (its mean), the loads by the normal
        equations (a handful of columns). The last point's answer is kept: the optimiser asks
        for the residual and then the Jacobian (its loads) at the same point."""
        key = (float(speed), tuple(np.asarray(entries, dtype=float)), self.anchor,
               self.whiten)
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        columns = self._design(speed, entries)  # (N, l, k)
        y, y_means = self._target()
        if self.whiten is not None:
            columns = self.whiten(columns)
        column_means = columns.mean(axis=0)
        columns -= column_means  # the design or its innovations: this call's own
        flat = columns.reshape(-1, columns.shape[2])  # (N l, k): BLAS, not einsum's loops
        gram = flat.T @ flat
        scale = np.sqrt(np.clip(np.diag(gram), 1e-300, None))
        loads = np.linalg.solve(gram / np.outer(scale, scale) + 1e-12 * np.eye(scale.size),
                                flat.T @ y.reshape(-1) / scale) / scale
        residual = y.reshape(-1) - flat @ loads  # flat: a stack of matrix products is slower
        offsets = (y_means - column_means @ loads) / self.weights
        self._last = (key, (loads, offsets, residual))
        return self._last[1]

    def fit(self, speed, entries, free_speed: bool):
        """Levenberg-Marquardt (:func:`_levenberg_marquardt`) over the entry times (and the
        speed), loads and offsets linear inside; returns (speed, entries, loads, residual,
        jacobian)."""
        entries = np.sort(np.asarray(entries, dtype=float))
        # the entries in samples from the window's start: the optimiser's step tolerance is
        # relative to their norm, which from the first entry would be nought for one axle
        # (its steps would then stop only at 1e-10 sample, a dozen evaluations more)
        origin = float(self.time[0])
        interval = self.model.interval
        if free_speed:  # a detection just beyond the speeds allowed starts at their limit
            speed = float(np.clip(speed, *self.limits))

        def unpack(x):
            if free_speed:
                return speed * np.exp(x[0]), origin + x[1:] * interval
            return speed, origin + x * interval

        def residual(x):
            v, e = unpack(x)
            return self.linear(v, e)[2]

        def jacobian(x):
            v, e = unpack(x)
            loads, _, _ = self.linear(v, e)
            slopes = self.model.columns(self.direction, v, e, self.time, derivative=True,
                                        anchor=self.anchor)
            # d residual / d entry_i = + load_i * template slope (the model shifts later)
            slopes = slopes * self.weights[None, :, None]
            if self.whiten is not None:
                slopes = self.whiten(slopes)
            J = (slopes * loads).reshape(-1, e.size) * interval
            if free_speed:
                step = 1e-4
                r0 = self.linear(v, e)[2]
                r1 = self.linear(v * np.exp(step), e)[2]
                J = np.column_stack(((r1 - r0) / step, J))
            return J

        x0 = (np.concatenate(([0.0], (entries - origin) / interval)) if free_speed
              else (entries - origin) / interval)
        # each axle within half the closest spacing of its start: the detection places it to a
        # sample or two, and two axles may neither cross nor merge
        reach = 0.5 * self.model.rules.min_spacing / speed / interval
        lower, upper = x0 - reach, x0 + reach
        if free_speed:
            # the lag of the sharp signatures measures the speed; the response fit refines it
            # within the detection's resolution (its smooth parts, under dynamic axle loads
            # on a rough road, would otherwise trade the steps' alignment for the ramps')
            lower[0] = np.log(max(self.limits[0], speed / SPEED_BAND) / speed)
            upper[0] = np.log(min(self.limits[1], speed * SPEED_BAND) / speed)
            x0[0] = np.clip(x0[0], lower[0] + 1e-9, upper[0] - 1e-9)
            # the speed moves the later axles' entries with it: their bounds scale
            lower[1:], upper[1:] = x0[1:] - 2 * reach, x0[1:] + 2 * reach
        xtol = STEP_TOLERANCE / float(np.linalg.norm(x0))
        x = x0
        if free_speed:  # templates of the start speed stretched, then of the speed found
            self.anchor = speed
            x = _levenberg_marquardt(residual, jacobian, x, lower, upper, xtol)
            self.anchor = unpack(x)[0]
        x = _levenberg_marquardt(residual, jacobian, x, lower, upper, xtol)
        v, e = unpack(x)
        loads, offsets, r = self.linear(v, e)
        J = jacobian(x)
        self.anchor = None
        if free_speed:  # back to (speed m/s, entries s)
            J = J / np.concatenate(([v], np.full(e.size, interval)))[None, :]
        else:
            J = J / interval
        return v, e, loads, r, J


def _levenberg_marquardt(residual, jacobian, x, lower, upper, xtol: float,
                         ftol: float = TOLERANCES["ftol"], max_nfev: int = 60) -> np.ndarray:
    """The least-squares minimum of ``residual`` (x) within the box [lower, upper] from x:
    Levenberg-Marquardt on the normal equations (a handful of parameters: a k x k solve per
    step, not the SVD of the tall Jacobian a trust region library takes), each step
    projected into the box. Stops where a step moves x by less than xtol (xtol + |x|), or an
    accepted step lowers the misfit by less than ``ftol`` of it, or after ``max_nfev``
    evaluations of the residual."""
    x = np.clip(x, lower, upper)
    r = residual(x)
    cost, nfev = float(r @ r), 1
    J = jacobian(x)
    damping, growth = 1e-3, 2.0
    while nfev < max_nfev:
        gradient, curvature = J.T @ r, J.T @ J
        diagonal = np.maximum(np.diag(curvature), 1e-12 * max(np.diag(curvature).max(), 1e-300))
        try:
            step = np.linalg.solve(curvature + damping * np.diag(diagonal), -gradient)
        except np.linalg.LinAlgError:  # a non-finite misfit: no step to take
            break
        trial = np.clip(x + step, lower, upper)
        step = trial - x
        small = float(np.linalg.norm(step)) < xtol * (xtol + float(np.linalg.norm(x)))
        r_trial = residual(trial)
        nfev += 1
        cost_trial = float(r_trial @ r_trial)
        if cost_trial < cost:
            predicted = -float(2 * gradient @ step + step @ curvature @ step)
            ratio = (cost - cost_trial) / predicted if predicted > 0 else 0.0
            converged = cost - cost_trial < ftol * cost
            x, r, cost = trial, r_trial, cost_trial
            if converged or small:
                break
            J = jacobian(x)
            damping *= max(1.0 / 3.0, 1.0 - (2.0 * ratio - 1.0) ** 3)
            growth = 2.0
        else:
            if small:
                break
            damping, growth = damping * growth, 2 * growth
    return x


def _sampling_floor(model: _Model, speed: float, axles: int) -> np.ndarray:
    """Covariance of (speed, entries) a point-sampled record leaves whatever the noise: a
    step is seen at the first sample after it, anywhere within that interval (uniform,
    variance dt^2/12), independently at each detecting position (the sample phases differ);
    the speed is the lag between the farthest positions, each axle's two steps so placed."""
    dt = model.interval
    places = max(len(model.places), 1)
    floor = np.zeros((axles + 1, axles + 1))
    np.fill_diagonal(floor[1:, 1:], dt**2 / (12.0 * places))
    if len(model.places) > 1:
        lag = (max(model.places) - min(model.places)) / speed
        floor[0, 0] = speed**2 * (dt**2 / 6.0 / axles) / lag**2
    return floor


def _beats_null(residual, centred, search_penalty: float) -> bool:
    """Whether the richest model's residual (N, l) could make any axle count beat the
    no-vehicle model (``centred``, N x l) by ``search_penalty``: fewer axles fit no better
    (nested least squares), so the BIC of any count is at least that of one axle with this
    residual. Each model's likelihood is at its own AR errors' maximum (the AR coefficients
    are parameters of both, the same number: they cancel from the penalty): under the
    vehicle's the no-vehicle model's misfit, the whole response, is whitened by a filter
    fitted to another residual, which favours the vehicle (by 1.6 on the -2 log likelihood
    scale for the phantom one-axle fit of a 15 m span's kinks, enough to pass)."""
    return _bic(_whitener(centred), centred, 0) > _bic(_whitener(residual), residual, 1) \
        + search_penalty


def _bic(whiten, residual: np.ndarray, axles: int) -> float:
    """BIC of a fit of ``axles`` (a load and an entry each) and an offset per channel whose
    residual (N, l) has these innovations under the AR errors ``whiten``."""
    innovations = whiten(residual)
    samples, rss = innovations.size, float(np.sum(innovations ** 2))
    return samples * np.log(max(rss, 1e-300) / samples) + (2 * axles + residual.shape[1]) * \
        np.log(samples)


def _count_fit(fitter: _Fitter, speed, candidates, order, k: int, memo) -> tuple:
    """(speed, entries, loads, residual, admissible) of the least-squares fit of ``k``
    axles at the detection's speed, started at the k strongest candidates (``order``):
    admissible with positive loads and no two axles closer than the rules allow."""
    if memo is not None and k in memo:
        return memo[k]
    start = np.sort(np.asarray(candidates)[order[:k]])
    v, e, loads, r, _ = fitter.fit(speed, start, free_speed=False)
    admissible = bool(np.all(loads > 0) and (k == 1 or np.min(np.diff(np.sort(e))) * v
                                             >= fitter.model.rules.min_spacing))
    if memo is not None:
        memo[k] = (v, e, loads, r, admissible)
    return v, e, loads, r, admissible


def _counted_fits(fitter: _Fitter, speed, candidates, strengths, counts, search_penalty,
                  centred, memo):
    """The axle counts tried, richest first (step 3 of the module docstring): (best count,
    its BIC, the BIC of every count tried, the fits by count, the AR errors' whitener, the
    count it was fitted to, the effective samples), or None if no count is admissible or
    not even the richest beats the no-vehicle model."""
    order = np.argsort(strengths)[::-1]
    shape = fitter.values.shape
    rules = fitter.model.rules
    most = min(len(candidates), rules.max_axles)
    fewest = max(1, most - rules.dropped)
    tried, fits = {}, {}
    whiten = richest = effective = None
    best, best_bic, worse = None, np.inf, 0
    for k in sorted({k for k in (counts or range(fewest, most + 1)) if 1 <= k <= most},
                    reverse=True):
        fits[k] = _count_fit(fitter, speed, candidates, order, k, memo)
        residual, admissible = fits[k][3].reshape(shape), fits[k][4]
        if len(fits) == 1 and not _beats_null(residual, centred, search_penalty):
            # not even the richest model is a vehicle, admissible or not (fewer axles, or
            # positive loads, fit no better): no fewer axles can be
            return None
        if not admissible:
            tried[k] = None
            continue
        if whiten is None:
            # the misfit of the model (bridge dynamics, a rough road) is smooth, not white:
            # the likelihood is that of autoregressive errors, fitted to the richest
            # admissible model's residual (the first: the counts fall)
            effective = max(_effective_fraction(residual) * residual.size, 10.0)
            whiten, richest = _whitener(residual), k
        bic = _bic(whiten, residual, k)
        tried[k] = float(bic)
        if bic < best_bic:
            best, best_bic, worse = k, bic, 0
        elif bic > best_bic + BIC_STOP:
            worse += 1
            if worse == 2 and counts is None:
                break  # fewer axles drop stronger candidates: their misfit only grows
        else:
            worse = 0
    if best is None:
        return None
    return best, best_bic, tried, fits, whiten, richest, effective


def _maximum_likelihood(fitter: _Fitter, whiten, speed, start, key, memo) -> tuple:
    """(speed, entries, innovations, their Jacobian, loads) of the maximum likelihood under
    the AR errors ``whiten`` (generalised least squares) from the entries ``start``, the
    speed free; kept in ``memo`` under ``key`` (its start and its errors' model)."""
    if memo is not None and key in memo:
        return memo[key]
    fitter.whiten = whiten
    v, e, _, r, J = fitter.fit(speed, start, free_speed=True)
    # the steps place the axles, the level of the whole response weighs them: the constant
    # loads at the kinematics found are the ordinary fit's (the innovations leave the level)
    fitter.whiten = None
    found = (v, e, r, J, fitter.linear(v, e)[0])
    if memo is not None:
        memo[key] = found
    return found


def fit_vehicle(model: _Model, time, values, weights, direction: int, speed: float,
                candidates, strengths, limits, counts=None,
                search_penalty: float = 0.0, memo: dict | None = None) -> VehicleFit | None:
    """The vehicle of the candidate axles (entry times, s) in the window: the number of axles
    by BIC (over ``counts``, default 1 .. candidates, each started at the strongest), then
    speed and entry times by maximum likelihood with their covariance. None if no admissible
    fit exists, or none beats the no-vehicle model by ``search_penalty`` (on the -2 log
    likelihood scale: the multiplicity of the detection's search, 2 log of the hypotheses
    it tried, so that the best of many noise peaks is no vehicle). ``memo`` (a dict, filled
    in) keeps the least-squares fit of each axle count, and the maximum likelihood from each
    start, for another call on the same window, values and candidates: they depend on
    nothing else."""
    fitter = _Fitter(model, time, values, weights, direction, limits)
    centred = (values - values.mean(axis=0)) * weights
    counted = _counted_fits(fitter, speed, candidates, strengths, counts, search_penalty,
                            centred, memo)
    if counted is None:
        return None
    best, best_bic, tried, fits, whiten, richest, effective = counted
    # no vehicle at all (offsets only) is a model too: a group of spikes the response model
    # cannot use better than that is no vehicle (its likelihood at its own AR errors, as in
    # _beats_null)
    tried[0] = float(_bic(_whitener(centred), centred, 0))
    if tried[0] <= best_bic + search_penalty:  # the vehicle pays for the search that found it
        return None
    v, e, r, J, loads = _maximum_likelihood(fitter, whiten, speed, fits[best][1],
                                            ("maximum likelihood", best, richest), memo)
    rss = float(r @ r)
    # the innovations are (nearly) white: the Gauss-Newton curvature needs no correlation
    # correction (the ordinary fit's would, by its effective samples)
    dof = max(r.size - J.shape[1] - best - values.shape[1], 1)
    try:
        covariance = np.linalg.inv(J.T @ J) * rss / dof + _sampling_floor(model, v, e.size)
    except np.linalg.LinAlgError:
        covariance = None
    at_limit = v <= limits[0] * LIMIT_RATIO or v >= limits[1] / LIMIT_RATIO
    order = np.argsort(e)
    if covariance is not None:
        index = np.concatenate(([0], 1 + order))
        covariance = covariance[np.ix_(index, index)]
    return VehicleFit(direction, float(v), e[order], loads[order], covariance, rss,
                      values.size, effective, float(best_bic), tried, bool(at_limit))


# --- the record --------------------------------------------------------------------------------

def find_vehicles(bridge, time, values, quantities, positions, neutral_axis_distance=None, *,
                  directions=DIRECTIONS, speeds=SEARCH_SPEEDS, static_correction=True,
                  max_vehicles: int = MAX_VEHICLES,
                  min_axle_load: float = DEFAULT_LIMITS["road"][0],
                  traffic: str = "road") -> list[VehicleFit]:
    """Every vehicle in a record of the detecting channels (see the module docstring).

    Parameters
    ----------
    bridge : Beam or FiniteElementBeam
    time : (N,) s, uniformly sampled; values : (N, l) readings of the detecting channels (SI)
    quantities, positions : one per channel (m); neutral_axis_distance : m, strain gauges
    directions : the directions the site carries ("left_to_right", "right_to_left")
    speeds : (low, high) m/s searched
    min_axle_load : N; a fit whose every axle is lighter (the misfit of another vehicle's
        steps, not a vehicle: the site's ``[checks] min_axle_weight``) is dropped
    traffic : "road" or "rail" (``[traffic] kind``): the :data:`AXLE_RULES` of one vehicle

    Returns
    -------
    list of VehicleFit, in entry order.
    """
    # the fits' Jacobians are tall and a handful of columns wide: BLAS threads only contend
    # (an SVD of one was 30 times slower with two threads on a busy machine)
    with _blas_controller().limit(limits=1):
        fits, order = _find_vehicles(bridge, time, values, quantities, positions,
                                     neutral_axis_distance, directions, speeds,
                                     static_correction, max_vehicles, min_axle_load, traffic)
        if order == 1:
            return fits
        # kinks only: the record's events that no resolved axle explains (a train on a long
        # span, whose kinks are below the noise; a road vehicle's bounce taken for axles) are
        # found from their whole response, which then replaces the fits there it rejects and
        # any whose axles the kinks could not have resolved
        resolved = [f for f in fits if not f.unresolved]
        found, rejected = _found_by_response(bridge, time, values, quantities, positions,
                                             neutral_axis_distance, directions, speeds,
                                             static_correction, min_axle_load, traffic,
                                             resolved)
        replaced = [f for f in fits if f.unresolved
                    and any(_overlap(_crossing(f, bridge), _crossing(g, bridge))
                            for g in found)] + rejected
        return sorted([f for f in fits if all(f is not r for r in replaced)] + found,
                      key=lambda f: f.entries[0])


def _crossing(fit: VehicleFit, bridge) -> tuple[float, float]:
    """(start, end) s of a fit's crossing, a period before its entry to its tail's end."""
    period = 1.0 / float(bridge.frequencies[0])
    return (float(fit.entries[0]) - period,
            float(fit.entries[-1]) + bridge.span / fit.speed + TAIL_PERIODS * period)


def _overlap(a, b) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


def _found_by_response(bridge, time, values, quantities, positions, neutral_axis_distance,
                       directions, speeds, static_correction, min_axle_load, traffic,
                       fits) -> tuple[list[VehicleFit], list[VehicleFit]]:
    """(found, rejected): the vehicles :func:`.response_finding.find_by_response` finds
    where the kinks' ``fits`` do not explain the whole response, as fits with their speed's
    spread only and the finding that their axles (the load groups) are not resolved, and
    the direction when the record cannot tell; and the ``fits`` they replace."""
    from .response_finding import find_by_response

    rules = AXLE_RULES[traffic]
    claims = [(f.direction, f.speed, f.entries) for f in fits]
    found = find_by_response(bridge, time, values, quantities, positions,
                             neutral_axis_distance, directions=directions, speeds=speeds,
                             static_correction=static_correction,
                             min_spacing=rules.min_spacing, max_spacing=rules.max_spacing,
                             max_length=rules.max_length,
                             min_load=min_axle_load, claims=claims)
    rejected = [fits[i] for i in sorted({i for f in found for i in f.replaces})]
    out = []
    for f in found:
        covariance = np.full((f.entries.size + 1,) * 2, np.nan)
        covariance[0, 0] = f.speed_std ** 2
        note = (f"axles not resolved: found from its whole response ({f.loads.size} load "
                f"groups of {f.loads.sum() / 1e3:.0f} kN in all), its axles' kinks below the "
                "noise; speed and gross are measured, the axles and spacings are not")
        if not f.direction_determined:
            note += ("; direction not determined: both directions fit the record (likelihood "
                     f"ratio {f.direction_ratio:.1f}; gauges symmetric about mid-span cannot "
                     "tell them apart)")
        out.append(VehicleFit(f.direction, f.speed, f.entries, f.loads, covariance,
                              float("nan"), 0, 0.0, float("nan"), {}, f.at_limit, note=note))
    return out, rejected


@functools.cache
def _blas_controller():
    """The process's BLAS thread pools (numpy's and scipy's), found once: finding them
    walks the loaded libraries (tens of ms, a short record's whole detection)."""
    import scipy.linalg  # noqa: F401  (scipy's own BLAS, loaded before it is looked for)
    import scipy.optimize  # noqa: F401
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _detecting_signatures(bridge, quantities, positions, neutral_axis_distance):
    """The axle signatures of the detecting channels (steps before kinks) and the positions
    they show axles at; refused unless they show two (the speed is the lag between them),
    warned of when they are kinks only."""
    signatures = detection_signatures(axle_signatures(bridge, quantities, positions,
                                                      neutral_axis_distance))
    places = {round(s.position, 9) for s in signatures}
    if len(places) < 2:
        raise IdentificationError(
            "axle_detection: the detecting channels (every gauge, unless [axle_detection] "
            "sensors names them) show axles at one position only "
            f"({', '.join(map(str, sorted(places))) or 'none'} m): the speed needs the lag "
            "between two (shear gauges at two sections, or the reactions of two supports); "
            "or give [axle_sensors] (road detectors) or the [vehicle]")
    if signatures[0].order == 2:
        import warnings

        warnings.warn(
            "axle_detection: the detecting sensors have kinks only (moment or strain gauges): "
            "a kink's second difference is P v / rate, far below a step's P, so light axles "
            "and long spans go unseen (see docs/methods.md, Nothing on the road); add shear "
            "or reaction gauges", MovingForceWarning, stacklevel=4)
    return signatures, places


def _detected_groups(detector, allowed, max_vehicles: int, crossing) -> list[tuple]:
    """The vehicles the detection sees, strongest first: (strength, direction, speed,
    candidate entry times, their z). Each is masked out before the next is looked for; a
    weak one inside a stronger one's crossing (under LEFTOVER_RATIO of it) is what the
    stronger one leaves, not a vehicle."""
    groups = []
    spared = set()
    for _ in range(max_vehicles):
        z, direction, speed, when = _strongest(detector, allowed)
        if z < DETECTION_Z:
            break
        found_speed, found_when = speed, when
        speed, when = detector.vehicle_speed(direction, when)
        candidates, strengths = detector.candidates(direction, speed, when)
        if not any(z < LEFTOVER_RATIO * g[0] and crossing(g[2], g[3], found_when)
                   for g in groups):
            groups.append((z, direction, speed, candidates, strengths))
        detector.mask(direction, speed, np.append(candidates, when))
        # the detection's own spikes, unless the vehicle's speed took a stronger vehicle
        # following it (its axles are then not among the candidates): once masked, that one
        # no longer outweighs it, and the next search finds the detection's own vehicle
        near = 0.5 * detector.rules.min_spacing / speed
        key = (direction, round(found_when, 6))
        if np.min(np.abs(candidates - found_when)) <= near or key in spared:
            detector.mask(direction, found_speed, [found_when])
        else:
            spared.add(key)
    return groups


def _fit_or_default_counts(model, time, values, weights, direction, speed, candidates,
                           strengths, speeds, counts, penalty, memo, rules):
    """(fit or None, the axle counts whose fit answered): :func:`fit_vehicle` with these
    ``counts``; where they give no vehicle, with its default counts (when those differ), and
    the counts that answered are then the default ones (None)."""
    fit = fit_vehicle(model, time, values, weights, direction, speed, candidates, strengths,
                      speeds, counts, penalty, memo)
    if fit is not None or counts is None:
        return fit, counts
    most = min(len(candidates), rules.max_axles)
    defaults = set(range(max(1, most - rules.dropped), most + 1))
    if set(counts) & set(range(1, len(candidates) + 1)) != defaults:
        fit = fit_vehicle(model, time, values, weights, direction, speed, candidates,
                          strengths, speeds, search_penalty=penalty, memo=memo)
    return fit, None


class _Responses:
    """Each fit's response over the record (N, l), computed once: every other vehicle's is
    subtracted from each group at each sweep."""

    def __init__(self, model: _Model, time: np.ndarray):
        self.model, self.time, self.kept = model, time, {}

    def __call__(self, fit: VehicleFit) -> np.ndarray:
        kept = self.kept.get(id(fit))  # the fit is kept with it: its id is not reused
        if kept is None:
            kept = self.kept[id(fit)] = (fit, np.einsum("nlk,k->nl", self.model.columns(
                fit.direction, fit.speed, fit.entries, self.time), fit.loads))
        return kept[1]


def _vehicles_besides(fits, i) -> tuple:
    """(group, axle count) of the vehicles fitted to the groups other than ``i``."""
    return tuple((j, f.entries.size) for j, f in enumerate(fits) if j != i and f is not None)


class _FitMemory:
    """Each detected group's last fit in :func:`_find_vehicles`: its inputs, the others'
    vehicles (their axle counts) and the answer.

    A fit is deterministic: asked again with the same start and values that differ from the
    last ones by less than one noise variance in all, it is not redone; nor is a group no
    vehicle explained while the others' vehicles are the same ones (a refinement of their
    speeds and loads moves their responses by far less than the spikes the group left
    unexplained: it is tried again when another vehicle is found or lost, or changes its
    axle count). ``key``: (direction, speed, candidate entries, their strengths).
    """

    def __init__(self, groups: int, weights: np.ndarray):
        self.weights = weights
        self.attempts = [(None, None, None, None)] * groups
        self.memos = [None] * groups

    def memo_of(self, i, key, values) -> dict:
        """Group i's fits kept from its last call if that one fitted the same values from the
        same start (a fresh memo otherwise, kept as the group's)."""
        last_key, last, _, _ = self.attempts[i]
        if not (self.memos[i] is not None and last_key[:4] == key
                and np.array_equal(values, last)):
            self.memos[i] = {}
        return self.memos[i]

    def repeated(self, i, key, counts, values, besides):
        """The answer of group i's last fit if this one is the same, else False."""
        last_key, last, last_besides, answer = self.attempts[i]
        if last_key is None or last_key != (*key, None if counts is None else tuple(counts)):
            return False
        if answer is None and last_besides == besides:
            return None
        if values.shape != last.shape or float(np.sum(((values - last) * self.weights) ** 2)) \
                >= 1.0:
            return False
        return answer

    def keep(self, i, key, counts, values, besides, fit) -> None:
        """Group i's fit of ``values`` with these axle ``counts`` (None: the default ones)."""
        self.attempts[i] = ((*key, None if counts is None else tuple(counts)), values,
                            besides, fit)


def _find_vehicles(bridge, time, values, quantities, positions, neutral_axis_distance,
                   directions, speeds, static_correction, max_vehicles, min_axle_load,
                   traffic):
    """(fits, the detecting signatures' order: 1 steps, 2 kinks) of :func:`find_vehicles`'s
    steps 1-5."""
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float).reshape(time.size, -1)
    if time.size < 16:
        raise IdentificationError("the record is too short to find vehicles in")
    signatures, places = _detecting_signatures(bridge, quantities, positions,
                                               neutral_axis_distance)
    rules = AXLE_RULES[traffic]
    rate = (time.size - 1) / (time[-1] - time[0])
    time, values = _averaged(time, values, max(1, int(rate // DETECTION_RATE)))
    interval = float((time[-1] - time[0]) / (time.size - 1))
    low, high = map(float, speeds)
    grid = np.exp(np.arange(np.log(low / SEARCH_MARGIN), np.log(high * SEARCH_MARGIN) + 1e-9,
                            np.log(SPEED_RATIO)))
    allowed = [1 if d == DIRECTIONS[0] else -1 for d in directions]
    model = _Model(bridge, tuple(quantities), tuple(positions), neutral_axis_distance,
                   static_correction, interval, tuple(sorted(places)), rules)
    noise = robust_sigma(np.diff(values, axis=0)) / np.sqrt(2.0)
    weights = 1.0 / np.where(noise > 0, noise, 1.0)
    residual = values - np.median(values, axis=0)
    period = 1.0 / float(bridge.frequencies[0])

    def window(direction, speed, entries):
        start = np.min(entries) - period
        end = np.max(entries) + bridge.span / speed + TAIL_PERIODS * period
        return (time >= start) & (time <= end)

    def crossing(speed, entries, when):
        return (np.min(entries) - period <= when
                <= np.max(entries) + bridge.span / speed + TAIL_PERIODS * period)

    response = _Responses(model, time)
    detector = _Detector.of(time, residual, signatures, bridge.span, grid, rules)
    groups = _detected_groups(detector, allowed, max_vehicles, crossing)
    # the detection tried every sample, speed and direction: the best of them under noise
    # alone is far above a single test's level (a look-elsewhere correction)
    penalty = 2.0 * np.log(detector.time.size * grid.size * len(allowed))
    fits: list[VehicleFit | None] = [None] * len(groups)
    pools = [(g[3], g[4]) for g in groups]
    memory = _FitMemory(len(groups), weights)
    # all candidates of each while the others are unknown, then the axle count of each with
    # all the others subtracted, then once more from there
    for sweep in range(3 if len(groups) > 1 else 1):
        for i, (_, direction, speed, _, _) in enumerate(groups):
            others = [f for j, f in enumerate(fits) if j != i and f is not None]
            target = residual - sum((response(f) for f in others), np.zeros_like(residual))
            previous = fits[i]
            if previous is not None and sweep == 2:  # from the fitted axles, at their speed;
                # before, from the detection: a first fit with every candidate (a spurious one
                # among them) may have pulled the speed away
                direction, speed = previous.direction, previous.speed
            candidates, strengths = pools[i]
            inside = window(direction, speed, candidates)
            if sweep == 0 and len(groups) > 1:  # every candidate while the others are unknown
                counts = [min(len(candidates), rules.max_axles)]
            elif sweep == 2 and previous is not None:
                counts = range(previous.entries.size - 1, previous.entries.size + 2)
            else:  # the axle count chosen with the others subtracted
                counts = None
            key = (direction, speed, tuple(candidates), tuple(strengths))
            besides = _vehicles_besides(fits, i)
            fit = memory.repeated(i, key, counts, target[inside], besides)
            if fit is False:
                fit, answered = _fit_or_default_counts(
                    model, time[inside], target[inside], weights, direction, speed,
                    candidates, strengths, (low, high), counts, penalty,
                    memory.memo_of(i, key, target[inside]), rules)
                memory.keep(i, key, answered, target[inside], besides, fit)
            if fit is not None:
                fits[i] = fit
                if sweep == 1:  # the last sweep starts from the fitted axles
                    pools[i] = _refitted_pool(fit, candidates, strengths, rules)
    kept = [f for f in fits if f is not None and f.loads.max() >= min_axle_load]
    return (sorted((_resolved(f, detector) for f in kept), key=lambda f: f.entries[0]),
            signatures[0].order)


def _refitted_pool(fit: VehicleFit, candidates, strengths, rules: AxleRules) -> tuple:
    """(entries s, strengths) the last sweep starts a vehicle from: its fitted axles first
    (the strongest), then the candidates that are none of them. A candidate within half the
    closest spacing of a fitted axle is that axle's own detection (the fit moved it by less
    than its reach): a start with both is the same spike twice, which no fit makes two
    admissible axles of."""
    gaps = np.abs(np.asarray(candidates)[:, None] - fit.entries[None, :]).min(axis=1)
    others = gaps * fit.speed >= 0.5 * rules.min_spacing
    return (np.concatenate((fit.entries, np.asarray(candidates)[others])),
            np.concatenate((np.full(fit.entries.size, np.inf), np.asarray(strengths)[others])))


def _resolved(fit: VehicleFit, detector: _Detector) -> VehicleFit:
    """The fit, marked (:attr:`VehicleFit.unresolved`, no spreads) when even its heaviest
    axle's own spikes cannot start a detection (DETECTION_Z combined, PRESENCE_Z at every
    place, noise aside): the detection that started it was not of these axles (the bridge's
    ringing or noise aligned at some speed), so its speed and axles are not measured. Kinks
    at long spans: a kink's spike P v / rate against the noise of a second difference,
    which grows with the response's peak (the span) while the kink does not."""
    from dataclasses import replace

    load = float(fit.loads.max())
    combined, z, where = detector.axle_reach(load, fit.speed)
    if combined >= DETECTION_Z and z >= PRESENCE_Z:
        return fit
    kind = "kinks" if detector.signatures[0].order == 2 else "steps"
    return replace(fit, covariance=None, unresolved=(
        f"axles not resolved: the {kind} of its heaviest axle ({load / 1e3:.0f} kN at "
        f"{fit.speed:.1f} m/s) score at most z = {combined:.1f} combined and {z:.1f} at "
        f"{where:g} m, below the detection's {DETECTION_Z:g} and {PRESENCE_Z:g}: speed, "
        "entry and axles are not measured (use shear or reaction gauges, or a lower noise)"))


def _refined(size: int, coarse: np.ndarray) -> np.ndarray:
    """Indices of the fine grid (``size`` speeds) within COARSE of the best
    COARSE_CANDIDATES local maxima of ``coarse`` (a value on every COARSE-th speed)."""
    padded = np.concatenate((coarse[:1], coarse, coarse[-1:]))
    local = np.flatnonzero((coarse >= padded[:-2]) & (coarse >= padded[2:]))
    best = local[np.argsort(-coarse[local], kind="stable")[:COARSE_CANDIDATES]]
    near = (COARSE * best[:, None] + np.arange(-COARSE, COARSE + 1)[None, :]).ravel()
    return np.unique(near[(near >= 0) & (near < size)])


def _strongest(detector: _Detector, allowed):
    """(z, direction, speed, time) of the strongest axle: over a grid COARSE times wider,
    then the fine grid around the best speeds of each direction."""
    best = (-np.inf, 1, float(detector.speeds[0]), float(detector.time[0]))
    speeds = detector.speeds
    for direction in allowed:
        # the widened statistic ranks speeds roughly: the best few local maxima are searched
        coarse = detector.grid_rows(direction, np.arange(0, speeds.size, COARSE),
                                    SPEED_RATIO ** COARSE)
        fine = _refined(speeds.size, np.array([row[2] for row in coarse]))
        rows = detector.grid_rows(direction, fine, SPEED_RATIO)
        # the first of the largest, as the argmax over the rows stacked
        row = int(np.argmax([r[2] for r in rows]))
        if rows[row][2] > best[0]:
            best = (rows[row][2], direction, float(speeds[fine[row]]),
                    float(detector.time[rows[row][3]]))
    return best


def detected_vehicles(fits: list[VehicleFit], span: float) -> list[DetectedVehicle]:
    """The fits as the package's DetectedVehicle rows (index from 0, entry order)."""
    return [fit.detected(i, span) for i, fit in enumerate(fits)]


# --- identify: a vehicle given without its layout ------------------------------------------------

@dataclass(frozen=True)
class LayoutReport:
    """What :func:`estimate_layouts` found: per vehicle (index from 0) its fit."""

    fits: dict

    def summary(self) -> dict:
        """JSON-ready, as a refinement's summary (``details["kinematics"]``): one entry per
        parameter estimated (speed, entry time, every spacing) with its standard deviation,
        and per vehicle the axle count chosen with the BIC of every count tried."""
        parameters, counts = [], []
        for index, fit in self.fits.items():
            spreads = (np.sqrt(np.diag(fit.covariance)) if fit.covariance is not None
                       else np.full(fit.entries.size + 1, np.nan))

            def std(i, spreads=spreads):
                return float(spreads[i])
            common = {"vehicle": index + 1, "given": None, "kept": False, "estimated": True}
            parameters.append({**common, "parameter": "speed", "refined": fit.speed,
                               "std": std(0), "unit": "m/s", "start": fit.speed,
                               **({"at_limit": True} if fit.at_limit else {})})
            parameters.append({**common, "parameter": "entry_time",
                               "refined": float(fit.entries[0]), "std": std(1), "unit": "s",
                               "start": float(fit.entries[0])})
            spacings = np.diff(fit.axle_offsets)
            offsets_std = fit.offsets_std()
            for i, spacing in enumerate(spacings):
                spread = (float(np.hypot(offsets_std[i + 1], offsets_std[i])) if i else
                          float(offsets_std[1]))
                parameters.append({**common, "parameter": "spacing", "axles": [i + 1, i + 2],
                                   "refined": float(spacing), "std": spread, "unit": "m",
                                   "start": float(spacing)})
            counts.append({"vehicle": index + 1, "axles": int(fit.entries.size),
                           "bic": {str(k): (None if b is None else float(b))
                                   for k, b in fit.tried.items()},
                           "direction": DIRECTIONS[0] if fit.direction > 0 else DIRECTIONS[1],
                           "axle_loads": [float(p) for p in fit.loads]})
        return {"parameters": parameters, "axle_counts": counts,
                "method": "axle_finding (BIC over the axle count, maximum likelihood)"}

    def findings(self) -> list[dict]:
        """"suspect": a speed found at the limit of the speeds searched, or axles the
        detection cannot have resolved (:attr:`VehicleFit.unresolved`); "warning": a vehicle
        found from its whole response (:attr:`VehicleFit.note`)."""
        limits = [{"check": "kinematics", "severity": "suspect",
                   "message": f"vehicle {i + 1} speed at the search limit: the record fits "
                              f"best at {fit.speed:.2f} m/s, an end of the speeds searched"}
                  for i, fit in self.fits.items() if fit.at_limit]
        return limits + [{"check": "kinematics", "severity": "suspect",
                          "message": f"vehicle {i + 1} {fit.unresolved}"}
                         for i, fit in self.fits.items() if fit.unresolved] + [
            {"check": "kinematics", "severity": "warning",
             "message": f"vehicle {i + 1} {fit.note}"}
            for i, fit in self.fits.items() if fit.note]


def estimate_layouts(scenario, record):
    """The scenario's vehicles without axle offsets (``VehicleSpec.unknown``) found in the
    record: axle count (the one given, or by BIC), spacings, speed and entry time, each in
    its given direction; the strongest vehicles found are matched to them in entry order.

    The detecting channels are ``[axle_detection] sensors`` when the scenario has them, else
    every gauge. Returns (scenario with those layouts, :class:`LayoutReport`).

    Raises
    ------
    IdentificationError
        Fewer vehicles found than the scenario leaves without a layout.
    """
    from dataclasses import replace

    wanted = [i for i, v in enumerate(scenario.vehicles) if "axle_offsets" in v.unknown]
    sensors = scenario.sensors
    channels = (scenario.axle_detection.channels(sensors.names)
                if scenario.axle_detection is not None else list(range(sensors.count)))
    speeds = ((scenario.axle_detection.min_speed, scenario.axle_detection.max_speed)
              if scenario.axle_detection is not None else SEARCH_SPEEDS)
    values = np.asarray(record.values, dtype=float)[:, channels]
    directions = tuple(dict.fromkeys(scenario.vehicles[i].layout.direction for i in wanted))
    # on a deck the sections' totals over their girders, on the equivalent beam
    bridge, values, quantities, positions, distances = detecting_channels(scenario, channels,
                                                                          values)
    fits = find_vehicles(bridge, record.time, values, quantities, positions, distances,
                         directions=directions, speeds=speeds,
                         static_correction=scenario.static_correction,
                         min_axle_load=scenario.traffic.min_axle_weight,
                         traffic=scenario.traffic.kind)
    found = {}
    vehicles = list(scenario.vehicles)
    for index in wanted:
        spec = scenario.vehicles[index]
        sign = 1 if spec.layout.direction == DIRECTIONS[0] else -1
        mine = [f for f in fits if f.direction == sign and f not in found.values()
                and (spec.axle_count is None or f.entries.size == spec.axle_count)]
        if not mine:
            count = "" if spec.axle_count is None else f" with {spec.axle_count} axles"
            raise IdentificationError(
                f"no vehicle{count} travelling {spec.layout.direction} was found in the record "
                f"(vehicle {index + 1} has no axle_offsets: they are found from gauges with "
                "sharp axle signatures, shear or reaction gauges at two sections)")
        strongest = sorted(mine, key=lambda f: -float(np.sum(f.loads)))[0]
        found[index] = strongest
        layout = replace(spec.layout, speed=strongest.speed,
                         axle_offsets=tuple(float(d) for d in strongest.axle_offsets),
                         entry_time=float(strongest.entries[0]))
        vehicles[index] = replace(spec, layout=layout, unknown=(), axle_count=None)
    return scenario.with_changes(vehicles=tuple(vehicles)), LayoutReport(found)
