"""Parametric studies: grids of simulate -> noise -> identify -> score, run in parallel.

A study is a base scenario, a grid of scenario overrides, a grid of identification options and
a number of noise seeds. Every *point* of the scenario grid is simulated once (noise-free); each
seed then adds its noise and every identification variant is scored against the true forces.
One tidy row per (point, seed, variant) goes to a CSV file.

Runs are deterministic for a given study whatever the number of workers (the noise of seed s is
drawn from ``first_seed + s`` alone) and resumable. Every row carries its key: ``point`` (a
hash of the base scenario and the point's overrides), ``seed`` and ``variant`` (a hash of the
method, its options with their defaults filled in, the filter and the scoring margin). A rerun
into the same output runs only the keys it does not hold - more seeds, another method or
another base scenario are run, finished ones are kept - and rows of other studies in the file
are kept too. The output is validated before a resume (a file that is not a study output is
refused; a last row cut by a killed run is dropped and run again), locked while a study writes
it (a second run into it is refused), appended to point by point and finally rewritten
atomically. Points run in this process, or on the engine ``process`` uses
(:mod:`movingforce.field.engine`: local Dask workers, or an existing cluster). On Ctrl-C
(KeyboardInterrupt) pending points are cancelled, the workers are stopped and the finished rows
are kept.

Scenario overrides are dotted keys of the scenario TOML (``"bridge.span"``,
``"record.noise_percent"``, ``"vehicle.speed"``, ...) plus three conveniences:

* ``"vehicle.axle_spacings"``: consecutive axle spacings (m), e.g. ``[1.3, 4.0]``;
* ``"sensors.count"``: that many sensors evenly spaced, at L/(c+1) ... cL/(c+1); on a deck
  that many stations on each girder line of ``sensors.transverse_positions`` (its distinct
  values, in order), their per-gauge keys carried per line;
* when the span changes and the sensors are not overridden, they keep their fractions of span
  (on a deck their transverse positions stay).

``"vehicle.key"`` on a base of one ``[[vehicles]]`` table changes that vehicle.
"""

from __future__ import annotations

import contextlib
import copy
import csv
import hashlib
import io
import itertools
import json
import os
import re
import signal
import threading
import time
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MovingForceError, MovingForceWarning, ScenarioError
from ..formats.files import read_toml, rows_text, table_columns, write_rows
from ..formats.journal import append_journal, read_journal
from ..formats.outputs import output_lock
from ..identification import DEFAULT_METHOD, all_options, get_method, identify, method_names
from ..model.measure import measure
from ..scenario import SCENARIO, Scenario, scenario_from_dict
from ..scenario_files import EXAMPLES, example_text, read_scenario_data
from ..schema import INTEGER, LIST, NUMBER, STRING, TABLE, Key, OneOf, Range, Table, validate
from .metrics import coverage, dynamic_error, identification_error, well_posed_mask

#: identify() arguments every method takes; the methods' own options come from the registry.
IDENTIFY_ARGUMENTS = {"method", "lowpass", "filter_target"}
IDENTIFY_OPTIONS = IDENTIFY_ARGUMENTS | set(all_options())
METHODS = method_names()
TEXT_COLUMNS = {"point", "variant", "status"}  # never read back as numbers
KEY_COLUMNS = ("point", "seed", "variant")  # a row's key: what a resume skips
#: most local workers per CPU: beyond, processes only add memory (about 250 MB each)
WORKERS_PER_CPU = 4
_ID = re.compile(r"[0-9a-f]{12}")


class StudyInterrupted(KeyboardInterrupt):
    """A study stopped by Ctrl-C (or SIGTERM through the CLI); its message says what was kept."""


