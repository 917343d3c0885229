"""Calibration of a site model on crossings of pre-weighed trucks (``movingforce calibrate``).

A calibration file names the nominal site (``[bridge]``, ``[sensors]``, ``[axle_sensors]``)
and the runs of trucks of known static axle weights::

    [calibration]
    site = "site.toml"          # a scenario works too: its vehicles are ignored
    # parameters = [...]        # what to fit (default: what the runs can determine)
    # lowpass = 2.5             # Hz, the quasi-static band (default: half the nominal f1)
    [[calibration.runs]]
    scenario = "run1.toml"      # the run's vehicle layout: speed, axle_offsets, entry_time,
                                # direction (runs of both directions may be mixed)
    record = "run1.csv"
    axle_weights = [90252.0, 90252.0]   # N

Paths are relative to the calibration file. A run's scenario may give only the axle layout
(``axle_offsets``, ``direction``): a speed or entry time it leaves out is found from the run's
record on the nominal site before anything is fitted (identify.kinematic_search: a global
search, then the smoother's maximum likelihood), and reported per run (``Run.kinematics``, the
site's comments, the JSON and the report). The static response that calibrates the site is
shaped by the influence lines, not by EI or the gauges' gains, so the nominal site places the
truck as well as the calibrated one would. Two kinds of information are used:

* The quasi-static response. Below the bridge's first frequency a record is the influence
  lines of its gauges times the axle loads, whose mean over a crossing is the static weight.
  Record and model are low-passed alike (zero-phase Butterworth at ``lowpass``) and compared
  over the crossing; the model is the site's modal model (``movingforce.simulate``, with
  its static correction) crossed by constant forces at the known weights, so the bridge's
  dynamic amplification inside the band (1 / (1 - (f / f1)^2), a few percent at f1 / 4) is
  modelled, not fitted into the gauges. The vehicle's own dynamics are left in the
  residual, as noise.
* The free vibration after the truck has left: a sum of exponentially decaying sinusoids
  fitted to every gauge at once (:func:`free_vibration`) gives the first modal frequencies
  and damping ratios without any weight.

Parameters (factors on the nominal values, nominal 1):

* ``flexural_rigidity``: every EI of the bridge (the reference section and the segments);
* ``segments[i].flexural_rigidity``: segment i's EI on top of that (a weaker zone);
* ``gauge.NAME``: sensitivity of gauge NAME, its reading per unit of the model's response;
  the calibrated ``[sensors] scale`` is the nominal one divided by it, so every command
  that reads records honours it.

On a deck (``[bridge.deck]`` with its ``[[lanes]]`` in the site; each run's vehicle names its
``lane``): ``flexural_rigidity`` is every girder's EI, ``girders[i].flexural_rigidity`` girder
i's on top of it, and ``slab_flexural_rigidity``, ``slab_torsional_rigidity`` the slab's
rigidities (the transverse distribution). Runs on one transverse line only (one lane, no
offset) give the girders' shares of one load pattern, which the gauge factors absorb: the
slab and the separate girders are then held at their nominal values with a warning
(:func:`held_deck_parameters`), and refused when asked for explicitly.

The damping ratios of the fitted modes come from the free vibration alone; the frequencies
follow from the fitted rigidities (the mass per length is kept nominal).

Identifiability: from the static response alone a strain gauge reads ``s M d / EI``, so a
global EI factor and the gauge sensitivities are not separable (on a statically determinate
span the moment does not depend on EI at all); the frequencies are what separates them.
By default every candidate is tried in the order gauges, ``flexural_rigidity``, segments and
one that the weighted Jacobian (columns normalised) cannot tell from those kept before it
(condition number above :data:`CONDITION_LIMIT`, 100) is dropped with a warning; parameters given
explicitly are refused instead. Standard uncertainties come from the Jacobian at the
solution, ``(J^T W J)^-1``, each block weighted by its residual variance and counted as the
``2 f_c T`` independent samples a band of ``f_c`` holds over ``T`` seconds.
"""

from __future__ import annotations

import copy
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import IdentificationError, MovingForceWarning, RecordError, ScenarioError
from ..formats.files import read_record, read_toml
from ..identification.filtering import lowpass_filter
from ..identification.signal_conditioning import condition_record, conditioning_warnings
from ..model.bridge import QUASI_STATIC_QUANTITIES
from ..scenario import LAYOUT_KEYS, Scenario, scenario_from_dict
from ..scenario_files import SITE_SECTIONS, read_scenario_data, read_site_data, with_site
from ..schema import NUMBER, NUMBERS, POSITIVE, STRING, STRINGS, TABLE, TABLES, Key, Table, validate

#: The weighted, column-normalised Jacobian's largest condition number for parameters to be
#: told apart; beyond it a parameter is dropped (default) or refused (given explicitly).
#: Low on purpose: inside the quasi-static band the bridge's dynamic amplification does
#: depend on EI (a strain-gauge fit of EI and every gauge without a free vibration has a
#: condition number of a few hundred), but the truck's own dynamics blur it, so it is not
#: counted as information; a free vibration or displacement gauges give conditions of 10-40.
CONDITION_LIMIT = 100.0
#: Factors are kept within these bounds during the fit (a factor of 5 is no calibration).
FACTOR_BOUNDS = (0.2, 5.0)
#: A free-vibration frequency enters the fit only if its relative standard uncertainty is
#: below this; a mode the gauges barely see would only add noise.
FREQUENCY_PRECISION = 0.01
#: Shortest free-vibration tail fitted, in periods of the first mode.
MIN_TAIL_PERIODS = 4.0
#: Seconds after the last axle leaves before the tail starts (the deck is then free).
TAIL_DELAY = 0.05
STATIC_QUANTITIES = QUASI_STATIC_QUANTITIES
GAUGE = "gauge."
GLOBAL = "flexural_rigidity"
#: Factors of a deck's slab (the transverse distribution), on ``[bridge.deck]``'s keys.
SLAB = ("slab_flexural_rigidity", "slab_torsional_rigidity")
#: A run's vehicle keys that place it on a deck.
LANE_KEYS = ("lane", "track_width", "transverse_offset")
#: Runs whose vehicles' centre lines lie closer than this (m) drive the same line.
SAME_LINE = 0.05


# --- input ---------------------------------------------------------------------------------------

RUN = Table((
    Key("scenario", STRING, None, required=True),
    Key("record", STRING, None, required=True),
    Key("axle_weights", NUMBERS, None, POSITIVE, True),  # N
))
CALIBRATION = Table((
    Key("calibration", TABLE, None, required=True, table=Table((
        Key("site", STRING, None, required=True),
        Key("parameters", STRINGS, None),
        Key("lowpass", NUMBER, None, POSITIVE),  # Hz
        Key("runs", TABLES, None, required=True, table=RUN),
    ))),
), noun="section")


@dataclass(frozen=True)
class Run:
    """One crossing of a truck of known static axle weights.

    Attributes
    ----------
    name : str, what messages call it (its record file).
    scenario : the site with the run's vehicle layout.
    record : its record (SI, the site's nominal ``scale`` applied).
    axle_weights : (k,) N, static, front to back.
    run_data : dict, the run's scenario TOML layout (its vehicles are used), with any speed
        and entry time found from the record filled in.
    conditioning : what conditioning did to the record (signal_conditioning.Conditioning
        summary: offsets and drifts per gauge, lines notched, steps resampled), or None.
    kinematics : the kinematics found from the record when the run did not give them (the
        ``details["kinematics"]`` summary of identify, with ``"findings"``), or None.
    """

    name: str
    scenario: Scenario
    record: object
    axle_weights: np.ndarray
    run_data: dict
    conditioning: dict | None = None
    kinematics: dict | None = None

    def kinematics_line(self) -> str | None:
        """One line of the kinematics found from the record (None: all given)."""
        if self.kinematics is None:
            return None
        parts = []
        for entry in self.kinematics["parameters"]:
            if not entry.get("estimated"):
                continue
            prefix = f"vehicle {entry['vehicle']} " if entry["vehicle"] > 1 else ""
            if entry["parameter"] == "speed":
                parts.append(f"{prefix}speed {entry['refined']:.3f} +- {entry['std']:.3f} m/s")
            else:
                parts.append(f"{prefix}entry time {1e3 * entry['refined']:.1f} +- "
                             f"{1e3 * entry['std']:.1f} ms")
        line = "estimated from the record: " + ", ".join(parts)
        for item in self.kinematics.get("findings", ()):
            line += f" ({item['message']})"
        return line


