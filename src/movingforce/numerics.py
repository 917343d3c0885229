"""Numerical kernels shared by the simulator and the identification methods."""

from __future__ import annotations

import numpy as np


def affine_recurrence(A: np.ndarray, b: np.ndarray, z0: np.ndarray) -> np.ndarray:
    """States of the recurrence ``z[k+1] = A[k] @ z[k] + b[k]`` for k = 0..N-1.

    A time-stepping scheme of a linear time-varying system is such a recurrence. It is solved in
    blocks of about sqrt(N) steps: the composite map of every block prefix is built for all
    blocks at once, then block start states are chained, so only about 2 sqrt(N) vectorised
    numpy operations run in Python instead of N.

    Parameters
    ----------
    A : (N, m, m) array
    b : (N, m) array
    z0 : (m,) array, the state before the first step.

    Returns
    -------
    (N, m) array: ``z[1], ..., z[N]``.
    """
    steps, m = b.shape
    if steps == 0:
        return np.empty((0, m))
    block = int(np.ceil(np.sqrt(steps)))
    blocks = -(-steps // block)
    pad = blocks * block - steps
    if pad:
        A = np.concatenate([A, np.broadcast_to(np.eye(m), (pad, m, m))])
        b = np.concatenate([b, np.zeros((pad, m))])
    A = A.reshape(blocks, block, m, m)
    b = b.reshape(blocks, block, m)
    prefix_map = np.empty_like(A)
    prefix_shift = np.empty_like(b)
    prefix_map[:, 0] = A[:, 0]
    prefix_shift[:, 0] = b[:, 0]
    for j in range(1, block):
        prefix_map[:, j] = A[:, j] @ prefix_map[:, j - 1]
        prefix_shift[:, j] = np.einsum("bij,bj->bi", A[:, j], prefix_shift[:, j - 1]) + b[:, j]
    starts = np.empty((blocks, m))
    starts[0] = z0
    for i in range(blocks - 1):
        starts[i + 1] = prefix_map[i, -1] @ starts[i] + prefix_shift[i, -1]
    states = np.einsum("bjkl,bl->bjk", prefix_map, starts) + prefix_shift
    return states.reshape(blocks * block, m)[:steps]
