"""Tall least squares through normal matrices assembled block by block
(model/least_squares.py) against the formed design and numpy's lstsq."""

import numpy as np
import pytest

from movingforce.model.least_squares import (
    ColumnBlocks,
    SeparableBlock,
    blocked_least_squares,
    channel_moments,
    tall_least_squares,
)


def _blocks(seed: int, samples: int = 300, channels: int = 4):
    rng = np.random.default_rng(seed)
    dense = rng.normal(size=(samples * channels, 3))
    separable = SeparableBlock([rng.normal(size=(samples, 5)) for _ in range(2)],
                               [rng.normal(size=(channels, 5)) for _ in range(2)])
    return ColumnBlocks([dense, separable]), rng


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_blocks_multiply_as_the_design_they_stand_for(seed):
    design, rng = _blocks(seed)
    formed = design.formed()
    x, r = rng.normal(size=design.columns), rng.normal(size=formed.shape[0])
    np.testing.assert_allclose(design.gram(), formed.T @ formed, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(design.apply(x), formed @ x, rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(design.apply_transpose(r), formed.T @ r, rtol=1e-12,
                               atol=1e-10)
    separable = design.blocks[1]
    history = rng.normal(size=(300, 2))
    per_channel = formed[:, 3:].reshape(300, 4, 5)
    np.testing.assert_allclose(separable.time_products(history),
                               np.einsum("tq,tcm->qcm", history, per_channel), atol=1e-10)
    rows = slice(20, 120)
    np.testing.assert_allclose(separable.rows(rows).formed(),
                               per_channel[rows].reshape(-1, 5), atol=1e-14)
    weight = rng.uniform(0.5, 2.0, size=4)
    np.testing.assert_allclose(separable.weighted(weight).formed(),
                               (per_channel * weight[None, :, None]).reshape(-1, 5), atol=1e-13)


@pytest.mark.parametrize("seed", [0, 1])
def test_blocked_solution_is_the_least_squares_one(seed):
    """Exact data are recovered; noisy data give lstsq's solution, well and (after
    refinement) poorly conditioned columns alike."""
    design, rng = _blocks(seed)
    formed = design.formed()
    truth = rng.normal(size=design.columns)
    solution, condition, norms = blocked_least_squares(design, formed @ truth)
    np.testing.assert_allclose(solution, truth, rtol=1e-10)
    np.testing.assert_allclose(norms, np.linalg.norm(formed, axis=0), rtol=1e-12)
    noisy = formed @ truth + rng.normal(size=formed.shape[0])
    reference = np.linalg.lstsq(formed, noisy, rcond=None)[0]
    np.testing.assert_allclose(blocked_least_squares(design, noisy)[0], reference, rtol=1e-10)
    # two nearly dependent columns (condition ~ 1e3): refined to lstsq's accuracy
    close = formed.copy()
    close[:, 1] = close[:, 0] + 1e-3 * close[:, 1]
    solution, condition = tall_least_squares(close, noisy)
    assert 100 < condition < 1e4
    np.testing.assert_allclose(solution, np.linalg.lstsq(close, noisy, rcond=None)[0],
                               rtol=1e-9)


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("with_free", [True, False])
def test_channel_moments_are_each_channels_formed_products(seed, with_free):
    """Every channel's normal matrix, right side and energy equal those of its design formed
    [units | free | shared], and the residual norm from them that of the residual itself."""
    rng = np.random.default_rng(seed)
    samples, channels, axles = 200, 3, 2
    units = rng.normal(size=(samples, channels, axles))
    free = (SeparableBlock([rng.normal(size=(samples, 4)) for _ in range(2)],
                           [rng.normal(size=(channels, 4)) for _ in range(2)])
            if with_free else None)
    shared = rng.normal(size=(samples, 2))
    target = rng.normal(size=(samples, channels))
    gram, right, energy = channel_moments(units, free, shared, target)
    per_channel = None if free is None else free.formed().reshape(samples, channels, -1)
    for c in range(channels):
        parts = [units[:, c]] + ([] if free is None else [per_channel[:, c]]) + [shared]
        design = np.concatenate(parts, axis=1)
        np.testing.assert_allclose(gram[c], design.T @ design, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(right[c], design.T @ target[:, c], rtol=1e-12, atol=1e-10)
        assert energy[c] == pytest.approx(target[:, c] @ target[:, c], rel=1e-13)
        x = rng.normal(size=design.shape[1])
        residual = target[:, c] - design @ x
        assert energy[c] - 2 * x @ right[c] + x @ gram[c] @ x == pytest.approx(
            residual @ residual, rel=1e-11)
