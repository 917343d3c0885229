"""`process` on a deck with lanes: per-lane axle detectors ([[axle_sensors]] with a lane), the
lane from the response for a pair without one, windows that keep every vehicle's lane, and
the simulator's per-lane detector channels."""

import warnings

import numpy as np
import pytest

import movingforce as mf
from deck_cases import GIRDERS, L, deck_scenario
from movingforce import ScenarioError, scenario_from_dict
from movingforce.field.process import process
from movingforce.formats.recordio import write_record

# a long contact (m) makes pulses several samples wide at the tests' low sampling rates
PAIRS = [{"lane": "1", "positions": [-9.0, -6.0], "names": ["A1", "A2"], "contact_length": 0.5},
         {"lane": "2", "positions": [L + 6.0, L + 9.0], "names": ["B1", "B2"],
          "contact_length": 0.5}]
EDGES_AND_MIDDLE = (GIRDERS[0], GIRDERS[2], GIRDERS[4])


def loads(lane, speed, entry, offsets, weights, offset=0.0):
    return {"lane": lane, "speed": speed, "entry_time": entry, "axle_offsets": offsets,
            "model": "forces", "axle_weights": weights, "transverse_offset": offset}


def site_of(data):
    site = {k: v for k, v in data.items() if k != "vehicles"}
    return scenario_from_dict(site)


def test_axle_sensor_tables_per_lane_are_read_and_checked():
    """Oracle: the schema - one [axle_sensors] table is the one pair it always was; an array
    gives one pair per lane, each naming a lane of the deck once, with distinct columns; bad
    ones are refused in one line naming the key."""
    data = deck_scenario([loads("1", 20.0, 0.0, [0.0, 4.0], [6e4, 9e4])])
    one = scenario_from_dict({**data, "axle_sensors": {"positions": [-9.0, -6.0]}})
    assert one.detector_pairs == (one.axle_sensors,) and one.axle_sensors.lane is None
    two = scenario_from_dict({**data, "axle_sensors": PAIRS})
    assert [p.lane for p in two.detector_pairs] == ["1", "2"]
    assert two.axle_sensors is two.detector_pairs[0]
    assert two.with_changes(axle_sensors=None).detector_pairs == ()
    bad = {
        "is not a lane": [{**PAIRS[0], "lane": "3"}, PAIRS[1]],
        r"missing key 'axle_sensors\[1\].lane'": [PAIRS[0], {**PAIRS[1], "lane": None}],
        "has a pair already": [PAIRS[0], {**PAIRS[1], "lane": "1"}],
        "is taken by": [PAIRS[0], {**PAIRS[1], "names": ["A1", "B2"]}],
        r"'axle_sensors\[0\].min_speed' must be below": [{**PAIRS[0], "min_speed": 60.0},
                                                         PAIRS[1]],
    }
    for message, pairs in bad.items():
        pairs = [{k: v for k, v in p.items() if v is not None} for p in pairs]
        with pytest.raises(ScenarioError, match=message):
            scenario_from_dict({**data, "axle_sensors": pairs})
    beam = {"bridge": {"span": 20.0, "flexural_rigidity": 1e10, "mass_per_length": 1e4},
            "sensors": {"positions": [10.0]}, "axle_sensors": {**PAIRS[0]}}
    with pytest.raises(ScenarioError, match="'axle_sensors.lane' is for a deck"):
        scenario_from_dict(beam)


def test_simulated_detectors_of_a_lane_see_its_vehicles_only():
    """Oracle: the strips of a lane lie across that lane - each pair's channels pulse once per
    axle of its lane's vehicles (counted above half the lightest pulse), not for the others."""
    from scipy.signal import find_peaks

    trucks = [loads("1", 20.0, 0.5, [0.0, 4.0], [6e4, 9e4]),
              loads("2", 18.0, 0.7, [0.0, 3.5, 4.8], [6e4, 8e4, 8e4])]
    data = deck_scenario(trucks, rate=200.0, modes=4, duration=3.0)
    data["axle_sensors"] = PAIRS
    sim = mf.simulate(scenario_from_dict(data))
    assert sim.record.axle_names == ("A1", "A2", "B1", "B2")
    counts = []
    for column in range(4):
        signal = sim.record.axle_signals[:, column]
        peaks, _ = find_peaks(signal - np.median(signal), height=0.5 * 1e-4 * 6e4)
        counts.append(peaks.size)
    assert counts == [2, 2, 3, 3]


