"""``--site SITE.toml``: a site file's sections replace the scenario's, for every command."""

import json

import numpy as np
import pytest

from movingforce.cli import _study_on_site, main
from movingforce.formats.files import read_record
from movingforce.scenario_files import SITE_SECTIONS, load_scenario, read_scenario_data, with_site
from movingforce.studies.grids import load_study

SPAN, EI, MU = 20.0, 2.0e10, 6000.0
WEIGHTS = [60e3, 80e3]


def run(args, capsys):
    """Run the CLI: (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as exit_info:
        main([str(a) for a in args])
    captured = capsys.readouterr()
    return exit_info.value.code, captured.out, captured.err


def bridge(ei=EI, span=SPAN):
    return (f"[bridge]\nspan = {span}\nflexural_rigidity = {ei}\nmass_per_length = {MU}\n"
            "modes = 3\ndamping_ratio = 0.02\n")


def sensors(quantity="strain"):
    text = f'[sensors]\nquantity = "{quantity}"\npositions = [5.0, 10.0, 15.0]\n'
    return text + ("neutral_axis_distance = 0.5\n" if quantity == "strain" else "")


VEHICLE = ('[vehicle]\nspeed = 2.0\naxle_offsets = [0.0, 4.0]\nmodel = "forces"\n'
           f"axle_weights = {WEIGHTS}\n[record]\nsampling_rate = 100.0\nduration = 14.0\n")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A slow (2 m/s, quasi-static) crossing recorded by strain and by moment gauges, and
    sites with twice the EI."""
    folder = tmp_path_factory.mktemp("site")
    out = {}
    for quantity in ("strain", "bending_moment"):
        scenario = folder / f"{quantity}.toml"
        scenario.write_text(bridge() + sensors(quantity) + VEHICLE)
        site = folder / f"site_{quantity}.toml"
        site.write_text("# a calibrated site\n" + bridge(2 * EI) + sensors(quantity))
        record = folder / f"{quantity}.csv"
        with pytest.raises(SystemExit) as exit_info:
            main(["simulate", str(scenario), "-o", str(record)])
        assert exit_info.value.code == 0
        out[quantity] = (scenario, site, record)
    return folder, out


def identified_gross(args, capsys, tmp_path, name):
    summary = tmp_path / f"{name}.json"
    code, _, err = run(["identify", *args, "--method", "static", "-o",
                        tmp_path / f"{name}.csv", "--json", summary], capsys)
    assert code == 0, err
    return sum(json.loads(summary.read_text())["axle_weights"])


def test_identify_site_ei_scales_strain_weights_not_moment_weights(files, capsys, tmp_path):
    """Oracle: a static crossing of a simply supported span - strain reads M d / EI with M
    statically determinate, so a site with 2 EI identifies 2x the weights from strain, the
    same weights from moments (EI-independent)."""
    _, cases = files
    scenario, site, record = cases["strain"]
    nominal = identified_gross([scenario, record], capsys, tmp_path, "n")
    doubled = identified_gross([scenario, record, "--site", site], capsys, tmp_path, "d")
    assert nominal == pytest.approx(sum(WEIGHTS), rel=0.01)
    assert doubled / nominal == pytest.approx(2.0, rel=0.01)
    scenario, site, record = cases["bending_moment"]
    nominal = identified_gross([scenario, record], capsys, tmp_path, "mn")
    other = identified_gross([scenario, record, "--site", site], capsys, tmp_path, "md")
    assert other / nominal == pytest.approx(1.0, rel=0.01)


def test_simulate_on_a_site_with_twice_the_ei_halves_the_strain(files, capsys, tmp_path):
    """Oracle: quasi-static strain M d / EI with M independent of EI: half the strain."""
    _, cases = files
    scenario, site, record = cases["strain"]
    stiffer = tmp_path / "stiffer.csv"
    code, _, err = run(["simulate", scenario, "--site", site, "-o", stiffer], capsys)
    assert code == 0, err
    nominal = read_record(record, load_scenario(scenario)).values
    halved = read_record(stiffer, load_scenario(scenario, site)).values
    assert np.abs(halved).max(axis=0) / np.abs(nominal).max(axis=0) == pytest.approx(
        [0.5] * 3, rel=0.01)


def test_process_on_a_site_weighs_twice_from_strain(files, capsys, tmp_path):
    """Oracle: as for identify, strain weights scale with the site's EI (2x)."""
    _, cases = files
    scenario, site, record = cases["strain"]
    rows = {}
    for label, extra in (("nominal", []), ("site", ["--site", site])):
        table = tmp_path / f"{label}.json"
        code, _, err = run(["process", scenario, record, *extra, "--method", "static", "-o",
                            tmp_path / f"{label}.csv", "--json", table], capsys)
        assert code == 0, err
        rows[label] = json.loads(table.read_text())["vehicles"][0]["gross_weight"]
    assert rows["site"] / rows["nominal"] == pytest.approx(2.0, rel=0.01)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # plan's own scoring of a 3-gauge layout
