"""Axles on a deck found through its sections' totals (nothing on the road on a deck).

A deck's gauges each read one girder or one bearing, and what a girder carries depends on the
lane; the total over the girders of a section does not (:func:`deck_sections`). The beam's
axle finding (:mod:`movingforce.identification.axle_finding`) runs on those totals and the
deck's equivalent beam, for ``process`` (:mod:`movingforce.field.vehicle_finding`) and for
``identify`` of a vehicle given without its layout.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import ScenarioError
from ..model.bridge import Beam
from ..model.deck import DeckView, sections

#: Quantities a deck's gauges find axles with, and what their sum over the girders of a
#: section reads on the equivalent beam.
DECK_DETECTING = {"shear_force": "shear_force", "reaction": "reaction",
                  "bending_moment": "bending_moment", "strain": "bending_moment"}


def on_deck(bridge) -> bool:
    """Whether ``bridge`` (a scenario's, or a subset of its modes) is a deck."""
    return isinstance(getattr(bridge, "bridge", bridge), DeckView)


def deck_sections(scenario, channels):
    """(beam, combination (s, d), quantities, positions (m)) through which the d detecting
    ``channels`` (indices among the scenario's sensors) of a deck find axles: each
    cross-section's (or support line's) total over its girders, ``combination @ reading`` of
    the channels, read by the deck's equivalent beam.

    A girder's shears at a section add up to the whole deck's shear there, the bearings of a
    support line to its reaction and the girders' moments to the section's moment, whatever
    lane a vehicle drives and however the slab shares it (the statics of a simply supported
    span; strains count as moments, EI_g / d each). The equivalent beam is the simply
    supported beam of the deck's span, mass per length and summed girder rigidity, with the
    deck's damping: its modes are the deck's bending modes with the same deflection across
    (exactly, for equal equally spaced girders: the other transverse patterns are orthogonal
    to them and add nothing to a section's total), so the totals' steps, kinks and dynamics
    are the beam's. A lane is then found for each vehicle from the response
    (:mod:`movingforce.field.lane_assignment`).

    Raises
    ------
    ScenarioError
        On a continuous deck (a section's total is not statically determined there), for a
        detecting channel that reads no girder or bearing (deflections, accelerations), or a
        section or support line not gauged on every girder.
    """
    bridge, sensors = getattr(scenario.bridge, "bridge", scenario.bridge), scenario.sensors
    deck = bridge.deck  # (through a subset of the deck's modes)
    names = [sensors.names[c] for c in channels]
    if len(deck.spans) > 1:
        raise ScenarioError(
            "axle_detection: on a continuous deck a section's total over the girders is not "
            "statically determined, so it cannot find axles: give [[axle_sensors]]")
    quantities = [sensors.quantities[c] for c in channels]
    for name, quantity in zip(names, quantities, strict=True):
        if quantity not in DECK_DETECTING:
            raise ScenarioError(
                f"axle_detection.sensors: {name!r} is a {quantity} gauge; on a deck axles are "
                "found in a section's total over its girders: shear_force or reaction gauges "
                "(strain or bending_moment: kinks only) on every girder of each detecting "
                "section")
    girders = np.asarray(deck.girders, dtype=float)
    across = np.asarray([bridge.transverse_positions[c] for c in channels], dtype=float)
    lines = np.abs(across[:, None] - girders[None, :]).argmin(axis=1)
    positions = np.asarray([sensors.positions[c] for c in channels], dtype=float)
    rows, kinds, where = [], [], []
    for members in sections([DECK_DETECTING[q] for q in quantities], positions):
        j = members[0]
        kind = DECK_DETECTING[quantities[j]]
        missing = sorted(set(range(girders.size)) - set(lines[members].tolist()))
        if missing:
            raise ScenarioError(
                f"axle_detection.sensors: on a deck each detecting section needs its "
                f"{kind} on every girder (its total finds the axles whatever the lane); at "
                f"x = {positions[j]:g} m ({', '.join(names[i] for i in members)}) the girders "
                f"at {', '.join(f'{girders[g]:g}' for g in missing)} m are not gauged")
        row = np.zeros(len(channels))
        for i in members:
            repeated = np.count_nonzero(lines[members] == lines[i])  # repeated gauges share
            factor = 1.0
            if quantities[i] == "strain":
                factor = deck.girder_flexural_rigidity[lines[i]] \
                    / sensors.neutral_axis_distances[channels[i]]
            row[i] = factor / repeated
        rows.append(row)
        kinds.append(kind)
        where.append(float(positions[j]))
    ratio = deck.damping_ratio
    damping = ({"rayleigh_damping": deck.rayleigh_damping} if deck.rayleigh_damping is not None
               else {"damping_coefficient": deck.damping_coefficient}
               if deck.damping_coefficient is not None
               else {"damping_ratio": float(deck.damping_ratios[0])}
               if ratio is not None else {})
    beam = Beam(deck.span, float(np.sum(deck.girder_flexural_rigidity)), deck.mass_per_length,
                modes=1, **damping)
    # as many of the beam's modes as the deck keeps below its highest frequency
    modes = int(np.sqrt(deck.frequencies[-1] / beam.frequencies[0]))
    beam = replace(beam, modes=max(1, modes))
    return beam, np.array(rows), kinds, where


def detecting_channels(scenario, channels, values):
    """(bridge, values (N, d'), quantities, positions (m), neutral axis distances) the axle
    finding reads for the detecting ``channels`` (indices among the scenario's sensors) of
    ``values`` (N, len(channels)): on a beam the channels themselves, on a deck the totals of
    their sections on the equivalent beam (:func:`deck_sections`)."""
    sensors = scenario.sensors
    if on_deck(scenario.bridge):
        beam, combination, quantities, positions = deck_sections(scenario, channels)
        return beam, np.asarray(values) @ combination.T, quantities, positions, None
    distances = (None if sensors.neutral_axis_distances is None else
                 tuple(sensors.neutral_axis_distances[c] for c in channels))
    return (scenario.bridge, values, [sensors.quantities[c] for c in channels],
            [sensors.positions[c] for c in channels], distances)
