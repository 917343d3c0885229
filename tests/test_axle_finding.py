"""Nothing on the road: vehicles, direction, speed and axles found from the bridge's gauges.

Records are never made by the identifying model (no inverse crime): the package's simulator
with 10 modes and 2% damping against an identifying beam of 4 modes, EI 3% high and 1.5%
damping, noise of 1% of each channel's peak; the slow grid uses tests/support_records.py's
reactions and shears of tests/reference_fe.py's independent FE beam under a half car on a
rough road. The oracle of the kinematics is the layout the record was made with.
"""

import functools
import sys
import warnings

import numpy as np
import pytest

import movingforce as mf
from movingforce.errors import IdentificationError, ScenarioError
from movingforce.identification.axle_finding import (
    DETECTION_Z,
    axle_signatures,
    detection_signatures,
    find_vehicles,
)
from movingforce.model.bridge import Beam
from scenarios import field_record

SPAN, EI, MU = 25.0, 2.6581e10, 6067.0
QUANTITIES = ("reaction", "shear_force", "shear_force", "reaction")
POSITIONS = (0.0, 2.0, SPAN - 2.0, SPAN)
RATE = 250.0
IDENTIFYING = Beam(SPAN, 1.03 * EI, MU, modes=4, damping_ratio=0.015)


def record(vehicles, duration=None, noise=1.0, seed=3, quantities=QUANTITIES,
           positions=POSITIONS):
    """(time, values) simulated with 10 modes and 2% damping, constant axle forces."""
    data = {"bridge": {"span": SPAN, "flexural_rigidity": EI, "mass_per_length": MU,
                       "modes": 10, "damping_ratio": 0.02},
            "sensors": {"quantities": list(quantities), "positions": list(positions)},
            "vehicles": [dict(v, model="forces") for v in vehicles],
            "record": {"sampling_rate": RATE, "noise_percent": noise, "seed": seed}}
    if duration is not None:
        data["record"]["duration"] = duration
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        sim = mf.simulate(mf.scenario_from_dict(data))
    return sim.record.time, sim.record.values


TWO = {"speed": 18.0, "axle_offsets": [0.0, 4.2], "entry_time": 0.3,
       "axle_weights": [50e3, 90e3]}
FIVE = {"speed": 22.0, "axle_offsets": [0.0, 3.6, 4.9, 11.0, 12.3], "entry_time": 0.4,
        "axle_weights": [60e3, 90e3, 90e3, 80e3, 80e3]}


def test_signatures_are_the_steps_and_kinks_of_the_influence_lines():
    """Oracle: statics - a shear gauge's line (-a/L left of it, (L - a)/L right of it) steps
    by +1 as the load passes the gauge, the left reaction's by
    +1 at x = 0 and the right's by -1 at x = L; a moment's slope jumps by -1 under the gauge
    and by (L - x)/L, x/L at the supports; an accelerometer has no static line."""
    beam = Beam(SPAN, EI, MU, modes=3)
    found = axle_signatures(beam, ("shear_force", "reaction", "reaction", "bending_moment",
                                   "acceleration"), (5.0, 0.0, SPAN, 10.0, 12.0))
    steps = {(s.channel, s.position): s.weight for s in found if s.order == 1}
    assert steps == pytest.approx({(0, 5.0): 1.0, (1, 0.0): 1.0, (2, SPAN): -1.0}, abs=1e-6)
    kinks = {(s.channel, s.position): s.weight for s in found
             if s.order == 2 and s.channel == 3}
    assert kinks == pytest.approx({(3, 0.0): (SPAN - 10.0) / SPAN, (3, 10.0): -1.0,
                                   (3, SPAN): 10.0 / SPAN}, rel=1e-3)
    assert not [s for s in found if s.channel == 4]
    assert {s.order for s in detection_signatures(found)} == {1}  # steps before kinks


@pytest.mark.parametrize("direction", ["left_to_right", "right_to_left"])
def test_two_axle_truck_found_from_reactions_and_shears_alone(direction):
    """Oracle: the simulated layout - two axles, the direction, speed within 1%, the spacing
    within 3% and each constant axle load within 5% (the loads are the fit's, not weighed)."""
    time, values = record([dict(TWO, direction=direction)])
    fits = find_vehicles(IDENTIFYING, time, values, QUANTITIES, POSITIONS)
    assert len(fits) == 1
    fit = fits[0]
    assert fit.direction == (1 if direction == "left_to_right" else -1)
    assert fit.entries.size == 2
    assert fit.speed == pytest.approx(18.0, rel=0.01)
    assert fit.axle_offsets[1] == pytest.approx(4.2, rel=0.03)
    assert fit.loads == pytest.approx([50e3, 90e3], rel=0.05)
    assert fit.entries[0] == pytest.approx(0.3, abs=2.0 / RATE)
    assert np.sqrt(fit.covariance[0, 0]) < 0.01 * fit.speed
    assert fit.tried[2] < fit.tried[1] and not fit.at_limit


def test_noise_alone_holds_no_vehicle():
    """Oracle: the detection level - under white noise the weakest signature's z-score stays
    far below DETECTION_Z (an empty bridge: no vehicle found)."""
    rng = np.random.default_rng(1)
    time = np.arange(0.0, 4.0, 1.0 / RATE)
    values = rng.normal(size=(time.size, 4)) * 1e3
    assert find_vehicles(IDENTIFYING, time, values, QUANTITIES, POSITIONS) == []
    assert DETECTION_Z >= 5.0


