"""Field records (process.py): many vehicles, axle detectors, per-vehicle results."""

import csv
import json

import numpy as np
import pytest

from movingforce.cli import main
from movingforce.errors import RecordError
from movingforce.field.accuracy import accuracy_class
from movingforce.field.process import process
from movingforce.formats.files import write_record
from movingforce.simulate import simulate
from scenarios import FLEET, fleet_scenario


@pytest.fixture(scope="module")
def fleet_rows(fleet):
    """The rows of the fleet record processed whole with the defaults (read-only): the
    reference several tests compare another way of reading the same record with."""
    scenario, _, path = fleet
    return process(scenario, path, progress=False)


def test_isolated_vehicles_meet_cost323_class_a5(fleet, fleet_rows):
    """Oracle: the simulator's static axle weights and COST 323 class A(5) (gross within 5%,
    single axles within 8%) for four isolated vehicles at 1% noise."""
    _, sim, _ = fleet
    rows = fleet_rows
    assert len(rows) == len(FLEET)
    weights, start = sim.static_axle_weights, 0
    gross_errors, axle_errors = [], []
    for row, (_, offsets, _, _) in zip(rows, FLEET, strict=True):
        true = weights[start:start + len(offsets)]
        start += len(offsets)
        found = np.array(row["axle_weights"])
        gross_errors.append(100 * (row["gross_weight"] / true.sum() - 1))
        axle_errors.extend(100 * (found / true - 1))
        assert row["quality"].startswith("residual")
        assert row["max_dynamic_factor"] >= 1.0
    assert max(map(abs, gross_errors)) <= 5 and max(map(abs, axle_errors)) <= 8
    errors = {"gross_weight": gross_errors, "single_axle": axle_errors}
    assert accuracy_class(errors, min_sample=2).klass == "A(5)"  # the formulas on 4 vehicles


def test_streaming_does_not_change_the_result(fleet, fleet_rows):
    """Oracle: the whole-record run - reading in chunks of 700 samples gives the same vehicles,
    weights within 1e-4 and speeds within 1e-5."""
    scenario, _, path = fleet
    whole = fleet_rows
    small = process(scenario, path, chunk_samples=700, progress=False)
    assert len(whole) == len(FLEET)
    for a, b in zip(whole, small, strict=True):
        # the detectors' baseline blocks fall differently: hit times move by microseconds
        assert a["axle_weights"] == pytest.approx(b["axle_weights"],
                                                              rel=1e-4)
        assert a["speed"] == pytest.approx(b["speed"], rel=1e-5)


def test_two_vehicles_on_the_span_at_once_are_separated(tmp_path):
    """Oracle: the simulator's static weights - two vehicles on the span together are each
    weighed within 5%, and flagged as sharing the span."""
    pair = [(20.0, [0.0, 4.0], 9000.0, 0.5), (18.0, [0.0, 5.0], 14000.0, 1.3)]
    scenario = fleet_scenario(pair, duration=4.0)
    sim = simulate(scenario)
    path = tmp_path / "pair.csv"
    write_record(path, sim.record)
    rows = process(scenario, path, progress=False)
    weights = sim.static_axle_weights
    assert len(rows) == 2
    assert rows[0]["gross_weight"] == pytest.approx(weights[:2].sum(), rel=0.05)
    assert rows[1]["gross_weight"] == pytest.approx(weights[2:].sum(), rel=0.05)
    assert all("other vehicles" in row["quality"] for row in rows)


def test_rough_road_class_is_reported(tmp_path):
    """Oracle: the simulator's static weights and the COST 323 table - on a class C road the
    four vehicles still reach class B(10) or better."""
    scenario = fleet_scenario(road="C")
    sim = simulate(scenario)
    path = tmp_path / "rough.csv"
    write_record(path, sim.record)
    rows = process(scenario, path, progress=False)
    weights, start, gross, axles = sim.static_axle_weights, 0, [], []
    for row, (_, offsets, _, _) in zip(rows, FLEET, strict=True):
        true = weights[start:start + len(offsets)]
        start += len(offsets)
        gross.append(100 * (row["gross_weight"] / true.sum() - 1))
        axles.extend(100 * (np.array(row["axle_weights"]) / true - 1))
    errors = {"gross_weight": gross, "single_axle": axles}
    assert accuracy_class(errors, min_sample=2).klass in ("A(5)", "B+(7)", "B(10)")


