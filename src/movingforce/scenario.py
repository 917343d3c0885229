"""The scenario: bridge, sensors, vehicles, road, record and simulation settings.

:func:`scenario_from_dict` validates a plain dictionary (as read from TOML, or built in Python
with numpy values) once, at the boundary, against the declarative schema :data:`SCENARIO` (one
:class:`~movingforce.schema.Table` per section): unknown keys, wrong types and out-of-range values
raise :class:`ScenarioError` with one line naming the full path of the key
(``scenario: 'vehicles[1].speed' must be positive, got -3.0``). Everything downstream can trust a
:class:`Scenario`.

To add a key, add a :class:`~movingforce.schema.Key` to its section's table (and pass it on in
the section's builder below); an array of tables is a ``TABLES`` key with its own table, as
``vehicles``, ``vehicles[i].harmonics``, ``bridge.supports`` and ``bridge.segments`` are, and is
reported as ``bridge.segments[2].end``; a value per gauge is ``Per("positions", "gauge")``.

The bridge (``[bridge]``; :func:`~movingforce.model.finite_elements.make_bridge` of its values, so a
uniform simply supported single span keeps the exact sine
:class:`~movingforce.model.bridge.Beam` and
anything else becomes a :class:`~movingforce.model.finite_elements.FiniteElementBeam`):

* ``span = L`` (m), or ``spans = [L1, L2, ...]`` (m, left to right, continuous over the interior
  supports); not both.
* ``flexural_rigidity`` (EI, N m^2), ``mass_per_length`` (kg/m): the reference section;
  ``modes`` (default 3).
* ``[[bridge.supports]]``: none (every support pinned) or one table per support position,
  left to right (``len(spans) + 1``), each ``vertical = "rigid"`` (default) or a spring
  stiffness >= 0 (N/m) and ``rotational = 0.0`` (default, a pin), ``"fixed"`` or a spring
  stiffness >= 0 (N m/rad).
* ``[[bridge.segments]]``: stretches ``start`` ... ``end`` (m from the left end, on the beam,
  not overlapping) with their own ``flexural_rigidity`` and/or ``mass_per_length``.
* damping, at most one of: ``damping_ratio`` (one value for every mode or one per mode, each in
  [0, 1)), ``damping_coefficient`` (the paper's C, N s/m^2) or ``rayleigh_damping = [alpha,
  beta]`` (C = alpha M + beta K, 1/s and s); none: undamped.
* ``elements``: finite-element mesh size (default: 16 per half wave of the highest mode, at
  least 24 per span; at most :data:`~movingforce.model.finite_elements.MAX_ELEMENTS`); unused by the
  exact sine beam.
* ``static_correction`` (default true): responses include the quasi-static part of the modes
  left out (static_correction.py), in simulation and identification alike.
* ``[bridge.deck]`` (``girders``, ``girder_flexural_rigidity``, ``girder_torsional_rigidity``,
  ``slab_flexural_rigidity``, ``slab_torsional_rigidity``, optional ``elements``): a
  slab-on-girder deck (:class:`~movingforce.model.deck.Deck`) instead of a beam, with
  ``[[lanes]]`` (``name``, ``centre``, ``direction``), ``sensors.transverse_positions`` (one
  per gauge) and each vehicle's ``lane``, ``track_width`` (default 1.8 m) and
  ``transverse_offset`` (default 0). The scenario's bridge is then the deck as its one
  vehicle sees it (:class:`~movingforce.model.deck.WheelLines`) or, with several vehicles or
  none, :class:`~movingforce.model.deck.DeckLanes`; each vehicle keeps its wheel lines
  (``VehicleSpec.wheel_lines``).

Vehicles (``[vehicle]`` or ``[[vehicles]]``) travel ``direction = "left_to_right"`` (default)
or ``"right_to_left"``; positions stay in the bridge's frame and ``entry_time`` is when the first
axle is over the support the vehicle enters over (the right end, x = L, right to left).

Unknown kinematics: a vehicle without ``speed`` (or ``speed = "unknown"``) has an unknown speed,
and then, unless ``entry_time`` is given, an unknown entry time; ``entry_time = "unknown"`` marks
the entry time alone. A speed given without an entry time keeps the entry time 0. The vehicle's
:class:`VehicleSpec` lists them in ``unknown`` (("speed", "entry_time")) and its layout holds
placeholders (:data:`PLACEHOLDER_SPEED`, entry time 0) that nothing reads:
:meth:`Scenario.require_kinematics` refuses them wherever a crossing is computed (simulation,
the forward operator, the crossing's end), and ``identify`` and ``calibrate`` estimate them
from the record first (identify.kinematic_search).

Sensors (``[sensors]``) lie inside the whole beam (0, total length), reaction gauges
(``quantity = "reaction"``, load cells under a bearing) on a support (0 and the total length
included); strain gauges
(``quantity = "strain"``, or ``"strain"`` in ``quantities``) need ``neutral_axis_distance``
(m below the neutral axis, one value or one per gauge; negative above it) and read
``M d / EI(x)``, tension positive.

Measured influence lines (``[influence_lines] file = "il.csv"``, optional): the CSV written by
``movingforce influence-lines`` (column ``position`` in m, then one per gauge, response per N),
read when the scenario is built; a relative ``file`` is relative to the TOML file it is
written in (:func:`resolve_paths`, applied by
:func:`movingforce.scenario_files.read_scenario_data`). The
``influence_line`` method weighs with them; every other method ignores them.
"""

from __future__ import annotations

import functools
import re
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import MovingForceWarning, ScenarioError
from .formats.csv_tables import column_name
from .formats.influence_line_files import read_influence_lines
from .model.bridge import DERIVATIVE_ORDER, RESPONSE_QUANTITIES, SUPPORT_QUANTITIES, Beam
from .model.deck import Deck, Lane, vehicle_path
from .model.finite_elements import FIXED as FIXED_SUPPORT
from .model.finite_elements import (
    MAX_ELEMENTS,
    FiniteElementBeam,
    Segment,
    Support,
    make_bridge,
)
from .model.finite_elements import RIGID as RIGID_SUPPORT
from .model.influence_lines import InfluenceLines, LaneInfluenceLines
from .model.measure import MAX_GAP_INTERVALS
from .model.road import PROFILES, Road
from .model.traffic import TRAFFIC_KINDS, Traffic
from .model.vehicles import (
    DIRECTIONS,
    ArticulatedVehicle,
    AxleLayout,
    ForcedVehicle,
    Harmonic,
    RigidVehicle,
    VehicleBody,
)
from .schema import (
    BOOLEAN,
    INTEGER,
    NUMBER,
    NUMBERS,
    POSITIVE,
    STRING,
    STRINGS,
    TABLE,
    TABLE_OR_TABLES,
    TABLES,
    Invalid,
    Key,
    OneOf,
    Per,
    Range,
    Rule,
    Table,
    Type,
    show,
    validate,
)

VEHICLE_MODELS = ("rigid", "articulated", "forces")

#: The keys of a vehicle table that place its axles (an AxleLayout); the rest is its model.
LAYOUT_KEYS = ("speed", "axle_offsets", "entry_time", "direction")

#: The kinematics a scenario may leave unknown, to be estimated from a record.
KINEMATICS = ("speed", "entry_time", "axle_offsets")
#: How a scenario writes an unknown speed or entry time (or leaves ``speed`` out).
UNKNOWN = "unknown"
#: Speed (m/s) held by the layout of a vehicle whose speed is unknown: a placeholder that keeps
#: the AxleLayout valid; :meth:`Scenario.require_kinematics` keeps anything from reading it.
PLACEHOLDER_SPEED = 1.0
#: Axle spacing (m) of the placeholder layout of a vehicle whose axle offsets are unknown.
PLACEHOLDER_SPACING = 1.0

MIXED = "mixed"

MAX_MODES = 200
"""Most bridge modes a scenario may keep. Mode j of the Euler-Bernoulli beam has a half
wavelength of L / j and a frequency j^2 f_1; at j = 200 the half wave is L/200 (0.14 m on a 27 m
span), far shorter than any deck is deep, where the theory no longer holds (shear and rotary
inertia), and the frequency is 4e4 f_1, hundreds of kHz."""

MIN_TIME_STEP = 1e-7
"""Shortest ``simulation.time_step`` accepted, s."""

MAX_STEPS = 1e10
"""Most Newmark steps a scenario may need to be simulated. The simulation is streamed chunk
by chunk with only the vehicles on the bridge integrated (simulate.write_simulation), so this
bounds run time, not memory: a day of record at 1 kHz with ten steps per sample is 8.6e8
steps (tens of minutes); 1e10 is the order of a day's work."""

MAX_SENSORS = 1000
"""Most sensors a scenario may have: a bridge carries tens to hundreds of gauges; far more
only multiplies the memory of every step (each sensor is a column of every chunk)."""

PLAUSIBLE_SPEED = 50.0
"""Fastest plausible vehicle speed, m/s (180 km/h): a faster one is warned about, as a speed
in km/h given as m/s (80 for 80 km/h) would be."""

