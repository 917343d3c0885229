"""The scenario schema: every rule kind names the full path of the bad key, in one line.

The oracle of most tests is the rule itself as the issue states it (message form
``scenario: '<path>' <rule>, got <plain value>``) and the documented defaults of the
dataclasses; no expected value is copied from the code's output.
"""

from __future__ import annotations

import doctest
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from conftest import table1_dict
from movingforce import schema
from movingforce.errors import ScenarioError
from movingforce.model.road import Road
from movingforce.scenario import (
    MAX_MODES,
    MAX_STEPS,
    SCENARIO,
    AxleSensors,
    RecordSettings,
    SimulationSettings,
    scenario_from_dict,
)
from movingforce.scenario_files import example_text, load_scenario
from movingforce.studies.grids import study_from_dict


def fleet() -> dict:
    """A valid scenario with every section: [[vehicles]] of a rigid and a forced vehicle, the
    second with three [[vehicles.harmonics]], and axle detectors on the approach."""
    data = table1_dict()
    rigid = data.pop("vehicle")
    forced = {"speed": 15.0, "axle_offsets": [0.0, 3.0, 4.2], "entry_time": 0.3,
              "model": "forces", "axle_weights": [50e3, 60e3, 60e3],
              "harmonics": [{"amplitude": 2e3, "frequency": f, "phase": [0.0, 0.5, 1.0]}
                            for f in (1.5, 3.0, 12.0)]}
    data["vehicles"] = [rigid, forced]
    data["simulation"] = {"beta": 0.25, "gamma": 0.5}
    data["axle_sensors"] = {"positions": [-12.0, -8.0]}
    return data


def error_of(data) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    message = str(info.value)
    assert "\n" not in message and message.startswith("scenario: ")
    return message


def tables(data: dict, path: str = ""):
    """Every (path, table) of a document, arrays of tables element by element."""
    yield path, data
    for name, value in data.items():
        where = f"{path}.{name}" if path else name
        if isinstance(value, dict):
            yield from tables(value, where)
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for i, item in enumerate(value):
                yield from tables(item, f"{where}[{i}]")


def test_the_fleet_is_valid():
    """Oracle: the fixture is valid by construction (every value inside its documented range),
    so the failures below are caused by the one change each test makes."""
    scenario = scenario_from_dict(fleet())
    assert len(scenario.vehicles) == 2 and len(scenario.vehicles[1].model.harmonics) == 3


def test_unknown_key_names_its_full_path():
    """Oracle: the issue - an unknown key is reported with its path and the allowed keys."""
    data = fleet()
    data["vehicles"][1]["spead"] = 3.0
    assert error_of(data).startswith("scenario: unknown key 'vehicles[1].spead' (allowed: ")
    data = fleet()
    data["vehicles"][1]["harmonics"][2]["colour"] = "red"
    assert "unknown key 'vehicles[1].harmonics[2].colour'" in error_of(data)
    data = fleet()
    data["wind"] = {}
    assert "unknown key 'wind'" in error_of(data)


def test_missing_key_names_its_full_path():
    """Oracle: the README's required keys (axle_offsets beside a speed; per harmonic amplitude and
    frequency; axle_weights for model = "forces"). A speed is not required: without it the
    kinematics are unknown (tests/test_find_kinematics.py)."""
    data = fleet()
    del data["vehicles"][1]["axle_offsets"]
    # without offsets the layout is found from the record (issue "Nothing on the road"),
    # never beside a given speed
    assert error_of(data).startswith(
        "scenario: 'vehicles[1].speed' needs 'vehicles[1].axle_offsets'")
    data = fleet()
    del data["vehicles"][1]["harmonics"][1]["frequency"]
    assert error_of(data) == "scenario: missing key 'vehicles[1].harmonics[1].frequency'"
    data = fleet()
    del data["vehicles"][1]["axle_weights"]
    assert error_of(data) == ("scenario: missing key 'vehicles[1].axle_weights' "
                              "(model = \"forces\")")


