"""`process` per vehicle and per sensor-sample, against another checkout in the same run.

A 150 s, 1 kHz site record with 5 vehicles (bench_process.traffic: the Table 1 bridge, 7
moment gauges, 1% noise) and a record as long with none (the per-sample part: reading and
detection; its axle detectors read the site's level and noise without the pulses, so that
their search costs as much per sample as on the site) are simulated once into ``--data``.
Each checkout then processes both in a fresh process of its own (kernels compiled by a first
call that is not timed, single-threaded BLAS), the two checkouts in turn ``--rounds`` times;
the medians, the median of the pairwise ratios and the weights' differences are printed.

    .venv/bin/python benchmarks/bench_vehicle_cost.py --vs /path/to/other/checkout/src
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parent / "src"
SECONDS = 150.0


def make_data(folder: Path) -> None:
    """The site record, the quiet record and the scenario (JSON), unless already there."""
    if (folder / "scenario.json").exists():
        return
    import numpy as np

    import movingforce as mf
    from bench_process import traffic

    folder.mkdir(parents=True, exist_ok=True)
    data = traffic()
    data["record"]["duration"] = SECONDS
    data["vehicles"] = [v for v in data["vehicles"] if v["entry_time"] < SECONDS - 20.0]
    simulation = mf.simulate(mf.scenario_from_dict(data))
    mf.write_record(folder / "site.parquet", simulation.record)
    quiet = simulation.record
    rng = np.random.default_rng(5)
    noise = 0.01 * np.sqrt(np.mean(quiet.values**2, axis=0))
    # the detectors read as on the site, without the pulses: their level and noise (robust,
    # the pulses are rare), so that finding the hits costs the same per sample in both
    detectors = quiet.axle_signals
    level = np.median(detectors, axis=0)
    spread = 1.4826 * np.median(np.abs(detectors - level), axis=0)
    mf.write_record(folder / "quiet.parquet", mf.Record(
        quiet.time, rng.normal(size=quiet.values.shape) * noise, quiet.names, quiet.quantity,
        level + rng.normal(size=detectors.shape) * spread, quiet.axle_names))
    np.save(folder / "true_axle_weights.npy", simulation.static_axle_weights)
    (folder / "scenario.json").write_text(json.dumps(data))


def child(folder: Path, repeats: int) -> None:
    """Time process() on both records here (this interpreter's movingforce); print JSON."""
    import warnings

    import movingforce as mf
    try:
        from movingforce.field.process import process
    except ImportError:  # a checkout from before the wing packages (7cff363)
        from movingforce.process import process

    warnings.simplefilter("ignore", mf.MovingForceWarning)
    scenario = mf.scenario_from_dict(json.loads((folder / "scenario.json").read_text()))
    out = {}
    for name in ("site", "quiet"):
        path = folder / f"{name}.parquet"
        rows = process(scenario, path, progress=False)  # compile, warm the caches
        times = []
        for _ in range(repeats):
            start = time.process_time()
            rows = process(scenario, path, progress=False)
            times.append(time.process_time() - start)
        out[name] = statistics.median(times)
        if name == "site":
            out["axle_weights"] = [w for row in rows for w in row["axle_weights"]]
            out["gross"] = [row["gross_weight"] for row in rows]
            out["vehicles"] = len(rows)
    print(json.dumps(out))


def run(source: Path, folder: Path, repeats: int) -> dict:
    env = dict(os.environ, PYTHONPATH=f"{source}{os.pathsep}{HERE}", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    done = subprocess.run([sys.executable, __file__, "--child", "--data", str(folder),
                           "--repeats", str(repeats)], env=env, check=True,
                          capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vs", type=Path, help="the baseline checkout's src directory")
    parser.add_argument("--data", type=Path, default=Path("/tmp/movingforce-bench-vehicles-2"))
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.data, args.repeats)
        return
    import numpy as np

    sys.path.insert(0, str(HERE))
    make_data(args.data)
    samples = int(SECONDS * 1000) + 1
    channels = len(json.loads((args.data / "scenario.json").read_text())["sensors"]["positions"])
    trees = {"this": SOURCE} | ({"baseline": args.vs} if args.vs else {})
    runs = {name: [] for name in trees}
    for _ in range(args.rounds):
        for name, source in trees.items():
            runs[name].append(run(source, args.data, args.repeats))
    truth = np.load(args.data / "true_axle_weights.npy")
    figures = {}
    for name, results in runs.items():
        vehicles = results[0]["vehicles"]
        per_vehicle = [(r["site"] - r["quiet"]) / vehicles for r in results]
        per_sample = [r["quiet"] / (samples * channels) for r in results]
        figures[name] = per_vehicle, per_sample
        weights = np.array(results[0]["axle_weights"])
        error = 100 * np.max(np.abs(weights / truth - 1))
        print(f"{name:9s} per vehicle {statistics.median(per_vehicle):.3f} s of one core, per "
              f"sensor-sample {1e9 * statistics.median(per_sample):.0f} ns; max axle error "
              f"{error:.2f}% ({vehicles} vehicles)")
    if args.vs:
        ratios = [a / b for a, b in zip(figures["this"][0], figures["baseline"][0], strict=True)]
        sample_ratios = [a / b for a, b in zip(figures["this"][1], figures["baseline"][1],
                                               strict=True)]
        ours, theirs = (np.array(runs[n][0]["axle_weights"]) for n in ("this", "baseline"))
        gross = [np.array(runs[n][0]["gross"]) for n in ("this", "baseline")]
        print(f"ratio per vehicle {statistics.median(ratios):.3f}x, per sample "
              f"{statistics.median(sample_ratios):.3f}x; weights vs baseline: axles max "
              f"{100 * np.max(np.abs(ours / theirs - 1)):.3f}%, gross max "
              f"{100 * np.max(np.abs(gross[0] / gross[1] - 1)):.3f}%")


if __name__ == "__main__":
    main()
