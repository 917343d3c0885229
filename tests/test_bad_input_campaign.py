"""Bad-input campaign: every bad command line gets one line, a non-zero exit, and no damage.

Each case runs ``movingforce.cli.main`` in-process (a few also as a real subprocess) on tiny
files (0.628 s at 200 Hz). The contract checked for every case (issue 14):

* exit status != 0 (2 for user errors);
* stderr is exactly one line, starting ``movingforce: error:``, naming the key, row or option;
* no traceback: any exception escaping ``main`` fails the test, and so does a case that runs
  for more than a few seconds (an alarm raises a BaseException that ``main`` does not catch);
* nothing in the folder changed: the same files with the same SHA-256 before and after.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from movingforce.cli import main
from movingforce.errors import MovingForceError, RecordError
from movingforce.formats.files import read_record, write_forces, write_record
from movingforce.identification import identify
from movingforce.model.measure import Record, measure
from movingforce.scenario import scenario_from_dict
from movingforce.scenario_files import load_scenario
from movingforce.simulate import simulate
from movingforce.studies.grids import Study, run_study
from scenarios import tiny_scenario_text

CASE_SECONDS = 20  # far above any case's run time; a hang fails instead of blocking the suite


def _variant(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """The campaign's files: a tiny scenario, its record and forces, and broken variants."""
    d = tmp_path_factory.mktemp("campaign")
    text = tiny_scenario_text()
    (d / "s.toml").write_text(text)
    scenario = load_scenario(d / "s.toml")
    sim = simulate(scenario)
    write_record(d / "rec.csv", sim.record)
    write_forces(d / "truth.csv", sim.time, sim.forces_on_span)
    write_forces(d / "three.csv", sim.time, np.column_stack([sim.forces_on_span] * 2)[:, :3])
    rows = (d / "rec.csv").read_text().splitlines()
    header, body = rows[0], rows[1:]

    def record(name, lines, head=header):
        (d / name).write_text("\n".join([head, *lines]) + "\n")

    def cell(line, column, value):
        cells = line.split(",")
        cells[column] = value
        return ",".join(cells)

    record("nan.csv", [cell(r, 1, "nan") if i == 49 else r for i, r in enumerate(body)])
    record("text.csv", [cell(r, 3, "x") if i == 70 else r for i, r in enumerate(body)])
    record("short.csv", [",".join(r.split(",")[:4]) if i == 59 else r
                         for i, r in enumerate(body)])
    record("zero.csv", [r.split(",")[0] + ",0" * 7 for r in body])
    record("constant.csv", [r.split(",")[0] + ",1250.5" * 7 for r in body])
    record("backwards.csv", [cell(r, 0, "0.1") if i == 40 else r for i, r in enumerate(body)])
    record("gappy.csv", body[:30] + body[40:])  # 10 intervals: more than max_gap_intervals
    record("nos3.csv", [",".join(r.split(",")[:3]) for r in body], "time,S1,S2")
    record("twice.csv", body, header.replace("S2", "S1"))
    record("notime.csv", body, header.replace("time", "t"))
    record("one.csv", body[:1])
    record("header.csv", [])
    (d / "empty.csv").write_text("")
    (d / "binary.csv").write_bytes(b"\xff\xfe\x00\x81garbage\x00\n")
    forces = (d / "truth.csv").read_text().splitlines()
    (d / "badhead.csv").write_text("\n".join(["t,a,b", *forces[1:]]) + "\n")
    (d / "textforce.csv").write_text(
        "\n".join([forces[0], *[cell(r, 1, "heavy") if i == 10 else r
                                for i, r in enumerate(forces[1:])]]) + "\n")

    scenarios = {
        "notutf8": b"\x80\x81\xfe",
        "nottoml": "[bridge\nspan = 1\n",
        "roadseed": _variant(text, "[road]\nprofile = \"smooth\"\nseed = 0",
                             "[road]\nprofile = \"smooth\"\nseed = -1"),
        "recordseed": _variant(text, "noise_percent = 0.0             # eq. 23\nseed = 0",
                               "noise_percent = 0.0\nseed = -5"),
        "modes62": _variant(text, "modes = 3", f"modes = {2**62}"),
        "modes1000": _variant(text, "modes = 3", "modes = 1000"),
        "ei": _variant(text, "flexural_rigidity = 2.6581e10", "flexural_rigidity = 1e300"),
        "rate": _variant(text, "sampling_rate = 200.0 ", "sampling_rate = 1e12 "),
        "duration": _variant(text, "sampling_rate = 200.0 ",
                             "duration = 1e9\nsampling_rate = 200.0 "),
        "speedtext": _variant(text, "speed = 50.0 ", "speed = \"fast\" "),
        "speedzero": _variant(text, "speed = 50.0 ", "speed = 0.0 "),
        "unknown": _variant(text, "modes = 3", "modes = 3\ncolour = \"red\""),
        "empty": "",
        "noise": _variant(text, "noise_percent = 0.0 ", "noise_percent = -1.0 "),
        "site": text[:text.index("[vehicle]")] + "[axle_sensors]\npositions = [-9.0, -6.0]\n\n"
        + text[text.index("[road]"):],
    }
    for name, content in scenarios.items():
        path = d / f"{name}.toml"
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)

    study = ('[study]\nbase = "s.toml"\nseeds = 1\n[grid]\n"record.noise_percent" = [1.0]\n'
             '[identify]\nmethod = ["static"]\n')
    (d / "grid.toml").write_text(study)
    (d / "span0.toml").write_text(study.replace('"record.noise_percent" = [1.0]',
                                                '"bridge.span" = [0.0]'))
    (d / "magic.toml").write_text(study.replace('["static"]', '["magic"]'))
    (d / "seeds0.toml").write_text(study.replace("seeds = 1", "seeds = 0"))
    (d / "notlist.toml").write_text(study.replace("[1.0]", "1.0"))
    (d / "noiseopt.toml").write_text(study.replace('["static"]', '["smoother"]\n'
                                                   'force_noise = [-1.0]'))
    damaged = ("point,seed,variant,status\n0123456789ab,0,0123456789ab,ok\n"
               "0123456789ab,1,01\n0123456789ab,2,0123456789ab,ok\n")
    (d / "damaged.csv").write_text(damaged)
    (d / "vehicles.csv").write_text('vehicle,axle_weights\n1,"[40000.0, 41000.0]"\n')
    (d / "forces").write_text("a file where a folder is expected\n")
    (d / "held").mkdir()
    (d / "held" / "vehicle_0001.csv").write_text((d / "rec.csv").read_text())
    os.symlink(d / "s.toml", d / "link.png")
    os.link(d / "s.toml", d / "hard.csv")
    robustness_files(d, text, header, body, record, study)
    return d


