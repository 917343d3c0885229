"""Resampling to the model's band: the anti-alias FIR, the rule, the frame's time axis."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

import movingforce as mf
from movingforce.errors import IdentificationError, MovingForceWarning, ScenarioError
from movingforce.identification.methods.smoother import held_force_noise
from movingforce.identification.observations import noise_variances
from movingforce.identification.resampling import (
    NYQUIST_MARGIN,
    PASSBAND_RIPPLE,
    anti_alias_filter,
    band_edge,
    on_band,
    resample_factor,
    resample_record,
    resampled_noise_variances,
)
from movingforce.model.measure import Record

RATE, FACTOR, EDGE = 1000.0, 4, 60.0


def test_a_record_brought_to_the_band_again_is_the_same_and_a_changed_one_is_not_stale():
    """Oracle: the definition - on_band is resample_record and resampled_noise_variances of
    the record, bit for bit, whether computed or kept; the kept arrays are read-only; the
    same record object with one sample changed is brought down afresh (kept by a digest of
    its time and values, not by identity)."""
    rng = np.random.default_rng(3)
    time = np.arange(2001) / RATE
    values = np.sin(2 * np.pi * 3.0 * time)[:, None] + 0.01 * rng.normal(size=(time.size, 2))
    record = Record(time, values, ("a", "b"), "bending_moment")
    for _ in range(2):  # computed, then kept
        band, noise = on_band(record, FACTOR, EDGE)
        expected = resample_record(record, FACTOR, EDGE)
        np.testing.assert_array_equal(band.time, expected.time)
        np.testing.assert_array_equal(band.values, expected.values)
        np.testing.assert_array_equal(noise, resampled_noise_variances(values, FACTOR))
        assert band.names == record.names and not band.values.flags.writeable
    values[1000, 0] += 1.0
    band, _ = on_band(record, FACTOR, EDGE)
    np.testing.assert_array_equal(band.values, resample_record(record, FACTOR, EDGE).values)


def test_the_filter_is_flat_over_the_band_and_stops_above_the_new_nyquist():
    """Closed form: the FIR's frequency response, gain within 1e-3 of 1 up to the band edge
    and at most 1e-3 from the new Nyquist frequency up; symmetric taps (linear phase)."""
    taps = anti_alias_filter(RATE, FACTOR, EDGE)
    assert taps.size % 2 == 1
    np.testing.assert_allclose(taps, taps[::-1], rtol=0, atol=1e-15)
    band = np.linspace(0.0, EDGE, 400)
    _, response = signal.freqz(taps, worN=band, fs=RATE)
    assert np.max(np.abs(np.abs(response) - 1)) <= PASSBAND_RIPPLE
    stop = np.linspace(0.5 * RATE / FACTOR, 0.5 * RATE, 2000)
    _, response = signal.freqz(taps, worN=stop, fs=RATE)
    assert np.max(np.abs(response)) <= PASSBAND_RIPPLE


def _record(frequency: float, seconds: float = 4.0) -> Record:
    time = np.arange(0.0, seconds + 0.5 / RATE, 1.0 / RATE)
    return Record(time, np.sin(2 * np.pi * frequency * time)[:, None] + 0.5, ("S1",),
                  "bending_moment")


@pytest.mark.parametrize("frequency", [3.0, 41.0])
def test_a_sine_in_the_band_passes_unchanged(frequency):
    """No delay, no droop: the decimated record equals the sine (and its offset) at the kept
    samples, away from the ends."""
    record = _record(frequency)
    coarse = resample_record(record, FACTOR, EDGE)
    np.testing.assert_array_equal(coarse.time, record.time[::FACTOR])
    inner = slice(100, -100)
    expected = np.sin(2 * np.pi * frequency * coarse.time) + 0.5
    assert np.max(np.abs(coarse.values[inner, 0] - expected[inner])) < 2e-3


def test_a_sine_above_the_new_nyquist_is_removed():
    record = _record(180.0)  # the new Nyquist frequency is 125 Hz: it would alias to 70 Hz
    coarse = resample_record(record, FACTOR, EDGE)
    assert np.max(np.abs(coarse.values[100:-100, 0] - 0.5)) < 2e-3


def test_the_rule_and_its_refusals():
    scenario = mf.example_scenario("table1")
    edge = band_edge(scenario)
    assert edge >= max(scenario.bridge.frequencies)
    factor = resample_factor("auto", scenario, RATE)
    assert RATE / factor >= 2 * NYQUIST_MARGIN * edge
    assert RATE / (factor + 1) < 2 * NYQUIST_MARGIN * edge  # the largest such factor
    assert resample_factor("off", scenario, RATE) == 1
    assert resample_factor(250.0, scenario, RATE) == 4
    with pytest.raises(IdentificationError, match="whole number"):
        resample_factor(300.0, scenario, RATE)
    with pytest.raises(IdentificationError, match="below the band"):
        resample_factor(100.0, scenario, RATE)


def test_the_record_key_is_checked():
    data = mf.example_scenario("table1")
    assert data.record.resample == "default"
    import tomllib

    from movingforce.scenario_files import example_text

    document = tomllib.loads(example_text("table1"))
    document.setdefault("record", {})["resample"] = "fast"
    with pytest.raises(ScenarioError, match="resample"):
        mf.scenario_from_dict(document)
    document["record"]["resample"] = 250
    assert mf.scenario_from_dict(document).record.resample == 250.0


def test_identify_resampled_keeps_the_record_time_axis_and_the_weights():
    """The static method on a resampled record: every output on the record's own time axis,
    the weights within 0.1% of the full-rate ones, the rebuilt responses still fitting."""
    scenario = mf.example_scenario("table1")
    record = mf.simulate(scenario).record
    resampled = scenario.with_changes(record=replace(scenario.record, resample="auto"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        full = mf.identify(scenario, record, method="static")
        coarse = mf.identify(resampled, record, method="static")
    np.testing.assert_array_equal(coarse.time, record.time)
    assert coarse.forces.shape == full.forces.shape
    assert coarse.rebuilt.shape == record.values.shape
    np.testing.assert_array_equal(np.isnan(coarse.forces), np.isnan(full.forces))
    np.testing.assert_allclose(coarse.axle_weights, full.axle_weights, rtol=1e-3)
    assert np.max(coarse.residuals) < 2 * np.max(full.residuals) + 1e-3
    assert coarse.summary()["resampled"]["factor"] == resample_factor("auto", scenario, RATE)


def _cli(args, capsys):
    from movingforce.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main([str(a) for a in args])
    captured = capsys.readouterr()
    return exit_info.value.code, captured.out, captured.err


def test_the_cli_option_end_to_end(tmp_path, capsys):
    """`identify --resample auto` writes forces on the record's time axis; a rate that does
    not divide the record's is one line and exit status 2."""
    from movingforce.scenario_files import example_text

    scenario = tmp_path / "table1.toml"
    scenario.write_text(example_text("table1"))
    record, forces = tmp_path / "record.csv", tmp_path / "forces.csv"
    assert _cli(["simulate", scenario, "-o", record], capsys)[0] == 0
    code, _, _ = _cli(["identify", scenario, record, "--method", "static", "--resample", "auto",
                       "-o", forces, "--json", tmp_path / "summary.json"], capsys)
    assert code == 0
    assert len(forces.read_text().splitlines()) == len(record.read_text().splitlines())
    import json

    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["resampled"]["rate"] == 250.0
    code, _, err = _cli(["identify", scenario, record, "--method", "static", "--resample",
                         "300", "-o", forces], capsys)
    assert code == 2
    assert err.startswith("movingforce: error:") and "resample" in err
    assert len(err.strip().splitlines()) == 1


