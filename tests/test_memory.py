"""Bounded memory: chained vehicles identified window by window, long records simulated in chunks.

Records of traffic over Table 1's bridge (27.4 m, seven moment gauges, two axle detectors),
two-axle vehicles at 17-23 m/s. Memory is the tracemalloc peak (numpy reports its buffers to
it) of the processing alone, the records being made beforehand.
"""

from __future__ import annotations

import tracemalloc
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from movingforce import scenario_from_dict, simulate
from movingforce.field.process import process
from movingforce.formats.files import read_forces, write_forces, write_record
from movingforce.formats.recordio import read_record
from movingforce.identification import identify
from movingforce.identification.windows import (
    COMPLETE_TOLERANCE,
    MIN_COVER,
    SETTLE_TIME,
    WINDOW_AFTER,
    WINDOW_BEFORE,
    WINDOW_CROSSINGS,
    CrossingTimes,
    axle_times,
    axles_inside,
    windows,
)
from movingforce.model.vehicles import DetectedVehicle
from movingforce.simulate import write_simulation
from scenarios import BODY, table1_dict

SPAN = 27.4
RATE = 250.0  # Hz: the smoother's cost is linear in samples; 20 m/s crosses in 400 of them


def traffic(count: int, headway: float, *, truth: bool = False, rate: float = RATE,
            tail: float = 2.0, seed: int = 1, fast: bool = True):
    """``count`` two-axle vehicles (17-23 m/s, 7-14 t) entering every ``headway`` s (1 s:
    closer than one 1.6 s crossing, so they chain on the span). ``truth``: the bridge that
    makes the record, not the one that identifies it - EI 3% higher, 3% damping instead of 2%,
    6 modes instead of 3. ``fast``: a coarse integration step (omega_3 h < 0.2) for the tests;
    False: the simulator's default step (benchmarks/bench_memory.py)."""
    rng = np.random.default_rng(seed)
    speeds = rng.uniform(17.0, 23.0, count)
    masses = rng.uniform(7000.0, 14000.0, count)
    bridge = {"damping_ratio": 0.02}
    if truth:
        bridge = {"damping_ratio": 0.03, "modes": 6, "flexural_rigidity": 1.03 * 2.6581e10}
    data = table1_dict(bridge=bridge,
                       record={"duration": 0.5 + headway * count + tail,
                               "noise_percent": 1.0, "sampling_rate": rate},
                       simulation={"time_step": 0.25 / rate} if fast else {})
    del data["vehicle"]
    data["vehicles"] = [dict(BODY, speed=float(c), axle_offsets=[0.0, 4.0], mass=float(m),
                             pitch_inertia=2.0 * float(m), entry_time=0.5 + headway * i)
                        for i, (c, m) in enumerate(zip(speeds, masses, strict=True))]
    data["axle_sensors"] = {"positions": [-9.0, -6.0], "noise_percent": 2.0}
    return scenario_from_dict(data)


def _peak(function, *args, **kwargs):
    """(result, tracemalloc peak in bytes) of one call, after a first call that is not
    counted (the first loads the compiled kernels, whose objects tracemalloc also sees)."""
    if function not in _WARM:
        function(*args, **kwargs)
        _WARM.add(function)
    tracemalloc.start()
    try:
        result = function(*args, **kwargs)
        return result, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


_WARM: set = set()


def _errors(rows, sim):
    """Axle and gross weight errors (%) of the identified rows against the simulated truth."""
    true = sim.static_axle_weights.reshape(-1, 2)
    axles = np.array([100 * (np.array(r["axle_weights"]) / t - 1)
                      for r, t in zip(rows, true, strict=True)])
    gross = np.array([100 * (r["gross_weight"] / t.sum() - 1)
                      for r, t in zip(rows, true, strict=True)])
    return axles, gross


#: fixed noise levels (N^2 per step, fraction of RMS) for the memory tests: one smoother pass
#: per window instead of a likelihood search, the same arrays
FIXED = {"force_noise": 1e5, "model_error": 0.01}
SHORT, LONG = 10, 25  # chained vehicles: both chains longer than a window's 8


