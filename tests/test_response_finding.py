"""Vehicles found from their whole response where the axles' kinks are below the noise
(identification/response_finding.py): a 600 t, 30-axle goods train on a 47 m span read by
strain and deflection gauges at 100 Hz, where each axle's kink is a few hundredths of the
noise of a second difference.

Every record here is simulated with 6 modes and 1.5% damping and identified with 4 modes and
3% damping (no inverse crime); the oracles are the simulated train (its direction, speed and
gross) and, for the direction, the symmetry of the gauges.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest

import movingforce as mf
from movingforce.identification.axle_finding import find_vehicles
from movingforce.identification.response_finding import DIRECTION_CHI2, find_by_response
from movingforce.model.bridge import Beam
from scenarios import field_record

SPAN, EI, MU, SPEED, RATE = 47.0, 1e11, 8000.0, 15.0, 100.0
#: A Co-Co locomotive and six four-axle wagons, 196 kN an axle.
OFFSETS = [0.0, 2.0, 4.0, 14.0, 16.0, 18.0] + [
    22.0 + 15.0 * w + d for w in range(6) for d in (0.0, 1.8, 11.0, 12.8)]
GROSS = 30 * 196e3
SPREAD = (11.75, 23.5, 35.25)
GAUGES = ("displacement", "strain", "strain", "strain")


@functools.cache
def train(direction: str, positions=(23.5, *SPREAD), seed: int = 5, quantities=GAUGES,
          rate: float = RATE):
    """(time, values) of the train crossing with 2 s of quiet before and after, noise 1% of
    each channel's peak, an offset (5% of the peak) and a drift (2% over the record); gauges
    reading ``quantities`` at ``positions`` (m), ``rate`` Hz."""
    data = {"bridge": {"span": SPAN, "flexural_rigidity": EI, "mass_per_length": MU,
                       "damping_ratio": 0.015, "modes": 6},
            "sensors": {"quantities": list(quantities), "positions": list(positions),
                        "neutral_axis_distance": 2.5},
            "vehicle": {"speed": SPEED, "axle_offsets": OFFSETS, "entry_time": 2.0,
                        "model": "forces", "axle_weights": [196e3] * 30,
                        "direction": direction},
            "record": {"sampling_rate": rate,
                       "duration": 4.0 + (SPAN + OFFSETS[-1]) / SPEED},
            "traffic": {"kind": "rail"}}
    return field_record(data, seed)


def identifying_beam(rigidity=EI):
    return Beam(SPAN, rigidity, MU, modes=4, damping_ratio=0.03)


@pytest.mark.parametrize("direction", ["left_to_right", "right_to_left"])
def test_a_long_train_read_by_strain_gauges_is_found_each_way(direction):
    """Oracle: the simulated train - the kinks find nothing, the whole response finds one
    vehicle in its direction (determined: the gauges at 0.25, 0.5 and 0.75 L see it pass at
    different times), speed within 0.5%, its spread covering the error at 3 sigma, gross within
    1.5% (the dynamics of 6 modes identified with 4), and the entry within one load grid step
    (a tenth of the crossing) of the first axle's."""
    time, values = train(direction)
    positions = (23.5, *SPREAD)
    fits = find_by_response(identifying_beam(), time, values, GAUGES, positions, (2.5,) * 4,
                            min_spacing=1.2, max_length=750.0)
    assert len(fits) == 1
    fit = fits[0]
    assert fit.direction == (1 if direction == "left_to_right" else -1)
    assert fit.direction_determined and fit.direction_ratio >= DIRECTION_CHI2
    assert fit.speed == pytest.approx(SPEED, rel=0.005)
    assert abs(fit.speed - SPEED) <= 3 * fit.speed_std
    assert fit.loads.sum() == pytest.approx(GROSS, rel=0.015)
    assert fit.entries[0] == pytest.approx(2.0, abs=0.1 * SPAN / SPEED)
    assert not fit.at_limit


