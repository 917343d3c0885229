"""Influence lines measured from calibration crossings of trucks of known axle weights.

Bridge weigh-in-motion derives each gauge's influence line from the bridge itself rather than
from a model (OBrien, Quilligan and Karoumi, "Calculating an influence line from direct
measurements", Proc. ICE Bridge Engineering 159, 2006; the matrix form of Moses' algorithm).
A crossing of a truck with static axle weights W_a records, at every gauge,

    r(t_j) = sum_a W_a I(x_a(t_j)),    x_a(t) = v (t - entry_time) - offset_a
                                        (right to left: L - v (t - entry_time) + offset_a),

with I the gauge's response to a unit force at x (its influence line). On a grid of positions
p_0 < ... < p_{M-1} (uniform spacing h, with nodes on both end supports) I is taken piecewise
linear between its node values, so every sample is a linear equation in the M node values and
all samples of all runs form one least-squares problem ``A I = r`` per gauge (the rows of A are
the weights of the axles spread onto their two neighbouring nodes). It is solved with Tikhonov
regularisation on the second differences D of the node values,

    min ||A I - r||^2 + lambda s ||D I||^2,      s = trace(A^T A) / trace(D^T D),

lambda (dimensionless through s) chosen per gauge by generalised cross-validation or the corner
of the L-curve (its point nearest the origin, both log axes scaled to [0, 1]), from one
generalised symmetric eigendecomposition of (A^T A, A^T A + s D^T D) shared by every gauge
and every trial lambda.

Before and beyond the bridge. A load not yet on the deck does not load it, so an axle on its
approach contributes nothing (the record of a bridge at rest before the truck). The grid runs
from the left support to ``L + margin`` (by default margin = the longest vehicle of the runs, so
that the whole crossing is covered: the first axle is that far beyond the bridge when the last
one leaves it), and from ``-margin`` when runs travel right to left (their first axle leaves
over the left support); only samples with an axle on the bridge are used, and each axle only
once it has passed the support it enters over, so runs of both directions share one line.
``beyond_supports="free"`` (the default) fits the node values on the supports and beyond the
exit support too: a measured line
then keeps what the crossings show - the free vibration a fast truck leaves behind, an approach
slab, a flexible support, a small error in the entry time - and at the speed of the
calibration runs it reproduces their records, dynamics included (for constant loads the
response of a bridge starting at rest is exactly ``sum_a W_a u(x_a)`` with u the response to
one load, a function of its position at a given speed). ``"zero"`` imposes the physics of
rigid end supports and a quasi-static crossing instead: I = 0 on both end supports and beyond
(better conditioned; the line of a slow calibration, the same at any speed).

A calibration file (the format of the ``calibrate`` and ``influence-lines`` commands, read by
:func:`movingforce.field.calibration.load_calibration`)::

    [calibration]
    site = "site.toml"                    # bridge and sensors (paths relative to this file)
    [[calibration.runs]]
    scenario = "run1.toml"                # the vehicle layout: speed, axle_offsets, entry_time,
                                          # direction
    record = "run1.csv"
    axle_weights = [90252.0, 90252.0]     # static weights, N, one per axle
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import MovingForceError, RecordError
from ..model.bridge import DERIVATIVE_ORDER
from ..model.influence_lines import InfluenceLines, LaneInfluenceLines, entered

#: Default grid spacing as a fraction of the bridge length.
SPACING_FRACTION = 1 / 200
#: Largest number of grid positions (the eigendecomposition grows as its cube).
MAX_POSITIONS = 4000
#: Range of the dimensionless regularisation parameter searched (log10).
LAMBDA_RANGE = (-10.0, 4.0)
PARAMETER_CHOICES = ("gcv", "lcurve")
BEYOND_SUPPORTS = ("free", "zero")


@dataclass(frozen=True, eq=False)
class InfluenceLineFit:
    """Influence lines measured by :func:`measure_influence_lines`, and how well they fit.

    Attributes
    ----------
    influence_lines : InfluenceLines
    regularisation : (l,) the dimensionless lambda chosen for each gauge.
    residuals : (l,) relative RMS misfit ||A I - r|| / ||r|| of each gauge over all runs.
    parameter_choice : "gcv", "lcurve" or "fixed".
    samples : number of samples used (all runs).
    """

    influence_lines: InfluenceLines
    regularisation: np.ndarray
    residuals: np.ndarray
    parameter_choice: str
    samples: int

    def summary(self) -> dict:
        """A JSON-ready summary: lambda and residual per gauge."""
        names = self.influence_lines.names
        return {"parameter_choice": self.parameter_choice, "samples": self.samples,
                "positions": int(self.influence_lines.positions.size),
                "regularisation": dict(zip(names, map(float, self.regularisation), strict=True)),
                "residuals": dict(zip(names, map(float, self.residuals), strict=True))}


def _grid(length: float, spacing: float, margin: float, before: float = 0.0) -> np.ndarray:
    """Uniform grid from ``before`` m before the left support to ``margin`` m beyond the right
    one, with nodes on both end supports."""
    intervals = max(1, math.ceil(length / spacing - 1e-9))
    h = length / intervals
    extra = math.ceil(margin / h - 1e-9) if margin > 0 else 0
    ahead = math.ceil(before / h - 1e-9) if before > 0 else 0
    count = intervals + 1 + extra + ahead
    if count > MAX_POSITIONS:
        raise MovingForceError(f"influence lines: {count} grid positions (spacing {h:.3g} m, "
                               f"margin {margin:.3g} m) are more than {MAX_POSITIONS}; give a "
                               "larger spacing")
    return h * np.arange(-ahead, intervals + extra + 1)


def spread_onto_grid(positions: np.ndarray, axle_positions: np.ndarray,
                     weights: np.ndarray) -> np.ndarray:
    """(N, M) design matrix: every sample's axle weights shared between the two grid nodes
    around each axle (linear interpolation), nothing for an axle off the grid.

    Parameters
    ----------
    positions : (M,) uniform grid, m.
    axle_positions : (N, k) axle positions, m (NaN: an axle that loads nothing).
    weights : (k,) axle weights, N (1 for unit columns).
    """
    h = positions[1] - positions[0]
    steps, axles = axle_positions.shape
    design = np.zeros((steps, positions.size))
    s = (axle_positions - positions[0]) / h
    inside = (s >= 0) & (s <= positions.size - 1)
    index = np.clip(np.floor(np.where(inside, s, 0.0)).astype(np.int64), 0, positions.size - 2)
    fraction = s - index
    rows = np.broadcast_to(np.arange(steps)[:, None], s.shape)
    w = np.broadcast_to(np.asarray(weights, dtype=float), s.shape)
    np.add.at(design, (rows[inside], index[inside]), (w * (1 - fraction))[inside])
    np.add.at(design, (rows[inside], index[inside] + 1), (w * fraction)[inside])
    return design


def _second_differences(count: int) -> np.ndarray:
    d = np.zeros((count - 2, count))
    rows = np.arange(count - 2)
    d[rows, rows], d[rows, rows + 1], d[rows, rows + 2] = 1.0, -2.0, 1.0
    return d


def _check_runs(runs) -> tuple:
    """The runs as (scenario, record, weights) with the gauges of the first; errors name the
    run (from 1)."""
    from ..model.measure import check_record

    if not isinstance(runs, list | tuple) or not runs:
        raise MovingForceError("influence lines: give at least one calibration run "
                               "(scenario, record, axle_weights)")
    checked = []
    names = None
    for i, run in enumerate(runs, start=1):
        try:
            scenario, record, weights = run
        except (TypeError, ValueError):
            raise MovingForceError(f"calibration run {i}: expected (scenario, record, "
                                   "axle_weights)") from None
        if names is None:
            names, quantity = scenario.sensors.names, scenario.sensors.quantity
            length = scenario.bridge.span
            if any(DERIVATIVE_ORDER[q] != 0 for q in scenario.sensors.quantities):
                raise MovingForceError("influence lines: every gauge must measure a static "
                                       "quantity (displacement, bending_moment, strain), not "
                                       "a velocity or acceleration")
        elif tuple(scenario.sensors.names) != tuple(names):
            raise MovingForceError(f"calibration run {i}: its gauges {list(scenario.sensors.names)}"
                                   f" are not those of run 1 {list(names)}")
        elif scenario.sensors.quantity != quantity:
            raise MovingForceError(f"calibration run {i}: its gauges measure "
                                   f"{scenario.sensors.quantity}, those of run 1 {quantity}")
        elif abs(scenario.bridge.span - length) > 1e-9 * length:
            raise MovingForceError(f"calibration run {i}: its bridge is "
                                   f"{scenario.bridge.span:g} m long, that of run 1 {length:g} m")
        try:
            weights = np.asarray(weights, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise MovingForceError(f"calibration run {i}: axle_weights must be numbers "
                                   "(N)") from None
        if weights.size != scenario.axles:
            raise MovingForceError(f"calibration run {i}: axle_weights has {weights.size} "
                                   f"values for the {scenario.axles} axles of its vehicle")
        if not np.all(np.isfinite(weights)) or np.any(weights <= 0):
            raise MovingForceError(f"calibration run {i}: axle_weights must be positive "
                                   "finite forces (N)")
        try:
            check_record(scenario, record)
        except RecordError as error:
            raise RecordError(f"calibration run {i}: {error}") from None
        checked.append((scenario, record, weights))
    return checked, tuple(names), quantity, length


@dataclass(frozen=True, eq=False)
class LaneInfluenceLineFit:
    """Influence lines measured per lane of a deck (:func:`measure_influence_lines` on runs
    in lanes): one :class:`InfluenceLineFit` per lane.

    Attributes
    ----------
    influence_lines : LaneInfluenceLines
    fits : dict lane -> InfluenceLineFit, the lane's runs alone.
    parameter_choice : as InfluenceLineFit's.
    """

    influence_lines: LaneInfluenceLines
    fits: dict
    parameter_choice: str

    @property
    def regularisation(self) -> np.ndarray:
        """(lanes * l,) lambda per (lane, gauge), lane by lane."""
        return np.concatenate([fit.regularisation for fit in self.fits.values()])

    @property
    def residuals(self) -> np.ndarray:
        """(lanes * l,) relative misfit per (lane, gauge), lane by lane."""
        return np.concatenate([fit.residuals for fit in self.fits.values()])

    @property
    def samples(self) -> int:
        return sum(fit.samples for fit in self.fits.values())

    def summary(self) -> dict:
        """A JSON-ready summary: per lane, lambda and residual per gauge."""
        return {"parameter_choice": self.parameter_choice, "samples": self.samples,
                "lanes": {lane: fit.summary() for lane, fit in self.fits.items()}}


def run_lane(scenario, index: int) -> str | None:
    """The lane a calibration run drove (None: not on a deck with lanes); ``index`` (from 1)
    names the run.

    Raises
    ------
    MovingForceError
        A run on a deck with more than one vehicle (a lane's lines are fitted from runs of
        one vehicle each).
    """
    lanes = [v.lane for v in scenario.vehicles]
    if all(lane is None for lane in lanes):
        return None
    if len(lanes) != 1:
        raise MovingForceError(f"calibration run {index}: influence lines per lane are fitted "
                               "from runs of one vehicle each (this run has "
                               f"{len(lanes)} vehicles)")
    return lanes[0]


def measure_influence_lines(runs, *, spacing: float | None = None, margin: float | None = None,
                            beyond_supports: str = "free", parameter_choice: str = "gcv",
                            regularisation: float | None = None):
    """Influence lines of every gauge from calibration crossings (regularised least squares).

    Parameters
    ----------
    runs : sequence of (Scenario, Record, axle_weights)
        Each a crossing: the scenario gives the bridge, the gauges and the vehicle layout(s)
        (speed, axle_offsets, entry_time; the vehicle model is not used), the record its
        responses, ``axle_weights`` the static weight of every axle of the scenario, N. Every
        run has the same gauges.
    spacing : float, optional
        Grid spacing, m (default: bridge length / 200). The grid has nodes on both ends.
    margin : float, optional
        Extent of the grid beyond the exit support, m (default: the longest vehicle of the
        runs, first to last axle: how far the first axle travels beyond the bridge while the
        last one is still on it): beyond the right support for runs left to right, beyond the
        left one (x < 0) too when runs travel right to left. An axle on its approach loads
        nothing.
    beyond_supports : {"free", "zero"}
        Fit the lines on the end supports and beyond the exit support too, or hold them at
        zero there (rigid end supports, quasi-static crossings); see the module docstring.
    parameter_choice : {"gcv", "lcurve"}
        How lambda is chosen for each gauge (ignored when ``regularisation`` is given).
    regularisation : float, optional
        A fixed dimensionless lambda (>= 0) instead of a choice from the data.

    Returns
    -------
    InfluenceLineFit
        The lines on the grid, and per gauge the lambda used and the relative RMS misfit. On a
        deck (runs whose vehicle drives a lane, one vehicle per run) a LaneInfluenceLineFit:
        every lane's lines fitted from that lane's runs alone (the same settings; the default
        margin the longest vehicle of all runs), so that a vehicle is weighed with its lane's.

    Raises
    ------
    MovingForceError
        No runs, runs with other gauges or bridges, ``axle_weights`` of the wrong length or
        not positive, bad settings, or no sample with an axle on the grid; RecordError when a
        record does not match its scenario.
    """
    if isinstance(runs, list | tuple) and runs:
        lanes = [run_lane(run[0], i) if isinstance(run, tuple | list) and len(run) == 3
                 else None for i, run in enumerate(runs, start=1)]
        if any(lane is not None for lane in lanes):
            return _measure_per_lane(runs, lanes, spacing=spacing, margin=margin,
                                     beyond_supports=beyond_supports,
                                     parameter_choice=parameter_choice,
                                     regularisation=regularisation)
    return _measure(runs, spacing=spacing, margin=margin, beyond_supports=beyond_supports,
                    parameter_choice=parameter_choice, regularisation=regularisation)


def _measure_per_lane(runs, lanes, *, margin, **options) -> LaneInfluenceLineFit:
    """One fit per lane from that lane's runs."""
    _check_runs(runs)  # the same gauges and bridge in every run, errors naming the run
    if margin is None:
        margin = max(v.layout.length for scenario, _, _ in runs for v in scenario.vehicles)
    fits = {}
    for lane in dict.fromkeys(lanes):
        mine = [run for run, other in zip(runs, lanes, strict=True) if other == lane]
        fits[lane] = _measure(mine, margin=margin, **options)
    lines = LaneInfluenceLines(tuple(fits), tuple(f.influence_lines for f in fits.values()))
    return LaneInfluenceLineFit(lines, fits, next(iter(fits.values())).parameter_choice)


