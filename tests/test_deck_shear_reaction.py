"""Shear-force and reaction gauges on a deck: a girder's shear at a section and a bearing's
vertical reaction under a girder on a support line, against statics (equilibrium of the whole
deck, symmetry, the slab's limits) and against the independent grillage
(tests/reference_grillage.py), statically and in time."""

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference_grillage as reference
from deck_cases import (
    EI,
    EI_S,
    GIRDERS,
    GJ,
    GJ_S,
    MU,
    ONCOMING,
    RAYLEIGH,
    TRUCK,
    L,
    deck_scenario,
    reference_vehicle,
)
from movingforce.errors import ScenarioError
from movingforce.model.deck import Deck
from movingforce.scenario import scenario_from_dict
from movingforce.simulate import simulate

G = len(GIRDERS)
ELEMENTS = 12


@functools.cache
def deck(slab=EI_S, slab_twist=GJ_S, girder_twist=GJ, spans=L, elements=ELEMENTS):
    return Deck(spans, GIRDERS, EI, girder_twist, slab, slab_twist, MU, modes=6,
                elements=elements)


def responses(bridge, quantity, x, load_x, load_y):
    """(G,) the gauges of ``quantity`` at x on every girder line under a unit load."""
    return bridge.static_responses([quantity] * G, [x] * G, GIRDERS, load_x, load_y)


edge = (GIRDERS[0] - 1.25, GIRDERS[-1] + 1.25)  # the deck's edges: half the edge spacing out


@settings(max_examples=25, deadline=None)
@given(a=st.floats(0.0, L), y=st.floats(*edge))
def test_bearings_share_a_load_as_the_beam_reactions(a, y):
    """Whatever the lane and the slab, the bearings of a support line carry between them the
    simply supported beam's reaction: P (L - a) / L on the left, P a / L on the right, P in
    all (vertical and moment equilibrium of the whole deck)."""
    left = responses(deck(), "reaction", 0.0, a, y)
    right = responses(deck(), "reaction", L, a, y)
    assert left.sum() == pytest.approx((L - a) / L, abs=1e-9)
    assert right.sum() == pytest.approx(a / L, abs=1e-9)
    assert (left.sum() + right.sum()) == pytest.approx(1.0, abs=1e-9)


@settings(max_examples=25, deadline=None)
@given(a=st.floats(0.0, L), y=st.floats(*edge), x=st.floats(0.1, L - 0.1))
def test_girder_shears_at_a_section_add_up_to_the_beams(a, y, x):
    """The girders' shears at a section add up to the beam's, (L - a) / L left of the load and
    that less 1 right of it (the slab members cross no section between node lines)."""
    if abs(x - a) < 1e-6:
        return
    total = responses(deck(), "shear_force", x, a, y).sum()
    assert total == pytest.approx((L - a) / L - (a < x), abs=1e-9)


def test_the_shear_jumps_by_the_load_across_it():
    """Just either side of a load the section's total shear drops by the load, wherever it
    stands across (here between girder lines, where the slab hands it to two of them)."""
    a, y = 9.3, 4.1
    before = responses(deck(), "shear_force", a - 1e-6, a, y).sum()
    after = responses(deck(), "shear_force", a + 1e-6, a, y).sum()
    assert before - after == pytest.approx(1.0, abs=1e-9)


def test_mirror_symmetry():
    """A load mirrored about mid-span and mid-width: girder g's left bearing reads what girder
    G - 1 - g's right bearing read, and its shear at x is minus the mirror girder's at L - x."""
    a, y = 6.7, 2.2
    width = GIRDERS[0] + GIRDERS[-1]
    left = responses(deck(), "reaction", 0.0, a, y)
    right = responses(deck(), "reaction", L, L - a, width - y)
    np.testing.assert_allclose(left, right[::-1], atol=1e-9)
    shear = responses(deck(), "shear_force", 4.0, a, y)
    mirror = responses(deck(), "shear_force", L - 4.0, L - a, width - y)
    np.testing.assert_allclose(shear, -mirror[::-1], atol=1e-9)


def test_a_stiff_slab_shares_as_courbon_and_a_soft_one_not_at_all():
    """A transversely rigid slab on identical torsionless girders: Courbon's distribution
    (Courbon 1940; Bakht & Jaeger, Bridge Analysis Simplified, 1985, sec. 2.3) of the beam's
    reaction and shear, girder g taking 1/G + e (y_g - ybar) / sum (y_j - ybar)^2 of a load at
    eccentricity e - the equal share 1/G for a central load; with no slab (torsionally stiff
    girders only) a load on a girder line stays on that girder. The load on a node line (a
    load between them puts its moments about y on one girder's nodes, which a slab without
    torsion does not share)."""
    a = L / 3
    stiff = deck(slab=1e4 * EI, slab_twist=0.0, girder_twist=1.0)
    y = np.asarray(GIRDERS)
    ybar = y.mean()
    for load_y in (ybar, 3.7, 9.9):
        courbon = 1 / G + (load_y - ybar) * (y - ybar) / ((y - ybar) ** 2).sum()
        np.testing.assert_allclose(responses(stiff, "reaction", 0.0, a, load_y),
                                   courbon * (L - a) / L, atol=2e-4)
        np.testing.assert_allclose(responses(stiff, "shear_force", 12.0, a, load_y),
                                   courbon * ((L - a) / L - 1), atol=2e-4)
    soft = deck(slab=0.0, slab_twist=0.0)
    for g in range(G):
        np.testing.assert_allclose(responses(soft, "reaction", 0.0, a, GIRDERS[g]),
                                   np.eye(G)[g] * (L - a) / L, atol=1e-9)
        np.testing.assert_allclose(responses(soft, "shear_force", 3.0, a, GIRDERS[g]),
                                   np.eye(G)[g] * (L - a) / L, atol=1e-9)


