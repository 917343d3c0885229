"""Kinematics from the bridge response: check and refine speed, entry time and axle spacings.

The default smoother's forces are random walks, free enough to absorb a wrong speed, entry time
or axle spacing: the responses are rebuilt as well as with the right ones and the residual
cannot tell. Its marginal likelihood can. The smoother's log-likelihood of the record (the
Kalman innovations, :func:`movingforce.model.numerics.kalman_pass`) is a function of the axle
layouts; with the noise levels (force random walk, model error per channel) held at the values
of a first fit, it is a profile likelihood that is cheap to evaluate (one filter pass, no
smoothing) and peaks at the kinematics the record supports. A wrong layout needs the forces to
move to explain what the layout misplaces, and the random walk charges every such move.

* :func:`refine_kinematics` maximises it over speed, entry time and axle spacings of every
  vehicle within bounds around the given values (scipy.optimize), with standard deviations
  from its curvature, inflated by the correlation time of the whitened innovations (what the
  model cannot explain is slow, so the innovations are not white and the curvature alone
  would overstate what the record knows). A vehicle's given layout is kept when the record
  does not reject it (a model a little off moves the peak a little off the truth, and the
  split of the axle weights follows it), and its spacings within axle groups when the record
  does not reject those.
* :func:`kinematic_findings` flags a scenario whose kinematics the record rejects: each
  parameter is probed one practical step either side of its given value (1% of the speed,
  0.1 m of axle travel for the entry time, 0.3 m of spacing), and a probe that is more likely
  than the given value - the gain deflated by the correlation time, against a chi-square
  quantile - is a finding. A model a little off (rough road, another vehicle model, EI a few
  percent off) moves the likelihood's peak by a fraction of a step, not to a probe.

The noise levels of a wrong layout's fit are inflated (the forces must move to make up for
it), which flattens the likelihood without moving its peak; :func:`refine_kinematics` refits
them at its first estimate and searches again.
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from ..errors import IdentificationError, MovingForceWarning
from ..model.operator import modal_discretisation
from ..model.vehicles import AxleLayout
from ..scenario import Scenario
from .constant_loads import fit_constant_loads
from .frame import identify_record
from .likelihood_ratio import FALSE_ALARM, rejection_level
from .observations import modal_observations, noise_variances
from .resampling import on_band
from .state_space import WITHIN_GROUP_SHARES, filter_pass, prior
from .weights import DEFAULT_GROUP_SPACING, axle_groups

#: Default bounds of the search around the given values: relative speed, entry time (s),
#: axle spacing (m).
SPEED_BOUND = 0.05
ENTRY_BOUND = 0.05
SPACING_BOUND = 1.5


@dataclass(frozen=True)
class LikelihoodProfile:
    """The smoother's log-likelihood of a record as a function of the axle layouts.

    Built by :func:`likelihood_profile`; call :meth:`log_likelihood` with layouts. The
    whitened observations of the modal state do not depend on the layouts and are kept; their
    rows on the forces are linear in the modal input and the direct (static-correction) terms,
    kept as the maps ``on_direct`` (T, c, l) and ``on_input`` (T, c, n).
    """

    scenario: Scenario
    record: object
    values: np.ndarray  # (T, c) whitened observations
    observation: np.ndarray  # (T, c, 2n) their rows on the modal state
    on_direct: np.ndarray
    on_input: np.ndarray
    jacobian: float
    force_noise: float  # N^2 per step
    at_rest: bool
    group_spacing: float
    share: float
    weights: np.ndarray  # (k,) prior mean of the forces, N
    discretisation: tuple
    #: the rows an axle puts into the filter, tabulated over the span (None on a deck,
    #: whose vehicles' wheel lines each need their own operator)
    table: RowTable | None = None
    #: the rows of the last few layouts (_vehicle_rows) and the priors of the axle groups
    _kept: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @cached_property
    def on_rows(self) -> np.ndarray:
        """(T, c, n + l): ``on_input`` and ``on_direct`` side by side, as :class:`RowTable`
        lays out an axle's rows."""
        return np.concatenate([self.on_input, self.on_direct], axis=2)

    @cached_property
    def scale(self) -> float:
        """Mean absolute prior axle load, N: the unit of the filter's forces."""
        return float(np.mean(np.abs(self.weights)))

    def log_likelihood(self, layouts) -> float:
        """Log-likelihood of the record under the smoother with these layouts (one per
        vehicle), the noise levels and the forces' prior held fixed."""
        from ..model.operator import make_operator

        scenario = self.scenario
        beam = scenario.bridge
        scale = self.scale
        if self.table is not None:
            steps, modes = self.values.shape[0], beam.modes
            influence = np.zeros((steps, modes, sum(a.axles for a in layouts)))
            force_rows = np.zeros((steps, self.values.shape[1], influence.shape[2]))
            first = 0
            for layout in layouts:
                on, modal, rows = self._vehicle_rows(layout)
                influence[on, :, first:first + layout.axles] = modal
                force_rows[on, :, first:first + layout.axles] = rows
                first += layout.axles
        else:
            operator = make_operator(with_layouts(scenario, layouts), self.record)
            influence = np.ascontiguousarray(operator.influence) * scale
            force_rows = np.ascontiguousarray(self.on_direct @ (operator.direct * scale)
                                              + self.on_input @ influence)
        groups = axle_groups(list(layouts), self.group_spacing)
        if groups not in self._kept:
            self._kept[groups] = prior(beam, self.weights, groups, scale, self.at_rest,
                                       self.share)
        x0, p0, correlation = self._kept[groups]
        observed = (self.values, self.observation, force_rows, self.jacobian)
        return filter_pass(self.discretisation, influence, observed,
                           self.force_noise / scale**2, correlation, x0, p0)[0]

    def _vehicle_rows(self, layout):
        """(steps, modal input (s, n, k_v), force rows (s, c, k_v)) of one vehicle's axles
        over the steps (a slice) on which one of them is on the span - zero elsewhere -,
        from the row table; kept per layout: a probe moves one vehicle, the others keep
        their rows, and the given layout comes back at every probe of another vehicle."""
        if layout in self._kept:
            return self._kept[layout]
        time = np.asarray(self.record.time, dtype=float)
        positions = layout.axle_positions(time)  # (T, k_v)
        inside = np.flatnonzero(((positions >= 0.0) & (positions <= self.table.span)).any(axis=1))
        on = slice(int(inside[0]), int(inside[-1]) + 1) if inside.size else slice(0, 0)
        rows = self.table.rows(positions[on]) * self.scale  # (s, k_v, n + l)
        modal = np.swapaxes(rows[:, :, :self.scenario.bridge.modes], 1, 2)
        entry = on, modal, self.on_rows[on] @ np.swapaxes(rows, 1, 2)  # (s, c, k_v)
        while len(self._kept) >= KEPT_LAYOUTS:
            self._kept.pop(next(iter(self._kept)))
        self._kept[layout] = entry
        return entry


