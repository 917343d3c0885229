"""Ready examples: complete, runnable inputs of each workflow written into a folder.

``movingforce example NAME -o DIR`` (and :func:`write_example`) writes the files a workflow
needs - site or scenario TOML, records, calibration runs, a reference table - and a
``README.txt`` whose lines starting with ``movingforce`` are the exact commands that use them
(run in DIR). Records are made at write time by the package's own simulator with fixed seeds,
so the folder is the same on every machine; each is small enough to write in a few seconds.

The records come from a bridge that is not the site file's (more modes, other damping; for
``calibration`` a stiffness 8 % below the nominal one): the examples do not weigh with the
model that made the data.

Examples
--------
``site``
    A weigh-in-motion site (Table 1's 27.4 m bridge, seven moment gauges, two axle detectors
    9 and 6 m before the left support) and a one-minute record of twelve two- and three-axle
    trucks of both directions; the trucks' static weights as a reference table for
    ``accuracy``; the traffic scenario the record was simulated from.
``traffic``
    The same bridge without axle detectors, its moment gauges without sharp axle signatures:
    vehicles found by the matched filter of the site's nominal ``[vehicle]`` (speed and
    axles) and their speeds and entry times refined from the response
    (``--refine-kinematics``); ten trucks of one axle layout at 19.4-20.6 m/s. (A bridge
    with reaction or shear gauges finds any vehicle without a nominal one: ``bridge-only``.)
``bridge-only``
    Nothing on the road: a 25 m bridge with load cells under both bearings, two shear gauges
    and a moment gauge, no axle detectors and no nominal vehicle; a record of four trucks of
    2-4 axles in both directions. ``process`` finds each one (direction, speed, axle count,
    spacings) from the bridge alone and weighs it; ``report`` makes the traffic page.
``deck``
    A 25 m five-girder slab-on-girder deck with two lanes, strain gauges on three girders,
    a pair of axle detectors per lane, and two trucks crossing each other at mid-span (a
    record with the detectors' channels, the trucks' static weights and lanes as a reference
    table); ``process`` finds each truck from its lane's detectors and weighs both jointly in
    their lanes, ``identify`` weighs them from their given lanes and kinematics.
``calibration``
    A nominal strain-gauge site and three crossings of one pre-weighed truck (both
    directions, with the free vibration after it) over a bridge 8 % softer than nominal; the
    calibration TOML naming them.
``table1``, ``articulated``
    The built-in scenarios (:mod:`movingforce.scenario_files`) with the simulate - identify -
    compare commands.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from ..errors import MovingForceError
from ..formats.files import write_rows
from ..formats.outputs import write_text
from ..scenario_files import EXAMPLES, example_text, load_scenario

#: Examples written as a folder of inputs (the scenario examples are folders too).
FOLDER_EXAMPLES = ("site", "traffic", "bridge-only", "calibration", "deck")
ALL_EXAMPLES = (*FOLDER_EXAMPLES, *EXAMPLES)

REFERENCE_COLUMNS = ("vehicle", "direction", "speed", "axles", "axle_spacings",
                     "axle_weights", "gross_weight")

_BRIDGE = """\
[bridge]
span = 27.4                     # m
flexural_rigidity = 2.6581e10   # EI, N m^2
mass_per_length = 6067.0        # kg/m
damping_ratio = {damping}
modes = {modes}
"""

_GAUGES = """\
[sensors]
quantity = "bending_moment"     # N m
positions = [3.425, 6.85, 10.275, 13.7, 17.125, 20.55, 23.975]   # m from the left support
"""

_DETECTORS = """\
[axle_sensors]
positions = [-9.0, -6.0]        # m along the road (left support at 0): both on the left
names = ["A1", "A2"]            # record columns of their signals
max_speed = 35.0                # m/s: faster hits are reported, not used
"""

#: (speed m/s, axle offsets m, mass kg, direction) of the site example's trucks, 5 s apart
SITE_TRUCKS = [
    (20.0, [0.0, 3.35, 4.65], 22000.0, "left_to_right"),
    (16.0, [0.0, 3.8, 5.1], 24000.0, "right_to_left"),
    (24.0, [0.0, 5.5], 11000.0, "left_to_right"),
    (18.0, [0.0, 4.2, 5.5], 27000.0, "left_to_right"),
    (22.0, [0.0, 3.35, 4.65], 18000.0, "right_to_left"),
    (15.0, [0.0, 3.35, 4.65], 21000.0, "left_to_right"),
    (25.0, [0.0, 4.0], 12000.0, "right_to_left"),
    (19.0, [0.0, 4.5, 5.8], 30000.0, "left_to_right"),
    (21.0, [0.0, 3.6, 4.9], 19000.0, "left_to_right"),
    (17.0, [0.0, 3.8, 5.1], 25000.0, "right_to_left"),
    (23.0, [0.0, 4.0, 5.3], 15000.0, "left_to_right"),
    (20.0, [0.0, 3.35, 4.65], 26000.0, "right_to_left"),
]
SITE_GAP = 5.0  # s between entries: each truck alone on the span, the bridge settled between

#: (speed m/s, mass kg) of the traffic example's trucks, one layout, 6 s apart
TRAFFIC_AXLES = [0.0, 4.0]
TRAFFIC_TRUCKS = [(20.0, 14000.0), (19.4, 18000.0), (20.6, 12000.0), (20.3, 16000.0),
                  (19.6, 20000.0), (20.5, 15000.0), (19.5, 11000.0), (20.2, 17000.0),
                  (19.8, 19000.0), (20.4, 13000.0)]
#: --refine-kinematics searches 5% around the nominal speed: the trucks are within 3% of it
TRAFFIC_GAP = 6.0


def _truck(speed, offsets, mass, entry, direction="left_to_right") -> str:
    """A [[vehicles]] table: a rigid two-mass body on axle springs (the simulator's truck)."""
    return textwrap.dedent(f"""\
        [[vehicles]]
        speed = {speed}
        axle_offsets = {list(offsets)}
        entry_time = {entry:g}
        direction = "{direction}"
        model = "rigid"
        mass = {mass}
        pitch_inertia = {2.0 * mass}
        axle_stiffness = 3e5
        axle_damping = 3e3
        """)


def _record(rate, duration, noise=1.0, seed=7) -> str:
    return (f"[record]\nsampling_rate = {rate}          # Hz\nduration = {duration:g}"
            f"               # s\nnoise_percent = {noise}          # eq. 23\nseed = {seed}\n")


def _reference_rows(scenario, static_axle_weights) -> list[dict]:
    """The reference table of a simulated record: each vehicle's static weights, speed and
    spacings, in the order of its entry (as ``process`` numbers them)."""
    rows, start = [], 0
    for spec in scenario.vehicles:
        layout = spec.layout
        weights = np.asarray(static_axle_weights[start:start + layout.axles], dtype=float)
        start += layout.axles
        rows.append({"entry": layout.entry_time, "direction": layout.direction,
                     **({"lane": spec.lane} if getattr(spec, "lane", None) else {}),
                     "speed": layout.speed, "axles": layout.axles,
                     "axle_spacings": [round(float(s), 4) for s in np.diff(layout.axle_offsets)],
                     "axle_weights": [round(float(w), 1) for w in weights],
                     "gross_weight": round(float(weights.sum()), 1)})
    rows.sort(key=lambda row: row.pop("entry"))
    for number, row in enumerate(rows, start=1):
        row["vehicle"] = number
    return rows


def _simulate(folder: Path, scenario_name: str, record_name: str):
    """Simulate ``folder/scenario_name`` into ``folder/record_name``; (scenario, written)."""
    from ..simulate import write_simulation

    scenario = load_scenario(folder / scenario_name)
    return scenario, write_simulation(scenario, folder / record_name, progress=False)


def _write_site_record(folder: Path, site: str, traffic: str) -> None:
    """A site example's files: ``site.toml``, ``traffic.toml``, the record simulated from the
    traffic (``record.csv``) and the vehicles' static weights (``reference.csv``)."""
    write_text(folder / "site.toml", site)
    write_text(folder / "traffic.toml", traffic)
    scenario, written = _simulate(folder, "traffic.toml", "record.csv")
    write_rows(folder / "reference.csv", _reference_rows(scenario, written.static_axle_weights),
               REFERENCE_COLUMNS)


def _recording_model(*instruments: str, duration: float) -> str:
    """The scenario sections an example's record is simulated from: the bridge with 6 modes
    and 2.5% damping (its site models fewer and 2%: no inverse crime), the ``instruments``,
    500 Hz for ``duration`` s, a smooth road."""
    return "\n".join([_BRIDGE.format(damping=0.025, modes=6), *instruments,
                      _record(500.0, duration), '[road]\nprofile = "smooth"\n'])


def _site(folder: Path) -> dict[str, str]:
    site = "# A weigh-in-motion site: the bridge, its gauges and two axle detectors.\n\n" + \
        "\n".join([_BRIDGE.format(damping=0.02, modes=3), _GAUGES, _DETECTORS])
    entries = [1.0 + SITE_GAP * i for i in range(len(SITE_TRUCKS))]
    traffic = ("# The traffic the example record was simulated from: the bridge as it 'is'\n"
               "# (6 modes, 2.5% damping; the site file models it with 3 and 2%), the\n"
               "# gauges, the detectors and twelve trucks of both directions.\n\n"
               + _recording_model(_GAUGES, _DETECTORS, duration=entries[-1] + 4.0)
               + "\n" + "\n".join(_truck(c, o, m, t, d) for (c, o, m, d), t in
                                  zip(SITE_TRUCKS, entries, strict=True)))
    _write_site_record(folder, site, traffic)
    return {
        "what": "A weigh-in-motion site with axle detectors and a one-minute record of twelve "
                "trucks (both directions). process finds and weighs every truck; accuracy "
                "classes the weights against the trucks' static weights (COST 323).",
        "files": "site.toml (bridge, gauges, detectors), record.csv (500 Hz, gauges S1-S7 in "
                 "N m, detectors A1, A2), reference.csv (static weights, N), traffic.toml "
                 "(the trucks the record was simulated from)",
        "commands": [
            "movingforce process site.toml record.csv -o vehicles.csv --json vehicles.json",
            "movingforce accuracy vehicles.csv reference.csv --json accuracy.json",
            "movingforce simulate traffic.toml -o remade.csv    # the record again (same seed)",
        ],
    }


def _traffic(folder: Path) -> dict[str, str]:
    nominal = _truck(20.0, TRAFFIC_AXLES, 14000.0, 0.0).replace("[[vehicles]]", "[vehicle]")
    nominal = "\n".join(line for line in nominal.splitlines()
                        if not line.startswith(("entry_time", "model", "mass", "pitch",
                                                "axle_stiffness", "axle_damping")))
    site = ("# A site without axle detectors whose moment gauges have no sharp axle\n"
            "# signatures: vehicles are found by a matched filter with a nominal vehicle (its\n"
            "# speed and axles), so the site names one; --refine-kinematics then estimates\n"
            "# each vehicle's speed, entry time and spacings from the response. Vehicles of\n"
            "# another axle layout are not found so; reaction or shear gauges with\n"
            "# [axle_detection] find any vehicle (example bridge-only).\n\n"
            + "\n".join([_BRIDGE.format(damping=0.02, modes=3), _GAUGES, nominal + "\n"]))
    entries = [1.0 + TRAFFIC_GAP * i for i in range(len(TRAFFIC_TRUCKS))]
    traffic = ("# The traffic the example record was simulated from (6 modes, 2.5% damping;\n"
               "# the site models 3 and 2%): ten two-axle trucks at 19.4-20.6 m/s.\n\n"
               + _recording_model(_GAUGES, duration=entries[-1] + 4.0)
               + "\n" + "\n".join(_truck(c, TRAFFIC_AXLES, m, t) for (c, m), t in
                                  zip(TRAFFIC_TRUCKS, entries, strict=True)))
    _write_site_record(folder, site, traffic)
    return {
        "what": "A site without axle detectors and a record of ten trucks of one layout at "
                "19.4-20.6 m/s: process finds them by the matched filter of the site's nominal "
                "[vehicle] and refines each one's speed and entry time from the response.",
        "files": "site.toml (bridge, gauges, nominal [vehicle]), record.csv (500 Hz), "
                 "reference.csv (static weights, N), traffic.toml (the simulated trucks)",
        "commands": [
            "movingforce process site.toml record.csv -o vehicles.csv --refine-kinematics",
            "movingforce accuracy vehicles.csv reference.csv --json accuracy.json",
        ],
    }


#: (speed m/s, direction) of the calibration example's runs of one truck
CALIBRATION_RUNS = [(15.0, "left_to_right"), (20.0, "right_to_left"), (17.5, "left_to_right")]
CALIBRATION_EI = 0.92  # the example bridge's stiffness, a share of the nominal one


def _calibration(folder: Path) -> dict[str, str]:
    strain = ('[sensors]\nquantity = "strain"\npositions = [5.0, 10.0, 15.0]   # m\n'
              "neutral_axis_distance = 0.5     # m, gauge to neutral axis\n")
    bridge = ("[bridge]\nspan = 20.0                      # m\nflexural_rigidity = {ei:.6g}"
              "     # N m^2\nmass_per_length = 6000.0         # kg/m\n"
              "damping_ratio = {damping}\nmodes = {modes}\n")
    write_text(folder / "site.toml", "# The nominal site: the bridge as designed, its strain "
               "gauges.\n\n" + bridge.format(ei=2.0e10, damping=0.02, modes=3) + "\n" + strain)
    truth = bridge.format(ei=CALIBRATION_EI * 2.0e10, damping=0.015, modes=5) + "\n" + strain
    lines = ["# Calibration of the site on three crossings of one pre-weighed truck.",
             "[calibration]", 'site = "site.toml"', ""]
    for i, (speed, direction) in enumerate(CALIBRATION_RUNS, start=1):
        vehicle = _truck(speed, [0.0, 4.0], 15000.0, 0.0, direction).replace(
            "[[vehicles]]", "[vehicle]")
        layout = "\n".join(line for line in vehicle.splitlines()
                           if line.startswith(("[vehicle]", "speed", "axle_offsets",
                                               "entry_time", "direction")))
        write_text(folder / f"run{i}.toml", f"# Calibration run {i}: the truck's layout "
                   "and kinematics.\n" + layout + "\n")
        duration = (20.0 + 4.0) / speed + 2.0  # the crossing and 2 s of free vibration
        simulation = (f"# How run{i}.csv was simulated: the bridge as it 'is' (EI "
                      f"{CALIBRATION_EI:g} of nominal, 5 modes, 1.5% damping).\n\n"
                      + truth + "\n" + vehicle + "\n" + _record(200.0, duration, 0.5, i))
        write_text(folder / f"run{i}_simulated.toml", simulation)
        _, written = _simulate(folder, f"run{i}_simulated.toml", f"run{i}.csv")
        weights = [round(float(w), 1) for w in written.static_axle_weights]
        lines += ["[[calibration.runs]]", f'scenario = "run{i}.toml"', f'record = "run{i}.csv"',
                  f"axle_weights = {weights}   # N, the truck's static axle weights", ""]
    write_text(folder / "calibration.toml", "\n".join(lines))
    return {
        "what": "Calibration of a strain-gauge site on three crossings of one pre-weighed "
                f"truck over a bridge {100 * (1 - CALIBRATION_EI):.0f}% softer than its "
                "nominal model; the calibrated site then weighs a run.",
        "files": "site.toml (nominal), calibration.toml (the runs and the truck's weights), "
                 "run1-3.toml (each run's layout), run1-3.csv (200 Hz records), "
                 "run1-3_simulated.toml (how each record was simulated)",
        "commands": [
            "movingforce calibrate calibration.toml -o calibrated.toml --json fit.json "
            "--report calibration.html",
            "movingforce identify run1.toml run1.csv --site calibrated.toml -o forces.csv "
            "--json summary.json",
        ],
    }


def _scenario(folder: Path, name: str) -> dict[str, str]:
    write_text(folder / "scenario.toml", example_text(name))
    return {
        "what": f"The built-in {name} scenario: simulate a crossing, identify its axle forces "
                "and score them against the simulated ones.",
        "files": "scenario.toml",
        "commands": [
            "movingforce simulate scenario.toml -o record.csv --forces truth.csv",
            "movingforce identify scenario.toml record.csv -o forces.csv --json summary.json",
            "movingforce compare forces.csv truth.csv --json scores.json",
        ],
    }


#: (direction, speed m/s, axle offsets m, mass kg, entry s) of the bridge-only example
BRIDGE_ONLY_TRUCKS = [
    ("left_to_right", 21.0, [0.0, 4.2], 14000.0, 1.0),
    ("right_to_left", 18.0, [0.0, 3.6, 4.9], 24000.0, 4.5),
    ("left_to_right", 24.0, [0.0, 3.3, 9.3, 10.6], 30000.0, 9.0),
    ("right_to_left", 20.0, [0.0, 4.5], 16000.0, 13.5),
]
_SUPPORT_GAUGES = """\
[sensors]                       # load cells under both bearings, shears near the ends
quantities = ["reaction", "shear_force", "bending_moment", "shear_force", "reaction"]
positions = [0.0, 2.5, 12.5, 22.5, 25.0]     # m from the left support
names = ["RL", "V1", "M", "V2", "RR"]
"""


def _bridge_only(folder: Path) -> dict[str, str]:
    bridge = ("[bridge]\nspan = 25.0                     # m\n"
              "flexural_rigidity = {ei}   # EI, N m^2\nmass_per_length = 6067.0        # kg/m\n"
              "damping_ratio = {damping}\nmodes = {modes}\n")
    site = ("# Nothing on the road: no axle detectors and no nominal vehicle. The vehicles,\n"
            "# their direction, speed, axles and spacings are found from the steps the\n"
            "# axles make in the reactions and shears ([axle_detection]), then weighed.\n\n"
            + "\n".join([bridge.format(ei=2.6581e10, damping=0.02, modes=4), _SUPPORT_GAUGES,
                         '[axle_detection]\nsensors = ["RL", "V1", "V2", "RR"]\n',
                         "[record]\nsampling_rate = 250.0\n"]))
    duration = BRIDGE_ONLY_TRUCKS[-1][4] + 4.0
    traffic = ("# The traffic the example record was simulated from (8 modes, 2.5% damping;\n"
               "# the site models 4 and 2%).\n\n"
               + "\n".join([bridge.format(ei=2.6581e10, damping=0.025, modes=8),
                            _SUPPORT_GAUGES, _record(250.0, duration),
                            '[road]\nprofile = "smooth"\n'])
               + "\n" + "\n".join(_truck(v, o, m, t, d)
                                   for d, v, o, m, t in BRIDGE_ONLY_TRUCKS))
    _write_site_record(folder, site, traffic)
    return {
        "what": "Nothing on the road: a bridge with reaction and shear gauges, no axle "
                "detectors, no nominal vehicle, and a record of four trucks of 2-4 axles in "
                "both directions. process finds every truck from the bridge alone and weighs "
                "it; report makes the traffic page of the vehicles found.",
        "files": "site.toml (bridge, gauges, [axle_detection]), record.csv (250 Hz, N), "
                 "reference.csv (the trucks' static weights, N), traffic.toml (the trucks)",
        "commands": [
            "movingforce process site.toml record.csv -o vehicles.csv --json vehicles.json",
            "movingforce report vehicles.csv -o report.html",
        ],
    }


_DECK = """\
[bridge]
span = 25.0
mass_per_length = 12000.0          # kg/m of the whole deck
damping_ratio = {damping}
modes = {modes}
[bridge.deck]
girders = [0.5, 3.0, 5.5, 8.0, 10.5]       # m across: the girder lines
girder_flexural_rigidity = 1.225e10        # N m^2
girder_torsional_rigidity = 2.9e8          # N m^2
slab_flexural_rigidity = 2.33e7            # N m^2 per m of span
slab_torsional_rigidity = 1.94e7           # N m^2 per m of span
[[lanes]]
name = "1"
centre = 3.0
direction = "left_to_right"
[[lanes]]
name = "2"
centre = 7.5
direction = "right_to_left"
[sensors]
quantity = "strain"
positions = [12.5, 12.5, 12.5]             # m along the span: mid-span
transverse_positions = [0.5, 5.5, 10.5]    # the edge girders and the middle one
neutral_axis_distance = 0.75
"""


_DECK_DETECTORS = """\
[[axle_sensors]]                           # one pair of strips across each lane
lane = "1"                                 # left_to_right: on the left approach
positions = [-9.0, -6.0]                   # m along the road (left support at 0)
names = ["A1", "A2"]                       # record columns of their signals
[[axle_sensors]]
lane = "2"                                 # right_to_left: on the right approach
positions = [31.0, 34.0]
names = ["B1", "B2"]
"""


def _deck(folder: Path) -> dict[str, str]:
    trucks = ("[[vehicles]]\nlane = \"1\"\nspeed = 20.0\naxle_offsets = [0.0, 4.5]\n"
              "entry_time = 0.7\nmodel = \"forces\"\naxle_weights = [60000.0, 110000.0]\n\n"
              "[[vehicles]]\nlane = \"2\"\nspeed = 18.0\naxle_offsets = [0.0, 3.8, 5.1]\n"
              "entry_time = 0.6\nmodel = \"forces\"\naxle_weights = [50000.0, 80000.0, 80000.0]\n")
    site = ("# A deck weigh-in-motion site: the model process and identify weigh with\n"
            "# (6 modes, 2% damping), its lanes, strain gauges and a pair of axle detectors\n"
            "# per lane.\n\n" + _DECK.format(damping=0.02, modes=6) + _DECK_DETECTORS)
    scenario = ("# Two trucks crossing each other at mid-span on a two-lane deck: the site's\n"
                "# model with the trucks' lanes and kinematics, for identify.\n\n"
                + _DECK.format(damping=0.02, modes=6) + "\n" + trucks)
    truth = ("# The deck as it 'is' (10 modes, 3% damping), its detectors and the trucks'\n"
             "# constant axle loads, for the simulated record.\n\n"
             + _DECK.format(damping=0.03, modes=10) + _DECK_DETECTORS + "\n"
             + _record(200.0, 3.2, 1.0) + "\n" + trucks)
    write_text(folder / "site.toml", site)
    write_text(folder / "two-trucks.toml", scenario)
    write_text(folder / "truth.toml", truth)
    simulated, written = _simulate(folder, "truth.toml", "record.csv")
    write_rows(folder / "reference.csv", _reference_rows(simulated, written.static_axle_weights),
               ("vehicle", "direction", "lane", *REFERENCE_COLUMNS[2:]))
    return {
        "what": "A two-lane, five-girder deck with strain gauges on three girders, a pair of "
                "axle detectors per lane, and two trucks crossing each other at mid-span (2 "
                "and 3 axles, 170 and 210 kN). process finds each truck from its lane's "
                "detectors and weighs both together in their lanes (lane and transverse "
                "offset columns); identify weighs them from the trucks' given lanes and "
                "kinematics; the summary's vehicles list gives each one's lane, axle weights "
                "and gross weight.",
        "files": "site.toml (the deck, its lanes, gauges and detectors), record.csv (200 Hz, "
                 "strain S1-S3 and detectors A1, A2, B1, B2), two-trucks.toml (the deck with "
                 "the trucks' lanes and kinematics), reference.csv (the trucks' static "
                 "weights, N), truth.toml (the deck and loads the record was simulated from)",
        "commands": [
            "movingforce process site.toml record.csv -o vehicles.csv",
            "movingforce identify two-trucks.toml record.csv --method static -o forces.csv "
            "--json summary.json",
        ],
    }


_WRITERS = {"site": _site, "traffic": _traffic, "bridge-only": _bridge_only,
            "calibration": _calibration, "deck": _deck}


def write_example(name: str, folder, *, force: bool = False) -> list[Path]:
    """Write a ready example's inputs and its ``README.txt`` into ``folder``.

    Parameters
    ----------
    name : str
        One of :data:`ALL_EXAMPLES` (see the module docstring).
    folder : str or Path
        Where to write; created if missing. It must be empty unless ``force``.
    force : bool
        Write into a folder that holds files (the example's own files are replaced, others
        left alone).

    Returns
    -------
    list of Path
        The files written, README.txt last.

    Raises
    ------
    MovingForceError
        An unknown name, a folder that is a file, or one that is not empty without ``force``.
    """
    if name not in ALL_EXAMPLES:
        raise MovingForceError(f"unknown example {name!r} (have: {', '.join(ALL_EXAMPLES)})")
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise MovingForceError(f"example: '{folder}' is a file, not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not force:
        raise MovingForceError(f"example: '{folder}' is not empty (give an empty or new "
                               "folder, or --force to write into it)")
    folder.mkdir(parents=True, exist_ok=True)
    before = {path: path.stat().st_mtime_ns for path in folder.iterdir()}
    about = _WRITERS[name](folder) if name in _WRITERS else _scenario(folder, name)
    text = [f"Example '{name}' (written by: movingforce example {name} -o DIR)", "",
            textwrap.fill(about["what"], 88), "",
            textwrap.fill("Files: " + about["files"] + ".", 88), "",
            "Run these commands in this folder (each line starting with 'movingforce' is one):",
            "", *about["commands"], ""]
    write_text(folder / "README.txt", "\n".join(text))
    written = sorted(path for path in folder.iterdir()
                     if path.name != "README.txt" and before.get(path) != path.stat().st_mtime_ns)
    return [*written, folder / "README.txt"]


def readme_commands(folder) -> list[list[str]]:
    """The commands of an example's README.txt, each as its argument list (without the
    leading ``movingforce`` and any trailing ``# comment``)."""
    import shlex

    commands = []
    for line in (Path(folder) / "README.txt").read_text().splitlines():
        if line.startswith("movingforce "):
            commands.append(shlex.split(line.split("#")[0])[1:])
    return commands
