"""Decks with lanes from the scenario keys to the record: parsing, and the simulation against
an independent full grillage integrated directly in time (tests/reference_grillage.py)."""

import functools

import numpy as np
import pytest

import reference_grillage as reference
from deck_cases import (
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
from movingforce.errors import ScenarioError
from movingforce.model.deck import DeckLanes, WheelLines
from movingforce.scenario import scenario_from_dict
from movingforce.simulate import simulate

RATE = 200.0
DURATION = 2.0


@functools.cache
def reference_record(vehicles, gauges=GIRDERS, elements=20):
    """(time, strains, contact forces, static weights) of the full grillage, finer than the
    package's deck, Rayleigh damping as a matrix, no modes."""
    grillage = reference.Grillage(L, GIRDERS, EI, GJ, EI_S, GJ_S, MU, elements, RAYLEIGH)
    tables = [reference_vehicle(dict(v)) for v in vehicles]
    gauges = [(L / 2, GIRDERS.index(y), NEUTRAL_AXIS) for y in gauges]
    return reference.simulate_grillage(grillage, tables, gauges, DURATION, RATE, substeps=4)


def frozen(*vehicles):
    return tuple(tuple(sorted((k, tuple(v) if isinstance(v, list) else v)
                              for k, v in vehicle.items())) for vehicle in vehicles)


def test_a_deck_scenario_builds_lanes_and_wheel_lines():
    """One vehicle: the bridge is that vehicle's view of the deck (a 1-D modal bridge); two:
    the deck with its lanes. Each vehicle drives its lane's direction on wheel lines a track
    width apart about the lane centre plus its offset."""
    one = scenario_from_dict(deck_scenario([{**TRUCK, "transverse_offset": 0.4}]))
    assert isinstance(one.bridge, WheelLines)
    assert (one.bridge.y_left, one.bridge.y_right) == pytest.approx((3.4 - 0.9, 3.4 + 0.9))
    two = scenario_from_dict(deck_scenario([TRUCK, ONCOMING]))
    assert isinstance(two.bridge, DeckLanes)
    assert [v.lane for v in two.vehicles] == ["1", "2"]
    assert two.vehicles[1].layout.direction == "right_to_left"
    assert two.vehicles[1].wheel_lines == pytest.approx((6.1, 7.9))
    with pytest.raises(ScenarioError, match="wheel lines"):
        two.bridge.mode_shapes(np.array([1.0]))


@pytest.mark.parametrize("change, message", [
    (lambda d: d["vehicles"][0].update(lane="3"), "'vehicles\\[0\\].lane' = '3' is not a lane"),
    (lambda d: d["vehicles"][0].pop("lane"), "missing key 'vehicles\\[0\\].lane'"),
    (lambda d: d["vehicles"][0].update(direction="right_to_left"), "against lane '1'"),
    (lambda d: d["vehicles"][0].update(transverse_offset=9.0), "off the deck"),
    (lambda d: d["sensors"].update(transverse_positions=[0.5, 3.0, 5.5, 8.0, 9.0]),
     "'sensors.transverse_positions\\[4\\]' = 9 m is on no girder line"),
    (lambda d: d["sensors"].pop("transverse_positions"),
     "missing key 'sensors.transverse_positions'"),
    (lambda d: d["bridge"]["deck"].update(girders=[0.5]), "'bridge.deck.girders'"),
    (lambda d: d["bridge"]["deck"].update(girder_flexural_rigidity=[1e10, 1e10]),
     "'bridge.deck.girder_flexural_rigidity' must be one value or one per girder"),
    (lambda d: d["bridge"].update(flexural_rigidity=1e10), "'bridge.flexural_rigidity' is for a"),
    (lambda d: d.pop("lanes"), "give \\[\\[lanes\\]\\]"),
    (lambda d: d["lanes"][1].update(name="1"), "'lanes\\[1\\].name' = '1' is taken"),
])
def test_bad_deck_keys_are_one_line_naming_the_key(change, message):
    data = deck_scenario([TRUCK])
    change(data)
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(data)


def test_a_beam_refuses_deck_keys():
    data = deck_scenario([TRUCK])
    bridge = data["bridge"]
    bridge.pop("deck")
    bridge["flexural_rigidity"] = 5 * EI
    data.pop("lanes")
    data["sensors"].pop("transverse_positions")
    with pytest.raises(ScenarioError, match="'vehicles\\[0\\].lane' is for a deck"):
        scenario_from_dict(data)
    data["vehicles"][0].pop("lane")
    beam = scenario_from_dict(data)  # and without the deck keys, the beam of old
    assert beam.bridge.flexural_rigidity == 5 * EI and beam.vehicle.wheel_lines is None


def test_two_vehicles_in_lanes_agree_with_the_direct_grillage_integration():
    """A sprung two-axle truck in lane 1 meets a three-axle load train in lane 2 at mid-span:
    the package (8 modes of a 12-element grillage, modal damping from the same Rayleigh
    coefficients, static correction) against the full 20-element grillage integrated directly
    in physical coordinates. Same physics, other numerics: every girder's strain within 1% of
    the largest peak, the sprung truck's contact forces within 0.5%."""
    vehicles = (TRUCK, ONCOMING)
    data = deck_scenario(vehicles, duration=DURATION, rate=RATE, elements=12)
    data["simulation"] = {"time_step": 1 / 1000}
    simulation = simulate(scenario_from_dict(data))
    time, strains, forces, _ = reference_record(frozen(*vehicles))
    np.testing.assert_allclose(simulation.time, time, atol=1e-9)
    peak = np.abs(strains).max()
    assert np.abs(simulation.responses - strains).max() < 0.01 * peak
    truck = slice(0, 2)
    on = simulation.on_span[:, truck]
    error = np.abs(simulation.forces[:, truck] - forces[:, truck])[on]
    assert error.max() < 0.005 * np.nanmax(forces[:, truck])


def test_process_and_follow_without_axle_detectors_refuse_a_deck_saying_what_it_needs(
        tmp_path, capsys):
    """process without [[axle_sensors]] or [axle_detection], and follow without
    [[axle_sensors]], would weigh a vehicle in a lane it did not drive (the matched filter's
    nominal vehicle drives no lane): on a deck they refuse in one line naming what is needed.
    [axle_detection] on gauges that do not read every girder of a section is refused before
    any record is read, naming the section and the girders missing (a section's total over
    its girders finds the axles, whatever the lane). The CLI exits 2 with that line; a beam
    site with [axle_detection] is not refused (calibrate and plan do handle decks:
    tests/test_deck_calibration.py, tests/test_deck_planning.py)."""
    from movingforce.cli import main
    from movingforce.field.calibration import toml_text
    from movingforce.field.follow import follow
    from movingforce.field.process import process

    data = deck_scenario([TRUCK])
    data["sensors"] = {**data["sensors"], "names": ["G1", "G2", "G3", "G4", "G5"]}
    need = r"bridge.deck: process on a deck needs \[\[axle_sensors\]\] \(one pair per lane"
    with pytest.raises(ScenarioError, match=need + r".* or \[axle_detection\] \(shear_force or "
                                               r"reaction gauges.*matched filter's nominal"):
        process(scenario_from_dict(data), [])
    found = {**{k: v for k, v in data.items() if k != "vehicles"},
             "axle_detection": {"sensors": ["G1", "G5"]}}
    missing = (r"axle_detection.sensors: on a deck each detecting section needs its "
               r"bending_moment on every girder .* at x = 12.5 m \(G1, G5\) the girders at "
               r"3, 5.5, 8 m are not gauged")
    with pytest.raises(ScenarioError, match=missing):
        process(scenario_from_dict(found), [])
    folder = tmp_path / "logger"
    folder.mkdir()
    with pytest.raises(ScenarioError, match=r"follow on a deck needs \[\[axle_sensors\]\]"):
        follow(scenario_from_dict(data), folder, tmp_path / "out.parquet")
    site = tmp_path / "site.toml"
    site.write_text(toml_text(found))
    record = tmp_path / "record.csv"
    record.write_text("time,G1,G2,G3,G4,G5\n0,0,0,0,0,0\n0.01,0,0,0,0,0\n")
    with pytest.raises(SystemExit) as exit_info:
        main(["process", str(site), str(record), "-o", str(tmp_path / "out.csv")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("movingforce: error: axle_detection.sensors: on a deck each "
                          "detecting section") and err.count("\n") == 1
    beam = {"bridge": {"span": 20.0, "flexural_rigidity": 1e10, "mass_per_length": 1e4},
            "sensors": {"quantities": ["reaction", "reaction"], "positions": [0.0, 20.0],
                        "names": ["RL", "RR"]},
            "axle_detection": {"sensors": ["RL", "RR"]}}
    from movingforce.field.process import require_deck_detectors

    require_deck_detectors(scenario_from_dict(beam), "process")  # a beam: nothing to refuse


def test_modes_dropped_for_the_sampling_rate_keep_each_vehicle_on_its_lines():
    """At 40 Hz the modes above 10 Hz are carried quasi-statically (a subset of the deck's
    modes): each vehicle must still be weighed on its own wheel lines. A plumbing check on the
    package's own record (no accuracy claim): both gross weights within 0.5%."""
    import warnings

    import movingforce as mf

    loads = {"lane": "1", "speed": 20.0, "axle_offsets": [0.0, 5.0], "model": "forces",
             "axle_weights": [70000.0, 105000.0]}
    scenario = scenario_from_dict(deck_scenario([loads, ONCOMING], rate=40.0, duration=1.8))
    simulation = simulate(scenario)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        result = mf.identify(scenario, simulation.record, "smoother")
    listed = result.summary()["vehicles"]
    weights = simulation.static_axle_weights
    assert listed[0]["gross_weight"] == pytest.approx(weights[:2].sum(), rel=0.005)
    assert listed[1]["gross_weight"] == pytest.approx(weights[2:].sum(), rel=0.005)
