"""Sensor planning (planning.py): the Table 5 rule beside simulated errors of gauge layouts."""

import json

import numpy as np
import pytest

from movingforce.cli import main
from movingforce.scenario_files import example_text


def test_plan_recommends_more_gauges_for_less_error(capsys, tmp_path):
    """Oracle: eq. 25 by hand for Table 1 (sigma = (c / 1000 Hz) / (4 m / 27.4 m): 0.103 at
    15 m/s, 0.171 at 25 m/s, both <= 0.333, so Table 5 gives 7 gauges); averaging - 9 gauges
    give less error than 3 at the same speed; at a 50% target the smallest count (3) is
    recommended. One local process: the plan's rows are the same on any number of workers
    (test_studies), and a cluster would only add its start-up to the test."""
    path = tmp_path / "s.toml"
    path.write_text(example_text())
    with pytest.raises(SystemExit) as exit_info:
        main(["plan", str(path), "--speeds", "15,25", "--counts", "3,9", "--seeds", "2",
              "--target", "50", "--workers", "1", "--json", str(tmp_path / "plan.json")])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert "Table 5 gauges" in out and "recommended: 3" in out
    plan = json.loads((tmp_path / "plan.json").read_text())
    errors = plan["errors"]
    assert set(errors) == {"3@15", "9@15", "3@25", "9@25"}
    assert errors["9@15"] < errors["3@15"]  # more gauges average the noise down
    assert np.isfinite(list(errors.values())).all()
    assert [row["sigma"] for row in plan["rule"]] == pytest.approx(
        [c / 1000.0 / (4.0 / 27.4) for c in (15.0, 25.0)])
    assert [row["paper_gauges"] for row in plan["rule"]] == [7, 7]


SPAN = 20.0


def detection_scenario(quantities, positions, offsets=(0.0,), weights=(80e3,)):
    import movingforce as mf

    names = [f"g{i}" for i in range(len(quantities))]
    return mf.scenario_from_dict({
        "bridge": {"span": SPAN, "flexural_rigidity": 2.6581e10, "mass_per_length": 6067.0,
                   "modes": 3},
        "sensors": {"quantities": list(quantities), "positions": list(positions),
                    "names": names},
        "axle_detection": {"sensors": names},
        "vehicle": {"speed": 20.0, "axle_offsets": list(offsets), "model": "forces",
                    "axle_weights": list(weights)},
        "record": {"sampling_rate": 250.0}})


def test_axle_detection_plan_of_reactions_and_a_shear_is_the_closed_form():
    """Oracle: statics and the differences' noise - one axle P on the left reaction (peak
    P, step 1 at x = 0) reads P / (sqrt(2) 0.01 P) = 70.7 at 1% noise whatever P and v; a
    shear gauge at 0.1 L peaks at 0.9 P (step 1): 1 / (sqrt(2) 0.009); above 400 Hz the
    detector averages m = floor(rate / 400) samples (noise over sqrt(m)); the speed is the
    lag over L between the reactions, v^2 / (rate L); a spacing one sample's travel, v / rate;
    the rate for a 1.3 m spacing within 3% at 30 m/s is 30 / (0.03 1.3)."""
    from movingforce.studies.planning import plan_axle_detection

    scenario = detection_scenario(["reaction", "shear_force", "reaction"],
                                  [0.0, 0.1 * SPAN, SPAN])
    plan = plan_axle_detection(scenario, [10.0, 30.0], 250.0, noise=1.0)
    per = plan["rows"][0]["signatures"]  # RL at 0, V at 2, RR at 20 (order of channels)
    assert sorted(per) == pytest.approx(sorted([100 / np.sqrt(2), 100 / np.sqrt(2),
                                                100 / 0.9 / np.sqrt(2)]), rel=1e-3)
    assert plan["lag_length"] == pytest.approx(SPAN)
    for row in plan["rows"]:
        v = row["speed"]
        assert row["speed_resolution"] == pytest.approx(v * v / (250.0 * SPAN))
        assert row["spacing_resolution"] == pytest.approx(v / 250.0)
    assert plan["detectable"] and plan["needed_rate"] is None  # one axle: no spacing
    fast = plan_axle_detection(scenario, [30.0], 1000.0, noise=1.0)
    assert fast["detection_rate"] == 500.0
    assert fast["rows"][0]["detectability"] == pytest.approx(100 / np.sqrt(2) * np.sqrt(2),
                                                             rel=1e-3)
    tandem = detection_scenario(["reaction", "reaction"], [0.0, SPAN],
                                offsets=(0.0, 3.6, 4.9), weights=(60e3, 90e3, 90e3))
    plan = plan_axle_detection(tandem, [20.0, 30.0], 250.0, noise=1.0, tolerance=3.0)
    assert plan["needed_rate"] == pytest.approx(30.0 / (0.03 * 1.3))
    assert plan["lightest_axle"] == 60e3


