"""Slab-on-girder deck as a grillage: girders along the span, slab members across it.

Geometry: x along the span from the left support (m), y across it in the girders' frame (m),
deflection w positive downward. Every node carries three degrees of freedom: w, the
longitudinal slope ``w_x = dw/dx`` (the rotation about the y axis, conjugate to a girder's
bending moment) and the transverse slope ``w_y = dw/dy`` (the rotation about the x axis,
conjugate to a girder's torque and to the slab's transverse moment). Slopes rather than signed
rotation vectors keep every member matrix the plain Hermite one.

Members:

* girder lines at the transverse positions ``girders``, one Hermite cubic beam element per
  longitudinal interval (EI_g on w, w_x) with a linear torsion element (GJ_g on w_y);
* slab members across the bays between neighbouring girder lines at every longitudinal node
  line, the slab's rigidities per metre of span lumped over the node's tributary length
  (half the neighbouring intervals): Hermite cubic bending in y (EI_s t on w, w_y) and linear
  torsion (GJ_s t on w_x).

Supports: every girder is simply supported at both ends of the deck (and at interior piers of a
continuous deck): w = 0 and, since the support line is a straight line across the deck (a
diaphragm or bearings at every girder), w_y = 0 along it - the condition of a plate edge simply
supported along x = const.

Mass: the deck's ``mass_per_length`` (kg/m) is shared among the girders in proportion to their
tributary widths (half the distance to each neighbour; an edge girder as far outside as half its
one spacing, the deck edge), as consistent Hermite mass on w, w_x; the slab members are
massless (their mass is the girders' share of the deck). Equally spaced girders get equal
shares. Rotary inertia is left out.

Loads and readings anywhere on the deck: a point (x, y) between girder lines g and g + 1
interpolates the lines' deflection w_g(x) (Hermite in x) and slope w_y,g(x) (linear in x, the
torsion element's shape) with the slab members' Hermite functions in y; outside the outer girder
lines (the overhang, at most half the edge spacing) the edge line extends rigidly,
``w = w_g + w_y,g (y - y_g)``. A load at (x, y) enters the model through the same
interpolation (consistent nodal loads), so responses obey Maxwell's reciprocity.

Gauges on a girder read that girder: its bending moment M = -EI_g w_g'' (strain M d / EI_g)
and its shear force V = -EI_g w_g''' (the girder element's end-force shear, constant along a
Hermite element); a reaction gauge reads the bearing under a girder line on a support line,
the jump of that girder's shear across it (the slab members on a support line carry nothing:
w and w_y are fixed all along it). Their static responses add the loaded element's
clamped-clamped solution to the nodal one, so the girders' moments and shears at a section
add up to the whole deck's statics and the bearings of a support line to its reaction.

Modes: the generalised eigenproblem of the reduced stiffness and mass matrices
(:func:`scipy.linalg.eigh`), each mode scaled to the modal mass ``mu L / 2`` of the sine modes
of a beam of the deck's mass per length (L the total length), so the modal equation reads as
:class:`~movingforce.model.bridge.Beam`'s:

    V_j'' + 2 zeta_j omega_j V_j' + omega_j^2 V_j = 2 / (mu L) * sum_i phi_j(x_i, y_i) P_i.

:meth:`Deck.wheel_lines` views the deck along a vehicle's two wheel lines with the 1-D modal
interface the simulator, the operator, the static correction and the identification methods
consume.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import ScenarioError
from .bridge import DERIVATIVE_ORDER, RESPONSE_QUANTITIES, check_damping, modal_damping_ratios

#: Fewest girder elements per span of the default mesh.
ELEMENTS_PER_SPAN = 16

#: Default elements per half wave of the highest longitudinal wave the kept modes reach (about
#: modes / girders + 1 half waves per span: each longitudinal wave comes with one mode per
#: transverse pattern).
ELEMENTS_PER_HALF_WAVE = 8

#: Most degrees of freedom of a deck's dense matrices (a 1500-square eigenproblem takes about a
#: second on one core).
MAX_DOFS = 1500

#: Distance (m) within which a gauge counts as on a girder line.
ON_LINE = 1e-6

#: Distance (m per m of deck) either side of a support line at which a bearing's reaction
#: reads the jump of its girder's shear; a load nearer the line stands on the bearing.
AT_SUPPORT = 1e-9

#: Share of a mode's largest nodal deflection the sign rule looks for.
SIGN_THRESHOLD = 0.01

#: Offsets of the three DOFs of a node.
W, WX, WY = 0, 1, 2

DECK_KEYS = ("girders", "girder_flexural_rigidity", "girder_torsional_rigidity",
             "slab_flexural_rigidity", "slab_torsional_rigidity", "elements")
"""Keys of a deck in a scenario's ``[bridge.deck]`` table."""


