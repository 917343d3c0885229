"""The method contract: what every identification method declares, receives and returns.

A method is a :class:`Method` subclass in a module of :mod:`movingforce.identification.methods`
(one file each, found by the registry). It declares

* ``name`` and a one-line ``summary``;
* ``options``: a tuple of :class:`Option` - name, default, type and constraint of every
  setting it takes (the CLI, studies and ``process`` read this one table);
* ``default_lowpass_fraction``: the low-pass cut-off its ``lowpass="default"`` means, as a
  fraction of the Nyquist frequency (None: no filter);
* ``default_resample``: what ``[record] resample = "default"`` means for it ("off" or
  "auto", identification.resampling): "auto" only where it is measured not to cost accuracy;
* ``needs``: scenario attributes it needs besides the bridge model and the sensors (e.g.
  ``"influence_lines"``); code that runs every method (the demo) skips a method whose
  scenario lacks one (:meth:`Method.missing`);

and implements ``solve(problem, **options) -> Solution``. The frame (:func:`identify`) checks
the record against the scenario, builds the forward operator and the filter, validates the
options against the declaration, calls ``solve`` and turns the :class:`Solution` into an
:class:`~movingforce.identification.frame.Identification` with rebuilt responses and residuals.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..errors import IdentificationError
from ..model.operator import MovingForceOperator
from ..scenario import Scenario
from ..schema import BOOLEAN, INTEGER, NUMBER, STRING, Invalid, OneOf, Range, Type, checked, message


@dataclass(frozen=True)
class Option:
    """One setting of a method, declared once in the schema's vocabulary
    (:mod:`movingforce.schema`): the method's check, study ``[identify]`` tables and the CLI's
    argument type all read it.

    Parameters
    ----------
    name : str
        Keyword of ``identify(..., name=value)`` and of study ``[identify]`` tables; the CLI
        flag is ``--name-with-dashes`` unless ``flag`` says otherwise.
    default : Any
        Value used when the setting is not given (None allowed when ``nullable``).
    help : str
        One line for the CLI and the documentation, with units.
    type : schema.Type
        ``NUMBER``, ``INTEGER``, ``BOOLEAN`` or ``STRING``.
    constraint : schema.Range or schema.OneOf, optional
        What the value must satisfy (``OneOf``: its choices, which the CLI offers).
    nullable : bool
        None is a valid value (it means what ``help`` says).
    flag : str, optional
        CLI flag stem, e.g. ``"static-prior"`` for ``--static-prior/--no-static-prior``.
    """

    name: str
    default: Any
    help: str
    type: Type = NUMBER
    constraint: Range | OneOf | None = None
    nullable: bool = False
    flag: str | None = None

    def __post_init__(self) -> None:
        if self.type not in (NUMBER, INTEGER, BOOLEAN, STRING):
            raise ValueError(f"option type must be a number, integer, boolean or string, got "
                             f"{self.type!r}")

    @property
    def cli_flag(self) -> str:
        return "--" + (self.flag or self.name.replace("_", "-"))

    @property
    def choices(self) -> tuple | None:
        """The values a ``OneOf`` constraint allows, else None."""
        return tuple(self.constraint.choices) if isinstance(self.constraint, OneOf) else None

    def check(self, value, method: str):
        """The value, converted to a plain Python type, or IdentificationError naming it."""
        where = f"{method} option {self.name!r}"
        if value is None:
            if self.nullable:
                return None
            raise IdentificationError(f"{where} must be given (None is not allowed)")
        try:
            return checked(value, self.type, () if self.constraint is None else
                           (self.constraint,))
        except Invalid as error:
            raise IdentificationError(f"{where} {message(error)}") from None


@dataclass(frozen=True)
class Problem:
    """What a method gets: the scenario, the forward operator and the measured responses.

    Attributes
    ----------
    scenario : Scenario
    operator : MovingForceOperator
        Forces -> responses for the scenario's axle layouts at the record's times.
    responses : (N, l) measured responses, SI units, unfiltered.
    interval : sampling interval, s.
    response_filter : callable or None
        The zero-phase low-pass chosen by the user, to apply along time (axis 0).
    groups : tuple of tuples of axle indices (from 0): the axle groups (identify.weights).
    held_levels : dict or None
        Noise levels fitted on an earlier window of the same record (a method's
        ``details["noise_levels"]``): a method that searches noise levels tests them against
        this record and searches again only where the record rejects them.
    noise_variance : (N, l) or None
        Per-sample white-noise variance of every channel at this problem's rate, SI units
        squared, where it is known better than the responses themselves tell it: a resampled
        record's (identification.resampling.resampled_noise_variances, from the record as
        sampled). None: estimated from the responses (:attr:`white_noise`).
    """

    scenario: Scenario
    operator: MovingForceOperator
    responses: np.ndarray
    interval: float
    response_filter: Callable[[np.ndarray], np.ndarray] | None = None
    groups: tuple[tuple[int, ...], ...] = ()
    held_levels: dict | None = None
    noise_variance: np.ndarray | None = None

    @cached_property
    def white_noise(self) -> np.ndarray:
        """(N, l) per-sample white-noise variance of every channel, SI units squared: the
        given :attr:`noise_variance`, else estimated from the filtered responses
        (observations.noise_variances)."""
        if self.noise_variance is not None:
            return self.noise_variance
        from .observations import noise_variances
        return noise_variances(self.filtered_responses)

    @cached_property
    def filtered_responses(self) -> np.ndarray:
        """The responses after the user's low-pass (the responses themselves without one)."""
        if self.response_filter is None:
            return self.responses
        return self.response_filter(self.responses)

    @property
    def on_span(self) -> np.ndarray:
        """(N, k) True where each axle is on the bridge."""
        return self.operator.on_span