@dataclass(frozen=True)
class CalibrationInput:
    """A validated calibration: nominal site (TOML layout), runs, settings."""

    site: dict
    runs: tuple[Run, ...]
    parameters: tuple[str, ...] | None = None
    lowpass: float | None = None
    files: tuple = ()  # (label, path) of every file read, for the CLI's overwrite checks


def load_calibration(path) -> CalibrationInput:
    """Read a calibration TOML file, its site, run scenarios and records.

    Raises
    ------
    ScenarioError, RecordError
        One line: a missing file, a bad key, a run whose ``axle_weights`` do not match its
        axles, a run on other gauges than the site's.
    """
    path = Path(path)
    values = validate(read_toml(path, "calibration"), CALIBRATION, "calibration")
    settings = values["calibration"]
    folder = path.parent
    site = {k: v for k, v in read_site_data(folder / settings["site"]).items()
            if k in SITE_SECTIONS}
    if not settings["runs"]:
        raise ScenarioError("calibration: 'calibration.runs' is empty: give at least one run")
    runs, files = [], [("calibration", path), ("site", folder / settings["site"])]
    for i, run in enumerate(settings["runs"]):
        where = f"calibration.runs[{i}]"
        files += [(f"{where}.scenario", folder / run["scenario"]),
                  (f"{where}.record", folder / run["record"])]
        runs.append(make_run(site, read_scenario_data(folder / run["scenario"]),
                             folder / run["record"], run["axle_weights"], where))
    return CalibrationInput(site, tuple(runs), settings["parameters"], settings["lowpass"],
                            tuple(files))


def make_run(site: dict, run_data: dict, record, axle_weights, where: str = "run") -> Run:
    """A :class:`Run`: the site with the run's vehicles, and its record.

    Parameters
    ----------
    site : dict, the site TOML layout.
    run_data : dict, the run's scenario TOML layout (vehicles; its site sections must name the
        site's gauges, or be absent).
    record : path of the record file, or a Record.
    axle_weights : (k,) N.
    where : how messages name the run.
    """
    check_deck_site(site, where)
    site_names = _sensor_names(site.get("sensors"))
    run_names = _sensor_names(run_data.get("sensors"))
    if run_names is not None and run_names != site_names:
        raise ScenarioError(f"{where}: the run's gauges {list(run_names)} are not the site's "
                            f"{list(site_names)}")
    scenario = scenario_from_dict(with_site(run_data, site))
    if not scenario.vehicles:
        raise ScenarioError(f"{where}: the run's scenario describes no vehicle")
    weights = np.asarray(axle_weights, dtype=float)
    if weights.size != scenario.axles:
        raise ScenarioError(f"{where}: 'axle_weights' has {weights.size} values, the run's "
                            f"vehicle has {scenario.axles} axles")
    if isinstance(record, str | Path):
        name = str(record)
        record = read_record(record, scenario)
    else:
        name = where
    kinematics = None
    if scenario.unknown_kinematics:  # found on the nominal site, the record conditioned
        from ..identification.kinematic_search import find_kinematics

        with warnings.catch_warnings():  # the conditioning's are said below, once
            warnings.simplefilter("ignore", MovingForceWarning)
            found = find_kinematics(scenario, record, with_loads=False, source=name)
        scenario = scenario.with_changes(vehicles=found.vehicles)
        record, conditioning = found.record, found.conditioning
        kinematics = {**found.summary(), "findings": list(found.findings)}
        run_data = _with_kinematics(run_data, found.vehicles)
        for item in found.findings:
            warnings.warn(f"{where}: {item['message']}", MovingForceWarning, stacklevel=2)
    else:  # offsets, drift, lines and irregular steps out before anything is fitted
        record, conditioning = condition_record(scenario, record, source=name,
                                                with_loads=False)
    for note in conditioning_warnings(conditioning, scenario.record.notch, name):
        warnings.warn(note, MovingForceWarning, stacklevel=2)
    if record.time[-1] < scenario.crossing_end():
        raise RecordError(f"{where}: the record ends at {record.time[-1]:.3g} s, before the "
                          f"truck leaves the span ({scenario.crossing_end():.3g} s)")
    return Run(name, scenario, record, weights, run_data, conditioning.summary(), kinematics)


def _with_kinematics(run_data: dict, vehicles) -> dict:
    """The run's scenario layout with every vehicle's speed and entry time (s) as found."""
    data = copy.deepcopy(run_data)
    tables = data["vehicles"] if "vehicles" in data else [data["vehicle"]]
    for table, spec in zip(tables, vehicles, strict=True):
        table["speed"] = float(spec.layout.speed)
        table["entry_time"] = float(spec.layout.entry_time)
    return data


def _sensor_names(sensors) -> tuple[str, ...] | None:
    if not isinstance(sensors, dict):
        return None
    if sensors.get("names") is not None:
        return tuple(sensors["names"])
    positions = sensors.get("positions")
    count = len(positions) if isinstance(positions, list | tuple) else 1
    return tuple(f"S{i + 1}" for i in range(count))


# --- free vibration ------------------------------------------------------------------------------


@dataclass(frozen=True)
class FreeVibration:
    """Exponentially decaying sinusoids fitted to a free-vibration record.

    Attributes
    ----------
    frequencies : (m,) undamped natural frequencies, Hz.
    damping_ratios : (m,) dimensionless.
    frequency_std, damping_std : (m,) their standard uncertainties.
    amplitudes : (m, l) amplitude of each mode on each channel (record units).
    residual : relative RMS residual of the fit.
    """

    frequencies: np.ndarray
    damping_ratios: np.ndarray
    frequency_std: np.ndarray
    damping_std: np.ndarray
    amplitudes: np.ndarray
    residual: float


def _decay_basis(t, frequencies, zetas):
    omega = 2 * np.pi * np.asarray(frequencies)
    zetas = np.asarray(zetas)
    envelope = np.exp(-np.outer(t, zetas * omega))
    phase = np.outer(t, omega * np.sqrt(1 - zetas**2))
    return np.column_stack([np.ones_like(t), envelope * np.cos(phase),
                            envelope * np.sin(phase)])


def free_vibration(time, values, frequencies, damping_ratio: float = 0.02) -> FreeVibration:
    """Fit ``c_i + sum_m exp(-zeta_m w_m t) (a_mi cos w_dm t + b_mi sin w_dm t)`` to a record.

    Every channel shares the modes' frequencies and damping ratios (they belong to the
    structure); amplitudes and phases are per channel, solved linearly for any trial
    (f, zeta) (variable projection, Golub and Pereyra 1973), so only 2 m parameters are
    searched. The frequencies start from a scan of a common factor on ``frequencies``.

    Parameters
    ----------
    time : (N,) s.
    values : (N, l) the free vibration, any unit.
    frequencies : (m,) Hz, initial guesses of the modes' frequencies (nominal model).
    damping_ratio : initial guess of the damping ratios.

    Returns
    -------
    FreeVibration

    Raises
    ------
    IdentificationError
        Fewer than two samples per parameter, or no convergence.
    """
    from scipy import optimize
    t = np.asarray(time, dtype=float) - float(time[0])
    y = np.asarray(values, dtype=float).reshape(t.size, -1)
    guess = np.asarray(frequencies, dtype=float)
    m = guess.size
    if t.size < 4 * (2 * m + 1):
        raise IdentificationError("free vibration: too few samples to fit "
                                  f"{m} mode(s)")
    scale = np.maximum(np.sqrt(np.mean(y**2, axis=0)), 1e-300)
    y = y / scale

    def amplitudes_of(basis):
        # normal equations: a handful of columns, well apart in frequency or decay
        return np.linalg.solve(basis.T @ basis, basis.T @ y)

    def residual(theta):
        basis = _decay_basis(t, theta[:m], theta[m:])
        return (y - basis @ amplitudes_of(basis)).ravel()

    factors = np.linspace(0.7, 1.3, 61)
    costs = [np.sum(residual(np.concatenate([c * guess, np.full(m, damping_ratio)]))**2)
             for c in factors]
    start = np.concatenate([factors[int(np.argmin(costs))] * guess, np.full(m, damping_ratio)])
    low = np.concatenate([0.6 * guess, np.zeros(m)])
    high = np.concatenate([1.4 * guess, np.full(m, 0.5)])
    solution = optimize.least_squares(residual, np.clip(start, low + 1e-9, high - 1e-9),
                                      bounds=(low, high), x_scale=np.concatenate(
                                          [0.01 * guess, np.full(m, 0.01)]))
    if not solution.success:
        raise IdentificationError(f"free vibration: the fit did not converge "
                                  f"({solution.message})")
    dof = max(solution.fun.size - solution.x.size - y.shape[1] * (2 * m + 1), 1)
    variance = 2 * solution.cost / dof
    std = np.sqrt(np.diag(variance * np.linalg.pinv(solution.jac.T @ solution.jac)))
    coefficients = amplitudes_of(_decay_basis(t, solution.x[:m], solution.x[m:]))
    amplitudes = np.hypot(coefficients[1:m + 1], coefficients[m + 1:]) * scale
    return FreeVibration(solution.x[:m], solution.x[m:], std[:m], std[m:], amplitudes,
                         float(np.sqrt(np.mean(solution.fun**2) / np.mean(y**2))))