@pytest.mark.parametrize(
    "where, value, message",
    [
        (("bridge", "span"), "long", "'bridge.span' must be a number, got 'long'"),
        (("bridge", "modes"), 2.5, "'bridge.modes' must be an integer, got 2.5"),
        (("bridge", "modes"), True, "'bridge.modes' must be an integer, got true"),
        (("vehicles", 0, "convective_velocity"), 1,
         "'vehicles[0].convective_velocity' must be true or false, got 1"),
        (("vehicles", 1, "model"), 3, "'vehicles[1].model' must be a string, got 3"),
        (("sensors", "positions"), [3.0, "x"], "'sensors.positions[1]' must be a number, got 'x'"),
        (("sensors", "names"), ["a", ""], "'sensors.names[1]' must be a non-empty string, got ''"),
        (("bridge",), 3, "'bridge' must be a table, got 3"),
        (("vehicles", 1, "harmonics"), {"amplitude": 1.0},
         "'vehicles[1].harmonics' must be an array of tables, got {amplitude = 1.0}"),
        (("vehicles", 1, "harmonics", 0), 5, "'vehicles[1].harmonics[0]' must be a table, got 5"),
    ],
)
def test_wrong_types_are_named(where, value, message):
    """Oracle: the README's type of each key (number, integer, boolean, string, list, table,
    array of tables); booleans are not numbers and floats are not integers."""
    data = fleet()
    target = data
    for step in where[:-1]:
        target = target[step]
    target[where[-1]] = value
    assert error_of(data) == f"scenario: {message}"


@pytest.mark.parametrize(
    "where, value, message",
    [
        (("vehicles", 1, "speed"), -3.0, "'vehicles[1].speed' must be positive, got -3.0"),
        (("bridge", "damping_ratio"), 1.0, "'bridge.damping_ratio' must be in [0, 1), got 1.0"),
        (("vehicles", 0, "axle_damping"), [-1.0, 5.0],
         "'vehicles[0].axle_damping[0]' must be >= 0, got -1.0"),
        (("sensors", "positions"), [3.0, 6.0, 9.0, 30.0],
         "'sensors.positions[3]' = 30.0 m is outside the span (0, 27.4) m"),
        (("vehicles", 1, "axle_offsets"), [0.0, 3.0, 2.0],
         "'vehicles[1].axle_offsets' must be strictly increasing, got [0.0, 3.0, 2.0]"),
        (("vehicles", 1, "axle_offsets"), [0.5, 3.0, 4.0],
         "'vehicles[1].axle_offsets[0]' must be 0 (the first axle), got 0.5"),
        (("vehicles", 1, "axle_weights"), [1.0, 2.0],
         "'vehicles[1].axle_weights' must be one value or one per axle (3), got [1.0, 2.0]"),
    ],
)
def test_values_out_of_range_are_named(where, value, message):
    """Oracle: the documented ranges (speed > 0, 0 <= zeta < 1, damping >= 0, sensors inside
    (0, L), offsets from 0 strictly increasing, one weight per axle)."""
    data = fleet()
    target = data
    for step in where[:-1]:
        target = target[step]
    target[where[-1]] = value
    assert error_of(data) == f"scenario: {message}"


def test_choices_are_listed():
    """Oracle: the README's choices of vehicles.model, road.profile and sensor quantities."""
    data = fleet()
    data["vehicles"][0]["model"] = "truck"
    assert error_of(data) == ("scenario: 'vehicles[0].model' must be one of rigid, "
                              "articulated, forces, got 'truck'")
    data = fleet()
    data["road"]["profile"] = "Z"
    assert error_of(data) == ("scenario: 'road.profile' must be one of smooth, A, B, C, D, E, "
                              "got 'Z'")
    data = fleet()
    del data["sensors"]["quantity"]
    data["sensors"]["quantities"] = ["velocity", "velocity", "temperature"] + ["velocity"] * 4
    assert "'sensors.quantities[2]' must be one of displacement," in error_of(data)


