"""The execution engine: in this process, on a local Dask cluster, on an existing scheduler."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from movingforce.errors import MovingForceError, RecordError
from movingforce.field import engine as engine_module
from movingforce.field.engine import Engine


# job functions: module level, so that workers import them by name
def square(x):
    return x * x


def refuse(x):
    if x == 2:
        raise RecordError(f"record {x} is bad")
    return x


def blas_threads(_):
    from threadpoolctl import threadpool_info

    return sorted({pool["num_threads"] for pool in threadpool_info()
                   if pool["user_api"] == "blas"})


def die_once(arguments):
    """Kill the worker the first time (a marker file remembers), then answer."""
    marker, value = arguments
    if not Path(marker).exists():
        Path(marker).write_text("died")
        os._exit(1)
    return value


def die_always(_):
    os._exit(3)


def test_serial_jobs_report_errors_and_go_on():
    """Oracle: the engine's contract - one outcome per job, in order; a job's error is its
    outcome's message and the other jobs still run."""
    with Engine(progress=False) as engine:
        outcomes = list(engine.map(refuse, [1, 2, 3]))
    assert [o.index for o in outcomes] == [0, 1, 2]
    assert [o.value for o in outcomes] == [1, None, 3]
    assert outcomes[1].error == "record 2 is bad" and not outcomes[1].ok


def test_serial_jobs_run_with_single_threaded_blas():
    """Oracle: the engine's contract (threadpoolctl sees one BLAS thread inside a job)."""
    with Engine(progress=False) as engine:
        (outcome,) = engine.map(blas_threads, [0])
    assert outcome.value == [1]


def test_local_cluster_runs_jobs_on_single_threaded_workers():
    """Oracle: arithmetic (squares), and the engine's contract: every worker's BLAS has one
    thread; a job's error comes back as its outcome."""
    with Engine(workers=2, progress=False) as engine:
        squares = {o.index: o.value for o in engine.map(square, list(range(6)))}
        threads = [o.value for o in engine.map(blas_threads, [0, 1, 2])]
        refused = sorted((o.index, o.error) for o in engine.map(refuse, [1, 2]))
    assert squares == {i: i * i for i in range(6)}
    assert threads == [[1]] * 3
    assert refused == [(0, None), (1, "record 2 is bad")]


def test_a_dead_worker_is_replaced_and_its_job_retried(tmp_path):
    """Oracle: the engine's contract - a job whose worker dies runs again on another; a job
    that kills every worker it meets is reported after its retries, the others finish."""
    jobs = [(str(tmp_path / f"marker{i}"), i) for i in range(2)]
    with Engine(workers=2, retries=2, progress=False) as engine:
        retried = sorted(o.value for o in engine.map(die_once, jobs))
        outcomes = {o.index: o for o in engine.map(die_always, [0])}
        after = [o.value for o in engine.map(square, [3])]
    assert retried == [0, 1]
    assert "lost" in outcomes[0].error and "died 3 times" in outcomes[0].error
    assert after == [9]  # the cluster still works


def test_existing_scheduler_runs_the_same_code(cluster):
    """Oracle: arithmetic, through a scheduler the engine did not start (and leaves up)."""
    with Engine(scheduler=cluster.scheduler_address, progress=False) as engine:
        assert engine.parallel and engine.cluster is None
        values = sorted(o.value for o in engine.map(square, [2, 3]))
        threads = [o.value for o in engine.map(blas_threads, [0])]
    assert values == [4, 9] and threads == [[1]]
    assert cluster.status.name == "running"


def test_bad_engine_settings_are_refused(monkeypatch):
    """Oracle: the package's error rule (MovingForceError naming the option)."""
    with pytest.raises(MovingForceError, match="--workers and --scheduler exclude"):
        Engine(workers=2, scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(MovingForceError, match="workers must be a positive"):
        Engine(workers=0)
    monkeypatch.setattr(engine_module, "CONNECT_TIMEOUT", 1)
    with pytest.raises(MovingForceError, match=r"--scheduler tcp://127.0.0.1:9: cannot connect"):
        with Engine(scheduler="tcp://127.0.0.1:9"):  # the discard port: nothing listens
            pass


def test_the_first_run_says_it_is_compiling(tmp_path):
    """Oracle: numba's cache contract - with an empty cache directory no kernel has a cached
    version, so the notice is due; commands without kernels never say it."""
    code = ("from movingforce.cli import compiling_notice; "
            "print(compiling_notice('identify', always=True), "
            "compiling_notice('example', always=True))")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    fresh = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, check=True)
    assert fresh.stdout.split() == ["True", "False"]
    assert "compiling (first run only" in fresh.stderr


def test_the_notice_checks_every_kernel_the_package_calls():
    """Oracle: the source - every compiled kernel a module imports from numerics (and the
    filter and smoother kalman_pass calls) is one the notice checks, so a cached run is never
    surprised by a compilation; kernels called only from compiled code (and the inlined LDL^T
    solve) have no cache of their own and are left out, or the notice would never go."""
    import re

    import movingforce
    from movingforce.model import numerics

    checked = {kernel for kernels in numerics.ENTRY_KERNELS.values() for kernel in kernels}
    called = set()
    for path in Path(movingforce.__file__).parent.rglob("*.py"):
        for names in re.findall(r"from \.+(?:model\.)?numerics import ([\w, ]+)",
                                path.read_text()):
            called |= {getattr(numerics, name.strip()) for name in names.split(",")}
    assert numerics.kalman_pass in called
    called = {f for f in called if hasattr(f, "py_func")} | {numerics._filter, numerics._smooth}
    assert called == checked


def test_a_study_on_a_scheduler_gives_the_rows_of_a_serial_run(cluster, tmp_path, capsys):
    """Oracle: determinism - the study of tests/test_studies.py run on an existing Dask
    scheduler (the CLI's `study --scheduler`) writes the rows of the serial run; --workers with
    --scheduler is refused in one line."""
    import csv

    from movingforce.cli import main
    from movingforce.studies.grids import run_study
    from test_studies import comparable, small_study

    study = small_study(seeds=1)
    serial = run_study(study, workers=1, progress=False)
    distributed_rows = run_study(study, progress=False, scheduler=cluster.scheduler_address)
    assert comparable(distributed_rows) == comparable(serial)
    grid = tmp_path / "grid.toml"
    grid.write_text('[study]\nbase = "table1"\nseeds = 2\n[grid]\n'
                    '"record.noise_percent" = [1.0, 2.0]\n[identify]\nmethod = ["static"]\n')
    out = tmp_path / "runs.csv"
    with pytest.raises(SystemExit) as exit_info:
        main(["study", str(grid), "-o", str(out), "--scheduler", cluster.scheduler_address])
    assert exit_info.value.code == 0
    assert len(list(csv.DictReader(out.open()))) == 4
    with pytest.raises(SystemExit) as exit_info:
        main(["study", str(grid), "-o", str(out), "--workers", "2", "--scheduler",
              cluster.scheduler_address])
    assert exit_info.value.code == 2
    assert "exclude each other" in capsys.readouterr().err
