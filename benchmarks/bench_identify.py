"""Time `identify(method="interpretive")` against a plain per-step loop of numpy.linalg.lstsq.

A 60 s record at 1 kHz from 7 moment gauges (the Table 1 bridge, a slow two-axle crossing,
1% noise). The loop does what the paper describes step by step: modal displacements by lstsq
at every sample, central differences, then eq. 4 by lstsq at every sample. `identify` does the
same work batched, plus filtering, condition numbers and the rebuilt responses. Both run on
one core (single-threaded BLAS).

    .venv/bin/python benchmarks/bench_identify.py
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from movingforce import MovingForceOperator, example_scenario, identify, measure

sys.path.insert(0, str(Path(__file__).resolve().parent))
from movingforce.identification.filtering import lowpass_filter
from movingforce.identification.methods.interpretive import modal_derivatives
from movingforce.model.operator import forget_kept_responses
from timing import median_time  # noqa: E402

DURATION = 60.0
RATE = 1000.0


def long_record():
    scenario = example_scenario("table1")
    layout = scenario.vehicle.layout
    speed = (scenario.bridge.span + layout.length) / DURATION
    scenario = scenario.with_changes(
        vehicles=(replace(scenario.vehicle, layout=replace(layout, speed=speed)),))
    t = np.arange(0.0, DURATION + 0.5 / RATE, 1 / RATE)
    operator = MovingForceOperator(scenario.bridge, (scenario.vehicle.layout,), t,
                                   "bending_moment", scenario.sensors.positions)
    forces = np.where(operator.on_span, [42e3, 42e3], 0.0)
    record = measure(t, operator(forces), scenario.sensors, noise_percent=1.0, seed=0)
    return scenario, record, operator


def loop_identify(scenario, record, operator):
    beam = scenario.bridge
    interval = 1 / RATE
    responses = lowpass_filter(record.values, 0.05 * RATE, RATE)
    observation = operator.observation
    modal = np.empty((responses.shape[0], beam.modes))
    for step in range(responses.shape[0]):
        modal[step] = np.linalg.lstsq(observation, responses[step], rcond=None)[0]
    velocity, acceleration = modal_derivatives(modal, interval)
    omega, zeta = beam.angular_frequencies, beam.damping_ratios
    rhs = acceleration + 2 * zeta * omega * velocity + omega**2 * modal
    forces = np.full(operator.on_span.shape, np.nan)
    for step in range(rhs.shape[0]):
        on = operator.on_span[step]
        if on.any():
            forces[step, on] = np.linalg.lstsq(operator.influence[step][:, on], rhs[step],
                                               rcond=None)[0]
    return forces


def main() -> None:
    from threadpoolctl import threadpool_limits

    # one core, as a field site's jobs run (field.engine): BLAS threads on a shared machine
    # only wait for one another on these tall, narrow products
    with threadpool_limits(limits=1):
        run()


def run() -> None:
    scenario, record, operator = long_record()
    print(f"record: {record.time.size} samples x {record.values.shape[1]} sensors")
    # the paper's method as the loop does it: without the static correction of the modes
    # left out (identify's default adds it to eq. 4; the loop has no such term)
    paper = scenario.with_changes(static_correction=False)

    def interpretive():
        # from cold: the unit responses an identify call keeps for the checks of the same
        # record are computed again in every call, as for a new record
        forget_kept_responses()
        return identify(paper, record, method="interpretive", raw=True)

    interpretive()  # warm up (compile)
    batched, result = median_time(interpretive, 9)
    loop_time, looped = median_time(lambda: loop_identify(scenario, record, operator), 3)
    posed = (result.condition_numbers < 1e3)[:, None]  # near a support both are noise
    finite = np.isfinite(looped) & np.isfinite(result.forces) & posed
    agreement = np.abs(looped[finite] - result.forces[finite]).max() / 42e3
    print(f"identify (batched, with filter and rebuild): {batched * 1e3:8.1f} ms (median of 9)")
    print(f"per-step lstsq loop:                         {loop_time * 1e3:8.1f} ms (median of 3)")
    print(f"largest difference between the two: {agreement:.1e} of the axle load")
    print(f"speed-up of identify: {loop_time / batched:.0f}x")
    for method in ("interpretive", "static"):
        share = checks_share(scenario, record, method)
        print(f"{method}: the method's solve {100 * (1 - share):.0f}% of identify, the rest "
              f"(conditioning, gauge screening, checks, rebuild) {100 * share:.0f}%")


def checks_share(scenario, record, method: str, repeats: int = 5) -> float:
    """Median share of an identify() call (defaults: conditioning and checks on) spent
    outside the method's own solve."""
    from movingforce.identification import get_method

    spec = type(get_method(method))
    solve = spec.solve
    inside = []

    def timed(self, problem, **options):
        start = time.perf_counter()
        try:
            return solve(self, problem, **options)
        finally:
            inside[-1] += time.perf_counter() - start

    shares = []
    spec.solve = timed
    try:
        for _ in range(repeats):
            inside.append(0.0)
            forget_kept_responses()
            start = time.perf_counter()
            identify(scenario, record, method=method)
            shares.append(1 - inside[-1] / (time.perf_counter() - start))
    finally:
        spec.solve = solve
    return float(np.median(shares))


if __name__ == "__main__":
    main()