def test_continuous_deck_bearings_carry_the_load():
    """On two spans the bearings of all three support lines carry the load between them, and
    the pier's (statically indeterminate) is more than the simple spans' share."""
    two = deck(spans=(12.0, 13.0))
    a, y = 5.0, 3.0
    total = sum(responses(two, "reaction", s, a, y).sum() for s in (0.0, 12.0, 25.0))
    assert total == pytest.approx(1.0, abs=1e-9)
    assert responses(two, "reaction", 12.0, a, y).sum() > a / 12.0


@pytest.mark.parametrize("a, y", [(7.3, 3.0), (12.9, 6.2), (0.8, 10.9), (24.0, 0.0)])
def test_static_shears_and_reactions_match_the_independent_grillage(a, y):
    """The reference grillage's static solution, its shears from element end forces and its
    reactions from the full stiffness rows at the bearings' DOFs (no shared code): every
    girder within 1e-6 of the load at the same mesh."""
    grillage = reference.Grillage(L, GIRDERS, EI, GJ, EI_S, GJ_S, MU, ELEMENTS, RAYLEIGH)
    u = grillage.static(a, y)
    loads = [(a, y, 1.0)]
    for x in (0.0, L):
        expected = [grillage.reaction(u, x, g, loads) for g in range(G)]
        np.testing.assert_allclose(responses(deck(), "reaction", x, a, y), expected,
                                   atol=1e-6)
    for x in (3.1, 13.0, 20.0):
        expected = [grillage.shear(u, x, g, loads) for g in range(G)]
        np.testing.assert_allclose(responses(deck(), "shear_force", x, a, y), expected,
                                   atol=1e-6)


def test_crossing_trucks_shears_and_reactions_agree_with_the_direct_grillage_integration():
    """A sprung two-axle truck in lane 1 meets a three-axle load train in lane 2: the package
    (8 modes of the grillage, modal damping, static correction) against the full grillage
    integrated directly in physical coordinates (Newmark, no modes; its reactions with the
    bearings' damping and inertial forces). Every left bearing's reaction and every girder's
    shear at 4 m within 1.5% of the largest reading of its kind. (The same 20-element mesh:
    how a 12-element mesh's slab members, lumped at its node lines, share the shear near a
    load across the girders differs by 3% from a 20-element one's.)"""
    duration, rate, elements = 2.0, 100.0, 20
    across = list(GIRDERS) * 2
    positions = [0.0] * G + [4.0] * G
    quantities = ["reaction"] * G + ["shear_force"] * G
    data = deck_scenario((TRUCK, ONCOMING), duration=duration, rate=rate, elements=elements)
    data["sensors"] = {"quantities": quantities, "positions": positions,
                       "transverse_positions": across}
    data["simulation"] = {"time_step": 1 / 1000}
    simulation = simulate(scenario_from_dict(data))
    grillage = reference.Grillage(L, GIRDERS, EI, GJ, EI_S, GJ_S, MU, elements, RAYLEIGH)
    gauges = [(x, GIRDERS.index(y), q) for x, y, q in zip(positions, across, quantities,
                                                          strict=True)]
    time, readings, _, _ = reference.simulate_grillage(
        grillage, [reference_vehicle(dict(v)) for v in (TRUCK, ONCOMING)], gauges, duration,
        rate, substeps=4)
    np.testing.assert_allclose(simulation.time, time, atol=1e-9)
    for kind in (slice(0, G), slice(G, 2 * G)):
        peak = np.abs(readings[:, kind]).max()
        assert np.abs(simulation.responses[:, kind] - readings[:, kind]).max() < 0.015 * peak


def test_a_reaction_gauge_off_a_support_or_a_girder_is_one_line():
    """A reaction gauge reads a bearing: off a support line, or between girder lines, it is
    refused naming the key (one line from the CLI)."""
    data = deck_scenario([TRUCK], gauges=GIRDERS[:2])
    data["sensors"]["quantities"] = ["reaction", "reaction"]
    del data["sensors"]["quantity"], data["sensors"]["neutral_axis_distance"]
    data["sensors"]["positions"] = [0.0, 5.0]
    with pytest.raises(ScenarioError, match=r"'sensors.positions\[1\]' = 5(\.0)? m is not a "
                                            r"support"):
        scenario_from_dict(data)
    data["sensors"]["positions"] = [0.0, L]
    data["sensors"]["transverse_positions"] = [0.5, 2.0]
    with pytest.raises(ScenarioError, match=r"transverse_positions\[1\]' = 2 m is on no girder "
                                            r"line.*reaction gauges the bearing under one"):
        scenario_from_dict(data)
