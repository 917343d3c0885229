"""COST 323 accuracy classes of a weigh-in-motion system, from measured and reference vehicles.

The European specification on weigh-in-motion of road vehicles (COST 323 Management Committee,
version 3.0, August 1999; published as Appendix 1 of Jacob, OBrien & Jehaes (eds.), 2002,
*Weigh-in-Motion of Road Vehicles: Final Report of the COST 323 Action*, LCPC, Paris) classes a
system by the width ``delta`` of a centred confidence interval ``[-delta, +delta]`` (relative
errors, percent) that must hold a minimum share ``pi0`` of the measurements.

Sources of the numbers below
----------------------------
The specification's own pages were not available when this module was written; the numbers come
from the COST 323 accuracy-class calculation spreadsheet, read through a public Python port of
its cell formulas, and are cross-checked where a second source existed.

``TOLERANCES``
    the specification's accuracy-class table (tolerance delta of the confidence interval, in
    percent, by criterion and class). Weight rows: the spreadsheet's piecewise-linear
    conversions between criteria pass exactly through group of axles 7/10/13/18/23/28, single
    axle 8/11/15/20/25/30 and axle of a group 10/14/20/25/30/35 for gross weight
    5/7/10/15/20/25. Speed and inter-axle distance (2/3/4/6/8/10) are the table's rows as
    recalled, with no second source (the spreadsheet has no such rows); the table has no
    total-length row.
``min_confidence`` (pi0)
    the spreadsheet's closed form of the minimum confidence level::

        pi0 = 2 Phi(u_inf / k_env - t_{n-1, 1-alpha/2} / sqrt(n)) - 1,   alpha = 5 %

    with u_inf = 2.675 (r1, full repeatability), 2.36 (r2, extended repeatability), 2.155
    (RR1, limited reproducibility), 2.0 (RR2, full reproducibility) and k_env = 1, 1.05, 1.1
    for environments I (excellent), II (good), III (acceptable). It gives 95.0, 90.0, 85.0 and
    80.1 % at n = 10 in environment I, and for r1 the row 95.0, 97.3, 97.9, 98.4, 98.7, 99.25 %
    (n = 10, 20, 30, 60, 120, infinity), which agrees within 0.1 with the specification's
    table as recalled; as n -> infinity, pi0 -> 2 Phi(u_inf / k_env) - 1.
``confidence_level`` (pi)
    the spreadsheet's estimate of the confidence level of ``[-delta, +delta]`` from a sample of
    n relative errors with mean m and standard deviation s: Student's t with n - 1 degrees of
    freedom, the mean moved by its own 95 % uncertainty::

        pi = F_{n-1}(u1) + F_{n-1}(u2) - 1,
        u1 = (delta - m) / s - t_{n-1, 0.975} / sqrt(n),
        u2 = (delta + m) / s - t_{n-1, 0.975} / sqrt(n).

A criterion passes a class when pi(delta of the class) >= pi0; its class is the best it passes
and the system's class the worst over the assessed criteria (E: not even D(25)). ``delta_min``
(the spreadsheet's retry at a wider tolerance) is the smallest delta with pi(delta) = pi0: the
criterion is in the first class whose tolerance is at least ``delta_min``.

``MIN_SAMPLE``
    the specification tables pi0 from n = 10 (its columns n = 10, 20, 30, 60, 120, infinity;
    the share required "is a function of the test conditions and the number of test runs",
    Jacob, OBrien & Newton 2000, Heavy Vehicle Systems 7(2/3)): a criterion with fewer values
    is not classed, and the system is given no class while any criterion that has values has
    fewer than 10 (the formulas' pi0 falls to 15 % at n = 3 and below zero at n = 2, where a
    class would mean nothing). ``accuracy_class(..., min_sample=2)`` evaluates the closed
    forms on smaller samples, for study.
Not modelled: the reduced tolerances of an initial verification, and the specification's domain
of use (gross weights above 3.5 t, axle loads above 1 t).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import MovingForceError, RecordError
from ..formats.csv_tables import list_cell, number_cell
from ..formats.frames import rows_frame
from ..formats.paths import check_input

#: The accuracy classes, best first; a criterion that misses D(25) is class E.
CLASSES = ("A(5)", "B+(7)", "B(10)", "C(15)", "D+(20)", "D(25)")
WORST_CLASS = "E"

#: Tolerance delta (percent) of every criterion in each class of ``CLASSES`` (see the module
#: docstring for the source).
TOLERANCES = {
    "gross_weight": (5.0, 7.0, 10.0, 15.0, 20.0, 25.0),
    "group_of_axles": (7.0, 10.0, 13.0, 18.0, 23.0, 28.0),
    "single_axle": (8.0, 11.0, 15.0, 20.0, 25.0, 30.0),
    "axle_of_group": (10.0, 14.0, 20.0, 25.0, 30.0, 35.0),
    "speed": (2.0, 3.0, 4.0, 6.0, 8.0, 10.0),
    "axle_spacing": (2.0, 3.0, 4.0, 6.0, 8.0, 10.0),
}
CRITERIA = tuple(TOLERANCES)

#: Test conditions: the normal quantile of the population confidence level in environment I.
CONDITIONS = {"r1": 2.675, "r2": 2.36, "RR1": 2.155, "RR2": 2.0}
#: Environments: the factor dividing that quantile.
ENVIRONMENTS = {"I": 1.0, "II": 1.05, "III": 1.1}
#: Risk of the specification's Student-t bounds (two-sided 95 %).
ALPHA = 0.05

#: Fewest values of a criterion the specification classes (its pi0 table starts at n = 10).
MIN_SAMPLE = 10

_WEIGHT_CRITERIA = ("gross_weight", "group_of_axles", "single_axle", "axle_of_group")


def _conditions(conditions: str) -> str:
    by_case = {name.lower(): name for name in CONDITIONS}
    key = by_case.get(str(conditions).strip().lower())
    if key is None:
        raise MovingForceError(f"unknown test conditions {conditions!r}: use one of "
                               f"{', '.join(CONDITIONS)}")
    return key


def _environment(environment: str) -> str:
    key = str(environment).strip().upper()
    if key not in ENVIRONMENTS:
        raise MovingForceError(f"unknown environment {environment!r}: use one of "
                               f"{', '.join(ENVIRONMENTS)}")
    return key


def _mean_allowance(n: int) -> float:
    """t_{n-1, 1-alpha/2} / sqrt(n): the half-width of the mean's confidence interval in s."""
    from scipy import stats
    return float(stats.t.ppf(1 - ALPHA / 2, n - 1) / math.sqrt(n))


