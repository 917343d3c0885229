"""Weighing vehicles in lanes on a deck, on records of the independent full grillage
(tests/reference_grillage.py: 32 girder elements per span, integrated directly in time with
Rayleigh damping as a matrix) - never on the package's own records (its deck: 8 modes of a
24-element grillage). Thresholds are a few times the errors benchmarks/bench_deck.py measures
on the same physics."""

import functools
import warnings

import numpy as np
import pytest

import movingforce as mf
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
from movingforce.identification.lanes import find_lane, independent_channels

RATE = 100.0
DURATION = 1.9
EDGES_AND_MIDDLE = (GIRDERS[0], GIRDERS[2], GIRDERS[4])


@functools.cache
def grillage_record(two_lanes: bool):
    """(time, strains on every girder at mid-span, static axle weights) of the truck in lane 1,
    with or without the three-axle train crossing it in lane 2."""
    vehicles = (TRUCK, ONCOMING) if two_lanes else (TRUCK,)
    grillage = reference.Grillage(L, GIRDERS, EI, GJ, EI_S, GJ_S, MU, 32, RAYLEIGH)
    gauges = [(L / 2, g, NEUTRAL_AXIS) for g in range(len(GIRDERS))]
    time, strains, _, weights = reference.simulate_grillage(
        grillage, [reference_vehicle(v) for v in vehicles], gauges, DURATION, RATE, substeps=4)
    return time, strains, weights


def weigh(two_lanes, method, gauges=GIRDERS, **model):
    time, strains, weights = grillage_record(two_lanes)
    vehicles = (TRUCK, ONCOMING) if two_lanes else (TRUCK,)
    scenario = mf.scenario_from_dict(deck_scenario(vehicles, gauges=gauges, rate=RATE,
                                                   duration=DURATION, **model))
    columns = [GIRDERS.index(y) for y in gauges]
    record = mf.measure(time, strains[:, columns], scenario.sensors)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        result = mf.identify(scenario, record, method=method)
    return result, weights


def model_off(data: dict) -> None:
    """A deck scenario (dict) made "the model off" the grillage's record, in place: 3% modal
    damping instead of the Rayleigh pair and the slab 10% soft (the callers choose 6 modes
    instead of 8)."""
    data["bridge"].pop("rayleigh_damping")
    data["bridge"]["damping_ratio"] = 0.03
    for key in ("slab_flexural_rigidity", "slab_torsional_rigidity"):
        data["bridge"]["deck"][key] *= 0.9


@pytest.mark.parametrize("method", ["smoother", "static"])
@pytest.mark.parametrize("gauges", [GIRDERS, EDGES_AND_MIDDLE], ids=["5 girders", "3 girders"])
def test_a_truck_in_its_lane_is_weighed_from_some_girders(method, gauges):
    """The two-axle truck in lane 1: gross within 1%, axles within 2%, with gauges on every
    girder or on the two edge girders and the middle one only (where one equivalent beam could
    not weigh it: the gauges see the lane, not the deck's total moment)."""
    result, weights = weigh(False, method, gauges)
    assert result.gross_weight == pytest.approx(weights.sum(), rel=0.01)
    np.testing.assert_allclose(result.axle_weights, weights, rtol=0.02)
    (vehicle,) = result.summary()["vehicles"]
    assert vehicle["lane"] == "1" and vehicle["gross_weight"] == result.gross_weight


@pytest.mark.parametrize("method", ["smoother", "static"])
def test_two_vehicles_in_two_lanes_are_weighed_jointly(method):
    """The truck (lane 1) and a three-axle train (lane 2, right to left) cross at mid-span:
    identified together, each gross within 1% and every axle within 3%; the summary lists both
    vehicles with their lanes."""
    result, weights = weigh(True, method)
    listed = result.summary()["vehicles"]
    assert [v["lane"] for v in listed] == ["1", "2"]
    assert [v["direction"] for v in listed] == ["left_to_right", "right_to_left"]
    for vehicle, axles in zip(listed, (slice(0, 2), slice(2, 5)), strict=True):
        assert vehicle["gross_weight"] == pytest.approx(weights[axles].sum(), rel=0.01)
    np.testing.assert_allclose(result.axle_weights, weights, rtol=0.03)


