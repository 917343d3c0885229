"""Ready examples (studies/examples.py, ``movingforce example NAME -o DIR``): every command
of each example's README.txt runs on the files written, and its outputs parse."""

import csv
import json
import tomllib

import pytest

from movingforce.cli import main
from movingforce.studies.examples import ALL_EXAMPLES, FOLDER_EXAMPLES, readme_commands

#: options whose value is a file a command writes
OUTPUT_OPTIONS = ("-o", "--output", "--json", "--report", "--forces", "--plot",
                  "--influence-lines")


def run(args, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([str(a) for a in args])
    captured = capsys.readouterr()
    return exit_info.value.code, captured.out, captured.err


def parsed(path):
    """The content of an output, read as its extension says (fails if it does not parse)."""
    if path.suffix == ".csv":
        rows = list(csv.DictReader(path.open(newline="")))
        assert rows, f"{path} has no rows"
        return rows
    if path.suffix == ".json":
        return json.loads(path.read_text())
    if path.suffix == ".toml":
        return tomllib.loads(path.read_text())
    if path.suffix == ".html":
        text = path.read_text()
        assert "<html" in text.lower()
        return text
    raise AssertionError(f"no reader for {path}")


def outputs_of(args):
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a in OUTPUT_OPTIONS]


#: each simulates and weighs records: 5 to 30 s (table1 runs in the default suite)
SLOW = {"site", "traffic", "bridge-only", "calibration", "deck", "articulated"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n
                                  for n in ALL_EXAMPLES])
def test_every_readme_command_runs_on_the_written_files(name, tmp_path, monkeypatch, capsys):
    """Oracle: the README contract - each line of README.txt that starts with 'movingforce'
    exits 0 in the example's folder and every file it names as an output exists and parses;
    the workflow's own claim holds (the simulated record is remade identically from its
    scenario, accuracy gives a COST 323 class, the calibrated stiffness is the simulated
    bridge's)."""
    folder = tmp_path / name
    code, out, err = run(["example", name, "-o", folder], capsys)
    assert code == 0, err
    assert (folder / "README.txt").exists() and "README.txt" in out
    commands = readme_commands(folder)
    assert commands, "README.txt lists no command"
    monkeypatch.chdir(folder)
    results = {}
    for args in commands:
        code, _, err = run(args, capsys)
        assert code == 0, f"{' '.join(args)}: {err}"
        for output in outputs_of(args):
            results[output] = parsed(folder / output)
    if name in ("site", "traffic"):
        reference = parsed(folder / "reference.csv")
        vehicles = results["vehicles.csv"]
        assert [r["vehicle"] for r in vehicles] == [r["vehicle"] for r in reference]
        assert results["accuracy.json"]["class"] in ("A(5)", "B+(7)", "B(10)")
    if name == "site":
        assert (folder / "remade.csv").read_bytes() == (folder / "record.csv").read_bytes()
        assert {r["direction"] for r in results["vehicles.csv"]} == {"left_to_right",
                                                                     "right_to_left"}
    if name == "deck":  # process: each truck in its lane from its lane's detectors
        from movingforce.field.accuracy import read_vehicle_table, relative_errors

        errors = relative_errors(read_vehicle_table(folder / "vehicles.csv"),
                                 read_vehicle_table(folder / "reference.csv"))
        assert errors.lanes.compared == 2 and not errors.lanes.wrong
        assert max(abs(errors["gross_weight"])) < 3.0
    if name == "calibration":
        from movingforce.studies.examples import CALIBRATION_EI

        factor = results["fit.json"]["parameters"]["flexural_rigidity"]
        assert factor == pytest.approx(CALIBRATION_EI, rel=0.02)


def test_a_folder_that_is_not_empty_is_refused_without_force(tmp_path, capsys):
    """Oracle: the package's error rule - one line naming the folder and --force, exit 2,
    nothing written; --force writes the example beside the file already there."""
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep me")
    code, _, err = run(["example", "table1", "-o", folder], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "is not empty" in err and "--force" in err and str(folder) in err
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]
    code, _, err = run(["example", "table1", "-o", folder, "--force"], capsys)
    assert code == 0, err
    assert (folder / "notes.txt").read_text() == "keep me"
    assert tomllib.loads((folder / "scenario.toml").read_text())["bridge"]["span"] == 27.4


@pytest.mark.parametrize("name", FOLDER_EXAMPLES)
def test_a_folder_example_needs_a_folder(name, capsys):
    """Oracle: the package's error rule - a folder example without -o is one line naming -o."""
    code, out, err = run(["example", name], capsys)
    assert code == 2 and "-o DIR" in err and err.count("\n") == 1 and not out


def test_a_scenario_example_still_prints_its_toml(capsys):
    """Oracle: the TOML reader - without -o the scenario is printed, as before."""
    code, out, _ = run(["example", "articulated"], capsys)
    assert code == 0 and tomllib.loads(out)["bridge"]
