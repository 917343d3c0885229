"""Field signal conditioning (signal_conditioning.py): offsets and drift, notches, resampling.

Records come from the package's simulator with 6 modes and 2% damping; they are identified
with 4 modes and 3% damping (no inverse crime), and every conditioned record is compared with
the clean record's weights identified with the same (mismatched) model.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from movingforce.errors import MovingForceWarning, RecordError, ScenarioError
from movingforce.identification import identify
from movingforce.identification.signal_conditioning import (
    StreamResampler,
    condition_record,
    find_lines,
    fit_baseline,
    harmonics,
    local_cubic,
    notch_filter,
    regular_time,
    sampling_steps,
)
from movingforce.model.measure import Record
from movingforce.simulate import simulate
from scenarios import table1

RATE = 500.0  # Hz: room for a 50 Hz line and its harmonics up to 200 Hz


def _scenario(modes, zeta, entry, after, rate=RATE, **record):
    sections = {"bridge": {"modes": modes, "damping_ratio": zeta},
                "vehicle": {"entry_time": entry}}
    base = table1(**sections, record={"sampling_rate": rate})
    return table1(**sections, record={"sampling_rate": rate,
                                      "duration": base.crossing_end() + after, **record})


@cache
def _case(entry, after, rate=RATE):
    """(identification scenario, clean record, clean weights): simulated with 6 modes and 2%
    damping and 0.5% additive noise, identified with 4 modes and 3% damping, conditioning off
    for the reference."""
    record = simulate(_scenario(6, 0.02, entry, after, rate, rms_noise_percent=0.5)).record
    ident = _scenario(4, 0.03, entry, after, rate)
    clean = identify(ident, record, condition=False).axle_weights
    return ident, record, clean


def _with(scenario, **record):
    return scenario.with_changes(record=replace(scenario.record, **record))


def _offsets(record, factor=10.0, drift=0.2, seed=1):
    """Per-channel offsets of ``factor`` times each channel's peak and a linear drift of
    ``drift`` of the peak over the record, signs at random."""
    rng = np.random.default_rng(seed)
    peak = np.abs(record.values).max(axis=0)
    t = (record.time - record.time[0]) / (record.time[-1] - record.time[0])
    offset = factor * peak * rng.choice([-1.0, 1.0], peak.size)
    slope = drift * peak * rng.choice([-1.0, 1.0], peak.size)
    return offset, slope, replace(record, values=record.values + offset + slope * t[:, None])


def _relative(weights, reference):
    return np.max(np.abs(np.asarray(weights) / reference - 1))


# --- the pieces, closed forms -------------------------------------------------------------------

def test_notch_removes_its_line_and_harmonics_and_passes_dc_and_the_quasi_static_band():
    """Oracle: a notch's transfer function - zero at f0 and its multiples, 1 at 0 Hz, ~1 far
    below f0; zero phase (filtfilt), so a slow sinusoid keeps its phase."""
    t = np.arange(5000) / RATE
    slow = np.sin(2 * np.pi * 2.0 * t + 0.3)
    lines = 0.5 * np.sin(2 * np.pi * 50 * t + 1.0) + 0.2 * np.sin(2 * np.pi * 150 * t)
    values = np.column_stack([slow + lines, np.full(t.size, 7.0), slow])
    out, done = notch_filter(values, RATE, [50.0])
    assert done == (50.0, 100.0, 150.0, 200.0)  # harmonics below Nyquist (250 Hz)
    interior = slice(1000, -1000)  # 2 s from the edges: the notch's transient has decayed
    assert np.max(np.abs(out[interior, 0] - slow[interior])) < 1e-4
    assert np.max(np.abs(out[:, 1] - 7.0)) < 1e-9  # DC exactly
    assert np.max(np.abs(out[:, 2] - slow)) < 2e-4  # the quasi-static band, whole record
    assert list(harmonics(98.0, RATE)) == [98.0, 196.0]
    with pytest.raises(RecordError, match="record.notch: 300 Hz"):
        notch_filter(values, RATE, [300.0])


def test_resampling_keeps_a_band_limited_signal_and_is_exact_for_a_cubic():
    """Oracle: four-point cubic interpolation is exact for cubics; a band-limited signal (3
    and 11 Hz at 250 Hz sampling) is kept within 5e-4; a stream resampled in blocks gives the
    whole record's samples exactly."""
    rng = np.random.default_rng(0)
    interval = 0.004
    t = np.arange(2000) * interval + rng.uniform(-0.3, 0.3, 2000) * interval
    t[500:] += 0.5 * interval  # steps 1.5 x the interval
    t[1500:] += 1.0 * interval  # a missing sample
    signal = np.sin(2 * np.pi * 3 * t) + 0.5 * np.cos(2 * np.pi * 11 * t)
    cubic = 1.0 + t - 0.3 * t**2 + 0.05 * t**3
    grid, values, irregular, longest = regular_time(t, np.column_stack([signal, cubic]))
    assert np.allclose(np.diff(grid), np.diff(grid)[0]) and abs(grid[1] - grid[0] - interval) \
        < 0.01 * interval  # jittered stamps: their mean step
    assert irregular > 1000 and longest > 1.5 * interval
    truth = np.sin(2 * np.pi * 3 * grid) + 0.5 * np.cos(2 * np.pi * 11 * grid)
    assert np.max(np.abs(values[:, 0] - truth)) < 5e-4
    exact = np.abs(local_cubic(t, cubic, grid) - (1 + grid - 0.3 * grid**2 + 0.05 * grid**3))
    assert np.max(exact) < 1e-9
    stream = StreamResampler(sampling_steps(t)[0])
    pieces = [stream.feed(t[a:a + 137], values_ := np.column_stack([signal, cubic])[a:a + 137])
              for a in range(0, t.size, 137)] + [stream.finish()]
    del values_
    assert np.array_equal(np.concatenate([p[0] for p in pieces]), grid)
    assert np.array_equal(np.concatenate([p[1] for p in pieces]), values)
    uniform = np.arange(100) * interval
    same = regular_time(uniform, uniform[:, None])
    assert same[0] is uniform and same[2] == 0  # uniform time: returned as given


