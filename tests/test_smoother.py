"""The smoother (identification/methods/smoother.py) against the accuracy targets of the roadmap."""

import warnings
from dataclasses import replace

import numpy as np
import pytest

from movingforce.errors import IdentificationError, MovingForceWarning
from movingforce.identification import identify
from movingforce.model.measure import measure
from movingforce.simulate import simulate
from movingforce.studies.grids import Study, run_study, summarise
from movingforce.studies.metrics import identification_error
from movingforce.studies.paper import paper_tables
from scenarios import mixed_crossing, rough_road_dynamic_errors, table1, table1_dict

PAPER = paper_tables()
CELLS = 3 * 3 * 2  # spacings x noise levels x axles in each of the paper's Tables 2 and 3


def grid_means(span, method, seeds=10, options=None, noise_key="record.noise_percent",
               spacings=(2.0, 4.0, 8.0), noises=(1.0, 2.0, 5.0), workers=2):
    """Mean eq. 24 error per axle over the Tables 2/3 grid (spacing 2, 4, 8 m; noise 1, 2, 5%)
    or the cells of it given."""
    identify_grid = {"method": [method], **{k: [v] for k, v in (options or {}).items()}}
    study = Study(base=table1_dict(),
                  grid={"bridge.span": [span],
                        "vehicle.axle_spacings": [[spacing] for spacing in spacings],
                        noise_key: list(noises)},
                  identify=identify_grid, seeds=seeds)
    rows = run_study(study, workers=workers, progress=False)
    assert {r["status"] for r in rows} == {"ok"}
    assert all(r["coverage_1"] == 1.0 and r["coverage_2"] == 1.0 for r in rows)  # no gaps
    keys = ["vehicle.axle_spacings", noise_key]
    return [summarise(rows, keys, f"error_{axle}") for axle in (1, 2)]


def paper_cells(table):
    """(spacing, noise, axle, the paper's filtered error) for every cell of Table 2 or 3."""
    for spacing in (2, 4, 8):
        values = table[f"spacing_{spacing}m"]
        for i, noise in enumerate(table["noise_percent"]):
            for axle in (1, 2):
                yield spacing, noise, axle, values[f"axle{axle}"][i]


def assert_every_cell_within(means, table, fraction):
    """Ours <= fraction x the paper's in every one of the table's 18 cells."""
    checked = 0
    for spacing, noise, axle, paper in paper_cells(table):
        ours = means[axle - 1][(f"[{float(spacing)}]", str(float(noise)))][0]
        assert ours <= paper * fraction, (spacing, noise, axle, ours, paper)
        checked += 1
    assert checked == CELLS


def test_smoother_is_within_a_fifth_of_the_papers_table2_at_4m_and_2_percent():
    """Oracle: the paper's Table 2 at 4 m spacing and 2% noise (13.65%, 18.19%): the
    roadmap's fifth of it for each axle (mean of 10 seeds) - one cell of the grid below,
    the one the default suite checks."""
    means = grid_means(27.4, "smoother", spacings=(4.0,), noises=(2.0,), workers=1)
    table = PAPER["table2"]["spacing_4m"]
    column = list(PAPER["table2"]["noise_percent"]).index(2.0)
    for axle in (1, 2):
        ours = means[axle - 1][("[4.0]", "2.0")][0]
        assert ours <= table[f"axle{axle}"][column] / 5, (axle, ours)


@pytest.mark.slow  # a 9-point grid x seeds on a local cluster: `make test-all`
def test_smoother_is_within_a_fifth_of_the_papers_table2_in_every_cell():
    """Oracle: the paper's Table 2 (27.4 m, filtered errors); the roadmap's target is a fifth
    of the paper's error in each of the 18 cells (mean of 10 seeds)."""
    assert_every_cell_within(grid_means(27.4, "smoother"), PAPER["table2"], 1 / 5)


@pytest.mark.slow  # a 9-point grid x seeds on a local cluster: `make test-all`
def test_smoother_is_no_worse_than_the_papers_table3_in_any_cell():
    """Oracle: the paper's Table 3 (10 m, filtered errors): no worse in any of the 18 cells."""
    assert_every_cell_within(grid_means(10.0, "smoother"), PAPER["table3"], 1)