def test_a_default_cut_off_above_the_band_is_moot_after_resampling():
    """The interpretive method's default low-pass is 10% of the record's Nyquist (50 Hz at
    1 kHz); resampled down to the band of two modes (it ends near 26 Hz) the anti-alias
    filter has already removed everything above the band, so the cut-off is moot (and at a
    factor of 10 or more it would lie above the new Nyquist and refuse the record): the
    method runs without it and weighs as at full rate. A cut-off the user gives is still
    checked against the new Nyquist."""
    from movingforce.errors import IdentificationError

    scenario = mf.example_scenario("table1")
    scenario = scenario.with_changes(bridge=replace(scenario.bridge, modes=2))
    record = mf.simulate(scenario).record
    resampled = scenario.with_changes(record=replace(scenario.record, resample="auto"))
    factor = resample_factor("auto", resampled, RATE)
    assert factor > 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        full = mf.identify(scenario, record, method="interpretive")
        coarse = mf.identify(resampled, record, method="interpretive")
        assert coarse.lowpass_hz is None and full.lowpass_hz == pytest.approx(50.0)
        np.testing.assert_allclose(coarse.axle_weights, full.axle_weights, rtol=0.02)
        with pytest.raises(IdentificationError, match="Nyquist"):
            mf.identify(resampled, record, method="interpretive",
                        lowpass=0.6 * RATE / factor)


