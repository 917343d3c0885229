"""COST 323 accuracy classes: the closed forms, the classification and the vehicle tables."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from movingforce.errors import MovingForceError, RecordError
from movingforce.field.accuracy import (
    CLASSES,
    MIN_SAMPLE,
    TOLERANCES,
    accuracy_class,
    axle_groups,
    confidence_level,
    delta_min,
    format_accuracy,
    min_confidence,
    read_vehicle_table,
    relative_errors,
    shortfall_message,
)
from movingforce.field.process import write_vehicles

# The specification's constants: normal quantile of each test condition, environment factor.
U_INF = {"r1": 2.675, "r2": 2.36, "RR1": 2.155, "RR2": 2.0}
K_ENV = {"I": 1.0, "II": 1.05, "III": 1.1}
# Two-sided 95 % Student quantiles t_{nu, 0.975} to 4 decimals (Abramowitz & Stegun Table 26.10
# prints them to 3: 12.706, 4.303, 2.262, 2.045; nu = 119 interpolated in 1/nu between the
# nu = 60 and 120 entries 2.000 and 1.980).
T_975 = {1: 12.7062, 2: 4.3027, 9: 2.2622, 29: 2.0452, 119: 1.9801}


def phi(x):
    """Standard normal cdf from the error function."""
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


def student_cdf(x, nu):
    """Student's t cdf in closed form: nu = 1 (Cauchy) and nu = 2."""
    if nu == 1:
        return 0.5 + math.atan(x) / math.pi
    assert nu == 2
    return 0.5 + x / (2.0 * math.sqrt(2.0 + x * x))


def pi0_by_hand(n, conditions, environment):
    u = U_INF[conditions] / K_ENV[environment] - T_975[n - 1] / math.sqrt(n)
    return 100.0 * (2.0 * phi(u) - 1.0)


@pytest.mark.parametrize("conditions", ["r1", "r2", "RR1", "RR2"])
@pytest.mark.parametrize("n", [10, 30, 120])
def test_min_confidence_follows_the_specification_closed_form(conditions, n):
    """Oracle: COST 323 pi0 = 2 Phi(u_inf - t_{n-1,0.975}/sqrt(n)) - 1 with u_inf = 2.675, 2.36,
    2.155, 2.0 (r1, r2, RR1, RR2) in environment I, evaluated with printed t quantiles
    (A&S 26.10) and Phi from math.erf."""
    assert min_confidence(n, conditions, "I") == pytest.approx(
        pi0_by_hand(n, conditions, "I"), abs=0.01)


@pytest.mark.parametrize("conditions", ["r1", "r2", "RR1", "RR2"])
@pytest.mark.parametrize("environment", ["II", "III"])
def test_environment_divides_the_condition_quantile(conditions, environment):
    """Oracle: COST 323 environment adjustment, u_inf / 1.05 (II) and / 1.1 (III), evaluated by
    hand as above for n = 30."""
    assert min_confidence(30, conditions, environment) == pytest.approx(
        pi0_by_hand(30, conditions, environment), abs=0.01)


def test_min_confidence_tends_to_the_population_level():
    """Oracle: n -> infinity, pi0 -> 2 Phi(u_inf) - 1; RR2 in environment I: 2 Phi(2) - 1 =
    95.45 % (normal table Phi(2) = 0.97725)."""
    assert min_confidence(10**7, "RR2", "I") == pytest.approx(95.45, abs=0.01)


def test_stricter_conditions_and_better_sites_demand_more():
    """Oracle: the specification's design: pi0 rises with n, from RR2 to r1 and from
    environment III to I."""
    sizes = [10, 20, 30, 60, 120, 1000]
    for conditions in U_INF:
        for environment in K_ENV:
            levels = [min_confidence(n, conditions, environment) for n in sizes]
            assert np.all(np.diff(levels) > 0)
    for n in (10, 120):
        by_condition = [min_confidence(n, c, "II") for c in ("r1", "r2", "RR1", "RR2")]
        by_site = [min_confidence(n, "r2", e) for e in ("I", "II", "III")]
        assert np.all(np.diff(by_condition) < 0) and np.all(np.diff(by_site) < 0)


def test_conditions_and_environment_are_case_insensitive():
    """Oracle: the same condition spelled two ways gives the same pi0."""
    assert min_confidence(20, "rr1", "ii") == min_confidence(20, "RR1", "II")


