"""Moving force identification: recover axle forces from a record and its scenario.

Every method has the same call, :func:`identify`, and returns the same :class:`Identification`.
Methods:

* ``static`` - constant (equivalent static) axle loads by least squares over every sample
  (paper eqs 10-14).
* ``interpretive`` - the paper's method (section 2.3): modal displacements by least squares,
  central differences, eq. 4 solved at every step.
* ``smoother`` - Kalman filter and RTS smoother, axle forces as random-walk states, noise
  levels from the data, posterior standard deviations (the most accurate; the CLI default).
* ``tikhonov`` - the whole record at once, zeroth- or first-order Tikhonov regularisation,
  lambda by GCV or the L-curve.
"""

from __future__ import annotations

from .common import DEFAULT_CONDITION_LIMIT, METHOD_OPTIONS, Identification, identify

METHODS = ("smoother", "tikhonov", "interpretive", "static")

__all__ = ["DEFAULT_CONDITION_LIMIT", "METHODS", "METHOD_OPTIONS", "Identification", "identify"]
