"""Simply supported Euler-Bernoulli beam in modal coordinates (paper eqs 1-8).

Conventions (see the paper notes): x from the left support in metres, deflection positive
downward, bending moment positive sagging, forces positive downward on the deck. Mode shapes are
``sin(j pi x / L)`` (not mass-normalised); with them the modal equation of mode j reads

    V_j'' + 2 zeta_j omega_j V_j' + omega_j^2 V_j = 2 / (mu L) * sum_i sin(j pi x_i / L) P_i

which is eq. 3/4 of the paper.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import ScenarioError

RESPONSE_QUANTITIES = ("displacement", "velocity", "acceleration", "bending_moment")
"""Sensor quantities a beam can be observed by (SI: m, m/s, m/s^2, N m)."""

#: Time-derivative order of the modal coordinates each quantity is built from.
DERIVATIVE_ORDER = {"displacement": 0, "velocity": 1, "acceleration": 2, "bending_moment": 0}


@dataclass(frozen=True)
class Beam:
    """A simply supported prismatic Euler-Bernoulli beam.

    Parameters
    ----------
    span : float
        Span length L, m.
    flexural_rigidity : float
        EI, N m^2.
    mass_per_length : float
        mu, kg/m.
    modes : int
        Number of modes kept in the modal superposition.
    damping_ratio : float, optional
        One viscous damping ratio for every mode (dimensionless, 0 <= zeta < 1).
    damping_coefficient : float, optional
        The paper's viscous coefficient C (N s/m^2); mode j then has
        ``zeta_j = C / (2 mu omega_j)``. Give at most one of the two; neither means undamped.
    """

    span: float
    flexural_rigidity: float
    mass_per_length: float
    modes: int = 3
    damping_ratio: float | None = None
    damping_coefficient: float | None = None

    def __post_init__(self) -> None:
        for name in ("span", "flexural_rigidity", "mass_per_length"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ScenarioError(f"bridge.{name} must be a positive number, got {value!r}")
        if isinstance(self.modes, bool) or int(self.modes) != self.modes or self.modes < 1:
            raise ScenarioError(f"bridge.modes must be a positive integer, got {self.modes!r}")
        if self.damping_ratio is not None and self.damping_coefficient is not None:
            raise ScenarioError("bridge: give damping_ratio or damping_coefficient, not both")
        if self.damping_ratio is not None and not 0 <= self.damping_ratio < 1:
            raise ScenarioError(
                f"bridge.damping_ratio must be in [0, 1), got {self.damping_ratio!r}"
            )
        if self.damping_coefficient is not None and self.damping_coefficient < 0:
            raise ScenarioError(
                f"bridge.damping_coefficient must be >= 0, got {self.damping_coefficient!r}"
            )
        if np.any(self.damping_ratios >= 1):
            raise ScenarioError(
                "bridge.damping_coefficient makes mode 1 critically damped or worse "
                f"(zeta_1 = {self.damping_ratios[0]:.3g}); bridges are lightly damped"
            )

    # --- modal properties -------------------------------------------------------------------
    @cached_property
    def mode_numbers(self) -> np.ndarray:
        """Mode numbers j = 1..n."""
        return np.arange(1, self.modes + 1, dtype=float)

    @cached_property
    def wavenumbers(self) -> np.ndarray:
        """j pi / L for each mode, 1/m."""
        return self.mode_numbers * np.pi / self.span

    @cached_property
    def angular_frequencies(self) -> np.ndarray:
        """omega_j = (j pi / L)^2 sqrt(EI / mu), rad/s."""
        return self.wavenumbers**2 * np.sqrt(self.flexural_rigidity / self.mass_per_length)

    @property
    def frequencies(self) -> np.ndarray:
        """Natural frequencies f_j = omega_j / (2 pi), Hz."""
        return self.angular_frequencies / (2 * np.pi)

    @cached_property
    def damping_ratios(self) -> np.ndarray:
        """Damping ratio of each mode (dimensionless)."""
        if self.damping_coefficient is not None:
            return self.damping_coefficient / (2 * self.mass_per_length * self.angular_frequencies)
        return np.full(self.modes, self.damping_ratio or 0.0)

    @property
    def modal_force_factor(self) -> float:
        """2 / (mu L): a point force P at x drives mode j by 2 P sin(j pi x / L) / (mu L)."""
        return 2.0 / (self.mass_per_length * self.span)

    # --- shapes ------------------------------------------------------------------------------
    def mode_shapes(self, x) -> np.ndarray:
        """Mode shapes sin(j pi x / L) at positions x (m), zero off the span.

        Returns an array of shape ``x.shape + (modes,)``. Zero outside [0, L] is what makes an
        axle act on the beam only while it is on the span.
        """
        x = np.asarray(x, dtype=float)
        angle = x * (np.pi / self.span)
        shapes = np.empty(x.shape + (self.modes,))
        # sin(j a) by the recurrence sin((j+1) a) = 2 cos(a) sin(j a) - sin((j-1) a):
        # two trigonometric calls per position instead of one per mode
        shapes[..., 0] = np.sin(angle) * self.on_span(x)
        if self.modes > 1:
            twice_cos = 2.0 * np.cos(angle)
            shapes[..., 1] = twice_cos * shapes[..., 0]
            for j in range(2, self.modes):
                shapes[..., j] = twice_cos * shapes[..., j - 1] - shapes[..., j - 2]
        return shapes

    def mode_shape_slopes(self, x) -> np.ndarray:
        """Slopes d/dx sin(j pi x / L) = (j pi / L) cos(j pi x / L), 1/m, zero off the span."""
        x = np.asarray(x, dtype=float)
        slopes = self.wavenumbers * np.cos(x[..., None] * self.wavenumbers)
        return np.where(self.on_span(x)[..., None], slopes, 0.0)

    def on_span(self, x) -> np.ndarray:
        """True where 0 <= x <= L."""
        x = np.asarray(x, dtype=float)
        return (x >= 0.0) & (x <= self.span)

    # --- observation matrices (eqs 5-8) ------------------------------------------------------
    def displacement_matrix(self, positions) -> np.ndarray:
        """Matrix (l x n) mapping modal displacements to deflections (m) at sensor positions.

        The same matrix maps modal velocities and accelerations to deck velocities and
        accelerations (eq. 7).
        """
        return self.mode_shapes(np.asarray(positions, dtype=float))

    def moment_matrix(self, positions) -> np.ndarray:
        """Matrix (l x n) mapping modal displacements (m) to sagging bending moments (N m).

        M(x) = -EI v''(x) = EI sum_j (j pi / L)^2 sin(j pi x / L) V_j (sagging positive).
        """
        return self.flexural_rigidity * self.wavenumbers**2 * self.displacement_matrix(positions)

    def observation_matrix(self, quantity: str, positions) -> np.ndarray:
        """Matrix mapping modal coordinates (of order ``DERIVATIVE_ORDER[quantity]``) to sensors."""
        if quantity not in RESPONSE_QUANTITIES:
            raise ScenarioError(
                f"sensors.quantity must be one of {', '.join(RESPONSE_QUANTITIES)}, "
                f"got {quantity!r}"
            )
        if quantity == "bending_moment":
            return self.moment_matrix(positions)
        return self.displacement_matrix(positions)

    def sensor_matrices(self, quantities, positions) -> np.ndarray:
        """(3, l, n): the matrices applied to V, V' and V'' for sensors of mixed quantities.

        Row c of ``matrices[o]`` is sensor c's observation row if its quantity is built from
        the modal coordinate of order o, else zero; the responses are
        ``sum_o modal[o] @ matrices[o].T``.
        """
        positions = np.asarray(positions, dtype=float)
        if isinstance(quantities, str):
            quantities = (quantities,) * positions.size
        matrices = np.zeros((3, positions.size, self.modes))
        for c, (quantity, x) in enumerate(zip(quantities, positions, strict=True)):
            matrices[DERIVATIVE_ORDER.get(quantity, 0), c] = self.observation_matrix(
                quantity, [x])[0]
        return matrices

    # --- static reference ----------------------------------------------------------------------
    def static_deflection(self, x, load_position, load=1.0):
        """Exact static deflection (m) at x of a point load (N) at ``load_position``.

        Closed-form influence line of a simply supported beam, used as the slow-crossing limit.
        """
        x = np.asarray(x, dtype=float)
        a = np.asarray(load_position, dtype=float)
        L, EI = self.span, self.flexural_rigidity
        b = L - a
        left = load * b * x * (L**2 - b**2 - x**2) / (6 * L * EI)
        right = load * a * (L - x) * (L**2 - a**2 - (L - x) ** 2) / (6 * L * EI)
        return np.where(x <= a, left, right)

    def static_moment(self, x, load_position, load=1.0):
        """Exact static sagging moment (N m) at x of a point load (N) at ``load_position``."""
        x = np.asarray(x, dtype=float)
        a = np.asarray(load_position, dtype=float)
        L = self.span
        return load * np.where(x <= a, x * (L - a) / L, a * (L - x) / L)
