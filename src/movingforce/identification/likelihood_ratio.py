"""Likelihood tests of parameters held at given values: is the record's maximum far above them?

Shared by the kinematics check (identification.kinematics) and the smoother's held noise levels
(identification.methods.smoother): a value is rejected where the log-likelihood gain of the best
value over it exceeds half the chi-square upper ``FALSE_ALARM`` quantile.
"""

from __future__ import annotations

from dataclasses import dataclass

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
    point) pairs, the centre first (:func:`quadratic_model` gives the model itself).
    """
    model = quadratic_model(loglik, centre, step, flat, low, high)
    return model.gain, model.told, model.probes


@dataclass(frozen=True)
class QuadraticModel:
    """The second-order model of a log-likelihood at ``centre`` (:func:`quadratic_model`).

    ``gradient`` (p,) and ``curvature`` (p, p) on the axes ``told`` (zero elsewhere; the
    mixed terms only where the gain is finite), ``inward`` (p,) +1 / -1 on an axis whose
    centre is on a bound and whose inward probe is more likely by ``flat`` (0 elsewhere).
    """

    centre: np.ndarray
    value: float
    gain: float
    told: np.ndarray
    probes: list
    gradient: np.ndarray
    curvature: np.ndarray
    inward: np.ndarray
    step: float

    def predicted(self, move) -> float:
        """The model's gain (log-likelihood) from the centre to ``centre + move`` on the axes
        told."""
        move = np.where(self.told, np.asarray(move, dtype=float), 0.0)
        return float(self.gradient @ move + 0.5 * move @ self.curvature @ move)

    def ascent(self, limit: float) -> np.ndarray:
        """The move (p,) from the centre toward the model's maximum, at most ``limit`` along
        any axis: the Newton step on the axes told where the model is concave there, else
        ``limit`` along the gradient; one probe step inwards off a bound the record wants
        left; zero on the axes not told."""
        move = np.zeros(self.centre.size)
        index = np.flatnonzero(self.told)
        if index.size:
            g = self.gradient[index]
            h = self.curvature[np.ix_(index, index)]
            try:
                np.linalg.cholesky(-h)
                newton = np.linalg.solve(-h, g)
            except np.linalg.LinAlgError:
                newton = limit * g / max(float(np.max(np.abs(g))), 1e-300)
            move[index] = newton
        move = np.where(self.inward != 0, self.inward * self.step, move)
        largest = float(np.max(np.abs(move))) if move.size else 0.0
        return move * (limit / largest) if largest > limit else move


def quadratic_model(loglik, centre, step: float, flat: float, low=None, high=None,
                    axes=None) -> QuadraticModel:
    """The quadratic model of ``loglik`` at ``centre`` and its gain, as :func:`quadratic_gain`
    describes them (the same probes), with its gradient and curvature for a search that
    climbs from there (:func:`climb`); ``axes`` (p,) bool: probe these only (default all),
    the others held."""
    centre = np.asarray(centre, dtype=float)
    p = centre.size
    probed = np.ones(p, dtype=bool) if axes is None else np.asarray(axes, dtype=bool)
    low = np.broadcast_to(-np.inf if low is None else np.asarray(low, dtype=float), p)
    high = np.broadcast_to(np.inf if high is None else np.asarray(high, dtype=float), p)
    f0 = float(loglik(centre))
    probes = [(f0, centre)]
    axes = np.eye(p) * step
    plus, minus = np.full(p, f0), np.full(p, f0)
    told = np.zeros(p, dtype=bool)
    inward = np.zeros(p)
    gain = 0.0
    for i in np.flatnonzero(probed):
        up, down = centre[i] + step <= high[i], centre[i] - step >= low[i]
        if up:
            plus[i] = loglik(centre + axes[i])
            probes.append((float(plus[i]), centre + axes[i]))
        if down:
            minus[i] = loglik(centre - axes[i])
            probes.append((float(minus[i]), centre - axes[i]))
        inner = plus[i] if up else minus[i]
        if not np.isfinite(plus[i]) or not np.isfinite(minus[i]):
            gain = np.inf
        elif up and down:
            told[i] = max(abs(plus[i] - f0), abs(minus[i] - f0)) >= flat
        elif inner - f0 >= flat:  # on a bound, and the record wants the level inside
            gain = np.inf
            inward[i] = 1.0 if up else -1.0
    gradient = np.where(told, (plus - minus) / (2 * step), 0.0)
    curvature = np.diag(np.where(told, (plus - 2 * f0 + minus) / step**2, 0.0))

    def model(value):
        return QuadraticModel(centre, f0, value, told, probes, gradient, curvature, inward,
                              step)

    index = np.flatnonzero(told)
    if index.size == 0 or not np.isfinite(gain):
        return model(gain)
    for a, i in enumerate(index):
        for b in range(a + 1, index.size):
            j = index[b]
            point = centre + axes[i] + axes[j]
            value = float(loglik(point))
            probes.append((value, point))
            curvature[i, j] = curvature[j, i] = (value - plus[i] - plus[j] + f0) / step**2
    hessian = curvature[np.ix_(index, index)]
    if not np.all(np.isfinite(hessian)):
        return model(np.inf)
    try:
        factor = np.linalg.cholesky(-hessian)
    except np.linalg.LinAlgError:
        return model(np.inf)
    scaled = np.linalg.solve(factor, gradient[index])
    return model(0.5 * float(scaled @ scaled))


def climb(loglik, model: QuadraticModel, flat: float, tolerance: float, low, high,
          limit: float = 1.0, iterations: int = 20) -> np.ndarray:
    """The maximum of ``loglik`` within [low, high] by Newton steps on quadratic models,
    from ``model`` (:func:`quadratic_model` at the start, its step and ``flat`` reused).

    Each step moves at most ``limit`` along any axis (halved when the point it reaches is
    less likely than the centre by ``flat``); the search has converged when the step is
    below ``tolerance`` along every axis, or the model's gain below ``flat``. The axes the
    first model neither tells nor wants off a bound are held while the others climb, then
    probed again at the end (the search goes on with all of them if they then move).
    Returns the centre moved by the last (small) step, clipped to the bounds;
    ``iterations`` bounds only a search that does not converge.
    """
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    known = {tuple(point.tolist()): value for value, point in model.probes}

    def remembered(point):  # a trial's value is the next model's centre
        key = tuple(np.asarray(point, dtype=float).tolist())
        if key not in known:
            known[key] = float(loglik(point))
        return known[key]

    active = model.told | (model.inward != 0)
    everything = np.ones(active.size, dtype=bool)
    if active.sum() == 1 and model.told.any():
        # one level told (the force random walk, the model error under what noise hides):
        # a line search on it, one evaluation a step, then the others probed at its maximum
        axis = int(np.flatnonzero(active)[0])

        def along(value):
            point = model.centre.copy()
            point[axis] = value
            return point

        line = {float(point[axis]): value for value, point in model.probes
                if np.array_equal(np.delete(point, axis), np.delete(model.centre, axis))}
        best = along(line_maximum(lambda v: remembered(along(v)), line, tolerance,
                                  low[axis], high[axis], limit, iterations))
        rest = quadratic_model(remembered, best, model.step, flat, low, high, ~active)
        if not (rest.told.any() or rest.inward.any()):
            return best
        model, active = quadratic_model(remembered, best, model.step, flat, low, high), everything
    for _ in range(iterations):
        move = model.ascent(limit)
        converged = (np.max(np.abs(move), initial=0.0) < tolerance
                     or (model.gain < flat and not model.inward.any()))
        if converged and not active.all():  # the axes held: do they move now?
            active = everything
            model = quadratic_model(remembered, model.centre, model.step, flat, low, high)
            continue
        trial = np.clip(model.centre + move, low, high)
        if converged or np.array_equal(trial, model.centre):
            return trial
        value = remembered(trial)
        if value < model.value - flat:
            limit = 0.5 * float(np.max(np.abs(move)))
            if limit < tolerance:
                return model.centre
            continue
        if value - model.value > UNDERSHOOT * model.predicted(trial - model.centre) + flat:
            # the model underrates the climb (its curvature, from probes a step either side,
            # is that of a likelihood steeper below than above, or the step was one probe
            # step off a bound): its maximum lies further along the step; one evaluation there
            # tells, and saves the models of the steps that would fall short again
            trial = _further_along(remembered, model.centre, trial, model.value, value,
                                   tolerance, low, high)
        model = quadratic_model(remembered, trial, model.step, flat, low, high,
                                active if active.any() else None)
    return model.centre


#: A step whose gain exceeds this times its model's prediction is followed further along its
#: direction before the next model (:func:`climb`): Newton steps on a likelihood whose
#: curvature grows toward one side fall short of its maximum by about as much.
UNDERSHOOT = 1.25
#: How far (in lengths of the step) :func:`climb` follows a step along its direction.
FURTHEST = 4.0


def _further_along(loglik, centre, trial, start: float, gained: float, tolerance: float,
                   low, high) -> np.ndarray:
    """A point further along the ray from ``centre`` through ``trial`` (values ``start`` and
    ``gained``) within [low, high] and FURTHEST steps: where twice the step gains more than
    the step, the vertex of the parabola through the three points (at least the second, at
    most FURTHEST steps); ``trial`` otherwise."""
    step = trial - centre
    length = float(np.max(np.abs(step)))
    reach = FURTHEST
    for axis in np.flatnonzero(step):
        edge = high[axis] if step[axis] > 0 else low[axis]
        reach = min(reach, float((edge - centre[axis]) / step[axis]))
    if reach <= 1.0 + tolerance / length:
        return trial
    second = min(2.0, reach)
    further = np.clip(centre + second * step, low, high)
    value = loglik(further)
    if value <= gained:
        return trial
    a, b, _ = np.polyfit([0.0, 1.0, second], [start, gained, value], 2)
    vertex = -b / (2 * a) if a < 0 else reach
    return np.clip(centre + float(np.clip(vertex, second, reach)) * step, low, high)


def line_maximum(loglik, known: dict, tolerance: float, low: float, high: float,
                 limit: float = 1.0, iterations: int = 20) -> float:
    """The maximum of a scalar ``loglik`` within [low, high] by successive parabolic
    interpolation: the vertex of the parabola through the three most likely points so far
    (``known`` {x: loglik(x)}, at least three), at most ``limit`` from the best of them (and
    ``limit`` uphill where the parabola is not concave), until the next point is within
    ``tolerance`` of the best - that vertex is returned. ``iterations`` bounds only a search
    that does not converge (the best point is returned then)."""
    known = dict(known)
    for _ in range(iterations):
        ranked = sorted(known, key=known.get, reverse=True)
        best = ranked[0]
        x = np.array(ranked[:3])
        y = np.array([known[v] for v in ranked[:3]])
        a, b, _ = np.polyfit(x - best, y, 2)
        if a < 0:
            move = -b / (2 * a)
        else:  # not concave: uphill, along the slope between the best points
            move = limit * (1.0 if b > 0 else -1.0)
        move = float(np.clip(move, -limit, limit))
        trial = float(np.clip(best + move, low, high))
        if abs(trial - best) < tolerance or min(abs(trial - v) for v in known) < 0.5 * tolerance:
            return trial
        known[trial] = float(loglik(trial))
    return max(known, key=known.get)
