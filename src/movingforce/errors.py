"""Exceptions raised on invalid input.

Every error a user can cause derives from :class:`MovingForceError`; the CLI prints its message as
one line and exits non-zero, so messages name the offending key or argument.
"""


class MovingForceError(ValueError):
    """Base class of all input errors of movingforce."""


class ScenarioError(MovingForceError):
    """A scenario file or scenario object is invalid."""


class RecordError(MovingForceError):
    """A record (measured responses) is invalid or does not match its scenario."""


class IdentificationError(MovingForceError):
    """An identification problem is ill-posed for the given data (too few sensors, ...)."""
