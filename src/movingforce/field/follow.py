"""A live site: a logger's folder watched, each record weighed once it is complete.

:func:`follow` polls a folder (no new dependency: the loggers' files arrive every few seconds
to minutes, and polling sees files on network shares that inotify would not). A file is taken
when it is complete: its size and modification time unchanged over ``settle`` seconds, or -
a file moved in by rename, as careful loggers do - already older than ``settle`` when first
seen. Files are taken in name order (loggers name them by time); each is processed alone
(:func:`movingforce.field.process.process_record`: a vehicle crossing while the logger
switched files is reported incomplete in both).

The output is a Parquet dataset: a folder ``OUT.parquet/`` with one part file per input
(``part-NNNNNN-<stem>.parquet``, written aside and renamed: never half a part) that
``pandas.read_parquet("OUT.parquet")`` or ``pyarrow.dataset`` reads as one table. Beside the
parts, ``_follow.json`` (readers skip names starting with ``_``) keeps the state: the files
done (by name, size and modification time) and the next vehicle number, so vehicles are
numbered over the whole run and a restart resumes without duplicates. A part is written
before the state names it; a part the state does not name (a kill between the two) is
adopted on restart, so a file is never weighed twice. A file that cannot be processed is
logged, remembered as bad (retried only if it changes) and skipped.

One process, so the compiled kernels are loaded once: after the first file, a file is
weighed in the time its identification takes.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time as clock
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MovingForceError, MovingForceWarning, RecordError
from ..formats.outputs import write_text
from ..formats.recordio import FORMATS
from ..identification import DEFAULT_GROUP_SPACING, DEFAULT_METHOD, get_method
from ..scenario import Scenario
from .process import (
    CHUNK_SAMPLES,
    VEHICLE_COLUMNS,
    number_vehicles,
    plan_records,
    process_record,
    require_deck_detectors,
)

LOG = logging.getLogger(__name__)

STATE_NAME = "_follow.json"
STATE_VERSION = 1
#: seconds a file's size must stay unchanged before it is taken (the CLI's --settle)
SETTLE = 5.0


def _schema():
    """The vehicles table's Arrow schema, fixed: every part of the dataset has the same
    (``entry_time`` is float seconds, or text for timestamped records: see :func:`follow`)."""
    import pyarrow as pa

    floats = pa.list_(pa.float64())
    kinds = {"record": pa.string(), "vehicle": pa.int64(), "direction": pa.string(),
             "lane": pa.string(),
             "entry_time": pa.float64(), "axles": pa.int64(), "axle_groups":
             pa.list_(pa.list_(pa.int64())), "verdict": pa.string(), "quality": pa.string()}
    lists = {"axle_spacings", "axle_spacings_std", "axle_weights", "axle_weights_std",
             "group_weights", "offsets", "drifts"}
    return pa.schema([(c, kinds.get(c, floats if c in lists else pa.float64()))
                      for c in VEHICLE_COLUMNS])


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


@dataclass
class FollowState:
    """What a follow run has done, kept in ``OUT/_follow.json``.

    Attributes
    ----------
    done : dict
        File name -> {"key", "part", "vehicles"} of every file weighed.
    bad : dict
        File name -> {"key", "error"} of every file that could not be processed.
    next_vehicle : int
        The number the next vehicle gets (vehicles are numbered over the whole run).
    stamped : bool or None
        Whether the records carry timestamps (None until the first file).
    """

    done: dict = field(default_factory=dict)
    bad: dict = field(default_factory=dict)
    next_vehicle: int = 1
    stamped: bool | None = None
    parts: int = 0

    @classmethod
    def load(cls, output: Path) -> FollowState:
        """The state of the dataset ``output`` (a new one if it has none), with the parts
        it does not name adopted."""
        path = output / STATE_NAME
        state = cls()
        if path.exists():
            try:
                data = json.loads(path.read_text())
                if data.get("version") != STATE_VERSION:
                    raise ValueError
                state = cls(dict(data["done"]), dict(data["bad"]), int(data["next_vehicle"]),
                            data["stamped"], int(data["parts"]))
            except (OSError, ValueError, KeyError, TypeError):
                raise RecordError(f"follow state '{path}' is unreadable: remove the folder "
                                  f"'{output}' to weigh every file again") from None
        state._adopt(output)
        return state

    def _adopt(self, output: Path) -> None:
        """Take in the parts written before a kill let the state name them."""
        import pyarrow.parquet as pq

        named = {entry["part"] for entry in self.done.values()}
        for part in sorted(output.glob("part-*.parquet")):
            if part.name in named:
                continue
            table = pq.read_table(part, columns=["record", "vehicle"]).to_pylist()
            meta = pq.read_metadata(part).metadata or {}
            source = json.loads(meta.get(b"movingforce", b"{}"))
            name = source.get("file") or (table[0]["record"] if table else None)
            if name is None:
                continue
            numbers = [row["vehicle"] for row in table if row["vehicle"] is not None]
            self.done[name] = {"key": source.get("key"), "part": part.name,
                               "vehicles": len(numbers)}
            self.next_vehicle = max(self.next_vehicle, max(numbers, default=0) + 1)
            self.parts = max(self.parts, int(part.name.split("-")[1]))
            LOG.info("adopted %s (%d vehicles) written before the last stop", part.name,
                     len(numbers))

    def save(self, output: Path) -> None:
        text = json.dumps({"version": STATE_VERSION, "done": self.done, "bad": self.bad,
                           "next_vehicle": self.next_vehicle, "stamped": self.stamped,
                           "parts": self.parts}, indent=1)
        write_text(output / STATE_NAME, text + "\n")


def file_key(path: Path) -> str:
    """Identity of a file's content as the folder shows it: name, size, modification time."""
    stat = path.stat()
    return hashlib.sha1(f"{path.name}|{stat.st_size}|{stat.st_mtime_ns}".encode()).hexdigest()


