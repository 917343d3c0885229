"""Command-line interface: a thin layer over the Python API.

One handler per subcommand; options shared by several subcommands come from parent parsers,
and the identification methods' own options are generated from the method registry, so the
CLI, the API and studies take the same names. Every user error - a bad option value included -
prints one line ``movingforce: error: ...`` and exits with status 2.

Before a handler runs, its output paths are checked against its input paths and against each
other (resolved, through symbolic and hard links): a command never overwrites its own input
or one of its outputs with another, and outputs go to regular files or new paths only (``-``
is standard output, for a CSV table or JSON; the report then goes to stderr). Every output is
then locked for the run (a second run into it is refused) and written atomically
(:func:`movingforce.formats.outputs.atomic_output`). Ctrl-C or SIGTERM stops a command with one
line and status 130 or 143 (a study keeps its finished rows).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import sys
import tomllib
import warnings
from pathlib import Path

from . import __version__
from .errors import MovingForceError, MovingForceWarning, ScenarioError
from .formats.extensions import check_extension
from .formats.files import read_forces, read_record, write_forces, write_json
from .formats.influence_line_files import write_influence_lines
from .formats.outputs import output_lock, standard_output
from .formats.paths import check_output, is_stdout, kind_of
from .identification import (
    DEFAULT_GROUP_SPACING,
    DEFAULT_METHOD,
    all_options,
    get_method,
    identify,
    method_names,
)
from .identification.text_report import format_identification, format_scores
from .scenario_files import EXAMPLES, example_text, load_scenario, read_scenario_data
from .schema import (
    BOOLEAN,
    INTEGER,
    INTEGERS,
    NUMBER,
    NUMBERS,
    POSITIVE,
    Range,
    argument_type,
)
from .studies.metrics import score_forces
from .studies.planning import PLAN_COUNTS

EXIT_USER_ERROR = 2
#: most gauges a plan may try, and most noise seeds per case (beyond: hours of runs)
MAX_PLAN_GAUGES, MAX_SEEDS = 200, 1000
#: simulations with more steps than this show a progress bar, on a terminal or not
LONG_SIMULATION_STEPS = 2e6
#: --plot keeps the record and the axle forces (samples x curves) in memory: at most this many
MAX_PLOT_CELLS = 5e7


class UsageError(MovingForceError):
    """A command line argparse refuses (unknown option, bad value, missing argument)."""


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (raised, printed by :func:`main`), no usage."""

    def error(self, message):
        raise UsageError(f"{message} (see '{self.prog} --help')")
MAX_LISTED = 100  # process lists every vehicle on the terminal up to this many


# --- argument types -------------------------------------------------------------------------

def _real(low=None, high=None, *, low_open=False, unit=""):
    """A number in [low, high] (``low_open``: above low), in the schema's words."""
    return argument_type(NUMBER, Range(low, high, low_open=low_open), unit=unit)


def _whole(high=None):
    """A whole number from 1 to ``high``."""
    return argument_type(INTEGER, Range(1, high))


_positive_int = _whole()
_positive_list = argument_type(NUMBERS, POSITIVE)
_count_list = argument_type(INTEGERS, Range(1, MAX_PLAN_GAUGES))
_number_list = argument_type(NUMBERS)
_positive_number = argument_type(NUMBER, POSITIVE)


def _lowpass_arg(text: str):
    """A cut-off frequency (Hz), ``default`` (the method's own) or ``none``."""
    if text.lower() in ("none", "default"):
        return text.lower() if text.lower() == "default" else None
    return _positive_number(text)


def _resample_arg(text: str):
    """``default``, ``off``, ``auto`` or a positive rate in Hz (the [record] resample key)."""
    if text.lower() in ("default", "off", "auto"):
        return text.lower()
    return _positive_number(text)


def _scenario_of(args):
    """The scenario and site of a command, with --resample over its [record] resample."""
    from dataclasses import replace

    scenario = load_scenario(args.scenario, args.site)
    if args.resample is None:
        return scenario
    return scenario.with_changes(record=replace(scenario.record, resample=args.resample))


# --- parent parsers: options shared by subcommands ------------------------------------------

def _method_parent() -> argparse.ArgumentParser:
    """--method, the filter, and every registered method's options (see identify.registry)."""
    parent = _Parser(add_help=False)
    group = parent.add_argument_group("identification")
    group.add_argument("--method", choices=method_names(), default=DEFAULT_METHOD,
                       help=f"identification method (default {DEFAULT_METHOD}): " + "; ".join(
                           f"{name}: {get_method(name).summary}" for name in method_names()))
    group.add_argument("--lowpass", type=_lowpass_arg, default="default", metavar="HZ|none",
                       help="zero-phase low-pass cut-off in Hz, 'none', or 'default' (the "
                            "method's own: 10%% of Nyquist for interpretive, none otherwise)")
    group.add_argument("--resample", type=_resample_arg, default=None,
                       metavar="default|off|auto|HZ",
                       help="identify on the band the model resolves: 'auto', a rate in Hz "
                            "dividing the record's, 'off', or 'default' (the method's: 'auto' "
                            "for smoother, 'off' otherwise; default: the scenario's [record] "
                            "resample, itself 'default' unless set)")
    group.add_argument("--filter-target", choices=("responses", "forces"), default="responses",
                       help="filter the responses (paper) or the identified forces")
    group.add_argument("--group-spacing", type=_real(0, unit=" m"), default=DEFAULT_GROUP_SPACING,
                       metavar="M", help="axles closer than this form a group (tandem, "
                       f"tridem), weighed together (default {DEFAULT_GROUP_SPACING:g} m)")
    for name, (option, users) in all_options().items():
        text = f"{', '.join(users)}: {option.help}".replace("%", "%%")
        if option.default is not None and option.type is not BOOLEAN:
            text += f" (default {option.default})"
        if option.type is BOOLEAN:
            group.add_argument(option.cli_flag, dest=name, action=argparse.BooleanOptionalAction,
                               default=None, help=text)
        else:
            group.add_argument(option.cli_flag, dest=name, default=None, choices=option.choices,
                               type=_option_type(option), help=text)
    return parent


def _option_type(option):
    """An argparse type for a method option in the schema's words (its type and constraint),
    and ``none`` (None, which the option then receives) when the option is nullable."""
    constraints = () if option.constraint is None else (option.constraint,)
    parse_value = argument_type(option.type, *constraints)

    def parse(text: str):
        if option.nullable and text.strip().lower() == "none":
            return NONE
        try:
            return parse_value(text)
        except argparse.ArgumentTypeError as error:
            if not option.nullable:
                raise
            raise argparse.ArgumentTypeError(f"{error} (or 'none')") from None

    parse.__name__ = parse_value.__name__
    return parse


class _NoneGiven:
    """``--option none``: distinct from an option not given (its dest stays None)."""

    def __repr__(self) -> str:
        return "None"


NONE = _NoneGiven()


def _workers_parent() -> argparse.ArgumentParser:
    from .studies.grids import WORKERS_PER_CPU

    parent = _Parser(add_help=False)
    parent.add_argument("--workers", type=_whole(WORKERS_PER_CPU * (os.cpu_count() or 1)),
                        help=f"local processes (default: all CPUs; at most {WORKERS_PER_CPU} "
                             "per CPU)")
    return parent


