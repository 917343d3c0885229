"""Shared scenarios for the tests."""

from __future__ import annotations

import tomllib

import pytest

from movingforce.files import example_text
from movingforce.scenario import scenario_from_dict


def table1_dict(**sections):
    """The paper's Table 1 scenario as a dict, with sections updated from keyword dicts."""
    data = tomllib.loads(example_text("table1"))
    for section, changes in sections.items():
        data.setdefault(section, {}).update(changes)
    return data


def table1(**sections):
    return scenario_from_dict(table1_dict(**sections))


def stations(span, count=7):
    return [span * (i + 1) / (count + 1) for i in range(count)]


@pytest.fixture
def table1_scenario():
    return table1()
