"""The forward operator: axle force histories -> sensor responses, for a known axle layout.

Between two samples the modal input ``u_j(t) = 2 / (mu L) sum_i sin(j pi x_i(t) / L) P_i(t)`` is
taken as linear (first-order hold); each modal oscillator is then discretised exactly (matrix
exponential) and run as a two-state recursion
(:func:`~movingforce.model.numerics.modal_state_filter`, compiled; no ``scipy.signal``, whose
import costs more than a short identification), so the cost is linear in the record length and
nothing is differentiated numerically. This one operator serves rebuilt responses, the static
method and the design of Tikhonov's problem; the Newmark simulator is an independent
implementation.

The adjoint (:meth:`MovingForceOperator.adjoint`) runs the same filters backward in time (the
adjoint of a causal filter started at rest is the filter applied to the time-reversed signal)
and :meth:`MovingForceOperator.linear_operator` wraps both as a scipy ``LinearOperator``; the
dot-test in tests/test_operator.py checks that they are each other's transposes.
"""

from __future__ import annotations

import hashlib
import threading
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .bridge import Beam
from .deck import vehicle_path
from .vehicles import DIRECTIONS, AxleLayout

#: Most discretisations kept by :func:`modal_discretisation` (each a few hundred bytes).
DISCRETISATIONS_KEPT = 64
_discretisations: dict = {}


def modal_discretisation(beam: Beam, interval: float):
    """Exact discretisation of every mode for a modal input linear between samples.

    For mode j with state s = (V_j, V_j') and input u_j,
    ``s_{t+1} = transition s_t + (hold - ramp) u_t + ramp u_{t+1}``.

    Returns ``transition`` (n, 2, 2), ``hold`` (n, 2) and ``ramp`` (n, 2) (fresh arrays).
    The matrix exponentials are kept per (frequencies, damping ratios, interval): every
    operator on one bridge and record shares them, and a search over layouts builds many.
    """
    key = (np.asarray(beam.angular_frequencies, dtype=float).tobytes(),
           np.asarray(beam.damping_ratios, dtype=float).tobytes(), float(interval))
    if key not in _discretisations:
        if len(_discretisations) >= DISCRETISATIONS_KEPT:
            _discretisations.clear()
        _discretisations[key] = _discretise(beam, interval)
    return tuple(a.copy() for a in _discretisations[key])


def _discretise(beam: Beam, interval: float):
    from scipy import linalg
    transition = np.empty((beam.modes, 2, 2))
    hold = np.empty((beam.modes, 2))
    ramp = np.empty((beam.modes, 2))
    for j, (omega, zeta) in enumerate(zip(beam.angular_frequencies, beam.damping_ratios,
                                          strict=True)):
        augmented = np.zeros((4, 4))
        augmented[:2, :2] = [[0.0, 1.0], [-(omega**2), -2 * zeta * omega]]
        augmented[1, 2] = 1.0  # input u drives the acceleration
        augmented[2, 3] = 1.0  # u changes at a constant rate over the interval
        E = linalg.expm(augmented * interval)
        transition[j], hold[j], ramp[j] = E[:2, :2], E[:2, 2], E[:2, 3] / interval
    return transition, hold, ramp


def modal_state_space(beam: Beam, interval: float):
    """Every mode of :func:`modal_discretisation` as a standard discrete state space.

    With ``w_k = s_k - ramp u_k`` the recursion ``s_{k+1} = Phi s_k + (hold - ramp) u_k +
    ramp u_{k+1}`` becomes ``w_{k+1} = Phi w_k + B u_k``, ``s_k = w_k + D u_k``. Returns
    ``transition`` Phi (n, 2, 2), ``gain`` B = Phi ramp + hold - ramp (n, 2) and
    ``feedthrough`` D = ramp (n, 2), as :func:`~movingforce.model.numerics.modal_state_filter` takes
    them.
    """
    transition, hold, ramp = modal_discretisation(beam, interval)
    gain = np.einsum("nij,nj->ni", transition, ramp) + hold - ramp
    return transition, gain, ramp