def test_a_search_ending_at_its_speed_limit_is_a_finding():
    """Oracle: the rule - a truck at 18 m/s searched only up to 17 m/s fits best at the top
    of the range, which is said (never a plain estimate)."""
    time, values = record([TWO])
    fits = find_vehicles(IDENTIFYING, time, values, QUANTITIES, POSITIONS, speeds=(3.0, 17.0))
    assert fits and fits[0].at_limit
    detected = fits[0].detected(0, SPAN)
    assert detected.problems and "speed at the search limit" in detected.problems[0]


def test_one_detecting_section_cannot_give_a_speed():
    time, values = record([TWO], quantities=("shear_force",), positions=(5.0,))
    with pytest.raises(IdentificationError, match="one position only"):
        find_vehicles(IDENTIFYING, time, values, ("shear_force",), (5.0,))


def site(**extra):
    data = {"bridge": {"span": SPAN, "flexural_rigidity": EI, "mass_per_length": MU},
            "sensors": {"quantities": list(QUANTITIES), "positions": list(POSITIONS),
                        "names": ["RL", "V1", "V2", "RR"]},
            "axle_detection": {"sensors": ["RL", "RR"]}}
    data.update(extra)
    return data


def test_axle_detection_keys():
    """Oracle: the documented rules - a site with [axle_detection] needs no [vehicle]; its
    sensors must be record channels; [traffic] directions names directions; road detectors
    and axle detection are not both given."""
    scenario = mf.scenario_from_dict(site())
    assert scenario.vehicles == () and scenario.axle_detection.sensors == ("RL", "RR")
    assert scenario.axle_detection.channels(scenario.sensors.names) == [0, 3]
    assert scenario.traffic.directions == ("left_to_right", "right_to_left")
    one_way = mf.scenario_from_dict(site(traffic={"directions": ["right_to_left"]}))
    assert one_way.traffic.directions == ("right_to_left",)
    with pytest.raises(ScenarioError, match=r"axle_detection.sensors\[1\].*not a sensor"):
        mf.scenario_from_dict(site(axle_detection={"sensors": ["RL", "X"]}))
    with pytest.raises(ScenarioError, match="traffic.directions"):
        mf.scenario_from_dict(site(traffic={"directions": ["north"]}))
    with pytest.raises(ScenarioError, match="axle_sensors"):
        mf.scenario_from_dict(site(axle_sensors={"positions": [-9.0, -6.0]}))


def test_one_direction_site_finds_no_vehicle_the_other_way():
    """Oracle: [traffic] directions - searched left to right only, a right-to-left truck's
    spikes have the wrong signs at every signature and nothing is found."""
    time, values = record([dict(TWO, direction="right_to_left")])
    assert find_vehicles(IDENTIFYING, time, values, QUANTITIES, POSITIONS,
                         directions=("left_to_right",)) == []


@pytest.mark.slow
def test_vehicles_in_both_directions_on_the_span_together():
    """Oracle: the simulated layouts - a five-axle truck and a two-axle one crossing the other
    way on the span at once, then a three-axle one: all three with their directions, axle
    counts and groups, speed within 1%, spacings within 3%."""
    third = {"speed": 25.0, "axle_offsets": [0.0, 3.2, 9.0], "entry_time": 5.0,
             "axle_weights": [50e3, 80e3, 70e3]}
    layouts = [FIVE, dict(TWO, entry_time=1.0, direction="right_to_left"), third]
    time, values = record(layouts, duration=9.0)
    fits = find_vehicles(IDENTIFYING, time, values, QUANTITIES, POSITIONS)
    assert len(fits) == 3
    for fit, truth in zip(fits, layouts, strict=True):
        assert fit.direction == (-1 if truth.get("direction") == "right_to_left" else 1)
        assert fit.entries.size == len(truth["axle_offsets"])
        assert fit.speed == pytest.approx(truth["speed"], rel=0.01)
        spacings, true = np.diff(fit.axle_offsets), np.diff(truth["axle_offsets"])
        assert spacings == pytest.approx(true, rel=0.03)


def fe_case(span, offsets, speed, leftward, noise, seed, with_record=False):
    """(fits, static axle loads) of an FE half car on an ISO class B road (support_records);
    ``with_record``: (loads, time, values, identifying beam, positions), nothing fitted."""
    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    from movingforce.model.road import Road
    from support_records import half_car, noisy, support_record

    positions = (0.0, 0.1 * span, 0.9 * span, span)
    entry = 0.3
    road = Road("B", seed=seed).realise(-60.0, span + 30.0).at
    time, values, loads = support_record(
        span, [half_car(offsets, speed, entry)], QUANTITIES, positions,
        duration=entry + (span + offsets[-1]) / speed + 0.8, rate=RATE, leftward=leftward,
        road=road, approach=40.0)
    beam = Beam(span, 1.03 * EI, MU, modes=4, damping_ratio=0.015)
    values = noisy(values, noise, seed)
    if with_record:
        return loads, time, values, beam, positions
    return find_vehicles(beam, time, values, QUANTITIES, positions), loads


FE_CASES = [(span, offsets, speed, leftward, noise)
            for span in (15.0, 25.0, 35.0)
            for offsets, speed in (((0.0, 4.2), 17.0), ((0.0, 3.6, 4.9, 11.0, 12.3), 23.0))
            for leftward, noise in ((False, 1.0), (True, 2.0))]


#: Axles closer than this (m) are one group (a tandem, a tridem).
GROUP_GAP = 2.0


