"""The frame around every identification method: input checks, filtering, the result type.

:func:`identify` validates the method and its options against the registry, checks the record
against the scenario, builds the forward operator and the filter, calls the method's ``solve``
and returns an :class:`Identification` with the rebuilt responses and residuals.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import IdentificationError, MovingForceError, MovingForceWarning
from ..formats.frames import forces_frame
from ..model.deck import sections
from ..model.measure import Record, check_record
from ..model.modal_subset import identification_model
from ..model.operator import make_operator
from ..model.vehicles import DetectedVehicle
from ..scenario import Scenario
from .base import Problem, fill_gaps
from .conditioning import step_condition_numbers
from .deck_axles import on_deck
from .filtering import check_cutoff, lowpass_filter, resolve_lowpass
from .quality import beyond_noise, quality_label, quality_verdict
from .registry import DEFAULT_METHOD, get_method
from .resampling import (
    band_edge,
    nearest_on_record_axis,
    on_band,
    resample_factor,
    to_record_axis,
)
from .sensor_checks import check_identification, keep_gauges, screen_gauges
from .signal_conditioning import row_medians
from .weights import DEFAULT_GROUP_SPACING, axle_groups
from .windows import SETTLE_TIME, axles_inside, windows, with_detected


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`.

    Attributes
    ----------
    method : str
    time : (N,) record times, s.
    forces : (N, k) identified axle forces, N; NaN where the axle is off the span or the step was
        ill-conditioned.
    axle_weights : (k,) equivalent static axle weights, N.
    gross_weight : sum of the axle weights, N.
    weights_from : how the axle weights were obtained, in words.
    options : the method's options as used (defaults filled in).
    condition_numbers : (N,) condition number of each step's load matrix (eq. 4; NaN: no axle
        on; see identify.conditioning).
    ill_conditioned : (N,) True where a step was left empty for its condition number.
    rebuilt : (N, l) responses rebuilt from the identified forces through the forward model
        (modal response, static correction and any initial free vibration,
        see MovingForceOperator.stacked_modal).
    residuals : (l,) relative RMS difference between measured and rebuilt responses per sensor.
    noise_fractions : (l,) the record's noise RMS per sensor relative to its RMS (the white
        floor of the residual's spectrum, :func:`relative_noise`), or None: the part of a
        residual no model of the forces can explain, which the verdict grades without.
    misfits : {gauges: residual beyond the noise} the verdict grades (quality.py): each
        gauge's, and on a deck each cross-section's (or support line's) gauges of one quantity
        together, their residuals weighed by the energy they read; or None.
    lowpass_hz : cut-off of the zero-phase low-pass filter, Hz, or None.
    lowpass_target : "responses", "forces" or None.
    on_span : (N, k) True where the axle is on the span.
    force_std : (N, k) posterior standard deviation of the forces, N (smoother), or None.
    details : method-specific figures (JSON-ready), e.g. the smoother's force noise;
        ``details["checks"]``: the findings of the checks (quality.finding dicts, read by
        quality.quality_verdict); ``details["dropped_gauges"]``: {gauge: reason} of the gauges
        left out (sensor_checks.screen_gauges), which have no residual.
    groups : axle groups, tuples of axle numbers counted from 1 as in every output (the
        JSON's ``axle_groups``, the tables' columns ``axle_1``...; identify.weights.axle_groups).
    group_weights : (g,) summed axle weights of every group, N.
    """

    method: str
    time: np.ndarray
    forces: np.ndarray
    axle_weights: np.ndarray
    weights_from: str
    options: dict
    condition_numbers: np.ndarray
    ill_conditioned: np.ndarray
    rebuilt: np.ndarray
    residuals: np.ndarray
    lowpass_hz: float | None
    lowpass_target: str | None
    on_span: np.ndarray
    sensor_names: tuple[str, ...]
    rebuilt_sensor_index: int = 0
    details: dict = field(default_factory=dict)
    force_std: np.ndarray | None = None
    groups: tuple[tuple[int, ...], ...] = ()
    noise_fractions: np.ndarray | None = None
    misfits: dict | None = None

    @property
    def gross_weight(self) -> float:
        return float(np.sum(self.axle_weights))

    @property
    def group_weights(self) -> np.ndarray:
        """(g,) summed equivalent static weight of every axle group, N."""
        return np.array([self.axle_weights[[a - 1 for a in members]].sum()
                         for members in self.groups])

    @property
    def verdict(self) -> str:
        """The plain-words verdict (quality.quality_verdict): residuals and findings."""
        return quality_verdict(self)

    @property
    def condition_limit(self) -> float | None:
        """The condition limit that left steps empty (interpretive), else None."""
        return self.details.get("condition_limit")

    @property
    def lowpass_label(self) -> str:
        if self.lowpass_hz is None:
            return "none"
        return f"{self.lowpass_hz:g} Hz on {self.lowpass_target}"

    def to_dataframe(self):
        """The identified forces as a pandas DataFrame, the columns of the axle-force CSV:
        ``time`` (s), ``axle_1..axle_k`` (N, NaN off the span or where a step was left
        empty) and, for the smoother, ``axle_1_std..`` (N). The weights and the rest are in
        :meth:`summary` (``pandas.json_normalize(result.summary())``: one row)."""
        return forces_frame(self.time, self.forces, self.force_std,
                            "Identification.to_dataframe()")

    def summary(self) -> dict:
        """A JSON-ready summary (SI units; axles and groups numbered from 1; ``checks``
        always present, an empty list when no check found anything)."""
        return {
            "method": self.method,
            "options": dict(self.options),
            "axle_weights": [float(w) for w in self.axle_weights],
            "gross_weight": self.gross_weight,
            "weights_from": self.weights_from,
            "axle_groups": [list(members) for members in self.groups],
            "group_weights": [float(w) for w in self.group_weights],
            "lowpass_hz": self.lowpass_hz,
            "lowpass_target": self.lowpass_target,
            "residuals": dict(zip(self.sensor_names, map(float, self.residuals), strict=True)),
            "max_residual": float(np.max(self.residuals)),
            "noise_fractions": (None if self.noise_fractions is None else dict(zip(
                self.sensor_names, map(float, self.noise_fractions), strict=True))),
            "misfits": None if self.misfits is None else dict(self.misfits),
            "ill_conditioned_steps": int(self.ill_conditioned.sum()),
            "max_condition_number": float(np.nanmax(self.condition_numbers))
            if np.isfinite(self.condition_numbers).any() else None,
            "samples": int(self.time.size),
            **self.details,
            "checks": list(self.details.get("checks", ())),  # always there: [] when none
            "quality": quality_label(self),
            "verdict": quality_verdict(self),
        }


