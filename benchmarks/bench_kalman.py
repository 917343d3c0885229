"""One Kalman likelihood pass (numerics.kalman_pass, no smoothing) against this machine's
single-core dgemm, in one run: the fraction of the dgemm rate the kernel reaches.

The inputs are the smoother's own on one vehicle's crossing of a site record (saved to
``--data`` the first time, so both checkouts time the same numbers).
Flops are counted three ways (below): those this kernel's loops perform on these inputs,
those the textbook dense filter needs (F P F^T with F dense, scalar channel updates), and
those commit 7cff363's kernel performed (the basis of issue 22's "4.7% of dgemm"); the last
two are comparable across kernels (the baselines are reported on them only); the dgemm rate is
numpy's matmul of 512 x 512 matrices, single-threaded BLAS, its fastest the fastest of all
the runs. ``--vs SRC`` (repeatable) times
other checkouts' kernels on the same inputs in the same run (a process each, in turn). Medians
and, under other load, the fastest pass against the fastest dgemm (both best of their
repeats) are printed.

    .venv/bin/python benchmarks/bench_kalman.py [--vs /path/to/other/checkout/src ...]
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


def kernel_flops(args) -> int:
    """Flops that kalman_pass's loops perform on these inputs (multiplies, adds, divides and
    square roots as its block prediction and sequential scalar updates do them; the exact
    zeros it skips - the drive of a step with no axle on the span, an observation row's
    zero entries - not counted)."""
    influence, observation, force_rows, values, variances = (args[3], args[4], args[5],
                                                             args[6], args[7])
    steps, n, k = influence.shape
    s = 2 * n
    m = s + k
    driven = np.any(influence != 0.0, axis=(1, 2))
    full = driven[1:] | driven[:-1]
    pairs = n * (n + 1) // 2  # the 2 x 2 blocks of P_mm on and above the diagonal
    free = n * 6 + n * k * 6 + pairs * 24 + k * k  # the mean, A P_mf, A P_mm A^T, P_ff
    driving = (n * k * 8 + 2 * k * k * s  # G and L's modal rows, L q C
               + n * (6 + 4 * k) + n * k * 6 + 2 * k * k * s  # the mean, V = A P_mf, U
               + pairs * (24 + 24 * k)  # P_mm's blocks with U G^T + G V^T + Lm qC Lm^T
               + s * k + k * k)  # P_mf, P_ff
    active = np.isfinite(values) & (variances > 0)
    rows = np.concatenate([observation, force_rows], axis=2)
    nonzero = np.count_nonzero(rows, axis=2)
    # per channel: 2m^2 for P -= g g^T, 7m + 9 for the innovation, S, the likelihood and the
    # gain; 2m per nonzero entry of the row for P h, whose first row multiplies (m) only
    first = np.zeros_like(active)
    first[np.arange(steps), np.argmax(active, axis=1)] = active.any(axis=1)
    update = (active.sum() * (2 * m * m + 7 * m + 9) + 2 * m * nonzero[active].sum()
              - m * np.count_nonzero(first & (nonzero > 0)))
    return int(full.sum() * driving + (~full).sum() * free + update)


def textbook_flops(n: int, k: int, c: int) -> int:
    """Flops per step of the textbook dense filter on the same model: x = F x and
    P = F P F^T + L (q C) L^T with F (m, m) and L (m, k) dense, then one scalar update per
    whitened channel (P h, its variance, the gain, x and P updated). The basis the fraction
    of dgemm is comparable on across kernels: it does not shrink when a kernel uses F's
    structure."""
    m = 2 * n + k
    predict = 2 * m * m + 4 * m**3 + 2 * m * k * k + 2 * m * m * k + m * m
    update = c * (4 * m * m + 7 * m + 5)
    return predict + update


def issue_flops(n: int, k: int, c: int) -> int:
    """Flops per step of commit 7cff363's kernel (the one issue 22 measured at "about 2
    kflop per step"): F and L formed (10 per mode and axle), x = F x and P = F P F^T by F's
    rows (the 2 x 2 block and k force entries of each modal row), the noise L (q C) L^T,
    P symmetrised, then per channel P h dense (2m^2), its variance, the likelihood with a log,
    x and P's upper triangle updated. The same on every step: that kernel skipped nothing."""
    m = 2 * n + k
    s = 2 * n
    predict = (10 * n * k + n * (8 + 4 * k) + 2 * m * n * (6 + 4 * k)
               + m * k * (2 * k + 1) + m * s * 2 * k + m * k + m * (m - 1))
    update = c * (2 * m * m + 7 * m + 7 + m * (m + 1) // 2 * 3)
    return predict + update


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
    parser.add_argument("--vs", type=Path, action="append", default=[],
                        help="a baseline checkout's src directory (repeatable)")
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
    trees = {"this": here} | {f"vs{i + 1}": source for i, source in enumerate(args.vs)}
    for name, source in trees.items():
        print(f"{name}: {source}")
    runs = {name: [] for name in trees}
    for _ in range(args.rounds):
        for name, source in trees.items():
            runs[name].append(run(source, args.data, args.repeats))
    steps, n, k, c = runs["this"][0]["shape"]
    performed = kernel_flops(inputs(args.data))
    textbook = textbook_flops(n, k, c) * steps
    issue = issue_flops(n, k, c) * steps
    print(f"{steps} steps, {n} modes, {k} axles, {c} whitened channels: "
          f"{performed / steps:.0f} flops per step performed by this kernel's loops (mean), "
          f"{textbook_flops(n, k, c)} in the textbook dense filter, "
          f"{issue_flops(n, k, c)} in 7cff363's kernel (issue 22's basis)")
    for name, results in runs.items():
        seconds = statistics.median(r["seconds"] for r in results)
        dgemm = statistics.median(r["dgemm"] for r in results)
        best = min(r["best"] for r in results)
        peak = max(r["best_dgemm"] for group in runs.values() for r in group)
        bases = [("textbook", textbook), ("7cff363", issue)] + (
            [("performed", performed)] if name == "this" else [])
        print(f"{name:9s} {1e9 * seconds / steps:6.0f} ns per step (median), fastest pass "
              f"{1e9 * best / steps:.0f} ns; single-core dgemm {dgemm / 1e9:.1f} GFlop/s "
              f"(median), {peak / 1e9:.1f} (fastest); log-likelihood "
              f"{results[0]['loglik']:.6f}")
        for basis, flops in bases:
            fraction = statistics.median(flops / r["seconds"] / r["dgemm"] for r in results)
            print(f"{'':9s} {basis:9s} flops: {flops / seconds / 1e9:.2f} GFlop/s = "
                  f"{100 * fraction:.1f}% of dgemm (medians); fastest pass "
                  f"{100 * flops / best / peak:.1f}% of the fastest dgemm")
    for name in list(trees)[1:]:
        ratio = statistics.median(a["seconds"] / b["seconds"]
                                  for a, b in zip(runs["this"], runs[name], strict=True))
        print(f"ratio this/{name}: {ratio:.2f}x (median of the rounds' ratios)")


if __name__ == "__main__":
    main()
