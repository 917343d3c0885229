"""Site calibration on pre-weighed trucks (calibration.py, ``movingforce calibrate``)."""

import json
import sys
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

import browser
import movingforce as mf
from movingforce.cli import main
from movingforce.errors import IdentificationError, MovingForceWarning
from movingforce.field.calibration import (
    CalibrationInput,
    calibrate,
    free_vibration,
    load_calibration,
    make_run,
    toml_text,
)
from movingforce.formats.files import write_record

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

SPAN, EI, MU = 20.0, 2.0e10, 6000.0
WEIGHTS = [60e3, 90e3]


def site(quantity="displacement", ei=EI):
    sensors = {"quantity": quantity, "positions": [5.0, 10.0, 15.0]}
    if quantity == "strain":
        sensors["neutral_axis_distance"] = 0.5
    return {"bridge": {"span": SPAN, "flexural_rigidity": ei, "mass_per_length": MU,
                       "modes": 3, "damping_ratio": 0.02}, "sensors": sensors}


def vehicle(speed):
    return {"vehicle": {"speed": speed, "axle_offsets": [0.0, 4.0]}}


def record_of(truth: dict, speed: float, tail: float = 0.0, scale: float = 1.0):
    """A noise-free record of the site ``truth`` crossed by constant forces at WEIGHTS."""
    data = {**truth, "vehicle": {**vehicle(speed)["vehicle"], "model": "forces",
                                 "axle_weights": WEIGHTS},
            "record": {"sampling_rate": 200.0, "duration": (SPAN + 4.0) / speed + tail}}
    simulation = mf.simulate(mf.scenario_from_dict(data))
    return mf.Record(simulation.time, scale * simulation.responses,
                     simulation.record.names, simulation.record.quantity)


def runs_of(nominal: dict, truth: dict, speeds=(15.0, 20.0), tail=0.0):
    return tuple(make_run(nominal, vehicle(v), record_of(truth, v, tail), WEIGHTS,
                          f"run {i + 1}") for i, v in enumerate(speeds))


def test_free_vibration_recovers_a_known_frequency_and_damping_ratio():
    """Oracle: the generating formula - two channels of exp(-zeta w t) cos(w_d t + phase)
    with f = 4.3 Hz, zeta = 0.018 (w_d = w sqrt(1 - zeta^2)), 0.1 % noise: the fit returns
    f and zeta within 3 standard uncertainties, and those uncertainties are small."""
    t = np.arange(0, 4.0, 1e-3)
    f, zeta = 4.3, 0.018
    w = 2 * np.pi * f
    wd = w * np.sqrt(1 - zeta**2)
    clean = np.column_stack([np.exp(-zeta * w * t) * np.cos(wd * t + p) * a
                             for p, a in ((0.3, 1.0), (1.4, 0.6))])
    noisy = clean + 1e-3 * np.random.default_rng(0).standard_normal(clean.shape)
    fit = free_vibration(t, noisy, [4.0])
    assert abs(fit.frequencies[0] - f) < 3 * fit.frequency_std[0] + 1e-9
    assert abs(fit.damping_ratios[0] - zeta) < 3 * fit.damping_std[0] + 1e-9
    assert fit.frequency_std[0] < 1e-3 * f and fit.damping_std[0] < 1e-3
    exact = free_vibration(t, clean, [4.6])
    assert exact.frequencies[0] == pytest.approx(f, rel=1e-7)
    assert exact.damping_ratios[0] == pytest.approx(zeta, rel=1e-6)
    assert exact.amplitudes[0] == pytest.approx([1.0, 0.6], rel=1e-6)