def robustness_files(d: Path, text: str, header: str, body: list, record, study: str) -> None:
    """The robustness campaign's inputs: numbers a double cannot carry, nesting, loops, ..."""
    def scaled(factor):
        return [",".join([r.split(",")[0], *(repr(float(c) * factor) for c in r.split(",")[1:])])
                for r in body]

    record("e308.csv", [",".join([*r.split(",")[:3], "1e308", *r.split(",")[4:]])
                        if i == 60 else r for i, r in enumerate(body)])
    record("times1e300.csv", scaled(1e300))
    record("times1e-300.csv", scaled(1e-300))
    record("comment.csv", [*body[:20], "# gauge factor 2.1, offset 1.57", *body[20:]])
    record("wide.csv", body, header + "".join(f",extra{i}" for i in range(20_000)))
    (d / "ei_tiny.toml").write_text(_variant(text, "flexural_rigidity = 2.6581e10",
                                             "flexural_rigidity = 1e-300"))
    (d / "deep.toml").write_text(_variant(text, "modes = 3", "modes = 3\nx = " + "[" * 50_000
                                          + "]" * 50_000))
    (d / "deep_table.toml").write_text(text + "\n[extra]\na = " + "{b = " * 20_000 + "1"
                                       + "}" * 20_000 + "\n")
    (d / "speed1e6.toml").write_text(_variant(text, "speed = 50.0 ", "speed = 1e6 "))
    (d / "axles1e-9.toml").write_text(_variant(text, "axle_offsets = [0.0, 4.0]",
                                               "axle_offsets = [0.0, 1e-9]"))
    start, end = text.index("[vehicle]"), text.index("[road]")
    (d / "no_vehicle.toml").write_text(text[:start] + text[end:])  # a site: nothing on the road
    positions = ", ".join(f"{27.4 * (i + 1) / 2001:.6f}" for i in range(2000))
    (d / "sensors2000.toml").write_text(text.replace(
        "positions = [3.425, 6.85, 10.275, 13.7, 17.125, 20.55, 23.975]",
        f"positions = [{positions}]"))
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = [[float(c) for c in r.split(",")] for r in body]
    columns = {name: pa.array([row[j] for row in rows])
               for j, name in enumerate(header.split(","))}
    columns["S3"] = pa.array([[row[3], row[3]] for row in rows])
    pq.write_table(pa.table(columns), d / "lists.parquet")
    os.symlink(d / "loop_b.csv", d / "loop_a.csv")
    os.symlink(d / "loop_a.csv", d / "loop_b.csv")
    (d / "records").mkdir()
    (d / "itself.toml").write_text(study.replace('base = "s.toml"', 'base = "itself.toml"'))
    (d / "million.toml").write_text(study.replace(
        '"record.noise_percent" = [1.0]',
        '"record.noise_percent" = [' + ", ".join(["1.0"] * 1000) + ']\n'
        '"record.rms_noise_percent" = [' + ", ".join(["1.0"] * 1000) + "]"))
    (d / "seeds1e12.toml").write_text(study.replace("seeds = 1", "seeds = 1000000000000"))
    (d / "huge.toml").write_text(study.replace("[1.0]", "[" + "1," * 1_000_000 + "1]"))


