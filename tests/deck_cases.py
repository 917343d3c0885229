"""Shared deck scenarios for the deck tests: a 25 m, five-girder slab-on-girder deck with two
lanes (the layout of issue 20), as scenario dictionaries and as the matching independent
grillage (tests/reference_grillage.py) inputs."""

import numpy as np

L = 25.0
GIRDERS = (0.5, 3.0, 5.5, 8.0, 10.5)
EI, GJ, EI_S, GJ_S = 1.225e10, 2.9e8, 2.33e7, 1.94e7
MU = 12000.0
RAYLEIGH = (0.25, 5e-4)  # alpha 1/s, beta s: zeta about 2% over the first modes
LANES = ({"name": "1", "centre": 3.0, "direction": "left_to_right"},
         {"name": "2", "centre": 7.0, "direction": "right_to_left"})
TRACK = 1.8
NEUTRAL_AXIS = 0.75


def deck_scenario(vehicles, *, gauges=GIRDERS, rate=200.0, modes=8, elements=None,
                  rigidity_scale=1.0, duration=None, noise=0.0, seed=0, span=L):
    """A scenario dictionary: strain gauges at mid-span on the girders ``gauges`` (m across)
    of a ``span`` (m) long deck."""
    data = {
        "bridge": {"span": span, "mass_per_length": MU, "modes": modes,
                   "rayleigh_damping": list(RAYLEIGH),
                   "deck": {"girders": list(GIRDERS),
                            "girder_flexural_rigidity": EI * rigidity_scale,
                            "girder_torsional_rigidity": GJ, "slab_flexural_rigidity": EI_S,
                            "slab_torsional_rigidity": GJ_S}},
        "lanes": [dict(lane) for lane in LANES],
        "sensors": {"quantity": "strain", "positions": [span / 2] * len(gauges),
                    "transverse_positions": list(gauges),
                    "neutral_axis_distance": NEUTRAL_AXIS},
        "record": {"sampling_rate": rate, "noise_percent": noise, "seed": seed},
        "vehicles": [dict(v) for v in vehicles],
    }
    if duration is not None:
        data["record"]["duration"] = duration
    if elements is not None:
        data["bridge"]["deck"]["elements"] = elements
    return data


def reference_vehicle(v):
    """The reference simulator's description of a scenario vehicle table."""
    lane = next(lane for lane in LANES if lane["name"] == v["lane"])
    centre = lane["centre"] + v.get("transverse_offset", 0.0)
    out = {"speed": v["speed"], "offsets": v["axle_offsets"],
           "entry_time": v.get("entry_time", 0.0), "direction": lane["direction"],
           "wheel_lines": (centre - TRACK / 2, centre + TRACK / 2)}
    if v["model"] == "forces":
        out["weights"] = v["axle_weights"]
    else:
        offsets = np.asarray(v["axle_offsets"], float)
        out.update(mass=v["mass"], pitch_inertia=v["pitch_inertia"],
                   stiffness=v["axle_stiffness"], damping=v["axle_damping"],
                   centre_of_mass=v.get("centre_of_mass", 0.5 * (offsets[0] + offsets[-1])))
    return out


TRUCK = {"lane": "1", "speed": 20.0, "entry_time": 0.1, "axle_offsets": [0.0, 5.0],
         "model": "rigid", "mass": 18000.0, "pitch_inertia": 60000.0, "centre_of_mass": 3.0,
         "axle_stiffness": [1.2e6, 2.4e6], "axle_damping": [1.5e4, 2.0e4]}
ONCOMING = {"lane": "2", "speed": 16.0, "entry_time": 0.0, "axle_offsets": [0.0, 4.0, 5.3],
            "model": "forces", "axle_weights": [70000.0, 90000.0, 90000.0]}
