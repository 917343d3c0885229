"""Nothing on the road on a deck: vehicles found from the deck's own gauges (load cells under
every bearing, [axle_detection]), each put in its lane from the transverse distribution of
the response and weighed - on records of the independent grillage (tests/reference_grillage.py,
Newmark on the physical DOFs: no inverse crime)."""

import functools
import warnings

import numpy as np
import pytest

from deck_cases import GIRDERS, NEUTRAL_AXIS, L, deck_scenario
from deck_traffic import BEARING_NAMES, BEARINGS, bearing_record, forced, rigid
from movingforce.errors import ScenarioError
from movingforce.field.vehicle_finding import find_in_record
from movingforce.identification.deck_axles import deck_sections
from movingforce.model.bridge import Beam
from movingforce.scenario import scenario_from_dict

G = len(GIRDERS)
STRAINS = tuple(f"G{g + 1}" for g in range(G))
#: A 2-axle sprung truck in lane 1 (left to right) and a 5-axle one in lane 2 (right to left).
TWO = rigid("1", 20.0, 1.0, [0, 4.5], 16000.0, 0.0)
FIVE = forced("2", 19.0, 1.0, [0, 3.6, 4.9, 10.9, 12.2],
              [62000, 85000, 85000, 72000, 72000], 0.0)


def bearing_site(rate=200.0, modes=8, min_speed=12.0, **deck):
    """A site (dict, no vehicles): mid-span strain gauges under every girder, load cells under
    every bearing of both support lines (they find the axles), both directions, speeds from
    ``min_speed`` (m/s) to 35 m/s. (With two step positions only, one truck's entry steps and
    the exit steps of another close behind it align at a speed far below both: 8.9 m/s for
    trucks at 24 and 21 m/s 1.6 s apart. A site's lowest speed keeps that alias out.)"""
    data = deck_scenario([], rate=rate, modes=modes)
    data.pop("vehicles")
    data["bridge"]["deck"].update(deck)
    data["sensors"] = {
        "quantities": ["strain"] * G + ["reaction"] * len(BEARINGS),
        "positions": [L / 2] * G + [x for x, _, _ in BEARINGS],
        "transverse_positions": list(GIRDERS) + [GIRDERS[g] for _, g, _ in BEARINGS],
        "neutral_axis_distance": [NEUTRAL_AXIS] * G + [0.0] * len(BEARINGS),
        "names": list(STRAINS + BEARING_NAMES)}
    data["axle_detection"] = {"sensors": list(BEARING_NAMES), "min_speed": min_speed,
                              "max_speed": 35.0}
    return data


def test_the_bearings_of_a_support_line_read_the_equivalent_beams_reaction():
    """Each support line's bearings combine into one channel (their sum) read by the simply
    supported beam of the deck's span, mass and summed girder rigidity: for a load anywhere
    on the deck, any lane, the combined static reading is the beam's reaction, and the beam's
    first frequency is the deck's (equal, equally spaced girders: the first mode is the
    beam's sine with the same deflection across)."""
    site = scenario_from_dict(bearing_site())
    channels = site.axle_detection.channels(site.sensors.names)
    beam, combination, quantities, positions = deck_sections(site, channels)
    assert isinstance(beam, Beam) and quantities == ["reaction", "reaction"]
    assert positions == [0.0, L]
    assert beam.flexural_rigidity == pytest.approx(sum(site.bridge.deck.girder_flexural_rigidity))
    np.testing.assert_allclose(combination, np.kron(np.eye(2), np.ones(G)))
    assert beam.frequencies[0] == pytest.approx(site.bridge.deck.frequencies[0], rel=1e-3)
    deck = site.bridge.deck
    x = np.array([0.0, 3.3, 12.5, 20.1, L])
    for y in (-0.7, 3.0, 7.0, 9.9):
        readings = deck.static_responses(
            ["reaction"] * len(channels), [site.sensors.positions[c] for c in channels],
            [site.bridge.transverse_positions[c] for c in channels], x, y)
        totals = readings @ combination.T
        np.testing.assert_allclose(totals[:, 0], beam.static_reaction(0.0, x), atol=1e-9)
        np.testing.assert_allclose(totals[:, 1], beam.static_reaction(L, x), atol=1e-9)