S, R, T = "{d}/s.toml", "{d}/rec.csv", "{d}/truth.csv"
OUT = "{d}/out.csv"
IDENTIFY = ["identify", S, R, "-o", OUT]

#: (case id, arguments with {d} for the folder, a fragment the one line must contain)
CASES = [
    # simulate: scenario files
    ("sim-missing-scenario", ["simulate", "{d}/nope.toml", "-o", OUT], "cannot read scenario"),
    ("sim-scenario-not-utf8", ["simulate", "{d}/notutf8.toml", "-o", OUT], "UTF-8"),
    ("sim-scenario-not-toml", ["simulate", "{d}/nottoml.toml", "-o", OUT], "not valid TOML"),
    ("sim-scenario-empty", ["simulate", "{d}/empty.toml", "-o", OUT], "bridge"),
    ("sim-scenario-is-folder", ["simulate", "{d}", "-o", OUT], "cannot read scenario"),
    ("sim-negative-road-seed", ["simulate", "{d}/roadseed.toml", "-o", OUT], "road.seed"),
    ("sim-negative-record-seed", ["simulate", "{d}/recordseed.toml", "-o", OUT], "record.seed"),
    ("sim-modes-2-62", ["simulate", "{d}/modes62.toml", "-o", OUT], "bridge.modes"),
    ("sim-modes-1000", ["simulate", "{d}/modes1000.toml", "-o", OUT], "bridge.modes"),
    ("sim-EI-1e300", ["simulate", "{d}/ei.toml", "-o", OUT], "flexural_rigidity"),
    ("sim-rate-1e12-Hz", ["simulate", "{d}/rate.toml", "-o", OUT], "time steps"),
    ("sim-duration-1e9-s", ["simulate", "{d}/duration.toml", "-o", OUT], "record.duration"),
    ("sim-speed-text", ["simulate", "{d}/speedtext.toml", "-o", OUT], "vehicle.speed"),
    ("sim-speed-zero", ["simulate", "{d}/speedzero.toml", "-o", OUT], "vehicle.speed"),
    ("sim-unknown-key", ["simulate", "{d}/unknown.toml", "-o", OUT], "bridge.colour"),
    ("sim-negative-noise", ["simulate", "{d}/noise.toml", "-o", OUT], "record.noise_percent"),
    ("sim-site-without-vehicle", ["simulate", "{d}/site.toml", "-o", OUT], "no vehicle"),
    ("sim-output-folder-missing", ["simulate", S, "-o", "/proc/none/x.csv"], "cannot write"),
    # simulate: options
    ("sim-time-step-nan", ["simulate", S, "-o", OUT, "--time-step", "nan"], "--time-step"),
    ("sim-time-step-1e-9", ["simulate", S, "-o", OUT, "--time-step", "1e-9"], "--time-step"),
    ("sim-time-step-negative", ["simulate", S, "-o", OUT, "--time-step", "-1"], "--time-step"),
    ("sim-time-step-inf", ["simulate", S, "-o", OUT, "--time-step", "inf"], "--time-step"),
    ("sim-time-step-text", ["simulate", S, "-o", OUT, "--time-step", "small"], "--time-step"),
    ("sim-time-step-not-dividing", ["simulate", S, "-o", OUT, "--time-step", "0.0003"],
     "must divide"),
    ("sim-no-output", ["simulate", S], "-o/--output"),
    ("sim-unknown-option", ["simulate", S, "-o", OUT, "--colour", "red"], "--colour"),
    # simulate: outputs over inputs
    ("sim-output-is-scenario", ["simulate", S, "-o", S], "-o"),
    ("sim-output-hard-link-to-scenario", ["simulate", S, "-o", "{d}/hard.csv"], "-o"),
    ("sim-plot-symlink-to-scenario", ["simulate", S, "-o", OUT, "--plot", "{d}/link.png"],
     "--plot"),
    ("sim-forces-is-output", ["simulate", S, "-o", OUT, "--forces", OUT], "--forces"),
    ("sim-output-is-folder", ["simulate", S, "-o", "{d}/held"], "folder"),
    # identify: records
    ("id-record-missing", ["identify", S, "{d}/nope.csv", "-o", OUT], "cannot read"),
    ("id-record-is-folder", ["identify", S, "{d}/held", "-o", OUT], "cannot read"),
    ("id-record-empty", ["identify", S, "{d}/empty.csv", "-o", OUT], "is empty"),
    ("id-record-header-only", ["identify", S, "{d}/header.csv", "-o", OUT], "no samples"),
    ("id-record-one-row", ["identify", S, "{d}/one.csv", "-o", OUT], "two samples"),
    ("id-record-binary", ["identify", S, "{d}/binary.csv", "-o", OUT], "UTF-8"),
    ("id-record-nan-at-line-51", ["identify", S, "{d}/nan.csv", "-o", OUT], "line 51"),
    ("id-record-text-cell", ["identify", S, "{d}/text.csv", "-o", OUT], "line 72"),
    ("id-record-short-row", ["identify", S, "{d}/short.csv", "-o", OUT], "line 61 has 4 values"),
    ("id-record-all-zero", ["identify", S, "{d}/zero.csv", "-o", OUT], "no load"),
    ("id-record-every-gauge-constant", ["identify", S, "{d}/constant.csv", "-o", OUT],
     "no usable gauge: S1, S2, S3, S4, S5, S6, S7 all dead"),
    ("id-record-backwards", ["identify", S, "{d}/backwards.csv", "-o", OUT], "line 42"),
    ("id-record-gap", ["identify", S, "{d}/gappy.csv", "-o", OUT], "not uniform"),
    ("id-record-missing-column", ["identify", S, "{d}/nos3.csv", "-o", OUT], "'S3'"),
    ("id-record-repeated-column", ["identify", S, "{d}/twice.csv", "-o", OUT], "'S1'"),
    ("id-record-no-time", ["identify", S, "{d}/notime.csv", "-o", OUT], "'time'"),
    ("id-scenario-EI-1e300", ["identify", "{d}/ei.toml", R, "-o", OUT], "flexural_rigidity"),
    # identify: options
    ("id-force-noise-negative", [*IDENTIFY, "--force-noise", "-1"], "--force-noise"),
    ("id-force-noise-nan", [*IDENTIFY, "--force-noise", "nan"], "--force-noise"),
    ("id-force-noise-1e308", [*IDENTIFY, "--force-noise", "1e308"], "--force-noise"),
    ("id-force-noise-text", [*IDENTIFY, "--force-noise", "lots"], "--force-noise"),
    ("id-order-not-smoother", [*IDENTIFY, "--order", "1"], "--order"),
    ("id-std-not-smoother", [*IDENTIFY, "--method", "static", "--std", "{d}/std.csv"], "--std"),
    ("id-lowpass-negative", [*IDENTIFY, "--lowpass", "-3"], "--lowpass"),
    ("id-lowpass-inf", [*IDENTIFY, "--lowpass", "inf"], "--lowpass"),
    ("id-method-unknown", [*IDENTIFY, "--method", "magic"], "--method"),
    ("id-group-spacing-negative", [*IDENTIFY, "--group-spacing", "-1"], "--group-spacing"),
    ("id-group-spacing-nan", [*IDENTIFY, "--group-spacing", "nan"], "--group-spacing"),
    ("id-truth-three-axles", [*IDENTIFY, "--truth", "{d}/three.csv"], "axles"),
    # identify: outputs over inputs
    ("id-output-is-record", ["identify", S, R, "-o", R], "-o"),
    ("id-json-is-scenario", [*IDENTIFY, "--json", S], "--json"),
    ("id-output-is-truth", ["identify", S, R, "-o", T, "--truth", T], "--truth"),
    ("id-json-is-output", [*IDENTIFY, "--json", OUT], "--json"),
    ("id-std-is-plot", [*IDENTIFY, "--std", "{d}/x.png", "--plot", "{d}/x.png"], "--plot"),
    # compare
    ("cmp-json-is-truth", ["compare", T, "{d}/three.csv", "--json", "{d}/three.csv"], "--json"),
    ("cmp-margin-too-big", ["compare", T, T, "--margin", "0.7"], "--margin"),
    ("cmp-margin-nan", ["compare", T, T, "--margin", "nan"], "--margin"),
    ("cmp-axle-counts", ["compare", T, "{d}/three.csv"], "axles"),
    ("cmp-bad-header", ["compare", "{d}/badhead.csv", T], "time,axle_1"),
    ("cmp-text-force", ["compare", "{d}/textforce.csv", T], "line 12"),
    ("cmp-missing", ["compare", "{d}/nope.csv", T], "cannot read"),
    # study
    ("study-workers-negative", ["study", "{d}/grid.toml", "-o", OUT, "--workers", "-1"],
     "--workers"),
    ("study-workers-zero", ["study", "{d}/grid.toml", "-o", OUT, "--workers", "0"], "--workers"),
    ("study-workers-million", ["study", "{d}/grid.toml", "-o", OUT, "--workers", "1000000"],
     "--workers"),
    ("study-output-not-a-study", ["study", "{d}/grid.toml", "-o", R], "not a study output"),
    ("study-output-damaged", ["study", "{d}/grid.toml", "-o", "{d}/damaged.csv"], "line 3"),
    ("study-output-is-grid", ["study", "{d}/grid.toml", "-o", "{d}/grid.toml"], "-o"),
    ("study-output-is-base", ["study", "{d}/grid.toml", "-o", S], "a CSV table is written"),
    ("study-bad-value", ["study", "{d}/span0.toml", "-o", OUT], "bridge.span"),
    ("study-unknown-method", ["study", "{d}/magic.toml", "-o", OUT], "unknown method"),
    ("study-seeds-zero", ["study", "{d}/seeds0.toml", "-o", OUT], "seeds"),
    ("study-grid-not-list", ["study", "{d}/notlist.toml", "-o", OUT], "list"),
    ("study-bad-option", ["study", "{d}/noiseopt.toml", "-o", OUT], "force_noise"),
    ("study-missing", ["study", "{d}/nope.toml", "-o", OUT], "cannot read study"),
    # plan
    ("plan-noise-negative", ["plan", S, "--noise", "-5"], "--noise"),
    ("plan-noise-nan", ["plan", S, "--noise", "nan"], "--noise"),
    ("plan-counts-zero", ["plan", S, "--counts", "0,3"], "--counts"),
    ("plan-counts-fraction", ["plan", S, "--counts", "2.5"], "--counts"),
    ("plan-counts-huge", ["plan", S, "--counts", "1000000"], "--counts"),
    ("plan-speeds-negative", ["plan", S, "--speeds=-10"], "--speeds"),
    ("plan-speeds-nan", ["plan", S, "--speeds", "nan"], "--speeds"),
    ("plan-seeds-zero", ["plan", S, "--seeds", "0"], "--seeds"),
    ("plan-seeds-huge", ["plan", S, "--seeds", "100000000"], "--seeds"),
    ("plan-target-zero", ["plan", S, "--target", "0"], "--target"),
    ("plan-rate-negative", ["plan", S, "--sampling-rate", "-1"], "--sampling-rate"),
    ("plan-json-is-scenario", ["plan", S, "--json", S], "--json"),
    # process
    ("proc-output-is-record", ["process", S, R, "-o", R], "-o"),
    ("proc-json-is-scenario", ["process", S, R, "-o", OUT, "--json", S], "--json"),
    ("proc-chunk-small", ["process", S, R, "-o", OUT, "--chunk", "10"], "--chunk"),
    ("proc-forces-dir-is-file", ["process", S, R, "-o", OUT, "--forces-dir", "{d}/forces"],
     "--forces-dir"),
    ("proc-forces-dir-holds-record", ["process", S, "{d}/held/vehicle_0001.csv", "-o", OUT,
                                      "--forces-dir", "{d}/held"], "--forces-dir"),
    ("proc-record-missing", ["process", S, "{d}/nope.csv", "-o", OUT], "cannot read"),
    # a damaged record given to process is reported in its row and the exit status, while
    # the other records' rows are kept (tests/test_process.py), so it writes a table
    # accuracy
    ("acc-missing", ["accuracy", "{d}/nope.csv", "{d}/vehicles.csv"], "cannot read"),
    ("acc-json-is-measured", ["accuracy", "{d}/vehicles.csv", "{d}/vehicles.csv", "--json",
                              "{d}/vehicles.csv"], "--json"),
    ("acc-conditions", ["accuracy", "{d}/vehicles.csv", "{d}/vehicles.csv", "--conditions",
                        "r9"], "--conditions"),
    ("acc-group-spacing-negative", ["accuracy", "{d}/vehicles.csv", "{d}/vehicles.csv",
                                    "--group-spacing", "-2"], "--group-spacing"),
    # robustness: numbers a double cannot carry, nesting, bounds, special files, wording
    ("id-record-cell-1e308", ["identify", S, "{d}/e308.csv", "-o", OUT], "column 'S3'"),
    ("id-record-times-1e300", ["identify", S, "{d}/times1e300.csv", "-o", OUT], "column 'S1'"),
    ("id-record-times-1e-300", ["identify", S, "{d}/times1e-300.csv", "-o", OUT],
     "column 'S1'"),
    ("id-record-comment-line", ["identify", S, "{d}/comment.csv", "-o", OUT],
     "line 22 is a comment line"),
    ("id-record-20000-extra-columns", ["identify", S, "{d}/wide.csv", "-o", OUT], "columns"),
    ("id-record-parquet-lists", ["identify", S, "{d}/lists.parquet", "-o", OUT],
     "column 'S3' holds list"),
    ("id-record-symlink-loop", ["identify", S, "{d}/loop_a.csv", "-o", OUT],
     "symbolic link loop"),
    ("sim-scenario-symlink-loop", ["simulate", "{d}/loop_a.csv", "-o", OUT],
     "symbolic link loop"),
    ("sim-EI-1e-300", ["simulate", "{d}/ei_tiny.toml", "-o", OUT], "flexural_rigidity"),
    ("sim-array-50000-deep", ["simulate", "{d}/deep.toml", "-o", OUT], "50000 deep"),
    ("sim-inline-table-20000-deep", ["simulate", "{d}/deep_table.toml", "-o", OUT],
     "20000 deep"),
    ("sim-speed-1e6", ["simulate", "{d}/speed1e6.toml", "-o", OUT], "'vehicle.speed'"),
    ("sim-axles-1e-9-apart", ["simulate", "{d}/axles1e-9.toml", "-o", OUT],
     "'vehicle.axle_offsets[1]'"),
    ("sim-2000-sensors", ["simulate", "{d}/sensors2000.toml", "-o", OUT], "at most 1000"),
    ("sim-bare-site-without-vehicle", ["simulate", "{d}/no_vehicle.toml", "-o", OUT],
     "no vehicle is described"),
    ("id-bare-site-without-vehicle", ["identify", "{d}/no_vehicle.toml", R, "-o", OUT],
     "no vehicle is described"),
    ("plan-bare-site-without-vehicle", ["plan", "{d}/no_vehicle.toml"], "describes no vehicle"),
    ("sim-output-dev-null", ["simulate", S, "-o", "/dev/null"], "character device"),
    ("id-json-dev-null", [*IDENTIFY, "--json", "/dev/null"], "--json"),
    ("id-plot-stdout", [*IDENTIFY, "--plot", "-"], "standard output"),
    ("study-output-stdout", ["study", "{d}/grid.toml", "-o", "-"], "standard output"),
    ("study-base-is-itself", ["study", "{d}/itself.toml", "-o", OUT], "study file itself"),
    ("study-grid-1e6-points", ["study", "{d}/million.toml", "-o", OUT], "1e+06 runs"),
    ("study-seeds-1e12", ["study", "{d}/seeds1e12.toml", "-o", OUT], "1e+12 runs"),
    ("study-grid-1e6-values", ["study", "{d}/huge.toml", "-o", OUT], "larger than 1 MiB"),
    ("proc-record-is-directory", ["process", S, "{d}/records", "-o", OUT], "is a directory"),
    # everything else
    ("no-command", [], "required"),
    ("unknown-command", ["simulat", S], "invalid choice"),
    ("example-unknown", ["example", "table9"], "invalid choice"),
    ("demo-noise-negative", ["demo", "--out", "{d}/demo", "--noise", "-1"], "--noise"),
    ("reproduce-workers-zero", ["reproduce", "--out", "{d}/rep", "--workers", "0"],
     "--workers"),
]