def _measure(runs, *, spacing: float | None = None, margin: float | None = None,
             beyond_supports: str = "free", parameter_choice: str = "gcv",
             regularisation: float | None = None) -> InfluenceLineFit:
    """:func:`measure_influence_lines` of runs on one line (no lanes)."""
    if beyond_supports not in BEYOND_SUPPORTS:
        raise MovingForceError(f"influence lines: beyond_supports must be one of "
                               f"{', '.join(BEYOND_SUPPORTS)}, got {beyond_supports!r}")
    if parameter_choice not in PARAMETER_CHOICES:
        raise MovingForceError(f"influence lines: parameter_choice must be one of "
                               f"{', '.join(PARAMETER_CHOICES)}, got {parameter_choice!r}")
    if regularisation is not None and not (math.isfinite(regularisation)
                                           and regularisation >= 0):
        raise MovingForceError(f"influence lines: regularisation must be a number >= 0, got "
                               f"{regularisation!r}")
    checked, names, quantity, length = _check_runs(runs)
    for scenario, _, _ in checked:
        scenario.require_kinematics("measuring influence lines")
    spacing = length * SPACING_FRACTION if spacing is None else spacing
    if margin is None:  # the front axle's travel beyond the bridge while the last is on
        margin = max(max(v.layout.length for v in scenario.vehicles)
                     for scenario, _, _ in checked)
    if not (math.isfinite(spacing) and spacing > 0):
        raise MovingForceError(f"influence lines: spacing must be a positive length (m), got "
                               f"{spacing!r}")
    if not (math.isfinite(margin) and margin >= 0):
        raise MovingForceError(f"influence lines: margin must be a length >= 0 (m), got "
                               f"{margin!r}")
    leftward = any(v.layout.leftward for scenario, _, _ in checked for v in scenario.vehicles)
    grid = _grid(length, spacing, margin, margin if leftward else 0.0)
    designs, targets = [], []
    for scenario, record, weights in checked:
        time = np.asarray(record.time, dtype=float)
        x = np.concatenate([v.layout.axle_positions(time) for v in scenario.vehicles], axis=1)
        rows = ((x >= 0) & (x <= length)).any(axis=1)
        if leftward:  # an axle on its approach (beyond its entry support) loads nothing
            x = np.where(entered([v.layout for v in scenario.vehicles], time), x, np.nan)
        designs.append(spread_onto_grid(grid, x[rows], weights))
        targets.append(np.asarray(record.values, dtype=float)[rows])
    design, target = np.concatenate(designs), np.concatenate(targets)
    if design.shape[0] == 0:
        raise MovingForceError("influence lines: no sample of any run has an axle on the "
                               "bridge; check speed, entry_time, axle_offsets and direction")
    h = grid[1] - grid[0]
    free = (np.ones(grid.size, dtype=bool) if beyond_supports == "free"
            else (grid > 0.5 * h) & (grid < length - 0.5 * h))
    penalty = _second_differences(grid.size)[:, free]
    lambdas, solution = _regularised_solution(design[:, free], penalty, target,
                                              parameter_choice, regularisation)
    values = np.zeros((grid.size, target.shape[1]))
    values[free] = solution
    misfit = np.linalg.norm(design @ values - target, axis=0)
    norm = np.linalg.norm(target, axis=0)
    residuals = misfit / np.where(norm > 0, norm, np.nan)
    scales = {np.broadcast_to(np.asarray(scenario.sensors.scale, dtype=float),
                              (len(names),)).tobytes() for scenario, _, _ in checked}
    if len(scales) > 1:
        raise MovingForceError("influence lines: the calibration runs read their gauges with "
                               "different sensors.scale; measure lines from one site")
    scale = np.broadcast_to(np.asarray(checked[0][0].sensors.scale, dtype=float), (len(names),))
    lines = InfluenceLines(grid, values, names, quantity, tuple(scale))
    return InfluenceLineFit(lines, lambdas, residuals,
                            "fixed" if regularisation is not None else parameter_choice,
                            int(design.shape[0]))


