"""Forward model: vehicles crossing the beam, integrated by Newmark-beta (the paper's VBRIAN).

The state is ``q = [V_1..V_n, q_1, q_2, ...]``: modal displacements of the beam, then the
coordinates of each sprung vehicle (:class:`~movingforce.model.vehicles.VehicleDynamics`: bounce and
pitch of a rigid body, the trailer's pitch of an articulated one, the axle masses). The coupled
equations (paper eq. 22, Appendix A, generalised) are

    M q'' + C(t) q' + K(t) q = F(t)

with C(t), K(t) changing as axles move. Prescribed-force vehicles only add to F(t). The equations
are assembled for a chunk of time steps at once with batched numpy, and the sequential Newmark
sweep over the chunk runs compiled (:func:`movingforce.model.numerics.coupled_newmark_sweep`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .errors import ScenarioError
from .model.deck import vehicle_path
from .model.measure import Record, measure
from .model.road import RoadProfile
from .model.vehicles import ForcedVehicle, VehicleDynamics
from .scenario import Scenario, VehicleSpec, default_time_step, warn_undersampled

CHUNK_STEPS = 4096


@dataclass(frozen=True)
class Simulation:
    """Result of :func:`simulate`, sampled at the record times.

    Attributes
    ----------
    time : (N,) record times, s.
    responses : (N, l) noise-free sensor responses in the scenario's quantity (SI units).
    forces : (N, k) contact force of every axle (all vehicles, in order), N; meaningful on and off
        the span, see ``on_span``.
    on_span : (N, k) bool, True where the axle is on the bridge.
    modal_displacement, modal_velocity, modal_acceleration : (N, n) beam modal coordinates.
    vehicle_displacement, vehicle_velocity : (N, r) coordinates of the sprung vehicles from
        static equilibrium and their rates (m, rad, positive down / rear down), vehicle after
        vehicle, named by ``vehicle_coordinates``.
    static_axle_weights : (k,) static weight of every axle, N.
    record : the measured record (responses with the scenario's noise).
    time_step : integration step used, s.
    vehicle_coordinates : (r,) names of those columns, ``"<vehicle number>.<coordinate>"``
        (``1.y``, ``1.theta``, ``1.trailer_theta``, ``1.z1`` for axle 1's mass ...).
    road_profile : the realised road the vehicles drove (positive down), as a function of the
        distance driven past the entry support (road.py: x left to right, L - x right to
        left).
    """

    scenario: Scenario
    time: np.ndarray
    responses: np.ndarray
    forces: np.ndarray
    on_span: np.ndarray
    modal_displacement: np.ndarray
    modal_velocity: np.ndarray
    modal_acceleration: np.ndarray
    vehicle_displacement: np.ndarray
    vehicle_velocity: np.ndarray
    static_axle_weights: np.ndarray
    record: Record
    time_step: float
    vehicle_coordinates: tuple[str, ...] = ()
    road_profile: RoadProfile | None = None

    @property
    def forces_on_span(self) -> np.ndarray:
        """Axle forces with NaN where the axle is off the span, N."""
        return np.where(self.on_span, self.forces, np.nan)

    def response(self, quantity: str, positions, neutral_axis_distance=None) -> np.ndarray:
        """Noise-free response of any quantity at any positions (N x len(positions)), with the
        static correction of the modes left out (static_correction.py).

        ``neutral_axis_distance`` (m below the neutral axis, one or one per position) is needed
        for ``"strain"``.
        """
        modal = (self.modal_displacement, self.modal_velocity, self.modal_acceleration)
        positions = np.atleast_1d(np.asarray(positions, dtype=float))
        return _responses(self.scenario, self.time, modal, self.forces, self.on_span,
                          (quantity,) * positions.size, positions, neutral_axis_distance)


def _responses(scenario, time, modal, forces, on_span, quantities, positions,
               neutral_axis_distance=None) -> np.ndarray:
    """Sensor responses from the modal coordinates, plus the static correction of the modes
    left out driven by the contact forces of the axles on the span."""
    from .model.static_correction import residual_static_influence

    matrices = scenario.bridge.sensor_matrices(quantities, positions, neutral_axis_distance)
    responses = sum(modal[o] @ matrices[o].T for o in range(3))
    if not scenario.static_correction:
        return responses
    direct = np.concatenate([residual_static_influence(
        vehicle_path(scenario.bridge, s), quantities, positions, s.layout.axle_positions(time),
        neutral_axis_distance) for s in scenario.vehicles], axis=-1)
    return responses + np.einsum("tlk,tk->tl", direct, np.where(on_span, forces, 0.0))


def _physical_memory() -> float:
    """Bytes of RAM of this machine (inf where the platform does not say)."""
    import os

    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return float("inf")


def _check_memory(scenario: Scenario, samples: int) -> None:
    """Refuse, in one line, an in-memory simulation that needs more than half the RAM.

    :func:`simulate` keeps every sample of the modal and vehicle states (and their
    concatenation), the forces of every axle and the responses: about
    ``8 samples (6 d + 4 k + 3 l)`` bytes for d coordinates, k axles and l sensors.
    """
    coordinates = scenario.bridge.modes + sum(
        s.model.dynamics.size for s in scenario.vehicles
        if s.model is not None and not isinstance(s.model, ForcedVehicle))
    axles = sum(s.layout.axles for s in scenario.vehicles)
    need = 8.0 * samples * (6 * coordinates + 4 * axles + 3 * scenario.sensors.count)
    limit = 0.5 * _physical_memory()
    if need > limit:
        raise ScenarioError(
            f"scenario: simulating {samples} samples of {axles} axles in memory needs about "
            f"{need / 1e9:.3g} GB, more than half this machine's RAM: stream it to files "
            "instead (movingforce.simulate.write_simulation; the CLI's simulate does)")


def _sparse_rows(rows: np.ndarray, first: int) -> tuple[np.ndarray, np.ndarray]:
    """Dense rows (p, r) of a vehicle's coordinates as (index, weight) lists of their non-zero
    entries, indices offset by ``first``, padded to the longest row with zero weights."""
    nonzero = rows != 0
    width = max(1, int(nonzero.sum(axis=1).max(initial=0)))
    index = np.full((rows.shape[0], width), first, dtype=np.int64)
    coef = np.zeros((rows.shape[0], width))
    for p, mask in enumerate(nonzero):
        columns = np.flatnonzero(mask)
        if columns.size:
            index[p, :] = first + columns[0]
        index[p, : columns.size] = first + columns
        coef[p, : columns.size] = rows[p, columns]
    return index, coef


def _padded(blocks, width: int, dtype) -> np.ndarray:
    """Row blocks of different widths stacked, each padded (by repeating its first column for
    indices, by zeros for weights) to ``width`` columns."""
    out = []
    for block in blocks:
        pad = width - block.shape[1]
        fill = block[:, :1] if dtype is np.int64 else np.zeros((block.shape[0], 1))
        out.append(np.hstack([block] + [fill] * pad) if pad else block)
    return (np.concatenate(out).astype(dtype) if out
            else np.zeros((0, max(width, 1)), dtype=dtype))


class _CoupledSystem:
    """The beam and its vehicles as ``M q'' + C(t) q' + K(t) q = F(t)``.

    q holds the n modal displacements, then the coordinates of each sprung vehicle. M, C0 and K0
    (no axle on the span) are diagonal on the modes and, on a vehicle, its point masses and
    suspension links (:class:`~movingforce.model.vehicles.VehicleDynamics`). Each contact a (the
    spring-damper under an axle: the paper's axle spring, or the tyre of an axle mass) joins the
    vehicle point ``t_a . q`` to the deck point under it (paper eq. 22 and Appendix A,
    generalised):

        relative displacement  g_a . q - r_a,  g_a = (-phi(x_a), t_a) on (modes, vehicle)
        generalised force      f_a P_a,        f_a = (2 phi(x_a) / (mu L), -t_a)
        convective deck rate   h_a . q,        h_a = (dx_a/dt phi'(x_a), 0)

    (dx_a/dt = c left to right, -c right to left), so C(t) = C0 - sum_a C_a f_a g_a^T and
    K(t) = K0 - sum_a K_a f_a g_a^T + sum_a C_a f_a h_a^T. The matrices are never formed: the
    compiled sweep reads phi, phi' and the sparse rows t_a of
    every contact and the links of every vehicle.
    """

    def __init__(self, scenario: Scenario, road: RoadProfile):
        self.bridge = scenario.bridge
        self.road = road
        self.rough = not scenario.road.is_smooth
        self.vehicles: list[VehicleSpec] = list(scenario.vehicles)
        n = self.bridge.modes
        dofs = n
        contacts, links, stiffness, damping, speed = [], [], [], [], []
        link_mass, link_stiffness, link_damping, names = [], [], [], []
        self.sprung: dict[int, tuple[int, VehicleDynamics]] = {}
        for index, spec in enumerate(self.vehicles):
            if spec.model is None:
                raise ScenarioError(
                    f"scenario: vehicle {index + 1} has no model; set vehicle.model to "
                    "\"rigid\", \"articulated\" or \"forces\" to simulate"
                )
            if isinstance(spec.model, ForcedVehicle):
                continue
            dynamics = spec.model.dynamics
            self.sprung[index] = (dofs, dynamics)
            contacts.append(_sparse_rows(dynamics.contact_rows, dofs))
            rows = np.concatenate([dynamics.link_rows, dynamics.inertia_rows])
            links.append(_sparse_rows(rows, dofs))
            link_stiffness.extend(dynamics.link_stiffness)
            link_damping.extend(dynamics.link_damping)
            link_mass.extend([0.0] * dynamics.link_rows.shape[0])
            link_stiffness.extend([0.0] * dynamics.inertia_rows.shape[0])
            link_damping.extend([0.0] * dynamics.inertia_rows.shape[0])
            link_mass.extend(dynamics.inertia_masses)
            stiffness.extend(dynamics.contact_stiffness)
            damping.extend(dynamics.contact_damping)
            # the deck rate under an axle adds dx/dt dv/dx: its sign follows the direction
            speed.extend([spec.layout.velocity if spec.convective_velocity else 0.0]
                         * spec.layout.axles)
            names.extend(f"{index + 1}.{name}" for name in dynamics.coordinates)
            dofs += dynamics.size
        self.dofs = dofs
        self.coordinate_names = tuple(names)
        width = max([c[0].shape[1] for c in contacts], default=1)
        self.contact_index = _padded([c[0] for c in contacts], width, np.int64)
        self.contact_coef = _padded([c[1] for c in contacts], width, float)
        width = max([c[0].shape[1] for c in links], default=1)
        self.link_index = _padded([c[0] for c in links], width, np.int64)
        self.link_coef = _padded([c[1] for c in links], width, float)
        self.link_mass = np.array(link_mass, dtype=float)
        self.link_stiffness = np.array(link_stiffness, dtype=float)
        self.link_damping = np.array(link_damping, dtype=float)
        self.axle_stiffness = np.array(stiffness, dtype=float)
        self.axle_damping = np.array(damping, dtype=float)
        self.convective_speed = np.array(speed, dtype=float)
        self.mass = np.ones(dofs)
        for first, dynamics in self.sprung.values():
            self.mass[first : first + dynamics.size] = dynamics.mass
        omega, zeta = self.bridge.angular_frequencies, self.bridge.damping_ratios
        self.base_damping = np.zeros(dofs)
        self.base_stiffness = np.zeros(dofs)
        self.base_damping[:n] = 2 * zeta * omega
        self.base_stiffness[:n] = omega**2

    def _road_input(self, spec, travelled):
        """Irregularity under each axle (m) and its rate (m/s), both positive down, at the
        distances driven past the entry support (the profile's coordinate, road.py): the rate
        is c dr/ds whichever way the vehicle goes."""
        r = self.road.at(travelled)
        r_dot = (spec.layout.speed * self.road.slope_at(travelled) if spec.roughness_rate
                 else 0 * r)
        return r, r_dot

    def coupling(self, time: np.ndarray):
        """What the sweep reads at the given times.

        Returns mode shapes and slopes under every sprung-vehicle axle (T, m, n) (slopes empty
        when no vehicle uses the convective term) and the load F (T, d): static weights and
        prescribed forces on the modes, road input on modes and vehicles.
        """
        T, n = time.size, self.bridge.modes
        factor = self.bridge.modal_force_factor
        load = np.zeros((T, self.dofs))
        shapes, slopes = [], []
        for index, spec in enumerate(self.vehicles):
            model = spec.model
            path = vehicle_path(self.bridge, spec)  # a deck: this vehicle's wheel lines
            travelled = spec.layout.travelled(time)
            x = spec.layout.position_of(travelled)
            if isinstance(model, ForcedVehicle):  # the axles on the span in these steps only
                ends = x[[0, -1]]
                near = np.flatnonzero((ends.max(axis=0) >= 0.0)
                                      & (ends.min(axis=0) <= self.bridge.span))
                phi = path.mode_shapes(x[:, near])  # (T, k on the span, n)
                load[:, :n] += factor * np.einsum("tk,tkn->tn", model.forces(time)[:, near],
                                                  phi)
                continue
            phi = path.mode_shapes(x)  # (T, k, n)
            load[:, :n] += factor * (model.static_axle_weights @ phi)
            if self.rough:
                first, dynamics = self.sprung[index]
                r, r_dot = self._road_input(spec, travelled)
                # (T, k)
                road_force = dynamics.contact_stiffness * r + dynamics.contact_damping * r_dot
                load[:, :n] -= factor * np.einsum("tk,tkn->tn", road_force, phi)
                for j, column in enumerate(dynamics.contact_rows.T):
                    if not column.any():
                        continue
                    # a body's bounce column is all ones: summed, as before axle masses, so
                    # that the rigid model's arithmetic (and its results) stay bit for bit
                    load[:, first + j] += (road_force.sum(axis=1) if np.all(column == 1)
                                           else road_force @ np.ascontiguousarray(column))
            shapes.append(phi)
            if self.convective_speed.any():
                slopes.append(path.mode_shape_slopes(x))
        shapes = np.concatenate(shapes, axis=1) if shapes else np.zeros((T, 0, n))
        slopes = np.concatenate(slopes, axis=1) if slopes else np.zeros((0, 0, n))
        return shapes, slopes, load

    def initial_acceleration(self, time0: float) -> np.ndarray:
        """q'' at the start, at rest in static equilibrium (q = q' = 0): ``M^-1 F``."""
        load = self.coupling(np.array([time0]))[-1][0]
        acceleration = load / self.mass
        for first, dynamics in self.sprung.values():
            if dynamics.inertia_masses.size:  # a mass matrix that is not diagonal
                block = slice(first, first + dynamics.size)
                acceleration[block] = np.linalg.solve(dynamics.mass_matrix(), load[block])
        return acceleration

    def sweep(self, time, state, step, beta, gamma):
        """Newmark steps to the given times from ``state = (q, q', q'')`` (updated in place)."""
        from .model.numerics import coupled_newmark_sweep

        shapes, slopes, load = self.coupling(time)
        return coupled_newmark_sweep(
            self.mass, self.base_damping, self.base_stiffness, self.link_index, self.link_coef,
            self.link_mass, self.link_stiffness, self.link_damping, shapes, slopes,
            self.contact_index, self.contact_coef, self.axle_stiffness, self.axle_damping,
            self.convective_speed, self.bridge.modal_force_factor, load, step, beta, gamma,
            *state,
        )

    def contact_forces(self, time, q, q_dot) -> np.ndarray:
        """Contact force (N) of every axle of every vehicle, shape (T, total axles): the axle
        spring-damper's, or the tyre's when the axles are masses."""
        columns = []
        n = self.bridge.modes
        for index, spec in enumerate(self.vehicles):
            model = spec.model
            if isinstance(model, ForcedVehicle):
                columns.append(model.forces(time))
                continue
            first, dynamics = self.sprung[index]
            path = vehicle_path(self.bridge, spec)
            travelled = spec.layout.travelled(time)
            x = spec.layout.position_of(travelled)
            phi = path.mode_shapes(x)
            r, r_dot = self._road_input(spec, travelled)
            deck = np.einsum("tkn,tn->tk", phi, q[:, :n])
            deck_rate = np.einsum("tkn,tn->tk", phi, q_dot[:, :n])
            if spec.convective_velocity:
                deck_rate += spec.layout.velocity * np.einsum(
                    "tkn,tn->tk", path.mode_shape_slopes(x), q[:, :n])
            rows = dynamics.contact_rows
            point = q[:, first, None] * rows[:, 0]
            point_rate = q_dot[:, first, None] * rows[:, 0]
            for j in range(1, dynamics.size):
                if rows[:, j].any():
                    point = point + q[:, first + j, None] * rows[:, j]
                    point_rate = point_rate + q_dot[:, first + j, None] * rows[:, j]
            columns.append(model.static_axle_weights
                           + dynamics.contact_stiffness * (point - deck - r)
                           + dynamics.contact_damping * (point_rate - deck_rate - r_dot))
        return np.concatenate(columns, axis=1)


def simulate(
    scenario: Scenario, *, time_step: float | None = None, progress: bool | None = False
) -> Simulation:
    """Simulate the scenario's vehicles crossing its bridge.

    Parameters
    ----------
    scenario : Scenario
        Every vehicle needs a model (``rigid``, ``articulated`` or ``forces``).
    time_step : float, optional
        Integration step, s; it must divide the sampling interval. Default: the scenario's
        ``simulation.time_step`` or :func:`default_time_step`.
    progress : bool or None
        Show a progress bar over the time chunks (None: only on a terminal, for long records).

    Returns
    -------
    Simulation
        Record-time samples of responses, axle forces, modal and vehicle states, and the noisy
        record (scenario.record noise settings).
    """
    scenario.require_kinematics("simulate")
    approach = scenario.road.approach
    start = min([0.0] + [v.layout.entry_time - approach / v.layout.speed
                         for v in scenario.vehicles])
    interval, step, substeps, samples = _sampling(scenario, time_step)
    _check_memory(scenario, samples)
    warn_undersampled(scenario, scenario.record.sampling_rate, "'record.sampling_rate'")
    time = interval * np.arange(samples)

    # start early enough that every vehicle covers its road approach before the bridge
    lead_samples = int(np.ceil(-start / interval - 1e-9))
    total_steps = (lead_samples + samples - 1) * substeps

    # the road is realised in distance driven past the entry support (road.py), both ways
    far_back = min(
        s.layout.speed * (-lead_samples * interval - s.layout.entry_time) - s.layout.length
        for s in scenario.vehicles
    )
    far_ahead = max(
        s.layout.speed * (time[-1] - s.layout.entry_time) for s in scenario.vehicles
    )
    road = scenario.road.realise(far_back - 1.0, far_ahead + 1.0)
    system = _CoupledSystem(scenario, road)
    d = system.dofs

    t0 = -lead_samples * interval
    q, v = np.zeros(d), np.zeros(d)  # at rest in static equilibrium
    a = system.initial_acceleration(t0)
    kept = [(q.copy(), v.copy(), a.copy())] if lead_samples == 0 else []
    beta, gamma = scenario.simulation.beta, scenario.simulation.gamma
    chunks = range(0, total_steps, CHUNK_STEPS)
    from tqdm.auto import tqdm
    # tqdm's disable=None shows the bar only on a terminal
    disable = (not progress) if progress is not None else (None if len(chunks) > 20 else True)
    for chunk_start in tqdm(chunks, desc="simulate", unit="chunk", disable=disable, leave=False):
        indices = np.arange(chunk_start + 1, min(chunk_start + CHUNK_STEPS, total_steps) + 1)
        out = system.sweep(t0 + indices * step, (q, v, a), step, beta, gamma)
        keep = (indices % substeps == 0) & (indices >= lead_samples * substeps)
        kept.append(tuple(part[keep] for part in out))
    q, q_dot, q_ddot = (np.concatenate([np.atleast_2d(k[i]) for k in kept]) for i in range(3))
    n = scenario.bridge.modes

    on_span = np.concatenate(
        [scenario.bridge.on_span(s.layout.axle_positions(time)) for s in scenario.vehicles], axis=1
    )
    forces = system.contact_forces(time, q, q_dot)
    weights = np.concatenate(
        [np.asarray(s.model.static_axle_weights, dtype=float) for s in scenario.vehicles]
    )
    modal = (q[:, :n], q_dot[:, :n], q_ddot[:, :n])
    responses = _responses(scenario, time, modal, forces, on_span,
                           scenario.sensors.quantities, scenario.sensors.positions,
                           scenario.sensors.neutral_axis_distances)
    record = _measured_record(scenario, time, responses)
    return Simulation(
        scenario=scenario,
        time=time,
        responses=responses,
        forces=forces,
        on_span=on_span,
        modal_displacement=modal[0],
        modal_velocity=modal[1],
        modal_acceleration=modal[2],
        vehicle_displacement=q[:, n:],
        vehicle_velocity=q_dot[:, n:],
        static_axle_weights=weights,
        record=record,
        time_step=step,
        vehicle_coordinates=system.coordinate_names,
        road_profile=road,
    )


def _measured_record(scenario: Scenario, time, responses) -> Record:
    """The record the gauges (with the scenario's noise) and the axle detectors would give."""
    settings = scenario.record
    record = measure(time, responses, scenario.sensors, noise_percent=settings.noise_percent,
                     rms_noise_percent=settings.rms_noise_percent, seed=settings.seed)
    if scenario.axle_sensors is None:
        return record
    from dataclasses import replace

    from .model.detectors import simulate_signals

    signals, names = [], []
    for number, pair in enumerate(scenario.detector_pairs):  # a lane's pair: its vehicles
        seen = [s for s in scenario.vehicles if pair.sees(s)]
        signals.append(simulate_signals(
            pair, [s.layout for s in seen], [np.asarray(s.model.static_axle_weights)
                                              for s in seen], time,
            seed=_pair_seed(settings.seed, number)))
        names.extend(pair.names)
    return replace(record, axle_signals=np.concatenate(signals, axis=1), axle_names=tuple(names))


def _pair_seed(seed: int, number: int):
    """The detector noise seed of pair ``number`` (the first pair's is the single pair's)."""
    return seed if number == 0 else [seed, number]


# --- long records: streamed chunk by chunk to the output files ----------------------------------

#: cells (samples x axles) of the axle-force table formatted at a time
FORCE_CELLS = 1_000_000


@dataclass(frozen=True)
class StreamedSimulation:
    """What :func:`write_simulation` wrote, without the arrays.

    Attributes
    ----------
    samples : number of record samples written.
    time_step : integration step used, s.
    static_axle_weights : (k,) static weight of every axle (all vehicles, in order), N.
    peaks : (l,) largest absolute noise-free response of every sensor (SI units).
    chunks : number of chunks written (integration chunks holding record samples).
    largest_system : most coordinates integrated at once (modes + coordinates of the vehicles
        then on their approach or on the span).
    """

    samples: int
    time_step: float
    static_axle_weights: np.ndarray
    peaks: np.ndarray
    chunks: int
    largest_system: int


class _Active:
    """The beam and the vehicles on their approach or on the span, as a light scenario."""

    def __init__(self, scenario: Scenario, indices: list[int]):
        self.bridge = scenario.bridge
        self.road = scenario.road
        # no axle on the span, no static correction to add
        self.static_correction = scenario.static_correction and bool(indices)
        self.sensors = scenario.sensors
        self.indices = indices
        self.vehicles = tuple(scenario.vehicles[i] for i in indices)


def _stream_road(scenario: Scenario) -> RoadProfile:
    """The road a streamed simulation drives: from its approach to the far end of the span
    (in distance driven past the entry support, road.py, whichever the direction).

    A vehicle is integrated from where its approach starts (where the profile fades in from
    zero) until its last axle leaves the span, so the road is realised over that stretch only,
    whatever the record's length (the same seed gives the same road for any duration).
    """
    longest = max(s.layout.length for s in scenario.vehicles)
    return scenario.road.realise(-scenario.road.approach - longest - 1.0,
                                 scenario.bridge.span + longest + 1.0)


def _transfer(old: _CoupledSystem | None, new: _CoupledSystem, old_active, new_active, state):
    """The state (q, q', q'') of ``old``'s coordinates in ``new``'s: the modes and every
    vehicle kept carry over; a vehicle joining starts at rest in static equilibrium on the
    zero road before its approach (all zero)."""
    n = new.bridge.modes
    fresh = tuple(np.zeros(new.dofs) for _ in range(3))
    if old is None:
        return fresh
    for part, value in zip(fresh, state, strict=True):
        part[:n] = value[:n]
    where = {vehicle: k for k, vehicle in enumerate(old_active.indices)}
    for k, vehicle in enumerate(new_active.indices):
        if k in new.sprung and vehicle in where and where[vehicle] in old.sprung:
            first, dynamics = new.sprung[k]
            source = old.sprung[where[vehicle]][0]
            for part, value in zip(fresh, state, strict=True):
                part[first:first + dynamics.size] = value[source:source + dynamics.size]
    return fresh


def simulate_chunks(scenario: Scenario, *, time_step: float | None = None,
                    progress: bool | None = False):
    """Simulate chunk by chunk, integrating only the vehicles on their approach or the span.

    Memory is bounded by a chunk and the vehicles then on the bridge, whatever the record's
    length and number of vehicles. A vehicle joins at rest in static equilibrium before its
    approach (the road is zero there), so on a smooth road this is :func:`simulate`'s
    solution; on a rough road the road is realised over the approach and the span only
    (``_stream_road``), so the profile differs from :func:`simulate`'s, which spans the whole
    distance driven.

    Yields
    ------
    (time (c,) s, responses (c, l) noise-free, columns (a,) int, forces (c, a) N)
        ``forces`` are the contact forces of the axles in ``columns`` (indices into all the
        axles of all vehicles, in order), NaN off the span; the other axles are off the span.
        The last item is the time step used (a float).
    """
    from tqdm.auto import tqdm
    scenario.require_kinematics("simulate")
    for index, spec in enumerate(scenario.vehicles):  # before any work: vehicles join late
        if spec.model is None:
            raise ScenarioError(
                f"scenario: vehicle {index + 1} has no model; set vehicle.model to "
                "\"rigid\", \"articulated\" or \"forces\" to simulate"
            )
    approach = scenario.road.approach
    starts = np.array([v.layout.entry_time - approach / v.layout.speed
                       for v in scenario.vehicles])
    ends = np.array([v.layout.entry_time + (scenario.bridge.span + v.layout.length)
                     / v.layout.speed for v in scenario.vehicles])
    interval, step, substeps, samples = _sampling(scenario, time_step)
    lead_samples = int(np.ceil(-min(0.0, starts.min()) / interval - 1e-9))
    total_steps = (lead_samples + samples - 1) * substeps
    t0 = -lead_samples * interval
    road = _stream_road(scenario)
    axles = np.array([s.layout.axles for s in scenario.vehicles])
    first_column = np.concatenate([[0], np.cumsum(axles)[:-1]])
    beta, gamma = scenario.simulation.beta, scenario.simulation.gamma
    n = scenario.bridge.modes
    sensors = scenario.sensors
    system = active = None
    state = None
    chunk = max(CHUNK_STEPS - CHUNK_STEPS % substeps, substeps)  # whole samples per chunk
    chunks = range(0, max(total_steps, 1), chunk)
    disable = (not progress) if progress is not None else (None if len(chunks) > 20 else True)
    for chunk_start in tqdm(chunks, desc="simulate", unit="chunk", disable=disable,
                            leave=False):
        stop = min(chunk_start + chunk, total_steps)
        t_low, t_high = t0 + chunk_start * step, t0 + stop * step
        indices = [int(i) for i in np.flatnonzero((starts <= t_high) & (ends >= t_low))]
        if active is None or indices != active.indices:
            previous, previous_active = system, active
            active = _Active(scenario, indices)
            system = _CoupledSystem(active, road)
            state = _transfer(previous, system, previous_active, active, state)
            if previous is None:
                state = (state[0], state[1], system.initial_acceleration(t0))
        steps = np.arange(chunk_start + 1, stop + 1)
        kept = (steps % substeps == 0) & (steps >= lead_samples * substeps)
        parts: list[list[np.ndarray]] = [[], [], []]
        numbers = []  # sample numbers of the kept steps
        if chunk_start == 0 and lead_samples == 0:  # the first sample, t = 0, before stepping
            for part, value in zip(parts, state, strict=True):
                part.append(value[None].copy())
            numbers.append(np.zeros(1, dtype=np.int64))
        if steps.size:
            out = system.sweep(t0 + steps * step, state, step, beta, gamma)
            for part, value in zip(parts, out, strict=True):
                part.append(value[kept])
            numbers.append(steps[kept] // substeps - lead_samples)
        numbers = np.concatenate(numbers)
        if not numbers.size:
            continue
        q, q_dot, q_ddot = (np.concatenate(part) for part in parts)
        time = interval * numbers.astype(float)
        if indices:
            on_span = np.concatenate([scenario.bridge.on_span(s.layout.axle_positions(time))
                                      for s in active.vehicles], axis=1)
            forces = system.contact_forces(time, q, q_dot)
            columns = np.concatenate([first_column[i] + np.arange(axles[i])
                                      for i in indices])
        else:
            on_span = np.zeros((time.size, 0), dtype=bool)
            forces = np.zeros((time.size, 0))
            columns = np.zeros(0, dtype=np.int64)
        modal = (q[:, :n], q_dot[:, :n], q_ddot[:, :n])
        responses = _responses(active, time, modal, forces, on_span, sensors.quantities,
                               sensors.positions, sensors.neutral_axis_distances)
        yield time, responses, columns, np.where(on_span, forces, np.nan)
    yield step


class _TableWriter:
    """Rows of a table appended chunk by chunk to a temporary file beside ``path``, renamed
    into place by :meth:`close` (:func:`movingforce.formats.outputs.atomic_output`, or
    :func:`movingforce.formats.outputs.atomic_path` for HDF5): CSV (``%.10g``, empty cells for
    NaN, as :func:`movingforce.formats.recordio.write_record`), Parquet (row groups of
    :data:`movingforce.formats.recordio.WRITE_ROWS`) or HDF5 (one resizable dataset per column)
    by extension."""

    def __init__(self, path, names: list[str], kind: str = "csv"):
        from .formats.outputs import atomic_output

        self.names = names
        self.kind = kind
        self._held: list[np.ndarray] = []
        self._count = 0
        if kind == "hdf5":  # h5py writes and reads back: a named temporary file, renamed
            from pathlib import Path

            import h5py

            from .formats.outputs import atomic_path

            self._output = atomic_path(Path(path))
            self._hdf5 = h5py.File(self._output.__enter__(), "w", track_order=True)
            for name in names:
                self._hdf5.create_dataset(name, shape=(0,), maxshape=(None,), dtype="f8",
                                          chunks=(WRITE_CHUNK,))
            return
        self._output = atomic_output(path, "w" if kind == "csv" else "wb")
        self._handle = self._output.__enter__()
        if kind == "csv":
            self._handle.write(",".join(names) + "\n")
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            self._schema = pa.schema([(name, pa.float64()) for name in names])
            self._parquet = pq.ParquetWriter(self._handle, self._schema)

    def write(self, table: np.ndarray) -> None:
        """Append rows (c, columns)."""
        if self.kind == "csv":
            if np.isfinite(table).all():  # Python's %, as np.char.mod, row by row: faster
                line = ",".join(["%.10g"] * table.shape[1])
                self._handle.write("\n".join(line % tuple(row) for row in table.tolist())
                                   + "\n")
            else:
                from .formats.csv_tables import format_rows

                self._handle.write("\n".join(format_rows(table)) + "\n")
        elif self.kind == "parquet":
            self._held.append(table)
            self._count += table.shape[0]
            if self._count >= WRITE_CHUNK:
                self._flush()
        else:
            for j, name in enumerate(self.names):
                data = self._hdf5[name]
                data.resize((data.shape[0] + table.shape[0],))
                data[-table.shape[0]:] = table[:, j]

    def _flush(self) -> None:
        import pyarrow as pa

        if not self._held:
            return
        table = np.concatenate(self._held)
        self._held, self._count = [], 0
        arrays = [pa.array(table[:, j]) for j in range(table.shape[1])]
        self._parquet.write_table(pa.Table.from_arrays(arrays, schema=self._schema),
                                  row_group_size=WRITE_CHUNK)

    def close(self, error: BaseException | None = None) -> None:
        """Finish and rename into place; with ``error``, remove the temporary file."""
        failure = None
        try:
            if self.kind == "hdf5":
                self._hdf5.close()
            elif self.kind == "parquet":
                if error is None:
                    self._flush()
                self._parquet.close()
        except BaseException as problem:  # finishing failed: remove the file, then raise
            failure = problem
        reason = error or failure
        if reason is None:
            self._output.__exit__(None, None, None)
            return
        self._output.__exit__(type(reason), reason, reason.__traceback__)
        if failure is not None:
            raise failure


#: rows per Parquet row group and HDF5 chunk
WRITE_CHUNK = 65_536


class _ForceWriter:
    """The true axle forces as ``time,axle_1..axle_k`` (files.write_forces' layout, empty
    cells off the span), streamed: only the axles then on the span are formatted; a
    ``.parquet`` path: the same columns, NaN off the span."""

    def __init__(self, path, axles: int):
        from pathlib import Path

        from .formats.csv_tables import axle_names
        from .formats.outputs import atomic_output


        self.axles = axles
        self._table = None  # a Parquet file: every axle's column, NaN off the span
        if Path(str(path)).suffix.lower() == ".parquet":
            self._table = _TableWriter(path, ["time", *axle_names(axles)], "parquet")
            return
        self._output = atomic_output(path)
        self._handle = self._output.__enter__()
        self._handle.write(",".join(["time", *axle_names(axles)]) + "\n")

    def write(self, time, columns, forces) -> None:
        if self._table is not None:
            table = np.full((time.size, self.axles + 1), np.nan)
            table[:, 0] = time
            table[:, 1 + np.asarray(columns)] = forces
            self._table.write(table)
            return
        rows = max(1, FORCE_CELLS // max(1, columns.size))
        for low in range(0, time.size, rows):
            self._write(time[low:low + rows], columns, forces[low:low + rows])

    def _write(self, time, columns, forces) -> None:
        lines = _text(time)
        present = np.isfinite(forces).any(axis=0)  # axles off the span: empty cells alone
        columns, forces = columns[present], forces[:, present]
        if columns.size:
            order = np.argsort(columns)
            columns, forces = columns[order], forces[:, order]
            text = _text(forces)
            gaps = np.diff(np.concatenate([[-1], columns]))  # commas before each cell
            for j, gap in enumerate(gaps):
                lines = lines + "," * int(gap) + text[:, j]
            tail = self.axles - 1 - int(columns[-1])
        else:
            tail = self.axles
        lines = lines + "," * tail
        self._handle.write("\n".join(lines) + "\n")

    def close(self, error: BaseException | None = None) -> None:
        if self._table is not None:
            self._table.close(error)
            return
        if error is None:
            self._output.__exit__(None, None, None)
        else:
            self._output.__exit__(type(error), error, error.__traceback__)


def _text(values: np.ndarray) -> np.ndarray:
    """``%.10g`` of every value (as np.char.mod, by Python's %, faster), "" for NaN; object
    array of the same shape."""
    flat = [f"{v:.10g}" if v == v else "" for v in values.ravel().tolist()]
    return np.array(flat, dtype=object).reshape(values.shape)


class _Noise:
    """:func:`movingforce.model.measure.add_noise`, sample block by sample block: the same seeded
    draws in the same order, so a streamed record equals the one measured at once.

    The RMS-relative part needs every channel's RMS over the whole record (``rms``)."""

    def __init__(self, settings, channels: int, samples: int, rms=None):
        self.percent = settings.noise_percent
        self.rms_percent = settings.rms_noise_percent
        self.rms = rms
        self._relative = np.random.default_rng(settings.seed)
        self._additive = np.random.default_rng(settings.seed)
        if self.percent and self.rms_percent:  # add_noise draws the relative noise first
            left = samples * channels
            while left:
                take = min(left, 1 << 20)
                self._additive.standard_normal(take)
                left -= take

    def __call__(self, values: np.ndarray) -> np.ndarray:
        noisy = values
        if self.percent:
            noisy = noisy * (1.0 + self.percent / 100.0
                             * self._relative.standard_normal(values.shape))
        if self.rms_percent:
            noisy = noisy + (self.rms_percent / 100.0 * self.rms
                             * self._additive.standard_normal(values.shape))
        return noisy


class _DetectorSignals:
    """detectors.simulate_signals block by block (the same pulses, drift and seeded
    noise, drawn in the same order) of one pair, from the vehicles it sees."""

    def __init__(self, axle_sensors, scenario: Scenario, seed):
        from .model.detectors import VOLTS_PER_NEWTON

        self.sensors = axle_sensors
        self._rng = np.random.default_rng([*np.atleast_1d(seed).tolist(), 8608])
        hits, widths, heights = [], [], []
        for spec in (s for s in scenario.vehicles if axle_sensors.sees(s)):
            layout = spec.layout
            weights = np.asarray(spec.model.static_axle_weights, dtype=float)
            at = np.column_stack([layout.times_at(x) for x in axle_sensors.positions])
            for times, weight in zip(at, weights, strict=True):
                heights.append(VOLTS_PER_NEWTON * abs(weight))
                hits.append(list(times))
                widths.append(axle_sensors.contact_length / layout.speed)
        self.hits = np.array(hits).reshape(-1, 2)
        self.widths = np.array(widths)
        self.heights = np.array(heights)
        self.reference = float(np.mean(heights)) if heights else 1.0
        self._phase = self._rng.uniform(0, 6.3, 2)

    def __call__(self, time: np.ndarray) -> np.ndarray:
        signals = np.zeros((time.size, 2))
        near = np.flatnonzero(((self.hits + self.widths[:, None]) >= time[0]).any(axis=1)
                              & ((self.hits - self.widths[:, None]) <= time[-1]).any(axis=1))
        for axle in near:
            for s in range(2):
                phase = (time - self.hits[axle, s]) / self.widths[axle]
                inside = np.abs(phase) < 0.5
                signals[inside, s] += self.heights[axle] * np.cos(np.pi * phase[inside]) ** 2
        drift = 0.2 * self.reference * np.sin(2 * np.pi * 0.05 * time[:, None] + self._phase)
        noise = (self.sensors.noise_percent / 100 * self.reference
                 * self._rng.standard_normal(signals.shape))
        return signals + drift + noise


def _require_models(scenario: Scenario) -> None:
    """Every vehicle of a scenario to simulate needs a model (ScenarioError naming it)."""
    for index, spec in enumerate(scenario.vehicles):
        if spec.model is None:
            raise ScenarioError(
                f"scenario: vehicle {index + 1} has no model; set vehicle.model to "
                "\"rigid\", \"articulated\" or \"forces\" to simulate")


def _write_spooled(spool, record, scenario: Scenario, samples: int, squares, detectors) -> None:
    """Write the noise-free responses spooled to ``spool`` with the noise of
    ``record.rms_noise_percent``, whose scale (each gauge's RMS over the whole record, from
    ``squares``) is known only once the record is complete; read back in 4 MB blocks."""
    count = scenario.sensors.count
    noise = _Noise(scenario.record, count, samples, rms=np.sqrt(squares / max(samples, 1)))
    spool.seek(0)
    width = 1 + count
    block = max(1, (1 << 22) // (8 * width))
    while raw := spool.read(8 * width * block):
        table = np.frombuffer(raw, dtype=float).reshape(-1, width)
        record.write(_row_block(table[:, 0], noise(table[:, 1:]), detectors))


def write_simulation(scenario: Scenario, output, forces=None, *, time_step: float | None = None,
                     progress: bool | None = None, on_chunk=None) -> StreamedSimulation:
    """Simulate the scenario and stream its record (and true axle forces) to files.

    Memory stays bounded whatever the record's length and number of vehicles: only the
    vehicles on their approach or on the span are integrated (:func:`simulate_chunks`) and
    every chunk is written as it is computed, to temporary files renamed into place at the end
    (an interrupted run leaves the previous files). The record is :func:`simulate`'s: the same
    noise (``record.noise_percent``, ``rms_noise_percent``, seed) and axle-detector signals;
    a rough road is realised over the approach and the span only (see
    :func:`simulate_chunks`). With ``rms_noise_percent`` the noise-free responses are first
    spooled to a temporary binary file beside ``output`` (the noise needs the record's RMS).

    Parameters
    ----------
    scenario : Scenario
        Every vehicle needs a model.
    output : path
        Record to write: CSV, Parquet or HDF5 by extension (``time`` in float seconds).
    forces : path, optional
        True axle forces CSV, ``time,axle_1..axle_k`` (all axles of all vehicles, in order),
        N, empty cells where an axle is off the span.
    time_step : float, optional
        Integration step, s (see :func:`simulate`).
    progress : bool or None
        Progress bar over the chunks (None: on a terminal, for long records).
    on_chunk : callable, optional
        Called with ``(time, columns, forces)`` of every chunk (see :func:`simulate_chunks`).

    Returns
    -------
    StreamedSimulation
        Samples, step, static axle weights and peak responses.

    Raises
    ------
    ScenarioError
        Before any work, when the estimate (:func:`estimate_simulation`) exceeds a folder's
        free space, the available memory or :data:`MAX_SIMULATION_HOURS` (:func:`check_resources`).
    """
    import tempfile
    from pathlib import Path

    from .formats.paths import is_stdout
    from .formats.recordio import record_format

    scenario.require_kinematics("simulate")
    output = Path(output)
    kind = "csv" if is_stdout(output) else record_format(output, written=True)
    sensors = scenario.sensors
    names = ["time", *sensors.names]
    detectors = None
    if scenario.axle_sensors is not None:
        detectors = [_DetectorSignals(pair, scenario, _pair_seed(scenario.record.seed, number))
                     for number, pair in enumerate(scenario.detector_pairs)]
        for pair in scenario.detector_pairs:
            names.extend(pair.names)
    _require_models(scenario)  # before the estimate reads them
    check_resources(estimate_simulation(scenario, output, forces, time_step=time_step))
    warn_undersampled(scenario, scenario.record.sampling_rate, "'record.sampling_rate'")
    stream = simulate_chunks(scenario, time_step=time_step, progress=progress)
    weights = np.concatenate([np.asarray(s.model.static_axle_weights, dtype=float)
                              if s.model is not None else np.zeros(s.layout.axles)
                              for s in scenario.vehicles])
    first = next(stream)  # the scenario's checks, before any file is opened
    spool = None
    if scenario.record.rms_noise_percent:
        spool = tempfile.TemporaryFile(dir=output.parent if output.parent.exists() else None)
    record = _TableWriter(output, names, kind)
    force_file = _ForceWriter(forces, weights.size) if forces is not None else None
    peaks = np.zeros(sensors.count)
    squares = np.zeros(sensors.count)
    samples = chunks = largest = 0
    noise = None
    try:
        for item in itertools.chain([first], stream):
            if isinstance(item, float):
                step = item
                break
            time, responses, columns, axle_forces = item
            chunks += 1
            largest = max(largest, scenario.bridge.modes + _dofs(scenario, columns))
            peaks = np.maximum(peaks, np.abs(responses).max(axis=0))
            squares += np.sum(responses**2, axis=0)
            samples += time.size
            if force_file is not None:
                force_file.write(time, columns, axle_forces)
            if on_chunk is not None:
                on_chunk(time, columns, axle_forces)
            if spool is not None:
                spool.write(np.column_stack([time, responses]).tobytes())
                continue
            if noise is None:
                noise = _Noise(scenario.record, sensors.count, _samples(scenario))
            record.write(_row_block(time, noise(responses), detectors))
        if spool is not None:
            _write_spooled(spool, record, scenario, samples, squares, detectors)
    except BaseException as error:
        try:  # both temporary files go, whatever closing the first raises
            record.close(error)
        finally:
            if force_file is not None:
                force_file.close(error)
        raise
    finally:
        if spool is not None:
            spool.close()
    record.close()
    if force_file is not None:
        force_file.close()
    return StreamedSimulation(samples, step, weights, peaks, chunks, largest)


# --- up front: what a streamed simulation will cost ------------------------------------------

#: Bytes of one CSV cell as written (``%.10g`` and its comma: about ten digits, a sign, a point
#: and an exponent); a Parquet or HDF5 cell is a float64.
CSV_CELL_BYTES, BINARY_CELL_BYTES = 14, 8
#: The work model of a streamed simulation, seconds on one core (measured: a 2-axle crossing
#: sampled at 50 kHz, a 1000-axle train of prescribed forces; good to a factor of about 2):
#: per record sample (responses, noise, CSV), per integration step, per axle and step.
SECONDS_PER_SAMPLE, SECONDS_PER_STEP, SECONDS_PER_AXLE_STEP = 2e-5, 1e-6, 2e-8
MAX_SIMULATION_HOURS = 24.0
"""Longest simulation started, hours of estimated work (a day): a longer one is refused up
front with the estimate (split the record with 'record.duration' and the vehicles'
entry times)."""


@dataclass(frozen=True)
class SimulationEstimate:
    """What a streamed simulation (:func:`write_simulation`) will cost, estimated before it
    starts.

    Attributes
    ----------
    samples : record samples; steps : integration steps.
    disk : {folder: bytes} written to each folder (record, forces, the RMS noise's spool).
    memory : bytes held at once (a chunk of steps and the vehicles then on the bridge).
    seconds : estimated run time on one core, s (:data:`SECONDS_PER_SAMPLE` and co.).
    """

    samples: int
    steps: int
    disk: dict
    memory: float
    seconds: float

    def text(self) -> str:
        """One line: samples, bytes written, memory and time."""
        return (f"{self.samples:.3g} samples, {self.steps:.3g} steps: about "
                f"{_size(sum(self.disk.values()))} written, {_size(self.memory)} of memory and "
                f"{_duration(self.seconds)} of work")


def _size(value: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if value >= scale:
            return f"{value / scale:.3g} {unit}"
    return f"{value / 1e3:.3g} kB"


def _duration(seconds: float) -> str:
    for unit, scale in (("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds:.2g} s"


def _existing(folder):
    """The nearest existing folder of a path (where its files will be written)."""
    from pathlib import Path

    folder = Path(folder).absolute()
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


def estimate_simulation(scenario: Scenario, output, forces=None, *,
                        time_step: float | None = None) -> SimulationEstimate:
    """Estimate samples, steps, disk, memory and time of :func:`write_simulation` without
    simulating (a few array operations on the vehicles).

    Parameters
    ----------
    scenario, output, forces, time_step
        As for :func:`write_simulation` (``output``'s extension sets the cell size; ``-``,
        standard output, takes no disk).
    """
    from pathlib import Path

    scenario.require_kinematics("simulate")
    interval, step, substeps, samples = _sampling(scenario, time_step)
    vehicles = scenario.vehicles
    approach, span = scenario.road.approach, scenario.bridge.span
    starts = np.array([v.layout.entry_time - approach / v.layout.speed for v in vehicles])
    ends = np.array([v.layout.entry_time + (span + v.layout.length) / v.layout.speed
                     for v in vehicles])
    lead = np.ceil(-min(0.0, starts.min()) / interval - 1e-9)
    steps = int((lead + samples - 1) * substeps)
    t0, t1 = -lead * interval, (samples - 1) * interval
    axles = np.array([v.layout.axles for v in vehicles], dtype=float)
    dofs = np.array([0 if isinstance(v.model, ForcedVehicle) or v.model is None
                     else v.model.dynamics.size for v in vehicles], dtype=float)
    active = np.clip(np.minimum(ends, t1) - np.maximum(starts, t0), 0.0, None)
    axle_steps = float(np.sum(axles * active)) / step
    # the most axles and coordinates integrated at once: a sweep over entries and exits
    order = np.argsort(np.concatenate([starts, ends]), kind="stable")
    sign = np.concatenate([np.ones(len(vehicles)), -np.ones(len(vehicles))])[order]
    peak_axles = float(np.max(np.cumsum(sign * np.tile(axles, 2)[order]), initial=0.0))
    peak_dofs = float(np.max(np.cumsum(sign * np.tile(dofs, 2)[order]), initial=0.0))
    sensors, modes = scenario.sensors.count, scenario.bridge.modes
    detectors = 2 * len(scenario.detector_pairs)
    chunk = max(CHUNK_STEPS - CHUNK_STEPS % substeps, substeps)
    per_chunk = chunk / substeps + 1
    coordinates = modes + peak_dofs
    memory = 8.0 * (chunk * (2 * peak_axles * modes + 6 * coordinates)
                    + per_chunk * (2 * sensors * peak_axles + 4 * (sensors + peak_axles))
                    + 3 * sensors * modes)
    binary = Path(str(output)).suffix.lower() in (".parquet", ".pq", ".h5", ".hdf5")
    disk: dict = {}

    def add(path, size):
        if path is not None and str(path) != "-":
            folder = _existing(Path(path).parent)
            disk[folder] = disk.get(folder, 0.0) + size

    cell = BINARY_CELL_BYTES if binary else CSV_CELL_BYTES
    add(output, samples * (1 + sensors + detectors) * cell)
    if scenario.record.rms_noise_percent:  # the spool of the noise-free responses
        add(output, samples * (1 + sensors) * 8.0)
    if forces is not None:  # empty cells (a comma) where an axle is off the span
        on_span = float(np.sum(axles * np.minimum(span / np.array(
            [v.layout.speed for v in vehicles]) / interval + 1, samples)))
        add(forces, samples * (CSV_CELL_BYTES + axles.sum()) + on_span * (CSV_CELL_BYTES - 1))
    cells = samples * (1 + sensors + detectors)
    seconds = (samples * SECONDS_PER_SAMPLE + steps * SECONDS_PER_STEP
               + axle_steps * SECONDS_PER_AXLE_STEP + cells * 1e-7)
    return SimulationEstimate(samples, steps, disk, memory, seconds)


def _available_memory() -> float:
    """Bytes of memory available to a new allocation (MemAvailable, else the RAM)."""
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return _physical_memory()


def check_resources(estimate: SimulationEstimate) -> None:
    """Refuse, in one line with the estimate, a simulation this machine cannot serve: more
    bytes than a folder's free space (shutil.disk_usage), more memory than is available, or
    more than :data:`MAX_SIMULATION_HOURS` of work."""
    import shutil

    for folder, need in estimate.disk.items():
        try:
            free = shutil.disk_usage(folder).free
        except OSError:
            continue
        if need > free:
            raise ScenarioError(f"scenario: the simulation would write about {_size(need)} to "
                                f"'{folder}', which has {_size(free)} free ({estimate.text()})"
                                ": lower 'record.sampling_rate' or 'record.duration'")
    available = _available_memory()
    if estimate.memory > available:
        raise ScenarioError(f"scenario: the simulation would need about "
                            f"{_size(estimate.memory)} of memory, {_size(available)} is "
                            f"available ({estimate.text()}): fewer sensors or axles at once")
    if estimate.seconds > MAX_SIMULATION_HOURS * 3600:
        raise ScenarioError(f"scenario: the simulation would take about "
                            f"{_duration(estimate.seconds)}, more than "
                            f"{MAX_SIMULATION_HOURS:g} h ({estimate.text()}): lower "
                            "'record.sampling_rate' or 'record.duration', or split the record")


def _samples(scenario: Scenario) -> int:
    """Samples of the record: its duration, or the whole crossing."""
    interval = scenario.record.sampling_interval
    duration = scenario.record.duration or scenario.crossing_end()
    return int(np.ceil(duration / interval - 1e-9)) + 1


def _sampling(scenario: Scenario, time_step: float | None) -> tuple[float, float, int, int]:
    """(sampling interval s, integration step s, steps per sample, samples) of a simulation.

    The step is ``time_step``, else the scenario's ``simulation.time_step``, else
    :func:`default_time_step`; it must divide the sampling interval (ScenarioError).
    """
    interval = scenario.record.sampling_interval
    step = time_step or scenario.simulation.time_step or default_time_step(scenario)
    substeps = int(round(interval / step))
    if substeps < 1 or abs(substeps * step - interval) > 1e-9 * interval:
        raise ScenarioError(
            f"scenario: 'simulation.time_step' ({step} s) must divide the sampling interval "
            f"({interval} s)"
        )
    return interval, interval / substeps, substeps, _samples(scenario)


def _dofs(scenario: Scenario, columns: np.ndarray) -> int:
    """Vehicle coordinates integrated in a chunk (those of the vehicles owning ``columns``)."""
    axles = np.cumsum([s.layout.axles for s in scenario.vehicles])
    owners = np.unique(np.searchsorted(axles, columns, side="right"))
    return sum(scenario.vehicles[i].model.dynamics.size for i in owners
               if not isinstance(scenario.vehicles[i].model, ForcedVehicle))


def _row_block(time, values, detectors) -> np.ndarray:
    columns = [time, values]
    for pair in detectors or ():
        columns.append(pair(time))
    return np.column_stack(columns)