def method_settings(args) -> tuple[str, dict]:
    """The method and the options given on the command line, checked against the method."""
    method = get_method(args.method)
    given = {name: None if getattr(args, name) is NONE else getattr(args, name)
             for name in all_options() if getattr(args, name, None) is not None}
    stray = sorted(set(given) - set(method.option_names))
    if stray:
        option, users = all_options()[stray[0]]
        raise MovingForceError(f"{option.cli_flag} is an option of {', '.join(users)}, "
                               f"not of --method {method.name}")
    method.resolve_options(given)  # values checked before any file is read
    return method.name, given


# --- inputs and outputs: nothing overwritten, every output locked -----------------------------

def _same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one file: resolved (symbolic links) or one inode (hard links)."""
    if os.path.realpath(a) == os.path.realpath(b):  # (a symbolic link loop resolves too)
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_paths(inputs, outputs, folders=(), stdout=()) -> None:
    """Refuse, in one line, outputs that would overwrite an input or another output.

    Parameters
    ----------
    inputs, outputs : sequences of (label, path)
        Files read and files written; the label names the option (``-o``, ``--json``, ...).
    folders : sequence of (label, path, pattern)
        Output folders and the regular expression of the file names written into them.
    stdout : labels of the outputs that may be ``-`` (standard output: a CSV table or JSON).

    Raises
    ------
    MovingForceError
        An output is an input, two outputs are one file, an output is an existing folder,
        device, FIFO or socket (or a folder output an existing file), ``-`` for an output
        that is not a table or JSON, or an input lies in an output folder under a name that
        would be written there.
    """
    inputs = [(label, Path(path)) for label, path in inputs if path is not None]
    outputs = [(label, Path(path)) for label, path in outputs if path is not None]
    for i, (label, path) in enumerate(outputs):
        if is_stdout(path):
            if label not in stdout:
                raise MovingForceError(f"{label} -: standard output takes a CSV table or JSON "
                                       f"only; give {label} a file name")
            if any(is_stdout(given) for _, given in outputs[:i]):
                raise MovingForceError(f"two outputs name '-' (standard output): give "
                                       f"{label} a file name")
            continue
        for source, given in inputs:
            if _same_file(path, given):
                raise MovingForceError(f"{label} '{path}' is the input {source} '{given}': "
                                       "refusing to overwrite an input; write elsewhere")
        for other, given in outputs[:i]:
            if _same_file(path, given):
                raise MovingForceError(f"{other} and {label} both name '{path}': give each "
                                       "output its own file")
        if path.is_dir():
            raise MovingForceError(f"{label} '{path}' is a folder, not a file")
        try:
            check_output(path)
        except MovingForceError as error:
            raise MovingForceError(f"{label}: {error}") from None
    for label, folder, pattern in folders:
        if folder is None:
            continue
        folder = Path(folder)
        if folder.exists() and not folder.is_dir():
            kind = "a file" if folder.is_file() else kind_of(folder.stat().st_mode)
            raise MovingForceError(f"{label} '{folder}' is {kind}, not a folder")
        for source, given in [*inputs, *outputs]:
            if (Path(os.path.realpath(given)).parent == Path(os.path.realpath(folder))
                    and pattern.fullmatch(given.name)):
                raise MovingForceError(f"{label} '{folder}' would receive a file named like "
                                       f"{source} '{given}': refusing to overwrite it")


def _files_of(args, names) -> list:
    return [(label, getattr(args, dest, None)) for dest, label in names]


def _stdout_labels(args) -> list:
    """The labels of the command's outputs that may be ``-`` (standard output)."""
    return [label for dest, label in args.outputs if dest in args.stdout]


@contextlib.contextmanager
def _guarded(args, extra_inputs=()):
    """Check the command's paths (:func:`check_paths`) and lock its outputs for the block."""
    inputs = [*_files_of(args, args.inputs), *extra_inputs]
    outputs = _files_of(args, args.outputs)
    folders = [(label, getattr(args, dest, None), pattern)
               for dest, label, pattern in args.folders]
    check_paths(inputs, outputs, folders, _stdout_labels(args))
    for dest, label in args.outputs:  # what each output is written as: formats/extensions
        check_extension(getattr(args, dest, None), args.kinds[dest], label)
    with contextlib.ExitStack() as stack:
        for label, path in [*outputs, *((label, path) for label, path, _ in folders)]:
            if path is not None:
                try:
                    stack.enter_context(output_lock(path))
                except MovingForceError as error:
                    raise MovingForceError(f"{label}: {error}") from None
        yield


# --- handlers -------------------------------------------------------------------------------

def cmd_example(args) -> int:
    from .studies.examples import FOLDER_EXAMPLES, write_example

    if args.output is None:
        if args.name in FOLDER_EXAMPLES:
            raise MovingForceError(f"example {args.name} writes a folder of inputs: give "
                                   "-o DIR")
        sys.stdout.write(example_text(args.name))
        return 0
    written = write_example(args.name, args.output, force=args.force)
    print(f"wrote {len(written)} files into {args.output}: "
          + ", ".join(path.name for path in written))
    print(f"the commands that use them: {args.output / 'README.txt'}")
    return 0


def _simulation_scenario(path, time_step, site=None):
    """The scenario (with ``--site``'s sections), with ``--time-step`` checked as
    'simulation.time_step' would be (range, number of steps) and against the sampling
    interval; the messages name --time-step."""
    if time_step is None:
        return load_scenario(path, site)
    data = read_scenario_data(path, site)
    if isinstance(data.get("simulation"), dict):
        data["simulation"] = {**data["simulation"], "time_step": time_step}
    else:
        data.setdefault("simulation", {"time_step": time_step})
    from .scenario import scenario_from_dict

    try:
        scenario = scenario_from_dict(data)
    except ScenarioError as error:
        message = str(error).replace("scenario: 'simulation.time_step'", "--time-step")
        raise ScenarioError(message.replace("'simulation.time_step'", "--time-step")) from None
    interval = scenario.record.sampling_interval
    substeps = round(interval / time_step)
    if substeps < 1 or abs(substeps * time_step - interval) > 1e-9 * interval:
        raise MovingForceError(f"--time-step {time_step:g} s must divide the sampling interval "
                               f"{interval:g} s (1 / 'record.sampling_rate')")
    return scenario