def _case_id(case):
    return case.values[0] if hasattr(case, "values") else case[0]


def snapshot(folder: Path) -> dict:
    """Every file under ``folder`` (links as links) and the SHA-256 of its bytes."""
    out = {}
    for path in sorted(folder.rglob("*")):
        if path.is_symlink():
            out[str(path)] = "link -> " + os.readlink(path)
        elif path.is_file():
            out[str(path)] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


class CaseTooSlow(BaseException):
    """Raised by the alarm: a BaseException, so that main cannot turn it into a message."""


@pytest.fixture
def alarm():
    def ring(signum, frame):
        raise CaseTooSlow(f"no answer within {CASE_SECONDS} s")

    previous = signal.signal(signal.SIGALRM, ring)
    signal.alarm(CASE_SECONDS)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def test_the_campaign_is_large_enough():
    """Oracle: the brief - at least 60 bad invocations, every id distinct."""
    ids = [_case_id(case) for case in CASES]
    assert len(ids) >= 60 and len(set(ids)) == len(ids)


@pytest.mark.parametrize("case_id, arguments, fragment", CASES, ids=[_case_id(c) for c in CASES])
def test_bad_invocation_gives_one_line_and_changes_nothing(folder, capsys, alarm, case_id,
                                                           arguments, fragment):
    """Oracle: the issue's contract - exit != 0, exactly one stderr line 'movingforce:
    error: ...' naming the key, line or option, no traceback, every file byte-identical."""
    before = snapshot(folder)
    argv = [a.format(d=folder) for a in arguments]
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    err = capsys.readouterr().err
    assert exit_info.value.code not in (0, None)
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("movingforce: error: "), err
    assert "Traceback" not in err
    assert fragment in lines[0], err
    assert snapshot(folder) == before