def min_confidence(n: int, conditions: str = "r2", environment: str = "II") -> float:
    """Minimum confidence level pi0 (percent) the specification requires of n values.

    Parameters
    ----------
    n : int
        Number of values of the criterion (vehicles, axles, groups, ...), at least 2.
    conditions : {"r1", "r2", "RR1", "RR2"}
        Test conditions: full / extended repeatability, limited / full reproducibility.
    environment : {"I", "II", "III"}
        Site environment: excellent, good, acceptable.

    Returns
    -------
    float
        pi0 in percent; it rises with n towards ``2 Phi(u_inf / k_env) - 1``.
    """
    from scipy import stats
    if int(n) != n or n < 2:
        raise MovingForceError(f"n must be an integer of at least 2, got {n!r}")
    u = CONDITIONS[_conditions(conditions)] / ENVIRONMENTS[_environment(environment)]
    return 100.0 * (2.0 * stats.norm.cdf(u - _mean_allowance(int(n))) - 1.0)


def confidence_level(mean: float, std: float, n: int, delta) -> np.ndarray | float:
    """Confidence level pi (percent) of the interval [-delta, +delta] for a sample of errors.

    Parameters
    ----------
    mean, std : float
        Sample mean and standard deviation (ddof = 1) of the relative errors, percent.
    n : int
        Sample size, at least 2.
    delta : float or array_like
        Half-width(s) of the centred interval, percent.

    Returns
    -------
    float or numpy.ndarray
        pi in percent, the specification's Student-t estimate (module docstring); a sample with
        no scatter (std = 0) gives 100 where ``|mean| <= delta`` and 0 elsewhere.
    """
    from scipy import stats
    if int(n) != n or n < 2:
        raise MovingForceError(f"n must be an integer of at least 2, got {n!r}")
    if not (np.isfinite(mean) and np.isfinite(std)) or std < 0:
        raise MovingForceError(f"mean and std must be finite and std >= 0, got {mean}, {std}")
    delta = np.asarray(delta, dtype=float)
    if std == 0:
        level = np.where(abs(mean) <= delta, 100.0, 0.0)
    else:
        shift = _mean_allowance(int(n))
        # survival functions keep the digits when pi is close to 100 %
        level = 100.0 * (1.0 - stats.t.sf((delta - mean) / std - shift, n - 1)
                         - stats.t.sf((delta + mean) / std - shift, n - 1))
    return float(level) if level.ndim == 0 else level