def cmd_simulate(args) -> int:
    import types

    import numpy as np

    from .formats.figures import plot_simulation
    from .scenario import default_time_step
    from .simulate import check_resources, estimate_simulation, write_simulation

    scenario = _simulation_scenario(args.scenario, args.time_step, args.site)
    scenario.require_kinematics("simulate")
    step = scenario.simulation.time_step or default_time_step(scenario)
    duration = scenario.record.duration or scenario.crossing_end()
    long = duration / step > LONG_SIMULATION_STEPS  # minutes of work: show it, even off a tty
    samples = int(np.ceil(duration * scenario.record.sampling_rate - 1e-9)) + 1
    axles = sum(v.layout.axles for v in scenario.vehicles)
    collected = None
    if args.plot and is_stdout(args.output):
        raise MovingForceError("--plot reads the record back from -o: give -o a file name, "
                               "not '-'")
    if args.plot:
        cells = samples * (scenario.sensors.count + axles)
        if cells > MAX_PLOT_CELLS:
            raise MovingForceError(
                f"--plot draws every sample of every sensor and axle ({samples} samples x "
                f"{scenario.sensors.count + axles} curves, more than {MAX_PLOT_CELLS:.0e}): "
                "drop --plot for a record this long")
        collected = np.full((samples, axles), np.nan)

    def keep(time, columns, forces):
        rows = np.rint(time * scenario.record.sampling_rate).astype(np.int64)
        collected[rows[:, None], columns[None, :]] = forces

    if long:  # minutes of work: say what is coming (write_simulation refuses the impossible)
        estimate = estimate_simulation(scenario, args.output, args.forces)
        check_resources(estimate)
        print(f"movingforce: simulating {estimate.text()}", file=sys.stderr)
    # streamed: memory bounded whatever the length and the number of vehicles
    written = write_simulation(scenario, args.output, args.forces,
                               progress=True if long else None,
                               on_chunk=keep if collected is not None else None)
    if args.plot:
        record = read_record(args.output, scenario)
        time = np.asarray(record.time, dtype=float)
        plot_simulation(types.SimpleNamespace(record=record, time=time,
                                              forces_on_span=collected), args.plot)
    print(f"simulated {written.samples} samples at "
          f"{scenario.record.sampling_rate:g} Hz (step {written.time_step:.3g} s)"
          "; static axle weights (kN): "
          + ", ".join(f"{w / 1e3:.2f}" for w in written.static_axle_weights))
    from .formats.units import UNITS

    label, unit, scale = UNITS.get(scenario.sensors.quantity, (None, None, 1.0))
    if label is None:  # mixed quantities: each in SI
        print("peak per sensor (SI units): " + ", ".join(
            f"{name} {p:.4g}" for name, p in zip(scenario.sensors.names, written.peaks,
                                                 strict=True)))
    else:
        print(f"peak {label} per sensor ({unit.replace('$^2$', '^2')}): "
              + ", ".join(f"{scale * p:.4g}" for p in written.peaks))
    print(f"wrote {args.output}" + (f", {args.forces}" if args.forces else "")
          + (f", {args.plot}" if args.plot else ""))
    return 0


def _check_times(time, reference, what):
    import numpy as np

    n = min(time.size, reference.size)
    if n < 2 or not np.allclose(time[:n], reference[:n], atol=1e-6 * (time[1] - time[0])):
        raise MovingForceError(f"{what}: the time columns do not match")


def cmd_identify(args) -> int:
    import numpy as np

    method, options = method_settings(args)
    if args.std and get_method(method).name != "smoother":
        raise MovingForceError("--std needs --method smoother (posterior deviations)")
    scenario = _scenario_of(args)
    if args.wheels and any(v.wheel_lines is None for v in scenario.vehicles):
        raise MovingForceError("--wheels needs a deck ([bridge.deck] and [[lanes]]): a beam's "
                               "axles have no wheel lines")
    record = read_record(args.record, scenario)
    truth = None
    if args.truth:
        truth_time, truth = read_forces(args.truth)
        _check_times(truth_time, record.time, f"'{args.truth}' and '{args.record}'")
        if truth.shape[1] != scenario.axles:
            raise MovingForceError(f"'{args.truth}' has {truth.shape[1]} axles, the scenario "
                                   f"{scenario.axles}")
    result = identify(scenario, record, method=method, lowpass=args.lowpass,
                      filter_target=args.filter_target, group_spacing=args.group_spacing,
                      options=options, refine_kinematics=args.refine_kinematics,
                      find_lanes=args.find_lanes)
    clock = getattr(record, "clock", None)  # a timestamped record: ISO times out as well
    write_forces(args.output, result.time, result.forces, clock)
    if args.std:
        write_forces(args.std, result.time, result.force_std, clock)
    if args.wheels:  # every axle's force split by its left share (the summary's wheel_loads)
        shares = np.array([w["left_share"] for v in result.details["vehicles"]
                           for w in v["wheel_loads"]])
        wheels = np.stack([result.forces * shares, result.forces * (1 - shares)], axis=2)
        write_forces(args.wheels, result.time, wheels.reshape(len(result.time), -1), clock,
                     [f"axle_{a + 1}_{side}" for a in range(shares.size)
                      for side in ("left", "right")])
    summary = result.summary()
    if "kinematics" in result.details:
        from .identification.kinematics import kinematics_lines

        print("kinematics from the record (maximum likelihood, +- 1 standard deviation):")
        print("\n".join("  " + line for line in kinematics_lines(result.details["kinematics"])))
    print(format_identification(result))
    for vehicle in result.details.get("vehicles", ()):
        where = "" if vehicle["lane"] is None else f" in lane {vehicle['lane']}"
        if "transverse_offset" in vehicle:
            where += (f" ({vehicle['transverse_offset']:+.2f} +- "
                      f"{vehicle['transverse_offset_std']:.2f} m from its centre)")
        print(f"vehicle {vehicle['vehicle']}{where}: gross {vehicle['gross_weight'] / 1e3:.2f} kN")
        wheels = vehicle.get("wheel_loads", ())
        if any(w["determined"] for w in wheels):  # per axle; "?" where the gauges cannot split it
            print("  left / right wheels (kN): " + ", ".join(
                f"{w['left'] / 1e3:.1f} / {w['right'] / 1e3:.1f}" if w["determined"] else "?"
                for w in wheels))
    if truth is not None:
        padded = np.full_like(result.forces, np.nan)
        n = min(len(truth), len(padded))
        padded[:n] = truth[:n]
        truth = padded
        summary["scores"] = score_forces(result.forces, truth, 0.05)
        print(format_scores(summary["scores"]))
    if args.json:
        write_json(args.json, summary)
    if args.plot:
        from .formats.figures import plot_identification

        plot_identification(result, args.plot, truth)
    if args.rebuilt_plot:
        from .formats.figures import plot_rebuilt
        from .identification.signal_conditioning import condition_record

        with warnings.catch_warnings():  # said once already, by identify
            warnings.simplefilter("ignore", MovingForceWarning)
            measured = condition_record(scenario, record, detect_lines=False)[0]
        plot_rebuilt(result, measured, args.rebuilt_plot)
    return 0


def cmd_compare(args) -> int:
    if not 0 <= args.margin < 0.5:
        raise MovingForceError(f"--margin must be in [0, 0.5), got {args.margin}")
    time, forces = read_forces(args.forces)
    truth_time, truth = read_forces(args.truth)
    _check_times(time, truth_time, f"'{args.forces}' and '{args.truth}'")
    if forces.shape[1] != truth.shape[1]:
        raise MovingForceError(f"'{args.forces}' has {forces.shape[1]} axles, "
                               f"'{args.truth}' has {truth.shape[1]}")
    scores = score_forces(forces, truth, args.margin)
    print(format_scores(scores))
    if args.json:
        write_json(args.json, scores)
    return 0