def test_nested_arrays_of_tables_name_both_indices():
    """Oracle: the issue's example path ``vehicles[0].harmonics[2].frequency``; a harmonic gives
    one amplitude or one per axle of ITS vehicle (the length comes from the enclosing table)."""
    data = fleet()
    data["vehicles"].reverse()
    data["vehicles"][0]["harmonics"][2]["frequency"] = -1.0
    assert error_of(data) == ("scenario: 'vehicles[0].harmonics[2].frequency' must be >= 0, "
                              "got -1.0")
    data = fleet()
    data["vehicles"][1]["harmonics"][1]["amplitude"] = [1.0, 2.0]
    assert error_of(data) == ("scenario: 'vehicles[1].harmonics[1].amplitude' must be one value "
                              "or one per axle (3), got [1.0, 2.0]")


def test_model_errors_from_the_dataclasses_get_the_path():
    """Oracle: the issue - the dataclasses' fixed prefixes ("vehicle.", "bridge.") are replaced
    by the path of the vehicle; the rules are those of vehicles.py and bridge.py (centre of mass
    between the axles, two axles for the rigid model, zeta_1 = C / (2 mu omega_1) < 1)."""
    data = fleet()
    data["vehicles"][0]["centre_of_mass"] = 5.0
    assert error_of(data).startswith(
        "scenario: 'vehicles[0].centre_of_mass' must lie between the first and last axle")
    data = fleet()
    data["vehicles"][0]["axle_offsets"] = [0.0]
    assert error_of(data).startswith("scenario: vehicles[0]: the rigid model needs at least two")
    data = fleet()
    del data["bridge"]["damping_ratio"]
    data["bridge"]["damping_coefficient"] = 1e7  # 2 mu omega_1 = 2 * 6067 * 27.5 = 3.3e5
    assert error_of(data).startswith("scenario: 'bridge.damping_coefficient' makes mode 1 "
                                     "critically damped")


def test_exclusive_and_model_gated_keys():
    """Oracle: the README - quantity or quantities; [vehicle] or [[vehicles]]; rigid-model keys
    only with model = "rigid", force keys only with model = "forces"."""
    data = fleet()
    data["sensors"]["quantities"] = ["velocity"] * 7
    assert error_of(data) == "scenario: give 'sensors.quantity' or 'sensors.quantities', not both"
    data = fleet()
    data["vehicle"] = data["vehicles"][0]
    assert error_of(data) == "scenario: give [vehicle] or [[vehicles]], not both"
    data = fleet()
    data["vehicles"][0]["axle_weights"] = [1.0, 2.0]
    assert error_of(data) == "scenario: 'vehicles[0].axle_weights' is for model = \"forces\""
    data = fleet()
    del data["vehicles"][0]["model"]
    assert error_of(data) == "scenario: 'vehicles[0].mass' needs 'vehicles[0].model' = \"rigid\""


def numpyfied(value):
    """The same document with numpy scalars for numbers and numpy arrays for lists of them."""
    if isinstance(value, dict):
        return {k: numpyfied(v) for k, v in value.items()}
    if isinstance(value, list):
        if value and all(isinstance(v, float | int) and not isinstance(v, bool) for v in value):
            return np.array(value)
        return [numpyfied(v) for v in value]
    if isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        return np.int64(value)
    if isinstance(value, float):
        return np.float64(value)
    return value


def test_numpy_scalars_and_arrays_are_accepted():
    """Oracle: the scenario built from the same document in plain Python values (the API builds
    scenarios from dicts made with numpy); the values come out as Python floats and ints."""
    plain = scenario_from_dict(fleet())
    data = numpyfied(fleet())
    assert isinstance(data["vehicles"][1]["axle_offsets"], np.ndarray)
    assert isinstance(data["bridge"]["modes"], np.int64)
    from_numpy = scenario_from_dict(data)
    assert from_numpy == plain
    assert type(from_numpy.bridge.span) is float and type(from_numpy.bridge.modes) is int
    assert type(from_numpy.record.seed) is int
    assert all(type(x) is float for x in from_numpy.sensors.positions)


