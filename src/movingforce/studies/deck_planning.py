"""Planning gauges across a deck: what each lane's traffic does to each gauge (``plan`` on a
deck).

For every lane, a unit axle (1 N, half on each wheel line, ``track_width`` apart about the
lane's centre) is moved along the span and each gauge's exact static response is taken from the
grillage (:meth:`~movingforce.model.deck.Deck.static_responses`): the gauge's influence line
for that lane. A lane's *sensitivity* at a gauge is the line's largest magnitude; its *share*
is that sensitivity over the sum of the lane's sensitivities at every gauge (which girders
carry the lane, as the gauges see it).

Separating vehicles side by side: two vehicles abreast in lanes a and b load every gauge as
``W_a I_ga(x) + W_b I_gb(x)``; the columns ``I_a``, ``I_b`` (every gauge's line stacked over
the positions, each normalised) form the lane-to-gauge matrix, whose condition number says how
much noise is amplified in telling the two weights apart (1: lanes seen by separate gauges;
large: the gauges see both lanes alike). A lane whose best sensitivity is below
:data:`WEAK_SHARE` of the best lane's, or a pair whose condition number exceeds
:data:`POOR_CONDITION`, gets a recommendation.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..errors import ScenarioError
from ..formats.units import UNITS

#: A lane whose largest gauge response is below this share of the best-seen lane's is seen by
#: no gauge well.
WEAK_SHARE = 0.25
#: Two lanes side by side are hard to tell apart beyond this condition number.
POOR_CONDITION = 10.0
#: Gauge quantities with a static influence surface on a deck.
STATIC_QUANTITIES = ("displacement", "bending_moment", "strain", "shear_force", "reaction")
#: Load positions along the span for the influence lines.
POSITIONS = 201
#: A unit axle's weight in the printed table (N): sensitivities are printed per 100 kN.
PRINTED_AXLE = 1e5


def deck_of(scenario):
    """(Deck, gauges' transverse positions, lanes) of a scenario on a deck, or None."""
    bridge = scenario.bridge
    deck = getattr(bridge, "deck", None)
    if deck is None or not hasattr(bridge, "transverse_positions"):
        return None
    return deck, tuple(bridge.transverse_positions), tuple(bridge.lanes)


def lane_influence_lines(scenario, positions: int = POSITIONS, track_width: float | None = None):
    """Every lane's influence lines at every gauge: (x (P,) m, lines (lanes, P, gauges) per N).

    A unit axle centred on the lane, half on each wheel line ``track_width`` m apart (default:
    the scenario's first vehicle's, else 1.8 m).

    Raises
    ------
    ScenarioError
        The scenario is not on a deck with lanes, or a gauge measures no static quantity.
    """
    found = deck_of(scenario)
    if found is None or not found[2]:
        raise ScenarioError("plan across the deck needs a [bridge.deck] with [[lanes]]")
    deck, across, lanes = found
    sensors = scenario.sensors
    if any(q not in STATIC_QUANTITIES for q in sensors.quantities):
        raise ScenarioError("plan across the deck: every gauge must measure "
                            f"{', '.join(STATIC_QUANTITIES)} (a static response)")
    if track_width is None:
        vehicles = [v for v in scenario.vehicles if v.wheel_lines is not None]
        track_width = (abs(vehicles[0].wheel_lines[1] - vehicles[0].wheel_lines[0])
                       if vehicles else 1.8)
    x = np.linspace(0.0, deck.span, positions)
    lines = []
    for lane in lanes:
        both = [deck.static_responses(sensors.quantities, sensors.positions, across, x,
                                      np.full(x.shape, lane.centre + side * track_width / 2),
                                      sensors.neutral_axis_distances)
                for side in (-1.0, 1.0)]
        lines.append(0.5 * (both[0] + both[1]))
    return x, np.asarray(lines)


def separation_condition(lines: np.ndarray) -> float:
    """Condition number of the column-normalised lane-to-gauge matrix (every gauge's line of
    each lane stacked over the positions: one column per lane of ``lines`` (lanes, P, l))."""
    columns = lines.reshape(lines.shape[0], -1).T
    norms = np.linalg.norm(columns, axis=0)
    if np.any(norms == 0):
        return float("inf")
    return float(np.linalg.cond(columns / norms))


def plan_deck(scenario, track_width: float | None = None) -> dict:
    """The per-lane sensitivity of every gauge and the conditioning of vehicles side by side.

    Returns
    -------
    dict
        ``lanes`` (names), ``gauges`` (names), ``quantity``, ``sensitivity`` (lanes x gauges,
        the largest static response to a unit axle in the lane, SI per N), ``share`` (each
        lane's sensitivities over their sum), ``seen_by`` (per lane, the gauges with a share of
        at least half the lane's largest), ``conditions`` (per pair of lanes "a+b", and "all"),
        ``recommendations`` (lines).
    """
    x, lines = lane_influence_lines(scenario, track_width=track_width)
    deck, across, lanes = deck_of(scenario)
    names = list(scenario.sensors.names)
    sensitivity = np.abs(lines).max(axis=1)  # (lanes, gauges)
    totals = sensitivity.sum(axis=1, keepdims=True)
    share = sensitivity / np.where(totals > 0, totals, 1.0)
    seen_by = {lane.name: [names[g] for g in np.flatnonzero(row >= 0.5 * row.max())]
               for lane, row in zip(lanes, share, strict=True)}
    conditions = {f"{lanes[a].name}+{lanes[b].name}": separation_condition(lines[[a, b]])
                  for a, b in itertools.combinations(range(len(lanes)), 2)}
    if len(lanes) > 2:
        conditions["all"] = separation_condition(lines)
    recommendations = []
    best = sensitivity.max(axis=1)
    girders = np.asarray(deck.girders)
    for lane, value in zip(lanes, best, strict=True):
        if value < WEAK_SHARE * best.max():
            under = girders[np.argmin(np.abs(girders - lane.centre))]
            recommendations.append(
                f"lane {lane.name} is seen by no gauge well (its best gauge reads "
                f"{value / best.max():.0%} of the best-seen lane's): add a gauge on the girder "
                f"at y = {under:g} m, under the lane")
    for pair, condition in conditions.items():
        if pair != "all" and condition > POOR_CONDITION:
            a, b = pair.split("+")
            recommendations.append(
                f"lanes {a} and {b}: vehicles side by side are hard to tell apart (condition "
                f"number {condition:.3g} > {POOR_CONDITION:g}): gauges on the girders under "
                "each lane, not only between them, separate them")
    return {"lanes": [lane.name for lane in lanes], "centres": [lane.centre for lane in lanes],
            "gauges": names, "transverse_positions": list(across),
            "quantity": scenario.sensors.quantity, "sensitivity": sensitivity.tolist(),
            "share": share.tolist(), "seen_by": seen_by, "conditions": conditions,
            "recommendations": recommendations}


def format_deck_plan(result: dict) -> str:
    """The deck plan of :func:`plan_deck` as the CLI prints it."""
    label, unit, scale = UNITS.get(result["quantity"], (result["quantity"], "SI", 1.0))
    names = result["gauges"]
    width = max(8, *(len(n) + 1 for n in names))
    lines = [f"largest static {label} ({unit}) per {PRINTED_AXLE / 1e3:g} kN axle in each lane "
             "(share of the lane's total in brackets):",
             f"{'lane':>8} " + " ".join(f"{n:>{width + 7}}" for n in names) + "   seen by"]
    for lane, row, shares in zip(result["lanes"], result["sensitivity"], result["share"],
                                 strict=True):
        cells = " ".join(f"{scale * PRINTED_AXLE * v:>{width}.3g} ({s:3.0%})"
                         for v, s in zip(row, shares, strict=True))
        lines.append(f"{lane:>8} {cells}   {', '.join(result['seen_by'][lane])}")
    for pair, condition in result["conditions"].items():
        what = "every lane at once" if pair == "all" else f"lanes {pair.replace('+', ' and ')}"
        lines.append(f"condition number of separating vehicles side by side, {what}: "
                     f"{condition:.3g}")
    lines += [f"recommendation: {r}" for r in result["recommendations"]] or [
        "every lane is seen well and vehicles side by side can be told apart"]
    return "\n".join(lines)
