"""Independent references for the slab-on-girder deck (src/movingforce/model/deck.py).

Shares no code with ``movingforce`` (numpy and scipy only).

1. Harmonic analysis of the grillage's continuum limit (Hendry, A. W. & Jaeger, L. G., "The
   Analysis of Grid Frameworks and Related Structures", Chatto & Windus, 1958; Cusens, A. R. &
   Pama, R. P., "Bridge Deck Analysis", Wiley, 1975, ch. 4): on a single simply supported span
   with the transverse medium spread continuously along x, every longitudinal harmonic
   ``sin(n pi x / L)`` decouples and leaves a 2G x 2G transverse problem in the girder lines'
   deflection and transverse-slope amplitudes (W_g, Theta_g). A lumped grillage converges to it
   as its node lines get closer, so it checks the deck's assembly, its supports and its
   convergence without sharing its discretisation (Fourier series in x instead of elements).

Conventions: x along the span (m), y across (m), deflection positive down, sagging moments
positive; girder line g at ``girders[g]``.
"""

from __future__ import annotations

import numpy as np


def _transverse_beam(b: float) -> np.ndarray:
    """Exact stiffness per unit EI of a prismatic beam of length b on (w1, w'1, w2, w'2)."""
    return np.array([[12, 6 * b, -12, 6 * b], [6 * b, 4 * b * b, -6 * b, 2 * b * b],
                     [-12, -6 * b, 12, -6 * b], [6 * b, 2 * b * b, -6 * b, 4 * b * b]]) / b**3


def _cubic(eta: float, b: float) -> np.ndarray:
    """The transverse beam's cubic shape functions at eta = (y - y_g) / b."""
    e2, e3 = eta * eta, eta**3
    return np.array([1 - 3 * e2 + 2 * e3, b * (eta - 2 * e2 + e3), 3 * e2 - 2 * e3,
                     b * (e3 - e2)])


