"""Measurements: a record of sensor responses, and the noise models that pollute them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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

    @property
    def sampling_rate(self) -> float:
        """Samples per second, Hz."""
        return (self.time.size - 1) / (self.time[-1] - self.time[0])


def add_noise(values, *, noise_percent=0.0, rms_noise_percent=0.0, seed=0) -> np.ndarray:
    """Pollute responses with seeded Gaussian noise.

    ``noise_percent`` is the paper's eq. 23, ``x (1 + E_p / 100 * N(0, 1))`` sample by sample;
    ``rms_noise_percent`` adds ``p / 100 * rms(channel) * N(0, 1)`` to every channel. Both may be
    given; the same seed gives the same noise.
    """
    values = np.asarray(values, dtype=float)
    rng = np.random.default_rng(seed)
    noisy = values.copy()
    if noise_percent:
        noisy = noisy * (1.0 + noise_percent / 100.0 * rng.standard_normal(values.shape))
    if rms_noise_percent:
        rms = np.sqrt(np.mean(values**2, axis=0))
        noisy = noisy + rms_noise_percent / 100.0 * rms * rng.standard_normal(values.shape)
    return noisy


def measure(time, responses, sensors, *, noise_percent=0.0, rms_noise_percent=0.0, seed=0):
    """A :class:`Record` of the sensors' responses with the given noise."""
    return Record(
        time=np.asarray(time, dtype=float),
        values=add_noise(
            responses, noise_percent=noise_percent, rms_noise_percent=rms_noise_percent, seed=seed
        ),
        names=tuple(sensors.names),
        quantity=sensors.quantity,
    )
