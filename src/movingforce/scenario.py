"""The scenario: bridge, sensors, vehicles, road, record and simulation settings.

:func:`scenario_from_dict` validates a plain dictionary (as read from TOML) once, at the boundary:
unknown keys, wrong types and out-of-range values raise :class:`ScenarioError` with a message that
names the key. Everything downstream can trust a :class:`Scenario`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .bridge import DERIVATIVE_ORDER, RESPONSE_QUANTITIES, Beam
from .errors import ScenarioError
from .road import Road
from .vehicles import AxleLayout, ForcedVehicle, Harmonic, RigidVehicle

VEHICLE_MODELS = ("rigid", "forces")


MIXED = "mixed"


@dataclass(frozen=True)
class Sensors:
    """Sensor layout: measured quantities, positions (m from the left support), column names.

    ``quantity`` is the one quantity of every sensor, or ``"mixed"`` when ``quantities`` (one
    per sensor) differ.
    """

    quantity: str
    positions: tuple[float, ...]
    names: tuple[str, ...]
    per_sensor: tuple[str, ...] | None = None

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
        return bridge.sensor_matrices(self.quantities, self.positions)


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle of a scenario: its axle layout and, for simulation, its model."""

    layout: AxleLayout
    model: RigidVehicle | ForcedVehicle | None = None
    convective_velocity: bool = False
    roughness_rate: bool = False


