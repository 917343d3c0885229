"""Identification on the band the model resolves (``[record] resample = "auto"``) against the
record as sampled, on records from another model than the identifying one.

The two-span bridge of bench_fe_identify.py (``--modes`` FE modes identify, 4 by default:
"auto" then keeps 62 Hz and runs at 250 Hz; the record from tests/reference_fe.py: 160
elements in physical coordinates, all modes, EI 3% above the nominal), 7 moment gauges at
1 kHz, the Table 1 vehicle at 20 m/s, noise 1% (eq. 23) drawn with several seeds. For the
smoother (the default method), the interpretive and the static method: eq. 24 over the whole
crossing and the axle-weight errors, mean and spread (standard deviation) over the seeds,
and the median time of an identify call (from cold), with resampling off and "auto":

    .venv/bin/python benchmarks/bench_resample.py [--seeds 6] [--modes 4] [--methods smoother]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import movingforce as mf  # noqa: E402
from bench_fe_identify import ALPHA, BETA, BODY, EI, MU, SPANS, scenario  # noqa: E402
from movingforce.errors import MovingForceWarning  # noqa: E402
from movingforce.identification.resampling import band_edge, resample_factor  # noqa: E402
from movingforce.model.operator import forget_kept_responses  # noqa: E402
from reference_fe import RigidOnSprings, simulate_fe  # noqa: E402

NOISE = 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6)
    parser.add_argument("--modes", type=int, default=4)
    parser.add_argument("--methods", nargs="+", default=["smoother", "interpretive", "static"])
    args = parser.parse_args()
    model = scenario("bending_moment", args.modes)
    duration = mf.simulate(model).time[-1]
    vehicle = RigidOnSprings(20.0, [0.0, 4.0], BODY["mass"], BODY["pitch_inertia"],
                             BODY["axle_stiffness"], BODY["axle_damping"])
    fe = simulate_fe(SPANS, 1.03 * EI, MU, vehicle, positions=model.sensors.positions,
                     duration=duration, elements=160, rayleigh=(ALPHA, BETA), convective=False)
    truth = np.where(fe.on_span, fe.contact_force, np.nan)
    rate = 1.0 / (fe.time[1] - fe.time[0])
    factor = resample_factor("auto", model, rate)
    print(f"record {rate:g} Hz, {args.modes} modes, band edge {band_edge(model):.1f} Hz (top "
          f"mode {max(model.bridge.frequencies):.1f} Hz): auto resamples to {rate / factor:g} Hz")
    print("| method | resample | eq. 24 (%) mean / spread | axle weights (%) mean / spread "
          "| time per call (s) |")
    print("| --- | --- | --- | --- | --- |")
    for method in args.methods:
        for setting in ("off", "auto"):
            local = model.with_changes(record=replace(model.record, resample=setting))
            errors, weights, times = [], [], []
            for seed in range(1, args.seeds + 1):
                record = mf.measure(fe.time, fe.moment, model.sensors, noise_percent=NOISE,
                                    seed=seed)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", MovingForceWarning)
                    forget_kept_responses()  # every call from cold, as a new record
                    start = time.perf_counter()
                    result = mf.identify(local, record, method=method)
                    times.append(time.perf_counter() - start)
                errors.append(np.mean(mf.identification_error(result.forces, truth)))
                weights.append(np.mean(np.abs(result.axle_weights / fe.static_axle_loads - 1)))
            print(f"| {method} | {setting} | {statistics.mean(errors):.3f} / "
                  f"{statistics.pstdev(errors):.3f} | {100 * statistics.mean(weights):.3f} / "
                  f"{100 * statistics.pstdev(weights):.3f} | {statistics.median(times):.2f} |")


if __name__ == "__main__":
    main()
