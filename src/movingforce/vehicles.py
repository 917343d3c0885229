"""Vehicles crossing the bridge: axle layouts, prescribed forces and the rigid-body vehicle.

An axle layout is the speed c (m/s, left to right), the axle offsets (m behind the first axle,
``axle_offsets[0] == 0``) and the entry time (s, record time when the first axle is over the left
support). Axle i is then at ``x_i(t) = c (t - entry_time) - axle_offsets[i]``.

Two models share that layout:

* :class:`ForcedVehicle` - axle forces prescribed as constant weights plus optional harmonics.
* :class:`RigidVehicle` - a rigid body in bounce and pitch on one spring and one damper per axle
  (paper eqs 15-22 for two axles, generalised to any number of axles).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .errors import ScenarioError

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


@dataclass(frozen=True)
class AxleLayout:
    """Where the axles are: speed (m/s), offsets behind the first axle (m), entry time (s)."""

    speed: float
    axle_offsets: tuple[float, ...] = (0.0,)
    entry_time: float = 0.0

    def __post_init__(self) -> None:
        if not np.isfinite(self.speed) or self.speed <= 0:
            raise ScenarioError(
                f"vehicle.speed must be a positive number (m/s, left to right), got {self.speed!r}"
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

    def axle_positions(self, time) -> np.ndarray:
        """Positions x_i(t) (m from the left support) of every axle, shape ``time.shape + (k,)``."""
        time = np.asarray(time, dtype=float)
        return self.speed * (time[..., None] - self.entry_time) - self.offsets

    def entry_times(self) -> np.ndarray:
        """Record time at which each axle is over the left support, s."""
        return self.entry_time + self.offsets / self.speed

    def exit_times(self, span: float) -> np.ndarray:
        """Record time at which each axle is over the right support, s."""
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


@dataclass(frozen=True)
class RigidVehicle:
    """Rigid body in bounce (y, m, down) and pitch (theta, rad) on a spring-damper per axle.

    Axle i sits ``e_i = axle_offsets[i] - centre_of_mass`` behind the centre of mass, so its
    displacement is ``y + e_i theta``. With deck deflection v_i and road irregularity r_i under the
    axle (both positive down) the contact force on the deck is

        P_i = W_i + K_i (y + e_i theta - v_i - r_i) + C_i (d/dt of the same)

    with y, theta measured from static equilibrium and W_i the static axle weights.

    Parameters
    ----------
    layout : AxleLayout
    mass : float
        Vehicle mass M_v, kg.
    pitch_inertia : float
        Pitch mass moment of inertia J about the centre of mass, kg m^2.
    axle_stiffness, axle_damping : array_like
        Per-axle spring stiffness K_i (N/m) and damping coefficient C_i (N s/m); one value is
        used for every axle.
    centre_of_mass : float, optional
        Distance of the centre of mass behind the first axle, m (default: midway between the
        first and last axles).
    """

    layout: AxleLayout
    mass: float
    pitch_inertia: float
    axle_stiffness: tuple[float, ...] | float
    axle_damping: tuple[float, ...] | float
    centre_of_mass: float | None = None
    gravity: float = field(default=GRAVITY)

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
        stiffness = _as_axle_array(self.axle_stiffness, k, "vehicle.axle_stiffness")
        damping = _as_axle_array(self.axle_damping, k, "vehicle.axle_damping")
        if np.any(stiffness <= 0):
            raise ScenarioError("vehicle.axle_stiffness must be positive (N/m)")
        if np.any(damping < 0):
            raise ScenarioError("vehicle.axle_damping must be >= 0 (N s/m)")
        object.__setattr__(self, "axle_stiffness", tuple(stiffness))
        object.__setattr__(self, "axle_damping", tuple(damping))
        com = 0.5 * self.layout.length if self.centre_of_mass is None else self.centre_of_mass
        if not np.isfinite(com) or not 0 <= com <= self.layout.length:
            raise ScenarioError(
                "vehicle.centre_of_mass must lie between the first and last axle "
                f"(0 to {self.layout.length} m), got {com!r}"
            )
        object.__setattr__(self, "centre_of_mass", float(com))

    @cached_property
    def stiffness(self) -> np.ndarray:
        """K_i, N/m."""
        return np.asarray(self.axle_stiffness)

    @cached_property
    def damping(self) -> np.ndarray:
        """C_i, N s/m."""
        return np.asarray(self.axle_damping)

    @cached_property
    def lever_arms(self) -> np.ndarray:
        """e_i: distance of each axle behind the centre of mass, m."""
        return self.layout.offsets - self.centre_of_mass

    @cached_property
    def body_stiffness(self) -> np.ndarray:
        """2 x 2 stiffness of the body on its springs in (y, theta) on a rigid road."""
        K, e = self.stiffness, self.lever_arms
        return np.array([[K.sum(), (K * e).sum()], [(K * e).sum(), (K * e * e).sum()]])

    @cached_property
    def static_axle_weights(self) -> np.ndarray:
        """Static axle weights W_i (N) from equilibrium of the body on its springs.

        Solves sum K_i (y0 + e_i theta0) = M g and sum K_i e_i (y0 + e_i theta0) = 0; with two
        axles this is the lever rule, with more it is the statically indeterminate spring share.
        """
        y0, theta0 = np.linalg.solve(self.body_stiffness, [self.mass * self.gravity, 0.0])
        return self.stiffness * (y0 + self.lever_arms * theta0)

    @property
    def mass_matrix(self) -> np.ndarray:
        """diag(M_v, J)."""
        return np.diag([self.mass, self.pitch_inertia])

    def body_frequencies(self) -> np.ndarray:
        """Undamped bounce/pitch frequencies (Hz) on a rigid road, ascending."""
        eig = np.linalg.eigvals(np.linalg.solve(self.mass_matrix, self.body_stiffness))
        return np.sort(np.sqrt(np.abs(eig.real))) / (2 * np.pi)


Vehicle = ForcedVehicle | RigidVehicle
