"""``plan`` across a deck (studies/deck_planning.py): each lane's gauges and the conditioning of
vehicles side by side, against closed forms of the grillage's statics."""

import copy
import json

import numpy as np
import pytest

import movingforce as mf
from deck_cases import EI, EI_S, GIRDERS, GJ_S, TRUCK, L, deck_scenario
from movingforce.cli import main
from movingforce.field.calibration import toml_text
from movingforce.scenario_files import example_text
from movingforce.studies.deck_planning import plan_deck
from movingforce.studies.planning import plan_sensors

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


FORCES = {"lane": "1", "speed": 20.0, "axle_offsets": [0.0, 5.0], "model": "forces",
          "axle_weights": [50e3, 80e3]}


def small_deck(girders, lanes, *, modes, slab=1.0, rate=100.0):
    """A coarse deck (8 elements, ``rate`` Hz) for the gauge-count study; ``lanes``: (centre,
    direction) pairs."""
    data = deck_scenario([dict(FORCES)], rate=rate, modes=modes, elements=8,
                         gauges=girders)
    data["bridge"]["deck"].update(girders=list(girders),
                                  slab_flexural_rigidity=slab * EI_S,
                                  slab_torsional_rigidity=slab * GJ_S)
    data["lanes"] = [{"name": str(i + 1), "centre": c, "direction": d}
                     for i, (c, d) in enumerate(lanes)]
    return data


def test_the_gauge_count_study_on_a_stiff_deck_is_the_beams_with_the_decks_total_EI():
    """Oracle: the beam limit - three equal girders under a slab 10^4 times stiffer than the
    nominal one, the lane on the middle girder and the gauges on it: each girder carries a
    third of the moment, so each gauge reads M d / (3 EI) as the beam of EI = 3 EI_girder
    does, and the deck's modes the lane excites and the gauge sees are the beam's (its first
    torsional mode, antisymmetric, is neither). The plan's figure at 3 stations, 2% noise,
    is the beam's within 10% at 100 Hz (measured: 0.61 against 0.58; at 50 Hz, where the
    second bending mode is carried quasi-statically, they part by a quarter: the deck's
    static correction carries its torsion and slab modes too); with the stations on all
    three girders the noise is averaged over three times the gauges and the figure falls."""
    girders = (0.5, 3.0, 5.5)
    deck = small_deck(girders, [(3.0, "left_to_right")], modes=3, slab=1e4)
    beam = copy.deepcopy(deck)
    beam["bridge"].pop("deck")
    beam.pop("lanes")
    beam["bridge"].update(flexural_rigidity=3 * EI, modes=2)  # the deck's 3rd is torsion
    beam["sensors"].pop("transverse_positions")
    beam["vehicle"] = beam.pop("vehicles")[0]
    beam["vehicle"].pop("lane")
    kwargs = {"counts": [3], "seeds": 1, "workers": 1, "progress": False}
    on_deck = plan_sensors(deck, [20.0], 100.0, girders=[3.0], **kwargs)
    on_beam = plan_sensors(beam, [20.0], 100.0, **kwargs)
    np.testing.assert_allclose(mf.scenario_from_dict(deck).bridge.deck.frequencies[[0, 1]],
                               mf.scenario_from_dict(beam).bridge.frequencies, rtol=1e-3)
    assert on_deck["lanes"] == ["1"] and on_deck["girders"] == [3.0]
    assert on_deck["lane_errors"]["1"][(3, 20.0)] == on_deck["errors"][(3, 20.0)]
    assert on_deck["errors"][(3, 20.0)] == pytest.approx(on_beam["errors"][(3, 20.0)],
                                                         rel=0.1)
    every = plan_sensors(deck, [20.0], 100.0, **kwargs)
    assert every["girders"] == list(girders)
    assert every["errors"][(3, 20.0)] < 0.8 * on_deck["errors"][(3, 20.0)]


def test_symmetric_lanes_give_equal_gauge_count_figures():
    """Oracle: symmetry - on the symmetric five-girder deck, lanes 2.5 m either side of its
    centre line driven in opposite directions are one crossing turned half round (x to L - x,
    y to its mirror), and evenly spaced stations on every girder are turned into themselves:
    the rigid truck's figure (its interaction forces, noise-free so that no gauge draws other
    noise) is the same in either lane. The simulation is mirror-exact (1e-14); the
    identification of the mirrored records differs by about 6e-4 of the peak force, which
    moves the figures (about 0.2%) by a few hundredths of a point: equal within 0.1 point."""
    truck = {k: v for k, v in TRUCK.items() if k != "entry_time"}
    data = small_deck(GIRDERS, [(CENTRE - 2.5, "left_to_right"),
                                (CENTRE + 2.5, "right_to_left")], modes=4)
    data["vehicles"] = [truck]
    result = plan_sensors(data, [20.0], 100.0, counts=[1], noise=0.0, seeds=1,
                          workers=1, progress=False)
    one, two = (result["lane_errors"][lane] for lane in ("1", "2"))
    for key in one:
        assert 0 < one[key] < 1.0 and 0 < two[key] < 1.0
        assert two[key] == pytest.approx(one[key], abs=0.1)
    assert result["errors"] == {k: max(one[k], two[k]) for k in one}


def test_cli_plan_on_a_deck_runs_the_gauge_count_study_when_asked(tmp_path, capsys):
    """`plan --counts ... --girders ...` on a deck: the lanes' report, then each lane's
    figures for stations on the girders given; a girder line the deck has not is refused in
    one line, and --girders on a beam too."""
    path = tmp_path / "deck.toml"
    path.write_text(toml_text(small_deck(GIRDERS, [(CENTRE - 2.5, "left_to_right"),
                                                   (CENTRE + 2.5, "right_to_left")],
                                         modes=4)))
    with pytest.raises(SystemExit) as exit_info:
        main(["plan", str(path), "--speeds", "20", "--counts", "1", "--seeds", "1",
              "--girders", "0.5,10.5", "--workers", "1", "--target", "50",
              "--json", str(tmp_path / "plan.json")])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert "condition number of separating vehicles side by side" in out
    assert "vehicle in lane 1:" in out and "vehicle in lane 2:" in out
    assert "recommended: 1 evenly spaced stations on each of the 2 girders (2 gauges" in out
    plan = json.loads((tmp_path / "plan.json").read_text())
    study = plan["counts_study"]
    assert plan["lanes"] == ["1", "2"] and study["girders"] == [0.5, 10.5]
    assert set(study["lane_errors"]) == {"1", "2"} and set(study["errors"]) == {"1@20"}
    assert np.isfinite(study["lane_errors"]["2"]["1@20"])
    for argv, message in (
            (["plan", str(path), "--counts", "1", "--girders", "4.0"],
             "plan: girders: 4.0 is not a girder line of bridge.deck.girders"),
            (["plan", str(tmp_path / "beam.toml"), "--girders", "1.0"],
             "--girders is for a deck")):
        (tmp_path / "beam.toml").write_text(example_text())
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert err.startswith(f"movingforce: error: {message}") and err.count("\n") == 1