@pytest.mark.parametrize("n, mean, std, delta", [(2, 0.5, 1.0, 15.0), (3, -1.0, 2.0, 9.0),
                                                 (3, 2.0, 1.5, 4.0)])
def test_confidence_level_is_the_student_form(n, mean, std, delta):
    """Oracle: COST 323 pi = F(u1) + F(u2) - 1, u1,2 = (delta -/+ m)/s - t_{n-1,0.975}/sqrt(n),
    with Student's cdf in closed form for 1 and 2 degrees of freedom."""
    shift = T_975[n - 1] / math.sqrt(n)
    u1, u2 = (delta - mean) / std - shift, (delta + mean) / std - shift
    expected = 100.0 * (student_cdf(u1, n - 1) + student_cdf(u2, n - 1) - 1.0)
    assert confidence_level(mean, std, n, delta) == pytest.approx(expected, abs=1e-3)


def test_confidence_level_tends_to_the_normal_probability():
    """Oracle: for n -> infinity pi -> P(|X| <= delta), X ~ N(m, s): Phi((delta - m)/s) +
    Phi((delta + m)/s) - 1."""
    mean, std, delta = 1.0, 2.0, 3.0
    expected = 100.0 * (phi((delta - mean) / std) + phi((delta + mean) / std) - 1.0)
    assert confidence_level(mean, std, 10**10, delta) == pytest.approx(expected, abs=0.005)


def test_delta_min_meets_pi0_exactly():
    """Oracle: the closed-form Student cdf (2 degrees of freedom) at delta_min equals pi0."""
    mean, std, target = 0.7, 1.3, 90.0
    found = delta_min(mean, std, 3, target)
    shift = T_975[2] / math.sqrt(3)
    level = 100 * (student_cdf((found - mean) / std - shift, 2)
                   + student_cdf((found + mean) / std - shift, 2) - 1)
    assert level == pytest.approx(target, abs=1e-3)
    assert confidence_level(mean, std, 3, 0.999 * found) < target


def test_tolerances_are_the_specification_table():
    """Oracle: COST 323 accuracy-class table (tolerances delta, percent); the weight rows are the
    nodes of the COST 323 spreadsheet's conversions between criteria, the speed and spacing
    rows the table as recalled (no second source)."""
    assert CLASSES == ("A(5)", "B+(7)", "B(10)", "C(15)", "D+(20)", "D(25)")
    assert TOLERANCES["gross_weight"] == (5, 7, 10, 15, 20, 25)
    assert TOLERANCES["group_of_axles"] == (7, 10, 13, 18, 23, 28)
    assert TOLERANCES["single_axle"] == (8, 11, 15, 20, 25, 30)
    assert TOLERANCES["axle_of_group"] == (10, 14, 20, 25, 30, 35)
    assert TOLERANCES["speed"] == TOLERANCES["axle_spacing"] == (2, 3, 4, 6, 8, 10)


def test_worked_example_by_hand():
    """Oracle: hand calculation. Errors -2, 0, 2 (m = 0, s = 2, n = 3), r1, environment I:
    pi0 = 2 Phi(2.675 - 4.3027/sqrt 3) - 1 = 15.14 %; pi(delta) = 2 F2(delta/2 - 2.4841) - 1
    gives delta_min = 2 (x + 2.4841) with x/(2 sqrt(2 + x^2)) = pi0/200, x = 0.2166, so
    delta_min = 5.40: gross weight B+(7) (5 < 5.40 <= 7), single axle A(5) (5.40 <= 8)."""
    pi0 = pi0_by_hand(3, "r1", "I")
    assert pi0 == pytest.approx(15.14, abs=0.01)
    q = pi0 / 200
    x = math.sqrt(4 * q * q * 2 / (1 - 4 * q * q))
    expected_delta = 2 * (x + T_975[2] / math.sqrt(3))
    assert expected_delta == pytest.approx(5.40, abs=0.01)
    result = accuracy_class({"gross_weight": [-2, 0, 2], "single_axle": [-2, 0, 2]}, "r1", "I",
                            min_sample=2)
    gross = result.criteria["gross_weight"]
    assert (gross.n, gross.mean, gross.std) == (3, 0.0, 2.0)
    assert gross.pi0 == pytest.approx(pi0, abs=0.01)
    assert gross.delta_min == pytest.approx(expected_delta, abs=0.01)
    assert gross.klass == "B+(7)" and result.criteria["single_axle"].klass == "A(5)"
    assert result.klass == "B+(7)"
    # pi reported at the tolerance of the class found, 7 %
    shift = T_975[2] / math.sqrt(3)
    assert gross.pi == pytest.approx(100 * (2 * student_cdf(7 / 2 - shift, 2) - 1), abs=0.005)


