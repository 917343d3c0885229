"""Influence lines measured per lane of a deck (field/influence_lines.py on runs in lanes,
the ``lane`` column of formats/influence_line_files.py, the influence_line method weighing each
vehicle with its lane's lines), on records of the independent grillage
(tests/reference_grillage.py via tests/deck_calibration_cases.py)."""

import functools
import warnings

import numpy as np
import pytest
import scipy.linalg

import deck_calibration_cases as cases
import movingforce as mf
import reference_grillage as reference
from deck_cases import EI, EI_S, GIRDERS, GJ, GJ_S, LANES, MU, NEUTRAL_AXIS, RAYLEIGH, TRACK, L
from movingforce.field.influence_lines import LaneInfluenceLineFit, measure_influence_lines
from movingforce.formats.influence_line_files import read_influence_lines, write_influence_lines
from movingforce.model.influence_lines import InfluenceLines, LaneInfluenceLines

NAMES = tuple(f"S{i + 1}" for i in range(len(GIRDERS)))


def lane_lines(scale=(1.0,) * 5):
    x = np.linspace(0.0, L, 11)
    one = InfluenceLines(x, np.outer(np.sin(np.pi * x / L), np.arange(1, 6)), NAMES, "strain",
                         scale)
    other = InfluenceLines(x - 5.0, 2 * one.values, NAMES, "strain", scale)
    return LaneInfluenceLines(("1", "north"), (one, other))


def test_lines_per_lane_round_trip_through_a_lane_column(tmp_path):
    """Oracle: what is written is read back - a lane column before the positions, the scale
    row shared; a file without the column still reads as lines of no lane."""
    lines = lane_lines((1.0, 1.0, 1.01, 1.0, 1.0))
    path = tmp_path / "il.csv"
    write_influence_lines(lines, path)
    assert path.read_text().splitlines()[0] == "lane,position,S1,S2,S3,S4,S5"
    back = read_influence_lines(path, "strain")
    assert isinstance(back, LaneInfluenceLines) and back.lanes == ("1", "north")
    for a, b in zip(lines.lines, back.lines, strict=True):
        np.testing.assert_allclose(b.positions, a.positions)
        np.testing.assert_allclose(b.values, a.values, rtol=1e-9)
    assert back.scale == lines.scale
    write_influence_lines(lines.lines[0], tmp_path / "old.csv")
    assert isinstance(read_influence_lines(tmp_path / "old.csv", "strain"), InfluenceLines)


@pytest.mark.parametrize("edit, words", [
    (lambda rows: rows[:3] + rows[14:16] + rows[3:14] + rows[16:], "must be together"),
    (lambda rows: rows[:2] + [",1.0" + rows[2][rows[2].index(",", 2):]] + rows[3:],
     "a row without its lane"),
    (lambda rows: rows[:2] + [rows[2].replace(",0,", ",x,", 1)] + rows[3:],
     "column 'position': non-numeric value 'x'"),
])
def test_a_bad_lane_file_is_refused_in_one_line(tmp_path, edit, words):
    path = tmp_path / "il.csv"
    write_influence_lines(lane_lines(), path)
    rows = path.read_text().splitlines()
    path.write_text("\n".join(edit(rows)) + "\n")
    with pytest.raises(mf.ScenarioError, match=words):
        read_influence_lines(path, "strain")