def cmd_demo(args) -> int:
    from .studies.demo import run_demo

    run_demo(args.out, args.noise)
    return 0


def _study_base_file(path: Path):
    """The base scenario file a study TOML names (None: a built-in example or inline)."""
    with contextlib.suppress(OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        settings = data.get("study", {})
        base = settings.get("base", "table1") if isinstance(settings, dict) else None
        if "scenario" not in data and isinstance(base, str) and base not in EXAMPLES:
            return path.parent / base
    return None


def _study_on_site(study, site):
    """The study with ``--site``'s sections in place of its base scenario's, every grid point
    checked again on the new base."""
    from dataclasses import replace

    from .scenario_files import read_site_data, with_site
    from .studies.grids import build_scenario

    study = replace(study, base=with_site(study.base, read_site_data(site)))
    for point in study.points():
        build_scenario(study.base, point)
    return study


def cmd_study(args) -> int:
    from .studies.grids import load_study, run_study

    if args.scheduler and args.workers:
        raise MovingForceError("--workers and --scheduler exclude each other (the "
                               "scheduler's cluster has its own workers)")
    study = load_study(args.grid)
    check_paths([("base scenario", _study_base_file(args.grid))], [("-o", args.output)])
    if args.site:
        study = _study_on_site(study, args.site)
    rows = run_study(study, args.output, workers=args.workers, scheduler=args.scheduler)
    failed = sum(1 for r in rows if r.get("status", "ok") != "ok")
    print(f"{len(study.points())} points x {study.seeds} seeds x {len(study.variants())} "
          f"variants: {len(rows)} rows in {args.output}"
          + (f" ({failed} runs failed, see the status column)" if failed else ""))
    return 0


def cmd_reproduce(args) -> int:
    from .studies.reproduce import reproduce

    reproduce(args.out, quick=args.quick, workers=args.workers)
    print(f"wrote {args.out}/report.html, table2-5.csv, sensitivity.csv, figure3-8.png")
    return 0


def cmd_plan(args) -> int:
    from .scenario import scenario_from_dict
    from .studies.planning import (
        format_axle_detection_plan,
        format_plan,
        plan_as_json,
        plan_axle_detection,
        plan_sensors,
    )

    method, _ = method_settings(args)
    data = read_scenario_data(args.scenario, args.site)
    scenario = scenario_from_dict(data)  # validates the file, with the key named
    on_deck = (data.get("bridge") or {}).get("deck") is not None
    lanes = _plan_deck(scenario, args) if on_deck else None
    if on_deck:
        if args.speeds is None and args.counts is None and args.girders is None:
            return 0  # the gauge-count study on a deck runs when asked for
    elif args.girders is not None:
        raise MovingForceError("--girders is for a deck ([bridge.deck])")
    if not scenario.vehicles:
        raise ScenarioError("plan: the scenario describes no vehicle (a weigh-in-motion "
                            "site): give the [vehicle] the gauges are planned for")
    if not args.speeds:
        scenario.require_kinematics("plan (without --speeds)")
    speeds = args.speeds or [scenario.vehicles[0].layout.speed]
    rate = args.sampling_rate or scenario.record.sampling_rate
    if args.detection_only and scenario.axle_detection is None:
        raise ScenarioError("plan --detection-only: the scenario has no [axle_detection]")
    out = {}
    if not args.detection_only:
        study = {k: v for k, v in data.items() if k != "axle_detection"}  # gauges to weigh
        result = plan_sensors(study, speeds, rate, counts=args.counts or PLAN_COUNTS,
                              noise=args.noise, target=args.target, seeds=args.seeds,
                              method=method, workers=args.workers, girders=args.girders)
        print(format_plan(result, scenario.bridge.span, method))
        out = ({**lanes, "counts_study": plan_as_json(result)} if on_deck
               else plan_as_json(result))
    if scenario.axle_detection is not None:
        detection = plan_axle_detection(scenario, speeds, rate, noise=args.noise,
                                        tolerance=args.spacing_tolerance)
        print(format_axle_detection_plan(detection))
        out["axle_detection"] = detection
    if args.json:
        write_json(args.json, out)
    return 0


def _plan_deck(scenario, args) -> dict:
    """``plan`` on a deck: per-lane sensitivity of the gauges, vehicles side by side."""
    from .studies.deck_planning import format_deck_plan, plan_deck

    result = plan_deck(scenario)
    print(format_deck_plan(result))
    if args.json:
        write_json(args.json, result)
    return result


def cmd_process(args) -> int:
    import numpy as np

    from .field.process import process
    from .formats.recordio import expand

    method, options = method_settings(args)
    if args.chunk < 100:
        raise MovingForceError("--chunk must be at least 100 samples")
    if args.follow is not None:
        return _follow(args, method, options)
    rows = process(_scenario_of(args), args.records, method=method,
                   options=options, lowpass=args.lowpass, group_spacing=args.group_spacing,
                   forces_dir=args.forces_dir, chunk_samples=args.chunk, output=args.output,
                   workers=args.workers, scheduler=args.scheduler, strict=False,
                   refine_kinematics=args.refine_kinematics)
    if args.json:
        write_json(args.json, {"vehicles": rows})
    failed = [r for r in rows if str(r["quality"]).startswith("record not processed")]
    vehicles = [r for r in rows if r["vehicle"] is not None]
    identified = sum(1 for r in vehicles if np.isfinite(r["gross_weight"]))
    records = len(expand(args.records))
    print(f"{len(vehicles)} vehicles found, {identified} identified"
          + (f" in {records} records" if records > 1 else "") + f"; wrote {args.output}")
    if len(vehicles) <= MAX_LISTED:
        for row in vehicles:
            gross = (f"{row['gross_weight'] / 1e3:8.1f} kN" if np.isfinite(row["gross_weight"])
                     else "       -   ")
            when = row["entry_time"]
            when = f"{when:8.3f} s" if isinstance(when, float) else str(when)
            lane = f" lane {row['lane']}" if row.get("lane") is not None else ""
            print(f"{row['vehicle']:>4}  t={when}  v={row['speed']:6.2f} m/s"
                  f" {row['direction'] or '?':<13}{lane}  {row['axles']} axles  {gross}"
                  f"  {row['quality']}")
    if failed:
        first = failed[0]
        raise MovingForceError(f"{len(failed)} of {records} records could not be processed "
                               f"(their rows say why; rerun to retry them): {first['record']}: "
                               f"{first['quality'].removeprefix('record not processed: ')}")
    return 0


def _follow(args, method, options) -> int:
    from .field.follow import follow

    for name in ("json", "forces_dir"):
        if getattr(args, name) is not None:
            raise MovingForceError(f"--{name.replace('_', '-')} does not go with --follow "
                                   "(the dataset is the output)")
    if args.workers != 1 or args.scheduler:
        raise MovingForceError("--follow weighs files one by one in this process: drop "
                               "--workers/--scheduler")

    def log(message):
        print(f"movingforce: follow: {message}", file=sys.stderr, flush=True)

    follow(_scenario_of(args), args.follow, args.output, method=method,
           options=options, lowpass=args.lowpass, group_spacing=args.group_spacing,
           chunk_samples=args.chunk, refine_kinematics=args.refine_kinematics,
           settle=args.settle, log=log)
    return 0


def cmd_influence_lines(args) -> int:
    from .field.calibration import load_calibration
    from .field.influence_lines import measure_influence_lines

    calibration = load_calibration(args.calibration)
    check_paths(calibration.files, _files_of(args, args.outputs),
                stdout=_stdout_labels(args))
    runs = [(run.scenario, run.record, tuple(run.axle_weights)) for run in calibration.runs]
    fit = measure_influence_lines(runs,
                                  spacing=args.spacing, beyond_supports=args.beyond_supports,
                                  parameter_choice=args.parameter_choice)
    lines = fit.influence_lines
    write_influence_lines(lines, args.output)
    if args.json:
        write_json(args.json, fit.summary())
    if args.plot:
        from .field.influence_lines import plot_influence_lines

        plot_influence_lines(lines, args.plot)
    for lane, one in getattr(fit, "fits", {None: fit}).items():
        where = "" if lane is None else f"lane {lane}: "
        grid = one.influence_lines.positions
        print(f"{where}influence lines of {lines.count} gauges on {grid.size} positions "
              f"({grid[0]:g} to {grid[-1]:g} m) from {len(runs)} runs; lambda "
              f"({fit.parameter_choice}) " + ", ".join(f"{v:.3g}" for v in one.regularisation)
              + "; relative misfit " + ", ".join(f"{100 * v:.2f}%" for v in one.residuals))
    print(f"wrote {args.output}" + "".join(f", {p}" for p in (args.json, args.plot) if p))
    return 0


def cmd_calibrate(args) -> int:
    from .field.calibration import calibrate, load_calibration, write_report
    from .formats.outputs import write_text
    from .identification.signal_conditioning import conditioning_line

    calibration = load_calibration(args.calibration)
    check_paths(calibration.files, _files_of(args, args.outputs),
                stdout=_stdout_labels(args))
    result = calibrate(calibration, leave_one_out=bool(args.report or args.json))
    lines = None
    if args.influence_lines:
        from .field.calibration import measured_influence_lines

        lines = measured_influence_lines(result)
        write_influence_lines(lines.influence_lines, args.influence_lines)
    reference = (None if lines is None else
                 os.path.relpath(args.influence_lines.resolve(), args.output.resolve().parent))
    write_text(args.output, result.site_toml(reference))
    for name, value in result.parameters.items():
        print(f"{name:32s} {value:.5f} +- {result.uncertainties[name]:.5f}")
    for name, reason in result.dropped.items():
        print(f"{name:32s} not fitted: {reason}")
    for run in result.runs:
        if run.conditioning and (run.conditioning["removed"] or run.conditioning["notch_hz"]
                                 or run.conditioning["irregular_steps"]):
            print(f"{run.name}: {conditioning_line(run.conditioning)}")
        if run.kinematics:
            print(f"{run.name}: kinematics {run.kinematics_line()}")
    print(f"relative residual RMS {result.residuals_before.mean():.2%} before, "
          f"{result.residuals_after.mean():.2%} after")
    if args.json:
        write_json(args.json, result.to_dict())
    if args.report:
        write_report(result, args.report, lines)
    print(f"wrote {args.output}" + "".join(f", {p}" for p in (args.influence_lines, args.json,
                                                              args.report) if p))
    return 0


def cmd_accuracy(args) -> int:
    from .field.accuracy import (
        accuracy_class,
        format_accuracy,
        read_vehicle_table,
        relative_errors,
        shortfall_message,
    )

    measured = read_vehicle_table(args.measured)
    reference = read_vehicle_table(args.reference)
    errors = relative_errors(measured, reference, group_spacing=args.group_spacing)
    result = accuracy_class(errors, conditions=args.conditions, environment=args.environment)
    if result.shortfall:
        raise MovingForceError(shortfall_message(result))
    print(format_accuracy(result))
    if args.json:
        write_json(args.json, {**result.to_dict(), "unweighed": list(errors.unweighed),
                               **({} if errors.lanes is None
                                  else {"lanes": errors.lanes.to_dict()})})
    return 0


def cmd_report(args) -> int:
    from .field.traffic_report import traffic_report

    stats = traffic_report(args.vehicles, args.output, config=args.config,
                           reference=args.reference, forces_dir=args.forces_dir,
                           conditions=args.conditions, environment=args.environment,
                           json_output=args.json)
    counts = stats.overload_counts()
    print(f"wrote {args.output}" + (f", {args.json}" if args.json else "")
          + f": {len(stats.vehicles)} vehicles, {int(stats.usable.sum())} weighed, "
          f"{counts['any']} overloaded, {float(stats.esal[stats.usable].sum()):.1f} ESAL"
          + (f", COST 323 class {stats.accuracy.klass}" if stats.accuracy is not None else ""))
    return 0


# --- the parser -----------------------------------------------------------------------------

def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="movingforce",
        description=("The weights and axle forces of the vehicles crossing a bridge, from its "
                     "measured responses: simulate crossings, identify axle forces (Kalman/RTS "
                     "smoother, Tikhonov, the interpretive method, constant loads, measured "
                     "influence lines), process field records, calibrate a site, run studies. "
                     "SI units throughout."),
    )
    parser.add_argument("--version", action="version", version=f"movingforce {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    method = _method_parent()
    workers = _workers_parent()
    _add_simulate(commands)
    _add_identify(commands, method)
    _add_compare(commands)
    _add_demo(commands)
    _add_study(commands, workers)
    _add_reproduce(commands, workers)
    _add_plan(commands, method, workers)
    _add_process(commands, method)
    _add_accuracy(commands)
    _add_report(commands)
    _add_influence_lines(commands)
    _add_calibrate(commands)
    _add_example(commands)
    for command in commands.choices.values():
        _label_paths(command)
    return parser


def _add_simulate(commands) -> None:
    """The ``simulate`` command's arguments."""
    sim = commands.add_parser("simulate", help="simulate a crossing: record and true axle forces")
    sim.add_argument("scenario", type=Path, help="scenario TOML file")
    sim.add_argument("-o", "--output", type=Path, required=True,
                     help="record to write: .csv, .parquet or .h5")
    sim.add_argument("--forces", type=Path, help="true axle forces to write, .csv or .parquet")
    sim.add_argument("--plot", type=Path, help="PNG figure of responses and forces")
    sim.add_argument("--time-step", type=_real(0, low_open=True, unit=" s"),
                     help="integration step, s (divides 1/fs)")
    _site_option(sim)
    sim.set_defaults(handler=cmd_simulate, inputs=["scenario", "site"],
                     outputs=["output", "forces", "plot"], stdout=["output", "forces"],
                     kinds={"output": "record", "forces": "forces", "plot": "figure"})


def _add_identify(commands, method) -> None:
    """The ``identify`` command's arguments."""
    ide = commands.add_parser("identify", parents=[method],
                              help="identify axle forces from a record")
    ide.add_argument("scenario", type=Path, help="scenario TOML file (bridge, sensors, axles)")
    ide.add_argument("record", type=Path, help="record file, .csv, .parquet, .h5, .tdms or "
                     ".mat (time + one column per sensor)")
    ide.add_argument("-o", "--output", type=Path, required=True,
                     help="axle forces to write, .csv or .parquet")
    ide.add_argument("--json", type=Path, help="summary JSON to write")
    ide.add_argument("--std", type=Path,
                     help="smoother: CSV of the forces' posterior standard deviations")
    ide.add_argument("--wheels", type=Path,
                     help="on a deck: the wheel forces to write (axle_i_left, axle_i_right: "
                          "each axle's force split by its identified left share)")
    ide.add_argument("--plot", type=Path, help="PNG figure of the identified forces")
    ide.add_argument("--rebuilt-plot", type=Path, help="PNG of measured vs rebuilt response")
    ide.add_argument("--truth", type=Path, help="true forces CSV: overlay and score them")
    ide.add_argument("--refine-kinematics", action="store_true",
                     help="estimate speed, entry time and axle spacings from the record "
                          "(maximum likelihood within 5%%, 50 ms, 1.5 m of the given ones) "
                          "and identify with them (a speed or entry time the scenario does "
                          "not give is always found from the record)")
    ide.add_argument("--find-lanes", action="store_true",
                     help="on a deck: find each vehicle's lane and transverse offset from the "
                          "transverse distribution of the response (summary JSON: vehicles)")
    _site_option(ide)
    ide.set_defaults(handler=cmd_identify, inputs=["scenario", "record", "truth", "site"],
                     outputs=["output", "json", "std", "wheels", "plot", "rebuilt_plot"],
                     stdout=["output", "json", "std"],
                     kinds={"output": "forces", "json": "json", "std": "forces",
                            "wheels": "forces",
                            "plot": "figure", "rebuilt_plot": "figure"})


def _add_compare(commands) -> None:
    """The ``compare`` command's arguments."""
    cmp_ = commands.add_parser("compare", help="score identified forces against true ones")
    cmp_.add_argument("forces", type=Path, help="identified axle forces CSV")
    cmp_.add_argument("truth", type=Path, help="true axle forces CSV")
    cmp_.add_argument("--margin", type=_real(0), default=0.05,
                      help="well-posed part: axles at least this fraction of the span from "
                           "the supports (default 0.05)")
    cmp_.add_argument("--json", type=Path, help="scores JSON to write")
    cmp_.set_defaults(handler=cmd_compare, inputs=["forces", "truth"], outputs=["json"],
                      stdout=["json"], kinds={"json": "json"})


def _add_demo(commands) -> None:
    """The ``demo`` command's arguments."""
    demo = commands.add_parser("demo", help="the paper's Table 1 case end to end")
    demo.add_argument("--out", type=Path, default=Path("demo-output"), help="output folder")
    demo.add_argument("--noise", type=_real(0, unit="%"), default=1.0,
                      help="noise, percent (eq. 23)")
    demo.set_defaults(handler=cmd_demo, folders=[("out", ".*")])


def _add_study(commands, workers) -> None:
    """The ``study`` command's arguments."""
    stu = commands.add_parser("study", parents=[workers],
                              help="run a parametric study (grid TOML) to a CSV")
    stu.add_argument("grid", type=Path, help="study TOML: [study], [grid], [identify]")
    stu.add_argument("-o", "--output", type=Path, required=True,
                     help="results CSV (rerunning skips the points it already holds)")
    stu.add_argument("--scheduler", metavar="ADDRESS",
                     help="run the points on an existing Dask cluster (tcp://host:port)")
    _site_option(stu, "the base scenario's")
    stu.set_defaults(handler=cmd_study, inputs=["grid", "site"], outputs=["output"],
                     kinds={"output": "csv"})


def _add_reproduce(commands, workers) -> None:
    """The ``reproduce`` command's arguments."""
    rep = commands.add_parser("reproduce", parents=[workers],
                              help="reproduce the paper's tables and figures")
    rep.add_argument("--out", type=Path, default=Path("reproduction"), help="output folder")
    rep.add_argument("--quick", action="store_true", help="3 seeds and fewer rows")
    rep.set_defaults(handler=cmd_reproduce, folders=[("out", ".*")])


def _add_plan(commands, method, workers) -> None:
    """The ``plan`` command's arguments."""
    pla = commands.add_parser("plan", parents=[method, workers],
                              help="recommend the number of strain gauges")
    pla.add_argument("scenario", type=Path, help="scenario TOML (bridge, axle layout)")
    pla.add_argument("--speeds", type=_positive_list, help="comma-separated speeds, m/s "
                     "(default: the scenario's)")
    pla.add_argument("--sampling-rate", type=_real(0, low_open=True, unit=" Hz"),
                     help="Hz (default: the scenario's)")
    pla.add_argument("--noise", type=_real(0, unit="%"), default=2.0,
                     help="noise, percent (eq. 23)")
    pla.add_argument("--target", type=_real(0, low_open=True, unit="%"), default=5.0,
                     help="error target, percent")
    pla.add_argument("--counts", type=_count_list, default=None,
                     help="candidate gauge counts, comma-separated (default "
                     f"{','.join(map(str, PLAN_COUNTS))}; on a deck: stations on each girder)")
    pla.add_argument("--girders", type=_number_list, default=None, metavar="Y,...",
                     help="on a deck: the girder lines (m across) the stations go on "
                     "(default: every girder)")
    pla.add_argument("--seeds", type=_whole(MAX_SEEDS), default=3, help="noise seeds per case")
    pla.add_argument("--json", type=Path, help="plan JSON to write")
    pla.add_argument("--detection-only", action="store_true",
                     help="only the closed-form plan of the [axle_detection] sensors")
    pla.add_argument("--spacing-tolerance", type=_real(0, low_open=True, unit="%"),
                     default=3.0, help="axle spacing tolerance for the recommended rate, "
                     "percent")
    _site_option(pla)
    pla.set_defaults(handler=cmd_plan, inputs=["scenario", "site"], outputs=["json"],
                     stdout=["json"], kinds={"json": "json"})


def _add_process(commands, method) -> None:
    """The ``process`` command's arguments."""
    from .field.process import VEHICLE_FORCES  # the per-vehicle files process writes

    pro = commands.add_parser("process", parents=[method],
                              help="every vehicle of field records (any length, any number)")
    pro.add_argument("scenario", type=Path, help="scenario TOML: bridge, sensors, "
                     "[axle_sensors] (or the vehicle's speed and axles)")
    pro.add_argument("records", nargs="*", metavar="REC",
                     help="record files (.csv, .parquet, .h5, .tdms, .mat) or globs; "
                          "consecutive files are joined (none with --follow)")
    pro.add_argument("--follow", type=Path, metavar="DIR",
                     help="watch a logger's folder: weigh each record once it is complete "
                          "into the Parquet dataset -o OUT.parquet (one part per file; a "
                          "restart resumes; stop with Ctrl-C or SIGTERM)")
    pro.add_argument("--settle", type=_real(0, unit=" s"), default=5.0, metavar="S",
                     help="--follow: seconds a file's size must stay unchanged before it is "
                          "taken (default 5)")
    pro.add_argument("-o", "--output", type=Path, required=True,
                     help="vehicles table to write, .csv or .parquet (with several records, "
                          "a rerun skips those it already holds: see OUTPUT.journal.jsonl)")
    where = pro.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_int, default=1,
                       help="records in parallel on a local Dask cluster of N processes "
                            "(default 1: in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="records in parallel on an existing Dask cluster "
                            "(tcp://host:port)")
    pro.add_argument("--forces-dir", type=Path, help="folder for one axle-force CSV per vehicle")
    pro.add_argument("--json", type=Path, help="vehicles JSON to write")
    pro.add_argument("--chunk", type=int, default=60_000, help="samples read at a time")
    pro.add_argument("--refine-kinematics", action="store_true",
                     help="estimate speed, entry time and axle spacings from the bridge "
                          "response: for every vehicle without axle detectors, and where the "
                          "response rejects the detected ones")
    _site_option(pro)
    pro.set_defaults(handler=cmd_process, inputs=["scenario", "site"],
                     outputs=["output", "json"],
                     folders=[("forces_dir", VEHICLE_FORCES.pattern)], stdout=["json"],
                     kinds={"output": "table", "json": "json"})