def axle_groups_of(offsets, loads=None):
    """(centroids m, members) of the axle groups of a layout: runs of axles closer than
    GROUP_GAP, each group's centroid weighted by its loads (equal without)."""
    offsets = np.asarray(offsets, dtype=float)
    weights = np.ones(offsets.size) if loads is None else np.asarray(loads, dtype=float)
    members = np.split(np.arange(offsets.size),
                       np.flatnonzero(np.diff(offsets) >= GROUP_GAP) + 1)
    return np.array([np.average(offsets[m], weights=weights[m]) for m in members]), members


@pytest.mark.slow
@pytest.mark.parametrize("seed_offset", [0, 1, 2])
@pytest.mark.parametrize("span, offsets, speed, leftward, noise", FE_CASES)
def test_independent_fe_trucks_found_with_their_axles(span, offsets, speed, leftward, noise,
                                                      seed_offset):
    """Oracle: the layout the FE half car was driven with and its static axle loads, on three
    draws of the road and the noise each (a fourth, seed span + 300, finds two of the 15 m
    5-axle truck's axles each way: docs/methods.md, Nothing on the road): the axle count,
    speed within 1%, the axle groups' spacings within 3% (their centroids), each spacing
    within a group (a 1.3 m tandem) within two samples' travel (each step time within a
    sample; 9.2 cm a sample at 23 m/s and 250 Hz, and the fit usually places them closer,
    between samples) plus the speed's share, and the constant-load gross within 2% (the
    fit's loads; weighing proper is identify's)."""
    fits, loads = fe_case(span, offsets, speed, leftward, noise,
                          seed=int(span) + 100 * seed_offset)
    assert len(fits) == 1
    fit = fits[0]
    assert fit.direction == (-1 if leftward else 1)
    assert fit.entries.size == len(offsets)
    assert fit.speed == pytest.approx(speed, rel=0.01)
    true_centroids, members = axle_groups_of(offsets)
    found_centroids, _ = axle_groups_of(fit.axle_offsets)
    assert found_centroids.size == true_centroids.size
    assert np.diff(found_centroids) == pytest.approx(np.diff(true_centroids), rel=0.03)
    spacings, true_spacings = np.diff(fit.axle_offsets), np.diff(offsets)
    within = np.concatenate([m[:-1] for m in members])
    # each of the two axles' step times within a sample: the difference within two samples'
    # travel (the fit usually places them closer, between samples)
    travel = speed / RATE
    assert np.all(np.abs(spacings[within] - true_spacings[within])
                  <= 2 * travel + abs(fit.speed / speed - 1) * true_spacings[within])
    assert fit.loads.sum() == pytest.approx(loads.sum(), rel=0.02)


def nolayout_site(**vehicle):
    return {"bridge": {"span": SPAN, "flexural_rigidity": 1.03 * EI, "mass_per_length": MU,
                       "modes": 4, "damping_ratio": 0.015},
            "sensors": {"quantities": list(QUANTITIES), "positions": list(POSITIONS),
                        "names": ["RL", "V1", "V2", "RR"]},
            "vehicle": vehicle, "record": {"sampling_rate": RATE}}


def test_a_vehicle_without_layout_is_estimated_first():
    """Oracle: the simulated layout - estimate_layouts finds the two axles, the spacing
    within 3% and the speed within 1%; the report carries every estimate with its spread;
    a speed without the layout, and simulating a vehicle without it, are refused."""
    from movingforce.identification.axle_finding import estimate_layouts

    time, values = record([TWO])
    measured = mf.Record(time, values, ("RL", "V1", "V2", "RR"), "mixed")
    scenario = mf.scenario_from_dict(nolayout_site())
    assert scenario.vehicle.unknown == ("speed", "entry_time", "axle_offsets")
    found, report = estimate_layouts(scenario, measured)
    layout = found.vehicle.layout
    assert found.vehicle.unknown == () and layout.axles == 2
    assert layout.speed == pytest.approx(18.0, rel=0.01)
    assert layout.axle_offsets[1] == pytest.approx(4.2, rel=0.03)
    summary = report.summary()
    kinds = [p["parameter"] for p in summary["parameters"]]
    assert kinds == ["speed", "entry_time", "spacing"]
    assert all(p["std"] > 0 and p["estimated"] for p in summary["parameters"])
    assert summary["axle_counts"][0]["axles"] == 2
    with pytest.raises(ScenarioError, match="'vehicle.speed' needs 'vehicle.axle_offsets'"):
        mf.scenario_from_dict(nolayout_site(speed=18.0))
    with pytest.raises(ScenarioError, match="simulate needs every vehicle's axle layout"):
        mf.simulate(mf.scenario_from_dict(nolayout_site(axles=2)))


