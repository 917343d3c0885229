"""Trains found from their whole response where the axles' kinks are below the noise
(identification/response_finding.py through ``find_vehicles`` and ``process``).

The 600 t, 30-axle goods train of tests/test_response_finding.py (a Co-Co locomotive and six
four-axle wagons, 196 kN an axle) at 15 m/s over a 47 m span, simulated by the package with
6 modes and 1.5% damping, noise 1% of each channel's peak, offsets 5% and drift 2%; the
identifying beam has 4 modes and 3% damping, EI exact ("model off": damping and modes) or 3%
high ("EI +3%"). Two sensor layouts: a mid-span deflection and strains at 0.25, 0.5 and
0.75 L at 100 Hz ("spread"); two deflections and two strains all at mid-span at 250 Hz with
time stamps jittered by up to 5% of a step ("mid-span", the layout of a truss read at one
section). Per case: direction found (and whether determined), speed error, gross error of
the found loads and of ``process``'s weighing (the smoother on the load groups), verdict,
and the time of ``process``.

    PYTHONPATH=src .venv/bin/python benchmarks/bench_response_finding.py
"""

from __future__ import annotations

import sys
import tempfile
import time as clock
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import movingforce as mf  # noqa: E402
from movingforce.field.process import process  # noqa: E402
from movingforce.identification.axle_finding import find_vehicles  # noqa: E402
from test_response_finding import EI, GROSS, MU, SPAN, SPEED, identifying_beam  # noqa: E402
from test_response_finding import train as spread_train  # noqa: E402

LAYOUTS = {"spread": (("displacement", "strain", "strain", "strain"),
                      (23.5, 11.75, 23.5, 35.25), 100.0),
           "mid-span": (("displacement", "displacement", "strain", "strain"),
                        (23.5,) * 4, 250.0)}


def record(layout, direction):
    """(time, values) of the train in one layout; the mid-span one's time stamps jittered by
    up to 5% of a step."""
    quantities, positions, rate = LAYOUTS[layout]
    time, values = spread_train(direction, positions, quantities=quantities, rate=rate)
    if layout == "spread":
        return time, values
    jitter = np.random.default_rng(5).uniform(-0.05, 0.05, time.size) / rate
    return time + jitter, values


def site_text(layout, rigidity) -> str:
    quantities, positions, rate = LAYOUTS[layout]
    names = [f"G{i}" for i in range(len(quantities))]
    return (f"[bridge]\nspan = {SPAN}\nflexural_rigidity = {rigidity}\n"
            f"mass_per_length = {MU}\nmodes = 4\ndamping_ratio = 0.03\n\n"
            f"[sensors]\nquantities = {list(quantities)}\npositions = {list(positions)}\n"
            f"neutral_axis_distance = 2.5\nnames = {names}\n\n"
            f"[axle_detection]\nsensors = {names}\n\n[traffic]\nkind = 'rail'\n\n"
            f"[record]\nsampling_rate = {rate}\n").replace("'", '"')


def main() -> None:
    print("case | found: direction (determined) speed err % gross err % | process: gross "
          "err % verdict | s")
    for layout in LAYOUTS:
        quantities, positions, rate = LAYOUTS[layout]
        for direction in ("left_to_right", "right_to_left"):
            time, values = record(layout, direction)
            uniform = np.linspace(time[0], time[-1], time.size)
            for label, rigidity in (("model off", EI), ("EI +3%", 1.03 * EI)):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", mf.MovingForceWarning)
                    fits = find_vehicles(identifying_beam(rigidity), uniform, values,
                                         quantities, positions, (2.5,) * 4, traffic="rail")
                    with tempfile.TemporaryDirectory() as folder:
                        path = Path(folder)
                        names = tuple(f"G{i}" for i in range(len(quantities)))
                        mf.write_record(path / "r.csv", mf.Record(time, values, names, "mixed"))
                        (path / "site.toml").write_text(site_text(layout, rigidity))
                        start = clock.perf_counter()
                        rows = process(mf.load_scenario(path / "site.toml"), path / "r.csv")
                        seconds = clock.perf_counter() - start
                found = "; ".join(
                    f"{'+1' if f.direction > 0 else '-1'}"
                    f" ({'yes' if 'direction not determined' not in f.note else 'no'})"
                    f" {100 * (f.speed / SPEED - 1):+.2f} {100 * (f.loads.sum() / GROSS - 1):+.2f}"
                    for f in fits) or "none"
                weighed = "; ".join(f"{100 * (r['gross_weight'] / GROSS - 1):+.2f} {r['verdict']}"
                                    for r in rows) or "none"
                print(f"{layout} {direction} {label} | {found} | {weighed} | {seconds:.1f}")


if __name__ == "__main__":
    main()
