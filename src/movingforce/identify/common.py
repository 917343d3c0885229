"""The shared frame of every identification method: input checks, filtering, result type."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from ..errors import IdentificationError, RecordError
from ..files import check_time
from ..measure import Record
from ..operator import MovingForceOperator
from ..scenario import Scenario

#: Steps whose load matrix has a condition number above this are left empty (NaN) by default.
#: The condition number is relative to the best-placed single axle (see interpretive.py).
DEFAULT_CONDITION_LIMIT = 20.0
#: Settings each method takes in ``identify(..., options={...})``.
METHOD_OPTIONS = {"static": {"at_rest"}, "smoother": {"force_noise", "at_rest"},
                  "tikhonov": {"order", "parameter_choice", "around_static"}}
#: The paper's filter: a cut-off at 10% of the Nyquist frequency.
DEFAULT_LOWPASS_FRACTION = 0.10
FILTER_ORDER = 4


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
    condition_numbers : (N,) condition number of each step's load matrix (NaN: no axle on).
    ill_conditioned : (N,) True where a step was left empty for its condition number.
    rebuilt : (N, l) responses rebuilt from the identified forces through the forward model
        (computed on access from the modal coordinates ``rebuilt_modal`` and ``observation``,
        see MovingForceOperator.stacked_modal).
    residuals : (l,) relative RMS difference between measured and rebuilt responses per sensor.
    lowpass_hz : cut-off of the zero-phase low-pass filter, Hz, or None.
    lowpass_target : "responses", "forces" or None.
    on_span : (N, k) True where the axle is on the span.
    force_std : (N, k) posterior standard deviation of the forces, N (smoother), or None.
    """

    method: str
    time: np.ndarray
    forces: np.ndarray
    axle_weights: np.ndarray
    condition_numbers: np.ndarray
    ill_conditioned: np.ndarray
    rebuilt_modal: np.ndarray
    observation: np.ndarray
    residuals: np.ndarray
    lowpass_hz: float | None
    lowpass_target: str | None
    on_span: np.ndarray
    sensor_names: tuple[str, ...]
    rebuilt_sensor_index: int = 0
    condition_limit: float | None = None
    extra: dict = field(default_factory=dict)
    force_std: np.ndarray | None = None

    @property
    def rebuilt(self) -> np.ndarray:
        """(N, l) responses rebuilt from the identified forces, SI units."""
        return self.rebuilt_modal @ self.observation.T

    @property
    def gross_weight(self) -> float:
        return float(np.sum(self.axle_weights))

    @property
    def lowpass_label(self) -> str:
        if self.lowpass_hz is None:
            return "none"
        return f"{self.lowpass_hz:g} Hz on {self.lowpass_target}"

    def summary(self) -> dict:
        """A JSON-ready summary (SI units)."""
        return {
            "method": self.method,
            "axle_weights": [float(w) for w in self.axle_weights],
            "gross_weight": self.gross_weight,
            "lowpass_hz": self.lowpass_hz,
            "lowpass_target": self.lowpass_target,
            "residuals": dict(zip(self.sensor_names, map(float, self.residuals), strict=True)),
            "max_residual": float(np.max(self.residuals)),
            "ill_conditioned_steps": int(self.ill_conditioned.sum()),
            "condition_limit": self.condition_limit,
            "max_condition_number": float(np.nanmax(self.condition_numbers))
            if np.isfinite(self.condition_numbers).any() else None,
            "samples": int(self.time.size),
            **self.extra,
        }


def lowpass_filter(values: np.ndarray, cutoff_hz: float, sampling_rate: float) -> np.ndarray:
    """Zero-phase Butterworth low-pass (order 4, forward and backward) along axis 0.

    NaN gaps are respected: every finite run of samples is filtered on its own.
    """
    nyquist = 0.5 * sampling_rate
    if not 0 < cutoff_hz < nyquist:
        raise IdentificationError(
            f"lowpass cut-off must be between 0 and the Nyquist frequency ({nyquist:g} Hz), "
            f"got {cutoff_hz:g} Hz"
        )
    sos = signal.butter(FILTER_ORDER, cutoff_hz / nyquist, output="sos")
    values = np.asarray(values, dtype=float)
    if np.all(np.isfinite(values)):
        return signal.sosfiltfilt(sos, values, axis=0)
    out = np.full_like(values, np.nan)
    columns = values.reshape(values.shape[0], -1)
    flat = out.reshape(values.shape[0], -1)
    for c in range(columns.shape[1]):
        finite = np.isfinite(columns[:, c])
        edges = np.flatnonzero(np.diff(np.concatenate([[0], finite.astype(int), [0]])))
        for start, stop in zip(edges[::2], edges[1::2], strict=True):
            run = columns[start:stop, c]
            padlen = min(3 * (2 * sos.shape[0] + 1), run.size - 1)
            flat[start:stop, c] = signal.sosfiltfilt(sos, run, padlen=max(padlen, 0)) \
                if run.size > 1 else run
    return out