@dataclass(frozen=True)
class Solution:
    """What a method returns (fixed fields; method-specific figures go in ``details``).

    Attributes
    ----------
    forces : (N, k) identified axle forces, N; NaN where an axle is off the span or a step was
        not identified.
    axle_weights : (k,) equivalent static axle weights, N.
    weights_from : str
        How the weights were obtained, in words (shown in summaries).
    ill_conditioned : (N,) bool, optional
        Steps left empty because their load matrix was too ill-conditioned (default none).
    condition_numbers : (N,), optional
        Condition number of each step's load matrix (eq. 4) when the method computed it;
        otherwise the frame computes it.
    force_std : (N, k), optional
        Posterior standard deviation of the forces, N.
    initial_state : (displacement (n,), velocity (n,)), optional
        The beam's modal state at the first sample, when the method estimated it.
    rebuilt : (N, l), optional
        The record as the method's own forward model predicts it from the identified forces,
        for a method that weighs without the bridge model (measured influence lines): its
        residuals judge it. Default: the bridge model's response to the forces.
    details : dict
        JSON-ready method-specific figures (lambda, likelihood, fit residual, ...).
    """

    forces: np.ndarray
    axle_weights: np.ndarray
    weights_from: str
    ill_conditioned: np.ndarray | None = None
    condition_numbers: np.ndarray | None = None
    force_std: np.ndarray | None = None
    initial_state: tuple[np.ndarray, np.ndarray] | None = None
    rebuilt: np.ndarray | None = None
    details: dict = field(default_factory=dict)


def fill_gaps(forces: np.ndarray, on_span: np.ndarray) -> np.ndarray:
    """Forces ready for the forward model: steps left empty on the span interpolated in time,
    zero off the span (N, k)."""
    forces = np.asarray(forces, dtype=float)
    known = np.isfinite(forces) & on_span
    filled = np.where(known, forces, 0.0)  # off the span zero, as the model takes it
    for axle in range(filled.shape[1]):
        column = known[:, axle]
        missing = on_span[:, axle] & ~column  # empty steps on the span: interpolated
        if not missing.any() or not column.any():
            continue  # none to fill, or no step to fill them from (zero)
        index = np.flatnonzero(column)
        steps = np.flatnonzero(missing)
        filled[steps, axle] = np.interp(steps, index, forces[index, axle])
    return filled


class Method:
    """Base class of identification methods (see the module docstring for the contract)."""

    name: str = ""
    summary: str = ""
    options: tuple[Option, ...] = ()
    default_lowpass_fraction: float | None = None
    default_resample: str = "off"
    needs: tuple[str, ...] = ()
    #: The method discretises the modes in time: modes at or above a quarter of the sampling
    #: rate are carried quasi-statically (modal_subset.quasi_static_modes).
    stiff_modes_quasi_static: bool = False

    def missing(self, scenario) -> tuple[str, ...]:
        """The attributes of ``needs`` that ``scenario`` lacks (empty: the method can run)."""
        return tuple(name for name in self.needs if getattr(scenario, name, None) is None)

    @property
    def option_names(self) -> tuple[str, ...]:
        return tuple(option.name for option in self.options)

    def option(self, name: str) -> Option:
        for option in self.options:
            if option.name == name:
                return option
        raise KeyError(name)

    def resolve_options(self, given: dict) -> dict:
        """Every option with its default filled in, each value checked; unknown names refused."""
        unknown = sorted(set(given) - set(self.option_names))
        if unknown:
            takes = (f" (its options: {', '.join(self.option_names)})" if self.options
                     else " (it takes none)")
            raise IdentificationError(
                f"method {self.name!r} takes no option {unknown[0]!r}{takes}")
        return {option.name: option.check(given.get(option.name, option.default), self.name)
                for option in self.options}

    def solve(self, problem: Problem, **options) -> Solution:  # pragma: no cover - abstract
        raise NotImplementedError