#: Vehicle layouts whose rows a :class:`LikelihoodProfile` keeps (with its groups' priors):
#: a check's probes and a search's simplex come back to a few layouts of each vehicle.
KEPT_LAYOUTS = 16


#: Points of the span at which :class:`RowTable` tabulates an axle's rows: a 30 m span at
#: 4 mm, where the rows of an axle between two points differ from the exact ones by a few
#: parts in a million of their peak (the kink of a moment's influence line under its gauge:
#: a quarter of the spacing, at one point of each crossing).
TABLE_POINTS = 8193


#: Row tables kept (RowTable.of), one per bridge and set of gauges.
TABLES_KEPT = 4
_tables: dict = {}
_tables_lock = threading.Lock()  # a Dask worker may identify in several threads


@dataclass(frozen=True)
class RowTable:
    """What a unit force at x puts into the smoother's filter, tabulated over the span: the
    modal input of every mode (``modal_force_factor * phi_j(x)``) and the static correction
    of every sensor (static_correction.residual_static_influence), side by side (G, n + l).

    A probe of the kinematics moves the axles; their rows are then interpolated (linearly,
    between :data:`TABLE_POINTS` points) at the moved positions instead of an operator being
    built for every probe. Every likelihood of a profile uses the table, the given layouts'
    too, so the probes' differences are the layouts' alone.
    """

    span: float
    values: np.ndarray

    @classmethod
    def of(cls, scenario: Scenario) -> RowTable:
        """The table of the scenario's bridge and sensors (no static correction where the
        scenario has none), kept for the last few bridges and gauges (the windows of a
        record share them, and the static correction over the span is most of the cost)."""
        beam, sensors = scenario.bridge, scenario.sensors
        # by identity: the entry holds both, so their ids are not reused meanwhile
        key = (id(beam), id(sensors), bool(scenario.static_correction))
        with _tables_lock:
            entry = _tables.get(key)
        if entry is not None:
            return entry[2]
        table = cls._tabulated(scenario)
        table.values.setflags(write=False)  # shared
        with _tables_lock:
            _tables[key] = (beam, sensors, table)
            while len(_tables) > TABLES_KEPT:
                _tables.pop(next(iter(_tables)))
        return table

    @classmethod
    def _tabulated(cls, scenario: Scenario) -> RowTable:
        from ..model.static_correction import residual_static_influence

        beam, sensors = scenario.bridge, scenario.sensors
        x = np.linspace(0.0, beam.span, TABLE_POINTS)
        modal = beam.modal_force_factor * beam.mode_shapes(x)
        if scenario.static_correction:
            direct = residual_static_influence(beam, sensors.quantities, sensors.positions,
                                               x[:, None], sensors.neutral_axis_distances)
            direct = direct[:, :, 0]
        else:
            direct = np.zeros((x.size, sensors.count))
        return cls(float(beam.span), np.concatenate([modal, direct], axis=1))

    @cached_property
    def _segments(self) -> np.ndarray:
        """(G + 1, 2 (n + l)): each point's row and the step to the next one side by side
        (the last point's step zero), then a row of zeros that positions off the span take:
        one gather and one product per position (:meth:`rows`)."""
        m = self.values.shape[1]
        segments = np.zeros((self.values.shape[0] + 1, 2 * m))
        segments[:-1, :m] = self.values
        segments[:-2, m:] = np.diff(self.values, axis=0)
        segments.setflags(write=False)
        return segments

    def rows(self, positions) -> np.ndarray:
        """(..., k, n + l) rows of axles at ``positions`` (..., k) m; zero off the span."""
        positions = np.asarray(positions, dtype=float)
        last = self.values.shape[0] - 1
        where = positions * (last / self.span)
        index = np.minimum(where.astype(np.intp), last - 1)
        fraction = where - index
        outside = ~((positions >= 0.0) & (positions <= self.span))
        index[outside] = last + 1  # the row of zeros
        fraction[outside] = 0.0
        picked = np.take(self._segments, index, axis=0)
        m = self.values.shape[1]
        return picked[..., :m] + picked[..., m:] * fraction[..., None]