def test_criterion_class_is_the_first_tolerance_covering_delta_min():
    """Oracle: the specification's retry at a wider tolerance: a criterion is in the first class
    of the table whose delta is at least delta_min."""
    rng = np.random.default_rng(3)
    for scale in (0.5, 2.0, 4.0, 6.0, 9.0, 14.0, 30.0):
        errors = {name: rng.normal(0.2 * scale, scale, 25) for name in TOLERANCES}
        result = accuracy_class(errors, "RR1", "III")
        for name, criterion in result.criteria.items():
            covering = [k for k, d in zip(CLASSES, TOLERANCES[name], strict=True)
                        if d >= criterion.delta_min]
            assert criterion.klass == (covering[0] if covering else "E")
            assert criterion.pi >= criterion.pi0 or criterion.klass == "E"
        worst = max(CLASSES.index(c.klass) if c.klass in CLASSES else 6
                    for c in result.criteria.values())
        assert result.klass == (CLASSES + ("E",))[worst]


def test_a_perfect_system_is_class_a5():
    """Oracle: zero errors lie in every interval: pi = 100 %, delta_min = 0, class A(5)."""
    result = accuracy_class({name: np.zeros(12) for name in TOLERANCES}, "r1", "I")
    assert result.klass == "A(5)"
    assert all(c.pi == 100 and c.delta_min == 0 for c in result.criteria.values())


def test_too_few_values_are_not_assessed():
    """Oracle: a criterion with fewer than 2 values cannot give a standard deviation; it is
    reported with nulls, and the system then has no class (a criterion with no values at all
    does not count)."""
    result = accuracy_class({"gross_weight": [0.5, -0.5, 0.2, 0.1], "speed": [1.0],
                             "axle_spacing": []}, min_sample=2)
    assert not result.criteria["speed"].assessed and not result.criteria["axle_spacing"].assessed
    assert result.klass is None and result.shortfall == {"speed": (1, 1)}
    without = accuracy_class({"gross_weight": [0.5, -0.5, 0.2, 0.1], "axle_spacing": []},
                             min_sample=2)
    assert without.klass == without.criteria["gross_weight"].klass
    assert result.to_dict()["criteria"]["speed"] == {"n": 1, "mean": None, "std": None,
                                                     "class": None, "pi": None, "pi0": None}
    assert accuracy_class({"speed": [2.0]}, min_sample=2).klass is None


def test_a_class_needs_the_specification_minimum_sample(tmp_path, capsys):
    """Oracle: COST 323 tables pi0 from n = 10 - three vehicles (whose formula pi0 is 15 %)
    are given no class, and the message says how many more each criterion needs; a criterion
    with no values (no axle groups) does not hold the class back; the CLI says it in one
    line, exit 2."""
    from movingforce.cli import main

    assert MIN_SAMPLE == 10
    few = accuracy_class({"gross_weight": [1.0, -1.0, 0.5], "single_axle": np.ones(12),
                          "axle_of_group": []})
    gross = few.criteria["gross_weight"]
    assert few.klass is None and not gross.assessed and gross.short == 7
    assert few.shortfall == {"gross_weight": (3, 7)}
    assert few.criteria["single_axle"].assessed  # 12 values: classed on its own
    assert "7 more vehicles needed" in shortfall_message(few)
    assert "7 more needed" in format_accuracy(few)
    enough = accuracy_class({"gross_weight": np.linspace(-1, 1, 10), "axle_of_group": []})
    assert enough.klass == enough.criteria["gross_weight"].klass and not enough.shortfall
    with pytest.raises(MovingForceError, match="min_sample"):
        accuracy_class({"gross_weight": [1, 2]}, min_sample=1)
    write_vehicles(tmp_path / "measured.csv", measured_rows())
    (tmp_path / "reference.csv").write_text(REFERENCE)
    with pytest.raises(SystemExit) as exit_info:
        main(["accuracy", str(tmp_path / "measured.csv"), str(tmp_path / "reference.csv")])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and err.count("\n") == 1
    assert "at least 10 values" in err and "gross_weight has 2 (8 more vehicles needed)" in err
    assert "pi0" not in err and "-" not in err.split("error:")[1]  # no negative levels