@pytest.mark.slow
def test_identify_and_process_end_to_end_from_the_cli(tmp_path, capsys):
    """Oracle: the simulated truths - identify without any kinematics weighs the five-axle
    truck (gross within 2%) and reports the kinematics found; process on a site with no
    [vehicle] and no detectors finds both vehicles of a two-vehicle record with their
    directions and weighs them (gross within 3%)."""
    import json

    from movingforce.cli import main

    time, values = record([FIVE], duration=3.0)
    path = tmp_path / "five.csv"
    mf.write_record(path, mf.Record(time, values, ("RL", "V1", "V2", "RR"), "mixed"))
    site = tmp_path / "site.toml"
    site.write_text(
        f"[bridge]\nspan = {SPAN}\nflexural_rigidity = {1.03 * EI}\n"
        f"mass_per_length = {MU}\nmodes = 4\ndamping_ratio = 0.015\n\n[sensors]\n"
        'quantities = ["reaction", "shear_force", "shear_force", "reaction"]\n'
        f"positions = {list(POSITIONS)}\nnames = [\"RL\", \"V1\", \"V2\", \"RR\"]\n\n"
        "[record]\nsampling_rate = 250.0\n")
    scenario = tmp_path / "nolayout.toml"
    scenario.write_text(site.read_text() + "\n[vehicle]\n")
    def run(*args):
        with warnings.catch_warnings(), pytest.raises(SystemExit) as info:
            warnings.simplefilter("ignore", mf.MovingForceWarning)
            main([str(a) for a in args])
        assert info.value.code == 0

    run("identify", scenario, path, "-o", tmp_path / "f.csv", "--json", tmp_path / "s.json")
    summary = json.loads((tmp_path / "s.json").read_text())
    kinematics = summary["kinematics"]
    assert kinematics["axle_counts"][0]["axles"] == 5
    speed = kinematics["parameters"][0]
    assert speed["parameter"] == "speed" and speed["refined"] == pytest.approx(22.0, rel=0.01)
    out = capsys.readouterr().out
    gross = float(next(t for t in out.splitlines() if t.strip().startswith("gross")).split()[1])
    assert gross == pytest.approx(400.0, rel=0.02)  # kN
    time, values = record([TWO, dict(FIVE, entry_time=0.8, direction="right_to_left")],
                          duration=4.5)
    path = tmp_path / "two.csv"
    mf.write_record(path, mf.Record(time, values, ("RL", "V1", "V2", "RR"), "mixed"))
    detecting = tmp_path / "detecting.toml"
    detecting.write_text(site.read_text() + '\n[axle_detection]\nsensors = ["RL", "V1", '
                         '"V2", "RR"]\n')
    run("process", detecting, path, "-o", tmp_path / "rows.csv")
    import csv

    rows = list(csv.DictReader((tmp_path / "rows.csv").open()))
    assert [r["direction"] for r in rows] == ["left_to_right", "right_to_left"]
    assert [int(r["axles"]) for r in rows] == [2, 5]
    assert float(rows[0]["gross_weight"]) == pytest.approx(140e3, rel=0.03)
    assert float(rows[1]["gross_weight"]) == pytest.approx(400e3, rel=0.03)
    five_axles = tmp_path / "five_axles.toml"  # none such travels left to right in it
    five_axles.write_text(site.read_text() + "\n[vehicle]\naxles = 5\n")
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:
        main(["identify", str(five_axles), str(path), "-o", str(tmp_path / "no.csv")])
    err = capsys.readouterr().err
    assert info.value.code == 2 and err.count("\n") == 1
    assert "no vehicle with 5 axles travelling left_to_right" in err


def train_record(case, direction, seed=4):
    """A railway record made by a finer model than the identifying one: the 8-axle two-car
    train on the 4.17 m stringer at 20 m/s and 1024 Hz, or the 600 t, 30-axle goods train
    on 47 m at 15 m/s and 100 Hz (tests/test_measured_records.py), simulated with 6 modes
    and 2% damping, noise 1% of each channel's peak, an offset (5% of the peak) and a drift
    (2% over the record) on every channel; the identifying beam has 4 modes, 3% damping and
    EI 3% high. Gauges: both reactions and shears at 0.1 L and 0.9 L.
    Returns (beam, time, values, positions, speed, offsets, weights)."""
    if case == "stringer":
        span, rigidity, mass, rate, speed = 4.17, 5e8, 800.0, 1024.0, 20.0
        offsets = [0.0, 2.5, 15.0, 17.5, 22.0, 24.5, 37.0, 39.5]
        weights = [8e4] * 8
    else:
        span, rigidity, mass, rate, speed = 47.0, 1e11, 8000.0, 100.0, 15.0
        offsets = [0.0, 2.0, 4.0, 14.0, 16.0, 18.0]
        for wagon in range(6):
            first = 22.0 + 15.0 * wagon
            offsets += [first, first + 1.8, first + 11.0, first + 12.8]
        weights = [196e3] * 30
    positions = (0.0, 0.1 * span, 0.9 * span, span)
    data = {"bridge": {"span": span, "flexural_rigidity": rigidity, "mass_per_length": mass,
                       "damping_ratio": 0.02, "modes": 6},
            "sensors": {"quantities": list(QUANTITIES), "positions": list(positions)},
            "vehicle": {"speed": speed, "axle_offsets": offsets, "entry_time": 0.3,
                        "model": "forces", "axle_weights": weights, "direction": direction},
            "record": {"sampling_rate": rate,
                       "duration": 1.3 + (span + offsets[-1]) / speed},
            "traffic": {"kind": "rail"}}
    time, values = field_record(data, seed)
    beam = Beam(span, 1.03 * rigidity, mass, modes=4, damping_ratio=0.03)
    return beam, time, values, positions, speed, np.array(offsets), np.array(weights)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["stringer", "goods"])
