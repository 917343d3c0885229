import csv

import numpy as np
import pytest

from conftest import table1_dict
from movingforce.cli import main
from movingforce.errors import ScenarioError
from movingforce.studies import Study, build_scenario, run_study, study_from_dict


def small_study(**changes):
    settings = dict(
        base=table1_dict(),
        grid={"vehicle.axle_spacings": [[3.0], [6.0]], "record.noise_percent": [1.0, 3.0]},
        identify={"method": ["interpretive", "static"]},
        seeds=2,
    )
    settings.update(changes)
    return Study(**settings)


def comparable(rows):
    return [{k: str(v) for k, v in row.items() if k != "runtime_s"} for row in rows]


def test_study_is_deterministic_whatever_the_number_of_workers():
    study = small_study()
    serial = run_study(study, workers=1, progress=False)
    parallel = run_study(study, workers=2, progress=False)
    assert len(serial) == 2 * 2 * 2 * 2
    assert comparable(serial) == comparable(parallel)
    # different seeds give different noise, the same seed the same
    errors = {(r["vehicle.axle_spacings"], r["record.noise_percent"], r["method"], r["seed"]):
              r["error_1"] for r in serial}
    assert errors[("[3.0]", 1.0, "interpretive", 0)] != errors[("[3.0]", 1.0, "interpretive", 1)]


def test_study_resumes_and_skips_finished_points(tmp_path):
    study = small_study()
    output = tmp_path / "runs.csv"
    full = run_study(study, output, workers=1, progress=False)
    with output.open() as handle:
        lines = handle.readlines()
    first_point = full[0]["point"]
    kept = [lines[0]] + [line for line in lines[1:] if line.startswith(first_point)]
    output.write_text("".join(kept))
    kept_runtimes = [row["runtime_s"] for row in csv.DictReader(kept)]
    resumed = run_study(study, output, workers=2, progress=False)
    assert comparable(resumed) == comparable(full)
    # the rows of the finished point are the old ones (same recorded runtimes): not rerun
    runtimes = [row["runtime_s"] for row in resumed if row["point"] == first_point]
    assert [str(r) for r in runtimes] == kept_runtimes
    again = run_study(study, output, workers=2, progress=False)
    assert comparable(again) == comparable(full)


def test_grid_conveniences():
    base = table1_dict()
    scenario = build_scenario(base, {"vehicle.axle_spacings": [1.3, 4.0], "sensors.count": 5})
    assert scenario.vehicle.layout.axle_offsets == pytest.approx((0.0, 1.3, 5.3))
    assert scenario.sensors.positions == pytest.approx([27.4 * i / 6 for i in range(1, 6)])
    scaled = build_scenario(base, {"bridge.span": 10.0})
    assert scaled.sensors.positions == pytest.approx([10.0 * i / 8 for i in range(1, 8)])


@pytest.mark.parametrize(
    "data, message",
    [
        ({"grid": {"bridge.span": 10.0}}, "non-empty list"),
        ({"grid": {"bridge.spam": [10.0]}}, "unknown key 'bridge.spam'"),
        ({"grid": {"bridge.span": [-1.0]}}, "bridge.span"),
        ({"identify": {"method": ["magic"]}}, "unknown method"),
        ({"identify": {"colour": ["red"]}}, "unknown identify option"),
        ({"study": {"seeds": 0}}, "seeds"),
        ({"tables": {}}, "unknown section"),
    ],
)
def test_invalid_studies_name_the_problem(data, message):
    with pytest.raises(ScenarioError, match=message):
        study_from_dict(data)


def test_study_cli(tmp_path, capsys):
    grid = tmp_path / "grid.toml"
    grid.write_text('[study]\nbase = "table1"\nseeds = 2\n[grid]\n'
                    '"record.noise_percent" = [1.0, 2.0]\n[identify]\nmethod = ["static"]\n')
    with pytest.raises(SystemExit) as exit_info:
        main(["study", str(grid), "-o", str(tmp_path / "runs.csv"), "--workers", "1"])
    assert exit_info.value.code == 0
    rows = list(csv.DictReader((tmp_path / "runs.csv").open()))
    assert len(rows) == 4 and {r["status"] for r in rows} == {"ok"}
    assert all(abs(float(r["weight_error_1"])) < 1.5 for r in rows)
    bad = tmp_path / "bad.toml"
    bad.write_text('[grid]\n"bridge.span" = [0.0]\n')
    with pytest.raises(SystemExit) as exit_info:
        main(["study", str(bad), "-o", str(tmp_path / "x.csv")])
    assert exit_info.value.code == 2
    assert "bridge.span" in capsys.readouterr().err


def test_plan_recommends_more_gauges_for_less_error(capsys, tmp_path):
    path = tmp_path / "s.toml"
    from movingforce.files import example_text

    path.write_text(example_text())
    with pytest.raises(SystemExit) as exit_info:
        main(["plan", str(path), "--speeds", "15,25", "--counts", "3,9", "--seeds", "2",
              "--target", "50", "--json", str(tmp_path / "plan.json")])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert "Table 5 gauges" in out and "recommended: 3" in out
    import json

    plan = json.loads((tmp_path / "plan.json").read_text())
    errors = plan["errors"]
    assert errors["9@15"] < errors["3@15"]  # more gauges average the noise down
    assert np.isfinite(list(errors.values())).all()