def delta_min(mean: float, std: float, n: int, pi0: float) -> float:
    """Smallest tolerance delta (percent) with ``confidence_level(mean, std, n, delta) >= pi0``.

    pi rises with delta, so the root of ``pi(delta) = pi0`` is unique; 0 when pi0 is already met
    at delta = 0 (only possible for the degenerate pi0 of n <= 3), ``|mean|`` when std = 0.
    """
    from scipy import optimize
    if std == 0:
        return abs(float(mean))

    def excess(delta):
        return confidence_level(mean, std, n, delta) - pi0

    if excess(0.0) >= 0:
        return 0.0
    high = abs(mean) + std * (_mean_allowance(int(n)) + 10.0)
    while excess(high) < 0:
        high *= 2.0
    return float(optimize.brentq(excess, 0.0, high, xtol=1e-12, rtol=1e-12))


@dataclass(frozen=True)
class CriterionResult:
    """One criterion of a COST 323 assessment (all values in percent).

    Attributes
    ----------
    n : int
        Number of values.
    mean, std : float
        Mean and standard deviation (ddof = 1) of the relative errors; NaN when not assessed.
    klass : str or None
        Best class passed (``CLASSES`` or ``"E"``); None when fewer than the minimum sample
        (:data:`MIN_SAMPLE`, or the ``min_sample`` given).
    pi : float
        Confidence level at the tolerance of ``klass`` (for E: at the D(25) tolerance).
    pi0 : float
        Minimum confidence level required for n values.
    delta_min : float
        Smallest tolerance meeting pi0.
    """

    n: int
    mean: float = math.nan
    std: float = math.nan
    klass: str | None = None
    pi: float = math.nan
    pi0: float = math.nan
    delta_min: float = math.nan
    needed: int = 0

    @property
    def assessed(self) -> bool:
        """True when the criterion had at least the minimum sample of values."""
        return self.klass is not None

    @property
    def short(self) -> int:
        """How many more values the criterion needs to be classed (0: none, or no values)."""
        return max(0, self.needed - self.n) if self.n else 0

    def to_dict(self) -> dict:
        """JSON-ready ``{"n", "mean", "std", "class", "pi", "pi0"}``; None where not assessed."""

        def number(value):
            return float(value) if self.assessed else None

        return {"n": int(self.n), "mean": number(self.mean), "std": number(self.std),
                "class": self.klass, "pi": number(self.pi), "pi0": number(self.pi0)}


