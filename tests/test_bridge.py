import numpy as np
import pytest

from movingforce.errors import ScenarioError
from movingforce.model.bridge import Beam


def test_frequencies_follow_j_squared_and_closed_form():
    """Oracle: omega_j = (j pi / L)^2 sqrt(EI / mu), the simply supported beam (paper eq. 3)."""
    beam = Beam(27.4, 2.6581e10, 6067.0, modes=4)
    omega1 = (np.pi / 27.4) ** 2 * np.sqrt(2.6581e10 / 6067.0)
    assert beam.angular_frequencies == pytest.approx(omega1 * np.arange(1, 5) ** 2)
    assert beam.frequencies[0] == pytest.approx(omega1 / (2 * np.pi))


def test_viscous_coefficient_gives_one_ratio_per_mode():
    """Oracle: the paper's eq. 3 reading (NOTES.md): zeta_j = C / (2 mu omega_j), so
    zeta_1 = 9 zeta_3 for omega_j proportional to j^2."""
    beam = Beam(10.0, 1e9, 5000.0, modes=3, damping_coefficient=2000.0)
    expected = 2000.0 / (2 * 5000.0 * beam.angular_frequencies)
    assert beam.damping_ratios == pytest.approx(expected)
    assert beam.damping_ratios[0] == pytest.approx(9 * beam.damping_ratios[2])


def test_moment_matrix_is_sagging_positive_under_a_downward_load():
    """Oracle: the static influence line of a mid-span point load (x (L - a) / L at x = L/4,
    sagging positive), approached by the 9-mode series of the static modal response."""
    beam = Beam(20.0, 1e10, 5000.0, modes=9)
    # static modal response to P at mid-span: V_j = 2 P sin(j pi a / L) / (mu L omega_j^2)
    P, a = 1e5, 10.0
    V = beam.modal_force_factor * P * np.sin(beam.wavenumbers * a) / beam.angular_frequencies**2
    moment = beam.moment_matrix([5.0, 10.0]) @ V
    assert np.all(moment > 0)
    exact = beam.static_moment(np.array([5.0]), a, P)[0]
    assert moment[0] == pytest.approx(exact, rel=0.02)  # 9 modes truncate ~1%
    deflection = beam.displacement_matrix([10.0]) @ V
    assert deflection[0] == pytest.approx(P * 20.0**3 / (48 * 1e10), rel=1e-3)


def test_shapes_vanish_off_the_span():
    """Oracle: the definition - an axle off the span loads no mode (shapes and slopes zero)."""
    beam = Beam(10.0, 1e9, 1000.0, modes=3)
    assert np.all(beam.mode_shapes([-1.0, 10.5]) == 0)
    assert np.all(beam.mode_shape_slopes([-0.1, 11.0]) == 0)


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"span": 0.0}, "span"),
        ({"flexural_rigidity": -1.0}, "flexural_rigidity"),
        ({"mass_per_length": float("nan")}, "mass_per_length"),
        ({"modes": 0}, "modes"),
        ({"damping_ratio": 1.2}, "damping_ratio"),
        ({"damping_ratio": 0.01, "damping_coefficient": 10.0}, "not both"),
    ],
)
def test_invalid_beams_are_rejected(kwargs, key):
    """Oracle: the documented domain of each key - one ScenarioError naming it."""
    args = {"span": 10.0, "flexural_rigidity": 1e9, "mass_per_length": 1000.0, **kwargs}
    with pytest.raises(ScenarioError, match=key):
        Beam(**args)


def test_curvature_strain_and_rigidity_of_the_sine_modes():
    """Oracle: d^2/dx^2 sin(j pi x / L) = -(j pi / L)^2 sin(j pi x / L); strain = -d v'' (tension
    positive below the neutral axis under sagging); M = -EI v''; supports at 0 and L."""
    beam = Beam(12.0, 3e9, 2000.0, modes=4)
    k = np.pi * np.arange(1, 5) / 12.0
    x = np.array([-1.0, 0.0, 2.5, 6.0, 11.0, 12.0, 13.0])
    on = (x >= 0) & (x <= 12.0)
    curvature = beam.mode_shape_curvatures(x)
    assert curvature == pytest.approx(np.where(on[:, None], -k**2 * np.sin(k * x[:, None]), 0),
                                      abs=1e-15)
    strain = beam.strain_matrix(x, 0.4)
    assert strain == pytest.approx(-0.4 * curvature, abs=1e-15)
    assert strain[3, 0] > 0
    assert beam.strain_matrix([3.0, 6.0], [0.4, -0.2])[1] == pytest.approx(
        0.2 * beam.mode_shape_curvatures(6.0))
    assert beam.moment_matrix(x) == pytest.approx(-3e9 * curvature, rel=1e-12, abs=1e-6)
    assert beam.flexural_rigidity_at(x) == pytest.approx(np.where(on, 3e9, 0.0))
    assert beam.supports_positions == pytest.approx([0.0, 12.0])