def test_to_dict_is_the_documented_json_shape():
    """Oracle: the documented JSON shape, serialisable without NaN."""
    rng = np.random.default_rng(0)
    errors = {"gross_weight": rng.normal(0, 2, 20), "group_of_axles": rng.normal(0, 3, 10),
              "single_axle": rng.normal(0, 3, 30), "axle_of_group": rng.normal(0, 4, 20)}
    data = accuracy_class(errors, "RR2", "III").to_dict()
    assert set(data) == {"conditions", "environment", "class", "criteria"}
    assert (data["conditions"], data["environment"]) == ("RR2", "III")
    assert list(data["criteria"]) == list(errors)
    for entry in data["criteria"].values():
        assert set(entry) == {"n", "mean", "std", "class", "pi", "pi0"}
    json.dumps(data, allow_nan=False)
    text = format_accuracy(accuracy_class(errors, "RR2", "III"))
    assert f"class {data['class']}" in text and all(name in text for name in errors)


@pytest.mark.parametrize("call, message", [
    (lambda: accuracy_class({"gross_weight": [1, 2]}, conditions="r3"), "test conditions 'r3'"),
    (lambda: accuracy_class({"gross_weight": [1, 2]}, environment="IV"), "environment 'IV'"),
    (lambda: accuracy_class({"gross": [1, 2]}), "unknown criterion 'gross'"),
    (lambda: accuracy_class({"gross_weight": [1, np.nan]}), "'gross_weight' contain NaN"),
    (lambda: min_confidence(1), "n must be an integer of at least 2"),
])
def test_bad_arguments_raise_one_clear_line(call, message):
    """Oracle: the package's error rule (MovingForceError naming the argument)."""
    with pytest.raises(MovingForceError, match=message.replace("(", r"\(")) as error:
        call()
    assert "\n" not in str(error.value)


samples = st.lists(st.floats(-30, 30, allow_nan=False), min_size=2, max_size=40)


@settings(max_examples=60, deadline=None)
@given(st.floats(-5, 5), st.floats(0.1, 10), st.integers(2, 200), st.floats(0, 40),
       st.floats(0.01, 20))
def test_pi_rises_with_delta(mean, std, n, delta, step):
    """Oracle: pi is a sum of cdfs increasing in delta."""
    assert confidence_level(mean, std, n, delta + step) >= confidence_level(mean, std, n, delta)


@settings(max_examples=60, deadline=None)
@given(st.floats(-5, 5), st.floats(0.1, 10), st.integers(2, 200), st.floats(0.01, 30),
       st.floats(0.01, 5))
def test_pi_falls_with_std(mean, std, n, margin, step):
    """Oracle: for delta > |m| both arguments (delta -/+ m)/s decrease as s grows."""
    delta = abs(mean) + margin
    assert confidence_level(mean, std + step, n, delta) <= confidence_level(mean, std, n, delta)


@settings(max_examples=40, deadline=None)
@given(samples, samples)
def test_doubling_the_errors_never_improves_the_class(gross, axles):
    """Oracle: doubling every error halves pi's tolerance scale: pi_2x(delta) = pi(delta / 2)
    <= pi(delta), so no class can improve."""
    base = accuracy_class({"gross_weight": gross, "single_axle": axles}, min_sample=2)
    doubled = accuracy_class({"gross_weight": 2 * np.array(gross),
                              "single_axle": 2 * np.array(axles)}, min_sample=2)

    def rank(klass):
        return CLASSES.index(klass) if klass in CLASSES else len(CLASSES)

    assert rank(doubled.klass) >= rank(base.klass)
    for name in base.criteria:
        assert rank(doubled.criteria[name].klass) >= rank(base.criteria[name].klass)


def test_axle_groups():
    """Oracle: axles strictly closer than the group spacing chain into one group."""
    assert axle_groups([3.35, 1.3]) == [[2, 3]]  # axle numbers from 1, as every output
    assert axle_groups([1.3, 1.3]) == [[1, 2, 3]]
    assert axle_groups([3.0, 1.3, 5.0, 1.3, 1.3]) == [[2, 3], [4, 5, 6]]
    assert axle_groups([2.5]) == [] and axle_groups([]) == []
    assert axle_groups([2.5], group_spacing=2.6) == [[1, 2]]


