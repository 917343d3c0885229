"""Peak memory and run time of simulate, process and identify on long, many-vehicle records.

Every case runs in its own subprocess and reports its peak resident set size
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``, imports included) and its wall time:

* simulate (``write_simulation``, what ``movingforce simulate`` runs): 10, 30 and 60 minutes of
  traffic (a two-axle vehicle every 30 s, 120 an hour, as in the issue), and 5, 20, 100
  vehicles chained on the span (one every 1 s, each crossing in 1.4-1.9 s);
* process (axle detectors, default smoother) of those records;
* identify of the chains from the scenario's layouts (windowed by default above
  ``IDENTIFY_MEMORY``);
* accuracy (the headline): 8 vehicles chained (one every 1 s) and the same 8 isolated (one
  every 3 s), records from tests/reference_fe.py (48 cubic elements in physical coordinates,
  Rayleigh damping 2% at modes 1 and 3, EI 3% above the nominal) and from the package's own
  model (matched), processed with the nominal model: axle and gross weight errors.

The bridge is Table 1's (27.4 m, 2% damping, 3 modes, seven moment gauges) with two axle
detectors 9 and 6 m before it; 1% noise. Records are sampled at 500 Hz, not the default 1 kHz,
to keep the run to minutes on 2 cores (the integration step, 0.11 ms, is set by the physics,
not by the sampling: this shrinks the files and the identification's samples; at 200 Hz a
detector pulse, 10 ms, is two samples and isolated vehicles' gross errors reach 2%).

    .venv/bin/python benchmarks/bench_memory.py            # every case (about 5 minutes)
    .venv/bin/python benchmarks/bench_memory.py --quick    # 10 minutes / 20 vehicles at most
    .venv/bin/python benchmarks/bench_memory.py --case "60 min at 1 kHz"   # one case
"""

from __future__ import annotations

import os

for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"

import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

TESTS = Path(__file__).resolve().parents[1] / "tests"
sys.path.insert(0, str(TESTS))

EI = 2.6581e10


def traffic(count: int, headway: float, rate: float, seed: int = 1, tail: float = 3.0):
    """The vehicles of tests/test_memory.py, at the simulator's default integration step."""
    from test_memory import traffic as vehicles_every

    return vehicles_every(count, headway, rate=rate, tail=tail, seed=seed, fast=False)


CASES = {  # name: (vehicles, headway s, sampling Hz)
    "10 min": (20, 30.0, 500.0), "30 min": (60, 30.0, 500.0), "60 min": (120, 30.0, 500.0),
    "5 chained": (5, 1.0, 500.0), "20 chained": (20, 1.0, 500.0),
    "100 chained": (100, 1.0, 500.0),
    "60 min at 1 kHz": (120, 30.0, 1000.0),  # the default sampling: memory as flat
}


def _peak_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB on Linux


def worker(kind: str, case: str, folder: Path) -> dict:
    """One measurement, in this (fresh) process."""
    count, headway, rate = CASES[case]
    scenario = traffic(count, headway, rate)
    record = folder / f"{case.replace(' ', '_')}.csv"
    start = time.perf_counter()
    if kind == "simulate":
        from movingforce.simulate import write_simulation

        written = write_simulation(scenario, record, folder / f"{record.stem}_forces.csv",
                                   progress=False)
        extra = {"samples": written.samples, "record MB": record.stat().st_size / 1e6,
                 "forces MB": (folder / f"{record.stem}_forces.csv").stat().st_size / 1e6}
    elif kind == "process":
        from movingforce.field.process import process

        rows = process(scenario, record, progress=False)
        true = np.concatenate([s.model.static_axle_weights for s in scenario.vehicles])
        gross = [100 * (r["gross_weight"] / t.sum() - 1)
                 for r, t in zip(rows, true.reshape(-1, 2), strict=True)]
        extra = {"vehicles": len(rows), "max |gross error| %": float(np.nanmax(np.abs(gross)))}
    else:
        from movingforce.formats.recordio import read_record
        from movingforce.identification import identify

        result = identify(scenario, read_record(record, scenario))
        true = np.concatenate([s.model.static_axle_weights for s in scenario.vehicles])
        extra = {"windows": len(result.details.get("windows", [])) or 1,
                 "max |axle error| %": float(np.max(np.abs(result.axle_weights / true - 1))
                                             * 100)}
    return {"seconds": time.perf_counter() - start, "peak MB": _peak_mb(), **extra}