def test_plan_takes_the_site_span(files, capsys, tmp_path):
    """Oracle: the plan's first line prints the span of the bridge it planned for: the site's
    30 m, not the scenario's 20 m."""
    folder, cases = files
    scenario = cases["bending_moment"][0]
    site = tmp_path / "long.toml"
    site.write_text(bridge(span=30.0) + sensors("bending_moment"))
    code, out, err = run(["plan", scenario, "--site", site, "--counts", "3", "--seeds", "1",
                          "--speeds", "20"], capsys)
    assert code == 0, err
    assert out.startswith("span 30 m")


def test_study_site_replaces_the_base_scenario_sections(tmp_path, capsys):
    """Oracle: the site's [bridge] is the study base's after --site (the span a grid point is
    built with is the site's), and a bad site key is named through the study command."""
    study = tmp_path / "study.toml"
    study.write_text('[study]\nbase = "table1"\n[grid]\n"vehicle.speed" = [20.0]\n'
                     '[identify]\nmethod = ["static"]\n')
    site = tmp_path / "site.toml"
    site.write_text(bridge(span=30.0) + sensors("bending_moment"))
    changed = _study_on_site(load_study(study), site)
    assert changed.base["bridge"]["span"] == 30.0
    assert changed.base["sensors"]["positions"] == [5.0, 10.0, 15.0]
    bad = tmp_path / "bad.toml"
    bad.write_text(bridge().replace(f"mass_per_length = {MU}", "mass_per_length = -1.0")
                   + sensors("bending_moment"))
    code, _, err = run(["study", study, "--site", bad, "-o", tmp_path / "out.csv"], capsys)
    assert code == 2 and "bridge.mass_per_length" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out.csv").exists()
    code, _, err = run(["study", study, "--site", site, "-o", tmp_path / "ok.csv"], capsys)
    assert code == 0, err


@pytest.mark.parametrize("content, words", [
    (None, "cannot read site"),
    ("[bridge\nspan = 1", "is not valid TOML"),
    ('[sensors]\npositions = [1.0]\n', "has no [bridge] table"),
])
def test_bad_site_is_one_line_exit_2(files, capsys, tmp_path, content, words):
    """Oracle: the brief's error list - a missing, non-TOML or bridge-less site file is one
    line and exit status 2, and no output is written."""
    _, cases = files
    scenario, _, record = cases["strain"]
    site = tmp_path / "site.toml"
    if content is not None:
        site.write_text(content)
    output = tmp_path / "forces.csv"
    code, _, err = run(["identify", scenario, record, "--site", site, "-o", output], capsys)
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1
    assert not output.exists()


def test_with_site_replaces_whole_sections_and_keeps_the_rest():
    """Oracle: the definition - a site section replaces the scenario's wholesale (no key of
    the nominal section survives), sections the site lacks and non-site sections stay."""
    scenario = {"bridge": {"span": 1.0, "damping_coefficient": 5.0},
                "sensors": {"positions": [0.5]}, "vehicle": {"speed": 1.0}}
    site = {"bridge": {"span": 2.0}, "vehicle": {"speed": 9.0}}
    merged = with_site(scenario, site)
    assert merged["bridge"] == {"span": 2.0}
    assert merged["sensors"] == scenario["sensors"] and merged["vehicle"] == {"speed": 1.0}
    assert scenario["bridge"]["span"] == 1.0  # the input is not modified
    assert {"bridge", "sensors", "axle_sensors"} <= set(SITE_SECTIONS)


def test_site_with_axle_sensors_alone_is_a_site_scenario(tmp_path):
    """Oracle: schema rule - a scenario without vehicles is a weigh-in-motion site: its
    vehicles are found by its gauges (nothing on the road), or by the [axle_sensors] a site
    file brings."""
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(bridge() + sensors("bending_moment"))
    alone = load_scenario(scenario)
    assert alone.axle_sensors is None and alone.axle_detection.sensors == alone.sensors.names
    site = tmp_path / "site.toml"
    site.write_text(bridge() + sensors("bending_moment")
                    + "[axle_sensors]\npositions = [-6.0, -2.0]\n")
    assert load_scenario(scenario, site).axle_sensors.positions == (-6.0, -2.0)
    assert read_scenario_data(scenario, site)["axle_sensors"]["positions"] == [-6.0, -2.0]


def test_an_empty_axle_detection_table_detects_with_every_gauge(tmp_path):
    """Oracle: the schema's default - [axle_detection] without sensors names every gauge of
    [sensors] (nothing on the road with the weighing gauges), at the default speeds."""
    site = tmp_path / "site.toml"
    site.write_text(bridge() + sensors("bending_moment") + "[axle_detection]\n")
    scenario = load_scenario(site)
    assert scenario.axle_detection.sensors == scenario.sensors.names
    assert (scenario.axle_detection.min_speed, scenario.axle_detection.max_speed) == (3.0, 50.0)
