"""Timing helper shared by the benchmarks: ratios come from runs in the same process."""

from __future__ import annotations

import time

import numpy as np


def median_time(function, repeats: int):
    """Median wall time (s) of ``repeats`` calls, and the last call's result."""
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), result