@dataclass(frozen=True)
class Deck:
    """A simply supported (or continuous) slab-on-girder deck modelled as a grillage.

    Parameters
    ----------
    spans : float or tuple of float
        Span lengths from left to right, m; every girder is continuous over interior piers.
    girders : tuple of float
        Transverse positions of the girder lines, m, ascending (two at least).
    girder_flexural_rigidity : float or tuple of float
        EI of every girder, N m^2 (one value for all or one per girder).
    girder_torsional_rigidity : float or tuple of float
        GJ of every girder, N m^2 (>= 0; one value or one per girder).
    slab_flexural_rigidity : float
        Transverse bending rigidity of the slab per metre of span, N m^2/m (>= 0).
    slab_torsional_rigidity : float
        Torsional rigidity of the slab per metre of span, N m^2/m (>= 0).
    mass_per_length : float
        Mass of the whole deck per metre of span, kg/m (shared among girders, see the module).
    modes : int
        Modes kept.
    elements : int, optional
        Girder elements per span (default: :data:`ELEMENTS_PER_SPAN` at least and
        :data:`ELEMENTS_PER_HALF_WAVE` per half wave of the highest kept longitudinal wave).
    damping_ratio, damping_coefficient, rayleigh_damping
        As for :class:`~movingforce.model.bridge.Beam` (``damping_coefficient`` per metre of deck,
        N s/m^2); at most one.

    Raises
    ------
    ScenarioError
        On invalid input, naming the key (``bridge.deck.girders``, ...).
    """

    spans: tuple[float, ...]
    girders: tuple[float, ...]
    girder_flexural_rigidity: float | tuple[float, ...]
    girder_torsional_rigidity: float | tuple[float, ...]
    slab_flexural_rigidity: float
    slab_torsional_rigidity: float
    mass_per_length: float
    modes: int = 10
    elements: int | None = None
    damping_ratio: float | tuple[float, ...] | None = None
    damping_coefficient: float | None = None
    rayleigh_damping: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        spans = (self.spans,) if np.ndim(self.spans) == 0 else tuple(self.spans)
        if not spans:
            raise ScenarioError("bridge.spans must list at least one span length")
        spans = tuple(_positive(s, f"bridge.spans[{i}]" if len(spans) > 1 else "bridge.span")
                      for i, s in enumerate(spans))
        girders = _girders(self.girders)
        count = len(girders)
        flexural = _per_girder(self.girder_flexural_rigidity, count,
                               "bridge.deck.girder_flexural_rigidity", positive=True)
        torsional = _per_girder(self.girder_torsional_rigidity, count,
                                "bridge.deck.girder_torsional_rigidity", positive=False)
        slab = tuple(_non_negative(getattr(self, key), f"bridge.deck.{key}")
                     for key in ("slab_flexural_rigidity", "slab_torsional_rigidity"))
        mass = _positive(self.mass_per_length, "bridge.mass_per_length")
        if isinstance(self.modes, bool) or not isinstance(self.modes, int | np.integer) \
                or self.modes < 1:
            raise ScenarioError(f"bridge.modes must be a positive integer, got {self.modes!r}")
        if self.elements is not None and (
                isinstance(self.elements, bool) or not isinstance(self.elements, int | np.integer)
                or self.elements < 2):
            raise ScenarioError(
                f"bridge.deck.elements must be an integer >= 2 (girder elements per span), "
                f"got {self.elements!r}")
        if not any(t > 0 for t in torsional) and slab[0] == 0:
            raise ScenarioError(
                "bridge.deck: girder_torsional_rigidity and slab_flexural_rigidity are both "
                "zero: nothing resists the girders' twist (give one of them)")
        ratio, rayleigh = check_damping(self.modes, self.damping_ratio,
                                        self.damping_coefficient, self.rayleigh_damping)
        for name, value in (("spans", spans), ("girders", girders),
                            ("girder_flexural_rigidity", flexural),
                            ("girder_torsional_rigidity", torsional),
                            ("slab_flexural_rigidity", slab[0]),
                            ("slab_torsional_rigidity", slab[1]), ("mass_per_length", mass),
                            ("modes", int(self.modes)), ("damping_ratio", ratio),
                            ("rayleigh_damping", rayleigh)):
            object.__setattr__(self, name, value)
        if self.dofs > MAX_DOFS:
            raise ScenarioError(
                f"bridge.deck: the grillage has {self.dofs} degrees of freedom, more than the "
                f"{MAX_DOFS} a deck may have (fewer modes, or a smaller bridge.deck.elements)")
        if self.modes > self._free.size:
            raise ScenarioError(
                f"bridge.modes = {self.modes} exceeds the {self._free.size} free degrees of "
                "freedom of the grillage (raise bridge.deck.elements)")
        self.damping_ratios  # noqa: B018 - raises on a critically damped mode

    # --- geometry ------------------------------------------------------------------------------
    @property
    def span(self) -> float:
        """Total length L of the deck, m."""
        return float(sum(self.spans))

    @property
    def supports_positions(self) -> np.ndarray:
        """Support lines x (m): 0, the interior piers, L."""
        return np.concatenate(([0.0], np.cumsum(self.spans)))

    @cached_property
    def elements_per_span(self) -> int:
        """Girder elements per span."""
        if self.elements is not None:
            return int(self.elements)
        half_waves = int(np.ceil(self.modes / len(self.girders))) + 1
        return max(ELEMENTS_PER_SPAN, ELEMENTS_PER_HALF_WAVE * half_waves)

    @cached_property
    def nodes(self) -> np.ndarray:
        """Longitudinal node lines x (m), uniform within each span; supports are node lines."""
        supports = self.supports_positions
        pieces = [np.linspace(a, b, self.elements_per_span, endpoint=False)
                  for a, b in zip(supports[:-1], supports[1:], strict=True)]
        return np.concatenate(pieces + [[self.span]])

    @property
    def dofs(self) -> int:
        """Degrees of freedom of the grillage before the supports (3 per node)."""
        return 3 * len(self.girders) * (len(self.spans) * self.elements_per_span + 1)

    def dof(self, node, girder, which) -> np.ndarray:
        """Index of DOF ``which`` (W, WX or WY) of node line ``node`` on girder ``girder``."""
        return 3 * (np.asarray(node) * len(self.girders) + np.asarray(girder)) + which

    @cached_property
    def edges(self) -> tuple[float, float]:
        """(left, right) edges of the deck, m: half the edge spacing outside the outer girders."""
        g = np.asarray(self.girders)
        return float(g[0] - 0.5 * (g[1] - g[0])), float(g[-1] + 0.5 * (g[-1] - g[-2]))

    @cached_property
    def mass_shares(self) -> np.ndarray:
        """Share of the deck's mass each girder carries (sums to 1): its tributary width."""
        g = np.asarray(self.girders)
        bounds = np.concatenate(([self.edges[0]], 0.5 * (g[:-1] + g[1:]), [self.edges[1]]))
        widths = np.diff(bounds)
        return widths / widths.sum()

    # --- matrices ------------------------------------------------------------------------------
    @cached_property
    def _matrices(self):
        """Stiffness K and mass M over all DOFs (dense)."""
        size = self.dofs
        K, M = np.zeros((size, size)), np.zeros((size, size))
        x = self.nodes
        h = np.diff(x)
        nodes = np.arange(x.size)
        girders = np.asarray(self.girders)
        for g, (EI, GJ, share) in enumerate(zip(self.girder_flexural_rigidity,
                                                 self.girder_torsional_rigidity,
                                                 self.mass_shares, strict=True)):
            bending = np.stack([self.dof(nodes[:-1], g, W), self.dof(nodes[:-1], g, WX),
                                self.dof(nodes[1:], g, W), self.dof(nodes[1:], g, WX)], axis=1)
            _add(K, bending, EI * _hermite_stiffness(h))
            _add(M, bending, share * self.mass_per_length * _hermite_mass(h))
            twist = np.stack([self.dof(nodes[:-1], g, WY), self.dof(nodes[1:], g, WY)], axis=1)
            _add(K, twist, GJ * _bar_stiffness(h))
        # slab members at every node line, lumped over the node's tributary length
        tributary = 0.5 * (np.concatenate(([0.0], h)) + np.concatenate((h, [0.0])))
        EI_s, GJ_s = self.slab_flexural_rigidity, self.slab_torsional_rigidity
        for g in range(girders.size - 1):
            b = np.full(x.size, girders[g + 1] - girders[g])
            bending = np.stack([self.dof(nodes, g, W), self.dof(nodes, g, WY),
                                self.dof(nodes, g + 1, W), self.dof(nodes, g + 1, WY)], axis=1)
            _add(K, bending, (EI_s * tributary)[:, None, None] * _hermite_stiffness(b))
            twist = np.stack([self.dof(nodes, g, WX), self.dof(nodes, g + 1, WX)], axis=1)
            _add(K, twist, (GJ_s * tributary)[:, None, None] * _bar_stiffness(b))
        return K, M

    @cached_property
    def _free(self) -> np.ndarray:
        """Indices of the DOFs not fixed by the supports (w and w_y on every support line)."""
        lines = np.searchsorted(self.nodes, self.supports_positions)
        g = np.arange(len(self.girders))
        fixed = np.concatenate([self.dof(line, g, which) for line in lines for which in (W, WY)])
        return np.setdiff1d(np.arange(self.dofs), fixed)

    @cached_property
    def _modes(self):
        """Angular frequencies (n,) and mode vectors over all DOFs (D, n)."""
        import scipy.linalg

        K, M = self._matrices
        free = self._free
        # K phi = w^2 M phi solved as M phi = (1 / w^2) K phi: K is positive definite, M only
        # semi-definite (the slopes w_y carry no mass); the lowest modes are the largest
        # eigenvalues (FiniteElementBeam does the same)
        with threadpool_limits(1):
            try:
                inverse, vectors = scipy.linalg.eigh(
                    M[np.ix_(free, free)], K[np.ix_(free, free)],
                    subset_by_index=[free.size - self.modes, free.size - 1])
            except np.linalg.LinAlgError as error:
                raise ScenarioError(
                    "bridge.deck: the grillage stiffness is singular (a mechanism: check the "
                    "rigidities)") from error
        inverse, vectors = inverse[::-1], vectors[:, ::-1]
        if not np.all(inverse > 0):
            raise ScenarioError(
                f"bridge.modes = {self.modes} reaches massless degrees of freedom of the "
                "grillage (keep fewer modes or raise bridge.deck.elements)")
        shapes = np.zeros((self.dofs, self.modes))
        shapes[free] = vectors
        modal_mass = np.einsum("dn,de,en->n", shapes, M, shapes)
        shapes *= np.sqrt(self.reference_modal_mass / modal_mass)
        deflections = shapes[W::3]
        peak = np.abs(deflections).max(axis=0)
        first = np.argmax(np.abs(deflections) >= SIGN_THRESHOLD * peak, axis=0)
        sign = np.sign(deflections[first, np.arange(self.modes)])
        shapes *= np.where(sign == 0, 1.0, sign)
        return np.sqrt(1.0 / inverse), shapes

    @property
    def reference_modal_mass(self) -> float:
        """mu L / 2, kg: the modal mass of every mode (as the sine modes of a uniform beam)."""
        return 0.5 * self.mass_per_length * self.span

    @property
    def modal_force_factor(self) -> float:
        """2 / (mu L), 1/kg: a point force P at (x, y) drives mode j by this times
        phi_j(x, y) P."""
        return 1.0 / self.reference_modal_mass

    @property
    def angular_frequencies(self) -> np.ndarray:
        """omega_j, rad/s, ascending."""
        return self._modes[0].copy()

    @property
    def frequencies(self) -> np.ndarray:
        """f_j = omega_j / (2 pi), Hz."""
        return self.angular_frequencies / (2 * np.pi)

    @property
    def mode_vectors(self) -> np.ndarray:
        """Nodal values of the modes (D, n), DOF :meth:`dof` order (w dimensionless, slopes
        1/m)."""
        return self._modes[1].copy()

    @cached_property
    def damping_ratios(self) -> np.ndarray:
        """Damping ratio of each mode (dimensionless); a viscous coefficient per metre of deck
        is shared like the mass, so zeta_j = C / (2 mu omega_j)."""
        return modal_damping_ratios(self.angular_frequencies, self.damping_ratio,
                                    self.damping_coefficient, self.rayleigh_damping,
                                    1.0 / self.mass_per_length)

    # --- interpolation -------------------------------------------------------------------------
    def _locate(self, x):
        """Element index (clipped to the mesh), local coordinate xi, length h, on-deck mask."""
        x = np.asarray(x, dtype=float)
        h_all = np.diff(self.nodes)
        index = np.clip(np.searchsorted(self.nodes, x, side="right") - 1, 0, h_all.size - 1)
        h = h_all[index]
        return index, (x - self.nodes[index]) / h, h, (x >= 0.0) & (x <= self.span)

    def _transverse(self, y):
        """Bay (left girder line) and transverse weights on (w_g, w_y,g, w_g+1, w_y,g+1)."""
        y = np.asarray(y, dtype=float)
        g = np.asarray(self.girders)
        bay = np.clip(np.searchsorted(g, y, side="right") - 1, 0, g.size - 2)
        b = g[bay + 1] - g[bay]
        eta = np.clip((y - g[bay]) / b, 0.0, 1.0)
        weights = _hermite(eta, b)
        left, right = y < g[0], y > g[-1]
        rigid_left = np.stack([np.ones_like(y), y - g[0], 0 * y, 0 * y], axis=-1)
        rigid_right = np.stack([0 * y, 0 * y, np.ones_like(y), y - g[-1]], axis=-1)
        weights = np.where(left[..., None], rigid_left, weights)
        weights = np.where(right[..., None], rigid_right, weights)
        return bay, weights

    def _interpolation(self, x, y, derivative: int = 0):
        """(indices, weights), each x.shape + (12,): the DOFs a field value at (x, y) reads and
        their weights, for w (``derivative`` 0), dw/dx (1), d2w/dx2 (2) or d3w/dx3 (3). Zero
        off the deck longitudinally."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        index, xi, h, on = self._locate(x)
        bay, across = self._transverse(y)
        along = _hermite_derivative(xi, h, derivative)  # (..., 4) on w_i, w_x,i, w_i+1, ...
        if derivative == 0:
            linear = np.stack([1 - xi, xi], axis=-1)
        elif derivative == 1:
            linear = np.stack([-1 / h, 1 / h], axis=-1)
        else:  # the torsion element's slope w_y is linear in x
            linear = np.zeros(xi.shape + (2,))
        indices, weights = [], []
        for side, line in ((0, bay), (1, bay + 1)):
            w_weight, slope_weight = across[..., 2 * side], across[..., 2 * side + 1]
            for node, which, weight in ((index, W, along[..., 0]), (index, WX, along[..., 1]),
                                        (index + 1, W, along[..., 2]),
                                        (index + 1, WX, along[..., 3])):
                indices.append(self.dof(node, line, which))
                weights.append(w_weight * weight)
            for node, weight in ((index, linear[..., 0]), (index + 1, linear[..., 1])):
                indices.append(self.dof(node, line, WY))
                weights.append(slope_weight * weight)
        weights = np.stack(weights, axis=-1) * on[..., None]
        return np.stack(indices, axis=-1), weights

    def _field(self, vectors, x, y, derivative=0):
        indices, weights = self._interpolation(x, y, derivative)
        return np.einsum("...a,...an->...n", weights, vectors[indices])

    def deck_mode_shapes(self, x, y) -> np.ndarray:
        """Mode shapes phi_j(x, y) (dimensionless) at deck points (m; broadcast), zero off
        the span: shape ``broadcast(x, y).shape + (modes,)``."""
        return self._field(self._modes[1], x, y)

    def deck_mode_shape_slopes(self, x, y) -> np.ndarray:
        """d phi_j / dx (1/m) at deck points, zero off the span."""
        return self._field(self._modes[1], x, y, derivative=1)

    def girder_curvatures(self, x, girder) -> np.ndarray:
        """Curvatures d2 phi_j / dx2 (1/m^2) of girder line ``girder`` at x (m); at a node
        line, the element right of it."""
        y = np.asarray(self.girders)[np.asarray(girder)]
        return self._field(self._modes[1], x, y, derivative=2)

    def girder_shears(self, x, girder) -> np.ndarray:
        """Shear forces (N per unit modal coordinate) of girder line ``girder`` at x (m):
        V = -EI_g d3 phi_j / dx3, the shear the girder element's end forces carry (constant
        along a Hermite element; at a node line, the element right of it; zero off the deck)."""
        girder = np.asarray(girder)
        y = np.asarray(self.girders)[girder]
        rigidity = np.asarray(self.girder_flexural_rigidity)[girder]
        return -np.asarray(rigidity)[..., None] * self._field(self._modes[1], x, y, derivative=3)

    def bearing_reactions(self, support, girder) -> np.ndarray:
        """Upward reactions (N per unit modal coordinate) of the bearing under girder line
        ``girder`` on the support line at ``support`` (m): the jump of the girder's shear
        across it, V(s+) - V(s-) (the slab members on a support line are not strained: w and
        w_y are fixed all along it, so the girder alone hands its load to its bearing)."""
        s, near = np.asarray(support, dtype=float), AT_SUPPORT * self.span
        return self.girder_shears(s + near, girder) - self.girder_shears(s - near, girder)

    # --- observation rows ------------------------------------------------------------------------
    def sensor_rows(self, quantities, positions, transverse_positions,
                    neutral_axis_distance=None) -> np.ndarray:
        """(3, l, n): rows applied to V, V', V'' for gauges at (x, y) (m), as
        :meth:`~movingforce.model.bridge.ModalBridge.sensor_matrices`.

        Displacement, velocity and acceleration read the deck at the point; bending moment
        (N m), strain (``neutral_axis_distance`` m below the girder's neutral axis) and shear
        force (N) read the girder whose line the gauge is on: M = -EI_g w_g'',
        V = -EI_g w_g'''; a reaction (N, upward) reads the bearing under the girder line it is
        on, on the support line at its x.
        """
        x = np.atleast_1d(np.asarray(positions, dtype=float))
        y = np.broadcast_to(np.asarray(transverse_positions, dtype=float), x.shape)
        if isinstance(quantities, str):
            quantities = (quantities,) * x.size
        quantities = tuple(quantities)
        d = (np.full(x.size, np.nan) if neutral_axis_distance is None
             else np.broadcast_to(np.asarray(neutral_axis_distance, dtype=float), x.shape))
        rows = np.zeros((3, x.size, self.modes))
        for c, quantity in enumerate(quantities):
            rows[DERIVATIVE_ORDER.get(quantity, 0), c] = self._row(
                quantity, x[c], y[c], d[c], c)
        return rows

    def _row(self, quantity, x, y, d, c):
        if quantity not in RESPONSE_QUANTITIES:
            raise ScenarioError(f"sensors.quantity must be one of "
                                f"{', '.join(RESPONSE_QUANTITIES)}, got {quantity!r}")
        if quantity in ("displacement", "velocity", "acceleration"):
            return self.deck_mode_shapes(x, y)
        girder = self._girder_of(y, c)
        if quantity == "shear_force":
            return self.girder_shears(x, girder)
        if quantity == "reaction":
            return self.bearing_reactions(self._support_of(x, c), girder)
        curvature = self.girder_curvatures(x, girder)
        if quantity == "bending_moment":
            return -self.girder_flexural_rigidity[girder] * curvature
        if not np.isfinite(d):
            raise ScenarioError("sensors.neutral_axis_distance is needed for strain gauges "
                                "(m below the neutral axis of each gauge)")
        return -d * curvature

    def _girder_of(self, y, c):
        g = np.asarray(self.girders)
        nearest = int(np.abs(g - y).argmin())
        if abs(g[nearest] - y) > ON_LINE:
            raise ScenarioError(
                f"sensors.transverse_positions[{c}] = {y:g} m is on no girder line (girders at "
                f"{', '.join(f'{v:g}' for v in g)} m): strain, moment and shear gauges read a "
                "girder, reaction gauges the bearing under one")
        return nearest

    def _support_of(self, x, c) -> float:
        supports = self.supports_positions
        nearest = float(supports[np.abs(supports - x).argmin()])
        if abs(nearest - x) > 1e-9 * self.span:
            raise ScenarioError(
                f"sensors.positions[{c}] = {x:g} m is not a support: a reaction gauge reads a "
                f"bearing on a support line (at {', '.join(f'{v:g}' for v in supports)} m)")
        return nearest

    # --- static influence --------------------------------------------------------------------
    @cached_property
    def _flexibility(self) -> np.ndarray:
        """K^-1 over all DOFs (zero rows and columns at the fixed ones)."""
        import scipy.linalg

        K = self._matrices[0]
        free = self._free
        G = np.zeros((self.dofs, self.dofs))
        with threadpool_limits(1):
            G[np.ix_(free, free)] = scipy.linalg.cho_solve(
                scipy.linalg.cho_factor(K[np.ix_(free, free)]), np.eye(free.size))
        return G

    def static_responses(self, quantities, positions, transverse_positions, load_x, load_y,
                         neutral_axis_distance=None) -> np.ndarray:
        """(..., l) static response of every gauge to a unit downward force (1 N) at each deck
        point (load_x, load_y) (m, broadcast to shape ...): deflections (m) at the gauges' points,
        girder moments (N m), strains and shear forces (N), bearing reactions (N, upward);
        zero for velocities and accelerations and for loads off the span.

        The grillage solution, exact between nodes too: the girder element that carries the
        load adds its clamped-clamped response (to the load's share on that girder line), so a
        girder's moment and shear are exact for the model everywhere, the girders' moments and
        shears at a section add up to the statics of the whole deck, and the bearings'
        reactions to the load.
        """
        x = np.atleast_1d(np.asarray(positions, dtype=float))
        y = np.broadcast_to(np.asarray(transverse_positions, dtype=float), x.shape)
        if isinstance(quantities, str):
            quantities = (quantities,) * x.size
        d = (np.full(x.size, np.nan) if neutral_axis_distance is None
             else np.broadcast_to(np.asarray(neutral_axis_distance, dtype=float), x.shape))
        load_x, load_y = np.broadcast_arrays(np.asarray(load_x, dtype=float),
                                             np.asarray(load_y, dtype=float))
        load_index, load_weight = self._interpolation(load_x, load_y)
        element, xi_load, h_load, on = self._locate(load_x)
        bay, across = self._transverse(load_y)
        out = np.zeros(load_x.shape + (x.size,))
        G = self._flexibility
        load = (load_index, load_weight, element, xi_load, h_load, on, bay, across)
        for c, quantity in enumerate(quantities):
            if DERIVATIVE_ORDER.get(quantity, 0) != 0:
                continue
            if quantity in ("shear_force", "reaction"):
                girder = self._girder_of(y[c], c)
                value = (self._static_shear(x[c], girder, load) if quantity == "shear_force"
                         else self._static_reaction(self._support_of(x[c], c), girder, load,
                                                    load_x))
                out[..., c] = np.where(on, value, 0.0)
                continue
            if quantity == "displacement":
                index, weight = self._interpolation(x[c], y[c])
                rigidities = None
            else:
                girder = self._girder_of(y[c], c)
                index, weight = self._interpolation(x[c], self.girders[girder], derivative=2)
                EI = self.girder_flexural_rigidity[girder]
                scale = -EI if quantity == "bending_moment" else -d[c]
                if quantity == "strain" and not np.isfinite(d[c]):
                    raise ScenarioError("sensors.neutral_axis_distance is needed for strain "
                                        "gauges (m below the neutral axis of each gauge)")
                weight = scale * weight
                rigidities = EI
            row = weight @ G[index]  # (D,): response of gauge c to a unit force on every DOF
            value = np.einsum("...a,...a->...", load_weight, row[load_index])
            # the local clamped response of the loaded girder element, on the girder lines
            # the gauge reads
            e_gauge, xi_gauge, h_gauge, _ = self._locate(x[c])
            same = (element == e_gauge) & on
            if np.any(same):
                s, p = xi_gauge * h_gauge, xi_load * h_load
                if rigidities is None:
                    g_bay, g_across = self._transverse(y[c])
                    local = 0.0
                    for gs in (0, 1):
                        for ls in (0, 1):
                            line = g_bay + gs
                            share = np.where(bay + ls == line, across[..., 2 * ls], 0.0)
                            EI_line = self.girder_flexural_rigidity[int(line)]
                            local = local + g_across[2 * gs] * share * _clamped_deflection(
                                s, p, h_gauge, EI_line)
                else:
                    share = (np.where(bay == girder, across[..., 0], 0.0)
                             + np.where(bay + 1 == girder, across[..., 2], 0.0))
                    moment = share * _clamped_moment(s, p, h_gauge)
                    local = moment if quantity == "bending_moment" else moment * d[c] / EI
                value = value + np.where(same, local, 0.0)
            out[..., c] = np.where(on, value, 0.0)
        return out

    def _static_shear(self, x: float, girder: int, load) -> np.ndarray:
        """Static shear (N per N) of girder line ``girder`` at x (m; zero off the deck) under
        unit loads ``load`` (what :meth:`static_responses` reads of them): the nodal solution's
        element shear plus the clamped element's own, V = b^2 (3 a + b) / h^3 - [x > a], of
        the load's share on the line when it stands in the gauge's element."""
        load_index, load_weight, element, xi_load, h_load, on, bay, across = load
        e_gauge, xi_gauge, h_gauge, gauge_on = self._locate(x)
        if not gauge_on:
            return np.zeros(element.shape)
        row = self._shear_row(x, girder)
        value = np.einsum("...a,...a->...", load_weight, row[load_index])
        same = (element == e_gauge) & on
        if not np.any(same):
            return value
        share = (np.where(bay == girder, across[..., 0], 0.0)
                 + np.where(bay + 1 == girder, across[..., 2], 0.0))
        p, b = xi_load * h_load, h_load - xi_load * h_load
        clamped = b**2 * (3 * p + b) / h_load**3 - (xi_gauge * h_gauge > p)
        return value + np.where(same, share * clamped, 0.0)

    def _shear_row(self, x: float, girder: int) -> np.ndarray:
        """(D,) girder ``girder``'s static shear at x (m) per unit force on every DOF."""
        index, weight = self._interpolation(x, self.girders[girder], derivative=3)
        return -self.girder_flexural_rigidity[girder] * weight @ self._flexibility[index]

    def _static_reaction(self, support: float, girder: int, load, load_x) -> np.ndarray:
        """Static upward reaction (N per N) of the bearing under girder line ``girder`` on the
        support line at ``support`` (m): the jump of the girder's static shear across it, plus
        the load's share on the line when it stands on the support line itself."""
        bay, across = load[6], load[7]
        near = AT_SUPPORT * self.span
        direct = np.abs(load_x - support) <= near
        share = (np.where(bay == girder, across[..., 0], 0.0)
                 + np.where(bay + 1 == girder, across[..., 2], 0.0))
        return (self._static_shear(support + near, girder, load)
                - self._static_shear(support - near, girder, load)
                + np.where(direct, share, 0.0))

    # --- views -------------------------------------------------------------------------------
    def wheel_lines(self, y_left, y_right, transverse_positions=()) -> WheelLines:
        """The deck seen along a vehicle's two wheel lines (m across), with gauges at
        ``transverse_positions`` (m, one per sensor of the scenario, in sensor order): a
        1-D modal bridge whose ``mode_shapes(x)`` is the mean of the two lines' shapes, so an
        axle force (the sum of its two equal wheels) drives the modes as it does a beam's."""
        return WheelLines(self, float(y_left), float(y_right),
                          tuple(float(v) for v in np.atleast_1d(transverse_positions)))

    def with_lanes(self, transverse_positions, lanes=()) -> DeckLanes:
        """The deck with its gauges' transverse positions (m, one per sensor) and its lanes
        (:class:`DeckLanes`)."""
        return DeckLanes(self, tuple(float(v) for v in np.atleast_1d(transverse_positions)),
                         tuple(lanes))


class DeckView:
    """The 1-D modal bridge interface of a :class:`Deck` with its gauges at
    (``positions``, ``transverse_positions``): the deck's modes, and sensor methods that take
    the gauges' x and pair them, in order, with the transverse positions held here."""

    deck: Deck
    transverse_positions: tuple[float, ...]

    @property
    def span(self) -> float:
        return self.deck.span

    @property
    def spans(self) -> tuple[float, ...]:
        return self.deck.spans

    @property
    def supports_positions(self) -> np.ndarray:
        return self.deck.supports_positions

    @property
    def modes(self) -> int:
        return self.deck.modes

    @property
    def angular_frequencies(self) -> np.ndarray:
        return self.deck.angular_frequencies

    @property
    def frequencies(self) -> np.ndarray:
        return self.deck.frequencies

    @property
    def damping_ratios(self) -> np.ndarray:
        return self.deck.damping_ratios

    @property
    def modal_force_factor(self) -> float:
        return self.deck.modal_force_factor

    @property
    def mass_per_length(self) -> float:
        return self.deck.mass_per_length

    @property
    def flexural_rigidity(self) -> float:
        """Sum of the girders' EI, N m^2 (the equivalent beam's)."""
        return float(sum(self.deck.girder_flexural_rigidity))

    def on_span(self, x) -> np.ndarray:
        """True where 0 <= x <= L."""
        x = np.asarray(x, dtype=float)
        return (x >= 0.0) & (x <= self.span)

    def reference_shapes(self, x) -> np.ndarray:
        """(x.size * girders, n) the deck's mode shapes along every girder line at x (m): the
        scale of a unit axle's modal input whatever lane it drives (conditioning)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        shapes = self.deck.deck_mode_shapes(x[:, None], np.asarray(self.deck.girders)[None, :])
        return shapes.reshape(-1, self.modes)

    def _across(self, positions) -> np.ndarray:
        positions = np.atleast_1d(np.asarray(positions, dtype=float))
        if len(self.transverse_positions) != positions.size:
            raise ScenarioError(
                f"sensors.transverse_positions has {len(self.transverse_positions)} values but "
                f"there are {positions.size} sensors (one transverse position per sensor)")
        return np.asarray(self.transverse_positions, dtype=float)

    def sensor_matrices(self, quantities, positions, neutral_axis_distance=None) -> np.ndarray:
        """(3, l, n) rows applied to V, V', V'' (:meth:`Deck.sensor_rows`)."""
        return self.deck.sensor_rows(quantities, positions, self._across(positions),
                                     neutral_axis_distance)

    def observation_matrix(self, quantity: str, positions, neutral_axis_distance=None):
        """(l, n) rows of one quantity for all the gauges."""
        rows = self.sensor_matrices(quantity, positions, neutral_axis_distance)
        return rows[DERIVATIVE_ORDER[quantity]]

    def displacement_matrix(self, positions) -> np.ndarray:
        """(l, n) deflection rows (m per unit modal coordinate) at the gauges' points."""
        return self.observation_matrix("displacement", positions)

    def moment_matrix(self, positions) -> np.ndarray:
        """(l, n) girder moment rows (N m) at the gauges."""
        return self.observation_matrix("bending_moment", positions)

    def strain_matrix(self, positions, neutral_axis_distance) -> np.ndarray:
        """(l, n) girder strain rows at the gauges."""
        return self.observation_matrix("strain", positions, neutral_axis_distance)


@dataclass(frozen=True)
class WheelLines(DeckView):
    """A :class:`Deck` along one vehicle's two wheel lines with the 1-D modal bridge interface.

    ``mode_shapes(x)`` is the mean of the deck's shapes under the two wheels, so a force P on
    an axle (P / 2 per wheel) drives mode j by ``modal_force_factor * mode_shapes(x)_j * P``
    exactly as on a beam.
    """

    deck: Deck
    y_left: float
    y_right: float
    transverse_positions: tuple[float, ...] = ()
    lanes: tuple[Lane, ...] = ()

    def __post_init__(self) -> None:
        left, right = self.deck.edges
        for name in ("y_left", "y_right"):
            value = getattr(self, name)
            if not np.isfinite(value) or not left - ON_LINE <= value <= right + ON_LINE:
                raise ScenarioError(
                    f"vehicle: a wheel line at y = {value:g} m is off the deck "
                    f"([{left:g}, {right:g}] m across: half the edge spacing outside the outer "
                    "girders)")

    @property
    def centre(self) -> float:
        """Transverse position of the vehicle's centre line, m."""
        return 0.5 * (self.y_left + self.y_right)

    def mode_shapes(self, x) -> np.ndarray:
        """Mean of the two wheel lines' mode shapes at x (m), ``x.shape + (modes,)``."""
        x = np.asarray(x, dtype=float)
        return 0.5 * (self.deck.deck_mode_shapes(x, self.y_left)
                      + self.deck.deck_mode_shapes(x, self.y_right))

    def mode_shape_slopes(self, x) -> np.ndarray:
        """Mean of the two wheel lines' slopes d phi / dx (1/m) at x (m)."""
        x = np.asarray(x, dtype=float)
        return 0.5 * (self.deck.deck_mode_shape_slopes(x, self.y_left)
                      + self.deck.deck_mode_shape_slopes(x, self.y_right))

    def static_sensor_responses(self, quantities, positions, axle_positions,
                                neutral_axis_distance=None) -> np.ndarray:
        """(..., l, k) exact static response of every gauge to a unit force (1 N) on every axle
        at ``axle_positions`` (..., k) m, half on each wheel line; zero off the span."""
        a = np.asarray(axle_positions, dtype=float)
        across = self._across(positions)
        both = sum(self.deck.static_responses(quantities, positions, across, a, y,
                                              neutral_axis_distance)
                   for y in (self.y_left, self.y_right))
        return 0.5 * np.swapaxes(both, -1, -2)


@dataclass(frozen=True)
class Lane:
    """A traffic lane: ``name``, ``centre`` (m across, the girders' frame) and the
    ``direction`` its traffic drives (``"left_to_right"`` or ``"right_to_left"``)."""

    name: str
    centre: float
    direction: str


@dataclass(frozen=True)
class DeckLanes(DeckView):
    """A :class:`Deck` with its gauges and lanes, carrying any number of vehicles: the
    bridge of a scenario with several vehicles (or none) on a deck.

    The modes and the gauges are the deck's; what an axle does depends on its vehicle's wheel
    lines, so :func:`vehicle_path` gives each vehicle's :class:`WheelLines` and reading mode
    shapes here, without saying whose, raises instead of answering for the wrong lane.
    """

    deck: Deck
    transverse_positions: tuple[float, ...]
    lanes: tuple[Lane, ...] = ()

    def _refuse(self, *_args, **_kwargs):
        raise ScenarioError(
            "bridge.deck: what an axle does on a deck depends on its vehicle's wheel lines: "
            "ask the vehicle's own view (model.deck.vehicle_path)")

    mode_shapes = mode_shape_slopes = static_sensor_responses = _refuse


def refuse_deck(bridge_or_data, what: str) -> None:
    """ScenarioError (one line) when ``bridge_or_data`` - a bridge model, or a scenario's
    ``[bridge]`` table as a mapping - is a deck, for what does not handle decks yet (``what``
    names it) and would otherwise weigh a vehicle in a lane it did not drive."""
    inner = getattr(bridge_or_data, "bridge", None)
    deck = (isinstance(bridge_or_data, dict) and bridge_or_data.get("deck") is not None) or \
        isinstance(bridge_or_data, DeckView) or isinstance(inner, DeckView)
    if deck:
        raise ScenarioError(f"bridge.deck: {what} does not handle decks with lanes yet (simulate "
                            "and identify do)")


#: Gauges within this distance (m) along the span read one cross-section (or support line).
SECTION_TOLERANCE = 1e-3


def sections(kinds, positions, joins=None) -> list[list[int]]:
    """Channel indices grouped by cross-section: channels of one kind (``kinds``, e.g. their
    quantities) within SECTION_TOLERANCE of each other along the span (``positions``, m),
    in the order of their first channel; a channel whose ``joins`` entry is false stays alone
    (all join by default)."""
    positions = np.asarray(positions, dtype=float)
    joins = np.ones(positions.size, bool) if joins is None else np.asarray(joins, bool)
    groups, done = [], np.zeros(positions.size, bool)
    for c in range(positions.size):
        if done[c]:
            continue
        members = [c]
        if joins[c]:
            members = [j for j in range(c, positions.size)
                       if not done[j] and joins[j] and kinds[j] == kinds[c]
                       and abs(positions[j] - positions[c]) <= SECTION_TOLERANCE]
        done[members] = True
        groups.append(members)
    return groups


def carrying(bridge, vehicles):
    """The bridge of a scenario with ``vehicles`` (VehicleSpecs): on a deck the lanes' view
    (:class:`DeckLanes`) or, for one vehicle, its own wheel lines; a beam as it is."""
    if not isinstance(bridge, DeckView):
        return bridge
    lanes = DeckLanes(bridge.deck, bridge.transverse_positions, bridge.lanes)
    return vehicle_path(lanes, vehicles[0]) if len(vehicles) == 1 else lanes


def keep_gauge_lines(bridge, keep):
    """The bridge with only the gauges ``keep`` (0-based, in order): a deck view keeps their
    transverse positions; a beam (and a subset of a beam's modes) is returned as it is."""
    inner = getattr(bridge, "bridge", None)
    if inner is not None and hasattr(bridge, "kept"):  # a ModalSubset of the bridge's modes
        return replace(bridge, bridge=keep_gauge_lines(inner, keep))
    if not isinstance(bridge, DeckView):
        return bridge
    across = tuple(bridge.transverse_positions[int(j)] for j in keep)
    return replace(bridge, transverse_positions=across)


def vehicle_path(bridge, vehicle):
    """The bridge as ``vehicle`` (a scenario's VehicleSpec) sees it: on a deck the deck along
    the vehicle's wheel lines (:class:`WheelLines`), on a beam the beam itself."""
    lines = getattr(vehicle, "wheel_lines", None)
    inner = getattr(bridge, "bridge", None)
    if lines is not None and inner is not None and hasattr(bridge, "kept"):
        return replace(bridge, bridge=vehicle_path(inner, vehicle))  # a subset of its modes
    if lines is None or not isinstance(bridge, DeckView):
        return bridge
    if isinstance(bridge, WheelLines) and (bridge.y_left, bridge.y_right) == tuple(lines):
        return bridge
    return WheelLines(bridge.deck, *lines, bridge.transverse_positions, bridge.lanes)


# --- member matrices and shape functions ---------------------------------------------------------


def _add(matrix, dofs, blocks) -> None:
    """Scatter-add element blocks (E, a, a) at DOFs (E, a) into ``matrix``."""
    np.add.at(matrix, (dofs[:, :, None], dofs[:, None, :]), blocks)


def _hermite_stiffness(h) -> np.ndarray:
    """(E, 4, 4) Euler-Bernoulli element stiffness per unit EI on (w1, w'1, w2, w'2)."""
    h = np.asarray(h, dtype=float)[:, None, None]
    k = np.array([[12, 6, -12, 6], [6, 4, -6, 2], [-12, -6, 12, -6], [6, 2, -6, 4]], float)
    power = np.array([0, 1, 0, 1])
    return k * h ** (power[:, None] + power[None, :]) / h**3


def _hermite_mass(h) -> np.ndarray:
    """(E, 4, 4) consistent element mass per unit mass per length on (w1, w'1, w2, w'2)."""
    h = np.asarray(h, dtype=float)[:, None, None]
    m = np.array([[156, 22, 54, -13], [22, 4, 13, -3], [54, 13, 156, -22],
                  [-13, -3, -22, 4]], float) / 420
    power = np.array([0, 1, 0, 1])
    return m * h ** (power[:, None] + power[None, :]) * h


def _bar_stiffness(h) -> np.ndarray:
    """(E, 2, 2) torsion element stiffness per unit GJ on the two end rotations."""
    h = np.asarray(h, dtype=float)[:, None, None]
    return np.array([[1.0, -1.0], [-1.0, 1.0]]) / h


def _hermite(xi, h) -> np.ndarray:
    """Hermite cubic shape functions (..., 4) on (w1, w'1, w2, w'2) at xi in [0, 1]."""
    xi2, xi3 = xi * xi, xi * xi * xi
    return np.stack((1 - 3 * xi2 + 2 * xi3, h * (xi - 2 * xi2 + xi3), 3 * xi2 - 2 * xi3,
                     h * (xi3 - xi2)), axis=-1)


def _hermite_derivative(xi, h, order: int) -> np.ndarray:
    """x-derivative of order 0, 1, 2 or 3 of the Hermite shape functions, (..., 4)."""
    if order == 0:
        return _hermite(xi, h)
    if order == 1:
        xi2 = xi * xi
        return np.stack(((-6 * xi + 6 * xi2) / h, 1 - 4 * xi + 3 * xi2, (6 * xi - 6 * xi2) / h,
                         3 * xi2 - 2 * xi), axis=-1)
    if order == 2:
        return np.stack(((12 * xi - 6) / h**2, (6 * xi - 4) / h, (6 - 12 * xi) / h**2,
                         (6 * xi - 2) / h), axis=-1)
    one = np.ones_like(xi)  # a cubic's third derivative is constant along its element
    return np.stack((12 * one / h**3, 6 * one / h**2, -12 * one / h**3, 6 * one / h**2),
                    axis=-1)


def _clamped_deflection(s, a, h, rigidity):
    """Deflection (m per N) at s of a beam of length h clamped at both ends, unit load at a
    (Roark's formulas, fixed-fixed beam with a concentrated load)."""
    b = h - a
    r = h - s
    left = b**2 * s**2 * (3 * a * h - (3 * a + b) * s)
    right = a**2 * r**2 * (3 * b * h - (3 * b + a) * r)
    return np.where(s <= a, left, right) / (6 * rigidity * h**3)


def _clamped_moment(s, a, h):
    """Sagging moment (N m per N) at s of a clamped-clamped beam of length h, unit load at a."""
    b = h - a
    return -a * b**2 / h**2 + b**2 * (3 * a + b) / h**3 * s - np.maximum(s - a, 0.0)


# --- validation ----------------------------------------------------------------------------------


def _number(value, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ScenarioError(f"{key} must be a number, got {value!r}")
    return float(value)


def _positive(value, key: str) -> float:
    number = _number(value, key)
    if not np.isfinite(number) or number <= 0:
        raise ScenarioError(f"{key} must be a positive number, got {value!r}")
    return number


def _non_negative(value, key: str) -> float:
    number = _number(value, key)
    if not np.isfinite(number) or number < 0:
        raise ScenarioError(f"{key} must be a number >= 0, got {value!r}")
    return number


def _girders(girders) -> tuple[float, ...]:
    key = "bridge.deck.girders"
    if np.ndim(girders) != 1 or isinstance(girders, str):
        raise ScenarioError(f"{key} must list the girder lines' transverse positions (m), "
                            f"got {girders!r}")
    values = tuple(_number(v, f"{key}[{i}]") for i, v in enumerate(girders))
    if len(values) < 2:
        raise ScenarioError(f"{key} needs two girder lines at least, got {len(values)}")
    if not all(np.isfinite(values)) or not all(b > a for a, b in zip(values, values[1:],
                                                                    strict=False)):
        raise ScenarioError(f"{key} must be finite and strictly ascending, got {list(values)}")
    return values


def _per_girder(value, count: int, key: str, positive: bool) -> tuple[float, ...]:
    check = _positive if positive else _non_negative
    if np.ndim(value) == 0:
        return (check(value, key),) * count
    values = tuple(value)
    if len(values) != count:
        raise ScenarioError(f"{key} has {len(values)} values for {count} girders (give one "
                            "value for all or one per girder)")
    return tuple(check(v, f"{key}[{i}]") for i, v in enumerate(values))
