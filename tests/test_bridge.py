import numpy as np
import pytest

from movingforce.bridge import Beam
from movingforce.errors import ScenarioError


def test_frequencies_follow_j_squared_and_closed_form():
    beam = Beam(27.4, 2.6581e10, 6067.0, modes=4)
    omega1 = (np.pi / 27.4) ** 2 * np.sqrt(2.6581e10 / 6067.0)
    assert beam.angular_frequencies == pytest.approx(omega1 * np.arange(1, 5) ** 2)
    assert beam.frequencies[0] == pytest.approx(omega1 / (2 * np.pi))


def test_viscous_coefficient_gives_one_ratio_per_mode():
    beam = Beam(10.0, 1e9, 5000.0, modes=3, damping_coefficient=2000.0)
    expected = 2000.0 / (2 * 5000.0 * beam.angular_frequencies)
    assert beam.damping_ratios == pytest.approx(expected)
    assert beam.damping_ratios[0] == pytest.approx(9 * beam.damping_ratios[2])


def test_moment_matrix_is_sagging_positive_under_a_downward_load():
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
    args = {"span": 10.0, "flexural_rigidity": 1e9, "mass_per_length": 1000.0, **kwargs}
    with pytest.raises(ScenarioError, match=key):
        Beam(**args)
