"""Measurements: a record of sensor responses, and the noise models that pollute them."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..errors import RecordError

#: Steps longer than this many median intervals are gaps (refused; ``process`` splits there).
MAX_GAP_INTERVALS = 4.0


def _numbers(values, what: str) -> np.ndarray:
    """``values`` as a float array, or RecordError naming ``what``."""
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise RecordError(f"{what} must be numbers (an array or a list of them)") from None


@dataclass(frozen=True)
class Record:
    """Sampled sensor responses.

    Attributes
    ----------
    time : (N,) s, uniformly spaced.
    values : (N, l) responses in SI units of ``quantity``.
    names : column names, one per sensor.
    quantity : displacement | velocity | acceleration | bending_moment (or "mixed").
    axle_signals : (N, 2) axle-detector signals, or None.
    axle_names : their column names.
    """

    time: np.ndarray
    values: np.ndarray
    names: tuple[str, ...]
    quantity: str
    axle_signals: np.ndarray | None = None
    axle_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Arrays from lists (numpy scalars welcome); shapes checked against each other."""
        time = _numbers(self.time, "record time")
        if time.ndim != 1:
            raise RecordError(f"record time must be one-dimensional, got shape {time.shape}")
        if isinstance(self.names, str):
            raise RecordError("record names must be a sequence of column names, not a string")
        names = tuple(self.names)
        values = _numbers(self.values, "record values")
        if values.ndim == 1 and len(names) == 1:
            values = values[:, None]
        if values.ndim != 2 or values.shape[0] != time.size:
            raise RecordError(f"record values have shape {values.shape}: expected one row per "
                              f"time ({time.size}) and one column per name ({len(names)})")
        if values.shape[1] != len(names):
            raise RecordError(f"record values have {values.shape[1]} columns for "
                              f"{len(names)} names")
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "names", names)
        if self.axle_signals is not None:
            signals = _numbers(self.axle_signals, "record axle_signals")
            if signals.shape != (time.size, len(self.axle_names)):
                raise RecordError(f"record axle_signals have shape {signals.shape}, expected "
                                  f"({time.size}, {len(self.axle_names)}) for axle_names")
            object.__setattr__(self, "axle_signals", signals)
            object.__setattr__(self, "axle_names", tuple(self.axle_names))

    @property
    def sampling_rate(self) -> float:
        """Samples per second, Hz."""
        return (self.time.size - 1) / (self.time[-1] - self.time[0])


def add_noise(values, *, noise_percent=0.0, rms_noise_percent=0.0, seed=0) -> np.ndarray:
    """Pollute responses with seeded Gaussian noise.

    ``noise_percent`` is the paper's eq. 23, ``x (1 + E_p / 100 * N(0, 1))`` sample by sample;
    ``rms_noise_percent`` adds ``p / 100 * rms(channel) * N(0, 1)`` to every channel. Both may be
    given; the same seed (a whole number >= 0) gives the same noise.

    Parameters
    ----------
    values : (N, l) responses, SI units.
    noise_percent, rms_noise_percent : finite, >= 0, percent.
    seed : whole number >= 0.

    Returns
    -------
    (N, l) noisy responses.
    """
    for name, level in (("noise_percent", noise_percent),
                        ("rms_noise_percent", rms_noise_percent)):
        if not (isinstance(level, numbers.Real) and math.isfinite(level) and level >= 0):
            raise RecordError(f"{name} must be a finite number >= 0 percent, got {level!r}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise RecordError(f"seed must be a whole number >= 0, got {seed!r}")
    values = _numbers(values, "responses")
    rng = np.random.default_rng(seed)
    noisy = values.copy()
    if noise_percent:
        noisy = noisy * (1.0 + noise_percent / 100.0 * rng.standard_normal(values.shape))
    if rms_noise_percent:
        rms = np.sqrt(np.mean(values**2, axis=0))
        noisy = noisy + rms_noise_percent / 100.0 * rms * rng.standard_normal(values.shape)
    return noisy


def measure(time, responses, sensors, *, noise_percent=0.0, rms_noise_percent=0.0, seed=0):
    """A :class:`Record` of the sensors' responses with the given noise.

    Parameters
    ----------
    time : (N,) s
    responses : (N, l) responses in SI units, one column per sensor.
    sensors : the scenario's ``Sensors`` (names and quantity).
    noise_percent, rms_noise_percent : percent, see :func:`add_noise`.
    seed : whole number >= 0.

    Raises
    ------
    RecordError
        Non-numeric input, mismatched lengths, or bad noise settings (one line).
    """
    return Record(
        time=time,
        values=add_noise(
            responses, noise_percent=noise_percent, rms_noise_percent=rms_noise_percent, seed=seed
        ),
        names=tuple(sensors.names),
        quantity=sensors.quantity,
    )


def check_time(time: np.ndarray, source: str, lines=None, uniform: bool = True) -> float:
    """Check that sample times are finite, increasing and uniform; return the sampling interval.

    Parameters
    ----------
    time : (N,) s
    source : what to name in messages (a file or "record").
    lines : (N,) int, optional
        File line of each sample, to name in messages (default: the sample number).
    uniform : bool
        Require uniform steps; False (a measured record, resampled by signal_conditioning)
        returns the median step.
    """
    time = np.asarray(time, dtype=float)

    def at(index):
        return f"line {lines[index]}" if lines is not None else f"sample {index + 1}"

    if time.ndim != 1:
        raise RecordError(f"{source}: the time must be one-dimensional, got shape {time.shape}")
    if time.size < 2:
        raise RecordError(f"{source}: a record needs at least two samples")
    if not np.all(np.isfinite(time)):
        bad = int(np.argmax(~np.isfinite(time)))
        raise RecordError(f"{source}: the time at {at(bad)} is empty or not a finite number")
    steps = np.diff(time)
    interval = (time[-1] - time[0]) / (time.size - 1)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0)) + 1
        raise RecordError(f"{source}: time must increase from row to row; it does not at "
                          f"{at(bad)} (t = {time[bad]:.6g} s after {time[bad - 1]:.6g} s)")
    if not uniform:
        return float(np.median(steps))
    worst = np.argmax(np.abs(steps - interval))
    if abs(steps[worst] - interval) > 1e-3 * interval:
        raise RecordError(
            f"{source}: sampling is not uniform (step {steps[worst]:.6g} s at t = "
            f"{time[worst]:.6g} s, {at(worst)}; mean step {interval:.6g} s)"
        )
    return interval


