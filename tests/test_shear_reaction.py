"""Shear-force and support-reaction gauges: closed forms, static correction, equilibrium."""

import numpy as np
import pytest

from movingforce.errors import ScenarioError
from movingforce.model import closed_form
from movingforce.model.bridge import Beam
from movingforce.model.finite_elements import FiniteElementBeam
from movingforce.model.static_correction import residual_static_influence
from movingforce.model.vehicles import AxleLayout

L = 20.0
EI, MU = 2.0e10, 8000.0
LOADS = np.array([60e3, 100e3])
LOAD_POSITIONS = np.array([1.3, 7.9, 12.0, 18.6])


def modal_static(bridge, a):
    """Quasi-static modal coordinates (k, n) of a unit force at each position a."""
    return bridge.modal_force_factor * bridge.mode_shapes(a) / bridge.angular_frequencies**2


def simple_shear(x, a):
    """Static shear of a simple span written out: (L - a) / L left of the load, -a / L right."""
    return np.where(x <= a, (L - a) / L, -a / L)


@pytest.mark.parametrize("bridge", [Beam(L, EI, MU, modes=4),
                                    FiniteElementBeam((L,), EI, MU, modes=4)])
def test_static_shear_and_reactions_are_the_simple_span_influence_lines(bridge):
    """Oracle: statics of a simple span, R_left = (L - a) / L, R_right = a / L, V a step of
    -1 at the load; the finite-element line is exact between nodes too."""
    for x in (2.0, 9.37, 17.5):
        assert bridge.static_shear(x, LOAD_POSITIONS) == pytest.approx(
            simple_shear(x, LOAD_POSITIONS), abs=1e-9)
    assert bridge.static_reaction(0.0, LOAD_POSITIONS) == pytest.approx(
        (L - LOAD_POSITIONS) / L, abs=1e-9)
    assert bridge.static_reaction(L, LOAD_POSITIONS) == pytest.approx(LOAD_POSITIONS / L,
                                                                       abs=1e-9)


@pytest.mark.parametrize("modes", [2, 5, 9])
def test_static_correction_makes_static_shear_and_reactions_exact_at_any_mode_count(modes):
    """Oracle: the closed-form influence lines; the n-mode part alone misses the slowly
    converging rest (terms 2 / (j pi) cos sin), which the correction supplies."""
    beam = Beam(L, EI, MU, modes=modes)
    quantities, positions = ["shear_force", "reaction", "reaction"], [5.0, 0.0, L]
    rows = beam.sensor_matrices(quantities, positions)[0]
    modal = modal_static(beam, LOAD_POSITIONS) @ rows.T  # (k, l)
    corrected = modal + residual_static_influence(beam, quantities, positions,
                                                  LOAD_POSITIONS).T
    exact = np.stack((simple_shear(5.0, LOAD_POSITIONS), (L - LOAD_POSITIONS) / L,
                      LOAD_POSITIONS / L), axis=1)
    assert corrected == pytest.approx(exact, abs=1e-12)
    assert np.abs(modal - exact).max() > 0.01  # the truncation the correction removes


def test_modal_series_of_a_reaction_converges_slowly_and_the_correction_fixes_it():
    """Oracle: R_left = (L - a) / L; the error of the bare n-mode series falls like 1/n
    (shear terms decay as 1/j), while with the correction every n is exact."""
    a = np.array([3.1])
    errors = []
    for n in (10, 40, 160):
        beam = Beam(L, EI, MU, modes=n)
        errors.append(abs((modal_static(beam, a) @ beam.reaction_matrix([0.0])[0])[0]
                          - (L - a[0]) / L))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.3 * errors[0] and errors[2] > 1e-4  # slow: algebraic, not spectral


def test_dynamic_reactions_balance_the_loads_less_inertia_and_damping():
    """Oracle: vertical equilibrium of the deck, R_left + R_right = sum of loads on the span
    - int mu (v'' + modal damping) dx, with int_0^L sin(j pi x / L) dx = 2 L / (j pi) for odd
    j. Exact for any n with the static correction (the mode-acceleration method)."""
    beam = Beam(L, EI, MU, modes=5, damping_ratio=0.03)
    layout = AxleLayout(18.0, (0.0, 4.0))
    t = np.linspace(0.0, 2.5, 500)
    V, Vd, Vdd = closed_form.modal_response(beam, layout, LOADS, t)
    reactions = closed_form.support_reaction(beam, layout, LOADS, t)
    j = beam.mode_numbers
    integral = np.where(j % 2 == 1, 2 * L / (j * np.pi), 0.0)
    inertia = MU * (Vdd + 2 * beam.damping_ratios * beam.angular_frequencies * Vd) @ integral
    on_span = beam.on_span(layout.axle_positions(t)) @ LOADS
    balance = reactions.sum(axis=1) + inertia - on_span
    assert np.abs(balance).max() < 1e-6 * LOADS.sum()
    assert np.abs(inertia).max() > 1e-3 * LOADS.sum()  # the dynamics are really there