def likelihood_profile(scenario: Scenario, record, fit=None, *, at_rest=None,
                       group_spacing: float = DEFAULT_GROUP_SPACING) -> LikelihoodProfile:
    """The smoother's profile likelihood of ``record``, noise levels from a first fit.

    Parameters
    ----------
    scenario, record
        As for :func:`~movingforce.identification.identify`.
    fit : Identification, optional
        A smoother identification of the record at the given kinematics, whose force noise
        (N^2 per step) and model error (per sensor, SI units) are held fixed; run when absent.
    at_rest : bool, optional
        The bridge is at rest at the first sample (default: no axle on it then, at the given
        kinematics).
    group_spacing : float
        Axles closer than this (m) form a group whose random walks move together.

    Returns
    -------
    LikelihoodProfile
        At the given layouts it is the smoother's log-likelihood of the fit, but for the
        forces' prior mean (the fit's axle weights instead of the constant-load fit).
    """
    from ..model.measure import check_time
    from ..model.modal_subset import identification_model
    from ..model.operator import make_operator

    if fit is None:
        fit = _smoother_fit(scenario, record, at_rest, group_spacing)
    if fit.method != "smoother":
        raise IdentificationError(
            f"the kinematics are judged with the smoother's likelihood, got a {fit.method!r} fit")
    interval = check_time(np.asarray(record.time, dtype=float), "record")
    resampled = fit.details.get("resampled")
    if resampled:  # the fit ran on the band the model resolves: the profile runs there too
        record, noise = on_band(record, resampled["factor"], resampled["band_edge"])
        interval *= resampled["factor"]
    else:
        noise = noise_variances(np.asarray(record.values, dtype=float))
    scenario, _ = identification_model(scenario, interval)
    responses = np.asarray(record.values, dtype=float)
    names = scenario.sensors.names
    error = np.array([fit.details["model_error_std"][name] for name in names])
    variances = noise + error**2
    operator = make_operator(scenario, record)
    if at_rest is None:
        at_rest = not operator.on_span[0].any()
    # the forces' prior mean: the fit's axle weights (the smoother's own prior, the
    # constant-load fit, only where they are missing; the prior is weak, 30% of the scale)
    weights = np.asarray(fit.axle_weights, dtype=float)
    if weights.size != operator.on_span.shape[1] or not np.all(np.isfinite(weights)):
        weights = fit_constant_loads(operator, responses, scenario.sensors.quantities,
                                     at_rest).weights
    if not np.mean(np.abs(weights)) > 0:
        raise IdentificationError(
            "the record carries no load: the constant-load fit is zero (an all-zero record?)")
    beam, sensors = scenario.bridge, scenario.sensors
    channels, n = sensors.count, beam.modes

    # a deck's sections read as the fit read them (the smoother's share_errors)
    shares = fit.details.get("share_variances")

    def whitened(influence, direct):
        return modal_observations(beam, sensors.quantities, sensors.positions, responses,
                                  variances, influence, direct, sensors.neutral_axis_distances,
                                  shares)

    # unit bases of the direct terms and of the modal input, side by side, give the linear
    # maps of both in one whitening (the force rows are linear in the two together)
    basis = np.eye(channels + n)
    values, observation, maps, jacobian = whitened(basis[None, channels:],
                                                   basis[None, :channels])
    on_direct, on_input = maps[:, :, :channels], maps[:, :, channels:]
    return LikelihoodProfile(scenario, record, values, observation, on_direct, on_input,
                             float(jacobian), float(fit.details["force_noise"]),
                             bool(at_rest), group_spacing, WITHIN_GROUP_SHARES[0],
                             np.asarray(weights, dtype=float),
                             modal_discretisation(beam, operator.interval),
                             None if operator.paths is not None else RowTable.of(scenario))


# --- the kinematic parameters ------------------------------------------------------------------

#: Probe steps of the check (the smallest kinematic errors it is meant to catch): relative
#: speed, axle travel of the entry time (m: 5 ms at 20 m/s), axle spacing (m).
SPEED_STEP = 0.01
ENTRY_TRAVEL = 0.1
SPACING_STEP = 0.3
#: Shortest axle spacing (m) the search may try.
MIN_SPACING = 0.5


@dataclass(frozen=True)
class Parameter:
    """One kinematic parameter of one vehicle.

    kind : "speed" (m/s), "entry_time" (s) or "spacing" (m, between axle ``axle`` - 1 and
    ``axle``, from 1); ``vehicle`` from 0; ``step`` the probe step and the search's unit;
    ``low``, ``high`` the search bounds (SI units); ``estimated``: not given, ``given`` is
    the start found from the record (identify.kinematic_search), never kept.
    """

    vehicle: int
    kind: str
    axle: int
    given: float
    step: float
    low: float
    high: float
    estimated: bool = False

    @property
    def label(self) -> str:
        prefix = f"vehicle {self.vehicle + 1} " if self.vehicle else ""
        if self.kind == "spacing":
            return f"{prefix}spacing {self.axle}-{self.axle + 1}"
        return prefix + self.kind.replace("_", " ")

    @property
    def unit(self) -> str:
        return {"speed": "m/s", "entry_time": "s", "spacing": "m"}[self.kind]

    def show(self, value: float) -> str:
        """The value in the units a user reads (m/s, ms for entry times, m)."""
        if self.kind == "entry_time":
            return f"{1e3 * value:.1f} ms"
        return f"{value:.2f} {self.unit}" if self.kind == "speed" else f"{value:.2f} m"