def test_noise_free_static_fit_returns_the_true_ei_factor():
    """Oracle: the record's own truth - deflection gauges read P-proportional w ~ 1 / EI, so
    records of a bridge with 0.9 EI, noise-free, fitted for flexural_rigidity alone from
    the nominal EI, give the factor 0.9 (and zero residual)."""
    runs = runs_of(site(), site(ei=0.9 * EI))
    fit = calibrate(CalibrationInput(site(), runs), ["flexural_rigidity"],
                    leave_one_out=False)
    assert fit.parameters["flexural_rigidity"] == pytest.approx(0.9, rel=1e-4)
    assert np.all(fit.residuals_after < 1e-3) and np.all(fit.residuals_before > 0.05)
    assert fit.site["bridge"]["flexural_rigidity"] == pytest.approx(0.9 * EI, rel=1e-4)


def test_gauge_sensitivity_goes_into_the_site_scale():
    """Oracle: a gauge reading 1.05x the model (its record multiplied by 1.05): the fitted
    sensitivity is 1.05 and the site's ``[sensors] scale`` is 1 / 1.05 for it, 1 for the
    others, so identify reading the record with that scale sees the model's response."""
    nominal = site("bending_moment")
    runs = []
    for i, speed in enumerate((15.0, 20.0)):
        record = record_of(nominal, speed)
        values = record.values * np.array([1.0, 1.05, 1.0])
        runs.append(make_run(nominal, vehicle(speed), mf.Record(
            record.time, values, record.names, record.quantity), WEIGHTS, f"run {i}"))
    fit = calibrate(CalibrationInput(nominal, tuple(runs)), ["gauge.S1", "gauge.S2",
                                                            "gauge.S3"], leave_one_out=False)
    assert fit.parameters["gauge.S2"] == pytest.approx(1.05, rel=1e-4)
    assert fit.site["sensors"]["scale"] == pytest.approx([1.0, 1 / 1.05, 1.0], rel=1e-4)


def test_ei_and_all_strain_gauge_factors_are_refused_or_dropped():
    """Oracle: strain = s M d / EI with M statically determinate: (EI c, s c) for any c
    gives the same response, a null direction of the Jacobian. Asked explicitly for both,
    calibrate refuses in one line; by default EI is dropped with a warning saying why."""
    nominal = site("strain")
    runs = runs_of(nominal, site("strain", ei=0.9 * EI))
    wanted = ["gauge.S1", "gauge.S2", "gauge.S3", "flexural_rigidity"]
    with pytest.raises(IdentificationError, match="cannot determine flexural_rigidity"):
        calibrate(CalibrationInput(nominal, runs), wanted, leave_one_out=False)
    with pytest.warns(MovingForceWarning, match="flexural_rigidity not fitted"):
        fit = calibrate(CalibrationInput(nominal, runs), leave_one_out=False)
    assert "flexural_rigidity" in fit.dropped
    # the gauges absorb the 1 / 0.9 of the strain
    assert [fit.parameters[g] for g in wanted[:3]] == pytest.approx([1 / 0.9] * 3, rel=1e-3)


def test_an_unknown_parameter_is_named():
    """Oracle: the parameter names - a gauge the site does not have is refused, naming it
    and the candidates."""
    nominal = site("strain")
    runs = runs_of(nominal, nominal, speeds=(15.0,))
    with pytest.raises(IdentificationError, match="unknown parameter 'gauge.X9'.*gauge.S1"):
        calibrate(CalibrationInput(nominal, runs), ["gauge.X9"], leave_one_out=False)


def test_the_free_vibration_separates_ei_from_the_gauges():
    """Oracle: f1 = (pi / L)^2 sqrt(EI / mu) / 2 pi - with the free vibration recorded after
    the truck, the first frequency fixes EI (0.9), and the strain gauges' sensitivities
    are then 1 (the records were not scaled)."""
    nominal = site("strain")
    runs = runs_of(nominal, site("strain", ei=0.9 * EI), tail=2.0)
    fit = calibrate(CalibrationInput(nominal, runs), leave_one_out=False)
    assert fit.parameters["flexural_rigidity"] == pytest.approx(0.9, rel=1e-3)
    for gauge in ("gauge.S1", "gauge.S2", "gauge.S3"):
        assert fit.parameters[gauge] == pytest.approx(1.0, abs=2e-3)
    f1 = (np.pi / SPAN) ** 2 * np.sqrt(0.9 * EI / MU) / (2 * np.pi)
    assert fit.frequencies["measured_mean"][0] == pytest.approx(f1, rel=1e-3)
    assert fit.damping_ratios[0] == pytest.approx(0.02, rel=1e-2)


