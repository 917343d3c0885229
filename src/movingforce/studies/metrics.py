"""Scores of identified forces against the truth (paper eq. 24 and friends)."""

from __future__ import annotations

import numpy as np


def well_posed_mask(on_span: np.ndarray, margin: float = 0.05) -> np.ndarray:
    """Samples at which every axle on the span is at least ``margin`` x span from both supports.

    At constant speed the position of an axle along the span is proportional to the time it has
    spent on it, so the mask follows from the on-span mask (N x k) alone: an axle is well placed
    when it has covered between ``margin`` and ``1 - margin`` of its time on the span.
    Samples with no axle on the span are not well-posed.
    """
    on_span = np.asarray(on_span, dtype=bool)
    index = np.arange(on_span.shape[0])[:, None]
    placed = np.ones(on_span.shape, dtype=bool)
    for axle in range(on_span.shape[1]):
        rows = np.flatnonzero(on_span[:, axle])
        if rows.size == 0:
            continue
        first, last = rows[0], rows[-1]
        fraction = (index[:, 0] - first) / max(last - first, 1)
        placed[:, axle] = (fraction >= margin) & (fraction <= 1 - margin)
    return on_span.any(axis=1) & np.all(~on_span | placed, axis=1)


def identification_error(forces, truth, mask=None) -> np.ndarray:
    """Eq. 24 per axle, percent: sum |F - F_true| / sum |F_true| over the compared samples.

    Samples are compared where the truth is defined (the axle is on the span), the identified
    value is finite and ``mask`` (optional, N) is True.
    """
    forces, truth = np.atleast_2d(forces), np.atleast_2d(truth)
    valid = _valid(forces, truth, mask)
    difference = np.where(valid, np.abs(forces - truth), 0.0).sum(axis=0)
    scale = np.where(valid, np.abs(truth), 0.0).sum(axis=0)
    return 100.0 * difference / np.where(scale > 0, scale, np.nan)


def dynamic_error(forces, truth, mask=None) -> np.ndarray:
    """Eq. 24 applied to the dynamic parts (each series minus its own mean), percent.

    A constant answer scores 100%; it measures how much of the force's variation is recovered.
    A constant truth (constant axle loads) has no variation to recover: NaN.
    """
    forces, truth = np.atleast_2d(forces), np.atleast_2d(truth)
    valid = _valid(forces, truth, mask)
    errors = np.full(forces.shape[1], np.nan)
    for axle in range(forces.shape[1]):
        rows = valid[:, axle]
        if rows.sum() < 2:
            continue
        f = forces[rows, axle] - forces[rows, axle].mean()
        t = truth[rows, axle] - truth[rows, axle].mean()
        spread = np.abs(t).sum()
        if spread > 0:
            errors[axle] = 100.0 * np.abs(f - t).sum() / spread
    return errors


def rms_error(forces, truth, mask=None) -> np.ndarray:
    """Root-mean-square difference per axle, N."""
    forces, truth = np.atleast_2d(forces), np.atleast_2d(truth)
    valid = _valid(forces, truth, mask)
    squares = np.where(valid, (forces - truth) ** 2, 0.0).sum(axis=0)
    return np.sqrt(squares / np.maximum(valid.sum(axis=0), 1))


def coverage(forces, truth, mask=None) -> np.ndarray:
    """Fraction of the samples with a true force that also have an identified one."""
    forces, truth = np.atleast_2d(forces), np.atleast_2d(truth)
    defined = np.isfinite(truth) if mask is None else np.isfinite(truth) & np.asarray(mask)[:, None]
    return _valid(forces, truth, mask).sum(axis=0) / np.maximum(defined.sum(axis=0), 1)


def _valid(forces, truth, mask):
    if forces.shape != truth.shape:
        raise ValueError(f"forces {forces.shape} and truth {truth.shape} differ in shape")
    valid = np.isfinite(forces) & np.isfinite(truth)
    if mask is not None:
        valid &= np.asarray(mask, dtype=bool)[:, None]
    return valid


def score_forces(forces, truth, margin: float = 0.05) -> dict:
    """Every score of identified forces against true ones (both (N, k), N; NaN: no value).

    The well-posed part is where every axle is on the span at least ``margin`` x span from
    both supports (judged from where the truth is defined). Records of unequal length are
    scored over their common samples. Returns lists per axle, in percent (coverage: share).
    """
    forces = np.asarray(forces, dtype=float)
    truth = np.asarray(truth, dtype=float)
    n = min(len(forces), len(truth))
    forces, truth = forces[:n], truth[:n]
    mask = well_posed_mask(np.isfinite(truth), margin)
    return {
        "error_percent": identification_error(forces, truth).tolist(),
        "well_posed_error_percent": identification_error(forces, truth, mask).tolist(),
        "dynamic_error_percent": dynamic_error(forces, truth, mask).tolist(),
        "coverage": coverage(forces, truth).tolist(),
        "margin": margin,
    }