def accuracy() -> list[str]:
    """The headline: chained vs isolated vehicles on matched and mismatched records."""
    import warnings

    from movingforce import simulate
    from movingforce.errors import MovingForceWarning
    from movingforce.field.process import process
    from movingforce.formats.files import write_record
    from movingforce.model.measure import measure
    from reference_fe import RigidOnSprings, simulate_fe
    from scenarios import BODY

    lines = []
    with tempfile.TemporaryDirectory() as folder:
        for name, headway in (("chained (1 s)", 1.0), ("isolated (3 s)", 3.0)):
            scenario = traffic(8, headway, 500.0)
            omega = scenario.bridge.angular_frequencies
            vehicles = [RigidOnSprings(v.layout.speed, [0.0, 4.0], v.model.mass,
                                       v.model.pitch_inertia, BODY["axle_stiffness"],
                                       BODY["axle_damping"], entry_time=v.layout.entry_time)
                        for v in scenario.vehicles]
            sim = simulate(scenario)
            fe = simulate_fe((27.4,), 1.03 * EI, 6067.0, vehicles,
                             positions=scenario.sensors.positions,
                             duration=float(sim.time[-1]), sampling_rate=500.0, elements=48,
                             damping=((0.02, omega[0] / 2 / np.pi), (0.02, omega[2] / 2 / np.pi)),
                             convective=False, substeps=10)
            other = measure(fe.time, fe.moment, scenario.sensors, noise_percent=1.0, seed=1)
            from dataclasses import replace

            other = replace(other, axle_signals=sim.record.axle_signals,
                            axle_names=sim.record.axle_names)
            for label, record, true in (("matched", sim.record, sim.static_axle_weights),
                                        ("reference_fe", other, fe.static_axle_loads)):
                path = Path(folder) / "r.csv"
                write_record(path, record)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", MovingForceWarning)
                    rows = process(scenario, path, progress=False)
                axles = np.concatenate([100 * (np.array(r["axle_weights"]) / t - 1)
                                        for r, t in zip(rows, true.reshape(-1, 2),
                                                        strict=True)])
                gross = np.array([100 * (r["gross_weight"] / t.sum() - 1)
                                  for r, t in zip(rows, true.reshape(-1, 2), strict=True)])
                lines.append(f"| {name} | {label} | {np.sqrt(np.mean(axles**2)):.2f} | "
                             f"{np.abs(axles).max():.2f} | {np.sqrt(np.mean(gross**2)):.2f} | "
                             f"{np.abs(gross).max():.2f} |")
    return lines


def main() -> None:
    if len(sys.argv) == 5 and sys.argv[1] == "--worker":
        print(json.dumps(worker(sys.argv[2], sys.argv[3], Path(sys.argv[4]))))
        return
    quick = "--quick" in sys.argv
    cases = [c for c in CASES if not quick or c in ("10 min", "5 chained", "20 chained")]
    if "--case" in sys.argv:  # one case only, e.g. --case "60 min at 1 kHz"
        cases = [sys.argv[sys.argv.index("--case") + 1]]
    print("| case | step | seconds | peak RSS (MB) | notes |")
    print("| --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as folder:
        for kind in ("simulate", "process", "identify"):
            for case in cases:
                if kind == "identify" and "chained" not in case:
                    continue  # identify returns N x k arrays: long records are for process
                out = subprocess.run([sys.executable, __file__, "--worker", kind, case, folder],
                                     capture_output=True, text=True, check=True)
                figures = json.loads(out.stdout.strip().splitlines()[-1])
                notes = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}"
                                  for k, v in figures.items()
                                  if k not in ("seconds", "peak MB"))
                print(f"| {case} | {kind} | {figures['seconds']:.1f} | "
                      f"{figures['peak MB']:.0f} | {notes} |", flush=True)
    if "--case" in sys.argv:
        return
    print()
    print("| vehicles | record | axle RMS (%) | axle max (%) | gross RMS (%) | gross max (%) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for line in accuracy():
        print(line, flush=True)


if __name__ == "__main__":
    main()
