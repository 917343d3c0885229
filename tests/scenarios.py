"""Scenarios shared by several test modules, and the simulations of them the tests reuse.

The simulations are cached for the whole session (``functools.cache``): the tests treat them
as read-only, so a crossing several modules need is simulated once.
"""

from __future__ import annotations

import tomllib
from functools import cache

import numpy as np

from movingforce.model.measure import measure
from movingforce.scenario import scenario_from_dict
from movingforce.scenario_files import example_text
from movingforce.simulate import simulate


def field_record(data: dict, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(time, values) of the scenario ``data`` simulated (its warnings aside) with a field's
    effects on every channel: noise 1% of the channel's peak, an offset drawn at 5% of it
    (normal) and a drift of 2% of it over the record."""
    import warnings

    from movingforce.errors import MovingForceWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        sim = simulate(scenario_from_dict(data))
    time, values = sim.record.time, sim.record.values.copy()
    rng = np.random.default_rng(seed)
    peak = np.abs(values).max(axis=0)
    values += (rng.normal(size=values.shape) * 0.01 * peak
               + 0.05 * peak * rng.normal(size=peak.size) + 0.02 * peak * time[:, None] / time[-1])
    return time, values


def table1_dict(**sections):
    """The paper's Table 1 scenario as a dict, with sections updated from keyword dicts."""
    data = tomllib.loads(example_text("table1"))
    for section, changes in sections.items():
        data.setdefault(section, {}).update(changes)
    return data


def table1(**sections):
    """The paper's Table 1 scenario, with sections updated from keyword dicts."""
    return scenario_from_dict(table1_dict(**sections))


def stations(span, count=7):
    """``count`` evenly spaced stations, L/(count + 1) ... count L/(count + 1) (m)."""
    return [span * (i + 1) / (count + 1) for i in range(count)]


@cache
def crossing(span=27.4, spacing=4.0, quantity="bending_moment"):
    """Table 1's vehicle over a span with seven gauges at L/8 ... 7L/8: (scenario, simulation)."""
    scenario = table1(
        bridge={"span": span},
        sensors={"positions": stations(span), "quantity": quantity},
        vehicle={"axle_offsets": [0.0, spacing]},
    )
    return scenario, simulate(scenario)


def noisy(scenario, sim, noise, seed):
    """The simulated responses with eq. 23 noise of ``noise`` percent."""
    return measure(sim.time, sim.responses, scenario.sensors, noise_percent=noise, seed=seed)


@cache
def rough_crossing(seed):
    """Table 1 on an ISO 8608 class C road of the given seed: (scenario, simulation)."""
    scenario = table1(road={"profile": "C", "seed": seed})
    return scenario, simulate(scenario)


def rough_road_dynamic_errors(method: str, seeds: int) -> np.ndarray:
    """Dynamic error (%, per axle, metrics.dynamic_error over the well-posed part) of
    ``method`` on the rough crossings of seeds 0 ... seeds - 1, each recorded with 1% noise:
    (seeds, axles)."""
    from movingforce.identification import identify
    from movingforce.studies.metrics import dynamic_error, well_posed_mask

    errors = []
    for seed in range(seeds):
        scenario, sim = rough_crossing(seed)
        record = measure(sim.time, sim.responses, scenario.sensors, noise_percent=1.0, seed=seed)
        result = identify(scenario, record, method=method)
        errors.append(dynamic_error(result.forces, sim.forces_on_span,
                                    well_posed_mask(sim.on_span)))
    return np.array(errors)


@cache
def mixed_crossing():
    """Table 1 with four moment gauges, one displacement and two acceleration sensors, and a
    record of it with 2% noise: (scenario, simulation, record)."""
    data = table1_dict()
    del data["sensors"]["quantity"]
    data["sensors"]["quantities"] = ["bending_moment"] * 4 + ["displacement", "acceleration",
                                                              "acceleration"]
    scenario = scenario_from_dict(data)
    sim = simulate(scenario)
    return scenario, sim, noisy(scenario, sim, 2.0, 0)


# --- field records: many vehicles, axle detectors (process, axle_detection) -----------------

BODY = dict(model="rigid", pitch_inertia=20000.0, axle_stiffness=3e5, axle_damping=3e3)

#: (speed m/s, axle offsets m, mass kg, entry time s): isolated two- and three-axle vehicles
FLEET = [
    (20.0, [0.0, 4.0], 9000.0, 0.5),
    (13.0, [0.0, 3.35, 4.65], 16000.0, 4.0),
    (27.0, [0.0, 6.02, 7.32], 20000.0, 8.5),
    (16.0, [0.0, 5.5], 12000.0, 11.5),
]


def fleet_scenario(fleet=FLEET, duration=15.5, noise=1.0, road="smooth", detectors=True,
                   detector_noise=2.0):
    """Vehicles of ``fleet`` one after another over Table 1's bridge (2% damping), with two
    axle detectors 9 and 6 m before the bridge."""
    data = table1_dict(bridge={"damping_ratio": 0.02},
                       record={"duration": duration, "noise_percent": noise},
                       road={"profile": road, "seed": 3})
    del data["vehicle"]
    data["vehicles"] = [dict(BODY, speed=c, axle_offsets=o, mass=m, entry_time=t,
                             pitch_inertia=2.0 * m)
                        for c, o, m, t in fleet]
    if detectors:
        data["axle_sensors"] = {"positions": [-9.0, -6.0], "noise_percent": detector_noise}
    return scenario_from_dict(data)


def tiny_scenario_text() -> str:
    """Table 1 at 50 m/s sampled at 200 Hz: 127 samples, 0.628 s (the I/O tests' scenario)."""
    text = example_text("table1")
    for old, new in (("speed = 20.0 ", "speed = 50.0 "),
                     ("sampling_rate = 1000.0 ", "sampling_rate = 200.0 ")):
        assert old in text
        text = text.replace(old, new)
    return text
