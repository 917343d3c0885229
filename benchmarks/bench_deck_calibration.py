"""Calibrating a slab-on-girder deck on runs in its lanes, on records of an independent model.

Records come from tests/reference_grillage.py (a full grillage, 32 girder elements per span,
Newmark on the physical DOFs, the truck a rigid body on axle springs), never from the package's
modal deck. The nominal site (tests/deck_calibration_cases.py) has girders 7% too stiff, the
slab 8% too soft in bending and torsion, and gauge S3 reading 3% more than its scale says.
``calibrate`` fits it on three runs per lane (14, 18, 22 m/s) of the two-axle truck - or on the
runs in lane 1 only, where the slab is held at nominal - and other trucks (other axle layouts,
other lines across the deck) are weighed with the static method and with the smoother (the
default method) on the nominal, the calibrated and the true ("matched") site, and with the
influence lines measured per lane from the same runs. Prints the fitted factors and the gross
errors, one table per method:
`PYTHONPATH=src:tests .venv/bin/python benchmarks/bench_deck_calibration.py [--methods
static,smoother]`.
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import deck_calibration_cases as cases  # noqa: E402
import movingforce as mf  # noqa: E402
from movingforce.field.calibration import calibrate, measured_influence_lines  # noqa: E402

TRUTH = {"flexural_rigidity": 1 / cases.GIRDER_ERROR,
         "slab_flexural_rigidity": 1 / cases.SLAB_ERROR,
         "slab_torsional_rigidity": 1 / cases.SLAB_ERROR, "gauge.S3": cases.GAUGE_ERROR}


def matched_site() -> dict:
    """The reference's own values, gauge S3's scale corrected."""
    site = cases.site(1.0, 1.0)
    site["sensors"]["scale"] = [1.0 / cases.GAUGE_ERROR if i == cases.GAUGE else 1.0
                                for i in range(5)]
    return site


def weigh_lines(site, lines, vehicle) -> float:
    duration = cases.duration_of(vehicle, 0.3)
    t, strains, weights = cases.reference_record(vehicle, duration)
    scenario = mf.scenario_from_dict({**cases.run_data(vehicle, duration), **site})
    scenario = scenario.with_changes(influence_lines=lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = mf.identify(scenario, mf.measure(t, strains, scenario.sensors),
                             method="influence_line")
    return float(result.axle_weights.sum() / weights.sum() - 1)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="static,smoother")
    args = parser.parse_args()
    nominal = cases.site()
    fits = {}
    for label, lanes in (("3 runs per lane", ("1", "2")), ("3 runs in lane 1 only", ("1",))):
        start = time.perf_counter()
        calibration = cases.calibration_runs(nominal, lanes=lanes)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = calibrate(calibration, leave_one_out=False)
        fits[label] = (result, measured_influence_lines(result))
        print(f"calibrated on {label} in {time.perf_counter() - start:.0f} s")
        print("| parameter | fitted factor | true factor |")
        print("| --- | --- | --- |")
        for name, value in result.parameters.items():
            true = TRUTH.get(name, 1.0)
            print(f"| {name} | {value:.4f} +- {result.uncertainties[name]:.4f} | {true:.4f} |")
        for name, reason in result.dropped.items():
            if not name.startswith("girders["):
                print(f"| {name} | not fitted: {reason.split(':')[0]} | "
                      f"{TRUTH.get(name, 1.0):.4f} |")
        print()
    sites = {"nominal": nominal, "matched": matched_site(),
             **{f"calibrated ({k})": v[0].site for k, v in fits.items()}}
    for number, method in enumerate(args.methods.split(",")):
        lines_column = number == 0  # the influence lines once, with the first method
        print(f"\ngross errors (%), {method}:")
        print("| truck | " + " | ".join(sites)
              + (" | influence lines per lane |" if lines_column else " |"))
        print("| --- " * (len(sites) + 1 + lines_column) + "|")
        for name, vehicle in cases.HELD_OUT.items():
            begun = time.perf_counter()
            cells = [f"{100 * cases.weigh(copy.deepcopy(site), vehicle, method)[0]:+.2f}"
                     for site in sites.values()]
            if lines_column:
                result, lines = fits["3 runs per lane"]
                error = weigh_lines(result.site, lines.influence_lines, vehicle)
                cells.append(f"{100 * error:+.2f}")
            print(f"| {name} | " + " | ".join(cells) + f" | ({time.perf_counter() - begun:.0f} s)",
                  flush=True)


if __name__ == "__main__":
    main()
