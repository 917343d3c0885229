"""Record files by extension: CSV, Parquet and HDF5; chunked readers; absolute time; scale.

Formats, chosen by the file's extension:

* ``.csv``: a header ``time,<names>`` and one row per sample (parsed by pyarrow's CSV reader,
  only the columns asked for);
* ``.parquet`` / ``.pq``: a table with a ``time`` column and one column per channel (pyarrow);
* ``.h5`` / ``.hdf5``: one 1-D dataset per column at the file's root, named like the CSV
  columns (h5py);
* ``.tdms`` (National Instruments) and ``.mat`` (MATLAB v5 and v7.3): loggers' files, mapped
  to the same columns by :mod:`movingforce.formats.logger_files`; a pandas DataFrame is read
  through the same columns.

Time is float seconds, or ISO 8601 timestamps (text in CSV and HDF5, a timestamp or text column
in Parquet), with a zone offset (``Z``, ``+02:00``: carried as UTC) or without (local time,
carried as it is). Absolute time is read as float seconds from an *epoch*, the first sample of
a record (:class:`Clock`), so the numerics never see large numbers, and is written back to every
output as ISO strings with milliseconds.

Channels not in SI (strain gauges in microstrain, a logger's volts) are multiplied by
``[sensors] scale`` (one value, or one per gauge) as they are read.

Readers stream: :meth:`RecordFile.read` yields ``chunk`` rows at a time from any row range,
so memory stays bounded by a chunk whatever the length of the file.
"""

from __future__ import annotations

import glob
import math
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import RecordError
from ..model.measure import Record, check_time
from .csv_tables import (
    MAX_COLUMNS,
    MAX_HEADER_BYTES,
    column_name,
    comment_error,
    describe_cell,
    first_bad_cell,
    header_names,
    read_header,
    write_numeric_csv,
)
from .csv_tables import read_table as read_csv_table
from .frames import is_frame
from .logger_files import LOGGER_FORMATS, Columns, FrameColumns, open_logger
from .outputs import atomic_path
from .paths import check_input, is_stdout

WRITTEN_FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet", ".h5": "hdf5",
                   ".hdf5": "hdf5"}
"""Record formats written (and read), by file extension (lower case)."""
FORMATS = {**WRITTEN_FORMATS, **LOGGER_FORMATS}
"""Record formats read, by file extension (lower case)."""

SECONDS, ISO = "seconds", "iso"
#: A timestamp that ends with a zone designator: Z, +hh, +hh:mm or +hhmm.
_ZONED = re.compile(r"(Z|[+-]\d\d(:?\d\d)?)$", re.IGNORECASE)
#: Rows written at a time, and the Parquet row-group length: bounded memory on both sides.
WRITE_ROWS = 65_536
NS = 1_000_000_000
#: Bytes the CSV reader parses at a time: as fast as larger blocks, and its memory stays
#: ~100 MB (the reader holds tens of blocks: 8 MB blocks cost ~400 MB).
CSV_BLOCK = 1 << 20


def record_format(path, written: bool = False) -> str:
    """The format of a record file from its extension: ``csv``, ``parquet``, ``hdf5``,
    ``tdms`` or ``mat`` (``written``: one this package writes, the first three).

    Raises
    ------
    RecordError
        For any other extension, naming the file and the accepted ones.
    """
    formats = WRITTEN_FORMATS if written else FORMATS
    suffix = Path(path).suffix.lower()
    if suffix not in formats:
        what = " to write" if written else ""
        raise RecordError(f"'{path}': unknown record format {suffix or '(no extension)'!r}{what} "
                          f"(use {', '.join(formats)})")
    return formats[suffix]


def expand(patterns: Sequence) -> list[Path]:
    """Record paths from paths and glob patterns, in the order given, each file once.

    A pattern that matches nothing, or a path that does not exist, raises RecordError.
    """
    if isinstance(patterns, str | os.PathLike):
        patterns = [patterns]
    paths: list[Path] = []
    for pattern in patterns:
        text = str(pattern)
        if glob.has_magic(text):
            found = sorted(glob.glob(text))
            if not found:
                raise RecordError(f"no record file matches '{text}'")
        else:
            found = [text]
        for name in found:
            path = check_input(name, "record", RecordError)
            if path.resolve() not in {p.resolve() for p in paths}:
                paths.append(path)
    if not paths:
        raise RecordError("no record file given")
    return paths