@pytest.mark.parametrize("direction", ["left_to_right", "right_to_left"])
def test_trains_found_as_one_vehicle_each_way(case, direction):
    """Oracle: the simulated train - with [traffic] kind = "rail" each train is one vehicle
    with its direction and every axle (8, 30: regular bogies, never wholly on the span),
    speed within 2%, every spacing within one sample's travel (15 cm at 15 m/s and 100 Hz)
    plus what the speed's error makes of it, and the constant-load gross within 2%."""
    beam, time, values, positions, speed, offsets, weights = train_record(case, direction)
    rate = (time.size - 1) / (time[-1] - time[0])
    fits = find_vehicles(beam, time, values, QUANTITIES, positions, traffic="rail")
    assert len(fits) == 1
    fit = fits[0]
    assert fit.direction == (1 if direction == "left_to_right" else -1)
    assert fit.entries.size == offsets.size
    assert fit.speed == pytest.approx(speed, rel=0.02)
    # a spacing is a time lag times the speed: within one sample's travel plus the speed's
    # own relative error of that spacing (a 12.5 m gap at -0.24% speed is 3 cm short)
    spacings = np.diff(offsets)
    speed_error = abs(fit.speed / speed - 1.0)
    assert np.all(np.abs(np.diff(fit.axle_offsets) - spacings)
                  <= speed / rate + speed_error * spacings + 1e-9)
    assert fit.loads.sum() == pytest.approx(weights.sum(), rel=0.02)


def test_road_rules_keep_a_train_to_a_road_vehicle_s_axles():
    """Oracle: the rules - a road site's vehicle has at most 9 axles and 12 m between two:
    the 8-axle stringer train's 12.5 m gaps split it; the rail rules hold it whole."""
    from movingforce.identification.axle_finding import AXLE_RULES

    assert AXLE_RULES["road"].max_axles == 9 and AXLE_RULES["road"].max_spacing == 12.0
    assert AXLE_RULES["rail"].max_axles >= 30 and AXLE_RULES["rail"].max_spacing > 12.5
    beam, time, values, positions, *_ = train_record("stringer", "left_to_right")
    road = find_vehicles(beam, time, values, QUANTITIES, positions)
    assert all(f.entries.size <= 4 for f in road) and len(road) >= 2


def test_kink_only_detection_warns():
    """Oracle: the documented limit - moment gauges alone have kinks only (second
    differences): find_vehicles says so in a MovingForceWarning."""
    rng = np.random.default_rng(2)
    time = np.arange(0.0, 2.0, 1.0 / RATE)
    values = rng.normal(size=(time.size, 2)) * 1e3
    with pytest.warns(mf.MovingForceWarning, match="kinks only"):
        find_vehicles(IDENTIFYING, time, values, ("bending_moment", "bending_moment"),
                      (6.25, 18.75))


