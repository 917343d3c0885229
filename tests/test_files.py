"""Files (files.py): scenario TOML, record and force CSVs, and the errors on bad ones."""

import numpy as np
import pytest

from movingforce.errors import RecordError, ScenarioError
from movingforce.formats.files import read_forces, read_record, write_forces, write_record
from movingforce.scenario import scenario_from_dict
from movingforce.scenario_files import example_text, load_scenario
from movingforce.simulate import simulate
from scenarios import stations, table1, table1_dict


def test_example_scenario_loads_from_file(tmp_path):
    """Oracle: the paper's Table 1 - a 27.4 m span, axles 0 and 4 m, seven gauges S1-S7."""
    path = tmp_path / "s.toml"
    path.write_text(example_text("table1"))
    scenario = load_scenario(path)
    assert scenario.bridge.span == 27.4
    assert scenario.vehicle.layout.axle_offsets == (0.0, 4.0)
    assert scenario.sensors.names == tuple(f"S{i}" for i in range(1, 8))


def test_record_and_forces_round_trip(tmp_path):
    """Oracle: the written data itself - record and forces read back equal within 1e-9, with
    empty cells (NaN) exactly where an axle is off the span."""
    scenario = table1(record={"noise_percent": 1.0})
    sim = simulate(scenario)
    write_record(tmp_path / "r.csv", sim.record)
    record = read_record(tmp_path / "r.csv", scenario)
    assert np.allclose(record.time, sim.time, rtol=0, atol=1e-9)
    assert np.allclose(record.values, sim.record.values, rtol=1e-9)
    write_forces(tmp_path / "f.csv", sim.time, sim.forces_on_span)
    time, forces = read_forces(tmp_path / "f.csv")
    assert np.array_equal(np.isnan(forces), ~sim.on_span)
    assert np.allclose(forces[sim.on_span], sim.forces[sim.on_span], rtol=1e-9)
    header = (tmp_path / "f.csv").read_text().splitlines()[0]
    assert header == "time,axle_1,axle_2"
    # the second axle is off the span at t = 0: an empty cell
    assert (tmp_path / "f.csv").read_text().splitlines()[1].endswith(",")


def test_record_columns_are_matched_by_name(tmp_path):
    """Oracle: the column names - columns written S7 ... S1 plus an extra are read back in the
    scenario's order S1 ... S7 (values 1 ... 7), the extra ignored."""
    scenario = table1()
    path = tmp_path / "r.csv"
    rows = ["time,S7,S6,S5,S4,S3,S2,S1,extra"] + [
        f"{t / 1000},{','.join(str(7 - i + t) for i in range(7))},9" for t in range(3)
    ]
    path.write_text("\n".join(rows) + "\n")
    record = read_record(path, scenario)
    assert record.values[0].tolist() == [1, 2, 3, 4, 5, 6, 7]


@pytest.mark.parametrize(
    "section, changes, message",
    [
        ("bridge", {"span": -3.0}, "span"),
        ("bridge", {"span": "long"}, "bridge.span' must be a number"),
        ("bridge", {"spam": 1}, "unknown key 'bridge.spam'"),
        ("bridge", {"modes": 2.5}, "bridge.modes' must be an integer"),
        ("sensors", {"positions": [3.0, 30.0]}, "outside the span"),
        ("sensors", {"positions": [3.0, 3.0], "names": ["a", "a"]}, "must be unique"),
        ("sensors", {"quantity": "temperature"}, "sensors.quantity"),
        ("sensors", {"names": ["a"]}, "names"),
        ("vehicle", {"axle_offsets": [0.0, 4.0, 2.0]}, "strictly increasing"),
        ("vehicle", {"axle_offsets": [1.0, 4.0]}, r"axle_offsets\[0\]"),
        ("vehicle", {"speed": -20.0}, "speed"),
        ("vehicle", {"model": "truck"}, "vehicle.model"),
        ("vehicle", {"axle_weights": [1.0, 2.0]}, "is for model"),
        ("vehicle", {"axle_stiffness": [1.0, 2.0, 3.0]}, "one per axle"),
        ("vehicle", {"convective_velocity": 1}, "true or false"),
        ("road", {"profile": "Z"}, "road.profile"),
        ("record", {"sampling_rate": 0}, "record.sampling_rate' must be positive"),
        ("record", {"noise_percent": -1.0}, "noise_percent"),
        ("simulation", {"beta": 0.1}, "unconditionally stable"),
    ],
)
def test_invalid_scenarios_name_the_key(section, changes, message):
    """Oracle: the scenario contract - each bad value is refused with its key named."""
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(table1_dict(**{section: changes}))


def test_missing_sections_and_keys():
    """Oracle: the scenario contract - a missing section or required key is named (a
    scenario without vehicles is a weigh-in-motion site: what needs a crossing names the
    vehicle)."""
    data = table1_dict()
    del data["vehicle"]
    with pytest.raises(ScenarioError, match=r"no vehicle is described.*\[vehicle\]"):
        scenario_from_dict(data).crossing_end()
    data = table1_dict()
    del data["bridge"]["span"]
    with pytest.raises(ScenarioError, match="missing key 'bridge.span'"):
        scenario_from_dict(data)
    data = table1_dict()
    del data["vehicle"]["mass"]
    with pytest.raises(ScenarioError, match="vehicle.mass"):
        scenario_from_dict(data)


def test_bad_toml_and_missing_file(tmp_path):
    """Oracle: the file contract - invalid TOML and an unreadable file are named as such."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[bridge\nspan = 1")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "nope.toml")


def _write(path, header, rows):
    """Write a CSV of ``header`` and ``rows`` to ``path``."""
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize(
    "header, rows, message",
    [
        ("time,S1,S2", ["0,1,2"], "no column 'S3'"),
        ("t,S1,S2,S3,S4,S5,S6,S7", ["0,1,2,3,4,5,6,7"], "first column must be 'time'"),
        ("time,S1,S2,S3,S4,S5,S6,S7", ["0,1,2,3,4,5,6,7", "0.001,1,2,,4,5,6,7"], "empty"),
        ("time,S1,S2,S3,S4,S5,S6,S7", ["0,1,2,3,4,5,6,7", "0.001,1,2,x,4,5,6,7"], "non-numeric"),
        ("time,S1,S2,S3,S4,S5,S6,S7",
         ["0,1,2,3,4,5,6,7", "0.001,1,2,3,4,5,6,7", "0.001,1,2,3,4,5,6,7"], "must increase"),
        ("time,S1,S2,S3,S4,S5,S6,S7", ["0,1,2,3,4,5,6,7", "0.001,1,2,3"], "values"),
        ("time,S1,S2,S3,S4,S5,S6,S7", [], "no samples"),
    ],
)
def test_invalid_records_are_rejected(tmp_path, header, rows, message):
    """Oracle: the record contract - each malformed CSV is refused naming the problem."""
    path = _write(tmp_path / "r.csv", header, rows)
    with pytest.raises(RecordError, match=message):
        read_record(path, table1())


def test_table1_example_has_the_papers_stations(table1_scenario):
    """Oracle: the paper's Table 1 - seven stations at L/8 ... 7L/8 of the 27.4 m span."""
    assert table1_scenario.sensors.positions == pytest.approx(stations(27.4))