def test_a_long_gap_is_refused_naming_its_time():
    t = np.concatenate([np.arange(100), np.arange(110, 200)]) * 0.004
    with pytest.raises(RecordError, match=r"gap of 0\.044 s .* after t = 0\.396 s"):
        regular_time(t, t[:, None], source="record")


def test_an_offset_and_drift_on_quiet_parts_are_recovered_exactly():
    """Oracle: an exact polynomial added to a signal that is zero on the quiet samples, and a
    free vibration of the given mode after the bump, is recovered to round-off."""
    t = np.linspace(0.0, 4.0, 2001)
    bump = np.where((t > 1.0) & (t < 2.0), np.sin(np.pi * (t - 1.0))**2, 0.0)
    omega, zeta = 2 * np.pi * 3.0, 0.02
    after = t >= 2.5
    ring = np.where(after, 0.1 * np.exp(-zeta * omega * (t - 2.5))
                    * np.cos(omega * np.sqrt(1 - zeta**2) * (t - 2.5) + 0.4), 0.0)
    baseline = np.column_stack([1e3 + 2.0 * t, -50.0 - 0.7 * t])
    values = np.column_stack([bump + ring, 3 * bump - 2 * ring]) + baseline
    quiet = (t < 1.0) | after
    fitted = fit_baseline(t, values, quiet, 1, [omega], [zeta])
    assert np.max(np.abs(fitted - baseline)) < 1e-9 * 1e3


# --- identification: offsets and drift ----------------------------------------------------------

@pytest.mark.parametrize("entry, after, path", [(0.6, 1.0, "quiet"), (0.0, 0.0, "fit")])
def test_offsets_ten_times_the_peak_and_a_drift_give_the_clean_weights(entry, after, path):
    """Oracle: the clean record's weights (same mismatched model) - offsets of 10 x the peak
    and a drift of 20% of it are removed to within 0.5% of the weights (measured: 0.01% with
    quiet stretches, 0.35% from the constant-load fit of a record that has none)."""
    ident, record, clean = _case(entry, after)
    offset, slope, dirty = _offsets(record)
    result = identify(ident, dirty)
    report = result.details["conditioning"]
    assert report["baseline_from"] == path
    assert report["removed"] == list(record.names)
    assert _relative(result.axle_weights, clean) < 5e-3
    peak = np.abs(record.values).max(axis=0)
    found = np.array([report["offsets"][n] for n in record.names])
    drift = np.array([report["drifts"][n] for n in record.names])
    assert np.all(np.abs(found - offset) < 0.01 * peak)
    assert np.all(np.abs(drift - slope) < 0.01 * peak)