# --- the model ---------------------------------------------------------------------------------


def _site_with(site: dict, factors: dict) -> dict:
    """The site TOML layout with rigidity factors and gauge sensitivities applied."""
    site = copy.deepcopy(site)
    bridge = site["bridge"]
    overall = factors.get(GLOBAL, 1.0)
    if bridge.get("deck") is not None:
        scale_deck(bridge["deck"], factors)
    else:
        bridge["flexural_rigidity"] = bridge["flexural_rigidity"] * overall
    for i, segment in enumerate(bridge.get("segments") or ()):
        if segment.get("flexural_rigidity") is not None:
            segment["flexural_rigidity"] = (segment["flexural_rigidity"] * overall
                                            * factors.get(_segment_name(i), 1.0))
    gauges = {k[len(GAUGE):]: v for k, v in factors.items() if k.startswith(GAUGE)}
    if gauges:
        sensors = site["sensors"]
        names = _sensor_names(sensors)
        scale = np.broadcast_to(np.asarray(sensors.get("scale", 1.0), dtype=float),
                                (len(names),))
        sensors["scale"] = [float(s / gauges.get(n, 1.0)) for s, n in zip(scale, names,
                                                                           strict=True)]
    return site


def _segment_name(i: int) -> str:
    return f"segments[{i}].flexural_rigidity"


# --- decks ------------------------------------------------------------------------------------


def girder_name(i: int) -> str:
    """The parameter of girder ``i``'s EI (0-based), on top of ``flexural_rigidity``."""
    return f"girders[{i}].flexural_rigidity"


def check_deck_site(site: dict, where: str) -> None:
    """ScenarioError (one line) for a deck site without its ``[[lanes]]``: the runs name the
    lanes they drove, and the fitted site keeps them."""
    bridge = site.get("bridge") or {}
    if bridge.get("deck") is not None and not site.get("lanes"):
        raise ScenarioError(f"{where}: the site's [bridge.deck] needs its [[lanes]] in the site "
                            "file (each run's vehicle names the lane it drove)")


def scale_deck(deck: dict, factors: dict) -> None:
    """Apply rigidity factors to a ``[bridge.deck]`` table (in place): ``flexural_rigidity``
    and ``girders[i].flexural_rigidity`` on every girder's EI, the slab's on its rigidities."""
    count = len(deck["girders"])
    given = deck["girder_flexural_rigidity"]
    EI = np.broadcast_to(np.asarray(given, dtype=float), (count,))
    overall = factors.get(GLOBAL, 1.0)
    scaled = [float(v * overall * factors.get(girder_name(i), 1.0)) for i, v in enumerate(EI)]
    per_girder = np.ndim(given) > 0 or any(girder_name(i) in factors for i in range(count))
    deck["girder_flexural_rigidity"] = scaled if per_girder else scaled[0]
    for key in SLAB:
        if key in factors:
            deck[key] = float(deck[key]) * factors[key]


def deck_parameters(girders: int) -> list[str]:
    """The structural parameters of a deck of ``girders`` girders beyond
    ``flexural_rigidity``: the slab's rigidities (the transverse distribution), then every
    girder's EI."""
    return [*SLAB, *(girder_name(i) for i in range(girders))]


def run_lines(runs) -> list[float]:
    """The distinct transverse centre lines (m) the runs' vehicles drove."""
    centres: list[float] = []
    for run in runs:
        for vehicle in run.scenario.vehicles:
            if vehicle.wheel_lines is None:
                continue
            centre = 0.5 * sum(vehicle.wheel_lines)
            if all(abs(centre - c) > SAME_LINE for c in centres):
                centres.append(centre)
    return centres


def held_deck_parameters(runs) -> dict:
    """The deck parameters the runs cannot determine, with why: from runs on one transverse
    line only, the girders' share of a load is one pattern, which the gauges' factors absorb,
    so the slab's rigidities and the girders' separate EIs are held at their nominal values."""
    if not runs or len(run_lines(runs)) > 1:
        return {}
    deck = getattr(runs[0].scenario.bridge, "deck", None)
    reason = ("held at the nominal value: every run drives one transverse line, whose share "
              "of the load among the girders the gauge factors absorb (runs in two lanes or "
              "more determine the transverse distribution)")
    return dict.fromkeys(deck_parameters(0 if deck is None else len(deck.girders)), reason)


def refuse_held(explicit, held: dict) -> None:
    """IdentificationError (one line) for an explicit parameter the runs cannot determine."""
    for name in explicit:
        if name in held:
            raise IdentificationError(f"calibration: the runs cannot determine {name}: "
                                      f"{held[name].replace('held at the nominal value: ', '')}")


def warn_held(held: dict) -> dict:
    """Warn once for the deck parameters held at nominal; returns them (name -> why)."""
    if held:
        names = sorted({n if n in SLAB else "girders[i].flexural_rigidity" for n in held})
        warnings.warn(f"calibration: {', '.join(names)} {next(iter(held.values()))}",
                      MovingForceWarning, stacklevel=3)
    return held


#: A vehicle for building a site's scenario when only its bridge is wanted.
_PROBE = {"vehicle": {"speed": 1.0, "axle_offsets": [0.0]}}


def _bridge_of(site: dict, factors: dict):
    """The bridge model of the site with rigidity factors applied."""
    data = _site_with(site, {k: v for k, v in factors.items() if not k.startswith(GAUGE)})
    probe = copy.deepcopy(_PROBE)
    if data.get("lanes"):  # a deck carries its vehicles in lanes
        probe["vehicle"]["lane"] = data["lanes"][0]["name"]
    return scenario_from_dict(with_site(probe, data)).bridge


def truck_response(site: dict, run: Run) -> np.ndarray:
    """(N, l) response of the site's model to the run's truck as constant forces at its
    static axle weights, on the record's time axis (the package's modal simulation, its
    time step the sampling interval: the band of interest lies far below it)."""
    from ..simulate import simulate

    data = copy.deepcopy(run.run_data)
    vehicles = data.pop("vehicles", None) or [data.pop("vehicle")]
    weights = iter(run.axle_weights.tolist())
    forced = []
    for vehicle in vehicles:
        count = len(vehicle["axle_offsets"])
        forced.append({**{k: vehicle[k] for k in LAYOUT_KEYS + LANE_KEYS if k in vehicle},
                       "model": "forces",
                       "axle_weights": [next(weights) for _ in range(count)]})
    time = run.record.time
    data = with_site({"vehicles": forced}, site)
    data["record"] = {"sampling_rate": run.record.sampling_rate, "duration": float(time[-1])}
    data["simulation"] = {"time_step": 1.0 / run.record.sampling_rate}
    simulation = simulate(scenario_from_dict(data))
    return np.column_stack([np.interp(time, simulation.time, column, left=0.0)
                            for column in simulation.responses.T])