MAX_SPEED = 200.0
"""Fastest speed accepted, m/s (720 km/h): beyond any road or rail vehicle."""

MIN_AXLE_SPACING = 0.5
"""Shortest distance between two axles, m: no wheels fit closer (a small trailer wheel is
about 0.5 m across; truck tandems are 1.2-1.4 m apart)."""

MAX_STATIC_DEFLECTION = 0.1
"""Largest static deflection under a vehicle's weight, as a fraction of the span
(``W L^3 / (48 EI)``): bridges deflect L/800 or less; beyond L/10 the small-deflection beam
model has no meaning (a flexural rigidity in the wrong unit)."""

MIN_FIRST_FREQUENCY = 0.01
"""Lowest first bridge frequency, Hz (a period of 100 s): the longest suspension bridges sway
at about 0.05 Hz."""

#: The simulator's default step (:func:`default_time_step`) keeps omega_max * h below
#: PHASE_STEP (about 60 steps per period of the highest frequency) and the phase drift of a
#: freely ringing mode below PHASE_DRIFT (radians); together they hold responses within 0.5%
#: of peak of the converged solution (tests/test_simulate.py).
PHASE_STEP = 0.1
PHASE_DRIFT = 0.01


@dataclass(frozen=True)
class Sensors:
    """Sensor layout: measured quantities, positions (m from the left support), column names.

    ``quantity`` is the one quantity of every sensor, or ``"mixed"`` when ``quantities`` (one
    per sensor) differ. ``neutral_axis_distances`` (m below the neutral axis, one per sensor)
    is given when a sensor is a strain gauge.
    """

    quantity: str
    positions: tuple[float, ...]
    names: tuple[str, ...]
    per_sensor: tuple[str, ...] | None = None
    neutral_axis_distances: tuple[float, ...] | None = None  # m below the neutral axis
    scale: tuple[float, ...] = (1.0,)  # SI units per raw unit: one value, or one per sensor

    @property
    def count(self) -> int:
        return len(self.positions)

    @property
    def quantities(self) -> tuple[str, ...]:
        """The quantity of every sensor."""
        return self.per_sensor if self.per_sensor is not None else (self.quantity,) * self.count

    @property
    def orders(self) -> tuple[int, ...]:
        """The time-derivative orders of the modal coordinates the sensors need, ascending."""
        return tuple(sorted({DERIVATIVE_ORDER[q] for q in self.quantities}))

    def matrices(self, bridge) -> np.ndarray:
        """(3, l, n) sensor matrices of the layout on ``bridge`` (Beam.sensor_matrices)."""
        return bridge.sensor_matrices(self.quantities, self.positions,
                                      self.neutral_axis_distances)


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle of a scenario: its axle layout and, for simulation, its model.

    ``unknown`` names the kinematics not known (a subset of :data:`KINEMATICS`, "speed",
    "entry_time" and "axle_offsets"): the layout holds placeholders for them, to be estimated
    from a record
    (identify.kinematic_search.find_kinematics) before anything reads them.
    """

    layout: AxleLayout
    model: RigidVehicle | ArticulatedVehicle | ForcedVehicle | None = None
    convective_velocity: bool = False
    roughness_rate: bool = False
    unknown: tuple[str, ...] = ()
    #: On a deck: the lane's name and the (left, right) wheel lines, m across the deck.
    lane: str | None = None
    wheel_lines: tuple[float, float] | None = None
    #: With the axle offsets unknown: the number of axles given (None: found too).
    axle_count: int | None = None

    def __post_init__(self) -> None:
        unknown = tuple(self.unknown)
        if not set(unknown) <= set(KINEMATICS):
            raise ScenarioError(f"vehicle: unknown kinematics must be among "
                                f"{', '.join(KINEMATICS)}, got {list(unknown)}")
        object.__setattr__(self, "unknown", tuple(k for k in KINEMATICS if k in unknown))


@dataclass(frozen=True)
class RecordSettings:
    """Sampling and measurement noise of a simulated record, and the conditioning of a
    measured one (signal_conditioning.py: reading and identification only)."""

    sampling_rate: float = 1000.0  # Hz
    noise_percent: float = 0.0  # eq. 23, percent of each sample
    rms_noise_percent: float = 0.0  # additive, percent of each channel's RMS
    seed: int = 0
    duration: float | None = None  # s; default: until the last axle leaves the span
    remove_offsets: bool = True  # each gauge's zero offset and drift removed
    drift_order: int = 1  # polynomial order of the drift (0: offset only)
    notch: tuple[float, ...] = ()  # Hz, lines removed with their harmonics
    max_gap_intervals: float = MAX_GAP_INTERVALS  # longest step resampled, in intervals
    #: identification on the model's band: "default" (the method's), "off", "auto" or Hz
    resample: str | float = "default"

    @property
    def sampling_interval(self) -> float:
        return 1.0 / self.sampling_rate


@dataclass(frozen=True)
class SimulationSettings:
    """Newmark-beta parameters and time step of the forward model."""

    time_step: float | None = None  # s; default chosen from the highest frequency
    beta: float = 0.25
    gamma: float = 0.5


@dataclass(frozen=True)
class AxleSensors:
    """Two axle detectors on the road (tape switches, piezo strips) and their record columns.

    positions : (m) along the road, the left support at 0 (on the left approach they are < 0,
        beyond the right end > L), increasing: a vehicle that hits the first one first travels
        left to right, one that hits the second one first right to left.
    names : record columns carrying their signals.
    noise_percent : simulated additive noise, percent of the pulse peak (simulation only).
    contact_length : tyre contact length (m) that sets the simulated pulse width.
    min_speed, max_speed : plausible speeds (m/s); others are reported, not used.
    max_axle_spacing : longest spacing (m) between axles of one vehicle.
    lane : on a deck, the lane whose vehicles this pair sees (strips across that lane only);
        None: every vehicle (one pair across the whole road).
    """

    positions: tuple[float, float]
    names: tuple[str, str] = ("A1", "A2")
    noise_percent: float = 2.0
    contact_length: float = 0.2
    min_speed: float = 1.0
    max_speed: float = 50.0
    max_axle_spacing: float = 12.0
    lane: str | None = None

    def sees(self, vehicle) -> bool:
        """Whether a vehicle (a VehicleSpec) drives over this pair: every vehicle for a pair
        without a lane, else those of its lane."""
        return self.lane is None or getattr(vehicle, "lane", None) == self.lane

    @property
    def spacing(self) -> float:
        """Distance from the first to the second detector, m."""
        return self.positions[1] - self.positions[0]


@dataclass(frozen=True)
class AxleDetection:
    """Axles found in the bridge's own gauges (nothing on the road; identify.axle_finding).

    sensors : names of the record channels (among ``[sensors]``) whose sharp axle signatures
        (steps of shear and reaction gauges, kinks of moments and strains) find the axles;
        ``[axle_detection]`` without ``sensors``: every gauge.
    min_speed, max_speed : the speeds searched, m/s.
    """

    sensors: tuple[str, ...]
    min_speed: float = 3.0
    max_speed: float = 50.0

    def channels(self, names) -> list[int]:
        """Indices of the detecting channels among the scenario's sensor ``names``."""
        return [list(names).index(n) for n in self.sensors]


@dataclass(frozen=True)
class NoiseLevels:
    """The smoother's noise levels of a site (``[identification]``, as ``calibrate`` fits
    them from its runs): what ``process`` holds from a record's first window on, unless the
    record rejects them (a likelihood-ratio test; the smoother searches again then).

    force_noise : variance of the axle forces' random walk per second, over the squared mean
        axle weight (1/s): a step of the record's interval dt has ``force_noise * dt``.
    model_error : what the model cannot explain, as a fraction of each channel's RMS, one per
        family of gauges (time-derivative order: displacements, moments and strains first,
        then velocities, then accelerations, those the site has).
    """

    force_noise: float
    model_error: tuple[float, ...]

    def held(self, interval: float) -> dict:
        """The levels as the smoother holds them (``Problem.held_levels``) for a record
        sampled every ``interval`` s."""
        return {"force_noise_relative": float(self.force_noise * interval),
                "model_error_fractions": [float(f) for f in self.model_error],
                "source": "site", "interval": float(interval)}