def test_without_detectors_crossings_are_found_from_the_bridge(tmp_path):
    """Oracle: the scenario's entry times (0.5, 4.0, 8.0 s) and the simulator's gross weights
    (within 5%), found from the bridge responses alone at the known speed and layout."""
    same = [(20.0, [0.0, 4.0], m, t) for m, t in ((9000.0, 0.5), (14000.0, 4.0),
                                                    (7000.0, 8.0))]
    scenario = fleet_scenario(same, duration=10.5, detectors=False)
    sim = simulate(scenario)
    path = tmp_path / "plain.csv"
    write_record(path, sim.record)
    rows = process(scenario, path, progress=False)
    assert [round(r["entry_time"], 2) for r in rows] == [0.5, 4.0, 8.0]
    weights = sim.static_axle_weights.reshape(3, 2).sum(axis=1)
    for row, true in zip(rows, weights, strict=True):
        assert row["gross_weight"] == pytest.approx(true, rel=0.05)


def test_problem_vehicles_are_reported_and_the_others_processed(fleet, tmp_path):
    """Oracle: the damage done to the record - a vehicle missed by one detector is reported as
    such; one with swapped detectors hits them in the order of a vehicle travelling right to
    left, which the hits alone cannot tell from one, so it is weighed as one and the bridge
    response rejects it (implausible, near-zero weights); the two others identified. A speed
    limit of 18 m/s flags the two faster vehicles (20 and 27 m/s) and weighs neither."""
    scenario, sim, _ = fleet
    record = sim.record
    signals = record.axle_signals.copy()
    time = record.time
    # vehicle 2 is missed by the second detector; vehicle 3's detectors are swapped
    second = (time > 4.0 - 1.0) & (time < 4.0 + 0.5)
    signals[second, 1] = np.median(signals[:, 1])
    third = (time > 8.0) & (time < 8.8)
    signals[third] = signals[third][:, ::-1]
    from dataclasses import replace

    path = tmp_path / "problems.csv"
    write_record(path, replace(record, axle_signals=signals))
    rows = process(scenario, path, progress=False)
    qualities = [row["quality"] for row in rows]
    assert any("one detector only" in q for q in qualities)
    swapped = [row for row in rows if row["direction"] == "right_to_left"]
    assert len(swapped) == 1 and swapped[0]["verdict"] == "implausible"
    assert swapped[0]["gross_weight"] < 0.05 * sim.static_axle_weights[5:8].sum()
    good = [row for row in rows if row["verdict"] == "good"]
    assert len(good) == 2  # the first and the last vehicle are still identified
    assert all(row["direction"] == "left_to_right" for row in good)
    # an implausible speed is flagged, not used
    slow_limit = fleet_scenario().axle_sensors.__class__(
        positions=(-9.0, -6.0), max_speed=18.0)
    limited = scenario.with_changes(axle_sensors=slow_limit)
    rows = process(limited, fleet[2], progress=False)
    flagged = [row for row in rows if "implausible speed" in row["quality"]]
    assert len(flagged) == 2 and all(np.isnan(row["gross_weight"]) for row in flagged)


def test_record_without_detector_columns_is_an_error(fleet, tmp_path, capsys):
    """Oracle: the record contract - a scenario with axle sensors needs their columns: a
    RecordError naming the axle detector."""
    scenario, sim, _ = fleet
    from dataclasses import replace

    path = tmp_path / "bare.csv"
    write_record(path, replace(sim.record, axle_signals=None, axle_names=()))
    with pytest.raises(RecordError, match="axle detector"):
        process(scenario, path, progress=False)


