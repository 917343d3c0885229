"""Sensor planning: how many evenly spaced gauges a bridge needs for given speeds.

The paper's Table 5 rule (sigma = (c / f) / ASR) beside the simulated error of candidate
layouts (a study over speed x gauge count, identified by the chosen method). On a deck a
count is stations along the span on every chosen girder, studied with the vehicle in each
lane in turn (the deck's own modes, wheel lines and gauges: :mod:`.grids`).
"""

from __future__ import annotations

import copy

import numpy as np

from ..errors import ScenarioError
from ..identification import DEFAULT_METHOD
from .deck_planning import deck_of
from .grids import Study, build_scenario, run_study, summarise
from .paper import recommended_gauges, sigma_of

#: The gauge counts a plan tries unless told (on a deck: stations on each girder).
PLAN_COUNTS = (3, 5, 7, 9, 11, 13)


def plan_sensors(base: dict, speeds, sampling_rate: float, counts=PLAN_COUNTS,
                 noise: float = 2.0, target: float = 5.0, seeds: int = 3, workers=None,
                 progress=None, method: str = DEFAULT_METHOD, girders=None) -> dict:
    """Recommend a number of evenly spaced gauges for a bridge, speeds and a sampling rate.

    Returns the paper's Table 5 rule for every speed (sigma = (c / f) / ASR with the shortest
    consecutive axle spacing) and, by simulation, the mean error (worse axle, well-posed part,
    ``noise`` percent, identified by ``method``) of every candidate count at every speed, with
    the smallest count that meets ``target`` at all speeds (NaN: the method fails there).

    On a deck a count is that many evenly spaced stations along the span on every girder
    (``girders``: the girder lines to use, m across; default every girder), the vehicle
    driving each lane in turn (in the lane's direction); ``lane_errors`` holds each lane's
    figures and ``errors`` the worse lane's, which the recommendation meets.
    """
    data = copy.deepcopy(base)
    if "vehicle" not in data and len(data.get("vehicles") or ()) == 1:
        data["vehicle"] = data.pop("vehicles")[0]
    if not isinstance(data.get("vehicle"), dict):
        raise ScenarioError("plan: the scenario needs one vehicle, a [vehicle] or a single "
                            "[[vehicles]] table (the truck to plan for)")
    vehicle = data["vehicle"]
    if "model" not in vehicle:  # identification-only scenario: constant axle loads will do
        vehicle.update(model="forces", axle_weights=[50e3])
    scenario = build_scenario(data, {})
    grid = {"vehicle.speed": [float(c) for c in speeds], "sensors.count": list(counts),
            "record.sampling_rate": [float(sampling_rate)], "record.noise_percent": [noise],
            "bridge.modes": [scenario.bridge.modes]}
    found = deck_of(scenario)
    lanes = [lane.name for lane in found[2]] if found is not None else None
    if found is None and girders is not None:
        raise ScenarioError("plan: girders are for a deck ([bridge.deck]); a beam's gauges "
                            "are on its one line")
    if lanes is not None:
        deck = found[0]
        lines = [float(y) for y in (deck.girders if girders is None else girders)]
        stray = [y for y in lines if not np.isclose(deck.girders, y).any()]
        if not lines or stray:
            raise ScenarioError(f"plan: girders: {stray[0] if stray else 'none'} is not a "
                                f"girder line of bridge.deck.girders {list(deck.girders)}")
        vehicle.pop("direction", None)  # each lane's own
        grid["sensors.transverse_positions"] = [lines]
        grid["vehicle.lane"] = lanes
    span = scenario.bridge.span
    offsets = np.asarray(scenario.vehicle.layout.axle_offsets)
    spacing = float(np.diff(offsets).min()) if offsets.size > 1 else span
    rule = [{"speed": c, "sigma": sigma_of(c, sampling_rate, spacing, span),
             "paper_gauges": recommended_gauges(sigma_of(c, sampling_rate, spacing, span))}
            for c in speeds]
    study = Study(base=data, grid=grid, identify={"method": [method]}, seeds=seeds)
    rows = run_study(study, workers=workers, progress=progress)
    axles = scenario.axles

    def worst_axle(by, key):
        summary = {a: summarise(rows, by, f"well_posed_error_{a}")
                   for a in range(1, axles + 1)}
        return float(np.max([summary[a].get(key, (np.nan,))[0] for a in summary]))

    by = ["vehicle.speed", "sensors.count"]
    if lanes is None:
        table = {(n, c): worst_axle(by, (str(float(c)), str(n))) for n in counts for c in speeds}
        per_lane = None
    else:
        per_lane = {lane: {(n, c): worst_axle(by + ["vehicle.lane"],
                                              (str(float(c)), str(n), str(lane)))
                           for n in counts for c in speeds} for lane in lanes}
        table = {key: float(np.max([per_lane[lane][key] for lane in lanes]))
                 for key in per_lane[lanes[0]]}
    meeting = [n for n in counts if all(table[(n, c)] <= target for c in speeds)]
    result = {"rule": rule, "errors": table, "counts": list(counts), "speeds": list(speeds),
              "recommended": meeting[0] if meeting else None, "target": target,
              "noise": noise, "sampling_rate": sampling_rate, "spacing": spacing}
    if lanes is not None:
        result.update(lanes=lanes, girders=lines, lane_errors=per_lane)
    return result