def test_the_gross_scales_with_the_model_s_rigidity():
    """Oracle: statics - a strain or deflection reads P / EI, so a model 3% stiffer weighs
    the same record 3% heavier (within 1% more, the model error's share), at the same
    speed."""
    time, values = train("left_to_right")
    args = (GAUGES, (23.5, *SPREAD), (2.5,) * 4)
    nominal = find_by_response(identifying_beam(), time, values, *args, min_spacing=1.2,
                               max_length=750.0)[0]
    stiff = find_by_response(identifying_beam(1.03 * EI), time, values, *args,
                             min_spacing=1.2, max_length=750.0)[0]
    assert stiff.loads.sum() / nominal.loads.sum() == pytest.approx(1.03, abs=0.01)
    assert stiff.speed == pytest.approx(nominal.speed, rel=0.003)


def test_gauges_symmetric_about_mid_span_cannot_tell_the_direction():
    """Oracle: symmetry - every gauge at mid-span reads the same influence line either way,
    so both directions fit alike (likelihood ratio below the test's level) and the finding
    says so; speed and gross are still measured."""
    positions = (23.5,) * 4
    time, values = train("left_to_right", positions)
    fits = find_by_response(identifying_beam(), time, values, GAUGES, positions, (2.5,) * 4,
                            min_spacing=1.2, max_length=750.0)
    assert len(fits) == 1
    assert not fits[0].direction_determined
    assert fits[0].speed == pytest.approx(SPEED, rel=0.01)
    assert fits[0].loads.sum() == pytest.approx(GROSS, rel=0.02)
    found = find_vehicles(identifying_beam(), time, values, GAUGES, positions, (2.5,) * 4,
                          traffic="rail")
    assert len(found) == 1 and "direction not determined" in found[0].note


def test_noise_and_drift_alone_are_no_vehicle():
    """Oracle: the null hypothesis - white noise with an offset and a slow drift (no load)
    moves no faster than noise: no event, no vehicle."""
    rng = np.random.default_rng(11)
    time = np.arange(0.0, 60.0, 1.0 / RATE)
    values = (rng.normal(size=(time.size, 4)) * 1e-6 + 3e-5
              + 2e-6 * np.sin(2 * np.pi * time / 120.0)[:, None])
    assert find_by_response(identifying_beam(), time, values, GAUGES, (23.5, *SPREAD),
                            (2.5,) * 4) == []