def _add_accuracy(commands) -> None:
    """The ``accuracy`` command's arguments."""
    acc = commands.add_parser("accuracy", help="COST 323 accuracy class of weighed vehicles "
                              "against their reference (static) weights")
    acc.add_argument("measured", type=Path, help="vehicles CSV as process writes it")
    acc.add_argument("reference", type=Path, help="reference vehicles CSV (same columns: "
                     "vehicle, gross_weight, axle_weights, axle_spacings, speed)")
    acc.add_argument("--conditions", choices=("r1", "r2", "RR1", "RR2"), default="r2",
                     help="test conditions: r1 full repeatability ... RR2 full "
                          "reproducibility (default r2)")
    acc.add_argument("--environment", choices=("I", "II", "III"), default="II",
                     help="environmental repeatability (default II)")
    acc.add_argument("--group-spacing", type=_real(0, unit=" m"), default=DEFAULT_GROUP_SPACING,
                     metavar="M",
                     help=f"axles closer than this form a group (default "
                          f"{DEFAULT_GROUP_SPACING:g} m)")
    acc.add_argument("--json", type=Path, help="classes JSON to write")
    acc.set_defaults(handler=cmd_accuracy, inputs=["measured", "reference"], outputs=["json"],
                     stdout=["json"], kinds={"json": "json"})


