"""Identification on records from a model other than the identifying one (no inverse crime).

Records come from tests/reference_fe.py, an independent finite-element vehicle-bridge
simulator (Hermite beam of 48 elements, Rayleigh damping, a half-car with unsprung axle masses
on tyres, nodal-averaged moments), and are identified with the package's modal model given the
nominal values a user would have: a few modes, one guessed damping ratio, EI 5% off, gauges a
few centimetres off.
"""

import warnings

import numpy as np
import pytest

import movingforce as mf
from reference_fe import HalfCar, simulate_fe

SPAN, EI, MU = 25.0, 2.6581e10, 6067.0
GAUGES = np.array([SPAN * (i + 1) / 8 for i in range(7)])


def fe_record(offsets, masses, speed=20.0, span=SPAN, seed_noise=(0.0, 0)):
    """A half-car with axle masses crossing the FE beam; moments at seven gauges."""
    axles = len(offsets)
    vehicle = HalfCar(speed=speed, offsets=offsets, body_mass=masses["body"],
                      pitch_inertia=masses["pitch"], suspension_stiffness=[3e5] * axles,
                      suspension_damping=[5e3] * axles, axle_masses=[700.0] * axles,
                      tyre_stiffness=[1.75e6] * axles, entry_time=0.0)
    gauges = span * (np.arange(7) + 1) / 8
    duration = (span + offsets[-1]) / speed + 0.02
    return simulate_fe((span,), EI, MU, [vehicle], positions=gauges, duration=duration,
                       damping=((0.02, 3.0), (0.02, 30.0)))


def nominal_scenario(offsets, speed=20.0, span=SPAN, modes=5, gauge_error=0.0):
    """What a user would write: EI 5% high, one damping ratio, gauges ``gauge_error`` m off."""
    gauges = span * (np.arange(7) + 1) / 8 + gauge_error * np.array([1, -1, 1, -1, 1, -1, 1])
    return mf.scenario_from_dict({
        "bridge": {"span": span, "flexural_rigidity": 1.05 * EI, "mass_per_length": MU,
                   "modes": modes, "damping_ratio": 0.015},
        "sensors": {"quantity": "bending_moment", "positions": gauges.tolist()},
        "vehicle": {"speed": speed, "axle_offsets": list(offsets)},
    })


def identify_quietly(scenario, record, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.errors.MovingForceWarning)
        return mf.identify(scenario, record, **options)


def band_coverage(result, truth):
    inside = np.abs(result.forces - truth) <= 1.96 * result.force_std
    return float(np.nanmean(np.where(np.isfinite(truth) & np.isfinite(result.forces), inside,
                                     np.nan)))


@pytest.fixture(scope="module")
def two_axle():
    offsets = (0.0, 4.0)
    fe = fe_record(offsets, {"body": 17000.0, "pitch": 20000.0})
    return offsets, fe


@pytest.mark.parametrize("noise", [0.0, 2.0])
def test_two_axle_crossing_from_an_independent_fe_model(two_axle, noise):
    """Oracle: the contact forces and static axle loads of the independent FE simulator. The
    issue's targets on mismatched records: whole-crossing eq. 24 <= 3% per axle, axle weights
    <= 1%, gross <= 0.5%, and the default method's 95% band covering >= 85% of the true
    samples, with and without noise."""
    offsets, fe = two_axle
    scenario = nominal_scenario(offsets, gauge_error=0.02)
    record = mf.measure(fe.time, fe.moment, scenario.sensors, noise_percent=noise, seed=4)
    truth = np.where(fe.on_span, fe.contact_force, np.nan)
    result = identify_quietly(scenario, record)
    assert np.all(mf.identification_error(result.forces, truth) <= 3.0)
    weights = fe.static_axle_loads
    assert np.all(np.abs(result.axle_weights / weights - 1) <= 0.01)
    assert abs(result.gross_weight / weights.sum() - 1) <= 0.005
    assert band_coverage(result, truth) >= 0.85


def test_without_the_static_correction_the_same_record_is_misread(two_axle):
    """Oracle: the same FE record (a control) - the n-mode series alone cannot explain the
    quasi-static moment of the modes it leaves out, and the weights or forces are visibly
    worse; the static correction is what makes the difference."""
    offsets, fe = two_axle
    scenario = nominal_scenario(offsets)
    record = mf.measure(fe.time, fe.moment, scenario.sensors)
    truth = np.where(fe.on_span, fe.contact_force, np.nan)
    corrected = identify_quietly(scenario, record)
    bare = identify_quietly(scenario.with_changes(static_correction=False), record)
    assert (mf.identification_error(bare.forces, truth).max()
            > 3 * mf.identification_error(corrected.forces, truth).max())