def measured_rows():
    return [
        {"vehicle": 1, "speed": 20.4, "axles": 3, "axle_spacings": "[3.4, 1.3]",
         "axle_weights": "[51000.0, 78000.0, 84000.0]", "gross_weight": 213000.0},
        {"vehicle": 2, "speed": 14.7, "axles": 2, "axle_spacings": "[4.0]",
         "axle_weights": "[39000.0, 63000.0]", "gross_weight": 102000.0},
        {"vehicle": 3, "speed": 25.0, "axles": 2, "axle_spacings": "[5.0]",
         "axle_weights": "", "gross_weight": np.nan, "quality": "not identified"},
        {"vehicle": 9, "speed": 30.0, "axles": 2, "axle_spacings": "[3.0]",
         "axle_weights": "[1.0, 1.0]", "gross_weight": 2.0},
    ]


REFERENCE = """vehicle,gross_weight,axle_weights,axle_spacings,speed
1,210000,"[50000, 80000, 80000]","[3.35, 1.3]",20
2,,"[40000, 60000]",[4.0],15
3,60000,"[30000, 30000]",[5.0],25.5
"""


def test_relative_errors_of_process_tables(tmp_path):
    """Oracle: hand-computed relative errors 100 (measured - reference) / reference of two small
    tables (the measured one written by process.write_vehicles)."""
    write_vehicles(tmp_path / "measured.csv", measured_rows())
    (tmp_path / "reference.csv").write_text(REFERENCE)
    errors = relative_errors(read_vehicle_table(tmp_path / "measured.csv"),
                             read_vehicle_table(tmp_path / "reference.csv"))
    assert errors["gross_weight"] == pytest.approx([100 * 3000 / 210000, 2.0])
    assert errors["single_axle"] == pytest.approx([2.0, -2.5, 5.0])
    assert errors["axle_of_group"] == pytest.approx([-2.5, 5.0])
    assert errors["group_of_axles"] == pytest.approx([1.25])
    assert errors["speed"] == pytest.approx([2.0, -2.0, 100 * -0.5 / 25.5])
    assert errors["axle_spacing"] == pytest.approx([100 * 0.05 / 3.35, 0, 0, 0])
    assert errors.unweighed == ("3",)
    result = accuracy_class(errors, min_sample=2)
    assert result.unweighed == ("3",)
    assert "vehicle 3" in format_accuracy(result)


def test_speed_and_spacing_need_both_tables(tmp_path):
    """Oracle: a criterion the reference does not give cannot be compared."""
    (tmp_path / "reference.csv").write_text(
        'vehicle,axle_weights\n1,"[50000, 80000, 80000]"\n2,"[40000, 60000]"\n')
    reference = read_vehicle_table(tmp_path / "reference.csv")
    errors = relative_errors(measured_rows(), reference)
    assert "speed" not in errors and "axle_spacing" not in errors
    # groups from the measured spacings when the reference has none
    assert errors["group_of_axles"] == pytest.approx([1.25])


def bad_reference(tmp_path, text):
    path = tmp_path / "reference.csv"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ('vehicle,axle_weights\n4,"[1000, 1000]"\n', "reference vehicle 4 is not in the measured"),
    ('vehicle,axle_weights,axle_spacings\n2,"[1000, 1000, 1000]","[4, 1]"\n',
     "vehicle 2: 2 axles measured, 3 in the reference"),
    ('vehicle,axle_weights,axle_spacings\n2,"[1000, 1000]","[4, 1]"\n',
     "vehicle 2: 2 reference axle spacings for 2 axles"),
    ('vehicle,axle_weights\n2,"[0, 1000]"\n', "reference axle weights must be positive"),
])
def test_mismatched_tables_raise_one_clear_line(tmp_path, text, message):
    """Oracle: the package's error rule (RecordError naming the vehicle)."""
    reference = read_vehicle_table(bad_reference(tmp_path, text))
    with pytest.raises(RecordError, match=message) as error:
        relative_errors(measured_rows(), reference)
    assert "\n" not in str(error.value)


def test_unknown_groups_raise(tmp_path):
    """Oracle: without spacings in either table the axle groups are unknown."""
    measured = [{"vehicle": 1, "axle_weights": "[1000, 2000]"}]
    reference = [{"vehicle": 1, "axle_weights": "[1000, 2000]"}]
    with pytest.raises(RecordError, match="vehicle 1: neither table gives axle_spacings"):
        relative_errors(measured, reference)


