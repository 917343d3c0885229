"""Two-lane traffic records on the deck of tests/deck_cases.py made by the independent
grillage (tests/reference_grillage.py: the full grillage integrated by Newmark in physical
coordinates), with per-lane axle detectors, per-gauge zero offsets, drift and noise: the
records ``process`` is measured on, for the tests and benchmarks/bench_deck_traffic.py.

Nothing here uses ``movingforce``: the record, the detectors' pulses and the truth are all
made from the reference and numpy. Trucks close in time (sharing the span, or less than
``QUIET`` s apart) are integrated together from rest; the bridge is at rest again (its free
vibration decays below 1e-4 of its peak) ``QUIET`` s after a group leaves, so groups are
integrated one by one and laid into the record (the reference's cost grows with every axle
it carries, on the span or not).
"""

from __future__ import annotations

import numpy as np

import reference_grillage as reference
from deck_cases import EI, EI_S, GIRDERS, GJ, GJ_S, LANES, MU, NEUTRAL_AXIS, RAYLEIGH, L

#: Seconds after a group of trucks leaves the span before the next group starts from rest.
QUIET = 8.0
#: Detector pairs: lane 1 (left to right) on the left approach, lane 2 on the right one.
DETECTORS = ({"lane": "1", "positions": [-9.0, -6.0], "names": ["A1", "A2"]},
             {"lane": "2", "positions": [L + 6.0, L + 9.0], "names": ["B1", "B2"]})
#: One pair across the whole road, on the left approach: every truck's lane from the response.
ONE_PAIR = ({"positions": [-9.0, -6.0], "names": ["C1", "C2"]},)
CONTACT_LENGTH = 0.2  # m, the tyre's contact length: the pulse width times the speed


def rigid(lane, speed, entry, offsets, mass, offset=0.0):
    """A truck as a rigid body on one spring-damper per axle (the reference's sprung model):
    stiffer springs under the heavier rear axles."""
    offsets = [float(o) for o in offsets]
    k = len(offsets)
    stiffness = [1.0e6] + [2.0e6] * (k - 1)
    return {"lane": lane, "speed": speed, "entry_time": entry, "axle_offsets": offsets,
            "transverse_offset": offset, "model": "rigid", "mass": mass,
            "pitch_inertia": mass * (offsets[-1] / 3) ** 2,
            "centre_of_mass": 0.6 * offsets[-1], "axle_stiffness": stiffness,
            "axle_damping": [1.5e4] * k}


def forced(lane, speed, entry, offsets, weights, offset=0.0):
    """A truck of constant axle loads (N)."""
    return {"lane": lane, "speed": speed, "entry_time": entry,
            "axle_offsets": [float(o) for o in offsets], "transverse_offset": offset,
            "model": "forces", "axle_weights": [float(w) for w in weights]}


#: Twelve trucks of 2 to 6 axles in 120 s, both directions: alone, side by side crossing at
#: mid-span, overlapping in opposite lanes, one close behind another in the same lane.
TRUCKS = (
    rigid("1", 20.0, 2.0, [0, 4.5], 16000.0, 0.3),
    rigid("1", 18.0, 12.0, [0, 3.8, 5.1], 24000.0, -0.2),            # side by side with
    forced("2", 19.0, 12.3, [0, 3.6, 4.9, 10.9, 12.2],                 # the next one
           [62000, 85000, 85000, 72000, 72000], 0.4),
    forced("2", 22.0, 24.0, [0, 3.4, 4.7, 10.5], [60000, 80000, 80000, 75000], -0.3),
    forced("1", 16.0, 25.2, [0, 3.6, 4.9, 9.9, 11.2, 12.5],            # overlaps the last
           [65000, 80000, 80000, 70000, 70000, 70000], 0.0),
    rigid("1", 24.0, 40.0, [0, 4.0], 14000.0, -0.4),
    forced("1", 21.0, 41.6, [0, 4.2, 5.5], [55000, 75000, 75000], 0.2),  # close behind
    forced("2", 17.0, 55.0, [0, 3.6, 4.9, 11.0, 12.3],
           [60000, 82000, 82000, 70000, 70000], 0.0),
    rigid("1", 20.0, 55.4, [0, 5.0], 17000.0, 0.5),                  # crossing it
    forced("2", 18.0, 72.0, [0, 3.5, 4.8, 10.0, 11.3, 12.6],
           [62000, 78000, 78000, 68000, 68000, 68000], -0.2),
    forced("1", 23.0, 88.0, [0, 3.9, 5.2, 11.4], [58000, 82000, 82000, 80000], 0.3),
    rigid("2", 19.0, 89.0, [0, 4.1, 5.4], 22000.0, 0.1),
)