@dataclass(frozen=True)
class Scenario:
    """Everything needed to simulate a crossing or interpret a record of it."""

    bridge: Beam | FiniteElementBeam
    sensors: Sensors
    vehicles: tuple[VehicleSpec, ...]
    road: Road = field(default_factory=Road)
    record: RecordSettings = field(default_factory=RecordSettings)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    #: The axle detectors (``[axle_sensors]``), or the first pair of ``[[axle_sensors]]``
    #: (one pair per lane of a deck; ``detector_pairs`` holds them all); None: none.
    axle_sensors: AxleSensors | None = None
    #: Responses include the quasi-static part of the modes the model leaves out
    #: (static_correction.py), in simulation and identification alike; off: the n-mode
    #: series alone (the paper's VBRIAN and LOADID).
    static_correction: bool = True
    #: Measured influence lines of the gauges (``[influence_lines] file = "il.csv"``), for
    #: the ``influence_line`` method (LaneInfluenceLines: measured per lane of a deck);
    #: None when the site has none.
    influence_lines: InfluenceLines | LaneInfluenceLines | None = None
    #: The site's traffic (road or rail) and the weights plausible for it.
    traffic: Traffic = field(default_factory=Traffic)
    #: Axles found in the bridge's own gauges (``[axle_detection]``), or None.
    axle_detection: AxleDetection | None = None
    #: Every pair of axle detectors: ``(axle_sensors,)`` for one pair, one per lane for
    #: ``[[axle_sensors]]`` (each with its ``lane``); () without detectors.
    detector_pairs: tuple[AxleSensors, ...] = ()
    #: The smoother's noise levels of the site (``[identification]``), or None.
    noise_levels: NoiseLevels | None = None

    def __post_init__(self) -> None:
        if not self.detector_pairs and self.axle_sensors is not None:
            object.__setattr__(self, "detector_pairs", (self.axle_sensors,))
        elif self.detector_pairs and self.axle_sensors is None:
            object.__setattr__(self, "axle_sensors", self.detector_pairs[0])
        length = self.bridge.span
        for number, spec in enumerate(self.vehicles, start=1):
            held = spec.layout.bridge_length
            if held is not None and abs(held - length) > 1e-9 * length:
                raise ScenarioError(
                    f"scenario: vehicle {number} is laid out on a bridge {held:g} m long, this "
                    f"one is {length:g} m (a {spec.layout.direction} layout enters over the "
                    "right end: build it with this bridge's length)")

    @property
    def vehicle(self) -> VehicleSpec:
        """The vehicle of a single-vehicle scenario."""
        if len(self.vehicles) != 1:
            raise ScenarioError(f"scenario has {len(self.vehicles)} vehicles, expected one")
        return self.vehicles[0]

    @property
    def axles(self) -> int:
        """Total number of axles over all vehicles."""
        return sum(v.layout.axles for v in self.vehicles)

    @property
    def unknown_kinematics(self) -> tuple[tuple[int, str], ...]:
        """(vehicle index from 0, "speed" or "entry_time") of every kinematic not known."""
        return tuple((i, kind) for i, v in enumerate(self.vehicles) for kind in v.unknown)

    def require_kinematics(self, purpose: str) -> None:
        """Refuse (ScenarioError, one line) a vehicle whose speed or entry time is unknown:
        ``purpose`` (what needs them, e.g. "simulate") is named in the message."""
        if not self.unknown_kinematics:
            return
        unknown = self.unknown_kinematics
        # a vehicle without its layout is named by it: the speed is then the least of it
        index, kind = next((u for u in unknown if u[1] == "axle_offsets"), unknown[0])
        path = "vehicle" if len(self.vehicles) == 1 else f"vehicles[{index}]"
        raise ScenarioError(
            f"scenario: '{path}.{kind}' is not given: {purpose} needs every vehicle's "
            f"{'axle layout' if kind == 'axle_offsets' else 'speed and entry time'} (identify "
            "estimates them from the record)")

    def crossing_end(self) -> float:
        """Record time at which the last axle leaves the span, s."""
        if not self.vehicles:
            raise ScenarioError("scenario: no vehicle is described (a weigh-in-motion site, "
                                "whose traffic process finds): give [vehicle] or "
                                "[[vehicles]] to simulate or identify a crossing")
        self.require_kinematics("the end of the crossing")
        return max(v.layout.exit_times(self.bridge.span)[-1] for v in self.vehicles)

    def with_changes(self, **changes: Any) -> Scenario:
        """A copy with top-level fields replaced (``bridge=...``, ``record=...``); new
        ``axle_sensors`` alone are the scenario's one pair."""
        if "axle_sensors" in changes and "detector_pairs" not in changes:
            changes["detector_pairs"] = ()
        return replace(self, **changes)


# --- schema -------------------------------------------------------------------------------------

RIGID = ("model", ("rigid",))
FORCES = ("model", ("forces",))
PER_AXLE = Per("axle_offsets", "axle")
PER_POSITION = Per("positions", "position", single=False)
AT_LEAST_0 = Range(0)


def _increasing(values) -> bool:
    return all(b > a for a, b in zip(values, values[1:], strict=False))


def _number_or_unknown(value):
    if isinstance(value, str):
        if value == UNKNOWN:
            return UNKNOWN
        raise Invalid(f'must be a number or "{UNKNOWN}"', value)
    try:
        return NUMBER.convert(value)
    except Invalid:
        raise Invalid(f'must be a number or "{UNKNOWN}"', value) from None


#: A number, or "unknown" (a kinematic to estimate from the record).
NUMBER_OR_UNKNOWN = Type(f'number or "{UNKNOWN}"', _number_or_unknown)


@dataclass(frozen=True)
class Known:
    """A schema constraint: ``constraints`` checked unless the value is "unknown"."""

    constraints: tuple

    def check(self, value, scope) -> None:
        if value != UNKNOWN:
            for constraint in self.constraints:
                constraint.check(value, scope)


@dataclass(frozen=True)
class AtMost:
    """A schema constraint: a list of at most ``count`` items (``noun``: what they are)."""

    count: int
    noun: str

    def check(self, value, scope) -> None:
        if len(value) > self.count:
            raise Invalid(f"must list at most {self.count} {self.noun}", len(value))


def _restraint(word: str, unit: str) -> Type:
    """A support restraint: ``word`` ("rigid", "fixed") or a spring stiffness >= 0 in ``unit``."""
    text = f'must be "{word}" or a stiffness >= 0 ({unit})'

    def convert(value):
        if isinstance(value, str) and value == word:
            return word
        try:
            number = NUMBER.convert(value)
        except Invalid:
            raise Invalid(text, value) from None
        if number < 0:
            raise Invalid(text, value)
        return number

    return Type(f'"{word}" or number', convert)


SUPPORT = Table((
    Key("vertical", _restraint(RIGID_SUPPORT, "N/m"), RIGID_SUPPORT),
    Key("rotational", _restraint(FIXED_SUPPORT, "N m/rad"), 0.0),
))

SEGMENT = Table((
    Key("start", NUMBER, None, AT_LEAST_0, True),  # m from the left end
    Key("end", NUMBER, None, POSITIVE, True),  # m
    Key("flexural_rigidity", NUMBER, None, POSITIVE),  # N m^2
    Key("mass_per_length", NUMBER, None, POSITIVE),  # kg/m
))

DECK = Table((
    Key("girders", NUMBERS, None, Rule(lambda g: len(g) >= 2 and _increasing(g),
                                       "must list two or more girder lines (m across), "
                                       "strictly increasing"), True),
    Key("girder_flexural_rigidity", NUMBERS, None, (POSITIVE, Per("girders", "girder")),
        True),  # N m^2, one value or one per girder
    Key("girder_torsional_rigidity", NUMBERS, None, (AT_LEAST_0, Per("girders", "girder")),
        True),  # N m^2
    Key("slab_flexural_rigidity", NUMBER, None, AT_LEAST_0, True),  # N m^2 per m of span
    Key("slab_torsional_rigidity", NUMBER, None, AT_LEAST_0, True),  # N m^2 per m of span
    Key("elements", INTEGER, None, Range(2, note="girder elements per span")),
))

BRIDGE = Table(
    (
        Key("span", NUMBER, None, POSITIVE),  # m (one span) ...
        Key("spans", NUMBERS, None, POSITIVE),  # ... or one length per span, m
        Key("flexural_rigidity", NUMBER, None, POSITIVE),  # EI, N m^2 (a beam's: required)
        Key("mass_per_length", NUMBER, None, POSITIVE, True),  # kg/m
        Key("modes", INTEGER, 3, Range(1, MAX_MODES, note="the modal model's practical range")),
        Key("damping_ratio", NUMBERS, None, Range(0, 1, high_open=True)),  # one or one per mode
        Key("damping_coefficient", NUMBER, None, AT_LEAST_0),  # N s/m^2
        Key("rayleigh_damping", NUMBERS, None, (  # (alpha 1/s, beta s)
            Rule(lambda v: len(v) == 2, "must be two numbers [alpha (1/s), beta (s)]"),
            AT_LEAST_0)),
        Key("elements", INTEGER, None, Range(1, MAX_ELEMENTS)),
        Key("supports", TABLES, None, Rule(len, "must be a non-empty array of tables"),
            table=SUPPORT),
        Key("segments", TABLES, None, Rule(len, "must be a non-empty array of tables"),
            table=SEGMENT),
        # responses include the quasi-static part of the modes left out (static_correction.py)
        Key("static_correction", BOOLEAN, True),
        Key("deck", TABLE, None, table=DECK),  # a slab-on-girder deck (model/deck.py)
    ),
    exclusive=(("span", "spans"), ("damping_ratio", "damping_coefficient", "rayleigh_damping")),
)

