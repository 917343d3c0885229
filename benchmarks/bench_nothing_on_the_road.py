"""Nothing on the road: vehicles, axles, speed and direction from the bridge's gauges alone.

Two parts, each on records the identifying model did not make (no inverse crime):

1. Single trucks of tests/reference_fe.py's independent FE beam (24 Hermite elements,
   Rayleigh damping, a half car on tyres and axle masses on an ISO 8608 class B road), their
   reactions and shears by the deck's equilibrium (tests/support_records.py), noise of 1% or
   2% of each channel's peak: 2-axle and 5-axle (tandem and tridem-like groups) trucks on
   15, 25 and 35 m spans, both directions. Gauges: both support reactions and shears at 0.1 L
   and 0.9 L. Found by :func:`identification.axle_finding.find_vehicles` with the package's
   beam of 4 modes, EI 3% high, damping 1.5%; the gross is the fit's constant loads.
2. ``process`` on a 60 s record of six vehicles (both directions, one pair on the span at
   once; rigid vehicles on springs on a class B road) simulated by the package with 10 modes
   and 2% damping, noise 1% of each sample; the site has no [axle_sensors] and no [vehicle],
   4 modes, EI 3% high, and weighs with the smoother as ``process`` does.

3. Moment gauges only (kinks, second differences) at 0.25 L and 0.75 L of a 6 m span at
   250 Hz to 2 kHz and 0.1-2% noise, and of a 15 m span at 1 kHz, a 2-axle truck
   (``--moments-only``: this part alone).

    PYTHONPATH=src .venv/bin/python benchmarks/bench_nothing_on_the_road.py [--quick] [--fe-only]
        [--process-only] [--moments-only] [--realisations=N]

``--realisations=N`` draws each FE truck's road and noise N times (seed span + 100 k; only
the first is timed).
"""

from __future__ import annotations

import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import movingforce as mf  # noqa: E402
from movingforce.field.process import process  # noqa: E402
from movingforce.identification.axle_finding import find_vehicles  # noqa: E402
from test_axle_finding import FE_CASES, QUANTITIES, fe_case  # noqa: E402

SPAN, EI, MU = 25.0, 2.6581e10, 6067.0
BODY = dict(model="rigid", axle_stiffness=1.2e6, axle_damping=1e4)
#: (direction, speed m/s, axle offsets m, mass kg, entry s): six vehicles in 60 s; the second
#: and third are on the span together (opposite directions).
TRAFFIC = [
    ("left_to_right", 21.0, [0.0, 4.2], 14000.0, 2.0),
    ("left_to_right", 24.0, [0.0, 3.6, 4.9], 26000.0, 12.0),
    ("right_to_left", 18.0, [0.0, 4.5], 16000.0, 12.4),
    ("right_to_left", 15.0, [0.0, 3.3, 9.3, 10.6], 32000.0, 25.0),
    ("left_to_right", 27.0, [0.0, 5.5], 12000.0, 38.0),
    ("right_to_left", 20.0, [0.0, 3.9, 5.2], 24000.0, 50.0),
]
GAUGES = {"quantities": ["reaction", "shear_force", "bending_moment", "shear_force",
                         "reaction"],
          "positions": [0.0, 2.5, 12.5, 22.5, SPAN], "names": ["RL", "V1", "M", "V2", "RR"]}
#: Each timing is the best of this many runs (the machine is shared: the least disturbed).
REPEATS = 3


def identification_seconds(beam, positions, fit, record_time, values) -> float:
    """Seconds of one identification (the default method) of the found vehicle with its
    found kinematics on the same record: the cost finding them is measured against."""
    from movingforce.identification.axle_finding import detected_vehicles

    found = detected_vehicles([fit], beam.span)[0]
    scenario = mf.scenario_from_dict({
        "bridge": {"span": beam.span, "flexural_rigidity": beam.flexural_rigidity,
                   "mass_per_length": beam.mass_per_length, "modes": beam.modes,
                   "damping_ratio": 0.015},
        "sensors": {"quantities": list(QUANTITIES), "positions": list(positions)},
        "vehicle": {"speed": found.speed, "axle_offsets": list(found.axle_offsets),
                    "entry_time": found.entry_time, "direction": found.direction},
        "record": {"sampling_rate": 250.0}})
    record = mf.Record(record_time, values, scenario.sensors.names,
                       "mixed")
    start = time.perf_counter()
    mf.identify(scenario, record)
    return time.perf_counter() - start