def _add_report(commands) -> None:
    """The ``report`` command's arguments."""
    rep = commands.add_parser("report", help="traffic report (HTML) of vehicle tables: "
                              "classes, counts per hour, weights, speeds, overloads, ESAL")
    rep.add_argument("vehicles", nargs="+", metavar="VEHICLES",
                     help="vehicle tables as process writes them (.csv or .parquet), "
                          "concatenated")
    rep.add_argument("-o", "--output", type=Path, required=True, help="HTML report to write")
    rep.add_argument("--config", type=Path, metavar="REPORT.toml",
                     help="[[classes]] rules, [limits], [esal], [checks], [report] "
                          "(default: the README's scheme, EU limits, 80 kN axle)")
    rep.add_argument("--reference", type=Path, metavar="REF.csv",
                     help="reference vehicles CSV: add the COST 323 accuracy class")
    rep.add_argument("--forces-dir", type=Path, metavar="DIR",
                     help="the folder process --forces-dir wrote: plot the heaviest "
                          "vehicles' axle forces")
    rep.add_argument("--conditions", choices=("r1", "r2", "RR1", "RR2"), default="r2",
                     help="COST 323 test conditions, with --reference (default r2)")
    rep.add_argument("--environment", choices=("I", "II", "III"), default="II",
                     help="COST 323 environment, with --reference (default II)")
    rep.add_argument("--json", type=Path, help="statistics JSON to write")
    rep.set_defaults(handler=cmd_report, inputs=["config", "reference"],
                     outputs=["output", "json"], stdout=["json"],
                     kinds={"output": "html", "json": "json"})