def _regularised_solution(design, penalty, target, choice, fixed):
    """Per column of ``target``: lambda and min ||A x - r||^2 + lambda s ||D x||^2."""
    from scipy import linalg
    normal = design.T @ design
    roughness = penalty.T @ penalty
    scale = np.trace(normal) / np.trace(roughness)
    combined = normal + scale * roughness
    combined += 1e-13 * np.trace(combined) / combined.shape[0] * np.eye(combined.shape[0])
    try:  # V^T (A^T A) V = diag(theta), V^T (A^T A + s D^T D) V = I
        theta, basis = linalg.eigh(normal, combined)
    except linalg.LinAlgError:
        raise MovingForceError("influence lines: the calibration runs do not determine the "
                               "lines (give more runs or a larger spacing)") from None
    theta = np.clip(theta, 0.0, 1.0)
    projected = basis.T @ (design.T @ target)  # (M, l)
    total = np.einsum("nl,nl->l", target, target)
    rows = design.shape[0]
    chosen = np.empty(target.shape[1])
    for g in range(target.shape[1]):
        b2 = projected[:, g] ** 2

        def parts(log_lambda, b2=b2, g=g):
            lam = 10.0 ** log_lambda
            d = theta + lam * (1 - theta)
            residual = max(total[g] - 2 * np.sum(b2 / d) + np.sum(theta * b2 / d**2), 0.0)
            return residual, np.sum((1 - theta) * b2 / d**2), np.sum(theta / d)

        if fixed is not None:
            chosen[g] = fixed
            continue
        logs = np.linspace(*LAMBDA_RANGE, 57)
        if choice == "gcv":
            def gcv(log_lambda, parts=parts):
                residual, _, trace = parts(log_lambda)
                return rows * residual / max(rows - trace, 1e-12) ** 2

            scores = np.array([gcv(v) for v in logs])
            best = int(np.argmin(scores))
            low, high = logs[max(best - 1, 0)], logs[min(best + 1, logs.size - 1)]
            from scipy.optimize import minimize_scalar  # 0.3 s to import: only where it runs

            found = minimize_scalar(gcv, bounds=(low, high), method="bounded")
            chosen[g] = 10.0 ** (found.x if found.fun <= scores[best] else logs[best])
        else:
            chosen[g] = 10.0 ** _lcurve_corner(logs, parts)
    d = theta[:, None] + chosen[None, :] * (1 - theta[:, None])
    if np.any(d < 1e-14):  # only with lambda = 0 given: a line the runs leave undetermined
        raise MovingForceError("influence lines: the calibration runs do not determine the "
                               "lines without regularisation (give regularisation > 0)")
    return chosen, basis @ (projected / d)