def test_per_mode_and_rayleigh_damping_ratios():
    """Oracles: per-mode ratios are used as given; Rayleigh damping C = alpha M + beta K gives
    zeta_j = alpha / (2 omega_j) + beta omega_j / 2."""
    beam = Beam(10.0, 1e9, 5000.0, modes=3, damping_ratio=[0.01, 0.02, 0.05])
    assert tuple(beam.damping_ratios) == (0.01, 0.02, 0.05)
    assert beam.damping_ratio == (0.01, 0.02, 0.05)
    hash(beam)
    rayleigh = Beam(10.0, 1e9, 5000.0, modes=3, rayleigh_damping=(0.3, 2e-4))
    w = rayleigh.angular_frequencies
    assert rayleigh.damping_ratios == pytest.approx(0.3 / (2 * w) + 2e-4 * w / 2)


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"damping_ratio": (0.01, 0.02)}, r"bridge\.damping_ratio has 2 values"),
        ({"damping_ratio": (0.01, 0.02, 1.5)}, r"bridge\.damping_ratio\[2\]"),
        ({"rayleigh_damping": (0.1,)}, r"bridge\.rayleigh_damping must be two"),
        ({"rayleigh_damping": (0.1, -1.0)}, r"bridge\.rayleigh_damping must be two"),
        ({"rayleigh_damping": (0.0, 1.0)}, r"bridge\.rayleigh_damping makes mode 1"),
        ({"damping_coefficient": 1e8}, r"bridge\.damping_coefficient makes mode 1"),
        ({"damping_coefficient": 1.0, "rayleigh_damping": (0.1, 0.0)}, "not both"),
        ({"damping_ratio": 0.01, "damping_coefficient": 1.0, "rayleigh_damping": (0.1, 0.0)},
         "only one of"),
    ],
)
def test_invalid_damping_is_rejected_naming_the_key(kwargs, key):
    """Oracle: the input rules - one-line ScenarioError naming the damping key."""
    with pytest.raises(ScenarioError, match=key):
        Beam(10.0, 1e9, 1000.0, modes=3, **kwargs)


def test_every_bridge_model_declares_the_modal_model_protocol():
    """Oracle: model.bridge.ModalModel, the interface the simulator, the operator and the
    methods use - each model (and a subset of its modes) provides all of it."""
    from movingforce.model.bridge import ModalModel
    from movingforce.model.finite_elements import FiniteElementBeam
    from movingforce.model.modal_subset import ModalSubset

    beam = Beam(span=20.0, flexural_rigidity=1e10, mass_per_length=1e4, modes=3)
    fe = FiniteElementBeam(spans=(12.0, 8.0), flexural_rigidity=1e10, mass_per_length=1e4,
                           modes=3)
    for model in (beam, fe, ModalSubset(beam, (0, 2))):
        assert isinstance(model, ModalModel)
        assert model.mode_shapes(np.array([5.0, 10.0])).shape == (2, model.modes)
        assert model.angular_frequencies.shape == (model.modes,)


@pytest.mark.parametrize("speed, entry, offsets, leftward", [
    (0.4, 0.0, (0.0, 4.0), False), (23.3, 1.7, (0.0, 1.3, 5.0), False), (12.0, 0.3, (0.0,), True)])
def test_mode_shapes_along_a_uniform_path_are_the_sines(speed, entry, offsets, leftward):
    """Oracle: sin(j pi x / L) of every position, zero off the span - the angle-addition
    path equals the direct sines within the rounding of the angles (a few 1e-15), for axles
    entering, crossing and leaving, either way, on a grid whose length is no square."""
    beam = Beam(span=25.0, flexural_rigidity=1e9, mass_per_length=1e4, modes=5)
    t = np.arange(0.0, 10.0 + 1e-9, 1e-3)  # 10001 samples
    x = speed * (t[:, None] - entry) - np.asarray(offsets)
    if leftward:
        x = beam.span - x
    direct = np.sin(np.arange(1, 6) * np.pi * x[..., None] / beam.span)
    on = (x >= 0) & (x <= beam.span)
    direct = np.where(on[..., None], direct, 0.0)
    along = beam.mode_shapes_along(x)
    assert along.shape == x.shape + (5,)
    assert on.any() and (~on).any()
    assert np.abs(along - direct).max() < 1e-13
    assert np.all(along[~on] == 0.0)


def test_mode_shapes_along_are_exactly_zero_on_the_supports():
    """Oracle: sin(j pi 0) = sin(j pi) = 0 - an axle exactly on a support (20 m/s, 1 kHz: the
    second axle 4 m behind reaches the left support at a sample) has no modal input at all,
    so its step is singular (the direct sine of 0 is exact; the angle sums' 1e-15 there made
    the interpretive method's raw force at that step 8e17 N on a 10 m span)."""
    beam = Beam(span=10.0, flexural_rigidity=1e9, mass_per_length=1e4, modes=3)
    t = np.arange(0.0, 1.0 + 1e-9, 1e-3)
    x = 20.0 * t[:, None] - np.array([0.0, 4.0])
    along = beam.mode_shapes_along(x)
    at_support = np.isclose(x, 0.0, atol=1e-12) | np.isclose(x, beam.span, atol=1e-12)
    assert at_support[:, 1].sum() >= 1
    exact = (x == 0.0) | (x == beam.span)
    assert exact.any() and np.all(along[exact] == 0.0)
