"""``smoother``: Kalman filter + RTS smoother with the axle forces as random-walk states.

The state is the beam's modal displacements and velocities and the axle forces. Each mode is
discretised exactly (modal input linear between samples, the forward operator's
discretisation), its input matrix moving with the axles. Nothing is differentiated: every
sample of every sensor updates the state once, forward then backward, so the cost is linear in
the record length and the result is the exact posterior mean of the forces under the model,
with its standard deviation (the confidence band).

Noise levels come from the data: the measurement noise variance of every channel and sample
from a running mean of its squared fourth differences (signals at these sampling rates are
smooth, white noise is not), and the random-walk intensity of the forces by maximising the
likelihood of the innovations (a bounded scalar search on its logarithm).
"""

from __future__ import annotations

import numpy as np

from ...errors import IdentificationError
from ...model.bridge import DERIVATIVE_ORDER
from ...model.operator import modal_discretisation
from ...schema import Range
from ..base import Method, Option, Problem, Solution
from ..constant_loads import AT_REST, fit_constant_loads
from ..likelihood_ratio import climb, quadratic_model, rejection_level
from ..observations import ObservationBasis, section_shares
from ..state_space import (
    WITHIN_GROUP_SHARES,
    filter_pass,
    group_correlation,
    prior,
    with_correlation,
)
from ..weights import weights_from_forces

#: Search range of log10 of the force random walk (per step, in units of the mean axle weight^2).
FORCE_NOISE_RANGE = (-14.0, -1.0)
SEARCH_TOLERANCE = 0.05  # in log10

#: force_noise above 1e20 N^2 per step (a 1e10 N change of force every sample) has no
#: physical meaning and overflows the filter's covariances.
#: Search range and start of log10 of the model-error level (fraction of a channel's RMS).
MODEL_ERROR_RANGE = (-6.0, -0.5)
MODEL_ERROR_START = -3.0
#: The joint search of the model error and the force random walk (Newton steps on quadratic
#: models of the log-likelihood in the logarithms) stops when its step is below
#: SEARCH_TOLERANCE or the model's gain below LIKELIHOOD_TOLERANCE.
LIKELIHOOD_TOLERANCE = 0.05
#: Step (log10) of the probes of the quadratic models (the search's and the held levels' test).
PROBE_STEP = 0.25
#: Largest move (log10) of one Newton step of the search.
MAX_STEP = 2.0
#: A window's force random walk is searched within this (log10) of the window before's.
NOISE_BRACKET = 1.5
#: Tolerance (log10) of the force random walk's search that starts the joint one.
START_TOLERANCE = 0.25

MODEL_ERROR = Option(
    "model_error", None, "what the model cannot explain, as a fraction of each channel's RMS, "
    "added to the measurement noise (default: maximum likelihood per group of channels; 0: "
    "none)", constraint=Range(0.0, 1.0), nullable=True)

FORCE_NOISE = Option(
    "force_noise", None, "random-walk variance of the forces, N^2 per step (default: maximum "
    "likelihood)", constraint=Range(0.0, 1e20, low_open=True), nullable=True)


WITHIN_GROUP_SHARE = Option(
    "within_group_share", None, "how freely the axles of a group (tandem, tridem) may differ, "
    "as a share of the force random walk's variance (default: the most likely of 1e-4, 1e-2 "
    "and 1; > 0: at 0 the axles' difference would be certain and the smoother singular)",
    constraint=Range(0.0, 1.0, low_open=True), nullable=True)


def correlation_time(residuals: np.ndarray, rows: np.ndarray) -> float:
    """Integrated autocorrelation time (samples) of whitened fit residuals (T, c), >= 1.

    The smoother's posterior treats the observation errors as white. What the model cannot
    explain is not: it is slow, so N correlated samples carry the information of about
    N / tau independent ones, and the posterior variances are scaled by tau. tau is
    1 + 2 sum_k rho_k over the initial positive sequence of the mean autocorrelation of the
    channels (Geyer), over the ``rows`` where a vehicle is on the span; white residuals give 1.
    """
    times = _geyer_times(residuals, rows, mean=True)
    return 1.0 if times is None else float(times[0])