def harmonic_stiffness(k, girders, EI, GJ, EI_s, GJ_s) -> np.ndarray:
    """(H, 2G, 2G) stiffness per unit length of harmonic amplitudes (W_0, Theta_0, W_1, ...)
    for wavenumbers k (H,) rad/m: strain energy per unit length = 1/2 U^T K U (averaged over
    the span, so the common factor L / 2 of sin^2 and cos^2 is left out on both sides)."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    G = len(girders)
    EI = np.broadcast_to(np.asarray(EI, dtype=float), (G,))
    GJ = np.broadcast_to(np.asarray(GJ, dtype=float), (G,))
    K = np.zeros((k.size, 2 * G, 2 * G))
    for g in range(G):
        K[:, 2 * g, 2 * g] += EI[g] * k**4          # girder bending, w'' = -k^2 W sin
        K[:, 2 * g + 1, 2 * g + 1] += GJ[g] * k**2  # girder torsion, d(w_y)/dx = k Theta cos
    for g in range(G - 1):
        b = girders[g + 1] - girders[g]
        dofs = [2 * g, 2 * g + 1, 2 * g + 2, 2 * g + 3]
        K[:, np.ix_(dofs, dofs)[0], np.ix_(dofs, dofs)[1]] += EI_s * _transverse_beam(b)
        # slab torsion: twist d2w/dxdy, with w_x = k W cos linear across the bay
        twist = GJ_s / b * np.array([[1.0, -1.0], [-1.0, 1.0]])
        pair = [2 * g, 2 * g + 2]
        K[:, np.ix_(pair, pair)[0], np.ix_(pair, pair)[1]] += (k**2)[:, None, None] * twist
    return K


def transverse_load(girders, y: float) -> np.ndarray:
    """(2G,) share of a unit load at y on (W_g, Theta_g): the slab's cubic between the two
    girder lines around it (a rigid extension outside the outer girders)."""
    g = np.asarray(girders, dtype=float)
    T = np.zeros(2 * g.size)
    if y <= g[0]:
        T[0], T[1] = 1.0, y - g[0]
        return T
    if y >= g[-1]:
        T[-2], T[-1] = 1.0, y - g[-1]
        return T
    bay = int(np.searchsorted(g, y, side="right") - 1)
    b = g[bay + 1] - g[bay]
    T[2 * bay:2 * bay + 4] = _cubic((y - g[bay]) / b, b)
    return T


def girder_moments(span, girders, EI, GJ, EI_s, GJ_s, x, load_x, load_y,
                   harmonics=20000) -> np.ndarray:
    """(G,) sagging moment (N m) of every girder at x of a unit force (1 N) at (load_x,
    load_y) on a simply supported single span: sum over harmonics of EI_g k^2 W_g sin(k x)."""
    n = np.arange(1, harmonics + 1)
    k = n * np.pi / span
    K = harmonic_stiffness(k, girders, EI, GJ, EI_s, GJ_s)
    # the load's harmonic n per unit length: (2 / L) sin(k a), spread across as the slab's cubic
    load = (2.0 / span) * np.sin(k * load_x)[:, None] * transverse_load(girders, load_y)
    U = np.linalg.solve(K, load[:, :, None])[:, :, 0]
    EI = np.broadcast_to(np.asarray(EI, dtype=float), (len(girders),))
    return np.einsum("h,hg->g", k**2 * np.sin(k * x), U[:, 0::2] * EI)


def frequencies(span, girders, EI, GJ, EI_s, GJ_s, girder_masses, count, harmonics=12):
    """The ``count`` lowest natural frequencies (Hz) of the continuum-limit grillage: for each
    harmonic the generalised eigenproblem K_n U = omega^2 M U with the girders' masses per
    length on W (the transverse slopes massless, condensed out)."""
    G = len(girders)
    masses = np.broadcast_to(np.asarray(girder_masses, dtype=float), (G,))
    found = []
    for n in range(1, harmonics + 1):
        K = harmonic_stiffness([n * np.pi / span], girders, EI, GJ, EI_s, GJ_s)[0]
        w, t = np.arange(0, 2 * G, 2), np.arange(1, 2 * G, 2)
        condensed = K[np.ix_(w, w)] - K[np.ix_(w, t)] @ np.linalg.solve(K[np.ix_(t, t)],
                                                                       K[np.ix_(t, w)])
        scale = 1.0 / np.sqrt(masses)
        found.extend(np.sqrt(np.linalg.eigvalsh(scale[:, None] * condensed * scale[None, :])))
    return np.sort(np.asarray(found))[:count] / (2 * np.pi)


# --- 2. direct time integration of a full grillage under moving vehicles -------------------------
#
# The grillage of girder lines (Hermite cubic bending on (w, dw/dx), linear torsion on dw/dy) and
# slab members at every node line (the slab's rigidities per metre lumped over the node's
# tributary length: cubic bending on (w, dw/dy), linear torsion on dw/dx), every girder end and
# pier with w = dw/dy = 0, the deck's mass shared among the girders by tributary width (half the
# spacing to each neighbour, half the edge spacing outside the outer girders), Rayleigh damping
# C = alpha M + beta K - solved in physical coordinates (no modes) by Newmark's average
# acceleration on the coupled deck-vehicle system. An axle's two wheels carry half its force each;
# the axle's spring sees the mean deflection under its wheels. The time-varying contact is a
# rank-(axles) update of the constant part, solved by the Woodbury identity with the constant
# part's inverse formed once.


def _hermite_x(xi, h):
    """Cubic shape functions on (w1, w1', w2, w2') and their second x-derivatives."""
    values = np.array([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3),
                       3 * xi**2 - 2 * xi**3, h * (xi**3 - xi**2)])
    curvature = np.array([(12 * xi - 6) / h**2, (6 * xi - 4) / h, (6 - 12 * xi) / h**2,
                          (6 * xi - 2) / h])
    return values, curvature


def _element_end_forces(EI, h, u):
    """End forces (down positive) the nodes put on a girder element of length h and rigidity
    EI with nodal (w1, w1', w2, w2') = u, no load inside: its stiffness times u."""
    return EI * _transverse_beam(h) @ u


class Grillage:
    """The full grillage's matrices, its load vectors and its girder moments."""

    def __init__(self, spans, girders, EI, GJ, EI_s, GJ_s, mass_per_length, elements_per_span,
                 rayleigh):
        spans = np.atleast_1d(np.asarray(spans, dtype=float))
        self.girders = np.asarray(girders, dtype=float)
        G = self.G = self.girders.size
        self.EI = np.broadcast_to(np.asarray(EI, dtype=float), (G,)).copy()
        GJ = np.broadcast_to(np.asarray(GJ, dtype=float), (G,))
        supports = np.concatenate(([0.0], np.cumsum(spans)))
        self.length = supports[-1]
        pieces = [np.linspace(a, b, elements_per_span + 1)
                  for a, b in zip(supports[:-1], supports[1:], strict=True)]
        self.x = np.unique(np.concatenate(pieces))
        X = self.x.size
        self.size = 3 * X * G
        K = np.zeros((self.size, self.size))
        M = np.zeros_like(K)
        spacing = np.diff(self.girders)
        widths = 0.5 * (np.concatenate(([spacing[0]], spacing))
                        + np.concatenate((spacing, [spacing[-1]])))
        masses = mass_per_length * widths / widths.sum()

        def dof(i, g, which):  # which: 0 w, 1 dw/dx, 2 dw/dy
            return 3 * (i * G + g) + which

        for g in range(G):
            for i in range(X - 1):
                h = self.x[i + 1] - self.x[i]
                d = [dof(i, g, 0), dof(i, g, 1), dof(i + 1, g, 0), dof(i + 1, g, 1)]
                K[np.ix_(d, d)] += self.EI[g] * _transverse_beam(h)
                m = masses[g] * h / 420 * np.array(
                    [[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                     [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
                M[np.ix_(d, d)] += m
                t = [dof(i, g, 2), dof(i + 1, g, 2)]
                K[np.ix_(t, t)] += GJ[g] / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
        for i in range(X):
            tributary = 0.5 * ((self.x[i] - self.x[i - 1] if i > 0 else 0.0)
                               + (self.x[i + 1] - self.x[i] if i < X - 1 else 0.0))
            for g in range(G - 1):
                b = spacing[g]
                d = [dof(i, g, 0), dof(i, g, 2), dof(i, g + 1, 0), dof(i, g + 1, 2)]
                K[np.ix_(d, d)] += EI_s * tributary * _transverse_beam(b)
                t = [dof(i, g, 1), dof(i, g + 1, 1)]
                K[np.ix_(t, t)] += GJ_s * tributary / b * np.array([[1.0, -1.0], [-1.0, 1.0]])
        fixed = [dof(int(np.argmin(np.abs(self.x - s))), g, which)
                 for s in supports for g in range(G) for which in (0, 2)]
        self.free = np.setdiff1d(np.arange(self.size), fixed)
        self.K, self.M = K, M
        self.C = rayleigh[0] * M + rayleigh[1] * K
        self.dof = dof

    def load(self, x, y):
        """(dofs, weights) of a unit downward force at (x, y): the force goes to the girder
        lines around y by the transverse member's cubic (a rigid overhang outside), on each
        line as a point force (cubic in x) and a torque about x (linear in x)."""
        out_d, out_w = [], []
        if not 0.0 <= x <= self.length:
            return np.zeros(0, int), np.zeros(0)
        i = int(min(np.searchsorted(self.x, x, side="right") - 1, self.x.size - 2))
        h = self.x[i + 1] - self.x[i]
        xi = (x - self.x[i]) / h
        along, _ = _hermite_x(xi, h)
        T = transverse_load(self.girders, y)
        for g in range(self.G):
            w_share, t_share = T[2 * g], T[2 * g + 1]
            if w_share == 0.0 and t_share == 0.0:
                continue
            for node, which, value in ((i, 0, along[0]), (i, 1, along[1]), (i + 1, 0, along[2]),
                                       (i + 1, 1, along[3])):
                out_d.append(self.dof(node, g, which))
                out_w.append(w_share * value)
            out_d += [self.dof(i, g, 2), self.dof(i + 1, g, 2)]
            out_w += [t_share * (1 - xi), t_share * xi]
        return np.asarray(out_d), np.asarray(out_w)

    def loads(self, xs, ys):
        """Vectorised :meth:`load` for points (P,): DOFs (P, 12) and weights (P, 12), zero
        weights off the span."""
        xs, ys = np.asarray(xs, float), np.asarray(ys, float)
        on = (xs >= 0.0) & (xs <= self.length)
        i = np.clip(np.searchsorted(self.x, xs, side="right") - 1, 0, self.x.size - 2)
        h = self.x[i + 1] - self.x[i]
        xi = np.clip((xs - self.x[i]) / h, 0.0, 1.0)
        along, _ = _hermite_x(xi, h)  # (4, P)
        g = self.girders
        bay = np.clip(np.searchsorted(g, ys, side="right") - 1, 0, g.size - 2)
        b = g[bay + 1] - g[bay]
        eta = np.clip((ys - g[bay]) / b, 0.0, 1.0)
        T = np.stack([1 - 3 * eta**2 + 2 * eta**3, b * (eta - 2 * eta**2 + eta**3),
                      3 * eta**2 - 2 * eta**3, b * (eta**3 - eta**2)])
        left, right = ys < g[0], ys > g[-1]
        T[:, left] = np.stack([np.ones(left.sum()), ys[left] - g[0], 0 * ys[left],
                               0 * ys[left]])
        T[:, right] = np.stack([0 * ys[right], 0 * ys[right], np.ones(right.sum()),
                                ys[right] - g[-1]])
        dofs, weights = [], []
        for side in (0, 1):
            line = bay + side
            w_share, t_share = T[2 * side], T[2 * side + 1]
            for node, which, value in ((i, 0, w_share * along[0]), (i, 1, w_share * along[1]),
                                       (i + 1, 0, w_share * along[2]),
                                       (i + 1, 1, w_share * along[3]),
                                       (i, 2, t_share * (1 - xi)), (i + 1, 2, t_share * xi)):
                dofs.append(self.dof(node, line, which))
                weights.append(value)
        return np.stack(dofs, axis=1), np.stack(weights, axis=1) * on[:, None]

    def static(self, x, y):
        """Full DOF vector (fixed ones zero) of the static solution under a unit force at
        (x, y)."""
        d, w = self.load(x, y)
        f = np.zeros(self.size)
        np.add.at(f, d, w)
        u = np.zeros(self.size)
        K = self.K[np.ix_(self.free, self.free)]
        u[self.free] = np.linalg.solve(K, f[self.free])
        return u

    def shear(self, u, x, g, loads=()):
        """Shear force (N; positive where the part left of x is pushed up) of girder g at x:
        from the end forces of the element there (the left end's, less the loads between its
        left end and x on line g: the element's own clamped reactions to its loads added to its
        nodal end forces)."""
        i = int(min(np.searchsorted(self.x, x, side="right") - 1, self.x.size - 2))
        h = self.x[i + 1] - self.x[i]
        d = [self.dof(i, g, 0), self.dof(i, g, 1), self.dof(i + 1, g, 0), self.dof(i + 1, g, 1)]
        # the node pushes the element's left end down by f[0]: the part left of the cut pushes
        # the part right of it down by f[0], so the shear (upward on the left part) is -f[0]
        value = -_element_end_forces(self.EI[g], h, u[d])[0]
        for a, y, force in loads:
            if self.x[i] <= a <= self.x[i + 1]:
                share = transverse_load(self.girders, y)[2 * g] * force
                p, b = a - self.x[i], self.x[i + 1] - a
                value += share * b**2 * (3 * p + b) / h**3  # the clamped element's left reaction
                if a < x:
                    value -= share
        return value

    def reaction(self, u, support, g, loads=(), velocity=None, acceleration=None):
        """Upward reaction (N) of the bearing under girder g at the support line at
        ``support`` (m): the load the DOF w there receives (the loads' consistent shares on it)
        less the deck's elastic, damping and inertial forces on it (full K, C and M rows)."""
        node = int(np.argmin(np.abs(self.x - support)))
        dof = self.dof(node, g, 0)
        value = -self.K[dof] @ u
        if velocity is not None:
            value -= self.C[dof] @ velocity
        if acceleration is not None:
            value -= self.M[dof] @ acceleration
        for a, y, force in loads:
            d, w = self.load(a, y)
            value += force * w[d == dof].sum()
        return value

    def moment(self, u, x, g, loads=()):
        """Sagging moment (N m) of girder g at x for DOFs u, plus the clamped response of the
        element there to the point loads ``(x, y, force)`` in it (their share on line g)."""
        i = int(min(np.searchsorted(self.x, x, side="right") - 1, self.x.size - 2))
        h = self.x[i + 1] - self.x[i]
        xi = (x - self.x[i]) / h
        _, curvature = _hermite_x(xi, h)
        d = [self.dof(i, g, 0), self.dof(i, g, 1), self.dof(i + 1, g, 0), self.dof(i + 1, g, 1)]
        value = -self.EI[g] * curvature @ u[d]
        s = xi * h
        for a, y, force in loads:
            if self.x[i] <= a <= self.x[i + 1]:
                share = transverse_load(self.girders, y)[2 * g]
                p, b = a - self.x[i], self.x[i + 1] - a
                clamped = -p * b**2 / h**2 + b**2 * (3 * p + b) / h**3 * s - max(s - p, 0.0)
                value += share * force * clamped
        return value


def vehicle_positions(t, speed, offsets, entry_time, direction, length):
    """(k,) axle positions (m) at time t: left to right x = c (t - t0) - offset, right to
    left x = L - c (t - t0) + offset."""
    offsets = np.asarray(offsets, dtype=float)
    travelled = speed * (t - entry_time) - offsets
    return travelled if direction == "left_to_right" else length - travelled


def simulate_grillage(grillage, vehicles, gauges, duration, sampling_rate, substeps=5):
    """Direct Newmark integration of the full grillage under moving vehicles.

    vehicles : list of dicts with speed (m/s), offsets (m), entry_time (s), direction,
        wheel_lines (y_left, y_right) m, and either weights (N per axle, moving forces) or a
        rigid body on axle springs: mass (kg), pitch_inertia (kg m^2), stiffness, damping (per
        axle, N/m and N s/m), centre_of_mass (m behind the first axle), weights computed from
        static equilibrium (gravity 9.80665 m/s^2) on the springs; optionally
        left_shares (per axle, the share of its force on wheel_lines[0], default 0.5; the
        axle's spring sees the deflection under its wheels weighted alike).
    gauges : list of (x, girder index, kind): kind a neutral axis distance (m) for a strain,
        None for a bending moment, "shear_force" for the shear force of that girder at x,
        "reaction" for the reaction of the bearing under it at the support at x.

    Returns (time (N,), readings (N, gauges), contact forces (N, total axles; NaN off the
    span), static axle weights (total axles,)).
    """
    gravity = 9.80665
    D = grillage.size
    f = grillage.free
    dt = 1.0 / (sampling_rate * substeps)
    a0, a1 = 4 / dt**2, 2 / dt
    # vehicle coordinates (bounce, pitch) of the sprung vehicles after the deck DOFs
    vehicle_dofs, rows, statics, axle_k, axle_c, v_mass = [], [], [], [], [], []
    total = D
    for v in vehicles:
        k = len(v["offsets"])
        if "mass" in v:
            e = np.asarray(v["offsets"], float) - v["centre_of_mass"]
            ks = np.broadcast_to(np.asarray(v["stiffness"], float), (k,))
            # static equilibrium on the springs: K [y, theta] = [M g, 0]
            Kv = np.array([[ks.sum(), (ks * e).sum()], [(ks * e).sum(), (ks * e * e).sum()]])
            y0 = np.linalg.solve(Kv, [v["mass"] * gravity, 0.0])
            statics.append(ks * (y0[0] + e * y0[1]))
            vehicle_dofs.append(total)
            rows.append(np.stack([np.ones(k), e], axis=1))
            axle_k.append(ks)
            axle_c.append(np.broadcast_to(np.asarray(v["damping"], float), (k,)))
            v_mass += [v["mass"], v["pitch_inertia"]]
            total += 2
        else:
            statics.append(np.asarray(v["weights"], float))
            vehicle_dofs.append(None)
            rows.append(None)
            axle_k.append(None)
            axle_c.append(None)
    keep = np.concatenate([f, np.arange(D, total)])  # free DOFs of the whole system
    n = keep.size
    index = -np.ones(total, int)
    index[keep] = np.arange(n)
    import scipy.sparse
    import scipy.sparse.linalg

    Md = scipy.sparse.csr_matrix(grillage.M[np.ix_(f, f)])
    Kd = scipy.sparse.csr_matrix(grillage.K[np.ix_(f, f)])
    Cd = scipy.sparse.csr_matrix(grillage.C[np.ix_(f, f)])
    Mv = np.asarray(v_mass)
    nd = f.size
    A0 = scipy.sparse.block_diag([Kd + a1 * Cd + a0 * Md, scipy.sparse.diags(a0 * Mv)]
                                 if Mv.size else [Kd + a1 * Cd + a0 * Md], format="csc")
    solve = scipy.sparse.linalg.splu(A0).solve

    steps = int(round(duration * sampling_rate)) * substeps
    every = np.arange(steps + 1) * dt
    tables = []  # per vehicle: positions (T, k), reduced DOFs (T, k, 24), weights (T, k, 24)
    for v in vehicles:
        x = vehicle_positions(every[:, None], v["speed"], v["offsets"], v["entry_time"],
                              v["direction"], grillage.length)
        T, k = x.shape
        d, w = grillage.loads(np.repeat(x.ravel(), 2), np.tile(v["wheel_lines"], T * k))
        left = np.broadcast_to(np.asarray(v.get("left_shares", 0.5), float), (k,))
        shares = np.stack([left, 1.0 - left], axis=1)  # (k, 2): each wheel's share
        d = d.reshape(T, k, 24)
        w = (w.reshape(T, k, 2, 12) * shares[None, :, :, None]).reshape(T, k, 24)
        reduced = index[d]
        tables.append((x, np.maximum(reduced, 0), np.where(reduced >= 0, w, 0.0)))

    def contacts(step):
        """Per axle: (vehicle, axle, position, deck DOFs (reduced), weights): the two wheels'
        load vectors weighted by their shares."""
        return [(vi, a, x[step, a], d[step, a], w[step, a])
                for vi, (x, d, w) in enumerate(tables) for a in range(x.shape[1])]

    u, vel, acc = np.zeros(n), np.zeros(n), np.zeros(n)
    readings, forces, times = [], [], []

    def record(t, u, vel, acc, cs):
        full = np.zeros(total)
        full[keep] = u
        dot = np.zeros(total)
        dot[keep] = vel
        ddot = np.zeros(total)
        ddot[keep] = acc
        P, loads = [], []
        for vi, a, xa, d, w in cs:
            v = vehicles[vi]
            force = statics[vi][a]
            if rows[vi] is not None:
                first = index[vehicle_dofs[vi]]
                body = u[first] + rows[vi][a, 1] * u[first + 1]
                body_rate = vel[first] + rows[vi][a, 1] * vel[first + 1]
                force += axle_k[vi][a] * (body - w @ u[d]) + axle_c[vi][a] * (
                    body_rate - w @ vel[d])
            P.append(force if 0 <= xa <= grillage.length else np.nan)
            if 0 <= xa <= grillage.length:
                share = float(np.broadcast_to(np.asarray(v.get("left_shares", 0.5), float),
                                              (len(v["offsets"]),))[a])
                loads += [(xa, y, part * force)
                          for y, part in zip(v["wheel_lines"], (share, 1.0 - share),
                                             strict=True)]
        values = []
        for x, g, kind in gauges:
            if kind == "shear_force":
                values.append(grillage.shear(full[:D], x, g, loads))
            elif kind == "reaction":
                values.append(grillage.reaction(full[:D], x, g, loads, dot[:D], ddot[:D]))
            else:
                m = grillage.moment(full[:D], x, g, loads)
                values.append(m if kind is None else m * kind / grillage.EI[g])
        times.append(t)
        readings.append(values)
        forces.append(P)

    cs = contacts(0)
    record(0.0, u, vel, acc, cs)
    for step in range(1, steps + 1):
        t = step * dt
        cs = contacts(step)
        rhs = np.zeros(n)
        rhs[:nd] = Md @ (a0 * u[:nd] + 4 / dt * vel[:nd] + acc[:nd]) \
            + Cd @ (a1 * u[:nd] + vel[:nd])
        rhs[nd:] = Mv * (a0 * u[nd:] + 4 / dt * vel[nd:] + acc[nd:])
        U, S = [], []
        for vi, a, xa, d, w in cs:
            on = 0 <= xa <= grillage.length
            if on:
                np.add.at(rhs, d, statics[vi][a] * w)  # the static weight on the deck
            if rows[vi] is None:
                continue
            g = np.zeros(n)
            if on:
                np.add.at(g, d, -w)
            first = index[vehicle_dofs[vi]]
            g[first:first + 2] += rows[vi][a]
            s = axle_k[vi][a] + a1 * axle_c[vi][a]
            rhs += axle_c[vi][a] * g * (g @ (a1 * u + vel))
            U.append(g)
            S.append(s)
        x = solve(rhs)
        if U:
            U = np.stack(U, axis=1)
            AU = solve(U)
            small = np.diag(1.0 / np.asarray(S)) + U.T @ AU
            x = x - AU @ np.linalg.solve(small, U.T @ x)
        new_acc = a0 * (x - u) - 4 / dt * vel - acc
        vel = vel + 0.5 * dt * (acc + new_acc)
        u, acc = x, new_acc
        if step % substeps == 0:
            record(t, u, vel, acc, cs)
    return (np.asarray(times), np.asarray(readings), np.asarray(forces),
            np.concatenate(statics))