@dataclass(frozen=True)
class AccuracyResult:
    """A COST 323 assessment: the system's class and every criterion's result.

    Attributes
    ----------
    conditions, environment : str
        Test conditions (r1, r2, RR1, RR2) and environment (I, II, III) used.
    klass : str or None
        Worst class over the assessed criteria; None when no criterion could be assessed.
    criteria : dict[str, CriterionResult]
        By criterion name (see ``CRITERIA``), in the order given.
    unweighed : tuple[str, ...]
        Reference vehicles the measured table did not weigh (left out of every weight
        criterion), when the errors came from :func:`relative_errors`.
    lanes : LaneComparison or None
        The measured lanes against the reference's, when both tables have a ``lane`` column
        (:func:`relative_errors`); not part of the class.
    """

    conditions: str
    environment: str
    klass: str | None
    criteria: dict[str, CriterionResult]
    unweighed: tuple[str, ...] = field(default=())
    lanes: LaneComparison | None = None

    def to_dataframe(self):
        """The criteria as a pandas DataFrame: one row per criterion (the index), columns
        ``n``, ``mean``, ``std`` (percent), ``class``, ``pi``, ``pi0`` (percent) as in
        :meth:`to_dict`'s ``criteria``; the system's class is ``self.klass``."""
        return rows_frame([{"criterion": name, **result.to_dict()}
                           for name, result in self.criteria.items()],
                          ("criterion", "n", "mean", "std", "class", "pi", "pi0"),
                          "AccuracyResult.to_dataframe()", index="criterion")

    @property
    def shortfall(self) -> dict[str, tuple[int, int]]:
        """``{criterion: (values, more needed)}`` of the criteria too small to be classed; the
        system has no class while this is not empty."""
        return {name: (c.n, c.short) for name, c in self.criteria.items() if c.short}

    def to_dict(self) -> dict:
        """JSON-ready ``{"conditions", "environment", "class", "criteria": {name: {...}}}``."""
        return {"conditions": self.conditions, "environment": self.environment,
                "class": self.klass,
                "criteria": {name: result.to_dict() for name, result in self.criteria.items()}}


@dataclass(frozen=True)
class LaneComparison:
    """The lanes of a measured table against the reference's (a deck's ``process`` table).

    Attributes
    ----------
    compared : int
        Reference vehicles with a lane whose measured row gives one too.
    wrong : tuple[tuple[str, str, str], ...]
        (vehicle, measured lane, reference lane) of those in another lane than the reference's.
    unplaced : tuple[str, ...]
        Reference vehicles with a lane whose measured row gives none (not placed in a lane).
    """

    compared: int
    wrong: tuple[tuple[str, str, str], ...] = ()
    unplaced: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """JSON-ready ``{"compared", "wrong": [{"vehicle", "lane", "reference_lane"}],
        "unplaced"}``."""
        return {"compared": self.compared,
                "wrong": [{"vehicle": v, "lane": lane, "reference_lane": true}
                          for v, lane, true in self.wrong],
                "unplaced": list(self.unplaced)}


class VehicleErrors(dict):
    """``dict[criterion, numpy.ndarray]`` of relative errors (percent), plus ``unweighed``: the
    reference vehicles whose measured row has no axle weights, and ``lanes``: the
    :class:`LaneComparison` when both tables have a ``lane`` column (else None)."""

    def __init__(self, errors: dict, unweighed=(), lanes: LaneComparison | None = None):
        super().__init__(errors)
        self.unweighed = tuple(unweighed)
        self.lanes = lanes


def _assess(name: str, values, pi0_of, min_sample: int) -> CriterionResult:
    values = np.asarray(values, dtype=float).ravel()
    if not np.all(np.isfinite(values)):
        raise MovingForceError(f"the errors of '{name}' contain NaN or infinite values")
    n = values.size
    if n < min_sample:
        return CriterionResult(n=n, needed=min_sample)
    mean, std = float(values.mean()), float(values.std(ddof=1))
    pi0 = pi0_of(n)
    tolerances = np.array(TOLERANCES[name])
    levels = np.atleast_1d(confidence_level(mean, std, n, tolerances))
    passed = np.flatnonzero(levels >= pi0)
    best = int(passed[0]) if passed.size else len(CLASSES)
    klass = CLASSES[best] if best < len(CLASSES) else WORST_CLASS
    return CriterionResult(n=n, mean=mean, std=std, klass=klass,
                           pi=float(levels[min(best, len(CLASSES) - 1)]), pi0=pi0,
                           delta_min=delta_min(mean, std, n, pi0))


