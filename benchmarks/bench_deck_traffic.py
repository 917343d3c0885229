"""`process` on a two-lane deck: 120 s of traffic from an independent model, per-lane detectors.

The record comes from tests/deck_traffic.py: twelve trucks of 2 to 6 axles in both directions
(alone, side by side crossing at mid-span, overlapping in opposite lanes, one close behind
another in the same lane; transverse offsets up to 0.5 m from the lane centres; rigid bodies on
axle springs and constant loads) on the full grillage of tests/reference_grillage.py (32
girder elements, Newmark on the physical DOFs, Rayleigh damping), strain gauges under the five
girders at mid-span with zero offsets (+-10 microstrain), drift and 1% noise, 200 Hz, one pair
of axle detectors per lane. ``process`` weighs it on the package's modal deck given the nominal
values ("matched"), a model a little off ("model off": 6 modes instead of 8, 3% modal damping
instead of the Rayleigh pair, slab rigidities 10% soft) or girders 2% too stiff ("EI +2%"),
with the smoother (the default method) and static (``--one-pair``: one pair of detectors
across the road on the left approach instead, every lane from the response). Prints, per
model and method: trucks found in the right lane, transverse offsets (the largest error, and
how many are within 2 of their spread ``transverse_offset_std``), gross weight errors and
the COST 323 class of the gross weights (field/accuracy.py, r2 / II):
`.venv/bin/python benchmarks/bench_deck_traffic.py [--methods smoother,static] [--models ...]`.

``--nothing-on-the-road``: no axle detectors at all - the same trucks' record with load cells
under every bearing of both support lines as well (tests/deck_traffic.py bearing_record: zero
offsets, 1% noise), ``[axle_detection]`` on the bearings (each support line's total finds the
axles on the deck's equivalent beam), each lane from the response; first three short records
of single trucks (the 2-axle in lane 1, the 5-axle in lane 2 going right to left, both
crossing each other at mid-span), then the 120 s traffic (``--records singles`` or
``traffic`` for one part only). Prints the speed errors as well.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time as clock
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import movingforce as mf  # noqa: E402
from deck_cases import EI, EI_S, GIRDERS, GJ, GJ_S, LANES, MU, NEUTRAL_AXIS, RAYLEIGH, L  # noqa: E402
from deck_traffic import DETECTORS, ONE_PAIR, TRUCKS, bearing_record, traffic_record  # noqa: E402
from movingforce.field.accuracy import accuracy_class, relative_errors  # noqa: E402
from movingforce.field.process import process  # noqa: E402
from movingforce.formats.recordio import write_record  # noqa: E402

MODELS = {
    "matched": {},
    "model off": {"modes": 6, "damping": 0.03, "slab": 0.9},
    "EI +2%": {"rigidity_scale": 1.02},
}


def site(model, gauges=GIRDERS, detectors=DETECTORS):
    """The site's scenario: the deck, its lanes, the gauges and a pair of detectors per lane."""
    bridge = {"span": L, "mass_per_length": MU, "modes": model.get("modes", 8),
              "deck": {"girders": list(GIRDERS),
                       "girder_flexural_rigidity": EI * model.get("rigidity_scale", 1.0),
                       "girder_torsional_rigidity": GJ,
                       "slab_flexural_rigidity": EI_S * model.get("slab", 1.0),
                       "slab_torsional_rigidity": GJ_S * model.get("slab", 1.0)}}
    if "damping" in model:
        bridge["damping_ratio"] = model["damping"]
    else:
        bridge["rayleigh_damping"] = list(RAYLEIGH)
    return mf.scenario_from_dict({
        "bridge": bridge, "lanes": [dict(lane) for lane in LANES],
        "sensors": {"quantity": "strain", "positions": [L / 2] * len(gauges),
                    "transverse_positions": list(gauges), "neutral_axis_distance": NEUTRAL_AXIS,
                    "names": [f"G{GIRDERS.index(y) + 1}" for y in gauges]},
        "axle_sensors": ([dict(pair) for pair in detectors] if len(detectors) > 1
                         else dict(detectors[0]))})


def bearing_site(model):
    """The site with nothing on the road (tests/test_deck_nothing_on_the_road.py's), the
    model as in :data:`MODELS`."""
    from test_deck_nothing_on_the_road import bearing_site as nothing_on_the_road

    data = nothing_on_the_road(modes=model.get("modes", 8))
    deck = data["bridge"]["deck"]
    deck["girder_flexural_rigidity"] *= model.get("rigidity_scale", 1.0)
    for key in ("slab_flexural_rigidity", "slab_torsional_rigidity"):
        deck[key] *= model.get("slab", 1.0)
    if "damping" in model:
        data["bridge"].pop("rayleigh_damping")
        data["bridge"]["damping_ratio"] = model["damping"]
    return mf.scenario_from_dict(data)


def matched_rows(rows, truth):
    """The found row of every truck (same direction and axle count, nearest entry time
    within 0.2 s), or None; numbered as the truth for field/accuracy."""
    out = []
    for true in truth:
        candidates = [r for r in rows if r["direction"] == true["direction"]
                      and r["axles"] == len(true["axle_weights"])
                      and r["entry_time"] is not None
                      and abs(r["entry_time"] - true["entry_time"]) < 0.2]
        row = min(candidates, key=lambda r: abs(r["entry_time"] - true["entry_time"]),
                  default=None)
        out.append(None if row is None else {**row, "vehicle": true["vehicle"]})
    return out