@dataclass(frozen=True)
class MovingForceOperator:
    """Linear map from axle forces (N x k) to responses (N x l) at uniformly spaced times.

    Parameters
    ----------
    beam : Beam
    layouts : sequence of AxleLayout, one per vehicle; axles are numbered vehicle by vehicle.
    time : (N,) uniformly spaced record times, s; the beam is at rest before ``time[0]``.
    quantity : the sensors' quantity, or a sequence of one quantity per sensor.
    positions : sensor positions, m.
    static_correction : bool
        Add the quasi-static response of the modes the beam model leaves out
        (static_correction.py); False: the n-mode response alone.
    neutral_axis_distance : m below the neutral axis of each sensor (strain gauges only).
    """

    beam: Beam
    layouts: tuple[AxleLayout, ...]
    time: np.ndarray
    quantity: str | tuple[str, ...]
    positions: tuple[float, ...]
    static_correction: bool = True
    neutral_axis_distance: tuple[float, ...] | None = None
    #: One bridge view per layout (a deck's wheel lines of each vehicle); None: ``beam``.
    paths: tuple | None = None

    @cached_property
    def interval(self) -> float:
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))

    @cached_property
    def axle_positions(self) -> np.ndarray:
        """(N, k) axle positions, m."""
        return np.concatenate([layout.axle_positions(self.time) for layout in self.layouts], axis=1)

    @cached_property
    def on_span(self) -> np.ndarray:
        """(N, k) True where the axle is on the span."""
        return self.beam.on_span(self.axle_positions)

    @cached_property
    def occupied(self) -> np.ndarray:
        """(N,) True where any axle is on the span."""
        occupied = np.zeros(self.on_span.shape[0], dtype=bool)
        for column in self.on_span.T:  # a few axles: faster than any(axis=1) on short rows
            occupied |= column
        return occupied

    @cached_property
    def _axle_influence(self) -> np.ndarray:
        """(N, k, n): the storage behind ``influence``, one contiguous row of modes per axle."""
        if self.paths is None:
            # the axles move at constant speed over the operator's uniform time grid: a
            # simply supported beam's sines by angle addition along it
            along = (type(self.beam).mode_shapes is Beam.mode_shapes
                     and hasattr(self.beam, "mode_shapes_along"))
            shapes = (self.beam.mode_shapes_along if along
                      else self.beam.mode_shapes)(self.axle_positions)
        else:
            shapes = np.concatenate([path.mode_shapes(layout.axle_positions(self.time))
                                     for path, layout in zip(self.paths, self.layouts,
                                                             strict=True)], axis=1)
        if shapes.flags.owndata and shapes.flags.writeable:  # a new array: scaled in place
            shapes *= self.beam.modal_force_factor
            return shapes
        return self.beam.modal_force_factor * shapes

    @property
    def influence(self) -> np.ndarray:
        """(N, n, k) modal input per unit axle force: 2 / (mu L) sin(j pi x_i / L), 0 off span.

        This is the matrix of eq. 4 at every step (a transposed view, not a copy).
        """
        return np.swapaxes(self._axle_influence, 1, 2)

    @cached_property
    def matrices(self) -> np.ndarray:
        """(3, l, n) sensor matrices applied to V, V', V'' (Beam.sensor_matrices)."""
        return self.beam.sensor_matrices(self.quantity, self.positions,
                                         self.neutral_axis_distance)

    @cached_property
    def orders(self) -> tuple[int, ...]:
        """Time-derivative orders of the modal coordinates the sensors see."""
        return tuple(o for o in range(3) if np.any(self.matrices[o]))

    @cached_property
    def observation(self) -> np.ndarray:
        """(l, n * len(orders)): the sensor matrices of the orders in use, side by side.

        ``responses = stacked_modal @ observation.T`` (see ``stacked_modal``); with one
        quantity this is the plain (l, n) modal-to-sensor matrix.
        """
        return np.concatenate([self.matrices[o] for o in self.orders], axis=1)

    @cached_property
    def direct(self) -> np.ndarray:
        """(N, l, k) direct response per unit axle force: the static correction of the modes
        the model leaves out (static_correction.residual_static_influence); kept (read-only)
        for every operator of the same bridge, layouts, times and gauges."""
        return self._kept("direct", self._direct)

    def _direct(self) -> np.ndarray:
        from .static_correction import residual_static_influence

        if not self.static_correction:
            steps, axles = self.on_span.shape
            return np.zeros((steps, len(self.positions), axles))
        if self.paths is None:
            return residual_static_influence(self.beam, self.sensor_quantities,
                                             self.positions, self.axle_positions,
                                             self.neutral_axis_distance)
        return np.concatenate([residual_static_influence(
            path, self.sensor_quantities, self.positions, layout.axle_positions(self.time),
            self.neutral_axis_distance) for path, layout in zip(self.paths, self.layouts,
                                                                strict=True)], axis=-1)

    @property
    def sensor_quantities(self) -> tuple[str, ...]:
        """The quantity of every sensor."""
        if isinstance(self.quantity, str):
            return (self.quantity,) * len(self.positions)
        return tuple(self.quantity)

    def direct_response(self, forces) -> np.ndarray:
        """(N, l) the static correction's part of the responses to the axle forces (N, k)."""
        forces = np.nan_to_num(np.asarray(forces, dtype=float))
        if not self.static_correction:  # no correction: nothing to add
            return np.zeros((self.time.size, len(self.positions)))
        return _axle_sum(self.direct, forces)

    def stacked_modal(self, forces) -> np.ndarray:
        """(N, n * len(orders)): the modal coordinates of the orders in use, side by side."""
        modal = self.modal_response(forces, self.orders)
        if len(self.orders) == 1:  # one order: its coordinates themselves, no copy
            return modal[self.orders[0]]
        return np.concatenate([modal[o] for o in self.orders], axis=1)

    @cached_property
    def state_space(self):
        """Per-mode (transition, gain, feedthrough) of the modal recursions
        (:func:`modal_state_space`)."""
        return modal_state_space(self.beam, self.interval)

    def modal_input(self, forces) -> np.ndarray:
        """(N, n) modal forcing 2 / (mu L) sum_i phi_j(x_i) P_i; NaN forces count as zero."""
        forces = np.nan_to_num(np.asarray(forces, dtype=float))
        return _axle_sum(np.swapaxes(self._axle_influence, 1, 2), forces)

    def modal_response(self, forces, orders=(0, 1, 2)):
        """(V, dV/dt, d2V/dt2), each (N, n), of the beam under the axle forces.

        Only the time-derivative ``orders`` asked for are computed; the others are None.
        """
        from .numerics import modal_state_filter
        u = self.modal_input(forces)  # (N, n)
        need_velocity = 1 in orders or 2 in orders
        displacement, velocity = (state[:, :, 0] for state in
                                  modal_state_filter(*self.state_space, u[:, :, None]))
        acceleration = None
        if 2 in orders:
            omega, zeta = self.beam.angular_frequencies, self.beam.damping_ratios
            acceleration = u - 2 * zeta * omega * velocity - omega**2 * displacement
        return (displacement, velocity if need_velocity else None, acceleration)

    def modal_state_columns(self, u):
        """Modal displacement and velocity of many modal-input histories at once.

        ``u`` is (N, n, K): K histories of the modal input of every mode (m/s^2 per unit
        modal coordinate). Returns (displacement, velocity), each (N, n, K).
        """
        from .numerics import modal_state_filter
        return modal_state_filter(*self.state_space, np.ascontiguousarray(u, dtype=float))

    def adjoint(self, responses) -> np.ndarray:
        """The transpose of ``self``: sensor-space (N, l) -> axle-force space (N, k).

        ``<self(P), R> == <P, self.adjoint(R)>`` for any P (N, k) and R (N, l).
        """
        from .numerics import modal_state_filter
        responses = np.asarray(responses, dtype=float)
        weights = [responses @ self.matrices[o] for o in range(3)]  # (N, n) per order
        omega, zeta = self.beam.angular_frequencies, self.beam.damping_ratios
        # acceleration = u - 2 zeta omega V' - omega^2 V: its weight moves to V, V' and u
        on_displacement = weights[0] - omega**2 * weights[2]  # (N, n)
        on_velocity = weights[1] - 2 * zeta * omega * weights[2]
        # the adjoint of a causal filter started at rest is the same filter run backward in time
        backward = np.stack([on_displacement[::-1], on_velocity[::-1]], axis=2)  # time reversed
        displacement, velocity = modal_state_filter(*self.state_space, backward)
        adjoint_input = (weights[2] + displacement[::-1, :, 0] + velocity[::-1, :, 1]).T  # (n, N)
        return (np.einsum("nt,tkn->tk", adjoint_input, self._axle_influence)
                + np.einsum("tlk,tl->tk", self.direct, responses))

    def linear_operator(self):
        """The operator as a scipy ``LinearOperator`` on flattened arrays (row-major).

        Shape (N * l, N * k): ``matvec`` of ``forces.ravel()`` gives ``self(forces).ravel()``,
        ``rmatvec`` applies :meth:`adjoint`.
        """
        from scipy.sparse.linalg import LinearOperator

        steps, axles = self.on_span.shape
        sensors = self.matrices.shape[1]
        return LinearOperator(
            (steps * sensors, steps * axles), dtype=float,
            matvec=lambda p: self(np.reshape(p, (steps, axles))).ravel(),
            rmatvec=lambda r: self.adjoint(np.reshape(r, (steps, sensors))).ravel())

    def free_response(self, displacement, velocity) -> np.ndarray:
        """(N, l) responses to the free vibration from a modal state (n,), (n,) at
        ``time[0]``: :meth:`free_vibration_terms` (computed once per operator) combined, no
        new oscillation computed."""
        state = np.concatenate([np.asarray(displacement, float), np.asarray(velocity, float)])
        states, gains = self.free_vibration_terms()
        return sum(history @ (gain * state).T for history, gain in zip(states, gains,
                                                                         strict=True))

    def free_vibration_terms(self) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
        """The free responses (:meth:`free_responses`) as ``sum_o states[o][t, m] *
        gains[o][c, m]``: per time-derivative order o the sensors see, the unit free
        vibrations (N, 2n) of every mode (first n from V_j = 1, last n from V_j' = 1) and
        each sensor's gain on them (l, 2n). Computed once per operator; the fits over the
        record use them without forming the (N, l, 2n) responses
        (model.least_squares.SeparableBlock)."""
        terms = self.__dict__.get("_free_terms")
        if terms is None:
            from .closed_form import uniform_unit_free_vibrations

            states = uniform_unit_free_vibrations(self.beam, self.interval, self.time.size,
                                                  self.orders)
            terms = (tuple(states[o] for o in self.orders),
                     tuple(np.tile(self.matrices[o], 2) for o in self.orders))
            for array in (*terms[0], *terms[1]):
                array.setflags(write=False)
            self.__dict__["_free_terms"] = terms
        return terms

    def free_responses(self) -> np.ndarray:
        """(N, l, 2n) responses to a unit initial V_j (first n) and V_j' (last n); kept
        (read-only) for every operator of the same bridge, layouts, times and gauges."""
        free = self.__dict__.get("_free_kept")
        if free is None:
            free = self.__dict__["_free_kept"] = self._kept("free", self._free_responses)
        return free

    def _free_responses(self) -> np.ndarray:
        # the modes are uncoupled: a unit state of every mode at once gives each mode's
        # column, and a gauge's response to mode j's is its row's entry j times it
        states, gains = self.free_vibration_terms()

        def part(history, gain):  # (N, l, 2n); einsum beats a broadcast product on 2n
            return np.einsum("tm,cm->tcm", history, gain)

        out = part(states[0], gains[0])
        for history, gain in zip(states[1:], gains[1:], strict=True):
            out += part(history, gain)
        return out

    def __call__(self, forces) -> np.ndarray:
        """Responses (N, l) at the sensors of the axle forces (N, k), in SI units: the modal
        response plus the static correction of the modes left out."""
        out = self.stacked_modal(forces) @ self.observation.T
        if self.static_correction:
            out += self.direct_response(forces)
        return out

    def responses_of(self, forces) -> np.ndarray:
        """(N, l, K) responses to K axle-force histories at once, ``forces`` (N, k, K) in N:
        each column as ``self(forces[:, :, c])``, with one pass of the modal filters over all
        columns (a search over many load patterns of one layout)."""
        forces = np.nan_to_num(np.asarray(forces, dtype=float))
        u = np.ascontiguousarray(np.einsum("tkc,tkn->tnc", forces, self._axle_influence))
        modal = self._modal_orders(u)
        out = sum(np.einsum("ln,tnc->tlc", self.matrices[o], modal[o]) for o in self.orders)
        return out + np.einsum("tlk,tkc->tlc", self.direct, forces)

    def _modal_orders(self, u) -> dict:
        """{derivative order: (N, n, c) modal displacements, velocities and, where a gauge
        reads them, accelerations} driven by the modal loads ``u`` (N, n, c), c columns at
        once (the acceleration from the equation of motion, not differenced)."""
        displacement, velocity = self.modal_state_columns(u)
        modal = {0: displacement, 1: velocity}
        if 2 in self.orders:
            omega, zeta = self.beam.angular_frequencies, self.beam.damping_ratios
            modal[2] = (u - (2 * zeta * omega)[:, None] * velocity
                        - (omega**2)[:, None] * displacement)
        return modal

    def unit_responses(self) -> np.ndarray:
        """(N, l, k) responses to a constant unit force (1 N) on each axle in turn; kept
        (read-only) for every operator of the same bridge, layouts, times and gauges, and
        computed once per operator where nothing is shared (a deck's wheel lines)."""
        units = self.__dict__.get("_unit_kept")
        if units is None:
            units = self.__dict__["_unit_kept"] = self._kept("unit", self._unit_responses)
        return units

    def unit_grams(self) -> np.ndarray:
        """(l, k, k) every gauge's Gram matrix of its :meth:`unit_responses` over all the
        samples, ``sum_t u[t, c, i] u[t, c, j]`` (N^2 m^2): computed once per operator - the
        baseline's constant-load fit and the gain check of the same record both weigh it."""
        grams = self.__dict__.get("_unit_grams")
        if grams is None:
            from .least_squares import channel_products

            units = self.unit_responses()
            grams = self.__dict__["_unit_grams"] = channel_products(units, units)
            grams.setflags(write=False)
        return grams

    def every_axle_responses(self) -> np.ndarray:
        """(N, l) responses to a constant 1 N on every axle at once (:meth:`unit_responses`
        summed over the axles): a new array at each call, not kept (the gauge screening
        asks once per record, and the record's size is not held for it)."""
        units = self.unit_responses()
        total = units[:, :, 0].copy()
        for axle in range(1, units.shape[2]):  # a few axles: a strided sum is slower
            total += units[:, :, axle]
        return total

    def _unit_responses(self) -> np.ndarray:
        # a unit force on axle i drives the modes with its column of the influence: one pass
        # of the modal filters for the k axles, each order's sensor matrix one product, and
        # the static correction of axle i its direct response
        steps, k = self.on_span.shape
        u = np.ascontiguousarray(np.swapaxes(self._axle_influence, 1, 2))  # (N, n, k)
        modal = self._modal_orders(u)
        sensors = len(self.positions)
        if k <= KRONECKER_AXLES:
            # out[t, c, i] = sum_o,j M_o[c, j] modal_o[t, j, i]: the (N, n k) rows of every
            # order times kron(M_o.T, I_k) (n k, l k), one product writing (N, l, k) in
            # order; its zeros (1 - 1/k of it) cost less than k strided products
            rows = [modal[o].reshape(steps, -1) for o in self.orders]
            rows = rows[0] if len(rows) == 1 else np.concatenate(rows, axis=1)
            gains = np.concatenate([np.kron(self.matrices[o].T, np.eye(k))
                                    for o in self.orders], axis=0)
            out = (rows @ gains).reshape(steps, sensors, k)
        else:
            out = np.empty((steps, sensors, k))
            first, *rest = self.orders
            for axle in range(k):  # one (N, n) x (n, l) product per axle
                out[:, :, axle] = modal[first][:, :, axle] @ self.matrices[first].T
                for o in rest:
                    out[:, :, axle] += modal[o][:, :, axle] @ self.matrices[o].T
        if self.static_correction:
            out += self.direct
        return out

    def _kept(self, kind: str, compute) -> np.ndarray:
        """``compute()`` (N, l, ...) kept across operators (see :data:`RESPONSES_KEPT`): the
        gauges' columns are independent of one another, so an operator on a subset of the
        gauges of a kept one (a gauge left out, a check) takes its columns."""
        key, gauges = self._response_key_cached
        if key is None:
            values = compute()
            values.setflags(write=False)
            return values
        with _responses_lock:
            entry = _responses.get((kind, key))
        if entry is not None and set(gauges) <= set(entry[1]):
            index = [entry[1].index(g) for g in gauges]
            if index == list(range(len(entry[1]))):
                return entry[2]
            subset = entry[2][:, index]
            subset.setflags(write=False)
            return subset
        values = compute()
        values.setflags(write=False)
        _keep_responses((kind, key), (self.beam, gauges, values))
        return values

    @cached_property
    def _response_key_cached(self):
        return self._response_key()

    def _response_key(self):
        """(key of the bridge, layouts, times and correction; the gauges) or (None, None)
        where the operator has per-vehicle paths (a deck's wheel lines, built afresh)."""
        if self.paths is not None:
            return None, None
        time = np.ascontiguousarray(self.time, dtype=float)
        # SHA-256 (hardware-accelerated here): twice blake2b's speed over a long time axis
        digest = hashlib.sha256(memoryview(time)).hexdigest()
        distances = (self.neutral_axis_distance if self.neutral_axis_distance is not None
                     else (None,) * len(self.positions))
        # a deck's gauges sit on girder lines: two at one x on two lines are two gauges
        view = self.beam if hasattr(self.beam, "transverse_positions") else \
            getattr(self.beam, "bridge", None)
        across = getattr(view, "transverse_positions", None)
        across = tuple(across) if across is not None else (None,) * len(self.positions)
        if len(across) != len(self.positions):
            return None, None
        gauges = tuple(zip(self.sensor_quantities, map(float, self.positions),
                           distances, across, strict=True))
        # the bridge by identity (the entry holds it, so its id is not reused meanwhile)
        key = (id(self.beam), self.layouts, time.size, digest, bool(self.static_correction))
        try:
            hash(key)
        except TypeError:
            return None, None
        return key, gauges