def test_the_noise_level_at_the_new_rate_is_the_records_density_in_the_band():
    """White noise of variance s^2 at 1 kHz has the one-sided density 2 s^2 / 1000 per Hz,
    which the anti-alias filter keeps in the band: white noise of that density at 250 Hz has
    the variance s^2 / 4. resampled_noise_variances gives it (to the estimator's few percent),
    the resampled record's own density in the band (Welch) agrees, and the fourth
    differences of the resampled record would read under half of it (the filter has cut the
    top of the new Nyquist band, where they weigh most)."""
    rng = np.random.default_rng(3)
    time = np.arange(0.0, 60.0, 1.0 / RATE)
    values = 5.0 + 2.0 * rng.standard_normal((time.size, 1))
    coarse = resample_record(Record(time, values, ("S1",), "bending_moment"), FACTOR, EDGE)
    level = resampled_noise_variances(values, FACTOR)
    assert level.shape == coarse.values.shape
    np.testing.assert_allclose(np.median(level), 4.0 / FACTOR, rtol=0.05)
    frequency, density = signal.welch(coarse.values[:, 0], fs=RATE / FACTOR, nperseg=1024)
    band = (frequency > 2.0) & (frequency < EDGE)
    np.testing.assert_allclose(np.mean(density[band]) * 0.5 * RATE / FACTOR,
                               np.median(level), rtol=0.05)
    assert np.median(noise_variances(coarse.values)) < 0.5 * np.median(level)


def test_a_held_random_walk_keeps_its_variance_per_second():
    """A random walk's variance grows linearly with time: a level held per step of 1 ms is
    four times larger per step of 4 ms; without an interval it is taken as given."""
    held = {"force_noise_relative": 2e-8, "interval": 0.001}
    assert held_force_noise(held, 0.004) == pytest.approx(8e-8, rel=1e-12)
    assert held_force_noise(held, 0.001) == 2e-8
    assert held_force_noise({"force_noise_relative": 2e-8}, 0.004) == 2e-8
    assert held_force_noise({}, 0.004) is None


def test_the_smoother_resamples_by_default_and_fits_the_same_physical_levels():
    """On a 1 kHz record with 1% noise (eq. 23) the smoother runs on the band by default
    (the static method does not; "off" keeps the record's rate), and at 250 Hz it finds the
    force random walk per second within 25% of the 1 kHz one and the same weights within
    0.1%: the noise level read off the record as sampled keeps the data's weight (read off
    the resampled record it is a quarter, and the random walk comes out three times faster).
    The 1 kHz levels, held at 250 Hz (scaled by the step), are not rejected."""
    scenario = mf.example_scenario("table1")
    scenario = scenario.with_changes(record=replace(scenario.record, noise_percent=1.0, seed=4))
    record = mf.simulate(scenario).record
    off = scenario.with_changes(record=replace(scenario.record, resample="off"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        full = mf.identify(off, record, check_kinematics=False)
        coarse = mf.identify(scenario, record, check_kinematics=False)
        static = mf.identify(scenario, record, method="static")
        held = mf.identify(scenario, record, check_kinematics=False,
                           held_levels=full.details["noise_levels"])
    assert "resampled" not in full.details and "resampled" not in static.details
    assert coarse.details["resampled"]["factor"] == resample_factor("auto", scenario, RATE)
    per_second = [r.details["noise_levels"]["force_noise_relative"]
                  / r.details["noise_levels"]["interval"] for r in (full, coarse)]
    assert per_second[1] == pytest.approx(per_second[0], rel=0.25)
    np.testing.assert_allclose(coarse.axle_weights, full.axle_weights, rtol=1e-3)
    assert held.details["noise_levels"]["source"] == "held"