KINDS = ("speed", "entry_time", "spacing")


def kinematic_parameters(scenario: Scenario, kinds=KINDS, *, speed_bound: float = SPEED_BOUND,
                         entry_bound: float = ENTRY_BOUND,
                         spacing_bound: float = SPACING_BOUND,
                         estimated=()) -> list[Parameter]:
    """The parameters of every vehicle's layout, with their search bounds.

    ``kinds`` a subset of ("speed", "entry_time", "spacing"), for every vehicle;
    ``estimated`` pairs (vehicle from 0, "speed" or "entry_time") whose values in the
    scenario are starts found from the record (included whatever ``kinds``, flagged
    ``estimated``); ``speed_bound`` relative (0.05: +-5%), ``entry_bound`` s,
    ``spacing_bound`` m.
    """
    unknown = set(kinds) - set(KINDS)
    estimated = {(int(i), str(k)) for i, k in estimated}
    if unknown or not (kinds or estimated):
        raise IdentificationError(
            f"kinematic parameters must be among {', '.join(KINDS)}, got {sorted(kinds)}")
    if any(k not in KINDS[:2] or not 0 <= i < len(scenario.vehicles) for i, k in estimated):
        raise IdentificationError(f"estimated kinematics must be (vehicle, speed or "
                                  f"entry_time) pairs, got {sorted(estimated)}")
    for name, value in (("speed_bound", speed_bound), ("entry_bound", entry_bound),
                        ("spacing_bound", spacing_bound)):
        if not (np.isfinite(value) and value > 0):
            raise IdentificationError(f"{name} must be a positive number, got {value!r}")
    if not speed_bound < 1:
        raise IdentificationError(f"speed_bound must be below 1 (relative), got {speed_bound!r}")
    out = []
    for index, vehicle in enumerate(scenario.vehicles):
        layout = vehicle.layout
        v = float(layout.speed)
        if "speed" in kinds or (index, "speed") in estimated:
            out.append(Parameter(index, "speed", 0, v, SPEED_STEP * v, v * (1 - speed_bound),
                                 v * (1 + speed_bound), (index, "speed") in estimated))
        if "entry_time" in kinds or (index, "entry_time") in estimated:
            t = float(layout.entry_time)
            out.append(Parameter(index, "entry_time", 0, t, ENTRY_TRAVEL / v, t - entry_bound,
                                 t + entry_bound, (index, "entry_time") in estimated))
        if "spacing" in kinds:
            for axle, spacing in enumerate(np.diff(layout.offsets), start=1):
                d = float(spacing)
                out.append(Parameter(index, "spacing", axle, d, SPACING_STEP,
                                     max(MIN_SPACING, d - spacing_bound), d + spacing_bound))
    return out


def apply_parameters(layouts, parameters, values) -> list[AxleLayout]:
    """The layouts with the parameters set to ``values`` (SI units); a spacing changed by d
    moves every axle behind it by d (the given values give the layouts back exactly)."""
    speeds = [float(a.speed) for a in layouts]
    entries = [float(a.entry_time) for a in layouts]
    shifts = [np.zeros(a.axles) for a in layouts]
    for parameter, value in zip(parameters, values, strict=True):
        i = parameter.vehicle
        if parameter.kind == "speed":
            speeds[i] = float(value)
        elif parameter.kind == "entry_time":
            entries[i] = float(value)
        else:
            offsets = layouts[i].offsets
            spacing = offsets[parameter.axle] - offsets[parameter.axle - 1]
            shifts[i][parameter.axle:] += float(value) - spacing
    return [replace(layouts[i], speed=speeds[i], axle_offsets=tuple(layouts[i].offsets + shifts[i]),
                    entry_time=entries[i])  # the direction (and bridge length) carried over
            for i in range(len(layouts))]


def with_layouts(scenario: Scenario, layouts) -> Scenario:
    """The scenario with every vehicle's axle layout replaced (its kinematics then known)."""
    return scenario.with_changes(vehicles=tuple(
        replace(v, layout=layout, unknown=())
        for v, layout in zip(scenario.vehicles, layouts, strict=True)))


def _smoother_fit(scenario: Scenario, record, at_rest, group_spacing):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MovingForceWarning)
        return identify_record(scenario, record, method="smoother",
                               group_spacing=group_spacing, at_rest=at_rest)


#: Largest correlation time (samples) credited to model error when likelihoods are deflated:
#: correct kinematics leave residuals correlated over up to ~20 samples on the records
#: measured here (rough roads, an independent FE model with axle masses, EI 5% off); longer
#: correlation is the misfit of wrong kinematics themselves and must not hide it.
MAX_INFLATION = 25.0


def _inflation(fit) -> float:
    """The correlation time (samples) of the fit's whitened residuals, between 1 and
    ``MAX_INFLATION``: N correlated residuals carry the information of about N / tau
    independent ones, so likelihood differences are divided by it
    (smoother.correlation_time)."""
    tau = fit.details.get("band_inflation", 1.0) ** 2
    # the cap is a time at the record's own rate: a resampled fit's samples are longer
    factor = (fit.details.get("resampled") or {}).get("factor", 1)
    return float(np.clip(tau, 1.0, max(1.0, MAX_INFLATION / factor)))


# --- the check ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Probe:
    """The check of one parameter: the likelihood at the given value and one probe step
    either side (noise levels of the fit held fixed).

    gain : log-likelihood gained by the better probe over the given value, deflated by the
        correlation time of the residuals (an equivalent count of independent samples).
    preferred : the value the three points prefer (the vertex of their parabola, within two
        steps of the given value and the bounds), SI units.
    """

    parameter: Parameter
    gain: float
    preferred: float
    flagged: bool


