"""The frame around every method (identification/frame.py): input and record checks, the filtering
choice, rebuilt responses and their residuals, the result's summary."""

import warnings
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from movingforce.errors import IdentificationError, MovingForceWarning, RecordError
from movingforce.identification import identify
from movingforce.identification.frame import relative_noise, relative_residuals
from movingforce.identification.quality import misfit_beyond_noise
from movingforce.simulate import simulate
from scenarios import noisy, table1

METHODS = ["smoother", "tikhonov", "static", "interpretive"]


def identify_with_warnings(scenario, record, **options):
    """identify() and the messages of the MovingForceWarnings it raised."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = identify(scenario, record, **options)
    return result, [str(w.message) for w in caught if issubclass(w.category, MovingForceWarning)]


def test_filter_choice_is_recorded(table1_crossing):
    """Oracle: the paper's filter, 10% of the frequency band (the Nyquist frequency, 500 Hz at
    1 kHz): 50 Hz by default for the interpretive method; what the user asks for otherwise; a
    cut-off above Nyquist is refused; the summary carries the documented keys."""
    scenario, sim = table1_crossing
    record = noisy(scenario, sim, 1.0, 0)

    def interpret(**options):
        """The interpretive method on this record."""
        return identify(scenario, record, method="interpretive", **options)

    assert interpret().lowpass_hz == pytest.approx(50.0)  # 10% of Nyquist
    assert interpret(lowpass=None).lowpass_hz is None
    forces_filtered = interpret(lowpass=30.0, filter_target="forces")
    assert forces_filtered.lowpass_hz == 30.0
    assert forces_filtered.lowpass_target == "forces"
    summary = forces_filtered.summary()
    for key in ("method", "axle_weights", "gross_weight", "lowpass_hz", "residuals",
                "ill_conditioned_steps"):
        assert key in summary
    with pytest.raises(IdentificationError, match="Nyquist"):
        interpret(lowpass=600.0)


def test_rebuilt_residual_flags_a_wrong_speed(table1_crossing):
    """Oracle: the forward model - with the true speed the rebuilt moments match the record
    within 1% (noise-free); at a wrong speed (23 instead of 20 m/s) no force history explains
    the record, and the residual grows more than tenfold."""
    scenario, sim = table1_crossing
    good = identify(scenario, sim.record, method="interpretive")
    wrong = scenario.with_changes(vehicles=(replace(
        scenario.vehicle, layout=replace(scenario.vehicle.layout, speed=23.0)),))
    with pytest.warns(MovingForceWarning, match="weighs"):  # and the weights say so too
        bad = identify(wrong, sim.record, method="interpretive", raw=True)
    assert good.residuals.max() < 0.01
    assert bad.residuals.max() > 10 * good.residuals.max()
    assert bad.verdict.split(":")[0] in ("implausible", "suspect", "poor")


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), misfit=st.sampled_from([1e-4, 1e-2, 1.0]))
def test_relative_residual_is_the_rms_misfit_per_channel(seed, misfit):
    """Oracle: the definition ||measured - rebuilt|| / ||measured|| per channel, computed with
    numpy.linalg.norm, for random data; a channel that is all zero has no relative residual."""
    rng = np.random.default_rng(seed)
    rebuilt = rng.standard_normal((500, 7))
    measured = rebuilt + misfit * rng.standard_normal((500, 7))
    direct = np.linalg.norm(measured - rebuilt, axis=0) / np.linalg.norm(measured, axis=0)
    assert np.allclose(relative_residuals(measured, rebuilt), direct, rtol=1e-12)
    measured[:, 2] = 0.0
    assert np.isnan(relative_residuals(measured, rebuilt)[2])


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31), level=st.sampled_from([1e-3, 1e-2, 0.1]),
       line=st.sampled_from([0.0, 0.1, 0.3]), where=st.sampled_from([0.05, 0.3, 0.45]))
def test_relative_noise_is_the_white_floor_of_the_residual(seed, level, line, where):
    """Oracle: Hann-windowed white noise's periodogram ordinates are exponential about
    sigma^2 sum(w^2), their median ln 2 times that - so on slow sines plus noise of RMS
    ``level`` times theirs the estimate is that ratio (20 000 samples: the median of the
    Hann-correlated ordinates spreads by about 1.1% over seeds, so within 6%, over 5 of those
    spreads: 60 draws a run never fail by chance), and a misfit the fit left in the residual,
    a line of ``line`` times the sines' RMS anywhere up to near the Nyquist frequency
    (``where`` of the rate), does not count as noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(20_000) / 1000.0
    signal = np.column_stack([np.sin(2 * np.pi * f * t + rng.uniform(0, 6)) for f in (1, 3, 7)])
    rms = np.sqrt(np.mean(signal**2, axis=0))
    measured = signal + level * rms * rng.standard_normal(signal.shape)
    rebuilt = signal - line * rms * np.sqrt(2) * np.sin(2 * np.pi * where * 1000.0 * t)[:, None]
    truth = level * rms / np.sqrt(np.mean(measured**2, axis=0))
    assert np.allclose(relative_noise(measured, rebuilt), truth, rtol=0.06)