def lane_of(name):
    return next(lane for lane in LANES if lane["name"] == name)


def reference_truck(v, entry):
    """The reference simulator's description of a truck entering at ``entry`` (s)."""
    lane = lane_of(v["lane"])
    centre = lane["centre"] + v["transverse_offset"]
    out = {"speed": v["speed"], "offsets": v["axle_offsets"], "entry_time": entry,
           "direction": lane["direction"], "wheel_lines": (centre - 0.9, centre + 0.9)}
    if v["model"] == "forces":
        out["weights"] = v["axle_weights"]
    else:
        out.update(mass=v["mass"], pitch_inertia=v["pitch_inertia"],
                   stiffness=v["axle_stiffness"], damping=v["axle_damping"],
                   centre_of_mass=v["centre_of_mass"])
    return out


def crossing(v):
    """(entry, exit) s of a truck's axles on the span."""
    length = v["axle_offsets"][-1]
    return v["entry_time"], v["entry_time"] + (L + length) / v["speed"]


def groups(trucks):
    """Trucks in groups integrated together: a truck entering less than QUIET s after the
    group's last exit joins it."""
    out = []
    for v in sorted(trucks, key=lambda v: v["entry_time"]):
        if out and v["entry_time"] < max(crossing(u)[1] for u in out[-1]) + QUIET:
            out[-1].append(v)
        else:
            out.append([v])
    return out


def traffic_record(trucks=TRUCKS, duration=120.0, rate=200.0, gauges=GIRDERS, noise=0.01,
                   seed=7, elements=32, substeps=2, detectors=DETECTORS):
    """(time (N,), strains (N, gauges), detector signals (N, 2 per pair), truth rows) of
    ``trucks``.

    Strain gauges at mid-span under the girders at ``gauges`` (m across), each with a zero
    offset (+-10 microstrain), a linear drift (up to 4 microstrain over the record) and white
    noise of ``noise`` times its peak; the detector signals of each lane's pair (a Hann pulse
    per axle of its lane's trucks - every truck's for a pair without a lane - height 1 per
    10 kN, 2% noise, a slow baseline wander; ``detectors`` as in the site). The
    truth: one dict per truck in entry order (vehicle from 1, lane, direction,
    transverse_offset, speed, axle_spacings, axle_weights and gross_weight, N: the static
    weights the reference computed).
    """
    columns = [(L / 2, GIRDERS.index(y), NEUTRAL_AXIS) for y in gauges]
    time, strains, statics = integrated(trucks, columns, duration, rate, elements, substeps)
    rng = np.random.default_rng(seed)
    peak = np.abs(strains).max(axis=0)
    offsets = rng.uniform(-10e-6, 10e-6, len(gauges))
    drifts = rng.uniform(-4e-6, 4e-6, len(gauges)) / duration
    measured = (strains + offsets + drifts * time[:, None]
                + noise * peak * rng.standard_normal(strains.shape))
    signals = np.zeros((time.size, 2 * len(detectors)))
    for p, pair in enumerate(detectors):
        for v in trucks:
            if pair.get("lane") not in (None, v["lane"]):
                continue
            width = CONTACT_LENGTH / v["speed"]
            right = lane_of(v["lane"])["direction"] == "right_to_left"
            for s, x in enumerate(pair["positions"]):
                travelled = (L - x) if right else x  # past the entry support
                for offset, weight in zip(v["axle_offsets"], statics[id(v)], strict=True):
                    hit = v["entry_time"] + (travelled + offset) / v["speed"]
                    phase = (time - hit) / width
                    inside = np.abs(phase) < 0.5
                    signals[inside, 2 * p + s] += 1e-4 * weight * np.cos(np.pi * phase[inside]) ** 2
    height = 1e-4 * np.mean(np.concatenate(list(statics.values())))
    signals += 0.02 * height * rng.standard_normal(signals.shape)
    signals += 0.2 * height * np.sin(2 * np.pi * 0.05 * time[:, None]
                                     + rng.uniform(0, 6.3, signals.shape[1]))
    truth = truth_rows(trucks, statics)
    return time, measured, signals, truth


