"""Resampling a record down to the band the identifying model resolves.

A model of n modes sees nothing of the record above its top mode but noise, and a 1 kHz
record of a bridge whose top modelled mode is at 60 Hz carries ten times the samples the
model needs. ``[record] resample`` ("default", "off", "auto", or a rate in Hz; "default" is
the method's ``default_resample``: "auto" for the smoother, "off" for the others) has the
identification frame (frame.identify_record) run the method on the record low-passed and
decimated by an integer factor; the forces, rebuilt responses and residuals are then given
on the record's own time axis again (see :func:`to_record_axis`).

The band kept (:func:`band_edge`) is ``RESAMPLE_MARGIN`` times the larger of the top
modelled mode and the axle-passage rate (fastest vehicle over its shortest axle spacing:
the rate at which axles pass a gauge, the static correction's kinks repeating at it). "auto"
takes the largest integer factor whose new Nyquist frequency is at least
``NYQUIST_MARGIN`` times that band edge (none when the record is already that slow).

The anti-alias filter is a linear-phase FIR (:func:`anti_alias_filter`: Kaiser-windowed
``firwin``, its gain within ``PASSBAND_RIPPLE`` of 1 up to the band edge and at most
``PASSBAND_RIPPLE`` above the new Nyquist frequency), applied with its delay compensated
(``scipy.signal.resample_poly``), so the band passes with neither phase shift nor droop; an
IIR decimator (``scipy.signal.decimate``) bends the phase near its cut-off.

The measurement noise is read off the record as sampled (:func:`resampled_noise_variances`):
the filter leaves the noise's spectral density in the band unchanged and removes it above,
so the white noise the identifying model assumes at the new rate is the record's noise
variance over the factor (the same density over the new, narrower Nyquist band). The fourth
differences that estimate it (observations.noise_variances) weigh the top of the band most
and would read the filtered record's noise where the filter has cut it: on Table 1's bridge,
1 kHz to 250 Hz, a quarter of its level in the band, and the smoother then fits forces to
the noise as if it were four times more precise.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from ..errors import IdentificationError
from ..model.measure import Record

#: The band kept is this many times the larger of the top modelled mode and the axle-passage
#: rate, Hz.
RESAMPLE_MARGIN = 1.5
#: "auto" keeps the new Nyquist frequency at least this many times the band edge (the FIR's
#: transition band lies between them).
NYQUIST_MARGIN = 2.0
#: Largest deviation of the anti-alias filter's gain from 1 over the band, and its largest
#: gain above the new Nyquist frequency.
PASSBAND_RIPPLE = 1e-3


def band_edge(scenario) -> float:
    """Hz, the top of the band the identifying model resolves (see the module)."""
    top_mode = float(np.max(scenario.bridge.frequencies))
    passage = 0.0
    for vehicle in scenario.vehicles:
        offsets = np.asarray(vehicle.layout.axle_offsets, dtype=float)
        if offsets.size > 1:
            spacing = float(np.min(np.diff(np.sort(offsets))))
            if spacing > 0:
                passage = max(passage, float(vehicle.layout.speed) / spacing)
    return RESAMPLE_MARGIN * max(top_mode, passage)


def resample_factor(setting, scenario, rate: float, default: str = "off") -> int:
    """The integer decimation factor of a ``[record] resample`` setting for a record sampled
    at ``rate`` Hz: 1 for "off" (or a record already slow enough for "auto"); "default" is
    ``default`` (the method's ``default_resample``).

    A rate in Hz must divide the record's rate (within 1e-6) and keep the band edge
    (:func:`band_edge`) below its Nyquist frequency: IdentificationError otherwise.
    """
    if setting == "default":
        setting = default
    if setting in (None, "off"):
        return 1
    edge = band_edge(scenario)
    if setting == "auto":
        return max(1, math.floor(rate / (2.0 * NYQUIST_MARGIN * edge)))
    target = float(setting)
    factor = round(rate / target)
    if factor < 1 or abs(rate / factor - target) > 1e-6 * target:
        raise IdentificationError(
            f"record.resample = {target:g} Hz must divide the record's sampling rate "
            f"{rate:g} Hz by a whole number (e.g. {rate / max(2, factor):g} Hz)")
    if rate / factor <= 2.0 * edge:
        raise IdentificationError(
            f"record.resample = {target:g} Hz: its Nyquist frequency {target / 2:g} Hz is "
            f"below the band the model resolves, {edge:.3g} Hz (top mode or axle passage "
            f"x {RESAMPLE_MARGIN:g}); use 'auto' or a higher rate")
    return factor


def anti_alias_filter(rate: float, factor: int, edge: float) -> np.ndarray:
    """Taps of the linear-phase low-pass FIR run before keeping every ``factor``-th sample
    of a record at ``rate`` Hz: gain within PASSBAND_RIPPLE of 1 up to ``edge`` Hz, at most
    PASSBAND_RIPPLE from the new Nyquist frequency ``rate / (2 factor)`` up (Kaiser design).
    Kept per rate, factor and edge (read-only): every window of a record has the same."""
    # a rate measured off a time axis differs from its nominal value in the last digits
    key = (float(f"{rate:.9g}"), int(factor), float(f"{edge:.12g}"))
    with _filters_lock:
        taps = _filters.get(key)
    if taps is None:
        taps = _designed(*key)
        taps.setflags(write=False)
        with _filters_lock:
            if len(_filters) >= FILTERS_KEPT:
                _filters.pop(next(iter(_filters)))
            _filters[key] = taps
    return taps


#: Anti-alias filters kept (anti_alias_filter), one per rate, factor and band edge.
FILTERS_KEPT = 16
_filters: dict = {}
_filters_lock = threading.Lock()  # a Dask worker may identify in several threads


def _designed(rate: float, factor: int, edge: float) -> np.ndarray:
    from scipy import signal

    nyquist = 0.5 * rate / factor
    if not edge < nyquist:
        raise IdentificationError(
            f"resampling to {rate / factor:g} Hz would cut the band up to {edge:.3g} Hz")
    # Kaiser's formulas for half the ripple, then the response checked on a fine grid and
    # the filter lengthened until it holds (the formulas are estimates)
    ripple_db = -20.0 * math.log10(0.5 * PASSBAND_RIPPLE)
    count, beta = signal.kaiserord(ripple_db, (nyquist - edge) / (0.5 * rate))
    band = np.linspace(0.0, edge, 256)
    stop = np.linspace(nyquist, 0.5 * rate, 1024)
    for _ in range(20):
        count += 1 - count % 2  # odd: a whole-sample delay, compensated exactly
        taps = signal.firwin(count, 0.5 * (edge + nyquist), window=("kaiser", beta), fs=rate)
        passing = np.abs(signal.freqz(taps, worN=band, fs=rate)[1])
        leaking = np.abs(signal.freqz(taps, worN=stop, fs=rate)[1])
        if np.max(np.abs(passing - 1)) <= PASSBAND_RIPPLE and np.max(leaking) <= PASSBAND_RIPPLE:
            return taps
        count = int(1.2 * count) + 2
    raise IdentificationError(f"no anti-alias filter meets {PASSBAND_RIPPLE:g} for a band to "
                              f"{edge:.3g} Hz below a Nyquist frequency of {nyquist:g} Hz")


def resample_record(record: Record, factor: int, edge: float) -> Record:
    """The record low-passed (:func:`anti_alias_filter`) and decimated by ``factor``:
    samples ``0, factor, 2 factor, ...`` of the record's time axis."""
    if factor == 1:
        return record
    from scipy import signal

    time = np.asarray(record.time, dtype=float)
    rate = (time.size - 1) / (time[-1] - time[0])
    taps = anti_alias_filter(rate, factor, edge)
    # "line" padding: the ends are extended by the line through the first and last samples,
    # not by zeros, so an offset or a vehicle on the span at an end rings no transient
    values = signal.resample_poly(np.asarray(record.values, dtype=float), 1, factor,
                                  axis=0, window=taps, padtype="line")
    kept = time[::factor]
    from dataclasses import replace
    return replace(record, time=kept, values=values[:kept.size])


def resampled_noise_variances(values: np.ndarray, factor: int) -> np.ndarray:
    """(M, l) per-sample white-noise variance of every channel at the rate of
    :func:`resample_record` with ``factor``, SI units squared, from the record's values
    (N, l) as sampled: their noise variance (observations.noise_variances) at the kept
    samples, over ``factor``: the noise's spectral density in the band kept, spread as
    white noise over the new Nyquist band (see the module)."""
    from .observations import noise_variances

    return noise_variances(np.asarray(values, dtype=float))[::factor] / factor


#: Records brought to the band kept (:func:`on_band`), by a digest of their time and values;
#: a record larger than BAND_BYTES (bytes of values: a minute at 1 kHz on 30 channels; a
#: window is a few hundred kB) is not kept, so what stays after a call is bounded.
BANDS_KEPT = 2
BAND_BYTES = 16e6
_bands: dict = {}
_bands_lock = threading.Lock()


def on_band(record: Record, factor: int, edge: float):
    """(:func:`resample_record`, :func:`resampled_noise_variances` of its values): the record
    on the band kept and its white-noise variances there, kept (read-only) for the last few
    records by a digest of their time and values - the frame and the kinematics check of a
    window, and every round of a refinement, bring the same record down."""
    import hashlib

    time = np.ascontiguousarray(record.time, dtype=float)
    values = np.ascontiguousarray(record.values, dtype=float)
    if factor == 1 or values.nbytes > BAND_BYTES:
        return (resample_record(record, factor, edge),
                resampled_noise_variances(values, factor))
    digest = hashlib.blake2b(time.tobytes(), digest_size=16)
    digest.update(values.tobytes())
    key = (digest.hexdigest(), values.shape, int(factor), float(edge))
    with _bands_lock:
        entry = _bands.get(key)
    if entry is None:
        band = resample_record(record, factor, edge)
        entry = (np.asarray(band.time), np.asarray(band.values),
                 resampled_noise_variances(values, factor))
        for array in entry:
            array.setflags(write=False)
        with _bands_lock:
            while len(_bands) >= BANDS_KEPT:
                _bands.pop(next(iter(_bands)))
            _bands[key] = entry
    from dataclasses import replace

    return replace(record, time=entry[0], values=entry[1]), entry[2]


def to_record_axis(time: np.ndarray, coarse_time: np.ndarray, values):
    """``values`` (M, ...) given at ``coarse_time`` linearly interpolated onto ``time`` (N,)
    (the same first sample, a whole multiple of its interval); None stays None.

    Each column is interpolated between its finite values; a sample whose nearest coarse
    sample is NaN inside the column's run of finite values (a step the method left empty)
    stays NaN, while one beyond the column's first or last finite value takes that value (an
    axle entering between two coarse samples): the caller masks what is off the span.
    """
    if values is None:
        return None
    values = np.asarray(values, dtype=float)
    flat = values.reshape(values.shape[0], -1)
    out = np.full((time.size, flat.shape[1]), np.nan)
    nearest = np.clip(np.rint((time - coarse_time[0]) / (coarse_time[1] - coarse_time[0])),
                      0, coarse_time.size - 1).astype(int)
    for c in range(flat.shape[1]):
        finite = np.flatnonzero(np.isfinite(flat[:, c]))
        if finite.size == 0:
            continue
        out[:, c] = np.interp(time, coarse_time[finite], flat[finite, c])
        inside = (nearest >= finite[0]) & (nearest <= finite[-1])
        out[inside & ~np.isfinite(flat[nearest, c]), c] = np.nan
    return out.reshape((time.size, *values.shape[1:]))


def nearest_on_record_axis(time: np.ndarray, coarse_time: np.ndarray, values):
    """``values`` (M, ...) at ``coarse_time`` taken at the nearest coarse sample of every
    sample of ``time`` (condition numbers, flags)."""
    if values is None:
        return None
    nearest = np.clip(np.rint((time - coarse_time[0]) / (coarse_time[1] - coarse_time[0])),
                      0, coarse_time.size - 1).astype(int)
    return np.asarray(values)[nearest]
