"""Kinematics not given: a vehicle's speed and entry time found from the bridge record.

A scenario may leave a vehicle's speed and entry time unknown (``VehicleSpec.unknown``, see
scenario.py). They are found in two stages:

1. :func:`search_kinematics`, a global start. For one speed the response to constant axle
   loads is a sum of time-shifted copies of one template per axle group (the forward
   operator's response to a unit load on the group's axles, dynamics and static correction
   included), so the constant-load least-squares fit of the record at every entry time at
   once is a handful of cross-correlations: the explained energy ``b(s)^T G^-1 b(s)`` with
   ``b`` the correlations of the record with the templates at shift ``s`` and ``G`` the
   templates' Gram matrix. Each gauge's zero offset and drift (``record.remove_offsets``,
   polynomials of ``record.drift_order``) are nuisance columns of the same fit, eliminated in
   closed form (a Schur complement whose cross terms are windowed sums of the templates, by
   cumulative sums), so an offset moves no peak. The record is taken as the whole crossing:
   the model predicts the bridge at rest outside it. Fits with a negative group load are not
   candidates. Speeds run over a geometric grid (``SPEED_RATIO`` apart) within
   ``SEARCH_SPEEDS`` or the ``[axle_sensors]`` ``min_speed``/``max_speed``; the step around
   the best is halved ``HALVINGS`` times (the better of the two midpoints, if better), and the
   best speed and shift are interpolated (parabolas through their neighbours, the speed in
   log speed).
   A best speed at an end of the grid is a finding, "speed at the search limit" (severity
   "suspect"). The search runs on the record averaged down to ``SEARCH_RATE`` (at least ten
   samples per period of the first mode).
2. :func:`.kinematics.refine_kinematics` from that start: maximum likelihood of the
   smoother within ``SPEED_BOUND`` of the start speed and an entry-time bound that covers the
   start's error (a speed error moves the best entry by its share of the crossing), with the
   spread from the likelihood's curvature, as ``--refine-kinematics`` reports it. Estimated
   values are never "kept": they have no given value.

:func:`find_kinematics` composes both with the record's conditioning: a first, uniform and
notched copy of the record for the search (its offsets cannot be estimated before the quiet
stretches are known), then the full conditioning with the start kinematics, then the
refinement. ``identify`` and ``calibrate`` call it for every scenario with unknowns.

Several vehicles: the constant-load fit holds the vehicles given (and those placed) as
nuisance columns; the strongest distinct starts of each unknown one alone are combined and
judged by the joint fit (a single vehicle's template passes for two vehicles sharing the
span), the best combination searched again vehicle by vehicle with the others placed;
vehicles alike (same axles and direction) take the starts in entry order.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import IdentificationError, MovingForceWarning
from ..model.measure import Record
from ..model.operator import MovingForceOperator
from ..scenario import Scenario
from .kinematics import ENTRY_BOUND, SPEED_BOUND, KinematicsReport, refine_kinematics
from .weights import DEFAULT_GROUP_SPACING, axle_groups

#: Speeds searched (m/s) when the scenario has no ``[axle_sensors]`` speed limits: a walking
#: pace in a traffic jam to 180 km/h.
SEARCH_SPEEDS = (3.0, 50.0)
#: Ratio of consecutive speeds of the search grid. The explained energy is one broad peak in
#: the speed (measured: 99.8% of the record's energy at the truth, 99% at 6% off, 97% at 12%
#: off, on a 25 m span, for two and six axles), so 10% steps cannot miss it; halving the step
#: twice around the best and a parabola through the best three put the start within a few
#: tenths of a percent, well within the likelihood's reach (SPEED_BOUND).
SPEED_RATIO = 1.1
HALVINGS = 2
#: The search runs on the record averaged down to about this rate (Hz), or ten samples per
#: period of the first mode if more: the quasi-static response it matches lies far below,
#: and the cost is linear in the samples.
SEARCH_RATE = 100.0
#: Free vibration kept in a template after its last axle leaves, in fundamental periods.
TEMPLATE_TAIL = 1.0


@dataclass(frozen=True)
class SearchResult:
    """The global start of one vehicle (:func:`search_kinematics`).

    vehicle : index from 0; unknown : the kinematics searched ("speed", "entry_time");
    speed (m/s), entry_time (s) : the start; speed_range : (low, high) m/s searched (the given
    speed twice when it is known); speeds : grid points; at_limit : the best speed is an end
    of the grid; explained : share of the record's energy (after the nuisance columns) the
    constant-load fit explains there; weights : its group loads, N; shares_span : the other
    vehicles with unknowns (indices from 0) found on the span at the same time.
    """

    vehicle: int
    unknown: tuple[str, ...]
    speed: float
    entry_time: float
    speed_range: tuple[float, float]
    speeds: int
    at_limit: bool
    explained: float
    weights: tuple[float, ...]
    shares_span: tuple[int, ...] = ()

    def summary(self) -> dict:
        """JSON-ready (SI units)."""
        return {"vehicle": self.vehicle + 1, "estimated": list(self.unknown),
                "speed_range": [float(v) for v in self.speed_range], "speeds": self.speeds,
                "start_speed": float(self.speed), "start_entry_time": float(self.entry_time),
                "at_limit": bool(self.at_limit), "explained": float(self.explained),
                "group_weights": [float(w) for w in self.weights],
                "shares_span": [i + 1 for i in self.shares_span]}

    def findings(self) -> list[dict]:
        """"suspect" findings: the search ended at an end of its speed range; the vehicle was
        found on the span together with another whose kinematics were found too (the search
        cannot tell two vehicles from one long one: they may be merged or swapped)."""
        prefix = f"vehicle {self.vehicle + 1} " if self.vehicle else ""
        out = []
        if self.at_limit:
            low, high = self.speed_range
            side = "lowest" if self.speed <= np.sqrt(low * high) else "highest"
            out.append({"check": "kinematics", "severity": "suspect",
                        "message": f"{prefix}speed at the search limit: the record fits best at "
                                   f"{self.speed:.2f} m/s, the {side} speed searched ({low:g}-"
                                   f"{high:g} m/s); the true speed may lie beyond it (or the "
                                   "record does not hold the whole crossing)"})
        later = [i for i in self.shares_span if i > self.vehicle]  # said once per pair
        if later:
            others = ", ".join(str(i + 1) for i in later)
            out.append({"check": "kinematics", "severity": "suspect",
                        "message": f"vehicles {self.vehicle + 1} and {others} were both found "
                                   "on the span at once: from the bridge alone two vehicles "
                                   "there can pass for one long one, so their speeds and entry "
                                   "times may be merged or swapped (give their entry times, or "
                                   "use axle detectors)"})
        return out


def speed_limits(scenario: Scenario) -> tuple[float, float]:
    """(low, high) m/s searched: ``[axle_sensors]`` ``min_speed``/``max_speed`` when the
    scenario has axle detectors, else :data:`SEARCH_SPEEDS`."""
    detectors = scenario.axle_sensors
    if detectors is not None:
        return float(detectors.min_speed), float(detectors.max_speed)
    return SEARCH_SPEEDS


def speed_grid(low: float, high: float, ratio: float = SPEED_RATIO) -> np.ndarray:
    """Geometric grid of speeds (m/s) from ``low`` to ``high`` (both included), at most
    ``ratio`` apart."""
    if not (np.isfinite(low) and np.isfinite(high) and 0 < low < high):
        raise IdentificationError(f"the speeds searched must be 0 < low < high (m/s), got "
                                  f"{low!r}, {high!r}")
    count = int(np.ceil(np.log(high / low) / np.log(ratio))) + 1
    return np.geomspace(low, high, max(count, 2))


def group_templates(scenario: Scenario, layout, groups, interval: float, samples: int,
                    offset: float = 0.0) -> np.ndarray:
    """(samples, l, g) responses of the scenario's gauges to a unit constant load (1 N) on
    every axle of each group of ``layout``, the first axle entering ``offset`` intervals after
    the first sample and the beam at rest before (the forward operator: modes, damping and
    static correction of the scenario). ``groups`` lists axle indices of the layout."""
    sensors = scenario.sensors
    time = interval * np.arange(samples)
    operator = MovingForceOperator(scenario.bridge, (replace(layout, entry_time=offset
                                                             * interval),),
                                   time, sensors.quantities, sensors.positions,
                                   scenario.static_correction, sensors.neutral_axis_distances)
    membership = np.zeros((layout.axles, len(groups)))
    for g, members in enumerate(groups):
        membership[list(members), g] = 1.0
    return operator.responses_of(operator.on_span[:, :, None] * membership[None])


def _averaged(time, values, factor: int):
    """The record averaged over blocks of ``factor`` samples, each block at its mean time."""
    if factor <= 1:
        return time, values
    blocks = time.size // factor
    time = time[:blocks * factor].reshape(blocks, factor).mean(axis=1)
    values = values[:blocks * factor].reshape(blocks, factor, -1).mean(axis=1)
    return time, values


def _polynomials(samples: int, order: int) -> tuple[np.ndarray, float, float]:
    """(order + 1, N) monomials ((n - centre) / half)^p over the record, centre, half."""
    centre = 0.5 * (samples - 1)
    half = max(centre, 1.0)
    n = (np.arange(samples) - centre) / half
    return np.vstack([n**p for p in range(order + 1)]), centre, half


def _windowed_moments(templates, shifts, samples: int, centre: float, half: float,
                      order: int) -> np.ndarray:
    """(S, g, l, order + 1): sum over the record's samples n of ((n - centre)/half)^p
    times the template at n - s, for every shift s: the cross terms of the templates with the
    nuisance polynomials, by cumulative sums of m^q u[m] and the binomial expansion of
    (m + s - centre)^p (no correlation needed)."""
    from math import comb

    length = templates.shape[0]
    m = np.arange(length) / half
    sums = np.zeros((order + 1, length + 1) + templates.shape[1:])
    for q in range(order + 1):
        sums[q, 1:] = np.cumsum(templates * (m**q)[:, None, None], axis=0)
    low = np.clip(-shifts, 0, length)
    high = np.clip(samples - shifts, 0, length)
    windowed = sums[:, high] - sums[:, low]  # (q, S, l, g)
    lag = (shifts - centre) / half
    out = np.zeros((shifts.size, templates.shape[2], templates.shape[1], order + 1))
    for p in range(order + 1):
        total = sum(comb(p, q) * lag[:, None, None] ** (p - q) * windowed[q]
                    for q in range(p + 1))
        out[..., p] = np.swapaxes(total, 1, 2)
    return out


@dataclass
class _Target:
    """The record prepared for the search, freed of its nuisance: each gauge's offset and
    drift polynomials (projected out of the values here, and out of the templates through
    their windowed moments), then the responses of the vehicles already placed (``fixed``,
    themselves freed of the polynomials), with their Gram matrix inverted once."""

    time: np.ndarray
    values: np.ndarray  # (N, l), channel-weighted, the polynomials projected out
    order: int | None  # polynomial order of the offsets and drift, None: none
    centre: float
    half: float
    polynomial_inverse: np.ndarray | None  # (P+1, P+1)
    fixed: np.ndarray | None  # (N, l, q) group responses of the vehicles placed
    fixed_inverse: np.ndarray | None  # (q, q)
    fixed_rhs: np.ndarray | None  # (q,) their products with the values
    energy: float  # record energy the nuisance leaves, for the explained share
    spectra: dict = field(default_factory=dict)  # FFT size -> rfft of values and fixed

    def spectrum(self, size: int):
        """rfft of the values (F, l) and of the fixed columns (F, l, q) or None."""
        if size not in self.spectra:
            self.spectra[size] = (
                np.fft.rfft(self.values, size, axis=0),
                None if self.fixed is None else np.fft.rfft(self.fixed, size, axis=0))
        return self.spectra[size]

    @property
    def interval(self) -> float:
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))


def _target(scenario: Scenario, time, values, fixed=None) -> _Target:
    """``values`` (N, l) on ``time``; ``fixed`` (N, l, q) responses of placed vehicles."""
    values = np.asarray(values, dtype=float)
    if len(set(scenario.sensors.quantities)) > 1:  # mixed units: weigh channels by their RMS
        rms = np.sqrt(np.mean(values**2, axis=0))
        weight = 1.0 / np.where(rms > 0, rms, 1.0)
        values = values * weight
        fixed = None if fixed is None else fixed * weight[None, :, None]
    order = scenario.record.drift_order if scenario.record.remove_offsets else None
    centre, half, inverse = 0.0, 1.0, None
    if order is not None:  # per gauge, projected out of everything the record holds
        polynomials, centre, half = _polynomials(values.shape[0], order)
        inverse = np.linalg.inv(polynomials @ polynomials.T)
        hat = polynomials.T @ inverse  # (N, P+1)
        values = values - hat @ (polynomials @ values)
        if fixed is not None:
            fixed = fixed - np.einsum("np,pm,mlq->nlq", hat, polynomials, fixed)
    energy = float(np.sum(values**2))
    if fixed is None or not fixed.shape[2]:
        return _Target(time, values, order, centre, half, inverse, None, None, None, energy)
    fixed_inverse = np.linalg.pinv(np.einsum("nlq,nlr->qr", fixed, fixed), rcond=1e-12,
                                   hermitian=True)
    rhs = np.einsum("nlq,nl->q", fixed, values)
    energy -= float(rhs @ fixed_inverse @ rhs)
    return _Target(time, values, order, centre, half, inverse, fixed, fixed_inverse, rhs,
                   energy)


def _scores(target: _Target, templates, shifts):
    """(S,) explained energy of the constant-load fit at every shift, beyond the nuisance
    (-inf where a group load is negative or the template is all but outside the record),
    and (S, g) the group loads."""
    samples = target.time.size
    length, channels, groups = templates.shape
    size = int(2 ** np.ceil(np.log2(samples + length)))
    spectrum, fixed = target.spectrum(size)  # (F, l), (F, l, q)
    kernel = np.conj(np.fft.rfft(templates, size, axis=0))  # (F, l, g)
    # sum_n y[n] u[n - s] at s mod size (no wrap: size >= samples + length)
    b = np.fft.irfft(np.einsum("fl,flg->fg", spectrum, kernel), size, axis=0)[shifts % size]
    gram = np.broadcast_to(np.einsum("mlg,mlh->gh", templates, templates),
                           (shifts.size, groups, groups)).copy()
    if target.order is not None:  # the values are free of the polynomials; the templates:
        cross = _windowed_moments(templates, shifts, samples, target.centre, target.half,
                                  target.order)  # (S, g, l, P+1)
        projected = np.einsum("sglp,pq->sglq", cross, target.polynomial_inverse)
        gram -= np.einsum("sglq,shlq->sgh", projected, cross)
    if fixed is not None:  # fixed columns free of the polynomials: no cross term with them
        cross = np.fft.irfft(np.einsum("flq,flg->fgq", fixed, kernel), size,
                             axis=0)[shifts % size]  # (S, g, q)
        projected = cross @ target.fixed_inverse
        gram -= np.einsum("sgq,shq->sgh", projected, cross)
        b = b - projected @ target.fixed_rhs
    scale = np.sqrt(np.einsum("sgg->sg", gram).clip(min=0))
    # a group barely inside the record (or all but its offset) is no candidate
    usable = np.all(scale > 1e-6 * scale.max(initial=0.0), axis=1)
    scores = np.full(shifts.size, -np.inf)
    loads = np.full((shifts.size, groups), np.nan)
    if usable.any():
        s = scale[usable]
        # column-scaled, with a ridge far below any load a record can tell: a tandem's nearly
        # parallel templates stay solvable
        normalised = gram[usable] / (s[:, :, None] * s[:, None, :]) + 1e-10 * np.eye(groups)
        weights = np.linalg.solve(normalised, (b[usable] / s)[..., None])[..., 0] / s
        explained = np.einsum("sg,sg->s", b[usable], weights)
        good = np.all(weights > 0, axis=1)
        index = np.flatnonzero(usable)
        scores[index[good]] = explained[good]
        loads[index] = weights
    return scores, loads


def _vertex(values, index: int) -> float:
    """Offset (-0.5..0.5) of the parabola's vertex through values[index - 1 .. index + 1]."""
    if index <= 0 or index >= len(values) - 1:
        return 0.0
    left, centre, right = values[index - 1], values[index], values[index + 1]
    if not np.all(np.isfinite([left, centre, right])):
        return 0.0
    curvature = left - 2 * centre + right
    if curvature >= 0:
        return 0.0
    return float(np.clip(0.5 * (left - right) / curvature, -0.5, 0.5))