@pytest.fixture(scope="module")
def chained_records(tmp_path_factory):
    """SHORT and LONG chains: {count: (nominal scenario, simulation, record path)}."""
    folder = tmp_path_factory.mktemp("chained")
    out = {}
    for count in (SHORT, LONG):
        scenario = traffic(count, 1.0)
        sim = simulate(scenario)
        path = folder / f"chain{count}.csv"
        write_record(path, sim.record)
        out[count] = scenario, sim, path
    return out


def _vehicle(index, speed, entry, offsets=(0.0, 4.0)):
    return DetectedVehicle(index, speed, 0.0, tuple(offsets), (0.0,) * len(offsets), entry, 0.0,
                           entry)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.05, 3.0), st.floats(10.0, 30.0),
                          st.sampled_from([(0.0,), (0.0, 4.0), (0.0, 3.4, 4.7),
                                           (0.0, 6.0, 7.3, 8.6)])),
                min_size=1, max_size=25))
def test_every_vehicle_is_reported_once_from_a_window_holding_its_crossing(traffic_gaps):
    """Oracle: the windowing contract (identify.windows) - every vehicle complete in the record
    is reported from exactly one window, which holds its whole crossing with the margins
    (WINDOW_BEFORE before its entry, WINDOW_AFTER after its last axle leaves) and spans at most
    WINDOW_CROSSINGS crossings of its first vehicle (plus the edge moves, under a crossing of
    an axle group); every axle a window holds is on the span for MIN_COVER in it; the windows
    come sorted by start; the bridge is at rest at a window's start only if no vehicle left it
    in the SETTLE_TIME before its first entry."""
    vehicles, entry = [], 0.0
    for index, (gap, speed, offsets) in enumerate(traffic_gaps):
        entry += gap
        vehicles.append(_vehicle(index, speed, entry, offsets))
    record_start, record_end = 0.0, entry + 3.0

    def crossing(v):
        return v.entry_time, v.entry_time + (SPAN + v.axle_offsets[-1]) / v.speed

    complete = [v for v in vehicles if crossing(v)[1] <= record_end + COMPLETE_TOLERANCE]
    cuts = windows(vehicles, SPAN, record_start, record_end)
    reported = [v.index for w in cuts for v in w.report]
    assert sorted(reported) == [v.index for v in complete]
    assert [w.start for w in cuts] == sorted(w.start for w in cuts)
    for w in cuts:
        first = min(w.report, key=lambda v: v.entry_time)
        enter, leave = crossing(first)
        longest = max(v.axle_offsets[-1] / v.speed for v in vehicles)
        assert w.end - w.start <= (WINDOW_CROSSINGS * (leave - enter + WINDOW_BEFORE
                                                       + WINDOW_AFTER)
                                   + 2 * (longest + MIN_COVER) * len(vehicles) + 1e-9)
        for v in w.report:
            enter, leave = crossing(v)
            assert w.start <= max(enter - WINDOW_BEFORE, record_start) + 1e-9
            assert w.end >= min(leave + WINDOW_AFTER, record_end) - 1e-9
        for v in w.vehicles:
            entries = v.entry_time + np.asarray(v.axle_offsets) / v.speed
            covered = np.minimum(entries + SPAN / v.speed, w.end) - np.maximum(entries, w.start)
            assert np.all(covered >= MIN_COVER - 1e-9)
        earlier = [crossing(v)[1] for v in vehicles if v.entry_time < first.entry_time]
        if w.at_rest and earlier:
            assert first.entry_time - max(earlier) > SETTLE_TIME


def test_a_long_chain_is_cut_into_bounded_windows():
    """Oracle: 40 vehicles at 20 m/s every 1 s, each crossing in (27.4 + 4) / 20 = 1.57 s,
    chain into one group; a window spans at most WINDOW_CROSSINGS = 3 crossings with margins,
    3 x (1.57 + 0.4) = 5.9 s, so the windows hold at most 5.9 + 1.57 s of traffic - at most 8
    vehicles each - and overlap (each starts before the previous one ends)."""
    vehicles = [_vehicle(i, 20.0, 1.0 + i) for i in range(40)]
    cuts = windows(vehicles, SPAN, 0.0, 45.0)
    assert len(cuts) > 5
    assert max(len(w.vehicles) for w in cuts) <= 8
    assert max(w.end - w.start for w in cuts) <= 3 * (1.57 + 0.4) + 1e-6
    assert all(b.start < a.end for a, b in zip(cuts, cuts[1:], strict=False))
    assert not any(w.at_rest for w in cuts[1:])  # the bridge is loaded at every cut


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), start=st.floats(-5.0, 60.0),
       length=st.floats(0.0, 10.0))
