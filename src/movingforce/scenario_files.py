"""Scenarios and sites read from their TOML files, and the built-in example scenarios.

A scenario file describes a bridge, its sensors and the vehicles crossing it; a site file
(as ``movingforce calibrate`` writes it) the bridge and its instruments only, whose sections
replace a scenario's. File names inside either are relative to the file that names them.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from .errors import ScenarioError
from .formats.files import read_toml
from .scenario import Scenario, resolve_paths, scenario_from_dict

EXAMPLES = ("table1", "articulated")

SITE_SECTIONS = ("bridge", "sensors", "axle_sensors", "axle_detection", "influence_lines",
                 "lanes", "identification")
"""The scenario sections that describe the site (the structure and its instruments), not the
traffic: a site file's sections replace a scenario's (:func:`with_site`). A section the schema
does not (yet) have is refused by the scenario's validation as any unknown section is."""


def load_scenario(path, site=None) -> Scenario:
    """Read and validate a scenario TOML file (see the README for its keys).

    Parameters
    ----------
    path : str or Path
        Scenario TOML file.
    site : str or Path, optional
        Site TOML file (as ``movingforce calibrate`` writes it): its :data:`SITE_SECTIONS`
        replace the scenario's (:func:`with_site`).
    """
    return scenario_from_dict(read_scenario_data(path, site))


def read_scenario_data(path, site=None) -> dict:
    """The plain dictionary of a scenario TOML file, not yet validated; with ``site``, the
    site file's sections replace the scenario's (:func:`with_site`)."""
    data = resolve_paths(read_toml(path, "scenario"), Path(path).parent)
    return data if site is None else with_site(data, read_site_data(site))


def read_site_data(path) -> dict:
    """The plain dictionary of a site TOML file (it must have a ``[bridge]`` table).

    Raises
    ------
    ScenarioError
        The file is missing, unreadable, not TOML, or has no ``[bridge]`` table: one line.
    """
    data = resolve_paths(read_toml(path, "site"), Path(path).parent)
    if not isinstance(data.get("bridge"), dict):
        raise ScenarioError(f"site '{path}' has no [bridge] table (a site file gives "
                            f"{', '.join(f'[{s}]' for s in SITE_SECTIONS[:3])})")
    return data


def with_site(data: dict, site: dict) -> dict:
    """A scenario dictionary with a site's sections in place of its own.

    Each of :data:`SITE_SECTIONS` the site gives replaces the scenario's section as a whole
    (no key-by-key merge: a calibrated bridge must not inherit, say, a damping key of the
    nominal one); the sections the site leaves out are the scenario's. Other sections of
    the site (a scenario used as a site has vehicles) are ignored.

    Parameters
    ----------
    data : dict
        Scenario TOML layout (not modified).
    site : dict
        Site TOML layout.

    Returns
    -------
    dict
        A new scenario dictionary.
    """
    merged = dict(data)
    for section in SITE_SECTIONS:
        if section in site:
            merged[section] = site[section]
    return merged


def example_text(name: str = "table1") -> str:
    """Text of a built-in example scenario (``table1``: the paper's Table 1 case;
    ``articulated``: a 40 t tractor-semitrailer with axle masses on a class B road)."""
    if name not in EXAMPLES:
        raise ScenarioError(f"unknown example {name!r} (have: {', '.join(EXAMPLES)})")
    return resources.files("movingforce").joinpath(f"data/{name}.toml").read_text()


def example_scenario(name: str = "table1") -> Scenario:
    """A built-in example scenario."""
    return scenario_from_dict(tomllib.loads(example_text(name)))
