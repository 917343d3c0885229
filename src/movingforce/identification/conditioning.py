"""How well each step of a crossing determines the axle forces (the load matrix of eq. 4).

The condition number reported for a step is ``sigma_ref / sigma_min(B(t))``, with B(t) the
matrix of eq. 4 (modal input per unit axle force, n x k) and sigma_ref the largest norm a single
axle's column can have (an axle at its best place). It is large both when an axle is near a
support (its column is small, the paper's spikes) and when axles are too close to be told apart
(columns nearly parallel); the usual ratio sigma_max / sigma_min misses the first case for a
single axle.
"""

from __future__ import annotations

import threading

import numpy as np

#: Steps whose load matrix has a condition number above this are left empty (NaN) by the
#: interpretive method by default, and never enter an equivalent static weight.
DEFAULT_CONDITION_LIMIT = 20.0


def reference_column_norm(beam) -> float:
    """Largest norm of the modal input per unit force, ``modal_force_factor * phi(x)``, over x;
    kept for the last few bridges (every window's weights and conditioning ask it)."""
    key = id(beam)  # by identity: the entry holds the bridge, so its id is not reused meanwhile
    with _norms_lock:
        entry = _norms.get(key)
    if entry is not None and entry[0] is beam:
        return entry[1]
    x = np.linspace(0.0, beam.span, 2001)
    # a deck: over its girder lines, whatever lane a vehicle drives (model.deck.DeckView)
    shapes = getattr(beam, "reference_shapes", beam.mode_shapes)(x)
    norm = float(beam.modal_force_factor * np.linalg.norm(shapes, axis=1).max())
    with _norms_lock:
        _norms[key] = (beam, norm)
        while len(_norms) > NORMS_KEPT:
            _norms.pop(next(iter(_norms)))
    return norm


#: Bridges whose reference column norm is kept (reference_column_norm).
NORMS_KEPT = 4
_norms: dict = {}
_norms_lock = threading.Lock()  # a Dask worker may identify in several threads


def step_condition_numbers(operator) -> np.ndarray:
    """(N,) condition number of every step's load matrix (NaN: no axle on the span; inf: more
    axles on it than modes, so the load matrix is singular)."""
    from ..model.numerics import moving_least_squares
    on_span = operator.on_span
    modes = operator.beam.modes
    # a step with more axles on the span than modes needs no eigenvalues to be singular (the
    # least squares would find its smallest one at rounding level, below its 1e-13 of the
    # largest): only the other steps go to the per-step solve
    singular = np.count_nonzero(on_span, axis=1) > modes
    condition = np.full(on_span.shape[0], np.inf)
    rest = np.flatnonzero(~singular)
    if rest.size:
        _, condition[rest], _ = moving_least_squares(
            np.ascontiguousarray(np.swapaxes(operator.influence[rest], 1, 2)),
            np.zeros((rest.size, modes)), np.ascontiguousarray(on_span[rest]),
            reference_column_norm(operator.beam), np.inf)
    return condition