def numbered(groups) -> tuple[tuple[int, ...], ...]:
    """Axle groups of axle indices (from 0, identify.weights.axle_groups) as axle numbers
    from 1, the convention of every output."""
    return tuple(tuple(int(a) + 1 for a in members) for members in groups)


def relative_residuals(measured: np.ndarray, rebuilt: np.ndarray) -> np.ndarray:
    """Relative RMS difference per channel, ||measured - rebuilt|| / ||measured||."""
    return residual_fractions(measured, rebuilt)[0]


def graded_misfits(scenario, measured, residuals, noise, energy=None) -> dict:
    """{gauge names joined by "+": residual beyond the noise}: what the verdict grades.

    Per gauge, sqrt(residual^2 - noise^2) (white noise adds its variance to a residual's and
    no force history fits it). On a deck the gauges of one quantity at one cross-section (or
    support line) are graded together, the residual energy over the energy they read: the
    girders' readings add up to the section's statics, and a girder far from the load, which
    reads a few percent of it, would otherwise grade a model error of a few percent of the
    section as tens of percent of its own small signal. ``energy``: every gauge's sum of
    squares of ``measured`` (l,), when computed already.
    """
    if energy is None:
        measured = np.asarray(measured, dtype=float)
        energy = np.einsum("tl,tl->l", measured, measured)
    excess = beyond_noise(residuals, noise) ** 2
    sensors = scenario.sensors
    names = tuple(sensors.names)
    groups = (sections(sensors.quantities, sensors.positions) if on_deck(scenario.bridge)
              else [[c] for c in range(len(names))])
    graded = {}
    for members in groups:
        reading = [j for j in members if energy[j] > 0 and np.isfinite(excess[j])]
        total = energy[reading].sum()
        # a gauge that reads nothing has no residual to grade: NaN, graded poor (quality.py)
        value = (np.sqrt(np.dot(energy[reading], excess[reading]) / total)
                 if len(reading) == len(members) and total > 0 else np.nan)
        graded["+".join(names[j] for j in members)] = float(value)
    return graded