def _refined_speed(score, speed: float, step: float) -> float:
    """The speed (m/s) of the best ``score`` near a grid maximum: the grid's log step
    halved HALVINGS times around it, then the vertex of the parabola through the last
    three points where it scores no worse."""
    for _ in range(HALVINGS):
        step /= 2
        speed = float(max([speed * np.exp(-step), speed, speed * np.exp(step)], key=score))
    around = [score(speed * np.exp(k * step)) for k in (-1, 0, 1)]
    polished = speed * float(np.exp(_vertex(around, 1) * step))
    return polished if score(polished) >= around[1] else speed


def _distinct(peaks, best: tuple[float, float], length: float, count: int) -> list:
    """The best start and the strongest other local maxima ``peaks`` (score, speed, entry)
    that are distinct from every one kept - another speed (beyond CANDIDATE_RATIO) or
    another place (a quarter of the crossing of ``length`` m apart) - ``count`` in all."""
    chosen = [best]
    for _, v, t in sorted(peaks, reverse=True):
        if len(chosen) == count:
            break
        if all(abs(np.log(v / u)) > np.log(CANDIDATE_RATIO) or abs(t - e) > 0.25 * length / v
               for u, e in chosen):
            chosen.append((v, t))
    return chosen


def _search_vehicle(scenario: Scenario, target: _Target, index: int, group_spacing: float,
                    limits, candidates: int = 0):
    """The best start of vehicle ``index``; with ``candidates`` > 0 also (SearchResult, the
    ``candidates`` strongest distinct local maxima of the coarse grid as (speed, entry))."""
    spec = scenario.vehicles[index]
    layout = spec.layout
    groups = axle_groups([layout], group_spacing)
    interval = target.interval
    samples = target.time.size
    span = scenario.bridge.span
    tail = TEMPLATE_TAIL / float(scenario.bridge.frequencies[0])
    unknown = spec.unknown
    if "entry_time" in unknown:
        offset, fixed = 0.0, None
    else:
        position = (float(layout.entry_time) - float(target.time[0])) / interval
        fixed = int(np.floor(position))
        offset = position - fixed
    tried: dict[float, tuple] = {}
    peaks: list[tuple[float, float, float]] = []  # (score, speed, entry) local maxima

    def entry_of(shift, fraction=0.0):
        return (float(layout.entry_time) if fixed is not None
                else float(target.time[0]) + (shift + fraction + offset) * interval)

    def best_at(speed: float):
        """(score, shift, vertex offset, group loads) of the best entry at this speed."""
        if speed not in tried:
            length = int(np.ceil(((span + layout.length) / speed + tail) / interval)) + 1
            templates = group_templates(scenario, replace(layout, speed=float(speed)), groups,
                                        interval, length, offset)
            shifts = (np.arange(-(length - 1), samples) if fixed is None
                      else np.array([fixed]))
            scores, loads = _scores(target, templates, shifts)
            k = int(np.argmax(scores))
            tried[speed] = (scores[k], shifts[k], _vertex(scores, k) if fixed is None else 0.0,
                            loads[k])
            if candidates:
                inner = scores[1:-1]
                local = np.flatnonzero(np.isfinite(inner) & (inner >= scores[:-2])
                                       & (inner > scores[2:])) + 1
                if scores.size == 1:
                    local = np.array([0]) if np.isfinite(scores[0]) else local
                for j in local[np.argsort(scores[local])[::-1][:candidates]]:
                    peaks.append((float(scores[j]), float(speed), entry_of(shifts[j])))
        return tried[speed]

    if "speed" in unknown:
        grid = speed_grid(*limits)
        values = np.array([best_at(float(v))[0] for v in grid])
    else:
        grid = np.array([float(layout.speed)])
        values = np.array([best_at(grid[0])[0]])
    if not np.isfinite(values).any():
        raise IdentificationError(
            f"vehicle {index + 1}: no speed and entry time fit the record with positive axle "
            "loads (is the record a crossing of this vehicle, its gauges' signs right?)")
    i = int(np.argmax(values))
    speed = float(grid[i])
    at_limit = "speed" in unknown and i in (0, grid.size - 1)
    if "speed" in unknown and not at_limit:
        speed = _refined_speed(lambda v: best_at(float(v))[0], speed,
                               float(np.log(grid[1] / grid[0])))
    score, shift, fraction, loads = best_at(speed)
    entry = entry_of(shift, fraction)
    explained = score / target.energy if target.energy > 0 else float("nan")
    result = SearchResult(index, unknown, speed, entry, (float(grid[0]), float(grid[-1])),
                          len(tried), bool(at_limit), float(explained),
                          tuple(float(w) for w in loads))
    if not candidates:
        return result
    return result, _distinct(peaks, (speed, entry), span + layout.length, candidates)


