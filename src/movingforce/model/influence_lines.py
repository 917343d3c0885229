"""Influence lines: a gauge's response to a unit force as a function of the force's position.

Measured from calibration crossings (:mod:`movingforce.field.influence_lines`), read and
written as CSV (:mod:`movingforce.formats.influence_line_files`), used by the
``influence_line`` identification method and by the sensor checks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError
from .bridge import DERIVATIVE_ORDER


@dataclass(frozen=True, eq=False)
class InfluenceLines:
    """Influence lines of a set of gauges on a common grid of load positions.

    Parameters
    ----------
    positions : (M,) array_like
        Load positions, m from the left support, strictly increasing (M >= 2).
    values : (M, l) array_like
        Response of each gauge to a unit downward force at each position, SI units of
        ``quantity`` per N (N m/N for moments, m/N for deflections, 1/N for strains). Between
        positions the lines are linear; beyond the first and last position they are zero.
    names : sequence of str
        Gauge names, one per column (the record's column names).
    quantity : str
        What the gauges measure (``sensors.quantity``: "bending_moment", "displacement",
        "strain" or "mixed"); influence lines are static, so never a velocity or acceleration.
    scale : sequence of float, optional
        The ``sensors.scale`` of every gauge (SI units per raw unit, calibrated gauge factors
        included) of the records the lines were measured from: lines in SI units weigh a
        record right only when it is read with the same scales. None: not recorded.

    Raises
    ------
    ScenarioError
        Shapes that do not agree, positions not increasing, values not finite, repeated
        names, or a quantity with no static response.
    """

    positions: np.ndarray
    values: np.ndarray
    names: tuple[str, ...]
    quantity: str = "bending_moment"
    scale: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        try:
            positions = np.asarray(self.positions, dtype=float)
            values = np.asarray(self.values, dtype=float)
        except (TypeError, ValueError):
            raise ScenarioError("influence lines: positions and values must be numbers") from None
        if isinstance(self.names, str):
            raise ScenarioError("influence lines: names must be a sequence of gauge names")
        names = tuple(str(n) for n in self.names)
        if values.ndim == 1 and len(names) == 1:
            values = values[:, None]
        if positions.ndim != 1 or positions.size < 2:
            raise ScenarioError("influence lines: need at least two positions (m)")
        if values.shape != (positions.size, len(names)):
            raise ScenarioError(f"influence lines: values have shape {values.shape}, expected "
                                f"({positions.size}, {len(names)}): one row per position, "
                                "one column per gauge")
        if not np.all(np.isfinite(positions)) or np.any(np.diff(positions) <= 0):
            raise ScenarioError("influence lines: positions must be finite and strictly "
                                "increasing (m)")
        if not np.all(np.isfinite(values)):
            raise ScenarioError("influence lines: values must be finite numbers")
        if len(set(names)) != len(names):
            raise ScenarioError("influence lines: gauge names must be unique")
        if self.quantity != "mixed" and DERIVATIVE_ORDER.get(self.quantity) != 0:
            raise ScenarioError(f"influence lines: quantity {self.quantity!r} has no static "
                                "response (use displacement, bending_moment or strain)")
        if self.scale is not None:
            scale = np.broadcast_to(np.asarray(self.scale, dtype=float), (len(names),))
            if not np.all(np.isfinite(scale)) or np.any(scale == 0):
                raise ScenarioError("influence lines: scale must be finite non-zero numbers, "
                                    "one per gauge")
            object.__setattr__(self, "scale", tuple(float(v) for v in scale))
        object.__setattr__(self, "positions", positions)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "names", names)

    @property
    def count(self) -> int:
        """Number of gauges."""
        return len(self.names)

    def at(self, x) -> np.ndarray:
        """Influence ordinates at load positions ``x`` (m): shape ``x.shape + (l,)``, per N.

        Linear between grid positions, zero outside the grid.
        """
        x = np.asarray(x, dtype=float)
        p = self.positions
        flat = x.reshape(-1)
        index = np.clip(np.searchsorted(p, flat, side="right") - 1, 0, p.size - 2)
        fraction = (flat - p[index]) / (p[index + 1] - p[index])
        out = ((1 - fraction)[:, None] * self.values[index]
               + fraction[:, None] * self.values[index + 1])
        out[(flat < p[0]) | (flat > p[-1])] = 0.0
        return out.reshape(x.shape + (self.count,))

    def select(self, names) -> InfluenceLines:
        """The lines of the gauges ``names``, in that order.

        Raises
        ------
        ScenarioError
            A gauge has no influence line here (naming it and the gauges that have one).
        """
        missing = [n for n in names if n not in self.names]
        if missing:
            raise ScenarioError(f"influence lines: no line for gauge {missing[0]!r} (they "
                                f"cover {', '.join(self.names)})")
        columns = [self.names.index(n) for n in names]
        scale = None if self.scale is None else tuple(self.scale[c] for c in columns)
        return InfluenceLines(self.positions, self.values[:, columns], tuple(names),
                              self.quantity, scale)

    def check_scale(self, names, scale) -> None:
        """Refuse gauges ``names`` read with ``scale`` (one or one per gauge, SI per raw unit)
        other than the lines were measured with (a relative difference above 1e-9).

        Raises
        ------
        ScenarioError
            Naming the gauge and both scales.
        """
        if self.scale is None:
            return
        given = np.broadcast_to(np.asarray(scale, dtype=float), (len(names),))
        for name, value in zip(names, given, strict=True):
            measured = self.scale[self.names.index(name)]
            if abs(value - measured) > 1e-9 * abs(measured):
                raise ScenarioError(
                    f"influence lines: gauge {name!r} is read with sensors.scale = {value:.6g} "
                    f"but its line was measured with scale = {measured:.6g}: weigh with the "
                    "site the lines were measured with, or measure them again with this one")


@dataclass(frozen=True, eq=False)
class LaneInfluenceLines:
    """Influence lines of the same gauges measured in every lane of a deck: one
    :class:`InfluenceLines` per lane (``lanes[i]`` the lane of ``lines[i]``), all of the same
    gauges, quantity and scales. An axle's response at a gauge is its own lane's line.

    Raises
    ------
    ScenarioError
        No lanes, a lane twice, or lanes whose lines have other gauges, quantity or scales.
    """

    lanes: tuple[str, ...]
    lines: tuple[InfluenceLines, ...]

    def __post_init__(self) -> None:
        lanes = tuple(str(v) for v in self.lanes)
        lines = tuple(self.lines)
        if not lanes or len(lanes) != len(lines):
            raise ScenarioError("influence lines: give one set of lines per lane")
        if len(set(lanes)) != len(lanes):
            raise ScenarioError("influence lines: a lane appears twice")
        first = lines[0]
        for lane, line in zip(lanes, lines, strict=True):
            if line.names != first.names or line.quantity != first.quantity \
                    or line.scale != first.scale:
                raise ScenarioError(f"influence lines: lane {lane!r} has other gauges, quantity "
                                    f"or scales than lane {lanes[0]!r}")
        object.__setattr__(self, "lanes", lanes)
        object.__setattr__(self, "lines", lines)

    @property
    def names(self) -> tuple[str, ...]:
        """Gauge names (every lane's)."""
        return self.lines[0].names

    @property
    def quantity(self) -> str:
        return self.lines[0].quantity

    @property
    def scale(self) -> tuple[float, ...] | None:
        return self.lines[0].scale

    @property
    def count(self) -> int:
        """Number of gauges."""
        return self.lines[0].count

    def of_lane(self, lane: str) -> InfluenceLines:
        """The lines of ``lane``.

        Raises
        ------
        ScenarioError
            No lines were measured in that lane (naming the lanes that have some).
        """
        if lane not in self.lanes:
            raise ScenarioError(f"influence lines: none measured in lane {lane!r} (they cover "
                                f"lanes {', '.join(self.lanes)})")
        return self.lines[self.lanes.index(lane)]

    def select(self, names) -> LaneInfluenceLines:
        """Every lane's lines of the gauges ``names``, in that order."""
        return LaneInfluenceLines(self.lanes, tuple(line.select(names) for line in self.lines))

    def check_scale(self, names, scale) -> None:
        """As :meth:`InfluenceLines.check_scale` (the lanes share their scales)."""
        self.lines[0].check_scale(names, scale)


def entered(layouts, time) -> np.ndarray:
    """(N, k) True where an axle has passed the support its vehicle enters over (it is on the
    bridge or has left it), for the vehicles' axle layouts at the record times (s)."""
    return np.concatenate([layout.travelled(time) >= 0 for layout in layouts], axis=1)