def test_the_vehicles_near_a_window_are_those_a_pass_over_all_finds(seed, start, length):
    """Oracle: the definition - CrossingTimes.near(start, end) holds exactly the vehicles,
    in their order, with an axle on the span at some time in [start, end] (a pass of
    windows.axle_times over every vehicle), so every vehicle windows.axles_inside keeps
    there; after a vehicle's kinematics change and it is updated, the same holds at its new
    times. Vehicles without an entry time are never near."""
    rng = np.random.default_rng(seed)
    vehicles = [_vehicle(i, float(rng.uniform(2.0, 30.0)), float(rng.uniform(0.0, 50.0)))
                for i in range(30)]
    vehicles[3] = replace(vehicles[3], entry_time=float("nan"))
    crossings = CrossingTimes(vehicles, SPAN)
    end = start + length
    for _ in range(2):
        near = crossings.near(start, end)
        ids = [id(v) for v in near]
        assert ids == sorted(ids, key=[id(v) for v in vehicles].index)  # their order
        on = [v for v in vehicles if np.isfinite(v.entry_time)
              and axle_times(v, SPAN)[0].min() <= end and axle_times(v, SPAN)[1].max() >= start]
        assert ids == [id(v) for v in on]
        inside = [v for v in vehicles if np.isfinite(v.entry_time)
                  and axles_inside(v, SPAN, start, end) is not None]
        assert {id(v) for v in inside} <= set(ids)
        moved = vehicles[int(rng.integers(len(vehicles)))]
        moved.speed *= 0.5  # a refined vehicle: on the span longer
        moved.entry_time = float(moved.entry_time) + 3.0
        crossings.update([moved])


def test_chained_vehicles_are_weighed_as_well_as_isolated_ones(tmp_path):
    """Oracle: the simulated static axle weights, on records from a bridge other than the
    identifying one (EI 3% higher, 3% damping, 6 modes). Eight vehicles chained on the span
    (one every 1 s, a crossing lasts 1.4-1.9 s: windows cut the chain) are weighed within the
    tolerance of the same eight crossing alone (one every 3 s): gross weights within 2% and
    axle loads within 5% (COST 323 class A(5): 3% gross, 8% single axles), and the RMS errors
    of the chained vehicles no larger than the isolated ones' by more than 0.5 points."""
    figures = {}
    for name, headway in (("chained", 1.0), ("isolated", 3.0)):
        truth = simulate(traffic(8, headway, truth=True))
        path = tmp_path / f"{name}.csv"
        write_record(path, truth.record)
        rows = process(traffic(8, headway), path, progress=False)
        assert all(r["quality"].startswith("residual") for r in rows)
        figures[name] = _errors(rows, truth)
    for axles, gross in figures.values():
        assert np.abs(gross).max() < 2.0 and np.abs(axles).max() < 5.0
    for kind in (0, 1):  # axles, gross
        rms = {name: float(np.sqrt(np.mean(errors[kind] ** 2)))
               for name, errors in figures.items()}
        assert rms["chained"] <= rms["isolated"] + 0.5


@pytest.mark.slow  # processes 35 chained vehicles under tracemalloc: `make test-all`
def test_process_memory_does_not_grow_with_the_chain(chained_records):
    """Oracle: the bounded-window design - a window holds at most 8 of these vehicles, so the
    peak memory of processing 25 chained vehicles is that of 10 (within a factor 1.3), where
    one window over the whole chain needs (2n + k)^2 covariances per sample: 6x more for 2.5x
    the axles and 2.5x the samples (the issue: 0.47 / 1.4 / 7.7 GB for 10 / 20 / 40). The
    record is read 500 samples at a time, so its length does not count either."""
    peaks = {}
    for count, (scenario, sim, path) in chained_records.items():
        rows, peaks[count] = _peak(process, scenario, path, progress=False,
                                   chunk_samples=500, options=FIXED)
        axles, gross = _errors(rows, sim)
        assert np.abs(gross).max() < 1.0  # matched model: the windows cost no accuracy
    assert peaks[LONG] < 1.3 * peaks[SHORT]