def test_static_weighs_with_a_model_a_little_off_as_its_stiffness_says():
    """No inverse crime and a model that is not the record's: 6 modes instead of 8, 3% modal
    damping instead of the Rayleigh pair, the slab 10% soft. The static method still weighs the
    truck within 1.5%; with girders 2% too stiff every weight comes out about 2% heavy (a strain
    is M d / EI: the error the stiffness makes, and no more)."""
    time, strains, weights = grillage_record(False)
    data = deck_scenario((TRUCK,), rate=RATE, duration=DURATION, modes=6)
    model_off(data)
    off = mf.scenario_from_dict(data)
    stiff = mf.scenario_from_dict(deck_scenario((TRUCK,), rate=RATE, duration=DURATION,
                                                rigidity_scale=1.02))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        soft_slab = mf.identify(off, mf.measure(time, strains, off.sensors), method="static")
        heavy = mf.identify(stiff, mf.measure(time, strains, stiff.sensors), method="static")
    assert soft_slab.gross_weight == pytest.approx(weights.sum(), rel=0.015)
    np.testing.assert_allclose(heavy.axle_weights / weights, 1.02, atol=0.01)


@functools.cache
def offset_record():
    """(time, strains, static weights) of the truck driven 0.5 m off the centre of lane 1."""
    grillage = reference.Grillage(L, GIRDERS, EI, GJ, EI_S, GJ_S, MU, 32, RAYLEIGH)
    gauges = [(L / 2, g, NEUTRAL_AXIS) for g in range(len(GIRDERS))]
    time, strains, _, weights = reference.simulate_grillage(
        grillage, [reference_vehicle({**TRUCK, "transverse_offset": 0.5})], gauges, DURATION,
        RATE, substeps=4)
    return time, strains, weights