@dataclass
class _Problem:
    """The weighted residual of a calibration, cached per structural parameter set."""

    site: dict
    runs: tuple[Run, ...]
    names: list[str]
    cutoff: float
    tails: list  # per run: FreeVibration or None
    static: np.ndarray  # indices of the sensors with static content
    windows: list  # per run: boolean sample mask of the crossing
    measured: list  # per run: low-passed record on the static sensors
    sigma: list = field(default_factory=list)  # per run: (l_s,) residual sd per sensor
    weights: list = field(default_factory=list)  # per run: (l_s,) row weights
    _cache: dict = field(default_factory=dict)

    def factors(self, p) -> dict:
        return dict(zip(self.names, map(float, p), strict=True))

    def structure(self, factors: dict):
        key = tuple(sorted((k, v) for k, v in factors.items() if not k.startswith(GAUGE)))
        if key not in self._cache:
            site = _site_with(self.site, dict(key))
            model = [lowpass_filter(truck_response(site, run)[:, self.static],
                                    self.cutoff, run.record.sampling_rate)
                     for run in self.runs]
            bridge = _bridge_of(self.site, dict(key))
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = (bridge.frequencies, model)
        return self._cache[key]

    def blocks(self, p) -> tuple[list, list]:
        """Unweighted residuals: per run (samples, static sensors), and frequency rows."""
        factors = self.factors(p)
        frequencies, model = self.structure(factors)
        names = [self.runs[0].scenario.sensors.names[i] for i in self.static]
        sensitivity = np.array([factors.get(GAUGE + n, 1.0) for n in names])
        responses = [(measured - sensitivity * m)[window] for measured, m, window in
                     zip(self.measured, model, self.windows, strict=True)]
        rows = []
        for tail in self.tails:
            if tail is None:
                continue
            good = tail.frequency_std < FREQUENCY_PRECISION * tail.frequencies
            rows.append(((frequencies[:good.size] - tail.frequencies) / tail.frequency_std)
                        [good])
        return responses, rows

    def residual(self, p) -> np.ndarray:
        responses, rows = self.blocks(p)
        parts = [(r * w).ravel() for r, w in zip(responses, self.weights, strict=True)]
        return np.concatenate([*parts, *rows])

    def reweigh(self, p) -> None:
        """Weights from the residual sd of each (run, sensor) block at ``p``, each block
        counted as its effective number of independent samples 2 f_c T."""
        responses, _ = self.blocks(p)
        self.sigma, self.weights = [], []
        for run, r in zip(self.runs, responses, strict=True):
            sd = np.maximum(np.sqrt(np.mean(r**2, axis=0)), 1e-300)
            effective = min(1.0, 2 * self.cutoff / run.record.sampling_rate)
            self.sigma.append(sd)
            self.weights.append(np.sqrt(effective) / sd)


# --- result ------------------------------------------------------------------------------------


@dataclass
class Calibration:
    """The result of :func:`calibrate`.

    Attributes
    ----------
    parameters : dict name -> fitted factor (nominal 1).
    uncertainties : dict name -> standard uncertainty of the factor.
    dropped : dict name -> why it was not fitted.
    nominal_site, site : dict, the site TOML layouts before and after.
    residuals_before, residuals_after : (runs, static sensors) relative RMS residual of the
        low-passed response (residual RMS over the record's RMS in the crossing).
    frequencies : dict, Hz: "measured" (per run, per mode), "nominal" and "calibrated" model.
    damping_ratios : (m,) fitted from the free vibration (NaN: not determined).
    damping_std : (m,).
    free_vibration : list per run: FreeVibration or None.
    leave_one_out : list per run of dicts (weights before and after, N, and the factors
        fitted without that run), or [] for one run.
    jackknife : dict name -> jackknife standard uncertainty from the leave-one-out fits,
        sqrt((n - 1) / n sum (p_i - mean)^2) (three runs or more): the spread between runs,
        which the Jacobian's, counting the residual as independent noise, does not see.
    runs : the runs.
    condition : condition number of the weighted, column-normalised Jacobian at the solution.
    lowpass : Hz, the quasi-static band.
    static_sensors : names of the sensors with a static response (those compared).
    """

    parameters: dict
    uncertainties: dict
    dropped: dict
    nominal_site: dict
    site: dict
    residuals_before: np.ndarray
    residuals_after: np.ndarray
    frequencies: dict
    damping_ratios: np.ndarray
    damping_std: np.ndarray
    free_vibration: list
    runs: tuple
    condition: float
    lowpass: float
    static_sensors: tuple
    leave_one_out: list = field(default_factory=list)
    jackknife: dict = field(default_factory=dict)
    #: what the runs say against one another (run_agreement): one line each, the run named
    findings: list = field(default_factory=list)
    _problem: object = None

    def site_toml(self, influence_lines: str | None = None) -> str:
        """The calibrated site as TOML, with comments saying what was fitted and from what;
        ``influence_lines``: the file of the measured lines (relative to the site file) for
        its ``[influence_lines]`` section."""
        lines = ["# Site calibrated by movingforce calibrate", "# runs: " + ", ".join(
            f"{r.name} ({len(r.axle_weights)} axles, {r.axle_weights.sum() / 1e3:.1f} kN)"
            for r in self.runs)]
        lines.append(f"# quasi-static band: below {self.lowpass:.3g} Hz; relative residual "
                     f"RMS {np.mean(self.residuals_before):.2%} before, "
                     f"{np.mean(self.residuals_after):.2%} after")
        for name, value in self.parameters.items():
            spread = (f", {self.jackknife[name]:.5f} between runs (jackknife)"
                      if name in self.jackknife else "")
            lines.append(f"# fitted {name}: factor {value:.5f} +- "
                         f"{self.uncertainties[name]:.5f} (1 sd{spread})")
        for name, reason in self.dropped.items():
            lines.append(f"# not fitted {name}: {reason}")
        for run in self.runs:
            if run.kinematics_line():
                lines.append(f"# {run.name}: {run.kinematics_line()}")
        if np.any(np.isfinite(self.damping_ratios)):
            lines.append("# damping ratios from the free vibration after the trucks left: "
                         + ", ".join(f"mode {j + 1} {z:.4f} +- {s:.4f}" for j, (z, s) in
                                     enumerate(zip(self.damping_ratios, self.damping_std,
                                                   strict=True)) if np.isfinite(z)))
        measured = self.frequencies.get("measured_mean")
        if measured is not None:
            lines.append("# frequencies (Hz) measured " + ", ".join(
                f"{f:.4g}" for f in measured) + "; model "
                + ", ".join(f"{f:.4g}" for f in self.frequencies["calibrated"][:len(measured)]))
        site = dict(self.site)
        if "identification" in site:
            lines += ["# [identification]: the smoother's noise levels fitted on the runs (force "
                      "random walk per second over the squared mean axle weight,",
                      "# model error as fractions of each channel's RMS); process holds them "
                      "unless a record rejects them"]
        if influence_lines is not None:
            lines.append("# influence lines measured from the same runs (influence-lines "
                         "method, no bridge model)")
            site["influence_lines"] = {"file": str(influence_lines)}
        return "\n".join(lines) + "\n\n" + toml_text(site)

    def to_dict(self) -> dict:
        """The fit as plain values (for JSON)."""
        return {
            "parameters": self.parameters, "uncertainties": self.uncertainties,
            "dropped": self.dropped, "condition": self.condition, "lowpass_hz": self.lowpass,
            "runs": [r.name for r in self.runs],
            "static_sensors": list(self.static_sensors),
            "residuals_before": self.residuals_before, "residuals_after":
                self.residuals_after, "frequencies": self.frequencies,
            "damping_ratios": self.damping_ratios, "damping_std": self.damping_std,
            "leave_one_out": self.leave_one_out, "jackknife": self.jackknife,
            "conditioning": {r.name: r.conditioning for r in self.runs},
            "findings": list(self.findings),
            "kinematics": {r.name: r.kinematics for r in self.runs if r.kinematics},
        }