@pytest.mark.parametrize("text, message", [
    ('vehicle,axle_weights\n1,"[1000, 2000]"\n2,"[1000, x]"\n',
     r"row 3 \(vehicle 2\): axle_weights '\[1000, x\]' is not a JSON list"),
    ('vehicle,axle_weights\n1,"{""a"": 1}"\n', r"row 2 \(vehicle 1\): axle_weights"),
    ('vehicle,axle_weights\n1,[]\n', "axle_weights is an empty list"),
    ('vehicle,axle_weights,speed\n1,[1000],fast\n', "speed 'fast' is not a number"),
    ('vehicle,axle_weights\n1,[1000]\n1,[1000]\n', "vehicle 1 appears twice"),
    ('vehicle,gross_weight\n1,1000\n', "has no 'axle_weights' column"),
    ('axle_weights\n[1000]\n', "has no 'vehicle' column"),
])
def test_malformed_tables_name_the_row(tmp_path, text, message):
    """Oracle: the package's error rule (RecordError naming the file and row)."""
    with pytest.raises(RecordError, match=message) as error:
        read_vehicle_table(bad_reference(tmp_path, text))
    assert "\n" not in str(error.value)


def test_missing_file_is_a_record_error(tmp_path):
    """Oracle: the package's error rule."""
    with pytest.raises(RecordError, match="cannot read"):
        read_vehicle_table(tmp_path / "none.csv")


def test_lanes_are_compared_when_both_tables_have_them(tmp_path, capsys):
    """Oracle: the lanes by hand - vehicle 1 right, 2 in lane 1 where the reference says 2,
    3 not placed in a lane (empty cell), 9 not in the reference; "2.0" names lane 2; a
    reference without the column compares no lanes. The CLI prints the count and writes it
    to --json."""
    from movingforce.cli import main

    rows = measured_rows()
    for row, lane in zip(rows, ["1", "1", None, "2"], strict=True):
        row["lane"] = lane
    write_vehicles(tmp_path / "measured.csv", rows)
    reference = REFERENCE.splitlines()
    lanes = ["lane", "1", "2.0", "1"]
    (tmp_path / "reference.csv").write_text(
        "\n".join(f"{line},{lane}" for line, lane in zip(reference, lanes, strict=True)) + "\n")
    errors = relative_errors(read_vehicle_table(tmp_path / "measured.csv"),
                             read_vehicle_table(tmp_path / "reference.csv"))
    assert errors.lanes.compared == 2
    assert errors.lanes.wrong == (("2", "1", "2"),) and errors.lanes.unplaced == ("3",)
    text = format_accuracy(accuracy_class(errors, min_sample=2))
    assert "lanes: 1 of 2 vehicles in the wrong lane; vehicle 2 in lane 1 (reference 2)" in text
    assert "no lane measured: vehicle 3" in text
    (tmp_path / "plain.csv").write_text(REFERENCE)
    plain = relative_errors(read_vehicle_table(tmp_path / "measured.csv"),
                            read_vehicle_table(tmp_path / "plain.csv"))
    assert plain.lanes is None and "lanes" not in format_accuracy(accuracy_class(plain))
    # enough vehicles for a class: every vehicle right but one
    many = [{"vehicle": v, "axle_weights": "[50000, 60000]", "axle_spacings": "[4.0]",
             "lane": "1" if v != 7 else "2"} for v in range(1, 13)]
    write_vehicles(tmp_path / "many.csv", many)
    (tmp_path / "truth.csv").write_text("vehicle,axle_weights,axle_spacings,lane\n" + "".join(
        f'{v},"[50000, 60000]",[4.0],1\n' for v in range(1, 13)))
    with pytest.raises(SystemExit) as exit_info:
        main(["accuracy", str(tmp_path / "many.csv"), str(tmp_path / "truth.csv"),
              "--json", str(tmp_path / "accuracy.json")])
    assert exit_info.value.code == 0
    assert "lanes: 1 of 12 vehicles in the wrong lane; vehicle 7 in lane 2 (reference 1)" \
        in capsys.readouterr().out
    assert json.loads((tmp_path / "accuracy.json").read_text())["lanes"] == {
        "compared": 12, "wrong": [{"vehicle": "7", "lane": "2", "reference_lane": "1"}],
        "unplaced": []}
