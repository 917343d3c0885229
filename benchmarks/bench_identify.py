"""Time `identify(method="interpretive")` against a plain per-step loop of numpy.linalg.lstsq.

A 60 s record at 1 kHz from 7 moment gauges (the Table 1 bridge, a slow two-axle crossing,
1% noise). The loop does what the paper describes step by step: modal displacements by lstsq
at every sample, central differences, then eq. 4 by lstsq at every sample. `identify` does the
same work batched, plus filtering, condition numbers and the rebuilt responses. Both run on
one core (single-threaded BLAS). Then the shares of an interpretive and a static call in process
time: the method's solve, the model's unit responses, the rest of the conditioning, and the
checks with the frame around them.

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
from timing import median_times  # noqa: E402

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
    batched, batched_cpu, result = median_times(interpretive, 9)
    loop_time, loop_cpu, looped = median_times(
        lambda: loop_identify(scenario, record, operator), 3)
    posed = (result.condition_numbers < 1e3)[:, None]  # near a support both are noise
    finite = np.isfinite(looped) & np.isfinite(result.forces) & posed
    agreement = np.abs(looped[finite] - result.forces[finite]).max() / 42e3
    print(f"identify (batched, with filter and rebuild): {batched * 1e3:8.1f} ms "
          f"({batched_cpu * 1e3:.1f} ms process; medians of 9)")
    print(f"per-step lstsq loop:                         {loop_time * 1e3:8.1f} ms "
          f"({loop_cpu * 1e3:.1f} ms process; medians of 3)")
    print(f"largest difference between the two: {agreement:.1e} of the axle load")
    print(f"speed-up of identify: {loop_time / batched:.0f}x "
          f"({loop_cpu / batched_cpu:.0f}x in process time)")
    for method in ("interpretive", "static"):
        parts = call_shares(scenario if method == "static" else paper, record, method)
        print(f"{method}: {share_words(parts)}")


#: The parts of an identify() call timed apart (:func:`call_shares`).
PARTS = ("solve", "model", "conditioning", "checks")


def share_words(parts: dict) -> str:
    """One line of the shares and the call's median time."""
    words = {"solve": "the method's solve", "model": "the model's unit responses",
             "conditioning": "the conditioning (lines, gauge screening, baseline fit)",
             "checks": "the checks and the frame (rebuilt responses, gains, weights, "
                       "residuals and noise, per-step condition)"}
    return (", ".join(f"{words[name]} {100 * parts[name]:.0f}%" for name in PARTS)
            + f" of {1e3 * parts['total']:.1f} ms (process time, median)")


def call_shares(scenario, record, method: str, repeats: int = 7) -> dict:
    """Median shares of an identify() call (defaults: conditioning and checks on), in process
    time: the method's own solve, the model's unit responses (computed once per record by
    whichever part asks first - the conditioning's screening, the baseline fit or the
    method), the rest of the conditioning, and the rest of the call (the checks after the
    solve and the frame around it); ``total`` the call's median, s."""
    from movingforce.identification import api, get_method
    from movingforce.model.operator import MovingForceOperator

    spec = type(get_method(method))
    originals = {"solve": spec.solve, "model": MovingForceOperator.unit_responses,
                 "conditioning": api.condition_record}
    spent = {}
    stack = []

    def timed(name, function):
        def run(*args, **kwargs):
            start = time.process_time()
            stack.append(0.0)
            try:
                return function(*args, **kwargs)
            finally:
                inner = stack.pop()
                took = time.process_time() - start
                spent[name] += took - inner  # its own time, without the parts inside it
                if stack:
                    stack[-1] += took
        return run

    rows = []
    spec.solve = timed("solve", originals["solve"])
    MovingForceOperator.unit_responses = timed("model", originals["model"])
    api.condition_record = timed("conditioning", originals["conditioning"])
    try:
        for _ in range(repeats):
            spent.update(dict.fromkeys(PARTS, 0.0))
            forget_kept_responses()
            start = time.process_time()
            identify(scenario, record, method=method)
            total = time.process_time() - start
            rows.append({**{name: spent[name] / total for name in PARTS[:3]},
                         "checks": 1 - sum(spent[name] for name in PARTS[:3]) / total,
                         "total": total})
    finally:
        spec.solve = originals["solve"]
        MovingForceOperator.unit_responses = originals["model"]
        api.condition_record = originals["conditioning"]
    return {name: float(np.median([row[name] for row in rows])) for name in (*PARTS, "total")}


if __name__ == "__main__":
    main()