# --- absolute time ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Clock:
    """Absolute time of a record: seconds are counted from ``epoch_ns``.

    Attributes
    ----------
    epoch_ns : int
        The epoch, ns since 1970-01-01 (UTC when ``utc``, else local wall time).
    utc : bool
        The timestamps had a zone offset; outputs end with ``Z``.
    """

    epoch_ns: int
    utc: bool = False

    def seconds(self, ns) -> np.ndarray:
        """Timestamps (int64 ns) as float seconds from the epoch, s."""
        return (np.asarray(ns, dtype=np.int64) - self.epoch_ns) / NS

    def stamps(self, seconds, unit: str = "ms") -> np.ndarray:
        """ISO 8601 strings of float seconds from the epoch, rounded to ``unit`` (ms, us, ns);
        an empty string where a time is NaN."""
        seconds = np.asarray(seconds, dtype=float)
        finite = np.isfinite(seconds)
        step = {"ms": 1_000_000, "us": 1_000, "ns": 1}[unit]
        ns = self.epoch_ns + np.rint(np.where(finite, seconds, 0.0) * NS).astype(np.int64)
        rounded = np.floor_divide(ns + step // 2, step).astype(f"datetime64[{unit}]")
        text = np.datetime_as_string(rounded, unit=unit).astype(object)
        if self.utc:
            text = text + "Z"
        text[~finite] = ""
        return text

    def stamp(self, seconds: float, unit: str = "ms") -> str:
        """One ISO 8601 string (see :meth:`stamps`)."""
        return str(self.stamps([seconds], unit)[0])


def time_unit(interval: float) -> str:
    """The coarsest of ms, us, ns that writes every sample time of this interval (s) exactly."""
    for unit, size in (("ms", 1e-3), ("us", 1e-6)):
        if interval >= size and abs(interval / size - round(interval / size)) < 1e-6:
            return unit
    return "ns"


def parse_stamps(values, source: str) -> tuple[np.ndarray, bool]:
    """ISO 8601 strings as int64 ns, and whether they carry a zone (then in UTC).

    All the strings must agree: all with a zone offset or none.
    """
    import pyarrow as pa

    texts = [v.decode() if isinstance(v, bytes) else str(v) for v in values]
    zoned = bool(texts) and bool(_ZONED.search(texts[0].strip()))
    kind = pa.timestamp("ns", tz="UTC") if zoned else pa.timestamp("ns")
    try:
        stamps = pa.array(texts, pa.string()).cast(kind)
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as error:
        raise RecordError(f"{source}: the time column is neither float seconds nor ISO 8601 "
                          f"timestamps ({_arrow_message(error)})") from None
    return _ns(stamps), zoned


def _ns(array) -> np.ndarray:
    """A pyarrow timestamp array as int64 ns (nulls refused by the caller's NaN check)."""
    import pyarrow as pa

    array = array.cast(pa.timestamp("ns", tz=getattr(array.type, "tz", None)))
    if array.null_count:
        raise RecordError("an empty time cell")
    return array.to_numpy(zero_copy_only=False).astype("datetime64[ns]").view(np.int64)


def _arrow_message(error) -> str:
    """pyarrow's message on one line, without its prefixes."""
    text = str(error).splitlines()[0]
    return re.sub(r"^(In CSV column #\d+: )?(CSV conversion error to \w+: )?", "", text)


@dataclass(frozen=True)
class TimedRecord(Record):
    """A :class:`~movingforce.model.measure.Record` read from a file, with its absolute time.

    ``clock`` is None for float seconds; otherwise ``time`` counts from ``clock.epoch_ns``.
    """

    clock: Clock | None = None


# --- reading ------------------------------------------------------------------------------------

class RecordFile:
    """One record file opened for reading: its format, columns, length and time range.

    Opening reads only the column names, the first two samples and the last one (a few
    kilobytes of a CSV file, the metadata of Parquet and HDF5), so planning a run over many
    large files costs next to nothing.

    Attributes
    ----------
    path : Path
    format : csv | parquet | hdf5
    names : all column names, ``time`` included
    kind : ``seconds`` (float seconds) or ``iso`` (timestamps)
    utc : the timestamps carry a zone offset
    first, second, last : raw times of samples 0, 1 and -1 (float s, or int ns for ``iso``)
    rows : number of samples (for CSV, from the time range: uniform sampling is checked as the
        file is read)

    ``required`` lists (column names, what they are for): a missing one is reported before
    anything else is read.
    """

    def __init__(self, path, required: Sequence[tuple[Sequence[str], str]] = ()):
        self._stored: dict[str, str] = {}  # column name (NFC) -> as the file spells it
        self.required = required
        self.kind, self.utc = SECONDS, False
        self._table: Columns | None = None  # loggers' files and DataFrames
        if isinstance(path, Columns):
            self.path, self.format, self._table, self.source = None, "columns", path, path.source
        else:
            self.path = check_input(path, "record", RecordError)
            self.format = record_format(self.path)
            self.source = f"'{self.path}'"
        try:
            if self.format in LOGGER_FORMATS.values():
                self._table = open_logger(self.path, self.source)
            getattr(self, f"_open_{self.format}" if self._table is None else "_open_columns")()
        except OSError as error:
            raise RecordError(f"cannot read {self.source}: {error.strerror or error}") from None
        if self.kind == ISO:
            step = (self.second - self.first) / NS
            span = (self.last - self.first) / NS
        else:
            step, span = self.second - self.first, self.last - self.first
        if not step > 0:
            raise RecordError(f"{self.source}: time must increase from row to row "
                              "(the first two samples)")
        self.interval = float(step)
        if self.format == "csv":
            self.rows = int(round(span / step)) + 1 if span >= 0 else 0

    # -- opening, by format --

    def _open_csv(self) -> None:
        with self.path.open("rb") as handle:
            first = handle.readline(MAX_HEADER_BYTES + 1)
            while first and not first.strip():  # blank lines before the header
                first = handle.readline(MAX_HEADER_BYTES + 1)
            start = handle.tell()
            head = handle.read(1 << 16)
            size = handle.seek(0, os.SEEK_END)
            handle.seek(max(start, size - (1 << 16)))
            tail = handle.read()
        if not first:
            raise RecordError(f"{self.source} is empty")
        self.names = tuple(header_names(self.path, first))
        if self.names[0] != "time":
            raise RecordError(f"{self.source}: the first column must be 'time', got "
                              f"{self.names[0]!r}")
        self._check_required()
        # the body's first lines (a character cut at the end of the block is replaced)
        numbered = [(number + 2, line) for number, line in
                    enumerate(head.decode("utf-8", errors="replace").splitlines())
                    if line.strip()]
        comments = [number for number, line in numbered if line.lstrip().startswith("#")]
        if comments:
            raise comment_error(self.path, comments[0])
        lines = [line for _, line in numbered]
        body = lines[:2] if start + len(head) == size else lines[:-1][:2]
        if not body:
            raise RecordError(f"{self.source} has a header but no samples")
        if len(body) < 2:
            raise RecordError(f"{self.source}: a record needs at least two samples")
        last = [line for line in tail.decode(errors="replace").splitlines() if line.strip()]
        if last[-1].lstrip().startswith("#"):
            raise comment_error(self.path, "its last line")
        cells = [line.split(",", 1)[0].strip() for line in (*body, last[-1])]
        self._set_times(cells)
        self.size = size

    def _set_times(self, cells) -> None:
        try:
            self.first, self.second, self.last = (float(c) for c in cells)
        except ValueError:
            stamps, self.utc = parse_stamps(cells, self.source)
            self.kind = ISO
            self.first, self.second, self.last = (int(s) for s in stamps)
            return
        if not all(math.isfinite(t) for t in (self.first, self.second, self.last)):
            raise RecordError(f"{self.source}: the time column has empty or non-numeric values")

    def _open_parquet(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            self._parquet = pq.ParquetFile(self.path)
        except (pa.ArrowInvalid, pa.ArrowIOError) as error:
            raise RecordError(f"{self.source} is not a Parquet file "
                              f"({_arrow_message(error)})") from None
        schema = self._parquet.schema_arrow
        self._name_columns(schema.names)
        self._require_time()
        self.rows = self._parquet.metadata.num_rows
        self._check_rows()
        kind = schema.field(self._stored["time"]).type
        if pa.types.is_timestamp(kind):
            self.kind, self.utc = ISO, kind.tz is not None
        elif pa.types.is_string(kind) or pa.types.is_large_string(kind):
            self.kind = ISO
        elif not (pa.types.is_floating(kind) or pa.types.is_integer(kind)):
            raise RecordError(f"{self.source}: the time column is {kind}, not float seconds "
                              "or ISO 8601 timestamps")
        metadata = self._parquet.metadata
        head = self._parquet_times(0)
        if head.size < 2:  # a first row group of one row
            head = np.concatenate([head, self._parquet_times(1)])
        tail = self._parquet_times(metadata.num_row_groups - 1)
        self.first, self.second, self.last = head[0].item(), head[1].item(), tail[-1].item()

    def _open_columns(self) -> None:
        table = self._table
        self._name_columns(list(table.names))
        self._require_time()
        self.rows = table.rows
        self._check_rows()
        self.kind, self.utc = table.kind, table.utc
        with table.reading():
            head, tail = table.time(0, 2), table.time(self.rows - 1, self.rows)
        self.first, self.second, self.last = head[0].item(), head[1].item(), tail[-1].item()

    def _parquet_times(self, group: int) -> np.ndarray:
        """Raw times of one row group (the time column alone)."""
        time = self._parquet.read_row_group(group, columns=[self._stored["time"]]).column(0)
        return self._parquet_raw(time.combine_chunks())

    def _open_hdf5(self) -> None:
        import h5py

        try:
            handle = h5py.File(self.path, "r")
        except OSError as error:
            raise RecordError(f"{self.source} is not an HDF5 file ({error})") from None
        with handle:
            stored = {name: item for name, item in handle.items()
                      if isinstance(item, h5py.Dataset) and item.ndim == 1}
            self._name_columns(list(stored))
            columns = {name: stored[self._stored[name]] for name in self.names}
            self._require_time()
            lengths = {name: item.shape[0] for name, item in columns.items()}
            self.rows = lengths["time"]
            uneven = [n for n, length in lengths.items() if length != self.rows]
            if uneven:
                raise RecordError(f"{self.source}: dataset {uneven[0]!r} has "
                                  f"{lengths[uneven[0]]} values, 'time' has {self.rows}")
            self._check_rows()
            time = columns["time"]
            if time.dtype.kind in "SUO":
                self.kind = ISO
            elif time.dtype.kind not in "fiu":
                raise RecordError(f"{self.source}: the time dataset holds {time.dtype}, not "
                                  "float seconds or ISO 8601 strings")
            cells = [time[i] for i in (0, 1, self.rows - 1)]
        if self.kind == ISO:
            stamps, self.utc = parse_stamps(cells, self.source)
            self.first, self.second, self.last = (int(s) for s in stamps)
        else:
            self.first, self.second, self.last = (float(c) for c in cells)

    def _name_columns(self, stored: Sequence[str]) -> None:
        """The names of a Parquet or HDF5 file's columns, NFC-normalised (csv_tables.column_name)
        as the scenario's are, and how the file spells each; two that normalise alike are
        refused."""
        if len(stored) > MAX_COLUMNS:
            raise RecordError(f"{self.source} has {len(stored)} columns, more than "
                              f"{MAX_COLUMNS} (not a record)")
        self.names = tuple(column_name(str(name)) for name in stored)
        repeated = sorted({n for n in self.names if self.names.count(n) > 1})
        if repeated:
            raise RecordError(f"{self.source}: column {repeated[0]!r} appears more than once")
        self._stored = dict(zip(self.names, stored, strict=True))

    def _numeric(self, names: Sequence[str]) -> None:
        """Refuse a channel of a Parquet file that does not hold plain numbers (lists, text,
        booleans) before any is read; integers of any width are numbers."""
        import pyarrow as pa

        schema = self._parquet.schema_arrow
        for name in names:
            kind = schema.field(self._stored[name]).type
            if not (pa.types.is_integer(kind) or pa.types.is_floating(kind)
                    or pa.types.is_decimal(kind)):
                raise RecordError(f"{self.source}: column {name!r} holds {kind}, not numbers")

    def _require_time(self) -> None:
        if "time" not in self.names:
            raise RecordError(f"{self.source} has no 'time' column (columns: "
                              f"{', '.join(self.names) or 'none'})")
        self._check_required()

    def _check_required(self) -> None:
        for names, what in self.required:
            self.require(names, what)

    def _check_rows(self) -> None:
        if self.rows == 0:
            raise RecordError(f"{self.source} has a header but no samples")
        if self.rows < 2:
            raise RecordError(f"{self.source}: a record needs at least two samples")

    # -- what the file holds --

    def require(self, names: Sequence[str], what: str) -> None:
        """RecordError naming the first of ``names`` that is not a column (``what``: for what)."""
        missing = [n for n in names if n not in self.names]
        if missing:
            columns = ", ".join(n for n in self.names if n != "time")
            raise RecordError(f"{self.source} has no column {missing[0]!r} for {what} "
                              f"(columns: {columns})")

    def clock(self) -> Clock | None:
        """The file's own time base: its first sample, or None for float seconds."""
        return Clock(self.first, self.utc) if self.kind == ISO else None

    def seconds(self, raw, clock: Clock | None) -> np.ndarray:
        """Raw times of this file as float seconds in the time base of ``clock``."""
        if self.kind == ISO:
            if clock is None:
                raise RecordError(f"{self.source} has ISO timestamps, the records it is "
                                  "joined with float seconds")
            if clock.utc != self.utc:
                raise RecordError(f"{self.source}: timestamps with and without a zone offset "
                                  "cannot be mixed")
            return clock.seconds(raw)
        if clock is not None:
            raise RecordError(f"{self.source} has float seconds, the records it is joined "
                              "with ISO timestamps")
        return np.asarray(raw, dtype=float)

    # -- reading --

    def read(self, names: Sequence[str], start: int = 0, stop: int | None = None,
             chunk: int = 60_000) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Yield (raw time (n,), values (n, len(names)) float) for rows [start, stop).

        Raw time is float seconds, or int64 ns for timestamps. Empty or non-numeric cells,
        short rows and samples beyond :data:`MAX_MAGNITUDE` raise RecordError naming the file
        and the sample or channel.
        """
        if self.format != "csv":  # a CSV file is read to its end: its length is estimated
            stop = self.rows if stop is None else min(stop, self.rows)
        if stop is not None and start >= stop:
            return
        reader = f"_read_{self.format}" if self._table is None else "_read_columns"
        for raw, values in getattr(self, reader)(list(names), start, stop, chunk):
            with np.errstate(invalid="ignore"):
                beyond = np.abs(values) > MAX_MAGNITUDE  # in the file's units: no gauge's scale
            if beyond.any():  # brings such numbers back (check_magnitudes says it in SI)
                row, column = np.argwhere(beyond)[0]
                raise RecordError(f"{self.source}: column {names[column]!r} reaches "
                                  f"{values[row, column]:.3g}, beyond the {MAX_MAGNITUDE:.0e} a "
                                  "sample may be (check its units)")
            yield raw, values

    def _read_csv(self, names, start, stop, chunk):
        import pyarrow as pa
        import pyarrow.csv as pacsv

        width = self.size / max(self.rows + 1, 1)  # bytes per row
        time_type = pa.float64() if self.kind == SECONDS else \
            pa.timestamp("ns", tz="UTC" if self.utc else None)
        convert = pacsv.ConvertOptions(
            column_types={"time": time_type, **{n: pa.float64() for n in names}},
            include_columns=["time", *names])
        block = CSV_BLOCK
        # a late start (the tail of a file) seeks near it instead of parsing the rows before
        guess = int(start * width)
        offset = max(0, guess - 4096 - guess // 100) if start else 0
        with self.path.open("rb") as handle:
            row = None
            if offset:
                handle.seek(offset)
                handle.readline()  # the rest of the row cut by the seek
                first = next(self._csv_batches(handle, convert, block, False), None)
                if first is not None:
                    landed = self._row_of(self._raw(first.column(0))[0])
                    if landed <= start:
                        row = landed
                handle.seek(offset)
                handle.readline()
                if row is None:  # landed past ``start`` (rows of uneven width): from the top
                    handle.seek(0)
            header = row is None
            row = row or 0
            for batch in self._csv_batches(handle, convert, block, header, row):
                if row + batch.num_rows <= start:
                    row += batch.num_rows
                    continue
                if row < start:
                    batch = batch.slice(start - row)
                    row = start
                take = batch.num_rows if stop is None else min(batch.num_rows, stop - row)
                yield self._raw(batch.column(0))[:take], self._columns(batch, names, row, take)
                row += take
                if stop is not None and row >= stop:
                    return

    def _raw(self, column) -> np.ndarray:
        """A time column as float seconds or int64 ns."""
        if self.kind == ISO:
            return _ns(column)
        return column.to_numpy(zero_copy_only=False).astype(float, copy=False)

    def _row_of(self, raw) -> int:
        """The row index of a raw time, from the first sample and the interval."""
        step = self.interval * (NS if self.kind == ISO else 1)
        return int(round((raw - self.first) / step))

    def _csv_batches(self, handle, convert, block: int, header: bool, row: int = 0):
        import pyarrow.csv as pacsv

        options = pacsv.ReadOptions(column_names=list(self.names), block_size=block,
                                    use_threads=False, skip_rows=1 if header else 0)
        return self._csv_reader(handle, options, convert, row)

    def _csv_reader(self, handle, options, convert, row):
        import pyarrow as pa
        import pyarrow.csv as pacsv

        try:
            reader = pacsv.open_csv(handle, read_options=options, convert_options=convert)
            while True:
                try:
                    batch = reader.read_next_batch()
                except StopIteration:
                    return
                row += batch.num_rows
                yield batch
        except pa.ArrowInvalid as error:
            raise self._csv_error(error, row) from None

    def _csv_error(self, error, row: int) -> RecordError:
        text = str(error)
        short = re.search(r"Expected (\d+) columns, got (\d+)", text)
        if short:
            return RecordError(f"{self.source}: rows have {short.group(2)} values for "
                               f"{short.group(1)} columns (near sample {row + 1})")
        column = re.search(r"In CSV column #(\d+)", text)
        name = self.names[int(column.group(1))] if column else "?"
        return RecordError(f"{self.source}: non-numeric value in column {name!r} near sample "
                           f"{row + 1} ({_arrow_message(error)})")

    def _columns(self, batch, names, row: int, take: int) -> np.ndarray:
        """The named float columns of a batch as an (n, k) array; an empty cell is an error."""
        values = np.empty((take, len(names)))
        for j, name in enumerate(names):
            column = batch.column(self._stored.get(name, name)).slice(0, take)
            if column.null_count:
                at = row + int(np.argmax(column.is_null().to_numpy(zero_copy_only=False)))
                raise RecordError(f"{self.source}: empty or non-numeric sample in column "
                                  f"{name!r} at sample {at + 1}")
            values[:, j] = column.to_numpy(zero_copy_only=False)
        return values

    def _parquet_raw(self, time) -> np.ndarray:
        import pyarrow as pa

        if pa.types.is_timestamp(time.type):
            return _ns(time)
        if pa.types.is_string(time.type) or pa.types.is_large_string(time.type):
            return parse_stamps(time.to_pylist(), self.source)[0]
        return time.to_numpy(zero_copy_only=False).astype(float)

    def _read_parquet(self, names, start, stop, chunk):
        self._numeric(names)
        stored = [self._stored[n] for n in ("time", *names)]
        metadata = self._parquet.metadata
        begin = 0
        for group in range(metadata.num_row_groups):
            length = metadata.row_group(group).num_rows
            end = begin + length
            if end > start and begin < stop:
                row = begin
                for batch in self._parquet.iter_batches(batch_size=chunk, row_groups=[group],
                                                        columns=stored):
                    low, high = max(start, row), min(stop, row + batch.num_rows)
                    if high > low:
                        piece = batch.slice(low - row, high - low)
                        yield (self._parquet_raw(piece.column(0)),
                               self._columns(piece, names, low, high - low))
                    row += batch.num_rows
                    if row >= stop:
                        break
            begin = end
            if begin >= stop:
                return

    def _read_columns(self, names, start, stop, chunk):
        table = self._table
        stored = [self._stored[n] for n in names]
        table.check_lengths(stored)
        with table.reading():
            for low in range(start, stop, chunk):
                high = min(stop, low + chunk)
                values = np.empty((high - low, len(names)))
                for j, name in enumerate(stored):
                    values[:, j] = table.values(name, low, high)
                yield table.time(low, high), values

    def _read_hdf5(self, names, start, stop, chunk):
        import h5py

        with h5py.File(self.path, "r") as handle:
            datasets = [handle[self._stored[n]] for n in names]
            time = handle[self._stored["time"]]
            for low in range(start, stop, chunk):
                high = min(stop, low + chunk)
                if self.kind == ISO:
                    raw, _ = parse_stamps(time[low:high], self.source)
                else:
                    raw = time[low:high].astype(float)
                values = np.empty((high - low, len(names)))
                for j, dataset in enumerate(datasets):
                    if dataset.dtype.kind not in "fiu":
                        raise RecordError(f"{self.source}: dataset {names[j]!r} holds "
                                          f"{dataset.dtype}, not numbers")
                    values[:, j] = dataset[low:high]
                yield raw, values


MAX_MAGNITUDE = 1e100
"""Largest magnitude of a sample in SI (after ``sensors.scale``), and the inverse of the smallest
non-zero peak of a channel: the model squares samples and multiplies them by stiffnesses and
influence coefficients, so samples beyond 1e100 (or a channel peaking below 1e-100) overflow or
underflow a double on the way; no gauge reads such numbers in SI."""


def check_magnitudes(values, names: Sequence[str], source: str) -> None:
    """Refuse, naming the channel, samples that a double cannot carry through the model: a
    magnitude above :data:`MAX_MAGNITUDE` or a channel whose non-zero peak is below its
    inverse (values in SI, one column per name; ``source`` names the file or record).

    Raises
    ------
    RecordError
        One line naming the channel, its peak and the bound.
    """
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return
    with np.errstate(invalid="ignore"):
        if values.ndim == 2:  # along each channel's own contiguous row (one copy)
            rows = np.ascontiguousarray(values.T)
            # the largest magnitude is the larger of -min and max: no absolute copy; a NaN
            # propagates to its row's extremes, whose row is then taken without it
            peaks = np.maximum(rows.max(axis=1), -rows.min(axis=1))
            if np.isnan(peaks).any():
                peaks = np.nanmax(np.abs(rows), axis=1)
        else:
            peaks = np.array([np.nanmax(np.abs(values))])
    for name, peak in zip(names, peaks, strict=False):
        if peak > MAX_MAGNITUDE:
            raise RecordError(f"{source}: column {name!r} reaches {peak:.3g}, beyond the "
                              f"{MAX_MAGNITUDE:.0e} a sample may be in SI (check its units and "
                              "sensors.scale)")
        if 0 < peak < 1 / MAX_MAGNITUDE:
            raise RecordError(f"{source}: column {name!r} peaks at {peak:.3g}, below the "
                              f"{1 / MAX_MAGNITUDE:.0e} a live channel reads in SI (check its "
                              "units and sensors.scale)")


def scale_of(sensors) -> np.ndarray | None:
    """The per-channel factors into SI of a scenario's sensors, or None when all are 1."""
    scale = np.asarray(getattr(sensors, "scale", (1.0,)), dtype=float)
    return None if np.all(scale == 1.0) else np.broadcast_to(scale, (sensors.count,))


def read_record(path, scenario) -> TimedRecord:
    """Read a whole record (a file of any format, or a pandas DataFrame) and check it against
    the scenario's sensors.

    Columns are matched by name (``sensors.names``; others are ignored) and multiplied by
    ``sensors.scale``. Empty or non-numeric samples, non-uniform or backward time and
    missing sensor columns raise RecordError. Timestamps are read as seconds from the first
    sample, with the :class:`Clock` kept in ``record.clock``. A CSV file in float seconds is
    read by :mod:`movingforce.formats.csv_tables`, whose messages name the file's line and column.

    Parameters
    ----------
    path : str, Path or pandas.DataFrame
        A record file (.csv, .parquet, .h5, .tdms, .mat), or a DataFrame with a ``time``
        column (float s, datetime64 or ISO 8601 text) and one column per sensor.
    scenario : Scenario
    """
    names = list(scenario.sensors.names)
    if is_frame(path):
        source = FrameColumns(path)
    else:
        source = check_input(path, "record", RecordError)
        if source.suffix.lower() == ".csv" and seconds_in_first_row(source):
            return _read_seconds_csv(source, scenario)
    record = RecordFile(source, [(names, "a sensor of the scenario")])
    clock = record.clock()
    times, blocks = [], []
    for raw, values in record.read(names, chunk=1 << 20):
        times.append(record.seconds(raw, clock))
        blocks.append(values)
    time = np.concatenate(times)
    values = np.concatenate(blocks)
    check_time(time, record.source, uniform=False)  # resampled when identified
    bad = ~np.isfinite(values)
    if bad.any():
        row, column = np.argwhere(bad)[0]
        raise RecordError(f"{record.source}: empty or non-numeric sample in column "
                          f"{names[column]!r} at t = {time[row]:.6g} s")
    scale = scale_of(scenario.sensors)
    if scale is not None:
        values *= scale
    check_magnitudes(values, names, record.source)
    return TimedRecord(time, values, tuple(names), scenario.sensors.quantity, clock=clock)


def _read_seconds_csv(path: Path, scenario) -> TimedRecord:
    """A CSV record in float seconds, every cell checked, messages naming line and column."""
    header = read_header(path)
    if header[0] != "time":
        raise RecordError(f"'{path}': the first column must be 'time', got {header[0]!r}")
    missing = [name for name in scenario.sensors.names if name not in header]
    if missing:
        raise RecordError(
            f"'{path}' has no column {missing[0]!r} for a sensor of the scenario "
            f"(columns: {', '.join(header[1:])})"
        )
    table = read_csv_table(path, len(header))
    used = [header.index(name) for name in scenario.sensors.names]
    mask = np.zeros(table.body.shape, dtype=bool)
    mask[:, [0, *used]] = True
    bad = first_bad_cell(table, mask, empty_allowed=False)
    if bad is not None:
        row, column, text = bad
        raise RecordError(f"'{path}' {table.where(row)}, column {header[column]!r}: "
                          f"{describe_cell(text)}")
    time = table.body[:, 0]
    check_time(time, f"'{path}'", table.lines, uniform=False)  # resampled when identified
    values = table.body[:, used]
    scale = scale_of(scenario.sensors)
    if scale is not None:
        values = values * scale
    check_magnitudes(values, scenario.sensors.names, f"'{path}'")
    return TimedRecord(time, values, scenario.sensors.names, scenario.sensors.quantity)


def seconds_in_first_row(path: Path) -> bool:
    """True when a CSV file's first time cell is a number (float seconds), not a timestamp;
    also for a file with no data row, or one the CSV reader refuses (it then says what is
    wrong). Reads two lines, each at most MAX_HEADER_BYTES."""
    try:
        with path.open("rb") as handle:
            lines = [handle.readline(MAX_HEADER_BYTES + 1) for _ in range(2)]
            while lines[1] and not lines[1].strip():  # blank lines before the first sample
                lines[1] = handle.readline(MAX_HEADER_BYTES + 1)
    except OSError:
        return True
    if any(len(line) > MAX_HEADER_BYTES for line in lines):
        return True
    cell = lines[1].split(b",", 1)[0].decode("utf-8", errors="replace").strip().strip('"')
    if not cell or cell.startswith("#"):
        return True
    try:
        float(cell)
    except ValueError:
        return False
    return True


# --- writing ------------------------------------------------------------------------------------

def write_record(path, record: Record, clock: Clock | None = None) -> None:
    """Write a record file, its format by extension (.csv, .parquet/.pq, .h5/.hdf5):
    ``time,<names>[,<detector names>]``.

    Time is written as float seconds, or as ISO 8601 timestamps when the record has a
    :class:`Clock` (``clock`` or ``record.clock``), in ms or finer when the sampling needs it.
    A CSV file in float seconds holds every number exactly (shortest round-trip text). The
    file appears complete or not at all (written aside, then renamed).

    Raises
    ------
    RecordError
        Another extension (no CSV text under another name).
    """
    kind = "csv" if is_stdout(path) else record_format(path, written=True)
    clock = clock or getattr(record, "clock", None)
    names = ["time", *record.names]
    columns = [record.values]
    if record.axle_signals is not None:
        columns.append(record.axle_signals)
        names.extend(record.axle_names)
    write_columns(path, names, record.time, np.column_stack(columns), clock, kind)


def write_columns(path, names: Sequence[str], time, table, clock: Clock | None = None,
                  kind: str | None = None) -> None:
    """Write a time table ``names`` = ``time`` and one name per column of ``table`` (n, k),
    as a record (:func:`write_record`; axle-force tables too): NaN is an empty CSV cell, NaN
    in Parquet and HDF5. ``kind``: the format (default: by extension, refused if unknown)."""
    kind = kind or ("csv" if is_stdout(path) else record_format(path, written=True))
    time = np.asarray(time, dtype=float)
    table = np.asarray(table, dtype=float)
    if kind == "csv" and clock is None:
        write_numeric_csv(path, list(names), np.column_stack([time, table]))
        return
    unit = time_unit(float(np.median(np.diff(time)))) if time.size > 1 else "ms"
    writer = {"csv": _write_csv, "parquet": _write_parquet, "hdf5": _write_hdf5}[kind]
    with atomic_path(path) as target:
        writer(target, list(names), time, table, clock, unit)


def _stamped(time, clock, unit):
    return None if clock is None else clock.stamps(time, unit)


def _write_csv(target, names, time, table, clock, unit):
    with open(target, "w") as handle:
        handle.write(",".join(names) + "\n")
        for low in range(0, time.size, WRITE_ROWS):
            rows = slice(low, low + WRITE_ROWS)
            text = np.char.mod("%.10g", table[rows])
            text[~np.isfinite(table[rows])] = ""
            stamps = (np.char.mod("%.10g", time[rows]) if clock is None
                      else clock.stamps(time[rows], unit).astype(str))
            lines = [",".join((stamp, *row)) for stamp, row in zip(stamps, text, strict=True)]
            handle.write("\n".join(lines) + "\n")


def _write_parquet(target, names, time, table, clock, unit):
    import pyarrow as pa
    import pyarrow.parquet as pq

    time_type = pa.float64() if clock is None else \
        pa.timestamp("ns", tz="UTC" if clock.utc else None)
    schema = pa.schema([("time", time_type), *((n, pa.float64()) for n in names[1:])])
    with pq.ParquetWriter(target, schema) as writer:
        for low in range(0, time.size, WRITE_ROWS):
            rows = slice(low, low + WRITE_ROWS)
            stamp = time[rows] if clock is None else \
                clock.epoch_ns + np.rint(time[rows] * NS).astype(np.int64)
            arrays = [pa.array(stamp, time_type),
                      *(pa.array(table[rows, j]) for j in range(table.shape[1]))]
            writer.write_table(pa.Table.from_arrays(arrays, schema=schema),
                               row_group_size=WRITE_ROWS)


def _write_hdf5(target, names, time, table, clock, unit):
    import h5py

    with h5py.File(target, "w", track_order=True) as handle:  # columns in CSV order
        if clock is None:
            handle.create_dataset("time", data=time)
        else:
            stamps = clock.stamps(time, unit).astype(str).astype("S")
            handle.create_dataset("time", data=stamps)
        for j, name in enumerate(names[1:]):
            handle.create_dataset(name, data=table[:, j])


def write_table(path, rows: list[dict], columns: Sequence[str]) -> None:
    """Write dict rows as Parquet (lists as list columns), atomically.

    Column types follow the values: numbers as float64 (NaN kept), integers as int64, text as
    string, lists as lists of float64 (or of lists, e.g. axle groups).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    def clean(value):
        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, list | tuple):
            return [clean(v) for v in value]
        return value

    data = {c: [clean(row.get(c)) for row in rows] for c in columns}
    arrays = {}
    for name, values in data.items():
        present = [v for v in values if v is not None]
        if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
            arrays[name] = pa.array(values, pa.int64())
        elif present and all(isinstance(v, float | int) for v in present):
            arrays[name] = pa.array([None if v is None else float(v) for v in values],
                                    pa.float64(), from_pandas=False)
        elif present and all(isinstance(v, list) for v in present):
            nested = any(isinstance(x, list) for v in present for x in v)
            kind = pa.list_(pa.list_(pa.int64())) if nested else pa.list_(pa.float64())
            arrays[name] = pa.array([None if v is None else
                                     (v if nested else [float(x) for x in v]) for v in values],
                                    kind)
        else:
            arrays[name] = pa.array([None if v is None else str(v) for v in values],
                                    pa.string())
    table = pa.table(arrays)
    with atomic_path(path) as target:
        pq.write_table(table, target)


def read_table(path) -> list[dict]:
    """Rows of a Parquet table written by :func:`write_table` (for tests and resumption)."""
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


__all__ = ["FORMATS", "MAX_MAGNITUDE", "WRITTEN_FORMATS", "Clock", "RecordFile", "TimedRecord",
           "check_magnitudes",
           "expand", "parse_stamps",
           "read_record", "read_table", "record_format", "scale_of",
           "seconds_in_first_row", "write_columns",
           "time_unit", "write_record", "write_table"]
