"""Influence lines as CSV: column ``position`` (m), then one column per gauge (SI per N).

With known gauge scales a first row ``scale,<one per gauge>`` records the ``sensors.scale`` the
lines were measured with (:class:`~movingforce.model.influence_lines.InfluenceLines`).

Lines measured per lane of a deck (:class:`~movingforce.model.influence_lines.LaneInfluenceLines`)
have a first column ``lane`` (the lane's name on every row of its lines, each lane's rows
together, positions increasing) before ``position``; their scale row is ``scale,,<one per
gauge>``. A file without the ``lane`` column is read as before (lines of no lane).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import RecordError, ScenarioError
from ..model.influence_lines import InfluenceLines, LaneInfluenceLines
from .csv_tables import (
    Table,
    describe_cell,
    first_bad_cell,
    format_rows,
    read_header,
    read_table,
    write_numeric_csv,
)
from .outputs import atomic_output


def write_influence_lines(lines: InfluenceLines | LaneInfluenceLines, path) -> None:
    """Write the lines as CSV: column ``position`` (m), then one per gauge (SI per N);
    with a known ``scale``, a first row ``scale,<one per gauge>`` records it. Lines per lane
    get a first column ``lane``."""
    if isinstance(lines, LaneInfluenceLines):
        _write_lane_lines(lines, path)
        return
    labelled = [] if lines.scale is None else [("scale", lines.scale)]
    write_numeric_csv(path, ["position", *lines.names],
                      np.column_stack([lines.positions, lines.values]), labelled)


def _write_lane_lines(lines: LaneInfluenceLines, path) -> None:
    for lane in lines.lanes:
        if "," in lane or "\n" in lane or lane.strip() != lane or lane in ("", "scale"):
            raise ScenarioError(f"influence lines: lane name {lane!r} cannot be written to a "
                                "CSV cell (no commas, line breaks, outer spaces; not 'scale')")
    with atomic_output(path) as handle:
        handle.write(",".join(["lane", "position", *lines.names]) + "\n")
        if lines.scale is not None:
            handle.write(",".join(["scale", "", *(repr(float(v)) for v in lines.scale)])
                         + "\n")
        for lane, line in zip(lines.lanes, lines.lines, strict=True):
            rows = format_rows(np.column_stack([line.positions, line.values]))
            handle.write("".join(f"{lane},{row}\n" for row in rows))


def read_influence_lines(path, quantity: str = "bending_moment"):
    """Read lines written by :func:`write_influence_lines` (``quantity``: what the gauges measure).

    Returns InfluenceLines, or LaneInfluenceLines for a file with a ``lane`` column.

    Raises
    ------
    ScenarioError
        The file cannot be read, its first column is not ``position`` (or ``lane``), or a
        cell is empty or not a number (naming the file, line and column).
    """
    path = Path(path)
    try:
        header = read_header(path)
        if header[0] == "lane":
            return _read_lane_lines(path, header, quantity)
        if header[0] != "position" or len(header) < 2:
            raise RecordError(f"'{path}': expected the header position,<gauge names>")
        table = read_table(path, len(header))
    except RecordError as error:
        raise ScenarioError(f"influence lines: {error}") from None
    scale = None
    if table.cell(0, 0) == "scale":  # the gauges' scales the lines were measured with
        scale = table.body[0, 1:]
        if not np.all(np.isfinite(scale)):
            raise ScenarioError(f"influence lines: '{path}' line {table.lines[0]}: the "
                                "scale row needs a number for every gauge")
        if table.body.shape[0] < 2:
            raise ScenarioError(f"influence lines: '{path}' has a scale row but no lines")
        table = Table(table.body[1:], table.lines[1:], table.text[1:])
    bad = first_bad_cell(table, np.ones(table.body.shape, dtype=bool), empty_allowed=False)
    if bad is not None:
        row, column, text = bad
        raise ScenarioError(f"influence lines: '{path}' line {table.lines[row]}, column "
                            f"{header[column]!r}: {describe_cell(text)}")
    try:
        return InfluenceLines(table.body[:, 0], table.body[:, 1:], tuple(header[1:]), quantity,
                              scale)
    except ScenarioError as error:
        raise ScenarioError(f"{error} (in '{path}')") from None


def _read_lane_lines(path: Path, header, quantity: str) -> LaneInfluenceLines:
    """Lines per lane (a ``lane,position,<gauges>`` file)."""
    try:
        if len(header) < 3 or header[1] != "position":
            raise RecordError(f"'{path}': expected the header lane,position,<gauge names>")
        table = read_table(path, len(header))
    except RecordError as error:
        raise ScenarioError(f"influence lines: {error}") from None
    scale = None
    rows = np.arange(table.body.shape[0])
    if table.cell(0, 0) == "scale":
        scale = table.body[0, 2:]
        if not np.all(np.isfinite(scale)):
            raise ScenarioError(f"influence lines: '{path}' line {table.lines[0]}: the "
                                "scale row needs a number for every gauge")
        rows = rows[1:]
    if rows.size == 0:
        raise ScenarioError(f"influence lines: '{path}' has no lines")
    numbers = np.zeros(table.body.shape, dtype=bool)
    numbers[rows, 1:] = True
    bad = first_bad_cell(table, numbers, empty_allowed=False)
    if bad is not None:
        row, column, text = bad
        raise ScenarioError(f"influence lines: '{path}' line {table.lines[row]}, column "
                            f"{header[column]!r}: {describe_cell(text)}")
    names = [table.cell(r, 0) for r in rows]
    lanes, lines = [], []
    for lane in dict.fromkeys(names):
        mine = rows[[n == lane for n in names]]
        if lane == "" or np.any(np.diff(mine) != 1):
            raise ScenarioError(f"influence lines: '{path}' line {table.lines[mine[0]]}: "
                                + ("a row without its lane" if lane == "" else
                                   f"the rows of lane {lane!r} must be together"))
        try:
            lines.append(InfluenceLines(table.body[mine, 1], table.body[mine, 2:],
                                        tuple(header[2:]), quantity, scale))
        except ScenarioError as error:
            raise ScenarioError(f"{error} (lane {lane!r} in '{path}')") from None
        lanes.append(lane)
    return LaneInfluenceLines(tuple(lanes), tuple(lines))
