"""Checks that see what the residual cannot: bad gauges, gain outliers, implausible weights.

Records are the package's simulation of Table 1's vehicle over seven moment gauges (1% noise)
and, for the false-alarm limits and the gain check on few gauges, records of the independent FE
simulator (tests/reference_fe.py: Hermite beam, Rayleigh damping, a half-car with axle masses)
identified with a nominal model whose EI is 5% off.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from functools import cache

import numpy as np
import pytest

import movingforce as mf
from movingforce.cli import main
from movingforce.errors import IdentificationError, MovingForceWarning
from movingforce.field.process import process
from movingforce.formats.files import write_record
from movingforce.identification.quality import (
    SEVERITIES,
    add_finding,
    finding,
    quality_label,
    quality_verdict,
)
from movingforce.identification.sensor_checks import (
    GAIN_TOLERANCE,
    GRAVITY,
    MAX_AXLE_WEIGHT,
    MAX_GROSS_WEIGHT,
    MIN_AXLE_WEIGHT,
    check_weights,
    keep_gauges,
)
from reference_fe import HalfCar, simulate_fe
from scenarios import crossing, noisy, rough_crossing

SPAN, EI, MU = 25.0, 2.6581e10, 6067.0


@cache
def table1_record():
    """Table 1's crossing over seven gauges with 1% noise: (scenario, simulation, record)."""
    scenario, sim = crossing()
    return scenario, sim, noisy(scenario, sim, 1.0, 0)


def altered(record, change):
    values = np.array(record.values, dtype=float)
    change(values)
    return mf.Record(record.time, values, record.names, record.quantity)