SENSORS = Table(
    (
        Key("quantity", STRING, "bending_moment", OneOf(RESPONSE_QUANTITIES)),
        Key("quantities", STRINGS, None, (OneOf(RESPONSE_QUANTITIES), PER_POSITION)),
        # m below the neutral axis; read for strain gauges only (non-zero there, checked with
        # the quantities), any value for the others in a per-gauge list
        Key("neutral_axis_distance", NUMBERS, None, Per("positions", "gauge")),
        # m; several gauges may share a position (the same member of two trusses or girders)
        Key("positions", NUMBERS, None, AtMost(MAX_SENSORS, "sensors"), True),
        Key("names", STRINGS, None, (
            PER_POSITION,
            Rule(lambda n: len(set(n)) == len(n), "must be unique"),
            Rule(lambda n: "time" not in n, "must not use 'time' (the record's time column)"),
        )),
        Key("scale", NUMBERS, (1.0,), (Per("positions", "gauge"),  # SI per raw unit
                                       Rule(lambda s: 0 not in s, "must be non-zero"))),
        # m across a deck (the girders' frame), one per gauge: the girder line it is on
        Key("transverse_positions", NUMBERS, None, PER_POSITION),
    ),
    exclusive=(("quantity", "quantities"),),
)

HARMONIC = Table((
    Key("amplitude", NUMBERS, None, PER_AXLE, True),  # N
    Key("frequency", NUMBER, None, AT_LEAST_0, True),  # Hz
    Key("phase", NUMBERS, (0.0,), PER_AXLE),  # rad
))

SPRUNG = ("model", ("rigid", "articulated"))
ARTICULATED = ("model", ("articulated",))

BODY = (
    Key("mass", NUMBER, None, POSITIVE, True),  # kg, sprung
    Key("pitch_inertia", NUMBER, None, POSITIVE, True),  # kg m^2, about its centre of mass
    Key("centre_of_mass", NUMBER, None),  # m behind the vehicle's first axle
)
TRACTOR = Table((Key("axles", INTEGER, None, Range(1), True), *BODY))  # the first `axles` axles
TRAILER = Table(BODY)

@dataclass(frozen=True)
class MinSpacing:
    """A schema constraint: consecutive axle offsets at least MIN_AXLE_SPACING apart."""

    def check(self, value, scope) -> None:
        for i, (a, b) in enumerate(zip(value, value[1:], strict=False)):
            if b - a < MIN_AXLE_SPACING:
                raise Invalid(f"puts axles {i + 1} and {i + 2} {show(b - a)} m apart, closer "
                              f"than {show(MIN_AXLE_SPACING)} m (no wheels fit closer; "
                              "offsets are in m)", b, f"[{i + 1}]")


VEHICLE = Table((
    # m/s, direction of travel; absent or "unknown": estimated from the record (identify)
    Key("speed", NUMBER_OR_UNKNOWN, None, Known((POSITIVE, Range(
        high=MAX_SPEED, note="m/s; faster is no vehicle")))),
    # m behind the first axle; absent: the layout is found from the record (identify)
    Key("axle_offsets", NUMBERS, None, (
        Rule(lambda x: x == 0, "must be 0 (the first axle)", index=0),
        Rule(_increasing, "must be strictly increasing"),
        MinSpacing(),
    )),
    # the number of axles when the offsets are not given (absent: found from the record)
    Key("axles", INTEGER, None, Range(1)),
    # s, first axle over the support it enters over; absent: 0, or unknown with the speed
    Key("entry_time", NUMBER_OR_UNKNOWN, None),
    Key("direction", STRING, DIRECTIONS[0], OneOf(DIRECTIONS)),
    Key("model", STRING, None, OneOf(VEHICLE_MODELS)),
    Key("convective_velocity", BOOLEAN, False),
    Key("roughness_rate", BOOLEAN, False),
    Key("mass", NUMBER, None, POSITIVE, True, when=RIGID),  # kg
    Key("pitch_inertia", NUMBER, None, POSITIVE, True, when=RIGID),  # kg m^2
    Key("axle_stiffness", NUMBERS, None, (POSITIVE, PER_AXLE), True, when=SPRUNG),  # N/m
    Key("axle_damping", NUMBERS, None, (AT_LEAST_0, PER_AXLE), True, when=SPRUNG),  # N s/m
    Key("centre_of_mass", NUMBER, None, when=RIGID),  # m behind the first axle
    Key("axle_masses", NUMBERS, None, (POSITIVE, PER_AXLE), when=SPRUNG),  # kg, unsprung
    Key("tyre_stiffness", NUMBERS, None, (POSITIVE, PER_AXLE), when=SPRUNG),  # N/m
    Key("tyre_damping", NUMBERS, None, (AT_LEAST_0, PER_AXLE), when=SPRUNG),  # N s/m
    Key("hitch", NUMBER, None, (), True, when=ARTICULATED),  # m behind the first axle
    Key("tractor", TABLE, None, required=True, table=TRACTOR, when=ARTICULATED),
    Key("trailer", TABLE, None, required=True, table=TRAILER, when=ARTICULATED),
    Key("axle_weights", NUMBERS, None, PER_AXLE, True, when=FORCES),  # N
    Key("harmonics", TABLES, (), table=HARMONIC, when=FORCES),
    # on a deck: the lane's name, wheel lines' distance (m; default 1.8) and the vehicle's
    # offset from the lane centre (m across; default 0)
    Key("lane", STRING, None),
    Key("track_width", NUMBER, None, POSITIVE),
    Key("transverse_offset", NUMBER, None),
))

#: Distance between a vehicle's wheel lines on a deck when not given, m.
DEFAULT_TRACK_WIDTH = 1.8

LANE = Table((
    Key("name", STRING, None, Rule(len, "must be a non-empty name"), True),
    Key("centre", NUMBER, None, (), True),  # m across the deck
    Key("direction", STRING, DIRECTIONS[0], OneOf(DIRECTIONS)),
))

VEHICLE_KEYS = set(VEHICLE.names)

ROAD = Table((
    Key("profile", STRING, "smooth", OneOf(PROFILES)),
    Key("seed", INTEGER, 0, AT_LEAST_0),
    Key("approach_length", NUMBER, None, AT_LEAST_0),  # m
    Key("min_spatial_frequency", NUMBER, 0.01, POSITIVE),  # cycles/m
    Key("max_spatial_frequency", NUMBER, 3.0, POSITIVE),  # cycles/m
))

#: A list of frequencies, Hz; an empty list is none.
FREQUENCIES = Type("numbers", lambda v: () if isinstance(v, list | tuple) and not v
                   else NUMBERS.convert(v))

def _resample(value):
    if value in ("default", "off", "auto"):
        return value
    if isinstance(value, str):
        raise Invalid("must be 'default', 'off', 'auto' or a sampling rate in Hz", value)
    rate = NUMBER.convert(value)
    if not rate > 0:
        raise Invalid("must be 'default', 'off', 'auto' or a positive sampling rate in Hz",
                      value)
    return rate


#: ``[record] resample``: "default", "off", "auto" or a positive rate, Hz.
RESAMPLE = Type("'default', 'off', 'auto' or a rate in Hz", _resample)

RECORD = Table((
    Key("sampling_rate", NUMBER, 1000.0, POSITIVE),  # Hz
    Key("noise_percent", NUMBER, 0.0, AT_LEAST_0),
    Key("rms_noise_percent", NUMBER, 0.0, AT_LEAST_0),
    Key("seed", INTEGER, 0, AT_LEAST_0),
    Key("duration", NUMBER, None, POSITIVE),  # s
    # conditioning of measured records (signal_conditioning.py), not used by simulate
    Key("remove_offsets", BOOLEAN, True),
    Key("drift_order", INTEGER, 1, Range(0, 3)),
    Key("notch", FREQUENCIES, (), POSITIVE),  # Hz
    Key("max_gap_intervals", NUMBER, MAX_GAP_INTERVALS, Range(1, low_open=True)),
    # the identification's rate (identification/resampling.py): "default" (the method's:
    # "auto" for the smoother, "off" for the others), "off", "auto" or Hz
    Key("resample", RESAMPLE, "default"),
))

SIMULATION = Table((
    Key("time_step", NUMBER, None, Range(MIN_TIME_STEP, note="s")),
    Key("beta", NUMBER, 0.25, POSITIVE),
    Key("gamma", NUMBER, 0.5, POSITIVE),
))

AXLE_SENSORS = Table((
    Key("positions", NUMBERS, None, Rule(  # m along the road
        lambda x: len(x) == 2 and x[1] > x[0],
        "must be two increasing positions (m) along the road, x from the left support (the "
        "order of a vehicle's hits gives its direction)"), True),
    Key("names", STRINGS, ("A1", "A2"), Rule(lambda n: len(n) == 2 and n[0] != n[1],
                                            "must be two distinct column names")),
    Key("noise_percent", NUMBER, 2.0, AT_LEAST_0),
    Key("contact_length", NUMBER, 0.2, POSITIVE),  # m
    Key("min_speed", NUMBER, 1.0, POSITIVE),  # m/s
    Key("max_speed", NUMBER, 50.0, POSITIVE),  # m/s
    Key("max_axle_spacing", NUMBER, 12.0, POSITIVE),  # m
    Key("lane", STRING, None),  # on a deck: the lane whose vehicles the pair sees
))