def _add_influence_lines(commands) -> None:
    """The ``influence-lines`` command's arguments."""
    inf = commands.add_parser("influence-lines", help="measure the gauges' influence lines "
                              "from calibration crossings of trucks of known axle weights")
    inf.add_argument("calibration", type=Path, help="calibration TOML: [calibration] site, "
                     "[[calibration.runs]] scenario, record, axle_weights (N)")
    inf.add_argument("-o", "--output", type=Path, required=True,
                     help="influence lines CSV to write (position, one column per gauge)")
    inf.add_argument("--spacing", type=_real(0, low_open=True, unit=" m"),
                     help="grid spacing, m (default: bridge length / 200)")
    inf.add_argument("--beyond-supports", choices=("free", "zero"), default="free",
                     help="fit the lines beyond the end supports too (default) or hold them "
                          "at zero there (rigid supports, slow crossings)")
    inf.add_argument("--parameter-choice", choices=("gcv", "lcurve"), default="gcv",
                     help="how the regularisation is chosen per gauge (default gcv)")
    inf.add_argument("--plot", type=Path, help="PNG figure of the influence lines")
    inf.add_argument("--json", type=Path, help="summary JSON (lambda, misfit per gauge)")
    inf.set_defaults(handler=cmd_influence_lines, inputs=["calibration"],
                     outputs=["output", "json", "plot"],
                     stdout=["output", "json"],
                     kinds={"output": "csv", "json": "json", "plot": "figure"})


def _add_calibrate(commands) -> None:
    """The ``calibrate`` command's arguments."""
    cal = commands.add_parser("calibrate", help="fit the site's model (EI, weaker zones, "
                              "gauge factors, damping) to runs of pre-weighed trucks")
    cal.add_argument("calibration", type=Path, help="calibration TOML: [calibration] site, "
                     "[[calibration.runs]] scenario, record, axle_weights")
    cal.add_argument("-o", "--output", type=Path, required=True,
                     help="calibrated site TOML to write (for --site)")
    cal.add_argument("--json", type=Path, help="fit JSON to write")
    cal.add_argument("--report", type=Path, help="HTML report to write (with the calibration "
                     "truck weighed leave-one-run-out)")
    cal.add_argument("--influence-lines", type=Path, metavar="IL.csv",
                     help="also measure each gauge's influence line from the runs, write them "
                          "here and name them in the site's [influence_lines] (for --method "
                          "influence_line)")
    cal.set_defaults(handler=cmd_calibrate, inputs=["calibration"],
                     outputs=["output", "influence_lines", "json", "report"], stdout=["json"],
                     kinds={"output": "toml", "influence_lines": "csv", "json": "json",
                            "report": "html"})