@functools.cache
def short_span_moments(span=6.0, rate=1000.0, modes=6):
    """(time, values) of moment gauges at 0.25 L and 0.75 L of a 6 m span (or ``span``) at
    1 kHz (or ``rate``) under a 2-axle truck (50 + 90 kN, 4.2 m) at 20 m/s, simulated with 6
    modes (or ``modes``) and 2% damping, noise-free."""
    data = {"bridge": {"span": span, "flexural_rigidity": EI, "mass_per_length": MU,
                       "damping_ratio": 0.02, "modes": modes},
            "sensors": {"quantities": ["bending_moment"] * 2,
                        "positions": [0.25 * span, 0.75 * span]},
            "vehicle": {"speed": 20.0, "axle_offsets": [0.0, 4.2], "entry_time": 0.3,
                        "model": "forces", "axle_weights": [50e3, 90e3]},
            "record": {"sampling_rate": rate, "duration": 1.3 + (span + 4.2) / 20.0}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        sim = mf.simulate(mf.scenario_from_dict(data))
    return sim.record.time, sim.record.values


@pytest.mark.parametrize("noise", [0.1, 0.3])
def test_kink_only_site_finds_the_truck_on_a_short_span(noise):
    """Oracle: the simulated truck (6 modes, 2% damping; identified with 4 modes, EI 3% high,
    1.5% damping) - moment gauges at 0.25 L and 0.75 L of a 6 m span at 1 kHz find the 2-axle
    truck, its direction, speed within 0.5% and spacing within 2%, at 0.1% as at 0.3% noise:
    less noise never loses it (the bridge's ringing then dominates the second differences;
    the detection whitens them)."""
    span = 6.0
    positions, quantities = [0.25 * span, 0.75 * span], ["bending_moment"] * 2
    time, clean = short_span_moments()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        values = clean + (np.random.default_rng(1).normal(size=clean.shape) * noise / 100
                          * np.abs(clean).max(axis=0))
        beam = Beam(span, 1.03 * EI, MU, modes=4, damping_ratio=0.015)
        fits = find_vehicles(beam, time, values, quantities, positions)
    assert len(fits) == 1 and fits[0].direction == 1 and fits[0].entries.size == 2
    assert fits[0].speed == pytest.approx(20.0, rel=5e-3)
    assert np.diff(fits[0].axle_offsets)[0] == pytest.approx(4.2, rel=0.02)


def kink_fits(span, rate, noise):
    """find_vehicles on :func:`short_span_moments` with noise of ``noise`` % of each
    channel's peak, identified with 4 modes, EI 3% high, 1.5% damping."""
    time, clean = short_span_moments(span, rate)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        values = clean + (np.random.default_rng(1).normal(size=clean.shape) * noise / 100
                          * np.abs(clean).max(axis=0))
        beam = Beam(span, 1.03 * EI, MU, modes=4, damping_ratio=0.015)
        return find_vehicles(beam, time, values, ["bending_moment"] * 2,
                             [0.25 * span, 0.75 * span])


def test_kinks_at_one_place_are_combined_by_their_size():
    """Oracle: the simulated truck - at 250 Hz and 1% noise a moment gauge's kinks at the far
    support ((L - x) / L = 0.25 of the one under the gauge) are under the noise alone; combined
    with the other gauge's kink at that support, weighed by their sizes (the matched test),
    the place sees both axles: the truck is found with both, speed within 0.5%, spacing
    within 2%."""
    fits = kink_fits(6.0, 250.0, 1.0)
    assert len(fits) == 1 and fits[0].entries.size == 2 and fits[0].detected(0, 6.0).usable
    assert fits[0].speed == pytest.approx(20.0, rel=5e-3)
    assert np.diff(fits[0].axle_offsets)[0] == pytest.approx(4.2, rel=0.02)


@pytest.mark.parametrize("noise", [0.1, 0.3, 1.0])
def test_kinks_that_cannot_resolve_the_axles_say_so(noise):
    """Oracle: the closed form of a kink's score - on a 15 m span a 90 kN axle's kink at
    20 m/s and 1 kHz, 0.5 P v / rate, is under twice the noise of the second difference at
    some detecting place (the noise grows with the span's response, the kink does not): no
    vehicle found may be a confident wrong one. Each is the truck (both axles, speed within
    1%) or says that its axles are not resolved (a problem in its row, no spreads). At 0.1%
    a one-axle fit right to left at 15.7 m/s beat the no-vehicle model when that model's
    likelihood was taken at the vehicle's AR errors, not its own."""
    for fit in kink_fits(15.0, 1000.0, noise):
        row = fit.detected(0, 15.0)
        if any("not resolved" in p for p in row.problems):
            assert not row.usable and np.isnan(row.speed_std)
        else:
            assert fit.entries.size == 2 and fit.speed == pytest.approx(20.0, rel=0.01)


def test_kink_prewhitening_removes_the_ringing_and_keeps_the_impulse():
    """Oracle: a mode's ringing sampled is an AR(2) process, x[n] = 2 r cos(w) x[n-1] -
    r^2 x[n-2] + e[n]; its innovations under the detection's AR model are the driving noise
    e (robust sigma 0.01, the ringing's own is ~100 times more), and an impulse (a kink's
    spike) passes at its full height: on the raw series it is under 3 sigma, whitened 20."""
    from scipy.signal import lfilter

    from movingforce.identification.axle_finding import KINK_AR_ORDER, _prewhitened

    r, w = 0.995, 2 * np.pi * 91.0 / 400.0
    drive = np.random.default_rng(4).normal(size=20000) * 0.01
    drive[10000] += 0.2
    ringing = lfilter([1.0], [1.0, -2 * r * np.cos(w), r * r], drive)[:, None]
    raw = np.abs(ringing[10000, 0] - np.median(ringing)) / np.std(ringing)
    white = _prewhitened(ringing)[:, 0]
    sigma = 1.4826 * np.median(np.abs(white - np.median(white)))
    assert raw < 3.0
    assert sigma == pytest.approx(0.01, rel=0.05)
    assert white[10000 - KINK_AR_ORDER] == pytest.approx(0.2, abs=0.03)


def one_train_row(site, record, direction):
    """The one row `process` gives for a record of one 8-axle train (asserted: its
    direction and its 8 axles)."""
    from movingforce.field.process import process

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        rows = process(mf.load_scenario(site), record)
    assert len(rows) == 1
    assert rows[0]["direction"] == direction and rows[0]["axles"] == 8
    return rows[0]


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["left_to_right", "right_to_left"])
def test_process_weighs_a_stringer_train_each_way(tmp_path, direction):
    """Oracle: the simulated train - process on a rail site with no [vehicle] and no
    detectors finds the 8-axle train as one vehicle with its direction and axles, speed
    within 2%, and weighs it: gross within 1% (the record is a finer model's)."""

    beam, time, values, positions, speed, offsets, weights = train_record("stringer",
                                                                         direction)
    names = ["RL", "V1", "V2", "RR"]
    mf.write_record(tmp_path / "r.csv", mf.Record(time, values, tuple(names), "mixed"))
    site = tmp_path / "site.toml"
    site.write_text(
        f"[bridge]\nspan = {beam.span}\nflexural_rigidity = {beam.flexural_rigidity}\n"
        f"mass_per_length = {beam.mass_per_length}\nmodes = 4\ndamping_ratio = 0.03\n\n"
        f"[sensors]\nquantities = {list(QUANTITIES)}\npositions = {list(positions)}\n"
        f"names = {names}\n\n[axle_detection]\nsensors = {names}\n\n"
        "[traffic]\nkind = 'rail'\n\n[record]\nsampling_rate = 1024.0\n".replace("'", '"'))
    row = one_train_row(site, tmp_path / "r.csv", direction)
    assert row["speed"] == pytest.approx(speed, rel=0.02)
    assert row["gross_weight"] == pytest.approx(weights.sum(), rel=0.01)


class _Stream:
    """A record stream (field.process.RecordStream's interface) over arrays, in chunks."""

    def __init__(self, scenario, time, values, chunk=200):
        self.scenario, self.time, self.values, self.chunk = scenario, time, values, chunk
        self.path = "memory"

    def chunks(self):
        for start in range(0, self.time.size, self.chunk):
            stop = start + self.chunk
            yield self.time[start:stop], self.values[start:stop], None


def stream_site(min_speed=10.0):
    return mf.scenario_from_dict({
        "bridge": {"span": SPAN, "flexural_rigidity": 1.03 * EI, "mass_per_length": MU,
                   "modes": 4, "damping_ratio": 0.015},
        "sensors": {"quantities": list(QUANTITIES), "positions": list(POSITIONS),
                    "names": ["RL", "V1", "V2", "RR"]},
        "axle_detection": {"sensors": ["RL", "V1", "V2", "RR"], "min_speed": min_speed},
        "record": {"sampling_rate": RATE}})


