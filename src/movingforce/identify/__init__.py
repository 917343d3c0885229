"""Moving force identification: recover axle forces from a record and its scenario.

Every method has the same call, :func:`identify`, and returns the same :class:`Identification`.
Methods:

* ``static`` - constant (equivalent static) axle loads by least squares over every sample
  (paper eqs 10-14).
* ``interpretive`` - the paper's method (section 2.3): modal displacements by least squares,
  central differences, eq. 4 solved at every step.
"""

from __future__ import annotations

from .common import DEFAULT_CONDITION_LIMIT, Identification, identify

METHODS = ("smoother", "tikhonov", "interpretive", "static")

__all__ = ["DEFAULT_CONDITION_LIMIT", "METHODS", "Identification", "identify"]
