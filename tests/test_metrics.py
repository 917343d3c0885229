"""Scores of identified forces (metrics.py): the paper's eq. 24 and the dynamic error."""

import warnings

import numpy as np
import pytest

from movingforce.studies.metrics import dynamic_error, identification_error, well_posed_mask
from scenarios import rough_crossing


def test_metrics_limits():
    """Oracle: the limits of eq. 24 - the truth itself scores 0%, zero forces 100%; a constant
    answer has no dynamic part and scores 100% dynamic error, a constant truth has none to
    recover (NaN, without a warning); NaN truth is not compared."""
    truth = np.array([[1.0, 2.0], [3.0, np.nan], [5.0, 6.0]])
    assert identification_error(truth, truth) == pytest.approx([0.0, 0.0])
    assert identification_error(np.zeros_like(truth), truth) == pytest.approx([100.0, 100.0])
    assert dynamic_error(np.full_like(truth, 4.0), truth) == pytest.approx([100.0, 100.0])
    steady = np.array([[5.0], [5.0], [5.0]])  # constant loads: no variation to recover
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.isnan(dynamic_error(steady + 1.0, steady)).all()


def test_a_constant_answer_scores_100_percent_dynamic_error_on_a_rough_road():
    """Oracle: the definition of the dynamic error (eq. 24 on each series minus its mean): the
    mean of the true forces on a class C road, held constant, recovers none of the variation,
    100% on both axles - the metric really asks for the variation."""
    _, sim = rough_crossing(9)
    posed = well_posed_mask(sim.on_span)
    constant = np.where(np.isfinite(sim.forces_on_span), np.nanmean(sim.forces_on_span, 0),
                        np.nan)
    assert np.allclose(dynamic_error(constant, sim.forces_on_span, posed), 100)
