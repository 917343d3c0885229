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