#: Samples per segment of the residual's periodogram (:func:`relative_noise`).
NOISE_SEGMENT = 4096


def relative_noise(measured: np.ndarray, rebuilt: np.ndarray) -> np.ndarray:
    """Noise RMS per channel relative to the channel's RMS: the white floor of the residual
    ``measured - rebuilt``, from the median of its Hann-windowed periodogram over segments of
    ``NOISE_SEGMENT`` samples. White noise's ordinates are exponential about sigma^2 sum(w^2),
    so their median is ln 2 times that; a misfit the model leaves - a response line, a
    vehicle's slow misfit, content near the Nyquist frequency - fills a few bins and leaves
    the median where the floor is (a difference or variance estimate would count it as
    noise). On a gauge that reads little of the load (a far girder, a bearing at the other
    end) the noise is most of the residual of any fit. 0 for records under 16 samples."""
    return residual_fractions(measured, rebuilt)[1]


#: Samples of residual transformed at once by :func:`residual_fractions` (channels grouped
#: up to it): a channel or two of a minute at 1 kHz, its windowed segments and spectra kept
#: in cache (every channel at once would double a long record's memory, and run slower).
NOISE_CHUNK = 2**16


def residual_fractions(measured: np.ndarray, rebuilt: np.ndarray, energy=None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(:func:`relative_residuals`, :func:`relative_noise`) per channel, (l,) each, from one
    difference of ``measured`` and ``rebuilt`` (N, l), a group of channels at a time (up to
    NOISE_CHUNK samples), each channel's a contiguous row: its norm, and its segments'
    periodograms in one transform. ``energy``: every channel's sum of squares of
    ``measured`` (l,), when computed already."""
    measured = np.asarray(measured, dtype=float)
    rebuilt = np.asarray(rebuilt, dtype=float)
    samples, channels = measured.shape
    if energy is None:
        energy = np.einsum("tl,tl->l", measured, measured)
    scale = np.sqrt(energy)
    scale = np.where(scale > 0, scale, np.nan)
    error = np.empty(channels)
    noise = np.zeros(channels)
    length = min(samples, NOISE_SEGMENT)
    segments = samples // length if length >= 16 else 0
    window = np.hanning(length) if segments else None
    group = max(1, NOISE_CHUNK // max(segments * length, 1)) if segments else channels
    for first in range(0, channels, group):
        taken = slice(first, first + group)
        # the group's difference, then its transpose: no difference of the record's size
        rows = np.ascontiguousarray((measured[:, taken] - rebuilt[:, taken]).T)
        error[taken] = np.sqrt(np.einsum("lt,lt->l", rows, rows))
        if not segments:
            continue
        if not np.all(np.isfinite(error[taken])):  # the noise of the finite part
            rows = np.nan_to_num(rows)  # (NaN, inf: 0, large)
        block = rows[:, :segments * length].reshape(-1, segments, length)
        spectra = np.fft.rfft(block * window, axis=2)[:, :, 1:-1]
        power = spectra.real**2 + spectra.imag**2
        noise[taken] = np.sqrt(row_medians(power.reshape(power.shape[0], -1))
                               / (np.log(2.0) * np.sum(window**2)))
    # the noise's RMS relative to the channel's: its norm over the root of the samples
    return error / scale, noise * np.sqrt(samples) / scale


def run_checks(problem: Problem, solve, weights: np.ndarray, rebuilt: np.ndarray,
               forces: np.ndarray) -> list[dict]:
    """The checks after identification (sensor_checks.check_identification): findings.

    ``solve(problem) -> Solution`` is the method as called, for the leave-one-gauge-out
    confirmation of a gain outlier; the gauges' rebuilt responses of that identification come
    through the full operator, so the gauge left out is predicted from the others.
    """
    def refit(keep):
        names = problem.scenario.sensors.names
        record = Record(problem.operator.time, problem.responses, names,
                        problem.scenario.sensors.quantity)
        scenario, record = keep_gauges(problem.scenario, record, keep)
        noise = (None if problem.noise_variance is None
                 else problem.noise_variance[:, [int(j) for j in keep]])
        reduced = Problem(scenario, make_operator(scenario, record), record.values,
                          problem.interval, problem.response_filter, problem.groups,
                          problem.held_levels, noise)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", MovingForceWarning)
                solution = solve(reduced)
        except MovingForceError:
            return None
        operator = problem.operator
        rebuilt_ = operator(fill_gaps(solution.forces, operator.on_span))
        if solution.initial_state is not None:
            rebuilt_ = rebuilt_ + operator.free_response(*solution.initial_state)
        return rebuilt_

    return check_identification(problem, weights, rebuilt, refit, forces)


def _solved(spec, settings: dict, scenario, record, interval: float, cutoff, filter_target,
            group_spacing: float, held_levels, noise_variance=None):
    """The method's solution on the record: (problem, solution, forces), the low-pass (Hz, or
    None) applied to the responses before or to the forces after, as ``filter_target`` says;
    ``noise_variance``: Problem.noise_variance (a resampled record's)."""
    rate = 1.0 / interval
    operator = make_operator(scenario, record)
    response_filter = None
    if cutoff is not None and filter_target == "responses":
        def response_filter(values):
            return lowpass_filter(values, cutoff, rate)
    groups = axle_groups([v.layout for v in scenario.vehicles], group_spacing)
    problem = Problem(scenario, operator, np.asarray(record.values, dtype=float), interval,
                      response_filter, groups, held_levels, noise_variance)
    solution = spec.solve(problem, **settings)
    forces = solution.forces
    if cutoff is not None and filter_target == "forces":
        # the weights stay the solver's: a low-pass leaves the mean of a force unchanged
        forces = np.where(operator.on_span, lowpass_filter(forces, cutoff, rate), np.nan)
    return problem, solution, forces


def _model_and_band(scenario, record, interval: float, spec):
    """The model the method identifies with at the rate it runs at: (scenario, record,
    interval s, resampling factor, band edge Hz and noise variance (both None unresampled),
    notes). Modes the rate cannot resolve are carried quasi-statically
    (identification_model); with ``[record] resample`` the record is first brought down to
    the band the model resolves, its noise read off the record as sampled
    (identification.resampling)."""
    model, dropped = identification_model(scenario, interval, spec.stiff_modes_quasi_static)
    factor = resample_factor(model.record.resample, model, 1.0 / interval,
                             spec.default_resample)
    noise = edge = None
    if factor > 1:
        edge = band_edge(model)
        record, noise = on_band(record, factor, edge)
        interval *= factor
        model, dropped = identification_model(scenario, interval,
                                              spec.stiff_modes_quasi_static)
    return model, record, interval, factor, edge, noise, dropped


def _on_record_axis(scenario, record, coarse_operator, forces, force_std, solution,
                    details):
    """A resampled identification put back on the record's own time axis (forces, their
    spread, the conditioning per step and the rebuilt responses), as every output gives it:
    (operator, forces, force_std, solution, rebuilt, predicted) at the record's times."""
    coarse_time, operator = coarse_operator.time, make_operator(scenario, record)
    forces = np.where(operator.on_span, to_record_axis(operator.time, coarse_time, forces),
                      np.nan)
    force_std = to_record_axis(operator.time, coarse_time, force_std)
    if force_std is not None:
        force_std = np.where(operator.on_span, force_std, np.nan)
    solution = replace(solution, condition_numbers=nearest_on_record_axis(
        operator.time, coarse_time, solution.condition_numbers),
        ill_conditioned=nearest_on_record_axis(operator.time, coarse_time,
                                               solution.ill_conditioned))
    rebuilt = _rebuilt(operator, forces, solution, details)
    predicted = (rebuilt if solution.rebuilt is None else
                 to_record_axis(operator.time, coarse_time, solution.rebuilt))
    return operator, forces, force_std, solution, rebuilt, predicted


def _cutoff(lowpass, interval: float, factor: int, edge: float, spec):
    """The low-pass cut-off (Hz, or None) on a record of ``interval`` s, resampled by
    ``factor`` (1: not) with its anti-alias filter's band edge at ``edge`` Hz, checked before
    any work: a method's default is a share of the record's Nyquist frequency, resampled or
    not, and moot where the anti-alias filter already removed everything above it."""
    rate = 1.0 / interval
    cutoff = resolve_lowpass(lowpass, factor * rate, spec.default_lowpass_fraction)
    if factor > 1 and lowpass == "default" and cutoff is not None and cutoff >= edge:
        cutoff = None
    if cutoff is not None:
        check_cutoff(cutoff, rate)
    return cutoff


def identify_record(
    scenario: Scenario,
    record: Record,
    method: str = DEFAULT_METHOD,
    lowpass="default",
    *,
    filter_target: str = "responses",
    group_spacing: float = DEFAULT_GROUP_SPACING,
    options: dict | None = None,
    windowed: bool | None = None,
    held_levels: dict | None = None,
    faults: dict | None = None,
    **method_options,
) -> Identification:
    """Identify the axle forces of the scenario's vehicles from a record, as given.

    The frame around every method; :func:`movingforce.identification.api.identify`
    adds the kinematics check and refinement around it.

    Parameters
    ----------
    scenario : Scenario
        Bridge, sensors and the axle layout (speed, offsets, entry time) of every vehicle; the
        vehicle model is not used.
    record : Record
        Measured responses, uniformly sampled, covering the whole crossing.
    method : str
        A registered method (``movingforce.identification.method_names()``): "smoother" (default),
        "tikhonov", "interpretive", "static".
    lowpass : float, "default" or None
        Cut-off (Hz) of a zero-phase low-pass filter. "default": the method's own choice (10%
        of the Nyquist frequency for the interpretive method, the paper's; none for the others).
    filter_target : {"responses", "forces"}
        Filter the measured responses before identification (the paper) or the identified forces.
    group_spacing : float
        Axles closer than this (m) form a group (tandem, tridem): reported with group weights,
        and weighed where the group as a whole is determined (default 2.5 m).
    options : dict, optional
        The method's settings (also accepted as keyword arguments): interpretive
        ``condition_limit`` (default 20; None keeps every step) and ``raw``; tikhonov ``order``
        (0 or 1), ``parameter_choice`` ("gcv" or "lcurve"), ``around_static``; smoother
        ``force_noise`` (N^2 per step, default: maximum likelihood); static and smoother
        ``at_rest``. ``get_method(name).options`` lists each with its default and constraint.
    windowed : bool or None
        Identify many vehicles window by window
        (:func:`~movingforce.identification.windows.windows`: each vehicle from the window
        holding its whole crossing, memory bounded however many
        vehicles chain on the span). None (default): when solving the record at once would
        need more than :data:`IDENTIFY_MEMORY`; False: never.
    held_levels : dict, optional
        Noise levels of an earlier identification of the same record or site (its
        ``details["noise_levels"]``; :class:`~movingforce.identification.base.Problem`): the
        smoother tests them and searches again only where this record rejects them. Windows
        hold the levels of the window before.
    faults : dict, optional
        The faulty gauges already found on this scenario and record (a conditioning's
        ``Conditioning.faults``): the gauge screening takes them instead of judging again
        (a record identified in windows is screened window by window).

    Returns
    -------
    Identification
    """
    spec = get_method(method)
    settings = spec.resolve_options({**(options or {}), **method_options})
    if filter_target not in ("responses", "forces"):
        raise IdentificationError(
            f"filter_target must be 'responses' or 'forces', got {filter_target!r}"
        )
    interval, notes = check_record(scenario, record)
    if windowed is not False:
        if wants_windows(scenario, record, windowed):
            for note in notes:
                warnings.warn(note, MovingForceWarning, stacklevel=2)
            result = identify_in_windows(scenario, record, method, lowpass, filter_target,
                                         group_spacing, settings, held_levels)
            if result is not None:
                return result
            notes = []  # said already
    screening = screen_gauges(scenario, record, faults)  # dead, stuck, flat gauges left out
    measured_record = screening.record
    scenario, record, interval, factor, edge, noise, dropped = _model_and_band(
        screening.scenario, screening.record, interval, spec)
    notes = [*notes, *(item["message"] for item in screening.findings), *dropped]
    for note in notes:
        warnings.warn(note, MovingForceWarning, stacklevel=2)
    cutoff = _cutoff(lowpass, interval, factor, edge, spec)
    problem, solution, forces = _solved(spec, settings, scenario, record, interval, cutoff,
                                        filter_target, group_spacing, held_levels, noise)
    operator, measured, groups = problem.operator, problem.responses, problem.groups
    details = dict(solution.details)
    if notes:
        details["warnings"] = notes
    rebuilt = _rebuilt(operator, forces, solution, details)
    weights = np.asarray(solution.axle_weights, dtype=float)
    checks = screening.findings + run_checks(problem, lambda p: spec.solve(p, **settings),
                                             weights, rebuilt, forces)
    force_std = solution.force_std
    predicted = rebuilt if solution.rebuilt is None else solution.rebuilt
    if factor > 1:  # back on the record's own time axis, as every output gives it
        operator, forces, force_std, solution, rebuilt, predicted = _on_record_axis(
            scenario, measured_record, operator, forces, force_std, solution, details)
        measured = np.asarray(measured_record.values, dtype=float)
        record = measured_record
        details["resampled"] = {"rate": float(1.0 / interval), "factor": factor,
                                "band_edge": edge}
    condition, ill = _conditioning(operator, solution)
    for item in checks[len(screening.findings):]:
        warnings.warn(item["message"], MovingForceWarning, stacklevel=2)
    if checks:  # after any findings already there: every check appends to one list
        details["checks"] = [*details.get("checks", ()), *checks]
    if screening.dropped:
        details["dropped_gauges"] = dict(screening.dropped)
    positions = np.asarray(scenario.sensors.positions)
    # predicted: the record as the method predicts it - the bridge model's response to the
    # forces, or the method's own forward model where it weighs without the bridge model
    energy = np.einsum("tl,tl->l", measured, measured)  # the residuals' and misfits' scale
    residuals, noise = residual_fractions(measured, predicted, energy)
    result = Identification(
        method=spec.name,
        time=np.asarray(record.time, dtype=float),
        forces=forces,
        axle_weights=weights,
        weights_from=solution.weights_from,
        options=settings,
        condition_numbers=condition,
        ill_conditioned=ill,
        rebuilt=predicted,
        residuals=residuals, noise_fractions=noise,
        misfits=graded_misfits(scenario, measured, residuals, noise, energy),
        lowpass_hz=cutoff,
        lowpass_target=filter_target if cutoff is not None else None,
        on_span=operator.on_span,
        sensor_names=tuple(scenario.sensors.names),
        rebuilt_sensor_index=int(np.argmin(np.abs(positions - 0.5 * scenario.bridge.span))),
        details=details,
        force_std=force_std,
        groups=numbered(groups),
    )
    return result


def constant_loads(forces: np.ndarray, on_span: np.ndarray) -> np.ndarray | None:
    """(k,) each axle's one force (N) where ``forces`` (N, k) holds one finite value per axle
    over all its steps on the span (``on_span`` (N, k)), else None."""
    forces = np.asarray(forces, dtype=float)
    if forces.shape[1] == 0 or not forces.shape[0]:
        return None
    loads = np.empty(forces.shape[1])
    for axle in range(forces.shape[1]):  # one axle's steps at a time: no (N, k) copies
        seen = forces[on_span[:, axle], axle]
        if not seen.size or not np.isfinite(seen[0]) or np.any(seen != seen[0]):
            return None
        loads[axle] = seen[0]
    return loads


def _rebuilt(operator, forces, solution, details: dict) -> np.ndarray:
    """The responses the forces give through the bridge model, with the free vibration of a
    beam already vibrating at the first sample (its modal state then goes into ``details``).
    Constant loads (the static method's) are their unit responses weighted: the same filters'
    output to rounding, without running them again."""
    loads = constant_loads(forces, operator.on_span)
    if loads is not None:
        units = operator.unit_responses()  # (N, l, k): one product with its rows of k
        rebuilt = (units.reshape(-1, loads.size) @ loads).reshape(units.shape[:2])
    else:
        rebuilt = operator(fill_gaps(forces, operator.on_span))
    if solution.initial_state is not None:
        displacement, velocity = solution.initial_state
        rebuilt = rebuilt + operator.free_response(displacement, velocity)
        details["initial_modal_state"] = {"displacement": [float(v) for v in displacement],
                                          "velocity": [float(v) for v in velocity]}
    return rebuilt


def _conditioning(operator, solution) -> tuple[np.ndarray, np.ndarray]:
    """(condition number of every step's load matrix, steps the method left ill-conditioned):
    the method's own where it says them."""
    condition = (solution.condition_numbers if solution.condition_numbers is not None
                 else step_condition_numbers(operator))
    ill = (solution.ill_conditioned if solution.ill_conditioned is not None
           else np.zeros(condition.size, dtype=bool))
    return condition, ill


#: identify() of a scenario cuts its record into windows (identify.windows) when solving it at
#: once would need more than this (bytes; the smoother's covariances, N (2n + k)^2 doubles
#: twice, dominate) and the vehicles do not all share one window
IDENTIFY_MEMORY = 256e6


def wants_windows(scenario: Scenario, record: Record, windowed: bool | None) -> bool:
    """Whether :func:`identify_record` tries windows (identify.windows) for this record:
    when told to (``windowed`` True), or, with ``windowed`` None, when solving it at once
    would need more than IDENTIFY_MEMORY."""
    if windowed is not None:
        return bool(windowed)
    return one_shot_memory(record.time.size, scenario.bridge.modes, scenario.axles,
                           scenario.sensors.count) > IDENTIFY_MEMORY


def one_shot_memory(samples: int, modes: int, axles: int, sensors: int) -> float:
    """Bytes an identification of the whole record at once needs, roughly: the smoother's
    filtered and predicted covariances, N (2n + k)^2 doubles each, and the unit responses and
    observation rows, a few N l (k + 2n), for N samples, n modes, k axles, l sensors."""
    size = 2 * modes + axles
    return 8.0 * samples * (2 * size * size + 4 * sensors * size)


def _let_settle(cuts, time) -> None:
    """The bridge rings on after the last vehicle of a window: each window ends SETTLE_TIME
    (s) later, at most where the next one starts; the first starts with the record if it is
    that close to it."""
    for window, following in zip(cuts, [*cuts[1:], None], strict=True):
        limit = time[-1] if following is None else max(window.end, following.start)
        window.end = min(window.end + SETTLE_TIME, limit)
    if cuts[0].start - time[0] <= SETTLE_TIME:
        cuts[0].start = time[0]


def identify_in_windows(scenario: Scenario, record: Record, method: str, lowpass,
                        filter_target: str, group_spacing: float,
                        settings: dict, held_levels: dict | None = None
                        ) -> Identification | None:
    """:func:`identify` of many vehicles, window by window (identify.windows.windows).

    Each vehicle's forces, weights and bands come from the window that holds its whole
    crossing, with the vehicles partly in it as unknowns and the bridge's modal state at the
    window's start estimated unless it is at rest; the rebuilt responses, condition numbers
    and ill-conditioned flags of every sample come from the window in which it is most
    central.

    Parameters
    ----------
    scenario, record, method, lowpass, filter_target, group_spacing
        As for :func:`movingforce.identification` (``group_spacing`` in m).
    settings : dict
        The method's options, resolved (defaults filled in).
    held_levels : dict, optional
        Noise levels for the first window to test (as :func:`identify_record`); every later
        window tests those of the window before.

    Returns
    -------
    Identification or None
        With ``details["windows"]``: start and end (s), reported vehicles (from 1) and
        largest residual of each window. None when one window holds every vehicle.
    """
    span = scenario.bridge.span
    time = np.asarray(record.time, dtype=float)
    values = np.asarray(record.values, dtype=float)
    layouts = [v.layout for v in scenario.vehicles]
    # a deck's vehicles keep their lanes and wheel lines in every window
    detected = [replace(DetectedVehicle.from_layout(i, v.layout), lane=v.lane,
                        wheel_lines=v.wheel_lines) for i, v in enumerate(scenario.vehicles)]
    cuts = windows(detected, span, -np.inf, np.inf)
    if len(cuts) <= 1:
        return None
    spec = get_method(method)
    first_column = np.concatenate([[0], np.cumsum([x.axles for x in layouts])[:-1]])
    samples, axles = time.size, int(sum(x.axles for x in layouts))
    forces = np.full((samples, axles), np.nan)
    std = None
    weights = np.full(axles, np.nan)
    rebuilt = np.zeros_like(values)
    condition = np.full(samples, np.nan)
    ill = np.zeros(samples, dtype=bool)
    centrality = np.full(samples, -np.inf)
    summary, result = [], None
    _let_settle(cuts, time)
    for number, window in enumerate(cuts):
        start, end = max(window.start, time[0]), min(window.end, time[-1])
        rows = np.flatnonzero((time >= start - 1e-9) & (time <= end + 1e-9))
        reported = {id(v) for v in window.report}
        members = [v if id(v) in reported else axles_inside(v, span, time[rows[0]], time[rows[-1]])
                   for v in window.vehicles]
        members = [v for v in members if v is not None]
        local = with_detected(scenario, members)
        options = dict(settings)
        if "at_rest" in spec.option_names and (number > 0 or options["at_rest"] is None):
            options["at_rest"] = window.at_rest if number > 0 else None
        piece = Record(time[rows], values[rows], record.names, record.quantity)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="the record covers",
                                    category=MovingForceWarning)
            result = identify_record(local, piece, method=method, lowpass=lowpass,
                              filter_target=filter_target, group_spacing=group_spacing,
                              options=options, windowed=False, held_levels=held_levels)
        held_levels = result.details.get("noise_levels", held_levels)
        column = 0
        for vehicle in members:
            taken = slice(column, column + vehicle.axles)
            column += vehicle.axles
            if id(vehicle) not in reported:
                continue
            target = slice(first_column[vehicle.index],
                           first_column[vehicle.index] + vehicle.axles)
            forces[rows, target] = result.forces[:, taken]
            weights[target] = result.axle_weights[taken]
            if result.force_std is not None:
                std = np.full((samples, axles), np.nan) if std is None else std
                std[rows, target] = result.force_std[:, taken]
        margin = np.minimum(time[rows] - time[rows[0]], time[rows[-1]] - time[rows])
        better = margin > centrality[rows]
        chosen = rows[better]
        centrality[chosen] = margin[better]
        rebuilt[chosen] = result.rebuilt[better]
        condition[chosen] = result.condition_numbers[better]
        ill[chosen] = result.ill_conditioned[better]
        summary.append({"start": float(time[rows[0]]), "end": float(time[rows[-1]]),
                        "vehicles": [v.index + 1 for v in window.report],
                        "max_residual": float(np.max(result.residuals))})
    on_span = np.concatenate([scenario.bridge.on_span(x.axle_positions(time)) for x in layouts],
                             axis=1)
    positions = np.asarray(scenario.sensors.positions)
    residuals, noise = residual_fractions(values, rebuilt)
    return Identification(
        method=result.method, time=time, forces=np.where(on_span, forces, np.nan),
        axle_weights=weights, weights_from=result.weights_from, options=dict(settings),
        condition_numbers=condition, ill_conditioned=ill, rebuilt=rebuilt,
        residuals=residuals, noise_fractions=noise,
        misfits=graded_misfits(scenario, values, residuals, noise),
        lowpass_hz=result.lowpass_hz,
        lowpass_target=result.lowpass_target, on_span=on_span,
        sensor_names=tuple(scenario.sensors.names),
        rebuilt_sensor_index=int(np.argmin(np.abs(positions - 0.5 * span))),
        details={"windows": summary}, force_std=std,
        groups=numbered(axle_groups(layouts, group_spacing)))