def check_record(scenario, record: Record, uniform: bool = True) -> tuple[float, list[str]]:
    """Check a record against its scenario; return the sampling interval (s) and warnings.

    A record that misses the start or the end of the crossing is identified over what it
    covers, with a warning giving the share covered; one in which an axle is never on the
    span is refused. ``uniform`` False accepts irregular steps (before resampling) and
    returns the median step.
    """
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
    interval = check_time(np.asarray(record.time, dtype=float), "record", uniform=uniform)
    if not np.all(np.isfinite(values)):
        row = np.argwhere(~np.isfinite(values))[0, 0]
        raise RecordError(f"record has an empty or NaN sample at t = {record.time[row]:.6g} s "
                          f"(sample {row + 1})")
    end = scenario.crossing_end()
    first_entry = min(v.layout.entry_time for v in scenario.vehicles)
    start, stop = float(record.time[0]), float(record.time[-1])
    warnings_ = []
    if stop < end - 0.5 * interval or start > first_entry + 0.5 * interval:
        entries = np.concatenate([v.layout.entry_times() for v in scenario.vehicles])
        exits = np.concatenate([v.layout.exit_times(scenario.bridge.span)
                                for v in scenario.vehicles])
        covered = np.minimum(exits, stop) - np.maximum(entries, start)
        if np.any(covered <= interval):
            axle = int(np.argmax(covered <= interval)) + 1
            raise RecordError(
                f"record covers {start:.4g} to {stop:.4g} s but the crossing lasts from "
                f"{first_entry:.4g} to {end:.4g} s (first axle in, last axle out): axle {axle} "
                "is never on the span in the record; check speed, entry_time, axle_offsets "
                "and direction")
        share = float(np.sum(covered) / np.sum(exits - entries))
        warnings_.append(
            f"the record covers {start:.4g} to {stop:.4g} s, the crossing lasts from "
            f"{first_entry:.4g} to {end:.4g} s: identified over what is recorded "
            f"({100 * share:.1f}% of the axles' time on the span)")
    return interval, warnings_


def robust_sigma(values, axis=0):
    """The standard deviation of Gaussian noise estimated from ``values`` robustly: 1.4826
    times the median absolute deviation from the median, along ``axis`` (None: all) - the
    rare spikes, steps or crossings among the samples do not move it."""
    values = np.asarray(values, dtype=float)
    centred = values - np.median(values, axis=axis, keepdims=True)
    return 1.4826 * np.median(np.abs(centred), axis=axis)
