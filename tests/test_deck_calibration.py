"""Calibrating a slab-on-girder deck on runs in its lanes (calibration.py on decks), on records
of the independent grillage (tests/reference_grillage.py via tests/deck_calibration_cases.py):
the nominal site has girders 7% stiff, a slab 8% soft and gauge S3 reading 3% high."""

import json
import tomllib
import warnings

import numpy as np
import pytest

import deck_calibration_cases as cases
import movingforce as mf
from deck_cases import TRUCK
from movingforce.cli import main
from movingforce.errors import IdentificationError, MovingForceWarning
from movingforce.field.calibration import (
    calibrate,
    held_deck_parameters,
    make_run,
    toml_text,
)
from movingforce.formats.files import write_record

EXPLICIT = ["gauge.S1", "gauge.S2", "gauge.S3", "gauge.S4", "gauge.S5", "flexural_rigidity",
            "slab_flexural_rigidity"]


def test_a_deck_site_round_trips_through_toml_text():
    """Oracle: tomllib reads back what toml_text writes, the [bridge.deck] table and the
    top-level [[lanes]] array included."""
    site = cases.site()
    assert tomllib.loads(toml_text(site)) == json.loads(json.dumps(site))


@pytest.mark.slow
def test_one_run_per_lane_recovers_the_rigidities_and_the_gauge_factor():
    """One run of the two-axle truck per lane: the fit recovers the reference's girder EI
    within 1%, the slab's bending rigidity within 3% and gauge S3's factor (1.03) within 0.5%,
    where the nominal site is 7%, 8% and 3% off; a three-axle truck in lane 2 (not a
    calibration vehicle) weighs within 1.5% gross on the calibrated site, over 5% heavy on the
    nominal one."""
    nominal = cases.site()
    calibration = cases.calibration_runs(nominal, speeds=(18.0,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        result = calibrate(calibration, EXPLICIT, leave_one_out=False)
    factors = result.parameters
    assert factors["flexural_rigidity"] * cases.GIRDER_ERROR == pytest.approx(1.0, abs=0.01)
    assert factors["slab_flexural_rigidity"] * cases.SLAB_ERROR == pytest.approx(1.0, abs=0.03)
    assert factors["gauge.S3"] == pytest.approx(cases.GAUGE_ERROR, abs=0.005)
    deck = result.site["bridge"]["deck"]
    assert deck["girder_flexural_rigidity"] == pytest.approx(
        factors["flexural_rigidity"] * nominal["bridge"]["deck"]["girder_flexural_rigidity"])
    assert result.site["lanes"] == nominal["lanes"]
    other = cases.HELD_OUT["3 axles, lane 2"]
    before, _ = cases.weigh(nominal, other)
    after, _ = cases.weigh(result.site, other)
    assert before > 0.05
    assert abs(after) < 0.015


def test_runs_in_one_lane_hold_the_slab_at_nominal():
    """Runs in lane 1 only cannot tell the slab's stiffness from the gauge factors: it is held
    at nominal with a warning and said in the fit (and refused when asked for explicitly)."""
    nominal = cases.site()
    calibration = cases.calibration_runs(nominal, lanes=("1",), speeds=(18.0,))
    held = held_deck_parameters(calibration.runs)
    assert set(held) >= {"slab_flexural_rigidity", "slab_torsional_rigidity",
                         "girders[0].flexural_rigidity"}
    with pytest.raises(IdentificationError, match="cannot determine slab_flexural_rigidity: "
                                                  "every run drives one transverse line"):
        calibrate(calibration, EXPLICIT, leave_one_out=False)
    with pytest.warns(MovingForceWarning, match="held at the nominal value"):
        result = calibrate(calibration, EXPLICIT[:-1], leave_one_out=False)
    assert "held at the nominal value" in result.dropped["slab_flexural_rigidity"]
    assert result.site["bridge"]["deck"]["slab_flexural_rigidity"] == \
        nominal["bridge"]["deck"]["slab_flexural_rigidity"]
    assert "# not fitted slab_flexural_rigidity: held at the nominal value" in result.site_toml()


def test_a_deck_site_without_lanes_is_refused_in_one_line():
    nominal = cases.site()
    nominal.pop("lanes")
    with pytest.raises(mf.ScenarioError, match=r"run 1: the site's \[bridge.deck\] needs its "
                                               r"\[\[lanes\]\]"):
        make_run(nominal, cases.run_data({**TRUCK, "lane": "1"}, 2.0), None, [1.0, 1.0],
                 "run 1")


@pytest.mark.slow
def test_three_runs_per_lane_weigh_other_trucks_within_one_and_a_half_percent():
    """The issue's target: calibrated by default (every parameter the runs determine) on three
    runs per lane of one truck, four other trucks - other lanes' lines (0.4 and 0.5 m off the
    centres), three and five axles, both directions - weigh within 1.5% gross with the static
    method; on the nominal site every one is over 5% heavy."""
    nominal = cases.site()
    calibration = cases.calibration_runs(nominal)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        result = calibrate(calibration, leave_one_out=False)
    assert {"slab_flexural_rigidity", "flexural_rigidity", "gauge.S3"} <= set(result.parameters)
    for vehicle in cases.HELD_OUT.values():
        before, _ = cases.weigh(nominal, vehicle)
        after, _ = cases.weigh(result.site, vehicle)
        assert before > 0.05
        assert abs(after) < 0.015


def run(args, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([str(a) for a in args])
    captured = capsys.readouterr()
    return exit_info.value.code, captured.out, captured.err


@pytest.mark.slow
def test_cli_calibrates_a_deck_and_identify_weighs_with_the_fitted_site(tmp_path, capsys):
    """End to end from files: a deck site, one run per lane (record CSVs of the reference,
    each run naming its lane), `calibrate --influence-lines` writes a site whose [bridge.deck]
    holds the fitted rigidities and keeps the [[lanes]], and lines per lane (a lane column);
    `identify --site` weighs a run within 1.5% gross with the static method and with the
    lane's measured lines; `influence-lines` fits them per lane too."""
    nominal = cases.site()
    (tmp_path / "site.toml").write_text(toml_text(nominal))
    lines = ['[calibration]\nsite = "site.toml"\n'
             f"parameters = {json.dumps(EXPLICIT)}\n"]
    for lane in ("1", "2"):
        vehicle = {**TRUCK, "lane": lane, "speed": 18.0}
        duration = cases.duration_of(vehicle)
        time, strains, weights = cases.reference_record(vehicle, duration)
        data = cases.run_data(vehicle, duration)
        layout = {"vehicle": {k: v for k, v in data["vehicle"].items()
                              if k not in ("model", "axle_weights")}}
        (tmp_path / f"lane{lane}.toml").write_text(toml_text(layout))
        sensors = mf.scenario_from_dict({**data, **nominal}).sensors
        write_record(tmp_path / f"lane{lane}.csv", mf.measure(time, strains, sensors))
        lines.append(f'[[calibration.runs]]\nscenario = "lane{lane}.toml"\n'
                     f'record = "lane{lane}.csv"\naxle_weights = {[float(w) for w in weights]}\n')
    (tmp_path / "calibration.toml").write_text("\n".join(lines))
    out, lines = tmp_path / "calibrated.toml", tmp_path / "il.csv"
    report = tmp_path / "report.html"
    code, text, err = run(["calibrate", tmp_path / "calibration.toml", "-o", out,
                           "--influence-lines", lines, "--report", report], capsys)
    assert code == 0, err
    assert lines.read_text().startswith("lane,position,S1,")
    assert "lane 2 S5" in report.read_text()  # the lines' misfit per (lane, gauge)
    assert "slab_flexural_rigidity" in text
    written = tomllib.loads(out.read_text())
    factor = written["bridge"]["deck"]["girder_flexural_rigidity"] / \
        nominal["bridge"]["deck"]["girder_flexural_rigidity"]
    assert factor * cases.GIRDER_ERROR == pytest.approx(1.0, abs=0.01)
    assert written["lanes"] == nominal["lanes"]
    forces = tmp_path / "forces.json"
    for method in ("static", "influence_line"):
        code, _, err = run(["identify", tmp_path / "lane2.toml", tmp_path / "lane2.csv",
                            "--site", out, "--method", method, "-o", tmp_path / "f.csv",
                            "--json", forces], capsys)
        assert code == 0, err
        assert sum(json.loads(forces.read_text())["axle_weights"]) == pytest.approx(
            float(np.sum(weights)), rel=0.015)
    code, text, err = run(["influence-lines", tmp_path / "calibration.toml", "-o",
                           tmp_path / "il2.csv", "--plot", tmp_path / "il.png", "--json",
                           tmp_path / "il.json"], capsys)
    assert code == 0, err
    assert "lane 1: influence lines of 5 gauges" in text and "lane 2: " in text
    assert set(json.loads((tmp_path / "il.json").read_text())["lanes"]) == {"1", "2"}
    assert (tmp_path / "il.png").stat().st_size > 0