TRAFFIC = Table((
    # road: one vehicle is a truck; rail: one vehicle is a whole train (traffic.py)
    Key("kind", STRING, "road", OneOf(TRAFFIC_KINDS)),
    # the directions the site carries (found vehicles are searched in these only)
    Key("directions", STRINGS, DIRECTIONS, (OneOf(DIRECTIONS), Rule(
        lambda d: 0 < len(d) == len(set(d)), "must name each direction at most once"))),
))

AXLE_DETECTION = Table((
    # absent: every gauge of [sensors] detects
    Key("sensors", STRINGS, None, Rule(lambda n: len(n) > 0 and len(set(n)) == len(n),
                                       "must name distinct record channels")),
    Key("min_speed", NUMBER, 3.0, POSITIVE),  # m/s
    Key("max_speed", NUMBER, 50.0, POSITIVE),  # m/s
))

CHECKS = Table((  # plausible weights, N (default: the traffic kind's, traffic.DEFAULT_LIMITS)
    Key("min_axle_weight", NUMBER, None, POSITIVE),
    Key("max_axle_weight", NUMBER, None, POSITIVE),
    Key("max_gross_weight", NUMBER, None, POSITIVE),
))

INFLUENCE_LINES = Table((
    # CSV: position (m), then one column per gauge (response per N); relative to the TOML file
    Key("file", STRING, None, Rule(len, "must be a file name"), True),
))

IDENTIFICATION = Table((  # the smoother's noise levels of the site (NoiseLevels)
    Key("force_noise", NUMBER, None, POSITIVE, True),  # 1/s, over the squared mean axle weight
    Key("model_error", NUMBERS, None, (Rule(len, "must be a non-empty list"), POSITIVE),
        True),  # fractions of each channel's RMS, per gauge family
))

SCENARIO = Table(
    (
        Key("bridge", TABLE, None, required=True, table=BRIDGE),
        Key("sensors", TABLE, None, required=True, table=SENSORS),
        Key("vehicle", TABLE, None, table=VEHICLE),
        Key("vehicles", TABLES, None, Rule(len, "must be a non-empty array of tables"),
            table=VEHICLE),
        Key("road", TABLE, {}, table=ROAD),
        Key("record", TABLE, {}, table=RECORD),
        Key("simulation", TABLE, {}, table=SIMULATION),
        # one pair, or (an array) one pair per lane of a deck
        Key("axle_sensors", TABLE_OR_TABLES, None, table=AXLE_SENSORS),
        Key("axle_detection", TABLE, None, table=AXLE_DETECTION),
        Key("influence_lines", TABLE, None, table=INFLUENCE_LINES),
        Key("identification", TABLE, None, table=IDENTIFICATION),
        Key("traffic", TABLE, {}, table=TRAFFIC),
        Key("checks", TABLE, {}, table=CHECKS),
        Key("lanes", TABLES, None, Rule(len, "must be a non-empty array of tables"),
            table=LANE),
    ),
    exclusive=(("vehicle", "vehicles"), ("axle_sensors", "axle_detection")),
)
"""The scenario document: one table per section (see the README for the meaning of each key)."""


# --- sections -----------------------------------------------------------------------------------


def _built(path: str, prefix: str, make, *args, **kwargs):
    """``make(*args, **kwargs)`` with the fixed prefix of its errors ("vehicle.speed ...")
    replaced by the path of the section in the document ("'vehicles[1].speed' ...")."""
    try:
        return make(*args, **kwargs)
    except ScenarioError as error:
        match = re.match(rf"{prefix}((?:\.\w+|\[\d+\])*):? ?(.*)", str(error))
        key, rest = match.groups() if match else ("", str(error))
        where = f"'{path}{key}'" if key else f"{path}:"
        raise ScenarioError(f"scenario: {where} {rest}") from None


def _bridge(values: dict, modes_given: bool = True) -> Beam | FiniteElementBeam | Deck:
    """The bridge model of the validated ``[bridge]`` values (see the module docstring); a
    :class:`~movingforce.model.deck.Deck` with ``[bridge.deck]``."""
    if values["span"] is None and values["spans"] is None:
        raise ScenarioError("scenario: missing key 'bridge.span' (or 'bridge.spans', one "
                            "length per span)")
    if values["deck"] is not None:
        return _deck(values, modes_given)
    if values["flexural_rigidity"] is None:
        raise ScenarioError("scenario: missing key 'bridge.flexural_rigidity'")
    keys = {name: values[name] for name in (
        "span", "spans", "flexural_rigidity", "mass_per_length", "modes", "damping_ratio",
        "damping_coefficient", "rayleigh_damping", "elements") if values[name] is not None}
    ratio = keys.get("damping_ratio")
    if ratio is not None and len(ratio) == 1:
        keys["damping_ratio"] = ratio[0]
    if values["supports"] is not None:
        keys["supports"] = tuple(Support(s["vertical"], s["rotational"])
                                 for s in values["supports"])
    if values["segments"] is not None:
        for i, s in enumerate(values["segments"]):
            if s["flexural_rigidity"] is None and s["mass_per_length"] is None:
                raise ScenarioError(
                    f"scenario: 'bridge.segments[{i}]' overrides nothing: give its "
                    "flexural_rigidity and/or mass_per_length")
        keys["segments"] = tuple(Segment(**s) for s in values["segments"])
    return _built("bridge", "bridge", make_bridge, **keys)


def _cached_deck(**keys) -> Deck:
    """One Deck per set of keys: its eigenproblem and flexibility are solved once however many
    scenarios (a calibration's runs and trial rigidities) share the deck."""
    try:
        hash(tuple(keys.items()))
    except TypeError:  # a value the schema left as a list: no sharing
        return Deck(**keys)
    return _shared_deck(**keys)


@functools.lru_cache(maxsize=4)  # a calibration's current and trial rigidities; a deck's
def _shared_deck(**keys) -> Deck:  # matrices and modes are tens of MB
    return Deck(**keys)


def _deck(values: dict, modes_given: bool) -> Deck:
    """The grillage deck of ``[bridge]`` with ``[bridge.deck]``."""
    for key in ("flexural_rigidity", "supports", "segments"):
        if values[key] is not None:
            raise ScenarioError(
                f"scenario: 'bridge.{key}' is for a beam; a deck ([bridge.deck]) takes "
                "girder_flexural_rigidity and its supports are every girder's ends"
                + (" and piers" if key == "supports" else ""))
    if values["elements"] is not None:
        raise ScenarioError("scenario: 'bridge.elements' is for a beam; a deck's mesh is "
                            "'bridge.deck.elements' (girder elements per span)")
    deck = values["deck"]
    spans = values["spans"] or (values["span"],)
    one = {key: deck[key][0] if len(deck[key]) == 1 else deck[key]
           for key in ("girder_flexural_rigidity", "girder_torsional_rigidity")}
    ratio = values["damping_ratio"]
    damping = {"damping_ratio": ratio[0] if ratio is not None and len(ratio) == 1 else ratio,
               "damping_coefficient": values["damping_coefficient"],
               "rayleigh_damping": values["rayleigh_damping"]}
    return _built("bridge", "bridge", _cached_deck, spans=spans, girders=deck["girders"],
                  slab_flexural_rigidity=deck["slab_flexural_rigidity"],
                  slab_torsional_rigidity=deck["slab_torsional_rigidity"],
                  mass_per_length=values["mass_per_length"],
                  modes=values["modes"] if modes_given else DECK_MODES,
                  elements=deck["elements"], **one, **damping)


#: Modes a deck keeps when ``bridge.modes`` is not given: bending, torsion and transverse
#: bending of the first longitudinal waves.
DECK_MODES = 10


def _lanes(values, deck) -> tuple[Lane, ...]:
    if values is None:
        return ()
    if deck is None:
        raise ScenarioError("scenario: [[lanes]] are for a deck: give [bridge.deck]")
    lanes = tuple(Lane(v["name"], v["centre"], v["direction"]) for v in values)
    names = [lane.name for lane in lanes]
    left, right = deck.edges
    for i, lane in enumerate(lanes):
        if names.index(lane.name) != i:
            raise ScenarioError(f"scenario: 'lanes[{i}].name' = {lane.name!r} is taken by "
                                f"lanes[{names.index(lane.name)}]")
        if not left <= lane.centre <= right:
            raise ScenarioError(
                f"scenario: 'lanes[{i}].centre' = {show(lane.centre)} m is off the deck "
                f"([{show(left)}, {show(right)}] m across)")
    return lanes


