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


def median_times(function, repeats: int):
    """Median wall and process time (s) of ``repeats`` calls, and the last call's result: on
    a shared machine the process time is what the call itself cost, the wall time what it
    took with everyone else running."""
    walls, cpus, result = [], [], None
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        result = function()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return float(np.median(walls)), float(np.median(cpus)), result