def test_process_cli(fleet, tmp_path, capsys):
    """Oracle: the documented outputs - one CSV row, one forces file and one JSON entry per
    vehicle of the fleet with the documented columns; a bad record exits 2 with one line."""
    scenario, _, path = fleet
    toml = tmp_path / "s.toml"
    lines = ["[bridge]", "span = 27.4", "flexural_rigidity = 2.6581e10",
             "mass_per_length = 6067.0", "damping_ratio = 0.02", "modes = 3", "[sensors]",
             "positions = [3.425, 6.85, 10.275, 13.7, 17.125, 20.55, 23.975]",
             "[vehicle]", "speed = 20.0", "axle_offsets = [0.0, 4.0]", "[axle_sensors]",
             "positions = [-9.0, -6.0]"]
    toml.write_text("\n".join(lines) + "\n")
    with pytest.raises(SystemExit) as exit_info:
        main(["process", str(toml), str(path), "-o", str(tmp_path / "v.csv"), "--forces-dir",
              str(tmp_path / "forces"), "--json", str(tmp_path / "v.json")])
    assert exit_info.value.code == 0
    rows = list(csv.DictReader((tmp_path / "v.csv").open()))
    assert len(rows) == len(FLEET)
    assert set(rows[0]) >= {"vehicle", "entry_time", "speed", "axles", "axle_spacings",
                            "axle_weights", "gross_weight", "max_dynamic_factor", "quality"}
    assert len(list((tmp_path / "forces").glob("vehicle_*.csv"))) == len(FLEET)
    assert len(json.loads((tmp_path / "v.json").read_text())["vehicles"]) == len(FLEET)
    # the traffic report reads process's table and finds every vehicle's forces file
    with pytest.raises(SystemExit) as exit_info:
        main(["report", str(tmp_path / "v.csv"), "-o", str(tmp_path / "r.html"),
              "--forces-dir", str(tmp_path / "forces")])
    assert exit_info.value.code == 0
    assert (tmp_path / "r.html").read_text().count("href='#forces-") == len(FLEET)
    bare = tmp_path / "bare.csv"
    bare.write_text("time,S1\n0,1\n")
    with pytest.raises(SystemExit) as exit_info:
        main(["process", str(toml), str(bare), "-o", str(tmp_path / "x.csv")])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


# --- many records: formats, joined files, parallel and resumable runs ---------------------------

#: Samples where the fleet record is cut into three files: vehicle 2 is on the span at 5.0 s,
#: vehicle 3 has crossed the detectors but not the bridge at 9.0 s.
CUTS = (0, 5000, 9000, None)
#: The epoch of the timestamped copies, 2024-05-01T08:00:00Z, in ns since 1970.
EPOCH_NS = (19844 * 86400 + 8 * 3600) * 1_000_000_000


def _pieces(record, folder, suffixes, clock=None, cuts=CUTS):
    """Write the record cut at ``cuts`` as one file per piece (formats by ``suffixes``)."""
    from movingforce.formats.recordio import TimedRecord

    paths = []
    for i, suffix in enumerate(suffixes):
        rows = slice(cuts[i], cuts[i + 1])
        piece = TimedRecord(record.time[rows], record.values[rows], record.names,
                            record.quantity, record.axle_signals[rows], record.axle_names,
                            clock=clock)
        paths.append(folder / f"part{i}{suffix}")
        write_record(paths[-1], piece)
    return paths


def _same(rows):
    """Rows comparable with ==: NaN as None."""
    return [{k: None if isinstance(v, float) and np.isnan(v) else v for k, v in row.items()}
            for row in rows]