def test_moment_gauges_alone_have_kinks_whose_detectability_falls_with_the_rate():
    """Oracle: the second difference - a moment gauge at mid-span has kinks of slope jump
    1/2, -1, 1/2 (N m per N per m) at 0, L/2, L; one axle P peaks at P L / 4, so the weakest
    (the supports') reads 0.5 P v / (rate sqrt(6) 0.01 P L / 4) at 1% noise: below the
    detection level on a 20 m span at 20 m/s and 250 Hz, and lower at 400 Hz."""
    from movingforce.studies.planning import format_axle_detection_plan, plan_axle_detection

    scenario = detection_scenario(["bending_moment"], [SPAN / 2])
    plan = plan_axle_detection(scenario, [20.0], 250.0, noise=1.0)
    expected = 0.5 * 20.0 / (250.0 * np.sqrt(6.0) * 0.01 * SPAN / 4)
    assert plan["rows"][0]["detectability"] == pytest.approx(expected, rel=2e-3)
    assert {s["order"] for s in plan["signatures"]} == {2}
    assert not plan["detectable"]
    assert "not detectable" in format_axle_detection_plan(plan)
    faster = plan_axle_detection(scenario, [20.0], 400.0, noise=1.0)
    assert faster["rows"][0]["detectability"] == pytest.approx(expected * 250 / 400, rel=2e-3)


def test_plan_detection_only_from_the_cli(capsys, tmp_path):
    """Oracle: the documented options - the closed-form axle-detection plan printed and in
    the JSON; refused in one line on a scenario without [axle_detection]."""
    from movingforce.field.calibration import toml_text

    data = {"bridge": {"span": SPAN, "flexural_rigidity": 2.6581e10,
                       "mass_per_length": 6067.0, "modes": 3},
            "sensors": {"quantities": ["reaction", "reaction"], "positions": [0.0, SPAN],
                        "names": ["RL", "RR"]},
            "axle_detection": {"sensors": ["RL", "RR"]},
            "vehicle": {"speed": 20.0, "axle_offsets": [0.0, 1.3], "model": "forces",
                        "axle_weights": [50e3, 50e3]},
            "record": {"sampling_rate": 250.0}}
    path = tmp_path / "s.toml"
    path.write_text(toml_text(data))
    with pytest.raises(SystemExit) as info:
        main(["plan", str(path), "--detection-only", "--speeds", "25", "--json",
              str(tmp_path / "p.json")])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "axle detection" in out and "recommended: 641 Hz" in out
    plan = json.loads((tmp_path / "p.json").read_text())["axle_detection"]
    assert plan["needed_rate"] == pytest.approx(25.0 / (0.03 * 1.3))
    del data["axle_detection"]
    path.write_text(toml_text(data))
    with pytest.raises(SystemExit) as info:
        main(["plan", str(path), "--detection-only"])
    err = capsys.readouterr().err
    assert info.value.code == 2 and err.count("\n") == 1 and "[axle_detection]" in err