def test_an_offset_a_few_times_the_noise_is_removed_whole():
    """Oracle: the offsets added. An offset and a drift of 4 times the noise's RMS per gauge
    lie far beyond what the quiet stretches' hundreds of samples leave uncertain in the
    baseline (their residual over the root of its independent samples, a fraction of the
    noise): every gauge's is removed, each offset to within 20% of itself, and the weights
    are the clean record's within 0.1%. A threshold at three times the noise's own RMS
    removed 70-76% of some and nothing of the others (where the offset and the drift cancel
    to a smaller baseline), and the weights came 0.46% off."""
    ident, record, clean = _case(0.6, 1.0)
    noise = record.values - simulate(_scenario(6, 0.02, 0.6, 1.0)).record.values
    sigma = noise.std(axis=0)
    t = (record.time - record.time[0]) / (record.time[-1] - record.time[0])
    offset = 4 * sigma * np.where(np.arange(sigma.size) % 2, -1.0, 1.0)
    slope = 4 * sigma
    dirty = replace(record, values=record.values + offset + slope * t[:, None])
    result = identify(ident, dirty)
    report = result.details["conditioning"]
    assert report["baseline_from"] == "quiet" and report["removed"] == list(record.names)
    found = np.array([report["offsets"][n] for n in record.names])
    drift = np.array([report["drifts"][n] for n in record.names])
    assert np.all(np.abs(found / offset - 1) < 0.2)
    assert np.all(np.abs(drift / slope - 1) < 0.2)
    assert _relative(result.axle_weights, clean) < 1e-3


@pytest.mark.parametrize("entry, after", [(0.6, 1.0), (0.0, 0.0)])
def test_a_record_without_offsets_is_identified_as_measured(entry, after):
    """Oracle: identity - no offset, no conditioning: the weights of conditioning on and off
    are the same numbers, and the report says nothing was removed."""
    ident, record, clean = _case(entry, after)
    result = identify(ident, record)
    assert np.array_equal(result.axle_weights, clean)
    assert result.details["conditioning"]["removed"] == []
    off = identify(_with(ident, remove_offsets=False), _offsets(record)[2])
    assert off.details["conditioning"]["baseline_from"] == "off"
    assert _relative(off.axle_weights, clean) > 0.05  # offsets left in do matter


# --- mains lines ---------------------------------------------------------------------------------

def _mains(record, base=50.0, share=0.05):
    peak = np.abs(record.values).max(axis=0)
    t = record.time
    line = np.sin(2 * np.pi * base * t + 0.5) + 0.5 * np.sin(2 * np.pi * 2 * base * t + 1.3)
    return replace(record, values=record.values + share * peak * line[:, None])


@pytest.mark.parametrize("base", [50.0, 98.0])
def test_mains_lines_are_found_and_notched(base):
    """Oracle: the clean record's weights - lines of 5% of the peak (f0 and 2 f0) are found by
    the spectral test and named, and with ``notch = [f0]`` the weights are within 1%."""
    ident, record, clean = _case(0.6, 1.0)
    polluted = _offsets(_mains(record, base))[2]
    with pytest.warns(MovingForceWarning, match=rf"lines at no bridge mode: {base:.1f} Hz \(and "
                      rf"{2 * base:.1f} Hz\) in S1, .* notch = \[{base:g}\]"):
        identify(ident, polluted, method="static")
    with warnings.catch_warnings():
        warnings.simplefilter("error", MovingForceWarning)  # no line left to report
        notched = identify(_with(ident, notch=(base,)), polluted)
    assert notched.details["conditioning"]["notch_hz"][:2] == [base, 2 * base]
    assert _relative(notched.axle_weights, clean) < 1e-2


