"""Command-line interface: a thin layer over the Python API.

Every user error prints one line ``movingforce: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from . import __version__
from .errors import MovingForceError
from .files import (
    EXAMPLES,
    example_scenario,
    example_text,
    load_scenario,
    read_forces,
    read_record,
    write_forces,
    write_json,
    write_record,
)
from .identify import DEFAULT_CONDITION_LIMIT, METHODS, identify
from .metrics import coverage, dynamic_error, identification_error, well_posed_mask

EXIT_USER_ERROR = 2


def _lowpass_arg(text: str):
    if text.lower() in ("none", "default"):
        return text.lower() if text.lower() == "default" else None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a frequency in Hz, 'default' or 'none', "
                                         f"got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"the cut-off must be positive, got {text!r}")
    return value


def _positive_list(text: str) -> list:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}") from None
    if not values or any(v <= 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected positive numbers, got {text!r}")
    return [int(v) if v.is_integer() else v for v in values]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="movingforce",
        description="Moving force identification on bridges (SI units throughout).",
    )
    parser.add_argument("--version", action="version", version=f"movingforce {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)

    sim = commands.add_parser("simulate", help="simulate a crossing: record and true axle forces")
    sim.add_argument("scenario", type=Path, help="scenario TOML file")
    sim.add_argument("-o", "--output", type=Path, required=True, help="record CSV to write")
    sim.add_argument("--forces", type=Path, help="true axle forces CSV to write")
    sim.add_argument("--plot", type=Path, help="PNG figure of responses and forces")
    sim.add_argument("--time-step", type=float, help="integration step, s (divides 1/fs)")

    ide = commands.add_parser("identify", help="identify axle forces from a record")
    ide.add_argument("scenario", type=Path, help="scenario TOML file (bridge, sensors, axles)")
    ide.add_argument("record", type=Path, help="record CSV (time + one column per sensor)")
    ide.add_argument("-o", "--output", type=Path, required=True, help="axle forces CSV to write")
    ide.add_argument("--json", type=Path, help="summary JSON to write")
    ide.add_argument("--method", choices=METHODS, default="smoother",
                     help="smoother (default, the most accurate), tikhonov, interpretive "
                          "(the paper's), static")
    ide.add_argument("--order", type=int, choices=(0, 1),
                     help="tikhonov: regularisation order (default 1)")
    ide.add_argument("--parameter-choice", choices=("gcv", "lcurve"),
                     help="tikhonov: how lambda is chosen (default gcv)")
    ide.add_argument("--no-static-prior", action="store_true",
                     help="tikhonov: regularise the forces themselves, not their deviation "
                          "from the equivalent static weights")
    ide.add_argument("--force-noise", type=float,
                     help="smoother: random-walk variance of the forces, N^2 per step "
                          "(default: maximum likelihood)")
    ide.add_argument("--std", type=Path,
                     help="smoother: CSV of the forces' posterior standard deviations")
    ide.add_argument("--lowpass", type=_lowpass_arg, default="default", metavar="HZ|none",
                     help="zero-phase low-pass cut-off in Hz, 'none', or 'default' "
                          "(10%% of Nyquist for interpretive, none for static)")
    ide.add_argument("--filter-target", choices=("responses", "forces"), default="responses",
                     help="filter the responses (paper) or the identified forces")
    ide.add_argument("--condition-limit", type=float, default=DEFAULT_CONDITION_LIMIT,
                     help="leave steps with a worse condition number empty (default "
                          f"{DEFAULT_CONDITION_LIMIT:g})")
    ide.add_argument("--raw", action="store_true",
                     help="keep every step however ill-conditioned (the paper's behaviour)")
    ide.add_argument("--plot", type=Path, help="PNG figure of the identified forces")
    ide.add_argument("--rebuilt-plot", type=Path, help="PNG of measured vs rebuilt response")
    ide.add_argument("--truth", type=Path, help="true forces CSV: overlay and score them")

    cmp_ = commands.add_parser("compare", help="score identified forces against true ones")
    cmp_.add_argument("forces", type=Path, help="identified axle forces CSV")
    cmp_.add_argument("truth", type=Path, help="true axle forces CSV")
    cmp_.add_argument("--margin", type=float, default=0.05,
                      help="well-posed part: axles at least this fraction of the span from "
                           "the supports (default 0.05)")
    cmp_.add_argument("--json", type=Path, help="scores JSON to write")

    demo = commands.add_parser("demo", help="the paper's Table 1 case end to end")
    demo.add_argument("--out", type=Path, default=Path("demo-output"), help="output folder")
    demo.add_argument("--noise", type=float, default=1.0, help="noise, percent (eq. 23)")

    stu = commands.add_parser("study", help="run a parametric study (grid TOML) to a CSV")
    stu.add_argument("grid", type=Path, help="study TOML: [study], [grid], [identify]")
    stu.add_argument("-o", "--output", type=Path, required=True,
                     help="results CSV (rerunning skips the points it already holds)")
    stu.add_argument("--workers", type=int, help="local processes (default: all CPUs)")

    rep = commands.add_parser("reproduce", help="reproduce the paper's tables and figures")
    rep.add_argument("--out", type=Path, default=Path("reproduction"), help="output folder")
    rep.add_argument("--quick", action="store_true", help="fewer seeds and rows (< 1 min)")
    rep.add_argument("--workers", type=int, help="local processes (default: all CPUs)")

    pla = commands.add_parser("plan", help="recommend the number of strain gauges")
    pla.add_argument("scenario", type=Path, help="scenario TOML (bridge, axle layout)")
    pla.add_argument("--speeds", type=_positive_list, help="comma-separated speeds, m/s "
                     "(default: the scenario's)")
    pla.add_argument("--sampling-rate", type=float, help="Hz (default: the scenario's)")
    pla.add_argument("--noise", type=float, default=2.0, help="noise, percent (eq. 23)")
    pla.add_argument("--target", type=float, default=5.0, help="error target, percent")
    pla.add_argument("--counts", type=_positive_list, default=[3, 5, 7, 9, 11, 13],
                     help="candidate gauge counts, comma-separated")
    pla.add_argument("--seeds", type=int, default=3, help="noise seeds per case")
    pla.add_argument("--json", type=Path, help="plan JSON to write")
    pla.add_argument("--method", choices=METHODS, default="smoother",
                     help="identification method of the simulated errors (default smoother)")

    pro = commands.add_parser("process", help="every vehicle of a (long) field record")
    pro.add_argument("scenario", type=Path, help="scenario TOML: bridge, sensors, "
                     "[axle_sensors] (or the vehicle's speed and axles)")
    pro.add_argument("record", type=Path, help="record CSV of any length")
    pro.add_argument("-o", "--output", type=Path, required=True, help="vehicles CSV to write")
    pro.add_argument("--forces-dir", type=Path, help="folder for one axle-force CSV per vehicle")
    pro.add_argument("--json", type=Path, help="vehicles JSON to write")
    pro.add_argument("--method", choices=METHODS, default="smoother")
    pro.add_argument("--chunk", type=int, default=60_000, help="samples read at a time")

    ex = commands.add_parser("example", help="print a built-in example scenario (TOML)")
    ex.add_argument("name", nargs="?", default="table1", choices=EXAMPLES)
    return parser


def _print_identification(result, out=None) -> None:
    out = out or sys.stdout
    print(f"method: {result.method}   low-pass: {result.lowpass_label}", file=out)
    print(f"{'axle':>6} {'weight (kN)':>12} {'weight (t)':>11}", file=out)
    for axle, weight in enumerate(result.axle_weights):
        print(f"{axle + 1:>6} {weight / 1e3:12.2f} {weight / 9806.65:11.3f}", file=out)
    print(f"{'gross':>6} {result.gross_weight / 1e3:12.2f} {result.gross_weight / 9806.65:11.3f}",
          file=out)
    residuals = "  ".join(f"{n} {100 * r:.2f}%" for n, r in
                          zip(result.sensor_names, result.residuals, strict=True))
    print(f"rebuilt-response residuals: {residuals}", file=out)
    print(f"ill-conditioned steps left empty: {int(result.ill_conditioned.sum())} of "
          f"{result.time.size}", file=out)
    if result.force_std is not None:
        band = 2 * np.nanmean(result.force_std, axis=0)
        print("mean 95% band (+/- kN): " + ", ".join(f"{b / 1e3:.2f}" for b in band), file=out)
    print(f"quality: {quality_verdict(result)}", file=out)


def quality_verdict(result) -> str:
    """A plain-words verdict from the largest rebuilt-response residual."""
    worst = float(np.max(result.residuals))
    if worst < 0.03:
        return f"good (largest residual {100 * worst:.1f}% < 3%)"
    if worst < 0.10:
        return f"fair (largest residual {100 * worst:.1f}%, 3-10%)"
    return (f"poor (largest residual {100 * worst:.1f}% > 10%): check speed, axle offsets and "
            "entry time, or lower the low-pass cut-off")


def _scores(forces, truth, margin):
    n = min(len(forces), len(truth))
    forces, truth = forces[:n], truth[:n]
    mask = well_posed_mask(np.isfinite(truth), margin)
    return {
        "error_percent": identification_error(forces, truth).tolist(),
        "well_posed_error_percent": identification_error(forces, truth, mask).tolist(),
        "dynamic_error_percent": dynamic_error(forces, truth, mask).tolist(),
        "coverage": coverage(forces, truth).tolist(),
        "margin": margin,
    }


def _print_scores(scores, out=None) -> None:
    out = out or sys.stdout
    print(f"{'axle':>6} {'eq.24 whole (%)':>16} {'eq.24 well-posed (%)':>21} "
          f"{'dynamic part (%)':>17} {'coverage':>9}", file=out)
    for axle, values in enumerate(zip(scores["error_percent"], scores["well_posed_error_percent"],
                                      scores["dynamic_error_percent"], scores["coverage"],
                                      strict=True)):
        whole, posed, dynamic, cover = values
        print(f"{axle + 1:>6} {whole:16.2f} {posed:21.2f} {dynamic:17.2f} {cover:9.1%}", file=out)


def _check_times(time, reference, what):
    n = min(time.size, reference.size)
    if n < 2 or not np.allclose(time[:n], reference[:n], atol=1e-6 * (time[1] - time[0])):
        raise MovingForceError(f"{what}: the time columns do not match")


def run(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "example":
        sys.stdout.write(example_text(args.name))
        return 0
    if args.command == "simulate":
        from .report import plot_simulation
        from .simulate import simulate

        simulation = simulate(load_scenario(args.scenario), time_step=args.time_step,
                              progress=None)
        write_record(args.output, simulation.record)
        if args.forces:
            write_forces(args.forces, simulation.time, simulation.forces_on_span)
        if args.plot:
            plot_simulation(simulation, args.plot)
        peaks = np.abs(simulation.responses).max(axis=0)
        print(f"simulated {simulation.time.size} samples at "
              f"{simulation.scenario.record.sampling_rate:g} Hz (step {simulation.time_step:.3g} s)"
              f"; static axle weights (kN): "
              + ", ".join(f"{w / 1e3:.2f}" for w in simulation.static_axle_weights))
        print(f"peak {simulation.scenario.sensors.quantity} per sensor: "
              + ", ".join(f"{p:.4g}" for p in peaks))
        print(f"wrote {args.output}" + (f", {args.forces}" if args.forces else "")
              + (f", {args.plot}" if args.plot else ""))
        return 0
    if args.command == "identify":
        scenario = load_scenario(args.scenario)
        record = read_record(args.record, scenario)
        truth = None
        if args.truth:
            truth_time, truth = read_forces(args.truth)
            _check_times(truth_time, record.time, f"'{args.truth}' and '{args.record}'")
            if truth.shape[1] != scenario.axles:
                raise MovingForceError(f"'{args.truth}' has {truth.shape[1]} axles, the scenario "
                                       f"{scenario.axles}")
        options = {k: v for k, v in (("order", args.order),
                                      ("parameter_choice", args.parameter_choice),
                                      ("around_static", False if args.no_static_prior else None),
                                      ("force_noise", args.force_noise)) if v is not None}
        result = identify(scenario, record, method=args.method, lowpass=args.lowpass,
                          filter_target=args.filter_target,
                          condition_limit=args.condition_limit, raw=args.raw, options=options)
        write_forces(args.output, result.time, result.forces)
        if args.std:
            if result.force_std is None:
                raise MovingForceError("--std needs --method smoother (posterior deviations)")
            write_forces(args.std, result.time, result.force_std)
        summary = result.summary()
        _print_identification(result)
        if truth is not None:
            padded = np.full_like(result.forces, np.nan)
            n = min(len(truth), len(padded))
            padded[:n] = truth[:n]
            summary["scores"] = _scores(result.forces, padded, 0.05)
            _print_scores(summary["scores"])
            truth = padded
        if args.json:
            write_json(args.json, summary)
        if args.plot:
            from .report import plot_identification

            plot_identification(result, args.plot, truth)
        if args.rebuilt_plot:
            from .report import plot_rebuilt

            plot_rebuilt(result, record, args.rebuilt_plot)
        return 0
    if args.command == "compare":
        if not 0 <= args.margin < 0.5:
            raise MovingForceError(f"--margin must be in [0, 0.5), got {args.margin}")
        time, forces = read_forces(args.forces)
        truth_time, truth = read_forces(args.truth)
        _check_times(time, truth_time, f"'{args.forces}' and '{args.truth}'")
        if forces.shape[1] != truth.shape[1]:
            raise MovingForceError(f"'{args.forces}' has {forces.shape[1]} axles, "
                                   f"'{args.truth}' has {truth.shape[1]}")
        scores = _scores(forces, truth, args.margin)
        _print_scores(scores)
        if args.json:
            write_json(args.json, scores)
        return 0
    if args.command == "demo":
        return demo(args.out, args.noise)
    if args.command == "study":
        from .studies import load_study, run_study

        study = load_study(args.grid)
        rows = run_study(study, args.output, workers=args.workers)
        failed = sum(1 for r in rows if r.get("status", "ok") != "ok")
        print(f"{len(study.points())} points x {study.seeds} seeds x {len(study.variants())} "
              f"variants: {len(rows)} rows in {args.output}"
              + (f" ({failed} runs failed, see the status column)" if failed else ""))
        return 0
    if args.command == "reproduce":
        from .reproduce import reproduce

        reproduce(args.out, quick=args.quick, workers=args.workers)
        print(f"wrote {args.out}/report.html, table2-5.csv, sensitivity.csv, figure3-8.png")
        return 0
    if args.command == "plan":
        return plan(args)
    if args.command == "process":
        from .process import process, write_vehicles

        if args.chunk < 100:
            raise MovingForceError("--chunk must be at least 100 samples")
        rows = process(load_scenario(args.scenario), args.record, method=args.method,
                       forces_dir=args.forces_dir, chunk_samples=args.chunk)
        write_vehicles(args.output, rows)
        if args.json:
            write_json(args.json, {"vehicles": rows})
        identified = sum(1 for r in rows if np.isfinite(r["gross_weight"]))
        print(f"{len(rows)} vehicles found, {identified} identified; wrote {args.output}")
        for row in rows:
            gross = (f"{row['gross_weight'] / 1e3:8.1f} kN" if np.isfinite(row["gross_weight"])
                     else "       -   ")
            print(f"{row['vehicle']:>4}  t={row['entry_time']:8.3f} s  v={row['speed']:6.2f} m/s"
                  f"  {row['axles']} axles  {gross}  {row['quality']}")
        return 0
    raise AssertionError(args.command)  # argparse rejects unknown commands


def plan(args) -> int:
    """Print the Table 5 rule and simulated errors of candidate gauge counts."""
    import tomllib

    from .studies import plan_sensors

    scenario = load_scenario(args.scenario)  # validates the file, with the key named
    base = tomllib.loads(args.scenario.read_text())
    speeds = args.speeds or [scenario.vehicle.layout.speed]
    rate = args.sampling_rate or scenario.record.sampling_rate
    if rate <= 0 or args.seeds < 1:
        raise MovingForceError("--sampling-rate and --seeds must be positive")
    result = plan_sensors(base, speeds, rate, counts=[int(c) for c in args.counts],
                          noise=args.noise, target=args.target, seeds=args.seeds,
                          method=args.method)
    print(f"span {scenario.bridge.span:g} m, shortest axle spacing {result['spacing']:g} m, "
          f"sampling {rate:g} Hz")
    print(f"{'speed (m/s)':>12} {'sigma':>8} {'Table 5 gauges':>15}")
    for row in result["rule"]:
        gauges = row["paper_gauges"] or "N/A (sigma > 1.124)"
        print(f"{row['speed']:12g} {row['sigma']:8.3f} {gauges!s:>15}")
    print(f"simulated error (%, worse axle, well-posed part, {args.noise:g}% noise, "
          f"{args.method}; '-': the method cannot use that layout):")
    print(f"{'gauges':>8} " + " ".join(f"{c:>9g}" for c in speeds))
    for count in result["counts"]:
        cells = (result["errors"][(count, c)] for c in speeds)
        print(f"{count:>8} " + " ".join(f"{e:9.2f}" if np.isfinite(e) else f"{'-':>9}"
                                       for e in cells))
    best = result["recommended"]
    print(f"recommended: {best} evenly spaced gauges (target {args.target:g}%)" if best
          else f"no candidate meets {args.target:g}% at every speed")
    if args.json:
        write_json(args.json, {**result, "errors": {f"{k[0]}@{k[1]}": v
                                                     for k, v in result["errors"].items()}})
    return 0


def demo(out: Path, noise: float = 1.0) -> int:
    """Simulate the Table 1 case with noise, identify it, compare with the truth, plot."""
    from dataclasses import replace

    from .report import plot_identification, plot_rebuilt, plot_simulation
    from .simulate import simulate

    out.mkdir(parents=True, exist_ok=True)
    scenario = example_scenario("table1")
    scenario = scenario.with_changes(record=replace(scenario.record, noise_percent=noise))
    (out / "scenario.toml").write_text(
        example_text("table1").replace("noise_percent = 0.0", f"noise_percent = {noise:g}")
    )
    simulation = simulate(scenario)
    write_record(out / "record.csv", simulation.record)
    write_forces(out / "true_forces.csv", simulation.time, simulation.forces_on_span)
    plot_simulation(simulation, out / "simulation.png")
    print(f"Table 1 case (Chan et al. 1999): 27.4 m span, two axles 4 m apart at 20 m/s, "
          f"{noise:g}% noise (eq. 23)")
    print("true static axle weights (kN): "
          + ", ".join(f"{w / 1e3:.2f}" for w in simulation.static_axle_weights))
    truth = simulation.forces_on_span
    for method in ("static", "interpretive", "tikhonov", "smoother"):
        result = identify(scenario, simulation.record, method=method)
        print()
        _print_identification(result)
        scores = _scores(result.forces, truth, 0.05)
        _print_scores(scores)
        write_forces(out / f"forces_{method}.csv", result.time, result.forces)
        write_json(out / f"summary_{method}.json", {**result.summary(), "scores": scores})
        plot_identification(result, out / f"forces_{method}.png", truth)
        if method == "smoother":
            plot_rebuilt(result, simulation.record, out / "rebuilt_midspan.png")
    print(f"\nwrote {out}/: scenario.toml, record.csv, true_forces.csv, forces_*.csv, "
          "summary_*.json, simulation.png, forces_*.png, rebuilt_midspan.png")
    return 0


def main(argv=None) -> None:
    try:
        code = run(argv)
    except MovingForceError as error:
        print(f"movingforce: error: {error}", file=sys.stderr)
        code = EXIT_USER_ERROR
    except OSError as error:
        print(f"movingforce: error: {error.strerror}: {error.filename}", file=sys.stderr)
        code = EXIT_USER_ERROR
    sys.exit(code)


if __name__ == "__main__":
    main()