def part_one(quick: bool, realisations: int = 1) -> None:
    """The FE trucks, each on ``realisations`` draws of its road and noise (seed span +
    100 k; the first is the tests' and is timed, the others are not)."""
    print("FE trucks (find_vehicles; gross = the fit's constant loads)")
    print("k span axles direction noise | found axles | speed err %  spacing err % (max: all, "
          "between groups)  gross err % | finding s, one identification s (best of "
          f"{REPEATS}), ratio")
    cases = FE_CASES[::3] if quick else FE_CASES
    ratios = []
    warm = True
    for (span, offsets, speed, leftward, noise), k in [(c, k) for k in range(realisations)
                                                       for c in cases]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", mf.MovingForceWarning)
            loads, record_time, values, beam, positions = fe_case(
                span, offsets, speed, leftward, noise, seed=int(span) + 100 * k,
                with_record=True)
            if warm:  # imports and compiled kernels are paid once per process: not timed
                fits = find_vehicles(beam, record_time, values, QUANTITIES, positions)
                identification_seconds(beam, positions, fits[0], record_time, values)
                warm = False
            seconds = np.inf
            for _ in range(REPEATS if k == 0 else 1):
                start = time.perf_counter()
                fits = find_vehicles(beam, record_time, values, QUANTITIES, positions)
                seconds = min(seconds, time.perf_counter() - start)
        direction = "right_to_left" if leftward else "left_to_right"
        if not fits:
            print(f"{k} {span:4.0f} {len(offsets):5d} {direction} {noise:4.0f}% | none")
            continue
        fit = max(fits, key=lambda f: f.loads.sum())
        identifying = np.nan
        if k == 0:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", mf.MovingForceWarning)
                identifying = min(identification_seconds(beam, positions, fit, record_time,
                                                         values) for _ in range(REPEATS))
            ratios.append(seconds / identifying)
        spacing = groups = np.nan
        if fit.entries.size == len(offsets):
            errors = 100 * np.abs(np.diff(fit.axle_offsets) / np.diff(offsets) - 1)
            spacing, groups = errors.max(), errors[np.diff(offsets) > 2.0].max()
        print(f"{k} {span:4.0f} {len(offsets):5d} {direction} {noise:4.0f}% | {len(fits):5d} "
              f"{fit.entries.size:5d} | {100 * (fit.speed / speed - 1):+10.3f}  "
              f"{spacing:19.2f} {groups:6.2f}  "
              f"{100 * (fit.loads.sum() / loads.sum() - 1):+11.2f} | "
              f"{seconds:.3f}, {identifying:.3f}, {seconds / identifying:.2f}")
    if ratios:
        print(f" finding the kinematics costs {np.median(ratios):.2f} (median), "
              f"{max(ratios):.2f} (most) of one identification of the vehicle")