def test_find_vehicles_weighs_it_with_its_axles_marked_not_resolved():
    """Oracle: the simulated train - find_vehicles on a rail site with kinks only returns the
    train as one vehicle whose note says its axles are not resolved (its load groups stand for
    them), with its speed's spread and no spacing spreads."""
    time, values = train("right_to_left")
    fits = find_vehicles(identifying_beam(), time, values, GAUGES, (23.5, *SPREAD),
                         (2.5,) * 4, traffic="rail")
    assert len(fits) == 1
    fit = fits[0]
    assert fit.direction == -1 and fit.speed == pytest.approx(SPEED, rel=0.005)
    assert "axles not resolved" in fit.note and not fit.unresolved
    vehicle = fit.detected(0, SPAN)
    assert vehicle.usable and vehicle.findings == [fit.note]
    assert np.isfinite(vehicle.speed_std) and np.all(np.isnan(vehicle.offsets_std[1:]))


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["left_to_right", "right_to_left"])
def test_process_weighs_the_train_from_strain_gauges_alone(tmp_path, direction):
    """Oracle: the simulated train - `movingforce process` on a rail site with strain and
    deflection gauges only, no [vehicle] and no detectors, its record's time stamps jittered
    by up to 5% of a step: one row, its direction, speed within 1%, gross within 2%, the
    quality saying the axles are not resolved and the verdict not good."""
    import csv

    from movingforce.cli import main

    time, values = train(direction)
    rng = np.random.default_rng(3)
    jittered = time + rng.uniform(-0.05, 0.05, time.size) / RATE
    names = ["D", "S1", "S2", "S3"]
    mf.write_record(tmp_path / "r.csv", mf.Record(jittered, values, tuple(names), "mixed"))
    site = tmp_path / "site.toml"
    site.write_text(
        f"[bridge]\nspan = {SPAN}\nflexural_rigidity = {EI}\nmass_per_length = {MU}\n"
        "modes = 4\ndamping_ratio = 0.03\n\n"
        f"[sensors]\nquantities = {list(GAUGES)}\npositions = {[23.5, *SPREAD]}\n"
        f"neutral_axis_distance = 2.5\nnames = {names}\n\n"
        f"[axle_detection]\nsensors = {names}\n\n[traffic]\nkind = 'rail'\n\n"
        f"[record]\nsampling_rate = {RATE}\n".replace("'", '"'))
    with warnings.catch_warnings(), pytest.raises(SystemExit) as exit_status:
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        main(["process", str(site), str(tmp_path / "r.csv"), "-o", str(tmp_path / "out.csv")])
    assert exit_status.value.code == 0
    with open(tmp_path / "out.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 1
    row = rows[0]
    assert row["direction"] == direction
    assert float(row["speed"]) == pytest.approx(SPEED, rel=0.01)
    assert float(row["gross_weight"]) == pytest.approx(GROSS, rel=0.02)
    assert "axles not resolved" in row["quality"] and row["verdict"] != "good"


def test_the_fit_is_linear_in_the_record_and_blind_to_offsets():
    """Oracle: linearity - the loads are a linear fit of the readings with each channel's
    offset and drift eliminated, so twice the record (plus another offset and drift) weighs
    twice as much, at the same speed and in the same direction."""
    time, values = train("left_to_right")
    args = (GAUGES, (23.5, *SPREAD), (2.5,) * 4)
    kwargs = dict(min_spacing=1.2, max_length=750.0)
    once = find_by_response(identifying_beam(), time, values, *args, **kwargs)[0]
    peak = np.abs(values).max(axis=0)
    doubled = 2.0 * values - 0.3 * peak + 0.01 * peak * time[:, None] / time[-1]
    twice = find_by_response(identifying_beam(), time, doubled, *args, **kwargs)[0]
    assert twice.direction == once.direction
    assert twice.speed == pytest.approx(once.speed, rel=1e-3)
    assert twice.loads.sum() == pytest.approx(2.0 * once.loads.sum(), rel=2e-3)


def test_mirrored_gauges_see_the_mirrored_crossing():
    """Oracle: the mirror symmetry of a simple span - a crossing left to right read at x is
    one right to left read at L - x: the same record found at the same speed and gross, in the
    other direction."""
    time, values = train("left_to_right")
    positions = (23.5, *SPREAD)
    mirrored = tuple(SPAN - x for x in positions)
    kwargs = dict(min_spacing=1.2, max_length=750.0)
    ahead = find_by_response(identifying_beam(), time, values, GAUGES, positions,
                             (2.5,) * 4, **kwargs)[0]
    back = find_by_response(identifying_beam(), time, values, GAUGES, mirrored, (2.5,) * 4,
                            **kwargs)[0]
    assert (ahead.direction, back.direction) == (1, -1)
    assert back.speed == pytest.approx(ahead.speed, rel=1e-6)
    assert back.loads.sum() == pytest.approx(ahead.loads.sum(), rel=1e-6)


ROAD_SPAN, ROAD_EI, ROAD_MU = 25.0, 2.6581e10, 6067.0
ROAD_GAUGES = (6.25, 12.5, 18.75)
#: (direction, speed m/s, axle offsets m, axle weights N, entry s): two trucks that meet on
#: the span, the second entering 0.4 s after the first, from the other end.
PAIR = (("left_to_right", 24.0, (0.0, 3.6, 4.9), (70e3, 95e3, 95e3), 2.0),
        ("right_to_left", 18.0, (0.0, 4.5), (60e3, 95e3), 2.4))


@functools.cache
def meeting_trucks(pair=PAIR, seed: int = 3, road: int | None = None):
    """(time, values) of ``pair`` read by moment gauges at 0.25, 0.5 and 0.75 L, 100 Hz, 6
    modes and 2% damping, noise 1% of each channel's peak, an offset and a drift. With a
    ``road`` seed the trucks are rigid bodies on springs bouncing on a class B road (their
    axle weights' sum is the mass), else constant forces."""
    if road is None:
        vehicles = [{"speed": v, "axle_offsets": list(o), "entry_time": t, "model": "forces",
                     "axle_weights": list(w), "direction": d} for d, v, o, w, t in pair]
    else:
        vehicles = [{"speed": v, "axle_offsets": list(o), "entry_time": t, "model": "rigid",
                     "mass": sum(w) / 9.80665, "pitch_inertia": 2.0 * sum(w) / 9.80665,
                     "axle_stiffness": 1.2e6, "axle_damping": 1e4, "direction": d}
                    for d, v, o, w, t in pair]
    data = {"bridge": {"span": ROAD_SPAN, "flexural_rigidity": ROAD_EI,
                       "mass_per_length": ROAD_MU, "damping_ratio": 0.02, "modes": 6},
            "sensors": {"quantity": "bending_moment", "positions": list(ROAD_GAUGES)},
            "vehicles": vehicles, "record": {"sampling_rate": 100.0, "duration": 8.0},
            "road": {"profile": "smooth" if road is None else "B", "seed": road or 0}}
    return field_record(data, seed)


def road_beam():
    return Beam(ROAD_SPAN, ROAD_EI, ROAD_MU, modes=4, damping_ratio=0.03)


def road_fits(time, values, claims=()):
    return find_by_response(road_beam(), time, values, ["bending_moment"] * 3, ROAD_GAUGES,
                            claims=claims)


def test_two_trucks_meeting_on_the_span_are_two_vehicles():
    """Oracle: the simulated pair - one vehicle's constant loads leave far more of the
    event unexplained than a vehicle's dynamic loads could; the second vehicle, searched
    with the first fitted alongside, is preferred by the penalised likelihood: two vehicles,
    each in its direction, speed within 1.5%, gross within 3% (6 modes identified with 4)."""
    fits = road_fits(*meeting_trucks())
    assert len(fits) == 2
    for (direction, speed, _, weights, _), fit in zip(
            PAIR, sorted(fits, key=lambda f: -f.direction), strict=True):
        assert fit.direction == (1 if direction == "left_to_right" else -1)
        assert fit.speed == pytest.approx(speed, rel=0.015)
        assert fit.loads.sum() == pytest.approx(sum(weights), rel=0.03)


@pytest.mark.parametrize("road", [None, 1, 2, 3])
def test_one_truck_is_not_split_in_two(road):
    """Oracle: the model-selection limit - a lone truck, its loads constant or bouncing on a
    rough road (``road`` seed), is one vehicle in its direction: a second is kept only off
    the search's limits and, the same way, not as fast as the first (its own dynamic
    loads). The constant loads' speed within 1.5% (a bouncing truck's is biased by a fit of
    constant loads: up to 11% on these roads)."""
    fits = road_fits(*meeting_trucks(PAIR[:1], road=road))
    assert len(fits) == 1 and fits[0].direction == 1
    if road is None:
        assert fits[0].speed == pytest.approx(PAIR[0][1], rel=0.015)


@pytest.mark.parametrize("road", [None, 1, 2, 3])
def test_axles_found_by_their_kinks_are_held_or_replaced_by_the_whole_response(road):
    """Oracle: the likelihood of the whole response - a claim at the truck's own speed and
    axles (as its kinks would give, or 0.5% fast and 20 ms late: within a kink fit's
    error), constant loads or bouncing on a rough road, explains the event within what
    dynamic loads leave: nothing is returned there; a phantom (one axle at a third of the
    speed) does not, and the vehicle found replaces it, the claim of another event (the
    second, 40 s later) left alone."""
    time, values = meeting_trucks(PAIR[:1], road=road)
    direction, speed, offsets, _, entry = PAIR[0]
    true = (1, speed, entry + np.array(offsets) / speed)
    near = (1, 1.005 * speed, entry + 0.02 + np.array(offsets) / (1.005 * speed))
    elsewhere = (1, speed, entry + 40.0 + np.array(offsets) / speed)
    assert road_fits(time, values, claims=[true]) == []
    assert road_fits(time, values, claims=[near]) == []
    phantom = (1, speed / 3, np.array([entry + 0.3]))
    fits = road_fits(time, values, claims=[elsewhere, phantom])
    assert len(fits) == 1 and fits[0].replaces == (1,) and fits[0].direction == 1
    if road is None:
        assert fits[0].speed == pytest.approx(speed, rel=0.015)