def resolve_lowpass(lowpass_hz, sampling_rate: float, default_on: bool) -> float | None:
    """Turn the user's choice (Hz, "default", None/"none") into a cut-off in Hz or None."""
    if lowpass_hz is None or (isinstance(lowpass_hz, str) and lowpass_hz.lower() == "none"):
        return None
    if isinstance(lowpass_hz, str):
        if lowpass_hz.lower() != "default":
            raise IdentificationError(
                f"lowpass must be a frequency in Hz, 'default' or 'none', got {lowpass_hz!r}"
            )
        return DEFAULT_LOWPASS_FRACTION * 0.5 * sampling_rate if default_on else None
    return float(lowpass_hz)


def check_record(scenario: Scenario, record: Record) -> float:
    """Check a record against its scenario; return the sampling interval (s)."""
    if tuple(record.names) != tuple(scenario.sensors.names):
        raise RecordError(
            f"record columns {list(record.names)} do not match the scenario's sensors "
            f"{list(scenario.sensors.names)}"
        )
    if record.quantity != scenario.sensors.quantity:
        raise RecordError(
            f"record holds {record.quantity}, the scenario's sensors measure "
            f"{scenario.sensors.quantity}"
        )
    values = np.asarray(record.values, dtype=float)
    if values.shape != (record.time.size, scenario.sensors.count):
        raise RecordError(
            f"record values have shape {values.shape}, expected "
            f"({record.time.size}, {scenario.sensors.count})"
        )
    interval = check_time(np.asarray(record.time, dtype=float), "record")
    if not np.all(np.isfinite(values)):
        row = np.argwhere(~np.isfinite(values))[0, 0]
        raise RecordError(f"record has an empty or NaN sample at t = {record.time[row]:.6g} s")
    end = scenario.crossing_end()
    first_entry = min(v.layout.entry_time for v in scenario.vehicles)
    if record.time[-1] < end - 0.5 * interval or record.time[0] > first_entry + 0.5 * interval:
        raise RecordError(
            f"record covers {record.time[0]:.4g} to {record.time[-1]:.4g} s but the crossing "
            f"lasts from {first_entry:.4g} to {end:.4g} s (first axle in, last axle out); "
            "check speed, entry_time and axle_offsets"
        )
    return interval


def check_layout(scenario: Scenario) -> None:
    """Every mode of the model must be seen by some sensor (none is on a node of all)."""
    matrices = scenario.sensors.matrices(scenario.bridge)
    seen = np.abs(matrices).sum(axis=(0, 1))
    blind = seen < 1e-9 * seen.max()
    if blind.any():
        raise IdentificationError(
            f"the sensors cannot see mode {int(np.argmax(blind)) + 1}: every sensor is on a "
            "node of it; move a sensor or use fewer modes")


def make_operator(scenario: Scenario, record: Record) -> MovingForceOperator:
    return MovingForceOperator(
        beam=scenario.bridge,
        layouts=tuple(v.layout for v in scenario.vehicles),
        time=np.asarray(record.time, dtype=float),
        quantity=scenario.sensors.quantities,
        positions=scenario.sensors.positions,
    )


def fill_for_rebuild(forces: np.ndarray, on_span: np.ndarray) -> np.ndarray:
    """Forces ready for the forward model: gaps on the span interpolated in time, zero off it."""
    filled = np.array(forces, dtype=float)
    index = np.arange(filled.shape[0])
    for axle in range(filled.shape[1]):
        known = np.isfinite(filled[:, axle]) & on_span[:, axle]
        if known.any():
            filled[:, axle] = np.interp(index, index[known], filled[known, axle])
        else:
            filled[:, axle] = 0.0
    return np.where(on_span, filled, 0.0)


def relative_residuals(measured: np.ndarray, modal: np.ndarray, observation: np.ndarray):
    """Relative RMS difference per channel, ||measured - modal Psi^T|| / ||measured||.

    Expanded as ||R||^2 - 2 Psi (R^T V) + Psi (V^T V) Psi^T channel by channel, so the rebuilt
    responses (N x l) are never formed; the expansion loses 0.5 eps (||R|| / residual)^2 of
    relative accuracy, below 1e-8 for any residual above 1e-4 of the signal.
    """
    energy = np.einsum("tl,tl->l", measured, measured)
    cross = np.einsum("ln,ln->l", observation, measured.T @ modal)
    rebuilt = np.einsum("ln,nm,lm->l", observation, modal.T @ modal, observation)
    error = np.sqrt(np.maximum(energy - 2 * cross + rebuilt, 0.0))
    scale = np.sqrt(energy)
    return error / np.where(scale > 0, scale, np.nan)