def _placed(scenario: Scenario, index: int, result: SearchResult) -> Scenario:
    spec = scenario.vehicles[index]
    layout = replace(spec.layout, speed=result.speed, entry_time=result.entry_time)
    vehicles = list(scenario.vehicles)
    vehicles[index] = replace(spec, layout=layout, unknown=())
    return scenario.with_changes(vehicles=tuple(vehicles))


def _placed_responses(scenario: Scenario, time, indices, group_spacing: float):
    """(N, l, q) responses on ``time`` to unit loads on every axle group of the vehicles
    ``indices`` (their kinematics known), the beam at rest before ``time[0]``; None if none."""
    if not indices:
        return None
    sensors = scenario.sensors
    out = []
    for i in indices:
        layout = scenario.vehicles[i].layout
        groups = axle_groups([layout], group_spacing)
        membership = np.zeros((layout.axles, len(groups)))
        for g, members in enumerate(groups):
            membership[list(members), g] = 1.0
        operator = MovingForceOperator(scenario.bridge, (layout,), time, sensors.quantities,
                                       sensors.positions, scenario.static_correction,
                                       sensors.neutral_axis_distances)
        out.append(operator.responses_of(operator.on_span[:, :, None] * membership[None]))
    return np.concatenate(out, axis=2)


def _in_entry_order(scenario: Scenario, results: dict) -> dict:
    """Vehicles alike (same axles, direction and unknowns) told apart by their order: the
    found kinematics given to them in the order they enter."""
    alike: dict = {}
    for i in results:
        spec = scenario.vehicles[i]
        alike.setdefault((spec.layout.axle_offsets, spec.layout.direction, spec.unknown),
                         []).append(i)
    out = dict(results)
    for members in alike.values():
        ordered = sorted((results[i] for i in members), key=lambda r: r.entry_time)
        for i, result in zip(sorted(members), ordered, strict=True):
            out[i] = replace(result, vehicle=i)
    return out


