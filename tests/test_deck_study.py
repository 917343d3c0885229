"""``study`` on a deck (studies/grids.py): grid keys reach the deck's vehicle and gauges, the
conveniences keep each gauge on its girder line, and what cannot make sense is refused."""

import csv
import tomllib

import numpy as np
import pytest

from deck_cases import GIRDERS, L, deck_scenario
from movingforce.cli import main
from movingforce.errors import ScenarioError
from movingforce.field.calibration import toml_text
from movingforce.scenario_files import example_text
from movingforce.simulate import simulate
from movingforce.studies.grids import Study, build_scenario, run_study

VEHICLE = {"lane": "1", "speed": 20.0, "axle_offsets": [0.0, 5.0], "model": "forces",
           "axle_weights": [50e3, 80e3]}


def base(gauges=(0.5, 5.5, 10.5), **record):
    data = deck_scenario([dict(VEHICLE)], rate=100.0, modes=4, elements=8, gauges=gauges)
    data["record"].update(record)
    return data


def test_sensors_count_on_a_deck_puts_the_stations_on_every_girder_line_of_the_base():
    """Oracle: the layout by hand - c stations at L/(c+1) ... cL/(c+1) on each distinct
    transverse position of the base's gauges, each line keeping its per-gauge values; a span
    change keeps the gauges' fractions along and their lines across."""
    data = base(gauges=(0.5, 0.5, 5.5))
    data["sensors"].update(positions=[5.0, 20.0, 12.5], neutral_axis_distance=[0.7, 0.7, 0.9])
    scenario = build_scenario(data, {"sensors.count": 2})
    stations = [L / 3, 2 * L / 3]
    np.testing.assert_allclose(scenario.sensors.positions, stations * 2)
    assert scenario.bridge.transverse_positions == (0.5, 0.5, 5.5, 5.5)
    np.testing.assert_allclose(scenario.sensors.neutral_axis_distances, [0.7, 0.7, 0.9, 0.9])
    longer = build_scenario(data, {"bridge.span": 2 * L})
    np.testing.assert_allclose(longer.sensors.positions, [10.0, 40.0, 25.0])
    assert longer.bridge.transverse_positions == (0.5, 0.5, 5.5)
    moved = build_scenario(base(), {"sensors.count": 1,
                                    "sensors.transverse_positions": [3.0, 8.0]})
    assert moved.bridge.transverse_positions == (3.0, 8.0)
    data["sensors"]["neutral_axis_distance"] = [0.7, 0.8, 0.9]
    with pytest.raises(ScenarioError, match="'sensors.neutral_axis_distance' differs between "
                                            "the base's gauges on the girder line at y = 0.5"):
        build_scenario(data, {"sensors.count": 2})


def test_vehicle_keys_reach_the_one_vehicle_and_the_senseless_is_refused_in_one_line():
    """``vehicle.*`` changes the base's one [[vehicles]] table: its wheel lines move with
    ``transverse_offset``, its lane with ``lane`` (taking the lane's direction), its axles
    with ``axle_spacings``; a base of two vehicles, a lane the deck has not, a lane on a beam
    and sensors.count without lines are refused."""
    shifted = build_scenario(base(), {"vehicle.transverse_offset": 0.5})
    np.testing.assert_allclose(shifted.vehicles[0].wheel_lines, [3.5 - 0.9, 3.5 + 0.9])
    other = build_scenario(base(), {"vehicle.lane": "2"})
    np.testing.assert_allclose(other.vehicles[0].wheel_lines, [7.0 - 0.9, 7.0 + 0.9])
    spaced = build_scenario(base(), {"vehicle.axle_spacings": [4.0]})
    assert spaced.vehicles[0].layout.axle_offsets == (0.0, 4.0)
    beam = tomllib.loads(example_text("table1"))
    with pytest.raises(ScenarioError, match="'vehicle.lane' is for a deck"):
        build_scenario(beam, {"vehicle.lane": "1"})
    two = deck_scenario([dict(VEHICLE), {**VEHICLE, "lane": "2"}])
    with pytest.raises(ScenarioError, match="'vehicle.speed' on a base scenario of 2 "
                                            r"\[\[vehicles\]\] does not say whose"):
        build_scenario(two, {"vehicle.speed": 10.0})
    with pytest.raises(ScenarioError, match="lane"):
        build_scenario(base(), {"vehicle.lane": "3"})
    bare = base()
    bare["sensors"].pop("transverse_positions")
    with pytest.raises(ScenarioError, match="'sensors.count' on a deck puts the gauges"):
        build_scenario(bare, {"sensors.count": 3})


def test_a_study_on_a_deck_weighs_the_vehicle_where_each_point_puts_it():
    """A study over the transverse offset and the noise: every row scores ok, noise-free
    points within 1% (the record's own model: plumbing, no accuracy claim), 2% noise costs
    more than none; the offset reaches the simulation - moved 0.9 m towards the edge girder
    (y = 0.5 m) the vehicle strains it more, as the deck's statics say."""
    study = Study(base=base(), grid={"vehicle.transverse_offset": [0.0, -0.9],
                                     "record.noise_percent": [0.0, 2.0]})
    rows = run_study(study, workers=1, progress=False)
    assert len(rows) == 4 and all(row["status"] == "ok" for row in rows)
    error = {(r["vehicle.transverse_offset"], r["record.noise_percent"]):
             max(r["well_posed_error_1"], r["well_posed_error_2"]) for r in rows}
    for offset in (0.0, -0.9):
        assert error[(offset, 0.0)] < 1.0 and error[(offset, 2.0)] > error[(offset, 0.0)]
    peaks = [np.abs(simulate(build_scenario(study.base, {"vehicle.transverse_offset": o}))
                    .responses[:, 0]).max() for o in (0.0, -0.9)]
    assert peaks[1] > 1.05 * peaks[0]


def test_cli_study_on_a_deck_writes_a_row_per_lane(tmp_path):
    """`movingforce study` with a deck as its inline base scenario, the vehicle in each lane."""
    study = tmp_path / "study.toml"
    study.write_text('[grid]\n"vehicle.lane" = ["1", "2"]\n\n'
                     + toml_text({"scenario": base(gauges=GIRDERS)}))
    with pytest.raises(SystemExit) as exit_info:
        main(["study", str(study), "-o", str(tmp_path / "runs.csv"), "--workers", "1"])
    assert exit_info.value.code == 0
    with open(tmp_path / "runs.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["vehicle.lane"] for row in rows] == ["1", "2"]
    assert all(row["status"] == "ok" and float(row["well_posed_error_2"]) < 1.0
               for row in rows)