def unit_load_response(bridge, direction: int, speed: float, times, quantities, positions,
                       static_correction: bool = True, neutral_axis_distance=None
                       ) -> np.ndarray:
    """(N, l) every gauge's response to a constant 1 N load entering the span at time 0 at
    ``speed`` (m/s), left to right (``direction`` +1) or right to left (-1), at ``times``
    (s, uniform from 0): dynamics and static correction included; gauges at ``positions``
    (m) reading ``quantities``."""
    layout = AxleLayout(speed, (0.0,), 0.0, DIRECTIONS[0 if direction > 0 else 1],
                        bridge.span)
    operator = MovingForceOperator(bridge, (layout,), np.asarray(times, dtype=float),
                                   tuple(quantities), tuple(positions), static_correction,
                                   neutral_axis_distance)
    return operator.responses_of(operator.on_span[:, :, None].astype(float))[:, :, 0]


def _axle_sum(per_axle: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """(N, m) ``sum_i per_axle[:, :, i] * forces[:, i]`` for ``per_axle`` (N, m, k) and
    ``forces`` (N, k): column by column and axle by axle (a few of each), every product one
    long loop over the samples - a product of (N, m) rows runs m-long inner loops, several
    times slower - summed in the axles' order, then transposed once."""
    steps, columns, axles = per_axle.shape
    if axles == 0:
        return np.zeros((steps, columns))
    total = np.empty((columns, steps))
    product = np.empty(steps) if axles > 1 else None
    for j in range(columns):
        np.multiply(per_axle[:, j, 0], forces[:, 0], out=total[j])
        for axle in range(1, axles):
            np.multiply(per_axle[:, j, axle], forces[:, axle], out=product)
            total[j] += product
    return np.ascontiguousarray(total.T)


#: Up to this many axles the unit responses are one product with a Kronecker-expanded
#: sensor matrix (its zeros grow with the axles); more, one product per axle.
KRONECKER_AXLES = 16

#: Bytes of unit and free responses kept across operators (the frame, the conditioning and
#: the checks build operators of one record and bridge again and again); the oldest go first.
RESPONSES_KEPT = 128e6
#: At most this many kept arrays (unit, free, direct of two operators' times): they serve
#: the operators of one window, and a long record's windows must not fill the bytes above.
RESPONSES_KEPT_ENTRIES = 6
_responses: dict = {}
#: The operators :func:`make_operator` gave last, the most recent last (one record's whole
#: set of gauges and a subset of them, as screening and checks ask).
OPERATORS_KEPT = 2
_operators: dict = {}
_responses_lock = threading.Lock()  # a Dask worker may identify in several threads


def forget_kept_responses() -> None:
    """Drop every kept unit, free and static-correction response and every kept operator (a
    benchmark timing one call from cold)."""
    with _responses_lock:
        _responses.clear()
        _operators.clear()


def _keep_responses(key, entry) -> None:
    if entry[2].nbytes > RESPONSES_KEPT:  # too large to keep: the others stay
        return
    with _responses_lock:
        _responses.pop(key, None)
        _responses[key] = entry
        while ((sum(e[2].nbytes for e in _responses.values()) > RESPONSES_KEPT
                or len(_responses) > RESPONSES_KEPT_ENTRIES) and len(_responses) > 1):
            _responses.pop(next(iter(_responses)))


def make_operator(scenario, record) -> MovingForceOperator:
    """The forward operator of the scenario's axle layouts at the record's times (every
    vehicle's speed and entry time known: ScenarioError otherwise)."""
    scenario.require_kinematics("the forward operator")
    paths = None
    if any(getattr(v, "wheel_lines", None) is not None for v in scenario.vehicles):
        paths = tuple(vehicle_path(scenario.bridge, v) for v in scenario.vehicles)
    operator = MovingForceOperator(
        beam=scenario.bridge,
        layouts=tuple(v.layout for v in scenario.vehicles),
        time=np.asarray(record.time, dtype=float),
        quantity=scenario.sensors.quantities,
        positions=scenario.sensors.positions,
        static_correction=scenario.static_correction,
        neutral_axis_distance=scenario.sensors.neutral_axis_distances,
        paths=paths,
    )
    key, gauges = operator._response_key_cached
    if key is None:
        return operator
    # the conditioning, the gauge screening, the method and the checks of one record each
    # ask for its operator: the same one serves them all (its axle positions, load
    # matrices and responses computed once)
    with _responses_lock:
        kept = _operators.pop((key, gauges), None)
        if kept is None:
            kept = operator
        _operators[(key, gauges)] = kept
        while len(_operators) > OPERATORS_KEPT:
            _operators.pop(next(iter(_operators)))
    return kept