def _rank(klass: str) -> int:
    return CLASSES.index(klass) if klass in CLASSES else len(CLASSES)


def accuracy_class(errors_by_criterion: dict, conditions: str = "r2",
                   environment: str = "II", *, min_sample: int = MIN_SAMPLE) -> AccuracyResult:
    """Classify a system from its relative errors, criterion by criterion.

    Parameters
    ----------
    errors_by_criterion : dict[str, array_like]
        Relative errors (measured - reference) / reference in percent, keyed by criterion names
        of ``CRITERIA`` (any subset), e.g. the output of :func:`relative_errors`.
    conditions : {"r1", "r2", "RR1", "RR2"}
        Test conditions (case-insensitive).
    environment : {"I", "II", "III"}
        Site environment.
    min_sample : int
        Fewest values a criterion is classed from (default :data:`MIN_SAMPLE`, the
        specification's; at least 2, the fewest with a standard deviation).

    Returns
    -------
    AccuracyResult
        Each criterion's class and the system's (the worst). A criterion with fewer values
        than ``min_sample`` is not classed; while one that has values is (``shortfall``), the
        system has no class either.
    """
    if int(min_sample) != min_sample or min_sample < 2:
        raise MovingForceError(f"min_sample must be a whole number of at least 2, got "
                               f"{min_sample!r}")
    conditions, environment = _conditions(conditions), _environment(environment)
    unknown = [name for name in errors_by_criterion if name not in TOLERANCES]
    if unknown:
        raise MovingForceError(f"unknown criterion '{unknown[0]}': use {', '.join(CRITERIA)}")
    criteria = {name: _assess(name, values,
                              lambda n: min_confidence(n, conditions, environment),
                              int(min_sample))
                for name, values in errors_by_criterion.items()}
    assessed = [result.klass for result in criteria.values() if result.assessed]
    short = any(result.short for result in criteria.values())
    klass = max(assessed, key=_rank) if assessed and not short else None
    return AccuracyResult(conditions, environment, klass, criteria,
                          tuple(getattr(errors_by_criterion, "unweighed", ())),
                          getattr(errors_by_criterion, "lanes", None))


# ---------------------------------------------------------------------------------------------
# vehicle tables


def _name(value) -> str | None:
    """A vehicle's or lane's name as text, None when empty: "7", "7.0" and 7 name the same."""
    text = str(value).strip() if value is not None else ""
    if not text or text.lower() == "nan":
        return None
    try:
        number = float(text)
    except ValueError:
        return text
    return str(int(number)) if number.is_integer() else text


def _vehicle_id(value, where: str) -> str:
    name = _name(value)
    if name is None:
        raise RecordError(f"{where}: the vehicle column is empty")
    return name


def _normalise(row: dict, where: str) -> dict:
    if "vehicle" not in row:
        raise RecordError(f"{where}: no 'vehicle' column")
    vehicle = _vehicle_id(row["vehicle"], where)
    where = row.get("where", where)
    if "(vehicle" not in where:
        where = f"{where} (vehicle {vehicle})"
    weights = list_cell(row.get("axle_weights"), "axle_weights", where)
    if weights is not None and weights.size == 0:
        raise RecordError(f"{where}: axle_weights is an empty list")
    # "lane" only where the table has the column: lanes are compared when both tables do
    return {"vehicle": vehicle, "where": where,
            "gross_weight": number_cell(row.get("gross_weight"), "gross_weight", where),
            "axle_weights": weights,
            "axle_spacings": list_cell(row.get("axle_spacings"), "axle_spacings", where),
            "speed": number_cell(row.get("speed"), "speed", where),
            **({"lane": _name(row["lane"])} if "lane" in row else {})}