class Watcher:
    """Which files of a folder are complete: size and modification time unchanged over
    ``settle`` seconds - counted from the last modification for a file seen for the first
    time, so one moved in whole by a rename (written earlier) is complete at once."""

    def __init__(self, folder: Path, settle: float):
        self.folder = folder
        self.settle = settle
        self.seen: dict[str, tuple[tuple[int, int], float]] = {}

    def complete(self) -> list[Path]:
        """The record files of the folder complete now, in name order."""
        now = clock.time()
        ready = []
        names = set()
        for path in sorted(self.folder.iterdir()):
            if (path.name.startswith((".", "_")) or path.suffix.lower() not in FORMATS
                    or not path.is_file()):
                continue  # hidden and temporary files: a writer's, not yet records
            try:
                stat = path.stat()
            except OSError:
                continue  # gone between listing and looking
            names.add(path.name)
            signature = (stat.st_size, stat.st_mtime_ns)
            previous = self.seen.get(path.name)
            if previous is None or previous[0] != signature:
                # first seen: unchanged since its last modification (a file renamed in
                # whole is old already); changed since the last look: from now
                since = now if previous is not None else min(now, stat.st_mtime)
                self.seen[path.name] = (signature, since)
                previous = self.seen[path.name]
            if now - previous[1] >= self.settle:
                ready.append(path)
        for gone in set(self.seen) - names:
            del self.seen[gone]
        return ready


def follow(scenario: Scenario, folder, output, *, method: str = DEFAULT_METHOD, options=None,
           lowpass="default", group_spacing: float = DEFAULT_GROUP_SPACING,
           chunk_samples: int = CHUNK_SAMPLES, refine_kinematics: bool = False,
           settle: float = SETTLE, poll: float | None = None, stop=None,
           log=None) -> FollowState:
    """Weigh every record that lands in ``folder`` into the Parquet dataset ``output``.

    Runs until ``stop()`` is true (checked between polls and files), or until interrupted
    (KeyboardInterrupt; the CLI turns SIGTERM into one): the file being processed is then
    abandoned - no part of it is written - and weighed again by the next run.

    Parameters
    ----------
    scenario : Scenario
        The site (as for :func:`movingforce.field.process.process`).
    folder : path
        The logger's folder: record files (.csv, .parquet, .h5) land in it.
    output : path
        The dataset folder, ending ``.parquet`` (created; an existing one is resumed).
    method, options, lowpass, group_spacing, chunk_samples, refine_kinematics
        As for :func:`movingforce.field.process.process`.
    settle : float
        Seconds a file's size must stay unchanged before it is taken (default 5).
    poll : float, optional
        Seconds between looks at the folder (default: settle / 2, at most 1).
    stop : callable, optional
        Returns True when the run should end (e.g. ``threading.Event().is_set``).
    log : callable, optional
        ``log(message)`` for each file weighed or skipped (default: the
        ``movingforce.field.follow`` logger at INFO; a skipped file at WARNING).

    Returns
    -------
    FollowState
        What was done when it stopped.

    Raises
    ------
    MovingForceError
        A folder that is missing, an output that does not end in .parquet, is a file, or lies
        inside the folder watched; an unreadable state file.
    """
    folder, output = Path(folder), Path(output)
    if not folder.is_dir():
        raise MovingForceError(f"--follow '{folder}' is not a folder")
    if output.suffix.lower() != ".parquet":
        raise MovingForceError(f"-o '{output}': a followed site writes a Parquet dataset "
                               "(a folder): give a name ending in .parquet")
    if output.exists() and not output.is_dir():
        raise MovingForceError(f"-o '{output}' is a file: a followed site writes a Parquet "
                               "dataset folder; give a new name or an earlier run's dataset")
    if output.resolve().parent == folder.resolve():
        raise MovingForceError(f"-o '{output}' lies in the folder watched, '{folder}': its "
                               "parts would be taken for records; write it elsewhere")
    if not settle >= 0:
        raise MovingForceError(f"settle must be >= 0 s, got {settle}")
    if scenario.axle_sensors is None:
        require_deck_detectors(scenario, "follow")
        scenario.require_kinematics("process without [axle_sensors] (its matched filter)")
    settings = {"method": method, "lowpass": lowpass, "options": dict(options or {}),
                "group_spacing": group_spacing}
    if refine_kinematics:
        settings["refine_kinematics"] = True
    get_method(method).resolve_options(settings["options"])
    output.mkdir(parents=True, exist_ok=True)
    for leftover in output.glob(".part-*"):  # a part being written when a run was killed
        leftover.unlink(missing_ok=True)
    say = log or LOG.info
    warn = log or LOG.warning
    state = FollowState.load(output)
    say(f"watching '{folder}' (settle {settle:g} s), weighing into '{output}'; Ctrl-C or "
        "SIGTERM stops")
    if state.done or state.bad:
        say(f"resuming: {len(state.done)} files done, {len(state.bad)} bad, next vehicle "
            f"{state.next_vehicle}")
    watcher = Watcher(folder, settle)
    pause = min(1.0, settle / 2) if poll is None else poll
    stop = stop or (lambda: False)
    changed: set[str] = set()
    try:
        while not stop():
            for path in watcher.complete():
                if stop():
                    break
                name = path.name
                try:
                    key = file_key(path)
                except OSError:
                    continue
                if name in state.done:
                    # weighed once: never again (its vehicles are in the table), even if
                    # the logger rewrote it
                    if state.done[name].get("key") not in (key, None) and name not in changed:
                        changed.add(name)
                        warn(f"{name} changed after it was weighed: not weighed again "
                             f"(its vehicles are in {state.done[name]['part']})")
                    continue
                if state.bad.get(name, {}).get("key") == key:
                    continue
                _weigh(scenario, path, key, output, state, settings, chunk_samples, say, warn)
            if not stop():
                clock.sleep(pause)
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM through the CLI: the file in hand dropped
        raise FollowStopped(f"follow stopped: {len(state.done)} files weighed "
                            f"({state.next_vehicle - 1} vehicles), {len(state.bad)} bad, in "
                            f"'{output}'; run the same command to resume") from None
    return state