def test_the_lane_and_offset_come_from_the_transverse_distribution():
    """Two lanes running the same way, the truck declared in the wrong one: from the edge
    girders and the middle one only (1% noise), identify(find_lanes=True) puts it in lane 1,
    0.5 m off its centre to within 0.1 m (the issue's target: 0.25 m), and weighs it there
    within 1%."""
    time, strains, weights = offset_record()
    data = deck_scenario(({**TRUCK, "lane": "2"},), gauges=EDGES_AND_MIDDLE, rate=RATE,
                         duration=DURATION)
    data["lanes"][1]["direction"] = "left_to_right"
    scenario = mf.scenario_from_dict(data)
    columns = [GIRDERS.index(y) for y in EDGES_AND_MIDDLE]
    record = mf.measure(time, strains[:, columns], scenario.sensors, noise_percent=1.0, seed=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        result = mf.identify(scenario, record, method="static", find_lanes=True)
    (vehicle,) = result.summary()["vehicles"]
    assert vehicle["lane"] == "1"
    assert vehicle["transverse_offset"] == pytest.approx(0.5, abs=0.1)
    assert vehicle["lane_misfits"]["2"] > 10 * vehicle["lane_misfits"]["1"]
    assert result.gross_weight == pytest.approx(weights.sum(), rel=0.01)


@functools.cache
def offset_strains(offset: float):
    """(time, strains on the edge girders and the middle one at mid-span) of the truck driven
    ``offset`` (m) off the centre of lane 1 on the independent grillage."""
    grillage = reference.Grillage(L, GIRDERS, EI, GJ, EI_S, GJ_S, MU, 32, RAYLEIGH)
    gauges = [(L / 2, g, NEUTRAL_AXIS) for g in (0, 2, 4)]
    time, strains, _, _ = reference.simulate_grillage(
        grillage, [reference_vehicle({**TRUCK, "transverse_offset": offset})], gauges, DURATION,
        RATE, substeps=4)
    return time, strains


@pytest.mark.parametrize("offset", [0.5, -0.4, 0.0])
def test_the_offsets_spread_covers_its_error_with_the_model_off(offset):
    """The offset's standard error counts the deck's uncertain slab as well as the noise: on
    the independent grillage's record (1% noise, edge and middle girders), with the model
    matched and with it off (6 modes, 3% damping, the slab 10% soft, which moves the offset by
    up to about 2 cm while the noise alone gives a few mm), the error is within 2 standard
    errors; and the model matched, the spread stays a few cm at most."""
    time, strains = offset_strains(offset)
    for off in (False, True):
        data = deck_scenario((TRUCK,), gauges=EDGES_AND_MIDDLE, rate=RATE, duration=DURATION,
                             modes=6 if off else 8)
        if off:
            model_off(data)
        scenario = mf.scenario_from_dict(data)
        record = mf.measure(time, strains, scenario.sensors, noise_percent=1.0, seed=2)
        fit = find_lane(scenario, record)
        assert fit.lane == "1"
        assert 0 < fit.offset_std < 0.04
        assert abs(fit.transverse_offset - offset) <= 2 * fit.offset_std


def test_the_offset_is_blind_to_the_gauges_zeros_and_drifts():
    """Invariance: the offset fits a baseline (offset and linear drift) per gauge with the
    axle loads, so zeros of +-0.3 microstrain on the edge girders (2% of the largest peak,
    about what conditioning leaves of a gauge's zero when it is a few times the noise) and a
    drift change neither the offset nor its spread. Fitted without them, the girders'
    differing zeros read as the load shifted across: 4 to 7 cm here, up to 2 spreads."""
    time, strains = offset_strains(0.5)
    scenario = mf.scenario_from_dict(deck_scenario((TRUCK,), gauges=EDGES_AND_MIDDLE,
                                                   rate=RATE, duration=DURATION))
    record = mf.measure(time, strains, scenario.sensors, noise_percent=1.0, seed=2)
    fit = find_lane(scenario, record)
    baseline = np.array([0.3e-6, 0.0, -0.3e-6]) + np.outer(time / time[-1], [0.0, 0.2e-6, 0.1e-6])
    moved = find_lane(scenario, mf.Record(record.time, record.values + baseline, record.names,
                                          record.quantity))
    assert fit.lane == moved.lane == "1"
    assert abs(fit.transverse_offset - 0.5) < fit.offset_std
    assert moved.transverse_offset == pytest.approx(fit.transverse_offset, abs=1e-3)
    assert moved.offset_std == pytest.approx(fit.offset_std, rel=0.02)


def test_independent_channels_count_the_residuals_patterns():
    """Limits of the participation ratio: l channels of equal independent noise count about
    l, one pattern shared by all (any scales) counts 1, two independent patterns on disjoint
    equal halves count 2."""
    rng = np.random.default_rng(3)
    assert independent_channels(rng.standard_normal((20000, 5))) == pytest.approx(5, rel=0.01)
    pattern = rng.standard_normal((500, 1))
    assert independent_channels(pattern * [1.0, -2.0, 0.5]) == pytest.approx(1.0)
    halves = np.hstack([pattern * [1.0, 1.0], rng.standard_normal((500, 1)) * [1.0, 1.0]])
    assert independent_channels(halves) == pytest.approx(2.0, rel=0.1)


def test_find_lane_needs_a_deck_with_lanes():
    data = deck_scenario((TRUCK,), rate=RATE, duration=DURATION)
    data["bridge"].pop("deck")
    data["bridge"]["flexural_rigidity"] = 5 * EI
    data.pop("lanes")
    data["sensors"].pop("transverse_positions")
    data["vehicles"][0].pop("lane")
    beam = mf.scenario_from_dict(data)
    with pytest.raises(mf.ScenarioError, match="needs a deck with \\[\\[lanes\\]\\]"):
        find_lane(beam, None)


def test_a_sections_girders_are_read_through_the_statics_of_the_whole_deck():
    """The combination the modal methods read a section's girder gauges by: on all five
    girders the mean strain, whose static response to a unit load anywhere across the deck is
    the simply supported beam's moment over the five girders (statics: the girders' moments
    add up to it whatever the slab); on the edge girders and the middle one the ungauged
    girders are interpolated linearly (weights 1.5, 2, 1.5 of 5)."""
    from movingforce.identification.observations import section_shares, section_totals

    for gauges, expected in ((GIRDERS, [0.2] * 5), (EDGES_AND_MIDDLE, [0.3, 0.4, 0.3])):
        scenario = mf.scenario_from_dict(deck_scenario((TRUCK,), gauges=gauges, rate=RATE,
                                                       duration=DURATION))
        sensors = scenario.sensors
        combination, kinds = section_totals(scenario.bridge, sensors.quantities,
                                            sensors.positions, sensors.neutral_axis_distances)
        np.testing.assert_allclose(combination, [expected], atol=1e-12)
        assert kinds == ("strain",)
    scenario = mf.scenario_from_dict(deck_scenario((TRUCK,), rate=RATE, duration=DURATION))
    deck, sensors = scenario.bridge.deck, scenario.sensors
    combination, _ = section_totals(scenario.bridge, sensors.quantities, sensors.positions,
                                    sensors.neutral_axis_distances)
    a = np.array([3.0, 8.0, 12.5, 20.0])[:, None]
    y = np.array([0.0, 2.1, 5.5, 9.0, 11.0])[None, :]
    strains = deck.static_responses(sensors.quantities, sensors.positions, GIRDERS, a, y,
                                    sensors.neutral_axis_distances) @ combination[0]
    beam = np.minimum(a, L - a) / 2 * NEUTRAL_AXIS / EI / len(GIRDERS)
    np.testing.assert_allclose(strains, np.broadcast_to(beam, strains.shape), rtol=2e-3)
    shares = section_shares(scenario.bridge, sensors.quantities, sensors.positions,
                            sensors.neutral_axis_distances)
    np.testing.assert_allclose(shares @ shares.T, np.eye(len(GIRDERS) - 1), atol=1e-12)
    np.testing.assert_allclose(shares @ combination[0], 0.0, atol=1e-12)
    beam = mf.Beam(L, 5 * EI, MU, modes=4)
    assert section_totals(beam, ("strain",) * 2, (L / 2, L / 2), (0.7, 0.7)) is None


def test_the_smoother_weighs_on_a_deck_whose_model_is_off():
    """6 modes instead of 8, 3% modal damping instead of the Rayleigh pair, the slab 10% soft:
    the smoother reads the section through its total moment (statics) and its shares across
    the girders, these with the slow error the constant-load fit leaves in them, and weighs
    the truck within 2% gross and 3% per axle (read girder by girder, the transverse
    mismatch was explained by forces that swing: +3.2% gross)."""
    time, strains, weights = grillage_record(False)
    data = deck_scenario((TRUCK,), rate=RATE, duration=DURATION, modes=6)
    model_off(data)
    off = mf.scenario_from_dict(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        result = mf.identify(off, mf.measure(time, strains, off.sensors), method="smoother",
                             check_kinematics=False)
    assert result.details["share_correlation_time"] > 5  # the shares' error is slow
    assert result.gross_weight == pytest.approx(weights.sum(), rel=0.02)
    np.testing.assert_allclose(result.axle_weights, weights, rtol=0.03)


@functools.cache
def split_record():
    """(time, strains, static weights) of a two-axle load pair with 55% and 40% of its axles'
    forces on the left wheels (lane 1)."""
    grillage = reference.Grillage(L, GIRDERS, EI, GJ, EI_S, GJ_S, MU, 32, RAYLEIGH)
    gauges = [(L / 2, g, NEUTRAL_AXIS) for g in range(len(GIRDERS))]
    vehicle = {**reference_vehicle(SPLIT), "left_shares": [0.55, 0.40]}
    time, strains, _, weights = reference.simulate_grillage(grillage, [vehicle], gauges,
                                                            DURATION, RATE, substeps=4)
    return time, strains, weights


SPLIT = {"lane": "1", "speed": 20.0, "entry_time": 0.1, "axle_offsets": [0.0, 5.0],
         "model": "forces", "axle_weights": [60000.0, 110000.0]}


@pytest.mark.parametrize("gauges", [GIRDERS, EDGES_AND_MIDDLE, (GIRDERS[2],)],
                         ids=["5 girders", "3 girders", "1 girder"])
def test_wheel_loads_come_from_the_gauges_across_the_deck(gauges):
    """Axles loading their left wheels with 55% and 40% (1% noise): identify's vehicle
    summary splits every axle within 1.5 points of its share, left + right its weight, and
    calls the split determined; from one girder it cannot be told: half each, undetermined."""
    time, strains, weights = split_record()
    scenario = mf.scenario_from_dict(deck_scenario((SPLIT,), gauges=gauges, rate=RATE,
                                                   duration=DURATION))
    columns = [GIRDERS.index(y) for y in gauges]
    record = mf.measure(time, strains[:, columns], scenario.sensors, noise_percent=1.0, seed=3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        result = mf.identify(scenario, record, method="static")
    (vehicle,) = result.summary()["vehicles"]
    wheels = vehicle["wheel_loads"]
    for wheel, weight in zip(wheels, result.axle_weights, strict=True):
        assert wheel["left"] + wheel["right"] == pytest.approx(weight, rel=1e-12)
    if len(gauges) == 1:
        assert not any(w["determined"] for w in wheels)
        assert all(w["left_share"] == 0.5 and w["left_share_std"] == np.inf for w in wheels)
        return
    np.testing.assert_allclose([w["left_share"] for w in wheels], [0.55, 0.40], atol=0.015)
    assert all(w["determined"] and w["left_share_std"] < 0.01 for w in wheels)


def test_a_truck_off_its_lane_centre_on_a_16_m_deck_is_found_and_weighed():
    """A 16 m deck, the truck 0.5 m off the centre of lane 1, gauges on the edge girders and
    the middle one, the model off (6 modes, 3% damping, the slab 10% soft): the default
    method with find_lanes puts it in lane 1 within 0.1 m of its offset (the issue's target:
    0.25 m) and weighs it within 2%. The offset's spread counts the slab's uncertainty (which
    moves the offset by about 2 cm, the noise a few mm), so it covers the error."""
    span, duration = 16.0, 1.5
    grillage = reference.Grillage(span, GIRDERS, EI, GJ, EI_S, GJ_S, MU, 32, RAYLEIGH)
    gauges = [(span / 2, g, NEUTRAL_AXIS) for g in (0, 2, 4)]
    time, strains, _, weights = reference.simulate_grillage(
        grillage, [reference_vehicle({**TRUCK, "transverse_offset": 0.5})], gauges, duration,
        RATE, substeps=4)
    data = deck_scenario((TRUCK,), gauges=EDGES_AND_MIDDLE, rate=RATE, duration=duration,
                         modes=6, span=span)
    model_off(data)
    scenario = mf.scenario_from_dict(data)
    record = mf.measure(time, strains, scenario.sensors, noise_percent=1.0, seed=4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        result = mf.identify(scenario, record, find_lanes=True, check_kinematics=False)
    (vehicle,) = result.summary()["vehicles"]
    assert vehicle["lane"] == "1"
    assert vehicle["transverse_offset"] == pytest.approx(0.5, abs=0.1)
    assert 0 < vehicle["transverse_offset_std"] < 0.05
    assert abs(vehicle["transverse_offset"] - 0.5) <= 2 * vehicle["transverse_offset_std"]
    assert result.gross_weight == pytest.approx(weights.sum(), rel=0.02)


def test_identify_writes_wheel_forces_on_a_deck_and_refuses_them_on_a_beam(tmp_path, capsys):
    """`identify --wheels` on the example deck: per axle a left and a right column that add up
    to the axle force of `-o` at every sample, split by the summary's left share; on a beam
    the option is one error line, exit status 2."""
    from movingforce.cli import main
    from movingforce.formats.files import read_forces

    def run(args):
        with pytest.raises(SystemExit) as exit_info:
            main(args)
        return exit_info.value.code

    assert run(["example", "deck", "-o", str(tmp_path / "deck")]) == 0
    folder = tmp_path / "deck"
    assert run(["identify", str(folder / "two-trucks.toml"), str(folder / "record.csv"),
                "--method", "static", "-o", str(tmp_path / "f.csv"), "--wheels",
                str(tmp_path / "w.csv"), "--json", str(tmp_path / "s.json")]) == 0
    _, forces = read_forces(tmp_path / "f.csv")
    wheels = np.genfromtxt(tmp_path / "w.csv", delimiter=",", skip_header=1)[:, 1:]
    assert (tmp_path / "w.csv").read_text().startswith("time,axle_1_left,axle_1_right,axle_2")
    np.testing.assert_allclose(wheels[:, 0::2] + wheels[:, 1::2], forces, rtol=1e-9)
    import json

    summary = json.loads((tmp_path / "s.json").read_text())
    shares = [w["left_share"] for v in summary["vehicles"] for w in v["wheel_loads"]]
    on = np.isfinite(forces)
    np.testing.assert_allclose(wheels[:, 0::2][on], (forces * shares)[on], rtol=1e-6)
    beam = tmp_path / "beam.toml"
    beam.write_text('[bridge]\nspan = 20.0\nflexural_rigidity = 1e10\nmass_per_length = 8000.0\n'
                    '[sensors]\nquantity = "displacement"\npositions = [10.0]\n'
                    '[[vehicles]]\nspeed = 20.0\naxle_offsets = [0.0]\nmodel = "forces"\n'
                    'axle_weights = [50000.0]\n')
    capsys.readouterr()
    code = run(["identify", str(beam), str(folder / "record.csv"), "-o",
                str(tmp_path / "g.csv"), "--wheels", str(tmp_path / "v.csv")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--wheels needs a deck" in err


def test_a_sections_girders_are_graded_together_weighed_by_what_they_read():
    """Oracle: energies add - the misfit of the mid-span section is its residual energy
    beyond the noise over the energy its five girders read, one value for the section (the
    girders' readings add up to its statics), and so at most its worst girder's own misfit;
    with 1% noise of the largest girder's RMS on every girder, the far girders' residuals are
    mostly noise, and the section grades the fit as the well-read girders do."""
    from movingforce.identification.quality import graded, misfit_beyond_noise

    time, strains, _ = grillage_record(False)
    scenario = mf.scenario_from_dict(deck_scenario((TRUCK,), rate=RATE, duration=DURATION))
    rms = np.sqrt(np.mean(strains**2, axis=0))
    rng = np.random.default_rng(1)
    noisy = strains + 0.01 * rms.max() * rng.standard_normal(strains.shape)
    record = mf.measure(time, noisy, scenario.sensors)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        result = mf.identify(scenario, record, method="static")
    (name, value), = result.misfits.items()
    assert name == "+".join(result.sensor_names)
    energy = np.sum(record.values**2, axis=0)
    excess = np.maximum(result.residuals**2 - result.noise_fractions**2, 0.0)
    assert value == pytest.approx(np.sqrt(energy @ excess / energy.sum()), rel=1e-6)
    assert value <= misfit_beyond_noise(result).max() + 1e-12
    # the noise floor read back: 1% of the largest girder's RMS on each girder; 190 samples
    # give a median of ~93 exponential ordinates, its spread ~6.5% in the RMS: 3 of them
    np.testing.assert_allclose(result.noise_fractions,
                               0.01 * rms.max() / np.sqrt(np.mean(noisy**2, axis=0)), rtol=0.2)
    assert graded(result).max() < 0.03 and result.verdict.startswith("good")