@pytest.mark.slow  # a 9-point grid x seeds on a local cluster: `make test-all`
def test_smoother_under_additive_noise_meets_the_same_bound():
    """Oracle: the paper's Table 2, a fifth of it in every cell, with additive noise of the
    same RMS level instead of eq. 23's multiplicative noise."""
    means = grid_means(27.4, "smoother", seeds=4, noise_key="record.rms_noise_percent")
    assert_every_cell_within(means, PAPER["table2"], 1 / 5)


def test_dynamic_part_on_a_rough_road_is_recovered():
    """Oracle: the simulator's interaction forces on ISO 8608 class C roads (3 seeds, 1%
    noise): at least half of the variation about the mean is recovered (dynamic error <= 50%,
    where a constant answer scores 100%, see test_metrics). Three seeds suffice: every one of
    seeds 0-9 scores 3-10%, so no mean over any of them comes near the bound (the road and
    noise seeds are the ones test_tikhonov uses)."""
    errors = rough_road_dynamic_errors("smoother", seeds=3)
    assert np.all(np.mean(errors, axis=0) <= 50)


@pytest.mark.parametrize("name, spacings, group",
                         [("diesel truck", [6.02, 1.30], [1, 2]),
                          ("concrete mixer", [3.35, 1.30], [1, 2]),
                          ("trailer", [3.40, 4.50, 1.24], [2, 3])])
def test_tandem_group_sums_within_3_percent(name, spacings, group):
    """Oracle: the simulator's static axle weights for the paper's Table 6 vehicles: a tandem
    group's sum and the gross weight within 3% at 1% noise (3 seeds), even where the single
    axles of the group (1.24-1.30 m apart) are hard to separate."""
    axles = len(spacings) + 1
    offsets = [0.0, *np.cumsum(spacings)]
    scenario = table1(vehicle={"axle_offsets": offsets, "mass": 6000.0 * axles,
                               "pitch_inertia": 20000.0 * axles, "axle_stiffness": 3e5,
                               "axle_damping": 3e3},
                      bridge={"modes": max(3, axles)})
    sim = simulate(scenario)
    for seed in range(3):
        record = measure(sim.time, sim.responses, scenario.sensors, noise_percent=1.0, seed=seed)
        result = identify(scenario, record, method="smoother")
        true_sum = sim.static_axle_weights[group].sum()
        assert result.axle_weights[group].sum() == pytest.approx(true_sum, rel=0.03), name
        assert result.gross_weight == pytest.approx(sim.static_axle_weights.sum(), rel=0.03)


def test_smoother_band_covers_the_truth():
    """Oracle: a Gaussian posterior - the true force lies within +-2 standard deviations at
    about 95% of the steps; at least 80% over 5 seeds on a class B road at 2% noise."""
    scenario = table1(road={"profile": "B", "seed": 2})
    sim = simulate(scenario)
    inside = []
    for seed in range(5):
        record = measure(sim.time, sim.responses, scenario.sensors, noise_percent=2.0, seed=seed)
        result = identify(scenario, record, method="smoother")
        on = sim.on_span
        assert result.force_std is not None and np.all(result.force_std[on] > 0)
        error = np.abs(result.forces - sim.forces_on_span)[on]
        inside.append(np.mean(error <= 2 * result.force_std[on]))
    assert np.mean(inside) > 0.8


def test_mixed_quantities_identify_with_the_smoother():
    """Oracle: the simulator's interaction forces; moments, a displacement and accelerations in
    one record (2% noise) give the forces within 2% and rebuilt responses within 5%."""
    scenario, sim, record = mixed_crossing()
    assert scenario.sensors.quantity == "mixed"
    result = identify(scenario, record, method="smoother")
    assert np.all(identification_error(result.forces, sim.forces_on_span) < 2)
    assert result.residuals.max() < 0.05


def test_smoother_takes_no_order_option(table1_crossing):
    """Oracle: the smoother's declared options (force_noise, at_rest): 'order' is Tikhonov's
    and is refused with the smoother named."""
    scenario, sim = table1_crossing
    with pytest.raises(IdentificationError, match="takes no option 'order'"):
        identify(scenario, sim.record, method="smoother", options={"order": 1})


@pytest.mark.parametrize("quantity", ["displacement", "acceleration", "velocity"])
def test_smoother_with_one_kind_of_sensor(quantity):
    """Oracle: the simulator's interaction forces; seven sensors of any one quantity (2% noise)
    give them within 1% over the crossing."""
    scenario = table1(sensors={"quantity": quantity})
    sim = simulate(scenario)
    record = measure(sim.time, sim.responses, scenario.sensors, noise_percent=2.0, seed=1)
    result = identify(scenario, record, method="smoother")
    assert np.all(identification_error(result.forces, sim.forces_on_span) < 1.0)