def _add_example(commands) -> None:
    """The ``example`` command's arguments."""
    from .studies.examples import ALL_EXAMPLES

    ex = commands.add_parser("example", help="ready inputs of a workflow written into a folder "
                             "(-o DIR, with a README.txt of the commands), or a built-in "
                             "scenario printed (TOML)")
    ex.add_argument("name", nargs="?", default="table1", choices=ALL_EXAMPLES,
                    help="site: weigh-in-motion site with detectors and a record of twelve "
                         "trucks; traffic: a site without detectors; calibration: runs of a "
                         "pre-weighed truck; table1, articulated: the built-in scenarios")
    ex.add_argument("-o", "--output", type=Path, metavar="DIR",
                    help="folder to write the example into (new or empty)")
    ex.add_argument("--force", action="store_true",
                    help="write into a folder that is not empty (the example's files replaced)")
    ex.set_defaults(handler=cmd_example, folders=[("output", ".*")])



def _site_option(command: argparse.ArgumentParser, whose: str = "the scenario's") -> None:
    from .scenario import SCENARIO
    from .scenario_files import SITE_SECTIONS

    sections = ", ".join(f"[{s}]" for s in SITE_SECTIONS if SCENARIO.key(s) is not None)
    command.add_argument("--site", type=Path, metavar="SITE.toml",
                         help=f"site TOML (as calibrate writes it): its {sections} replace "
                              f"{whose}")


def _label_paths(command: argparse.ArgumentParser) -> None:
    """Turn a subcommand's ``inputs``/``outputs``/``folders`` dests into (dest, label) pairs,
    the label being how the command line spells the argument (``-o``, ``--json``, ``record``)."""
    labels = {action.dest: (action.option_strings[0] if action.option_strings else action.dest)
              for action in command._actions}
    defaults = {name: command.get_default(name) or [] for name in ("inputs", "outputs",
                                                                    "folders", "stdout")}
    command.set_defaults(
        stdout=set(defaults["stdout"]),
        inputs=[(dest, labels[dest]) for dest in defaults["inputs"]],
        outputs=[(dest, labels[dest]) for dest in defaults["outputs"]],
        folders=[(dest, labels[dest], re.compile(pattern))
                 for dest, pattern in defaults["folders"]])


#: Subcommands that run numba kernels (movingforce.model.numerics), and the work whose
#: kernels they call (numerics.ENTRY_KERNELS; both by default).
COMPILED_COMMANDS = {"simulate", "identify", "process", "study", "demo", "reproduce", "plan",
                     "calibrate"}
COMMAND_KERNELS = {"simulate": ("simulation",), "identify": ("identification",),
                   "process": ("identification",)}


def compiling_notice(command: str, always: bool = False) -> bool:
    """Say "compiling (first run only)" on stderr when numba has no valid cache of a kernel
    the command calls.

    Numba compiles the kernels on their first call (about 20 s on one core) and caches them
    beside the sources; without a word the first run looks hung. Every kernel is compiled
    once for all sizes, so a cached version means no compilation later either. Like the
    progress bars, the notice is for a person at a terminal: off one (a pipe, a log, CI)
    stderr keeps to the one-line errors, unless ``always``. Returns whether it said so.
    """
    if command not in COMPILED_COMMANDS or not (always or sys.stderr.isatty()):
        return False
    try:
        from .model import numerics

        works = COMMAND_KERNELS.get(command, tuple(numerics.ENTRY_KERNELS))
        stale = not all(numerics.compiled(work) for work in works)
    except Exception:  # noqa: BLE001 - numba internals: never let the notice break a run
        return False
    if stale:
        print("movingforce: compiling (first run only, about 20 s) ...", file=sys.stderr,
              flush=True)
    return stale


def run(argv=None) -> int:
    """Parse ``argv``, check and lock the command's paths, run its handler; the exit status."""
    args = _parser().parse_args(argv)
    extra = []
    if args.command == "process" and args.follow is not None:
        if args.records:
            raise MovingForceError("--follow watches a folder: give no record files with it")
        # the output is the dataset folder, written part by part (its own checks: follow)
        args.outputs = [(dest, label) for dest, label in args.outputs if dest != "output"]
        args.folders = [*args.folders, ("output", "-o", re.compile(r"[._]?part-.*|_follow.*"))]
        extra = [("--follow", args.follow)]
    elif args.command == "process":  # the records are inputs too (paths or globs)
        from .formats.recordio import expand

        if not args.records:
            raise MovingForceError("process: give record files (or --follow DIR)")
        extra = [("REC", Path(path)) for path in expand(args.records)]
    elif args.command == "report":
        extra = [("VEHICLES", Path(path)) for path in args.vehicles]
    with _guarded(args, extra):
        compiling_notice(args.command)
        if not any(is_stdout(getattr(args, dest, None)) for dest, _ in args.outputs):
            return args.handler(args)
        # an output on standard output: the command's own report goes to standard error
        with standard_output(sys.stdout), contextlib.redirect_stdout(sys.stderr):
            return args.handler(args)


def _print_warning(message, category, filename, lineno, file=None, line=None):
    """Our warnings as one line on stderr; others as Python prints them."""
    if issubclass(category, MovingForceWarning):
        print(f"movingforce: warning: {message}", file=sys.stderr)
    else:
        _python_showwarning(message, category, filename, lineno, file, line)


_python_showwarning = warnings.showwarning


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that work in progress is stopped the same way."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def main(argv=None) -> None:
    """The ``movingforce`` command: run it and exit with its status.

    0 on success, 2 on a user error (one line ``movingforce: error: ...`` on stderr), 130 on
    Ctrl-C and 143 on SIGTERM (one line saying what was kept).
    """
    warnings.showwarning = _print_warning
    in_main_thread = _main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main_thread else None
    try:
        code = run(argv)
    except MovingForceError as error:
        print(f"movingforce: error: {error}", file=sys.stderr)
        code = EXIT_USER_ERROR
    except OSError as error:
        where = f": {error.filename}" if error.filename else ""
        print(f"movingforce: error: {error.strerror or error}{where}", file=sys.stderr)
        code = EXIT_USER_ERROR
    except KeyboardInterrupt as interrupt:  # Ctrl-C, or SIGTERM through _on_sigterm
        code = _interrupted(interrupt)
    except SystemError as error:  # a signal that arrived in compiled (numba) code
        interrupt = _interrupt_behind(error)
        if interrupt is None:
            raise
        code = _interrupted(interrupt)
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)
    sys.exit(code)


def _interrupt_behind(error: BaseException):
    """The KeyboardInterrupt an error was raised from (numba wraps it in SystemErrors)."""
    seen = 0
    while error is not None and seen < 20:
        if isinstance(error, KeyboardInterrupt):
            return error
        error, seen = error.__cause__ or error.__context__, seen + 1
    return None


def _interrupted(interrupt: KeyboardInterrupt) -> int:
    """Say in one line what an interrupt stopped (and kept); its exit status, 128 + signal."""
    terminated = isinstance(interrupt, _Terminated) or isinstance(interrupt.__context__,
                                                                   _Terminated)
    print(f"movingforce: {str(interrupt) or 'interrupted'}", file=sys.stderr)
    return 128 + (signal.SIGTERM if terminated else signal.SIGINT)


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


if __name__ == "__main__":
    main()
