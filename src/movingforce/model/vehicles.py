"""Vehicles crossing the bridge: axle layouts, prescribed forces, rigid and articulated vehicles.

An axle layout is the speed c (m/s, > 0), the axle offsets (m behind the first axle,
``axle_offsets[0] == 0``), the entry time (s, record time when the first axle is over the support
it enters over) and the direction of travel: ``left_to_right`` (the default; it enters over the
left support, x = 0) or ``right_to_left`` (it enters over the right end, x = L, the bridge's total
length). Positions are always in the bridge's frame, x from the left support. Axle i has
travelled ``s_i(t) = c (t - entry_time) - axle_offsets[i]`` past the entry support and is at
``x_i(t) = s_i(t)`` (left to right) or ``x_i(t) = L - s_i(t)`` (right to left).

Two models share that layout:

* :class:`ForcedVehicle` - axle forces prescribed as constant weights plus optional harmonics.
* :class:`RigidVehicle` - a rigid body in bounce and pitch on one spring and one damper per axle
  (paper eqs 15-22 for two axles, generalised to any number of axles), optionally with unsprung
  axle masses on tyres.
* :class:`ArticulatedVehicle` - a tractor and a semitrailer, two such bodies joined at a hitch
  pin, each on its own axles (with or without axle masses).

The two sprung models reduce to the same linear equations, :class:`VehicleDynamics`, which the
simulator couples to the bridge.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import ScenarioError

GRAVITY = 9.80665
"""Standard gravity, m/s^2."""


def _as_axle_array(value, axles: int, name: str) -> np.ndarray:
    """Broadcast one value, or one per axle, to an array of length ``axles``."""
    array = np.atleast_1d(np.asarray(value, dtype=float))
    if array.size == 1:
        array = np.full(axles, array.item())
    if array.shape != (axles,):
        raise ScenarioError(
            f"{name} must be one value or one per axle ({axles}), got {array.size} values"
        )
    if not np.all(np.isfinite(array)):
        raise ScenarioError(f"{name} must be finite numbers")
    return array


DIRECTIONS = ("left_to_right", "right_to_left")
"""Directions of travel: towards increasing x (entering over the left support) or decreasing x
(entering over the right end)."""


@dataclass(frozen=True)
class AxleLayout:
    """Where the axles are: speed (m/s), offsets behind the first axle (m), entry time (s) and
    direction of travel.

    ``entry_time`` is the record time at which the first axle is over the support the vehicle
    enters over: the left support for ``"left_to_right"``, the right end for
    ``"right_to_left"``, which needs ``bridge_length`` (m, the bridge's total length) to place
    it. Positions (:meth:`axle_positions`) are in the bridge's frame whatever the direction.
    """

    speed: float
    axle_offsets: tuple[float, ...] = (0.0,)
    entry_time: float = 0.0
    direction: str = "left_to_right"
    bridge_length: float | None = None

    def __post_init__(self) -> None:
        if not np.isfinite(self.speed) or self.speed <= 0:
            raise ScenarioError(
                f"vehicle.speed must be a positive number (m/s, in the direction of travel), "
                f"got {self.speed!r}"
            )
        offsets = np.asarray(self.axle_offsets, dtype=float)
        if offsets.ndim != 1 or offsets.size == 0:
            raise ScenarioError("vehicle.axle_offsets must be a non-empty list of numbers")
        if not np.all(np.isfinite(offsets)):
            raise ScenarioError("vehicle.axle_offsets must be finite numbers")
        if offsets[0] != 0.0:
            raise ScenarioError(
                f"vehicle.axle_offsets[0] must be 0 (the first axle), got {offsets[0]!r}"
            )
        if np.any(np.diff(offsets) <= 0):
            raise ScenarioError("vehicle.axle_offsets must be strictly increasing")
        if not np.isfinite(self.entry_time):
            raise ScenarioError("vehicle.entry_time must be a finite number")
        if self.direction not in DIRECTIONS:
            raise ScenarioError(f"vehicle.direction must be one of {', '.join(DIRECTIONS)}, "
                                f"got {self.direction!r}")
        if self.bridge_length is not None:
            if not (np.isfinite(self.bridge_length) and self.bridge_length > 0):
                raise ScenarioError(f"vehicle.bridge_length must be a positive length (m), got "
                                    f"{self.bridge_length!r}")
            object.__setattr__(self, "bridge_length", float(self.bridge_length))
        elif self.direction == "right_to_left":
            raise ScenarioError("vehicle.bridge_length is missing: a right_to_left layout "
                                "enters over the right end, at the bridge's total length (m)")
        object.__setattr__(self, "axle_offsets", tuple(float(o) for o in offsets))

    @property
    def axles(self) -> int:
        """Number of axles."""
        return len(self.axle_offsets)

    @cached_property
    def offsets(self) -> np.ndarray:
        """Axle offsets as an array, m."""
        return np.asarray(self.axle_offsets)

    @property
    def length(self) -> float:
        """Distance from the first to the last axle, m."""
        return self.axle_offsets[-1]

    @property
    def leftward(self) -> bool:
        """True for ``right_to_left``: x decreases as the vehicle drives."""
        return self.direction == "right_to_left"

    @property
    def velocity(self) -> float:
        """dx/dt of every axle, m/s: the speed, negative right to left."""
        return -self.speed if self.leftward else self.speed

    def travelled(self, time) -> np.ndarray:
        """Distance s_i(t) (m) each axle has driven past the entry support (negative on the
        approach), shape ``time.shape + (k,)``; the road profile is read at it."""
        time = np.asarray(time, dtype=float)
        driven = self.speed * (time - self.entry_time)
        out = np.empty(time.shape + (self.offsets.size,))
        for axle, offset in enumerate(self.offsets):  # a few axles: one long loop each
            np.subtract(driven, offset, out=out[..., axle])
        return out

    def position_of(self, travelled):
        """Bridge position x (m from the left support) of a distance driven past the entry
        support (m): the distance itself left to right (the same array), ``L - s`` right to
        left."""
        return self.bridge_length - travelled if self.leftward else travelled

    def distance_to(self, x):
        """Distance (m) from the entry support to bridge position ``x`` along the direction of
        travel (negative on the approach): x left to right, ``L - x`` right to left."""
        return self.bridge_length - x if self.leftward else x

    def axle_positions(self, time) -> np.ndarray:
        """Positions x_i(t) (m from the left support) of every axle, shape ``time.shape + (k,)``."""
        return self.position_of(self.travelled(time))

    def times_at(self, x: float) -> np.ndarray:
        """Record time (s) at which each axle is over bridge position ``x`` (m), (k,)."""
        return self.entry_time + (self.distance_to(x) + self.offsets) / self.speed

    def entry_times(self) -> np.ndarray:
        """Record time at which each axle is over the entry support (the left one left to
        right, the right end right to left), s."""
        return self.entry_time + self.offsets / self.speed

    def exit_times(self, span: float) -> np.ndarray:
        """Record time at which each axle is over the exit support, ``span`` (m: the bridge's
        total length) past the entry support, s."""
        return self.entry_time + (span + self.offsets) / self.speed


@dataclass(frozen=True)
class Harmonic:
    """A harmonic term A_i sin(2 pi f t + phi_i) added to every axle force (N, Hz, rad)."""

    amplitude: tuple[float, ...]
    frequency: float
    phase: tuple[float, ...] = (0.0,)


@dataclass(frozen=True)
class ForcedVehicle:
    """Axle forces prescribed in time: constant weights plus optional harmonics.

    ``P_i(t) = axle_weights[i] + sum_h A_hi sin(2 pi f_h (t - t_i) + phi_hi)`` where t_i is the
    time axle i enters the span (so a harmonic starts in the same phase for every axle).
    """

    layout: AxleLayout
    axle_weights: tuple[float, ...]
    harmonics: tuple[Harmonic, ...] = ()

    def __post_init__(self) -> None:
        k = self.layout.axles
        weights = _as_axle_array(self.axle_weights, k, "vehicle.axle_weights")
        object.__setattr__(self, "axle_weights", tuple(weights))
        checked = []
        for h in self.harmonics:
            if not np.isfinite(h.frequency) or h.frequency < 0:
                raise ScenarioError("vehicle.harmonics.frequency must be a number >= 0 (Hz)")
            checked.append(
                Harmonic(
                    tuple(_as_axle_array(h.amplitude, k, "vehicle.harmonics.amplitude")),
                    float(h.frequency),
                    tuple(_as_axle_array(h.phase, k, "vehicle.harmonics.phase")),
                )
            )
        object.__setattr__(self, "harmonics", tuple(checked))

    @property
    def static_axle_weights(self) -> np.ndarray:
        """Constant part of each axle force, N."""
        return np.asarray(self.axle_weights)

    def forces(self, time) -> np.ndarray:
        """Axle forces (N) at the given record times, shape ``time.shape + (k,)``."""
        time = np.asarray(time, dtype=float)
        forces = np.broadcast_to(self.static_axle_weights, time.shape + (self.layout.axles,))
        forces = np.array(forces)
        local_time = time[..., None] - self.layout.entry_times()
        for h in self.harmonics:
            forces += np.asarray(h.amplitude) * np.sin(
                2 * np.pi * h.frequency * local_time + np.asarray(h.phase)
            )
        return forces


@dataclass(frozen=True, eq=False)
class VehicleDynamics:
    """Linear equations of a sprung vehicle about its static equilibrium on a level road.

    The coordinates ``q`` (d,) are the vehicle's degrees of freedom, m or rad, positive down (a
    pitch positive when the points behind the pivot go down), measured from static equilibrium.
    Every model reduces to three kinds of terms:

    * inertia: ``M = diag(mass) + sum_p m_p b_p b_p^T``, the point masses m_p (``inertia_masses``)
      moving as ``b_p . q`` (``inertia_rows``): a body whose centre of mass is not a coordinate
      (the semitrailer, located through the hitch);
    * internal links (suspensions): a spring-damper of stiffness k_s and damping c_s whose
      compression is ``l_s . q`` (``link_rows``), adding ``k_s l_s l_s^T`` to the stiffness and
      ``c_s l_s l_s^T`` to the damping;
    * contacts (one per axle, in axle order): the spring-damper between the vehicle point
      ``t_a . q`` (``contact_rows``) and the deck under the axle (deflection w_a, road r_a):
      ``P_a = W_a + k_a (t_a . q - w_a - r_a) + c_a d/dt(t_a . q - w_a - r_a)`` is the force on
      the deck, and ``-(P_a - W_a) t_a`` acts on the vehicle.

    ``gravity_load`` (d,) is the generalised weight of the bodies (N, N m) and ``axle_weights``
    (k,) the weight m_a g of each axle mass (N; zero without axle masses). The static contact
    forces are ``W = k_a t_a . K^-1 gravity_load + m_a g``: the bodies rest on their springs
    (suspension and tyre in series) and an axle's own weight goes straight to its tyre.
    """

    coordinates: tuple[str, ...]
    mass: np.ndarray
    inertia_rows: np.ndarray
    inertia_masses: np.ndarray
    link_rows: np.ndarray
    link_stiffness: np.ndarray
    link_damping: np.ndarray
    contact_rows: np.ndarray
    contact_stiffness: np.ndarray
    contact_damping: np.ndarray
    gravity_load: np.ndarray
    axle_weights: np.ndarray

    @property
    def size(self) -> int:
        """Number of coordinates d."""
        return self.mass.size

    def mass_matrix(self) -> np.ndarray:
        """d x d mass matrix, kg (kg m, kg m^2)."""
        R = self.inertia_rows
        return np.diag(self.mass) + R.T @ (self.inertia_masses[:, None] * R)

    def stiffness_matrix(self) -> np.ndarray:
        """d x d stiffness on a rigid road (links and contacts), N/m (N, N m/rad)."""
        L, T = self.link_rows, self.contact_rows
        return (L.T @ (self.link_stiffness[:, None] * L)
                + T.T @ (self.contact_stiffness[:, None] * T))

    def damping_matrix(self) -> np.ndarray:
        """d x d damping on a rigid road, N s/m (N s, N m s/rad)."""
        L, T = self.link_rows, self.contact_rows
        return L.T @ (self.link_damping[:, None] * L) + T.T @ (self.contact_damping[:, None] * T)

    def static_displacement(self) -> np.ndarray:
        """Deflection of the coordinates under the bodies' weight, ``K^-1 gravity_load``."""
        return np.linalg.solve(self.stiffness_matrix(), self.gravity_load)

    def static_contact_forces(self) -> np.ndarray:
        """Static force W_a (N) of every contact: ``k_a t_a . K^-1 gravity_load + m_a g``."""
        shares = self.contact_stiffness * (self.contact_rows @ self.static_displacement())
        return shares + self.axle_weights

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies (Hz) on a rigid road, ascending."""
        from scipy import linalg
        eig = linalg.eigh(self.stiffness_matrix(), self.mass_matrix(), eigvals_only=True)
        return np.sqrt(np.abs(eig)) / (2 * np.pi)


def _unsprung(axle_masses, tyre_stiffness, tyre_damping, axles: int):
    """Validated (masses kg, tyre N/m, tyre N s/m) arrays, or None without axle masses."""
    if axle_masses is None:
        for name, value in (("tyre_stiffness", tyre_stiffness), ("tyre_damping", tyre_damping)):
            if value is not None:
                raise ScenarioError(
                    f"vehicle.{name} needs axle_masses: a tyre joins an unsprung axle mass to "
                    "the deck (without axle masses axle_stiffness is the contact spring)"
                )
        return None
    masses = _as_axle_array(axle_masses, axles, "vehicle.axle_masses")
    if np.any(masses <= 0):
        raise ScenarioError("vehicle.axle_masses must be positive (kg)")
    if tyre_stiffness is None:
        raise ScenarioError("vehicle.tyre_stiffness is missing: axle masses stand on tyres (N/m)")
    stiffness = _as_axle_array(tyre_stiffness, axles, "vehicle.tyre_stiffness")
    if np.any(stiffness <= 0):
        raise ScenarioError("vehicle.tyre_stiffness must be positive (N/m)")
    damping = _as_axle_array(0.0 if tyre_damping is None else tyre_damping, axles,
                             "vehicle.tyre_damping")
    if np.any(damping < 0):
        raise ScenarioError("vehicle.tyre_damping must be >= 0 (N s/m)")
    return masses, stiffness, damping


def _suspension(axle_stiffness, axle_damping, axles: int) -> tuple[np.ndarray, np.ndarray]:
    stiffness = _as_axle_array(axle_stiffness, axles, "vehicle.axle_stiffness")
    damping = _as_axle_array(axle_damping, axles, "vehicle.axle_damping")
    if np.any(stiffness <= 0):
        raise ScenarioError("vehicle.axle_stiffness must be positive (N/m)")
    if np.any(damping < 0):
        raise ScenarioError("vehicle.axle_damping must be >= 0 (N s/m)")
    return stiffness, damping


def _as_tuple(value) -> tuple[float, ...] | None:
    return None if value is None else tuple(float(v) for v in value)


def _dynamics(names, body_mass, inertia_rows, inertia_masses, body_gravity, points,
              stiffness, damping, unsprung, gravity) -> VehicleDynamics:
    """The bodies (coordinates ``names``) on one suspension per axle, with or without axle masses.

    ``points`` (k, b): the body point over each axle as a row of the body coordinates. Without
    axle masses the suspension is the contact; with them, coordinates z_1..z_k follow: the
    suspension joins body point and axle mass (compression ``points_a . q - z_a``) and the tyre
    joins axle mass and deck.
    """
    axles, size = points.shape
    if unsprung is None:
        return VehicleDynamics(
            tuple(names), np.asarray(body_mass, float), inertia_rows, inertia_masses,
            np.zeros((0, size)), np.zeros(0), np.zeros(0), points, stiffness, damping,
            np.asarray(body_gravity, float), np.zeros(axles))
    masses, tyre_stiffness, tyre_damping = unsprung
    d = size + axles
    links = np.zeros((axles, d))
    links[:, :size] = points
    links[:, size:] = -np.eye(axles)
    contacts = np.zeros((axles, d))
    contacts[:, size:] = np.eye(axles)
    inertia = np.zeros((inertia_rows.shape[0], d))
    inertia[:, :size] = inertia_rows
    return VehicleDynamics(
        tuple(names) + tuple(f"z{i + 1}" for i in range(axles)),
        np.concatenate([body_mass, masses]), inertia, inertia_masses, links, stiffness,
        damping, contacts, tyre_stiffness, tyre_damping,
        np.concatenate([body_gravity, np.zeros(axles)]), masses * gravity)


class _SprungAxles:
    """What every sprung vehicle says of its axles (fields axle_stiffness, axle_damping,
    axle_masses of the dataclass that inherits this)."""

    @property
    def has_axle_masses(self) -> bool:
        """True when the axles are unsprung masses on tyres."""
        return self.axle_masses is not None

    @cached_property
    def stiffness(self) -> np.ndarray:
        """Suspension stiffness K_i, N/m."""
        return np.asarray(self.axle_stiffness)

    @cached_property
    def damping(self) -> np.ndarray:
        """Suspension damping C_i, N s/m."""
        return np.asarray(self.axle_damping)


@dataclass(frozen=True)
class RigidVehicle(_SprungAxles):
    """Rigid body in bounce (y, m, down) and pitch (theta, rad) on a spring-damper per axle.

    Axle i sits ``e_i = axle_offsets[i] - centre_of_mass`` behind the centre of mass, so the body
    point over it moves ``y + e_i theta``. With deck deflection v_i and road irregularity r_i under
    the axle (both positive down) the contact force on the deck is, without axle masses (the
    paper's model, eqs 15-22),

        P_i = W_i + K_i (y + e_i theta - v_i - r_i) + C_i (d/dt of the same)

    with y, theta measured from static equilibrium and W_i the static axle weights. With
    ``axle_masses`` m_i each axle is an unsprung mass (displacement z_i, down) between the
    suspension K_i, C_i (compression ``y + e_i theta - z_i``) and a tyre k_t, c_t on the deck:

        P_i = W_i + k_ti (z_i - v_i - r_i) + c_ti (d/dt of the same)

    Parameters
    ----------
    layout : AxleLayout
    mass : float
        Vehicle (sprung) mass M_v, kg.
    pitch_inertia : float
        Pitch mass moment of inertia J about the centre of mass, kg m^2.
    axle_stiffness, axle_damping : array_like
        Per-axle spring stiffness K_i (N/m) and damping coefficient C_i (N s/m) (the suspension
        when there are axle masses); one value is used for every axle.
    centre_of_mass : float, optional
        Distance of the centre of mass behind the first axle, m (default: midway between the
        first and last axles).
    gravity : float
        m/s^2.
    axle_masses : array_like, optional
        Unsprung mass of each axle, kg (one value or one per axle).
    tyre_stiffness, tyre_damping : array_like, optional
        Tyre stiffness (N/m, needed with axle masses) and damping (N s/m, default 0) per axle;
        only with axle masses.
    """

    layout: AxleLayout
    mass: float
    pitch_inertia: float
    axle_stiffness: tuple[float, ...] | float
    axle_damping: tuple[float, ...] | float
    centre_of_mass: float | None = None
    gravity: float = field(default=GRAVITY)
    axle_masses: tuple[float, ...] | float | None = None
    tyre_stiffness: tuple[float, ...] | float | None = None
    tyre_damping: tuple[float, ...] | float | None = None

    def __post_init__(self) -> None:
        k = self.layout.axles
        if k < 2:
            raise ScenarioError(
                "vehicle: the rigid model needs at least two axles (pitch is undefined with one);"
                " use model = \"forces\" for a single axle"
            )
        if not np.isfinite(self.mass) or self.mass <= 0:
            raise ScenarioError(f"vehicle.mass must be a positive number (kg), got {self.mass!r}")
        if not np.isfinite(self.pitch_inertia) or self.pitch_inertia <= 0:
            raise ScenarioError(
                f"vehicle.pitch_inertia must be a positive number (kg m^2), "
                f"got {self.pitch_inertia!r}"
            )
        stiffness, damping = _suspension(self.axle_stiffness, self.axle_damping, k)
        object.__setattr__(self, "axle_stiffness", tuple(stiffness))
        object.__setattr__(self, "axle_damping", tuple(damping))
        com = 0.5 * self.layout.length if self.centre_of_mass is None else self.centre_of_mass
        if not np.isfinite(com) or not 0 <= com <= self.layout.length:
            raise ScenarioError(
                "vehicle.centre_of_mass must lie between the first and last axle "
                f"(0 to {self.layout.length} m), got {com!r}"
            )
        object.__setattr__(self, "centre_of_mass", float(com))
        unsprung = _unsprung(self.axle_masses, self.tyre_stiffness, self.tyre_damping, k)
        for name, value in zip(("axle_masses", "tyre_stiffness", "tyre_damping"),
                               unsprung or (None,) * 3, strict=True):
            object.__setattr__(self, name, _as_tuple(value))

    @cached_property
    def lever_arms(self) -> np.ndarray:
        """e_i: distance of each axle behind the centre of mass, m."""
        return self.layout.offsets - self.centre_of_mass

    @cached_property
    def body_stiffness(self) -> np.ndarray:
        """2 x 2 stiffness of the body on its springs in (y, theta) on a rigid road (with axle
        masses: on suspension and tyre in series, ``K k_t / (K + k_t)`` per axle)."""
        K, e = self.stiffness, self.lever_arms
        if self.has_axle_masses:
            tyre = np.asarray(self.tyre_stiffness)
            K = K * tyre / (K + tyre)
        return np.array([[K.sum(), (K * e).sum()], [(K * e).sum(), (K * e * e).sum()]])

    @cached_property
    def dynamics(self) -> VehicleDynamics:
        """The model's equations (:class:`VehicleDynamics`): coordinates y, theta, then z_i."""
        unsprung = None
        if self.has_axle_masses:
            unsprung = tuple(np.asarray(v) for v in (self.axle_masses, self.tyre_stiffness,
                                                     self.tyre_damping))
        points = np.column_stack([np.ones(self.layout.axles), self.lever_arms])
        return _dynamics(("y", "theta"), np.array([self.mass, self.pitch_inertia]),
                         np.zeros((0, 2)), np.zeros(0), np.array([self.mass * self.gravity, 0.0]),
                         points, self.stiffness, self.damping, unsprung, self.gravity)

    @cached_property
    def static_axle_weights(self) -> np.ndarray:
        """Static axle weights W_i (N) from equilibrium of the body on its springs.

        Solves sum K_i (y0 + e_i theta0) = M g and sum K_i e_i (y0 + e_i theta0) = 0; with two
        axles this is the lever rule, with more it is the statically indeterminate spring share.
        With axle masses the body rests on suspension and tyre in series (the same equations
        with ``K_i k_ti / (K_i + k_ti)``) and each axle adds its own weight m_i g, which goes
        straight to its tyre (:meth:`VehicleDynamics.static_contact_forces`).
        """
        if self.has_axle_masses:
            return self.dynamics.static_contact_forces()
        y0, theta0 = np.linalg.solve(self.body_stiffness, [self.mass * self.gravity, 0.0])
        return self.stiffness * (y0 + self.lever_arms * theta0)

    @property
    def mass_matrix(self) -> np.ndarray:
        """diag(M_v, J) of the body."""
        return np.diag([self.mass, self.pitch_inertia])

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies (Hz) on a rigid road, ascending: bounce and pitch, and
        with axle masses the wheel hop of each axle (near sqrt((K_i + k_ti) / m_i) / 2 pi)."""
        return self.dynamics.natural_frequencies()

    def body_frequencies(self) -> np.ndarray:
        """Same as :meth:`natural_frequencies` (the name from before axle masses)."""
        return self.natural_frequencies()


@dataclass(frozen=True)
class VehicleBody:
    """One rigid body of an articulated vehicle.

    Parameters
    ----------
    mass : float
        Sprung mass (payload included), kg.
    pitch_inertia : float
        Pitch mass moment of inertia about the body's own centre of mass, kg m^2.
    centre_of_mass : float, optional
        m behind the vehicle's first axle (default: see :class:`ArticulatedVehicle`).
    """

    mass: float
    pitch_inertia: float
    centre_of_mass: float | None = None


@dataclass(frozen=True)
class ArticulatedVehicle(_SprungAxles):
    """A tractor and a semitrailer: two rigid bodies in bounce and pitch joined at a hitch pin.

    The first ``tractor_axles`` axles carry the tractor, the others the trailer; the trailer's
    front rests on the tractor at the hitch (the fifth wheel's kingpin), ``hitch`` m behind the
    first axle. The pin makes the two bodies move alike vertically there and lets them pitch
    freely, so three coordinates describe both (no Lagrange multiplier): the tractor's bounce y
    at its centre of mass c_1 and pitch theta, and the trailer's pitch phi about the pin. With
    ``e = x - c_1`` and ``s = x - h`` (x: m behind the first axle) a tractor point moves
    ``y + e theta``, a trailer point ``y + e_h theta + s phi`` (``e_h = h - c_1``), the trailer's
    centre of mass ``y + e_h theta + s_2 phi`` (``s_2 = c_2 - h``). Each axle has its suspension
    K_i, C_i and, with ``axle_masses``, an unsprung mass on a tyre, as in :class:`RigidVehicle`.

    Statics (hand equilibrium). Let T_i be the share of the sprung weights carried by axle i,
    M_1, M_2 the sprung masses and P the pin force (down on the tractor, up on the trailer):

    * trailer, vertical forces and moments about the pin::

          P + sum_trailer T_i = M_2 g,     sum_trailer T_i s_i = M_2 g s_2

    * tractor, vertical forces and moments about the first axle::

          sum_tractor T_i = M_1 g + P,     sum_tractor T_i x_i = M_1 g c_1 + P h

    * axle loads ``W_i = T_i + m_i g``.

    With two tractor axles and one trailer axle these four equations give every load:
    ``T_3 = M_2 g s_2 / s_3``, ``P = M_2 g - T_3``, ``T_2 = (M_1 g c_1 + P h) / x_2``,
    ``T_1 = M_1 g + P - T_2``. With axle groups (tandem, tridem) the share within a group also
    follows from compatibility: each body is rigid, so its spring deflections are linear along
    it; the model solves the three equilibrium equations in (y, theta, phi) with the springs
    (suspension and tyre in series), ``K q_0 = F_g``
    (:meth:`VehicleDynamics.static_displacement`), and the loads above hold for the group
    totals. An axle mass's own weight goes straight to its tyre.

    Worked example (``movingforce example articulated``): a 3-axle tractor (steer, tandem drive)
    with a tridem semitrailer, axles at 0, 3.6, 4.9, 10.7, 12.0, 13.3 m, the kingpin at h = 4.0 m;
    sprung masses M_1 = 6 200 kg (c_1 = 1.25 m) and M_2 = 28 650 kg (c_2 = 8.25 m, s_2 = 4.25 m),
    axle masses 700, 1 100, 1 100, 750, 750, 750 kg: 40 000 kg gross. By hand, with each group's
    resultant at its centre (tridem s = 8.0 m, tandem x = 4.25 m), M_1 g = 60.8 kN and
    M_2 g = 281.0 kN::

        T_trailer = 281.0 x 4.25 / 8.0                 = 149.3 kN
        P         = 281.0 - 149.3                      = 131.7 kN
        T_drive   = (60.8 x 1.25 + 131.7 x 4.0) / 4.25 = 141.8 kN
        T_steer   = 60.8 + 131.7 - 141.8               =  50.7 kN

    and with the axle weights: steer 57.5 kN, tandem 163.4 kN, tridem 171.3 kN. The example's
    springs leave both bodies almost level, so the model (:attr:`static_axle_weights`,
    :attr:`pin_force`) gives 57.5, 81.9 + 81.6, 3 x 57.1 kN and P = 131.7 kN.

    Parameters
    ----------
    layout : AxleLayout
        All axles, tractor first, at least three.
    tractor, trailer : VehicleBody
        Sprung bodies. Default centres of mass: the tractor midway between its first and last
        axle, the trailer midway between the hitch and its last axle.
    tractor_axles : int
        How many of the first axles carry the tractor (at least one, leaving one or more).
    hitch : float
        Position of the pin, m behind the first axle: behind the tractor's first axle and ahead
        of the trailer's first axle.
    axle_stiffness, axle_damping, axle_masses, tyre_stiffness, tyre_damping : array_like
        Per axle (one value or one per axle), as in :class:`RigidVehicle`: N/m, N s/m, kg, N/m,
        N s/m.
    gravity : float
        m/s^2.
    """

    layout: AxleLayout
    tractor: VehicleBody
    trailer: VehicleBody
    tractor_axles: int
    hitch: float
    axle_stiffness: tuple[float, ...] | float
    axle_damping: tuple[float, ...] | float
    axle_masses: tuple[float, ...] | float | None = None
    tyre_stiffness: tuple[float, ...] | float | None = None
    tyre_damping: tuple[float, ...] | float | None = None
    gravity: float = field(default=GRAVITY)

    def __post_init__(self) -> None:
        k, offsets = self.layout.axles, self.layout.offsets
        if k < 3:
            raise ScenarioError(
                "vehicle: the articulated model needs at least three axles (a tractor and a "
                f"trailer on one axle each would pivot freely), got {k}"
            )
        count = self.tractor_axles
        if isinstance(count, bool) or int(count) != count or not 1 <= count <= k - 1:
            raise ScenarioError(
                f"vehicle.tractor.axles must be an integer from 1 to {k - 1} (the trailer keeps "
                f"the rest of the {k} axles), got {count!r}"
            )
        object.__setattr__(self, "tractor_axles", int(count))
        first_trailer = float(offsets[count])
        if not np.isfinite(self.hitch) or not 0 <= self.hitch < first_trailer:
            raise ScenarioError(
                "vehicle.hitch must lie on both bodies: behind the tractor's first axle and ahead "
                f"of the trailer's first axle (0 to {first_trailer} m), got {self.hitch!r}"
            )
        object.__setattr__(self, "hitch", float(self.hitch))
        tractor_end = max(float(offsets[count - 1]), self.hitch)
        bodies = {}
        for name, body, default, low, high in (
            ("tractor", self.tractor, 0.5 * offsets[count - 1], 0.0, tractor_end),
            ("trailer", self.trailer, 0.5 * (self.hitch + offsets[-1]), self.hitch,
             float(offsets[-1])),
        ):
            if not isinstance(body, VehicleBody):
                raise ScenarioError(f"vehicle.{name} must be a VehicleBody, got {body!r}")
            if not np.isfinite(body.mass) or body.mass <= 0:
                raise ScenarioError(
                    f"vehicle.{name}.mass must be a positive number (kg), got {body.mass!r}")
            if not np.isfinite(body.pitch_inertia) or body.pitch_inertia <= 0:
                raise ScenarioError(f"vehicle.{name}.pitch_inertia must be a positive number "
                                    f"(kg m^2), got {body.pitch_inertia!r}")
            com = float(default) if body.centre_of_mass is None else body.centre_of_mass
            if not np.isfinite(com) or not low <= com <= high:
                raise ScenarioError(
                    f"vehicle.{name}.centre_of_mass must lie on the {name} ({low:g} to {high:g} "
                    f"m behind the first axle), got {com!r}")
            bodies[name] = VehicleBody(float(body.mass), float(body.pitch_inertia), float(com))
        object.__setattr__(self, "tractor", bodies["tractor"])
        object.__setattr__(self, "trailer", bodies["trailer"])
        stiffness, damping = _suspension(self.axle_stiffness, self.axle_damping, k)
        object.__setattr__(self, "axle_stiffness", tuple(stiffness))
        object.__setattr__(self, "axle_damping", tuple(damping))
        unsprung = _unsprung(self.axle_masses, self.tyre_stiffness, self.tyre_damping, k)
        for name, value in zip(("axle_masses", "tyre_stiffness", "tyre_damping"),
                               unsprung or (None,) * 3, strict=True):
            object.__setattr__(self, name, _as_tuple(value))
        frequencies = self.dynamics.natural_frequencies()
        if not frequencies[0] > 1e-6 * frequencies[-1]:
            raise ScenarioError(
                "vehicle.hitch leaves the bodies free to pivot without deflecting a spring (a "
                "mechanism): keep it away from the axle of a single-axle tractor"
            )
        loads = self.static_axle_weights
        if np.any(loads <= 0):
            axle = int(np.argmax(loads <= 0))
            body = "tractor" if axle < count else "trailer"
            raise ScenarioError(
                f"vehicle.{body}.centre_of_mass gives axle {axle + 1} a static load of "
                f"{loads[axle]:.4g} N (it would lift off); move it between that body's supports"
            )

    @cached_property
    def body_points(self) -> np.ndarray:
        """(k, 3): the body point over each axle as a row of (y, theta, phi)."""
        offsets, count = self.layout.offsets, self.tractor_axles
        c1, h = self.tractor.centre_of_mass, self.hitch
        points = np.zeros((self.layout.axles, 3))
        points[:, 0] = 1.0
        points[:count, 1] = offsets[:count] - c1
        points[count:, 1] = h - c1
        points[count:, 2] = offsets[count:] - h
        return points

    @cached_property
    def dynamics(self) -> VehicleDynamics:
        """The model's equations (:class:`VehicleDynamics`): coordinates y, theta (tractor),
        phi (trailer pitch about the pin, named ``trailer_theta``), then z_i with axle masses."""
        c1, h, g = self.tractor.centre_of_mass, self.hitch, self.gravity
        trailer_centre = np.array([[1.0, h - c1, self.trailer.centre_of_mass - h]])
        m1, m2 = self.tractor.mass, self.trailer.mass
        unsprung = None
        if self.has_axle_masses:
            unsprung = tuple(np.asarray(v) for v in (self.axle_masses, self.tyre_stiffness,
                                                     self.tyre_damping))
        return _dynamics(
            ("y", "theta", "trailer_theta"),
            np.array([m1, self.tractor.pitch_inertia, self.trailer.pitch_inertia]),
            trailer_centre, np.array([m2]),
            m1 * g * np.array([1.0, 0.0, 0.0]) + m2 * g * trailer_centre[0],
            self.body_points, self.stiffness, self.damping, unsprung, g)

    @cached_property
    def static_axle_weights(self) -> np.ndarray:
        """Static axle loads W_i (N): equilibrium of both bodies on their springs,
        ``K q_0 = F_g``, plus each axle mass's weight (see the class notes)."""
        return self.dynamics.static_contact_forces()

    @cached_property
    def pin_force(self) -> float:
        """Static vertical force at the hitch, N (down on the tractor): the trailer's weight less
        what its axles carry, ``P = M_2 g - sum_trailer (W_i - m_i g)``."""
        count = self.tractor_axles
        axle_weights = (np.zeros(self.layout.axles) if self.axle_masses is None
                        else np.asarray(self.axle_masses) * self.gravity)
        carried = (self.static_axle_weights - axle_weights)[count:].sum()
        return float(self.trailer.mass * self.gravity - carried)

    @property
    def mass(self) -> float:
        """Total mass of the vehicle (bodies and axles), kg."""
        unsprung = 0.0 if self.axle_masses is None else float(np.sum(self.axle_masses))
        return self.tractor.mass + self.trailer.mass + unsprung

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies (Hz) on a rigid road, ascending."""
        return self.dynamics.natural_frequencies()

    def body_frequencies(self) -> np.ndarray:
        """Same as :meth:`natural_frequencies`."""
        return self.natural_frequencies()


SprungVehicle = RigidVehicle | ArticulatedVehicle
"""Models with their own degrees of freedom (a :attr:`dynamics` attribute)."""

Vehicle = ForcedVehicle | RigidVehicle | ArticulatedVehicle


@dataclass
class DetectedVehicle:
    """A vehicle found by the axle detectors, with the uncertainty of every estimate."""

    index: int
    speed: float = float("nan")  # m/s
    speed_std: float = float("nan")
    axle_offsets: tuple[float, ...] = ()  # m behind the first axle
    offsets_std: tuple[float, ...] = ()
    entry_time: float = float("nan")  # s, first axle over the support it enters over
    entry_std: float = float("nan")
    first_hit: float = float("nan")  # s, first detector it reached, for ordering
    problems: list[str] = field(default_factory=list)
    direction: str | None = DIRECTIONS[0]  # None: not known (hits seen by one detector only)
    # on a deck: its lane (from its lane's detectors, or found from the response), its
    # (left, right) wheel lines (m across; None: not placed yet) and its offset from the lane
    # centre with its standard error (m; NaN where not estimated)
    lane: str | None = None
    wheel_lines: tuple[float, float] | None = None
    transverse_offset: float = float("nan")
    transverse_offset_std: float = float("nan")
    # what the finding says of it that does not stop its weighing (problems do): its axles
    # not resolved, the load groups of its whole response standing for them
    findings: list[str] = field(default_factory=list)

    @property
    def axles(self) -> int:
        return len(self.axle_offsets)

    @property
    def usable(self) -> bool:
        return not self.problems and self.axles > 0

    @property
    def axle_spacings(self) -> tuple[float, ...]:
        return tuple(np.diff(self.axle_offsets))

    def layout(self, bridge_length: float) -> AxleLayout:
        """Its axle layout on a bridge of total length ``bridge_length`` (m)."""
        return AxleLayout(self.speed, self.axle_offsets, self.entry_time, self.direction,
                          bridge_length if self.direction != DIRECTIONS[0] else None)

    @classmethod
    def from_layout(cls, index: int, layout: AxleLayout) -> DetectedVehicle:
        """A vehicle of known kinematics (no uncertainty) from its axle layout."""
        return cls(index, float(layout.speed), 0.0, tuple(map(float, layout.axle_offsets)),
                   (0.0,) * layout.axles, float(layout.entry_time), 0.0,
                   float(layout.entry_time), direction=layout.direction)
