"""Identification on the band the model resolves (``[record] resample = "auto"``) against the
record as sampled, on records from another model than the identifying one.

By default the two-span bridge of bench_fe_identify.py (``--modes`` FE modes identify, 4 by
default: "auto" then keeps 62 Hz and runs at 250 Hz; the record from tests/reference_fe.py:
160 elements in physical coordinates, all modes, EI 3% above the nominal), 7 moment gauges
at 1 kHz, the Table 1 vehicle at 20 m/s, noise 1% (eq. 23) drawn with several seeds.
``--quantity displacement`` reads 8 deflection gauges instead, ``--spans 30`` a single 30 m
span, ``--truck five-axle`` a 5-axle truck (a steer axle and two tandems, 40 t on
springs) at ``--speed`` m/s. For the smoother (the default method), the interpretive and the
static method (``--methods``): eq. 24 over the whole crossing and the axle-weight errors,
mean and spread (standard deviation) over the seeds, the mean and spread of the paired
difference "auto" - "off" of eq. 24 (the same noise), and the median time of an identify
call (from cold), with resampling off and "auto":

    .venv/bin/python benchmarks/bench_resample.py [--seeds 6] [--modes 4] [--methods smoother]
        [--quantity displacement] [--spans 30] [--truck five-axle] [--speed 20]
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
from bench_fe_identify import ALPHA, BETA, BODY, EI, MU, SPANS  # noqa: E402
from movingforce.errors import MovingForceWarning  # noqa: E402
from movingforce.identification.resampling import band_edge, resample_factor  # noqa: E402
from movingforce.model.operator import forget_kept_responses  # noqa: E402
from reference_fe import RigidOnSprings, simulate_fe  # noqa: E402

NOISE = 1.0
#: The 5-axle truck: offsets (m), body mass (kg), pitch inertia (kg m^2), spring and damper
#: per axle (N/m, N s/m).
FIVE_AXLE = dict(offsets=[0.0, 3.6, 4.95, 11.0, 12.35], mass=40000.0, pitch_inertia=5.0e5,
                 axle_stiffness=1.0e6, axle_damping=1.0e4)


def scenario(quantity: str, modes: int, spans, truck: dict, speed: float):
    """The identifying model: the bridge at its nominal EI, evenly spaced gauges (deflection
    gauges kept off a pier, where they read nothing)."""
    length = float(sum(spans))
    count = 7 if quantity == "bending_moment" else (8 if len(spans) > 1 else 7)
    return mf.scenario_from_dict({
        "bridge": {"spans": list(spans), "flexural_rigidity": EI, "mass_per_length": MU,
                   "modes": modes, "rayleigh_damping": [ALPHA, BETA]},
        "sensors": {"quantity": quantity, "positions": [length * (i + 1) / (count + 1)
                                                       for i in range(count)]},
        "vehicle": {"speed": speed, "axle_offsets": truck["offsets"], "model": "rigid",
                    **{key: truck[key] for key in ("mass", "pitch_inertia", "axle_stiffness",
                                                   "axle_damping")}},
    })


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6)
    parser.add_argument("--modes", type=int, default=4)
    parser.add_argument("--methods", nargs="+", default=["smoother", "interpretive", "static"])
    parser.add_argument("--quantity", choices=["bending_moment", "displacement"],
                        default="bending_moment")
    parser.add_argument("--spans", type=float, nargs="+", default=list(SPANS))
    parser.add_argument("--truck", choices=["table1", "five-axle"], default="table1")
    parser.add_argument("--speed", type=float, default=20.0)
    args = parser.parse_args()
    truck = (FIVE_AXLE if args.truck == "five-axle"
             else dict(offsets=[0.0, 4.0], **BODY))
    model = scenario(args.quantity, args.modes, args.spans, truck, args.speed)
    duration = mf.simulate(model).time[-1]
    vehicle = RigidOnSprings(args.speed, truck["offsets"], truck["mass"], truck["pitch_inertia"],
                             truck["axle_stiffness"], truck["axle_damping"])
    fe = simulate_fe(args.spans, 1.03 * EI, MU, vehicle, positions=model.sensors.positions,
                     duration=duration, elements=80 * len(args.spans), rayleigh=(ALPHA, BETA),
                     convective=False)
    measured = fe.moment if args.quantity == "bending_moment" else fe.deflection
    truth = np.where(fe.on_span, fe.contact_force, np.nan)
    rate = 1.0 / (fe.time[1] - fe.time[0])
    factor = resample_factor("auto", model, rate)
    print(f"record {rate:g} Hz, {args.modes} modes, band edge {band_edge(model):.1f} Hz (top "
          f"mode {max(model.bridge.frequencies):.1f} Hz): auto resamples to {rate / factor:g} Hz",
          flush=True)
    print("| method | resample | eq. 24 (%) mean / spread | axle weights (%) mean / spread "
          "| auto - off, eq. 24 (%) mean / spread | time per call (s) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for method in args.methods:
        first = None
        for setting in ("off", "auto"):
            local = model.with_changes(record=replace(model.record, resample=setting))
            errors, weights, times = [], [], []
            for seed in range(1, args.seeds + 1):
                record = mf.measure(fe.time, measured, model.sensors, noise_percent=NOISE,
                                    seed=seed)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", MovingForceWarning)
                    forget_kept_responses()  # every call from cold, as a new record
                    start = time.perf_counter()
                    result = mf.identify(local, record, method=method)
                    times.append(time.perf_counter() - start)
                errors.append(np.mean(mf.identification_error(result.forces, truth)))
                weights.append(np.mean(np.abs(result.axle_weights / fe.static_axle_loads - 1)))
            first = errors if first is None else first
            paired = np.subtract(errors, first)
            print(f"| {method} | {setting} | {statistics.mean(errors):.3f} / "
                  f"{statistics.pstdev(errors):.3f} | {100 * statistics.mean(weights):.3f} / "
                  f"{100 * statistics.pstdev(weights):.3f} | {np.mean(paired):+.3f} / "
                  f"{np.std(paired):.3f} | {statistics.median(times):.2f} |", flush=True)


if __name__ == "__main__":
    main()
