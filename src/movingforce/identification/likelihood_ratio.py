"""Likelihood tests of parameters held at given values: is the record's maximum far above them?

Shared by the kinematics check (identification.kinematics) and the smoother's held noise levels
(identification.methods.smoother): a value is rejected where the log-likelihood gain of the best
value over it exceeds half the chi-square upper ``FALSE_ALARM`` quantile.
"""

from __future__ import annotations

import numpy as np

#: Probability that a check rejects values that are right (each test on its own).
FALSE_ALARM = 1e-3


def rejection_level(count: int) -> float:
    """The chi-square (``count`` degrees of freedom) upper ``FALSE_ALARM`` quantile, in
    log-likelihood (half the chi-square): the gain beyond which the record rejects ``count``
    parameters held at their given values."""
    from scipy.special import gammainccinv
    return float(gammainccinv(count / 2.0, FALSE_ALARM))


def quadratic_gain(loglik, centre, step: float, flat: float, low=None, high=None):
    """The log-likelihood gain of the maximum over ``centre``, from a quadratic model.

    The model is the second-order Taylor expansion at ``centre`` (p,) from central
    differences of ``loglik`` at ``step`` along every axis and one forward probe per pair of
    axes: the gain of its Newton step, ``g^T (-H)^-1 g / 2`` - the score test's statistic in
    log-likelihood units. An axis along which neither probe moves the log-likelihood by
    ``flat`` is one the record does not tell (a level below what the noise hides): it is left
    out. A centre on a bound of [low, high] is probed inwards only: the axis is left out where
    that lowers the log-likelihood (the maximum is on the bound) and the gain is infinite
    where it raises it by ``flat``. Where the model is not concave the maximum is not near
    and the gain is infinite.

    Returns the gain, the axes in the model (p,) bool and the probes as (log-likelihood,
    point) pairs, the centre first.
    """
    centre = np.asarray(centre, dtype=float)
    p = centre.size
    low = np.broadcast_to(-np.inf if low is None else np.asarray(low, dtype=float), p)
    high = np.broadcast_to(np.inf if high is None else np.asarray(high, dtype=float), p)
    f0 = float(loglik(centre))
    probes = [(f0, centre)]
    axes = np.eye(p) * step
    plus, minus = np.full(p, f0), np.full(p, f0)
    told = np.zeros(p, dtype=bool)
    gain = 0.0
    for i in range(p):
        up, down = centre[i] + step <= high[i], centre[i] - step >= low[i]
        if up:
            plus[i] = loglik(centre + axes[i])
            probes.append((float(plus[i]), centre + axes[i]))
        if down:
            minus[i] = loglik(centre - axes[i])
            probes.append((float(minus[i]), centre - axes[i]))
        inward = plus[i] if up else minus[i]
        if not np.isfinite(plus[i]) or not np.isfinite(minus[i]):
            gain = np.inf
        elif up and down:
            told[i] = max(abs(plus[i] - f0), abs(minus[i] - f0)) >= flat
        elif inward - f0 >= flat:  # on a bound, and the record wants the level inside
            gain = np.inf
    index = np.flatnonzero(told)
    if index.size == 0 or not np.isfinite(gain):
        return gain, told, probes
    gradient = (plus - minus)[index] / (2 * step)
    hessian = np.diag((plus - 2 * f0 + minus)[index] / step**2)
    for a, i in enumerate(index):
        for b in range(a + 1, index.size):
            j = index[b]
            point = centre + axes[i] + axes[j]
            value = float(loglik(point))
            probes.append((value, point))
            hessian[a, b] = hessian[b, a] = (value - plus[i] - plus[j] + f0) / step**2
    if not np.all(np.isfinite(hessian)):
        return np.inf, told, probes
    try:
        factor = np.linalg.cholesky(-hessian)
    except np.linalg.LinAlgError:
        return np.inf, told, probes
    scaled = np.linalg.solve(factor, gradient)
    return 0.5 * float(scaled @ scaled), told, probes