def run(scenario, record, **options):
    """identify(), returning the result and the MovingForceWarning messages."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MovingForceWarning)
        result = mf.identify(scenario, record, **options)
    return result, [str(w.message) for w in caught if issubclass(w.category, MovingForceWarning)]


@cache
def fe_case(gauge_count: int):
    """A half-car (17 t body, axle masses) over the FE beam, moments at ``gauge_count`` evenly
    spaced gauges, 2% noise; the nominal scenario has EI 5% high and one guessed damping."""
    gauges = [SPAN * (i + 1) / (gauge_count + 1) for i in range(gauge_count)]
    offsets = (0.0, 4.0)
    vehicle = HalfCar(speed=20.0, offsets=offsets, body_mass=17000.0, pitch_inertia=20000.0,
                      suspension_stiffness=[3e5] * 2, suspension_damping=[5e3] * 2,
                      axle_masses=[700.0] * 2, tyre_stiffness=[1.75e6] * 2, entry_time=0.0)
    fe = simulate_fe((SPAN,), EI, MU, [vehicle], positions=gauges,
                     duration=(SPAN + offsets[-1]) / 20.0 + 0.02, sampling_rate=500.0,
                     damping=((0.02, 3.0), (0.02, 30.0)))
    scenario = mf.scenario_from_dict({
        "bridge": {"span": SPAN, "flexural_rigidity": 1.05 * EI, "mass_per_length": MU,
                   "modes": 3, "damping_ratio": 0.015},
        "sensors": {"quantity": "bending_moment", "positions": gauges},
        "vehicle": {"speed": 20.0, "axle_offsets": list(offsets)},
    })
    return scenario, fe, mf.measure(fe.time, fe.moment, scenario.sensors, noise_percent=2.0,
                                    seed=4)


# --- dead, stuck, clipped, flat gauges: left out, named -------------------------------------

def test_dead_gauge_is_named_left_out_and_the_weights_are_those_without_it():
    """Oracle: the simulated static axle weights (within 1%), and the identification of the
    same record with that gauge removed from the scenario (identical weights): leaving the
    gauge out is exactly identifying without it. Never a NaN residual, never "good"."""
    scenario, sim, record = table1_record()
    dead = altered(record, lambda v: v.__setitem__((slice(None), 2), 0.0))
    result, messages = run(scenario, dead)
    assert any("S3" in m and "dead" in m for m in messages)
    assert "S3" not in result.sensor_names and len(result.residuals) == 6
    summary = result.summary()
    assert set(summary["residuals"]) == {"S1", "S2", "S4", "S5", "S6", "S7"}
    assert all(math.isfinite(r) for r in summary["residuals"].values())
    assert summary["dropped_gauges"] == {"S3": "dead: reads 0 throughout"}
    assert summary["quality"] != "good" and "S3" in summary["verdict"]
    assert np.all(np.abs(result.axle_weights / sim.static_axle_weights - 1) < 0.01)
    keep = [0, 1, 3, 4, 5, 6]
    without = mf.identify(*keep_gauges(scenario, record, keep))
    np.testing.assert_allclose(result.axle_weights, without.axle_weights, rtol=1e-9)
    assert "NaN" not in json.dumps(summary)


@pytest.mark.parametrize("fault, word", [
    (lambda v: v.__setitem__((slice(600, 900), 4), v[600, 4]), "stuck"),
    (lambda v: v.__setitem__((slice(None), 4), np.minimum(v[:, 4], 0.7 * v[:, 4].max())),
     "clipped"),
    (lambda v: v.__setitem__((slice(None), 4), 0.05 * v[:, 4]), "flat"),
    (lambda v: v.__setitem__((slice(None), 4), -v[:, 4]), "wrong sign"),
    (lambda v: v.__setitem__((slice(None), 4), 12.5), "dead"),
])
def test_stuck_clipped_flat_and_constant_gauges_are_left_out(fault, word):
    """Oracle: the fault put into gauge S5 of a clean record - a 0.3 s run of one value
    (stuck), a plateau at 70% of its peak (clipped), 5% of its response (flat, under
    FLAT_RATIO = 20% of the others' through the model), its sign reversed, a constant offset
    (dead); each is named, left out, and the weights stay within 1% of the simulated truth."""
    scenario, sim, record = table1_record()
    result, messages = run(scenario, altered(record, fault), method="static")
    assert any("S5" in m and word in m for m in messages), messages
    assert "S5" not in result.sensor_names
    assert "S5" in result.details["dropped_gauges"]
    assert quality_label(result) == "fair"
    assert np.all(np.abs(result.axle_weights / sim.static_axle_weights - 1) < 0.01)


def test_no_gauge_left_is_one_identification_error():
    """Oracle: the contract - with every gauge dead there is nothing to identify from: one
    IdentificationError line naming the gauges and saying the record carries no load."""
    scenario, _, record = table1_record()
    with pytest.raises(IdentificationError, match="no usable gauge: S1, S2") as error:
        mf.identify(scenario, altered(record, lambda v: v.__setitem__(slice(None), 0.0)))
    assert "no load" in str(error.value) and "\n" not in str(error.value)


# --- gain outliers ---------------------------------------------------------------------------

def test_ten_percent_gain_on_one_of_seven_gauges_is_named():
    """Oracle: the 10% gain put on gauge S2 of a clean record: the check names S2 alone, with
    its gain from the other gauges' prediction within 2 points of 10%, and the verdict says
    suspect - while the residual alone would call it fair at best."""
    scenario, _, record = table1_record()
    result, messages = run(scenario, altered(record, lambda v: v.__setitem__(
        (slice(None), 1), 1.1 * v[:, 1])))
    gains = [item for item in result.details["checks"] if item["check"] == "gauge_gain"]
    assert len(gains) == 1 and gains[0]["gauges"] == ["S2"]
    assert abs(gains[0]["gains"]["S2"] - 1.1) < 0.02
    assert quality_label(result) == "suspect"
    assert quality_verdict(result).startswith("suspect: gauge S2 reads")
    assert any("S2 reads" in m for m in messages)


def test_gain_outlier_on_three_gauges_of_an_independent_model_record(method="smoother"):
    """Oracle: a record of the independent FE simulator (EI of the identifying model 5% off):
    a 10% gain on the middle of three gauges is named (no other), the same record untouched
    gives no finding at all - the global EI error scales every gauge alike."""
    scenario, _, record = fe_case(3)
    clean, _ = run(scenario, record, method=method)
    assert "checks" not in clean.details
    bad, _ = run(scenario, altered(record, lambda v: v.__setitem__((slice(None), 1),
                                                                   1.1 * v[:, 1])), method=method)
    gains = [item for item in bad.details["checks"] if item["check"] == "gauge_gain"]
    assert [item["gauges"] for item in gains] == [["S2"]]
    assert gains[0]["gains"]["S2"] > 1 + GAIN_TOLERANCE


@pytest.mark.parametrize("gauges, faulty, gain", [(3, 0, 1.1), (3, 2, 0.9), (7, 0, 0.9),
                                                   (7, 6, 1.07)])
def test_gain_outlier_on_an_outer_gauge_is_named(gauges, faulty, gain):
    """Oracle: the gain put on an outer gauge of an FE record (the forces absorb most of an
    outer gauge's error, so the first pass alone would miss it): that gauge, and no other, is
    named, its gain within 2.5 points of the truth."""
    scenario, _, record = fe_case(gauges)
    result, _ = run(scenario, altered(record, lambda v: v.__setitem__(
        (slice(None), faulty), gain * v[:, faulty])))
    (item,) = [c for c in result.details["checks"] if c["check"] == "gauge_gain"]
    name = record.names[faulty]
    assert item["gauges"] == [name] and abs(item["gains"][name] - gain) < 0.025


@pytest.mark.parametrize("seed", [0, 1])
def test_no_false_alarm_from_a_bouncing_vehicle_on_three_gauges(seed):
    """Oracle: Table 1's vehicle on a class C road (2% noise), three of its gauges: the
    vehicle's bounce shifts constant-load gains by up to 8%, yet no gauge is at fault - the
    smoother's record has no finding; the static method's finding, if any, says the bounce may
    be the cause."""
    scenario, sim = rough_crossing(seed)
    three = keep_gauges(scenario, noisy(scenario, sim, 2.0, seed), [0, 3, 6])
    smoother, _ = run(*three)
    assert "checks" not in smoother.details
    static, _ = run(*three, method="static")
    assert all("bounced" in c["message"] for c in static.details.get("checks", ()))


def test_two_gauges_that_disagree_are_both_named():
    """Oracle: with two gauges a gain error cannot be pinned on one of them (the ratio is all
    the data says): both are named in one suspect finding."""
    scenario, _, record = fe_case(3)
    two_scenario, two_record = keep_gauges(scenario, record, [0, 2])
    result, _ = run(two_scenario, altered(two_record, lambda v: v.__setitem__(
        (slice(None), 1), 1.15 * v[:, 1])), method="static")
    (item,) = result.details["checks"]
    assert item["gauges"] == ["S1", "S3"] and item["severity"] == "suspect"


@pytest.mark.parametrize("gauges", [3, 7])
def test_no_false_alarm_on_an_independent_model_record_with_EI_5_percent_off(gauges):
    """Oracle: the limits of the brief - a record from another model (FE, axle masses,
    Rayleigh damping, EI 5% off in the identifying model, 2% noise) is healthy: no finding,
    and the weights are within 3% of the FE static axle loads (so no check was needed)."""
    scenario, fe, record = fe_case(gauges)
    result, messages = run(scenario, record)
    assert "checks" not in result.details, result.details.get("checks")
    assert not messages
    assert np.all(np.abs(result.axle_weights / fe.static_axle_loads - 1) < 0.03)


def test_no_false_alarm_on_the_matched_model_record():
    """Oracle: the identifying model made the record (1% noise): every gauge is healthy, the
    weights are right, so there is no finding and the verdict is "good"."""
    scenario, _, record = table1_record()
    result, messages = run(scenario, record)
    assert not messages and "checks" not in result.details
    assert quality_label(result) == "good"
    assert result.summary()["verdict"].startswith("good")


# --- implausible weights ---------------------------------------------------------------------

def test_record_in_kN_m_is_implausible_never_good():
    """Oracle: a record in kN m read as N m is 1000 times small, so are the weights (4 kg per
    axle for Table 1's 4.3 t axles): below MIN_AXLE_WEIGHT, "implausible", naming the axles -
    with a residual as small as the clean record's."""
    scenario, _, record = table1_record()
    result, _ = run(scenario, altered(record, lambda v: v.__itruediv__(1000.0)))
    assert float(np.max(result.residuals)) < 0.03
    assert quality_label(result) == "implausible"
    verdict = quality_verdict(result)
    assert verdict.startswith("implausible: axle 1 weighs 4 kg") and "axle 2" in verdict


@pytest.mark.parametrize("weights, counts, fragments", [
    ([-2000.0, 50e3], [2], ["axle 1 weighs -204 kg (negative)"]),
    ([0.5 * MIN_AXLE_WEIGHT, MIN_AXLE_WEIGHT], [2], ["axle 1 weighs 500 kg"]),
    ([61e3 * GRAVITY, 50e3], [2], ["axle 1 weighs 61.00 t"]),
    ([40e3 * GRAVITY] * 4, [4], ["gross weight 160.00 t"]),
    ([50e3, 50e3, 50e3, -1.0], [2, 2], ["vehicle 2 axle 2 weighs"]),
    ([float("nan"), 50e3], [2], ["axle 1 has no weight"]),
])
def test_implausible_weight_limits(weights, counts, fragments):
    """Oracle: the documented limits - MIN_AXLE_WEIGHT 1 t, MAX_AXLE_WEIGHT 60 t,
    MAX_GROSS_WEIGHT 150 t per vehicle - and the numbering of axles vehicle by vehicle."""
    found = check_weights(weights, counts)
    messages = [item["message"] for item in found]
    assert all(item["severity"] == "implausible" for item in found)
    for fragment in fragments:
        assert any(fragment in m for m in messages), messages


def test_weights_at_the_limits_are_plausible():
    """Oracle: the limits are inclusive: 1 t and 60 t axles, a 150 t vehicle are no finding."""
    assert check_weights([MIN_AXLE_WEIGHT, MAX_AXLE_WEIGHT], [2]) == []
    assert check_weights([MAX_GROSS_WEIGHT / 3] * 3, [3]) == []


# --- the findings structure and the verdict ---------------------------------------------------

class _Result:
    def __init__(self, residuals, checks=()):
        self.residuals = np.asarray(residuals)
        self.details = {"checks": list(checks)} if checks else {}


@pytest.mark.parametrize("residual", [0.001, 0.05, 0.2])
@pytest.mark.parametrize("severity", SEVERITIES)
def test_the_verdict_is_never_good_with_a_finding(residual, severity):
    """Oracle: the contract of quality_verdict - any finding rules out "good"; the gravest
    severity names the verdict (a warning caps it at "fair"), and its message is in it."""
    result = _Result([residual])
    add_finding(result.details, "some_check", severity, "something is off")
    label, verdict = quality_label(result), quality_verdict(result)
    assert label != "good" and "something is off" in verdict
    if severity != "warning":
        assert label == severity and verdict.startswith(severity)
    else:
        assert label == ("fair" if residual < 0.1 else "poor")


def test_verdict_without_findings_is_the_residual_grade():
    """Oracle: GOOD_RESIDUAL 3% and FAIR_RESIDUAL 10% of quality.py."""
    assert quality_verdict(_Result([0.01])).startswith("good")
    assert quality_verdict(_Result([0.05])).startswith("fair")
    assert quality_verdict(_Result([0.2])).startswith("poor")


def test_findings_are_checked():
    """Oracle: the structure's contract - a known severity and a one-line message."""
    with pytest.raises(ValueError, match="severity"):
        finding("x", "bad", "m")
    with pytest.raises(ValueError, match="one line"):
        finding("x", "warning", "two\nlines")


# --- the CLI and process ----------------------------------------------------------------------

def test_identify_cli_lists_the_dropped_gauge_and_the_verdict(tmp_path, capsys):
    """Oracle: the issue's dead-gauge case end to end - the summary prints the gauge as left
    out (no "nan%"), the JSON lists it under dropped_gauges, with no residual and no NaN."""
    scenario, _, record = table1_record()
    path = tmp_path / "rec.csv"
    write_record(path, altered(record, lambda v: v.__setitem__((slice(None), 2), 0.0)))
    toml = tmp_path / "s.toml"
    toml.write_text(mf.example_text("table1"))
    with warnings.catch_warnings(), pytest.raises(SystemExit) as exit_info:
        warnings.simplefilter("ignore", MovingForceWarning)
        main(["identify", str(toml), str(path), "-o", str(tmp_path / "f.csv"),
              "--method", "static", "--json", str(tmp_path / "s.json")])
    out = capsys.readouterr().out
    assert exit_info.value.code == 0
    assert "S3 left out" in out and "nan" not in out.lower()
    assert "quality: fair: gauge S3 left out (dead" in out
    text = (tmp_path / "s.json").read_text()
    summary = json.loads(text)
    assert "NaN" not in text and "S3" not in summary["residuals"]
    assert summary["dropped_gauges"] == {"S3": "dead: reads 0 throughout"}
    assert summary["checks"][0]["check"] == "dead_gauge" and summary["quality"] == "fair"


def test_process_rows_have_a_verdict(fleet, tmp_path):
    """Oracle: the fleet record (package model, 1% noise) divided by 1000 (kN m read as N m):
    every vehicle's row says "implausible" in the verdict column and names its light axle."""
    scenario, sim, _ = fleet
    small = mf.Record(sim.record.time, sim.record.values / 1000.0, sim.record.names,
                      sim.record.quantity, sim.record.axle_signals, sim.record.axle_names)
    path = tmp_path / "small.csv"
    write_record(path, small)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        rows = process(scenario, path, method="static", output=tmp_path / "v.csv")
    assert rows and all(row["verdict"] == "implausible" for row in rows)
    assert all("axle 1 weighs" in row["quality"] for row in rows)
    table = list(csv.DictReader((tmp_path / "v.csv").open()))
    assert [r["verdict"] for r in table] == ["implausible"] * len(rows)


@pytest.mark.parametrize("static_correction", [True, False])
def test_crossing_responses_are_the_whole_windows_on_its_crossing(static_correction):
    """The bridge is at rest until the first axle enters: the unit responses of an operator
    started one sample before are the whole window's there (a causal filter from the same
    zero state), free vibration after the exit included, on a window with quiet time on
    both sides."""
    from movingforce.identification.sensor_checks import crossing_responses
    from movingforce.model.operator import MovingForceOperator

    scenario = mf.example_scenario("table1")
    layout = scenario.vehicle.layout
    time = np.arange(0.0, 6.0, 1e-3) - 1.5  # 1.5 s before the entry at 0
    operator = MovingForceOperator(scenario.bridge, (layout,), time, "bending_moment",
                                   scenario.sensors.positions,
                                   static_correction=static_correction)
    responses, span = crossing_responses(operator)
    rows = np.flatnonzero(operator.occupied)
    assert span.start == rows[0] - 1 and span.stop == rows[-1] + 1 < time.size
    whole = operator.every_axle_responses()[span]
    assert np.all(whole[0] == 0) and np.max(np.abs(whole)) > 0
    np.testing.assert_allclose(responses, whole, rtol=0, atol=1e-12 * np.max(np.abs(whole)))