def probe_kinematics(scenario: Scenario, record, fit=None, *, kinds=KINDS, at_rest=None,
                     group_spacing: float = DEFAULT_GROUP_SPACING,
                     false_alarm: float = FALSE_ALARM) -> list[Probe]:
    """Probe every kinematic parameter one step either side of its given value.

    A parameter is flagged when a probe is more likely than the given value by more than the
    chi-square (1 degree of freedom) quantile of ``false_alarm``, the log-likelihood ratio
    deflated by the residuals' correlation time. The steps (``SPEED_STEP`` of the speed,
    ``ENTRY_TRAVEL`` m of axle travel for the entry time, ``SPACING_STEP`` m) are the
    resolution of the check: a record on which the model is a little off (rough road, another
    vehicle model, EI a few percent off) moves the likelihood's peak by a fraction of a step,
    which a probe a full step away does not mistake for a better layout.
    """
    from scipy.special import erfcinv
    if fit is None:
        fit = _smoother_fit(scenario, record, at_rest, group_spacing)
    profile = likelihood_profile(scenario, record, fit, at_rest=at_rest,
                                 group_spacing=group_spacing)
    parameters = kinematic_parameters(scenario, kinds)
    layouts = [v.layout for v in scenario.vehicles]
    given = np.array([p.given for p in parameters])
    centre = profile.log_likelihood(layouts)
    tau = _inflation(fit)
    # chi-square (1 dof) upper quantile: (the normal's two-sided quantile)^2 = 2 erfcinv(p)^2
    threshold = float(erfcinv(false_alarm)) ** 2
    probes = []
    for i, parameter in enumerate(parameters):
        points = []
        for sign in (-1.0, 1.0):
            value = np.clip(parameter.given + sign * parameter.step, parameter.low,
                            parameter.high)
            trial = given.copy()
            trial[i] = value
            points.append((value, profile.log_likelihood(
                apply_parameters(layouts, parameters, trial))))
        (low, l_low), (high, l_high) = points
        gain = (max(l_low, l_high) - centre) / tau
        step = parameter.step
        curvature = (l_high - 2 * centre + l_low) / step**2
        if curvature < 0:
            preferred = parameter.given - (l_high - l_low) / (2 * step * curvature)
        else:
            preferred = high if l_high > l_low else low
        preferred = float(np.clip(preferred, max(parameter.low, parameter.given - 2 * step),
                                  min(parameter.high, parameter.given + 2 * step)))
        probes.append(Probe(parameter, float(gain), preferred, bool(gain > threshold)))
    return probes


def kinematic_findings(scenario: Scenario, record, fit=None, **options) -> list[dict]:
    """Findings on the kinematics for the verdict: one when the record rejects the layouts.

    ``[{"check": "kinematics", "severity": "suspect", "message": ...}]`` naming the parameter
    whose probe gains most (what the record prefers for it, alone) and any other flagged;
    an empty list when the given speeds, entry times and spacings are as likely as any a probe
    step away. ``fit`` and ``options`` as :func:`probe_kinematics`.
    """
    flagged = sorted((p for p in probe_kinematics(scenario, record, fit, **options)
                      if p.flagged), key=lambda p: -p.gain)
    if not flagged:
        return []
    first = flagged[0]
    p = first.parameter
    message = (f"{p.label}: the record prefers about {p.show(first.preferred)} (given "
               f"{p.show(p.given)}; log-likelihood +{first.gain:.0f} a probe step away)")
    if len(flagged) > 1:
        message += "; also suspect: " + ", ".join(q.parameter.label for q in flagged[1:])
    return [{"check": "kinematics", "severity": "suspect",
             "message": message + "; try --refine-kinematics"}]


# --- the refinement ----------------------------------------------------------------------------