def test_a_vehicle_crossing_from_one_file_to_the_next_is_found_once(fleet, fleet_rows, tmp_path):
    """Oracle: the simulation - every vehicle once, entry within 10 ms and gross weight within
    5% of its true static weight, in the file its entry time is in; and joined files read as
    the one record they were cut from: the same rows where the noise levels are the same (the
    first file's), and where a file's first window fits them anew instead of holding the
    window before's, the same rows but for what the levels move - weights to 0.1%, their
    standard deviations to 15%, the dynamic factor to 5%. (The last vehicle's window refits
    a random walk 1.5 times slower than the one the whole record refits there, under a
    model error of 1e-4 instead of 3e-6 of the RMS: its deviations are 11% smaller.)"""
    scenario, sim, path = fleet
    paths = _pieces(sim.record, tmp_path, (".csv", ".csv", ".csv"))
    rows = process(scenario, [paths[2], str(tmp_path / "part[01].csv")], progress=False)
    assert [(r["record"], r["vehicle"]) for r in rows] == [  # numbered over the whole run
        ("part0.csv", 1), ("part0.csv", 2), ("part1.csv", 3), ("part2.csv", 4)]
    weights, start = sim.static_axle_weights, 0
    for row, (_, offsets, _, entry) in zip(rows, FLEET, strict=True):
        true = weights[start:start + len(offsets)]
        start += len(offsets)
        assert row["entry_time"] == pytest.approx(entry, abs=0.01)
        assert row["gross_weight"] == pytest.approx(true.sum(), rel=0.05)
        assert row["quality"].startswith("residual")
    whole = fleet_rows
    drop = ("record", "vehicle")
    ours = _same([{k: v for k, v in r.items() if k not in drop} for r in rows])
    theirs = _same([{k: v for k, v in r.items() if k not in drop} for r in whole])
    assert ours[:2] == theirs[:2]
    moved = {"axle_weights": 1e-3, "group_weights": 1e-3, "gross_weight": 1e-3,
             "axle_weights_std": 0.15, "max_dynamic_factor": 0.05}
    for a, b in zip(ours[2:], theirs[2:], strict=True):
        assert {k: v for k, v in a.items() if k not in moved} == \
            {k: v for k, v in b.items() if k not in moved}
        for key, tolerance in moved.items():
            assert a[key] == pytest.approx(b[key], rel=tolerance), key


def test_the_format_does_not_change_the_vehicles(fleet, fleet_rows, tmp_path):
    """Oracle: the readers' contract - Parquet and HDF5 hold the same float64 samples, so
    their rows are identical; CSV (10 significant digits) agrees to 1e-6."""
    scenario, sim, path = fleet
    rows = {}
    for suffix in (".parquet", ".h5"):
        write_record(tmp_path / f"r{suffix}", sim.record)
        rows[suffix] = process(scenario, tmp_path / f"r{suffix}", progress=False)
    strip = [{k: v for k, v in r.items() if k != "record"} for r in rows[".parquet"]]
    assert _same(strip) == _same([{k: v for k, v in r.items() if k != "record"}
                                  for r in rows[".h5"]])
    csv_rows = fleet_rows
    for a, b in zip(csv_rows, rows[".h5"], strict=True):
        assert a["gross_weight"] == pytest.approx(b["gross_weight"], rel=1e-6)


