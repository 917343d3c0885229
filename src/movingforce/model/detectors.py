"""Axle detectors on the road (piezo strips, tape switches): the signals they give.

Each axle crossing a detector makes a short pulse whose height is proportional to the axle's
weight; the logger adds a slow baseline drift and noise. Field processing finds vehicles in
such signals (:mod:`movingforce.field.axle_detection`); the simulator writes them.
"""

from __future__ import annotations

import numpy as np

#: Simulated pulse amplitude per newton of axle weight (a piezo strip: volts per 10 kN).
VOLTS_PER_NEWTON = 1e-4


def simulate_signals(axle_sensors, layouts, weights, time, seed=0) -> np.ndarray:
    """(N, 2) detector signals: a Hann pulse per axle hit, slow baseline drift and noise.

    Each pulse lasts ``contact_length / speed`` and its height is proportional to the axle's
    static weight; the noise is ``noise_percent`` of the mean pulse height, the drift 20% of it.
    ``seed``: an integer or a sequence of them (numpy's SeedSequence entropy).
    """
    rng = np.random.default_rng([*np.atleast_1d(seed).tolist(), 8608])
    time = np.asarray(time, dtype=float)
    signals = np.zeros((time.size, 2))
    heights = []
    for layout, axle_weights in zip(layouts, weights, strict=True):
        width = axle_sensors.contact_length / layout.speed
        at = np.column_stack([layout.times_at(x) for x in axle_sensors.positions])  # (k, 2)
        for hits, weight in zip(at, axle_weights, strict=True):
            height = VOLTS_PER_NEWTON * abs(weight)
            heights.append(height)
            for s, hit in enumerate(hits):
                phase = (time - hit) / width
                inside = np.abs(phase) < 0.5
                signals[inside, s] += height * np.cos(np.pi * phase[inside]) ** 2
    reference = float(np.mean(heights)) if heights else 1.0
    drift = 0.2 * reference * np.sin(2 * np.pi * 0.05 * time[:, None] + rng.uniform(0, 6.3, 2))
    noise = axle_sensors.noise_percent / 100 * reference * rng.standard_normal(signals.shape)
    return signals + drift + noise