@pytest.mark.parametrize("change, message", [
    (lambda d: d["axle_detection"].update(sensors=list(BEARING_NAMES[:4]) + ["RR1"]),
     r"at x = 0 m \(RL1, RL2, RL3, RL4\) the girders at 10.5 m are not gauged"),
    (lambda d: d["bridge"].update(spans=[12.0, 13.0]) or d["bridge"].pop("span"),
     "on a continuous deck a section's total over the girders is not statically determined"),
    (lambda d: (d["sensors"]["quantities"].__setitem__(0, "displacement"),
                d["axle_detection"].update(sensors=["G1"] + list(BEARING_NAMES))),
     "'G1' is a displacement gauge; on a deck axles are found in a section's total"),
])
def test_detecting_sections_a_deck_cannot_total_are_refused_in_one_line(change, message):
    data = bearing_site()
    change(data)
    if "spans" in data["bridge"]:  # the bearings of the pier line too
        data["sensors"]["positions"][G + G:] = [L] * G
    site = scenario_from_dict(data)
    with pytest.raises(ScenarioError, match=message):
        deck_sections(site, site.axle_detection.channels(site.sensors.names))


TRUCKS = {"two": TWO, "five": FIVE}


@functools.cache
def record(trucks, duration, rate=200.0, elements=32):
    """The grillage's record of ``trucks``: (name in TRUCKS, entry time s) pairs."""
    return bearing_record([{**TRUCKS[name], "entry_time": entry} for name, entry in trucks],
                          duration, rate=rate, elements=elements)