def calibrate(calibration: CalibrationInput, parameters=None, *, leave_one_out: bool = True,
              identify_options: dict | None = None) -> Calibration:
    """Fit the site's model to runs of trucks of known static axle weights.

    Parameters
    ----------
    calibration : CalibrationInput
        Nominal site and runs (:func:`load_calibration`).
    parameters : sequence of str, optional
        What to fit (overrides ``calibration.parameters``): ``flexural_rigidity``,
        ``segments[i].flexural_rigidity``, ``gauge.NAME``. Default: every candidate the runs
        can determine (see the module docstring).
    leave_one_out : bool
        Also weigh every run with ``identify`` on the nominal site and on a site calibrated on
        the other runs (needs two runs or more).
    identify_options : dict, optional
        Keyword arguments of :func:`movingforce.identification` for the leave-one-out weighing.

    Returns
    -------
    Calibration

    Raises
    ------
    IdentificationError
        Parameters the runs cannot determine (given explicitly), nothing to fit, or a fit
        that does not converge: one line.

    Notes
    -----
    Runs whose kinematics were found from their records (``Run.kinematics``) were placed on
    the nominal site, whose model error pulls the likelihood's peak (a nominal EI 10% high
    moved a 15 m/s run's speed 0.5% low, with displacement gauges): the site is fitted once,
    those runs' speeds and entry times are refined again on the fitted site (maximum
    likelihood from where they are), and the site is fitted again with them.
    """
    if not calibration.runs:
        raise IdentificationError("calibration: no runs")
    if any(run.kinematics for run in calibration.runs):
        with warnings.catch_warnings():  # the final fit says them
            warnings.simplefilter("ignore", MovingForceWarning)
            first = _calibrate(calibration, parameters)
        calibration = replace(calibration, runs=tuple(
            _refound(run, first.site, calibration.site) if run.kinematics else run
            for run in calibration.runs))
    result = _calibrate(calibration, parameters)
    levels = noise_levels_of_runs(calibration, result.site)
    if levels is not None:
        result.site["identification"] = levels
    if leave_one_out and len(calibration.runs) > 1:
        result.leave_one_out = _leave_one_out(calibration, list(result.parameters),
                                              identify_options or {})
        fits = [row["parameters"] for row in result.leave_one_out if row["parameters"]]
        if len(fits) >= 3 and len(fits) == len(calibration.runs):
            n = len(fits)
            for name in result.parameters:
                values = np.array([f.get(name, np.nan) for f in fits])
                if np.all(np.isfinite(values)):
                    result.jackknife[name] = float(np.sqrt((n - 1) / n * np.sum(
                        (values - values.mean())**2)))
    return result


def noise_levels_of_runs(calibration: CalibrationInput, site: dict) -> dict | None:
    """The smoother's noise levels of the calibrated ``site`` from its runs (the site's
    ``[identification]`` section, scenario.NoiseLevels): every run identified by the smoother
    on that site, its force random walk per second (the variance per step over the interval)
    and its model-error fractions, the geometric mean over the runs. None when no run gives
    them (a smoother that fails on every run, gauge families that differ between runs)."""
    from ..errors import MovingForceError
    from ..identification import identify

    rates, errors = [], []
    for run in calibration.runs:
        record = _rescaled(run, site, calibration.site)[1]
        scenario = scenario_from_dict(with_site(run.run_data, site))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MovingForceWarning)
            try:
                result = identify(scenario, record, condition=False, check_kinematics=False)
            except MovingForceError:
                continue
        levels = result.details["noise_levels"]
        # per step of the rate it ran at (a resampled record's, not the record's own)
        interval = float(levels.get("interval", record.time[1] - record.time[0]))
        rates.append(levels["force_noise_relative"] / interval)
        errors.append(levels["model_error_fractions"])
    if not rates or len({len(e) for e in errors}) != 1:
        return None
    return {"force_noise": float(np.exp(np.mean(np.log(rates)))),
            "model_error": [float(f) for f in np.exp(np.mean(np.log(errors), axis=0))]}