#: Several vehicles with unknowns (at most JOINT_VEHICLES): the strongest distinct starts of
#: each alone (JOINT_CANDIDATES[count]) are combined, every combination judged by the joint
#: constant-load fit: a single vehicle's template passes for two vehicles on the span at once
#: (two axle groups far apart), so its best start alone may be no part of the joint one.
JOINT_VEHICLES = 3
JOINT_CANDIDATES = {2: 5, 3: 3}
#: Candidate starts closer than this in speed (ratio) and a quarter crossing in entry time
#: are one.
CANDIDATE_RATIO = 1.15


def search_kinematics(scenario: Scenario, record: Record, *,
                      group_spacing: float = DEFAULT_GROUP_SPACING,
                      speeds: tuple[float, float] | None = None
                      ) -> tuple[Scenario, list[SearchResult]]:
    """The global start of every unknown speed and entry time (see the module docstring).

    Several vehicles: the vehicles given are nuisance columns of every fit. Up to
    ``JOINT_VEHICLES`` with unknowns: the strongest distinct starts of each alone are
    combined and the combination whose joint constant-load fit leaves least of the record
    is kept; beyond, they are placed in the order given. Each is then searched again with
    all the others placed, twice. Vehicles alike (same axles, direction and unknowns) take
    the starts in the order they enter.

    Parameters
    ----------
    scenario : Scenario
        With unknown kinematics (``VehicleSpec.unknown``); the others are used as given.
    record : Record
        Uniformly sampled, SI units (offsets and drift may remain: they are nuisance columns
        when ``record.remove_offsets``).
    group_spacing : float
        Axles closer than this (m) share one load in the fit (tandems, tridems: their
        templates are nearly parallel).
    speeds : (low, high), optional
        Speeds searched, m/s (default :func:`speed_limits`).

    Returns
    -------
    (Scenario, list of SearchResult)
        The scenario with every unknown replaced by its start (``unknown`` cleared), and one
        result per vehicle that had unknowns, in vehicle order.
    """
    from itertools import product

    limits = speed_limits(scenario) if speeds is None else tuple(map(float, speeds))
    time = np.asarray(record.time, dtype=float)
    if time.size < 3:
        raise IdentificationError("the record is too short to search for the kinematics")
    rate = (time.size - 1) / (time[-1] - time[0])
    wanted_rate = max(SEARCH_RATE, 10.0 * float(scenario.bridge.frequencies[0]))
    time, values = _averaged(time, np.asarray(record.values, dtype=float),
                             max(1, int(rate // wanted_rate)))
    original = scenario
    wanted = [i for i, v in enumerate(scenario.vehicles) if v.unknown]
    given = [i for i, v in enumerate(scenario.vehicles) if not v.unknown]

    def search(current: Scenario, index: int, placed, candidates: int = 0):
        fixed = _placed_responses(current, time, [i for i in placed if i != index],
                                  group_spacing)
        local = current.with_changes(vehicles=tuple(
            original.vehicles[i] if i == index else v for i, v in enumerate(current.vehicles)))
        return _search_vehicle(local, _target(current, time, values, fixed), index,
                               group_spacing, limits, candidates)

    def at(current: Scenario, index: int, speed: float, entry: float) -> Scenario:
        spec = current.vehicles[index]
        vehicles = list(current.vehicles)
        vehicles[index] = replace(spec, layout=replace(spec.layout, speed=speed,
                                                       entry_time=entry), unknown=())
        return current.with_changes(vehicles=tuple(vehicles))

    results: dict[int, SearchResult] = {}
    current = original
    if len(wanted) == 1:
        results[wanted[0]] = search(current, wanted[0], given)
    elif len(wanted) <= JOINT_VEHICLES:
        count = JOINT_CANDIDATES[len(wanted)]
        options = {i: search(current, i, given, count)[1] for i in wanted}
        responses = {}  # (vehicle, candidate) -> its group responses on the record
        for i in wanted:
            for c, (speed, entry) in enumerate(options[i]):
                responses[i, c] = _placed_responses(at(original, i, speed, entry), time, [i],
                                                    group_spacing)
        known = _placed_responses(original, time, given, group_spacing)

        def left(combination):
            columns = [responses[i, c] for i, c in zip(wanted, combination, strict=True)]
            fixed = np.concatenate(([known] if known is not None else []) + columns, axis=2)
            return _target(original, time, values, fixed).energy

        best = min(product(*(range(len(options[i])) for i in wanted)), key=left)
        for i, c in zip(wanted, best, strict=True):
            current = at(current, i, *options[i][c])
    else:
        placed = list(given)
        for index in wanted:
            current = _placed(current, index, search(current, index, placed))
            placed.append(index)
    if len(wanted) > 1:  # each again with all the others placed
        everyone = list(range(len(current.vehicles)))
        for _ in range(2):
            for index in wanted:
                results[index] = search(current, index, everyone)
                current = _placed(current, index, results[index])
    results = _in_entry_order(original, results)
    for index, result in results.items():
        scenario = _placed(scenario, index, result)
    span = scenario.bridge.span
    crossing = {i: (scenario.vehicles[i].layout.entry_time,
                    scenario.vehicles[i].layout.exit_times(span)[-1]) for i in wanted}
    for i in wanted:
        together = tuple(j for j in wanted if j != i and crossing[i][0] < crossing[j][1]
                         and crossing[j][0] < crossing[i][1])
        results[i] = replace(results[i], shares_span=together)
    return scenario, [results[i] for i in wanted]


# --- the composition: conditioning, start, refinement ------------------------------------------

@dataclass(frozen=True)
class FoundKinematics:
    """What :func:`find_kinematics` returns.

    vehicles : the scenario's vehicles with the kinematics found (``unknown`` cleared);
    record : the record conditioned with them (or as given, ``condition`` False);
    conditioning : the conditioning's summary (None without conditioning); report : the
    refinement (KinematicsReport, its summary carries the searches under "search");
    searches : the global starts; findings : a start or an estimate at the limit of its
    range ("suspect").
    """

    vehicles: tuple
    record: Record
    conditioning: object
    report: KinematicsReport
    searches: tuple[SearchResult, ...]
    findings: tuple[dict, ...]

    def summary(self) -> dict:
        """The refinement's summary with the searches (``details["kinematics"]``)."""
        return {**self.report.summary(), "search": [s.summary() for s in self.searches]}


def _provisional(scenario: Scenario, time) -> Scenario:
    """The scenario with every unknown set so that the crossing spans the record: for the
    record checks of a conditioning that estimates no offsets (nothing else reads them)."""
    start, duration = float(time[0]), float(time[-1] - time[0])
    vehicles = []
    for spec in scenario.vehicles:
        layout = spec.layout
        if "speed" in spec.unknown:
            layout = replace(layout, speed=(scenario.bridge.span + layout.length)
                             / max(duration, 1e-9))
        if "entry_time" in spec.unknown:
            layout = replace(layout, entry_time=start)
        vehicles.append(replace(spec, layout=layout, unknown=()))
    return scenario.with_changes(vehicles=tuple(vehicles))


def find_kinematics(scenario: Scenario, record: Record, *, refine_spacings: bool = False,
                    at_rest=None, group_spacing: float = DEFAULT_GROUP_SPACING,
                    condition: bool = True, with_loads: bool = True, source: str = "record",
                    speeds: tuple[float, float] | None = None) -> FoundKinematics:
    """Unknown speeds and entry times found from the record: start, then maximum likelihood.

    Parameters
    ----------
    scenario : Scenario
        With unknown kinematics (``VehicleSpec.unknown``).
    record : Record
        As measured (SI units); conditioned here when ``condition``.
    refine_spacings : bool
        Also refine every vehicle's axle spacings and the given speeds and entry times (as
        ``--refine-kinematics``: given values the record does not reject are kept).
    at_rest, group_spacing
        As for the smoother (``group_spacing`` in m).
    condition : bool
        Condition the record as the scenario's ``[record]`` keys say: first resampled and
        notched for the search, then freed of offsets and drift with the start kinematics
        (signal_conditioning.condition_record, ``with_loads`` and ``source`` passed on).
    speeds : (low, high), optional
        Speeds searched, m/s (default: ``[axle_sensors]`` limits or 3-50 m/s).

    Returns
    -------
    FoundKinematics
    """
    from .sensor_checks import screen_gauges
    from .signal_conditioning import ConditioningSettings, condition_record

    if not scenario.unknown_kinematics:
        raise IdentificationError("find_kinematics: every vehicle's speed and entry time are "
                                  "given (use refine_kinematics to refine them)")
    if any(kind == "axle_offsets" for _, kind in scenario.unknown_kinematics):
        raise IdentificationError("find_kinematics needs every vehicle's axle offsets (identify "
                                  "finds a layout not given: identification.axle_finding)")
    uniform = record
    if condition:
        settings = replace(ConditioningSettings.of(scenario), remove_offsets=False)
        uniform, _ = condition_record(_provisional(scenario, record.time), record, settings,
                                      source=source, detect_lines=False)
    started, searches = search_kinematics(scenario, uniform, group_spacing=group_spacing,
                                          speeds=speeds)
    conditioning = None
    conditioned = uniform
    if condition:
        conditioned, report = condition_record(started, record, at_rest=at_rest,
                                               source=source, with_loads=with_loads)
        conditioning = report
    estimated = tuple(scenario.unknown_kinematics)
    entry_bound = ENTRY_BOUND
    for result in searches:
        layout = started.vehicles[result.vehicle].layout
        crossing = (scenario.bridge.span + layout.length) / result.speed
        entry_bound = max(entry_bound, SPEED_BOUND * crossing)
    with warnings.catch_warnings():  # the identification says them, once
        warnings.simplefilter("ignore", MovingForceWarning)
        try:  # judge the live gauges only
            live = screen_gauges(started, conditioned)
            local, local_record = live.scenario, live.record
        except IdentificationError:  # a start far off (at a search limit) can look like
            local, local_record = started, conditioned  # a stuck gauge: the frame judges
        refined, report = refine_kinematics(
            local, local_record, kinds=("speed", "entry_time", "spacing")
            if refine_spacings else (), estimated=estimated, entry_bound=entry_bound,
            at_rest=at_rest, group_spacing=group_spacing)
    findings = [f for search in searches for f in search.findings()]
    findings += report.findings()
    return FoundKinematics(refined.vehicles, conditioned, conditioning, report,
                           tuple(searches), tuple(findings))
