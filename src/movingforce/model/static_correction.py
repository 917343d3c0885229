"""The static correction of a modal model (the mode-acceleration method).

A response built from n modes misses the quasi-static part of every mode above n. For a moment
or a strain under an axle that is about P L / (pi^2 n) - some 7% of the peak with 5 modes, the
size of the errors seen on records of finer models - and it does not fade with more samples,
so a free force history absorbs it. The modes left out respond quasi-statically (their
frequencies are far above what a crossing excites), so the missing part is

    R_c(x) = S_c(x) - sum_j row_cj * modal_force_factor * phi_j(x) / omega_j^2

per unit force at x: the exact static influence line S_c of sensor c minus its n-mode part.
Adding ``R_c(x_i(t)) P_i(t)`` to the modal response makes static responses exact with any n,
in simulation and in the identification's measurement equation (a direct term from the
forces, as accelerations already have). Displacements need it least, moments and strains more,
shear forces and support reactions most (their modal series falls only as 1/j, so without it
a reaction of a 5-mode model is some 10% short under a load near the support); velocities and
accelerations have no static part and get none.
"""

from __future__ import annotations

import threading

import numpy as np

from .bridge import DERIVATIVE_ORDER


def _moment_factor(bridge, quantity: str, position: float, row: np.ndarray,
                   moment: np.ndarray | None = None) -> float | None:
    """The factor alpha with row = alpha * (moment row at the position), if the sensor reads a
    multiple of the bending moment there (moment, strain); None otherwise. ``moment``: the
    moment row at the position when the caller has it (one matrix for every gauge)."""
    if moment is None:
        moment = bridge.moment_matrix([position])[0]
    norm = float(moment @ moment)
    if norm == 0.0:
        return None
    alpha = float(row @ moment) / norm
    # np.allclose's test (rtol 1e-9, atol 0) without its overhead: a few elements, every gauge
    # of every operator
    scaled = alpha * moment
    return alpha if bool(np.all(np.abs(row - scaled) <= 1e-9 * np.abs(scaled))) else None


def residual_static_influence(bridge, quantities, positions, axle_positions,
                              neutral_axis_distance=None) -> np.ndarray:
    """(..., l, k) static response of every sensor to a unit force on every axle, minus the part
    the bridge's n modes already give (zero for sensors without a static part, and off the
    span).

    ``axle_positions`` (..., k) in m; ``quantities`` one per sensor; ``positions`` m;
    ``neutral_axis_distance`` (m, per sensor) for strain gauges.
    """
    x = np.asarray(axle_positions, dtype=float)
    positions = np.asarray(positions, dtype=float)
    quantities = tuple(quantities) if not isinstance(quantities, str) \
        else (quantities,) * positions.size
    on_span = bridge.on_span(x)
    if hasattr(bridge, "static_sensor_responses"):  # a deck's view: its gauges' own lines
        matrices = bridge.sensor_matrices(quantities, positions, neutral_axis_distance)
        exact = bridge.static_sensor_responses(quantities, positions, x, neutral_axis_distance)
        static = np.array([DERIVATIVE_ORDER.get(q, 0) == 0 for q in quantities])
        modal_static = bridge.modal_force_factor * bridge.mode_shapes(x) \
            / bridge.angular_frequencies**2  # (..., k, n): quasi-static modal coordinates per 1 N
        modal = np.einsum("...kn,ln->...lk", modal_static, matrices[0])
        return np.where(on_span[..., None, :] & static[:, None], exact - modal, 0.0)
    # the corrections at every load position on the span (the others stay zero), each axle's
    # column from a table of the positions
    axles = x.shape[-1]
    out = np.zeros(x.shape[:-1] + (positions.size, axles))  # (..., l, k)
    if out.size == 0:
        return out
    rows_of = out.reshape(-1, positions.size, axles)
    loads, inside = x.reshape(-1, axles), on_span.reshape(-1, axles)
    steps = [np.flatnonzero(inside[:, axle]) for axle in range(axles)]
    table, rows = _kept_table(bridge, quantities, positions, neutral_axis_distance,
                              [loads[on, axle] for axle, on in enumerate(steps)])
    for axle, (on, index) in enumerate(zip(steps, rows, strict=True)):
        rows_of[on, :, axle] = table[index]
    return out


