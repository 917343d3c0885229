"""The public :func:`identify`: the frame (:func:`frame.identify_record`) with the kinematics
around it - found from the record first when not given, refined when asked, checked against
the record after.

The kinematics module fits the smoother through the frame, so the composition lives here,
above both, rather than inside the frame.
"""

from __future__ import annotations

import warnings

from ..errors import IdentificationError, MovingForceWarning
from ..formats.frames import is_frame
from ..formats.recordio import check_magnitudes, read_record
from ..model.measure import Record
from ..scenario import Scenario, warn_undersampled
from .axle_finding import estimate_layouts
from .frame import Identification, identify_record, wants_windows
from .kinematic_search import find_kinematics
from .kinematics import kinematic_findings
from .kinematics import refine_kinematics as refine
from .lanes import find_lane, wheel_loads
from .registry import DEFAULT_METHOD, get_method
from .sensor_checks import keep_gauges, screen_gauges
from .signal_conditioning import condition_record, conditioning_warnings
from .weights import DEFAULT_GROUP_SPACING


def identify(
    scenario: Scenario,
    record: Record,
    method: str = DEFAULT_METHOD,
    lowpass="default",
    *,
    filter_target: str = "responses",
    group_spacing: float = DEFAULT_GROUP_SPACING,
    options: dict | None = None,
    refine_kinematics: bool = False,
    check_kinematics: bool | None = None,
    windowed: bool | None = None,
    condition: bool = True,
    held_levels: dict | None = None,
    find_lanes: bool = False,
    **method_options,
) -> Identification:
    """Identify the axle forces of the scenario's vehicles from a record.

    Parameters
    ----------
    scenario, record, method, lowpass, filter_target, group_spacing, options, windowed,
    held_levels, **method_options
        As :func:`movingforce.identification.frame.identify_record` (its docstring lists them,
        with units); ``record`` may also be a pandas DataFrame (a ``time`` column, s or
        timestamps, and one column per sensor), read by
        :func:`movingforce.formats.recordio.read_record`.
    refine_kinematics : bool
        First estimate speed, entry time and axle spacings of every vehicle from the record
        (maximum likelihood around the given values, identify.kinematics.refine_kinematics)
        and identify with them; the estimates are in ``details["kinematics"]``.

        A speed or entry time the scenario does not give (``VehicleSpec.unknown``) is always
        estimated first, whatever this switch (identify.kinematic_search.find_kinematics: a
        global search, then maximum likelihood), and reported the same way with its search
        under ``details["kinematics"]["search"]``; with the switch the spacings and the
        given values are refined too. An estimate at the limit of its search adds a
        "suspect" finding to ``details["checks"]``.
    check_kinematics : bool, optional
        Test the given kinematics against the record (identify.kinematics.kinematic_findings)
        and add what is suspect to ``details["checks"]``. Default: for the smoother, without
        a low-pass on the responses, without ``refine_kinematics`` and when the record is
        identified at once (a windowed identification is not checked here; ``process``
        checks every window). Both judge the unfiltered record with the smoother's likelihood,
        whatever the method.
    condition : bool
        First condition the record as the scenario's ``[record]`` keys say
        (:func:`~movingforce.identification.signal_conditioning.condition_record`: irregular
        time steps resampled, ``notch`` lines removed, each gauge's zero offset and drift
        removed), once, before the kinematics and the method see it; the report is in
        ``details["conditioning"]``. False: the record is taken as it is (uniformly sampled).
    find_lanes : bool
        On a deck with ``[[lanes]]``: first find every vehicle's lane and transverse offset
        (m from the lane centre) from the transverse distribution of the response
        (:func:`movingforce.identification.lanes.find_lane`; the given lane and offset are not
        used), and identify there; ``details["vehicles"]`` then gives each vehicle's
        ``transverse_offset``, its ``transverse_offset_std`` and the ``lane_misfits``.

    Returns
    -------
    Identification
    """
    _check_switches(refine_kinematics=refine_kinematics, check_kinematics=check_kinematics,
                    condition=condition, find_lanes=find_lanes)
    spec = get_method(method)
    settings = spec.resolve_options({**(options or {}), **method_options})
    if is_frame(record):  # a pandas DataFrame: read as a record file is (recordio)
        record = read_record(record, scenario)
    check_magnitudes(record.values, record.names, "record")
    interval = float(record.time[1] - record.time[0]) if len(record.time) > 1 else 0.0
    if interval > 0:
        warn_undersampled(scenario, 1.0 / interval, "the record")
    at_rest = settings.get("at_rest")
    conditioning = None
    report = found = layouts = None
    if any("axle_offsets" in v.unknown for v in scenario.vehicles):
        # no layout given: axles, spacings, speed and entry time from the record first
        scenario, layouts = estimate_layouts(scenario, record)
    if scenario.unknown_kinematics:  # found from the record, conditioned with them
        found = find_kinematics(scenario, record, refine_spacings=refine_kinematics,
                                at_rest=at_rest, group_spacing=group_spacing,
                                condition=condition)
        scenario = scenario.with_changes(vehicles=found.vehicles)
        record, conditioning, report = found.record, found.conditioning, found.report
    elif condition:
        # a record identified window by window keeps the memory of a window: its baseline
        # then comes from its quiet stretches only, never from one constant-load fit of
        # every vehicle at once
        in_windows = len(scenario.vehicles) > 1 and wants_windows(scenario, record, windowed)
        record, conditioning = condition_record(scenario, record, at_rest=at_rest,
                                                with_loads=not in_windows)
    if conditioning is not None:
        for note in conditioning_warnings(conditioning, scenario.record.notch):
            warnings.warn(note, MovingForceWarning, stacklevel=2)
    # the gauges the conditioning judged, on this record and scenario (not once either moves)
    faults = conditioning.faults if conditioning is not None and found is None else None
    if refine_kinematics and found is None:
        with warnings.catch_warnings():  # the frame says them, once, below
            warnings.simplefilter("ignore", MovingForceWarning)
            screening = screen_gauges(scenario, record)  # judge the live gauges only
            refined, report = refine(screening.scenario, screening.record, at_rest=at_rest,
                                     group_spacing=group_spacing)
        scenario = scenario.with_changes(vehicles=refined.vehicles)
        faults = None
    fits = {}
    if find_lanes:
        for index in range(len(scenario.vehicles)):
            fits[index] = find_lane(scenario, record, index)
            scenario = fits[index].scenario
        faults = None
    try:
        result = identify_record(scenario, record, method, lowpass, filter_target=filter_target,
                                 group_spacing=group_spacing, options=settings,
                                 windowed=windowed, held_levels=held_levels, faults=faults)
    except IdentificationError as error:
        if not (found and found.findings):
            raise
        # kinematics found at the limit of their search: say so with what failed
        raise IdentificationError(f"{error} ({found.findings[0]['message']})") from None
    _report_estimates(result, found, report, layouts)
    if conditioning is not None:
        result.details["conditioning"] = conditioning.summary()
    filtered = result.lowpass_hz is not None and result.lowpass_target == "responses"
    if check_kinematics is None:
        check_kinematics = (spec.name == "smoother" and report is None and layouts is None
                            and not filtered
                            and "windows" not in result.details)
    if check_kinematics:
        _check_kinematics(scenario, record, result, spec.name, at_rest, group_spacing)
    if len(scenario.vehicles) > 1 or any(v.lane is not None for v in scenario.vehicles):
        wheels = None
        if all(v.wheel_lines is not None for v in scenario.vehicles):
            wheels = wheel_loads(*_kept_gauges(scenario, record, result), result.axle_weights)
        result.details["vehicles"] = vehicle_weights(scenario, result.axle_weights, fits,
                                                     wheels)
    return result


