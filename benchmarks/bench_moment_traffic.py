"""Road traffic read by moment gauges alone: nothing on the road and no ``[axle_detection]``
(the site's every gauge finds the vehicles), ``process`` end to end.

The six vehicles of ``bench_nothing_on_the_road.TRAFFIC`` (2- to 4-axle rigid bodies on
springs, 12-32 t, 15-27 m/s, both directions; the second and third meet on the span) in 60 s,
simulated by the package with 10 modes and 2% damping on an ISO 8608 class B road, noise 1% of
each channel's peak. Two layouts: Table 1's 27.4 m bridge with its 7 moment gauges at 1 kHz,
and a 25 m span with gauges at 0.25, 0.5 and 0.75 L at 250 Hz. The site has 4 modes, 1.5%
damping, EI 3% high. The road's seed changes the vehicles' dynamic loads (``--seeds``).

Per vehicle: found or not, direction, speed error, the number of axles (or load groups)
found, gross error of ``process``'s weighing against the static weight, and the verdict.

    PYTHONPATH=src .venv/bin/python benchmarks/bench_moment_traffic.py [--seeds 5 6 7]
        [--layouts table1 span25]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time as clock
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import movingforce as mf  # noqa: E402
from bench_nothing_on_the_road import BODY, TRAFFIC  # noqa: E402
from movingforce.field.process import process  # noqa: E402

EI, MU = 2.6581e10, 6067.0
#: (span m, gauge positions m, sampling rate Hz)
LAYOUTS = {"table1": (27.4, [3.425, 6.85, 10.275, 13.7, 17.125, 20.55, 23.975], 1000.0),
           "span25": (25.0, [6.25, 12.5, 18.75], 250.0)}


def simulated(layout: str, seed: int) -> mf.Record:
    span, positions, rate = LAYOUTS[layout]
    vehicles = [dict(BODY, direction=d, speed=v, axle_offsets=o, mass=m, entry_time=t,
                     pitch_inertia=2.0 * m) for d, v, o, m, t in TRAFFIC]
    data = {"bridge": {"span": span, "flexural_rigidity": EI, "mass_per_length": MU,
                       "damping_ratio": 0.02, "modes": 10},
            "sensors": {"quantity": "bending_moment", "positions": positions},
            "vehicles": vehicles,
            "record": {"sampling_rate": rate, "noise_percent": 1.0, "seed": 2,
                       "duration": 60.0},
            "road": {"profile": "B", "seed": seed}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mf.MovingForceWarning)
        return mf.simulate(mf.scenario_from_dict(data)).record


def site_text(layout: str) -> str:
    span, positions, rate = LAYOUTS[layout]
    return (f"[bridge]\nspan = {span}\nflexural_rigidity = {1.03 * EI}\n"
            f"mass_per_length = {MU}\ndamping_ratio = 0.015\nmodes = 4\n\n"
            f"[sensors]\nquantity = 'bending_moment'\npositions = {positions}\n\n"
            f"[record]\nsampling_rate = {rate}\n").replace("'", '"')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[5, 6, 7],
                        help="road profile seeds")
    parser.add_argument("--layouts", nargs="+", choices=list(LAYOUTS), default=list(LAYOUTS))
    args = parser.parse_args()
    print("layout seed | truth: direction speed axles | found: direction speed err % axles "
          "gross err % verdict")
    for layout in args.layouts:
        for seed in args.seeds:
            record = simulated(layout, seed)
            with tempfile.TemporaryDirectory() as folder:
                path = Path(folder)
                mf.write_record(path / "r.csv", record)
                (path / "site.toml").write_text(site_text(layout))
                start = clock.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", mf.MovingForceWarning)
                    rows = process(mf.load_scenario(path / "site.toml"), path / "r.csv",
                                   progress=False)
                seconds = clock.perf_counter() - start
            speeds, grosses, found = [], [], 0
            for d, v, o, m, t in TRAFFIC:
                near = [r for r in rows if abs(float(r["entry_time"]) - t) < 0.5
                        and r["direction"] == d]
                if not near:
                    print(f"{layout} {seed} | {d:13s} {v:4.1f} {len(o)} | not found")
                    continue
                row = min(near, key=lambda r: abs(float(r["entry_time"]) - t))
                found += 1
                speeds.append(100 * (row["speed"] / v - 1))
                grosses.append(100 * (row["gross_weight"] / (m * 9.80665) - 1))
                print(f"{layout} {seed} | {d:13s} {v:4.1f} {len(o)} | {speeds[-1]:+6.2f} "
                      f"{row['axles']} {grosses[-1]:+6.2f} {row['verdict']}")
            extra = len(rows) - found
            print(f"{layout} {seed}: {found}/{len(TRAFFIC)} found ({extra} other rows), "
                  f"speed |err| max {np.max(np.abs(speeds)) if speeds else np.nan:.2f}%, "
                  f"gross |err| max {np.max(np.abs(grosses)) if grosses else np.nan:.2f}%, "
                  f"process {seconds:.0f} s")


if __name__ == "__main__":
    main()