@pytest.mark.slow
def test_blocks_find_each_vehicle_once():
    """Oracle: the simulated layouts - read in blocks of 3 s (each with the longest crossing
    on both sides), two trucks entering 4 s apart, one of them across a block's end, are each
    found once, as the whole record finds them."""
    from movingforce.field.vehicle_finding import find_in_record, find_in_stream

    time, values = record([TWO, dict(FIVE, entry_time=4.4)], duration=7.0)
    scenario = stream_site()
    whole = find_in_record(scenario, time, values)
    blocks, first, last = find_in_stream(_Stream(scenario, time, values), block=3.0)
    assert (first, last) == (time[0], time[-1])
    assert [v.axles for v in blocks] == [v.axles for v in whole] == [2, 5]
    assert [v.index for v in blocks] == [0, 1]
    assert [v.entry_time for v in blocks] == pytest.approx([v.entry_time for v in whole],
                                                           abs=1e-3)


@pytest.mark.slow
def test_finding_in_blocks_holds_memory_bounded():
    """Oracle: bounded memory - the tracemalloc peak of finding vehicles in a noise record
    read in 20 s blocks grows by less than 30% when the record is three times longer."""
    import tracemalloc

    from movingforce.field import vehicle_finding

    scenario = stream_site(min_speed=20.0)
    rng = np.random.default_rng(0)
    peaks = []
    for seconds in (80.0, 240.0):
        time = np.arange(0.0, seconds, 1.0 / RATE)
        values = rng.normal(size=(time.size, 4)) * 1e3
        stream = _Stream(scenario, time, values, chunk=500)
        tracemalloc.start()
        found, _, _ = vehicle_finding.find_in_stream(stream, block=20.0)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        assert found == []
        del values
    assert peaks[1] < 1.3 * peaks[0]


def test_a_channel_s_weak_signatures_are_left_out():
    """Oracle: the static influence line of a moment at x on a simple span, P a (L - x) / L
    then P x (L - a) / L: its slope jumps by (L - x) / L at the left support, -1 under the
    gauge and x / L at the right one. Kinks under SIGNATURE_FLOOR of the channel's strongest
    are left out (the far support of a gauge at 0.05 L), the others kept with these sizes."""
    from movingforce.identification.axle_finding import SIGNATURE_FLOOR, axle_signatures

    beam = Beam(SPAN, EI, MU, modes=4)
    for share in (0.25, 0.05):
        x = share * SPAN
        kept = {round(s.position, 6): s.weight
                for s in axle_signatures(beam, ("bending_moment",), (x,))}
        expected = {0.0: 1.0 - share, round(x, 6): -1.0, SPAN: share}
        expected = {p: w for p, w in expected.items() if abs(w) >= SIGNATURE_FLOOR}
        assert kept.keys() == expected.keys()
        for position, weight in expected.items():
            assert kept[position] == pytest.approx(weight, rel=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["left_to_right", "right_to_left"])