def correlation_times(residuals: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(c,) each column's :func:`correlation_time` on its own (samples, >= 1)."""
    times = _geyer_times(residuals, rows, mean=False)
    return np.ones(residuals.shape[1]) if times is None else times


#: Lags of the autocovariances computed one by one (a product over the rows a lag and
#: column) before the whole sequence by the FFT: Geyer's sequence of nearly white residuals
#: stops within a few lags, and the transform of a long record's zero-padded columns costs
#: as much as some hundred such products.
DIRECT_LAGS = 16


def _geyer_times(residuals: np.ndarray, rows: np.ndarray, mean: bool) -> np.ndarray | None:
    """Geyer's times (:func:`_geyer_time`) of every column of ``residuals[rows]`` (``mean``:
    one, of the columns' mean autocovariance), None with fewer than 8 rows.

    The autocovariances are summed lag by lag while the initial positive sequence runs, as
    far as :data:`DIRECT_LAGS`, and by the FFT (:func:`_centred_autocovariances`) for a
    sequence that runs on: the same sums, so the same times."""
    r = residuals[rows]
    if r.shape[0] < 8:
        return None
    size = r.shape[0]
    r = np.ascontiguousarray((r - r.mean(axis=0)).T)  # (c, T): each column's lags contiguous
    groups = [list(range(r.shape[0]))] if mean else [[c] for c in range(r.shape[0])]
    times = []
    for columns in groups:
        def lag(k, columns=columns):
            return sum(float(r[c, :size - k] @ r[c, k:]) for c in columns)

        first = lag(0)
        if not first > 0:
            times.append(1.0)
            continue
        total, k = 0.0, 1
        while k + 1 <= size - 1:  # the pair (k, k + 1) is in the sequence
            if k + 1 >= DIRECT_LAGS:
                total = None
                break
            pair = (lag(k) + lag(k + 1)) / first
            if pair <= 0:
                break
            total += pair
            k += 2
        if total is None:  # a slow residual: every lag at once
            acf = _centred_autocovariances(r[columns].T).mean(axis=1)
            times.append(_geyer_time(acf))
        else:
            times.append(float(max(1.0, 1.0 + 2.0 * total)))
    return np.array(times)


def _centred_autocovariances(r: np.ndarray) -> np.ndarray:
    """(T, c) each centred column's autocovariance (unnormalised) at every lag, by the FFT of
    the columns zero-padded to at least twice their length (no circular wrap)."""
    size = 1 << int(np.ceil(np.log2(2 * r.shape[0])))
    spectrum = np.fft.rfft(r, n=size, axis=0)
    return np.fft.irfft(np.abs(spectrum) ** 2, n=size, axis=0)[: r.shape[0]]


def _geyer_time(acf: np.ndarray) -> float:
    """1 + 2 sum of the autocorrelation over Geyer's initial positive sequence, >= 1."""
    if not acf[0] > 0:
        return 1.0
    rho = acf / acf[0]
    pairs = rho[1:-1:2] + rho[2::2]  # Geyer: sums of adjacent lags stay positive
    stop = np.flatnonzero(pairs <= 0)
    pairs = pairs[: stop[0]] if stop.size else pairs
    return float(max(1.0, 1.0 + 2.0 * np.sum(pairs)))


def _channel_groups(quantities) -> np.ndarray:
    """(l,) index of each channel's group: channels of one time-derivative order (and so one
    unit family) share a model-error level."""
    orders = [DERIVATIVE_ORDER[q] for q in quantities]
    ranks = {order: g for g, order in enumerate(sorted(set(orders)))}
    return np.array([ranks[o] for o in orders])


def share_errors(problem: Problem, weights):
    """(variances (r,) or None, correlation time in samples or None): what a deck model is
    taken to miss in how each section's moment is shared across its gauged girders
    (observations.section_shares), None off a deck.

    A deck model a little off across the deck (the slab's rigidities, the girders' relative
    stiffness) would otherwise be explained by forces that swing: the axles sit at
    different distances from the gauges, so each has a slightly different transverse
    distribution, and free forces can bend the share at every sample. The section's total
    moment is the statics of the deck whatever the share, and keeps the gauges' own noise
    and model error; the shares get the mean square of what the constant-load fit (the
    prior's weights, N) leaves in them while a vehicle is on the span, times its correlation
    time (correlation_time): the samples of a slow error count as that many fewer. Lanes
    and vehicles far apart across the deck still stand out far above it.
    """
    scenario, operator = problem.scenario, problem.operator
    sensors = scenario.sensors
    rows = section_shares(scenario.bridge, sensors.quantities, sensors.positions,
                          sensors.neutral_axis_distances)
    if rows is None:
        return None, None
    # the constant loads' responses from the operator's kept unit responses (no filter pass)
    constant = np.einsum("tlk,k->tl", operator.unit_responses(), np.asarray(weights, float))
    left = (problem.filtered_responses - constant) @ rows.T
    on = operator.on_span.any(axis=1)
    tau = correlation_time(left, on)
    return tau * np.mean(left[on] ** 2, axis=0), tau


def checked_levels(held) -> dict:
    """Held noise levels (Problem.held_levels) checked: {} for None, else a dict whose
    ``force_noise_relative`` (if there) is a positive number and ``model_error_fractions``
    (if there) a list of positive numbers; IdentificationError naming what is wrong."""
    if held is None:
        return {}
    if not isinstance(held, dict):
        raise IdentificationError(f"held_levels must be a dict (an identification's "
                                  f"details['noise_levels']), got {held!r}")
    noise = held.get("force_noise_relative")
    if noise is not None and not (isinstance(noise, int | float) and not isinstance(noise, bool)
                                  and np.isfinite(noise) and noise > 0):
        raise IdentificationError(f"held_levels['force_noise_relative'] must be a positive "
                                  f"number, got {noise!r}")
    fractions = held.get("model_error_fractions")
    if fractions is not None:
        try:
            values = np.asarray(fractions, dtype=float)
        except (TypeError, ValueError):
            values = np.array([np.nan])
        if values.ndim != 1 or not np.all(np.isfinite(values) & (values > 0)):
            raise IdentificationError(f"held_levels['model_error_fractions'] must be a list "
                                      f"of positive numbers, got {fractions!r}")
    interval = held.get("interval")
    if interval is not None and not (isinstance(interval, int | float)
                                     and not isinstance(interval, bool)
                                     and np.isfinite(interval) and interval > 0):
        raise IdentificationError(f"held_levels['interval'] must be a positive number of "
                                  f"seconds, got {interval!r}")
    return held


def held_force_noise(held: dict, interval: float):
    """The held force random walk per step of ``interval`` s (in units of the force scale
    squared), or None: a random walk's variance grows with time, so a level held per step
    of another interval (``held['interval']``: a window or a site at another rate, a record
    resampled) is scaled by the ratio of the steps to hold the same variance per second."""
    noise = held.get("force_noise_relative")
    if noise is None:
        return None
    step = held.get("interval")
    if step is not None and step != interval:
        noise = noise * (interval / step)
    return float(noise)


def held_errors(held: dict, groups_count: int):
    """log10 of the model-error fractions of held levels (one per group of channels), or
    None when there are none for these channels."""
    fractions = np.asarray(held.get("model_error_fractions", ()), dtype=float)
    if fractions.size != groups_count or not np.all(fractions > 0):
        return None
    return np.clip(np.log10(fractions), *MODEL_ERROR_RANGE)


def fitted_levels(loglik, start, low, high, model=None) -> np.ndarray:
    """The maximum-likelihood point of ``loglik`` from ``start`` within [low, high]: Newton
    steps on quadratic models of PROBE_STEP (likelihood_ratio.climb) until the step is below
    SEARCH_TOLERANCE or the model's gain below LIKELIHOOD_TOLERANCE; ``model``: the
    quadratic model at ``start`` when a test has built it already (its probes reused)."""
    if model is None:
        start = np.clip(np.asarray(start, dtype=float), low, high)
        model = quadratic_model(loglik, start, PROBE_STEP, LIKELIHOOD_TOLERANCE, low, high)
    return climb(loglik, model, LIKELIHOOD_TOLERANCE, SEARCH_TOLERANCE, low, high,
                 limit=MAX_STEP)


class SmootherMethod(Method):
    name = "smoother"
    stiff_modes_quasi_static = True
    # on the band the model resolves by default: as accurate there on records of other
    # models (docs/benchmarks.md, bench_resample.py), in a fraction of the time
    default_resample = "auto"
    summary = ("Kalman filter + RTS smoother, forces as random walks, noise from the data, "
               "posterior standard deviations")
    options = (FORCE_NOISE, MODEL_ERROR, AT_REST, WITHIN_GROUP_SHARE)

    def solve(self, problem: Problem, *, force_noise=None, model_error=None,
              at_rest=None, within_group_share=None) -> Solution:
        scenario, operator = problem.scenario, problem.operator
        # the equivalent static weights: the prior mean of the forces and their scale
        weights = fit_constant_loads(operator, problem.filtered_responses,
                                     scenario.sensors.quantities, at_rest).weights
        record = _RecordLikelihood(problem, weights, at_rest)
        log_noise, log_error, levels = _noise_levels(record, checked_levels(problem.held_levels),
                                                     force_noise, model_error,
                                                     problem.interval)
        observed = record.observations(log_error)
        n, k = record.modes, record.axles
        correlation, p0, share = record.correlation, record.p0, None
        if any(len(members) > 1 for members in problem.groups):
            # how freely the axles of a group may differ: the share the data support best
            share = (float(within_group_share) if within_group_share is not None
                     else max(WITHIN_GROUP_SHARES, key=lambda s: record.at(
                         log_noise, log_error, None if s == WITHIN_GROUP_SHARES[0] else s)))
            correlation = group_correlation(problem.groups, k, share)
            p0 = with_correlation(p0, n, correlation)
        values, observation, force_rows, _ = observed
        likelihood, means, diagonals = filter_pass(record.discretisation, record.influence,
                                                   observed, 10.0**log_noise, correlation,
                                                   record.x0, p0, True)
        scale, on_span = record.scale, operator.on_span
        sigma = np.sqrt(np.median(record.white, axis=0))
        error_level = 10.0 ** np.asarray(log_error)[record.groups] * np.sqrt(record.rms_squared)
        forces = np.where(on_span, means[:, 2 * n:] * scale, np.nan)
        fitted = (np.einsum("tcm,tm->tc", observation, means[:, :2 * n])
                  + np.einsum("tck,tk->tc", force_rows, means[:, 2 * n:]))
        inflation = correlation_time(values - fitted, on_span.any(axis=1))
        std = np.where(on_span, np.sqrt(np.maximum(diagonals[:, 2 * n:], 0.0) * inflation)
                       * scale, np.nan)
        identified, weights_from = weights_from_forces(forces, operator, problem.groups)
        fractions = [float(f) for f in 10.0 ** np.asarray(log_error)]
        return Solution(
            forces=forces,
            axle_weights=identified,
            weights_from=weights_from,
            force_std=std,
            initial_state=(means[0, :n], means[0, n:2 * n]),
            details={
                "force_noise": float(10.0**log_noise * scale**2),  # N^2 per step
                "band_inflation": float(np.sqrt(inflation)),
                "within_group_share": share,
                "log_likelihood": float(likelihood),
                "noise_std": dict(zip(scenario.sensors.names, map(float, sigma), strict=True)),
                # per group of channels (one per time-derivative order), as the option takes it
                "model_error_fractions": fractions,
                # what a later window of the record holds (Problem.held_levels), and how the
                # levels were had: "fitted", "held" (the record does not reject them),
                # "refitted" (it does) or "given"
                "noise_levels": {"force_noise_relative": float(10.0**log_noise),
                                 "model_error_fractions": fractions, "source": levels,
                                 "interval": float(problem.interval)},  # s, the step
                "model_error_std": dict(zip(scenario.sensors.names, map(float, error_level),
                                            strict=True)),
                **({} if record.shares is None else {
                    # a deck: the error variance of each section's shares across the girders
                    # (share_errors), for the kinematics check's reading of the record
                    "share_variances": [float(v) for v in record.shares],
                    "share_correlation_time": float(record.share_time)}),
            },
        )


class _RecordLikelihood:
    """The smoother's log-likelihood of one record as a function of its noise levels: log10
    of the forces' random walk per step (in units of the force scale squared) and of the
    model error per group of channels (a fraction of each channel's RMS). The whitened
    observations of the last few model-error levels are kept: a probe of the force noise
    reuses them."""

    def __init__(self, problem: Problem, weights, at_rest):
        scenario, operator = problem.scenario, problem.operator
        self.beam = beam = scenario.bridge
        self.sensors = scenario.sensors
        self.responses = problem.filtered_responses
        self.scale = float(np.mean(np.abs(weights)))
        if not self.scale > 0:
            raise IdentificationError(
                "the record carries no load: the constant-load fit is zero (an all-zero record?)")
        self.influence = np.ascontiguousarray(operator.influence) * self.scale  # per unit
        self.discretisation = modal_discretisation(beam, problem.interval)
        self.white = problem.white_noise
        self.direct = operator.direct * self.scale
        self.groups = _channel_groups(self.sensors.quantities)
        self.rms_squared = np.mean(self.responses**2, axis=0)
        self.modes, self.axles = beam.modes, operator.on_span.shape[1]
        if at_rest is None:  # a record that starts before the first axle: the bridge is at rest
            at_rest = not operator.on_span[0].any()
        self.x0, self.p0, self.correlation = prior(beam, weights, problem.groups, self.scale,
                                                   at_rest, WITHIN_GROUP_SHARES[0])
        self.shares, self.share_time = share_errors(problem, weights)
        self.problem_groups = problem.groups
        # what the whitening under every model-error level shares, built once
        self.basis = ObservationBasis(self.beam, self.sensors.quantities,
                                      self.sensors.positions, self.responses, self.influence,
                                      self.direct, self.sensors.neutral_axis_distances,
                                      self.shares)
        self._built: dict = {}
        self._values: dict = {}

    @property
    def groups_count(self) -> int:
        return int(self.groups.max()) + 1

    def observations(self, log_error):
        """Whitened observations with a model-error variance (10^log_error * RMS)^2 added to
        every channel's white-noise variance."""
        key = tuple(np.asarray(log_error, dtype=float).tolist())
        if key not in self._built:
            if len(self._built) >= 3:
                self._built.pop(next(iter(self._built)))
            variances = (self.white + 10.0 ** (2 * np.asarray(log_error))[self.groups]
                         * self.rms_squared)
            self._built[key] = self.basis.whitened(variances)
        return self._built[key]

    def at(self, log_noise, log_error, share=None) -> float:
        """The log-likelihood at these levels (and within-group ``share``, default the
        first of WITHIN_GROUP_SHARES), kept: a test, a search and the share's choice probe
        some points more than once."""
        key = (float(log_noise), tuple(np.asarray(log_error, dtype=float).tolist()), share)
        if key not in self._values:
            correlation = (None if share is None
                           else group_correlation(self.problem_groups, self.axles, share))
            self._values[key] = self(log_noise, self.observations(log_error), correlation)
        return self._values[key]

    def __call__(self, log_noise, observed, correlation=None) -> float:
        correlation = self.correlation if correlation is None else correlation
        return filter_pass(self.discretisation, self.influence, observed, 10.0**log_noise,
                           correlation, self.x0,
                           with_correlation(self.p0, self.modes, correlation))[0]

    def best_force_noise(self, observed, around=None, tolerance=SEARCH_TOLERANCE) -> float:
        """log10 of the most likely force random walk under ``observed``: a bounded scalar
        search, within NOISE_BRACKET of ``around`` (a window before's) when given and widened
        to the whole range when its best is at the bracket's edge."""
        from scipy.optimize import minimize_scalar

        bounds = FORCE_NOISE_RANGE
        if around is not None:
            bounds = (max(around - NOISE_BRACKET, FORCE_NOISE_RANGE[0]),
                      min(around + NOISE_BRACKET, FORCE_NOISE_RANGE[1]))
        search = minimize_scalar(lambda v: -self(v, observed), bounds=bounds,
                                 method="bounded", options={"xatol": tolerance})
        edge = min(search.x - bounds[0], bounds[1] - search.x) < 2 * tolerance
        if around is not None and edge and bounds != FORCE_NOISE_RANGE:
            return self.best_force_noise(observed, None, tolerance)
        return float(search.x)


def _noise_levels(record: _RecordLikelihood, held: dict, force_noise, model_error,
                  interval: float):
    """(log10 force noise, log10 model error per channel group, how they were had) for a
    record: the options' values where given; else the levels a window before held (force
    random walk and model error together) unless the record rejects them (a likelihood-ratio
    test of their quadratic model), or searched by maximum likelihood on their logarithms -
    from the held levels where the record rejects them, from the model's first step."""
    scale, count = record.scale, record.groups_count
    held_noise = held_force_noise(held, interval)
    around = None if held_noise is None else float(np.log10(held_noise))
    fixed_noise = None if force_noise is None else float(np.log10(force_noise / scale**2))

    def best_noise(observed, tolerance=SEARCH_TOLERANCE):
        if fixed_noise is not None:
            return fixed_noise
        return record.best_force_noise(observed, around, tolerance)

    if model_error is not None:
        log_error = np.full(count, np.log10(model_error) if model_error > 0 else -300.0)
        return best_noise(record.observations(log_error)), log_error, "given"
    free_noise = fixed_noise is None
    low = np.array([FORCE_NOISE_RANGE[0]] * free_noise + [MODEL_ERROR_RANGE[0]] * count)
    high = np.array([FORCE_NOISE_RANGE[1]] * free_noise + [MODEL_ERROR_RANGE[1]] * count)

    def joint(point):
        point = np.clip(point, low, high)
        if free_noise:
            return record.at(point[0], point[1:])
        return record.at(fixed_noise, point)

    log_error = held_errors(held, count)
    if log_error is not None:
        if not free_noise:
            centre = log_error
        elif around is not None:  # both held: tested together
            centre = np.concatenate([[np.clip(around, *FORCE_NOISE_RANGE)], log_error])
        else:  # the model error alone held: the force noise searched under it
            centre = np.concatenate([[best_noise(record.observations(log_error))], log_error])
        model = quadratic_model(joint, centre, PROBE_STEP, LIKELIHOOD_TOLERANCE, low, high)
        if not model.gain > rejection_level(max(int(model.told.sum()), 1)):
            return (float(centre[0]) if free_noise else fixed_noise), log_error, "held"
        # the record rejects them: search again, from the test's model
        point, levels = fitted_levels(joint, centre, low, high, model), "refitted"
    else:
        start = np.full(count, MODEL_ERROR_START)
        if free_noise:
            # the force random walk searched under the start's model error, not under none:
            # without it the filter weighs the model's misfit at the white noise alone, which
            # on a clean record is ~1e-7 of the signal, and its pass loses most digits there
            # (a 1e-10 change of the noise variances moves the log-likelihood by hundreds), so
            # the search would start from a point rounding decides
            start = np.concatenate([[best_noise(record.observations(start), START_TOLERANCE)],
                                    start])
        point, levels = fitted_levels(joint, start, low, high), "fitted"
    return (float(point[0]) if free_noise else fixed_noise), point[-count:], levels


METHOD = SmootherMethod()