@dataclass(frozen=True)
class KinematicsReport:
    """What :func:`refine_kinematics` found.

    parameters : the parameters searched; given, refined, std : their given values, the values
    adopted and the standard deviations of the maximum-likelihood estimates (SI units; the std
    from the curvature of the log-likelihood, inflated by the residuals' correlation time);
    kept : per parameter, whether the given value was kept because the record does not reject
    it (its refined value is then the given one); gain : log-likelihood of the adopted over the
    given layouts (noise levels of the last fit), deflated like the std; evaluations :
    likelihood evaluations spent; weights_std : per axle (all vehicles in order), the
    standard deviation of its weight that the kinematics' uncertainty carries, N
    (:func:`kinematic_weights_std`). A parameter ``estimated`` (not given) has its search
    start as ``given``.
    """

    parameters: tuple[Parameter, ...]
    given: np.ndarray
    refined: np.ndarray
    std: np.ndarray
    gain: float
    evaluations: int
    kept: np.ndarray
    weights_std: np.ndarray

    @property
    def at_limit(self) -> np.ndarray:
        """Per parameter: the estimate ended at a bound of its search (within a twentieth of
        a probe step), so the likelihood's peak may lie beyond it."""
        return np.array([not kept and (value - p.low < 0.05 * p.step
                                       or p.high - value < 0.05 * p.step)
                         for p, value, kept in zip(self.parameters, self.refined, self.kept,
                                                   strict=True)], dtype=bool)

    def findings(self) -> list[dict]:
        """One "suspect" finding per estimate at the limit of its search: never graded good,
        since the record may prefer a value beyond the bound."""
        out = []
        for p, value, limit in zip(self.parameters, self.refined, self.at_limit, strict=True):
            if limit:
                side = "lower" if value - p.low < p.high - value else "upper"
                out.append({"check": "kinematics", "severity": "suspect", "message": (
                    f"{p.label} at the search limit: {p.show(value)}, the {side} bound of "
                    f"{p.show(p.low)} to {p.show(p.high)} around "
                    f"{'the start found' if p.estimated else 'the given'} "
                    f"{p.show(p.given)}; the record may prefer a value beyond it")})
        return out

    def summary(self) -> dict:
        """JSON-ready: one entry per parameter (SI units); an estimated parameter has
        ``given`` None, ``estimated`` true and its search ``start``."""
        return {
            "log_likelihood_gain": float(self.gain),
            "evaluations": int(self.evaluations),
            "axle_weights_std": [float(w) for w in self.weights_std],
            "parameters": [
                {"vehicle": p.vehicle + 1, "parameter": p.kind,
                 **({"axles": [p.axle, p.axle + 1]} if p.kind == "spacing" else {}),
                 "given": None if p.estimated else float(g), "refined": float(r),
                 "std": float(s), "kept": bool(k), "unit": p.unit,
                 **({"estimated": True, "start": float(g)} if p.estimated else {}),
                 **({"at_limit": True} if limit else {})}
                for p, g, r, s, k, limit in zip(self.parameters, self.given, self.refined,
                                                self.std, self.kept, self.at_limit,
                                                strict=True)],
        }

    def lines(self) -> list[str]:
        """One printable line per parameter: refined +- std (given)."""
        return kinematics_lines(self.summary())


def kinematics_lines(summary: dict) -> list[str]:
    """Printable lines of a :meth:`KinematicsReport.summary` (as in ``details["kinematics"]``):
    refined value +- standard deviation (given value, or the search start of a value not
    given), entry times in ms; a value kept as given says so, one at the limit of its search
    too; then the axle weights' spread that the kinematics' uncertainty carries."""
    out = []
    for entry in summary["parameters"]:
        kind = entry["parameter"]
        label = (f"vehicle {entry['vehicle']} " if entry["vehicle"] > 1 else "") + (
            "spacing {}-{}".format(*entry["axles"]) if kind == "spacing"
            else kind.replace("_", " "))
        given, refined, std = entry["given"], entry["refined"], entry["std"]
        if kind == "entry_time":
            scale, unit, digits = 1e3, "ms", 2
        else:
            scale, unit, digits = 1.0, entry["unit"], 3
        line = f"{label}: {scale * refined:.{digits}f} +- {scale * std:.{digits}f} {unit} "
        if entry.get("kept"):
            line += "(kept as given: the record does not reject it)"
        elif entry.get("estimated"):
            line += (f"(not given: estimated from the record, search start "
                     f"{scale * entry['start']:.{digits}f} {unit})")
        else:
            line += f"(given {scale * given:.{digits}f} {unit})"
        out.append(line + (" AT THE SEARCH LIMIT" if entry.get("at_limit") else ""))
    for search in summary.get("search", ()):
        prefix = f"vehicle {search['vehicle']} " if search["vehicle"] > 1 else ""
        low, high = search["speed_range"]
        out.append(f"{prefix}search: {low:g}-{high:g} m/s, {search['speeds']} speeds tried, "
                   f"start {search['start_speed']:.2f} m/s at "
                   f"{1e3 * search['start_entry_time']:.1f} ms (constant loads explain "
                   f"{100 * search['explained']:.1f}% of the record)"
                   + (" AT THE SEARCH LIMIT" if search["at_limit"] else ""))
    spread = summary.get("axle_weights_std")
    if spread:
        out.append("axle weights' spread from the kinematics: " + ", ".join(
            f"+- {s / 1e3:.2f}" if s is not None and np.isfinite(s) else "unknown"
            for s in spread) + " kN")
    return out


def _maximise(profile, layouts, parameters, start, simplex_size, tolerance):
    """Nelder-Mead on the parameters in units of their steps, within their bounds; a
    ``tolerance`` (steps) of 0.1 or more is a first, coarse search (log-likelihood to 5)."""
    from scipy.optimize import minimize
    steps = np.array([p.step for p in parameters])
    origin = np.array([p.given for p in parameters])
    bounds = [((p.low - p.given) / p.step, (p.high - p.given) / p.step) for p in parameters]
    count = [0]

    def negative(u):
        count[0] += 1
        value = profile.log_likelihood(apply_parameters(layouts, parameters, origin + u * steps))
        return -value if np.isfinite(value) else 1e300

    u0 = (np.asarray(start) - origin) / steps
    simplex = np.vstack([u0] + [u0 + simplex_size * np.eye(u0.size)[i] for i in range(u0.size)])
    for row, (low, high) in zip(simplex.T, bounds, strict=True):
        np.clip(row, low, high, out=row)
    result = minimize(negative, u0, method="Nelder-Mead", bounds=bounds,
                      options={"initial_simplex": simplex, "xatol": tolerance,
                               "fatol": 0.1 if tolerance < 0.1 else 5.0,
                               "maxfev": 100 * u0.size})
    return origin + result.x * steps, -float(result.fun), count[0]


