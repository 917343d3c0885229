"""Checks that see what the rebuilt-response residual cannot: bad gauges and implausible weights.

A free force history (smoother, Tikhonov) absorbs a bad gauge: the residual stays small while
the weights go wrong. These checks compare the gauges with one another *through the model*:

* before identification (:func:`screen_gauges`): a gauge that is **dead** (constant throughout:
  all zeros, or a fixed offset), **stuck** (one value repeated over a long run of the crossing;
  **clipped** when that value is the channel's extreme) or **flat** (it responds far less than
  the model predicts from the other gauges) is left out, with a warning naming it, when gauges
  remain; with none left, one IdentificationError.
* after identification (:func:`check_identification`): a gauge whose **gain** is off the
  others' by more than GAIN_TOLERANCE, and **implausible weights** (negative, outside the
  site's plausible axle weights or above its gross limit - traffic.py, road or rail: what a
  record in kN m instead of N m gives).

Findings are quality.finding dicts (``details["checks"]`` of the Identification); the verdict
(quality.quality_verdict) reads them.

The gain of gauge j against the others is the least-squares factor ``c_j`` of the bilinear model
``m_j(t) - d_j(t) = c_j sum_i w_i u_ij(t)``: u_ij the model's response of gauge j to a constant
unit force on axle i (damping included), w the constant loads fitted jointly, and d_j the
dynamic part of the identified forces' response (rebuilt response minus that of the axle
weights), so that vehicle bounce does not look like a gain. The c are normalised by their
median, so an error common to every gauge (EI a few percent off, a global calibration) is no
finding. The forces were fitted to every gauge, the bad one included, so part of its error is
absorbed and part leaks into its neighbours. With 5 gauges or more, when a first-pass gain is
off by more than GAIN_TRIGGER the two worst gauges are each left out in turn and the
identification repeated; the one whose absence leaves the others consistent is named, with the
gain of its *prediction* from the others (a finding when off by more than GAIN_TOLERANCE). With
2-4 gauges that prediction is too loose (2-3 gauges for free forces): the gain is then the
constant-load fit's (d = 0), confirmed by the first pass (see GAIN_AGREEMENT). With two gauges
the ratio is all the data say: both are named.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import IdentificationError
from ..model.bridge import QUASI_STATIC_QUANTITIES
from ..model.deck import keep_gauge_lines
from ..model.measure import Record
from ..model.traffic import DEFAULT_LIMITS, GRAVITY, ROAD, Traffic
from .quality import FAIR_RESIDUAL, finding

#: A gauge responding less than this share of what the model predicts from the other gauges
#: (its apparent load against the others' median) is "flat": a broken bridge, a loose gauge,
#: a wrong channel. Vehicles' axle weights differ, so healthy gauges see apparent loads within a
#: factor of about 2 of one another, far from 0.2.
FLAT_RATIO = 0.2
#: A run of identical values over more than this share of the samples with an axle on the span
#: (and at least STUCK_MIN_SAMPLES samples) is a stuck or clipped gauge: a live channel changes
#: at every sample while a vehicle is on the span.
STUCK_FRACTION = 0.1
STUCK_MIN_SAMPLES = 10
#: A gauge's gain off the others' (median) by more than this is a finding (suspect). Clean
#: records from an independent FE model with EI 5% off stay within 1.5% (tests).
GAIN_TOLERANCE = 0.05
#: With at least LEAVE_ONE_OUT_GAUGES quasi-static gauges, a first-pass gain off by more than
#: GAIN_TRIGGER is confirmed (or not) by identifying without the gauge: the first pass sees only
#: part of a gauge's error (the forces absorb the rest), the prediction from the others all of
#: it. With fewer gauges that prediction is too loose, and the first pass must exceed
#: GAIN_TOLERANCE itself.
GAIN_TRIGGER = 0.02
LEAVE_ONE_OUT_GAUGES = 5
#: With 2-4 gauges the gain is that of the constant-load fit alone (the loads are then well
#: determined by every gauge), a finding only when the first pass (dynamic part removed) moves
#: the same way by more than GAIN_AGREEMENT: a bouncing vehicle shifts constant-load gains by
#: up to 8% on a rough road (tests), but not the first pass.
GAIN_AGREEMENT = 0.01
#: Plausible equivalent static weights of road traffic, N (traffic.DEFAULT_LIMITS: 1 t, 60 t an
#: axle, 150 t a vehicle); a site's [traffic] kind and [checks] set its own.
MIN_AXLE_WEIGHT, MAX_AXLE_WEIGHT, MAX_GROSS_WEIGHT = DEFAULT_LIMITS["road"]

#: Quantities whose response to a constant load is quasi-static (the flat and gain checks
#: compare them; an accelerometer sees the dynamics only).
QUASI_STATIC = QUASI_STATIC_QUANTITIES


@dataclass(frozen=True)
class Screening:
    """What :func:`screen_gauges` found and kept.

    Attributes
    ----------
    scenario : the scenario with the left-out gauges removed from its sensors.
    record : the record with their columns removed.
    dropped : {gauge name: reason in words}, in record order.
    findings : one quality.finding per left-out gauge (severity "warning").
    """

    scenario: object
    record: Record
    dropped: dict
    findings: list


def keep_sensors(sensors, keep):
    """The Sensors layout restricted to the gauges ``keep`` (0-based indices, in order)."""
    keep = [int(j) for j in keep]

    def subset(values):
        return None if values is None else tuple(values[j] for j in keep)

    scale = sensors.scale if len(sensors.scale) == 1 else subset(sensors.scale)
    return replace(sensors, positions=subset(sensors.positions), names=subset(sensors.names),
                   per_sensor=subset(sensors.per_sensor),
                   neutral_axis_distances=subset(sensors.neutral_axis_distances), scale=scale)


def keep_gauges(scenario, record: Record, keep) -> tuple[object, Record]:
    """The scenario and record restricted to the gauges ``keep`` (0-based indices, in order;
    every gauge in order: the scenario and record themselves)."""
    if [int(j) for j in keep] == list(range(len(scenario.sensors.names))):
        return scenario, record
    sensors = keep_sensors(scenario.sensors, keep)
    values = np.asarray(record.values, dtype=float)[:, [int(j) for j in keep]]
    reduced = Record(record.time, values, sensors.names, record.quantity, record.axle_signals,
                     record.axle_names)
    bridge = keep_gauge_lines(scenario.bridge, keep)  # a deck's gauges keep their lines
    return scenario.with_changes(sensors=sensors, bridge=bridge), reduced


def _longest_runs(columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(l,) length of the longest run of identical consecutive values per row of ``columns``
    (l, N) - one gauge's samples a contiguous row - and its first sample."""
    lengths = np.ones(columns.shape[0], dtype=int)
    starts = np.zeros(columns.shape[0], dtype=int)
    if columns.shape[1] == 0:
        return lengths * 0, starts
    # a live gauge changes at every sample: its longest run is its first sample alone, and
    # only a gauge with two equal neighbours needs its runs counted
    repeats = np.flatnonzero((columns[:, 1:] == columns[:, :-1]).any(axis=1))
    for j in repeats:
        column = columns[j]
        change = np.flatnonzero(column[1:] != column[:-1]) + 1
        edges = np.concatenate([[0], change, [column.size]])
        runs = np.diff(edges)
        best = int(np.argmax(runs))
        lengths[j], starts[j] = runs[best], edges[best]
    return lengths, starts