@pytest.mark.slow  # two local Dask clusters: about a minute; make test-all and CI run it
def test_parallel_runs_resume_and_give_identical_rows(fleet, tmp_path, monkeypatch):
    """Oracle: the contract of process - timestamped records in three formats give the same
    rows on 2 workers as in one process, entry times are the simulation's as ISO strings;
    a rerun recomputes nothing, an interrupted run leaves no table and resumes where it
    stopped, with the same rows."""
    import movingforce.field.process as module
    from movingforce.formats.recordio import Clock, read_table

    scenario, sim, _ = fleet
    paths = _pieces(sim.record, tmp_path, (".parquet", ".h5", ".csv"),
                    clock=Clock(EPOCH_NS, utc=True))
    serial = process(scenario, paths, progress=False, output=tmp_path / "serial.csv")
    for row, (_, _, _, entry) in zip(serial, FLEET, strict=True):
        stamp = np.datetime64(row["entry_time"].rstrip("Z"), "ns").astype(np.int64)
        assert row["entry_time"].endswith("Z") and len(row["entry_time"]) == 24  # ms
        assert abs(stamp - EPOCH_NS - entry * 1e9) < 0.01e9
    out = tmp_path / "vehicles.parquet"
    parallel = process(scenario, paths, progress=False, output=out, workers=2,
                       parallel_samples=0)  # a cluster, however small the records
    assert _same(parallel) == _same(serial)
    assert _same(read_table(out)) == _same(serial)
    complete, records = journal(tmp_path / "vehicles.parquet")
    assert complete and len(records) == 3

    def forbidden(*args, **kwargs):
        raise AssertionError("a finished record was processed again")

    monkeypatch.setattr(module, "process_record", forbidden)
    assert _same(process(scenario, paths, progress=False, output=out)) == _same(serial)
    monkeypatch.undo()

    calls = []
    real = module.process_record

    def interrupted(scenario, job, *args, **kwargs):
        if job.label == "part1.h5":
            raise KeyboardInterrupt
        calls.append(job.label)
        return real(scenario, job, *args, **kwargs)

    fresh = tmp_path / "fresh.csv"
    monkeypatch.setattr(module, "process_record", interrupted)
    with pytest.raises(KeyboardInterrupt):
        process(scenario, paths, progress=False, output=fresh)
    assert not fresh.exists()
    complete, records = journal(fresh)
    assert not complete and records == ["part0.parquet"]
    calls.clear()
    monkeypatch.setattr(module, "process_record", lambda *a, **k: (calls.append(a[1].label),
                                                                    real(*a, **k))[1])
    resumed = process(scenario, paths, progress=False, output=fresh)
    assert calls == ["part1.h5", "part2.csv"]
    assert _same(resumed) == _same(serial)
    assert fresh.read_text() == (tmp_path / "serial.csv").read_text()


def test_overlapping_gapped_and_mixed_records(fleet, tmp_path):
    """Oracle: the package's error rule and 'nothing silently skipped': files that overlap
    in time, or mix float seconds and timestamps, are refused naming them; across a gap the
    files are not joined (a warning) and the vehicle crossing then keeps its row, incomplete."""
    from movingforce.errors import MovingForceWarning
    from movingforce.formats.recordio import Clock

    scenario, sim, _ = fleet
    folders = [tmp_path / name for name in ("a", "b", "c")]
    for folder in folders:
        folder.mkdir()
    first = _pieces(sim.record, folders[0], (".csv",), cuts=(0, 5000))[0]
    shifted = _pieces(sim.record, folders[1], (".csv",), cuts=(4000, None))[0]
    with pytest.raises(RecordError, match="overlap in time: .*b/part0.csv' starts at 4 s, "
                                          "before .*a/part0.csv' ends at 4.999 s"):
        process(scenario, [first, shifted], progress=False)
    stamped = _pieces(sim.record, folders[2], (".h5",), cuts=(5000, None),
                      clock=Clock(EPOCH_NS))[0]
    with pytest.raises(RecordError, match="mix float seconds .* and ISO 8601"):
        process(scenario, [first, stamped], progress=False)
    gapped = [first, _pieces(sim.record, folders[1], (".csv",), cuts=(5100, None))[0]]
    with pytest.warns(MovingForceWarning, match=r"not joined \(a gap of 0.1 s\)"):
        rows = process(scenario, gapped, progress=False)
    second = [r for r in rows if r["entry_time"] == pytest.approx(4.0, abs=0.01)]
    assert len(second) == 1 and "crossing not complete" in second[0]["quality"]
    assert len(rows) == len(FLEET)