def identify(
    scenario: Scenario,
    record: Record,
    method: str = "interpretive",
    lowpass="default",
    *,
    filter_target: str = "responses",
    condition_limit: float | None = DEFAULT_CONDITION_LIMIT,
    raw: bool = False,
    options: dict | None = None,
) -> Identification:
    """Identify the axle forces of the scenario's vehicles from a record.

    Parameters
    ----------
    scenario : Scenario
        Bridge, sensors and the axle layout (speed, offsets, entry time) of every vehicle; the
        vehicle model is not used.
    record : Record
        Measured responses, uniformly sampled, covering the whole crossing.
    method : {"smoother", "tikhonov", "interpretive", "static"}
    lowpass : float, "default" or None
        Cut-off (Hz) of a zero-phase low-pass filter. "default": 10% of the Nyquist frequency
        for the interpretive method (the paper's choice), no filter for the static method.
    filter_target : {"responses", "forces"}
        Filter the measured responses before identification (the paper) or the identified forces.
    condition_limit : float or None
        Steps whose load matrix is worse conditioned are left empty (NaN). None keeps every step.
    raw : bool
        The paper's behaviour: keep every step however ill-conditioned (same as
        ``condition_limit=None``).
    options : dict, optional
        Method settings: tikhonov ``order`` (0 or 1, default 1), ``parameter_choice``
        ("gcv" or "lcurve"), ``around_static`` (bool, default True); smoother
        ``force_noise`` (N^2 per step, default: maximum likelihood); static and smoother
        ``at_rest`` (bool, the bridge at rest at the first sample; default: when no axle is on
        it then; when not, its modal state there is estimated too).

    Returns
    -------
    Identification
    """
    from . import interpretive, smoother, static, tikhonov

    solvers = {"static": static.solve, "interpretive": interpretive.solve,
               "smoother": smoother.solve, "tikhonov": tikhonov.solve}
    allowed = METHOD_OPTIONS.get(method, set())
    options = dict(options or {})
    if set(options) - allowed:
        raise IdentificationError(
            f"method {method!r} takes no option {sorted(set(options) - allowed)[0]!r}"
            + (f" (options: {', '.join(sorted(allowed))})" if allowed else ""))
    if method not in solvers:
        raise IdentificationError(
            f"unknown method {method!r} (choose from {', '.join(solvers)})"
        )
    if filter_target not in ("responses", "forces"):
        raise IdentificationError(
            f"filter_target must be 'responses' or 'forces', got {filter_target!r}"
        )
    if condition_limit is not None and not condition_limit > 0:
        raise IdentificationError(f"condition_limit must be positive, got {condition_limit!r}")
    interval = check_record(scenario, record)
    check_layout(scenario)
    cutoff = resolve_lowpass(lowpass, 1.0 / interval, default_on=method == "interpretive")
    operator = make_operator(scenario, record)
    measured = np.asarray(record.values, dtype=float)
    response_filter = None
    if cutoff is not None and filter_target == "responses":
        def response_filter(values):
            return lowpass_filter(values, cutoff, 1.0 / interval)
    limit = None if raw else condition_limit
    solution = solvers[method](scenario, operator, measured, interval, limit, response_filter,
                               **options)
    forces, weights, condition, ill, extra = solution[:5]
    force_std = solution[5] if len(solution) > 5 else None
    if cutoff is not None and filter_target == "forces":
        forces = lowpass_filter(forces, cutoff, 1.0 / interval)
        forces = np.where(operator.on_span, forces, np.nan)
        # the weights stay the solver's: a low-pass leaves the mean of a force unchanged, and
        # the solver's mean already excludes ill-conditioned steps
    rebuilt_modal = operator.stacked_modal(fill_for_rebuild(forces, operator.on_span))
    initial = extra.pop("initial_state", None)
    if initial is not None:  # the beam was already vibrating at the first sample
        rebuilt_modal = rebuilt_modal + operator.stacked_free(*initial)
        extra["initial_modal_state"] = {"displacement": [float(v) for v in initial[0]],
                                        "velocity": [float(v) for v in initial[1]]}
    positions = np.asarray(scenario.sensors.positions)
    return Identification(
        method=method,
        time=np.asarray(record.time, dtype=float),
        forces=forces,
        axle_weights=np.asarray(weights, dtype=float),
        condition_numbers=condition,
        ill_conditioned=ill,
        rebuilt_modal=rebuilt_modal,
        observation=operator.observation,
        residuals=relative_residuals(measured, rebuilt_modal, operator.observation),
        lowpass_hz=cutoff,
        lowpass_target=filter_target if cutoff is not None else None,
        on_span=operator.on_span,
        sensor_names=tuple(scenario.sensors.names),
        rebuilt_sensor_index=int(np.argmin(np.abs(positions - 0.5 * scenario.bridge.span))),
        condition_limit=limit,
        extra=extra,
        force_std=force_std,
    )

