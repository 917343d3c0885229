"""Verdicts on an identification that can be judged without the truth.

Two sources, and nothing else: the rebuilt-response residuals, and the *findings* of the checks
that see what a residual cannot (a free force history absorbs a bad gauge, a wrong unit or a
wrong speed with a small residual). A finding is a plain dict, JSON-ready, appended by any check
to ``Identification.details["checks"]``::

    {"check": "gauge_gain",          # short name of the check (snake case)
     "severity": "suspect",          # one of SEVERITIES
     "message": "gauge S2 reads 11.0% high against the others"}   # plain words, one line

Severities, from the mildest:

* ``"warning"`` - something was adapted and the result stands on the rest of the data (a dead
  gauge left out): the verdict is at best "fair".
* ``"suspect"`` - the data disagree with themselves (one gauge's gain against the others, a
  speed the record contradicts): the weights may be wrong.
* ``"implausible"`` - the result itself cannot be true (an axle of 4 kg, a negative axle).

Use :func:`add_finding` (or build the dict with :func:`finding`) so that every check of the
package - sensors (sensor_checks.py), kinematics, ... - reads alike in the verdict.
"""

from __future__ import annotations

import numpy as np

#: Largest rebuilt-response residual of a "good" and of a "fair" identification.
GOOD_RESIDUAL = 0.03
FAIR_RESIDUAL = 0.10

#: Severities of a finding, mildest first (see the module docstring).
SEVERITIES = ("warning", "suspect", "implausible")


def finding(check: str, severity: str, message: str, **extra) -> dict:
    """One finding of a check: ``{"check", "severity", "message", **extra}`` (JSON-ready).

    Parameters
    ----------
    check : str
        Short snake-case name of the check, e.g. ``"dead_gauge"``, ``"axle_weight"``.
    severity : {"warning", "suspect", "implausible"}
    message : str
        One line in plain words naming what is wrong (gauge, axle, figure with its unit).
    **extra
        JSON-ready figures of the finding (e.g. ``gauges=["S2"]``, ``gain=1.11``).
    """
    if severity not in SEVERITIES:
        raise ValueError(f"finding severity must be one of {SEVERITIES}, got {severity!r}")
    if "\n" in message:
        raise ValueError("a finding's message is one line")
    return {"check": check, "severity": severity, "message": message, **extra}


def add_finding(details: dict, check: str, severity: str, message: str, **extra) -> dict:
    """Append a :func:`finding` to ``details["checks"]`` (created if missing); return it."""
    item = finding(check, severity, message, **extra)
    details.setdefault("checks", []).append(item)
    return item


def findings(result) -> list[dict]:
    """The findings of an Identification (its ``details["checks"]``; none: an empty list)."""
    return list(result.details.get("checks", ()))


def misfit_beyond_noise(result) -> np.ndarray:
    """(l,) each gauge's relative residual with its noise taken out,
    sqrt(max(residual^2 - noise^2, 0)): white noise adds its variance to a residual's, and no
    model of the forces fits it, so a gauge that reads little of the load (most of its
    residual the noise) grades the fit no worse than one that reads it well. The residuals
    themselves when the noise is not known."""
    noise = getattr(result, "noise_fractions", None)
    if noise is None:
        return np.asarray(result.residuals, dtype=float)
    return beyond_noise(result.residuals, noise)


def beyond_noise(residuals, noise) -> np.ndarray:
    """sqrt(max(residual^2 - noise^2, 0)) of relative residuals and noise RMS (an unknown,
    NaN, noise taken as none)."""
    residuals = np.asarray(residuals, dtype=float)
    noise = np.nan_to_num(np.asarray(noise, dtype=float), nan=0.0)
    return np.sqrt(np.maximum(residuals**2 - noise**2, 0.0))


def graded(result) -> np.ndarray:
    """The misfits the verdict grades: the result's ``misfits`` (frame.graded_misfits: per
    gauge, on a deck per cross-section) where it has them, else :func:`misfit_beyond_noise`."""
    misfits = getattr(result, "misfits", None)
    if misfits:
        return np.array(list(misfits.values()), dtype=float)
    return misfit_beyond_noise(result)


def _residual_grade(result) -> tuple[str, str]:
    worst = float(np.max(graded(result)))  # a NaN (a gauge reading nothing) grades poor
    raw = float(np.max(result.residuals))
    said = f"largest residual {100 * raw:.1f}%"
    if abs(raw - worst) >= 0.0005:  # say what the grade is of where the noise changed it
        said = f"{said}, {100 * worst:.1f}% beyond the noise"
    if worst < GOOD_RESIDUAL:
        return "good", f"{said} < {100 * GOOD_RESIDUAL:g}%"
    if worst < FAIR_RESIDUAL:
        return "fair", f"{said}, {100 * GOOD_RESIDUAL:g}-{100 * FAIR_RESIDUAL:g}%"
    return "poor", (f"{said} > {100 * FAIR_RESIDUAL:g}%: check speed, axle offsets and entry "
                    "time, or lower the low-pass cut-off")


def quality_label(result) -> str:
    """One word: "implausible", "suspect", "poor", "fair" or "good".

    The gravest finding decides ("implausible" or "suspect"); otherwise the residual grade, at
    best "fair" when a "warning" finding stands (never "good" once any check flagged).
    """
    severities = {item["severity"] for item in findings(result)}
    for severity in ("implausible", "suspect"):
        if severity in severities:
            return severity
    grade, _ = _residual_grade(result)
    if grade == "good" and severities:
        return "fair"
    return grade


def quality_verdict(result) -> str:
    """A plain-words verdict from the residuals and the checks' findings of an Identification.

    e.g. ``"good (largest residual 0.4% < 3%)"``, ``"suspect: gauge S2 reads 11.0% high against
    the others; largest residual 0.6% < 3%"``, ``"implausible: axle 1 weighs 4 kg ..."``.
    """
    grade, residual = _residual_grade(result)
    label = quality_label(result)
    items = findings(result)
    if not items:
        return f"{grade} ({residual})"
    rank = {severity: i for i, severity in enumerate(SEVERITIES)}
    ordered = sorted(items, key=lambda item: -rank[item["severity"]])
    return f"{label}: " + "; ".join(item["message"] for item in ordered) + f"; {residual}"