@dataclass(frozen=True)
class Study:
    """A study: base scenario (as a TOML dictionary), grids, seeds.

    Attributes
    ----------
    base : dict, the scenario TOML layout.
    grid : dict of dotted key -> list of values (scenario overrides).
    identify : dict of option -> list of values (``identify()`` keyword arguments).
    seeds : noise seeds per point.
    first_seed : seed of the first noise realisation.
    margin : well-posed part margin (fraction of span) for the scores.
    """

    base: dict
    grid: dict = field(default_factory=dict)
    identify: dict = field(default_factory=lambda: {"method": [DEFAULT_METHOD]})
    seeds: int = 1
    first_seed: int = 0
    margin: float = 0.05

    def points(self) -> list[dict]:
        """Scenario-override dictionaries, in a fixed order (cartesian product of the grid)."""
        keys = sorted(self.grid)
        return [dict(zip(keys, values, strict=True))
                for values in itertools.product(*(self.grid[k] for k in keys))]

    def variants(self) -> list[dict]:
        """Identification settings (cartesian product), each method with only its options.

        Every option value is checked against its method's declaration; an option that none
        of the study's methods takes is refused.
        """
        keys = sorted(self.identify)
        methods = [get_method(m) for m in self.identify.get("method", [DEFAULT_METHOD])]
        taken = IDENTIFY_ARGUMENTS.union(*(m.option_names for m in methods))
        stray = sorted(set(keys) - taken)
        if stray:
            raise ScenarioError(
                f"study: identify option '{stray[0]}' is taken by none of the methods "
                f"{', '.join(m.name for m in methods)}")
        out = []
        for values in itertools.product(*(self.identify[k] for k in keys)):
            variant = dict(zip(keys, values, strict=True))
            method = get_method(variant.get("method", DEFAULT_METHOD))
            variant = {k: v for k, v in variant.items()
                       if k in IDENTIFY_ARGUMENTS or k in method.option_names}
            options = {k: v for k, v in variant.items() if k not in IDENTIFY_ARGUMENTS}
            try:
                method.resolve_options(options)
            except MovingForceError as error:
                raise ScenarioError(f"study: {error}") from None
            if (method.default_lowpass_fraction is None
                    and str(variant.get("lowpass")).lower() == "default"):
                variant["lowpass"] = None  # the same as no filter for these methods
            if variant not in out:
                out.append(variant)
        return out


def load_study(path) -> Study:
    """Read a study TOML file (see the README)."""
    path = Path(path)
    data = read_toml(path, "study")
    return study_from_dict(data, path.parent, source=path)


MAX_STUDY_RUNS = 100_000
"""Most runs (grid points x seeds x variants) a study may have: each is a row of the output and
seconds of work; beyond, split the study (the output of one resumes into another's)."""

MAX_STUDY_HOURS = 168.0
"""Longest study started, hours of estimated work on the workers given (a week)."""

SECONDS_PER_RUN_SAMPLE = 1e-3
"""Estimated work of one run per record sample, s on one core (the smoother identifies the
Table 1 crossing, 1571 samples, in about 1 s; tikhonov takes about three times that)."""


def _count(lists) -> int:
    """The number of combinations of a grid of lists, without listing them."""
    return int(np.prod([len(v) for v in lists], dtype=object)) if lists else 1


def study_size(study: Study, workers: int | None = None) -> tuple[int, int, int, float]:
    """(points, variants, runs, estimated seconds) of a study, from the lengths of its lists
    and the base scenario's first point (nothing is listed, simulated or identified).

    The estimate is per record sample (:data:`SECONDS_PER_RUN_SAMPLE`) on ``workers``
    processes (default: every CPU); variants are counted before duplicates are merged.
    """
    from ..simulate import estimate_simulation

    points = _count(list(study.grid.values()))
    variants = _count(list(study.identify.values()))
    runs = points * study.seeds * variants
    first = {key: values[0] for key, values in study.grid.items()}
    samples = estimate_simulation(build_scenario(study.base, first), None).samples
    seconds = runs * samples * SECONDS_PER_RUN_SAMPLE / (workers or os.cpu_count() or 1)
    return points, variants, runs, seconds