def read_vehicle_table(path) -> list[dict]:
    """Read a per-vehicle table (CSV, as ``process`` writes it).

    Columns used: ``vehicle`` and ``axle_weights`` (required), ``gross_weight`` (N, default the
    sum of the axle weights), ``axle_spacings`` (JSON list, m), ``speed`` (m/s) and ``lane``
    (a deck's lane name); others are ignored. Empty cells (and ``nan``) mean "not measured".

    Parameters
    ----------
    path : str or Path
        CSV file.

    Returns
    -------
    list[dict]
        One dict per row: ``vehicle`` (str), ``gross_weight`` and ``speed`` (float or None),
        ``axle_weights`` and ``axle_spacings`` (numpy arrays or None), ``where`` (the file
        and row, for messages) and, when the table has the column, ``lane`` (str or None).

    Raises
    ------
    RecordError
        Unreadable file, missing ``vehicle``/``axle_weights`` column, duplicate vehicle, or a
        malformed cell (the message names the row).
    """
    path = check_input(path, error=RecordError)
    try:
        with path.open(newline="") as handle:
            reader = csv.DictReader(handle)
            columns = reader.fieldnames or []
            for required in ("vehicle", "axle_weights"):
                if required not in columns:
                    raise RecordError(f"'{path}' has no '{required}' column")
            rows = [_normalise(row, f"'{path}' row {line}")
                    for line, row in enumerate(reader, start=2)]
    except OSError as error:
        raise RecordError(f"cannot read '{path}': {error.strerror}") from None
    except UnicodeDecodeError:
        raise RecordError(f"'{path}' is not a text CSV file") from None
    _index(rows, f"'{path}'")
    return rows


def _index(rows, table: str) -> dict[str, dict]:
    index: dict[str, dict] = {}
    for number, row in enumerate(rows, start=1):
        row = _normalise(row, f"{table} row {number}")
        if row["vehicle"] in index:
            raise RecordError(f"{table}: vehicle {row['vehicle']} appears twice")
        index[row["vehicle"]] = row
    return index


def axle_groups(spacings, group_spacing: float = 2.5) -> list[list[int]]:
    """Axle groups of one vehicle: runs of axles less than ``group_spacing`` apart.

    Parameters
    ----------
    spacings : array_like
        The k - 1 spacings between consecutive axles, m.
    group_spacing : float
        Axles closer than this (m) belong to the same group.

    Returns
    -------
    list[list[int]]
        Axle numbers (from 1 = front, as in every output) of every group of two axles or
        more, front to back.
    """
    groups: list[list[int]] = []
    current = [1]
    for axle, spacing in enumerate(np.asarray(spacings, dtype=float), start=2):
        if spacing < group_spacing:
            current.append(axle)
            continue
        if len(current) > 1:
            groups.append(current)
        current = [axle]
    if len(current) > 1:
        groups.append(current)
    return groups


def _relative(measured, reference, what: str, where: str) -> np.ndarray:
    reference = np.asarray(reference, dtype=float)
    if np.any(reference <= 0):
        raise RecordError(f"{where}: the reference {what} must be positive, got "
                          f"{reference.tolist()}")
    return 100.0 * (np.asarray(measured, dtype=float) - reference) / reference