def _curvature_covariance(profile, layouts, parameters, best, tau):
    """Covariance of the estimates from the Hessian of the log-likelihood at ``best``,
    inflated by ``tau``; None where the Hessian is not negative definite. Returns
    (covariance, evaluations).

    Central differences of a twentieth of a step, then of a fiftieth: speed, entry time and
    spacings are strongly correlated, so the Hessian is nearly singular and the quartic terms
    of larger differences can flip the sign of its smallest eigenvalue.
    """
    p = len(parameters)
    steps = np.array([q.step for q in parameters])
    evaluations = 0

    def value(shift):
        return profile.log_likelihood(apply_parameters(layouts, parameters, best + shift))

    centre = value(np.zeros(p))
    for fraction in (0.05, 0.02):
        h = fraction * steps
        e = np.eye(p) * h
        hessian = np.empty((p, p))
        for i in range(p):
            hessian[i, i] = (value(e[i]) - 2 * centre + value(-e[i])) / h[i] ** 2
            for j in range(i):
                hessian[i, j] = hessian[j, i] = (
                    value(e[i] + e[j]) - value(e[i] - e[j]) - value(e[j] - e[i])
                    + value(-e[i] - e[j])) / (4 * h[i] * h[j])
        evaluations += 1 + 2 * p * p
        scaled = hessian * np.outer(steps, steps)
        if np.all(np.linalg.eigvalsh(scaled) < 0):
            return np.linalg.inv(-scaled) * tau * np.outer(steps, steps), evaluations
    return None, evaluations


def refine_kinematics(scenario: Scenario, record, fit=None, *, kinds=KINDS,
                      speed_bound: float = SPEED_BOUND, entry_bound: float = ENTRY_BOUND,
                      spacing_bound: float = SPACING_BOUND, at_rest=None,
                      group_spacing: float = DEFAULT_GROUP_SPACING,
                      rounds: int = 2, estimated=()) -> tuple[Scenario, KinematicsReport]:
    """Speed, entry time and axle spacings of every vehicle by maximum likelihood.

    The smoother's profile likelihood (:func:`likelihood_profile`) is maximised over the
    parameters within ``speed_bound`` (relative), ``entry_bound`` (s) and ``spacing_bound``
    (m) of the given values. Each of ``rounds`` rounds fits the noise levels at the current
    layouts (a smoother identification) and searches with them held fixed, so the last search
    uses levels that a wrong layout no longer inflates. Each vehicle's given layout is kept
    (``report.kept``) when the log-likelihood it loses to the maximum (the other vehicles
    re-maximised), deflated by the residuals' correlation time, is below
    :func:`rejection_level` for as many degrees of freedom as it has parameters: the record
    does not reject it. Where the record rejects a layout, its spacings within axle groups are
    still kept unless it rejects those too (:func:`_keep_unrejected`).

    Parameters
    ----------
    scenario, record
        As for :func:`~movingforce.identification.identify`; the given layouts are the start.
    fit : Identification, optional
        A smoother identification at the given layouts (run when absent).
    kinds : subset of ("speed", "entry_time", "spacing")
        The parameters to refine (the others stay as given).
    at_rest, group_spacing
        As for the smoother.
    rounds : int
        Fits of the noise levels, each followed by a search (>= 1).
    estimated : pairs (vehicle from 0, "speed" or "entry_time")
        Values of the scenario that are starts found from the record, not given
        (identify.kinematic_search): refined whatever ``kinds``, never kept.

    Returns
    -------
    (Scenario, KinematicsReport)
        The scenario with the refined layouts, and the estimates with their uncertainties.
    """
    if int(rounds) != rounds or rounds < 1:
        raise IdentificationError(f"rounds must be an integer >= 1, got {rounds!r}")
    parameters = kinematic_parameters(scenario, kinds, speed_bound=speed_bound,
                                      entry_bound=entry_bound, spacing_bound=spacing_bound,
                                      estimated=estimated)
    layouts = [v.layout for v in scenario.vehicles]
    given = np.array([p.given for p in parameters])
    if fit is None:
        fit = _smoother_fit(scenario, record, at_rest, group_spacing)
    if at_rest is None:
        from ..model.operator import make_operator

        at_rest = not make_operator(scenario, record).on_span[0].any()
    best = given.copy()
    evaluations = 0
    for round_ in range(int(rounds)):
        if round_ > 0:
            fit = _smoother_fit(with_layouts(scenario, apply_parameters(layouts, parameters,
                                                                         best)),
                                record, at_rest, group_spacing)
        profile = likelihood_profile(scenario, record, fit, at_rest=at_rest,
                                     group_spacing=group_spacing)
        last = round_ == rounds - 1
        best, best_value, count = _maximise(profile, layouts, parameters, best,
                                            0.3 if round_ else 1.0, 0.02 if last else 0.25)
        evaluations += count
    tau = _inflation(fit)
    covariance, count = _curvature_covariance(profile, layouts, parameters, best, tau)
    evaluations += count
    std = (np.sqrt(np.diag(covariance)) if covariance is not None
           else np.full(len(parameters), np.nan))
    best, kept, best_value, count = _keep_unrejected(profile, layouts, parameters, best,
                                                     best_value, tau, group_spacing)
    evaluations += count
    gain = (best_value - profile.log_likelihood(layouts)) / tau
    weights_std = kinematic_weights_std(scenario, record, fit, parameters, best, covariance,
                                        at_rest=at_rest, group_spacing=group_spacing)
    report = KinematicsReport(tuple(parameters), given, best, std, float(gain), evaluations + 1,
                              kept, weights_std)
    return with_layouts(scenario, apply_parameters(layouts, parameters, best)), report


