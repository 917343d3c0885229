"""The closed forms against the paper's eqs 9 and 14, written out here independently."""

import numpy as np
import pytest

from movingforce.model import closed_form
from movingforce.model.bridge import Beam
from movingforce.model.vehicles import AxleLayout

BEAM = Beam(27.4, 2.6581e10, 6067.0, modes=5)
LAYOUT = AxleLayout(20.0, (0.0, 4.0))
LOADS = np.array([40e3, 50e3])
X = np.array([6.85, 13.7, 20.55])


def paper_series(t, x, moment: bool):
    """Eq. 9 (or 14 when ``moment``) for loads on the span, exact factor 2 L^3 / (pi^4 EI)."""
    L, EI, c = BEAM.span, BEAM.flexural_rigidity, LAYOUT.speed
    omega = BEAM.angular_frequencies
    alpha = np.pi * c / (L * omega[0])
    total = np.zeros((t.size, x.size))
    for offset, P in zip(LAYOUT.axle_offsets, LOADS, strict=True):
        for j in range(1, BEAM.modes + 1):
            factor = 2 * L * j**2 / np.pi**2 if moment else 2 * L**3 / (np.pi**4 * EI)
            time_part = np.sin(j * np.pi * (c * t - offset) / L) - alpha / j * np.sin(
                omega[j - 1] * (t - offset / c)
            )
            total += (P * factor / (j**2 * (j**2 - alpha**2)) * time_part)[:, None] * np.sin(
                j * np.pi * x / L
            )
    return total


def test_undamped_solution_is_the_papers_eq_9_and_14_while_both_loads_are_on():
    """Oracle: the paper's eqs 9 and 14 (Fryba's series for constant moving loads, with the
    exact factor 2 L^3 / (pi^4 EI) of NOTES.md), written out independently in paper_series."""
    t = np.linspace(4.0 / 20.0, 27.4 / 20.0, 200)  # second axle in, first not yet out
    v = closed_form.deflection(BEAM, LAYOUT, LOADS, t, X, static_correction=False)
    m = closed_form.bending_moment(BEAM, LAYOUT, LOADS, t, X, static_correction=False)
    assert v == pytest.approx(paper_series(t, X, moment=False), rel=1e-9, abs=1e-12)
    assert m == pytest.approx(paper_series(t, X, moment=True), rel=1e-9, abs=1e-6)


@pytest.mark.parametrize("zeta", [0.0, 0.03])
def test_solution_satisfies_the_modal_equation_and_is_smooth_at_exit(zeta):
    """Oracle: eq. 4 itself - numerical derivatives of the returned displacement are the
    returned rates, they satisfy the modal equation with the loads on the span, and after
    the last load leaves the energy is constant (undamped) or decays (damped)."""
    beam = Beam(27.4, 2.6581e10, 6067.0, modes=3, damping_ratio=zeta)
    dt = 1e-5
    t = np.arange(0.0, 3.0, dt)
    V, Vd, Vdd = closed_form.modal_response(beam, LAYOUT, LOADS, t)
    # the returned rates are the derivatives of the returned displacement
    assert np.abs(np.gradient(V, dt, axis=0) - Vd)[1:-1].max() < 1e-6 * np.abs(Vd).max()
    assert np.abs(np.gradient(Vd, dt, axis=0) - Vdd)[2:-2].max() < 1e-3 * np.abs(Vdd).max()
    # and they satisfy eq. 4 with the loads acting only while on the span
    shapes = beam.mode_shapes(LAYOUT.axle_positions(t))
    forcing = beam.modal_force_factor * np.einsum("tkn,k->tn", shapes, LOADS)
    omega, z = beam.angular_frequencies, beam.damping_ratios
    residual = Vdd + 2 * z * omega * Vd + omega**2 * V - forcing
    assert np.abs(residual).max() < 1e-9 * np.abs(forcing).max()
    # free vibration after the last load leaves: damped decay or constant energy
    after = t > LAYOUT.exit_times(beam.span)[-1] + 0.01
    energy = 0.5 * (Vd[after] ** 2 + (omega * V[after]) ** 2).sum(axis=1)
    if zeta == 0:
        assert np.abs(energy / energy[0] - 1).max() < 1e-9
    else:
        assert energy[-1] < energy[0]


