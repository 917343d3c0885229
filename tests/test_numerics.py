import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from movingforce.numerics import affine_recurrence


@settings(max_examples=40, deadline=None)
@given(steps=st.integers(0, 300), size=st.integers(1, 6), seed=st.integers(0, 2**31))
def test_blocked_recurrence_equals_the_plain_loop(steps, size, seed):
    rng = np.random.default_rng(seed)
    # contractive maps, as a stable time-stepping scheme gives
    A = rng.standard_normal((steps, size, size)) / (2 * np.sqrt(size))
    b = rng.standard_normal((steps, size))
    z0 = rng.standard_normal(size)
    expected = np.empty((steps, size))
    z = z0
    for k in range(steps):
        z = A[k] @ z + b[k]
        expected[k] = z
    assert np.allclose(affine_recurrence(A, b, z0), expected, rtol=1e-10, atol=1e-12)