def test_identify_of_many_chained_vehicles_is_windowed(chained_records):
    """Oracle: as above for identify(windowed=True) on the scenario's layouts: the peak of 25
    chained vehicles within 1.3 x that of 10 plus the result's own arrays that grow with both
    samples and axles (forces and bands, N x k, and the on-span flags); the weights within
    1% of the simulated ones, and every sample rebuilt (residuals at the 1% noise level: a
    sample no window covered would be left at zero)."""
    peaks, own = {}, {}
    for count, (scenario, sim, _) in chained_records.items():
        result, peaks[count] = _peak(identify, scenario, sim.record, windowed=True, **FIXED)
        own[count] = result.forces.nbytes * 3 + result.on_span.nbytes
        assert len(result.details["windows"]) > 1
        assert np.abs(result.axle_weights / sim.static_axle_weights - 1).max() < 0.01
        assert result.residuals.max() < 0.02
    assert peaks[LONG] < 1.3 * peaks[SHORT] + own[LONG]


def _columns(path) -> dict:
    """Every column of a Parquet or HDF5 record, as float arrays."""
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        return {name: table[name].to_numpy() for name in table.column_names}
    import h5py

    with h5py.File(path) as handle:
        return {name: handle[name][()] for name in handle}


def test_a_streamed_simulation_is_the_simulation(tmp_path):
    """Oracle: simulate() of the same scenario in memory - on a smooth road a vehicle waits
    in static equilibrium until its approach, so integrating only the vehicles on the bridge
    changes nothing: the streamed record (noise, detector signals) and true-force files are
    those written from simulate() (CSV text identical; Parquet and HDF5 values equal)."""
    scenario = traffic(6, 1.3, rate=200.0)
    sim = simulate(scenario)
    write_record(tmp_path / "memory.csv", sim.record)
    write_forces(tmp_path / "memory_forces.csv", sim.time, sim.forces_on_span)
    written = write_simulation(scenario, tmp_path / "streamed.csv",
                               tmp_path / "streamed_forces.csv")
    assert (tmp_path / "streamed.csv").read_text() == (tmp_path / "memory.csv").read_text()
    assert ((tmp_path / "streamed_forces.csv").read_text()
            == (tmp_path / "memory_forces.csv").read_text())
    assert written.samples == sim.time.size and written.largest_system < 3 + 2 * 6
    np.testing.assert_array_equal(written.peaks, np.abs(sim.responses).max(axis=0))
    for suffix in (".parquet", ".h5"):
        write_simulation(scenario, tmp_path / f"streamed{suffix}")
        write_record(tmp_path / f"memory{suffix}", sim.record)
        streamed = _columns(tmp_path / f"streamed{suffix}")
        memory = _columns(tmp_path / f"memory{suffix}")
        assert list(streamed) == list(memory)
        for name in memory:
            np.testing.assert_array_equal(streamed[name], memory[name])
    rms = scenario.with_changes(record=replace(scenario.record, rms_noise_percent=2.0))
    write_simulation(rms, tmp_path / "rms.csv")
    back = read_record(tmp_path / "rms.csv", rms)
    np.testing.assert_allclose(back.values, simulate(rms).record.values, rtol=1e-9)  # %.10g
    _, forces = read_forces(tmp_path / "streamed_forces.csv")
    np.testing.assert_array_equal(np.isnan(forces), ~sim.on_span)