@pytest.fixture(scope="module")
def tridem():
    offsets = (0.0, 3.6, 10.0, 11.1, 12.2)
    fe = fe_record(offsets, {"body": 30000.0, "pitch": 500000.0}, span=35.0)
    return offsets, fe


@pytest.mark.parametrize("noise", [0.0, 2.0])
def test_five_axle_truck_with_a_tridem_on_35m(tridem, noise):
    """Oracle: the independent FE simulator's static axle loads. The issue's targets for a
    5-axle truck with a tridem (1.1 m spacings) on a 35 m bridge, mismatched model: gross
    <= 1%, tridem <= 2%, steer and drive axles <= 3%; the band covers >= 85%."""
    offsets, fe = tridem
    scenario = nominal_scenario(offsets, span=35.0, modes=5, gauge_error=0.02)
    record = mf.measure(fe.time, fe.moment, scenario.sensors, noise_percent=noise, seed=1)
    result = identify_quietly(scenario, record)
    weights = fe.static_axle_loads
    assert result.groups == ((1,), (2,), (3, 4, 5))
    errors = result.axle_weights / weights - 1
    assert abs(result.gross_weight / weights.sum() - 1) <= 0.01
    assert abs(result.group_weights[2] / weights[2:].sum() - 1) <= 0.02
    assert np.all(np.abs(errors[:2]) <= 0.03)
    truth = np.where(fe.on_span, fe.contact_force, np.nan)
    assert band_coverage(result, truth) >= 0.85


@pytest.mark.slow  # a 160-element FE crossing of 2 x 20 m: `make test-all`
def test_five_axle_truck_on_a_two_span_continuous_bridge():
    """Oracle: the independent FE simulator's static axle loads on a 2 x 20 m continuous
    beam (160 elements, Rayleigh damping), the truck with unsprung axle masses; identified with
    the nominal FE model (EI 3% high, 8 modes, one guessed damping ratio). The issue's targets
    on continuous bridges: gross <= 1.5%, tridem <= 3%."""
    offsets = (0.0, 3.6, 10.0, 11.1, 12.2)
    vehicle = HalfCar(speed=20.0, offsets=offsets, body_mass=30000.0, pitch_inertia=500000.0,
                      suspension_stiffness=[3e5] * 5, suspension_damping=[5e3] * 5,
                      axle_masses=[700.0] * 5, tyre_stiffness=[1.75e6] * 5, entry_time=0.0)
    gauges = [40.0 * (i + 1) / 8 for i in range(7)]
    fe = simulate_fe((20.0, 20.0), EI, MU, [vehicle], positions=gauges,
                     duration=(40.0 + offsets[-1]) / 20.0 + 0.02, elements=160,
                     damping=((0.02, 3.0), (0.02, 30.0)))
    scenario = mf.scenario_from_dict({
        "bridge": {"spans": [20.0, 20.0], "flexural_rigidity": 1.03 * EI, "mass_per_length": MU,
                   "modes": 8, "damping_ratio": 0.015},
        "sensors": {"quantity": "bending_moment", "positions": gauges},
        "vehicle": {"speed": 20.0, "axle_offsets": list(offsets)},
    })
    record = mf.measure(fe.time, fe.moment, scenario.sensors, noise_percent=1.0, seed=2)
    result = identify_quietly(scenario, record)
    weights = fe.static_axle_loads
    assert abs(result.gross_weight / weights.sum() - 1) <= 0.015
    assert abs(result.group_weights[2] / weights[2:].sum() - 1) <= 0.03


@pytest.fixture(scope="module")
def first_window(two_axle):
    """(scenario, levels): the nominal scenario of the two-axle FE record and the noise levels
    its smoother fit finds on noise seed 4 (a site record's first window)."""
    offsets, fe = two_axle
    scenario = nominal_scenario(offsets, gauge_error=0.02)
    first = identify_quietly(scenario, mf.measure(fe.time, fe.moment, scenario.sensors,
                                                  noise_percent=2.0, seed=4))
    return scenario, first.details["noise_levels"]