def check_study_size(study: Study, workers: int | None = None) -> None:
    """Refuse, before any work, a study of more than :data:`MAX_STUDY_RUNS` runs or
    :data:`MAX_STUDY_HOURS` of estimated work, in one line with the estimate."""
    points = _count(list(study.grid.values()))
    runs = points * study.seeds * _count(list(study.identify.values()))
    if runs > MAX_STUDY_RUNS:  # said without building a scenario: the count alone is enough
        raise ScenarioError(
            f"study: {points:.3g} grid points x {study.seeds:.3g} seeds x "
            f"{_count(list(study.identify.values())):.3g} variants = {runs:.3g} runs, more "
            f"than {MAX_STUDY_RUNS}: split the study (rerun into the same output resumes it)")
    points, variants, runs, seconds = study_size(study, workers)
    if seconds > MAX_STUDY_HOURS * 3600:
        raise ScenarioError(
            f"study: {runs} runs ({points} points x {study.seeds} seeds x {variants} variants) "
            f"would take about {seconds / 3600:.3g} h on {workers or os.cpu_count() or 1} "
            f"workers, more than {MAX_STUDY_HOURS:g} h: split the study")


STUDY_SETTINGS = Table((
    Key("base", STRING, "table1"),  # a built-in example or a scenario file next to the study
    Key("seeds", INTEGER, 1, Range(1)),
    Key("first_seed", INTEGER, 0, Range(0)),  # numpy's generators refuse negative seeds
    Key("margin", NUMBER, 0.05, Range(0, 0.5, high_open=True)),  # fraction of the span
))

STUDY = Table(
    (
        Key("study", TABLE, {}, table=STUDY_SETTINGS),
        Key("grid", TABLE, {}, table=Table((), other=Key("", LIST))),
        Key("identify", TABLE, {"method": ["smoother"]}, table=Table(
            tuple(Key(o, LIST, constraint=OneOf(METHODS, "names an unknown method")
                      if o == "method" else ()) for o in sorted(IDENTIFY_OPTIONS)),
            noun="identify option")),
        Key("scenario", TABLE),  # an inline base scenario, checked with each grid point
    ),
    noun="section",
)
"""The study document: [study] settings, [grid] overrides, [identify] options, [scenario]."""


def study_from_dict(data: dict, folder: Path = Path("."), source=None) -> Study:
    """Validate a study dictionary: [study] settings, [grid] overrides, [identify] options.

    ``folder`` is where a ``base`` scenario file is looked for; ``source`` is the study
    file itself (a base naming it is refused). Its size is checked (:func:`check_study_size`)
    before each grid point is built; an empty ``[grid]`` is warned about.
    """
    values = validate(data, STUDY, "study")
    settings = values["study"]
    if values["scenario"] is not None:
        base = values["scenario"]
    else:
        name = settings["base"]
        if name in EXAMPLES:
            base = tomllib.loads(example_text(name))
        else:
            if source is not None and _same_path(Path(folder) / name, Path(source)):
                raise ScenarioError(f"study: 'study.base' = {name!r} names the study file "
                                    "itself; give a scenario file (or a built-in example: "
                                    f"{', '.join(EXAMPLES)})")
            try:  # as every scenario file is read (its file names relative to it)
                base = read_scenario_data(folder / name)
            except ScenarioError as error:
                raise ScenarioError(f"study: cannot read base scenario '{name}': {error}") from None
    options = {k: v for k, v in values["identify"].items() if v is not None}
    study = Study(base=base, grid=values["grid"], identify=options, seeds=settings["seeds"],
                  first_seed=settings["first_seed"], margin=settings["margin"])
    check_study_size(study)
    for point in study.points():  # fail early, with the key, on any invalid combination
        build_scenario(study.base, point)
    if not study.grid:
        warnings.warn("study: [grid] is empty: the study runs its base scenario alone (one "
                      "point)", MovingForceWarning, stacklevel=2)
    return study