def integrated(trucks, columns, duration, rate, elements=32, substeps=2):
    """(time (N,), readings (N, columns), {id(truck): its static axle weights}) of the
    reference grillage under ``trucks``, group by group (:func:`groups`), ``columns`` as
    reference_grillage.simulate_grillage's gauges."""
    grillage = reference.Grillage(L, GIRDERS, EI, GJ, EI_S, GJ_S, MU, elements, RAYLEIGH)
    samples = int(round(duration * rate)) + 1
    time = np.arange(samples) / rate
    out = np.zeros((samples, len(columns)))
    statics = {}
    for group in groups(trucks):
        start = max(0.0, np.floor((min(v["entry_time"] for v in group) - 0.5) * rate) / rate)
        end = min(duration, max(crossing(v)[1] for v in group) + QUIET)
        first = int(round(start * rate))
        t, readings, _, weights = reference.simulate_grillage(
            grillage, [reference_truck(v, v["entry_time"] - start) for v in group], columns,
            end - start, rate, substeps=substeps)
        rows = slice(first, first + t.size)
        out[rows] += readings[: samples - first]
        k = 0
        for v in group:
            count = len(v["axle_offsets"])
            statics[id(v)] = weights[k:k + count]
            k += count
    return time, out, statics


def truth_rows(trucks, statics):
    """One dict per truck in entry order (vehicle from 1, lane, direction,
    transverse_offset, speed, axle_spacings, axle_weights and gross_weight, N)."""
    truth = []
    for number, v in enumerate(sorted(trucks, key=lambda v: v["entry_time"]), start=1):
        weights = statics[id(v)]
        truth.append({"vehicle": number, "lane": v["lane"],
                      "direction": lane_of(v["lane"])["direction"],
                      "transverse_offset": v["transverse_offset"], "speed": v["speed"],
                      "axle_spacings": list(np.diff(v["axle_offsets"])),
                      "axle_weights": [float(w) for w in weights],
                      "gross_weight": float(np.sum(weights))})
    return truth


#: Load cells under every bearing of both support lines: what finds the axles when nothing is
#: on the road (their totals step by each axle's load as it enters and leaves the span).
BEARINGS = tuple((x, g, "reaction") for x in (0.0, L) for g in range(len(GIRDERS)))
BEARING_NAMES = tuple(f"R{side}{g + 1}" for side in ("L", "R") for g in range(len(GIRDERS)))


def bearing_record(trucks, duration, rate=200.0, noise=0.01, seed=11, elements=32,
                   substeps=2):
    """(time (N,), readings (N, 5 strains + 10 reactions), truth rows) of ``trucks`` with
    nothing on the road: mid-span strain gauges under every girder, then the reactions of
    every bearing (:data:`BEARINGS`, N, upward), each channel with a zero offset (+-10
    microstrain, +-1 kN) and white noise of ``noise`` times its peak."""
    columns = [(L / 2, g, NEUTRAL_AXIS) for g in range(len(GIRDERS))] + list(BEARINGS)
    time, readings, statics = integrated(trucks, columns, duration, rate, elements, substeps)
    rng = np.random.default_rng(seed)
    peak = np.abs(readings).max(axis=0)
    scale = np.r_[np.full(len(GIRDERS), 10e-6), np.full(len(BEARINGS), 1e3)]
    measured = (readings + rng.uniform(-1, 1, scale.size) * scale
                + noise * peak * rng.standard_normal(readings.shape))
    return time, measured, truth_rows(trucks, statics)