def nothing_on_the_road(args):
    """The trucks found from the bearings alone (see the module docstring)."""
    from test_deck_nothing_on_the_road import FIVE, TWO

    cases = []
    if args.records in ("singles", "all"):
        cases += [("2-axle, lane 1", [TWO], 5.0),
                  ("5-axle, lane 2 (right to left)", [FIVE], 5.0),
                  ("both, crossing at mid-span", [TWO, FIVE], 5.0)]
    if args.records in ("traffic", "all"):
        cases.append(("120 s traffic (12 trucks)", list(TRUCKS), 120.0))
    print("| record | model | method | found in lane | speed errors (%) | gross errors (%) "
          "| max | verdicts | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, trucks, duration in cases:
        time, values, truth = bearing_record(trucks, duration)
        for true, v in zip(truth, sorted(trucks, key=lambda v: v["entry_time"]), strict=True):
            true["entry_time"] = v["entry_time"]
        folder = Path(tempfile.mkdtemp())
        path = folder / "bearings.csv"
        names = bearing_site({}).sensors.names
        np.savetxt(path, np.column_stack([time, values]), delimiter=",",
                   header="time," + ",".join(names), comments="")
        for model_name in args.models.split(","):
            for method in args.methods.split(","):
                begun = clock.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    rows = process(bearing_site(MODELS[model_name]), path, method=method,
                                   progress=False)
                found = matched_rows(rows, truth)
                right = sum(r is not None and r["lane"] == t["lane"]
                            for r, t in zip(found, truth, strict=True))
                speed = [100 * (r["speed"] / t["speed"] - 1) if r else np.nan
                         for r, t in zip(found, truth, strict=True)]
                gross = [100 * (r["gross_weight"] / t["gross_weight"] - 1) if r else np.nan
                         for r, t in zip(found, truth, strict=True)]
                for r in rows:
                    if not any(r is f or (f and f["entry_time"] == r["entry_time"])
                               for f in found):
                        print(f"  unmatched row: {r['direction']} at {r['entry_time']} s, "
                              f"{r['axles']} axles: {r['quality']}", flush=True)
                print(f"| {label} | {model_name} | {method} | {right}/{len(truth)} (of "
                      f"{len(rows)} rows) | {', '.join(f'{e:+.2f}' for e in speed)} | "
                      f"{', '.join(f'{e:+.1f}' for e in gross)} | "
                      f"{np.nanmax(np.abs(gross)):.2f} | "
                      f"{', '.join(r['verdict'] if r else '-' for r in found)} | "
                      f"{clock.perf_counter() - begun:.0f} |", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="smoother,static")
    parser.add_argument("--models", default=",".join(MODELS))
    parser.add_argument("--one-pair", action="store_true",
                        help="one pair of detectors across the road (no lanes): every lane "
                             "from the response")
    parser.add_argument("--nothing-on-the-road", action="store_true",
                        help="no detectors: the trucks found from load cells under the bearings")
    parser.add_argument("--records", choices=("singles", "traffic", "all"), default="all",
                        help="with --nothing-on-the-road: the single-truck records, the 120 s "
                             "traffic or both")
    args = parser.parse_args()
    if args.nothing_on_the_road:
        nothing_on_the_road(args)
        return
    detectors = ONE_PAIR if args.one_pair else DETECTORS
    started = clock.perf_counter()
    time, strains, signals, truth = traffic_record(detectors=detectors)
    for true, v in zip(truth, sorted(TRUCKS, key=lambda v: v["entry_time"]), strict=True):
        true["entry_time"] = v["entry_time"]
    print(f"record: {time.size} samples, {len(truth)} trucks "
          f"({clock.perf_counter() - started:.0f} s)", flush=True)
    folder = Path(tempfile.mkdtemp())
    path = folder / "traffic.csv"
    scenario = site({}, detectors=detectors)
    names = [name for pair in scenario.detector_pairs for name in pair.names]
    write_record(path, mf.Record(time, strains, scenario.sensors.names, "strain",
                                 axle_signals=signals, axle_names=names))
    print("| model | method | found in lane | offsets (m) | gross errors (%) | max | class | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for model_name in args.models.split(","):
        for method in args.methods.split(","):
            begun = clock.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                rows = process(site(MODELS[model_name], detectors=detectors), path,
                               method=method, progress=False)
            found = matched_rows(rows, truth)
            right = sum(r is not None and r["lane"] == t["lane"]
                        for r, t in zip(found, truth, strict=True))
            gross = [100 * (r["gross_weight"] / t["gross_weight"] - 1) if r else np.nan
                     for r, t in zip(found, truth, strict=True)]
            offsets = [r["transverse_offset"] - t["transverse_offset"] if r else np.nan
                       for r, t in zip(found, truth, strict=True)]
            # each offset's error in its own spreads (transverse_offset_std)
            spreads = np.abs([e / r["transverse_offset_std"] if r else np.nan
                              for e, r in zip(offsets, found, strict=True)])
            weighed = [t for r, t in zip(found, truth, strict=True) if r]
            errors = relative_errors([r for r in found if r], weighed)
            result = accuracy_class({"gross_weight": errors["gross_weight"]})
            for r in rows:  # what was found and matches no truck
                if not any(r is f or (f and f["entry_time"] == r["entry_time"]) for f in found):
                    print(f"  unmatched row: {r['direction']} at {r['entry_time']} s, "
                          f"{r['axles']} axles: {r['quality']}", flush=True)
            print(f"| {model_name} | {method} | {right}/{len(truth)} (of {len(rows)} rows) | "
                  f"within {np.nanmax(np.abs(offsets)):.3f}, "
                  f"{np.sum(spreads <= 2)}/{np.sum(np.isfinite(spreads))} within 2 spreads "
                  f"(worst {np.nanmax(spreads):.2f}) | "
                  f"{', '.join(f'{e:+.1f}' for e in gross)} | {np.nanmax(np.abs(gross)):.2f} | "
                  f"{result.klass} | {clock.perf_counter() - begun:.0f} |", flush=True)


if __name__ == "__main__":
    main()