def test_slow_crossing_shear_follows_the_static_influence_line():
    """Oracle: a crawling load (0.2 m/s) reads the static shear, a step of -P as it passes."""
    beam = Beam(L, EI, MU, modes=3, damping_ratio=0.05)
    layout = AxleLayout(0.2, (0.0,))
    t = np.linspace(5.0, 95.0, 301)
    shear = closed_form.shear_force(beam, layout, [1e5], t, [6.0])[:, 0]
    a = layout.axle_positions(t)[:, 0]
    assert shear == pytest.approx(1e5 * simple_shear(6.0, a), abs=2e2)


def test_finite_element_shear_and_reaction_rows_match_the_sine_beam():
    """Oracle: a uniform simple span of Hermite elements has the sine modes; its third
    derivatives (from the corrected element curvature) converge to -(j pi / L)^3 cos."""
    beam, fe = Beam(L, EI, MU, modes=4), FiniteElementBeam((L,), EI, MU, modes=4)
    for rows in (lambda b: b.shear_matrix([2.0, 9.5]), lambda b: b.reaction_matrix([0.0, L])):
        exact = rows(beam)
        assert rows(fe) == pytest.approx(exact, rel=1e-3, abs=1e-5 * np.abs(exact).max())


def test_continuous_beam_reactions_are_in_equilibrium():
    """Oracle: statics of any beam, sum R = P and sum R s = P a (moments about the left end);
    the interior support of two spans carries more than either simple-span share."""
    fe = FiniteElementBeam((12.0, 15.0), EI, MU, modes=3)
    supports = fe.supports_positions
    reactions = np.array([fe.static_reaction(s, LOAD_POSITIONS) for s in supports])
    assert reactions.sum(axis=0) == pytest.approx(1.0, abs=1e-9)
    assert supports @ reactions == pytest.approx(LOAD_POSITIONS, abs=1e-9)
    assert reactions[1, 1] > (12.0 - 7.9) / 12.0 + 1e-3


def test_reaction_gauge_must_sit_on_a_support():
    from movingforce.scenario import scenario_from_dict

    def scenario(position):
        return scenario_from_dict({
            "bridge": {"span": L, "flexural_rigidity": EI, "mass_per_length": MU, "modes": 3},
            "sensors": {"quantities": ["reaction", "shear_force"], "positions": [position, 3.0]},
            "vehicle": {"speed": 15.0, "axle_offsets": [0.0, 4.0]},
            "record": {"sampling_rate": 100.0}})

    assert scenario(0.0).sensors.quantities == ("reaction", "shear_force")
    assert scenario(L).sensors.positions[0] == L
    with pytest.raises(ScenarioError, match=r"sensors.positions\[0\].*not a support"):
        scenario(3.0)


def test_static_corrections_kept_by_position_are_those_computed_afresh():
    """Oracle: the correction at a load position is a function of that position alone - the
    kept values of a window's positions serve a subset of them (another rate, a cut), and
    new positions, other gauges or another bridge are computed, never taken for kept ones."""
    from movingforce.model import static_correction

    bridge = Beam(L, EI, MU, modes=3)
    quantities = ("bending_moment", "shear_force", "displacement", "reaction")
    positions = np.array([5.0, 9.0, 11.0, 0.0])
    x = np.linspace(-3.0, 30.0, 1201)[:, None] - np.array([0.0, 4.3, 5.6])
    static_correction._kept.clear()
    first = residual_static_influence(bridge, quantities, positions, x)
    subset = residual_static_influence(bridge, quantities, positions, x[100:900:4])
    moved = residual_static_influence(bridge, quantities, positions, x[::3] + 0.01)
    others = residual_static_influence(bridge, quantities[:2], positions[:2], x[::5])
    stiffer = Beam(L, 2 * EI, MU, modes=3)
    other_bridge = residual_static_influence(stiffer, quantities, positions, x[::2])
    static_correction._kept.clear()
    for kept, arguments in ((subset, (bridge, quantities, positions, x[100:900:4])),
                            (moved, (bridge, quantities, positions, x[::3] + 0.01)),
                            (others, (bridge, quantities[:2], positions[:2], x[::5])),
                            (other_bridge, (stiffer, quantities, positions, x[::2]))):
        static_correction._kept.clear()
        np.testing.assert_array_equal(kept, residual_static_influence(*arguments))
    np.testing.assert_array_equal(subset, first[100:900:4])
    off = (x < 0.0) | (x > L)  # (N, k): no correction off the span
    assert np.all(np.swapaxes(first, 1, 2)[off] == 0.0) and np.any(first != 0.0)
