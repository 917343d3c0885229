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
    """(N,) condition number of every step's load matrix (NaN: no axle on the span)."""
    from ..model.numerics import moving_least_squares
    on_span = operator.on_span
    _, condition, _ = moving_least_squares(
        np.ascontiguousarray(np.swapaxes(operator.influence, 1, 2)),
        np.zeros((on_span.shape[0], operator.beam.modes)), on_span,
        reference_column_norm(operator.beam), np.inf)
    return condition