def _kept_table(bridge, quantities, positions, distances, columns):
    """(corrections (M, l) at M load positions, each column's rows in it): the corrections at
    every position of ``columns`` (arrays of load positions on the span), kept for the last
    call's positions per bridge and set of gauges. The correction at a load position is a
    function of that position alone, and a window's operators (its conditioning at the
    record's rate, its identification on the band, the way back to the record's time axis)
    put the same axles at the same positions, bit for bit: the same values, computed once
    (and once for a position two axles of a vehicle pass at two samples)."""
    across = np.broadcast_to(np.nan if distances is None else np.asarray(distances, float),
                             positions.shape)
    # by identity: the entry holds the bridge, so its id is not reused meanwhile
    key = (id(bridge), quantities, tuple(positions.tolist()),
           tuple(float(d) if np.isfinite(d) else None for d in across))
    with _kept_lock:
        entry = _kept.get(key)
    if entry is not None and entry[0] is bridge:
        rows = _rows_in(entry[1], columns)
        if rows is not None:
            return entry[2], rows
    kept = np.unique(np.concatenate(columns))
    table = np.ascontiguousarray(_corrections(bridge, quantities, positions, distances,
                                              kept).T)
    if kept.size <= KEPT_POSITIONS:
        table.setflags(write=False)
        with _kept_lock:
            _kept.pop(key, None)
            _kept[key] = (bridge, kept, table)
            while len(_kept) > KEPT_GAUGE_SETS:
                _kept.pop(next(iter(_kept)))
    return table, [np.searchsorted(kept, column) for column in columns]


def _rows_in(kept: np.ndarray, columns):
    """Each column's indices in the sorted ``kept``, or None where a value is not there."""
    rows = []
    for column in columns:
        if column.size and not kept.size:
            return None
        index = np.minimum(np.searchsorted(kept, column), max(kept.size - 1, 0))
        if column.size and not np.array_equal(kept[index], column):
            return None
        rows.append(index)
    return rows


#: Load positions whose corrections :func:`_kept_table` keeps at most (a window's axles at
#: the record's rate: some thousands), and the bridges and sets of gauges kept.
KEPT_POSITIONS = 1 << 17
KEPT_GAUGE_SETS = 4
_kept: dict = {}
_kept_lock = threading.Lock()  # a Dask worker may identify in several threads


def _corrections(bridge, quantities, positions, distances, flat) -> np.ndarray:
    """(l, m) every sensor's residual static influence at the load positions ``flat`` (m,) on
    the span (a beam's closed forms)."""
    matrices = bridge.sensor_matrices(quantities, positions, distances)
    modal_static = bridge.modal_force_factor * bridge.mode_shapes(flat) \
        / bridge.angular_frequencies**2  # (m, n): quasi-static modal coordinates per 1 N
    values = -(matrices[0] @ modal_static.T)  # (l, m): each sensor's row, less the modes'
    moments = bridge.moment_matrix(positions)  # (l, n): every gauge's moment row at once
    # each kind's exact lines for all its gauges at once (gauges down, load positions across)
    lines = {"displacement": bridge.static_deflection, "shear_force": bridge.static_shear,
             "reaction": bridge.static_reaction}
    kinds, factors = {}, {}
    for c, (quantity, position) in enumerate(zip(quantities, positions, strict=True)):
        alpha = None
        if DERIVATIVE_ORDER.get(quantity, 0) != 0:
            pass  # no static part
        elif quantity in lines:
            kinds.setdefault(quantity, []).append(c)
            continue
        else:
            alpha = _moment_factor(bridge, quantity, position, matrices[0, c], moments[c])
        if alpha is None:  # no static part, or no known static influence line for it
            values[c] = 0.0
        else:
            factors[c] = alpha
    for quantity, rows in kinds.items():
        values[rows] += lines[quantity](positions[rows, None], flat[None, :])
    if factors:
        rows = list(factors)
        values[rows] += (np.array([factors[c] for c in rows])[:, None]
                         * bridge.static_moment(positions[rows, None], flat[None, :]))
    return values


def _exact(bridge, quantity: str, position: float, x, row, moment=None):
    if quantity == "displacement":
        return bridge.static_deflection(position, x)
    if quantity == "shear_force":
        return bridge.static_shear(position, x)
    if quantity == "reaction":
        return bridge.static_reaction(position, x)
    alpha = _moment_factor(bridge, quantity, position, row, moment)
    return None if alpha is None else alpha * bridge.static_moment(position, x)


def static_influence(bridge, quantity: str, position: float, load_positions,
                     neutral_axis_distance=None):
    """Exact static influence line of one sensor: its reading per 1 N at ``load_positions``
    (m, any shape); None for a quantity without a static part (velocity, acceleration).
    ``position`` in m; ``neutral_axis_distance`` (m) for a strain gauge."""
    if DERIVATIVE_ORDER.get(quantity, 0) != 0:
        return None
    row = bridge.observation_matrix(quantity, [position], None if neutral_axis_distance is None
                                    else [neutral_axis_distance])[0]
    return _exact(bridge, quantity, position, np.asarray(load_positions, dtype=float), row)
