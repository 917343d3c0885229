"""Weighing in lanes on a slab-on-girder deck, on records of an independent model.

Records come from tests/reference_grillage.py: a full grillage (32 girder elements per span)
integrated directly in time (Newmark on the physical DOFs, Rayleigh damping as a matrix, the
truck a rigid body on axle springs), never from the package's modal deck. They are identified
with the package's deck (model/deck.py, default mesh) given the nominal values ("matched"), a
model a little off ("model off": 6 modes instead of 8, 3% modal damping instead of the
Rayleigh pair, slab rigidities 10% off), or girders 2% too stiff ("EI +2%"). Prints axle and
gross weight errors per case, method and model, and for the cases driven off their lane
centre the transverse offset ``identify(find_lanes=True)`` finds (m, with its standard
error):
`.venv/bin/python benchmarks/bench_deck.py [words]` (only the cases whose names contain every
word given).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import movingforce as mf  # noqa: E402
import reference_grillage as reference  # noqa: E402
from deck_cases import (  # noqa: E402
    EI,
    EI_S,
    GIRDERS,
    GJ,
    GJ_S,
    MU,
    NEUTRAL_AXIS,
    ONCOMING,
    RAYLEIGH,
    TRUCK,
    L,
    deck_scenario,
    reference_vehicle,
)

RATE = 200.0
FIVE_AXLES = {"lane": "2", "speed": 18.0, "entry_time": 0.0,
              "axle_offsets": [0.0, 3.6, 4.9, 10.9, 12.2], "model": "forces",
              "axle_weights": [62000.0, 85000.0, 85000.0, 72000.0, 72000.0]}
OFFSET = {**TRUCK, "transverse_offset": 0.5}
#: name: (vehicles, span m); a case named "off" finds the lane and offset from the record
CASES = {
    "2 axles, lane 1": ((TRUCK,), L),
    "2 axles, 0.5 m off lane 1": ((OFFSET,), L),
    "5 axles, lane 2, right to left, 1% noise": ((FIVE_AXLES,), L),
    "2 + 3 axles crossing at mid-span": ((TRUCK, ONCOMING), L),
    "16 m deck, 2 axles, 0.5 m off lane 1": ((OFFSET,), 16.0),
}
MODELS = {
    "matched": {},
    "model off": {"modes": 6, "damping": 0.03, "slab": 0.9},
    "EI +2%": {"rigidity_scale": 1.02},
}


def record(vehicles, duration, span=L):
    grillage = reference.Grillage(span, GIRDERS, EI, GJ, EI_S, GJ_S, MU, 32, RAYLEIGH)
    gauges = [(span / 2, g, NEUTRAL_AXIS) for g in range(len(GIRDERS))]
    return reference.simulate_grillage(grillage, [reference_vehicle(v) for v in vehicles],
                                       gauges, duration, RATE, substeps=4)


def scenario(vehicles, duration, gauges, model, span=L):
    data = deck_scenario(vehicles, duration=duration, gauges=gauges, rate=RATE, span=span,
                         modes=model.get("modes", 8),
                         rigidity_scale=model.get("rigidity_scale", 1.0))
    if "damping" in model:
        data["bridge"].pop("rayleigh_damping")
        data["bridge"]["damping_ratio"] = model["damping"]
    for key in ("slab_flexural_rigidity", "slab_torsional_rigidity"):
        data["bridge"]["deck"][key] *= model.get("slab", 1.0)
    return mf.scenario_from_dict(data)


def main():
    print("| case | gauges | model | method | axle weights (%) | gross (%) | offset (m) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, (vehicles, span) in CASES.items():
        if not all(word in name for word in sys.argv[1:]):
            continue
        longest = max(v["axle_offsets"][-1] for v in vehicles)
        duration = round((span + longest) / min(v["speed"] for v in vehicles) + 0.3, 2)
        time, strains, _, weights = record(vehicles, duration, span)
        noise = 1.0 if "noise" in name else 0.0
        find = "off lane" in name
        for gauges in (GIRDERS, (GIRDERS[0], GIRDERS[2], GIRDERS[4])):
            columns = [GIRDERS.index(y) for y in gauges]
            for model_name, model in MODELS.items():
                case = scenario(vehicles, duration, gauges, model, span)
                measured = mf.measure(time, strains[:, columns], case.sensors,
                                      noise_percent=noise, seed=1)
                for method in ("smoother", "static"):
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        result = mf.identify(case, measured, method=method, find_lanes=find)
                    axles = 100 * (result.axle_weights / weights - 1)
                    first, gross = 0, []
                    for v in vehicles:
                        k = len(v["axle_offsets"])
                        gross.append(100 * (result.axle_weights[first:first + k].sum()
                                            / weights[first:first + k].sum() - 1))
                        first += k
                    offset = ""
                    if find:
                        (found,) = result.details["vehicles"]
                        offset = (f"{found['transverse_offset']:.3f} +- "
                                  f"{found['transverse_offset_std']:.3f}")
                    print(f"| {name} | {len(gauges)} | {model_name} | {method} | "
                          f"{', '.join(f'{e:+.1f}' for e in axles)} | "
                          f"{', '.join(f'{e:+.2f}' for e in gross)} | {offset} |", flush=True)


if __name__ == "__main__":
    main()