def test_streamed_simulation_memory_is_flat_in_length(tmp_path):
    """Oracle: chunked integration and writing - the peak memory of a 2-minute record is that
    of a 30-second one (within 1.3x) with the same traffic (a vehicle every 6 s), where
    simulate() holds every sample (4x more)."""
    peaks = {}
    for seconds in (30, 120):
        scenario = traffic(seconds // 6, 6.0, rate=100.0)
        _, peaks[seconds] = _peak(write_simulation, scenario, tmp_path / f"r{seconds}.csv",
                                  tmp_path / f"f{seconds}.csv")
    assert peaks[120] < 1.3 * peaks[30]


def test_a_rough_road_streamed_with_simulate_s_road_is_the_simulation(tmp_path, monkeypatch):
    """Oracle: simulate() on the same realised road - vehicles join and leave the integrated
    system while others bounce on a class C road (the third joins 1 s before the record while
    the first two drive their 100 m approach: their states are carried over), and the
    streamed record equals the one simulated at once (to the CSV's 10 digits)."""
    import importlib

    module = importlib.import_module("movingforce.simulate")
    data = table1_dict(bridge={"damping_ratio": 0.02},
                       record={"duration": 6.0, "sampling_rate": 200.0},
                       road={"profile": "C", "seed": 3}, simulation={"time_step": 1.25e-3})
    del data["vehicle"]
    data["vehicles"] = [dict(BODY, speed=c, axle_offsets=[0.0, 4.0], mass=9000.0,
                             pitch_inertia=18000.0, entry_time=t)
                        for c, t in ((20.0, 0.5), (15.0, 1.2), (25.0, 3.0))]
    scenario = scenario_from_dict(data)
    sim = simulate(scenario)
    monkeypatch.setattr(module, "_stream_road", lambda scenario: sim.road_profile)
    monkeypatch.setattr(module, "CHUNK_STEPS", 256)  # 0.32 s chunks: vehicles join mid-run
    written = write_simulation(scenario, tmp_path / "rough.csv")
    assert written.chunks > 10
    back = read_record(tmp_path / "rough.csv", scenario)
    np.testing.assert_allclose(back.values, sim.record.values, rtol=1e-9,
                               atol=1e-9 * np.abs(sim.responses).max())


def test_an_interrupted_streamed_simulation_leaves_the_previous_files(tmp_path, monkeypatch):
    """Oracle: atomic replacement - a failure midway (the second of two chunks) leaves the old
    record and forces files byte for byte and no temporary file beside them."""
    import importlib

    module = importlib.import_module("movingforce.simulate")
    scenario = traffic(3, 1.0, rate=200.0)
    for name in ("r.csv", "f.csv"):
        (tmp_path / name).write_text("old\n")
    real = module._CoupledSystem.sweep
    calls = []

    def failing(self, *args):
        calls.append(1)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(self, *args)

    monkeypatch.setattr(module._CoupledSystem, "sweep", failing)
    with pytest.raises(OSError, match="No space left"):
        write_simulation(scenario, tmp_path / "r.csv", tmp_path / "f.csv")
    assert [(tmp_path / n).read_text() for n in ("r.csv", "f.csv")] == ["old\n", "old\n"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.csv", "r.csv"]


def test_what_does_not_fit_is_refused_in_one_line(tmp_path, monkeypatch, capsys):
    """Oracle: the memory estimates - simulate() in memory on a machine of 1 MB refuses the
    Table 1 traffic (ScenarioError naming write_simulation), and the CLI's --plot, which keeps
    every sample, refuses a record of more samples x curves than MAX_PLOT_CELLS in one line
    naming --plot (exit code 2), writing nothing."""
    import importlib

    from movingforce import cli
    from movingforce.errors import ScenarioError

    module = importlib.import_module("movingforce.simulate")
    scenario = traffic(3, 1.0, rate=200.0)
    monkeypatch.setattr(module, "_physical_memory", lambda: 1e6)
    with pytest.raises(ScenarioError, match="write_simulation"):
        simulate(scenario)
    monkeypatch.undo()
    toml = tmp_path / "s.toml"
    toml.write_text(cli_scenario_text())
    monkeypatch.setattr(cli, "MAX_PLOT_CELLS", 10)
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["simulate", str(toml), "-o", str(tmp_path / "r.csv"), "--plot",
                  str(tmp_path / "p.png")])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and err.count("\n") == 1 and "--plot" in err
    assert not (tmp_path / "r.csv").exists()


def cli_scenario_text() -> str:
    """Table 1 (its example file) with a 1 s record at 200 Hz."""
    from movingforce.scenario_files import example_text

    return example_text("table1").replace("sampling_rate = 1000.0", "sampling_rate = 200.0")
