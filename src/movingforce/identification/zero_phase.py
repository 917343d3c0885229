"""The zero-phase low-pass's compiled passes (identification.filtering): second-order sections
run forward and backward over the odd extension of many columns at once, as
``scipy.signal.sosfiltfilt`` runs them (the same arithmetic in the same order: equal results,
bit for bit), with the columns of one sample side by side in the inner loop - independent
recursions the processor overlaps - and no copies of the columns but the extended one.

Imported only when a record is filtered (numba's import is not paid by every command).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _sections(sos, x, state, backward):
    """``x`` (M, m) filtered in place along axis 0 by the sections ``sos`` (s, 6), from the
    states ``state`` (m, s, 2) (updated), time reversed when ``backward``: direct form II
    transposed per section, as scipy's ``sosfilt``."""
    samples, columns = x.shape
    sections = sos.shape[0]
    for step in range(samples):
        n = samples - 1 - step if backward else step
        for i in range(columns):
            x_cur = x[n, i]
            for s in range(sections):
                x_new = sos[s, 0] * x_cur + state[i, s, 0]
                state[i, s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + state[i, s, 1]
                state[i, s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
                x_cur = x_new
            x[n, i] = x_cur


def zero_phase(sos: np.ndarray, steady: np.ndarray, values: np.ndarray,
               padlen: int) -> np.ndarray:
    """``scipy.signal.sosfiltfilt(sos, values, axis=0, padlen=padlen)`` (odd extension of
    ``padlen`` samples at each end, each pass started from the sections' steady state
    ``steady`` = ``scipy.signal.sosfilt_zi(sos)`` (s, 2) times its first sample) for
    ``values`` (N, ...) with N > padlen > 0; same shape."""
    x = np.asarray(values, dtype=float)
    shape = x.shape
    x = x.reshape(shape[0], -1)
    extended = np.concatenate([2 * x[:1] - x[padlen:0:-1], x,
                               2 * x[-1:] - x[-2:-(padlen + 2):-1]])
    sos = np.ascontiguousarray(sos, dtype=float)
    state = steady[None, :, :] * extended[0][:, None, None]
    _sections(sos, extended, state, False)
    state = steady[None, :, :] * extended[-1][:, None, None]
    _sections(sos, extended, state, True)
    return extended[padlen:-padlen].reshape(shape)