def _apparent_loads(unit: np.ndarray, measured: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(l,) least-squares load of each gauge alone over the samples ``rows`` (N,) bool, N:
    measured ~ a_j * ``unit`` (N, l), the response to 1 N on every axle at once (NaN where
    the model predicts no response)."""
    if rows.all():  # every sample: the sums as contractions, no product array
        energy = np.einsum("tl,tl->l", unit, unit)
        cross = np.einsum("tl,tl->l", measured, unit)
    else:  # the sums over the rows as products with their indicator: no copy of them
        chosen = rows.astype(float)
        energy = chosen @ (unit * unit)
        cross = chosen @ (measured * unit)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(energy > 0, cross / energy, np.nan)


def crossing_responses(operator) -> tuple[np.ndarray, slice]:
    """(responses (M, l) to 1 N on every axle at once, the samples (a slice of N) they are
    at): over the crossing only - from the sample before the first axle enters to the last
    with an axle on the span. Before an axle enters the bridge is at rest and the unit
    responses are zero, so an operator started there gives the same responses (a causal
    filter from the same zero state) for a window's crossing instead of the whole window."""
    occupied = operator.occupied
    index = np.flatnonzero(occupied)
    start = max(int(index[0]) - 1, 0) if index.size else 0
    stop = int(index[-1]) + 1 if index.size else occupied.size
    if start == 0 and stop == occupied.size:
        return operator.every_axle_responses(), slice(None)
    crossing = replace(operator, time=operator.time[start:stop])
    return crossing.every_axle_responses(), slice(start, stop)


def find_faulty_gauges(scenario, record: Record, operator, columns=None) -> dict:
    """Dead, stuck, clipped and flat gauges of a record: {index: reason in words}.

    Parameters
    ----------
    scenario : Scenario
    record : Record
        Checked against the scenario (measure.check_record).
    operator : MovingForceOperator
        The scenario's forward operator at the record's times (operator.make_operator).
    columns : (l, N), optional
        The record's values transposed, one gauge a contiguous row, when made already.
    """
    values = np.asarray(record.values, dtype=float)
    rows = operator.occupied
    faults = {}
    # each gauge's samples as one contiguous row: the reductions below run along it
    if columns is None:
        columns = np.ascontiguousarray(values.T)
    high, low = columns.max(axis=1), columns.min(axis=1)
    for j in np.flatnonzero(high == low):
        faults[int(j)] = f"dead: reads {values[0, j]:.4g} throughout"
    index = np.flatnonzero(rows)
    if index.size and index[-1] - index[0] + 1 == index.size:  # one run: a view of it
        used = columns[:, index[0]:index[-1] + 1]
    else:
        used = columns[:, rows]
    lengths, starts = _longest_runs(used)
    limit = max(STUCK_MIN_SAMPLES, STUCK_FRACTION * used.shape[1])
    interval = float(record.time[1] - record.time[0])
    for j in np.flatnonzero(lengths > limit):
        if int(j) in faults:
            continue
        value = used[j, starts[j]]
        share = 100 * lengths[j] / used.shape[1]
        clipped = value in (high[j], low[j])
        faults[int(j)] = (f"{'clipped (saturated)' if clipped else 'stuck'} at {value:.4g} for "
                          f"{lengths[j] * interval:.3g} s, {share:.0f}% of the crossing")
    quantities = scenario.sensors.quantities
    live = [j for j in range(values.shape[1])
            if j not in faults and quantities[j] in QUASI_STATIC]
    if len(live) >= 2:
        unit, span = crossing_responses(operator)
        loads = _apparent_loads(unit, values[span], rows[span])[live]
        for position, j in enumerate(live):
            others = np.delete(loads, position)
            reference = np.nanmedian(others) if np.isfinite(others).any() else np.nan
            if not np.isfinite(loads[position]) or not reference > 0:
                continue
            ratio = loads[position] / reference
            if ratio < FLAT_RATIO:
                how = ("with the wrong sign" if ratio < 0 else
                       f"{100 * ratio:.1f}% of what the model predicts from the other gauges")
                faults[j] = f"flat: responds {how}"
    return dict(sorted(faults.items()))


def screen_gauges(scenario, record: Record, faults: dict | None = None) -> Screening:
    """Leave out the dead, stuck, clipped and flat gauges of a record (see the module);
    ``faults``: what :func:`find_faulty_gauges` found on this very scenario and record
    already (a conditioning's ``faults``), not judged again.

    Raises
    ------
    IdentificationError
        When no gauge is left: one line naming them.
    """
    from ..model.operator import make_operator

    if faults is None:
        faults = find_faulty_gauges(scenario, record, make_operator(scenario, record))
    if not faults:
        return Screening(scenario, record, {}, [])
    names = scenario.sensors.names
    dropped = {names[j]: reason for j, reason in faults.items()}
    if len(faults) == len(names):
        reasons = sorted(set(dropped.values()))
        detail = reasons[0] if len(reasons) == 1 else "; ".join(
            f"{name} {reason}" for name, reason in dropped.items())
        raise IdentificationError(
            f"no usable gauge: {', '.join(names)} "
            f"{'all ' if len(reasons) == 1 and len(names) > 1 else ''}{detail} - the record "
            "carries no load to identify (check the logger, the channels and the units)")
    keep = [j for j in range(len(names)) if j not in faults]
    reduced_scenario, reduced_record = keep_gauges(scenario, record, keep)
    found = [finding(f"{reason.split(':')[0].split(' ')[0]}_gauge", "warning",
                     f"gauge {name} left out ({reason})", gauges=[name])
             for name, reason in dropped.items()]
    return Screening(reduced_scenario, reduced_record, dropped, found)


def gauge_gains(measured: np.ndarray, rebuilt: np.ndarray, units: np.ndarray,
                weights: np.ndarray, rows: np.ndarray, iterations: int = 30,
                grams: np.ndarray | None = None,
                residual: np.ndarray | None = None) -> np.ndarray:
    """(l,) gain of every gauge against the others (median 1): see the module docstring.

    Parameters
    ----------
    measured, rebuilt : (N, l) measured and rebuilt responses, SI units.
    units : (N, l, k) responses to a constant unit force on each axle (operator.unit_responses).
    weights : (k,) the identified axle weights, N.
    rows : (N,) bool, the samples to compare (an axle on the span).
    grams : (l, k, k), optional
        Every gauge's normal matrix of ``units`` over ``rows`` (:func:`unit_grams`), when
        computed already (it depends on neither the measured nor the rebuilt responses).
    residual : (N, l), optional
        ``measured - rebuilt``, when computed already.
    """
    from ..model.least_squares import normal_least_squares

    every = bool(rows.all())  # all samples: views, no copies
    static = units if every else units[rows]
    # the target less the axle weights' response
    residual = measured - rebuilt if residual is None else residual
    residual = residual if every else residual[rows]
    if grams is None:
        grams = unit_grams(units, rows)
    # every pass's design is the same gauges' blocks with other factors (gain / scale): its
    # normal matrix and right side are sums of per-gauge ones computed once, and so are each
    # gauge's response energy and its product with the target (quadratic forms of them). The
    # target m - d = (m - rebuilt) + sum_i w_i u_i: its products with the unit responses
    # those of m - rebuilt plus the grams times the weights (no target formed)
    rights = np.stack([np.einsum("tj,tj->j", static[:, :, axle], residual)
                       for axle in range(static.shape[2])], axis=1) + grams @ weights

    def formed_target():
        target = residual.copy()
        for axle, weight in enumerate(weights):  # a few axles: one pass over the samples each
            target += weight * static[:, :, axle]
        return target

    target = None
    scale = np.sqrt(np.maximum(grams.sum(axis=(1, 2)), 0.0))  # || unit responses summed ||
    scale = np.where(scale > 0, scale, 1.0)
    axles = static.shape[2]
    rows_of = static.reshape(-1, axles)  # (N l, k), for the refinement only
    gains = np.ones(measured.shape[1])
    for _ in range(iterations):  # alternating least squares of loads and gains (bilinear)
        factor = gains / scale

        def refinement(x, factor=factor):
            nonlocal target  # formed once, for an ill-conditioned pass only
            target = formed_target() if target is None else target
            residual = target / scale - factor * (rows_of @ x).reshape(target.shape)
            return (residual * factor).reshape(-1) @ rows_of

        def formed(factor=factor):
            nonlocal target
            target = formed_target() if target is None else target
            design = factor[None, :, None] * static
            return design.reshape(-1, static.shape[2]), (target / scale).reshape(-1)

        loads = normal_least_squares(np.einsum("j,jpq->pq", factor**2, grams),
                                     (factor / scale) @ rights, refinement, formed)[0]
        energy = np.einsum("p,jpq,q->j", loads, grams, loads)
        new = (rights @ loads) / np.where(energy > 0, energy, np.nan)
        new = new / np.nanmedian(new)
        if np.allclose(new, gains, rtol=0, atol=1e-6, equal_nan=True):
            return new
        gains = new
    return gains


def unit_grams(units: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(l, k, k) every gauge's normal matrix of the unit responses ``units`` (N, l, k) over
    the samples ``rows`` (N,) bool."""
    static = units if rows.all() else units[rows]
    axles = static.shape[2]
    grams = np.empty((static.shape[1], axles, axles))
    for p in range(axles):  # axle pairs: one contraction over the samples each
        for q in range(p, axles):
            grams[:, p, q] = grams[:, q, p] = np.einsum("tj,tj->j", static[:, :, p],
                                                         static[:, :, q])
    return grams


def _percent(gain: float) -> str:
    return f"{100 * abs(gain - 1):.1f}% {'high' if gain > 1 else 'low'}"


def check_gains(problem, weights, rebuilt, refit, constant: bool = False) -> list[dict]:
    """Gain outliers among the quasi-static gauges of an identification (findings, suspect).

    Parameters
    ----------
    problem : identify.base.Problem
        The problem solved (its operator, responses and scenario).
    weights : (k,) identified axle weights, N.
    rebuilt : (N, l) the responses rebuilt from the identified forces.
    refit : callable
        ``refit(keep) -> (N, l) rebuilt responses of every gauge`` from forces identified with
        the gauges ``keep`` only (None when that identification fails): the leave-one-out
        confirmation.
    constant : bool
        The forces are constant loads (the static method): a bouncing vehicle then shifts the
        gains alike, and the message says so.

    No finding when a residual exceeds quality.FAIR_RESIDUAL: forces that do not explain the
    record (verdict "poor" already) say nothing of one gauge against the others.
    """
    names = problem.scenario.sensors.names
    quantities = problem.scenario.sensors.quantities
    usable = np.array([q in QUASI_STATIC for q in quantities])
    if usable.sum() < 2:
        return []
    every = bool(usable.all())  # every gauge quasi-static: views, no copies

    def gauges_of(values):
        return values if every else values[:, usable]

    operator = problem.operator
    rows = operator.occupied
    measured = gauges_of(problem.responses)
    difference = measured - gauges_of(rebuilt)
    misfit = np.einsum("tl,tl->l", difference, difference)  # squared norms per gauge
    if np.any(misfit > FAIR_RESIDUAL**2 * np.einsum("tl,tl->l", measured, measured)):
        return []  # forces that do not explain the record ("poor") tell nothing of a gauge
    units = gauges_of(operator.unit_responses())
    index = np.flatnonzero(usable)
    # shared by every pass below; over every sample, the operator's own (the baseline's fit
    # weighed them already)
    grams = operator.unit_grams() if every and rows.all() else unit_grams(units, rows)

    def gains_of(rebuilt_, residual=None):
        return gauge_gains(measured, gauges_of(rebuilt_), units, weights, rows, grams=grams,
                           residual=residual)

    gains = gains_of(rebuilt, difference)
    deviation = np.abs(gains - 1)
    if usable.sum() < LEAVE_ONE_OUT_GAUGES:
        static = gauge_gains(measured, np.einsum("tjp,p->tj", units, weights), units, weights,
                             rows, grams=grams)
        return _caveat(_few_gauge_gains([names[j] for j in index], static, gains), constant)
    if not np.nanmax(deviation) > GAIN_TRIGGER:
        return []
    best = None
    for candidate in np.argsort(-np.nan_to_num(deviation))[:2]:
        keep = [j for j in range(len(names)) if j != index[candidate]]
        predicted = refit(keep)
        if predicted is None:
            continue
        again = gains_of(predicted)
        others = np.delete(np.abs(again - 1), candidate)
        score = float(np.nanmax(others))
        if best is None or score < best[0]:
            best = (score, candidate, again)
    if best is None:  # neither can be left out: name both, the worst first
        if not np.nanmax(deviation) > GAIN_TOLERANCE:
            return []
        worst = [names[index[j]] for j in np.argsort(-np.nan_to_num(deviation))[:2]]
        return [finding("gauge_gain", "suspect",
                        f"gauge {worst[0]} or {worst[1]} reads off the others through the model "
                        f"(by up to {100 * np.nanmax(deviation):.1f}%)", gauges=worst)]
    _, candidate, again = best
    off = [j for j in np.argsort(-np.nan_to_num(np.abs(again - 1)))
           if np.abs(again[j] - 1) > GAIN_TOLERANCE]
    if candidate in off:  # the one left out first, then any other still off
        off.remove(candidate)
        off.insert(0, candidate)
    elif not off:
        return []
    parts = [f"gauge {names[index[j]]} reads {_percent(again[j])}" for j in off]
    return _caveat([finding("gauge_gain", "suspect", " and ".join(parts) + " against the others",
                            gauges=[names[index[j]] for j in off],
                            gains={names[index[j]]: float(again[j]) for j in off})], constant)


def _caveat(found: list[dict], constant: bool) -> list[dict]:
    if constant:
        for item in found:
            item["message"] += (" - or the vehicle bounced, which constant loads cannot tell "
                                "from a gain (the smoother can)")
    return found


def _few_gauge_gains(names, static, first) -> list[dict]:
    """Gain outliers among 2-4 gauges: the constant-load gains ``static`` off by more than
    GAIN_TOLERANCE, confirmed by the first pass ``first`` (dynamic part removed) off the same
    way by more than GAIN_AGREEMENT - vehicle bounce moves the former, not the latter."""
    if len(names) == 2:
        ratio, seen = static[0] / static[1], first[0] / first[1]
        if not (abs(ratio - 1) > GAIN_TOLERANCE and (ratio - 1) * (seen - 1) > 0
                and abs(seen - 1) > GAIN_AGREEMENT):
            return []
        return [finding("gauge_gain", "suspect",
                        f"gauges {names[0]} and {names[1]} disagree by "
                        f"{100 * abs(ratio - 1):.1f}% through the model: one of them reads off "
                        "(a third gauge would tell which)",
                        gauges=list(names), gains=[float(g) for g in static])]
    off = (np.abs(static - 1) > GAIN_TOLERANCE) & ((static - 1) * (first - 1) > 0) & (
        np.abs(first - 1) > GAIN_AGREEMENT)
    order = [j for j in np.argsort(-np.nan_to_num(np.abs(static - 1))) if off[j]]
    if not order:
        return []
    parts = [f"gauge {names[j]} reads {_percent(static[j])}" for j in order]
    return [finding("gauge_gain", "suspect", " and ".join(parts) + " against the others",
                    gauges=[names[j] for j in order],
                    gains={names[j]: float(static[j]) for j in order})]


def _weight_words(newtons: float) -> str:
    mass = newtons / GRAVITY
    if abs(mass) < 1000:
        return f"{mass:.0f} kg"
    return f"{mass / 1000:.2f} t"


def check_weights(axle_weights, axles_per_vehicle, traffic: Traffic = ROAD) -> list[dict]:
    """Implausible axle and gross weights (findings, severity "implausible").

    Parameters
    ----------
    axle_weights : (k,) identified axle weights, N, vehicle by vehicle, front to back.
    axles_per_vehicle : number of axles of every vehicle, in order.
    traffic : the site's traffic and its limits (N); road traffic's by default.
    """
    weights = np.asarray(axle_weights, dtype=float)
    lightest, heaviest = traffic.min_axle_weight, traffic.max_axle_weight
    several = len(axles_per_vehicle) > 1
    found = []
    first = 0
    for vehicle, count in enumerate(axles_per_vehicle):
        own = weights[first:first + count]
        prefix = f"{traffic.vehicle_word} {vehicle + 1} " if several else ""
        for axle, weight in enumerate(own):
            name = f"{prefix}axle {axle + 1}"
            if not np.isfinite(weight):
                found.append(finding("axle_weight", "implausible", f"{name} has no weight"))
            elif weight < 0:
                found.append(finding("axle_weight", "implausible",
                                     f"{name} weighs {_weight_words(weight)} (negative)"))
            elif weight < lightest:
                found.append(finding(
                    "axle_weight", "implausible",
                    f"{name} weighs {_weight_words(weight)} (< {_weight_words(lightest)}: "
                    "a record in kN m or kN instead of N m or N?)"))
            elif weight > heaviest:
                found.append(finding(
                    "axle_weight", "implausible",
                    f"{name} weighs {_weight_words(weight)} (> {_weight_words(heaviest)})"))
        gross = float(own.sum())
        if np.isfinite(gross) and gross > traffic.max_gross_weight:
            found.append(finding(
                "gross_weight", "implausible",
                f"{prefix}gross weight {_weight_words(gross)} "
                f"(> {_weight_words(traffic.max_gross_weight)})"))
        first += count
    return found


def check_identification(problem, weights, rebuilt, refit, forces=None) -> list[dict]:
    """Every check run after identification: gain outliers, then implausible weights.

    ``forces`` (N, k), N, the identified forces: constant ones (the static method) qualify the
    gain check's message (see check_gains).
    """
    axles = [v.layout.offsets.size if hasattr(v.layout.offsets, "size")
             else len(v.layout.offsets) for v in problem.scenario.vehicles]
    constant = False
    if forces is not None:
        spread = np.zeros(forces.shape[1])
        for axle, column in enumerate(np.asarray(forces, dtype=float).T):
            seen = column[problem.operator.on_span[:, axle]]  # one axle's steps at a time
            seen = seen[~np.isnan(seen)]  # an axle with no identified step: no spread
            if seen.size:
                spread[axle] = seen.max() - seen.min()
        constant = bool(np.all(np.nan_to_num(spread) <= 1e-9 * np.max(np.abs(weights))))
    return (check_gains(problem, weights, rebuilt, refit, constant)
            + check_weights(weights, axles, problem.scenario.traffic))