def test_a_failed_record_is_reported_and_the_others_finish(fleet, tmp_path, monkeypatch,
                                                           capsys):
    """Oracle: the contract of process - a record whose job fails has one row saying why,
    the others are processed, the CLI exits 2 with one line, and a rerun retries only it."""
    import movingforce.field.process as module

    scenario, sim, _ = fleet
    paths = _pieces(sim.record, tmp_path, (".csv", ".csv", ".csv"))
    real = module.process_record

    def failing(scenario, job, *args, **kwargs):
        if job.label == "part1.csv":
            raise RecordError("'part1.csv': the logger lost its clock")
        return real(scenario, job, *args, **kwargs)

    monkeypatch.setattr(module, "process_record", failing)
    out = tmp_path / "v.csv"
    with pytest.raises(RecordError, match="1 of 3 records could not be processed"):
        process(scenario, paths, progress=False, output=out)
    rows = list(csv.DictReader(out.open()))
    assert [r["record"] for r in rows] == ["part0.csv", "part0.csv", "part1.csv", "part2.csv"]
    assert rows[2]["quality"] == ("record not processed: 'part1.csv': the logger lost its "
                                  "clock")
    assert not journal(out)[0]
    toml = tmp_path / "site.toml"
    toml.write_text(tomllib_dump_fleet())
    with pytest.raises(SystemExit) as exit_info:
        main(["process", str(toml), *map(str, paths), "-o", str(tmp_path / "cli.csv")])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1
    monkeypatch.setattr(module, "process_record",
                        lambda *a, **k: (done.append(a[1].label), real(*a, **k))[1])
    done = []
    rows = process(scenario, paths, progress=False, output=out)
    assert done == ["part1.csv"] and len(rows) == len(FLEET)
    assert journal(out)[0]


