"""File formats: scenario (TOML), record and axle-force histories (CSV), summaries (JSON).

* Records: read and written by :mod:`movingforce.formats.recordio` (:func:`read_record`,
  :func:`write_record` are its functions), CSV with header ``time,<sensor names>``, one row
  per sample, SI units, UTF-8 with or without a byte-order mark (Excel's "CSV UTF-8"), and
  the other formats it lists.
* Axle-force CSV: header ``time,axle_1,...,axle_k``, newtons, an empty cell where that axle is
  off the span (or, for identified forces, where the step was ill-conditioned).

Every file the package writes goes through :func:`movingforce.formats.outputs.atomic_output`:
it is written to a temporary file beside its destination and renamed into place once
complete, so an output that exists is a complete one (a killed run leaves the previous file,
or none). :func:`movingforce.formats.outputs.output_lock` keeps two runs from writing the same
output at once.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import tomllib
from pathlib import Path

try:  # POSIX; elsewhere outputs are written atomically but not locked
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

import numpy as np

from ..errors import RecordError, ScenarioError
from ..model.measure import check_time
from .csv_tables import (
    axle_names,
    describe_cell,
    first_bad_cell,
    format_rows,
    read_header,
    read_table,
    write_numeric_csv,
)
from .outputs import atomic_output, write_text
from .paths import check_input, is_stdout
from .recordio import RecordFile, seconds_in_first_row, write_columns

# records are read and written by recordio alone (every format), named here for the callers
# that take every file function from this module
from .recordio import read_record as read_record
from .recordio import write_record as write_record

# --- reading ------------------------------------------------------------------------------------


MAX_TOML_BYTES = 1 << 20
"""Largest TOML file read (1 MiB): a scenario is a few kilobytes, a thousand [[vehicles]]
about 300 kB; Python's TOML parser reads about a megabyte a second, so a larger file would
keep a command busy before any check could refuse it."""

MAX_TOML_DEPTH = 32
"""Deepest nesting of arrays and inline tables in a TOML file (scenarios nest three deep);
Python's TOML parser recurses once per level and fails with a RecursionError at about a
thousand."""

#: TOML strings and comments, whose brackets do not nest (removed before counting depth)
_TOML_TEXT = re.compile(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"'
                        r"|'[^'\n]*'|#[^\n]*")


def toml_depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in TOML text outside its strings and comments
    (a table header ``[a]`` counts 1, ``[[a]]`` 2): a linear scan, before any parse."""
    code = np.frombuffer(_TOML_TEXT.sub("", text).encode("utf-8", "replace"), dtype=np.uint8)
    steps = (np.isin(code, (ord("["), ord("{"))).astype(np.int64)
             - np.isin(code, (ord("]"), ord("}"))))
    return int(np.cumsum(steps).max(initial=0))