def _on_lane(v: dict, raw: dict, path: str, lanes, deck) -> tuple[dict, str | None, tuple | None]:
    """(table, lane, wheel lines) of a vehicle table: on a deck its lane's direction and the
    wheel lines (m across) from the lane centre, offset and track width."""
    keys = [k for k in ("lane", "track_width", "transverse_offset") if v[k] is not None]
    if deck is None:
        if keys:
            raise ScenarioError(f"scenario: '{path}.{keys[0]}' is for a deck: give "
                                "[bridge.deck] and its [[lanes]]")
        return v, None, None
    if not lanes:
        raise ScenarioError("scenario: a deck carries its vehicles in lanes: give [[lanes]] "
                            "(name, centre, direction)")
    names = [lane.name for lane in lanes]
    name = v["lane"]
    if name is None:
        if len(lanes) > 1:
            raise ScenarioError(f"scenario: missing key '{path}.lane' (one of "
                                f"{', '.join(repr(n) for n in names)})")
        name = names[0]
    if name not in names:
        raise ScenarioError(f"scenario: '{path}.lane' = {name!r} is not a lane (lanes: "
                            f"{', '.join(repr(n) for n in names)})")
    lane = lanes[names.index(name)]
    if "direction" in raw and raw["direction"] != lane.direction:
        raise ScenarioError(f"scenario: '{path}.direction' = {raw['direction']!r} is against "
                            f"lane {name!r}, which runs {lane.direction}")
    width = DEFAULT_TRACK_WIDTH if v["track_width"] is None else v["track_width"]
    centre = lane.centre + (v["transverse_offset"] or 0.0)
    lines = (centre - 0.5 * width, centre + 0.5 * width)
    _built(path, "vehicle", deck.wheel_lines, *lines)  # on the deck
    return {**v, "direction": lane.direction}, name, lines


def _sensors(values: dict, bridge) -> Sensors:
    positions = values["positions"]
    length = bridge.span
    where = "span" if len(bridge.supports_positions) == 2 else "bridge"
    quantity, per_sensor = values["quantity"], values["quantities"]
    for i, (x, q) in enumerate(zip(positions, per_sensor or (quantity,) * len(positions),
                                   strict=True)):
        if q in SUPPORT_QUANTITIES:
            if np.abs(bridge.supports_positions - x).min() > 1e-9 * length:
                raise ScenarioError(
                    f"scenario: 'sensors.positions[{i}]' = {show(x)} m is not a support: a "
                    f"{q} gauge reads a support (at "
                    f"{', '.join(show(p) for p in bridge.supports_positions)} m)")
        elif not 0 < x < length:
            raise ScenarioError(
                f"scenario: 'sensors.positions[{i}]' = {show(x)} m is outside the {where} "
                f"(0, {show(length)}) m"
            )
    if per_sensor is not None:
        quantity = per_sensor[0] if len(set(per_sensor)) == 1 else MIXED
    # compared with a record's header as csv_tables.column_name reads it (NFC, stripped)
    names = tuple(column_name(n) for n in values["names"] or
                  (f"S{i + 1}" for i in range(len(positions))))
    if len(set(names)) != len(names):
        raise ScenarioError("scenario: 'sensors.names' must be unique (two differ only in "
                            "their Unicode form or surrounding spaces)")
    # a deck-motion gauge on a rigid support reads zero whatever crosses: refuse it
    rigid = [p for p, s in zip(bridge.supports_positions,
                               getattr(bridge, "supports", None) or (), strict=False)
             if s.vertical == RIGID_SUPPORT]
    for i, (x, q) in enumerate(zip(positions, per_sensor or (quantity,) * len(positions),
                                   strict=True)):
        if DERIVATIVE_ORDER[q] > 0 or q == "displacement":
            on = [p for p in rigid if abs(x - p) <= 1e-9 * length]
            if on:
                raise ScenarioError(
                    f"scenario: 'sensors.positions[{i}]' = {show(x)} m is on a rigid support, "
                    f"where the {q} is always zero (moments and strains can be measured there)")
    distances = values["neutral_axis_distance"]
    strain = "strain" in (per_sensor or (quantity,))
    if strain and distances is None:
        raise ScenarioError(
            "scenario: missing key 'sensors.neutral_axis_distance' (m below the neutral axis, "
            "one value or one per gauge): strain gauges need it")
    if not strain and distances is not None:
        raise ScenarioError(
            "scenario: 'sensors.neutral_axis_distance' is for strain gauges, and no sensor "
            "measures strain")
    if distances is not None and len(distances) == 1:
        distances = distances * len(positions)
    for i, (q, d) in enumerate(zip(per_sensor or (quantity,) * len(positions),
                                   distances or (), strict=False)):
        if q == "strain" and d == 0:
            where = "" if len(set(distances)) == 1 else f"[{i}]"
            raise ScenarioError(
                f"scenario: 'sensors.neutral_axis_distance{where}' must not be 0 (a strain gauge "
                "on the neutral axis reads no bending strain)")
    return Sensors(quantity, positions, names, per_sensor, distances, values["scale"])


def _deck_sensors(values: dict, sensors: Sensors, deck) -> tuple[float, ...]:
    """The gauges' transverse positions (m across), checked against the deck."""
    across = values["transverse_positions"]
    if deck is None:
        if across is not None:
            raise ScenarioError("scenario: 'sensors.transverse_positions' is for a deck: give "
                                "[bridge.deck]")
        return ()
    if across is None:
        raise ScenarioError("scenario: missing key 'sensors.transverse_positions' (m across "
                            "the deck, one per gauge: the girder line a strain or moment gauge "
                            "is on)")
    left, right = deck.edges
    for i, y in enumerate(across):
        if not left <= y <= right:
            raise ScenarioError(f"scenario: 'sensors.transverse_positions[{i}]' = {show(y)} m is "
                                f"off the deck ([{show(left)}, {show(right)}] m across)")
    _built("sensors", "sensors", deck.sensor_rows, sensors.quantities, sensors.positions, across,
           sensors.neutral_axis_distances)
    return across


def _kinematics(v: dict) -> tuple[float, float, tuple[str, ...]]:
    """(speed, entry time, unknown kinematics) of a validated vehicle table: an absent or
    "unknown" value is unknown, held by a placeholder; an absent entry time is 0 when the
    speed is given (the default since entry times exist), unknown with the speed otherwise."""
    speed, entry = v["speed"], v["entry_time"]
    unknown = []
    if speed is None or speed == UNKNOWN:
        unknown.append("speed")
        speed = PLACEHOLDER_SPEED
    if entry == UNKNOWN or (entry is None and unknown):
        unknown.append("entry_time")
        entry = 0.0
    return speed, 0.0 if entry is None else entry, tuple(unknown)


def _vehicle(v: dict, path: str, bridge) -> VehicleSpec:
    # a right_to_left vehicle enters over the right end: its layout holds the bridge's length
    length = bridge.span if v["direction"] != DIRECTIONS[0] else None
    offsets = v["axle_offsets"]
    if offsets is not None and v["axles"] is not None and v["axles"] != len(offsets):
        raise ScenarioError(f"scenario: '{path}.axles' = {v['axles']} but "
                            f"'{path}.axle_offsets' places {len(offsets)} axles")
    if offsets is None:  # the layout is found from the record, with speed and entry time
        for key in ("speed", "entry_time", "model"):
            if v[key] is not None and v[key] != UNKNOWN:
                raise ScenarioError(
                    f"scenario: '{path}.{key}' needs '{path}.axle_offsets' (without them "
                    "the layout is found from the record with its speed and entry time)")
        offsets = tuple(PLACEHOLDER_SPACING * np.arange(v["axles"] or 1))
        layout = _built(path, "vehicle", AxleLayout, PLACEHOLDER_SPEED, offsets, 0.0,
                        v["direction"], length)
        return VehicleSpec(layout, unknown=KINEMATICS,
                           axle_count=v["axles"])
    speed, entry, unknown = _kinematics(v)
    layout = _built(path, "vehicle", AxleLayout, speed, offsets, entry,
                    v["direction"], length)
    model = None
    unsprung = {name: v[name] for name in ("axle_masses", "tyre_stiffness", "tyre_damping")}
    if v["model"] == "rigid":
        model = _built(path, "vehicle", RigidVehicle, layout, v["mass"], v["pitch_inertia"],
                       v["axle_stiffness"], v["axle_damping"], v["centre_of_mass"], **unsprung)
    elif v["model"] == "articulated":
        tractor, trailer = v["tractor"], v["trailer"]
        bodies = [VehicleBody(b["mass"], b["pitch_inertia"], b["centre_of_mass"])
                  for b in (tractor, trailer)]
        model = _built(path, "vehicle", ArticulatedVehicle, layout, *bodies, tractor["axles"],
                       v["hitch"], v["axle_stiffness"], v["axle_damping"], **unsprung)
    elif v["model"] == "forces":
        harmonics = tuple(Harmonic(h["amplitude"], h["frequency"], h["phase"])
                          for h in v["harmonics"])
        model = _built(path, "vehicle", ForcedVehicle, layout, v["axle_weights"], harmonics)
    return VehicleSpec(layout, model, v["convective_velocity"], v["roughness_rate"], unknown)


def _simulation(values: dict) -> SimulationSettings:
    settings = SimulationSettings(**values)
    if settings.gamma < 0.5 or settings.beta < 0.25 * (0.5 + settings.gamma) ** 2 - 1e-12:
        raise ScenarioError(
            "scenario: Newmark 'simulation.beta'/'gamma' must be unconditionally stable "
            "(gamma >= 1/2, beta >= (gamma + 1/2)^2 / 4)"
        )
    return settings