def _refound(run: Run, site: dict, nominal: dict) -> Run:
    """The run with the kinematics found from its record refined again on ``site`` (its
    record read as that site's ``scale`` reads it), from where they are."""
    from ..identification.kinematics import refine_kinematics

    estimated = [(entry["vehicle"] - 1, entry["parameter"])
                 for entry in run.kinematics["parameters"] if entry.get("estimated")]
    scenario = scenario_from_dict(with_site(run.run_data, site))
    record = _rescaled(run, site, nominal)[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        refined, report = refine_kinematics(scenario, record, kinds=(), estimated=estimated)
    vehicles = tuple(replace(v, layout=new.layout) for v, new in
                     zip(run.scenario.vehicles, refined.vehicles, strict=True))
    kinematics = {**report.summary(), "search": run.kinematics.get("search", []),
                  "findings": [*run.kinematics.get("findings", ()), *report.findings()],
                  "refined_on": "the calibrated site"}
    return replace(run, scenario=run.scenario.with_changes(vehicles=vehicles),
                   run_data=_with_kinematics(run.run_data, vehicles), kinematics=kinematics)


def _calibrate(calibration: CalibrationInput, parameters=None) -> Calibration:
    """:func:`calibrate` of the runs as they are, without the leave-one-out weighing."""
    from scipy import optimize
    runs = calibration.runs
    explicit = parameters if parameters is not None else calibration.parameters
    site = calibration.site
    nominal = _bridge_of(site, {})
    sensors = runs[0].scenario.sensors
    cutoff = calibration.lowpass or 0.5 * float(nominal.frequencies[0])
    static = np.array([i for i, q in enumerate(sensors.quantities) if q in STATIC_QUANTITIES],
                      dtype=int)
    tails = [_tail(run, nominal) for run in runs]
    windows, measured = [], []
    for run in runs:
        time = run.record.time
        rate = run.record.sampling_rate
        if not cutoff < 0.5 * rate:
            raise IdentificationError(f"calibration: the low-pass {cutoff:.3g} Hz must be "
                                      f"below the Nyquist frequency {0.5 * rate:.3g} Hz")
        start = min(v.layout.entry_time for v in run.scenario.vehicles)
        windows.append((time >= start) & (time <= run.scenario.crossing_end()))
        measured.append(lowpass_filter(run.record.values[:, static], cutoff, rate))
    candidates = _candidates(site, sensors, static, tails, runs)
    held = held_deck_parameters(runs) if site["bridge"].get("deck") is not None else {}
    if explicit is not None:
        refuse_held(explicit, held)
        unknown = [p for p in explicit if p not in candidates]
        if unknown:
            raise IdentificationError(
                f"calibration: unknown parameter {unknown[0]!r} (candidates: "
                f"{', '.join(candidates)})")
    problem = _Problem(site, runs, list(candidates), cutoff, tails, static, windows, measured)
    problem.reweigh(np.ones(len(candidates)))
    names, dropped = _select(problem, candidates, explicit)
    dropped = {**warn_held(held), **dropped}
    problem.names = names
    start = np.ones(len(names))
    before = _relative(problem, np.ones(len(names)))
    solution = None
    for _ in range(2):  # weighted by the residuals at the nominal point, then at the fit
        solution = optimize.least_squares(problem.residual, start, bounds=FACTOR_BOUNDS,
                                          x_scale=np.full(len(names), 0.01), diff_step=1e-4)
        if not solution.success or not np.all(np.isfinite(solution.x)):
            raise IdentificationError(f"calibration: the fit did not converge "
                                      f"({solution.message})")
        start = solution.x
        problem.reweigh(solution.x)
    solution.jac = _jacobian(problem, solution.x)  # at the final weights
    if not np.all(np.isfinite(solution.x)):
        raise IdentificationError(f"calibration: the fit did not converge ({solution.message})")
    at_bound = [n for n, v in zip(names, solution.x, strict=True)
                if np.isclose(v, FACTOR_BOUNDS, rtol=1e-3).any()]
    if at_bound:
        raise IdentificationError(
            f"calibration: the fit did not converge: {at_bound[0]} ran to its bound "
            f"{FACTOR_BOUNDS} (the runs do not fit the site's model)")
    jac = solution.jac
    covariance = np.linalg.pinv(jac.T @ jac)
    norms = np.linalg.norm(jac, axis=0)
    condition = float(np.linalg.cond(jac / np.where(norms > 0, norms, 1.0)))
    fitted = dict(zip(names, map(float, solution.x), strict=True))
    result_site = _site_with(site, fitted)
    zetas, zeta_std = _damping(tails)
    _apply_damping(result_site, zetas)
    calibrated = _bridge_of(result_site, {})
    frequencies = {"nominal": nominal.frequencies, "calibrated": calibrated.frequencies,
                   "measured": [None if t is None else t.frequencies for t in tails]}
    good = [t.frequencies for t in tails if t is not None]
    if good:
        frequencies["measured_mean"] = np.mean(good, axis=0)
    result = Calibration(
        parameters=fitted,
        uncertainties=dict(zip(names, map(float, np.sqrt(np.diag(covariance))), strict=True)),
        dropped=dropped, nominal_site=site, site=result_site,
        residuals_before=before, residuals_after=_relative(problem, solution.x),
        frequencies=frequencies, damping_ratios=zetas, damping_std=zeta_std,
        free_vibration=tails, runs=runs, condition=condition, lowpass=cutoff,
        static_sensors=tuple(sensors.names[i] for i in static), _problem=problem)
    result.findings = run_agreement(problem, solution.x, fitted)
    for message in result.findings:
        warnings.warn(message, MovingForceWarning, stacklevel=3)
    return result


#: A run whose record is more than this far (relative) from the calibrated model's response
#: to its given weights - its own least-squares factor - disagrees with the calibration: its
#: axle weights (a unit slip: 10x), or its gauges, are not those of the others.
RUN_FACTOR_TOLERANCE = 0.05
#: A run fitting the calibrated model this many times worse than the median run (and worse
#: than RUN_RESIDUAL_FLOOR) disagrees too: weights given to the wrong axles (swapped between
#: runs) leave the gross right and the shape wrong.
RUN_RESIDUAL_RATIO, RUN_RESIDUAL_FLOOR = 3.0, 0.02
#: A fitted factor this far from 1 is far from any nominal model of a bridge.
FAR_FACTOR = 0.3


def run_agreement(problem: _Problem, x, fitted: dict) -> list[str]:
    """What the runs of a calibration say against one another, one line each naming the run:
    a run whose record is a factor away from the calibrated model's response to its given
    weights (beyond RUN_FACTOR_TOLERANCE), a run that fits far worse than the others
    (RUN_RESIDUAL_RATIO, a shape the weights do not explain), runs with the same record (the
    between-runs figures then mean nothing), and fitted factors far from nominal."""
    found = []
    factors = problem.factors(x)
    _, model = problem.structure(factors)
    names = [problem.runs[0].scenario.sensors.names[i] for i in problem.static]
    sensitivity = np.array([factors.get(GAUGE + n, 1.0) for n in names])
    implied, misfit = [], []
    for measured, m, window in zip(problem.measured, model, problem.windows, strict=True):
        predicted = (sensitivity * m)[window]
        observed = measured[window]
        power = float(np.sum(predicted**2))
        c = float(np.sum(observed * predicted) / power) if power > 0 else float("nan")
        implied.append(c)
        norm = float(np.linalg.norm(observed))
        misfit.append(float(np.linalg.norm(observed - predicted) / norm) if norm > 0
                      else float("nan"))
    for run, c in zip(problem.runs, implied, strict=True):
        if np.isfinite(c) and abs(c - 1.0) > RUN_FACTOR_TOLERANCE:
            found.append(
                f"calibration {run.name}: its record is {c:.3g} times the calibrated model's "
                "response to its given axle weights (a run that agrees with the others reads "
                "1): check its axle_weights (N, static) and its gauges")
    if len(problem.runs) > 1:
        for i, (run, r) in enumerate(zip(problem.runs, misfit, strict=True)):
            others = [m for j, m in enumerate(misfit) if j != i and np.isfinite(m)]
            if others and r > max(RUN_RESIDUAL_FLOOR, RUN_RESIDUAL_RATIO * np.median(others)):
                found.append(
                    f"calibration {run.name}: fits the calibrated model far worse than the "
                    f"other runs (residual {r:.1%} against {np.median(others):.1%}): its axle "
                    "weights may belong to other axles (swapped between runs?), or its "
                    "layout or kinematics are wrong")
        for i, a in enumerate(problem.runs):
            for b in problem.runs[i + 1:]:
                if (a.record.values.shape == b.record.values.shape
                        and np.array_equal(a.record.values, b.record.values)):
                    found.append(
                        f"calibration {a.name} and {b.name} have the same record: it counts "
                        "twice, and the figures between runs (jackknife, leave-one-out) mean "
                        "nothing")
    for name, value in fitted.items():
        if abs(value - 1.0) > FAR_FACTOR:
            found.append(f"calibration: {name} fitted at {value:.3g} times nominal, far from "
                         "the site's model: check the runs' axle weights (N) and the gauges' "
                         "scale before using it")
    return found


def _tail(run: Run, bridge) -> FreeVibration | None:
    """The free vibration after the run's truck has left, fitted (None: too short)."""
    time = run.record.time
    start = run.scenario.crossing_end() + TAIL_DELAY
    tail = time >= start
    first = float(bridge.frequencies[0])
    if (time[-1] - start) * first < MIN_TAIL_PERIODS:
        return None
    nyquist = 0.5 * run.record.sampling_rate
    modes = [f for f in bridge.frequencies[:2] if f < 0.25 * nyquist]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return free_vibration(time[tail], run.record.values[tail], modes)


def _candidates(site, sensors, static, tails, runs=()) -> list[str]:
    names = [GAUGE + sensors.names[i] for i in static]
    names.append(GLOBAL)
    if site["bridge"].get("deck") is not None:
        held = held_deck_parameters(runs)
        girders = len(site["bridge"]["deck"]["girders"])
        return names + [n for n in deck_parameters(girders) if n not in held]
    names += [_segment_name(i) for i, s in enumerate(site["bridge"].get("segments") or ())
              if s.get("flexural_rigidity") is not None]
    return names


def _select(problem: _Problem, candidates: list[str], explicit) -> tuple[list[str], dict]:
    """The parameters to fit and, for the default, those dropped and why."""
    problem.names = list(candidates)
    x0 = np.ones(len(candidates))
    jac = _jacobian(problem, x0)
    norms = np.linalg.norm(jac, axis=0)
    wanted = list(explicit) if explicit is not None else candidates
    kept, dropped = [], {}
    for name in wanted:
        j = candidates.index(name)
        if norms[j] == 0:
            reason = "the runs' responses do not depend on it"
        else:
            trial = [candidates.index(k) for k in kept] + [j]
            sub = jac[:, trial] / norms[trial]
            condition = np.linalg.cond(sub)
            reason = None if condition < CONDITION_LIMIT else (
                f"not separable from {', '.join(kept) or 'the rest'} by these runs "
                f"(condition number {condition:.2g})")
        if reason is None:
            kept.append(name)
        elif explicit is not None:
            raise IdentificationError(
                f"calibration: the runs cannot determine {name}: {reason}; "
                + _advice(name))
        else:
            dropped[name] = reason
    for name, reason in dropped.items():
        warnings.warn(f"calibration: {name} not fitted: {reason}", MovingForceWarning,
                      stacklevel=3)
    if not kept:
        raise IdentificationError("calibration: the runs determine none of the parameters")
    return kept, dropped


def _advice(name: str) -> str:
    if name == GLOBAL or name.startswith("segments"):
        return ("strain and moment gauges see EI only through the frequencies: record the "
                "free vibration after the truck has left, or add displacement gauges")
    return "add runs, or fit fewer parameters"


def _jacobian(problem: _Problem, x, step: float = 1e-4) -> np.ndarray:
    base = problem.residual(x)
    columns = []
    for j in range(x.size):
        shifted = x.copy()
        shifted[j] += step
        columns.append((problem.residual(shifted) - base) / step)
    return np.column_stack(columns)


def _relative(problem: _Problem, p) -> np.ndarray:
    responses, _ = problem.blocks(p)
    return np.array([np.sqrt(np.mean(r**2, axis=0)) / np.maximum(
        np.sqrt(np.mean(m[w]**2, axis=0)), 1e-300) for r, m, w in
        zip(responses, problem.measured, problem.windows, strict=True)])


def _damping(tails) -> tuple[np.ndarray, np.ndarray]:
    """Inverse-variance means of the runs' damping ratios, per mode (NaN: none usable)."""
    fits = [t for t in tails if t is not None]
    if not fits:
        return np.full(0, np.nan), np.full(0, np.nan)
    m = max(t.damping_ratios.size for t in fits)
    zetas, stds = np.full(m, np.nan), np.full(m, np.nan)
    for j in range(m):
        pairs = [(t.damping_ratios[j], t.damping_std[j]) for t in fits
                 if t.damping_ratios.size > j and t.frequency_std[j]
                 < FREQUENCY_PRECISION * t.frequencies[j] and t.damping_std[j] > 0]
        if pairs:
            values, sd = np.array(pairs).T
            weights = 1 / sd**2
            zetas[j] = np.sum(weights * values) / weights.sum()
            stds[j] = 1 / np.sqrt(weights.sum())
    return zetas, stds


def _apply_damping(site: dict, zetas: np.ndarray) -> None:
    """Put the fitted damping ratios in the site's [bridge] (in place).

    The fitted modes get their ratios; with two, the modes above follow the Rayleigh law
    through them (zeta = a / 2w + b w / 2), with one, they keep the first's ratio.
    """
    found = np.flatnonzero(np.isfinite(zetas))
    if found.size == 0:
        return
    bridge = site["bridge"]
    modes = int(bridge.get("modes", _bridge_of(site, {}).modes))
    for key in ("damping_ratio", "damping_coefficient", "rayleigh_damping"):
        bridge.pop(key, None)
    if found.size == 1 or modes == 1:
        bridge["damping_ratio"] = float(zetas[found[0]])
        return
    omega = 2 * np.pi * _bridge_of(site, {}).frequencies
    j1, j2 = found[:2]
    system = np.array([[1 / (2 * omega[j1]), omega[j1] / 2], [1 / (2 * omega[j2]),
                                                              omega[j2] / 2]])
    a, b = np.linalg.solve(system, zetas[[j1, j2]])
    ratios = np.clip(a / (2 * omega) + b * omega / 2, 0.0, 0.95)
    ratios[found] = zetas[found]
    bridge["damping_ratio"] = [float(z) for z in ratios]


def _leave_one_out(calibration: CalibrationInput, names, options) -> list[dict]:
    """Weigh each run with identify on the nominal site and on one calibrated on the others."""
    from ..identification import identify

    rows = []
    for j, run in enumerate(calibration.runs):
        others = CalibrationInput(calibration.site, tuple(r for i, r in enumerate(
            calibration.runs) if i != j), None, calibration.lowpass)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MovingForceWarning)
            try:
                fit = _calibrate(others)  # the runs' kinematics as the full fit left them
                note = ""
            except IdentificationError as error:
                fit, note = None, str(error)
            row = {"run": run.name, "static": run.axle_weights.tolist(),
                   "parameters": {} if fit is None else fit.parameters}
            for label, site in (("before", calibration.site),
                                ("after", None if fit is None else fit.site)):
                if site is None:
                    row[label] = None
                    continue
                scenario = scenario_from_dict(with_site(run.run_data, site))
                record = _rescaled(run, site, calibration.site)[1]
                result = identify(scenario, record, condition=False, **options)
                row[label] = result.axle_weights.tolist()
        row["note"] = note
        rows.append(row)
    return rows


