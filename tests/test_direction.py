"""Traffic in both directions: ``vehicle.direction = "left_to_right" | "right_to_left"``.

The oracle throughout is mirror symmetry: a crossing right to left over a bridge, seen by a
gauge at x, is the crossing left to right over the mirrored bridge (x -> L - x) seen by the
gauge at L - x. The sine beam is its own mirror image and has exact solutions
(closed_form.py); the continuous beam on spans [12, 18] mirrors to [18, 12].
"""

import tomllib
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import movingforce as mf
from movingforce.cli import main
from movingforce.errors import MovingForceWarning, ScenarioError
from movingforce.field.axle_detection import Hits, find_vehicles
from movingforce.field.process import process
from movingforce.formats.files import write_record
from movingforce.model import closed_form
from movingforce.model.vehicles import AxleLayout
from movingforce.scenario import AxleSensors, scenario_from_dict
from movingforce.scenario_files import example_text
from movingforce.simulate import simulate

SPAN = 27.4


def table1(direction="left_to_right", positions=None, **vehicle):
    """Table 1's bridge (2% damping) and vehicle, with sections changed."""
    data = tomllib.loads(example_text("table1"))
    data["bridge"]["damping_ratio"] = 0.02
    if positions is not None:
        data["sensors"]["positions"] = list(positions)
    if vehicle.get("model") == "forces":  # the layout alone, and the forces
        data["vehicle"] = {k: data["vehicle"][k] for k in ("speed", "axle_offsets")}
    data["vehicle"].update(direction=direction, **vehicle)
    return data


# --- the layout -----------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(speed=st.floats(1.0, 40.0), entry=st.floats(-5.0, 5.0),
       spacings=st.lists(st.floats(0.5, 8.0), min_size=0, max_size=4),
       length=st.floats(5.0, 80.0), x=st.floats(-20.0, 100.0))
def test_a_right_to_left_layout_is_the_mirror_of_a_left_to_right_one(speed, entry, spacings,
                                                                       length, x):
    """Oracle: the mirror x -> L - x - the axles of a vehicle right to left are where those of
    the same vehicle left to right are, mirrored; it is over x when the other is over L - x;
    the entry and exit times (over the entry and exit supports) are the same."""
    offsets = tuple(np.concatenate([[0.0], np.cumsum(spacings)]))
    forth = AxleLayout(speed, offsets, entry)
    back = AxleLayout(speed, offsets, entry, "right_to_left", length)
    time = np.linspace(entry - 3.0, entry + 10.0, 7)
    assert back.axle_positions(time) == pytest.approx(length - forth.axle_positions(time),
                                                      abs=1e-9)
    assert back.times_at(x) == pytest.approx(forth.times_at(length - x), abs=1e-9)
    assert back.times_at(length) == pytest.approx(back.entry_times(), abs=1e-9)
    assert back.times_at(0.0) == pytest.approx(back.exit_times(length), abs=1e-9)
    assert back.entry_times() == pytest.approx(forth.entry_times())
    assert back.velocity == -speed and forth.velocity == speed
    # x decreases as the vehicle drives: the first axle is the leftmost one
    later = back.axle_positions(np.array([entry + 1.0, entry + 2.0]))
    assert np.all(np.diff(later, axis=0) < 0) and np.all(np.diff(later[0]) > 0)


def test_a_right_to_left_layout_needs_the_bridge_length():
    """Oracle: the definition - the entry support of a vehicle right to left is the right end,
    at the bridge's total length: without it (or on another bridge) the layout is refused."""
    with pytest.raises(ScenarioError, match="bridge_length"):
        AxleLayout(20.0, (0.0, 4.0), 0.0, "right_to_left")
    data = table1("right_to_left")
    scenario = scenario_from_dict(data)
    assert scenario.vehicle.layout.bridge_length == SPAN
    other = mf.scenario_from_dict({**data, "bridge": {**data["bridge"], "span": 20.0},
                                   "sensors": {"positions": [5.0, 10.0, 15.0]}})
    with pytest.raises(ScenarioError, match="27.4 m long, this one is 20 m"):
        scenario.with_changes(bridge=other.bridge)