def format_plan(result: dict, span: float, method: str) -> str:
    """The plan of :func:`plan_sensors` as the CLI prints it."""
    speeds = result["speeds"]
    lines = [f"span {span:g} m, shortest axle spacing {result['spacing']:g} m, "
             f"sampling {result['sampling_rate']:g} Hz",
             f"{'speed (m/s)':>12} {'sigma':>8} {'Table 5 gauges':>15}"]
    for row in result["rule"]:
        gauges = row["paper_gauges"] or "N/A (sigma > 1.124)"
        lines.append(f"{row['speed']:12g} {row['sigma']:8.3f} {gauges!s:>15}")
    lanes = result.get("lanes")
    tables = ([(f"vehicle in lane {lane}", result["lane_errors"][lane]) for lane in lanes]
              if lanes else [("", result["errors"])])
    where = (f", stations on each of the girders at y = "
             f"{', '.join(f'{y:g}' for y in result['girders'])} m" if lanes else "")
    lines.append(f"simulated error (%, worse axle, well-posed part, {result['noise']:g}% noise, "
                 f"{method}{where}; '-': the method cannot use that layout):")
    for title, errors in tables:
        if title:
            lines.append(title + ":")
        lines.append(f"{'stations' if lanes else 'gauges':>8} "
                     + " ".join(f"{c:>9g}" for c in speeds))
        for count in result["counts"]:
            cells = (errors[(count, c)] for c in speeds)
            lines.append(f"{count:>8} " + " ".join(
                f"{e:9.2f}" if np.isfinite(e) else f"{'-':>9}" for e in cells))
    best = result["recommended"]
    what = (f"{best} evenly spaced stations on each of the {len(result['girders'])} girders "
            f"({best * len(result['girders'])} gauges; every lane)" if lanes
            else f"{best} evenly spaced gauges")
    lines.append(f"recommended: {what} (target {result['target']:g}%)"
                 if best else f"no candidate meets {result['target']:g}% at every speed"
                 + (" in every lane" if lanes else ""))
    return "\n".join(lines)


def plan_as_json(result: dict) -> dict:
    """The plan with its (count, speed) keys written as "count@speed" strings."""
    def keyed(errors):
        return {f"{k[0]}@{k[1]:g}": v for k, v in errors.items()}

    out = {**result, "errors": keyed(result["errors"])}
    if "lane_errors" in result:
        out["lane_errors"] = {lane: keyed(e) for lane, e in result["lane_errors"].items()}
    return out