def _held_noise_levels(fit) -> dict:
    """The smoother options that hold a fit's noise levels: the force random walk, the share
    by which the axles of a group may differ, and the model error as a fraction of each
    channel's RMS where that is one number (one gauge type, responses not low-passed: the
    option holds one fraction of the unfiltered RMS); otherwise the model-error levels are
    searched again at each layout."""
    held = {"force_noise": fit.details["force_noise"],
            "within_group_share": fit.details.get("within_group_share")}
    if fit.lowpass_hz is not None and fit.lowpass_target == "responses":
        return held
    fractions = np.asarray(fit.details["model_error_fractions"])
    if np.ptp(fractions) <= 1e-9 * fractions.max():
        held["model_error"] = float(min(fractions.max(), 1.0))
    return held


def kinematic_weights_std(scenario: Scenario, record, fit, parameters, values, covariance, *,
                          at_rest=None, group_spacing: float = DEFAULT_GROUP_SPACING
                          ) -> np.ndarray:
    """Standard deviation (N) of every axle weight that the kinematics' uncertainty carries.

    The delta method: ``sqrt(diag(J C J^T))`` with ``C`` the covariance of the kinematic
    estimates and ``J`` the sensitivities of the smoother's axle weights to them, by central
    differences of one standard deviation with the noise levels of ``fit`` held (so the
    differences are the layouts', not a noise search's; :func:`_held_noise_levels`). The split
    of the weights between axles is what a spacing or speed error moves most; the gross weight
    moves little. ``covariance`` is that of the unconstrained maximum, also where values are
    kept as given (what the record knows of them): the spread is the marginal one, on the
    safe side. NaN where the covariance is unknown (``None``: a likelihood not peaked at the
    maximum).
    """
    axles = sum(v.layout.axles for v in scenario.vehicles)
    if covariance is None:
        return np.full(axles, np.nan)
    layouts = [v.layout for v in scenario.vehicles]
    held = _held_noise_levels(fit)
    std = np.sqrt(np.diag(covariance))
    sensitivities = np.zeros((axles, len(parameters)))

    def weights(at):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MovingForceWarning)
            return identify_record(
                with_layouts(scenario, apply_parameters(layouts, parameters, at)), record,
                method="smoother", group_spacing=group_spacing,
                options={**held, "at_rest": at_rest}).axle_weights

    for j, parameter in enumerate(parameters):
        high, low = values.copy(), values.copy()
        high[j] = min(values[j] + std[j], parameter.high)
        low[j] = max(values[j] - std[j], parameter.low)
        if high[j] > low[j]:
            sensitivities[:, j] = (weights(high) - weights(low)) / (high[j] - low[j])
    return np.sqrt(np.einsum("ap,pq,aq->a", sensitivities, covariance, sensitivities))


def _keep_unrejected(profile, layouts, parameters, best, best_value, tau, group_spacing):
    """The given values the record does not reject, the maximum-likelihood ones for the rest.

    The given kinematics are measurements (axle detectors, a weighed truck's spacings). On a
    record the model only approximates (a rough road, axle masses, EI a few percent off) the
    likelihood's peak sits a little off the truth, and the split of the axle weights is
    sensitive to it (about 0.3% per cm of spacing); so each vehicle's given layout stays unless
    the likelihood lost by holding it (the other vehicles re-maximised), deflated by ``tau``,
    exceeds :func:`rejection_level` for as many degrees of freedom as it has parameters. Where
    the record rejects a vehicle's layout, its spacings within axle groups (closer than
    ``group_spacing``) are still held unless the record rejects those too: moving one axle of
    a tandem or tridem by a few cm barely changes the response but moves the split within
    the group by several percent, so their peak is the least determined of all. The other
    parameters are not held one by one: the speed and the spacings between groups trade along
    the likelihood's ridge, and a held value pushes the others further off. The holds chosen
    vehicle by vehicle are kept together only if the record does not reject them together;
    otherwise nothing is held.

    Returns (values, kept mask, log-likelihood, evaluations).
    """
    given = np.array([p.given for p in parameters])
    maxima: dict[bytes, tuple[np.ndarray, float]] = {}
    evaluations = 0

    def held_maximum(mask):
        """The values and log-likelihood with ``mask`` held as given, the rest re-maximised."""
        nonlocal evaluations
        key = mask.tobytes()
        if key not in maxima:
            held = np.where(mask, given, best)
            free = np.flatnonzero(~mask)
            if free.size:
                values, value, count = _maximise(
                    profile, apply_parameters(layouts, parameters, held),
                    [parameters[i] for i in free], best[free], 0.3, 0.02)
                held[free] = values
            else:
                value, count = profile.log_likelihood(apply_parameters(layouts, parameters,
                                                                       held)), 1
            evaluations += count
            maxima[key] = held, value
        return maxima[key]

    def not_rejected(mask):
        return (best_value - held_maximum(mask)[1]) / tau <= rejection_level(int(mask.sum()))

    kept = np.zeros(len(parameters), bool)
    measured = np.array([not p.estimated for p in parameters])  # a start is no measurement
    for vehicle in sorted({p.vehicle for p in parameters}):
        block = np.array([p.vehicle == vehicle for p in parameters]) & measured
        if not block.any():
            continue
        within = block & np.array([p.kind == "spacing" and p.given < group_spacing
                                   for p in parameters])
        if not_rejected(block):
            kept |= block
        elif within.any() and not_rejected(within):
            kept |= within
    if kept.any() and not_rejected(kept):
        values, value = held_maximum(kept)
        return values, kept, value, evaluations
    return best, np.zeros(len(parameters), bool), best_value, evaluations