@pytest.mark.parametrize(
    "where, value, shown",
    [
        (("vehicles", 1, "speed"), np.float64(-3.0), "got -3.0"),
        (("vehicles", 1, "axle_offsets"), np.array([1.0, 4.0, 5.0]), "got 1.0"),
        (("sensors", "positions"), np.array([3.0, 30.0]), "= 30.0 m"),
        (("bridge", "modes"), np.int64(0), "got 0"),
        (("road", "seed"), np.int64(-1), "got -1"),
        (("vehicles", 0, "convective_velocity"), np.float32(1.0), "got 1.0"),
    ],
)
def test_messages_show_plain_numbers(where, value, shown):
    """Oracle: the issue - messages never show numpy reprs such as ``np.float64(1.0)``."""
    data = fleet()
    target = data
    for step in where[:-1]:
        target = target[step]
    target[where[-1]] = value
    message = error_of(data)
    assert shown in message and "np." not in message and "float64" not in message


@pytest.mark.parametrize(
    "changes, named",
    [
        ({"bridge": {"modes": 2**62}}, "'bridge.modes' must be in [1, 200]"),
        ({"bridge": {"modes": 1000}}, "'bridge.modes' must be in [1, 200]"),
        ({"bridge": {"flexural_rigidity": 1e300}}, "'bridge.flexural_rigidity'"),
        ({"bridge": {"flexural_rigidity": 1e308, "mass_per_length": 1e-308}},
         "is not a finite number"),
        ({"simulation": {"time_step": float("nan")}}, "'simulation.time_step' must be a finite"),
        ({"simulation": {"time_step": 1e-12}}, "'simulation.time_step' must be >= 1e-07"),
        ({"simulation": {"time_step": 1e-7}, "record": {"duration": 1e4}},
         "about 1e+11 time steps"),
        ({"record": {"sampling_rate": 1e300}}, "'record.sampling_rate'"),
        ({"vehicle": {"speed": 1e-300}}, "until the last axle leaves the span"),
        ({"record": {"seed": -1}}, "'record.seed' must be >= 0, got -1"),
        ({"road": {"seed": -1}}, "'road.seed' must be >= 0, got -1"),
    ],
)
def test_hostile_values_are_refused_up_front(changes, named):
    """Oracle: the issue's limits - at most MAX_MODES = 200 modes; frequencies finite; a step of
    at least 1e-7 s and at most MAX_STEPS = 1e10 steps (1e4 s / 1e-7 s = 1e11 steps); seeds >= 0
    (numpy's default_rng refuses negative seeds). EI = 1e300 gives omega_3 = (3 pi / 27.4)^2
    sqrt(1e300 / 6067) = 1.5e147 rad/s, a default step of 0.1 / omega_3 = 7e-149 s."""
    message = error_of(table1_dict(**changes))
    assert named in message


def test_the_documented_limits_are_reachable():
    """Oracle: MAX_MODES = 200 is allowed (Table 1 bridge: omega_200 = 40000 omega_1 =
    1.1e6 rad/s, default step 0.1 / omega_200 = 9e-8 s, 1.57 s / 9e-8 s = 1.7e7 steps < 1e10),
    and so is the shortest step 1e-7 s for the 1.57 s crossing (1.6e7 steps)."""
    assert MAX_MODES == 200 and MAX_STEPS == 1e10
    assert scenario_from_dict(table1_dict(bridge={"modes": MAX_MODES})).bridge.modes == 200
    data = table1_dict(simulation={"time_step": 1e-7})
    assert scenario_from_dict(data).simulation.time_step == 1e-7