def _axle_sensors(values: dict, sensor_names, path: str = "axle_sensors") -> AxleSensors:
    values = {**values, "names": tuple(column_name(n) for n in values["names"])}
    clash = set(values["names"]) & (set(sensor_names) | {"time"})
    if clash:
        raise ScenarioError(f"scenario: axle sensor name {sorted(clash)[0]!r} is taken")
    if values["min_speed"] >= values["max_speed"]:
        raise ScenarioError(f"scenario: '{path}.min_speed' must be below 'max_speed'")
    return AxleSensors(**values)


def _detector_pairs(values, sensor_names, lanes) -> tuple[AxleSensors, ...]:
    """The pairs of ``[axle_sensors]`` (one table) or ``[[axle_sensors]]`` (one per lane of a
    deck, each naming its lane): distinct column names, distinct lanes."""
    if values is None:
        return ()
    tables = (values,) if isinstance(values, dict) else tuple(values)
    several = not isinstance(values, dict)
    names = [lane.name for lane in lanes]
    pairs, taken, seen = [], {}, {}
    for i, table in enumerate(tables):
        path = f"axle_sensors[{i}]" if several else "axle_sensors"
        pair = _axle_sensors(table, sensor_names, path)
        lane = pair.lane
        if lane is not None and not lanes:
            raise ScenarioError(f"scenario: '{path}.lane' is for a deck with [[lanes]]")
        if lane is not None and lane not in names:
            raise ScenarioError(f"scenario: '{path}.lane' = {lane!r} is not a lane (lanes: "
                                f"{', '.join(repr(n) for n in names)})")
        if several and lane is None and len(tables) > 1:
            raise ScenarioError(f"scenario: missing key '{path}.lane': several pairs of axle "
                                "detectors are one per lane (one pair across the whole road "
                                "is a single [axle_sensors] table)")
        if lane in seen:
            raise ScenarioError(f"scenario: '{path}.lane' = {lane!r} has a pair already "
                                f"(axle_sensors[{seen[lane]}])")
        seen[lane] = i
        for name in pair.names:
            if name in taken:
                raise ScenarioError(f"scenario: axle sensor name {name!r} of '{path}' is "
                                    f"taken by '{taken[name]}'")
            taken[name] = path
        pairs.append(pair)
    return tuple(pairs)


def _axle_detection(values: dict | None, sensor_names) -> AxleDetection | None:
    if values is None:
        return None
    names = (tuple(sensor_names) if values["sensors"] is None
             else tuple(column_name(n) for n in values["sensors"]))
    for i, name in enumerate(names):
        if name not in sensor_names:
            raise ScenarioError(
                f"scenario: 'axle_detection.sensors[{i}]' = {name!r} is not a sensor "
                f"(sensors.names: {', '.join(sensor_names)})")
    if values["min_speed"] >= values["max_speed"]:
        raise ScenarioError("scenario: 'axle_detection.min_speed' must be below 'max_speed'")
    return AxleDetection(names, values["min_speed"], values["max_speed"])


def _influence_lines(values: dict | None, sensors: Sensors):
    """The influence lines of ``[influence_lines]`` (their file read: InfluenceLines, or
    LaneInfluenceLines for a file with a ``lane`` column), or None."""
    if values is None:
        return None
    try:
        lines = read_influence_lines(values["file"], sensors.quantity)
        shared = [i for i, name in enumerate(sensors.names) if name in lines.names]
        scale = np.broadcast_to(np.asarray(sensors.scale, dtype=float), (sensors.count,))
        lines.check_scale([sensors.names[i] for i in shared], scale[shared])
        return lines
    except ScenarioError as error:
        raise ScenarioError(f"scenario: 'influence_lines.file': "
                            f"{str(error).removeprefix('influence lines: ')}") from None


def resolve_paths(data: dict, folder) -> dict:
    """A scenario dictionary with the file names it holds made relative to a folder.

    Parameters
    ----------
    data : dict
        A scenario as read from TOML (not yet validated).
    folder : str or Path
        The folder of the TOML file it was read from.

    Returns
    -------
    dict
        ``data`` (a shallow copy when changed) with ``influence_lines.file`` joined to
        ``folder`` unless absolute; anything not a file name is left for validation.
    """
    section = data.get("influence_lines")
    if isinstance(section, dict) and isinstance(section.get("file"), str) and section["file"]:
        path = Path(section["file"])
        if not path.is_absolute():
            data = {**data, "influence_lines": {**section, "file": str(Path(folder) / path)}}
    return data


def _highest_frequency(scenario: Scenario, paths) -> tuple[float, str]:
    """Highest angular frequency (rad/s) the simulation must resolve, and what it belongs to."""
    bridge = scenario.bridge
    candidates = [(bridge.angular_frequencies[-1], f"bridge mode {bridge.modes} "
                   "('bridge.flexural_rigidity', 'mass_per_length', 'modes')")]
    for path, spec in zip(paths, scenario.vehicles, strict=True):
        if isinstance(spec.model, ForcedVehicle):
            candidates.extend((2 * np.pi * h.frequency, f"'{path}.harmonics[{j}].frequency'")
                              for j, h in enumerate(spec.model.harmonics))
        elif spec.model is not None:  # a sprung vehicle: its body and wheel-hop modes
            candidates.append((2 * np.pi * np.max(spec.model.natural_frequencies()),
                               f"the vehicle '{path}' ('mass', 'pitch_inertia', "
                               "'axle_stiffness', 'axle_masses', 'tyre_stiffness')"))
    return max(candidates, key=lambda c: c[0] if np.isfinite(c[0]) else np.inf)


def _check_simulation_size(scenario: Scenario, paths) -> None:
    """Refuse, up front, a scenario whose simulation would need an absurd number of steps
    (more than MAX_STEPS: days of work; memory is not the limit, the simulation streams).

    The step is ``simulation.time_step`` or the one the simulator's rules require
    (:func:`required_time_step`).
    Hostile stiffnesses, speeds, rates or durations are so answered in one line instead of by
    an overflow or an endless run.
    """
    with np.errstate(all="ignore"):
        omega, source = _highest_frequency(scenario, paths)
        if not np.isfinite(omega):
            raise ScenarioError(f"scenario: the frequency of {source} is not a finite number")
        start = min(0.0, *(v.layout.entry_time - scenario.road.approach / v.layout.speed
                           for v in scenario.vehicles))
        length = (scenario.record.duration or scenario.crossing_end()) - start
        step, reason = scenario.simulation.time_step, "from 'simulation.time_step'"
        if step is None:
            step = min(scenario.record.sampling_interval, required_time_step(scenario))
            reason = (f"for the {omega / (2 * np.pi):.3g} Hz of {source}"
                      if step < scenario.record.sampling_interval
                      else "from 'record.sampling_rate'")
        steps = length / step
    if not steps <= MAX_STEPS:
        until = ("'record.duration'" if scenario.record.duration
                 else "until the last axle leaves the span")
        raise ScenarioError(
            f"scenario: simulating {length:.3g} s ({until}) would need about {steps:.2g} time "
            f"steps (more than {MAX_STEPS:.0e}): steps of {step:.3g} s {reason}"
        )


def required_time_step(scenario: Scenario) -> float:
    """Largest step (s) that meets the simulator's two accuracy rules.

    1. ``omega h <= PHASE_STEP`` for every frequency of the problem: the beam's modes, the
       vehicles' natural frequencies on a rigid road (bounce and pitch, and the wheel hop of
       axle masses, about ``sqrt((K + k_t) / m)``), prescribed harmonics and, on rough roads,
       the shortest road wavelength met at the vehicle's speed.
    2. The period error of the average-acceleration scheme, ``(omega h)^2 / 12`` per radian,
       accumulated while a mode rings freely (a beam mode from the first entry to the end of
       the record, or for its decay time ``3 / (zeta omega)`` if shorter; a vehicle mode from
       the start of its approach until its last axle leaves the span, what the bridge feels;
       its forces after that, off the span, are not held to the rule), stays below
       ``PHASE_DRIFT`` radians.
    """
    scenario.require_kinematics("simulate")
    end = scenario.record.duration or scenario.crossing_end()
    loaded_time = end - min(0.0, min(s.layout.entry_time for s in scenario.vehicles))
    frequencies = list(scenario.bridge.angular_frequencies)
    ringing = []  # (omega, time it rings)
    zeta = scenario.bridge.damping_ratios
    for omega, z in zip(scenario.bridge.angular_frequencies, zeta, strict=True):
        ringing.append((omega, loaded_time if z == 0 else min(loaded_time, 3 / (z * omega))))
    for spec in scenario.vehicles:
        model = spec.model
        if model is not None and not isinstance(model, ForcedVehicle):
            body = 2 * np.pi * model.natural_frequencies()
            frequencies.extend(body)
            # a many-vehicle record: each vehicle rings for its own approach and crossing
            driven_time = min(loaded_time, (scenario.bridge.span + spec.layout.length)
                              / spec.layout.speed) + scenario.road.approach / spec.layout.speed
            ringing.extend((omega, driven_time) for omega in body)
            if not scenario.road.is_smooth:  # the shortest road wave met at speed
                frequencies.append(
                    2 * np.pi * spec.layout.speed * scenario.road.max_spatial_frequency
                )
        elif isinstance(model, ForcedVehicle):
            frequencies.extend(2 * np.pi * h.frequency for h in model.harmonics)
    step = PHASE_STEP / max(frequencies)
    for omega, duration in ringing:
        step = min(step, np.sqrt(12 * PHASE_DRIFT / (omega**3 * duration)))
    return step