def _kept_gauges(scenario: Scenario, record: Record, result):
    """The scenario and record with the gauges the frame kept (it leaves out dead, stuck and
    flat ones: ``details["dropped_gauges"]``)."""
    if not result.details.get("dropped_gauges"):
        return scenario, record
    names = list(scenario.sensors.names)
    return keep_gauges(scenario, record, [names.index(n) for n in result.sensor_names])


def _check_kinematics(scenario: Scenario, record: Record, result, method: str, at_rest,
                      group_spacing: float) -> None:
    """The kinematics check (identification.kinematics) on the gauges the frame kept; its
    findings go into the result's checks and are warned of."""
    scenario, record = _kept_gauges(scenario, record, result)
    findings = kinematic_findings(scenario, record, result if method == "smoother" else None,
                                  at_rest=at_rest, group_spacing=group_spacing)
    if findings:
        result.details.setdefault("checks", []).extend(findings)
    for item in findings:
        warnings.warn(item["message"], MovingForceWarning, stacklevel=3)


def vehicle_weights(scenario: Scenario, axle_weights, fits=None, wheels=None) -> list[dict]:
    """One entry per vehicle of the scenario, in order: its number (from 1), lane (None off
    a deck), direction, axle weights and gross weight (N) from the identified ``axle_weights``
    (all vehicles' axles in order), what ``fits`` ({index: LaneFit}) found of its lane, and
    its axles' ``wheel_loads`` from ``wheels`` (all axles in order, as
    :func:`movingforce.identification.lanes.wheel_loads` gives them)."""
    out, first = [], 0
    for index, vehicle in enumerate(scenario.vehicles):
        weights = [float(w) for w in axle_weights[first:first + vehicle.layout.axles]]
        entry = {"vehicle": index + 1, "lane": vehicle.lane,
                 "direction": vehicle.layout.direction, "axle_weights": weights,
                 "gross_weight": float(sum(weights))}
        if wheels is not None:
            entry["wheel_loads"] = list(wheels[first:first + vehicle.layout.axles])
        first += vehicle.layout.axles
        if fits and index in fits:
            entry.update(fits[index].summary())
        out.append(entry)
    return out


def _check_switches(**switches) -> None:
    """IdentificationError for a switch of :func:`identify` that is not true or false
    (``check_kinematics`` may also be None)."""
    for name, value in switches.items():
        if name == "check_kinematics" and value is None:
            continue
        if not isinstance(value, bool):
            allowed = "true, false or None" if name == "check_kinematics" else "true or false"
            raise IdentificationError(f"{name} must be {allowed}, got {value!r}")


def _report_estimates(result, found, report, layouts) -> None:
    """Put the kinematics estimated from the record (found, refined, or whole layouts) into
    ``result.details["kinematics"]``, and their findings into its checks and warnings."""
    if report is not None:
        result.details["kinematics"] = found.summary() if found else report.summary()
        limits = list(found.findings) if found else report.findings()
        if limits:
            result.details.setdefault("checks", []).extend(limits)
        for item in limits:
            warnings.warn(item["message"], MovingForceWarning, stacklevel=3)
    if layouts is not None:
        kinematics = result.details.get("kinematics")
        mine = layouts.summary()
        if kinematics:  # other vehicles' kinematics found too
            mine["parameters"] = kinematics.get("parameters", []) + mine["parameters"]
            mine = {**kinematics, **mine}
        result.details["kinematics"] = mine
        for item in layouts.findings():
            result.details.setdefault("checks", []).append(item)
            warnings.warn(item["message"], MovingForceWarning, stacklevel=3)