def test_defaults_are_the_documented_ones():
    """Oracle: the dataclass defaults (README: 3 modes, bending moments, sensors S1..Sn, entry at
    t = 0, a smooth road, 1 kHz noise-free record, average acceleration, detectors A1/A2)."""
    data = {"bridge": {"span": 20.0, "flexural_rigidity": 1e10, "mass_per_length": 5e3},
            "sensors": {"positions": [5.0, 10.0]},
            "vehicle": {"speed": 10.0, "axle_offsets": [0.0, 4.0]},
            "axle_sensors": {"positions": [-10.0, -6.0]}}
    scenario = scenario_from_dict(data)
    assert scenario.bridge.modes == 3 and scenario.bridge.damping_ratio is None
    assert scenario.sensors.quantity == "bending_moment" and scenario.sensors.names == ("S1", "S2")
    assert scenario.vehicle.layout.entry_time == 0.0 and scenario.vehicle.model is None
    assert scenario.road == Road() and scenario.record == RecordSettings()
    assert scenario.simulation == SimulationSettings()
    assert scenario.axle_sensors == AxleSensors(positions=(-10.0, -6.0))


@pytest.mark.parametrize(
    "study, message",
    [
        ({"margin": "x"}, "study: 'study.margin' must be a number, got 'x'"),
        ({"margin": 0.5}, "study: 'study.margin' must be in [0, 0.5), got 0.5"),
        ({"first_seed": "a"}, "study: 'study.first_seed' must be an integer, got 'a'"),
        ({"first_seed": -1}, "study: 'study.first_seed' must be >= 0, got -1"),
        ({"seeds": -1}, "study: 'study.seeds' must be >= 1, got -1"),
        ({"seeds": 2.0}, "study: 'study.seeds' must be an integer, got 2.0"),
        ({"bass": "table1"}, "study: unknown key 'study.bass' (allowed: base, first_seed, "
                             "margin, seeds)"),
    ],
)
def test_study_settings_use_the_same_validator(study, message):
    """Oracle: the README's [study] keys (seeds a positive integer, first_seed >= 0 as numpy
    seeds are, margin in [0, 0.5) as the CLI's --margin)."""
    with pytest.raises(ScenarioError) as info:
        study_from_dict({"study": study})
    assert str(info.value) == message


def test_study_identify_methods_are_named_by_index():
    """Oracle: the identify() methods; the second of two methods is ``identify.method[1]``."""
    with pytest.raises(ScenarioError) as info:
        study_from_dict({"identify": {"method": ["static", "magic"]}})
    assert str(info.value) == "study: 'identify.method[1]' names an unknown method, got 'magic'"