def relative_errors(measured_rows, reference_rows, group_spacing: float = 2.5) -> VehicleErrors:
    """Relative errors (percent) of a measured vehicle table against a reference one.

    Vehicles are matched by ``vehicle``; every reference vehicle must be in the measured table
    (measured vehicles without a reference are ignored). Axles less than ``group_spacing``
    apart (by the reference spacings, else the measured ones) form a group: ``group_of_axles``
    compares the summed group weights, ``axle_of_group`` each axle of a group, ``single_axle``
    the axles in no group. ``speed`` and ``axle_spacing`` are compared for the vehicles both
    tables give them for. A measured vehicle with no axle weights (``process`` could not
    identify it) is left out of the weight criteria and listed in ``unweighed``.

    Parameters
    ----------
    measured_rows, reference_rows : list[dict]
        Rows from :func:`read_vehicle_table` (or ``process`` rows).
    group_spacing : float
        Largest spacing (m, exclusive) between two axles of a group.

    Returns
    -------
    VehicleErrors
        ``{criterion: numpy.ndarray}`` with ``gross_weight``, ``group_of_axles``,
        ``single_axle``, ``axle_of_group`` always and ``speed`` / ``axle_spacing`` when both
        tables have them; attributes ``unweighed`` and ``lanes`` (a :class:`LaneComparison` when
    both tables have a ``lane`` column: the reference vehicles with a lane, each in the
    measured lane or not; None otherwise).

    Raises
    ------
    RecordError
        A reference vehicle missing from the measured table, differing axle counts, spacings
        that do not match the axle count, non-positive reference values, or no spacings in
        either table for a vehicle with several axles.
    """
    if not group_spacing > 0:
        raise MovingForceError(f"group_spacing must be positive, got {group_spacing!r}")
    measured = _index(measured_rows, "measured table")
    reference = _index(reference_rows, "reference table")
    found: dict[str, list] = {name: [] for name in (*_WEIGHT_CRITERIA, "speed", "axle_spacing")}
    unweighed = []
    for vehicle in reference:
        if vehicle not in measured:
            raise RecordError(f"reference vehicle {vehicle} is not in the measured table")
    lanes = _compare_lanes(measured, reference)
    for vehicle, truth in reference.items():
        row, where = measured[vehicle], f"vehicle {vehicle}"
        if truth["axle_weights"] is None:
            raise RecordError(f"{truth['where']}: the reference has no axle_weights")
        axles = truth["axle_weights"].size
        if row["axle_weights"] is not None and row["axle_weights"].size != axles:
            raise RecordError(f"{where}: {row['axle_weights'].size} axles measured, {axles} "
                              "in the reference")
        for table, source in (("measured", row), ("reference", truth)):
            spacings = source["axle_spacings"]
            if spacings is not None and spacings.size != axles - 1:
                raise RecordError(f"{where}: {spacings.size} {table} axle spacings for "
                                  f"{axles} axles")
        if row["speed"] is not None and truth["speed"] is not None:
            found["speed"].append(_relative([row["speed"]], [truth["speed"]], "speed", where))
        if row["axle_spacings"] is not None and truth["axle_spacings"] is not None:
            found["axle_spacing"].append(_relative(row["axle_spacings"], truth["axle_spacings"],
                                                   "axle spacings", where))
        if row["axle_weights"] is None:
            unweighed.append(vehicle)
            continue
        spacings = truth["axle_spacings"] if truth["axle_spacings"] is not None \
            else row["axle_spacings"]
        if spacings is None and axles > 1:
            raise RecordError(f"{where}: neither table gives axle_spacings, so its axle groups "
                              "are unknown")
        groups = [[a - 1 for a in group]  # axle numbers from 1 -> indices
                  for group in axle_groups(spacings if spacings is not None else [],
                                           group_spacing)]
        in_group = np.zeros(axles, dtype=bool)
        for group in groups:
            in_group[group] = True
        weights, true_weights = row["axle_weights"], truth["axle_weights"]
        gross = row["gross_weight"] if row["gross_weight"] is not None else weights.sum()
        true_gross = truth["gross_weight"] if truth["gross_weight"] is not None \
            else true_weights.sum()
        found["gross_weight"].append(_relative([gross], [true_gross], "gross weight", where))
        found["single_axle"].append(_relative(weights[~in_group], true_weights[~in_group],
                                              "axle weights", where))
        found["axle_of_group"].append(_relative(weights[in_group], true_weights[in_group],
                                                "axle weights", where))
        found["group_of_axles"].append(_relative(
            [weights[g].sum() for g in groups], [true_weights[g].sum() for g in groups],
            "group weights", where))
    errors = {name: np.concatenate(found[name]) if found[name] else np.empty(0)
              for name in _WEIGHT_CRITERIA}
    for name in ("speed", "axle_spacing"):
        if found[name]:
            errors[name] = np.concatenate(found[name])
    return VehicleErrors(errors, unweighed, lanes)