def default_time_step(scenario: Scenario) -> float:
    """The simulator's default step, s: the sampling interval divided into the fewest equal
    substeps no longer than :func:`required_time_step`."""
    interval = scenario.record.sampling_interval
    substeps = max(1, int(np.ceil(interval / required_time_step(scenario) - 1e-9)))
    return interval / substeps


def _traffic(traffic: dict, checks: dict) -> Traffic:
    limits = Traffic(traffic["kind"], **checks, directions=tuple(traffic["directions"]))
    if not limits.min_axle_weight < limits.max_axle_weight:
        raise ScenarioError(
            f"scenario: 'checks.min_axle_weight' ({limits.min_axle_weight:g} N) must be below "
            f"'checks.max_axle_weight' ({limits.max_axle_weight:g} N)")
    if not limits.max_axle_weight <= limits.max_gross_weight:
        raise ScenarioError(
            f"scenario: 'checks.max_gross_weight' ({limits.max_gross_weight:g} N) must be at "
            f"least 'checks.max_axle_weight' ({limits.max_axle_weight:g} N)")
    return limits


def _check_physics(scenario: Scenario, paths, bridge: dict) -> None:
    """Refuse a bridge no model can carry: a first mode slower than MIN_FIRST_FREQUENCY, a
    vehicle deflecting it more than MAX_STATIC_DEFLECTION of a span."""
    first = scenario.bridge.angular_frequencies[0] / (2 * np.pi)
    if not first >= MIN_FIRST_FREQUENCY:
        raise ScenarioError(
            f"scenario: the first bridge frequency is {first:.3g} Hz, below "
            f"{MIN_FIRST_FREQUENCY:g} Hz (no bridge sways that slowly): check "
            "'bridge.flexural_rigidity' (N m^2) and 'bridge.mass_per_length' (kg/m)")
    span = max(bridge["spans"] or (bridge["span"],))
    for path, spec in zip(paths, scenario.vehicles, strict=True):
        weights = getattr(spec.model, "static_axle_weights", None)
        if weights is not None:
            deflection = (float(np.sum(np.abs(weights))) * span**3
                          / (48 * scenario.bridge.flexural_rigidity))
            if not deflection <= MAX_STATIC_DEFLECTION * span:
                raise ScenarioError(
                    f"scenario: the weight of '{path}' would deflect a {show(span)} m span by "
                    f"{deflection:.3g} m (W L^3 / 48 EI), more than {MAX_STATIC_DEFLECTION:g} of "
                    "it: beyond the small-deflection beam model (check "
                    "'bridge.flexural_rigidity', N m^2, and the weights, N)")


def _warn_implausible(scenario: Scenario, paths) -> None:
    """Warn about an implausible speed, a vehicle outside the record's duration, axle
    detectors on the span (after every refusal, so a refused scenario says one line)."""
    # a site's axle detectors bound the plausible speeds more tightly than any road does
    fastest, bound = PLAUSIBLE_SPEED, f"{PLAUSIBLE_SPEED:g} m/s"
    if scenario.axle_sensors is not None and scenario.axle_sensors.max_speed < fastest:
        fastest = scenario.axle_sensors.max_speed
        bound = f"'axle_sensors.max_speed' = {show(fastest)} m/s"
    for path, spec in zip(paths, scenario.vehicles, strict=True):
        layout = spec.layout
        if "speed" not in spec.unknown and layout.speed > fastest:
            warnings.warn(f"scenario: '{path}.speed' = {show(layout.speed)} m/s "
                          f"({3.6 * layout.speed:.0f} km/h) is faster than "
                          f"{bound}: a speed in km/h? (m/s expected)",
                          MovingForceWarning, stacklevel=3)
        duration = scenario.record.duration
        if spec.unknown:  # placeholders, estimated later from the record
            continue
        if duration is not None and layout.entry_time > duration:
            warnings.warn(f"scenario: '{path}.entry_time' = {show(layout.entry_time)} s is "
                          f"after the end of the record ('record.duration' = {show(duration)} "
                          "s): the vehicle is not in it", MovingForceWarning, stacklevel=3)
        elif layout.exit_times(scenario.bridge.span)[-1] < 0:
            warnings.warn(f"scenario: '{path}.entry_time' = {show(layout.entry_time)} s: the "
                          "vehicle has left the bridge before the record starts (t = 0)",
                          MovingForceWarning, stacklevel=3)
    detectors = scenario.axle_sensors
    if detectors is not None:
        inside = [x for x in detectors.positions if 0 < x < scenario.bridge.span]
        if inside:
            warnings.warn(f"scenario: 'axle_sensors.positions' {show(list(detectors.positions))}"
                          f" m: {show(inside[0])} m is on the bridge (0, "
                          f"{show(scenario.bridge.span)}) m; axle detectors lie on the approach "
                          "(negative positions, the left support at 0)", MovingForceWarning,
                          stacklevel=3)


def warn_undersampled(scenario: Scenario, sampling_rate: float, what: str) -> None:
    """Warn (MovingForceWarning) when ``sampling_rate`` (Hz) is below twice the first bridge
    frequency: every mode of the model is then aliased in the record. ``what`` names where
    the rate comes from ("'record.sampling_rate'", "the record")."""
    first = scenario.bridge.angular_frequencies[0] / (2 * np.pi)
    if sampling_rate < 2 * first:
        warnings.warn(f"{what}: sampling at {sampling_rate:.4g} Hz, below twice the first "
                      f"bridge frequency ({first:.4g} Hz): every mode of the model is aliased "
                      "in the record", MovingForceWarning, stacklevel=3)


def scenario_from_dict(data: dict) -> Scenario:
    """Validate a scenario dictionary (the TOML layout) and build a :class:`Scenario`.

    Parameters
    ----------
    data : mapping
        Sections as in the scenario TOML (:data:`SCENARIO`); numbers may be numpy scalars and
        lists of numbers numpy arrays.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        One line naming the full path of the first bad key, e.g. ``'vehicles[1].speed'``.
    """
    values = validate(data, SCENARIO, "scenario")
    raw_bridge = data.get("bridge") if isinstance(data.get("bridge"), dict) else {}
    bridge = _bridge(values["bridge"], "modes" in raw_bridge)
    sensors = _sensors(values["sensors"], bridge)
    deck = bridge if isinstance(bridge, Deck) else None
    across = _deck_sensors(values["sensors"], sensors, deck)
    lanes = _lanes(values["lanes"], deck)
    if values["vehicle"] is not None:
        paths, tables = ["vehicle"], [values["vehicle"]]
    elif values["vehicles"] is not None:
        tables = values["vehicles"]
        paths = [f"vehicles[{i}]" for i in range(len(tables))]
    else:  # a weigh-in-motion site: the traffic is measured, by detectors or the gauges
        paths, tables = [], []
        if values["axle_sensors"] is None and values["axle_detection"] is None:
            # nothing on the road and nothing said: every gauge finds the vehicles
            values = {**values, "axle_detection": validate({}, AXLE_DETECTION,
                                                           "axle_detection")}
    raws = ([data["vehicle"]] if values["vehicle"] is not None
            else list(data.get("vehicles") or ()))
    vehicles = []
    for v, raw, path in zip(tables, raws, paths, strict=True):
        v, lane, lines = _on_lane(v, raw, path, lanes, deck)
        vehicles.append(replace(_vehicle(v, path, bridge), lane=lane, wheel_lines=lines))
    vehicles = tuple(vehicles)
    if deck is not None:  # one vehicle: its own 1-D view of the deck; else the lanes' deck
        bridge = deck.with_lanes(across, lanes)
        if len(vehicles) == 1:
            bridge = vehicle_path(bridge, vehicles[0])
    scenario = Scenario(
        bridge=bridge,
        sensors=sensors,
        vehicles=vehicles,
        static_correction=values["bridge"]["static_correction"],
        road=_built("road", "road", Road, **values["road"]),
        record=RecordSettings(**values["record"]),
        simulation=_simulation(values["simulation"]),
        detector_pairs=_detector_pairs(values["axle_sensors"], sensors.names, lanes),
        influence_lines=_influence_lines(values["influence_lines"], sensors),
        traffic=_traffic(values["traffic"], values["checks"]),
        axle_detection=_axle_detection(values["axle_detection"], sensors.names),
        noise_levels=(None if values["identification"] is None else NoiseLevels(
            float(values["identification"]["force_noise"]),
            tuple(float(f) for f in values["identification"]["model_error"]))),
    )
    _check_physics(scenario, paths, values["bridge"])
    if vehicles and not scenario.unknown_kinematics:  # no simulation without them
        _check_simulation_size(scenario, paths)
    _warn_implausible(scenario, paths)
    return scenario