def test_toml_text_round_trips_a_site():
    """Oracle: tomllib reads back what toml_text writes (arrays of tables included)."""
    data = {"bridge": {"span": 25.0, "modes": 5, "static_correction": True,
                       "damping_ratio": [0.01, 0.02], "segments": [
                           {"start": 1.0, "end": 2.0, "flexural_rigidity": 1e10}]},
            "sensors": {"quantity": "strain", "names": ["a", 'b"c'], "scale": [1.0, 0.5]}}
    assert tomllib.loads(toml_text(data)) == data


# --- the CLI ----------------------------------------------------------------------------------


def run(args, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([str(a) for a in args])
    captured = capsys.readouterr()
    return exit_info.value.code, captured.out, captured.err


def write_case(folder: Path, truth_ei=0.9, tail=2.0, weights=None, run_sensors=None):
    """Site, two run scenarios, their records and a calibration file; its path."""
    nominal = site("strain")
    (folder / "site.toml").write_text(toml_text(nominal))
    lines = ['[calibration]\nsite = "site.toml"\n']
    for i, speed in enumerate((15.0, 20.0)):
        layout = vehicle(speed)
        if run_sensors is not None:
            layout["sensors"] = run_sensors
        (folder / f"run{i}.toml").write_text(toml_text(layout))
        write_record(folder / f"run{i}.csv", record_of(site("strain", ei=truth_ei * EI),
                                                       speed, tail))
        lines.append(f'[[calibration.runs]]\nscenario = "run{i}.toml"\nrecord = "run{i}.csv"'
                     f"\naxle_weights = {weights or WEIGHTS}\n")
    (folder / "calibration.toml").write_text("\n".join(lines))
    return folder / "calibration.toml"


def test_cli_calibrate_writes_a_site_that_identify_uses(tmp_path, capsys):
    """Oracle: records of a bridge with 0.9 EI read by strain gauges: identify on the nominal
    site weighs 1 / 0.9 too much (strain = M d / EI), on the calibrated site (--site) the
    static weights within 1 %; the JSON holds the factor, the report embeds PNG figures."""
    calibration = write_case(tmp_path)
    out, fit, report = tmp_path / "calibrated.toml", tmp_path / "fit.json", tmp_path / "r.html"
    code, text, err = run(["calibrate", calibration, "-o", out, "--json", fit, "--report",
                           report], capsys)
    assert code == 0, err
    assert "flexural_rigidity" in text
    written = out.read_text()
    assert written.startswith("# Site calibrated by movingforce calibrate")
    assert "# fitted flexural_rigidity: factor 0.9" in written
    # the smoother's noise levels of the runs, for process to hold (scenario.NoiseLevels)
    levels = mf.scenario_from_dict({**tomllib.loads(written), **vehicle(15.0)}).noise_levels
    assert levels.force_noise > 0 and len(levels.model_error) == 1
    assert json.loads(fit.read_text())["parameters"]["flexural_rigidity"] == pytest.approx(
        0.9, rel=1e-3)
    html = report.read_text()
    assert html.count("data:image/png;base64,") >= 2 and "leave one run out" in html
    if browser.available():  # a real browser decodes every figure, no script error
        page = browser.load_page(report, tmp_path / "profile")
        assert page.figures_loaded == (html.count("<img "),) * 2 and page.console == []
    rows = json.loads(fit.read_text())["leave_one_out"]
    for row in rows:
        assert sum(row["before"]) / sum(WEIGHTS) == pytest.approx(1 / 0.9, rel=0.01)
        assert sum(row["after"]) / sum(WEIGHTS) == pytest.approx(1.0, rel=0.01)
    forces = tmp_path / "forces.json"
    code, _, err = run(["identify", tmp_path / "run0.toml", tmp_path / "run0.csv", "--site",
                        out, "--method", "static", "-o", tmp_path / "f.csv", "--json", forces],
                       capsys)
    assert code == 0, err
    assert sum(json.loads(forces.read_text())["axle_weights"]) == pytest.approx(
        sum(WEIGHTS), rel=0.01)


def test_cli_calibrate_measures_influence_lines_that_weigh_another_crossing(tmp_path, capsys):
    """Oracle: the static weights of a crossing not among the runs (17.5 m/s, between the
    runs' 15 and 20 m/s) on the 0.9 EI bridge - `calibrate --influence-lines` names the
    measured lines in the site's [influence_lines] (relative to the site), the report shows
    them, and `identify --site --method influence_line` (no bridge model) weighs the truck
    within 1% gross, like the calibrated model."""
    calibration = write_case(tmp_path)
    (tmp_path / "out").mkdir()
    out, lines = tmp_path / "out" / "calibrated.toml", tmp_path / "il.csv"
    report = tmp_path / "r.html"
    code, text, err = run(["calibrate", calibration, "-o", out, "--influence-lines", lines,
                           "--report", report], capsys)
    assert code == 0, err
    assert tomllib.loads(out.read_text())["influence_lines"] == {"file": "../il.csv"}
    assert "Measured influence lines" in report.read_text()
    (tmp_path / "other.toml").write_text(toml_text(vehicle(17.5)))
    write_record(tmp_path / "other.csv", record_of(site("strain", ei=0.9 * EI), 17.5, 2.0))
    for method in ("influence_line", "static"):
        weights = tmp_path / f"{method}.json"
        code, _, err = run(["identify", tmp_path / "other.toml", tmp_path / "other.csv",
                            "--site", out, "--method", method, "-o", tmp_path / "f.csv",
                            "--json", weights], capsys)
        assert code == 0, err
        assert sum(json.loads(weights.read_text())["axle_weights"]) == pytest.approx(
            sum(WEIGHTS), rel=0.01)


@pytest.mark.parametrize("change, words", [
    ({"weights": [60e3, 90e3, 10e3]}, "'axle_weights' has 3 values, the run's vehicle has 2"),
    ({"run_sensors": {"quantity": "strain", "positions": [5.0, 10.0, 15.0],
                      "names": ["G1", "G2", "G3"], "neutral_axis_distance": 0.5}},
     "are not the site's"),
    ({"tail": 0.0, "parameters": True}, "cannot determine flexural_rigidity"),
    ({"flip": True}, "did not converge"),
    ({"missing": True}, "cannot read"),
])
def test_cli_calibrate_bad_input_is_one_line_and_writes_no_site(tmp_path, capsys, change,
                                                                words):
    """Oracle: the brief's error list - axle_weights not one per axle, other gauges than the
    site's, fewer runs than the parameters need (EI from strain without a free vibration),
    a fit that does not converge (records of the opposite sign: the sensitivities run to
    their bound), a missing record: one line, exit 2, no site file."""
    calibration = write_case(tmp_path, tail=change.get("tail", 2.0),
                             weights=change.get("weights"),
                             run_sensors=change.get("run_sensors"))
    if change.get("parameters"):
        text = calibration.read_text().replace(
            'site = "site.toml"\n', 'site = "site.toml"\nparameters = ["gauge.S1", '
            '"gauge.S2", "gauge.S3", "flexural_rigidity"]\n')
        calibration.write_text(text)
    if change.get("flip"):
        for i in range(2):
            path = tmp_path / f"run{i}.csv"
            lines = path.read_text().splitlines()
            flipped = [lines[0]] + [",".join([row.split(",")[0]] + [
                str(-float(v)) for v in row.split(",")[1:]]) for row in lines[1:]]
            path.write_text("\n".join(flipped) + "\n")
    if change.get("missing"):
        (tmp_path / "run1.csv").unlink()
    out = tmp_path / "calibrated.toml"
    code, _, err = run(["calibrate", calibration, "-o", out], capsys)
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


# --- the benchmark, fast ----------------------------------------------------------------------


@pytest.mark.slow  # five FE crossings, a calibration and four identifications: `make test-all`
def test_calibration_on_reference_fe_records_brings_other_trucks_within_target():
    """Oracle: the issue's target on records of the independent FE simulator
    (tests/reference_fe.py; EI 8 % low, a 2 m zone 25 % weaker, strain gauges, 1 % noise,
    half cars on roads A/B): after calibration on three runs of one truck, a 2- and a
    5-axle truck weigh within 2 % gross, 4 % per single axle and per group with the default
    identify; before calibration they are off by more than 5 %."""
    import bench_calibration as bench

    calibration = bench.calibration_runs(elements=48, substeps=2, tail=2.0, rate=500.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        fit = calibrate(calibration, leave_one_out=False)
    assert fit.parameters["flexural_rigidity"] == pytest.approx(bench.TRUE_EI, rel=0.01)
    assert fit.parameters["segments[0].flexural_rigidity"] == pytest.approx(
        bench.TRUE_ZONE, rel=0.02)
    rows = bench.evaluate(2, fit.site, elements=48, substeps=2, rate=500.0)
    before, after = bench.worst(rows, 4), bench.worst(rows, 5)
    assert after["gross"] < 2.0 and after["single"] < 4.0 and after["group"] < 4.0, after
    assert before["gross"] > 5.0, before


def test_load_calibration_reads_paths_relative_to_the_file(tmp_path):
    """Oracle: the file format - paths relative to the calibration file, one run per table;
    the files read are listed for the CLI's overwrite check."""
    folder = tmp_path / "deep"
    folder.mkdir()
    calibration = write_case(folder)  # the test runs elsewhere: relative to the file
    loaded = load_calibration(calibration)
    assert len(loaded.runs) == 2 and loaded.runs[0].axle_weights.tolist() == WEIGHTS
    assert {label for label, _ in loaded.files} >= {"site", "calibration.runs[1].record"}


def test_runs_that_disagree_are_named():
    """Oracle: the runs' own truth (WEIGHTS on a 0.9 EI bridge) - healthy runs give no
    finding; a run given weights 10x too high, one given its axles' weights swapped (90/60 kN
    for 60/90), and a run given twice are each named; the fit itself still runs."""
    truth, nominal = site(ei=0.9 * EI), site()
    healthy = runs_of(nominal, truth, speeds=(15.0, 20.0, 25.0))
    clean = calibrate(CalibrationInput(nominal, healthy), ["flexural_rigidity"],
                      leave_one_out=False)
    assert clean.findings == []
    heavy = make_run(nominal, vehicle(18.0), record_of(truth, 18.0),
                     [10 * w for w in WEIGHTS], "run heavy")
    swapped = make_run(nominal, vehicle(18.0), record_of(truth, 18.0), WEIGHTS[::-1],
                       "run swapped")
    for odd, words in ((heavy, "calibration run heavy: its record is 0.1"),
                       (swapped, "calibration run swapped: fits the calibrated model far worse"),
                       (healthy[0], "calibration run 1 and run 1 have the same record")):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MovingForceWarning)
            fit = calibrate(CalibrationInput(nominal, (*healthy, odd)), ["flexural_rigidity"],
                            leave_one_out=False)
        assert any(f.startswith(words) for f in fit.findings), fit.findings
        assert any(str(w.message).startswith(words) for w in caught)
        assert fit.to_dict()["findings"] == fit.findings