def test_a_record_whose_journal_line_was_cut_by_a_kill_runs_again(fleet, tmp_path,
                                                                   monkeypatch):
    """Oracle: the journal's contract (formats/journal.py) - a SIGKILL in the middle of the
    last record's append leaves that line without its newline; the rerun drops it, runs that
    record alone and writes the same table as the uninterrupted run."""
    import movingforce.field.process as module

    scenario, sim, _ = fleet
    paths = _pieces(sim.record, tmp_path, (".csv", ".csv", ".csv"))
    out = tmp_path / "v.csv"
    process(scenario, paths, progress=False, output=out, method="static")
    whole = out.read_text()
    path = out.with_name(out.name + ".journal.jsonl")
    lines = path.read_text().split("\n")[:-1]
    assert lines[-1] == '{"complete": true}' and len(lines) == 5
    path.write_text("\n".join(lines[:3]) + "\n" + lines[3][:len(lines[3]) // 2])
    out.unlink()  # a killed run never wrote the table
    real, calls = module.process_record, []
    monkeypatch.setattr(module, "process_record",
                        lambda *a, **k: (calls.append(a[1].label), real(*a, **k))[1])
    process(scenario, paths, progress=False, output=out, method="static")
    assert calls == ["part2.csv"] and out.read_text() == whole
    assert journal(out) == (True, ["part0.csv", "part1.csv", "part2.csv"])


def journal(output):
    """(complete, records journalled) of the documented journal beside a process output: a
    header line, one JSON line per finished record, ``{"complete": true}`` last when whole."""
    lines = [json.loads(line) for line in
             output.with_name(output.name + ".journal.jsonl").read_text().splitlines()]
    assert lines[0]["journal"] == "movingforce process"
    records = [line["record"] for line in lines[1:] if "record" in line]
    return lines[-1] == {"complete": True}, records


def tomllib_dump_fleet() -> str:
    """The fleet site as TOML text: Table 1 bridge, 2% damping, seven gauges, detectors."""
    return "\n".join([
        "[bridge]", "span = 27.4", "flexural_rigidity = 2.6581e10", "mass_per_length = 6067.0",
        "damping_ratio = 0.02", "modes = 3", "[sensors]",
        "positions = [3.425, 6.85, 10.275, 13.7, 17.125, 20.55, 23.975]",
        "[axle_sensors]", "positions = [-9.0, -6.0]"]) + "\n"


@pytest.mark.slow  # a scheduler and its workers started for it; test_engine covers the engine
def test_process_cli_on_an_existing_dask_scheduler(fleet, cluster, tmp_path, capsys):
    """Oracle: the CLI contract - --scheduler runs the records on a cluster it did not start
    (the same code as --workers) and writes every vehicle of every record; a NaN in a single
    record is one error line naming the file and the sample."""
    scenario, sim, _ = fleet
    _pieces(sim.record, tmp_path, (".parquet", ".parquet", ".parquet"))
    toml = tmp_path / "site.toml"
    toml.write_text(tomllib_dump_fleet())
    with pytest.raises(SystemExit) as exit_info:
        main(["process", str(toml), str(tmp_path / "part*.parquet"), "-o",
              str(tmp_path / "v.parquet"), "--scheduler", cluster.scheduler_address])
    assert exit_info.value.code == 0
    assert "4 vehicles found, 4 identified in 3 records" in capsys.readouterr().out
    from dataclasses import replace

    values = sim.record.values.copy()
    values[7000, 3] = np.nan
    write_record(tmp_path / "nan.h5", replace(sim.record, values=values))
    with pytest.raises(SystemExit) as exit_info:
        main(["process", str(toml), str(tmp_path / "nan.h5"), "-o", str(tmp_path / "x.csv")])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "nan.h5': NaN near sample 7001" in error


def test_one_record_leaves_no_journal_and_small_jobs_run_serially(fleet, tmp_path):
    """Oracle: the contract of process - one record's table stands alone (no journal; one
    left by an earlier run of several records is removed); the same 3 s cut in two small
    files and asked for 2 workers runs in this process with a warning saying so, and gives
    the one file's vehicles (joined files read as the record they were cut from)."""
    from movingforce.errors import MovingForceWarning

    scenario, sim, _ = fleet
    whole = _pieces(sim.record, tmp_path, (".csv",), cuts=(0, 3000))[0]  # the first truck
    out = tmp_path / "v.csv"
    (tmp_path / "v.csv.journal.jsonl").write_text("{}\n")
    single = process(scenario, whole, progress=False, output=out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["part0.csv", "v.csv"]
    paths = _pieces(sim.record, tmp_path / "cut", (".csv", ".csv"), cuts=(0, 1500, 3000))
    with pytest.warns(MovingForceWarning, match=r"2 records of 3000 samples in all run in "
                                                r"this process, not on 2 workers"):
        rows = process(scenario, paths, progress=False, workers=2)
    assert len(single) == 1 and [r["vehicle"] for r in rows] == [1]
    assert rows[0]["gross_weight"] == pytest.approx(single[0]["gross_weight"], rel=1e-6)


def test_sharing_the_span_means_on_it_together():
    """Oracle: kinematics - at 20 m/s a two-axle truck (4 m) is on a 27.4 m span for
    1.57 s: one entering 2 s after it never shares the span with it, one entering 1 s after
    it does; a vehicle does not share with itself."""
    from movingforce.field.process import shares_span
    from movingforce.model.vehicles import DetectedVehicle

    def truck(entry):
        return DetectedVehicle(0, 20.0, 0.0, (0.0, 4.0), (0.0, 0.0), entry, 0.001, entry)

    first, clear, close = truck(1.0), truck(3.0), truck(2.0)
    assert not shares_span(first, [first, clear], 27.4)
    assert shares_span(first, [first, close], 27.4) and shares_span(close, [first], 27.4)
    assert not shares_span(first, [first], 27.4)


def test_each_finding_is_said_once_in_the_quality_column():
    """Oracle: the quality column's rule - a finding said by two windows (or by a check and
    a problem) appears once, in the order first said."""
    from movingforce.field.process import _row
    from movingforce.model.vehicles import DetectedVehicle

    vehicle = DetectedVehicle(0, 20.0, 0.0, (0.0, 4.0), (0.0, 0.0), 1.0, 0.001, 1.0)
    vehicle.problems += ["suspect kinematics: x", "suspect kinematics: x",
                         "suspect kinematics: speed at the search limit"]
    result = {"axle_weights": [1e4, 2e4], "axle_weights_std": [1.0, 1.0], "axle_groups": [],
              "group_weights": [], "max_dynamic_factor": 1.1, "residual": 0.01,
              "shared": False, "verdict": "good",
              "checks": ["gauge S2 left out", "gauge S2 left out", "speed at the search limit"]}
    row = _row(vehicle, result)
    assert row["quality"] == ("residual 1.00%; gauge S2 left out; speed at the search limit; "
                              "suspect kinematics: x")
    assert row["verdict"] == "fair"  # never good beside a problem, said once or not


def test_a_warning_every_window_gives_is_said_once(fleet, tmp_path):
    """Oracle: the rule 'each finding once' - a single midspan gauge sees no antisymmetric
    mode, so each of the four vehicles' windows drops mode 2: the run says it once."""
    import warnings

    scenario, _, path = fleet
    from movingforce.scenario import scenario_from_dict
    from movingforce.scenario_files import read_site_data

    site = tmp_path / "mid.toml"
    site.write_text(tomllib_dump_fleet().replace(
        "positions = [3.425, 6.85, 10.275, 13.7, 17.125, 20.55, 23.975]",
        'positions = [13.7]\nnames = ["S4"]'))
    midspan = scenario_from_dict(read_site_data(site))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rows = process(midspan, path, progress=False)
    said = [str(w.message) for w in caught if "mode 2 has a node" in str(w.message)]
    assert len(rows) == len(FLEET) and len(said) == 1


def test_the_sites_noise_levels_are_held_from_the_first_window(fleet, fleet_rows, monkeypatch):
    """Oracle: the record's own fit - a site's ``[identification]`` levels (as calibrate
    writes them) are what the first window holds; levels far from the record's (a force
    random walk 10^4 times too free, 30% model error) are rejected by the likelihood test
    and searched again, and every vehicle weighs as without them (within 0.2%)."""
    from dataclasses import replace

    import movingforce.identification.methods.smoother as smoother
    from movingforce.scenario import NoiseLevels

    scenario, sim, path = fleet
    seen = []
    original = smoother._noise_levels

    def spy(record, held, *args):
        out = original(record, held, *args)
        seen.append((dict(held), out[2]))
        return out

    monkeypatch.setattr(smoother, "_noise_levels", spy)
    far = replace(scenario, noise_levels=NoiseLevels(10.0, (0.3,)))
    rows = process(far, path, progress=False)
    interval = float(sim.time[1] - sim.time[0])
    assert seen[0][0]["source"] == "site"
    assert seen[0][0]["force_noise_relative"] == pytest.approx(10.0 * interval)
    assert seen[0][1] == "refitted"
    for row, reference in zip(rows, fleet_rows, strict=True):
        assert row["gross_weight"] == pytest.approx(reference["gross_weight"], rel=2e-3)


def test_a_record_held_after_its_first_pass_is_the_record_read_again(fleet, fleet_rows,
                                                                    monkeypatch):
    """Oracle: the record file - the second pass over chunks held from the first gives the
    chunks a fresh read gives, bit for bit, and the same rows as a record too big to hold
    (read again from its file)."""
    import movingforce.field.process as processing

    scenario, _, path = fleet
    held = processing.HeldStream(processing.RecordStream(path, scenario, 700))
    first = list(held.chunks())
    again = list(held.again(lambda: pytest.fail("a held record was read again")))
    fresh = list(processing.RecordStream(path, scenario, 700).chunks())
    assert len(first) == len(again) == len(fresh)
    for a, b in zip(again, fresh, strict=True):
        for x, y in zip(a, b, strict=True):
            assert (x is None and y is None) or np.array_equal(x, y)
    monkeypatch.setattr(processing, "HOLD_BYTES", 1000)
    over = processing.HeldStream(processing.RecordStream(path, scenario, 700))
    list(over.chunks())
    assert over.held is None and not over.whole
    rows = process(scenario, path, progress=False)
    assert [r["axle_weights"] for r in rows] == [r["axle_weights"] for r in fleet_rows]