def measured_influence_lines(result: Calibration, **options):
    """Each gauge's influence line measured from the calibration runs (no bridge model).

    The runs' records are read as the calibrated site reads them (its ``scale``), so the
    lines weigh, with ``--method influence_line``, records read through that site.

    Parameters
    ----------
    result : Calibration
    **options
        Passed to :func:`movingforce.field.influence_lines.measure_influence_lines` (``spacing``,
        ``beyond_supports``, ``parameter_choice``, ...).

    Returns
    -------
    InfluenceLineFit
    """
    from .influence_lines import measure_influence_lines

    runs = [_rescaled(run, result.site, result.nominal_site) + (
        tuple(float(w) for w in run.axle_weights),) for run in result.runs]
    return measure_influence_lines(runs, **options)


def _rescaled(run: Run, site: dict, nominal: dict):
    """(scenario, record) of the run as the site's ``scale`` reads it (it was read with the
    nominal one): the lines measured from them record that scale."""
    names = run.scenario.sensors.names
    old = np.broadcast_to(np.asarray(nominal["sensors"].get("scale", 1.0), float), (len(names),))
    new = np.broadcast_to(np.asarray(site["sensors"].get("scale", 1.0), float), (len(names),))
    sensors = replace(run.scenario.sensors, scale=tuple(float(v) for v in new))
    return (run.scenario.with_changes(sensors=sensors),
            replace(run.record, values=run.record.values * (new / old)))


# --- writing ------------------------------------------------------------------------------------


def toml_text(data: dict) -> str:
    """TOML text of a nested dictionary of the scenario layout (tables, arrays of tables,
    numbers, strings, booleans and lists of them)."""
    out: list[str] = []

    def value(v) -> str:
        if isinstance(v, bool | np.bool_):
            return "true" if v else "false"
        if isinstance(v, int | np.integer):
            return str(int(v))
        if isinstance(v, float | np.floating):
            return repr(float(v))
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, list | tuple | np.ndarray):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise ScenarioError(f"cannot write {v!r} to TOML")

    def table(name: str, body: dict) -> None:
        scalars = {k: v for k, v in body.items() if not isinstance(v, dict) and not (
            isinstance(v, list | tuple) and v and all(isinstance(x, dict) for x in v))}
        out.append(f"[{name}]")
        out.extend(f"{k} = {value(v)}" for k, v in scalars.items() if v is not None)
        out.append("")
        for k, v in body.items():
            if isinstance(v, dict):
                table(f"{name}.{k}", v)
            elif k not in scalars:
                for item in v:
                    out.append(f"[[{name}.{k}]]")
                    out.extend(f"{a} = {value(b)}" for a, b in item.items() if b is not None)
                    out.append("")

    for name, body in data.items():
        if isinstance(body, list | tuple):  # a top-level array of tables ([[lanes]])
            for item in body:
                out.append(f"[[{name}]]")
                out.extend(f"{a} = {value(b)}" for a, b in item.items() if b is not None)
                out.append("")
        else:
            table(name, body)
    return "\n".join(out)


# --- report -------------------------------------------------------------------------------------


def write_report(result: Calibration, path, influence_lines=None) -> None:
    """A self-contained HTML report: parameters with uncertainties, residuals before and
    after, the leave-one-run-out weighing, figures (embedded PNG); with ``influence_lines``
    (an InfluenceLineFit, :func:`measured_influence_lines`) the measured lines too."""
    from ..formats.html_report import figure_html, write_page

    parts = [*_parameters_html(result), *_residuals_html(result),
             *_leave_one_out_html(result)]
    if influence_lines is not None:
        from .influence_lines import influence_line_figure

        parts.append(_influence_lines_html(influence_lines))
        parts.append(figure_html(influence_line_figure(influence_lines.influence_lines),
                                 "figure"))
    parts.append("<h2>Figures</h2>")
    figures = [*_run_figures(result), _free_vibration_figure(result),
               _leave_one_out_figure(result)]
    parts += [figure_html(figure, "figure") for figure in figures if figure is not None]
    write_page(path, "Calibration", parts)