@pytest.mark.parametrize("data, key", [
    ({"vehicle": {"direction": "up"}}, "'vehicle.direction'"),
    ({"vehicle": {"direction": 1}}, "'vehicle.direction'"),
])
def test_a_bad_direction_is_one_line_naming_the_key(data, key):
    """Oracle: the schema - any value but the two directions is one ScenarioError line naming
    the key, in [vehicle] and in each [[vehicles]] table."""
    with pytest.raises(ScenarioError) as error:
        scenario_from_dict(table1(**data["vehicle"]))
    assert key in str(error.value) and "\n" not in str(error.value)
    assert "left_to_right" in str(error.value) or "string" in str(error.value)
    many = table1()
    first = many.pop("vehicle")
    many["vehicles"] = [dict(first), dict(first, direction="east")]
    with pytest.raises(ScenarioError, match=r"'vehicles\[1\]\.direction' must be one of "
                                            "left_to_right, right_to_left"):
        scenario_from_dict(many)


def test_a_bad_direction_exits_2_with_one_line_from_the_cli(tmp_path, capsys):
    """Oracle: the CLI contract - status 2 and one line naming the key."""
    text = example_text("table1").replace('model = "rigid"',
                                          'model = "rigid"\ndirection = "sideways"')
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(SystemExit) as exit_info:
        main(["simulate", str(path), "-o", str(tmp_path / "r.csv")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'vehicle.direction'" in err


# --- simulation: mirror symmetry --------------------------------------------------------------


def test_right_to_left_on_the_sine_beam_is_the_mirrored_exact_solution():
    """Oracle: closed_form's exact damped solution left to right at the mirrored gauges L - x
    (the sine beam is its own mirror). The exact right-to-left solution equals it to
    round-off, and simulate() crossing right to left (constant forces, free vibration after
    the exit included) matches it within 1e-4 of the peak."""
    gauges = [3.0, 8.0, 12.5, 21.0]
    loads = [9.0e4, 7.0e4]
    data = table1("right_to_left", gauges, model="forces", axle_weights=loads, entry_time=0.2)
    data["record"] = {"sampling_rate": 500.0, "duration": 2.6}
    scenario = scenario_from_dict(data)
    sim = simulate(scenario)
    layout = scenario.vehicle.layout
    mirrored = AxleLayout(layout.speed, layout.axle_offsets, layout.entry_time)
    beam = scenario.bridge
    for quantity in ("bending_moment", "displacement", "acceleration"):
        exact = closed_form.response(beam, layout, loads, sim.time, gauges, quantity)
        mirror = closed_form.response(beam, mirrored, loads, sim.time,
                                      [SPAN - x for x in gauges], quantity)
        assert np.max(np.abs(exact - mirror)) <= 1e-10 * np.max(np.abs(mirror))
    exact = closed_form.bending_moment(beam, layout, loads, sim.time, gauges)
    assert np.max(np.abs(sim.responses - exact)) <= 1e-4 * np.max(np.abs(exact))
    # not a symmetric case: the gauges see the crossing in the other order
    straight = closed_form.bending_moment(beam, mirrored, loads, sim.time, gauges)
    assert np.max(np.abs(straight - exact)) > 0.1 * np.max(np.abs(exact))


def continuous(spans, gauges, direction, road="smooth", **vehicle):
    """A continuous beam on ``spans`` with moment, deflection and acceleration gauges, a
    rigid two-axle truck with the convective terms, sampled at 400 Hz."""
    data = table1(direction, gauges, **vehicle)
    data["bridge"] = {"spans": spans, "flexural_rigidity": 2.6581e10,
                      "mass_per_length": 6067.0, "modes": 4,
                      "rayleigh_damping": [0.5, 2e-4]}
    del data["sensors"]["quantity"]
    data["sensors"]["quantities"] = ["bending_moment", "displacement", "bending_moment",
                                     "acceleration"]
    data["vehicle"].update(convective_velocity=True, roughness_rate=True, entry_time=0.3)
    data["road"] = {"profile": road, "seed": 4, "approach_length": 25.0}
    data["record"] = {"sampling_rate": 400.0, "duration": 2.6}
    return scenario_from_dict(data)


@pytest.mark.parametrize("road", ["smooth", "B"])
def test_right_to_left_on_a_continuous_beam_is_the_mirrored_bridge_left_to_right(road):
    """Oracle: mirror symmetry - a rigid truck (convective deck rate and road rate on) right to
    left over spans [12, 18] gives, gauge by gauge, the responses and contact forces of the
    same truck left to right over spans [18, 12] at the mirrored gauges (the road's profile
    is read in the direction of travel, so it is mirrored too: same seed). Both are FE models
    of their own, whose eigenproblems agree to round-off (frequencies within 1e-10 Hz): the
    responses agree within 2e-8 of their peak (measured 1.3e-9 to 7.4e-9, forces 5.4e-9).
    The same truck left to right over [12, 18] differs by a large part."""
    gauges = [4.0, 9.0, 12.0, 22.5]
    there = continuous([12.0, 18.0], gauges, "right_to_left", road)
    back = continuous([18.0, 12.0], [30.0 - x for x in gauges], "left_to_right", road)
    a, b = simulate(there), simulate(back)
    assert a.time_step == b.time_step
    for column in range(len(gauges)):
        peak = np.max(np.abs(b.responses[:, column]))
        assert np.max(np.abs(a.responses[:, column] - b.responses[:, column])) <= 2e-8 * peak
    assert np.max(np.abs(a.forces - b.forces)) <= 2e-8 * np.max(np.abs(b.forces))
    assert np.array_equal(a.on_span, b.on_span)
    straight = simulate(continuous([12.0, 18.0], gauges, "left_to_right", road))
    assert np.max(np.abs(straight.responses[:, 0] - a.responses[:, 0])) > 0.05 * np.max(
        np.abs(a.responses[:, 0]))
    if road != "smooth":  # the road the right-to-left truck met is the mirrored profile
        x = np.linspace(0.0, 30.0, 61)
        assert a.road_profile.at(30.0 - x) == pytest.approx(b.road_profile.at(30.0 - x))
        assert np.ptp(a.road_profile.at(x)) > 1e-3


def test_streamed_simulation_of_both_directions_is_the_in_memory_one(tmp_path):
    """Oracle: simulate() - write_simulation of two vehicles, one each way, with axle
    detectors on both approaches' sides, writes the in-memory record (responses and detector
    pulses) to its 10 significant digits; each detector pulse of the right-to-left truck
    peaks where its layout says it is over the detector."""
    data = table1()
    first = data.pop("vehicle")
    data["vehicles"] = [dict(first, entry_time=0.2),
                        dict(first, entry_time=0.9, direction="right_to_left", speed=16.0)]
    data["axle_sensors"] = {"positions": [-6.0, 31.0], "noise_percent": 0.0}
    data["record"] = {"sampling_rate": 500.0, "duration": 4.5}
    scenario = scenario_from_dict(data)
    sim = simulate(scenario)
    path = tmp_path / "both.csv"
    from movingforce.simulate import write_simulation

    write_simulation(scenario, path)
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    assert table[:, 1:8] == pytest.approx(sim.record.values, rel=1e-9, abs=1e-9 * np.max(
        np.abs(sim.record.values)))
    assert table[:, 8:] == pytest.approx(sim.record.axle_signals, rel=1e-9, abs=1e-12)
    layout = scenario.vehicles[1].layout
    for column, x in enumerate((-6.0, 31.0)):
        expected = layout.times_at(x)  # the right end 31 m is reached before -6 m
        signal = sim.record.axle_signals[:, column] - np.median(sim.record.axle_signals[:, column])
        for hit in expected:
            near = np.abs(sim.time - hit) < 0.02
            assert abs(sim.time[near][np.argmax(signal[near])] - hit) <= 1.01 / 500
    assert layout.times_at(31.0)[0] < layout.times_at(-6.0)[0]


# --- identification -------------------------------------------------------------------------


def mismatched_record(direction, noise=1.0, rate=500.0):
    """A rigid truck's crossing simulated with 8 modes and 3% damping, ``noise`` percent noise,
    sampled at ``rate`` Hz; and the identifying scenario: 3 modes, 1% damping."""
    gauges = [SPAN * (i + 1) / 8 for i in range(7)]
    truth = table1(direction, gauges, entry_time=0.1)
    truth["bridge"].update(modes=8, damping_ratio=0.03)
    truth["record"] = {"sampling_rate": rate, "noise_percent": noise, "seed": 2}
    truth = scenario_from_dict(truth)
    sim = simulate(truth)
    model = table1(direction, gauges, entry_time=0.1)
    model["bridge"].update(modes=3, damping_ratio=0.01)
    model["record"] = {"sampling_rate": rate}
    return scenario_from_dict(model), sim


def test_identify_weighs_a_right_to_left_truck_on_another_model_as_well_as_left_to_right():
    """Oracle: the simulator's static axle weights, on records of another model (8 modes, 3%
    damping; identified with 3 modes, 1%) - the default smoother weighs the truck crossing
    right to left within 2% per axle at 1% noise, as it does left to right (measured: -1.20 /
    +1.05% right to left, -0.88 / +0.80% left to right; on the model's own records 0.03 /
    0.13% and 0.17 / 0.02%), with no finding. Told the truck went the other way, the
    identification is off by more than 10%."""
    for direction in ("left_to_right", "right_to_left"):
        model, sim = mismatched_record(direction)
        result = mf.identify(model, sim.record)
        error = 100 * (result.axle_weights / sim.static_axle_weights - 1)
        assert np.all(np.abs(error) < 2.0), (direction, error)
        assert result.details.get("checks", []) == []
    model, sim = mismatched_record("right_to_left")
    wrong = mf.identify(scenario_from_dict(table1("left_to_right", model.sensors.positions,
                                                  entry_time=0.1)), sim.record,
                        method="static")
    assert np.max(np.abs(wrong.axle_weights / sim.static_axle_weights - 1)) > 0.1


def test_a_noise_free_right_to_left_identification_is_the_mirrored_left_to_right_one():
    """Oracle: mirror symmetry - noise-free, with gauges symmetric about mid-span, the
    right-to-left record (another model: 8 modes, 3% damping) is the left-to-right one with
    the gauges mirrored, and the smoother (3 modes, 1%) gives the same weights within 0.01
    points (measured -1.063 / +1.117% against -1.062 / +1.117%)."""
    clean = {}
    for direction in ("left_to_right", "right_to_left"):
        model, sim = mismatched_record(direction, noise=0.0)
        clean[direction] = 100 * (mf.identify(model, sim.record).axle_weights
                                  / sim.static_axle_weights - 1)
    assert clean["right_to_left"] == pytest.approx(clean["left_to_right"], abs=0.01)


def test_kinematics_are_refined_right_to_left():
    """Oracle: the simulated truck's speed (20 m/s), entry time (0.1 s) and static weights - a
    right-to-left record of another model (250 Hz) identified with the speed given 2% high is
    flagged (weights -13 / +20% off), and refining the kinematics finds the speed within
    0.2%, the entry time within 2 ms and the weights within 2% (measured 19.991 m/s,
    99.9 ms, -0.6 / +0.2%)."""
    model, sim = mismatched_record("right_to_left", rate=250.0)
    spec = model.vehicle
    fast = model.with_changes(vehicles=(replace(spec, layout=replace(spec.layout, speed=20.4)),))
    with pytest.warns(MovingForceWarning, match="speed: the record prefers"):
        flagged = mf.identify(fast, sim.record)
    assert any(c["check"] == "kinematics" for c in flagged.details["checks"])
    refined = mf.identify(fast, sim.record, refine_kinematics=True)
    found = {p["parameter"]: p["refined"] for p in refined.details["kinematics"]["parameters"]}
    assert found["speed"] == pytest.approx(20.0, rel=2e-3)
    assert found["entry_time"] == pytest.approx(0.1, abs=2e-3)
    assert np.all(np.abs(refined.axle_weights / sim.static_axle_weights - 1) < 0.02)


# --- axle detectors and process -------------------------------------------------------------


@settings(max_examples=30, deadline=None)
# axles farther apart than the detectors, right to left: the hits interleave, and the first-to-
# second lags alone read one transit between different axles (96 m/s for 15 m/s)
@example([("right_to_left", 15.0, [4.625])], (30.0, 34.0))
@given(st.lists(st.tuples(st.sampled_from(["left_to_right", "right_to_left"]),
                          st.floats(15.0, 22.0), st.lists(st.floats(1.2, 7.0), max_size=3)),
                min_size=1, max_size=5),
       st.sampled_from([(-9.0, -6.0), (-4.0, 33.0), (30.0, 34.0)]))
def test_detector_hits_give_each_vehicle_its_direction_speed_and_entry(vehicles, positions):
    """Oracle: the layouts the hits were made from - vehicles 8 s apart, each way at random,
    detectors on the left approach, on both sides or on the right one: every vehicle is found
    with its direction, speed, spacings and entry time over the support it enters by (speeds
    within a factor 1.5 of each other: an event ends at a vehicle's longest gap at half the
    typical speed, and with detectors on both sides of the bridge the typical speed, from
    each hit to the next one at the other detector, reads trailing axles fast: 12 and 21 m/s
    there split a single-axle vehicle in two)."""
    sensors = AxleSensors(positions=positions)
    layouts, t1, t2 = [], [], []
    for i, (direction, speed, spacings) in enumerate(vehicles):
        offsets = tuple(np.concatenate([[0.0], np.cumsum(spacings)]))
        layout = AxleLayout(speed, offsets, 5.0 + 8.0 * i, direction, SPAN)
        layouts.append(layout)
        t1.extend(layout.times_at(positions[0]))
        t2.extend(layout.times_at(positions[1]))

    def hits(times):
        times = np.sort(times)
        return Hits(times, np.full(times.size, 1e-5), np.ones(times.size))

    found = find_vehicles(hits(t1), hits(t2), sensors, SPAN)
    assert len(found) == len(layouts)
    for vehicle, layout in zip(found, layouts, strict=True):
        assert vehicle.usable, vehicle.problems
        assert vehicle.direction == layout.direction
        assert vehicle.speed == pytest.approx(layout.speed, rel=1e-9)
        assert vehicle.entry_time == pytest.approx(layout.entry_time, abs=1e-8)
        assert vehicle.axle_offsets == pytest.approx(layout.axle_offsets, abs=1e-7)
        assert vehicle.layout(SPAN).axle_positions(np.array([7.0])) == pytest.approx(
            layout.axle_positions(np.array([7.0])), abs=1e-6)


def test_process_weighs_one_vehicle_each_way(tmp_path):
    """Oracle: the simulated vehicles - a two-axle truck left to right and a three-axle one
    right to left, both over the detectors 9 and 6 m before the left support (the second one
    after it has left the bridge), recorded at 1% noise from a bridge of 8 modes and 3%
    damping and processed with the site's 3 modes and 1%: process finds both directions,
    speeds within 1%, entry times (over the left support, then the right end) within 5 ms,
    spacings within 2%, gross weights within 2% and axles within 5% (measured: speeds within
    0.05%, entries within 1.1 ms, gross +0.01 / +0.00%, axles -0.9 / +0.9% and +0.4 / -2.9 /
    +2.7%, the tandem's split); the CSV has the direction column."""
    data = table1()
    body = data.pop("vehicle")
    data["vehicles"] = [
        dict(body, speed=20.0, axle_offsets=[0.0, 4.0], entry_time=0.5),
        dict(body, speed=16.0, axle_offsets=[0.0, 3.5, 4.8], entry_time=4.5, mass=14000.0,
             pitch_inertia=28000.0, axle_stiffness=3e5, axle_damping=3e3,
             direction="right_to_left"),
    ]
    data["axle_sensors"] = {"positions": [-9.0, -6.0], "noise_percent": 2.0}
    data["record"] = {"sampling_rate": 500.0, "duration": 8.5, "noise_percent": 1.0}
    truth = scenario_from_dict({**data, "bridge": {**data["bridge"], "modes": 8,
                                                   "damping_ratio": 0.03}})
    sim = simulate(truth)
    site = {k: v for k, v in data.items() if k != "vehicles"}
    site["bridge"] = {**data["bridge"], "damping_ratio": 0.01}
    path = tmp_path / "both.csv"
    write_record(path, sim.record)
    out = tmp_path / "vehicles.csv"
    rows = process(scenario_from_dict(site), path, progress=False, output=out)
    assert [r["direction"] for r in rows] == ["left_to_right", "right_to_left"]
    weights = sim.static_axle_weights
    truths = [(weights[:2], truth.vehicles[0].layout), (weights[2:], truth.vehicles[1].layout)]
    for row, (true, layout) in zip(rows, truths, strict=True):
        assert row["speed"] == pytest.approx(layout.speed, rel=0.01)
        assert row["entry_time"] == pytest.approx(layout.entry_time, abs=5e-3)
        assert row["axle_spacings"] == pytest.approx(np.diff(layout.offsets), rel=0.02)
        assert row["gross_weight"] == pytest.approx(true.sum(), rel=0.02)
        assert np.array(row["axle_weights"]) == pytest.approx(true, rel=0.05)
        assert row["verdict"] == "good"
    import csv

    table = list(csv.DictReader(out.open()))
    assert [r["direction"] for r in table] == ["left_to_right", "right_to_left"]


# --- calibration and studies ----------------------------------------------------------------

CAL_SPAN, CAL_EI, CAL_WEIGHTS = 20.0, 2.0e10, [60e3, 90e3]


def cal_site(ei=CAL_EI):
    """A 20 m span with strain gauges off-centre (4, 10, 15 m): the two directions differ."""
    return {"bridge": {"span": CAL_SPAN, "flexural_rigidity": ei, "mass_per_length": 6000.0,
                       "modes": 3, "damping_ratio": 0.02},
            "sensors": {"quantity": "strain", "positions": [4.0, 10.0, 15.0],
                        "neutral_axis_distance": 0.5}}


def cal_vehicle(speed, direction):
    return {"vehicle": {"speed": speed, "axle_offsets": [0.0, 4.0], "direction": direction}}


def cal_record(speed, direction, ei, tail=2.0):
    """A noise-free record of constant forces at CAL_WEIGHTS over the bridge of rigidity ei."""
    data = {**cal_site(ei), "vehicle": {**cal_vehicle(speed, direction)["vehicle"],
                                        "model": "forces", "axle_weights": CAL_WEIGHTS},
            "record": {"sampling_rate": 200.0, "duration": (CAL_SPAN + 4.0) / speed + tail}}
    sim = simulate(scenario_from_dict(data))
    return mf.Record(sim.time, sim.responses, sim.record.names, sim.record.quantity)


def test_one_calibration_serves_both_directions(tmp_path):
    """Oracle: the truth the records were made with (EI 0.9 of nominal) - a calibration file
    of one run left to right (15 m/s) and one right to left (20 m/s, its run file says so)
    fits EI 0.9, and influence lines measured from both runs in one line weigh crossings of
    either direction at 17.5 m/s within 1% gross, as does the calibrated model. Told the
    second run went left to right, the fit cannot explain its record (residual over 20%
    after, against under 1%)."""
    from movingforce.field.calibration import (
        CalibrationInput,
        calibrate,
        load_calibration,
        make_run,
        toml_text,
    )
    from movingforce.field.influence_lines import measure_influence_lines

    (tmp_path / "site.toml").write_text(toml_text(cal_site()))
    lines = ['[calibration]\nsite = "site.toml"\n']
    for i, (speed, direction) in enumerate(((15.0, "left_to_right"),
                                            (20.0, "right_to_left"))):
        (tmp_path / f"run{i}.toml").write_text(toml_text(cal_vehicle(speed, direction)))
        write_record(tmp_path / f"run{i}.csv", cal_record(speed, direction, 0.9 * CAL_EI))
        lines.append(f'[[calibration.runs]]\nscenario = "run{i}.toml"\nrecord = "run{i}.csv"'
                     f"\naxle_weights = {CAL_WEIGHTS}\n")
    (tmp_path / "calibration.toml").write_text("\n".join(lines))
    calibration = load_calibration(tmp_path / "calibration.toml")
    assert [r.scenario.vehicle.layout.direction for r in calibration.runs] == [
        "left_to_right", "right_to_left"]
    fit = calibrate(calibration, ["flexural_rigidity"], leave_one_out=False)
    assert fit.parameters["flexural_rigidity"] == pytest.approx(0.9, rel=1e-3)
    assert np.max(fit.residuals_after) < 0.01
    measured = measure_influence_lines([(r.scenario, r.record, r.axle_weights)
                                        for r in calibration.runs]).influence_lines
    assert measured.positions[0] < 0 < CAL_SPAN < measured.positions[-1]
    for direction in ("left_to_right", "right_to_left"):
        record = cal_record(17.5, direction, 0.9 * CAL_EI)
        scenario = scenario_from_dict({**fit.site, **cal_vehicle(17.5, direction)})
        for method, case in (("static", scenario),
                             ("influence_line", scenario.with_changes(influence_lines=measured))):
            weights = mf.identify(case, record, method=method).axle_weights
            assert weights.sum() == pytest.approx(sum(CAL_WEIGHTS), rel=0.01), (direction,
                                                                              method)
    runs = calibration.runs
    mislabelled = (runs[0], make_run(cal_site(), cal_vehicle(20.0, "left_to_right"),
                                     runs[1].record, CAL_WEIGHTS))
    wrong = calibrate(CalibrationInput(cal_site(), mislabelled), ["flexural_rigidity"],
                      leave_one_out=False)
    assert np.max(wrong.residuals_after[1]) > 0.2


def test_a_study_grid_varies_the_direction():
    """Oracle: mirror symmetry - a study over ``vehicle.direction`` on Table 1 (gauges
    symmetric about mid-span, noise-free) scores both directions alike: the same axle-weight
    errors within 0.01 points and whole-crossing errors within 0.01 points; the rows carry the
    direction. A bad value in the grid is one line naming the key."""
    from movingforce.studies.grids import Study, run_study, study_from_dict

    base = table1()
    base["record"] = {"sampling_rate": 250.0}
    study = Study(base=base, grid={"vehicle.direction": ["left_to_right", "right_to_left"]})
    rows = run_study(study, workers=1, progress=False)
    assert [r["vehicle.direction"] for r in rows] == ["left_to_right", "right_to_left"]
    assert all(r["status"] == "ok" for r in rows)
    for column in ("weight_error_1", "weight_error_2", "error_1", "error_2"):
        assert rows[0][column] == pytest.approx(rows[1][column], abs=0.01), column
    assert abs(rows[0]["weight_error_1"]) < 1.0
    with pytest.raises(ScenarioError, match="'vehicle.direction' must be one of"):
        bad = study_from_dict({"scenario": base, "grid": {"vehicle.direction": ["north"]}})
        run_study(bad, workers=1, progress=False)


def test_without_detectors_right_to_left_crossings_are_found_from_the_bridge(tmp_path):
    """Oracle: the scenario's entry times (0.5 and 4.0 s, over the right end) and gross
    weights (within 5%) - a site without detectors whose nominal [vehicle] travels right to
    left finds its crossings from the bridge response alone, reported right to left."""
    data = table1("right_to_left")
    body = data.pop("vehicle")
    data["vehicles"] = [dict(body, entry_time=0.5), dict(body, entry_time=4.0, mass=12000.0,
                                                          pitch_inertia=16000.0)]
    data["record"] = {"sampling_rate": 250.0, "duration": 6.5, "noise_percent": 1.0}
    scenario = scenario_from_dict(data)
    sim = simulate(scenario)
    path = tmp_path / "plain.csv"
    write_record(path, sim.record)
    site = {**{k: v for k, v in data.items() if k != "vehicles"}, "vehicle": body}
    rows = process(scenario_from_dict(site), path, progress=False)
    assert [r["direction"] for r in rows] == ["right_to_left"] * 2
    assert [round(r["entry_time"], 2) for r in rows] == [0.5, 4.0]
    gross = sim.static_axle_weights.reshape(2, 2).sum(axis=1)
    for row, true in zip(rows, gross, strict=True):
        assert row["gross_weight"] == pytest.approx(true, rel=0.05)
