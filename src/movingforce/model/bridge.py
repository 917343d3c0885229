"""Simply supported Euler-Bernoulli beam in modal coordinates (paper eqs 1-8).

Conventions (see the paper notes): x from the left support in metres, deflection positive
downward, bending moment positive sagging, forces positive downward on the deck. Mode shapes are
``sin(j pi x / L)`` (not mass-normalised); with them the modal equation of mode j reads

    V_j'' + 2 zeta_j omega_j V_j' + omega_j^2 V_j = 2 / (mu L) * sum_i sin(j pi x_i / L) P_i

which is eq. 3/4 of the paper.

:class:`ModalBridge` holds the observation matrices (deflection, moment, strain, mixed sensors)
that any modal bridge model with mode shapes and curvatures shares (the exact :class:`Beam` and
:class:`~.finite_elements.FiniteElementBeam`); :class:`ModalModel` declares what the rest of the
package asks of a bridge model (the simulator, the operator, the static correction, every
identification method); :func:`check_damping` and :func:`modal_damping_ratios` the damping
parameters both accept.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import MovingForceWarning, ScenarioError

RESPONSE_QUANTITIES = ("displacement", "velocity", "acceleration", "bending_moment", "strain",
                       "shear_force", "reaction")
"""Sensor quantities a beam can be observed by (SI: m, m/s, m/s^2, N m, dimensionless strain,
N, N). ``shear_force`` is V = dM/dx = -(EI v'')' (positive where the part left of the section
carries a net upward force: (L - a) / L left of a unit load on a simple span); ``reaction`` is
the upward force a support (a load cell under a bearing) exerts on the beam, at the support's
position."""

#: Time-derivative order of the modal coordinates each quantity is built from.
DERIVATIVE_ORDER = {"displacement": 0, "velocity": 1, "acceleration": 2, "bending_moment": 0,
                    "strain": 0, "shear_force": 0, "reaction": 0}

QUASI_STATIC_QUANTITIES = ("displacement", "bending_moment", "strain", "shear_force",
                           "reaction")
"""Quantities with a static part (a crawling load gives a non-zero reading)."""

SUPPORT_QUANTITIES = ("reaction",)
"""Quantities read at a support rather than inside a span."""

DAMPING_KEYS = ("damping_ratio", "damping_coefficient", "rayleigh_damping")
"""The mutually exclusive damping parameters of a bridge model."""


def check_damping(modes: int, damping_ratio, damping_coefficient, rayleigh_damping):
    """Validate the damping parameters of a bridge model and normalise them.

    Parameters
    ----------
    modes : int
        Number of modes kept.
    damping_ratio : float or sequence of float or None
        One ratio for every mode, or one per mode (dimensionless, each in [0, 1)).
    damping_coefficient : float or None
        Viscous coefficient C per unit length, N s/m^2, >= 0.
    rayleigh_damping : (float, float) or None
        (alpha, beta) of C = alpha M + beta K: alpha in 1/s, beta in s, both >= 0.

    Returns
    -------
    (damping_ratio, rayleigh_damping)
        ``damping_ratio`` as a float or a tuple of ``modes`` floats, ``rayleigh_damping`` as a
        tuple of two floats (each None when not given).

    Raises
    ------
    ScenarioError
        When more than one is given or a value is out of range; the message names the key.
    """
    given = [key for key, value in zip(
        DAMPING_KEYS, (damping_ratio, damping_coefficient, rayleigh_damping), strict=True)
        if value is not None]
    if len(given) == 2:
        raise ScenarioError(f"bridge: give {given[0]} or {given[1]}, not both")
    if len(given) > 2:
        raise ScenarioError(f"bridge: give only one of {', '.join(given)}")
    if damping_ratio is not None:
        if np.ndim(damping_ratio) == 0:
            if not _is_number(damping_ratio) or not 0 <= damping_ratio < 1:
                raise ScenarioError(
                    f"bridge.damping_ratio must be in [0, 1), got {damping_ratio!r}")
            damping_ratio = float(damping_ratio)
        else:
            values = tuple(damping_ratio)
            if len(values) != modes:
                raise ScenarioError(
                    f"bridge.damping_ratio has {len(values)} values but bridge.modes = {modes} "
                    "(give one value for every mode or one per mode)")
            for j, value in enumerate(values):
                if not _is_number(value) or not 0 <= value < 1:
                    raise ScenarioError(
                        f"bridge.damping_ratio[{j}] must be in [0, 1), got {value!r}")
            damping_ratio = tuple(float(v) for v in values)
    if damping_coefficient is not None and (
            not _is_number(damping_coefficient) or not damping_coefficient >= 0
            or not np.isfinite(damping_coefficient)):
        raise ScenarioError(
            f"bridge.damping_coefficient must be >= 0, got {damping_coefficient!r}")
    if rayleigh_damping is not None:
        pair = tuple(rayleigh_damping) if np.ndim(rayleigh_damping) == 1 else ()
        if len(pair) != 2 or not all(
                _is_number(v) and np.isfinite(v) and v >= 0 for v in pair):
            raise ScenarioError(
                "bridge.rayleigh_damping must be two numbers (alpha 1/s, beta s), both >= 0, "
                f"got {rayleigh_damping!r}")
        rayleigh_damping = (float(pair[0]), float(pair[1]))
    return damping_ratio, rayleigh_damping


def modal_damping_ratios(angular_frequencies, damping_ratio, damping_coefficient,
                         rayleigh_damping, coefficient_scale) -> np.ndarray:
    """Damping ratio of every mode from validated damping parameters.

    Parameters
    ----------
    angular_frequencies : (n,) array
        omega_j, rad/s.
    damping_ratio, damping_coefficient, rayleigh_damping
        As returned by :func:`check_damping` (at most one not None).
    coefficient_scale : float or (n,) array
        ``int phi_j^2 dx / int mu phi_j^2 dx`` (m/kg): the viscous coefficient C gives
        ``zeta_j = C * coefficient_scale_j / (2 omega_j)``; 1 / mu for a uniform beam.

    Returns
    -------
    (n,) array
        zeta_j (dimensionless).

    Raises
    ------
    ScenarioError
        When the first mode ends up critically damped or worse (a bridge that does not
        vibrate: a misplaced unit, not a bridge). Higher modes may be overdamped: Rayleigh
        damping does that to the top modes of a finite-element model by construction, and the
        modal equations and their discretisation stay exact (a MovingForceWarning says so).
    """
    omega = np.asarray(angular_frequencies, dtype=float)
    if damping_coefficient is not None:
        zeta, key = damping_coefficient * coefficient_scale / (2 * omega), "damping_coefficient"
    elif rayleigh_damping is not None:
        alpha, beta = rayleigh_damping
        zeta, key = alpha / (2 * omega) + beta * omega / 2, "rayleigh_damping"
    else:
        zeta = np.broadcast_to(np.asarray(damping_ratio or 0.0, dtype=float), omega.shape)
        zeta, key = zeta.copy(), "damping_ratio"
    if zeta.size and zeta[0] >= 1:
        raise ScenarioError(
            f"bridge.{key} makes mode 1 critically damped or worse (zeta_1 = {zeta[0]:.3g}); "
            "bridges are lightly damped")
    over = np.flatnonzero(zeta >= 1)
    if over.size:
        numbers = ", ".join(str(j + 1) for j in over)
        modes = f"modes {numbers}" if over.size > 1 else f"mode {numbers}"
        warnings.warn(f"bridge.{key} makes {modes} critically damped or worse (zeta up to "
                      f"{zeta[over].max():.3g}): accepted, an overdamped mode responds "
                      "quasi-statically", MovingForceWarning, stacklevel=2)
    return zeta


def _is_number(value) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool)


@runtime_checkable
class ModalModel(Protocol):
    """What a bridge model gives the rest of the package: its modes, their shapes along the
    path of the loads, and the sensors' view of them.

    Implemented by :class:`Beam` (exact sine modes),
    :class:`~.finite_elements.FiniteElementBeam` (any spans, sections and supports) and
    :class:`~.modal_subset.ModalSubset` (the modes an identification keeps). Positions ``x``
    are m from the left end, arrays of any shape; the shapes add a last axis of length
    ``modes``.
    """

    span: float  # m, total length the loads travel over
    modes: int

    @property
    def angular_frequencies(self) -> np.ndarray:
        """(modes,) natural angular frequencies, rad/s, increasing."""

    @property
    def damping_ratios(self) -> np.ndarray:
        """(modes,) modal damping ratios."""

    @property
    def modal_force_factor(self) -> float:
        """Modal force of a unit load at x is ``modal_force_factor * mode_shapes(x)``, 1/kg."""

    @property
    def supports_positions(self) -> np.ndarray:
        """Positions of the supports, m."""

    def mode_shapes(self, x) -> np.ndarray:
        """Mode shapes at x (deflection per unit modal coordinate), zero off the bridge."""

    def mode_shape_slopes(self, x) -> np.ndarray:
        """Their first derivatives along x, 1/m."""

    def mode_shape_curvatures(self, x) -> np.ndarray:
        """Their second derivatives along x, 1/m^2 (moments and strains)."""

    def on_span(self, x) -> np.ndarray:
        """True where a load at x is on the bridge."""

    def sensor_matrices(self, quantities, positions, neutral_axis_distance=None) -> np.ndarray:
        """(3, l, modes): sensors' rows applied to the modal displacements, velocities and
        accelerations."""

    def static_deflection(self, x, load_position, load=1.0):
        """Exact static deflection (m) at x under a point load (N) at ``load_position``."""

    def static_moment(self, x, load_position, load=1.0):
        """Exact static sagging moment (N m) at x under a point load (N)."""


class ModalBridge:
    """Observation matrices shared by the modal bridge models.

    A subclass provides ``modes``, ``mode_shapes(x)``, ``mode_shape_curvatures(x)``,
    ``mode_shape_third_derivatives(x)``, ``flexural_rigidity_at(x)``, ``static_shear`` and
    ``angular_frequencies``; deflections, velocities and accelerations are the mode shapes
    times the modal coordinate of the matching order, moments and strains their curvatures,
    shear forces and support reactions their third derivatives.
    """

    @property
    def frequencies(self) -> np.ndarray:
        """Natural frequencies f_j = omega_j / (2 pi), Hz."""
        return self.angular_frequencies / (2 * np.pi)

    def displacement_matrix(self, positions) -> np.ndarray:
        """Matrix (l x n) mapping modal displacements to deflections (m) at sensor positions.

        The same matrix maps modal velocities and accelerations to deck velocities and
        accelerations (eq. 7).
        """
        return self.mode_shapes(np.asarray(positions, dtype=float))

    def moment_matrix(self, positions) -> np.ndarray:
        """Matrix (l x n) mapping modal displacements (m) to sagging bending moments (N m).

        M(x) = -EI(x) v''(x), sagging positive with v positive downward.
        """
        positions = np.asarray(positions, dtype=float)
        return -self.flexural_rigidity_at(positions)[..., None] * self.mode_shape_curvatures(
            positions)

    def strain_matrix(self, positions, neutral_axis_distance) -> np.ndarray:
        """Matrix (l x n) mapping modal displacements (m) to bending strains (dimensionless).

        Strain = M d / EI(x) = -d v''(x), tension positive.

        Parameters
        ----------
        positions : array_like, (l,)
            Gauge positions, m from the left end.
        neutral_axis_distance : float or array_like (l,)
            Distance d of each gauge below the neutral axis, m (negative above it). A gauge
            below the axis reads tension under a sagging moment and compression over a pier.
        """
        positions = np.asarray(positions, dtype=float)
        d = np.broadcast_to(np.asarray(neutral_axis_distance, dtype=float), positions.shape)
        return -d[..., None] * self.mode_shape_curvatures(positions)

    def shear_matrix(self, positions) -> np.ndarray:
        """Matrix (l x n) mapping modal displacements (m) to shear forces V = dM/dx (N).

        V(x) = -EI(x) d3v/dx3 inside an element of constant section (every model here is
        piecewise uniform); zero off the beam. The modal series of a shear converges slowly
        (the terms of a static load fall as 1/j): the static correction supplies the rest.
        """
        positions = np.asarray(positions, dtype=float)
        return -self.flexural_rigidity_at(positions)[..., None] \
            * self.mode_shape_third_derivatives(positions)

    def reaction_matrix(self, positions) -> np.ndarray:
        """Matrix (l x n) mapping modal displacements (m) to support reactions (N, upward).

        The reaction at a support s is the jump of the shear across it, V(s+) - V(s-): the
        elastic force the beam hands to the bearing (V(0+) at the left end, -V(L-) at the
        right). ``positions`` are support positions, m.
        """
        positions = np.asarray(positions, dtype=float)
        return (self.shear_matrix(np.nextafter(positions, np.inf))
                - self.shear_matrix(np.nextafter(positions, -np.inf)))

    def static_reaction(self, support, load_position, load=1.0):
        """Static upward reaction (N) at the support at ``support`` (m) of a point load (N) at
        ``load_position`` (m): the jump of the static shear across the support, plus the load
        itself when it stands on the bearing (the limit from either side)."""
        support = np.asarray(support, dtype=float)
        a = np.asarray(load_position, dtype=float)
        direct = np.abs(a - support) <= 1e-12 * self.span
        return (self.static_shear(np.nextafter(support, np.inf), a, load)
                - self.static_shear(np.nextafter(support, -np.inf), a, load)
                + np.where(direct, load, 0.0))

    def observation_matrix(self, quantity: str, positions,
                           neutral_axis_distance=None) -> np.ndarray:
        """Matrix (l x n) mapping modal coordinates (of order ``DERIVATIVE_ORDER[quantity]``) to
        sensors.

        Parameters
        ----------
        quantity : str
            One of :data:`RESPONSE_QUANTITIES`.
        positions : array_like, (l,)
            Sensor positions, m from the left end.
        neutral_axis_distance : float or array_like (l,), optional
            Distance of each gauge below the neutral axis, m; required for ``"strain"``,
            ignored otherwise.
        """
        if quantity not in RESPONSE_QUANTITIES:
            raise ScenarioError(
                f"sensors.quantity must be one of {', '.join(RESPONSE_QUANTITIES)}, "
                f"got {quantity!r}"
            )
        if quantity == "bending_moment":
            return self.moment_matrix(positions)
        if quantity == "shear_force":
            return self.shear_matrix(positions)
        if quantity == "reaction":
            return self.reaction_matrix(positions)
        if quantity == "strain":
            d = None if neutral_axis_distance is None else np.asarray(
                neutral_axis_distance, dtype=float)
            if d is None or not np.all(np.isfinite(d)):
                raise ScenarioError(
                    "sensors.neutral_axis_distance is needed for strain gauges (m below the "
                    "neutral axis of each gauge)")
            return self.strain_matrix(positions, d)
        return self.displacement_matrix(positions)

    def sensor_matrices(self, quantities, positions, neutral_axis_distance=None) -> np.ndarray:
        """(3, l, n): the matrices applied to V, V' and V'' for sensors of mixed quantities.

        Row c of ``matrices[o]`` is sensor c's observation row if its quantity is built from
        the modal coordinate of order o, else zero; the responses are
        ``sum_o modal[o] @ matrices[o].T``. ``neutral_axis_distance`` (m, one value or one per
        sensor; NaN or anything for the sensors that are not strain gauges) is required when a
        quantity is ``"strain"``.
        """
        positions = np.asarray(positions, dtype=float)
        if isinstance(quantities, str):
            quantities = (quantities,) * positions.size
        distances = (np.full(positions.size, np.nan) if neutral_axis_distance is None else
                     np.broadcast_to(np.asarray(neutral_axis_distance, dtype=float),
                                     positions.shape))
        matrices = np.zeros((3, positions.size, self.modes))
        quantities = tuple(quantities)
        if len(quantities) != positions.size:
            raise ValueError(f"{len(quantities)} quantities for {positions.size} positions")
        # the sensors of one quantity in one call (one evaluation of the mode shapes)
        for quantity in dict.fromkeys(quantities):
            members = [c for c, q in enumerate(quantities) if q == quantity]
            matrices[DERIVATIVE_ORDER.get(quantity, 0), members] = self.observation_matrix(
                quantity, positions[members], distances[members])
        return matrices


@dataclass(frozen=True)
class Beam(ModalBridge):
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
    damping_ratio : float or tuple of float, optional
        One viscous damping ratio for every mode, or one per mode (dimensionless,
        0 <= zeta < 1).
    damping_coefficient : float, optional
        The paper's viscous coefficient C (N s/m^2); mode j then has
        ``zeta_j = C / (2 mu omega_j)``.
    rayleigh_damping : (float, float), optional
        (alpha, beta) of the damping C = alpha M + beta K (alpha 1/s, beta s); mode j then has
        ``zeta_j = alpha / (2 omega_j) + beta omega_j / 2``.

    Give at most one of the three damping parameters; none means undamped.
    """

    span: float
    flexural_rigidity: float
    mass_per_length: float
    modes: int = 3
    damping_ratio: float | tuple[float, ...] | None = None
    damping_coefficient: float | None = None
    rayleigh_damping: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("span", "flexural_rigidity", "mass_per_length"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ScenarioError(f"bridge.{name} must be a positive number, got {value!r}")
        if isinstance(self.modes, bool) or int(self.modes) != self.modes or self.modes < 1:
            raise ScenarioError(f"bridge.modes must be a positive integer, got {self.modes!r}")
        ratio, rayleigh = check_damping(
            self.modes, self.damping_ratio, self.damping_coefficient, self.rayleigh_damping)
        # tuples keep the frozen dataclass hashable whatever sequence the caller gave
        object.__setattr__(self, "damping_ratio", ratio)
        object.__setattr__(self, "rayleigh_damping", rayleigh)
        self.damping_ratios  # noqa: B018 - raises on a critically damped mode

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

    @cached_property
    def damping_ratios(self) -> np.ndarray:
        """Damping ratio of each mode (dimensionless)."""
        return modal_damping_ratios(
            self.angular_frequencies, self.damping_ratio, self.damping_coefficient,
            self.rayleigh_damping, 1.0 / self.mass_per_length)

    @property
    def modal_force_factor(self) -> float:
        """2 / (mu L): a point force P at x drives mode j by 2 P sin(j pi x / L) / (mu L)."""
        return 2.0 / (self.mass_per_length * self.span)

    @property
    def supports_positions(self) -> np.ndarray:
        """Support positions (0, L), m."""
        return np.array([0.0, self.span])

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

    def mode_shapes_along(self, x) -> np.ndarray:
        """:meth:`mode_shapes` of positions ``x`` (N, k) that move uniformly along axis 0
        (axles at constant speed on a uniform time grid: ``x[s] = x[0] + s (x[-1] - x[0]) /
        (N - 1)``), shape (N, k, modes).

        The sine and cosine of the angle at sample b B + r come from their values at b B and
        at r by the angle-addition formulas (B about sqrt(N)): some 4 sqrt(N) trigonometric
        values per column instead of 2 N, equal to :meth:`mode_shapes`' within the rounding
        of the angles themselves (x pi / L eps). Zero off the span and at its supports, as the
        positions ``x`` themselves say.
        """
        x = np.asarray(x, dtype=float)
        count, columns = x.shape
        if count < 3:
            return self.mode_shapes(x)
        start = x[0] * (np.pi / self.span)  # (k,)
        step = (x[-1] - x[0]) * (np.pi / self.span) / (count - 1)
        block = int(np.ceil(np.sqrt(count)))
        blocks = -(-count // block)
        # one row per column of x, the samples along it (long inner loops)
        coarse = start[:, None] + (np.arange(blocks) * block)[None, :] * step[:, None]
        fine = step[:, None] * np.arange(block)[None, :]  # (k, B)
        coarse_sin, coarse_cos = np.sin(coarse)[:, :, None], np.cos(coarse)[:, :, None]
        fine_sin, fine_cos = np.sin(fine)[:, None, :], np.cos(fine)[:, None, :]
        sines = (coarse_sin * fine_cos + coarse_cos * fine_sin).reshape(columns, -1)[:, :count]
        shapes = np.empty(x.shape + (self.modes,))
        # exactly zero at the supports too: the sums' rounding there (1e-15, where the direct
        # sine of 0 is exact) would make an axle on a support a column of a regular step
        inside = (x > 0.0) & (x < self.span)
        shapes[..., 0] = sines.T * inside
        if self.modes > 1:  # sin(j a) by the recurrence of mode_shapes
            cosines = (coarse_cos * fine_cos - coarse_sin * fine_sin).reshape(columns, -1)
            twice_cos = 2.0 * cosines[:, :count].T
            shapes[..., 1] = twice_cos * shapes[..., 0]
            for j in range(2, self.modes):
                shapes[..., j] = twice_cos * shapes[..., j - 1] - shapes[..., j - 2]
        return shapes

    def mode_shape_slopes(self, x) -> np.ndarray:
        """Slopes d/dx sin(j pi x / L) = (j pi / L) cos(j pi x / L), 1/m, zero off the span."""
        x = np.asarray(x, dtype=float)
        slopes = self.wavenumbers * np.cos(x[..., None] * self.wavenumbers)
        return np.where(self.on_span(x)[..., None], slopes, 0.0)

    def mode_shape_curvatures(self, x) -> np.ndarray:
        """Curvatures -(j pi / L)^2 sin(j pi x / L), 1/m^2, zero off the span."""
        return -self.wavenumbers**2 * self.mode_shapes(x)

    def mode_shape_third_derivatives(self, x) -> np.ndarray:
        """Third derivatives -(j pi / L)^3 cos(j pi x / L), 1/m^3, zero off the span."""
        x = np.asarray(x, dtype=float)
        third = -self.wavenumbers**3 * np.cos(x[..., None] * self.wavenumbers)
        return np.where(self.on_span(x)[..., None], third, 0.0)

    def on_span(self, x) -> np.ndarray:
        """True where 0 <= x <= L."""
        x = np.asarray(x, dtype=float)
        return (x >= 0.0) & (x <= self.span)

    def flexural_rigidity_at(self, x) -> np.ndarray:
        """EI (N m^2) at positions x (m): constant on the span, zero off it."""
        return np.where(self.on_span(x), self.flexural_rigidity, 0.0)

    # --- observation matrices (eqs 5-8) ------------------------------------------------------
    def moment_matrix(self, positions) -> np.ndarray:
        """Matrix (l x n) mapping modal displacements (m) to sagging bending moments (N m).

        M(x) = -EI v''(x) = EI sum_j (j pi / L)^2 sin(j pi x / L) V_j (sagging positive).
        """
        return self.flexural_rigidity * self.wavenumbers**2 * self.displacement_matrix(positions)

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

    def static_shear(self, x, load_position, load=1.0):
        """Exact static shear force V = dM/dx (N) at x of a point load (N) at ``load_position``.

        (L - a) / L left of the load, -a / L right of it (a step of -P at the load; at x = a
        the section is taken just left of it), zero when either is off the span.
        """
        x = np.asarray(x, dtype=float)
        a = np.asarray(load_position, dtype=float)
        L = self.span
        value = np.where(x <= a, (L - a) / L, -a / L)
        return load * value * (self.on_span(x) & self.on_span(a))
