"""Validation of the independent finite-element oracle (tests/reference_fe.py).

Every test checks the FE simulator against a closed form, a textbook value or a law of
mechanics, never against numbers from the package or from the simulator itself.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import linalg
from scipy.optimize import brentq

from reference_fe import (
    GRAVITY,
    HalfCar,
    MovingForces,
    RigidOnSprings,
    build_beam,
    rayleigh_coefficients,
    simulate_fe,
)

L, EI, MU = 25.0, 2.6581e10, 6067.0  # f1 = 5.26 Hz simply supported
P = 100e3
H48 = L / 48  # element length of the default mesh
RIGID_EI = 1e15  # near-rigid deck: 1e5 N deflects it by ~1e-8 m



def ss_point_load_deflection(x, a, span, EI):
    """Simply supported beam, load P at a: P b x (L^2 - b^2 - x^2) / (6 L EI) for x <= a."""
    x, a = np.broadcast_arrays(x, a)
    left = P * (span - a) * x * (span**2 - (span - a) ** 2 - x**2) / (6 * span * EI)
    xr = span - x  # mirror for x > a
    right = P * a * xr * (span**2 - a**2 - xr**2) / (6 * span * EI)
    return np.where(x <= a, left, right)


def ss_point_load_moment(x, a, span):
    """Simply supported beam, load P at a: P x (L - a) / L for x <= a, P a (L - x) / L after."""
    x, a = np.broadcast_arrays(x, a)
    return np.where(x <= a, P * x * (span - a) / span, P * a * (span - x) / span)


# --------------------------------------------------------------------------------------------
# statics: slow crossings
# --------------------------------------------------------------------------------------------


def slow_crossing(spans, positions, method="nodal_average", **kwargs):
    """A constant force at 1 m/s (speed parameter c / (2 f1 L) < 0.004), 5 % damping."""
    total = float(np.sum(spans))
    return simulate_fe(spans, EI, MU, MovingForces(1.0, [0.0], [P]), positions=positions,
                       duration=total, sampling_rate=50.0, substeps=2,
                       damping=((0.05, 5.0), (0.05, 40.0)), moment_method=method, **kwargs)


def test_slow_force_on_simply_supported_beam_follows_the_static_influence_lines():
    """Oracle: static influence lines of a simply supported beam (e.g. Gere & Timoshenko,
    Mechanics of Materials, Appendix G): w = P b x (L^2 - b^2 - x^2) / (6 L EI) and
    M = P x (L - a) / L. Cubic Hermite elements give exact nodal deflections; an element's
    curvature moment is exact unless the load is inside it, where it is off by at most the
    fixed-end moment of a clamped element, P a b^2 / h^2 <= 4 P h / 27, so the nodal average
    of the two elements at a node is off by at most 2 P h / 27."""
    gauges = np.array([L / 4, L / 2])
    res = slow_crossing(L, gauges)
    a = res.time * 1.0
    settled = a > 3.0  # the small entry transient (~0.3 % of peak) has decayed by then
    w_exact = ss_point_load_deflection(gauges[None, :], a[:, None], L, EI)
    m_exact = ss_point_load_moment(gauges[None, :], a[:, None], L)
    peak_w, peak_m = w_exact.max(), P * L / 4
    assert np.abs(res.deflection - w_exact)[settled].max() < 1e-3 * peak_w
    m_error = np.abs(res.moment - m_exact)
    assert m_error[settled].max() < 2 * P * H48 / 27 + 1e-3 * peak_m
    adjacent = np.abs(a[:, None] - gauges[None, :]) < H48  # load in an element at the gauge node
    assert m_error[settled & ~adjacent.any(axis=1)].max() < 1e-3 * peak_m
    # the bound is nearly reached: the element error is real, and the test can see it
    assert m_error[settled].max() > P * H48 / 27


def test_element_moment_is_exact_when_the_load_is_outside_the_gauge_element():
    """Oracle: M = P a (L - x) / L (statics); the curvature of an unloaded cubic element is exact
    (its exact deflection is cubic), also at a gauge between nodes (x = 7.0 m, h = L/48)."""
    gauge = 7.0
    res = slow_crossing(L, [gauge], method="element")
    a = res.time * 1.0
    m_exact = ss_point_load_moment(gauge, a, L)
    e = int(gauge // H48)
    outside = (a > 3.0) & ((a < e * H48) | (a > (e + 1) * H48))
    assert np.abs(res.moment[:, 0] - m_exact)[outside].max() < 1e-3 * P * L / 4


def test_slow_force_on_two_span_beam_gives_the_three_moment_pier_moment():
    """Oracle: Clapeyron's three-moment equation for two equal spans L with a load P at a in
    span 1: M_pier = -P a (L^2 - a^2) / (4 L^2); error bound 2 P h / 27 as in the SS test."""
    span = 12.5
    res = slow_crossing([span, span], [span])
    a = res.time * 1.0
    h = 2 * span / 48
    in_span1 = (a > 2.0) & (a < span)
    m_exact = -P * a * (span**2 - a**2) / (4 * span**2)
    error = np.abs(res.moment[:, 0] - m_exact)[in_span1]
    peak = np.abs(m_exact[a < span]).max()  # P L / (6 sqrt 3) at a = L / sqrt 3
    assert peak == pytest.approx(P * span / (6 * np.sqrt(3)), rel=1e-3)
    assert error.max() < 2 * P * h / 27 + 2e-3 * peak
    far = a[in_span1] < span - h
    assert error[far].max() < 2e-3 * peak


def test_stepped_beam_mid_span_deflection_matches_virtual_work():
    """Oracle: unit-load (Maxwell-Mohr) integral of a simply supported beam, central load, EI1 on
    the outer quarters and EI2 = 3 EI1 in the middle half: w = 2 [P a^3 / (12 EI1) +
    P (L^3/8 - a^3) / (12 EI2)] with a = L / 4 (P L^3 / (48 EI) when EI1 = EI2)."""
    EI2 = 3 * EI
    res = slow_crossing(L, [L / 2], segments=[(L / 4, 3 * L / 4, EI2, MU)])
    a = L / 4
    exact = 2 * (P * a**3 / (12 * EI) + P * (L**3 / 8 - a**3) / (12 * EI2))
    at_mid = np.argmin(np.abs(res.time - L / 2))
    assert res.deflection[at_mid, 0] == pytest.approx(exact, rel=1e-3)


# --------------------------------------------------------------------------------------------
# dynamics of the bare beam
# --------------------------------------------------------------------------------------------


def test_constant_force_at_speed_matches_frybas_modal_series():
    """Oracle: Fryba, Vibration of Solids and Structures under Moving Loads (1972), eq. 1.29:
    undamped SS beam, v(x, t) = sum_j 2 P L^3 / (pi^4 EI j^4) (sin(j w t) - (j w / w_j)
    sin(w_j t)) / (1 - (j w / w_j)^2) sin(j pi x / L), w = pi c / L, while the force is on the
    span; 200 terms. Required: within 0.5 % of the peak mid-span deflection."""
    c = 30.0  # speed parameter c / (2 f1 L) = 0.11
    res = simulate_fe(L, EI, MU, MovingForces(c, [0.0], [P]), positions=[L / 2, L / 4],
                      duration=L / c)
    t = res.time
    w = np.pi * c / L
    exact = np.zeros((t.size, 2))
    for j in range(1, 201):
        wj = (j * np.pi / L) ** 2 * np.sqrt(EI / MU)
        ratio = j * w / wj
        part = (np.sin(j * w * t) - ratio * np.sin(wj * t)) / (1 - ratio**2)
        exact += (2 * P * L**3 / (np.pi**4 * EI * j**4) * part)[:, None] * np.sin(
            j * np.pi * res.positions / L)
    peak = np.abs(exact).max(axis=0)
    assert np.all(np.abs(res.deflection - exact).max(axis=0) < 5e-3 * peak)
    # and the record is dynamic: it differs from the static influence line by far more
    static = ss_point_load_deflection(L / 2, c * t, L, EI)
    assert np.abs(static - exact[:, 0]).max() > 0.05 * peak[0]


def clamped_pinned_roots(count):
    """Roots of tan(lam) = tanh(lam), the clamped-pinned beam (Blevins, Formulas for Natural
    Frequency and Mode Shape, Table 8-1: 3.92660, 7.06858, ...)."""
    return np.array([brentq(lambda x: np.tan(x) - np.tanh(x), (j + 1.25) * np.pi - 0.5,
                            (j + 1.25) * np.pi + 0.3) for j in range(count)])


def test_natural_frequencies_of_the_assembled_beams():
    """Oracle: Blevins, Formulas for Natural Frequency and Mode Shape, Table 8-1:
    f = lam^2 / (2 pi L^2) sqrt(EI / mu) with lam = j pi (pinned-pinned), 4.73004, 7.85320
    (clamped-clamped). Two equal continuous spans: antisymmetric modes are pinned-pinned modes
    of one span, symmetric ones clamped-pinned (zero slope at the pier), lam from
    tan(lam) = tanh(lam) = 3.92660, 7.06858."""
    def f(lam, span):
        return lam**2 / (2 * np.pi * span**2) * np.sqrt(EI / MU)

    ss = build_beam(L, EI, MU).natural_frequencies(4)
    assert ss == pytest.approx(f(np.arange(1, 5) * np.pi, L), rel=1e-5)

    cc = build_beam(L, EI, MU, end_rotational_stiffness=(np.inf, np.inf)).natural_frequencies(2)
    assert cc == pytest.approx(f(np.array([4.73004, 7.85320]), L), rel=1e-5)

    span = 12.5
    roots = clamped_pinned_roots(2)
    assert roots == pytest.approx([3.92660, 7.06858], abs=1e-5)
    lam = np.sort(np.concatenate([[np.pi, 2 * np.pi], roots]))
    two = build_beam([span, span], EI, MU).natural_frequencies(4)
    assert two == pytest.approx(f(lam, span), rel=1e-5)

    # a segment over the whole beam replaces EI and mu: f scales with sqrt(EI / mu)
    other = build_beam(L, EI, MU, segments=[(0.0, L, 4 * EI, MU)]).natural_frequencies(1)
    assert other[0] == pytest.approx(2 * f(np.pi, L), rel=1e-5)


def duhamel_sine(t, omega, nu, phi, t0, t1):
    """(1 / w) int_t0^min(t, t1) sin(nu tau + phi) sin(w (t - tau)) d tau, the response of an
    undamped unit oscillator (q'' + w^2 q = forcing) to a sine switched on at t0 and off at t1."""
    def antiderivative(tau):
        return 0.5 * (np.sin((nu + omega) * tau + phi - omega * t) / (nu + omega)
                      - np.sin((nu - omega) * tau + phi + omega * t) / (nu - omega))

    end = np.clip(t, t0, t1)
    return (antiderivative(end) - antiderivative(np.full_like(t, t0))) / omega


def test_time_varying_forces_of_two_vehicles_match_modal_superposition():
    """Oracle: exact modal superposition of an undamped SS beam (modes sin(j pi x / L), Clough &
    Penzien, Dynamics of Structures, ch. 18): q_j'' + w_j^2 q_j = 2 / (mu L) sum_i P_i(t)
    sin(j pi x_i / L) on the span, solved in closed form by Duhamel's integral (the forcing is a
    sum of switched sines) for 40 modes. One vehicle has a harmonic axle force P0 + P1 sin(W t),
    a second, faster one with a constant force enters later."""
    P0, P1, big_omega = P, 0.3 * P, 2 * np.pi * 3.0
    first = MovingForces(15.0, [0.0, 3.0],
                         [lambda t: P0 + P1 * np.sin(big_omega * t), 0.5 * P], entry_time=0.2)
    second = MovingForces(25.0, [0.0], [0.8 * P], entry_time=0.6)
    gauges = np.array([L / 2, L / 3])
    res = simulate_fe(L, EI, MU, [first, second], positions=gauges, duration=1.6, substeps=5)
    assert np.isnan(res.static_axle_loads[0])
    assert res.static_axle_loads[1:] == pytest.approx([0.5 * P, 0.8 * P])

    t = res.time
    # (speed, time at x = 0, constant part, harmonic amplitude) per axle
    axles = [(15.0, 0.2, P0, P1), (15.0, 0.2 + 3.0 / 15.0, 0.5 * P, 0.0), (25.0, 0.6, 0.8 * P, 0.0)]
    exact = np.zeros((t.size, gauges.size))
    for j in range(1, 41):
        w = (j * np.pi / L) ** 2 * np.sqrt(EI / MU)
        q = np.zeros_like(t)
        for c, t_in, constant, amplitude in axles:
            passing = j * np.pi * c / L  # sin(j pi x / L) = sin(passing t + phase)
            phase, t_out = -passing * t_in, t_in + L / c
            terms = [(constant, passing, phase),
                     (amplitude / 2, big_omega - passing, np.pi / 2 - phase),
                     (-amplitude / 2, big_omega + passing, np.pi / 2 + phase)]
            for coef, nu, phi in terms:
                if coef:
                    assert abs(abs(nu) - w) > 1e-3 * w  # no resonance in the closed form
                    q += coef * duhamel_sine(t, w, nu, phi, t_in, t_out)
        exact += 2 / (MU * L) * np.outer(q, np.sin(j * np.pi * gauges / L))
    peak = np.abs(exact).max(axis=0)
    assert np.all(np.abs(res.deflection - exact).max(axis=0) < 1e-3 * peak)


def test_prescribed_forces_superpose():
    """Oracle: superposition (the beam is linear): the record of two vehicles together is the sum
    of their records alone."""
    one = MovingForces(12.0, [0.0, 4.0], [P, 0.7 * P], entry_time=-0.3)
    two = MovingForces(30.0, [0.0], [0.5 * P], entry_time=0.4)
    kw = dict(positions=[L / 2, 20.0], duration=1.2, damping=((0.02, 5.0), (0.03, 40.0)),
              substeps=4)
    both = simulate_fe(L, EI, MU, [one, two], **kw)
    alone = [simulate_fe(L, EI, MU, v, **kw) for v in (one, two)]
    for name in ("deflection", "moment", "acceleration"):
        total = getattr(alone[0], name) + getattr(alone[1], name)
        scale = np.abs(total).max()
        assert np.abs(getattr(both, name) - total).max() < 1e-7 * scale  # round-off
    assert both.on_span[:, 0].all()  # the first vehicle started on the span at t = -0.3 s


# --------------------------------------------------------------------------------------------
# damping
# --------------------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(st.floats(0.005, 0.05), st.floats(0.5, 10.0), st.floats(1.2, 6.0))
def test_rayleigh_coefficients_reproduce_the_two_targets(zeta, f1, factor):
    """Oracle: the Rayleigh damping ratio zeta(w) = a / (2 w) + b w / 2 (Chopra, Dynamics of
    Structures, eq. 11.4.4) equals the targets at both frequencies (equal targets: a, b >= 0)."""
    f2 = factor * f1
    zeta2 = zeta * (1 + 0.5 * (factor - 1) / factor)  # rising with f: both coefficients >= 0
    a, b = rayleigh_coefficients(zeta, f1, zeta2, f2)
    for z, fr in ((zeta, f1), (zeta2, f2)):
        w = 2 * np.pi * fr
        assert a / (2 * w) + b * w / 2 == pytest.approx(z, rel=1e-10)


def test_rayleigh_damping_of_the_assembled_beam_has_the_target_modal_ratios():
    """Oracle: classical (Caughey) damping: C = a M + b K keeps the undamped modes, and the state
    matrix eigenvalues are -zeta_j w_j +- i w_j sqrt(1 - zeta_j^2); the ratios at the two target
    modes (1 and 3) equal the targets."""
    beam = build_beam(L, EI, MU, elements=16)
    f = beam.natural_frequencies(3)
    a, b = rayleigh_coefficients(0.02, f[0], 0.03, f[2])
    n = beam.n
    Minv = np.linalg.inv(beam.mass)
    C = a * beam.mass + b * beam.stiffness
    state = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-Minv @ beam.stiffness, -Minv @ C]])
    lam = linalg.eigvals(state)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))][:3]
    zeta = -lam.real / np.abs(lam)
    assert zeta[0] == pytest.approx(0.02, rel=1e-8)
    assert zeta[2] == pytest.approx(0.03, rel=1e-8)
    assert np.abs(lam) / (2 * np.pi) == pytest.approx(f, rel=1e-10)


def test_free_vibration_after_the_force_leaves_decays_with_the_rayleigh_ratios():
    """Oracle: free vibration of a classically damped SS beam, mid-span = sum over odd modes j of
    exp(-zeta_j w_j t) (A_j cos w_dj t + B_j sin w_dj t), w_j = (j pi / L)^2 sqrt(EI / mu),
    zeta_j = a / (2 w_j) + b w_j / 2: a least-squares fit with modes 1, 3, 5 leaves no residue
    (and the same fit with zeta_1 20 % off does)."""
    c = 25.0
    ratios = ((0.02, 5.0), (0.04, 50.0))
    res = simulate_fe(L, EI, MU, MovingForces(c, [0.0], [P]), positions=[L / 2],
                      duration=L / c + 1.5, damping=ratios, substeps=5)
    a, b = res.rayleigh
    free = res.time > L / c + 0.01
    t = res.time[free] - L / c
    y = res.deflection[free, 0]

    def residue(zeta_scale):
        cols = []
        for j in (1, 3, 5):
            w = (j * np.pi / L) ** 2 * np.sqrt(EI / MU)
            z = (a / (2 * w) + b * w / 2) * (zeta_scale if j == 1 else 1.0)
            wd = w * np.sqrt(1 - z**2)
            env = np.exp(-z * w * t)
            cols += [env * np.cos(wd * t), env * np.sin(wd * t)]
        X = np.column_stack(cols)
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        return np.abs(y - X @ coef).max() / np.abs(y).max()

    assert residue(1.0) < 5e-3
    assert residue(1.2) > 4 * residue(1.0)


# --------------------------------------------------------------------------------------------
# vehicles
# --------------------------------------------------------------------------------------------


def test_static_axle_loads_follow_from_equilibrium_of_the_body():
    """Oracle: statics, moments about the centre of mass: two axles 4 m apart, centre of mass
    1.5 m behind the front one: body shares M g 2.5 / 4 (front) and M g 1.5 / 4 (rear), plus the
    axle weights; three equal springs with the centre of mass over the middle axle: M g / 3
    each (symmetry). The contact forces start at these loads on the approach road."""
    body, axles = 18000.0, np.array([700.0, 1000.0])
    truck = HalfCar(10.0, [0.0, 4.0], body, 1.2e5, [4e5, 8e5], [1e4, 2e4], axles,
                    [1.75e6, 3.5e6], centre_of_mass=1.5, entry_time=0.5)
    three = RigidOnSprings(10.0, [0.0, 3.0, 6.0], 30000.0, 3e5, 6e5, entry_time=0.5)
    res = simulate_fe(L, RIGID_EI, MU, [truck, three], positions=[L / 2], duration=0.4,
                      elements=12)
    expected = np.concatenate([
        body * GRAVITY * np.array([2.5, 1.5]) / 4 + axles * GRAVITY,
        np.full(3, 30000.0 * GRAVITY / 3),
    ])
    assert res.static_axle_loads == pytest.approx(expected, rel=1e-12)
    assert not res.on_span.any()
    assert res.contact_force == pytest.approx(np.broadcast_to(expected, res.contact_force.shape),
                                              rel=1e-12)


def ramp_dip(x, start=2.0, length=1.0, depth=0.01):
    """A smooth 10 mm step down (r positive down) over 1 m from x = 2 m."""
    s = np.clip((np.asarray(x) - start) / length, 0.0, 1.0)
    return depth * 0.5 * (1 - np.cos(np.pi * s))


def bounce_residue(t, y, omegas):
    """Largest residue of a least-squares fit of y to cos and sin at the given frequencies."""
    X = np.column_stack([f(w * t) for w in omegas for f in (np.cos, np.sin)])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return np.abs(y - X @ coef).max() / np.abs(y).max()


def test_body_bounce_on_a_near_rigid_beam_has_the_spring_mass_frequency():
    """Oracle: undamped spring-mass bounce, w = sqrt(sum k / M), decoupled from pitch when
    sum k s_i = 0 (symmetric body): after a 10 mm dip the body oscillates about y = 10 mm at w
    (a fit at w leaves < 0.1 % residue, at 1.01 w it does not)."""
    mass, k = 20000.0, 5e5
    car = RigidOnSprings(2.0, [0.0, 4.0], mass, 1e5, k)
    res = simulate_fe(L, RIGID_EI, MU, car, positions=[L / 2], duration=12.0,
                      sampling_rate=200.0, substeps=5, road=ramp_dip, elements=24)
    after = res.time > 3.6  # the rear axle is past the dip at t = 3.5 s
    assert res.on_span[after].all()
    t, y = res.time[after], res.vehicle_displacement[after, 0] - 0.01
    w = np.sqrt(2 * k / mass)
    assert bounce_residue(t, y, [w]) < 1e-3
    assert bounce_residue(t, y, [1.01 * w]) > 0.05


def test_half_car_bounce_has_the_two_frequencies_of_the_bounce_subsystem():
    """Oracle: symmetric half car, in-phase motion of body (M) and both axles (2 m) is the 2-DOF
    system [[2 ks - M w^2, -2 ks], [-2 ks, 2 ks + 2 kt - 2 m w^2]] singular; its two roots
    (closed-form quadratic in w^2) explain the body bounce after a dip."""
    M, m, ks, kt = 18000.0, 800.0, 5e5, 3.5e6
    car = HalfCar(2.0, [0.0, 4.0], M, 1.1e5, ks, 0.0, m, kt)
    res = simulate_fe(L, RIGID_EI, MU, car, positions=[L / 2], duration=12.0,
                      sampling_rate=200.0, substeps=5, road=ramp_dip, elements=24)
    # det = 0:  2 M m w^4 - (M (2 ks + 2 kt) + 4 m ks) w^2 + 4 ks kt = 0
    qa, qb, qc = 2 * M * m, -(M * (2 * ks + 2 * kt) + 4 * m * ks), 4 * ks * kt
    w2 = (-qb + np.array([-1.0, 1.0]) * np.sqrt(qb**2 - 4 * qa * qc)) / (2 * qa)
    after = res.time > 3.6
    t, y = res.time[after], res.vehicle_displacement[after, 0] - 0.01
    assert bounce_residue(t, y, np.sqrt(w2)) < 1e-3
    assert bounce_residue(t, y, np.sqrt(w2) * [1.01, 1.0]) > 0.05


def test_mean_contact_forces_equal_the_static_loads_on_a_rough_road():
    """Oracle: impulse-momentum (Newton II integrated): over a window the impulse of each tyre's
    dynamic force equals minus the change of the vehicle momentum it drives, which stays
    bounded, so the time mean of each contact force tends to the static axle load. Here the
    dynamic forces are > 5 % of the load (rms) while their means are < 0.5 %."""
    def road(x):
        x = np.asarray(x)
        return (9e-3 * np.sin(2 * np.pi * x / 3.3 + 0.3) + 6e-3 * np.sin(2 * np.pi * x / 7.7)
                + 12e-3 * np.sin(2 * np.pi * x / 13.0 + 1.0))

    truck = HalfCar(10.0, [0.0, 4.5], 16000.0, 1.0e5, [4e5, 6e5], [1.5e4, 2e4], [600.0, 900.0],
                    [1.75e6, 3.5e6], tyre_damping=[2e3, 3e3], centre_of_mass=2.0)
    res = simulate_fe([25.0, 25.0, 25.0], RIGID_EI, MU, truck, positions=[12.5], duration=7.4,
                      sampling_rate=500.0, substeps=4, elements=30, road=road, approach=30.0)
    assert res.on_span[res.time > 0.5].all()
    dynamic = res.contact_force - res.static_axle_loads
    rms = np.sqrt((dynamic**2).mean(axis=0))
    assert np.all(rms > 0.05 * res.static_axle_loads)
    mean = np.trapezoid(dynamic, res.time, axis=0) / res.time[-1]
    assert np.all(np.abs(mean) < 5e-3 * res.static_axle_loads)


def test_a_body_on_soft_springs_loads_the_beam_like_constant_moving_forces():
    """Oracle: vibration isolation limit: a body on springs far softer than the bridge
    (f_bounce = 0.3 Hz << f1 = 5.3 Hz) hardly moves, so each contact force stays within
    k_i w_max of the static load and the deck responds as to constant moving forces of those
    loads (compared with the prescribed-force path of the same solver)."""
    c, mass = 10.0, 2 * P / GRAVITY
    k = mass * (2 * np.pi * 0.3) ** 2 / 2
    car = RigidOnSprings(c, [0.0, 2.0], mass, mass * 1.0, k)
    forces = MovingForces(c, [0.0, 2.0], [P, P])
    kw = dict(positions=[L / 2], duration=(L + 2) / c, damping=((0.02, 5.0), (0.02, 30.0)),
              substeps=2)
    with_car = simulate_fe(L, EI, MU, car, **kw)
    with_forces = simulate_fe(L, EI, MU, forces, **kw)
    peak = np.abs(with_forces.deflection).max()
    assert with_car.static_axle_loads == pytest.approx([P, P], rel=1e-12)
    assert np.abs(with_car.contact_force - P).max() < 2 * k * peak
    assert np.abs(with_car.deflection - with_forces.deflection).max() < 3e-3 * peak


def test_tyre_damper_acts_on_the_total_rate_of_the_tyre_deflection():
    """Oracle: a damper's force is c times the rate of change of its length. Under a moving axle
    the tyre deflection is delta = y + s theta - w(x(t), t), whose rate includes the convective
    c dw/dx; so F - W - k delta = c d(delta)/dt (central differences of the record), and leaving
    the convective term out breaks it. Also: the deck deflection under an axle equals the gauge
    deflection when the axle passes the gauge."""
    c, k, damper = 20.0, 8e5, 4e4
    car = RigidOnSprings(c, [0.0, 4.0], 20000.0, 1.5e5, k, damper)
    results = {conv: simulate_fe(L, EI, MU, car, positions=[L / 2], duration=1.2,
                                 damping=((0.02, 5.0), (0.02, 40.0)), convective=conv,
                                 substeps=4)
               for conv in (True, False)}
    ratios = {}
    for conv, res in results.items():
        s = np.array([0.0, 4.0]) - 2.0
        body = res.vehicle_displacement[:, [0]] + s * res.vehicle_displacement[:, [1]]
        delta = body - res.deck_under_axles
        damper_force = res.contact_force - res.static_axle_loads - k * delta
        rate = np.gradient(delta, res.time, axis=0)
        # the path kinks where an axle leaves the rigid road for the sloping deck end
        x = res.axle_positions
        smooth = (np.abs(x) > 3 * c / 1000) & (np.abs(x - L) > 3 * c / 1000)
        ratios[conv] = (np.abs(damper_force - damper * rate)[smooth].max()
                        / np.abs(damper * rate)[smooth].max())
    assert ratios[True] < 0.01
    assert ratios[False] > 0.1
    res = results[True]
    at_gauge = np.argmin(np.abs(res.axle_positions[:, 0] - L / 2))
    assert res.axle_positions[at_gauge, 0] == pytest.approx(L / 2, abs=1e-9)
    assert res.deck_under_axles[at_gauge, 0] == pytest.approx(res.deflection[at_gauge, 0],
                                                              rel=1e-12)


# --------------------------------------------------------------------------------------------
# convergence
# --------------------------------------------------------------------------------------------


def two_span_truck(**kwargs):
    truck = HalfCar(20.0, [0.0, 4.0], 18000.0, 1.2e5, 5e5, 1e4, 800.0, 3.5e6, tyre_damping=1e3)
    return simulate_fe([12.5, 12.5], EI, MU, truck, positions=[6.25, 12.5], duration=1.45,
                       damping=((0.02, 8.0), (0.02, 60.0)), **kwargs)


def test_moments_converge_as_the_elements_double():
    """Oracle: FE convergence theory: with the load inside an element the curvature moment error
    is O(h) (fixed-end moment bound 2 P h / 27), so successive differences fall by about 2 as
    the mesh doubles (12, 24, 48 elements); nodal deflections converge much faster."""
    runs = [two_span_truck(elements=n, substeps=4) for n in (12, 24, 48)]
    d_m = [np.abs(b.moment - a.moment).max() for a, b in zip(runs, runs[1:], strict=False)]
    d_w = [np.abs(b.deflection - a.deflection).max() for a, b in zip(runs, runs[1:], strict=False)]
    peak_m, peak_w = np.abs(runs[-1].moment).max(), np.abs(runs[-1].deflection).max()
    assert d_m[1] < 0.65 * d_m[0]
    assert d_m[1] < 0.02 * peak_m
    assert max(d_w) < 1e-4 * peak_w


def test_moments_converge_as_the_step_halves():
    """Oracle: Newmark average acceleration is second order: differences fall by about 4 as the
    step halves (substeps 2, 4, 8 at 1 kHz output)."""
    runs = [two_span_truck(elements=24, substeps=s) for s in (2, 4, 8)]
    d = [np.abs(b.moment - a.moment).max() for a, b in zip(runs, runs[1:], strict=False)]
    f = [np.abs(b.contact_force - a.contact_force).max()
         for a, b in zip(runs, runs[1:], strict=False)]
    assert d[1] < 0.35 * d[0]
    assert f[1] < 0.35 * f[0]
    assert d[1] < 1e-3 * np.abs(runs[-1].moment).max()


# --------------------------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: MovingForces(-1.0, [0.0], [P]), "speed"),
        (lambda: MovingForces(10.0, [1.0], [P]), r"offsets\[0\]"),
        (lambda: MovingForces(10.0, [0.0, 2.0], [P]), "loads"),
        (lambda: RigidOnSprings(10.0, [0.0], 1e4, 1e4, 1e5), "at least 2 axles"),
        (lambda: HalfCar(10.0, [0.0, 4.0], 1e4, 1e4, 1e5, 0.0, 0.0, 1e6), "axle_masses"),
        (lambda: RigidOnSprings(10.0, [0.0, 4.0], 1e4, 1e4, 1e5, centre_of_mass=5.0),
         "centre_of_mass"),
        (lambda: rayleigh_coefficients(0.02, 5.0, 0.02, 5.0), "must differ"),
        (lambda: rayleigh_coefficients(0.05, 5.0, 0.001, 50.0), "negative"),
        (lambda: build_beam(L, EI, MU, segments=[(20.0, 30.0, EI, MU)]), "segment ends"),
        (lambda: build_beam([10.0, -1.0], EI, MU), "spans"),
    ],
)
def test_bad_input_raises_one_clear_error(call, message):
    """Oracle: the input rules in the docstrings (ValueError naming the parameter)."""
    with pytest.raises(ValueError, match=message):
        call()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(positions=[30.0]), "positions"),
        (dict(moment_method="gauss"), "moment_method"),
        (dict(substeps=0), "substeps"),
        (dict(rayleigh=(0.1, 0.0), damping=((0.02, 5.0), (0.02, 30.0))), "not both"),
        (dict(road=3.0), "road"),
    ],
)
def test_bad_simulation_options_raise(kwargs, message):
    """Oracle: the input rules of simulate_fe's docstring."""
    options = dict(positions=[L / 2], duration=0.1) | kwargs
    with pytest.raises(ValueError, match=message):
        simulate_fe(L, EI, MU, MovingForces(10.0, [0.0], [P]), **options)