def _parameters_html(result: Calibration) -> list[str]:
    """The runs, the fitted factors with both uncertainties, the kinematics found, damping."""
    from html import escape

    parts = ["<h1>Site calibration</h1>",
             f"<p>{len(result.runs)} runs: "
             + ", ".join(escape(r.name) for r in result.runs)
             + f"; quasi-static band below {result.lowpass:.3g} Hz; condition number of the "
             f"normalised Jacobian {result.condition:.3g}.</p>",
             "<h2>Fitted parameters</h2><table><tr><th>parameter</th><th>factor</th>"
             "<th>1 sd (Jacobian)</th><th>1 sd (jackknife, between runs)</th></tr>"]
    parts += [f"<tr><td>{escape(n)}</td><td>{v:.5f}</td>"
              f"<td>{result.uncertainties[n]:.5f}</td><td>"
              + (f"{result.jackknife[n]:.5f}" if n in result.jackknife else "-")
              + "</td></tr>" for n, v in result.parameters.items()]
    parts += [f"<tr><td>{escape(n)}</td><td colspan=2>not fitted: {escape(r)}</td>"
              "</tr>" for n, r in result.dropped.items()]
    parts.append("</table>")
    found = [(run.name, run.kinematics_line()) for run in result.runs if run.kinematics]
    if found:
        parts.append("<h2>Kinematics found from the records</h2><p>Runs without speed or "
                     "entry time: found on the nominal site (a global search, then maximum "
                     "likelihood), before the fit.</p><ul>" + "".join(
                         f"<li>{escape(name)}: {escape(line)}</li>"
                         for name, line in found) + "</ul>")
    if np.any(np.isfinite(result.damping_ratios)):
        parts.append("<p>Damping ratios from the free vibration: " + ", ".join(
            f"mode {j + 1}: {z:.4f} &plusmn; {s:.4f}" for j, (z, s) in enumerate(
                zip(result.damping_ratios, result.damping_std, strict=True))
            if np.isfinite(z)) + "</p>")
    return parts


def _residuals_html(result: Calibration) -> list[str]:
    """Relative residual RMS per run and gauge, before and after the fit."""
    from html import escape

    names = list(result.static_sensors)
    parts = ["<h2>Relative residual RMS of the low-passed response</h2><table><tr>"
             "<th>run</th>" + "".join(f"<th>{escape(n)}</th>" for n in names) + "</tr>"]
    for run, before, after in zip(result.runs, result.residuals_before,
                                  result.residuals_after, strict=True):
        parts.append(f"<tr><td>{escape(run.name)}</td>" + "".join(
            f"<td>{b:.2%} &rarr; {a:.2%}</td>" for b, a in zip(before, after, strict=True))
            + "</tr>")
    parts.append("</table>")
    return parts


def _leave_one_out_html(result: Calibration) -> list[str]:
    """The calibration truck's weights, each run weighed on a site fitted to the others."""
    from html import escape

    if not result.leave_one_out:
        return []

    def show(weights):
        return "-" if weights is None else " / ".join(f"{w / 1e3:.1f}" for w in weights)

    def error(weights, total):
        return "-" if weights is None else f"{np.sum(weights) / total - 1:+.2%}"

    parts = ["<h2>Calibration truck weighed, leave one run out</h2><p>Each run weighed with "
             "identify on the nominal site and on a site calibrated on the other runs.</p>"
             "<table><tr><th>run</th><th>static (kN)</th><th>before (kN)</th>"
             "<th>after (kN)</th><th>gross error before</th><th>after</th></tr>"]
    for row in result.leave_one_out:
        static = np.sum(row["static"])
        parts.append(f"<tr><td>{escape(row['run'])}</td><td>{show(row['static'])}</td>"
                     f"<td>{show(row['before'])}</td><td>{show(row['after'])}</td>"
                     f"<td>{error(row['before'], static)}</td>"
                     f"<td>{error(row['after'], static)}</td></tr>")
    parts.append("</table>")
    return parts


def _influence_lines_html(fit) -> str:
    """How the measured influence lines were fitted, and their misfit per gauge."""
    from html import escape

    misfits = []
    for lane, one in getattr(fit, "fits", {None: fit}).items():
        where = "" if lane is None else f"lane {escape(lane)} "
        misfits += [f"{where}{escape(n)} {r:.2%}" for n, r in
                    zip(one.influence_lines.names, one.residuals, strict=True)]
    return ("<h2>Measured influence lines</h2><p>From the runs by regularised least squares "
            f"({escape(fit.parameter_choice)}); relative misfit " + ", ".join(misfits)
            + ".</p>")


def _run_figures(result: Calibration) -> list:
    """One figure per run: its low-passed record against the nominal and calibrated models."""
    from matplotlib.lines import Line2D

    from ..formats.figures import UNITS, plt

    problem = result._problem
    names = list(result.static_sensors)
    before_model = problem.structure(problem.factors(np.ones(len(problem.names))))[1]
    after_factors = problem.factors([result.parameters[n] for n in problem.names])
    after_model = problem.structure(after_factors)[1]
    sensitivity = np.array([after_factors.get(GAUGE + n, 1.0) for n in names])
    figures = []
    for run, measured, b, a in zip(result.runs, problem.measured, before_model, after_model,
                                   strict=True):
        quantity = run.scenario.sensors.quantity
        label, unit, scale = UNITS.get(quantity, (quantity, "SI", 1.0))
        figure, axes = plt.subplots(1, 1, figsize=(8, 3.4))
        t = run.record.time
        for i, name in enumerate(names):
            line, = axes.plot(t, scale * measured[:, i], lw=1.6, label=name)
            axes.plot(t, scale * b[:, i], ":", color=line.get_color(), lw=1)
            axes.plot(t, scale * sensitivity[i] * a[:, i], "--", color=line.get_color(), lw=1)
        styles = [Line2D([], [], color="grey", lw=1.6, label="record (low-passed)"),
                  Line2D([], [], color="grey", ls=":", lw=1, label="nominal model"),
                  Line2D([], [], color="grey", ls="--", lw=1, label="calibrated model")]
        gauges = axes.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                             title="gauge", title_fontsize=7)
        axes.add_artist(gauges)
        axes.legend(handles=styles, fontsize=7, loc="lower left", bbox_to_anchor=(1.01, 0.0))
        axes.set_title(f"{run.name}: record and models", fontsize=9)
        axes.set_xlabel("time (s)")
        axes.set_ylabel(f"{label} ({unit})")
        figures.append(figure)
    return figures


def _free_vibration_figure(result: Calibration):
    """The first run's free vibration after the truck left, with the decaying sinusoids
    fitted to it (None without one)."""
    from ..formats.figures import UNITS, plt

    tails = [(run, tail) for run, tail in zip(result.runs, result.free_vibration, strict=True)
             if tail is not None]
    if not tails:
        return None
    run, tail = tails[0]
    time = run.record.time
    mask = time >= run.scenario.crossing_end() + TAIL_DELAY
    t = time[mask] - time[mask][0]
    basis = _decay_basis(t, tail.frequencies, tail.damping_ratios)
    y = run.record.values[mask]
    fitted = basis @ np.linalg.solve(basis.T @ basis, basis.T @ y)
    column = int(np.argmax(np.sqrt(np.mean(y**2, axis=0))))
    quantity = run.scenario.sensors.quantities[column]
    label, unit, scale = UNITS.get(quantity, (quantity, "SI", 1.0))
    figure, axes = plt.subplots(1, 1, figsize=(8, 3.2))
    axes.plot(t, scale * y[:, column], lw=1, label="record")
    axes.plot(t, scale * fitted[:, column], "--", lw=1, label="decaying sinusoids fitted")
    axes.set_title(f"{run.name}, {run.scenario.sensors.names[column]}: free vibration "
                   "after the truck left", fontsize=9)
    axes.set_xlabel("time after the tail starts (s)")
    axes.set_ylabel(f"{label} ({unit})")
    axes.legend(fontsize=8)
    return figure


def _leave_one_out_figure(result: Calibration):
    """Gross-weight errors of the leave-one-run-out weighing, before and after (None when
    no run was weighed after)."""
    from ..formats.figures import plt

    weighed = [row for row in result.leave_one_out if row["after"] is not None]
    if not weighed:
        return None
    figure, axes = plt.subplots(1, 1, figsize=(8, 3.0))
    position = np.arange(len(weighed))
    for shift, label in ((-0.2, "before"), (0.2, "after")):
        errors = [100 * (np.sum(row[label]) / np.sum(row["static"]) - 1) for row in weighed]
        axes.bar(position + shift, errors, width=0.4, label=f"{label} calibration")
    axes.axhline(0.0, color="black", lw=0.8)
    axes.set_xticks(position, [row["run"] for row in weighed])
    axes.set_ylabel("gross weight error (%)")
    axes.set_title("calibration truck weighed by identify, leave one run out", fontsize=9)
    axes.legend(fontsize=8)
    return figure
