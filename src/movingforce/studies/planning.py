"""Sensor planning: how many evenly spaced gauges a bridge needs for given speeds.

The paper's Table 5 rule (sigma = (c / f) / ASR) beside the simulated error of candidate
layouts (a study over speed x gauge count, identified by the chosen method).
"""

from __future__ import annotations

import copy

import numpy as np

from ..errors import ScenarioError
from ..identification import DEFAULT_METHOD
from ..model.deck import refuse_deck
from .grids import Study, build_scenario, run_study, summarise
from .paper import recommended_gauges, sigma_of


def plan_sensors(base: dict, speeds, sampling_rate: float, counts=(3, 5, 7, 9, 11, 13),
                 noise: float = 2.0, target: float = 5.0, seeds: int = 3, workers=None,
                 progress=None, method: str = DEFAULT_METHOD) -> dict:
    """Recommend a number of evenly spaced gauges for a bridge, speeds and a sampling rate.

    Returns the paper's Table 5 rule for every speed (sigma = (c / f) / ASR with the shortest
    consecutive axle spacing) and, by simulation, the mean error (worse axle, well-posed part,
    ``noise`` percent, identified by ``method``) of every candidate count at every speed, with
    the smallest count that meets ``target`` at all speeds (NaN: the method fails there).
    """
    data = copy.deepcopy(base)
    refuse_deck(data.get("bridge") or {}, "the gauge-count study of plan (plan on a deck reports "
                "each lane's gauges: studies.deck_planning.plan_deck)")
    if "vehicle" not in data:
        raise ScenarioError("plan: the scenario needs one [vehicle] (the truck to plan for)")
    vehicle = data["vehicle"]
    if "model" not in vehicle:  # identification-only scenario: constant axle loads will do
        vehicle.update(model="forces", axle_weights=[50e3])
    scenario = build_scenario(data, {})
    span = scenario.bridge.span
    offsets = np.asarray(scenario.vehicle.layout.axle_offsets)
    spacing = float(np.diff(offsets).min()) if offsets.size > 1 else span
    rule = [{"speed": c, "sigma": sigma_of(c, sampling_rate, spacing, span),
             "paper_gauges": recommended_gauges(sigma_of(c, sampling_rate, spacing, span))}
            for c in speeds]
    study = Study(
        base=data,
        grid={"vehicle.speed": [float(c) for c in speeds], "sensors.count": list(counts),
              "record.sampling_rate": [float(sampling_rate)], "record.noise_percent": [noise],
              "bridge.modes": [scenario.bridge.modes]},
        identify={"method": [method]},
        seeds=seeds,
    )
    rows = run_study(study, workers=workers, progress=progress)
    axles = scenario.axles
    table = {}
    for count in counts:
        for c in speeds:
            worst = max(
                summarise(rows, ["vehicle.speed", "sensors.count"], f"well_posed_error_{a}")
                .get((str(float(c)), str(count)), (np.nan,))[0]
                for a in range(1, axles + 1)
            )
            table[(count, c)] = worst
    meeting = [n for n in counts if all(table[(n, c)] <= target for c in speeds)]
    return {"rule": rule, "errors": table, "counts": list(counts), "speeds": list(speeds),
            "recommended": meeting[0] if meeting else None, "target": target, "noise": noise,
            "sampling_rate": sampling_rate, "spacing": spacing}


def format_plan(result: dict, span: float, method: str) -> str:
    """The plan of :func:`plan_sensors` as the CLI prints it."""
    speeds = result["speeds"]
    lines = [f"span {span:g} m, shortest axle spacing {result['spacing']:g} m, "
             f"sampling {result['sampling_rate']:g} Hz",
             f"{'speed (m/s)':>12} {'sigma':>8} {'Table 5 gauges':>15}"]
    for row in result["rule"]:
        gauges = row["paper_gauges"] or "N/A (sigma > 1.124)"
        lines.append(f"{row['speed']:12g} {row['sigma']:8.3f} {gauges!s:>15}")
    lines.append(f"simulated error (%, worse axle, well-posed part, {result['noise']:g}% noise, "
                 f"{method}; '-': the method cannot use that layout):")
    lines.append(f"{'gauges':>8} " + " ".join(f"{c:>9g}" for c in speeds))
    for count in result["counts"]:
        cells = (result["errors"][(count, c)] for c in speeds)
        lines.append(f"{count:>8} " + " ".join(f"{e:9.2f}" if np.isfinite(e) else f"{'-':>9}"
                                               for e in cells))
    best = result["recommended"]
    lines.append(f"recommended: {best} evenly spaced gauges (target {result['target']:g}%)"
                 if best else f"no candidate meets {result['target']:g}% at every speed")
    return "\n".join(lines)


def plan_as_json(result: dict) -> dict:
    """The plan with its (count, speed) keys written as "count@speed" strings."""
    return {**result, "errors": {f"{k[0]}@{k[1]:g}": v for k, v in result["errors"].items()}}