@pytest.mark.parametrize("arguments, fragment", [
    (["simulate", S, "-o", S], "refusing to overwrite an input"),
    (["study", "{d}/grid.toml", "-o", OUT, "--workers", "-1"], "--workers"),
])
def test_bad_invocation_as_a_real_process(folder, arguments, fragment):
    """Oracle: as above, through the installed entry point in its own process."""
    before = snapshot(folder)
    done = subprocess.run([sys.executable, "-m", "movingforce.cli",
                           *[a.format(d=folder) for a in arguments]],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("movingforce: error: ")
    assert fragment in done.stderr
    assert snapshot(folder) == before


# --- the Python API -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tiny():
    scenario = scenario_from_dict(__import__("tomllib").loads(tiny_scenario_text()))
    return scenario, simulate(scenario)


def test_api_takes_lists_and_numpy_integers(tiny):
    """Oracle: a list is the same data as the array it lists, np.int64(k) the same number as
    k: identical results."""
    scenario, sim = tiny
    record = sim.record
    listed = Record(list(record.time), record.values.tolist(), list(record.names),
                    record.quantity)
    assert identify(scenario, listed, method="static").axle_weights == pytest.approx(
        identify(scenario, record, method="static").axle_weights, rel=0, abs=0)
    a = identify(scenario, record, method="tikhonov", options={"order": np.int64(1)})
    b = identify(scenario, record, method="tikhonov", options={"order": 1})
    assert np.array_equal(a.forces, b.forces, equal_nan=True)
    noisy = measure(sim.time, sim.responses, scenario.sensors, noise_percent=np.int64(2),
                    seed=np.int64(3))
    assert np.array_equal(noisy.values, measure(sim.time, sim.responses, scenario.sensors,
                                                noise_percent=2, seed=3).values)


@pytest.mark.parametrize("make, fragment", [
    (lambda sim, sc: Record(sim.time[:-3], sim.record.values, sim.record.names, "x"),
     "one row per time"),
    (lambda sim, sc: Record(sim.time, sim.record.values[:, :5], sim.record.names, "x"),
     "5 columns for 7 names"),
    (lambda sim, sc: Record(sim.time, [["a"] * 7] * sim.time.size, sim.record.names, "x"),
     "must be numbers"),
    (lambda sim, sc: Record(np.zeros((3, 2)), np.zeros((3, 7)), sim.record.names, "x"),
     "one-dimensional"),
    (lambda sim, sc: Record(sim.time, sim.record.values, "S1", "x"), "not a string"),
    (lambda sim, sc: measure(sim.time[:50], sim.responses, sc.sensors), "one row per time"),
    (lambda sim, sc: measure(sim.time, sim.responses, sc.sensors, seed=-1), "seed"),
    (lambda sim, sc: measure(sim.time, sim.responses, sc.sensors, seed=1.5), "seed"),
    (lambda sim, sc: measure(sim.time, sim.responses, sc.sensors, noise_percent=float("nan")),
     "noise_percent"),
    (lambda sim, sc: measure(sim.time, sim.responses, sc.sensors, rms_noise_percent=-1),
     "rms_noise_percent"),
])
def test_api_bad_records_raise_one_line(tiny, make, fragment):
    """Oracle: the package's error contract - RecordError, one line naming the problem."""
    scenario, sim = tiny
    with pytest.raises(RecordError, match=fragment) as error:
        make(sim, scenario)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, 10**6])
def test_api_study_workers_are_checked(workers):
    """Oracle: the run_study contract - workers is a whole number from 1 to 4 per CPU."""
    with pytest.raises(MovingForceError, match="workers"):
        run_study(Study(base={}), workers=workers)


def test_record_reading_accepts_a_byte_order_mark(folder, tmp_path):
    """Oracle: Excel's "CSV UTF-8" is the same text after a U+FEFF mark: the same record."""
    marked = tmp_path / "excel.csv"
    marked.write_text((folder / "rec.csv").read_text(), encoding="utf-8-sig")
    assert marked.read_bytes().startswith(b"\xef\xbb\xbf")
    scenario = load_scenario(folder / "s.toml")
    plain, excel = read_record(folder / "rec.csv", scenario), read_record(marked, scenario)
    assert np.array_equal(plain.values, excel.values) and np.array_equal(plain.time, excel.time)