@dataclass(frozen=True)
class RecordSettings:
    """Sampling and measurement noise of a simulated record."""

    sampling_rate: float = 1000.0  # Hz
    noise_percent: float = 0.0  # eq. 23, percent of each sample
    rms_noise_percent: float = 0.0  # additive, percent of each channel's RMS
    seed: int = 0
    duration: float | None = None  # s; default: until the last axle leaves the span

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

    positions : (m) along the road, the left support at 0 (on the approach they are < 0).
    names : record columns carrying their signals.
    noise_percent : simulated additive noise, percent of the pulse peak (simulation only).
    contact_length : tyre contact length (m) that sets the simulated pulse width.
    min_speed, max_speed : plausible speeds (m/s); others are reported, not used.
    max_axle_spacing : longest spacing (m) between axles of one vehicle.
    """

    positions: tuple[float, float]
    names: tuple[str, str] = ("A1", "A2")
    noise_percent: float = 2.0
    contact_length: float = 0.2
    min_speed: float = 1.0
    max_speed: float = 50.0
    max_axle_spacing: float = 12.0

    @property
    def spacing(self) -> float:
        """Distance from the first to the second detector, m."""
        return self.positions[1] - self.positions[0]


@dataclass(frozen=True)
class Scenario:
    """Everything needed to simulate a crossing or interpret a record of it."""

    bridge: Beam
    sensors: Sensors
    vehicles: tuple[VehicleSpec, ...]
    road: Road = field(default_factory=Road)
    record: RecordSettings = field(default_factory=RecordSettings)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    axle_sensors: AxleSensors | None = None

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

    def crossing_end(self) -> float:
        """Record time at which the last axle leaves the span, s."""
        return max(v.layout.exit_times(self.bridge.span)[-1] for v in self.vehicles)

    def with_changes(self, **changes: Any) -> Scenario:
        """A copy with top-level fields replaced (``bridge=...``, ``record=...``)."""
        return replace(self, **changes)


# --- validation helpers -------------------------------------------------------------------------


def _check_keys(table: Any, section: str, allowed: set[str], required: set[str] = frozenset()):
    if not isinstance(table, dict):
        raise ScenarioError(f"scenario: [{section}] must be a table")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ScenarioError(
            f"scenario: unknown key '{section}.{unknown[0]}' "
            f"(allowed: {', '.join(sorted(allowed))})"
        )
    missing = sorted(required - set(table))
    if missing:
        raise ScenarioError(f"scenario: missing key '{section}.{missing[0]}'")


def _number(table: dict, section: str, key: str, default=None, *, positive=False):
    if key not in table:
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ScenarioError(f"scenario: '{section}.{key}' must be a number, got {value!r}")
    if positive and value <= 0:
        raise ScenarioError(f"scenario: '{section}.{key}' must be positive, got {value!r}")
    return float(value)


def _integer(table: dict, section: str, key: str, default=None):
    if key not in table:
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"scenario: '{section}.{key}' must be an integer, got {value!r}")
    return value


def _numbers(table: dict, section: str, key: str, default=None):
    """A number or a list of numbers, returned as a tuple of floats."""
    if key not in table:
        return default
    value = table[key]
    items = value if isinstance(value, list) else [value]
    if not items or any(
        isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) for v in items
    ):
        raise ScenarioError(
            f"scenario: '{section}.{key}' must be a number or a list of numbers, got {value!r}"
        )
    return tuple(float(v) for v in items)


def _boolean(table: dict, section: str, key: str, default=False):
    if key not in table:
        return default
    if not isinstance(table[key], bool):
        raise ScenarioError(f"scenario: '{section}.{key}' must be true or false")
    return table[key]


def _string(table: dict, section: str, key: str, default=None, choices=None):
    if key not in table:
        return default
    value = table[key]
    if not isinstance(value, str):
        raise ScenarioError(f"scenario: '{section}.{key}' must be a string, got {value!r}")
    if choices is not None and value not in choices:
        raise ScenarioError(
            f"scenario: '{section}.{key}' must be one of {', '.join(choices)}, got {value!r}"
        )
    return value


# --- sections -----------------------------------------------------------------------------------


def _bridge(table: dict) -> Beam:
    _check_keys(
        table,
        "bridge",
        {"span", "flexural_rigidity", "mass_per_length", "damping_ratio",
         "damping_coefficient", "modes"},
        {"span", "flexural_rigidity", "mass_per_length"},
    )
    modes = _integer(table, "bridge", "modes", 3)
    return Beam(
        span=_number(table, "bridge", "span"),
        flexural_rigidity=_number(table, "bridge", "flexural_rigidity"),
        mass_per_length=_number(table, "bridge", "mass_per_length"),
        modes=modes,
        damping_ratio=_number(table, "bridge", "damping_ratio"),
        damping_coefficient=_number(table, "bridge", "damping_coefficient"),
    )


def _sensors(table: dict, span: float) -> Sensors:
    _check_keys(table, "sensors", {"quantity", "quantities", "positions", "names"},
                {"positions"})
    if "quantity" in table and "quantities" in table:
        raise ScenarioError("scenario: give 'sensors.quantity' or 'sensors.quantities', not both")
    quantity = _string(table, "sensors", "quantity", "bending_moment", RESPONSE_QUANTITIES)
    positions = _numbers(table, "sensors", "positions")
    per_sensor = None
    if "quantities" in table:
        per_sensor = table["quantities"]
        if not isinstance(per_sensor, list) or len(per_sensor) != len(positions) or any(
                q not in RESPONSE_QUANTITIES for q in per_sensor):
            raise ScenarioError(
                "scenario: 'sensors.quantities' must list one of "
                f"{', '.join(RESPONSE_QUANTITIES)} per position ({len(positions)})")
        per_sensor = tuple(per_sensor)
        quantity = per_sensor[0] if len(set(per_sensor)) == 1 else MIXED
    for x in positions:
        if not 0 < x < span:
            raise ScenarioError(
                f"scenario: sensor position {x} m in 'sensors.positions' is outside the span "
                f"(0, {span}) m"
            )
    if len(set(positions)) != len(positions):
        raise ScenarioError("scenario: 'sensors.positions' has repeated positions")
    names = table.get("names", [f"S{i + 1}" for i in range(len(positions))])
    if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names):
        raise ScenarioError("scenario: 'sensors.names' must be a list of non-empty strings")
    if len(names) != len(positions):
        raise ScenarioError(
            f"scenario: 'sensors.names' has {len(names)} names for {len(positions)} positions"
        )
    if len(set(names)) != len(names) or "time" in names:
        raise ScenarioError("scenario: 'sensors.names' must be unique and not 'time'")
    return Sensors(quantity, positions, tuple(names), per_sensor)


VEHICLE_KEYS = {
    "speed", "axle_offsets", "entry_time", "model", "mass", "pitch_inertia", "axle_stiffness",
    "axle_damping", "centre_of_mass", "convective_velocity", "roughness_rate", "axle_weights",
    "harmonics",
}


def _vehicle(table: dict, section: str) -> VehicleSpec:
    _check_keys(table, section, VEHICLE_KEYS, {"speed", "axle_offsets"})
    layout = AxleLayout(
        speed=_number(table, section, "speed"),
        axle_offsets=_numbers(table, section, "axle_offsets"),
        entry_time=_number(table, section, "entry_time", 0.0),
    )
    model_name = _string(table, section, "model", None, VEHICLE_MODELS)
    rigid_keys = {"mass", "pitch_inertia", "axle_stiffness", "axle_damping", "centre_of_mass"}
    forced_keys = {"axle_weights", "harmonics"}
    model = None
    if model_name == "rigid":
        stray = sorted(forced_keys & set(table))
        if stray:
            raise ScenarioError(f"scenario: '{section}.{stray[0]}' is for model = \"forces\"")
        for key in ("mass", "pitch_inertia", "axle_stiffness", "axle_damping"):
            if key not in table:
                raise ScenarioError(f"scenario: missing key '{section}.{key}' (model = \"rigid\")")
        model = RigidVehicle(
            layout=layout,
            mass=_number(table, section, "mass"),
            pitch_inertia=_number(table, section, "pitch_inertia"),
            axle_stiffness=_numbers(table, section, "axle_stiffness"),
            axle_damping=_numbers(table, section, "axle_damping"),
            centre_of_mass=_number(table, section, "centre_of_mass"),
        )
    elif model_name == "forces":
        stray = sorted(rigid_keys & set(table))
        if stray:
            raise ScenarioError(f"scenario: '{section}.{stray[0]}' is for model = \"rigid\"")
        if "axle_weights" not in table:
            raise ScenarioError(
                f"scenario: missing key '{section}.axle_weights' (model = \"forces\")"
            )
        harmonics = table.get("harmonics", [])
        if not isinstance(harmonics, list):
            raise ScenarioError(f"scenario: '{section}.harmonics' must be an array of tables")
        terms = []
        for h in harmonics:
            sub = f"{section}.harmonics"
            _check_keys(h, sub, {"amplitude", "frequency", "phase"}, {"amplitude", "frequency"})
            terms.append(
                Harmonic(
                    amplitude=_numbers(h, sub, "amplitude"),
                    frequency=_number(h, sub, "frequency"),
                    phase=_numbers(h, sub, "phase", (0.0,)),
                )
            )
        model = ForcedVehicle(layout, _numbers(table, section, "axle_weights"), tuple(terms))
    else:
        stray = sorted((rigid_keys | forced_keys) & set(table))
        if stray:
            raise ScenarioError(
                f"scenario: '{section}.{stray[0]}' needs '{section}.model' (rigid or forces)"
            )
    return VehicleSpec(
        layout=layout,
        model=model,
        convective_velocity=_boolean(table, section, "convective_velocity"),
        roughness_rate=_boolean(table, section, "roughness_rate"),
    )


def _road(table: dict) -> Road:
    _check_keys(
        table, "road",
        {"profile", "seed", "approach_length", "min_spatial_frequency", "max_spatial_frequency"},
    )
    return Road(
        profile=_string(table, "road", "profile", "smooth"),
        seed=_integer(table, "road", "seed", 0),
        approach_length=_number(table, "road", "approach_length"),
        min_spatial_frequency=_number(table, "road", "min_spatial_frequency", 0.01, positive=True),
        max_spatial_frequency=_number(table, "road", "max_spatial_frequency", 3.0, positive=True),
    )


def _record(table: dict) -> RecordSettings:
    _check_keys(
        table, "record",
        {"sampling_rate", "noise_percent", "rms_noise_percent", "seed", "duration"},
    )
    settings = RecordSettings(
        sampling_rate=_number(table, "record", "sampling_rate", 1000.0, positive=True),
        noise_percent=_number(table, "record", "noise_percent", 0.0),
        rms_noise_percent=_number(table, "record", "rms_noise_percent", 0.0),
        seed=_integer(table, "record", "seed", 0),
        duration=_number(table, "record", "duration", None, positive=True),
    )
    if settings.noise_percent < 0 or settings.rms_noise_percent < 0:
        raise ScenarioError("scenario: 'record.noise_percent' and 'rms_noise_percent' must be >= 0")
    return settings


def _simulation(table: dict) -> SimulationSettings:
    _check_keys(table, "simulation", {"time_step", "beta", "gamma"})
    settings = SimulationSettings(
        time_step=_number(table, "simulation", "time_step", None, positive=True),
        beta=_number(table, "simulation", "beta", 0.25, positive=True),
        gamma=_number(table, "simulation", "gamma", 0.5, positive=True),
    )
    if settings.gamma < 0.5 or settings.beta < 0.25 * (0.5 + settings.gamma) ** 2 - 1e-12:
        raise ScenarioError(
            "scenario: Newmark 'simulation.beta'/'gamma' must be unconditionally stable "
            "(gamma >= 1/2, beta >= (gamma + 1/2)^2 / 4)"
        )
    return settings


def _axle_sensors(table: dict, sensor_names) -> AxleSensors:
    section = "axle_sensors"
    _check_keys(table, section, {"positions", "names", "noise_percent", "contact_length",
                                 "min_speed", "max_speed", "max_axle_spacing"}, {"positions"})
    positions = _numbers(table, section, "positions")
    if len(positions) != 2 or positions[1] <= positions[0]:
        raise ScenarioError(
            "scenario: 'axle_sensors.positions' must be two increasing positions (m) along the "
            "road, in the direction of travel")
    names = table.get("names", ["A1", "A2"])
    if (not isinstance(names, list) or len(names) != 2 or len(set(names)) != 2
            or not all(isinstance(n, str) and n for n in names)):
        raise ScenarioError("scenario: 'axle_sensors.names' must be two distinct column names")
    clash = set(names) & (set(sensor_names) | {"time"})
    if clash:
        raise ScenarioError(f"scenario: axle sensor name {sorted(clash)[0]!r} is taken")
    values = {key: _number(table, section, key, default, positive=True)
              for key, default in (("contact_length", 0.2), ("min_speed", 1.0),
                                   ("max_speed", 50.0), ("max_axle_spacing", 12.0))}
    noise = _number(table, section, "noise_percent", 2.0)
    if noise < 0:
        raise ScenarioError("scenario: 'axle_sensors.noise_percent' must be >= 0")
    if values["min_speed"] >= values["max_speed"]:
        raise ScenarioError("scenario: 'axle_sensors.min_speed' must be below 'max_speed'")
    return AxleSensors(tuple(positions), tuple(names), noise, **values)


def scenario_from_dict(data: dict) -> Scenario:
    """Validate a scenario dictionary (the TOML layout) and build a :class:`Scenario`."""
    _check_keys(
        data, "scenario",
        {"bridge", "sensors", "vehicle", "vehicles", "road", "record", "simulation",
         "axle_sensors"},
        {"bridge", "sensors"},
    )
    bridge = _bridge(data["bridge"])
    sensors = _sensors(data["sensors"], bridge.span)
    if ("vehicle" in data) == ("vehicles" in data):
        raise ScenarioError("scenario: give exactly one of [vehicle] or [[vehicles]]")
    if "vehicle" in data:
        vehicles = (_vehicle(data["vehicle"], "vehicle"),)
    else:
        if not isinstance(data["vehicles"], list) or not data["vehicles"]:
            raise ScenarioError("scenario: [[vehicles]] must be a non-empty array of tables")
        vehicles = tuple(
            _vehicle(v, f"vehicles[{i}]") for i, v in enumerate(data["vehicles"])
        )
    return Scenario(
        bridge=bridge,
        sensors=sensors,
        vehicles=vehicles,
        road=_road(data.get("road", {})),
        record=_record(data.get("record", {})),
        simulation=_simulation(data.get("simulation", {})),
        axle_sensors=(_axle_sensors(data["axle_sensors"], sensors.names)
                      if "axle_sensors" in data else None),
    )