def test_strain_gauges_in_one_panel_of_a_continuous_stringer_find_the_train(tmp_path,
                                                                            direction):
    """Oracle: the simulated train - a rail stringer continuous over six 4.17 m panels,
    three strain gauges 1 m apart in the third (their kinks only under themselves: a
    continuous beam's moment line has no kink at its piers), 1024 Hz, 1% noise, offsets:
    process with an empty [axle_detection] finds the 8-axle train in its direction, every
    axle, speed within 0.5%, gross within 2% (12 modes simulated, 6 and another damping
    identify)."""

    spans, offsets = [4.17] * 6, [0.0, 2.5, 15.0, 17.5, 22.0, 24.5, 37.0, 39.5]
    positions = [2 * 4.17 + 1.085, 2 * 4.17 + 2.085, 2 * 4.17 + 3.085]
    data = {"bridge": {"spans": spans, "flexural_rigidity": 5e8, "mass_per_length": 800.0,
                       "damping_ratio": 0.02, "modes": 12},
            "sensors": {"quantity": "strain", "positions": positions,
                        "neutral_axis_distance": 0.2},
            "vehicle": {"speed": 20.0, "axle_offsets": offsets, "entry_time": 1.0,
                        "model": "forces", "axle_weights": [8e4] * 8, "direction": direction},
            "record": {"sampling_rate": 1024.0, "duration": 2.0 + (25.02 + 39.5) / 20.0},
            "traffic": {"kind": "rail"}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        sim = mf.simulate(mf.scenario_from_dict(data))
    values = sim.record.values.copy()
    peak = np.abs(values).max(axis=0)
    values += (np.random.default_rng(2).normal(size=values.shape) * 0.01 + 0.05) * peak
    names = ("S1", "S2", "S3")
    mf.write_record(tmp_path / "r.csv", mf.Record(sim.record.time, values, names, "strain"))
    site = tmp_path / "site.toml"
    site.write_text(
        f"[bridge]\nspans = {spans}\nflexural_rigidity = 5e8\nmass_per_length = 800.0\n"
        f"modes = 6\ndamping_ratio = 0.04\n\n[sensors]\nquantity = 'strain'\n"
        f"positions = {positions}\nneutral_axis_distance = 0.2\nnames = {list(names)}\n\n"
        "[axle_detection]\n\n[traffic]\nkind = 'rail'\n\n[record]\nsampling_rate = 1024.0\n"
        .replace("'", '"'))
    row = one_train_row(site, tmp_path / "r.csv", direction)
    assert row["speed"] == pytest.approx(20.0, rel=0.005)
    assert row["gross_weight"] == pytest.approx(6.4e5, rel=0.02)


def test_kept_detection_statistic_is_the_whole_pass_after_masks():
    """Oracle: the detection's statistic computed afresh from the masked scores. The one kept
    across masks recomputes only the entries whose (widened) readings a mask cleared: at
    every grid speed, both directions, the coarse and the fine widening, it must be the same
    numbers, however the masks fall (at the record's ends, overlapping, at several places)."""
    from movingforce.identification.axle_finding import (
        AXLE_RULES,
        COARSE,
        SPEED_RATIO,
        Signature,
        _Detector,
    )

    rng = np.random.default_rng(3)
    span, size, interval = 12.0, 400, 0.004
    time = np.arange(size) * interval
    places = [Signature(c, x, 1, 1.0) for c, x in enumerate((0.0, 1.5, span))]
    scores = rng.normal(size=(len(places), size))
    scores[:, rng.integers(0, size, 12)] += 8.0  # spikes: the statistic passes PRESENCE_Z
    speeds = np.exp(np.arange(np.log(3.0), np.log(50.0), np.log(SPEED_RATIO)))
    kept = _Detector(time, scores.copy(), places, span, speeds, AXLE_RULES["road"])
    grids = [(np.arange(0, speeds.size, COARSE), SPEED_RATIO ** COARSE),
             (np.arange(0, speeds.size, 7), SPEED_RATIO)]
    for direction in (1, -1):
        for indices, ratio in grids:
            kept.grid_rows(direction, indices, ratio)  # kept before any mask
    for direction, speed, entries in [(1, 17.0, [0.2, 0.5]), (-1, 31.0, [0.0]),
                                      (1, 5.0, [1.55, 1.56]), (-1, 9.0, [-0.5, 0.9])]:
        kept.mask(direction, speed, entries)
        fresh = _Detector(time, kept.scores.copy(), places, span, speeds, AXLE_RULES["road"])
        for d in (1, -1):
            for indices, ratio in grids:
                rows = kept.grid_rows(d, indices, ratio)
                whole = fresh.statistics(d, speeds[indices], ratio=ratio)
                assert np.array_equal(np.stack([r[0] for r in rows]), whole)
                assert [r[2] for r in rows] == list(whole.max(axis=1))
                assert [r[3] for r in rows] == list(whole.argmax(axis=1))


def test_levenberg_marquardt_reaches_known_minima_inside_and_on_its_bounds():
    """Oracle: closed forms. A linear least-squares problem's minimum is the normal
    equations' solution; Rosenbrock's residuals (x0 - 1, 10 (x1 - x0^2)) vanish at (1, 1)
    only; a minimum outside the box is at the bounds the descent meets ((0.5, 0.5) for the
    residuals (x0 - 2, x1 - 3) in [0, 0.5] x [0, 0.5]: each its own coordinate's)."""
    from movingforce.identification.axle_finding import _levenberg_marquardt

    rng = np.random.default_rng(7)
    A, b = rng.normal(size=(40, 3)), rng.normal(size=40)
    x = _levenberg_marquardt(lambda x: A @ x - b, lambda x: A, np.zeros(3),
                             np.full(3, -10.0), np.full(3, 10.0), xtol=1e-10, ftol=1e-14)
    np.testing.assert_allclose(x, np.linalg.solve(A.T @ A, A.T @ b), atol=1e-8)

    def rosenbrock(x):
        return np.array([x[0] - 1.0, 10.0 * (x[1] - x[0] ** 2)])

    def rosenbrock_jacobian(x):
        return np.array([[1.0, 0.0], [-20.0 * x[0], 10.0]])

    x = _levenberg_marquardt(rosenbrock, rosenbrock_jacobian, np.array([-1.2, 1.0]),
                             np.full(2, -2.0), np.full(2, 2.0), xtol=1e-12, ftol=1e-14,
                             max_nfev=500)
    np.testing.assert_allclose(x, [1.0, 1.0], atol=1e-6)

    x = _levenberg_marquardt(lambda x: x - np.array([2.0, 3.0]), lambda x: np.eye(2),
                             np.array([0.1, 0.1]), np.zeros(2), np.full(2, 0.5), xtol=1e-12)
    np.testing.assert_allclose(x, [0.5, 0.5], atol=1e-12)


def test_last_sweep_starts_from_the_fitted_axles_without_their_own_detections():
    """Oracle: the rules' geometry. A candidate closer to a fitted axle than half the
    closest spacing (0.4 m of a road vehicle's 0.8 m: 0.02 s at 20 m/s) is that axle's
    detection and is left out; one farther away is kept, after the fitted axles, which
    rank first (infinite strength)."""
    from movingforce.identification.axle_finding import AXLE_RULES, VehicleFit, _refitted_pool

    fit = VehicleFit(1, 20.0, np.array([1.0, 1.2]), np.array([5e4, 9e4]), None, 0.0, 0, 0.0,
                     0.0, {})
    candidates = np.array([0.995, 1.019, 1.021, 1.205, 1.5])
    strengths = np.array([9.0, 4.0, 5.0, 8.0, 6.0])
    entries, ranks = _refitted_pool(fit, candidates, strengths, AXLE_RULES["road"])
    np.testing.assert_array_equal(entries, [1.0, 1.2, 1.021, 1.5])
    np.testing.assert_array_equal(ranks, [np.inf, np.inf, 5.0, 6.0])