def test_the_within_group_share_holds_or_ties_a_groups_axles():
    """Oracle: the random-walk model of a group - a share near 0 (1e-8) correlates the
    tandem's force increments almost fully and their prior is shared, so both axles carry the
    same force at every step (within 0.1% of the largest); 0 itself is refused (a certain
    difference: a singular smoother); a share of 1 lets them differ (ten times more); the
    share, force noise and model error a fit reports, given back as options, rebuild that fit
    (the levels are its own, so the result is the same to round-off)."""
    scenario = table1(vehicle={"axle_offsets": [0.0, 1.3]})
    sim = simulate(scenario)
    measured = measure(sim.time, sim.responses, scenario.sensors, noise_percent=1.0, seed=5)
    fit = identify(scenario, measured, check_kinematics=False)
    assert fit.groups == ((1, 2),)
    share = fit.details["within_group_share"]
    assert share in (1e-4, 1e-2, 1.0)
    # the model error as the option takes it: a fraction of the RMS of the responses the
    # smoother ran on (the resampled record's by default)
    levels = {"force_noise": fit.details["force_noise"], "within_group_share": share,
              "model_error": fit.details["model_error_fractions"][0]}
    again = identify(scenario, measured, check_kinematics=False, options=levels)
    np.testing.assert_allclose(again.forces, fit.forces, rtol=1e-9, equal_nan=True)
    tied = identify(scenario, measured, check_kinematics=False,
                    options={**levels, "within_group_share": 1e-8})
    on = np.isfinite(tied.forces).all(axis=1)
    assert on.sum() > 100
    np.testing.assert_allclose(tied.forces[on, 0], tied.forces[on, 1],
                               rtol=0, atol=1e-3 * np.abs(tied.forces[on]).max())
    free = identify(scenario, measured, check_kinematics=False,
                    options={**levels, "within_group_share": 1.0})
    spread = [np.abs(r.forces[on, 0] - r.forces[on, 1]).max() for r in (tied, free)]
    assert spread[1] > 10 * spread[0]  # independent axles are free to differ
    for bad in (0.0, 1.5):
        with pytest.raises(IdentificationError, match="within_group_share"):
            identify(scenario, measured, within_group_share=bad)


def test_the_held_levels_test_is_the_exact_gain_of_a_quadratic_likelihood():
    """Oracle: closed form - for a quadratic log-likelihood -(x - m)^T A (x - m) / 2 central
    differences are exact, so the test's gain is (c - m)^T A (c - m) / 2 at any centre c; an
    axis the likelihood does not depend on is left out, and a centre on a bound with the
    maximum inside gets an infinite gain (outside: the axis is left out)."""
    from movingforce.identification.likelihood_ratio import quadratic_gain

    rng = np.random.default_rng(2)
    for _ in range(20):
        root = rng.normal(size=(3, 3))
        a = root @ root.T + 0.5 * np.eye(3)
        m, c = rng.normal(size=3), rng.normal(size=3)
        gain, told, probes = quadratic_gain(lambda x, a=a, m=m: -0.5 * (x - m) @ a @ (x - m),
                                            c, 0.25,
                                            1e-9)
        assert told.all() and len(probes) == 1 + 6 + 3
        assert gain == pytest.approx(0.5 * (c - m) @ a @ (c - m), rel=1e-9, abs=1e-12)
    gain, told, _ = quadratic_gain(lambda x: -(x[0] - 1.0) ** 2, np.array([0.0, 5.0]), 0.25,
                                   1e-6)
    assert list(told) == [True, False] and gain == pytest.approx(1.0)
    inside, _, _ = quadratic_gain(lambda x: -(x[0] - 1.0) ** 2, np.array([0.0]), 0.25, 1e-6,
                                  low=0.0, high=2.0)
    outside, told, _ = quadratic_gain(lambda x: -(x[0] + 1.0) ** 2, np.array([0.0]), 0.25,
                                      1e-6, low=0.0, high=2.0)
    assert inside == np.inf and outside == 0.0 and not told.any()