@pytest.fixture(scope="module")
def two_lane_record(tmp_path_factory):
    """A short two-lane record of the package's simulator with 12 modes and a 40-element
    mesh (the site keeps 8 modes on its default mesh): a 2-axle and a 3-axle truck side by
    side crossing at mid-span, then a 4-axle one 0.4 m off its lane centre; offsets and 1%
    noise on the gauges under the edge and middle girders, one pair of detectors per lane."""
    trucks = [loads("1", 20.0, 1.0, [0.0, 4.5], [60000.0, 100000.0], 0.3),
              loads("2", 18.0, 1.2, [0.0, 3.8, 5.1], [70000.0, 90000.0, 90000.0]),
              loads("1", 22.0, 6.0, [0.0, 3.6, 4.9, 10.9], [62000.0, 85000.0, 85000.0,
                                                            72000.0], -0.4)]
    data = deck_scenario(trucks, gauges=EDGES_AND_MIDDLE, rate=100.0, modes=12, elements=40,
                         duration=10.0, noise=1.0)
    data["axle_sensors"] = PAIRS
    path = tmp_path_factory.mktemp("deck") / "two_lanes.csv"
    sim = mf.simulate(scenario_from_dict(data))
    values = sim.record.values + np.array([4e-6, -6e-6, 2e-6])  # the gauges' zero offsets
    from dataclasses import replace

    write_record(path, replace(sim.record, values=values))
    site = dict(data)
    site["bridge"] = {**data["bridge"], "modes": 8,
                      "deck": {k: v for k, v in data["bridge"]["deck"].items()
                               if k != "elements"}}
    return site_of(site), path, trucks


def test_process_weighs_each_truck_in_its_lane_with_its_offset(two_lane_record):
    """Oracle: the record's trucks - per-lane detectors give every truck its lane and its
    lane's direction, the pair side by side is weighed jointly, the transverse offsets come
    out within 0.1 m of the truth, within 2 of their standard errors (which count the slab's
    uncertainty: up to about 5 cm side by side, under 1 cm for the lone truck), and every
    gross weight within 3% (static, a model of fewer modes on a coarser mesh than the
    record's)."""
    site, path, trucks = two_lane_record
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rows = process(site, path, method="static", progress=False)
    assert [r["lane"] for r in rows] == ["1", "2", "1"]
    assert [r["direction"] for r in rows] == ["left_to_right", "right_to_left",
                                              "left_to_right"]
    for row, truck in zip(rows, trucks, strict=True):
        assert row["axles"] == len(truck["axle_offsets"])
        assert row["gross_weight"] == pytest.approx(sum(truck["axle_weights"]), rel=0.03)
        assert row["transverse_offset"] == pytest.approx(truck["transverse_offset"], abs=0.1)
        assert 0 < row["transverse_offset_std"] < 0.1
        error = abs(row["transverse_offset"] - truck["transverse_offset"])
        assert error <= 2 * row["transverse_offset_std"]
    assert "identified with the other vehicles on the span" in rows[0]["quality"]


def test_one_pair_across_the_road_leaves_the_lane_to_the_response(tmp_path):
    """Oracle: the transverse distribution - with two lanes running the same way and one pair
    of detectors across both, the truck near the far edge is put in lane 2 and the one near
    the near edge in lane 1 (the smallest constant-load misfit), each weighed within 3%."""
    lanes = [{"name": "1", "centre": 2.5, "direction": "left_to_right"},
             {"name": "2", "centre": 8.5, "direction": "left_to_right"}]
    trucks = [loads("2", 20.0, 1.0, [0.0, 4.5], [60000.0, 100000.0]),
              loads("1", 22.0, 4.5, [0.0, 3.8, 5.1], [70000.0, 90000.0, 90000.0])]
    data = deck_scenario(trucks, gauges=EDGES_AND_MIDDLE, rate=100.0, modes=12, elements=40,
                         duration=8.0, noise=1.0)
    data["lanes"] = lanes
    data["axle_sensors"] = {"positions": [-9.0, -6.0], "contact_length": 0.5}
    path = tmp_path / "one_pair.csv"
    write_record(path, mf.simulate(scenario_from_dict(data)).record)
    data["bridge"]["modes"] = 8
    data["bridge"]["deck"].pop("elements")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rows = process(site_of(data), path, method="static", progress=False)
    assert [r["lane"] for r in rows] == ["2", "1"]
    for row, truck in zip(rows, trucks, strict=True):
        assert row["gross_weight"] == pytest.approx(sum(truck["axle_weights"]), rel=0.03)
        assert abs(row["transverse_offset"]) < 0.15