def read_toml(path, what: str) -> dict:
    """The plain dictionary of a TOML file; ScenarioError naming ``what`` ("scenario",
    "site", "calibration", "study") and the file if it is not a regular file, cannot be read,
    is larger than :data:`MAX_TOML_BYTES` or nested deeper than :data:`MAX_TOML_DEPTH`, is
    not UTF-8 or not TOML. File names in a scenario or site are made relative to it by the
    callers that read those (:func:`movingforce.scenario_files.read_scenario_data`,
    :func:`movingforce.scenario_files.read_site_data`)."""
    path = check_input(path, what, ScenarioError)
    try:
        with path.open("rb") as handle:
            raw = handle.read(MAX_TOML_BYTES + 1)
    except OSError as error:
        raise ScenarioError(f"cannot read {what} '{path}': {error.strerror}") from None
    if len(raw) > MAX_TOML_BYTES:
        raise ScenarioError(f"{what} '{path}' is larger than {MAX_TOML_BYTES >> 20} MiB "
                            "(not a scenario, study or site file)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ScenarioError(f"{what} '{path}' is not a UTF-8 text file") from None
    depth = toml_depth(text)
    if depth > MAX_TOML_DEPTH:
        raise ScenarioError(f"{what} '{path}' nests arrays or tables {depth} deep (at most "
                            f"{MAX_TOML_DEPTH})")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{what} '{path}' is not valid TOML: {error}") from None
    except RecursionError:  # a nesting the scan above did not see
        raise ScenarioError(f"{what} '{path}' nests too deeply to be read") from None
    return data


FORCES_FORMATS = {".csv": "csv", ".parquet": "parquet"}
"""Axle-force table formats by extension."""


def forces_format(path) -> str:
    """``csv`` or ``parquet`` by extension (``-``, standard output: csv); RecordError for any
    other (never CSV text under another name)."""
    if is_stdout(path):
        return "csv"
    suffix = Path(path).suffix.lower()
    if suffix not in FORCES_FORMATS:
        raise RecordError(f"'{path}': unknown axle-force table format "
                          f"{suffix or '(no extension)'!r} (use .csv or .parquet)")
    return FORCES_FORMATS[suffix]


def write_forces(path, time, forces, clock=None, names=None) -> None:
    """Write axle forces (N): ``time,axle_1..axle_k``, CSV (empty cells where a force is NaN)
    or Parquet (float64 columns, NaN kept; time a timestamp column with a clock) by extension.

    ``time`` in s; with the ``clock`` of a timestamped record (:class:`recordio.Clock`) the
    time column is ISO 8601, to the millisecond or finer as the sampling needs. ``names``:
    other column names than ``axle_1..axle_k`` (one per column of ``forces``).
    """
    forces = np.asarray(forces, dtype=float)
    header = ["time", *(names if names is not None else axle_names(forces.shape[1]))]
    kind = forces_format(path)
    if kind == "parquet":
        write_columns(path, header, time, forces, clock, "parquet")
        return
    if clock is None:
        write_numeric_csv(path, header, np.column_stack([time, forces]))
        return
    from .recordio import time_unit

    time = np.asarray(time, dtype=float)
    stamps = clock.stamps(time, time_unit(float(time[1] - time[0])) if time.size > 1 else "ms")
    with atomic_output(path) as handle:
        handle.write(",".join(header) + "\n")
        handle.write("\n".join(f"{stamp},{row}" for stamp, row in
                               zip(stamps, format_rows(forces), strict=True)) + "\n")




def read_forces(path) -> tuple[np.ndarray, np.ndarray]:
    """Read an axle-force table (CSV, or Parquet by extension); returns (time (N,), forces
    (N, k) with NaN for empty cells).

    Empty (or 'nan') force cells are an axle off the span; any other cell that is not a
    finite number raises RecordError naming its line and column.
    """
    path = Path(path)
    if forces_format(path) == "parquet":
        return _read_parquet_forces(path)
    header = read_header(path)
    if header[0] != "time" or len(header) < 2 or any(
        h != f"axle_{i + 1}" for i, h in enumerate(header[1:])
    ):
        raise RecordError(f"'{path}': expected the header time,axle_1,...,axle_k")
    if not seconds_in_first_row(path):
        return _read_stamped_forces(path, len(header))
    table = read_table(path, len(header))
    mask = np.ones(table.body.shape, dtype=bool)
    mask[:, 0] = False
    bad = first_bad_cell(table, mask, empty_allowed=True)
    if bad is not None:
        row, column, text = bad
        raise RecordError(f"'{path}' {table.where(row)}, column {header[column]!r}: "
                          f"{describe_cell(text)}")
    check_time(table.body[:, 0], f"'{path}'", table.lines)
    return table.body[:, 0], table.body[:, 1:]


def _read_parquet_forces(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """A Parquet axle-force table: time as seconds (from its first sample if timestamps)."""
    table = RecordFile(path)
    axles = [n for n in table.names if n != "time"]
    if not axles or axles != axle_names(len(axles)):
        raise RecordError(f"'{path}': expected the columns time,axle_1,...,axle_k")
    clock = table.clock()
    pieces = list(table.read(axles, chunk=1 << 20))
    time = table.seconds(np.concatenate([raw for raw, _ in pieces]), clock)
    check_time(time, f"'{path}'")
    return time, np.concatenate([values for _, values in pieces])


def _read_stamped_forces(path: Path, width: int) -> tuple[np.ndarray, np.ndarray]:
    """An axle-force CSV with ISO 8601 times: seconds from its first sample, and the forces."""
    from .recordio import parse_stamps

    with path.open(newline="", encoding="utf-8-sig") as handle:
        rows = [row for row in csv.reader(handle) if row][1:]
    forces = np.full((len(rows), width - 1), np.nan)
    for number, row in enumerate(rows):
        if len(row) != width:
            raise RecordError(f"'{path}' line {number + 2}: {len(row)} values, the header "
                              f"has {width}")
        for column, text in enumerate(row[1:]):
            if text.strip() and text.strip().lower() != "nan":
                try:
                    forces[number, column] = float(text)
                except ValueError:
                    raise RecordError(f"'{path}' line {number + 2}, column "
                                      f"'axle_{column + 1}': {describe_cell(text)}") from None
                if not math.isfinite(forces[number, column]):
                    raise RecordError(f"'{path}' line {number + 2}, column "
                                      f"'axle_{column + 1}': {describe_cell(text)}")
    if not rows:
        raise RecordError(f"'{path}' has no data rows")
    ns, _ = parse_stamps([row[0] for row in rows], f"'{path}'")
    time = (ns - ns[0]) / 1e9
    check_time(time, f"'{path}'", np.arange(2, len(rows) + 2))
    return time, forces


def table_columns(rows: list[dict]) -> list[str]:
    """The union of the rows' keys, in order of first appearance."""
    columns: list[str] = []
    for row in rows:
        columns.extend(k for k in row if k not in columns)
    return columns


def write_rows(path, rows: list[dict], columns=None, digits: int | None = None,
               exact_columns=()) -> None:
    """Write dict rows as CSV: ``columns`` (default: table_columns); floats with ``digits``
    significant digits (default: exactly; always exactly in ``exact_columns``, e.g. absolute
    times); lists and tuples as JSON arrays."""

    with atomic_output(path, newline="") as handle:
        handle.write(rows_text(rows, columns, digits, exact_columns))


def rows_text(rows: list[dict], columns=None, digits: int | None = None, exact_columns=(),
              header: bool = True) -> str:
    """The CSV text :func:`write_rows` writes (``header=False``: the rows alone, to append)."""
    columns = table_columns(rows) if columns is None else columns
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=list(columns))
    if header:
        writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(v, None if k in exact_columns else digits)
                         for k, v in row.items()})
    return text.getvalue()


def _cell(value, digits):
    if isinstance(value, list | tuple):
        return json.dumps([float(v) if isinstance(v, float | np.floating) else v
                           for v in value])
    if digits and isinstance(value, float):
        return f"{value:.{digits}g}"
    return value


def write_json(path, data: dict) -> None:
    """Write a JSON summary (NaN written as null)."""

    def clean(value):
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [clean(v) for v in value]
        if isinstance(value, np.ndarray):
            return clean(value.tolist())
        if isinstance(value, np.generic):
            value = value.item()
        if isinstance(value, float) and not np.isfinite(value):
            return None
        return value

    write_text(path, json.dumps(clean(data), indent=2) + "\n")