def traffic_scenario(folder: Path):
    vehicles = [dict(BODY, direction=d, speed=v, axle_offsets=o, mass=m, entry_time=t,
                     pitch_inertia=2.0 * m) for d, v, o, m, t in TRAFFIC]
    bridge = {"span": SPAN, "flexural_rigidity": EI, "mass_per_length": MU,
              "damping_ratio": 0.02, "modes": 10}
    record = {"sampling_rate": 250.0, "noise_percent": 1.0, "seed": 2, "duration": 60.0}
    data = {"bridge": bridge, "sensors": GAUGES, "vehicles": vehicles, "record": record,
            "road": {"profile": "B", "seed": 5}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        sim = mf.simulate(mf.scenario_from_dict(data))
    path = folder / "traffic.csv"
    mf.write_record(path, sim.record)
    site = folder / "site.toml"
    site.write_text(
        f"[bridge]\nspan = {SPAN}\nflexural_rigidity = {1.03 * EI}\nmass_per_length = {MU}\n"
        "damping_ratio = 0.015\nmodes = 4\n\n[sensors]\n"
        f"quantities = {GAUGES['quantities']}\npositions = {GAUGES['positions']}\n"
        f"names = {GAUGES['names']}\n\n[axle_detection]\nsensors = ['RL', 'V1', 'V2', 'RR']\n"
        "\n[record]\nsampling_rate = 250.0\n".replace("'", '"'))
    return site, path, sim


def part_two() -> None:
    print("\n60 s traffic record, six vehicles, no detectors (process)")
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        site, path, sim = traffic_scenario(folder)
        static = [mf.scenario_from_dict({"bridge": {"span": SPAN, "flexural_rigidity": EI,
                                                    "mass_per_length": MU},
                                         "sensors": GAUGES, "vehicles": [dict(
                                             BODY, speed=v, axle_offsets=o, mass=m,
                                             pitch_inertia=2.0 * m)]}).vehicles[0]
                  for _, v, o, m, _ in TRAFFIC]
        truth = [s.model.static_axle_weights for s in static]
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", mf.MovingForceWarning)
            rows = process(mf.load_scenario(site), path)
        seconds = time.perf_counter() - start
        print(f" found {len(rows)} of {len(TRAFFIC)} in {seconds:.0f} s")
        print(" truth: direction speed axles | found: direction speed err % axles "
              "spacing err % (max) gross err % axle err % (max) verdict")
        for (d, v, o, _, t), loads in zip(TRAFFIC, truth, strict=True):
            row = min(rows, key=lambda r: abs(float(r["entry_time"]) - t))
            spacing = gross = axle = np.nan
            if row["axles"] == len(o):
                spacing = 100 * np.abs(np.array(row["axle_spacings"]) / np.diff(o) - 1).max()
                if row["axle_weights"]:
                    gross = 100 * (row["gross_weight"] / np.sum(loads) - 1)
                    axle = 100 * np.abs(np.array(row["axle_weights"]) / loads - 1).max()
            print(f" {d:13s} {v:5.1f} {len(o)} | {row['direction']:13s} "
                  f"{100 * (row['speed'] / v - 1):+6.2f} {row['axles']} {spacing:6.2f} "
                  f"{gross:+6.2f} {axle:6.2f} {row['verdict']}")
        del sim


def part_three() -> None:
    """Moment gauges only (kinks): a 2-axle truck on a short span at several rates, and on a
    longer one."""
    from movingforce.model.bridge import Beam
    from test_axle_finding import short_span_moments

    print("\nmoment gauges only at 0.25 L and 0.75 L (kinks), 2 axles (50 + 90 kN), 20 m/s; "
          "10 modes vs 4, EI 3% high")
    print(" span rate Hz noise % | found: direction axles speed err % spacings m "
          "(not resolved: its heaviest axle's kinks under the detection's level) | s")
    cases = [(6.0, rate, noise) for rate in (250.0, 500.0, 1000.0, 2000.0)
             for noise in (0.1, 0.3, 1.0, 2.0)]
    cases += [(15.0, 1000.0, noise) for noise in (0.03, 0.1, 0.3, 1.0)]
    for span, rate, noise in cases:
        positions, quantities = [0.25 * span, 0.75 * span], ["bending_moment"] * 2
        record_time, clean = short_span_moments(span, rate, modes=10)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", mf.MovingForceWarning)
            values = clean.copy()
            rng = np.random.default_rng(1)
            values += (rng.normal(size=values.shape) * noise / 100
                       * np.abs(values).max(axis=0))
            beam = Beam(span, 1.03 * EI, MU, modes=4, damping_ratio=0.015)
            start = time.perf_counter()
            fits = find_vehicles(beam, record_time, values, quantities, positions)
            seconds = time.perf_counter() - start
        found = "; ".join(f"{f.direction:+d} {f.entries.size} "
                          f"{100 * (f.speed / 20.0 - 1):+.2f} "
                          f"{np.round(np.diff(f.axle_offsets), 3).tolist()}"
                          + (" not resolved" if getattr(f, "unresolved", "") else "")
                          + (" (whole response)" if getattr(f, "note", "") else "")
                          for f in fits) or "none"
        print(f" {span:4.0f} {rate:7.0f} {noise:7.2f} | {found} | {seconds:.1f}")


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    if "--moments-only" in sys.argv:
        part_three()
        sys.exit(0)
    if "--process-only" not in sys.argv:
        draws = [a.split("=", 1)[1] for a in sys.argv if a.startswith("--realisations=")]
        part_one(quick, int(draws[0]) if draws else 1)
    if "--fe-only" not in sys.argv:
        part_two()
        part_three()