def _compare_lanes(measured: dict, reference: dict) -> LaneComparison | None:
    """The measured lanes against the reference's (both indexed by vehicle), None unless
    both tables have a ``lane`` column."""
    if not (any("lane" in row for row in measured.values())
            and any("lane" in row for row in reference.values())):
        return None
    compared, wrong, unplaced = 0, [], []
    for vehicle, truth in reference.items():
        true = truth.get("lane")
        if true is None:
            continue
        lane = measured[vehicle].get("lane")
        if lane is None:
            unplaced.append(vehicle)
            continue
        compared += 1
        if lane != true:
            wrong.append((vehicle, lane, true))
    return LaneComparison(compared, tuple(wrong), tuple(unplaced))


def lanes_message(lanes: LaneComparison | None) -> str:
    """One line: how many vehicles are in the wrong lane (naming them), and which were not
    placed in one; empty when the lanes were not compared."""
    if lanes is None:
        return ""
    text = (f"lanes: {len(lanes.wrong)} of {lanes.compared} vehicles in the wrong lane"
            + "".join(f"{'; ' if i == 0 else ', '}vehicle {v} in lane {lane} (reference "
                      f"{true})" for i, (v, lane, true) in enumerate(lanes.wrong)))
    if lanes.unplaced:
        text += f"; no lane measured: vehicle {', '.join(lanes.unplaced)}"
    return text


# ---------------------------------------------------------------------------------------------
# report


def shortfall_message(result: AccuracyResult) -> str:
    """One line: why the system has no class (the criteria short of the minimum sample, with
    how many more values each needs); empty when none is short."""
    if not result.shortfall:
        return ""
    what = {"gross_weight": "vehicles", "group_of_axles": "axle groups",
            "single_axle": "single axles", "axle_of_group": "axles in groups",
            "speed": "speeds", "axle_spacing": "axle spacings"}
    needed = max(c.needed for c in result.criteria.values() if c.short)
    parts = [f"{name} has {n} ({more} more {what.get(name, 'values')} needed)"
             for name, (n, more) in result.shortfall.items()]
    return (f"no COST 323 class: the specification classes a criterion from at least "
            f"{needed} values; " + ", ".join(parts))


def format_accuracy(result: AccuracyResult) -> str:
    """A text table of an assessment, one line per criterion (values in percent)."""
    klass = result.klass or "not assessed"
    lines = [f"COST 323 accuracy class {klass} (test conditions {result.conditions}, "
             f"environment {result.environment})",
             f"{'criterion':<16}{'n':>6}{'mean %':>9}{'std %':>8}{'pi0 %':>8}"
             f"{'delta_min %':>13}  {'class':<8}{'pi %':>7}"]
    for name, criterion in result.criteria.items():
        if not criterion.assessed:
            why = (f"{criterion.short} more needed: COST 323 classes from "
                   f"{criterion.needed} values" if criterion.short else "no values")
            lines.append(f"{name:<16}{criterion.n:>6}   not classed ({why})")
            continue
        lines.append(f"{name:<16}{criterion.n:>6}{criterion.mean:>9.2f}{criterion.std:>8.2f}"
                     f"{criterion.pi0:>8.1f}{criterion.delta_min:>13.2f}  "
                     f"{criterion.klass:<8}{criterion.pi:>7.1f}")
    lines.append("class: the first with a tolerance >= delta_min; pi: at that tolerance (E: D(25))")
    if result.unweighed:
        lines.append("not weighed in the measured table (left out of the weight criteria): "
                     f"vehicle {', '.join(result.unweighed)}")
    if result.lanes is not None:
        lines.append(lanes_message(result.lanes))
    return "\n".join(lines)