def _same_path(a: Path, b: Path) -> bool:
    """Whether two paths name one file (through links; False if either cannot be read)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _bridge_length(bridge) -> float | None:
    """Total length (m) of a ``[bridge]`` table: ``span`` or the sum of ``spans`` (None if
    neither is a number or a list of numbers; the validator then names the key)."""
    try:
        if "spans" in bridge:
            return float(np.sum(np.asarray(bridge["spans"], dtype=float)))
        return float(bridge["span"])
    except (KeyError, TypeError, ValueError):
        return None


def build_scenario(base: dict, overrides: dict) -> Scenario:
    """The base scenario with a point's overrides applied (see the module docstring).

    A ``bridge.span`` override replaces the base's ``spans`` and a ``bridge.spans`` override
    its ``span``. When the bridge's total length changes (one span or the sum of ``spans``)
    and the sensors are not overridden, they keep their fractions of the total length;
    ``sensors.count`` spreads the gauges evenly over the total length. Segments and supports
    are not moved (one outside the new bridge is an error naming it).
    """
    data = copy.deepcopy(base)
    overrides = dict(overrides)
    spacings = overrides.pop("vehicle.axle_spacings", None)
    count = overrides.pop("sensors.count", None)
    for section, why in (("bridge", True), ("vehicle", spacings is not None),
                         ("sensors", count is not None)):
        table = (_vehicle_table(data, "vehicle.axle_spacings") if section == "vehicle" and why
                 else data.get(section))
        if why and not isinstance(table, dict):
            raise ScenarioError(f"study: the base scenario has no [{section}] table"
                                + ("" if section == "bridge" else
                                   f" for the grid key '{section}."
                                   f"{'axle_spacings' if section == 'vehicle' else 'count'}'"))
    old_length = _bridge_length(data["bridge"])
    gauges = copy.deepcopy(data.get("sensors"))  # the base's, to carry per-gauge keys
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        target = _vehicle_table(data, key) if section == "vehicle" else data.get(section)
        known = SCENARIO.key(section)
        if name and target is None and known is not None and known.type is TABLE:
            target = data[section] = {}  # an optional section the base leaves at its defaults
        if not name or not isinstance(target, dict):
            raise ScenarioError(f"study: grid key '{key}' is not 'section.key' of the scenario")
        target[name] = value
    for given, other in (("span", "spans"), ("spans", "span")):
        if f"bridge.{given}" in overrides and f"bridge.{other}" not in overrides:
            data["bridge"].pop(other, None)
    length = _bridge_length(data["bridge"])
    if spacings is not None:
        _vehicle_table(data, "vehicle.axle_spacings")["axle_offsets"] = [
            0.0, *np.cumsum(spacings).tolist()]
    if count is not None and length is not None:
        stations = [length * (i + 1) / (count + 1) for i in range(count)]
        if isinstance(data["bridge"].get("deck"), dict):
            _stations_on_lines(data["sensors"], gauges, stations)
        else:
            data["sensors"]["positions"] = stations
        data["sensors"].pop("names", None)
    elif (length is not None and old_length is not None and length != old_length
          and "sensors.positions" not in overrides and isinstance(data.get("sensors"), dict)
          and isinstance(data["sensors"].get("positions"), list | tuple)):
        data["sensors"]["positions"] = [x * length / old_length
                                        for x in data["sensors"]["positions"]]
    return scenario_from_dict(data)


def _vehicle_table(data: dict, key: str) -> dict | None:
    """The table a ``vehicle.*`` grid key changes: ``[vehicle]``, or the one vehicle of
    ``[[vehicles]]`` (several: refused, the key would not say whose)."""
    vehicles = data.get("vehicles")
    if "vehicle" in data or not isinstance(vehicles, list):
        return data.get("vehicle")
    if len(vehicles) != 1:
        raise ScenarioError(f"study: grid key '{key}' on a base scenario of {len(vehicles)} "
                            "[[vehicles]] does not say whose: give a base with one vehicle")
    return vehicles[0] if isinstance(vehicles[0], dict) else None


#: Sensor keys given one value per gauge, carried to the gauges sensors.count puts on a deck.
PER_GAUGE_KEYS = ("quantities", "neutral_axis_distance", "scale")


def _stations_on_lines(sensors: dict, base: dict | None, stations: list[float]) -> None:
    """``sensors.count`` on a deck: the gauges at ``stations`` (m along) on every line of
    ``sensors.transverse_positions`` (its distinct values, in order); a per-gauge key of the
    base's gauges goes with each line (the value of the base's gauges on it, or the value
    every base gauge shares)."""
    across = sensors.get("transverse_positions")
    if not isinstance(across, list | tuple) or not across or not all(
            isinstance(y, int | float) and not isinstance(y, bool) for y in across):
        raise ScenarioError("study: 'sensors.count' on a deck puts the gauges on the girder "
                            "lines of 'sensors.transverse_positions' (m across): give them")
    lines = list(dict.fromkeys(float(y) for y in across))
    base = base or {}
    base_across = base.get("transverse_positions")
    for key in PER_GAUGE_KEYS:
        values = sensors.get(key)
        if not isinstance(values, list | tuple) or len(values) < 2:
            continue  # one value for every gauge, or none: nothing to carry
        if not isinstance(base_across, list | tuple) or len(base_across) != len(values):
            raise ScenarioError(f"study: 'sensors.count' on a deck cannot tell which girder "
                                f"line each value of 'sensors.{key}' belongs to: give one "
                                "value")
        per_line = {}
        for y, value in zip(base_across, values, strict=True):
            per_line.setdefault(float(y), set()).add(value)
        shared = set(values) if len(set(values)) == 1 else None
        carried = []
        for y in lines:
            found = per_line.get(y, shared)
            if found is None or len(found) != 1:
                why = "differs between the base's gauges on" if found else "has no value for"
                raise ScenarioError(f"study: 'sensors.count' on a deck: 'sensors.{key}' {why} "
                                    f"the girder line at y = {y:g} m")
            carried += [next(iter(found))] * len(stations)
        sensors[key] = carried
    sensors["positions"] = [x for _ in lines for x in stations]
    sensors["transverse_positions"] = [y for y in lines for _ in stations]


def _digest(data) -> str:
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def point_id(point: dict, base: dict | None = None) -> str:
    """A stable identifier of a grid point: its overrides and (if given) the base scenario,
    canonically serialised and hashed (12 hex digits)."""
    return _digest(point if base is None else {"base": base, "point": point})


def variant_id(variant: dict, margin: float = 0.05) -> str:
    """A stable identifier of an identification variant and the scoring margin.

    The method's options are resolved (defaults filled in), so a variant that spells out a
    default is the same variant as one that omits it.
    """
    method = get_method(variant.get("method", DEFAULT_METHOD))
    options = method.resolve_options(
        {k: v for k, v in variant.items() if k not in IDENTIFY_ARGUMENTS})
    lowpass = variant.get("lowpass", "default")
    if method.default_lowpass_fraction is None and str(lowpass).lower() == "default":
        lowpass = None
    return _digest({"method": method.name, "options": options, "lowpass": lowpass,
                    "filter_target": variant.get("filter_target", "responses"),
                    "margin": margin})


def study_keys(study: Study) -> list[tuple[str, int, str]]:
    """Every (point, seed, variant) key of a study, in the order of its rows."""
    variants = [variant_id(v, study.margin) for v in study.variants()]
    return [(point_id(p, study.base), seed, v) for p in study.points()
            for seed in range(study.first_seed, study.first_seed + study.seeds)
            for v in variants]


def run_point(study: Study, point: dict, wanted=None) -> list[dict]:
    """Simulate one grid point and score every seed and identification variant on it.

    ``wanted``: optional set of (seed, variant id) pairs; the others are not run.
    """
    from ..simulate import simulate

    start = time.perf_counter()
    scenario = build_scenario(study.base, point)
    simulation = simulate(scenario)
    truth = simulation.forces_on_span
    posed = well_posed_mask(simulation.on_span, study.margin)
    weights = simulation.static_axle_weights
    settings = scenario.record
    rows = []
    simulated = time.perf_counter() - start
    variants = [(variant_id(v, study.margin), v) for v in study.variants()]
    pid = point_id(point, study.base)
    for seed in range(study.first_seed, study.first_seed + study.seeds):
        chosen = [(vid, v) for vid, v in variants if wanted is None or (seed, vid) in wanted]
        if not chosen:
            continue
        record = measure(simulation.time, simulation.responses, scenario.sensors,
                         noise_percent=settings.noise_percent,
                         rms_noise_percent=settings.rms_noise_percent, seed=seed)
        for vid, variant in chosen:
            began = time.perf_counter()
            row = {"point": pid, **_flat(point), "seed": seed, "variant": vid,
                   **_flat(variant)}
            arguments = {k: v for k, v in variant.items() if k in IDENTIFY_ARGUMENTS}
            options = {k: v for k, v in variant.items() if k not in IDENTIFY_ARGUMENTS}
            try:
                result = identify(scenario, record, **arguments, options=options)
            except MovingForceError as error:
                row.update(status=f"error: {error}", runtime_s=time.perf_counter() - began)
                rows.append(row)
                continue
            row.update(
                status="ok",
                lowpass_hz=result.lowpass_hz,
                axles=scenario.axles,
                max_residual=float(np.max(result.residuals)),
                gross_weight_error=100 * (result.gross_weight / weights.sum() - 1),
            )
            scores = {
                "error": identification_error(result.forces, truth),
                "well_posed_error": identification_error(result.forces, truth, posed),
                "dynamic_error": dynamic_error(result.forces, truth, posed),
                "coverage": coverage(result.forces, truth),
                "weight_error": 100 * (result.axle_weights / weights - 1),
                "group_weight_error": 100 * (result.group_weights / np.array(
                    [weights[[a - 1 for a in g]].sum() for g in result.groups]) - 1),
            }
            for name, values in scores.items():
                for axle, value in enumerate(values):
                    row[f"{name}_{axle + 1}"] = float(value)
            row["runtime_s"] = time.perf_counter() - began + simulated / (
                study.seeds * len(study.variants()))
            rows.append(row)
    return rows


def _parse_cell(text: str):
    """A CSV cell back to the value it was written from (number, bool, None or text)."""
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _flat(values: dict) -> dict:
    """Grid values as CSV cells (lists as JSON)."""
    return {k: json.dumps(v) if isinstance(v, list) else v for k, v in values.items()}


def _run_point_job(args):
    return run_point(*args)


def _check_workers(workers) -> int:
    cpus = os.cpu_count() or 1
    if workers is None:
        return cpus
    limit = WORKERS_PER_CPU * cpus
    if (isinstance(workers, bool) or not isinstance(workers, int | np.integer)
            or not 1 <= workers <= limit):
        raise MovingForceError(f"workers must be a whole number from 1 to {limit} "
                               f"({WORKERS_PER_CPU} per CPU), got {workers!r}")
    return int(workers)


def _key(row: dict) -> tuple[str, int, str]:
    return str(row["point"]), int(row["seed"]), str(row["variant"])


def read_study_output(path) -> tuple[list[dict], list[str] | None, bool]:
    """Read and validate a study output to resume it.

    Returns
    -------
    rows : list of dict, the cells parsed back to numbers where they are numbers.
    columns : the header (None for an empty file).
    repaired : True if a last row cut by a killed run was dropped.

    Raises
    ------
    MovingForceError
        The file is not a study output (no point/seed/variant/status columns, not UTF-8,
        a row that is not a study row) or is damaged before its last row: one line with the
        file line.
    """
    hint = "choose another output, or move the file away to start afresh"
    text, repaired = read_journal(path, "study output", hint)  # a FIFO refused there
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader, None)
        if not header:  # empty, or the bare line an interrupted run without rows once left
            return [], None, repaired
        missing = [c for c in (*KEY_COLUMNS, "status") if c not in header]
        if missing:
            raise MovingForceError(f"'{path}' is not a study output (it has no "
                                   f"'{missing[0]}' column); {hint}")
        numbered = [(reader.line_num, cells) for cells in reader if cells]
    except csv.Error as error:
        raise MovingForceError(f"'{path}' is not a study output ({error}); {hint}") from None
    rows = []
    for index, (line, cells) in enumerate(numbered):
        if len(cells) != len(header):
            if index == len(numbered) - 1:  # a row cut short by a killed write
                repaired = True
                break
            raise MovingForceError(f"'{path}' line {line} has {len(cells)} values for the "
                                   f"{len(header)} columns of its header (a damaged study "
                                   f"output); {hint}")
        row = dict(zip(header, cells, strict=True))
        if not (_ID.fullmatch(row["point"]) and _ID.fullmatch(row["variant"])
                and row["seed"].isdigit()):
            raise MovingForceError(
                f"'{path}' line {line} is not a study row (point {row['point']!r}, seed "
                f"{row['seed']!r}, variant {row['variant']!r}); {hint}")
        rows.append({k: v if k in TEXT_COLUMNS else _parse_cell(v) for k, v in row.items()})
    return rows, header, repaired


def run_study(study: Study, output=None, *, workers: int | None = None,
              progress: bool | None = None, scheduler: str | None = None) -> list[dict]:
    """Run every (point, seed, variant) of a study; return its rows (and write ``output``).

    Parameters
    ----------
    study : Study
    output : path, optional
        CSV file. Keys (point, seed, variant) it already holds are not run again (resume);
        rows of other studies in it are kept. Locked while the study runs.
    workers : int, optional
        Local processes, 1 ... 4 per CPU (default: the number of CPUs; 1 runs in this
        process).
    progress : bool or None
        Progress bar with ETA over points (None: on a terminal only).
    scheduler : str, optional
        Run the points on the existing Dask cluster at this address (``tcp://host:port``,
        :mod:`movingforce.field.engine`) instead of local processes.

    Returns
    -------
    list of dict
        This study's rows, in the order of its points, seeds and variants.

    Raises
    ------
    MovingForceError
        Bad ``workers``, an output that is not a study output, or one another run is writing.
    StudyInterrupted
        On KeyboardInterrupt: the workers are stopped and the finished rows are in ``output``.
    """
    workers = _check_workers(workers)
    check_study_size(study, None if scheduler is not None else workers)
    if output is None:
        return _run_study(study, None, workers, progress, scheduler)
    with output_lock(output):
        return _run_study(study, Path(output), workers, progress, scheduler)


def _run_study(study: Study, output: Path | None, workers: int, progress,
               scheduler: str | None = None) -> list[dict]:
    from tqdm.auto import tqdm
    points = study.points()
    keys = study_keys(study)
    wanted = set(keys)
    rows: list[dict] = []
    state = {"columns": None}
    if output is not None and output.exists():
        rows, state["columns"], repaired = read_study_output(output)
        if repaired:
            warnings.warn(f"'{output}': dropped its last row, cut short by an interrupted run; "
                          "that run is done again", MovingForceWarning, stacklevel=3)
            write_rows(output, rows, state["columns"])
    held = {_key(row) for row in rows}
    index = {point_id(p, study.base): i for i, p in enumerate(points)}
    todo: dict[int, set] = {}
    for key in keys:
        if key not in held:
            todo.setdefault(index[key[0]], set()).add(key[1:])
    jobs = [(study, points[i], pairs) for i, pairs in sorted(todo.items())]
    missing = sum(len(pairs) for pairs in todo.values())
    bar = tqdm(total=len(points), initial=len(points) - len(jobs), desc="study", unit="point",
               disable=None if progress is None else not progress)
    finished = [0]

    def record(new_rows):
        rows.extend(new_rows)
        finished[0] += len(new_rows)
        if output is not None:
            _save_rows(output, rows, new_rows, state)
        bar.update(1)

    try:
        if scheduler is None and (workers == 1 or len(jobs) <= 1):
            for job in jobs:  # in this process: a point's error is raised as it is
                record(run_point(*job))
        else:
            _run_on_workers(jobs, record, min(workers, len(jobs)), scheduler)
    except KeyboardInterrupt:
        with _signals_ignored():
            bar.close()
            if output is not None and rows:
                write_rows(output, _sorted(rows, keys))
            kept = (f"kept in '{output}'; run the same command again to resume"
                    if output is not None else "no output file")
            raise StudyInterrupted(
                f"study interrupted: {finished[0]} of the {missing} missing runs finished "
                f"({len(keys) - missing + finished[0]} of {len(keys)} done), {kept}") from None
    bar.close()
    rows = _sorted(rows, keys)
    if output is not None:
        write_rows(output, rows)
    return [row for row in rows if _key(row) in wanted]


def _sorted(rows: list[dict], keys: list) -> list[dict]:
    """The study's rows in key order, then rows of other studies as they were."""
    order = {key: i for i, key in enumerate(keys)}
    return sorted(rows, key=lambda row: order.get(_key(row), len(order)))