def test_held_noise_levels_are_kept_where_the_record_does_not_reject_them(two_axle,
                                                                           first_window):
    """Oracle: the independent FE simulator's record, mismatched model (a window of a site
    record after the first). Levels fitted on one noise seed, held on another: the force
    random walk and the model error are kept (the record does not reject them) and the result
    is the smoother's with those levels given - the same forces but for the rounding of the
    levels' logarithms - with the weights and the band's coverage of the targets above; a
    level far off is rejected and searched again."""
    _, fe = two_axle
    scenario, levels = first_window
    truth = np.where(fe.on_span, fe.contact_force, np.nan)
    assert levels["source"] == "fitted"
    record = mf.measure(fe.time, fe.moment, scenario.sensors, noise_percent=2.0, seed=9)
    held = identify_quietly(scenario, record, held_levels=levels)
    assert held.details["noise_levels"]["source"] == "held"
    assert held.details["model_error_fractions"] == levels["model_error_fractions"]
    given = identify_quietly(scenario, record,
                             model_error=levels["model_error_fractions"][0],
                             force_noise=held.details["force_noise"])
    assert held.details["noise_levels"]["force_noise_relative"] == \
        levels["force_noise_relative"]
    assert np.allclose(held.forces, given.forces, rtol=1e-9, atol=0, equal_nan=True)
    assert np.allclose(held.force_std, given.force_std, rtol=1e-9, atol=0, equal_nan=True)
    weights = fe.static_axle_loads
    assert np.all(np.abs(held.axle_weights / weights - 1) <= 0.01)
    assert band_coverage(held, truth) >= 0.85
    far = identify_quietly(scenario, record, held_levels={**levels,
                                                          "model_error_fractions": [0.2]})
    assert far.details["noise_levels"]["source"] == "refitted"
    assert far.details["model_error_fractions"][0] < 0.1
    assert np.all(np.abs(far.axle_weights / weights - 1) <= 0.01)


def test_held_levels_weigh_as_levels_refitted_on_the_record(two_axle, first_window):
    """Oracle: the independent FE simulator's record (mismatched model: EI 5% off, one
    damping ratio, gauges 2 cm off), the weights of a fresh fit of the same record. The force
    random walk and the model error fitted on one noise seed and held on another (a later
    window of a site record) give axle weights within 0.2% of the levels searched again on
    that record, and the band keeps its coverage of the FE contact forces."""
    _, fe = two_axle
    scenario, levels = first_window
    truth = np.where(fe.on_span, fe.contact_force, np.nan)
    record = mf.measure(fe.time, fe.moment, scenario.sensors, noise_percent=2.0, seed=9)
    held = identify_quietly(scenario, record, held_levels=levels)
    refitted = identify_quietly(scenario, record)
    assert held.details["noise_levels"]["source"] == "held"
    assert refitted.details["noise_levels"]["source"] == "fitted"
    assert np.all(np.abs(held.axle_weights / refitted.axle_weights - 1) <= 0.002)
    assert band_coverage(held, truth) >= 0.85


def test_a_window_the_held_levels_do_not_explain_refits_them(two_axle, first_window):
    """Oracle: the noise model - the white-noise variance is estimated sample by sample
    (fourth differences), so white noise 5x stronger in the second half of a window is
    explained without the held levels moving (they are kept); a slow disturbance of 5x the
    noise (correlated over ~20 samples, which fourth differences do not see) is what the
    model error must take up, and the likelihood test rejects the held levels."""
    from scipy.ndimage import gaussian_filter1d

    _, fe = two_axle
    scenario, levels = first_window
    record = mf.measure(fe.time, fe.moment, scenario.sensors, noise_percent=2.0, seed=9)
    half = record.values.shape[0] // 2
    std = 0.02 * np.sqrt(np.mean(fe.moment**2, axis=0))
    rng = np.random.default_rng(3)

    def with_second_half(extra):
        values = record.values.copy()
        values[half:] += extra
        return mf.Record(record.time, values, record.names, record.quantity)

    white = with_second_half(np.sqrt(24.0) * std * rng.normal(size=(record.values.shape[0]
                                                                     - half, 7)))
    assert identify_quietly(scenario, white, held_levels=levels
                            ).details["noise_levels"]["source"] == "held"
    slow = gaussian_filter1d(rng.normal(size=(record.values.shape[0] - half, 7)), 20, axis=0)
    slow = with_second_half(5.0 * std * slow / slow.std(axis=0))
    refit = identify_quietly(scenario, slow, held_levels=levels).details["noise_levels"]
    assert refit["source"] == "refitted"
    assert refit["model_error_fractions"][0] > 10 * levels["model_error_fractions"][0]
