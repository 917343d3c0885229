"""``plan`` across a deck (studies/deck_planning.py): each lane's gauges and the conditioning of
vehicles side by side, against closed forms of the grillage's statics."""

import json

import numpy as np
import pytest

import movingforce as mf
from deck_cases import EI, EI_S, GIRDERS, L, deck_scenario
from movingforce.cli import main
from movingforce.field.calibration import toml_text
from movingforce.studies.deck_planning import plan_deck

CENTRE = 0.5 * (GIRDERS[0] + GIRDERS[-1])


def scenario(lanes, gauges=GIRDERS, **deck):
    data = deck_scenario([{"lane": "1", "speed": 20.0, "axle_offsets": [0.0, 5.0]}],
                         gauges=gauges)
    data["bridge"]["deck"].update(deck)
    data["lanes"] = [{"name": str(i + 1), "centre": c, "direction": "left_to_right"}
                     for i, c in enumerate(lanes)]
    return data


def test_a_stiff_slab_shares_a_lane_as_courbon_says():
    """Oracle: Courbon's rigid cross-section - girders of equal EI and no torsional rigidity
    under a slab 10^6 times stiffer than the nominal one share a load at eccentricity e from
    the centroid as R_i = 1/n + e y_i / sum y_j^2: equal fifths for the lane on the centroid,
    (0, 0.1, 0.2, 0.3, 0.4) for the lane 2.5 m off it; within 0.5 percentage points."""
    data = scenario([CENTRE, CENTRE + 2.5], girder_torsional_rigidity=0.0,
                    slab_torsional_rigidity=0.0, slab_flexural_rigidity=1e6 * EI_S)
    result = plan_deck(mf.scenario_from_dict(data))
    y = np.asarray(GIRDERS) - CENTRE
    courbon = 1 / y.size + 2.5 * y / np.sum(y**2)
    np.testing.assert_allclose(result["share"][0], 0.2, atol=0.005)
    np.testing.assert_allclose(result["share"][1], courbon, atol=0.005)


def test_a_symmetric_deck_gives_mirrored_sensitivities():
    """Oracle: mirror symmetry - lanes 2.5 m either side of the centre line of a symmetric deck:
    gauge g in one lane reads as gauge n - 1 - g in the other; the two lanes are told apart by
    the same condition number whichever is first."""
    result = plan_deck(mf.scenario_from_dict(scenario([CENTRE - 2.5, CENTRE + 2.5])))
    left, right = np.asarray(result["sensitivity"])
    np.testing.assert_allclose(left, right[::-1], rtol=1e-9)
    mirror = {f"S{i + 1}": f"S{len(GIRDERS) - i}" for i in range(len(GIRDERS))}
    assert sorted(result["seen_by"]["2"]) == sorted(mirror[n] for n in result["seen_by"]["1"])
    assert "S1" in result["seen_by"]["1"] and "S1" not in result["seen_by"]["2"]
    swapped = plan_deck(mf.scenario_from_dict(scenario([CENTRE + 2.5, CENTRE - 2.5])))
    assert swapped["conditions"]["1+2"] == pytest.approx(result["conditions"]["1+2"],
                                                          rel=1e-9)


def test_side_by_side_vehicles_are_ill_conditioned_when_the_gauges_see_lanes_alike():
    """Oracle: the limits of the condition number - one gauge cannot tell two lanes apart at
    all (one equation, two weights: infinite, or as good as), gauges under each lane can
    (close to 1); with only the middle girder's gauge both lanes read alike and the plan says
    so; the lane far from the only gauges is seen by none well and the plan names the girder
    under it."""
    one = plan_deck(mf.scenario_from_dict(scenario([CENTRE - 2.5, CENTRE + 2.5],
                                                   gauges=(GIRDERS[2],))))
    assert one["conditions"]["1+2"] > 1e6
    assert any("hard to tell apart" in r for r in one["recommendations"])
    every = plan_deck(mf.scenario_from_dict(scenario([CENTRE - 2.5, CENTRE + 2.5])))
    assert every["conditions"]["1+2"] < 3.0 and every["recommendations"] == []
    far = plan_deck(mf.scenario_from_dict(scenario([GIRDERS[1], GIRDERS[-1] - 0.5],
                                                   gauges=GIRDERS[:2])))
    (advice,) = [r for r in far["recommendations"] if "seen by no gauge" in r]
    assert advice.startswith("lane 2 ") and "y = 10.5 m" in advice


def test_cli_plan_on_a_deck_prints_the_lanes_and_writes_json(tmp_path, capsys):
    path = tmp_path / "deck.toml"
    path.write_text(toml_text(scenario([CENTRE - 2.5, CENTRE + 2.5])))
    with pytest.raises(SystemExit) as exit_info:
        main(["plan", str(path), "--json", str(tmp_path / "plan.json")])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert "condition number of separating vehicles side by side, lanes 1 and 2" in out
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["lanes"] == ["1", "2"] and len(plan["sensitivity"][0]) == len(GIRDERS)
    assert plan["sensitivity"][0][0] * EI > 0


def test_plan_across_a_deck_refuses_gauges_without_a_static_response(tmp_path, capsys):
    data = scenario([CENTRE - 2.5, CENTRE + 2.5])
    data["sensors"] = {"quantity": "acceleration", "positions": [L / 2] * 2,
                       "transverse_positions": [GIRDERS[0], GIRDERS[-1]]}
    path = tmp_path / "deck.toml"
    path.write_text(toml_text(data))
    with pytest.raises(SystemExit) as exit_info:
        main(["plan", str(path)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("movingforce: error: plan across the deck: every gauge must measure")
    assert len(err.strip().splitlines()) == 1
