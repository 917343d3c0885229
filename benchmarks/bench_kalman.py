"""One Kalman likelihood pass (numerics.kalman_pass, no smoothing) against this machine's
single-core dgemm, in one run: the fraction of the dgemm rate the kernel reaches.

The inputs are the smoother's own on one vehicle's crossing of a site record (saved to
``--data`` the first time, so both checkouts time the same numbers).
Flops are those the kernel's loops perform (counted below, per step); the dgemm rate is
numpy's matmul of 512 x 512 matrices, single-threaded BLAS. ``--vs SRC`` times another
checkout's kernel on the same inputs in the same run (a process each, in turn). Medians
and, under other load, the fastest pass against the fastest dgemm (both best of their
repeats) are printed.

    .venv/bin/python benchmarks/bench_kalman.py [--vs /path/to/other/checkout/src]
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

for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"

import numpy as np  # noqa: E402

NAMES = ("transition", "hold", "ramp", "influence", "observation", "force_rows", "values",
         "variances", "force_noise", "force_correlation", "x0", "p0")


def make_inputs(path: Path) -> None:
    """The arguments of the smoother's likelihood passes on one vehicle's crossing of the site
    record (bench_process.traffic: 7 moment gauges, 1 kHz, 1% noise), saved to ``path``."""
    import warnings

    import movingforce as mf
    from bench_process import traffic
    from movingforce.model import numerics

    data = traffic()
    data["vehicles"] = data["vehicles"][:1]
    data["vehicles"][0]["entry_time"] = 1.0
    data["record"]["duration"] = 6.0
    del data["axle_sensors"]
    scenario = mf.scenario_from_dict(data)
    record = mf.simulate(scenario).record
    captured = {}
    original = numerics.kalman_pass

    def capture(*args):
        captured.update(zip(NAMES, args[:12], strict=True))
        return original(*args)

    numerics.kalman_pass = capture
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", mf.MovingForceWarning)
            mf.identify(scenario, record, check_kinematics=False)
    finally:
        numerics.kalman_pass = original
    np.savez(path, **captured)


def inputs(path: Path):
    loaded = np.load(path)
    args = [np.ascontiguousarray(loaded[name]) for name in NAMES]
    args[8] = float(loaded["force_noise"])  # (ascontiguousarray makes a 0-d array 1-d)
    return (*args, False)


def kernel_flops(n: int, k: int, c: int) -> int:
    """Flops per step of kalman_pass's loops (multiplies, adds and divides as its block
    prediction and sequential scalar updates perform them; the symmetrisation counted)."""
    s = 2 * n
    m = s + k
    drive = n * k * 8  # G and L's modal rows
    mean = n * 6 + k * s * 2
    blocks = (n * m * 6 + s * k * m * 2  # T = A P_m. + G P_f.
              + s * n * 6 + s * k * s * 2)  # P_mm = T A^T + P_mf' G^T
    noise = k * s * (2 * k + 1) + s * k * s * 2 + s * (s - 1) + s * k + 2 * k * k
    update = c * (2 * m + 2 * m * m + 2 * m + 5 + 3 * m + 3 * m * m)
    return drive + mean + blocks + noise + update


def dense_flops(n: int, k: int, c: int) -> int:
    """Flops per step of the dense formulation the kernel's first version counted (F P F^T
    with F's structure, q L C L^T, the scalar updates): the same work, counted the old way,
    for a figure comparable with the earlier rows of docs/benchmarks.md."""
    m = 2 * n + k
    transition = n * k * 8
    predict = (2 * n * 2 * (2 + k) + 2 * n * m * 2 * (2 + k) + m * 2 * n * 2 * (2 + k)
               + m * k * 2 * k + m * m * 2 * k)
    update = c * (2 * m + 2 * m * m + 2 * m + 2 * m + 2 * m * m)
    return transition + predict + update


def dgemm_rate(size: int = 512, repeats: int = 7, best: bool = False) -> float:
    """Flop/s of numpy's matmul of size x size matrices: the median of ``repeats`` (or the
    fastest, ``best``)."""
    a, b = np.random.default_rng(1).normal(size=(2, size, size))
    a @ b
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        a @ b
        times.append(time.perf_counter() - start)
    return 2 * size**3 / (min(times) if best else statistics.median(times))


def child(path: Path, repeats: int) -> None:
    try:
        from movingforce.model.numerics import kalman_pass
    except ModuleNotFoundError:  # a checkout from before the wings (7cff363: one flat package)
        from movingforce.numerics import kalman_pass

    args = inputs(path)
    kalman_pass(*args)  # compile
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        loglik = kalman_pass(*args)[0]
        times.append(time.perf_counter() - start)
    steps, n, k = args[3].shape
    print(json.dumps({"seconds": statistics.median(times), "best": min(times),
                      "loglik": float(loglik), "dgemm": dgemm_rate(),
                      "best_dgemm": dgemm_rate(best=True),
                      "shape": [steps, n, k, args[6].shape[1]]}))


def run(source: Path, path: Path, repeats: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(source))
    done = subprocess.run([sys.executable, __file__, "--child", "--data", str(path),
                           "--repeats", str(repeats)],
                          env=env, check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vs", type=Path, help="the baseline checkout's src directory")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--data", type=Path, default=Path("/tmp/movingforce-bench-kalman.npz"))
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.data, args.repeats)
        return
    here = Path(__file__).resolve().parents[1] / "src"
    if not args.data.exists():
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        make_inputs(args.data)
    trees = {"this": here} | ({"baseline": args.vs} if args.vs else {})
    runs = {name: [] for name in trees}
    for _ in range(args.rounds):
        for name, source in trees.items():
            runs[name].append(run(source, args.data, args.repeats))
    steps, n, k, c = runs["this"][0]["shape"]
    flops = kernel_flops(n, k, c) * steps
    dense = dense_flops(n, k, c) * steps
    print(f"{steps} steps, {n} modes, {k} axles, {c} whitened channels: "
          f"{kernel_flops(n, k, c)} flops per step in this kernel's loops "
          f"({dense_flops(n, k, c)} counted as the dense formulation)")
    for name, results in runs.items():
        seconds = statistics.median(r["seconds"] for r in results)
        fraction = statistics.median(flops / r["seconds"] / r["dgemm"] for r in results)
        print(f"{name:9s} {1e9 * seconds / steps:6.0f} ns per step, {flops / seconds / 1e9:.2f} "
              f"GFlop/s = {100 * fraction:.1f}% of single-core dgemm "
              f"({statistics.median(r['dgemm'] for r in results) / 1e9:.1f} GFlop/s); "
              f"{100 * fraction * dense / flops:.1f}% counting the dense formulation's "
              f"flops; log-likelihood {results[0]['loglik']:.6f}")
        best = min(r["best"] for r in results)
        peak = max(r["best_dgemm"] for r in results)
        print(f"{'':9s} fastest pass {1e9 * best / steps:6.0f} ns per step = "
              f"{100 * flops / best / peak:.1f}% of the fastest dgemm ({peak / 1e9:.1f} "
              "GFlop/s): the figure least bent by other load on the machine")
    if args.vs:
        ratio = statistics.median(a["seconds"] / b["seconds"]
                                  for a, b in zip(runs["this"], runs["baseline"], strict=True))
        print(f"ratio this/baseline: {ratio:.2f}x")


if __name__ == "__main__":
    main()