@pytest.mark.parametrize("held, message", [
    ("levels", "held_levels must be a dict"),
    ({"force_noise_relative": -1.0}, "force_noise_relative'] must be a positive"),
    ({"model_error_fractions": [0.01, "x"]}, "model_error_fractions'] must be a list"),
    ({"model_error_fractions": [0.0]}, "model_error_fractions'] must be a list"),
])
def test_bad_held_levels_are_refused_naming_the_key(held, message):
    """Oracle: the bad-input contract - levels that are not a dict of positive numbers are
    an IdentificationError naming the key, not a traceback or a silent default."""
    scenario = table1()
    sim = simulate(scenario)
    record = measure(sim.time, sim.responses, scenario.sensors, noise_percent=1.0, seed=0)
    with pytest.raises(IdentificationError, match=message):
        identify(scenario, record, held_levels=held)


def test_the_level_search_climbs_to_the_maximum_of_a_concave_likelihood():
    """Oracle: closed forms - a concave log-likelihood of known maximum m (a quadratic, and a
    log-likelihood-like -e^x + c x, maximum at log c) is found from a quadratic model away
    from it within the search's tolerance, in few evaluations (convergence, not a cap); an
    axis the likelihood does not depend on stays where it was, and a maximum beyond a bound
    ends on the bound."""
    from movingforce.identification.likelihood_ratio import climb, line_maximum, quadratic_model

    rng = np.random.default_rng(4)
    low, high = np.full(2, -14.0), np.full(2, -0.5)
    for _ in range(10):
        root = rng.normal(size=(2, 2))
        a = root @ root.T + 0.5 * np.eye(2)
        m = rng.uniform(-8.0, -3.0, size=2)
        calls = []

        def loglik(x, a=a, m=m, calls=calls):
            calls.append(1)
            return -0.5 * (x - m) @ a @ (x - m) * 100.0

        start = m + rng.uniform(-2.0, 2.0, size=2)
        model = quadratic_model(loglik, start, 0.25, 0.05, low, high)
        found = climb(loglik, model, 0.05, 0.05, low, high, limit=2.0)
        assert np.all(np.abs(found - m) <= 0.05)
        assert len(calls) <= 30
    # -e^x + c x: skewed like the random walk's likelihood, maximum at log(c)
    for c in (1e-3, 0.1, 5.0):
        known = {x: -np.exp(x) + c * x for x in (-2.25, -2.0, -1.75)}
        found = line_maximum(lambda x, c=c: -np.exp(x) + c * x, known, 0.01, -14.0, 3.0,
                             2.0)
        assert abs(found - np.log(c)) <= 0.05
    # the second axis does not matter: it is not moved; the first's maximum is beyond a bound
    flat_second = quadratic_model(lambda x: -((x[0] + 0.2) ** 2) * 50, np.array([-3.0, -4.0]),
                                  0.25, 0.05, low, high)
    found = climb(lambda x: -((x[0] + 0.2) ** 2) * 50, flat_second, 0.05, 0.05, low, high,
                  limit=2.0)
    assert found[0] == pytest.approx(-0.5) and found[1] == -4.0