def _weigh(scenario, path, key, output, state, settings, chunk_samples, say, warn) -> None:
    """Weigh one file into its part and the state; a bad file is remembered and skipped."""
    started = clock.monotonic()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MovingForceWarning)
            jobs = plan_records(scenario, [path])
            job = jobs[0]
            rows = process_record(scenario, job, settings, chunk_samples=chunk_samples,
                                  progress=False)
        stamped = any(isinstance(row.get("entry_time"), str) for row in rows)
        if rows and state.stamped is not None and stamped != state.stamped:
            raise RecordError(f"'{path.name}' has {'timestamps' if stamped else 'float seconds'}"
                              f", the files before it "
                              f"{'timestamps' if state.stamped else 'float seconds'}")
    except MovingForceError as error:
        state.bad[path.name] = {"key": key, "error": str(error)}
        state.save(output)
        warn(f"skipped {path.name}: {error}")
        return
    except Exception as error:  # noqa: BLE001 - a file the readers choke on otherwise:
        # a live site keeps running; the file is named with the error's kind
        message = f"{type(error).__name__}: {error}"
        state.bad[path.name] = {"key": key, "error": message}
        state.save(output)
        warn(f"skipped {path.name}: {message}")
        return
    for warning in caught:
        warn(f"{path.name}: {warning.message}")
    first = state.next_vehicle
    following = number_vehicles(rows, first)
    number = state.parts + 1
    stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in path.stem)[:60]
    part = output / f"part-{number:06d}-{stem}.parquet"
    if rows:
        state.stamped = stamped if state.stamped is None else state.stamped
    write_part(part, rows, bool(state.stamped), {"file": path.name, "key": key})
    state.parts = number
    state.next_vehicle = following
    state.done[path.name] = {"key": key, "part": part.name, "vehicles": following - first}
    state.bad.pop(path.name, None)
    state.save(output)
    numbers = f" ({first}-{following - 1})" if following - first > 1 else \
        (f" ({first})" if following > first else "")
    say(f"{path.name}: {following - first} vehicles{numbers} in "
        f"{clock.monotonic() - started:.1f} s -> {part.name}")


def write_part(part: Path, rows: list[dict], stamped: bool, source: dict) -> None:
    """Write one part of the dataset (the fixed schema; ``source``, the input file's name and
    key, in its Parquet metadata, by which a part the state does not name yet is adopted):
    written under a hidden name that readers skip, then renamed."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = _schema()
    if stamped:
        schema = schema.set(schema.get_field_index("entry_time"),
                            pa.field("entry_time", pa.string()))
    schema = schema.with_metadata({"movingforce": json.dumps(source)})
    table = pa.Table.from_pylist([{c: _plain(row.get(c)) for c in VEHICLE_COLUMNS}
                                  for row in rows], schema=schema)
    hidden = part.with_name("." + part.name)
    try:
        pq.write_table(table, hidden)
        os.replace(hidden, part)
    finally:
        hidden.unlink(missing_ok=True)


class FollowStopped(KeyboardInterrupt):
    """follow stopped by Ctrl-C (or SIGTERM through the CLI); its message says what was kept."""