def test_slow_crossing_tends_to_the_static_influence_line_as_modes_grow():
    """Oracle: the quasi-static limit - at 0.5 m/s the moment converges to the textbook static
    moment influence line as modes are added (monotonically, within 2% at 27 modes), and the
    deflection to the static deflection within 0.2%."""
    layout = AxleLayout(0.5, (0.0,))
    t = np.linspace(0.0, 27.4 / 0.5, 500)
    errors = []
    for modes in (1, 3, 9, 27):
        beam = Beam(27.4, 2.6581e10, 6067.0, modes=modes, damping_ratio=0.05)
        m = closed_form.bending_moment(beam, layout, [1e5], t, [13.7],
                                       static_correction=False)[:, 0]
        exact = beam.static_moment(13.7, layout.axle_positions(t)[:, 0], 1e5)
        errors.append(np.abs(m - exact).max() / np.abs(exact).max())
    assert errors == sorted(errors, reverse=True)
    assert errors[-1] < 0.02
    beam = Beam(27.4, 2.6581e10, 6067.0, modes=9, damping_ratio=0.05)
    v = closed_form.deflection(beam, layout, [1e5], t, [6.85], static_correction=False)[:, 0]
    exact = beam.static_deflection(6.85, layout.axle_positions(t)[:, 0], 1e5)
    assert np.abs(v - exact).max() < 2e-3 * np.abs(exact).max()


@pytest.mark.parametrize("modes", [1, 3, 5])
def test_static_correction_makes_a_slow_crossing_exact_with_any_number_of_modes(modes):
    """Oracle: the static influence lines of a simply supported beam (moment a (L - a) / L at
    the load, P b x (L^2 - b^2 - x^2) / (6 L EI) for deflection): a crawling load has no
    dynamics, so the n-mode response plus the static correction of the other modes must equal
    them to the dynamic residue of the crawl (< 0.1% of peak), however few the modes; the
    n-mode series alone misses the quasi-static part of the modes left out."""
    beam = Beam(27.4, 2.6581e10, 6067.0, modes=modes, damping_ratio=0.05)
    layout = AxleLayout(0.05, (0.0,))
    t = np.linspace(10.0, 27.4 / 0.05 - 10.0, 60)
    a = layout.axle_positions(t)[:, 0]
    exact_m = np.stack([beam.static_moment(x, a, 50e3) for x in X], axis=1)
    exact_v = np.stack([beam.static_deflection(x, a, 50e3) for x in X], axis=1)
    m = closed_form.bending_moment(beam, layout, [50e3], t, X)
    v = closed_form.deflection(beam, layout, [50e3], t, X)
    assert np.abs(m - exact_m).max() < 1e-3 * np.abs(exact_m).max()
    assert np.abs(v - exact_v).max() < 1e-3 * np.abs(exact_v).max()
    truncated = closed_form.bending_moment(beam, layout, [50e3], t, X, static_correction=False)
    assert np.abs(truncated - exact_m).max() > 10 * np.abs(m - exact_m).max()


@pytest.mark.parametrize("count", [1, 2, 17, 4000])
def test_free_vibration_on_a_uniform_grid_equals_the_closed_form(count):
    """The angle-addition evaluation on a uniform grid equals the closed form at every
    sample (to the rounding of omega tau), starts from the unit states (V_j = 1 or V_j' = 1),
    and its acceleration is the equation of motion's."""
    interval = 1e-3
    tau = np.arange(count) * interval
    direct = closed_form.unit_free_vibrations(BEAM, tau)
    uniform = closed_form.uniform_unit_free_vibrations(BEAM, interval, count)
    for exact, fast in zip(direct, uniform, strict=True):
        np.testing.assert_allclose(fast, exact, rtol=0, atol=1e-12 * np.max(np.abs(exact)))
    n = BEAM.modes
    x, v, a = uniform
    np.testing.assert_allclose(x[0], np.r_[np.ones(n), np.zeros(n)], atol=1e-15)
    np.testing.assert_allclose(v[0], np.r_[np.zeros(n), np.ones(n)], atol=1e-15)
    omega, zeta = np.tile(BEAM.angular_frequencies, 2), np.tile(BEAM.damping_ratios, 2)
    np.testing.assert_allclose(a, -2 * zeta * omega * v - omega**2 * x, rtol=1e-12,
                               atol=1e-12 * np.max(np.abs(a)))
    only = closed_form.uniform_unit_free_vibrations(BEAM, interval, count, orders=(0,))
    assert only[1] is None and only[2] is None
    np.testing.assert_array_equal(only[0], x)