@pytest.mark.parametrize("noise_percent", [0.0, 1.0])
def test_the_default_identification_is_continuous_in_the_record(noise_percent):
    """Oracle: continuity - a record perturbed by 1e-9 of each sample (the rounding of a file
    format's digits) gives forces within 1e-6 of the axle load and the same fitted noise
    levels, by the default method (the smoother, resampled to the model's band). On a clean
    record the filter loses its digits without a model error; a level search started there
    began from a point that rounding decided and ended 1e-4 of the load away."""
    from movingforce.scenario_files import example_scenario

    scenario = example_scenario("table1")
    scenario = scenario.with_changes(
        record=replace(scenario.record, noise_percent=noise_percent, seed=2))
    record = simulate(scenario).record
    rng = np.random.default_rng(7)
    perturbed = replace(record, values=record.values
                        * (1 + 1e-9 * rng.standard_normal(record.values.shape)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        results = [identify(scenario, r, check_kinematics=False) for r in (record, perturbed)]
    assert "resampled" in results[0].details  # the default path
    forces = [r.forces for r in results]
    np.testing.assert_array_equal(np.isnan(forces[0]), np.isnan(forces[1]))
    scale = np.nanmax(np.abs(forces[0]))
    assert np.nanmax(np.abs(forces[1] - forces[0])) < 1e-6 * scale
    levels = [r.details["noise_levels"] for r in results]
    assert levels[1]["force_noise_relative"] == pytest.approx(
        levels[0]["force_noise_relative"], rel=1e-4)


def test_correlation_times_are_each_columns_own():
    """Oracle: the definition - white noise has tau near 1, an AR(1) series with phi = 0.8
    (1 + phi) / (1 - phi) = 9; the columns' times from one transform are those of each
    column alone, to rounding."""
    from movingforce.identification.methods.smoother import correlation_time, correlation_times

    rng = np.random.default_rng(4)
    n = 20000
    white = rng.normal(size=n)
    ar = np.empty(n)
    ar[0] = 0.0
    shocks = rng.normal(size=n)
    for i in range(1, n):
        ar[i] = 0.8 * ar[i - 1] + shocks[i]
    columns = np.column_stack((white, ar))
    rows = np.ones(n, dtype=bool)
    taus = correlation_times(columns, rows)
    assert taus[0] == pytest.approx(1.0, abs=0.1)
    assert taus[1] == pytest.approx(9.0, rel=0.15)
    alone = [correlation_time(columns[:, [c]], rows) for c in range(2)]
    np.testing.assert_allclose(taus, alone, rtol=1e-12)
    assert np.array_equal(correlation_times(columns[:5], rows[:5]), [1.0, 1.0])


@pytest.mark.parametrize("phi", [0.0, 0.3, 0.6, 0.97])
def test_correlation_times_lag_by_lag_are_those_of_every_lag(phi):
    """Oracle: the definition written out - each lag's sum of products over the rows, every
    lag, then Geyer's initial positive sequence - for white to strongly correlated columns
    (short sequences summed lag by lag, long ones by the transform), one column at a time
    and their mean, with rows left out."""
    from movingforce.identification.methods.smoother import correlation_time, correlation_times

    rng = np.random.default_rng(11)
    size = 400
    shocks = rng.normal(size=(size, 3)) * np.array([1.0, 3.0, 0.5])
    columns = np.empty_like(shocks)
    columns[0] = shocks[0]
    for i in range(1, size):
        columns[i] = phi * columns[i - 1] + shocks[i]
    rows = np.ones(size, dtype=bool)
    rows[::7] = False

    def geyer(acf):
        rho = acf / acf[0]
        total = 0.0
        for k in range(1, acf.size - 1, 2):
            pair = rho[k] + rho[k + 1]
            if pair <= 0:
                break
            total += pair
        return max(1.0, 1.0 + 2.0 * total)

    r = columns[rows] - columns[rows].mean(axis=0)
    acf = np.array([[np.dot(r[: r.shape[0] - k, c], r[k:, c]) for c in range(3)]
                    for k in range(r.shape[0])])
    np.testing.assert_allclose(correlation_times(columns, rows),
                               [geyer(acf[:, c]) for c in range(3)], rtol=1e-10)
    assert correlation_time(columns, rows) == pytest.approx(geyer(acf.mean(axis=1)),
                                                            rel=1e-10)


def test_the_level_search_follows_steps_that_fall_short(monkeypatch):
    """Oracle: closed form - a log-likelihood far steeper below its maximum than above (the
    model error's where some samples are nearly noise-free: -e^-u - u, u = 3 (x - m), along
    one axis, a quadratic along the other), searched from near the lower bound of the steep
    axis (probed inwards only, so the first step is one probe step), has its maximum m found
    within the search's tolerance, and in fewer evaluations when a step that gains more than
    its model predicted is followed along its direction than by Newton steps alone."""
    from movingforce.identification import likelihood_ratio
    from movingforce.identification.likelihood_ratio import climb, quadratic_model

    low, high = np.array([-14.0, -6.0]), np.full(2, -0.5)
    m = np.array([-4.0, -5.0])

    def counted(undershoot, start):
        monkeypatch.setattr(likelihood_ratio, "UNDERSHOOT", undershoot)
        calls = []

        def loglik(x):
            calls.append(1)
            u = 3.0 * (x[1] - m[1])
            return 1e3 * (-np.exp(-u) - u) - 200.0 * (x[0] - m[0] + 0.2 * (x[1] - m[1])) ** 2

        model = quadratic_model(loglik, start, 0.25, 0.05, low, high)
        found = climb(loglik, model, 0.05, 0.05, low, high, limit=2.0)
        assert np.all(np.abs(found - m) <= 0.05), found
        return len(calls)

    for start in (np.array([-4.5, -5.9]), np.array([-4.0, -5.95]), np.array([-3.6, -5.8])):
        assert counted(1.25, start) < counted(np.inf, start)