def test_invalid_toml_names_the_file(tmp_path):
    """Oracle: the issue - a file that is not valid TOML gives one line naming the file."""
    path = tmp_path / "bad.toml"
    path.write_text("[bridge\nspan = 1\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_file_that_is_not_utf8_names_the_file(tmp_path):
    """Oracle: the issue - a non-UTF-8 file gives one line naming the file (TOML is UTF-8)."""
    path = tmp_path / "latin1.toml"
    path.write_bytes(example_text("table1").replace("Table 1", "Table 1 \xe9").encode("latin-1"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_study_file_that_is_not_utf8_names_the_file(tmp_path):
    """Oracle: the issue - one line naming the file, for study files too."""
    from movingforce.studies.grids import load_study

    path = tmp_path / "study.toml"
    path.write_bytes('[study]\nbase = "table1" # \xe9\n'.encode("latin-1"))
    with pytest.raises(ScenarioError) as info:
        load_study(path)
    assert str(path) in str(info.value) and "UTF-8" in str(info.value)


def test_unprintable_key_names_keep_the_message_on_one_line():
    """Oracle: the CLI's contract of one line per error, whatever the document holds."""
    data = fleet()
    data["road"]["bad\nkey"] = 1
    assert "unknown key 'road.bad\\nkey'" in error_of(data)


def test_schema_docstring_example_runs():
    """Oracle: the module docstring's example of a nested array of tables and its messages."""
    result = doctest.testmod(schema, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 3 and result.failed == 0


LOCATIONS = [path for path, _ in tables(fleet())]
NAMES = st.text(st.characters(categories=("L", "N"), include_characters="_-"), min_size=1,
                max_size=12)


def declared(location: str) -> set[str]:
    """The keys the schema declares at a location ("vehicles[1].harmonics[0]" -> HARMONIC)."""
    table = SCENARIO
    for part in filter(None, location.split(".")):
        table = table.key(part.split("[")[0]).table
    return set(table.names)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(location=st.sampled_from(LOCATIONS), name=NAMES)
def test_any_unknown_key_anywhere_is_reported_with_its_path(location, name):
    """Oracle: the issue's property - one key the schema does not declare, injected in any
    table of a valid document (top level, a section, an element of an array of tables at any
    depth), is reported with its full path."""
    assume(name not in declared(location))
    data = fleet()
    dict(tables(data))[location][name] = 1.0
    expected = f"{location}.{name}" if location else name
    assert error_of(data).startswith(f"scenario: unknown key '{expected}' (allowed: ")


def test_the_example_document_is_unchanged_by_the_schema():
    """Oracle: the Table 1 example's own numbers (README / data/table1.toml)."""
    scenario = scenario_from_dict(tomllib.loads(example_text("table1")))
    assert scenario.bridge.span == 27.4 and scenario.bridge.flexural_rigidity == 2.6581e10
    assert scenario.vehicle.model.axle_stiffness == (128.5e3, 128.5e3)
    assert scenario.vehicle.model.centre_of_mass == 2.0  # default: midway between the axles
    original = fleet()
    scenario_from_dict(original)
    assert original == fleet(), "validation must not change the caller's document"


def test_a_site_with_axle_detectors_needs_no_vehicle():
    """Oracle: the issue - a weigh-in-motion site describes the bridge, gauges and detectors,
    never the traffic; simulating or identifying a crossing of it is then a one-line error."""
    data = table1_dict(axle_sensors={"positions": [-9.0, -6.0]})
    del data["vehicle"]
    site = scenario_from_dict(data)
    assert site.vehicles == () and site.axle_sensors.positions == (-9.0, -6.0)
    with pytest.raises(ScenarioError, match="no vehicle is described"):
        site.crossing_end()
    del data["axle_sensors"]  # nothing on the road and nothing said: every gauge finds them
    site = scenario_from_dict(data)
    assert site.axle_sensors is None and site.axle_detection.sensors == site.sensors.names
    with pytest.raises(ScenarioError, match="no vehicle is described"):
        site.crossing_end()


def test_a_speed_above_the_sites_max_speed_warns():
    """Oracle: the site's own bound - with axle detectors whose max_speed is 30 m/s, a
    vehicle at 40 m/s (below the 50 m/s any road allows) warns naming the key and the
    bound; 25 m/s does not; without detectors 40 m/s passes (50 m/s is the bound)."""
    import warnings

    from movingforce.errors import MovingForceWarning
    from scenarios import table1_dict

    def warned(speed, detectors=True):
        data = table1_dict(vehicle={"speed": speed})
        if detectors:
            data["axle_sensors"] = {"positions": [-9.0, -6.0], "max_speed": 30.0}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MovingForceWarning)
            scenario_from_dict(data)
        return [str(w.message) for w in caught if "faster than" in str(w.message)]

    said = warned(40.0)
    assert len(said) == 1 and "'vehicle.speed' = 40.0 m/s (144 km/h)" in said[0]
    assert "'axle_sensors.max_speed' = 30.0 m/s" in said[0]
    assert warned(25.0) == [] and warned(40.0, detectors=False) == []
    assert len(warned(80.0, detectors=False)) == 1
