"""Zero-phase low-pass filtering of records and force histories (the paper's LOADID filter)."""

from __future__ import annotations

import functools

import numpy as np

from ..errors import IdentificationError

#: Butterworth order of the low-pass (applied forward and backward: twice this in effect).
FILTER_ORDER = 4


def check_cutoff(cutoff_hz: float, sampling_rate: float) -> None:
    """Refuse a cut-off (Hz) that is not strictly between 0 and the Nyquist frequency."""
    nyquist = 0.5 * sampling_rate
    if not 0 < cutoff_hz < nyquist:
        raise IdentificationError(
            f"lowpass cut-off must be between 0 and the Nyquist frequency ({nyquist:g} Hz), "
            f"got {cutoff_hz:g} Hz"
        )


def lowpass_filter(values: np.ndarray, cutoff_hz: float, sampling_rate: float) -> np.ndarray:
    """Zero-phase Butterworth low-pass (order 4, forward and backward) along axis 0.

    Parameters
    ----------
    values : (N, ...) samples, any unit.
    cutoff_hz : cut-off frequency, Hz (0 < cut-off < Nyquist).
    sampling_rate : Hz.

    NaN gaps are respected: every finite run of samples is filtered on its own (a short
    run with a shorter edge padding); a gapless record of no more samples than the filter's
    edge padding (15) raises IdentificationError.
    """
    check_cutoff(cutoff_hz, sampling_rate)
    nyquist = 0.5 * sampling_rate
    sos = _butterworth(float(cutoff_hz / nyquist)).copy()  # scipy writes through its views
    values = np.asarray(values, dtype=float)
    if np.all(np.isfinite(values)):
        # sosfiltfilt's own edge padding, which the record must be longer than
        padlen = 3 * (2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum()))
        if values.shape[0] <= padlen:
            raise IdentificationError(
                f"lowpass: the zero-phase filter needs more than {padlen} samples, the record "
                f"has {values.shape[0]} (use lowpass 'none', or a longer record)")
        from .zero_phase import zero_phase

        return zero_phase(sos, _steady_state(float(cutoff_hz / nyquist)), values, padlen)
    from scipy import signal  # scipy.signal pulls in scipy.stats: import it only when used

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


@functools.lru_cache(maxsize=64)
def _steady_state(normalised_cutoff: float) -> np.ndarray:
    """The sections' steady state per unit input (scipy.signal.sosfilt_zi, (s, 2)): each
    pass of the zero-phase filter starts from it times its first sample, as sosfiltfilt's."""
    from scipy import signal

    steady = signal.sosfilt_zi(_butterworth(normalised_cutoff))
    steady.setflags(write=False)
    return steady


@functools.lru_cache(maxsize=64)
def _butterworth(normalised_cutoff: float) -> np.ndarray:
    """The low-pass's second-order sections at a cut-off (fraction of Nyquist), designed once
    (read-only): a search filters many records at the same cut-off."""
    from scipy import signal

    sos = signal.butter(FILTER_ORDER, normalised_cutoff, output="sos")
    sos.setflags(write=False)
    return sos


def resolve_lowpass(lowpass_hz, sampling_rate: float,
                    default_fraction: float | None) -> float | None:
    """The user's choice (Hz, "default", None/"none") as a cut-off in Hz, or None.

    ``default_fraction`` is what "default" means, as a fraction of the Nyquist frequency
    (None: no filter), a property of the identification method.
    """
    if lowpass_hz is None or (isinstance(lowpass_hz, str) and lowpass_hz.lower() == "none"):
        return None
    if isinstance(lowpass_hz, str):
        if lowpass_hz.lower() != "default":
            raise IdentificationError(
                f"lowpass must be a frequency in Hz, 'default' or 'none', got {lowpass_hz!r}"
            )
        return None if default_fraction is None else default_fraction * 0.5 * sampling_rate
    if isinstance(lowpass_hz, bool) or not isinstance(lowpass_hz, int | float | np.number):
        raise IdentificationError(
            f"lowpass must be a frequency in Hz, 'default' or 'none', got {lowpass_hz!r}")
    return float(lowpass_hz)