def test_misfit_beyond_noise_takes_the_noise_variance_out():
    """Oracle: variances of independent parts add - sqrt(r^2 - n^2), none below the noise,
    and the residuals themselves when the noise is not known."""
    class Result:
        residuals = np.array([0.05, 0.03, 0.01])
        noise_fractions = np.array([0.04, 0.0, 0.02])
    assert np.allclose(misfit_beyond_noise(Result), [0.03, 0.03, 0.0], atol=1e-15)
    Result.noise_fractions = None
    assert np.array_equal(misfit_beyond_noise(Result), Result.residuals)


def test_the_verdict_grades_the_fit_not_the_noise_on_gauges_that_read_little(table1_crossing):
    """Oracle: the same white noise on every gauge (6% of the least-loaded gauge's RMS) leaves
    each gauge a residual of about its own noise ratio, which no force history can fit: with
    the right kinematics the misfit beyond the noise is under 3% and the verdict `good`
    though the largest residual is 6%; at a wrong speed (23 for 20 m/s) the misfit is still
    far beyond the noise and the verdict not good."""
    scenario, sim = table1_crossing
    record = sim.record
    rms = np.sqrt(np.mean(record.values**2, axis=0))
    rng = np.random.default_rng(3)
    noisy_record = replace(record, values=record.values
                           + 0.06 * rms.min() * rng.standard_normal(record.values.shape))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        right = identify(scenario, noisy_record, method="static")
        wrong = identify(scenario.with_changes(vehicles=(replace(
            scenario.vehicle, layout=replace(scenario.vehicle.layout, speed=23.0)),)),
            noisy_record, method="static")
    assert right.residuals.max() > 0.05
    assert misfit_beyond_noise(right).max() < 0.03
    assert right.verdict.startswith("good") and "beyond the noise" in right.verdict
    assert misfit_beyond_noise(wrong).max() > 0.10
    assert not wrong.verdict.startswith("good")


# --- record checks ----------------------------------------------------------------------------


def test_record_problems(table1_crossing):
    """Oracle: the record contract (one line naming the problem) - columns in the scenario's
    order, no NaN, uniform time; and an unknown method is named."""
    scenario, sim = table1_crossing
    record = sim.record
    with pytest.raises(RecordError, match="do not match"):
        identify(scenario, replace(record, names=tuple(reversed(record.names))))
    values = record.values.copy()
    values[100, 3] = np.nan
    with pytest.raises(RecordError, match="NaN"):
        identify(scenario, replace(record, values=values))
    time = record.time.copy()
    time[500:] += 0.01
    with pytest.raises(RecordError, match="not uniform"):
        identify(scenario, replace(record, time=time))
    with pytest.raises(IdentificationError, match="unknown method"):
        identify(scenario, record, method="magic")


def test_record_cut_short_is_identified_over_what_it_covers(table1_crossing):
    """Oracle: the crossing's kinematics - axle i is on the span from x_i / c to (L + x_i) / c
    (x = 0, 4 m; L = 27.4 m; c = 20 m/s); a record ending at 0.999 s covers
    (0.999 + 0.799) / (1.37 + 1.37) = 65.6% of the axles' time on the span, and says so."""
    scenario, sim = table1_crossing
    record = sim.record
    short = replace(record, time=record.time[:1000], values=record.values[:1000])
    result, messages = identify_with_warnings(scenario, short, method="interpretive")
    assert len(messages) == 1 and "identified over what is recorded" in messages[0]
    span, speed, offsets = 27.4, 20.0, np.array([0.0, 4.0])
    stop = short.time[-1]
    covered = np.minimum((span + offsets) / speed, stop) - offsets / speed
    assert f"({100 * covered.sum() / (2 * span / speed):.1f}%" in messages[0]
    assert result.forces.shape == (1000, 2)
    assert result.details["warnings"] == messages