def weigh(lines, vehicle, tail=0.3):
    """(result, static weights) of ``vehicle`` recorded by the reference, weighed with the
    influence_line method and ``lines``."""
    duration = cases.duration_of(vehicle, tail)
    time, strains, weights = cases.reference_record(vehicle, duration)
    scenario = mf.scenario_from_dict({**cases.run_data(vehicle, duration),
                                      **cases.site(1.0, 1.0)})
    scenario = scenario.with_changes(influence_lines=lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        return mf.identify(scenario, mf.measure(time, strains, scenario.sensors),
                           method="influence_line"), weights


def test_lines_of_no_lane_or_of_another_lane_are_refused_on_a_deck():
    """A vehicle on a deck is weighed with its own lane's lines: lines of no lane, or lines
    measured in other lanes only, are refused in one line instead of weighing it with another
    lane's transverse distribution."""
    vehicle = {**cases.THREE_AXLES, "lane": "2"}
    scenario = mf.scenario_from_dict({**cases.run_data(vehicle, 2.0), **cases.site(1.0, 1.0)})
    time = np.arange(201) / cases.RATE
    record = mf.measure(time, 1e-6 * np.random.default_rng(1).normal(size=(time.size, 5)),
                        scenario.sensors)
    for lines, words in ((lane_lines().lines[0], "measured in no lane"),
                         (lane_lines(), "no influence lines were measured in lane '2'")):
        with pytest.raises(mf.IdentificationError, match=words):
            mf.identify(scenario.with_changes(influence_lines=lines), record,
                        method="influence_line", condition=False)


@functools.cache
def fitted():
    """Lines per lane from two runs per lane (14 and 18 m/s) of the two-axle rigid truck."""
    calibration = cases.calibration_runs(cases.site(1.0, 1.0), speeds=(14.0, 18.0))
    return measure_influence_lines([(r.scenario, r.record, tuple(r.axle_weights))
                                    for r in calibration.runs])


@functools.cache
def static_lines(centre):
    """(x (101,), strains (101, 5)): the reference grillage's static response of every gauge
    to a unit axle centred at ``centre`` across (its wheels TRACK apart), solved statically,
    gauge S3 read 3% high as in the records."""
    grillage = reference.Grillage(L, GIRDERS, EI, GJ, EI_S, GJ_S, MU, 32, RAYLEIGH)
    free = grillage.free
    factor = scipy.linalg.cho_factor(grillage.K[np.ix_(free, free)])
    wheels = (centre - TRACK / 2, centre + TRACK / 2)
    x = np.linspace(0.0, L, 101)
    out = []
    for position in x:
        dofs, weights = grillage.loads([position, position], wheels)
        force = np.zeros(grillage.size)
        np.add.at(force, dofs.ravel(), 0.5 * weights.ravel())
        u = np.zeros(grillage.size)
        u[free] = scipy.linalg.cho_solve(factor, force[free])
        loads = [(position, y, 0.5) for y in wheels]
        out.append([grillage.moment(u, L / 2, g, loads) * NEUTRAL_AXIS / EI
                    for g in range(len(GIRDERS))])
    out = np.asarray(out)
    out[:, cases.GAUGE] *= cases.GAUGE_ERROR
    return x, out


@pytest.mark.slow
def test_lines_fitted_per_lane_match_the_grillage_statics_and_weigh_within_two_percent():
    """Oracle: the independent grillage solved statically. The lines fitted from two runs per
    lane (dynamic records at 14 and 18 m/s, the bridge's vibration in them) lie within 5% of
    the lane's largest static ordinate everywhere and 1.5% RMS; weighed with them, a three-axle
    and a five-axle truck in lane 2 and a three-axle truck in lane 1 (not the calibration
    truck) come within 2% gross."""
    fit = fitted()
    assert isinstance(fit, LaneInfluenceLineFit) and fit.influence_lines.lanes == ("1", "2")
    for lane in LANES:
        x, reference_lines = static_lines(lane["centre"])
        measured = fit.influence_lines.of_lane(lane["name"]).at(x)
        peak = np.abs(reference_lines).max()
        assert np.abs(measured - reference_lines).max() < 0.05 * peak
        assert np.sqrt(np.mean((measured - reference_lines) ** 2)) < 0.015 * peak
    for vehicle in ({**cases.THREE_AXLES, "lane": "2"}, {**cases.FIVE_AXLES, "lane": "2"},
                    {**cases.THREE_AXLES, "lane": "1", "speed": 21.0}):
        result, weights = weigh(fit.influence_lines, vehicle)
        assert result.gross_weight == pytest.approx(weights.sum(), rel=0.02)


def test_one_run_per_lane_gives_each_lane_its_own_lines():
    """One crossing per lane of the reference (the truck at 18 m/s, lane 2 right to left): each
    lane's lines come from its own run - lane 1's edge girder S1 reads more than lane 2's, S5
    the other way round, as the grillage's statics say - and lie within 8% of the lane's
    largest static ordinate (one run, less averaging than the slow test's two)."""
    runs = []
    nominal = cases.site(1.0, 1.0)
    for lane in ("1", "2"):
        vehicle = {**cases.TRUCK, "lane": lane, "speed": 18.0}
        duration = cases.duration_of(vehicle, 0.3)
        time, strains, weights = cases.reference_record(vehicle, duration)
        scenario = mf.scenario_from_dict({**cases.run_data(vehicle, duration), **nominal})
        runs.append((scenario, mf.measure(time, strains, scenario.sensors), tuple(weights)))
    fit = measure_influence_lines(runs)
    lines = fit.influence_lines
    assert lines.lanes == ("1", "2") and set(fit.summary()["lanes"]) == {"1", "2"}
    assert lines.of_lane("2").positions[0] < 0 <= lines.of_lane("1").positions[0]
    for lane in LANES:
        x, static = static_lines(lane["centre"])
        measured = lines.of_lane(lane["name"]).at(x)
        assert np.abs(measured - static).max() < 0.08 * np.abs(static).max()
    first, second = (np.abs(lines.of_lane(n).at(np.array([L / 2]))[0]) for n in ("1", "2"))
    assert first[0] > 3 * second[0] and second[-1] > 3 * first[-1]