@pytest.mark.slow  # the grillage's record and the finding's first call: 5-15 s
def test_a_truck_is_found_from_the_bearings_alone():
    """The 2-axle truck of the independent grillage (12 elements, 100 Hz, 1% noise): found
    with its direction, two axles, speed within 1% and spacing within 3%, from the bearings'
    totals alone (the site's 8-mode deck knows no vehicle)."""
    time, values, truth = record((("two", 0.3),), 2.6, rate=100.0, elements=12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found = find_in_record(scenario_from_dict(bearing_site(rate=100.0)), time, values)
    assert len(found) == 1
    vehicle = found[0]
    assert vehicle.direction == "left_to_right" and vehicle.lane is None
    assert vehicle.speed == pytest.approx(truth[0]["speed"], rel=0.01)
    assert np.diff(vehicle.axle_offsets) == pytest.approx(truth[0]["axle_spacings"], rel=0.03)


def _process(tmp_path, trucks, duration, method="smoother", **site_changes):
    from movingforce.field.process import process

    time, values, truth = record(trucks, duration)
    entries = sorted(entry for _, entry in trucks)
    truth = [{**true, "entry_time": entry} for true, entry in zip(truth, entries, strict=True)]
    site = scenario_from_dict(bearing_site(**site_changes))
    path = tmp_path / "bearings.csv"
    header = "time," + ",".join(site.sensors.names)
    np.savetxt(path, np.column_stack([time, values]), delimiter=",", header=header,
               comments="")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rows = process(site, path, method=method, progress=False)
    return rows, truth


def check(rows, truth, gross=0.03):
    """Every truck found once, with its direction (the row of its direction nearest its entry
    time), in its lane, with its axles, speed within 1% and gross within ``gross``."""
    assert len(rows) == len(truth)
    for true in truth:
        row = min((r for r in rows if r["direction"] == true["direction"]),
                  key=lambda r: abs(r["entry_time"] - true["entry_time"]))
        assert row["lane"] == true["lane"]
        assert row["axles"] == len(true["axle_weights"])
        assert row["speed"] == pytest.approx(true["speed"], rel=0.01)
        assert row["gross_weight"] == pytest.approx(true["gross_weight"], rel=gross)


@pytest.mark.slow
def test_process_finds_places_and_weighs_single_trucks_in_both_lanes(tmp_path):
    """The 2-axle truck in lane 1, then the 5-axle one in lane 2 going right to left, on one
    record of the independent grillage (32 elements, Newmark, 1% noise, gauge offsets), with
    nothing on the road: each found, in its lane, with its direction, its axles, speed within
    1% and gross within 3% (the smoother)."""
    rows, truth = _process(tmp_path, (("two", 1.0), ("five", 14.0)), 24.0)
    check(rows, truth)


@pytest.mark.slow
def test_process_finds_trucks_side_by_side(tmp_path):
    """The two trucks crossing each other at mid-span: both found (the bearings' totals of
    the two directions), each in its lane, speed within 1%, gross within 3%."""
    rows, truth = _process(tmp_path, (("two", 1.0), ("five", 1.0)), 5.0)
    check(rows, truth)


@pytest.mark.slow
def test_identify_finds_the_layout_of_a_vehicle_given_without_it_on_a_deck():
    """identify with the vehicle's lane and axle count only (no speed, entry time or
    spacings): the layout comes from the bearings' totals first, then the deck weighs it in
    its lane - gross within 3% of the grillage's static weight, speed within 1%."""
    import movingforce as mf

    time, values, truth = record((("two", 0.3),), 2.6, rate=100.0, elements=12)
    data = bearing_site(rate=100.0)
    data["vehicle"] = {"lane": "1", "axles": 2}
    scenario = scenario_from_dict(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = mf.identify(scenario, mf.Record(time, values, scenario.sensors.names, "mixed"))
    summary = result.summary()
    assert summary["gross_weight"] == pytest.approx(truth[0]["gross_weight"], rel=0.03)
    kinematics = summary["kinematics"]
    assert kinematics["axle_counts"][0]["axles"] == 2
    speed = kinematics["parameters"][0]
    assert speed["parameter"] == "speed"
    assert speed["refined"] == pytest.approx(truth[0]["speed"], rel=0.01)


def test_plan_reads_the_bearings_per_lane_and_refuses_a_decks_detection_plan():
    """plan across the deck takes the bearings' static responses: each lane is seen most by
    the bearings under the girder nearest its centre (lane 1 at 3 m: girder 2's, lane 2 at
    7 m: girder 4's); the closed-form detection plan is a beam's and is refused on a deck in
    one line."""
    from movingforce.studies.deck_planning import plan_deck
    from movingforce.studies.planning import plan_axle_detection

    data = bearing_site()
    data["vehicle"] = {"lane": "1", "speed": 20.0, "axle_offsets": [0.0, 4.5]}
    scenario = scenario_from_dict(data)
    plan = plan_deck(scenario)
    sensitivity = np.asarray(plan["sensitivity"])[:, G:]  # the bearings
    assert [plan["gauges"][G + int(np.argmax(row[:G]))] for row in sensitivity] == ["RL2",
                                                                                    "RL4"]
    with pytest.raises(ScenarioError, match="plan: the \\[axle_detection\\] plan is for a beam"):
        plan_axle_detection(scenario, [20.0], 200.0)


@pytest.mark.slow  # 2-4 s on an idle machine (its record and the finding's first call)
def test_a_truck_followed_closely_by_a_heavier_one_is_found_too():
    """Two trucks 1.6 s apart in lane 1, both on the span together: the lighter one ahead
    (2 axles, 24 m/s) holds the strongest step, but the speed around it that aligns the most
    energy is the heavier one's behind (3 axles, 21 m/s). Each is found, with its axles and
    speed within 1% (before, the detection's own step was masked with the heavier truck's and
    the lighter one lost its rear axle, then itself)."""
    from deck_traffic import TRUCKS

    pair = [{**TRUCKS[5], "entry_time": 0.5}, {**TRUCKS[6], "entry_time": 2.1}]
    time, values, truth = bearing_record(pair, 4.6, rate=100.0, elements=16)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found = find_in_record(scenario_from_dict(bearing_site(rate=100.0)), time, values)
    assert [len(v.axle_offsets) for v in found] == [2, 3]
    for vehicle, true in zip(found, truth, strict=True):
        assert vehicle.speed == pytest.approx(true["speed"], rel=0.01)