def test_record_in_which_an_axle_is_never_on_the_span_is_refused(table1_crossing):
    """Oracle: the crossing's kinematics - the second axle (4 m behind) enters at 4 / 20 =
    0.2 s, so a record of the first 0.15 s never sees it: refused, naming axle 2."""
    scenario, sim = table1_crossing
    record = sim.record
    early = replace(record, time=record.time[:150], values=record.values[:150])
    with pytest.raises(RecordError, match="axle 2 is never on the span"):
        identify(scenario, early)


@pytest.fixture(scope="module")
def node_layout():
    """Four modes, gauges at L/4, L/2 and 3L/4 (every node of mode 4), and the same layout
    with three modes; the noise-free simulation of the four-mode model."""
    positions = [6.85, 13.7, 20.55]
    four = table1(bridge={"modes": 4}, sensors={"positions": positions})
    three = table1(bridge={"modes": 3}, sensors={"positions": positions})
    return four, three, simulate(four)


@pytest.mark.parametrize("method", METHODS)
def test_a_mode_no_sensor_sees_is_dropped_with_a_warning(method, node_layout):
    """Oracle: sin(4 pi x / L) = 0 at x = L/4, L/2, 3L/4, so mode 4 adds nothing to these
    gauges and the uncoupled modes 1-3 explain the record alone: identification with mode 4
    dropped (and a warning naming it) equals identification with a three-mode model, and
    recovers the simulator's static weights (gross within 2%)."""
    four, three, sim = node_layout
    record = sim.record
    result, messages = identify_with_warnings(four, record, method=method)
    assert len(messages) == 1 and messages[0].startswith("mode 4 has a node at every sensor")
    assert result.gross_weight == pytest.approx(sim.static_axle_weights.sum(), rel=0.02)
    reference = identify(three, record, method=method)
    assert np.allclose(result.forces, reference.forces, rtol=1e-6, atol=1e-6 * 1e5,
                       equal_nan=True)
    assert result.axle_weights == pytest.approx(reference.axle_weights, rel=1e-6)


def test_step_condition_numbers_are_the_load_matrix_singular_values():
    """Oracle: the definition by the SVD - sigma_ref / sigma_min of each step's load matrix
    (the modal input of the axles on the span), NaN with no axle on it, inf with more axles
    on it than modes (a singular matrix, not solved for) or sigma_min^2 below 1e-13 of
    sigma_max^2 (an axle over a support)."""
    from movingforce.identification.conditioning import (
        reference_column_norm,
        step_condition_numbers,
    )
    from movingforce.model.measure import Record
    from movingforce.model.operator import make_operator
    from movingforce.scenario import scenario_from_dict
    from scenarios import table1_dict

    data = table1_dict(bridge={"modes": 2})
    data["vehicle"] = {"model": "forces", "speed": 20.0, "axle_offsets": [0.0, 3.0, 7.0],
                       "entry_time": 0.3,
                       "axle_weights": [4e4, 6e4, 6e4]}
    scenario = scenario_from_dict(data)
    time = np.arange(0.0, scenario.crossing_end() + 0.3, 0.005)
    operator = make_operator(scenario, Record(time, np.zeros((time.size, scenario.sensors.count)),
                                              scenario.sensors.names, scenario.sensors.quantity))
    condition = step_condition_numbers(operator)
    reference = reference_column_norm(operator.beam)
    counts = operator.on_span.sum(axis=1)
    assert (counts == 3).any() and (counts == 1).any() and (counts == 0).any()
    for t in range(time.size):
        on = operator.on_span[t]
        if not on.any():
            assert np.isnan(condition[t])
        elif on.sum() > 2:
            assert condition[t] == np.inf
        else:
            values = np.linalg.svd(operator.influence[t][:, on], compute_uv=False)
            if values[-1] ** 2 <= 1e-13 * values[0] ** 2:  # an axle over a support
                assert condition[t] == np.inf
            else:
                assert condition[t] == pytest.approx(reference / values[-1], rel=1e-9)