def test_the_line_test_passes_a_clean_record_and_skips_the_bridge_modes():
    """Oracle: no line in a simulated record (its modes are no line); a strong line at a mode
    of the bridge is not reported, one beside it is."""
    ident, record, _ = _case(0.6, 1.0)
    modes = ident.bridge.frequencies
    assert find_lines(record.values, RATE, modes) == []
    t = record.time[:, None]
    peak = np.abs(record.values).max()
    at_mode = record.values + 0.05 * peak * np.sin(2 * np.pi * modes[2] * t)
    assert find_lines(at_mode, RATE, modes) == []
    beside = record.values + 0.05 * peak * np.sin(2 * np.pi * 60.0 * t)
    assert [round(line["frequency"]) for line in find_lines(beside, RATE, modes)] == [60]


# --- time stamps ---------------------------------------------------------------------------------

@cache
def _fine():
    """The clean case simulated at 4 x the rate: samples for jittered time stamps."""
    return simulate(_scenario(6, 0.02, 0.6, 1.0, 4 * RATE, rms_noise_percent=0.5)).record


def _jittered(seed=3):
    """Samples of the fine record at a logger's jittered stamps: +-1/4 interval, some steps
    1.5 x the interval, one missing sample (values exact: the simulation's own samples)."""
    fine = _fine()
    rng = np.random.default_rng(seed)
    index = 4 * np.arange(fine.time.size // 4) + rng.integers(-1, 2, fine.time.size // 4)
    index[1:][rng.random(index.size - 1) < 0.02] += 2  # a 6 ms step after 4 ms ones
    index = np.unique(np.clip(np.maximum.accumulate(index), 0, fine.time.size - 1))
    index = np.delete(index, 400)  # a sample lost
    return Record(fine.time[index], fine.values[index], fine.names, fine.quantity)


def test_jittered_time_stamps_are_resampled_with_a_warning():
    """Oracle: the clean, uniformly sampled record's weights, within 0.5%."""
    ident, _, clean = _case(0.6, 1.0)
    record = _jittered()
    with pytest.warns(MovingForceWarning, match=r"\d+ irregular time steps .* resampled"):
        result = identify(ident, record)
    steps = np.diff(result.time)
    assert np.allclose(steps, steps[0]) and abs(steps[0] * RATE - 1) < 0.02
    assert result.details["conditioning"]["irregular_steps"] > 100
    assert _relative(result.axle_weights, clean) < 5e-3
    with pytest.raises(RecordError, match="not uniform: a gap"):
        gap = np.concatenate([record.time[:300], record.time[330:]])
        identify(ident, Record(gap, np.delete(record.values, range(300, 330), axis=0),
                               record.names, record.quantity))


def test_record_keys_are_validated_naming_the_key():
    for key, value, words in [("notch", [0.0], "'record.notch' must be positive"),
                              ("notch", "50", "'record.notch' must be a number"),
                              ("drift_order", 4, "'record.drift_order' must be in"),
                              ("remove_offsets", "yes", "'record.remove_offsets' must be true"),
                              ("max_gap_intervals", 1.0, "'record.max_gap_intervals' must be")]:
        with pytest.raises(ScenarioError, match=words):
            table1(record={key: value})
    assert table1(record={"notch": []}).record.notch == ()
    assert table1(record={"notch": 50}).record.notch == (50.0,)


def test_condition_record_leaves_a_clean_uniform_record_untouched():
    ident, record, _ = _case(0.6, 1.0)
    same, report = condition_record(ident, record)
    assert same is record
    assert report.irregular_steps == 0 and not report.removed.any() and report.lines == ()


# --- process: a field record, streamed -----------------------------------------------------------

PAIR = [(20.0, [0.0, 4.0], 9000.0, 0.5), (16.0, [0.0, 5.5], 12000.0, 4.5)]


@cache
def _pair():
    """Two vehicles one after the other with axle detectors, 1% noise: (scenario, record)."""
    from scenarios import fleet_scenario

    scenario = fleet_scenario(PAIR, duration=8.0)
    scenario = _with(scenario, sampling_rate=500.0)
    return scenario, simulate(scenario).record


def test_process_removes_offsets_resamples_and_splits_at_a_long_gap(tmp_path):
    """Oracle: the clean record's rows - offsets of 10 x the peak and a drift of 20% of it
    over the record, samples lost here and there (steps of 2 intervals, resampled) and a gap
    of 0.1 s between the vehicles (the record cut into two pieces there) give each vehicle's
    gross weight within 0.5% and its axle weights within 1% (what the conditioning leaves is
    model error, which moves the split between two axles more than their sum), with its
    gauges' offsets in the row."""
    from movingforce.field.process import process
    from movingforce.formats.files import write_record

    scenario, record = _pair()
    clean_path = tmp_path / "clean.csv"
    write_record(clean_path, record)
    clean = process(scenario, clean_path, progress=False)
    offset, _, dirty = _offsets(record)
    keep = np.ones(record.time.size, dtype=bool)
    keep[::797] = False  # lost samples
    keep[1500:1550] = False  # a gap of 0.1 s while the bridge is quiet
    field = replace(dirty, time=dirty.time[keep], values=dirty.values[keep],
                    axle_signals=dirty.axle_signals[keep])
    path = tmp_path / "field.csv"
    write_record(path, field)
    with pytest.warns(MovingForceWarning) as caught:
        rows = process(scenario, path, progress=False)
    said = " ".join(str(w.message) for w in caught)
    assert "a gap of 0.102 s" in said and "processed in pieces" in said
    assert "irregular time steps resampled" in said
    assert len(rows) == len(clean) == 2
    for row, reference in zip(rows, clean, strict=True):
        assert row["entry_time"] == pytest.approx(reference["entry_time"], abs=2e-3)
        assert abs(row["gross_weight"] / reference["gross_weight"] - 1) < 5e-3
        assert _relative(row["axle_weights"], np.array(reference["axle_weights"])) < 1e-2
        assert np.allclose(row["offsets"], offset, rtol=1e-2)
        assert reference["offsets"] == [0.0] * len(offset)  # clean: nothing removed


# --- the CLI, end to end -------------------------------------------------------------------------

def test_identify_cli_weighs_a_raw_logger_record_without_manual_steps(tmp_path, capsys):
    """Oracle: the clean, uniformly sampled record's weights (same mismatched model), within
    1% - a CSV with offsets of 10 x the peak, a 20% drift, 50 + 100 Hz mains of 5% and a
    jittered, gappy time column is weighed by ``identify`` with ``notch = [50.0]``; the
    summary line and the JSON say what was done."""
    import json

    from movingforce.cli import main
    from movingforce.field.calibration import toml_text
    from movingforce.formats.files import write_record
    from scenarios import table1_dict

    _, _, clean = _case(0.6, 1.0)
    raw = _offsets(_mains(_jittered()))[2]
    record_path = tmp_path / "logger.csv"
    write_record(record_path, raw)
    base = _scenario(4, 0.03, 0.6, 1.0)
    data = table1_dict(bridge={"modes": 4, "damping_ratio": 0.03}, vehicle={"entry_time": 0.6},
                       record={"sampling_rate": RATE, "duration": base.record.duration,
                               "notch": [50.0]})
    scenario_path = tmp_path / "site.toml"
    scenario_path.write_text(toml_text(data))
    with pytest.raises(SystemExit) as exit_info:
        main([str(a) for a in ("identify", scenario_path, record_path, "-o",
                               tmp_path / "forces.csv", "--json", tmp_path / "out.json")])
    out, err = capsys.readouterr()
    assert exit_info.value.code == 0, err
    assert "irregular time steps" in err
    line = next(text for text in out.splitlines() if text.startswith("conditioning:"))
    assert "offset and drift removed (quiet): S1 " in line
    assert "notched 50, 100, 150, 200" in line and "irregular time steps resampled" in line
    summary = json.loads((tmp_path / "out.json").read_text())
    assert summary["conditioning"]["removed"] == list(raw.names)
    assert _relative(summary["axle_weights"], clean) < 1e-2


def test_process_without_detectors_finds_and_weighs_vehicles_through_offsets(tmp_path):
    """Oracle: the clean record's rows - without axle detectors the matched filter finds the
    three crossings through offsets of 10 x the peak and a 20% drift (the same entry times
    within a sample) and their gross weights are within 0.5%."""
    from movingforce.field.process import process
    from movingforce.formats.files import write_record
    from scenarios import fleet_scenario

    same = [(20.0, [0.0, 4.0], m, t) for m, t in ((9000.0, 0.5), (14000.0, 4.0), (7000.0, 8.0))]
    scenario = _with(fleet_scenario(same, duration=10.5, detectors=False), sampling_rate=RATE)
    record = simulate(scenario).record
    write_record(tmp_path / "plain.csv", record)
    write_record(tmp_path / "field.csv", _offsets(record)[2])
    clean = process(scenario, tmp_path / "plain.csv", progress=False)
    field = process(scenario, tmp_path / "field.csv", progress=False)
    assert len(field) == len(clean) == 3
    for row, reference in zip(field, clean, strict=True):
        assert row["entry_time"] == pytest.approx(reference["entry_time"], abs=1 / RATE)
        assert row["gross_weight"] == pytest.approx(reference["gross_weight"], rel=5e-3)


@pytest.mark.parametrize(("samples", "segment"), [(6001, 512), (300, 256), (1001, 333)])
def test_welch_density_is_scipys_welch_with_a_linear_detrend(samples, segment):
    """The line search's spectra (every segment at once) are scipy.signal.welch's with the
    same segment length and a linear detrend per segment, even and odd segments alike."""
    from scipy import signal

    from movingforce.identification.signal_conditioning import linear_detrend, welch_density

    rng = np.random.default_rng(samples)
    values = rng.normal(size=(samples, 3)) + np.linspace(0.0, 5.0, samples)[:, None]
    values[:, 1] += np.sin(2 * np.pi * 60.0 * np.arange(samples) / 1000.0)
    frequency, power = signal.welch(values, fs=1000.0, nperseg=segment,
                                    detrend=linear_detrend, axis=0)
    mine, density = welch_density(np.ascontiguousarray(values.T), 1000.0, segment)
    np.testing.assert_array_equal(mine, frequency)
    np.testing.assert_allclose(density.T, power, rtol=1e-12, atol=1e-14 * power.max())


def test_the_conditioning_hands_on_the_gauges_it_judged_only_for_the_record_it_returns():
    """With no baseline removed the conditioned record is the one whose gauges the
    conditioning judged: its faults are find_faulty_gauges' on it (a dead gauge named);
    with a baseline removed they are not handed on."""
    import movingforce as mf
    from movingforce.identification.sensor_checks import find_faulty_gauges
    from movingforce.model.operator import make_operator

    scenario = mf.example_scenario("table1")
    record = mf.simulate(scenario).record
    values = np.array(record.values)
    values[:, 2] = 0.0
    dead = replace(record, values=values)
    conditioned, report = condition_record(scenario, dead)
    assert not report.removed.any() and conditioned is dead
    assert report.faults == find_faulty_gauges(scenario, conditioned,
                                               make_operator(scenario, conditioned))
    assert report.faults[2].startswith("dead")
    shift = np.zeros(values.shape[1])
    shift[0] = 5e3  # an offset on gauge 1: its baseline is removed
    offset = replace(dead, values=values + shift)
    _, shifted = condition_record(scenario, offset)
    assert shifted.removed.any() and shifted.faults is None


@pytest.mark.parametrize(("rows", "size"), [(5, 36), (3, 35), (2, 1), (4, 2)])
def test_row_medians_are_numpys_medians(rows, size):
    """One selection per row and the largest value below it: np.median's value exactly,
    even and odd counts, repeated values included."""
    from movingforce.identification.signal_conditioning import row_medians

    rng = np.random.default_rng(size)
    values = rng.exponential(size=(rows, size))
    values[0, : size // 2] = values[0, 0]  # ties
    np.testing.assert_array_equal(row_medians(values), np.median(values, axis=1))


@pytest.mark.parametrize("at_rest", [True, False])
def test_the_constant_load_baseline_is_the_formed_least_squares_fit(at_rest):
    """The baseline and misfits from the channels' moments are those of numpy's lstsq on the
    formed design [unit responses | free vibration | a line per channel], on a record with
    offsets and drifts and mixed quantities (moments and deflections, weighted by range)."""
    from movingforce.identification.signal_conditioning import (
        fit_baseline_with_loads,
        polynomial_columns,
    )
    from movingforce.model.least_squares import SeparableBlock
    from movingforce.model.operator import make_operator

    ident, record, _ = _case(0.0, 0.5)
    offset, slope, shifted = _offsets(record, factor=3.0)
    operator = make_operator(ident, shifted)
    values = shifted.values
    for quantities in (None, ("bending_moment",) * (values.shape[1] - 1) + ("deflection",)):
        baseline, misfit = fit_baseline_with_loads(operator, values, 1, at_rest, quantities)
        samples, channels = values.shape
        centre = values.mean(axis=0)
        weight = (np.ones(channels) if quantities is None
                  else 1.0 / np.ptp(values - centre, axis=0))
        units = operator.unit_responses() * weight[None, :, None]
        columns = [units.reshape(samples * channels, -1)]
        if not at_rest:
            # the free vibration as the fits take it (its time histories and gains)
            free = SeparableBlock(*operator.free_vibration_terms()).weighted(weight)
            columns.append(free.formed())
        poly = polynomial_columns(record.time, 1, record.time[0], record.time[-1])
        lines = np.zeros((samples, channels, 2 * channels))
        for c in range(channels):
            lines[:, c, 2 * c:2 * c + 2] = poly * weight[c]
        design = np.concatenate(columns + [lines.reshape(samples * channels, -1)], axis=1)
        target = ((values - centre) * weight).reshape(-1)
        norms = np.linalg.norm(design, axis=0)  # lstsq's cut-off is relative: scale first
        solution = np.linalg.lstsq(design / norms, target, rcond=None)[0] / norms
        coefficients = solution[-2 * channels:].reshape(channels, 2)
        expected = poly @ coefficients.T + centre
        residual = (target - design @ solution).reshape(samples, channels) / weight
        span = np.ptp(values, axis=0)
        assert np.max(np.abs(baseline - expected) / span) < 1e-11
        np.testing.assert_allclose(misfit, np.sqrt(np.mean(residual**2, axis=0)), rtol=1e-8)


def test_welch_density_of_at_most_so_many_segments_is_their_mean():
    """Capped, the spectrum is the mean of the single periodograms (scipy's, linear detrend)
    of segments spread evenly from the first to the last; uncapped as before; and a steady
    50 Hz line in a 60 s record is found where it is with the cap the line search uses."""
    from scipy import signal

    from movingforce.identification.signal_conditioning import (
        LINE_SEGMENTS,
        linear_detrend,
        welch_density,
    )

    rate, segment = 1000.0, 256
    rng = np.random.default_rng(7)
    values = rng.normal(size=(60_000, 2))
    values[:, 1] += np.sin(2 * np.pi * 50.0 * np.arange(values.shape[0]) / rate)
    columns = np.ascontiguousarray(values.T)
    count = (values.shape[0] - segment) // (segment // 2) + 1
    starts = np.unique(np.round(np.linspace(0, count - 1, 5)).astype(int)) * (segment // 2)
    assert starts[0] == 0 and starts[-1] + segment == (count - 1) * (segment // 2) + segment
    each = [signal.welch(values[s:s + segment], fs=rate, nperseg=segment,
                         detrend=linear_detrend, axis=0)[1] for s in starts]
    _, capped = welch_density(columns, rate, segment, most=5)
    np.testing.assert_allclose(capped.T, np.mean(each, axis=0), rtol=1e-12)
    _, every = welch_density(columns, rate, segment)
    np.testing.assert_array_equal(welch_density(columns, rate, segment, most=count)[1], every)
    lines = find_lines(values, rate)
    assert LINE_SEGMENTS < values.shape[0] / (2 * rate)  # the cap is in use
    assert [(round(line["frequency"]), line["gauges"]) for line in lines] == [(50, ["S2"])]