def _run_on_workers(jobs: list, record, workers: int, scheduler: str | None = None) -> None:
    """The jobs on the engine every parallel command shares
    (:class:`~movingforce.field.engine.Engine`: local worker processes, or an existing Dask
    cluster); a point that fails there is reported after the others finished (their rows are
    kept)."""
    from ..field.engine import Engine

    failed = []
    where = scheduler or f"{workers} local workers"
    with Engine(workers=None if scheduler else workers, scheduler=scheduler,
                progress=False) as engine:
        for outcome in engine.map(_run_point_job, jobs, desc="study", unit="point"):
            if outcome.ok:
                record(outcome.value)
            else:
                job = jobs[outcome.index]
                failed.append(f"point {point_id(job[1], job[0].base)}: {outcome.error}")
    if failed:
        raise MovingForceError(f"{len(failed)} of {len(jobs)} study points failed on "
                               f"{where} (the others are kept; rerun to retry): "
                               f"{failed[0]}")


@contextlib.contextmanager
def _signals_ignored():
    """Ignore Ctrl-C and SIGTERM while the finished rows are saved (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


def _save_rows(path: Path, rows: list[dict], new_rows: list[dict], state: dict) -> None:
    """Keep the output up to date as points finish, so an interrupted study keeps them.

    The output is the study's journal (:mod:`movingforce.formats.journal`): new rows are
    appended with one forced write; if they bring new columns (or the file is new), the whole
    file is rewritten atomically instead. A write cut by a kill leaves at most a partial last
    row, which the next resume drops (read_study_output).
    """
    if not new_rows:
        return
    columns = state["columns"]
    fresh = [k for k in table_columns(new_rows) if columns is None or k not in columns]
    if columns is None or fresh or not path.exists():
        state["columns"] = (columns or []) + [k for k in table_columns(rows)
                                              if k not in (columns or [])]
        write_rows(path, rows, state["columns"])
        return
    append_journal(path, rows_text(new_rows, columns, header=False),
                   kept=f"the {len(rows) - len(new_rows)} rows finished before are kept in it "
                        "(run the same command again to resume)")


def summarise(rows: list[dict], by: list[str], value: str) -> dict:
    """Mean and standard deviation of ``value`` over rows grouped by the ``by`` columns."""
    groups: dict[tuple, list[float]] = {}
    for row in rows:
        if row.get("status", "ok") != "ok" or row.get(value) in (None, ""):
            continue
        groups.setdefault(tuple(str(row.get(k)) for k in by), []).append(float(row[value]))
    return {key: (float(np.mean(v)), float(np.std(v)), len(v)) for key, v in groups.items()}