def _lcurve_corner(logs, parts) -> float:
    """log10 lambda at the corner of the L-curve (log residual, log roughness): its point
    nearest the origin once both axes are scaled to [0, 1] over the searched range (the
    minimum-distance corner of Belge, Kilmer and Miller 2002; free of the 0 / 0 curvature of
    the curve's flat ends)."""
    points = np.array([parts(v)[:2] for v in logs])
    tiny = np.finfo(float).tiny
    rho, eta = np.log(np.maximum(points[:, 0], tiny)), np.log(np.maximum(points[:, 1], tiny))
    scaled = [(v - v.min()) / (np.ptp(v) if np.ptp(v) > 0 else 1.0) for v in (rho, eta)]
    return float(logs[np.argmin(np.hypot(*scaled))])


# --- calibration files ------------------------------------------------------------------------


def plot_influence_lines(lines: InfluenceLines, path, reference: InfluenceLines | None = None,
                         title: str | None = None) -> None:
    """Write a PNG figure of influence lines against load position.

    Parameters
    ----------
    lines : InfluenceLines
        Drawn per kN of load (kN m/kN for moments, mm/kN for deflections).
    path : str or Path
        PNG file, written atomically.
    reference : InfluenceLines, optional
        Dashed overlay with the same gauges (the closed form, a model's lines).
    title : str, optional
    """
    from ..formats.figures import save_figure

    save_figure(influence_line_figure(lines, reference, title), path)


