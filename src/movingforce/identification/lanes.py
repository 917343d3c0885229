"""A vehicle's lane and transverse position on a deck, from the transverse distribution of the
response.

Gauges on several girders see a wheel on their girder far more than one two girders away, so
the share of the response each girder takes says where the vehicle drove. For each candidate
lane (those running the vehicle's direction) the vehicle's constant axle loads are fitted with
its wheel lines moved across the lane, together with a baseline per gauge (its zero and drift:
what conditioning leaves of them differs from girder to girder, which a load shifted across
would explain too), and the transverse offset that best explains the record (least squares
over all gauges and samples) is kept; the lane with the smallest misfit is the vehicle's.
The offset's spread adds in quadrature two parts: the statistical one, read from the
curvature of the misfit at its minimum with the loads and baselines fitted at every offset
(so the Schur complement of the offset's information, those linear parameters and the other
vehicles' offsets on the span its nuisance: a Gauss-Newton standard error with the residual
variance of the fit, its samples counted by the residuals' correlation time and its gauges
by the residuals' independent patterns across them, :func:`independent_channels`), and the
model's, the shift of the offset when the slab's rigidities (what shares a wheel's
load among the girders) are :data:`SLAB_UNCERTAINTY` softer or stiffer, every vehicle on the
span refitted with it. The residuals are mostly the model's slow error, so the first alone
would cover the noise and not the deck.

The same distribution splits each axle between its wheels (:func:`wheel_loads`): constant
loads on every wheel line fitted to the record, each axle's left share applied to its
identified weight.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import IdentificationError, ScenarioError
from ..model.deck import vehicle_path
from ..model.measure import Record
from ..model.operator import make_operator
from .methods.smoother import correlation_time
from .signal_conditioning import polynomial_columns

#: Largest transverse offset searched either side of a lane centre, m (about half a lane).
OFFSET_SEARCH = 1.5

#: Tolerance of the offset search, m.
OFFSET_TOLERANCE = 0.05

#: Relative uncertainty of the slab's flexural and torsional rigidities (a calibrated deck's
#: typical one): the offset's shift with the slab that much softer or stiffer is the model's
#: part of the offset's standard error.
SLAB_UNCERTAINTY = 0.10

#: Largest standard error of an axle's left share (of its weight) for the split to count as
#: determined by the gauges.
SHARE_SPREAD = 0.05


@dataclass(frozen=True)
class LaneFit:
    """What :func:`find_lane` found for one vehicle.

    lane : the lane's name; transverse_offset, offset_std : m from its centre, and the
    offset's standard error; misfits : {lane: :func:`constant_load_misfit` at the best
    offset}; scenario : the scenario with the vehicle there.
    """

    lane: str
    transverse_offset: float
    offset_std: float
    misfits: dict
    scenario: object

    def summary(self) -> dict:
        return {"lane": self.lane, "transverse_offset": self.transverse_offset,
                "transverse_offset_std": self.offset_std, "lane_misfits": dict(self.misfits)}


def _placed(scenario, index: int, lane, offset: float):
    """The scenario with vehicle ``index`` on ``lane`` at ``offset`` (m) from its centre."""
    spec = scenario.vehicles[index]
    left, right = spec.wheel_lines
    half = 0.5 * (right - left)
    centre = lane.centre + offset
    moved = replace(spec, lane=lane.name, wheel_lines=(centre - half, centre + half))
    vehicles = tuple(moved if i == index else v for i, v in enumerate(scenario.vehicles))
    bridge = scenario.bridge
    if len(vehicles) == 1:
        bridge = vehicle_path(bridge, moved)
    return scenario.with_changes(vehicles=vehicles, bridge=bridge)


def _baseline_basis(scenario, time) -> np.ndarray:
    """(N, p) orthonormal columns spanning each gauge's baseline over ``time`` (s): the
    polynomial of the scenario's ``drift_order`` (an offset and a linear drift by default),
    the conditioning's model of a gauge's zero and drift."""
    order = int(getattr(scenario.record, "drift_order", 1))
    time = np.asarray(time, dtype=float)
    if time.size <= order + 1:
        return np.zeros((time.size, 0))
    basis, _ = np.linalg.qr(polynomial_columns(time, order, time[0], time[-1]))
    return basis


def _without_baselines(scenario, record: Record, units: np.ndarray):
    """Unit responses (N, l, k) and the record's values (N, l) with each gauge's baseline
    (:func:`_baseline_basis`) projected out, and the number of baseline parameters: the
    least squares of the loads on them is that of loads and baselines together."""
    basis = _baseline_basis(scenario, record.time)
    units = units - np.einsum("np,plk->nlk", basis, np.einsum("np,nlk->plk", basis, units))
    measured = np.asarray(record.values, dtype=float)
    measured = measured - basis @ (basis.T @ measured)
    return units, measured, basis.shape[1] * measured.shape[1]


def _misfit(scenario, record: Record, residuals: bool = False):
    """Sum of squared misfits of the best constant axle loads (the static method's model:
    least squares over every sample) with a baseline per gauge (:func:`_baseline_basis`,
    nuisance parameters projected out of the record and of every unit response), over the
    energy of the record without its baselines, and the degrees of freedom left (with
    ``residuals``, the residuals (T, l) as well).

    The baseline is there because conditioning may leave part of a gauge's zero in the
    record (one within what its estimate cannot resolve, ``signal_conditioning.live_baseline``,
    or a record not conditioned): a fraction of a microstrain, but the girders' differing
    zeros read as a load shifted across."""
    operator = make_operator(scenario, record)
    units, measured, baselines = _without_baselines(scenario, record,
                                                    operator.unit_responses())
    design = units.reshape(-1, units.shape[2])
    loads, *_ = np.linalg.lstsq(design, measured.ravel(), rcond=None)
    residual = measured.ravel() - design @ loads
    freedom = max(measured.size - baselines - design.shape[1], 1)
    misfit = float(residual @ residual / np.sum(measured**2)), freedom
    if residuals:
        return misfit + (residual.reshape(measured.shape), operator.on_span.any(axis=1))
    return misfit


def constant_load_misfit(scenario, record: Record) -> float:
    """The misfit :func:`find_lane` minimises: the sum of squared misfits of the best
    constant axle loads of every vehicle where the scenario puts it and a baseline per gauge
    (the scenario's ``drift_order``), over the energy of the record without its baselines
    (dimensionless)."""
    return _misfit(scenario, record)[0]


def independent_channels(residuals: np.ndarray) -> float:
    """Effective number of independent channels of residuals (T, l), between 1 and l: the
    participation ratio (tr C)^2 / tr(C^2) of their l x l second-moment matrix C. Channels
    with equal, uncorrelated errors give l; one error pattern shared by all gives 1."""
    r = np.asarray(residuals, dtype=float)
    if r.ndim != 2 or r.shape[0] == 0:
        return 1.0
    moments = r.T @ r
    square = float(np.sum(moments * moments))
    if not square > 0:
        return float(r.shape[1])
    return float(min(max(np.trace(moments) ** 2 / square, 1.0), r.shape[1]))


def find_lane(scenario, record: Record, vehicle: int = 0) -> LaneFit:
    """The lane and transverse offset of vehicle ``vehicle`` (0-based) of a deck scenario.

    Parameters
    ----------
    scenario : Scenario on a deck with ``[[lanes]]``; the vehicle's kinematics known.
    record : its record.
    vehicle : which vehicle (the others stay where the scenario puts them).

    The misfit is that of constant axle loads (the ``static`` method's model), which is
    what the transverse distribution of a crossing decides; identify the vehicle with any
    method in ``LaneFit.scenario`` afterwards.

    Raises
    ------
    ScenarioError
        When the scenario is not on a deck, or no lane runs the vehicle's direction.
    """
    from scipy.optimize import minimize_scalar

    lanes = getattr(scenario.bridge, "lanes", ())
    spec = scenario.vehicles[vehicle]
    if not lanes or spec.wheel_lines is None:
        raise ScenarioError("scenario: finding a lane needs a deck with [[lanes]] "
                            "([bridge.deck])")
    candidates = [lane for lane in lanes if lane.direction == spec.layout.direction]
    if not candidates:
        raise ScenarioError(f"scenario: no lane runs {spec.layout.direction}, the direction of "
                            f"vehicle {vehicle + 1}")
    deck = scenario.bridge.deck
    half = 0.5 * (spec.wheel_lines[1] - spec.wheel_lines[0])
    edge_left, edge_right = deck.edges
    fits = {}
    for lane in candidates:
        low = max(-OFFSET_SEARCH, edge_left + half - lane.centre)
        high = min(OFFSET_SEARCH, edge_right - half - lane.centre)
        if not low < high:
            continue
        cost = _remembered(lambda offset, lane=lane: _misfit(
            _placed(scenario, vehicle, lane, offset), record))
        search = minimize_scalar(lambda offset, cost=cost: cost(offset)[0], bounds=(low, high),
                                 method="bounded", options={"xatol": OFFSET_TOLERANCE})
        fits[lane.name] = (float(search.fun), float(search.x), cost, low, high)
    if not fits:
        raise IdentificationError(f"vehicle {vehicle + 1}: no lane leaves room for its wheels "
                                  "on the deck")
    name = min(fits, key=lambda n: fits[n][0])
    misfit, offset, _, low, high = fits[name]
    lane = next(lane for lane in candidates if lane.name == name)
    placed = _placed(scenario, vehicle, lane, offset)
    # what the model cannot explain is slow and shared by the gauges of a section: its
    # samples count by their correlation time and by the channels' independent patterns
    _, freedom, residual, on_span = _misfit(placed, record, residuals=True)
    inflation = np.sqrt(correlation_time(residual, on_span) * residual.shape[1]
                        / independent_channels(residual[on_span]))
    steps = _steps(placed, vehicle, offset, low, high)
    _, hessian, active = _derivatives(placed, record, steps)
    statistical = inflation * _offset_std(hessian, active, vehicle, misfit, freedom)
    model = _slab_shift(placed, record, vehicle, steps, offset, low, high)
    return LaneFit(name, offset, float(np.hypot(statistical, model)),
                   {n: f[0] for n, f in fits.items()}, placed)


def _slab_scaled(bridge, factor: float):
    """``bridge`` (a deck, or a subset of a deck's modes) with both slab rigidities times
    ``factor``."""
    if hasattr(bridge, "kept"):
        return replace(bridge, bridge=_slab_scaled(bridge.bridge, factor))
    deck = bridge.deck
    return replace(bridge, deck=replace(
        deck, slab_flexural_rigidity=deck.slab_flexural_rigidity * factor,
        slab_torsional_rigidity=deck.slab_torsional_rigidity * factor))


def _steps(placed, vehicle: int, offset: float, low: float, high: float) -> list:
    """The steps (m) of the differences in each vehicle's transverse position: 0.1 m, less
    where the lane's bounds (``low``, ``high``, m from its centre, for vehicle ``vehicle`` at
    ``offset``) or the deck's edges leave less room; None for a vehicle not placed."""
    edge_left, edge_right = placed.bridge.deck.edges
    steps = []
    for j, spec in enumerate(placed.vehicles):
        if j == vehicle:
            room = min(offset - low, high - offset)
        elif spec.wheel_lines is None:  # not placed: stays
            steps.append(None)
            continue
        else:
            room = min(spec.wheel_lines[0] - edge_left, edge_right - spec.wheel_lines[1])
        steps.append(max(min(0.1, room), 1e-3))
    return steps


def _slab_shift(placed, record: Record, vehicle: int, steps, offset: float, low: float,
                high: float) -> float:
    """Root mean square shift (m) of vehicle ``vehicle``'s best offset (``placed`` has it
    there) when the slab's rigidities are :data:`SLAB_UNCERTAINTY` softer and stiffer.

    Every vehicle on the span moves with it: a slab that shares the load otherwise moves
    them all, and holding the others fixed would push the whole change onto this one. On
    each such deck one Newton step of the constant-load misfit in the offsets of the vehicles
    it depends on (gradient and Hessian by differences of ``steps``, 0.1 m at most, the
    shift a few cm, where the misfit is quadratic) gives the shifted offsets."""
    shifts = []
    for factor in (1 - SLAB_UNCERTAINTY, 1 + SLAB_UNCERTAINTY):
        other = placed.with_changes(bridge=_slab_scaled(placed.bridge, factor))
        shift = _newton_shifts(other, record, steps, vehicle)
        if not np.isfinite(shift):
            return float("inf")
        shifts.append(float(np.clip(offset + shift, low, high)) - offset)
    return float(np.sqrt(np.mean(np.square(shifts))))


def _shifted(scenario, moves: dict):
    """The scenario with vehicle j's wheel lines moved ``moves[j]`` (m) across."""
    vehicles = tuple(
        replace(spec, wheel_lines=(spec.wheel_lines[0] + moves[j],
                                   spec.wheel_lines[1] + moves[j])) if moves.get(j) else spec
        for j, spec in enumerate(scenario.vehicles))
    bridge = scenario.bridge
    if len(vehicles) == 1:
        bridge = vehicle_path(bridge, vehicles[0])
    return scenario.with_changes(vehicles=vehicles, bridge=bridge)


def _derivatives(scenario, record: Record, steps):
    """Gradient (n,), Hessian (n, n) of the constant-load misfit in the transverse positions
    of the scenario's n vehicles by central differences of ``steps`` (m, None for a vehicle
    that stays), and the vehicles it depends on (positive curvature: on the span); the other
    rows and columns are zero."""
    def cost(moves):
        return _misfit(_shifted(scenario, moves), record)[0]

    centre = cost({})
    count = len(steps)
    gradient, hessian = np.zeros(count), np.zeros((count, count))
    plus, minus = np.zeros(count), np.zeros(count)
    for j, h in enumerate(steps):
        if h is None:
            continue
        plus[j], minus[j] = cost({j: h}), cost({j: -h})
        gradient[j] = (plus[j] - minus[j]) / (2 * h)
        hessian[j, j] = (plus[j] + minus[j] - 2 * centre) / h**2
    active = [j for j in range(count) if hessian[j, j] > 0]
    for a, j in enumerate(active):
        for k in active[a + 1:]:
            both = cost({j: steps[j], k: steps[k]})
            hessian[j, k] = hessian[k, j] = (both - plus[j] - plus[k] + centre) \
                / (steps[j] * steps[k])
    return gradient, hessian, active


def _newton_shifts(scenario, record: Record, steps, vehicle: int) -> float:
    """Vehicle ``vehicle``'s part (m) of one Newton step of the constant-load misfit in the
    transverse positions of the scenario's vehicles (:func:`_derivatives`); the vehicles the
    misfit does not depend on (off the span) stay; inf when the misfit is not convex in this
    one."""
    gradient, hessian, active = _derivatives(scenario, record, steps)
    if vehicle not in active:
        return float("inf")
    block = hessian[np.ix_(active, active)]
    if np.linalg.eigvalsh(block)[0] <= 0:  # not convex jointly: this vehicle's own step
        return float(-gradient[vehicle] / hessian[vehicle, vehicle])
    step = -np.linalg.solve(block, gradient[active])
    return float(step[active.index(vehicle)])


def wheel_loads(scenario, record: Record, axle_weights) -> list[dict]:
    """Left and right wheel loads of every axle of a deck scenario's vehicles (in order).

    Constant loads on each wheel line of every axle (2 per axle, the static method's model
    with the wheels apart) are fitted to the record by least squares over all gauges and
    samples, with a baseline per gauge as :func:`find_lane` fits; an axle's left share
    L / (L + R) is applied to its identified weight (``axle_weights``, N, all vehicles'
    axles in order), so left + right is that weight.
    The share's standard error comes from the fit's covariance (the residual variance, its
    samples counted by their correlation time). Returns one dict per axle: ``left``,
    ``right`` (N), ``left_share``, ``left_share_std`` and ``determined`` (the standard
    error below :data:`SHARE_SPREAD`); an axle the gauges cannot split (gauges on one girder
    line, or the fit singular) gets half on each wheel, an infinite spread and
    ``determined`` false.
    """
    weights = np.asarray(axle_weights, dtype=float)
    lines = [spec.wheel_lines for spec in scenario.vehicles]
    if any(line is None for line in lines):
        raise ScenarioError("scenario: wheel loads need a deck ([bridge.deck]) and its lanes")
    across = set(np.round(getattr(scenario.bridge, "transverse_positions", ()), 6).tolist())
    columns = []
    for side in (0, 1):  # every vehicle's wheels on one of its lines, the other line unloaded
        vehicles = tuple(replace(spec, wheel_lines=(line[side], line[side]))
                         for spec, line in zip(scenario.vehicles, lines, strict=True))
        bridge = vehicle_path(scenario.bridge, vehicles[0]) if len(vehicles) == 1 \
            else scenario.bridge
        placed = scenario.with_changes(vehicles=vehicles, bridge=bridge)
        columns.append(make_operator(placed, record).unit_responses())  # (N, l, k)
    units, measured, baselines = _without_baselines(scenario, record,
                                                    np.concatenate(columns, axis=2))
    design = units.reshape(-1, 2 * weights.size)
    k = weights.size
    undetermined = [{"left": 0.5 * w, "right": 0.5 * w, "left_share": 0.5,
                     "left_share_std": float("inf"), "determined": False} for w in weights]
    if len(across) < 2:
        return undetermined
    loads, *_ = np.linalg.lstsq(design, measured.ravel(), rcond=None)
    residual = measured.ravel() - design @ loads
    normal = design.T @ design
    try:
        covariance = np.linalg.inv(normal)
    except np.linalg.LinAlgError:
        return undetermined
    on = (np.abs(columns[0]).sum(axis=(1, 2)) > 0)
    tau = correlation_time(residual.reshape(measured.shape), on)
    variance = float(residual @ residual) / max(residual.size - 2 * k - baselines, 1) * tau
    out = []
    for axle in range(k):
        left, right = loads[axle], loads[k + axle]
        total = left + right
        if not abs(total) > 0 or not np.isfinite(covariance[axle, axle]):
            out.append(undetermined[axle])
            continue
        share = float(left / total)
        gradient = np.zeros(2 * k)
        gradient[axle], gradient[k + axle] = right / total**2, -left / total**2
        std = float(np.sqrt(max(gradient @ covariance @ gradient * variance, 0.0)))
        out.append({"left": share * weights[axle], "right": (1 - share) * weights[axle],
                    "left_share": share, "left_share_std": std,
                    "determined": bool(std < SHARE_SPREAD)})
    return [{key: (float(value) if key != "determined" else value)
             for key, value in wheel.items()} for wheel in out]


def _remembered(function):
    """``function`` of one float remembered by value (the bounded search revisits points)."""
    known = {}

    def cached(value):
        key = round(float(value), 9)
        if key not in known:
            known[key] = function(value)
        return known[key]

    return cached


def _offset_std(hessian, active, vehicle: int, misfit: float, freedom: int) -> float:
    """Standard error (m) of vehicle ``vehicle``'s offset with the other vehicles' on the
    span as nuisance parameters: for a least-squares misfit S relative to the record's
    energy E with m degrees of freedom, var(d_i) = 2 sigma^2 (H^-1)_ii with sigma^2 = S E / m
    and H the Hessian of S in the offsets (:func:`_derivatives`, the loads and baselines
    refitted at every point: their Schur complement), here in relative units (the energy
    cancels). Where H is not positive definite over the vehicles on the span, the vehicle's
    own curvature (the others held); inf where that is not positive either."""
    if vehicle not in active:
        return float("inf")
    block = hessian[np.ix_(active, active)]
    if np.linalg.eigvalsh(block)[0] > 0:
        inverse = float(np.linalg.inv(block)[active.index(vehicle), active.index(vehicle)])
    else:
        inverse = 1.0 / float(hessian[vehicle, vehicle])
    return float(np.sqrt(2 * misfit / freedom * inverse))