def test_a_lane_pair_that_sees_a_vehicle_drive_against_its_lane_reports_it(tmp_path):
    """Oracle: the lane's direction - the detectors of lane 1 (left to right) hit in the
    order of a vehicle right to left (swapped cables): reported, not weighed in a lane it
    cannot have driven."""
    trucks = [loads("1", 20.0, 1.0, [0.0, 4.5], [60000.0, 100000.0])]
    data = deck_scenario(trucks, gauges=EDGES_AND_MIDDLE, rate=100.0, modes=6, duration=4.0)
    data["axle_sensors"] = [{**PAIRS[0], "names": ["A2", "A1"]}, PAIRS[1]]
    path = tmp_path / "swapped.csv"
    write_record(path, mf.simulate(scenario_from_dict(data)).record)
    data["axle_sensors"] = PAIRS
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        (row,) = process(site_of(data), path, method="static", progress=False)
    assert row["lane"] == "1" and row["direction"] == "right_to_left"
    assert "which runs left_to_right" in row["quality"] and np.isnan(row["gross_weight"])


def test_windowed_identification_on_a_deck_keeps_every_vehicles_lane():
    """Oracle: the scenario's trucks - identify in windows (two crossings far apart, and a
    pair side by side in the second) weighs each in its lane: the same weights as at once."""
    trucks = [loads("1", 20.0, 0.2, [0.0, 4.5], [60000.0, 100000.0]),
              loads("1", 20.0, 5.0, [0.0, 4.0], [50000.0, 80000.0], 0.4),
              loads("2", 18.0, 5.1, [0.0, 3.8, 5.1], [70000.0, 90000.0, 90000.0])]
    scenario = scenario_from_dict(deck_scenario(trucks, rate=100.0, modes=6, duration=7.0))
    record = mf.simulate(scenario).record
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        windowed = mf.identify(scenario, record, method="static", windowed=True)
        whole = mf.identify(scenario, record, method="static", windowed=False)
    assert len(windowed.details["windows"]) == 2
    assert [w["vehicles"] for w in windowed.details["windows"]] == [[1], [2, 3]]
    truth = np.concatenate([t["axle_weights"] for t in trucks])
    np.testing.assert_allclose(windowed.axle_weights, truth, rtol=0.01)
    np.testing.assert_allclose(windowed.axle_weights, whole.axle_weights, rtol=0.01)
    assert [v["lane"] for v in windowed.details["vehicles"]] == ["1", "1", "2"]


@pytest.mark.slow
def test_process_on_a_record_of_the_independent_grillage(tmp_path):
    """Oracle: the independent grillage (tests/reference_grillage.py, Newmark on the physical
    DOFs) - a sprung 2-axle truck alone, then a 3-axle sprung truck and a 5-axle one side by
    side crossing at mid-span, 0.2-0.4 m off their lane centres, gauge offsets, drift and 1%
    noise, per-lane detectors: the package's modal deck (8 modes, its default mesh) puts each
    in its lane within 0.1 m of its offset, the error within 2 of its standard error (under
    0.1 m), and weighs each within 3% (static and the smoother)."""
    from deck_traffic import DETECTORS, TRUCKS, traffic_record

    time, strains, signals, truth = traffic_record(TRUCKS[:3], duration=18.0)
    data = deck_scenario([], gauges=GIRDERS)
    data.pop("vehicles")
    data["axle_sensors"] = [dict(pair) for pair in DETECTORS]
    site = scenario_from_dict(data)
    path = tmp_path / "grillage.csv"
    write_record(path, mf.Record(time, strains, site.sensors.names, "strain",
                                 axle_signals=signals,
                                 axle_names=("A1", "A2", "B1", "B2")))
    for method in ("static", "smoother"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rows = process(site, path, method=method, progress=False)
        assert [r["lane"] for r in rows] == [t["lane"] for t in truth]
        for row, true in zip(rows, truth, strict=True):
            assert row["gross_weight"] == pytest.approx(true["gross_weight"], rel=0.03), method
            assert row["transverse_offset"] == pytest.approx(true["transverse_offset"],
                                                             abs=0.1)
            error = abs(row["transverse_offset"] - true["transverse_offset"])
            assert error <= 2 * row["transverse_offset_std"] < 0.1