def plan_axle_detection(scenario, speeds, sampling_rate: float, noise: float = 2.0,
                        tolerance: float = 3.0) -> dict:
    """What the scenario's ``[axle_detection]`` sensors can tell of its vehicle, in closed
    form (nothing on the road; identification.axle_finding).

    The record is taken as the detector reads it: averaged down to at most
    ``axle_finding.DETECTION_RATE`` (a factor ``m = floor(rate / DETECTION_RATE)``, noise
    over sqrt(m)). Noise: ``noise`` percent of each detecting channel's peak static reading
    under the scenario's vehicle, white. For the lightest axle P (N) every signature's
    detectability is its spike over the noise of the difference that shows it: a step of
    weight w (N per N) gives |w| P / (sqrt(2) sigma) in the first difference; a kink of
    slope jump w (per m) gives |w| P v / (rate sqrt(6) sigma) in the second difference (the
    slope in time, |w| P v, over one sample). The speed is the lag between the two farthest
    detecting positions (L_lag / v) read to a sample: v / (rate L_lag) relative, v^2 /
    (rate L_lag) m/s. A spacing is placed to one sample's travel, v / rate (m), by the
    detection; the maximum-likelihood fit does better (see docs/methods.md), this is the
    bound the plan guarantees. The recommendation is the sampling rate at which one
    sample's travel at the highest speed is ``tolerance`` percent of the shortest spacing.

    Parameters
    ----------
    scenario : Scenario with ``[axle_detection]`` and one vehicle (axle offsets, weights)
    speeds : m/s; sampling_rate : Hz; noise, tolerance : percent

    Returns
    -------
    dict: "speeds", "signatures" (channel, position m, order, weight), per speed "rows"
    (weakest detectability, each signature's, speed and spacing resolutions), "lag_length"
    (m), "detection_rate" (Hz), "shortest_spacing" (m), "needed_rate" (Hz), "detectable".
    """
    from ..identification.axle_finding import (
        DETECTION_RATE,
        DETECTION_Z,
        axle_signatures,
        detection_signatures,
    )
    from ..model.static_correction import static_influence

    detection = scenario.axle_detection
    if detection is None:
        raise ScenarioError("plan: the scenario has no [axle_detection] sensors to plan")
    if not scenario.vehicles:
        raise ScenarioError("plan: the scenario needs one [vehicle] (the truck to plan for)")
    bridge, sensors = scenario.bridge, scenario.sensors
    if getattr(bridge, "deck", None) is not None:
        raise ScenarioError(
            "plan: the [axle_detection] plan is for a beam; on a deck the axles are found in "
            "each section's total over its girders, which plan does not model yet (plan the "
            "weighing gauges without --detection-only and --speeds)")
    channels = detection.channels(sensors.names)
    quantities = [sensors.quantities[c] for c in channels]
    positions = [sensors.positions[c] for c in channels]
    distances = (None if sensors.neutral_axis_distances is None else
                 [sensors.neutral_axis_distances[c] for c in channels])
    signatures = detection_signatures(axle_signatures(bridge, quantities, positions,
                                                      distances))
    places = sorted({round(s.position, 9) for s in signatures})
    if len(places) < 2:
        raise ScenarioError(
            "plan: the [axle_detection] sensors show axles at one position only: the speed "
            "needs the lag between two (shear gauges at two sections, or two reactions)")
    spec = scenario.vehicles[0]
    offsets = np.asarray(spec.layout.axle_offsets, dtype=float)
    try:
        weights = np.asarray(spec.model.static_axle_weights, dtype=float)
    except AttributeError:  # an identification-only vehicle: equal axles (the ratio counts)
        weights = np.full(offsets.size, 50e3)
    lightest = float(weights.min())
    # each channel's peak static reading under the vehicle: the noise's scale
    fronts = np.linspace(0.0, bridge.span + offsets[-1], 801)
    peaks = []
    for c, (quantity, position) in enumerate(zip(quantities, positions, strict=True)):
        reading = np.zeros(fronts.size)
        for offset, weight in zip(offsets, weights, strict=True):
            a = fronts - offset
            line = static_influence(bridge, quantity, position, a,
                                    None if distances is None else distances[c])
            reading += weight * np.where(bridge.on_span(a), line, 0.0)
        peaks.append(float(np.abs(reading).max()))
    factor = max(1, int(sampling_rate // DETECTION_RATE))
    rate = sampling_rate / factor
    lag_length = float(places[-1] - places[0])
    rows = []
    for v in map(float, speeds):
        each = []
        for s in signatures:
            sigma = noise / 100.0 * peaks[s.channel] / np.sqrt(factor)
            spike = abs(s.weight) * lightest * (1.0 if s.order == 1 else v / rate)
            each.append(spike / (np.sqrt(2.0 if s.order == 1 else 6.0) * sigma)
                        if sigma > 0 else np.inf)
        rows.append({"speed": v, "detectability": float(min(each)),
                     "signatures": [float(d) for d in each],
                     "speed_resolution": v * v / (rate * lag_length),
                     "speed_resolution_percent": 100.0 * v / (rate * lag_length),
                     "spacing_resolution": v / rate})
    spacing = float(np.diff(offsets).min()) if offsets.size > 1 else None
    fastest = max(map(float, speeds))
    needed = None if spacing is None else fastest / (tolerance / 100.0 * spacing)
    return {"speeds": [float(v) for v in speeds], "sampling_rate": float(sampling_rate),
            "detection_rate": rate, "noise": noise, "tolerance": tolerance,
            "lightest_axle": lightest, "lag_length": lag_length,
            "signatures": [{"sensor": detection.sensors[s.channel],
                            "position": s.position, "order": s.order, "weight": s.weight}
                           for s in signatures],
            "rows": rows, "shortest_spacing": spacing, "needed_rate": needed,
            "detection_z": DETECTION_Z,
            "detectable": all(r["detectability"] >= DETECTION_Z for r in rows),
            "averaged_above": 2 * DETECTION_RATE}


def format_axle_detection_plan(result: dict) -> str:
    """The plan of :func:`plan_axle_detection` as the CLI prints it."""
    kinds = {1: "step", 2: "kink"}
    lines = [f"axle detection: {len(result['signatures'])} signatures ("
             + ", ".join(f"{s['sensor']} {kinds[s['order']]} at {s['position']:g} m"
                         for s in result["signatures"])
             + f"), lag length {result['lag_length']:g} m, read at "
             f"{result['detection_rate']:g} Hz, noise {result['noise']:g}% of each peak, "
             f"lightest axle {result['lightest_axle'] / 1e3:g} kN",
             f"{'speed (m/s)':>12} {'detectability':>14} {'speed res. (m/s, %)':>20} "
             f"{'spacing res. (m)':>17}"]
    for row in result["rows"]:
        lines.append(f"{row['speed']:12g} {row['detectability']:14.1f} "
                     f"{row['speed_resolution']:12.3f} {row['speed_resolution_percent']:6.2f}%"
                     f" {row['spacing_resolution']:17.3f}")
    z = result["detection_z"]
    if not result["detectable"]:
        lines.append(f"not detectable: the lightest axle's weakest signature is below "
                     f"{z:g} (the detection level); lower the noise or use shear or reaction "
                     "gauges (steps)")
    else:
        lines.append(f"detectable at every speed (weakest signature >= {z:g})")
    needed, spacing = result["needed_rate"], result["shortest_spacing"]
    if needed is not None:
        text = (f"recommended: {needed:.0f} Hz for the {spacing:g} m spacing within "
                f"{result['tolerance']:g}% (one sample's travel) at "
                f"{max(result['speeds']):g} m/s")
        if needed >= result["averaged_above"]:
            text += (f"; beyond the detection's rate (records from "
                     f"{result['averaged_above']:g} Hz on are averaged to below "
                     f"{result['averaged_above'] * 3 / 4:g} Hz)")
        lines.append(text)
    return "\n".join(lines)