def influence_line_figure(lines: InfluenceLines, reference: InfluenceLines | None = None,
                          title: str | None = None):
    """The matplotlib figure :func:`plot_influence_lines` writes (for reports that embed it)."""
    from ..formats.figures import UNITS, plt

    label, unit, scale = UNITS.get(lines.quantity, (lines.quantity, "SI", 1.0))
    per = f"{unit}/kN" if lines.quantity in UNITS else "per kN"
    figure, ax = plt.subplots(figsize=(8, 4.5))
    lanes = getattr(lines, "lanes", (None,))
    for lane, one in zip(lanes, getattr(lines, "lines", (lines,)), strict=True):
        style = "-" if lane is None or lane == lanes[0] else ("--", ":", "-.")[
            (lanes.index(lane) - 1) % 3]
        for g, name in enumerate(one.names):
            label = name if lane is None else f"lane {lane}, {name}"
            line, = ax.plot(one.positions, 1e3 * scale * one.values[:, g], style, label=label)
            if reference is not None:
                other = reference if lane is None else reference.of_lane(lane)
                ax.plot(other.positions, 1e3 * scale * other.select([name]).values[:, 0],
                        "--", color=line.get_color(), linewidth=0.8)
    ax.axvline(0.0, color="0.6", linewidth=0.6)
    ax.set_xlabel("load position x (m from the left support)")
    ax.set_ylabel(f"{label} influence ({per})")
    ax.set_title(title or "measured influence lines" + (" (dashed: reference)"
                                                        if reference is not None else ""))
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    return figure
