import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from movingforce.bridge import Beam
from movingforce.numerics import newmark_sweep


def textbook_newmark(mass, C, K, F, h, beta, gamma, q, v, a):
    """Newmark-beta with full matrices and numpy.linalg.solve, one step at a time."""
    out = []
    for n in range(F.shape[0]):
        q_pred = q + h * v + (0.5 - beta) * h * h * a
        v_pred = v + (1 - gamma) * h * a
        a = np.linalg.solve(np.diag(mass) + gamma * h * C[n] + beta * h * h * K[n],
                            F[n] - C[n] @ v_pred - K[n] @ q_pred)
        q, v = q_pred + beta * h * h * a, v_pred + gamma * h * a
        out.append((q, v, a))
    return [np.array([o[i] for o in out]).reshape(F.shape) for i in range(3)]


@settings(max_examples=30, deadline=None)
@given(steps=st.integers(1, 60), dofs=st.integers(1, 6), axles=st.integers(0, 3),
       seed=st.integers(0, 2**31))
def test_compiled_sweep_equals_the_textbook_scheme(steps, dofs, axles, seed):
    rng = np.random.default_rng(seed)
    mass = rng.uniform(1, 3, dofs)
    c0, k0 = rng.uniform(0, 1, dofs), rng.uniform(1, 10, dofs)
    g, f, h = (rng.standard_normal((steps, axles, dofs)) for _ in range(3))
    f[:, :, rng.integers(0, dofs)] = 0.0  # rows the axles do not touch
    kv, cv = rng.uniform(0.5, 2, axles), rng.uniform(0, 0.5, axles)
    load = rng.standard_normal((steps, dofs))
    C = np.diag(c0) - np.einsum("k,tki,tkj->tij", cv, f, g)
    K = np.diag(k0) - np.einsum("k,tki,tkj->tij", kv, f, g) + np.einsum("k,tki,tkj->tij",
                                                                         cv, f, h)
    start = [rng.standard_normal(dofs) for _ in range(3)]
    expected = textbook_newmark(mass, C, K, load, 0.01, 0.25, 0.5, *start)
    result = newmark_sweep(mass, c0, k0, g, f, h, kv, cv, load, 0.01, 0.25, 0.5,
                           *[s.copy() for s in start])
    for got, want in zip(result, expected, strict=True):
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9)


@given(modes=st.integers(1, 40), span=st.floats(1.0, 200.0))
def test_mode_shape_recurrence_equals_direct_sines(modes, span):
    beam = Beam(span, 1e9, 1000.0, modes=modes)
    x = np.linspace(-0.1 * span, 1.1 * span, 301)
    direct = np.sin(x[:, None] * beam.wavenumbers) * ((x >= 0) & (x <= span))[:, None]
    assert np.abs(beam.mode_shapes(x) - direct).max() < 1e-12
