"""Calibration runs on the slab-on-girder deck of tests/deck_cases.py, recorded by the
independent grillage (tests/reference_grillage.py: 32 girder elements, Newmark on the physical
DOFs), and a nominal site a few percent off it: girders 7% too stiff, the slab 8% too soft in
bending and torsion, and gauge S3 reading 3% more than the site's scale says."""

import copy
import functools
import warnings

import numpy as np

import movingforce as mf
import reference_grillage as reference
from deck_cases import (
    EI,
    EI_S,
    GIRDERS,
    GJ,
    GJ_S,
    MU,
    NEUTRAL_AXIS,
    RAYLEIGH,
    TRUCK,
    L,
    deck_scenario,
    reference_vehicle,
)
from movingforce.field.calibration import CalibrationInput, make_run

RATE = 100.0
TAIL = 2.5  # s of free vibration after the truck has left (the frequencies separate EI)
GIRDER_ERROR, SLAB_ERROR, GAUGE_ERROR = 1.07, 0.92, 1.03
GAUGE = 2  # S3, on the middle girder
SPEEDS = (14.0, 18.0, 22.0)
SITE_SECTIONS = ("bridge", "sensors", "lanes")

#: Other trucks weighed with the calibrated site: other lanes' lines, other axle layouts.
FIVE_AXLES = {"speed": 18.0, "entry_time": 0.0, "axle_offsets": [0.0, 3.6, 4.9, 10.9, 12.2],
              "model": "forces", "axle_weights": [62000.0, 85000.0, 85000.0, 72000.0, 72000.0]}
THREE_AXLES = {"speed": 16.0, "entry_time": 0.0, "axle_offsets": [0.0, 4.0, 5.3],
               "model": "forces", "axle_weights": [70000.0, 90000.0, 90000.0]}
HELD_OUT = {
    "3 axles, lane 2": {**THREE_AXLES, "lane": "2"},
    "5 axles, lane 1, 0.4 m off": {**FIVE_AXLES, "lane": "1", "transverse_offset": 0.4},
    "2 axles (rigid), lane 2, 0.5 m off": {**TRUCK, "lane": "2", "speed": 20.0,
                                           "transverse_offset": -0.5},
    "5 axles, lane 2": {**FIVE_AXLES, "lane": "2", "speed": 24.0},
}


def duration_of(vehicle, tail=TAIL) -> float:
    return round(vehicle.get("entry_time", 0.0)
                 + (L + vehicle["axle_offsets"][-1]) / vehicle["speed"] + tail, 2)


@functools.cache
def _reference_record(key, rate):
    vehicle = dict(key[0])
    vehicle["axle_offsets"] = list(vehicle["axle_offsets"])
    if "axle_weights" in vehicle:
        vehicle["axle_weights"] = list(vehicle["axle_weights"])
    for name in ("axle_stiffness", "axle_damping"):
        if name in vehicle:
            vehicle[name] = list(vehicle[name])
    grillage = reference.Grillage(L, GIRDERS, EI, GJ, EI_S, GJ_S, MU, 32, RAYLEIGH)
    gauges = [(L / 2, g, NEUTRAL_AXIS) for g in range(len(GIRDERS))]
    time, strains, _, weights = reference.simulate_grillage(
        grillage, [reference_vehicle(vehicle)], gauges, key[1], rate, substeps=4)
    strains = strains.copy()
    strains[:, GAUGE] *= GAUGE_ERROR  # the gauge reads 3% more than its nominal scale says
    return time, strains, weights


def reference_record(vehicle, duration, rate=RATE):
    """(time, strains on every girder at mid-span (gauge S3 3% high), static axle weights)."""
    key = tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in vehicle.items()))
    return _reference_record((key, duration), rate)


def site(girder=GIRDER_ERROR, slab=SLAB_ERROR, rate=RATE) -> dict:
    """The nominal site (TOML layout): rigidities off the reference by the given factors."""
    data = deck_scenario([], rate=rate)
    deck = data["bridge"]["deck"]
    deck["girder_flexural_rigidity"] *= girder
    deck["slab_flexural_rigidity"] *= slab
    deck["slab_torsional_rigidity"] *= slab
    return {k: copy.deepcopy(data[k]) for k in SITE_SECTIONS}


def run_data(vehicle, duration, rate=RATE) -> dict:
    """A run's scenario layout: the vehicle as constant forces (only its layout is used)."""
    layout = {k: vehicle[k] for k in ("lane", "speed", "entry_time", "axle_offsets",
                                      "transverse_offset") if k in vehicle}
    return {"vehicle": {**layout, "model": "forces",
                        "axle_weights": [1.0] * len(vehicle["axle_offsets"])},
            "record": {"sampling_rate": rate, "duration": duration}}


def calibration_runs(nominal: dict, lanes=("1", "2"), speeds=SPEEDS) -> CalibrationInput:
    """Runs of the two-axle rigid truck (tests/deck_cases.py TRUCK) at ``speeds`` in every lane
    of ``lanes``, recorded by the reference and read through the nominal site."""
    runs = []
    for lane in lanes:
        for speed in speeds:
            vehicle = {**TRUCK, "lane": lane, "speed": speed}
            duration = duration_of(vehicle)
            time, strains, weights = reference_record(vehicle, duration)
            data = run_data(vehicle, duration)
            scenario = mf.scenario_from_dict({**data, **nominal})
            record = mf.measure(time, strains, scenario.sensors)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", mf.MovingForceWarning)
                runs.append(make_run(nominal, data, record, weights,
                                     f"lane {lane} at {speed:g} m/s"))
    return CalibrationInput(nominal, tuple(runs))


def weigh(site_data: dict, vehicle, method="static", tail=0.3) -> tuple[float, np.ndarray]:
    """(gross error, axle errors) of ``vehicle`` recorded by the reference and weighed with
    ``site_data`` (relative)."""
    duration = duration_of(vehicle, tail)
    time, strains, weights = reference_record(vehicle, duration)
    scenario = mf.scenario_from_dict({**run_data(vehicle, duration), **site_data})
    record = mf.measure(time, strains, scenario.sensors)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        result = mf.identify(scenario, record, method=method)
    return (float(result.axle_weights.sum() / weights.sum() - 1),
            result.axle_weights / weights - 1)
